//! Arming, before the clock starts: the one way every caller gets the law ready to fly from
//! the initial state (the single-task [`crate::regulator::Controller::arm`], the two tasks of
//! the bridge and of the C interface, the simulator's two-rate law).
//!
//! Two designs on the arming state, in this order:
//! 1. the fallback: the LQR gain of A, B frozen there for the target (the paper's section 5.3
//!    law), which the command flies once solved gains grow older than
//!    [`crate::control::command::CommandOptions::max_gain_age_s`];
//! 2. the first gain: the cold solve of the arming state itself (sign-function CARE), so that
//!    every later solve starts warm and the command has a gain from the first tick.

use crate::control::command::CommandLaw;
use crate::control::gain_solver::{GainSolver, SolveReport};
use crate::control::health::{GainAge, StepError};
use crate::control::state::CheckedState;

/// A successful arming: the fallback is designed and the first gain solved. (The
/// `Result<Armed, ArmError>` of arming is `must_use`: an arming whose failure nobody looks at
/// flies without a fallback or a first gain.)
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Armed {
    /// The cold solve of the arming state (its CARE figures; for the LQR law, the fallback's
    /// own gain, restamped: no second CARE).
    pub first_gain: SolveReport,
}

/// Why arming failed, and how far it got.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ArmError {
    /// The arming state or its time is not finite: nothing was designed.
    State(StepError),
    /// The LQR fallback could not be designed: there is no fallback, and no first gain was
    /// tried.
    Fallback(StepError),
    /// The fallback is designed; the first solve failed (the command has no gain until a later
    /// solve succeeds, and flies the fallback meanwhile).
    FirstGain(StepError),
}

impl ArmError {
    /// The error of the stage that failed.
    pub fn step_error(&self) -> StepError {
        match *self {
            ArmError::State(e) | ArmError::Fallback(e) | ArmError::FirstGain(e) => e,
        }
    }
}

/// Arm `solver` and `law` at the checked arming state: the LQR fallback into the law, then the
/// first gain, solved cold and accepted by the law. A previous fallback is dropped first, so on
/// an error the law has none.
pub fn arm<const N: usize, const NX: usize, const NH: usize>(
    solver: &mut GainSolver<N, NX, NH>,
    law: &mut CommandLaw<N, NX>,
    state: CheckedState<'_, N>,
) -> Result<Armed, ArmError> {
    law.clear_fallback();
    let lqr = solver.arm(state).map_err(ArmError::Fallback)?;
    law.set_fallback(lqr);
    // For the arming state's own time: the command flies it from the first tick.
    let first_gain = solver
        .solve_for(state, GainAge::ZERO)
        .map_err(ArmError::FirstGain)?;
    // A successful solve leaves its gain in the solver.
    if let Some(g) = solver.gain() {
        law.accept(g);
        // Solved before the clock starts: its first use says nothing of the gain task's
        // latency.
        law.forget_first_use();
    }
    Ok(Armed { first_gain })
}
