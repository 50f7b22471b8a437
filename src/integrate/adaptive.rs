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
//! What the error norm weighs. The node positions and velocities enter without their
//! components along the tether ([`crate::system::Model::drop_axial_difference`]): what is
//! followed in time is the motion transverse to the tether (libration, string modes, the
//! hub), not the axial vibration of the elements. That vibration (`omega = sqrt(2 EA / mu) /
//! ell`, about 350 rad/s for the paper's 20 m elements) is excited by every split, is
//! undamped at `tether.axial_damping = 0`, and no result depends on its phase: the Table 4
//! angles and the wrap times are the libration's. Gauss-Legendre is A-stable and symplectic,
//! so an axial mode it does not resolve keeps its amplitude (`|R(i omega h)| = 1`) instead of
//! growing, and its mean, the static stretch, is right. With it in the norm case E held dt at
//! ~0.01 s for 42,659 steps; without it the step reaches the output interval (2,557 steps)
//! and Table 4 is unchanged to 1e-5 deg (BENCHMARKS.md). The one place the axial mode is
//! dangerous, an element switching between slack and taut at `omega h > 1`, is checked
//! separately ([`crate::system::Model::unresolved_slack_change`]). The axial positions still
//! enter through the constraints and the transverse error they cause.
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

/// Order of the method (the local error is `O(h^5)`).
pub const ORDER: i32 = 4;

/// Weighted RMS norm of the local error estimate `(fine - coarse) / (2^p - 1)` with weights
/// `atol + rtol max(|start|, |fine|, scale)` per component (`scale`: a reference magnitude of
/// the component's kind); below 1 the step is accepted.
pub fn error_norm(
    start: &[f64],
    coarse: &[f64],
    fine: &[f64],
    scale: &[f64],
    rtol: f64,
    atol: f64,
) -> f64 {
    let richardson = 1.0 / (2f64.powi(ORDER) - 1.0);
    let mut sum = 0.0;
    for i in 0..start.len() {
        let w = atol + rtol * start[i].abs().max(fine[i].abs()).max(scale[i]);
        let e = (fine[i] - coarse[i]) * richardson / w;
        sum += e * e;
    }
    (sum / start.len().max(1) as f64).sqrt()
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

    #[test]
    fn norm_is_one_at_the_tolerance() {
        // A difference of 15 (atol + rtol |y|) in every component is an error of 1.
        let (rtol, atol) = (1e-6, 1e-8);
        let start = [2.0, -3.0];
        let fine = [2.0, -3.0];
        let coarse: Vec<f64> = start
            .iter()
            .map(|y: &f64| y + 15.0 * (atol + rtol * y.abs()))
            .collect();
        let e = error_norm(&start, &coarse, &fine, &[0.0; 2], rtol, atol);
        assert!((e - 1.0).abs() < 1e-9, "{e}");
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
