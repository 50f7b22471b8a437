//! `esail`: command-line front end. Exit codes: 0 completed (or wrapped), 1 numerical failure,
//! 2 bad input.

use clap::{Parser, Subcommand};
use esail::case::{self, CaseSource};
use esail::observe::Observation;
use esail::output::{atomic_write, summary::Summary, timeseries};
use esail::sim::{Simulation, Sink, Window};
use esail::system::Model;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::fs::File;
use std::io::{BufWriter, IsTerminal};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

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

struct Outputs {
    csv: timeseries::Writer<BufWriter<File>>,
    bar: ProgressBar,
}

impl Sink for Outputs {
    fn row(&mut self, _m: &Model, obs: &Observation, win: &Window) -> anyhow::Result<()> {
        self.csv.row(obs, win)?;
        if let Some(t) = obs.tethers.first() {
            self.bar.set_message(format!("L1 {:.2} m", t.length));
        }
        Ok(())
    }

    fn progress(&mut self, t: f64, _l: f64) {
        self.bar.set_position((t * 1000.0) as u64);
    }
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
    let case = case::resolve(source, sets).map_err(|e| Fail::Input(e.to_string()))?;
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&case.name));
    std::fs::create_dir_all(&dir).map_err(|e| {
        Fail::Input(format!(
            "cannot create output directory {}: {e}",
            dir.display()
        ))
    })?;
    let io = |e: std::io::Error| Fail::Io(format!("writing {}: {e}", dir.display()));
    atomic_write(&dir.join("case.toml"), case::to_toml(&case).as_bytes()).map_err(io)?;
    let csv = timeseries::Writer::new(
        BufWriter::new(File::create(dir.join("timeseries.csv")).map_err(io)?),
        case.tether.count,
    )
    .map_err(io)?;
    let bar = if quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::with_draw_target(
            Some((case.integrator.t_end_s * 1000.0) as u64),
            ProgressDrawTarget::stderr(),
        );
        b.set_style(
            ProgressStyle::with_template(
                "{prefix} [{bar:30}] {percent}% t={pos}ms {msg} ({elapsed} < {eta})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b.set_prefix(format!("case {}", case.name));
        b
    };
    let mut sink = Outputs { csv, bar };
    let start = Instant::now();
    let mut sim = Simulation::new(&case);
    let outcome = sim.run(&mut sink).map_err(|e| Fail::Io(e.to_string()))?;
    sink.bar.finish_and_clear();
    let summary = Summary::new(&case.name, &outcome, start.elapsed().as_secs_f64());
    let json = serde_json::to_string_pretty(&summary).unwrap_or_default();
    atomic_write(&dir.join("summary.json"), json.as_bytes()).map_err(io)?;
    eprintln!(
        "case {}: {} at t = {} s, {} steps, Newton iterations max {} mean {:.3}, residual max {:.2e}, {:.1} s wall ({:.0} steps/s) -> {}",
        case.name,
        summary.status,
        summary.t_final_s,
        summary.steps,
        summary.newton_iters_max,
        summary.newton_iters_mean,
        summary.residual_max,
        summary.wall_s,
        summary.steps_per_s,
        dir.display()
    );
    if summary.failed() {
        return Err(Fail::Numerical(summary.message));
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
