//! Chains of the same shape solved side by side, one in each of [`LANES`] lanes: the tethers of
//! a sail share their mesh, so their chains share every index list, and a solve can walk four
//! of them at once, each block entry of the four in one vector. A chain's solve is a sequence
//! of small dependent steps (6 x 6 block substitutions, each waiting on the one before); four
//! independent ones in the lanes of one instruction keep the core busy while each waits.
//!
//! Only what the solve streams through is laid out in lanes, by a copy after each
//! factorisation ([`Batch::new`]): the blocks, the fold blocks, `W` and the last rows. The
//! light parts (the gathers, the determined unknowns, the border terms, the eliminated
//! unknowns, the scatter) stay each chain's own ([`Chain`]'s phases): in lanes as well, the
//! eliminated unknowns saved 1.5 % (BENCHMARKS.md), too little for the code.
//!
//! Chains that follow a leader ([`super::Like`]) go into lanes four of one leader at a time,
//! with no copy of factors at all: every lane applies the leader's ([`Followers`]).
//!
//! The kernels are [`super::block`]'s, written for any number of lanes (a lone chain is one):
//! every lane does exactly the operations of the chain's own solve, in the same order,
//! skipping what it skips, so the results are the same bits as solving the chains one by one.

use super::block::{
    LaneFactor, lu_solve_lanes, row_dot_lanes, shared, single_view, sub_columns_lanes,
    sub_matvec_lanes,
};
use super::chain::{Chain, ChainVectors, Turn, turn_vectors};
use std::borrow::Borrow;

/// Chains solved side by side (four doubles fill an AVX2 register).
pub(super) const LANES: usize = 4;

/// One value of each chain of a batch.
type Lane = [f64; LANES];

/// Chains whose factors exceed this are not put in lanes: the copy doubles their memory, and
/// a long chain's solve is bound by memory traffic, which lanes do not shorten. (The 100 x 32
/// sail's chains hold 63 KB each in single precision.)
const MAX_CHAIN_BYTES: usize = 256 * 1024;

/// The factors of [`LANES`] chains of the same shape, interleaved entry by entry.
struct Interleaved<T> {
    a: Vec<[T; LANES]>,
    f: Vec<[T; LANES]>,
    w: Vec<[T; LANES]>,
    lr: Vec<[T; LANES]>,
}

enum Factors {
    Double(Interleaved<f64>),
    Single(Interleaved<f32>),
}

/// [`LANES`] consecutive chains of the same shape, their factors in lanes, and a solve's
/// vectors in lanes.
pub(super) struct Batch {
    factors: Factors,
    piv: Vec<[u32; LANES]>,
    lanes: Vectors,
}

/// A solve's vectors in lanes: the kept, eliminated and determined unknowns, the border
/// unknowns on `W`'s columns, the last rows' dot products.
#[derive(Default)]
struct Vectors {
    y: Vec<Lane>,
    be: Vec<Lane>,
    xd: Vec<Lane>,
    t: Vec<Lane>,
    v: Vec<Lane>,
}

impl Vectors {
    /// The forward half in lanes of the chains of `shape` with the factors `f` (fold blocks)
    /// and `a` (blocks, pivots `piv`): [`fold`], then [`solve_from`].
    fn fold_and_solve<E: LaneFactor<LANES>>(
        &mut self,
        shape: &Chain,
        (f, a): (&[E], &[E]),
        piv: &[[u32; LANES]],
    ) {
        fold(shape, f, &mut self.y, &self.be, &self.xd);
        solve_from(shape, a, piv, &mut self.y);
    }

    /// The last unknowns of lane `l` into `xl` (holding their rows' right-hand sides), after
    /// [`Self::last_dots`], with the last rows' diagonal `l_diag`.
    fn last_unknowns(&self, l: usize, l_diag: &[f64], xl: &mut [f64]) {
        for ((x, d), &g) in xl.iter_mut().zip(&self.v).zip(l_diag) {
            *x = (*x - d[l]) / g;
        }
    }

    /// [`last_dots`] of the chains of `shape` with the last rows `lr`, into `v`.
    fn last_dots<E: LaneFactor<LANES>>(&mut self, shape: &Chain, lr: &[E]) {
        last_dots(shape, lr, (&self.y, &self.be, &self.xd), &mut self.v);
    }
}

/// Whether two chains have the same index lists (and so the same solve, entry for entry).
fn same_shape(a: &Chain, b: &Chain) -> bool {
    same_layout(a, b) && a.w.len() == b.w.len() && a.single == b.single
}

/// Whether two chains lay out their blocks, fold blocks, last rows and `W` alike.
pub(super) fn same_layout(a: &Chain, b: &Chain) -> bool {
    a.ks == b.ks
        && a.es == b.es
        && a.ds == b.ds
        && a.ls == b.ls
        && a.f_off == b.f_off
        && a.lr_off == b.lr_off
        && a.gi == b.gi
        && a.a.len() == b.a.len()
        && a.f.len() == b.f.len()
        && a.lr.len() == b.lr.len()
        && a.w_rows.len() == b.w_rows.len()
}

fn interleave<T: Copy + Default>(chains: &[Chain], of: impl Fn(&Chain) -> &[T]) -> Vec<[T; LANES]> {
    let n = of(&chains[0]).len();
    (0..n)
        .map(|i| std::array::from_fn(|l| of(&chains[l])[i]))
        .collect()
}

/// Put up to `LANES` chains' vectors (`of`) into lanes (`into`, resized); lanes past the
/// chains repeat the last one (their results are not read).
fn to_lanes<V: Borrow<ChainVectors>>(
    into: &mut Vec<[f64; LANES]>,
    vectors: &[V],
    of: impl Fn(&ChainVectors) -> &[f64],
) {
    let n = of(vectors[0].borrow()).len();
    let last = vectors.len() - 1;
    into.clear();
    into.extend((0..n).map(|i| std::array::from_fn(|l| of(vectors[l.min(last)].borrow())[i])));
}

/// Take lane `l` of `from` back into `into`.
fn from_lane(into: &mut [f64], from: &[[f64; LANES]], l: usize) {
    for (x, v) in into.iter_mut().zip(from) {
        *x = v[l];
    }
}

impl Batch {
    /// The batch of `chains` (exactly [`LANES`] of them, just factorised), if they have the
    /// same shape and small enough factors.
    pub(super) fn new(chains: &[Chain]) -> Option<Batch> {
        if chains.len() != LANES
            || chains[0].factor_bytes() > MAX_CHAIN_BYTES
            || !chains[1..].iter().all(|c| same_shape(&chains[0], c))
        {
            return None;
        }
        let factors = if chains[0].single {
            // The rounded factors fill the first half of each list's storage.
            let view = |v: &[f64]| -> Vec<f32> { single_view(v)[..v.len()].to_vec() };
            let views: Vec<[Vec<f32>; 4]> = chains
                .iter()
                .map(|c| [view(&c.a), view(&c.f), view(&c.w), view(&c.lr)])
                .collect();
            let pick = |k: usize| -> Vec<[f32; LANES]> {
                let n = views[0][k].len();
                (0..n)
                    .map(|i| std::array::from_fn(|l| views[l][k][i]))
                    .collect()
            };
            Factors::Single(Interleaved {
                a: pick(0),
                f: pick(1),
                w: pick(2),
                lr: pick(3),
            })
        } else {
            Factors::Double(Interleaved {
                a: interleave(chains, |c| &c.a),
                f: interleave(chains, |c| &c.f),
                w: interleave(chains, |c| &c.w),
                lr: interleave(chains, |c| &c.lr),
            })
        };
        Some(Batch {
            factors,
            piv: interleave(chains, |c| &c.piv),
            lanes: Vectors::default(),
        })
    }

    /// [`Chain::forward`] of the batch's chains, into their vectors `vs`.
    pub(super) fn forward(
        &mut self,
        chains: &[Chain],
        vs: &mut [ChainVectors],
        rhs: &[f64],
        nb: usize,
    ) {
        for (ch, v) in chains.iter().zip(vs.iter_mut()) {
            ch.gather(v, rhs);
        }
        to_lanes(&mut self.lanes.y, vs, |v| &v.y);
        to_lanes(&mut self.lanes.be, vs, |v| &v.be);
        to_lanes(&mut self.lanes.xd, vs, |v| &v.xd);
        let (shape, lanes, piv) = (&chains[0], &mut self.lanes, &self.piv);
        match &self.factors {
            Factors::Double(x) => lanes.fold_and_solve(shape, (&x.f, &x.a), piv),
            Factors::Single(x) => lanes.fold_and_solve(shape, (&x.f, &x.a), piv),
        }
        for (l, (ch, v)) in chains.iter().zip(vs.iter_mut()).enumerate() {
            ch.border_terms_of_folded(v, nb);
            from_lane(&mut v.y, &self.lanes.y, l);
            ch.border_terms_of_kept(v);
        }
    }

    /// [`Chain::backward`] of the batch's chains, on their vectors `vs`.
    pub(super) fn backward(&mut self, chains: &[Chain], vs: &mut [ChainVectors], xb: &[f64]) {
        for (ch, v) in chains.iter().zip(vs.iter_mut()) {
            ch.border_columns(v, xb);
        }
        to_lanes(&mut self.lanes.t, vs, |v| &v.t);
        match &self.factors {
            Factors::Double(x) => sub_columns_lanes(&mut self.lanes.y, &x.w, &self.lanes.t),
            Factors::Single(x) => sub_columns_lanes(&mut self.lanes.y, &x.w, &self.lanes.t),
        }
        for (l, (ch, v)) in chains.iter().zip(vs.iter_mut()).enumerate() {
            from_lane(&mut v.y, &self.lanes.y, l);
            ch.eliminate(v);
        }
        to_lanes(&mut self.lanes.be, vs, |v| &v.be);
        let shape = &chains[0];
        match &self.factors {
            Factors::Double(x) => self.lanes.last_dots(shape, &x.lr),
            Factors::Single(x) => self.lanes.last_dots(shape, &x.lr),
        }
        for (l, (ch, v)) in chains.iter().zip(vs.iter_mut()).enumerate() {
            self.lanes.last_unknowns(l, &ch.l_diag, &mut v.xl);
        }
    }
}

/// The fold of [`Chain::forward`] in lanes: each group's kept right-hand sides less its fold
/// blocks times the eliminated and determined right-hand sides of its neighbours.
fn fold<E: LaneFactor<LANES>>(
    ch: &Chain,
    f: &[E],
    y: &mut [[f64; LANES]],
    be: &[[f64; LANES]],
    xd: &[[f64; LANES]],
) {
    for gr in 0..ch.groups() {
        let (k0, kr) = (ch.ks[gr], ch.size(gr));
        for p in 0..3 {
            let off = ch.f_off[3 * gr + p];
            if off == super::chain::NONE {
                continue;
            }
            let g = gr + p - 1;
            let be = &be[ch.es[g]..ch.es[g + 1]];
            let xd = &xd[ch.ds[g]..ch.ds[g + 1]];
            let (mid, end) = (off + kr * be.len(), off + kr * (be.len() + xd.len()));
            let yk = &mut y[k0..k0 + kr];
            sub_matvec_lanes(yk, &f[off..mid], be);
            if !xd.is_empty() {
                sub_matvec_lanes(yk, &f[mid..end], xd);
            }
        }
    }
}

/// [`Chain::solve_from`] from the first group, in lanes.
fn solve_from<E: LaneFactor<LANES>>(
    ch: &Chain,
    a: &[E],
    piv: &[[u32; LANES]],
    y: &mut [[f64; LANES]],
) {
    let ng = ch.groups();
    for g in 0..ng {
        let (p, s) = (ch.ks[g], ch.size(g));
        let (done, cur) = y.split_at_mut(p);
        let yg = &mut cur[..s];
        if g > 0 {
            let sp = ch.size(g - 1);
            let lo = ch.gi[g].off[0];
            sub_matvec_lanes(yg, &a[lo..lo + s * sp], &done[p - sp..]);
        }
        let d = ch.gi[g].off[1];
        lu_solve_lanes(&a[d..d + s * s], s, &piv[p..p + s], yg);
    }
    for g in (0..ng.saturating_sub(1)).rev() {
        let (p, s, sn) = (ch.ks[g], ch.size(g), ch.size(g + 1));
        let (head, tail) = y.split_at_mut(p + s);
        let x = ch.gi[g].off[2];
        sub_matvec_lanes(&mut head[p..], &a[x..x + s * sn], &tail[..sn]);
    }
}

/// Each last row's dot product with its window ([`Chain::last_rows`]), in lanes, into `v`
/// (one per last unknown).
fn last_dots<E: LaneFactor<LANES>>(
    ch: &Chain,
    lr: &[E],
    (y, be, xd): (&[Lane], &[Lane], &[Lane]),
    v: &mut Vec<[f64; LANES]>,
) {
    v.clear();
    for g in 0..ch.groups() {
        let std::ops::Range { start: h0, end: h1 } = ch.window(g);
        let xk = &y[ch.ks[h0]..ch.ks[h1]];
        let xe = &be[ch.es[h0]..ch.es[h1]];
        let xd = &xd[ch.ds[h0]..ch.ds[h1]];
        let width = xk.len() + xe.len() + xd.len();
        for l in ch.ls[g]..ch.ls[g + 1] {
            let off = ch.lr_off[l];
            v.push(row_dot_lanes(&lr[off..off + width], (xk, xe, xd)));
        }
    }
}

/// Up to [`LANES`] chains that follow one leader ([`super::Like`]), solved side by side with
/// the leader's factors shared by every lane: each chain's vectors turned into the leader's
/// frame, the leader's blocks, fold blocks, `W` and last rows streamed once for all of them.
/// Each lane does exactly what a follower's solve alone would (its vectors turned in, the
/// leader's factors applied, its own border terms in its own frame, turned back): the same bits
/// whether a follower has three others beside it or none (the spare lanes repeat the last).
pub(super) struct Followers {
    /// The leader and the followers (indices among the chains), and each follower's turn
    /// from the leader.
    pub(super) leader: usize,
    pub(super) chains: Vec<usize>,
    turns: Vec<Turn>,
    /// The leader's pivots in every lane, from its last factorisation.
    piv: Vec<[u32; LANES]>,
    lanes: Vectors,
}

impl Followers {
    /// The chains `chains` (at most [`LANES`]), turned from `leader` by `turns`.
    pub(super) fn new(leader: usize, chains: Vec<usize>, turns: Vec<Turn>) -> Followers {
        debug_assert!(chains.len() <= LANES && chains.len() == turns.len());
        Followers {
            leader,
            chains,
            turns,
            piv: Vec::new(),
            lanes: Vectors::default(),
        }
    }

    /// The leader `l` was factorised.
    pub(super) fn factored(&mut self, l: &Chain) {
        self.piv.clear();
        self.piv.extend(l.piv.iter().map(|&p| [p; LANES]));
    }

    /// [`Chain::forward`] of the followers (of `chains`, into their vectors `vs`, in the
    /// order of [`Self::chains`]) with their leader's factors. Their kept unknowns stay in the
    /// lanes, and their eliminated right-hand sides in `vs`, turned, for [`Self::backward`].
    pub(super) fn forward(
        &mut self,
        chains: &[Chain],
        vs: &mut [&mut ChainVectors],
        rhs: &[f64],
        nb: usize,
    ) {
        let l = &chains[self.leader];
        for ((&c, v), r) in self.chains.iter().zip(vs.iter_mut()).zip(&self.turns) {
            chains[c].gather(v, rhs);
            // The border rows are the follower's own, in its frame.
            chains[c].border_terms_of_folded(v, nb);
            turn_vectors(&mut v.y, r, true, 3);
            turn_vectors(&mut v.be, r, true, 4);
        }
        to_lanes(&mut self.lanes.y, vs, |v| &v.y);
        to_lanes(&mut self.lanes.be, vs, |v| &v.be);
        to_lanes(&mut self.lanes.xd, vs, |v| &v.xd);
        let factors = (shared(&l.f), shared(&l.a));
        self.lanes.fold_and_solve(l, factors, &self.piv);
        for (((i, &c), v), r) in self
            .chains
            .iter()
            .enumerate()
            .zip(vs.iter_mut())
            .zip(&self.turns)
        {
            from_lane(&mut v.y, &self.lanes.y, i);
            turn_vectors(&mut v.y, r, false, 3);
            chains[c].border_terms_of_kept(v);
        }
    }

    /// [`Chain::backward`] after [`Self::forward`], with the leader's `W`, eliminated rows and
    /// last rows; the unknowns turned back into each chain's frame.
    pub(super) fn backward(&mut self, chains: &[Chain], vs: &mut [&mut ChainVectors], xb: &[f64]) {
        let l = &chains[self.leader];
        for ((&c, v), r) in self.chains.iter().zip(vs.iter_mut()).zip(&self.turns) {
            chains[c].border_columns(v, xb);
            // `T^T W_own = W_l R^T`: each 3-vector of W's columns turned back.
            turn_vectors(&mut v.t, r, true, 3);
        }
        to_lanes(&mut self.lanes.t, vs, |v| &v.t);
        sub_columns_lanes(&mut self.lanes.y, shared(&l.w), &self.lanes.t);
        for (i, v) in vs.iter_mut().enumerate() {
            from_lane(&mut v.y, &self.lanes.y, i);
            // The leader's rows, on the follower's vectors in its frame.
            l.eliminate(v);
        }
        to_lanes(&mut self.lanes.be, vs, |v| &v.be);
        self.lanes.last_dots(l, shared(&l.lr));
        for ((i, v), r) in vs.iter_mut().enumerate().zip(&self.turns) {
            self.lanes.last_unknowns(i, &l.l_diag, &mut v.xl);
            turn_vectors(&mut v.y, r, false, 3);
            turn_vectors(&mut v.be, r, false, 4);
        }
    }
}
