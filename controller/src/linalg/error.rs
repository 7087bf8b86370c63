//! The one error type of the linear algebra: what went wrong and in which matrix or stage
//! (`what`), with the figures that say how badly (a pivot, a residual, an asymmetry).

use core::fmt;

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
