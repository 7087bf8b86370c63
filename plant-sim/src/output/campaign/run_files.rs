//! The files of one campaign run, `run_NNNNNN/` (`sms-sim mc run`): `applied.json` (the
//! dispersed values read back from the plant and controller as built), `summary.json` (what
//! the run did, deterministic: the same bits on every re-run), `timing.json` (wall times, a
//! measurement), optionally `trajectory.csv` (decimated), and the `complete` marker. SI units
//! throughout (m, rad, N, N m, s); a group's figure is the largest |value| over its joints.

use crate::dispersion::params::Value;
use crate::output::summary::JointMap;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// `applied.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Applied {
    pub index: u64,
    pub seed: String,
    /// Every dispersed parameter's value as constructed.
    pub values: BTreeMap<String, Value>,
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Completed and met every criterion.
    Pass,
    /// Completed, and missed a criterion.
    Fail,
    /// Did not complete: diverged, produced a non-finite value, left a bound, was refused
    /// (its drawn setup is not a valid model or controller) or panicked.
    Error,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Pass => "pass",
            Status::Fail => "fail",
            Status::Error => "error",
        }
    }
}

/// Ticks by the controller's mode and by the gain behind the command.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeCounts {
    pub finite_time: u64,
    pub station_keeping: u64,
    pub infinite_horizon: u64,
    pub lqr: u64,
    pub safe: u64,
    pub fresh: u64,
    pub held: u64,
    pub fallback: u64,
    /// Ticks whose health carried a solver or dynamics error (a failed gain solve).
    pub solver_failures: u64,
    pub first_error: Option<String>,
}

/// Actuator saturation over the run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SaturationSummary {
    /// Ticks with at least one clipped force.
    pub any_ticks: u64,
    pub fraction: f64,
    /// Clipped ticks per coordinate (those with any), and the first and last time.
    pub joints: JointMap<JointSaturation>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSaturation {
    pub ticks: u64,
    pub first_t: f64,
    pub last_t: f64,
}

/// Per-time samples of each group's error |q - q_ref| (largest over its joints), every
/// `every_ticks` ticks from t = 0.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Envelope {
    pub dt: f64,
    pub groups: JointMap<Vec<f64>>,
}

/// `summary.json` of a campaign run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSummary {
    pub index: u64,
    pub seed: String,
    pub status: Status,
    /// Why the run is not a pass: its error, or each missed criterion.
    pub reasons: Vec<String>,
    pub steps_planned: u64,
    pub steps_run: u64,
    pub t_end: f64,
    /// Per group, at t_end.
    pub final_error: JointMap<f64>,
    pub final_rate: JointMap<f64>,
    /// Per joint, q(t_end) - q_ref.
    pub final_error_joints: JointMap<f64>,
    /// Largest delivered |u| per group.
    pub max_abs_u: JointMap<f64>,
    /// Largest |measured - true| of q per group (`[sensors]` only).
    pub max_sensor_error: Option<JointMap<f64>>,
    pub saturation: Option<SaturationSummary>,
    pub modes: ModeCounts,
    /// Smallest controllability margin the controller reported (its Gramian).
    pub min_controllability_margin: Option<f64>,
    /// Largest base speed (m/s) and norm of the base's Euler rates (rad/s).
    pub max_base_speed: f64,
    pub max_base_angular_rate: f64,
    /// Largest value / limit over the criteria (<= 1: met); `None` for an error.
    pub worst_criterion_ratio: Option<f64>,
    pub envelope: Envelope,
}

/// `timing.json`: where the run's wall time went, s (not deterministic; never merged into
/// `runs.csv` or `stats.json`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timing {
    pub wall_s: f64,
    pub controller_s: f64,
    pub plant_s: f64,
    /// The sink during the run (summary, envelope, decimated trajectory).
    pub record_s: f64,
    /// Setup before the first step (models, controller arming).
    pub setup_s: f64,
    /// Writing the run's files and the rename.
    pub output_s: f64,
}
