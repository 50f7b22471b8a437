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
use crate::scalar::Real;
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
    /// With the shielding electrons trapped around the wire (Janhunen & Sandroos 2007;
    /// Mengali, Quarta & Janhunen 2008): `sigma = 3.09 m_p n u_perp^2 r0 / sqrt(exp[(m_p
    /// u_perp^2 / (e V)) ln(r0 / r_w)] - 1)`, `r0 = 2 sqrt(eps0 k T_e / (n e^2))` (twice the
    /// Debye length), `T_e = T_e,1AU (AU / r)^(1/3)`; not linear in the perpendicular wind.
    Trapped {
        /// `T_e` at 1 AU (eV, 12).
        electron_temperature_ev: f64,
        /// The wire's radius `r_w` (m, 1e-5).
        wire_radius: f64,
    },
}

/// The force per length of a tether element is `c(u_perp) w_perp`, `w_perp` the wind
/// perpendicular to it: `c` a constant for the laws linear in the voltage above `V_w`, a
/// function of `u_perp = |w_perp|` for the trapped-electron law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Coefficient {
    /// `c` (N s/m^2).
    Linear(f64),
    /// `c(u) = a u / sqrt(exp(b u^2) - 1)`, with `a = 3.09 m_p n r0` and `b = m_p ln(r0 /
    /// r_w) / (e V)`.
    Trapped { a: f64, b: f64 },
}

impl Coefficient {
    /// `c(u_perp)` from `u_perp^2`.
    pub fn at<T: Real>(&self, u_perp_sq: T) -> T {
        match *self {
            Self::Linear(c) => T::c(c),
            Self::Trapped { a, b } => {
                let x = u_perp_sq * T::c(b);
                // `u / sqrt(exp(b u^2) - 1)` tends to `1 / sqrt(b)` as `u -> 0`: below 1e-12 its
                // relative change, `b u^2 / 4`, is under round-off (a tether along the wind).
                if x.re() < 1e-12 {
                    T::c(a / b.sqrt())
                } else if x.re() > 700.0 {
                    // exp overflows; the force is below 1e-150 of its scale.
                    T::zero()
                } else {
                    (u_perp_sq / x.exp_m1()).sqrt() * T::c(a)
                }
            }
        }
    }

    /// Whether the force is zero (the voltage below the law's threshold).
    pub fn is_zero(&self) -> bool {
        matches!(self, Self::Linear(c) if *c == 0.0)
    }
}

/// The wind a tether sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame {
    /// `w = u u_hat`, `u_hat` the unit vector from the Sun to the element's midpoint.
    Sunline,
    /// `w = u u_hat - dO_r/dt`: the wind as seen from the orbiting sail (about 4.3 deg off
    /// the Sun line at 1 AU).
    Aberrated,
    /// `w = u u_hat - dO_r/dt - v`: the wind as seen from the tether's own material, `v` its
    /// velocity relative to the reference orbit, so that the spin drags on the wind.
    Relative,
}

impl Frame {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "sunline" => Some(Self::Sunline),
            "aberrated" => Some(Self::Aberrated),
            "relative" => Some(Self::Relative),
            _ => None,
        }
    }
}

/// How the tethers' voltages follow the spin or a schedule (`[esail.modulation]`): `V_j = V_j
/// clamp(g_j, 0, 1)`. The laws of the spin phase read `zeta_j`, the spin-plane angle of tether
/// `j` from the in-plane projection of the Sun line, taken from the desired attitude (so that
/// `g_j` is a function of time; Toivanen & Janhunen 2013).
#[derive(Debug, Clone, PartialEq)]
pub enum Modulation {
    /// `g_j = g0 + a cos(zeta_j - phi)`, `phi` in rad.
    Harmonic { g0: f64, amplitude: f64, phase: f64 },
    /// `g_j = 1` while `zeta_j` lies in one of the arcs `[from, to]` (rad, counted in the
    /// spin direction from `from`), `off` elsewhere (Toivanen, Janhunen & Envall's on-off
    /// control; Huo et al.'s switching).
    OnOff { arcs: Vec<(f64, f64)>, off: f64 },
    /// `g_j` from a table of times, one column per tether, linear between rows and held
    /// outside them.
    Table(Series),
}

impl Modulation {
    /// Whether `g_j` reads the spin phase.
    pub fn reads_phase(&self) -> bool {
        !matches!(self, Self::Table(_))
    }

    /// `clamp(g_j, 0, 1)` of tether `j` at `t` and spin phase `zeta` (rad).
    pub fn factor(&self, j: usize, t: f64, zeta: f64) -> f64 {
        let g = match self {
            Self::Harmonic {
                g0,
                amplitude,
                phase,
            } => g0 + amplitude * (zeta - phase).cos(),
            Self::OnOff { arcs, off } => {
                let inside = arcs.iter().any(|&(from, to)| {
                    let tau = std::f64::consts::TAU;
                    (zeta - from).rem_euclid(tau) <= (to - from).rem_euclid(tau)
                });
                if inside { 1.0 } else { *off }
            }
            Self::Table(series) => series.at(j, t),
        };
        g.clamp(0.0, 1.0)
    }
}

/// A table of values against time (a wind history, a voltage schedule): strictly increasing
/// times, one column per quantity; linear between rows, the end rows' values held outside.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub t: Vec<f64>,
    /// `columns[k][i]`: quantity `k` at `t[i]`.
    pub columns: Vec<Vec<f64>>,
}

impl Series {
    /// Quantity `k` at `t`.
    pub fn at(&self, k: usize, t: f64) -> f64 {
        let col = &self.columns[k];
        let i = self.t.partition_point(|&x| x <= t);
        if i == 0 {
            col[0]
        } else if i == self.t.len() {
            col[i - 1]
        } else {
            let w = (t - self.t[i - 1]) / (self.t[i] - self.t[i - 1]);
            col[i - 1] + w * (col[i] - col[i - 1])
        }
    }

    /// The first row time after `t`: a kink for steps to end on.
    pub fn next_row(&self, t: f64) -> Option<f64> {
        self.t.get(self.t.partition_point(|&x| x <= t)).copied()
    }
}

/// The spin-plane angle (rad) of the direction `r` about the spin axis `n`, from the
/// projection of the Sun line `u` on the spin plane.
///
/// That projection vanishes for a Sun-facing sail, and its direction there follows the
/// smallest tilt (the orbit turns the Sun line by 1e-7 rad a second): the reference is the
/// projection plus `1e-3 n x z` (`z` the orbit normal), which for a sail turned about the
/// orbit normal by a positive angle points the same way. So a Sun-facing sail counts from `n
/// x z`, the limit of a small positive sail angle, and a tilted one from the Sun line (within
/// `1e-3 / sin(delta)` rad where the two part: never for a roll about the orbit normal).
pub fn spin_phase(r: &Vector3<f64>, n: &Vector3<f64>, u: &Vector3<f64>, z: &Vector3<f64>) -> f64 {
    let project = |v: &Vector3<f64>| v - n * v.dot(n);
    let mut s = project(u) + project(&n.cross(z)) * 1e-3;
    if s.norm() < 1e-12 {
        // A spin axis along the orbit normal, and the Sun in the spin plane's normal: none
        // of it defines a direction but the orbit's axes.
        s = project(&Vector3::x());
    }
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
    /// The voltages' modulation; none: constant.
    pub modulation: Option<Modulation>,
    /// An observed wind at the sail (`esail.wind_file`): speed (m/s) and proton density
    /// (m^-3) against time, in place of `speed` and `density_1au (AU / r)^2`; `V_w` keeps
    /// the nominal `speed`.
    pub history: Option<Series>,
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

    /// The first time after `t` where the force has a kink, for steps to end on: the
    /// switch-on, the ramp's end, a row of the wind history or of the voltage table.
    pub fn next_corner(&self, t: f64) -> Option<f64> {
        let table = match &self.modulation {
            Some(Modulation::Table(s)) => s.next_row(t),
            _ => None,
        };
        [self.on_s, self.on_s + self.ramp_s]
            .into_iter()
            .filter(|&c| c > t)
            .chain(self.history.as_ref().and_then(|h| h.next_row(t)))
            .chain(table)
            .min_by(f64::total_cmp)
    }

    /// The wind speed (m/s) and proton density (m^-3) at `t` at distance `r` from the Sun.
    pub fn plasma(&self, t: f64, r: f64) -> (f64, f64) {
        match &self.history {
            Some(h) => (h.at(0, t), h.at(1, t)),
            None => {
                let au = AU_M / r;
                (self.speed, self.density_1au * au * au)
            }
        }
    }

    /// The coefficient of tether `j` at time `t` for a sail at distance `r` (m) from the
    /// Sun, its voltage scaled by `g` (the modulation's factor, 1 without).
    pub fn coefficient(&self, j: usize, t: f64, r: f64, g: f64) -> Coefficient {
        let v = self.voltage[j] * self.ramp(t) * g;
        let (_, n) = self.plasma(t, r);
        let au = AU_M / r;
        if let Law::Trapped {
            electron_temperature_ev,
            wire_radius,
        } = self.law
        {
            if v <= 0.0 {
                return Coefficient::Linear(0.0);
            }
            // r0 = 2 sqrt(eps0 k T_e / (n e^2)), k T_e = T_e[eV] e.
            let te = electron_temperature_ev * au.cbrt();
            let r0 = 2.0 * (EPS0 * te / (n * ELEMENTARY_CHARGE)).sqrt();
            return Coefficient::Trapped {
                a: 3.09 * PROTON_MASS * n * r0,
                b: PROTON_MASS * (r0 / wire_radius).ln() / (ELEMENTARY_CHARGE * v),
            };
        }
        let above = (v - self.deflection_voltage()).max(0.0);
        if above == 0.0 {
            return Coefficient::Linear(0.0);
        }
        Coefficient::Linear(match self.law {
            Law::Janhunen { k } => k * above * (EPS0 * PROTON_MASS * n).sqrt(),
            Law::Sigma { sigma, v_ref, eta } => {
                // An observed density replaces the distance scaling (it is the density at
                // the sail): sqrt(n / n_1AU), as Janhunen's law scales.
                let scale = match self.history {
                    Some(_) => (n / self.density_1au).sqrt(),
                    None => au.powf(eta),
                };
                sigma * above / (v_ref - self.deflection_voltage()) * scale / self.speed
            }
            Law::Trapped { .. } => unreachable!("taken above"),
        })
    }

    /// The wind and the reference orbit at `t`.
    pub fn at(&self, orbit: &Orbit, t: f64) -> WindAt {
        let (o_r, v_r) = reference(orbit, t);
        WindAt {
            frame: self.frame,
            speed: self.plasma(t, o_r.norm()).0,
            o_r,
            v_r,
        }
    }
}

/// The wind at one time, and the reference orbit's position and velocity it is computed
/// from: what an element's load needs besides the element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindAt {
    pub frame: Frame,
    /// The wind speed `u` (m/s).
    pub speed: f64,
    pub o_r: Vector3<f64>,
    pub v_r: Vector3<f64>,
}

impl WindAt {
    /// The wind velocity (G axes, m/s) at relative position `x`, seen from material moving
    /// at `v` relative to the reference orbit (`v` is read only by the relative wind).
    pub fn velocity<T: Real>(&self, x: &Vector3<T>, v: &Vector3<T>) -> Vector3<T> {
        let from_sun = x + self.o_r.map(T::c);
        let w = from_sun * (T::c(self.speed) / from_sun.dot(&from_sun).sqrt());
        match self.frame {
            Frame::Sunline => w,
            Frame::Aberrated => w - self.v_r.map(T::c),
            Frame::Relative => w - self.v_r.map(T::c) - v,
        }
    }
}

/// The load on each of an element's two nodes, `F_e / 2` (N), with coefficient `c` in the
/// wind at the element's midpoint: `F_e = c(u_perp) (lam w - (w.Delta) Delta / lam)`, the
/// bracket `lam w_perp`. `x` and `v` are the nodes' positions and velocities (`x_dot`, the
/// nodes' own: the material's velocity `x_dot - (Delta / ell) p_dot` differs from their
/// mean at the midpoint only along the tether, which does not push).
pub fn element_load<T: Real>(
    c: &Coefficient,
    wind: &WindAt,
    (xa, xb): (&Vector3<T>, &Vector3<T>),
    (va, vb): (&Vector3<T>, &Vector3<T>),
) -> Vector3<T> {
    let d = xb - xa;
    let lam = d.dot(&d).sqrt();
    let w = wind.velocity(&((xa + xb) * T::c(0.5)), &((va + vb) * T::c(0.5)));
    let perp = w * lam - d * (w.dot(&d) / lam);
    match c {
        Coefficient::Linear(c) => perp * T::c(0.5 * c),
        Coefficient::Trapped { .. } => {
            let u_sq = perp.dot(&perp) / (lam * lam);
            perp * (c.at(u_sq) * T::c(0.5))
        }
    }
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
            history: None,
        }
    }

    /// `C` of a law linear in the voltage (0 for the trapped law).
    fn linear(c: Coefficient) -> f64 {
        match c {
            Coefficient::Linear(c) => c,
            Coefficient::Trapped { .. } => 0.0,
        }
    }

    /// The load of an element whose nodes are at rest in the reference frame.
    fn load<T: Real>(c: &Coefficient, at: &WindAt, xa: &Vector3<T>, xb: &Vector3<T>) -> Vector3<T> {
        let still = Vector3::from_element(T::zero());
        element_load(c, at, (xa, xb), (&still, &still))
    }

    fn sunline_at_1au(speed: f64) -> WindAt {
        WindAt {
            frame: Frame::Sunline,
            speed,
            o_r: Vector3::new(AU_M, 0.0, 0.0),
            v_r: Vector3::zeros(),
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
        let f = linear(w.coefficient(0, 1.0, AU_M, 1.0)) * w.speed;
        assert!((f - 454e-9).abs() < 2e-9, "{f:e} N/m");
        // 1/r with distance (sqrt of the density), nothing below V_w.
        let f2 = linear(w.coefficient(0, 1.0, 2.0 * AU_M, 1.0)) * w.speed;
        assert!((f2 / f - 0.5).abs() < 1e-12);
        let mut low = janhunen();
        low.voltage = vec![800.0];
        assert!(low.coefficient(0, 1.0, AU_M, 1.0).is_zero());
    }

    #[test]
    fn the_sigma_law_gives_its_characteristic_force_at_its_reference() {
        let mut w = janhunen();
        w.law = Law::Sigma {
            sigma: 500e-9,
            v_ref: 20e3,
            eta: 7.0 / 6.0,
        };
        let f = linear(w.coefficient(0, 1.0, AU_M, 1.0)) * w.speed;
        assert!((f - 500e-9).abs() < 1e-20, "{f:e}");
        let f2 = linear(w.coefficient(0, 1.0, 2.0 * AU_M, 1.0)) * w.speed;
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
        // Sun-facing: from n x z, the orbit normal z = +x: from +y.
        let orbit_normal = Vector3::x();
        let along = spin_phase(&Vector3::y(), &n, &n, &orbit_normal).to_degrees();
        assert!(along.abs() < 1e-12, "{along}");
        // A tilt of 1e-7 rad in any direction leaves it there (it moved by 90 deg or more).
        for phase in [0.0, 1.0, 2.0, 4.0] {
            let tiny = Vector3::new(1e-7 * f64::cos(phase), 1e-7 * f64::sin(phase), 1.0);
            let zeta = spin_phase(&Vector3::y(), &n, &tiny.normalize(), &orbit_normal);
            assert!(zeta.abs() < 1e-3, "{zeta}");
        }
        // A sail turned about the orbit normal by a positive angle counts from the Sun line's
        // projection exactly: the spin axis (cos d, sin d, 0) about z = +Z, Sun along +X.
        let d = 0.3f64;
        let (axis, sun, normal) = (
            Vector3::new(d.cos(), d.sin(), 0.0),
            Vector3::x(),
            Vector3::z(),
        );
        let proj = (sun - axis * axis.dot(&sun)).normalize();
        assert!(spin_phase(&proj, &axis, &sun, &normal).abs() < 1e-15);
        let h = Modulation::Harmonic {
            g0: 0.5,
            amplitude: 0.7,
            phase: 0.0,
        };
        let pi = std::f64::consts::PI;
        assert_eq!((h.factor(0, 0.0, 0.0), h.factor(0, 0.0, pi)), (1.0, 0.0));
        assert!((h.factor(0, 0.0, pi / 2.0) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn an_on_off_law_is_on_inside_its_arcs_across_the_wrap() {
        let deg = f64::to_radians;
        let m = Modulation::OnOff {
            arcs: vec![(deg(-30.0), deg(30.0)), (deg(150.0), deg(200.0))],
            off: 0.25,
        };
        for (zeta, on) in [
            (0.0, true),
            (29.0, true),
            (31.0, false),
            (-29.0, true),
            (330.5, true),
            (90.0, false),
            (180.0, true),
            (-170.0, true),
            (-150.0, false),
        ] {
            let g = m.factor(0, 0.0, deg(zeta));
            assert_eq!(g, if on { 1.0 } else { 0.25 }, "zeta = {zeta}");
        }
    }

    #[test]
    fn the_trapped_electron_law_gives_about_a_fifth_and_falls_as_r_to_the_minus_seven_sixths() {
        // ESAIL.md section 1: roughly a fifth of the simplified law at 20 kV, falling about
        // as r^(-7/6). Worked by hand from its formula at 1 AU, 20 kV, 7.3e6 m^-3, 400 km/s,
        // T_e = 12 eV, r_w = 10 um: r0 = 19.06 m, ln(r0 / r_w) = 14.46, m_p u^2 / (e V) =
        // 0.0835, sigma = 3.09 m_p n u^2 r0 / sqrt(e^1.208 - 1) = 75.1 nN/m.
        let mut w = janhunen();
        let simplified = linear(w.coefficient(0, 1.0, AU_M, 1.0)) * w.speed;
        w.law = Law::Trapped {
            electron_temperature_ev: 12.0,
            wire_radius: 1e-5,
        };
        let per_length = |w: &SolarWind, r: f64| {
            let c = w.coefficient(0, 1.0, r, 1.0);
            let u = w.speed;
            c.at(u * u) * u
        };
        let f = per_length(&w, AU_M);
        assert!((f - 75.1e-9).abs() < 0.2e-9, "{f:e} N/m");
        let ratio = f / simplified;
        assert!((0.15..0.25).contains(&ratio), "{ratio}");
        let slope = (per_length(&w, 2.0 * AU_M) / f).ln() / 0.5f64.ln();
        assert!((slope - 7.0 / 6.0).abs() < 0.05, "falls as r^-{slope}");
        // Through the element: perpendicular to the wind, lam sigma / 2 a node; along it,
        // nothing; its tangent is the dual numbers' (checked against differences).
        let at = sunline_at_1au(w.speed);
        let c = w.coefficient(0, 1.0, AU_M, 1.0);
        let xa = Vector3::new(0.0, 1.0, 2.0);
        let q = load(&c, &at, &xa, &(xa + Vector3::new(0.0, 20.0, 0.0)));
        assert!((q.x - 10.0 * f).abs() <= 1e-9 * q.x, "{q:?}");
        let along = load(&c, &at, &xa, &(xa + Vector3::new(20.0, 0.0, 0.0)));
        assert!(along.norm() <= 1e-9 * q.x, "{along:?}");
        let xb = Vector3::new(7.0, 14.0, -2.0);
        let xbd = Vector3::from_fn(|i, _| Dual::<3>::from_re(xb[i]).derivative(i));
        let (_, dq) = split(&load(&c, &at, &xa.map(Dual::<3>::from_re), &xbd));
        for col in 0..3 {
            let h = 1e-6;
            let mut hi = xb;
            let mut lo = xb;
            hi[col] += h;
            lo[col] -= h;
            let fd = (load(&c, &at, &xa, &hi) - load(&c, &at, &xa, &lo)) / (2.0 * h);
            for r in 0..3 {
                assert!(
                    (dq[(r, col)] - fd[r]).abs() <= 1e-6 * dq.norm(),
                    "({r}, {col}): {} against {}",
                    dq[(r, col)],
                    fd[r]
                );
            }
        }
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
        assert_eq!(w.next_corner(0.0), Some(10.0));
        assert_eq!(w.next_corner(10.0), Some(14.0));
        assert_eq!(w.next_corner(14.0), None);
        // Its rate is continuous at both ends (3 s^2 - 2 s^3 has zero slope there).
        let rate = |t: f64| (w.ramp(t + 1e-6) - w.ramp(t - 1e-6)) / 2e-6;
        assert!(rate(10.0 + 1e-3).abs() < 1e-3 && rate(14.0 - 1e-3).abs() < 1e-3);
    }

    #[test]
    fn the_load_is_perpendicular_to_the_element_and_zero_along_the_wind() {
        let w = janhunen();
        let at = sunline_at_1au(w.speed);
        let c = 1e-12;
        let xa = Vector3::<f64>::new(0.0, 1.0, 2.0);
        for xb in [
            Vector3::<f64>::new(3.0, -4.0, 12.0),
            Vector3::new(0.0, 21.0, 2.0),
        ] {
            let q = load(&Coefficient::Linear(c), &at, &xa, &xb);
            let d = xb - xa;
            assert!(q.dot(&d).abs() <= 1e-15 * q.norm() * d.norm(), "{q:?}");
            // Perpendicular to the wind (+x), the load is C u lam / 2 along the wind.
            if d.x == 0.0 {
                let expect = c * w.speed * d.norm() / 2.0;
                assert!((q.x - expect).abs() <= 1e-9 * expect, "{q:?}");
            }
        }
        let along = load(
            &Coefficient::Linear(c),
            &at,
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
        let at = sunline_at_1au(w.speed);
        let c = 1e-12;
        let xa = Vector3::new(0.5, -1.0, 0.2);
        let xb = Vector3::new(3.0, 14.0, -2.0);
        let xbd = Vector3::from_fn(|i, _| Dual::<3>::from_re(xb[i]).derivative(i));
        let xad = xa.map(Dual::<3>::from_re);
        let (_, dq) = split(&load(&Coefficient::Linear(c), &at, &xad, &xbd));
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
