//! The report generator of `esail paper` on shortened runs: every figure file and every table,
//! and the sections past the paper's tables (those of `--beyond` on their own runs only).

mod common;

use common::Scratch;
use std::path::{Path, PathBuf};

/// Runs `esail paper --out OUT -q ARGS` and returns the report it wrote.
fn paper(out: &Path, args: &[&str]) -> PathBuf {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_esail"))
        .arg("paper")
        .args(["--out", out.to_str().unwrap(), "-q"])
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "esail paper {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out.join("report.md")
}

#[test]
fn shortened_study_writes_the_report_and_all_figures() {
    let out = std::env::temp_dir().join(format!("esail-paper-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let report = paper(&out, &["--jobs", "2", "--t-end", "1", "--no-convergence"]);
    let text = std::fs::read_to_string(&report).unwrap();
    for heading in [
        "## Runs",
        "## Table 4",
        "## Wrap of cases B and C",
        "## Newton iterations",
        "## Case J: the jammed tether",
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
    // The sections' figures, listed in the report.
    for name in ["jam_alpha_hub_EJ.png", "jam_damping_J.png"] {
        let bytes = std::fs::read(out.join("figures").join(name)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"), "{name} is not a PNG");
        assert!(
            text.contains(&format!("figures/{name}")),
            "report lacks {name}"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn beyond_sections_write_their_tables_and_figures_from_their_runs_alone() {
    let out = Scratch::new("paper-beyond");
    let only = [
        "D",
        "E",
        "D_wrap",
        "D_wrap_rtol1e-7",
        "D_wrap_dt2e-3",
        "E_wrap_max8",
        "E_wrap_max16",
        "E_wrap_max8_rtol1e-7",
        "E_wrap_max8_Ls10",
        "E_wrap_max8_damp0.8",
        "E_nodal",
        "retrieve-160m",
        "retrieve-160m-constant",
        "sail160",
        "sail160_cut_drum",
        "sail160_cut_tip",
    ];
    let only = only.join(",");
    let args = [
        "--jobs",
        "2",
        "--t-end",
        "0.5",
        "--no-convergence",
        "--beyond",
    ];
    let report = paper(&out, &[&args[..], &["--only", &only]].concat());
    let text = std::fs::read_to_string(report).unwrap();
    for heading in [
        "## Beyond the paper: cases D and E to the wrap",
        "## Beyond the paper: the paper's case E with a nodal split",
        "## Beyond the paper: retrieval with and without control",
        "## Beyond the paper: losing one of four tethers",
        "### Momentum and angular momentum across the cut",
    ] {
        assert!(text.contains(heading), "report lacks {heading}");
    }
    // Shortened, nothing wraps, and the table says so.
    assert!(text.contains("| D_wrap | adaptive, rtol 1e-6, rows every 10 s | no wrap"));
    // The cut moves inside the shortened run, and the tables read it back from its summary.
    assert!(text.contains(
        "| sail160_cut_tip | near the remote unit, 0.95 of the length | 152.00 | 1.500049 |"
    ));
    for name in [
        "beyond_wrap_DE.png",
        "beyond_nodal_E.png",
        "retrieve_alpha.png",
        "cut_hub_alpha.png",
    ] {
        let bytes = std::fs::read(out.join("figures").join(name)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"), "{name} is not a PNG");
        assert!(
            text.contains(&format!("figures/{name}")),
            "report lacks {name}"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// `--only` with a name the study does not run exits 2 and lists the names it has (a typo
/// gave an empty report and exit 0), saying when the name needs `--beyond` or the
/// convergence runs.
#[test]
fn only_with_an_unknown_name_exits_2_listing_the_runs() {
    let dir = std::env::temp_dir().join(format!("esail-paper-only-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let paper = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_esail"))
            .arg("paper")
            .args(["--out", dir.to_str().unwrap(), "-q"])
            .args(args)
            .output()
            .unwrap()
    };
    for (args, needles) in [
        (
            &["--only", "Q"][..],
            &[
                "--only Q: no run of the study has this name",
                "the runs are A, B,",
                "E_dt1e-3",
            ][..],
        ),
        (
            &["--only", "E,deploy-20km"][..],
            &["--only deploy-20km: it is a run of --beyond"][..],
        ),
        (
            &["--only", "E_dt1e-3", "--no-convergence"][..],
            &["--only E_dt1e-3: it is a convergence run"][..],
        ),
    ] {
        let o = paper(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        for needle in needles {
            assert!(err.contains(needle), "{args:?}: {err}");
        }
    }
    assert!(!dir.exists(), "nothing is written");
}
