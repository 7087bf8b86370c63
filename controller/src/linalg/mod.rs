//! Dense linear algebra the regulator needs, written here so that it is bounded, allocation-free
//! and reports residuals: solves with condition estimates, Lyapunov, matrix exponential, CARE.
//! One decomposition per file: `lu`, `cholesky`, `qr`, the real Schur form (`schur`), with the
//! condition estimate (`condition`) and the raw-slice kernels (`dense`, `quasi_triangular`)
//! apart from the typed front ends.
//!
//! Every routine is generic over nalgebra dimensions (`Const<N>` in flight, `Dyn` on the host)
//! and works on caller-owned workspaces: a call allocates nothing and never panics. Matrices are
//! column-major; the numerical kernels run on the contiguous column slices of the workspace.

pub(crate) mod bartels_stewart;
pub mod care;
pub mod cholesky;
pub(crate) mod condition;
pub(crate) mod dense;
pub mod expm;
pub mod lu;
pub mod lyapunov;
pub(crate) mod qr;
pub(crate) mod quasi_triangular;
mod schur;

pub use care::{
    Accuracy, BalancedScratch, CareAllocator, CareOptions, CarePath, CareReport, CareWorkspace,
    Lent, SolutionReport, LENT_BLOCKS,
};
pub use cholesky::{CholeskyWorkspace, PivotRange};
pub use expm::{
    expm, expm_quasi_triangular, expm_quasi_triangular_in, expm_scaled, ExpmReport, ExpmVectors,
    ExpmWorkspace, EXPM_MATRICES,
};
pub use lu::{LuReport, LuWorkspace, SolveReport};
pub use lyapunov::{lyapunov, LyapunovForm, LyapunovReport, LyapunovWorkspace, SchurForm};

use core::fmt;
use nalgebra::{allocator::Allocator, ArrayStorage, DefaultAllocator, Dim, OMatrix, SMatrix};

/// A fixed-size matrix with every entry `zero`, usable in a `const` (nalgebra's `zeros` is not
/// a `const fn`): the compile-time buffers of an unconfigured controller, which a slot takes
/// by a copy of constant memory instead of stack temporaries.
pub(crate) const fn filled<T: Copy, const R: usize, const C: usize>(zero: T) -> SMatrix<T, R, C> {
    SMatrix::from_array_storage(ArrayStorage([[zero; R]; C]))
}

/// What went wrong in a linear-algebra routine. `what` names the matrix or stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinalgError {
    /// An input (or an intermediate result) contains NaN or an infinity.
    NonFinite { what: &'static str },
    /// Operand shapes do not agree.
    DimensionMismatch {
        what: &'static str,
        expected: (usize, usize),
        got: (usize, usize),
    },
    /// A matrix that must be symmetric is not (relative asymmetry given).
    NotSymmetric { what: &'static str, asymmetry: f64 },
    /// LU met a zero pivot at `index`, or the matrix is singular to working precision
    /// (`rcond` is the reciprocal 1-norm condition estimate, 0 for an exact zero pivot).
    Singular {
        what: &'static str,
        index: usize,
        rcond: f64,
    },
    /// Cholesky met a non-positive pivot at `index`.
    NotPositiveDefinite { what: &'static str, index: usize },
    /// A Lyapunov / Sylvester operator is singular: eigenvalues with `lambda_i + lambda_j ~ 0`.
    SingularLyapunovOperator { what: &'static str },
    /// The real Schur (QR) iteration did not converge.
    SchurFailed { what: &'static str },
    /// An iteration stopped after `iterations` steps with relative residual `residual`.
    NoConvergence {
        what: &'static str,
        iterations: usize,
        residual: f64,
    },
    /// The Hamiltonian has eigenvalues on (or numerically on) the imaginary axis, or the invariant
    /// subspace is not a graph: no stabilising solution exists.
    NoStabilizingSolution { what: &'static str },
    /// As above for the anti-stabilising solution (e.g. an uncontrollable stable mode).
    NoAntiStabilizingSolution { what: &'static str },
    /// A matrix that must be upper quasi-triangular (a real Schur form) has a nonzero entry at
    /// `(row, col)` below its structure.
    NotQuasiTriangular {
        what: &'static str,
        row: usize,
        col: usize,
    },
    /// A result that must be (anti-)stable is not: `max_real_part` of its spectrum.
    NotStable {
        what: &'static str,
        max_real_part: f64,
    },
    /// API misuse, not a numerical failure: a call that needs an earlier one (a factorisation,
    /// a solution, a Schur form) came before it. `what` names the missing prerequisite.
    NotReady { what: &'static str },
}

impl fmt::Display for LinalgError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            LinalgError::NonFinite { what } => write!(f, "non-finite value (NaN/Inf) in {what}"),
            LinalgError::DimensionMismatch { what, expected, got } => write!(
                f,
                "dimension mismatch in {what}: expected {}x{}, got {}x{}",
                expected.0, expected.1, got.0, got.1
            ),
            LinalgError::NotSymmetric { what, asymmetry } => {
                write!(f, "{what} is not symmetric (relative asymmetry {asymmetry:e})")
            }
            LinalgError::Singular { what, index, rcond } => {
                write!(f, "{what} is singular (pivot {index}, rcond estimate {rcond:e})")
            }
            LinalgError::NotPositiveDefinite { what, index } => {
                write!(f, "{what} is not positive definite (pivot {index})")
            }
            LinalgError::SingularLyapunovOperator { what } => write!(
                f,
                "Lyapunov operator of {what} is singular (eigenvalues with lambda_i + lambda_j = 0)"
            ),
            LinalgError::SchurFailed { what } => {
                write!(f, "real Schur iteration did not converge for {what}")
            }
            LinalgError::NoConvergence { what, iterations, residual } => write!(
                f,
                "{what}: no convergence after {iterations} iterations (relative residual {residual:e})"
            ),
            LinalgError::NoStabilizingSolution { what } => {
                write!(f, "no stabilising solution: {what}")
            }
            LinalgError::NoAntiStabilizingSolution { what } => {
                write!(f, "no anti-stabilising solution: {what}")
            }
            LinalgError::NotQuasiTriangular { what, row, col } => {
                write!(f, "{what} is not upper quasi-triangular (entry ({row}, {col}))")
            }
            LinalgError::NotStable { what, max_real_part } => {
                write!(f, "{what} is not stable as required (max real part {max_real_part:e})")
            }
            LinalgError::NotReady { what } => {
                write!(f, "called out of order: {what} is not available yet")
            }
        }
    }
}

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

/// Replace a square matrix by its symmetric part `(M + M') / 2`.
pub(crate) fn symmetrize<D: Dim>(m: &mut OMatrix<f64, D, D>)
where
    DefaultAllocator: Allocator<D, D>,
{
    let n = m.nrows();
    let s = m.as_mut_slice();
    for j in 0..n {
        for i in (j + 1)..n {
            let v = 0.5 * (s[j * n + i] + s[i * n + j]);
            s[j * n + i] = v;
            s[i * n + j] = v;
        }
    }
}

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

/// Deterministic uniform numbers in [-0.5, 0.5) (the workspace's one test generator,
/// `test_support::Rng`) for the unit tests' random matrices.
#[cfg(test)]
pub(crate) fn test_uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut rng = test_support::Rng::new(seed);
    move || rng.sym(0.5)
}
