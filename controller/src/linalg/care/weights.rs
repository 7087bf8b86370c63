//! The weights of the Riccati equation, checked once and kept bit for bit with the factor of
//! `R = L L'` (Cholesky), so that a call with the same weights skips the checks and the
//! factorisation.

use crate::in_place::InPlace;
use crate::linalg::cholesky::chol_factor_slice;
use crate::linalg::{check_finite, check_symmetric, filled, LinalgError};
use nalgebra::{allocator::Allocator, Const, DefaultAllocator, Dim, OMatrix};

/// The weights of the last call that passed their checks (finite, symmetric, R positive
/// definite), bit for bit, and the factor `L` of `R = L L'`.
pub(super) struct CheckedWeights<D: Dim, M: Dim>
where
    DefaultAllocator: Allocator<D, D> + Allocator<M, M>,
{
    q: OMatrix<f64, D, D>,
    r: OMatrix<f64, M, M>,
    l: OMatrix<f64, M, M>,
}

impl<D: Dim, M: Dim> CheckedWeights<D, M>
where
    DefaultAllocator: Allocator<D, D> + Allocator<M, M>,
{
    pub(super) fn zeros(n: D, m: M) -> Self {
        CheckedWeights {
            q: OMatrix::zeros_generic(n, n),
            r: OMatrix::zeros_generic(m, m),
            l: OMatrix::zeros_generic(m, m),
        }
    }

    /// Bit for bit the same weights (a NaN never passed the checks, so it never matches).
    fn matches(&self, q: &OMatrix<f64, D, D>, r: &OMatrix<f64, M, M>) -> bool {
        let same = |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(u, v)| u.to_bits() == v.to_bits());
        same(q.as_slice(), self.q.as_slice()) && same(r.as_slice(), self.r.as_slice())
    }

    /// Check `q` and `r` and factor `R = L L'`, in the buffers of `self`.
    fn check(&mut self, q: &OMatrix<f64, D, D>, r: &OMatrix<f64, M, M>) -> Result<(), LinalgError> {
        let m = r.nrows();
        check_finite(q, "CARE Q")?;
        check_finite(r, "CARE R")?;
        check_symmetric(q, 1e-10, "CARE Q")?;
        check_symmetric(r, 1e-10, "CARE R")?;
        self.l.copy_from(r);
        chol_factor_slice(self.l.as_mut_slice(), m).map_err(|index| {
            LinalgError::NotPositiveDefinite {
                what: "CARE R",
                index,
            }
        })?;
        self.q.copy_from(q);
        self.r.copy_from(r);
        Ok(())
    }
}

impl<const N: usize, const M: usize> CheckedWeights<Const<N>, Const<M>> {
    pub(super) const ZEROED: Self = CheckedWeights {
        q: filled(0.0),
        r: filled(0.0),
        l: filled(0.0),
    };
}

/// The factor `L` of `R = L L'` for `q`, `r`: the stored one when they are the weights last
/// checked (the usual case: the same every call), else checked and factored anew in place.
pub(super) fn checked_factor<'a, D: Dim, M: Dim>(
    slot: &'a mut InPlace<CheckedWeights<D, M>>,
    q: &OMatrix<f64, D, D>,
    r: &OMatrix<f64, M, M>,
) -> Result<&'a OMatrix<f64, M, M>, LinalgError>
where
    DefaultAllocator: Allocator<D, D> + Allocator<M, M>,
{
    if !slot.get().is_some_and(|w| w.matches(q, r)) {
        // Checked in the slot's own buffers (no copy of the weights on the stack).
        return slot.fill_with(|w| w.check(q, r)).map(|w| &w.l);
    }
    match slot.get() {
        Some(w) => Ok(&w.l),
        None => Err(LinalgError::NotReady {
            what: "CARE weights not checked",
        }),
    }
}
