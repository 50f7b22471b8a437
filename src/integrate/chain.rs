//! One chain of the structured LU ([`super::structured`]): its groups' blocks, factorised as
//! a block-tridiagonal matrix (partial pivoting inside a group, none across groups), its
//! unknowns eliminated into the chain's contribution to the border's Schur complement, and
//! the solve that substitutes forward and back along it. The numeric half: the layout it
//! fills is laid out by the analysis.

use super::block::{
    Disjoint, Factor, lu_factor, lu_solve, lu_solve_columns, max_abs, round_in_place, row_dot,
    single_view, sub_columns, sub_matvec, via_single,
};
use std::collections::HashMap;

/// A chain's test solve (its blocks on a right-hand side of ones) with the rounded factors
/// must agree with the double one to this relative 2-norm, or that chain keeps its double
/// factors. A solve off by `delta` makes each simplified-Newton iteration contract by about
/// `delta` at best; the contraction rule refreshes from 1e-2, so 1e-3 keeps the rounding ten
/// times below what Newton tolerates from a stale matrix. (The whole system's test solve was
/// off by 3e-7 at 100 x 32, 4e-5 at 4 x 16,000 and 1e-4 at 100 x 640, each at 1.00 Newton
/// iteration a step.)
pub const SINGLE_PRECISION_CHECK: f64 = 1e-3;

pub(super) const NONE: usize = usize::MAX;

/// A block's pivot must exceed this fraction of the largest entry of its block row (its
/// group's rows on its own and its neighbours' kept columns, as assembled), or the
/// factorisation falls back to the sparse LU. Partial pivoting inside the block has already
/// taken the largest candidate there, so a pivot this small says that the block is singular to
/// working precision although the pivot the general LU would take across groups may not be.
/// (Below the 1e-9 of a block whose rounded factors fail the single-precision check,
/// `badly_conditioned_factors_stay_double`: a merely ill-conditioned block is still
/// factorised.)
pub(super) const PIVOT_MIN: f64 = 1e-13;

/// A diagonal block, after the elimination of the group before (`D_g - Lo_g D'_{g-1}^-1
/// Up_{g-1}`), must stay within this factor of its block row's largest entry, or the
/// factorisation falls back to the sparse LU. That growth multiplies the round-off of the
/// solve: the `[[1e-12, 1], [1, 1]]` chain grows by 1e12 and is solved to 7.5e-5; this bound
/// keeps a solve within about 1e-10. (The sails' blocks grow by at most 1.2, their pivots
/// stay above 1e-5 of their rows: cases A-G, 4 x 16 elements, adaptive E, deploy-2km, 100 x 2.)
pub(super) const GROWTH_MAX: f64 = 1e6;

/// The four kinds of a chain's unknowns (of a row, or of a column: a `determined` or
/// `last` pair's row and column are different unknowns).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kind {
    Kept,
    Elim,
    Det,
    Last,
}

/// A group's blocks, in one record for placing entries: the offsets in `a` of its blocks on
/// the kept columns of groups `g - 1`, `g`, `g + 1`, and its kept count.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(super) struct GroupInfo {
    pub(super) off: [usize; 3],
    pub(super) rows: usize,
}

#[derive(Default)]
pub(super) struct Chain {
    /// Kept unknowns (Newton indices) in chain order; group `g`'s are `kept[ks[g]..ks[g + 1]]`.
    pub(super) kept: Vec<usize>,
    pub(super) ks: Vec<usize>,
    /// Eliminated unknowns; group `g`'s are `elim[es[g]..es[g + 1]]`.
    pub(super) elim: Vec<usize>,
    pub(super) es: Vec<usize>,
    /// Per group `g`: offsets in `a` of its block to the left (group `g - 1`'s columns), its
    /// diagonal block and its block to the right (group `g + 1`'s columns), and its size; the
    /// blocks column-major over kept unknowns. Assembled values, then the factors: `D` by
    /// the LU of its Schur update `D'`, the right blocks by `D'^-1 Up`; the left blocks stay.
    pub(super) gi: Vec<GroupInfo>,
    pub(super) a: Vec<f64>,
    /// Fold blocks: kept rows of group `g` x eliminated, then determined columns of group
    /// `g - 1 + p` at `f_off[3 g + p]` (`NONE`: no entries), column-major; the eliminated
    /// columns scaled by their rows' diagonals once factorised.
    pub(super) f_off: Vec<usize>,
    pub(super) f: Vec<f64>,
    /// Eliminated rows: diagonal, and their kept entries sorted by row
    /// (`c_start[e]..c_start[e + 1]`, chain-local kept column).
    pub(super) e_diag: Vec<f64>,
    pub(super) c_start: Vec<usize>,
    pub(super) c_col: Vec<u32>,
    pub(super) c_val: Vec<f64>,
    /// Kept chain rows x border columns: `(column of W, border column)` and values.
    pub(super) col_idx: Vec<(u32, u32)>,
    pub(super) col_val: Vec<f64>,
    /// Border rows x kept chain columns: `(border row, local column)` and values (after the
    /// fold of the eliminated columns below).
    pub(super) row_idx: Vec<(u32, u32)>,
    pub(super) row_val: Vec<f64>,
    /// Border rows x eliminated chain columns: `(border row, eliminated index)`, values, and
    /// how they fold into `row_val`: `(rowe entry, c entry, row entry)`.
    pub(super) rowe_idx: Vec<(u32, u32)>,
    pub(super) rowe_val: Vec<f64>,
    pub(super) rowe_fold: Vec<(u32, u32, u32)>,
    /// The indices of `col_idx`, `row_idx` and `rowe_idx` by their keys (their keys as
    /// first declared: `col_idx` then names W's columns).
    pub(super) col_map: HashMap<(u32, u32), u32>,
    pub(super) row_map: HashMap<(u32, u32), u32>,
    pub(super) rowe_map: HashMap<(u32, u32), u32>,
    /// Kept chain rows that couple to border columns, and `W = A_cc^-1 E` with `E` their unit
    /// columns (column-major, one chain-length column each; `A_cb = E R`).
    pub(super) w_rows: Vec<usize>,
    pub(super) w: Vec<f64>,
    /// This chain's part of the border system: `A_bc W` (dense, border x border, column-major)
    /// when factorising, `A_bc y` when solving.
    pub(super) schur: Vec<f64>,
    pub(super) tmp: Vec<f64>,
    /// Row pivots of the diagonal blocks' LUs, per kept unknown.
    pub(super) piv: Vec<u32>,
    /// Determined unknowns (columns) and their rows; group `g`'s are `ds[g]..ds[g + 1]`.
    pub(super) det: Vec<usize>,
    pub(super) det_rows: Vec<usize>,
    pub(super) ds: Vec<usize>,
    /// Per group, its determined rows on its determined columns (column-major at
    /// `dd_off[g]`), then their LU; its pivots.
    pub(super) dd_off: Vec<usize>,
    pub(super) dd: Vec<f64>,
    pub(super) dpiv: Vec<u32>,
    /// Eliminated rows' entries on determined columns, sorted by row (`cd_start[e]..`).
    pub(super) cd_start: Vec<usize>,
    pub(super) cd_col: Vec<u32>,
    pub(super) cd_val: Vec<f64>,
    /// Border rows x determined columns: `(border row, determined index)` and values.
    pub(super) rowd_idx: Vec<(u32, u32)>,
    pub(super) rowd_val: Vec<f64>,
    pub(super) rowd_map: HashMap<(u32, u32), u32>,
    /// Last unknowns (columns) and their rows; group `g`'s are `ls[g]..ls[g + 1]`.
    pub(super) last: Vec<usize>,
    pub(super) last_rows: Vec<usize>,
    pub(super) ls: Vec<usize>,
    /// Each last row's entries on its window (the kept, then the eliminated, then the
    /// determined unknowns of groups `g - 1 ..= g + 1`, each in chain order) at `lr_off[l]`,
    /// and on its own column.
    pub(super) lr_off: Vec<usize>,
    pub(super) lr: Vec<f64>,
    pub(super) l_diag: Vec<f64>,
    /// `a`, `f` and `w` hold their factors rounded to single precision, in place (the first
    /// half of each list's storage, [`single_view`]), and the solves apply those.
    pub(super) single: bool,
}

/// A solve's vectors of one chain: its right-hand sides, by kind, becoming its unknowns. Kept
/// apart from the chain's factors, which a solve only reads: a leader's factors serve its
/// followers while the leader's own solve runs beside theirs ([`super::Like`]).
#[derive(Default)]
pub(super) struct ChainVectors {
    /// The kept, eliminated and determined unknowns, and the last rows' right-hand sides,
    /// then unknowns.
    pub(super) y: Vec<f64>,
    pub(super) be: Vec<f64>,
    pub(super) xd: Vec<f64>,
    pub(super) xl: Vec<f64>,
    /// The border unknowns on `W`'s columns (`R x_b`).
    pub(super) t: Vec<f64>,
    /// The chain's part of the border's right-hand side (`A_bc y`).
    pub(super) contrib: Vec<f64>,
}

impl Chain {
    pub(super) fn groups(&self) -> usize {
        self.ks.len() - 1
    }

    /// Unknowns of group `g` of all kinds but last.
    pub(super) fn full(&self, g: usize) -> usize {
        (self.ks[g + 1] - self.ks[g])
            + (self.es[g + 1] - self.es[g])
            + (self.ds[g + 1] - self.ds[g])
    }

    /// Groups of the window of a last row of group `g`.
    pub(super) fn window(&self, g: usize) -> std::ops::Range<usize> {
        g.saturating_sub(1)..(g + 2).min(self.groups())
    }

    /// Where the unknowns of kind `kind` of group `gc` start in the window of a last row of
    /// group `gr`.
    #[inline(always)]
    pub(super) fn window_offset(&self, gr: usize, gc: usize, kind: Kind) -> usize {
        let std::ops::Range { start: h0, end: h1 } = self.window(gr);
        match kind {
            Kind::Kept => self.ks[gc] - self.ks[h0],
            Kind::Elim => (self.ks[h1] - self.ks[h0]) + (self.es[gc] - self.es[h0]),
            _ => {
                (self.ks[h1] - self.ks[h0])
                    + (self.es[h1] - self.es[h0])
                    + (self.ds[gc] - self.ds[h0])
            }
        }
    }

    /// Kept unknowns of group `g`.
    pub(super) fn size(&self, g: usize) -> usize {
        self.ks[g + 1] - self.ks[g]
    }

    /// Block of kept rows of group `gr` on the kept columns of group `gr - 1 + p`.
    fn block_off(&self, gr: usize, p: usize) -> usize {
        self.gi[gr].off[p]
    }

    /// Condense the eliminated unknowns, block-tridiagonal factorisation, then `W` and this
    /// chain's Schur contribution; with `single`, then [`Self::try_single`]. `Ok(false)`: the
    /// rounded factors failed their check. A chain that follows `leader` turned by `turn`
    /// ([`super::Like`]) factorises only its own light parts and takes `W` from the leader's
    /// factors: `W = T A_l^-1 T^T E`, its Schur contribution its own border rows times that.
    pub(super) fn factor(
        &mut self,
        nb: usize,
        single: bool,
        leader: Option<(&Chain, &Turn)>,
    ) -> Result<bool, String> {
        self.single = false;
        let ng = self.groups();
        for (e, &d) in self.e_diag.iter().enumerate() {
            if d.partial_cmp(&0.0)
                .is_none_or(|o| o == std::cmp::Ordering::Equal)
            {
                return Err(format!(
                    "zero diagonal of eliminated unknown {}",
                    self.elim[e]
                ));
            }
        }
        for (l, &d) in self.l_diag.iter().enumerate() {
            if d.partial_cmp(&0.0)
                .is_none_or(|o| o == std::cmp::Ordering::Equal)
            {
                return Err(format!("zero diagonal of last unknown {}", self.last[l]));
            }
        }
        // The determined unknowns' blocks (their rows involve nothing else).
        for g in 0..ng {
            let (d0, nd) = (self.ds[g], self.ds[g + 1] - self.ds[g]);
            if nd == 0 {
                continue;
            }
            let off = self.dd_off[g];
            if let Err(k) = lu_factor(
                &mut self.dd[off..off + nd * nd],
                nd,
                &mut self.dpiv[d0..d0 + nd],
                0.0,
            ) {
                return Err(format!(
                    "zero pivot in the determined unknowns of group {g}, row {k}"
                ));
            }
        }
        // Kept rows: J_KK -= (J_KE / d) C, one fold block at a time (a follower's are its
        // leader's).
        for gr in (0..ng).filter(|_| leader.is_none()) {
            let kr = self.size(gr);
            for p in 0..3 {
                let off = self.f_off[3 * gr + p];
                if off == NONE {
                    continue;
                }
                let g = gr + p - 1;
                let base = self.block_off(gr, p);
                let k0 = self.ks[g];
                for (el, e) in (self.es[g]..self.es[g + 1]).enumerate() {
                    let col = &mut self.f[off + el * kr..off + (el + 1) * kr];
                    let inv = 1.0 / self.e_diag[e];
                    col.iter_mut().for_each(|v| *v *= inv);
                    for ci in self.c_start[e]..self.c_start[e + 1] {
                        let k = self.c_col[ci] as usize - k0;
                        let cv = self.c_val[ci];
                        let dst = &mut self.a[base + k * kr..base + (k + 1) * kr];
                        for (x, f) in dst.iter_mut().zip(col.iter()) {
                            *x -= f * cv;
                        }
                    }
                }
            }
        }
        // Border rows the same way.
        for &(ri, ci, rw) in &self.rowe_fold {
            let (ri, ci, rw) = (ri as usize, ci as usize, rw as usize);
            let u = self.rowe_idx[ri].1 as usize;
            self.row_val[rw] -= self.rowe_val[ri] / self.e_diag[u] * self.c_val[ci];
        }
        let mut col = std::mem::take(&mut self.tmp);
        for g in (0..ng).filter(|_| leader.is_none()) {
            let s = self.size(g);
            let d = self.gi[g].off[1];
            // The block row as assembled: `D_g`, `Lo_g`, `Up_g` lie together from `d` on.
            let row_end = self.gi.get(g + 1).map_or(self.a.len(), |next| next.off[1]);
            let row_max = max_abs(&self.a[d..row_end]);
            if g > 0 {
                // D_g -= Lo_g U_{g-1}, U_{g-1} = D'_{g-1}^-1 Up_{g-1} (s_{g-1} x s).
                let sp = self.size(g - 1);
                let (lo, x) = (self.gi[g].off[0], self.gi[g - 1].off[2]);
                col.clear();
                col.extend_from_slice(&self.a[d..d + s * s]);
                for j in 0..s {
                    let xj = &self.a[x + j * sp..x + (j + 1) * sp];
                    sub_matvec(&mut col[j * s..(j + 1) * s], &self.a[lo..lo + s * sp], xj);
                }
                let grown = max_abs(&col);
                if grown > GROWTH_MAX * row_max {
                    self.tmp = col;
                    return Err(format!(
                        "group {g}'s block grew to {:.1e} times its row (a chain of {ng} groups)",
                        grown / row_max
                    ));
                }
                self.a[d..d + s * s].copy_from_slice(&col);
            }
            let p0 = self.ks[g];
            let piv = &mut self.piv[p0..p0 + s];
            if let Err(k) = lu_factor(&mut self.a[d..d + s * s], s, piv, PIVOT_MIN * row_max) {
                self.tmp = col;
                return Err(format!(
                    "pivot below {PIVOT_MIN:e} of its row in group {g}, row {k} of the block (a \
                     chain of {ng} groups)"
                ));
            }
            if g + 1 < ng {
                let sn = self.size(g + 1);
                let (dd, rest) = self.a.split_at_mut(self.gi[g].off[2]);
                let dinv = &dd[d..d + s * s];
                lu_solve_columns(dinv, s, &self.piv[p0..p0 + s], &mut rest[..sn * s]);
            }
        }
        self.tmp = col;
        // W = A_cc^-1 E: one column per chain row that couples to the border (A_cb = E R,
        // E the unit columns of those rows), so fewer columns than coupled border columns.
        // With `single`, one more column of ones: the test solve of [`Self::try_single`] in
        // double precision, at the cost of its arithmetic only (the blocks are read once for
        // all the columns; each column gets the same operations as alone).
        let n = self.kept.len();
        let nw = self.w_rows.len();
        let cols = nw + usize::from(single);
        let mut w = std::mem::take(&mut self.w);
        w.clear();
        if w.capacity() < n * cols {
            w.reserve_exact(n * cols);
            super::advise_huge_pages(&w);
        }
        w.resize(n * cols, 0.0);
        // Each column is zero above its row's group: its forward sweep starts there.
        let mut g0 = Vec::with_capacity(cols);
        for (k, &r) in self.w_rows.iter().enumerate() {
            w[k * n + r] = 1.0;
            g0.push(self.ks.partition_point(|&p| p <= r) - 1);
        }
        if single {
            w[nw * n..].fill(1.0);
            g0.push(0);
        }
        if let Some((l, turn)) = leader {
            // The unit columns turned into the leader's frame (the rows coupled to the border
            // come in whole 3-vectors), solved with its factors, turned back.
            for (k, &row) in self.w_rows.iter().enumerate() {
                let (q, c) = (row / 3 * 3, row % 3);
                w[k * n + q..k * n + q + 3].copy_from_slice(&turn[c]);
            }
            l.solve_columns(&mut w, &g0);
            for col in w.chunks_exact_mut(n) {
                turn_vectors(col, turn, false, 3);
            }
        } else {
            self.solve_columns(&mut w, &g0);
        }
        // Schur contribution A_bc W R, via P = A_bc W (border x w_rows).
        let mut p = vec![0.0; nb * nw];
        for (&(br, lc), &v) in self.row_idx.iter().zip(&self.row_val) {
            for k in 0..nw {
                p[k * nb + br as usize] += v * w[k * n + lc as usize];
            }
        }
        self.schur.clear();
        self.schur.resize(nb * nb, 0.0);
        for (&(k, bc), &v) in self.col_idx.iter().zip(&self.col_val) {
            let k = k as usize;
            let (pk, sc) = (
                &p[k * nb..(k + 1) * nb],
                &mut self.schur[bc as usize * nb..],
            );
            for (s, pv) in sc[..nb].iter_mut().zip(pk) {
                *s += pv * v;
            }
        }
        self.w = w;
        Ok(!single || self.try_single(nw * n))
    }

    /// Test the factors rounded to single precision: this chain's block solve of a
    /// right-hand side of ones through them ([`ViaSingle`]) against the double one (`W`'s
    /// last column, from `exact_at` on) must agree to [`SINGLE_PRECISION_CHECK`]. The test
    /// covers the blocks; the fold blocks, `W` and the last rows enter a solve only through
    /// products, where
    /// rounding adds 6e-8 relative, so for them it is enough that they stay in single
    /// precision's range. The Schur complement on the border stays double. If the test
    /// passes, the factors are rounded in place ([`round_in_place`]); if not, they stay
    /// double. Depends only on the factors: a run rebuilt from a checkpoint decides as the
    /// original did.
    fn try_single(&mut self, exact_at: usize) -> bool {
        let mut rounded = vec![1.0; self.kept.len()];
        self.solve_from(via_single(&self.a), &mut rounded, 0);
        let (mut diff, mut norm) = (0.0, 0.0);
        for (r, e) in rounded.iter().zip(&self.w[exact_at..]) {
            diff += (r - e) * (r - e);
            norm += e * e;
        }
        self.w.truncate(exact_at);
        let in_range = |v: &[f64]| v.iter().all(|x| x.abs() <= f64::from(f32::MAX));
        // A NaN fails the comparisons: rejected.
        self.single = diff.sqrt() <= SINGLE_PRECISION_CHECK * f64::sqrt(norm)
            && in_range(&self.f)
            && in_range(&self.w)
            && in_range(&self.lr);
        if self.single {
            round_in_place(&mut self.a);
            round_in_place(&mut self.f);
            round_in_place(&mut self.w);
            round_in_place(&mut self.lr);
        }
        self.single
    }

    /// `y <- A_cc^-1 y` (condensed, kept unknowns in chain order) for a `y` that is zero
    /// before group `g0`, with the blocks `a` (`self.a`, or a view of it as rounded).
    fn solve_from<T: Factor>(&self, a: &[T], y: &mut [f64], g0: usize) {
        let ng = self.groups();
        for g in g0..ng {
            let (p, s) = (self.ks[g], self.size(g));
            let (done, cur) = y.split_at_mut(p);
            let yg = &mut cur[..s];
            if g > g0 {
                let sp = self.size(g - 1);
                let lo = self.gi[g].off[0];
                sub_matvec(yg, &a[lo..lo + s * sp], &done[p - sp..]);
            }
            let d = self.gi[g].off[1];
            lu_solve(&a[d..d + s * s], s, &self.piv[p..p + s], yg);
        }
        for g in (0..ng.saturating_sub(1)).rev() {
            let (p, s, sn) = (self.ks[g], self.size(g), self.size(g + 1));
            let (head, tail) = y.split_at_mut(p + s);
            let x = self.gi[g].off[2];
            sub_matvec(&mut head[p..], &a[x..x + s * sn], &tail[..sn]);
        }
    }

    /// [`Self::solve_from`] for every column of `w` (each `kept.len()` long; column `k` zero
    /// before group `g0[k]`), group by group: each block is read once for all the columns
    /// instead of once a column (the columns of W are a dozen full-length solves), and each
    /// column gets the same operations as alone.
    fn solve_columns(&self, w: &mut [f64], g0: &[usize]) {
        let (n, ng) = (self.kept.len(), self.groups());
        if n == 0 {
            return;
        }
        for g in g0.iter().copied().min().unwrap_or(ng)..ng {
            let (p, s, d) = (self.ks[g], self.size(g), self.gi[g].off[1]);
            let (dg, piv) = (&self.a[d..d + s * s], &self.piv[p..p + s]);
            for (col, &g0) in w.chunks_exact_mut(n).zip(g0) {
                if g < g0 {
                    continue;
                }
                let (done, cur) = col.split_at_mut(p);
                let yg = &mut cur[..s];
                if g > g0 {
                    let sp = self.size(g - 1);
                    let lo = self.gi[g].off[0];
                    sub_matvec(yg, &self.a[lo..lo + s * sp], &done[p - sp..]);
                }
                lu_solve(dg, s, piv, yg);
            }
        }
        for g in (0..ng.saturating_sub(1)).rev() {
            let (p, s, sn) = (self.ks[g], self.size(g), self.size(g + 1));
            let x = self.gi[g].off[2];
            for col in w.chunks_exact_mut(n) {
                let (head, tail) = col.split_at_mut(p + s);
                sub_matvec(&mut head[p..], &self.a[x..x + s * sn], &tail[..sn]);
            }
        }
    }

    /// The factors' size in double precision (bytes): what a solve streams through.
    pub(super) fn factor_bytes(&self) -> usize {
        8 * (self.a.len() + self.f.len() + self.kept.len() * self.w_rows.len() + self.lr.len())
    }

    /// First half of a solve: fold the eliminated rows' right-hand sides into the kept rows,
    /// `y = A_cc^-1 r_c` and `contrib = A_bc y` (with the border rows' fold). In phases that
    /// [`super::lanes::Batch::forward`] takes in turn, four chains at once.
    pub(super) fn forward(&self, v: &mut ChainVectors, rhs: &[f64], nb: usize) {
        self.gather(v, rhs);
        if self.single {
            self.fold(single_view(&self.f), v);
        } else {
            self.fold(&self.f, v);
        }
        self.border_terms_of_folded(v, nb);
        if self.single {
            self.solve_from(single_view(&self.a), &mut v.y, 0);
        } else {
            self.solve_from(&self.a, &mut v.y, 0);
        }
        self.border_terms_of_kept(v);
    }

    /// `y -= F (be, xd)`: each group's kept right-hand sides less its fold blocks `f` (this
    /// chain's, or a leader's of the same shape) times the eliminated and determined
    /// right-hand sides of its neighbours.
    fn fold<T: Factor>(&self, f: &[T], v: &mut ChainVectors) {
        for gr in 0..self.groups() {
            let (k0, kr) = (self.ks[gr], self.size(gr));
            for p in 0..3 {
                let off = self.f_off[3 * gr + p];
                if off == NONE {
                    continue;
                }
                let g = gr + p - 1;
                // The block's eliminated columns, then its determined ones (each column
                // applied in turn either way).
                let be = &v.be[self.es[g]..self.es[g + 1]];
                let xd = &v.xd[self.ds[g]..self.ds[g + 1]];
                let (mid, end) = (off + kr * be.len(), off + kr * (be.len() + xd.len()));
                let yk = &mut v.y[k0..k0 + kr];
                sub_matvec(yk, &f[off..mid], be);
                if !xd.is_empty() {
                    sub_matvec(yk, &f[mid..end], xd);
                }
            }
        }
    }

    /// A solve's right-hand sides into the chain's vectors, by kind; the determined unknowns
    /// from their rows, group by group, and the eliminated rows' right-hand sides less their
    /// determined terms.
    pub(super) fn gather(&self, v: &mut ChainVectors, rhs: &[f64]) {
        v.y.clear();
        v.y.extend(self.kept.iter().map(|&i| rhs[i]));
        v.be.clear();
        v.be.extend(self.elim.iter().map(|&i| rhs[i]));
        v.xd.clear();
        v.xd.extend(self.det_rows.iter().map(|&i| rhs[i]));
        v.xl.clear();
        v.xl.extend(self.last_rows.iter().map(|&i| rhs[i]));
        if !self.det.is_empty() {
            for g in 0..self.groups() {
                let (d0, nd) = (self.ds[g], self.ds[g + 1] - self.ds[g]);
                if nd > 0 {
                    let off = self.dd_off[g];
                    let xd = &mut v.xd[d0..d0 + nd];
                    lu_solve(
                        &self.dd[off..off + nd * nd],
                        nd,
                        &self.dpiv[d0..d0 + nd],
                        xd,
                    );
                }
                let be = &mut v.be[self.es[g]..self.es[g + 1]];
                for (e, b) in (self.es[g]..).zip(be.iter_mut()) {
                    for ci in self.cd_start[e]..self.cd_start[e + 1] {
                        *b -= self.cd_val[ci] * v.xd[self.cd_col[ci] as usize];
                    }
                }
            }
        }
    }

    /// The border rows' terms on the eliminated and determined unknowns, into a cleared
    /// `contrib`.
    pub(super) fn border_terms_of_folded(&self, v: &mut ChainVectors, nb: usize) {
        v.contrib.clear();
        v.contrib.resize(nb, 0.0);
        for (&(br, u), &r) in self.rowe_idx.iter().zip(&self.rowe_val) {
            let u = u as usize;
            v.contrib[br as usize] += r * (v.be[u] / self.e_diag[u]);
        }
        for (&(br, d), &r) in self.rowd_idx.iter().zip(&self.rowd_val) {
            v.contrib[br as usize] += r * v.xd[d as usize];
        }
    }

    /// The border rows' terms on the kept unknowns `y`, added to `contrib`.
    pub(super) fn border_terms_of_kept(&self, v: &mut ChainVectors) {
        for (&(br, lc), &r) in self.row_idx.iter().zip(&self.row_val) {
            v.contrib[br as usize] += r * v.y[lc as usize];
        }
    }

    /// Write the chain's unknowns of the last solve, `v`, into `out` at their places.
    ///
    /// # Safety
    /// No other thread may touch the entries of this chain's unknowns meanwhile.
    pub(super) unsafe fn put_solution(&self, v: &ChainVectors, out: &Disjoint) {
        let put = |i: usize, x: f64| {
            assert!(i < out.1);
            // SAFETY: in bounds (asserted); the caller keeps the entry to this thread.
            unsafe { *out.0.add(i) = x };
        };
        for (&i, &y) in self.kept.iter().zip(&v.y) {
            put(i, y);
        }
        for (&i, &x) in self.elim.iter().zip(&v.be) {
            put(i, x);
        }
        for (&i, &x) in self.det.iter().zip(&v.xd) {
            put(i, x);
        }
        for (&i, &x) in self.last.iter().zip(&v.xl) {
            put(i, x);
        }
    }

    /// Second half: `y -= W R x_b`, then the eliminated unknowns from their rows, then the
    /// last unknowns.
    pub(super) fn backward(&self, v: &mut ChainVectors, xb: &[f64]) {
        self.border_columns(v, xb);
        if self.single {
            sub_columns(&mut v.y, single_view(&self.w), &v.t);
        } else {
            sub_columns(&mut v.y, &self.w, &v.t);
        }
        self.eliminate(v);
        for g in 0..self.groups() {
            self.last_rows(v, g);
        }
    }

    /// `t = R x_b`: the border unknowns on the chain's columns of W.
    pub(super) fn border_columns(&self, v: &mut ChainVectors, xb: &[f64]) {
        v.t.clear();
        v.t.resize(self.w_rows.len(), 0.0);
        for (&(k, bc), &r) in self.col_idx.iter().zip(&self.col_val) {
            v.t[k as usize] += r * xb[bc as usize];
        }
    }

    /// The eliminated unknowns of `v` from these rows, once its `y` is solved: this chain's
    /// own, or those of a leader whose follower's vectors `v` are (turned into its frame).
    pub(super) fn eliminate(&self, v: &mut ChainVectors) {
        for e in 0..self.elim.len() {
            let mut x = v.be[e];
            for ci in self.c_start[e]..self.c_start[e + 1] {
                x -= self.c_val[ci] * v.y[self.c_col[ci] as usize];
            }
            v.be[e] = x / self.e_diag[e];
        }
    }

    /// Group `g`'s last unknowns: each its row's dot product with the kept, eliminated and
    /// determined unknowns of its window (three slices of the chain's lists).
    fn last_rows(&self, v: &mut ChainVectors, g: usize) {
        let std::ops::Range { start: h0, end: h1 } = self.window(g);
        let xk = &v.y[self.ks[h0]..self.ks[h1]];
        let xe = &v.be[self.es[h0]..self.es[h1]];
        let xd = &v.xd[self.ds[h0]..self.ds[h1]];
        let width = xk.len() + xe.len() + xd.len();
        for l in self.ls[g]..self.ls[g + 1] {
            let off = self.lr_off[l];
            let dot = if self.single {
                row_dot(&single_view(&self.lr)[off..off + width], (xk, xe, xd))
            } else {
                row_dot(&self.lr[off..off + width], (xk, xe, xd))
            };
            v.xl[l] = (v.xl[l] - dot) / self.l_diag[l];
        }
    }
}

/// A rotation, row-major ([`super::Like::turn`]).
pub(super) type Turn = [[f64; 3]; 3];

/// The first three of every `stride` entries of `v` turned by `r` (by its transpose with
/// `transpose`).
pub(super) fn turn_vectors(v: &mut [f64], r: &Turn, transpose: bool, stride: usize) {
    for t in v.chunks_exact_mut(stride) {
        let x = [t[0], t[1], t[2]];
        for (i, ti) in t[..3].iter_mut().enumerate() {
            *ti = if transpose {
                r[0][i] * x[0] + r[1][i] * x[1] + r[2][i] * x[2]
            } else {
                r[i][0] * x[0] + r[i][1] * x[1] + r[i][2] * x[2]
            };
        }
    }
}
