//! LU of a Newton matrix that follows its structure ([`super::Coupling`]): chains of groups of
//! unknowns, each group coupled only to its neighbours in the chain and to a small shared
//! border. Each chain is factorised as a block-tridiagonal matrix (dense LU with partial
//! pivoting inside a group, none across groups), its unknowns are eliminated into a dense
//! Schur complement on the border, and a solve back-substitutes chain by chain. Work and
//! memory are linear in the chain lengths; the chains are independent, so they are factorised
//! and solved in parallel (rayon), summing their border contributions in chain order so that
//! the result is the same for any thread count.
//!
//! The group blocks are 10-30 unknowns wide: a plain in-place LU on them needs no workspace
//! and no dispatch per block, which faer's dense LU (built for large matrices) does.

use super::linear::LinearError;
use rayon::prelude::*;

/// Chains at least this many unknowns long in total are processed in parallel; below it the
/// thread hand-off costs more than the work (the paper's four short tethers).
const PARALLEL_UNKNOWNS: usize = 4096;

/// The unknowns of the Newton matrix, as the solver sees them: `border` and, per chain, its
/// groups in chain order (indices into the Newton vector).
#[derive(Debug, Clone, Default)]
pub struct Blocks {
    pub border: Vec<usize>,
    pub chains: Vec<Vec<Vec<usize>>>,
}

/// Where one triplet of the matrix goes.
#[derive(Debug, Clone, Copy)]
enum Slot {
    /// Chain `c`, entry `off` of its block storage.
    Block(u32, usize),
    /// Chain `c`, its `i`-th chain-row/border-column entry.
    Col(u32, u32),
    /// Chain `c`, its `i`-th border-row/chain-column entry.
    Row(u32, u32),
    /// Border-border entry (column-major in the Schur matrix).
    Border(usize),
}

struct Chain {
    /// Newton indices in chain order.
    unknowns: Vec<usize>,
    /// Group `g` is `unknowns[start[g]..start[g + 1]]`.
    start: Vec<usize>,
    /// Offsets in `a` of group `g`'s diagonal block, its block to the left (group `g - 1`'s
    /// columns) and to the right (group `g + 1`'s columns); all column-major.
    d_off: Vec<usize>,
    lo_off: Vec<usize>,
    up_off: Vec<usize>,
    /// Block storage: assembled values, overwritten by the factors (`D` by its LU, the right
    /// blocks by `D^-1 Up`; the left blocks stay).
    a: Vec<f64>,
    piv: Vec<u32>,
    /// Chain rows x border columns: `(column of W, border column)` and values.
    col_idx: Vec<(u32, u32)>,
    col_val: Vec<f64>,
    /// Border rows x chain columns: `(border row, local column)` and values.
    row_idx: Vec<(u32, u32)>,
    row_val: Vec<f64>,
    /// Chain rows that couple to border columns, and `W = A_cc^-1 E` with `E` their unit
    /// columns (column-major, one chain-length column each; `A_cb = E R`).
    w_rows: Vec<usize>,
    w: Vec<f64>,
    t: Vec<f64>,
    /// This chain's part of the border system: `A_bc W` (dense, border x border, column-major)
    /// when factorising, `A_bc y` when solving.
    schur: Vec<f64>,
    y: Vec<f64>,
    contrib: Vec<f64>,
}

pub struct StructuredLu {
    n: usize,
    nb: usize,
    border: Vec<usize>,
    chains: Vec<Chain>,
    slots: Vec<Slot>,
    /// Border-border values, then the Schur complement's LU.
    s0: Vec<f64>,
    s: Vec<f64>,
    s_piv: Vec<u32>,
    xb: Vec<f64>,
    parallel: bool,
    factored: bool,
    pub factorizations: u64,
}

/// `LU = P A` in place (column-major `n x n`), partial pivoting. `Err(k)`: zero pivot at `k`.
fn lu_factor(a: &mut [f64], n: usize, piv: &mut [u32]) -> Result<(), usize> {
    for k in 0..n {
        let col = &a[k * n..(k + 1) * n];
        let mut p = k;
        let mut best = col[k].abs();
        for (i, v) in col.iter().enumerate().skip(k + 1) {
            if v.abs() > best {
                best = v.abs();
                p = i;
            }
        }
        // `!(best > 0)` also catches NaN.
        if best.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Err(k);
        }
        piv[k] = p as u32;
        if p != k {
            for j in 0..n {
                a.swap(j * n + k, j * n + p);
            }
        }
        let inv = 1.0 / a[k * n + k];
        for v in &mut a[k * n + k + 1..(k + 1) * n] {
            *v *= inv;
        }
        let (left, right) = a.split_at_mut((k + 1) * n);
        let lk = &left[k * n + k + 1..(k + 1) * n];
        for j in k + 1..n {
            let cj = &mut right[(j - k - 1) * n..(j - k) * n];
            let f = cj[k];
            if f != 0.0 {
                for (x, l) in cj[k + 1..].iter_mut().zip(lk) {
                    *x -= l * f;
                }
            }
        }
    }
    Ok(())
}

/// `x <- A^-1 x` with the factors of [`lu_factor`].
fn lu_solve(a: &[f64], n: usize, piv: &[u32], x: &mut [f64]) {
    for k in 0..n {
        x.swap(k, piv[k] as usize);
    }
    for k in 0..n {
        let f = x[k];
        if f != 0.0 {
            for (xi, l) in x[k + 1..n].iter_mut().zip(&a[k * n + k + 1..(k + 1) * n]) {
                *xi -= l * f;
            }
        }
    }
    for k in (0..n).rev() {
        x[k] /= a[k * n + k];
        let f = x[k];
        if f != 0.0 {
            for (xi, u) in x[..k].iter_mut().zip(&a[k * n..k * n + k]) {
                *xi -= u * f;
            }
        }
    }
}

/// `y <- y - A x`, `A` column-major `rows x x.len()`.
fn sub_matvec(y: &mut [f64], a: &[f64], x: &[f64]) {
    let r = y.len();
    for (j, &f) in x.iter().enumerate() {
        if f != 0.0 {
            for (yi, aij) in y.iter_mut().zip(&a[j * r..(j + 1) * r]) {
                *yi -= aij * f;
            }
        }
    }
}

impl Chain {
    fn groups(&self) -> usize {
        self.start.len() - 1
    }

    fn size(&self, g: usize) -> usize {
        self.start[g + 1] - self.start[g]
    }

    /// Block-tridiagonal LU, then `W` and this chain's Schur contribution.
    fn factor(&mut self, nb: usize) -> Result<(), String> {
        let ng = self.groups();
        let mut tmp = Vec::new();
        for g in 0..ng {
            let s = self.size(g);
            if g > 0 {
                // D_g -= Lo_g X_{g-1}, X_{g-1} = D'_{g-1}^-1 Up_{g-1} (s_{g-1} x s).
                let sp = self.size(g - 1);
                let (lo, x, d) = (self.lo_off[g], self.up_off[g - 1], self.d_off[g]);
                tmp.clear();
                tmp.extend_from_slice(&self.a[d..d + s * s]);
                for j in 0..s {
                    let xj = &self.a[x + j * sp..x + (j + 1) * sp];
                    sub_matvec(&mut tmp[j * s..(j + 1) * s], &self.a[lo..lo + s * sp], xj);
                }
                self.a[d..d + s * s].copy_from_slice(&tmp);
            }
            let (d, p) = (self.d_off[g], self.start[g]);
            lu_factor(&mut self.a[d..d + s * s], s, &mut self.piv[p..p + s]).map_err(|k| {
                format!("zero pivot in group {g}, row {k} of the block (a chain of {ng} groups)")
            })?;
            if g + 1 < ng {
                let sn = self.size(g + 1);
                let (dd, rest) = self.a.split_at_mut(self.up_off[g]);
                let dm = &dd[d..d + s * s];
                for j in 0..sn {
                    lu_solve(dm, s, &self.piv[p..p + s], &mut rest[j * s..(j + 1) * s]);
                }
            }
        }
        // W = A_cc^-1 E: one column per chain row that couples to the border (A_cb = E R,
        // E the unit columns of those rows), so fewer columns than coupled border columns.
        let n = self.unknowns.len();
        let mut w = std::mem::take(&mut self.w);
        w.clear();
        w.resize(n * self.w_rows.len(), 0.0);
        for (k, &r) in self.w_rows.iter().enumerate() {
            let col = &mut w[k * n..(k + 1) * n];
            col[r] = 1.0;
            // Zero above the row's group: the forward sweep starts there.
            let g0 = self.start.partition_point(|&p| p <= r) - 1;
            self.solve_from(col, g0);
        }
        // Schur contribution A_bc W R, via P = A_bc W (border x w_rows).
        let nw = self.w_rows.len();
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
        Ok(())
    }

    /// `y <- A_cc^-1 y` in chain order.
    fn solve_in_place(&self, y: &mut [f64]) {
        self.solve_from(y, 0);
    }

    /// The same for a `y` that is zero before group `g0`.
    fn solve_from(&self, y: &mut [f64], g0: usize) {
        let ng = self.groups();
        for g in g0..ng {
            let (p, s) = (self.start[g], self.size(g));
            let (done, cur) = y.split_at_mut(p);
            let yg = &mut cur[..s];
            if g > g0 {
                let sp = self.size(g - 1);
                let lo = self.lo_off[g];
                sub_matvec(yg, &self.a[lo..lo + s * sp], &done[p - sp..]);
            }
            let d = self.d_off[g];
            lu_solve(&self.a[d..d + s * s], s, &self.piv[p..p + s], yg);
        }
        for g in (0..ng.saturating_sub(1)).rev() {
            let (p, s, sn) = (self.start[g], self.size(g), self.size(g + 1));
            let (head, tail) = y.split_at_mut(p + s);
            let x = self.up_off[g];
            sub_matvec(&mut head[p..], &self.a[x..x + s * sn], &tail[..sn]);
        }
    }

    /// First half of a solve: `y = A_cc^-1 r_c` and `contrib = A_bc y`.
    fn forward(&mut self, rhs: &[f64], nb: usize) {
        let mut y = std::mem::take(&mut self.y);
        y.clear();
        y.extend(self.unknowns.iter().map(|&i| rhs[i]));
        self.solve_in_place(&mut y);
        self.contrib.clear();
        self.contrib.resize(nb, 0.0);
        for (&(br, lc), &v) in self.row_idx.iter().zip(&self.row_val) {
            self.contrib[br as usize] += v * y[lc as usize];
        }
        self.y = y;
    }

    /// Second half: `y -= W R x_b`.
    fn backward(&mut self, xb: &[f64]) {
        let n = self.unknowns.len();
        self.t.clear();
        self.t.resize(self.w_rows.len(), 0.0);
        for (&(k, bc), &v) in self.col_idx.iter().zip(&self.col_val) {
            self.t[k as usize] += v * xb[bc as usize];
        }
        for (k, &f) in self.t.iter().enumerate() {
            if f != 0.0 {
                for (yi, wi) in self.y.iter_mut().zip(&self.w[k * n..(k + 1) * n]) {
                    *yi -= wi * f;
                }
            }
        }
    }
}

impl StructuredLu {
    /// Check that the pattern (triplet coordinates) follows `blocks` and lay out the storage.
    pub fn analyze(
        n: usize,
        rows: &[usize],
        cols: &[usize],
        blocks: Blocks,
    ) -> Result<Self, LinearError> {
        const NONE: u32 = u32::MAX;
        // Owner of each unknown: chain (NONE: border), group and position in the chain.
        let mut chain_of = vec![NONE; n];
        let mut group_of = vec![0u32; n];
        let mut pos_of = vec![0u32; n];
        let mut seen = vec![false; n];
        let mut claim = |i: usize| -> Result<(), LinearError> {
            if i >= n || std::mem::replace(&mut seen[i], true) {
                return Err(LinearError::Symbolic(format!(
                    "unknown {i} is declared twice or lies outside the matrix ({n})"
                )));
            }
            Ok(())
        };
        for (k, &i) in blocks.border.iter().enumerate() {
            claim(i)?;
            pos_of[i] = k as u32;
        }
        let nb = blocks.border.len();
        let mut chains = Vec::with_capacity(blocks.chains.len());
        for (c, groups) in blocks.chains.into_iter().enumerate() {
            let mut unknowns = Vec::new();
            let mut start = vec![0];
            for (g, grp) in groups.iter().enumerate() {
                for &i in grp {
                    claim(i)?;
                    chain_of[i] = c as u32;
                    group_of[i] = g as u32;
                    pos_of[i] = unknowns.len() as u32;
                    unknowns.push(i);
                }
                start.push(unknowns.len());
            }
            let ng = groups.len();
            let size = |g: usize| start[g + 1] - start[g];
            let (mut d_off, mut lo_off, mut up_off) = (vec![0; ng], vec![0; ng], vec![0; ng]);
            let mut len = 0;
            for g in 0..ng {
                let s = size(g);
                d_off[g] = len;
                len += s * s;
                if g > 0 {
                    lo_off[g] = len;
                    len += s * size(g - 1);
                }
                if g + 1 < ng {
                    up_off[g] = len;
                    len += s * size(g + 1);
                }
            }
            chains.push(Chain {
                piv: vec![0; unknowns.len()],
                unknowns,
                start,
                d_off,
                lo_off,
                up_off,
                a: vec![0.0; len],
                col_idx: Vec::new(),
                col_val: Vec::new(),
                row_idx: Vec::new(),
                row_val: Vec::new(),
                w_rows: Vec::new(),
                w: Vec::new(),
                t: Vec::new(),
                schur: Vec::new(),
                y: Vec::new(),
                contrib: Vec::new(),
            });
        }
        if let Some(i) = seen.iter().position(|s| !s) {
            return Err(LinearError::Symbolic(format!(
                "unknown {i} belongs to no block and not to the border"
            )));
        }
        let mut slots = Vec::with_capacity(rows.len());
        for (&r, &c) in rows.iter().zip(cols) {
            let (cr, cc) = (chain_of[r], chain_of[c]);
            let slot = match (cr == NONE, cc == NONE) {
                (true, true) => Slot::Border(pos_of[c] as usize * nb + pos_of[r] as usize),
                (false, true) => {
                    let ch = &mut chains[cr as usize];
                    ch.col_idx.push((pos_of[r], pos_of[c]));
                    Slot::Col(cr, (ch.col_idx.len() - 1) as u32)
                }
                (true, false) => {
                    let ch = &mut chains[cc as usize];
                    ch.row_idx.push((pos_of[r], pos_of[c]));
                    Slot::Row(cc, (ch.row_idx.len() - 1) as u32)
                }
                (false, false) => {
                    let (gr, gc) = (group_of[r] as usize, group_of[c] as usize);
                    if cr != cc || gr.abs_diff(gc) > 1 {
                        return Err(LinearError::Symbolic(format!(
                            "entry ({r}, {c}) couples chain {cr} group {gr} to chain {cc} \
                             group {gc}: outside the declared structure"
                        )));
                    }
                    let ch = &chains[cr as usize];
                    let s = ch.size(gr);
                    let (i, j) = (
                        pos_of[r] as usize - ch.start[gr],
                        pos_of[c] as usize - ch.start[gc],
                    );
                    let base = if gc == gr {
                        ch.d_off[gr]
                    } else if gc + 1 == gr {
                        ch.lo_off[gr]
                    } else {
                        ch.up_off[gr]
                    };
                    Slot::Block(cr, base + j * s + i)
                }
            };
            slots.push(slot);
        }
        let mut total = 0;
        for ch in &mut chains {
            ch.col_val = vec![0.0; ch.col_idx.len()];
            ch.row_val = vec![0.0; ch.row_idx.len()];
            let mut wr: Vec<usize> = ch.col_idx.iter().map(|&(r, _)| r as usize).collect();
            wr.sort_unstable();
            wr.dedup();
            // From here on an entry names its column of W instead of its row.
            for e in &mut ch.col_idx {
                e.0 = wr.binary_search(&(e.0 as usize)).unwrap_or(0) as u32;
            }
            ch.w_rows = wr;
            total += ch.unknowns.len();
        }
        Ok(Self {
            n,
            nb,
            border: blocks.border,
            chains,
            slots,
            s0: vec![0.0; nb * nb],
            s: vec![0.0; nb * nb],
            s_piv: vec![0; nb],
            xb: vec![0.0; nb],
            parallel: total >= PARALLEL_UNKNOWNS,
            factored: false,
            factorizations: 0,
        })
    }

    pub fn size(&self) -> usize {
        self.n
    }

    pub fn is_factored(&self) -> bool {
        self.factored
    }

    pub fn invalidate(&mut self) {
        self.factored = false;
    }

    /// Numeric factorisation of the matrix whose triplet values (in the analysed order) are `vals`.
    pub fn factor(&mut self, vals: &[f64]) -> Result<(), LinearError> {
        self.factored = false;
        if let Some(bad) = vals.iter().position(|v| !v.is_finite()) {
            return Err(LinearError::Numeric(format!(
                "non-finite entry at triplet {bad}"
            )));
        }
        self.s0.fill(0.0);
        for ch in &mut self.chains {
            ch.a.fill(0.0);
        }
        for (slot, &v) in self.slots.iter().zip(vals) {
            match *slot {
                Slot::Block(c, off) => self.chains[c as usize].a[off] += v,
                Slot::Col(c, i) => self.chains[c as usize].col_val[i as usize] = v,
                Slot::Row(c, i) => self.chains[c as usize].row_val[i as usize] = v,
                Slot::Border(off) => self.s0[off] += v,
            }
        }
        let nb = self.nb;
        let results: Vec<Result<(), String>> = if self.parallel {
            self.chains.par_iter_mut().map(|ch| ch.factor(nb)).collect()
        } else {
            self.chains.iter_mut().map(|ch| ch.factor(nb)).collect()
        };
        for (c, r) in results.into_iter().enumerate() {
            r.map_err(|e| LinearError::Numeric(format!("block {c}: {e}")))?;
        }
        self.s.copy_from_slice(&self.s0);
        for ch in &self.chains {
            for (s, c) in self.s.iter_mut().zip(&ch.schur) {
                *s -= c;
            }
        }
        lu_factor(&mut self.s, nb, &mut self.s_piv).map_err(|k| {
            LinearError::Numeric(format!(
                "zero pivot in row {k} of the border's Schur complement"
            ))
        })?;
        self.factored = true;
        self.factorizations += 1;
        Ok(())
    }

    /// Solve `A x = rhs` in place with the current factors.
    pub fn solve(&mut self, rhs: &mut [f64]) {
        debug_assert!(self.factored);
        let nb = self.nb;
        {
            let r: &[f64] = rhs;
            if self.parallel {
                self.chains.par_iter_mut().for_each(|ch| ch.forward(r, nb));
            } else {
                self.chains.iter_mut().for_each(|ch| ch.forward(r, nb));
            }
        }
        for (x, &i) in self.xb.iter_mut().zip(&self.border) {
            *x = rhs[i];
        }
        for ch in &self.chains {
            for (x, c) in self.xb.iter_mut().zip(&ch.contrib) {
                *x -= c;
            }
        }
        lu_solve(&self.s, nb, &self.s_piv, &mut self.xb);
        let xb: &[f64] = &self.xb;
        if self.parallel {
            self.chains.par_iter_mut().for_each(|ch| ch.backward(xb));
        } else {
            self.chains.iter_mut().for_each(|ch| ch.backward(xb));
        }
        for ch in &self.chains {
            for (&i, &y) in ch.unknowns.iter().zip(&ch.y) {
                rhs[i] = y;
            }
        }
        for (&i, &x) in self.border.iter().zip(&self.xb) {
            rhs[i] = x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pseudo-random matrix with the structure of `blocks` (diagonally weighted so that it
    /// is well conditioned, but with zero diagonal entries to need pivoting), as triplets.
    fn structured_matrix(blocks: &Blocks, n: usize) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let mut seed = 12345u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let (mut r, mut c, mut v) = (Vec::new(), Vec::new(), Vec::new());
        let mut push = |i: usize, j: usize, x: f64| {
            r.push(i);
            c.push(j);
            v.push(x);
        };
        for &i in &blocks.border {
            for &j in &blocks.border {
                push(i, j, rnd() + if i == j { 4.0 } else { 0.0 });
            }
        }
        for chain in &blocks.chains {
            for (g, grp) in chain.iter().enumerate() {
                for (a, &i) in grp.iter().enumerate() {
                    for (b, &j) in grp.iter().enumerate() {
                        // The first unknown of a group has a zero diagonal: pivoting needed.
                        let d = if a == b && a > 0 { 6.0 } else { 0.0 };
                        let x = if a == 0 && b == 0 { 0.0 } else { rnd() + d };
                        push(i, j, x);
                    }
                    for nbr in [g.wrapping_sub(1), g + 1] {
                        if let Some(o) = chain.get(nbr) {
                            for &j in o {
                                push(i, j, 0.5 * rnd());
                            }
                        }
                    }
                    if g == 0 || g + 1 == chain.len() {
                        for &j in &blocks.border {
                            push(i, j, 0.5 * rnd());
                            push(j, i, 0.5 * rnd());
                        }
                    }
                }
            }
        }
        // A duplicate: entries add.
        push(blocks.border[0], blocks.border[0], 1.0);
        let _ = n;
        (r, c, v)
    }

    #[test]
    fn solves_an_arrowhead_of_chains_like_a_dense_lu() {
        // Border of 3 unknowns, chains of 4 and 2 groups of sizes 3 and 2, numbered out of order.
        let blocks = Blocks {
            border: vec![20, 0, 7],
            chains: vec![
                vec![
                    vec![1, 2, 3],
                    vec![4, 5, 6],
                    vec![8, 9, 10],
                    vec![11, 12, 13],
                ],
                vec![vec![14, 15], vec![16, 17], vec![18, 19], vec![21, 22]],
            ],
        };
        let n = 23;
        let (rows, cols, vals) = structured_matrix(&blocks, n);
        let mut dense = vec![vec![0.0; n]; n];
        for k in 0..vals.len() {
            dense[rows[k]][cols[k]] += vals[k];
        }
        let mut lu = StructuredLu::analyze(n, &rows, &cols, blocks).unwrap();
        lu.factor(&vals).unwrap();
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
        let mut b: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| dense[i][j] * x[j]).sum())
            .collect();
        lu.solve(&mut b);
        for i in 0..n {
            assert!((b[i] - x[i]).abs() < 1e-12, "x[{i}] = {} vs {}", b[i], x[i]);
        }
    }

    #[test]
    fn rejects_entries_outside_the_declared_structure() {
        let blocks = Blocks {
            border: vec![0],
            chains: vec![vec![vec![1], vec![2], vec![3]]],
        };
        // Group 0 coupled to group 2.
        let err = StructuredLu::analyze(4, &[1, 0, 2, 3], &[3, 0, 2, 3], blocks).err();
        assert!(matches!(err, Some(LinearError::Symbolic(_))), "{err:?}");
    }
}
