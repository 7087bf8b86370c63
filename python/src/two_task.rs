//! `TwoTask`: the two-task law of the flight code (issue 13) from Python: a gain task
//! (`gain_solve`: SDC, CARE, finite time, published by the controller's lock-free hand-over)
//! and a command task (`command`: u = X (x_ref - x) from the newest gain, held after failed
//! solves, the arming LQR gain once it is older than `max_gain_age_s`).
//!
//! The two parts live behind their own locks and share only the hand-over (atomics), so a
//! gain thread and a command thread run side by side, as on the flight processor: the gain
//! solve releases the GIL; a command never waits for it. A second concurrent call of the same
//! part raises BusyError (as `SMS20_ERR_BUSY` in the C interface) instead of waiting.

use crate::arrays::{out_vector, vector, write_into};
use crate::errors::{arm_message, compensation_error, config_error, BusyError, StepFailed};
use crate::health::{GainHealth, Health};
use crate::setup::{self, law_name, ArrayArgs, Setup, DOF, STATES};
use crate::single_task::lock;
use controller::control::arming::{self, ArmError};
use controller::control::command::CommandLaw;
use controller::control::compensation::LatencyOptions;
use controller::control::gain::Stamp;
use controller::control::gain_solver::GainSolver;
use controller::control::handover::GainHandover;
use controller::control::health::CommandHealth;
use controller::State;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard, TryLockError};
use std::time::Instant;

type Solver = GainSolver<DOF, STATES, { 2 * STATES }>;

/// The two-task law: `arm` once, then `gain_solve` from a gain thread as fast as it can and
/// `command` from the control loop every tick. Ticks are the caller's control-tick count
/// (the gain's age is counted in them); times are s from the start of the manoeuvre.
#[pyclass(frozen, module = "sms_sdre")]
pub struct TwoTask {
    gain: Mutex<Box<Solver>>,
    command: Mutex<Box<CommandLaw<DOF, STATES>>>,
    handover: Box<GainHandover<DOF, STATES>>,
    tf: f64,
    law: &'static str,
    /// Wall time of the last command's Rust calls (refresh and command), ns: the reference of
    /// the binding's overhead benchmark.
    last_command_ns: AtomicU64,
}

/// The part behind `m`, or BusyError naming the call that holds it.
fn try_part<'a, T>(m: &'a Mutex<T>, what: &str) -> PyResult<MutexGuard<'a, T>> {
    match m.try_lock() {
        Ok(g) => Ok(g),
        Err(TryLockError::Poisoned(p)) => Ok(p.into_inner()),
        Err(TryLockError::WouldBlock) => Err(BusyError::new_err(format!(
            "{what}: another thread is in a call of the same task on this controller"
        ))),
    }
}

impl TwoTask {
    fn build(s: Setup) -> PyResult<Self> {
        let mut solver = Box::new(Solver::UNCONFIGURED);
        solver
            .configure(&s.model, &s.config)
            .map_err(|e| config_error(&e))?;
        let mut law = Box::new(CommandLaw::UNCONFIGURED);
        law.configure(s.options)
            .map_err(|e| config_error(&controller::regulator::ConfigError::Command(e)))?;
        solver
            .set_compensation(&s.compensation)
            .map_err(|e| compensation_error(&e))?;
        Ok(TwoTask {
            gain: Mutex::new(solver),
            command: Mutex::new(law),
            handover: Box::new(GainHandover::new()),
            tf: s.config.tf,
            law: law_name(s.config.law),
            last_command_ns: AtomicU64::new(0),
        })
    }
}

#[pymethods]
impl TwoTask {
    /// A two-task law from arrays (the keywords of `Controller`).
    #[new]
    #[pyo3(signature = (*, q=None, r=None, f=None, tf=controller::paper::TF, q_ref=None,
        law="finite_time_sdre", max_gain_age_s=0.1, coriolis="pseudo_inverse", model=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        q: Option<&Bound<'_, PyAny>>,
        r: Option<&Bound<'_, PyAny>>,
        f: Option<&Bound<'_, PyAny>>,
        tf: f64,
        q_ref: Option<&Bound<'_, PyAny>>,
        law: &str,
        max_gain_age_s: f64,
        coriolis: &str,
        model: Option<PathBuf>,
    ) -> PyResult<Self> {
        let args = ArrayArgs {
            q,
            r,
            f,
            tf,
            q_ref,
            law,
            max_gain_age_s,
            coriolis,
            model: model.as_deref(),
        };
        Self::build(setup::arrays(&args)?)
    }

    /// The paper's regulation with `law`.
    #[staticmethod]
    #[pyo3(signature = (law="finite_time_sdre"))]
    fn paper(law: &str) -> PyResult<Self> {
        Self::build(setup::paper(law)?)
    }

    /// The law a scenario file flies (its gain schedule is the caller's to keep).
    #[staticmethod]
    fn from_scenario(path: PathBuf) -> PyResult<Self> {
        Self::build(setup::scenario(&path)?)
    }

    /// Arm at the state `x` of control tick `tick` at time `t`, before the tasks start: the
    /// LQR gain of A, B frozen there becomes the command's fallback, then the first gain is
    /// solved (cold) and handed to the command, which flies it until a gain is published.
    /// Raises StepFailed naming the stage that failed.
    fn arm(&self, py: Python<'_>, tick: u64, t: f64, x: &Bound<'_, PyAny>) -> PyResult<()> {
        let x = vector::<STATES>("x", x)?;
        let mut solver_guard = try_part(&self.gain, "arm")?;
        let mut law_guard = try_part(&self.command, "arm")?;
        // The parts, not the guards, cross into the GIL-free closure (a guard is not Send).
        let (solver, law) = (&mut **solver_guard, &mut **law_guard);
        py.detach(|| {
            let state = State::from_vector(&x);
            let checked = state.check(Stamp { tick, t }).map_err(ArmError::State)?;
            arming::arm(solver, law, checked).map(|_| ())
        })
        .map_err(|e| StepFailed::new_err(arm_message(&e)))
    }

    /// Choose the gain-freshness compensations of the gain solves (issue 25,
    /// docs/gain_period.md), before `arm`: `solve_time` "snapshot" or "expected_use" (K(t) at
    /// the snapshot's time plus the expected latency), `state` "snapshot" or "sdc_model" (the
    /// state predicted to then), `interpolation` "hold" or "extrapolate" (X extrapolated to
    /// each command's tick); the latency estimate: a running `latency_percentile` of the last
    /// `latency_window` first uses the command task reports, `latency_initial_s` before the
    /// first, at most `latency_max_s`. All off by default (`TwoTask.from_scenario` takes the
    /// scenario's `[controller.compensation]`). Raises ConfigError naming a bad field.
    #[pyo3(signature = (*, solve_time="snapshot", state="snapshot", interpolation="hold",
        latency_percentile=LatencyOptions::DEFAULT.percentile,
        latency_window=LatencyOptions::DEFAULT.window,
        latency_initial_s=LatencyOptions::DEFAULT.initial_s,
        latency_max_s=LatencyOptions::DEFAULT.max_s))]
    #[allow(clippy::too_many_arguments)]
    fn set_compensation(
        &self,
        solve_time: &str,
        state: &str,
        interpolation: &str,
        latency_percentile: f64,
        latency_window: usize,
        latency_initial_s: f64,
        latency_max_s: f64,
    ) -> PyResult<()> {
        let latency = LatencyOptions {
            percentile: latency_percentile,
            window: latency_window,
            initial_s: latency_initial_s,
            max_s: latency_max_s,
        };
        let c = setup::compensation(solve_time, state, interpolation, latency)?;
        try_part(&self.gain, "set_compensation")?
            .set_compensation(&c)
            .map_err(|e| compensation_error(&e))
    }

    /// The gain task: solve the gain of the state snapshot `x` of tick `tick` at time `t` and
    /// publish it to the command task. Returns the solve's health (`serial` of the gain
    /// published; on a failure nothing is published and the command holds the last good gain).
    /// The GIL is released during the solve.
    fn gain_solve(
        &self,
        py: Python<'_>,
        tick: u64,
        t: f64,
        x: &Bound<'_, PyAny>,
    ) -> PyResult<GainHealth> {
        let x = vector::<STATES>("x", x)?;
        let mut guard = try_part(&self.gain, "gain_solve")?;
        let solver = &mut **guard;
        let handover = &*self.handover;
        let tf = self.tf;
        Ok(py.detach(|| {
            let Some(mut publisher) = handover.publisher() else {
                // Unreachable while the solver's lock is held (one publisher per solver).
                return GainHealth::failed(&controller::regulator::StepError::NoGain, tf - t);
            };
            // The command task's newest first-use report: the latency the compensations lead by.
            if let Some((number, age)) = publisher.first_use() {
                solver.observe_latency_report(number, age);
            }
            // The caller's snapshot enters the controller here: checked here.
            let state = State::from_vector(&x);
            let solved = state
                .check(Stamp { tick, t })
                .and_then(|checked| solver.solve(checked));
            match solved {
                Ok(report) => {
                    let serial = solver.gain().map(|g| publisher.publish(g));
                    GainHealth::solved(&report, serial)
                }
                Err(e) => {
                    publisher.report_failure();
                    GainHealth::failed(&e, tf - t)
                }
            }
        }))
    }

    /// The command task: u = X (x_ref - x) at tick `tick`, time `t`, state `x` (40) from the
    /// newest published gain. Returns `(u, health)` (`health.gain_age_ticks`: the hand-over's
    /// gain age); `u` is new, or `out` filled in place. Never waits for the gain task.
    #[pyo3(signature = (tick, t, x, out=None))]
    fn command<'py>(
        &self,
        py: Python<'py>,
        tick: u64,
        t: f64,
        x: &Bound<'py, PyAny>,
        out: Option<Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyAny>, Health)> {
        let x = vector::<STATES>("x", x)?;
        let mut u = nalgebra::SVector::<f64, DOF>::zeros();
        let h: CommandHealth = {
            let mut law = try_part(&self.command, "command")?;
            let started = Instant::now();
            law.refresh(&self.handover);
            let state = State::from_vector(&x);
            let now = Stamp { tick, t };
            let h = match state.check(now) {
                Ok(checked) => law.command(checked, &mut u),
                Err(e) => law.safe_command(now, e, &mut u),
            };
            let ns = started.elapsed().as_nanos() as u64;
            self.last_command_ns.store(ns, Ordering::Relaxed);
            h
        };
        let u = match out {
            Some(o) => {
                write_into("out", &o, u.as_slice())?;
                o
            }
            None => out_vector(py, u.as_slice()).into_any(),
        };
        Ok((u, Health::of_command(&h, t, self.tf)))
    }

    /// Wall time of the last `command`'s Rust calls alone, ns.
    #[getter]
    fn last_command_ns(&self) -> u64 {
        self.last_command_ns.load(Ordering::Relaxed)
    }

    /// Gain solves reported failed since the newest publication.
    #[getter]
    fn failed_solves(&self) -> u64 {
        self.handover.failed_solves()
    }

    #[getter]
    fn tf(&self) -> f64 {
        self.tf
    }

    #[getter]
    fn law(&self) -> &'static str {
        self.law
    }

    /// The gain the command law holds (20 x 40), or None before the first one.
    fn held_gain<'py>(&self, py: Python<'py>) -> Option<Bound<'py, numpy::PyArray2<f64>>> {
        let law = lock(&self.command);
        law.held_gain().map(|g| crate::arrays::out_matrix(py, &g.x))
    }
}
