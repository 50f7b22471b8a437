//! How the model is integrated: the 2-stage Gauss-Legendre collocation of the DAE, Newton on
//! its stage equations, and the sparse linear solver. Nothing here knows tether physics: the
//! model is seen only through [`Dae`].

pub mod adaptive;
mod assembly;
mod block;
mod chain;
pub mod gauss_legendre;
mod lanes;
pub mod linear;
pub mod lu;
pub mod newton;
mod refactor;
pub mod structured;

use std::ops::Range;

use rayon::prelude::*;

/// Vectors from this length on are shared among the threads by [`chunks_mut`] (a 100 x 32
/// sail's stage vectors are 26,000 and 60,000 long); shorter ones, a few microseconds a
/// pass, stay on the calling thread.
const PARALLEL_LEN: usize = 16_384;
const CHUNK: usize = 4_096;

/// Whether a vector this long is shared among the threads (the length first: a short one
/// never asks the pool).
fn shared(len: usize) -> bool {
    len >= PARALLEL_LEN && rayon::current_num_threads() > 1
}

/// `f(offset, part)` over consecutive parts of `out`, on the pool's threads where `out` is
/// long and there is more than one. For elementwise work: each entry is computed as in one
/// pass over the whole, so the results are the same bits for every thread count.
pub fn chunks_mut<T: Send>(out: &mut [T], f: impl Fn(usize, &mut [T]) + Sync) {
    if shared(out.len()) {
        out.par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, part)| f(c * CHUNK, part));
    } else {
        f(0, out);
    }
}

/// `dst` made a copy of `src` (as `clone_from`), long ones by the pool's threads.
pub fn copy_into(dst: &mut Vec<f64>, src: &[f64]) {
    dst.resize(src.len(), 0.0);
    chunks_mut(dst, |o, d| d.copy_from_slice(&src[o..o + d.len()]));
}

/// [`chunks_mut`] over two vectors of the same length at once.
pub fn chunks_mut2<T: Send>(
    a: &mut [T],
    b: &mut [T],
    f: impl Fn(usize, &mut [T], &mut [T]) + Sync,
) {
    assert_eq!(a.len(), b.len());
    if shared(a.len()) {
        a.par_chunks_mut(CHUNK)
            .zip(b.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (a, b))| f(c * CHUNK, a, b));
    } else {
        f(0, a, b);
    }
}

/// A semi-explicit index-2 DAE `A(z) z' = f(z, lambda, t)`, `G(z) z' -> 0` written as the
/// residual of one Runge-Kutta stage: rows `[A(z) k - f(z, lambda, t); g(z, t)]` with the
/// constraints at velocity level.
pub trait Dae: Sync {
    fn n_states(&self) -> usize;
    fn n_multipliers(&self) -> usize;
    /// Changes whenever the sparsity pattern of the Jacobian does (a mesh change).
    fn structure(&self) -> u64;
    fn residual(&self, t: f64, z: &[f64], k: &[f64], lam: &[f64], r: &mut [f64]);
    /// [`Self::residual`] with its state rows in `rz` and its multiplier rows in `rl`: the
    /// stage system keeps the two apart in its Newton vector. By default through `scratch`;
    /// a model that writes them in place saves a copy of every row per evaluation.
    fn residual_split(
        &self,
        t: f64,
        (z, k, lam): (&[f64], &[f64], &[f64]),
        rz: &mut [f64],
        rl: &mut [f64],
        scratch: &mut Vec<f64>,
    ) {
        scratch.resize(rz.len() + rl.len(), 0.0);
        self.residual(t, z, k, lam, scratch);
        rz.copy_from_slice(&scratch[..rz.len()]);
        rl.copy_from_slice(&scratch[rz.len()..]);
    }
    /// The three partial derivatives of the stage residual. For a fixed `structure()` the
    /// entries must be pushed in the same order every call (their values may be zero).
    fn jacobian(&self, t: f64, z: &[f64], k: &[f64], lam: &[f64], jac: &mut StageJacobian);
    /// [`Self::jacobian`] handed over in parts, for a solver that adds the entries into its
    /// own storage as they come: `part` gets `jac` holding one part's entries, which are then
    /// cleared. Each part's lists are [`Self::jacobian`]'s entries of that part in their order,
    /// and the parts come in order. A model whose parts are independent pieces (the sail:
    /// the hub, then each tether) keeps only one piece's entries at a time, a small fraction
    /// of a large mesh's. By default the whole Jacobian is one part.
    fn jacobian_parts(
        &self,
        t: f64,
        (z, k, lam): (&[f64], &[f64], &[f64]),
        jac: &mut StageJacobian,
        part: &mut dyn FnMut(&StageJacobian),
    ) {
        self.jacobian(t, z, k, lam, jac);
        part(jac);
        jac.clear();
    }
    /// How many parts [`Self::jacobian_parts`] hands over.
    fn jacobian_part_count(&self) -> usize {
        1
    }
    /// Part `part` of [`Self::jacobian_parts`] alone, in `jac` (cleared first): the same
    /// entries in the same order. Different parts may be asked for at once, from several
    /// threads: a solver that keeps each part's entries apart adds them in parallel.
    fn jacobian_part(
        &self,
        t: f64,
        (z, k, lam): (&[f64], &[f64], &[f64]),
        part: usize,
        jac: &mut StageJacobian,
    ) {
        assert_eq!(part, 0, "a model of one Jacobian part");
        jac.clear();
        self.jacobian(t, z, k, lam, jac);
    }
    /// How the unknowns couple, for the structured linear solver (`None`: no structure to
    /// follow, the general sparse LU is used). Read once per `structure()`.
    fn coupling(&self) -> Option<Coupling> {
        None
    }
}

/// Some of a stage's unknowns: states and multipliers given as index ranges.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Group {
    pub states: Range<usize>,
    pub multipliers: Range<usize>,
    /// Those of `states` whose stage rows involve only the group's other unknowns and
    /// themselves, on a non-zero diagonal (a node's positions: `k_x - v`). The structured
    /// solver eliminates them inside their group, which shrinks every block it factorises.
    pub local: Range<usize>,
    /// `(state, multiplier)` pairs of a prescribed state: the multiplier's constraint row
    /// involves only that state, and the multiplier enters only that state's row (a node's
    /// material coordinate, whose velocity is prescribed; the multiplier is the force that
    /// prescribes it). The state's stage derivatives then follow from the constraint alone,
    /// and the multiplier from the state's row once everything else is known: the structured
    /// solver takes both out of the blocks it factorises, on systems large enough for that to
    /// pay (`gauss_legendre`). (A local state may depend on a prescribed one.)
    pub prescribed: Vec<(usize, usize)>,
}

/// The coupling of a stage's unknowns: chains of groups, each group coupled only to its
/// neighbours in its chain and to the `border`; different chains couple only through the
/// border. Every state and multiplier is in exactly one group. (The sail: each tether a
/// chain of its nodes, the hub the border.)
#[derive(Debug, Clone, Default)]
pub struct Coupling {
    pub border: Vec<Group>,
    pub chains: Vec<Vec<Group>>,
    /// Per chain, the earlier chain it is like, if any ([`Like`]); empty: none is.
    pub alike: Vec<Option<Like>>,
}

/// A chain like an earlier one, its `leader`: the same groups, and Newton blocks about the
/// leader's turned by `turn` (a rotation, row-major): `A = T A_leader T^T`, `T` turning each
/// 3-vector of the chain's unknowns. The tethers of a sail on one mesh are alike, turned by
/// the azimuth between their anchors about the spin axis. The structured solver may solve
/// such a chain with its leader's factors, turned ([`structured`]): a simplified-Newton
/// matrix, which Newton's residual test checks as it checks one reused from an earlier step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Like {
    pub leader: usize,
    pub turn: [[f64; 3]; 3],
}

/// Coordinate lists `(row, col, value)`; duplicates add. The indices are `usize` or, where
/// the lists are long and stored (a stage Jacobian: ~200 entries an element), `u32`.
#[derive(Debug, Clone)]
pub struct Triplets<I = usize> {
    pub rows: Vec<I>,
    pub cols: Vec<I>,
    pub vals: Vec<f64>,
}

impl<I> Default for Triplets<I> {
    fn default() -> Self {
        Self {
            rows: Vec::new(),
            cols: Vec::new(),
            vals: Vec::new(),
        }
    }
}

/// Ask the kernel to back the unused capacity of `v` with 2 MiB pages where it is large
/// (Linux `madvise(MADV_HUGEPAGE)`; elsewhere nothing). Why: a long mesh's first matrix
/// writes a few hundred MB of fresh storage once, and with 4 KiB pages each page costs a
/// fault (4 x 10,000 elements: ~110,000 faults, a quarter of the first step). Only whole huge
/// pages inside the capacity are advised, and only touched ones become memory, so memory
/// stays what is written, to within 2 MiB a list. Where the kernel's setting is `always`
/// or `never` it changes nothing; it never changes values.
pub fn advise_huge_pages<T>(v: &Vec<T>) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let size = std::mem::size_of::<T>();
        let base = v.as_ptr() as usize;
        let start = (base + v.len() * size).next_multiple_of(HUGE);
        let end = (base + v.capacity() * size) & !(HUGE - 1);
        if size > 0 && end > start {
            // SAFETY: the range lies inside `v`'s allocation; the advice changes only how
            // the kernel backs those pages, never their contents, and a failure is harmless.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}

/// A matrix index as stored in [`Triplets`].
pub trait Index: Copy {
    fn from_usize(i: usize) -> Self;
    fn get(self) -> usize;
}

impl Index for usize {
    #[inline]
    fn from_usize(i: usize) -> Self {
        i
    }
    #[inline]
    fn get(self) -> usize {
        self
    }
}

impl Index for u32 {
    /// Panics on an index of 2^32 or more (a stage Jacobian of over 4 billion unknowns).
    #[inline]
    fn from_usize(i: usize) -> Self {
        u32::try_from(i).expect("matrix index beyond u32")
    }
    #[inline]
    fn get(self) -> usize {
        self as usize
    }
}

impl<I: Index> Triplets<I> {
    pub fn clear(&mut self) {
        self.rows.clear();
        self.cols.clear();
        self.vals.clear();
    }

    /// Room for `n` more entries (a first Jacobian of a long mesh then grows no list by
    /// copies), new room advised for huge pages ([`advise_huge_pages`]).
    pub fn reserve(&mut self, n: usize) {
        let spare = |c: usize, l: usize| c - l >= n;
        if spare(self.rows.capacity(), self.rows.len())
            && spare(self.cols.capacity(), self.cols.len())
            && spare(self.vals.capacity(), self.vals.len())
        {
            return;
        }
        self.rows.reserve(n);
        self.cols.reserve(n);
        self.vals.reserve(n);
        advise_huge_pages(&self.rows);
        advise_huge_pages(&self.cols);
        advise_huge_pages(&self.vals);
    }

    #[inline]
    pub fn push(&mut self, r: usize, c: usize, v: f64) {
        self.rows.push(I::from_usize(r));
        self.cols.push(I::from_usize(c));
        self.vals.push(v);
    }

    /// A dense block `m` whose row `i` goes to `rows[i]` and column `j` to `cols[j]`.
    pub fn block<const R: usize, const C: usize>(
        &mut self,
        rows: &[usize; R],
        cols: &[usize; C],
        m: &nalgebra::SMatrix<f64, R, C>,
    ) {
        // Column by column, as whole slices: one capacity check per list and column instead
        // of three per entry (a stage Jacobian is ~200 entries an element, mostly blocks).
        if R == 0 {
            return;
        }
        let rs: [I; R] = rows.map(I::from_usize);
        for (&c, col) in cols.iter().zip(m.as_slice().chunks_exact(R)) {
            self.rows.extend_from_slice(&rs);
            self.cols.extend(std::iter::repeat_n(I::from_usize(c), R));
            self.vals.extend_from_slice(col);
        }
    }

    /// Entry `n`: `(row, col, value)`.
    #[inline]
    pub fn get(&self, n: usize) -> (usize, usize, f64) {
        (self.rows[n].get(), self.cols[n].get(), self.vals[n])
    }

    pub fn len(&self) -> usize {
        self.vals.len()
    }

    pub fn is_empty(&self) -> bool {
        self.vals.is_empty()
    }
}

/// `d r / d k`, `d r / d z` and `d r / d lambda` of one stage residual.
#[derive(Debug, Default, Clone)]
pub struct StageJacobian {
    pub dk: Triplets<u32>,
    pub dz: Triplets<u32>,
    pub dl: Triplets<u32>,
}

impl StageJacobian {
    pub fn clear(&mut self) {
        self.dk.clear();
        self.dz.clear();
        self.dl.clear();
    }
}
