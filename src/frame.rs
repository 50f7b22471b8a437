//! Frames and attitude kinematics (MODEL.md section 2): the Z-Y-X Euler angles
//! `(phi, theta, psi)` with the constant `R0` that moves the initial attitude off the
//! Z-Y-X singularity.

use crate::scalar::Real;
use nalgebra::{Matrix3, Vector3};

/// Columns: the body axes in G at t = 0 (`Z_b = X_g`, `Y_b = -Y_g`, `X_b = Z_g`).
pub fn r0() -> Matrix3<f64> {
    Matrix3::new(0.0, 0.0, 1.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0)
}

pub fn skew<T: Real>(v: &Vector3<T>) -> Matrix3<T> {
    let z = T::zero();
    Matrix3::new(z, -v[2], v[1], v[2], z, -v[0], -v[1], v[0], z)
}

fn lift<T: Real>(m: &Matrix3<f64>) -> Matrix3<T> {
    m.map(T::c)
}

/// Z-Y-X angles with their sines and cosines: every matrix of one attitude from one
/// evaluation of the trigonometric functions (a stage residual needs the attitude matrix, `J`,
/// `J1` and `d J1 / dt` of the same angles, and the attitude once per tether).
#[derive(Debug, Clone, Copy)]
pub struct Euler<T> {
    /// `(phi, theta, psi)`.
    pub angles: Vector3<T>,
    sf: T,
    cf: T,
    st: T,
    ct: T,
    sp: T,
    cp: T,
}

impl<T: Real> Euler<T> {
    pub fn new(e: &Vector3<T>) -> Self {
        Self {
            angles: *e,
            sf: e[0].sin(),
            cf: e[0].cos(),
            st: e[1].sin(),
            ct: e[1].cos(),
            sp: e[2].sin(),
            cp: e[2].cos(),
        }
    }

    /// `Rz(psi) Ry(theta) Rx(phi)`.
    pub fn rot_zyx(&self) -> Matrix3<T> {
        let Self {
            sf,
            cf,
            st,
            ct,
            sp,
            cp,
            ..
        } = *self;
        Matrix3::new(
            cp * ct,
            cp * st * sf - sp * cf,
            cp * st * cf + sp * sf,
            sp * ct,
            sp * st * sf + cp * cf,
            sp * st * cf - cp * sf,
            -st,
            ct * sf,
            ct * cf,
        )
    }

    /// `T_b2g = R0 Rz(psi) Ry(theta) Rx(phi)`: body components to G components.
    pub fn body_to_global(&self) -> Matrix3<T> {
        lift::<T>(&r0()) * self.rot_zyx()
    }

    /// `J(theta)`: Euler-angle rates from body rates, `theta_dot = J omega`.
    pub fn euler_rates(&self) -> Matrix3<T> {
        let Self { sf, cf, st, ct, .. } = *self;
        let (z, o) = (T::zero(), T::one());
        Matrix3::new(
            o,
            sf * st / ct,
            cf * st / ct,
            z,
            cf,
            -sf,
            z,
            sf / ct,
            cf / ct,
        )
    }

    /// `J1 = J^-1`: body rates from Euler-angle rates, `omega = J1 theta_dot`.
    pub fn body_rates(&self) -> Matrix3<T> {
        let Self { sf, cf, st, ct, .. } = *self;
        let (z, o) = (T::zero(), T::one());
        Matrix3::new(o, z, -st, z, cf, sf * ct, z, -sf, cf * ct)
    }

    /// `d J1 / dt` along the Euler-angle rate `ed`.
    pub fn body_rates_dot(&self, ed: &Vector3<T>) -> Matrix3<T> {
        let Self { sf, cf, st, ct, .. } = *self;
        let z = T::zero();
        let d_phi = Matrix3::new(z, z, z, z, -sf, cf * ct, z, -cf, -sf * ct);
        let d_theta = Matrix3::new(z, z, -ct, z, z, -sf * st, z, z, -cf * st);
        d_phi * ed[0] + d_theta * ed[1]
    }
}

/// `Rz(psi) Ry(theta) Rx(phi)`.
pub fn rot_zyx<T: Real>(e: &Vector3<T>) -> Matrix3<T> {
    Euler::new(e).rot_zyx()
}

/// `T_b2g = R0 Rz(psi) Ry(theta) Rx(phi)`: body components to G components.
pub fn body_to_global<T: Real>(e: &Vector3<T>) -> Matrix3<T> {
    Euler::new(e).body_to_global()
}

/// `J(theta)`: Euler-angle rates from body rates, `theta_dot = J omega`.
pub fn euler_rates<T: Real>(e: &Vector3<T>) -> Matrix3<T> {
    Euler::new(e).euler_rates()
}

/// `J1 = J^-1`: body rates from Euler-angle rates, `omega = J1 theta_dot`.
pub fn body_rates<T: Real>(e: &Vector3<T>) -> Matrix3<T> {
    Euler::new(e).body_rates()
}

/// `d J1 / dt` along the Euler-angle rate `ed`.
pub fn body_rates_dot<T: Real>(e: &Vector3<T>, ed: &Vector3<T>) -> Matrix3<T> {
    Euler::new(e).body_rates_dot(ed)
}

/// Z-Y-X angles of a rotation `R = Rz Ry Rx`, with the yaw unwrapped to lie near `yaw_hint`.
pub fn zyx_angles(r: &Matrix3<f64>, yaw_hint: f64) -> Vector3<f64> {
    let theta = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
    let phi = r[(2, 1)].atan2(r[(2, 2)]);
    let mut psi = r[(1, 0)].atan2(r[(0, 0)]);
    let turns = ((yaw_hint - psi) / std::f64::consts::TAU).round();
    psi += turns * std::f64::consts::TAU;
    Vector3::new(phi, theta, psi)
}

/// Rotation `exp(S(w) t)` (Rodrigues).
pub fn exp_rotation(w: &Vector3<f64>, t: f64) -> Matrix3<f64> {
    let angle = w.norm() * t;
    if angle.abs() < 1e-300 {
        return Matrix3::identity();
    }
    let k = skew(&(w / w.norm()));
    Matrix3::identity() + k * angle.sin() + k * k * (1.0 - angle.cos())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn euler_rate_matrices_are_inverse() {
        let e = Vector3::new(0.3, -0.4, 2.0);
        let p = euler_rates(&e) * body_rates(&e);
        assert_relative_eq!(p, Matrix3::identity(), epsilon = 1e-14);
    }

    #[test]
    fn rotation_rate_matches_body_rate() {
        // d/dt T_b2g = T_b2g S(omega) when theta_dot = J omega.
        let e = Vector3::new(0.2, 0.1, -0.7);
        let w = Vector3::new(0.3, -0.2, 0.5);
        let ed = euler_rates(&e) * w;
        let h = 1e-6;
        let td = (body_to_global(&(e + ed * h)) - body_to_global(&(e - ed * h))) / (2.0 * h);
        assert_relative_eq!(td, body_to_global(&e) * skew(&w), epsilon = 1e-9);
    }

    #[test]
    fn body_rates_dot_matches_finite_difference() {
        let e = Vector3::new(0.2, 0.1, -0.7);
        let ed = Vector3::new(0.3, -0.2, 0.5);
        let h = 1e-6;
        let fd = (body_rates(&(e + ed * h)) - body_rates(&(e - ed * h))) / (2.0 * h);
        assert_relative_eq!(fd, body_rates_dot(&e, &ed), epsilon = 1e-9);
    }

    #[test]
    fn zyx_angles_round_trip() {
        let e = Vector3::new(0.2, -0.3, 1.0 + 4.0 * std::f64::consts::TAU);
        let back = zyx_angles(&rot_zyx(&e), e[2] + 0.1);
        assert_relative_eq!(back, e, epsilon = 1e-12);
    }
}
