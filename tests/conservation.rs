//! A closed system (no gravity, no control torque, no thrust, drums at rest) conserves its
//! angular momentum and linear momentum; 2-stage Gauss-Legendre is symplectic, so its energy
//! error stays bounded; and the constraints hold at step ends (C_2, C_3 to the Newton
//! tolerance, C_1 to the O(dt^5) quadrature error of the anchor motion).

mod common;

use common::{case, closed};
use esail::sim::Simulation;

#[test]
fn closed_sail_conserves_momenta_and_energy_over_ten_thousand_steps() {
    let mut c = closed(case("A"));
    // Excite in-plane and out-of-plane libration and the hub's reaction to it.
    c.tether.initial_elements = 2;
    c.tether.initial_alpha_deg = Some(vec![8.0, -5.0, 3.0, 0.0]);
    c.tether.initial_beta_deg = Some(vec![2.0, 0.0, -4.0, 1.0]);
    c.integrator.dt_s = 2e-3;
    c.integrator.tolerance = 1e-13;
    let mut sim = Simulation::new(&c);
    let o0 = sim.observe();
    let (l0, p_scale, e0) = (o0.angular_momentum, o0.momentum.norm().max(1e-3), o0.energy);
    let (mut dl, mut dp, mut de, mut c1, mut c23) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut alpha_range = (f64::MAX, f64::MIN);
    for _ in 0..10_000 {
        sim.step().expect("step converges");
        let o = sim.observe();
        dl = dl.max((o.angular_momentum - l0).norm() / l0.norm());
        dp = dp.max((o.momentum - o0.momentum).norm() / p_scale);
        de = de.max((o.energy - e0).abs() / e0);
        c1 = c1.max(o.anchor_residual);
        c23 = c23.max(o.material_residual);
        alpha_range = (
            alpha_range.0.min(o.tethers[0].alpha),
            alpha_range.1.max(o.tethers[0].alpha),
        );
    }
    // The test is only meaningful if something moved.
    assert!(
        alpha_range.1 - alpha_range.0 > 1e-4,
        "no libration: {alpha_range:?}"
    );
    eprintln!("dL {dl:e} dP {dp:e} dE {de:e} C1 {c1:e} C23 {c23:e} alpha {alpha_range:?}");
    assert!(dl <= 1e-10, "angular momentum drift {dl:e}");
    assert!(dp <= 1e-10, "linear momentum drift {dp:e}");
    assert!(de <= 1e-8, "energy error {de:e}");
    assert!(c1 <= 1e-9, "anchor constraint residual {c1:e} m");
    assert!(
        c23 <= 1e-9,
        "material-coordinate constraint residual {c23:e} m"
    );
}

#[test]
fn slack_fine_mesh_keeps_its_energy() {
    // Unstretched at t = 0, the tethers ring between slack and taut. With 8 elements a node
    // weighs 8e-6 kg on a 240 N/m element: omega dt ~ 4 at the paper's dt, and Gauss-Legendre
    // (no numerical damping) stepping across the kink of the tension law pumped energy into
    // those modes until the tethers wrapped (10^7 times the energy by 5 s). The integrator
    // resolves such transitions in time; the closed system's energy must stay put.
    let mut c = closed(case("A"));
    c.tether.initial_elements = 8;
    c.tether.prestretch = false;
    c.tether.remote_unit_mass_kg = 1.0;
    let mut sim = Simulation::new(&c);
    let e0 = sim.observe().energy;
    let mut worst = 0.0f64;
    let mut slack_seen = false;
    for _ in 0..10_000 {
        sim.step().expect("step converges");
        let o = sim.observe();
        worst = worst.max((o.energy - e0).abs() / e0);
        slack_seen |= o.tethers.iter().any(|t| t.tension_hub == 0.0);
    }
    assert!(slack_seen, "the test needs slack");
    assert!(sim.run.outcome.substeps > 0, "no transition was resolved");
    assert!(worst <= 1e-6, "energy error {worst:e}");
}

#[test]
fn the_cost_rule_rides_through_slack_switches_and_keeps_the_energy() {
    // The same ringing mesh, Newton refreshing by cost (the fixed step's default)
    // and by contraction (the adaptive step's): the reused factors, made in one slack
    // pattern, contract slowly in the next; the cost rule rides through most of these
    // switches instead of refactorising at each, and the closed system's energy stays put.
    let run = |by_cost: bool| {
        let mut c = closed(case("A"));
        c.tether.initial_elements = 8;
        c.tether.prestretch = false;
        c.tether.remote_unit_mass_kg = 1.0;
        c.integrator.refresh = Some(if by_cost { "cost" } else { "contraction" }.into());
        let mut sim = Simulation::new(&c);
        let e0 = sim.observe().energy;
        let mut worst = 0.0f64;
        // 6 s: the switches come once the radial bounce has built up (by 2 s the two rules
        // have refactorised 30 and 21 times, by 6 s 197 and 372).
        for _ in 0..12_000 {
            sim.step().expect("step converges");
            worst = worst.max((sim.observe().energy - e0).abs() / e0);
        }
        (sim.integrator.factorizations(), worst)
    };
    let (f_cost, e_cost) = run(true);
    let (f_contraction, _) = run(false);
    assert!(
        3 * f_cost < 2 * f_contraction,
        "{f_cost} factorisations by cost, {f_contraction} by contraction"
    );
    assert!(e_cost <= 1e-6, "energy error {e_cost:e}");
}

/// Damping power `sum_e ell_e T_d,e deps_e/dt` (W) of the state `z`.
fn damping_power(sim: &Simulation) -> f64 {
    use esail::tether::element::{self, Dofs, Geometry};
    let (m, z) = (&sim.model, &sim.z);
    let mut p = 0.0;
    for (j, t) in m.tethers.iter().enumerate() {
        for e in 0..t.elements() {
            let a = m.node(j, e);
            let q = Dofs::from_fn(|i, _| if i < 4 { z[a + i] } else { z[a + 4 + i] });
            let v = Dofs::from_fn(|i, _| if i < 4 { z[a + 4 + i] } else { z[a + 8 + i] });
            let g = Geometry::new(&q);
            p +=
                g.ell * element::viscous_tension(&t.section, &g, &v) * element::strain_rate(&g, &v);
        }
    }
    p
}

#[test]
fn damped_energy_loss_is_the_dissipated_work() {
    // A closed, spinning, pre-stretched sail whose remote units are kicked radially: the
    // axial vibration (omega ~ 4.5 rad/s on the tip mass) is damped at about 10 % of its
    // critical damping. E(t) + int sum ell c (deps/dt)^2 dt = E(0), the integral by the
    // trapezoidal rule on step ends (error ~ (omega dt)^2 / 12 ~ 2e-6). One element per
    // tether: an inner node's overdamped mode (time constant ~ 3 us) would need the stage
    // values, not step ends, for the quadrature. Measured: agreement to 2.5e-7.
    let mut c = closed(case("A"));
    c.tether.initial_elements = 1;
    c.tether.axial_damping = 13.0;
    c.integrator.dt_s = 1e-3;
    c.integrator.tolerance = 1e-14;
    let mut sim = Simulation::new(&c);
    for j in 0..sim.model.tethers.len() {
        let tip = sim.model.node(j, sim.model.tethers[j].elements());
        let drum = sim.model.node(j, 0);
        let x = |b: usize| nalgebra::Vector3::new(sim.z[b], sim.z[b + 1], sim.z[b + 2]);
        let r = (x(tip) - x(drum)).normalize();
        for i in 0..3 {
            sim.z[tip + 4 + i] += 5e-5 * r[i];
        }
    }
    let e0 = sim.observe().energy;
    let (mut dissipated, mut p0) = (0.0, damping_power(&sim));
    let mut always_taut = true;
    for _ in 0..3000 {
        let h = sim.t;
        sim.step().expect("step converges");
        let p1 = damping_power(&sim);
        dissipated += 0.5 * (p0 + p1) * (sim.t - h);
        p0 = p1;
        always_taut &= sim.observe().tethers.iter().all(|t| t.tension_hub > 0.0);
    }
    let loss = e0 - sim.observe().energy;
    eprintln!("energy loss {loss:e} J, dissipated {dissipated:e} J");
    assert!(
        always_taut,
        "the test assumes no slack (no clamping of T_d)"
    );
    assert!(dissipated > 1e-9, "nothing dissipated: {dissipated:e}");
    assert!(
        (loss - dissipated).abs() <= 2e-5 * dissipated,
        "energy loss {loss:e} J vs dissipated work {dissipated:e} J"
    );
}

#[test]
fn close_to_the_sun_a_closed_sail_conserves_the_jacobi_integral_not_its_energy() {
    // At 0.003 AU (n = 1.2e-3 rad/s) the tidal energy of the spinning tethers is about 1 % of
    // the total. Two tethers make the sail's inertia anisotropic in the spin plane, so the
    // tides torque it, and the potential, turning with the reference orbit, does work:
    // dE/dt = n dL_n/dt. Closed otherwise: no deployment, no thrust, M_c = 0 (the
    // gravity-gradient torque on the hub acts).
    let mut c = closed(case("A"));
    c.orbit.gravity = true;
    c.orbit.radius_au = 0.003;
    c.tether.count = 2;
    c.tether.anchors_m = vec![[2.0, 0.0, 0.0], [-2.0, 0.0, 0.0]];
    c.tether.initial_alpha_deg = Some(vec![3.0, -2.0]);
    c.tether.initial_beta_deg = Some(vec![1.0, 0.0]);
    c.integrator.dt_s = 1e-2;
    c.integrator.tolerance = 1e-14;
    let mut sim = Simulation::new(&c);
    let o0 = sim.observe();
    let (e0, j0) = (o0.energy, o0.jacobi);
    let (mut de, mut dj) = (0.0f64, 0.0f64);
    for _ in 0..8_000 {
        sim.step().expect("step converges");
        let o = sim.observe();
        de = de.max((o.energy - e0).abs() / e0.abs());
        dj = dj.max((o.jacobi - j0).abs() / e0.abs());
    }
    eprintln!("E {e0:e} J {j0:e}: max |dE|/E {de:e}, max |dJ|/E {dj:e}");
    // The energy moves (the tides do work) by far more than the Jacobi integral's error.
    assert!(de >= 1e-5, "the test sees no tidal work: {de:e}");
    // Measured: dE/E 1.5e-4, Jacobi 6e-14 (round-off).
    assert!(dj <= 1e-10, "Jacobi integral drift {dj:e}");
}

#[test]
fn hub_and_remote_unit_columns_carry_the_momentum_and_integrate_to_the_position() {
    // A libration of tether 1 alone pushes the free hub about. The new timeseries columns
    // (hub and remote-unit velocities, hub position) must be the state: hub plus remote
    // units hold the system's momentum up to the tethers' own (6e-5 kg each against 1.5 kg),
    // and the hub's position is the time integral of its velocity.
    let mut c = closed(case("A"));
    c.tether.initial_alpha_deg = Some(vec![20.0, 0.0, 0.0, 0.0]);
    c.integrator.dt_s = 2e-3;
    let names: Vec<String> = esail::columns::timeseries(4, false, false)
        .split(',')
        .map(str::to_string)
        .collect();
    let column = |line: &str, name: &str| -> f64 {
        let i = names.iter().position(|n| n == name).expect(name);
        line.split(',').nth(i).unwrap().parse().unwrap()
    };
    let win = esail::sim::Window::default();
    let mut sim = Simulation::new(&c);
    let (m_hub, m_ru) = (c.hub.mass_kg, c.tether.remote_unit_mass_kg);
    let (mut x_integrated, mut v_prev) = (nalgebra::Vector3::zeros(), nalgebra::Vector3::zeros());
    let mut x0 = None;
    let (mut worst_p, mut worst_x, mut p_scale) = (0.0f64, 0.0f64, 0.0f64);
    for step in 0..=500 {
        if step > 0 {
            sim.step().expect("step converges");
        }
        let o = sim.observe();
        let line = esail::output::timeseries::line(&o, &win);
        assert_eq!(line.split(',').count(), names.len());
        let vec3 = |f: &dyn Fn(&str) -> String| {
            nalgebra::Vector3::new(
                column(&line, &f("x")),
                column(&line, &f("y")),
                column(&line, &f("z")),
            )
        };
        let v_hub = vec3(&|a| format!("hub_v{a}_mps"));
        let x = vec3(&|a| format!("hub_{a}_m"));
        let ru = |j: usize| vec3(&|a| format!("ru_v{a}_mps_{j}")) * m_ru;
        let p_parts = v_hub * m_hub + (1..=4).map(ru).sum::<nalgebra::Vector3<f64>>();
        p_scale = p_scale.max(ru(1).norm());
        worst_p = worst_p.max((p_parts - o.momentum).norm());
        if step > 0 {
            x_integrated += (v_prev + v_hub) * (0.5 * c.integrator.dt_s);
        }
        v_prev = v_hub;
        let x0 = *x0.get_or_insert(x);
        worst_x = worst_x.max((x - x0 - x_integrated).norm());
    }
    eprintln!("momentum gap {worst_p:e} of {p_scale:e}; position gap {worst_x:e} m");
    assert!(p_scale > 1e-3, "tether 1's remote unit did not move");
    assert!(worst_p <= 1e-4 * p_scale, "momentum gap {worst_p:e}");
    // Trapezoid over 1 s of a ~1e-4 m hub motion at dt 2e-3.
    assert!(worst_x <= 1e-9, "position gap {worst_x:e} m");
}

#[test]
fn switches_the_halvings_cannot_resolve_are_counted() {
    // The ringing mesh of `slack_fine_mesh_keeps_its_energy` at 40 times its step: `omega dt`
    // of about 160, beyond the 2^6 that the deepest halving resolves. Those steps are taken,
    // not refused, and counted, so that the summary says the run did not resolve them.
    let run = |dt: f64, steps: usize| {
        let mut c = closed(case("A"));
        c.tether.initial_elements = 8;
        c.tether.prestretch = false;
        c.tether.remote_unit_mass_kg = 1.0;
        c.integrator.dt_s = dt;
        let mut sim = Simulation::new(&c);
        for _ in 0..steps {
            sim.step().expect("step converges");
        }
        sim.run.outcome
    };
    let resolved = run(5e-4, 4_000);
    assert!(resolved.substeps > 0, "no switch was halved");
    assert_eq!(resolved.unresolved_switches, 0);
    let coarse = run(2e-2, 100);
    assert!(coarse.unresolved_switches > 0, "{coarse:?}");
}

/// 4 x 64 unstretched elements of case A at step `dt`, refreshing by cost.
fn unstretched_64(dt: f64) -> Simulation {
    let mut c = case("A");
    c.tether.initial_elements = 64;
    c.tether.prestretch = false;
    c.integrator.refresh = Some("cost".into());
    c.integrator.dt_s = dt;
    Simulation::new(&c)
}

/// The two runs' states differ by at most `rel` of `fine`'s largest state.
fn assert_states_within(burst: &Simulation, fine: &Simulation, rel: f64) {
    let scale = fine.z.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = burst
        .z
        .iter()
        .zip(&fine.z)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        worst <= rel * scale,
        "states differ by {worst:e} (scale {scale})"
    );
}

#[test]
fn a_dense_burst_takes_the_steps_of_the_level_that_resolves_it() {
    // 4 x 64 unstretched elements at dt = 1e-3: `omega dt` about 63, and the first step
    // tautens most of the elements at once. Both halves still carry more switching elements
    // than the 32 parts of dt / 64 (the level with `omega h <= 1`), so each goes straight to
    // those parts instead of redoing every level in between (2 + 2 x 32 sub-steps, not the
    // complete tree's 126), and the result is that of 64 plain steps of dt / 64.
    let dt = 1e-3;
    let mut burst = unstretched_64(dt);
    burst.step().expect("step converges");
    assert_eq!(burst.run.outcome.substeps, 2 + 2 * 32);
    assert_eq!(burst.run.outcome.unresolved_switches, 0);
    let mut fine = unstretched_64(dt / 64.0);
    for _ in 0..64 {
        fine.step().expect("step converges");
    }
    assert_eq!(fine.run.outcome.substeps, 0);
    assert_eq!(burst.t.to_bits(), fine.t.to_bits());
    // The same steps, by other Newton paths: equal to within what Newton's tolerance leaves
    // (a mean residual of 1e-10 over 4,000 stage equations, on axial modes at `omega h` near 1
    // that pass it on; measured 4e-7 of the largest state). A part of another size or at
    // another time would move the nodes by their speed times the difference (10 m/s x 1e-5 s).
    assert_states_within(&burst, &fine, 2e-6);
}

#[test]
fn a_burst_keeps_the_level_that_resolved_it_until_it_is_over() {
    // The mesh of `a_dense_burst_takes_the_steps_of_the_level_that_resolves_it`: the first
    // step goes down to dt / 64 (66 sub-steps). The steps after it, still inside the burst of
    // switches, start at that level at once (64 parts each, no attempt at the whole step or
    // at a halving first), until a step whose parts saw no switch ends the burst; from then
    // on whole steps again. Its steps are those of dt / 64 all along: the state after the
    // burst equals that of plain steps of dt / 64 to Newton's tolerance.
    let dt = 1e-3;
    let mut burst = unstretched_64(dt);
    let mut added = Vec::new();
    for _ in 0..12 {
        let before = burst.run.outcome.substeps;
        burst.step().expect("step converges");
        added.push(burst.run.outcome.substeps - before);
    }
    assert_eq!(added[0], 2 + 2 * 32);
    let in_burst = added[1..].iter().take_while(|&&a| a == 64).count();
    assert!(
        in_burst >= 1,
        "the burst ended with its first step: {added:?}"
    );
    assert!(
        added[1 + in_burst..].iter().all(|&a| a == 0),
        "after the burst, whole steps: {added:?}"
    );
    assert_eq!(burst.run.outcome.unresolved_switches, 0);
    let mut fine = unstretched_64(dt / 64.0);
    for _ in 0..64 * 12 {
        fine.step().expect("step converges");
    }
    assert_eq!(fine.run.outcome.substeps, 0);
    // As in the test above: Newton's tolerance on modes at `omega h` near 1, now over 12
    // steps (measured 5e-7 of the largest state).
    assert_states_within(&burst, &fine, 5e-6);
}
