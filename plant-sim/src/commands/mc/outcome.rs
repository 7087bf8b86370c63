//! A campaign run's summary from how it ended and what its sink folded, and its verdict
//! against `[criteria]`: an error when it did not complete, a fail for each missed criterion
//! (and for any safe command), else a pass.

use super::campaign::{Campaign, N};
use super::sink::CampaignSink;
use crate::actuators::SaturationRecord;
use crate::output::campaign::manifest::seed_text;
use crate::output::campaign::run_files::{JointSaturation, RunSummary, SaturationSummary, Status};
use crate::output::summary::JointMap;
use crate::run::RunEnd;

fn per_group(c: &Campaign, v: &[f64]) -> JointMap<f64> {
    JointMap(
        c.groups
            .iter()
            .zip(v)
            .map(|(g, x)| (g.key.to_string(), *x))
            .collect(),
    )
}

fn saturation(c: &Campaign, r: &SaturationRecord, steps: u64, dt: f64) -> SaturationSummary {
    let joints = c
        .joints
        .names
        .iter()
        .enumerate()
        .filter(|(i, _)| r.ticks[*i] > 0)
        .map(|(i, n)| {
            let t = |k: Option<u64>| k.map_or(0.0, |k| k as f64 * dt);
            (
                n.clone(),
                JointSaturation {
                    ticks: r.ticks[i],
                    first_t: t(r.first_tick[i]),
                    last_t: t(r.last_tick[i]),
                },
            )
        })
        .collect();
    SaturationSummary {
        any_ticks: r.any_ticks,
        fraction: if steps > 0 {
            r.any_ticks as f64 / steps as f64
        } else {
            0.0
        },
        joints: JointMap(joints),
    }
}

/// The summary of a run that ended as `end` with `sink`'s figures.
pub fn summarize(
    c: &Campaign,
    index: u64,
    seed: u64,
    end: &RunEnd<N>,
    sink: &CampaignSink<'_, N>,
) -> RunSummary {
    let s = &c.scenario;
    let dt = 1.0 / s.control_rate_hz;
    let steps_planned = (s.duration * s.control_rate_hz).round() as u64;
    let q_ref = end.readback.q_ref;
    let e: Vec<f64> = (0..N).map(|i| end.final_q[i] - q_ref[i]).collect();
    let gmax = |v: &dyn Fn(usize) -> f64| -> Vec<f64> {
        c.groups
            .iter()
            .map(|g| g.indices.iter().fold(0.0f64, |m, &i| m.max(v(i).abs())))
            .collect()
    };
    let final_error = gmax(&|i| e[i]);
    let final_rate = gmax(&|i| end.final_qd[i]);
    let mut summary = RunSummary {
        index,
        seed: seed_text(seed),
        status: Status::Pass,
        reasons: Vec::new(),
        steps_planned,
        steps_run: end.steps_run as u64,
        t_end: end.steps_run as f64 * dt,
        final_error: per_group(c, &final_error),
        final_rate: per_group(c, &final_rate),
        final_error_joints: JointMap(
            c.joints
                .names
                .iter()
                .zip(&e)
                .map(|(n, v)| (n.clone(), *v))
                .collect(),
        ),
        max_abs_u: per_group(c, &sink.max_abs_u),
        max_sensor_error: end
            .readback
            .sensors
            .as_ref()
            .map(|_| per_group(c, &sink.max_sensor_error)),
        saturation: end
            .saturation
            .as_ref()
            .map(|r| saturation(c, r, end.steps_run as u64, dt)),
        modes: sink.modes.clone(),
        min_controllability_margin: sink.min_margin,
        max_base_speed: sink.max_base_speed,
        max_base_angular_rate: sink.max_base_angular_rate,
        worst_criterion_ratio: None,
        envelope: sink.envelope(dt),
    };
    verdict(c, end, &mut summary);
    summary
}

/// Set the status, the reasons and the worst criterion ratio.
fn verdict(c: &Campaign, end: &RunEnd<N>, s: &mut RunSummary) {
    if let Some(f) = &end.failure {
        s.status = Status::Error;
        s.reasons.push(f.clone());
        return;
    }
    let mut worst = 0.0f64;
    let mut check = |what: String, value: f64, limit: f64, reasons: &mut Vec<String>| {
        let ratio = value / limit;
        worst = worst.max(ratio);
        if !super::sink::within(value, limit) {
            reasons.push(format!("{what} = {value:e} > {limit:e}"));
        }
    };
    if let Some(cr) = &c.scenario.criteria {
        for (field, list, map) in [
            ("final_error", &cr.final_error, &s.final_error),
            ("final_rate", &cr.final_rate, &s.final_rate),
            ("max_abs_u", &cr.max_abs_u, &s.max_abs_u),
        ] {
            for (key, limit) in list {
                if let Some(v) = map.get(key) {
                    check(format!("{field}.{key}"), *v, *limit, &mut s.reasons);
                }
            }
        }
        if let (Some(l), Some(sat)) = (cr.max_saturated_fraction, &s.saturation) {
            check("saturated_fraction".into(), sat.fraction, l, &mut s.reasons);
        }
    }
    if s.modes.safe > 0 {
        s.reasons.push(format!(
            "the safe command in {} ticks (first error: {})",
            s.modes.safe,
            s.modes.first_error.as_deref().unwrap_or("none")
        ));
    }
    s.worst_criterion_ratio = Some(worst);
    s.status = if s.reasons.is_empty() {
        Status::Pass
    } else {
        Status::Fail
    };
}

/// The summary of a run that never started (refused setup, panic): an error with `reason`.
pub fn error_summary(c: &Campaign, index: u64, seed: u64, reason: String) -> RunSummary {
    let s = &c.scenario;
    let zero = per_group(c, &vec![0.0; c.groups.len()]);
    RunSummary {
        index,
        seed: seed_text(seed),
        status: Status::Error,
        reasons: vec![reason],
        steps_planned: (s.duration * s.control_rate_hz).round() as u64,
        steps_run: 0,
        t_end: 0.0,
        final_error: zero.clone(),
        final_rate: zero.clone(),
        final_error_joints: JointMap(Vec::new()),
        max_abs_u: zero,
        max_sensor_error: None,
        saturation: None,
        modes: Default::default(),
        min_controllability_margin: None,
        max_base_speed: 0.0,
        max_base_angular_rate: 0.0,
        worst_criterion_ratio: None,
        envelope: Default::default(),
    }
}
