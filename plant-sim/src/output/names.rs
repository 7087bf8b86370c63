//! The names the output files give the laws, the controller's modes, gain sources and gain
//! schedules (one spelling for the CSV and the summary).

use crate::scenario::{GainSchedule, LawChoice};
use controller::regulator::{GainSource, Mode};

/// Name of a law as written in scenario files.
pub fn law_name(l: LawChoice) -> &'static str {
    match l {
        LawChoice::FiniteTimeSdre => "finite_time_sdre",
        LawChoice::InfiniteSdre => "infinite_sdre",
        LawChoice::Lqr => "lqr",
        LawChoice::OpenLoopFl => "open_loop_fl",
    }
}

/// Name of a controller mode in the CSV.
pub(super) fn mode_name(m: Mode) -> &'static str {
    match m {
        Mode::FiniteTime => "finite_time",
        Mode::StationKeeping => "station_keeping",
        Mode::InfiniteHorizon => "infinite_horizon",
        Mode::Lqr => "lqr",
        Mode::Safe => "safe",
    }
}

/// Name of a gain source in the CSV.
pub(super) fn source_name(s: GainSource) -> &'static str {
    match s {
        GainSource::Fresh => "fresh",
        GainSource::Held { .. } => "held",
        GainSource::Fallback => "fallback",
    }
}

/// (P, L) of a schedule, ticks: the per-tick law is P = 1, L = 0.
pub fn schedule_ticks(s: GainSchedule) -> (u64, u64) {
    match s {
        GainSchedule::PerTick => (1, 0),
        GainSchedule::TwoRate {
            period_ticks,
            latency_ticks,
        } => (period_ticks, latency_ticks),
    }
}

/// Columns of `trajectory.csv` after `step_us`: the paper's section 4.1 check at each step. The
/// controller's margins (`controller::control::health::Margins`, empty when its step computed
/// none), then the simulation's PBH test of the SDC pair (`crate::pbh`: relative margins and
/// numerical ranks; empty for the open-loop test or where the test failed).
pub const MARGIN_COLUMNS: [&str; 6] = [
    "margin_controllability",
    "margin_observability",
    "pbh_controllability",
    "pbh_observability",
    "pbh_rank_controllability",
    "pbh_rank_observability",
];
