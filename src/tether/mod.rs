//! Tethers: the NPFEM-ALE element, and each tether's mesh, drum, remote unit and thrust law.

pub mod cut;
pub mod element;
pub mod equilibrium;
pub mod merge;
pub mod split;
pub mod thrust;

use element::Section;
use nalgebra::Vector3;

/// The drum of one tether: its pay-out history, in closed form so that every stage time gets
/// the exact prescribed material coordinate `p_pre(t) = p_1(0) - (paid-out length)(t)`.
///
/// The reel speed is a trapezoid in time: it ramps linearly from 0 to `speed` over `ramp`
/// seconds (0: an instant start), holds, and, if a target length is set, ramps down to stop at
/// `t_stop` with exactly the target paid out. A jam stops it; a jam's release starts the same
/// trapezoid anew from the release time, for what is left of the target.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct Drum {
    /// Cruise reel-out speed (m/s); 0 once jammed.
    pub speed: f64,
    paid_ref: f64,
    t_ref: f64,
    /// Duration of each linear ramp (s); 0: instant start and stop.
    #[serde(default)]
    ramp: f64,
    /// When the drum stops at its target length (s, from `t_start`); infinite without a
    /// target.
    #[serde(default = "infinite", skip_serializing_if = "is_infinite")]
    t_stop: f64,
    /// When the profile starts (s): 0, or the release of a jam.
    #[serde(default)]
    t_start: f64,
}

fn infinite() -> f64 {
    f64::INFINITY
}

// JSON (the checkpoint) has no infinity: no stop is written as no key.
fn is_infinite(x: &f64) -> bool {
    x.is_infinite()
}

impl Drum {
    pub fn new(speed: f64) -> Self {
        Self {
            speed,
            paid_ref: 0.0,
            t_ref: 0.0,
            ramp: 0.0,
            t_stop: f64::INFINITY,
            t_start: 0.0,
        }
    }

    /// A drum that ramps over `ramp` seconds and, given `target` (length to pay out), stops
    /// once it is paid out. A target too short for two full ramps gets a triangle of the same
    /// slopes (a lower peak speed).
    pub fn profiled(speed: f64, ramp: f64, target: Option<f64>) -> Self {
        let mut d = Self::new(speed);
        let Some(target) = target.filter(|_| speed > 0.0) else {
            d.ramp = ramp;
            return d;
        };
        if ramp > 0.0 && target < speed * ramp {
            // Triangle: peak v_p with ramps of v_p ramp / speed seconds, area v_p * that.
            let peak = (target * speed / ramp).sqrt();
            d.speed = peak;
            d.ramp = peak * ramp / speed;
            d.t_stop = 2.0 * d.ramp;
        } else {
            // Trapezoid: area speed (t_stop - ramp).
            d.ramp = ramp;
            d.t_stop = target / speed + ramp;
        }
        d
    }

    /// The drum started again at `t` (a jam's release), with `paid` paid out so far: the
    /// profile of [`Drum::profiled`] from `t`, `target` the length still to pay out.
    pub fn restarted(speed: f64, ramp: f64, target: Option<f64>, t: f64, paid: f64) -> Self {
        let mut d = Self::profiled(speed, ramp, target.map(|l| l.max(0.0)));
        if target.is_some_and(|l| l <= 0.0) {
            d.speed = 0.0;
        }
        d.t_start = t;
        d.t_ref = t;
        d.paid_ref = paid;
        d
    }

    /// Reel-out speed at time `t`.
    pub fn speed_at(&self, t: f64) -> f64 {
        let t = t - self.t_start;
        if t >= self.t_stop {
            0.0
        } else if self.ramp > 0.0 {
            self.speed
                * (t / self.ramp)
                    .min((self.t_stop - t) / self.ramp)
                    .clamp(0.0, 1.0)
        } else {
            self.speed
        }
    }

    /// Length paid out since t = 0.
    pub fn paid(&self, t: f64) -> f64 {
        self.paid_ref + self.profile(t) - self.profile(self.t_ref)
    }

    /// Integral of the speed profile from `t_start` to `t` (0 once jammed: `speed` is then 0).
    fn profile(&self, t: f64) -> f64 {
        let t = (t - self.t_start).min(self.t_stop);
        let (v, r) = (self.speed, self.ramp);
        if r <= 0.0 {
            return v * t;
        }
        let ramp_area = |s: f64| v * s * s / (2.0 * r);
        if t <= r {
            ramp_area(t.max(0.0))
        } else if t <= self.t_stop - r {
            v * (t - 0.5 * r)
        } else {
            v * (self.t_stop - r) - ramp_area(self.t_stop - t)
        }
    }

    /// Times where the speed profile has a corner (ramp ends, stop), for steps to end on.
    pub fn corners(&self) -> [f64; 3] {
        if self.speed == 0.0 {
            return [f64::INFINITY; 3];
        }
        let r = if self.ramp > 0.0 {
            self.ramp
        } else {
            f64::INFINITY
        };
        [r, self.t_stop - self.ramp, self.t_stop].map(|c| c + self.t_start)
    }

    /// Whether the speed jumps at `t` (an instant stop at the target length).
    pub fn stops_abruptly_at(&self, t: f64) -> bool {
        self.speed > 0.0
            && self.ramp <= 0.0
            && self.t_stop.is_finite()
            && (t - self.t_start - self.t_stop).abs() <= 1e-9 * self.t_stop
    }

    /// Stop the drum at time `t` (a jam).
    pub fn stop(&mut self, t: f64) {
        self.paid_ref = self.paid(t);
        self.t_ref = t;
        self.speed = 0.0;
    }
}

/// One tether: fixed properties, its drum, and its mesh (nodes numbered from the drum).
#[derive(Debug, Clone)]
pub struct Tether {
    /// Anchor point in the body frame.
    pub anchor: Vector3<f64>,
    /// `x'_j`: unit vector from the hub axis to the anchor, in the spin plane (body frame).
    pub radial: Vector3<f64>,
    pub section: Section,
    /// Remote-unit (tip) mass.
    pub tip_mass: f64,
    /// Tangential thrust on the remote unit along `y'_j` (N) over the current step, as the
    /// thrust law commanded it at the step's start.
    pub thrust: f64,
    pub thrust_law: thrust::Law,
    /// How a split gives the new node its velocity.
    pub split_velocity: split::Velocity,
    /// `L_s,j`: length of an element split off the drum element.
    pub split_length: f64,
    /// `L_max,j`: the drum element splits once it is at least this long.
    pub max_length: f64,
    pub split: bool,
    /// `deployment.max_elements`: a split beyond it merges two elements first (`None`: no bound).
    pub max_elements: Option<usize>,
    pub drum: Drum,
    /// Material coordinate of every node: node 0 at t = 0, the normal nodes for all time.
    pub p_ref: Vec<f64>,
}

impl Tether {
    pub fn nodes(&self) -> usize {
        self.p_ref.len()
    }

    pub fn elements(&self) -> usize {
        self.p_ref.len() - 1
    }

    /// `y'_j = z'_j x x'_j`: direction of spin at the anchor (body frame).
    pub fn spin_direction(&self) -> Vector3<f64> {
        Vector3::z().cross(&self.radial)
    }

    /// Prescribed material coordinate of the drum node at time `t`.
    pub fn p_drum(&self, t: f64) -> f64 {
        self.p_ref[0] - self.drum.paid(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `paid` is the integral of `speed_at` (trapezoid rule on a fine grid, exact on the
    /// piecewise-linear profile up to the corners' round-off).
    fn check_profile(d: &Drum, t_end: f64) {
        let n = 200_000;
        let h = t_end / n as f64;
        let mut area = 0.0;
        for i in 0..n {
            let (a, b) = (i as f64 * h, (i + 1) as f64 * h);
            area += 0.5 * h * (d.speed_at(a) + d.speed_at(b));
            assert!((d.paid(b) - area).abs() <= 1e-6 * (1.0 + area), "at {b}");
        }
    }

    #[test]
    fn a_ramped_drum_pays_out_exactly_its_target_and_stops() {
        // Trapezoid: 20 s ramps, 0.2 m/s, 50 m to pay out: stops at 50/0.2 + 20 = 270 s.
        let d = Drum::profiled(0.2, 20.0, Some(50.0));
        assert_eq!(d.corners(), [20.0, 250.0, 270.0]);
        check_profile(&d, 300.0);
        assert!((d.paid(270.0) - 50.0).abs() < 1e-12);
        assert_eq!(d.paid(400.0), d.paid(270.0));
        assert_eq!(d.speed_at(10.0), 0.1);
        assert_eq!(d.speed_at(300.0), 0.0);
        // Triangle: 1 m with 20 s ramps at 0.01 m/s^2 peaks at 0.1 m/s after 10 s.
        let d = Drum::profiled(0.2, 20.0, Some(1.0));
        assert!((d.speed_at(10.0) - 0.1).abs() < 1e-15);
        check_profile(&d, 30.0);
        assert!((d.paid(20.0) - 1.0).abs() < 1e-12);
        // No ramp: v t up to the target, then still.
        let d = Drum::profiled(0.2, 0.0, Some(4.0));
        assert_eq!(d.paid(10.0), 0.2 * 10.0);
        assert_eq!(d.paid(30.0), 4.0);
        assert!(d.stops_abruptly_at(20.0) && !d.stops_abruptly_at(19.0));
        assert!(!Drum::new(0.2).stops_abruptly_at(20.0));
    }

    #[test]
    fn a_jam_freezes_a_ramped_drum() {
        let mut d = Drum::profiled(0.2, 20.0, None);
        let at = d.paid(15.0);
        d.stop(15.0);
        assert_eq!(d.paid(100.0), at);
        assert_eq!(d.speed_at(100.0), 0.0);
    }

    #[test]
    fn a_released_drum_runs_its_profile_again_for_what_is_left() {
        // 50 m with 20 s ramps at 0.2 m/s, jammed at 100 s (18 m out) and released at 160 s:
        // the same trapezoid from 160 s for the other 32 m, stopping 32 / 0.2 + 20 = 180 s later.
        let mut d = Drum::profiled(0.2, 20.0, Some(50.0));
        let at = d.paid(100.0);
        assert!((at - 18.0).abs() < 1e-12, "{at}");
        d.stop(100.0);
        let d = Drum::restarted(0.2, 20.0, Some(50.0 - at), 160.0, d.paid(160.0));
        assert_eq!(d.paid(160.0), at);
        assert_eq!(d.speed_at(160.0), 0.0);
        assert_eq!(d.corners(), [180.0, 320.0, 340.0]);
        assert!((d.paid(500.0) - 50.0).abs() < 1e-12);
        assert!((d.speed_at(200.0) - 0.2).abs() < 1e-15);
        // Nothing left: it stays still.
        let done = Drum::restarted(0.2, 20.0, Some(0.0), 160.0, 50.0);
        assert_eq!((done.paid(300.0), done.speed_at(200.0)), (50.0, 0.0));
        assert_eq!(done.corners(), [f64::INFINITY; 3]);
        // No ramp: the full speed at once, stopping abruptly on the target.
        let quick = Drum::restarted(0.2, 0.0, Some(4.0), 10.0, 1.0);
        assert_eq!(quick.speed_at(10.0), 0.2);
        assert!(quick.stops_abruptly_at(30.0) && !quick.stops_abruptly_at(20.0));
        assert!((quick.paid(40.0) - 5.0).abs() < 1e-12);
    }
}
