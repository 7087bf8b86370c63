//! What goes into one finite-time gain and what comes out: the data of the paper's Eq. (19)
//! and its boundary condition kappa(Tf) = (F - K-)^-1 (section 3), and the figures of the
//! evaluation.

use crate::linalg::SchurForm;
use nalgebra::{Const, SMatrix, SVector};

/// The inputs of the finite-time gain of one snapshot for `NX` states and `NU` inputs: what
/// this step's Riccati solve leaves behind and the configuration's terminal weight and horizon.
#[derive(Clone, Copy)]
pub struct Problem<'a, const NX: usize, const NU: usize> {
    /// The closed loop Acl = A - S K- = U T U', factored (e.g.
    /// [`crate::linalg::CareWorkspace::current_closed_loop_minus`]).
    pub closed_loop: &'a SchurForm<Const<NX>>,
    /// G with S = B R^-1 B' = G G' ([`crate::linalg::CareWorkspace::g_matrix`]).
    pub g: &'a SMatrix<f64, NX, NU>,
    /// The anti-stabilising CARE solution K- (negative definite).
    pub k_minus: &'a SMatrix<f64, NX, NX>,
    /// The diagonal of the terminal weight F (F >= 0).
    pub f: &'a SVector<f64, NX>,
    /// The horizon Tf, s.
    pub tf: f64,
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
