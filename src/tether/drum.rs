//! The drum of one tether: its reel speed as a piecewise-linear function of time and the
//! length it has paid out, in closed form, so that every stage time gets the exact prescribed
//! material coordinate `p_pre(t) = p_1(0) - (paid-out length)(t)`.
//!
//! A speed table holds knots `(t_i, v_i)`, linear between them and held after the last; a
//! negative speed reels in (the paid-out length falls). [`Reel`] says which table a tether
//! runs: the trapezoid of `deployment.speed_mps` and `ramp_s`, or `deployment.schedule`. The
//! drum stops for good where the paid-out length first reaches the target (reeling out) or
//! the length that leaves `deployment.min_length_m` deployed (reeling in): the trapezoid's
//! stop is its last knot, a schedule's is solved exactly in its segment. A jam stops the
//! drum; a jam's release runs the reel again from the release time.
//!
//! Each segment is integrated by the form that fits its shape: a rise from rest, a fall to
//! rest, a constant speed (written `v (t - c)` with `c` the lag behind a drum that had run at
//! `v` from the start) or a general linear speed. The trapezoid is a rise, a constant and a
//! fall, and these forms reproduce its earlier closed form to the bit.

use serde::{Deserialize, Serialize};

/// What a tether's drum runs: its speed table and the bounds of its paid-out length.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reel {
    pub profile: Profile,
    /// Paid-out length (m) at which reeling out stops (the target less the initial length).
    pub upper: Option<f64>,
    /// Paid-out length (m, <= 0) at which reeling in stops (the minimum less the initial
    /// length).
    pub lower: Option<f64>,
}

/// A reel's speed against time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Profile {
    /// Ramp linearly from rest to `speed` over `ramp` s (0: an instant start), hold, and ramp
    /// down to stop exactly on the bound in the speed's direction, if there is one. A restart
    /// (a jam's release) runs it again from the release time, for what is left.
    Trapezoid { speed: f64, ramp: f64 },
    /// `(t_s, speed)` rows from t = 0: linear between rows, held before the first and after
    /// the last; a restart goes on with the table at the restart's time.
    Schedule(Vec<[f64; 2]>),
}

impl Reel {
    /// A trapezoid at `speed` with `ramp`, stopping on `bound` (the paid-out length in the
    /// speed's direction) when given.
    pub fn trapezoid(speed: f64, ramp: f64, bound: Option<f64>) -> Self {
        let (upper, lower) = if speed < 0.0 {
            (None, bound)
        } else {
            (bound, None)
        };
        Self {
            profile: Profile::Trapezoid { speed, ramp },
            upper,
            lower,
        }
    }

    /// The drum at t = 0.
    pub fn drum(&self) -> Drum {
        self.restarted(0.0, 0.0)
    }

    /// The drum started again at `t` (a jam's release) with `paid` paid out so far.
    pub fn restarted(&self, t: f64, paid: f64) -> Drum {
        match &self.profile {
            Profile::Trapezoid { speed, ramp } => {
                let bound = if *speed < 0.0 { self.lower } else { self.upper };
                let mut d = Drum::profiled(*speed, *ramp, bound.map(|b| b - paid));
                d.t_start = t;
                d.t_ref = t;
                d.paid_ref = paid;
                d
            }
            Profile::Schedule(rows) => {
                let mut knots = Vec::with_capacity(rows.len() + 1);
                if rows[0][0] > 0.0 {
                    knots.push([0.0, rows[0][1], rows[0][0]]);
                }
                for (i, r) in rows.iter().enumerate() {
                    let d = rows.get(i + 1).map_or(0.0, |n| n[0] - r[0]);
                    knots.push([r[0], r[1], d]);
                }
                let mut d = Drum::from_knots(knots, f64::INFINITY);
                d.t_ref = t;
                d.paid_ref = paid;
                d.t_stop = d.first_reach(t, self.lower, self.upper);
                d
            }
        }
    }
}

/// The drum's pay-out history (module comment).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(from = "Record", into = "Record")]
pub struct Drum {
    /// `(t_i, v_i, d_i)`: knot time from `t_start`, speed there, and the duration of the
    /// segment it starts (0 for the last, which has no end).
    knots: Vec<[f64; 3]>,
    /// Length paid out since `t_start` at each knot, and the lag `c_i` of a constant segment
    /// (`paid = v (t - c)`; NaN at rest).
    paid_at: Vec<f64>,
    lag: Vec<f64>,
    /// Paid-out length since t = 0 at `t_ref`.
    paid_ref: f64,
    t_ref: f64,
    /// When the drum stops for good on a bound (s, from `t_start`); infinite without one.
    t_stop: f64,
    /// When the table starts (s): 0, or the release of a jam.
    t_start: f64,
    /// Stopped by a jam, or abruptly on its bound.
    jammed: bool,
}

impl Drum {
    /// A drum paying out at `speed` from t = 0, with no ramp and no stop.
    pub fn new(speed: f64) -> Self {
        Self::from_knots(vec![[0.0, speed, 0.0]], f64::INFINITY)
    }

    /// A drum that ramps over `ramp` seconds to `speed` and, given `distance` (the length to
    /// pay out, of the speed's sign), stops once it is paid out. A distance too short for two
    /// full ramps gets a triangle of the same slopes (a lower peak speed).
    pub fn profiled(speed: f64, ramp: f64, distance: Option<f64>) -> Self {
        if speed == 0.0 {
            return Self::new(0.0);
        }
        let Some(distance) = distance else {
            return Self::trapezoid(speed, ramp, f64::INFINITY);
        };
        if distance * speed <= 0.0 {
            // Nothing left to pay out (a release at the target): it stays still.
            return Self {
                jammed: true,
                ..Self::new(0.0)
            };
        }
        if ramp > 0.0 && distance.abs() < speed.abs() * ramp {
            // Triangle: peak v_p with ramps of v_p ramp / speed seconds, area v_p * that.
            let peak = (distance * speed / ramp).sqrt().copysign(speed);
            let r = peak * ramp / speed;
            Self::trapezoid(peak, r, 2.0 * r)
        } else {
            // Trapezoid: area speed (t_stop - ramp).
            Self::trapezoid(speed, ramp, distance / speed + ramp)
        }
    }

    /// The trapezoid from rest to `speed` in `ramp` s, back to rest at `t_stop` (infinite:
    /// never), or at once at `t_stop` without a ramp.
    fn trapezoid(speed: f64, ramp: f64, t_stop: f64) -> Self {
        let end = [t_stop, 0.0, 0.0];
        let knots = if ramp <= 0.0 {
            vec![[0.0, speed, 0.0]]
        } else if t_stop.is_infinite() {
            vec![[0.0, 0.0, ramp], [ramp, speed, 0.0]]
        } else if t_stop - ramp > ramp {
            vec![
                [0.0, 0.0, ramp],
                [ramp, speed, t_stop - ramp - ramp],
                [t_stop - ramp, speed, ramp],
                end,
            ]
        } else {
            vec![[0.0, 0.0, ramp], [ramp, speed, ramp], end]
        };
        Self::from_knots(knots, t_stop)
    }

    /// The drum of these knots, stopping at `t_stop`, with what each segment has paid out.
    fn from_knots(knots: Vec<[f64; 3]>, t_stop: f64) -> Self {
        let n = knots.len();
        let (mut paid_at, mut lag) = (vec![0.0; n], vec![f64::NAN; n]);
        if knots[0][1] != 0.0 {
            lag[0] = knots[0][0] - paid_at[0] / knots[0][1];
        }
        for i in 0..n - 1 {
            let ([t0, v0, d], [t1, v1, _]) = (knots[i], knots[i + 1]);
            let p0 = paid_at[i];
            (paid_at[i + 1], lag[i + 1]) = if v0 == 0.0 && v1 == 0.0 {
                (p0, f64::NAN)
            } else if v0 == 0.0 {
                (p0 + 0.5 * v1 * d, (t0 + 0.5 * d) - p0 / v1)
            } else if v1 == v0 {
                (v0 * (t1 - lag[i]), lag[i])
            } else if v1 == 0.0 {
                (v0 * (t1 - (lag[i] + 0.5 * d)), f64::NAN)
            } else {
                let p1 = p0 + 0.5 * (v0 + v1) * d;
                (p1, t1 - p1 / v1)
            };
        }
        Self {
            knots,
            paid_at,
            lag,
            paid_ref: 0.0,
            t_ref: 0.0,
            t_stop,
            t_start: 0.0,
            jammed: false,
        }
    }

    /// The segment holding `s` (from `t_start`): segment `i` runs over `(t_i, t_{i+1}]`, the
    /// first from its start.
    fn segment(&self, s: f64) -> usize {
        self.knots.partition_point(|k| k[0] < s).saturating_sub(1)
    }

    /// Reel-out speed at time `t` (negative: reeling in).
    pub fn speed_at(&self, t: f64) -> f64 {
        let s = t - self.t_start;
        if self.jammed || s >= self.t_stop {
            return 0.0;
        }
        self.table_speed(s.max(0.0))
    }

    fn table_speed(&self, s: f64) -> f64 {
        let i = self.segment(s);
        let [t0, v0, d] = self.knots[i];
        let Some(&[t1, v1, _]) = self.knots.get(i + 1) else {
            return v0;
        };
        if v1 == v0 {
            v0
        } else if v0 == 0.0 {
            v1 * ((s - t0) / d).clamp(0.0, 1.0)
        } else if v1 == 0.0 {
            v0 * ((t1 - s) / d).clamp(0.0, 1.0)
        } else {
            v0 + (v1 - v0) * ((s - t0) / d)
        }
    }

    /// Length paid out since t = 0 (negative once more is reeled in than was paid out).
    pub fn paid(&self, t: f64) -> f64 {
        if self.jammed {
            return self.paid_ref;
        }
        self.paid_ref + self.profile(t) - self.profile(self.t_ref)
    }

    /// Integral of the speed table from `t_start` to `t`, up to the stop.
    fn profile(&self, t: f64) -> f64 {
        self.integral((t - self.t_start).min(self.t_stop).max(0.0))
    }

    fn integral(&self, s: f64) -> f64 {
        let i = self.segment(s);
        let [t0, v0, d] = self.knots[i];
        let p0 = self.paid_at[i];
        let constant = || {
            if v0 == 0.0 {
                p0
            } else {
                v0 * (s - self.lag[i])
            }
        };
        let Some(&[t1, v1, _]) = self.knots.get(i + 1) else {
            return constant();
        };
        if v1 == v0 {
            constant()
        } else if v0 == 0.0 {
            let u = s - t0;
            p0 + v1 * u * u / (2.0 * d)
        } else if v1 == 0.0 {
            let u = t1 - s;
            self.paid_at[i + 1] - v0 * u * u / (2.0 * d)
        } else {
            let u = s - t0;
            p0 + u * (v0 + 0.5 * (v1 - v0) * u / d)
        }
    }

    /// The first time (from `t_start`) after `t` where the paid-out length reaches `lower`
    /// or `upper`; infinite if it never does.
    fn first_reach(&self, t: f64, lower: Option<f64>, upper: Option<f64>) -> f64 {
        let s_ref = (t - self.t_start).max(0.0);
        let base = self.paid_ref - self.integral(s_ref);
        let mut best = f64::INFINITY;
        for bound in [lower, upper].into_iter().flatten() {
            // The integral's value at which the paid-out length is on the bound.
            let goal = bound - base;
            for i in self.segment(s_ref)..self.knots.len() {
                let [t0, v0, d] = self.knots[i];
                let (v1, d) = self
                    .knots
                    .get(i + 1)
                    .map_or((v0, f64::INFINITY), |k| (k[1], d));
                let from = s_ref.max(t0);
                let u0 = from - t0;
                if let Some(u) = reach(self.paid_at_u(i, u0), v0, v1, d, u0, goal) {
                    best = best.min(t0 + u);
                    break;
                }
            }
        }
        best
    }

    /// The integral at `u` into segment `i`.
    fn paid_at_u(&self, i: usize, u: f64) -> f64 {
        self.integral(self.knots[i][0] + u)
    }

    /// Times where the speed table has a corner (knots, the stop), for steps to end on, in
    /// increasing order.
    fn corner_times(&self) -> impl Iterator<Item = f64> + '_ {
        let knots = self.knots.iter().skip(1).map(|k| k[0]);
        let stop = self.t_stop.is_finite().then_some(self.t_stop);
        knots
            .filter(|&k| k < self.t_stop)
            .chain(stop)
            .filter(|_| !self.jammed)
            .map(|c| c + self.t_start)
    }

    /// `Self::corner_times`, all of them.
    pub fn corners(&self) -> Vec<f64> {
        self.corner_times().collect()
    }

    /// The first corner after `after` (checked at every step: no list is made).
    pub fn next_corner(&self, after: f64) -> Option<f64> {
        self.corner_times().find(|&c| c > after)
    }

    /// Whether the speed jumps to rest at `t` (a stop on a bound at speed).
    pub fn stops_abruptly_at(&self, t: f64) -> bool {
        !self.jammed
            && self.t_stop.is_finite()
            && (t - self.t_start - self.t_stop).abs() <= 1e-9 * self.t_stop
            && self.table_speed(self.t_stop) != 0.0
    }

    /// Whether the drum is held (a jam, or an abrupt stop).
    pub fn jammed(&self) -> bool {
        self.jammed
    }

    /// Stop the drum at time `t` (a jam).
    pub fn stop(&mut self, t: f64) {
        self.paid_ref = self.paid(t);
        self.t_ref = t;
        self.jammed = true;
    }
}

/// Where `p0 + v0 (u - u0) + ...`, the integral of the speed `v0 + (v1 - v0) u / d` over a
/// segment from `u0` (at which it is `p0`), first reaches `goal` in `[u0, d]`.
fn reach(p0: f64, v0: f64, v1: f64, d: f64, u0: f64, goal: f64) -> Option<f64> {
    let a = if v1 == v0 { 0.0 } else { (v1 - v0) / d };
    // Speed at u0, and the quadratic 0.5 a w^2 + v w - (goal - p0) = 0 in w = u - u0.
    let v = v0 + a * u0;
    let gap = goal - p0;
    if gap == 0.0 {
        return Some(u0);
    }
    let roots = if a == 0.0 {
        if v == 0.0 { vec![] } else { vec![gap / v] }
    } else {
        let disc = v * v + 2.0 * a * gap;
        if disc < 0.0 {
            vec![]
        } else {
            let q = -0.5 * (v + disc.sqrt().copysign(v));
            let (qa, qb) = (0.5 * a, -gap);
            if q == 0.0 {
                vec![0.0]
            } else {
                vec![q / qa, qb / q]
            }
        }
    };
    roots
        .into_iter()
        .filter(|&w| w >= 0.0 && u0 + w <= d)
        .min_by(f64::total_cmp)
        .map(|w| u0 + w)
}

/// The checkpoint's form of a drum: the knots and history, or an older checkpoint's
/// trapezoid (`speed`, `ramp`), from which the same knots are rebuilt.
#[derive(Serialize, Deserialize)]
struct Record {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    knots: Option<Vec<[f64; 3]>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    speed: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    ramp: Option<f64>,
    paid_ref: f64,
    t_ref: f64,
    // JSON (the checkpoint) has no infinity: no stop is written as no key.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    t_stop: Option<f64>,
    #[serde(default)]
    t_start: f64,
    #[serde(default)]
    jammed: bool,
}

impl From<Record> for Drum {
    fn from(r: Record) -> Self {
        let t_stop = r.t_stop.unwrap_or(f64::INFINITY);
        let mut d = match r.knots {
            Some(knots) => Drum::from_knots(knots, t_stop),
            None => {
                // An older checkpoint's trapezoid; its speed 0 meant jammed.
                let speed = r.speed.unwrap_or(0.0);
                let mut d = Drum::trapezoid(speed, r.ramp.unwrap_or(0.0), t_stop);
                d.jammed = speed == 0.0;
                d
            }
        };
        d.paid_ref = r.paid_ref;
        d.t_ref = r.t_ref;
        d.t_start = r.t_start;
        d.jammed |= r.jammed;
        d
    }
}

impl From<Drum> for Record {
    fn from(d: Drum) -> Self {
        Self {
            knots: Some(d.knots),
            speed: None,
            ramp: None,
            paid_ref: d.paid_ref,
            t_ref: d.t_ref,
            t_stop: d.t_stop.is_finite().then_some(d.t_stop),
            t_start: d.t_start,
            jammed: d.jammed,
        }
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
            assert!(
                (d.paid(b) - area).abs() <= 1e-6 * (1.0 + area.abs()),
                "at {b}"
            );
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
        let reel = Reel::trapezoid(0.2, 20.0, Some(50.0));
        let d = reel.restarted(160.0, d.paid(160.0));
        assert_eq!(d.paid(160.0), at);
        assert_eq!(d.speed_at(160.0), 0.0);
        assert_eq!(d.corners(), [180.0, 320.0, 340.0]);
        assert!((d.paid(500.0) - 50.0).abs() < 1e-12);
        assert!((d.speed_at(200.0) - 0.2).abs() < 1e-15);
        // Nothing left: it stays still.
        let done = reel.restarted(160.0, 50.0);
        assert_eq!((done.paid(300.0), done.speed_at(200.0)), (50.0, 0.0));
        assert!(done.corners().is_empty());
        // No ramp: the full speed at once, stopping abruptly on the target.
        let quick = Reel::trapezoid(0.2, 0.0, Some(5.0)).restarted(10.0, 1.0);
        assert_eq!(quick.speed_at(10.0), 0.2);
        assert!(quick.stops_abruptly_at(30.0) && !quick.stops_abruptly_at(20.0));
        assert!((quick.paid(40.0) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn a_reel_in_trapezoid_is_the_reel_out_one_mirrored() {
        // 150 m in at 0.2 m/s with 20 s ramps: the same corners, every length negated.
        let out = Drum::profiled(0.2, 20.0, Some(150.0));
        let back = Reel::trapezoid(-0.2, 20.0, Some(-150.0)).drum();
        assert_eq!(out.corners(), back.corners());
        for t in [0.0, 5.0, 20.0, 300.0, 760.0, 770.0, 800.0] {
            assert_eq!(back.paid(t), -out.paid(t), "at {t}");
            assert_eq!(back.speed_at(t), -out.speed_at(t), "at {t}");
        }
        check_profile(&back, 800.0);
        // A short reel-in gets the triangle.
        let tri = Reel::trapezoid(-0.2, 20.0, Some(-1.0)).drum();
        assert!((tri.paid(30.0) + 1.0).abs() < 1e-12);
        assert!((tri.speed_at(10.0) + 0.1).abs() < 1e-15);
    }

    #[test]
    fn a_schedule_is_linear_between_rows_and_held_after_the_last() {
        let reel = Reel {
            profile: Profile::Schedule(vec![[10.0, 0.2], [20.0, 0.2], [40.0, -0.2]]),
            upper: None,
            lower: None,
        };
        let d = reel.drum();
        // Held before the first row, linear between, held after.
        assert_eq!(d.speed_at(5.0), 0.2);
        assert!((d.speed_at(30.0)).abs() < 1e-15);
        assert!((d.speed_at(35.0) + 0.1).abs() < 1e-15);
        assert_eq!(d.speed_at(100.0), -0.2);
        assert_eq!(d.corners(), [10.0, 20.0, 40.0]);
        check_profile(&d, 100.0);
        // 0.2 * 20 + (0.2 * 10 + 0 - 0.2 * 10) / 2 ... = 4 + 2 - 2 = 4 m at 40 s.
        assert!((d.paid(40.0) - 4.0).abs() < 1e-12, "{}", d.paid(40.0));
        assert!((d.paid(60.0) - 0.0).abs() < 1e-12, "{}", d.paid(60.0));
    }

    #[test]
    fn a_schedule_stops_exactly_where_its_length_reaches_a_bound() {
        // Out at 0.2 m/s for 100 s (20 m), a 10 s turn to -0.1 m/s (20.5 m at 110 s), then
        // in at 0.1 m/s to 5 m short of the start: 255 s more.
        let rows = vec![[0.0, 0.2], [100.0, 0.2], [110.0, -0.1]];
        let reel = Reel {
            profile: Profile::Schedule(rows),
            upper: Some(30.0),
            lower: Some(-5.0),
        };
        let d = reel.drum();
        let stop = *d.corners().last().unwrap();
        assert!((stop - 365.0).abs() < 1e-9, "{stop}");
        assert!((d.paid(stop) + 5.0).abs() < 1e-12);
        assert_eq!(d.paid(500.0), d.paid(stop));
        assert_eq!(d.speed_at(400.0), 0.0);
        assert!(d.stops_abruptly_at(stop) && !d.stops_abruptly_at(300.0));
        // The upper bound reached inside a ramp: 0 -> 1 m/s over 10 s pays 5 m; 2 m at
        // sqrt(2 * 2 / 0.1) = 6.32 s.
        let ramp = Reel {
            profile: Profile::Schedule(vec![[0.0, 0.0], [10.0, 1.0]]),
            upper: Some(2.0),
            lower: None,
        }
        .drum();
        let stop = ramp.corners()[0];
        assert!((stop - 40f64.sqrt()).abs() < 1e-12, "{stop}");
        assert!((ramp.paid(stop) - 2.0).abs() < 1e-12);
        // A release resumes the table at its time, from the length held.
        let mut d = reel.drum();
        d.stop(50.0);
        let d = reel.restarted(80.0, d.paid(80.0));
        assert!((d.paid(80.0) - 10.0).abs() < 1e-12);
        assert_eq!(d.speed_at(90.0), 0.2);
    }

    #[test]
    fn a_checkpoint_keeps_the_drum_and_an_older_one_reads() {
        let d = Drum::profiled(0.2, 20.0, Some(50.0));
        let back: Drum = serde_json::from_str(&serde_json::to_string(&d).unwrap()).unwrap();
        for t in [3.0, 100.0, 265.0, 300.0] {
            assert_eq!(back.paid(t), d.paid(t));
        }
        // The form before speed tables: speed, ramp, stop.
        let old =
            r#"{"speed":0.2,"paid_ref":0.0,"t_ref":0.0,"ramp":20.0,"t_stop":270.0,"t_start":0.0}"#;
        let old: Drum = serde_json::from_str(old).unwrap();
        for t in [3.0, 100.0, 265.0, 300.0] {
            assert_eq!(old.paid(t), d.paid(t));
            assert_eq!(old.speed_at(t), d.speed_at(t));
        }
        let jammed = r#"{"speed":0.0,"paid_ref":7.0,"t_ref":40.0}"#;
        let jammed: Drum = serde_json::from_str(jammed).unwrap();
        assert_eq!((jammed.paid(100.0), jammed.speed_at(100.0)), (7.0, 0.0));
        assert!(jammed.jammed());
    }
}
