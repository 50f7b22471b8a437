//! Newton-Raphson with a Jacobian-reuse policy (simplified Newton): the factorisation is kept
//! across iterations and steps while the residual contracts fast enough, and refreshed when it
//! does not. Convergence is the paper's rule, `|g|_2 / n <= tolerance`.
//!
//! A correction from an iterate that already meets the tolerance (a good predictor, with the
//! one correction [`Settings::min_iterations`] asks for) is accepted without evaluating the
//! residual after it while the factors' last measured contraction says it shrinks the
//! residual to at most half the tolerance ([`Settings::max_unchecked`]). That second residual
//! of a step was about a fifth of a paper case's run (case E: residuals 45 %, two a step), and
//! in the paper's cases no correction from a converged iterate left more than 0.6 of the
//! tolerance (A, D, E, G and J, every one checked).

use super::linear::LinearError;

/// A square nonlinear system `g(x) = 0` with a factorisable linearisation.
pub trait NonlinearSystem {
    fn dim(&self) -> usize;
    fn residual(&mut self, x: &[f64], g: &mut [f64]);
    /// Linearise at `x` and factorise.
    fn refresh(&mut self, x: &[f64]) -> Result<(), LinearError>;
    fn has_factors(&self) -> bool;
    /// Overwrite `rhs` with `J^-1 rhs` using the current factors.
    fn solve(&mut self, rhs: &mut [f64]);
}

/// [`Settings::refresh_cost`] of a case that does not set it: about what a refresh costs next
/// to an iteration on the structured solver's fine tethers (0.8 ms against 32 us at 4 x 16
/// elements), and on the unstretched matched model it rode through more of the slack/taut
/// switches than 16 did, for less time (BENCHMARKS.md).
pub const DEFAULT_REFRESH_COST: f64 = 32.0;

/// [`Settings::max_unchecked`] of a model without unresolved slack/taut switches: one solve
/// in 17 of those that could go unchecked measures the contraction again (a twentieth of the
/// evaluations saved; case E's factors, reused across thousands of steps, drift slowly).
pub const DEFAULT_MAX_UNCHECKED: u32 = 16;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JacobianPolicy {
    /// Fresh Jacobian and factorisation at every iteration (the reference).
    Full,
    /// Reuse the factorisation while the residual contracts by at least `contraction`.
    Reuse,
}

#[derive(Debug, Clone, Copy)]
pub struct Settings {
    pub tolerance: f64,
    pub max_iterations: usize,
    /// At least this many corrections per solve, even if the first guess already satisfies
    /// the tolerance (keeps the error of a good predictor from accumulating).
    pub min_iterations: usize,
    pub policy: JacobianPolicy,
    /// Refresh the Jacobian when `res_new / res_old` exceeds this (and the iterate has not
    /// converged). Small: a refresh is cheap next to a second iteration on every later step.
    pub contraction: f64,
    /// Also refresh when, at the last iteration's contraction, more than this many further
    /// iterations would be needed to converge (infinite: never on this ground).
    pub max_predicted: f64,
    /// The cost of a refresh in iterations, for the cost rule (infinite: the rule is off and
    /// `contraction` decides). With it, the reused factors are a rent-or-buy choice: every
    /// further iteration they need is rent, and they are refreshed once the rent paid since
    /// their refresh plus the iterations still predicted at the last contraction would exceed
    /// this. A Jacobian gone stale for good (a turning sail) is then refreshed after about this
    /// many extra iterations, and one disturbed for a few steps (an element switching between
    /// slack and taut) is ridden through, each at most about twice the cheaper choice's cost.
    pub refresh_cost: f64,
    /// At most this many solves in a row accept their last correction without evaluating the
    /// residual after it (0: every correction is checked). Such a correction starts from an
    /// iterate that met the tolerance and is the last one `min_iterations` asks for, and
    /// either it is a Newton step from fresh factors or the factors' last measured
    /// contraction `c < 1` ([`FactorUse::contraction`]) predicts
    /// `c |g| / n <= tolerance / 2`. The solve's residual is then the one measured before the
    /// correction. The checks in between measure the contraction again. Off where slack/taut
    /// switches make the Jacobian jump: a correction with a slack element's factors on a taut
    /// one multiplies the residual.
    pub max_unchecked: u32,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            max_iterations: 100,
            min_iterations: 1,
            policy: JacobianPolicy::Reuse,
            contraction: 0.01,
            max_predicted: f64::INFINITY,
            refresh_cost: f64::INFINITY,
            max_unchecked: 0,
        }
    }
}

#[derive(Debug, Clone, Default)]
pub struct Report {
    pub iterations: usize,
    pub refreshes: usize,
    pub residual: f64,
    /// `|g| / n` before each correction, then the final value (if it was evaluated:
    /// [`Settings::max_unchecked`]).
    pub history: Vec<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum Failure {
    #[error(
        "Newton did not converge in {iterations} iterations (residual history {})",
        tail(history)
    )]
    NoConvergence {
        iterations: usize,
        history: Vec<f64>,
    },
    #[error(
        "the residual became non-finite after {iterations} iterations (residual history {})",
        tail(history)
    )]
    NonFinite {
        iterations: usize,
        history: Vec<f64>,
    },
    #[error(transparent)]
    Linear(#[from] LinearError),
}

impl Failure {
    /// The residuals of the failed solve (empty for a linear-solver failure).
    pub fn history(&self) -> &[f64] {
        match self {
            Failure::NoConvergence { history, .. } | Failure::NonFinite { history, .. } => history,
            Failure::Linear(_) => &[],
        }
    }
}

/// The last few residuals for a message; the whole history goes to `summary.json`.
fn tail(history: &[f64]) -> String {
    const SHOWN: usize = 4;
    let last: Vec<String> = history
        .iter()
        .skip(history.len().saturating_sub(SHOWN))
        .map(|r| format!("{r:.3e}"))
        .collect();
    if history.len() > SHOWN {
        format!(
            "..., {} (last {SHOWN} of {})",
            last.join(", "),
            history.len()
        )
    } else {
        last.join(", ")
    }
}

/// What Newton has learnt of a set of factors since their refresh (part of a checkpoint).
#[derive(Debug, Clone, Copy, Default)]
pub struct FactorUse {
    /// Iterations beyond the first of each solve (the cost rule's rent,
    /// [`Settings::refresh_cost`]).
    pub rent: f64,
    /// The last measured contraction, `|g|` after a correction over `|g|` before it, of a
    /// correction with these factors reused, not fresh ([`Settings::max_unchecked`]; the
    /// integrator forgets it where the step size is not theirs).
    pub contraction: Option<f64>,
}

/// Workspace-owning Newton solver.
#[derive(Default)]
pub struct Newton {
    g: Vec<f64>,
    dx: Vec<f64>,
    x_old: Vec<f64>,
    g_old: Vec<f64>,
    /// Of the current factors.
    pub factors: FactorUse,
    /// Solves in a row that accepted their last correction unchecked (part of a checkpoint).
    pub unchecked: u32,
}

/// Euclidean norm in four interleaved partial sums: one running sum waits on each addition
/// (5 % of a small sail's step). Only Newton's tests read it, never the iterates.
fn norm(v: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let chunks = v.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for i in 0..4 {
            acc[i] += c[i] * c[i];
        }
    }
    let tail: f64 = rest.iter().map(|x| x * x).sum();
    ((acc[0] + acc[1]) + (acc[2] + acc[3]) + tail).sqrt()
}

impl Newton {
    /// Whether the correction just made from an iterate of residual `res` may be accepted
    /// without evaluating the residual after it ([`Settings::max_unchecked`]); `fresh`: the
    /// factors were linearised at that iterate.
    fn trusts(&self, set: &Settings, res: f64, fresh: bool) -> bool {
        set.policy == JacobianPolicy::Reuse
            && self.unchecked < set.max_unchecked
            && res <= set.tolerance
            && (fresh
                || self
                    .factors
                    .contraction
                    .is_some_and(|c| c < 1.0 && c * res <= 0.5 * set.tolerance))
    }

    pub fn solve<S: NonlinearSystem>(
        &mut self,
        sys: &mut S,
        x: &mut [f64],
        set: &Settings,
    ) -> Result<Report, Failure> {
        let n = sys.dim();
        self.g.resize(n, 0.0);
        self.dx.resize(n, 0.0);
        self.x_old.resize(n, 0.0);
        self.g_old.resize(n, 0.0);
        let scale = 1.0 / n as f64;
        let mut rep = Report::default();
        // Whether the current factors were linearised at the current iterate.
        let mut fresh = false;
        if set.policy == JacobianPolicy::Full || !sys.has_factors() {
            sys.refresh(x)?;
            rep.refreshes += 1;
            fresh = true;
            self.factors = FactorUse::default();
        }
        sys.residual(x, &mut self.g);
        let mut res = norm(&self.g) * scale;
        rep.history.push(res);
        loop {
            if !res.is_finite() {
                return Err(Failure::NonFinite {
                    iterations: rep.iterations,
                    history: rep.history,
                });
            }
            if res <= set.tolerance && rep.iterations >= set.min_iterations {
                rep.residual = res;
                return Ok(rep);
            }
            if rep.iterations >= set.max_iterations {
                return Err(Failure::NoConvergence {
                    iterations: rep.iterations,
                    history: rep.history,
                });
            }
            let g = &self.g;
            super::chunks_mut(&mut self.dx, |o, dx| {
                let n = dx.len();
                for (d, g) in dx.iter_mut().zip(&g[o..o + n]) {
                    *d = -g;
                }
            });
            sys.solve(&mut self.dx);
            std::mem::swap(&mut self.g, &mut self.g_old);
            // Keep the iterate for a step back, in the same pass.
            let dx = &self.dx;
            super::chunks_mut2(x, &mut self.x_old, |o, x, x_old| {
                let n = x.len();
                for ((xi, xo), d) in x.iter_mut().zip(x_old).zip(&dx[o..o + n]) {
                    *xo = *xi;
                    *xi += d;
                }
            });
            rep.iterations += 1;
            if rep.iterations >= set.min_iterations && self.trusts(set, res, fresh) {
                self.unchecked += 1;
                rep.residual = res;
                return Ok(rep);
            }
            sys.residual(x, &mut self.g);
            let mut new = norm(&self.g) * scale;
            // A fresh Newton step's contraction (quadratic: often 1e-6) says nothing of how
            // the factors do once reused: only a reused correction's is kept.
            if !fresh {
                self.factors.contraction = Some(new / res);
            }
            self.unchecked = 0;
            if new.is_nan() || new >= res {
                if !fresh {
                    // Stale factors made things worse: go back and linearise where we were.
                    x.copy_from_slice(&self.x_old);
                    std::mem::swap(&mut self.g, &mut self.g_old);
                    rep.history.push(res);
                    sys.refresh(x)?;
                    rep.refreshes += 1;
                    fresh = true;
                    self.factors = FactorUse::default();
                    continue;
                }
                // A fresh Newton step that does not decrease the residual (a slack/taut kink
                // makes full steps cycle): backtrack along it.
                let mut lambda = 0.5;
                while lambda >= 1.0 / 64.0 {
                    for ((xi, xo), d) in x.iter_mut().zip(&self.x_old).zip(&self.dx) {
                        *xi = xo + lambda * d;
                    }
                    sys.residual(x, &mut self.g);
                    new = norm(&self.g) * scale;
                    if new < res {
                        break;
                    }
                    lambda *= 0.5;
                }
            }
            rep.history.push(new);
            fresh = false;
            let converged = new <= set.tolerance && rep.iterations >= set.min_iterations;
            // Further iterations to converge at this contraction (if `new < res`).
            let predicted = || (set.tolerance / new).ln() / (new / res).ln();
            let by_cost = set.refresh_cost.is_finite();
            let slow = if by_cost {
                // Also buy when renting would run out of iterations before converging.
                new.is_nan() || new >= res || {
                    let more = predicted();
                    self.factors.rent + more.max(1.0) > set.refresh_cost
                        || rep.iterations as f64 + more > set.max_iterations as f64
                }
            } else {
                new.is_nan()
                    || new > set.contraction * res
                    || (set.max_predicted.is_finite()
                        && new > set.tolerance
                        && predicted() > set.max_predicted)
            };
            if set.policy == JacobianPolicy::Full || (slow && !converged) {
                sys.refresh(x)?;
                rep.refreshes += 1;
                fresh = true;
                self.factors = FactorUse::default();
            } else if !converged && by_cost {
                self.factors.rent += 1.0;
            }
            res = new;
        }
    }
}

#[cfg(test)]
mod message {
    #[test]
    fn a_failure_shows_only_the_last_residuals() {
        let history: Vec<f64> = (0..100).map(|i| 1.0 / (i + 1) as f64).collect();
        let text = super::tail(&history);
        assert_eq!(
            text.matches('e').count(),
            super::tail(&history[96..]).matches('e').count()
        );
        assert!(text.ends_with("(last 4 of 100)"), "{text}");
        assert!(text.contains("1.000e-2"), "{text}");
        assert_eq!(super::tail(&[1.0, 0.5]), "1.000e0, 5.000e-1");
    }
}

#[cfg(test)]
mod refresh_rules {
    use super::*;

    /// `g(x) = slope x - 1`, linearised at its slope when refreshed: a reused factor
    /// contracts the error by exactly `|1 - slope / factor|` an iteration.
    struct Line {
        slope: f64,
        factor: Option<f64>,
    }

    impl NonlinearSystem for Line {
        fn dim(&self) -> usize {
            1
        }
        fn residual(&mut self, x: &[f64], g: &mut [f64]) {
            g[0] = self.slope * x[0] - 1.0;
        }
        fn refresh(&mut self, _x: &[f64]) -> Result<(), LinearError> {
            self.factor = Some(self.slope);
            Ok(())
        }
        fn has_factors(&self) -> bool {
            self.factor.is_some()
        }
        fn solve(&mut self, rhs: &mut [f64]) {
            rhs[0] /= self.factor.expect("factored");
        }
    }

    fn by_cost(cost: f64) -> Settings {
        Settings {
            refresh_cost: cost,
            ..Settings::default()
        }
    }

    /// Solves at the given slopes from `x = 0`: (refreshes, iterations) of each.
    fn run(slopes: &[f64], set: &Settings) -> Vec<(usize, usize)> {
        let mut sys = Line {
            slope: 1.0,
            factor: None,
        };
        let mut newton = Newton::default();
        let mut counts = Vec::new();
        for &s in slopes {
            sys.slope = s;
            let mut x = [0.0];
            let rep = newton.solve(&mut sys, &mut x, set).expect("converges");
            assert!(
                (x[0] - 1.0 / s).abs() <= 2.0 * set.tolerance,
                "{x:?} at slope {s}"
            );
            counts.push((rep.refreshes, rep.iterations));
        }
        counts
    }

    /// A Jacobian that drifts for good (each solve's slope 1e-3 further from the factors'):
    /// the cost rule refreshes once the extra iterations reach its price, never later.
    #[test]
    fn a_stale_jacobian_is_refreshed_once_its_extra_iterations_reach_the_price() {
        let slopes: Vec<f64> = (0..200).map(|i| 1.0 + 1e-3 * i as f64).collect();
        for cost in [4.0, 8.0, 32.0] {
            let counts = run(&slopes, &by_cost(cost));
            let refreshes: usize = counts.iter().map(|c| c.0).sum();
            let extra: usize = counts.iter().map(|c| c.1 - 1).sum();
            // Every refresh but the first was bought with about `cost` iterations of rent.
            assert!(refreshes >= 2, "cost {cost}: {counts:?}");
            assert!(
                extra as f64 <= (refreshes as f64 + 1.0) * (cost + 2.0),
                "cost {cost}: {extra} extra iterations for {refreshes} refreshes"
            );
        }
        // A higher price buys less often.
        let total = |cost| {
            run(&slopes, &by_cost(cost))
                .iter()
                .map(|c| c.0)
                .sum::<usize>()
        };
        assert!(total(4.0) > total(32.0));
    }

    /// One disturbed solve (slope 1.05 between solves at 1): the cost rule rides through it
    /// on the factors it has, which fit again afterwards; the contraction rule refactorises
    /// at the disturbance and again after it.
    #[test]
    fn a_passing_disturbance_is_ridden_through_by_the_cost_rule() {
        let mut slopes = vec![1.0; 5];
        slopes.push(1.05);
        slopes.extend([1.0; 5]);
        let counts = run(&slopes, &by_cost(32.0));
        assert_eq!(counts.iter().map(|c| c.0).sum::<usize>(), 1, "{counts:?}");
        assert!(counts[5].1 > 2, "the disturbed solve iterates: {counts:?}");
        assert!(counts[6..].iter().all(|c| c.1 == 1), "{counts:?}");

        let counts = run(&slopes, &Settings::default());
        assert_eq!(counts.iter().map(|c| c.0).sum::<usize>(), 3, "{counts:?}");
        // Too slow to ride through at the price: refreshed at once.
        slopes[5] = 1.5;
        let counts = run(&slopes, &by_cost(32.0));
        assert_eq!(counts[5].0, 1, "{counts:?}");
    }

    /// [`Line`] counting its residual evaluations.
    struct Counted {
        line: Line,
        residuals: usize,
    }

    impl NonlinearSystem for Counted {
        fn dim(&self) -> usize {
            1
        }
        fn residual(&mut self, x: &[f64], g: &mut [f64]) {
            self.residuals += 1;
            self.line.residual(x, g);
        }
        fn refresh(&mut self, x: &[f64]) -> Result<(), LinearError> {
            self.line.refresh(x)
        }
        fn has_factors(&self) -> bool {
            self.line.has_factors()
        }
        fn solve(&mut self, rhs: &mut [f64]) {
            self.line.solve(rhs);
        }
    }

    /// Solves at `slopes`, the first from 0 (a refresh), each later one from its solution
    /// moved by `kick` (a predictor that meets the tolerance when `kick` is small): the
    /// solutions, each solve's residual evaluations, and the refreshes in all.
    fn from_good_guesses(
        slopes: &[f64],
        kick: f64,
        set: &Settings,
    ) -> (Vec<f64>, Vec<usize>, usize) {
        let mut sys = Counted {
            line: Line {
                slope: slopes[0],
                factor: None,
            },
            residuals: 0,
        };
        let mut newton = Newton::default();
        let (mut xs, mut evaluations, mut refreshes) = (Vec::new(), Vec::new(), 0);
        for (i, &s) in slopes.iter().enumerate() {
            sys.line.slope = s;
            sys.residuals = 0;
            let mut x = [if i == 0 { 0.0 } else { 1.0 / s + kick }];
            refreshes += newton
                .solve(&mut sys, &mut x, set)
                .expect("converges")
                .refreshes;
            xs.push(x[0]);
            evaluations.push(sys.residuals);
        }
        (xs, evaluations, refreshes)
    }

    /// From a guess that meets the tolerance, the one correction `min_iterations` asks for
    /// goes unchecked while the factors contract, `max_unchecked` solves in a row, the next
    /// one checked; the solutions are those of checking every correction, bit for bit. The
    /// first solve after the refresh is checked: a fresh Newton step's contraction says
    /// nothing of the factors reused.
    #[test]
    fn corrections_from_converged_guesses_go_unchecked_between_checks() {
        let slopes = [1.0 + 1e-3; 12];
        let checked = from_good_guesses(&slopes, 1e-11, &Settings::default());
        assert!(checked.1[1..].iter().all(|&e| e == 2), "{checked:?}");
        let set = Settings {
            max_unchecked: 4,
            ..Settings::default()
        };
        let (xs, evaluations, _) = from_good_guesses(&slopes, 1e-11, &set);
        assert_eq!(evaluations, [2, 2, 1, 1, 1, 1, 2, 1, 1, 1, 1, 2]);
        assert_eq!(xs, checked.0);
        // A guess that misses the tolerance is always checked.
        let (_, evaluations, _) = from_good_guesses(&slopes, 1e-6, &set);
        assert!(evaluations.iter().all(|&e| e >= 2), "{evaluations:?}");
    }

    /// A Jacobian that jumps between checks (slope 0.5 to 1.6: the old factors multiply the
    /// residual by 2.2 a correction) is found by the next check, which refreshes the
    /// factors; until then the unchecked corrections leave 2.2 times their guesses'
    /// residual. Without unchecked corrections the first solve at the new slope refreshes.
    #[test]
    fn a_jacobian_that_jumps_between_checks_is_refreshed_at_the_next() {
        let set = Settings {
            max_unchecked: 4,
            ..Settings::default()
        };
        let mut slopes = vec![0.5; 3];
        slopes.extend([1.6; 6]);
        let kick = 1e-11;
        let (xs, evaluations, refreshes) = from_good_guesses(&slopes, kick, &set);
        // Solve 1 checks the factors, 2 is unchecked on them, 3-5 on the jumped ones, 6
        // checked: worse than its guess, back to it and refreshed there; 7 checks the new
        // factors, which then go unchecked.
        assert_eq!(evaluations, [2, 2, 1, 1, 1, 1, 2, 2, 1], "{evaluations:?}");
        assert_eq!(refreshes, 2);
        for (i, (x, s)) in xs.iter().zip(&slopes).enumerate() {
            let left = (s * x - 1.0).abs() / (s * kick);
            let bound = if (3..=5).contains(&i) {
                2.3
            } else {
                1.0 + 1e-4
            };
            assert!(
                left <= bound,
                "solve {i}: {left} of the guess's residual left"
            );
        }
        let (_, evaluations, refreshes) = from_good_guesses(&slopes, kick, &Settings::default());
        assert_eq!(refreshes, 2);
        assert!(evaluations.iter().all(|&e| e >= 2), "{evaluations:?}");
    }

    /// Stale factors that would converge, but not within the iterations allowed: bought, not
    /// rented, whatever the rent.
    #[test]
    fn the_cost_rule_refreshes_where_renting_would_run_out_of_iterations() {
        let set = Settings {
            max_iterations: 10,
            ..by_cost(32.0)
        };
        // Factors of slope 1 on slope 1.3: 0.23 an iteration, about 15 to converge.
        let counts = run(&[1.0, 1.3], &set);
        assert_eq!(counts[1].0, 1, "{counts:?}");
        assert!(counts[1].1 <= 3, "{counts:?}");
    }
}
