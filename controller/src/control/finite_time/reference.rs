//! The dense reference path of the finite-time gain, for tests and benches (feature
//! `reference`): the closed form of the paper's Eq. (19) as written (section 3, after Eq. 19),
//! kappa(t) = E + exp(Acl (t - Tf)) ((F - K-)^-1 - E) exp(Acl' (t - Tf)) with
//! Acl E + E Acl' = S, and K(t) = K- + kappa(t)^-1, on dense matrices with its own Schur
//! factorisation and the dense exponential; and the flight path in scratch of its own.

use super::kappa::FactoredFiniteTime;
use super::problem::{FiniteTimeReport, Problem};
use super::scratch::FINITE_TIME_SCRATCH;
use crate::linalg::{
    expm_scaled, lyapunov, symmetrize, ExpmWorkspace, LinalgError, LyapunovForm, LyapunovWorkspace,
};
use nalgebra::{Const, SMatrix};

/// The flight path plus the dense reference path's own buffers ([`Self::gain`]: its own
/// Schur factorisation of Acl and the dense exponential) and a scratch of its own, so that
/// its flight-path methods take no scratch argument ([`Self::flight`] is the flight path).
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

    /// The flight path of the last [`Self::gain_factored`] or [`Self::kappa_factored`].
    pub fn flight(&mut self) -> &mut FactoredFiniteTime<NX> {
        &mut self.factored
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
    pub fn gain_factored<const NU: usize>(
        &mut self,
        p: &Problem<'_, NX, NU>,
        t: f64,
        k: &mut SMatrix<f64, NX, NX>,
    ) -> Result<FiniteTimeReport, LinalgError> {
        self.ut.copy_from(&p.closed_loop.ut);
        let (ft, _, mut scratch) = self.split();
        ft.gain_factored(p, t, k, &mut scratch)
    }

    /// [`FactoredFiniteTime::kappa_factored`] in this workspace's scratch.
    pub fn kappa_factored<const NU: usize>(
        &mut self,
        p: &Problem<'_, NX, NU>,
        t: f64,
    ) -> Result<FiniteTimeReport, LinalgError> {
        self.ut.copy_from(&p.closed_loop.ut);
        let (ft, _, mut scratch) = self.split();
        ft.kappa_factored(p, t, &mut scratch)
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
    #[allow(clippy::too_many_arguments)]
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
