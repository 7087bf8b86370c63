//! Fault injection specifications for `sms-hil --fault`.
//!
//! Times are seconds after the plant's first tick.
//!
//! | spec | action |
//! |---|---|
//! | `kill-controller@T` | `kill -9` the controller at T; it stays dead |
//! | `stall-controller@T:D` | SIGSTOP the controller at T, SIGCONT at T + D |
//! | `restart-controller@T:D` | `kill -9` the controller at T, start a new one at T + D |
//! | `kill-plant@T` | `kill -9` the plant at T (the controller must notice and stop) |
//! | `kill-all@T` | `kill -9` both at T and end the run, leaving stale iceoryx2 resources |
//! | `nan-state@T`, `inf-state@T`, `range-state@T` | the plant publishes one corrupted state at T |

use crate::messages::StateMsg;
use crate::records::Corruption;

/// Corrupts the published copy of a state (the plant's own state is untouched).
pub fn corrupt(m: &mut StateMsg, kind: Corruption) {
    match kind {
        Corruption::Nan => m.q[3] = f64::NAN,
        Corruption::Inf => m.qd[7] = f64::INFINITY,
        Corruption::OutOfRange => m.q[0] = 1.0e9,
    }
}

/// What a fault does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// `kill -9` the controller.
    KillController,
    /// SIGSTOP, then SIGCONT after `duration_s`.
    StallController,
    /// `kill -9`, then start a new controller after `duration_s`.
    RestartController,
    /// `kill -9` the plant.
    KillPlant,
    /// `kill -9` both and end the run.
    KillAll,
    /// One corrupted state.
    CorruptState(Corruption),
}

impl FaultKind {
    /// Name used in specs and reports.
    pub fn name(&self) -> &'static str {
        match self {
            FaultKind::KillController => "kill-controller",
            FaultKind::StallController => "stall-controller",
            FaultKind::RestartController => "restart-controller",
            FaultKind::KillPlant => "kill-plant",
            FaultKind::KillAll => "kill-all",
            FaultKind::CorruptState(Corruption::Nan) => "nan-state",
            FaultKind::CorruptState(Corruption::Inf) => "inf-state",
            FaultKind::CorruptState(Corruption::OutOfRange) => "range-state",
        }
    }
}

/// One `--fault` option.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultSpec {
    /// What to do.
    pub kind: FaultKind,
    /// When, in seconds after the first tick.
    pub at_s: f64,
    /// Stall length or restart delay, seconds (0 when not used).
    pub duration_s: f64,
}

/// A `--fault` value that is not `KIND@T` or `KIND@T:D`: the value and what is wrong with it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("--fault `{spec}`: {problem}")]
pub struct FaultSpecError {
    pub spec: String,
    pub problem: FaultSpecProblem,
}

/// What is wrong with a `--fault` value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FaultSpecProblem {
    #[error("expected KIND@SECONDS[:SECONDS]")]
    Shape,
    #[error("{what} `{text}` is not a number")]
    NotANumber { what: &'static str, text: String },
    #[error("{what} must be a finite number >= 0")]
    Negative { what: &'static str },
    #[error("unknown fault kind `{0}`")]
    UnknownKind(String),
    #[error("this fault needs a duration: KIND@T:D")]
    NeedsDuration,
    #[error("this fault takes no duration")]
    TakesNoDuration,
}

impl FaultSpec {
    /// Parses `KIND@T` or `KIND@T:D`.
    pub fn parse(s: &str) -> Result<FaultSpec, FaultSpecError> {
        let err = |problem| FaultSpecError {
            spec: s.to_string(),
            problem,
        };
        let (kind, rest) = s.split_once('@').ok_or(err(FaultSpecProblem::Shape))?;
        let (at, dur) = match rest.split_once(':') {
            Some((a, d)) => (a, Some(d)),
            None => (rest, None),
        };
        let num = |x: &str, what: &'static str| -> Result<f64, FaultSpecError> {
            let v: f64 = x.parse().map_err(|_| {
                err(FaultSpecProblem::NotANumber {
                    what,
                    text: x.to_string(),
                })
            })?;
            if !v.is_finite() || v < 0.0 {
                return Err(err(FaultSpecProblem::Negative { what }));
            }
            Ok(v)
        };
        let at_s = num(at, "time")?;
        let kind = match kind {
            "kill-controller" => FaultKind::KillController,
            "stall-controller" => FaultKind::StallController,
            "restart-controller" => FaultKind::RestartController,
            "kill-plant" => FaultKind::KillPlant,
            "kill-all" => FaultKind::KillAll,
            "nan-state" => FaultKind::CorruptState(Corruption::Nan),
            "inf-state" => FaultKind::CorruptState(Corruption::Inf),
            "range-state" => FaultKind::CorruptState(Corruption::OutOfRange),
            other => return Err(err(FaultSpecProblem::UnknownKind(other.to_string()))),
        };
        let needs_duration = matches!(
            kind,
            FaultKind::StallController | FaultKind::RestartController
        );
        let duration_s = match (needs_duration, dur) {
            (true, Some(d)) => num(d, "duration")?,
            (true, None) => return Err(err(FaultSpecProblem::NeedsDuration)),
            (false, Some(_)) => return Err(err(FaultSpecProblem::TakesNoDuration)),
            (false, None) => 0.0,
        };
        Ok(FaultSpec {
            kind,
            at_s,
            duration_s,
        })
    }
}

/// A fault as it was carried out by `sms-hil`.
#[derive(Debug, Clone)]
pub struct InjectedFault {
    /// The request.
    pub spec: FaultSpec,
    /// When the signal was sent (`CLOCK_MONOTONIC` ns), if it was.
    pub inject_ns: Option<u64>,
    /// SIGCONT or restart time, if any.
    pub resume_ns: Option<u64>,
    /// Controller pid hit by the fault.
    pub old_pid: Option<u32>,
    /// Pid of the restarted controller.
    pub new_pid: Option<u32>,
    /// Plant tick of a corrupted state.
    pub tick: Option<u64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fault_specs_parse_and_reject() {
        let f = FaultSpec::parse("stall-controller@0.5:0.25").unwrap();
        assert_eq!(f.kind, FaultKind::StallController);
        assert_eq!((f.at_s, f.duration_s), (0.5, 0.25));
        assert_eq!(
            FaultSpec::parse("nan-state@1").unwrap().kind,
            FaultKind::CorruptState(Corruption::Nan)
        );
        assert_eq!(
            FaultSpec::parse("stall-controller@0.5")
                .unwrap_err()
                .to_string(),
            "--fault `stall-controller@0.5`: this fault needs a duration: KIND@T:D"
        );
        assert_eq!(
            FaultSpec::parse("kill-plant@x").unwrap_err().problem,
            FaultSpecProblem::NotANumber {
                what: "time",
                text: "x".into()
            }
        );
        assert!(FaultSpec::parse("kill-plant@0.5:1").is_err());
        assert!(FaultSpec::parse("explode@1").is_err());
        assert!(FaultSpec::parse("kill-plant@-1").is_err());
        assert!(FaultSpec::parse("kill-plant").is_err());
    }
}
