//! Splitting the drum element (MODEL.md section 7, paper Fig. 2): a new normal node is
//! inserted at `p_new = p_2 - L_s` on the variable-length element. It is a *material* node:
//! its position, velocity and acceleration are those of the material point at `p_new`, so the
//! mass distribution and the (linear-in-`xi`) velocity field are unchanged.

use nalgebra::Vector3;

/// Position, rate and acceleration of one node: `(x, p)` and their derivatives.
#[derive(Debug, Clone, Copy)]
pub struct NodeKinematics {
    pub x: Vector3<f64>,
    pub p: f64,
    pub v: Vector3<f64>,
    pub pd: f64,
}

/// The material point with coordinate `p_new` of the element `(a, b)`: its position and its
/// material velocity `v(xi) = (1 - xi) u_a + xi u_b`, `u = x_dot - d p_dot`. The returned node
/// is a normal node (`p_dot = 0`).
pub fn material_node(a: &NodeKinematics, b: &NodeKinematics, p_new: f64) -> NodeKinematics {
    let ell = b.p - a.p;
    let xi = (p_new - a.p) / ell;
    let d = (b.x - a.x) / ell;
    let (ua, ub) = (a.v - d * a.pd, b.v - d * b.pd);
    NodeKinematics {
        x: a.x * (1.0 - xi) + b.x * xi,
        p: p_new,
        v: ua * (1.0 - xi) + ub * xi,
        pd: 0.0,
    }
}

/// Material acceleration at `p_new` given the nodes' accelerations `(x_dd, p_dd)`:
/// `N_e(xi) Xdd_e + a_p(xi)`, `a_p = -2 d_dot ((1 - xi) p_dot_a + xi p_dot_b)`.
pub fn material_acceleration(
    a: &NodeKinematics,
    b: &NodeKinematics,
    acc_a: (Vector3<f64>, f64),
    acc_b: (Vector3<f64>, f64),
    p_new: f64,
) -> Vector3<f64> {
    let ell = b.p - a.p;
    let xi = (p_new - a.p) / ell;
    let d = (b.x - a.x) / ell;
    let d_dot = ((b.v - d * b.pd) - (a.v - d * a.pd)) / ell;
    (acc_a.0 - d * acc_a.1) * (1.0 - xi) + (acc_b.0 - d * acc_b.1) * xi
        - d_dot * (2.0 * ((1.0 - xi) * a.pd + xi * b.pd))
}
