//! The reference orbit (`[orbit]`): a Kepler orbit, elliptic if asked, that the simulator
//! re-bases on the centre of mass's osculating orbit once thrust has carried the sail
//! `orbit.rectify_m` from it (rectification).
//!
//! - A free body (the hub alone) on an orbit of its own, 50 m/s off the reference, integrated
//!   in the Encke frame for a year, with and without rectification, on a circular and an
//!   elliptic reference: its heliocentric position against the closed-form Kepler orbit of
//!   its initial state.
//! - The paper's sail under the nominal E-sail force for 30 days (2,450 km off its orbit), with
//!   rectification and without: the same steps and outputs. A sail under 100 times that force
//!   (7e-5 m/s^2): none of its outputs jumps where the reference is re-based.
//! - A run stopped at a checkpoint after a rectification and resumed is the uninterrupted
//!   run, bit for bit.
//! - The keys: bad values exit 2 naming the key.

mod common;

use common::case;
use esail::api::{self, Columns};
use esail::case::{Case, CaseError, Voltage, apply_sets, validate};
use esail::force::gravity::Kepler;
use esail::hub;
use esail::output::run_dir::RunDir;
use esail::sim::Simulation;
use nalgebra::Vector3;

const YEAR: f64 = 365.25 * 86400.0;

/// Case A's hub alone, not spinning, no control: a rigid body on its orbit, stepped
/// adaptively with a tight tolerance.
fn free_hub(eccentricity: f64, rectify_m: f64, t_end: f64) -> Simulation {
    let mut c = case("A");
    c.orbit.eccentricity = Some(eccentricity);
    c.orbit.true_anomaly_deg = Some(40.0);
    c.orbit.rectify_m = Some(rectify_m);
    c.spin.rate_degps = [0.0; 3];
    c.spin.control = false;
    c.integrator.step = "adaptive".into();
    c.integrator.dt_s = 1000.0;
    c.integrator.dt_max_s = 2.0e5;
    c.integrator.rtol = 1e-13;
    c.integrator.atol = 1e-9;
    // Newton's residual is a force (N): at the default 1e-10 it leaves 2.5e-13 m/s^2 of the
    // hub's acceleration, 45 m in a year.
    c.integrator.tolerance = 1e-14;
    c.integrator.t_end_s = t_end;
    c.output.interval_s = t_end;
    let mut sim = Simulation::new(&c);
    sim.model.tethers.clear();
    sim.model.relayout();
    sim.z.truncate(hub::N);
    sim.z[hub::VEL..hub::VEL + 3].copy_from_slice(&[30.0, -40.0, 5.0]);
    sim
}

fn heliocentric(sim: &Simulation) -> (Vector3<f64>, Vector3<f64>) {
    let (o, v) = sim.model.orbit.state(sim.t);
    let x = Vector3::from_column_slice(&sim.z[hub::POS..hub::POS + 3]);
    let u = Vector3::from_column_slice(&sim.z[hub::VEL..hub::VEL + 3]);
    (o + x, v + u)
}

#[test]
fn a_free_orbit_integrated_for_a_year_is_its_closed_form() {
    for eccentricity in [0.0, 0.3] {
        for rectify_m in [1e5, 1e30] {
            let mut sim = free_hub(eccentricity, rectify_m, YEAR);
            let (r0, v0) = heliocentric(&sim);
            let kepler = Kepler::new(sim.model.orbit.mu, 0.0, r0, v0).unwrap();
            let mut worst: f64 = 0.0;
            while !sim.done() {
                sim.step().unwrap();
                let (r, _) = heliocentric(&sim);
                worst = worst.max((r - kepler.state(sim.t).0).norm());
            }
            let x = Vector3::from_column_slice(&sim.z[..3]).norm();
            let out = &sim.run.outcome;
            eprintln!(
                "e = {eccentricity}, rectify_m = {rectify_m:e}: {} steps, {} rectifications, \
                 |x| = {x:.3e} m at the end, worst {worst:.3e} m off the closed form",
                sim.steps, out.rectifications
            );
            // Measured: 1.3 mm (circular) and 1.4 mm (e = 0.3) rectified, the closed form's
            // own round-off at 1 AU; 0.34 and 0.35 m without, 4e9 m from the reference,
            // where the integrator carries the whole orbit difference.
            if rectify_m < 1e10 {
                assert!(out.rectifications >= 1, "never rectified");
                // Re-based on the body's own orbit, the reference carries it.
                assert!(x < 1.0, "{x} m from the reference");
                assert!(worst < 5e-3, "{worst} m off the closed form");
            } else {
                assert_eq!(out.rectifications, 0);
                assert!(x > 1e9, "{x} m from the reference");
                assert!(worst < 1.0, "{worst} m off the closed form");
            }
        }
    }
}

/// `esail-160m` with one element a tether, no controller (whose gains make the attitude
/// stiff) and adaptive steps, its voltage raised to 2 MV: 7e-5 m/s^2, 65 km in 12 hours.
fn sail(rectify_m: f64, t_end: f64) -> Case {
    let mut c = case("esail-160m");
    c.tether.initial_elements = 1;
    c.spin.control = false;
    c.integrator.step = "adaptive".into();
    c.integrator.error_norm = Some("transverse".into());
    c.integrator.dt_s = 1.0;
    c.integrator.dt_max_s = 100.0;
    c.integrator.rtol = 1e-5;
    c.integrator.t_end_s = t_end;
    c.output.interval_s = 600.0;
    c.orbit.rectify_m = Some(rectify_m);
    c.esail.as_mut().unwrap().voltage_v = Some(Voltage::All(2.0e6));
    c
}

fn column<'a>(c: &'a Columns, name: &str) -> &'a [f64] {
    c.column(name).unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn a_sail_rectified_for_30_days_gives_the_outputs_of_one_that_is_not() {
    // The nominal force (20 kV, 7e-7 m/s^2): 2,450 km in 30 days, the default threshold of
    // 100 km passed 4 times. Both runs at once, on their own threads.
    let month = 30.0 * 86400.0;
    let (on, off) = std::thread::scope(|s| {
        let run = |rectify_m: f64| {
            s.spawn(move || {
                let mut c = sail(rectify_m, month);
                c.esail.as_mut().unwrap().voltage_v = Some(Voltage::All(2.0e4));
                c.output.interval_s = 3600.0;
                api::run_in_memory(&c, false, &mut || false).unwrap()
            })
        };
        let (on, off) = (run(1.0e5), run(1e30));
        (on.join().unwrap(), off.join().unwrap())
    });
    assert_eq!(on.summary.status, "completed");
    assert_eq!(off.summary.rectifications, 0);
    assert!(
        on.summary.rectifications >= 3,
        "{}",
        on.summary.rectifications
    );
    // The error norm weighs the tethers against the hub, not against the reference: both
    // runs take the same steps (measured: 76,323 each).
    let (sa, sb) = (on.summary.steps as f64, off.summary.steps as f64);
    assert!((sa - sb).abs() <= 0.01 * sb, "{sa} steps against {sb}");
    let (a, b) = (&on.timeseries, &off.timeseries);
    assert_eq!(a.rows(), b.rows());
    let hub = |c: &Columns| {
        let (x, y, z) = (
            column(c, "hub_x_m"),
            column(c, "hub_y_m"),
            column(c, "hub_z_m"),
        );
        (0..c.rows())
            .map(|i| Vector3::new(x[i], y[i], z[i]))
            .collect::<Vec<_>>()
    };
    let (ha, hb) = (hub(a), hub(b));
    let reach = hb.last().unwrap().norm();
    assert!(reach > 2e6, "the sail moved only {reach} m");
    let apart = ha
        .iter()
        .zip(&hb)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max);
    // Measured: 5.6 m apart at 2,456 km (2.3e-6). The wind's density is taken at the
    // reference's distance from the Sun: without rectification up to 2,450 km nearer than the
    // sail, 3e-5 too dense at the end (the force 1.6e-5 too strong); with it, within 100 km.
    eprintln!(
        "{} rectifications, {sa} and {sb} steps; the hub {reach:.4e} m off the case's orbit \
         at the end; with and without rectification {apart:.3e} m apart",
        on.summary.rectifications
    );
    assert!(apart < 1e-5 * reach, "{apart} m apart");
    // Measured: within 1.7e-5 (alpha), 7e-6 (beta), 8e-10 (spin) and 9.5e-6 (energy, mostly
    // the hub's drift: the force's difference above) of their largest values.
    for (name, tol) in [
        ("alpha_deg_1", 1e-3),
        ("beta_deg_2", 1e-3),
        ("omega_z_degps", 1e-6),
        ("energy_j", 1e-4),
    ] {
        let (x, y) = (column(a, name), column(b, name));
        let worst = x
            .iter()
            .zip(y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        let size = y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        eprintln!("{name}: {worst:.3e} apart (of {size:.3e})");
        assert!(worst <= tol * size, "{name}: {worst} of {size}");
    }
}

#[test]
fn no_output_jumps_where_the_reference_is_re_based() {
    // Every output of one state, observed before and after the reference is re-based on it.
    let mut sim = Simulation::new(&sail(1e30, 4000.0));
    while !sim.done() {
        sim.step().unwrap();
    }
    let before = sim.observe();
    assert!(before.hub_position.norm() > 300.0);
    assert!(sim.rectify_now());
    let after = sim.observe();
    let x = Vector3::from_column_slice(&sim.z[..3]).norm();
    assert!(x < 10.0, "the hub is {x} m from the new reference");
    let close = |a: f64, b: f64, tol: f64, what: &str| {
        assert!((a - b).abs() <= tol, "{what}: {a} -> {b}");
    };
    close(
        0.0,
        (before.hub_position - after.hub_position).norm(),
        1e-4,
        "hub position",
    );
    close(
        0.0,
        (before.hub_velocity - after.hub_velocity).norm(),
        1e-10,
        "hub velocity",
    );
    close(
        0.0,
        (before.momentum - after.momentum).norm(),
        1e-8,
        "momentum",
    );
    let l = before.angular_momentum.norm();
    close(
        0.0,
        (before.angular_momentum - after.angular_momentum).norm(),
        1e-9 * l,
        "ang",
    );
    close(
        before.energy,
        after.energy,
        1e-9 * before.energy.abs(),
        "energy",
    );
    close(
        before.jacobi,
        after.jacobi,
        1e-9 * before.jacobi.abs(),
        "jacobi",
    );
    for (p, q) in before.tethers.iter().zip(&after.tethers) {
        close(p.alpha, q.alpha, 1e-12, "alpha");
        close(p.beta, q.beta, 1e-12, "beta");
        close(
            p.tension_hub,
            q.tension_hub,
            1e-9 * p.tension_hub,
            "tension",
        );
        close(p.drum_force, q.drum_force, 0.0, "drum force");
        close(
            0.0,
            (p.ru_velocity - q.ru_velocity).norm(),
            1e-10,
            "ru velocity",
        );
    }
    let (e0, e1) = (before.esail.unwrap(), after.esail.unwrap());
    close(e0.sun_angle, e1.sun_angle, 1e-12, "sun angle");
    // The density is taken at the new reference's distance: 300 m further out, 4e-9.
    close(
        0.0,
        (e0.force - e1.force).norm(),
        1e-8 * e0.force.norm(),
        "E-sail force",
    );
}

fn temp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("esail-orbit-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn a_run_resumed_after_a_rectification_is_the_run_that_was_not_stopped() {
    let mut c = sail(10.0, 3000.0);
    c.output.interval_s = 50.0;
    c.output.checkpoint_interval_s = Some(500.0);
    let whole = temp("whole");
    let (mut sink, mut sim) = api::start_dir(&c, &whole, true, false).unwrap();
    let all = api::execute(&mut sim, &mut sink, &mut || false).unwrap();
    assert!(all.rectifications >= 2, "{}", all.rectifications);
    drop(sink);

    let part = temp("part");
    let (mut sink, mut sim) = api::start_dir(&c, &part, true, false).unwrap();
    let mut stop_after = 0;
    let mut stop = || {
        stop_after += 1;
        stop_after == 2 * all.steps / 3
    };
    let partial = api::execute(&mut sim, &mut sink, &mut stop).unwrap();
    assert_eq!(partial.status, "interrupted");
    assert!(
        partial.rectifications >= 1,
        "stopped before any rectification"
    );
    drop(sink);
    let (mut sink, mut sim) = RunDir::resume(&part, true).unwrap();
    assert!(
        sim.model.orbit.rectified(),
        "the checkpoint lost the reference"
    );
    let end = api::execute(&mut sim, &mut sink, &mut || false).unwrap();
    assert_eq!(end.rectifications, all.rectifications);
    let (a, b) = (
        std::fs::read(whole.join("timeseries.csv")).unwrap(),
        std::fs::read(part.join("timeseries.csv")).unwrap(),
    );
    assert!(a == b, "timeseries.csv differs");
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&part);
}

#[test]
fn an_elliptic_orbit_starts_where_its_elements_say() {
    let mut c = case("A");
    c.orbit.eccentricity = Some(0.2);
    c.orbit.true_anomaly_deg = Some(90.0);
    let (model, _) = esail::setup::build(&c);
    let (r, v) = model.orbit.state(0.0);
    let a = esail::force::gravity::AU_M;
    // At nu = 90 deg: r = p = a (1 - e^2), radial speed e sqrt(mu/p).
    assert!((r.x / (a * 0.96) - 1.0).abs() < 1e-14 && r.y == 0.0);
    let p = a * 0.96;
    assert!((v.x / (0.2 * (model.orbit.mu / p).sqrt()) - 1.0).abs() < 1e-14);
}

#[test]
fn bad_orbit_keys_name_the_key() {
    for (set, key) in [
        ("orbit.eccentricity=1.0", "orbit.eccentricity"),
        ("orbit.eccentricity=-0.1", "orbit.eccentricity"),
        ("orbit.eccentricity=nan", "orbit.eccentricity"),
        ("orbit.true_anomaly_deg=inf", "orbit.true_anomaly_deg"),
        ("orbit.true_anomaly_deg=400", "orbit.true_anomaly_deg"),
        ("orbit.rectify_m=0", "orbit.rectify_m"),
        ("orbit.rectify_m=-5", "orbit.rectify_m"),
    ] {
        let err = apply_sets(case("A"), &[set.to_string()])
            .and_then(|c| validate(&c).map(|_| c))
            .expect_err(set);
        match &err {
            CaseError::Invalid { field, .. } => assert_eq!(field, key, "{set}"),
            other => panic!("{set}: {other}"),
        }
    }
    let ok = apply_sets(
        case("A"),
        &[
            "orbit.eccentricity=0.99".to_string(),
            "orbit.true_anomaly_deg=-180".to_string(),
            "orbit.rectify_m=1e4".to_string(),
        ],
    )
    .unwrap();
    validate(&ok).unwrap();
}
