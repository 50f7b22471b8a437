//! Running a case as a library: into memory or into a run directory. The CLI and the Python
//! package both call these (and [`RunDir::reopen`] to resume), so a run means the same thing
//! everywhere; a `poll` callback asked between steps lets a front end stop a run as Ctrl-C
//! does.

use crate::case::Case;
use crate::columns;
use crate::observe::Observation;
use crate::output::clock::SparseClock;
use crate::output::geometry;
use crate::output::run_dir::{self, RunDir, RunDirError, Schedule};
use crate::output::summary::Summary;
use crate::output::timeseries;
use crate::sim::{Simulation, Sink, Window};
use crate::system::Model;
use indicatif::ProgressBar;
use std::path::Path;
use std::time::Instant;

/// Why a run could not start or finish writing its outputs. A numerical failure or a stop on
/// request is not one of these: the run then ends with status `failed` or `interrupted` and
/// valid outputs.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The run directory cannot be used (see [`RunDirError::is_input`]).
    #[error(transparent)]
    Dir(#[from] RunDirError),
    /// An output could not be written.
    #[error("{0}")]
    Output(String),
}

/// The cores this process may use (its CPU affinity and cgroup quota included).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The worker threads to use when `requested` are asked for: at most [`cores`]. More only
/// time-slice the same cores, and the results are bit-identical for every count, while each
/// thread costs a stack and its start (100,000 took minutes to spawn before a step ran). When
/// the count was capped, the second value says so, to follow the count as the user gave it
/// (`--threads 100000`, `threads=100000`).
pub fn worker_threads(requested: usize) -> (usize, Option<String>) {
    let cores = cores();
    if requested > cores {
        let s = if cores == 1 { "" } else { "s" };
        (
            cores,
            Some(format!(
                "is more than the {cores} core{s} this machine gives esail: using {cores} (more \
                 threads would only share the same cores; the results are the same for every \
                 count)"
            )),
        )
    } else {
        (requested.max(1), None)
    }
}

/// `f` run on a worker thread of the global pool, the calling thread waiting meanwhile (as
/// [`rayon::ThreadPool::install`] does for a pool of its own). A run steps on the thread
/// that calls it, and hands its per-tether work to the pool: from a worker, that work is
/// shared with the stepping thread by work stealing; from outside the pool, each hand-over
/// wakes a worker and then the caller again (futex calls, tens of microseconds each, a dozen
/// a step), and idle workers spin beside the caller's serial parts. On two cores the 100 x
/// 32 sail ran two threads 1.42x faster than one from outside the pool and 1.69x from a
/// worker (BENCHMARKS.md). A thread already in a pool runs `f` where it is.
pub fn on_workers<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    let mut out = None;
    rayon::scope(|_| out = Some(f()));
    out.expect("a scope runs its body before it returns")
}

/// `f` run with `threads` workers for its per-tether work, as `--threads` gives the CLI's
/// runs (None: the global pool, one worker per core): a pool of its own, so that runs in
/// several threads of one process do not share one. Cap the count with [`worker_threads`]
/// first. `Err` when the threads cannot be started.
pub fn with_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> T + Send,
) -> Result<T, String> {
    match threads {
        None => Ok(on_workers(f)),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map(|pool| pool.install(f))
            .map_err(|e| format!("starting {n} worker threads: {e}")),
    }
}

/// Named float64 columns with the header and the values of a CSV output.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Columns {
    pub names: Vec<String>,
    /// One vector per column, all of the same length.
    pub values: Vec<Vec<f64>>,
}

impl Columns {
    /// Empty columns named by a CSV header line.
    pub fn new(header: &str) -> Self {
        let names: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
        let values = vec![Vec::new(); names.len()];
        Self { names, values }
    }

    pub fn rows(&self) -> usize {
        self.values.first().map_or(0, Vec::len)
    }

    pub fn column(&self, name: &str) -> Option<&[f64]> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(&self.values[i])
    }

    /// Append one CSV line. The line the CSV writer produced is parsed back: the output's
    /// text is the single definition of a row, and Rust prints floats so that they parse
    /// back to the same bits.
    pub fn push_line(&mut self, line: &str) -> anyhow::Result<()> {
        let fields: Vec<&str> = line.trim_end().split(',').collect();
        anyhow::ensure!(
            fields.len() == self.names.len(),
            "a row has {} fields, the header {}",
            fields.len(),
            self.names.len()
        );
        for (column, field) in self.values.iter_mut().zip(fields) {
            let x = field
                .trim()
                .parse::<f64>()
                .map_err(|e| anyhow::anyhow!("`{field}` is not a number: {e}"))?;
            column.push(x);
        }
        Ok(())
    }

    /// Every complete row of a CSV file written by a run (a torn last line is left out).
    pub fn read_csv(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("reading {}: {e}", path.display()))?;
        let complete = match text.rfind('\n') {
            Some(end) => &text[..end],
            None => "",
        };
        let mut lines = complete.lines();
        let header = lines
            .next()
            .ok_or_else(|| anyhow::anyhow!("{}: no header line", path.display()))?;
        let mut columns = Self::new(header);
        for (i, line) in lines.enumerate() {
            columns
                .push_line(line)
                .map_err(|e| anyhow::anyhow!("{} line {}: {e}", path.display(), i + 2))?;
        }
        Ok(columns)
    }
}

/// What a run in memory gives: its summary and the columns of `timeseries.csv` and, when the
/// case asks for geometry output, of `geometry.csv`.
#[derive(Debug, Clone)]
pub struct Finished {
    pub summary: Summary,
    pub timeseries: Columns,
    pub geometry: Option<Columns>,
}

/// A sink that keeps the rows of `timeseries.csv` and `geometry.csv` in memory, on the same
/// schedule as a run directory.
pub struct Memory {
    pub timeseries: Columns,
    pub geometry: Option<Columns>,
    schedule: Option<Schedule>,
    bar: ProgressBar,
    started: Instant,
    last_draw: Instant,
    clock: SparseClock,
    stop: bool,
}

impl Memory {
    pub fn new(case: &Case, progress: bool) -> Self {
        let schedule = Schedule::new(case.output.geometry_interval_s);
        Self {
            timeseries: Columns::new(&columns::timeseries(
                case.tether.count,
                case.esail.as_ref().is_some_and(|e| e.enabled),
                !case.cuts.is_empty(),
            )),
            geometry: schedule.map(|_| Columns::new(columns::GEOMETRY)),
            schedule,
            bar: run_dir::progress_bar(case, !progress),
            started: Instant::now(),
            last_draw: Instant::now(),
            clock: SparseClock::new(),
            stop: false,
        }
    }

    fn snapshot(&mut self, sim: &Simulation, force: bool) -> anyhow::Result<()> {
        if let (Some(s), Some(g)) = (self.schedule.as_mut(), self.geometry.as_mut())
            && (s.due(sim.t) || force)
        {
            let nodes = geometry::nodes(&sim.model, &sim.z, true);
            for line in geometry::csv_rows(sim.t, &nodes).lines() {
                g.push_line(line)?;
            }
        }
        Ok(())
    }
}

impl Sink for Memory {
    fn row(&mut self, _m: &Model, obs: &Observation, win: &Window) -> anyhow::Result<()> {
        self.timeseries.push_line(&timeseries::line(obs, win))
    }

    fn after_step(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        self.snapshot(sim, sim.finished())?;
        if let Some(now) = self.clock.tick()
            && now.duration_since(self.last_draw).as_millis() >= 200
        {
            self.last_draw = now;
            run_dir::draw_progress(&self.bar, sim, self.started, 0);
        }
        Ok(())
    }

    fn stop_requested(&self) -> bool {
        self.stop
    }
}

/// A sink that can be asked to stop the run after the current step.
pub trait Stoppable: Sink {
    fn request_stop(&mut self);
}

impl Stoppable for Memory {
    fn request_stop(&mut self) {
        self.stop = true;
    }
}

impl Stoppable for RunDir {
    fn request_stop(&mut self) {
        RunDir::request_stop(self)
    }
}

/// Passes everything to `inner`; after every step that did not end the run, asks `poll`
/// whether to stop (before `inner` sees the step, so that a run directory checkpoints it).
struct Polled<'a, S: Stoppable> {
    inner: &'a mut S,
    poll: &'a mut dyn FnMut() -> bool,
}

impl<S: Stoppable> Sink for Polled<'_, S> {
    fn row(&mut self, model: &Model, obs: &Observation, win: &Window) -> anyhow::Result<()> {
        self.inner.row(model, obs, win)
    }

    fn after_step(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        if !sim.finished() && !self.inner.stop_requested() && (self.poll)() {
            self.inner.request_stop();
        }
        self.inner.after_step(sim)
    }

    fn stop_requested(&self) -> bool {
        self.inner.stop_requested()
    }
}

fn output(e: anyhow::Error) -> RunError {
    RunError::Output(format!("{e:#}"))
}

/// Run a (validated) case in memory until it ends or `poll` returns true (status
/// `interrupted`). `progress` draws a bar on stderr when it is a terminal.
pub fn run_in_memory(
    case: &Case,
    progress: bool,
    poll: &mut dyn FnMut() -> bool,
) -> Result<Finished, RunError> {
    let mut sink = Memory::new(case, progress);
    let mut sim = Simulation::new(case);
    let started = Instant::now();
    sink.snapshot(&sim, false).map_err(output)?;
    let outcome = sim
        .run(&mut Polled {
            inner: &mut sink,
            poll,
        })
        .map_err(output)?;
    sink.bar.finish_and_clear();
    Ok(Finished {
        summary: Summary::new(&case.name, &outcome, started.elapsed().as_secs_f64()),
        timeseries: sink.timeseries,
        geometry: sink.geometry,
    })
}

/// A new run of a (validated) case into `dir`, ready for [`execute`]: the directory is
/// checked and locked (`force`: replace a run there), its first files written and the
/// initial snapshots taken.
pub fn start_dir(
    case: &Case,
    dir: &Path,
    quiet: bool,
    force: bool,
) -> Result<(RunDir, Simulation), RunError> {
    let mut sink = RunDir::create_checked(dir, case, quiet, force)?;
    let sim = Simulation::new(case);
    sink.start(&sim).map_err(output)?;
    Ok((sink, sim))
}

/// Run to the end into a run directory and write its summary, stopping after a step where
/// `poll` (or Ctrl-C / SIGTERM, when [`crate::interrupt::watch`] is on) asks for it: a
/// checkpoint is then written and the status is `interrupted`. A numerical failure gives
/// status `failed`.
pub fn execute(
    sim: &mut Simulation,
    dir: &mut RunDir,
    poll: &mut dyn FnMut() -> bool,
) -> Result<Summary, RunError> {
    let outcome = sim
        .run(&mut Polled {
            inner: &mut *dir,
            poll,
        })
        .map_err(output)?;
    dir.finish(&outcome).map_err(output)
}
