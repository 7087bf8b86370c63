//! What the regulator reports: the mode of the law, why a command is degraded or zero, how old
//! the gain behind it is.

use crate::linalg::{CarePath, CareReport, LinalgError};
use crate::DynamicsError;

/// What the step is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    FiniteTime,
    /// t >= Tf: infinite-horizon SDRE for station keeping.
    StationKeeping,
    InfiniteHorizon,
    Lqr,
    /// No valid gain or a bad state: the safe command was output.
    Safe,
}

impl Mode {
    /// A stable code for the mode (the hand-over's words).
    pub fn code(self) -> u32 {
        match self {
            Mode::FiniteTime => 1,
            Mode::StationKeeping => 2,
            Mode::InfiniteHorizon => 3,
            Mode::Lqr => 4,
            Mode::Safe => 5,
        }
    }

    /// The mode of [`Self::code`].
    pub fn from_code(code: u32) -> Option<Mode> {
        Some(match code {
            1 => Mode::FiniteTime,
            2 => Mode::StationKeeping,
            3 => Mode::InfiniteHorizon,
            4 => Mode::Lqr,
            5 => Mode::Safe,
            _ => return None,
        })
    }
}

/// Why a step or a gain solve failed, or why a command is the safe command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepError {
    /// The state had a NaN or infinite entry at this index.
    NonFiniteState {
        index: usize,
    },
    /// Time was not finite.
    NonFiniteTime,
    Dynamics(DynamicsError),
    Solver(LinalgError),
    /// The computed command was not finite.
    NonFiniteCommand,
    /// No gain was ever published and no fallback was designed at arming.
    NoGain,
}

/// Which gain a command used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GainSource {
    /// The newest gain, and the newest gain solve succeeded.
    Fresh,
    /// The newest gain, held: `failed_solves` gain solves failed since it was published, or
    /// (with `failed_solves` 0 when no solve failed) it is older than the limit and there is
    /// no fallback.
    Held { failed_solves: u64 },
    /// The newest gain was older than the limit: the LQR gain designed at arming.
    Fallback,
}

/// Age of a gain at a command: since the state it was solved from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainAge {
    pub ticks: u64,
    pub seconds: f64,
}

/// Health of one command (the fast task).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandHealth {
    /// The mode of the gain applied; `Safe` for the safe command.
    pub mode: Mode,
    /// The gain applied; `None` for the safe command.
    pub source: Option<GainSource>,
    /// Age of the newest solved gain the command holds (also when it was too old and the
    /// fallback was applied); `None` when no gain was ever received.
    pub gain_age: Option<GainAge>,
    /// Why the command is the safe command, or why the gain is held (the last solve's error,
    /// single-task step only).
    pub error: Option<StepError>,
}

/// Health of one single-task step (gain solve and command in the same tick).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Health {
    pub mode: Mode,
    /// The gain solve's error (the command then holds the last good gain or falls back), or
    /// why the command is the safe command.
    pub error: Option<StepError>,
    /// Riccati path and figures of this step (`None` when no CARE was solved: LQR after its
    /// first step, or a failed step).
    pub care: Option<CareReport>,
    /// Relative residual of the E Lyapunov equation (`None` unless a finite-time gain was
    /// computed).
    pub lyapunov_residual: Option<f64>,
    /// Tf - t (negative after Tf).
    pub time_to_go: f64,
    /// The gain the command used (`None`: the safe command).
    pub source: Option<GainSource>,
    /// Age of the gain held (see [`CommandHealth::gain_age`]).
    pub gain_age: Option<GainAge>,
}

impl Health {
    pub fn ok(&self) -> bool {
        self.error.is_none()
    }
    pub fn care_path(&self) -> Option<CarePath> {
        self.care.map(|c| c.path)
    }
}

/// The safe command: zero generalized force (the plant coasts; no actuator is driven by a bad
/// state or when no gain exists).
pub const SAFE_COMMAND: f64 = 0.0;
