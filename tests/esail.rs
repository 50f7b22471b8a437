//! The E-sail force (`[esail]`, ESAIL.md) against what statics and the momentum balance say
//! of it, and its case keys.
//!
//! - A rigid flat sail of `N` straight tethers of deformed length `L`, evenly spread in the
//!   spin plane (normal `n`), at one voltage: each tether feels `C L (w - (w.e) e)`, and
//!   `sum_j e_j e_j^T = (N / 2)(I - n n^T)` (for `N >= 3`), so the sail feels
//!   `F = (sigma N L / 2)(u_hat + (u_hat.n) n)`, `sigma = C u`. The model's residual, with the
//!   force on against off, must give that, with nothing on the material coordinates, at any
//!   sail angle (the spin axis turned from the Sun line about the orbit normal).
//! - With gravity, thrust and deployment off, the only external force is the E-sail's: the
//!   system's linear momentum changes at that force's rate.

mod common;

use common::case;
use esail::case::{Case, CaseError, Esail, Voltage, apply_sets, validate};
use esail::force::esail::SolarWind;
use esail::integrate::Dae;
use esail::setup;
use nalgebra::Vector3;

fn esail_on(mut c: Case) -> Case {
    c.esail = Some(Esail {
        enabled: true,
        ..Default::default()
    });
    c
}

#[test]
fn a_straight_sail_feels_the_rigid_flat_sail_s_force_and_no_material_load() {
    for (count, elements, sail_angle) in [
        (3, 3, 0.0),
        (4, 8, 0.0),
        (5, 1, 35.0),
        (7, 2, -60.0),
        (4, 8, 35.0),
    ] {
        let mut c = esail_on(case("esail-160m"));
        c.spin.sail_angle_deg = Some(sail_angle);
        c.tether.count = count;
        c.tether.initial_elements = elements;
        // Evenly around the rim, at an arbitrary phase.
        c.tether.anchors_m = (0..count)
            .map(|j| {
                let a = 0.3 + std::f64::consts::TAU * j as f64 / count as f64;
                [2.0 * a.cos(), 2.0 * a.sin(), 0.0]
            })
            .collect();
        c.tether.initial_alpha_deg = None;
        c.tether.initial_beta_deg = None;
        let mut off = c.clone();
        off.esail = None;
        let (model, z) = setup::build(&c);
        let (model_off, _) = setup::build(&off);
        let (nz, nl) = (model.n_states(), model.n_multipliers());
        let (k, lam) = (vec![0.0; nz], vec![0.0; nl]);
        let t = 2.0;
        let (mut r_on, mut r_off) = (vec![0.0; nz + nl], vec![0.0; nz + nl]);
        model.residual(t, &z, &k, &lam, &mut r_on);
        model_off.residual(t, &z, &k, &lam, &mut r_off);
        // The load, from the residual rows (`M a - F`).
        let mut total = Vector3::<f64>::zeros();
        for j in 0..count {
            for i in 0..=elements {
                let b = model.node(j, i);
                for cmp in 0..3 {
                    total[cmp] -= r_on[b + 4 + cmp] - r_off[b + 4 + cmp];
                }
                assert_eq!(
                    r_on[b + 7],
                    r_off[b + 7],
                    "a load on p (tether {j}, node {i})"
                );
            }
        }
        // Hub rows untouched: the force reaches the hub through the anchors only.
        assert_eq!(r_on[..12], r_off[..12]);
        // The closed form, with the deformed length and the spin axis of the initial state.
        let wind: &SolarWind = model.wind.as_ref().unwrap();
        let (o_r, _) = esail::force::esail::reference(&model.orbit, t);
        let sigma = wind.coefficient(0, t, o_r.norm(), 1.0) * wind.speed;
        let x = |j: usize, i: usize| Vector3::from_column_slice(&z[model.node(j, i)..][..3]);
        let length: f64 = (0..elements).map(|i| (x(0, i + 1) - x(0, i)).norm()).sum();
        // The spin axis: the hub's body z (the tethers lie in its plane).
        let n = esail::hub::attitude(&Vector3::from_column_slice(&z[6..9]))
            .column(2)
            .into_owned();
        let u = o_r.normalize();
        let expect = (u + n * u.dot(&n)) * (sigma * count as f64 * length / 2.0);
        // The wind at each element's midpoint leans off the reference point's Sun line by up
        // to 160 m / 1 AU = 1e-9 rad: that, not round-off, sets the tolerance.
        // The sail angle turns the spin axis about the orbit normal (+Z_g) towards the
        // orbital motion (+Y_g at the reference point's position): so the transverse thrust.
        let delta = sail_angle.to_radians();
        assert!(
            (n.angle(&u) - delta.abs()).abs() < 1e-6,
            "sun angle {}",
            n.angle(&u)
        );
        assert!(total.y * delta >= 0.0 && (delta == 0.0 || total.y.abs() > 0.1 * total.x));
        let err = (total - expect).norm() / expect.norm();
        assert!(
            err <= 1e-8,
            "{count} x {elements}: {total:?} against {expect:?} ({err:e})"
        );
        let per_tether: Vector3<f64> = model.esail_forces(t, &z).iter().sum();
        assert!((per_tether - total).norm() <= 1e-12 * expect.norm());
    }
}

#[test]
fn with_only_the_wind_pushing_the_momentum_changes_at_the_e_sail_force() {
    // esail-160m without gravity, 10 s: dP/dt = F_esail, the trapezoid of the force at the
    // step ends against the momentum's change (the force changes slowly: the coning swings
    // over ~100 s, so the trapezoid's own error is far below the tolerance).
    let mut c = case("esail-160m");
    c.orbit.gravity = false;
    c.integrator.dt_s = 0.01;
    c.integrator.t_end_s = 10.0;
    c.integrator.tolerance = 1e-12;
    let mut sim = esail::sim::Simulation::new(&c);
    let force = |sim: &esail::sim::Simulation| -> Vector3<f64> {
        sim.model.esail_forces(sim.t, &sim.z).iter().sum()
    };
    let p0 = sim.observe().momentum;
    let (mut impulse, mut f_prev) = (Vector3::zeros(), force(&sim));
    let mut t_prev = sim.t;
    while !sim.done() {
        sim.step().expect("step converges");
        let f = force(&sim);
        impulse += (f + f_prev) * (0.5 * (sim.t - t_prev));
        (f_prev, t_prev) = (f, sim.t);
    }
    let dp = sim.observe().momentum - p0;
    let err = (dp - impulse).norm() / impulse.norm();
    eprintln!("impulse {impulse:?}, momentum change {dp:?}: {err:e}");
    assert!(
        impulse.norm() > 1e-4 * 10.0 * 1e-2,
        "the wind pushes: {impulse:?}"
    );
    assert!(err <= 1e-6, "momentum change off the impulse by {err:e}");
}

#[test]
fn bad_e_sail_input_names_its_key() {
    let bad = |items: &[&str], field: &str| {
        let sets: Vec<String> = items.iter().map(|s| s.to_string()).collect();
        let c = apply_sets(case("esail-160m"), &sets);
        let err = match c {
            Ok(c) => validate(&c).expect_err("refused"),
            Err(e) => e,
        };
        assert!(
            matches!(&err, CaseError::Invalid { field: f, .. } if f == field),
            "{items:?}: {err}"
        );
    };
    bad(&["esail.voltage_v=-20000"], "esail.voltage_v");
    bad(
        &["esail.voltage_v=[2e4, 2e4, -1, 2e4]"],
        "esail.voltage_v[2]",
    );
    bad(&["esail.voltage_v=[2e4, 2e4]"], "esail.voltage_v");
    bad(&["esail.model=\"trapped\""], "esail.model");
    bad(&["esail.wind=\"relative\""], "esail.wind");
    bad(&["esail.ramp_s=-1"], "esail.ramp_s");
    bad(&["esail.voltage_v=inf"], "esail.voltage_v");
    // One per tether is accepted, and a voltage below V_w warns.
    let c = apply_sets(
        case("esail-160m"),
        &["esail.voltage_v=[2e4, 1e4, 500, 2e4]".to_string()],
    )
    .unwrap();
    validate(&c).unwrap();
    assert!(matches!(
        c.esail.as_ref().unwrap().voltage_v,
        Some(Voltage::PerTether(_))
    ));
    let warnings = esail::case::warnings(&c);
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("tether 3") && w.contains("esail.voltage_v")),
        "{warnings:?}"
    );
}

#[test]
fn a_harmonic_modulation_follows_each_tether_s_spin_phase() {
    // Four tethers 90 deg apart, g = 0.5 + 0.4 cos(zeta_j - 30 deg): the fractions sum to
    // 4 g0 at every time (the cosines of evenly spaced phases cancel), each lies within
    // g0 +- a, and each tether turns through them once per spin period (0.48 deg/s: 750 s).
    let mut c = case("esail-tilted");
    let e = c.esail.as_mut().unwrap();
    e.modulation = Some(esail::case::Modulation {
        law: Some("harmonic".into()),
        g0: Some(0.5),
        amplitude: Some(0.4),
        phase_deg: Some(30.0),
    });
    let (model, _) = setup::build(&c);
    let mut lo_hi = (f64::MAX, f64::MIN);
    for t in [0.0, 100.0, 187.5, 401.0, 749.0] {
        let g: Vec<f64> = (0..4).map(|j| model.voltage_factor(j, t)).collect();
        let sum: f64 = g.iter().sum();
        assert!((sum - 2.0).abs() < 1e-9, "t = {t}: {g:?}");
        for &x in &g {
            assert!((0.1 - 1e-12..=0.9 + 1e-12).contains(&x), "t = {t}: {g:?}");
            lo_hi = (lo_hi.0.min(x), lo_hi.1.max(x));
        }
        // A quarter turn later (187.5 s at 0.48 deg/s) tether j has tether j+1's phase,
        // whichever way the sail spins: the factors are the same set.
        let quarter: Vec<f64> = (0..4).map(|j| model.voltage_factor(j, t + 187.5)).collect();
        let mut a = g.clone();
        let mut b = quarter.clone();
        a.sort_by(f64::total_cmp);
        b.sort_by(f64::total_cmp);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-4, "t = {t}: {g:?} then {quarter:?}");
        }
    }
    assert!(lo_hi.1 - lo_hi.0 > 0.5, "the factors differ: {lo_hi:?}");
    // Over one turn one tether's factor sweeps g0 +- a.
    let one: Vec<f64> = (0..75)
        .map(|i| model.voltage_factor(0, 10.0 * i as f64))
        .collect();
    let (lo, hi) = one
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)));
    assert!(lo < 0.11 && hi > 0.89, "tether 1 over a turn: {lo} .. {hi}");
}
