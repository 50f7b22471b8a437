//! A run directory: `case.toml`, `timeseries.csv`, `geometry.csv`, VTK snapshots,
//! `checkpoint` and `summary.json`, written so that a run killed at any moment leaves valid
//! files, and a checkpointed run can be resumed and appended to.

use super::clock::SparseClock;
use super::geometry::{self, NodeOut};
use super::lock::{LockError, RunLock};
use super::summary::Summary;
use super::{atomic_write, timeseries};
use crate::case::{self, Case};
use crate::columns;
use crate::observe::Observation;
use crate::sim::{Outcome, SimState, Simulation, Sink, Status, Window};
use crate::system::Model;
use crate::words;
use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A periodic output in simulated time.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Schedule {
    pub interval: f64,
    /// Index of the next due time, `next * interval`.
    pub next: u64,
}

impl Schedule {
    pub fn new(interval: Option<f64>) -> Option<Self> {
        interval.map(|interval| Self { interval, next: 0 })
    }

    /// A schedule of `interval` whose next time is the first one after `t` (a resumed run
    /// whose interval changed; what was due at `t` has been written).
    fn after(interval: f64, t: f64) -> Self {
        let next = ((t + 1e-9 * interval) / interval).floor() as u64 + 1;
        Self { interval, next }
    }

    /// The schedule of a resumed run for the interval now asked for.
    fn retime(old: Option<Self>, interval: Option<f64>, t: f64) -> Option<Self> {
        match (old, interval) {
            (Some(s), Some(i)) if s.interval == i => Some(s),
            (_, Some(i)) => Some(Self::after(i, t)),
            (_, None) => None,
        }
    }

    /// Due at `t`? Advances past `t` when it is.
    pub fn due(&mut self, t: f64) -> bool {
        let tol = 1e-9 * self.interval;
        if t + tol < self.next as f64 * self.interval {
            return false;
        }
        while self.next as f64 * self.interval <= t + tol {
            self.next += 1;
        }
        true
    }
}

/// Output bookkeeping saved in a checkpoint.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct OutputState {
    pub timeseries_bytes: u64,
    pub geometry_bytes: u64,
    pub vtk_entries: Vec<(f64, String)>,
    pub geometry: Option<Schedule>,
    pub vtk: Option<Schedule>,
    pub checkpoint: Option<Schedule>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    pub format: u32,
    pub case: Case,
    pub sim: SimState,
    pub outputs: OutputState,
}

const FORMAT: u32 = 1;
pub const CHECKPOINT: &str = "checkpoint";

/// The files esail writes into a run directory (besides `vtk/geometry_NNNNNN.vtp`): what
/// marks a directory as holding a run, and all that `--force` removes. `plot.png` is what
/// `esail plot` draws there: left behind, it would show the previous run beside the new one.
pub const OWN_FILES: [&str; 7] = [
    "case.toml",
    "timeseries.csv",
    "geometry.csv",
    "geometry.pvd",
    "summary.json",
    CHECKPOINT,
    "plot.png",
];

/// What a run directory cannot be used for, and why.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    /// The directory is locked by another process.
    #[error(transparent)]
    Busy(LockError),
    /// Bad input: the directory or the request cannot be used (exit code 2).
    #[error("{0}")]
    Input(String),
    /// Reading or writing failed (exit code 1).
    #[error("{0}")]
    Io(String),
}

impl RunDirError {
    /// Whether the user can fix it by asking differently (exit code 2).
    pub fn is_input(&self) -> bool {
        !matches!(
            self,
            RunDirError::Io(_) | RunDirError::Busy(LockError::Io { .. })
        )
    }
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> RunDirError + '_ {
    move |e| RunDirError::Io(format!("{}: {e}", path.display()))
}

/// The snapshot files `vtk/geometry_NNNNNN.vtp` in `dir`.
fn vtk_files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir.join("vtk")) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("geometry_") && n.ends_with(".vtp"))
        })
        .collect();
    files.sort();
    files
}

/// esail's files present in `dir` (empty: it holds no run).
pub fn existing_run(dir: &Path) -> Vec<String> {
    let mut found: Vec<String> = OWN_FILES
        .iter()
        .filter(|f| dir.join(f).exists())
        .map(|f| f.to_string())
        .collect();
    let vtk = vtk_files(dir).len();
    if vtk > 0 {
        found.push(format!("{vtk} vtk/geometry_*.vtp"));
    }
    found
}

/// Remove esail's own files from `dir` (and `vtk/` once empty); nothing else is touched.
fn clear(dir: &Path) -> std::io::Result<()> {
    let gone = |r: std::io::Result<()>| match r {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    };
    for f in OWN_FILES {
        gone(std::fs::remove_file(dir.join(f)))?;
        gone(std::fs::remove_file(dir.join(format!(".{f}.tmp"))))?;
    }
    for f in vtk_files(dir) {
        gone(std::fs::remove_file(f))?;
    }
    // Only if empty: a user's own files there stay.
    let _ = std::fs::remove_dir(dir.join("vtk"));
    Ok(())
}

/// How `resume` found a run directory.
pub enum Resumed {
    /// Continue this run.
    Continue(Box<RunDir>, Box<Simulation>),
    /// Nothing left to run (why).
    Nothing(String),
}

/// The keys a resumed run may change: when it ends and how often it writes.
pub const RESUMABLE_KEYS: [&str; 7] = [
    "integrator.t_end_s",
    "output.interval_s",
    "output.geometry_interval_s",
    "output.vtk_interval_s",
    "output.checkpoint_interval_s",
    "output.max_bytes",
    "integrator.max_steps",
];

struct Counted<W: Write> {
    inner: W,
    bytes: u64,
}

impl<W: Write> Write for Counted<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.bytes += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

pub struct RunDir {
    pub dir: PathBuf,
    case: Case,
    csv: Counted<BufWriter<File>>,
    geo: Option<Counted<BufWriter<File>>>,
    state: OutputState,
    bar: ProgressBar,
    started: Instant,
    last_draw: Instant,
    clock: SparseClock,
    steps_at_start: u64,
    /// Without a terminal: a progress line on stderr every [`LOG_EVERY`] (logs, Slurm, CI).
    log: bool,
    last_log: Instant,
    t_at_start: f64,
    _lock: RunLock,
    /// A stop asked for by the program rather than by a signal (see [`Self::request_stop`]).
    stop: bool,
    /// When this process last wrote `geometry.pvd`, and whether snapshots were written since.
    pvd_at: Option<Instant>,
    pvd_stale: bool,
}

/// How often (wall time) `geometry.pvd` is rewritten while snapshots come; also at every
/// checkpoint and at the end. Replacing it took about 3 ms (ext4 flushes a file renamed over
/// another), so a rewrite per snapshot dominated a run that snapshots often: 100 one-element
/// tethers with a snapshot every simulated second (BENCHMARKS.md, "Large sails"). A run killed
/// outright has every snapshot whole, the last second's of them not yet listed.
const PVD_EVERY: std::time::Duration = std::time::Duration::from_secs(1);

/// How often a run without a terminal reports progress.
pub const LOG_EVERY: std::time::Duration = std::time::Duration::from_secs(10);

fn log_lines(quiet: bool) -> bool {
    !quiet && !std::io::stderr().is_terminal()
}

/// `1h02m`, `5m30s`, `42s`.
fn duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..60 => format!("{s}s"),
        60..3600 => format!("{}m{:02}s", s / 60, s % 60),
        _ => format!("{}h{:02}m", s / 3600, s % 3600 / 60),
    }
}

/// Whether the CSV output at `path` still holds the `keep` bytes a checkpoint counted, ending
/// on a row: then [`open_append`] can cut it back to them and append. A file cut shorter (a
/// crash, a full disk, a user's edit) has lost rows that no checkpoint can give back, and
/// resuming it would leave a gap, so it is refused and left as it is.
fn check_output(path: &Path, keep: u64, t: f64) -> Result<(), RunDirError> {
    let refuse = |what: String| {
        RunDirError::Input(format!(
            "{}: {what}; the checkpoint at t = {t} s vouches for its first {keep} bytes. \
             Resuming would leave a gap in the rows, so the file is left as it is: start the \
             run again ({})",
            path.display(),
            words::run_again()
        ))
    };
    let len = match std::fs::metadata(path) {
        Ok(m) => m.len(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(refuse("missing".into()));
        }
        Err(e) => return Err(io_err(path)(e)),
    };
    if len < keep {
        return Err(refuse(format!(
            "cut to {len} bytes, rows written before the checkpoint are lost"
        )));
    }
    if keep > 0 {
        use std::io::{Read, Seek};
        let mut f = File::open(path).map_err(io_err(path))?;
        let mut last = [0u8];
        f.seek(std::io::SeekFrom::Start(keep - 1))
            .and_then(|_| f.read_exact(&mut last))
            .map_err(io_err(path))?;
        if last[0] != b'\n' {
            return Err(refuse(format!(
                "byte {keep} is not the end of a row: the file is not the one the checkpoint \
                 counted"
            )));
        }
    }
    Ok(())
}

/// `path` cut back to the `keep` bytes [`check_output`] found there (rows written after the
/// checkpoint, and any torn last row, are dropped and written again), open for appending. It
/// never grows the file: a shorter one would be padded with bytes that are not rows.
fn open_append(path: &Path, keep: u64) -> std::io::Result<Counted<BufWriter<File>>> {
    let f = OpenOptions::new().write(true).open(path)?;
    let len = f.metadata()?.len();
    if len < keep {
        return Err(std::io::Error::other(format!(
            "holds {len} bytes, fewer than the {keep} the checkpoint counted"
        )));
    }
    f.set_len(keep)?;
    let mut f = f;
    use std::io::Seek;
    f.seek(std::io::SeekFrom::End(0))?;
    Ok(Counted {
        inner: BufWriter::new(f),
        bytes: keep,
    })
}

pub(crate) fn progress_bar(case: &Case, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(
        Some((case.integrator.t_end_s * 100.0).ceil() as u64),
        ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:28}] {percent:>3}% {msg} ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(format!("case {}", case.name));
    bar
}

impl RunDir {
    /// A new run directory for `case` (created if needed; esail's earlier outputs there
    /// removed first). See [`Self::create_checked`] for one that refuses to replace a run.
    pub fn create(dir: &Path, case: &Case, quiet: bool) -> std::io::Result<Self> {
        Self::create_checked(dir, case, quiet, true).map_err(|e| match e {
            RunDirError::Busy(LockError::Io { source, .. }) => source,
            e => std::io::Error::other(e.to_string()),
        })
    }

    /// A new run directory for `case`, locked for this process. A directory that already
    /// holds a run is refused unless `force`, which removes esail's files there (only those).
    pub fn create_checked(
        dir: &Path,
        case: &Case,
        quiet: bool,
        force: bool,
    ) -> Result<Self, RunDirError> {
        if dir.exists() && !dir.is_dir() {
            return Err(RunDirError::Input(format!(
                "{}: exists and is not a directory",
                dir.display()
            )));
        }
        let lock = RunLock::acquire(dir).map_err(RunDirError::Busy)?;
        let found = existing_run(dir);
        if !found.is_empty() && !force {
            return Err(RunDirError::Input(format!(
                "{d} already holds a run ({}); continue it with {}, write elsewhere with {}, or \
                 replace it with {} (removes esail's files there, nothing else)",
                found.join(", "),
                words::resume(&dir.display().to_string()),
                words::out_dir(),
                words::force(),
                d = dir.display()
            )));
        }
        clear(dir).map_err(io_err(dir))?;
        Self::fresh(dir, case, quiet, lock).map_err(io_err(dir))
    }

    fn fresh(dir: &Path, case: &Case, quiet: bool, lock: RunLock) -> std::io::Result<Self> {
        atomic_write(&dir.join("case.toml"), case::to_toml(case).as_bytes())?;
        let mut csv = Counted {
            inner: BufWriter::new(File::create(dir.join("timeseries.csv"))?),
            bytes: 0,
        };
        writeln!(
            csv,
            "{}",
            columns::timeseries(
                case.tether.count,
                case.esail.as_ref().is_some_and(|e| e.enabled),
                !case.cuts.is_empty()
            )
        )?;
        csv.flush()?;
        let geo = match case.output.geometry_interval_s {
            Some(_) => {
                let mut g = Counted {
                    inner: BufWriter::new(File::create(dir.join("geometry.csv"))?),
                    bytes: 0,
                };
                writeln!(g, "{}", columns::GEOMETRY)?;
                g.flush()?;
                Some(g)
            }
            None => None,
        };
        let state = OutputState {
            timeseries_bytes: csv.bytes,
            geometry_bytes: geo.as_ref().map_or(0, |g| g.bytes),
            vtk_entries: Vec::new(),
            geometry: Schedule::new(case.output.geometry_interval_s),
            vtk: Schedule::new(case.output.vtk_interval_s),
            checkpoint: Schedule::new(case.output.checkpoint_interval_s).map(|mut s| {
                s.next = 1;
                s
            }),
        };
        Ok(Self {
            dir: dir.to_path_buf(),
            case: case.clone(),
            csv,
            geo,
            state,
            bar: progress_bar(case, quiet),
            started: Instant::now(),
            last_draw: Instant::now(),
            clock: SparseClock::new(),
            steps_at_start: 0,
            log: log_lines(quiet),
            last_log: Instant::now(),
            t_at_start: 0.0,
            _lock: lock,
            stop: false,
            pvd_at: None,
            pvd_stale: false,
        })
    }

    /// Reopen a run directory at its last checkpoint: outputs are cut back to what they held
    /// then, and the simulation is restored from it. Fails where there is nothing to resume.
    pub fn resume(dir: &Path, quiet: bool) -> anyhow::Result<(Self, Simulation)> {
        match Self::reopen(dir, &[], quiet)? {
            Resumed::Continue(sink, sim) => Ok((*sink, *sim)),
            Resumed::Nothing(why) => anyhow::bail!(why),
        }
    }

    /// Reopen a run directory to continue it, with `sets` (and any edit of its `case.toml`)
    /// applied where they change only [`RESUMABLE_KEYS`]; any other change is refused, since
    /// the physics cannot change mid-run. `case.toml` is rewritten to say what runs.
    pub fn reopen(dir: &Path, sets: &[String], quiet: bool) -> Result<Resumed, RunDirError> {
        let d = dir.display();
        if dir.is_file() {
            return Err(RunDirError::Input(format!(
                "{d} is a file; `esail resume` takes the directory a run wrote (e.g. out/A)"
            )));
        }
        if !dir.is_dir() {
            return Err(RunDirError::Input(format!("{d}: no such run directory")));
        }
        let lock = RunLock::acquire(dir).map_err(RunDirError::Busy)?;
        let path = dir.join(CHECKPOINT);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(RunDirError::Input(format!(
                    "{d}: no checkpoint to resume from (one is written every \
                     output.checkpoint_interval_s, on Ctrl-C or SIGTERM, and when a run completes)"
                )));
            }
            Err(e) => return Err(io_err(&path)(e)),
        };
        let corrupt = |why: String| {
            RunDirError::Input(format!(
                "checkpoint corrupt: {}: {why}; start the run again ({})",
                path.display(),
                words::run_again()
            ))
        };
        let mut cp: Checkpoint =
            serde_json::from_slice(&bytes).map_err(|e| corrupt(e.to_string()))?;
        if cp.format != FORMAT {
            return Err(corrupt(format!("format {} is not {FORMAT}", cp.format)));
        }
        // Written before Newton's cost rule existed: the run refreshed by contraction, and
        // goes on doing so (its case files do not name the rule).
        let legacy = cp.sim.integrator.refresh_rent.is_none();
        let pin = |c: &mut Case| {
            if legacy && c.integrator.refresh.is_none() {
                c.integrator.refresh = Some("contraction".into());
            }
        };
        pin(&mut cp.case);
        // What is asked for: the directory's case.toml (if the user kept or edited it), then
        // the --set overrides.
        let toml_path = dir.join("case.toml");
        let mut asked = if toml_path.is_file() {
            case::load(&toml_path).map_err(|e| RunDirError::Input(e.to_string()))?
        } else {
            cp.case.clone()
        };
        pin(&mut asked);
        let asked = case::apply_sets(asked, sets).map_err(|e| RunDirError::Input(e.to_string()))?;
        let fixed: Vec<String> = case::differences(&cp.case, &asked)
            .into_iter()
            .filter(|k| !RESUMABLE_KEYS.contains(&k.as_str()))
            .collect();
        if !fixed.is_empty() {
            return Err(RunDirError::Input(format!(
                "{}: differs from the run in {d} (in its case.toml or {}), and the physics \
                 cannot change mid-run; a resumed run may change only {}. Start a new run for \
                 other changes",
                fixed.join(", "),
                words::sets(),
                RESUMABLE_KEYS.join(", ")
            )));
        }
        case::validate(&asked).map_err(|e| RunDirError::Input(e.to_string()))?;
        let t = cp.sim.t;
        let t_end = asked.integrator.t_end_s;
        let tol = 1e-9 * asked.integrator.dt_s;
        if t_end < t - tol {
            return Err(RunDirError::Input(format!(
                "integrator.t_end_s: {t_end} s is before the time the run has reached ({t} s)"
            )));
        }
        // Before anything is written: a resume (or a "nothing to do") must not pass over an
        // output that lost rows.
        check_output(&dir.join("timeseries.csv"), cp.outputs.timeseries_bytes, t)?;
        if cp.outputs.geometry.is_some() {
            check_output(&dir.join("geometry.csv"), cp.outputs.geometry_bytes, t)?;
        }
        let summary: Option<serde_json::Value> = std::fs::read(dir.join("summary.json"))
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok());
        let ended = summary.as_ref().and_then(|s| {
            let status = s.get("status")?.as_str()?.to_string();
            let t_final = s.get("t_final_s")?.as_f64()?;
            Some((status, t_final))
        });
        let nothing = match &ended {
            Some((status, t_final)) if status == "wrapped" => Some(format!(
                "the run in {d} ended: a tether wrapped at t = {t_final} s; nothing to resume"
            )),
            Some((status, t_final)) if status == "completed" && *t_final >= t_end - tol => {
                Some(format!(
                    "the run in {d} already completed at t = {t_final} s; nothing to do (extend \
                     it with {})",
                    words::set("integrator.t_end_s", "...")
                ))
            }
            _ if t >= t_end - tol => Some(format!(
                "the run in {d} already reached t_end = {t_end} s; nothing to do (extend it \
                 with {})",
                words::set("integrator.t_end_s", "...")
            )),
            _ => None,
        };
        if let Some(why) = nothing {
            // The directory keeps saying what ran.
            atomic_write(&toml_path, case::to_toml(&cp.case).as_bytes())
                .map_err(io_err(&toml_path))?;
            return Ok(Resumed::Nothing(why));
        }
        let mut sim = Simulation::restore(&asked, cp.sim).map_err(|e| corrupt(e.to_string()))?;
        if asked.output.interval_s != cp.case.output.interval_s {
            sim.run.next_row = Schedule::after(asked.output.interval_s, t).next;
        }
        let mut state = cp.outputs;
        let o = &asked.output;
        let csv_path = dir.join("timeseries.csv");
        let csv = open_append(&csv_path, state.timeseries_bytes).map_err(io_err(&csv_path))?;
        let geo_path = dir.join("geometry.csv");
        let geo = match (&state.geometry, o.geometry_interval_s) {
            (Some(_), Some(_)) => {
                Some(open_append(&geo_path, state.geometry_bytes).map_err(io_err(&geo_path))?)
            }
            (None, Some(_)) => {
                let start = || -> std::io::Result<Counted<BufWriter<File>>> {
                    let mut g = Counted {
                        inner: BufWriter::new(File::create(&geo_path)?),
                        bytes: 0,
                    };
                    writeln!(g, "{}", columns::GEOMETRY)?;
                    g.flush()?;
                    Ok(g)
                };
                Some(start().map_err(io_err(&geo_path))?)
            }
            (Some(_), None) => {
                // Cut back to the checkpoint, then no more rows.
                open_append(&geo_path, state.geometry_bytes).map_err(io_err(&geo_path))?;
                None
            }
            (None, None) => None,
        };
        state.geometry_bytes = geo.as_ref().map_or(state.geometry_bytes, |g| g.bytes);
        state.geometry = Schedule::retime(state.geometry, o.geometry_interval_s, t);
        state.vtk = Schedule::retime(state.vtk, o.vtk_interval_s, t);
        state.checkpoint = Schedule::retime(state.checkpoint, o.checkpoint_interval_s, t);
        atomic_write(&toml_path, case::to_toml(&asked).as_bytes()).map_err(io_err(&toml_path))?;
        let summary_path = dir.join("summary.json");
        match std::fs::remove_file(&summary_path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(io_err(&summary_path)(e));
            }
            _ => {}
        }
        let steps = sim.steps;
        Ok(Resumed::Continue(
            Box::new(Self {
                dir: dir.to_path_buf(),
                bar: progress_bar(&asked, quiet),
                case: asked,
                csv,
                geo,
                state,
                started: Instant::now(),
                last_draw: Instant::now(),
                clock: SparseClock::new(),
                steps_at_start: steps,
                log: log_lines(quiet),
                last_log: Instant::now(),
                t_at_start: t,
                _lock: lock,
                stop: false,
                pvd_at: None,
                pvd_stale: false,
            }),
            Box::new(sim),
        ))
    }

    /// Stop after the current step as on Ctrl-C (checkpoint, status `interrupted`), for a
    /// front end that watches for the request itself (the Python package).
    pub fn request_stop(&mut self) {
        self.stop = true;
    }

    pub fn case(&self) -> &Case {
        &self.case
    }

    /// A progress bar styled for `case` (hidden when quiet or stderr is not a terminal).
    pub fn bar_for(case: &Case, quiet: bool) -> ProgressBar {
        progress_bar(case, quiet)
    }

    /// Draw progress on this bar instead (e.g. one of several in a `MultiProgress`).
    pub fn set_bar(&mut self, bar: ProgressBar) {
        self.bar = bar;
    }

    /// Print a progress line every [`LOG_EVERY`] (on by default when stderr is not a
    /// terminal and the run is not quiet).
    pub fn set_log(&mut self, on: bool) {
        self.log = on;
    }

    fn snapshots(&mut self, sim: &Simulation, force: bool) -> anyhow::Result<()> {
        let mut nodes: Option<Vec<NodeOut>> = None;
        let get = |sim: &Simulation| geometry::nodes(&sim.model, &sim.z, true);
        if let (Some(s), Some(g)) = (self.state.geometry.as_mut(), self.geo.as_mut())
            && (s.due(sim.t) || force)
        {
            let n = nodes.get_or_insert_with(|| get(sim));
            g.write_all(geometry::csv_rows(sim.t, n).as_bytes())
                .and_then(|_| g.flush())
                .with_context(|| format!("writing {}", self.dir.join("geometry.csv").display()))?;
        }
        if let Some(s) = self.state.vtk.as_mut()
            && (s.due(sim.t) || force)
        {
            let hub_frame = self.case.output.vtk_frame.as_deref() != Some("encke");
            // The Encke frame of the case's orbit, also after a rectification.
            let shift = (!hub_frame)
                .then(|| sim.model.orbit.case_offset(sim.t))
                .flatten()
                .map(|s| s.position);
            let mut other;
            let n = if hub_frame {
                nodes.get_or_insert_with(|| get(sim))
            } else {
                other = geometry::nodes(&sim.model, &sim.z, false);
                if let Some(dx) = shift {
                    other.iter_mut().for_each(|node| node.x += dx);
                }
                &other
            };
            let index = self.state.vtk_entries.len();
            let mut hub = geometry::hub_outline(&sim.model, &sim.z, hub_frame);
            if let Some(dx) = shift {
                hub.iter_mut().flatten().for_each(|p| *p += dx);
            }
            geometry::write_snapshot(
                &self.dir,
                index,
                sim.t,
                n,
                &hub,
                self.case.output.vtk_binary,
                &mut self.state.vtk_entries,
            )
            .with_context(|| format!("writing VTK snapshots in {}", self.dir.display()))?;
            self.pvd_stale = true;
            if self.pvd_at.is_none_or(|at| at.elapsed() >= PVD_EVERY) {
                self.write_pvd()?;
            }
        }
        Ok(())
    }

    /// `geometry.pvd` listing every snapshot written, if one was written since it last was.
    fn write_pvd(&mut self) -> anyhow::Result<()> {
        if self.pvd_stale {
            geometry::write_pvd(&self.dir, &self.state.vtk_entries)
                .with_context(|| format!("writing {}", self.dir.join("geometry.pvd").display()))?;
            self.pvd_at = Some(Instant::now());
            self.pvd_stale = false;
        }
        Ok(())
    }

    /// Snapshots of the initial state.
    pub fn start(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        self.snapshots(sim, false)
    }

    fn checkpoint(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        self.write_pvd()?;
        self.csv.flush()?;
        self.state.timeseries_bytes = self.csv.bytes;
        self.state.geometry_bytes = self.geo.as_ref().map_or(0, |g| g.bytes);
        let cp = Checkpoint {
            format: FORMAT,
            case: self.case.clone(),
            sim: sim.state(),
            outputs: self.state.clone(),
        };
        let path = self.dir.join(CHECKPOINT);
        atomic_write(&path, serde_json::to_string(&cp)?.as_bytes())
            .with_context(|| format!("writing {}", path.display()))
    }

    /// Write `summary.json` (atomically) and clear the progress bar.
    pub fn finish(&mut self, outcome: &Outcome) -> anyhow::Result<Summary> {
        self.bar.finish_and_clear();
        self.write_pvd()?;
        self.csv.flush()?;
        let wall = self.started.elapsed().as_secs_f64();
        let mut summary = Summary::new(&self.case.name, outcome, wall);
        // Rates of this process only (a resumed run did part of its steps earlier).
        let steps = outcome.steps.saturating_sub(self.steps_at_start);
        summary.steps_per_s = if wall > 0.0 { steps as f64 / wall } else { 0.0 };
        let path = self.dir.join("summary.json");
        atomic_write(&path, serde_json::to_string_pretty(&summary)?.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(summary)
    }
}

impl Sink for RunDir {
    fn row(&mut self, _m: &Model, obs: &Observation, win: &Window) -> anyhow::Result<()> {
        writeln!(self.csv, "{}", timeseries::line(obs, win))
            .and_then(|_| self.csv.flush())
            .with_context(|| format!("writing {}", self.dir.join("timeseries.csv").display()))
    }

    fn after_step(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        // Latch a signal here, not in `stop_requested`: one that lands between this call and
        // the run loop's poll would otherwise stop the run without its checkpoint.
        if crate::interrupt::requested() {
            self.stop = true;
        }
        self.snapshots(sim, sim.finished())?;
        let due = self.state.checkpoint.as_mut().is_some_and(|s| s.due(sim.t));
        let finished = sim.finished();
        // Also on a stop request (the run loop ends after this step) and at the end of a
        // completed run, which `resume --set integrator.t_end_s=...` can then extend.
        let completed = finished && sim.run.outcome.status == Status::Completed;
        if (due || self.stop_requested()) && !finished || completed {
            self.checkpoint(sim)?;
        }
        let Some(now) = self.clock.tick() else {
            return Ok(());
        };
        if self.log && now.duration_since(self.last_log) >= LOG_EVERY {
            self.last_log = now;
            let wall = self.started.elapsed().as_secs_f64().max(1e-9);
            let rate = (sim.steps - self.steps_at_start) as f64 / wall;
            let t_end = self.case.integrator.t_end_s;
            let sim_rate = (sim.t - self.t_at_start) / wall;
            let eta = if sim_rate > 0.0 {
                duration((t_end - sim.t) / sim_rate)
            } else {
                "?".into()
            };
            eprintln!(
                "case {}: t = {:.1} of {t_end} s ({:.1}%), {rate:.0} steps/s, ETA {eta}",
                self.case.name,
                sim.t,
                100.0 * sim.t / t_end
            );
        }
        if now.duration_since(self.last_draw).as_millis() >= 200 {
            self.last_draw = now;
            draw_progress(&self.bar, sim, self.started, self.steps_at_start);
        }
        Ok(())
    }

    fn stop_requested(&self) -> bool {
        self.stop
    }
}

/// Simulated time, deployed length of tether 1 and the step rate on a progress bar.
pub(crate) fn draw_progress(bar: &ProgressBar, sim: &Simulation, started: Instant, steps0: u64) {
    let wall = started.elapsed().as_secs_f64().max(1e-9);
    let rate = (sim.steps - steps0) as f64 / wall;
    let length = sim.model.tethers.first().map_or(0.0, |t| {
        let b = sim.model.node(0, 0);
        sim.z[sim.model.node(0, t.elements()) + 3] - sim.z[b + 3]
    });
    bar.set_position((sim.t * 100.0) as u64);
    bar.set_message(format!(
        "t {:.1} s, L1 {length:.2} m, {rate:.0} steps/s",
        sim.t
    ));
}
