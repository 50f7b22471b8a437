//! The hub: a 6-DOF rigid cylinder with Z-Y-X Euler-angle attitude (MODEL.md section 5).

use crate::frame::{Euler, body_to_global};
use crate::scalar::Real;
use nalgebra::{Matrix3, Vector3};

/// Hub state offsets inside the state vector `Z`.
pub const POS: usize = 0;
pub const VEL: usize = 3;
pub const ATT: usize = 6;
pub const RATE: usize = 9;
/// Number of hub states.
pub const N: usize = 12;

#[derive(Debug, Clone, Copy)]
pub struct Cylinder {
    /// Initial mass (kg); the current mass follows the deployed tether (paper Eq. 18).
    pub mass: f64,
    pub radius: f64,
    pub height: f64,
}

impl Cylinder {
    /// Principal moments `(I_x, I_y, I_z)` of a solid cylinder of mass `m`.
    pub fn inertia(&self, m: f64) -> Vector3<f64> {
        let ix = m * (3.0 * self.radius * self.radius + self.height * self.height) / 12.0;
        Vector3::new(ix, ix, 0.5 * m * self.radius * self.radius)
    }
}

/// Rotational rows without external torques: `theta` kinematics and Euler's equations,
/// `(K_theta - J omega, H K_omega + omega x (H omega))`.
pub fn rotation_rows<T: Real>(
    inertia: &Vector3<f64>,
    att: &Euler<T>,
    rate: &Vector3<T>,
    k_att: &Vector3<f64>,
    k_rate: &Vector3<f64>,
) -> (Vector3<T>, Vector3<T>) {
    let kin = k_att.map(T::c) - att.euler_rates() * rate;
    let h = inertia.map(T::c);
    let hw = rate.component_mul(&h);
    let dyn_ = k_rate.component_mul(inertia).map(T::c) + rate.cross(&hw);
    (kin, dyn_)
}

/// Attitude matrix of the hub (body to G).
pub fn attitude<T: Real>(att: &Vector3<T>) -> Matrix3<T> {
    body_to_global(att)
}
