//! Solar gravity in Encke form (MODEL.md section 2): every position is relative to a
//! reference orbit `O_r(t)` known in closed form (a Kepler orbit), and gravity enters as the
//! differential acceleration `dg(x) = g(O_r + x) - g(O_r)`, evaluated without cancellation
//! (Battin's `f(q)`). The reference is the case's orbit until thrust has moved the sail far
//! from it; then [`Orbit::rectify`] re-bases it on the osculating orbit of the sail's centre
//! of mass, so that the stored positions stay small and keep their resolution.

use crate::scalar::{Field, Real};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

pub const AU_M: f64 = 1.495978707e11;

/// Rectify when the centre of mass is this far from the reference (m; `orbit.rectify_m`'s
/// default). There a stored position is resolved to 1.5e-11 m, six orders below the elastic
/// stretch of an element (~3e-5 m), and the E-sail density taken at the reference distance
/// is off by under 1.4e-6.
pub const DEFAULT_RECTIFY_M: f64 = 1.0e5;

/// The path of a reference orbit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Path {
    /// Circular about `+Z_g` through `(radius_m, 0, 0)` at `t = 0` (the paper's orbit), by
    /// its own closed form.
    Circular { radius_m: f64 },
    /// A bound Kepler orbit through a state at an epoch.
    Kepler(Kepler),
}

/// A bound (`e < 1`) Kepler orbit given by its state at an epoch, propagated by the `f` and
/// `g` functions of the eccentric-anomaly difference (Battin 4.6), which have no singularity
/// at `e = 0`: a nearly circular orbit (every rectification of the paper's) is as accurate as
/// any other.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kepler {
    pub epoch_s: f64,
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    mu: f64,
    /// Semi-major axis, mean motion, `|r0|`, `sigma0/sqrt(a) = e sin E0`,
    /// `1 - r0/a = e cos E0` and `e`.
    a: f64,
    n: f64,
    r0: f64,
    es: f64,
    ec: f64,
    e: f64,
}

/// A reference orbit's epoch state, as a checkpoint keeps it: `[t, x, y, z, vx, vy, vz]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Epoch(pub [f64; 7]);

impl Kepler {
    /// The orbit through `position`, `velocity` (heliocentric, m and m/s) at `epoch_s`; `None`
    /// if that state is not bound.
    pub fn new(
        mu: f64,
        epoch_s: f64,
        position: Vector3<f64>,
        velocity: Vector3<f64>,
    ) -> Option<Self> {
        let inv_a = 2.0 / position.norm() - velocity.norm_squared() / mu;
        Self::with_axis(mu, epoch_s, position, velocity, 1.0 / inv_a)
    }

    /// [`Self::new`] with the semi-major axis given: from elements, `a` is exact, where
    /// `2/r - v^2/mu` would lose digits at high eccentricity (20x at e = 0.9 from perihelion:
    /// centimetres a year).
    fn with_axis(
        mu: f64,
        epoch_s: f64,
        position: Vector3<f64>,
        velocity: Vector3<f64>,
        a: f64,
    ) -> Option<Self> {
        let r0 = position.norm();
        let finite = a.is_finite() && r0.is_finite() && velocity.iter().all(|v| v.is_finite());
        if !(a > 0.0 && finite) {
            return None;
        }
        let inv_a = 1.0 / a;
        let es = position.dot(&velocity) / (mu * a).sqrt();
        let ec = 1.0 - r0 / a;
        Some(Self {
            epoch_s,
            position,
            velocity,
            mu,
            a,
            n: (mu * inv_a * inv_a * inv_a).sqrt(),
            r0,
            es,
            ec,
            e: es.hypot(ec),
        })
    }

    /// The orbit of semi-major axis `a`, eccentricity `e < 1`, about `+Z_g`, at true anomaly
    /// `nu` (rad) on `+X_g` at `t = 0`: the perihelion lies `nu` behind `+X_g`.
    pub fn from_elements(mu: f64, a: f64, e: f64, nu: f64) -> Option<Self> {
        let p = a * (1.0 - e * e);
        let r = p / (1.0 + e * nu.cos());
        let h = (mu / p).sqrt();
        Self::with_axis(
            mu,
            0.0,
            Vector3::new(r, 0.0, 0.0),
            Vector3::new(h * e * nu.sin(), h * (1.0 + e * nu.cos()), 0.0),
            a,
        )
    }

    pub fn from_epoch(mu: f64, epoch: &Epoch) -> Option<Self> {
        let s = epoch.0;
        Self::new(
            mu,
            s[0],
            Vector3::new(s[1], s[2], s[3]),
            Vector3::new(s[4], s[5], s[6]),
        )
    }

    pub fn epoch(&self) -> Epoch {
        let (r, v) = (self.position, self.velocity);
        Epoch([self.epoch_s, r.x, r.y, r.z, v.x, v.y, v.z])
    }

    pub fn semi_major_axis(&self) -> f64 {
        self.a
    }

    pub fn eccentricity(&self) -> f64 {
        self.e
    }

    pub fn mean_motion(&self) -> f64 {
        self.n
    }

    /// The eccentric-anomaly difference `psi` in `[0, 2 pi)` (whole revolutions dropped) that
    /// a mean-anomaly difference `m` in `[0, 2 pi)` gives: the root of Kepler's equation
    /// `psi + e sin E0 (1 - cos psi) - e cos E0 sin psi = m`, whose left side rises with slope
    /// `r/a >= 1 - e > 0` and lies within `2e` of `psi`: Newton from `m`, kept inside that
    /// bracket by bisection where it would leave it, converges for every `e < 1`.
    fn anomaly(&self, m: f64) -> f64 {
        let (es, ec) = (self.es, self.ec);
        let (mut lo, mut hi) = (m - 2.0 * self.e, m + 2.0 * self.e);
        let mut psi = m;
        for _ in 0..200 {
            let (s, c) = psi.sin_cos();
            let f = psi + es * (1.0 - c) - ec * s - m;
            if f > 0.0 {
                hi = psi;
            } else {
                lo = psi;
            }
            let step = f / (1.0 + es * s - ec * c);
            let mut next = psi - step;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            let done = (next - psi).abs() <= 4.0 * f64::EPSILON * psi.abs().max(1.0);
            psi = next;
            if done || hi - lo <= 4.0 * f64::EPSILON * psi.abs().max(1.0) {
                break;
            }
        }
        psi
    }

    /// Heliocentric position and velocity at `t`.
    pub fn state(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let dt = t - self.epoch_s;
        if dt == 0.0 {
            return (self.position, self.velocity);
        }
        let tau = std::f64::consts::TAU;
        let m = (self.n * dt).rem_euclid(tau);
        let psi = self.anomaly(m);
        let (s, c) = psi.sin_cos();
        // 1 - cos psi without cancellation for small psi.
        let h = 0.5 * psi;
        let one_c = 2.0 * h.sin() * h.sin();
        let a = self.a;
        let r = a * (1.0 - self.ec * c + self.es * s);
        let f = 1.0 - a / self.r0 * one_c;
        // g = dt - (dE - sin dE)/n, written with Kepler's equation so that it does not cancel.
        let g = (self.es * one_c + self.r0 / a * s) / self.n;
        let fdot = -(self.mu * a).sqrt() * s / (r * self.r0);
        let gdot = 1.0 - a / r * one_c;
        (
            self.position * f + self.velocity * g,
            self.position * fdot + self.velocity * gdot,
        )
    }
}

impl Path {
    /// Heliocentric position and velocity at `t`.
    pub fn state(&self, mu: f64, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            Path::Circular { radius_m } => {
                let o = circular(*radius_m, mu, t);
                let n = (mu / radius_m.powi(3)).sqrt();
                (o, Vector3::new(-o.y, o.x, 0.0) * n)
            }
            Path::Kepler(k) => k.state(t),
        }
    }

    pub fn position(&self, mu: f64, t: f64) -> Vector3<f64> {
        match self {
            Path::Circular { radius_m } => circular(*radius_m, mu, t),
            Path::Kepler(k) => k.state(t).0,
        }
    }

    /// Mean motion (rad/s).
    pub fn mean_motion(&self, mu: f64) -> f64 {
        match self {
            Path::Circular { radius_m } => (mu / radius_m.powi(3)).sqrt(),
            Path::Kepler(k) => k.mean_motion(),
        }
    }
}

fn circular(radius_m: f64, mu: f64, t: f64) -> Vector3<f64> {
    let a = (mu / radius_m.powi(3)).sqrt() * t;
    Vector3::new(a.cos(), a.sin(), 0.0) * radius_m
}

#[derive(Debug, Clone, Copy)]
pub struct Orbit {
    pub mu: f64,
    /// `false`: no solar gravity at all (the reference orbit still moves; it is unobservable).
    pub gravity: bool,
    /// The Encke reference every stored position is relative to.
    pub path: Path,
    /// The case's own orbit, which the outputs stay relative to: `path` until the first
    /// rectification.
    pub case_path: Path,
}

/// What a rectification did: the new reference minus the old at its epoch, which every
/// stored position and velocity loses.
#[derive(Debug, Clone, Copy)]
pub struct Shift {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
}

impl Orbit {
    /// The paper's circular orbit of radius `radius_m`.
    pub fn circular(radius_m: f64, mu: f64, gravity: bool) -> Self {
        let path = Path::Circular { radius_m };
        Self {
            mu,
            gravity,
            path,
            case_path: path,
        }
    }

    /// The orbit of semi-major axis `a`, eccentricity `e` in `[0, 1)`, at true anomaly `nu`
    /// (rad) on `+X_g` at `t = 0`; the circular orbit's own closed form when `e = 0`.
    pub fn elliptic(a: f64, e: f64, nu: f64, mu: f64, gravity: bool) -> Self {
        if e == 0.0 {
            return Self::circular(a, mu, gravity);
        }
        let path = Path::Kepler(
            Kepler::from_elements(mu, a, e, nu).expect("validated: a > 0 and 0 <= e < 1"),
        );
        Self {
            mu,
            gravity,
            path,
            case_path: path,
        }
    }

    /// The mean motion of the case's orbit (rad/s).
    pub fn rate(&self) -> f64 {
        self.case_path.mean_motion(self.mu)
    }

    /// Heliocentric position of the reference point at time `t`.
    pub fn reference(&self, t: f64) -> Vector3<f64> {
        self.path.position(self.mu, t)
    }

    /// Heliocentric position and velocity of the reference point at time `t`.
    pub fn state(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        self.path.state(self.mu, t)
    }

    /// Whether the reference is still the case's orbit.
    pub fn rectified(&self) -> bool {
        self.path != self.case_path
    }

    /// The current reference less the case's orbit at `t` (position, velocity): what turns a
    /// stored position into one relative to the case's orbit. `None` before the first
    /// rectification (nothing to add, and no rounding in the outputs).
    pub fn case_offset(&self, t: f64) -> Option<Shift> {
        if !self.rectified() {
            return None;
        }
        let (o, v) = self.state(t);
        let (o0, v0) = self.case_path.state(self.mu, t);
        Some(Shift {
            position: o - o0,
            velocity: v - v0,
        })
    }

    /// Re-base the reference at `t` on the osculating Kepler orbit of a body at `x`, `v`
    /// relative to the current one. Returns the shift that every stored position and velocity
    /// must lose: the new reference's epoch state less the old reference's, both as doubles,
    /// so that `O_new(t) + (x - shift)` is `O_old(t) + x` to round-off of `x` alone. `None`
    /// (nothing changed) if that orbit is not bound.
    pub fn rectify(&mut self, t: f64, x: &Vector3<f64>, v: &Vector3<f64>) -> Option<Shift> {
        let (o, ov) = self.state(t);
        let kepler = Kepler::new(self.mu, t, o + x, ov + v)?;
        self.path = Path::Kepler(kepler);
        Some(Shift {
            position: kepler.position - o,
            velocity: kepler.velocity - ov,
        })
    }

    /// The reference a checkpoint keeps: none while it is the case's orbit.
    pub fn epoch(&self) -> Option<Epoch> {
        match (self.rectified(), self.path) {
            (true, Path::Kepler(k)) => Some(k.epoch()),
            _ => None,
        }
    }

    /// Continue on a reference a checkpoint kept.
    pub fn restore(&mut self, epoch: Option<&Epoch>) -> Option<()> {
        self.path = match epoch {
            Some(e) => Path::Kepler(Kepler::from_epoch(self.mu, e)?),
            None => self.case_path,
        };
        Some(())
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
        let orbit = Orbit::circular(AU_M, 1.3271244e20, true);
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
            let orbit = Orbit::circular(radius, 1.3271244e20, true);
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

    const MU: f64 = 1.3271244e20;

    /// Kepler's orbit by the classical elements: `E - e sin E = M`, solved by bisection
    /// (nothing shared with [`Kepler::state`]), position in the orbit plane about `+Z_g`.
    fn classical(a: f64, e: f64, varpi: f64, m0: f64, t: f64) -> Vector3<f64> {
        let m = (m0 + (MU / a.powi(3)).sqrt() * t).rem_euclid(std::f64::consts::TAU);
        let (mut lo, mut hi) = (m - 1.0, m + 1.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid - e * mid.sin() > m {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let ea = 0.5 * (lo + hi);
        let (x, y) = (a * (ea.cos() - e), a * (1.0 - e * e).sqrt() * ea.sin());
        Vector3::new(
            x * varpi.cos() - y * varpi.sin(),
            x * varpi.sin() + y * varpi.cos(),
            0.0,
        )
    }

    #[test]
    fn a_kepler_orbit_is_its_closed_form_for_a_year_and_any_eccentricity() {
        let year = 365.25 * 86400.0;
        for e in [0.0, 1e-9, 0.0167, 0.3, 0.9, 0.99] {
            for nu in [0.0_f64, 2.0, -2.5] {
                let k = Kepler::from_elements(MU, AU_M, e, nu).unwrap();
                assert!((k.eccentricity() - e).abs() < 1e-12, "{e}");
                // Mean anomaly at t = 0 from the true anomaly; the perihelion `nu` behind +X.
                let ea0 = 2.0
                    * ((1.0 - e).sqrt() * (0.5 * nu).sin())
                        .atan2((1.0 + e).sqrt() * (0.5 * nu).cos());
                let m0 = ea0 - e * ea0.sin();
                let mut worst: f64 = 0.0;
                for i in 0..=97 {
                    let t = year * i as f64 / 97.0;
                    let want = classical(AU_M, e, -nu, m0, t);
                    worst = worst.max((k.state(t).0 - want).norm());
                }
                // 1 AU is resolved to 3e-5 m; the mean anomaly's round-off (1e-16 of a
                // revolution) is multiplied by the perihelion speed (420 km/s at e = 0.99).
                let tolerance = if e <= 0.3 { 1e-3 } else { 5e-3 };
                assert!(worst < tolerance, "e = {e}, nu = {nu}: {worst:e} m off");
            }
        }
    }

    #[test]
    fn a_kepler_orbit_keeps_its_energy_and_momentum_and_its_velocity_is_the_rate() {
        let k = Kepler::from_elements(MU, 1.2 * AU_M, 0.4, 1.0).unwrap();
        let (r0, v0) = k.state(0.0);
        let energy = |r: Vector3<f64>, v: Vector3<f64>| 0.5 * v.norm_squared() - MU / r.norm();
        let h0 = r0.cross(&v0);
        for t in [1.0, 1e5, 3e6, 1e7, 5e8] {
            let (r, v) = k.state(t);
            assert!((energy(r, v) / energy(r0, v0) - 1.0).abs() < 1e-13, "{t}");
            assert!((r.cross(&v) - h0).norm() < 1e-13 * h0.norm(), "{t}");
            let d = 1.0;
            let fd = (k.state(t + d).0 - k.state(t - d).0) / (2.0 * d);
            assert!((fd - v).norm() < 1e-8 * v.norm(), "{t}: {fd} {v}");
        }
        // At its epoch exactly the state it was given.
        assert_eq!(k.state(0.0), (k.position, k.velocity));
    }

    #[test]
    fn the_circular_path_is_the_closed_form_a_circular_kepler_orbit_gives() {
        let orbit = Orbit::elliptic(AU_M, 0.0, 0.7, MU, true);
        assert!(matches!(orbit.path, Path::Circular { .. }));
        let k = Kepler::from_elements(MU, AU_M, 0.0, 0.0).unwrap();
        for t in [0.0, 1e4, 1e6, 3e7] {
            let ((a, va), (b, vb)) = (orbit.state(t), k.state(t));
            assert!((a - b).norm() < 1e-3 && (va - vb).norm() < 1e-9, "{t}");
        }
    }

    #[test]
    fn rectifying_moves_the_reference_onto_the_body_and_keeps_its_absolute_state() {
        let mut orbit = Orbit::circular(AU_M, MU, true);
        let t = 5e6;
        let (o, ov) = orbit.state(t);
        let (x, v) = (
            Vector3::new(1.2e5, -3.0e4, 2.0e3),
            Vector3::new(0.3, 0.1, -0.02),
        );
        let shift = orbit.rectify(t, &x, &v).unwrap();
        assert!(orbit.rectified());
        // The body is now at the reference, to the round-off of 1 AU.
        let (o2, ov2) = orbit.state(t);
        assert!((x - shift.position).norm() < 1e-4);
        assert!((o2 + (x - shift.position) - (o + x)).norm() < 1e-4);
        assert!((ov2 + (v - shift.velocity) - (ov + v)).norm() < 1e-11);
        // And the reference moves on as the body's free orbit would (to round-off: `o` here
        // may take its sine and cosine by other instructions than inside `rectify`).
        let k = Kepler::new(MU, t, o + x, ov + v).unwrap();
        let ((a, va), (b, vb)) = (orbit.state(t + 1e6), k.state(t + 1e6));
        assert!((a - b).norm() < 1e-3 && (va - vb).norm() < 1e-10);
        // A checkpoint's epoch gives the same reference back, bit for bit.
        let mut again = Orbit::circular(AU_M, MU, true);
        again.restore(orbit.epoch().as_ref()).unwrap();
        assert_eq!(again.state(t + 123.0), orbit.state(t + 123.0));
        let offset = again.case_offset(t).unwrap();
        assert!((offset.position - shift.position).norm() < 1e-4);
        assert!(Orbit::circular(AU_M, MU, true).case_offset(t).is_none());
    }

    #[test]
    fn differential_gravity_is_linear_tidal_field_for_small_offsets() {
        // For |x| << R, dg = mu/R^3 (3 (x.u) u - x): the tidal field, no cancellation noise.
        let orbit = Orbit::circular(AU_M, 1.3271244e20, true);
        let o = orbit.reference(0.0);
        let u = o / o.norm();
        let x = Vector3::new(12.0, 3.0, -4.0);
        let tidal = (u * (3.0 * x.dot(&u)) - x) * (orbit.mu / AU_M.powi(3));
        let enc = orbit.differential(&o, &x);
        assert!((enc - tidal).norm() <= 1e-9 * tidal.norm());
    }
}
