//! `flight-N.json`: what one `sms-flight` process recorded, written at its exit.

use super::RtReport;
use plant_sim::stats::Percentiles;
use serde::{Deserialize, Serialize};

/// How the controller waits for the next state.
#[derive(
    clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum WaitMode {
    /// Sleep until shortly before the next expected state, then busy-poll.
    Hybrid,
    /// Busy-poll all the time.
    Spin,
    /// Block on the plant's state-ready event (an iceoryx2 Listener's timed wait, microsecond
    /// resolution) until a state arrives: no polling, so a lower-priority gain thread on the
    /// same CPU runs while the command thread waits.
    Event,
}

/// How the flight law runs on the controller's CPU.
#[derive(
    clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum LawTasks {
    /// The whole law (gain solve and command) inside each tick (the paper-exact per-tick law).
    One,
    /// A command thread answering each state with the newest gain, beside a lower-priority
    /// gain thread solving continuously from the newest state.
    Two,
}

/// What the two tasks of a two-task law recorded (`flight-N.json`, and `hil-report.json`'s
/// `gain_task`). The command's own compute time is the report's `compute_us`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GainTaskStats {
    /// Every gain solve took at least this long (`--gain-min-ms`; 0: as fast as it runs).
    pub gain_min_ms: f64,
    /// Gain solves run by the gain thread (the arming solve not counted).
    pub solves: u64,
    /// Of which failed (nothing published; the command held the last good gain).
    pub failed_solves: u64,
    /// Gains published by the gain thread.
    pub gains_published: u64,
    /// Gains published per second of the gain thread's run.
    pub gains_per_s: f64,
    /// Wall time of one gain solve, the `--gain-min-ms` padding included, microseconds.
    pub gain_solve_us: Option<Percentiles>,
    /// The solver's own part of it (without the padding), microseconds.
    pub gain_solver_only_us: Option<Percentiles>,
    /// Age of the gain held at each command, in ticks (commands since the state it was solved
    /// from).
    pub gain_age_ticks: Option<Percentiles>,
    /// Largest gain age at a command, in ticks.
    pub gain_age_max_ticks: u64,
    /// Commands from the newest gain while the newest solve had succeeded.
    pub fresh_commands: u64,
    /// Commands from a held gain (solves failed since it was published).
    pub held_commands: u64,
    /// Commands from the arming LQR gain (the newest gain was older than the limit).
    pub fallback_commands: u64,
    /// Commands with no gain at all, or a bad state (the command was withheld).
    pub safe_commands: u64,
    /// Gain age beyond which the fallback applies, seconds.
    pub max_gain_age_s: f64,
    /// The gain thread's scheduling, as set up ("SCHED_FIFO priority P", or why not).
    pub gain_thread_sched: String,
}

/// Why the controller ended (its exit code in brackets).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FlightExit {
    /// The plant's final state (0).
    Finished,
    /// SIGTERM / SIGINT (130).
    Terminated,
    /// No state within the start-up timeout (4).
    NoPlant,
    /// Silence after plant loss longer than `--lost-exit-ms` (3).
    PlantLost,
}

impl FlightExit {
    /// The name in `flight-N.json` and the log.
    pub fn name(self) -> &'static str {
        match self {
            FlightExit::Finished => "finished",
            FlightExit::Terminated => "terminated",
            FlightExit::NoPlant => "no-plant",
            FlightExit::PlantLost => "plant-lost",
        }
    }

    /// The process exit code of this ending.
    pub fn code(self) -> i32 {
        match self {
            FlightExit::Finished => 0,
            FlightExit::Terminated => 130,
            FlightExit::NoPlant => 4,
            FlightExit::PlantLost => 3,
        }
    }
}

/// A state the controller refused to run its law on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RejectedState {
    /// Its sequence number.
    pub seq: u64,
    /// Health flags of the answer.
    pub flags: u32,
    /// When it was received.
    pub rx_ns: u64,
}

/// The controller declared the plant lost.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlantLost {
    /// When.
    pub detected_ns: u64,
    /// Receive time of the last state.
    pub last_rx_ns: u64,
    /// Its sequence number.
    pub last_seq: u64,
}

/// States came back after a plant loss.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlantRecovered {
    /// When.
    pub at_ns: u64,
    /// First state after the loss.
    pub seq: u64,
    /// How long the plant was lost.
    pub lost_for_ns: u64,
}

/// `flight-N.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlightStats {
    /// Controller pid.
    pub pid: u64,
    /// Service prefix.
    pub prefix: String,
    /// Real-time set-up achieved.
    pub realtime: RtReport,
    /// How it waited for states.
    pub wait: WaitMode,
    /// How the law ran.
    pub law_tasks: LawTasks,
    /// Periods of silence that declare the plant lost.
    pub plant_timeout_ticks: u32,
    /// Compute budget per step.
    pub compute_budget_ns: u64,
    /// Why it ended.
    pub exit_reason: FlightExit,
    /// Its exit code.
    pub exit_code: i32,
    /// Process start.
    pub start_ns: u64,
    /// First command sent (0: none).
    pub first_command_tx_ns: u64,
    /// Last command sent (0: none).
    pub last_command_tx_ns: u64,
    /// States taken out of iceoryx2.
    pub states_received: u64,
    /// Commands sent (arming acknowledgements not counted).
    pub commands_sent: u64,
    /// Law steps run (rejected states not counted).
    pub law_calls: u64,
    /// Arming acknowledgements sent.
    pub arming_acks: u64,
    /// Steps over the compute budget.
    pub over_budget: u64,
    /// iceoryx2 receive errors.
    pub receive_errors: u64,
    /// States skipped because a newer one was waiting.
    pub skipped_states: u64,
    /// A loop iteration this much later than planned is a stall.
    pub stall_threshold_ns: u64,
    /// Stalls observed.
    pub stalls: u64,
    /// Their windows `[start, end]` ns (the first 20,000).
    pub stall_windows_ns: Vec<[u64; 2]>,
    /// Sequence numbers of the skipped states (the first 4,096).
    pub skipped_seqs: Vec<u64>,
    /// States rejected by the state guard.
    pub rejected_states: Vec<RejectedState>,
    /// Plant losses.
    pub plant_lost: Vec<PlantLost>,
    /// Plant recoveries.
    pub plant_recovered: Vec<PlantRecovered>,
    /// Wall time of the law steps, microseconds (exact nearest rank, `plant_sim::stats`; `None`
    /// for no step).
    pub compute_us: Option<Percentiles>,
    /// The two tasks' record (`None` for a single-task law).
    pub gain_task: Option<GainTaskStats>,
}
