//! Benchmark suite: steps per second, Newton iterations and factorisations
//! per step, wall and CPU time, for
//!
//! * `exudyn`: the matched model of the Exudyn peer (`../shared/peers/exudyn/`), pre-stretched
//!   and unstretched, n = 1, 2, 4, 8, 16 elements a tether, with the peer run beside each
//!   model when a Python with exudyn is given; targets 8x (pre-stretched) and 5x the peer;
//! * `caseA`: case A over 10 s, constant length, pre-meshed into n = 1, 2, 4, 8, 16 equal
//!   elements per tether, with 1 kg tip masses and no pre-stretch (esail alone: the peer
//!   has no model of case A);
//! * `caseE`: case E (deployment with splitting) over its first 160 s and its full 750 s,
//!   default and structured solver; target: the full run in at most 15 s wall;
//! * `scaling`: constant-length spinning sails of 4, 16, 64, 100 tethers x 1..64 elements;
//!   targets: 100 x 32 at >= 1,500 steps/s, and seconds per step growing at most like
//!   (total elements)^1.1 (least-squares slope of log(s/step) vs log(elements));
//! * `solver`: both linear solvers from 4 x 2 to 100 x 32, and two threads on the largest;
//! * `setup`: model build and first step of 4 x 1,000 and 4 x 10,000 elements;
//! * `refresh`: steps that refactorise, 4 x 1,000 and 100 x 32, one and two threads;
//! * `large` (with `--large`): 100 x 640 and 4 x 16,000 elements, one and two threads.
//!
//! Only the stepping loop is timed (`Instant` around it; building the model, validation and
//! the initial state are not). The model steps on one thread, as the Exudyn comparison
//! requires.
//! Memory: before each point the kernel's peak-RSS counter is reset (`5` written to
//! `/proc/self/clear_refs`) and `VmHWM` is read after the point, so each point's memory is the
//! peak RSS it reached minus the RSS before it was built; where the reset is refused the
//! growth of `VmRSS` while the point's model is alive is reported instead (allocator reuse of
//! freed memory can then hide part of it). Either figure includes allocator slack and page
//! granularity: only the large points say much.

use esail::case::{self, Case};
use esail::observe::Observation;
use esail::sim::{Outcome, Simulation, Sink, Status, Window};
use esail::system::Model;
use std::time::Instant;

mod tables;
pub use tables::markdown;

/// One measured point.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchPoint {
    /// `caseA`, `caseE` or `scaling`.
    pub group: String,
    /// Names the point inside its group (`n=4`, `750s`, `100x32`).
    pub label: String,
    pub tethers: usize,
    /// Elements per tether at the start (case E splits: more later).
    pub elements_per_tether: usize,
    /// Simulated time covered by the timed steps (s).
    pub simulated_s: f64,
    /// Timed steps.
    pub steps: u64,
    /// Wall time of the timed stepping loop (s).
    pub wall_s: f64,
    /// CPU time (user + system, all threads of the process) over the timed loop (s): on a
    /// shared machine the wall time includes waiting for a core, this does not.
    pub cpu_s: f64,
    pub steps_per_s: f64,
    /// Newton iterations per timed step (NaN where not known: a `caseE` point stopped by its
    /// wall budget).
    pub newton_iters_per_step: f64,
    /// Numeric LU factorisations per timed step.
    pub factorizations_per_step: f64,
    /// Exudyn's steps per second for the same point, where one was measured.
    pub reference_steps_per_s: Option<f64>,
    /// esail's steps/s over the peer's of each back-to-back pair of runs (`--repeat`), where
    /// the peer ran beside this point. Their median is the `exudyn` table's ratio: on a guest
    /// whose speed changes from one minute to the next, the fastest of each side can come from
    /// different minutes, a pair rarely does.
    pub pair_ratios: Vec<f64>,
    /// Why the point stopped early, how it was sampled, or how the run ended; empty if it
    /// ran its whole window normally.
    pub note: String,
    /// Memory of the point (KiB): its peak RSS minus the RSS before it was built (if
    /// `hwm_reset`), else the RSS growth while its model was alive.
    pub mem_kib: Option<u64>,
    /// `VmHWM` read after the point (KiB): since the reset before it if `hwm_reset`, else the
    /// whole process so far.
    pub vm_hwm_kib: Option<u64>,
    /// Whether the peak-RSS counter could be reset before the point.
    pub hwm_reset: bool,
    /// The process's peak RSS (bytes, `VmHWM`, as `summary.json`'s `peak_rss_bytes`) read
    /// after the point: the reset clears it too, so with `hwm_reset` it is the point's own
    /// peak (what was resident before it included), else the whole process's so far.
    pub peak_rss_bytes: Option<u64>,
}

/// What to run.
#[derive(Debug, Clone, Default)]
pub struct BenchOptions {
    /// Shorter simulated windows and fewer points, for smoke tests.
    pub quick: bool,
    /// Run only the points whose group name contains this, or whose `group/label` equals it
    /// (`scaling/100x32`).
    pub filter: Option<String>,
    /// A Python with exudyn: the `exudyn` group then runs the peer model beside each point,
    /// so that the ratios come from one run on one machine.
    pub exudyn_python: Option<std::path::PathBuf>,
    /// The peer script (`spin_tethers.py` of `../shared/peers/exudyn/`).
    pub exudyn_script: std::path::PathBuf,
    /// Also the `large` group: 100 x 640 and 4 x 16,000 elements, one and two threads
    /// (minutes, gigabytes).
    pub large: bool,
    /// Measure every point this many times (0 counts as 1) and keep the fastest; the peer is
    /// run as often, alternating with esail's first point of its model, and its fastest kept.
    /// On a shared or throttled machine one window of either side can be slowed by half.
    pub repeat: usize,
}

/// Where the peer script is looked for by default (relative to the repository).
pub const EXUDYN_SCRIPT: &str = "../shared/peers/exudyn/spin_tethers.py";

/// `caseE` target: the full 750 s in at most this wall time (s).
pub const TARGET_CASE_E_WALL_S: f64 = 15.0;
/// `deploy` group: `sail-100x20km`'s whole run on two threads in at most this many times
/// `deploy-20km`'s on one.
pub const TARGET_SAIL_OVER_DEPLOY: f64 = 8.0;
/// `scaling` target: 100 tethers x 32 elements at least this many steps per second.
pub const TARGET_100X32_STEPS_PER_S: f64 = 1500.0;
/// `scaling` target: fitted exponent of seconds per step vs total elements at most this.
pub const TARGET_EXPONENT: f64 = 1.1;
/// `scaling` target: the cost per element and step of every sail from
/// [`FLAT_MIN_ELEMENTS`] elements on (with `--large`, to 64,000) within this fraction of
/// the middle of its range.
pub const TARGET_FLAT: f64 = 0.25;
/// The smallest sail (total elements) the flat-cost target covers.
pub const FLAT_MIN_ELEMENTS: usize = 64;

/// Wall budgets (s): a point that has not finished by then stops and reports what it did.
const BUDGET_CASE_A_S: f64 = 60.0;
const BUDGET_CASE_E_S: f64 = 180.0;
const BUDGET_SCALING_S: f64 = 10.0;
const BUDGET_DEPLOY_S: f64 = 300.0;

/// The `deploy` group's window: the tethers' first 540 m, through their first four splits
/// (5 elements a tether), about 15 s of wall for the sail on two threads. The whole runs'
/// ratio is larger: most of their time is spent at 16 elements a tether.
const DEPLOY_WINDOW_S: f64 = 3000.0;

/// The `deploy` group's two cases and their threads, the four tethers first.
pub const DEPLOY_PAIR: [(&str, usize); 2] = [("deploy-20km", 1), ("sail-100x20km", 2)];

/// How a point is stepped.
#[derive(Debug, Clone, Copy)]
enum Mode {
    /// `Simulation::step` from 0 to `t_end_s` (cases without events: no splits, no jams).
    Window { budget_s: f64 },
    /// A cost sample: `warmup` untimed steps (symbolic analysis, cold predictor), then timed
    /// steps until both `min_steps` and `min_wall_s` are reached, or `budget_s`.
    Sample {
        warmup: u64,
        min_steps: u64,
        min_wall_s: f64,
        budget_s: f64,
    },
    /// `Simulation::run` to `t_end_s` with a sink that writes nothing: splits, wrap checks and
    /// observations included, as in `esail run` less its output.
    Run { budget_s: f64 },
    /// The set-up and the first step, timed together: model build, pre-stretched equilibrium,
    /// symbolic analysis, first factorisation, cold-predictor Newton.
    First,
    /// Steps that refactorise: after the first step and one refresh (the analysis, then the
    /// record of the places), `repeats` steps each with the factors dropped first.
    Refresh { repeats: u64 },
}

struct Spec {
    group: &'static str,
    label: String,
    case: Case,
    mode: Mode,
    /// Run in a pool of this many threads (`None`: the global pool, `--threads`).
    threads: Option<usize>,
    /// Arguments of the peer script for the same model (the `exudyn` group).
    peer: Option<Vec<String>>,
}

impl Spec {
    fn selected(&self, filter: Option<&str>) -> bool {
        match filter {
            None => true,
            Some(f) => self.group.contains(f) || format!("{}/{}", self.group, self.label) == f,
        }
    }
}

/// Case A as the Exudyn comparison ran it: constant length, `n` equal elements, 1 kg tips,
/// no pre-stretch, dt = 5e-4 s.
fn case_a(n: usize, t_end_s: f64) -> anyhow::Result<Case> {
    let mut c = case::builtin("A")?;
    c.name = format!("bench-A-n{n}");
    c.tether.initial_elements = n;
    c.tether.remote_unit_mass_kg = 1.0;
    c.tether.prestretch = false;
    c.integrator.t_end_s = t_end_s;
    Ok(c)
}

fn case_e(t_end_s: f64) -> anyhow::Result<Case> {
    let mut c = case::builtin("E")?;
    c.name = format!("bench-E-{t_end_s}s");
    c.integrator.t_end_s = t_end_s;
    Ok(c)
}

/// The model of the Exudyn peer (`../shared/peers/exudyn/README.md`): case A with `n`
/// equal elements, 1 kg tips, a free hub (no spin control), no gravity, 10 s at 5e-4 s,
/// pre-stretched or not.
fn matched_case(n: usize, prestretch: bool, t_end_s: f64) -> anyhow::Result<Case> {
    let mut c = case::builtin("A")?;
    c.name = format!("bench-matched-n{n}");
    c.tether.initial_elements = n;
    c.tether.remote_unit_mass_kg = 1.0;
    c.tether.prestretch = prestretch;
    c.spin.control = false;
    c.orbit.gravity = false;
    c.integrator.t_end_s = t_end_s;
    Ok(c)
}

/// The `refresh_contraction` of the matched model's third variant.
const MATCHED_REFRESH: f64 = 1e-4;

/// The axial damping of the unstretched matched model's fourth variant: 0.1 % of critical,
/// about what the peer's own integrator takes from the same modes. Its generalized-alpha
/// (spectral radius 0.9 at infinity) has, on an undamped oscillator at `omega dt` = 3.9,
/// 7.9 and 50 (one element's axial mode at n = 8 and 16, the chain's highest), spectral
/// radii 0.9968, 0.9884 and 0.9423 a step: the decay of 0.08 %, 0.15 % and 0.12 % of
/// critical. Undamped, esail instead resolves every slack/taut switch in time.
const MATCHED_DAMPING: f64 = -0.001;

/// `exudyn` group targets: esail's steps/s at least this many times the peer's.
pub const TARGET_PEER_RATIO_PRESTRETCHED: f64 = 8.0;
pub const TARGET_PEER_RATIO_UNSTRETCHED: f64 = 5.0;

fn plan(opts: &BenchOptions) -> anyhow::Result<Vec<Spec>> {
    let quick = opts.quick;
    let mut specs = Vec::new();
    // The matched model beside the Exudyn peer: both starts, n = 1..16, the default solver,
    // the structured one, and the default solver refactorising once an iteration leaves
    // more than 1e-4 of the residual (`integrator.refresh_contraction`: the Jacobian,
    // reused over thousands of steps, goes stale as the sail turns; refreshed sooner, one
    // iteration a step suffices at 4-16 elements a tether).
    let (m_ns, m_t): (&[usize], f64) = if quick {
        (&[1, 4], 0.5)
    } else {
        (&[1, 2, 4, 8, 16], 10.0)
    };
    for prestretch in [true, false] {
        for &n in m_ns {
            // (label, solver, refresh_contraction, axial damping); the damped variant only
            // for the unstretched start, where the slack/taut switches are.
            let variants = [
                ("auto", "auto", None, 0.0),
                ("structured", "structured", None, 0.0),
                ("auto refresh=1e-4", "auto", Some(MATCHED_REFRESH), 0.0),
                ("auto damping=-0.001", "auto", None, MATCHED_DAMPING),
            ];
            let kept = if prestretch { 3 } else { 4 };
            for &(variant, solver, refresh, damping) in &variants[..kept] {
                let mut case = matched_case(n, prestretch, m_t)?;
                case.integrator.linear_solver = Some(solver.into());
                case.integrator.refresh_contraction = refresh;
                case.tether.axial_damping = damping;
                let mut peer = vec![
                    "-n".to_string(),
                    n.to_string(),
                    "-T".into(),
                    format!("{m_t}"),
                    "--linear-solver".into(),
                    "sparse".into(),
                ];
                if prestretch {
                    peer.push("--prestretch".into());
                }
                let start = if prestretch {
                    "pre-stretched"
                } else {
                    "unstretched"
                };
                specs.push(Spec {
                    group: "exudyn",
                    label: format!("{start} n={n} {variant}"),
                    case,
                    mode: Mode::Window {
                        budget_s: BUDGET_CASE_A_S,
                    },
                    threads: Some(1),
                    peer: Some(peer),
                });
            }
        }
    }
    let (a_ns, a_t): (&[usize], f64) = if quick {
        (&[1, 4, 16], 1.0)
    } else {
        (&[1, 2, 4, 8, 16], 10.0)
    };
    for &n in a_ns {
        specs.push(Spec {
            group: "caseA",
            label: format!("n={n}"),
            case: case_a(n, a_t)?,
            mode: Mode::Window {
                budget_s: BUDGET_CASE_A_S,
            },
            threads: None,
            peer: None,
        });
    }
    let e_windows: &[f64] = if quick { &[5.0] } else { &[160.0, 750.0] };
    // The default solver (sparse at this size) and the structured one, whose rounding
    // differs from the paper's report.
    let e_runs = e_windows
        .iter()
        .map(|&t| (t, None))
        .chain(e_windows.last().map(|&t| (t, Some("structured"))));
    for (t, solver) in e_runs {
        let mut case = case_e(t)?;
        case.integrator.linear_solver = solver.map(String::from);
        specs.push(Spec {
            group: "caseE",
            label: match solver {
                None => format!("{t}s"),
                Some(s) => format!("{t}s {s}"),
            },
            case,
            mode: Mode::Run {
                budget_s: BUDGET_CASE_E_S,
            },
            threads: None,
            peer: None,
        });
    }
    let grid: Vec<(usize, usize)> = if quick {
        vec![(4, 1), (4, 4), (16, 4), (100, 2)]
    } else {
        let mut g = Vec::new();
        for count in [4, 16, 64, 100] {
            for n in [1, 2, 4, 8, 16, 32, 64] {
                g.push((count, n));
            }
        }
        g
    };
    let mode = if quick {
        Mode::Sample {
            warmup: 1,
            min_steps: 100,
            min_wall_s: 0.1,
            budget_s: BUDGET_SCALING_S,
        }
    } else {
        Mode::Sample {
            warmup: 1,
            min_steps: 200,
            min_wall_s: 1.0,
            budget_s: BUDGET_SCALING_S,
        }
    };
    for (count, n) in grid {
        specs.push(Spec {
            group: "scaling",
            label: format!("{count}x{n}"),
            case: case::scaling_case(count, n)?,
            mode,
            threads: None,
            peer: None,
        });
    }
    // The linear solvers side by side from the paper's size up to the 100-tether sail (where
    // `"auto"` should switch), many one-element tethers (chains of two groups), and the thread
    // counts on the largest.
    let sizes: &[(usize, usize)] = if quick {
        &[(4, 4), (16, 4)]
    } else {
        &[
            (4, 2),
            (4, 8),
            (4, 16),
            (4, 32),
            (16, 16),
            (4, 64),
            (64, 1),
            (100, 1),
            (64, 16),
            (100, 32),
        ]
    };
    let mut runs: Vec<((usize, usize), &str, usize)> = Vec::new();
    for &size in sizes {
        runs.push((size, "sparse", 1));
        runs.push((size, "structured", 1));
    }
    let big = *sizes.last().expect("sizes");
    runs.push((big, "structured", 2));
    // The largest sail's factors also in double precision (`auto` applies them in single
    // there, at 100 x 32): the gain of the rounded factors, in the same run.
    if !quick {
        runs.push((big, "structured double", 1));
    }
    for ((count, n), solver, threads) in runs {
        let mut case = case::scaling_case(count, n)?;
        let (kind, precision) = solver.split_once(' ').unwrap_or((solver, "auto"));
        case.integrator.linear_solver = Some(kind.into());
        case.integrator.factor_precision = Some(precision.into());
        specs.push(Spec {
            group: "solver",
            label: format!("{count}x{n} {solver} threads={threads}"),
            case,
            mode,
            threads: Some(threads),
            peer: None,
        });
    }
    // Set-up and first step of long tethers.
    let long: &[usize] = if quick { &[100] } else { &[1000, 10_000] };
    for &n in long {
        // Two threads: each tether's first matrix is computed and analysed by its own.
        for (solver, threads) in [("structured", 1), ("sparse", 1), ("structured", 2)] {
            let mut case = case::scaling_case(4, n)?;
            case.integrator.linear_solver = Some(solver.into());
            specs.push(Spec {
                group: "setup",
                label: format!("4x{n} {solver} threads={threads}"),
                case,
                mode: Mode::First,
                threads: Some(threads),
                peer: None,
            });
        }
    }
    // Refreshes (the Jacobian assembled and factorised anew) on one and two threads.
    let refreshed: &[(usize, usize)] = if quick {
        &[(4, 100)]
    } else {
        &[(4, 1000), (100, 32)]
    };
    for &(count, n) in refreshed {
        for threads in [1, 2] {
            specs.push(Spec {
                group: "refresh",
                label: format!("{count}x{n} threads={threads}"),
                case: case::scaling_case(count, n)?,
                mode: Mode::Refresh { repeats: 10 },
                threads: Some(threads),
                peer: None,
            });
        }
    }
    // The whole reference sail and its four-tether twin over the same first seconds, the sail
    // on two threads and deploy-20km on one, as the target compares their whole runs (which
    // take minutes and hours: BENCHMARKS.md); `markdown` gives the ratio of their walls.
    let deployed_s = if quick { 100.0 } else { DEPLOY_WINDOW_S };
    for (name, threads) in DEPLOY_PAIR {
        let mut case = case::builtin(name)?;
        case.integrator.t_end_s = deployed_s;
        specs.push(Spec {
            group: "deploy",
            label: format!("{name} {deployed_s} s threads={threads}"),
            case,
            mode: Mode::Run {
                budget_s: BUDGET_DEPLOY_S,
            },
            threads: Some(threads),
            peer: None,
        });
    }
    // The largest sails, behind `--large`: a few steps each, one and two threads.
    if opts.large {
        for (count, n) in [(100, 640), (4, 16_000)] {
            for threads in [1, 2] {
                specs.push(Spec {
                    group: "large",
                    label: format!("{count}x{n} threads={threads}"),
                    case: case::scaling_case(count, n)?,
                    mode: Mode::Sample {
                        warmup: 1,
                        min_steps: 10,
                        min_wall_s: 1.0,
                        budget_s: 60.0,
                    },
                    threads: Some(threads),
                    peer: None,
                });
            }
        }
    }
    for s in &specs {
        case::validate(&s.case)?;
    }
    Ok(specs)
}

/// Runs the selected points one after the other, calling `progress` after each.
pub fn run(
    opts: &BenchOptions,
    progress: &mut dyn FnMut(&BenchPoint),
) -> anyhow::Result<Vec<BenchPoint>> {
    let specs: Vec<Spec> = plan(opts)?
        .into_iter()
        .filter(|s| s.selected(opts.filter.as_deref()))
        .collect();
    if specs.is_empty() {
        anyhow::bail!(
            "no benchmark point matches filter {:?} (groups: exudyn, caseA, caseE, scaling, solver, setup, refresh, deploy, large with --large)",
            opts.filter.as_deref().unwrap_or("")
        );
    }
    let mut points = Vec::with_capacity(specs.len());
    // One peer run per model, shared by the points of different solvers.
    let mut peer_runs: Vec<(Vec<String>, Result<f64, String>)> = Vec::new();
    let repeat = opts.repeat.max(1);
    for spec in &specs {
        let peer = match (&spec.peer, &opts.exudyn_python) {
            (Some(args), Some(python)) => Some((args, python)),
            _ => None,
        };
        let known = peer.and_then(|(args, _)| {
            peer_runs
                .iter()
                .find(|(a, _)| a == args)
                .map(|(_, r)| r.clone())
        });
        let mut point = measure(spec);
        // The peer's runs alternate with this point's (a slow minute slows both sides).
        let mut peer_best = match (peer, &known) {
            (Some((args, python)), None) => Some(run_peer(python, &opts.exudyn_script, args)),
            _ => None,
        };
        let mut pairs = Vec::new();
        if let Some(Ok(r)) = &peer_best {
            pairs.push(point.steps_per_s / r);
        }
        for _ in 1..repeat {
            let again = measure(spec);
            let this = again.steps_per_s;
            if again.steps_per_s > point.steps_per_s {
                point = again;
            }
            if let (Some((args, python)), Some(best)) = (peer, peer_best.as_mut()) {
                let r = run_peer(python, &opts.exudyn_script, args);
                if let Ok(peer_now) = &r {
                    pairs.push(this / peer_now);
                }
                let faster = match (&r, &*best) {
                    (Ok(new), Ok(old)) => new > old,
                    (Ok(_), Err(_)) => true,
                    (Err(_), _) => false,
                };
                if faster {
                    *best = r;
                }
            }
        }
        point.pair_ratios = pairs;
        if repeat > 1 {
            let best = format!("fastest of {repeat}");
            point.note = if point.note.is_empty() {
                best
            } else {
                format!("{best}; {}", point.note)
            };
        }
        if let Some((args, _)) = peer {
            let result = known.unwrap_or_else(|| {
                let r = peer_best.expect("the peer ran with this point");
                peer_runs.push((args.clone(), r.clone()));
                r
            });
            match result {
                Ok(steps_per_s) => point.reference_steps_per_s = Some(steps_per_s),
                Err(e) => point.note = short(format_args!("peer failed: {e}")),
            }
        }
        progress(&point);
        points.push(point);
    }
    Ok(points)
}

/// Runs the peer script and reads its `steps per wall second: X` (its solve loop's steps per
/// wall second, Python start-up and model build excluded, as esail's figures).
fn run_peer(
    python: &std::path::Path,
    script: &std::path::Path,
    args: &[String],
) -> Result<f64, String> {
    let out = std::process::Command::new(python)
        .arg(script)
        .args(args)
        .output()
        .map_err(|e| format!("{}: {e}", python.display()))?;
    let text = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "{} exited with {}: {}",
            script.display(),
            out.status,
            err.lines().last().unwrap_or("")
        ));
    }
    text.lines()
        .find_map(|l| l.strip_prefix("steps per wall second:"))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|v| v.parse::<f64>().ok())
        .ok_or_else(|| {
            format!(
                "no 'steps per wall second' in the output of {}",
                script.display()
            )
        })
}

/// A `Sink` that keeps nothing and stops the run (with [`BudgetStop`]) past the budget.
struct NullSink {
    start: Instant,
    budget_s: f64,
}

#[derive(Debug)]
struct BudgetStop;

impl std::fmt::Display for BudgetStop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("wall budget reached")
    }
}

impl std::error::Error for BudgetStop {}

impl Sink for NullSink {
    fn row(&mut self, _m: &Model, _o: &Observation, _w: &Window) -> anyhow::Result<()> {
        if self.start.elapsed().as_secs_f64() > self.budget_s {
            return Err(BudgetStop.into());
        }
        Ok(())
    }
}

/// CPU time used by this process so far (s), all threads.
fn cpu_now() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the call only writes to it.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    if rc == 0 {
        ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
    } else {
        f64::NAN
    }
}

/// What the timed part of a point did.
struct Timed {
    steps: u64,
    simulated_s: f64,
    wall_s: f64,
    /// CPU time of the process over the same span (all threads).
    cpu_s: f64,
    newton: f64,
    factorizations: u64,
    note: String,
}

fn short(msg: impl std::fmt::Display) -> String {
    let s = msg.to_string();
    match s.char_indices().nth(160) {
        Some((i, _)) => format!("{}...", &s[..i]),
        None => s,
    }
}

/// Hands memory freed by earlier points back to the kernel (glibc), so that the next point's
/// allocations show up as RSS growth instead of reusing pages already counted.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn trim_heap() {
    unsafe extern "C" {
        fn malloc_trim(pad: usize) -> std::ffi::c_int;
    }
    // SAFETY: glibc's malloc_trim only releases free heap memory; it takes no pointers.
    unsafe {
        malloc_trim(0);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn trim_heap() {}

fn measure(spec: &Spec) -> BenchPoint {
    match spec.threads {
        Some(n) => match rayon::ThreadPoolBuilder::new().num_threads(n).build() {
            Ok(pool) => pool.install(|| measure_here(spec)),
            Err(_) => esail::api::on_workers(|| measure_here(spec)),
        },
        // On a worker of the global pool, as `esail run` steps.
        None => esail::api::on_workers(|| measure_here(spec)),
    }
}

fn measure_here(spec: &Spec) -> BenchPoint {
    trim_heap();
    let hwm_reset = std::fs::write("/proc/self/clear_refs", "5").is_ok();
    let rss_before = proc_status_kib("VmRSS");
    let start = Instant::now();
    let cpu0 = cpu_now();
    let mut sim = Simulation::new(&spec.case);
    let timed = match spec.mode {
        Mode::First => {
            let f0 = sim.integrator.factorizations();
            let (newton, note) = match sim.step() {
                Ok(it) => (it as f64, String::new()),
                Err(e) => (0.0, short(format_args!("Newton failed: {e}"))),
            };
            Timed {
                steps: 1,
                simulated_s: sim.t,
                wall_s: start.elapsed().as_secs_f64(),
                cpu_s: cpu_now() - cpu0,
                newton,
                factorizations: sim.integrator.factorizations() - f0,
                note,
            }
        }
        Mode::Refresh { repeats } => refresh_steps(&mut sim, repeats),
        Mode::Window { budget_s } => step_window(&mut sim, budget_s),
        Mode::Sample {
            warmup,
            min_steps,
            min_wall_s,
            budget_s,
        } => step_sample(&mut sim, warmup, min_steps, min_wall_s, budget_s),
        Mode::Run { budget_s } => run_full(&mut sim, spec.case.integrator.t_end_s, budget_s),
    };
    let rss_alive = proc_status_kib("VmRSS");
    let vm_hwm = proc_status_kib("VmHWM");
    let peak_rss_bytes = esail::output::summary::peak_rss_bytes();
    drop(sim);
    let mem_kib = match (hwm_reset, rss_before) {
        (true, Some(b)) => vm_hwm.map(|h| h.saturating_sub(b)),
        (false, Some(b)) => rss_alive.map(|a| a.saturating_sub(b)),
        _ => None,
    };
    let steps = timed.steps.max(1) as f64;
    BenchPoint {
        group: spec.group.to_string(),
        label: spec.label.clone(),
        tethers: spec.case.tether.count,
        elements_per_tether: spec.case.tether.initial_elements,
        simulated_s: timed.simulated_s,
        steps: timed.steps,
        wall_s: timed.wall_s,
        cpu_s: timed.cpu_s,
        steps_per_s: if timed.wall_s > 0.0 {
            timed.steps as f64 / timed.wall_s
        } else {
            f64::NAN
        },
        newton_iters_per_step: timed.newton / steps,
        factorizations_per_step: timed.factorizations as f64 / steps,
        reference_steps_per_s: None,
        pair_ratios: Vec::new(),
        note: timed.note,
        mem_kib,
        vm_hwm_kib: vm_hwm,
        hwm_reset,
        peak_rss_bytes,
    }
}

fn step_window(sim: &mut Simulation, budget_s: f64) -> Timed {
    let (t0, f0) = (sim.t, sim.integrator.factorizations());
    let mut newton = 0u64;
    let mut note = String::new();
    let start = Instant::now();
    let cpu0 = cpu_now();
    while !sim.done() {
        match sim.step() {
            Ok(iters) => newton += iters as u64,
            Err(e) => {
                note = short(format_args!("Newton failed at t = {:.4} s: {e}", sim.t));
                break;
            }
        }
        // Checking the clock every 64 steps keeps its cost out of the small points.
        if sim.steps.is_multiple_of(64) && start.elapsed().as_secs_f64() > budget_s {
            note = format!("stopped at the {budget_s} s wall budget");
            break;
        }
    }
    let wall_s = start.elapsed().as_secs_f64();
    let cpu_s = cpu_now() - cpu0;
    Timed {
        steps: sim.steps,
        simulated_s: sim.t - t0,
        wall_s,
        cpu_s,
        newton: newton as f64,
        factorizations: sim.integrator.factorizations() - f0,
        note,
    }
}

fn step_sample(
    sim: &mut Simulation,
    warmup: u64,
    min_steps: u64,
    min_wall_s: f64,
    budget_s: f64,
) -> Timed {
    for _ in 0..warmup {
        if let Err(e) = sim.step() {
            return Timed::warm_up_failed(e);
        }
    }
    let watch = Stopwatch::start(sim);
    let mut newton = 0u64;
    let mut note = String::new();
    loop {
        if sim.done() {
            break;
        }
        match sim.step() {
            Ok(iters) => newton += iters as u64,
            Err(e) => {
                note = short(format_args!("Newton failed at t = {:.4} s: {e}", sim.t));
                break;
            }
        }
        let n = sim.steps - watch.steps;
        if n >= min_steps || n.is_multiple_of(16) {
            let wall = watch.start.elapsed().as_secs_f64();
            if n >= min_steps && wall >= min_wall_s {
                break;
            }
            if wall > budget_s {
                note = format!("stopped at the {budget_s} s wall budget");
                break;
            }
        }
    }
    watch.timed(sim, newton, note)
}

/// Where a timed stretch of steps began.
struct Stopwatch {
    t: f64,
    steps: u64,
    factorizations: u64,
    start: Instant,
    cpu: f64,
}

impl Stopwatch {
    fn start(sim: &Simulation) -> Self {
        Self {
            t: sim.t,
            steps: sim.steps,
            factorizations: sim.integrator.factorizations(),
            start: Instant::now(),
            cpu: cpu_now(),
        }
    }

    /// The stretch from the start to now, with its `newton` iterations.
    fn timed(&self, sim: &Simulation, newton: u64, note: String) -> Timed {
        Timed {
            steps: sim.steps - self.steps,
            simulated_s: sim.t - self.t,
            wall_s: self.start.elapsed().as_secs_f64(),
            cpu_s: cpu_now() - self.cpu,
            newton: newton as f64,
            factorizations: sim.integrator.factorizations() - self.factorizations,
            note,
        }
    }
}

impl Timed {
    fn warm_up_failed(e: impl std::fmt::Display) -> Self {
        Timed {
            steps: 0,
            simulated_s: 0.0,
            wall_s: 0.0,
            cpu_s: 0.0,
            newton: 0.0,
            factorizations: 0,
            note: short(format_args!("Newton failed in the warm-up: {e}")),
        }
    }
}

/// [`Mode::Refresh`].
fn refresh_steps(sim: &mut Simulation, repeats: u64) -> Timed {
    for warm in 0..2 {
        if warm == 1 {
            sim.integrator.invalidate();
        }
        if let Err(e) = sim.step() {
            return Timed::warm_up_failed(e);
        }
    }
    let watch = Stopwatch::start(sim);
    let mut newton = 0u64;
    let mut note = String::new();
    for _ in 0..repeats {
        sim.integrator.invalidate();
        match sim.step() {
            Ok(iters) => newton += iters as u64,
            Err(e) => {
                note = short(format_args!("Newton failed at t = {:.4} s: {e}", sim.t));
                break;
            }
        }
    }
    watch.timed(sim, newton, note)
}

fn run_full(sim: &mut Simulation, t_end_s: f64, budget_s: f64) -> Timed {
    let f0 = sim.integrator.factorizations();
    let mut sink = NullSink {
        start: Instant::now(),
        budget_s,
    };
    let start = Instant::now();
    let cpu0 = cpu_now();
    sink.start = start;
    let result = sim.run(&mut sink);
    let wall_s = start.elapsed().as_secs_f64();
    let cpu_s = cpu_now() - cpu0;
    let (newton, note) = match result {
        Ok(Outcome {
            status,
            newton_iters_total,
            message,
            ..
        }) => {
            let note = match status {
                Status::Completed => String::new(),
                Status::Wrapped => format!("run ended: a tether wrapped at t = {:.3} s", sim.t),
                Status::Failed => short(format_args!("run failed: {message}")),
                Status::Interrupted => "run interrupted".to_string(),
            };
            (newton_iters_total as f64, note)
        }
        Err(e) if e.downcast_ref::<BudgetStop>().is_some() => (
            f64::NAN,
            format!(
                "stopped at the {budget_s} s wall budget at t = {:.2} of {t_end_s} s",
                sim.t
            ),
        ),
        Err(e) => (f64::NAN, short(format_args!("run error: {e}"))),
    };
    Timed {
        steps: sim.steps,
        simulated_s: sim.t,
        wall_s,
        cpu_s,
        newton,
        factorizations: sim.integrator.factorizations() - f0,
        note,
    }
}

/// A `kB` field of `/proc/self/status` (`VmRSS`, `VmHWM`), in KiB; `None` off Linux.
fn proc_status_kib(key: &str) -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    text.lines()
        .find_map(|l| l.strip_prefix(key)?.strip_prefix(':'))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
}

#[cfg(test)]
mod tests {
    use super::tables::*;
    use super::*;

    fn point(tethers: usize, n: usize, s_per_step: f64) -> BenchPoint {
        BenchPoint {
            group: "scaling".into(),
            label: format!("{tethers}x{n}"),
            tethers,
            elements_per_tether: n,
            simulated_s: 0.05,
            steps: 100,
            wall_s: 100.0 * s_per_step,
            cpu_s: 100.0 * s_per_step,
            steps_per_s: 1.0 / s_per_step,
            newton_iters_per_step: 2.0,
            factorizations_per_step: 1.0,
            reference_steps_per_s: None,
            pair_ratios: Vec::new(),
            note: String::new(),
            mem_kib: Some((tethers * n) as u64 * 10),
            vm_hwm_kib: Some(1000),
            hwm_reset: true,
            peak_rss_bytes: Some(1_024_000),
        }
    }

    /// The `deploy` table's ratio: the sail's wall and CPU over deploy-20km's, and none where
    /// one of them stopped short of the window.
    #[test]
    fn the_deploy_table_gives_the_sail_s_ratio_to_deploy_20km() {
        let run = |(name, threads): (&str, usize), wall_s: f64, cpu_s: f64| BenchPoint {
            group: "deploy".into(),
            label: format!("{name} 100 s threads={threads}"),
            simulated_s: 100.0,
            wall_s,
            cpu_s,
            ..point(4, 1, 1e-3)
        };
        let four = run(DEPLOY_PAIR[0], 0.5, 0.5);
        let mut sail = run(DEPLOY_PAIR[1], 6.0, 11.0);
        let md = markdown(&[four.clone(), sail.clone()]);
        assert!(
            md.contains("sail-100x20km over deploy-20km, wall: 12.00x, cpu: 22.00x"),
            "{md}"
        );
        sail.note = "stopped at the 300 s wall budget at t = 50.00 of 100 s".into();
        sail.simulated_s = 50.0;
        let md = markdown(&[four, sail]);
        assert!(md.contains("not both run to the same time"), "{md}");
    }

    #[test]
    fn the_exudyn_table_gives_the_median_of_the_pairs_and_lists_them() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(&[f64::NAN, 5.0]), Some(5.0));
        assert_eq!(median(&[]), None);
        let mut p = point(4, 1, 1e-5);
        p.group = "exudyn".into();
        p.label = "pre-stretched n=1 auto".into();
        p.reference_steps_per_s = Some(10_000.0);
        // The fastest of each side would say 10x; the pairs, from the same minutes, 7.5x.
        p.pair_ratios = vec![7.0, 7.5, 9.0];
        let table = markdown(&[p]);
        assert!(
            table.contains("| 7.50 (pairs 7.00 7.50 9.00; fastest 10.00) | FAIL (8x) |"),
            "{table}"
        );
    }

    #[test]
    fn fit_exponent_recovers_known_exponents() {
        for k in [0.5, 1.0, 1.3] {
            let pts: Vec<_> = [(4, 1), (4, 8), (16, 4), (64, 16), (100, 64)]
                .iter()
                .map(|&(t, n)| point(t, n, 3e-6 * ((t * n) as f64).powf(k)))
                .collect();
            let fit = fit_exponent(&pts).unwrap();
            assert!((fit - k).abs() < 1e-9, "k = {k}, fit = {fit}");
        }
        // Other groups are ignored; one size alone gives no fit.
        let mut pts = vec![point(4, 4, 1e-5)];
        assert_eq!(fit_exponent(&pts), None);
        let mut other = point(64, 64, 1.0);
        other.group = "caseA".into();
        pts.push(other);
        assert_eq!(fit_exponent(&pts), None);
        pts.push(point(4, 1, 1e-5));
        assert!(fit_exponent(&pts).unwrap().abs() < 1e-9);
    }

    #[test]
    fn the_flat_cost_line_takes_the_one_thread_points_of_64_elements_and_more() {
        // 1 us per element and step, but 64 x 1 at 2 us (one node per element more), a
        // 32-element sail far off (below the range) and a two-thread point ignored.
        let mut pts: Vec<_> = [(64, 4), (100, 32), (16, 16)]
            .iter()
            .map(|&(t, n)| point(t, n, 1e-6 * (t * n) as f64))
            .collect();
        pts.push(point(4, 8, 1e-3));
        let mut two = point(100, 640, 1e-9);
        (two.group, two.label) = ("large".into(), "100x640 threads=2".into());
        pts.push(two);
        let mut large = point(4, 16_000, 1.2e-6 * 64_000.0);
        (large.group, large.label) = ("large".into(), "4x16000 threads=1".into());
        pts.push(large);
        let md = markdown(&pts);
        assert!(md.contains("4 one-thread points"), "{md}");
        assert!(
            md.contains("1.00-1.20 us, +-9 % of the middle; target +-25 %: **PASS**"),
            "{md}"
        );
        pts.push(point(64, 1, 2e-6 * 64.0));
        let md = markdown(&pts);
        assert!(
            md.contains("1.00-2.00 us, +-33 % of the middle; target +-25 %: **FAIL**"),
            "{md}"
        );
        // Per node 64 x 1 costs 1 us, 64 x 4 0.8 us.
        assert!(
            md.contains("per node (tethers x (elements + 1)): 0.80-1.20 us"),
            "{md}"
        );
        assert!(
            md.contains("4 elements a tether only: 1.00-1.20 us, +-9 %"),
            "{md}"
        );
    }

    #[test]
    fn markdown_reports_targets() {
        let pts: Vec<_> = [(4, 1), (16, 4), (100, 32)]
            .iter()
            .map(|&(t, n)| point(t, n, 2e-6 * (t * n) as f64))
            .collect();
        let md = markdown(&pts);
        assert!(md.contains("### scaling"));
        assert!(md.contains("target <= 1.1: **PASS**"), "{md}");
        assert!(
            md.contains(">= 1500 steps/s: 156 steps/s, **FAIL**"),
            "{md}"
        );
    }

    /// No peer figure is kept in the code: a `caseA` row, whose model the peer lacks, says
    /// that the peer was not run.
    #[test]
    fn the_case_a_table_says_the_peer_was_not_run() {
        let mut p = point(4, 2, 1e-5);
        p.group = "caseA".into();
        let md = markdown(&[p]);
        let row = md.lines().find(|l| l.starts_with("| 2 |")).unwrap();
        assert!(row.contains("| not run |"), "{md}");
    }

    #[test]
    fn filter_selects_one_point() {
        let quick = BenchOptions {
            quick: true,
            ..Default::default()
        };
        let specs = plan(&quick).unwrap();
        let hits: Vec<_> = specs
            .iter()
            .filter(|s| s.selected(Some("scaling/4x1")))
            .collect();
        assert_eq!(hits.len(), 1);
        assert!(specs.iter().filter(|s| s.selected(Some("case"))).count() >= 2);
        // The full plan builds and validates too (not run here), the large sails with it.
        let full = plan(&BenchOptions {
            large: true,
            ..Default::default()
        })
        .unwrap();
        assert_eq!(full.iter().filter(|s| s.group == "scaling").count(), 28);
        assert_eq!(full.iter().filter(|s| s.group == "large").count(), 4);
        assert_eq!(full.iter().filter(|s| s.group == "exudyn").count(), 35);
        assert_eq!(full.iter().filter(|s| s.group == "deploy").count(), 2);
    }

    #[test]
    fn tiny_quick_run() {
        let opts = BenchOptions {
            quick: true,
            filter: Some("scaling/4x1".into()),
            ..Default::default()
        };
        let mut seen = 0;
        let pts = run(&opts, &mut |_| seen += 1).unwrap();
        assert_eq!(pts.len(), 1);
        assert_eq!(seen, 1);
        let p = &pts[0];
        assert_eq!((p.tethers, p.elements_per_tether), (4, 1));
        assert!(p.steps >= 100, "{p:?}");
        for x in [
            p.simulated_s,
            p.wall_s,
            p.steps_per_s,
            p.newton_iters_per_step,
        ] {
            assert!(x.is_finite() && x > 0.0, "{p:?}");
        }
        // The warm-up step's factorisation may serve every timed step: 0 per step is fine.
        assert!(p.factorizations_per_step.is_finite() && p.factorizations_per_step >= 0.0);
        let md = markdown(&pts);
        assert!(md.contains("| 4 | 1 | 4 | "));
        // The peak memory, as summary.json gives it: more than this process's code and data
        // (over 1 MB) and less than the machine (a 4 x 1 sail needs a few MB).
        let peak = p.peak_rss_bytes.expect("VmHWM on Linux");
        assert!(peak > 1 << 20 && peak < 1 << 36, "{peak}");
        assert!(md.contains(&format!("`peak_rss_bytes` = {peak} (")), "{md}");
        let none = BenchOptions {
            quick: true,
            filter: Some("nothing".into()),
            ..Default::default()
        };
        assert!(run(&none, &mut |_| {}).is_err());
    }

    #[test]
    fn a_repeated_point_runs_and_says_how_often_it_was_measured() {
        let opts = BenchOptions {
            quick: true,
            filter: Some("scaling/4x1".into()),
            repeat: 2,
            ..Default::default()
        };
        let pts = run(&opts, &mut |_| {}).unwrap();
        assert_eq!(pts.len(), 1);
        assert!(pts[0].steps_per_s > 0.0, "{:?}", pts[0]);
        assert!(pts[0].note.starts_with("fastest of 2"), "{:?}", pts[0].note);
    }
}
