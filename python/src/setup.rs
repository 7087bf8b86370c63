//! Where a controller's configuration comes from: the paper's problem, a scenario file, or
//! arrays. One [`Setup`] feeds the single-task [`crate::controller::Controller`] and the
//! two-task [`crate::two_task::TwoTask`], checked by the controller's own `configure`.

use crate::arrays::vector;
use crate::errors::{ConfigError, ScenarioError};
use controller::control::command::CommandOptions;
use controller::control::compensation::{Compensation, LatencyOptions};
use controller::models::SMS20;
use controller::paper;
use controller::regulator::{Config, Law};
use controller::{CoriolisChoice, Model};
use nalgebra::SVector;
use plant_sim::scenario::LawChoice;
use pyo3::prelude::*;
use std::path::Path;

/// Joints and states of the controller (the 20-DoF robot: the flight code's sizes are fixed).
pub const DOF: usize = paper::DOF;
pub const STATES: usize = paper::STATES;

/// A checked-on-configure controller set-up: the controller's model, its configuration and the
/// command law's options.
pub struct Setup {
    pub model: Model<DOF>,
    pub config: Config<DOF, STATES>,
    pub options: CommandOptions,
    /// The gain-freshness compensation of the two-task law's gain solves (issue 25): a
    /// scenario's `[controller.compensation]`, none otherwise (`TwoTask.set_compensation`).
    pub compensation: Compensation,
}

/// The command law's options.
pub fn command_options(max_gain_age_s: f64) -> CommandOptions {
    CommandOptions { max_gain_age_s }
}

/// A law by the name scenario files use.
pub fn parse_law(name: &str) -> PyResult<Law> {
    match name {
        "finite_time_sdre" => Ok(Law::FiniteTimeSdre),
        "infinite_sdre" => Ok(Law::InfiniteSdre),
        "lqr" => Ok(Law::Lqr),
        other => Err(ConfigError::new_err(format!(
            "law = {other:?}: must be \"finite_time_sdre\", \"infinite_sdre\" or \"lqr\""
        ))),
    }
}

pub fn law_name(law: Law) -> &'static str {
    match law {
        Law::FiniteTimeSdre => "finite_time_sdre",
        Law::InfiniteSdre => "infinite_sdre",
        Law::Lqr => "lqr",
    }
}

fn parse_coriolis(name: &str) -> PyResult<CoriolisChoice> {
    match name {
        "pseudo_inverse" => Ok(CoriolisChoice::PseudoInverse),
        "christoffel" => Ok(CoriolisChoice::Christoffel),
        other => Err(ConfigError::new_err(format!(
            "coriolis = {other:?}: must be \"pseudo_inverse\" (the paper's Eq. 7) or \"christoffel\""
        ))),
    }
}

/// The paper's regulation problem (Table 3 weights, F = 20 Q, Tf = 10 s, the section 5.2
/// target) with `law`, on the built-in robot.
pub fn paper(law: &str) -> PyResult<Setup> {
    Ok(Setup {
        model: SMS20,
        config: paper::regulation_config(parse_law(law)?),
        options: CommandOptions::default(),
        compensation: Compensation::NONE,
    })
}

/// The controller a scenario file flies: its controller model (with the scenario's
/// `[controller.model]` overrides), weights, target, law and gain-age limit, as `sms-sim run`
/// builds them.
pub fn scenario(path: &Path) -> PyResult<Setup> {
    let (base, s) = plant_sim::commands::run::scenario_model(path)
        .map_err(|e| ScenarioError::new_err(e.message().to_string()))?;
    if s.law == LawChoice::OpenLoopFl {
        return Err(ScenarioError::new_err(format!(
            "{}: law = \"open_loop_fl\" is the open-loop test, not a regulator",
            path.display()
        )));
    }
    let (_, model) = plant_sim::run::build_models(&base, &s)
        .map_err(|e| ScenarioError::new_err(format!("{}: {e}", path.display())))?;
    Ok(Setup {
        model,
        config: plant_sim::run::controller_config::<DOF, STATES>(&s),
        options: plant_sim::run::command_options(&s),
        compensation: s.compensation,
    })
}

/// A 20-joint robot from a URDF file (the built-in one when `None`).
pub fn model(urdf: Option<&Path>) -> PyResult<Model<DOF>> {
    let Some(path) = urdf else {
        return Ok(SMS20);
    };
    let desc = urdf_import::load_urdf(path).map_err(ScenarioError::new_err)?;
    plant_sim::model_loader::to_model::<DOF>(&desc).map_err(|e| {
        ScenarioError::new_err(format!(
            "{}: {e} (the controller flies 20-joint models)",
            path.display()
        ))
    })
}

/// The keyword arguments of the array constructor, each `None` for the paper's value.
pub struct ArrayArgs<'a, 'py> {
    pub q: Option<&'a Bound<'py, PyAny>>,
    pub r: Option<&'a Bound<'py, PyAny>>,
    pub f: Option<&'a Bound<'py, PyAny>>,
    pub tf: f64,
    pub q_ref: Option<&'a Bound<'py, PyAny>>,
    pub law: &'a str,
    pub max_gain_age_s: f64,
    pub coriolis: &'a str,
    pub model: Option<&'a Path>,
}

/// A set-up from arrays: the diagonals of Q (40), R (20), F (40), Tf, the target joint
/// positions q_ref (20, reached at rest); shapes checked here, values by `configure`.
pub fn arrays(a: &ArrayArgs<'_, '_>) -> PyResult<Setup> {
    let p = paper::regulation_config(Law::FiniteTimeSdre);
    let q = match a.q {
        Some(v) => vector::<STATES>("q", v)?,
        None => p.q,
    };
    let r = match a.r {
        Some(v) => vector::<DOF>("r", v)?,
        None => p.r,
    };
    let f = match a.f {
        Some(v) => vector::<STATES>("f", v)?,
        None => q * paper::F_OVER_Q,
    };
    let q_ref = match a.q_ref {
        Some(v) => vector::<DOF>("q_ref", v)?,
        None => paper::target_q(),
    };
    let mut x_ref = SVector::<f64, STATES>::zeros();
    x_ref.fixed_rows_mut::<DOF>(0).copy_from(&q_ref);
    Ok(Setup {
        model: model(a.model)?,
        config: Config {
            law: parse_law(a.law)?,
            q,
            r,
            f,
            tf: a.tf,
            x_ref,
            coriolis: parse_coriolis(a.coriolis)?,
            care: p.care,
        },
        options: command_options(a.max_gain_age_s),
        compensation: Compensation::NONE,
    })
}

/// The compensation named by `TwoTask.set_compensation`'s keywords (the names of the
/// scenario's `[controller.compensation]`, `plant_sim::scenario::compensation`; a wrong name is
/// a ConfigError naming field and value).
pub fn compensation(
    solve_time: &str,
    state: &str,
    interpolation: &str,
    latency: LatencyOptions,
) -> PyResult<Compensation> {
    use plant_sim::scenario::compensation::{pick, INTERPOLATIONS, SOLVE_TIMES, STATES};
    let named = || -> Result<Compensation, String> {
        Ok(Compensation {
            solve_time: pick("solve_time", solve_time, &SOLVE_TIMES)?,
            state: pick("state", state, &STATES)?,
            interpolation: pick("interpolation", interpolation, &INTERPOLATIONS)?,
            latency,
        })
    };
    named().map_err(ConfigError::new_err)
}
