//! What the controller records about itself, in memory allocated before the first state, and
//! its `flight-N.json` at exit.

use crate::records::{
    FlightExit, FlightStats, GainTaskStats, LawTasks, PlantLost, PlantRecovered, RejectedState,
    RtReport,
};
use plant_sim::stats::Percentiles;

/// A loop iteration that starts this much later than planned is recorded as a stall.
pub(super) const STALL_THRESHOLD_NS: u64 = 100_000;
/// Stall windows kept.
const STALL_LIMIT: usize = 20_000;
/// Skipped sequence numbers kept.
const SKIPPED_LIMIT: usize = 4096;
/// Rejected states kept.
const REJECTED_LIMIT: usize = 10_000;
/// Compute-time samples kept (one per law step: 17 minutes at 1 kHz; 8 MB).
const COMPUTE_LIMIT: usize = 1 << 20;

pub(super) struct Recorder {
    pub start_ns: u64,
    pub states_received: u64,
    pub commands_sent: u64,
    pub law_calls: u64,
    pub arming_acks: u64,
    pub over_budget: u64,
    pub receive_errors: u64,
    pub first_command_tx_ns: u64,
    pub last_command_tx_ns: u64,
    pub skipped_count: u64,
    pub skipped: Vec<u64>,
    pub rejected: Vec<RejectedState>,
    pub lost: Vec<PlantLost>,
    pub recovered: Vec<PlantRecovered>,
    pub stall_count: u64,
    pub stalls: Vec<[u64; 2]>,
    /// The most recent stall, echoed in every command.
    pub last_stall: [u64; 2],
    /// Wall time of each law step (ns).
    pub compute_ns: Vec<u64>,
}

impl Recorder {
    pub fn new(start_ns: u64) -> Recorder {
        Recorder {
            start_ns,
            states_received: 0,
            commands_sent: 0,
            law_calls: 0,
            arming_acks: 0,
            over_budget: 0,
            receive_errors: 0,
            first_command_tx_ns: 0,
            last_command_tx_ns: 0,
            skipped_count: 0,
            skipped: Vec::with_capacity(SKIPPED_LIMIT),
            rejected: Vec::with_capacity(64),
            lost: Vec::new(),
            recovered: Vec::new(),
            stall_count: 0,
            stalls: Vec::with_capacity(STALL_LIMIT),
            last_stall: [0; 2],
            compute_ns: Vec::with_capacity(COMPUTE_LIMIT),
        }
    }

    /// The loop ran at `end` instead of `start`.
    pub fn stall(&mut self, start: u64, end: u64) {
        self.last_stall = [start, end];
        self.stall_count += 1;
        if self.stalls.len() < STALL_LIMIT {
            self.stalls.push(self.last_stall);
        }
    }

    /// State `seq` was skipped because a newer one was waiting.
    pub fn skipped(&mut self, seq: u64) {
        self.skipped_count += 1;
        if self.skipped.len() < SKIPPED_LIMIT {
            self.skipped.push(seq);
        }
    }

    pub fn rejected(&mut self, r: RejectedState) {
        if self.rejected.len() < REJECTED_LIMIT {
            self.rejected.push(r);
        }
    }

    pub fn compute(&mut self, ns: u64) {
        if self.compute_ns.len() < COMPUTE_LIMIT {
            self.compute_ns.push(ns);
        }
    }

    pub fn sent(&mut self, tx_ns: u64) {
        if self.first_command_tx_ns == 0 {
            self.first_command_tx_ns = tx_ns;
        }
        self.last_command_tx_ns = tx_ns;
        self.commands_sent += 1;
    }

    /// The run's `flight-N.json`.
    #[allow(clippy::too_many_arguments)]
    pub fn stats(
        &self,
        pid: u64,
        prefix: &str,
        rt: RtReport,
        wait: super::WaitMode,
        plant_timeout_ticks: u32,
        compute_budget_ns: u64,
        exit: FlightExit,
        gain_task: Option<GainTaskStats>,
    ) -> FlightStats {
        let compute_us: Vec<f64> = self.compute_ns.iter().map(|&c| c as f64 * 1e-3).collect();
        FlightStats {
            pid,
            prefix: prefix.to_string(),
            realtime: rt,
            wait,
            law_tasks: if gain_task.is_some() {
                LawTasks::Two
            } else {
                LawTasks::One
            },
            plant_timeout_ticks,
            compute_budget_ns,
            exit_reason: exit,
            exit_code: exit.code(),
            start_ns: self.start_ns,
            first_command_tx_ns: self.first_command_tx_ns,
            last_command_tx_ns: self.last_command_tx_ns,
            states_received: self.states_received,
            commands_sent: self.commands_sent,
            law_calls: self.law_calls,
            arming_acks: self.arming_acks,
            over_budget: self.over_budget,
            receive_errors: self.receive_errors,
            skipped_states: self.skipped_count,
            stall_threshold_ns: STALL_THRESHOLD_NS,
            stalls: self.stall_count,
            stall_windows_ns: self.stalls.clone(),
            skipped_seqs: self.skipped.clone(),
            rejected_states: self.rejected.clone(),
            plant_lost: self.lost.clone(),
            plant_recovered: self.recovered.clone(),
            compute_us: Percentiles::of(&compute_us),
            gain_task,
        }
    }
}
