//! `esail`: command-line front end. Exit codes: 0 completed (or wrapped), 1 numerical failure
//! (or an output that could not be written), 2 bad input.

use clap::{Parser, Subcommand};
use esail::case::{self, CaseSource};
use esail::output::run_dir::RunDir;
use esail::output::summary::Summary;
use esail::sim::Simulation;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "esail",
    version,
    about = "Radial deployment of E-sail tethers (Li, Zhu, Du 2021)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case: a built-in (`--case A`) or a TOML file.
    Run {
        /// Case file.
        file: Option<PathBuf>,
        /// Built-in case name (see `esail cases`).
        #[arg(long, conflicts_with = "file")]
        case: Option<String>,
        /// Output directory (default `out/<name>`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a case key by its dotted path, e.g. `--set tether.density_kgpm3=1.44`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Continue a stopped run from the last checkpoint in its output directory.
    Resume {
        dir: PathBuf,
        #[arg(long, short)]
        quiet: bool,
    },
    /// The paper's study: cases A-J (and a convergence study) in parallel, then
    /// `report.md` and the figures.
    Paper {
        /// Output directory.
        #[arg(long, default_value = "out/paper")]
        out: PathBuf,
        /// Parallel runs (default: the number of cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Shorten every run to this end time (s), for a quick look.
        #[arg(long)]
        t_end: Option<f64>,
        /// Skip the time-step and element-length convergence runs.
        #[arg(long)]
        no_convergence: bool,
        #[arg(long, short)]
        quiet: bool,
    },
    /// Redraw one of the paper's figures (4-14) from the CSV files of an `esail paper` run.
    Figure {
        number: u32,
        /// Directory holding one run directory per case (`A/`, `B/`, ...).
        #[arg(long, default_value = "out/paper")]
        runs: PathBuf,
        /// Where to write the PNG (default: `RUNS/figures`).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Benchmarks: steps per second, Newton iterations and factorisations per step.
    Bench {
        /// Shorter windows and fewer points (a smoke test).
        #[arg(long)]
        quick: bool,
        /// Only the groups containing this (caseA, caseE, scaling) or one point `group/label`.
        #[arg(long)]
        filter: Option<String>,
        /// Also write the tables as Markdown to this file.
        #[arg(long)]
        markdown: Option<PathBuf>,
    },
    /// List the built-in cases.
    Cases,
    /// Print a built-in case as TOML.
    Case { name: String },
}

enum Fail {
    Input(String),
    Numerical(String),
    Io(String),
}

fn report(s: &Summary, dir: &Path) {
    let wrap = s
        .wrap
        .as_ref()
        .map(|w| {
            format!(
                ", tether {} wrapped ({}) at {:.3} s with {:.3} m deployed",
                w.tether, w.angle, w.time_s, w.length_m
            )
        })
        .unwrap_or_default();
    eprintln!(
        "case {}: {} at t = {} s{wrap}; {} steps, Newton iterations max {} mean {:.3}, residual max {:.2e}, {:.1} s wall ({:.0} steps/s) -> {}",
        s.case,
        s.status,
        s.t_final_s,
        s.steps,
        s.newton_iters_max,
        s.newton_iters_mean,
        s.residual_max,
        s.wall_s,
        s.steps_per_s,
        dir.display()
    );
}

fn execute(sim: &mut Simulation, out: &mut RunDir) -> Result<(), Fail> {
    let outcome = sim.run(out).map_err(|e| Fail::Io(format!("{e:#}")))?;
    let summary = out
        .finish(&outcome)
        .map_err(|e| Fail::Io(format!("{e:#}")))?;
    report(&summary, &out.dir);
    if summary.failed() {
        return Err(Fail::Numerical(summary.message));
    }
    Ok(())
}

fn run(
    file: Option<PathBuf>,
    name: Option<String>,
    out: Option<PathBuf>,
    sets: &[String],
    quiet: bool,
) -> Result<(), Fail> {
    let source = match (file, name) {
        (Some(f), None) => CaseSource::File(f),
        (None, Some(n)) => CaseSource::Builtin(n),
        _ => {
            return Err(Fail::Input(
                "give a case file or --case NAME (see `esail cases`)".into(),
            ));
        }
    };
    // Everything about the input is checked before anything is written.
    let case = case::resolve(source, sets).map_err(|e| Fail::Input(e.to_string()))?;
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&case.name));
    if dir.exists() && !dir.is_dir() {
        return Err(Fail::Input(format!(
            "--out {}: exists and is not a directory",
            dir.display()
        )));
    }
    let mut sink = RunDir::create(&dir, &case, quiet)
        .map_err(|e| Fail::Io(format!("writing {}: {e}", dir.display())))?;
    let mut sim = Simulation::new(&case);
    sink.start(&sim).map_err(|e| Fail::Io(format!("{e:#}")))?;
    execute(&mut sim, &mut sink)
}

fn resume(dir: &Path, quiet: bool) -> Result<(), Fail> {
    if !dir.is_dir() {
        return Err(Fail::Input(format!(
            "{}: no such run directory",
            dir.display()
        )));
    }
    let (mut sink, mut sim) =
        RunDir::resume(dir, quiet).map_err(|e| Fail::Input(format!("{e:#}")))?;
    eprintln!(
        "resuming case {} at t = {} s (step {})",
        sink.case().name,
        sim.t,
        sim.steps
    );
    execute(&mut sim, &mut sink)
}

fn paper(
    out: PathBuf,
    jobs: Option<usize>,
    t_end: Option<f64>,
    convergence: bool,
    quiet: bool,
) -> Result<(), Fail> {
    if let Some(t) = t_end
        && !(t.is_finite() && t > 0.0)
    {
        return Err(Fail::Input(format!(
            "--t-end: must be a positive number of seconds, found {t}"
        )));
    }
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 {
        return Err(Fail::Input("--jobs: must be at least 1".into()));
    }
    let opts = esail::paper::Options {
        out,
        jobs,
        t_end,
        convergence,
        quiet,
    };
    let report = esail::paper::run(&opts).map_err(|e| Fail::Io(format!("{e:#}")))?;
    eprintln!("report: {}", report.display());
    Ok(())
}

fn figure(number: u32, runs: &Path, out: Option<PathBuf>) -> Result<(), Fail> {
    if !(4..=14).contains(&number) {
        return Err(Fail::Input(format!(
            "figure number: the paper's figures are 4 to 14, found {number}"
        )));
    }
    if !runs.is_dir() {
        return Err(Fail::Input(format!(
            "--runs {}: no such directory",
            runs.display()
        )));
    }
    let dirs = std::fs::read_dir(runs)
        .map_err(|e| Fail::Input(format!("--runs {}: {e}", runs.display())))?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("timeseries.csv").is_file())
        .map(|e| (e.file_name().to_string_lossy().to_string(), e.path()))
        .collect();
    let out = out.unwrap_or_else(|| runs.join("figures"));
    std::fs::create_dir_all(&out).map_err(|e| Fail::Io(format!("{}: {e}", out.display())))?;
    let fig = esail::output::figures::draw(number, &dirs, &out)
        .map_err(|e| Fail::Input(format!("figure {number}: {e:#}")))?;
    eprintln!(
        "Fig. {}: {} -> {}",
        fig.number,
        fig.title,
        fig.file.display()
    );
    Ok(())
}

fn bench(quick: bool, filter: Option<String>, markdown: Option<PathBuf>) -> Result<(), Fail> {
    let opts = esail::bench::BenchOptions { quick, filter };
    let mut show = |p: &esail::bench::BenchPoint| {
        eprintln!(
            "{:>8} {:>12}: {:>9.0} steps/s  {:.3} Newton it/step  {:.4} factorisations/step  {:.2} s wall",
            p.group,
            p.label,
            p.steps_per_s,
            p.newton_iters_per_step,
            p.factorizations_per_step,
            p.wall_s
        );
    };
    let points = esail::bench::run(&opts, &mut show).map_err(|e| Fail::Input(format!("{e:#}")))?;
    let md = esail::bench::markdown(&points);
    println!("{md}");
    if let Some(path) = markdown {
        std::fs::write(&path, &md).map_err(|e| Fail::Io(format!("{}: {e}", path.display())))?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            file,
            case,
            out,
            sets,
            quiet,
        } => run(file, case, out, &sets, quiet),
        Command::Resume { dir, quiet } => resume(&dir, quiet),
        Command::Paper {
            out,
            jobs,
            t_end,
            no_convergence,
            quiet,
        } => paper(out, jobs, t_end, !no_convergence, quiet),
        Command::Figure { number, runs, out } => figure(number, &runs, out),
        Command::Bench {
            quick,
            filter,
            markdown,
        } => bench(quick, filter, markdown),
        Command::Cases => {
            for name in case::builtin_names() {
                let c = case::builtin(name)
                    .map(|c| c.description)
                    .unwrap_or_default();
                println!("{name}\t{c}");
            }
            Ok(())
        }
        Command::Case { name } => match case::builtin_toml(&name) {
            Ok(text) => {
                print!("{text}");
                Ok(())
            }
            Err(e) => Err(Fail::Input(e.to_string())),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Fail::Input(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(2)
        }
        Err(Fail::Numerical(m)) => {
            eprintln!("error: numerical failure: {m}");
            ExitCode::from(1)
        }
        Err(Fail::Io(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(1)
        }
    }
}
