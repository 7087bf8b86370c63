//! `summary.json`: what a run did (steps, final errors, torques, step times, the controller's
//! health, the open-loop check), written by `sms-sim run` and read back by `sms-sim compare`.
//! SI units (m, rad, N, N m); the final error of coordinate i is `q_i(t_end) - q_ref_i`.

use super::csv::Trajectory;
use super::joints::Joints;
use super::margins::{margins_summary, MarginsSummary};
use super::names::{law_name, schedule_ticks};
use crate::run::RunResult;
use crate::scenario::{GainSchedule, LawChoice, Scenario};
use crate::stats::Percentiles;
use controller::linalg::CarePath;
use controller::regulator::{GainSource, Mode};
use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::path::Path;

/// A per-joint map that keeps the joints' order in JSON.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointMap<T>(pub Vec<(String, T)>);

impl<T> JointMap<T> {
    pub fn get(&self, name: &str) -> Option<&T> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }
}

impl<T: Serialize> Serialize for JointMap<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for JointMap<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = JointMap<T>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a map from joint name to value")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Self::Value, A::Error> {
                let mut v = Vec::new();
                while let Some((k, x)) = a.next_entry::<String, T>()? {
                    v.push((k, x));
                }
                Ok(JointMap(v))
            }
        }
        d.deserialize_map(V(std::marker::PhantomData))
    }
}

/// Wall time of the control computation per step, us (`Summary::step_time_us` is `None`,
/// JSON null, when no step ran).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepTimes {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
    pub mean: f64,
}

/// Counts and worst figures of the controller's health over the run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HealthSummary {
    /// Steps that reported health (every step of a regulator; none for open-loop FL).
    pub steps: usize,
    /// Steps whose Riccati solve took the cold path (sign function).
    pub cold_steps: usize,
    /// Steps where the warm path was tried and abandoned for the cold one.
    pub fallbacks: usize,
    /// Steps that output the safe command (the step failed).
    pub safe_steps: usize,
    /// Largest relative CARE residual (stabilizing or anti-stabilizing).
    pub max_care_residual: f64,
    /// Largest relative residual of the finite-time Lyapunov equation.
    pub max_lyapunov_residual: f64,
    /// Most Newton / chord iterations of one CARE solution.
    pub max_care_iterations: usize,
    /// First step error, with its time.
    pub first_error: Option<String>,
}

/// When the regulator's gain was solved and how old it was at the commands (issue 13).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GainSummary {
    /// "per_tick" (every tick solves its own gain: `Controller::step`), "two_rate" (the gain
    /// renewed every `period_ticks` from the state `latency_ticks` earlier) or "none" (the
    /// open-loop test).
    pub schedule: String,
    pub period_ticks: u64,
    pub latency_ticks: u64,
    /// Age of the gain held at each command, ticks since its state (`None`: no command held a
    /// gain).
    pub gain_age_ticks: Option<AgeTicks>,
    /// Commands with the newest gain, its solve good.
    pub fresh_steps: usize,
    /// Commands with the newest gain held after failed solves (or too old, with no fallback).
    pub held_steps: usize,
    /// Commands with the arming LQR gain (the newest gain was too old).
    pub fallback_steps: usize,
}

/// Percentiles of the gain age, ticks.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AgeTicks {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
    pub mean: f64,
}

/// The open-loop feedback-linearisation check (section 5.1): plant acceleration against the
/// desired one, SI units.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OpenLoopSummary {
    /// Peak |qdd_des| of each coordinate.
    pub peak_abs_qdd_des: JointMap<f64>,
    /// Largest |qdd - qdd_des| at the control instants (where the torque is fresh).
    pub max_abs_error_at_update: JointMap<f64>,
    /// Largest |qdd - qdd_des| just before each update (end of the hold, where the held torque
    /// is oldest); equals the previous one when the torque is recomputed at every stage.
    pub max_abs_error_end_of_hold: JointMap<f64>,
    /// max over joints of max |error| (end of hold) / max over joints of peak |qdd_des|.
    pub relative_error: f64,
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The scenario's name.
    pub scenario: String,
    pub scenario_file: String,
    pub law: String,
    pub paper_table: Option<String>,
    pub duration: f64,
    pub control_rate_hz: f64,
    pub steps_planned: usize,
    pub steps_run: usize,
    /// Time of the final state.
    pub t_end: f64,
    pub completed: bool,
    pub failure: Option<String>,
    pub joints: Vec<String>,
    /// SI unit of each coordinate ("m" or "rad"); rates per s, forces N or N m.
    pub units: JointMap<String>,
    pub target: JointMap<f64>,
    /// q(t_end) - q_ref, m or rad.
    pub final_error: JointMap<f64>,
    /// qd(t_end), m/s or rad/s.
    pub final_rate: JointMap<f64>,
    /// Largest |u| over the run, N or N m.
    pub max_abs_u: JointMap<f64>,
    pub step_time_us: Option<StepTimes>,
    pub health: HealthSummary,
    /// Absent in summaries written before the two-rate law: the per-tick law.
    #[serde(default)]
    pub gain: GainSummary,
    /// The paper's section 4.1 check over the run (`None`: the open-loop test; absent in
    /// summaries written before it).
    #[serde(default)]
    pub margins: Option<MarginsSummary>,
    pub open_loop: Option<OpenLoopSummary>,
}

impl Summary {
    /// The joint names and kinds this summary describes.
    pub fn joints(&self) -> Joints {
        Joints {
            names: self.joints.clone(),
            revolute: self
                .joints
                .iter()
                .map(|n| self.units.get(n).map(|u| u == "rad").unwrap_or(false))
                .collect(),
        }
    }
    /// Final errors in the joints' order, SI.
    pub fn final_errors(&self) -> Vec<f64> {
        self.joints
            .iter()
            .map(|n| self.final_error.get(n).copied().unwrap_or(f64::NAN))
            .collect()
    }
}

fn per_joint<T>(joints: &Joints, f: impl Fn(usize) -> T) -> JointMap<T> {
    JointMap(
        joints
            .names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), f(i)))
            .collect(),
    )
}

/// The summary of a finished (or stopped) run.
pub fn summarize<const N: usize>(
    s: &Scenario,
    file: &Path,
    joints: &Joints,
    r: &RunResult<N>,
    tr: &Trajectory,
) -> Summary {
    let dt = 1.0 / s.control_rate_hz;
    let steps_planned = (s.duration * s.control_rate_hz).round() as usize;
    let steps_run = r.samples.len();
    // The final state is at the end of the last completed period (the start of the failed one
    // when the run stopped early).
    let completed = r.failure.is_none() && steps_run == steps_planned;
    let t_end = if completed {
        steps_planned as f64 * dt
    } else {
        r.samples.last().map(|x| x.t).unwrap_or(0.0)
    };

    let times: Vec<f64> = r.samples.iter().map(|x| x.step_us).collect();
    let step_time_us = Percentiles::of(&times).map(|p| StepTimes {
        p50: p.p50,
        p99: p.p99,
        max: p.max,
        mean: p.mean,
    });

    let health = health_summary(&r.samples);
    let gain = gain_summary(s, &r.samples);
    let open_loop = open_loop_summary(joints, tr);

    Summary {
        scenario: s.name.clone(),
        scenario_file: file.display().to_string(),
        law: law_name(s.law).to_string(),
        paper_table: s.paper_table.clone(),
        duration: s.duration,
        control_rate_hz: s.control_rate_hz,
        steps_planned,
        steps_run,
        t_end,
        completed,
        failure: r.failure.clone(),
        joints: joints.names.clone(),
        units: per_joint(joints, |i| joints.si_unit(i).to_string()),
        target: per_joint(joints, |i| r.q_ref[i]),
        final_error: per_joint(joints, |i| r.final_q[i] - r.q_ref[i]),
        final_rate: per_joint(joints, |i| r.final_qd[i]),
        max_abs_u: per_joint(joints, |i| {
            r.samples.iter().fold(0.0f64, |m, x| m.max(x.u[i].abs()))
        }),
        step_time_us,
        health,
        gain,
        margins: margins_summary(&r.samples),
        open_loop,
    }
}

/// The gain schedule of the run and the sources and ages of the gains its commands used.
fn gain_summary<const N: usize>(s: &Scenario, samples: &[crate::run::Sample<N>]) -> GainSummary {
    let (period_ticks, latency_ticks) = schedule_ticks(s.gain_schedule);
    let schedule = match (s.law, s.gain_schedule) {
        (LawChoice::OpenLoopFl, _) => "none",
        (_, GainSchedule::PerTick) => "per_tick",
        (_, GainSchedule::TwoRate { .. }) => "two_rate",
    };
    let mut g = GainSummary {
        schedule: schedule.to_string(),
        period_ticks,
        latency_ticks,
        ..Default::default()
    };
    let mut ages = Vec::with_capacity(samples.len());
    for h in samples.iter().filter_map(|x| x.health.as_ref()) {
        match h.source {
            Some(GainSource::Fresh) => g.fresh_steps += 1,
            Some(GainSource::Held { .. }) => g.held_steps += 1,
            Some(GainSource::Fallback) => g.fallback_steps += 1,
            None => {}
        }
        if let Some(a) = h.gain_age {
            ages.push(a.ticks as f64);
        }
    }
    g.gain_age_ticks = Percentiles::of(&ages).map(|p| AgeTicks {
        p50: p.p50,
        p99: p.p99,
        max: p.max,
        mean: p.mean,
    });
    g
}

/// Counts and worst figures of the regulator's health over the samples (open-loop samples
/// carry no health and are not counted).
fn health_summary<const N: usize>(samples: &[crate::run::Sample<N>]) -> HealthSummary {
    let mut health = HealthSummary::default();
    for x in samples {
        let Some(h) = &x.health else { continue };
        health.steps += 1;
        if h.mode == Mode::Safe {
            health.safe_steps += 1;
        }
        if let Some(c) = &h.care {
            health.cold_steps += usize::from(c.path == CarePath::Cold);
            health.fallbacks += usize::from(c.fallback.is_some());
            health.max_care_residual = health.max_care_residual.max(c.max_residual());
            health.max_care_iterations = health
                .max_care_iterations
                .max(c.stabilizing.map_or(0, |s| s.iterations))
                .max(c.antistabilizing.map_or(0, |s| s.iterations));
        }
        if let Some(r) = h.lyapunov_residual.filter(|r| r.is_finite()) {
            health.max_lyapunov_residual = health.max_lyapunov_residual.max(r);
        }
        if health.first_error.is_none() {
            if let Some(e) = &h.error {
                health.first_error = Some(format!("t = {:.3} s: {e:?}", x.t));
            }
        }
    }

    health
}

/// The open-loop test's acceleration errors (section 5.1); `None` for closed-loop runs.
fn open_loop_summary(joints: &Joints, tr: &Trajectory) -> Option<OpenLoopSummary> {
    (!tr.qdd_des.is_empty()).then(|| {
        let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let peak = per_joint(joints, |i| max_abs(&tr.qdd_des[i]));
        let at_update = per_joint(joints, |i| {
            tr.qdd[i]
                .iter()
                .zip(&tr.qdd_des[i])
                .fold(0.0f64, |m, (a, d)| m.max((a - d).abs()))
        });
        let hold = per_joint(joints, |i| max_abs(&tr.qdd_err_hold[i]));
        let peak_all = peak.0.iter().fold(0.0f64, |m, (_, v)| m.max(*v));
        let err_all = hold
            .0
            .iter()
            .chain(&at_update.0)
            .fold(0.0f64, |m, (_, v)| m.max(*v));
        OpenLoopSummary {
            peak_abs_qdd_des: peak,
            max_abs_error_at_update: at_update,
            max_abs_error_end_of_hold: hold,
            relative_error: if peak_all > 0.0 {
                err_all / peak_all
            } else {
                f64::NAN
            },
        }
    })
}

/// Read `summary.json` of a run directory.
pub fn read_summary(dir: &Path) -> Result<Summary, String> {
    let p = dir.join("summary.json");
    let text =
        std::fs::read_to_string(&p).map_err(|e| format!("{}: cannot read: {e}", p.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_map_keeps_order() {
        let m = JointMap(vec![("z".to_string(), 1.0), ("a".to_string(), 2.0)]);
        let s = serde_json::to_string(&m).unwrap();
        assert_eq!(s, r#"{"z":1.0,"a":2.0}"#);
        let back: JointMap<f64> = serde_json::from_str(&s).unwrap();
        assert_eq!(back, m);
    }

    /// A run that stopped before its first step has no step times: `None`, JSON null (not a
    /// NaN placeholder), and the health line says so; its final error is the initial one.
    #[test]
    fn a_run_without_steps_has_no_step_times() {
        let model = controller::models::SMS20;
        let joints = Joints::from_model(&model);
        let text = include_str!("../../../scenarios/paper_regulation.toml");
        let s = Scenario::parse(text, &joints.revolute).unwrap();
        let q_ref = nalgebra::SVector::<f64, 20>::from_column_slice(&s.q_ref);
        let r = RunResult::<20> {
            samples: Vec::new(),
            final_q: nalgebra::SVector::zeros(),
            final_qd: nalgebra::SVector::zeros(),
            q_ref,
            gain_schedule: GainSchedule::PerTick,
            failure: Some("t = 0.000 s: plant: test".into()),
        };
        let summary = summarize(&s, Path::new("x.toml"), &joints, &r, &Trajectory::default());
        assert_eq!(summary.step_time_us, None);
        assert!(!summary.completed);
        assert_eq!(summary.final_error.get(&joints.names[0]), Some(&-q_ref[0]));
        let json: serde_json::Value = serde_json::to_value(&summary).unwrap();
        assert!(json["step_time_us"].is_null());
        let back: Summary = serde_json::from_value(json).unwrap();
        assert_eq!(back.step_time_us, None);
        assert!(crate::output::tables::health_line(&summary).starts_with("control step: none ran"));
    }
}
