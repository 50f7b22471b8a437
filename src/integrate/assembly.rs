//! Where each entry of the Newton matrix goes in the structured LU's storage
//! ([`super::structured`]): an entry's [`Place`] from the owners of its row and column (a
//! block of a chain, a border row or column, the dense border, or a row solved apart), the
//! adding of a value there, and the adding of a matrix part by part in parallel.

use super::chain::{Chain, Kind, NONE};
use super::linear::LinearError;
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::{Mutex, MutexGuard};

/// Who owns one unknown of the Newton vector.
#[derive(Debug, Clone, Copy)]
pub(super) struct Owner {
    /// Its chain, `BORDER` for the border.
    pub(super) chain: u32,
    pub(super) group: u32,
    /// Its position in the chain's kept or eliminated list (in the border for the border's).
    pub(super) pos: u32,
    /// Its position in its group's list of its kind (its row or column in a block).
    pub(super) local: u16,
    pub(super) kind: Kind,
}

pub(super) const BORDER: u32 = u32::MAX;

/// The owners of the rows and of the columns.
pub(super) type Owners<'a> = (&'a [Owner], &'a [Owner]);

/// Where one entry of the matrix goes, found from its row's and column's owners (no table
/// per entry: the storage is addressed by arithmetic, the few sparse lists by lookup).
#[derive(Debug, Clone, Copy)]
pub(super) enum Place {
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
pub(super) trait Chains {
    fn chain(&self, ci: usize) -> Option<&Chain>;
}

impl Chains for [Chain] {
    #[inline(always)]
    fn chain(&self, ci: usize) -> Option<&Chain> {
        self.get(ci)
    }
}

/// Chain `.0` only.
struct OwnChain<'a>(pub(super) usize, pub(super) &'a Chain);

impl Chains for OwnChain<'_> {
    #[inline(always)]
    fn chain(&self, ci: usize) -> Option<&Chain> {
        (ci == self.0).then_some(self.1)
    }
}

impl Place {
    /// The chain of a place other than a border one.
    #[inline(always)]
    pub(super) fn chain(self) -> usize {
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
pub(super) fn locate<C: Chains + ?Sized>(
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

/// An entry's value must be finite: a NaN or infinity would spread through the factors.
#[inline(always)]
pub(super) fn finite(r: usize, c: usize, v: f64) -> Result<(), LinearError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(LinearError::Numeric(format!("non-finite entry ({r}, {c})")))
    }
}

/// Entries `((row, column), value)` of `rows` rows as sorted rows: each row's start, the
/// columns and the values, repeats summed in the order they were added (a stable sort).
pub(super) fn rows_of(
    rows: usize,
    mut entries: Vec<((u32, u32), f64)>,
) -> (Vec<usize>, Vec<u32>, Vec<f64>) {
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
pub(super) fn intern(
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

pub(super) type Entries = Vec<((u32, u32), f64)>;

/// While a pattern is analysed, a chain's eliminated rows' entries on kept columns and on
/// determined ones, in the order added (sorted into rows when the analysis finishes).
pub(super) type ElimEntries<'a> = (&'a mut Entries, &'a mut Entries);

/// A part's border entries of each stage, `(place in s0, value)` in the order added.
type StageBorders = [Vec<(usize, f64)>; 2];

/// Add `v` at `place` (the place of entry `(r, c)`): into the border's values `s0` or a
/// chain's storage. While analysing (`elim` given, the chains' [`ElimEntries`]) the storage
/// an entry needs is laid out on its first occurrence; after, the entry must be in the
/// analysed pattern, and its [`Slot`] is returned.
#[inline(always)]
pub(super) fn add_at(
    (s0, chains): (&mut [f64], &mut [Chain]),
    elim: Option<(&mut [Entries], &mut [Entries])>,
    place: Place,
    (r, c, v): (usize, usize, f64),
) -> Result<Option<Slot>, LinearError> {
    if let Place::Border(off) = place {
        s0[off] += v;
        return Ok(Slot::new(Slot::BORDER, 0, off));
    }
    let ci = place.chain();
    let elim = elim.map(|(e, d)| (&mut e[ci], &mut d[ci]));
    add_in_chain((ci, &mut chains[ci]), elim, place, (r, c, v))
}

/// [`add_at`] of a chain's `place`.
#[inline(always)]
fn add_in_chain(
    (ci, ch): (usize, &mut Chain),
    elim: Option<ElimEntries<'_>>,
    place: Place,
    (r, c, v): (usize, usize, f64),
) -> Result<Option<Slot>, LinearError> {
    if let Some(elim) = elim {
        lay_out(ch, elim, place, v);
        return Ok(None);
    }
    let missing =
        || LinearError::Symbolic(format!("entry ({r}, {c}) is not in the analysed pattern"));
    let (list, off) = slot_in(ch, place).ok_or_else(missing)?;
    *chain_entry(ch, list, off).ok_or_else(missing)? += v;
    Slot::new(list, ci, off).map(Some).ok_or_else(missing)
}

/// Add `v` at a chain's `place`, into that chain's storage and its eliminated rows'
/// entries, laying out the storage it needs on first use.
#[inline(always)]
fn lay_out(ch: &mut Chain, (elim, det): ElimEntries<'_>, place: Place, v: f64) {
    match place {
        Place::Border(_) => unreachable!("a border place in a chain"),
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
        Place::RowDet(_, key) => {
            let i = intern(&mut ch.rowd_map, &mut ch.rowd_idx, &mut ch.rowd_val, key);
            ch.rowd_val[i] += v;
        }
        Place::Elim(_, key) => elim.push((key, v)),
        Place::ElimDet(_, key) => det.push((key, v)),
        _ => {
            let (list, off) = slot_in(ch, place).expect("laid out by `StructuredLu::begin`");
            *chain_entry(ch, list, off).expect("laid out by `StructuredLu::begin`") += v;
        }
    }
}

/// The list ([`Slot`]) and offset of a chain's `place` in its analysed pattern; `None` where
/// the pattern has no such entry.
#[inline(always)]
fn slot_in(ch: &Chain, place: Place) -> Option<(u64, usize)> {
    // Where the entry on column `k` of sorted row `e` lies in the rows' lists.
    fn sorted(start: &[usize], cols: &[u32], (e, k): (u32, u32)) -> Option<usize> {
        let (a, b) = (*start.get(e as usize)?, *start.get(e as usize + 1)?);
        cols[a..b].binary_search(&k).ok().map(|i| a + i)
    }
    let interned = |map: &HashMap<(u32, u32), u32>, key| map.get(&key).map(|&i| i as usize);
    Some(match place {
        Place::Border(_) => return None,
        Place::Block(_, off) => (Slot::A, off),
        Place::Fold(_, b, off) => match ch.f_off[b] {
            NONE => return None,
            at => (Slot::F, at + off),
        },
        Place::Diag(_, e) => (Slot::E_DIAG, e),
        Place::Elim(_, key) => (Slot::C_VAL, sorted(&ch.c_start, &ch.c_col, key)?),
        Place::ElimDet(_, key) => (Slot::CD_VAL, sorted(&ch.cd_start, &ch.cd_col, key)?),
        Place::Col(_, key) => (Slot::COL_VAL, interned(&ch.col_map, key)?),
        Place::Row(_, key) => (Slot::ROW_VAL, interned(&ch.row_map, key)?),
        Place::RowElim(_, key) => (Slot::ROWE_VAL, interned(&ch.rowe_map, key)?),
        Place::RowDet(_, key) => (Slot::ROWD_VAL, interned(&ch.rowd_map, key)?),
        Place::DetBlock(_, off) => (Slot::DD, off),
        Place::LastRow(_, off) => (Slot::LR, off),
        Place::LastDiag(_, l) => (Slot::L_DIAG, l),
    })
}

/// The entry at `off` of chain list `list` ([`Slot`]).
#[inline(always)]
pub(super) fn chain_entry(ch: &mut Chain, list: u64, off: usize) -> Option<&mut f64> {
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
/// its top 4 bits, the chain in the next 20 and the offset in the low 40. A matrix's slots,
/// recorded in the order its entries were added, add the next matrices of its pattern
/// without locating their entries ([`super::structured::StructuredLu::add`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Slot(u64);

impl Slot {
    pub(super) const BORDER: u64 = 0;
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
    /// An entry no solve reads (a follower's blocks, fold blocks and last rows: its leader's
    /// serve, [`super::Like`]): replayed, it is dropped.
    pub(super) const UNREAD: u64 = 13;

    /// `None` where a chain or offset does not fit (no such sail is stored here).
    fn new(list: u64, chain: usize, off: usize) -> Option<Self> {
        (chain < 1 << 20 && off < 1 << 40)
            .then_some(Self(list << 60 | (chain as u64) << 40 | off as u64))
    }

    /// This place, dropped from now on if a follower's solves would not read it.
    pub(super) fn for_follower(self) -> Self {
        match self.0 >> 60 {
            Self::A | Self::F | Self::LR => Self(Self::UNREAD << 60 | (self.0 & ((1 << 60) - 1))),
            _ => self,
        }
    }

    pub(super) fn parts(self) -> (u64, usize, usize) {
        (
            self.0 >> 60,
            ((self.0 >> 40) & ((1 << 20) - 1)) as usize,
            (self.0 & ((1 << 40) - 1)) as usize,
        )
    }
}

/// At most this many places are recorded (8 bytes each): on the largest sails, refreshed
/// rarely, the record would outweigh the storage it speeds up.
pub(super) const MAX_SLOTS: usize = 1 << 22;

/// A part's places of each stage, in the order added.
pub(super) type StageSlots = [Vec<Slot>; 2];

/// A chain's storage while parts are added in parallel, and the part that claimed it.
struct Claim<'a> {
    chain: &'a mut Chain,
    /// The analysis's entries of the eliminated rows (none once analysed).
    elim: Option<ElimEntries<'a>>,
    by: Option<usize>,
}

/// One part's hold on its chain, among parts added in parallel: the chain is claimed by the
/// part's first entry in it, and an entry in any other chain, or in a chain another part
/// claimed, fails the part (the matrix is then added one entry at a time).
struct PartClaim<'s, 'a> {
    part: usize,
    owners: Owners<'s>,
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
}

/// Which stages of a part were begun ([`PartSink::begin_part`]).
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

/// One part's entries of a matrix added in parallel ([`add_parts`]): into the part's chain,
/// its border entries kept for later, and its places recorded where asked.
pub struct PartSink<'s, 'a> {
    claim: PartClaim<'s, 'a>,
    stages: Stages,
    border: StageBorders,
    slots: Option<StageSlots>,
    failed: bool,
}

impl PartSink<'_, '_> {
    /// The entries of this part of stage `stage` come next.
    pub fn begin_part(&mut self, stage: usize, part: usize) {
        self.failed |= !self.stages.begin(self.claim.part, stage, part);
    }

    /// `v` at `(r, c)` may be added: finite, and in this part's chain (claimed by its first
    /// entry there) or the border.
    #[inline(always)]
    fn admit(&mut self, r: usize, c: usize, v: f64) -> Result<(), LinearError> {
        finite(r, c, v)?;
        if self.claim.claim(r, c) {
            Ok(())
        } else {
            Err(strayed())
        }
    }

    #[inline(always)]
    fn put(&mut self, place: Place, rcv: (usize, usize, f64)) -> Result<(), LinearError> {
        match (place, &mut self.claim.own) {
            (Place::Border(off), _) => {
                self.border[self.stages.stage].push((off, rcv.2));
                if let Some(slots) = &mut self.slots {
                    slots[self.stages.stage].extend(Slot::new(Slot::BORDER, 0, off));
                }
                Ok(())
            }
            (_, Some((ci, claim))) => {
                let Claim { chain, elim, .. } = &mut **claim;
                let elim = elim.as_mut().map(|(e, d)| (&mut **e, &mut **d));
                let slot = add_in_chain((*ci, chain), elim, place, rcv)?;
                if let (Some(slots), Some(slot)) = (&mut self.slots, slot) {
                    slots[self.stages.stage].push(slot);
                }
                Ok(())
            }
            // `locate` places nothing in a chain not claimed.
            (_, None) => Err(strayed()),
        }
    }

    #[inline]
    pub fn add(&mut self, r: usize, c: usize, v: f64) -> Result<(), LinearError> {
        let added = self
            .admit(r, c, v)
            .and_then(|()| self.claim.locate(r, c))
            .and_then(|place| self.put(place, (r, c, v)));
        self.failed |= added.is_err();
        added
    }
}

/// Add a matrix part by part in parallel: `fill(part, sink)` adds part `part` of each stage
/// in stage order, calling [`PartSink::begin_part`] before each; a part's entries keep to the
/// border and to one chain that no other part adds to. Each chain then gets its terms in the
/// order that adding the parts one after the other gives, and the border's are summed here
/// in that order: the same sums, for any thread count. `elim`: the analysis's entry lists,
/// where this is the pattern's first matrix ([`add_at`]); else with `record` each part's
/// places in each stage are returned. `None` where a part strayed into a second chain or
/// another part's, or added a non-finite entry: then some values are added.
pub(super) fn add_parts<F>(
    (s0, chains): (&mut [f64], &mut [Chain]),
    elim: Option<(&mut [Entries], &mut [Entries])>,
    (owners, nb, record): (Owners<'_>, usize, bool),
    count: usize,
    fill: F,
) -> Option<Vec<Option<StageSlots>>>
where
    F: Fn(usize, &mut PartSink<'_, '_>) -> Result<(), LinearError> + Sync,
{
    let record = record && elim.is_none();
    let mut lists = elim.map(|(e, d)| (e.iter_mut(), d.iter_mut()));
    let claims: Vec<Mutex<Claim<'_>>> = chains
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
        .collect();
    let parts: Vec<Option<(StageBorders, Option<StageSlots>)>> = (0..count)
        .into_par_iter()
        .map(|part| {
            let mut sink = PartSink {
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
    let parts = parts.into_iter().collect::<Option<Vec<_>>>()?;
    for stage in 0..2 {
        for (b, _) in &parts {
            for &(off, v) in &b[stage] {
                s0[off] += v;
            }
        }
    }
    Some(parts.into_iter().map(|(_, slots)| slots).collect())
}

/// The parts of a recorded matrix (a stage's hub, then each tether, for both stages), where
/// each part's entries lie in the border and in one chain of its own: then they can be added
/// in parallel, each part into its chain, with its border entries kept and added afterwards
/// in the recorded order, which sums every entry as the serial adding does.
#[derive(Debug, Clone)]
pub(super) struct PartTable {
    /// Parts a stage.
    pub(super) count: usize,
    /// Where part `p` of stage `i` begins in `slots`: at `starts[i * count + p]`; and the end.
    pub(super) starts: Vec<usize>,
    /// Each part's chain (none: only border entries).
    pub(super) chain: Vec<Option<usize>>,
}

impl PartTable {
    /// The table of `slots` recorded with `marks`, if its parts are the stages' parts in
    /// order and each keeps to one chain of its own.
    pub(super) fn new(
        marks: &[(usize, usize, usize)],
        slots: &[Slot],
        chains: usize,
    ) -> Option<Self> {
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

/// One part's entries of a recorded matrix added in parallel
/// ([`super::structured::StructuredLu::replay_parts`]), at the recorded places: its chain's
/// entries straight into the chain, its border entries kept for later.
pub struct ReplaySink<'a> {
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

impl ReplaySink<'_> {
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
        if list == Slot::UNREAD {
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
}

/// Add a recorded matrix part by part in parallel at its places `slots` (its parts in
/// `table`): `fill(part, sink)` adds part `part` of each stage in stage order, calling
/// [`ReplaySink::begin_part`] before each. The sums are those of adding the parts one after
/// the other. `false`: the entries were not the recorded matrix's, or one was not finite
/// (then some values are added).
pub(super) fn replay_parts<F>(
    (s0, chains): (&mut [f64], &mut [Chain]),
    (slots, table): (&[Slot], &PartTable),
    fill: F,
) -> bool
where
    F: Fn(usize, &mut ReplaySink<'_>) -> Result<(), LinearError> + Sync,
{
    let mut by_chain = vec![None; chains.len()];
    for (p, c) in table.chain.iter().enumerate() {
        if let Some(c) = *c {
            by_chain[c] = Some(p);
        }
    }
    let mut own: Vec<Option<(usize, &mut Chain)>> = (0..table.count).map(|_| None).collect();
    for (c, ch) in chains.iter_mut().enumerate() {
        if let Some(p) = by_chain[c] {
            own[p] = Some((c, ch));
        }
    }
    let mut sinks: Vec<ReplaySink<'_>> = own
        .into_iter()
        .enumerate()
        .map(|(p, ch)| ReplaySink {
            part: p,
            chain: ch,
            slots,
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
                    s0[off] += v;
                }
            }
        }
    }
    whole
}
