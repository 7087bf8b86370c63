//! The real rig: the plant-sim plant (ABA + integrator) and the flight controller crate's
//! regulator, built from a scenario file, behind the bridge's two seams.

use crate::laws::seams::{clamp_command, ArmingError, FlightLaw, PlantError, PlantModel};
use crate::laws::two_rate::{RobotTwoRateLaw, TwoRateReference};
use crate::laws::two_task::TwoTaskLaw;
use crate::messages::robot_bits as bits;
use crate::messages::{health, Health, DOF};
use controller::control::command::{CommandLaw, CommandOptions};
use controller::control::gain_solver::GainSolver;
use controller::linalg::CarePath;
use controller::models::SMS20;
use controller::regulator::Sms20Controller;
use controller::JointKind;
use controller::State;
use nalgebra::SVector;
use plant_sim::plant::Plant;
use plant_sim::run::{build_models, build_plant, command_options, controller_config};
use plant_sim::scenario::{LawChoice, Scenario};
use plant_sim::two_rate::Schedule;
use std::path::{Path, PathBuf};

/// A scenario the bridge cannot fly.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioPairError {
    /// The scenario file does not load (plant-sim's message names the file and the field).
    #[error("{0}")]
    Scenario(String),
    #[error("{}: law = \"open_loop_fl\" is an open-loop test, not a flight law; the bridge flies closed-loop laws", path.display())]
    OpenLoop { path: PathBuf },
    #[error("{}: model: the bridge flies the built-in 20-DoF robot only", path.display())]
    OwnModel { path: PathBuf },
    /// The scenario's plant or controller model, or its integrator, cannot be built.
    #[error("{}: {message}", path.display())]
    Models { path: PathBuf, message: String },
    /// The controller refused the scenario's configuration (`what`: `command law`,
    /// `controller`).
    #[error("{}: {what}: {detail}", path.display())]
    Controller {
        path: PathBuf,
        what: &'static str,
        detail: String,
    },
}

/// How the scenario's controller runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LawPlan {
    /// The whole step inside each tick ([`RobotLaw`], paper-exact).
    OneTask,
    /// Command and gain tasks on two threads ([`TwoTaskLaw`]); every solve padded to
    /// `gain_min_ms`.
    TwoTasks { gain_min_ms: f64 },
    /// The simulator's two-rate law in one thread ([`TwoRateReference`]): a snapshot every P
    /// ticks, its gain applied L ticks later (the in-process reference of a two-task run).
    TwoRate(Schedule),
}

/// The plant of a scenario.
pub struct RobotPlant {
    plant: Plant<DOF>,
    x: State<DOF>,
}

impl PlantModel for RobotPlant {
    fn state(&self) -> ([f64; DOF], [f64; DOF]) {
        (self.x.q.into(), self.x.qd.into())
    }
    fn advance(&mut self, u: &[f64; DOF], dt: f64) -> Result<(), PlantError> {
        self.x = self
            .plant
            .step(&self.x, &SVector::from(*u), dt)
            .map_err(|e| PlantError::Simulator(e.to_string()))?;
        Ok(())
    }
}

/// The flight controller of a scenario.
pub struct RobotLaw {
    ctrl: Box<Sms20Controller>,
    max_abs_u: Option<[f64; DOF]>,
}

impl FlightLaw for RobotLaw {
    /// Arming on the initial state, before the clock runs (`Controller::arm`: the LQR fallback
    /// and the cold start, both sign-function CAREs); the first tick then starts warm.
    fn prepare(&mut self, t: f64, q: &[f64; DOF], qd: &[f64; DOF]) -> Result<(), ArmingError> {
        self.ctrl
            .arm(t, &State::from_arrays(q, qd))
            .map(|_| ())
            .map_err(ArmingError::Controller)
    }

    fn step(&mut self, t: f64, q: &[f64; DOF], qd: &[f64; DOF], u: &mut [f64; DOF]) -> Health {
        let h = self.ctrl.step(t, &State::from_arrays(q, qd));
        u.copy_from_slice(self.ctrl.u.as_slice());
        clamp_command(u, self.max_abs_u.as_ref());
        let mut flags = bits::of_mode(h.mode);
        let (mut iterations, mut residual) = (0, 0.0);
        if let Some(c) = h.care {
            if c.path == CarePath::Cold {
                flags |= bits::CARE_COLD;
            }
            if c.fallback.is_some() {
                flags |= health::LAW_FALLBACK;
            }
            iterations = (c.stabilizing.map_or(0, |s| s.iterations)
                + c.antistabilizing.map_or(0, |s| s.iterations)
                + c.sign_iterations) as u32;
            residual = c.max_residual();
        }
        Health {
            flags,
            iterations,
            residual,
            time_to_go: h.time_to_go,
            ..Health::NOMINAL
        }
        .with_lyapunov_residual(h.lyapunov_residual)
        .with_margins(h.margins)
    }
}

/// Plant, law, targets and joint names of a scenario on the built-in 20-DoF robot.
pub struct RobotRig {
    pub plant: RobotPlant,
    pub law: Box<dyn FlightLaw + Send>,
    pub target_q: [f64; DOF],
    pub joint_names: Vec<String>,
    pub description: String,
}

/// Build the rig of the scenario file at `path`, its controller run as `plan` says.
pub fn build_robot(path: &Path, plan: LawPlan) -> Result<RobotRig, ScenarioPairError> {
    let revolute: Vec<bool> = SMS20
        .joints
        .iter()
        .map(|j| j.kind == JointKind::Revolute)
        .collect();
    let s =
        Scenario::load(path, &revolute).map_err(|e| ScenarioPairError::Scenario(e.to_string()))?;
    let path_buf = || path.to_path_buf();
    if s.law == LawChoice::OpenLoopFl {
        return Err(ScenarioPairError::OpenLoop { path: path_buf() });
    }
    if s.model.is_some() {
        return Err(ScenarioPairError::OwnModel { path: path_buf() });
    }
    let models = |message: String| ScenarioPairError::Models {
        path: path_buf(),
        message,
    };
    let (plant_model, ctrl_model) = build_models(&SMS20, &s).map_err(models)?;
    let plant = build_plant(plant_model, &s).map_err(models)?;
    let x = State::new(
        SVector::from_column_slice(&s.q0),
        SVector::from_column_slice(&s.qd0),
    );
    let max_abs_u = s.max_abs_u.as_ref().map(|v| {
        let mut a = [0.0; DOF];
        a.copy_from_slice(v);
        a
    });
    let config = controller_config::<DOF, 40>(&s);
    let options = command_options(&s);
    let law: Box<dyn FlightLaw + Send> = match plan {
        LawPlan::OneTask => Box::new(RobotLaw {
            ctrl: one_task_controller(path, ctrl_model, config, options)?,
            max_abs_u,
        }),
        LawPlan::TwoTasks { gain_min_ms } => Box::new(TwoTaskLaw::new(
            gain_solver(path, ctrl_model, config)?,
            command_law(path, options)?,
            gain_min_ms,
            max_abs_u,
        )),
        LawPlan::TwoRate(schedule) => Box::new(TwoRateReference::new(
            two_rate_law(path, ctrl_model, config, options, schedule)?,
            max_abs_u,
        )),
    };
    let mut target_q = [0.0; DOF];
    target_q.copy_from_slice(&s.q_ref);
    Ok(RobotRig {
        plant: RobotPlant { plant, x },
        law,
        target_q,
        joint_names: SMS20.joints.iter().map(|j| j.name.to_string()).collect(),
        description: format!("{} ({})", s.name, path.display()),
    })
}

/// The command law with the scenario's options (its gain-age limit).
fn command_law(
    path: &Path,
    options: CommandOptions,
) -> Result<CommandLaw<DOF, 40>, ScenarioPairError> {
    CommandLaw::new(options).map_err(|e| controller_error(path, "command law", e))
}

/// The controller crate refused a configuration (its errors are `Debug` values).
fn controller_error(path: &Path, what: &'static str, e: impl std::fmt::Debug) -> ScenarioPairError {
    ScenarioPairError::Controller {
        path: path.to_path_buf(),
        what,
        detail: format!("{e:?}"),
    }
}

/// The single-task controller, boxed. Apart from [`gain_solver`] (and not inlined) so that the
/// stack never holds both: each is hundreds of kilobytes while it is built.
#[inline(never)]
fn one_task_controller(
    path: &Path,
    model: controller::Model<DOF>,
    config: controller::regulator::Config<DOF, 40>,
    options: CommandOptions,
) -> Result<Box<Sms20Controller>, ScenarioPairError> {
    Sms20Controller::with_options(model, config, options)
        .map(Box::new)
        .map_err(|e| controller_error(path, "controller", e))
}

/// The gain solver of the two-task law, boxed (see [`one_task_controller`]).
#[inline(never)]
fn gain_solver(
    path: &Path,
    model: controller::Model<DOF>,
    config: controller::regulator::Config<DOF, 40>,
) -> Result<Box<crate::laws::two_task::Solver>, ScenarioPairError> {
    GainSolver::new(model, config)
        .map(Box::new)
        .map_err(|e| controller_error(path, "controller", e))
}

/// The simulator's two-rate law, boxed (see [`one_task_controller`]).
#[inline(never)]
fn two_rate_law(
    path: &Path,
    model: controller::Model<DOF>,
    config: controller::regulator::Config<DOF, 40>,
    options: CommandOptions,
    schedule: Schedule,
) -> Result<Box<RobotTwoRateLaw>, ScenarioPairError> {
    RobotTwoRateLaw::new(model, config, options, schedule)
        .map(Box::new)
        .map_err(|detail| ScenarioPairError::Controller {
            path: path.to_path_buf(),
            what: "two-rate law",
            detail,
        })
}
