//! The E-sail's own force (ESAIL.md): the solar wind's protons deflected by the electric
//! field around each positively charged tether push it, per unit deformed length,
//!
//! `f = C (w - (w.e) e)`, with `C = K max(0, V - V_w) sqrt(eps0 m_p n)` (Janhunen's
//! simplified law, `K = 0.18`) or a characteristic force per length scaled by the voltage
//! and the distance (`"sigma"`), `V_w = m_p u^2 / (2 e)` the voltage below which the wind is
//! not deflected, `w` the wind velocity, `e` the tether's unit tangent and `n = n_1AU (AU /
//! r)^2` the proton density.
//!
//! Only the wind perpendicular to the tether pushes, and the force is perpendicular to it.
//! On a straight element in a uniform wind the consistent nodal load is half the element's
//! force at each node, `F_e = C (lam w - (w.Delta) Delta / lam)` (`Delta = x_b - x_a`, `lam
//! = |Delta|`), and none on the material coordinates (their rows are along `e`). Its tangent
//! `dF_e/dDelta = C [w e^T - e w^T - (w.e)(I - e e^T)]` is not symmetric (a follower load):
//! the model takes it with dual numbers, and the linear solvers are general LUs.

use crate::force::gravity::{AU_M, Orbit};
use crate::scalar::Field;
use nalgebra::Vector3;

/// Vacuum permittivity (F/m), proton mass (kg) and elementary charge (C), CODATA 2018.
pub const EPS0: f64 = 8.8541878128e-12;
pub const PROTON_MASS: f64 = 1.67262192369e-27;
pub const ELEMENTARY_CHARGE: f64 = 1.602176634e-19;

/// Janhunen's coefficient of the simplified law (no trapped electrons).
pub const JANHUNEN_K: f64 = 0.18;

/// How the force per length depends on the voltage and the wind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law {
    /// `C = k max(0, V - V_w) sqrt(eps0 m_p n)`.
    Janhunen { k: f64 },
    /// A force per length `sigma` (N/m) on a tether perpendicular to the wind at 1 AU and
    /// voltage `v_ref`, scaled by `max(0, V - V_w) / (v_ref - V_w)` and `(AU / r)^eta`.
    Sigma { sigma: f64, v_ref: f64, eta: f64 },
}

/// The wind a tether sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame {
    /// `w = u u_hat`, `u_hat` the unit vector from the Sun to the element's midpoint.
    Sunline,
    /// `w = u u_hat - dO_r/dt`: the wind as seen from the orbiting sail (about 4.3 deg off
    /// the Sun line at 1 AU).
    Aberrated,
}

impl Frame {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "sunline" => Some(Self::Sunline),
            "aberrated" => Some(Self::Aberrated),
            _ => None,
        }
    }
}

/// How the tethers' voltages follow the spin (`[esail.modulation]`): `V_j = V_j clamp(g_j, 0,
/// 1)` with `g_j = g0 + a cos(zeta_j - phi)`, `zeta_j` the spin-plane angle of tether `j`
/// from the in-plane projection of the Sun line, taken from the desired attitude (so that
/// `g_j` is a function of time; Toivanen & Janhunen 2013).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    pub g0: f64,
    pub amplitude: f64,
    /// `phi` (rad).
    pub phase: f64,
}

impl Harmonic {
    /// `clamp(g0 + a cos(zeta - phi), 0, 1)`.
    pub fn factor(&self, zeta: f64) -> f64 {
        (self.g0 + self.amplitude * (zeta - self.phase).cos()).clamp(0.0, 1.0)
    }
}

/// The spin-plane angle (rad) of the direction `r` about the spin axis `n`, from the
/// projection of the Sun line `u` on the spin plane; for a Sun-facing sail, whose projection
/// vanishes, from the projection of the orbit normal `z` instead.
pub fn spin_phase(r: &Vector3<f64>, n: &Vector3<f64>, u: &Vector3<f64>, z: &Vector3<f64>) -> f64 {
    let project = |v: &Vector3<f64>| v - n * v.dot(n);
    let s = project(u);
    let s = if s.norm() > 1e-9 { s } else { project(z) };
    let s = s.normalize();
    n.cross(&s).dot(r).atan2(s.dot(r))
}

/// The solar wind and the tethers' voltages.
#[derive(Debug, Clone, PartialEq)]
pub struct SolarWind {
    pub law: Law,
    pub frame: Frame,
    /// Wind speed `u` (m/s) and proton density at 1 AU (m^-3).
    pub speed: f64,
    pub density_1au: f64,
    /// Voltage of each tether (V).
    pub voltage: Vec<f64>,
    /// The voltages switch on at `on_s` and reach their value over `ramp_s` (s).
    pub on_s: f64,
    pub ramp_s: f64,
    /// The voltages' modulation with the spin phase; none: constant.
    pub modulation: Option<Harmonic>,
}

impl SolarWind {
    /// `V_w = m_p u^2 / (2 e)` (V): 835 V at 400 km/s.
    pub fn deflection_voltage(&self) -> f64 {
        PROTON_MASS * self.speed * self.speed / (2.0 * ELEMENTARY_CHARGE)
    }

    /// The fraction of the voltages on at `t`: 0 before `on_s`, then `3 s^2 - 2 s^3` of `s =
    /// (t - on_s) / ramp_s` (no jump in the force nor in its rate), 1 from `on_s + ramp_s`.
    pub fn ramp(&self, t: f64) -> f64 {
        if t < self.on_s {
            0.0
        } else if t >= self.on_s + self.ramp_s {
            1.0
        } else {
            let s = (t - self.on_s) / self.ramp_s;
            s * s * (3.0 - 2.0 * s)
        }
    }

    /// The times where the force has a kink (the switch-on and the ramp's end), for steps
    /// to end on.
    pub fn corners(&self) -> [f64; 2] {
        [self.on_s, self.on_s + self.ramp_s]
    }

    /// `C` of tether `j` at time `t` (N s/m^2) for a sail at distance `r` (m) from the Sun,
    /// its voltage scaled by `g` (the modulation's factor, 1 without).
    pub fn coefficient(&self, j: usize, t: f64, r: f64, g: f64) -> f64 {
        let v = self.voltage[j] * self.ramp(t) * g;
        let above = (v - self.deflection_voltage()).max(0.0);
        if above == 0.0 {
            return 0.0;
        }
        let au = AU_M / r;
        match self.law {
            Law::Janhunen { k } => {
                k * above * (EPS0 * PROTON_MASS * self.density_1au * au * au).sqrt()
            }
            Law::Sigma { sigma, v_ref, eta } => {
                sigma * above / (v_ref - self.deflection_voltage()) * au.powf(eta) / self.speed
            }
        }
    }

    /// The wind velocity (G axes, m/s) at relative position `x` of a sail whose reference
    /// point is at `o_r` with velocity `v_r`.
    pub fn wind<T: Field>(
        &self,
        o_r: &Vector3<f64>,
        v_r: &Vector3<f64>,
        x: &Vector3<T>,
    ) -> Vector3<T> {
        let from_sun = x + o_r.map(T::c);
        let w = from_sun * (T::c(self.speed) / from_sun.dot(&from_sun).sqrt());
        match self.frame {
            Frame::Sunline => w,
            Frame::Aberrated => w - v_r.map(T::c),
        }
    }
}

/// The load on each of an element's two nodes, `F_e / 2` (N), with coefficient `c` in the
/// wind at the element's midpoint.
pub fn element_load<T: Field>(
    wind: &SolarWind,
    c: f64,
    (o_r, v_r): (&Vector3<f64>, &Vector3<f64>),
    xa: &Vector3<T>,
    xb: &Vector3<T>,
) -> Vector3<T> {
    let d = xb - xa;
    let lam = d.dot(&d).sqrt();
    let w = wind.wind(o_r, v_r, &((xa + xb) * T::c(0.5)));
    (w * lam - d * (w.dot(&d) / lam)) * T::c(0.5 * c)
}

/// The reference orbit's position and velocity at `t`, which the wind is computed from (also
/// with gravity off: the reference orbit still moves).
pub fn reference(orbit: &Orbit, t: f64) -> (Vector3<f64>, Vector3<f64>) {
    orbit.state(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::{Dual, split};

    fn janhunen() -> SolarWind {
        SolarWind {
            law: Law::Janhunen { k: JANHUNEN_K },
            frame: Frame::Sunline,
            speed: 400e3,
            density_1au: 7.3e6,
            voltage: vec![20e3],
            on_s: 0.0,
            ramp_s: 0.0,
            modulation: None,
        }
    }

    #[test]
    fn janhunen_s_law_gives_about_450_nn_per_metre_at_20_kv() {
        // ESAIL.md: V_w = 835.2 V at 400 km/s; about 450 nN/m on a tether perpendicular to
        // the wind at 1 AU, 20 kV, 7.3e6 m^-3 (Janhunen: "about 500 nN/m").
        let w = janhunen();
        assert!(
            (w.deflection_voltage() - 835.2).abs() < 0.1,
            "{}",
            w.deflection_voltage()
        );
        let f = w.coefficient(0, 1.0, AU_M, 1.0) * w.speed;
        assert!((f - 454e-9).abs() < 2e-9, "{f:e} N/m");
        // 1/r with distance (sqrt of the density), nothing below V_w.
        let f2 = w.coefficient(0, 1.0, 2.0 * AU_M, 1.0) * w.speed;
        assert!((f2 / f - 0.5).abs() < 1e-12);
        let mut low = janhunen();
        low.voltage = vec![800.0];
        assert_eq!(low.coefficient(0, 1.0, AU_M, 1.0), 0.0);
    }

    #[test]
    fn the_sigma_law_gives_its_characteristic_force_at_its_reference() {
        let mut w = janhunen();
        w.law = Law::Sigma {
            sigma: 500e-9,
            v_ref: 20e3,
            eta: 7.0 / 6.0,
        };
        let f = w.coefficient(0, 1.0, AU_M, 1.0) * w.speed;
        assert!((f - 500e-9).abs() < 1e-20, "{f:e}");
        let f2 = w.coefficient(0, 1.0, 2.0 * AU_M, 1.0) * w.speed;
        assert!((f2 / f - 0.5f64.powf(7.0 / 6.0)).abs() < 1e-12);
    }

    #[test]
    fn the_spin_phase_counts_from_the_sun_line_s_projection_about_the_spin_axis() {
        let (n, z) = (Vector3::z(), Vector3::new(0.0, 0.0, 1.0));
        let tilt = 35f64.to_radians();
        // The Sun line tilted off the spin axis towards +x: zeta = 0 along +x, 90 deg along +y.
        let u = Vector3::new(tilt.sin(), 0.0, tilt.cos());
        let zeta = |r: Vector3<f64>| spin_phase(&r, &n, &u, &z).to_degrees();
        assert!(zeta(Vector3::x()).abs() < 1e-12);
        assert!((zeta(Vector3::y()) - 90.0).abs() < 1e-12);
        assert!((zeta(-Vector3::x()).abs() - 180.0).abs() < 1e-12);
        // Sun-facing: from the orbit normal's projection.
        let orbit_normal = Vector3::x();
        let along = spin_phase(&Vector3::y(), &n, &n, &orbit_normal).to_degrees();
        assert!((along - 90.0).abs() < 1e-12, "{along}");
        let h = Harmonic {
            g0: 0.5,
            amplitude: 0.7,
            phase: 0.0,
        };
        assert_eq!((h.factor(0.0), h.factor(std::f64::consts::PI)), (1.0, 0.0));
        assert!((h.factor(std::f64::consts::FRAC_PI_2) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn the_ramp_is_smooth_and_ends_on_its_corners() {
        let mut w = janhunen();
        w.on_s = 10.0;
        w.ramp_s = 4.0;
        assert_eq!(w.ramp(9.999), 0.0);
        assert_eq!(w.ramp(10.0), 0.0);
        assert_eq!(w.ramp(12.0), 0.5);
        assert_eq!(w.ramp(14.0), 1.0);
        assert_eq!(w.corners(), [10.0, 14.0]);
        // Its rate is continuous at both ends (3 s^2 - 2 s^3 has zero slope there).
        let rate = |t: f64| (w.ramp(t + 1e-6) - w.ramp(t - 1e-6)) / 2e-6;
        assert!(rate(10.0 + 1e-3).abs() < 1e-3 && rate(14.0 - 1e-3).abs() < 1e-3);
    }

    #[test]
    fn the_load_is_perpendicular_to_the_element_and_zero_along_the_wind() {
        let w = janhunen();
        let o_r = Vector3::new(AU_M, 0.0, 0.0);
        let v_r = Vector3::zeros();
        let c = 1e-12;
        let xa = Vector3::<f64>::new(0.0, 1.0, 2.0);
        for xb in [
            Vector3::<f64>::new(3.0, -4.0, 12.0),
            Vector3::new(0.0, 21.0, 2.0),
        ] {
            let q = element_load(&w, c, (&o_r, &v_r), &xa, &xb);
            let d = xb - xa;
            assert!(q.dot(&d).abs() <= 1e-15 * q.norm() * d.norm(), "{q:?}");
            // Perpendicular to the wind (+x), the load is C u lam / 2 along the wind.
            if d.x == 0.0 {
                let expect = c * w.speed * d.norm() / 2.0;
                assert!((q.x - expect).abs() <= 1e-9 * expect, "{q:?}");
            }
        }
        let along = element_load(
            &w,
            c,
            (&o_r, &v_r),
            &xa,
            &(xa + Vector3::new(20.0, 0.0, 0.0)),
        );
        assert!(along.norm() <= 1e-9 * c * w.speed * 20.0, "{along:?}");
    }

    #[test]
    fn the_load_s_tangent_is_the_closed_form_and_not_symmetric() {
        // ESAIL.md: dF_e/dDelta = C [w e^T - e w^T - (w.e)(I - e e^T)] for a uniform wind.
        // The dual numbers of the load against it (the wind's own variation with position,
        // 1 / 1 AU, is below the tolerance).
        let w = janhunen();
        let o_r = Vector3::new(AU_M, 0.0, 0.0);
        let v_r = Vector3::zeros();
        let c = 1e-12;
        let xa = Vector3::new(0.5, -1.0, 0.2);
        let xb = Vector3::new(3.0, 14.0, -2.0);
        let xbd = Vector3::from_fn(|i, _| Dual::<3>::from_re(xb[i]).derivative(i));
        let xad = xa.map(Dual::<3>::from_re);
        let (_, dq) = split(&element_load(&w, c, (&o_r, &v_r), &xad, &xbd));
        let d = xb - xa;
        let e = d.normalize();
        let wv = Vector3::new(w.speed, 0.0, 0.0);
        let k = (wv * e.transpose()
            - e * wv.transpose()
            - (nalgebra::Matrix3::identity() - e * e.transpose()) * wv.dot(&e))
            * c;
        for r in 0..3 {
            for col in 0..3 {
                let dual = dq[(r, col)];
                let expect = 0.5 * k[(r, col)];
                assert!(
                    (dual - expect).abs() <= 1e-9 * k.norm(),
                    "({r}, {col}): {dual:e} against {expect:e}"
                );
            }
        }
        assert!(
            (k - k.transpose()).norm() > 0.1 * k.norm(),
            "a follower load"
        );
    }
}
