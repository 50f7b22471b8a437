//! The couplings of MODEL.md section 6, at velocity level.
//!
//! `C_1` (anchor): `X_s + T_b2g X_anc - x_1 = 0`, differentiated:
//! `V_s + T_b2g (omega x X_anc) - x_dot_1 = 0`. Its reaction on the hub attitude is the body
//! torque `X_anc x (T_g2b lambda_1)` (in `M a + G^T lambda = F` form), not the paper's
//! `C_1,theta^T lambda_1`. `C_2`, `C_3` fix the material coordinates: `p_dot_1 = -v_deploy`,
//! `p_dot_i = 0`.

use crate::scalar::Real;
use nalgebra::{Matrix3, Vector3};

/// Inertial velocity of the anchor point relative to the hub centre, `T_b2g (omega x X_anc)`;
/// `tb2g` is the hub's attitude matrix ([`crate::hub::attitude`]).
pub fn anchor_velocity<T: Real>(
    anchor: &Vector3<f64>,
    tb2g: &Matrix3<T>,
    rate: &Vector3<T>,
) -> Vector3<T> {
    tb2g * rate.cross(&anchor.map(T::c))
}

/// `G_omega^T lambda_1 = X_anc x (T_g2b lambda_1)`, the anchor reaction's term in the
/// `omega` rows.
pub fn anchor_torque<T: Real>(
    anchor: &Vector3<f64>,
    tb2g: &Matrix3<T>,
    lam: &Vector3<T>,
) -> Vector3<T> {
    anchor.map(T::c).cross(&(tb2g.transpose() * lam))
}
