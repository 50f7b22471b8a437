//! Report section "Beyond the paper": cases D and E run on to the wrap (the paper only
//! extrapolates it, Table 4's 7515 m and 9104 m), with their convergence, and the paper's
//! case E re-run with the split it may have used (`deployment.split_velocity = "nodal"`).
//! The wrap runs are long: `esail paper --beyond`.

use super::Section;
use super::run::Run;
use crate::figures::{Curve, Panel, T_AXIS, render_panels};
use crate::report::{RunRecord, TABLE4_D, TABLE4_E, TABLE4_LENGTHS, f, figure_item};
use esail::case::Case;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

pub const SECTION: Section = Section {
    beyond: true,
    runs,
    write,
};

/// The paper's extrapolated wrap (Table 4): "7515" for D and "9104" for E, printed as the
/// deployed length in metres.
const PAPER_WRAP: [(&str, f64); 2] = [("D", 7515.0), ("E", 9104.0)];
/// The paper's hub tension of case E (its Fig. 12): between 0 and this, with slack.
const PAPER_E_HUB_TENSION_MAX_N: f64 = 0.2;
/// Far past any wrap: the run ends at the wrap.
const T_WRAP_END_S: f64 = 30_000.0;
/// Deployed lengths (m) at which the wrap runs' mean angle is tabulated (Table 4's 1600 m
/// estimate among them).
const LONG_LENGTHS: [f64; 4] = [160.0, 500.0, 1000.0, 1600.0];

/// A wrap run: its name, the case it starts from, what it changes, and that change in words.
type Variant = (&'static str, &'static str, fn(&mut Case), &'static str);

const WRAP_RUNS: [Variant; 8] = [
    (
        "D_wrap",
        "D",
        |c| d_wrap(c, 1e-6),
        "adaptive, rtol 1e-6, rows every 10 s",
    ),
    (
        "D_wrap_rtol1e-7",
        "D",
        |c| d_wrap(c, 1e-7),
        "adaptive, rtol 1e-7, rows every 10 s",
    ),
    (
        "D_wrap_dt2e-3",
        "D",
        |c| c.integrator.dt_s = 2e-3,
        "fixed dt 2e-3 s",
    ),
    (
        "E_wrap_max8",
        "E",
        |c| {
            e_wrap(c, 1e-6, 8);
        },
        "adaptive, rtol 1e-6, at most 8 elements",
    ),
    (
        "E_wrap_max16",
        "E",
        |c| {
            e_wrap(c, 1e-6, 16);
        },
        "adaptive, rtol 1e-6, at most 16 elements",
    ),
    (
        "E_wrap_max8_rtol1e-7",
        "E",
        |c| {
            e_wrap(c, 1e-7, 8);
        },
        "adaptive, rtol 1e-7, at most 8 elements",
    ),
    (
        "E_wrap_max8_Ls10",
        "E",
        |c| {
            e_wrap(c, 1e-6, 8);
            c.deployment.element_length_m = 10.0;
        },
        "adaptive, rtol 1e-6, at most 8 elements, L_s 10 m",
    ),
    (
        "E_wrap_max8_damp0.8",
        "E",
        |c| {
            e_wrap(c, 1e-6, 8);
            c.tether.axial_damping = E_WRAP_DAMPING;
        },
        "adaptive, rtol 1e-6, at most 8 elements, axial damping 0.8 of critical",
    ),
];

/// The split comparison: case E (the default, material split) against a nodal split.
const NODAL: &str = "E_nodal";

/// Axial damping of the one damped E run to the wrap (fraction of critical): what physical
/// dissipation of the elements' axial ringing changes against the paper's undamped tether.
const E_WRAP_DAMPING: f64 = -0.8;

fn adaptive(c: &mut Case, rtol: f64) {
    c.integrator.step = "adaptive".into();
    c.integrator.rtol = rtol;
}

/// Steps end on output rows: with the paper's 0.5 s rows D's adaptive step is capped by them
/// and rtol would not matter; 10 s rows leave it to the error control.
fn d_wrap(c: &mut Case, rtol: f64) {
    adaptive(c, rtol);
    c.output.interval_s = 10.0;
}

fn e_wrap(c: &mut Case, rtol: f64, max_elements: usize) {
    adaptive(c, rtol);
    c.deployment.max_elements = Some(max_elements);
}

fn runs() -> Vec<(String, Case)> {
    let mut out = Vec::new();
    for (name, base, edit, what) in WRAP_RUNS {
        if let Ok(mut c) = super::paper_case(base) {
            c.integrator.t_end_s = T_WRAP_END_S;
            edit(&mut c);
            c.name = name.into();
            c.description = format!("{}, run to the wrap ({what})", c.description);
            out.push((name.to_string(), c));
        }
    }
    if let Ok(mut c) = super::paper_case("E") {
        c.deployment.split_velocity = Some("nodal".into());
        c.name = NODAL.into();
        c.description = format!("{}, nodal split velocity", c.description);
        out.push((NODAL.to_string(), c));
    }
    out
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b) / b.abs()
}

/// The wrap of a run: (time, tether length, elements of the wrapping tether).
fn wrap(run: &Run) -> Option<(f64, f64, f64)> {
    let w = run.record.summary.wrap.as_ref()?;
    let elements = run
        .col(&format!("elements_{}", w.tether))
        .last()
        .copied()
        .unwrap_or(f64::NAN);
    Some((w.time_s, w.length_m, elements))
}

fn write(runs: &BTreeMap<String, RunRecord>, out: &Path) -> anyhow::Result<String> {
    let mut r = String::new();
    let figs = out.join("figures");
    std::fs::create_dir_all(&figs)?;
    let _ = writeln!(
        r,
        "## Beyond the paper: cases D and E to the wrap\n\n\
         The paper stops at 160 m and extrapolates the wrap (Table 4: alpha = -90 deg at \
         \"7515\" m in case D and \"9104\" m in case E; -19.00 and -15.79 deg at 1600 m). esail \
         runs D and E on until tether 1's in-plane angle passes 90 deg, with the adaptive step \
         (`integrator.step = \"adaptive\"`) and, for E, a bounded mesh \
         (`deployment.max_elements`: beyond it a split first merges the two shortest adjacent \
         elements away from the drum). The tethers are undamped, the paper's model; one E run adds \
         axial damping of {} of critical (`tether.axial_damping = {}`) to show what physical \
         dissipation of the elements' axial ringing changes, and the table below shows what that \
         damping does to E's angles over the paper's 750 s. Each run is `esail run --case D` (or \
         `E`) with `--set integrator.t_end_s=30000` and the settings in its row, e.g. \
         `--set integrator.step='\"adaptive\"' --set deployment.max_elements=8`. \
         `esail paper --beyond` runs them.\n",
        -E_WRAP_DAMPING, E_WRAP_DAMPING
    );
    // What the damping does to E where the paper has numbers.
    let e_runs: Vec<(&str, Run)> = ["E", "E_damp0.1", "E_damp0.8"]
        .into_iter()
        .filter_map(|n| Some((n, Run::read(runs, n)?)))
        .collect();
    if e_runs.len() > 1 {
        let _ = writeln!(
            r,
            "The damping against the paper's E (fixed step, 750 s; the case J section's runs): \
             mean in-plane angle (deg) at Table 4's lengths.\n"
        );
        let _ = writeln!(r, "| run | 110 m | 130 m | 160 m |");
        let _ = writeln!(r, "|---|---|---|---|");
        for (name, run) in &e_runs {
            let a = run.s.mean_alpha();
            let v = TABLE4_LENGTHS.map(|l| run.s.at_length(&a, l));
            let _ = writeln!(
                r,
                "| {name} | {} | {} | {} |",
                f(v[0], 4),
                f(v[1], 4),
                f(v[2], 4)
            );
        }
        let _ = writeln!(r);
    }
    let _ = writeln!(
        r,
        "| run | settings | wrap (s) | tether length at wrap (m) | reeled out (m) | elements at wrap | steps | rejected | wall (s) |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|");
    let mut wraps: BTreeMap<&str, (f64, f64, f64)> = BTreeMap::new();
    for (name, _, _, what) in WRAP_RUNS {
        let Some(run) = Run::read(runs, name) else {
            let _ = writeln!(r, "| {name} | {what} | not run | - | - | - | - | - | - |");
            continue;
        };
        let s = &run.record.summary;
        match wrap(&run) {
            Some((t, l, el)) => {
                wraps.insert(name, (t, l, el));
                let _ = writeln!(
                    r,
                    "| {name} | {what} | {t:.3} | {l:.3} | {:.3} | {el} | {} | {} | {:.0} |",
                    l - run.case.tether.initial_length_m,
                    s.steps,
                    s.rejected_steps,
                    s.wall_s
                );
            }
            None => {
                let _ = writeln!(
                    r,
                    "| {name} | {what} | no wrap ({} at {:.1} s) | - | - | - | {} | {} | {:.0} |",
                    s.status, s.t_final_s, s.steps, s.rejected_steps, s.wall_s
                );
            }
        }
    }

    // Convergence: each refinement against its base run.
    let refinements = [
        ("D_wrap_rtol1e-7", "D_wrap", "rtol 1e-6 -> 1e-7"),
        ("D_wrap_dt2e-3", "D_wrap", "adaptive -> fixed dt 2e-3 s"),
        ("E_wrap_max16", "E_wrap_max8", "at most 8 -> 16 elements"),
        ("E_wrap_max8_rtol1e-7", "E_wrap_max8", "rtol 1e-6 -> 1e-7"),
        ("E_wrap_max8_Ls10", "E_wrap_max8", "L_s 20 -> 10 m"),
        (
            "E_wrap_max8_damp0.8",
            "E_wrap_max8",
            "axial damping 0 -> 0.8 of critical",
        ),
        ("E_wrap_max8", "D_wrap", "case D -> case E"),
    ];
    let _ = writeln!(
        r,
        "\nConvergence: each change against the run it refines.\n"
    );
    let _ = writeln!(
        r,
        "| change | runs | wrap time change (relative) | wrap length change (relative) |"
    );
    let _ = writeln!(r, "|---|---|---|---|");
    for (fine, coarse, what) in refinements {
        if let (Some(a), Some(b)) = (wraps.get(fine), wraps.get(coarse)) {
            let _ = writeln!(
                r,
                "| {what} | {coarse} -> {fine} | {:+.4} s ({:+.1e}) | {:+.4} m ({:+.1e}) |",
                a.0 - b.0,
                rel(a.0, b.0),
                a.1 - b.1,
                rel(a.1, b.1)
            );
        }
    }

    // The paper's numbers read both ways.
    let _ = writeln!(
        r,
        "\nThe paper's wrap figures, read as metres (its label) and as seconds:\n"
    );
    let _ = writeln!(
        r,
        "| case | paper | esail run | esail length (m) | paper as metres | esail wrap (s) | paper as seconds |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|");
    for ((case, paper), name) in PAPER_WRAP.into_iter().zip(["D_wrap", "E_wrap_max8"]) {
        if let Some((t, l, _)) = wraps.get(name) {
            let _ = writeln!(
                r,
                "| {case} | {paper:.0} | {name} | {l:.1} | {:+.1} % (esail / paper = {:.3}) | {t:.2} | {:+.2} % |",
                100.0 * rel(*l, paper),
                l / paper,
                100.0 * rel(*t, paper)
            );
        }
    }

    if let (Some(d), Some(e), Some(dr)) = (
        wraps.get("D_wrap"),
        wraps.get("E_wrap_max8"),
        Run::read(runs, "D_wrap"),
    ) {
        let (pd, pe) = (PAPER_WRAP[0].1, PAPER_WRAP[1].1);
        let (l0, v) = (
            dr.case.tether.initial_length_m,
            dr.case.deployment.speed_mps,
        );
        let as_seconds = rel(d.0, pd).abs() < 0.01 && (pd / d.1 - 1.0).abs() > 0.5;
        let _ = writeln!(
            r,
            "\nReading. esail's D wraps at {:.1} s with {:.0} m of tether and its E at {:.1} s with \
             {:.0} m: E wraps with D to {:.3} s, as it follows D to 160 m. Read as metres, the \
             paper's {pd:.0} and {pe:.0} are {:.1} and {:.1} times esail's lengths (the paper \
             extrapolated from 160 m; at {v} m/s, {pd:.0} m would take {:.0} s). Read as seconds, \
             the paper's {pd:.0} is esail's D wrap time to {:+.2} %, and its {pe:.0} is {:+.1} % \
             off esail's E. {}",
            d.0,
            d.1,
            e.0,
            e.1,
            (e.0 - d.0).abs(),
            pd / d.1,
            pe / e.1,
            (pd - l0) / v,
            100.0 * rel(d.0, pd),
            100.0 * rel(e.0, pe),
            if as_seconds {
                "So the paper's D figure reads best as the wrap time, labelled as a length; its E \
                 figure matches neither reading, and esail finds no difference between D and E \
                 to the wrap."
            } else {
                "Neither reading matches esail to 1 %."
            }
        );
    }

    // The mean angle on the way there.
    let long: Vec<(&str, Run)> = ["D_wrap", "E_wrap_max8", "E_wrap_max16"]
        .into_iter()
        .filter_map(|n| Some((n, Run::read(runs, n)?)))
        .collect();
    if !long.is_empty() {
        let _ = writeln!(
            r,
            "\nMean in-plane angle of the four tethers (deg) against tether 1's length; the \
             paper's 1600 m column is its estimate (D -19.00, E -15.79):\n"
        );
        let head: Vec<String> = LONG_LENGTHS.iter().map(|l| format!("{l:.0} m")).collect();
        let _ = writeln!(r, "| run | {} |", head.join(" | "));
        let _ = writeln!(r, "|---|{}", "---|".repeat(LONG_LENGTHS.len()));
        for (name, run) in &long {
            let a = run.s.mean_alpha();
            let cells: Vec<String> = LONG_LENGTHS
                .iter()
                .map(|l| {
                    run.s
                        .at_length(&a, *l)
                        .map_or("wrapped before".into(), |v| format!("{v:.3}"))
                })
                .collect();
            let _ = writeln!(r, "| {name} | {} |", cells.join(" | "));
        }
        let file = figs.join("beyond_wrap_DE.png");
        let mut alpha = Panel::new(
            "in-plane libration angle α₁ to the wrap".into(),
            "deployed length p_N − p_1, tether 1 (m)",
            "α₁ (deg)",
        );
        let mut elements = Panel::new(
            "elements of tether 1".into(),
            "deployed length p_N − p_1, tether 1 (m)",
            "elements",
        );
        let mut dt = Panel::new("adaptive step".into(), T_AXIS, "dt (s)").log_y();
        let mut sources = Vec::new();
        for (k, (name, run)) in long.iter().enumerate() {
            let l = run.col("length_m_1");
            alpha
                .curves
                .push(Curve::new(l, run.col("alpha_deg_1"), name.to_string(), k));
            elements
                .curves
                .push(Curve::new(l, run.col("elements_1"), name.to_string(), k));
            dt.curves
                .push(Curve::new(run.t(), run.col("dt_s"), name.to_string(), k));
            sources.push(run.record.dir.join("timeseries.csv"));
        }
        let title = "Cases D and E run to the wrap";
        render_panels(&file, (1400, 1100), title, (3, 1), &[alpha, elements, dt])?;
        let _ = writeln!(r, "\n{}", figure_item(out, &file, title, &sources));
    }

    write_nodal(&mut r, runs, out)?;
    Ok(r)
}

/// Share of rows after `from` at which `col` is zero (slack), and its min and max there.
fn tension_stats(run: &Run, col: &str, from: f64) -> (f64, f64, f64) {
    let v: Vec<f64> = run
        .t()
        .iter()
        .zip(run.col(col))
        .filter(|(t, v)| **t >= from && v.is_finite())
        .map(|(_, v)| *v)
        .collect();
    let slack = v.iter().filter(|x| **x <= 0.0).count() as f64 / v.len().max(1) as f64;
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (slack, lo, hi)
}

fn write_nodal(
    r: &mut String,
    runs: &BTreeMap<String, RunRecord>,
    out: &Path,
) -> anyhow::Result<()> {
    let _ = writeln!(
        r,
        "\n## Beyond the paper: the paper's case E with a nodal split\n\n\
         The report above holds esail's E to be right; this run tests whether the paper's split could explain its E. \
         `deployment.split_velocity = \"nodal\"` gives a new node the plain interpolation of its \
         two neighbours' velocities, without the material-velocity term (docs/model.md, Deployment, splitting and jams). \
         Run: `esail run --case E --set deployment.split_velocity='\"nodal\"'`.\n"
    );
    let (Some(e), Some(n)) = (Run::read(runs, "E"), Run::read(runs, NODAL)) else {
        let _ = writeln!(r, "Case E or {NODAL} was not run.");
        return Ok(());
    };
    let d = Run::read(runs, "D");
    let row = |run: &Run| {
        let a = run.s.mean_alpha();
        TABLE4_LENGTHS.map(|l| run.s.at_length(&a, l))
    };
    let _ = writeln!(
        r,
        "| run | 110 m | 130 m | 160 m | tension at hub, tether 1 (N): min | max | slack rows | splits |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|");
    // Tensions after the first split (one element before it, in E and in D alike).
    let first_split = e
        .t()
        .iter()
        .zip(e.col("elements_1"))
        .find(|(_, n)| **n > 1.0)
        .map_or(0.0, |(t, _)| *t);
    let mut nodal_row = [None; 3];
    let mut nodal_t = (0.0, 0.0, 0.0);
    for (name, run) in [("E (material)", &e), ("E_nodal", &n)] {
        let a = row(run);
        let (slack, lo, hi) = tension_stats(run, "tension_hub_n_1", first_split);
        if name == "E_nodal" {
            nodal_row = a;
            nodal_t = (slack, lo, hi);
        }
        let _ = writeln!(
            r,
            "| {name} | {} | {} | {} | {lo:.2e} | {hi:.2e} | {:.1} % | {} |",
            f(a[0], 3),
            f(a[1], 3),
            f(a[2], 3),
            100.0 * slack,
            run.record.summary.splits
        );
    }
    let _ = writeln!(
        r,
        "| paper E | {:.2} | {:.2} | {:.2} | 0 | {PAPER_E_HUB_TENSION_MAX_N} | slack | - |",
        TABLE4_E[0], TABLE4_E[1], TABLE4_E[2]
    );
    let _ = writeln!(
        r,
        "| paper D | {:.2} | {:.2} | {:.2} | - | - | - | - |",
        TABLE4_D[0], TABLE4_D[1], TABLE4_D[2]
    );
    let _ = writeln!(
        r,
        "\n(Tension statistics from the first split of tether 1, at {first_split:.1} s, to 750 s.)\n"
    );

    // The verdict from the numbers.
    let gaps: Vec<f64> = (0..3)
        .filter_map(|i| Some(rel(nodal_row[i]?, TABLE4_E[i])))
        .collect();
    let moved: Vec<f64> = {
        let m = row(&e);
        (0..3).filter_map(|i| Some(nodal_row[i]? - m[i]?)).collect()
    };
    let angles_match = gaps.len() == 3 && gaps.iter().all(|g| g.abs() <= 0.05);
    let (slack, lo, hi) = nodal_t;
    let tension_match = slack > 0.0 && lo >= 0.0 && hi <= PAPER_E_HUB_TENSION_MAX_N;
    let fmt_list = |v: &[f64], k: f64, d: usize, unit: &str| {
        v.iter()
            .map(|x| format!("{:+.d$}{unit}", k * x))
            .collect::<Vec<_>>()
            .join(" / ")
    };
    let _ = writeln!(
        r,
        "Result: the nodal split moves E's angles by {} deg at 110 / 130 / 160 m; against the \
         paper's E they are off by {}. {} The nodal run's hub tension ranges {lo:.2e} to \
         {hi:.2e} N and is slack at {:.1} % of the rows: {}",
        moved
            .iter()
            .map(|x| format!("{x:+.1e}"))
            .collect::<Vec<_>>()
            .join(" / "),
        fmt_list(&gaps, 100.0, 1, " %"),
        if angles_match {
            "So the nodal split reproduces the paper's Table 4 for E to 5 %."
        } else {
            "So the nodal split does not reproduce the paper's Table 4 for E (5 % asked)."
        },
        100.0 * slack,
        if tension_match {
            "like the paper's 0 to 0.2 N with slack."
        } else {
            "not the paper's picture of 0 to 0.2 N with slack."
        }
    );
    if let Some(d) = &d {
        let dr = row(d);
        let dn: Vec<f64> = (0..3)
            .filter_map(|i| Some(nodal_row[i]? - dr[i]?))
            .collect();
        let _ = writeln!(
            r,
            "\nFor scale: the nodal E differs from D by {} deg; the paper's E differs from its D by \
             {} deg.",
            dn.iter()
                .map(|x| format!("{x:+.1e}"))
                .collect::<Vec<_>>()
                .join(" / "),
            (0..3)
                .map(|i| format!("{:+.2}", TABLE4_E[i] - TABLE4_D[i]))
                .collect::<Vec<_>>()
                .join(" / ")
        );
    }

    let file = out.join("figures").join("beyond_nodal_E.png");
    let mut alpha = Panel::new(
        "in-plane libration angle α₁".into(),
        "deployed length p_N − p_1, tether 1 (m)",
        "α₁ (deg)",
    );
    let mut tension = Panel::new("tension at the hub, tether 1".into(), T_AXIS, "tension (N)");
    let mut sources = Vec::new();
    let mut all: Vec<(&str, &Run)> = vec![("E (material split)", &e), ("E_nodal", &n)];
    if let Some(d) = &d {
        all.push(("D (one element)", d));
    }
    for (k, (label, run)) in all.iter().enumerate() {
        alpha.curves.push(Curve::new(
            run.col("length_m_1"),
            run.col("alpha_deg_1"),
            label.to_string(),
            k,
        ));
        tension.curves.push(Curve::new(
            run.t(),
            run.col("tension_hub_n_1"),
            label.to_string(),
            k,
        ));
        sources.push(run.record.dir.join("timeseries.csv"));
    }
    let title = "Case E with the material and the nodal split velocity";
    render_panels(&file, (1400, 800), title, (2, 1), &[alpha, tension])?;
    let _ = writeln!(r, "\n{}", figure_item(out, &file, title, &sources));
    Ok(())
}
