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

use serde::{Deserialize, Serialize};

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
        self.h = h * fac.clamp(MAX_SHRINK, MAX_GROWTH);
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
