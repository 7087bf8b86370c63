//! `hil-report.json`: the evidence of one rehearsal, written by `sms-hil` (see
//! [`crate::report`] for how each number is found) and read by its summary, the tests and
//! scripts. The key names are the file's interface: `README.md` and the tests name them.

use super::{GainTaskStats, RecordError, RtReport};
use plant_sim::stats::Percentiles;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Who caused a deadline miss.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissCause {
    /// The late answer's controller CPU time exceeded the budget: the law was too slow.
    ComputeOverBudget,
    /// The host did not run a process in time (plant or controller woke, ran or delivered late).
    OsWakeupLateness,
    /// Nothing recorded explains it.
    Unexplained,
}

/// What the records show about one deadline miss; each reason has one cause.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum MissReason {
    /// The answer came, with CPU time over the budget.
    #[serde(rename = "controller CPU time over budget")]
    CpuOverBudget,
    /// The answer came, with wall time over the budget but CPU time within it.
    #[serde(rename = "controller preempted during its step (CPU time within budget)")]
    PreemptedDuringStep,
    /// The answer came; the plant had published the state more than T/2 late.
    #[serde(rename = "plant published late")]
    PlantPublishedLate,
    /// The answer came; the controller saw itself stalled in the window.
    #[serde(rename = "controller not scheduled (self-observed stall)")]
    AnswerAfterStall,
    /// The answer came, with nothing else late: delivery or scheduling.
    #[serde(rename = "answer delivered late (scheduling)")]
    DeliveredLate,
    /// No answer: the controller skipped the state because a newer one was waiting.
    #[serde(rename = "controller woke late and found a newer state waiting")]
    SkippedForNewer,
    /// No answer; the controller saw itself stalled between publish and deadline.
    #[serde(
        rename = "controller not scheduled between publish and deadline (self-observed stall)"
    )]
    NoAnswerAfterStall,
    /// No answer; the plant woke late (or skipped periods).
    #[serde(rename = "plant woke late")]
    PlantWokeLate,
    /// No answer and no recorded stall.
    #[serde(rename = "no answer and no recorded stall")]
    NoAnswerNoStall,
}

impl MissReason {
    /// The cause this evidence attributes the miss to.
    pub fn cause(self) -> MissCause {
        match self {
            MissReason::CpuOverBudget => MissCause::ComputeOverBudget,
            MissReason::NoAnswerNoStall => MissCause::Unexplained,
            MissReason::PreemptedDuringStep
            | MissReason::PlantPublishedLate
            | MissReason::AnswerAfterStall
            | MissReason::DeliveredLate
            | MissReason::SkippedForNewer
            | MissReason::NoAnswerAfterStall
            | MissReason::PlantWokeLate => MissCause::OsWakeupLateness,
        }
    }
}

/// Deadline misses per cause.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MissCounts {
    /// [`MissCause::ComputeOverBudget`].
    pub compute_over_budget: u64,
    /// [`MissCause::OsWakeupLateness`].
    pub os_wakeup_lateness: u64,
    /// [`MissCause::Unexplained`].
    pub unexplained: u64,
}

impl MissCounts {
    /// Counts one miss.
    pub fn add(&mut self, cause: MissCause) {
        match cause {
            MissCause::ComputeOverBudget => self.compute_over_budget += 1,
            MissCause::OsWakeupLateness => self.os_wakeup_lateness += 1,
            MissCause::Unexplained => self.unexplained += 1,
        }
    }

    /// All misses.
    pub fn total(&self) -> u64 {
        self.compute_over_budget + self.os_wakeup_lateness + self.unexplained
    }
}

/// Timing of the late answer to a missed state (microseconds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AnswerTiming {
    /// Controller wall time of the step.
    pub compute_us: f64,
    /// Controller CPU time of the step.
    pub compute_cpu_us: f64,
    /// Controller receive time - state publish time.
    pub state_delivery_us: f64,
    /// Controller send time - state publish time.
    pub answer_sent_after_publish_us: f64,
    /// Tick at which the plant saw the answer.
    pub answer_observed_tick: u64,
}

/// One deadline miss (the first 50 of a run).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MissDetail {
    /// The tick that had no answer.
    pub tick: u64,
    /// Its cause.
    pub cause: MissCause,
    /// The evidence.
    pub why: MissReason,
    /// Wake-up lateness of the tick that published the state (`None` at the first tick).
    pub plant_wake_lateness_us_of_previous_tick: Option<f64>,
    /// Wake-up lateness of this tick.
    pub this_tick_wake_lateness_us: f64,
    /// The late answer, if one came.
    #[serde(flatten)]
    pub answer: Option<AnswerTiming>,
}

/// Ticks without an answer.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MissingCommands {
    /// All of them.
    pub total: u64,
    /// Of which inside an injected controller fault (not deadline misses).
    pub during_injected_faults: u64,
}

/// Ticks that applied the safe command.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SafeCommands {
    /// Because no answer came.
    pub missing: u64,
    /// Because the answer withheld its command.
    pub withheld_by_controller: u64,
}

/// One controller process.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerEntry {
    /// Its pid.
    pub pid: u32,
    /// How it ended ("exit 0", "signal 9", ...).
    pub exit: String,
    /// Its own reason, from its statistics (`None`: it wrote none).
    pub exit_reason: Option<FlightExit>,
}

pub use super::flight_stats::FlightExit;

/// Late plant wake-ups.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlantOverruns {
    /// Wake-ups more than a period late.
    pub ticks: u64,
    /// Grid points they skipped.
    pub skipped_periods: u64,
}

/// The last state against the target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FinalError {
    /// Its time.
    pub t: f64,
    /// max |q - target|.
    pub max_abs_q_error: f64,
    /// max |qd|.
    pub max_abs_qd: f64,
    /// q - target per coordinate name.
    pub per_joint: BTreeMap<String, f64>,
}

/// Real-time set-up, requested and achieved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealtimeSummary {
    /// `--no-rt` was not given.
    pub requested: bool,
    /// The plant's (`None`: no statistics).
    pub plant: Option<RtReport>,
    /// Each controller's that wrote statistics.
    pub controllers: Vec<RtReport>,
    /// `sms-hil`'s own SCHED_FIFO while it supervised the run, one above the plant's (`None`:
    /// not requested; absent in reports written before it).
    #[serde(default)]
    pub supervisor: Option<String>,
}

/// Outcome of a controller fault (kill, stall, restart).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerFaultOutcome {
    /// SIGKILL or SIGSTOP.
    pub signal: String,
    /// The controller hit.
    pub controller_pid: Option<u32>,
    /// First plant tick after the signal.
    pub first_tick_after_fault: Option<u64>,
    /// First tick that applied the safe command.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub safe_command_tick: Option<u64>,
    /// Ticks from the first after the signal to the safe command, both counted.
    pub reaction_ticks: Option<u64>,
    /// Signal to safe command.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub reaction_ms: Option<f64>,
    /// 2 + the plant's hold ticks.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub reaction_limit_ticks: Option<u64>,
    /// The plant ran every planned tick.
    pub plant_kept_simulating: bool,
    /// SIGCONT or a restart, if the fault has one.
    #[serde(flatten)]
    pub resume: Option<ResumeOutcome>,
    /// Safe-command ticks from the reaction to the resume.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub safe_command_ticks: Option<u64>,
}

/// The controller coming back after a stall or restart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResumeOutcome {
    /// "SIGCONT" or "restart".
    pub resume_signal: String,
    /// A fresh command was applied after it.
    pub resumed: bool,
    /// The tick of that command.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub resume_tick: Option<u64>,
    /// Ticks from the first after the resume to it, both counted.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub resume_ticks: Option<u64>,
    /// Resume to that command.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub resume_ms: Option<f64>,
    /// The pid that sent it.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub resumed_controller_pid: Option<u64>,
    /// Fresh commands from then on.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub fresh_commands_after_resume: Option<u64>,
    /// The new controller (restart only).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub restarted_pid: Option<u32>,
}

/// Outcome of killing the plant: the controller must notice and stop commanding.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantKillOutcome {
    /// SIGKILL.
    pub signal: String,
    /// The last controller declared the plant lost after the signal.
    pub detected_by_controller: bool,
    /// Periods from the signal to the detection (rounded up).
    pub reaction_ticks: Option<u64>,
    /// Of that time, how long the controller saw itself not run (its self-observed stalls):
    /// the host's part of the reaction, not the controller's.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub controller_stalled_ms: Option<f64>,
    /// Signal to detection.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub reaction_ms: Option<f64>,
    /// `--plant-timeout-ticks` + 2.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub reaction_limit_ticks: Option<u64>,
    /// Periods from the last state to the detection.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub periods_since_last_state: Option<f64>,
    /// No command after the detection.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub stopped_commanding: Option<bool>,
    /// 0 or at least 1.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub commands_after_detection: Option<u64>,
    /// The controller's own exit reason.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub controller_exit: Option<FlightExit>,
}

/// Outcome of killing both processes (the run ends; the next start cleans up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KillAllOutcome {
    /// "SIGKILL (plant and controller)".
    pub signal: String,
    /// Nodes of the prefix left behind.
    pub stale_nodes_left: usize,
    /// Those nodes.
    pub stale_nodes: Vec<NodeEntry>,
    /// What happens next.
    pub note: String,
}

/// Outcome of one corrupted state: the controller must reject it and nothing computed from it
/// may fly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorruptStateOutcome {
    /// Tick of the corrupted state, as the plant recorded it.
    pub tick: Option<u64>,
    /// The controller answered COMMAND_INVALID with the right reason.
    pub rejected_by_controller: bool,
    /// The flags of its answer, by name.
    pub health_flags: Vec<String>,
    /// The next tick (the one that applied the answer).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub safe_command_tick: Option<u64>,
    /// Its command source (`SafeInvalid` in time; `Hold` or `SafeMissing` if the answer was late).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub applied: Option<String>,
    /// The answer came in time.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub answer_in_time: Option<bool>,
    /// 1 when the next tick flew nothing computed from the bad state.
    pub reaction_ticks: Option<u64>,
}

/// What a fault did, by kind (the `kind` key names it as on the command line).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum FaultOutcome {
    /// `kill-controller`.
    KillController(ControllerFaultOutcome),
    /// `stall-controller`.
    StallController(ControllerFaultOutcome),
    /// `restart-controller`.
    RestartController(ControllerFaultOutcome),
    /// `kill-plant`.
    KillPlant(PlantKillOutcome),
    /// `kill-all`.
    KillAll(KillAllOutcome),
    /// `nan-state`.
    NanState(CorruptStateOutcome),
    /// `inf-state`.
    InfState(CorruptStateOutcome),
    /// `range-state`.
    RangeState(CorruptStateOutcome),
}

impl FaultOutcome {
    /// The kind's name (`kill-controller`, ...), as in `--fault`.
    pub fn kind_name(&self) -> &'static str {
        match self {
            FaultOutcome::KillController(_) => "kill-controller",
            FaultOutcome::StallController(_) => "stall-controller",
            FaultOutcome::RestartController(_) => "restart-controller",
            FaultOutcome::KillPlant(_) => "kill-plant",
            FaultOutcome::KillAll(_) => "kill-all",
            FaultOutcome::NanState(_) => "nan-state",
            FaultOutcome::InfState(_) => "inf-state",
            FaultOutcome::RangeState(_) => "range-state",
        }
    }

    /// Ticks to the reaction, where the kind has one.
    pub fn reaction_ticks(&self) -> Option<u64> {
        match self {
            FaultOutcome::KillController(c)
            | FaultOutcome::StallController(c)
            | FaultOutcome::RestartController(c) => c.reaction_ticks,
            FaultOutcome::KillPlant(p) => p.reaction_ticks,
            FaultOutcome::KillAll(_) => None,
            FaultOutcome::NanState(c) | FaultOutcome::InfState(c) | FaultOutcome::RangeState(c) => {
                c.reaction_ticks
            }
        }
    }

    /// Ticks to the resumed controller's first fresh command, where there is one.
    pub fn resume_ticks(&self) -> Option<u64> {
        match self {
            FaultOutcome::StallController(c) | FaultOutcome::RestartController(c) => {
                c.resume.as_ref().and_then(|r| r.resume_ticks)
            }
            _ => None,
        }
    }
}

/// One injected fault and whether it was handled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultReport {
    /// What it did.
    #[serde(flatten)]
    pub outcome: FaultOutcome,
    /// When, seconds after the first tick.
    pub at_s: f64,
    /// Detected and handled within its limit.
    pub ok: bool,
}

/// `hil-report.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HilReport {
    /// Tick rate.
    pub rate_hz: f64,
    /// Tick period.
    pub period_us: f64,
    /// Service prefix.
    pub prefix: String,
    /// Rig description.
    pub rig: String,
    /// Planned integration steps.
    pub ticks: u64,
    /// Steps the plant did.
    pub ticks_run: u64,
    /// Missing commands outside injected faults.
    pub deadline_misses: u64,
    /// Them by cause.
    pub deadline_miss_causes: MissCounts,
    /// The first 50 of them.
    pub deadline_miss_details: Vec<MissDetail>,
    /// All ticks without an answer.
    pub missing_commands: MissingCommands,
    /// Answers that arrived after the tick that needed them.
    pub late_commands: u64,
    /// Ticks that held the last valid command.
    pub held_commands: u64,
    /// Ticks that applied the safe command.
    pub safe_commands: SafeCommands,
    /// Commands of another session.
    pub foreign_commands: u64,
    /// Controller processes, in start order.
    pub controllers: Vec<ControllerEntry>,
    /// How the plant ended.
    pub plant_exit: String,
    /// Late plant wake-ups.
    pub plant_overruns: PlantOverruns,
    /// Compute budget per step.
    pub compute_budget_us: f64,
    /// Answers (in time or late) whose compute time exceeded the budget.
    pub compute_over_budget_total: u64,
    /// Controller wall time per step (applied and late answers).
    pub compute_us: Option<Percentiles>,
    /// Controller CPU time per step.
    pub compute_cpu_us: Option<Percentiles>,
    /// Stalls the controllers observed.
    pub controller_stalls: u64,
    /// State publish to answer.
    pub round_trip_us: Option<Percentiles>,
    /// Fraction of round trips observed by the plant's poll (the rest from the send time).
    pub round_trip_exact_fraction: f64,
    /// |period - T|.
    pub period_jitter_us: Option<Percentiles>,
    /// Plant wake-up lateness.
    pub wake_lateness_us: Option<Percentiles>,
    /// State publish to controller receive.
    pub state_delivery_us: Option<Percentiles>,
    /// The last state against the target.
    pub final_error: Option<FinalError>,
    /// Injected faults.
    pub faults: Vec<FaultReport>,
    /// Equality with the in-process run (single-task law, or the demonstration pair).
    pub inprocess: Option<Comparison>,
    /// The two-task law: what its command and gain threads recorded (the first controller's).
    pub gain_task: Option<GainTaskStats>,
    /// The two-task law: final error against the in-process run of the same two-rate law.
    pub two_rate_reference: Option<TwoRateComparison>,
    /// Start-up cleanup.
    pub stale_cleanup: CleanupReport,
    /// Real-time set-up.
    pub realtime: RealtimeSummary,
    /// Every check passed.
    pub pass: bool,
    /// The verdict lines.
    pub verdict: Vec<String>,
}

/// Result of comparing a bridge trajectory with the in-process one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Rows compared: up to and including the first row whose command was not `Fresh` in the
    /// bridge run (after it the two runs legitimately differ), or all rows.
    pub compared_rows: usize,
    /// Rows in the bridge trajectory.
    pub bridge_rows: usize,
    /// Whether every bridge command was `Fresh` (then the whole run must match).
    pub all_fresh: bool,
    /// First compared row where any number differs in its bits.
    pub first_difference_row: Option<usize>,
    /// Largest absolute difference over the compared rows (q, qd and the commands).
    pub max_abs_diff: f64,
    /// No bit differs over the compared rows.
    pub bitwise_equal: bool,
}

/// One node seen in iceoryx2's node list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NodeEntry {
    /// Node name ("" when its details are unreadable).
    pub name: String,
    /// Process id recorded by the node.
    pub pid: i64,
    /// "alive", "dead", "inaccessible" or "undefined".
    pub state: String,
}

/// What the start-up cleanup found and did.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CleanupReport {
    /// Dead nodes found (any owner).
    pub dead_nodes_found: usize,
    /// Of those, nodes of this rehearsal's prefix.
    pub dead_nodes_with_prefix: usize,
    /// Dead nodes whose resources were removed.
    pub removed: usize,
    /// Dead nodes whose removal failed (reason in `errors`).
    pub failed: usize,
    /// Names of the removed nodes of this prefix.
    pub removed_names: Vec<String>,
    /// Failure messages.
    pub errors: Vec<String>,
}

/// The final error of a two-task run beside the in-process run of the same law at two rates:
/// the gain renewed every `gain_period_ticks` from the state `gain_latency_ticks` earlier, both
/// chosen from the bridge's own gain record. The gain's age over the bridge depends on
/// scheduling, so the trajectories cannot be equal bit for bit; the final errors can be close.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwoRateComparison {
    /// P: ticks between gains (rate / gains per second, rounded, >= 1).
    pub gain_period_ticks: u64,
    /// L: age of a gain when first used (mean gain age - (P - 1) / 2, rounded, >= 0).
    pub gain_latency_ticks: u64,
    /// The bridge run's final max |q - target|.
    pub bridge_max_abs_q_error: f64,
    /// The in-process run's.
    pub reference_max_abs_q_error: f64,
    /// |bridge - reference| / reference.
    pub relative_difference: f64,
    /// The limit on it (issue 13: 5 %).
    pub limit: f64,
}

impl HilReport {
    /// Reads `hil-report.json`.
    pub fn read(path: &Path) -> Result<HilReport, RecordError> {
        super::read_json(path)
    }

    /// Writes `hil-report.json`.
    pub fn write(&self, path: &Path) -> Result<(), RecordError> {
        super::write_json(path, self)
    }
}
