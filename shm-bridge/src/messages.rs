//! The fixed-layout messages exchanged between `sms-plant` and `sms-flight`, and the names of the
//! two iceoryx2 services that carry them.
//!
//! Both payloads are `#[repr(C)]`, `Copy`, contain only plain numbers and derive iceoryx2's
//! `ZeroCopySend`, as in iceoryx2's own `transmission_data.rs` example. Their iceoryx2 type names
//! carry a layout version: a process built with another layout cannot open the service (iceoryx2
//! refuses the type), instead of misreading the bytes.
//!
//! Time stamps (`*_ns`) are `CLOCK_MONOTONIC` nanoseconds. Both processes run on the same host,
//! so the two clocks are the same clock and differences across the processes are meaningful.

use controller::control::health::Margins;
use iceoryx2::prelude::*;

/// Number of generalized coordinates carried by the messages (the 20-DoF robot).
pub const DOF: usize = 20;

/// Plant status bits (`StateMsg::status`).
pub mod status {
    /// Hand-shake before the clock starts: the controller answers with [`super::health::ARMING_ACK`]
    /// and does not run its law on it.
    pub const ARMING: u32 = 1 << 0;
    /// Normal tick of a running rehearsal.
    pub const RUNNING: u32 = 1 << 1;
    /// Last state of the run: the controller answers nothing and exits.
    pub const FINISHED: u32 = 1 << 2;
    /// The step that produced this state used the plant's safe command (no valid command in time).
    pub const SAFE_COMMAND_ACTIVE: u32 = 1 << 3;
    /// The step that produced this state used a held (previous) command.
    pub const HOLDING_COMMAND: u32 = 1 << 4;
    /// The plant model failed (integrator error, non-finite state); the run stops.
    pub const PLANT_FAULT: u32 = 1 << 5;
}

/// Controller health bits (`Health::flags`). Bits 16..32 are free for the law's own flags.
pub mod health {
    /// `u` must not be applied (the plant applies its safe command instead). Set with a reason bit.
    pub const COMMAND_INVALID: u32 = 1 << 0;
    /// The state had a NaN or an infinity: no command computed from it.
    pub const STATE_NONFINITE: u32 = 1 << 1;
    /// The state was outside the configured range: no command computed from it.
    pub const STATE_OUT_OF_RANGE: u32 = 1 << 2;
    /// The law reported an error.
    pub const LAW_ERROR: u32 = 1 << 3;
    /// The law produced a non-finite generalized force; it was withheld.
    pub const COMMAND_NONFINITE: u32 = 1 << 4;
    /// The law used a fallback path (its own notion; informational).
    pub const LAW_FALLBACK: u32 = 1 << 5;
    /// The compute time of this command exceeded the configured budget.
    pub const COMPUTE_OVER_BUDGET: u32 = 1 << 6;
    /// Older states were waiting when this one was taken; they were skipped unanswered.
    pub const SKIPPED_STALE_STATES: u32 = 1 << 7;
    /// Answer to an [`super::status::ARMING`] state (no law call).
    pub const ARMING_ACK: u32 = 1 << 8;
    /// `Health::controllability_margin` and `observability_margin` hold this step's margins
    /// (read them with `Health::margins`).
    pub const MARGINS: u32 = 1 << 9;
    /// `Health::lyapunov_residual` holds this step's finite-time Lyapunov residual (read it
    /// with `Health::lyapunov_residual`).
    pub const LYAPUNOV_RESIDUAL: u32 = 1 << 10;
    /// `Health::gain_age_ticks` holds the age of the gain this command used (read it with
    /// `Health::gain_age_ticks`).
    pub const GAIN_AGE: u32 = 1 << 11;
    /// First bit the law may use for its own flags.
    pub const LAW_SPECIFIC_SHIFT: u32 = 16;
}

/// The state the plant publishes every tick.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sms_bridge::StateMsg/v1")]
#[repr(C)]
pub struct StateMsg {
    /// Tick number; the state after `seq` integration steps.
    pub seq: u64,
    /// Identifies one plant run; the controller echoes it so foreign commands are rejected.
    pub session: u64,
    /// Simulated time, `seq as f64 * dt`.
    pub t: f64,
    /// Generalized positions.
    pub q: [f64; DOF],
    /// Generalized velocities.
    pub qd: [f64; DOF],
    /// [`status`] bits.
    pub status: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// Tick period in nanoseconds.
    pub period_ns: u64,
    /// Scheduled (absolute) wake-up time of this tick.
    pub tick_ns: u64,
    /// Time the plant handed this state to iceoryx2.
    pub pub_ns: u64,
}

/// The controller's health summary, returned by every law step.
///
/// v3 (was v2): the spare `aux`, which held the Lyapunov residual for the single-task law and
/// the gain's age in ticks for the two-task law, is two named fields, each valid with its bit.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sms_bridge::Health/v3")]
#[repr(C)]
pub struct Health {
    /// [`health`] bits; zero is nominal.
    pub flags: u32,
    /// Iterations of the law's iterative solver (0 if none).
    pub iterations: u32,
    /// The law's solver residual (0 if none).
    pub residual: f64,
    /// Time to go of a finite-horizon law, seconds (NaN when not meaningful).
    pub time_to_go: f64,
    /// The finite-time solve's Lyapunov residual, valid with the
    /// [`health::LYAPUNOV_RESIDUAL`] bit (the single-task law solves in every step).
    pub lyapunov_residual: f64,
    /// Ticks from the state the command's gain was solved from to this command, valid with the
    /// [`health::GAIN_AGE`] bit (the two-task law; the single-task law's gain is always 0 old).
    pub gain_age_ticks: u64,
    /// The law's controllability margin (the paper's section 4.1,
    /// `controller::control::health::Margins`), valid with the [`health::MARGINS`] bit.
    pub controllability_margin: f64,
    /// The law's observability margin, valid with the [`health::MARGINS`] bit.
    pub observability_margin: f64,
}

impl Health {
    /// Nominal health with no figures.
    pub const NOMINAL: Health = Health {
        flags: 0,
        iterations: 0,
        residual: 0.0,
        time_to_go: f64::NAN,
        lyapunov_residual: 0.0,
        gain_age_ticks: 0,
        controllability_margin: 0.0,
        observability_margin: 0.0,
    };

    /// This health with the law's margins (`None`: none computed this step; the bit cleared).
    pub fn with_margins(mut self, m: Option<Margins>) -> Health {
        match m {
            Some(m) => {
                self.flags |= health::MARGINS;
                self.controllability_margin = m.controllability;
                self.observability_margin = m.observability;
            }
            None => {
                self.flags &= !health::MARGINS;
                (self.controllability_margin, self.observability_margin) = (0.0, 0.0);
            }
        }
        self
    }

    /// The margins this health carries (`None` without the [`health::MARGINS`] bit).
    pub fn margins(&self) -> Option<Margins> {
        (self.flags & health::MARGINS != 0).then_some(Margins {
            controllability: self.controllability_margin,
            observability: self.observability_margin,
        })
    }

    /// This health with the law's Lyapunov residual (`None`: none this step; the bit cleared).
    pub fn with_lyapunov_residual(mut self, r: Option<f64>) -> Health {
        self.lyapunov_residual = r.unwrap_or(0.0);
        self.flags = with_bit(self.flags, health::LYAPUNOV_RESIDUAL, r.is_some());
        self
    }

    /// The Lyapunov residual this health carries (`None` without its bit).
    pub fn lyapunov_residual(&self) -> Option<f64> {
        (self.flags & health::LYAPUNOV_RESIDUAL != 0).then_some(self.lyapunov_residual)
    }

    /// This health with the age of the command's gain (`None`: no gain; the bit cleared).
    pub fn with_gain_age_ticks(mut self, ticks: Option<u64>) -> Health {
        self.gain_age_ticks = ticks.unwrap_or(0);
        self.flags = with_bit(self.flags, health::GAIN_AGE, ticks.is_some());
        self
    }

    /// The age of the command's gain in ticks (`None` without its bit).
    pub fn gain_age_ticks(&self) -> Option<u64> {
        (self.flags & health::GAIN_AGE != 0).then_some(self.gain_age_ticks)
    }

    /// A health word that withholds the command for `reason` (one of the [`health`] bits).
    pub fn invalid(reason: u32) -> Health {
        Health {
            flags: health::COMMAND_INVALID | reason,
            ..Health::NOMINAL
        }
    }

    /// Whether the command carrying this health may be applied.
    pub fn command_valid(&self) -> bool {
        self.flags & health::COMMAND_INVALID == 0
    }
}

/// `flags` with `bit` set or cleared.
fn with_bit(flags: u32, bit: u32, set: bool) -> u32 {
    if set {
        flags | bit
    } else {
        flags & !bit
    }
}

/// The controller's answer to one state (v3: its [`Health`] is v3).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("sms_bridge::CommandMsg/v3")]
#[repr(C)]
pub struct CommandMsg {
    /// `StateMsg::seq` of the state this command answers.
    pub seq_echo: u64,
    /// `StateMsg::session` of the state this command answers.
    pub session_echo: u64,
    /// Generalized forces to hold over the next step.
    pub u: [f64; DOF],
    /// Health of the step that produced `u`.
    pub health: Health,
    /// Wall-clock time spent in the law (validation included), nanoseconds.
    pub compute_ns: u64,
    /// CPU time the controller thread spent in the same span (`CLOCK_THREAD_CPUTIME_ID`): a
    /// compute time well above it means the controller was preempted, not slow.
    pub compute_cpu_ns: u64,
    /// `StateMsg::pub_ns` of the answered state (round trip without trusting the plant's memory).
    pub state_pub_ns: u64,
    /// Time the controller took the state out of iceoryx2.
    pub rx_ns: u64,
    /// Time the controller handed this command to iceoryx2.
    pub tx_ns: u64,
    /// Process id of the controller (tells a restarted controller from the first one).
    pub controller_pid: u64,
    /// Start of the controller's most recent self-observed stall (its loop ran more than
    /// 100 us later than planned), 0 if none: lets the plant attribute a missed deadline to the
    /// operating system even if the controller is killed before it can write its statistics.
    pub stall_start_ns: u64,
    /// End of that stall.
    pub stall_end_ns: u64,
}

/// Name of the state service for a rehearsal prefix.
pub fn state_service_name(prefix: &str) -> String {
    format!("{prefix}/sms-bridge/state")
}

/// Name of the command service for a rehearsal prefix.
pub fn command_service_name(prefix: &str) -> String {
    format!("{prefix}/sms-bridge/command")
}

/// Name of the event service by which the plant tells the controller that a state was
/// published (the controller's command thread blocks on it instead of polling).
pub fn state_ready_event_name(prefix: &str) -> String {
    format!("{prefix}/sms-bridge/state-ready")
}

/// Node name of the plant process for a rehearsal prefix.
pub fn plant_node_name(prefix: &str) -> String {
    format!("{prefix}/sms-plant")
}

/// Node name of the flight process for a rehearsal prefix.
pub fn flight_node_name(prefix: &str) -> String {
    format!("{prefix}/sms-flight")
}

/// Whether every element is finite.
pub fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_are_plain_and_stable() {
        // 8 (seq) + 8 + 8 + 160 + 160 + 4 + 4 + 8 + 8 + 8
        assert_eq!(core::mem::size_of::<StateMsg>(), 376);
        // 4 + 4 + 8 * 6
        assert_eq!(core::mem::size_of::<Health>(), 56);
        // 8 + 8 + 160 + 56 + 8 * 8
        assert_eq!(core::mem::size_of::<CommandMsg>(), 296);
        assert_eq!(core::mem::align_of::<StateMsg>(), 8);
    }

    #[test]
    fn invalid_health_withholds_command() {
        let h = Health::invalid(health::STATE_NONFINITE);
        assert!(!h.command_valid());
        assert!(Health::NOMINAL.command_valid());
    }

    /// The margins a law writes are the margins the plant reads, and none is none (the bit,
    /// not a placeholder value, says which); the other flags are kept.
    #[test]
    fn margins_round_trip_through_the_health_word() {
        let m = Margins {
            controllability: 3.5e-9,
            observability: 0.5,
        };
        let h = Health::invalid(health::LAW_ERROR).with_margins(Some(m));
        assert_eq!(h.margins(), Some(m));
        assert!(!h.command_valid());
        assert_eq!(Health::NOMINAL.margins(), None);
        let cleared = h.with_margins(None);
        assert_eq!(cleared.margins(), None);
        assert_eq!(cleared.flags, health::COMMAND_INVALID | health::LAW_ERROR);
    }

    /// The Lyapunov residual and the gain age are two figures with a bit each: either can be
    /// present without the other, a zero is a value (not "none"), and clearing one keeps the
    /// other and the remaining flags.
    #[test]
    fn residual_and_gain_age_are_separate_named_figures() {
        let h = Health::NOMINAL
            .with_lyapunov_residual(Some(2.5e-13))
            .with_gain_age_ticks(Some(0));
        assert_eq!(h.lyapunov_residual(), Some(2.5e-13));
        assert_eq!(h.gain_age_ticks(), Some(0));
        assert_eq!(Health::NOMINAL.gain_age_ticks(), None);
        assert_eq!(Health::NOMINAL.lyapunov_residual(), None);
        let aged = Health::invalid(health::LAW_ERROR)
            .with_gain_age_ticks(Some(42))
            .with_lyapunov_residual(None);
        assert_eq!(aged.gain_age_ticks(), Some(42));
        assert_eq!(aged.lyapunov_residual(), None);
        assert_eq!(
            aged.flags,
            health::COMMAND_INVALID | health::LAW_ERROR | health::GAIN_AGE
        );
        let cleared = aged.with_gain_age_ticks(None);
        assert_eq!(cleared.gain_age_ticks(), None);
        assert_eq!(cleared.flags, health::COMMAND_INVALID | health::LAW_ERROR);
    }

    /// Each mode has its own bit, none of the bridge's own flags, and the safe mode withholds.
    #[test]
    fn each_mode_has_one_bit_and_the_safe_mode_withholds() {
        use controller::control::health::Mode;
        let modes = [
            Mode::FiniteTime,
            Mode::StationKeeping,
            Mode::InfiniteHorizon,
            Mode::Lqr,
        ];
        let mut seen = 0;
        for m in modes {
            let b = robot_bits::of_mode(m);
            assert_eq!(b.count_ones(), 1, "{m:?}");
            assert!(b >= 1 << health::LAW_SPECIFIC_SHIFT, "{m:?}");
            assert_eq!(seen & b, 0, "{m:?} shares a bit");
            seen |= b;
        }
        assert_eq!(robot_bits::of_mode(Mode::Safe), health::LAW_ERROR);
    }
}

/// Law-specific health bits of the scenario's regulator (above `health::LAW_SPECIFIC_SHIFT`):
/// its mode, Riccati path and, with two tasks, the gain's state.
pub mod robot_bits {
    use crate::messages::health::{LAW_ERROR, LAW_SPECIFIC_SHIFT};
    use controller::control::health::Mode;
    pub const MODE_FINITE_TIME: u32 = 1 << LAW_SPECIFIC_SHIFT;
    pub const MODE_STATION_KEEPING: u32 = 1 << (LAW_SPECIFIC_SHIFT + 1);
    pub const MODE_INFINITE_HORIZON: u32 = 1 << (LAW_SPECIFIC_SHIFT + 2);
    pub const MODE_LQR: u32 = 1 << (LAW_SPECIFIC_SHIFT + 3);
    pub const CARE_COLD: u32 = 1 << (LAW_SPECIFIC_SHIFT + 4);
    /// Two tasks: the command held the newest gain while solves failed.
    pub const GAIN_HELD: u32 = 1 << (LAW_SPECIFIC_SHIFT + 5);
    /// Two tasks: the newest gain was too old; the command used the arming LQR gain.
    pub const GAIN_FALLBACK: u32 = 1 << (LAW_SPECIFIC_SHIFT + 6);

    /// The health bits of the regulator's mode: its mode bit; the safe mode is `LAW_ERROR`
    /// (the command is withheld and the plant applies its safe command).
    pub fn of_mode(mode: Mode) -> u32 {
        match mode {
            Mode::FiniteTime => MODE_FINITE_TIME,
            Mode::StationKeeping => MODE_STATION_KEEPING,
            Mode::InfiniteHorizon => MODE_INFINITE_HORIZON,
            Mode::Lqr => MODE_LQR,
            Mode::Safe => LAW_ERROR,
        }
    }
}
