//! `plant-stats.json`: what `sms-plant` recorded besides its per-tick rows.

use super::RtReport;
use serde::{Deserialize, Serialize};

/// Ways to corrupt one published state (fault injection; the plant's own state is untouched).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Corruption {
    /// A NaN in a position.
    Nan,
    /// An infinity in a velocity.
    Inf,
    /// A position far outside the controller's accepted range.
    #[serde(rename = "range")]
    OutOfRange,
}

impl Corruption {
    /// Name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Corruption::Nan => "nan",
            Corruption::Inf => "inf",
            Corruption::OutOfRange => "range",
        }
    }
}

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
    /// The smallest controllability and observability margins the applied commands carried
    /// (`None`: none carried margins; absent in files written before them).
    #[serde(default)]
    pub smallest_margins: Option<SmallestMargins>,
}

/// The smallest margins of the controller's health over a run (the paper's section 4.1,
/// `controller::control::health::Margins`, read from each command by `Health::margins`), each
/// with the tick of the state it answered.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SmallestMargins {
    pub controllability: f64,
    pub controllability_tick: u64,
    pub observability: f64,
    pub observability_tick: u64,
}

impl SmallestMargins {
    /// `current` with the margins `m` of the command answering tick `tick` taken in.
    pub fn note(
        current: Option<SmallestMargins>,
        m: controller::control::health::Margins,
        tick: u64,
    ) -> SmallestMargins {
        let mut s = current.unwrap_or(SmallestMargins {
            controllability: f64::INFINITY,
            controllability_tick: tick,
            observability: f64::INFINITY,
            observability_tick: tick,
        });
        if m.controllability < s.controllability {
            (s.controllability, s.controllability_tick) = (m.controllability, tick);
        }
        if m.observability < s.observability {
            (s.observability, s.observability_tick) = (m.observability, tick);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::SmallestMargins;
    use controller::control::health::Margins;

    /// The smallest of each margin is kept with its own tick.
    #[test]
    fn smallest_margins_keep_each_minimum_and_its_tick() {
        let m = |c, o| Margins {
            controllability: c,
            observability: o,
        };
        let mut s = None;
        for (tick, (c, o)) in [(1e-6, 0.4), (2e-7, 0.5), (5e-7, 0.3), (3e-7, 0.35)]
            .into_iter()
            .enumerate()
        {
            s = Some(SmallestMargins::note(s, m(c, o), tick as u64));
        }
        let s = s.unwrap();
        assert_eq!((s.controllability, s.controllability_tick), (2e-7, 1));
        assert_eq!((s.observability, s.observability_tick), (0.3, 2));
    }
}
