//! 2-stage Gauss-Legendre collocation (4th order, symplectic) of the DAE, with the stage
//! multipliers as unknowns (MODEL.md section 9, erratum 1: `b = (1/2, 1/2)`).
//!
//! Unknowns of one step: `B = (K_1, K_2, lambda^(1), lambda^(2))`. Stage `i` residual:
//! `[A(Z_i) K_i - f(Z_i, lambda^(i), t_i); C_v(Z_i, t_i)]`, `Z_i = Z_n + dt sum_j a_ij K_j`.

use super::linear::{LinearError, SparseLu};
use super::newton::{self, Newton, NonlinearSystem, Report, Settings};
use super::{Dae, StageJacobian, Triplets};

pub const STAGES: usize = 2;
const S3: f64 = 0.288_675_134_594_812_9; // sqrt(3) / 6
pub const C: [f64; 2] = [0.5 - S3, 0.5 + S3];
pub const A: [[f64; 2]; 2] = [[0.25, 0.25 - S3], [0.25 + S3, 0.25]];
pub const B: [f64; 2] = [0.5, 0.5];

/// The stage equations of one step as a [`NonlinearSystem`].
struct StageSystem<'a, D: Dae> {
    dae: &'a D,
    t: f64,
    dt: f64,
    z0: &'a [f64],
    ws: &'a mut Workspace,
}

/// Everything a step allocates, kept between steps.
#[derive(Default)]
pub struct Workspace {
    zs: [Vec<f64>; 2],
    r: Vec<f64>,
    jac: StageJacobian,
    newton_jac: Triplets,
    lu: Option<SparseLu>,
    structure: u64,
    /// Factorisations done with solvers of earlier meshes.
    retired: u64,
}

impl<D: Dae> StageSystem<'_, D> {
    fn nz(&self) -> usize {
        self.dae.n_states()
    }

    fn nl(&self) -> usize {
        self.dae.n_multipliers()
    }

    /// Stage states `Z_i` from the stage derivatives in `x`.
    fn stage_states(&mut self, x: &[f64]) {
        let nz = self.nz();
        for i in 0..STAGES {
            let zi = &mut self.ws.zs[i];
            zi.resize(nz, 0.0);
            for m in 0..nz {
                zi[m] = self.z0[m] + self.dt * (A[i][0] * x[m] + A[i][1] * x[nz + m]);
            }
        }
    }

    /// Global row of stage `i`'s local row `r`.
    fn row(&self, i: usize, r: usize) -> usize {
        let (nz, nl) = (self.nz(), self.nl());
        if r < nz {
            i * nz + r
        } else {
            2 * nz + i * nl + (r - nz)
        }
    }
}

impl<D: Dae> NonlinearSystem for StageSystem<'_, D> {
    fn dim(&self) -> usize {
        2 * (self.nz() + self.nl())
    }

    fn residual(&mut self, x: &[f64], g: &mut [f64]) {
        let (nz, nl) = (self.nz(), self.nl());
        self.stage_states(x);
        self.ws.r.resize(nz + nl, 0.0);
        for i in 0..STAGES {
            let k = &x[i * nz..(i + 1) * nz];
            let lam = &x[2 * nz + i * nl..2 * nz + (i + 1) * nl];
            self.dae.residual(
                self.t + C[i] * self.dt,
                &self.ws.zs[i],
                k,
                lam,
                &mut self.ws.r,
            );
            g[i * nz..(i + 1) * nz].copy_from_slice(&self.ws.r[..nz]);
            g[2 * nz + i * nl..2 * nz + (i + 1) * nl].copy_from_slice(&self.ws.r[nz..]);
        }
    }

    fn refresh(&mut self, x: &[f64]) -> Result<(), LinearError> {
        let (nz, nl) = (self.nz(), self.nl());
        self.stage_states(x);
        let mut nj = std::mem::take(&mut self.ws.newton_jac);
        nj.clear();
        for i in 0..STAGES {
            let k = &x[i * nz..(i + 1) * nz];
            let lam = &x[2 * nz + i * nl..2 * nz + (i + 1) * nl];
            let mut jac = std::mem::take(&mut self.ws.jac);
            self.dae
                .jacobian(self.t + C[i] * self.dt, &self.ws.zs[i], k, lam, &mut jac);
            for n in 0..jac.dk.len() {
                nj.push(
                    self.row(i, jac.dk.rows[n]),
                    i * nz + jac.dk.cols[n],
                    jac.dk.vals[n],
                );
            }
            for n in 0..jac.dz.len() {
                let r = self.row(i, jac.dz.rows[n]);
                for (j, a) in A[i].iter().enumerate() {
                    nj.push(r, j * nz + jac.dz.cols[n], self.dt * a * jac.dz.vals[n]);
                }
            }
            for n in 0..jac.dl.len() {
                nj.push(
                    self.row(i, jac.dl.rows[n]),
                    2 * nz + i * nl + jac.dl.cols[n],
                    jac.dl.vals[n],
                );
            }
            self.ws.jac = jac;
        }
        let structure = self.dae.structure();
        if self.ws.lu.is_none() || self.ws.structure != structure {
            self.ws.retired += self.ws.lu.as_ref().map_or(0, |l| l.factorizations);
            self.ws.lu = Some(SparseLu::analyze(self.dim(), &nj.rows, &nj.cols)?);
            self.ws.structure = structure;
        }
        let res = self
            .ws
            .lu
            .as_mut()
            .map(|lu| lu.factor(&nj.vals))
            .unwrap_or(Ok(()));
        self.ws.newton_jac = nj;
        res
    }

    fn has_factors(&self) -> bool {
        self.ws.structure == self.dae.structure()
            && self.ws.lu.as_ref().is_some_and(|lu| lu.is_factored())
    }

    fn solve(&mut self, rhs: &mut [f64]) {
        if let Some(lu) = self.ws.lu.as_mut() {
            lu.solve(rhs);
        }
    }
}

/// The integrator: owns the Newton unknowns of the last step (the predictor's history).
#[derive(Default)]
pub struct GaussLegendre {
    pub settings: Settings,
    ws: Workspace,
    newton: Newton,
    /// Stage unknowns of the last accepted step, and the structure they belong to.
    last: Vec<f64>,
    last_structure: Option<u64>,
    trial: Vec<f64>,
    /// Final `|g| / n` of the last step.
    pub last_residual: f64,
}

#[derive(Debug, Clone)]
pub struct StepReport {
    pub newton: Report,
}

impl GaussLegendre {
    pub fn new(settings: Settings) -> Self {
        Self {
            settings,
            ..Default::default()
        }
    }

    /// Numeric factorisations done so far.
    pub fn factorizations(&self) -> u64 {
        self.ws.lu.as_ref().map_or(0, |l| l.factorizations) + self.ws.retired
    }

    /// Forget the predictor history (after an event that changes the solution's smoothness).
    pub fn reset_history(&mut self) {
        self.last_structure = None;
    }

    /// Stage derivatives `K_i` and multipliers `lambda^(i)` of the last accepted step.
    pub fn last_stages(&self) -> &[f64] {
        &self.last
    }

    /// Advance `z` from `t` to `t + dt`.
    pub fn step<D: Dae>(
        &mut self,
        dae: &D,
        t: f64,
        dt: f64,
        z: &mut [f64],
    ) -> Result<StepReport, newton::Failure> {
        let (nz, nl) = (dae.n_states(), dae.n_multipliers());
        let n = 2 * (nz + nl);
        self.trial.resize(n, 0.0);
        if self.last_structure == Some(dae.structure()) && self.last.len() == n {
            // Extrapolate the linear stage-derivative polynomial through (c_1, K_1), (c_2, K_2)
            // to the next step's stage times (same for the multipliers).
            for i in 0..STAGES {
                let w = (1.0 + C[i] - C[0]) / (C[1] - C[0]);
                for m in 0..nz {
                    self.trial[i * nz + m] = self.last[m] + w * (self.last[nz + m] - self.last[m]);
                }
                for m in 0..nl {
                    let (a, b) = (self.last[2 * nz + m], self.last[2 * nz + nl + m]);
                    self.trial[2 * nz + i * nl + m] = a + w * (b - a);
                }
            }
        } else {
            self.trial.fill(0.0);
        }
        let mut sys = StageSystem {
            dae,
            t,
            dt,
            z0: &*z,
            ws: &mut self.ws,
        };
        let rep = self
            .newton
            .solve(&mut sys, &mut self.trial, &self.settings)?;
        for m in 0..nz {
            z[m] += dt * (B[0] * self.trial[m] + B[1] * self.trial[nz + m]);
        }
        std::mem::swap(&mut self.last, &mut self.trial);
        self.last_residual = rep.residual;
        self.last_structure = Some(dae.structure());
        Ok(StepReport { newton: rep })
    }
}
