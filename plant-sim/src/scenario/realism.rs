//! The scenario's realism sections (issue 23), each off when absent: `[actuators]` (limits,
//! lag, scale-factor error, bias per generalized force), `[sensors.<group>]` (noise, bias and
//! delay per joint group) and `[criteria]` (what a campaign run must meet, and the bounds that
//! stop a run). Groups are the output's joint groups: `base_position`, `base_attitude`,
//! `right_arm`, `left_arm`, `other` (`crate::output::joints::groups`).

use super::{check_all, resolve_weight, AngleUnit, WeightFile};
use crate::actuators::ActuatorSettings;
use crate::output::joints::{groups, Joints};
use crate::sensors::{SensorSettings, MAX_SENSOR_DELAY_TICKS};
use serde::Deserialize;
use std::path::Path;

/// The joint-group keys a section may name.
pub const GROUP_KEYS: [&str; 5] = [
    "base_position",
    "base_attitude",
    "right_arm",
    "left_arm",
    "other",
];

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ActuatorsFile {
    /// Largest |u_i| (N, N m), list or block notation, or "urdf" (the model's `<limit effort>`s);
    /// default: `[limits] max_abs_u`, or none.
    max_abs_u: Option<WeightFile>,
    /// First-order lag time constants, s (0: no lag).
    time_constant_s: Option<WeightFile>,
    /// Scale-factor errors (0.01: 1 % too strong).
    scale_factor: Option<WeightFile>,
    /// Biases, N or N m.
    bias: Option<WeightFile>,
}

/// The URDF that `[actuators] max_abs_u = "urdf"` takes its `<limit effort>`s from: the
/// scenario's `model`, relative to the directory of the scenario's file, or the built-in robot.
pub(super) struct ModelUrdf<'a> {
    pub model: Option<&'a str>,
    pub dir: Option<&'a Path>,
}

impl ModelUrdf<'_> {
    /// Every joint's effort, in coordinate order, for `n` coordinates; a joint without one is
    /// an error naming it.
    fn efforts(&self, n: usize) -> Result<Vec<f64>, String> {
        const FIELD: &str = "actuators.max_abs_u = \"urdf\"";
        let desc = match self.model {
            None => urdf_import::parse_urdf(crate::model_loader::DEFAULT_URDF)
                .map_err(|e| format!("{FIELD}: the built-in model: {e}"))?,
            Some(m) => {
                let path = self.dir.unwrap_or(Path::new(".")).join(m);
                urdf_import::load_urdf(&path)
                    .map_err(|e| format!("{FIELD}: model = \"{m}\": {e}"))?
            }
        };
        if desc.joints.len() != n {
            return Err(format!(
                "{FIELD}: the model has {} joints, the scenario {n} coordinates",
                desc.joints.len()
            ));
        }
        let missing: Vec<&str> = (desc.joints.iter())
            .filter(|j| j.effort.is_none())
            .map(|j| j.name.as_str())
            .collect();
        if !missing.is_empty() {
            return Err(format!(
                "{FIELD}: no <limit effort> on joint{} {} of model '{}'",
                if missing.len() > 1 { "s" } else { "" },
                missing.join(", "),
                desc.name
            ));
        }
        Ok(desc.joints.iter().filter_map(|j| j.effort).collect())
    }
}

/// `[actuators]` checked, for `n` coordinates; `limits` is `[limits] max_abs_u` (refused
/// beside `actuators.max_abs_u`); `max_abs_u = "urdf"` takes the limits from `urdf`.
pub(super) fn actuators(
    a: &ActuatorsFile,
    n: usize,
    limits: Option<&[f64]>,
    urdf: &ModelUrdf,
) -> Result<ActuatorSettings, String> {
    let mut s = ActuatorSettings::ideal(n);
    let read = |w: &Option<WeightFile>, field: &str, out: &mut Vec<f64>| -> Result<(), String> {
        if let Some(w) = w {
            *out = resolve_weight(w, field, n, None)?;
        }
        Ok(())
    };
    match (&a.max_abs_u, limits) {
        (Some(_), Some(_)) => {
            return Err("actuators.max_abs_u: [limits] max_abs_u is also set (keep one)".into())
        }
        (None, Some(l)) => s.max_abs_u = l.to_vec(),
        (Some(WeightFile::Text(t)), None) if t.trim() == "urdf" => s.max_abs_u = urdf.efforts(n)?,
        _ => read(&a.max_abs_u, "actuators.max_abs_u", &mut s.max_abs_u)?,
    }
    check_all("actuators.max_abs_u", &s.max_abs_u, |x| x > 0.0, "> 0")?;
    read(
        &a.time_constant_s,
        "actuators.time_constant_s",
        &mut s.time_constant_s,
    )?;
    check_all(
        "actuators.time_constant_s",
        &s.time_constant_s,
        |x| x.is_finite() && (0.0..=10.0).contains(&x),
        "finite, from 0 to 10 s",
    )?;
    read(
        &a.scale_factor,
        "actuators.scale_factor",
        &mut s.scale_factor,
    )?;
    check_all(
        "actuators.scale_factor",
        &s.scale_factor,
        |x| x.is_finite() && x > -1.0 && x < 1.0,
        "finite, between -1 and 1 (a fraction of the command)",
    )?;
    read(&a.bias, "actuators.bias", &mut s.bias)?;
    check_all("actuators.bias", &s.bias, f64::is_finite, "finite")?;
    Ok(s)
}

/// One joint group's sensor errors as written.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GroupSensorFile {
    #[serde(default)]
    pub unit: AngleUnit,
    #[serde(default)]
    pub q_noise_sd: f64,
    #[serde(default)]
    pub qd_noise_sd: f64,
    #[serde(default)]
    pub q_bias: f64,
    #[serde(default)]
    pub qd_bias: f64,
    #[serde(default)]
    pub delay_ticks: u64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SensorsFile {
    /// Seed of the noise stream of a single run (`sms-sim run`; a campaign uses each run's
    /// seed).
    #[serde(default)]
    seed: u64,
    base_position: Option<GroupSensorFile>,
    base_attitude: Option<GroupSensorFile>,
    right_arm: Option<GroupSensorFile>,
    left_arm: Option<GroupSensorFile>,
    other: Option<GroupSensorFile>,
}

/// `[sensors]` checked: the noise seed and each named group's errors (resolved to
/// coordinates by [`SensorSpec::settings`] once the model's joints are known).
#[derive(Clone, Debug, PartialEq)]
pub struct SensorSpec {
    pub seed: u64,
    pub groups: Vec<(&'static str, GroupSensorFile)>,
}

pub(super) fn sensors(f: &SensorsFile) -> Result<SensorSpec, String> {
    let all = [
        &f.base_position,
        &f.base_attitude,
        &f.right_arm,
        &f.left_arm,
        &f.other,
    ];
    let mut groups = Vec::new();
    for (key, g) in GROUP_KEYS.iter().zip(all) {
        let Some(g) = g else { continue };
        for (name, v) in [("q_noise_sd", g.q_noise_sd), ("qd_noise_sd", g.qd_noise_sd)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "sensors.{key}.{name} = {v}: must be finite and >= 0"
                ));
            }
        }
        for (name, v) in [("q_bias", g.q_bias), ("qd_bias", g.qd_bias)] {
            if !v.is_finite() {
                return Err(format!("sensors.{key}.{name} = {v}: must be finite"));
            }
        }
        if g.delay_ticks > MAX_SENSOR_DELAY_TICKS {
            return Err(format!(
                "sensors.{key}.delay_ticks = {}: must be at most {MAX_SENSOR_DELAY_TICKS}",
                g.delay_ticks
            ));
        }
        groups.push((*key, g.clone()));
    }
    Ok(SensorSpec {
        seed: f.seed,
        groups,
    })
}

/// The index sets of the groups a section names, for the model's `joints`; a named group the
/// model lacks is an error naming `section.group`.
pub fn group_indices(
    section: &str,
    keys: impl Iterator<Item = &'static str>,
    joints: &Joints,
) -> Result<Vec<(&'static str, Vec<usize>)>, String> {
    let have = groups(joints);
    keys.map(|k| match have.iter().find(|g| g.key == k) {
        Some(g) => Ok((k, g.indices.clone())),
        None => Err(format!(
            "{section}.{k}: the model has no joint in this group"
        )),
    })
    .collect()
}

impl SensorSpec {
    /// Per-coordinate settings for the model's `joints` (angles converted where a group says
    /// `unit = "deg"`).
    pub fn settings(&self, joints: &Joints) -> Result<SensorSettings, String> {
        let mut s = SensorSettings::exact(joints.len());
        let idx = group_indices("sensors", self.groups.iter().map(|(k, _)| *k), joints)?;
        for ((_, g), (_, indices)) in self.groups.iter().zip(idx) {
            for i in indices {
                let a = |v: f64| {
                    if joints.revolute[i] && g.unit == AngleUnit::Deg {
                        v.to_radians()
                    } else {
                        v
                    }
                };
                s.q_noise_sd[i] = a(g.q_noise_sd);
                s.qd_noise_sd[i] = a(g.qd_noise_sd);
                s.q_bias[i] = a(g.q_bias);
                s.qd_bias[i] = a(g.qd_bias);
                s.delay_ticks[i] = g.delay_ticks;
            }
        }
        Ok(s)
    }
}

/// A bound per joint group as written (`{ base_position = 0.05, right_arm = 1.0 }`).
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GroupBounds {
    pub base_position: Option<f64>,
    pub base_attitude: Option<f64>,
    pub right_arm: Option<f64>,
    pub left_arm: Option<f64>,
    pub other: Option<f64>,
}

impl GroupBounds {
    /// The bounds given, by group key, in SI (angles converted from degrees when `deg`).
    pub fn entries(&self, deg: bool) -> Vec<(&'static str, f64)> {
        let v = [
            self.base_position,
            self.base_attitude,
            self.right_arm,
            self.left_arm,
            self.other,
        ];
        GROUP_KEYS
            .iter()
            .zip(v)
            .filter_map(|(k, b)| {
                let angle = deg && *k != "base_position";
                b.map(|b| (*k, if angle { b.to_radians() } else { b }))
            })
            .collect()
    }
}

#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BaseRateFile {
    /// m/s.
    pub linear: Option<f64>,
    /// rad/s, or deg/s with `unit = "deg"`.
    pub angular: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CriteriaFile {
    #[serde(default)]
    unit: AngleUnit,
    #[serde(default)]
    final_error: GroupBounds,
    #[serde(default)]
    final_rate: GroupBounds,
    #[serde(default)]
    max_abs_u: GroupBounds,
    #[serde(default)]
    max_error: GroupBounds,
    #[serde(default)]
    max_base_rate: BaseRateFile,
    max_saturated_fraction: Option<f64>,
}

/// `[criteria]` checked, SI: what a campaign run must meet at its end (`final_*`, peak
/// actuator use, saturation), and the bounds whose crossing stops it (`max_error`,
/// `max_base_rate`: a run that leaves them is a failure).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Criteria {
    /// Largest |q - q_ref| of the group at the end.
    pub final_error: Vec<(&'static str, f64)>,
    /// Largest |qd| of the group at the end.
    pub final_rate: Vec<(&'static str, f64)>,
    /// Largest delivered |u| of the group over the run (N, N m).
    pub max_abs_u: Vec<(&'static str, f64)>,
    /// Largest |q - q_ref| of the group at any tick: leaving it stops the run.
    pub max_error: Vec<(&'static str, f64)>,
    /// Largest base speed (m/s) and base angular rate (norm of the Euler rates, rad/s) at any
    /// tick: leaving either stops the run.
    pub max_base_speed: Option<f64>,
    pub max_base_angular_rate: Option<f64>,
    /// Largest fraction of ticks with a clipped actuator.
    pub max_saturated_fraction: Option<f64>,
}

pub(super) fn criteria(f: &CriteriaFile) -> Result<Criteria, String> {
    let deg = f.unit == AngleUnit::Deg;
    let ang = |v: Option<f64>| v.map(|v| if deg { v.to_radians() } else { v });
    let c = Criteria {
        final_error: f.final_error.entries(deg),
        final_rate: f.final_rate.entries(deg),
        max_abs_u: f.max_abs_u.entries(false),
        max_error: f.max_error.entries(deg),
        max_base_speed: f.max_base_rate.linear,
        max_base_angular_rate: ang(f.max_base_rate.angular),
        max_saturated_fraction: f.max_saturated_fraction,
    };
    for (field, list) in [
        ("final_error", &c.final_error),
        ("final_rate", &c.final_rate),
        ("max_abs_u", &c.max_abs_u),
        ("max_error", &c.max_error),
    ] {
        for (k, v) in list {
            if !(v.is_finite() && *v > 0.0) {
                return Err(format!(
                    "criteria.{field}.{k} = {v}: must be a positive number"
                ));
            }
        }
    }
    for (field, v) in [
        ("max_base_rate.linear", c.max_base_speed),
        ("max_base_rate.angular", c.max_base_angular_rate),
        ("max_saturated_fraction", c.max_saturated_fraction),
    ] {
        if let Some(v) = v {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("criteria.{field} = {v}: must be a positive number"));
            }
        }
    }
    Ok(c)
}
