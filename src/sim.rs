//! The run: steps the model from its initial state to the end time, handles the events
//! between steps (jams, cuts, splits, wraps) and hands observations to the output sinks.

use crate::case::{Case, CutPoint};
use crate::force::gravity::Epoch;
use crate::integrate::adaptive::{self, Controller};
use crate::integrate::gauss_legendre::GaussLegendre;
use crate::integrate::gauss_legendre::IntegratorState;
use crate::integrate::lu::SolverKind;
use crate::integrate::newton::{self, Settings};
use crate::integrate::structured::FactorPrecision;
use crate::observe::{Observation, chord_angles, chord_may_wrap, chords_into, observe};
use crate::setup;
use crate::system::{AlongTether, Model, Power};
use crate::tether::cut::Departed;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// What happened since the previous timeseries row.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub struct Window {
    pub newton_iters_max: usize,
    pub residual_max: f64,
    /// Size of the last step (s).
    #[serde(default)]
    pub dt: f64,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum Status {
    Completed,
    Wrapped,
    Failed,
    /// Stopped on request (Ctrl-C, SIGTERM) after a step; resumable from its checkpoint.
    Interrupted,
}

impl Status {
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Completed => "completed",
            Status::Wrapped => "wrapped",
            Status::Failed => "failed",
            Status::Interrupted => "interrupted",
        }
    }
}

/// A tether passing 90 deg of libration (a result: the tether wraps around the hub).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Wrap {
    pub tether: usize,
    pub time_s: f64,
    pub length_m: f64,
    pub angle: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Outcome {
    pub status: Status,
    pub t_final: f64,
    pub steps: u64,
    pub newton_iters_max: usize,
    pub newton_iters_total: u64,
    pub residual_max: f64,
    pub constraint_residual_max: f64,
    pub factorizations: u64,
    /// Chain factorisations that failed the single-precision check and kept double
    /// precision ([`crate::integrate::structured::FactorPrecision`]).
    #[serde(default)]
    pub single_rejected: u64,
    /// Structured factorisations refused by their pivot or growth check and done by the
    /// sparse LU instead ([`crate::integrate::structured::StructuredLu::fall_back`]).
    #[serde(default)]
    pub fallbacks: u64,
    pub splits: u64,
    /// Element merges (`deployment.max_elements`) and the energy they changed in all (J).
    #[serde(default)]
    pub merges: u64,
    #[serde(default)]
    pub merge_energy: f64,
    /// The work the drums did on the system since t = 0 (J, [`Model::drum_power`]'s
    /// trapezoid over each step): with no external loads, the energy's change less the
    /// merges'.
    #[serde(default)]
    pub drum_work: f64,
    /// Sub-steps (halves, or the parts of a burst) taken where a step's Newton failed or a
    /// slack/taut change was not resolved in time.
    pub substeps: u64,
    /// Steps at the deepest halving (`dt / 2^MAX_HALVINGS`) that still carried an undamped
    /// element across the kink of its tension law with `omega h > 1`: accepted, since no
    /// shorter step is tried, but not resolved in time (a fine undamped mesh chattering).
    #[serde(default)]
    pub unresolved_switches: u64,
    /// Adaptive steps rejected and redone (error too large, Newton failure, slack change).
    #[serde(default)]
    pub rejected: u64,
    /// Smallest and largest accepted step (s); 0 before the first step.
    #[serde(default)]
    pub dt_min: f64,
    #[serde(default)]
    pub dt_max: f64,
    pub wrap: Option<Wrap>,
    pub message: String,
    /// Newton's residuals in the step that failed (the message shows only the last few).
    #[serde(default)]
    pub residual_history: Vec<f64>,
    /// Times the Encke reference was re-based on the centre of mass's osculating orbit
    /// (`orbit.rectify_m`).
    #[serde(default)]
    pub rectifications: u64,
    /// The cuts so far (`[[cut]]`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cuts: Vec<CutRecord>,
}

/// Receives the outputs of a run; an error stops the run.
pub trait Sink {
    /// One timeseries row.
    fn row(&mut self, model: &Model, obs: &Observation, win: &Window) -> anyhow::Result<()>;
    /// After every accepted step and its events (snapshots, checkpoints, progress).
    fn after_step(&mut self, _sim: &Simulation) -> anyhow::Result<()> {
        Ok(())
    }
    /// Whether the run should stop after this step (polled after [`Self::after_step`]).
    fn stop_requested(&self) -> bool {
        false
    }
}

/// The bookkeeping of a run in progress (part of a checkpoint).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunState {
    pub outcome: Outcome,
    pub window: Window,
    /// Index of the next timeseries row time (`next_row * interval`).
    pub next_row: u64,
    pub first_row_written: bool,
}

/// The mutable part of a tether: its mesh and drum.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TetherState {
    pub p_ref: Vec<f64>,
    pub drum: crate::tether::Drum,
    pub thrust: f64,
    /// The thrust law still on (a jam may switch it off).
    #[serde(default = "on")]
    pub thrust_on: bool,
}

fn on() -> bool {
    true
}

/// Everything needed to continue a run bit for bit.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SimState {
    pub t: f64,
    pub steps: u64,
    pub z: Vec<f64>,
    pub seg_steps: u64,
    pub seg_start: f64,
    pub jams_done: Vec<bool>,
    /// Per jam: whether its release has come (absent in older checkpoints: none has).
    #[serde(default)]
    pub jams_released: Vec<bool>,
    pub tethers: Vec<TetherState>,
    pub integrator: IntegratorState,
    pub run: RunState,
    /// The adaptive step controller (absent for fixed steps).
    #[serde(default)]
    pub control: Option<Controller>,
    /// The halving level the next fixed step starts at (inside a burst of slack/taut
    /// switches); absent from checkpoints written before it, whose runs had none.
    #[serde(default)]
    pub burst: u32,
    /// Thrust samples taken so far (`Simulation::sample_thrust`); absent from checkpoints
    /// written before the sampled laws had a clock of their own.
    #[serde(default)]
    pub thrust_samples: u64,
    /// The external forces' work so far ([`Simulation::work`]).
    #[serde(default)]
    pub work: Power,
    /// Each drum's `lambda_2` at the last step's end, with its time ([`Simulation::step`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drum_lambda: Option<(f64, Vec<f64>)>,
    /// The Encke reference's epoch state after a rectification; absent while it is the
    /// case's orbit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<Epoch>,
    /// Per cut: whether it has happened; and the bodies that left.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cuts_done: Vec<bool>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub departed: Vec<Departed>,
}

/// Why a step could not be taken; the run ends `failed` with this as its message.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    #[error("step {step} from t = {t:.6} s (dt = {dt} s, halved {MAX_HALVINGS} times): {source}")]
    Halved {
        step: u64,
        t: f64,
        dt: f64,
        source: newton::Failure,
    },
    #[error(
        "adaptive step {step} from t = {t:.6} s: the step needed ({h:e} s) is below \
         integrator.dt_min_s = {dt_min} s ({rejected} rejections in a row; last: {why})"
    )]
    BelowMinimum {
        step: u64,
        t: f64,
        h: f64,
        dt_min: f64,
        rejected: u64,
        why: String,
    },
}

impl StepError {
    /// The failing Newton solve's residual history (empty when no solve failed last).
    pub fn history(&self) -> &[f64] {
        match self {
            StepError::Halved { source, .. } => source.history(),
            StepError::BelowMinimum { .. } => &[],
        }
    }
}

/// Settings and controller of adaptive stepping.
#[derive(Debug, Clone, Copy)]
struct Adaptive {
    rtol: f64,
    atol: f64,
    dt_min: f64,
    dt_max: f64,
    /// The along-tether motion the error norm controls.
    along: AlongTether,
    control: Controller,
}

/// How many times a failing step may be halved before the run fails.
pub const MAX_HALVINGS: u32 = 6;

/// A `[[cut]]`: tether `tether` breaks at `at`, at `point`.
#[derive(Debug, Clone, Copy)]
struct CutEvent {
    tether: usize,
    at: f64,
    point: CutPoint,
    done: bool,
}

/// A cut that happened, for `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CutRecord {
    /// Tether number, from 1.
    pub tether: usize,
    pub time_s: f64,
    /// Material coordinate of the cut (m) and the deployed length the inner part keeps (m).
    pub p_m: f64,
    pub length_m: f64,
    /// Mass of the departed outer part with its remote unit (kg).
    pub departed_mass_kg: f64,
}

/// A `[[jam]]`: tether `tether`'s drum stops at `at` and, given `release`, turns again then.
#[derive(Debug, Clone, Copy)]
struct JamEvent {
    tether: usize,
    at: f64,
    release: Option<f64>,
    /// Whether the jam also switches the tether's thrust off (until its release).
    thrust_off: bool,
    jammed: bool,
    released: bool,
}

pub struct Simulation {
    pub model: Model,
    pub z: Vec<f64>,
    pub t: f64,
    pub steps: u64,
    pub integrator: GaussLegendre,
    dt: f64,
    t_end: f64,
    interval: f64,
    jams: Vec<JamEvent>,
    cuts: Vec<CutEvent>,
    /// Step count inside the current constant-dt segment, and the segment's start time.
    seg_steps: u64,
    seg_start: f64,
    pub run: RunState,
    /// State and predictor memory saved before a watched step, per halving level.
    saved: Vec<(Vec<f64>, crate::integrate::gauss_legendre::History)>,
    adaptive: Option<Adaptive>,
    /// The full step's result while an adaptive step checks it against two half steps.
    coarse: Vec<f64>,
    /// The two half steps' result, the first one's stage unknowns and the predictor memory
    /// after the second, while the full step is taken.
    fine: Vec<f64>,
    first_half: Vec<f64>,
    fine_history: crate::integrate::gauss_legendre::History,
    /// The error norm's groups ([`Model::error_groups`]).
    groups: adaptive::ErrorGroups,
    /// The halving level at which the next fixed step starts ([`Self::advance`]; 0: whole).
    /// Part of the state a checkpoint keeps.
    burst: u32,
    /// Inside a step: its size, the deepest level it went to, and whether one of its parts
    /// saw an element switch that the whole step would not have resolved.
    whole_h: f64,
    deepest: u32,
    burst_seen: bool,
    /// The sample period of the thrust laws that read the state (`thrust.sample_s`; none for
    /// the constant law), and the samples taken so far: the next is due at
    /// `thrust_samples * period`.
    thrust_period: Option<f64>,
    thrust_samples: u64,
    /// The work done since t = 0 by the E-sail loads, the thrusters and the control torque
    /// (J): the trapezoid of their power over each step, with the step's held thrust. Kept
    /// with the E-sail force on, whose outputs show it.
    pub work: Power,
    /// Re-base the reference when the centre of mass is this far from it (m).
    rectify_m: f64,
    /// The E-sail and control power at the last step's end: its time and state size.
    power_end: Option<(f64, usize, Power)>,
    /// Each drum's `lambda_2` at the last step's end, and its time: the next step's start
    /// for the drum's work.
    drum_lambda: Option<(f64, Vec<f64>)>,
    /// The layout `drum_lambda` was taken in: a split, merge or cut since then leaves it
    /// another drum element's multipliers.
    drum_lambda_layout: u64,
}

impl Simulation {
    pub fn new(case: &Case) -> Self {
        let (model, z) = setup::build(case);
        let mut settings = Settings {
            tolerance: case.integrator.tolerance,
            max_iterations: case.integrator.max_iterations,
            ..Settings::default()
        };
        let int = &case.integrator;
        let slack_prone = crate::case::unresolved_slack(case).is_some();
        settings.max_unchecked = int.unchecked_corrections.unwrap_or(if slack_prone {
            0
        } else {
            newton::DEFAULT_MAX_UNCHECKED
        });
        if int.refresh_by_cost() {
            settings.refresh_cost = int.refresh_cost.unwrap_or(newton::DEFAULT_REFRESH_COST);
        } else {
            if int.adaptive() {
                settings.contraction = adaptive::NEWTON_CONTRACTION;
                settings.max_predicted = adaptive::NEWTON_PREDICTED;
            }
            if let Some(c) = int.refresh_contraction {
                settings.contraction = c;
            }
        }
        let mut integrator = GaussLegendre::new(settings);
        integrator.set_factor_cache(case.integrator.adaptive());
        integrator.set_frequent_refactorisation(slack_prone);
        integrator.set_linear_solver(
            case.integrator
                .linear_solver
                .as_deref()
                .and_then(SolverKind::parse)
                .unwrap_or_default(),
        );
        integrator.set_factor_precision(
            case.integrator
                .factor_precision
                .as_deref()
                .and_then(FactorPrecision::parse)
                .unwrap_or_default(),
        );
        let mut sim = Self {
            model,
            z,
            t: 0.0,
            steps: 0,
            integrator,
            dt: case.integrator.dt_s,
            t_end: case.integrator.t_end_s,
            interval: case.output.interval_s,
            jams: case
                .jams
                .iter()
                .map(|j| JamEvent {
                    tether: j.tether - 1,
                    at: j.time_s,
                    release: j.release_s,
                    thrust_off: j.thrust_off.unwrap_or(false),
                    jammed: false,
                    released: false,
                })
                .collect(),
            cuts: case
                .cuts
                .iter()
                .map(|c| CutEvent {
                    tether: c.tether - 1,
                    at: c.time_s,
                    point: c.point(),
                    done: false,
                })
                .collect(),
            seg_steps: 0,
            seg_start: 0.0,
            saved: Vec::new(),
            adaptive: case.integrator.adaptive().then(|| {
                let i = &case.integrator;
                Adaptive {
                    rtol: i.rtol,
                    atol: i.atol,
                    dt_min: i.dt_min_s,
                    dt_max: i.dt_max_s,
                    along: i
                        .error_norm
                        .as_deref()
                        .and_then(AlongTether::parse)
                        .unwrap_or_default(),
                    control: Controller::new(i.dt_s.clamp(i.dt_min_s, i.dt_max_s)),
                }
            }),
            coarse: Vec::new(),
            fine: Vec::new(),
            first_half: Vec::new(),
            fine_history: Default::default(),
            groups: Default::default(),
            burst: 0,
            thrust_period: case.thrust.sample_period(),
            thrust_samples: 0,
            work: Power::default(),
            power_end: None,
            drum_lambda: None,
            drum_lambda_layout: 0,
            rectify_m: case.orbit.rectify_m(),
            whole_h: 0.0,
            deepest: 0,
            burst_seen: false,
            run: RunState {
                outcome: Outcome {
                    status: Status::Completed,
                    t_final: 0.0,
                    steps: 0,
                    newton_iters_max: 0,
                    newton_iters_total: 0,
                    residual_max: 0.0,
                    constraint_residual_max: 0.0,
                    factorizations: 0,
                    single_rejected: 0,
                    fallbacks: 0,
                    splits: 0,
                    merges: 0,
                    merge_energy: 0.0,
                    drum_work: 0.0,
                    substeps: 0,
                    unresolved_switches: 0,
                    rejected: 0,
                    dt_min: 0.0,
                    dt_max: 0.0,
                    wrap: None,
                    message: String::new(),
                    residual_history: Vec::new(),
                    rectifications: 0,
                    cuts: Vec::new(),
                },
                window: Window::default(),
                next_row: 1,
                first_row_written: false,
            },
        };
        // The first row shows the thrust the first step will apply.
        sim.sample_thrust();
        sim
    }

    /// The state to write into a checkpoint.
    pub fn state(&self) -> SimState {
        SimState {
            t: self.t,
            steps: self.steps,
            z: self.z.clone(),
            seg_steps: self.seg_steps,
            seg_start: self.seg_start,
            jams_done: self.jams.iter().map(|j| j.jammed).collect(),
            jams_released: self.jams.iter().map(|j| j.released).collect(),
            tethers: self
                .model
                .tethers
                .iter()
                .map(|t| TetherState {
                    p_ref: t.p_ref.clone(),
                    drum: t.drum.clone(),
                    thrust: t.thrust,
                    thrust_on: t.thrust_law.on,
                })
                .collect(),
            integrator: self.integrator.state(),
            run: self.run.clone(),
            control: self.adaptive.map(|a| a.control),
            burst: self.burst,
            thrust_samples: self.thrust_samples,
            work: self.work,
            drum_lambda: self.drum_lambda.clone(),
            reference: self.model.orbit.epoch(),
            cuts_done: self.cuts.iter().map(|c| c.done).collect(),
            departed: self.model.departed.clone(),
        }
    }

    /// Continue from a checkpoint of a run of `case`.
    pub fn restore(case: &Case, st: SimState) -> anyhow::Result<Self> {
        let mut sim = Self::new(case);
        anyhow::ensure!(
            st.tethers.len() == sim.model.tethers.len()
                && st.jams_done.len() == sim.jams.len()
                && st.cuts_done.len() == sim.cuts.len(),
            "the checkpoint does not belong to this case"
        );
        for (c, done) in sim.cuts.iter_mut().zip(st.cuts_done) {
            c.done = done;
            if done {
                // A cut tether has no remote unit.
                sim.model.tethers[c.tether].tip_mass = 0.0;
            }
        }
        sim.model.departed = st.departed;
        for (t, s) in sim.model.tethers.iter_mut().zip(st.tethers) {
            t.p_ref = s.p_ref;
            t.drum = s.drum;
            t.thrust = s.thrust;
            t.thrust_law.on = s.thrust_on;
        }
        sim.model.relayout();
        anyhow::ensure!(
            st.z.len() == sim.model.layout.n_z,
            "checkpoint state has the wrong size"
        );
        let released = st
            .jams_released
            .iter()
            .copied()
            .chain(std::iter::repeat(false));
        for ((j, done), released) in sim.jams.iter_mut().zip(st.jams_done).zip(released) {
            j.jammed = done;
            j.released = released;
        }
        sim.t = st.t;
        sim.steps = st.steps;
        sim.z = st.z;
        sim.seg_steps = st.seg_steps;
        sim.seg_start = st.seg_start;
        sim.run = st.run;
        sim.burst = st.burst;
        sim.thrust_samples = st.thrust_samples;
        sim.work = st.work;
        sim.drum_lambda = st.drum_lambda;
        // Taken in the layout the checkpoint restores (made between steps, after any event).
        sim.drum_lambda_layout = sim.model.layout.id;
        sim.model
            .orbit
            .restore(st.reference.as_ref())
            .ok_or_else(|| anyhow::anyhow!("the checkpoint's reference orbit is not bound"))?;
        if let (Some(a), Some(c)) = (sim.adaptive.as_mut(), st.control) {
            a.control = c;
        }
        sim.integrator.restore(&sim.model, st.integrator)?;
        Ok(sim)
    }

    pub fn observe(&self) -> Observation {
        let lam = self.multipliers_at_fraction(1.0);
        let mut obs = observe(&self.model, self.t, &self.z, &lam);
        if let Some(e) = obs.esail.as_mut() {
            e.work = self.work;
        }
        if !self.cuts.is_empty() {
            let gone = |j| self.model.departed.iter().any(|d| d.tether == j);
            obs.cut = Some((0..self.model.tethers.len()).map(gone).collect());
        }
        obs
    }

    /// The last step's multipliers, extrapolated linearly from its two stage values to a
    /// fraction `theta` of the step (1: its end).
    fn multipliers_at_fraction(&self, theta: f64) -> Vec<f64> {
        use crate::integrate::gauss_legendre::C;
        let (nz, nl) = (self.model.layout.n_z, self.model.layout.n_lam);
        let s = self.integrator.last_stages();
        if s.len() != 2 * (nz + nl) {
            return Vec::new();
        }
        let w = (theta - C[0]) / (C[1] - C[0]);
        (0..nl)
            .map(|m| {
                let (a, b) = (s[2 * nz + m], s[2 * nz + nl + m]);
                a + w * (b - a)
            })
            .collect()
    }

    /// The next jam, corner of a drum's speed profile (ramp ends, stop), thrust sample or
    /// corner of the E-sail voltages' ramp, after `t`.
    fn next_event(&self) -> Option<f64> {
        let after = self.t + 1e-9 * self.dt;
        self.jams
            .iter()
            .filter_map(|j| match (j.jammed, j.released) {
                (false, _) => Some(j.at),
                (true, false) => j.release,
                (true, true) => None,
            })
            .chain(self.cuts.iter().filter(|c| !c.done).map(|c| c.at))
            .chain(self.next_thrust_sample().filter(|&s| s > after))
            .chain(self.model.wind.iter().filter_map(|w| w.next_corner(after)))
            .chain(
                self.model
                    .tethers
                    .iter()
                    .filter_map(|t| t.drum.next_corner(after)),
            )
            .min_by(f64::total_cmp)
    }

    /// One step: fixed (shortened to end exactly on an event or on the end time) or adaptive.
    /// Returns the Newton iterations it took.
    pub fn step(&mut self) -> Result<usize, StepError> {
        // Before the step's end is chosen: the next sample is a landing.
        self.sample_thrust();
        // The previous step's end power is this step's start, unless an event between them
        // (a split, a merge, a rectification) changed the state.
        let before = self.model.wind.is_some().then(|| {
            let state = match self.power_end.take() {
                Some((t, n, p)) if t == self.t && n == self.z.len() => p,
                _ => self.model.state_power(self.t, &self.z),
            };
            let thrust = self.model.thrust_power(self.t, &self.z);
            (self.t, Power { thrust, ..state })
        });
        // The drums' power at the step's start, less its multipliers' part where the last
        // step's end does not give them.
        let drums = self.model.drums_turn(self.t).then(|| {
            let (t0, lam) = (self.t, self.drum_lambda.take());
            let same_layout = self.drum_lambda_layout == self.model.layout.id;
            let lam = lam.filter(|(t, _)| *t == t0 && same_layout);
            let zero = vec![0.0; self.model.tethers.len()];
            let p0 = self
                .model
                .drum_power(t0, &self.z, lam.as_ref().map_or(&zero, |(_, l)| l));
            let speeds: Vec<f64> = self
                .model
                .tethers
                .iter()
                .map(|x| x.drum.speed_at(t0))
                .collect();
            (t0, p0, lam.is_none().then_some(speeds))
        });
        let iterations = if self.adaptive.is_some() {
            self.adaptive_step()?
        } else {
            let h = self.fixed_step_size();
            let t = self.t;
            let iterations = self.fixed_step().map_err(|source| StepError::Halved {
                step: self.steps + 1,
                t,
                dt: self.dt,
                source,
            })?;
            self.record_step(h);
            iterations
        };
        if let Some((t0, mut p0, speeds)) = drums {
            let lam2 = |theta: f64| {
                let lam = self.multipliers_at_fraction(theta);
                (0..self.model.tethers.len())
                    .map(|j| {
                        lam.get(self.model.layout.lam_off[j] + 3)
                            .copied()
                            .unwrap_or(0.0)
                    })
                    .collect::<Vec<f64>>()
            };
            if let Some(speeds) = speeds {
                // The first step, or one after a change of the state: the multipliers at its
                // start from its own stages (an adaptive step ends with its second half).
                let start = if self.adaptive.is_some() { -1.0 } else { 0.0 };
                p0 += lam2(start)
                    .iter()
                    .zip(&speeds)
                    .map(|(l, v)| l * v)
                    .sum::<f64>();
            }
            let end = lam2(1.0);
            let p1 = self.model.drum_power(self.t, &self.z, &end);
            self.run.outcome.drum_work += 0.5 * (self.t - t0) * (p0 + p1);
            self.drum_lambda = Some((self.t, end));
            self.drum_lambda_layout = self.model.layout.id;
        }
        for d in &mut self.model.departed {
            d.advance(&self.model.orbit, self.t);
        }
        if let Some((t0, p0)) = before {
            let p1 = self.model.external_power(self.t, &self.z);
            self.power_end = Some((self.t, self.z.len(), p1));
            let h = 0.5 * (self.t - t0);
            self.work.esail += h * (p0.esail + p1.esail);
            self.work.thrust += h * (p0.thrust + p1.thrust);
            self.work.control += h * (p0.control + p1.control);
        }
        Ok(iterations)
    }

    fn fixed_step_size(&self) -> f64 {
        self.fixed_step_end().0 - self.t
    }

    /// The end of the next fixed step on the segment's grid, cut to an event or the end time
    /// when it would reach past (or within round-off of) one; `true` when cut.
    fn fixed_step_end(&self) -> (f64, bool) {
        let mut t_next = self.seg_start + (self.seg_steps + 1) as f64 * self.dt;
        let mut cut = false;
        for limit in self
            .next_event()
            .into_iter()
            .chain(std::iter::once(self.t_end))
        {
            if t_next >= limit - 1e-9 * self.dt {
                t_next = limit;
                cut = true;
            }
        }
        (t_next, cut)
    }

    fn record_step(&mut self, h: f64) {
        let out = &mut self.run.outcome;
        out.dt_min = if out.dt_min == 0.0 {
            h
        } else {
            out.dt_min.min(h)
        };
        out.dt_max = out.dt_max.max(h);
        self.run.window.dt = h;
    }

    /// The next time a step must end on: a jam, an output row, the end time.
    fn next_landing(&self) -> f64 {
        let row = self.run.next_row as f64 * self.interval;
        self.next_event()
            .into_iter()
            .chain([self.t_end, row])
            .filter(|&x| x > self.t)
            .fold(f64::INFINITY, f64::min)
    }

    /// One adaptive step: a full step and two half steps from the same state; the half steps
    /// are kept if the error estimate from their difference is within the tolerances, else
    /// the step is redone smaller (also after a Newton failure, or when an element whose axial
    /// vibration the half step does not resolve changed between slack and taut: then the step
    /// goes straight to one that resolves it). Ends exactly on output times, jams and the end.
    fn adaptive_step(&mut self) -> Result<usize, StepError> {
        let mut ad = self.adaptive.expect("adaptive stepping");
        // The thrust was sampled in [`Self::step`]: a rejected try restarts from the same
        // state and the same held thrust.
        let target = self.next_landing();
        let t0 = self.t;
        let mut iterations = 0;
        let mut rejected_here = 0u64;
        let mut why = String::new();
        if self.saved.is_empty() {
            self.saved.resize_with(1, Default::default);
        }
        loop {
            let wanted = ad.control.h.min(ad.dt_max);
            if wanted < ad.dt_min {
                self.adaptive = Some(ad);
                return Err(StepError::BelowMinimum {
                    step: self.steps + 1,
                    t: t0,
                    h: wanted,
                    dt_min: ad.dt_min,
                    rejected: rejected_here,
                    why,
                });
            }
            let remaining = target - t0;
            let (h, lands) = if wanted >= remaining * (1.0 - 1e-12) {
                (remaining, true)
            } else {
                // Even steps to the landing rather than full ones and a sliver: a steady
                // proposal then gives the same step again (and its Newton factors are reused).
                let n = (remaining / wanted).ceil();
                (remaining / n, false)
            };
            self.saved[0].0.clone_from(&self.z);
            self.integrator.save_history(&mut self.saved[0].1);
            let half = 0.5 * h;
            // The two half steps (the solution kept), then the full step from the same state
            // with their stage polynomials as its predictor (the error estimate).
            let mut result = self.integrator.step(&self.model, t0, half, &mut self.z);
            if let Ok(rep) = &result {
                iterations += rep.newton.iterations;
                self.first_half.clear();
                self.first_half
                    .extend_from_slice(self.integrator.last_stages());
                result = self
                    .integrator
                    .step(&self.model, t0 + half, half, &mut self.z);
                if let Ok(rep) = &result {
                    iterations += rep.newton.iterations;
                    self.fine.clone_from(&self.z);
                    self.integrator.save_history(&mut self.fine_history);
                    self.z.clone_from(&self.saved[0].0);
                    self.integrator
                        .predict_over(&self.model, &self.first_half, half);
                    result = self.integrator.step(&self.model, t0, h, &mut self.z);
                    if let Ok(rep) = &result {
                        iterations += rep.newton.iterations;
                    }
                    std::mem::swap(&mut self.coarse, &mut self.z);
                    self.z.clone_from(&self.fine);
                    self.integrator.restore_history(&self.fine_history);
                }
            }
            let verdict = match result {
                Err(e) => Err((0.25 * h, format!("Newton failed: {e}"))),
                Ok(_) => {
                    self.model.error_groups(&self.saved[0].0, &mut self.groups);
                    self.model
                        .drop_axial_difference(&self.z, ad.along, &mut self.coarse);
                    let err =
                        adaptive::error_norm(&self.coarse, &self.z, &self.groups, ad.rtol, ad.atol);
                    if self
                        .model
                        .unresolved_slack_change(&self.saved[0].0, &self.z, half)
                    {
                        let w = self.model.fastest_axial_frequency(&self.z);
                        Err((
                            (0.5 * h).min(1.8 / w),
                            "an unresolved slack/taut change".into(),
                        ))
                    } else if err.is_nan() || err > 1.0 {
                        let mut c = ad.control;
                        c.reject(h, err);
                        Err((c.h, format!("error estimate {err:.3e} > 1")))
                    } else {
                        Ok(err)
                    }
                }
            };
            match verdict {
                Ok(err) => {
                    let proposal = ad.control.h;
                    ad.control.accept(h, err);
                    if h < proposal {
                        // Shortened to land on a time: that says nothing against the proposal.
                        ad.control.h = ad.control.h.max(proposal);
                    }
                    if rejected_here > 0 {
                        // No growth right after a rejection (as Hairer's codes): the step that
                        // just failed lies in that direction.
                        ad.control.h = ad.control.h.min(proposal);
                    }
                    self.adaptive = Some(ad);
                    self.steps += 1;
                    self.t = if lands { target } else { t0 + h };
                    self.record_step(h);
                    self.apply_events();
                    return Ok(iterations);
                }
                Err((next, reason)) => {
                    self.z.clone_from(&self.saved[0].0);
                    self.integrator.restore_history(&self.saved[0].1);
                    ad.control.h = next;
                    self.run.outcome.rejected += 1;
                    rejected_here += 1;
                    why = reason;
                }
            }
        }
    }

    /// The time of the next thrust sample, for the laws that read the state.
    fn next_thrust_sample(&self) -> Option<f64> {
        self.thrust_period
            .map(|period| self.thrust_samples as f64 * period)
    }

    /// The thrust for the coming step. The Coriolis and libration laws are a controller with
    /// its own clock: sampled every `thrust.sample_s` and held in between (a zero-order hold),
    /// with every step ending on the samples ([`Self::next_event`]), so that neither a fixed
    /// `dt_s` nor the adaptive step size changes what the controller reads or commands. The
    /// constant law reads nothing and is set at every step.
    fn sample_thrust(&mut self) {
        let Some(period) = self.thrust_period else {
            return self.command_thrust();
        };
        if self.t >= self.thrust_samples as f64 * period - 1e-9 * self.dt {
            self.command_thrust();
            // Counted from the time, so that a checkpoint without the count resumes on the
            // clock instead of catching up sample by sample.
            self.thrust_samples = (self.t / period + 1e-9).floor() as u64 + 1;
        }
    }

    /// Set every tether's thrust from its law and the current state.
    fn command_thrust(&mut self) {
        let t = self.t;
        for j in 0..self.model.tethers.len() {
            let tether = &self.model.tethers[j];
            let reading = if tether.thrust_law.kind == crate::tether::thrust::Kind::Constant {
                // The constant law reads nothing.
                None
            } else {
                let (alpha, alpha_rate) =
                    crate::observe::in_plane_angle_and_rate(&self.model, &self.z, j);
                let (b1, bn) = (self.model.node(j, 0), self.model.node(j, tether.elements()));
                let v3 =
                    |at: usize| nalgebra::Vector3::new(self.z[at], self.z[at + 1], self.z[at + 2]);
                let chord = v3(bn) - v3(b1);
                Some(crate::tether::thrust::Reading {
                    speed: tether.drum.speed_at(t),
                    length: self.z[bn + 3] - tether.p_drum(t),
                    chord_rate: chord.dot(&(v3(bn + 4) - v3(b1 + 4))) / chord.norm(),
                    tip_mass: tether.tip_mass,
                    mu: tether.section.mu,
                    alpha,
                    alpha_rate,
                })
            };
            let law = tether.thrust_law;
            let force = match reading {
                Some(r) => law.force(&r),
                None if !law.on => 0.0,
                None if law.max_force.is_finite() => law.force.clamp(-law.max_force, law.max_force),
                None => law.force,
            };
            self.model.tethers[j].thrust = force;
        }
    }

    /// One fixed step, shortened to end exactly on an event or on the end time.
    fn fixed_step(&mut self) -> Result<usize, newton::Failure> {
        let (t_next, cut) = self.fixed_step_end();
        let h = t_next - self.t;
        let iterations = self.advance(self.t, h, 0)?;
        self.steps += 1;
        self.t = t_next;
        if cut {
            self.seg_start = t_next;
            self.seg_steps = 0;
        } else {
            self.seg_steps += 1;
        }
        self.apply_events();
        Ok(iterations)
    }

    /// Integrate over `[t, t + h]`, halving the step (down to `h / 2^MAX_HALVINGS`) where
    /// Newton fails (a slack/taut kink, a jam transient) or where an element whose axial
    /// vibration the step does not resolve changes between slack and taut. Gauss-Legendre has
    /// no numerical damping: stepping such an element across the kink of its tension law with
    /// `omega dt > 1` pumps energy into it (seen: fine meshes of slack tethers at the paper's
    /// dt gaining 10^7 times their energy), so those transitions are resolved in time instead.
    ///
    /// Where more elements cross than the halvings that would resolve them have steps, the
    /// halvings in between would each be redone too (4 x 200 unstretched: every level of
    /// every step): the step goes straight to that level's equal parts. At the deepest level a
    /// change still unresolved is accepted and counted ([`Outcome::unresolved_switches`]).
    ///
    /// Switches come in bursts (a tether going slack or taut along its length: 60 of the 64
    /// elements of the unstretched matched model at n = 16 in one step). A step that had to
    /// resolve one remembers the level it went down to, and the next step starts there instead
    /// of trying the whole step and each halving first; the burst is over after a step none of
    /// whose parts saw a switch the whole step would not have resolved. This halves the work of
    /// that model's switches and steadies it (92-120 factorisations over five Newton
    /// tolerances, where trying every level first gave 496-1061; BENCHMARKS.md).
    fn advance(&mut self, t: f64, h: f64, depth: u32) -> Result<usize, newton::Failure> {
        if depth > 0 {
            self.deepest = self.deepest.max(depth);
            return self.advance_part(t, h, depth);
        }
        self.whole_h = h;
        self.deepest = 0;
        self.burst_seen = false;
        let iterations = if self.burst > 0 && self.model.fastest_axial_frequency(&self.z) * h > 1.0
        {
            self.advance_parts(t, h, 0, self.burst)?
        } else {
            self.advance_part(t, h, 0)?
        };
        self.burst = if self.burst_seen { self.deepest } else { 0 };
        Ok(iterations)
    }

    /// [`Self::advance`] over `2^levels` equal parts of `[t, t + h]`.
    fn advance_parts(
        &mut self,
        t: f64,
        h: f64,
        depth: u32,
        levels: u32,
    ) -> Result<usize, newton::Failure> {
        // A power of two: the parts' size is exact, and two parts are the halves as before.
        let parts = 1u32 << levels;
        let hp = h / f64::from(parts);
        self.run.outcome.substeps += u64::from(parts);
        let mut iterations = 0;
        for i in 0..parts {
            iterations += self.advance(t + f64::from(i) * hp, hp, depth + levels)?;
        }
        Ok(iterations)
    }

    /// One attempt at `[t, t + h]` at halving level `depth`, redone in parts where needed.
    fn advance_part(&mut self, t: f64, h: f64, depth: u32) -> Result<usize, newton::Failure> {
        let d = depth as usize;
        let fastest = self.model.fastest_axial_frequency(&self.z);
        let watched = fastest * h > 1.0;
        let redo = depth < MAX_HALVINGS;
        // A part watched for the burst's sake: for switches the whole step would not resolve.
        let track = depth > 0 && fastest * self.whole_h > 1.0;
        if watched || track {
            // One buffer per halving level, reused from step to step.
            if self.saved.len() <= d {
                self.saved.resize_with(d + 1, Default::default);
            }
            crate::integrate::copy_into(&mut self.saved[d].0, &self.z);
            if redo {
                self.integrator.save_history(&mut self.saved[d].1);
            }
        }
        let result = self.integrator.step(&self.model, t, h, &mut self.z);
        let crossings = match &result {
            Ok(_) if watched => self
                .model
                .unresolved_slack_changes(&self.saved[d].0, &self.z, h),
            _ => None,
        };
        self.burst_seen |= match &result {
            Ok(_) if depth == 0 => crossings.is_some(),
            Ok(_) if track => {
                self.model
                    .unresolved_slack_change(&self.saved[d].0, &self.z, self.whole_h)
            }
            _ => false,
        };
        // Levels to go down by, if the step is redone.
        let levels = match (&result, crossings) {
            (Err(_), _) if redo => Some(1),
            (Ok(_), Some((count, w))) if redo => {
                let need = ((w * h).log2().ceil() as u32).clamp(1, MAX_HALVINGS - depth);
                // Only below a level that was redone itself (one dense burst does not make
                // the rest of the step dense), and only across three levels or more (fewer
                // save little, and the matched model's sparse switches, at `omega h` up to 8,
                // keep their halvings).
                Some(if depth > 0 && need >= 3 && count >= 1 << need {
                    need
                } else {
                    1
                })
            }
            (Ok(_), Some(_)) => {
                self.run.outcome.unresolved_switches += 1;
                None
            }
            _ => None,
        };
        let Some(levels) = levels else {
            return result.map(|rep| rep.newton.iterations);
        };
        if watched {
            self.z.clone_from(&self.saved[d].0);
            self.integrator.restore_history(&self.saved[d].1);
        }
        self.advance_parts(t, h, depth, levels)
    }

    /// Merge every drum element that, reeling in, has shrunk below `L_min` into its
    /// neighbour ([`Model::due_drum_merges`]), and split every one that has reached `L_max`;
    /// returns how many were split (the merges are counted in the outcome). A tether at
    /// `deployment.max_elements` first merges two elements away from the drum
    /// ([`Model::merge_candidate`]); one with no pair to merge keeps its drum element growing.
    /// The run loop calls it after every step; a caller stepping with [`Self::step`] does too.
    pub fn apply_splits(&mut self) -> u64 {
        for j in self.model.due_drum_merges(self.t, &self.z) {
            self.apply_merge(j, 1);
        }
        let due = self.model.due_splits(&self.z);
        let mut splits = 0;
        for &j in &due {
            let tether = &self.model.tethers[j];
            if tether
                .max_elements
                .is_some_and(|max| tether.elements() >= max)
            {
                let Some(k) = self.model.merge_candidate(j) else {
                    continue;
                };
                self.apply_merge(j, k);
            }
            let stages = self.integrator.last_stages().to_vec();
            let (z, stages) = self.model.split_drum_element(j, &self.z, &stages);
            self.z = z;
            self.integrator.set_history(&self.model, stages);
            splits += 1;
        }
        splits
    }

    /// Merge the two elements of tether `j` sharing node `k` ([`Model::merge_node`]); counts
    /// it and returns the change of the system's energy (kinetic + strain, J), which is also
    /// summed in the outcome.
    pub fn apply_merge(&mut self, j: usize, k: usize) -> f64 {
        let e0 = observe(&self.model, self.t, &self.z, &[]).energy;
        let stages = self.integrator.last_stages().to_vec();
        let (z, stages) = self.model.merge_node(j, k, self.t, &self.z, &stages);
        self.z = z;
        self.integrator.set_history(&self.model, stages);
        let de = observe(&self.model, self.t, &self.z, &[]).energy - e0;
        self.run.outcome.merges += 1;
        self.run.outcome.merge_energy += de;
        de
    }

    /// The first tether (and angle) whose libration passed 90 deg, with the crossing time
    /// interpolated inside the last step (`before`, `now`: the tethers' chords at its ends;
    /// their angles are taken only where a chord may have passed).
    fn wrapped(
        &self,
        before: &[Vector3<f64>],
        now: &[Vector3<f64>],
        t_before: f64,
    ) -> Option<Wrap> {
        let limit = std::f64::consts::FRAC_PI_2;
        for j in 0..self.model.tethers.len() {
            if !chord_may_wrap(&now[j]) {
                continue;
            }
            let ((a, b), (a0, b0)) = (chord_angles(&now[j]), chord_angles(&before[j]));
            for (name, now, then) in [("alpha", a, a0), ("beta", b, b0)] {
                if now.abs() > limit {
                    let f = ((limit - then.abs()) / (now.abs() - then.abs())).clamp(0.0, 1.0);
                    let time_s = t_before + f * (self.t - t_before);
                    let tether = &self.model.tethers[j];
                    let zb = |i: usize| self.z[self.model.node(j, i) + 3];
                    let len_now = zb(tether.elements()) - zb(0);
                    let length_m = len_now - tether.drum.speed_at(self.t) * (self.t - time_s);
                    return Some(Wrap {
                        tether: j + 1,
                        time_s,
                        length_m,
                        angle: name.to_string(),
                    });
                }
            }
        }
        None
    }

    fn chords_into(&self, out: &mut Vec<Vector3<f64>>) {
        chords_into(&self.model, &self.z, out);
    }

    /// Jams due at the current time: the drum stops and the thrust switches off; the state is
    /// made consistent with the new velocity constraint (`p_dot_1 := 0`). Then the cuts due
    /// ([`Model::cut`]): the tether loses its outer part to a departed body.
    fn apply_events(&mut self) {
        // First: it carries the predictor over, which a jam may then restart.
        self.rectify();
        let t = self.t;
        let mut changed = false;
        for jam in &mut self.jams {
            let b = self.model.node(jam.tether, 0);
            let tether = &mut self.model.tethers[jam.tether];
            if !jam.jammed && jam.at <= t + 1e-12 {
                jam.jammed = true;
                tether.drum.stop(t);
                if jam.thrust_off {
                    tether.thrust_law.on = false;
                    tether.thrust = 0.0;
                }
                self.z[b + 7] = 0.0;
                changed = true;
            }
            if jam.jammed && !jam.released && jam.release.is_some_and(|r| r <= t + 1e-12) {
                // The jam clears: the drum runs its reel again for what is left, and a thrust
                // the jam switched off comes back on (the next sample sets it).
                jam.released = true;
                let paid = tether.drum.paid(t);
                tether.drum = tether.reel.restarted(t, paid);
                // A cut tether has no remote unit to thrust (and no tip mass).
                if jam.thrust_off && tether.tip_mass > 0.0 {
                    tether.thrust_law.on = true;
                }
                self.z[b + 7] = -tether.drum.speed_at(t);
                changed = true;
            }
        }
        // A drum without a ramp stops at its target length as a jam does.
        for j in 0..self.model.tethers.len() {
            let tether = &mut self.model.tethers[j];
            if tether.drum.stops_abruptly_at(t) {
                tether.drum.stop(t);
                let b = self.model.node(j, 0);
                self.z[b + 7] = 0.0;
                changed = true;
            }
        }
        for c in 0..self.cuts.len() {
            let cut = self.cuts[c];
            if cut.done || cut.at > t + 1e-12 {
                continue;
            }
            self.cuts[c].done = true;
            let j = cut.tether;
            let tether = &self.model.tethers[j];
            let p_drum = self.z[self.model.node(j, 0) + 3];
            let p_tip = self.z[self.model.node(j, tether.elements()) + 3];
            let p_m = match cut.point {
                CutPoint::Fraction(f) => p_drum + f * (p_tip - p_drum),
                CutPoint::Material(p) => p,
            };
            if !(p_m > p_drum && p_m < p_tip) {
                // Validation replays the drum to refuse this; a drum it did not foresee.
                self.run.outcome.status = Status::Failed;
                self.run.outcome.message = format!(
                    "cut[{c}]: p_m = {p_m} m is not in tether {}'s deployed material \
                     ({p_drum} to {p_tip} m) at t = {t} s",
                    j + 1
                );
                continue;
            }
            self.z = self.model.cut(j, p_m, t, &self.z);
            self.integrator.set_history(&self.model, Vec::new());
            self.run.outcome.cuts.push(CutRecord {
                tether: j + 1,
                time_s: t,
                p_m,
                length_m: p_m - p_drum,
                departed_mass_kg: self.model.departed.last().map_or(0.0, |d| d.mass),
            });
            changed = true;
        }
        if changed {
            // The constraint and the thrust changed: restart the predictor and linearise anew.
            self.integrator.reset_history();
            self.integrator.invalidate();
        }
    }

    /// Re-base the Encke reference on the osculating Kepler orbit of the centre of mass when
    /// that has drifted `orbit.rectify_m` from it, and shift every stored position and
    /// velocity by the change, so that the absolute state is the same to the round-off of the
    /// stored values. The predictor's stage derivatives of the positions (velocities) lose
    /// the velocity shift; those of the velocities change by the difference of the two
    /// references' accelerations, a tidal 1e-9 m/s^2 at 100 km, left to Newton. Without
    /// gravity the reference is not an orbit of anything, and stays.
    fn rectify(&mut self) {
        if !self.model.orbit.gravity {
            return;
        }
        let (cm, _) = crate::observe::centre_of_mass(&self.model, self.t, &self.z);
        if cm.norm() > self.rectify_m {
            self.rectify_now();
        }
    }

    /// `Self::rectify` now, whatever the distance; whether it did (not without gravity, or
    /// on an unbound orbit).
    pub fn rectify_now(&mut self) -> bool {
        if !self.model.orbit.gravity {
            return false;
        }
        let (cm, v) = crate::observe::centre_of_mass(&self.model, self.t, &self.z);
        let Some(shift) = self.model.orbit.rectify(self.t, &cm, &v) else {
            return false;
        };
        let (dx, dv) = (shift.position, shift.velocity);
        let nz = self.model.layout.n_z;
        let mut stages = self.integrator.last_stages().to_vec();
        let with_stages = stages.len() == 2 * (nz + self.model.layout.n_lam);
        let mut points = vec![(crate::hub::POS, crate::hub::VEL)];
        for j in 0..self.model.tethers.len() {
            for i in 0..self.model.tethers[j].nodes() {
                let b = self.model.node(j, i);
                points.push((b, b + 4));
            }
        }
        for (at, vel) in points {
            for i in 0..3 {
                self.z[at + i] -= dx[i];
                self.z[vel + i] -= dv[i];
                if with_stages {
                    stages[at + i] -= dv[i];
                    stages[nz + at + i] -= dv[i];
                }
            }
        }
        for d in &mut self.model.departed {
            d.position -= dx;
            d.velocity -= dv;
        }
        if with_stages {
            self.integrator.set_history(&self.model, stages);
        }
        self.run.outcome.rectifications += 1;
        true
    }

    pub fn done(&self) -> bool {
        self.t >= self.t_end - 1e-9 * self.dt
    }

    /// Whether the run has ended (end time, wrap or failure).
    pub fn finished(&self) -> bool {
        self.done() || self.run.outcome.status != Status::Completed
    }

    /// Run to the end, writing a row at `t = 0` and then one per output interval. A restored
    /// simulation continues where its checkpoint left off.
    pub fn run(&mut self, sink: &mut dyn Sink) -> anyhow::Result<Outcome> {
        // The row at t = 0 waits for the first step: its stage multipliers, extrapolated back
        // to t = 0, give the initial drum force.
        let mut first = (!self.run.first_row_written).then(|| self.observe());
        let (mut chords, mut now) = (Vec::new(), Vec::new());
        self.chords_into(&mut chords);
        while !self.finished() {
            let t_before = self.t;
            match self.step() {
                Ok(iters) => {
                    let res = self.integrator.last_residual;
                    let (win, out) = (&mut self.run.window, &mut self.run.outcome);
                    win.newton_iters_max = win.newton_iters_max.max(iters);
                    win.residual_max = win.residual_max.max(res);
                    out.newton_iters_max = out.newton_iters_max.max(iters);
                    out.newton_iters_total += iters as u64;
                    out.residual_max = out.residual_max.max(res);
                }
                Err(e) => {
                    self.run.outcome.status = Status::Failed;
                    self.run.outcome.residual_history = e.history().to_vec();
                    self.run.outcome.message = e.to_string();
                    break;
                }
            }
            if let Some(mut obs) = first.take() {
                // An adaptive step ends with its second half step: t = 0 is one half back.
                let start = if self.adaptive.is_some() { -1.0 } else { 0.0 };
                let lam = self.multipliers_at_fraction(start);
                for (j, t) in obs.tethers.iter_mut().enumerate() {
                    let lo = self.model.layout.lam_off[j];
                    t.drum_force = lam.get(lo + 3).copied().unwrap_or(f64::NAN);
                }
                self.run.outcome.constraint_residual_max = obs.constraint_residual();
                sink.row(&self.model, &obs, &Window::default())?;
                self.run.first_row_written = true;
            }
            self.chords_into(&mut now);
            let wrap = self.wrapped(&chords, &now, t_before);
            if wrap.is_some() {
                self.run.outcome.status = Status::Wrapped;
                self.run.outcome.wrap = wrap;
            } else {
                let splits = self.apply_splits();
                self.run.outcome.splits += splits;
                if splits > 0 {
                    self.chords_into(&mut chords);
                } else {
                    std::mem::swap(&mut chords, &mut now);
                }
            }
            let row_due = self.t >= self.run.next_row as f64 * self.interval - 1e-9 * self.dt;
            if row_due || self.finished() {
                let obs = self.observe();
                let out = &mut self.run.outcome;
                out.constraint_residual_max =
                    out.constraint_residual_max.max(obs.constraint_residual());
                sink.row(&self.model, &obs, &self.run.window)?;
                self.run.window = Window::default();
                while self.run.next_row as f64 * self.interval <= self.t + 1e-9 * self.dt {
                    self.run.next_row += 1;
                }
            }
            self.sync_outcome();
            sink.after_step(self)?;
            if !self.finished() && sink.stop_requested() {
                self.run.outcome.status = Status::Interrupted;
                self.run.outcome.message =
                    format!("interrupted after the step to t = {} s", self.t);
                break;
            }
        }
        if let Some(obs) = first.take() {
            // The first step failed: the initial row still belongs in the output.
            sink.row(&self.model, &obs, &self.run.window)?;
            self.run.first_row_written = true;
        }
        self.sync_outcome();
        Ok(self.run.outcome.clone())
    }

    fn sync_outcome(&mut self) {
        let out = &mut self.run.outcome;
        out.t_final = self.t;
        out.steps = self.steps;
        out.factorizations = self.integrator.factorizations();
        out.single_rejected = self.integrator.single_rejected();
        out.fallbacks = self.integrator.fallbacks();
    }
}
