//! A scenario file as the processor-in-the-loop image flies it: the C configuration the `Arm`
//! frame carries (checked to give the image exactly the controller configuration the
//! simulator builds from the same file), the plant, and the in-process two-rate reference run.

use crate::link::LinkConfig;
use crate::pil::plant::stacked;
use crate::{
    controller_config, Sms20Config, SMS20_DOF, SMS20_LAW_FINITE_TIME_SDRE, SMS20_LAW_INFINITE_SDRE,
    SMS20_LAW_LQR, SMS20_STATES,
};
use controller::models::SMS20;
use controller::JointKind;
use nalgebra::SVector;
use plant_sim::integrate::State;
use plant_sim::plant::Plant;
use plant_sim::run::{build_models, build_plant, command_options};
use plant_sim::scenario::{LawChoice, Scenario};
use plant_sim::two_rate::{Schedule, TwoRateLaw};
use std::path::Path;

/// A scenario the image can fly.
pub struct PilScenario {
    pub scenario: Scenario,
    pub config: LinkConfig,
    pub target_q: [f64; SMS20_DOF],
}

impl PilScenario {
    /// Load `path`; refuse what the image's configuration cannot carry.
    pub fn load(path: &Path) -> Result<PilScenario, String> {
        let revolute: Vec<bool> = SMS20
            .joints
            .iter()
            .map(|j| j.kind == JointKind::Revolute)
            .collect();
        let s = Scenario::load(path, &revolute).map_err(|e| e.to_string())?;
        let refuse = |why: &str| Err(format!("{}: {why}", path.display()));
        let law = match s.law {
            LawChoice::FiniteTimeSdre => SMS20_LAW_FINITE_TIME_SDRE,
            LawChoice::InfiniteSdre => SMS20_LAW_INFINITE_SDRE,
            LawChoice::Lqr => SMS20_LAW_LQR,
            LawChoice::OpenLoopFl => {
                return refuse("open_loop_fl is an open-loop test, not a flight law")
            }
        };
        if s.model.is_some() {
            return refuse("model: the image flies the built-in 20-DoF robot only");
        }
        if s.max_abs_u.is_some() {
            return refuse("max_abs_u: the image's law does not clamp its command");
        }
        let one = |v: f64| v == 1.0;
        if !(one(s.controller_model.base_mass_scale) && one(s.controller_model.base_inertia_scale))
        {
            return refuse("controller.model: the image's model is the built-in robot's");
        }
        let c = Sms20Config {
            q: to_array(&s.q)?,
            r: to_array(&s.r)?,
            f: to_array(&s.f)?,
            tf: s.tf,
            max_gain_age_s: s.max_gain_age_s,
            q_ref: to_array(&s.q_ref)?,
            law,
        };
        let (image, _) = controller_config(&c).map_err(|e| format!("{}: {e:?}", path.display()))?;
        let sim = plant_sim::run::controller_config::<SMS20_DOF, SMS20_STATES>(&s);
        if image != sim {
            return refuse("controller: the image's configuration would differ from the simulator's (Coriolis factorisation or solver options)");
        }
        Ok(PilScenario {
            target_q: to_array(&s.q_ref)?,
            config: LinkConfig::from(&c),
            scenario: s,
        })
    }

    pub fn rate_hz(&self) -> f64 {
        self.scenario.control_rate_hz
    }

    /// The plant and its initial state.
    pub fn plant(&self) -> Result<(Plant<SMS20_DOF>, State<SMS20_DOF>), String> {
        let (plant_model, _) = build_models(&SMS20, &self.scenario)?;
        let plant = build_plant(plant_model, &self.scenario)?;
        let x0 = State::new(
            SVector::from_column_slice(&self.scenario.q0),
            SVector::from_column_slice(&self.scenario.qd0),
        );
        Ok((plant, x0))
    }

    /// The in-process two-rate law (`plant_sim::two_rate`: a snapshot every `period` ticks, 0
    /// counting as 1, its gain applied `latency` ticks later) flown for `ticks` ticks, armed as
    /// the image is: the states of every tick.
    pub fn two_rate_reference(
        &self,
        period: u64,
        latency: u64,
        ticks: u64,
    ) -> Result<Vec<[f64; SMS20_STATES]>, String> {
        let (_, ctrl_model) = build_models(&SMS20, &self.scenario)?;
        let config = plant_sim::run::controller_config::<SMS20_DOF, SMS20_STATES>(&self.scenario);
        let period = std::num::NonZeroU64::new(period).unwrap_or(std::num::NonZeroU64::MIN);
        let schedule = Schedule::new(period, latency);
        let mut law = TwoRateLaw::<SMS20_DOF, SMS20_STATES, 80>::new(
            ctrl_model,
            config,
            command_options(&self.scenario),
            schedule,
        )?;
        let (mut plant, mut x) = self.plant()?;
        let dt = plant.period();
        law.arm(0.0, &x)
            .map_err(|e| format!("reference arming: {e:?}"))?;
        let mut out = Vec::with_capacity(ticks as usize + 1);
        let mut u = SVector::<f64, SMS20_DOF>::zeros();
        for k in 0..ticks {
            out.push(stacked(&x));
            law.step(k as f64 * dt, &x, &mut u);
            x = plant
                .step(&x, &u, dt)
                .map_err(|e| format!("reference plant at tick {k}: {e}"))?;
        }
        out.push(stacked(&x));
        Ok(out)
    }
}

/// One gain solve as the image flew it: the tick of its snapshot, the first tick whose command
/// could use its outcome, and whether it published a gain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Delivery {
    pub snapshot_tick: u64,
    pub available_tick: u64,
    pub published: bool,
}

impl PilScenario {
    /// The two-task law in one thread with the image's own schedule: each solve of `schedule`
    /// solved from the state of its snapshot tick and handed to the command law at its
    /// available tick (a failure noted there), the controller's pieces as the image runs them
    /// (`GainSolver`, `CommandLaw`), armed as the image is. With the same arithmetic on the
    /// target and the host, this is the image's trajectory exactly. The states of every tick.
    pub fn schedule_reference(
        &self,
        schedule: &[Delivery],
        ticks: u64,
    ) -> Result<Vec<[f64; SMS20_STATES]>, String> {
        use controller::control::arming;
        use controller::control::command::CommandLaw;
        use controller::control::gain::Stamp;
        use controller::control::gain_solver::GainSolver;
        let (_, ctrl_model) = build_models(&SMS20, &self.scenario)?;
        let config = plant_sim::run::controller_config::<SMS20_DOF, SMS20_STATES>(&self.scenario);
        let mut solver = Box::new(
            GainSolver::<SMS20_DOF, SMS20_STATES, 80>::new(ctrl_model, config)
                .map_err(|e| format!("reference: {e:?}"))?,
        );
        let mut law = CommandLaw::<SMS20_DOF, SMS20_STATES>::new(command_options(&self.scenario))
            .map_err(|e| format!("reference: {e:?}"))?;
        let (mut plant, mut x) = self.plant()?;
        let dt = plant.period();
        let xs = |x: &[f64; SMS20_STATES]| {
            State::<SMS20_DOF>::from_vector(&SVector::<f64, SMS20_STATES>::from(*x))
        };
        // As the image arms (`sms20_two_task_arm`); a failure leaves what it got, as there.
        if let Ok(state) = x.check(Stamp { tick: 0, t: 0.0 }) {
            let _ = arming::arm(&mut solver, &mut law, state);
        }
        let mut states: Vec<[f64; SMS20_STATES]> = Vec::with_capacity(ticks as usize + 1);
        let mut next = 0;
        let mut u = SVector::<f64, SMS20_DOF>::zeros();
        for k in 0..ticks {
            let xk = stacked(&x);
            states.push(xk);
            while let Some(d) = schedule.get(next).filter(|d| d.available_tick <= k) {
                next += 1;
                let s = d.snapshot_tick as usize;
                let snap = states.get(s).ok_or("a snapshot after its delivery")?;
                let at = Stamp {
                    tick: d.snapshot_tick,
                    t: d.snapshot_tick as f64 * dt,
                };
                // A failed solve of the image left the solver as it was (its state check failed
                // first): it is only noted here.
                let snap = xs(snap);
                let solved =
                    d.published && snap.check(at).and_then(|state| solver.solve(state)).is_ok();
                match solver.gain().filter(|_| solved) {
                    Some(g) => law.accept(g),
                    None => law.note_failed_solve(),
                }
            }
            let now = Stamp {
                tick: k,
                t: k as f64 * dt,
            };
            let _ = match x.check(now) {
                Ok(state) => law.command(state, &mut u),
                Err(e) => law.safe_command(now, e, &mut u),
            };
            x = plant
                .step(&x, &u, dt)
                .map_err(|e| format!("reference plant at tick {k}: {e}"))?;
        }
        states.push(stacked(&x));
        Ok(states)
    }
}

fn to_array<const K: usize>(v: &[f64]) -> Result<[f64; K], String> {
    v.try_into()
        .map_err(|_| format!("a vector of {} entries where {K} were due", v.len()))
}

/// max_i |q_i - q_ref_i|.
pub fn max_abs_q_error(x: &[f64; SMS20_STATES], q_ref: &[f64; SMS20_DOF]) -> f64 {
    (0..SMS20_DOF)
        .map(|i| (x[i] - q_ref[i]).abs())
        .fold(0.0, f64::max)
}
