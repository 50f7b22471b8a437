//! The report generator of `esail paper` on shortened runs: every figure file and every table.

use esail::paper::{Options, run};

#[test]
fn shortened_study_writes_the_report_and_all_figures() {
    let out = std::env::temp_dir().join(format!("esail-paper-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let opts = Options {
        out: out.clone(),
        jobs: 2,
        t_end: Some(1.0),
        convergence: false,
        beyond: false,
        reuse: false,
        only: Vec::new(),
        quiet: true,
    };
    let report = run(&opts).unwrap();
    let text = std::fs::read_to_string(&report).unwrap();
    for heading in [
        "## Runs",
        "## Table 4",
        "## Wrap of cases B and C",
        "## Newton iterations",
        "## Controlled deployment to 2 km",
        "## Figures",
    ] {
        assert!(text.contains(heading), "report lacks {heading}");
    }
    for name in ["A", "B", "C", "D", "E", "F", "G", "H", "I", "J"] {
        assert!(
            text.contains(&format!("| {name} |")),
            "report lacks case {name}"
        );
        assert!(out.join(name).join("timeseries.csv").is_file());
    }
    let figs: Vec<_> = std::fs::read_dir(out.join("figures"))
        .unwrap()
        .filter_map(|e| e.ok())
        .collect();
    for n in 4..=14 {
        let prefix = format!("fig{n:02}_");
        let f = figs
            .iter()
            .find(|e| e.file_name().to_string_lossy().starts_with(&prefix));
        let f = f.unwrap_or_else(|| panic!("figure {n} missing"));
        let bytes = std::fs::read(f.path()).unwrap();
        assert!(
            bytes.starts_with(b"\x89PNG") && bytes.len() > 5000,
            "figure {n} is not a PNG"
        );
        assert!(
            text.contains(&format!("- Fig. {n} ")),
            "report does not list figure {n}"
        );
    }
    // The 2 km deployment runs in every study, the 20 km one only with --beyond.
    assert!(out.join("figures/deploy_deploy-2km.png").is_file());
    assert!(text.contains("max \\|alpha\\| (deg)"), "deployment table");
    assert!(!text.contains("## Full-length deployment to 20 km"));
    assert!(!out.join("deploy-20km").exists());
    let _ = std::fs::remove_dir_all(&out);
}
