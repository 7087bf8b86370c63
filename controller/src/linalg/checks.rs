//! The input checks every routine runs before it computes: finiteness, shape, symmetry. Each
//! names the matrix it rejects ([`LinalgError`]).

use super::error::LinalgError;
use super::norms::sqrt;
use nalgebra::{allocator::Allocator, DefaultAllocator, Dim, OMatrix};

/// True when every entry is finite.
pub fn all_finite<R: Dim, C: Dim>(m: &OMatrix<f64, R, C>) -> bool
where
    DefaultAllocator: Allocator<R, C>,
{
    m.as_slice().iter().all(|v| v.is_finite())
}

pub(crate) fn check_finite<R: Dim, C: Dim>(
    m: &OMatrix<f64, R, C>,
    what: &'static str,
) -> Result<(), LinalgError>
where
    DefaultAllocator: Allocator<R, C>,
{
    check_finite_slice(m.as_slice(), what)
}

/// [`check_finite`] of a slice (the column-major buffers of the slice kernels).
#[inline]
pub(crate) fn check_finite_slice(s: &[f64], what: &'static str) -> Result<(), LinalgError> {
    if s.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(LinalgError::NonFinite { what })
    }
}

pub(crate) fn check_shape<R: Dim, C: Dim>(
    m: &OMatrix<f64, R, C>,
    rows: usize,
    cols: usize,
    what: &'static str,
) -> Result<(), LinalgError>
where
    DefaultAllocator: Allocator<R, C>,
{
    if m.nrows() == rows && m.ncols() == cols {
        Ok(())
    } else {
        Err(LinalgError::DimensionMismatch {
            what,
            expected: (rows, cols),
            got: (m.nrows(), m.ncols()),
        })
    }
}

/// Relative asymmetry `||M - M'||_F / ||M||_F` (0 for the zero matrix); errors above `tol`.
pub(crate) fn check_symmetric<D: Dim>(
    m: &OMatrix<f64, D, D>,
    tol: f64,
    what: &'static str,
) -> Result<(), LinalgError>
where
    DefaultAllocator: Allocator<D, D>,
{
    let n = m.nrows();
    let s = m.as_slice();
    // Each pair (i, j), i > j, once: it adds 2 (a - b)^2 to ||M - M'||_F^2 and a^2 + b^2 to
    // ||M||_F^2 (half the strided reads of the full double loop; the CARE checks Q every call).
    let mut num = 0.0;
    let mut den = 0.0;
    for j in 0..n {
        let d = s[j * n + j];
        den += d * d;
        for i in j + 1..n {
            let a = s[j * n + i];
            let b = s[i * n + j];
            num += 2.0 * ((a - b) * (a - b));
            den += a * a + b * b;
        }
    }
    if num <= tol * tol * den {
        Ok(())
    } else {
        let asymmetry = if den > 0.0 {
            sqrt(num / den)
        } else {
            f64::INFINITY
        };
        Err(LinalgError::NotSymmetric { what, asymmetry })
    }
}
