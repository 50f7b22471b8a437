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

use common::{Scratch, case};
use esail::case::{Case, CaseError, Esail, Voltage, apply_sets, validate};
use esail::force::esail::{Coefficient, SolarWind};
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

/// `count` straight radial tethers anchored evenly on the 2 m rim, the first at `phase` (rad).
fn spread(c: &mut Case, count: usize, phase: f64) {
    c.tether.count = count;
    c.tether.anchors_m = (0..count)
        .map(|j| {
            let a = phase + std::f64::consts::TAU * j as f64 / count as f64;
            [2.0 * a.cos(), 2.0 * a.sin(), 0.0]
        })
        .collect();
    c.tether.initial_alpha_deg = None;
    c.tether.initial_beta_deg = None;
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
        // Evenly around the rim, at an arbitrary phase.
        spread(&mut c, count, 0.3);
        c.tether.initial_elements = elements;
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
        let sigma = wind.coefficient(0, t, o_r.norm(), 1.0).at(0.0) * wind.speed;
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
    bad(&["esail.model=\"magic\""], "esail.model");
    bad(&["esail.modulation.law=\"square\""], "esail.modulation.law");
    bad(&["spin.sail_angle_deg=95"], "spin.sail_angle_deg");
    bad(&["spin.hold=\"sun\""], "spin.hold");
    // The tables: missing, malformed, not increasing, the wrong header or length.
    let dir = Scratch::made("tables");
    let file = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let wind_set = |p: &str| format!("esail.wind_file={p:?}");
    let table_set = |p: &str| {
        vec![
            "esail.modulation.law=\"table\"".to_string(),
            format!("esail.modulation.file={p:?}"),
        ]
    };
    for text in [
        "t_s,u_mps,n_m3\n0,4e5,7e6\n0,4e5,7e6\n",
        "t_s,u_mps\n0,4e5\n",
        "t_s,u_mps,n_m3\n0,4e5,x\n",
        "t_s,u_mps,n_m3\n0,-4e5,7e6\n",
        "t_s,u_mps,n_m3\n",
    ] {
        let p = file("wind.csv", text);
        bad(&[&wind_set(&p)], "esail.wind_file");
    }
    bad(&[&wind_set("/nonexistent/wind.csv")], "esail.wind_file");
    let short = file("g.csv", "t_s,g_1,g_2\n0,1,1\n");
    let sets = table_set(&short);
    bad(&[&sets[0], &sets[1]], "esail.modulation.file");
    bad(&[&sets[0]], "esail.modulation.file");
    bad(&["esail.wind=\"solar\""], "esail.wind");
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
        ..Default::default()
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

#[test]
fn a_voltage_table_and_a_wind_history_are_followed_and_steps_end_on_their_rows() {
    // Tether 2's voltage halves between t = 1 and 3 s by the table; the observed wind
    // doubles its density at t = 2 s. Janhunen's force goes as sqrt(n) (V - V_w): the force
    // on each tether at every row time is the closed form's, and a step ends on every row.
    let dir = Scratch::made("history");
    let table = dir.join("g.csv");
    std::fs::write(&table, "t_s,g_1,g_2,g_3,g_4\n1,1,1,1,1\n3,1,0.5,1,1.5\n").unwrap();
    let wind = dir.join("wind.csv");
    std::fs::write(&wind, "t_s,u_mps,n_m3\n0,4e5,7.3e6\n2,4e5,14.6e6\n").unwrap();
    let mut c = apply_sets(
        case("esail-160m"),
        &[
            "esail.modulation.law=\"table\"".to_string(),
            format!("esail.modulation.file={:?}", table.display().to_string()),
            format!("esail.wind_file={:?}", wind.display().to_string()),
            "integrator.dt_s=0.3".to_string(),
            "output.interval_s=0.3".to_string(),
            "integrator.t_end_s=4.0".to_string(),
        ],
    )
    .unwrap();
    validate(&c).unwrap();
    // g_4 leaves [0, 1]: clamped, with a warning naming the tether and the time.
    let warnings = esail::case::warnings(&c);
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("tether 4") && w.contains("t = 3 s")),
        "{warnings:?}"
    );
    c.orbit.gravity = false;
    let mut sim = esail::sim::Simulation::new(&c);
    let mut ends = vec![];
    while !sim.done() {
        sim.step().unwrap();
        ends.push(sim.t);
    }
    for row in [1.0, 2.0, 3.0] {
        assert!(ends.contains(&row), "no step ends on {row}: {ends:?}");
    }
    let model = &sim.model;
    let w = model.wind.as_ref().unwrap();
    let vw = w.deflection_voltage();
    let force = |t: f64| model.esail_forces(t, &sim.z);
    let f0 = force(0.5);
    // The density, linear between the rows: 9.125e6 at 0.5 s.
    for (t, g, n) in [
        (0.5, [1.0, 1.0, 1.0, 1.0], 9.125e6),
        (1.5, [1.0, 0.875, 1.0, 1.0], 12.775e6),
        (2.0, [1.0, 0.75, 1.0, 1.0], 14.6e6),
        (2.5, [1.0, 0.625, 1.0, 1.0], 14.6e6),
        (3.5, [1.0, 0.5, 1.0, 1.0], 14.6e6),
    ] {
        let f = force(t);
        for j in 0..4 {
            let expect = f0[j].norm() * (g[j] * 2e4 - vw) / (2e4 - vw) * (n / 9.125e6f64).sqrt();
            let err = (f[j].norm() - expect).abs() / expect;
            assert!(err < 1e-12, "t = {t}, tether {}: {err:e}", j + 1);
        }
    }
}

#[test]
fn the_energy_changes_by_the_work_of_the_wind_and_the_controller() {
    // Constant-length tethers without damping or gravity: the only external forces are the
    // E-sail loads and the hub's control torque, so energy_j - energy_j(0) is the sum of the
    // work columns. The trapezoid of the power over 5e-4 s steps is within 1e-5 of it (the
    // power changes over the coning's ~100 s). The relative wind, whose load also drags on
    // the spin, as well.
    for wind in ["sunline", "relative"] {
        let mut c = case("esail-160m");
        c.orbit.gravity = false;
        c.integrator.t_end_s = 40.0;
        c.integrator.dt_s = 0.01;
        c.integrator.tolerance = 1e-12;
        c.esail.as_mut().unwrap().wind = Some(wind.into());
        let mut sim = esail::sim::Simulation::new(&c);
        let e0 = sim.observe().energy;
        while !sim.done() {
            sim.step().unwrap();
        }
        let obs = sim.observe();
        let work = obs.esail.as_ref().unwrap().work;
        let de = obs.energy - e0;
        eprintln!("{wind}: energy change {de:e}, work {work:?}");
        assert!(work.esail > 0.0 && work.control != 0.0);
        let err = (de - work.total()).abs() / work.total().abs();
        assert!(
            err < 1e-5,
            "{wind}: energy change {de:e} against work {:e}",
            work.total()
        );
    }
}

#[test]
fn a_harmonic_modulation_gives_the_closed_form_torque_about_the_spin_plane() {
    // A straight Sun-facing sail of N evenly spread tethers of length L from hub radius R,
    // tether j at voltage V g_j, g_j = g0 + a cos(zeta_j - phi): tether j feels k sqrt(eps0
    // m_p n) (V g_j - V_w) u per length along the Sun line u_hat, at arm R + s along e_j.
    // Summed, sum_j (V g_j - V_w) e_j = V a (N / 2) s_hat(phi) (the cosines of evenly
    // spread phases), so the torque about the hub is
    //     M = k sqrt(eps0 m_p n) u V a (N / 2) (R L + L^2 / 2) s_hat(phi) x u_hat,
    // s_hat(phi) the spin-plane direction at phase phi, at every time and spin phase.
    for (count, phase) in [(4, 0.0), (5, 40.0), (6, -100.0)] {
        let mut c = case("esail-160m");
        spread(&mut c, count, 0.0);
        c.esail.as_mut().unwrap().modulation = Some(esail::case::Modulation {
            law: Some("harmonic".into()),
            g0: Some(0.5),
            amplitude: Some(0.3),
            phase_deg: Some(phase),
            ..Default::default()
        });
        let (model, z) = setup::build(&c);
        let t = 0.0;
        let obs = esail::observe::observe(&model, t, &z, &[]);
        let torque = obs.esail.as_ref().unwrap().torque;
        let wind = model.wind.as_ref().unwrap();
        let (o_r, _) = esail::force::esail::reference(&model.orbit, t);
        let n = 7.3e6 * (esail::force::gravity::AU_M / o_r.norm()).powi(2);
        let k = 0.18 * (esail::force::esail::EPS0 * esail::force::esail::PROTON_MASS * n).sqrt();
        // The deformed length of the pre-stretched tethers, from the state.
        let x = |i: usize| Vector3::from_column_slice(&z[model.node(0, i)..][..3]);
        let ne = c.tether.initial_elements;
        let length: f64 = (0..ne).map(|i| (x(i + 1) - x(i)).norm()).sum();
        let r = (x(0) - Vector3::from_column_slice(&z[..3])).norm();
        let u_hat = o_r.normalize();
        // s_hat(phi): phase 0 along the spin axis x the orbit normal (Sun-facing), turning
        // about the spin axis.
        let axis = esail::hub::attitude(&Vector3::from_column_slice(&z[6..9]))
            .column(2)
            .into_owned();
        let s0 = axis.cross(&Vector3::z()).normalize();
        let phi = phase.to_radians();
        let s_hat = s0 * phi.cos() + axis.cross(&s0) * phi.sin();
        let expect = s_hat.cross(&u_hat)
            * (k * wind.speed * 2e4 * 0.3 * count as f64 / 2.0
                * (r * length + length * length / 2.0));
        let err = (torque - expect).norm() / expect.norm();
        assert!(
            err < 1e-6,
            "{count} tethers, phase {phase}: {torque:?} against {expect:?} ({err:e})"
        );
    }
}

#[test]
fn a_sun_facing_sail_cones_downwind_as_statics_says() {
    // In the frame spinning with the sail at Omega and accelerating with it at a = F / M,
    // a tether of line density mu with a remote unit m, anchored at radius R, carries the
    // centrifugal tension T(s) = Omega^2 [m (R + L) + mu ((R + L)^2 - s^2) / 2] at radius s,
    // and out of the spin plane feels q = sigma - mu a per length (sigma the E-sail force
    // per length, along the spin axis) and -m a at its tip. For small slopes z' the
    // balance of the part outboard of s gives T z' = q (R + L - s) - m a, so the remote
    // unit lies z(R + L) = int_R^(R + L) [q (R + L - s) - m a] / T ds downwind, and the chord
    // makes the angle beta = atan(z / L) with the spin plane.
    //
    // esail-160m at 2 deg/s with the Sun line held still (a vanishing solar gravitational
    // parameter), the force ramped in over 1,000 s (many times the ~180 s out-of-plane
    // period, so the swing it leaves is a few per cent), beta averaged over the next 1,000 s.
    // The linear statics leave out the elastic stretch (0.1 %) and slope^2 (1e-8): 0.5 %.
    let spin: f64 = 2.0;
    let mut c = apply_sets(
        case("esail-160m"),
        &[
            format!("spin.rate_degps=[0, 0, {spin}]"),
            "orbit.gravity=false".into(),
            "orbit.mu_sun_m3ps2=1.0".into(),
            "esail.ramp_s=1000".into(),
            "integrator.t_end_s=2000".into(),
            "integrator.step=\"adaptive\"".into(),
            "integrator.refresh=\"cost\"".into(),
            "output.interval_s=1".into(),
        ],
    )
    .unwrap();
    validate(&c).unwrap();
    c.integrator.dt_max_s = 1.0;
    let mut sim = esail::sim::Simulation::new(&c);
    let (mut sum, mut weight) = (0.0, 0.0);
    let mut t_prev = sim.t;
    let mut force = 0.0;
    while !sim.done() {
        sim.step().unwrap();
        if sim.t > 1000.0 {
            let obs = sim.observe();
            let h = sim.t - t_prev;
            let mean: f64 = obs.tethers.iter().map(|t| t.beta).sum::<f64>() / 4.0;
            sum += mean * h;
            weight += h;
            force = obs.esail.as_ref().unwrap().force.norm();
        }
        t_prev = sim.t;
    }
    let beta = sum / weight;
    let tc = &c.tether;
    let mu = tc.density_kgpm3 * std::f64::consts::PI / 4.0 * tc.diameter_m.powi(2);
    let tether = esail::tether::equilibrium::SpinningTether {
        omega: spin.to_radians(),
        mu,
        tip_mass: tc.remote_unit_mass_kg,
        anchor_radius: 2.0,
        length: tc.initial_length_m,
    };
    let total_mass = c.hub.mass_kg + 4.0 * (tc.remote_unit_mass_kg + mu * tc.initial_length_m);
    let expect = esail::tether::equilibrium::coning(
        &tether,
        force / (4.0 * tc.initial_length_m),
        force / total_mass,
    );
    let err = (beta - expect).abs() / expect;
    eprintln!(
        "beta {:.6e} deg against the statics' {:.6e} deg ({err:.2e})",
        beta.to_degrees(),
        expect.to_degrees()
    );
    assert!(
        err < 5e-3,
        "coning {beta:e} against {expect:e} rad ({err:e})"
    );
    // The remote units' share (m a) is 1.5 % of the load: leaving the hub's acceleration out
    // would fail the tolerance.
    assert!(tc.remote_unit_mass_kg * force / total_mass > 1e-2 * force / 4.0);
}

#[test]
fn the_relative_wind_drags_on_the_spin_as_the_midpoint_rule_of_r_squared_says() {
    // A straight Sun-facing sail spinning at omega about its axis n: a node at radius r moves
    // at omega r across its tether and across the wind, so the relative wind adds -C omega r
    // per length to the load (linear law), and each element of length lam at mid-radius r_m
    // adds -C lam omega r_m along the spin, torque -C omega lam r_m^2 about n. Summed over an
    // element mesh of N tethers from radius R to R + L, that is the midpoint rule of
    // int r^2 dr, low by lam^3 / 12 an element (r^2's second derivative is 2), so
    //     M_n = -N C omega ((R + L)^3 - R^3) / 3 + N n_e C omega lam^3 / 12
    // exactly, less than the continuum's by 1.5 % at 8 elements of 20 m. The other wind
    // modes see none of it; nor does the force, whose parts cancel over evenly spread tethers.
    for (count, elements) in [(4, 8), (5, 3)] {
        let torque = |wind: &str| {
            let mut c = case("esail-160m");
            spread(&mut c, count, 0.3);
            c.tether.initial_elements = elements;
            c.esail.as_mut().unwrap().wind = Some(wind.into());
            let (model, z) = setup::build(&c);
            let obs = esail::observe::observe(&model, 0.0, &z, &[]);
            let e = obs.esail.unwrap();
            let axis = esail::hub::attitude(&Vector3::from_column_slice(&z[6..9]))
                .column(2)
                .into_owned();
            let x = |i: usize| Vector3::from_column_slice(&z[model.node(0, i)..][..3]);
            let hub = Vector3::from_column_slice(&z[..3]);
            let (r, length) = ((x(0) - hub).norm(), (x(elements) - x(0)).norm());
            let Coefficient::Linear(coefficient) = model.wind.as_ref().unwrap().coefficient(
                0,
                0.0,
                esail::force::gravity::AU_M * c.orbit.radius_au,
                1.0,
            ) else {
                unreachable!("Janhunen's law is linear")
            };
            (
                e.torque.dot(&axis),
                e.force,
                coefficient,
                r,
                length,
                c.spin.rate_degps[2],
            )
        };
        let (relative, f_rel, c, r, length, rate) = torque("relative");
        let (aberrated, f_ab, ..) = torque("aberrated");
        let omega = rate.to_radians();
        let lam = length / elements as f64;
        let n = count as f64;
        let expect = -n * c * omega * ((r + length).powi(3) - r.powi(3)) / 3.0
            + n * elements as f64 * c * omega * lam.powi(3) / 12.0;
        let drag = relative - aberrated;
        eprintln!("{count} x {elements}: drag {drag:e} N m against {expect:e}");
        assert!(
            (drag - expect).abs() <= 1e-6 * expect.abs(),
            "{count} x {elements}: {drag:e} against {expect:e}"
        );
        assert!(
            (f_rel - f_ab).norm() <= 1e-9 * f_ab.norm(),
            "{f_rel:?} {f_ab:?}"
        );
    }
}
