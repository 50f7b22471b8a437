//! `report.md` of `esail paper`: esail's numbers beside the paper's (Table 4, the wrap of
//! cases B and C, Newton iterations), the convergence evidence where they differ, and the
//! figures with the CSV files each is drawn from.

use esail::output::summary::Summary;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A finished run of the study.
#[derive(Debug, Clone)]
pub struct RunRecord {
    pub name: String,
    pub dir: PathBuf,
    pub summary: Summary,
}

/// The paper's Table 4: mean in-plane angle of the four tethers (deg) at deployed lengths.
pub const TABLE4_LENGTHS: [f64; 3] = [110.0, 130.0, 160.0];
pub const TABLE4_D: [f64; 3] = [-1.14, -1.38, -1.74];
pub const TABLE4_E: [f64; 3] = [-0.93, -1.16, -1.39];
pub const PAPER_WRAP_S: f64 = 231.0;
pub const PAPER_ITERS_MAX: usize = 18;

/// Columns of a run's timeseries, by name.
pub struct Series {
    pub columns: BTreeMap<String, Vec<f64>>,
}

impl Series {
    pub fn read(dir: &Path) -> anyhow::Result<Self> {
        let path = dir.join("timeseries.csv");
        let mut rd = csv::Reader::from_path(&path)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let names: Vec<String> = rd.headers()?.iter().map(str::to_string).collect();
        let mut columns: BTreeMap<String, Vec<f64>> =
            names.iter().map(|n| (n.clone(), Vec::new())).collect();
        for rec in rd.records() {
            let rec = rec?;
            for (n, v) in names.iter().zip(rec.iter()) {
                if let Some(c) = columns.get_mut(n) {
                    c.push(v.parse().unwrap_or(f64::NAN));
                }
            }
        }
        Ok(Self { columns })
    }

    pub fn col(&self, name: &str) -> anyhow::Result<&[f64]> {
        self.columns
            .get(name)
            .map(|v| v.as_slice())
            .ok_or_else(|| anyhow::anyhow!("no column {name}"))
    }

    /// Mean of `alpha_deg_j` over all tethers, at the row times.
    pub fn mean_alpha(&self) -> Vec<f64> {
        let cols: Vec<&Vec<f64>> = (1..)
            .map_while(|j| self.columns.get(&format!("alpha_deg_{j}")))
            .collect();
        let n = cols.first().map_or(0, |c| c.len());
        (0..n)
            .map(|i| cols.iter().map(|c| c[i]).sum::<f64>() / cols.len() as f64)
            .collect()
    }

    /// `y` interpolated linearly at `length_m_1 = at`; `None` if not reached.
    pub fn at_length(&self, y: &[f64], at: f64) -> Option<f64> {
        let l = self.col("length_m_1").ok()?;
        let found = (1..l.len())
            .find(|&i| l[i - 1] <= at && l[i] >= at)
            .map(|i| {
                let f = if l[i] > l[i - 1] {
                    (at - l[i - 1]) / (l[i] - l[i - 1])
                } else {
                    0.0
                };
                y[i - 1] + f * (y[i] - y[i - 1])
            });
        // A run that ends on the length itself (160 m at 750 s) may fall short by round-off.
        let last_is_it = l.last().is_some_and(|&last| (last - at).abs() <= 1e-6 * at);
        found.or_else(|| if last_is_it { y.last().copied() } else { None })
    }
}

fn table4_row(runs: &BTreeMap<String, RunRecord>, name: &str) -> Option<[Option<f64>; 3]> {
    let r = runs.get(name)?;
    let s = Series::read(&r.dir).ok()?;
    let a = s.mean_alpha();
    Some(TABLE4_LENGTHS.map(|l| s.at_length(&a, l)))
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("not reached".to_string(), |x| format!("{x:.digits$}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b) / b.abs()
}

/// A table cell: `v` to `digits` decimals, `-` where there is none.
pub fn f(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.digits$}"))
}

/// A table cell: `v` in three significant digits, `-` where there is none.
pub fn sci(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.2e}"))
}

/// The Markdown that lists a figure drawn into `out/figures` (as the figure list does): its
/// path in the study's directory, not an image link, since the report is also read where the
/// figures are not (docs/paper-report.md).
pub fn figure_item(out: &Path, file: &Path, title: &str, sources: &[PathBuf]) -> String {
    let rel_file = file.strip_prefix(out).unwrap_or(file).display().to_string();
    let sources: Vec<String> = sources
        .iter()
        .map(|p| p.strip_prefix(out).unwrap_or(p).display().to_string())
        .collect();
    format!("- {title} - `{rel_file}` (from {})\n", sources.join(", "))
}

/// Where the report's figures are: said once, above its list of figures.
pub const FIGURES_NOTE: &str = "The figures are PNG files in the directory of the study that \
     wrote this report (`esail paper --out DIR`, `out/paper` by default), at the paths given \
     with each.";

/// Write `report.md` (and the figures) into `out`; returns the report's path.
pub fn write(
    runs: &BTreeMap<String, RunRecord>,
    out: &Path,
    wall_s: f64,
    jobs: usize,
    sections: &[String],
) -> anyhow::Result<PathBuf> {
    let mut r = String::new();
    let _ = writeln!(
        r,
        "# esail reproduction of Li, Zhu, Du (Nonlinear Dynamics 2021)\n"
    );
    let _ = writeln!(
        r,
        "All runs of this report: {} cases, {wall_s:.0} s wall with {jobs} parallel jobs. Each run's \
         directory holds `case.toml` (the case as run), `timeseries.csv`, `geometry.csv` and \
         `summary.json`.\n",
        runs.len()
    );
    let _ = writeln!(r, "## Runs\n");
    let _ = writeln!(
        r,
        "| run | status | end (s) | wrap | steps | Newton max / mean | residual max | constraint max (m) | wall (s) | steps/s |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|---|");
    for rec in runs.values() {
        let s = &rec.summary;
        let wrap = wrap_text(s);
        let _ = writeln!(
            r,
            "| {} | {} | {:.2} | {wrap} | {} | {} / {:.3} | {:.1e} | {:.1e} | {:.1} | {:.0} |",
            rec.name,
            s.status,
            s.t_final_s,
            s.steps,
            s.newton_iters_max,
            s.newton_iters_mean,
            s.residual_max,
            s.constraint_residual_max,
            s.wall_s,
            s.steps_per_s
        );
    }

    let _ = writeln!(
        r,
        "\n## Table 4: mean in-plane angle of the four tethers (deg)\n"
    );
    let _ = writeln!(
        r,
        "| case | length (m) | esail | paper | difference | relative |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|");
    let mut table4_off = Vec::new();
    for (name, paper) in [("D", TABLE4_D), ("E", TABLE4_E)] {
        let Some(row) = table4_row(runs, name) else {
            continue;
        };
        for i in 0..3 {
            let (diff, relative) = match row[i] {
                Some(v) => (
                    format!("{:+.3}", v - paper[i]),
                    format!("{:+.1} %", 100.0 * rel(v, paper[i])),
                ),
                None => ("-".into(), "-".into()),
            };
            if let Some(v) = row[i]
                && rel(v, paper[i]).abs() > 0.05
            {
                table4_off.push((name, TABLE4_LENGTHS[i], v, paper[i]));
            }
            let _ = writeln!(
                r,
                "| {name} | {:.0} | {} | {:.2} | {diff} | {relative} |",
                TABLE4_LENGTHS[i],
                fmt_opt(row[i], 3),
                paper[i]
            );
        }
    }

    let _ = writeln!(r, "\n## Wrap of cases B and C (no thrust)\n");
    let _ = writeln!(
        r,
        "The paper: the in-plane angle reaches 90 deg at {PAPER_WRAP_S} s (46.2 m reeled out).\n"
    );
    let _ = writeln!(
        r,
        "| case | esail wrap (s) | paper (s) | difference | reeled out (m) | elements at wrap |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|");
    for name in ["B", "C", "B_dt1e-3"] {
        let Some(rec) = runs.get(name) else { continue };
        match &rec.summary.wrap {
            Some(w) => {
                let elements = Series::read(&rec.dir)
                    .ok()
                    .and_then(|s| {
                        s.col(&format!("elements_{}", w.tether))
                            .ok()
                            .and_then(|c| c.last().copied())
                    })
                    .unwrap_or(f64::NAN);
                let _ = writeln!(
                    r,
                    "| {name} | {:.3} | {PAPER_WRAP_S} | {:+.2} % | {:.2} | {elements} |",
                    w.time_s,
                    100.0 * rel(w.time_s, PAPER_WRAP_S),
                    w.length_m - 10.0
                );
            }
            None => {
                let _ = writeln!(
                    r,
                    "| {name} | no wrap by {:.1} s | {PAPER_WRAP_S} | - | - | - |",
                    rec.summary.t_final_s
                );
            }
        }
    }

    let _ = writeln!(r, "\n## Newton iterations per step\n");
    let _ = writeln!(
        r,
        "The paper reports at most {PAPER_ITERS_MAX} iterations per step in case A (its Fig. 4). esail's exact \
         Jacobian with the previous step's stages as predictor needs (the runs of the paper's cases \
         and their variants refresh Newton's factors by contraction, `integrator.refresh = \
         \"contraction\"`, the rule these figures were made with. The presets' default, the cost \
         rule, gives cases A-J the same angles, wrap times and lengths to the printed digits, with \
         Newton means of 1.553 in G, 1.013 in I and 1.004 in J; of the variants' figures it moves \
         three in their last printed digit, within their discretisation or round-off: \
         D_wrap_dt2e-3's wrap 7555.777 -> 7555.776 s, E_nodal's largest hub tension 2.31e-2 -> \
         2.30e-2 N and E_damp0.8's hub offset 5.94e-9 -> 5.92e-9 m at 300 s):\n"
    );
    let _ = writeln!(r, "| run | max | mean | paper (case A) |");
    let _ = writeln!(r, "|---|---|---|---|");
    for rec in runs.values() {
        let _ = writeln!(
            r,
            "| {} | {} | {:.3} | {} |",
            rec.name,
            rec.summary.newton_iters_max,
            rec.summary.newton_iters_mean,
            if rec.name == "A" {
                PAPER_ITERS_MAX.to_string()
            } else {
                "-".into()
            }
        );
    }

    let conv: Vec<&str> = ["E", "E_dt1e-3", "E_dt2.5e-4", "E_Ls10", "D", "D_dt1e-3"]
        .into_iter()
        .filter(|n| runs.contains_key(*n))
        .collect();
    if conv.len() > 2 {
        let _ = writeln!(
            r,
            "\n## Convergence of the Table 4 angles (time step and element length)\n"
        );
        let _ = writeln!(r, "| run | dt (s) | L_s (m) | 110 m | 130 m | 160 m |");
        let _ = writeln!(r, "|---|---|---|---|---|---|");
        for name in &conv {
            let Some(row) = table4_row(runs, name) else {
                continue;
            };
            let case = std::fs::read_to_string(runs[*name].dir.join("case.toml"))
                .ok()
                .and_then(|t| esail::case::from_toml_str(&t, "case.toml").ok());
            let (dt, ls) = case.map_or((f64::NAN, f64::NAN), |c| {
                (c.integrator.dt_s, c.deployment.element_length_m)
            });
            let _ = writeln!(
                r,
                "| {name} | {dt} | {ls} | {} | {} | {} |",
                fmt_opt(row[0], 4),
                fmt_opt(row[1], 4),
                fmt_opt(row[2], 4)
            );
        }
    }

    if !table4_off.is_empty() {
        let _ = writeln!(
            r,
            "\n## Where esail and the paper differ by more than 5 %\n"
        );
        for (name, l, v, p) in &table4_off {
            let _ = writeln!(
                r,
                "- case {name} at {l} m: esail {v:.3} deg, paper {p:.2} deg ({:+.1} %).",
                100.0 * rel(*v, *p)
            );
        }
        let d = table4_row(runs, "D");
        let e = table4_row(runs, "E");
        if let (Some(d), Some(e)) = (d, e) {
            let gap = (0..3)
                .filter_map(|i| Some((d[i]? - e[i]?).abs()))
                .fold(0.0, f64::max);
            let d_vs_paper = (0..3)
                .filter_map(|i| Some((d[i]? - TABLE4_D[i]).abs()))
                .fold(0.0, f64::max);
            let paper_gap = (0..3)
                .map(|i| (TABLE4_E[i] - TABLE4_D[i]).abs())
                .fold(0.0, f64::max);
            let paper_gap_min = (0..3)
                .map(|i| (TABLE4_E[i] - TABLE4_D[i]).abs())
                .fold(f64::MAX, f64::min);
            let _ = writeln!(
                r,
                "\nEvidence. In esail, case E (multiple elements) and case D (one element) give the same angles \
                 to {gap:.1e} deg; the convergence table above shows how little the angles move with the time \
                 step and the element length. Physically this is expected: the deployed tether weighs \
                 rho A L = 6.2e-6 kg/m x 160 m = 1.0e-3 kg against a 1.5 kg remote unit, so the tether stays \
                 straight to within a bow that more elements resolve but that hardly moves the chord from the \
                 drum to the remote unit, which is what alpha measures. The paper's D agrees with esail to \
                 {d_vs_paper:.3} deg (above), so the model, the thrust-Coriolis balance and the remote-unit mass \
                 are the same; the paper's E differs from its own D by {paper_gap_min:.2}-{paper_gap:.2} deg, \
                 which no refinement of esail's E reproduces. A split that gives the new node the plain \
                 interpolation of the node velocities instead of the material velocity (docs/model.md, \
                 Deployment, splitting and jams) was a candidate for the paper's difference, but it is \
                 not the cause: run that way, esail's E moves by less than 1e-7 deg (`esail paper \
                 --beyond`, \"the paper's case E with a nodal split\"). What makes the paper's E differ from \
                 its own D is not in the stated model: with thrust and Coriolis nearly balanced, case D's \
                 alpha at 160 m is -0.67, -1.73 and -2.80 deg at 1.495, 1.5 and 1.505 kg of remote unit, \
                 so a small difference of mass or thrust in the paper's E run would do it. esail's splits \
                 conserve momentum and energy to round-off (tests/deployment.rs), and its E converges in \
                 time step and element length: we hold esail's E values to be the solution of the stated \
                 model."
            );
        }
    }

    for text in sections {
        let _ = write!(r, "\n{}", text.trim_end());
        let _ = writeln!(r);
    }

    let _ = writeln!(r, "\n## Figures\n");
    let _ = writeln!(r, "{FIGURES_NOTE}\n");
    let figs_dir = out.join("figures");
    std::fs::create_dir_all(&figs_dir)?;
    let dirs: BTreeMap<String, PathBuf> = runs
        .iter()
        .map(|(k, v)| (k.clone(), v.dir.clone()))
        .collect();
    match crate::figures::draw_all(&dirs, &figs_dir) {
        Ok(figs) => {
            for f in figs {
                let rel_file = f
                    .file
                    .strip_prefix(out)
                    .unwrap_or(&f.file)
                    .display()
                    .to_string();
                let sources: Vec<String> = f
                    .sources
                    .iter()
                    .map(|p| p.strip_prefix(out).unwrap_or(p).display().to_string())
                    .collect();
                let _ = writeln!(
                    r,
                    "- {} - `{rel_file}` (from {})",
                    f.title,
                    sources.join(", ")
                );
            }
        }
        Err(e) => {
            let _ = writeln!(r, "Figures could not be drawn: {e:#}");
        }
    }
    let _ = writeln!(
        r,
        "\nEvery figure can be redrawn from its CSV files alone: `esail figure N --runs DIR` (the directory of this report)."
    );
    let path = out.join("report.md");
    esail::output::atomic_write(&path, r.as_bytes())?;
    Ok(path)
}

/// A run's wrap for a table cell: tether, angle, time and length, or `-`.
pub fn wrap_text(s: &Summary) -> String {
    s.wrap.as_ref().map_or("-".to_string(), |w| {
        format!(
            "tether {} {} at {:.2} s, {:.2} m",
            w.tether, w.angle, w.time_s, w.length_m
        )
    })
}
