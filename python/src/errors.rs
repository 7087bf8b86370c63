//! The module's exceptions and the messages of the controller's typed errors: each message
//! names the field (as the Python keyword spells it), the entry and the rejected value.
//!
//! `SmsError` is the base of all of them; `ShapeError`, `ConfigError`, `ScenarioError` and
//! `ModelError` are also `ValueError`s (a wrong argument), `BusyError` a `RuntimeError`.

use controller::control::arming::ArmError;
use controller::control::command::CommandOptionsError;
use controller::control::compensation::{CompensationError, MAX_LATENCY_WINDOW, MAX_LEAD_S};
use controller::regulator::{ConfigError as RustConfigError, StepError};
use pyo3::import_exception;
use pyo3::prelude::*;

// Defined in Python (sms_sdre/errors.py), where an exception can have two bases: the argument
// errors are `ValueError`s too, `BusyError` a `RuntimeError`.
import_exception!(sms_sdre.errors, ShapeError);
import_exception!(sms_sdre.errors, ConfigError);
import_exception!(sms_sdre.errors, ScenarioError);
import_exception!(sms_sdre.errors, ModelError);
import_exception!(sms_sdre.errors, StepFailed);
import_exception!(sms_sdre.errors, BusyError);

/// The message of a configuration error, in the constructor's keyword names.
pub fn config_message(e: &RustConfigError) -> String {
    match *e {
        RustConfigError::Weight {
            field,
            index,
            value,
        } => {
            let need = if field == "R" {
                "finite and > 0"
            } else {
                "finite and >= 0"
            };
            format!(
                "{}[{index}] = {value}: must be {need}",
                field.to_lowercase()
            )
        }
        RustConfigError::FinalTime { value } => {
            format!("tf = {value}: must be finite and > 0")
        }
        RustConfigError::Target { index, value } => {
            format!("q_ref[{index}] = {value}: must be finite")
        }
        RustConfigError::Command(CommandOptionsError::MaxGainAge { value }) => {
            format!("max_gain_age_s = {value}: must be finite and > 0")
        }
        RustConfigError::Model(m) => format!("model: {m:?}"),
        RustConfigError::Solver(s) => format!("solver set-up: {s}"),
    }
}

pub fn config_error(e: &RustConfigError) -> PyErr {
    ConfigError::new_err(config_message(e))
}

/// A refused compensation (`TwoTask.set_compensation`), naming the keyword and its value.
pub fn compensation_error(e: &CompensationError) -> PyErr {
    ConfigError::new_err(match e {
        CompensationError::Percentile { value } => {
            format!("latency_percentile = {value}: must be in (0, 1]")
        }
        CompensationError::Window { value } => {
            format!("latency_window = {value}: must be 1 to {MAX_LATENCY_WINDOW}")
        }
        CompensationError::InitialLatency { value } => {
            format!("latency_initial_s = {value}: must be finite, >= 0 and at most latency_max_s")
        }
        CompensationError::MaxLatency { value } => {
            format!("latency_max_s = {value}: must be > 0 and at most {MAX_LEAD_S} s")
        }
    })
}

/// What went wrong in a step or gain solve, in words (the state entry, the solver's stage).
pub fn step_message(e: &StepError) -> String {
    match e {
        StepError::NonFiniteState { index } => format!("x[{index}] is NaN or infinite"),
        StepError::NonFiniteTime => "t is NaN or infinite".to_string(),
        StepError::Dynamics(d) => format!("dynamics: {d}"),
        StepError::Solver(s) => format!("solver: {s}"),
        StepError::NonFiniteCommand => "the computed command is not finite".to_string(),
        StepError::NoGain => {
            "no gain: none was solved yet and no fallback was designed at arming".to_string()
        }
    }
}

/// Why arming failed: the stage (the arming state, the LQR fallback, the first gain) and its
/// step error.
pub fn arm_message(e: &ArmError) -> String {
    let stage = match e {
        ArmError::State(_) => "the arming state",
        ArmError::Fallback(_) => "the LQR fallback",
        ArmError::FirstGain(_) => "the first gain",
    };
    format!("arming: {stage}: {}", step_message(&e.step_error()))
}

/// The stable name of a step error's kind.
pub fn step_kind(e: &StepError) -> &'static str {
    match e {
        StepError::NonFiniteState { .. } => "non_finite_state",
        StepError::NonFiniteTime => "non_finite_time",
        StepError::Dynamics(_) => "dynamics",
        StepError::Solver(_) => "solver",
        StepError::NonFiniteCommand => "non_finite_command",
        StepError::NoGain => "no_gain",
    }
}
