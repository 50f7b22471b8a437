//! The structured linear solver (per-tether block LU, Schur complement on the hub) against
//! the general sparse LU: the same Newton matrix solved two ways must give the same steps,
//! through element splits and a jam, with the factors applied in double or single precision.

mod common;

use common::case;
use esail::case::Jam;
use esail::sim::Simulation;

/// Case E deploying with 4 m elements (`elements`: that many elements from the start
/// instead, which makes a system large enough for the structured solver to take the
/// material coordinates out of its blocks).
fn sim(solver: &str, precision: &str, elements: Option<usize>) -> Simulation {
    let mut c = case("E");
    c.deployment.element_length_m = 4.0;
    if let Some(n) = elements {
        c.tether.initial_elements = n;
    }
    c.integrator.dt_s = 1e-3;
    c.integrator.tolerance = 1e-12;
    // Refreshes by contraction, a per-step threshold: the cost rule's rent carries each
    // step's iterations into the next refreshes, so a round-off difference in one step's
    // count moves the later ones too, and the counts could not be compared step by step.
    c.integrator.refresh = Some("contraction".into());
    c.integrator.linear_solver = Some(solver.into());
    c.integrator.factor_precision = Some(precision.into());
    c.jams = vec![Jam {
        tether: 2,
        time_s: 1.0,
        thrust_off: Some(true),
        release_s: None,
    }];
    Simulation::new(&c)
}

/// Runs both solvers side by side (the structured one's factors in `precision`): the largest
/// relative differences of positions, velocities and hub states over `steps` steps.
fn compare(precision: &str, elements: Option<usize>, steps: usize) -> [f64; 3] {
    let (mut a, mut b) = (
        sim("structured", precision, elements),
        sim("sparse", precision, elements),
    );
    let mut splits = 0;
    let mut worst = [0.0f64; 3];
    for step in 0..steps {
        let ia = a.step().unwrap();
        let ib = b.step().unwrap();
        // On the 16-element mesh a step's last residual can lie at the tolerance itself,
        // where round-off decides between one iteration and two (so for either layout of
        // the structured solver): there the states are compared, not the iterations.
        if elements.is_none() {
            assert_eq!(ia, ib, "Newton iterations of step {step}");
        }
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
        splits >= 4 || elements.is_some(),
        "the deployment should split elements ({splits})"
    );
    assert!(
        a.model.tethers[1].drum.jammed(),
        "tether 2 should have jammed"
    );
    assert_eq!(a.integrator.factors_in_single(), precision == "single");
    // Every tether passed its single-precision check (the failing ones are tested in
    // `integrate::structured`).
    assert_eq!(a.integrator.single_rejected(), 0);
    worst
}

#[test]
fn structured_and_sparse_solvers_take_the_same_steps() {
    let worst = compare("double", None, 2500);
    // Measured: positions 6.9e-12, velocities 1.1e-9, hub 1.4e-14 after 2500 steps. The
    // velocities of the light interior nodes (3e-5 kg) are what the conditioning of the stage
    // system lets round-off move: two solvers differ there by ~1e-9 of the tip speed even
    // with Newton converged to 1e-14 (tried), so that is no sign of an inaccurate solve (the
    // backward error of each solve is tested in `integrate::gauss_legendre`).
    assert_within(worst, 2e-11);
}

/// With the structured solver's factors rounded to single precision: a different simplified
/// Newton matrix, the same stage equations solved to the same tolerance, so the same steps
/// (measured: positions 1.8e-11, velocities 5.4e-9, hub 1.6e-13; the positions' bound leaves
/// room for another compiler's rounding).
#[test]
fn single_precision_factors_take_the_same_steps() {
    assert_within(compare("single", None, 2500), 5e-11);
}

/// The same on 4 x 16 elements, where the structured solver takes the material coordinates
/// and their multipliers out of its blocks (solved first and last), through the jam. Some
/// steps end with their residual at the tolerance, where round-off decides between one
/// Newton iteration and two, so the states differ at the tolerance's level, not round-off's.
/// Measured: positions 8.7e-11, velocities 1.6e-6, hub 2.4e-12; the structured solver with
/// the coordinates kept in its blocks gives 3.9e-11, 7.6e-7 and 1.1e-12 on the same run.
#[test]
fn the_material_coordinates_solved_apart_take_the_same_steps() {
    let worst = compare("double", Some(16), 1200);
    eprintln!("worst relative differences (positions, velocities, hub): {worst:?}");
    assert!(worst[0] <= 5e-10, "positions: {:e}", worst[0]);
    assert!(worst[1] <= 1e-5, "velocities: {:e}", worst[1]);
    assert!(worst[2] <= 1e-11, "hub: {:e}", worst[2]);
}

/// The largest differences of [`compare`] within `positions`, 1e-8 for the velocities and
/// 1e-12 for the hub.
fn assert_within(worst: [f64; 3], positions: f64) {
    eprintln!("worst relative differences (positions, velocities, hub): {worst:?}");
    assert!(worst[0] <= positions, "positions: {:e}", worst[0]);
    assert!(worst[1] <= 1e-8, "velocities: {:e}", worst[1]);
    assert!(worst[2] <= 1e-12, "hub: {:e}", worst[2]);
}

/// Each of `bad` for `key` is rejected naming it; each of `good` is accepted.
fn check_key(key: &str, bad: &[&str], good: &[&str]) {
    let with = |v: &str| esail::case::apply_sets(case("A"), &[format!("{key}={v}")]);
    for v in bad {
        let err = with(v)
            .and_then(|c| esail::case::validate(&c).map(|_| c))
            .expect_err(v);
        assert!(err.to_string().contains(key), "{v}: {err}");
    }
    for v in good {
        esail::case::validate(&with(v).unwrap()).unwrap();
    }
}

#[test]
fn an_unknown_linear_solver_is_rejected_naming_the_key() {
    check_key(
        "integrator.linear_solver",
        &["\"dense\"", "3"],
        &["\"sparse\""],
    );
}

#[test]
fn an_unknown_factor_precision_is_rejected_naming_the_key() {
    check_key(
        "integrator.factor_precision",
        &["\"half\"", "32"],
        &["\"auto\"", "\"double\"", "\"single\""],
    );
}

/// `"auto"` keeps the sparse LU up to 2,048 Newton unknowns at a fixed step (every paper
/// case: its per-step solve is the faster one), and takes the structured LU, whose
/// factorisation is cheaper, from 512 where the Newton matrix is refactorised often: with
/// adaptive steps (from 256) and on unstretched, undamped elements whose slack/taut switches
/// the step does not resolve.
#[test]
fn auto_takes_the_structured_lu_where_the_newton_matrix_is_refactorised_often() {
    let first_step = |edit: &dyn Fn(&mut esail::case::Case)| {
        let mut c = case("A");
        c.tether.initial_elements = 16; // 4 x 16: about 1,270 unknowns
        edit(&mut c);
        let mut sim = Simulation::new(&c);
        sim.step().unwrap();
        sim.integrator.factors_structured().unwrap()
    };
    assert!(!first_step(&|_| {}), "pre-stretched, fixed step");
    assert!(first_step(&|c| c.tether.prestretch = false), "slack-prone");
    assert!(
        !first_step(&|c| {
            c.tether.prestretch = false;
            c.tether.axial_damping = -0.8;
        }),
        "unstretched but damped"
    );
    assert!(
        first_step(&|c| c.integrator.step = "adaptive".into()),
        "adaptive"
    );
}
