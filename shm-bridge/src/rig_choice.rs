//! The one place that decides which plant and which law a rehearsal runs.
//!
//! `sms-plant`, `sms-flight`, `sms-hil` (for its in-process reference run) and the tests all call
//! [`build`] with the same [`RigArgs`]; `sms-hil` forwards its `RigArgs` to both children with
//! [`RigArgs::to_args`]. To fly the real robot, add the scenario to `RigArgs` (and to `to_args`)
//! and construct the real plant and controller in `build`: nothing else in the bridge changes.

use crate::laws::demo::{ComputeSpike, DoubleIntegrators, PdLaw};
use crate::laws::scenario::{LawPlan, ScenarioPairError};
use crate::laws::seams::{FlightLaw, PlantModel, StateLimits};
use crate::messages::DOF;
use crate::option_error::OptionError;
use crate::records::LawTasks;
use plant_sim::two_rate::Schedule;

/// A plant and law that cannot be built: a bad option, or a scenario the bridge cannot fly.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RigError {
    #[error(transparent)]
    Option(#[from] OptionError),
    #[error("the two-rate reference needs a scenario")]
    NoScenario,
    #[error(transparent)]
    Scenario(#[from] ScenarioPairError),
    /// `--flight` without a scenario, an unknown target, or a scenario the flight image cannot
    /// fly (flight-image's message names the option or the file and field).
    #[error("{0}")]
    FlightImage(String),
}

/// Command-line options that select and parameterise the plant and the law.
#[derive(clap::Args, Debug, Clone, PartialEq)]
pub struct RigArgs {
    /// Position gain kp of the demonstration PD law (u = -kp q - kd qd).
    #[arg(long, default_value_t = 100.0)]
    pub kp: f64,
    /// Rate gain kd of the demonstration PD law.
    #[arg(long, default_value_t = 20.0)]
    pub kd: f64,
    /// Initial positions of the demonstration plant: q0_i = scale (i + 1) / 20, alternating sign.
    #[arg(long, default_value_t = 0.5)]
    pub q0_scale: f64,
    /// Largest |q_i| the flight side accepts before running the law.
    #[arg(long, default_value_t = 10.0)]
    pub q_limit: f64,
    /// Largest |qd_i| the flight side accepts before running the law.
    #[arg(long, default_value_t = 100.0)]
    pub qd_limit: f64,
    /// Demonstration only: make every N-th law step burn `--spike-us` of CPU (0: never).
    #[arg(long, default_value_t = 0)]
    pub spike_every: u64,
    /// Demonstration only: CPU time of a spiking step, microseconds.
    #[arg(long, default_value_t = 0)]
    pub spike_us: u64,
    /// Scenario file (plant-sim TOML): fly the real 20-DoF plant and the finite-time SDRE
    /// controller instead of the demonstration pair.
    #[arg(long)]
    pub scenario: Option<std::path::PathBuf>,
    /// With a scenario: `two` runs the command law (u = X (x_ref - x) from the newest gain) and
    /// the gain solve as two threads of the controller's CPU; `one` solves the whole step inside
    /// each tick (paper-exact, bit for bit the in-process run). The demonstration law is one task.
    #[arg(long, value_enum, default_value_t = LawTasks::Two)]
    pub law_tasks: LawTasks,
    /// Two tasks: every gain solve takes at least this long (busy work after the solve, before
    /// publishing), rehearsing a slower flight computer (ms; 0: as fast as the host solves).
    #[arg(long, default_value_t = 0.0)]
    pub gain_min_ms: f64,
    /// With a scenario: fly the flight image on an emulated processor, `qemu-m7` or
    /// `qemu-a53`, instead of the host's two-task law (processor in the loop, real time base:
    /// `crate::laws::pil`).
    #[arg(long)]
    pub flight: Option<String>,
    /// The flight image (default `target/<its target>/release/flight-pil`).
    #[arg(long)]
    pub flight_elf: Option<std::path::PathBuf>,
}

impl Default for RigArgs {
    fn default() -> Self {
        RigArgs {
            kp: 100.0,
            kd: 20.0,
            q0_scale: 0.5,
            q_limit: 10.0,
            qd_limit: 100.0,
            spike_every: 0,
            spike_us: 0,
            scenario: None,
            law_tasks: LawTasks::Two,
            gain_min_ms: 0.0,
            flight: None,
            flight_elf: None,
        }
    }
}

impl RigArgs {
    /// The same options as command-line arguments, to forward to a child process.
    pub fn to_args(&self) -> Vec<String> {
        // `--name=value`, so that negative values are not taken for options.
        let mut args = vec![
            format!("--kp={:?}", self.kp),
            format!("--kd={:?}", self.kd),
            format!("--q0-scale={:?}", self.q0_scale),
            format!("--q-limit={:?}", self.q_limit),
            format!("--qd-limit={:?}", self.qd_limit),
            format!("--spike-every={}", self.spike_every),
            format!("--spike-us={}", self.spike_us),
            format!(
                "--law-tasks={}",
                match self.law_tasks {
                    LawTasks::One => "one",
                    LawTasks::Two => "two",
                }
            ),
            format!("--gain-min-ms={:?}", self.gain_min_ms),
        ];
        if let Some(s) = &self.scenario {
            args.push(format!("--scenario={}", s.display()));
        }
        if let Some(f) = &self.flight {
            args.push(format!("--flight={f}"));
        }
        if let Some(e) = &self.flight_elf {
            args.push(format!("--flight-elf={}", e.display()));
        }
        args
    }
}

/// A plant, a law and what the bridge needs to know about them.
pub struct Rig {
    /// The plant `sms-plant` simulates.
    pub plant: Box<dyn PlantModel + Send>,
    /// The law `sms-flight` runs.
    pub law: Box<dyn FlightLaw + Send>,
    /// States outside these bounds are rejected by the flight side.
    pub limits: StateLimits,
    /// Target positions (for the final-error table).
    pub target_q: [f64; DOF],
    /// Names of the generalized coordinates (for the final-error table).
    pub joint_names: Vec<String>,
    /// One line describing the rig, for reports.
    pub description: String,
    /// Whether the law runs as two tasks (a scenario with `--law-tasks two`).
    pub two_tasks: bool,
}

impl RigArgs {
    /// How a scenario's controller runs.
    fn plan(&self) -> LawPlan {
        match self.law_tasks {
            LawTasks::One => LawPlan::OneTask,
            LawTasks::Two => LawPlan::TwoTasks {
                gain_min_ms: self.gain_min_ms,
            },
        }
    }
}

/// The rig of `args` with its scenario's controller run as the two-rate law in one thread on
/// `schedule` (the in-process reference of a two-task run: see [`crate::laws::two_rate`]).
pub fn build_two_rate(args: &RigArgs, schedule: Schedule) -> Result<Rig, RigError> {
    let path = args.scenario.as_ref().ok_or(RigError::NoScenario)?;
    let r = crate::laws::scenario::build_robot(path, LawPlan::TwoRate(schedule))?;
    Ok(Rig {
        plant: Box::new(r.plant),
        law: r.law,
        limits: StateLimits::uniform(args.q_limit, args.qd_limit),
        target_q: r.target_q,
        joint_names: r.joint_names,
        description: r.description,
        two_tasks: false,
    })
}

/// Builds the plant and the law of a rehearsal. Swap this function's body for the real plant
/// (plant-sim) and the real controller.
pub fn build(args: &RigArgs) -> Result<Rig, RigError> {
    for (name, v) in [
        ("--kp", args.kp),
        ("--kd", args.kd),
        ("--q0-scale", args.q0_scale),
        ("--q-limit", args.q_limit),
        ("--qd-limit", args.qd_limit),
        ("--gain-min-ms", args.gain_min_ms),
    ] {
        if !v.is_finite() {
            return Err(OptionError::new(name, "finite", v).into());
        }
    }
    if !(0.0..=1000.0).contains(&args.gain_min_ms) {
        return Err(OptionError::new("--gain-min-ms", "in [0, 1000]", args.gain_min_ms).into());
    }
    if let (Some(flight), Some(path)) = (&args.flight, &args.scenario) {
        return pil_rig(args, flight, path);
    }
    if args.flight.is_some() {
        return Err(RigError::FlightImage(
            "--flight: needs a scenario (the flight image flies the 20-DoF robot)".into(),
        ));
    }
    if let Some(path) = &args.scenario {
        let r = crate::laws::scenario::build_robot(path, args.plan())?;
        return Ok(Rig {
            plant: Box::new(r.plant),
            law: r.law,
            two_tasks: args.law_tasks == LawTasks::Two,
            limits: StateLimits::uniform(args.q_limit, args.qd_limit),
            target_q: r.target_q,
            joint_names: r.joint_names,
            description: r.description,
        });
    }
    let mut q0 = [0.0; DOF];
    for (i, q) in q0.iter_mut().enumerate() {
        let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
        *q = sign * args.q0_scale * (i + 1) as f64 / DOF as f64;
    }
    Ok(Rig {
        plant: Box::new(DoubleIntegrators {
            q: q0,
            qd: [0.0; DOF],
        }),
        law: Box::new(ComputeSpike {
            inner: PdLaw {
                kp: args.kp,
                kd: args.kd,
            },
            spin_ns: args.spike_us * 1000,
            every: args.spike_every,
            calls: 0,
        }),
        limits: StateLimits::uniform(args.q_limit, args.qd_limit),
        target_q: [0.0; DOF],
        joint_names: (0..DOF).map(|i| format!("q{i}")).collect(),
        two_tasks: false,
        description: format!(
            "demo: {DOF} unit-mass double integrators, PD law kp = {}, kd = {}",
            args.kp, args.kd
        ),
    })
}

/// The scenario's plant with the flight image on QEMU as the law (`--flight`).
fn pil_rig(args: &RigArgs, flight: &str, path: &std::path::Path) -> Result<Rig, RigError> {
    use flight_image::pil::qemu::Target;
    let target =
        Target::parse(flight).map_err(|e| RigError::FlightImage(format!("--flight: {e}")))?;
    let sc = flight_image::pil::scenario::PilScenario::load(path).map_err(RigError::FlightImage)?;
    let r = crate::laws::scenario::build_robot(path, LawPlan::OneTask)?;
    let elf = args.flight_elf.clone().unwrap_or_else(|| {
        std::path::PathBuf::from(format!(
            "target/{}/release/flight-pil",
            target.rust_target()
        ))
    });
    let plan = crate::laws::pil::PilPlan {
        target,
        elf,
        work: std::env::temp_dir().join(format!("sms-pil-{}", std::process::id())),
        config: sc.config,
        rate_hz: sc.rate_hz(),
        q_limit: args.q_limit,
        qd_limit: args.qd_limit,
        max_gain_age_s: sc.scenario.max_gain_age_s,
    };
    Ok(Rig {
        plant: Box::new(r.plant),
        law: Box::new(crate::laws::pil::PilLaw::new(plan, sc.scenario.tf)),
        two_tasks: true,
        limits: StateLimits::uniform(args.q_limit, args.qd_limit),
        target_q: r.target_q,
        joint_names: r.joint_names,
        description: format!(
            "{} on the flight image, {}",
            r.description,
            target.description()
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        rig: RigArgs,
    }

    #[test]
    fn rig_arguments_survive_forwarding() {
        let a = RigArgs {
            kp: 36.0,
            kd: 12.5,
            q0_scale: -0.3,
            q_limit: 1e-3,
            qd_limit: 7.0,
            spike_every: 3,
            spike_us: 40,
            scenario: Some("scenarios/x.toml".into()),
            law_tasks: LawTasks::One,
            gain_min_ms: 20.0,
            flight: Some("qemu-a53".into()),
            flight_elf: Some("img.elf".into()),
        };
        let mut argv = vec!["x".to_string()];
        argv.extend(a.to_args());
        assert_eq!(Cli::parse_from(argv).rig, a);
        assert_eq!(Cli::parse_from(["x"]).rig, RigArgs::default());
        let a = RigArgs {
            scenario: None,
            flight: None,
            ..a
        };
        let rig = build(&a).unwrap();
        assert!(rig.plant.state().0[0] < 0.0);
    }
}
