//! K(t) = K- + kappa(t)^-1 (the paper's section 3, after Eq. 19: the solution of Eq. 15) from
//! the factored kappa~ = U' kappa U, and what else follows from the factored kappa~ or E~:
//! K+ = K- + E^-1 (E = (K+ - K-)^-1), E itself, and the margins.

use super::kappa::{FactoredFiniteTime, Kappa};
use super::problem::{FiniteTimeReport, Problem};
use super::scratch::{Blocks, Scratch};
use crate::control::health::Margins;
use crate::linalg::cholesky::chol_forward_slice;
use crate::linalg::dense::{self, gemv, gemv_tr};
use crate::linalg::{check_finite, symmetrize, CholeskyWorkspace, LinalgError};
use nalgebra::{Const, SMatrix, SMatrixViewMut, SVector};

impl<const NX: usize> FactoredFiniteTime<NX> {
    /// The finite-time Riccati solution K(t) of `p` at `t` into `k`:
    /// [`Self::kappa_factored`] followed by [`Self::riccati`]. Out of line, as a stage of its
    /// own in the instruction counts (`scripts/step_instructions.py`).
    #[inline(never)]
    pub fn gain_factored<const NU: usize>(
        &mut self,
        p: &Problem<'_, NX, NU>,
        t: f64,
        k: &mut SMatrix<f64, NX, NX>,
        scratch: Blocks,
    ) -> Result<FiniteTimeReport, LinalgError> {
        let rep = self.kappa_factored(p, t, scratch)?;
        self.riccati(&p.closed_loop.ut, p.k_minus, k, scratch)?;
        Ok(rep)
    }

    fn require_kappa(&self) -> Result<(), LinalgError> {
        match self.kappa_state {
            Kappa::Factored { .. } => Ok(()),
            Kappa::NotFactored => Err(LinalgError::NotReady {
                what: "finite-time kappa(t) not factored (kappa_factored first)",
            }),
        }
    }

    /// K(t) = K- + U kappa~^-1 U' into `k` after [`Self::kappa_factored`] (`k_minus` the same
    /// K-): with kappa~ = L L' and X = L^-1 U', K(t) = K- + X' X, exactly symmetric. Out of
    /// line, as a stage of its own in the instruction counts.
    #[inline(never)]
    pub fn riccati(
        &mut self,
        ut: &SMatrix<f64, NX, NX>,
        k_minus: &SMatrix<f64, NX, NX>,
        k: &mut SMatrix<f64, NX, NX>,
        scratch: Blocks,
    ) -> Result<(), LinalgError> {
        self.require_kappa()?;
        let (tmp, tmp2) = Scratch::of::<NX>(scratch)?.pair();
        k_minus_plus_inverse(&self.chol_kappa, ut, k_minus, k, tmp, tmp2);
        check_finite(k, "finite-time K(t)")
    }

    /// `out = K(t) v = K- v + U kappa~^-1 U' v` after [`Self::kappa_factored`] (`k_minus` the
    /// same K-): two matrix-vector products and two triangular solves, without forming K(t).
    pub fn riccati_times(
        &mut self,
        ut: &SMatrix<f64, NX, NX>,
        k_minus: &SMatrix<f64, NX, NX>,
        v: &SVector<f64, NX>,
        out: &mut SVector<f64, NX>,
    ) -> Result<(), LinalgError> {
        self.require_kappa()?;
        let mut y = SVector::<f64, NX>::zeros();
        gemv(&mut y, ut, v, 0.0);
        self.chol_kappa.solve_in_place(&mut y)?;
        gemv_tr(out, ut, &y);
        gemv(out, k_minus, v, 1.0);
        check_finite(out, "finite-time K(t) v")
    }

    /// The controllability and observability margins of the last [`Self::gain_factored`]
    /// (from its E~; the factor of E~ takes `chol`, whose F - K- factor is dead by then, as
    /// [`Self::stabilizing_from_identity`] does).
    pub fn margins(&mut self, q: &SVector<f64, NX>) -> Margins {
        Margins::of_finite_time(&mut self.chol, &self.e_schur, q)
    }

    /// E = U E~ U' of the last [`Self::gain_factored`] into `out` (two dense products).
    pub fn e_into(
        &self,
        ut: &SMatrix<f64, NX, NX>,
        out: &mut SMatrix<f64, NX, NX>,
        scratch: Blocks,
    ) -> Result<(), LinalgError> {
        let (tmp, _) = Scratch::of::<NX>(scratch)?.pair();
        let mut tmp = SMatrixViewMut::<f64, NX, NX>::from_slice(tmp);
        ut.tr_mul_to(&self.e_schur, &mut tmp);
        tmp.mul_to(ut, out);
        symmetrize(out);
        Ok(())
    }

    /// `out = K- + E^-1` from the E of the last [`Self::gain_factored`]: the stabilising
    /// solution by the identity E = (K+ - K-)^-1 (a warm start for the infinite-horizon
    /// hand-over).
    pub fn stabilizing_from_identity(
        &mut self,
        ut: &SMatrix<f64, NX, NX>,
        k_minus: &SMatrix<f64, NX, NX>,
        out: &mut SMatrix<f64, NX, NX>,
        scratch: Blocks,
    ) -> Result<(), LinalgError> {
        let (tmp, tmp2) = Scratch::of::<NX>(scratch)?.pair();
        self.chol.factor(&self.e_schur)?;
        k_minus_plus_inverse(&self.chol, ut, k_minus, out, tmp, tmp2);
        Ok(())
    }
}

/// `out = K- + U M^-1 U'` for the factored `m` (kappa~ or E~): with `M = L L'` and
/// `X = L^-1 U'`, `K- + X' X`, exactly symmetric. `x`, `xt` are scratch.
fn k_minus_plus_inverse<const NX: usize>(
    m: &CholeskyWorkspace<Const<NX>>,
    ut: &SMatrix<f64, NX, NX>,
    k_minus: &SMatrix<f64, NX, NX>,
    out: &mut SMatrix<f64, NX, NX>,
    x: &mut [f64],
    xt: &mut [f64],
) {
    x.copy_from_slice(ut.as_slice());
    chol_forward_slice(m.factor_l().as_slice(), NX, x);
    dense::transpose(x, NX, NX, xt);
    dense::mul_sym(xt, NX, NX, x, out.as_mut_slice());
    *out += k_minus;
    symmetrize(out);
}
