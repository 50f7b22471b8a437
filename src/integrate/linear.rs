//! Sparse LU of the Newton matrix, with faer's symbolic/numeric split: the pattern is analysed
//! once per mesh ([`SparseLu::analyze`]), numeric refactorisations reuse that analysis and
//! write values straight into the matrix through a precomputed triplet-to-slot map.
//! [`Lu`] chooses between it and the structured solver of [`super::structured`].

use std::ops::Range;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu::simplicial::{
    SimplicialLu, factorize_simplicial_numeric_lu, factorize_simplicial_numeric_lu_scratch,
};
use faer::sparse::linalg::lu::{LuSymbolicParams, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};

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

/// faer's simplicial LU (column ordering by COLAMD, partial pivoting by rows), with its own
/// triangular solves on a copy of the factors made for them (see [`Factors`]).
pub struct SparseLu {
    n: usize,
    pattern: SymbolicSparseColMat<usize>,
    slots: Vec<usize>,
    values: Vec<f64>,
    symbolic: SymbolicLu<usize>,
    numeric: SimplicialLu<usize, f64>,
    row_perm: Vec<usize>,
    row_perm_inv: Vec<usize>,
    factors: Factors,
    work: Vec<f64>,
    factored: bool,
    buf: MemBuffer,
    /// Numeric factorisations done.
    pub factorizations: u64,
}

/// `P A Q = L U` laid out for the solve: `-L` without its unit diagonal and `-U` without its
/// diagonal, column by column, the diagonal of `U` as reciprocals, both permutations as
/// gathers. The solve does faer's operations in faer's order (each entry of the right-hand
/// side takes its updates in the same order, `x_j` of `U` is `x_j * (1 / u_jj)`, and
/// `y + (-l) x` is `y - l x` in IEEE arithmetic, signed zeros included), so its results are
/// faer's to the bit; it only leaves out faer's per-solve overhead (two permutation passes
/// through a scratch copy, a reciprocal per column, bounds checks) and a load per entry.
#[derive(Default)]
struct Factors {
    /// `y_i = b[row_gather[i]]` (faer's row permutation).
    row_gather: Vec<u32>,
    /// `x_i = y[col_gather[i]]` (the inverse of the column permutation).
    col_gather: Vec<u32>,
    l_ptr: Vec<u32>,
    l_row: Vec<u32>,
    /// `-l_ij`.
    l_val: Vec<f64>,
    u_ptr: Vec<u32>,
    u_row: Vec<u32>,
    /// `-u_ij`.
    u_val: Vec<f64>,
    u_diag_inv: Vec<f64>,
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
        let req = factorize_simplicial_numeric_lu_scratch::<usize, f64>(n, n);
        Ok(Self {
            n,
            pattern,
            slots,
            values: vec![0.0; nnz],
            symbolic,
            numeric: SimplicialLu::new(),
            row_perm: vec![0; n],
            row_perm_inv: vec![0; n],
            factors: Factors::default(),
            work: vec![0.0; n],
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
        // What faer's `SymbolicLu::factorize_numeric_lu` does for a simplicial analysis (the
        // only kind `analyze` asks for), into factors this solver can read.
        factorize_simplicial_numeric_lu(
            &mut self.row_perm,
            &mut self.row_perm_inv,
            &mut self.numeric,
            a,
            self.symbolic.col_perm(),
            MemStack::new(&mut self.buf),
        )
        .map_err(|e| LinearError::Numeric(format!("{e:?}")))?;
        self.factors.load(
            &self.numeric,
            &self.row_perm,
            self.symbolic.col_perm().arrays().1,
        );
        self.factored = true;
        self.factorizations += 1;
        Ok(())
    }

    /// Solve `A x = rhs` in place with the current factors.
    pub fn solve(&mut self, rhs: &mut [f64]) {
        debug_assert!(self.factored);
        self.factors.solve(rhs, &mut self.work);
    }
}

impl Factors {
    fn load(&mut self, lu: &SimplicialLu<usize, f64>, row_perm: &[usize], col_perm_inv: &[usize]) {
        let n = row_perm.len();
        assert!(
            n < u32::MAX as usize,
            "Newton system too large for 32-bit indices"
        );
        let idx = |i: usize| i as u32;
        self.row_gather.clear();
        self.row_gather.extend(row_perm.iter().map(|&i| idx(i)));
        self.col_gather.clear();
        self.col_gather.extend(col_perm_inv.iter().map(|&i| idx(i)));
        let (l, u) = (lu.l_factor_unsorted(), lu.u_factor_unsorted());
        self.l_ptr.clear();
        self.l_row.clear();
        self.l_val.clear();
        self.u_ptr.clear();
        self.u_row.clear();
        self.u_val.clear();
        self.u_diag_inv.clear();
        self.l_ptr.push(0);
        self.u_ptr.push(0);
        for j in 0..n {
            // faer stores L's unit diagonal first in its column and U's diagonal last.
            let (rows, vals) = (l.row_idx_of_col_raw(j), l.val_of_col(j));
            assert_eq!(rows[0], j, "L's diagonal is not first in column {j}");
            self.l_row.extend(rows[1..].iter().map(|&i| idx(i)));
            self.l_val.extend(vals[1..].iter().map(|v| -v));
            self.l_ptr.push(idx(self.l_row.len()));
            let (rows, vals) = (u.row_idx_of_col_raw(j), u.val_of_col(j));
            let last = rows.len() - 1;
            assert_eq!(rows[last], j, "U's diagonal is not last in column {j}");
            self.u_row.extend(rows[..last].iter().map(|&i| idx(i)));
            self.u_val.extend(vals[..last].iter().map(|v| -v));
            self.u_ptr.push(idx(self.u_row.len()));
            self.u_diag_inv.push(1.0 / vals[last]);
        }
        // The solve indexes without bounds checks on this.
        assert!(
            self.l_row
                .iter()
                .chain(&self.u_row)
                .all(|&i| (i as usize) < n),
            "LU factor row index out of range"
        );
    }

    /// `x = Q U^-1 L^-1 P b` in place of `b`; `y` is scratch of the system's size.
    fn solve(&self, b: &mut [f64], y: &mut [f64]) {
        let n = self.u_diag_inv.len();
        assert!(b.len() == n && y.len() == n);
        for (yi, &g) in y.iter_mut().zip(&self.row_gather) {
            *yi = b[g as usize];
        }
        let yp = y.as_mut_ptr();
        // SAFETY: `load` made `l_ptr`, `u_ptr` (n + 1 entries each) delimit `l_row`/`l_val`
        // and `u_row`/`u_val`, and every row index in them is below `n`, the length of `y`.
        unsafe {
            for j in 0..n {
                let (a, e) = (
                    *self.l_ptr.get_unchecked(j),
                    *self.l_ptr.get_unchecked(j + 1),
                );
                let xj = *yp.add(j);
                axpy_scatter(yp, &self.l_row, &self.l_val, a as usize..e as usize, xj);
            }
            for j in (0..n).rev() {
                let (a, e) = (
                    *self.u_ptr.get_unchecked(j),
                    *self.u_ptr.get_unchecked(j + 1),
                );
                let xj = *yp.add(j) * *self.u_diag_inv.get_unchecked(j);
                *yp.add(j) = xj;
                axpy_scatter(yp, &self.u_row, &self.u_val, a as usize..e as usize, xj);
            }
        }
        for (bi, &g) in b.iter_mut().zip(&self.col_gather) {
            *bi = y[g as usize];
        }
    }
}

/// `y[rows[k]] += vals[k] * x` for `k` in `range` (distinct rows, so the order does not
/// matter).
///
/// # Safety
/// `range` must lie inside `rows` and `vals`, and `y` must point to more elements than
/// any `rows[k]`.
#[inline(always)]
unsafe fn axpy_scatter(y: *mut f64, rows: &[u32], vals: &[f64], range: Range<usize>, x: f64) {
    debug_assert!(range.end <= rows.len() && range.end <= vals.len());
    // SAFETY: the caller's promise.
    unsafe {
        let (r, v) = (rows.as_ptr(), vals.as_ptr());
        let mut k = range.start;
        while k + 4 <= range.end {
            let (i0, i1, i2, i3) = (*r.add(k), *r.add(k + 1), *r.add(k + 2), *r.add(k + 3));
            let (v0, v1, v2, v3) = (*v.add(k), *v.add(k + 1), *v.add(k + 2), *v.add(k + 3));
            *y.add(i0 as usize) += v0 * x;
            *y.add(i1 as usize) += v1 * x;
            *y.add(i2 as usize) += v2 * x;
            *y.add(i3 as usize) += v3 * x;
            k += 4;
        }
        while k < range.end {
            *y.add(*r.add(k) as usize) += *v.add(k) * x;
            k += 1;
        }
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

    /// The solve's own triangular sweeps do faer's floating-point operations in faer's order:
    /// on a nonsymmetric matrix with fill, pivoting and zero entries, the solution is faer's
    /// to the bit (the paper's numbers were produced with faer's solve).
    #[test]
    fn the_solve_is_faers_to_the_bit() {
        use faer::dyn_stack::StackReq;
        use faer::sparse::linalg::lu::NumericLu;
        use faer::{Conj, MatMut, Par};
        let n = 60;
        let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
        let mut push = |r: usize, c: usize, v: f64| {
            rows.push(r);
            cols.push(c);
            vals.push(v);
        };
        for i in 0..n {
            // A weak diagonal (pivoting happens), a band, an arrowhead border and some zeros.
            push(i, i, 0.1 + (i as f64 * 0.7).sin().abs() * 0.2);
            push(i, (i + 1) % n, (i as f64 * 1.3).cos());
            push((i + 3) % n, i, (i as f64 * 0.37).sin());
            push(
                i,
                n - 1,
                if i % 7 == 0 {
                    0.0
                } else {
                    1.0 / (i + 1) as f64
                },
            );
            push(n - 2, i, (i as f64).sqrt() - 3.0);
        }
        let mut ours = SparseLu::analyze(n, &rows, &cols).unwrap();
        ours.factor(&vals).unwrap();

        // faer end to end on the same matrix.
        let mut numeric = NumericLu::<usize, f64>::new();
        let mut values = vec![0.0; ours.nnz()];
        for (k, &v) in vals.iter().enumerate() {
            values[ours.slots[k]] += v;
        }
        let a = SparseColMatRef::new(ours.pattern.as_ref(), &values);
        let req = StackReq::any_of(&[
            ours.symbolic
                .factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            ours.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let mut buf = MemBuffer::new(req);
        let lu = ours
            .symbolic
            .factorize_numeric_lu(
                &mut numeric,
                a,
                Par::Seq,
                MemStack::new(&mut buf),
                Default::default(),
            )
            .unwrap();
        let b: Vec<f64> = (0..n).map(|i| (0.9 * i as f64).cos() - 0.2).collect();
        let mut theirs = b.clone();
        lu.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut theirs, n, 1),
            Par::Seq,
            MemStack::new(&mut buf),
        );
        let mut x = b.clone();
        ours.solve(&mut x);
        for i in 0..n {
            assert_eq!(
                x[i].to_bits(),
                theirs[i].to_bits(),
                "entry {i}: {} vs {}",
                x[i],
                theirs[i]
            );
        }
        // And it solves the system.
        let mut r = b;
        for k in 0..vals.len() {
            r[rows[k]] -= vals[k] * x[cols[k]];
        }
        assert!(r.iter().all(|v| v.abs() < 1e-10), "{r:?}");
    }
}
