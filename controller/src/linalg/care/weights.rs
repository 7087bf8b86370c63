//! The weights of the Riccati equation. `Q` is a [`Weight`], diagonal or dense, checked once
//! where it is made (finite; symmetric when dense, non-negative when diagonal), so that a call
//! takes it as proof and checks nothing; a diagonal is never stored densely (the robot's Q is
//! its 40 diagonal entries, not a 40 x 40 matrix). `R` is checked once and kept bit for bit with its factor
//! `R = L L'` (Cholesky), so that a call with the same `R` skips its checks and the
//! factorisation.

use crate::in_place::InPlace;
use crate::linalg::checks::{check_finite, check_symmetric};
use crate::linalg::cholesky::chol_factor_slice;
use crate::linalg::dense::filled;
use crate::linalg::error::LinalgError;
use crate::linalg::norms::fro_slice;
use nalgebra::{allocator::Allocator, Const, DefaultAllocator, Dim, OMatrix, OVector};

/// The input weight of the last call that passed its checks (finite, symmetric, positive
/// definite), bit for bit, and its factor `L` (`R = L L'`).
pub(super) struct CheckedWeights<M: Dim>
where
    DefaultAllocator: Allocator<M, M>,
{
    r: OMatrix<f64, M, M>,
    l: OMatrix<f64, M, M>,
}

impl<M: Dim> CheckedWeights<M>
where
    DefaultAllocator: Allocator<M, M>,
{
    pub(super) fn zeros(m: M) -> Self {
        CheckedWeights {
            r: OMatrix::zeros_generic(m, m),
            l: OMatrix::zeros_generic(m, m),
        }
    }

    /// Bit for bit the same `R` (a NaN never passed the checks, so it never matches).
    fn matches(&self, r: &OMatrix<f64, M, M>) -> bool {
        let same = |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(u, v)| u.to_bits() == v.to_bits());
        same(r.as_slice(), self.r.as_slice())
    }

    /// Check `r` and factor `R = L L'`, in the buffers of `self`.
    fn check(&mut self, r: &OMatrix<f64, M, M>) -> Result<(), LinalgError> {
        let m = r.nrows();
        check_finite(r, "CARE R")?;
        check_symmetric(r, 1e-10, "CARE R")?;
        self.l.copy_from(r);
        chol_factor_slice(self.l.as_mut_slice(), m).map_err(|index| {
            LinalgError::NotPositiveDefinite {
                what: "CARE R",
                index,
            }
        })?;
        self.r.copy_from(r);
        Ok(())
    }
}

impl<const M: usize> CheckedWeights<Const<M>> {
    pub(super) const ZEROED: Self = CheckedWeights {
        r: filled(0.0),
        l: filled(0.0),
    };
}

/// The factor `L` of `R = L L'` for `r`: the stored factor when `r` is the one last checked
/// (the usual case: the same every call), else `r` checked and factored anew in place.
pub(super) fn checked_factor<'a, M: Dim>(
    slot: &'a mut InPlace<CheckedWeights<M>>,
    r: &OMatrix<f64, M, M>,
) -> Result<&'a OMatrix<f64, M, M>, LinalgError>
where
    DefaultAllocator: Allocator<M, M>,
{
    if !slot.get().is_some_and(|w| w.matches(r)) {
        // Checked in the slot's own buffers (no copy of the weight on the stack).
        return slot.fill_with(|w| w.check(r)).map(|w| &w.l);
    }
    match slot.get() {
        Some(w) => Ok(&w.l),
        None => Err(LinalgError::NotReady {
            what: "CARE weights not checked",
        }),
    }
}

/// The state weight `Q` of the Riccati equation, `n x n`, checked when it was made
/// ([`Self::diagonal`], [`Self::dense`]): what every CARE call takes, without checking it
/// again. It borrows the caller's numbers; a diagonal stays a vector.
pub struct Weight<'a, D: Dim>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    kind: Kind<'a, D>,
}

enum Kind<'a, D: Dim>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    Diagonal(&'a OVector<f64, D>),
    Dense(&'a OMatrix<f64, D, D>),
}

impl<D: Dim> Clone for Weight<'_, D>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    fn clone(&self) -> Self {
        *self
    }
}

impl<D: Dim> Copy for Weight<'_, D> where DefaultAllocator: Allocator<D, D> + Allocator<D> {}

impl<D: Dim> Clone for Kind<'_, D>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    fn clone(&self) -> Self {
        *self
    }
}

impl<D: Dim> Copy for Kind<'_, D> where DefaultAllocator: Allocator<D, D> + Allocator<D> {}

impl<'a, D: Dim> Weight<'a, D>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    /// `Q = diag(d)`: every entry finite and `>= 0` (the error names the first that is not).
    pub fn diagonal(d: &'a OVector<f64, D>) -> Result<Self, LinalgError> {
        check_finite(d, "CARE Q (diagonal)")?;
        if let Some(index) = d.iter().position(|&v| v < 0.0) {
            return Err(LinalgError::NotPositiveDefinite {
                what: "CARE Q (diagonal): an entry below zero",
                index,
            });
        }
        Ok(Weight {
            kind: Kind::Diagonal(d),
        })
    }

    /// `Q = diag(d)` of a configuration that passed `Config::check` (the conditions of
    /// [`Self::diagonal`]: every entry finite and `>= 0`), not checked again: the gain
    /// solver's, whose configuration changes only through that check, once when configured.
    pub(crate) fn configured_diagonal(d: &'a OVector<f64, D>) -> Self {
        Weight {
            kind: Kind::Diagonal(d),
        }
    }

    /// A dense `Q`: finite and symmetric (relative asymmetry at most `1e-10`).
    pub fn dense(q: &'a OMatrix<f64, D, D>) -> Result<Self, LinalgError> {
        check_finite(q, "CARE Q")?;
        check_symmetric(q, 1e-10, "CARE Q")?;
        Ok(Weight {
            kind: Kind::Dense(q),
        })
    }

    /// `n` of the `n x n` weight.
    pub fn dim(&self) -> usize {
        match self.kind {
            Kind::Diagonal(d) => d.len(),
            Kind::Dense(q) => q.nrows(),
        }
    }

    /// An error unless the weight is `n x n`.
    pub(crate) fn check_dim(&self, n: usize) -> Result<(), LinalgError> {
        let got = self.dim();
        if got == n {
            return Ok(());
        }
        Err(LinalgError::DimensionMismatch {
            what: "CARE Q",
            expected: (n, n),
            got: (got, got),
        })
    }

    /// Entry `(i, j)` (`0.0` off a diagonal's diagonal, the bits of a dense zero).
    #[inline(always)]
    pub(crate) fn at(&self, i: usize, j: usize) -> f64 {
        match self.kind {
            Kind::Diagonal(d) if i == j => d[i],
            Kind::Diagonal(_) => 0.0,
            Kind::Dense(q) => q[(i, j)],
        }
    }

    /// The Frobenius norm, bit for bit that of the dense matrix ([`fro_slice`] of its
    /// column-major entries: a diagonal entry goes to the partial sum its position in that
    /// layout gives, and the zeros between add nothing).
    pub(crate) fn norm_fro(&self) -> f64 {
        match self.kind {
            Kind::Dense(q) => fro_slice(q.as_slice()),
            Kind::Diagonal(d) => diagonal_fro(d.as_slice()),
        }
    }

    /// The dense matrix into `out` (`n x n`; a host convenience, e.g. for a reference).
    pub fn to_dense(&self, out: &mut OMatrix<f64, D, D>) {
        let n = self.dim();
        for j in 0..n {
            for i in 0..n {
                out[(i, j)] = self.at(i, j);
            }
        }
    }
}

/// [`fro_slice`] of the `n x n` column-major matrix `diag(d)`, from `d` alone: the plain sum
/// of squares keeps four partial sums by position (`p mod 4`, the tail past the last full
/// group of four in the first), entry `i` sits at `p = i (n + 1)`; the scaled fallback sums
/// in position order, as `d` is.
fn diagonal_fro(d: &[f64]) -> f64 {
    let n = d.len();
    let full = (n * n / 4) * 4;
    let mut acc = [0.0f64; 4];
    for (i, v) in d.iter().enumerate() {
        let p = i * (n + 1);
        acc[if p < full { p % 4 } else { 0 }] += v * v;
    }
    let s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    if s.is_finite() && s > 1e-280 && s < 1e280 {
        return crate::linalg::norms::sqrt(s);
    }
    // Out of range: `fro_slice`'s scaled sum (its zeros add nothing, nor change the maximum).
    let amax = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if amax == 0.0 || !amax.is_finite() {
        return amax;
    }
    let inv = 1.0 / amax;
    let s: f64 = d.iter().map(|v| (v * inv) * (v * inv)).sum();
    amax * crate::linalg::norms::sqrt(s)
}
