//! Every fast path against the reference path: the reused factorisation (simplified Newton,
//! with its predictor, refresh policy and unchecked corrections from converged predictors)
//! must give the trajectory of full Newton (a fresh Jacobian and factorisation at every
//! iteration), through element splits.

mod common;

use common::case;
use esail::integrate::newton::JacobianPolicy;
use esail::sim::Simulation;

fn run(policy: JacobianPolicy) -> (Simulation, u64) {
    run_checking(policy, None)
}

/// ... with `unchecked` corrections in a row at most (`None`: the default).
fn run_checking(policy: JacobianPolicy, unchecked: Option<u32>) -> (Simulation, u64) {
    let mut c = case("E");
    c.deployment.element_length_m = 4.0;
    c.integrator.dt_s = 1e-3;
    c.integrator.tolerance = 1e-12;
    c.integrator.unchecked_corrections = unchecked;
    let mut sim = Simulation::new(&c);
    sim.integrator.settings.policy = policy;
    for _ in 0..3000 {
        sim.step().unwrap();
        sim.apply_splits();
    }
    let f = sim.integrator.factorizations();
    (sim, f)
}

#[test]
fn reused_factorisation_follows_full_newton() {
    let (full, f_full) = run(JacobianPolicy::Full);
    let (fast, f_fast) = run(JacobianPolicy::Reuse);
    // Unchecked corrections (the default) are those of checking every one, but where a check
    // would have iterated again, or stepped back and refreshed (the factors then differ from
    // there on): the same trajectory to far below the bounds below.
    let (checked, _) = run_checking(JacobianPolicy::Reuse, Some(0));
    let apart = fast
        .z
        .iter()
        .zip(&checked.z)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(apart <= 1e-12, "unchecked against checked: {apart:e}");
    assert!(
        f_fast * 20 < f_full,
        "the fast path should factorise far less ({f_fast} vs {f_full})"
    );
    assert_eq!(full.model.layout.n_z, fast.model.layout.n_z, "same splits");
    // Both solve the same stage equations to |g|/n <= 1e-12 (a force, N). Positions agree to
    // that level; the velocities of the light interior nodes (3e-5 kg each) carry the force
    // tolerance divided by their mass (~1e-7 m/s after 3000 steps; 1e-6 allowed).
    let m = &full.model;
    let (mut dx, mut dv) = (0.0f64, 0.0f64);
    for (j, t) in m.tethers.iter().enumerate() {
        for i in 0..t.nodes() {
            let b = m.node(j, i);
            for k in 0..4 {
                dx = dx.max((full.z[b + k] - fast.z[b + k]).abs());
                dv = dv.max((full.z[b + 4 + k] - fast.z[b + 4 + k]).abs());
            }
        }
    }
    assert!(dx <= 1e-9, "positions differ by {dx:e} m");
    assert!(dv <= 1e-6, "velocities differ by {dv:e} m/s");
    let (a, b) = (full.observe(), fast.observe());
    for (ta, tb) in a.tethers.iter().zip(&b.tethers) {
        assert!((ta.alpha - tb.alpha).abs() < 1e-9);
        // A tension is EA eps with eps ~ 4e-6: 1e-10 m of position difference on a 4 m element
        // is already 6e-6 of it.
        assert!((ta.tension_hub - tb.tension_hub).abs() <= 1e-4 * ta.tension_hub.max(1e-6));
    }
}

/// The Exudyn peer's pre-stretched sail (4 x 4 elements, 1 kg tips, free hub, no gravity)
/// for `t` s, with Newton refactorising once an iteration leaves more than `contraction`
/// (the contraction rule's default 0.01 if `None`).
fn peer_model(contraction: Option<f64>, t: f64) -> (Simulation, usize) {
    let mut c = case("A");
    c.tether.initial_elements = 4;
    c.tether.remote_unit_mass_kg = 1.0;
    c.spin.control = false;
    c.orbit.gravity = false;
    c.integrator.refresh = Some("contraction".into());
    c.integrator.refresh_contraction = contraction;
    let mut sim = Simulation::new(&c);
    let mut iterations = 0;
    while sim.t < t - 1e-9 {
        iterations += sim.step().unwrap();
    }
    (sim, iterations)
}

#[test]
fn a_tighter_refresh_contraction_trades_factorisations_for_iterations_on_the_same_path() {
    // By ~2.3 s the factors of t = 0, reused since, need a second iteration on some steps
    // (the sail has turned); refreshed once an iteration leaves 1e-4, one suffices.
    let (default, it_default) = peer_model(None, 3.0);
    let (tight, it_tight) = peer_model(Some(1e-4), 3.0);
    let steps = 6000;
    assert!(it_default > steps + steps / 50, "{it_default} iterations");
    assert!(it_tight < steps + steps / 500, "{it_tight} iterations");
    let (f_default, f_tight) = (
        default.integrator.factorizations(),
        tight.integrator.factorizations(),
    );
    assert!(
        f_tight > f_default,
        "{f_tight} vs {f_default} factorisations"
    );
    // The same stage equations solved to |g|/n <= 1e-10 both ways: the two paths part by
    // up to ~1e-10 m a step, which 6000 steps of the turning sail add up to a few 1e-7 m
    // (seen: 6.6e-7 m on 10 m tethers).
    let m = &default.model;
    let mut dx = 0.0f64;
    for (j, t) in m.tethers.iter().enumerate() {
        for i in 0..t.nodes() {
            let b = m.node(j, i);
            for k in 0..4 {
                dx = dx.max((default.z[b + k] - tight.z[b + k]).abs());
            }
        }
    }
    assert!(dx <= 2e-6, "positions differ by {dx:e} m");
}

/// The step's slack watch takes the highest element frequency from each tether's shortest
/// element: it must be the highest of the elements' own frequencies to the bit, through
/// splits (the drum element grows and divides) and with elements of every length.
#[test]
fn the_fastest_axial_frequency_is_the_elements_highest() {
    let brute = |sim: &Simulation| {
        let m = &sim.model;
        let mut w: f64 = 0.0;
        for (j, t) in m.tethers.iter().enumerate() {
            for e in 0..t.elements() {
                let a = m.node(j, e);
                w = w.max(t.section.axial_frequency(sim.z[a + 11] - sim.z[a + 3]));
            }
        }
        w
    };
    let mut c = case("E");
    c.deployment.element_length_m = 3.0;
    c.integrator.dt_s = 2e-3;
    let mut sim = Simulation::new(&c);
    let mut splits = 0;
    for _ in 0..2000 {
        sim.step().unwrap();
        splits += sim.apply_splits();
        let w = sim.model.fastest_axial_frequency(&sim.z);
        assert_eq!(w.to_bits(), brute(&sim).to_bits());
    }
    assert!(splits > 0, "the drum elements should have split");
}

/// A sail of eight like tethers on the structured solver, on `threads` threads: the states
/// every 50 steps, and how many chains it solved with a leader's factors, turned.
fn like_tethers(solver: &str, threads: usize) -> (Vec<Vec<f64>>, usize, f64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut c = esail::case::scaling_case(8, 8).unwrap();
        c.tether.initial_alpha_deg = Some(vec![3.0; 8]);
        c.integrator.linear_solver = Some(solver.into());
        let mut sim = Simulation::new(&c);
        let mut states = Vec::new();
        let mut iterations = 0;
        for step in 1..=400 {
            iterations += sim.step().unwrap();
            if step % 50 == 0 {
                states.push(sim.z.clone());
            }
        }
        (
            states,
            sim.integrator.turned_chains(),
            iterations as f64 / 400.0,
        )
    })
}

#[test]
fn like_tethers_on_their_leaders_turned_factors_follow_the_sparse_lu() {
    // Seven of the eight tethers solve with the first's factors, turned by the azimuth
    // between their anchors: a simplified-Newton matrix as good as their own (the sail is
    // symmetric), so the same iterations a step, the trajectory of the sparse LU to round-off
    // of Newton's tolerance, and the same bits on one and two threads.
    let (sparse, none, it_sparse) = like_tethers("sparse", 1);
    let (turned, followers, it_turned) = like_tethers("structured", 1);
    let (two, _, _) = like_tethers("structured", 2);
    assert_eq!(none, 0);
    assert_eq!(followers, 7, "the tethers were not solved as alike");
    eprintln!("Newton iterations a step: {it_turned} turned, {it_sparse} sparse");
    assert!(
        it_turned <= it_sparse * 1.01,
        "{it_turned} against {it_sparse}"
    );
    let worst = sparse
        .iter()
        .zip(&turned)
        .flat_map(|(a, b)| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs() / x.abs().max(1.0))
        })
        .fold(0.0, f64::max);
    eprintln!("largest state difference from the sparse LU: {worst:e}");
    // Newton's tolerance is 1e-10 a step; measured 4.6e-10 over the 400.
    assert!(worst <= 1e-8, "{worst:e}");
    for (a, b) in turned.iter().zip(&two) {
        assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}
