//! The simulated spacecraft: a robot model (possibly a modified copy, for plant overrides), the
//! articulated-body forward dynamics and an integrator, advanced one control period at a time.
//!
//! Two ways to apply the control over a period [t, t + dt]:
//! - [`Plant::step`]: zero-order hold, the torque `u` is constant over the period (what a
//!   digital controller at a fixed rate does);
//! - [`Plant::step_with`]: the torque is recomputed by a closure at every integrator stage
//!   (a continuous-time control law, the reference the zero-order hold is compared with).

use crate::aba::{aba, invariants, AbaWorkspace, Invariants};
pub use crate::aba::{PlantError, PlantInput};
use crate::integrate::{rk4, Dopri5, Dopri5Config, IntegratorStats, State};
use controller::multibody::model::Model;
use nalgebra::SVector;

/// Default control rate, Hz.
pub const DEFAULT_CONTROL_RATE_HZ: f64 = 1000.0;

/// Which integrator advances the plant over a control period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IntegratorChoice {
    /// Classical RK4 with `substeps` equal steps per control period.
    Rk4 { substeps: usize },
    /// Adaptive Dormand-Prince 5(4); each control period is integrated to its end exactly.
    Dopri5(Dopri5Config),
}

impl Default for IntegratorChoice {
    fn default() -> Self {
        IntegratorChoice::Rk4 { substeps: 1 }
    }
}

enum Stepper {
    Rk4 { substeps: usize },
    Dopri5(Dopri5),
}

/// The plant: owns its model, the ABA workspace and the integrator.
pub struct Plant<const N: usize> {
    model: Box<Model<N>>,
    ws: Box<AbaWorkspace<N>>,
    stepper: Stepper,
    period: f64,
    evaluations: usize,
}

impl<const N: usize> Plant<N> {
    /// A plant on `model` (checked by `Model::validate`), at the default 1 kHz control rate.
    pub fn new(model: Model<N>, integrator: IntegratorChoice) -> Result<Self, PlantError> {
        model.validate().map_err(PlantError::Model)?;
        let stepper = match integrator {
            IntegratorChoice::Rk4 { substeps } => {
                if substeps == 0 {
                    return Err(PlantError::InvalidConfig("rk4 substeps must be >= 1"));
                }
                Stepper::Rk4 { substeps }
            }
            IntegratorChoice::Dopri5(cfg) => Stepper::Dopri5(Dopri5::new(cfg)?),
        };
        Ok(Plant {
            model: Box::new(model),
            ws: Box::new(AbaWorkspace::new()),
            stepper,
            period: 1.0 / DEFAULT_CONTROL_RATE_HZ,
            evaluations: 0,
        })
    }

    /// Set the control rate (Hz) used by [`Plant::tick`].
    pub fn with_control_rate(mut self, hz: f64) -> Result<Self, PlantError> {
        let dt = 1.0 / hz;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PlantError::InvalidStep { dt });
        }
        self.period = dt;
        Ok(self)
    }

    /// The control period, s.
    pub fn period(&self) -> f64 {
        self.period
    }

    pub fn model(&self) -> &Model<N> {
        &self.model
    }

    /// Calls of the forward dynamics so far, and the adaptive integrator's counters (if any).
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }
    pub fn adaptive_stats(&self) -> Option<IntegratorStats> {
        match &self.stepper {
            Stepper::Dopri5(d) => Some(d.stats),
            Stepper::Rk4 { .. } => None,
        }
    }

    /// Forget the adaptive integrator's remembered step (after a jump in the state).
    pub fn reset_integrator(&mut self) {
        if let Stepper::Dopri5(d) = &mut self.stepper {
            d.reset();
        }
    }

    /// Joint accelerations at state `x` under torque `u` (the ABA).
    pub fn acceleration(
        &mut self,
        x: &State<N>,
        u: &SVector<f64, N>,
    ) -> Result<SVector<f64, N>, PlantError> {
        self.evaluations += 1;
        aba(&self.model, &mut self.ws, &x.q, &x.qd, u)
    }

    /// Kinetic energy and momentum of state `x`.
    pub fn invariants(&mut self, x: &State<N>) -> Result<Invariants, PlantError> {
        invariants(&self.model, &mut self.ws, &x.q, &x.qd)
    }

    /// Advance one period `dt` with the torque `u` held constant (zero-order hold).
    pub fn step(
        &mut self,
        x: &State<N>,
        u: &SVector<f64, N>,
        dt: f64,
    ) -> Result<State<N>, PlantError> {
        if let Some(index) = u.iter().position(|v| !v.is_finite()) {
            return Err(PlantError::NonFinite {
                input: PlantInput::Tau,
                index,
            });
        }
        let u = *u;
        self.advance(0.0, x, dt, move |_, _| Ok(u))
    }

    /// [`Plant::step`] over the configured control period.
    pub fn tick(&mut self, x: &State<N>, u: &SVector<f64, N>) -> Result<State<N>, PlantError> {
        self.step(x, u, self.period)
    }

    /// Advance from (t0, x) over `dt`, recomputing the torque `control(t, x)` at every
    /// integrator stage.
    pub fn step_with<C>(
        &mut self,
        t0: f64,
        x: &State<N>,
        dt: f64,
        control: C,
    ) -> Result<State<N>, PlantError>
    where
        C: FnMut(f64, &State<N>) -> Result<SVector<f64, N>, PlantError>,
    {
        self.advance(t0, x, dt, control)
    }

    fn advance<C>(
        &mut self,
        t0: f64,
        x: &State<N>,
        dt: f64,
        mut control: C,
    ) -> Result<State<N>, PlantError>
    where
        C: FnMut(f64, &State<N>) -> Result<SVector<f64, N>, PlantError>,
    {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PlantError::InvalidStep { dt });
        }
        let Plant {
            model,
            ws,
            stepper,
            evaluations,
            ..
        } = self;
        let model: &Model<N> = model;
        let mut f = |t: f64, s: &State<N>| {
            *evaluations += 1;
            let u = control(t, s)?;
            aba(model, ws, &s.q, &s.qd, &u)
        };
        match stepper {
            Stepper::Rk4 { substeps } => rk4(&mut f, t0, x, t0 + dt, *substeps),
            Stepper::Dopri5(d) => d.integrate(&mut f, t0, x, t0 + dt),
        }
    }
}
