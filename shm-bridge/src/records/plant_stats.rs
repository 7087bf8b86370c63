//! `plant-stats.json`: what `sms-plant` recorded besides its per-tick rows.

use crate::faults::Corruption;
use crate::timing::RtReport;
use serde::{Deserialize, Serialize};

/// Why the plant's tick loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlantExit {
    /// It ran every planned tick.
    Finished,
    /// SIGTERM / SIGINT.
    Terminated,
    /// The plant model failed (see [`PlantStats::fault`]).
    PlantFault,
}

/// An answer that came after its deadline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LateCommand {
    /// The state it answers.
    pub seq_echo: u64,
    /// Tick at which the plant saw it.
    pub observed_tick: u64,
    /// When the plant saw it.
    pub observed_ns: u64,
    /// Controller wall time of the step.
    pub compute_ns: u64,
    /// Controller thread CPU time of the step.
    pub compute_cpu_ns: u64,
    /// Publish time of the answered state.
    pub state_pub_ns: u64,
    /// Controller receive time of that state.
    pub rx_ns: u64,
    /// Controller send time of the answer.
    pub tx_ns: u64,
    /// Controller pid.
    pub controller_pid: u64,
    /// Health flags of the answer.
    pub health: u32,
}

/// One corrupted state the plant published.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CorruptionRecord {
    /// Tick of the corrupted state.
    pub tick: u64,
    /// How it was corrupted.
    pub kind: Corruption,
}

/// `plant-stats.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantStats {
    /// Service prefix.
    pub prefix: String,
    /// Tick rate.
    pub rate_hz: f64,
    /// Tick period.
    pub period_ns: u64,
    /// Integration step.
    pub dt: f64,
    /// Planned integration steps.
    pub ticks_planned: u64,
    /// Integration steps done.
    pub ticks_done: u64,
    /// Time of tick 0.
    pub t0_ns: u64,
    /// Session number echoed by the commands.
    pub session: u64,
    /// Plant pid.
    pub pid: u32,
    /// The safe command, as on the command line.
    pub safe_command: String,
    /// Missing commands held before the safe command.
    pub hold_ticks: u32,
    /// Spin tail of the clock's wake-up (0: plain absolute sleep).
    pub wake_spin_ns: u64,
    /// Poll window after each publish.
    pub answer_window_ns: u64,
    /// Real-time set-up achieved.
    pub realtime: RtReport,
    /// Why the loop ended.
    pub exit_reason: PlantExit,
    /// The plant model's error, if it failed.
    pub fault: Option<String>,
    /// Wake-ups more than a period late.
    pub overrun_ticks: u64,
    /// Grid points skipped by those wake-ups.
    pub skipped_periods: u64,
    /// Answers that withheld their command.
    pub invalid_commands: u64,
    /// Commands of another session (or answering a state not yet published).
    pub foreign_commands: u64,
    /// Pids of foreign commands (first 16).
    pub foreign_pids: Vec<u64>,
    /// iceoryx2 receive errors.
    pub receive_errors: u64,
    /// Answers that missed their tick.
    pub late_commands: Vec<LateCommand>,
    /// Stalls the controller reported in its commands, `[start, end]` ns.
    pub controller_stalls_ns: Vec<[u64; 2]>,
    /// Corrupted states published (fault injection).
    pub corruptions: Vec<CorruptionRecord>,
}
