//! `esail`: command-line front end. Exit codes: 0 completed (or wrapped), 1 numerical failure
//! (or an output that could not be written), 2 bad input (a first step that fails included).
//!
//! The study tools above the simulator live here, beside the command line that runs them,
//! not in the library: the benchmark harness (`bench`), the report generator (`paper`,
//! `report`, and the figures the report, `esail figure` and `esail plot` draw) and the
//! parameter studies (`sweep`). They use the library as any other caller does.

// Index loops over DOFs read like the equations they implement.
#![allow(clippy::needless_range_loop)]

mod bench;
mod figures;
mod paper;
mod report;
mod sweep;

use clap::{Parser, Subcommand};
use esail::api::{self, RunError};
use esail::case::{self, CaseSource};
use esail::output::run_dir::{Resumed, RunDir, RunDirError};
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
    /// Worker threads for the per-tether work of run, resume, paper and bench (default and
    /// most: the machine's cores; more are capped with a warning). Results are
    /// bit-identical for every count.
    #[arg(long, global = true, value_name = "N")]
    threads: Option<std::num::NonZeroUsize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case: a built-in (`--case A`) or a TOML file (`-`: read it from stdin).
    Run {
        /// Case file in TOML (`esail case A > my.toml` gives one to edit); `-` reads stdin.
        file: Option<PathBuf>,
        /// Built-in case name (see `esail cases`).
        #[arg(long, conflicts_with = "file", value_name = "NAME")]
        case: Option<String>,
        /// Output directory (default `out/<file stem>` for a case file, `out/<name>` for a
        /// built-in case or stdin). A directory that holds a run is refused without --force.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Replace the run already in the output directory (removes esail's files there,
        /// nothing else).
        #[arg(long)]
        force: bool,
        /// Override a case key by its dotted path (value in TOML syntax), e.g.
        /// `--set tether.density_kgpm3=1440.0`; repeatable. `esail keys` lists the keys.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// No progress output.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Continue a stopped run from the last checkpoint in its output directory; with
    /// `--set integrator.t_end_s=...` extend a finished one.
    Resume {
        /// The run directory (what `esail run` wrote, e.g. `out/A`).
        #[arg(value_name = "DIR")]
        dir: PathBuf,
        /// Change the end time or an output interval (`integrator.t_end_s`,
        /// `output.interval_s`, `output.geometry_interval_s`, `output.vtk_interval_s`,
        /// `output.checkpoint_interval_s`) or a limit (`output.max_bytes`,
        /// `integrator.max_steps`); repeatable. Other keys cannot change mid-run.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// No progress output.
        #[arg(long, short)]
        quiet: bool,
    },
    /// The paper's study: cases A-J (and a convergence study) in parallel, then
    /// `report.md` and the figures.
    Paper {
        /// Output directory.
        #[arg(long, default_value = "out/paper", value_name = "DIR")]
        out: PathBuf,
        /// Parallel runs (default: the number of cores).
        #[arg(long, value_name = "N")]
        jobs: Option<usize>,
        /// Shorten every run to this end time (s), for a quick look.
        #[arg(long, value_name = "SECONDS")]
        t_end: Option<f64>,
        /// Skip the time-step and element-length convergence runs.
        #[arg(long)]
        no_convergence: bool,
        /// Also run the report's long sections past the paper (cases D and E to the wrap,
        /// ...); docs/paper-report.md is written with it.
        #[arg(long)]
        beyond: bool,
        /// Keep the runs already finished in DIR with the same case.toml (redraw the report
        /// without running them again).
        #[arg(long)]
        reuse: bool,
        /// Only these runs (names as in the report, comma-separated), e.g. `--only E,J`.
        #[arg(long, value_name = "NAMES", value_delimiter = ',')]
        only: Vec<String>,
        /// No progress output.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Redraw one of the paper's figures (4-14) from the CSV files of an `esail paper` run.
    #[command(after_help = FIGURES)]
    Figure {
        /// The paper's figure number, 4 to 14 (listed below).
        #[arg(value_name = "NUMBER")]
        number: u32,
        /// Directory holding one run directory per case (`A/`, `B/`, ...).
        #[arg(long, default_value = "out/paper", value_name = "DIR")]
        runs: PathBuf,
        /// Where to write: a `.png` file, or a directory (default: `RUNS/figures`).
        #[arg(long, value_name = "FILE.png|DIR")]
        out: Option<PathBuf>,
    },
    /// Draw the standard panels of one run from its timeseries.csv: alpha and beta of every
    /// tether against time and deployed length, tensions, remote-unit spin, hub rates, Newton
    /// iterations.
    Plot {
        /// The run directory (what `esail run` wrote, e.g. `out/A`).
        #[arg(value_name = "RUNDIR")]
        dir: PathBuf,
        /// The PNG to write (default `RUNDIR/plot.png`).
        #[arg(long, value_name = "FILE.png")]
        out: Option<PathBuf>,
    },
    /// Benchmarks: steps per second, Newton iterations and factorisations per step.
    Bench {
        /// Shorter windows and fewer points (a smoke test).
        #[arg(long)]
        quick: bool,
        /// Only the groups containing this (exudyn, caseA, caseE, scaling, solver, setup, refresh, deploy, large) or one point `group/label`.
        #[arg(long)]
        filter: Option<String>,
        /// Also write the tables as Markdown to this file.
        #[arg(long)]
        markdown: Option<PathBuf>,
        /// A Python with exudyn 1.13.6 (else $ESAIL_EXUDYN_PYTHON): the exudyn group runs the
        /// peer model beside esail.
        #[arg(long, value_name = "PATH")]
        exudyn_python: Option<PathBuf>,
        /// The peer script (else $ESAIL_EXUDYN_SCRIPT, else ../shared/peers/exudyn/spin_tethers.py).
        #[arg(long, value_name = "PATH")]
        exudyn_script: Option<PathBuf>,
        /// Also the large group: 100 x 640 and 4 x 16,000 elements (minutes, gigabytes).
        #[arg(long)]
        large: bool,
        /// Measure every point N times and keep the fastest (the peer as often, alternating
        /// with esail): steadier figures on a shared or throttled machine.
        #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
        repeat: u16,
    },
    /// Parameter studies: plan a sweep, run it here or as a Slurm job array, collect one table.
    Sweep {
        #[command(subcommand)]
        command: SweepCommand,
    },
    /// List the built-in cases.
    Cases,
    /// Print a built-in case as TOML to edit: every key with a comment, the optional ones
    /// commented out.
    Case {
        /// Built-in case name, A to J (see `esail cases`).
        #[arg(value_name = "NAME")]
        name: String,
    },
    /// List every case key: kind, default, unit, allowed range and meaning.
    Keys {
        /// Write the table as a Markdown page instead (docs/guide/keys.md is this output).
        #[arg(long)]
        markdown: bool,
    },
}

#[derive(Subcommand)]
enum SweepCommand {
    /// Expand a sweep file, validate every run, write DIR/sweep.toml, runs.csv, runs/NNNN/case.toml.
    Plan {
        /// Sweep file (TOML: base, [set], [grid], [samples]).
        file: PathBuf,
        /// The sweep directory to create (must not exist or be empty).
        #[arg(long)]
        out: PathBuf,
    },
    /// Run the sweep on this machine; finished runs are skipped, interrupted ones resumed.
    Run {
        /// Sweep directory.
        dir: PathBuf,
        /// Runs at a time (default: the number of cores).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Write DIR/sweep.sbatch, a Slurm job array of the runs; --submit hands it to sbatch.
    Slurm {
        /// Sweep directory.
        dir: PathBuf,
        /// Submit with sbatch and print the job array's id and its tasks.
        #[arg(long)]
        submit: bool,
        /// With --submit: return when the array has ended (sbatch --wait).
        #[arg(long, requires = "submit")]
        wait: bool,
        /// Slurm partition.
        #[arg(long)]
        partition: Option<String>,
        /// Wall-time limit per run, HH:MM:SS.
        #[arg(long)]
        time: Option<String>,
        /// CPUs per task (a run uses one).
        #[arg(long)]
        cpus_per_task: Option<usize>,
        /// At most K runs at once (--array=0-(N-1)%K).
        #[arg(long)]
        max_parallel: Option<usize>,
        /// A further #SBATCH option, e.g. --sbatch-arg=--mem=2G (repeatable).
        #[arg(long = "sbatch-arg", value_name = "ARG", allow_hyphen_values = true)]
        sbatch_args: Vec<String>,
    },
    /// Run one run of the sweep (what each Slurm array task calls).
    Task {
        /// Sweep directory.
        dir: PathBuf,
        /// The run's index (0 to N-1).
        index: usize,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Write DIR/results.csv and DIR/map.png from the finished runs.
    Collect {
        /// Sweep directory.
        dir: PathBuf,
    },
    /// Count the runs done, failed, running, interrupted and pending.
    Status {
        /// Sweep directory.
        dir: PathBuf,
    },
}

const FIGURES: &str = "Figures (the cases each needs, from `esail paper`):
   4  case A: Newton residual and iterations
   5  case A: hub angular velocity
   6  case A: tether 1 (length, tension, remote-unit spin, alpha, beta)
   7  cases B, C: geometry snapshots (needs geometry.csv)
   8  cases B, C: libration against deployed length
   9  cases D, E: geometry snapshots (needs geometry.csv)
  10  cases D, E: tether 1 against deployed length
  11  cases E-I: parametric study of alpha
  12  cases E-I: hub-side tension
  13  cases E, J: a jammed tether
  14  cases E, J: geometry snapshots (needs geometry.csv)";

#[derive(Debug)]
enum Fail {
    /// Exit with this code; the command has said why.
    Code(u8),
    Input(String),
    Numerical(String),
    Io(String),
    /// Stopped by a signal: exit 128 + its number.
    Interrupted(String),
}

impl From<RunError> for Fail {
    fn from(e: RunError) -> Self {
        match e {
            RunError::Dir(e) => e.into(),
            RunError::Output(m) => Fail::Io(m),
        }
    }
}

impl From<RunDirError> for Fail {
    fn from(e: RunDirError) -> Self {
        if e.is_input() {
            Fail::Input(e.to_string())
        } else {
            Fail::Io(e.to_string())
        }
    }
}

/// A time for the run line: to the microsecond, without float noise (231.634, not
/// 231.63400000000001).
fn time(t: f64) -> f64 {
    (t * 1e6).round() / 1e6
}

fn report(s: &Summary, dir: &Path) {
    let wrap = s
        .wrap
        .as_ref()
        .map(|w| {
            // To the microsecond, as the end time: `{:.3}` printed a wrap inside the first
            // 0.5 ms step as 0.001 s, after the run had ended.
            format!(
                ", tether {} wrapped ({}) at {} s with {:.3} m deployed",
                w.tether,
                w.angle,
                time(w.time_s).min(s.t_final_s),
                w.length_m
            )
        })
        .unwrap_or_default();
    let residual = if s.steps > 0 {
        format!("{:.2e}", s.residual_max)
    } else {
        "- (no step completed)".into()
    };
    // A rate only where the wall time measures something.
    let rate = if s.wall_s >= 0.1 {
        format!(" ({:.0} steps/s)", s.steps_per_s)
    } else {
        String::new()
    };
    eprintln!(
        "case {}: {} at t = {} s{wrap}; {} steps, Newton iterations max {} mean {:.3}, residual max {residual}, {:.1} s wall{rate} -> {}",
        s.case,
        s.status,
        time(s.t_final_s),
        s.steps,
        s.newton_iters_max,
        s.newton_iters_mean,
        s.wall_s,
        dir.display()
    );
    if s.unresolved_slack_steps > 0 {
        eprintln!(
            "note: {} steps at dt / 2^{} still carried an undamped element across the slack/taut \
             kink faster than its axial vibration; they were accepted, not resolved in time \
             (`unresolved_slack_steps` in summary.json). An undamped fine mesh chatters: set \
             `tether.axial_damping` (e.g. -0.8, 0.8 of critical) or a smaller `integrator.dt_s`.",
            s.unresolved_slack_steps,
            esail::sim::MAX_HALVINGS
        );
    }
    if s.single_precision_rejected > 0 {
        eprintln!(
            "note: {} tether factorisations failed the single-precision check and were applied \
             in double precision (`single_precision_rejected` in summary.json; the results are \
             unaffected, the solves of those tethers were slower).",
            s.single_precision_rejected
        );
    }
    if s.structured_fallbacks > 0 {
        eprintln!(
            "note: {} factorisations of the tether solver met a pivot too small for its block \
             or too much growth and were done by the general sparse LU instead \
             (`structured_fallbacks` in summary.json; those steps were slower).",
            s.structured_fallbacks
        );
    }
}

fn execute(sim: &mut Simulation, out: &mut RunDir) -> Result<(), Fail> {
    // Stops only on Ctrl-C / SIGTERM (`esail::interrupt`).
    let summary = api::execute(sim, out, &mut || false)?;
    report(&summary, &out.dir);
    if summary.failed() && summary.steps == 0 {
        // Not a result of the run but of its input: nothing was ever integrated.
        return Err(Fail::Input(format!(
            "the first step failed, so this case cannot start: {}. The step is set by \
             integrator.dt_s, Newton by integrator.tolerance and integrator.max_iterations, the \
             initial state by spin.rate_degps and the [tether] keys",
            summary.message
        )));
    }
    if summary.failed() {
        return Err(Fail::Numerical(summary.message));
    }
    if summary.status == esail::sim::Status::Interrupted.as_str() {
        return Err(Fail::Interrupted(format!(
            "interrupted at t = {} s; checkpoint written, continue with `esail resume {}`",
            time(summary.t_final_s),
            out.dir.display()
        )));
    }
    Ok(())
}

fn run(
    file: Option<PathBuf>,
    name: Option<String>,
    out: Option<PathBuf>,
    force: bool,
    sets: &[String],
    quiet: bool,
) -> Result<(), Fail> {
    let source = match (file, name) {
        (Some(f), None) if f.as_os_str() == "-" => {
            let text = case::read_input(std::io::stdin().lock(), "<stdin>")
                .map_err(|e| Fail::Input(e.to_string()))?;
            CaseSource::Text(text, "<stdin>".into())
        }
        (Some(f), None) => CaseSource::File(f),
        (None, Some(n)) => CaseSource::Builtin(n),
        _ => {
            return Err(Fail::Input(
                "give a case file (`-`: stdin) or --case NAME (see `esail cases`)".into(),
            ));
        }
    };
    // A case file's runs go to out/<file stem>, not to a built-in case's directory.
    let stem = match &source {
        CaseSource::File(f) => f.file_stem().map(|s| s.to_string_lossy().to_string()),
        _ => None,
    };
    // Everything about the input is checked before anything is written.
    let case = case::resolve(source, sets).map_err(|e| Fail::Input(e.to_string()))?;
    for w in case::warnings(&case) {
        eprintln!("warning: {w}");
    }
    // Said before it starts, so that a run far larger than meant is stopped at once.
    eprintln!("case {}: {}", case.name, case::estimate::estimate(&case));
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(stem.as_ref().unwrap_or(&case.name)));
    esail::interrupt::watch().map_err(|e| Fail::Io(format!("installing signal handlers: {e}")))?;
    let (mut sink, mut sim) = api::start_dir(&case, &dir, quiet, force)?;
    execute(&mut sim, &mut sink)
}

fn resume(dir: &Path, sets: &[String], quiet: bool) -> Result<(), Fail> {
    esail::interrupt::watch().map_err(|e| Fail::Io(format!("installing signal handlers: {e}")))?;
    match RunDir::reopen(dir, sets, quiet)? {
        Resumed::Nothing(why) => {
            eprintln!("{why}");
            Ok(())
        }
        Resumed::Continue(mut sink, mut sim) => {
            eprintln!(
                "resuming case {} at t = {} s (step {}) to t = {} s (the whole run: {})",
                sink.case().name,
                time(sim.t),
                sim.steps,
                sink.case().integrator.t_end_s,
                case::estimate::estimate(sink.case())
            );
            execute(&mut sim, &mut sink)
        }
    }
}

fn paper(opts: crate::paper::Options) -> Result<(), Fail> {
    if let Some(t) = opts.t_end
        && !(t.is_finite() && t > 0.0)
    {
        return Err(Fail::Input(format!(
            "--t-end: must be a positive number of seconds, found {t}"
        )));
    }
    crate::paper::check_only(&opts).map_err(Fail::Input)?;
    esail::interrupt::watch().map_err(|e| Fail::Io(format!("installing signal handlers: {e}")))?;
    let result = crate::paper::run(&opts);
    if esail::interrupt::requested() {
        // Every run stopped after its step with a checkpoint.
        return Err(Fail::Interrupted(format!(
            "interrupted; each unfinished run in {} left a checkpoint (esail resume DIR)",
            opts.out.display()
        )));
    }
    let report = result.map_err(|e| Fail::Io(format!("{e:#}")))?;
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
    // `--out x.png` names the file; anything else is a directory.
    let is_png = out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    let (out_dir, file) = if is_png {
        let parent = out.parent().filter(|p| !p.as_os_str().is_empty());
        (
            parent.unwrap_or(Path::new(".")).to_path_buf(),
            Some(out.clone()),
        )
    } else {
        (out.clone(), None)
    };
    std::fs::create_dir_all(&out_dir)
        .map_err(|e| Fail::Io(format!("{}: {e}", out_dir.display())))?;
    let mut fig = crate::figures::draw(number, &dirs, &out_dir)
        .map_err(|e| Fail::Input(format!("figure {number}: {e:#}")))?;
    if let Some(file) = file
        && file != fig.file
    {
        std::fs::rename(&fig.file, &file)
            .map_err(|e| Fail::Io(format!("{}: {e}", file.display())))?;
        fig.file = file;
    }
    eprintln!(
        "Fig. {}: {} -> {}",
        fig.number,
        fig.title,
        fig.file.display()
    );
    Ok(())
}

fn plot(dir: &Path, out: Option<PathBuf>) -> Result<(), Fail> {
    if !dir.join("timeseries.csv").is_file() {
        return Err(Fail::Input(format!(
            "{}: not a run directory (no timeseries.csv)",
            dir.display()
        )));
    }
    let file = out.unwrap_or_else(|| dir.join("plot.png"));
    let file =
        crate::figures::plot_run(dir, &file).map_err(|e| Fail::Io(format!("plot: {e:#}")))?;
    eprintln!("{} -> {}", dir.display(), file.display());
    Ok(())
}

fn bench(opts: crate::bench::BenchOptions, markdown: Option<PathBuf>) -> Result<(), Fail> {
    let mut show = |p: &crate::bench::BenchPoint| {
        eprintln!(
            "{:>8} {:>12}: {:>9.0} steps/s  {:.3} Newton it/step  {:.4} factorisations/step  {:.2} s wall  peak {}",
            p.group,
            p.label,
            p.steps_per_s,
            p.newton_iters_per_step,
            p.factorizations_per_step,
            p.wall_s,
            p.peak_rss_bytes.map_or("-".to_string(), |b| format!(
                "{:.1} MiB",
                b as f64 / 1048576.0
            ))
        );
    };
    let points = crate::bench::run(&opts, &mut show).map_err(|e| Fail::Input(format!("{e:#}")))?;
    let md = crate::bench::markdown(&points);
    println!("{md}");
    if let Some(path) = markdown {
        std::fs::write(&path, &md).map_err(|e| Fail::Io(format!("{}: {e}", path.display())))?;
    }
    Ok(())
}

fn sweep(command: SweepCommand) -> Result<(), Fail> {
    use crate::sweep::{self, SweepError};
    let fail = |e: SweepError| match e {
        SweepError::Input(m) => Fail::Input(m),
        SweepError::Io(m) => Fail::Io(m),
    };
    let exe =
        || std::env::current_exe().map_err(|e| Fail::Io(format!("the esail executable: {e}")));
    match command {
        SweepCommand::Plan { file, out } => {
            let plan = sweep::plan::plan(&file, &out).map_err(fail)?;
            eprintln!(
                "planned {} runs over {} in {}",
                plan.len(),
                plan.keys.join(", "),
                out.display()
            );
        }
        SweepCommand::Run { dir, jobs } => {
            let jobs =
                jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            let opts = sweep::run::RunOptions { exe: exe()?, jobs };
            let counts = sweep::run::run(&dir, &opts).map_err(fail)?;
            eprintln!("{counts}");
            if esail::interrupt::requested() {
                return Err(Fail::Code(esail::interrupt::exit_code()));
            }
        }
        SweepCommand::Slurm {
            dir,
            submit,
            wait,
            partition,
            time,
            cpus_per_task,
            max_parallel,
            sbatch_args,
        } => {
            let plan = sweep::plan::Plan::load(&dir).map_err(fail)?;
            let opts = sweep::slurm::SlurmOptions {
                exe: exe()?,
                partition,
                time,
                cpus_per_task,
                max_parallel,
                sbatch_args,
            };
            let script = sweep::slurm::write_script(&plan, &opts).map_err(fail)?;
            eprintln!("job array of {} runs: {}", plan.len(), script.display());
            if submit {
                let job = sweep::slurm::submit(&script, wait).map_err(fail)?;
                let s = if plan.len() == 1 { "" } else { "s" };
                println!("job array {}, {} task{s}", job.job_id, plan.len());
                if !job.all_succeeded {
                    eprintln!(
                        "job {}: some array tasks exited non-zero; see `esail sweep status {}`",
                        job.job_id,
                        dir.display()
                    );
                }
            }
        }
        SweepCommand::Task { dir, index, quiet } => {
            let code =
                api::on_workers(|| sweep::task::run_task(&dir, index, quiet)).map_err(fail)?;
            if code != 0 {
                return Err(Fail::Code(u8::try_from(code).unwrap_or(1)));
            }
        }
        SweepCommand::Collect { dir } => {
            let c = sweep::collect::collect(&dir).map_err(fail)?;
            eprintln!("{} rows -> {}", c.rows, c.results.display());
            match &c.map {
                Ok(path) => eprintln!("map -> {}", path.display()),
                Err(why) => eprintln!("no map: {why}"),
            }
            if c.missing() > 0 {
                eprintln!(
                    "{} of {} runs missing ({} running, {} interrupted, {} pending)",
                    c.missing(),
                    c.counts.total(),
                    c.counts.running,
                    c.counts.interrupted,
                    c.counts.pending
                );
            }
        }
        SweepCommand::Status { dir } => {
            let plan = sweep::plan::Plan::load(&dir).map_err(fail)?;
            println!("{}", sweep::run::Counts::of(&plan));
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    // Before anything this build compiled can run an instruction the CPU lacks.
    if let Err(e) = esail::cpu::check() {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let cli = Cli::parse();
    if let Some(n) = cli.threads {
        let (n, capped) = api::worker_threads(n.get());
        if let Some(why) = capped {
            eprintln!(
                "warning: --threads {} {why}",
                cli.threads.map_or(0, |t| t.get())
            );
        }
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            eprintln!("error: --threads {n}: {e}");
            return ExitCode::from(2);
        }
    }
    let result = match cli.command {
        Command::Run {
            file,
            case,
            out,
            force,
            sets,
            quiet,
        } => api::on_workers(|| run(file, case, out, force, &sets, quiet)),
        Command::Resume { dir, sets, quiet } => api::on_workers(|| resume(&dir, &sets, quiet)),
        Command::Paper { jobs: Some(0), .. } => {
            Err(Fail::Input("--jobs: must be at least 1".into()))
        }
        Command::Paper {
            out,
            jobs,
            t_end,
            no_convergence,
            beyond,
            reuse,
            only,
            quiet,
        } => paper(crate::paper::Options {
            out,
            jobs: jobs
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
            t_end,
            convergence: !no_convergence,
            beyond,
            reuse,
            only,
            quiet,
        }),
        Command::Figure { number, runs, out } => figure(number, &runs, out),
        Command::Plot { dir, out } => plot(&dir, out),
        Command::Bench {
            quick,
            filter,
            markdown,
            exudyn_python,
            exudyn_script,
            large,
            repeat,
        } => bench(
            crate::bench::BenchOptions {
                quick,
                filter,
                exudyn_python: exudyn_python
                    .or_else(|| std::env::var_os("ESAIL_EXUDYN_PYTHON").map(PathBuf::from)),
                exudyn_script: exudyn_script
                    .or_else(|| std::env::var_os("ESAIL_EXUDYN_SCRIPT").map(PathBuf::from))
                    .unwrap_or_else(|| PathBuf::from(crate::bench::EXUDYN_SCRIPT)),
                large,
                repeat: usize::from(repeat),
            },
            markdown,
        ),
        Command::Sweep { command } => sweep(command),
        Command::Cases => {
            for name in case::builtin_names() {
                let c = case::builtin(name)
                    .map(|c| c.description)
                    .unwrap_or_default();
                println!("{name}\t{c}");
            }
            Ok(())
        }
        Command::Case { name } => match case::builtin(&name) {
            Ok(c) => {
                print!("{}", case::to_toml_commented(&c));
                Ok(())
            }
            Err(e) => Err(Fail::Input(e.to_string())),
        },
        Command::Keys { markdown } => {
            if markdown {
                print!("{}", case::keys_markdown());
            } else {
                print!("{}", case::keys_table());
            }
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Fail::Code(code)) => ExitCode::from(code),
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
        Err(Fail::Interrupted(m)) => {
            eprintln!("{m}");
            ExitCode::from(esail::interrupt::exit_code())
        }
    }
}
