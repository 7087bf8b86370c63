//! kappa(t) of the paper's Eq. (19) by its closed form (section 3, after Eq. 19):
//! kappa(t) = E + exp(Acl (t - Tf)) (kappa(Tf) - E) exp(Acl' (t - Tf)), with
//! Acl E + E Acl' = S and kappa(Tf) = (F - K-)^-1, evaluated in the real Schur basis of
//! Acl = U T U': T E~ + E~ T' = U' S U, exp(Acl tau) = U exp(T tau) U', and
//! kappa~ = U' kappa U = E~ + e^{T tau} (kappa_f~ - E~) e^{T' tau}.

use super::problem::{FiniteTimeReport, Problem};
use super::scratch::{Blocks, Scratch};
use crate::linalg::cholesky::chol_forward_slice;
use crate::linalg::dense;
use crate::linalg::quasi_triangular as qt;
use crate::linalg::{
    expm_quasi_triangular_in, norm_fro, CholeskyWorkspace, ExpmReport, ExpmVectors, LinalgError,
    LyapunovForm, SchurForm,
};
use crate::linalg::{filled, fro_slice};
use nalgebra::{Const, SMatrix, SVector};

/// What the finite-time gain for `NX` states keeps on the flight path (the Schur basis of the
/// Riccati solver's closed loop: [`Self::kappa_factored`], [`Self::gain_factored`]); what the
/// gain solver holds. Its scratch is the caller's ([`super::FINITE_TIME_SCRATCH`]).
pub struct FactoredFiniteTime<const NX: usize> {
    pub(super) expm: ExpmVectors<Const<NX>>,
    /// The factor of F - K-, and later of E~ ([`Self::stabilizing_from_identity`],
    /// [`Self::margins`]).
    pub(super) chol: CholeskyWorkspace<Const<NX>>,
    /// Cholesky factor of kappa~ = U' kappa(t) U (valid when `kappa_state` is `Factored`).
    pub(super) chol_kappa: CholeskyWorkspace<Const<NX>>,
    pub(super) kappa_state: Kappa,
    /// U' E U ([`Self::gain_factored`]; E itself: [`Self::e_into`]).
    pub e_schur: SMatrix<f64, NX, NX>,
    ext: [usize; NX],
}

/// Whether kappa(t) is factored in `chol_kappa` (what [`FactoredFiniteTime::riccati`] and
/// [`FactoredFiniteTime::riccati_times`] need).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Kappa {
    NotFactored,
    /// By the last successful [`FactoredFiniteTime::kappa_factored`], at Tf - t = `time_to_go`.
    Factored {
        time_to_go: f64,
    },
}

/// Sum of squares of the symmetric residual P + P' - W (P = T E~, both NX x NX column-major)
/// from its lower triangle, the off-diagonal squares counted twice.
fn symmetric_residual_squares<const NX: usize>(p: &[f64], w: &[f64]) -> f64 {
    let (mut diag, mut off) = (0.0f64, 0.0f64);
    for j in 0..NX {
        let d = 2.0 * p[j * NX + j] - w[j * NX + j];
        diag += d * d;
        for ((pij, wij), i) in p[j * NX + j + 1..(j + 1) * NX]
            .iter()
            .zip(&w[j * NX + j + 1..(j + 1) * NX])
            .zip(j + 1..NX)
        {
            let r = pij + p[i * NX + j] - wij;
            off += r * r;
        }
    }
    diag + 2.0 * off
}

impl<const NX: usize> FactoredFiniteTime<NX> {
    pub fn new() -> Self {
        let mut ws = Self::ZEROED;
        ws.set_expm_options();
        ws
    }

    /// Every buffer zero, at compile time (an unconfigured controller's; its owner calls
    /// [`Self::set_expm_options`] before the first gain).
    pub const ZEROED: Self = FactoredFiniteTime {
        expm: ExpmVectors::ZEROED,
        chol: CholeskyWorkspace::ZEROED,
        chol_kappa: CholeskyWorkspace::ZEROED,
        kappa_state: Kappa::NotFactored,
        e_schur: filled(0.0),
        ext: [0; NX],
    };

    /// The exponential's options of the step: the block Parlett split on, no condition
    /// estimate (the report's `expm_denominator_cond1` is NaN).
    pub fn set_expm_options(&mut self) {
        self.expm.estimate_condition = false;
        self.expm.allow_split = true;
    }

    /// kappa(t) of `p` in the Schur basis of its factored closed loop, and its Cholesky
    /// factor, at `t`, in the caller's `scratch`. One triangular Lyapunov solve, one
    /// quasi-triangular exponential, two Cholesky factorisations and a few dense products;
    /// K(t) then follows from [`Self::riccati`] (the matrix) or [`Self::riccati_times`]
    /// (K(t) v, all a command needs). Also fills `e_schur`; errors when F - K- or kappa(t) is
    /// not positive definite.
    pub fn kappa_factored<const NU: usize>(
        &mut self,
        p: &Problem<'_, NX, NU>,
        t: f64,
        scratch: Blocks,
    ) -> Result<FiniteTimeReport, LinalgError> {
        self.kappa_state = Kappa::NotFactored;
        let cl = p.closed_loop;
        if !cl.is_factored() {
            return Err(LinalgError::NotReady {
                what: "finite-time gain: closed loop not factored",
            });
        }
        if !(t.is_finite() && p.tf.is_finite()) {
            return Err(LinalgError::NonFinite {
                what: "finite-time gain: t or Tf",
            });
        }
        let mut s = Scratch::of::<NX>(scratch)?;
        let (_, tm) = cl.schur();
        let [tmp, kappa, ..] = &mut s.expm;
        self.weight_in_schur_basis(&cl.ut, p.g, tmp, s.phi, s.w);
        // E~: T E~ + E~ T' = W.
        self.e_schur.as_mut_slice().copy_from_slice(s.w);
        cl.solve_schur_basis(LyapunovForm::Standard, &mut self.e_schur)?;
        let lyapunov_residual = self.schur_lyapunov_residual(tm, tmp, s.w);
        if !lyapunov_residual.is_finite() {
            return Err(LinalgError::NonFinite {
                what: "finite-time E",
            });
        }
        // E > 0 needs no factorisation here: Acl is certified anti-Hurwitz and S >= 0, so
        // E = int_0^inf exp(-Acl s) S exp(-Acl' s) ds; kappa(t) (factored below) is checked,
        // and the hand-over's K- + E^-1 factors E.
        self.terminal_kappa_minus_e(cl, p.k_minus, p.f, tmp, s.w, kappa)?;
        let time_to_go = p.tf - t;
        let ex = self.propagate_kappa(tm, time_to_go, &mut s)?;
        self.kappa_state = Kappa::Factored { time_to_go };
        Ok(FiniteTimeReport {
            lyapunov_residual,
            expm_squarings: ex.squarings,
            time_to_go,
            expm_degree: ex.degree,
            expm_split: ex.split,
            expm_denominator_cond1: ex.denominator_cond1,
        })
    }

    /// W = U' S U = H H' into `w`, with H = U' G (n x m); the leading zero rows of G (the
    /// SDC's B = [0; M^-1]) drop out of H. `h` and `ht` are scratch.
    fn weight_in_schur_basis<const NU: usize>(
        &self,
        ut: &SMatrix<f64, NX, NX>,
        g: &SMatrix<f64, NX, NU>,
        h: &mut [f64],
        ht: &mut [f64],
        w: &mut [f64],
    ) {
        let zero_rows = (0..NX)
            .take_while(|&i| (0..NU).all(|j| g[(i, j)] == 0.0))
            .count();
        let h = &mut h[..NX * NU];
        dense::gemm_strided(
            1.0,
            &ut.as_slice()[zero_rows * NX..],
            0,
            NX,
            NX,
            NX - zero_rows,
            &g.as_slice()[zero_rows..],
            NX,
            NU,
            0.0,
            h,
            NX,
        );
        let ht = &mut ht[..NX * NU];
        dense::transpose(h, NX, NU, ht);
        dense::mul_sym(h, NX, NU, ht, w);
    }

    /// Relative residual of T E~ + E~ T' = W (`e_schur`, W in `w`; `tmp` and, when the
    /// squares leave the range of f64, `w` are overwritten). Frobenius norms are those of the
    /// original basis; the real Schur form itself is backward stable.
    fn schur_lyapunov_residual(
        &mut self,
        tm: &SMatrix<f64, NX, NX>,
        tmp: &mut [f64],
        w: &mut [f64],
    ) -> f64 {
        qt::extents(tm.as_slice(), NX, &mut self.ext);
        qt::mul_full(tm.as_slice(), self.e_schur.as_slice(), tmp, NX, &self.ext);
        let w_norm = fro_slice(w);
        let sum = symmetric_residual_squares::<NX>(tmp, w);
        let num = if sum.is_finite() && sum > 1e-280 {
            crate::linalg::sqrt(sum)
        } else {
            // Squares out of range: the residual matrix itself and its scaled norm.
            for j in 0..NX {
                for i in 0..NX {
                    w[j * NX + i] = tmp[j * NX + i] + tmp[i * NX + j] - w[j * NX + i];
                }
            }
            fro_slice(w)
        };
        let den = 2.0 * norm_fro(tm) * norm_fro(&self.e_schur) + w_norm;
        if den > 0.0 {
            num / den
        } else {
            num
        }
    }

    /// U' kappa_f U into `kappa` and kappa_f~ - E~ into `d`: U' (F - K-)^-1 U = Z' Z with
    /// F - K- = L L' and Z = L^-1 U (one Cholesky factorisation, one triangular solve and one
    /// symmetric product; no inverse). `tmp` is scratch.
    fn terminal_kappa_minus_e(
        &mut self,
        cl: &SchurForm<Const<NX>>,
        k_minus: &SMatrix<f64, NX, NX>,
        f: &SVector<f64, NX>,
        tmp: &mut [f64],
        d: &mut [f64],
        kappa: &mut [f64],
    ) -> Result<(), LinalgError> {
        for (t, k) in tmp.iter_mut().zip(k_minus.as_slice()) {
            *t = -*k;
        }
        for i in 0..NX {
            tmp[i * NX + i] += f[i];
        }
        self.chol
            .factor_slice(tmp)
            .map_err(|_| LinalgError::NotPositiveDefinite {
                what: "finite-time F - K- (F >= 0 and K- < 0 required)",
                index: 0,
            })?;
        d.copy_from_slice(cl.u.as_slice());
        chol_forward_slice(self.chol.factor_l().as_slice(), NX, d);
        dense::transpose(d, NX, NX, tmp);
        dense::mul_sym(tmp, NX, NX, d, kappa);
        for ((d, k), e) in d.iter_mut().zip(kappa.iter()).zip(self.e_schur.iter()) {
            *d = k - e;
        }
        Ok(())
    }

    /// P = exp(T (t - Tf)) into `s.phi` (the exponential in `s.expm`); kappa~ = E~ +
    /// P (kappa_f~ - E~) P' (from `s.w`) into `s.expm[1]`, factored in `chol_kappa`.
    fn propagate_kappa(
        &mut self,
        tm: &SMatrix<f64, NX, NX>,
        time_to_go: f64,
        s: &mut Scratch<'_>,
    ) -> Result<ExpmReport, LinalgError> {
        let Scratch { expm, phi, w: d } = s;
        let ex = expm_quasi_triangular_in(&mut self.expm, expm, tm.as_slice(), -time_to_go, phi)?;
        let [tmp, kappa, ..] = expm;
        qt::mul_full(phi, d, tmp, NX, &self.ext);
        // P (kappa_f~ - E~) P' is symmetric: its lower half, mirrored.
        qt::full_mul_transpose(tmp, phi, kappa, NX, true);
        for (k, e) in kappa.iter_mut().zip(self.e_schur.iter()) {
            *k += e;
        }
        self.chol_kappa
            .factor_slice(kappa)
            .map_err(|_| LinalgError::NotPositiveDefinite {
                what: "finite-time kappa(t)",
                index: 0,
            })?;
        Ok(ex)
    }

    /// Mark kappa(t) as not factored ([`Self::riccati`] errors until the next
    /// [`Self::kappa_factored`]).
    pub fn forget_kappa(&mut self) {
        self.kappa_state = Kappa::NotFactored;
    }

    /// Tf - t of the kappa(t) factored by the last successful [`Self::kappa_factored`].
    pub fn kappa_time_to_go(&self) -> Option<f64> {
        match self.kappa_state {
            Kappa::Factored { time_to_go } => Some(time_to_go),
            Kappa::NotFactored => None,
        }
    }
}

impl<const NX: usize> Default for FactoredFiniteTime<NX> {
    fn default() -> Self {
        Self::new()
    }
}
