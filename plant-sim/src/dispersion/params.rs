//! What a dispersion name means: the parameters a campaign may disperse, how a pattern of
//! `[dispersions.parameters]` expands to them, their nominal values, how a drawn value is put
//! into a run's setup and how it is read back from the plant and controller as constructed.
//!
//! | name | value (SI) | nominal |
//! |---|---|---|
//! | `plant.LINK.mass` | kg, > 0 | the plant model's |
//! | `plant.LINK.com.x` (`.y`, `.z`; `plant.LINK.com` is all three) | m, link frame | |
//! | `plant.LINK.inertia` | kg m^2 about the CoM (`physical_inertia` only) | |
//! | `plant.fuel_depletion` | fraction of the base's mass and inertia gone, [0, 1) | 0 |
//! | `initial.q.J`, `initial.qd.J`, `target.q.J` | m or rad (per s) | the scenario's |
//! | `actuators.scale_factor.J`, `actuators.bias.J`, `actuators.time_constant_s.J` | 1, N or N m, s | `[actuators]` (ideal) |
//! | `sensors.q_bias.J`, `sensors.qd_bias.J` | m or rad (per s) | `[sensors]` (0) |
//! | `sensors.GROUP.q_noise_sd`, `.qd_noise_sd`, `.delay_ticks` | one value for the group | `[sensors]` |
//! | `controller.gain_period_ticks`, `controller.gain_latency_ticks` | ticks | the scenario's |
//!
//! LINK is a link name or `*` (every link with mass); J is a joint name, a joint group
//! (`base_position`, `base_attitude`, `right_arm`, `left_arm`, `other`) or `all`. A pattern
//! expands to one parameter per link or joint, each drawing from its own stream (its name).

use super::inertia;
use super::rng::Stream;
use super::spec::{DispersionSpec, Dist, Entry};
use crate::output::joints::{groups, Joints};
use crate::scenario::{GainSchedule, LawChoice, MAX_GAIN_TICKS};
use crate::sensors::MAX_SENSOR_DELAY_TICKS;
use crate::setup::{Readback, RunSetup};
use serde::{Deserialize, Serialize};

/// One dispersible parameter of a run.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    Mass(usize),
    Com(usize, usize),
    Inertia(usize),
    FuelDepletion(usize),
    InitialQ(usize),
    InitialQd(usize),
    TargetQ(usize),
    ActScale(usize),
    ActBias(usize),
    ActTau(usize),
    SensorQBias(usize),
    SensorQdBias(usize),
    SensorQNoise(Vec<usize>),
    SensorQdNoise(Vec<usize>),
    SensorDelay(Vec<usize>),
    GainPeriod,
    GainLatency,
}

/// A drawn or applied value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Value {
    Ticks(u64),
    Real(f64),
    Inertia([[f64; 3]; 3]),
}

impl Value {
    /// The number a table or a figure shows (an inertia: its trace).
    pub fn scalar(&self) -> f64 {
        match self {
            Value::Ticks(t) => *t as f64,
            Value::Real(v) => *v,
            Value::Inertia(i) => i[0][0] + i[1][1] + i[2][2],
        }
    }
}

/// A resolved parameter: its name (its stream), what it sets, its distribution in SI.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub name: String,
    pub target: Target,
    pub dist: Dist,
    pub relative: bool,
}

/// A value drawn for a run, with the redraws it needed.
#[derive(Clone, Debug, PartialEq)]
pub struct Drawn {
    pub value: Value,
    pub redraws: u32,
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// The coordinates a joint pattern names: a joint, a group or `all`.
fn joint_set(j: &Joints, who: &str) -> Option<Vec<usize>> {
    if who == "all" {
        return Some((0..j.len()).collect());
    }
    if let Some(i) = j.names.iter().position(|n| n == who) {
        return Some(vec![i]);
    }
    groups(j)
        .into_iter()
        .find(|g| g.key == who)
        .map(|g| g.indices)
}

/// The links a link pattern names: a link or `*` (every link with mass), as joint indices.
fn link_set<const N: usize>(s: &RunSetup<N>, who: &str) -> Option<Vec<usize>> {
    let js = &s.plant_model.joints;
    if who == "*" {
        return Some((0..N).filter(|&i| js[i].inertia.mass > 0.0).collect());
    }
    js.iter().position(|j| j.link == who).map(|i| vec![i])
}

/// Expand a pattern into (name, target) pairs; `None` when the pattern is not a parameter.
fn expand<const N: usize>(
    p: &str,
    s: &RunSetup<N>,
    j: &Joints,
) -> Result<Vec<(String, Target)>, String> {
    let parts: Vec<&str> = p.split('.').collect();
    let link = |who: &str| link_set(s, who).ok_or_else(|| no_such("link", who, s));
    let joint = |who: &str| {
        joint_set(j, who).ok_or_else(|| {
            format!(
                "no joint or joint group '{who}' in the model (joints {}; groups base_position, base_attitude, right_arm, left_arm, other, all)",
                j.names.join(", ")
            )
        })
    };
    let lname = |i: usize| s.plant_model.joints[i].link.to_string();
    let per_joint = |who: &str, prefix: &str, t: fn(usize) -> Target| {
        joint(who).map(|v| {
            v.into_iter()
                .map(|i| (format!("{prefix}.{}", j.names[i]), t(i)))
                .collect::<Vec<_>>()
        })
    };
    Ok(match parts.as_slice() {
        ["plant", "fuel_depletion"] => {
            let b = &s.scenario.plant_model.base_link;
            let i = link(b)?[0];
            vec![(p.to_string(), Target::FuelDepletion(i))]
        }
        ["plant", who, "mass"] => link(who)?
            .into_iter()
            .map(|i| (format!("plant.{}.mass", lname(i)), Target::Mass(i)))
            .collect(),
        ["plant", who, "inertia"] => link(who)?
            .into_iter()
            .map(|i| (format!("plant.{}.inertia", lname(i)), Target::Inertia(i)))
            .collect(),
        ["plant", who, "com", rest @ ..] => {
            let axes: Vec<usize> = match rest {
                [] => vec![0, 1, 2],
                [a] => match AXES.iter().position(|x| x == a) {
                    Some(k) => vec![k],
                    None => return Err(format!("com axis '{a}': must be x, y or z")),
                },
                _ => return Err("not a parameter name".into()),
            };
            let mut out = Vec::new();
            for i in link(who)? {
                for &k in &axes {
                    out.push((
                        format!("plant.{}.com.{}", lname(i), AXES[k]),
                        Target::Com(i, k),
                    ));
                }
            }
            out
        }
        ["initial", "q", who] => per_joint(who, "initial.q", Target::InitialQ)?,
        ["initial", "qd", who] => per_joint(who, "initial.qd", Target::InitialQd)?,
        ["target", "q", who] => per_joint(who, "target.q", Target::TargetQ)?,
        ["actuators", "scale_factor", who] => {
            per_joint(who, "actuators.scale_factor", Target::ActScale)?
        }
        ["actuators", "bias", who] => per_joint(who, "actuators.bias", Target::ActBias)?,
        ["actuators", "time_constant_s", who] => {
            per_joint(who, "actuators.time_constant_s", Target::ActTau)?
        }
        ["sensors", "q_bias", who] => per_joint(who, "sensors.q_bias", Target::SensorQBias)?,
        ["sensors", "qd_bias", who] => per_joint(who, "sensors.qd_bias", Target::SensorQdBias)?,
        ["sensors", group, what @ ("q_noise_sd" | "qd_noise_sd" | "delay_ticks")] => {
            let idx = groups(j)
                .into_iter()
                .find(|g| g.key == *group)
                .map(|g| g.indices)
                .ok_or_else(|| format!("no joint group '{group}' in the model"))?;
            let t = match *what {
                "q_noise_sd" => Target::SensorQNoise(idx),
                "qd_noise_sd" => Target::SensorQdNoise(idx),
                _ => Target::SensorDelay(idx),
            };
            vec![(p.to_string(), t)]
        }
        ["controller", "gain_period_ticks"] => vec![(p.to_string(), Target::GainPeriod)],
        ["controller", "gain_latency_ticks"] => vec![(p.to_string(), Target::GainLatency)],
        _ => return Err("not a parameter name (see docs/monte_carlo.md for the names)".into()),
    })
}

fn no_such<const N: usize>(what: &str, who: &str, s: &RunSetup<N>) -> String {
    let names: Vec<&str> = s
        .plant_model
        .joints
        .iter()
        .filter(|j| j.inertia.mass > 0.0)
        .map(|j| j.link)
        .collect();
    format!(
        "no {what} '{who}' in the model (links with mass: {}; or *)",
        names.join(", ")
    )
}

/// Whether the target's value is an angle (so `unit = "deg"` applies).
fn angular(t: &Target, j: &Joints) -> bool {
    match t {
        Target::InitialQ(i)
        | Target::InitialQd(i)
        | Target::TargetQ(i)
        | Target::SensorQBias(i)
        | Target::SensorQdBias(i) => j.revolute[*i],
        Target::SensorQNoise(v) | Target::SensorQdNoise(v) => v.iter().all(|i| j.revolute[*i]),
        _ => false,
    }
}

/// Inclusive tick range of a tick-valued target.
fn tick_range(t: &Target) -> Option<(u64, u64)> {
    match t {
        Target::GainPeriod => Some((1, MAX_GAIN_TICKS)),
        Target::GainLatency => Some((0, MAX_GAIN_TICKS)),
        Target::SensorDelay(_) => Some((0, MAX_SENSOR_DELAY_TICKS)),
        _ => None,
    }
}

/// The parameters of `spec` for the run setup `s`, each error naming the pattern.
pub fn resolve<const N: usize>(
    spec: &DispersionSpec,
    s: &RunSetup<N>,
) -> Result<Vec<Param>, String> {
    let j = Joints::from_model(&s.plant_model);
    // (parameter, pattern, whether the pattern is specific): a pattern naming a link or a joint
    // overrides a wildcard (`*`), group or `all` pattern that also covers its parameters.
    let mut out: Vec<(Param, String, bool)> = Vec::new();
    for e in &spec.entries {
        let field = format!("dispersions.parameters.\"{}\"", e.pattern);
        let named = expand(&e.pattern, s, &j).map_err(|m| format!("{field}: {m}"))?;
        let last = e.pattern.rsplit('.').next().unwrap_or("");
        let alone = !(e.pattern.contains('*')
            || last == "all"
            || crate::scenario::realism::GROUP_KEYS.contains(&last));
        for (name, target) in named {
            let p = param(e, name, target, s, &j).map_err(|m| format!("{field}: {m}"))?;
            match out.iter().position(|(q, _, _)| q.name == p.name) {
                None => out.push((p, e.pattern.clone(), alone)),
                Some(k) if out[k].2 != alone => {
                    if alone {
                        out[k] = (p, e.pattern.clone(), alone);
                    }
                }
                Some(k) => {
                    return Err(format!(
                        "{field}: {} is also dispersed by \"{}\" (one entry per parameter)",
                        p.name, out[k].1
                    ))
                }
            }
        }
    }
    out.sort_by(|a, b| a.0.name.cmp(&b.0.name));
    let params: Vec<Param> = out.into_iter().map(|(p, _, _)| p).collect();
    refuse_fuel_with_base(&params, s)?;
    Ok(params)
}

/// Fuel depletion scales the base's mass and inertia: beside a dispersion of either, the
/// applied value would no longer be the drawn one.
fn refuse_fuel_with_base<const N: usize>(params: &[Param], s: &RunSetup<N>) -> Result<(), String> {
    let Some(b) = params.iter().find_map(|p| match p.target {
        Target::FuelDepletion(b) => Some(b),
        _ => None,
    }) else {
        return Ok(());
    };
    match params
        .iter()
        .find(|p| matches!(p.target, Target::Mass(i) | Target::Inertia(i) if i == b))
    {
        Some(p) => Err(format!(
            "dispersions.parameters: plant.fuel_depletion and {} both change the base '{}' (disperse one)",
            p.name, s.plant_model.joints[b].link
        )),
        None => Ok(()),
    }
}

fn param<const N: usize>(
    e: &Entry,
    name: String,
    target: Target,
    s: &RunSetup<N>,
    j: &Joints,
) -> Result<Param, String> {
    let mut dist = e.dist.clone();
    if e.deg {
        if !angular(&target, j) {
            return Err(format!("unit = \"deg\": {name} is not an angle"));
        }
        dist = dist.scaled(1f64.to_radians());
    }
    let inertia = matches!(target, Target::Inertia(_));
    let physical = matches!(dist, Dist::PhysicalInertia { .. });
    if inertia != physical {
        return Err(if inertia {
            format!("{name}: an inertia takes dist = \"physical_inertia\"")
        } else {
            format!("{name}: dist = \"physical_inertia\" is for plant.LINK.inertia only")
        });
    }
    if let Some((lo, hi)) = tick_range(&target) {
        check_ticks(&name, &dist, lo, hi)?;
    }
    if matches!(target, Target::GainPeriod | Target::GainLatency)
        && s.scenario.law == LawChoice::OpenLoopFl
    {
        return Err(format!("{name}: law = \"open_loop_fl\" solves no gain"));
    }
    if e.relative && nominal(&target, s).scalar() == 0.0 {
        return Err(format!(
            "relative = true: the nominal of {name} is 0 (give an absolute deviation)"
        ));
    }
    Ok(Param {
        name,
        target,
        dist,
        relative: e.relative,
    })
}

fn check_ticks(name: &str, d: &Dist, lo: u64, hi: u64) -> Result<(), String> {
    let whole = |v: f64| v.fract() == 0.0 && v >= lo as f64 && v <= hi as f64;
    let ok = match d {
        Dist::Choice(v) => v.iter().all(|x| whole(*x)),
        Dist::Fixed(v) => whole(*v),
        Dist::Uniform { lo: a, hi: b } => whole(*a) && whole(*b),
        _ => false,
    };
    if ok {
        Ok(())
    } else {
        Err(format!(
            "{name}: a tick count takes dist = \"choice\", \"fixed\" or \"uniform\" with whole numbers from {lo} to {hi}"
        ))
    }
}

/// The nominal value of a target in the setup.
pub fn nominal<const N: usize>(t: &Target, s: &RunSetup<N>) -> Value {
    let m = &s.plant_model.joints;
    let sc = &s.scenario;
    let act = |f: &dyn Fn(&crate::actuators::ActuatorSettings) -> f64| {
        Value::Real(s.actuators.as_ref().map_or(0.0, f))
    };
    let sen = |f: &dyn Fn(&crate::sensors::SensorSettings) -> f64| {
        Value::Real(s.sensors.as_ref().map_or(0.0, f))
    };
    let (p, l) = crate::output::names::schedule_ticks(sc.gain_schedule);
    match t {
        Target::Mass(i) => Value::Real(m[*i].inertia.mass),
        Target::Com(i, k) => Value::Real(m[*i].inertia.com[*k]),
        Target::Inertia(i) => Value::Inertia(m[*i].inertia.inertia_com),
        Target::FuelDepletion(_) => Value::Real(0.0),
        Target::InitialQ(i) => Value::Real(sc.q0[*i]),
        Target::InitialQd(i) => Value::Real(sc.qd0[*i]),
        Target::TargetQ(i) => Value::Real(sc.q_ref[*i]),
        Target::ActScale(i) => act(&|a| a.scale_factor[*i]),
        Target::ActBias(i) => act(&|a| a.bias[*i]),
        Target::ActTau(i) => act(&|a| a.time_constant_s[*i]),
        Target::SensorQBias(i) => sen(&|x| x.q_bias[*i]),
        Target::SensorQdBias(i) => sen(&|x| x.qd_bias[*i]),
        Target::SensorQNoise(v) => sen(&|x| x.q_noise_sd[v[0]]),
        Target::SensorQdNoise(v) => sen(&|x| x.qd_noise_sd[v[0]]),
        Target::SensorDelay(v) => {
            Value::Ticks(s.sensors.as_ref().map_or(0, |x| x.delay_ticks[v[0]]))
        }
        Target::GainPeriod => Value::Ticks(p),
        Target::GainLatency => Value::Ticks(l),
    }
}

/// Whether a drawn value obeys the parameter's physical rule (else it is redrawn).
fn admissible(t: &Target, v: &Value) -> bool {
    match (t, v) {
        (Target::Mass(_), Value::Real(x)) => *x > 0.0,
        (Target::Inertia(_), Value::Inertia(i)) => inertia::is_physical(i),
        (Target::FuelDepletion(_), Value::Real(x)) => (0.0..1.0).contains(x),
        (Target::ActScale(_), Value::Real(x)) => *x > -1.0 && *x < 1.0,
        (Target::ActTau(_), Value::Real(x)) => (0.0..=10.0).contains(x),
        (Target::SensorQNoise(_) | Target::SensorQdNoise(_), Value::Real(x)) => *x >= 0.0,
        (_, Value::Real(x)) => x.is_finite(),
        _ => true,
    }
}

/// A deviation (or, for choice and fixed, a value) of a scalar distribution.
pub fn deviation(d: &Dist, s: &mut Stream) -> f64 {
    match d {
        Dist::Normal { mean, sd } => mean + sd * s.normal(),
        Dist::TruncatedNormal { mean, sd, lo, hi } => loop {
            let x = mean + sd * s.normal();
            if (*lo..=*hi).contains(&x) {
                break x;
            }
        },
        Dist::Uniform { lo, hi } => s.uniform_in(*lo, *hi),
        Dist::Choice(v) => v[s.integer_in(0, v.len() as u64 - 1) as usize],
        Dist::Fixed(v) => *v,
        Dist::PhysicalInertia { .. } => 0.0,
    }
}

/// One draw of parameter `p` around `nominal`, from stream `s`.
fn draw_once(p: &Param, nominal: &Value, s: &mut Stream) -> Value {
    match (&p.dist, nominal) {
        (Dist::PhysicalInertia { moments, rotation }, Value::Inertia(i0)) => {
            Value::Inertia(inertia::draw(i0, moments, rotation, s, deviation))
        }
        (Dist::Uniform { lo, hi }, Value::Ticks(_)) => {
            Value::Ticks(s.integer_in(*lo as u64, *hi as u64))
        }
        (d, Value::Ticks(_)) => Value::Ticks(deviation(d, s) as u64),
        (d, n) => {
            let x = deviation(d, s);
            let n = n.scalar();
            Value::Real(match (d.is_deviation(), p.relative) {
                (false, _) => x,
                (true, true) => n * (1.0 + x),
                (true, false) => n + x,
            })
        }
    }
}

/// The values of run seed `seed`, one per parameter from its own stream, each redrawn (at
/// most `spec.max_redraws` times) until it obeys its physical rule.
pub fn sample<const N: usize>(
    params: &[Param],
    spec: &DispersionSpec,
    s: &RunSetup<N>,
    seed: u64,
) -> Result<Vec<Drawn>, String> {
    params
        .iter()
        .map(|p| {
            let mut stream = Stream::new(seed, &p.name);
            let n = nominal(&p.target, s);
            for redraws in 0..=spec.max_redraws {
                let value = draw_once(p, &n, &mut stream);
                if admissible(&p.target, &value) {
                    return Ok(Drawn { value, redraws });
                }
            }
            Err(format!(
                "{}: no admissible draw in {} tries (its rule: positive mass, physical inertia, fraction in range); narrow its distribution",
                p.name,
                spec.max_redraws + 1
            ))
        })
        .collect()
}

/// Put `values` (one per parameter, in order) into the run's setup.
pub fn apply<const N: usize>(s: &mut RunSetup<N>, params: &[Param], values: &[Value]) {
    for (p, v) in params.iter().zip(values) {
        let x = v.scalar();
        let ticks = match v {
            Value::Ticks(t) => *t,
            _ => 0,
        };
        let m = &mut s.plant_model.joints;
        match &p.target {
            Target::Mass(i) => m[*i].inertia.mass = x,
            Target::Com(i, k) => m[*i].inertia.com[*k] = x,
            Target::Inertia(i) => {
                if let Value::Inertia(iv) = v {
                    m[*i].inertia.inertia_com = *iv;
                }
            }
            Target::FuelDepletion(i) => {
                let keep = 1.0 - x;
                m[*i].inertia.mass *= keep;
                m[*i]
                    .inertia
                    .inertia_com
                    .iter_mut()
                    .flatten()
                    .for_each(|e| *e *= keep);
            }
            Target::InitialQ(i) => s.scenario.q0[*i] = x,
            Target::InitialQd(i) => s.scenario.qd0[*i] = x,
            Target::TargetQ(i) => s.scenario.q_ref[*i] = x,
            Target::ActScale(i) => s.actuators_mut().scale_factor[*i] = x,
            Target::ActBias(i) => s.actuators_mut().bias[*i] = x,
            Target::ActTau(i) => s.actuators_mut().time_constant_s[*i] = x,
            Target::SensorQBias(i) => s.sensors_mut().q_bias[*i] = x,
            Target::SensorQdBias(i) => s.sensors_mut().qd_bias[*i] = x,
            Target::SensorQNoise(v) => v.iter().for_each(|i| s.sensors_mut().q_noise_sd[*i] = x),
            Target::SensorQdNoise(v) => v.iter().for_each(|i| s.sensors_mut().qd_noise_sd[*i] = x),
            Target::SensorDelay(v) => v
                .iter()
                .for_each(|i| s.sensors_mut().delay_ticks[*i] = ticks),
            Target::GainPeriod | Target::GainLatency => {
                let (mut p0, mut l0) =
                    crate::output::names::schedule_ticks(s.scenario.gain_schedule);
                if p.target == Target::GainPeriod {
                    p0 = ticks;
                } else {
                    l0 = ticks;
                }
                s.scenario.gain_schedule = GainSchedule::TwoRate {
                    period_ticks: p0,
                    latency_ticks: l0,
                };
            }
        }
    }
}

/// The value of each parameter read back from the plant and controller as constructed.
/// Fuel depletion is read as 1 - m / m0 of the base against the undispersed mass `m0`.
pub fn read_back<const N: usize>(
    params: &[Param],
    r: &Readback<N>,
    nominal_setup: &RunSetup<N>,
) -> Vec<Value> {
    let m = &r.plant_model.joints;
    let act = |f: &dyn Fn(&crate::actuators::ActuatorSettings) -> f64| {
        Value::Real(r.actuators.as_ref().map_or(f64::NAN, f))
    };
    let sen = |f: &dyn Fn(&crate::sensors::SensorSettings) -> f64| {
        Value::Real(r.sensors.as_ref().map_or(f64::NAN, f))
    };
    let (period, latency) = crate::output::names::schedule_ticks(r.schedule);
    params
        .iter()
        .map(|p| match &p.target {
            Target::Mass(i) => Value::Real(m[*i].inertia.mass),
            Target::Com(i, k) => Value::Real(m[*i].inertia.com[*k]),
            Target::Inertia(i) => Value::Inertia(m[*i].inertia.inertia_com),
            Target::FuelDepletion(i) => {
                let m0 = nominal_setup.plant_model.joints[*i].inertia.mass;
                Value::Real(1.0 - m[*i].inertia.mass / m0)
            }
            Target::InitialQ(i) => Value::Real(r.x0.q[*i]),
            Target::InitialQd(i) => Value::Real(r.x0.qd[*i]),
            Target::TargetQ(i) => Value::Real(r.q_ref[*i]),
            Target::ActScale(i) => act(&|a| a.scale_factor[*i]),
            Target::ActBias(i) => act(&|a| a.bias[*i]),
            Target::ActTau(i) => act(&|a| a.time_constant_s[*i]),
            Target::SensorQBias(i) => sen(&|x| x.q_bias[*i]),
            Target::SensorQdBias(i) => sen(&|x| x.qd_bias[*i]),
            Target::SensorQNoise(v) => sen(&|x| x.q_noise_sd[v[0]]),
            Target::SensorQdNoise(v) => sen(&|x| x.qd_noise_sd[v[0]]),
            Target::SensorDelay(v) => {
                Value::Ticks(r.sensors.as_ref().map_or(u64::MAX, |x| x.delay_ticks[v[0]]))
            }
            Target::GainPeriod => Value::Ticks(period),
            Target::GainLatency => Value::Ticks(latency),
        })
        .collect()
}
