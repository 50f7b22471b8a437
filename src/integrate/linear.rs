//! Sparse LU of the Newton matrix, with faer's symbolic/numeric split: the pattern is analysed
//! once per mesh ([`SparseLu::analyze`], faer's COLAMD), numeric refactorisations reuse that
//! analysis, write values straight into the matrix through a precomputed triplet-to-slot map,
//! and follow the last factorisation's pivots while they hold (`super::refactor`).
//! [`super::lu::Lu`] chooses between it and the structured solver of [`super::structured`].

use std::ops::Range;

use faer::sparse::SymbolicSparseColMat;
use faer::sparse::linalg::lu::{LuSymbolicParams, SymbolicLu, factorize_symbolic_lu};

use super::refactor::{Columns, Csc, Numeric, Pivots};

#[derive(Debug, thiserror::Error)]
pub enum LinearError {
    #[error("the Newton matrix is structurally singular ({0})")]
    Symbolic(String),
    #[error("the Newton matrix is numerically singular ({0})")]
    Numeric(String),
}

/// faer's simplicial LU (column ordering by COLAMD, partial pivoting by rows; the numeric
/// factorisation faer's to the bit, with refactorisations along the last pivots,
/// `Numeric`), with its own triangular solves on a copy of the factors made for them (see
/// `Factors`).
pub struct SparseLu {
    n: usize,
    pattern: SymbolicSparseColMat<usize>,
    slots: Vec<usize>,
    values: Vec<f64>,
    symbolic: SymbolicLu<usize>,
    numeric: Numeric,
    factors: Factors,
    work: Vec<f64>,
    factored: bool,
    /// Solves since the sweeps were laid out with every entry, and whether they have since
    /// been laid out again without the zeros ([`COMPACT_AFTER`]).
    solves: u32,
    compact: bool,
    /// Numeric factorisations done, and how many of them kept the last one's pivots.
    pub factorizations: u64,
    replays: u64,
}

/// Solves after which the sweeps are laid out again without the factors' zeros: a layout
/// costs about a hundred solves of the paper's sails (measured through the 1,455 layouts that
/// made case E adaptive 40 % slower when zeros were left out at every factorisation, some
/// turning non-zero at the next; BENCHMARKS.md), and leaving out their 8 % of zeros saves 8 %
/// of a solve, so the factors must serve about a thousand solves to pay it back. Fixed steps
/// reuse factors for thousands of steps; adaptive ones refactorise every step or two.
const COMPACT_AFTER: u32 = 1000;

/// `P A Q = L U` laid out for the solve: both permutations as gathers, and each triangle as
/// a [`Sweep`].
#[derive(Default)]
struct Factors {
    /// `y_i = b[row_gather[i]]` (faer's row permutation).
    row_gather: Vec<u32>,
    /// `x_i = y[col_gather[i]]` (the inverse of the column permutation).
    col_gather: Vec<u32>,
    /// `L` forward (unit diagonal), `U` backward.
    lower: Sweep,
    upper: Sweep,
}

/// One triangular solve `y := T^-1 y` by columns, as faer does it: in the solve's column
/// order, `x_j = y_j / t_jj` (as `y_j * (1 / t_jj)`, 1 for `L`), then `y_i -= t_ij x_j` for the
/// column's other rows. Only the order in which each `y_i` takes its updates matters to the
/// result, so two consecutive columns `j`, `k` may be swept together: `j`'s entry in row `k`
/// first (it is `k`'s last update before `x_k` is read), then each row they share takes both
/// updates in one visit, `(y_i - t_ij x_j) - t_ik x_k`, and the rest one each. The results
/// are faer's to the bit (`y + (-t) x` is `y - t x` in IEEE arithmetic, signed zeros
/// included, so entries are stored negated); a shared row is loaded and stored once instead
/// of twice, which is what the solve of these small, filled factors spends its time on
/// (measured: groups of four columns were slower than pairs, BENCHMARKS.md).
///
/// Factors that serve many solves ([`COMPACT_AFTER`]) are laid out again without the entries
/// that are exactly zero: their update leaves `y_i` as it is, except that `-0 + 0` is `+0` and
/// that `0 inf` is `NaN` (a singular matrix's solution is not finite either way). The factors
/// of a sail without gravity, control or thrust are 60 % zeros, the paper's cases' 8 %
/// (BENCHMARKS.md); their results are the same bits as before. A refill that finds one of them
/// non-zero has the sweep laid out again with every entry.
#[derive(Default)]
struct Sweep {
    blocks: Vec<Block>,
    /// Rows and negated entries of one column of a block.
    row: Vec<u32>,
    val: Vec<f64>,
    /// Rows shared by a pair's two columns, and their two negated entries.
    pair_row: Vec<u32>,
    pair_val: Vec<[f64; 2]>,
    /// Where each entry above comes from in the triangle's values (for a refill), and per
    /// block its two diagonals' (`NONE`: 1) and its link's.
    src_val: Vec<u32>,
    src_pair: Vec<[u32; 2]>,
    src_block: Vec<[u32; 3]>,
    /// The places of the entries left out because they were zero.
    src_zero: Vec<u32>,
}

/// A column's entries off the diagonal that [`Sweep::load`] lays out, and their places.
struct Entries<'a> {
    j: usize,
    diag_inv: f64,
    diag_src: u32,
    rows: &'a [usize],
    vals: &'a [f64],
    src: &'a [u32],
}

/// One column (`second == NONE`) or two consecutive ones of a [`Sweep`].
#[derive(Clone, Copy)]
struct Block {
    first: u32,
    second: u32,
    /// `1 / t_jj` of both columns.
    diag_inv: [f64; 2],
    /// `-t_kj` (`first`'s entry in `second`'s row), if `link`.
    link_val: f64,
    link: bool,
    /// `row`/`val`: `first`'s entries from `start`, `second`'s from `mid`, up to `end`.
    start: u32,
    mid: u32,
    end: u32,
    /// `pair_row`/`pair_val` from `pair_start` to `pair_end`.
    pair_start: u32,
    pair_end: u32,
}

const NONE: u32 = u32::MAX;

/// Two consecutive columns are swept together when they share at least this many rows.
const PAIR_MIN_SHARED: usize = 2;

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
        let numeric = Numeric::new(symbolic.col_perm().arrays().0);
        Ok(Self {
            n,
            pattern,
            slots,
            values: vec![0.0; nnz],
            symbolic,
            numeric,
            factors: Factors::default(),
            work: vec![0.0; n],
            factored: false,
            solves: 0,
            compact: false,
            factorizations: 0,
            replays: 0,
        })
    }

    pub fn size(&self) -> usize {
        self.n
    }

    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Triplets the analysed pattern was given as (duplicates included): the length of
    /// [`Self::factor`]'s values.
    pub fn entries(&self) -> usize {
        self.slots.len()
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
        // The triplets of `analyze`, in its order: the pattern the pivots were recorded on.
        debug_assert_eq!(vals.len(), self.slots.len());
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
        self.factored = false;
        let a = Csc {
            ptr: self.pattern.col_ptr(),
            row: self.pattern.row_idx(),
            val: &self.values,
        };
        let num = &mut self.numeric;
        match num.factor(&a) {
            Ok(pivots) => {
                // Same pattern and pivots as the factors the solve holds, and no entry the
                // sweeps leave out (a zero) became non-zero: new values only.
                let kept = pivots == Pivots::Kept && self.factors.refill(num.l().val, num.u().val);
                if !kept {
                    let col_perm_inv = self.symbolic.col_perm().arrays().1;
                    self.factors
                        .load(num.l(), num.u(), num.row_perm(), col_perm_inv, false);
                    self.solves = 0;
                    self.compact = false;
                }
                if pivots == Pivots::Kept {
                    self.replays += 1;
                }
            }
            Err(j) => {
                return Err(LinearError::Numeric(format!(
                    "no pivot in column {j} of the factorisation"
                )));
            }
        }
        self.factored = true;
        self.factorizations += 1;
        Ok(())
    }

    /// Factorisations that kept the last one's pivots (`Numeric`).
    pub fn replays(&self) -> u64 {
        self.replays
    }

    /// Solve `A x = rhs` in place with the current factors.
    pub fn solve(&mut self, rhs: &mut [f64]) {
        debug_assert!(self.factored);
        if !self.compact {
            self.solves += 1;
            if self.solves >= COMPACT_AFTER {
                let num = &self.numeric;
                let col_perm_inv = self.symbolic.col_perm().arrays().1;
                self.factors
                    .load(num.l(), num.u(), num.row_perm(), col_perm_inv, true);
                self.compact = true;
            }
        }
        self.factors.solve(rhs, &mut self.work);
    }
}

impl Factors {
    /// `zeros_out`: leave the entries that are zero out of the sweeps.
    fn load(
        &mut self,
        l: Columns,
        u: Columns,
        row_perm: &[u32],
        col_perm_inv: &[usize],
        zeros_out: bool,
    ) {
        let n = row_perm.len();
        assert!(
            n < NONE as usize,
            "Newton system too large for 32-bit indices"
        );
        self.row_gather.clear();
        self.row_gather.extend_from_slice(row_perm);
        self.col_gather.clear();
        self.col_gather
            .extend(col_perm_inv.iter().map(|&i| i as u32));
        assert!(
            self.row_gather
                .iter()
                .chain(&self.col_gather)
                .all(|&i| (i as usize) < n),
            "LU permutation index out of range"
        );
        // faer stores L's unit diagonal first in its column and U's diagonal last.
        self.lower.load(
            n,
            zeros_out,
            (0..n).map(|j| {
                let (rows, vals) = l.col(j);
                assert_eq!(rows[0], j, "L's diagonal is not first in column {j}");
                SweepColumn {
                    j,
                    diag_inv: 1.0,
                    diag_src: NONE,
                    rows: &rows[1..],
                    vals: &vals[1..],
                    src: l.ptr[j] + 1,
                }
            }),
        );
        self.upper.load(
            n,
            zeros_out,
            (0..n).rev().map(|j| {
                let (rows, vals) = u.col(j);
                let last = rows.len() - 1;
                assert_eq!(rows[last], j, "U's diagonal is not last in column {j}");
                let at = u.ptr[j];
                SweepColumn {
                    j,
                    diag_inv: 1.0 / vals[last],
                    diag_src: (at + last) as u32,
                    rows: &rows[..last],
                    vals: &vals[..last],
                    src: at,
                }
            }),
        );
    }

    /// New values for the factors `load` laid out, of the same pattern and pivots; `false`
    /// (and the factors unusable until the next `load`) where an entry the sweeps left out
    /// is no longer zero.
    fn refill(&mut self, l: &[f64], u: &[f64]) -> bool {
        self.lower.refill(l) && self.upper.refill(u)
    }

    /// `x = Q U^-1 L^-1 P b` in place of `b`; `y` is scratch of the system's size.
    fn solve(&self, b: &mut [f64], y: &mut [f64]) {
        let n = self.row_gather.len();
        assert!(b.len() == n && y.len() == n && self.col_gather.len() == n);
        // SAFETY: `load` checked both permutations' entries against `n`.
        unsafe {
            for (yi, &g) in y.iter_mut().zip(&self.row_gather) {
                *yi = *b.get_unchecked(g as usize);
            }
            self.lower.run(y);
            self.upper.run(y);
            for (bi, &g) in b.iter_mut().zip(&self.col_gather) {
                *bi = *y.get_unchecked(g as usize);
            }
        }
    }
}

/// One column of a triangle as [`Sweep::load`] takes it: its other entries than the
/// diagonal, and where they and the diagonal sit in the triangle's values (for
/// [`Sweep::refill`]).
#[derive(Clone, Copy)]
struct SweepColumn<'a> {
    j: usize,
    /// `1 / t_jj`, and `t_jj`'s place (`NONE`: the unit diagonal of `L`).
    diag_inv: f64,
    diag_src: u32,
    rows: &'a [usize],
    vals: &'a [f64],
    /// The place of `vals[0]`.
    src: usize,
}

impl Sweep {
    /// From the columns in solve order; `zeros_out`: without their zero entries.
    fn load<'a>(
        &mut self,
        n: usize,
        zeros_out: bool,
        columns: impl Iterator<Item = SweepColumn<'a>>,
    ) {
        self.blocks.clear();
        self.row.clear();
        self.val.clear();
        self.pair_row.clear();
        self.pair_val.clear();
        self.src_val.clear();
        self.src_pair.clear();
        self.src_block.clear();
        self.src_zero.clear();
        let idx = |v: usize| v as u32;
        // Each column's entries (without its zeros if `zeros_out`: a zero's update leaves
        // `y_i` as it is), with their places, in three lists for all columns.
        let columns: Vec<SweepColumn<'a>> = columns.collect();
        let total: usize = columns.iter().map(|c| c.rows.len()).sum();
        let (mut rows, mut vals, mut src) = (
            Vec::with_capacity(total),
            Vec::with_capacity(total),
            Vec::with_capacity(total),
        );
        let mut ends = Vec::with_capacity(columns.len());
        for c in &columns {
            for (q, (&i, &v)) in c.rows.iter().zip(c.vals).enumerate() {
                if zeros_out && v == 0.0 {
                    self.src_zero.push(idx(c.src + q));
                } else {
                    rows.push(i);
                    vals.push(v);
                    src.push(idx(c.src + q));
                }
            }
            ends.push(rows.len());
        }
        let columns: Vec<Entries> = columns
            .iter()
            .zip(&ends)
            .scan(0, |start, (c, &end)| {
                let at = std::mem::replace(start, end)..end;
                Some(Entries {
                    j: c.j,
                    diag_inv: c.diag_inv,
                    diag_src: c.diag_src,
                    rows: &rows[at.clone()],
                    vals: &vals[at.clone()],
                    src: &src[at],
                })
            })
            .collect();
        // Where each row sits in the next column (scratch, `NONE` where absent).
        let mut in_second = vec![NONE; n];
        let mut c = 0;
        while c < columns.len() {
            let first = &columns[c];
            let j = first.j;
            let mut src_block = [first.diag_src, NONE, NONE];
            let mut block = Block {
                first: idx(j),
                second: NONE,
                diag_inv: [first.diag_inv, 1.0],
                link_val: 0.0,
                link: false,
                start: idx(self.row.len()),
                mid: 0,
                end: 0,
                pair_start: idx(self.pair_row.len()),
                pair_end: 0,
            };
            let next = columns.get(c + 1);
            let shared = next.map_or(0, |second| {
                for (p, &i) in second.rows.iter().enumerate() {
                    in_second[i] = idx(p);
                }
                assert!(
                    !second.rows.contains(&j),
                    "column {} has an entry in row {j}",
                    second.j
                );
                first
                    .rows
                    .iter()
                    .filter(|&&i| i != second.j && in_second[i] != NONE)
                    .count()
            });
            match next {
                Some(second) if shared >= PAIR_MIN_SHARED => {
                    let k = second.j;
                    block.second = idx(k);
                    block.diag_inv[1] = second.diag_inv;
                    src_block[1] = second.diag_src;
                    let mut taken = vec![false; second.rows.len()];
                    for (q, (&i, &v)) in first.rows.iter().zip(first.vals).enumerate() {
                        if i == k {
                            block.link = true;
                            block.link_val = -v;
                            src_block[2] = first.src[q];
                        } else if in_second[i] != NONE {
                            let p = in_second[i] as usize;
                            taken[p] = true;
                            self.pair_row.push(idx(i));
                            self.pair_val.push([-v, -second.vals[p]]);
                            self.src_pair.push([first.src[q], second.src[p]]);
                        } else {
                            self.row.push(idx(i));
                            self.val.push(-v);
                            self.src_val.push(first.src[q]);
                        }
                    }
                    block.mid = idx(self.row.len());
                    for (p, (&i, &v)) in second.rows.iter().zip(second.vals).enumerate() {
                        if !taken[p] {
                            self.row.push(idx(i));
                            self.val.push(-v);
                            self.src_val.push(second.src[p]);
                        }
                    }
                    c += 2;
                }
                _ => {
                    self.row.extend(first.rows.iter().map(|&i| idx(i)));
                    self.val.extend(first.vals.iter().map(|v| -v));
                    self.src_val.extend(first.src);
                    block.mid = idx(self.row.len());
                    c += 1;
                }
            }
            self.src_block.push(src_block);
            if let Some(second) = next {
                for &i in second.rows {
                    in_second[i] = NONE;
                }
            }
            block.end = idx(self.row.len());
            block.pair_end = idx(self.pair_row.len());
            self.blocks.push(block);
        }
        // The sweep indexes without bounds checks on this.
        let inside = |j: u32| (j as usize) < n;
        assert!(
            self.row.iter().chain(&self.pair_row).all(|&i| inside(i))
                && self
                    .blocks
                    .iter()
                    .all(|b| inside(b.first) && (b.second == NONE || inside(b.second))),
            "LU factor index out of range"
        );
    }

    /// New entries from the triangle's values `vals`, for the pattern `load` laid out: the
    /// same arithmetic as `load`, so the same bits; `false` (and this sweep unusable until the
    /// next `load`) where an entry `load` left out as zero is not zero any more.
    fn refill(&mut self, vals: &[f64]) -> bool {
        if self.src_zero.iter().any(|&s| vals[s as usize] != 0.0) {
            return false;
        }
        for (v, &s) in self.val.iter_mut().zip(&self.src_val) {
            *v = -vals[s as usize];
        }
        for (v, &[a, b]) in self.pair_val.iter_mut().zip(&self.src_pair) {
            *v = [-vals[a as usize], -vals[b as usize]];
        }
        for (b, &[d0, d1, link]) in self.blocks.iter_mut().zip(&self.src_block) {
            if d0 != NONE {
                b.diag_inv[0] = 1.0 / vals[d0 as usize];
            }
            if d1 != NONE {
                b.diag_inv[1] = 1.0 / vals[d1 as usize];
            }
            if b.link {
                b.link_val = -vals[link as usize];
            }
        }
        true
    }

    fn run(&self, y: &mut [f64]) {
        let y = y.as_mut_ptr();
        let (r, v) = (self.pair_row.as_ptr(), self.pair_val.as_ptr());
        // SAFETY: `load` checked every row and column index against `n`, the length of `y`
        // (asserted by `Factors::solve`), and made every block's ranges lie in `row`/`val`
        // and `pair_row`/`pair_val`.
        unsafe {
            for b in &self.blocks {
                let j = b.first as usize;
                let xj = *y.add(j) * b.diag_inv[0];
                *y.add(j) = xj;
                if b.second == NONE {
                    axpy_scatter(
                        y,
                        &self.row,
                        &self.val,
                        b.start as usize..b.mid as usize,
                        xj,
                    );
                    continue;
                }
                let k = b.second as usize;
                if b.link {
                    *y.add(k) += b.link_val * xj;
                }
                let xk = *y.add(k) * b.diag_inv[1];
                *y.add(k) = xk;
                for p in b.pair_start as usize..b.pair_end as usize {
                    let i = *r.add(p) as usize;
                    let [a, c] = *v.add(p);
                    *y.add(i) = (*y.add(i) + a * xj) + c * xk;
                }
                axpy_scatter(
                    y,
                    &self.row,
                    &self.val,
                    b.start as usize..b.mid as usize,
                    xj,
                );
                axpy_scatter(y, &self.row, &self.val, b.mid as usize..b.end as usize, xk);
            }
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
        for k in range {
            *y.add(*r.add(k) as usize) += *v.add(k) * x;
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

    /// faer's own simplicial factorisation of `vals` on `lu`'s analysis: `L`'s and `U`'s
    /// values (as bits) and rows, and the row permutation.
    fn faers_factors(lu: &SparseLu, vals: &[f64]) -> Factored {
        faers_result(lu, vals).expect("faer factorises it")
    }

    /// [`faers_factors`], or the column where faer found no pivot.
    fn faers_result(lu: &SparseLu, vals: &[f64]) -> Result<Factored, usize> {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::sparse::SparseColMatRef;
        use faer::sparse::linalg::lu::simplicial::{
            SimplicialLu, factorize_simplicial_numeric_lu, factorize_simplicial_numeric_lu_scratch,
        };
        let n = lu.n;
        let mut values = vec![0.0; lu.nnz()];
        for (k, &v) in vals.iter().enumerate() {
            values[lu.slots[k]] += v;
        }
        let a = SparseColMatRef::new(lu.pattern.as_ref(), &values);
        let (mut row_perm, mut row_perm_inv) = (vec![0usize; n], vec![0usize; n]);
        let mut numeric = SimplicialLu::new();
        let mut buf = MemBuffer::new(factorize_simplicial_numeric_lu_scratch::<usize, f64>(n, n));
        match factorize_simplicial_numeric_lu(
            &mut row_perm,
            &mut row_perm_inv,
            &mut numeric,
            a,
            lu.symbolic.col_perm(),
            MemStack::new(&mut buf),
        ) {
            Ok(()) => {}
            Err(faer::sparse::linalg::LuError::SymbolicSingular { index }) => return Err(index),
            Err(e) => panic!("{e:?}"),
        }
        let (l, u) = (numeric.l_factor_unsorted(), numeric.u_factor_unsorted());
        // faer's arrays may run past the last column's end.
        let (nl, nu) = (l.col_ptr()[n], u.col_ptr()[n]);
        let b = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        Ok((
            b(&l.val()[..nl]),
            b(&u.val()[..nu]),
            l.row_idx()[..nl].to_vec(),
            u.row_idx()[..nu].to_vec(),
            row_perm,
        ))
    }

    type Factored = (Vec<u64>, Vec<u64>, Vec<usize>, Vec<usize>, Vec<usize>);

    fn row_perm(lu: &SparseLu) -> Vec<usize> {
        lu.numeric.row_perm().iter().map(|&r| r as usize).collect()
    }

    fn our_factors(lu: &SparseLu) -> Factored {
        let (l, u) = (lu.numeric.l(), lu.numeric.u());
        let b = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        (
            b(l.val),
            b(u.val),
            l.row.to_vec(),
            u.row.to_vec(),
            row_perm(lu),
        )
    }

    /// The numeric factorisation is faer's to the bit: afresh, along the last pivots, and
    /// where new values move a pivot part of the way through (the rest searched again).
    #[test]
    fn the_factors_are_faers_to_the_bit_afresh_and_along_the_last_pivots() {
        let n = 40;
        let (mut rows, mut cols) = (Vec::new(), Vec::new());
        for i in 0..n {
            for c in [i, (i + 1) % n, (i + 5) % n, n - 1] {
                rows.push(i);
                cols.push(c);
            }
            rows.push(n - 3);
            cols.push(i);
        }
        // Weak diagonals (pivoting happens) and values that move with `s`.
        let values = |s: f64| -> Vec<f64> {
            (0..rows.len())
                .map(|k| {
                    let w = if rows[k] == cols[k] { 0.05 } else { 1.0 };
                    w * ((k as f64 * 0.77 + s).sin() + 0.3 * s)
                })
                .collect()
        };
        let mut lu = SparseLu::analyze(n, &rows, &cols).unwrap();
        lu.factor(&values(0.0)).unwrap();
        assert!(our_factors(&lu) == faers_factors(&lu, &values(0.0)));
        assert_eq!(lu.replays(), 0);
        // Small changes keep the pivots.
        for s in [1e-3, 2e-3, 5e-3] {
            lu.factor(&values(s)).unwrap();
            assert!(
                our_factors(&lu) == faers_factors(&lu, &values(s)),
                "s = {s}"
            );
            // And the solve with the refilled sweeps is the solve of freshly loaded ones.
            let mut fresh = SparseLu::analyze(n, &rows, &cols).unwrap();
            fresh.factor(&values(s)).unwrap();
            let b: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
            let (mut x, mut y) = (b.clone(), b);
            lu.solve(&mut x);
            fresh.solve(&mut y);
            assert!(x.iter().zip(&y).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
        assert_eq!(lu.replays(), 3);
        // Large ones move some pivot after the first column.
        let mut moved_late = 0;
        for s in [0.7, 1.9, 3.1, 4.4] {
            let kept = row_perm(&lu);
            lu.factor(&values(s)).unwrap();
            assert!(
                our_factors(&lu) == faers_factors(&lu, &values(s)),
                "s = {s}"
            );
            let now = row_perm(&lu);
            moved_late += usize::from(now[0] == kept[0] && now != kept);
        }
        assert!(
            moved_late > 0,
            "the test needs a pivot moved part of the way through"
        );
        assert_eq!(lu.factorizations, 8);
    }

    /// Random patterns, some structurally singular, each factorised again and again with
    /// values that keep or move pivots, tie them, or hold zeros and signed zeros: every
    /// factorisation is faer's to the bit (values, layout, row permutation) or fails at the
    /// column where faer fails, and every solve after one that kept the pivots is that of a
    /// fresh analysis.
    #[test]
    fn refactorisations_of_random_matrices_are_faers_to_the_bit() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let (mut kept, mut moved, mut refused) = (0, 0, 0);
        for trial in 0..400 {
            let n = 1 + (next() % if trial % 3 == 0 { 60 } else { 12 }) as usize;
            let (mut rows, mut cols) = (Vec::new(), Vec::new());
            let per_column = 1 + next() % 4;
            for c in 0..n {
                if next() % 10 != 0 {
                    rows.push(c);
                    cols.push(c);
                }
                for _ in 0..per_column {
                    rows.push((next() % n as u64) as usize);
                    cols.push(c);
                }
            }
            let Ok(mut lu) = SparseLu::analyze(n, &rows, &cols) else {
                continue;
            };
            let mut unit = || (next() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
            let base: Vec<f64> = (0..rows.len()).map(|_| unit()).collect();
            for step in 0..10 {
                let vals: Vec<f64> = match step % 5 {
                    0 => base.clone(),
                    1 => base.iter().map(|v| v + 1e-6 * unit()).collect(),
                    2 => base
                        .iter()
                        .map(|_| [1.0, -1.0, 0.0, 2.0][(unit().abs() * 3.99) as usize])
                        .collect(),
                    3 => base
                        .iter()
                        .map(|&v| if unit() > 0.3 { -0.0 } else { v })
                        .collect(),
                    _ => base.iter().map(|v| v * (1.0 + 0.5 * unit())).collect(),
                };
                let before = lu.replays();
                match (faers_result(&lu, &vals), lu.factor(&vals)) {
                    (Ok(theirs), Ok(())) => {
                        assert!(our_factors(&lu) == theirs, "trial {trial} step {step}");
                        if lu.replays() > before {
                            kept += 1;
                            let mut fresh = SparseLu::analyze(n, &rows, &cols).unwrap();
                            fresh.factor(&vals).unwrap();
                            let b: Vec<f64> = (0..n).map(|i| (0.9 * i as f64).cos()).collect();
                            let (mut x, mut y) = (b.clone(), b);
                            lu.solve(&mut x);
                            fresh.solve(&mut y);
                            // Both laid out with every entry: the same bits.
                            assert!(
                                x.iter().zip(&y).all(|(a, b)| a.to_bits() == b.to_bits()),
                                "trial {trial} step {step}: {x:?} vs {y:?}"
                            );
                        } else {
                            moved += 1;
                        }
                    }
                    (Err(j), Err(e)) => {
                        assert!(
                            e.to_string().contains(&format!("column {j} ")),
                            "{e} vs {j}"
                        );
                        refused += 1;
                    }
                    (theirs, ours) => panic!(
                        "trial {trial} step {step}: faer {:?}, esail {ours:?}",
                        theirs.err()
                    ),
                }
            }
        }
        assert!(
            kept > 100 && moved > 100 && refused > 10,
            "{kept} {moved} {refused}"
        );
    }

    /// A column left with no row to pivot on is refused, as faer refuses it.
    #[test]
    fn a_matrix_with_a_row_of_no_entries_is_refused() {
        // [[1, 2], [0, 0]]: the second column's only row is the first column's pivot.
        let mut lu = SparseLu::analyze(2, &[0, 0], &[0, 1]).unwrap();
        let err = lu.factor(&[1.0, 2.0]).unwrap_err();
        assert!(err.to_string().contains("no pivot"), "{err}");
        assert!(!lu.is_factored());
    }

    /// The solve's own triangular sweeps do faer's floating-point operations in faer's order:
    /// on a nonsymmetric matrix with fill, pivoting and zero entries, with single and paired
    /// columns, the solution is faer's to the bit (the paper's numbers were produced with
    /// faer's solve).
    #[test]
    fn the_solve_is_faers_to_the_bit() {
        let n = 60;
        let (rows, cols, vals) = arrowhead(n, 0.0, |i| {
            if i % 7 == 0 {
                0.0
            } else {
                1.0 / (i + 1) as f64
            }
        });
        let mut ours = SparseLu::analyze(n, &rows, &cols).unwrap();
        ours.factor(&vals).unwrap();
        // Both kinds of sweep block occur (the arrowhead's rows are shared by many columns).
        for sweep in [&ours.factors.lower, &ours.factors.upper] {
            assert!(sweep.blocks.iter().any(|b| b.second == NONE));
            assert!(sweep.blocks.iter().any(|b| b.second != NONE && b.link));
            assert!(sweep.blocks.iter().any(|b| b.pair_end > b.pair_start));
        }
        let b: Vec<f64> = (0..n).map(|i| (0.9 * i as f64).cos() - 0.2).collect();
        let theirs = faers_solve(&ours, &vals, &b);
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

    /// Entries of the factors that are exactly zero are left out of the sweeps once the
    /// factors have served [`COMPACT_AFTER`] solves (the matched model's factors are 60 %
    /// zeros: no gravity, no control, no thrust), and a refactorisation along the same pivots
    /// that makes one of them non-zero lays the sweeps out again with every entry.
    #[test]
    fn zeros_of_long_used_factors_are_left_out_of_the_solve_until_they_are_not_zero() {
        let n = 60;
        let border = |on: bool| {
            move |i: usize| {
                if on && i.is_multiple_of(2) {
                    0.5 / (i + 1) as f64
                } else {
                    0.0
                }
            }
        };
        // A diagonal strong enough that every factorisation pivots on it.
        let (rows, cols, zeros) = arrowhead(n, 10.0, border(false));
        let (_, _, full) = arrowhead(n, 10.0, border(true));
        let swept = |lu: &SparseLu| {
            let f = &lu.factors;
            [&f.lower, &f.upper]
                .iter()
                .map(|s| {
                    s.row.len() + 2 * s.pair_row.len() + s.blocks.iter().filter(|b| b.link).count()
                })
                .sum::<usize>()
        };
        let b: Vec<f64> = (0..n).map(|i| (0.9 * i as f64).cos() - 0.2).collect();
        // Solves `count` times; each time faer's numbers (only a zero's sign may differ:
        // `-0 + 0` is `+0`). The sweeps' entries after the first solve and after the last.
        let solve = |lu: &mut SparseLu, vals: &[f64], count: u32| {
            let theirs = faers_solve(lu, vals, &b);
            let mut after = Vec::new();
            for _ in 0..count {
                let mut x = b.clone();
                lu.solve(&mut x);
                assert!(
                    x.iter().zip(&theirs).all(|(a, b)| a == b),
                    "{x:?} vs {theirs:?}"
                );
                if after.is_empty() {
                    after.push(swept(lu));
                }
            }
            after.push(swept(lu));
            (after[0], after[1])
        };
        let mut lu = SparseLu::analyze(n, &rows, &cols).unwrap();
        lu.factor(&zeros).unwrap();
        let every = swept(&lu);
        let (first, compacted) = solve(&mut lu, &zeros, COMPACT_AFTER + 1);
        assert!(
            first == every && compacted < every,
            "{every} {first} {compacted}"
        );
        // The border turns non-zero: every entry again, and the same bits as factors laid out
        // afresh for these values.
        lu.factor(&full).unwrap();
        assert_eq!(lu.replays(), 1, "the refactorisation kept the pivots");
        let mut fresh = SparseLu::analyze(n, &rows, &cols).unwrap();
        fresh.factor(&full).unwrap();
        assert!(swept(&lu) == every && swept(&fresh) == every);
        let (mut x, mut y) = (b.clone(), b.clone());
        lu.solve(&mut x);
        fresh.solve(&mut y);
        assert!(x.iter().zip(&y).all(|(a, b)| a.to_bits() == b.to_bits()));
        solve(&mut lu, &full, 3);
        // Zero again: a refill keeps the layout with every entry until the factors have
        // served long enough again.
        lu.factor(&zeros).unwrap();
        let with_border = swept(&lu);
        let (first, compacted) = solve(&mut lu, &zeros, COMPACT_AFTER + 1);
        assert!(
            with_border == every && first == every && compacted < every,
            "{with_border} {first} {compacted} {every}"
        );
    }

    /// A banded matrix with a diagonal `strong` plus 0.1-0.3 (pivoting happens where `strong`
    /// is small), a border column of entries `border(i)` and a border row: triplets
    /// `(rows, cols, vals)`.
    fn arrowhead(
        n: usize,
        strong: f64,
        border: impl Fn(usize) -> f64,
    ) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
        let mut push = |r: usize, c: usize, v: f64| {
            rows.push(r);
            cols.push(c);
            vals.push(v);
        };
        for i in 0..n {
            push(i, i, strong + 0.1 + (i as f64 * 0.7).sin().abs() * 0.2);
            push(i, (i + 1) % n, (i as f64 * 1.3).cos());
            push((i + 3) % n, i, (i as f64 * 0.37).sin());
            push(i, n - 1, border(i));
            push(n - 2, i, (i as f64).sqrt() - 3.0);
        }
        (rows, cols, vals)
    }

    /// faer's own factorisation and solve of `A x = b`, on `lu`'s analysis.
    fn faers_solve(lu: &SparseLu, vals: &[f64], b: &[f64]) -> Vec<f64> {
        use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
        use faer::sparse::SparseColMatRef;
        use faer::sparse::linalg::lu::NumericLu;
        use faer::{Conj, MatMut, Par};
        let mut numeric = NumericLu::<usize, f64>::new();
        let mut values = vec![0.0; lu.nnz()];
        for (k, &v) in vals.iter().enumerate() {
            values[lu.slots[k]] += v;
        }
        let a = SparseColMatRef::new(lu.pattern.as_ref(), &values);
        let req = StackReq::any_of(&[
            lu.symbolic
                .factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            lu.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let mut buf = MemBuffer::new(req);
        let factors = lu
            .symbolic
            .factorize_numeric_lu(
                &mut numeric,
                a,
                Par::Seq,
                MemStack::new(&mut buf),
                Default::default(),
            )
            .unwrap();
        let mut x = b.to_vec();
        factors.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut x, b.len(), 1),
            Par::Seq,
            MemStack::new(&mut buf),
        );
        x
    }
}
