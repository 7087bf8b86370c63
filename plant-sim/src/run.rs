//! One closed-loop (or open-loop) run of a scenario, in process: the controller crate's step at
//! the control rate, the plant's ABA + integrator with zero-order hold in between; at every
//! step of a regulator, the paper's controllability and observability check (section 4.1) on
//! the SDC pair of the state ([`crate::pbh`]).

use crate::actuators::{Actuators, SaturationRecord};
use crate::integrate::State;
use crate::pbh::{pbh_margins, PbhError, PbhMargins};
use crate::plant::{IntegratorChoice, Plant};
use crate::scenario::{GainSchedule, Integrator, LawChoice, Scenario};
use crate::sensors::Sensors;
use crate::setup::{Readback, RunSetup};
use crate::two_rate::{Schedule, TwoRateLaw};
use controller::control::command::CommandOptions;
use controller::dynamics::coriolis::coriolis_vector;
use controller::dynamics::crba::crba;
use controller::dynamics::sdc::{sdc, Sdc};
use controller::linalg::CareOptions;
use controller::regulator::{Config, Controller, Health, Law};
use controller::{CoriolisChoice, Data, Model};
use nalgebra::{DMatrix, DVector, SVector};
use std::num::NonZeroU64;
use std::time::Instant;

/// One recorded control period.
#[derive(Clone, Debug)]
pub struct Sample<const N: usize> {
    pub t: f64,
    pub q: SVector<f64, N>,
    pub qd: SVector<f64, N>,
    /// Command applied over [t, t + dt).
    pub u: SVector<f64, N>,
    /// Plant acceleration at t under u (the ABA).
    pub qdd: SVector<f64, N>,
    pub health: Option<Health>,
    /// Wall time of the control computation, us.
    pub step_us: f64,
    /// The PBH test of the controller's SDC pair at this state (`None` for the open-loop
    /// test, which has no SDRE to check, and when the run does not check: [`MarginCheck`]).
    pub pbh: Option<Result<PbhMargins, PbhError>>,
    /// What the controller read (`None`: the true state `q`, `qd`; `[sensors]` off).
    pub measured: Option<State<N>>,
    /// The controller's command when `[actuators]` is on (`u` is then the force delivered at
    /// t); `None`: `u` is the command (after the `[limits]` clamp).
    pub command: Option<SVector<f64, N>>,
}

/// A finished (or stopped) run.
pub struct RunResult<const N: usize> {
    pub samples: Vec<Sample<N>>,
    /// Final state at t = duration.
    pub final_q: SVector<f64, N>,
    pub final_qd: SVector<f64, N>,
    pub q_ref: SVector<f64, N>,
    /// When the gain was solved (the scenario's `gain_period_ticks`, `gain_latency_ticks`).
    pub gain_schedule: GainSchedule,
    /// Set when the run stopped early; everything up to the failure is kept.
    pub failure: Option<String>,
}

/// Apply the scenario's overrides to a copy of `base`.
pub fn build_models<const N: usize>(
    base: &Model<N>,
    s: &Scenario,
) -> Result<(Model<N>, Model<N>), String> {
    let mut plant = *base;
    s.plant_model
        .apply(&mut plant)
        .map_err(|e| format!("plant.model.{e}"))?;
    let mut ctrl = *base;
    s.controller_model
        .apply(&mut ctrl)
        .map_err(|e| format!("controller.model.{e}"))?;
    Ok((plant, ctrl))
}

/// The scenario's plant (integrator and rate) on `model`.
pub fn build_plant<const N: usize>(model: Model<N>, s: &Scenario) -> Result<Plant<N>, String> {
    let integrator = match s.integrator {
        Integrator::Rk4 { substeps } => IntegratorChoice::Rk4 { substeps },
        Integrator::Dopri5 { rtol, atol } => {
            IntegratorChoice::Dopri5(crate::integrate::Dopri5Config {
                rtol,
                atol,
                ..Default::default()
            })
        }
    };
    Plant::new(model, integrator)
        .and_then(|p| p.with_control_rate(s.control_rate_hz))
        .map_err(|e| format!("plant: {e}"))
}

fn vec_n<const N: usize>(v: &[f64]) -> SVector<f64, N> {
    SVector::from_column_slice(v)
}

/// The regulator configuration of a scenario (`NX = 2 N`).
pub fn controller_config<const N: usize, const NX: usize>(s: &Scenario) -> Config<N, NX> {
    let mut x_ref = SVector::<f64, NX>::zeros();
    for i in 0..N {
        x_ref[i] = s.q_ref[i];
    }
    Config {
        law: match s.law {
            LawChoice::FiniteTimeSdre | LawChoice::OpenLoopFl => Law::FiniteTimeSdre,
            LawChoice::InfiniteSdre => Law::InfiniteSdre,
            LawChoice::Lqr => Law::Lqr,
        },
        q: SVector::from_column_slice(&s.q),
        r: SVector::from_column_slice(&s.r),
        f: SVector::from_column_slice(&s.f),
        tf: s.tf,
        x_ref,
        coriolis: if s.christoffel {
            CoriolisChoice::Christoffel
        } else {
            CoriolisChoice::PseudoInverse
        },
        care: CareOptions::default(),
    }
}

/// The paper's check of section 4.1 at every step: the PBH test of the SDC pair (A(x), B(x)) the
/// controller solves (its model and Coriolis factorisation) and of (A(x), Q^1/2) with the
/// scenario's weight ([`crate::pbh`]).
struct SdcMonitor<const N: usize, const NX: usize> {
    model: Model<N>,
    data: Box<Data<N>>,
    sdc: Box<Sdc<N, NX>>,
    coriolis: CoriolisChoice,
    /// Q^1/2 (Q diagonal: its Cholesky factor, the paper's Condition 2).
    c: DMatrix<f64>,
}

impl<const N: usize, const NX: usize> SdcMonitor<N, NX> {
    fn new(model: Model<N>, s: &Scenario) -> Self {
        let cfg = controller_config::<N, NX>(s);
        SdcMonitor {
            model,
            data: Box::new(Data::new()),
            sdc: Box::new(Sdc::new()),
            coriolis: cfg.coriolis,
            c: DMatrix::from_diagonal(&DVector::from_iterator(
                NX,
                cfg.q.iter().map(|v| v.max(0.0).sqrt()),
            )),
        }
    }

    fn check(&mut self, x: &State<N>) -> Result<PbhMargins, PbhError> {
        sdc(
            &self.model,
            &mut self.data,
            &mut self.sdc,
            &x.q,
            &x.qd,
            self.coriolis,
        )
        .map_err(|e| PbhError::Sdc(e.to_string()))?;
        let a = DMatrix::from_column_slice(NX, NX, self.sdc.a.as_slice());
        let b = DMatrix::from_column_slice(NX, N, self.sdc.b.as_slice());
        pbh_margins(&a, &b, &self.c)
    }
}

/// The rest-to-rest acceleration profile of the open-loop test (section 5.1).
pub fn open_loop_qdd<const N: usize>(
    theta: &SVector<f64, N>,
    horizon: f64,
    t: f64,
) -> SVector<f64, N> {
    if t < horizon {
        theta * (6.0 * (horizon - 2.0 * t) / horizon.powi(3))
    } else {
        SVector::zeros()
    }
}

/// The command (and the regulator's health, for closed-loop laws) at time t and state x.
type ControlLaw<const N: usize> =
    Box<dyn FnMut(f64, &State<N>) -> Result<(SVector<f64, N>, Option<Health>), String>>;

/// Whether a run checks the paper's section 4.1 conditions at every step ([`crate::pbh`]; the
/// test costs about as much as the control step itself, so runs that only want the trajectory
/// leave it off).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MarginCheck {
    /// The PBH test of the SDC pair at every step of a regulator (`Sample::pbh`).
    EveryStep,
    /// No test (`Sample::pbh` is `None`).
    Off,
}

/// Run scenario `s` on the base model, without the margin check ([`run_with`]).
/// `progress(k, n)` is called every control period.
pub fn run<const N: usize, const NX: usize, const NH: usize>(
    base: &Model<N>,
    s: &Scenario,
    progress: impl FnMut(usize, usize),
) -> Result<RunResult<N>, String> {
    run_with::<N, NX, NH>(base, s, MarginCheck::Off, progress)
}

/// Where a run's samples go, one per control period as it is computed: kept in memory
/// ([`run_with`]) or folded into a campaign run's summary and streamed to disk. An error stops
/// the run there (a bound left): it becomes the run's failure.
pub trait SampleSink<const N: usize> {
    fn record(&mut self, sample: Sample<N>) -> Result<(), String>;
}

impl<const N: usize> SampleSink<N> for Vec<Sample<N>> {
    fn record(&mut self, sample: Sample<N>) -> Result<(), String> {
        self.push(sample);
        Ok(())
    }
}

/// Wall time a run spent in each part, s (not part of any result: a measurement).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunCost {
    pub controller_s: f64,
    pub plant_s: f64,
    /// Recording: the sink (summary, trajectory written as the run goes).
    pub record_s: f64,
}

/// How a streamed run ended.
pub struct RunEnd<const N: usize> {
    pub final_q: SVector<f64, N>,
    pub final_qd: SVector<f64, N>,
    pub steps_run: usize,
    pub failure: Option<String>,
    /// What the run built, read back from it.
    pub readback: Readback<N>,
    /// The actuators' saturation (`None` without `[actuators]`).
    pub saturation: Option<SaturationRecord>,
    pub cost: RunCost,
}

/// Run scenario `s` on the base model, with the margin check `check` (`sms-sim run`: every
/// step). `progress(k, n)` is called every control period.
pub fn run_with<const N: usize, const NX: usize, const NH: usize>(
    base: &Model<N>,
    s: &Scenario,
    check: MarginCheck,
    progress: impl FnMut(usize, usize),
) -> Result<RunResult<N>, String> {
    let setup = RunSetup::nominal(base, s)?;
    let steps = (s.duration * s.control_rate_hz).round() as usize;
    let mut samples = Vec::with_capacity(steps + 1);
    let end = run_streamed::<N, NX, NH>(&setup, check, &mut samples, progress)?;
    Ok(RunResult {
        samples,
        final_q: end.final_q,
        final_qd: end.final_qd,
        q_ref: end.readback.q_ref,
        gain_schedule: end.readback.schedule,
        failure: end.failure,
    })
}

/// Run `setup`, handing every sample to `sink` as it is computed: the plant integrates the
/// true state; the controller reads it through the sensors (if any) and its command reaches
/// the plant through the actuators (if any, else the `[limits]` clamp). Errors before the
/// first step are configuration errors; later ones end the run with its failure.
pub fn run_streamed<const N: usize, const NX: usize, const NH: usize>(
    setup: &RunSetup<N>,
    check: MarginCheck,
    sink: &mut impl SampleSink<N>,
    mut progress: impl FnMut(usize, usize),
) -> Result<RunEnd<N>, String> {
    let s = &setup.scenario;
    let ctrl_model = setup.ctrl_model;
    let mut plant = build_plant(setup.plant_model, s)?;
    let dt = 1.0 / s.control_rate_hz;
    let steps = (s.duration * s.control_rate_hz).round() as usize;
    let q_ref = vec_n::<N>(&s.q_ref);
    let mut x = State::new(vec_n::<N>(&s.q0), vec_n::<N>(&s.qd0));
    let x0 = x;
    let limits = s.max_abs_u.as_ref().map(|v| vec_n::<N>(v));
    let mut actuators = setup.actuators.as_ref().map(Actuators::<N>::new);
    let mut sensors = setup
        .sensors
        .clone()
        .map(|c| Sensors::<N>::new(c, &x, setup.seed));
    // The first reading arms the law (what the flight computer sees before its clock starts).
    let mut reading = sensors.as_mut().map(|m| m.measure(&x));
    let mut failure = None;
    let mut cost = RunCost::default();

    // The open-loop test moves every coordinate by theta over the horizon (section 5.1).
    let theta = q_ref - vec_n::<N>(&s.q0);
    let fl_model = ctrl_model;
    let (mut law, law_readback) =
        control_law::<N, NX, NH>(s, ctrl_model, reading.as_ref().unwrap_or(&x), theta)?;

    let fl_recompute = s.law == LawChoice::OpenLoopFl && s.open_loop_recompute;
    let mut fl_data = Box::new(Data::<N>::new());
    let checked = check == MarginCheck::EveryStep && s.law != LawChoice::OpenLoopFl;
    let mut monitor = checked.then(|| SdcMonitor::<N, NX>::new(ctrl_model, s));
    let mut steps_run = 0;
    for k in 0..steps {
        let t = k as f64 * dt;
        if k > 0 {
            reading = sensors.as_mut().map(|m| m.measure(&x));
        }
        let sensed = reading.as_ref().unwrap_or(&x);
        let started = Instant::now();
        let (mut u, health) = match law(t, sensed) {
            Ok(v) => v,
            Err(e) => {
                failure = Some(format!("t = {t:.3} s: control law: {e}"));
                break;
            }
        };
        let step_us = started.elapsed().as_secs_f64() * 1e6;
        cost.controller_s += step_us * 1e-6;
        let plant_started = Instant::now();
        if let Some(lim) = &limits {
            for i in 0..N {
                u[i] = u[i].clamp(-lim[i], lim[i]);
            }
        }
        let command = u;
        let mut clipped = [false; N];
        if let Some(a) = &actuators {
            u = a.period(&command).force(0.0, &mut clipped);
        }
        let qdd = match plant.acceleration(&x, &u) {
            Ok(a) => a,
            Err(e) => {
                failure = Some(format!("t = {t:.3} s: plant: {e}"));
                break;
            }
        };
        cost.plant_s += plant_started.elapsed().as_secs_f64();
        let record_started = Instant::now();
        let recorded = sink.record(Sample {
            t,
            q: x.q,
            qd: x.qd,
            u,
            qdd,
            health,
            step_us,
            pbh: monitor.as_mut().map(|m| m.check(&x)),
            measured: reading,
            command: actuators.is_some().then_some(command),
        });
        cost.record_s += record_started.elapsed().as_secs_f64();
        if let Err(e) = recorded {
            failure = Some(format!("t = {t:.3} s: {e}"));
            break;
        }
        let plant_started = Instant::now();
        let next = if fl_recompute {
            let (ctrl_model, data) = (&fl_model, &mut fl_data);
            let horizon = s.open_loop_horizon;
            plant.step_with(t, &x, dt, |ts, xs| {
                fl_torque(ctrl_model, data, xs, &open_loop_qdd(&theta, horizon, ts))
                    .map_err(crate::plant::PlantError::Control)
            })
        } else if let Some(a) = actuators.as_mut().filter(|a| a.lags()) {
            let period = a.period(&command);
            plant.step_with(t, &x, dt, |ts, _| Ok(period.force(ts - t, &mut clipped)))
        } else {
            plant.step(&x, &u, dt)
        };
        if let Some(a) = actuators.as_mut() {
            a.finish_period(k as u64, &command, dt, &clipped);
        }
        cost.plant_s += plant_started.elapsed().as_secs_f64();
        match next {
            Ok(n) => x = n,
            Err(e) => {
                failure = Some(format!("t = {t:.3} s: plant: {e}"));
                break;
            }
        }
        steps_run = k + 1;
        progress(k + 1, steps);
    }
    Ok(RunEnd {
        final_q: x.q,
        final_qd: x.qd,
        steps_run,
        failure,
        readback: Readback {
            plant_model: Box::new(*plant.model()),
            x0,
            q_ref: law_readback.q_ref,
            schedule: law_readback.schedule,
            actuators: actuators.as_ref().map(Actuators::settings),
            sensors: sensors.as_ref().map(|m| m.settings().clone()),
        },
        saturation: actuators.map(|a| a.saturation().clone()),
        cost,
    })
}

/// What the control law was built with, read back from it.
struct LawReadback<const N: usize> {
    q_ref: SVector<f64, N>,
    schedule: GainSchedule,
}

/// The scenario's control law on the controller's model: the open-loop feedback linearisation
/// of the rest-to-rest profile (`theta` over the horizon), or the regulator armed on the
/// initial state `x0`.
fn control_law<const N: usize, const NX: usize, const NH: usize>(
    s: &Scenario,
    ctrl_model: Model<N>,
    x0: &State<N>,
    theta: SVector<f64, N>,
) -> Result<(ControlLaw<N>, LawReadback<N>), String> {
    let x = x0;
    Ok(match s.law {
        LawChoice::OpenLoopFl => {
            let readback = LawReadback {
                q_ref: vec_n::<N>(&s.q_ref),
                schedule: s.gain_schedule,
            };
            let mut data = Box::new(Data::<N>::new());
            let horizon = s.open_loop_horizon;
            let law: ControlLaw<N> = Box::new(move |t, x: &State<N>| {
                let tau = fl_torque(
                    &ctrl_model,
                    &mut data,
                    x,
                    &open_loop_qdd(&theta, horizon, t),
                )?;
                Ok((tau, None))
            });
            (law, readback)
        }
        _ => match s.gain_schedule {
            GainSchedule::PerTick => per_tick_law::<N, NX, NH>(s, ctrl_model, x)?,
            GainSchedule::TwoRate {
                period_ticks,
                latency_ticks,
            } => {
                let period = NonZeroU64::new(period_ticks)
                    .ok_or("gain period: 0 ticks (must be at least 1)")?;
                let schedule = Schedule::new(period, latency_ticks);
                two_rate_law::<N, NX, NH>(s, ctrl_model, x, schedule)?
            }
        },
    })
}

/// The command law's options of the scenario (its gain-age limit).
pub fn command_options(s: &Scenario) -> CommandOptions {
    CommandOptions {
        max_gain_age_s: s.max_gain_age_s,
    }
}

/// The paper-exact per-tick law: `Controller::step` solves every tick's own gain.
fn per_tick_law<const N: usize, const NX: usize, const NH: usize>(
    s: &Scenario,
    ctrl_model: Model<N>,
    x0: &State<N>,
) -> Result<(ControlLaw<N>, LawReadback<N>), String> {
    let mut c = Box::new(
        Controller::<N, NX, NH>::with_options(
            ctrl_model,
            controller_config::<N, NX>(s),
            command_options(s),
        )
        .map_err(|e| format!("controller: {e:?}"))?,
    );
    // Arming, as the flight process does before its clock starts: the LQR fallback and the
    // cold start on the initial state, so that every control period (the first included) runs
    // warm. A refusal carries the stage that failed and the solver's reason.
    c.arm(0.0, x0)
        .map_err(|e| format!("controller: arming at the initial state: {e:?}"))?;
    let readback = LawReadback {
        q_ref: c.config().x_ref.fixed_rows::<N>(0).into_owned(),
        schedule: GainSchedule::PerTick,
    };
    let law: ControlLaw<N> = Box::new(move |t, x: &State<N>| {
        let h = c.step(t, x);
        Ok((c.u, Some(h)))
    });
    Ok((law, readback))
}

/// The one two-rate law (`crate::two_rate`): a snapshot every P ticks, its gain applied L ticks
/// later, armed on the initial state before the clock starts.
fn two_rate_law<const N: usize, const NX: usize, const NH: usize>(
    s: &Scenario,
    ctrl_model: Model<N>,
    x0: &State<N>,
    schedule: Schedule,
) -> Result<(ControlLaw<N>, LawReadback<N>), String> {
    let mut c = TwoRateLaw::<N, NX, NH>::new(
        ctrl_model,
        controller_config::<N, NX>(s),
        command_options(s),
        schedule,
    )?;
    c.set_compensation(&s.compensation)
        .map_err(|e| format!("controller.compensation: {e:?}"))?;
    c.arm(0.0, x0)
        .map_err(|e| format!("controller: arming at the initial state: {e:?}"))?;
    let built = c.schedule();
    let readback = LawReadback {
        q_ref: c.config().x_ref.fixed_rows::<N>(0).into_owned(),
        schedule: GainSchedule::TwoRate {
            period_ticks: built.period_ticks(),
            latency_ticks: built.latency_ticks(),
        },
    };
    let mut u = SVector::<f64, N>::zeros();
    let law: ControlLaw<N> = Box::new(move |t, x: &State<N>| {
        let h = c.step(t, x, &mut u);
        Ok((u, Some(h)))
    });
    Ok((law, readback))
}

/// tau = M(q) qdd_des + c(q, qd), the open-loop feedback linearisation of Eq. 21.
fn fl_torque<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    x: &State<N>,
    qdd: &SVector<f64, N>,
) -> Result<SVector<f64, N>, String> {
    crba(model, data, &x.q).map_err(|e| e.to_string())?;
    coriolis_vector(model, data, &x.q, &x.qd).map_err(|e| e.to_string())?;
    Ok(data.mass * qdd + data.coriolis_vector)
}
