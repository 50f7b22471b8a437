//! `esail paper`: the paper's study (its Table 3 cases A-J, plus the convergence runs the
//! report needs) run in parallel, then the report and the figures.
//!
//! Past the paper's own tables the report has sections, one module each under `paper/`
//! (`SECTIONS`): each adds its runs to the study and writes its Markdown and figures from
//! them. A section whose runs are too long for the default study is `beyond`: it runs only
//! with `esail paper --beyond`.

pub mod beyond;
pub mod deploy;
pub mod esail;
pub mod jam;
pub mod retrieve;
pub mod run;

use crate::report::{self, RunRecord};
use ::esail::case::{self, Case};
use ::esail::output::run_dir::RunDir;
use ::esail::sim::Simulation;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone)]
pub struct Options {
    pub out: PathBuf,
    pub jobs: usize,
    /// Shorten every run to this end time (for smoke tests); `None`: the paper's 750 s.
    pub t_end: Option<f64>,
    /// Also run the time-step and element-length convergence study of the report.
    pub convergence: bool,
    /// Also run the sections marked `beyond` (long runs: to the wrap, full-length deployment).
    pub beyond: bool,
    /// Keep a run whose directory already holds a finished run of the same case (same
    /// `case.toml`) instead of running it again: to redraw the report after changing it.
    pub reuse: bool,
    /// Only the runs of these names (all when empty): to work on one section.
    pub only: Vec<String>,
    pub quiet: bool,
}

/// A section of the report past the paper's tables.
pub struct Section {
    /// Its runs are long: only with `--beyond`.
    pub beyond: bool,
    /// The runs it adds to the study: (name, case); names are unique across the study.
    pub runs: fn() -> Vec<(String, Case)>,
    /// Its Markdown (from `## Title` on), drawn from the finished runs; figures go to
    /// `out/figures`. A run it needs that is missing or failed is said in the text.
    pub write: fn(&BTreeMap<String, RunRecord>, &Path) -> anyhow::Result<String>,
}

/// The sections, in report order.
pub const SECTIONS: [&Section; 6] = [
    &jam::SECTION,
    &beyond::SECTION,
    &retrieve::SECTION,
    &deploy::SECTION_2KM,
    &deploy::SECTION_20KM,
    &esail::SECTION,
];

fn active(opts: &Options) -> impl Iterator<Item = &'static Section> + '_ {
    SECTIONS.into_iter().filter(|s| opts.beyond || !s.beyond)
}

/// Paper case `name` (A-J) as the report runs it and its variants: Newton refreshing its
/// factors by contraction, the rule the report's figures were made with. The presets refresh
/// by the fixed step's default, the cost rule, which gives the same Table 4, wrap times and
/// lengths to the printed digits, and moves only the Newton means of G, I and J
/// (BENCHMARKS.md).
pub fn paper_case(name: &str) -> Result<Case, case::CaseError> {
    let mut c = case::builtin(name)?;
    c.integrator.refresh = Some("contraction".into());
    Ok(c)
}

/// A convergence run: its name, the case it varies, and the variation.
type Variant = (&'static str, &'static str, fn(&mut Case));

/// One run of the study: a name (its directory) and its case.
pub fn plan(opts: &Options) -> Vec<(String, Case)> {
    let mut runs = Vec::new();
    for name in case::paper_names() {
        if let Ok(c) = paper_case(name) {
            runs.push((name.to_string(), c));
        }
    }
    if opts.convergence {
        let variants: [Variant; 5] = [
            ("E_dt1e-3", "E", |c| c.integrator.dt_s = 1e-3),
            ("E_dt2.5e-4", "E", |c| c.integrator.dt_s = 2.5e-4),
            ("E_Ls10", "E", |c| c.deployment.element_length_m = 10.0),
            ("D_dt1e-3", "D", |c| c.integrator.dt_s = 1e-3),
            ("B_dt1e-3", "B", |c| c.integrator.dt_s = 1e-3),
        ];
        for (name, base, edit) in variants {
            if let Ok(mut c) = paper_case(base) {
                edit(&mut c);
                c.name = name.to_string();
                c.description = format!("{} (convergence study)", c.description);
                runs.push((name.to_string(), c));
            }
        }
    }
    // Runs of the sections: the longest of the study, so they start first.
    let mut long: Vec<String> = ["J", "E", "G", "E_Ls10", "E_dt2.5e-4"]
        .map(String::from)
        .to_vec();
    for section in active(opts) {
        for (name, c) in (section.runs)() {
            long.push(name.clone());
            runs.push((name, c));
        }
    }
    if !opts.only.is_empty() {
        runs.retain(|(n, _)| opts.only.contains(n));
    }
    for (_, c) in runs.iter_mut() {
        // Snapshots for the geometry figures (a section's long run may space them wider).
        c.output.geometry_interval_s.get_or_insert(10.0);
        // Every Newton correction checked, as the report's numbers were made: unchecked
        // corrections (the default) move only digits that round-off moves (a wrap at
        // 7555.777 s of case D at dt 2e-3 s by 1 ms, which of its four like tethers wraps
        // first, run-to-run differences of 1e-8 deg; BENCHMARKS.md).
        c.integrator.unchecked_corrections.get_or_insert(0);
        if let Some(t) = opts.t_end {
            c.integrator.t_end_s = t.min(c.integrator.t_end_s);
            // A whole number of steps (validation asks for that).
            let dt = c.integrator.dt_s;
            c.output.geometry_interval_s = Some((t / 5.0 / dt).round().max(1.0) * dt);
            c.jams.retain(|j| j.time_s < t);
            for j in c.jams.iter_mut() {
                j.time_s = j.time_s.min(0.5 * t);
            }
            // Cuts move into the shortened run (at most its middle), so that a section's
            // tables on them still read one.
            for k in c.cuts.iter_mut() {
                k.time_s = k.time_s.min(0.5 * t);
            }
        }
    }
    // The longest runs first, so that the pool stays busy.
    runs.sort_by_key(|(n, _)| usize::from(!long.contains(n)));
    runs
}

/// `Err(message)` where `opts.only` names a run that this study does not have (a typo, or a
/// run of `--beyond` or of the convergence study that `opts` leaves out), listing the names
/// it has: an empty report from a typo looks like success.
pub fn check_only(opts: &Options) -> Result<(), String> {
    let names = |opts: &Options| -> Vec<String> {
        let all = Options {
            only: Vec::new(),
            t_end: None,
            ..opts.clone()
        };
        plan(&all).into_iter().map(|(n, _)| n).collect()
    };
    let here = names(opts);
    let beyond = names(&Options {
        beyond: true,
        ..opts.clone()
    });
    let convergence = names(&Options {
        convergence: true,
        ..opts.clone()
    });
    let mut sorted = here.clone();
    sorted.sort();
    for name in &opts.only {
        if here.contains(name) {
            continue;
        }
        let why = if beyond.contains(name) {
            "it is a run of --beyond"
        } else if convergence.contains(name) {
            "it is a convergence run, which --no-convergence leaves out"
        } else {
            "no run of the study has this name"
        };
        return Err(format!(
            "--only {name}: {why}; the runs are {}",
            sorted.join(", ")
        ));
    }
    Ok(())
}

/// The finished run of exactly `c` in `dir`, if there is one (for `--reuse`).
fn finished(dir: &Path, c: &Case) -> Option<RunRecord> {
    let toml = std::fs::read_to_string(dir.join("case.toml")).ok()?;
    if toml != case::to_toml(c) || !dir.join("timeseries.csv").is_file() {
        return None;
    }
    let json = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let summary: ::esail::output::summary::Summary = serde_json::from_str(&json).ok()?;
    matches!(summary.status.as_str(), "completed" | "wrapped").then(|| RunRecord {
        name: c.name.clone(),
        dir: dir.to_path_buf(),
        summary,
    })
}

fn run_one(dir: &Path, c: &Case, bar: ProgressBar, log: bool) -> anyhow::Result<RunRecord> {
    let mut sink = RunDir::create(dir, c, true)?;
    sink.set_bar(bar);
    sink.set_log(log);
    let mut sim = Simulation::new(c);
    sink.start(&sim)?;
    let outcome = sim.run(&mut sink)?;
    let summary = sink.finish(&outcome)?;
    Ok(RunRecord {
        name: c.name.clone(),
        dir: dir.to_path_buf(),
        summary,
    })
}

/// Run the study and write `report.md` and the figures into `opts.out`.
pub fn run(opts: &Options) -> anyhow::Result<PathBuf> {
    std::fs::create_dir_all(&opts.out)?;
    let runs = plan(opts);
    let multi = if opts.quiet || !std::io::stderr().is_terminal() {
        MultiProgress::with_draw_target(ProgressDrawTarget::hidden())
    } else {
        MultiProgress::new()
    };
    let started = std::time::Instant::now();
    // A queue in plan order (longest runs first) served by `jobs` worker threads.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<anyhow::Result<RunRecord>>>> =
        runs.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.clamp(1, runs.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                    let Some((name, c)) = runs.get(i) else { break };
                    let bar = multi.add(RunDir::bar_for(c, opts.quiet));
                    let log = !opts.quiet && !std::io::stderr().is_terminal();
                    let dir = opts.out.join(name);
                    let r = match opts.reuse.then(|| finished(&dir, c)).flatten() {
                        Some(rec) => Ok(rec),
                        None => run_one(&dir, c, bar, log),
                    };
                    let line = match &r {
                        Ok(rec) => format!(
                            "{name}: {} at {:.1} s, {:.0} s wall",
                            rec.summary.status, rec.summary.t_final_s, rec.summary.wall_s
                        ),
                        Err(e) => format!("{name}: could not run: {e:#}"),
                    };
                    let _ = multi.println(line);
                    if let Ok(mut slot) = slots[i].lock() {
                        *slot = Some(r);
                    }
                }
            });
        }
    });
    let records: Vec<anyhow::Result<RunRecord>> = slots
        .into_iter()
        .filter_map(|m| m.into_inner().ok().flatten())
        .collect();
    let wall = started.elapsed().as_secs_f64();
    let mut ok = BTreeMap::new();
    for r in records {
        let r = r?;
        ok.insert(r.name.clone(), r);
    }
    let sections: Vec<String> = active(opts)
        .map(|s| {
            (s.write)(&ok, &opts.out)
                .unwrap_or_else(|e| format!("A section could not be written: {e:#}\n"))
        })
        .collect();
    report::write(&ok, &opts.out, wall, opts.jobs, &sections)
}
