//! `Controller`: the single-task regulator (gain solve and command in the same tick, the
//! paper-exact step `sms-sim run` flies), for the 20-DoF robot.
//!
//! Thread use: the controller lives behind a mutex, so any thread may call it (Basilisk calls
//! its modules from a worker thread); the GIL is released for the whole step, and two threads
//! stepping the same controller take turns.

use crate::arrays::{out_matrix, out_vector, vector, write_into};
use crate::errors::{arm_message, config_error, StepFailed};
use crate::health::Health;
use crate::setup::{self, law_name, ArrayArgs, Setup, DOF, STATES};
use controller::regulator::Sms20Controller;
use controller::State;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};
use std::time::Instant;

/// The finite-time SDRE regulator of the paper (or its infinite-horizon and LQR variants) for
/// the 20-DoF free-flying dual-arm robot. State x = [q; qd] (40), command u (20 generalized
/// forces: base force N in the inertial frame, torques on the base's XYZ Euler angles, joint
/// torques N m).
///
/// Build it from the paper's problem (`Controller.paper()`), a scenario file
/// (`Controller.from_scenario(path)`) or arrays (the keyword constructor; each array left out
/// is the paper's).
#[pyclass(frozen, module = "sms_sdre")]
pub struct Controller {
    inner: Mutex<Box<Sms20Controller>>,
    setup_tf: f64,
    law: &'static str,
    x_ref: Vec<f64>,
    joint_names: Vec<String>,
    /// Wall time of the last step's Rust call (the controller's step alone), ns: the
    /// reference of the binding's overhead benchmark (`python/bench/overhead.py`).
    last_step_ns: AtomicU64,
}

/// The lock of a part whose holder cannot panic (the controller crate does not): a poisoned
/// lock only means an earlier Python-side error unwound, and the part is still consistent.
pub fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Controller {
    fn build(s: Setup) -> PyResult<Self> {
        let mut c = Box::new(Sms20Controller::UNCONFIGURED);
        c.configure(&s.model, &s.config, s.options)
            .map_err(|e| config_error(&e))?;
        Ok(Controller {
            inner: Mutex::new(c),
            setup_tf: s.config.tf,
            law: law_name(s.config.law),
            x_ref: s.config.x_ref.iter().copied().collect(),
            joint_names: s.model.joints.iter().map(|j| j.name.to_string()).collect(),
            last_step_ns: AtomicU64::new(0),
        })
    }
}

#[pymethods]
impl Controller {
    /// A controller from arrays: `q`, `f` the diagonals of the state and terminal weights (40,
    /// >= 0), `r` of the input weight (20, > 0), `tf` the final time (s, > 0), `q_ref` the
    /// target joint positions (20: m, rad; reached at rest), `law` "finite_time_sdre",
    /// "infinite_sdre" or "lqr", `max_gain_age_s` the age past which the command flies the
    /// arming LQR gain, `coriolis` "pseudo_inverse" (Eq. 7) or "christoffel", `model` a
    /// 20-joint URDF (default: the built-in robot). Raises ShapeError or ConfigError naming
    /// the field and value.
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

    /// The paper's regulation (section 5.2, Table 3 weights, F = 20 Q, Tf = 10 s) with `law`.
    #[staticmethod]
    #[pyo3(signature = (law="finite_time_sdre"))]
    fn paper(law: &str) -> PyResult<Self> {
        Self::build(setup::paper(law)?)
    }

    /// The controller a scenario file flies (as `sms-sim run` builds it). Raises ScenarioError
    /// naming the file, field and value.
    #[staticmethod]
    fn from_scenario(path: PathBuf) -> PyResult<Self> {
        Self::build(setup::scenario(&path)?)
    }

    /// One control step at time `t` (s from the start of the manoeuvre) and state `x` (40):
    /// solve the gain of this state, then command. Returns `(u, health)`; `u` is a new array,
    /// or `out` (a float64 array of shape (20,)) filled in place. A bad state gives the safe
    /// command (zero force) and `health.error` says why; it does not raise (the flight code's
    /// behaviour: use `health.raise_for_error()` to raise). The GIL is released during the
    /// solve.
    #[pyo3(signature = (t, x, out=None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
        out: Option<Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyAny>, Health)> {
        let x = vector::<STATES>("x", x)?;
        let (u, h) = py.detach(|| {
            let mut c = lock(&self.inner);
            let started = Instant::now();
            let h = c.step(t, &State::from_vector(&x));
            let ns = started.elapsed().as_nanos() as u64;
            self.last_step_ns.store(ns, Ordering::Relaxed);
            (c.u, h)
        });
        let u = match out {
            Some(o) => {
                write_into("out", &o, u.as_slice())?;
                o
            }
            None => out_vector(py, u.as_slice()).into_any(),
        };
        Ok((u, Health::from(&h)))
    }

    /// Arm at state `x` at time `t`: design the LQR gain of A, B frozen there, the command's
    /// fallback once solved gains grow older than `max_gain_age_s`, then solve the first gain
    /// (cold: the next step runs warm). Raises StepFailed naming the stage that failed.
    fn arm(&self, py: Python<'_>, t: f64, x: &Bound<'_, PyAny>) -> PyResult<()> {
        let x = vector::<STATES>("x", x)?;
        py.detach(|| lock(&self.inner).arm(t, &State::from_vector(&x)))
            .map(|_| ())
            .map_err(|e| StepFailed::new_err(arm_message(&e)))
    }

    /// Forget the warm start, the gains and the arming design (a new manoeuvre).
    fn reset(&self) {
        lock(&self.inner).reset();
    }

    /// The gain X = R^-1 B' K of the last successful step (20 x 40), or None.
    fn gain<'py>(&self, py: Python<'py>) -> Option<Bound<'py, numpy::PyArray2<f64>>> {
        let c = lock(&self.inner);
        c.gain_matrix().ok().map(|g| out_matrix(py, g))
    }

    /// The Riccati matrix K of the last successful step (40 x 40; K(t) in finite-time mode),
    /// or None.
    fn riccati<'py>(&self, py: Python<'py>) -> Option<Bound<'py, numpy::PyArray2<f64>>> {
        let c = lock(&self.inner);
        c.riccati_matrix().ok().map(|k| out_matrix(py, k))
    }

    /// The target state x_ref = [q_ref; 0] (40).
    #[getter]
    fn x_ref<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        out_vector(py, &self.x_ref)
    }

    /// Wall time of the last `step`'s Rust call alone (the controller's step inside the
    /// binding), ns: what the binding's overhead is measured against.
    #[getter]
    fn last_step_ns(&self) -> u64 {
        self.last_step_ns.load(Ordering::Relaxed)
    }

    /// Final time Tf of the finite-time problem, s.
    #[getter]
    fn tf(&self) -> f64 {
        self.setup_tf
    }

    #[getter]
    fn law(&self) -> &'static str {
        self.law
    }

    /// The coordinate names, in the order of q (the controller's model).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.joint_names.clone()
    }

    #[classattr]
    const DOF: usize = DOF;
    #[classattr]
    const STATES: usize = STATES;
    /// Bytes of the controller's state and buffers (all static in the flight code).
    #[classattr]
    const BYTES: usize = Sms20Controller::BYTES;
}
