//! What one run is made of, concretely: the scenario's values (initial state, target, gain
//! schedule), the plant's and the controller's models, the actuators and sensors, the run's
//! seed. A campaign run is the nominal setup with its drawn values put in
//! (`crate::dispersion::params::apply`); what the run then built is its [`Readback`].

use crate::actuators::ActuatorSettings;
use crate::integrate::State;
use crate::output::joints::Joints;
use crate::scenario::{GainSchedule, Scenario};
use crate::sensors::SensorSettings;
use controller::Model;
use nalgebra::SVector;

/// One run's inputs.
#[derive(Clone, Debug)]
pub struct RunSetup<const N: usize> {
    /// The scenario, with `q0`, `qd0`, `q_ref` and `gain_schedule` as this run flies them.
    pub scenario: Scenario,
    pub plant_model: Model<N>,
    pub ctrl_model: Model<N>,
    /// `None`: ideal actuators (the scenario's `[limits]` clamp only), the nominal path.
    pub actuators: Option<ActuatorSettings>,
    /// `None`: the controller reads the true state.
    pub sensors: Option<SensorSettings>,
    /// The run's seed (the sensor noise stream); a single run's is `[sensors] seed`.
    pub seed: u64,
}

impl<const N: usize> RunSetup<N> {
    /// The scenario's own setup on the base model (its `plant.model` and `controller.model`
    /// overrides applied).
    pub fn nominal(base: &Model<N>, s: &Scenario) -> Result<Self, String> {
        let (plant_model, ctrl_model) = crate::run::build_models(base, s)?;
        let joints = Joints::from_model(&plant_model);
        let sensors = match &s.sensors {
            Some(spec) => Some(spec.settings(&joints)?),
            None => None,
        };
        Ok(RunSetup {
            scenario: s.clone(),
            plant_model,
            ctrl_model,
            actuators: s.actuators.clone(),
            sensors,
            seed: s.sensors.as_ref().map_or(0, |x| x.seed),
        })
    }

    /// The actuator settings, made ideal first when the scenario had none.
    pub fn actuators_mut(&mut self) -> &mut ActuatorSettings {
        self.actuators
            .get_or_insert_with(|| ActuatorSettings::ideal(N))
    }

    /// The sensor settings, made exact first when the scenario had none.
    pub fn sensors_mut(&mut self) -> &mut SensorSettings {
        self.sensors.get_or_insert_with(|| SensorSettings::exact(N))
    }
}

/// What a run built, read back from the plant, the controller, the actuators and the sensors
/// (not from the setup that asked for it): the source of `applied.json`.
#[derive(Clone, Debug)]
pub struct Readback<const N: usize> {
    pub plant_model: Box<Model<N>>,
    /// The plant's true initial state.
    pub x0: State<N>,
    /// The controller's target (its configuration's x_ref, position part).
    pub q_ref: SVector<f64, N>,
    /// The law's gain schedule as constructed.
    pub schedule: GainSchedule,
    pub actuators: Option<ActuatorSettings>,
    pub sensors: Option<crate::sensors::SensorSettings>,
}
