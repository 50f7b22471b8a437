//! Splitting the drum element (MODEL.md section 7, paper Fig. 2): a new normal node is
//! inserted at `p_new = p_2 - L_s` on the variable-length element. It is a *material* node:
//! its position, velocity and acceleration are those of the material point at `p_new`, so the
//! mass distribution and the (linear-in-`xi`) velocity field are unchanged.

use nalgebra::Vector3;

/// What velocity a split gives the new node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Velocity {
    /// The material velocity at `p_new` (correct: the velocity field is unchanged).
    Material,
    /// The plain interpolation `(1 - xi) v_a + xi v_b` of the two node velocities, without
    /// the material-velocity term `-(1 - xi) d p_dot_a`: what a split that ignores the ALE
    /// transport does (to test whether it explains the paper's case E).
    Nodal,
}

impl Velocity {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "material" => Some(Self::Material),
            "nodal" => Some(Self::Nodal),
            _ => None,
        }
    }
}

/// The node at `p_new` with the velocity `kind` says: [`material_node`] or the plain
/// interpolation of the node velocities.
pub fn new_node(
    kind: Velocity,
    a: &NodeKinematics,
    b: &NodeKinematics,
    p_new: f64,
) -> NodeKinematics {
    let m = material_node(a, b, p_new);
    match kind {
        Velocity::Material => m,
        Velocity::Nodal => {
            let xi = (p_new - a.p) / (b.p - a.p);
            NodeKinematics {
                v: a.v * (1.0 - xi) + b.v * xi,
                ..m
            }
        }
    }
}

/// The new node's acceleration for the integrator's restart: the material acceleration, or
/// for [`Velocity::Nodal`] the plain interpolation of the node accelerations.
pub fn new_acceleration(
    kind: Velocity,
    a: &NodeKinematics,
    b: &NodeKinematics,
    acc_a: (Vector3<f64>, f64),
    acc_b: (Vector3<f64>, f64),
    p_new: f64,
) -> Vector3<f64> {
    match kind {
        Velocity::Material => material_acceleration(a, b, acc_a, acc_b, p_new),
        Velocity::Nodal => {
            let xi = (p_new - a.p) / (b.p - a.p);
            acc_a.0 * (1.0 - xi) + acc_b.0 * xi
        }
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nodal_split_drops_exactly_the_material_velocity_term() {
        // Drum node reeling out (p_dot = -0.2), the other node a normal node.
        let a = NodeKinematics {
            x: Vector3::new(2.0, 0.0, 0.0),
            p: -30.0,
            v: Vector3::new(0.0, 0.017, 0.0),
            pd: -0.2,
        };
        let b = NodeKinematics {
            x: Vector3::new(35.0, 1.0, 0.0),
            p: 3.0,
            v: Vector3::new(0.19, 0.29, 0.01),
            pd: 0.0,
        };
        let p_new = -17.0;
        let xi = (p_new - a.p) / (b.p - a.p);
        let d = (b.x - a.x) / (b.p - a.p);
        let m = new_node(Velocity::Material, &a, &b, p_new);
        let n = new_node(Velocity::Nodal, &a, &b, p_new);
        assert_eq!(m.x, n.x);
        // v_material - v_nodal = -(1 - xi) d p_dot_a
        let gap = m.v - n.v + d * ((1.0 - xi) * a.pd);
        assert!(gap.norm() <= 1e-15, "{gap}");
        assert!((m.v - n.v).norm() > 1e-3);
    }
}
