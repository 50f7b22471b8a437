//! The number type the physics is written in: `f64` for residuals, dual numbers for exact
//! Jacobian blocks. One generic function per block keeps the residual and its tangent from
//! ever disagreeing.

use nalgebra::{SMatrix, SVector};
use num_dual::{DualNum, DualSVec64};

pub trait Real:
    DualNum<Primitive = f64>
    + Copy
    + nalgebra::Scalar
    + nalgebra::ClosedAddAssign
    + nalgebra::ClosedMulAssign
    + nalgebra::ClosedSubAssign
    + num_traits::Zero
    + num_traits::One
{
    fn c(x: f64) -> Self {
        Self::from(x)
    }
}

impl<T> Real for T where
    T: DualNum<Primitive = f64>
        + Copy
        + nalgebra::Scalar
        + nalgebra::ClosedAddAssign
        + nalgebra::ClosedMulAssign
        + nalgebra::ClosedSubAssign
        + num_traits::Zero
        + num_traits::One
{
}

pub type Dual<const N: usize> = DualSVec64<N>;

/// Independent variables for a block of `N` inputs.
pub fn seed<const N: usize>(x: &SVector<f64, N>) -> SVector<Dual<N>, N> {
    SVector::from_fn(|i, _| Dual::<N>::from_re(x[i]).derivative(i))
}

/// Value and Jacobian (`M x N`) of a block evaluated on seeded duals.
pub fn split<const N: usize, const M: usize>(
    out: &SVector<Dual<N>, M>,
) -> (SVector<f64, M>, SMatrix<f64, M, N>) {
    let val = SVector::from_fn(|i, _| out[i].re);
    let mut jac = SMatrix::<f64, M, N>::zeros();
    for i in 0..M {
        if let Some(e) = out[i].eps.0.as_ref() {
            for j in 0..N {
                jac[(i, j)] = e[j];
            }
        }
    }
    (val, jac)
}

/// What the element physics and the differential gravity ask of their number type: a field
/// with square roots, whose one branch (the tension law's kink) is taken value by value.
/// `f64` and the dual numbers are one value; [`F64x4`] is four elements evaluated at once
/// with, lane by lane, the operations of four `f64` evaluations (so the same bits).
pub trait Field:
    Copy
    + nalgebra::Scalar
    + nalgebra::ClosedAddAssign
    + nalgebra::ClosedSubAssign
    + nalgebra::ClosedMulAssign
    + nalgebra::ClosedDivAssign
    + std::ops::Neg<Output = Self>
    + num_traits::Zero
    + num_traits::One
{
    fn c(x: f64) -> Self;
    fn sqrt(self) -> Self;
    /// `then` where the (real part of the) value is positive, `otherwise` elsewhere (NaN
    /// included).
    fn if_positive(self, then: Self, otherwise: Self) -> Self;
    /// `then` where the value is below `other`, `otherwise` elsewhere.
    fn if_less(self, other: Self, then: Self, otherwise: Self) -> Self;
}

impl<T: Real> Field for T {
    fn c(x: f64) -> Self {
        Self::from(x)
    }

    fn sqrt(self) -> Self {
        DualNum::sqrt(&self)
    }

    fn if_positive(self, then: Self, otherwise: Self) -> Self {
        if self.re() > 0.0 { then } else { otherwise }
    }

    fn if_less(self, other: Self, then: Self, otherwise: Self) -> Self {
        if self.re() < other.re() {
            then
        } else {
            otherwise
        }
    }
}

/// Four `f64` lanes: four tether elements evaluated by one pass of the generic element code.
/// Each operation is the `f64` operation lane by lane (no fused multiply-add, IEEE division
/// and square root, negation a flip of the sign bit, comparisons false on NaN), so a lane's
/// result is bit for bit the scalar evaluation's, and the long dependency chains of one
/// element (its divisions and square roots) run four ways at once. On x86-64 the lanes are
/// two SSE2 registers (every x86-64 CPU has them), or one AVX register in a build for CPUs
/// with AVX (`RUSTFLAGS="-C target-cpu=native"`; the same bits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct F64x4(pub [f64; 4]);

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
mod sse2 {
    use std::arch::x86_64::*;

    pub type V = [__m128d; 2];

    // SAFETY (every function here): SSE2 is part of the x86-64 baseline; `[f64; 4]` is read
    // and written with unaligned loads and stores.
    #[inline(always)]
    pub fn load(a: &[f64; 4]) -> V {
        unsafe { [_mm_loadu_pd(a.as_ptr()), _mm_loadu_pd(a.as_ptr().add(2))] }
    }
    #[inline(always)]
    pub fn store(v: V) -> [f64; 4] {
        let mut out = [0.0; 4];
        unsafe {
            _mm_storeu_pd(out.as_mut_ptr(), v[0]);
            _mm_storeu_pd(out.as_mut_ptr().add(2), v[1]);
        }
        out
    }
    macro_rules! two {
        ($name:ident, $op:ident) => {
            #[inline(always)]
            pub fn $name(a: V, b: V) -> V {
                unsafe { [$op(a[0], b[0]), $op(a[1], b[1])] }
            }
        };
    }
    two!(add, _mm_add_pd);
    two!(sub, _mm_sub_pd);
    two!(mul, _mm_mul_pd);
    two!(div, _mm_div_pd);
    two!(xor, _mm_xor_pd);
    two!(less, _mm_cmplt_pd);
    #[inline(always)]
    pub fn sqrt(a: V) -> V {
        unsafe { [_mm_sqrt_pd(a[0]), _mm_sqrt_pd(a[1])] }
    }
    #[inline(always)]
    pub fn blend(m: V, t: V, o: V) -> V {
        let one =
            |i: usize| unsafe { _mm_or_pd(_mm_and_pd(m[i], t[i]), _mm_andnot_pd(m[i], o[i])) };
        [one(0), one(1)]
    }
}

#[cfg(all(target_arch = "x86_64", any(target_feature = "avx", test)))]
mod avx {
    use std::arch::x86_64::*;

    pub type V = __m256d;

    // SAFETY (every function here): this module is compiled where the build targets CPUs
    // with AVX, and in tests, which call it only after finding AVX on the CPU; unaligned
    // loads and stores.
    #[inline(always)]
    pub fn load(a: &[f64; 4]) -> V {
        unsafe { _mm256_loadu_pd(a.as_ptr()) }
    }
    #[inline(always)]
    pub fn store(v: V) -> [f64; 4] {
        let mut out = [0.0; 4];
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
        out
    }
    macro_rules! one {
        ($name:ident, $op:ident) => {
            #[inline(always)]
            pub fn $name(a: V, b: V) -> V {
                unsafe { $op(a, b) }
            }
        };
    }
    one!(add, _mm256_add_pd);
    one!(sub, _mm256_sub_pd);
    one!(mul, _mm256_mul_pd);
    one!(div, _mm256_div_pd);
    one!(xor, _mm256_xor_pd);
    #[inline(always)]
    pub fn less(a: V, b: V) -> V {
        unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(a, b) }
    }
    #[inline(always)]
    pub fn sqrt(a: V) -> V {
        unsafe { _mm256_sqrt_pd(a) }
    }
    #[inline(always)]
    pub fn blend(m: V, t: V, o: V) -> V {
        unsafe { _mm256_blendv_pd(o, t, m) }
    }
}

/// Lane by lane on plain arrays, where there is no x86-64 (the compiler may vectorise it).
#[cfg(any(not(target_arch = "x86_64"), test))]
mod scalar_lanes {
    pub type V = [f64; 4];

    pub fn load(a: &[f64; 4]) -> V {
        *a
    }
    pub fn store(v: V) -> [f64; 4] {
        v
    }
    macro_rules! lanes {
        ($name:ident, $f:expr) => {
            pub fn $name(a: V, b: V) -> V {
                std::array::from_fn(|i| $f(a[i], b[i]))
            }
        };
    }
    lanes!(add, |x: f64, y: f64| x + y);
    lanes!(sub, |x: f64, y: f64| x - y);
    lanes!(mul, |x: f64, y: f64| x * y);
    lanes!(div, |x: f64, y: f64| x / y);
    lanes!(xor, |x: f64, y: f64| f64::from_bits(
        x.to_bits() ^ y.to_bits()
    ));
    lanes!(less, |x: f64, y: f64| if x < y {
        f64::from_bits(u64::MAX)
    } else {
        0.0
    });
    pub fn sqrt(a: V) -> V {
        a.map(f64::sqrt)
    }
    pub fn blend(m: V, t: V, o: V) -> V {
        std::array::from_fn(|i| if m[i].to_bits() != 0 { t[i] } else { o[i] })
    }
}

macro_rules! lane_type {
    ($ty:ident, $m:ident) => {
        impl $ty {
            #[inline(always)]
            pub fn splat(x: f64) -> Self {
                Self([x; 4])
            }
            #[inline(always)]
            fn zip(self, o: Self, f: impl Fn($m::V, $m::V) -> $m::V) -> Self {
                Self($m::store(f($m::load(&self.0), $m::load(&o.0))))
            }
            /// `then` where `a < b` (ordered: false on NaN), `otherwise` elsewhere.
            #[inline(always)]
            fn select_less(a: Self, b: Self, then: Self, otherwise: Self) -> Self {
                let m = $m::less($m::load(&a.0), $m::load(&b.0));
                Self($m::store($m::blend(m, $m::load(&then.0), $m::load(&otherwise.0))))
            }
        }
        impl From<[f64; 4]> for $ty {
            #[inline(always)]
            fn from(x: [f64; 4]) -> Self {
                Self(x)
            }
        }
        impl From<$ty> for [f64; 4] {
            #[inline(always)]
            fn from(x: $ty) -> Self {
                x.0
            }
        }
        lane_type!(@op $ty, $m, Add, add, AddAssign, add_assign);
        lane_type!(@op $ty, $m, Sub, sub, SubAssign, sub_assign);
        lane_type!(@op $ty, $m, Mul, mul, MulAssign, mul_assign);
        lane_type!(@op $ty, $m, Div, div, DivAssign, div_assign);
        impl std::ops::Neg for $ty {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                self.zip(Self::splat(-0.0), $m::xor)
            }
        }
        impl num_traits::Zero for $ty {
            #[inline(always)]
            fn zero() -> Self {
                Self::splat(0.0)
            }
            fn is_zero(&self) -> bool {
                self.0.iter().all(|a| *a == 0.0)
            }
        }
        impl num_traits::One for $ty {
            #[inline(always)]
            fn one() -> Self {
                Self::splat(1.0)
            }
        }
        impl Field for $ty {
            #[inline(always)]
            fn c(x: f64) -> Self {
                Self::splat(x)
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                Self($m::store($m::sqrt($m::load(&self.0))))
            }
            #[inline(always)]
            fn if_positive(self, then: Self, otherwise: Self) -> Self {
                Self::select_less(Self::splat(0.0), self, then, otherwise)
            }
            #[inline(always)]
            fn if_less(self, other: Self, then: Self, otherwise: Self) -> Self {
                Self::select_less(self, other, then, otherwise)
            }
        }
    };
    (@op $ty:ident, $m:ident, $trait:ident, $method:ident, $assign:ident, $assign_method:ident) => {
        impl std::ops::$trait for $ty {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                self.zip(o, $m::$method)
            }
        }
        impl std::ops::$assign for $ty {
            #[inline(always)]
            fn $assign_method(&mut self, o: Self) {
                *self = self.zip(o, $m::$method);
            }
        }
    };
}

#[cfg(all(target_arch = "x86_64", not(target_feature = "avx")))]
lane_type!(F64x4, sse2);
#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
lane_type!(F64x4, avx);
#[cfg(not(target_arch = "x86_64"))]
lane_type!(F64x4, scalar_lanes);

#[cfg(test)]
mod tests {
    use super::*;

    /// Every lane operation against the `f64` operation, bit for bit, on values that tell
    /// the IEEE cases apart: signed zeros, infinities, NaN, subnormals, ties of a comparison.
    fn lanes_are_f64<L: Field + Into<[f64; 4]> + From<[f64; 4]>>() {
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.5,
            3.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE / 8.0,
            1e300,
            -1e-300,
            2.0f64.sqrt(),
        ];
        let bits = |x: [f64; 4]| x.map(f64::to_bits);
        for (i, &a) in special.iter().enumerate() {
            // Four different partners a lane, so the lanes are not all alike.
            let b: [f64; 4] = std::array::from_fn(|l| special[(i + 3 * l + 1) % special.len()]);
            let (va, vb) = (L::from([a; 4]), L::from(b));
            let each = |f: fn(f64, f64) -> f64| std::array::from_fn(|l| f(a, b[l]));
            assert_eq!(
                bits((va + vb).into()),
                bits(each(|x, y| x + y)),
                "{a} + {b:?}"
            );
            assert_eq!(
                bits((va - vb).into()),
                bits(each(|x, y| x - y)),
                "{a} - {b:?}"
            );
            assert_eq!(
                bits((va * vb).into()),
                bits(each(|x, y| x * y)),
                "{a} * {b:?}"
            );
            assert_eq!(
                bits((va / vb).into()),
                bits(each(|x, y| x / y)),
                "{a} / {b:?}"
            );
            assert_eq!(bits((-vb).into()), bits(b.map(|y| -y)), "-{b:?}");
            assert_eq!(bits(vb.sqrt().into()), bits(b.map(f64::sqrt)), "sqrt {b:?}");
            let (t, o) = (L::from([7.0; 4]), L::from([-0.0; 4]));
            let pos = b.map(|y| if y > 0.0 { 7.0 } else { -0.0 });
            assert_eq!(bits(vb.if_positive(t, o).into()), bits(pos), "{b:?} > 0");
            let less = b.map(|y| if a < y { 7.0 } else { -0.0 });
            assert_eq!(bits(va.if_less(vb, t, o).into()), bits(less), "{a} < {b:?}");
        }
    }

    #[test]
    fn the_lanes_of_this_build_are_f64() {
        lanes_are_f64::<F64x4>();
    }

    /// The plain-array lanes of CPUs other than x86-64, tested here too.
    #[derive(Debug, Clone, Copy, PartialEq)]
    struct Portable([f64; 4]);
    lane_type!(Portable, scalar_lanes);

    #[test]
    fn the_portable_lanes_are_f64() {
        lanes_are_f64::<Portable>();
    }

    /// The AVX lanes of `target-cpu` builds, tested in every build where the CPU has AVX
    /// (here the intrinsics are calls, not inlined: slow, the same arithmetic).
    #[cfg(target_arch = "x86_64")]
    mod avx_lanes {
        use super::super::{Field, avx};

        #[derive(Debug, Clone, Copy, PartialEq)]
        struct Avx([f64; 4]);
        lane_type!(Avx, avx);

        #[test]
        fn the_avx_lanes_are_f64() {
            if std::is_x86_feature_detected!("avx") {
                super::lanes_are_f64::<Avx>();
            } else {
                eprintln!("no AVX on this CPU: the AVX lanes are not tested");
            }
        }
    }
}
