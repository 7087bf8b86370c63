//! What a process's real-time set-up achieved (in `plant-stats.json`, `flight-N.json` and
//! `hil-report.json`).

use serde::{Deserialize, Serialize};

/// What the real-time set-up achieved; each entry is "ok", "not requested" or the error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RtReport {
    /// Scheduling policy result.
    pub sched_fifo: String,
    /// mlockall result.
    pub mlockall: String,
    /// CPU affinity result.
    pub cpu_affinity: String,
}

impl RtReport {
    /// A one-line summary for stderr.
    pub fn summary(&self) -> String {
        format!(
            "SCHED_FIFO: {}; mlockall: {}; CPU pinning: {}",
            self.sched_fifo, self.mlockall, self.cpu_affinity
        )
    }
}
