//! The weights of the Riccati equation: `Q` checked every call (finite, symmetric: O(n^2), no
//! copy kept), `R` checked once and kept bit for bit with its factor `R = L L'` (Cholesky), so
//! that a call with the same `R` skips its checks and the factorisation. Not keeping `Q` (the
//! caller has it) saves an `n x n` matrix, 12.8 kB for the robot: what brings the two-task
//! flight slot under 512 KB.

use crate::in_place::InPlace;
use crate::linalg::checks::{check_finite, check_symmetric};
use crate::linalg::cholesky::chol_factor_slice;
use crate::linalg::dense::filled;
use crate::linalg::error::LinalgError;
use nalgebra::{allocator::Allocator, Const, DefaultAllocator, Dim, OMatrix};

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

/// The factor `L` of `R = L L'` for `q`, `r` after checking `q` (finite, symmetric): the stored
/// factor when `r` is the one last checked (the usual case: the same every call), else `r`
/// checked and factored anew in place.
pub(super) fn checked_factor<'a, D: Dim, M: Dim>(
    slot: &'a mut InPlace<CheckedWeights<M>>,
    q: &OMatrix<f64, D, D>,
    r: &OMatrix<f64, M, M>,
) -> Result<&'a OMatrix<f64, M, M>, LinalgError>
where
    DefaultAllocator: Allocator<D, D> + Allocator<M, M>,
{
    check_finite(q, "CARE Q")?;
    check_symmetric(q, 1e-10, "CARE Q")?;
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
