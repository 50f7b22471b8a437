//! PD computed-torque spin controller (MODEL.md section 8, paper Eqs. 29-36 corrected):
//! `M_c = J^T [ -K_D (theta_dot - theta_dot_d) - K_P (theta - theta_d) + Mt theta_dd_d
//! + Nt theta_dot_d ] - M_g`, about a desired constant body rate.

use crate::frame::{Euler, exp_rotation, skew, zyx_angles};
use crate::scalar::Real;
use nalgebra::{Matrix3, Vector3};
use std::sync::Mutex;

#[derive(Debug, Clone, Copy)]
pub struct Controller {
    /// Desired body rate (rad/s), constant in the body frame.
    pub omega_d: Vector3<f64>,
    pub kp: f64,
    pub kd: f64,
    /// `false`: `M_c = 0` (closed system).
    pub enabled: bool,
    /// The sail angle (rad): the desired attitude, as the initial one, turned by it about
    /// body x, the orbit normal at t = 0 (`spin.sail_angle_deg`).
    pub sail_angle: f64,
    /// The rate (rad/s) at which the desired attitude turns about the orbit normal on top of
    /// `omega_d`: the orbit's rate to hold the sail angle against the turning Sun line
    /// (`spin.hold = "sunline"`), 0 to hold it in inertial axes.
    pub hold_rate: f64,
}

/// Desired Euler angles, rates and accelerations at time `t`.
#[derive(Debug, Clone, Copy)]
pub struct Desired {
    pub angles: Vector3<f64>,
    pub rates: Vector3<f64>,
    pub accels: Vector3<f64>,
}

/// The last two [`Controller::desired`] values. A step evaluates its residual at the same two
/// stage times at least twice, and the closed form costs eight trigonometric functions (a
/// few per cent of a step of the paper's sails, BENCHMARKS.md); the values are the same bits.
#[derive(Debug, Default)]
pub struct DesiredMemo(Mutex<[Option<(Key, Desired)>; 2]>);

/// `t` and `omega_d`, bit for bit.
type Key = (u64, [u64; 3]);

impl Clone for DesiredMemo {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl DesiredMemo {
    pub fn desired(&self, c: &Controller, t: f64) -> Desired {
        let key = (t.to_bits(), [0, 1, 2].map(|i| c.omega_d[i].to_bits()));
        // A panic elsewhere cannot leave a wrong value here: entries are written whole.
        let mut last = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, d)) = last.iter().flatten().find(|(k, _)| *k == key) {
            return *d;
        }
        let d = c.desired(t);
        last[1] = last[0];
        last[0] = Some((key, d));
        d
    }
}

impl Controller {
    /// Closed form: `Rz Ry Rx (theta_d) = Rx(delta + n_h t) exp(S(omega_d) t)` from
    /// `theta_d(0) = (delta, 0, 0)`, `delta` the sail angle and `n_h` the hold rate about body
    /// x at t = 0 (the orbit normal), yaw unwrapped.
    ///
    /// With a hold rate the body rate is `omega = omega_d + n_h R^T x` (the turn about the
    /// orbit normal, fixed in inertial axes, seen in body axes), and `d omega/dt = -n_h omega x
    /// R^T x = omega x omega_d`.
    pub fn desired(&self, t: f64) -> Desired {
        let spin = exp_rotation(&self.omega_d, t);
        let roll = self.sail_angle + self.hold_rate * t;
        let rot = if roll == 0.0 {
            spin
        } else {
            nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), roll).into_inner() * spin
        };
        let angles = zyx_angles(&rot, self.omega_d[2] * t);
        let e = Euler::new(&angles);
        let j = e.euler_rates();
        let (omega, omega_dot) = if self.hold_rate == 0.0 {
            (self.omega_d, Vector3::zeros())
        } else {
            let omega = self.omega_d + rot.transpose() * Vector3::x() * self.hold_rate;
            (omega, omega.cross(&self.omega_d))
        };
        let rates = j * omega;
        // d/dt J = -J (d/dt J1) J
        let jdot = -j * e.body_rates_dot(&rates) * j;
        Desired {
            angles,
            rates,
            accels: if self.hold_rate == 0.0 {
                jdot * omega
            } else {
                jdot * omega + j * omega_dot
            },
        }
    }

    /// The desired body rate at `t = 0`, where the hub starts (rad/s): `omega_d`, plus the
    /// hold rate about the orbit normal (body x).
    pub fn initial_rate(&self) -> Vector3<f64> {
        if self.hold_rate == 0.0 {
            self.omega_d
        } else {
            self.omega_d + Vector3::x() * self.hold_rate
        }
    }

    /// `M_c + M_g`: the torque the controller makes the hub feel in total (body axes).
    pub fn total_torque<T: Real>(
        &self,
        des: &Desired,
        inertia: &Vector3<f64>,
        att: &Euler<T>,
        rate: &Vector3<T>,
    ) -> Vector3<T> {
        let j = att.euler_rates();
        let j1 = att.body_rates();
        let ed = j * rate;
        let h = Matrix3::from_diagonal(&inertia.map(T::c));
        let mt = j1.transpose() * h * j1;
        let nt = j1.transpose() * h * att.body_rates_dot(&ed)
            + j1.transpose() * skew(&(j1 * ed)) * h * j1;
        let q = -(ed - des.rates.map(T::c)) * T::c(self.kd)
            - (att.angles - des.angles.map(T::c)) * T::c(self.kp)
            + mt * des.accels.map(T::c)
            + nt * des.rates.map(T::c);
        j.transpose() * q
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn desired_trajectory_satisfies_its_kinematics() {
        for sail_angle in [0.0, 35f64.to_radians(), -60f64.to_radians()] {
            let c = Controller {
                omega_d: Vector3::new(2e-7, 0.0, 0.48f64.to_radians()),
                kp: 1e6,
                kd: 1e6,
                enabled: true,
                sail_angle,
                hold_rate: 0.0,
            };
            for t in [0.0, 10.0, 400.0, 749.0, 2000.0] {
                let h = 1e-3;
                let (a, b, m) = (c.desired(t - h), c.desired(t + h), c.desired(t));
                assert_relative_eq!((b.angles - a.angles) / (2.0 * h), m.rates, epsilon = 1e-9);
                assert_relative_eq!((b.rates - a.rates) / (2.0 * h), m.accels, epsilon = 1e-9);
            }
        }
    }

    #[test]
    fn a_sunline_hold_turns_the_desired_spin_axis_with_the_sun_line() {
        // The Sun line is +X_g at t = 0 and turns about +Z_g at the orbit's rate n.
        let n = 2e-3;
        let delta = 35f64.to_radians();
        let c = Controller {
            omega_d: Vector3::new(0.0, 0.0, 0.48f64.to_radians()),
            kp: 1e6,
            kd: 1e6,
            enabled: true,
            sail_angle: delta,
            hold_rate: n,
        };
        for t in [0.0, 10.0, 400.0, 749.0] {
            let d = c.desired(t);
            let axis = crate::frame::body_to_global(&d.angles)
                .column(2)
                .into_owned();
            let a = delta + n * t;
            assert_relative_eq!(axis, Vector3::new(a.cos(), a.sin(), 0.0), epsilon = 1e-12);
            // The Euler rates and accelerations are the derivatives of the angles and rates.
            let h = 1e-3;
            let (lo, hi) = (c.desired(t - h), c.desired(t + h));
            assert_relative_eq!((hi.angles - lo.angles) / (2.0 * h), d.rates, epsilon = 1e-8);
            assert_relative_eq!((hi.rates - lo.rates) / (2.0 * h), d.accels, epsilon = 1e-8);
        }
        assert_relative_eq!(c.initial_rate(), Vector3::new(n, 0.0, 0.48f64.to_radians()));
    }

    #[test]
    fn the_sail_angle_turns_the_desired_spin_axis_towards_the_orbital_motion() {
        // At t = 0 the Sun line is +X_g and the orbital motion +Y_g (frame::r0).
        let delta = 35f64.to_radians();
        let c = Controller {
            omega_d: Vector3::new(2e-7, 0.0, 0.48f64.to_radians()),
            kp: 1e6,
            kd: 1e6,
            enabled: true,
            sail_angle: delta,
            hold_rate: 0.0,
        };
        let d = c.desired(0.0);
        let axis = crate::frame::body_to_global(&d.angles)
            .column(2)
            .into_owned();
        assert_relative_eq!(
            axis,
            Vector3::new(delta.cos(), delta.sin(), 0.0),
            epsilon = 1e-15
        );
    }

    #[test]
    fn on_track_the_torque_is_the_rigid_body_torque() {
        // theta = theta_d, omega = omega_d: M = H omega_dot_d + omega x (H omega) = omega x (H omega).
        let c = Controller {
            omega_d: Vector3::new(0.01, -0.02, 0.3),
            kp: 1e6,
            kd: 1e6,
            enabled: true,
            sail_angle: 0.0,
            hold_rate: 0.0,
        };
        let inertia = Vector3::new(533.3, 533.3, 800.0);
        let d = c.desired(37.0);
        let m = c.total_torque(&d, &inertia, &Euler::new(&d.angles), &c.omega_d);
        let expect = c.omega_d.cross(&c.omega_d.component_mul(&inertia));
        assert_relative_eq!(m, expect, epsilon = 1e-9);
    }

    #[test]
    fn the_memo_gives_the_closed_forms_bits_for_every_time_and_rate() {
        let mut c = Controller {
            omega_d: Vector3::new(2e-7, 0.0, 0.48f64.to_radians()),
            kp: 1e6,
            kd: 1e6,
            enabled: true,
            sail_angle: 0.0,
            hold_rate: 0.0,
        };
        let memo = DesiredMemo::default();
        let bits =
            |d: Desired| [d.angles, d.rates, d.accels].map(|v| [0, 1, 2].map(|i| v[i].to_bits()));
        // Two stage times over and over, a third, then the first two with another rate.
        let times = [10.1, 10.4, 10.1, 10.4, 10.1, 10.7, 10.1, 10.4];
        for (n, &t) in times.iter().enumerate() {
            if n == 6 {
                c.omega_d[2] *= 1.5;
            }
            assert_eq!(
                bits(memo.desired(&c, t)),
                bits(c.desired(t)),
                "call {n} at {t}"
            );
        }
        // A copy starts empty and agrees too.
        assert_eq!(bits(memo.clone().desired(&c, 10.1)), bits(c.desired(10.1)));
    }
}
