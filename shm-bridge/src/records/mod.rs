//! Every file that crosses a process boundary, as ONE typed definition used by its writer and
//! its reader (the iceoryx2 examples' rule for payloads, applied to the files):
//!
//! | file | writer | reader | type |
//! |---|---|---|---|
//! | `plant-stats.json` | `sms-plant` | `sms-hil`'s report | [`PlantStats`] |
//! | `flight-N.json` | `sms-flight` | `sms-hil`'s report, tests | [`FlightStats`] |
//! | `timing.csv` | `sms-plant` | `sms-hil`'s report, tests | [`TimingRow`] |
//! | `hil-report.json` | `sms-hil` | its summary, tests, scripts | [`HilReport`] |
//! | `trajectory.csv` | `sms-plant`, `sms-hil` (in-process runs) | `sms-hil`'s report, tests | [`TrajectoryRow`] |
//!
//! This folder is the ground floor: it imports nothing of the bridge but the message size
//! [`crate::messages::DOF`], and every other room reads and writes through it.

mod error;
mod flight_stats;
mod hil_report;
mod plant_stats;
mod realtime;
mod timing_csv;
mod trajectory_csv;

pub use error::{RecordError, RowProblem};
pub use flight_stats::{
    FlightExit, FlightStats, GainTaskStats, LawTasks, PlantLost, PlantRecovered, RejectedState,
    WaitMode,
};
pub use hil_report::{
    AnswerTiming, CleanupReport, Comparison, ControllerEntry, ControllerFaultOutcome,
    CorruptStateOutcome, FaultOutcome, FaultReport, FinalError, HilReport, KillAllOutcome,
    MissCause, MissCounts, MissDetail, MissReason, MissingCommands, NodeEntry, PlantKillOutcome,
    PlantOverruns, RealtimeSummary, ResumeOutcome, SafeCommands, TwoRateComparison,
};
pub use plant_stats::{
    Corruption, CorruptionRecord, LateCommand, PlantExit, PlantStats, SmallestMargins,
};
pub use realtime::RtReport;
pub use timing_csv::{read_timing_csv, write_timing_csv, TimingRow};
pub use trajectory_csv::{read_trajectory_csv, write_trajectory_csv, CommandSource, TrajectoryRow};

use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::Path;

/// Writes `value` as pretty JSON to `path`.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), RecordError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| RecordError::json(path, e))?;
    std::fs::write(path, text).map_err(|e| RecordError::io(path, e))
}

/// Reads a JSON file written by [`write_json`]; the error names the file and the field.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, RecordError> {
    let text = std::fs::read_to_string(path).map_err(|e| RecordError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| RecordError::json(path, e))
}

/// Reads a JSON file that may legitimately be absent (a killed process writes none); a file that
/// exists but does not parse is an error.
pub fn read_json_if_present<T: DeserializeOwned>(path: &Path) -> Result<Option<T>, RecordError> {
    if path.exists() {
        read_json(path).map(Some)
    } else {
        Ok(None)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use plant_sim::stats::Percentiles;

    /// A scratch directory of this test process.
    pub fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("shm-bridge-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    pub fn rt() -> RtReport {
        RtReport {
            sched_fifo: "ok".into(),
            mlockall: "not requested".into(),
            cpu_affinity: "EPERM".into(),
        }
    }

    pub fn late(seq_echo: u64, compute_ns: u64, compute_cpu_ns: u64) -> LateCommand {
        LateCommand {
            seq_echo,
            observed_tick: seq_echo + 2,
            observed_ns: 5_000_123,
            compute_ns,
            compute_cpu_ns,
            state_pub_ns: 4_000_000,
            rx_ns: 4_000_900,
            tx_ns: 4_900_000,
            controller_pid: 77,
            health: 1 << 6,
        }
    }

    pub fn gain_task_stats() -> GainTaskStats {
        GainTaskStats {
            gain_min_ms: 5.0,
            solves: 10,
            failed_solves: 1,
            gains_published: 9,
            gains_per_s: 180.5,
            gain_solve_us: Percentiles::of(&[5000.0, 5100.0]),
            gain_solver_only_us: Percentiles::of(&[900.0, 1500.0]),
            gain_age_ticks: Percentiles::of(&[5.0, 6.0, 11.0]),
            gain_age_max_ticks: 11,
            fresh_commands: 20,
            held_commands: 2,
            fallback_commands: 1,
            safe_commands: 0,
            max_gain_age_s: 0.1,
            gain_thread_sched: "SCHED_FIFO priority 49".into(),
        }
    }

    pub fn plant_stats() -> PlantStats {
        PlantStats {
            prefix: "t".into(),
            rate_hz: 1000.0,
            period_ns: 1_000_000,
            dt: 1e-3,
            ticks_planned: 5,
            ticks_done: 5,
            t0_ns: 1_000_000,
            session: 0xdead_beef,
            pid: 42,
            safe_command: "zero".into(),
            hold_ticks: 0,
            wake_spin_ns: 75_000,
            answer_window_ns: 250_000,
            realtime: rt(),
            exit_reason: PlantExit::Finished,
            fault: Some("an error, quoted \"like this\"".into()),
            overrun_ticks: 1,
            skipped_periods: 2,
            invalid_commands: 3,
            foreign_commands: 0,
            foreign_pids: vec![9, 10],
            receive_errors: 0,
            late_commands: vec![late(2, 900_000, 700_000)],
            controller_stalls_ns: vec![[1, 2], [3, u64::MAX]],
            corruptions: vec![CorruptionRecord {
                tick: 3,
                kind: Corruption::OutOfRange,
            }],
            smallest_margins: Some(SmallestMargins {
                controllability: 2.5e-9,
                controllability_tick: 4,
                observability: 0.316,
                observability_tick: 0,
            }),
        }
    }

    pub fn flight_stats() -> FlightStats {
        FlightStats {
            pid: 77,
            prefix: "t".into(),
            realtime: rt(),
            wait: WaitMode::Hybrid,
            law_tasks: LawTasks::Two,
            plant_timeout_ticks: 3,
            compute_budget_ns: 500_000,
            exit_reason: FlightExit::PlantLost,
            exit_code: FlightExit::PlantLost.code(),
            start_ns: 1,
            first_command_tx_ns: 2,
            last_command_tx_ns: 3,
            states_received: 6,
            commands_sent: 4,
            law_calls: 3,
            arming_acks: 1,
            over_budget: 1,
            receive_errors: 0,
            skipped_states: 1,
            stall_threshold_ns: 100_000,
            stalls: 1,
            stall_windows_ns: vec![[10, 20]],
            skipped_seqs: vec![1],
            rejected_states: vec![RejectedState {
                seq: 3,
                flags: 5,
                rx_ns: 4,
            }],
            plant_lost: vec![PlantLost {
                detected_ns: 9,
                last_rx_ns: 5,
                last_seq: 4,
            }],
            plant_recovered: vec![PlantRecovered {
                at_ns: 11,
                seq: 5,
                lost_for_ns: 2,
            }],
            compute_us: Percentiles::of(&[0.25, 1.5, 3.0]),
            gain_task: Some(gain_task_stats()),
        }
    }

    /// The writer's value, written by the writer's function and read by the reader's, is the
    /// same value; and the names the README and the report's reader rely on are the file's.
    #[test]
    fn process_statistics_round_trip_through_their_files() {
        let dir = scratch("stats");
        let p = plant_stats();
        write_json(&dir.join("plant-stats.json"), &p).unwrap();
        assert_eq!(
            read_json::<PlantStats>(&dir.join("plant-stats.json")).unwrap(),
            p
        );
        let f = flight_stats();
        write_json(&dir.join("flight-0.json"), &f).unwrap();
        assert_eq!(
            read_json_if_present::<FlightStats>(&dir.join("flight-0.json")).unwrap(),
            Some(f)
        );
        let text = std::fs::read_to_string(dir.join("flight-0.json")).unwrap();
        for key in [
            "\"exit_reason\": \"plant-lost\"",
            "\"wait\": \"hybrid\"",
            "\"skipped_seqs\"",
            "\"stall_windows_ns\"",
        ] {
            assert!(text.contains(key), "{key} not in {text}");
        }
        let text = std::fs::read_to_string(dir.join("plant-stats.json")).unwrap();
        assert!(text.contains("\"kind\": \"range\""), "{text}");
        assert!(text.contains("\"exit_reason\": \"finished\""), "{text}");
        // Absent is not an error; a file cut short is, and names the file.
        assert_eq!(
            read_json_if_present::<FlightStats>(&dir.join("flight-9.json")).unwrap(),
            None
        );
        std::fs::write(dir.join("cut.json"), "{\"pid\": 77, \"pre").unwrap();
        let e = read_json::<FlightStats>(&dir.join("cut.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("cut.json") && e.contains("EOF"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
