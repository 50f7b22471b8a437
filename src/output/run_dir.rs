//! A run directory: `case.toml`, `timeseries.csv`, `geometry.csv`, VTK snapshots,
//! `checkpoint` and `summary.json`, written so that a run killed at any moment leaves valid
//! files, and a checkpointed run can be resumed and appended to.

use super::geometry::{self, NodeOut};
use super::summary::Summary;
use super::{atomic_write, timeseries};
use crate::case::{self, Case};
use crate::observe::Observation;
use crate::sim::{Outcome, SimState, Simulation, Sink, Window};
use crate::system::Model;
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
    fn new(interval: Option<f64>) -> Option<Self> {
        interval.map(|interval| Self { interval, next: 0 })
    }

    /// Due at `t`? Advances past `t` when it is.
    fn due(&mut self, t: f64) -> bool {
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
    steps_at_start: u64,
}

fn open_append(path: &Path, keep: u64) -> std::io::Result<Counted<BufWriter<File>>> {
    let f = OpenOptions::new().write(true).open(path)?;
    f.set_len(keep)?;
    let mut f = f;
    use std::io::Seek;
    f.seek(std::io::SeekFrom::End(0))?;
    Ok(Counted {
        inner: BufWriter::new(f),
        bytes: keep,
    })
}

fn progress_bar(case: &Case, quiet: bool) -> ProgressBar {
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
    /// A new run directory for `case` (created if needed; earlier outputs replaced).
    pub fn create(dir: &Path, case: &Case, quiet: bool) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        atomic_write(&dir.join("case.toml"), case::to_toml(case).as_bytes())?;
        let _ = std::fs::remove_file(dir.join(CHECKPOINT));
        let _ = std::fs::remove_file(dir.join("summary.json"));
        let mut csv = Counted {
            inner: BufWriter::new(File::create(dir.join("timeseries.csv"))?),
            bytes: 0,
        };
        writeln!(csv, "{}", timeseries::header(case.tether.count))?;
        csv.flush()?;
        let geo = match case.output.geometry_interval_s {
            Some(_) => {
                let mut g = Counted {
                    inner: BufWriter::new(File::create(dir.join("geometry.csv"))?),
                    bytes: 0,
                };
                writeln!(g, "{}", geometry::CSV_HEADER)?;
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
            steps_at_start: 0,
        })
    }

    /// Reopen a run directory at its last checkpoint: outputs are cut back to what they held
    /// then, and the simulation is restored from it.
    pub fn resume(dir: &Path, quiet: bool) -> anyhow::Result<(Self, Simulation)> {
        let path = dir.join(CHECKPOINT);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            anyhow::anyhow!("no checkpoint to resume from at {}: {e}", path.display())
        })?;
        let cp: Checkpoint = serde_json::from_str(&text)
            .map_err(|e| anyhow::anyhow!("{} is not a valid checkpoint: {e}", path.display()))?;
        anyhow::ensure!(
            cp.format == FORMAT,
            "checkpoint format {} is not {FORMAT}",
            cp.format
        );
        let sim = Simulation::restore(&cp.case, cp.sim)?;
        let csv = open_append(&dir.join("timeseries.csv"), cp.outputs.timeseries_bytes)?;
        let geo = match cp.outputs.geometry {
            Some(_) => Some(open_append(
                &dir.join("geometry.csv"),
                cp.outputs.geometry_bytes,
            )?),
            None => None,
        };
        let _ = std::fs::remove_file(dir.join("summary.json"));
        let steps = sim.steps;
        Ok((
            Self {
                dir: dir.to_path_buf(),
                bar: progress_bar(&cp.case, quiet),
                case: cp.case,
                csv,
                geo,
                state: cp.outputs,
                started: Instant::now(),
                last_draw: Instant::now(),
                steps_at_start: steps,
            },
            sim,
        ))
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

    fn snapshots(&mut self, sim: &Simulation, force: bool) -> anyhow::Result<()> {
        let mut nodes: Option<Vec<NodeOut>> = None;
        let get = |sim: &Simulation| geometry::nodes(&sim.model, &sim.z, true);
        if let (Some(s), Some(g)) = (self.state.geometry.as_mut(), self.geo.as_mut())
            && (s.due(sim.t) || force)
        {
            let n = nodes.get_or_insert_with(|| get(sim));
            g.write_all(geometry::csv_rows(sim.t, n).as_bytes())?;
            g.flush()?;
        }
        if let Some(s) = self.state.vtk.as_mut()
            && (s.due(sim.t) || force)
        {
            let hub_frame = self.case.output.vtk_frame.as_deref() != Some("encke");
            let other;
            let n = if hub_frame {
                nodes.get_or_insert_with(|| get(sim))
            } else {
                other = geometry::nodes(&sim.model, &sim.z, false);
                &other
            };
            let index = self.state.vtk_entries.len();
            geometry::write_vtk(&self.dir, index, sim.t, n, &mut self.state.vtk_entries)?;
        }
        Ok(())
    }

    /// Snapshots of the initial state.
    pub fn start(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        self.snapshots(sim, false)
    }

    fn checkpoint(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        self.csv.flush()?;
        self.state.timeseries_bytes = self.csv.bytes;
        self.state.geometry_bytes = self.geo.as_ref().map_or(0, |g| g.bytes);
        let cp = Checkpoint {
            format: FORMAT,
            case: self.case.clone(),
            sim: sim.state(),
            outputs: self.state.clone(),
        };
        atomic_write(
            &self.dir.join(CHECKPOINT),
            serde_json::to_string(&cp)?.as_bytes(),
        )?;
        Ok(())
    }

    /// Write `summary.json` (atomically) and clear the progress bar.
    pub fn finish(&mut self, outcome: &Outcome) -> anyhow::Result<Summary> {
        self.bar.finish_and_clear();
        self.csv.flush()?;
        let wall = self.started.elapsed().as_secs_f64();
        let mut summary = Summary::new(&self.case.name, outcome, wall);
        // Rates of this session only (a resumed run did part of its steps earlier).
        let steps = outcome.steps.saturating_sub(self.steps_at_start);
        summary.steps_per_s = if wall > 0.0 { steps as f64 / wall } else { 0.0 };
        atomic_write(
            &self.dir.join("summary.json"),
            serde_json::to_string_pretty(&summary)?.as_bytes(),
        )?;
        Ok(summary)
    }
}

impl Sink for RunDir {
    fn row(&mut self, _m: &Model, obs: &Observation, win: &Window) -> anyhow::Result<()> {
        writeln!(self.csv, "{}", timeseries::line(obs, win))?;
        self.csv.flush()?;
        Ok(())
    }

    fn after_step(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        self.snapshots(sim, sim.finished())?;
        if let Some(s) = self.state.checkpoint.as_mut()
            && s.due(sim.t)
            && !sim.finished()
        {
            self.checkpoint(sim)?;
        }
        if self.last_draw.elapsed().as_millis() >= 200 {
            self.last_draw = Instant::now();
            let wall = self.started.elapsed().as_secs_f64().max(1e-9);
            let rate = (sim.steps - self.steps_at_start) as f64 / wall;
            let length = sim.model.tethers.first().map_or(0.0, |t| {
                let b = sim.model.node(0, 0);
                sim.z[sim.model.node(0, t.elements()) + 3] - sim.z[b + 3]
            });
            self.bar.set_position((sim.t * 100.0) as u64);
            self.bar.set_message(format!(
                "t {:.1} s, L1 {length:.2} m, {rate:.0} steps/s",
                sim.t
            ));
        }
        Ok(())
    }
}
