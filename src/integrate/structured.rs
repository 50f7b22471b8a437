//! LU of a Newton matrix that follows its structure ([`super::Coupling`]): chains of groups of
//! unknowns, each group coupled only to its neighbours in the chain and to a small shared
//! border. Each chain is factorised as a block-tridiagonal matrix (partial pivoting inside a
//! group, none across groups), its unknowns are eliminated into a dense Schur complement on
//! the border, and a solve back-substitutes chain by chain. Work and memory are linear in the
//! chain lengths; the chains are independent, so they are factorised and solved in parallel
//! (rayon), summing their border contributions in chain order so that the result is the same
//! for any thread count.
//!
//! Before that, three kinds of a group's unknowns are taken out of the blocks, exactly, so
//! that the blocks factorised and streamed through by every solve hold only the *kept* ones
//! (a sail node: 6 of 18):
//! - *determined* unknowns, whose rows involve only themselves (a node's material
//!   coordinate, its velocity prescribed by its constraint row), are solved first, group by
//!   group, and enter the other rows as right-hand sides;
//! - *eliminated* unknowns (rows with a non-zero diagonal and otherwise entries only on the
//!   group's kept and determined unknowns: a node's position rows `k_x - v` of both stages)
//!   are condensed out;
//! - *last* unknowns, whose columns have an entry only on their own row (the multiplier that
//!   prescribes the material coordinate, on that coordinate's row), leave that row out of the
//!   system and follow from it once everything else is known.
//!
//! (Explicit inverses of the diagonal blocks instead of their LU were tried: 100x larger
//! backward error on a test matrix with zero diagonals, so the LU stays.)
//!
//! The group blocks are 6-30 unknowns wide: plain loops on them need no workspace and no
//! dispatch per block, which faer's dense LU (built for large matrices) does.
//!
//! A solve can apply the factors rounded to single precision ([`FactorPrecision`]): the
//! kernels below take blocks of either, and accumulate in double precision.
//!
//! Four consecutive chains of the same shape (a sail's tethers on one mesh) are solved side
//! by side, one in each SIMD lane, to the same bits (`lanes`): the 100 x 32 sail's
//! whole run 1.19x faster on one thread and on two (BENCHMARKS.md).
//!
//! Chains like an earlier one, their leader ([`super::Like`]: a sail's tethers on one mesh,
//! turned by the azimuth between their anchors), are solved with the leader's factors,
//! turned, where at least `MIN_FOLLOWERS` follow: a follower keeps only its light parts (its
//! determined unknowns, its border rows and columns, its part of the Schur complement), and a
//! solve streams the leaders' factors alone, turning each follower's vectors into its leader's
//! frame and back. That skips the followers' condensation and block factorisation too: the
//! deploying 100-tether sail 1.16x faster on two threads at the same Newton iterations
//! (BENCHMARKS.md). Their factors stay in double precision. Four followers of one leader at a
//! time are solved side by side in lanes, the leader's factors shared by all four
//! (`lanes::Followers`): the 100 x 32 sail 1.22x faster again, the deploying sail
//! 1.15x on one thread. A follower's blocks, fold blocks and last rows are never read, so a
//! refactorised matrix's entries there are dropped as it is added (`Slot::UNREAD`): the
//! deploying sail 1.18x faster on one thread, 1.09x on two.
//!
//! A solve only reads the factors: each chain's vectors of a solve are kept apart from its
//! factors (`ChainVectors`), so every chain's factors are shared by all the threads and each
//! half of a solve is one parallel phase, the leaders' solves beside their followers'.
//!
//! Pivoting inside a group cannot choose a pivot from a neighbouring group's rows, so a
//! factorisation is checked as it goes: a pivot below `PIVOT_MIN` of its block row's
//! largest entry, or a diagonal block grown past `GROWTH_MAX` times it by the elimination of
//! the groups before, refuses it ([`StructuredLu::factor_values`]), and that matrix goes to the
//! general sparse LU instead ([`StructuredLu::fall_back`]).

use super::Like;
use super::assembly::{
    BORDER, Entries, MAX_SLOTS, Owner, PartSink, PartTable, ReplaySink, Slot, add_at, add_parts,
    chain_entry, finite, intern, locate, replay_parts, rows_of,
};
use super::block::{Disjoint, lu_factor, lu_solve, written_zeros};
use super::chain::{Chain, ChainVectors, GroupInfo, Kind, NONE};
use super::lanes::{Batch, Followers, LANES};
use super::linear::{LinearError, SparseLu};
use rayon::prelude::*;

/// The precision in which the structured solver applies its factors
/// (`integrator.factor_precision`). They are always computed in double precision; once
/// computed they can be rounded to single precision in place, and a solve then reads half the
/// bytes. A solve of a large
/// sail is bound by the bytes it streams from memory (every block once a solve: 5.6 KB an
/// element), so that is up to a third of a step at 100 x 32 (BENCHMARKS.md). The rounded
/// factors solve a matrix within about 1e-7 of the Newton matrix, which is already an
/// approximation (simplified Newton reuses it across iterations and steps): Newton's
/// convergence test on the true residual is unchanged, so is the solution to its tolerance.
/// Each factorisation is checked chain by chain: a chain whose rounded test solve strays too
/// far from the double one keeps its double factors (`SINGLE_PRECISION_CHECK`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FactorPrecision {
    /// Single precision where the factors take more than [`AUTO_SINGLE_BYTES`] (where they
    /// no longer fit in a core's caches), double below: a small sail's solves stay as they
    /// were.
    #[default]
    Auto,
    Double,
    Single,
}

/// Factors (in double precision) beyond which `"auto"` applies them in single precision: 8 MiB.
/// Measured on a 2-core AMD EPYC guest (BENCHMARKS.md): 2-5 % faster steps up to 6 MB of
/// factors (64 x 16), 7-15 % at 9-12 MB (100 x 16, 64 x 32, 32 x 64), 39 % at 18 MB
/// (100 x 32). Below it the small gain is not worth the different rounding.
pub const AUTO_SINGLE_BYTES: usize = 8 << 20;

impl FactorPrecision {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "auto" => Some(Self::Auto),
            "double" => Some(Self::Double),
            "single" => Some(Self::Single),
            _ => None,
        }
    }
}

/// Chains at least this many unknowns long in total are processed in parallel; below it the
/// thread hand-off costs more than the work (the paper's four short tethers).
const PARALLEL_UNKNOWNS: usize = 4096;

/// Chains solve with their leaders' factors only where at least this many follow: fewer
/// alike chains than that are solved side by side in lanes already (a sail of four tethers).
const MIN_FOLLOWERS: usize = 4;

/// One group of a chain, as indices into the Newton vector.
#[derive(Debug, Clone, Default)]
pub struct BlockGroup {
    pub kept: Vec<usize>,
    /// Unknowns whose rows have a non-zero diagonal and otherwise entries only on `kept`
    /// (and on `determined` columns).
    pub eliminated: Vec<usize>,
    /// `(row, column)` pairs whose rows have entries only on the group's `determined`
    /// columns: those unknowns follow from their own rows alone, solved first.
    pub determined: Vec<(usize, usize)>,
    /// `(row, column)` pairs whose columns have an entry only on their own row: those rows
    /// are left out of the system and give their unknowns last, from everything else (within
    /// the neighbouring groups; no border columns).
    pub last: Vec<(usize, usize)>,
}

/// The unknowns of the Newton matrix, as the solver sees them: `border` and, per chain, its
/// groups in chain order.
#[derive(Debug, Clone, Default)]
pub struct Blocks {
    pub border: Vec<usize>,
    pub chains: Vec<Vec<BlockGroup>>,
    /// Per chain, the earlier chain it is like ([`super::Coupling::alike`]); empty: none.
    pub alike: Vec<Option<Like>>,
}

pub struct StructuredLu {
    n: usize,
    nb: usize,
    border: Vec<usize>,
    chains: Vec<Chain>,
    /// Per chain, a solve's vectors.
    vectors: Vec<ChainVectors>,
    /// Per chain, the leader whose factors it solves with, turned ([`Like`]), if the chains
    /// qualify ([`Self::followers_from`]); the leaders come first, `leaders` of them.
    alike: Vec<Option<Like>>,
    leaders: usize,
    /// The followers, at most [`LANES`] of one leader at a time, solved side by side.
    followers: Vec<Followers>,
    /// Per [`LANES`] consecutive chains, their factors in lanes where they have the same shape
    /// (made at each factorisation; empty while none is current).
    batches: Vec<Option<Batch>>,
    /// Who owns each column, and each row (the same but for `determined` and `last` pairs).
    owner: Vec<Owner>,
    row_owner: Vec<Owner>,
    /// Border-border values, then the Schur complement's LU.
    s0: Vec<f64>,
    s: Vec<f64>,
    s_piv: Vec<u32>,
    xb: Vec<f64>,
    parallel: bool,
    factored: bool,
    pub factorizations: u64,
    precision: FactorPrecision,
    /// Chains whose rounded factors failed `SINGLE_PRECISION_CHECK` (solved in double
    /// precision instead), over all factorisations.
    pub single_rejected: u64,
    /// The general sparse LU that refused factorisations go to ([`Self::fall_back`]),
    /// analysed at the first; whether it holds the current factors; how many it took.
    sparse: Option<Box<SparseLu>>,
    on_sparse: bool,
    pub fallbacks: u64,
    /// Where each entry of a matrix went, in the order they were added ([`Slot`]): the model
    /// adds the same entries in the same order for one pattern, so the next matrices are
    /// added by replaying these places instead of locating each entry again (measured 1.2x
    /// faster refactorising steps, BENCHMARKS.md).
    slots: Vec<Slot>,
    /// The next entry's place in `slots`.
    cursor: usize,
    /// Whether `slots` holds the places of a whole matrix (else they are being recorded).
    replay: bool,
    /// The pattern has more than [`MAX_SLOTS`] entries, or added a matrix unlike the one
    /// recorded: its entries are located one by one.
    unrecorded: bool,
    /// While recording: where each part began, `(stage, part, place in slots)`
    /// ([`Self::begin_part`]).
    marks: Vec<(usize, usize, usize)>,
    /// The recorded matrix's parts, where they can be added at once ([`Self::replay_parts`]).
    parts: Option<PartTable>,
}

/// A [`StructuredLu`] being analysed on the first matrix of its pattern: the entries are
/// added one by one ([`Analysis::add`]), which lays out the storage as they come, then
/// [`Analysis::finish`] completes the sparse lists. The pattern is that of the entries
/// added; later matrices must stay within it ([`StructuredLu::add`]).
pub struct Analysis {
    lu: StructuredLu,
    /// Per chain: the eliminated rows' entries on kept columns, `(eliminated, kept)`, and
    /// their values, repeats included, in the order added.
    elim_entries: Vec<Entries>,
    /// The same for their entries on determined columns, `(eliminated, determined)`.
    elim_det_entries: Vec<Entries>,
}

impl Analysis {
    /// The parts of the first matrix need no marks: the record of the parts is made from the
    /// second matrix ([`StructuredLu::begin_part`]).
    pub fn begin_part(&mut self, _stage: usize, _part: usize) {}

    /// Add `v` to entry `(r, c)` of the matrix (repeats add), placing the entry in the
    /// structure on its first occurrence.
    #[inline]
    pub fn add(&mut self, r: usize, c: usize, v: f64) -> Result<(), LinearError> {
        let elim = Some((&mut self.elim_entries[..], &mut self.elim_det_entries[..]));
        self.lu.add_with(elim, r, c, v).map(drop)
    }

    /// Add the matrix part by part in parallel, as [`StructuredLu::add_parts`] does a later
    /// one: each chain is laid out from its entries in the order the serial adding gives
    /// them, the same storage and sums. `false` where a part strayed or added a non-finite
    /// entry: this analysis is then spoilt, to be begun again and added one by one.
    pub fn add_parts<F>(&mut self, count: usize, fill: F) -> bool
    where
        F: Fn(usize, &mut PartSink<'_, '_>) -> Result<(), LinearError> + Sync,
    {
        let lu = &mut self.lu;
        add_parts(
            (&mut lu.s0, &mut lu.chains),
            Some((&mut self.elim_entries, &mut self.elim_det_entries)),
            ((&lu.row_owner, &lu.owner), lu.nb, false),
            count,
            fill,
        )
        .is_some()
    }

    /// The solver for the pattern added, holding the values added (to factorise with
    /// [`StructuredLu::factor_values`]).
    pub fn finish(self) -> StructuredLu {
        let Self {
            mut lu,
            elim_entries,
            elim_det_entries,
        } = self;
        let mut total = 0;
        for ((ch, entries), det_entries) in
            lu.chains.iter_mut().zip(elim_entries).zip(elim_det_entries)
        {
            (ch.c_start, ch.c_col, ch.c_val) = rows_of(ch.elim.len(), entries);
            (ch.cd_start, ch.cd_col, ch.cd_val) = rows_of(ch.elim.len(), det_entries);
            // Border rows on eliminated columns fold into their rows on the kept columns.
            for ri in 0..ch.rowe_idx.len() {
                let (br, u) = ch.rowe_idx[ri];
                let u = u as usize;
                for ci in ch.c_start[u]..ch.c_start[u + 1] {
                    let key = (br, ch.c_col[ci]);
                    let rw = intern(&mut ch.row_map, &mut ch.row_idx, &mut ch.row_val, key);
                    ch.rowe_fold.push((ri as u32, ci as u32, rw as u32));
                }
            }
            let mut wr: Vec<usize> = ch.col_idx.iter().map(|&(r, _)| r as usize).collect();
            wr.sort_unstable();
            wr.dedup();
            // From here on an entry names its column of W instead of its row (`col_map`
            // still finds it by its row).
            for e in &mut ch.col_idx {
                e.0 = wr.binary_search(&(e.0 as usize)).unwrap_or(0) as u32;
            }
            ch.w_rows = wr;
            total += ch.kept.len() + ch.elim.len() + ch.det.len() + ch.last.len();
        }
        lu.parallel = total >= PARALLEL_UNKNOWNS;
        lu.leaders = lu.followers_from();
        if lu.leaders == 0 {
            lu.alike.clear();
        }
        lu.followers = side_by_side(&lu.alike, lu.leaders);
        lu
    }
}

impl StructuredLu {
    /// Analyse the pattern given by triplet coordinates (duplicates allowed): check that it
    /// follows `blocks` and lay out the storage.
    pub fn analyze(
        n: usize,
        rows: &[usize],
        cols: &[usize],
        blocks: Blocks,
    ) -> Result<Self, LinearError> {
        let mut a = Self::begin(n, blocks)?;
        for (&r, &c) in rows.iter().zip(cols) {
            a.add(r, c, 0.0)?;
        }
        Ok(a.finish())
    }

    /// Start the analysis of a matrix of `n` unknowns laid out as `blocks`: the block
    /// storage is fixed here, the entries are added next ([`Analysis::add`]).
    pub fn begin(n: usize, blocks: Blocks) -> Result<Analysis, LinearError> {
        let unowned = Owner {
            chain: BORDER,
            group: 0,
            pos: 0,
            local: 0,
            kind: Kind::Kept,
        };
        let mut owner = vec![unowned; n];
        let mut row_owner = vec![unowned; n];
        // Every unknown is claimed once as a column and once as a row.
        let (mut seen, mut row_seen) = (vec![false; n], vec![false; n]);
        let claim = |seen: &mut Vec<bool>, i: usize, what: &str| -> Result<(), LinearError> {
            if i >= n || std::mem::replace(&mut seen[i], true) {
                return Err(LinearError::Symbolic(format!(
                    "{what} {i} is declared twice or lies outside the matrix ({n})"
                )));
            }
            Ok(())
        };
        for (k, &i) in blocks.border.iter().enumerate() {
            claim(&mut seen, i, "unknown")?;
            claim(&mut row_seen, i, "row")?;
            owner[i].pos = k as u32;
            row_owner[i].pos = k as u32;
        }
        let nb = blocks.border.len();
        let mut chains = Vec::with_capacity(blocks.chains.len());
        for (c, groups) in blocks.chains.into_iter().enumerate() {
            let mut ch = Chain {
                ks: vec![0],
                es: vec![0],
                ds: vec![0],
                ls: vec![0],
                ..Default::default()
            };
            for (g, grp) in groups.iter().enumerate() {
                let pairs = |l: &[usize]| l.iter().map(|&i| (i, i)).collect::<Vec<_>>();
                for (list, kind) in [
                    (pairs(&grp.kept), Kind::Kept),
                    (pairs(&grp.eliminated), Kind::Elim),
                    (grp.determined.clone(), Kind::Det),
                    (grp.last.clone(), Kind::Last),
                ] {
                    if list.len() > usize::from(u16::MAX) {
                        return Err(LinearError::Symbolic(format!(
                            "group {g} of chain {c} has {} unknowns of one kind (at most {})",
                            list.len(),
                            u16::MAX
                        )));
                    }
                    for (local, &(r, i)) in list.iter().enumerate() {
                        claim(&mut seen, i, "unknown")?;
                        claim(&mut row_seen, r, "row")?;
                        let (cols, rows) = match kind {
                            Kind::Kept => (&mut ch.kept, None),
                            Kind::Elim => (&mut ch.elim, None),
                            Kind::Det => (&mut ch.det, Some(&mut ch.det_rows)),
                            Kind::Last => (&mut ch.last, Some(&mut ch.last_rows)),
                        };
                        let o = Owner {
                            chain: c as u32,
                            group: g as u32,
                            pos: cols.len() as u32,
                            local: local as u16,
                            kind,
                        };
                        owner[i] = o;
                        row_owner[r] = o;
                        cols.push(i);
                        if let Some(rows) = rows {
                            rows.push(r);
                        }
                    }
                }
                ch.ks.push(ch.kept.len());
                ch.es.push(ch.elim.len());
                ch.ds.push(ch.det.len());
                ch.ls.push(ch.last.len());
            }
            let ng = groups.len();
            let (mut d_off, mut lo_off, mut up_off) = (vec![0; ng], vec![0; ng], vec![0; ng]);
            let mut len = 0;
            for g in 0..ng {
                let s = ch.size(g);
                d_off[g] = len;
                len += s * s;
                if g > 0 {
                    lo_off[g] = len;
                    len += s * ch.size(g - 1);
                }
                if g + 1 < ng {
                    up_off[g] = len;
                    len += s * ch.size(g + 1);
                }
            }
            ch.gi = (0..ng)
                .map(|g| GroupInfo {
                    off: [lo_off[g], d_off[g], up_off[g]],
                    rows: ch.size(g),
                })
                .collect();
            ch.a = written_zeros(len);
            ch.f_off = vec![NONE; 3 * ng];
            // Room for every fold block the structure allows, so that the blocks laid out
            // as entries come never move (room only: what no entry touches is not memory).
            let most: usize = (0..ng)
                .map(|g| {
                    let near = g.saturating_sub(1)..(g + 2).min(ng);
                    let cols =
                        ch.es[near.end] - ch.es[near.start] + ch.ds[near.end] - ch.ds[near.start];
                    ch.size(g) * cols
                })
                .sum();
            ch.f = Vec::with_capacity(most);
            super::advise_huge_pages(&ch.f);
            ch.e_diag = written_zeros(ch.elim.len());
            ch.piv = vec![0; ch.kept.len()];
            // The determined unknowns' blocks and folds, and the last rows, laid out whole
            // (a few unknowns a group).
            let nd = |g: usize| ch.ds[g + 1] - ch.ds[g];
            ch.dd_off = (0..ng)
                .scan(0, |o, g| Some(std::mem::replace(o, *o + nd(g) * nd(g))))
                .collect();
            ch.dd = written_zeros((0..ng).map(|g| nd(g) * nd(g)).sum());
            ch.dpiv = vec![0; ch.det.len()];
            ch.lr_off = Vec::with_capacity(ch.last.len());
            let mut lr_len = 0;
            for g in 0..ng {
                let width: usize = ch.window(g).map(|h| ch.full(h)).sum();
                for _ in ch.ls[g]..ch.ls[g + 1] {
                    ch.lr_off.push(lr_len);
                    lr_len += width;
                }
            }
            ch.lr = written_zeros(lr_len);
            ch.l_diag = written_zeros(ch.last.len());
            chains.push(ch);
        }
        if let Some(i) = seen.iter().position(|s| !s) {
            return Err(LinearError::Symbolic(format!(
                "unknown {i} belongs to no block and not to the border"
            )));
        }
        if let Some(i) = row_seen.iter().position(|s| !s) {
            return Err(LinearError::Symbolic(format!(
                "row {i} belongs to no block and not to the border"
            )));
        }
        let elim_entries = vec![Vec::new(); chains.len()];
        let elim_det_entries = vec![Vec::new(); chains.len()];
        Ok(Analysis {
            lu: Self {
                n,
                nb,
                border: blocks.border,
                vectors: chains.iter().map(|_| ChainVectors::default()).collect(),
                chains,
                alike: blocks.alike,
                leaders: 0,
                followers: Vec::new(),
                batches: Vec::new(),
                owner,
                row_owner,
                s0: vec![0.0; nb * nb],
                s: vec![0.0; nb * nb],
                s_piv: vec![0; nb],
                xb: vec![0.0; nb],
                parallel: false,
                factored: false,
                factorizations: 0,
                precision: FactorPrecision::default(),
                single_rejected: 0,
                sparse: None,
                on_sparse: false,
                fallbacks: 0,
                slots: Vec::new(),
                cursor: 0,
                replay: false,
                unrecorded: false,
                marks: Vec::new(),
                parts: None,
            },
            elim_entries,
            elim_det_entries,
        })
    }

    pub fn size(&self) -> usize {
        self.n
    }

    /// How later factorisations are applied (the current ones keep theirs).
    pub fn set_precision(&mut self, precision: FactorPrecision) {
        self.precision = precision;
    }

    /// Whether every chain's current factors are applied in single precision.
    /// The chains with factors of their own: the leaders, or all where none follows.
    fn own(&self) -> usize {
        if self.leaders == 0 {
            self.chains.len()
        } else {
            self.leaders
        }
    }

    /// Chains solved with a leader's factors, turned (`Self::followers_from`).
    pub fn followers(&self) -> usize {
        self.chains.len() - self.own()
    }

    pub fn single(&self) -> bool {
        self.factored
            && !self.on_sparse
            && !self.chains.is_empty()
            && self.chains.iter().all(|c| c.single)
    }

    pub fn is_factored(&self) -> bool {
        self.factored
    }

    pub fn invalidate(&mut self) {
        self.factored = false;
    }

    /// Numeric factorisation of the matrix given as triplets (of the analysed pattern;
    /// duplicates add), by the sparse LU where the block factorisation is refused.
    pub fn factor(
        &mut self,
        rows: &[usize],
        cols: &[usize],
        vals: &[f64],
    ) -> Result<(), LinearError> {
        self.clear_values();
        for ((&r, &c), &v) in rows.iter().zip(cols).zip(vals) {
            self.add(r, c, v)?;
        }
        if self.factor_values()? {
            Ok(())
        } else {
            self.fall_back(rows, cols, vals)
        }
    }

    /// Factorise the matrix of the last [`Self::factor_values`], which refused it, by the
    /// general sparse LU (partial pivoting over the whole matrix), given again as triplets in
    /// the same order each time for one pattern: the solves use those factors until the next
    /// matrix. The sparse LU's analysis is made once and kept with this pattern's solver.
    pub fn fall_back(
        &mut self,
        rows: &[usize],
        cols: &[usize],
        vals: &[f64],
    ) -> Result<(), LinearError> {
        self.factored = false;
        let sparse = match &mut self.sparse {
            Some(lu) if lu.entries() == vals.len() => lu,
            slot => slot.insert(Box::new(SparseLu::analyze(self.n, rows, cols)?)),
        };
        sparse.factor(vals)?;
        self.on_sparse = true;
        self.factored = true;
        self.factorizations += 1;
        self.fallbacks += 1;
        Ok(())
    }

    /// Start a new matrix: every value zero (the factors are gone).
    pub fn clear_values(&mut self) {
        self.factored = false;
        self.on_sparse = false;
        self.cursor = 0;
        if !self.replay {
            self.slots.clear();
            self.marks.clear();
        }
        self.s0.fill(0.0);
        let own = self.own();
        for (c, ch) in self.chains.iter_mut().enumerate() {
            // `W` is rebuilt by every factorisation; emptied, no solve can read its rounded
            // bytes as doubles before then.
            ch.single = false;
            ch.w.clear();
            if c < own {
                // (A follower's are never read: its leader's serve.)
                for v in [&mut ch.a, &mut ch.f, &mut ch.lr] {
                    v.fill(0.0);
                }
            }
            for v in [
                &mut ch.e_diag,
                &mut ch.c_val,
                &mut ch.col_val,
                &mut ch.row_val,
                &mut ch.rowe_val,
                &mut ch.dd,
                &mut ch.cd_val,
                &mut ch.rowd_val,
                &mut ch.l_diag,
            ] {
                v.fill(0.0);
            }
        }
    }

    /// Add `v` to entry `(r, c)` of the matrix, straight into the block storage. The entry
    /// must be in the analysed pattern.
    #[inline]
    pub fn add(&mut self, r: usize, c: usize, v: f64) -> Result<(), LinearError> {
        finite(r, c, v)?;
        match self.replayed() {
            Some(slot) => self.put_slot(slot, v),
            None => self.add_located(r, c, v),
        }
    }

    /// [`Self::add`] of an entry without a recorded place: located, and recorded.
    fn add_located(&mut self, r: usize, c: usize, v: f64) -> Result<(), LinearError> {
        let slot = self.add_with(None, r, c, v)?;
        self.record(slot);
        Ok(())
    }

    /// Locate `(r, c)` and add `v` there (as [`Analysis::add`] where given its entry lists
    /// `elim`); the entry's [`Slot`] where not analysing.
    #[inline(always)]
    fn add_with(
        &mut self,
        elim: Option<(&mut [Entries], &mut [Entries])>,
        r: usize,
        c: usize,
        v: f64,
    ) -> Result<Option<Slot>, LinearError> {
        finite(r, c, v)?;
        let owners = (&self.row_owner[..], &self.owner[..]);
        let place = locate(owners, &self.chains[..], self.nb, r, c)?;
        add_at((&mut self.s0, &mut self.chains), elim, place, (r, c, v))
    }

    /// Part `part` of stage `stage` of the matrix comes next (the model's Jacobian parts:
    /// noted while recording, for [`Self::replay_parts`]).
    pub fn begin_part(&mut self, stage: usize, part: usize) {
        if !self.replay && !self.unrecorded {
            self.marks.push((stage, part, self.cursor));
        }
    }

    /// Parts a stage of the recorded matrix, where [`Self::replay_parts`] adds them in
    /// parallel (a large matrix and more than one thread).
    pub fn parallel_parts(&self) -> Option<usize> {
        if !self.replay || !self.in_parallel() {
            return None;
        }
        self.parts.as_ref().map(|p| p.count)
    }

    /// Add the recorded matrix (after [`Self::clear_values`]) part by part in parallel at its
    /// recorded places (`replay_parts`). `false`: the entries were not the recorded
    /// matrix's, or one was not finite; the values are cleared again, to be added one by one.
    pub fn replay_parts<F>(&mut self, fill: F) -> bool
    where
        F: Fn(usize, &mut ReplaySink<'_>) -> Result<(), LinearError> + Sync,
    {
        let Some(table) = self.parts.as_ref().filter(|_| self.replay) else {
            return false;
        };
        let storage = (&mut self.s0[..], &mut self.chains[..]);
        if !replay_parts(storage, (&self.slots, table), fill) {
            self.clear_values();
            return false;
        }
        self.cursor = self.slots.len();
        true
    }

    /// Add a matrix whose places are not replayed (after [`Self::clear_values`]) part by part
    /// in parallel, each entry located, on a large matrix and more than one thread:
    /// `fill(part, sink)` adds part `part` of each stage in stage order, calling
    /// `PartSink::begin_part` before each, each part's entries kept to the border and one
    /// chain that no other part adds to. The sums are those of adding the parts one after the
    /// other; the places are recorded as that adding records them. `false` where not, or a
    /// part strayed out of its chain or added a non-finite entry (the values are then cleared
    /// again, to be added one by one).
    pub fn add_parts<F>(&mut self, count: usize, fill: F) -> bool
    where
        F: Fn(usize, &mut PartSink<'_, '_>) -> Result<(), LinearError> + Sync,
    {
        if count < 2 || self.replay || self.cursor > 0 || !self.in_parallel() {
            return false;
        }
        let record = !self.unrecorded;
        let Some(parts) = add_parts(
            (&mut self.s0, &mut self.chains),
            None,
            ((&self.row_owner, &self.owner), self.nb, record),
            count,
            fill,
        ) else {
            self.clear_values();
            return false;
        };
        let slots = |stage: usize| {
            parts
                .iter()
                .flat_map(move |s| s.iter().map(move |s| &s[stage]))
        };
        let total: usize = (0..2).flat_map(slots).map(Vec::len).sum();
        if record && total > MAX_SLOTS {
            self.give_up();
        } else if record {
            self.slots.clear();
            self.marks.clear();
            self.slots.reserve(total);
            for stage in 0..2 {
                for (part, list) in slots(stage).enumerate() {
                    self.marks.push((stage, part, self.slots.len()));
                    self.slots.extend_from_slice(list);
                }
            }
            self.cursor = self.slots.len();
        }
        true
    }

    /// The next recorded place, when a whole matrix's are recorded.
    #[inline(always)]
    fn replayed(&mut self) -> Option<Slot> {
        if !self.replay {
            return None;
        }
        let slot = self.slots.get(self.cursor).copied();
        if slot.is_none() {
            // More entries than recorded: the rest are located (the ones before went where
            // the recorded matrix's did, as the model adds them in the same order).
            self.give_up();
        }
        self.cursor += 1;
        slot
    }

    /// Locate every entry of this pattern from now on.
    fn give_up(&mut self) {
        self.replay = false;
        self.unrecorded = true;
        self.slots = Vec::new();
        self.marks = Vec::new();
        self.parts = None;
    }

    /// Note `slot` (none where it cannot be stored) as the next entry's place, while
    /// recording.
    #[inline(always)]
    fn record(&mut self, slot: Option<Slot>) {
        if !self.unrecorded {
            match slot {
                Some(slot) if self.slots.len() < MAX_SLOTS => self.slots.push(slot),
                _ => self.give_up(),
            }
        }
        self.cursor += 1;
    }

    /// The places of a whole matrix were recorded (every entry since [`Self::clear_values`]):
    /// replay them from the next matrix on.
    fn end_recording(&mut self) {
        if self.unrecorded {
            return;
        }
        if !self.replay && self.cursor > 0 && self.slots.len() == self.cursor {
            self.replay = true;
            self.parts = PartTable::new(&self.marks, &self.slots, self.chains.len());
            self.marks = Vec::new();
            let own = self.own();
            for slot in &mut self.slots {
                let (list, ci, _) = slot.parts();
                if list != Slot::BORDER && ci >= own {
                    *slot = slot.for_follower();
                }
            }
        } else if self.replay && self.cursor != self.slots.len() {
            // Fewer entries than recorded: not the recorded pattern.
            self.give_up();
        }
    }

    /// Add `v` at `slot`.
    #[inline(always)]
    fn put_slot(&mut self, slot: Slot, v: f64) -> Result<(), LinearError> {
        let (list, ci, off) = slot.parts();
        if list == Slot::UNREAD {
            return Ok(());
        }
        let lost = || {
            LinearError::Symbolic(format!(
                "a recorded place ({slot:?}) lies outside the storage"
            ))
        };
        let target = if list == Slot::BORDER {
            self.s0.get_mut(off)
        } else {
            let ch = self.chains.get_mut(ci).ok_or_else(lost)?;
            chain_entry(ch, list, off)
        };
        *target.ok_or_else(lost)? += v;
        Ok(())
    }

    /// Whether a matrix of `n` unknowns is handed to rayon (the analysis of its parts
    /// included): a large one, and more than one thread.
    pub fn parallel_for(n: usize) -> bool {
        n >= PARALLEL_UNKNOWNS && rayon::current_num_threads() > 1
    }

    /// Whether to hand the chains to rayon: a large matrix, and more than one thread to hand
    /// them to (on one, each hand-off only wakes the pool's thread while this one waits:
    /// measured 5-10 % of a `--threads 1` run).
    fn in_parallel(&self) -> bool {
        self.parallel && rayon::current_num_threads() > 1
    }

    /// Numeric factorisation of the values added since [`Self::clear_values`]. `Ok(false)`:
    /// refused (a pivot or a block's growth failed its check, `PIVOT_MIN`, `GROWTH_MAX`,
    /// or a pivot was zero): nothing is factorised, and the matrix goes to
    /// [`Self::fall_back`].
    pub fn factor_values(&mut self) -> Result<bool, LinearError> {
        self.factored = false;
        self.on_sparse = false;
        self.batches.clear();
        self.end_recording();
        if self.chains.iter().any(|c| c.single) {
            // Their values were rounded in place by the last factorisation.
            return Err(LinearError::Numeric(
                "the factors were rounded to single precision in place: assemble the matrix \
                 again (clear_values, add) before factorising it"
                    .into(),
            ));
        }
        let (nb, parallel, leaders) = (self.nb, self.in_parallel(), self.leaders);
        let bytes: usize = self.chains.iter().map(Chain::factor_bytes).sum();
        // The followers' turned solves read their leaders' factors in double precision (a
        // few chains' worth: what made single precision pay, the bytes streamed, is gone).
        let single = leaders == 0
            && match self.precision {
                FactorPrecision::Double => false,
                FactorPrecision::Single => true,
                FactorPrecision::Auto => bytes > AUTO_SINGLE_BYTES,
            };
        let own = self.own();
        let (lead, rest) = self.chains.split_at_mut(own);
        let mut results: Vec<Result<bool, String>> = if parallel {
            lead.par_iter_mut()
                .map(|ch| ch.factor(nb, single, None))
                .collect()
        } else {
            lead.iter_mut()
                .map(|ch| ch.factor(nb, single, None))
                .collect()
        };
        let (lead, alike) = (&*lead, self.alike.get(own..).unwrap_or(&[]));
        let follow = |(ch, a): (&mut Chain, &Option<Like>)| {
            let a = a.expect("every chain after the leaders follows one");
            ch.factor(nb, false, Some((&lead[a.leader], &a.turn)))
        };
        if parallel {
            results.par_extend(rest.par_iter_mut().zip(alike).map(follow));
        } else {
            results.extend(rest.iter_mut().zip(alike).map(follow));
        }
        // A refused chain's reason is left: the sparse LU's verdict on the matrix is the one
        // that counts.
        let Ok(passed) = results.into_iter().collect::<Result<Vec<bool>, String>>() else {
            return Ok(false);
        };
        self.single_rejected += passed.iter().map(|&p| u64::from(!p)).sum::<u64>();
        self.s.copy_from_slice(&self.s0);
        for ch in &self.chains {
            for (s, c) in self.s.iter_mut().zip(&ch.schur) {
                *s -= c;
            }
        }
        if lu_factor(&mut self.s, nb, &mut self.s_piv, 0.0).is_err() {
            return Ok(false);
        }
        let own = &self.chains[..own];
        self.batches = if self.in_parallel() {
            own.par_chunks(LANES).map(Batch::new).collect()
        } else {
            own.chunks(LANES).map(Batch::new).collect()
        };
        for fl in &mut self.followers {
            fl.factored(&own[fl.leader]);
        }
        self.factored = true;
        self.factorizations += 1;
        Ok(true)
    }

    /// Where the followers begin: the chains before are the leaders, each later chain is
    /// [`Like`] one of them (of its shape, its kept unknowns 3-vectors, its eliminated ones a
    /// 3-vector and a scalar each, its rows coupled to the border whole 3-vectors, as a
    /// sail's node's velocities and its position and material coordinate are), and they
    /// number at least [`MIN_FOLLOWERS`]. Else 0: every chain has its own factors.
    fn followers_from(&self) -> usize {
        let n = self.chains.len();
        let leaders = self.alike.iter().take_while(|a| a.is_none()).count();
        if self.alike.len() != n || n < leaders + MIN_FOLLOWERS {
            return 0;
        }
        let whole = |ch: &Chain| {
            ch.ks.windows(2).all(|w| (w[1] - w[0]) % 3 == 0)
                && ch.es.windows(2).all(|w| (w[1] - w[0]) % 4 == 0)
                && ch
                    .w_rows
                    .chunks(3)
                    .all(|t| t.len() == 3 && t[0] % 3 == 0 && t[1] == t[0] + 1 && t[2] == t[0] + 2)
        };
        // A follower applies the leader's `W` and eliminated rows too: the same rows of both.
        let like = |l: &Chain, c: &Chain| {
            super::lanes::same_layout(l, c)
                && l.w_rows == c.w_rows
                && l.c_start == c.c_start
                && l.c_col == c.c_col
        };
        let ok = self.alike[leaders..]
            .iter()
            .zip(&self.chains[leaders..])
            .all(|(a, ch)| {
                a.is_some_and(|a| {
                    a.leader < leaders && whole(ch) && like(&self.chains[a.leader], ch)
                })
            });
        if ok { leaders } else { 0 }
    }

    /// Solve `A x = rhs` in place with the current factors.
    pub fn solve(&mut self, rhs: &mut [f64]) {
        debug_assert!(self.factored);
        if self.on_sparse
            && let Some(lu) = self.sparse.as_mut()
        {
            lu.solve(rhs);
            return;
        }
        let (nb, parallel, own) = (self.nb, self.in_parallel(), self.own());
        let chains = &self.chains[..];
        let r: &[f64] = rhs;
        let tasks = Task::all(
            own,
            &mut self.vectors,
            &mut self.batches,
            &mut self.followers,
        );
        each_task(tasks, parallel, |task| match task {
            Task::Own(first, vs, batch) => {
                let mine = &chains[first..first + vs.len()];
                match batch {
                    Some(b) => b.forward(mine, vs, r, nb),
                    None => mine
                        .iter()
                        .zip(vs.iter_mut())
                        .for_each(|(ch, v)| ch.forward(v, r, nb)),
                }
            }
            Task::Follow(fl, mut vs) => fl.forward(chains, &mut vs, r, nb),
        });
        for (x, &i) in self.xb.iter_mut().zip(&self.border) {
            *x = rhs[i];
        }
        for v in &self.vectors {
            for (x, c) in self.xb.iter_mut().zip(&v.contrib) {
                *x -= c;
            }
        }
        lu_solve(&self.s, nb, &self.s_piv, &mut self.xb);
        let xb: &[f64] = &self.xb;
        let out = Disjoint(rhs.as_mut_ptr(), rhs.len());
        let tasks = Task::all(
            own,
            &mut self.vectors,
            &mut self.batches,
            &mut self.followers,
        );
        each_task(tasks, parallel, |task| {
            let put = |c: usize, v: &ChainVectors| {
                // SAFETY: `begin` gave every unknown below `n` (the length of `rhs`) to one
                // chain or the border only, so the chains write disjoint entries.
                unsafe { chains[c].put_solution(v, &out) };
            };
            match task {
                Task::Own(first, vs, batch) => {
                    let mine = &chains[first..first + vs.len()];
                    match batch {
                        Some(b) => b.backward(mine, vs, xb),
                        None => mine
                            .iter()
                            .zip(vs.iter_mut())
                            .for_each(|(ch, v)| ch.backward(v, xb)),
                    }
                    vs.iter().enumerate().for_each(|(k, v)| put(first + k, v));
                }
                Task::Follow(fl, mut vs) => {
                    fl.backward(chains, &mut vs, xb);
                    fl.chains.iter().zip(&vs).for_each(|(&c, v)| put(c, v));
                }
            }
        });
        for (&i, &x) in self.border.iter().zip(&self.xb) {
            rhs[i] = x;
        }
    }
}

/// A share of a solve's phase, run on whichever thread of the pool takes it: at most
/// [`LANES`] consecutive chains with their own factors (the first's index, their vectors and
/// their batch), or followers with their vectors. The followers read their leader's factors
/// only, never its vectors, so the leaders' solves run beside theirs in one phase.
enum Task<'a> {
    Own(usize, &'a mut [ChainVectors], &'a mut Option<Batch>),
    Follow(&'a mut Followers, Vec<&'a mut ChainVectors>),
}

impl<'a> Task<'a> {
    /// The tasks of a solve's phase: the chains before `own` by [`LANES`] with their
    /// `batches`, and the `followers` (of the chains from `own` on) by group.
    fn all(
        own: usize,
        vectors: &'a mut [ChainVectors],
        batches: &'a mut [Option<Batch>],
        followers: &'a mut [Followers],
    ) -> Vec<Task<'a>> {
        let (lead, rest) = vectors.split_at_mut(own);
        let mut tasks: Vec<Task<'a>> = lead
            .chunks_mut(LANES)
            .zip(batches.iter_mut())
            .enumerate()
            .map(|(k, (vs, b))| Task::Own(k * LANES, vs, b))
            .collect();
        let mut free: Vec<Option<&'a mut ChainVectors>> = rest.iter_mut().map(Some).collect();
        for fl in followers {
            let take = |&c: &usize| free[c - own].take().expect("a follower in one group");
            let mine = fl.chains.iter().map(take).collect();
            tasks.push(Task::Follow(fl, mine));
        }
        tasks
    }
}

/// `f` on each of `tasks`, on the pool's threads if `parallel`.
fn each_task<F>(tasks: Vec<Task<'_>>, parallel: bool, f: F)
where
    F: Fn(Task<'_>) + Sync + Send,
{
    if parallel {
        tasks.into_par_iter().for_each(f);
    } else {
        tasks.into_iter().for_each(f);
    }
}

/// The followers of `alike` (those after the first `leaders` chains), grouped by leader, at
/// most [`LANES`] at a time in chain order.
fn side_by_side(alike: &[Option<Like>], leaders: usize) -> Vec<Followers> {
    let follows = || alike.iter().enumerate().skip(leaders);
    let mut groups = Vec::new();
    for leader in 0..leaders {
        let of: Vec<(usize, &Like)> = follows()
            .filter_map(|(c, a)| a.as_ref().filter(|a| a.leader == leader).map(|a| (c, a)))
            .collect();
        for run in of.chunks(LANES) {
            let (chains, turns) = run.iter().map(|&(c, a)| (c, a.turn)).unzip();
            groups.push(Followers::new(leader, chains, turns));
        }
    }
    groups.sort_by_key(|g| g.chains[0]);
    groups
}

#[cfg(test)]
mod tests;
