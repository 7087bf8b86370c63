//! `stats.json` of a merged campaign (`sms-sim mc merge`). Deterministic: the same bytes for
//! any shard count K and thread count J (runs in index order, no paths, no wall times).

use crate::output::summary::JointMap;
use serde::{Deserialize, Serialize};

pub const STATS_FORMAT: &str = "sms-sim-mc-stats";

/// Percentile levels of every metric, %: the median and the 1, 2 and 3 sigma points of a
/// normal (0.135 / 99.865 % are the 3-sigma tails a 99.73 % requirement reads).
pub const LEVELS: [f64; 7] = [0.135, 2.275, 15.865, 50.0, 84.135, 97.725, 99.865];

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricStats {
    /// Runs that completed (errors carry no metric).
    pub count: u64,
    pub mean: f64,
    pub sd: f64,
    pub min: f64,
    pub max: f64,
    /// Nearest-rank percentiles at [`LEVELS`], keyed `p0.135` ... `p99.865`.
    pub percentiles: JointMap<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PassRate {
    pub passes: u64,
    /// Runs merged (missing runs not counted).
    pub runs: u64,
    pub rate: f64,
    /// One-sided Clopper-Pearson lower bounds of the pass probability.
    pub lower_90: f64,
    pub lower_95: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRef {
    pub index: u64,
    pub seed: String,
    pub status: String,
    pub value: Option<f64>,
    /// Re-runs it bit for bit into its directory (DIR: the campaign's).
    pub command: String,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub reasons: Vec<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Worst {
    pub metric: String,
    pub runs: Vec<RunRef>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sensitivity {
    pub parameter: String,
    /// Spearman's rank correlation with the worst criterion ratio over the completed runs.
    pub spearman: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CampaignStats {
    pub format: String,
    pub version: u32,
    pub scenario_name: String,
    pub scenario_hash: String,
    pub master_seed: u64,
    pub runs_planned: u64,
    pub runs_merged: u64,
    /// Runs not (yet) finished, listed, never silently left out.
    pub missing: Vec<u64>,
    pub pass: PassRate,
    pub fail: u64,
    pub error: u64,
    /// The scenario's criteria, SI, by metric name.
    pub criteria: JointMap<f64>,
    pub metrics: JointMap<MetricStats>,
    /// Per criterion metric (and the worst ratio), the five worst runs.
    pub worst: Vec<Worst>,
    /// Every run that did not pass, with its reasons.
    pub not_passed: Vec<RunRef>,
    /// Dispersed parameters by |Spearman rho|, largest first.
    pub sensitivity: Vec<Sensitivity>,
}
