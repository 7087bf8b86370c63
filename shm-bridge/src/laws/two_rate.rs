//! The in-process reference of a two-task rehearsal: the simulator's one two-rate law
//! (`plant_sim::two_rate::TwoRateLaw`, the type `sms-sim run` runs with a gain period), behind
//! the bridge's [`FlightLaw`] seam. Nothing of the schedule is written here: a snapshot every P
//! ticks, its gain applied from L ticks later ([`Schedule`]), which is how the real gain task
//! ([`crate::laws::two_task`]) works too: it takes the newest state, solves for as long as the
//! solve takes, and publishes. P and L come from the rehearsal's gain record
//! ([`crate::report::two_rate_of`]).

use crate::laws::seams::{clamp_command, ArmingError, FlightLaw};
use crate::laws::two_task::command_health;
use crate::messages::{Health, DOF};
use controller::control::health::CommandHealth;
use controller::State;
use nalgebra::SVector;
use plant_sim::two_rate::{Schedule, TwoRateLaw};

/// The robot's two-rate law: 20 joints, 40 states.
pub type RobotTwoRateLaw = TwoRateLaw<DOF, { 2 * DOF }, { 4 * DOF }>;

/// The two-rate law of a scenario (built by [`crate::laws::scenario`]), the command clamped to
/// the scenario's `max_abs_u` as `sms-sim run` clamps it.
pub struct TwoRateReference {
    /// On the heap: the law holds the command's gains inline.
    law: Box<RobotTwoRateLaw>,
    max_abs_u: Option<[f64; DOF]>,
}

impl TwoRateReference {
    pub fn new(law: Box<RobotTwoRateLaw>, max_abs_u: Option<[f64; DOF]>) -> TwoRateReference {
        TwoRateReference { law, max_abs_u }
    }

    pub fn schedule(&self) -> Schedule {
        self.law.schedule()
    }
}

impl FlightLaw for TwoRateReference {
    /// Arming on the initial state before the clock runs, as the two-task law (the controller's
    /// one arming: the LQR fallback and the cold solve of that state, the gain of the first L
    /// ticks).
    fn prepare(&mut self, t: f64, q: &[f64; DOF], qd: &[f64; DOF]) -> Result<(), ArmingError> {
        self.law
            .arm(t, &State::from_arrays(q, qd))
            .map(|_| ())
            .map_err(ArmingError::Controller)
    }

    fn step(&mut self, t: f64, q: &[f64; DOF], qd: &[f64; DOF], u: &mut [f64; DOF]) -> Health {
        let mut uv = SVector::<f64, DOF>::zeros();
        let h = self.law.step(t, &State::from_arrays(q, qd), &mut uv);
        u.copy_from_slice(uv.as_slice());
        clamp_command(u, self.max_abs_u.as_ref());
        // The bridge's health word says what the two-task law's says: the gain's mode, source
        // and age (the solve's figures stay in the simulator's health).
        let command = CommandHealth {
            mode: h.mode,
            source: h.source,
            gain_age: h.gain_age,
            error: h.error,
            compensation: h.compensation,
        };
        command_health(&command, h.time_to_go)
    }
}
