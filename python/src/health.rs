//! The controller's health as typed Python objects: the mode and gain source as enums, the
//! step's error, the Riccati figures and the margins as small frozen classes. One conversion
//! per Rust type, used by the single-task step, the two-task pair and `simulate`.

use crate::errors::{step_kind, step_message, StepFailed};
use controller::control::gain_solver::SolveReport;
use controller::control::health::CommandHealth;
use controller::linalg::{CarePath as RustCarePath, CareReport as RustCareReport, SolutionReport};
use controller::regulator::{
    GainAge, GainSource as RustGainSource, Health as RustHealth, Margins as RustMargins,
    Mode as RustMode, StepError,
};
use pyo3::prelude::*;

/// What the law is doing.
#[pyclass(
    frozen,
    eq,
    eq_int,
    hash,
    module = "sms_sdre",
    rename_all = "SCREAMING_SNAKE_CASE"
)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mode {
    /// Finite-time SDRE (t < Tf).
    FiniteTime,
    /// t >= Tf: infinite-horizon SDRE keeps station.
    StationKeeping,
    /// The infinite-horizon SDRE law.
    InfiniteHorizon,
    /// The LQR law (A, B frozen at the first state).
    Lqr,
    /// No valid gain or a bad state: the safe command (zero force) was output.
    Safe,
}

impl From<RustMode> for Mode {
    fn from(m: RustMode) -> Self {
        match m {
            RustMode::FiniteTime => Mode::FiniteTime,
            RustMode::StationKeeping => Mode::StationKeeping,
            RustMode::InfiniteHorizon => Mode::InfiniteHorizon,
            RustMode::Lqr => Mode::Lqr,
            RustMode::Safe => Mode::Safe,
        }
    }
}

/// Which gain a command used.
#[pyclass(
    frozen,
    eq,
    eq_int,
    hash,
    module = "sms_sdre",
    rename_all = "SCREAMING_SNAKE_CASE"
)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GainSource {
    /// The newest solved gain, and the newest gain solve succeeded.
    Fresh,
    /// The newest solved gain, held after failed solves (or too old, with no fallback).
    Held,
    /// The newest gain was older than `max_gain_age_s`: the LQR gain designed at arming.
    Fallback,
}

/// How the Riccati equation was solved.
#[pyclass(
    frozen,
    eq,
    eq_int,
    hash,
    module = "sms_sdre",
    rename_all = "SCREAMING_SNAKE_CASE"
)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CarePath {
    /// Sign function and Newton-Kleinman.
    Cold,
    /// Newton / chord iterations from the previous solutions.
    Warm,
}

/// Why a step or gain solve failed, or why the command is the safe command.
#[pyclass(frozen, get_all, module = "sms_sdre")]
#[derive(Clone, Debug)]
pub struct StepErrorInfo {
    /// One of "non_finite_state", "non_finite_time", "dynamics", "solver",
    /// "non_finite_command", "no_gain".
    pub kind: &'static str,
    /// The Rust error in words (the state entry, the solver stage).
    pub message: String,
    /// The state entry for "non_finite_state", else None.
    pub index: Option<usize>,
}

#[pymethods]
impl StepErrorInfo {
    fn __repr__(&self) -> String {
        format!("StepErrorInfo({}: {})", self.kind, self.message)
    }
}

impl From<&StepError> for StepErrorInfo {
    fn from(e: &StepError) -> Self {
        StepErrorInfo {
            kind: step_kind(e),
            message: step_message(e),
            index: match e {
                StepError::NonFiniteState { index } => Some(*index),
                _ => None,
            },
        }
    }
}

/// The Riccati figures of one solve.
#[pyclass(frozen, get_all, module = "sms_sdre")]
#[derive(Clone, Debug)]
pub struct CareReport {
    pub path: CarePath,
    /// Why the warm path was abandoned for the cold one (None: it was not).
    pub fallback: Option<String>,
    /// Sign-function iterations (0 on the warm path).
    pub sign_iterations: usize,
    /// Relative residual and Newton / chord steps of the stabilising solution K+, when this
    /// solve computed it.
    pub residual_plus: Option<f64>,
    pub iterations_plus: Option<usize>,
    /// The same for the anti-stabilising solution K-.
    pub residual_minus: Option<f64>,
    pub iterations_minus: Option<usize>,
}

#[pymethods]
impl CareReport {
    fn __repr__(&self) -> String {
        format!(
            "CareReport(path={:?}, residual_plus={}, residual_minus={})",
            self.path,
            py_opt(self.residual_plus),
            py_opt(self.residual_minus)
        )
    }
}

impl From<&RustCareReport> for CareReport {
    fn from(c: &RustCareReport) -> Self {
        let residual = |s: Option<SolutionReport>| s.map(|s| s.residual);
        let iterations = |s: Option<SolutionReport>| s.map(|s| s.iterations);
        CareReport {
            path: match c.path {
                RustCarePath::Cold => CarePath::Cold,
                RustCarePath::Warm => CarePath::Warm,
            },
            fallback: c.fallback.map(|e| e.to_string()),
            sign_iterations: c.sign_iterations,
            residual_plus: residual(c.stabilizing),
            iterations_plus: iterations(c.stabilizing),
            residual_minus: residual(c.antistabilizing),
            iterations_minus: iterations(c.antistabilizing),
        }
    }
}

/// The paper's Conditions 1 and 2 (section 4.1) as margins in [0, 1] (see the controller's
/// `Margins`): a reciprocal condition of the controllability Gramian E and of Q^1/2.
#[pyclass(frozen, get_all, module = "sms_sdre")]
#[derive(Clone, Copy, Debug)]
pub struct Margins {
    pub controllability: f64,
    pub observability: f64,
}

#[pymethods]
impl Margins {
    fn __repr__(&self) -> String {
        format!(
            "Margins(controllability={:e}, observability={})",
            self.controllability, self.observability
        )
    }
}

impl From<RustMargins> for Margins {
    fn from(m: RustMargins) -> Self {
        Margins {
            controllability: m.controllability,
            observability: m.observability,
        }
    }
}

/// Health of one control step (`Controller.step`) or one command (`TwoTask.command`: no
/// Riccati figures, no margins).
#[pyclass(frozen, get_all, module = "sms_sdre")]
#[derive(Clone, Debug)]
pub struct Health {
    pub mode: Mode,
    /// The gain solve's error (the command then held the last good gain or fell back), or why
    /// the command is the safe command; None when all went well.
    pub error: Option<StepErrorInfo>,
    /// Riccati figures of this step (None when no CARE was solved).
    pub care: Option<CareReport>,
    /// Relative residual of the E Lyapunov equation (finite-time gain solves only).
    pub lyapunov_residual: Option<f64>,
    pub margins: Option<Margins>,
    /// Tf - t, s (negative after Tf).
    pub time_to_go: f64,
    /// The gain the command applied (None: the safe command).
    pub source: Option<GainSource>,
    /// Gain solves failed since the held gain was solved.
    pub failed_solves: u64,
    /// Age of the newest solved gain held, in control ticks and in s since its state (None:
    /// no gain received yet).
    pub gain_age_ticks: Option<u64>,
    pub gain_age_s: Option<f64>,
}

#[pymethods]
impl Health {
    /// No error this step.
    #[getter]
    fn ok(&self) -> bool {
        self.error.is_none()
    }

    /// Raise `StepFailed` (with the error's message) when the step had an error.
    fn raise_for_error(&self) -> PyResult<()> {
        match &self.error {
            None => Ok(()),
            Some(e) => Err(StepFailed::new_err(format!("{}: {}", e.kind, e.message))),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Health(mode={:?}, source={}, gain_age_ticks={}, error={})",
            self.mode,
            py_opt(self.source.map(|s| format!("{s:?}"))),
            py_opt(self.gain_age_ticks),
            py_opt(self.error.as_ref().map(|e| format!("{:?}", e.message)))
        )
    }
}

/// An optional value as Python prints it.
fn py_opt<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map_or_else(|| "None".to_string(), |v| v.to_string())
}

fn source(s: Option<RustGainSource>) -> (Option<GainSource>, u64) {
    match s {
        None => (None, 0),
        Some(RustGainSource::Fresh) => (Some(GainSource::Fresh), 0),
        Some(RustGainSource::Held { failed_solves }) => (Some(GainSource::Held), failed_solves),
        Some(RustGainSource::Fallback) => (Some(GainSource::Fallback), 0),
    }
}

fn ages(a: Option<GainAge>) -> (Option<u64>, Option<f64>) {
    (a.map(|a| a.ticks), a.map(|a| a.seconds))
}

impl From<&RustHealth> for Health {
    fn from(h: &RustHealth) -> Self {
        let (source, failed_solves) = source(h.source);
        let (gain_age_ticks, gain_age_s) = ages(h.gain_age);
        Health {
            mode: h.mode.into(),
            error: h.error.as_ref().map(StepErrorInfo::from),
            care: h.care.as_ref().map(CareReport::from),
            lyapunov_residual: h.lyapunov_residual,
            margins: h.margins.map(Margins::from),
            time_to_go: h.time_to_go,
            source,
            failed_solves,
            gain_age_ticks,
            gain_age_s,
        }
    }
}

impl Health {
    /// The health of one command of the two-task law at time `t` of a law with final time `tf`.
    pub fn of_command(h: &CommandHealth, t: f64, tf: f64) -> Self {
        let (source, failed_solves) = source(h.source);
        let (gain_age_ticks, gain_age_s) = ages(h.gain_age);
        Health {
            mode: h.mode.into(),
            error: h.error.as_ref().map(StepErrorInfo::from),
            care: None,
            lyapunov_residual: None,
            margins: None,
            time_to_go: tf - t,
            source,
            failed_solves,
            gain_age_ticks,
            gain_age_s,
        }
    }
}

/// Health of one gain solve (`TwoTask.gain_solve`).
#[pyclass(frozen, get_all, module = "sms_sdre")]
#[derive(Clone, Debug)]
pub struct GainHealth {
    /// The mode of the gain solved; `Mode.SAFE` when the solve failed.
    pub mode: Mode,
    /// Why the solve failed (nothing was published), None when a gain was published.
    pub error: Option<StepErrorInfo>,
    pub care: Option<CareReport>,
    pub lyapunov_residual: Option<f64>,
    pub margins: Option<Margins>,
    /// Tf - t of the state solved, s.
    pub time_to_go: f64,
    /// Publication number of the gain published (1 for the first), None when nothing was.
    pub serial: Option<u64>,
}

#[pymethods]
impl GainHealth {
    #[getter]
    fn ok(&self) -> bool {
        self.error.is_none()
    }

    /// Raise `StepFailed` (with the error's message) when the solve failed.
    fn raise_for_error(&self) -> PyResult<()> {
        match &self.error {
            None => Ok(()),
            Some(e) => Err(StepFailed::new_err(format!("{}: {}", e.kind, e.message))),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "GainHealth(mode={:?}, serial={}, error={})",
            self.mode,
            py_opt(self.serial),
            py_opt(self.error.as_ref().map(|e| format!("{:?}", e.message)))
        )
    }
}

impl GainHealth {
    pub fn solved(r: &SolveReport, serial: Option<u64>) -> Self {
        GainHealth {
            mode: r.mode.into(),
            error: None,
            care: r.care.as_ref().map(CareReport::from),
            lyapunov_residual: r.lyapunov_residual,
            margins: r.margins.map(Margins::from),
            time_to_go: r.time_to_go,
            serial,
        }
    }

    pub fn failed(e: &StepError, time_to_go: f64) -> Self {
        GainHealth {
            mode: Mode::Safe,
            error: Some(e.into()),
            care: None,
            lyapunov_residual: None,
            margins: None,
            time_to_go,
            serial: None,
        }
    }
}
