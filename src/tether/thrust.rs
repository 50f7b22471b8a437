//! Thrust laws of a remote unit: the tangential force along `+-y'_j` (the spin direction at the
//! anchor), what a deployment controller commands.
//!
//! The Coriolis law, from the model. In the hub frame spinning at `Omega` about `z'`, a mass
//! moving radially out at speed `u` feels the Coriolis force `-2 Omega z' x u x' = -2 Omega u
//! y'` per unit mass. The remote unit (mass `m`) moves out at the chord's rate `r_dot` (the
//! rate of `|x_N - x_1|`, measured): `-2 m Omega r_dot y'`. The tether's material leaves the
//! drum at the reel speed `v` and reaches the remote unit at `r_dot`; with the element's
//! velocity field, linear along the tether, `u(s) = v + (r_dot - v) s / L`, the moment of its
//! Coriolis load about the anchor is `-int_0^L 2 mu Omega u(s) s ds = -2 mu Omega L^2 (v/6 +
//! r_dot/3)` (`mu` the line density, `L` the deployed length). What turns the chord (and so
//! `alpha`) is the moment about the anchor, so the tip force that cancels both is
//! `F = 2 Omega [m r_dot + mu L (v/6 + r_dot/3)]`; in steady deployment (`r_dot = v`)
//! `F = 2 Omega v (m + mu L / 2)`. With the paper's case D numbers (`Omega` = 0.48 deg/s,
//! `v` = 0.2 m/s, `m` = 1.5 kg) that is 5.03e-3 N at the start: the paper's constant 0.005 N is
//! this law without the tether term. The measured `r_dot`, not `v`, matters at a start from
//! rest or a ramp, when the slack tether lets the remote unit lag the drum.
//!
//! The libration law adds feedback on the in-plane angle and its rate,
//! `F = F_coriolis - k_alpha alpha - k_rate alpha_dot`. Every law saturates at `max_force`.
//! The force is sampled at the start of each step and held over it (a zero-order hold, as a
//! digital controller does), so the step's equations, and their Jacobian, see a constant.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Kind {
    /// Today's law: a constant force.
    Constant,
    /// Cancels the Coriolis moment of deployment on the remote unit and the tether.
    Coriolis,
    /// Coriolis plus feedback on `alpha` and `alpha_dot`.
    Libration,
}

impl Kind {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "constant" => Some(Self::Constant),
            "coriolis" => Some(Self::Coriolis),
            "libration" => Some(Self::Libration),
            _ => None,
        }
    }
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Law {
    pub kind: Kind,
    /// The constant law's force (N).
    pub force: f64,
    /// Feedback gains: N/rad and N s/rad.
    pub k_alpha: f64,
    pub k_rate: f64,
    /// Saturation (N); infinite when not set.
    pub max_force: f64,
    /// Nominal spin rate `Omega` about body z (rad/s).
    pub spin: f64,
    /// `false` once switched off (a jam that stops the thrust).
    pub on: bool,
}

/// What the Coriolis and libration laws read of a tether at the sampling time.
#[derive(Debug, Clone, Copy)]
pub struct Reading {
    /// Reel-out speed (m/s), deployed length (m) and the chord's rate of growth (m/s).
    pub speed: f64,
    pub length: f64,
    pub chord_rate: f64,
    /// Remote-unit mass (kg) and tether line density (kg/m).
    pub tip_mass: f64,
    pub mu: f64,
    /// In-plane angle (rad) and its rate (rad/s).
    pub alpha: f64,
    pub alpha_rate: f64,
}

impl Law {
    pub fn constant(force: f64) -> Self {
        Self {
            kind: Kind::Constant,
            force,
            k_alpha: 0.0,
            k_rate: 0.0,
            max_force: f64::INFINITY,
            spin: 0.0,
            on: true,
        }
    }

    /// `2 Omega [m r_dot + mu L (v/6 + r_dot/3)]`.
    pub fn coriolis(&self, r: &Reading) -> f64 {
        2.0 * self.spin
            * (r.tip_mass * r.chord_rate + r.mu * r.length * (r.speed / 6.0 + r.chord_rate / 3.0))
    }

    /// The commanded force (N, along `+y'`), saturated.
    pub fn force(&self, r: &Reading) -> f64 {
        if !self.on {
            return 0.0;
        }
        let f = match self.kind {
            Kind::Constant => self.force,
            Kind::Coriolis => self.coriolis(r),
            Kind::Libration => {
                self.coriolis(r) - self.k_alpha * r.alpha - self.k_rate * r.alpha_rate
            }
        };
        if self.max_force.is_finite() {
            f.clamp(-self.max_force, self.max_force)
        } else {
            f
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading() -> Reading {
        Reading {
            speed: 0.2,
            length: 100.0,
            chord_rate: 0.2,
            tip_mass: 1.5,
            mu: 6.16e-6,
            alpha: 0.01,
            alpha_rate: -0.002,
        }
    }

    #[test]
    fn the_coriolis_law_is_the_papers_thrust_for_a_massless_tether_at_the_start() {
        let law = Law {
            kind: Kind::Coriolis,
            spin: 0.48f64.to_radians(),
            ..Law::constant(0.0)
        };
        let r = Reading {
            mu: 0.0,
            ..reading()
        };
        // 2 * 8.3776e-3 * 0.2 * 1.5
        assert!((law.force(&r) - 5.0265e-3).abs() < 1e-7);
    }

    #[test]
    fn feedback_opposes_the_angle_and_saturates() {
        let law = Law {
            kind: Kind::Libration,
            spin: 0.48f64.to_radians(),
            k_alpha: 0.1,
            k_rate: 2.0,
            ..Law::constant(0.0)
        };
        let r = reading();
        // By hand: 2 * 8.37758e-3 * (1.5 * 0.2 + 6.16e-6 * 100 * (0.2 / 6 + 0.2 / 3))
        // = 5.02758e-3 N, less 0.1 * 0.01 for the angle, plus 2 * 0.002 against its rate.
        assert!(
            (law.force(&r) - 8.027_58e-3).abs() < 1e-8,
            "{}",
            law.force(&r)
        );
        let capped = Law {
            max_force: 1e-3,
            ..law
        };
        assert_eq!(capped.force(&r), 1e-3);
        let r2 = Reading { alpha: 1.0, ..r };
        assert_eq!(capped.force(&r2), -1e-3);
        assert_eq!(Law { on: false, ..law }.force(&r), 0.0);
    }

    #[test]
    fn reeling_in_the_coriolis_law_pulls_back_what_reeling_out_pushes() {
        // Material moving in feels the Coriolis force along +y', so the law's force is the
        // reel-out one with the sign turned: odd in the reel speed and the chord's rate.
        let law = Law {
            kind: Kind::Coriolis,
            spin: 0.48f64.to_radians(),
            ..Law::constant(0.0)
        };
        let out = reading();
        let back = Reading {
            speed: -0.2,
            chord_rate: -0.2,
            ..out
        };
        assert!(law.force(&out) > 5e-3);
        assert_eq!(law.force(&back), -law.force(&out));
        // The libration law's feedback keeps its sign: it opposes the angle either way.
        let lib = Law {
            kind: Kind::Libration,
            k_alpha: 0.1,
            k_rate: 0.0,
            ..law
        };
        let lead = Reading {
            alpha: 0.01,
            ..back
        };
        assert!((lib.force(&lead) - (law.force(&back) - 1e-3)).abs() < 1e-15);
    }
}
