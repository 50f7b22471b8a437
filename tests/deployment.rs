//! Deployment (MODEL.md sections 3, 5, 6, 7): the moving drum node pays tether out at exactly
//! `v t`, the hub loses that mass (paper Eq. 18), the drum element splits by the rule, a split
//! moves no material and changes no momentum or energy, and the splitting does not change the
//! answer (C lags and wraps as B past its splits; halving `L_s` changes the libration
//! negligibly).

mod common;

use common::case;
use esail::observe::Observation;
use esail::sim::{Simulation, Sink, Status, Window};
use esail::system::Model;

#[test]
fn deployed_length_hub_mass_and_split_rule() {
    let mut c = case("C");
    c.deployment.element_length_m = 4.0;
    c.integrator.dt_s = 2e-3;
    let mut sim = Simulation::new(&c);
    let mu = sim.model.tethers[0].section.mu;
    let (l0, v) = (c.tether.initial_length_m, c.deployment.speed_mps);
    let mut splits_seen = 0;
    for _ in 0..20_000 {
        sim.step().unwrap();
        let before: usize = sim.model.tethers.iter().map(|t| t.elements()).sum();
        let t = sim.t;
        // The run loop splits between steps; do the same here.
        sim.apply_splits();
        let after: usize = sim.model.tethers.iter().map(|t| t.elements()).sum();
        splits_seen += after - before;
        let o = sim.observe();
        let expect_mass = c.hub.mass_kg - 4.0 * mu * v * t;
        assert!((sim.model.hub_mass(t) - expect_mass).abs() <= 1e-12 * expect_mass);
        for (j, tether) in sim.model.tethers.iter().enumerate() {
            let length = l0 + v * t;
            assert!(
                (o.tethers[j].length - length).abs() <= 1e-11 * length,
                "t {t}: {}",
                o.tethers[j].length
            );
            // Elements split off so far: L_max reached, then every further L_s.
            let (ls, lmax) = (tether.split_length, tether.max_length);
            let n_split = if length >= lmax {
                ((length - lmax) / ls).floor() as usize + 1
            } else {
                0
            };
            // Within one step of a split boundary the count may lag by one.
            let x = (length - lmax) / ls;
            let boundary = (x - x.round()).abs() * ls < v * c.integrator.dt_s * 1.01;
            if !boundary {
                assert_eq!(tether.elements(), n_split + 1, "tether {} at t {t}", j + 1);
            }
            let b = sim.model.node(j, 0);
            let p: Vec<f64> = (0..tether.nodes()).map(|i| sim.z[b + 8 * i + 3]).collect();
            for w in p.windows(2).skip(1) {
                assert!((w[1] - w[0] - ls).abs() < 1e-12 * ls);
            }
            assert!(p[1] - p[0] < lmax);
        }
    }
    assert!(splits_seen >= 12, "only {splits_seen} splits");
}

fn material_point(model: &Model, z: &[f64], j: usize, p: f64) -> nalgebra::Vector3<f64> {
    let n = model.tethers[j].nodes();
    let b = model.node(j, 0);
    for e in 0..n - 1 {
        let (pa, pb) = (z[b + 8 * e + 3], z[b + 8 * e + 11]);
        if p >= pa && p <= pb {
            let xi = (p - pa) / (pb - pa);
            let xa = nalgebra::Vector3::new(z[b + 8 * e], z[b + 8 * e + 1], z[b + 8 * e + 2]);
            let xb = nalgebra::Vector3::new(z[b + 8 * e + 8], z[b + 8 * e + 9], z[b + 8 * e + 10]);
            return xa * (1.0 - xi) + xb * xi;
        }
    }
    panic!("p {p} outside tether {j}");
}

#[test]
fn a_split_moves_no_material_and_changes_no_momentum_or_energy() {
    let mut c = case("C");
    c.tether.initial_alpha_deg = Some(vec![10.0, -4.0, 2.0, 6.0]);
    c.tether.initial_beta_deg = Some(vec![3.0, 0.0, -2.0, 1.0]);
    c.deployment.split = false;
    // Split by hand below, 5 m (to 5.15 m) off the ~12 m drum elements.
    c.deployment.element_length_m = 5.0;
    c.integrator.dt_s = 5e-3;
    let mut sim = Simulation::new(&c);
    for _ in 0..2000 {
        sim.step().unwrap();
    }
    let before = sim.observe();
    let z0 = sim.z.clone();
    let m0 = sim.model.clone();
    for j in 0..4 {
        let st = sim.integrator.last_stages().to_vec();
        let (z, _) = sim.model.split_drum_element(j, &sim.z, &st);
        sim.z = z;
    }
    let after = sim.observe();
    let rel = |a: f64, b: f64, scale: f64| (a - b).abs() / scale;
    let ls = before.momentum.norm().max(1e-30);
    let lsa = before.angular_momentum.norm();
    assert!(
        (after.momentum - before.momentum).norm() <= 1e-12 * ls.max(1e-6),
        "{:e}",
        (after.momentum - before.momentum).norm()
    );
    assert!((after.angular_momentum - before.angular_momentum).norm() <= 1e-12 * lsa);
    assert!(rel(after.energy, before.energy, before.energy) <= 1e-12);
    for j in 0..4 {
        assert_eq!(sim.model.tethers[j].elements(), 2);
        let (p1, pn) = (z0[m0.node(j, 0) + 3], z0[m0.node(j, 1) + 3]);
        for k in 0..=20 {
            let p = p1 + (pn - p1) * k as f64 / 20.0;
            let (a, b) = (
                material_point(&m0, &z0, j, p),
                material_point(&sim.model, &sim.z, j, p),
            );
            assert!(
                (a - b).norm() <= 1e-12 * a.norm(),
                "tether {j} p {p}: moved {:e} m",
                (a - b).norm()
            );
        }
    }
    // And the integrator carries on from the split state.
    for _ in 0..100 {
        sim.step().unwrap();
    }
}

/// Collects libration histories.
#[derive(Default)]
struct Alphas {
    rows: Vec<(f64, Vec<f64>)>,
}

impl Sink for Alphas {
    fn row(&mut self, _m: &Model, o: &Observation, _w: &Window) -> anyhow::Result<()> {
        self.rows.push((
            o.t,
            o.tethers.iter().map(|t| t.alpha.to_degrees()).collect(),
        ));
        Ok(())
    }
}

fn alphas(mut c: esail::case::Case, dt: f64, t_end: f64) -> (Alphas, esail::sim::Outcome) {
    c.integrator.dt_s = dt;
    c.integrator.t_end_s = t_end;
    c.output.interval_s = 1.0;
    let mut sink = Alphas::default();
    let out = Simulation::new(&c).run(&mut sink).unwrap();
    (sink, out)
}

/// Case C splits its drum elements (first at 115 s, L_max = 33 m) where case B keeps one
/// straight element per tether; both run on to the wrap. Every bit of the tether moves out at
/// the reel speed, as the remote unit does, so per unit mass the Coriolis load that makes
/// them lag is the same all along: the tether lags as a straight line, and the shape that C's
/// elements resolve departs from B's line only at second order in the tether's mass fraction
/// `mu L / m` (6.2e-6 kg/m x 56 m / 1.5 kg = 2.3e-4 at the wrap). So past the splits alpha
/// agrees to `(mu L / m)^2` = 5e-8 of itself, and the wrap time to as much of 231 s. A split
/// that disturbs the velocity field (as the nodal split does, by a first-order error) breaks
/// both.
#[test]
fn past_its_splits_c_lags_and_wraps_as_b_to_the_square_of_the_tether_mass_fraction() {
    let (b, out_b) = alphas(case("B"), 5e-3, 300.0);
    let (c, out_c) = alphas(case("C"), 5e-3, 300.0);
    assert_eq!(out_b.splits, 0);
    assert!(out_c.splits >= 8, "C split {} times", out_c.splits);
    let mu = 1440.0 * std::f64::consts::PI * 7.38e-5f64.powi(2) / 4.0;
    let fraction = mu * 56.3 / 1.5;
    let tol = fraction * fraction;
    let mut compared = 0;
    for (rb, rc) in b.rows.iter().zip(&c.rows).filter(|(r, _)| r.0 > 115.0) {
        for (ab, ac) in rb.1.iter().zip(&rc.1) {
            assert!(
                (ab - ac).abs() <= tol * ab.abs(),
                "t {}: {ab} vs {ac}",
                rb.0
            );
            compared += 1;
        }
    }
    assert!(
        compared >= 4 * 100,
        "{compared} angles compared past the first split"
    );
    let (wb, wc) = (out_b.wrap.expect("B wraps"), out_c.wrap.expect("C wraps"));
    assert!(
        (wb.time_s - wc.time_s).abs() <= tol * wb.time_s,
        "wraps at {} and {} s",
        wb.time_s,
        wc.time_s
    );
}

#[test]
fn halving_the_split_length_changes_the_libration_negligibly() {
    // The remote unit (1.5 kg) outweighs the deployed tether (6.2e-5 kg/m x 30 m) some 800
    // times, so the tether stays close to straight and its in-plane angle is set by the
    // remote unit: more elements resolve a bow that is tiny. 1e-4 deg is 100 times finer than
    // the paper's Table 4 resolution (0.01 deg).
    let (a, _) = alphas(case("C"), 5e-3, 60.0);
    let mut fine = case("C");
    fine.deployment.element_length_m = 10.0;
    let (b, out) = alphas(fine, 5e-3, 60.0);
    assert!(
        out.splits >= 4,
        "the halved run must have split ({})",
        out.splits
    );
    let worst = a
        .rows
        .iter()
        .zip(&b.rows)
        .flat_map(|(ra, rb)| ra.1.iter().zip(&rb.1).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max);
    assert!(worst <= 1e-4, "alpha differs by {worst} deg");
}

#[test]
fn case_b_wraps_near_the_papers_231_s() {
    let (rows, out) = alphas(case("B"), 5e-3, 750.0);
    assert_eq!(out.status, Status::Wrapped);
    let wrap = out.wrap.expect("wrap");
    assert_eq!(wrap.angle, "alpha");
    // The paper: 231 s. The crossing lies inside the last step, which is the last row.
    assert!(
        (wrap.time_s - 231.0).abs() / 231.0 < 0.02,
        "wrap at {} s",
        wrap.time_s
    );
    assert!(wrap.time_s <= out.t_final && wrap.time_s > out.t_final - 5e-3);
    let last = rows.rows.last().unwrap();
    assert_eq!(last.0, out.t_final);
    assert!(last.1.iter().any(|a| a.abs() > 90.0));
    assert!((wrap.length_m - (10.0 + 0.2 * wrap.time_s)).abs() < 1e-9);
}

/// Each output row's element counts, tether by tether.
#[derive(Default)]
struct Meshes(Vec<Vec<usize>>);

impl Sink for Meshes {
    fn row(&mut self, _m: &Model, o: &Observation, _w: &Window) -> anyhow::Result<()> {
        self.0.push(o.tethers.iter().map(|t| t.elements).collect());
        Ok(())
    }
}

/// A sail of more than four tethers takes the paper's four staggered split lengths in turn:
/// twelve tethers deployed as `deploy-2km` through their first two splits (1,100-2,300 s)
/// split in four groups, tether `j` with tether `j + 4`, while the four groups' splits are
/// apart (at least one row, every 10 s, sees the first group split and the last not yet).
#[test]
fn a_sail_of_more_than_four_tethers_splits_in_the_paper_s_four_groups() {
    let mut c = case("deploy-2km");
    let n = 12;
    c.tether.count = n;
    c.tether.anchors_m = esail::case::rim_anchors(n, c.hub.radius_m);
    c.tether.initial_alpha_deg = Some(vec![0.0; n]);
    c.tether.initial_beta_deg = Some(vec![0.0; n]);
    c.integrator.t_end_s = 2500.0;
    c.output.interval_s = 10.0;
    let mut rows = Meshes::default();
    let out = Simulation::new(&c).run(&mut rows).unwrap();
    assert!(out.splits >= 2 * n as u64, "{} splits", out.splits);
    for (r, m) in rows.0.iter().enumerate() {
        for j in 0..n - 4 {
            assert_eq!(
                m[j],
                m[j + 4],
                "row {r}: tethers {} and {}: {m:?}",
                j + 1,
                j + 5
            );
        }
    }
    assert!(
        rows.0.iter().any(|m| m[0] > m[3]),
        "the groups' splits are staggered"
    );
}
