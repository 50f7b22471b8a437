//! Dense kernels on the small blocks of one group of unknowns (6-30 wide) of the structured
//! LU: LU with partial pivoting, its solve, and matrix-vector updates, on factors stored in
//! double or rounded to single precision. Plain loops, fixed-length ones for the sizes a
//! sail's groups take.

/// `len` zeros written into fresh memory. (`vec![0.0; len]` takes pages the kernel has
/// not yet given: the first `+=` on one reads it, which maps the shared zero page, and its
/// write then faults again to copy it. Written first, each page faults once.)
pub(super) fn written_zeros(len: usize) -> Vec<f64> {
    let mut v = Vec::with_capacity(len);
    super::advise_huge_pages(&v);
    v.resize(len, 0.0);
    v
}

/// A vector that chains write in parallel, each only its own unknowns' entries.
pub(super) struct Disjoint(pub(super) *mut f64, pub(super) usize);

// SAFETY: shared only by `StructuredLu::solve` among chains that write disjoint entries.
unsafe impl Sync for Disjoint {}

/// A stored factor entry: double, or rounded to single ([`FactorPrecision`]).
pub(super) trait Factor: Copy + Into<f64> + Send + Sync {}
impl Factor for f64 {}
impl Factor for f32 {}
impl Factor for ViaSingle {}

/// A double read as if it had been stored in single precision: a solve through these gives
/// the bits of the same solve with the rounded factors, without storing them.
#[derive(Clone, Copy)]
#[repr(transparent)]
pub(super) struct ViaSingle(pub(super) f64);

impl From<ViaSingle> for f64 {
    #[inline(always)]
    fn from(x: ViaSingle) -> f64 {
        f64::from(x.0 as f32)
    }
}

/// `v`'s entries read as [`ViaSingle`].
pub(super) fn via_single(v: &[f64]) -> &[ViaSingle] {
    // SAFETY: `ViaSingle` is a transparent wrapper of `f64`.
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<ViaSingle>(), v.len()) }
}

/// Round `v` to single precision in place: entry `i` goes to bytes `4i..4i + 4` of its
/// storage, read back by [`single_view`]. Ascending, every double is read before a single
/// is written over its bytes (entry `i >= 1` starts at byte `8i >= 4i + 4`). No new memory
/// (a copy's fresh pages fault in one by one: 8 ms of a 15 ms factorisation at 4 x 1,000).
pub(super) fn round_in_place(v: &mut [f64]) {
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
pub(super) fn single_view(v: &[f64]) -> &[f32] {
    // SAFETY: `v`'s storage holds `8 len` bytes, of which the first `4 len` are read as
    // `len` singles (any bits are a valid `f32`, and `f64` alignment covers `f32`'s).
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<f32>(), v.len()) }
}

/// `LU = P A` in place (column-major `n x n`), partial pivoting. `Err(k)`: the pivot at `k`
/// is not above `tiny` (zero for `tiny = 0`).
pub(super) fn lu_factor(a: &mut [f64], n: usize, piv: &mut [u32], tiny: f64) -> Result<(), usize> {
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

/// The solve kernels below are written for `L` lanes: `L` systems of the same shape, each
/// value of all of them in one `[T; L]` (the chains of [`super::lanes`]); a single system is
/// one lane ([`one`], [`one_mut`]). Each lane gets exactly the operations a lone system would,
/// in the same order, skipping the same zeros: the same bits either way. The factors they
/// apply are each lane's own (`[T; L]`), or one set for every lane ([`Shared`]).
pub(super) trait LaneFactor<const L: usize>: Copy + Send + Sync {
    /// The entry lane `l` applies.
    fn lane(&self, l: usize) -> f64;
}

impl<T: Factor, const L: usize> LaneFactor<L> for [T; L] {
    #[inline(always)]
    fn lane(&self, l: usize) -> f64 {
        self[l].into()
    }
}

/// A factor entry applied in every lane: a leader's factors, solving its followers side by
/// side ([`super::lanes::Followers`]).
#[derive(Clone, Copy)]
#[repr(transparent)]
pub(super) struct Shared<T>(T);

impl<T: Factor, const L: usize> LaneFactor<L> for Shared<T> {
    #[inline(always)]
    fn lane(&self, _: usize) -> f64 {
        self.0.into()
    }
}

/// `v`'s entries, each for every lane.
pub(super) fn shared<T>(v: &[T]) -> &[Shared<T>] {
    // SAFETY: `Shared` is a transparent wrapper of `T`.
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<Shared<T>>(), v.len()) }
}

pub(super) fn one<T>(v: &[T]) -> &[[T; 1]] {
    v.as_chunks::<1>().0
}

/// [`one`] of a mutable slice.
pub(super) fn one_mut<T>(v: &mut [T]) -> &mut [[T; 1]] {
    v.as_chunks_mut::<1>().0
}

/// `y[i] -= a[i] f` in every lane whose `f` is not zero (a lone system skips the whole
/// column where its `f` is zero: the same values).
#[inline(always)]
fn sub_scaled<E: LaneFactor<L>, const L: usize>(y: &mut [[f64; L]], a: &[E], f: [f64; L]) {
    if f.iter().all(|&v| v == 0.0) {
        return;
    }
    for (yi, ai) in y.iter_mut().zip(a) {
        for l in 0..L {
            // A select, not a branch: the lanes stay in one vector (the 100 x 32 sail
            // 1.13x faster, BENCHMARKS.md).
            let v = yi[l] - ai.lane(l) * f[l];
            yi[l] = if f[l] != 0.0 { v } else { yi[l] };
        }
    }
}

/// `x <- A^-1 x` with the factors of [`lu_factor`]. (Loops of fixed length for the sizes of
/// a sail's groups measured 1.07-1.09x on the 100 x 32 sail, under the 10 % a special path
/// must pay: BENCHMARKS.md.)
pub(super) fn lu_solve<T: Factor>(a: &[T], n: usize, piv: &[u32], x: &mut [f64]) {
    lu_solve_lanes(one(a), n, one(piv), one_mut(x));
}

/// [`lu_solve`] in lanes, each lane with its own pivots.
pub(super) fn lu_solve_lanes<E: LaneFactor<L>, const L: usize>(
    a: &[E],
    n: usize,
    piv: &[[u32; L]],
    x: &mut [[f64; L]],
) {
    for k in 0..n {
        for l in 0..L {
            let p = piv[k][l] as usize;
            let (xk, xp) = (x[k][l], x[p][l]);
            x[k][l] = xp;
            x[p][l] = xk;
        }
    }
    for k in 0..n {
        let f = x[k];
        sub_scaled(&mut x[k + 1..n], &a[k * n + k + 1..(k + 1) * n], f);
    }
    for k in (0..n).rev() {
        for l in 0..L {
            x[k][l] /= a[k * n + k].lane(l);
        }
        let f = x[k];
        sub_scaled(&mut x[..k], &a[k * n..k * n + k], f);
    }
}

/// [`lu_solve`] of each column of `x` (consecutive columns of length `n`).
pub(super) fn lu_solve_columns(a: &[f64], n: usize, piv: &[u32], x: &mut [f64]) {
    for c in x.chunks_exact_mut(n) {
        lu_solve(a, n, piv, c);
    }
}

/// `y <- y - A x`, `A` column-major `y.len() x x.len()`, with loops of fixed length for the
/// sizes of a sail's groups (unrolled, in registers): 1.08-1.13x on the 100 x 32 sail
/// (BENCHMARKS.md).
pub(super) fn sub_matvec<T: Factor>(y: &mut [f64], a: &[T], x: &[f64]) {
    sub_matvec_lanes(one_mut(y), one(a), one(x));
}

/// [`sub_matvec`] in lanes.
pub(super) fn sub_matvec_lanes<E: LaneFactor<L>, const L: usize>(
    y: &mut [[f64; L]],
    a: &[E],
    x: &[[f64; L]],
) {
    match y.len() {
        6 => sub_matvec_n::<6, E, L>(y, a, x),
        8 => sub_matvec_n::<8, E, L>(y, a, x),
        10 => sub_matvec_n::<10, E, L>(y, a, x),
        12 => sub_matvec_n::<12, E, L>(y, a, x),
        16 => sub_matvec_n::<16, E, L>(y, a, x),
        _ => {
            let r = y.len();
            for (j, &f) in x.iter().enumerate() {
                sub_scaled(y, &a[j * r..(j + 1) * r], f);
            }
        }
    }
}

#[inline(always)]
fn sub_matvec_n<const R: usize, E: LaneFactor<L>, const L: usize>(
    y: &mut [[f64; L]],
    a: &[E],
    x: &[[f64; L]],
) {
    let mut acc: [[f64; L]; R] = y[..R].try_into().expect("block size");
    for (col, f) in a[..R * x.len()].chunks_exact(R).zip(x) {
        for i in 0..R {
            for l in 0..L {
                acc[i][l] -= col[i].lane(l) * f[l];
            }
        }
    }
    y[..R].copy_from_slice(&acc);
}

/// `y <- y - W t`, `W` column-major with `t.len()` columns of `y.len()`.
pub(super) fn sub_columns<T: Factor>(y: &mut [f64], w: &[T], t: &[f64]) {
    sub_columns_lanes(one_mut(y), one(w), one(t));
}

/// [`sub_columns`] in lanes.
pub(super) fn sub_columns_lanes<E: LaneFactor<L>, const L: usize>(
    y: &mut [[f64; L]],
    w: &[E],
    t: &[[f64; L]],
) {
    let n = y.len();
    for (k, &f) in t.iter().enumerate() {
        sub_scaled(y, &w[k * n..(k + 1) * n], f);
    }
}

/// The largest `|v|` of `v` (0 for none).
pub(super) fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

/// A last row's window `row` times its three slices of unknowns.
pub(super) fn row_dot<T: Factor>(row: &[T], (xk, xe, xd): (&[f64], &[f64], &[f64])) -> f64 {
    row_dot_lanes(one(row), (one(xk), one(xe), one(xd)))[0]
}

/// A last row's window in lanes: its kept, eliminated and determined unknowns.
pub(super) type Window<'a, const L: usize> = (&'a [[f64; L]], &'a [[f64; L]], &'a [[f64; L]]);

/// [`row_dot`] in lanes.
pub(super) fn row_dot_lanes<E: LaneFactor<L>, const L: usize>(
    row: &[E],
    (xk, xe, xd): Window<'_, L>,
) -> [f64; L] {
    let (rk, rest) = row.split_at(xk.len());
    let (re, rd) = rest.split_at(xe.len());
    let (k, e, d) = (dot(rk, xk), dot(re, xe), dot(rd, xd));
    std::array::from_fn(|l| k[l] + e[l] + d[l])
}

/// `a . b` in four interleaved partial sums (a sequential sum waits on each add), per lane.
fn dot<E: LaneFactor<L>, const L: usize>(a: &[E], b: &[[f64; L]]) -> [f64; L] {
    let mut s = [[0.0; L]; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for i in 0..4 {
            for l in 0..L {
                s[i][l] += x[i].lane(l) * y[i][l];
            }
        }
    }
    std::array::from_fn(|l| {
        let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x.lane(l) * y[l]).sum();
        (s[0][l] + s[1][l]) + (s[2][l] + s[3][l]) + tail
    })
}
