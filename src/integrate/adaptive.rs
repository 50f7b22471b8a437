//! Step-size control for the 2-stage Gauss-Legendre method: a local error estimate by step
//! doubling and a PI controller (Gustafsson; the constants of Hairer & Wanner's codes).
//!
//! Why step doubling and not an embedded formula from the stage values: Gauss-Legendre has no
//! embedded lower-order solution of its own stages, and the estimates Hairer's RADAU and GAUSS
//! codes build need `f` at the step start and an extra solve with the Newton matrix, both of
//! which are awkward for this index-2 DAE (the multipliers and the drum's prescribed motion
//! have no explicit derivative at `t_n`). Two half steps against one full step estimate the
//! error of the method actually used, on the states and constraints actually solved, with the
//! asymptotically correct size `|y_h/2 - y_h| / (2^4 - 1)`; the two halves are kept (the
//! solution stays the symplectic method's, no extrapolation). The cost is three solves per
//! step instead of one, paid back many times over where the paper's dt over-resolves.
//!
//! What the error norm weighs ([`error_norm`], with the groups the model gives:
//! [`crate::system::Model::error_groups`]). The hub's position, velocity, attitude and rate,
//! and per tether its node positions and its node velocities, are groups; the norm is the
//! largest group's RMS, so that one tether's or the hub's error is not diluted by the
//! thousands of states of the others. Each group's weight is `atol + rtol scale`, its scale
//! the largest magnitude among its states, measured from the hub for a tether's and taken
//! as lengths of vectors, so that it does not turn with the sail (the model says how). Each
//! group's estimate uses its own order: 4 for positions, 2 for velocities
//! ([`VELOCITY_ORDER`]), measured on the pendulum in `gauss_legendre`'s tests.
//! Left out: the material coordinates and their rates (prescribed by the couplings), the
//! multipliers (algebraic, not states: the tensions and the drum force are computed from the
//! state and the multipliers, and are not error-controlled themselves), and by default the
//! along-tether motion of the inner nodes ([`crate::system::AlongTether`]): the elements'
//! axial vibration (`omega = sqrt(2 EA / mu) / ell`, about 350 rad/s for the paper's 20 m
//! elements), excited by every split and undamped at `tether.axial_damping = 0`. No angle or
//! wrap time depends on its phase; resolving it held case E's step near 0.01 s (42,659 steps
//! against 2,557 without it). Gauss-Legendre is A-stable and symplectic, so an axial mode it
//! does not resolve keeps its amplitude instead of growing, and its mean, the static
//! stretch, is right. The remote units' along-tether motion, their bounce on the tethers
//! (1-5 rad/s), is in: the tensions follow it. The one place the axial mode is dangerous, an
//! element switching between slack and taut at `omega h > 1`, is checked separately
//! ([`crate::system::Model::unresolved_slack_change`]).
//!
//! Cost per step. Every step ends on the next output row, so `output.interval_s` caps dt
//! (0.5 s for the paper's cases: 1,500 steps for case E at least). The Newton matrix depends
//! on `h` (its stiff axial part by `h^2 omega^2`), so the integrator keeps two sets of
//! factors, for `h` and for `h / 2`, each reused only for its own step size; the controller
//! holds `h` when it would grow by less than 20 % (as RADAU5), and the steps to a landing are
//! made even, so that a steady proposal repeats the same `h` and needs no new factors. At
//! large `h` those factors go stale quickly (the tethers turn, and `h^2 omega^2` amplifies
//! it), and a refresh costs about as much as 15 iterations with the old ones: Newton refreshes
//! only when an iteration shrinks the residual by less than [`NEWTON_CONTRACTION`] or when, at
//! the rate of the last iteration, more than [`NEWTON_PREDICTED`] would still be needed. The half
//! steps are taken first; the full step starts from their stage polynomials.

use serde::{Deserialize, Serialize};

/// Newton refreshes its factors when an iteration shrinks the residual by less than this
/// factor (the fixed step's 0.01 refreshed nearly every solve at large `h`: the module doc).
pub const NEWTON_CONTRACTION: f64 = 0.9;

/// ... or when, at the contraction of its last iteration, Newton would need more than this
/// many further iterations (a refresh costs about 15 on case E's meshes).
pub const NEWTON_PREDICTED: f64 = 8.0;

/// Global order of the method in the states at position level (the local error is
/// `O(h^5)`).
pub const ORDER: i32 = 4;

/// Global order in the velocities. With the couplings at velocity level (an index-2 DAE), the
/// 2-stage Gauss-Legendre method keeps order 4 in the positions but only order 2 in the
/// velocities (Hairer, Lubich & Roche: order `s` for even `s`); the repository's pendulum
/// shows both (`gauss_legendre`'s tests).
pub const VELOCITY_ORDER: i32 = 2;

/// A state that no group holds ([`ErrorGroups::of_state`]): prescribed, or left out.
pub const LEFT_OUT: u32 = u32::MAX;

/// How the states enter the error norm: each in one group (or [`LEFT_OUT`]), each group with
/// the global order of its states' error and the reference magnitude of its weights.
#[derive(Debug, Clone, Default)]
pub struct ErrorGroups {
    /// Per state: its group, or [`LEFT_OUT`].
    pub of_state: Vec<u32>,
    /// Per group: the global order `q` of its error (the step-doubling estimate is
    /// `(fine - coarse) / (2^q - 1)`).
    pub order: Vec<i32>,
    /// Per group: its reference magnitude (the weight is `atol + rtol scale`).
    pub scale: Vec<f64>,
}

impl ErrorGroups {
    pub fn clear(&mut self, n_states: usize) {
        self.of_state.clear();
        self.of_state.resize(n_states, LEFT_OUT);
        self.order.clear();
        self.scale.clear();
    }

    /// A new group of order `order` and reference magnitude `scale` holding `states`.
    pub fn push(&mut self, order: i32, scale: f64, states: impl IntoIterator<Item = usize>) {
        let g = self.order.len() as u32;
        self.order.push(order);
        self.scale.push(scale);
        for i in states {
            self.of_state[i] = g;
        }
    }
}

/// The error norm of a step-doubling pair: per group the RMS over its states of the estimate
/// `(fine - coarse) / (2^q - 1)` weighted by `1 / w`, then the largest group (so that one
/// remote unit's error is not diluted by the thousands of states that have none; a NaN
/// anywhere gives a NaN). Below 1 the step is accepted.
pub fn error_norm(coarse: &[f64], fine: &[f64], groups: &ErrorGroups, rtol: f64, atol: f64) -> f64 {
    let n = groups.order.len();
    let (mut sum, mut count) = (vec![0.0; n], vec![0usize; n]);
    for (i, &g) in groups.of_state.iter().enumerate() {
        if g != LEFT_OUT {
            let g = g as usize;
            sum[g] += (fine[i] - coarse[i]).powi(2);
            count[g] += 1;
        }
    }
    let mut worst = 0.0f64;
    for g in (0..n).filter(|&g| count[g] > 0) {
        let richardson = 1.0 / (2f64.powi(groups.order[g]) - 1.0);
        let w = atol + rtol * groups.scale[g];
        let e = (sum[g] / count[g] as f64).sqrt() * richardson / w;
        if e.is_nan() {
            return e;
        }
        worst = worst.max(e);
    }
    worst
}

/// The PI controller's memory (part of a checkpoint, so a resumed run continues bit for bit).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Controller {
    /// The step to try next (s).
    pub h: f64,
    /// Error norm of the last accepted step (1e-4 floor; the I part of the PI law).
    pub err_prev: f64,
}

const SAFETY: f64 = 0.9;
const MAX_GROWTH: f64 = 5.0;
const MAX_SHRINK: f64 = 0.2;
const HOLD: f64 = 1.2;

impl Controller {
    pub fn new(h: f64) -> Self {
        Self { h, err_prev: 1e-4 }
    }

    /// After an accepted step of size `h` with error norm `err`: the next step,
    /// `h 0.9 err^-a err_prev^b`, `a = 1/(p + 1) - 0.75 b`, `b = 0.04` (Hairer's DOPRI5
    /// stabilised PI law, Hairer, Norsett & Wanner I, II.4), the factor within [0.2, 5].
    /// `p` is the positions' order even where the velocities set the norm: their estimate
    /// behaves as `h^5` more than `h^3` at the steps taken, and the exponent `1/3` let the step
    /// grow into rejections (deploy-2km: 2,290 rejected of 24,803 steps against 48 of 25,067,
    /// 5.9 s against 4.5 s).
    pub fn accept(&mut self, h: f64, err: f64) {
        let b = 0.04;
        let a = 1.0 / (ORDER + 1) as f64 - 0.75 * b;
        let err = err.max(1e-10);
        let fac = SAFETY * err.powf(-a) * self.err_prev.powf(b);
        // A small growth is not worth new Newton factors (RADAU5 holds h for 1 <= fac <= 1.2).
        self.h = if (1.0..=HOLD).contains(&fac) {
            h
        } else {
            h * fac.clamp(MAX_SHRINK, MAX_GROWTH)
        };
        self.err_prev = err.max(1e-4);
    }

    /// After a step of size `h` rejected for its error norm `err > 1`: an elementary shrink,
    /// `h 0.9 err^(-1/(p+1))`, at least by the factor 0.2.
    pub fn reject(&mut self, h: f64, err: f64) {
        let fac = SAFETY * err.powf(-1.0 / (ORDER + 1) as f64);
        self.h = h * if fac.is_finite() {
            fac.clamp(MAX_SHRINK, SAFETY)
        } else {
            MAX_SHRINK
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_group(order: i32, scale: f64, n: usize) -> ErrorGroups {
        let mut g = ErrorGroups::default();
        g.clear(n);
        g.push(order, scale, 0..n);
        g
    }

    #[test]
    fn norm_is_one_at_the_tolerance() {
        // A difference of (2^q - 1)(atol + rtol scale) in every state is an error of 1, for
        // either order.
        let (rtol, atol) = (1e-6, 1e-8);
        for q in [ORDER, VELOCITY_ORDER] {
            let fine = [2.0, -3.0];
            let tol = atol + rtol * 3.0;
            let coarse = fine.map(|y| y + (2f64.powi(q) - 1.0) * tol);
            let e = error_norm(&coarse, &fine, &one_group(q, 3.0, 2), rtol, atol);
            assert!((e - 1.0).abs() < 1e-9, "{e}");
        }
    }

    #[test]
    fn one_group_s_error_is_not_diluted_by_the_others() {
        // 1,000 states without error beside 3 at the tolerance: the norm is the worst group's.
        let (rtol, atol) = (1e-6, 0.0);
        let mut g = ErrorGroups::default();
        g.clear(1003);
        g.push(ORDER, 1.0, 0..1000);
        g.push(VELOCITY_ORDER, 1.0, 1000..1003);
        let fine = vec![1.0; 1003];
        let mut coarse = fine.clone();
        coarse[1000..].iter_mut().for_each(|c| *c += 3.0 * rtol);
        let e = error_norm(&coarse, &fine, &g, rtol, atol);
        assert!((e - 1.0).abs() < 1e-9, "{e}");
        // A left-out state's difference counts for nothing.
        let mut g2 = one_group(ORDER, 1.0, 1003);
        g2.of_state[1000..].iter_mut().for_each(|s| *s = LEFT_OUT);
        assert_eq!(error_norm(&coarse, &fine, &g2, rtol, atol), 0.0);
        // A NaN anywhere rejects the step.
        coarse[5] = f64::NAN;
        assert!(error_norm(&coarse, &fine, &g, rtol, atol).is_nan());
    }

    #[test]
    fn controller_grows_on_small_errors_and_shrinks_on_large() {
        let mut c = Controller::new(1.0);
        c.accept(1.0, 1e-3);
        assert!(c.h > 1.0 && c.h <= MAX_GROWTH);
        let mut c = Controller::new(1.0);
        c.accept(1.0, 1.0);
        assert!(c.h < 1.0);
        c.reject(1.0, 1e6);
        assert!((c.h - MAX_SHRINK).abs() < 1e-15);
        c.reject(1.0, f64::NAN);
        assert!((c.h - MAX_SHRINK).abs() < 1e-15);
    }
}
