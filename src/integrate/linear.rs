//! Sparse LU of the Newton matrix, with faer's symbolic/numeric split: the pattern is analysed
//! once per mesh ([`SparseLu::analyze`]), numeric refactorisations reuse that analysis and
//! write values straight into the matrix through a precomputed triplet-to-slot map.
//! [`Lu`] chooses between it and the structured solver of [`super::structured`].

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::lu::{
    LuRef, LuSymbolicParams, NumericLu, SymbolicLu, factorize_symbolic_lu,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};

use super::structured::StructuredLu;

/// Which LU factorises the Newton matrix (`integrator.linear_solver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SolverKind {
    /// [`SolverKind::Sparse`] for Newton systems of fewer than [`AUTO_STRUCTURED_UNKNOWNS`]
    /// unknowns, [`SolverKind::Structured`] from there up. Every case of the paper (4 tethers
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
    Structured(StructuredLu),
}

impl Lu {
    /// Whether `kind` asks for the structured solver on `n` unknowns (it is used where the
    /// model describes its coupling).
    pub fn wants_structured(kind: SolverKind, n: usize) -> bool {
        match kind {
            SolverKind::Structured => true,
            SolverKind::Auto => n >= AUTO_STRUCTURED_UNKNOWNS,
            SolverKind::Sparse => false,
        }
    }

    pub fn factorizations(&self) -> u64 {
        match self {
            Self::Sparse(l) => l.factorizations,
            Self::Structured(l) => l.factorizations,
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

#[derive(Debug, thiserror::Error)]
pub enum LinearError {
    #[error("the Newton matrix is structurally singular ({0})")]
    Symbolic(String),
    #[error("the Newton matrix is numerically singular ({0})")]
    Numeric(String),
}

pub struct SparseLu {
    n: usize,
    pattern: SymbolicSparseColMat<usize>,
    slots: Vec<usize>,
    values: Vec<f64>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    factored: bool,
    buf: MemBuffer,
    /// Numeric factorisations done.
    pub factorizations: u64,
}

impl SparseLu {
    /// Symbolic analysis of the pattern given by triplet coordinates (duplicates allowed).
    pub fn analyze(n: usize, rows: &[usize], cols: &[usize]) -> Result<Self, LinearError> {
        let mut order: Vec<usize> = (0..rows.len()).collect();
        order.sort_unstable_by_key(|&k| (cols[k], rows[k]));
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::with_capacity(rows.len());
        let mut slots = vec![0usize; rows.len()];
        let mut last = (usize::MAX, usize::MAX);
        for &k in &order {
            let key = (cols[k], rows[k]);
            if key != last {
                row_idx.push(rows[k]);
                col_ptr[cols[k] + 1] += 1;
                last = key;
            }
            slots[k] = row_idx.len() - 1;
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        let nnz = row_idx.len();
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        // Rows and columns with more than ~100 entries are the hub's: ordering them last
        // keeps the fill of the arrowhead (tethers coupled only through the hub) linear in
        // the model size. (faer's COLAMD counts `dense * n` entries, not `dense * sqrt(n)`.)
        let dense = 100.0 / n.max(1) as f64;
        let params = LuSymbolicParams {
            colamd_params: faer::sparse::linalg::colamd::Control {
                dense_row: dense,
                dense_col: dense,
                aggressive: true,
            },
            // Measured (BENCHMARKS.md): faer's automatic switch to supernodal LU made the
            // 100-tether sail 1.6x slower; these banded-arrowhead patterns favour simplicial.
            supernodal_flop_ratio_threshold:
                faer::sparse::linalg::SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let symbolic = factorize_symbolic_lu(pattern.as_ref(), params)
            .map_err(|e| LinearError::Symbolic(format!("{e:?}")))?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        Ok(Self {
            n,
            pattern,
            slots,
            values: vec![0.0; nnz],
            symbolic,
            numeric: NumericLu::new(),
            factored: false,
            buf: MemBuffer::new(req),
            factorizations: 0,
        })
    }

    pub fn size(&self) -> usize {
        self.n
    }

    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    pub fn is_factored(&self) -> bool {
        self.factored
    }

    /// Forget the factors (the next solve needs a new factorisation).
    pub fn invalidate(&mut self) {
        self.factored = false;
    }

    /// Numeric factorisation of the matrix whose triplet values (in the analysed order) are `vals`.
    pub fn factor(&mut self, vals: &[f64]) -> Result<(), LinearError> {
        self.values.fill(0.0);
        for (k, &v) in vals.iter().enumerate() {
            self.values[self.slots[k]] += v;
        }
        if let Some(bad) = self.values.iter().position(|v| !v.is_finite()) {
            self.factored = false;
            return Err(LinearError::Numeric(format!(
                "non-finite entry at slot {bad}"
            )));
        }
        let a = SparseColMatRef::new(self.pattern.as_ref(), &self.values);
        self.factored = false;
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                a,
                Par::Seq,
                MemStack::new(&mut self.buf),
                Default::default(),
            )
            .map_err(|e| LinearError::Numeric(format!("{e:?}")))?;
        self.factored = true;
        self.factorizations += 1;
        Ok(())
    }

    /// Solve `A x = rhs` in place with the current factors.
    pub fn solve(&mut self, rhs: &mut [f64]) {
        debug_assert!(self.factored);
        let lu = LuRef::new_unchecked(&self.symbolic, &self.numeric);
        let m = MatMut::from_column_major_slice_mut(rhs, self.n, 1);
        lu.solve_in_place_with_conj(Conj::No, m, Par::Seq, MemStack::new(&mut self.buf));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_small_nonsymmetric_system_with_duplicates_and_zero_diagonal() {
        // [[0, 2, 1], [1, 0, 0], [3, 1, 4]] with one entry given as two halves.
        let rows = [0, 0, 0, 1, 2, 2, 2];
        let cols = [1, 1, 2, 0, 0, 1, 2];
        let vals = [1.0, 1.0, 1.0, 1.0, 3.0, 1.0, 4.0];
        let mut lu = SparseLu::analyze(3, &rows, &cols).unwrap();
        lu.factor(&vals).unwrap();
        let x = [0.5, -1.0, 2.0];
        let mut b = [2.0 * x[1] + x[2], x[0], 3.0 * x[0] + x[1] + 4.0 * x[2]];
        lu.solve(&mut b);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14);
        }
    }
}
