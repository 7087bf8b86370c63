//! `sms-sim gain-sweep SCENARIO --periods 1,2,5,10,20,50 [--zero-latency 5] --out DIR`: how
//! fast must the SDRE be re-solved (issue 13)? The scenario runs with the per-tick law and then
//! with the two-rate law for each gain period P, its latency L = P (a gain solved on a processor
//! that needs P ticks is P ticks old when it arrives) and, for the `--zero-latency` periods,
//! L = 0 (the period alone). Writes DIR/<run>/summary.json, DIR/gain_period.md (final errors
//! per joint group beside the per-tick law and the scenario's paper table), DIR/gain_period.png
//! (each group's final error relative to the per-tick law's, against P) and
//! DIR/gain_sweep.json (the table's numbers).

use super::run::scenario_model;
use super::CmdError;
use crate::output::figures::{sweep_figure, SweepLine};
use crate::output::joints::{groups, Group, Joints};
use crate::output::summary::{summarize, Summary};
use crate::output::write_atomic;
use crate::output::{csv::Trajectory, paper_tables};
use crate::scenario::{GainSchedule, Scenario};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// One run of the sweep: its schedule, its group maxima, its summary.
#[derive(Clone, Debug, Serialize)]
pub struct SweepRun {
    /// Directory name under DIR: "per_tick", "p5_l5", ...
    pub label: String,
    pub period_ticks: u64,
    pub latency_ticks: u64,
    /// Largest |final error| of each joint group, in the shown units (m, deg).
    pub group_max: Vec<f64>,
    /// `group_max` over the per-tick law's.
    pub relative_to_per_tick: Vec<f64>,
    /// Largest |q(t) - q_per_tick(t)| of each joint group over the run (m, deg): how far the
    /// trajectory strays from the per-tick law's, not only where it ends.
    pub max_deviation_from_per_tick: Vec<f64>,
    pub gain_age_mean_ticks: Option<f64>,
    pub gain_age_p99_ticks: Option<f64>,
    pub gain_age_max_ticks: Option<f64>,
    pub held_steps: usize,
    pub fallback_steps: usize,
    pub safe_steps: usize,
    pub completed: bool,
}

/// `gain_sweep.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Sweep {
    pub scenario: String,
    pub scenario_file: String,
    pub control_rate_hz: f64,
    /// Joint groups, with the unit of their errors.
    pub groups: Vec<(String, String)>,
    pub paper_table: Option<(String, Vec<f64>)>,
    pub runs: Vec<SweepRun>,
}

/// Parse "1,2,5" into periods >= 1.
pub fn parse_periods(flag: &str, text: &str) -> Result<Vec<u64>, CmdError> {
    if text.trim().is_empty() {
        return Ok(Vec::new());
    }
    text.split(',')
        .map(|p| match p.trim().parse::<u64>() {
            Ok(n) if (1..=crate::scenario::MAX_GAIN_TICKS).contains(&n) => Ok(n),
            _ => Err(CmdError::Input(format!(
                "{flag} {text}: '{}' is not a whole number of ticks from 1 to {}",
                p.trim(),
                crate::scenario::MAX_GAIN_TICKS
            ))),
        })
        .collect()
}

/// The sweep: per-tick law, then (P, L = P) for `periods`, then (P, 0) for `zero_latency`.
pub fn gain_sweep_command(
    file: &Path,
    periods: &[u64],
    zero_latency: &[u64],
    out: &Path,
) -> Result<u8, CmdError> {
    let (model, base) = scenario_model(file)?;
    if out.exists() && !out.is_dir() {
        return Err(CmdError::Input(format!(
            "--out {}: exists and is not a directory",
            out.display()
        )));
    }
    let mut schedules = vec![GainSchedule::PerTick];
    schedules.extend(periods.iter().map(|&p| two_rate(p, p)));
    schedules.extend(zero_latency.iter().map(|&p| two_rate(p, 0)));
    let joints = Joints::from_model(&model);
    let gs = groups(&joints);
    let mut summaries = Vec::new();
    let mut reference: Option<Vec<nalgebra::SVector<f64, 20>>> = None;
    let mut deviations = Vec::new();
    for sch in schedules {
        let s = Scenario {
            gain_schedule: sch,
            ..base.clone()
        };
        let label = label(sch);
        eprintln!("gain-sweep: {label}");
        let r = crate::run::run::<20, 40, 80>(&model, &s, |_, _| {})
            .map_err(|e| CmdError::Input(format!("{}: {e}", file.display())))?;
        let summary = summarize(&s, file, &joints, &r, &Trajectory::default());
        let q: Vec<_> = r.samples.iter().map(|x| x.q).chain([r.final_q]).collect();
        let per_tick = reference.get_or_insert_with(|| q.clone());
        deviations.push(max_deviation(&joints, &gs, per_tick, &q));
        let dir = out.join(&label);
        std::fs::create_dir_all(&dir)
            .map_err(|e| CmdError::Failed(format!("{}: cannot create: {e}", dir.display())))?;
        let json = serde_json::to_string_pretty(&summary)
            .map_err(|e| CmdError::Failed(format!("summary.json: {e}")))?;
        write_atomic(&dir.join("summary.json"), json.as_bytes())
            .map_err(|e| CmdError::Failed(format!("{}: {e}", dir.display())))?;
        summaries.push((label, summary));
    }
    let sweep = tabulate(&base, file, &joints, &gs, &summaries, &deviations);
    write_outputs(out, &sweep)?;
    print!("{}", markdown(&sweep));
    println!("wrote {}", out.display());
    let bad: Vec<&str> = sweep
        .runs
        .iter()
        .filter(|r| !r.completed || r.safe_steps > 0)
        .map(|r| r.label.as_str())
        .collect();
    if bad.is_empty() {
        Ok(0)
    } else {
        Err(CmdError::Failed(format!(
            "runs that did not complete healthy: {}",
            bad.join(", ")
        )))
    }
}

fn two_rate(period_ticks: u64, latency_ticks: u64) -> GainSchedule {
    GainSchedule::TwoRate {
        period_ticks,
        latency_ticks,
    }
}

fn label(s: GainSchedule) -> String {
    match s {
        GainSchedule::PerTick => "per_tick".into(),
        GainSchedule::TwoRate {
            period_ticks,
            latency_ticks,
        } => format!("p{period_ticks}_l{latency_ticks}"),
    }
}

/// Largest |final error| of group `g` in its shown unit.
fn group_max(j: &Joints, g: &Group, errors: &[f64]) -> f64 {
    g.indices
        .iter()
        .map(|&i| j.shown(i, errors[i]).abs())
        .fold(f64::NAN, f64::max)
}

/// Largest |q(t) - q_ref(t)| of each group over the common samples, in the shown units.
fn max_deviation(
    j: &Joints,
    gs: &[Group],
    reference: &[nalgebra::SVector<f64, 20>],
    q: &[nalgebra::SVector<f64, 20>],
) -> Vec<f64> {
    gs.iter()
        .map(|g| {
            reference
                .iter()
                .zip(q)
                .flat_map(|(a, b)| {
                    g.indices
                        .iter()
                        .map(move |&i| j.shown(i, b[i] - a[i]).abs())
                })
                .fold(0.0, f64::max)
        })
        .collect()
}

fn tabulate(
    base: &Scenario,
    file: &Path,
    j: &Joints,
    gs: &[Group],
    summaries: &[(String, Summary)],
    deviations: &[Vec<f64>],
) -> Sweep {
    let maxima = |e: &[f64]| -> Vec<f64> { gs.iter().map(|g| group_max(j, g, e)).collect() };
    let reference = summaries
        .first()
        .map(|(_, s)| maxima(&s.final_errors()))
        .unwrap_or_default();
    let runs = summaries
        .iter()
        .zip(deviations)
        .map(|((label, s), dev)| {
            let m = maxima(&s.final_errors());
            let age = s.gain.gain_age_ticks.as_ref();
            SweepRun {
                label: label.clone(),
                period_ticks: s.gain.period_ticks,
                latency_ticks: s.gain.latency_ticks,
                relative_to_per_tick: m.iter().zip(&reference).map(|(a, b)| a / b).collect(),
                group_max: m,
                max_deviation_from_per_tick: dev.clone(),
                gain_age_mean_ticks: age.map(|a| a.mean),
                gain_age_p99_ticks: age.map(|a| a.p99),
                gain_age_max_ticks: age.map(|a| a.max),
                held_steps: s.gain.held_steps,
                fallback_steps: s.gain.fallback_steps,
                safe_steps: s.health.safe_steps,
                completed: s.completed,
            }
        })
        .collect();
    let paper_table = base
        .paper_table
        .as_deref()
        .and_then(paper_tables::table)
        .filter(|_| j.is_paper_robot())
        .map(|t| {
            let e: Vec<f64> = (0..j.len()).map(|i| t.si(i)).collect();
            (format!("paper Table {}", t.id), maxima(&e))
        });
    Sweep {
        scenario: base.name.clone(),
        scenario_file: file.display().to_string(),
        control_rate_hz: base.control_rate_hz,
        groups: gs
            .iter()
            .map(|g| (g.title.to_string(), j.shown_unit(g.indices[0]).to_string()))
            .collect(),
        paper_table,
        runs,
    }
}

/// The table: one row per run (and the paper's), group maxima and their ratio to the per-tick
/// law's.
pub fn markdown(s: &Sweep) -> String {
    let ms = |ticks: u64| 1e3 * ticks as f64 / s.control_rate_hz;
    let mut out = String::new();
    let mut head = vec!["law".to_string(), "P (ms)".into(), "L (ms)".into()];
    head.extend(s.groups.iter().map(|(g, u)| format!("{g} ({u})")));
    head.extend([
        "largest change vs per-tick".to_string(),
        "gain age mean / max (ticks)".into(),
        "held / fallback / safe".into(),
    ]);
    let _ = writeln!(out, "| {} |", head.join(" | "));
    let _ = writeln!(
        out,
        "|---|---:|---:|{}---:|---|---|",
        "---:|".repeat(s.groups.len())
    );
    for r in &s.runs {
        let law = if r.label == "per_tick" {
            "per-tick (`Controller::step`)"
        } else {
            "two-rate"
        };
        let worst = largest_change(&r.relative_to_per_tick);
        let age = match (r.gain_age_mean_ticks, r.gain_age_max_ticks) {
            (Some(p), Some(m)) => format!("{p:.1} / {m}"),
            _ => "-".into(),
        };
        let mut row = vec![
            law.to_string(),
            format!("{}", ms(r.period_ticks)),
            format!("{}", ms(r.latency_ticks)),
        ];
        row.extend(r.group_max.iter().map(|v| format!("{v:.4}")));
        row.extend([
            format!("{:+.1} %", 100.0 * worst),
            age,
            format!("{} / {} / {}", r.held_steps, r.fallback_steps, r.safe_steps),
        ]);
        let _ = writeln!(out, "| {} |", row.join(" | "));
    }
    if let Some((name, m)) = &s.paper_table {
        let mut row = vec![name.clone(), "-".into(), "-".into()];
        row.extend(m.iter().map(|v| format!("{v:.4}")));
        row.extend(["-".to_string(), "-".into(), "-".into()]);
        let _ = writeln!(out, "| {} |", row.join(" | "));
    }
    out
}

/// The second table: how far each run's q(t) strays from the per-tick law's over the run.
pub fn deviation_markdown(s: &Sweep) -> String {
    let ms = |ticks: u64| 1e3 * ticks as f64 / s.control_rate_hz;
    let mut out = String::new();
    let mut head = vec!["P (ms)".to_string(), "L (ms)".into()];
    head.extend(s.groups.iter().map(|(g, u)| format!("{g} ({u})")));
    let _ = writeln!(out, "| {} |", head.join(" | "));
    let _ = writeln!(out, "|---:|---:|{}", "---:|".repeat(s.groups.len()));
    for r in s.runs.iter().filter(|r| r.label != "per_tick") {
        let mut row = vec![
            format!("{}", ms(r.period_ticks)),
            format!("{}", ms(r.latency_ticks)),
        ];
        row.extend(r.max_deviation_from_per_tick.iter().map(|&v| {
            if v != 0.0 && v < 1e-2 {
                format!("{v:.2e}")
            } else {
                format!("{v:.3}")
            }
        }));
        let _ = writeln!(out, "| {} |", row.join(" | "));
    }
    out
}

/// The group's ratio to the per-tick law farthest from 1, as a signed change (ratio - 1).
pub fn largest_change(ratios: &[f64]) -> f64 {
    ratios
        .iter()
        .map(|r| r - 1.0)
        .fold(0.0, |m: f64, c| if c.abs() > m.abs() { c } else { m })
}

fn write_outputs(out: &Path, s: &Sweep) -> Result<(), CmdError> {
    let io = |what: &str, e: String| CmdError::Failed(format!("{}: {e}", out.join(what).display()));
    let json = serde_json::to_string_pretty(s).map_err(|e| io("gain_sweep.json", e.to_string()))?;
    write_atomic(&out.join("gain_sweep.json"), json.as_bytes())
        .map_err(|e| io("gain_sweep.json", e.to_string()))?;
    let md = format!(
        "{}\nLargest |q(t) - q(t) of the per-tick law| over the run:\n\n{}",
        markdown(s),
        deviation_markdown(s)
    );
    write_atomic(&out.join("gain_period.md"), md.as_bytes())
        .map_err(|e| io("gain_period.md", e.to_string()))?;
    let lines: Vec<SweepLine> = s
        .groups
        .iter()
        .enumerate()
        .map(|(g, (title, _))| {
            let points = |zero_latency: bool| -> Vec<(f64, f64)> {
                s.runs
                    .iter()
                    .filter(|r| r.label != "per_tick")
                    .filter(|r| (r.latency_ticks == 0) == zero_latency)
                    .filter(|r| zero_latency || r.latency_ticks == r.period_ticks)
                    .map(|r| {
                        (
                            1e3 * r.period_ticks as f64 / s.control_rate_hz,
                            r.relative_to_per_tick[g],
                        )
                    })
                    .collect()
            };
            SweepLine {
                label: title.clone(),
                latency_equal_period: points(false),
                zero_latency: points(true),
            }
        })
        .collect();
    sweep_figure(
        &out.join("gain_period.png"),
        &format!("{}: final error against gain period", s.scenario),
        &lines,
    )
    .map_err(|e| io("gain_period.png", e))
}
