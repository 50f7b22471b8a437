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
