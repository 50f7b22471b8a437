//! The adaptive step against the fixed step it replaces, and the deployment controller's own
//! clock.
//!
//! The adaptive step controls the hub and the node positions and velocities (the inner nodes'
//! along-tether vibration left out by default); each check below compares an adaptive run with
//! a fixed-step run of the same case at every output row, with a tolerance stated by what the
//! error norm controls and what it does not.

mod common;

use common::{case, closed};
use esail::case::Case;
use esail::observe::Observation;
use esail::sim::{Simulation, Sink, Window};
use esail::system::Model;

/// Collects the timeseries rows of a run.
struct Rows(Vec<Observation>);

impl Sink for Rows {
    fn row(&mut self, _: &Model, obs: &Observation, _: &Window) -> anyhow::Result<()> {
        self.0.push(obs.clone());
        Ok(())
    }
}

/// The observations at every output row (`t = 0` first) of a run of `c`, and the run's steps.
fn rows(c: &Case) -> (Vec<Observation>, u64) {
    let mut sim = Simulation::new(c);
    let mut sink = Rows(Vec::new());
    let outcome = sim.run(&mut sink).expect("the run completes");
    (sink.0, outcome.steps)
}

/// The largest difference over rows and tethers of `f` between two runs, absolute and
/// relative to the fixed-step value.
fn worst(
    fixed: &[Observation],
    adaptive: &[Observation],
    f: impl Fn(&esail::observe::TetherObs) -> f64,
) -> (f64, f64) {
    assert_eq!(fixed.len(), adaptive.len(), "the runs have the same rows");
    let (mut abs, mut rel) = (0.0f64, 0.0f64);
    for (a, b) in fixed.iter().zip(adaptive) {
        assert!((a.t - b.t).abs() < 1e-9, "rows at {} and {}", a.t, b.t);
        for (x, y) in a.tethers.iter().zip(&b.tethers) {
            let d = (f(x) - f(y)).abs();
            abs = abs.max(d);
            rel = rel.max(d / f(x).abs().max(f64::MIN_POSITIVE));
        }
    }
    (abs, rel)
}

#[test]
fn adaptive_case_e_follows_the_fixed_step_run_to_200_s() {
    // Case E (deploying, splitting, undamped) to 200 s: four elements' worth of splits.
    let mut fixed = case("E");
    fixed.integrator.t_end_s = 200.0;
    // Rows every 5 s: the rows, on which every step ends, do not cap the step below what
    // the error estimate allows.
    fixed.output.interval_s = 5.0;
    let mut adaptive = fixed.clone();
    adaptive.integrator.step = "adaptive".into();
    let ((a, _), (b, _)) = (rows(&fixed), rows(&adaptive));
    assert!(b.last().unwrap().tethers[0].elements >= 2, "the run splits");
    let (alpha, _) = worst(&a, &b, |t| t.alpha.to_degrees());
    let (_, tip) = worst(&a, &b, |t| t.tension_tip);
    let (_, hub) = worst(&a, &b, |t| t.tension_hub);
    eprintln!("alpha {alpha:e} deg, tip tension {tip:e}, hub tension {hub:e} (relative)");
    // The in-plane angle is controlled (rtol 1e-6 of the tether's length, over a libration of
    // ~1 deg): Table 4 prints it to 1e-3 deg.
    assert!(alpha <= 1e-5, "alpha off by {alpha:e} deg");
    // The tensions carry the inner elements' axial ringing (about 400 rad/s, undamped, excited
    // by the splits), whose phase the default norm leaves out (docs/guide/long-runs.md,
    // adaptive steps): they are not error-controlled here. Two runs in different phases differ
    // by up to twice the ringing's half-amplitude, which reaches 3.0e-3 of the tip tension at
    // 140-160 s (the fixed step sampled every 1 ms). Measured: 5.0e-3 at 155 s.
    assert!(tip <= 7e-3, "tip tension off by {tip:e}");
    assert!(hub <= 7e-3, "hub tension off by {hub:e}");
}

#[test]
fn the_default_error_norm_controls_the_tensions_of_a_damped_sail() {
    // deploy-2km (half of critical axial damping) over 3,000 s: with the remote units' bounce
    // in the norm ("remote_units", the default) the tensions agree with the run that controls
    // every node's along-tether motion ("full") to 3e-4 of their largest value; leaving the
    // bounce out ("transverse") lets them drift by far more.
    let run = |norm: &str| {
        let mut c = case("deploy-2km");
        c.integrator.t_end_s = 3000.0;
        c.integrator.error_norm = Some(norm.into());
        rows(&c)
    };
    let ((full, n_full), (default, n_default), (transverse, _)) =
        (run("full"), run("remote_units"), run("transverse"));
    let scale = full
        .iter()
        .flat_map(|o| o.tethers.iter().map(|t| t.tension_hub.abs()))
        .fold(0.0, f64::max);
    let (d_default, _) = worst(&full, &default, |t| t.tension_hub);
    let (d_transverse, _) = worst(&full, &transverse, |t| t.tension_hub);
    eprintln!(
        "hub tension against full ({n_full} steps): remote_units {:e} ({n_default} steps), \
         transverse {:e} of {scale:e} N",
        d_default / scale,
        d_transverse / scale
    );
    assert!(d_default <= 3e-4 * scale, "remote_units: {d_default:e} N");
    assert!(
        d_transverse >= 10.0 * d_default,
        "transverse: {d_transverse:e} N"
    );
}

#[test]
fn the_controller_s_clock_not_the_step_size_sets_the_deployment_control() {
    // deploy-2km's libration law over its first 1,500 s, the largest adaptive step 1 s against
    // 10 s: with the law sampled on its own 1 s clock the largest |alpha| is the same. (Held
    // over each adaptive step instead, the 10 s steps let alpha reach 0.18 deg against 0.022.)
    let max_alpha = |dt_max: f64| {
        let mut c = case("deploy-2km");
        c.integrator.t_end_s = 1500.0;
        c.integrator.dt_max_s = dt_max;
        rows(&c)
            .0
            .iter()
            .flat_map(|o| o.tethers.iter().map(|t| t.alpha.to_degrees().abs()))
            .fold(0.0, f64::max)
    };
    let (a1, a10) = (max_alpha(1.0), max_alpha(10.0));
    eprintln!("largest |alpha|: {a1} deg at dt_max 1 s, {a10} deg at 10 s");
    assert!(a1 > 1e-3, "the law has something to hold: {a1} deg");
    assert!((a10 - a1).abs() <= 0.1 * a1, "{a10} deg against {a1} deg");
}

#[test]
fn adaptive_steps_follow_a_librating_closed_sail_in_far_fewer_steps() {
    // A closed sail librating in and out of plane, 60 s, error-controlled steps up to 10 s
    // against the fixed step 5e-4 s: the angles agree to what rtol = 1e-8 asks of a tether of
    // 10 m (1e-7 m, 6e-7 deg at the remote unit; over 60 s the local errors add up), and the
    // energy error at the rows stays at the tolerance (the symplectic method keeps it from
    // drifting).
    let mut fixed = closed(case("A"));
    fixed.tether.initial_elements = 2;
    fixed.tether.initial_alpha_deg = Some(vec![8.0, -5.0, 3.0, 0.0]);
    fixed.tether.initial_beta_deg = Some(vec![2.0, 0.0, -4.0, 1.0]);
    fixed.integrator.tolerance = 1e-13;
    fixed.integrator.t_end_s = 60.0;
    fixed.output.interval_s = 10.0;
    let mut adaptive = fixed.clone();
    adaptive.integrator.step = "adaptive".into();
    adaptive.integrator.rtol = 1e-8;
    adaptive.integrator.dt_max_s = 10.0;
    let ((a, _), (b, steps)) = (rows(&fixed), rows(&adaptive));
    let e0 = a[0].energy;
    let de = b
        .iter()
        .map(|o| (o.energy - e0).abs() / e0)
        .fold(0.0, f64::max);
    let (alpha, _) = worst(&a, &b, |t| t.alpha.to_degrees());
    let (beta, _) = worst(&a, &b, |t| t.beta.to_degrees());
    let swing = a
        .iter()
        .map(|o| o.tethers[0].alpha.to_degrees())
        .fold((f64::MAX, f64::MIN), |(lo, hi), x| (lo.min(x), hi.max(x)));
    eprintln!(
        "{steps} steps: alpha {alpha:e} deg, beta {beta:e} deg, dE {de:e}, alpha_1 in {swing:?}"
    );
    assert!(swing.1 - swing.0 > 0.1, "the tethers librate: {swing:?}");
    assert!(steps * 20 <= 120_000, "{steps} steps");
    assert!(
        alpha <= 1e-5 && beta <= 1e-5,
        "alpha {alpha:e}, beta {beta:e} deg"
    );
    assert!(de <= 1e-8, "energy error {de:e}");
}

#[test]
fn the_error_norm_does_not_turn_with_the_sail() {
    // The same librating sail and the same step error, turned about the spin axis: the norm
    // must not see the turn. Weights by the largest component of the tethers' velocities
    // (relative to the hub) moved it by up to sqrt 2 (here 1.10x at 45 deg).
    use esail::integrate::adaptive::{ErrorGroups, error_norm};
    let mut c = closed(case("A"));
    c.tether.initial_elements = 3;
    c.tether.initial_alpha_deg = Some(vec![8.0, -5.0, 3.0, 0.0]);
    c.tether.initial_beta_deg = Some(vec![2.0, 0.0, -4.0, 1.0]);
    let sim = Simulation::new(&c);
    let m = &sim.model;
    // The first index of every 3-vector of the error norm: the hub's position and velocity,
    // and each node's position and velocity.
    let mut vectors = vec![esail::hub::POS, esail::hub::VEL];
    for j in 0..m.tethers.len() {
        for i in 0..=m.tethers[j].elements() {
            vectors.extend([m.node(j, i), m.node(j, i) + 4]);
        }
    }
    let turned = |z: &[f64], angle: f64| {
        let (s, co) = angle.sin_cos();
        let mut z = z.to_vec();
        for &k in &vectors {
            let (x, y) = (z[k], z[k + 1]);
            (z[k], z[k + 1]) = (co * x - s * y, s * x + co * y);
        }
        z
    };
    // A step error on every node, of both kinds and all three directions.
    let mut coarse = sim.z.clone();
    for (n, &k) in vectors.iter().enumerate().skip(2) {
        for d in 0..3 {
            coarse[k + d] += 1e-9 * (1.0 + ((3 * n + d) % 7) as f64);
        }
    }
    let norm = |angle: f64| {
        let (fine, coarse) = (turned(&sim.z, angle), turned(&coarse, angle));
        let mut groups = ErrorGroups::default();
        m.error_groups(&fine, &mut groups);
        error_norm(&coarse, &fine, &groups, 1e-7, 1e-9)
    };
    let e0 = norm(0.0);
    assert!(e0 > 1e-3, "the error is seen: {e0}");
    for deg in [10.0f64, 30.0, 45.0, 120.0] {
        let e = norm(deg.to_radians());
        assert!(
            (e - e0).abs() <= 1e-9 * e0,
            "turned by {deg} deg: {e} against {e0}"
        );
    }
}
