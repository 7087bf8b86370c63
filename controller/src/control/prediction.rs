//! The state a gain will be applied at, predicted (issue 25, item 2): the snapshot x_s advanced
//! by the expected latency through its own SDC model (the paper's Eq. 12 with A, B frozen at
//! x_s), x' = A(x_s) x + B(x_s) u, under the commands in flight, u = X (x_ref - x) of the gain
//! the command applies meanwhile. With A = [0 I; 0 -M^-1 C] and B = [0; M^-1]:
//! q' = qd, qd' = -M^-1 C qd + M^-1 u. At x_s the model is the robot's own dynamics
//! (A(x_s) x_s = f(x_s): C qd = c for either Coriolis factorisation), so the prediction errs by
//! the change of A and B over the latency, second order in it.
//!
//! Classical fourth-order Runge-Kutta (Hairer, Norsett & Wanner, "Solving Ordinary Differential
//! Equations I", section II.1) in equal substeps of at most [`MAX_SUBSTEP_S`], at most
//! [`MAX_SUBSTEPS`] of them (the lead is bounded: [`crate::control::compensation::MAX_LEAD_S`]);
//! the registers live in a [`PredictionWorkspace`], not on the stack.

use crate::control::gain::Gain;
use crate::control::state::State;
use crate::dynamics::sdc::Sdc;
use crate::linalg::{filled, LinalgError};
use nalgebra::SVector;

/// The longest RK4 substep, s: a fiftieth of the fastest closed-loop time constant of the
/// paper's regulation is still longer (|lambda| h < 0.3, a local error below 1e-5 of a step).
pub const MAX_SUBSTEP_S: f64 = 0.002;
/// The most substeps of one prediction.
pub const MAX_SUBSTEPS: usize = 500;

/// The registers of one prediction (2N doubles each, plus the command).
pub struct PredictionWorkspace<const N: usize> {
    /// The predicted state (the result).
    pub x: State<N>,
    /// The RK4 weighted sum of the stage rates.
    sum: State<N>,
    /// One stage's rate.
    rate: State<N>,
    /// A stage's state.
    stage: State<N>,
    u: SVector<f64, N>,
}

impl<const N: usize> PredictionWorkspace<N> {
    /// Every register zero, at compile time.
    pub const ZEROED: Self = PredictionWorkspace {
        x: State::ZERO,
        sum: State::ZERO,
        rate: State::ZERO,
        stage: State::ZERO,
        u: filled(0.0),
    };

    /// Advance `x_s` by `horizon` s (>= 0) through the SDC model `sdc` (evaluated at `x_s`)
    /// under the commands of `gain`, into [`Self::x`]. An error for a non-finite horizon or
    /// prediction (nothing to solve at).
    pub fn predict<const NX: usize>(
        &mut self,
        sdc: &Sdc<N, NX>,
        gain: &Gain<N, NX>,
        x_s: &State<N>,
        horizon: f64,
    ) -> Result<(), LinalgError> {
        self.x = *x_s;
        if !(horizon.is_finite() && horizon >= 0.0) {
            return Err(NON_FINITE);
        }
        if horizon == 0.0 {
            return Ok(());
        }
        let steps = substeps(horizon);
        let h = horizon / steps as f64;
        for _ in 0..steps {
            self.rk4_step(sdc, gain, h);
        }
        if self.x.is_finite() {
            Ok(())
        } else {
            Err(NON_FINITE)
        }
    }

    /// x <- x + h/6 (k1 + 2 k2 + 2 k3 + k4), the stages through `stage`, `rate` and `sum`.
    fn rk4_step<const NX: usize>(&mut self, sdc: &Sdc<N, NX>, gain: &Gain<N, NX>, h: f64) {
        // k1 at x.
        self.stage = self.x;
        self.stage_rate(sdc, gain);
        self.sum = self.rate;
        for (c_stage, c_sum) in [(0.5 * h, 2.0), (0.5 * h, 2.0), (h, 1.0)] {
            self.stage = self.x;
            axpy(&mut self.stage, c_stage, &self.rate);
            self.stage_rate(sdc, gain);
            axpy(&mut self.sum, c_sum, &self.rate);
        }
        axpy(&mut self.x, h / 6.0, &self.sum);
    }

    /// `rate` = f(`stage`): q' = qd, qd' = A22 qd + M^-1 u, u = X (x_ref - stage).
    fn stage_rate<const NX: usize>(&mut self, sdc: &Sdc<N, NX>, gain: &Gain<N, NX>) {
        gain.apply(&self.stage, &mut self.u);
        self.rate.q.copy_from(&self.stage.qd);
        let a22 = sdc.a.fixed_view::<N, N>(N, N);
        let minv = sdc.b.fixed_view::<N, N>(N, 0);
        self.rate.qd.gemv(1.0, &a22, &self.stage.qd, 0.0);
        self.rate.qd.gemv(1.0, &minv, &self.u, 1.0);
    }
}

/// Substeps of at most [`MAX_SUBSTEP_S`] for `horizon` s, 1 to [`MAX_SUBSTEPS`].
fn substeps(horizon: f64) -> usize {
    let n = horizon / MAX_SUBSTEP_S;
    let whole = n as usize;
    let steps = if (whole as f64) < n { whole + 1 } else { whole };
    steps.clamp(1, MAX_SUBSTEPS)
}

/// y <- y + a v, entry by entry of x = [q; qd].
fn axpy<const N: usize>(y: &mut State<N>, a: f64, v: &State<N>) {
    y.q.axpy(a, &v.q, 1.0);
    y.qd.axpy(a, &v.qd, 1.0);
}

const NON_FINITE: LinalgError = LinalgError::NonFinite {
    what: "predicted state (SDC model over the expected latency)",
};
