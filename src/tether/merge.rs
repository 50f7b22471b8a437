//! Merging two adjacent elements (`deployment.max_elements`): the shared interior node is
//! removed, so no material is created or lost (the merged element spans the same material
//! interval), but the position field between the two outer nodes becomes straight and the
//! velocity field linear. Linear momentum and angular momentum about the centre of mass then
//! differ by small `dP`, `dL`, which a velocity correction of the tether's normal nodes puts
//! back.
//!
//! Derivation of the correction. Node velocities enter the momenta linearly: with the linear
//! shape functions `N_i` over the (new) mesh, a change `delta_i` of node `i`'s velocity changes
//! `P` by `m_i delta_i` and `L_c` by `s_i x delta_i`, where `m_i = int N_i dm` (the lumped
//! mass, plus the remote unit at the tip) and `s_i = int N_i (x - c) dm` (plus `m_tip (x - c)`).
//! The centre of mass `c` depends on positions only, so it stays fixed. Of all corrections
//! meeting the six conditions, take the one of least kinetic energy `sum m_i |delta_i|^2 / 2`.
//! Its Lagrange conditions give `delta_i = a + w x (s_i / m_i)`: a small rigid translation and
//! rotation, which leaves every element's strain rate unchanged to first order. The six
//! multipliers `(a, w)` solve the 6 x 6 normal equations `G (a, w) = (dP, dL)`; `G` is
//! singular only for a tether on one straight line (no spin about its own axis can be
//! represented, and the merge then creates none to remove), so a least-squares solve is used.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// What one node contributes: `m_i` and `s_i` (see the module comment).
#[derive(Debug, Clone, Copy)]
pub struct NodeMoments {
    pub mass: f64,
    pub lever: Vector3<f64>,
}

/// Adds the moments of an element of mass `m` between nodes at `ra`, `rb` (relative to the
/// centre of mass) to `a` and `b`.
pub fn add_element(
    a: &mut NodeMoments,
    b: &mut NodeMoments,
    m: f64,
    ra: Vector3<f64>,
    rb: Vector3<f64>,
) {
    a.mass += 0.5 * m;
    b.mass += 0.5 * m;
    a.lever += (ra / 3.0 + rb / 6.0) * m;
    b.lever += (ra / 6.0 + rb / 3.0) * m;
}

fn cross_matrix(s: &Vector3<f64>) -> Matrix3<f64> {
    s.cross_matrix()
}

/// The least-kinetic-energy velocity changes of the nodes `nodes` that change the momentum by
/// `dp` and the angular momentum about the centre of mass by `dl`. `length` scales the angular
/// rows to the units of the linear ones, so that the least-squares cut-off is unit-free.
pub fn momentum_correction(
    nodes: &[NodeMoments],
    dp: Vector3<f64>,
    dl: Vector3<f64>,
    length: f64,
) -> Vec<Vector3<f64>> {
    // Row block of node i: A_i = [m_i I; [s_i]x / length]; G = sum A_i A_i^T / m_i.
    let mut g = Matrix6::<f64>::zeros();
    for n in nodes {
        let mut a = nalgebra::Matrix6x3::<f64>::zeros();
        a.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * n.mass));
        a.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(cross_matrix(&n.lever) / length));
        g += a * a.transpose() / n.mass;
    }
    let rhs = Vector6::new(
        dp.x,
        dp.y,
        dp.z,
        dl.x / length,
        dl.y / length,
        dl.z / length,
    );
    let eps = 1e-13 * g.norm();
    let lam = g
        .svd(true, true)
        .solve(&rhs, eps)
        .unwrap_or_else(|_| Vector6::zeros());
    let (lp, ll) = (
        Vector3::new(lam[0], lam[1], lam[2]),
        Vector3::new(lam[3], lam[4], lam[5]) / length,
    );
    // delta_i = A_i^T lam / m_i = lp + ll x (s_i / m_i)   ([s]x^T = -[s]x).
    nodes
        .iter()
        .map(|n| lp + ll.cross(&(n.lever / n.mass)))
        .collect()
}
