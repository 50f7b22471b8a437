//! Threads change nothing: the per-tether residuals and the per-tether block factorisations
//! and solves run in parallel, and their contributions to the hub are summed in tether order,
//! so a run is bit-identical for every thread count.

mod common;

use common::case;
use esail::sim::Simulation;

/// Case E on a mesh fine enough for every parallel path (4 x 520 elements: 16,684 states,
/// past the length from which vectors are shared), with short split
/// lengths so that drum elements split within the window (tethers 1 and 2 by step 70), its
/// factors applied in `precision`.
fn run(threads: usize, precision: &str) -> (Vec<f64>, f64, u64) {
    run_refreshing(threads, precision, None, false).0
}

/// [`run`], the factors dropped every `refresh` steps if given, the E-sail force on every
/// element if `wind` (at a voltage that makes it felt); also the Newton matrices assembled in
/// parallel (tether by tether) and all of them.
fn run_refreshing(
    threads: usize,
    precision: &str,
    refresh: Option<usize>,
    wind: bool,
) -> ((Vec<f64>, f64, u64), (u64, u64)) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut c = case("E");
        c.tether.initial_elements = 520;
        c.deployment.element_length_m = 0.0125;
        c.integrator.linear_solver = Some("structured".into());
        c.integrator.factor_precision = Some(precision.into());
        if wind {
            c.esail = Some(esail::case::Esail {
                enabled: true,
                voltage_v: Some(esail::case::Voltage::All(2e6)),
                wind: Some("aberrated".into()),
                ..Default::default()
            });
        }
        let mut sim = Simulation::new(&c);
        let mut splits = 0;
        for step in 0..70 {
            if refresh.is_some_and(|r| step % r == 0) {
                sim.integrator.invalidate();
            }
            sim.step().unwrap();
            splits += sim.apply_splits();
        }
        assert_eq!(sim.integrator.factors_in_single(), precision == "single");
        let assembled = (
            sim.integrator.parallel_assemblies(),
            sim.integrator.factorizations(),
        );
        ((sim.z, sim.t, splits), assembled)
    })
}

fn same_bits(precision: &str) {
    compare(run(1, precision), run(2, precision));
}

fn compare((z1, t1, s1): (Vec<f64>, f64, u64), (z2, t2, s2): (Vec<f64>, f64, u64)) {
    assert!(s1 >= 2, "drum elements should split ({s1} splits)");
    assert_eq!((s1, t1.to_bits()), (s2, t2.to_bits()));
    assert_eq!(z1.len(), z2.len());
    for (i, (a, b)) in z1.iter().zip(&z2).enumerate() {
        assert_eq!(a.to_bits(), b.to_bits(), "state {i}: {a} vs {b}");
    }
}

#[test]
fn one_and_two_threads_give_the_same_bits() {
    same_bits("double");
}

#[test]
fn one_and_two_threads_give_the_same_bits_with_the_e_sail_force() {
    let pushed = |threads| run_refreshing(threads, "double", None, true).0;
    let (one, two) = (pushed(1), pushed(2));
    assert_ne!(run(1, "double").0, one.0, "the force moves the sail");
    compare(one, two);
}

/// The same with the factors applied in single precision (the large sails' default).
#[test]
fn one_and_two_threads_give_the_same_bits_with_single_precision_factors() {
    same_bits("single");
}

/// Refreshed every fourth step: on two threads every Newton matrix (each mesh's first, which
/// is analysed, its second, whose places are recorded, and the later ones, replayed) is
/// assembled tether by tether in parallel, with the bits of the one-thread assembly.
#[test]
fn jacobians_assembled_in_parallel_give_the_same_bits() {
    let (one, (serial, matrices_one)) = run_refreshing(1, "double", Some(4), false);
    let (two, (parallel, matrices)) = run_refreshing(2, "double", Some(4), false);
    assert_eq!(serial, 0);
    assert!(matrices >= 15, "{matrices} matrices");
    assert_eq!((parallel, matrices), (matrices_one, matrices_one));
    compare(one, two);
}

/// A run steps on a worker of the pool (so that its per-tether work is shared by work stealing
/// instead of handed over from outside the pool): the CLI's runs through `on_workers`, the
/// Python package's through `with_threads`, with and without a thread count.
#[test]
fn runs_step_on_a_worker_of_the_pool() {
    assert_eq!(
        rayon::current_thread_index(),
        None,
        "a test starts outside the pool"
    );
    assert!(esail::api::on_workers(rayon::current_thread_index).is_some());
    for threads in [None, Some(1), Some(2)] {
        let index = esail::api::with_threads(threads, rayon::current_thread_index).unwrap();
        assert!(index.is_some(), "threads {threads:?}");
    }
}
