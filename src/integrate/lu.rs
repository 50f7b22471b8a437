//! Which LU factorises the Newton matrix: the general sparse LU of [`super::linear`] or the
//! structured one of [`super::structured`] (`integrator.linear_solver`), and the thresholds
//! at which `"auto"` switches.

use super::linear::SparseLu;
use super::structured::StructuredLu;

/// Which LU factorises the Newton matrix (`integrator.linear_solver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SolverKind {
    /// [`SolverKind::Sparse`] for Newton systems of fewer than [`AUTO_STRUCTURED_UNKNOWNS`]
    /// unknowns (for a model refactorised often, [`AUTO_STRUCTURED_UNKNOWNS_REFACTORISING`];
    /// with adaptive steps, [`AUTO_STRUCTURED_UNKNOWNS_ADAPTIVE`]),
    /// [`SolverKind::Structured`] from there up. Every case of the paper (4 tethers
    /// of at most 16 elements: <= 1,300 unknowns) stays on the general sparse LU, whose
    /// rounding docs/paper-report.md was produced with (the structured solve's different
    /// rounding moves case G's mean Newton iterations from 1.575 to 1.585); the larger
    /// sails get the structured solve, 1.3-2.2x faster there (BENCHMARKS.md).
    #[default]
    Auto,
    /// Follow the model's [`super::Coupling`] (the general sparse LU where it has none).
    Structured,
    /// faer's general sparse LU on the whole matrix.
    Sparse,
}

/// Where `"auto"` switches to the structured solver: Newton unknowns (both stages' states
/// and multipliers), about 18 per element.
pub const AUTO_STRUCTURED_UNKNOWNS: usize = 2048;

/// ... where the Newton matrix is refactorised often at a fixed step (unstretched, undamped
/// elements whose slack/taut switches the step does not resolve). From here the structured
/// solve is within 5-8 % of the sparse one a step (4 x 8 to 4 x 32, BENCHMARKS.md), and its
/// refactorisation 2-3 times cheaper: matched model, n = 8 and 16, 1.3x and 1.4x faster.
pub const AUTO_STRUCTURED_UNKNOWNS_REFACTORISING: usize = 512;

/// ... with adaptive steps, which refactorise at every new step size, where the structured
/// factorisation is the cheaper one: from four tethers of two elements (264 unknowns) on.
/// Measured (BENCHMARKS.md): adaptive case E 1.3x faster than on the sparse LU, deploy-2km
/// 1.7x; four one-element tethers (192, case D adaptive) stay sparse, 1.2x faster there.
pub const AUTO_STRUCTURED_UNKNOWNS_ADAPTIVE: usize = 256;

impl SolverKind {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "auto" => Some(Self::Auto),
            "structured" => Some(Self::Structured),
            "sparse" => Some(Self::Sparse),
            _ => None,
        }
    }
}

/// The LU of the Newton matrix, whichever solver was chosen.
pub enum Lu {
    Sparse(Box<SparseLu>),
    Structured(Box<StructuredLu>),
}

impl Lu {
    /// Whether `kind` asks for the structured solver on `n` unknowns (it is used where the
    /// model describes its coupling).
    /// `auto_from`: `"auto"`'s threshold ([`AUTO_STRUCTURED_UNKNOWNS`],
    /// [`AUTO_STRUCTURED_UNKNOWNS_REFACTORISING`] or [`AUTO_STRUCTURED_UNKNOWNS_ADAPTIVE`]).
    pub fn wants_structured(kind: SolverKind, n: usize, auto_from: usize) -> bool {
        match kind {
            SolverKind::Structured => true,
            SolverKind::Auto => n >= auto_from,
            SolverKind::Sparse => false,
        }
    }

    pub fn factorizations(&self) -> u64 {
        match self {
            Self::Sparse(l) => l.factorizations,
            Self::Structured(l) => l.factorizations,
        }
    }

    /// Chain factorisations whose single-precision check failed, so that they kept double
    /// precision (none for the sparse LU, which is always double).
    pub fn single_rejected(&self) -> u64 {
        match self {
            Self::Sparse(_) => 0,
            Self::Structured(l) => l.single_rejected,
        }
    }

    /// Structured factorisations that were refused and went to the sparse LU
    /// ([`StructuredLu::fall_back`]).
    pub fn fallbacks(&self) -> u64 {
        match self {
            Self::Sparse(_) => 0,
            Self::Structured(l) => l.fallbacks,
        }
    }

    pub fn is_factored(&self) -> bool {
        match self {
            Self::Sparse(l) => l.is_factored(),
            Self::Structured(l) => l.is_factored(),
        }
    }

    pub fn invalidate(&mut self) {
        match self {
            Self::Sparse(l) => l.invalidate(),
            Self::Structured(l) => l.invalidate(),
        }
    }

    pub fn solve(&mut self, rhs: &mut [f64]) {
        match self {
            Self::Sparse(l) => l.solve(rhs),
            Self::Structured(l) => l.solve(rhs),
        }
    }
}
