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

/// `x <- A^-1 x` with the factors of [`lu_factor`]. (Loops of fixed length for the sizes of
/// a sail's groups measured 1.07-1.09x on the 100 x 32 sail, under the 10 % a special path
/// must pay: BENCHMARKS.md.)
pub(super) fn lu_solve<T: Factor>(a: &[T], n: usize, piv: &[u32], x: &mut [f64]) {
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
pub(super) fn sub_columns<T: Factor>(y: &mut [f64], w: &[T], t: &[f64]) {
    let n = y.len();
    for (k, &f) in t.iter().enumerate() {
        if f != 0.0 {
            for (yi, &wi) in y.iter_mut().zip(&w[k * n..(k + 1) * n]) {
                *yi -= wi.into() * f;
            }
        }
    }
}

/// The largest `|v|` of `v` (0 for none).
pub(super) fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

/// A last row's window `row` times its three slices of unknowns.
pub(super) fn row_dot<T: Factor>(row: &[T], (xk, xe, xd): (&[f64], &[f64], &[f64])) -> f64 {
    let (rk, rest) = row.split_at(xk.len());
    let (re, rd) = rest.split_at(xe.len());
    dot(rk, xk) + dot(re, xe) + dot(rd, xd)
}

/// `a . b` in four interleaved partial sums (a sequential sum waits on each add).
pub(super) fn dot<T: Factor>(a: &[T], b: &[f64]) -> f64 {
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
