//! The two seams of the bridge, the plant it simulates and the flight law it runs, and the
//! bridge's rules at them: the state guard in front of every law step ([`guarded_step`]) and the
//! plant's command when it has no valid one ([`SafeCommand`]).
//!
//! The bridge knows nothing of the robot: `sms-plant` drives a [`PlantModel`], `sms-flight` drives
//! a [`FlightLaw`] through [`guarded_step`], and the in-process reference
//! ([`crate::in_process`]) drives the same two objects through the same calls, which is what
//! makes "bridge trajectory equals in-process trajectory" a bitwise property when no deadline is
//! missed.

use crate::messages::{all_finite, health, Health, DOF};
use controller::control::arming::ArmError;

/// The simulated plant: it owns its state and advances it under a zero-order-held input.
pub trait PlantModel {
    /// Current generalized positions and velocities.
    fn state(&self) -> ([f64; DOF], [f64; DOF]);
    /// Advances the state by `dt` seconds with the generalized force `u` held constant.
    /// An error stops the rehearsal (the plant publishes a final state flagged `PLANT_FAULT`).
    fn advance(&mut self, u: &[f64; DOF], dt: f64) -> Result<(), PlantError>;
}

/// Arming failed at the initial state.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArmingError {
    /// The controller's one arming (`arming::arm`) says which stage (the state, the LQR
    /// fallback, the first gain).
    #[error("arming at the initial state: {0:?}")]
    Controller(ArmError),
    /// The flight image on an emulated processor (`laws::pil`) did not boot or arm: its link's
    /// message, or the image's arming status.
    #[error("{0}")]
    FlightImage(String),
}

/// A plant step that could not be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// A non-finite command or a step that is not a positive finite time.
    #[error("{plant}: bad input (dt = {dt})")]
    BadInput { plant: &'static str, dt: f64 },
    /// The simulator's own plant refused the step (its message: integrator, dynamics).
    #[error("{0}")]
    Simulator(String),
}

/// One step of the flight law: state in, generalized forces and health out.
pub trait FlightLaw {
    /// Computes `u` for the state `(q, qd)` at simulated time `t`. `u` arrives zeroed. A law that
    /// cannot produce a command sets `health::COMMAND_INVALID` (or `health::LAW_ERROR`) in the
    /// returned flags; the bridge then withholds `u` and the plant applies its safe command.
    fn step(&mut self, t: f64, q: &[f64; DOF], qd: &[f64; DOF], u: &mut [f64; DOF]) -> Health;

    /// Arming: get ready to fly from the initial state (for example solve the cold start) before
    /// the clock starts, so that the first tick is as fast as the others. Called once, on the
    /// arming state, by `sms-flight` and by the in-process reference alike; the default does
    /// nothing. An error says why arming failed; the law still flies (each caller reports it).
    fn prepare(&mut self, _t: f64, _q: &[f64; DOF], _qd: &[f64; DOF]) -> Result<(), ArmingError> {
        Ok(())
    }

    /// The end of the run: stop any task the law runs beside the command and say what it
    /// recorded (`Some` only for the two-task law, [`crate::laws::two_task::TwoTaskLaw`]).
    fn finish(&mut self) -> Option<crate::records::GainTaskStats> {
        None
    }
}

/// Range a state must be in before a law sees it (absolute value per coordinate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateLimits {
    /// Largest accepted |q_i|.
    pub q_abs_max: [f64; DOF],
    /// Largest accepted |qd_i|.
    pub qd_abs_max: [f64; DOF],
}

impl StateLimits {
    /// The same bound for every position and every velocity.
    pub fn uniform(q_abs_max: f64, qd_abs_max: f64) -> Self {
        StateLimits {
            q_abs_max: [q_abs_max; DOF],
            qd_abs_max: [qd_abs_max; DOF],
        }
    }
}

/// Runs the law on a state after checking it, and checks what the law returns.
///
/// * a non-finite `t`, `q` or `qd` -> no law call, `COMMAND_INVALID | STATE_NONFINITE`;
/// * a coordinate outside `limits` -> no law call, `COMMAND_INVALID | STATE_OUT_OF_RANGE`;
/// * a non-finite `u` from the law -> `u` zeroed, `COMMAND_INVALID | COMMAND_NONFINITE`;
/// * `LAW_ERROR` from the law -> `COMMAND_INVALID` added.
///
/// `u` is zeroed whenever the command is invalid, so nothing computed from a bad state leaves.
pub fn guarded_step(
    law: &mut dyn FlightLaw,
    limits: &StateLimits,
    t: f64,
    q: &[f64; DOF],
    qd: &[f64; DOF],
    u: &mut [f64; DOF],
) -> Health {
    *u = [0.0; DOF];
    if !t.is_finite() || !all_finite(q) || !all_finite(qd) {
        return Health::invalid(health::STATE_NONFINITE);
    }
    let in_range = (0..DOF).all(|i| q[i].abs() <= limits.q_abs_max[i])
        && (0..DOF).all(|i| qd[i].abs() <= limits.qd_abs_max[i]);
    if !in_range {
        return Health::invalid(health::STATE_OUT_OF_RANGE);
    }
    let mut h = law.step(t, q, qd, u);
    if !all_finite(u) {
        h.flags |= health::COMMAND_INVALID | health::COMMAND_NONFINITE;
    }
    if h.flags & health::LAW_ERROR != 0 {
        h.flags |= health::COMMAND_INVALID;
    }
    if !h.command_valid() {
        *u = [0.0; DOF];
    }
    h
}

/// A scenario's actuator limit on a law's command: each |u_i| at most `max_abs_u[i]` (`None`:
/// no limit), as `sms-sim run` clamps it; the one clamp of the scenario's laws.
pub fn clamp_command(u: &mut [f64; DOF], max_abs_u: Option<&[f64; DOF]>) {
    if let Some(lim) = max_abs_u {
        for (u, lim) in u.iter_mut().zip(lim) {
            *u = u.clamp(-lim, *lim);
        }
    }
}

/// What the plant applies when it has no valid command for a step.
#[derive(Debug, Clone, PartialEq)]
pub enum SafeCommand {
    /// Zero generalized force (free drift).
    Zero,
    /// Keep the last valid command (zero if there was none).
    HoldLast,
    /// A configured holding force.
    Fixed([f64; DOF]),
}

impl SafeCommand {
    /// The command to apply, given the last valid one.
    pub fn command(&self, last_valid: Option<&[f64; DOF]>) -> [f64; DOF] {
        match self {
            SafeCommand::Zero => [0.0; DOF],
            SafeCommand::HoldLast => last_valid.copied().unwrap_or([0.0; DOF]),
            SafeCommand::Fixed(v) => *v,
        }
    }

    /// Parses `zero`, `hold-last` or 20 comma-separated numbers.
    pub fn parse(s: &str) -> Result<SafeCommand, SafeCommandError> {
        match s {
            "zero" => Ok(SafeCommand::Zero),
            "hold-last" => Ok(SafeCommand::HoldLast),
            _ => {
                let v: Result<Vec<f64>, _> =
                    s.split(',').map(|x| x.trim().parse::<f64>()).collect();
                match v {
                    Ok(v) if v.len() == DOF && all_finite(&v) => {
                        let mut a = [0.0; DOF];
                        a.copy_from_slice(&v);
                        Ok(SafeCommand::Fixed(a))
                    }
                    _ => Err(SafeCommandError(s.to_string())),
                }
            }
        }
    }

    /// The command-line spelling of this safe command.
    pub fn to_arg(&self) -> String {
        match self {
            SafeCommand::Zero => "zero".into(),
            SafeCommand::HoldLast => "hold-last".into(),
            SafeCommand::Fixed(v) => v
                .iter()
                .map(|x| format!("{x:?}"))
                .collect::<Vec<_>>()
                .join(","),
        }
    }
}

/// A `--safe` value that is none of the three forms.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("--safe: expected `zero`, `hold-last` or {DOF} finite comma-separated numbers, got `{0}`")]
pub struct SafeCommandError(pub String);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::demo::PdLaw;

    struct NanLaw;
    impl FlightLaw for NanLaw {
        fn step(
            &mut self,
            _t: f64,
            _q: &[f64; DOF],
            _qd: &[f64; DOF],
            u: &mut [f64; DOF],
        ) -> Health {
            u[3] = f64::NAN;
            Health::NOMINAL
        }
    }

    #[test]
    fn guard_rejects_bad_states_and_bad_commands() {
        let limits = StateLimits::uniform(1.0, 1.0);
        let mut law = PdLaw { kp: 1.0, kd: 1.0 };
        let mut u = [7.0; DOF];
        let mut q = [0.1; DOF];
        let qd = [0.0; DOF];
        let h = guarded_step(&mut law, &limits, 0.0, &q, &qd, &mut u);
        assert!(h.command_valid());
        assert_eq!(u[0], -0.1);
        q[5] = f64::NAN;
        let h = guarded_step(&mut law, &limits, 0.0, &q, &qd, &mut u);
        assert_eq!(h.flags, health::COMMAND_INVALID | health::STATE_NONFINITE);
        assert_eq!(u, [0.0; DOF]);
        q[5] = 2.0;
        let h = guarded_step(&mut law, &limits, 0.0, &q, &qd, &mut u);
        assert_eq!(
            h.flags,
            health::COMMAND_INVALID | health::STATE_OUT_OF_RANGE
        );
        q[5] = 0.0;
        let h = guarded_step(&mut law, &limits, f64::INFINITY, &q, &qd, &mut u);
        assert!(!h.command_valid());
        let h = guarded_step(&mut NanLaw, &limits, 0.0, &q, &qd, &mut u);
        assert_eq!(h.flags, health::COMMAND_INVALID | health::COMMAND_NONFINITE);
        assert_eq!(u, [0.0; DOF]);
    }

    #[test]
    fn safe_command_parses() {
        assert_eq!(SafeCommand::parse("zero").unwrap(), SafeCommand::Zero);
        assert_eq!(
            SafeCommand::parse("hold-last").unwrap(),
            SafeCommand::HoldLast
        );
        let s = vec!["0.5"; DOF].join(",");
        assert_eq!(
            SafeCommand::parse(&s).unwrap(),
            SafeCommand::Fixed([0.5; DOF])
        );
        assert_eq!(
            SafeCommand::parse("1,2").unwrap_err().to_string(),
            "--safe: expected `zero`, `hold-last` or 20 finite comma-separated numbers, got `1,2`"
        );
        let f = SafeCommand::Fixed([0.25; DOF]);
        assert_eq!(SafeCommand::parse(&f.to_arg()).unwrap(), f);
        assert_eq!(SafeCommand::HoldLast.command(Some(&[1.0; DOF])), [1.0; DOF]);
    }
}
