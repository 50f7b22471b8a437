//! The figures: their axes and legends, and the paper's figures and `esail plot`'s panels
//! drawn from small synthetic run directories.

use super::*;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];
const TETHERS: usize = 4;

/// A fresh, empty directory under the system temp dir.
fn scratch(name: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    let dir = std::env::temp_dir().join(format!(
        "esail-figures-{name}-{}-{nanos}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The header the run writer produces, less the column `skip`: the figures must read what
/// `esail run` writes.
fn header(skip: Option<&str>) -> String {
    esail::columns::timeseries(TETHERS, false, false)
        .split(',')
        .filter(|c| Some(*c) != skip)
        .collect::<Vec<_>>()
        .join(",")
}

/// A timeseries with `rows` rows; `k` varies the curves between cases. Contains a NaN, `0e0`
/// and exponent notation, as the writer produces. `skip` leaves one column out.
fn timeseries(k: usize, rows: usize, skip: Option<&str>) -> String {
    let mut s = header(skip);
    s.push('\n');
    let kf = k as f64;
    let v_deploy = 0.1 + 0.05 * kf;
    for r in 0..rows {
        let t = 5.0 * r as f64;
        let mut vals: Vec<(String, String)> = vec![
            ("t_s".into(), format!("{t}")),
            (
                "omega_x_degps".into(),
                format!("{:e}", 1.141e-5 + 1e-9 * t.sin()),
            ),
            ("omega_y_degps".into(), "0e0".into()),
            (
                "omega_z_degps".into(),
                format!("{:e}", 0.48 - 1e-4 * (0.1 * t).cos()),
            ),
            ("roll_deg".into(), format!("{:e}", 1e-3 * t)),
            ("pitch_deg".into(), "0e0".into()),
            ("yaw_deg".into(), format!("{:e}", 0.48 * t)),
            ("hub_x_m".into(), format!("{:e}", 1e-3 * kf * t)),
            ("hub_y_m".into(), "0e0".into()),
            ("hub_z_m".into(), "0e0".into()),
            ("hub_vx_mps".into(), format!("{:e}", 1e-3 * kf)),
            ("hub_vy_mps".into(), "0e0".into()),
            ("hub_vz_mps".into(), "0e0".into()),
        ];
        for j in 1..=TETHERS {
            let jf = j as f64;
            let len = 10.0 + v_deploy * t;
            let alpha = if r == 3 {
                f64::NAN
            } else {
                -0.01 * (1.0 + 0.1 * kf) * len + 0.2 * (0.3 * t + jf).sin()
            };
            for (c, v) in [
                ("length_m", format!("{len}")),
                ("elements", format!("{}", 1 + (len / 33.0) as usize)),
                ("alpha_deg", format!("{alpha:e}")),
                ("beta_deg", format!("{:e}", 1e-4 * (0.2 * t).sin())),
                (
                    "tension_hub_n",
                    format!("{:e}", (0.1 + 0.1 * (0.5 * t + kf).sin()).max(0.0)),
                ),
                (
                    "tension_tip_n",
                    format!("{:e}", 0.05 + 0.01 * (0.7 * t).cos()),
                ),
                (
                    "ru_spin_degps",
                    format!("{:e}", 0.48 - 0.002 * kf * len / 10.0),
                ),
                ("drum_force_n", format!("{:e}", 0.02 * jf)),
                ("thrust_n", format!("{:e}", 0.005 * kf)),
                ("ru_vx_mps", format!("{:e}", -0.1 * jf)),
                ("ru_vy_mps", format!("{:e}", 0.1 * jf)),
                ("ru_vz_mps", "0e0".to_string()),
            ] {
                vals.push((format!("{c}_{j}"), v));
            }
        }
        for (c, v) in [
            ("newton_iters_max", format!("{}", 6 + (r % 5))),
            (
                "newton_residual_max",
                format!("{:e}", 1e-12 * (1.0 + r as f64)),
            ),
            ("constraint_residual_m", "1.5e-14".to_string()),
            ("anchor_residual_m", "0e0".to_string()),
            ("material_residual_m", "2e-15".to_string()),
            ("energy_j", format!("{:e}", 100.0 + 0.01 * t)),
            ("angular_momentum_x_kgm2ps", "0e0".to_string()),
            ("angular_momentum_y_kgm2ps", "0e0".to_string()),
            ("angular_momentum_z_kgm2ps", "3.2e3".to_string()),
            ("dt_s", "5e-4".to_string()),
            ("jacobi_j", format!("{:e}", 100.0 - 0.01 * t)),
        ] {
            vals.push((c.to_string(), v));
        }
        let line: Vec<String> = vals
            .into_iter()
            .filter(|(c, _)| Some(c.as_str()) != skip)
            .map(|(_, v)| v)
            .collect();
        s.push_str(&line.join(","));
        s.push('\n');
    }
    s
}

/// Snapshots of four bending tethers with 4 nodes each.
fn geometry(snapshots: usize) -> String {
    let mut s = String::from("t_s,tether,node,x_m,y_m,z_m,p_m,tension_n\n");
    for i in 0..snapshots {
        let t = 10.0 * i as f64;
        let len = 10.0 + 0.2 * t;
        for j in 1..=TETHERS {
            let phi = std::f64::consts::FRAC_PI_2 * (j - 1) as f64;
            for n in 1..=4 {
                let f = (n - 1) as f64 / 3.0;
                let r = 2.0 + f * len;
                let lag = -0.02 * f * f * len / 10.0;
                let (x, y) = (r * (phi + lag).cos(), r * (phi + lag).sin());
                let tension = if n == 4 { 0.0 } else { 0.05 };
                writeln!(s, "{t},{j},{n},{x:e},{y:e},0e0,{:e},{tension:e}", f * len).unwrap();
            }
        }
    }
    s
}

/// Run directories for `cases`, with geometry for those in `with_geometry`.
fn make_runs(root: &Path, cases: &str, with_geometry: &str) -> BTreeMap<String, PathBuf> {
    let mut runs = BTreeMap::new();
    for (k, c) in cases.chars().enumerate() {
        let dir = root.join(format!("case_{c}"));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("timeseries.csv"), timeseries(k, 40, None)).unwrap();
        if with_geometry.contains(c) {
            std::fs::write(dir.join("geometry.csv"), geometry(12)).unwrap();
        }
        runs.insert(c.to_string(), dir);
    }
    runs
}

fn assert_png(path: &Path) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.starts_with(&PNG_SIGNATURE),
        "{} is not a PNG",
        path.display()
    );
    assert!(
        bytes.len() > 20_000,
        "{} is suspiciously small ({} bytes)",
        path.display(),
        bytes.len()
    );
}

#[test]
fn draw_all_draws_every_figure_from_all_cases() {
    let root = scratch("all");
    let runs = make_runs(&root, "ABCDEFGHIJ", "BCDEJ");
    let out = root.join("figures");
    let figs: Vec<Figure> = draw_all(&runs, &out).unwrap();
    let numbers: Vec<u32> = figs.iter().map(|f| f.number).collect();
    assert_eq!(numbers, (4..=14).collect::<Vec<_>>());
    for f in &figs {
        let name = f.file.file_name().unwrap().to_str().unwrap();
        assert!(
            name.starts_with(&format!("fig{:02}_", f.number)) && name.ends_with(".png"),
            "{name}"
        );
        assert!(f.file.starts_with(&out));
        assert_png(&f.file);
        assert!(
            f.title.contains(&format!("Fig. {}", f.number)),
            "{}",
            f.title
        );
        assert!(!f.sources.is_empty());
        assert!(f.sources.iter().all(|s| s.is_file()), "{:?}", f.sources);
    }
    // No temporary files left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    // Figs. 11 and 12 compare E with every case of F-I present; geometry figures cite it.
    let f11 = &figs[11 - 4];
    assert_eq!(f11.sources.len(), 5);
    let f14 = &figs[14 - 4];
    assert!(f14.sources.iter().all(|s| s.ends_with("geometry.csv")));
    // ESAIL_KEEP_FIGURES=1 keeps the PNGs for a look.
    if std::env::var_os("ESAIL_KEEP_FIGURES").is_some() {
        eprintln!("figures kept in {}", out.display());
    } else {
        std::fs::remove_dir_all(&root).ok();
    }
}

#[test]
fn geometry_figures_need_geometry_csv() {
    let root = scratch("nogeom");
    let runs = make_runs(&root, "BC", "B");
    let out = root.join("figures");
    let err = draw(7, &runs, &out).unwrap_err();
    assert!(format!("{err:#}").contains("geometry.csv"), "{err:#}");
    // draw_all skips Fig. 7 silently and draws Fig. 8.
    let figs = draw_all(&runs, &out).unwrap();
    assert_eq!(figs.iter().map(|f| f.number).collect::<Vec<_>>(), vec![8]);
    assert_png(&figs[0].file);
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn missing_column_is_an_error_naming_it() {
    let root = scratch("nocol");
    let dir = root.join("case_A");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("timeseries.csv"),
        timeseries(0, 10, Some("newton_residual_max")),
    )
    .unwrap();
    let runs = BTreeMap::from([("A".to_string(), dir)]);
    let out = root.join("figures");
    let err = draw(4, &runs, &out).unwrap_err();
    assert!(
        format!("{err:#}").contains("`newton_residual_max`"),
        "{err:#}"
    );
    // draw_all reports it too, after drawing what it can (Figs. 5 and 6 need no residual).
    let err = draw_all(&runs, &out).unwrap_err();
    assert!(
        format!("{err:#}").contains("`newton_residual_max`"),
        "{err:#}"
    );
    assert!(out.join("fig05_hub_rates_caseA.png").is_file());
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn missing_cases_and_unknown_numbers_are_errors() {
    let root = scratch("nocase");
    let runs = make_runs(&root, "AE", "");
    let out = root.join("figures");
    for n in [7, 8, 9, 10, 11, 12, 13, 14] {
        assert!(draw(n, &runs, &out).is_err(), "Fig. {n}");
    }
    for n in [0, 3, 15] {
        assert!(draw(n, &runs, &out).is_err(), "Fig. {n}");
    }
    let figs = draw_all(&runs, &out).unwrap();
    assert_eq!(
        figs.iter().map(|f| f.number).collect::<Vec<_>>(),
        vec![4, 5, 6]
    );
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn parametric_figures_draw_the_cases_present() {
    let root = scratch("param");
    let runs = make_runs(&root, "EG", "");
    let out = root.join("figures");
    let f = draw(12, &runs, &out).unwrap();
    assert_eq!(f.number, 12);
    assert_eq!(f.sources.len(), 2);
    assert!(f.title.contains("E, G"), "{}", f.title);
    assert_png(&f.file);
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn empty_and_torn_timeseries_still_draw() {
    let root = scratch("torn");
    let dir = root.join("case_A");
    std::fs::create_dir_all(&dir).unwrap();
    // Header only: the figures are drawn with empty axes.
    std::fs::write(dir.join("timeseries.csv"), format!("{}\n", header(None))).unwrap();
    let runs = BTreeMap::from([("A".to_string(), dir.clone())]);
    let out = root.join("figures");
    assert_eq!(draw_all(&runs, &out).unwrap().len(), 3);
    // A last line torn by a run still writing is ignored.
    let mut ts = timeseries(0, 10, None);
    ts.push_str("50,1.1e-5,0e0,0.4");
    std::fs::write(dir.join("timeseries.csv"), ts).unwrap();
    assert_png(&draw(5, &runs, &out).unwrap().file);
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn plot_draws_one_run_and_names_a_missing_column() {
    let root = scratch("plot");
    let run = root.join("run");
    std::fs::create_dir_all(&run).unwrap();
    std::fs::write(run.join("timeseries.csv"), timeseries(0, 20, None)).unwrap();
    let file = root.join("sub/one.png");
    assert_eq!(plot_run(&run, &file).unwrap(), file);
    assert_png(&file);
    std::fs::write(
        run.join("timeseries.csv"),
        timeseries(0, 20, Some("newton_iters_max")),
    )
    .unwrap();
    let err = plot_run(&run, &file).unwrap_err();
    assert!(format!("{err:#}").contains("`newton_iters_max`"), "{err:#}");
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn figure_out_png_writes_that_file() {
    let root = scratch("figure-out");
    std::fs::create_dir_all(root.join("A")).unwrap();
    std::fs::write(root.join("A/timeseries.csv"), timeseries(0, 40, None)).unwrap();
    crate::figure(5, &root, Some(root.join("x.png"))).unwrap();
    assert_png(&root.join("x.png"));
    assert!(!root.join("fig05_hub_rates_caseA.png").exists());
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn a_sliver_of_an_axis_is_labelled_from_an_offset() {
    // The hub's x rate: 1.141e-5 deg/s give or take 1e-12.
    let o = axis_offset(1.141e-5 - 1e-12, 1.141e-5 + 1e-12).unwrap();
    assert_eq!(offset_text(o), "1.141e-5");
    let ticks = tick_formatter(-1e-12, 1e-12);
    assert!(ticks(&5e-13).len() <= 8, "{}", ticks(&5e-13));
    // A range that is not a sliver keeps its own values.
    assert_eq!(axis_offset(0.0, 0.48), None);
    assert_eq!(axis_offset(-2.0, 3.0), None);
}

#[test]
fn many_curves_list_a_few_in_the_legend() {
    assert_eq!(legend_entries(4), 4);
    assert!((0..4).all(|k| in_legend(k, 4)));
    assert_eq!(legend_entries(100), 5);
    let listed: Vec<usize> = (0..100).filter(|&k| in_legend(k, 100)).collect();
    assert_eq!(listed, [0, 1, 2, 99]);
}

#[test]
fn curves_alike_get_line_styles_of_their_own() {
    let styles: Vec<_> = (0..4)
        .map(|k| {
            let c = Curve::styled(&[0.0], &[0.0], String::new(), k);
            (c.width, c.dash)
        })
        .collect();
    for (i, a) in styles.iter().enumerate() {
        assert!(!styles[..i].contains(a), "style {i} repeats");
    }
}
