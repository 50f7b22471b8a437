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
//! Pivoting inside a group cannot choose a pivot from a neighbouring group's rows, so a
//! factorisation is checked as it goes: a pivot below [`PIVOT_MIN`] of its block row's
//! largest entry, or a diagonal block grown past [`GROWTH_MAX`] times it by the elimination of
//! the groups before, refuses it ([`StructuredLu::factor_values`]), and that matrix goes to the
//! general sparse LU instead ([`StructuredLu::fall_back`]).

use super::linear::{LinearError, SparseLu};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::{Mutex, MutexGuard};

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
/// far from the double one keeps its double factors ([`SINGLE_PRECISION_CHECK`]).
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

/// A chain's test solve (its blocks on a right-hand side of ones) with the rounded factors
/// must agree with the double one to this relative 2-norm, or that chain keeps its double
/// factors. A solve off by `delta` makes each simplified-Newton iteration contract by about
/// `delta` at best; the contraction rule refreshes from 1e-2, so 1e-3 keeps the rounding ten
/// times below what Newton tolerates from a stale matrix. (The whole system's test solve was
/// off by 3e-7 at 100 x 32, 4e-5 at 4 x 16,000 and 1e-4 at 100 x 640, each at 1.00 Newton
/// iteration a step.)
pub const SINGLE_PRECISION_CHECK: f64 = 1e-3;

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

const NONE: usize = usize::MAX;

/// A block's pivot must exceed this fraction of the largest entry of its block row (its
/// group's rows on its own and its neighbours' kept columns, as assembled), or the
/// factorisation falls back to the sparse LU. Partial pivoting inside the block has already
/// taken the largest candidate there, so a pivot this small says that the block is singular to
/// working precision although the pivot the general LU would take across groups may not be.
/// (Below the 1e-9 of a block whose rounded factors fail the single-precision check,
/// `badly_conditioned_factors_stay_double`: a merely ill-conditioned block is still
/// factorised.)
const PIVOT_MIN: f64 = 1e-13;

/// A diagonal block, after the elimination of the group before (`D_g - Lo_g D'_{g-1}^-1
/// Up_{g-1}`), must stay within this factor of its block row's largest entry, or the
/// factorisation falls back to the sparse LU. That growth multiplies the round-off of the
/// solve: the `[[1e-12, 1], [1, 1]]` chain grows by 1e12 and is solved to 7.5e-5; this bound
/// keeps a solve within about 1e-10. (The sails' blocks grow by at most 1.2, their pivots
/// stay above 1e-5 of their rows: cases A-G, 4 x 16 elements, adaptive E, deploy-2km, 100 x 2.)
const GROWTH_MAX: f64 = 1e6;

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
}

/// Who owns one unknown of the Newton vector.
#[derive(Debug, Clone, Copy)]
struct Owner {
    /// Its chain, `BORDER` for the border.
    chain: u32,
    group: u32,
    /// Its position in the chain's kept or eliminated list (in the border for the border's).
    pos: u32,
    /// Its position in its group's list of its kind (its row or column in a block).
    local: u16,
    kind: Kind,
}

/// The four kinds of a chain's unknowns (of a row, or of a column: a `determined` or
/// `last` pair's row and column are different unknowns).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Kept,
    Elim,
    Det,
    Last,
}

/// A group's blocks, in one record for placing entries: the offsets in `a` of its blocks on
/// the kept columns of groups `g - 1`, `g`, `g + 1`, and its kept count.
#[derive(Debug, Clone, Copy, Default)]
struct GroupInfo {
    off: [usize; 3],
    rows: usize,
}

const BORDER: u32 = u32::MAX;

/// Where one entry of the matrix goes, found from its row's and column's owners (no table
/// per entry: the storage is addressed by arithmetic, the few sparse lists by lookup).
#[derive(Debug, Clone, Copy)]
enum Place {
    /// Border-border entry (column-major offset in the Schur matrix).
    Border(usize),
    /// Kept row, kept column: chain, offset in its block storage `a`.
    Block(usize, usize),
    /// Kept row, eliminated or determined column: chain, fold block `3 g + p`, offset inside
    /// the block.
    Fold(usize, usize, usize),
    /// Diagonal of an eliminated row: chain, eliminated index.
    Diag(usize, usize),
    /// Eliminated row, kept column: chain, (eliminated index, chain-local kept column).
    Elim(usize, (u32, u32)),
    /// Eliminated row, determined column: chain, (eliminated index, determined index).
    ElimDet(usize, (u32, u32)),
    /// Determined row, determined column: chain, offset in `dd`.
    DetBlock(usize, usize),
    /// Last row, an unknown of its window: chain, offset in `lr`.
    LastRow(usize, usize),
    /// A last row on its own column: chain, last index.
    LastDiag(usize, usize),
    /// Kept chain row, border column: chain, (kept index, border index).
    Col(usize, (u32, u32)),
    /// Border row, kept chain column: chain, (border index, kept index).
    Row(usize, (u32, u32)),
    /// Border row, eliminated chain column: chain, (border index, eliminated index).
    RowElim(usize, (u32, u32)),
    /// Border row, determined chain column: chain, (border index, determined index).
    RowDet(usize, (u32, u32)),
}

/// The chains an entry may be placed in: all of them, or one part's own ([`OwnChain`]).
trait Chains {
    fn chain(&self, ci: usize) -> Option<&Chain>;
}

impl Chains for [Chain] {
    #[inline(always)]
    fn chain(&self, ci: usize) -> Option<&Chain> {
        self.get(ci)
    }
}

/// Chain `.0` only.
struct OwnChain<'a>(usize, &'a Chain);

impl Chains for OwnChain<'_> {
    #[inline(always)]
    fn chain(&self, ci: usize) -> Option<&Chain> {
        (ci == self.0).then_some(self.1)
    }
}

impl Place {
    /// The chain of a place other than a border one.
    #[inline(always)]
    fn chain(self) -> usize {
        match self {
            Place::Border(_) => usize::MAX,
            Place::Block(ci, _)
            | Place::Fold(ci, _, _)
            | Place::Diag(ci, _)
            | Place::Elim(ci, _)
            | Place::ElimDet(ci, _)
            | Place::DetBlock(ci, _)
            | Place::LastRow(ci, _)
            | Place::LastDiag(ci, _)
            | Place::Col(ci, _)
            | Place::Row(ci, _)
            | Place::RowElim(ci, _)
            | Place::RowDet(ci, _) => ci,
        }
    }
}

/// Where entry `(r, c)` goes (`rows` and `cols` the owners of rows and of columns), or why
/// it cannot be in a matrix of this structure.
#[inline(always)]
fn locate<C: Chains + ?Sized>(
    (rows, cols): (&[Owner], &[Owner]),
    chains: &C,
    nb: usize,
    r: usize,
    c: usize,
) -> Result<Place, LinearError> {
    let (Some(&or), Some(&oc)) = (rows.get(r), cols.get(c)) else {
        return Err(LinearError::Symbolic(format!(
            "entry ({r}, {c}) lies outside the matrix ({})",
            cols.len()
        )));
    };
    let outside = |why: &str| {
        LinearError::Symbolic(format!(
            "entry ({r}, {c}) lies outside the declared structure: {why}"
        ))
    };
    Ok(match (or.chain == BORDER, oc.chain == BORDER) {
        (true, true) => Place::Border(oc.pos as usize * nb + or.pos as usize),
        (false, true) => {
            if or.kind != Kind::Kept {
                return Err(outside("a row other than a kept one on a border column"));
            }
            Place::Col(or.chain as usize, (or.pos, oc.pos))
        }
        (true, false) => {
            let key = (or.pos, oc.pos);
            match oc.kind {
                Kind::Kept => Place::Row(oc.chain as usize, key),
                Kind::Elim => Place::RowElim(oc.chain as usize, key),
                Kind::Det => Place::RowDet(oc.chain as usize, key),
                Kind::Last => return Err(outside("a last column on a border row")),
            }
        }
        (false, false) => {
            let (gr, gc) = (or.group as usize, oc.group as usize);
            if or.chain != oc.chain || gr.abs_diff(gc) > 1 {
                return Err(outside(&format!(
                    "it couples chain {} group {gr} to chain {} group {gc}",
                    or.chain, oc.chain
                )));
            }
            let ci = or.chain as usize;
            let Some(ch) = chains.chain(ci) else {
                return Err(outside("its chain is another part's"));
            };
            let (i, j) = (or.local as usize, oc.local as usize);
            let p = gc + 1 - gr;
            match (or.kind, oc.kind) {
                (Kind::Kept, Kind::Kept) => {
                    let gi = &ch.gi[gr];
                    Place::Block(ci, gi.off[p] + j * gi.rows + i)
                }
                (Kind::Kept, Kind::Elim) => Place::Fold(ci, 3 * gr + p, j * ch.gi[gr].rows + i),
                (Kind::Kept, Kind::Det) => {
                    let ne = ch.es[gc + 1] - ch.es[gc];
                    Place::Fold(ci, 3 * gr + p, (ne + j) * ch.gi[gr].rows + i)
                }
                (Kind::Elim, Kind::Elim) if r == c => Place::Diag(ci, or.pos as usize),
                (Kind::Elim, Kind::Kept | Kind::Det) if gr != gc => {
                    return Err(outside("an eliminated row outside its group"));
                }
                (Kind::Elim, Kind::Kept) => Place::Elim(ci, (or.pos, oc.pos)),
                (Kind::Elim, Kind::Det) => Place::ElimDet(ci, (or.pos, oc.pos)),
                (Kind::Elim, _) => {
                    return Err(outside("an eliminated row on another eliminated column"));
                }
                (Kind::Det, Kind::Det) if gr == gc => {
                    let nd = ch.ds[gr + 1] - ch.ds[gr];
                    Place::DetBlock(ci, ch.dd_off[gr] + j * nd + i)
                }
                (Kind::Det, _) => {
                    return Err(outside(
                        "a determined row off its group's determined columns",
                    ));
                }
                (Kind::Last, Kind::Last) if or.pos == oc.pos => {
                    Place::LastDiag(ci, or.pos as usize)
                }
                (Kind::Last, Kind::Last) | (_, Kind::Last) => {
                    return Err(outside("a last column on a row other than its own"));
                }
                (Kind::Last, kind) => Place::LastRow(
                    ci,
                    ch.lr_off[or.pos as usize] + ch.window_offset(gr, gc, kind) + j,
                ),
            }
        }
    })
}

/// Where entries `(r, c0)` and `(r, c1)` go: two columns of one row, as a stage's `d/dz`
/// entry gives on both stages' columns. When both columns belong to the same group and kind,
/// the second entry's place is the first's shifted, without a second search.
#[inline(always)]
fn locate_pair<C: Chains + ?Sized>(
    (rows, cols): (&[Owner], &[Owner]),
    chains: &C,
    nb: usize,
    r: usize,
    c0: usize,
    c1: usize,
) -> Result<(Place, Place), LinearError> {
    let p0 = locate((rows, cols), chains, nb, r, c0)?;
    if let (Some(o0), Some(o1)) = (cols.get(c0), cols.get(c1))
        && o0.chain == o1.chain
        && o0.group == o1.group
        && o0.kind == o1.kind
    {
        let step = (o1.pos as usize).wrapping_sub(o0.pos as usize);
        // Column `j` of a block starts at `j * rows`: the two entries lie `pos1 - pos0`
        // columns apart; in a last row's window, `pos1 - pos0` entries. (Border columns and
        // the other rows are placed otherwise.)
        let shift = |ci: usize| {
            let rows = chains
                .chain(ci)
                .map_or(0, |ch| ch.gi[rows[r].group as usize].rows);
            step.wrapping_mul(rows)
        };
        match p0 {
            Place::Block(ci, off) => {
                return Ok((p0, Place::Block(ci, off.wrapping_add(shift(ci)))));
            }
            Place::Fold(ci, b, off) => {
                return Ok((p0, Place::Fold(ci, b, off.wrapping_add(shift(ci)))));
            }
            Place::LastRow(ci, off) => {
                return Ok((p0, Place::LastRow(ci, off.wrapping_add(step))));
            }
            _ => {}
        }
    }
    Ok((p0, locate((rows, cols), chains, nb, r, c1)?))
}

#[derive(Default)]
struct Chain {
    /// Kept unknowns (Newton indices) in chain order; group `g`'s are `kept[ks[g]..ks[g + 1]]`.
    kept: Vec<usize>,
    ks: Vec<usize>,
    /// Eliminated unknowns; group `g`'s are `elim[es[g]..es[g + 1]]`.
    elim: Vec<usize>,
    es: Vec<usize>,
    /// Per group `g`: offsets in `a` of its block to the left (group `g - 1`'s columns), its
    /// diagonal block and its block to the right (group `g + 1`'s columns), and its size; the
    /// blocks column-major over kept unknowns. Assembled values, then the factors: `D` by
    /// the LU of its Schur update `D'`, the right blocks by `D'^-1 Up`; the left blocks stay.
    gi: Vec<GroupInfo>,
    a: Vec<f64>,
    /// Fold blocks: kept rows of group `g` x eliminated, then determined columns of group
    /// `g - 1 + p` at `f_off[3 g + p]` (`NONE`: no entries), column-major; the eliminated
    /// columns scaled by their rows' diagonals once factorised.
    f_off: Vec<usize>,
    f: Vec<f64>,
    /// Eliminated rows: diagonal, and their kept entries sorted by row
    /// (`c_start[e]..c_start[e + 1]`, chain-local kept column).
    e_diag: Vec<f64>,
    c_start: Vec<usize>,
    c_col: Vec<u32>,
    c_val: Vec<f64>,
    /// Kept chain rows x border columns: `(column of W, border column)` and values.
    col_idx: Vec<(u32, u32)>,
    col_val: Vec<f64>,
    /// Border rows x kept chain columns: `(border row, local column)` and values (after the
    /// fold of the eliminated columns below).
    row_idx: Vec<(u32, u32)>,
    row_val: Vec<f64>,
    /// Border rows x eliminated chain columns: `(border row, eliminated index)`, values, and
    /// how they fold into `row_val`: `(rowe entry, c entry, row entry)`.
    rowe_idx: Vec<(u32, u32)>,
    rowe_val: Vec<f64>,
    rowe_fold: Vec<(u32, u32, u32)>,
    /// The indices of `col_idx`, `row_idx` and `rowe_idx` by their keys (their keys as
    /// first declared: `col_idx` then names W's columns).
    col_map: HashMap<(u32, u32), u32>,
    row_map: HashMap<(u32, u32), u32>,
    rowe_map: HashMap<(u32, u32), u32>,
    /// Kept chain rows that couple to border columns, and `W = A_cc^-1 E` with `E` their unit
    /// columns (column-major, one chain-length column each; `A_cb = E R`).
    w_rows: Vec<usize>,
    w: Vec<f64>,
    t: Vec<f64>,
    /// This chain's part of the border system: `A_bc W` (dense, border x border, column-major)
    /// when factorising, `A_bc y` when solving.
    schur: Vec<f64>,
    y: Vec<f64>,
    be: Vec<f64>,
    contrib: Vec<f64>,
    tmp: Vec<f64>,
    /// Row pivots of the diagonal blocks' LUs, per kept unknown.
    piv: Vec<u32>,
    /// Determined unknowns (columns) and their rows; group `g`'s are `ds[g]..ds[g + 1]`.
    det: Vec<usize>,
    det_rows: Vec<usize>,
    ds: Vec<usize>,
    /// Per group, its determined rows on its determined columns (column-major at
    /// `dd_off[g]`), then their LU; its pivots.
    dd_off: Vec<usize>,
    dd: Vec<f64>,
    dpiv: Vec<u32>,
    /// Eliminated rows' entries on determined columns, sorted by row (`cd_start[e]..`).
    cd_start: Vec<usize>,
    cd_col: Vec<u32>,
    cd_val: Vec<f64>,
    /// Border rows x determined columns: `(border row, determined index)` and values.
    rowd_idx: Vec<(u32, u32)>,
    rowd_val: Vec<f64>,
    rowd_map: HashMap<(u32, u32), u32>,
    /// Last unknowns (columns) and their rows; group `g`'s are `ls[g]..ls[g + 1]`.
    last: Vec<usize>,
    last_rows: Vec<usize>,
    ls: Vec<usize>,
    /// Each last row's entries on its window (the kept, then the eliminated, then the
    /// determined unknowns of groups `g - 1 ..= g + 1`, each in chain order) at `lr_off[l]`,
    /// and on its own column.
    lr_off: Vec<usize>,
    lr: Vec<f64>,
    l_diag: Vec<f64>,
    /// A solve's determined unknowns, and the last rows' right-hand sides, then unknowns.
    xd: Vec<f64>,
    xl: Vec<f64>,
    /// `a`, `f` and `w` hold their factors rounded to single precision, in place (the first
    /// half of each list's storage, [`single_view`]), and the solves apply those.
    single: bool,
}

pub struct StructuredLu {
    n: usize,
    nb: usize,
    border: Vec<usize>,
    chains: Vec<Chain>,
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
    /// Chains whose rounded factors failed [`SINGLE_PRECISION_CHECK`] (solved in double
    /// precision instead), over all factorisations.
    pub single_rejected: u64,
    /// The general sparse LU that refused factorisations go to ([`Self::fall_back`]),
    /// analysed at the first; whether it holds the current factors; how many it took.
    sparse: Option<Box<SparseLu>>,
    on_sparse: bool,
    pub fallbacks: u64,
    /// Where each entry of a matrix went, in the order they were added ([`Slot`]): the model
    /// adds the same entries in the same order for one pattern, so the next matrices are
    /// added by replaying these places instead of locating each entry again.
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
    /// The recorded matrix's parts, where they can be added at once ([`Self::add_parts`]).
    parts: Option<PartTable>,
}

/// The parts of a recorded matrix (a stage's hub, then each tether, for both stages), where
/// each part's entries lie in the border and in one chain of its own: then they can be added
/// in parallel, each part into its chain, with its border entries kept and added afterwards
/// in the recorded order, which sums every entry as the serial adding does.
#[derive(Debug, Clone)]
struct PartTable {
    /// Parts a stage.
    count: usize,
    /// Where part `p` of stage `i` begins in `slots`: at `starts[i * count + p]`; and the end.
    starts: Vec<usize>,
    /// Each part's chain (none: only border entries).
    chain: Vec<Option<usize>>,
}

impl PartTable {
    /// The table of `slots` recorded with `marks`, if its parts are the stages' parts in
    /// order and each keeps to one chain of its own.
    fn new(marks: &[(usize, usize, usize)], slots: &[Slot], chains: usize) -> Option<Self> {
        let count = marks.len() / 2;
        let in_order = marks
            .iter()
            .enumerate()
            .all(|(q, &(i, p, _))| i == q / count.max(1) && p == q % count.max(1));
        if count == 0 || !marks.len().is_multiple_of(2) || !in_order || marks[0].2 != 0 {
            return None;
        }
        let mut starts: Vec<usize> = marks.iter().map(|m| m.2).collect();
        starts.push(slots.len());
        let mut chain = vec![None; count];
        let mut taken = vec![false; chains];
        for q in 0..2 * count {
            let p = q % count;
            for slot in &slots[starts[q]..starts[q + 1]] {
                let (list, ci, _) = slot.parts();
                if list == Slot::BORDER {
                    continue;
                }
                match chain[p] {
                    Some(c) if c == ci => {}
                    None if !std::mem::replace(&mut taken[ci], true) => chain[p] = Some(ci),
                    _ => return None,
                }
            }
        }
        Some(Self {
            count,
            starts,
            chain,
        })
    }
}

/// One part's entries of a matrix added in parallel ([`StructuredLu::add_parts`]): its
/// chain's entries straight into the chain, its border entries kept for later.
pub struct PartSink<'a> {
    part: usize,
    chain: Option<(usize, &'a mut Chain)>,
    slots: &'a [Slot],
    table: &'a PartTable,
    stages: Stages,
    at: usize,
    end: usize,
    border: StageBorders,
    /// The entries were not the recorded matrix's.
    mismatch: bool,
}

impl PartSink<'_> {
    /// The entries of this part of stage `stage` come next.
    pub fn begin_part(&mut self, stage: usize, part: usize) {
        if self.at != self.end || !self.stages.begin(self.part, stage, part) {
            self.mismatch = true;
            return;
        }
        let q = stage * self.table.count + part;
        (self.at, self.end) = (self.table.starts[q], self.table.starts[q + 1]);
    }

    fn mismatched(&mut self) -> LinearError {
        self.mismatch = true;
        LinearError::Symbolic("not the recorded matrix".into())
    }

    #[inline]
    pub fn add(&mut self, r: usize, c: usize, v: f64) -> Result<(), LinearError> {
        finite(r, c, v)?;
        if self.mismatch || self.at >= self.end {
            return Err(self.mismatched());
        }
        let (list, ci, off) = self.slots[self.at].parts();
        self.at += 1;
        if list == Slot::BORDER {
            self.border[self.stages.stage].push((off, v));
            return Ok(());
        }
        match &mut self.chain {
            Some((c, ch)) if *c == ci => match chain_entry(ch, list, off) {
                Some(e) => {
                    *e += v;
                    Ok(())
                }
                None => Err(self.mismatched()),
            },
            _ => Err(self.mismatched()),
        }
    }

    #[inline]
    pub fn add_pair(
        &mut self,
        r: usize,
        (c0, v0): (usize, f64),
        (c1, v1): (usize, f64),
    ) -> Result<(), LinearError> {
        self.add(r, c0, v0)?;
        self.add(r, c1, v1)
    }
}

/// The entry at `off` of chain list `list` ([`Slot`]).
#[inline(always)]
fn chain_entry(ch: &mut Chain, list: u64, off: usize) -> Option<&mut f64> {
    match list {
        Slot::A => ch.a.get_mut(off),
        Slot::F => ch.f.get_mut(off),
        Slot::E_DIAG => ch.e_diag.get_mut(off),
        Slot::C_VAL => ch.c_val.get_mut(off),
        Slot::CD_VAL => ch.cd_val.get_mut(off),
        Slot::COL_VAL => ch.col_val.get_mut(off),
        Slot::ROW_VAL => ch.row_val.get_mut(off),
        Slot::ROWE_VAL => ch.rowe_val.get_mut(off),
        Slot::ROWD_VAL => ch.rowd_val.get_mut(off),
        Slot::DD => ch.dd.get_mut(off),
        Slot::LR => ch.lr.get_mut(off),
        Slot::L_DIAG => ch.l_diag.get_mut(off),
        _ => None,
    }
}

/// An entry's place in the storage: which list ([`Slot::BORDER`] .. [`Slot::L_DIAG`]) in
/// its top 4 bits, the chain in the next 20 and the offset in the low 40.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Slot(u64);

impl Slot {
    const BORDER: u64 = 0;
    const A: u64 = 1;
    const F: u64 = 2;
    const E_DIAG: u64 = 3;
    const C_VAL: u64 = 4;
    const CD_VAL: u64 = 5;
    const COL_VAL: u64 = 6;
    const ROW_VAL: u64 = 7;
    const ROWE_VAL: u64 = 8;
    const ROWD_VAL: u64 = 9;
    const DD: u64 = 10;
    const LR: u64 = 11;
    const L_DIAG: u64 = 12;

    /// `None` where a chain or offset does not fit (no such sail is stored here).
    fn new(list: u64, chain: usize, off: usize) -> Option<Self> {
        (chain < 1 << 20 && off < 1 << 40)
            .then_some(Self(list << 60 | (chain as u64) << 40 | off as u64))
    }

    fn parts(self) -> (u64, usize, usize) {
        (
            self.0 >> 60,
            ((self.0 >> 40) & ((1 << 20) - 1)) as usize,
            (self.0 & ((1 << 40) - 1)) as usize,
        )
    }
}

/// At most this many places are recorded (8 bytes each): on the largest sails, refreshed
/// rarely, the record would outweigh the storage it speeds up.
const MAX_SLOTS: usize = 1 << 22;

/// `len` zeros written into fresh memory. (`vec![0.0; len]` takes pages the kernel has
/// not yet given: the first `+=` on one reads it, which maps the shared zero page, and its
/// write then faults again to copy it. Written first, each page faults once.)
fn written_zeros(len: usize) -> Vec<f64> {
    let mut v = Vec::with_capacity(len);
    super::advise_huge_pages(&v);
    v.resize(len, 0.0);
    v
}

/// A vector that chains write in parallel, each only its own unknowns' entries.
struct Disjoint(*mut f64, usize);
// SAFETY: shared only by `StructuredLu::solve` among chains that write disjoint entries.
unsafe impl Sync for Disjoint {}

/// A stored factor entry: double, or rounded to single ([`FactorPrecision`]).
trait Factor: Copy + Into<f64> + Send + Sync {}
impl Factor for f64 {}
impl Factor for f32 {}
impl Factor for ViaSingle {}

/// A double read as if it had been stored in single precision: a solve through these gives
/// the bits of the same solve with the rounded factors, without storing them.
#[derive(Clone, Copy)]
#[repr(transparent)]
struct ViaSingle(f64);

impl From<ViaSingle> for f64 {
    #[inline(always)]
    fn from(x: ViaSingle) -> f64 {
        f64::from(x.0 as f32)
    }
}

/// `v`'s entries read as [`ViaSingle`].
fn via_single(v: &[f64]) -> &[ViaSingle] {
    // SAFETY: `ViaSingle` is a transparent wrapper of `f64`.
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<ViaSingle>(), v.len()) }
}

/// Round `v` to single precision in place: entry `i` goes to bytes `4i..4i + 4` of its
/// storage, read back by [`single_view`]. Ascending, every double is read before a single
/// is written over its bytes (entry `i >= 1` starts at byte `8i >= 4i + 4`). No new memory
/// (a copy's fresh pages fault in one by one: 8 ms of a 15 ms factorisation at 4 x 1,000).
fn round_in_place(v: &mut [f64]) {
    let p = v.as_mut_ptr();
    let q = p.cast::<f32>();
    for i in 0..v.len() {
        // SAFETY: `i < len`: both accesses lie inside `v`; the read of double `i` comes
        // before any write to its bytes, and raw pointers carry no aliasing promise.
        unsafe {
            let x = p.add(i).read();
            q.add(i).write(x as f32);
        }
    }
}

/// The singles [`round_in_place`] left in `v`.
fn single_view(v: &[f64]) -> &[f32] {
    // SAFETY: `v`'s storage holds `8 len` bytes, of which the first `4 len` are read as
    // `len` singles (any bits are a valid `f32`, and `f64` alignment covers `f32`'s).
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<f32>(), v.len()) }
}

/// `LU = P A` in place (column-major `n x n`), partial pivoting. `Err(k)`: the pivot at `k`
/// is not above `tiny` (zero for `tiny = 0`).
fn lu_factor(a: &mut [f64], n: usize, piv: &mut [u32], tiny: f64) -> Result<(), usize> {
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
        // `!(best > tiny)` also catches NaN.
        if best.partial_cmp(&tiny) != Some(std::cmp::Ordering::Greater) {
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

/// `x <- A^-1 x` with the factors of [`lu_factor`]. The sizes of a sail's groups get loops
/// of fixed length (unrolled, in registers); measured 1.5x faster than the general loop.
fn lu_solve<T: Factor>(a: &[T], n: usize, piv: &[u32], x: &mut [f64]) {
    match n {
        2 => lu_solve_n::<2, T>(a, piv, x),
        6 => lu_solve_n::<6, T>(a, piv, x),
        10 => lu_solve_n::<10, T>(a, piv, x),
        12 => lu_solve_n::<12, T>(a, piv, x),
        16 => lu_solve_n::<16, T>(a, piv, x),
        _ => lu_solve_any(a, n, piv, x),
    }
}

fn lu_solve_n<const N: usize, T: Factor>(a: &[T], piv: &[u32], x: &mut [f64]) {
    let a = &a[..N * N];
    let mut v: [f64; N] = x[..N].try_into().expect("block size");
    for k in 0..N {
        v.swap(k, piv[k] as usize);
    }
    for k in 0..N {
        let f = v[k];
        for i in k + 1..N {
            v[i] -= a[k * N + i].into() * f;
        }
    }
    for k in (0..N).rev() {
        v[k] /= a[k * N + k].into();
        let f = v[k];
        for i in 0..k {
            v[i] -= a[k * N + i].into() * f;
        }
    }
    x[..N].copy_from_slice(&v);
}

/// [`lu_solve`] of each column of `x` (consecutive columns of length `n`). For the sizes of
/// a sail's groups two columns at a time, each with exactly the operations it gets alone:
/// the factors are read once for both, and the two columns' sums run side by side.
fn lu_solve_columns(a: &[f64], n: usize, piv: &[u32], x: &mut [f64]) {
    let mut it = x.chunks_exact_mut(2 * n);
    for c in &mut it {
        let (x, y) = c.split_at_mut(n);
        lu_solve_2(a, n, piv, x, y);
    }
    for c in it.into_remainder().chunks_exact_mut(n) {
        lu_solve(a, n, piv, c);
    }
}

/// [`lu_solve`] of `x` and of `y`.
fn lu_solve_2(a: &[f64], n: usize, piv: &[u32], x: &mut [f64], y: &mut [f64]) {
    match n {
        6 => lu_solve_n2::<6>(a, piv, x, y),
        10 => lu_solve_n2::<10>(a, piv, x, y),
        12 => lu_solve_n2::<12>(a, piv, x, y),
        16 => lu_solve_n2::<16>(a, piv, x, y),
        _ => {
            lu_solve_any(a, n, piv, x);
            lu_solve_any(a, n, piv, y);
        }
    }
}

/// [`lu_solve_n`] of two columns side by side.
fn lu_solve_n2<const N: usize>(a: &[f64], piv: &[u32], x: &mut [f64], y: &mut [f64]) {
    let a = &a[..N * N];
    let mut v: [f64; N] = x[..N].try_into().expect("block size");
    let mut w: [f64; N] = y[..N].try_into().expect("block size");
    for k in 0..N {
        v.swap(k, piv[k] as usize);
        w.swap(k, piv[k] as usize);
    }
    for k in 0..N {
        let (f, g) = (v[k], w[k]);
        for i in k + 1..N {
            v[i] -= a[k * N + i] * f;
            w[i] -= a[k * N + i] * g;
        }
    }
    for k in (0..N).rev() {
        v[k] /= a[k * N + k];
        w[k] /= a[k * N + k];
        let (f, g) = (v[k], w[k]);
        for i in 0..k {
            v[i] -= a[k * N + i] * f;
            w[i] -= a[k * N + i] * g;
        }
    }
    x[..N].copy_from_slice(&v);
    y[..N].copy_from_slice(&w);
}

fn lu_solve_any<T: Factor>(a: &[T], n: usize, piv: &[u32], x: &mut [f64]) {
    for k in 0..n {
        x.swap(k, piv[k] as usize);
    }
    for k in 0..n {
        let f = x[k];
        if f != 0.0 {
            for (xi, &l) in x[k + 1..n].iter_mut().zip(&a[k * n + k + 1..(k + 1) * n]) {
                *xi -= l.into() * f;
            }
        }
    }
    for k in (0..n).rev() {
        x[k] /= a[k * n + k].into();
        let f = x[k];
        if f != 0.0 {
            for (xi, &u) in x[..k].iter_mut().zip(&a[k * n..k * n + k]) {
                *xi -= u.into() * f;
            }
        }
    }
}

/// `y <- y - A x`, `A` column-major `y.len() x x.len()` (fixed-length loops for the sizes of
/// a sail's groups, as in [`lu_solve`]).
fn sub_matvec<T: Factor>(y: &mut [f64], a: &[T], x: &[f64]) {
    match y.len() {
        6 => sub_matvec_n::<6, T>(y, a, x),
        8 => sub_matvec_n::<8, T>(y, a, x),
        10 => sub_matvec_n::<10, T>(y, a, x),
        12 => sub_matvec_n::<12, T>(y, a, x),
        16 => sub_matvec_n::<16, T>(y, a, x),
        _ => sub_matvec_any(y, a, x),
    }
}

fn sub_matvec_n<const R: usize, T: Factor>(y: &mut [f64], a: &[T], x: &[f64]) {
    let mut acc: [f64; R] = y[..R].try_into().expect("block size");
    for (col, &f) in a[..R * x.len()].chunks_exact(R).zip(x) {
        for i in 0..R {
            acc[i] -= col[i].into() * f;
        }
    }
    y[..R].copy_from_slice(&acc);
}

fn sub_matvec_any<T: Factor>(y: &mut [f64], a: &[T], x: &[f64]) {
    let r = y.len();
    for (j, &f) in x.iter().enumerate() {
        if f != 0.0 {
            for (yi, &aij) in y.iter_mut().zip(&a[j * r..(j + 1) * r]) {
                *yi -= aij.into() * f;
            }
        }
    }
}

/// `y <- y - W t`, `W` column-major with `t.len()` columns of `y.len()`.
fn sub_columns<T: Factor>(y: &mut [f64], w: &[T], t: &[f64]) {
    let n = y.len();
    for (k, &f) in t.iter().enumerate() {
        if f != 0.0 {
            for (yi, &wi) in y.iter_mut().zip(&w[k * n..(k + 1) * n]) {
                *yi -= wi.into() * f;
            }
        }
    }
}

impl Chain {
    fn groups(&self) -> usize {
        self.ks.len() - 1
    }

    /// Unknowns of group `g` of all kinds but last.
    fn full(&self, g: usize) -> usize {
        (self.ks[g + 1] - self.ks[g])
            + (self.es[g + 1] - self.es[g])
            + (self.ds[g + 1] - self.ds[g])
    }

    /// Groups of the window of a last row of group `g`.
    fn window(&self, g: usize) -> std::ops::Range<usize> {
        g.saturating_sub(1)..(g + 2).min(self.groups())
    }

    /// Where the unknowns of kind `kind` of group `gc` start in the window of a last row of
    /// group `gr`.
    #[inline(always)]
    fn window_offset(&self, gr: usize, gc: usize, kind: Kind) -> usize {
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
    fn size(&self, g: usize) -> usize {
        self.ks[g + 1] - self.ks[g]
    }

    /// Block of kept rows of group `gr` on the kept columns of group `gr - 1 + p`.
    fn block_off(&self, gr: usize, p: usize) -> usize {
        self.gi[gr].off[p]
    }

    /// Condense the eliminated unknowns, block-tridiagonal factorisation, then `W` and this
    /// chain's Schur contribution; with `single`, then [`Self::try_single`]. `Ok(false)`: the
    /// rounded factors failed their check.
    fn factor(&mut self, nb: usize, single: bool) -> Result<bool, String> {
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
        // Kept rows: J_KK -= (J_KE / d) C, one fold block at a time.
        for gr in 0..ng {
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
        for g in 0..ng {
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
        self.solve_columns(&mut w, &g0);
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
            // The columns' solves two at a time (each as alone), after their updates.
            let mut waiting: Option<&mut [f64]> = None;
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
                match waiting.take() {
                    Some(prev) => lu_solve_2(dg, s, piv, prev, yg),
                    None => waiting = Some(yg),
                }
            }
            if let Some(prev) = waiting {
                lu_solve(dg, s, piv, prev);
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
    fn factor_bytes(&self) -> usize {
        8 * (self.a.len() + self.f.len() + self.kept.len() * self.w_rows.len() + self.lr.len())
    }

    /// First half of a solve: fold the eliminated rows' right-hand sides into the kept rows,
    /// `y = A_cc^-1 r_c` and `contrib = A_bc y` (with the border rows' fold).
    fn forward(&mut self, rhs: &[f64], nb: usize) {
        let single = self.single;
        let mut y = std::mem::take(&mut self.y);
        y.clear();
        y.extend(self.kept.iter().map(|&i| rhs[i]));
        self.be.clear();
        self.be.extend(self.elim.iter().map(|&i| rhs[i]));
        self.xd.clear();
        self.xd.extend(self.det_rows.iter().map(|&i| rhs[i]));
        self.xl.clear();
        self.xl.extend(self.last_rows.iter().map(|&i| rhs[i]));
        // Group by group: the determined unknowns from their rows, then the eliminated
        // rows' right-hand sides less their determined terms.
        if !self.det.is_empty() {
            for g in 0..self.groups() {
                let (d0, nd) = (self.ds[g], self.ds[g + 1] - self.ds[g]);
                if nd > 0 {
                    let off = self.dd_off[g];
                    let xd = &mut self.xd[d0..d0 + nd];
                    lu_solve(
                        &self.dd[off..off + nd * nd],
                        nd,
                        &self.dpiv[d0..d0 + nd],
                        xd,
                    );
                }
                let be = &mut self.be[self.es[g]..self.es[g + 1]];
                for (e, b) in (self.es[g]..).zip(be.iter_mut()) {
                    for ci in self.cd_start[e]..self.cd_start[e + 1] {
                        *b -= self.cd_val[ci] * self.xd[self.cd_col[ci] as usize];
                    }
                }
            }
        }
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
                let be = &self.be[self.es[g]..self.es[g + 1]];
                let xd = &self.xd[self.ds[g]..self.ds[g + 1]];
                let (mid, end) = (off + kr * be.len(), off + kr * (be.len() + xd.len()));
                let yk = &mut y[k0..k0 + kr];
                if single {
                    let f = single_view(&self.f);
                    sub_matvec(yk, &f[off..mid], be);
                    if !xd.is_empty() {
                        sub_matvec(yk, &f[mid..end], xd);
                    }
                } else {
                    sub_matvec(yk, &self.f[off..mid], be);
                    if !xd.is_empty() {
                        sub_matvec(yk, &self.f[mid..end], xd);
                    }
                }
            }
        }
        self.contrib.clear();
        self.contrib.resize(nb, 0.0);
        for (&(br, u), &v) in self.rowe_idx.iter().zip(&self.rowe_val) {
            let u = u as usize;
            self.contrib[br as usize] += v * (self.be[u] / self.e_diag[u]);
        }
        for (&(br, d), &v) in self.rowd_idx.iter().zip(&self.rowd_val) {
            self.contrib[br as usize] += v * self.xd[d as usize];
        }
        if single {
            self.solve_from(single_view(&self.a), &mut y, 0);
        } else {
            self.solve_from(&self.a, &mut y, 0);
        }
        for (&(br, lc), &v) in self.row_idx.iter().zip(&self.row_val) {
            self.contrib[br as usize] += v * y[lc as usize];
        }
        self.y = y;
    }

    /// Second half: `y -= W R x_b`, then the eliminated unknowns from their rows.
    /// Write the chain's unknowns of the last solve into `out` at their places.
    ///
    /// # Safety
    /// No other thread may touch the entries of this chain's unknowns meanwhile.
    unsafe fn put_solution(&self, out: &Disjoint) {
        let put = |i: usize, v: f64| {
            assert!(i < out.1);
            // SAFETY: in bounds (asserted); the caller keeps the entry to this thread.
            unsafe { *out.0.add(i) = v };
        };
        for (&i, &y) in self.kept.iter().zip(&self.y) {
            put(i, y);
        }
        for (&i, &x) in self.elim.iter().zip(&self.be) {
            put(i, x);
        }
        for (&i, &x) in self.det.iter().zip(&self.xd) {
            put(i, x);
        }
        for (&i, &x) in self.last.iter().zip(&self.xl) {
            put(i, x);
        }
    }

    fn backward(&mut self, xb: &[f64]) {
        let single = self.single;
        self.t.clear();
        self.t.resize(self.w_rows.len(), 0.0);
        for (&(k, bc), &v) in self.col_idx.iter().zip(&self.col_val) {
            self.t[k as usize] += v * xb[bc as usize];
        }
        if single {
            sub_columns(&mut self.y, single_view(&self.w), &self.t);
        } else {
            sub_columns(&mut self.y, &self.w, &self.t);
        }
        for e in 0..self.elim.len() {
            self.be[e] = self.eliminated(e, self.be[e]);
        }
        // Then the last unknowns, each from its row.
        for g in 0..self.groups() {
            self.last_rows(g);
        }
    }

    /// Eliminated unknown `e` from its row, whose right-hand side is `b`.
    #[inline(always)]
    fn eliminated(&self, e: usize, b: f64) -> f64 {
        let mut v = b;
        for ci in self.c_start[e]..self.c_start[e + 1] {
            v -= self.c_val[ci] * self.y[self.c_col[ci] as usize];
        }
        v / self.e_diag[e]
    }

    /// Group `g`'s last unknowns: each its row's dot product with the kept, eliminated and
    /// determined unknowns of its window (three slices of the chain's lists).
    fn last_rows(&mut self, g: usize) {
        let std::ops::Range { start: h0, end: h1 } = self.window(g);
        let xk = &self.y[self.ks[h0]..self.ks[h1]];
        let xe = &self.be[self.es[h0]..self.es[h1]];
        let xd = &self.xd[self.ds[h0]..self.ds[h1]];
        let width = xk.len() + xe.len() + xd.len();
        for l in self.ls[g]..self.ls[g + 1] {
            let off = self.lr_off[l];
            let v = if self.single {
                row_dot(&single_view(&self.lr)[off..off + width], (xk, xe, xd))
            } else {
                row_dot(&self.lr[off..off + width], (xk, xe, xd))
            };
            self.xl[l] = (self.xl[l] - v) / self.l_diag[l];
        }
    }
}

/// The largest `|v|` of `v` (0 for none).
fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

/// A last row's window `row` times its three slices of unknowns.
fn row_dot<T: Factor>(row: &[T], (xk, xe, xd): (&[f64], &[f64], &[f64])) -> f64 {
    let (rk, rest) = row.split_at(xk.len());
    let (re, rd) = rest.split_at(xe.len());
    dot(rk, xk) + dot(re, xe) + dot(rd, xd)
}

/// `a . b` in four interleaved partial sums (a sequential sum waits on each add).
fn dot<T: Factor>(a: &[T], b: &[f64]) -> f64 {
    let mut s = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(&x, y)| x.into() * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for i in 0..4 {
            s[i] += x[i].into() * y[i];
        }
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

/// An entry's value must be finite: a NaN or infinity would spread through the factors.
#[inline(always)]
fn finite(r: usize, c: usize, v: f64) -> Result<(), LinearError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(LinearError::Numeric(format!("non-finite entry ({r}, {c})")))
    }
}

/// A [`StructuredLu`] being analysed on the first matrix of its pattern: the entries are
/// added one by one ([`Analysis::add`]), which lays out the storage as they come, then
/// [`Analysis::finish`] completes the sparse lists. The pattern is that of the entries
/// added; later matrices must stay within it ([`StructuredLu::add`]).
pub struct Analysis {
    lu: StructuredLu,
    /// Per chain: the eliminated rows' entries on kept columns, `(eliminated, kept)`, and
    /// their values, repeats included, in the order added.
    elim_entries: Vec<Vec<((u32, u32), f64)>>,
    /// The same for their entries on determined columns, `(eliminated, determined)`.
    elim_det_entries: Vec<Vec<((u32, u32), f64)>>,
}

/// Entries `((row, column), value)` of `rows` rows as sorted rows: each row's start, the
/// columns and the values, repeats summed in the order they were added (a stable sort).
fn rows_of(rows: usize, mut entries: Vec<((u32, u32), f64)>) -> (Vec<usize>, Vec<u32>, Vec<f64>) {
    entries.sort_by_key(|&(key, _)| key);
    let mut start = vec![0; rows + 1];
    let mut col = Vec::with_capacity(entries.len());
    let mut val: Vec<f64> = Vec::with_capacity(entries.len());
    let mut last = None;
    for &((e, kc), v) in &entries {
        if last != Some((e, kc)) {
            last = Some((e, kc));
            start[e as usize + 1] += 1;
            col.push(kc);
            val.push(0.0);
        }
        *val.last_mut().expect("pushed above") += v;
    }
    for e in 0..rows {
        start[e + 1] += start[e];
    }
    (start, col, val)
}

/// Index of `key` in `list` (its value in `vals`), appended if new.
fn intern(
    map: &mut HashMap<(u32, u32), u32>,
    list: &mut Vec<(u32, u32)>,
    vals: &mut Vec<f64>,
    key: (u32, u32),
) -> usize {
    *map.entry(key).or_insert_with(|| {
        list.push(key);
        vals.push(0.0);
        (list.len() - 1) as u32
    }) as usize
}

type Entries = Vec<((u32, u32), f64)>;

/// A part's border entries of each stage, `(place in s0, value)` in the order added.
type StageBorders = [Vec<(usize, f64)>; 2];

/// A part's places of each stage, in the order added.
type StageSlots = [Vec<Slot>; 2];

/// Add `v` at a chain's `place` (any but a border one), into that chain's storage and its
/// eliminated rows' entries, laying out the storage it needs on first use.
#[inline(always)]
fn put_chain((ch, elim, det): (&mut Chain, &mut Entries, &mut Entries), place: Place, v: f64) {
    match place {
        Place::Border(_) => unreachable!("a border place in a chain"),
        Place::Block(_, off) => ch.a[off] += v,
        Place::Diag(_, e) => ch.e_diag[e] += v,
        Place::Fold(_, b, off) => {
            if ch.f_off[b] == NONE {
                let (gr, g) = (b / 3, b / 3 + b % 3 - 1);
                ch.f_off[b] = ch.f.len();
                let len = ch.size(gr) * (ch.es[g + 1] - ch.es[g] + ch.ds[g + 1] - ch.ds[g]);
                ch.f.resize(ch.f.len() + len, 0.0);
            }
            ch.f[ch.f_off[b] + off] += v;
        }
        Place::Col(_, key) => {
            let i = intern(&mut ch.col_map, &mut ch.col_idx, &mut ch.col_val, key);
            ch.col_val[i] += v;
        }
        Place::Row(_, key) => {
            let i = intern(&mut ch.row_map, &mut ch.row_idx, &mut ch.row_val, key);
            ch.row_val[i] += v;
        }
        Place::RowElim(_, key) => {
            let i = intern(&mut ch.rowe_map, &mut ch.rowe_idx, &mut ch.rowe_val, key);
            ch.rowe_val[i] += v;
        }
        Place::Elim(_, key) => elim.push((key, v)),
        Place::ElimDet(_, key) => det.push((key, v)),
        Place::DetBlock(_, off) => ch.dd[off] += v,
        Place::LastRow(_, off) => ch.lr[off] += v,
        Place::LastDiag(_, l) => ch.l_diag[l] += v,
        Place::RowDet(_, key) => {
            let i = intern(&mut ch.rowd_map, &mut ch.rowd_idx, &mut ch.rowd_val, key);
            ch.rowd_val[i] += v;
        }
    }
}

/// The storage place of `place`, the place of entry `(r, c)`, in `chains`.
#[inline(always)]
fn slot_of<C: Chains + ?Sized>(
    chains: &C,
    place: Place,
    r: usize,
    c: usize,
) -> Result<Slot, LinearError> {
    let missing =
        || LinearError::Symbolic(format!("entry ({r}, {c}) is not in the analysed pattern"));
    if let Place::Border(off) = place {
        return Slot::new(Slot::BORDER, 0, off).ok_or_else(missing);
    }
    let ci = place.chain();
    let ch = chains.chain(ci).ok_or_else(missing)?;
    let interned = |map: &HashMap<(u32, u32), u32>, key| {
        map.get(&key).map(|&i| i as usize).ok_or_else(missing)
    };
    // The `k`th entry of sorted row `e`'s columns `cols[start[e]..start[e + 1]]`.
    let sorted = |start: &[usize], cols: &[u32], e: u32, k: u32| {
        let (a, b) = (start[e as usize], start[e as usize + 1]);
        cols[a..b]
            .binary_search(&k)
            .map(|i| a + i)
            .map_err(|_| missing())
    };
    let (list, off) = match place {
        Place::Border(_) => unreachable!("returned above"),
        Place::Block(_, off) => (Slot::A, off),
        Place::Fold(_, b, off) => {
            if ch.f_off[b] == NONE {
                return Err(missing());
            }
            (Slot::F, ch.f_off[b] + off)
        }
        Place::Diag(_, e) => (Slot::E_DIAG, e),
        Place::Elim(_, (e, kc)) => (Slot::C_VAL, sorted(&ch.c_start, &ch.c_col, e, kc)?),
        Place::ElimDet(_, (e, d)) => (Slot::CD_VAL, sorted(&ch.cd_start, &ch.cd_col, e, d)?),
        Place::Col(_, key) => (Slot::COL_VAL, interned(&ch.col_map, key)?),
        Place::Row(_, key) => (Slot::ROW_VAL, interned(&ch.row_map, key)?),
        Place::RowElim(_, key) => (Slot::ROWE_VAL, interned(&ch.rowe_map, key)?),
        Place::RowDet(_, key) => (Slot::ROWD_VAL, interned(&ch.rowd_map, key)?),
        Place::DetBlock(_, off) => (Slot::DD, off),
        Place::LastRow(_, off) => (Slot::LR, off),
        Place::LastDiag(_, l) => (Slot::L_DIAG, l),
    };
    Slot::new(list, ci, off).ok_or_else(missing)
}

/// A chain's storage while parts are added in parallel, and the part that claimed it.
struct Claim<'a> {
    chain: &'a mut Chain,
    /// The analysis's entries of the eliminated rows (none once analysed).
    elim: Option<(&'a mut Entries, &'a mut Entries)>,
    by: Option<usize>,
}

/// One part's hold on its chain, among parts added in parallel: the chain is claimed by the
/// part's first entry in it, and an entry in any other chain, or in a chain another part
/// claimed, fails the part (the matrix is then added one entry at a time).
struct PartClaim<'s, 'a> {
    part: usize,
    owners: (&'s [Owner], &'s [Owner]),
    nb: usize,
    claims: &'s [Mutex<Claim<'a>>],
    own: Option<(usize, MutexGuard<'s, Claim<'a>>)>,
}

impl PartClaim<'_, '_> {
    /// Claim the chain of entry `(r, c)` (none for a border entry); `false` where it is not
    /// this part's to claim.
    fn claim(&mut self, r: usize, c: usize) -> bool {
        let (Some(or), Some(oc)) = (self.owners.0.get(r), self.owners.1.get(c)) else {
            return false;
        };
        let ci = match (or.chain, oc.chain) {
            (BORDER, BORDER) => return true,
            (BORDER, ci) | (ci, _) => ci as usize,
        };
        if let Some((own, _)) = &self.own {
            return *own == ci;
        }
        let Some(Ok(mut claim)) = self.claims.get(ci).map(Mutex::try_lock) else {
            return false;
        };
        if claim.by.is_some_and(|p| p != self.part) {
            return false;
        }
        claim.by = Some(self.part);
        self.own = Some((ci, claim));
        true
    }

    fn locate(&self, r: usize, c: usize) -> Result<Place, LinearError> {
        match &self.own {
            Some((ci, claim)) => locate(self.owners, &OwnChain(*ci, claim.chain), self.nb, r, c),
            None => locate(self.owners, &[][..], self.nb, r, c),
        }
    }

    fn locate_pair(&self, r: usize, c0: usize, c1: usize) -> Result<(Place, Place), LinearError> {
        match &self.own {
            Some((ci, claim)) => {
                locate_pair(self.owners, &OwnChain(*ci, claim.chain), self.nb, r, c0, c1)
            }
            None => locate_pair(self.owners, &[][..], self.nb, r, c0, c1),
        }
    }
}

/// The claims on `chains` (with the analysis's entry lists where analysing).
fn claims_of<'a>(
    chains: &'a mut [Chain],
    mut elim: Option<(&'a mut [Entries], &'a mut [Entries])>,
) -> Vec<Mutex<Claim<'a>>> {
    let mut lists = elim
        .as_mut()
        .map(|(e, d)| (std::mem::take(e).iter_mut(), std::mem::take(d).iter_mut()));
    chains
        .iter_mut()
        .map(|chain| {
            let elim = lists
                .as_mut()
                .and_then(|(e, d)| Some((e.next()?, d.next()?)));
            Mutex::new(Claim {
                chain,
                elim,
                by: None,
            })
        })
        .collect()
}

/// Which stages of a part were begun ([`PartSink::begin_part`], [`AnalysisSink::begin_part`],
/// [`LocatedSink::begin_part`]).
#[derive(Default)]
struct Stages {
    stage: usize,
    begun: [bool; 2],
}

impl Stages {
    /// Stage `stage` of part `part` of a sink for part `own`; `false` out of order.
    fn begin(&mut self, own: usize, stage: usize, part: usize) -> bool {
        // Stage 0 first: a chain sums its terms in stage order.
        let next = match self.begun {
            [false, false] => 0,
            [true, false] => 1,
            _ => 2,
        };
        if part != own || stage != next {
            return false;
        }
        self.begun[stage] = true;
        self.stage = stage;
        true
    }

    fn both(&self) -> bool {
        self.begun == [true; 2]
    }
}

fn strayed() -> LinearError {
    LinearError::Symbolic("a part outside its own chain".into())
}

/// One part's entries of the first matrix added in parallel ([`Analysis::add_parts`]): laid
/// out in the part's chain, its border entries kept for later.
pub struct AnalysisSink<'s, 'a> {
    claim: PartClaim<'s, 'a>,
    stages: Stages,
    border: StageBorders,
    failed: bool,
}

impl AnalysisSink<'_, '_> {
    /// The entries of this part of stage `stage` come next.
    pub fn begin_part(&mut self, stage: usize, part: usize) {
        self.failed |= !self.stages.begin(self.claim.part, stage, part);
    }

    /// `Err` (and the part failed) unless `ok`.
    fn check(&mut self, ok: Result<(), LinearError>) -> Result<(), LinearError> {
        self.failed |= ok.is_err();
        ok
    }

    fn put(&mut self, place: Place, v: f64) {
        match (place, &mut self.claim.own) {
            (Place::Border(off), _) => self.border[self.stages.stage].push((off, v)),
            (_, Some((_, claim))) => {
                let Claim { chain, elim, .. } = &mut **claim;
                match elim {
                    Some((elim, det)) => put_chain((chain, elim, det), place, v),
                    None => unreachable!("an analysis without its entry lists"),
                }
            }
            // `locate` places nothing in a chain not claimed.
            (_, None) => unreachable!("a chain place without a claimed chain"),
        }
    }

    /// `v` at `(r, c)` may be added: finite, and in this part's chain (claimed by its first
    /// entry there) or the border.
    #[inline(always)]
    fn admit(&mut self, r: usize, c: usize, v: f64) -> Result<(), LinearError> {
        self.check(finite(r, c, v))?;
        let claimed = self.claim.claim(r, c);
        self.check(if claimed { Ok(()) } else { Err(strayed()) })
    }

    #[inline]
    pub fn add(&mut self, r: usize, c: usize, v: f64) -> Result<(), LinearError> {
        self.admit(r, c, v)?;
        let place = self.claim.locate(r, c);
        let place = place.inspect_err(|_| self.failed = true)?;
        self.put(place, v);
        Ok(())
    }

    #[inline]
    pub fn add_pair(
        &mut self,
        r: usize,
        (c0, v0): (usize, f64),
        (c1, v1): (usize, f64),
    ) -> Result<(), LinearError> {
        self.admit(r, c0, v0)?;
        self.admit(r, c1, v1)?;
        let places = self.claim.locate_pair(r, c0, c1);
        let (p0, p1) = places.inspect_err(|_| self.failed = true)?;
        self.put(p0, v0);
        self.put(p1, v1);
        Ok(())
    }
}

/// One part's entries of a matrix of an analysed pattern added in parallel, each located
/// ([`StructuredLu::add_located_parts`]): into the part's chain, its border entries kept for
/// later, and its places recorded where the solver records them.
pub struct LocatedSink<'s, 'a> {
    claim: PartClaim<'s, 'a>,
    stages: Stages,
    border: StageBorders,
    /// Recording only.
    slots: Option<StageSlots>,
    failed: bool,
}

impl LocatedSink<'_, '_> {
    /// The entries of this part of stage `stage` come next.
    pub fn begin_part(&mut self, stage: usize, part: usize) {
        self.failed |= !self.stages.begin(self.claim.part, stage, part);
    }

    #[inline]
    pub fn add(&mut self, r: usize, c: usize, v: f64) -> Result<(), LinearError> {
        let placed = finite(r, c, v).and_then(|()| self.place(r, c, v));
        self.failed |= placed.is_err();
        placed
    }

    fn place(&mut self, r: usize, c: usize, v: f64) -> Result<(), LinearError> {
        if !self.claim.claim(r, c) {
            return Err(strayed());
        }
        let place = self.claim.locate(r, c)?;
        let slot = match &self.claim.own {
            Some((ci, claim)) => slot_of(&OwnChain(*ci, claim.chain), place, r, c)?,
            None => slot_of(&[][..], place, r, c)?,
        };
        if let Some(slots) = &mut self.slots {
            slots[self.stages.stage].push(slot);
        }
        let (list, _, off) = slot.parts();
        if list == Slot::BORDER {
            self.border[self.stages.stage].push((off, v));
            return Ok(());
        }
        let entry = self
            .claim
            .own
            .as_mut()
            .and_then(|(_, claim)| chain_entry(claim.chain, list, off));
        *entry.ok_or_else(strayed)? += v;
        Ok(())
    }

    #[inline]
    pub fn add_pair(
        &mut self,
        r: usize,
        (c0, v0): (usize, f64),
        (c1, v1): (usize, f64),
    ) -> Result<(), LinearError> {
        let both = finite(r, c0, v0).and_then(|()| finite(r, c1, v1));
        self.failed |= both.is_err();
        both?;
        self.add(r, c0, v0)?;
        self.add(r, c1, v1)
    }
}

impl Analysis {
    /// The parts of the first matrix need no marks: the record of the parts is made from the
    /// second matrix ([`StructuredLu::begin_part`]).
    pub fn begin_part(&mut self, _stage: usize, _part: usize) {}

    /// Add `v` to entry `(r, c)` of the matrix (repeats add), placing the entry in the
    /// structure on its first occurrence.
    pub fn add(&mut self, r: usize, c: usize, v: f64) -> Result<(), LinearError> {
        finite(r, c, v)?;
        let lu = &self.lu;
        let place = locate((&lu.row_owner, &lu.owner), &lu.chains[..], lu.nb, r, c)?;
        self.put(place, v);
        Ok(())
    }

    /// [`Self::add`] of `v0` to `(r, c0)`, then of `v1` to `(r, c1)` (see
    /// [`StructuredLu::add_pair`]).
    #[inline]
    pub fn add_pair(
        &mut self,
        r: usize,
        (c0, v0): (usize, f64),
        (c1, v1): (usize, f64),
    ) -> Result<(), LinearError> {
        finite(r, c0, v0)?;
        finite(r, c1, v1)?;
        let lu = &self.lu;
        let (p0, p1) = locate_pair((&lu.row_owner, &lu.owner), &lu.chains[..], lu.nb, r, c0, c1)?;
        self.put(p0, v0);
        self.put(p1, v1);
        Ok(())
    }

    /// Add `v` at `place`, laying out the storage it needs on first use.
    #[inline(always)]
    fn put(&mut self, place: Place, v: f64) {
        match place {
            Place::Border(off) => self.lu.s0[off] += v,
            _ => {
                let ci = place.chain();
                let (elim, det) = (&mut self.elim_entries[ci], &mut self.elim_det_entries[ci]);
                put_chain((&mut self.lu.chains[ci], elim, det), place, v);
            }
        }
    }

    /// Add the matrix part by part in parallel, as [`StructuredLu::add_parts`] does a
    /// recorded one: `fill(part, sink)` adds the `count` parts of each stage, each part's
    /// entries to keep to the border and one chain that no other part adds to. Each chain
    /// is then laid out from its entries in the order the serial adding gives them, and the
    /// border's are summed in that order: the same storage and sums. `false` where a part
    /// strayed into a second chain or another part's, or added a non-finite entry: this
    /// analysis is then spoilt, to be begun again and added one by one.
    pub fn add_parts<F>(&mut self, count: usize, fill: F) -> bool
    where
        F: Fn(usize, &mut AnalysisSink<'_, '_>) -> Result<(), LinearError> + Sync,
    {
        let Self {
            lu,
            elim_entries,
            elim_det_entries,
        } = self;
        let claims = claims_of(
            &mut lu.chains,
            Some((&mut elim_entries[..], &mut elim_det_entries[..])),
        );
        let (owners, nb) = ((&lu.row_owner[..], &lu.owner[..]), lu.nb);
        let borders: Vec<Option<StageBorders>> = (0..count)
            .into_par_iter()
            .map(|part| {
                let mut sink = AnalysisSink {
                    claim: PartClaim {
                        part,
                        owners,
                        nb,
                        claims: &claims,
                        own: None,
                    },
                    stages: Stages::default(),
                    border: [Vec::new(), Vec::new()],
                    failed: false,
                };
                let ok = fill(part, &mut sink).is_ok() && !sink.failed && sink.stages.both();
                ok.then_some(sink.border)
            })
            .collect();
        drop(claims);
        let Some(borders) = borders.into_iter().collect::<Option<Vec<_>>>() else {
            return false;
        };
        for stage in 0..2 {
            for b in &borders {
                for &(off, v) in &b[stage] {
                    lu.s0[off] += v;
                }
            }
        }
        true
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
                chains,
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
        for ch in &mut self.chains {
            // `W` is rebuilt by every factorisation; emptied, no solve can read its rounded
            // bytes as doubles before then.
            ch.single = false;
            ch.w.clear();
            for v in [
                &mut ch.a,
                &mut ch.f,
                &mut ch.e_diag,
                &mut ch.c_val,
                &mut ch.col_val,
                &mut ch.row_val,
                &mut ch.rowe_val,
                &mut ch.dd,
                &mut ch.cd_val,
                &mut ch.rowd_val,
                &mut ch.lr,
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
        let place = locate(
            (&self.row_owner, &self.owner),
            &self.chains[..],
            self.nb,
            r,
            c,
        )?;
        let slot = self.slot(place, r, c)?;
        self.record(slot);
        self.put_slot(slot, v)
    }

    /// [`Self::add`] of `v0` to `(r, c0)`, then of `v1` to `(r, c1)`, the second placed from
    /// the first where they share a block (`locate_pair`).
    #[inline]
    pub fn add_pair(
        &mut self,
        r: usize,
        (c0, v0): (usize, f64),
        (c1, v1): (usize, f64),
    ) -> Result<(), LinearError> {
        finite(r, c0, v0)?;
        finite(r, c1, v1)?;
        if let Some(s0) = self.replayed() {
            self.put_slot(s0, v0)?;
            // The record may end between the two.
            return match self.replayed() {
                Some(s1) => self.put_slot(s1, v1),
                None => self.add_located(r, c1, v1),
            };
        }
        let owners = (&self.row_owner[..], &self.owner[..]);
        let (p0, p1) = locate_pair(owners, &self.chains[..], self.nb, r, c0, c1)?;
        let (s0, s1) = (self.slot(p0, r, c0)?, self.slot(p1, r, c1)?);
        self.record(s0);
        self.record(s1);
        self.put_slot(s0, v0)?;
        self.put_slot(s1, v1)
    }

    /// Part `part` of stage `stage` of the matrix comes next (the model's Jacobian parts:
    /// noted while recording, for [`Self::add_parts`]).
    pub fn begin_part(&mut self, stage: usize, part: usize) {
        if !self.replay && !self.unrecorded {
            self.marks.push((stage, part, self.cursor));
        }
    }

    /// Parts a stage of the recorded matrix, where [`Self::add_parts`] adds them in
    /// parallel (a large matrix and more than one thread).
    pub fn parallel_parts(&self) -> Option<usize> {
        if !self.replay || !self.in_parallel() {
            return None;
        }
        self.parts.as_ref().map(|p| p.count)
    }

    /// Add the matrix (after [`Self::clear_values`]) part by part in parallel:
    /// `fill(part, sink)` adds part `part` of each stage in stage order, calling
    /// [`PartSink::begin_part`] before each. The sums are those of adding the parts one after
    /// the other. `Ok(false)`: the entries were not the recorded matrix's, or one was not
    /// finite; the values are cleared again, to be added one by one.
    pub fn add_parts<F>(&mut self, fill: F) -> Result<bool, LinearError>
    where
        F: Fn(usize, &mut PartSink<'_>) -> Result<(), LinearError> + Sync,
    {
        let Some(table) = self.parts.as_ref().filter(|_| self.replay) else {
            return Ok(false);
        };
        let mut by_chain = vec![None; self.chains.len()];
        for (p, c) in table.chain.iter().enumerate() {
            if let Some(c) = *c {
                by_chain[c] = Some(p);
            }
        }
        let mut own: Vec<Option<(usize, &mut Chain)>> = (0..table.count).map(|_| None).collect();
        for (c, ch) in self.chains.iter_mut().enumerate() {
            if let Some(p) = by_chain[c] {
                own[p] = Some((c, ch));
            }
        }
        let mut sinks: Vec<PartSink<'_>> = own
            .into_iter()
            .enumerate()
            .map(|(p, ch)| PartSink {
                part: p,
                chain: ch,
                slots: &self.slots,
                table,
                stages: Stages::default(),
                at: 0,
                end: 0,
                border: [Vec::new(), Vec::new()],
                mismatch: false,
            })
            .collect();
        let added: Vec<bool> = sinks
            .par_iter_mut()
            .map(|sink| fill(sink.part, sink).is_ok())
            .collect();
        // An error (a non-finite entry) is left to the adding one by one, which reports the
        // first in its order.
        let whole = added.iter().all(|&a| a)
            && sinks
                .iter()
                .all(|s| !s.mismatch && s.stages.both() && s.at == s.end);
        if whole {
            for stage in 0..2 {
                for sink in &sinks {
                    for &(off, v) in &sink.border[stage] {
                        *self.s0.get_mut(off).ok_or_else(|| {
                            LinearError::Symbolic("a recorded place lies outside the border".into())
                        })? += v;
                    }
                }
            }
        }
        drop(sinks);
        if !whole {
            self.clear_values();
            return Ok(false);
        }
        self.cursor = self.slots.len();
        Ok(true)
    }

    /// Whether [`Self::add_located_parts`] would add the next matrix: one of an analysed
    /// pattern not replayed (being recorded, or never), on a large matrix and more than one
    /// thread.
    pub fn locates_parts(&self) -> bool {
        !self.replay && self.cursor == 0 && self.in_parallel()
    }

    /// [`Self::add_parts`] for a matrix whose places are not replayed: each part's entries
    /// located in its own chain (as [`Analysis::add_parts`] claims them), and recorded part by
    /// part where this matrix is the one recorded, the record then the serial adding's.
    /// `Ok(false)`: a part strayed out of its chain or added a non-finite entry; the values
    /// are cleared again, to be added one by one.
    pub fn add_located_parts<F>(&mut self, count: usize, fill: F) -> Result<bool, LinearError>
    where
        F: Fn(usize, &mut LocatedSink<'_, '_>) -> Result<(), LinearError> + Sync,
    {
        if !self.locates_parts() {
            return Ok(false);
        }
        let record = !self.unrecorded;
        let claims = claims_of(&mut self.chains, None);
        let (owners, nb) = ((&self.row_owner[..], &self.owner[..]), self.nb);
        let parts: Vec<Option<(StageBorders, Option<StageSlots>)>> = (0..count)
            .into_par_iter()
            .map(|part| {
                let mut sink = LocatedSink {
                    claim: PartClaim {
                        part,
                        owners,
                        nb,
                        claims: &claims,
                        own: None,
                    },
                    stages: Stages::default(),
                    border: [Vec::new(), Vec::new()],
                    slots: record.then(|| [Vec::new(), Vec::new()]),
                    failed: false,
                };
                let ok = fill(part, &mut sink).is_ok() && !sink.failed && sink.stages.both();
                ok.then_some((sink.border, sink.slots))
            })
            .collect();
        drop(claims);
        let Some(parts) = parts.into_iter().collect::<Option<Vec<_>>>() else {
            self.clear_values();
            return Ok(false);
        };
        for stage in 0..2 {
            for (border, _) in &parts {
                for &(off, v) in &border[stage] {
                    *self.s0.get_mut(off).ok_or_else(strayed)? += v;
                }
            }
        }
        let slots = |stage: usize| {
            parts
                .iter()
                .flat_map(move |(_, s)| s.iter().map(move |s| &s[stage]))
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
        Ok(true)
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

    /// Note `slot` as the next entry's place, while recording.
    #[inline(always)]
    fn record(&mut self, slot: Slot) {
        if !self.unrecorded {
            if self.slots.len() < MAX_SLOTS {
                self.slots.push(slot);
            } else {
                self.give_up();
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
        } else if self.replay && self.cursor != self.slots.len() {
            // Fewer entries than recorded: not the recorded pattern.
            self.give_up();
        }
    }

    /// The storage place of `place`, the place of entry `(r, c)`.
    #[inline(always)]
    fn slot(&self, place: Place, r: usize, c: usize) -> Result<Slot, LinearError> {
        slot_of(&self.chains[..], place, r, c)
    }

    /// Add `v` at `slot`.
    #[inline(always)]
    fn put_slot(&mut self, slot: Slot, v: f64) -> Result<(), LinearError> {
        let (list, ci, off) = slot.parts();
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
    /// refused (a pivot or a block's growth failed its check, [`PIVOT_MIN`], [`GROWTH_MAX`],
    /// or a pivot was zero): nothing is factorised, and the matrix goes to
    /// [`Self::fall_back`].
    pub fn factor_values(&mut self) -> Result<bool, LinearError> {
        self.factored = false;
        self.on_sparse = false;
        self.end_recording();
        if self.chains.iter().any(|c| c.single) {
            // Their values were rounded in place by the last factorisation.
            return Err(LinearError::Numeric(
                "the factors were rounded to single precision in place: assemble the matrix \
                 again (clear_values, add) before factorising it"
                    .into(),
            ));
        }
        let nb = self.nb;
        let bytes: usize = self.chains.iter().map(Chain::factor_bytes).sum();
        let single = match self.precision {
            FactorPrecision::Double => false,
            FactorPrecision::Single => true,
            FactorPrecision::Auto => bytes > AUTO_SINGLE_BYTES,
        };
        let results: Vec<Result<bool, String>> = if self.in_parallel() {
            self.chains
                .par_iter_mut()
                .map(|ch| ch.factor(nb, single))
                .collect()
        } else {
            self.chains
                .iter_mut()
                .map(|ch| ch.factor(nb, single))
                .collect()
        };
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
        self.factored = true;
        self.factorizations += 1;
        Ok(true)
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
        let nb = self.nb;
        {
            let r: &[f64] = rhs;
            if self.in_parallel() {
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
        if self.in_parallel() {
            let out = Disjoint(rhs.as_mut_ptr(), rhs.len());
            self.chains.par_iter_mut().for_each(|ch| {
                ch.backward(xb);
                // SAFETY: `begin` gave every unknown below `n` (the length of `rhs`) to one
                // chain or the border only, so the chains write disjoint entries.
                unsafe { ch.put_solution(&out) };
            });
        } else {
            let out = Disjoint(rhs.as_mut_ptr(), rhs.len());
            for ch in &mut self.chains {
                ch.backward(xb);
                // SAFETY: as above, and one chain at a time.
                unsafe { ch.put_solution(&out) };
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

    fn rng() -> impl FnMut() -> f64 {
        let mut seed = 12345u64;
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        }
    }

    /// A pseudo-random matrix with the structure of `blocks` (diagonally weighted so that it
    /// is well conditioned, but with zero diagonal entries to need pivoting), as triplets.
    /// Eliminated rows: a diagonal and two entries on their group's kept unknowns.
    fn structured_matrix(blocks: &Blocks) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let mut rnd = rng();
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
                let all = |gr: &BlockGroup| {
                    gr.kept
                        .iter()
                        .chain(&gr.eliminated)
                        .copied()
                        .collect::<Vec<_>>()
                };
                for (a, &i) in grp.kept.iter().enumerate() {
                    for (b, &j) in grp.kept.iter().enumerate() {
                        // The first unknown of a group has a zero diagonal: pivoting needed.
                        let d = if a == b && a > 0 { 6.0 } else { 0.0 };
                        let x = if a == 0 && b == 0 { 0.0 } else { rnd() + d };
                        push(i, j, x);
                    }
                    for &j in &grp.eliminated {
                        push(i, j, rnd());
                    }
                    for nbr in [g.wrapping_sub(1), g + 1] {
                        if let Some(o) = chain.get(nbr) {
                            for j in all(o) {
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
                for (a, &i) in grp.eliminated.iter().enumerate() {
                    push(i, i, 1.0 + 0.5 * rnd());
                    let n = grp.kept.len();
                    push(i, grp.kept[a % n], rnd());
                    push(i, grp.kept[(a + 1) % n], rnd());
                    if g == 0 {
                        // A border row on an eliminated column.
                        push(blocks.border[a % blocks.border.len()], i, rnd());
                    }
                }
            }
        }
        // Determined and last pairs.
        for chain in &blocks.chains {
            for (g, grp) in chain.iter().enumerate() {
                let near: Vec<&BlockGroup> = (g.saturating_sub(1)..(g + 2).min(chain.len()))
                    .map(|h| &chain[h])
                    .collect();
                for (a, &(r, _)) in grp.determined.iter().enumerate() {
                    for (b, &(_, c)) in grp.determined.iter().enumerate() {
                        // Zero diagonals ask for pivoting here too.
                        let x = if a == b { 0.0 } else { 3.0 + rnd() };
                        push(r, c, x);
                    }
                }
                for &(_, c) in &grp.determined {
                    for o in &near {
                        for &i in &o.kept {
                            push(i, c, rnd());
                        }
                    }
                    for &i in &grp.eliminated {
                        push(i, c, rnd());
                    }
                    if g == 0 {
                        push(blocks.border[1], c, rnd());
                    }
                }
                for &(r, c) in &grp.last {
                    push(r, c, 2.0 + rnd());
                    for o in &near {
                        let cols = o.kept.iter().chain(&o.eliminated).copied();
                        for j in cols.chain(o.determined.iter().map(|p| p.1)) {
                            push(r, j, rnd());
                        }
                    }
                }
            }
        }
        // A duplicate: entries add.
        push(blocks.border[0], blocks.border[0], 1.0);
        (r, c, v)
    }

    fn check_against_dense(blocks: Blocks, n: usize) {
        let (rows, cols, vals) = structured_matrix(&blocks);
        let mut dense = vec![vec![0.0; n]; n];
        for k in 0..vals.len() {
            dense[rows[k]][cols[k]] += vals[k];
        }
        let mut lu = StructuredLu::analyze(n, &rows, &cols, blocks).unwrap();
        lu.factor(&rows, &cols, &vals).unwrap();
        assert_eq!(lu.fallbacks, 0, "a well-conditioned matrix fell back");
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
        let mut b: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| dense[i][j] * x[j]).sum())
            .collect();
        let b0 = b.clone();
        lu.solve(&mut b);
        let res: f64 = (0..n)
            .map(|i| ((0..n).map(|j| dense[i][j] * b[j]).sum::<f64>() - b0[i]).abs())
            .fold(0.0, f64::max);
        assert!(res < 1e-12, "residual {res:e}");
        for i in 0..n {
            assert!((b[i] - x[i]).abs() < 1e-12, "x[{i}] = {} vs {}", b[i], x[i]);
        }
    }

    fn kept(v: Vec<Vec<usize>>) -> Vec<BlockGroup> {
        v.into_iter()
            .map(|kept| BlockGroup {
                kept,
                ..Default::default()
            })
            .collect()
    }

    #[test]
    fn solves_an_arrowhead_of_chains_like_a_dense_lu() {
        // Border of 3 unknowns, chains of 4 and 2 groups of sizes 3 and 2, numbered out of order.
        let blocks = Blocks {
            border: vec![20, 0, 7],
            chains: vec![
                kept(vec![
                    vec![1, 2, 3],
                    vec![4, 5, 6],
                    vec![8, 9, 10],
                    vec![11, 12, 13],
                ]),
                kept(vec![vec![14, 15], vec![16, 17], vec![18, 19], vec![21, 22]]),
            ],
        };
        check_against_dense(blocks, 23);
    }

    /// Two chains over 34 unknowns, one or two eliminated unknowns in every group.
    fn with_eliminated() -> Blocks {
        let g = |kept: Vec<usize>, eliminated: Vec<usize>| BlockGroup {
            kept,
            eliminated,
            ..Default::default()
        };
        Blocks {
            border: vec![20, 0, 7],
            chains: vec![
                vec![
                    g(vec![1, 2, 3], vec![23, 24]),
                    g(vec![4, 5, 6], vec![25]),
                    g(vec![8, 9, 10], vec![26, 27]),
                    g(vec![11, 12, 13], vec![28]),
                ],
                vec![
                    g(vec![14, 15], vec![29]),
                    g(vec![16, 17], vec![30, 31]),
                    g(vec![18, 19], vec![32]),
                    g(vec![21, 22], vec![33]),
                ],
            ],
        }
    }

    /// [`with_eliminated`] with two determined and one last pair in every group (their rows
    /// and columns different unknowns, as a prescribed state's are), over 58 unknowns: every
    /// kind of place.
    fn with_every_kind() -> (Blocks, usize) {
        let mut blocks = with_eliminated();
        let mut next = 34;
        for chain in &mut blocks.chains {
            for grp in chain.iter_mut() {
                let (a, b, c) = (next, next + 1, next + 2);
                next += 3;
                // Unknown `a`'s row determines `b`, `b`'s row gives `a` last; `c` pairs
                // with itself.
                grp.determined = vec![(a, b), (c, c)];
                grp.last = vec![(b, a)];
            }
        }
        (blocks, next)
    }

    #[test]
    fn determined_and_last_unknowns_solve_like_a_dense_lu() {
        let (blocks, n) = with_every_kind();
        check_against_dense(blocks, n);
    }

    /// A matrix added in parts in parallel ([`StructuredLu::add_parts`]) has the bits of the
    /// same parts added one after the other; parts that are not the recorded ones are left
    /// to the serial adding, and a part spanning two chains records no parts at all. The
    /// same for a matrix located in parts ([`StructuredLu::add_located_parts`]), and for the
    /// first matrix, analysed in parts ([`Analysis::add_parts`]).
    #[test]
    fn parts_added_in_parallel_sum_like_parts_added_in_turn() {
        let (blocks, n) = with_every_kind();
        let (mut rows, mut cols, mut vals) = structured_matrix(&blocks);
        // The parts: the border's entries, then each chain's (an entry belongs to the chain
        // of its row, or of its column on a border row), in the order of the list; each part
        // given for two "stages", the second with half the values.
        let chain_of = |i: usize| {
            blocks.chains.iter().position(|ch| {
                ch.iter().any(|g| {
                    g.kept.contains(&i)
                        || g.eliminated.contains(&i)
                        || g.determined.iter().any(|p| p.0 == i || p.1 == i)
                        || g.last.iter().any(|p| p.0 == i || p.1 == i)
                })
            })
        };
        let part_of = |k: usize| {
            chain_of(rows[k])
                .or_else(|| chain_of(cols[k]))
                .map_or(0, |c| c + 1)
        };
        let count = 1 + blocks.chains.len();
        let mut parts: Vec<Vec<usize>> = (0..count)
            .map(|p| (0..vals.len()).filter(|&k| part_of(k) == p).collect())
            .collect();
        // Each chain's part also adds to border entries (as a tether's anchor torque does to
        // the hub's rows), in values whose sum depends on the order.
        let (b0, b1) = (blocks.border[0], blocks.border[1]);
        for (p, part) in parts.iter_mut().enumerate().skip(1) {
            for (r, c) in [(b0, b1), (b1, b1), (b0, b1)] {
                part.push(vals.len());
                rows.push(r);
                cols.push(c);
                vals.push(1.0 / (3.0 + p as f64) + 1e-3 * vals.len() as f64);
            }
        }
        let (rows, cols, vals) = (rows, cols, vals);
        let value = |stage: usize, k: usize| vals[k] * [1.0, 0.5][stage];
        // In turn; `merge`: chains 1 and 2 as one part.
        let in_turn = |lu: &mut StructuredLu, merge: bool| {
            lu.clear_values();
            for stage in 0..2 {
                for (p, part) in parts.iter().enumerate() {
                    if !(merge && p == 2) {
                        lu.begin_part(stage, p.min(if merge { 1 } else { p }));
                    }
                    for &k in part {
                        lu.add(rows[k], cols[k], value(stage, k)).unwrap();
                    }
                }
            }
            lu.factor_values().unwrap();
        };
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).cos()).collect();
        let solved = |lu: &mut StructuredLu| {
            let mut x = b.clone();
            lu.solve(&mut x);
            x
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            let mut serial = StructuredLu::analyze(n, &rows, &cols, blocks.clone()).unwrap();
            in_turn(&mut serial, false);
            in_turn(&mut serial, false);
            let expected = solved(&mut serial);
            let mut lu = StructuredLu::analyze(n, &rows, &cols, blocks.clone()).unwrap();
            lu.parallel = true;
            in_turn(&mut lu, false);
            assert_eq!(lu.parallel_parts(), Some(count));
            let (parts, rows, cols) = (&parts, &rows, &cols);
            let fill = |drop_last: bool| {
                move |p: usize, sink: &mut PartSink<'_>| {
                    for stage in 0..2 {
                        sink.begin_part(stage, p);
                        let part = &parts[p];
                        let end = part.len() - usize::from(drop_last && p == 1 && stage == 1);
                        for &k in &part[..end] {
                            sink.add(rows[k], cols[k], value(stage, k))?;
                        }
                    }
                    Ok(())
                }
            };
            for _ in 0..2 {
                lu.clear_values();
                assert!(lu.add_parts(fill(false)).unwrap());
                lu.factor_values().unwrap();
                let x = solved(&mut lu);
                for i in 0..n {
                    assert_eq!(x[i].to_bits(), expected[i].to_bits(), "x[{i}]");
                }
            }
            // Stage 1 first: refused (a chain sums its terms in stage order).
            lu.clear_values();
            let reversed = lu.add_parts(|p, sink| {
                for stage in [1, 0] {
                    sink.begin_part(stage, p);
                    for &k in &parts[p] {
                        sink.add(rows[k], cols[k], value(stage, k))?;
                    }
                }
                Ok(())
            });
            assert!(!reversed.unwrap());
            // One entry short: refused, the values cleared, the adding in turn still right.
            lu.clear_values();
            assert!(!lu.add_parts(fill(true)).unwrap());
            in_turn(&mut lu, false);
            let x = solved(&mut lu);
            for i in 0..n {
                assert_eq!(x[i].to_bits(), expected[i].to_bits(), "x[{i}]");
            }
            // Located in parts in parallel: recorded as in turn (the same places and parts),
            // or with nothing recorded; the same bits either way.
            let located = |p: usize, sink: &mut LocatedSink<'_, '_>| {
                for stage in 0..2 {
                    sink.begin_part(stage, p);
                    for &k in &parts[p] {
                        sink.add(rows[k], cols[k], value(stage, k))?;
                    }
                }
                Ok(())
            };
            for unrecorded in [false, true] {
                let mut other = StructuredLu::analyze(n, rows, cols, blocks.clone()).unwrap();
                other.parallel = true;
                if unrecorded {
                    other.give_up();
                }
                other.clear_values();
                assert!(other.locates_parts());
                assert!(other.add_located_parts(count, located).unwrap());
                other.factor_values().unwrap();
                if unrecorded {
                    assert!(!other.replay && other.slots.is_empty());
                } else {
                    assert!(other.replay);
                    assert_eq!(other.slots, lu.slots);
                    let (a, b) = (other.parts.as_ref().unwrap(), lu.parts.as_ref().unwrap());
                    assert_eq!((&a.starts, &a.chain), (&b.starts, &b.chain));
                }
                let x = solved(&mut other);
                for i in 0..n {
                    assert_eq!(x[i].to_bits(), expected[i].to_bits(), "x[{i}]");
                }
            }
            // The first matrix, analysed in parts in parallel: the bits of the analysis of
            // the parts in turn.
            let mut first = StructuredLu::begin(n, blocks.clone()).unwrap();
            for stage in 0..2 {
                for part in parts.iter() {
                    for &k in part {
                        first.add(rows[k], cols[k], value(stage, k)).unwrap();
                    }
                }
            }
            let mut first = first.finish();
            first.factor_values().unwrap();
            let expected = solved(&mut first);
            let analyse = |stray: bool| {
                let mut a = StructuredLu::begin(n, blocks.clone()).unwrap();
                let whole = a.add_parts(count, |p, sink| {
                    for stage in 0..2 {
                        sink.begin_part(stage, p);
                        for &k in &parts[p] {
                            sink.add(rows[k], cols[k], value(stage, k))?;
                        }
                        // Part 1 adding one of part 2's entries: refused.
                        if stray && p == 1 {
                            let k = parts[2][0];
                            sink.add(rows[k], cols[k], 0.0)?;
                        }
                    }
                    Ok(())
                });
                (whole, a)
            };
            let (whole, a) = analyse(false);
            assert!(whole);
            let mut lu = a.finish();
            lu.factor_values().unwrap();
            let x = solved(&mut lu);
            for i in 0..n {
                assert_eq!(x[i].to_bits(), expected[i].to_bits(), "x[{i}]");
            }
            assert!(!analyse(true).0);
            // Chains 1 and 2 in one part: no parts to add in parallel.
            let mut merged = StructuredLu::analyze(n, rows, cols, blocks.clone()).unwrap();
            merged.parallel = true;
            in_turn(&mut merged, true);
            assert!(merged.replay);
            assert_eq!(merged.parallel_parts(), None);
        });
    }

    /// Later matrices of a pattern are added at the places recorded from the first one
    /// added after the analysis, with the bits of a solver that locates every entry; a
    /// matrix with fewer or more entries than the recorded one is still added right (its
    /// entries located from then on).
    #[test]
    fn recorded_places_add_later_matrices_like_located_ones() {
        let (blocks, n) = with_every_kind();
        let (rows, cols, vals) = structured_matrix(&blocks);
        let mut lu = StructuredLu::analyze(n, &rows, &cols, blocks.clone()).unwrap();
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).cos()).collect();
        let check = |lu: &mut StructuredLu, rows: &[usize], cols: &[usize], vals: &[f64]| {
            lu.factor(rows, cols, vals).unwrap();
            // Its first matrix after the analysis: every entry located.
            let mut fresh = StructuredLu::analyze(n, rows, cols, blocks.clone()).unwrap();
            fresh.factor(rows, cols, vals).unwrap();
            let (mut x, mut y) = (b.clone(), b.clone());
            lu.solve(&mut x);
            fresh.solve(&mut y);
            for i in 0..n {
                assert_eq!(x[i].to_bits(), y[i].to_bits(), "x[{i}]");
            }
        };
        for round in 0..3 {
            let scaled: Vec<f64> = vals
                .iter()
                .map(|v| v * (1.0 + 0.25 * round as f64))
                .collect();
            check(&mut lu, &rows, &cols, &scaled);
            // Recorded by the first, replayed by the others.
            assert!(lu.replay, "round {round}");
            assert_eq!(lu.slots.len(), vals.len());
        }
        // One entry more (a duplicate of the first): located, and the pattern is located
        // from then on.
        fn more<T: Copy>(v: &[T]) -> Vec<T> {
            [v, &v[..1]].concat()
        }
        check(&mut lu, &more(&rows), &more(&cols), &more(&vals));
        assert!(!lu.replay && lu.unrecorded && lu.slots.is_empty());
        check(&mut lu, &rows, &cols, &vals);
        // Fewer: the first ones replayed, then recording given up.
        let mut lu = StructuredLu::analyze(n, &rows, &cols, blocks.clone()).unwrap();
        check(&mut lu, &rows, &cols, &vals);
        let k = vals.len() - 1;
        check(&mut lu, &rows[..k], &cols[..k], &vals[..k]);
        assert!(!lu.replay && lu.unrecorded);
        check(&mut lu, &rows, &cols, &vals);
        // A record that ends inside a pair: the pair's first entry replayed, its second
        // located. The last entry, then one more on its row, as a pair.
        let mut lu = StructuredLu::analyze(n, &rows, &cols, blocks.clone()).unwrap();
        check(&mut lu, &rows, &cols, &vals);
        assert!(lu.replay);
        let (r, c) = (rows[k], cols[k]);
        let other = (0..vals.len())
            .find(|&i| rows[i] == r && cols[i] != c)
            .unwrap();
        lu.clear_values();
        for i in 0..k {
            lu.add(rows[i], cols[i], vals[i]).unwrap();
        }
        lu.add_pair(r, (c, vals[k]), (cols[other], 0.5)).unwrap();
        lu.factor_values().unwrap();
        assert!(!lu.replay && lu.unrecorded);
        let (mut rows2, mut cols2, mut vals2) = (rows.clone(), cols.clone(), vals.clone());
        rows2.push(r);
        cols2.push(cols[other]);
        vals2.push(0.5);
        let mut fresh = StructuredLu::analyze(n, &rows2, &cols2, blocks.clone()).unwrap();
        fresh.factor(&rows2, &cols2, &vals2).unwrap();
        let (mut x, mut y) = (b.clone(), b.clone());
        lu.solve(&mut x);
        fresh.solve(&mut y);
        for i in 0..n {
            assert_eq!(x[i].to_bits(), y[i].to_bits(), "x[{i}]");
        }
    }

    /// `A x` for the triplets.
    fn apply(rows: &[usize], cols: &[usize], vals: &[f64], x: &[f64]) -> Vec<f64> {
        let mut b = vec![0.0; x.len()];
        for k in 0..vals.len() {
            b[rows[k]] += vals[k] * x[cols[k]];
        }
        b
    }

    /// The structured solve of `x_true` through the matrix of triplets `(rows, cols, vals)`
    /// laid out as `blocks`: the largest error of the solution, and the factorisations that
    /// fell back to the sparse LU.
    fn solve_error(
        blocks: Blocks,
        (rows, cols, vals): (&[usize], &[usize], &[f64]),
        x_true: &[f64],
    ) -> (f64, u64) {
        let mut lu = StructuredLu::analyze(x_true.len(), rows, cols, blocks).unwrap();
        lu.factor(rows, cols, vals).unwrap();
        let mut x = apply(rows, cols, vals, x_true);
        lu.solve(&mut x);
        let err = x
            .iter()
            .zip(x_true)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        (err, lu.fallbacks)
    }

    /// A chain of two one-unknown groups, `[[p, 1], [1, 1]]`.
    fn two_by_two(p: f64) -> (Blocks, [usize; 4], [usize; 4], [f64; 4]) {
        let blocks = Blocks {
            border: vec![],
            chains: vec![kept(vec![vec![0], vec![1]])],
        };
        (blocks, [0, 0, 1, 1], [0, 1, 0, 1], [p, 1.0, 1.0, 1.0])
    }

    /// `[[1e-12, 1], [1, 1]]` (condition number 2.6): without pivoting across its two groups
    /// the second block becomes `1 - 1e12` and the solve is off by 7.5e-5; the growth check
    /// sends it to the sparse LU, which pivots on the 1 and solves it to round-off.
    #[test]
    fn a_chain_whose_block_grows_by_1e12_is_solved_to_round_off_by_the_sparse_lu() {
        let (blocks, rows, cols, vals) = two_by_two(1e-12);
        let (err, fallbacks) = solve_error(blocks, (&rows, &cols, &vals), &[0.3, -0.7]);
        assert!(err < 1e-15, "error {err:e}");
        assert_eq!(fallbacks, 1);
    }

    /// `[[0, 1], [1, 1]]` is not singular (its inverse is `[[-1, 1], [1, 0]]`), but its first
    /// group's block is: the sparse LU solves it.
    #[test]
    fn a_chain_with_an_exactly_zero_block_is_solved_by_the_sparse_lu() {
        let (blocks, rows, cols, vals) = two_by_two(0.0);
        let (err, fallbacks) = solve_error(blocks, (&rows, &cols, &vals), &[0.3, -0.7]);
        assert!(err < 1e-15, "error {err:e}");
        assert_eq!(fallbacks, 1);
    }

    /// A chain of three groups of three and a border of two, the last group's block singular
    /// to 1e-15 (its first two rows equal on its kept columns, no entries on the group before,
    /// so the elimination leaves it as it is) while the border's columns and rows make the
    /// whole matrix well conditioned: the block's pivot fails [`PIVOT_MIN`] (no growth follows
    /// it in the chain), and the sparse LU solves it to round-off. The counter counts each
    /// factorisation.
    #[test]
    fn a_chain_with_a_near_singular_last_block_is_solved_by_the_sparse_lu() {
        let blocks = || Blocks {
            border: vec![9, 10],
            chains: vec![kept(vec![vec![0, 1, 2], vec![3, 4, 5], vec![6, 7, 8]])],
        };
        let mut rnd = rng();
        let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
        let mut push = |r: usize, c: usize, v: f64| {
            rows.push(r);
            cols.push(c);
            vals.push(v);
        };
        let group = |i: usize| i / 3;
        for r in 0..9 {
            for c in 0..9 {
                let (gr, gc) = (group(r), group(c));
                if gr == 2 && gc == 2 {
                    // Rows 6 and 7 equal but for 1e-15; row 8 independent.
                    let v = [[2.0, 1.0, -1.0], [2.0, 1.0, -1.0], [0.5, 3.0, 1.0]][r - 6][c - 6];
                    push(r, c, v + if (r, c) == (7, 7) { 1e-15 } else { 0.0 });
                } else if gr == gc {
                    push(r, c, rnd() + if r == c { 4.0 } else { 0.0 });
                } else if gr + 1 == gc || (gr == gc + 1 && gr != 2) {
                    push(r, c, 0.5 * rnd());
                }
            }
        }
        // The border tells rows 6 and 7 (and their columns) apart.
        for (r, c, v) in [(6, 9, 1.0), (7, 10, -1.0), (9, 6, 1.0), (10, 7, 1.0)] {
            push(r, c, v);
        }
        for (r, c, v) in [(9, 9, 1.0), (10, 10, 1.0), (9, 10, 0.2), (10, 9, -0.3)] {
            push(r, c, v);
        }
        let x_true: Vec<f64> = (0..11).map(|i| (0.9 * i as f64).cos()).collect();
        let (err, fallbacks) = solve_error(blocks(), (&rows, &cols, &vals), &x_true);
        assert!(err < 1e-13, "error {err:e}");
        assert_eq!(fallbacks, 1);
        // Factorised again with the same solver: counted again, solved the same.
        let mut lu = StructuredLu::analyze(11, &rows, &cols, blocks()).unwrap();
        for k in 1..=2 {
            lu.factor(&rows, &cols, &vals).unwrap();
            assert_eq!(lu.fallbacks, k);
            assert_eq!(lu.factorizations, k);
        }
        let mut x = apply(&rows, &cols, &vals, &x_true);
        lu.solve(&mut x);
        let again = x
            .iter()
            .zip(&x_true)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(again < 1e-13, "error {again:e}");
    }

    /// Factors applied in single precision solve to about single precision's rounding times
    /// the conditioning (this matrix: 5e-6 of the solution), and as the double ones when
    /// asked for double.
    #[test]
    fn single_precision_factors_solve_to_their_rounding() {
        let n = 34;
        let (rows, cols, vals) = structured_matrix(&with_eliminated());
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
        let b = apply(&rows, &cols, &vals, &x);
        let mut solved = Vec::new();
        for p in [FactorPrecision::Double, FactorPrecision::Single] {
            let mut lu = StructuredLu::analyze(n, &rows, &cols, with_eliminated()).unwrap();
            lu.set_precision(p);
            lu.factor(&rows, &cols, &vals).unwrap();
            assert_eq!(lu.single(), p == FactorPrecision::Single);
            assert_eq!(lu.single_rejected, 0);
            let mut y = b.clone();
            lu.solve(&mut y);
            solved.push(y);
        }
        let err = |y: &[f64]| {
            y.iter()
                .zip(&x)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        };
        assert!(err(&solved[0]) < 1e-12, "double: {:e}", err(&solved[0]));
        let e = err(&solved[1]);
        assert!(e < 2e-5 && e > 1e-12, "single: {e:e}");
        // Auto keeps a matrix this small in double precision.
        let mut lu = StructuredLu::analyze(n, &rows, &cols, with_eliminated()).unwrap();
        lu.factor(&rows, &cols, &vals).unwrap();
        assert!(!lu.single());
        // A second matrix (twice the first: the solution halves) is rounded into the same
        // storage.
        let mut lu = StructuredLu::analyze(n, &rows, &cols, with_eliminated()).unwrap();
        lu.set_precision(FactorPrecision::Single);
        lu.factor(&rows, &cols, &vals).unwrap();
        let twice: Vec<f64> = vals.iter().map(|v| 2.0 * v).collect();
        lu.factor(&rows, &cols, &twice).unwrap();
        assert!(lu.single());
        let mut y = b.clone();
        lu.solve(&mut y);
        let e = y
            .iter()
            .zip(&x)
            .map(|(a, b)| (a - 0.5 * b).abs())
            .fold(0.0, f64::max);
        assert!(e < 2e-5, "second matrix: {e:e}");
        // Factorising again without assembling again would factorise the rounded values.
        assert!(lu.factor_values().is_err());
    }

    /// A chain whose rounded factors would solve it badly (two rows equal to 1e-9 of their
    /// size) keeps its double factors, and the rejection is counted; the other chain's pass.
    #[test]
    fn badly_conditioned_factors_stay_double() {
        let n = 34;
        let (rows, cols, mut vals) = structured_matrix(&with_eliminated());
        // Rows 5 and 6 (chain 0, one group's, with the same pattern): row 6 := row 5 + 1e-9
        // row 6.
        let at = |r: usize, c: usize| (0..rows.len()).find(|&k| rows[k] == r && cols[k] == c);
        for k6 in (0..rows.len()).filter(|&k| rows[k] == 6) {
            let k5 = at(5, cols[k6]).unwrap();
            vals[k6] = vals[k5] + 1e-9 * vals[k6];
        }
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
        let b = apply(&rows, &cols, &vals, &x);
        let mut lu = StructuredLu::analyze(n, &rows, &cols, with_eliminated()).unwrap();
        lu.set_precision(FactorPrecision::Single);
        lu.factor(&rows, &cols, &vals).unwrap();
        assert!(
            !lu.chains[0].single,
            "chain 0's rounded factors should fail their check"
        );
        assert!(lu.chains[1].single);
        assert!(!lu.single());
        assert_eq!(lu.single_rejected, 1);
        let mut y = b.clone();
        lu.solve(&mut y);
        let r = apply(&rows, &cols, &vals, &y);
        let res = r
            .iter()
            .zip(&b)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(res < 1e-5, "residual: {res:e}");
    }

    /// A fold block beyond single precision's range (an eliminated row of diagonal 1e-40 and
    /// no other entries: `J_KE / d` ~ 1e40) keeps its chain double, whatever its blocks.
    #[test]
    fn factors_beyond_single_range_stay_double() {
        let n = 34;
        let (rows, cols, mut vals) = structured_matrix(&with_eliminated());
        for k in (0..rows.len()).filter(|&k| rows[k] == 23) {
            vals[k] = if cols[k] == 23 { 1e-40 } else { 0.0 };
        }
        let mut lu = StructuredLu::analyze(n, &rows, &cols, with_eliminated()).unwrap();
        lu.set_precision(FactorPrecision::Single);
        lu.factor(&rows, &cols, &vals).unwrap();
        assert!(!lu.chains[0].single);
        assert!(lu.chains[1].single);
        assert_eq!(lu.single_rejected, 1);
    }

    #[test]
    fn eliminated_unknowns_are_condensed_exactly() {
        // As above, with one or two eliminated unknowns in every group.
        let blocks = with_eliminated();
        check_against_dense(blocks, 34);
    }

    /// Entries added in pairs (consecutive entries of one row) land where single adds put
    /// them: the same factors and solutions to the bit, first matrix (analysis) and later.
    #[test]
    fn pairs_add_like_single_entries() {
        let blocks = with_eliminated();
        let n = 34;
        let (rows, cols, vals) = structured_matrix(&blocks);
        let mut single = StructuredLu::begin(n, blocks.clone()).unwrap();
        let mut paired = StructuredLu::begin(n, blocks).unwrap();
        let mut pairs = 0;
        let mut k = 0;
        while k < vals.len() {
            single.add(rows[k], cols[k], vals[k]).unwrap();
            if k + 1 < vals.len() && rows[k + 1] == rows[k] {
                single.add(rows[k + 1], cols[k + 1], vals[k + 1]).unwrap();
                let (e0, e1) = ((cols[k], vals[k]), (cols[k + 1], vals[k + 1]));
                paired.add_pair(rows[k], e0, e1).unwrap();
                pairs += 1;
                k += 2;
            } else {
                paired.add(rows[k], cols[k], vals[k]).unwrap();
                k += 1;
            }
        }
        assert!(pairs > 50, "{pairs} pairs");
        let (mut single, mut paired) = (single.finish(), paired.finish());
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).cos()).collect();
        for round in 0..2 {
            if round == 1 {
                // A later matrix of the same pattern, values scaled.
                single.clear_values();
                paired.clear_values();
                let mut k = 0;
                while k < vals.len() {
                    single.add(rows[k], cols[k], 2.0 * vals[k]).unwrap();
                    if k + 1 < vals.len() && rows[k + 1] == rows[k] {
                        single
                            .add(rows[k + 1], cols[k + 1], 2.0 * vals[k + 1])
                            .unwrap();
                        let e0 = (cols[k], 2.0 * vals[k]);
                        let e1 = (cols[k + 1], 2.0 * vals[k + 1]);
                        paired.add_pair(rows[k], e0, e1).unwrap();
                        k += 2;
                    } else {
                        paired.add(rows[k], cols[k], 2.0 * vals[k]).unwrap();
                        k += 1;
                    }
                }
            }
            single.factor_values().unwrap();
            paired.factor_values().unwrap();
            let (mut xs, mut xp) = (b.clone(), b.clone());
            single.solve(&mut xs);
            paired.solve(&mut xp);
            for i in 0..n {
                assert_eq!(xs[i].to_bits(), xp[i].to_bits(), "round {round}, x[{i}]");
            }
        }
    }

    /// Columns solved two at a time get the bits each gets alone, for the unrolled sizes
    /// and the general one.
    #[test]
    fn paired_column_solves_match_single_ones() {
        let mut rnd = rng();
        for n in [3, 10, 16] {
            let mut a: Vec<f64> = (0..n * n).map(|_| rnd()).collect();
            for i in 0..n {
                a[i * n + i] += if i == 0 { 0.0 } else { 3.0 };
            }
            let mut piv = vec![0; n];
            lu_factor(&mut a, n, &mut piv, 0.0).unwrap();
            let x: Vec<f64> = (0..5 * n).map(|_| rnd()).collect();
            let mut single = x.clone();
            for c in single.chunks_exact_mut(n) {
                lu_solve(&a, n, &piv, c);
            }
            let mut paired = x.clone();
            lu_solve_columns(&a, n, &piv, &mut paired);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&single), bits(&paired), "n = {n}");
        }
    }

    #[test]
    fn rejects_entries_outside_the_declared_structure() {
        let blocks = Blocks {
            border: vec![0],
            chains: vec![kept(vec![vec![1], vec![2], vec![3]])],
        };
        // Group 0 coupled to group 2.
        let err = StructuredLu::analyze(4, &[1, 0, 2, 3], &[3, 0, 2, 3], blocks).err();
        assert!(matches!(err, Some(LinearError::Symbolic(_))), "{err:?}");
        // An eliminated row with an entry in the next group.
        let blocks = Blocks {
            border: vec![0],
            chains: vec![vec![
                BlockGroup {
                    kept: vec![1],
                    eliminated: vec![2],
                    ..Default::default()
                },
                BlockGroup {
                    kept: vec![3],
                    ..Default::default()
                },
            ]],
        };
        let err = StructuredLu::analyze(4, &[2, 2], &[2, 3], blocks).err();
        assert!(matches!(err, Some(LinearError::Symbolic(_))), "{err:?}");
    }
}
