//! Matrix norms (1-norm, overflow-safe Frobenius) on nalgebra matrices and on the
//! column-major slices of the kernels, and the correctly rounded square root they use.

use nalgebra::{allocator::Allocator, DefaultAllocator, Dim, OMatrix};

/// Matrix 1-norm (max column sum) of a column-major `nrows x ncols` slice.
pub(crate) fn norm1_slice(a: &[f64], nrows: usize) -> f64 {
    if nrows == 0 {
        return 0.0;
    }
    a.chunks_exact(nrows)
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Correctly rounded square root: the CPU's own instruction where there is one (see the
/// `native-sqrt` crate for why not `libm::sqrt` on x86-64), else `libm`.
pub(crate) use native_sqrt::sqrt;

/// Frobenius norm of a slice.
pub(crate) fn fro_slice(a: &[f64]) -> f64 {
    // Plain sum of squares (four accumulators) when it neither overflows nor underflows;
    // otherwise the scaled sum, so badly scaled benchmark data is measured correctly.
    let mut acc = [0.0f64; 4];
    let mut chunks = a.chunks_exact(4);
    for c in &mut chunks {
        acc[0] += c[0] * c[0];
        acc[1] += c[1] * c[1];
        acc[2] += c[2] * c[2];
        acc[3] += c[3] * c[3];
    }
    for v in chunks.remainder() {
        acc[0] += v * v;
    }
    let s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    if s.is_finite() && s > 1e-280 && s < 1e280 {
        return sqrt(s);
    }
    let amax = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if amax == 0.0 || !amax.is_finite() {
        return amax;
    }
    let inv = 1.0 / amax;
    let s: f64 = a.iter().map(|v| (v * inv) * (v * inv)).sum();
    amax * sqrt(s)
}

/// Matrix 1-norm.
pub fn norm1<R: Dim, C: Dim>(m: &OMatrix<f64, R, C>) -> f64
where
    DefaultAllocator: Allocator<R, C>,
{
    norm1_slice(m.as_slice(), m.nrows())
}

/// Frobenius norm (overflow-safe).
pub fn norm_fro<R: Dim, C: Dim>(m: &OMatrix<f64, R, C>) -> f64
where
    DefaultAllocator: Allocator<R, C>,
{
    fro_slice(m.as_slice())
}
