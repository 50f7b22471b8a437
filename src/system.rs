//! The assembled system (what is integrated): hub, tethers, constraints and loads, with its
//! DOF map. It implements [`Dae`]: the stage residual `[A(Z) K - f(Z, lambda, t); C_v]` and its
//! exact partial derivatives (dual numbers, block by block).
//!
//! State layout `Z`: hub `(X_s, V_s, theta, omega)` (12), then per tether and node
//! `(x, p, x_dot, p_dot)` (8), nodes numbered from the drum. Multipliers per tether:
//! `lambda_1` (3, anchor), `lambda_2` (1, drum node), `lambda_3` (1 per normal node).
//! The paper's sign convention: `M a + C_q^T lambda = F`.

use crate::constraint;
use crate::control::{Controller, DesiredMemo};
use crate::force::esail::{self, SolarWind};
use crate::force::gravity::Orbit;
use crate::frame::Euler;
use crate::hub::{self, Cylinder};
use crate::integrate::adaptive::ErrorGroups;
use crate::integrate::{Coupling, Dae, Group, Like, StageJacobian};
use crate::scalar::{Dual, Real, seed, split};
use crate::tether::Tether;
use crate::tether::cut::Departed;
use crate::tether::element::{self, Dofs};
use crate::tether::merge;
use crate::tether::split::{self, NodeKinematics};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use rayon::prelude::*;

/// Damping ratio from which a slack/taut change needs no resolving in time
/// ([`Model::unresolved_slack_change`]).
pub const DAMPED_ENOUGH: f64 = 0.5;

/// Models with at least this many states evaluate their tethers' residuals in parallel.
const PARALLEL_STATES: usize = 8 * 512;

thread_local! {
    /// The element rows of one residual evaluation on the sequential path.
    static ELEMENT_ROWS: std::cell::RefCell<Vec<[f64; 8]>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Which motion along the tethers the adaptive step's error norm controls
/// (`integrator.error_norm`; [`Model::drop_axial_difference`]).
///
/// The inner nodes' along-tether motion is the elements' axial vibration (`omega = sqrt(2 EA /
/// mu) / ell`, about 350 rad/s for the paper's 20 m elements), excited by every split and
/// undamped at `tether.axial_damping = 0`; no result depends on its phase, and resolving it
/// holds the step near 0.01 s. The remote unit's along-tether motion is its bounce on the
/// tether (1-5 rad/s on the paper's sails): the hub and tip tensions follow it, and so does
/// the deployment control's chord rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AlongTether {
    /// `"remote_units"`: the remote units' along-tether motion in, the inner nodes' out.
    #[default]
    InnerNodesLeftOut,
    /// `"transverse"`: only the motion transverse to the tether, at every node.
    LeftOut,
    /// `"full"`: every node's whole motion.
    Full,
}

impl AlongTether {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "remote_units" => Some(Self::InnerNodesLeftOut),
            "transverse" => Some(Self::LeftOut),
            "full" => Some(Self::Full),
            _ => None,
        }
    }
}

/// Where each tether's states and multipliers sit.
#[derive(Debug, Clone, Default)]
pub struct Layout {
    pub n_z: usize,
    pub n_lam: usize,
    pub z_off: Vec<usize>,
    pub lam_off: Vec<usize>,
    /// Bumped on every mesh change.
    pub id: u64,
}

#[derive(Debug, Clone)]
pub struct Model {
    pub orbit: Orbit,
    pub hub: Cylinder,
    pub control: Controller,
    pub tethers: Vec<Tether>,
    pub layout: Layout,
    desired: DesiredMemo,
    /// The E-sail force on the tethers' elements (`[esail]`); none when off.
    pub wind: Option<SolarWind>,
    /// The outer parts of cut tethers, free bodies outside the integrated state.
    pub departed: Vec<Departed>,
}

fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}

fn add<const M: usize, T: Real>(r: &mut [f64], at: usize, v: &SVector<T, M>) {
    for i in 0..M {
        r[at + i] += v[i].re();
    }
}

impl Model {
    pub fn new(orbit: Orbit, hub: Cylinder, control: Controller, tethers: Vec<Tether>) -> Self {
        let mut m = Self {
            orbit,
            hub,
            control,
            tethers,
            layout: Layout::default(),
            desired: DesiredMemo::default(),
            wind: None,
            departed: Vec::new(),
        };
        m.relayout();
        m
    }

    /// Recompute the DOF map after a mesh change.
    pub fn relayout(&mut self) {
        let mut z = hub::N;
        let mut l = 0;
        let (mut z_off, mut lam_off) = (Vec::new(), Vec::new());
        for t in &self.tethers {
            z_off.push(z);
            lam_off.push(l);
            z += 8 * t.nodes();
            l += 4 + t.elements();
        }
        let id = self.layout.id + 1;
        self.layout = Layout {
            n_z: z,
            n_lam: l,
            z_off,
            lam_off,
            id,
        };
    }

    /// Index in `Z` of node `i` of tether `j`.
    pub fn node(&self, j: usize, i: usize) -> usize {
        self.layout.z_off[j] + 8 * i
    }

    /// Tethers whose drum element has grown to `L_max` (splitting enabled).
    pub fn due_splits(&self, z: &[f64]) -> Vec<usize> {
        (0..self.tethers.len())
            .filter(|&j| {
                let t = &self.tethers[j];
                let b = self.node(j, 0);
                t.split && z[b + 11] - z[b + 3] >= t.max_length
            })
            .collect()
    }

    /// Tethers reeling in whose drum element has shrunk below `L_min` and has a neighbour to
    /// merge into (splitting enabled): [`Self::merge_node`] of node 1 then makes the drum
    /// element span to node 2, the split run backwards.
    pub fn due_drum_merges(&self, t: f64, z: &[f64]) -> Vec<usize> {
        (0..self.tethers.len())
            .filter(|&j| {
                let t_j = &self.tethers[j];
                let b = self.node(j, 0);
                t_j.split
                    && t_j.elements() >= 2
                    && t_j.drum.speed_at(t) < 0.0
                    && z[b + 11] - z[b + 3] < t_j.min_length
            })
            .collect()
    }

    /// Split the drum element of tether `j` (MODEL.md section 7): a material node at
    /// `p_new = p_2 - L_s`, numbered 2. Returns the new state, and `stages` (the integrator's
    /// last stage unknowns `(K_1, K_2, lambda^(1), lambda^(2))`) remapped to the new layout
    /// with the new node's stage velocities and accelerations those of its material point.
    pub fn split_drum_element(
        &mut self,
        j: usize,
        z: &[f64],
        stages: &[f64],
    ) -> (Vec<f64>, Vec<f64>) {
        let (nz, nl) = (self.layout.n_z, self.layout.n_lam);
        let b0 = self.node(j, 0);
        let lo = self.layout.lam_off[j];
        let kin = |s: &[f64], at: usize| NodeKinematics {
            x: v3(&s[at..]),
            p: s[at + 3],
            v: v3(&s[at + 4..]),
            pd: s[at + 7],
        };
        let (a, b) = (kin(z, b0), kin(z, b0 + 8));
        let p_new = b.p - self.tethers[j].split_length;
        debug_assert!(p_new > a.p, "split point outside the drum element");
        let kind = self.tethers[j].split_velocity;
        let node = split::new_node(kind, &a, &b, p_new);
        let mut zn = Vec::with_capacity(nz + 8);
        zn.extend_from_slice(&z[..b0 + 8]);
        zn.extend_from_slice(node.x.as_slice());
        zn.push(node.p);
        zn.extend_from_slice(node.v.as_slice());
        zn.push(0.0);
        zn.extend_from_slice(&z[b0 + 8..]);

        let mut sn = Vec::new();
        if stages.len() == 2 * (nz + nl) {
            for i in 0..2 {
                let k = &stages[i * nz..(i + 1) * nz];
                // Stage rates of the two nodes, on the step-end geometry.
                let rate = |at: usize| NodeKinematics {
                    v: v3(&k[at..]),
                    pd: k[at + 3],
                    ..kin(z, at)
                };
                let (ra, rb) = (rate(b0), rate(b0 + 8));
                let vel = split::new_node(kind, &ra, &rb, p_new).v;
                let acc = split::new_acceleration(
                    kind,
                    &a,
                    &b,
                    (v3(&k[b0 + 4..]), k[b0 + 7]),
                    (v3(&k[b0 + 12..]), k[b0 + 15]),
                    p_new,
                );
                sn.extend_from_slice(&k[..b0 + 8]);
                sn.extend_from_slice(vel.as_slice());
                sn.push(0.0);
                sn.extend_from_slice(acc.as_slice());
                sn.push(0.0);
                sn.extend_from_slice(&k[b0 + 8..]);
            }
            for i in 0..2 {
                let l = &stages[2 * nz + i * nl..2 * nz + (i + 1) * nl];
                sn.extend_from_slice(&l[..lo + 4]);
                sn.push(l[lo + 4]);
                sn.extend_from_slice(&l[lo + 4..]);
            }
        }
        self.tethers[j].p_ref.insert(1, p_new);
        self.relayout();
        (zn, sn)
    }

    /// The node of tether `j` whose removal merges the shortest pair of adjacent elements,
    /// never the drum element (node 1 stays) nor the tip; ties go to the pair farthest from
    /// the drum (the oldest material). `None` with fewer than three elements.
    pub fn merge_candidate(&self, j: usize) -> Option<usize> {
        let p = &self.tethers[j].p_ref;
        let n = p.len();
        (2..n.saturating_sub(1))
            .rev()
            .min_by(|&a, &b| (p[a + 1] - p[a - 1]).total_cmp(&(p[b + 1] - p[b - 1])))
    }

    /// Merge the two elements of tether `j` that share node `k` (an interior normal node; node
    /// 1 merges the drum element into its neighbour) by removing the node, at time `t` (see
    /// [`merge`]). The remaining normal nodes'
    /// velocities are corrected so that the linear momentum and the angular momentum about
    /// the (new) centre of mass are those before the merge. Returns the new state and
    /// `stages` remapped to the new layout (node `k`'s stage values dropped).
    pub fn merge_node(
        &mut self,
        j: usize,
        k: usize,
        t: f64,
        z: &[f64],
        stages: &[f64],
    ) -> (Vec<f64>, Vec<f64>) {
        let (nz, nl) = (self.layout.n_z, self.layout.n_lam);
        assert!(
            k >= 1 && k + 1 < self.tethers[j].nodes(),
            "merge of node {k} of tether {j}: not an interior normal node"
        );
        let before = self.momenta(t, z, &self.centre_of_mass(t, z));
        let at = self.node(j, k);
        let lo = self.layout.lam_off[j];
        let mut zn = Vec::with_capacity(nz - 8);
        zn.extend_from_slice(&z[..at]);
        zn.extend_from_slice(&z[at + 8..]);
        let mut sn = Vec::new();
        if stages.len() == 2 * (nz + nl) {
            for i in 0..2 {
                let s = &stages[i * nz..(i + 1) * nz];
                sn.extend_from_slice(&s[..at]);
                sn.extend_from_slice(&s[at + 8..]);
            }
            for i in 0..2 {
                let l = &stages[2 * nz + i * nl..2 * nz + (i + 1) * nl];
                sn.extend_from_slice(&l[..lo + 3 + k]);
                sn.extend_from_slice(&l[lo + 4 + k..]);
            }
        }
        self.tethers[j].p_ref.remove(k);
        self.relayout();

        let cm = self.centre_of_mass(t, &zn);
        let tether = &self.tethers[j];
        let nn = tether.nodes();
        let x = |i: usize| v3(&zn[self.node(j, i)..]);
        let zero = merge::NodeMoments {
            mass: 0.0,
            lever: Vector3::zeros(),
        };
        let mut nodes = vec![zero; nn];
        for e in 0..nn - 1 {
            let m = tether.section.mu * (zn[self.node(j, e + 1) + 3] - zn[self.node(j, e) + 3]);
            let (a, b) = nodes.split_at_mut(e + 1);
            merge::add_element(&mut a[e], &mut b[0], m, x(e) - cm, x(e + 1) - cm);
        }
        nodes[nn - 1].mass += tether.tip_mass;
        nodes[nn - 1].lever += (x(nn - 1) - cm) * tether.tip_mass;
        let length = (x(nn - 1) - x(0)).norm().max(f64::MIN_POSITIVE);
        // Node 0 is held by the anchor constraint: only the normal nodes are corrected. A
        // second pass removes what round-off left of the first (iterative refinement).
        for _ in 0..2 {
            let after = self.momenta(t, &zn, &self.centre_of_mass(t, &zn));
            let delta = merge::momentum_correction(
                &nodes[1..],
                before.0 - after.0,
                before.1 - after.1,
                length,
            );
            for (i, d) in delta.iter().enumerate() {
                let b = self.node(j, i + 1) + 4;
                for c in 0..3 {
                    zn[b + c] += d[c];
                }
            }
        }
        (zn, sn)
    }

    /// Break tether `j` at material coordinate `p_cut` at time `t` (state `z`): a material
    /// node is inserted there (none where a normal node lies within 1e-12 of the element's
    /// length of it: that node is the cut), the nodes
    /// beyond it and the remote unit leave as a [`Departed`] body, and the tether keeps the
    /// nodes up to it with a free end (no tip mass, no thrust). Returns the new state; the
    /// system's mass, momentum and angular momentum about any point are unchanged to
    /// round-off. The integrator's history no longer fits the layout: the caller restarts it.
    pub fn cut(&mut self, j: usize, p_cut: f64, t: f64, z: &[f64]) -> Vec<f64> {
        let at = self.node(j, 0);
        let n = self.tethers[j].nodes();
        let p = |i: usize| z[at + 8 * i + 3];
        // The element holding the cut: p(e) < p_cut <= p(e + 1).
        let e = (0..n - 1).find(|&e| p_cut <= p(e + 1)).unwrap_or(n - 2);
        let ell = p(e + 1) - p(e);
        let tol = 1e-12 * ell;
        let mut zn;
        let k = if p(e + 1) - p_cut <= tol {
            zn = z.to_vec();
            e + 1
        } else if e > 0 && p_cut - p(e) <= tol {
            zn = z.to_vec();
            e
        } else {
            let kin = |b: usize| NodeKinematics {
                x: v3(&z[b..]),
                p: z[b + 3],
                v: v3(&z[b + 4..]),
                pd: z[b + 7],
            };
            let (a, b) = (kin(at + 8 * e), kin(at + 8 * (e + 1)));
            let node = split::material_node(&a, &b, p_cut);
            let b = at + 8 * (e + 1);
            zn = Vec::with_capacity(z.len() + 8);
            zn.extend_from_slice(&z[..b]);
            zn.extend_from_slice(node.x.as_slice());
            zn.push(node.p);
            zn.extend_from_slice(node.v.as_slice());
            zn.push(0.0);
            zn.extend_from_slice(&z[b..]);
            self.tethers[j].p_ref.insert(e + 1, p_cut);
            e + 1
        };
        let body = Departed::from_nodes(j, &self.tethers[j], &zn, at, k, t, &self.orbit);
        // The nodes beyond the cut go; node k is the inner part's free end.
        let tether = &mut self.tethers[j];
        zn.drain(at + 8 * (k + 1)..at + 8 * tether.nodes());
        tether.p_ref.truncate(k + 1);
        tether.tip_mass = 0.0;
        tether.thrust = 0.0;
        tether.thrust_law.on = false;
        self.departed.push(body);
        self.relayout();
        zn
    }

    /// Centre of mass of the whole system (hub, tether material, remote units, departed
    /// bodies).
    pub fn centre_of_mass(&self, t: f64, z: &[f64]) -> Vector3<f64> {
        let m_hub = self.hub_mass(t);
        let mut mass = m_hub;
        let mut first = v3(&z[hub::POS..]) * m_hub;
        for (j, tether) in self.tethers.iter().enumerate() {
            for e in 0..tether.elements() {
                let (a, b) = (self.node(j, e), self.node(j, e + 1));
                let m = tether.section.mu * (z[b + 3] - z[a + 3]);
                mass += m;
                first += (v3(&z[a..]) + v3(&z[b..])) * (0.5 * m);
            }
            mass += tether.tip_mass;
            first += v3(&z[self.node(j, tether.elements())..]) * tether.tip_mass;
        }
        for d in &self.departed {
            mass += d.mass;
            first += d.position * d.mass;
        }
        first / mass
    }

    /// Linear momentum (G axes) and angular momentum about the point `c` (the centre of mass,
    /// [`Self::centre_of_mass`]) of the whole system: hub, tether material, remote units,
    /// departed bodies.
    pub fn momenta(&self, t: f64, z: &[f64], c: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let m_hub = self.hub_mass(t);
        let vs = v3(&z[hub::VEL..]);
        let rate = v3(&z[hub::RATE..]);
        let tb2g = hub::attitude(&v3(&z[hub::ATT..]));
        let mut linear = vs * m_hub;
        let mut angular = (v3(&z[hub::POS..]) - c).cross(&vs) * m_hub
            + tb2g * rate.component_mul(&self.hub_inertia(t));
        for (j, tether) in self.tethers.iter().enumerate() {
            let ne = tether.elements();
            for e in 0..ne {
                let a = self.node(j, e);
                let q = Dofs::from_fn(|i, _| if i < 4 { z[a + i] } else { z[a + 4 + i] });
                let v = Dofs::from_fn(|i, _| if i < 4 { z[a + 4 + i] } else { z[a + 8 + i] });
                let (lin, ang) = element::momenta(&tether.section, &q, &v, c);
                linear += lin;
                angular += ang;
            }
            let bn = self.node(j, ne);
            let (xn, vn) = (v3(&z[bn..]), v3(&z[bn + 4..]));
            linear += vn * tether.tip_mass;
            angular += (xn - c).cross(&vn) * tether.tip_mass;
        }
        for d in &self.departed {
            let (lin, ang) = d.momenta(c);
            linear += lin;
            angular += ang;
        }
        (linear, angular)
    }

    /// Strain of element `e` of tether `j`.
    fn strain(&self, z: &[f64], j: usize, e: usize) -> f64 {
        let a = self.node(j, e);
        let q = element::Dofs::from_fn(|i, _| if i < 4 { z[a + i] } else { z[a + 4 + i] });
        element::Geometry::new(&q).strain()
    }

    /// Axial frequency of element `e` ([`element::Section::axial_frequency`]).
    fn axial_frequency(&self, z: &[f64], j: usize, e: usize) -> f64 {
        let a = self.node(j, e);
        self.tethers[j]
            .section
            .axial_frequency(z[a + 11] - z[a + 3])
    }

    /// The highest element axial frequency (rad/s): what a step must resolve at a slack/taut
    /// transition.
    pub fn fastest_axial_frequency(&self, z: &[f64]) -> f64 {
        let mut w: f64 = 0.0;
        for (j, t) in self.tethers.iter().enumerate() {
            // A correctly rounded `c / ell` never rises with `ell`, so over positive lengths the
            // shortest element's frequency is the highest, to the bit: one division a tether.
            let mut shortest = f64::INFINITY;
            let mut positive = true;
            for e in 0..t.elements() {
                let a = self.node(j, e);
                let ell = z[a + 11] - z[a + 3];
                positive &= ell > 0.0;
                shortest = shortest.min(ell);
            }
            // (No elements: `c / inf` is 0, which leaves `w` as it is.)
            if positive {
                w = w.max(t.section.axial_frequency(shortest));
            } else {
                for e in 0..t.elements() {
                    w = w.max(self.axial_frequency(z, j, e));
                }
            }
        }
        w
    }

    /// Whether an element whose axial frequency the step `h` does not resolve went from slack
    /// to taut or back between states `z0` and `z1` (same mesh). Elements damped to at least
    /// [`DAMPED_ENOUGH`] of critical are not watched: the danger is an undamped mode pumped
    /// at the kink of the tension law, and a damped one dissipates what a step puts in (4 x
    /// 100 unstretched at 0.8 of critical: the same energy to 1e-7 with and without the watch,
    /// BENCHMARKS.md).
    pub fn unresolved_slack_change(&self, z0: &[f64], z1: &[f64], h: f64) -> bool {
        self.unresolved_slack_changes(z0, z1, h).is_some()
    }

    /// The elements of [`Self::unresolved_slack_change`]: how many, and the highest axial
    /// frequency among them (rad/s); `None` if none.
    pub fn unresolved_slack_changes(&self, z0: &[f64], z1: &[f64], h: f64) -> Option<(usize, f64)> {
        let tether = |j: usize| {
            let t = &self.tethers[j];
            let c = t.section.axial_frequency_length();
            let mut found: Option<(usize, f64)> = None;
            for e in 0..t.elements() {
                let ell = z1[self.node(j, e) + 11] - z1[self.node(j, e) + 3];
                // `axial_frequency(ell)`, its constant taken once a tether.
                let w = c / ell;
                if w * h > 1.0
                    && t.section.damping_ratio(ell) < DAMPED_ENOUGH
                    && (self.strain(z0, j, e) > 0.0) != (self.strain(z1, j, e) > 0.0)
                {
                    found = Some(found.map_or((1, w), |(n, m)| (n + 1, m.max(w))));
                }
            }
            found
        };
        // A count and a maximum: the same whichever thread took which tether.
        let both = |a: Option<(usize, f64)>, b: Option<(usize, f64)>| match (a, b) {
            (Some((n, w)), Some((m, v))) => Some((n + m, w.max(v))),
            (a, b) => a.or(b),
        };
        let range = 0..self.tethers.len();
        if self.layout.n_z >= PARALLEL_STATES && rayon::current_num_threads() > 1 {
            range.into_par_iter().map(tether).reduce(|| None, both)
        } else {
            range.map(tether).fold(None, both)
        }
    }

    /// Take out of `other - z` (states of the same mesh) its components along the tether at
    /// the nodes `along` names, for node positions and velocities: `other` is moved so that
    /// the difference is transverse to the tether's local direction (the mean of the
    /// directions of the elements meeting at the node, at `z`). The adaptive step's error
    /// norm leaves the elements' axial vibration out this way (see
    /// [`crate::integrate::adaptive`] and [`AlongTether`]).
    pub fn drop_axial_difference(&self, z: &[f64], along: AlongTether, other: &mut [f64]) {
        for (j, t) in self.tethers.iter().enumerate() {
            let nn = t.nodes();
            let last = match along {
                AlongTether::Full => continue,
                AlongTether::InnerNodesLeftOut => nn - 1,
                AlongTether::LeftOut => nn,
            };
            let x = |i: usize| v3(&z[self.node(j, i)..]);
            let unit = |a: usize, b: usize| (x(b) - x(a)).try_normalize(0.0);
            for i in 1..last {
                let dir = match (
                    unit(i - 1, i),
                    (i + 1 < nn).then(|| unit(i, i + 1)).flatten(),
                ) {
                    (Some(a), Some(b)) => (a + b).try_normalize(0.0),
                    (a, b) => a.or(b),
                };
                let Some(d) = dir else { continue };
                for off in [0, 4] {
                    let at = self.node(j, i) + off;
                    let diff = v3(&other[at..]) - v3(&z[at..]);
                    let along = d * diff.dot(&d);
                    for c in 0..3 {
                        other[at + c] -= along[c];
                    }
                }
            }
        }
    }

    /// Per tether, the first tether before it that it is like ([`Like`]): the same section,
    /// tip mass, mesh and anchor radius and height, turned by the azimuth between the anchors
    /// about the hub's spin axis (its body z axis as the global frame has it at zero angles;
    /// the yaw the spin adds cancels, so the turn is exact for a hub spinning about that axis
    /// and about right for one that nods). None under the E-sail force, whose load depends on
    /// each tether's angle to the wind.
    fn alike(&self) -> Vec<Option<Like>> {
        if self.wind.is_some() {
            return Vec::new();
        }
        let base = hub::attitude(&Vector3::<f64>::zeros());
        let azimuth = |t: &Tether| t.anchor.y.atan2(t.anchor.x);
        let same = |a: &Tether, b: &Tether| {
            a.section == b.section
                && a.tip_mass == b.tip_mass
                && a.p_ref == b.p_ref
                && (a.anchor.xy().norm() - b.anchor.xy().norm()).abs() <= 1e-12 * a.anchor.norm()
                && a.anchor.z == b.anchor.z
        };
        (0..self.tethers.len())
            .map(|j| {
                let tj = &self.tethers[j];
                let leader = (0..j).find(|&l| same(&self.tethers[l], tj))?;
                let (s, c) = (azimuth(tj) - azimuth(&self.tethers[leader])).sin_cos();
                let about_z = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
                let r = base * about_z * base.transpose();
                Some(Like {
                    leader,
                    turn: std::array::from_fn(|i| std::array::from_fn(|k| r[(i, k)])),
                })
            })
            .collect()
    }

    /// The groups of the adaptive step's error norm at the step's start `z`
    /// ([`crate::integrate::adaptive::error_norm`], which takes the largest group's RMS):
    ///
    /// - the hub's position, velocity, attitude and angular rate, four groups;
    /// - per tether, its node positions and its node velocities, two groups (the anchor node
    ///   left out: the anchor constraint makes it the hub's).
    ///
    /// Left out: the material coordinates and their rates (the couplings prescribe them) and
    /// the multipliers (not states). Positions have error order 4, velocities 2
    /// ([`crate::integrate::adaptive::VELOCITY_ORDER`]). A tether group's reference magnitude
    /// is the largest length among its nodes' positions or velocities relative to the hub's (a
    /// node's velocity is weighed against the tether's fastest node, not against its own,
    /// possibly tiny, value): the reference orbit's place, which thrust moves and
    /// rectification re-bases, must not loosen or tighten the tethers' error control. Lengths
    /// of vectors, not their largest components, so that the control does not turn with the
    /// sail: by components, a tether 45 deg from the frame's axes was weighed against 1 / sqrt 2
    /// of its speed, and those tethers set the 100-tether sail's step. The
    /// hub's position and velocity are weighed against the larger of their own magnitude and
    /// the tethers' largest (the tethers' groups bound the sail's translation error at that
    /// scale anyway; with no tethers, a free body's position against its own). The
    /// attitude's is 1 rad, since the Euler angles' values (the yaw grows by the spin without
    /// bound) say nothing of the size of an attitude error.
    pub fn error_groups(&self, z: &[f64], out: &mut ErrorGroups) {
        use crate::integrate::adaptive::{ORDER, VELOCITY_ORDER};
        out.clear(z.len());
        // A tether's states of kind `off` (0: positions, 4: velocities) from node `from`, with
        // their component; its scale measured from the hub's position or velocity, so that
        // where the reference orbit lies does not change the error control.
        let states = |j: usize, off: usize, from: usize| {
            let (base, nn) = (self.node(j, 0), self.tethers[j].nodes());
            (from..nn).flat_map(move |i| (0..3).map(move |c| (base + 8 * i + off + c, c)))
        };
        let scale = |j: usize, off: usize| {
            let hub = v3(&z[if off == 0 { hub::POS } else { hub::VEL }..]);
            let (base, nn) = (self.node(j, 0), self.tethers[j].nodes());
            (0..nn)
                .map(|i| (v3(&z[base + 8 * i + off..]) - hub).norm())
                .fold(0.0, f64::max)
        };
        let sail = |off: usize| {
            (0..self.tethers.len())
                .map(|j| scale(j, off))
                .fold(0.0, f64::max)
        };
        for (g, order) in [ORDER, VELOCITY_ORDER, ORDER, VELOCITY_ORDER]
            .into_iter()
            .enumerate()
        {
            let idx = || 3 * g..3 * g + 3;
            let own = v3(&z[3 * g..]).norm();
            let scale = match idx().start {
                hub::ATT => 1.0,
                hub::POS => own.max(sail(0)),
                hub::VEL => own.max(sail(4)),
                _ => own,
            };
            out.push(order, scale, idx());
        }
        for j in 0..self.tethers.len() {
            for (off, order) in [(0, ORDER), (4, VELOCITY_ORDER)] {
                out.push(order, scale(j, off), states(j, off, 1).map(|(i, _)| i));
            }
        }
    }

    /// The reference point's position for the residual and Jacobian: it enters them only
    /// through the differential gravity and its torque, so without gravity its trigonometry
    /// is skipped.
    fn gravity_reference(&self, t: f64) -> Vector3<f64> {
        if self.orbit.gravity {
            self.orbit.reference(t)
        } else {
            Vector3::zeros()
        }
    }

    /// What the E-sail load of tether `j`'s elements needs at `t`: the tether's coefficient
    /// (its voltage ramped and modulated) and the wind; none when the force is off.
    fn esail_at(&self, j: usize, t: f64) -> Option<EsailAt> {
        let wind = self.wind.as_ref()?;
        let at = wind.at(&self.orbit, t);
        let c = wind.coefficient(j, t, at.o_r.norm(), self.voltage_factor(j, t));
        Some((c, at))
    }

    /// Calls `f(j, e, q)` for every element `e` of every tether `j` with its E-sail load `q`
    /// on each of its two nodes (G axes, N) at `t` and `z`; nothing when the force is off.
    fn for_each_esail_load(
        &self,
        t: f64,
        z: &[f64],
        mut f: impl FnMut(usize, usize, Vector3<f64>),
    ) {
        for j in 0..self.tethers.len() {
            let Some((c, wind)) = self.esail_at(j, t) else {
                return;
            };
            for e in 0..self.tethers[j].elements() {
                let a = self.node(j, e);
                let (xa, xb) = (v3(&z[a..]), v3(&z[a + 8..]));
                let (va, vb) = (v3(&z[a + 4..]), v3(&z[a + 12..]));
                f(j, e, esail::element_load(&c, &wind, (&xa, &xb), (&va, &vb)));
            }
        }
    }

    /// The E-sail load on every node of every tether (G axes, N) at `t` and `z`: each node
    /// takes half the force of each element it ends; empty when the force is off.
    pub fn esail_node_loads(&self, t: f64, z: &[f64]) -> Vec<Vec<Vector3<f64>>> {
        if self.wind.is_none() {
            return Vec::new();
        }
        let mut loads: Vec<Vec<Vector3<f64>>> = self
            .tethers
            .iter()
            .map(|tether| vec![Vector3::zeros(); tether.elements() + 1])
            .collect();
        self.for_each_esail_load(t, z, |j, e, q| {
            loads[j][e] += q;
            loads[j][e + 1] += q;
        });
        loads
    }

    /// The E-sail force on each tether (G axes, N) at `t` and `z`: the sum of its nodal
    /// loads; empty when the force is off.
    pub fn esail_forces(&self, t: f64, z: &[f64]) -> Vec<Vector3<f64>> {
        self.esail_node_loads(t, z)
            .iter()
            .map(|loads| loads.iter().sum())
            .collect()
    }

    /// The power (W) of each force from outside the tethers and the hub at `t` and `z`,
    /// with the thrusts as held: what changes the energy of [`crate::observe`] when the
    /// tethers keep their length and have no damping. Velocities are taken relative to the
    /// case's orbit, as the outputs are (they differ after a rectification).
    pub fn external_power(&self, t: f64, z: &[f64]) -> Power {
        Power {
            thrust: self.thrust_power(t, z),
            ..self.state_power(t, z)
        }
    }

    /// The velocity the outputs add to a stored one (0 until a rectification).
    fn output_velocity(&self, t: f64) -> Vector3<f64> {
        self.orbit
            .case_offset(t)
            .map_or(Vector3::zeros(), |s| s.velocity)
    }

    /// [`Self::external_power`] of the forces that depend on the state and time alone: the
    /// E-sail loads and the control torque (the thrust is zero in it).
    pub fn state_power(&self, t: f64, z: &[f64]) -> Power {
        let mut power = Power::default();
        let dv = self.output_velocity(t);
        self.for_each_esail_load(t, z, |j, e, q| {
            let a = self.node(j, e);
            power.esail += q.dot(&(v3(&z[a + 4..]) + v3(&z[a + 12..]) + dv * 2.0));
        });
        if self.control.enabled {
            let att = Euler::new(&v3(&z[hub::ATT..]));
            let des = self.desired.desired(&self.control, t);
            let rate = v3(&z[hub::RATE..]);
            let torque = self
                .control
                .total_torque(&des, &self.hub_inertia(t), &att, &rate);
            power.control = torque.dot(&rate);
        }
        power
    }

    /// The power (W) the drums put into the system at `t`, given each tether's drum multiplier
    /// `lambda_2` (`lam2[j]`): the drum constraint's force on `p_1` (`-lambda_2`: the residual
    /// adds it) times `dp_1/dt = -v`; the kinetic energy that the material crossing the drum
    /// node brings into the drum element, `mu v |u_1|^2 / 2` with `u_1` its material velocity
    /// (the element is D'Alembert's principle over the material it holds, whose bounds move
    /// with `p_1`); and the change of the hub's kinetic energy with its mass,
    /// `m_dot |V_s|^2 / 2 + omega . H_dot omega / 2` (its equations keep its velocity as mass
    /// leaves). Without external loads the energy changes at this rate.
    pub fn drum_power(&self, t: f64, z: &[f64], lam2: &[f64]) -> f64 {
        let (mut power, mut m_dot) = (0.0, 0.0);
        for (j, tether) in self.tethers.iter().enumerate() {
            let v = tether.drum.speed_at(t);
            if v == 0.0 {
                continue;
            }
            let b = self.node(j, 0);
            let mu = tether.section.mu;
            let d = (v3(&z[b + 8..]) - v3(&z[b..])) / (z[b + 11] - z[b + 3]);
            let u = v3(&z[b + 4..]) - d * z[b + 7];
            power += lam2[j] * v + 0.5 * mu * v * u.norm_squared();
            m_dot -= mu * v;
        }
        if m_dot != 0.0 {
            let (vs, rate) = (v3(&z[hub::VEL..]), v3(&z[hub::RATE..]));
            power += 0.5 * m_dot * vs.norm_squared()
                + 0.5 * rate.dot(&self.hub.inertia(m_dot).component_mul(&rate));
        }
        power
    }

    /// Whether any drum turns at `t`.
    pub fn drums_turn(&self, t: f64) -> bool {
        self.tethers.iter().any(|x| x.drum.speed_at(t) != 0.0)
    }

    /// The power (W) of the remote units' thrusts as held, at `z`.
    pub fn thrust_power(&self, t: f64, z: &[f64]) -> f64 {
        let tb2g = hub::attitude(&v3(&z[hub::ATT..]));
        let dv = self.output_velocity(t);
        self.tethers
            .iter()
            .enumerate()
            .filter(|(_, tether)| tether.thrust != 0.0)
            .map(|(j, tether)| {
                let tip = self.node(j, tether.elements());
                let thrust = tb2g * tether.spin_direction() * tether.thrust;
                thrust.dot(&(v3(&z[tip + 4..]) + dv))
            })
            .sum()
    }

    /// The factor of tether `j`'s voltage at `t` from its modulation (1 without): from the
    /// spin phase of its anchor in the controller's desired attitude, so a function of time.
    pub fn voltage_factor(&self, j: usize, t: f64) -> f64 {
        let Some(h) = self.wind.as_ref().and_then(|w| w.modulation.as_ref()) else {
            return 1.0;
        };
        if !h.reads_phase() {
            return h.factor(j, t, 0.0);
        }
        let d = crate::frame::body_to_global(&self.desired.desired(&self.control, t).angles);
        let anchor = self.tethers[j].anchor;
        let r = d * Vector3::new(anchor.x, anchor.y, 0.0);
        let u = self.orbit.reference(t).normalize();
        let zeta = esail::spin_phase(&r, &d.column(2).into_owned(), &u, &Vector3::z());
        h.factor(j, t, zeta)
    }

    /// Hub mass after the tether paid out so far (paper Eq. 18).
    pub fn hub_mass(&self, t: f64) -> f64 {
        self.hub.mass
            - self
                .tethers
                .iter()
                .map(|x| x.section.mu * x.drum.paid(t))
                .sum::<f64>()
    }

    pub fn hub_inertia(&self, t: f64) -> Vector3<f64> {
        self.hub.inertia(self.hub_mass(t))
    }

    /// Hub rows `(V_s, theta, omega)` without tether reactions, as functions of
    /// `(X_s, theta, omega)`; `k` is the hub part of the stage derivative, `o_r` the reference
    /// orbit's position at `t`.
    fn hub_rows<T: Real>(
        &self,
        t: f64,
        o_r: &Vector3<f64>,
        (xs, att, rate): (&Vector3<T>, &Euler<T>, &Vector3<T>),
        k: &[f64],
    ) -> SVector<T, 9> {
        let m = self.hub_mass(t);
        let inertia = self.hub.inertia(m);
        let trans =
            v3(&k[hub::VEL..]).map(T::c) * T::c(m) - self.orbit.differential(o_r, xs) * T::c(m);
        let (kin, mut rot) = hub::rotation_rows(
            &inertia,
            att,
            rate,
            &v3(&k[hub::ATT..]),
            &v3(&k[hub::RATE..]),
        );
        if self.control.enabled {
            let des = self.desired.desired(&self.control, t);
            rot -= self.control.total_torque(&des, &inertia, att, rate);
        } else {
            let g2b = att.body_to_global().transpose();
            rot -= self
                .orbit
                .gradient_torque(o_r, xs, &g2b, &inertia.map(T::c));
        }
        SVector::<T, 9>::from_fn(|i, _| match i {
            0..3 => trans[i],
            3..6 => kin[i - 3],
            _ => rot[i - 6],
        })
    }

    /// Remote-unit rows of the tip node: point mass, differential gravity and thrust, as
    /// functions of `x_N` and the hub attitude matrix `tb2g` (of `theta`).
    fn tip_rows<T: Real>(
        &self,
        j: usize,
        o_r: &Vector3<f64>,
        xn: &Vector3<T>,
        tb2g: &Matrix3<T>,
        k: &[f64],
    ) -> SVector<T, 3> {
        let tether = &self.tethers[j];
        let m = T::c(tether.tip_mass);
        let thrust = tb2g * tether.spin_direction().map(T::c) * T::c(tether.thrust);
        v3(k).map(T::c) * m - self.orbit.differential(o_r, xn) * m - thrust
    }

    fn element_input(&self, z: &[f64], k: &[f64], a: usize) -> ([f64; 8], [f64; 8], [f64; 8]) {
        let mut q = [0.0; 8];
        let mut v = [0.0; 8];
        let mut acc = [0.0; 8];
        for n in 0..2 {
            let b = a + 8 * n;
            q[4 * n..4 * n + 4].copy_from_slice(&z[b..b + 4]);
            v[4 * n..4 * n + 4].copy_from_slice(&z[b + 4..b + 8]);
            acc[4 * n..4 * n + 4].copy_from_slice(&k[b + 4..b + 8]);
        }
        (q, v, acc)
    }

    /// Velocity rows of both nodes of an element: `[a+4..a+8, a+12..a+16]`.
    fn element_rows_idx(a: usize) -> [usize; 8] {
        std::array::from_fn(|i| if i < 4 { a + 4 + i } else { a + 8 + i })
    }

    fn element_pos_idx(a: usize) -> [usize; 8] {
        std::array::from_fn(|i| if i < 4 { a + i } else { a + 4 + i })
    }
    /// The element rows ([`element::rows`]) of every element of `tethers`, in order, appended
    /// to `out`: four elements of one section at a time ([`element::rows4`]), the rest one by
    /// one. The same bits either way; four at once overlap the divisions and square roots
    /// that bound one element's evaluation.
    fn element_rows(
        &self,
        tethers: std::ops::Range<usize>,
        z: &[f64],
        k: &[f64],
        o_r: &Vector3<f64>,
        out: &mut Vec<[f64; 8]>,
    ) {
        let input = |a: usize| -> element::Input {
            let (ze, ke) = (&z[a..a + 16], &k[a..a + 16]);
            let pick = |s: &[f64], off: usize| std::array::from_fn(|i| s[off + i + 4 * (i / 4)]);
            [pick(ze, 0), pick(ze, 4), pick(ke, 4)]
        };
        let one = |s: &element::Section, x: &element::Input| -> [f64; 8] {
            let d = |m: usize| Dofs::from(x[m]);
            element::rows::<f64>(s, &d(0), &d(1), &d(2), &self.orbit, o_r).into()
        };
        let mut batch: [element::Input; 4] = [[[0.0; 8]; 3]; 4];
        let mut filled = 0;
        let mut section: Option<element::Section> = None;
        let flush = |s: &element::Section,
                     batch: &mut [element::Input; 4],
                     n: usize,
                     out: &mut Vec<[f64; 8]>| {
            // Three or four elements: one pass of four lanes is cheaper than three scalar ones.
            if n >= 3 {
                for l in n..4 {
                    batch[l] = batch[0];
                }
                out.extend_from_slice(&element::rows4(s, batch, &self.orbit, o_r)[..n]);
            } else {
                out.extend(batch[..n].iter().map(|x| one(s, x)));
            }
        };
        for j in tethers {
            let tether = &self.tethers[j];
            if section.is_some_and(|s| s != tether.section) {
                flush(&section.unwrap(), &mut batch, filled, out);
                filled = 0;
            }
            section = Some(tether.section);
            let base = self.node(j, 0);
            for e in 0..tether.elements() {
                batch[filled] = input(base + 8 * e);
                filled += 1;
                if filled == 4 {
                    flush(&tether.section, &mut batch, 4, out);
                    filled = 0;
                }
            }
        }
        if let Some(s) = section {
            flush(&s, &mut batch, filled, out);
        }
    }

    /// Residual rows of tether `j`: its states' rows `rs` and multipliers' rows `rl` (local
    /// numbering), with its elements' rows `rows` ([`Self::element_rows`]); returns its
    /// anchor reaction on the hub (force on the velocity rows, torque on the rate rows).
    /// `tb2g` is the hub attitude matrix of `z`.
    #[allow(clippy::too_many_arguments)]
    fn tether_residual(
        &self,
        j: usize,
        t: f64,
        (o_r, tb2g): (&Vector3<f64>, &Matrix3<f64>),
        z: &[f64],
        k: &[f64],
        lam: &[f64],
        rows: &[[f64; 8]],
        rs: &mut [f64],
        rl: &mut [f64],
    ) -> (Vector3<f64>, Vector3<f64>) {
        let tether = &self.tethers[j];
        let rate = v3(&z[hub::RATE..]);
        let vs = v3(&z[hub::VEL..]);
        let base = self.node(j, 0);
        let nn = tether.nodes();
        let (zt, kt) = (&z[base..base + 8 * nn], &k[base..base + 8 * nn]);
        let nodes = rs[..8 * nn].chunks_exact_mut(8);
        for ((r, k), z) in nodes.zip(kt.chunks_exact(8)).zip(zt.chunks_exact(8)) {
            for c in 0..4 {
                r[c] = k[c] - z[4 + c];
            }
        }
        for (e, rows) in rows.iter().enumerate() {
            let re = &mut rs[8 * e..8 * e + 16];
            for i in 0..8 {
                re[4 + i + 4 * (i / 4)] += rows[i];
            }
        }
        if let Some((c, wind)) = self.esail_at(j, t) {
            for e in 0..nn - 1 {
                let (xa, xb) = (v3(&zt[8 * e..]), v3(&zt[8 * e + 8..]));
                let (va, vb) = (v3(&zt[8 * e + 4..]), v3(&zt[8 * e + 12..]));
                let q = esail::element_load(&c, &wind, (&xa, &xb), (&va, &vb));
                for i in 0..3 {
                    rs[8 * e + 4 + i] -= q[i];
                    rs[8 * e + 12 + i] -= q[i];
                }
            }
        }
        let tip = base + 8 * (nn - 1);
        add(
            rs,
            tip + 4 - base,
            &self.tip_rows(j, o_r, &v3(&z[tip..]), tb2g, &k[tip + 4..]),
        );
        // Constraint reactions and velocity-level constraint rows.
        let lo = self.layout.lam_off[j];
        let l1 = v3(&lam[lo..]);
        let v1 = v3(&z[base + 4..]);
        for i in 0..3 {
            rs[4 + i] -= l1[i];
        }
        let torque = constraint::anchor_torque(&tether.anchor, tb2g, &l1);
        let c1 = vs + constraint::anchor_velocity(&tether.anchor, tb2g, &rate) - v1;
        rl[..3].copy_from_slice(c1.as_slice());
        rs[7] += lam[lo + 3];
        rl[3] = z[base + 7] + tether.drum.speed_at(t);
        for i in 1..nn {
            let b = base + 8 * i;
            rs[b - base + 7] += lam[lo + 3 + i];
            rl[3 + i] = z[b + 7];
        }
        (l1, torque)
    }
}

const HUB_IN: [usize; 9] = [0, 1, 2, 6, 7, 8, 9, 10, 11];
const HUB_ROWS: [usize; 9] = [3, 4, 5, 6, 7, 8, 9, 10, 11];

impl Dae for Model {
    fn n_states(&self) -> usize {
        self.layout.n_z
    }

    fn n_multipliers(&self) -> usize {
        self.layout.n_lam
    }

    fn structure(&self) -> u64 {
        self.layout.id
    }

    /// Each tether a chain of its nodes (a node couples only to its elements' other nodes),
    /// coupled to the others only through the hub. The drum node's group holds the anchor
    /// and drum multipliers, every other node's its material-coordinate multiplier. A node's
    /// position rows (`k - v`) are local to its group. A tether is like the first before it of
    /// the same section, tip mass, mesh and anchor radius (`Self::alike`).
    fn coupling(&self) -> Option<Coupling> {
        let chains = (0..self.tethers.len())
            .map(|j| {
                let lo = self.layout.lam_off[j];
                (0..self.tethers[j].nodes())
                    .map(|i| {
                        let b = self.node(j, i);
                        Group {
                            states: b..b + 8,
                            local: b..b + 4,
                            multipliers: if i == 0 {
                                lo..lo + 4
                            } else {
                                lo + 3 + i..lo + 4 + i
                            },
                            prescribed: vec![(b + 7, lo + 3 + i)],
                        }
                    })
                    .collect()
            })
            .collect();
        Some(Coupling {
            border: vec![Group {
                states: 0..hub::N,
                multipliers: 0..0,
                local: 0..0,
                prescribed: Vec::new(),
            }],
            chains,
            alike: self.alike(),
        })
    }

    fn residual(&self, t: f64, z: &[f64], k: &[f64], lam: &[f64], r: &mut [f64]) {
        let (rz, rl) = r.split_at_mut(self.layout.n_z);
        self.residual_split(t, (z, k, lam), rz, rl, &mut Vec::new());
    }

    fn residual_split(
        &self,
        t: f64,
        (z, k, lam): (&[f64], &[f64], &[f64]),
        head: &mut [f64],
        lam_rows: &mut [f64],
        _scratch: &mut Vec<f64>,
    ) {
        let nz = self.layout.n_z;
        // In parallel each tether's thread clears its own rows (then in its cache).
        let parallel = nz >= PARALLEL_STATES && rayon::current_num_threads() > 1;
        if parallel {
            head[..hub::N].fill(0.0);
        } else {
            head.fill(0.0);
            lam_rows.fill(0.0);
        }
        let o_r = self.gravity_reference(t);
        // Hub.
        for i in 0..3 {
            head[hub::POS + i] = k[hub::POS + i] - z[hub::VEL + i];
        }
        // The hub attitude's trigonometric functions once for all the rows that need them.
        let att = Euler::new(&v3(&z[hub::ATT..]));
        let tb2g = att.body_to_global();
        let hub_in = (&v3(&z[hub::POS..]), &att, &v3(&z[hub::RATE..]));
        add(head, hub::VEL, &self.hub_rows(t, &o_r, hub_in, k));
        // The tethers write disjoint rows (their states' and multipliers'); their reactions
        // on the hub are added in tether order, whichever thread computed them.
        let (hub_part, mut rs) = head.split_at_mut(hub::N);
        let mut rl = lam_rows;
        let mut react = |(force, torque): (Vector3<f64>, Vector3<f64>)| {
            for i in 0..3 {
                hub_part[hub::VEL + i] += force[i];
            }
            for i in 0..3 {
                hub_part[hub::RATE + i] += torque[i];
            }
        };
        let mut next = |j: usize| {
            let t = &self.tethers[j];
            let (a, b) = std::mem::take(&mut rs).split_at_mut(8 * t.nodes());
            let (c, d) = std::mem::take(&mut rl).split_at_mut(4 + t.elements());
            rs = b;
            rl = d;
            (a, c)
        };
        let one = |j: usize, rows: &[[f64; 8]], (rs, rl): (&mut [f64], &mut [f64])| {
            self.tether_residual(j, t, (&o_r, &tb2g), z, k, lam, rows, rs, rl)
        };
        // On one thread the pool's hand-off is pure overhead.
        if parallel {
            // The tethers' rows are all the rows past the hub's (`relayout`).
            let parts: Vec<_> = (0..self.tethers.len()).map(&mut next).collect();
            let reactions: Vec<_> = parts
                .into_par_iter()
                .enumerate()
                .map(|(j, p)| {
                    p.0.fill(0.0);
                    p.1.fill(0.0);
                    let mut rows = Vec::with_capacity(self.tethers[j].elements());
                    self.element_rows(j..j + 1, z, k, &o_r, &mut rows);
                    one(j, &rows, p)
                })
                .collect();
            reactions.into_iter().for_each(react);
        } else {
            // Small sails: no allocation per evaluation (the rows' buffer is kept), and the
            // elements are taken four at a time across tethers.
            ELEMENT_ROWS.with_borrow_mut(|rows| {
                rows.clear();
                self.element_rows(0..self.tethers.len(), z, k, &o_r, rows);
                let mut at = 0;
                for j in 0..self.tethers.len() {
                    let n = self.tethers[j].elements();
                    react(one(j, &rows[at..at + n], next(j)));
                    at += n;
                }
            });
        }
    }

    fn jacobian(&self, t: f64, z: &[f64], k: &[f64], lam: &[f64], jac: &mut StageJacobian) {
        jac.clear();
        let nodes: usize = self.tethers.iter().map(|t| t.nodes()).sum();
        reserve_jacobian(jac, nodes, self.tethers.len());
        self.jacobian_into(t, (z, k, lam), jac, &mut |_| {});
    }

    /// The parts: the hub's rows, then each tether's (its nodes, elements, tip, anchor and
    /// its multipliers' rows). Every entry of the Newton matrix is then summed in the order
    /// of [`Self::jacobian`]'s lists: an entry on a tether's rows or multiplier columns gets
    /// all its terms from that tether's part, and one of the hub's rows and columns gets the
    /// hub's terms first and the tethers' (anchor torques, all `d/dz`) in tether order.
    fn jacobian_parts(
        &self,
        t: f64,
        zkl: (&[f64], &[f64], &[f64]),
        jac: &mut StageJacobian,
        part: &mut dyn FnMut(&StageJacobian),
    ) {
        jac.clear();
        let nodes = self.tethers.iter().map(|t| t.nodes()).max().unwrap_or(0);
        reserve_jacobian(jac, nodes, 1);
        self.jacobian_into(t, zkl, jac, &mut |j: &mut StageJacobian| {
            part(j);
            j.clear();
        });
    }

    fn jacobian_part_count(&self) -> usize {
        1 + self.tethers.len()
    }

    fn jacobian_part(
        &self,
        t: f64,
        zkl: (&[f64], &[f64], &[f64]),
        part: usize,
        jac: &mut StageJacobian,
    ) {
        jac.clear();
        let frame = self.jacobian_frame(t, zkl.0);
        match part {
            0 => self.hub_jacobian(t, zkl, &frame, jac),
            p => {
                reserve_jacobian(jac, self.tethers[p - 1].nodes(), 1);
                self.tether_jacobian(p - 1, zkl, &frame, jac);
            }
        }
    }
}

/// Room for the entries of `nodes` nodes on `count` tethers (room only: untouched capacity
/// is not memory).
fn reserve_jacobian(jac: &mut StageJacobian, nodes: usize, count: usize) {
    let elements = nodes.saturating_sub(count);
    jac.dk.reserve(64 * elements + 4 * nodes + 3 * count + 16);
    jac.dz
        .reserve(128 * elements + 5 * nodes + 64 * count + 128);
    jac.dl.reserve(nodes + 16 * count);
}

/// What every part of a stage Jacobian reads of the hub's state: the gravity reference and
/// the attitude matrix as a function of the angles, for the tip rows (inputs `(x_N, theta)`)
/// and the anchor rows (`(theta, lambda_1)` and `(theta, omega)`).
struct JacobianFrame {
    o_r: Vector3<f64>,
    tb2g_tip: Matrix3<Dual<6>>,
    tb2g_anchor: Matrix3<Dual<6>>,
    /// The stage time (the E-sail load's voltages and wind).
    t: f64,
}

/// The power (W) of the E-sail loads, the remote units' thrust and the hub's control torque
/// ([`Model::external_power`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Power {
    pub esail: f64,
    pub thrust: f64,
    pub control: f64,
}

impl Power {
    pub fn total(&self) -> f64 {
        self.esail + self.thrust + self.control
    }
}

/// [`Model::esail_at`]'s answer.
type EsailAt = (esail::Coefficient, esail::WindAt);

impl Model {
    /// [`Dae::jacobian`]'s entries, `flush` called after the hub's and after each tether's.
    fn jacobian_into(
        &self,
        t: f64,
        zkl: (&[f64], &[f64], &[f64]),
        jac: &mut StageJacobian,
        flush: &mut dyn FnMut(&mut StageJacobian),
    ) {
        let frame = self.jacobian_frame(t, zkl.0);
        self.hub_jacobian(t, zkl, &frame, jac);
        flush(jac);
        for j in 0..self.tethers.len() {
            self.tether_jacobian(j, zkl, &frame, jac);
            flush(jac);
        }
    }

    fn jacobian_frame(&self, t: f64, z: &[f64]) -> JacobianFrame {
        let att = v3(&z[hub::ATT..]);
        let angles_at =
            |at: usize| Vector3::from_fn(|i, _| Dual::<6>::from_re(att[i]).derivative(at + i));
        JacobianFrame {
            o_r: self.gravity_reference(t),
            tb2g_tip: hub::attitude(&angles_at(3)),
            tb2g_anchor: hub::attitude(&angles_at(0)),
            t,
        }
    }

    /// The hub's rows on its own states.
    fn hub_jacobian(
        &self,
        t: f64,
        (z, k, _): (&[f64], &[f64], &[f64]),
        frame: &JacobianFrame,
        jac: &mut StageJacobian,
    ) {
        let inertia = self.hub_inertia(t);
        let m = self.hub_mass(t);
        for i in 0..3 {
            jac.dk.push(hub::POS + i, hub::POS + i, 1.0);
            jac.dz.push(hub::POS + i, hub::VEL + i, -1.0);
            jac.dk.push(hub::VEL + i, hub::VEL + i, m);
            jac.dk.push(hub::ATT + i, hub::ATT + i, 1.0);
            jac.dk.push(hub::RATE + i, hub::RATE + i, inertia[i]);
        }
        let hx = SVector::<f64, 9>::from_fn(|i, _| z[HUB_IN[i]]);
        let s = seed(&hx);
        let v = |i: usize| Vector3::new(s[i], s[i + 1], s[i + 2]);
        let hub_in = (&v(0), &Euler::new(&v(3)), &v(6));
        let (_, dh) = split(&self.hub_rows(t, &frame.o_r, hub_in, k));
        jac.dz.block(&HUB_ROWS, &HUB_IN, &dh);
    }

    /// Tether `j`'s rows (its nodes, elements, tip, anchor and its multipliers' rows).
    fn tether_jacobian(
        &self,
        j: usize,
        (z, k, lam): (&[f64], &[f64], &[f64]),
        frame: &JacobianFrame,
        jac: &mut StageJacobian,
    ) {
        let nz = self.layout.n_z;
        let rate = v3(&z[hub::RATE..]);
        let (o_r, tb2g_tip, tb2g_anchor) = (&frame.o_r, &frame.tb2g_tip, &frame.tb2g_anchor);
        let tether = &self.tethers[j];
        let base = self.node(j, 0);
        let nn = tether.nodes();
        for i in 0..nn {
            let b = base + 8 * i;
            for c in 0..4 {
                jac.dk.push(b + c, b + c, 1.0);
                jac.dz.push(b + c, b + 4 + c, -1.0);
            }
        }
        let esail_load = self.esail_at(j, frame.t);
        for e in 0..nn - 1 {
            let a = base + 8 * e;
            let (q, v, acc) = self.element_input(z, k, a);
            let qv = SVector::<f64, 16>::from_fn(|i, _| if i < 8 { q[i] } else { v[i - 8] });
            let x = seed(&qv);
            let qd = element::Dofs::from_fn(|i, _| x[i]);
            let vd = element::Dofs::from_fn(|i, _| x[8 + i]);
            let ad = element::Dofs::from_fn(|i, _| Dual::<16>::from(acc[i]));
            let (_, mut d) = split(&element::rows(
                &tether.section,
                &qd,
                &vd,
                &ad,
                &self.orbit,
                o_r,
            ));
            if let Some((c, wind)) = &esail_load {
                // The E-sail load on the x rows of both nodes, by their positions and (the
                // relative wind) velocities: the 12 columns x_a, x_b, v_a, v_b.
                let seeded = |s: &[f64; 8], at: usize, first: usize| {
                    Vector3::from_fn(|i, _| {
                        Dual::<12>::from_re(s[at + i]).derivative(first + at / 4 * 3 + i)
                    })
                };
                let (xa, xb) = (seeded(&q, 0, 0), seeded(&q, 4, 0));
                let (va, vb) = (seeded(&v, 0, 6), seeded(&v, 4, 6));
                let (_, dq) = split(&esail::element_load(c, wind, (&xa, &xb), (&va, &vb)));
                for r in [0, 4] {
                    for i in 0..3 {
                        for n in 0..2 {
                            for col in 0..3 {
                                d[(r + i, 4 * n + col)] -= dq[(i, 3 * n + col)];
                                d[(r + i, 8 + 4 * n + col)] -= dq[(i, 6 + 3 * n + col)];
                            }
                        }
                    }
                }
            }
            let rows = Self::element_rows_idx(a);
            let pos = Self::element_pos_idx(a);
            jac.dz
                .block(&rows, &pos, &d.fixed_view::<8, 8>(0, 0).into_owned());
            jac.dz
                .block(&rows, &rows, &d.fixed_view::<8, 8>(0, 8).into_owned());
            let mm = element::mass_matrix(&tether.section, &SVector::from(q));
            jac.dk.block(&rows, &rows, &mm);
        }
        let tip = base + 8 * (nn - 1);
        for i in 0..3 {
            jac.dk.push(tip + 4 + i, tip + 4 + i, tether.tip_mass);
        }
        let xn = Vector3::from_fn(|i, _| Dual::<6>::from_re(z[tip + i]).derivative(i));
        let (_, dt) = split(&self.tip_rows(j, o_r, &xn, tb2g_tip, &k[tip + 4..]));
        let trows = [tip + 4, tip + 5, tip + 6];
        jac.dz.block(
            &trows,
            &[tip, tip + 1, tip + 2, hub::ATT, hub::ATT + 1, hub::ATT + 2],
            &dt,
        );
        // Anchor constraint: reactions on hub and drum node, and its velocity-level row.
        let lo = self.layout.lam_off[j];
        for i in 0..3 {
            jac.dl.push(hub::VEL + i, lo + i, 1.0);
            jac.dl.push(base + 4 + i, lo + i, -1.0);
            jac.dz.push(nz + lo + i, hub::VEL + i, 1.0);
            jac.dz.push(nz + lo + i, base + 4 + i, -1.0);
        }
        let l1 = v3(&lam[lo..]);
        let l1 = Vector3::from_fn(|i, _| Dual::<6>::from_re(l1[i]).derivative(3 + i));
        let torque = constraint::anchor_torque(&tether.anchor, tb2g_anchor, &l1);
        let (_, dtq) = split(&torque);
        let rate_rows = [hub::RATE, hub::RATE + 1, hub::RATE + 2];
        jac.dz.block(
            &rate_rows,
            &[hub::ATT, hub::ATT + 1, hub::ATT + 2],
            &dtq.fixed_view::<3, 3>(0, 0).into_owned(),
        );
        jac.dl.block(
            &rate_rows,
            &[lo, lo + 1, lo + 2],
            &dtq.fixed_view::<3, 3>(0, 3).into_owned(),
        );
        let w = Vector3::from_fn(|i, _| Dual::<6>::from_re(rate[i]).derivative(3 + i));
        let va = constraint::anchor_velocity(&tether.anchor, tb2g_anchor, &w);
        let (_, dva): (_, SMatrix<f64, 3, 6>) = split(&va);
        jac.dz.block(
            &[nz + lo, nz + lo + 1, nz + lo + 2],
            &[
                hub::ATT,
                hub::ATT + 1,
                hub::ATT + 2,
                hub::RATE,
                hub::RATE + 1,
                hub::RATE + 2,
            ],
            &dva,
        );
        // Material-coordinate constraints (drum node and normal nodes).
        for i in 0..nn {
            let b = base + 8 * i;
            jac.dl.push(b + 7, lo + 3 + i, 1.0);
            jac.dz.push(nz + lo + 3 + i, b + 7, 1.0);
        }
    }
}
