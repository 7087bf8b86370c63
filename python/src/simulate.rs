//! `simulate(scenario)`: the closed loop `sms-sim run` flies (the controller crate's step at the
//! control rate, the plant's ABA and integrator with zero-order hold in between), in process,
//! as numpy arrays; and `Plant`, the same plant stepped from Python (a loop of
//! `Controller.step` and `Plant.step` is `sms-sim run`'s loop, one call at a time).

use crate::arrays::{out_rows, out_vector, vector};
use crate::errors::ScenarioError;
use crate::health::Mode;
use crate::setup::DOF;
use crate::single_task::lock;
use controller::linalg::CarePath;
use controller::regulator::{GainSource, Health};
use plant_sim::integrate::State;
use plant_sim::run::{MarginCheck, RunResult, Sample};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Mutex;

fn scenario_err(path: &std::path::Path, e: impl std::fmt::Display) -> PyErr {
    ScenarioError::new_err(format!("{}: {e}", path.display()))
}

/// A `[sample][joint]` array of one field of every sample.
fn series<'py>(
    py: Python<'py>,
    samples: &[Sample<DOF>],
    f: impl Fn(&Sample<DOF>) -> &nalgebra::SVector<f64, DOF>,
) -> Bound<'py, PyAny> {
    out_rows(py, samples.len(), DOF, |k, j| f(&samples[k])[j]).into_any()
}

/// One health field of every sample as a float array (NaN where the step had none).
fn health_f64<'py>(
    py: Python<'py>,
    samples: &[Sample<DOF>],
    f: impl Fn(&Health) -> Option<f64>,
) -> Bound<'py, PyAny> {
    let v: Vec<f64> = samples
        .iter()
        .map(|s| s.health.as_ref().and_then(&f).unwrap_or(f64::NAN))
        .collect();
    out_vector(py, &v).into_any()
}

/// One health field of every sample as an int array (-1 where the step had none).
fn health_i64<'py>(
    py: Python<'py>,
    samples: &[Sample<DOF>],
    f: impl Fn(&Health) -> Option<i64>,
) -> Bound<'py, PyAny> {
    let v: Vec<i64> = samples
        .iter()
        .map(|s| s.health.as_ref().and_then(&f).unwrap_or(-1))
        .collect();
    numpy::PyArray1::from_vec(py, v).into_any()
}

/// The health series of a run: codes of `Mode`, `GainSource` and `CarePath` (their enums'
/// int values, -1 for none), the figures as floats (NaN for none), the errors as text.
fn health_dict<'py>(py: Python<'py>, s: &[Sample<DOF>]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(
        "mode",
        health_i64(py, s, |h| Some(Mode::from(h.mode) as i64)),
    )?;
    let source = |h: &Health| {
        h.source.map(|g| match g {
            GainSource::Fresh => 0,
            GainSource::Held { .. } => 1,
            GainSource::Fallback => 2,
        })
    };
    d.set_item("source", health_i64(py, s, source))?;
    d.set_item(
        "gain_age_ticks",
        health_i64(py, s, |h| h.gain_age.map(|a| a.ticks as i64)),
    )?;
    d.set_item(
        "gain_age_s",
        health_f64(py, s, |h| h.gain_age.map(|a| a.seconds)),
    )?;
    let path = |h: &Health| {
        h.care.map(|c| match c.path {
            CarePath::Cold => 0,
            CarePath::Warm => 1,
        })
    };
    d.set_item("care_path", health_i64(py, s, path))?;
    let plus = |h: &Health| h.care.and_then(|c| c.stabilizing).map(|r| r.residual);
    let minus = |h: &Health| h.care.and_then(|c| c.antistabilizing).map(|r| r.residual);
    d.set_item("care_residual_plus", health_f64(py, s, plus))?;
    d.set_item("care_residual_minus", health_f64(py, s, minus))?;
    d.set_item(
        "lyapunov_residual",
        health_f64(py, s, |h| h.lyapunov_residual),
    )?;
    let ctrl = |h: &Health| h.margins.map(|m| m.controllability);
    d.set_item("margin_controllability", health_f64(py, s, ctrl))?;
    let obs = |h: &Health| h.margins.map(|m| m.observability);
    d.set_item("margin_observability", health_f64(py, s, obs))?;
    d.set_item("time_to_go", health_f64(py, s, |h| Some(h.time_to_go)))?;
    let errors: Vec<Option<String>> = s
        .iter()
        .map(|x| {
            x.health
                .as_ref()
                .and_then(|h| h.error.as_ref())
                .map(crate::errors::step_message)
        })
        .collect();
    d.set_item("error", errors)?;
    Ok(d)
}

fn run_dict<'py>(
    py: Python<'py>,
    r: &RunResult<DOF>,
    names: Vec<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let s = &r.samples;
    let d = PyDict::new(py);
    let t: Vec<f64> = s.iter().map(|x| x.t).collect();
    d.set_item("t", out_vector(py, &t))?;
    d.set_item("q", series(py, s, |x| &x.q))?;
    d.set_item("qd", series(py, s, |x| &x.qd))?;
    d.set_item("u", series(py, s, |x| &x.u))?;
    d.set_item("qdd", series(py, s, |x| &x.qdd))?;
    d.set_item("health", health_dict(py, s)?)?;
    d.set_item("final_q", out_vector(py, r.final_q.as_slice()))?;
    d.set_item("final_qd", out_vector(py, r.final_qd.as_slice()))?;
    d.set_item("q_ref", out_vector(py, r.q_ref.as_slice()))?;
    d.set_item("joint_names", names)?;
    d.set_item("failure", r.failure.clone())?;
    Ok(d)
}

/// Run a scenario file's closed loop in process and return its arrays (a dict; the Python
/// wrapper `sms_sdre.simulate` makes it a `Run`). The GIL is released during the run.
#[pyfunction]
#[pyo3(signature = (scenario, check_margins=false))]
pub fn simulate_raw<'py>(
    py: Python<'py>,
    scenario: PathBuf,
    check_margins: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let (model, s) = plant_sim::commands::run::scenario_model(&scenario)
        .map_err(|e| ScenarioError::new_err(e.message().to_string()))?;
    let check = if check_margins {
        MarginCheck::EveryStep
    } else {
        MarginCheck::Off
    };
    let result = py
        .detach(|| {
            plant_sim::run::run_with::<DOF, { 2 * DOF }, { 4 * DOF }>(&model, &s, check, |_, _| {})
        })
        .map_err(|e| scenario_err(&scenario, e))?;
    let names = model.joints.iter().map(|j| j.name.to_string()).collect();
    run_dict(py, &result, names)
}

/// The simulated spacecraft of a scenario: its plant model (with the scenario's
/// `[plant.model]` overrides), the articulated-body forward dynamics and its integrator,
/// advanced one control period at a time with the command held (zero-order hold).
#[pyclass(frozen, module = "sms_sdre")]
pub struct Plant {
    inner: Mutex<Box<plant_sim::plant::Plant<DOF>>>,
    dt: f64,
    q0: Vec<f64>,
    qd0: Vec<f64>,
    duration: f64,
}

#[pymethods]
impl Plant {
    /// The plant of a scenario file (as `sms-sim run` builds it).
    #[staticmethod]
    fn from_scenario(path: PathBuf) -> PyResult<Self> {
        let (base, s) = plant_sim::commands::run::scenario_model(&path)
            .map_err(|e| ScenarioError::new_err(e.message().to_string()))?;
        let (plant_model, _) =
            plant_sim::run::build_models(&base, &s).map_err(|e| scenario_err(&path, e))?;
        let plant =
            plant_sim::run::build_plant(plant_model, &s).map_err(|e| scenario_err(&path, e))?;
        Ok(Plant {
            dt: plant.period(),
            inner: Mutex::new(Box::new(plant)),
            q0: s.q0.clone(),
            qd0: s.qd0.clone(),
            duration: s.duration,
        })
    }

    /// The control period, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.dt
    }

    /// Simulated time of the scenario, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.duration
    }

    /// The scenario's initial state (q0, qd0).
    #[allow(clippy::type_complexity)]
    fn initial_state<'py>(
        &self,
        py: Python<'py>,
    ) -> (
        Bound<'py, numpy::PyArray1<f64>>,
        Bound<'py, numpy::PyArray1<f64>>,
    ) {
        (out_vector(py, &self.q0), out_vector(py, &self.qd0))
    }

    /// The state one control period later under the command `u` held over it: (q, qd).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, numpy::PyArray1<f64>>,
        Bound<'py, numpy::PyArray1<f64>>,
    )> {
        let x = State::new(vector::<DOF>("q", q)?, vector::<DOF>("qd", qd)?);
        let u = vector::<DOF>("u", u)?;
        let dt = self.dt;
        let next = py
            .detach(|| lock(&self.inner).step(&x, &u, dt))
            .map_err(|e| crate::errors::ModelError::new_err(format!("plant: {e}")))?;
        Ok((
            out_vector(py, next.q.as_slice()),
            out_vector(py, next.qd.as_slice()),
        ))
    }

    /// The plant's acceleration qdd at (q, qd) under u (the ABA).
    fn acceleration<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let x = State::new(vector::<DOF>("q", q)?, vector::<DOF>("qd", qd)?);
        let u = vector::<DOF>("u", u)?;
        let a = lock(&self.inner)
            .acceleration(&x, &u)
            .map_err(|e| crate::errors::ModelError::new_err(format!("plant: {e}")))?;
        Ok(out_vector(py, a.as_slice()))
    }
}
