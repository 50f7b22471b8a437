//! Solar gravity in Encke form (MODEL.md section 2): every position is relative to an exact
//! circular reference orbit `O_r(t)`, and gravity enters as the differential acceleration
//! `dg(x) = g(O_r + x) - g(O_r)`, evaluated without cancellation (Battin's `f(q)`).

use crate::scalar::{Field, Real};
use nalgebra::Vector3;

pub const AU_M: f64 = 1.495978707e11;

#[derive(Debug, Clone, Copy)]
pub struct Orbit {
    pub radius_m: f64,
    pub mu: f64,
    /// `false`: no solar gravity at all (the reference orbit still moves; it is unobservable).
    pub gravity: bool,
}

impl Orbit {
    pub fn rate(&self) -> f64 {
        (self.mu / self.radius_m.powi(3)).sqrt()
    }

    /// Heliocentric position of the reference point at time `t` (circular orbit about `+Z_g`).
    pub fn reference(&self, t: f64) -> Vector3<f64> {
        let a = self.rate() * t;
        Vector3::new(a.cos(), a.sin(), 0.0) * self.radius_m
    }

    /// Differential gravity `g(O_r + x) - g(O_r)` at relative position `x`.
    pub fn differential<T: Field>(&self, o_r: &Vector3<f64>, x: &Vector3<T>) -> Vector3<T> {
        if !self.gravity {
            return Vector3::zeros();
        }
        let o = o_r.map(T::c);
        let r2 = o_r.norm_squared();
        let q = x.dot(&(x + o * T::c(2.0))) / T::c(r2);
        // sqrt instead of powf(1.5): the same numbers, a third of the cost.
        let q1 = T::one() + q;
        let f = q * (T::c(3.0) + q * T::c(3.0) + q * q) / (T::one() + q1 * q1.sqrt());
        let big = x + o;
        let r2 = big.dot(&big);
        let r3 = r2 * r2.sqrt();
        -(x - o * f) * (T::c(self.mu) / r3)
    }

    /// Potential per unit mass of the differential gravity,
    /// `U(x) = -mu/|O_r + x| + mu/|O_r| - mu x.O_r/|O_r|^3` (`dg = -grad U`, `U(0) = 0`),
    /// without cancellation: with
    /// `q = x.(x + 2 O_r)/R^2` and `s = sqrt(1 + q)`,
    /// `U = mu/R^3 [|x|^2/(s (1 + s)) - (x.O_r) q (s + 2)/(s (1 + s)^2)]`,
    /// which tends to the tidal `mu/(2 R^3) (|x|^2 - 3 (x.u)^2)` for small `x`. 0 without
    /// gravity.
    pub fn potential(&self, o_r: &Vector3<f64>, x: &Vector3<f64>) -> f64 {
        if !self.gravity {
            return 0.0;
        }
        let r2 = o_r.norm_squared();
        let xo = x.dot(o_r);
        let q = (x.norm_squared() + 2.0 * xo) / r2;
        let s = (1.0 + q).sqrt();
        let k = self.mu / (r2 * r2.sqrt());
        k * (x.norm_squared() / (s * (1.0 + s)) - xo * q * (s + 2.0) / (s * (1.0 + s) * (1.0 + s)))
    }

    /// Potential of a rigid body's orientation in the gravity gradient, whose torque is
    /// [`Self::gradient_torque`]: `3 mu/(2 r^3) r_b^T H r_b` (`r_b` the unit vector to the body in
    /// body axes).
    pub fn gradient_potential(
        &self,
        o_r: &Vector3<f64>,
        x: &Vector3<f64>,
        g2b: &nalgebra::Matrix3<f64>,
        inertia: &Vector3<f64>,
    ) -> f64 {
        if !self.gravity {
            return 0.0;
        }
        let big = x + o_r;
        let r = big.norm();
        let rb = g2b * big / r;
        1.5 * self.mu / (r * r * r) * rb.dot(&rb.component_mul(inertia))
    }

    /// Gravity-gradient torque on a rigid body (body axes), paper's `M_g`.
    pub fn gradient_torque<T: Real>(
        &self,
        o_r: &Vector3<f64>,
        x: &Vector3<T>,
        g2b: &nalgebra::Matrix3<T>,
        inertia: &Vector3<T>,
    ) -> Vector3<T> {
        if !self.gravity {
            return Vector3::zeros();
        }
        let big = x + o_r.map(T::c);
        let r = big.dot(&big).sqrt();
        let rb = g2b * big / r;
        let hr = Vector3::new(inertia[0] * rb[0], inertia[1] * rb[1], inertia[2] * rb[2]);
        rb.cross(&hr) * (T::c(3.0 * self.mu) / (r * r * r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differential_gravity_matches_direct_difference_where_that_is_accurate() {
        // At a large offset the naive difference is accurate enough to check signs and size.
        let orbit = Orbit {
            radius_m: AU_M,
            mu: 1.3271244e20,
            gravity: true,
        };
        let o = orbit.reference(1234.0);
        let x = Vector3::new(3.0e7, -2.0e7, 1.0e7);
        let g = |p: Vector3<f64>| -p * orbit.mu / p.norm().powi(3);
        let direct = g(o + x) - g(o);
        let enc = orbit.differential(&o, &x);
        assert!((enc - direct).norm() <= 1e-6 * direct.norm());
    }

    #[test]
    fn the_potential_is_minus_the_antiderivative_of_the_differential_gravity() {
        // Close to the Sun (tidal terms large) and at 1 AU (no cancellation noise allowed).
        for radius in [0.003 * AU_M, AU_M] {
            let orbit = Orbit {
                radius_m: radius,
                mu: 1.3271244e20,
                gravity: true,
            };
            let o = orbit.reference(321.0);
            let x = Vector3::new(150.0, -80.0, 30.0);
            let h = 1e-3;
            let g = orbit.differential(&o, &x);
            for i in 0..3 {
                let mut e = Vector3::zeros();
                e[i] = h;
                let du =
                    (orbit.potential(&o, &(x + e)) - orbit.potential(&o, &(x - e))) / (2.0 * h);
                assert!(
                    (du + g[i]).abs() <= 1e-6 * g.norm(),
                    "{i}: {du} vs {}",
                    g[i]
                );
            }
            let u = o / o.norm();
            let tidal =
                orbit.mu / (2.0 * radius.powi(3)) * (x.norm_squared() - 3.0 * x.dot(&u).powi(2));
            assert!((orbit.potential(&o, &x) - tidal).abs() <= 1e-5 * tidal.abs());
        }
    }

    #[test]
    fn differential_gravity_is_linear_tidal_field_for_small_offsets() {
        // For |x| << R, dg = mu/R^3 (3 (x.u) u - x): the tidal field, no cancellation noise.
        let orbit = Orbit {
            radius_m: AU_M,
            mu: 1.3271244e20,
            gravity: true,
        };
        let o = orbit.reference(0.0);
        let u = o / o.norm();
        let x = Vector3::new(12.0, 3.0, -4.0);
        let tidal = (u * (3.0 * x.dot(&u)) - x) * (orbit.mu / AU_M.powi(3));
        let enc = orbit.differential(&o, &x);
        assert!((enc - tidal).norm() <= 1e-9 * tidal.norm());
    }
}
