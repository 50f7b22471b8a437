//! 2-stage Gauss-Legendre collocation (4th order, symplectic) of the DAE, with the stage
//! multipliers as unknowns (MODEL.md section 9, erratum 1: `b = (1/2, 1/2)`).
//!
//! Unknowns of one step: `B = (K_1, K_2, lambda^(1), lambda^(2))`. Stage `i` residual:
//! `[A(Z_i) K_i - f(Z_i, lambda^(i), t_i); C_v(Z_i, t_i)]`, `Z_i = Z_n + dt sum_j a_ij K_j`.

use super::assembly::{PartSink, ReplaySink};
use super::linear::{LinearError, SparseLu};
use super::lu::{Lu, SolverKind};
use super::newton::{self, FactorUse, Newton, NonlinearSystem, Report, Settings};
use super::structured::{Analysis, BlockGroup, Blocks, FactorPrecision, StructuredLu};
use super::{Coupling, Dae, StageJacobian, Triplets};
use std::sync::{Mutex, MutexGuard};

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
    /// Reuse factors only if they were made for this `dt` (adaptive steps; see
    /// [`GaussLegendre::set_factor_cache`]).
    match_dt: bool,
    /// `"auto"`'s threshold for the structured solver ([`auto_from`]).
    auto_from: usize,
}

/// Everything a step allocates, kept between steps.
#[derive(Default)]
pub struct Workspace {
    zs: [Vec<f64>; 2],
    r: Vec<f64>,
    jac: StageJacobian,
    part_jacs: PartJacobians,
    /// Newton matrices added part by part in parallel, so far.
    parallel_assemblies: u64,
    newton_jac: Triplets,
    lu: Option<Lu>,
    /// The structured solver's layout of the Newton unknowns for `structure`, until its
    /// analysis (`None` with no `lu`: the sparse LU).
    blocks: Option<Blocks>,
    kind: SolverKind,
    precision: FactorPrecision,
    structure: u64,
    /// Factorisations done with solvers of earlier meshes (or dropped), their chains
    /// that failed the single-precision check ([`Lu::single_rejected`]), and those that went
    /// to the sparse LU ([`Lu::fallbacks`]).
    retired: u64,
    retired_rejected: u64,
    retired_fallbacks: u64,
    /// Where the current factors were linearised: `(t, dt, z0, x)`. With it a restored run
    /// rebuilds exactly the factors it had, and so continues bit for bit.
    jac_point: Option<JacPoint>,
}

/// One Jacobian part's entries per thread, for the parts computed in parallel
/// ([`StageSystem::add_parts`], [`StageSystem::analyse_parts`]).
#[derive(Default)]
struct PartJacobians(Vec<Mutex<StageJacobian>>);

impl PartJacobians {
    /// One for each of `threads` threads.
    fn sized_for(&mut self, threads: usize) -> &Self {
        if self.0.len() != threads {
            self.0 = (0..threads).map(|_| Default::default()).collect();
        }
        self
    }

    /// The calling thread's: each thread takes its own, so none is waited on. (A thread
    /// that holds its own already, a model's `jacobian_part` having handed it another part
    /// through rayon, gets a new one.)
    fn of_this_thread(&self) -> Held<'_> {
        let at = rayon::current_thread_index().unwrap_or(0) % self.0.len();
        match self.0[at].try_lock() {
            Ok(jac) => Held::Kept(jac),
            Err(std::sync::TryLockError::Poisoned(e)) => Held::Kept(e.into_inner()),
            Err(std::sync::TryLockError::WouldBlock) => Held::New(StageJacobian::default()),
        }
    }
}

/// A thread's Jacobian workspace ([`PartJacobians::of_this_thread`]).
enum Held<'a> {
    Kept(MutexGuard<'a, StageJacobian>),
    New(StageJacobian),
}

impl std::ops::Deref for Held<'_> {
    type Target = StageJacobian;
    fn deref(&self) -> &StageJacobian {
        match self {
            Held::Kept(j) => j,
            Held::New(j) => j,
        }
    }
}

impl std::ops::DerefMut for Held<'_> {
    fn deref_mut(&mut self) -> &mut StageJacobian {
        match self {
            Held::Kept(j) => j,
            Held::New(j) => j,
        }
    }
}

impl Workspace {
    /// Count the work of factors about to be dropped.
    fn retire(&mut self, lu: Option<&Lu>) {
        if let Some(l) = lu {
            self.retired += l.factorizations();
            self.retired_rejected += l.single_rejected();
            self.retired_fallbacks += l.fallbacks();
        }
    }
}

/// From this many Newton unknowns on, the structured solver takes the model's prescribed
/// pairs out of its blocks ([`stage_blocks`]). Below, the blocks stay in cache and the
/// pairs' extra passes cost more than the smaller blocks save: matched pre-stretched sail of
/// 4 x 8 elements (696 unknowns) about 6 % slower apart; 4 x 16 (1,272) level; 100 x 32
/// 1.29x faster (BENCHMARKS.md).
const PRESCRIBED_APART_UNKNOWNS: usize = 1024;

/// `"auto"`'s threshold for the structured solver: lowest with the adaptive mode's factor
/// cache, which refactorises at every new step size; then for a model whose Newton matrix is
/// refactorised often ([`GaussLegendre::set_frequent_refactorisation`]); highest otherwise,
/// where the per-step solve decides and the sparse LU's is the faster one.
fn auto_from(adaptive: bool, frequent: bool) -> usize {
    if adaptive {
        super::lu::AUTO_STRUCTURED_UNKNOWNS_ADAPTIVE
    } else if frequent {
        super::lu::AUTO_STRUCTURED_UNKNOWNS_REFACTORISING
    } else {
        super::lu::AUTO_STRUCTURED_UNKNOWNS
    }
}

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct JacPoint {
    pub t: f64,
    pub dt: f64,
    pub z0: Vec<f64>,
    pub x: Vec<f64>,
}

/// The predictor's memory of the last step.
#[derive(Debug, Clone, Default)]
pub struct History {
    last: Vec<f64>,
    structure: Option<u64>,
    dt: f64,
    residual: f64,
}

/// The integrator's memory between steps: predictor history and linearisation point.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct IntegratorState {
    pub last: Option<Vec<f64>>,
    pub last_dt: f64,
    pub last_residual: f64,
    pub factorizations: u64,
    /// [`GaussLegendre::single_rejected`]; absent from checkpoints written before it.
    #[serde(default)]
    pub single_rejected: u64,
    /// [`GaussLegendre::fallbacks`]; absent from checkpoints written before it.
    #[serde(default)]
    pub fallbacks: u64,
    pub jac_point: Option<JacPoint>,
    /// The spare factors' linearisation point (adaptive mode).
    #[serde(default)]
    pub spare_jac_point: Option<JacPoint>,
    /// Newton's rent on the current factors (the cost rule's); absent from checkpoints
    /// written before the rule existed, whose runs refreshed by contraction.
    #[serde(default)]
    pub refresh_rent: Option<f64>,
    /// ... and on the spare set's.
    #[serde(default)]
    pub spare_refresh_rent: f64,
    /// Newton's last measured contraction of the current factors, and of the spare set's
    /// ([`FactorUse::contraction`]); absent from checkpoints written before unchecked
    /// corrections, whose runs checked every one (the first solve after a resume then checks).
    #[serde(default)]
    pub contraction: Option<f64>,
    #[serde(default)]
    pub spare_contraction: Option<f64>,
    /// [`Newton::unchecked`].
    #[serde(default)]
    pub unchecked: u32,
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
        let (k1, k2) = (&x[..nz], &x[nz..2 * nz]);
        let (z0, dt) = (self.z0, self.dt);
        for i in 0..STAGES {
            let zi = &mut self.ws.zs[i];
            zi.resize(nz, 0.0);
            let (a1, a2) = (A[i][0], A[i][1]);
            super::chunks_mut(zi, |o, zi| {
                let n = zi.len();
                let (z0, k1, k2) = (&z0[o..o + n], &k1[o..o + n], &k2[o..o + n]);
                for (((zi, z0), k1), k2) in zi.iter_mut().zip(z0).zip(k1).zip(k2) {
                    *zi = z0 + dt * (a1 * k1 + a2 * k2);
                }
            });
        }
    }

    /// Stage `i`'s derivatives `K_i` and multipliers in the Newton unknowns `x`.
    fn stage_unknowns<'x>(&self, i: usize, x: &'x [f64]) -> (&'x [f64], &'x [f64]) {
        let (nz, nl) = (self.nz(), self.nl());
        (
            &x[i * nz..(i + 1) * nz],
            &x[2 * nz + i * nl..2 * nz + (i + 1) * nl],
        )
    }

    /// Stage `i`'s partial derivatives at the stage states, into the workspace's `jac`.
    fn stage_jacobian(&mut self, i: usize, x: &[f64]) {
        let (k, lam) = self.stage_unknowns(i, x);
        self.dae.jacobian(
            self.t + C[i] * self.dt,
            &self.ws.zs[i],
            k,
            lam,
            &mut self.ws.jac,
        );
    }

    /// The Newton matrix at `x` as triplets, from both stages' Jacobians (the stage states
    /// of `x` already computed), in the workspace's list; taken out of it.
    fn newton_triplets(&mut self, x: &[f64]) -> Triplets {
        let mut nj = std::mem::take(&mut self.ws.newton_jac);
        nj.clear();
        for i in 0..STAGES {
            self.stage_jacobian(i, x);
            let Ok(()) = newton_entries(i, self.nz(), self.nl(), self.dt, &self.ws.jac, &mut nj);
        }
        nj
    }

    /// The Newton matrix by the general sparse LU: its triplets assembled from both stages'
    /// Jacobians, analysed on a new mesh, factorised.
    fn refresh_sparse(&mut self, x: &[f64]) -> Result<(), LinearError> {
        let nj = self.newton_triplets(x);
        if self.ws.lu.is_none() {
            self.ws.lu = Some(Lu::Sparse(Box::new(SparseLu::analyze(
                self.dim(),
                &nj.rows,
                &nj.cols,
            )?)));
        }
        let res = match self.ws.lu.as_mut() {
            Some(Lu::Sparse(lu)) => lu.factor(&nj.vals),
            _ => Ok(()),
        };
        self.ws.newton_jac = nj;
        res
    }

    /// The Newton matrix by the structured LU: each stage's Jacobian entries added straight
    /// into its block storage (no triplet list of the whole matrix). On a new mesh the first
    /// matrix lays out the storage as its entries come (one pass, no separate analysis).
    fn refresh_structured(&mut self, x: &[f64]) -> Result<(), LinearError> {
        let (nz, nl, dt) = (self.nz(), self.nl(), self.dt);
        let mut analysis = match self.ws.lu.as_mut() {
            Some(lu) => {
                if let Lu::Structured(lu) = lu {
                    lu.clear_values();
                    if self.add_parts(x) {
                        return self.factor_structured(x);
                    }
                }
                None
            }
            None => {
                let blocks = self.ws.blocks.take().unwrap_or_default();
                if let Some(a) = self.analyse_parts(x, &blocks)? {
                    return self.finish_analysis(a, x);
                }
                Some(StructuredLu::begin(self.dim(), blocks)?)
            }
        };
        // Each stage's Jacobian in parts (the hub, then each tether), each added at once:
        // only one part's entries are held, and the sums are those of the whole lists.
        for i in 0..STAGES {
            let (k, lam) = self.stage_unknowns(i, x);
            let t = self.t + C[i] * self.dt;
            let ws = &mut *self.ws;
            let (zkl, jac) = ((&ws.zs[i][..], k, lam), &mut ws.jac);
            match (analysis.as_mut(), ws.lu.as_mut()) {
                (Some(a), _) => stage_parts(self.dae, t, zkl, jac, (i, nz, nl, dt), a)?,
                (None, Some(Lu::Structured(lu))) => {
                    stage_parts(self.dae, t, zkl, jac, (i, nz, nl, dt), &mut **lu)?;
                }
                (None, _) => {}
            }
        }
        match analysis {
            Some(a) => self.finish_analysis(a, x),
            None => self.factor_structured(x),
        }
    }

    fn finish_analysis(&mut self, a: Analysis, x: &[f64]) -> Result<(), LinearError> {
        let mut lu = a.finish();
        lu.set_precision(self.ws.precision);
        self.ws.lu = Some(Lu::Structured(Box::new(lu)));
        self.factor_structured(x)
    }

    /// The first matrix of a new pattern analysed part by part in parallel
    /// ([`Analysis::add_parts`]), on a large matrix with more than one thread; `None` where
    /// not (or a part strayed out of its chain: then it is analysed one entry at a time).
    fn analyse_parts(
        &mut self,
        x: &[f64],
        blocks: &Blocks,
    ) -> Result<Option<Analysis>, LinearError> {
        let count = self.dae.jacobian_part_count();
        if count < 2 || !StructuredLu::parallel_for(self.dim()) {
            return Ok(None);
        }
        let mut a = StructuredLu::begin(self.dim(), blocks.clone())?;
        let (shape, stages) = (self.shape(), self.stages(x));
        let ws = &mut *self.ws;
        let jacs = ws.part_jacs.sized_for(rayon::current_num_threads());
        let (dae, zs) = (self.dae, &ws.zs);
        let whole = a.add_parts(count, |p, sink| {
            fill_part(dae, (zs, &stages), p, shape, jacs, sink)
        });
        ws.parallel_assemblies += u64::from(whole);
        Ok(whole.then_some(a))
    }

    /// Factorise the structured LU's matrix at `x`; where its checks refuse it, the same
    /// matrix, assembled again as triplets, by the sparse LU ([`StructuredLu::fall_back`]).
    fn factor_structured(&mut self, x: &[f64]) -> Result<(), LinearError> {
        let factored = match self.ws.lu.as_mut() {
            Some(Lu::Structured(lu)) => lu.factor_values()?,
            _ => true,
        };
        if factored {
            return Ok(());
        }
        let nj = self.newton_triplets(x);
        let res = match self.ws.lu.as_mut() {
            Some(Lu::Structured(lu)) => lu.fall_back(&nj.rows, &nj.cols, &nj.vals),
            _ => Ok(()),
        };
        self.ws.newton_jac = nj;
        res
    }

    /// The structured LU's matrix added part by part in parallel, each thread computing its
    /// parts' Jacobians ([`Dae::jacobian_part`]) and adding them into their chains: at the
    /// places recorded ([`StructuredLu::replay_parts`]), or located
    /// ([`StructuredLu::add_parts`]); `false` where neither applies (or the parts strayed
    /// from their chains: then nothing is added).
    fn add_parts(&mut self, x: &[f64]) -> bool {
        let (count, shape) = (self.dae.jacobian_part_count(), self.shape());
        let stages = self.stages(x);
        let ws = &mut *self.ws;
        let Some(Lu::Structured(lu)) = ws.lu.as_mut() else {
            return false;
        };
        let jacs = ws.part_jacs.sized_for(rayon::current_num_threads());
        let (dae, zs) = (self.dae, &ws.zs);
        let added = if lu.parallel_parts() == Some(count) {
            lu.replay_parts(|p, sink| fill_part(dae, (zs, &stages), p, shape, jacs, sink))
        } else {
            lu.add_parts(count, |p, sink| {
                fill_part(dae, (zs, &stages), p, shape, jacs, sink)
            })
        };
        ws.parallel_assemblies += u64::from(added);
        added
    }

    /// `(nz, nl, dt)`.
    fn shape(&self) -> (usize, usize, f64) {
        (self.nz(), self.nl(), self.dt)
    }

    /// Each stage's time, derivatives and multipliers in `x`.
    fn stages<'x>(&self, x: &'x [f64]) -> Stages<'x> {
        [0, 1].map(|i| {
            let (k, lam) = self.stage_unknowns(i, x);
            (self.t + C[i] * self.dt, k, lam)
        })
    }
}

/// Each stage's time, derivatives and multipliers.
type Stages<'x> = [(f64, &'x [f64], &'x [f64]); STAGES];

/// Part `p` of both stages' Newton matrix entries into `sink`, its Jacobians computed in
/// this thread's workspace (stage states `zs`).
fn fill_part<D: Dae, S: Sink<Error = LinearError>>(
    dae: &D,
    (zs, stages): (&[Vec<f64>; STAGES], &Stages<'_>),
    p: usize,
    (nz, nl, dt): (usize, usize, f64),
    jacs: &PartJacobians,
    sink: &mut S,
) -> Result<(), LinearError> {
    let mut jac = jacs.of_this_thread();
    for (i, &(t, k, lam)) in stages.iter().enumerate() {
        sink.begin_part(i, p);
        dae.jacobian_part(t, (&zs[i], k, lam), p, &mut jac);
        newton_entries(i, nz, nl, dt, &jac, sink)?;
    }
    Ok(())
}

/// Stage `i`'s entries of the Newton matrix `(row, column, value)` from its Jacobian `jac`,
/// in a fixed order: `d/dk`, then `d/dz` (through `Z_i = Z_n + dt sum_j a_ij K_j`: one entry
/// per stage `j`), then `d/dlambda`.
fn newton_entries<S: Sink>(
    i: usize,
    nz: usize,
    nl: usize,
    dt: f64,
    jac: &StageJacobian,
    f: &mut S,
) -> Result<(), S::Error> {
    // Global row of stage `i`'s local row `r`.
    let row = |r: usize| {
        if r < nz {
            i * nz + r
        } else {
            2 * nz + i * nl + (r - nz)
        }
    };
    for n in 0..jac.dk.len() {
        let (r, c, v) = jac.dk.get(n);
        f.add(row(r), i * nz + c, v)?;
    }
    const { assert!(STAGES == 2) };
    for n in 0..jac.dz.len() {
        let (r, c, v) = jac.dz.get(n);
        f.add(row(r), c, dt * A[i][0] * v)?;
        f.add(row(r), nz + c, dt * A[i][1] * v)?;
    }
    for n in 0..jac.dl.len() {
        let (r, c, v) = jac.dl.get(n);
        f.add(row(r), 2 * nz + i * nl + c, v)?;
    }
    Ok(())
}

/// Stage `i`'s Jacobian by [`Dae::jacobian_parts`], each part's Newton entries added to `f`
/// as it comes (the first error stops the adding).
fn stage_parts<D: Dae, S: Sink>(
    dae: &D,
    t: f64,
    zkl: (&[f64], &[f64], &[f64]),
    jac: &mut StageJacobian,
    (i, nz, nl, dt): (usize, usize, usize, f64),
    f: &mut S,
) -> Result<(), S::Error> {
    let mut result = Ok(());
    let mut p = 0;
    dae.jacobian_parts(t, zkl, jac, &mut |part| {
        if result.is_ok() {
            f.begin_part(i, p);
            result = newton_entries(i, nz, nl, dt, part, f);
        }
        p += 1;
    });
    result
}

/// Where [`newton_entries`] puts the Newton matrix's entries.
trait Sink {
    type Error;
    /// Part `part` of stage `stage`'s Jacobian comes next ([`Dae::jacobian_parts`]).
    fn begin_part(&mut self, _stage: usize, _part: usize) {}
    fn add(&mut self, r: usize, c: usize, v: f64) -> Result<(), Self::Error>;
}

impl Sink for Triplets {
    type Error = std::convert::Infallible;
    #[inline]
    fn add(&mut self, r: usize, c: usize, v: f64) -> Result<(), Self::Error> {
        self.push(r, c, v);
        Ok(())
    }
}

/// [`Sink`] for the structured solver's sinks, each of which has the two methods itself.
macro_rules! structured_sink {
    ($($sink:ty),*) => {$(
        impl Sink for $sink {
            type Error = LinearError;
            fn begin_part(&mut self, stage: usize, part: usize) {
                <$sink>::begin_part(self, stage, part);
            }
            #[inline]
            fn add(&mut self, r: usize, c: usize, v: f64) -> Result<(), LinearError> {
                <$sink>::add(self, r, c, v)
            }
        }
    )*};
}

structured_sink!(Analysis, StructuredLu, PartSink<'_, '_>, ReplaySink<'_>);

impl<D: Dae> NonlinearSystem for StageSystem<'_, D> {
    fn dim(&self) -> usize {
        2 * (self.nz() + self.nl())
    }

    fn residual(&mut self, x: &[f64], g: &mut [f64]) {
        let (nz, nl) = (self.nz(), self.nl());
        self.stage_states(x);
        let (gz, gl) = g.split_at_mut(2 * nz);
        for i in 0..STAGES {
            let (k, lam) = self.stage_unknowns(i, x);
            self.dae.residual_split(
                self.t + C[i] * self.dt,
                (&self.ws.zs[i], k, lam),
                &mut gz[i * nz..(i + 1) * nz],
                &mut gl[i * nl..(i + 1) * nl],
                &mut self.ws.r,
            );
        }
    }

    fn refresh(&mut self, x: &[f64]) -> Result<(), LinearError> {
        self.ws.jac_point = Some(JacPoint {
            t: self.t,
            dt: self.dt,
            z0: self.z0.to_vec(),
            x: x.to_vec(),
        });
        self.stage_states(x);
        let structure = self.dae.structure();
        if self.ws.lu.is_none() || self.ws.structure != structure {
            let old = self.ws.lu.take();
            self.ws.retire(old.as_ref());
            self.ws.structure = structure;
            self.ws.blocks = if Lu::wants_structured(self.ws.kind, self.dim(), self.auto_from) {
                let apart = self.dim() >= PRESCRIBED_APART_UNKNOWNS;
                self.dae
                    .coupling()
                    .map(|c| stage_blocks(&c, self.nz(), self.nl(), apart))
            } else {
                None
            };
        }
        let structured = match &self.ws.lu {
            Some(lu) => matches!(lu, Lu::Structured(_)),
            None => self.ws.blocks.is_some(),
        };
        if structured {
            self.refresh_structured(x)
        } else {
            self.refresh_sparse(x)
        }
    }

    fn has_factors(&self) -> bool {
        self.ws.structure == self.dae.structure()
            && self.ws.lu.as_ref().is_some_and(|lu| lu.is_factored())
            && (!self.match_dt
                || self
                    .ws
                    .jac_point
                    .as_ref()
                    .is_some_and(|p| same_dt(p.dt, self.dt)))
    }

    fn solve(&mut self, rhs: &mut [f64]) {
        if let Some(lu) = self.ws.lu.as_mut() {
            lu.solve(rhs);
        }
    }
}

/// The Newton unknowns of the stage system grouped as the model's coupling says: a group's
/// states for both stages, then its multipliers for both stages (a group couples the two
/// stages of its own unknowns, so they stay together). A local state's stage row involves,
/// besides itself, only the group's stage derivatives (through `Z_i = Z_n + dt sum a_ij K_j`),
/// so its unknowns of both stages are the group's eliminated ones. A prescribed pair `(v, m)`
/// gives, per stage, a determined unknown (the derivative of `v`, on `m`'s constraint row,
/// which involves only `v` of both stages) and a last one (`m`, on `v`'s row, its only row);
/// without `apart`, both stay kept.
fn stage_blocks(c: &Coupling, nz: usize, nl: usize, apart: bool) -> Blocks {
    let expand = |g: &super::Group| {
        let mut kept = Vec::with_capacity(2 * (g.states.len() + g.multipliers.len()));
        let mut eliminated = Vec::with_capacity(2 * g.local.len());
        let (mut determined, mut last) = (Vec::new(), Vec::new());
        let state = |s: usize, m: usize| s * nz + m;
        let multiplier = |s: usize, m: usize| 2 * nz + s * nl + m;
        let pairs: &[(usize, usize)] = if apart { &g.prescribed } else { &[] };
        let prescribed = |m: usize| pairs.iter().any(|p| p.0 == m);
        let prescribing = |m: usize| pairs.iter().any(|p| p.1 == m);
        for s in 0..STAGES {
            for m in g.states.clone() {
                if g.local.contains(&m) {
                    eliminated.push(state(s, m));
                } else if !prescribed(m) {
                    kept.push(state(s, m));
                }
            }
        }
        for s in 0..STAGES {
            kept.extend(
                g.multipliers
                    .clone()
                    .filter(|&m| !prescribing(m))
                    .map(|m| multiplier(s, m)),
            );
        }
        for s in 0..STAGES {
            for &(v, m) in pairs {
                determined.push((multiplier(s, m), state(s, v)));
                last.push((state(s, v), multiplier(s, m)));
            }
        }
        BlockGroup {
            kept,
            eliminated,
            determined,
            last,
        }
    };
    Blocks {
        border: c
            .border
            .iter()
            .flat_map(|g| {
                // The border is solved whole: every unknown of it as one (a pair's row and
                // column are both among its unknowns).
                let b = expand(g);
                let cols = b.determined.into_iter().chain(b.last).map(|p| p.1);
                b.kept.into_iter().chain(b.eliminated).chain(cols)
            })
            .collect(),
        chains: c
            .chains
            .iter()
            .map(|ch| ch.iter().map(expand).collect())
            .collect(),
        // Turned factors need a group's kept 3-vectors whole, which the prescribed pairs
        // apart give (a node keeps its velocities).
        alike: if apart { c.alike.clone() } else { Vec::new() },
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
    last_dt: f64,
    /// A predictor for the next step only, if `pending` ([`Self::predict_over`]).
    predicted: Vec<f64>,
    pending: bool,
    /// The second set of factors of the adaptive mode ([`Self::set_factor_cache`]).
    spare: Option<Factors>,
    /// [`Self::set_frequent_refactorisation`].
    frequent_refactorisation: bool,
}

/// Whether factors made for step `a` serve a step `b`: equal but for the round-off of
/// dividing an interval into even steps.
fn same_dt(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs()
}

/// Factors of the Newton matrix with where they were linearised.
#[derive(Default)]
struct Factors {
    lu: Option<Lu>,
    structure: u64,
    jac_point: Option<JacPoint>,
    /// What Newton has learnt of them (the current set's is Newton's).
    used: FactorUse,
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

    /// Keep two sets of factors, each reused only for the step size it was made for (the
    /// adaptive mode alternates between a full step `h` and its halves `h / 2`, whose Newton
    /// matrices differ by `h` times the stiff axial terms: a stale `h` contracts by only about
    /// `|1 - h'/h|`). Off (the default, the fixed step): one set, reused across any change of
    /// `dt` while Newton contracts.
    pub fn set_factor_cache(&mut self, on: bool) {
        if on && self.spare.is_none() {
            self.spare = Some(Factors::default());
        } else if !on && let Some(f) = self.spare.take() {
            self.ws.retire(f.lu.as_ref());
        }
    }

    /// With the cache on: make the factors for `dt` current if the spare set has them, else
    /// the spare (least recently used) set becomes current, to be refreshed for `dt`.
    fn select_factors(&mut self, dt: f64) {
        if self.spare.is_none()
            || self
                .ws
                .jac_point
                .as_ref()
                .is_some_and(|p| same_dt(p.dt, dt))
        {
            return;
        }
        self.swap_spare();
    }

    /// Exchange the current factors with the spare set (none without the cache).
    fn swap_spare(&mut self) {
        if let Some(spare) = self.spare.as_mut() {
            std::mem::swap(&mut self.ws.lu, &mut spare.lu);
            std::mem::swap(&mut self.ws.structure, &mut spare.structure);
            std::mem::swap(&mut self.ws.jac_point, &mut spare.jac_point);
            std::mem::swap(&mut self.newton.factors, &mut spare.used);
        }
    }

    /// Whether the model's Newton matrix is expected to be refactorised often at a fixed step
    /// (slack/taut switches the step does not resolve): `"auto"` then takes the structured
    /// LU, whose factorisation is 2-3 times cheaper, from fewer unknowns.
    pub fn set_frequent_refactorisation(&mut self, on: bool) {
        self.frequent_refactorisation = on;
    }

    /// Whether the current factors are the structured LU's (`None` before the first
    /// factorisation).
    pub fn factors_structured(&self) -> Option<bool> {
        self.ws.lu.as_ref().map(|l| matches!(l, Lu::Structured(_)))
    }

    /// Choose the linear solver: a change drops the current factors, and the next
    /// factorisation uses it.
    pub fn set_linear_solver(&mut self, kind: SolverKind) {
        if self.ws.kind != kind {
            self.drop_factors();
            self.ws.kind = kind;
        }
    }

    /// How the structured solver applies its factors: a change drops the current factors,
    /// and the next factorisation uses it.
    pub fn set_factor_precision(&mut self, precision: FactorPrecision) {
        if self.ws.precision != precision {
            self.drop_factors();
            self.ws.precision = precision;
        }
    }

    /// Drop the current and spare factors (their factorisations still counted).
    fn drop_factors(&mut self) {
        let old = self.ws.lu.take();
        self.ws.retire(old.as_ref());
        if let Some(f) = self.spare.as_mut() {
            self.ws.retire(f.lu.as_ref());
            *f = Factors::default();
        }
    }

    /// Numeric factorisations done so far.
    pub fn factorizations(&self) -> u64 {
        self.live(Lu::factorizations) + self.ws.retired
    }

    /// Whether the current factors are applied in single precision
    /// ([`FactorPrecision`]); false for the sparse LU.
    pub fn factors_in_single(&self) -> bool {
        matches!(&self.ws.lu, Some(Lu::Structured(lu)) if lu.single())
    }

    /// Chains the structured solver solves with a leader's factors, turned ([`super::Like`]).
    pub fn turned_chains(&self) -> usize {
        match &self.ws.lu {
            Some(Lu::Structured(lu)) => lu.followers(),
            _ => 0,
        }
    }

    /// Chain factorisations that failed the single-precision check and kept double
    /// precision, so far ([`FactorPrecision`]; 0 where nothing asked for single precision).
    pub fn single_rejected(&self) -> u64 {
        self.live(Lu::single_rejected) + self.ws.retired_rejected
    }

    /// Structured factorisations refused by their checks and done by the sparse LU instead,
    /// so far ([`StructuredLu::fall_back`]).
    pub fn fallbacks(&self) -> u64 {
        self.live(Lu::fallbacks) + self.ws.retired_fallbacks
    }

    /// Newton matrices whose Jacobian parts were computed and added in parallel so far:
    /// analysed ([`Analysis::add_parts`]), located ([`StructuredLu::add_parts`]) or
    /// replayed ([`StructuredLu::replay_parts`]).
    pub fn parallel_assemblies(&self) -> u64 {
        self.ws.parallel_assemblies
    }

    /// A count of the factors still held, the current and the spare set's.
    fn live(&self, count: fn(&Lu) -> u64) -> u64 {
        let spare = self.spare.as_ref().and_then(|f| f.lu.as_ref());
        self.ws.lu.iter().chain(spare).map(count).sum()
    }

    /// Drop the factors: the next step linearises anew.
    pub fn invalidate(&mut self) {
        if let Some(lu) = self.ws.lu.as_mut() {
            lu.invalidate();
        }
        self.ws.jac_point = None;
        if let Some(f) = self.spare.as_mut() {
            if let Some(lu) = f.lu.as_mut() {
                lu.invalidate();
            }
            f.jac_point = None;
        }
    }

    pub fn state(&self) -> IntegratorState {
        let factored = self.ws.lu.as_ref().is_some_and(|l| l.is_factored());
        IntegratorState {
            last: self.last_structure.map(|_| self.last.clone()),
            last_dt: self.last_dt,
            last_residual: self.last_residual,
            factorizations: self.factorizations(),
            single_rejected: self.single_rejected(),
            fallbacks: self.fallbacks(),
            jac_point: if factored {
                self.ws.jac_point.clone()
            } else {
                None
            },
            spare_jac_point: self.spare.as_ref().and_then(|f| {
                f.lu.as_ref()
                    .is_some_and(|l| l.is_factored())
                    .then(|| f.jac_point.clone())
                    .flatten()
            }),
            refresh_rent: Some(self.newton.factors.rent),
            spare_refresh_rent: self.spare.as_ref().map_or(0.0, |f| f.used.rent),
            contraction: self.newton.factors.contraction,
            spare_contraction: self.spare.as_ref().and_then(|f| f.used.contraction),
            unchecked: self.newton.unchecked,
        }
    }

    /// Continue from a saved state: history as saved, factors rebuilt at the saved point.
    pub fn restore<D: Dae>(&mut self, dae: &D, st: IntegratorState) -> Result<(), LinearError> {
        self.set_history(dae, st.last.unwrap_or_default());
        self.last_dt = st.last_dt;
        self.last_residual = st.last_residual;
        if let (Some(jp), Some(_)) = (st.spare_jac_point, self.spare.as_ref()) {
            // Built in the workspace, then moved to the spare set.
            self.rebuild(dae, &jp)?;
            self.swap_spare();
        }
        if let Some(jp) = st.jac_point {
            self.rebuild(dae, &jp)?;
        }
        self.newton.factors = FactorUse {
            rent: st.refresh_rent.unwrap_or(0.0),
            contraction: st.contraction,
        };
        self.newton.unchecked = st.unchecked;
        if let Some(f) = self.spare.as_mut() {
            f.used = FactorUse {
                rent: st.spare_refresh_rent,
                contraction: st.spare_contraction,
            };
        }
        // The rebuild is bookkeeping, not work of the run: keep the saved count.
        self.ws.retired = st
            .factorizations
            .saturating_sub(self.live(Lu::factorizations));
        self.ws.retired_rejected = st
            .single_rejected
            .saturating_sub(self.live(Lu::single_rejected));
        self.ws.retired_fallbacks = st.fallbacks.saturating_sub(self.live(Lu::fallbacks));
        Ok(())
    }

    fn rebuild<D: Dae>(&mut self, dae: &D, jp: &JacPoint) -> Result<(), LinearError> {
        let mut sys = StageSystem {
            dae,
            t: jp.t,
            dt: jp.dt,
            z0: &jp.z0,
            ws: &mut self.ws,
            match_dt: false,
            auto_from: auto_from(self.spare.is_some(), self.frequent_refactorisation),
        };
        sys.refresh(&jp.x)
    }

    /// Forget the predictor history (after an event that changes the solution's smoothness).
    pub fn reset_history(&mut self) {
        self.last_structure = None;
    }

    /// Replace the predictor's history after the model changed its layout (a mesh change):
    /// `stages` are the last step's unknowns mapped to the new layout (empty: no history).
    pub fn set_history<D: Dae>(&mut self, dae: &D, stages: Vec<f64>) {
        let n = 2 * (dae.n_states() + dae.n_multipliers());
        if stages.len() == n {
            self.last = stages;
            self.last_structure = Some(dae.structure());
        } else {
            self.last_structure = None;
        }
    }

    /// Copy the predictor's memory into `into` (reusing its allocation), to put back with
    /// [`Self::restore_history`] if the caller rejects the next step.
    pub fn save_history(&self, into: &mut History) {
        super::copy_into(&mut into.last, &self.last);
        into.structure = self.last_structure;
        into.dt = self.last_dt;
        into.residual = self.last_residual;
    }

    pub fn restore_history(&mut self, from: &History) {
        self.last.clone_from(&from.last);
        self.last_structure = from.structure;
        self.last_dt = from.dt;
        self.last_residual = from.residual;
        self.pending = false;
    }

    /// Predict the next step, of size `2 dt`, from the two steps of size `dt` it covers:
    /// `first`'s stage unknowns and the last step's, each stage from the stage polynomial of
    /// the half it falls in (the adaptive mode's full step checked against its halves).
    pub fn predict_over<D: Dae>(&mut self, dae: &D, first: &[f64], dt: f64) {
        let (nz, nl) = (dae.n_states(), dae.n_multipliers());
        let n = 2 * (nz + nl);
        if first.len() != n || self.last.len() != n || !same_dt(self.last_dt, dt) {
            return;
        }
        let mut trial = std::mem::take(&mut self.predicted);
        trial.resize(n, 0.0);
        for i in 0..STAGES {
            // Stage time of the full step, in units of `dt` from the start of its half.
            let (half, local) = if 2.0 * C[i] < 1.0 {
                (first, 2.0 * C[i])
            } else {
                (&self.last[..], 2.0 * C[i] - 1.0)
            };
            let w = (local - C[0]) / (C[1] - C[0]);
            for m in 0..nz {
                trial[i * nz + m] = half[m] + w * (half[nz + m] - half[m]);
            }
            for m in 0..nl {
                let (a, b) = (half[2 * nz + m], half[2 * nz + nl + m]);
                trial[2 * nz + i * nl + m] = a + w * (b - a);
            }
        }
        self.predicted = trial;
        self.pending = true;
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
        if std::mem::take(&mut self.pending) && self.predicted.len() == n {
            self.trial.copy_from_slice(&self.predicted);
        } else if self.last_structure == Some(dae.structure()) && self.last.len() == n {
            // Extrapolate the linear stage-derivative polynomial through (c_1, K_1), (c_2, K_2)
            // to the next step's stage times (same for the multipliers).
            let ratio = dt / self.last_dt;
            let (k, lam) = self.last.split_at(2 * nz);
            let (k1, k2) = k.split_at(nz);
            let (l1, l2) = lam.split_at(nl);
            let (tk, tl) = self.trial.split_at_mut(2 * nz);
            for i in 0..STAGES {
                let w = (1.0 + C[i] * ratio - C[0]) / (C[1] - C[0]);
                let line = |out: &mut [f64], a: &[f64], b: &[f64]| {
                    super::chunks_mut(out, |o, out| {
                        let (a, b) = (&a[o..o + out.len()], &b[o..o + out.len()]);
                        for ((o, a), b) in out.iter_mut().zip(a).zip(b) {
                            *o = a + w * (b - a);
                        }
                    });
                };
                line(&mut tk[i * nz..(i + 1) * nz], k1, k2);
                line(&mut tl[i * nl..(i + 1) * nl], l1, l2);
            }
        } else {
            self.trial.fill(0.0);
        }
        self.select_factors(dt);
        if self
            .ws
            .jac_point
            .as_ref()
            .is_some_and(|p| !same_dt(p.dt, dt))
        {
            // Factors made for another step size (a fixed step shortened to a corner, or
            // halved after a failure) contract by about `|1 - dt / dt_f|`: what was measured
            // at `dt_f` does not hold here.
            self.newton.factors.contraction = None;
        }
        let mut sys = StageSystem {
            dae,
            t,
            dt,
            z0: &*z,
            ws: &mut self.ws,
            match_dt: self.spare.is_some(),
            auto_from: auto_from(self.spare.is_some(), self.frequent_refactorisation),
        };
        let rep = self
            .newton
            .solve(&mut sys, &mut self.trial, &self.settings)?;
        let (k1, k2) = (&self.trial[..nz], &self.trial[nz..2 * nz]);
        super::chunks_mut(z, |o, z| {
            let (k1, k2) = (&k1[o..o + z.len()], &k2[o..o + z.len()]);
            for ((z, k1), k2) in z.iter_mut().zip(k1).zip(k2) {
                *z += dt * (B[0] * k1 + B[1] * k2);
            }
        });
        std::mem::swap(&mut self.last, &mut self.trial);
        self.last_residual = rep.residual;
        self.last_dt = dt;
        self.last_structure = Some(dae.structure());
        Ok(StepReport { newton: rep })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::newton::JacobianPolicy;

    /// Planar pendulum of unit length in Cartesian coordinates, index 2: the constraint
    /// `x vx + y vy = 0` at velocity level, its reaction `-(x, y) lambda`.
    struct Pendulum;

    const G: f64 = 9.81;

    impl Dae for Pendulum {
        fn n_states(&self) -> usize {
            4
        }
        fn n_multipliers(&self) -> usize {
            1
        }
        fn structure(&self) -> u64 {
            1
        }
        fn residual(&self, _t: f64, z: &[f64], k: &[f64], l: &[f64], r: &mut [f64]) {
            r[0] = k[0] - z[2];
            r[1] = k[1] - z[3];
            r[2] = k[2] + z[0] * l[0];
            r[3] = k[3] + G + z[1] * l[0];
            r[4] = z[0] * z[2] + z[1] * z[3];
        }
        fn jacobian(&self, _t: f64, z: &[f64], _k: &[f64], l: &[f64], j: &mut StageJacobian) {
            j.clear();
            for i in 0..4 {
                j.dk.push(i, i, 1.0);
            }
            j.dz.push(0, 2, -1.0);
            j.dz.push(1, 3, -1.0);
            j.dz.push(2, 0, l[0]);
            j.dz.push(3, 1, l[0]);
            j.dl.push(2, 0, z[0]);
            j.dl.push(3, 0, z[1]);
            for i in 0..4 {
                j.dz.push(4, i, z[(i + 2) % 4]);
            }
        }
    }

    /// `M z' = (1, 2)` with `M = [[1e-12, 1], [1, 1]]`, each state a group of one chain: the
    /// structured LU's second block grows to `1 - 1e12` (`structured::GROWTH_MAX`).
    struct TinyPivot;

    impl Dae for TinyPivot {
        fn n_states(&self) -> usize {
            2
        }
        fn n_multipliers(&self) -> usize {
            0
        }
        fn structure(&self) -> u64 {
            1
        }
        fn residual(&self, _t: f64, _z: &[f64], k: &[f64], _l: &[f64], r: &mut [f64]) {
            r[0] = 1e-12 * k[0] + k[1] - 1.0;
            r[1] = k[0] + k[1] - 2.0;
        }
        fn jacobian(&self, _t: f64, _z: &[f64], _k: &[f64], _l: &[f64], j: &mut StageJacobian) {
            j.clear();
            for (r, c, v) in [(0, 0, 1e-12), (0, 1, 1.0), (1, 0, 1.0), (1, 1, 1.0)] {
                j.dk.push(r, c, v);
            }
        }
        fn coupling(&self) -> Option<Coupling> {
            let group = |s: usize| super::super::Group {
                states: s..s + 1,
                ..Default::default()
            };
            Some(Coupling {
                border: vec![],
                chains: vec![vec![group(0), group(1)]],
                alike: Vec::new(),
            })
        }
    }

    /// A step of [`TinyPivot`] on the structured solver: its factorisation goes to the sparse
    /// LU, is counted (and kept in the integrator's saved state), and the step is exact:
    /// `z' = M^-1 (1, 2) = (1, 1 - 1e-12) / (1 - 1e-12)`.
    #[test]
    fn a_refused_structured_factorisation_is_done_by_the_sparse_lu_and_counted() {
        let mut gl = GaussLegendre::new(Settings::default());
        gl.set_linear_solver(SolverKind::Structured);
        let (mut z, dt) = ([0.0; 2], 0.1);
        gl.step(&TinyPivot, 0.0, dt, &mut z).unwrap();
        assert!(matches!(gl.ws.lu, Some(Lu::Structured(_))));
        assert_eq!(gl.fallbacks(), 1);
        assert_eq!(gl.factorizations(), 1);
        assert_eq!(gl.state().fallbacks, 1);
        let exact = [1.0 / (1.0 - 1e-12), (1.0 - 2e-12) / (1.0 - 1e-12)];
        for (zi, ki) in z.iter().zip(exact) {
            assert!((zi - dt * ki).abs() < 1e-16, "{zi} vs {}", dt * ki);
        }
    }

    #[test]
    fn newton_matrix_is_the_derivative_of_the_stage_residual() {
        let z0 = [0.6, -0.8, 1.2, 0.9];
        let x: Vec<f64> = (0..10).map(|i| 0.1 * (i as f64 + 1.0).sin()).collect();
        let mut ws = Workspace::default();
        let mut sys = StageSystem {
            dae: &Pendulum,
            t: 0.0,
            dt: 0.05,
            z0: &z0,
            ws: &mut ws,
            match_dt: false,
            auto_from: super::super::lu::AUTO_STRUCTURED_UNKNOWNS,
        };
        sys.refresh(&x).unwrap();
        let nj = sys.ws.newton_jac.clone();
        let mut dense = [[0.0; 10]; 10];
        for n in 0..nj.len() {
            dense[nj.rows[n]][nj.cols[n]] += nj.vals[n];
        }
        let (mut gp, mut gm) = ([0.0; 10], [0.0; 10]);
        for c in 0..10 {
            let h = 1e-6;
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[c] += h;
            xm[c] -= h;
            sys.residual(&xp, &mut gp);
            sys.residual(&xm, &mut gm);
            for r in 0..10 {
                let fd = (gp[r] - gm[r]) / (2.0 * h);
                assert!(
                    (fd - dense[r][c]).abs() < 1e-8,
                    "({r}, {c}): {fd} vs {}",
                    dense[r][c]
                );
            }
        }
    }

    /// Both linear solvers on the Newton matrix of a sail with a few elements per tether:
    /// each solve's backward error `|J x - b| / (|J| |x|)` at round-off level.
    #[test]
    fn structured_and_sparse_solves_of_the_sail_have_round_off_backward_error() {
        // 16 elements: the structured solver takes the material coordinates apart.
        for (elements, apart) in [(5, false), (16, true)] {
            backward_errors(elements, apart);
        }
    }

    fn backward_errors(elements: usize, apart: bool) {
        let mut case = crate::case::builtin("E").unwrap();
        case.tether.initial_elements = elements;
        let (model, z0) = crate::setup::build(&case);
        let n = 2 * (model.n_states() + model.n_multipliers());
        assert_eq!(n >= PRESCRIBED_APART_UNKNOWNS, apart, "{n} unknowns");
        let x: Vec<f64> = (0..n).map(|i| 1e-3 * (i as f64).sin()).collect();
        let b: Vec<f64> = (0..n).map(|i| (0.37 * i as f64).cos()).collect();
        for kind in [SolverKind::Structured, SolverKind::Sparse] {
            let mut ws = Workspace {
                kind,
                ..Default::default()
            };
            let mut sys = StageSystem {
                dae: &model,
                t: 0.3,
                dt: 5e-4,
                z0: &z0,
                ws: &mut ws,
                match_dt: false,
                auto_from: super::super::lu::AUTO_STRUCTURED_UNKNOWNS,
            };
            sys.refresh(&x).unwrap();
            assert_eq!(
                matches!(sys.ws.lu, Some(Lu::Structured(_))),
                kind == SolverKind::Structured
            );
            let mut sol = b.clone();
            sys.solve(&mut sol);
            sys.stage_states(&x);
            let nj = &sys.newton_triplets(&x);
            let mut r = b.clone();
            let mut jmax = 0.0f64;
            for k in 0..nj.len() {
                r[nj.rows[k]] -= nj.vals[k] * sol[nj.cols[k]];
                jmax = jmax.max(nj.vals[k].abs());
            }
            let rmax = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let xmax = sol.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let backward = rmax / (jmax * xmax);
            assert!(backward < 1e-13, "{kind:?}: backward error {backward:e}");
        }
    }

    fn pendulum(dt: f64, t_end: f64, policy: JacobianPolicy) -> [f64; 4] {
        let mut z = [1.0, 0.0, 0.0, 0.0];
        let settings = Settings {
            tolerance: 1e-14,
            policy,
            ..Settings::default()
        };
        let mut gl = GaussLegendre::new(settings);
        let n = (t_end / dt).round() as usize;
        for i in 0..n {
            gl.step(&Pendulum, i as f64 * dt, dt, &mut z).unwrap();
        }
        z
    }

    /// Factors made for a shorter step contract worse at a longer one (the single factor
    /// set of a fixed step, reused across a step shortened to a corner): the first step at
    /// the longer size checks its correction, though its predictor meets the tolerance and
    /// the contraction measured at the shorter size would trust it.
    #[test]
    fn factors_of_another_step_size_are_checked_before_they_are_trusted() {
        let settings = Settings {
            tolerance: 1e-7,
            max_unchecked: 16,
            ..Settings::default()
        };
        let mut gl = GaussLegendre::new(settings);
        let mut z = [1.0, 0.0, 0.0, 0.0];
        let (short, long) = (2e-4, 1e-3);
        let mut t = 0.0;
        let checked = |r: &StepReport| r.newton.history.len() > r.newton.iterations;
        let mut trusted = 0;
        for _ in 0..6 {
            let r = gl.step(&Pendulum, t, short, &mut z).unwrap();
            trusted += usize::from(!checked(&r));
            t += short;
        }
        assert!(
            trusted > 0,
            "no correction went unchecked at the short step"
        );
        let r = gl.step(&Pendulum, t, long, &mut z).unwrap();
        assert!(r.newton.history[0] <= 1e-7, "{:?}", r.newton);
        assert!(checked(&r), "{:?}", r.newton);
    }

    #[test]
    fn fourth_order_in_the_positions() {
        let reference = pendulum(1e-4, 1.0, JacobianPolicy::Full);
        let err = |dt| {
            let z = pendulum(dt, 1.0, JacobianPolicy::Full);
            ((z[0] - reference[0]).powi(2) + (z[1] - reference[1]).powi(2)).sqrt()
        };
        let (e1, e2) = (err(0.02), err(0.01));
        let order = (e1 / e2).log2();
        assert!(
            order > 3.7 && order < 4.5,
            "observed order {order} ({e1:e}, {e2:e})"
        );
    }

    #[test]
    fn second_order_in_the_velocities() {
        // With the constraint at velocity level (index 2) the velocities lose two orders:
        // `adaptive::VELOCITY_ORDER`, which the error estimate relies on.
        let reference = pendulum(1e-4, 1.0, JacobianPolicy::Full);
        let err = |dt| {
            let z = pendulum(dt, 1.0, JacobianPolicy::Full);
            ((z[2] - reference[2]).powi(2) + (z[3] - reference[3]).powi(2)).sqrt()
        };
        let (e1, e2) = (err(0.02), err(0.01));
        let order = (e1 / e2).log2();
        assert!(
            (order - super::super::adaptive::VELOCITY_ORDER as f64).abs() < 0.4,
            "observed order {order} ({e1:e}, {e2:e})"
        );
    }

    /// `n` steps of `h / n` from `z0` at `t0`.
    fn steps_from(z0: [f64; 4], t0: f64, h: f64, n: usize) -> [f64; 4] {
        let settings = Settings {
            tolerance: 1e-14,
            policy: JacobianPolicy::Full,
            ..Settings::default()
        };
        let mut gl = GaussLegendre::new(settings);
        let mut z = z0;
        for i in 0..n {
            gl.step(
                &Pendulum,
                t0 + i as f64 * h / n as f64,
                h / n as f64,
                &mut z,
            )
            .unwrap();
        }
        z
    }

    #[test]
    fn step_doubling_estimates_the_error_of_positions_and_of_velocities() {
        // The adaptive step's estimate `(fine - coarse) / (2^q - 1)` against the true local
        // error of the two half steps (a reference of 1,024 steps over the same interval),
        // with `q` the order of each kind of state: within a factor of 2 for both.
        use super::super::adaptive::{ORDER, VELOCITY_ORDER};
        let t0 = 0.3;
        let z0 = pendulum(0.01, t0, JacobianPolicy::Full);
        for h in [0.05, 0.1] {
            let coarse = steps_from(z0, t0, h, 1);
            let fine = steps_from(z0, t0, h, 2);
            let exact = steps_from(z0, t0, h, 1024);
            let norm = |a: &[f64], b: &[f64]| (a[0] - b[0]).hypot(a[1] - b[1]);
            for (what, at, q) in [("positions", 0, ORDER), ("velocities", 2, VELOCITY_ORDER)] {
                let estimate = norm(&fine[at..], &coarse[at..]) / (2f64.powi(q) - 1.0);
                let truth = norm(&fine[at..], &exact[at..]);
                let ratio = estimate / truth;
                eprintln!("h {h}: {what} estimate {estimate:e}, true {truth:e}, ratio {ratio}");
                assert!(
                    (0.5..=2.0).contains(&ratio),
                    "h {h}: {what}: estimated {estimate:e} against the true {truth:e}"
                );
            }
        }
    }

    #[test]
    fn reused_factorisation_gives_the_reference_trajectory() {
        let a = pendulum(0.01, 2.0, JacobianPolicy::Full);
        let b = pendulum(0.01, 2.0, JacobianPolicy::Reuse);
        for i in 0..4 {
            assert!((a[i] - b[i]).abs() < 1e-11, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn pendulum_energy_and_length_are_kept() {
        let z = pendulum(0.01, 10.0, JacobianPolicy::Reuse);
        let energy = 0.5 * (z[2] * z[2] + z[3] * z[3]) + G * z[1];
        assert!(energy.abs() < 1e-6, "energy drift {energy:e}");
        assert!((z[0].hypot(z[1]) - 1.0).abs() < 1e-6);
    }
}
