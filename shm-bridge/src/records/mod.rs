//! Every file that crosses a process boundary, as ONE typed definition used by its writer and
//! its reader (the iceoryx2 examples' rule for payloads, applied to the files):
//!
//! | file | writer | reader | type |
//! |---|---|---|---|
//! | `plant-stats.json` | `sms-plant` | `sms-hil`'s report | [`PlantStats`] |
//! | `flight-N.json` | `sms-flight` | `sms-hil`'s report, tests | [`FlightStats`] |
//! | `timing.csv` | `sms-plant` | `sms-hil`'s report, tests | [`TimingRow`] |
//! | `hil-report.json` | `sms-hil` | its summary, tests, scripts | [`HilReport`] |
//!
//! `trajectory.csv` is [`crate::sim::TrajectoryRow`] (shared with the in-process reference run).

mod flight_stats;
mod hil_report;
mod plant_stats;
mod timing_csv;

pub use flight_stats::{FlightExit, FlightStats, PlantLost, PlantRecovered, RejectedState};
pub use hil_report::{
    AnswerTiming, ControllerEntry, ControllerFaultOutcome, CorruptStateOutcome, FaultOutcome,
    FaultReport, FinalError, HilReport, KillAllOutcome, MissCause, MissCounts, MissDetail,
    MissReason, MissingCommands, PlantKillOutcome, PlantOverruns, RealtimeSummary, ResumeOutcome,
    SafeCommands,
};
pub use plant_stats::{CorruptionRecord, LateCommand, PlantExit, PlantStats};
pub use timing_csv::{read_timing_csv, write_timing_csv, TimingRow};

use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::Path;

/// Writes `value` as pretty JSON to `path`.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), String> {
    let text =
        serde_json::to_string_pretty(value).map_err(|e| format!("{}: {e}", path.display()))?;
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Reads a JSON file written by [`write_json`]; the error names the file and the field.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Reads a JSON file that may legitimately be absent (a killed process writes none); a file that
/// exists but does not parse is an error.
pub fn read_json_if_present<T: DeserializeOwned>(path: &Path) -> Result<Option<T>, String> {
    if path.exists() {
        read_json(path).map(Some)
    } else {
        Ok(None)
    }
}
