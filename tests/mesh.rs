//! Bounded meshes (`deployment.max_elements`): a merge of two adjacent elements keeps the mass,
//! the linear momentum and the angular momentum about the centre of mass to round-off, and a
//! deployment bounded to three elements never exceeds them.

mod common;

use common::{Lcg, case};
use esail::observe::Observation;
use esail::sim::{Simulation, Sink, Status, Window};
use esail::system::Model;

fn tether_mass(model: &Model, z: &[f64], j: usize) -> f64 {
    let t = &model.tethers[j];
    let p = |i: usize| z[model.node(j, i) + 3];
    (0..t.elements())
        .map(|e| t.section.mu * (p(e + 1) - p(e)))
        .sum::<f64>()
        + t.tip_mass
}

#[test]
fn a_merge_keeps_mass_momentum_and_angular_momentum() {
    let mut c = case("C");
    c.tether.initial_elements = 5;
    c.tether.initial_alpha_deg = Some(vec![10.0, -4.0, 2.0, 6.0]);
    c.tether.initial_beta_deg = Some(vec![3.0, 0.0, -2.0, 1.0]);
    c.integrator.dt_s = 5e-3;
    let mut sim = Simulation::new(&c);
    for _ in 0..20 {
        sim.step().unwrap();
    }
    // Bend the tethers and shake their normal nodes, so that no momentum component is
    // trivially kept (a straight tether moving rigidly would keep them without a correction).
    let mut rng = Lcg(7);
    for j in 0..4 {
        for i in 1..sim.model.tethers[j].nodes() {
            let b = sim.model.node(j, i);
            for c in 0..3 {
                sim.z[b + c] += 0.05 * rng.next();
                sim.z[b + 4 + c] += 0.02 * rng.next();
            }
        }
    }
    for (j, k) in [(0, 2), (1, 3), (2, 4), (3, 3)] {
        let before = sim.observe();
        let mass = tether_mass(&sim.model, &sim.z, j);
        // The same node removed without the velocity correction: what the correction fixes.
        let mut naive = sim.model.clone();
        naive.tethers[j].p_ref.remove(k);
        naive.relayout();
        let at = sim.model.node(j, k);
        let mut zn = sim.z.clone();
        zn.drain(at..at + 8);
        let uncorrected = esail::observe::observe(&naive, sim.t, &zn, &[]);

        let de = sim.apply_merge(j, k);
        let after = sim.observe();
        assert_eq!(sim.model.tethers[j].elements(), 4);
        // Mass: the same material interval, summed from other element lengths (round-off).
        let m1 = tether_mass(&sim.model, &sim.z, j);
        assert!((m1 - mass).abs() <= 1e-14 * mass, "mass {mass} -> {m1}");
        // Momentum scale: the angular momentum over the tether's reach (the sail's total
        // momentum is near zero by symmetry).
        let reach = c.tether.initial_length_m + 1.0;
        let l_scale = before.angular_momentum.norm();
        let p_scale = l_scale / reach;
        let dp = (after.momentum - before.momentum).norm();
        let dl = (after.angular_momentum - before.angular_momentum).norm();
        eprintln!("tether {j}: dP {dp:e} / {p_scale:e}, dL {dl:e} / {l_scale:e}, dE {de:e} J");
        assert!(
            dp <= 1e-12 * p_scale,
            "tether {j}: dP {dp:e} (scale {p_scale:e})"
        );
        assert!(
            dl <= 1e-12 * l_scale,
            "tether {j}: dL {dl:e} (scale {l_scale:e})"
        );
        let dl_naive = (uncorrected.angular_momentum - before.angular_momentum).norm();
        let dp_naive = (uncorrected.momentum - before.momentum).norm();
        assert!(
            dl_naive > 1e3 * dl.max(1e-14 * l_scale) && dp_naive > 1e3 * dp.max(1e-14 * p_scale),
            "the merge without correction already kept the momenta: dP {dp_naive:e} dL {dl_naive:e}"
        );
        assert!(
            (de - (after.energy - before.energy)).abs() <= 1e-9 * before.energy,
            "reported energy change {de} J"
        );
    }
    assert_eq!(sim.run.outcome.merges, 4);
    // The integrator carries on from the merged state.
    for _ in 0..20 {
        sim.step().unwrap();
    }
}

/// Records the largest element count of any tether after every step.
#[derive(Default)]
struct MostElements {
    most: usize,
}

impl Sink for MostElements {
    fn row(&mut self, _m: &Model, _o: &Observation, _w: &Window) -> anyhow::Result<()> {
        Ok(())
    }
    fn after_step(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        let n = sim
            .model
            .tethers
            .iter()
            .map(|t| t.elements())
            .max()
            .unwrap();
        self.most = self.most.max(n);
        Ok(())
    }
}

#[test]
fn a_deployment_bounded_to_three_elements_keeps_three() {
    let mut c = case("C");
    // A 10 m drum element split every 1 m: a split every step for the first steps.
    c.deployment.element_length_m = 1.0;
    c.deployment.max_elements = Some(3);
    c.integrator.dt_s = 2e-3;
    c.integrator.t_end_s = 0.2;
    let mut sim = Simulation::new(&c);
    let mut sink = MostElements::default();
    let o = sim.run(&mut sink).unwrap();
    assert_eq!(o.status, Status::Completed, "{}", o.message);
    assert_eq!(sink.most, 3);
    assert!(o.splits >= 4 * 6, "{} splits", o.splits);
    assert!(o.merges >= 4 * 4, "{} merges", o.merges);
    assert_eq!(
        o.splits - o.merges,
        4 * 2,
        "every tether grew from 1 to 3 elements"
    );
    assert!(o.merge_energy.is_finite());
    let obs = sim.observe();
    for (j, t) in obs.tethers.iter().enumerate() {
        assert_eq!(t.elements, 3);
        let length = c.tether.initial_length_m + c.deployment.speed_mps * sim.t;
        assert!((t.length - length).abs() <= 1e-11 * length, "tether {j}");
        let b = sim.model.node(j, 0);
        assert!(sim.z[b + 11] - sim.z[b + 3] < sim.model.tethers[j].max_length);
    }
}

#[test]
fn max_elements_zero_or_below_the_initial_mesh_exits_2_naming_it() {
    let dir = std::env::temp_dir().join(format!("esail-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (set, why) in [
        ("deployment.max_elements=0", ">= 1"),
        ("deployment.max_elements=2", "tether.initial_elements"),
    ] {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_esail"))
            .args([
                "run",
                "--case",
                "A",
                "--set",
                "tether.initial_elements=3",
                "--set",
                set,
                "--out",
                "o",
            ])
            .current_dir(&dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        assert!(err.contains("deployment.max_elements"), "{set}: {err}");
        assert!(err.contains(why), "{set}: {err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
