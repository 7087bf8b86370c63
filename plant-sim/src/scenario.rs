//! Scenario files (TOML): everything one run needs, checked on load. Every error names the file,
//! the field and the offending value.
//!
//! Weights are diagonals, written as a list of numbers or in the paper's block notation
//! `"[10; 6, 8; 14, 1; 20]"` (value; count, ...), and the terminal weight may be a multiple of Q
//! (`"20 Q"`).
//!
//! `[controller] gain_period_ticks = P`, `gain_latency_ticks = L` (whole ticks, P in 1..=1000,
//! L in 0..=1000) select the two-rate law of issue 13 (`crate::two_rate`); without them the
//! per-tick law flies. `[controller] max_gain_age_s = A` (s, > 0; default that of
//! `CommandOptions`, 0.1 s) is the age past which the command law flies its arming LQR gain.
//! `[controller.compensation]` (two-rate law only) chooses the gain-freshness compensations of
//! issue 25 (`scenario::compensation`); without it none.

use controller::control::compensation::Compensation;
use serde::Deserialize;
use std::path::Path;

pub mod compensation;
pub mod realism;

pub use realism::{Criteria, SensorSpec};

/// Most control steps a run may take (duration x control rate): 10^7, 2.8 hours at 1 kHz. A
/// run's cost and its recorded output are known before it starts; `duration = 1e12` is refused
/// here, not discovered as an allocation failure.
pub const MAX_CONTROL_STEPS: f64 = 1e7;
/// Highest control rate, Hz (100 kHz: a period of 10 us, below any flight computer's).
pub const MAX_CONTROL_RATE_HZ: f64 = 1e5;
/// Most RK4 substeps per control period.
pub const MAX_RK4_SUBSTEPS: usize = 1000;

/// A scenario file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    name: String,
    /// Paper table printed beside the final errors ("B.4", "B.5", "B.6"), optional.
    paper_table: Option<String>,
    /// URDF of the robot; default: the built-in `models/sms20.urdf`.
    model: Option<String>,
    /// Simulated time, s.
    duration: f64,
    #[serde(default = "default_rate")]
    control_rate_hz: f64,
    #[serde(default)]
    initial: InitialFile,
    target: TargetFile,
    controller: ControllerFile,
    #[serde(default)]
    plant: PlantFile,
    limits: Option<LimitsFile>,
    open_loop: Option<OpenLoopFile>,
    actuators: Option<realism::ActuatorsFile>,
    sensors: Option<realism::SensorsFile>,
    criteria: Option<realism::CriteriaFile>,
    dispersions: Option<crate::dispersion::spec::DispersionsFile>,
}

fn default_rate() -> f64 {
    1000.0
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct InitialFile {
    #[serde(default)]
    unit: AngleUnit,
    q: Option<Vec<f64>>,
    qd: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetFile {
    #[serde(default)]
    unit: AngleUnit,
    q: Vec<f64>,
}

/// Unit of revolute coordinates in a file (prismatic ones are always metres).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum AngleUnit {
    #[default]
    Rad,
    Deg,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum WeightFile {
    List(Vec<f64>),
    Text(String),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ControllerFile {
    law: LawChoice,
    tf: Option<f64>,
    q: Option<WeightFile>,
    r: Option<WeightFile>,
    f: Option<WeightFile>,
    #[serde(default)]
    coriolis: CoriolisFile,
    /// Two-rate law: the gain is renewed every this many control ticks (a whole number >= 1).
    gain_period_ticks: Option<toml::Value>,
    /// Two-rate law: the gain renewed at tick k is solved from the state of tick k - this (a
    /// whole number >= 0).
    gain_latency_ticks: Option<toml::Value>,
    /// The command law's gain-age limit, s: an older gain gives way to the arming LQR gain.
    max_gain_age_s: Option<f64>,
    /// Two-rate law: the gain-freshness compensations (issue 25).
    compensation: Option<compensation::CompensationFile>,
    #[serde(default)]
    model: ModelOverrides,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlantFile {
    #[serde(default)]
    integrator: IntegratorFile,
    rk4_substeps: Option<usize>,
    rtol: Option<f64>,
    atol: Option<f64>,
    #[serde(default)]
    model: ModelOverrides,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LimitsFile {
    /// Largest |u_i|, one per generalized force (N or N m), list or block notation.
    max_abs_u: WeightFile,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OpenLoopFile {
    /// Duration T of the acceleration profile, s.
    horizon: f64,
    /// Recompute the torque at every integrator stage instead of holding it over the period.
    #[serde(default)]
    recompute_each_stage: bool,
}

/// Which controller flies.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum LawChoice {
    FiniteTimeSdre,
    InfiniteSdre,
    Lqr,
    OpenLoopFl,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum CoriolisFile {
    #[default]
    PseudoInverse,
    Christoffel,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum IntegratorFile {
    #[default]
    Rk4,
    Dopri5,
}

/// Changes to the robot model of the plant or of the controller.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ModelOverrides {
    /// Link whose mass and inertia are scaled.
    #[serde(default = "default_base_link")]
    pub base_link: String,
    #[serde(default = "one")]
    pub base_mass_scale: f64,
    #[serde(default = "one")]
    pub base_inertia_scale: f64,
}

fn default_base_link() -> String {
    "base".to_string()
}
fn one() -> f64 {
    1.0
}

impl Default for ModelOverrides {
    fn default() -> Self {
        ModelOverrides {
            base_link: default_base_link(),
            base_mass_scale: 1.0,
            base_inertia_scale: 1.0,
        }
    }
}

/// When the regulator's gain is solved (issue 13: a fast command task beside a slow gain task).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GainSchedule {
    /// The paper-exact single-task law: every tick solves the gain of its own state and applies
    /// it (`controller::regulator::Controller::step`). The default: neither field given.
    PerTick,
    /// The two-rate law: a gain solve starts from the state of every tick that is a multiple of
    /// `period_ticks` and its gain is applied from `latency_ticks` ticks later until the next
    /// one arrives; every tick commands u = X (x_ref - x) with the newest gain.
    TwoRate {
        period_ticks: u64,
        latency_ticks: u64,
    },
}

/// Largest gain period and latency a scenario may ask for, ticks (1 s at 1 kHz): the latency
/// is a delay line of that many states, and a gain a second old is no feedback law worth
/// simulating (the command law falls back to its arming LQR gain after 0.1 s anyway).
pub const MAX_GAIN_TICKS: u64 = 1000;

/// Plant integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integrator {
    Rk4 { substeps: usize },
    Dopri5 { rtol: f64, atol: f64 },
}

/// A checked scenario, in SI units, for a model of `dof` coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub name: String,
    pub paper_table: Option<String>,
    pub model: Option<String>,
    pub duration: f64,
    pub control_rate_hz: f64,
    pub q0: Vec<f64>,
    pub qd0: Vec<f64>,
    pub q_ref: Vec<f64>,
    pub law: LawChoice,
    pub tf: f64,
    /// Diagonals: Q and F have 2 dof entries, R has dof.
    pub q: Vec<f64>,
    pub r: Vec<f64>,
    pub f: Vec<f64>,
    pub christoffel: bool,
    /// `controller.gain_period_ticks` and `controller.gain_latency_ticks`.
    pub gain_schedule: GainSchedule,
    /// `controller.max_gain_age_s` (`CommandOptions::max_gain_age_s`).
    pub max_gain_age_s: f64,
    /// `[controller.compensation]` (the two-rate law's gain solves; `Compensation::NONE`
    /// without it).
    pub compensation: Compensation,
    pub controller_model: ModelOverrides,
    pub plant_model: ModelOverrides,
    pub integrator: Integrator,
    pub max_abs_u: Option<Vec<f64>>,
    pub open_loop_horizon: f64,
    pub open_loop_recompute: bool,
    /// `[actuators]`: limits, lag, scale factor and bias per generalized force (`None`: ideal,
    /// only `[limits]` clamps).
    pub actuators: Option<crate::actuators::ActuatorSettings>,
    /// `[sensors]`: noise, bias and delay per joint group (`None`: the true state).
    pub sensors: Option<SensorSpec>,
    /// `[criteria]`: what a campaign run must meet and the bounds that stop it.
    pub criteria: Option<Criteria>,
    /// `[dispersions]`: what a campaign draws (`sms-sim mc plan`).
    pub dispersions: Option<crate::dispersion::spec::DispersionSpec>,
}

/// A scenario error: file, field, what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioError(pub String);

impl std::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ScenarioError {}

/// Parse the paper's block notation `[v1; n1, v2; n2, ...]` (or a bare list `[a, b, c]`, or one
/// number) into a diagonal.
pub fn parse_blocks(text: &str) -> Result<Vec<f64>, String> {
    let t = text.trim();
    let inner = t
        .strip_prefix('[')
        .and_then(|s| s.strip_suffix(']'))
        .unwrap_or(t);
    let mut out = Vec::new();
    for part in inner.split(',') {
        let part = part.trim();
        if part.is_empty() {
            return Err(format!("empty entry in \"{text}\""));
        }
        let (value, count) = match part.split_once(';') {
            Some((v, n)) => {
                let count: usize = n.trim().parse().map_err(|_| {
                    format!("count '{}' in \"{text}\" is not a whole number", n.trim())
                })?;
                (v.trim(), count)
            }
            None => (part, 1),
        };
        let v: f64 = value
            .parse()
            .map_err(|_| format!("value '{value}' in \"{text}\" is not a number"))?;
        out.extend(std::iter::repeat_n(v, count));
    }
    Ok(out)
}

/// Which weight a `WeightFile` describes, for resolving `"k Q"`.
fn resolve_weight(
    w: &WeightFile,
    field: &str,
    len: usize,
    q: Option<&[f64]>,
) -> Result<Vec<f64>, String> {
    let v = match w {
        WeightFile::List(v) => v.clone(),
        WeightFile::Text(t) => {
            let trimmed = t.trim();
            if let (Some(k), Some(q)) = (trimmed.strip_suffix('Q').map(str::trim), q) {
                let k: f64 = if k.is_empty() {
                    1.0
                } else {
                    k.trim_end_matches('*')
                        .trim()
                        .parse()
                        .map_err(|_| format!("{field}: factor '{k}' in \"{t}\" is not a number"))?
                };
                q.iter().map(|x| k * x).collect()
            } else {
                parse_blocks(t).map_err(|e| format!("{field}: {e}"))?
            }
        }
    };
    if v.len() != len {
        return Err(format!("{field}: has {} entries, expected {len}", v.len()));
    }
    Ok(v)
}

fn check_all(field: &str, v: &[f64], ok: impl Fn(f64) -> bool, what: &str) -> Result<(), String> {
    match v.iter().position(|&x| !ok(x)) {
        Some(i) => Err(format!("{field}[{i}] = {}: must be {what}", v[i])),
        None => Ok(()),
    }
}

fn positive(field: &str, v: f64) -> Result<(), String> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(format!("{field} = {v}: must be a positive number"))
    }
}

/// A per-coordinate vector of the file (`None`: all zero) in SI units: entries of revolute
/// coordinates converted from degrees when `unit` says so.
fn coordinates(
    field: &str,
    v: &Option<Vec<f64>>,
    unit: AngleUnit,
    revolute: &[bool],
) -> Result<Vec<f64>, String> {
    let n = revolute.len();
    match v {
        None => Ok(vec![0.0; n]),
        Some(v) if v.len() != n => Err(format!("{field}: has {} entries, expected {n}", v.len())),
        Some(v) => {
            check_all(field, v, f64::is_finite, "a finite number")?;
            Ok(v.iter()
                .zip(revolute)
                .map(|(&x, &rev)| {
                    if rev && unit == AngleUnit::Deg {
                        x.to_radians()
                    } else {
                        x
                    }
                })
                .collect())
        }
    }
}

/// The diagonals (Q, R, F) of `n` coordinates; the open-loop test needs none (Q = F = 0, R = I).
fn weights(c: &ControllerFile, n: usize) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>), String> {
    if c.law == LawChoice::OpenLoopFl {
        return Ok((vec![0.0; 2 * n], vec![1.0; n], vec![0.0; 2 * n]));
    }
    let qw =
        c.q.as_ref()
            .ok_or("controller.q: missing (the state weight diagonal)")?;
    let q = resolve_weight(qw, "controller.q", 2 * n, None)?;
    check_all(
        "controller.q",
        &q,
        |x| x.is_finite() && x >= 0.0,
        "finite and >= 0",
    )?;
    let rw =
        c.r.as_ref()
            .ok_or("controller.r: missing (the input weight diagonal)")?;
    let r = resolve_weight(rw, "controller.r", n, None)?;
    check_all(
        "controller.r",
        &r,
        |x| x.is_finite() && x > 0.0,
        "finite and > 0",
    )?;
    let f = match &c.f {
        Some(fw) => resolve_weight(fw, "controller.f", 2 * n, Some(&q))?,
        None => vec![0.0; 2 * n],
    };
    check_all(
        "controller.f",
        &f,
        |x| x.is_finite() && x >= 0.0,
        "finite and >= 0",
    )?;
    Ok((q, r, f))
}

/// The plant's integrator and its settings (defaults: one RK4 substep; DOPRI5 rtol 1e-10,
/// atol 1e-12).
fn integrator(p: &PlantFile) -> Result<Integrator, String> {
    Ok(match p.integrator {
        IntegratorFile::Rk4 => {
            let substeps = p.rk4_substeps.unwrap_or(1);
            if substeps == 0 || substeps > MAX_RK4_SUBSTEPS {
                return Err(format!(
                    "plant.rk4_substeps = {substeps}: must be from 1 to {MAX_RK4_SUBSTEPS}"
                ));
            }
            Integrator::Rk4 { substeps }
        }
        IntegratorFile::Dopri5 => {
            let rtol = p.rtol.unwrap_or(1e-10);
            let atol = p.atol.unwrap_or(1e-12);
            positive("plant.rtol", rtol)?;
            positive("plant.atol", atol)?;
            Integrator::Dopri5 { rtol, atol }
        }
    })
}

/// A whole number of ticks in `min..=MAX_GAIN_TICKS` (a TOML integer; floats, even 5.0, and
/// strings are refused so that a tick count is never rounded).
fn ticks(field: &str, v: &toml::Value, min: u64) -> Result<u64, String> {
    let bad = |what: &str| format!("{field} = {v}: {what}");
    let toml::Value::Integer(i) = v else {
        return Err(bad("must be a whole number of ticks (an integer)"));
    };
    match u64::try_from(*i) {
        Ok(n) if (min..=MAX_GAIN_TICKS).contains(&n) => Ok(n),
        _ => Err(bad(&format!(
            "must be a whole number of ticks from {min} to {MAX_GAIN_TICKS}"
        ))),
    }
}

/// The gain schedule: the per-tick law when neither field is given, else the two-rate law
/// (a missing period is 1 tick, a missing latency 0). The open-loop test has no gain.
fn gain_schedule(c: &ControllerFile) -> Result<GainSchedule, String> {
    let (p, l) = (&c.gain_period_ticks, &c.gain_latency_ticks);
    if p.is_none() && l.is_none() {
        return Ok(GainSchedule::PerTick);
    }
    if c.law == LawChoice::OpenLoopFl {
        let field = if p.is_some() {
            "controller.gain_period_ticks"
        } else {
            "controller.gain_latency_ticks"
        };
        return Err(format!(
            "{field}: law = \"open_loop_fl\" solves no gain (remove the field)"
        ));
    }
    let period_ticks = match p {
        Some(v) => ticks("controller.gain_period_ticks", v, 1)?,
        None => 1,
    };
    let latency_ticks = match l {
        Some(v) => ticks("controller.gain_latency_ticks", v, 0)?,
        None => 0,
    };
    Ok(GainSchedule::TwoRate {
        period_ticks,
        latency_ticks,
    })
}

/// The open-loop test's (horizon, recompute each stage); required by `open_loop_fl` only.
fn open_loop(o: &Option<OpenLoopFile>, law: LawChoice) -> Result<(f64, bool), String> {
    match (o, law) {
        (Some(o), _) => {
            positive("open_loop.horizon", o.horizon)?;
            Ok((o.horizon, o.recompute_each_stage))
        }
        (None, LawChoice::OpenLoopFl) => {
            Err("open_loop: missing (law = \"open_loop_fl\" needs open_loop.horizon)".into())
        }
        (None, _) => Ok((0.0, false)),
    }
}

impl ModelOverrides {
    fn check(&self, field: &str) -> Result<(), String> {
        positive(&format!("{field}.base_mass_scale"), self.base_mass_scale)?;
        positive(
            &format!("{field}.base_inertia_scale"),
            self.base_inertia_scale,
        )
    }

    /// Apply to a model: scale the mass and rotational inertia of `base_link`.
    pub fn apply<const N: usize>(&self, model: &mut controller::Model<N>) -> Result<(), String> {
        let j = model
            .joints
            .iter_mut()
            .find(|j| j.link == self.base_link)
            .ok_or_else(|| {
                format!(
                    "base_link = \"{}\": the model has no moving link of that name",
                    self.base_link
                )
            })?;
        j.inertia.mass *= self.base_mass_scale;
        for row in j.inertia.inertia_com.iter_mut() {
            for x in row.iter_mut() {
                *x *= self.base_inertia_scale;
            }
        }
        Ok(())
    }
}

impl Scenario {
    /// Read and check a scenario file for a model with `dof` coordinates, whose revolute
    /// coordinates are flagged in `revolute` (for degree conversion).
    pub fn load(path: &Path, revolute: &[bool]) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ScenarioError(format!("{}: cannot read: {e}", path.display())))?;
        Self::parse_in(&text, revolute, path.parent())
            .map_err(|e| ScenarioError(format!("{}: {e}", path.display())))
    }

    /// Check scenario text (see [`Scenario::load`]); a `model` it names, which only
    /// `[actuators] max_abs_u = "urdf"` reads here, is relative to the current directory.
    pub fn parse(text: &str, revolute: &[bool]) -> Result<Scenario, String> {
        Self::parse_in(text, revolute, None)
    }

    /// Check scenario text whose file is in `dir`.
    fn parse_in(text: &str, revolute: &[bool], dir: Option<&Path>) -> Result<Scenario, String> {
        let file: File = toml::from_str(text).map_err(|e| e.to_string().trim_end().to_string())?;
        positive("duration", file.duration)?;
        positive("control_rate_hz", file.control_rate_hz)?;
        if file.control_rate_hz > MAX_CONTROL_RATE_HZ {
            return Err(format!(
                "control_rate_hz = {}: must be at most {MAX_CONTROL_RATE_HZ} Hz",
                file.control_rate_hz
            ));
        }
        let steps = (file.duration * file.control_rate_hz).round();
        if steps > MAX_CONTROL_STEPS {
            return Err(format!(
                "duration = {} s at control_rate_hz = {}: {steps:e} control steps, at most {MAX_CONTROL_STEPS:e}",
                file.duration, file.control_rate_hz
            ));
        }
        let q0 = coordinates("initial.q", &file.initial.q, file.initial.unit, revolute)?;
        let qd0 = coordinates("initial.qd", &file.initial.qd, file.initial.unit, revolute)?;
        let q_ref = coordinates(
            "target.q",
            &Some(file.target.q.clone()),
            file.target.unit,
            revolute,
        )?;
        let c = &file.controller;
        let (q, r, f) = weights(c, revolute.len())?;
        let tf = c.tf.unwrap_or(file.duration);
        positive("controller.tf", tf)?;
        c.model.check("controller.model")?;
        file.plant.model.check("plant.model")?;
        let integrator = integrator(&file.plant)?;
        let max_abs_u = match &file.limits {
            Some(l) => {
                let v = resolve_weight(&l.max_abs_u, "limits.max_abs_u", revolute.len(), None)?;
                check_all("limits.max_abs_u", &v, |x| x > 0.0 && !x.is_nan(), "> 0")?;
                Some(v)
            }
            None => None,
        };
        let (open_loop_horizon, open_loop_recompute) = open_loop(&file.open_loop, c.law)?;
        let n = revolute.len();
        let (actuators, max_abs_u) = match &file.actuators {
            Some(a) => {
                let urdf = realism::ModelUrdf {
                    model: file.model.as_deref(),
                    dir,
                };
                let settings = realism::actuators(a, n, max_abs_u.as_deref(), &urdf)?;
                (Some(settings), None)
            }
            None => (None, max_abs_u),
        };
        let sensors = file.sensors.as_ref().map(realism::sensors).transpose()?;
        let criteria = file.criteria.as_ref().map(realism::criteria).transpose()?;
        let dispersions = file
            .dispersions
            .as_ref()
            .map(crate::dispersion::spec::check)
            .transpose()?;
        let gain_schedule = gain_schedule(c)?;
        let max_gain_age_s = match (c.max_gain_age_s, c.law) {
            (Some(_), LawChoice::OpenLoopFl) => {
                return Err(
                    "controller.max_gain_age_s: law = \"open_loop_fl\" holds no gain \
                            (remove the field)"
                        .into(),
                )
            }
            (Some(a), _) => {
                positive("controller.max_gain_age_s", a)?;
                a
            }
            (None, _) => controller::control::command::CommandOptions::default().max_gain_age_s,
        };
        let compensation = match (&c.compensation, gain_schedule) {
            (None, _) => Compensation::NONE,
            (Some(_), GainSchedule::PerTick) => {
                return Err(
                    "controller.compensation: the per-tick law solves each tick's gain \
                     for its own time (the compensations are for the two-rate law: set \
                     controller.gain_period_ticks / gain_latency_ticks)"
                        .into(),
                )
            }
            (Some(f), GainSchedule::TwoRate { .. }) => compensation::compensation(f)?,
        };
        Ok(Scenario {
            name: file.name,
            paper_table: file.paper_table,
            model: file.model,
            duration: file.duration,
            control_rate_hz: file.control_rate_hz,
            q0,
            qd0,
            q_ref,
            law: c.law,
            tf,
            q,
            r,
            f,
            christoffel: c.coriolis == CoriolisFile::Christoffel,
            gain_schedule,
            max_gain_age_s,
            compensation,
            controller_model: c.model.clone(),
            plant_model: file.plant.model.clone(),
            integrator,
            max_abs_u,
            open_loop_horizon,
            open_loop_recompute,
            actuators,
            sensors,
            criteria,
            dispersions,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_notation_expands() {
        assert_eq!(
            parse_blocks("[10; 2, 8; 3, 1]").unwrap(),
            vec![10.0, 10.0, 8.0, 8.0, 8.0, 1.0]
        );
        assert_eq!(parse_blocks("[1e-3; 2]").unwrap(), vec![1e-3, 1e-3]);
        assert!(parse_blocks("[10; x]").unwrap_err().contains("'x'"));
        assert!(parse_blocks("[ten; 2]").unwrap_err().contains("'ten'"));
    }
}
