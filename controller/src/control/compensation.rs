//! Gain freshness (issue 25, item 2): a gain solved on a slow processor is applied L ticks after
//! the state it was solved from, and the finite-time K(t) of the paper's Eqs. 15-19 lags by the
//! same time. Three independent compensations, each a choice of this plain configuration
//! (the scenario's `[controller.compensation]`, the C interface's `Sms20Compensation`):
//!
//! - [`SolveTime::ExpectedUse`]: K(t) is evaluated at the snapshot's time plus the expected
//!   latency (the gain task's own, estimated online from its recent gains' first uses:
//!   [`crate::control::latency`]), the time the gain will be applied;
//! - [`StatePrediction::SdcModel`]: the state is advanced by the same time through the
//!   snapshot's SDC model (Eq. 12, x' = A(x_s) x + B(x_s) u) with the commands in flight
//!   (u = X (x_ref - x) of the gain the command applies meanwhile), and the gain solved there
//!   ([`crate::control::prediction`]);
//! - [`GainInterpolation::Extrapolate`]: the command extrapolates X linearly in time from the
//!   two newest gains to its own tick (one more matrix-vector product per command).
//!
//! [`Compensation::NONE`] (the default) is the law of issue 13: the gain of the snapshot at its
//! own time, held until the next.

use crate::control::health::GainAge;

/// When the finite-time K(t) of a gain is evaluated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SolveTime {
    /// At the snapshot's own time (issue 13's law).
    #[default]
    Snapshot,
    /// At the snapshot's time plus the expected latency: when the gain will first be applied.
    ExpectedUse,
}

/// Which state a gain is solved at.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StatePrediction {
    /// The snapshot itself.
    #[default]
    Snapshot,
    /// The snapshot advanced by the expected latency through its SDC model and the commands in
    /// flight.
    SdcModel,
}

/// How the command applies the gains it receives.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GainInterpolation {
    /// The newest gain as solved, until the next arrives.
    #[default]
    Hold,
    /// X extrapolated linearly in time from the two newest gains (same mode and target) to the
    /// command's tick, by at most [`MAX_EXTRAPOLATION`] of their spacing.
    Extrapolate,
}

/// The farthest the command extrapolates X, in spacings of the two gains it extrapolates from:
/// a gain task that falls behind does not turn a trend into a guess (a later tick holds the
/// gain extrapolated this far).
pub const MAX_EXTRAPOLATION: f64 = 2.0;

/// The gain task's latency estimate (the time from a snapshot to the first command that applies
/// its gain): a running high percentile of the last `window` observations, bounded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatencyOptions {
    /// The percentile of the observations taken as the expected latency, in (0, 1].
    pub percentile: f64,
    /// Observations kept, 1 to [`MAX_LATENCY_WINDOW`].
    pub window: usize,
    /// The expected latency before the first observation, s (>= 0; 0: no lead until measured).
    pub initial_s: f64,
    /// The largest latency the solver will lead its gains by, s (> 0, at most [`MAX_LEAD_S`]):
    /// an observation above it counts as this (a stalled gain task does not push K(t) far
    /// ahead).
    pub max_s: f64,
}

/// The largest `max_s`, s: ten times the command law's default gain-age limit (a prediction
/// over it takes at most [`crate::control::prediction::MAX_SUBSTEPS`] substeps).
pub const MAX_LEAD_S: f64 = 1.0;
const _: () = assert!(
    crate::control::prediction::MAX_SUBSTEPS as f64 * crate::control::prediction::MAX_SUBSTEP_S
        >= MAX_LEAD_S
);

/// The most observations a latency estimate keeps (its buffer, in the solver).
pub const MAX_LATENCY_WINDOW: usize = 32;

impl LatencyOptions {
    /// The 90th percentile of the last 16 gains, nothing assumed before the first, at most
    /// 0.1 s (the command law's default gain-age limit).
    pub const DEFAULT: Self = LatencyOptions {
        percentile: 0.9,
        window: 16,
        initial_s: 0.0,
        max_s: 0.1,
    };
}

impl Default for LatencyOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The gain-freshness configuration of a gain solver (module notes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Compensation {
    pub solve_time: SolveTime,
    pub state: StatePrediction,
    pub interpolation: GainInterpolation,
    pub latency: LatencyOptions,
}

impl Compensation {
    /// No compensation: issue 13's law.
    pub const NONE: Self = Compensation {
        solve_time: SolveTime::Snapshot,
        state: StatePrediction::Snapshot,
        interpolation: GainInterpolation::Hold,
        latency: LatencyOptions::DEFAULT,
    };

    /// Every compensation on, with the default latency estimate.
    pub const ALL: Self = Compensation {
        solve_time: SolveTime::ExpectedUse,
        state: StatePrediction::SdcModel,
        interpolation: GainInterpolation::Extrapolate,
        latency: LatencyOptions::DEFAULT,
    };

    /// The first field that cannot be flown.
    pub fn check(&self) -> Result<(), CompensationError> {
        let l = &self.latency;
        if !(l.percentile > 0.0 && l.percentile <= 1.0) {
            return Err(CompensationError::Percentile {
                value: l.percentile,
            });
        }
        if !(1..=MAX_LATENCY_WINDOW).contains(&l.window) {
            return Err(CompensationError::Window { value: l.window });
        }
        if !(l.max_s > 0.0 && l.max_s <= MAX_LEAD_S) {
            return Err(CompensationError::MaxLatency { value: l.max_s });
        }
        if !(l.initial_s.is_finite() && l.initial_s >= 0.0 && l.initial_s <= l.max_s) {
            return Err(CompensationError::InitialLatency { value: l.initial_s });
        }
        Ok(())
    }

    /// The solve uses the expected latency (to lead K(t), the state, or both).
    pub fn leads(&self) -> bool {
        self.solve_time == SolveTime::ExpectedUse || self.state == StatePrediction::SdcModel
    }

    /// What a gain solved with this configuration carries.
    pub fn choices(&self) -> Compensated {
        Compensated {
            solve_time: self.solve_time,
            state: self.state,
            interpolation: self.interpolation,
        }
    }
}

impl Default for Compensation {
    fn default() -> Self {
        Self::NONE
    }
}

/// A compensation the solver cannot fly with (the field and its value).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CompensationError {
    /// `latency.percentile` must be in (0, 1].
    Percentile { value: f64 },
    /// `latency.window` must be 1 to [`MAX_LATENCY_WINDOW`].
    Window { value: usize },
    /// `latency.initial_s` must be finite, >= 0 and <= `latency.max_s`.
    InitialLatency { value: f64 },
    /// `latency.max_s` must be > 0 and at most [`MAX_LEAD_S`].
    MaxLatency { value: f64 },
}

/// The compensations a gain was solved with (carried by the gain to the command, which reports
/// them in its health).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Compensated {
    pub solve_time: SolveTime,
    pub state: StatePrediction,
    pub interpolation: GainInterpolation,
}

impl Compensated {
    /// None of them (issue 13's gain; the arming LQR design).
    pub const NONE: Self = Compensated {
        solve_time: SolveTime::Snapshot,
        state: StatePrediction::Snapshot,
        interpolation: GainInterpolation::Hold,
    };

    /// A stable code (the hand-over's word): bit 0 the solve time, bit 1 the state, bit 2 the
    /// interpolation.
    pub fn code(self) -> u32 {
        u32::from(self.solve_time == SolveTime::ExpectedUse)
            | u32::from(self.state == StatePrediction::SdcModel) << 1
            | u32::from(self.interpolation == GainInterpolation::Extrapolate) << 2
    }

    /// The choices of [`Self::code`] (`None` for a code with other bits).
    pub fn from_code(code: u32) -> Option<Self> {
        if code > 7 {
            return None;
        }
        let pick = |bit: u32| code & (1 << bit) != 0;
        Some(Compensated {
            solve_time: if pick(0) {
                SolveTime::ExpectedUse
            } else {
                SolveTime::Snapshot
            },
            state: if pick(1) {
                StatePrediction::SdcModel
            } else {
                StatePrediction::Snapshot
            },
            interpolation: if pick(2) {
                GainInterpolation::Extrapolate
            } else {
                GainInterpolation::Hold
            },
        })
    }
}

/// Which compensation one command used (its health).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandCompensation {
    /// What the applied gain was solved with.
    pub gain: Compensated,
    /// How far ahead of its snapshot the gain was solved: the latency the solve expected (zero
    /// when it led by nothing).
    pub lead: GainAge,
    /// Whether this command extrapolated X.
    pub extrapolation: Extrapolation,
}

/// The command's X: the gain as solved, or extrapolated from the two newest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Extrapolation {
    /// The newest gain's X as solved (no extrapolation asked, or none possible: no older gain
    /// of the same mode and target, a held gain, the same solve time).
    None,
    /// X = X1 + s (X1 - X0), s = (t - t1) / (t1 - t0) clamped to [-1, [`MAX_EXTRAPOLATION`]],
    /// t1 and t0 the times the newest and the older gain were solved for.
    Linear { fraction: f64 },
}
