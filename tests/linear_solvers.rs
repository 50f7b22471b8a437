//! The structured linear solver (per-tether block LU, Schur complement on the hub) against
//! the general sparse LU: the same Newton matrix solved two ways must give the same steps,
//! through element splits and a jam, with the factors applied in double or single precision.

mod common;

use common::case;
use esail::case::Jam;
use esail::sim::Simulation;

fn sim(solver: &str, precision: &str) -> Simulation {
    let mut c = case("E");
    c.deployment.element_length_m = 4.0;
    c.integrator.dt_s = 1e-3;
    c.integrator.tolerance = 1e-12;
    c.integrator.linear_solver = Some(solver.into());
    c.integrator.factor_precision = Some(precision.into());
    c.jams = vec![Jam {
        tether: 2,
        time_s: 1.0,
        thrust_off: Some(true),
    }];
    Simulation::new(&c)
}

/// Runs both solvers side by side (the structured one's factors in `precision`): the largest
/// relative differences of positions, velocities and hub states over 2,500 steps.
fn compare(precision: &str) -> [f64; 3] {
    let (mut a, mut b) = (sim("structured", precision), sim("sparse", precision));
    let mut splits = 0;
    let mut worst = [0.0f64; 3];
    for step in 0..2500 {
        let ia = a.step().unwrap();
        let ib = b.step().unwrap();
        assert_eq!(ia, ib, "Newton iterations of step {step}");
        let (sa, sb) = (a.apply_splits(), b.apply_splits());
        assert_eq!(sa, sb, "splits after step {step}");
        splits += sa;
        assert_eq!(a.t, b.t);
        // Positions, material coordinates and velocities, each relative to its largest value
        // in the state (the light interior nodes' velocities are small next to the tips').
        let m = &a.model;
        let mut scale = [0.0f64; 2];
        for j in 0..m.tethers.len() {
            for i in 0..m.tethers[j].nodes() {
                let n = m.node(j, i);
                for k in 0..8 {
                    scale[k / 4] = scale[k / 4].max(a.z[n + k].abs());
                }
            }
        }
        for j in 0..m.tethers.len() {
            for i in 0..m.tethers[j].nodes() {
                let n = m.node(j, i);
                for k in 0..8 {
                    let d = (a.z[n + k] - b.z[n + k]).abs() / scale[k / 4];
                    worst[k / 4] = worst[k / 4].max(d);
                }
            }
        }
        for k in 0..12 {
            let d = (a.z[k] - b.z[k]).abs() / a.z[k].abs().max(1e-3);
            worst[2] = worst[2].max(d);
        }
    }
    assert!(
        splits >= 4,
        "the deployment should split elements ({splits})"
    );
    assert!(
        a.model.tethers[1].drum.speed == 0.0,
        "tether 2 should have jammed"
    );
    assert_eq!(a.integrator.factors_in_single(), precision == "single");
    worst
}

#[test]
fn structured_and_sparse_solvers_take_the_same_steps() {
    let worst = compare("double");
    // Measured: positions 6.9e-12, velocities 1.1e-9, hub 1.4e-14 after 2500 steps. The
    // velocities of the light interior nodes (3e-5 kg) are what the conditioning of the stage
    // system lets round-off move: two solvers differ there by ~1e-9 of the tip speed even
    // with Newton converged to 1e-14 (tried), so that is no sign of an inaccurate solve (the
    // backward error of each solve is tested in `integrate::gauss_legendre`).
    eprintln!("worst relative differences (positions, velocities, hub): {worst:?}");
    assert!(worst[0] <= 2e-11, "positions: {:e}", worst[0]);
    assert!(worst[1] <= 1e-8, "velocities: {:e}", worst[1]);
    assert!(worst[2] <= 1e-12, "hub: {:e}", worst[2]);
}

/// With the structured solver's factors rounded to single precision: a different simplified
/// Newton matrix, the same stage equations solved to the same tolerance, so the same steps
/// (measured: positions 1.8e-11, velocities 5.4e-9, hub 1.6e-13; the positions' bound leaves
/// room for another compiler's rounding).
#[test]
fn single_precision_factors_take_the_same_steps() {
    let worst = compare("single");
    eprintln!("worst relative differences (positions, velocities, hub): {worst:?}");
    assert!(worst[0] <= 5e-11, "positions: {:e}", worst[0]);
    assert!(worst[1] <= 1e-8, "velocities: {:e}", worst[1]);
    assert!(worst[2] <= 1e-12, "hub: {:e}", worst[2]);
}

#[test]
fn an_unknown_linear_solver_is_rejected_naming_the_key() {
    for bad in ["\"dense\"", "3"] {
        let set = vec![format!("integrator.linear_solver={bad}")];
        let err = esail::case::apply_sets(case("A"), &set)
            .and_then(|c| esail::case::validate(&c).map(|_| c))
            .expect_err(bad);
        assert!(
            err.to_string().contains("integrator.linear_solver"),
            "{bad}: {err}"
        );
    }
    let c = esail::case::apply_sets(case("A"), &["integrator.linear_solver=\"sparse\"".into()])
        .unwrap();
    esail::case::validate(&c).unwrap();
}

#[test]
fn an_unknown_factor_precision_is_rejected_naming_the_key() {
    for bad in ["\"half\"", "32"] {
        let set = vec![format!("integrator.factor_precision={bad}")];
        let err = esail::case::apply_sets(case("A"), &set)
            .and_then(|c| esail::case::validate(&c).map(|_| c))
            .expect_err(bad);
        assert!(
            err.to_string().contains("integrator.factor_precision"),
            "{bad}: {err}"
        );
    }
    for good in ["\"auto\"", "\"double\"", "\"single\""] {
        let set = vec![format!("integrator.factor_precision={good}")];
        let c = esail::case::apply_sets(case("A"), &set).unwrap();
        esail::case::validate(&c).unwrap();
    }
}
