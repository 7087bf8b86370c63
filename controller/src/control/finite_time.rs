//! Finite-time SDRE by the Lyapunov-based closed form of the paper's section 3 (Eqs. 15-19 and
//! the closed form after them; Nguyen & Gajic 2010): with K- the anti-stabilising CARE solution,
//! Acl = A - S K-, E solving Acl E + E Acl' = S, kappa(Tf) = (F - K-)^-1,
//! kappa(t) = E + exp(Acl (t - Tf)) (kappa(Tf) - E) exp(Acl' (t - Tf)), and K(t) = K- + kappa^-1,
//! so that K(Tf) = F and K -> K+ far from Tf (E = (K+ - K-)^-1).
//!
//! The flight path ([`FactoredFiniteTime::gain_factored`]) works in the real Schur basis of
//! Acl = U T U' (the factorisation the Riccati solver leaves behind): T E~ + E~ T' = U' S U,
//! exp(Acl tau) = U exp(T tau) U' with the quasi-triangular exponential, and
//! kappa = U [E~ + e^{T tau} (U' kappa_f U - E~) e^{T' tau}] U', so only a few dense products
//! remain. [`FiniteTimeWorkspace::gain`] is the dense reference (own Schur, dense expm).

use crate::control::health::Margins;
use crate::linalg::cholesky::chol_forward_slice;
use crate::linalg::dense;
use crate::linalg::quasi_triangular as qt;
use crate::linalg::{
    expm_quasi_triangular, expm_scaled, lyapunov, norm_fro, CholeskyWorkspace, ExpmReport,
    ExpmWorkspace, LinalgError, LyapunovForm, LyapunovWorkspace, SchurForm,
};
use crate::linalg::{filled, symmetrize};
use nalgebra::{Const, SMatrix, SVector};

/// Buffers of the finite-time gain for `NX` states on the flight path (the Schur basis of the
/// Riccati solver's closed loop: [`Self::gain_factored`]); what the gain solver holds.
pub struct FactoredFiniteTime<const NX: usize> {
    expm: ExpmWorkspace<Const<NX>>,
    chol: CholeskyWorkspace<Const<NX>>,
    /// Cholesky factor of `kappa_schur` (valid when `kappa_state` is `Factored`).
    chol_kappa: CholeskyWorkspace<Const<NX>>,
    kappa_state: Kappa,
    /// E of the algebraic Lyapunov equation (dense path [`FiniteTimeWorkspace::gain`]; after [`Self::gain_factored`] call
    /// [`Self::e_matrix`], which forms it from `e_schur`).
    pub e: SMatrix<f64, NX, NX>,
    /// U' kappa(t) U, kappa in the Schur basis of Acl ([`Self::gain_factored`]).
    pub kappa_schur: SMatrix<f64, NX, NX>,
    /// U' E U ([`Self::gain_factored`]).
    pub e_schur: SMatrix<f64, NX, NX>,
    /// exp(Acl (t - Tf)) (dense path) or exp(T (t - Tf)) (Schur basis, factored path).
    pub phi: SMatrix<f64, NX, NX>,
    ut: SMatrix<f64, NX, NX>,
    /// Whether `e` holds the E of the last gain (it is formed from `e_schur` on demand).
    e_form: EForm,
    tmp: SMatrix<f64, NX, NX>,
    tmp2: SMatrix<f64, NX, NX>,
    ext: [usize; NX],
}

/// The flight path's buffers plus the dense reference path's own ([`Self::gain`]: its own
/// Schur factorisation of Acl and the dense exponential). Derefs to [`FactoredFiniteTime`], so
/// every flight-path method and field is reached through it too.
pub struct FiniteTimeWorkspace<const NX: usize> {
    factored: FactoredFiniteTime<NX>,
    lyap: LyapunovWorkspace<Const<NX>>,
    /// Acl = A - S K- (dense reference path [`Self::gain`]).
    pub acl: SMatrix<f64, NX, NX>,
    /// kappa(t) (dense reference path [`Self::gain`] only).
    pub kappa: SMatrix<f64, NX, NX>,
}

/// Whether kappa(t) is factored in `chol_kappa` (what [`FactoredFiniteTime::riccati`] and
/// [`FactoredFiniteTime::riccati_times`] need).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kappa {
    NotFactored,
    /// By the last successful [`FactoredFiniteTime::kappa_factored`], at Tf - t = `time_to_go`.
    Factored {
        time_to_go: f64,
    },
}

/// Where the workspace's E lives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum EForm {
    /// Only `e_schur` = U' E U is current (the factored path); `e` is formed on demand.
    SchurBasis,
    /// `e` holds E (the dense path, or formed from `e_schur`).
    Formed,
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

/// Figures of one finite-time gain evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FiniteTimeReport {
    /// Relative residual of the Lyapunov equation for E.
    pub lyapunov_residual: f64,
    /// Squarings used by the matrix exponential.
    pub expm_squarings: u32,
    /// Tf - t, s.
    pub time_to_go: f64,
    /// Pade degree of the exponential.
    pub expm_degree: usize,
    /// Leading block of the exponential's Parlett split (0: none).
    pub expm_split: usize,
    /// 1-norm condition estimate of the Pade denominator: NaN, not estimated in the step (the
    /// degree choice bounds it; `ExpmWorkspace::estimate_condition`).
    pub expm_denominator_cond1: f64,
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
        expm: ExpmWorkspace::ZEROED,
        chol: CholeskyWorkspace::ZEROED,
        chol_kappa: CholeskyWorkspace::ZEROED,
        kappa_state: Kappa::NotFactored,
        e: filled(0.0),
        kappa_schur: filled(0.0),
        e_schur: filled(0.0),
        phi: filled(0.0),
        ut: filled(0.0),
        e_form: EForm::SchurBasis,
        tmp: filled(0.0),
        tmp2: filled(0.0),
        ext: [0; NX],
    };

    /// The exponential's options of the step: the block Parlett split on, no condition
    /// estimate (the report's `expm_denominator_cond1` is NaN).
    pub fn set_expm_options(&mut self) {
        self.expm.estimate_condition = false;
        self.expm.allow_split = true;
    }

    /// Inverse of the symmetric positive definite `src` into `dst` by Cholesky.
    fn spd_inverse(
        chol: &mut CholeskyWorkspace<Const<NX>>,
        src: &SMatrix<f64, NX, NX>,
        dst: &mut SMatrix<f64, NX, NX>,
    ) -> Result<(), LinalgError> {
        chol.factor(src)?;
        chol.inverse_to(dst)
    }

    /// The finite-time Riccati solution K(t) into `k`: [`Self::kappa_factored`] followed by
    /// [`Self::riccati`].
    #[allow(clippy::too_many_arguments)]
    pub fn gain_factored<const NU: usize>(
        &mut self,
        cl: &SchurForm<Const<NX>>,
        g: &SMatrix<f64, NX, NU>,
        k_minus: &SMatrix<f64, NX, NX>,
        f: &SVector<f64, NX>,
        t: f64,
        tf: f64,
        k: &mut SMatrix<f64, NX, NX>,
    ) -> Result<FiniteTimeReport, LinalgError> {
        let rep = self.kappa_factored(cl, g, k_minus, f, t, tf)?;
        self.riccati(k_minus, k)?;
        Ok(rep)
    }

    /// kappa(t) in the Schur basis of the factored closed loop `cl` (Acl = A - S K- = U T U',
    /// e.g. [`crate::linalg::CareWorkspace::current_closed_loop_minus`]) and its Cholesky
    /// factor, from `g` with S = G G' ([`crate::linalg::CareWorkspace::g_matrix`]), K-, the
    /// diagonal `f` of the terminal weight F, at `t` with horizon `tf`. One triangular Lyapunov
    /// solve, one quasi-triangular exponential, two Cholesky factorisations and a few dense
    /// products; K(t) then follows from [`Self::riccati`] (the matrix) or
    /// [`Self::riccati_times`] (K(t) v, all a command needs). Also fills `e_schur`,
    /// `kappa_schur` and `phi`; errors when F - K- or kappa(t) is not positive definite.
    pub fn kappa_factored<const NU: usize>(
        &mut self,
        cl: &SchurForm<Const<NX>>,
        g: &SMatrix<f64, NX, NU>,
        k_minus: &SMatrix<f64, NX, NX>,
        f: &SVector<f64, NX>,
        t: f64,
        tf: f64,
    ) -> Result<FiniteTimeReport, LinalgError> {
        self.kappa_state = Kappa::NotFactored;
        if !cl.is_factored() {
            return Err(LinalgError::NotReady {
                what: "finite-time gain: closed loop not factored",
            });
        }
        if !(t.is_finite() && tf.is_finite()) {
            return Err(LinalgError::NonFinite {
                what: "finite-time gain: t or Tf",
            });
        }
        let (_, tm) = cl.schur();
        self.ut.copy_from(&cl.ut);
        self.weight_in_schur_basis(g);
        // E~: T E~ + E~ T' = W.
        self.e_schur.copy_from(&self.tmp2);
        cl.solve_schur_basis(LyapunovForm::Standard, &mut self.e_schur)?;
        self.e_form = EForm::SchurBasis;
        let lyapunov_residual = self.schur_lyapunov_residual(tm);
        if !lyapunov_residual.is_finite() {
            return Err(LinalgError::NonFinite {
                what: "finite-time E",
            });
        }
        // E > 0 needs no factorisation here: Acl is certified anti-Hurwitz and S >= 0, so
        // E = int_0^inf exp(-Acl s) S exp(-Acl' s) ds; kappa(t) (factored below) is checked,
        // and the hand-over's K- + E^-1 factors E.
        self.terminal_kappa_minus_e(cl, k_minus, f)?;
        let time_to_go = tf - t;
        let ex = self.propagate_kappa(tm, time_to_go)?;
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

    /// W = U' S U = H H' into `tmp2`, with H = U' G (n x m); the leading zero rows of G (the
    /// SDC's B = [0; M^-1]) drop out of H. Uses `tmp` and `phi` as scratch.
    fn weight_in_schur_basis<const NU: usize>(&mut self, g: &SMatrix<f64, NX, NU>) {
        let zero_rows = (0..NX)
            .take_while(|&i| (0..NU).all(|j| g[(i, j)] == 0.0))
            .count();
        let h = &mut self.tmp.as_mut_slice()[..NX * NU];
        dense::gemm_strided(
            1.0,
            &self.ut.as_slice()[zero_rows * NX..],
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
        let ht = &mut self.phi.as_mut_slice()[..NX * NU];
        for j in 0..NU {
            for i in 0..NX {
                ht[i * NU + j] = h[j * NX + i];
            }
        }
        dense::mul_sym(h, NX, NU, ht, self.tmp2.as_mut_slice());
    }

    /// Relative residual of T E~ + E~ T' = W (`e_schur`, W in `tmp2`; `tmp` and, when the
    /// squares leave the range of f64, `tmp2` are overwritten). Frobenius norms are those of
    /// the original basis; the real Schur form itself is backward stable.
    fn schur_lyapunov_residual(&mut self, tm: &SMatrix<f64, NX, NX>) -> f64 {
        qt::extents(tm.as_slice(), NX, &mut self.ext);
        qt::mul_full(
            tm.as_slice(),
            self.e_schur.as_slice(),
            self.tmp.as_mut_slice(),
            NX,
            &self.ext,
        );
        let w_norm = norm_fro(&self.tmp2);
        let sum = symmetric_residual_squares::<NX>(self.tmp.as_slice(), self.tmp2.as_slice());
        let num = if sum.is_finite() && sum > 1e-280 {
            crate::linalg::sqrt(sum)
        } else {
            // Squares out of range: the residual matrix itself and its scaled norm.
            let (p, w) = (self.tmp.as_slice(), self.tmp2.as_mut_slice());
            for j in 0..NX {
                for i in 0..NX {
                    w[j * NX + i] = p[j * NX + i] + p[i * NX + j] - w[j * NX + i];
                }
            }
            norm_fro(&self.tmp2)
        };
        let den = 2.0 * norm_fro(tm) * norm_fro(&self.e_schur) + w_norm;
        if den > 0.0 {
            num / den
        } else {
            num
        }
    }

    /// U' kappa_f U into `kappa_schur` and kappa_f~ - E~ into `tmp2`: U' (F - K-)^-1 U = Z' Z
    /// with F - K- = L L' and Z = L^-1 U (one Cholesky factorisation, one triangular solve and
    /// one symmetric product; no inverse).
    fn terminal_kappa_minus_e(
        &mut self,
        cl: &SchurForm<Const<NX>>,
        k_minus: &SMatrix<f64, NX, NX>,
        f: &SVector<f64, NX>,
    ) -> Result<(), LinalgError> {
        self.tmp.copy_from(k_minus);
        self.tmp.neg_mut();
        for i in 0..NX {
            self.tmp[(i, i)] += f[i];
        }
        self.chol
            .factor(&self.tmp)
            .map_err(|_| LinalgError::NotPositiveDefinite {
                what: "finite-time F - K- (F >= 0 and K- < 0 required)",
                index: 0,
            })?;
        self.tmp2.copy_from(&cl.u);
        chol_forward_slice(
            self.chol.factor_l().as_slice(),
            NX,
            self.tmp2.as_mut_slice(),
        );
        self.tmp2.transpose_to(&mut self.tmp);
        dense::mul_sym(
            self.tmp.as_slice(),
            NX,
            NX,
            self.tmp2.as_slice(),
            self.kappa_schur.as_mut_slice(),
        );
        for ((d, k), e) in self
            .tmp2
            .iter_mut()
            .zip(self.kappa_schur.iter())
            .zip(self.e_schur.iter())
        {
            *d = k - e;
        }
        Ok(())
    }

    /// P = exp(T (t - Tf)) into `phi`; kappa~ = E~ + P (kappa_f~ - E~) P' (from `tmp2`) into
    /// `kappa_schur`, factored in `chol_kappa`.
    fn propagate_kappa(
        &mut self,
        tm: &SMatrix<f64, NX, NX>,
        time_to_go: f64,
    ) -> Result<ExpmReport, LinalgError> {
        let ex = expm_quasi_triangular(&mut self.expm, tm, -time_to_go, &mut self.phi)?;
        qt::mul_full(
            self.phi.as_slice(),
            self.tmp2.as_slice(),
            self.tmp.as_mut_slice(),
            NX,
            &self.ext,
        );
        // P (kappa_f~ - E~) P' is symmetric: its lower half, mirrored.
        qt::full_mul_transpose(
            self.tmp.as_slice(),
            self.phi.as_slice(),
            self.kappa_schur.as_mut_slice(),
            NX,
            true,
        );
        self.kappa_schur += &self.e_schur;
        self.chol_kappa.factor(&self.kappa_schur).map_err(|_| {
            LinalgError::NotPositiveDefinite {
                what: "finite-time kappa(t)",
                index: 0,
            }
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

    fn require_kappa(&self) -> Result<(), LinalgError> {
        match self.kappa_state {
            Kappa::Factored { .. } => Ok(()),
            Kappa::NotFactored => Err(LinalgError::NotReady {
                what: "finite-time kappa(t) not factored (kappa_factored first)",
            }),
        }
    }

    /// K(t) = K- + U kappa~^-1 U' into `k` after [`Self::kappa_factored`] (`k_minus` the same
    /// K-): with kappa~ = L L' and X = L^-1 U', K(t) = K- + X' X, exactly symmetric.
    pub fn riccati(
        &mut self,
        k_minus: &SMatrix<f64, NX, NX>,
        k: &mut SMatrix<f64, NX, NX>,
    ) -> Result<(), LinalgError> {
        self.require_kappa()?;
        self.k_minus_plus_inverse(true, k_minus, k);
        if !k.iter().all(|v| v.is_finite()) {
            return Err(LinalgError::NonFinite {
                what: "finite-time K(t)",
            });
        }
        Ok(())
    }

    /// `out = K(t) v = K- v + U kappa~^-1 U' v` after [`Self::kappa_factored`] (`k_minus` the
    /// same K-): two matrix-vector products and two triangular solves, without forming K(t).
    pub fn riccati_times(
        &mut self,
        k_minus: &SMatrix<f64, NX, NX>,
        v: &SVector<f64, NX>,
        out: &mut SVector<f64, NX>,
    ) -> Result<(), LinalgError> {
        self.require_kappa()?;
        let mut y = SVector::<f64, NX>::zeros();
        gemv(&mut y, &self.ut, v, 0.0);
        self.chol_kappa.solve_in_place(&mut y)?;
        gemv_tr(out, &self.ut, &y);
        gemv(out, k_minus, v, 1.0);
        if !out.iter().all(|x| x.is_finite()) {
            return Err(LinalgError::NonFinite {
                what: "finite-time K(t) v",
            });
        }
        Ok(())
    }
}

impl<const NX: usize> FactoredFiniteTime<NX> {
    /// The controllability and observability margins of the last [`Self::gain_factored`]
    /// (from its E~; the factor of E~ takes `chol`, whose F - K- factor is dead by then, as
    /// [`Self::stabilizing_from_identity`] does).
    pub fn margins(&mut self, q: &SVector<f64, NX>) -> Margins {
        Margins::of_finite_time(&mut self.chol, &self.e_schur, q)
    }

    /// E = U E~ U' of the last [`Self::gain_factored`] (two dense products, formed once).
    pub fn e_matrix(&mut self) -> &SMatrix<f64, NX, NX> {
        if self.e_form == EForm::SchurBasis {
            self.ut.tr_mul_to(&self.e_schur, &mut self.tmp);
            self.tmp.mul_to(&self.ut, &mut self.e);
            symmetrize(&mut self.e);
            self.e_form = EForm::Formed;
        }
        &self.e
    }

    /// `out = K- + E^-1` from the E of the last [`Self::gain_factored`]: the stabilising
    /// solution by the identity E = (K+ - K-)^-1 (a warm start for the infinite-horizon
    /// hand-over).
    pub fn stabilizing_from_identity(
        &mut self,
        k_minus: &SMatrix<f64, NX, NX>,
        out: &mut SMatrix<f64, NX, NX>,
    ) -> Result<(), LinalgError> {
        self.chol.factor(&self.e_schur)?;
        self.k_minus_plus_inverse(false, k_minus, out);
        Ok(())
    }

    /// `out = K- + U M^-1 U'` for `M` = kappa~ (`kappa`, factored in `chol_kappa`) or E~
    /// (factored in `chol`): with `M = L L'` and `X = L^-1 U'`, `K- + X' X`, exactly symmetric.
    fn k_minus_plus_inverse(
        &mut self,
        kappa: bool,
        k_minus: &SMatrix<f64, NX, NX>,
        out: &mut SMatrix<f64, NX, NX>,
    ) {
        let l = if kappa { &self.chol_kappa } else { &self.chol }.factor_l();
        self.tmp.copy_from(&self.ut);
        chol_forward_slice(l.as_slice(), NX, self.tmp.as_mut_slice());
        self.tmp.transpose_to(&mut self.tmp2);
        dense::mul_sym(
            self.tmp2.as_slice(),
            NX,
            NX,
            self.tmp.as_slice(),
            out.as_mut_slice(),
        );
        *out += k_minus;
        symmetrize(out);
    }
}

impl<const NX: usize> Default for FactoredFiniteTime<NX> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const NX: usize> FiniteTimeWorkspace<NX> {
    pub fn new() -> Self {
        FiniteTimeWorkspace {
            factored: FactoredFiniteTime::new(),
            lyap: LyapunovWorkspace::new(Const::<NX>),
            acl: SMatrix::zeros(),
            kappa: SMatrix::zeros(),
        }
    }

    /// The finite-time Riccati solution K(t) into `k`, from A, S = B R^-1 B', the
    /// anti-stabilising K- and the terminal weight F, at time `t` with horizon `tf` (t <= tf).
    pub fn gain(
        &mut self,
        a: &SMatrix<f64, NX, NX>,
        s: &SMatrix<f64, NX, NX>,
        k_minus: &SMatrix<f64, NX, NX>,
        f: &SMatrix<f64, NX, NX>,
        t: f64,
        tf: f64,
        k: &mut SMatrix<f64, NX, NX>,
    ) -> Result<FiniteTimeReport, LinalgError> {
        self.acl.copy_from(a);
        self.acl.gemm(-1.0, s, k_minus, 1.0);
        let rep = lyapunov(
            &mut self.lyap,
            &self.acl,
            s,
            LyapunovForm::Standard,
            &mut self.factored.e,
        )?;
        self.factored.e_form = EForm::Formed;
        // kappa(Tf) = (F - K-)^-1 (positive definite: F >= 0 and K- < 0).
        self.factored.tmp.copy_from(f);
        self.factored.tmp -= k_minus;
        FactoredFiniteTime::spd_inverse(
            &mut self.factored.chol,
            &self.factored.tmp,
            &mut self.factored.tmp2,
        )?;
        self.factored.tmp2 -= &self.factored.e;
        let time_to_go = tf - t;
        let ex = expm_scaled(
            &mut self.factored.expm,
            &self.acl,
            -time_to_go,
            &mut self.factored.phi,
        )?;
        // kappa = E + Phi (kappa_f - E) Phi'.
        self.factored
            .tmp
            .gemm(1.0, &self.factored.phi, &self.factored.tmp2, 0.0);
        self.kappa.copy_from(&self.factored.e);
        self.kappa
            .gemm(1.0, &self.factored.tmp, &self.factored.phi.transpose(), 1.0);
        symmetrize(&mut self.kappa);
        FactoredFiniteTime::spd_inverse(&mut self.factored.chol, &self.kappa, k)?;
        *k += k_minus;
        Ok(FiniteTimeReport {
            lyapunov_residual: rep.residual,
            expm_squarings: ex.squarings,
            time_to_go,
            expm_degree: ex.degree,
            expm_split: ex.split,
            expm_denominator_cond1: ex.denominator_cond1,
        })
    }
}

impl<const NX: usize> Default for FiniteTimeWorkspace<NX> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const NX: usize> core::ops::Deref for FiniteTimeWorkspace<NX> {
    type Target = FactoredFiniteTime<NX>;
    fn deref(&self) -> &FactoredFiniteTime<NX> {
        &self.factored
    }
}

impl<const NX: usize> core::ops::DerefMut for FiniteTimeWorkspace<NX> {
    fn deref_mut(&mut self) -> &mut FactoredFiniteTime<NX> {
        &mut self.factored
    }
}

/// `y = A x + beta y` (nalgebra's `gemv`). Not inlined: on the Cortex-A53 the unrolled 40 x 40
/// products kept kilobytes of spills in the frame of the step's command path.
#[inline(never)]
pub(crate) fn gemv<const R: usize, const C: usize>(
    y: &mut SVector<f64, R>,
    a: &SMatrix<f64, R, C>,
    x: &SVector<f64, C>,
    beta: f64,
) {
    y.gemv(1.0, a, x, beta);
}

/// `y = A' x` (nalgebra's `gemv_tr`), not inlined for the same reason as [`gemv`].
#[inline(never)]
pub(crate) fn gemv_tr<const R: usize, const C: usize>(
    y: &mut SVector<f64, C>,
    a: &SMatrix<f64, R, C>,
    x: &SVector<f64, R>,
) {
    y.gemv_tr(1.0, a, x, 0.0);
}
