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
use crate::linalg::{check_finite, filled, fro_slice, symmetrize};
use crate::linalg::{
    expm_quasi_triangular_in, expm_scaled, lyapunov, norm_fro, CholeskyWorkspace, ExpmReport,
    ExpmVectors, ExpmWorkspace, LinalgError, LyapunovForm, LyapunovWorkspace, SchurForm,
};
use nalgebra::{Const, SMatrix, SMatrixViewMut, SVector};

/// `NX x NX` blocks of scratch the finite-time gain borrows from its caller for one call
/// (the gain solver lends the Riccati solver's, free after its call:
/// [`crate::linalg::CareWorkspace::lend`]), column-major slices of at least `NX^2`. Their
/// roles: the exponential's nine (0 to 8; outside it, 0 is a product's scratch and 1 is
/// kappa~), 9 P = exp(T (t - Tf)), 10 the Lyapunov right-hand side W and then kappa_f~ - E~.
pub const FINITE_TIME_SCRATCH: usize = 12;
const _: () = assert!(FINITE_TIME_SCRATCH == crate::linalg::LENT_BLOCKS);

/// A caller's scratch ([`FINITE_TIME_SCRATCH`] blocks).
pub type Scratch<'a, 'b> = &'a mut [&'b mut [f64]; FINITE_TIME_SCRATCH];

/// What the finite-time gain for `NX` states keeps on the flight path (the Schur basis of the
/// Riccati solver's closed loop: [`Self::gain_factored`]); what the gain solver holds. Its
/// scratch is the caller's ([`FINITE_TIME_SCRATCH`]).
pub struct FactoredFiniteTime<const NX: usize> {
    expm: ExpmVectors<Const<NX>>,
    chol: CholeskyWorkspace<Const<NX>>,
    /// Cholesky factor of kappa~ = U' kappa(t) U (valid when `kappa_state` is `Factored`).
    chol_kappa: CholeskyWorkspace<Const<NX>>,
    kappa_state: Kappa,
    /// U' E U ([`Self::gain_factored`]; E itself: [`Self::e_into`]).
    pub e_schur: SMatrix<f64, NX, NX>,
    ext: [usize; NX],
}

/// The flight path plus the dense reference path's own buffers ([`Self::gain`]: its own
/// Schur factorisation of Acl and the dense exponential) and a scratch of its own, so that
/// its flight-path methods take no scratch argument. Derefs to [`FactoredFiniteTime`].
pub struct FiniteTimeWorkspace<const NX: usize> {
    factored: FactoredFiniteTime<NX>,
    scratch: [SMatrix<f64, NX, NX>; FINITE_TIME_SCRATCH],
    /// U' of the closed loop of the last [`Self::kappa_factored`] (the flight path reads the
    /// Riccati solver's).
    ut: SMatrix<f64, NX, NX>,
    expm: ExpmWorkspace<Const<NX>>,
    lyap: LyapunovWorkspace<Const<NX>>,
    /// Acl = A - S K- (dense reference path [`Self::gain`]).
    pub acl: SMatrix<f64, NX, NX>,
    /// kappa(t) (dense reference path [`Self::gain`] only).
    pub kappa: SMatrix<f64, NX, NX>,
    /// E: of the dense path's [`Self::gain`], or formed by [`Self::e_matrix`].
    pub e: SMatrix<f64, NX, NX>,
    /// exp(Acl (t - Tf)) of the dense path.
    pub phi: SMatrix<f64, NX, NX>,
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

/// The caller's blocks cut to `NX^2` (an error names a short one).
fn blocks<'s, const NX: usize>(
    scratch: &'s mut [&mut [f64]; FINITE_TIME_SCRATCH],
) -> Result<[&'s mut [f64]; FINITE_TIME_SCRATCH], LinalgError> {
    let nn = NX * NX;
    if let Some(short) = scratch.iter().find(|b| b.len() < nn) {
        return Err(LinalgError::DimensionMismatch {
            what: "finite-time scratch: a block shorter than NX x NX",
            expected: (nn, 1),
            got: (short.len(), 1),
        });
    }
    Ok(scratch.each_mut().map(|b| &mut b[..nn]))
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
        scratch: Scratch,
    ) -> Result<FiniteTimeReport, LinalgError> {
        let rep = self.kappa_factored(cl, g, k_minus, f, t, tf, scratch)?;
        self.riccati(&cl.ut, k_minus, k, scratch)?;
        Ok(rep)
    }

    /// kappa(t) in the Schur basis of the factored closed loop `cl` (Acl = A - S K- = U T U',
    /// e.g. [`crate::linalg::CareWorkspace::current_closed_loop_minus`]) and its Cholesky
    /// factor, from `g` with S = G G' ([`crate::linalg::CareWorkspace::g_matrix`]), K-, the
    /// diagonal `f` of the terminal weight F, at `t` with horizon `tf`, in the caller's
    /// `scratch`. One triangular Lyapunov solve, one quasi-triangular exponential, two
    /// Cholesky factorisations and a few dense products; K(t) then follows from
    /// [`Self::riccati`] (the matrix) or [`Self::riccati_times`] (K(t) v, all a command
    /// needs). Also fills `e_schur`; errors when F - K- or kappa(t) is not positive definite.
    #[allow(clippy::too_many_arguments)]
    pub fn kappa_factored<const NU: usize>(
        &mut self,
        cl: &SchurForm<Const<NX>>,
        g: &SMatrix<f64, NX, NU>,
        k_minus: &SMatrix<f64, NX, NX>,
        f: &SVector<f64, NX>,
        t: f64,
        tf: f64,
        scratch: Scratch,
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
        let mut s = blocks::<NX>(scratch)?;
        let (_, tm) = cl.schur();
        let [tmp, kappa, .., phi, rhs, _] = &mut s;
        self.weight_in_schur_basis(&cl.ut, g, tmp, phi, rhs);
        // E~: T E~ + E~ T' = W.
        self.e_schur.as_mut_slice().copy_from_slice(rhs);
        cl.solve_schur_basis(LyapunovForm::Standard, &mut self.e_schur)?;
        let lyapunov_residual = self.schur_lyapunov_residual(tm, tmp, rhs);
        if !lyapunov_residual.is_finite() {
            return Err(LinalgError::NonFinite {
                what: "finite-time E",
            });
        }
        // E > 0 needs no factorisation here: Acl is certified anti-Hurwitz and S >= 0, so
        // E = int_0^inf exp(-Acl s) S exp(-Acl' s) ds; kappa(t) (factored below) is checked,
        // and the hand-over's K- + E^-1 factors E.
        self.terminal_kappa_minus_e(cl, k_minus, f, tmp, rhs, kappa)?;
        let time_to_go = tf - t;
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
    #[allow(clippy::too_many_arguments)]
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

    /// P = exp(T (t - Tf)) into block 9 (the exponential in blocks 0 to 8); kappa~ = E~ +
    /// P (kappa_f~ - E~) P' (from block 10) into block 1, factored in `chol_kappa`.
    fn propagate_kappa(
        &mut self,
        tm: &SMatrix<f64, NX, NX>,
        time_to_go: f64,
        s: &mut [&mut [f64]; FINITE_TIME_SCRATCH],
    ) -> Result<ExpmReport, LinalgError> {
        let [m0, m1, m2, m3, m4, m5, m6, m7, m8, phi, d, _] = s;
        let mut mats = [m0, m1, m2, m3, m4, m5, m6, m7, m8].map(|m| &mut **m);
        let ex =
            expm_quasi_triangular_in(&mut self.expm, &mut mats, tm.as_slice(), -time_to_go, phi)?;
        let [tmp, kappa, ..] = mats;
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
        scratch: Scratch,
    ) -> Result<(), LinalgError> {
        self.require_kappa()?;
        let [tmp, tmp2, ..] = blocks::<NX>(scratch)?;
        self.k_minus_plus_inverse(true, ut, k_minus, k, tmp, tmp2);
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
        scratch: Scratch,
    ) -> Result<(), LinalgError> {
        let [tmp, ..] = blocks::<NX>(scratch)?;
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
        scratch: Scratch,
    ) -> Result<(), LinalgError> {
        let [tmp, tmp2, ..] = blocks::<NX>(scratch)?;
        self.chol.factor(&self.e_schur)?;
        self.k_minus_plus_inverse(false, ut, k_minus, out, tmp, tmp2);
        Ok(())
    }

    /// `out = K- + U M^-1 U'` for `M` = kappa~ (factored in `chol_kappa`) or E~ (factored in
    /// `chol`): with `M = L L'` and `X = L^-1 U'`, `K- + X' X`, exactly symmetric.
    fn k_minus_plus_inverse(
        &self,
        kappa: bool,
        ut: &SMatrix<f64, NX, NX>,
        k_minus: &SMatrix<f64, NX, NX>,
        out: &mut SMatrix<f64, NX, NX>,
        x: &mut [f64],
        xt: &mut [f64],
    ) {
        let l = if kappa { &self.chol_kappa } else { &self.chol }.factor_l();
        x.copy_from_slice(ut.as_slice());
        chol_forward_slice(l.as_slice(), NX, x);
        dense::transpose(x, NX, NX, xt);
        dense::mul_sym(xt, NX, NX, x, out.as_mut_slice());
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
        let mut expm = ExpmWorkspace::new(Const::<NX>);
        expm.estimate_condition = false;
        FiniteTimeWorkspace {
            factored: FactoredFiniteTime::new(),
            scratch: [SMatrix::zeros(); FINITE_TIME_SCRATCH],
            ut: SMatrix::zeros(),
            expm,
            lyap: LyapunovWorkspace::new(Const::<NX>),
            acl: SMatrix::zeros(),
            kappa: SMatrix::zeros(),
            e: SMatrix::zeros(),
            phi: SMatrix::zeros(),
        }
    }

    /// The flight path's parts and this workspace's scratch as the flight path takes it.
    #[allow(clippy::type_complexity)]
    fn split(
        &mut self,
    ) -> (
        &mut FactoredFiniteTime<NX>,
        &SMatrix<f64, NX, NX>,
        [&mut [f64]; FINITE_TIME_SCRATCH],
    ) {
        let scratch = self.scratch.each_mut().map(|m| m.as_mut_slice());
        (&mut self.factored, &self.ut, scratch)
    }

    /// [`FactoredFiniteTime::gain_factored`] in this workspace's scratch.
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
        self.ut.copy_from(&cl.ut);
        let (ft, _, mut scratch) = self.split();
        ft.gain_factored(cl, g, k_minus, f, t, tf, k, &mut scratch)
    }

    /// [`FactoredFiniteTime::kappa_factored`] in this workspace's scratch.
    pub fn kappa_factored<const NU: usize>(
        &mut self,
        cl: &SchurForm<Const<NX>>,
        g: &SMatrix<f64, NX, NU>,
        k_minus: &SMatrix<f64, NX, NX>,
        f: &SVector<f64, NX>,
        t: f64,
        tf: f64,
    ) -> Result<FiniteTimeReport, LinalgError> {
        self.ut.copy_from(&cl.ut);
        let (ft, _, mut scratch) = self.split();
        ft.kappa_factored(cl, g, k_minus, f, t, tf, &mut scratch)
    }

    /// [`FactoredFiniteTime::riccati`] in this workspace's scratch.
    pub fn riccati(
        &mut self,
        k_minus: &SMatrix<f64, NX, NX>,
        k: &mut SMatrix<f64, NX, NX>,
    ) -> Result<(), LinalgError> {
        let (ft, ut, mut scratch) = self.split();
        ft.riccati(ut, k_minus, k, &mut scratch)
    }

    /// [`FactoredFiniteTime::stabilizing_from_identity`] in this workspace's scratch.
    pub fn stabilizing_from_identity(
        &mut self,
        k_minus: &SMatrix<f64, NX, NX>,
        out: &mut SMatrix<f64, NX, NX>,
    ) -> Result<(), LinalgError> {
        let (ft, ut, mut scratch) = self.split();
        ft.stabilizing_from_identity(ut, k_minus, out, &mut scratch)
    }

    /// E of the last [`Self::gain_factored`], formed into `e`.
    pub fn e_matrix(&mut self) -> Result<&SMatrix<f64, NX, NX>, LinalgError> {
        let mut scratch = self.scratch.each_mut().map(|m| m.as_mut_slice());
        self.factored.e_into(&self.ut, &mut self.e, &mut scratch)?;
        Ok(&self.e)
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
            &mut self.e,
        )?;
        let [tmp, tmp2, ..] = &mut self.scratch;
        let chol = &mut self.factored.chol;
        // kappa(Tf) = (F - K-)^-1 (positive definite: F >= 0 and K- < 0).
        tmp.copy_from(f);
        *tmp -= k_minus;
        chol.factor(tmp)?;
        chol.inverse_to(tmp2)?;
        *tmp2 -= &self.e;
        let time_to_go = tf - t;
        let ex = expm_scaled(&mut self.expm, &self.acl, -time_to_go, &mut self.phi)?;
        // kappa = E + Phi (kappa_f - E) Phi'.
        tmp.gemm(1.0, &self.phi, tmp2, 0.0);
        self.kappa.copy_from(&self.e);
        self.kappa.gemm(1.0, tmp, &self.phi.transpose(), 1.0);
        symmetrize(&mut self.kappa);
        chol.factor(&self.kappa)?;
        chol.inverse_to(k)?;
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
