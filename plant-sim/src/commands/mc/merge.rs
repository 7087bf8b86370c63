//! `sms-sim mc merge DIR`: every finished run's summary into `runs.csv` (one row per run,
//! its dispersions, metrics and verdict), `stats.json` (per metric mean, deviation and
//! percentiles; the pass rate with its Clopper-Pearson bounds; the worst runs with the command
//! that re-runs each; the sensitivity ranking), `envelopes.csv` and the figures. The same
//! bytes for any shard count and thread count. Missing runs are listed (stats.json, runs.csv,
//! stderr) and the exit status is 1 until none is.

use super::campaign::Campaign;
use super::run::write_json;
use crate::commands::CmdError;
use crate::output::campaign::figures::{color, draw_xy, Mark, Series, XyPanel};
use crate::output::campaign::group_unit;
use crate::output::campaign::run_files::{Applied, RunSummary, Status, Timing};
use crate::output::campaign::stats_file::*;
use crate::output::summary::JointMap;
use crate::stats::binomial::clopper_pearson_lower;
use crate::stats::{mean_sd, percentile};
use plotters::style::RGBColor;
use std::fmt::Write as _;
use std::path::Path;

/// One merged run.
pub struct Merged {
    pub summary: RunSummary,
    /// Parameter values as applied (scalar form), in the campaign's parameter order.
    pub values: Vec<Option<f64>>,
}

/// A metric's name and its value in each run (`None`: not computed, or an error run).
type Column = (String, Vec<Option<f64>>);

fn read<T: serde::de::DeserializeOwned>(p: &Path) -> Result<T, CmdError> {
    let text = std::fs::read_to_string(p)
        .map_err(|e| CmdError::Failed(format!("{}: cannot read: {e}", p.display())))?;
    serde_json::from_str(&text).map_err(|e| CmdError::Failed(format!("{}: {e}", p.display())))
}

/// The finished runs (in index order) and the missing ones.
pub fn collect(c: &Campaign) -> Result<(Vec<Merged>, Vec<u64>), CmdError> {
    let mut runs = Vec::new();
    let mut missing = Vec::new();
    for i in 0..c.manifest.header.runs {
        if !c.is_complete(i) {
            missing.push(i);
            continue;
        }
        let d = c.run_dir(i);
        let summary: RunSummary = read(&d.join("summary.json"))?;
        let applied: Applied = read(&d.join("applied.json"))?;
        let values = c
            .params
            .iter()
            .map(|p| applied.values.get(&p.name).map(|v| v.scalar()))
            .collect();
        runs.push(Merged { summary, values });
    }
    Ok((runs, missing))
}

/// The metric columns, in a fixed order.
fn metrics(c: &Campaign, runs: &[Merged]) -> Vec<Column> {
    let ok = |m: &Merged| m.summary.status != Status::Error;
    let mut cols: Vec<Column> = Vec::new();
    let mut col = |name: String, f: &dyn Fn(&RunSummary) -> Option<f64>| {
        cols.push((
            name,
            runs.iter()
                .map(|m| if ok(m) { f(&m.summary) } else { None })
                .collect(),
        ));
    };
    for g in &c.groups {
        let k = g.key;
        col(format!("final_error.{k}"), &|s| {
            s.final_error.get(k).copied()
        });
    }
    for g in &c.groups {
        let k = g.key;
        col(format!("final_rate.{k}"), &|s| s.final_rate.get(k).copied());
    }
    for g in &c.groups {
        let k = g.key;
        col(format!("max_abs_u.{k}"), &|s| s.max_abs_u.get(k).copied());
    }
    if runs.iter().any(|m| m.summary.saturation.is_some()) {
        col("saturated_fraction".into(), &|s| {
            s.saturation.as_ref().map(|x| x.fraction)
        });
    }
    if runs.iter().any(|m| m.summary.max_sensor_error.is_some()) {
        for g in &c.groups {
            let k = g.key;
            col(format!("max_sensor_error.{k}"), &|s| {
                s.max_sensor_error.as_ref().and_then(|m| m.get(k).copied())
            });
        }
    }
    col("max_base_speed".into(), &|s| Some(s.max_base_speed));
    col("max_base_angular_rate".into(), &|s| {
        Some(s.max_base_angular_rate)
    });
    col("min_controllability_margin".into(), &|s| {
        s.min_controllability_margin
    });
    col("held_ticks".into(), &|s| Some(s.modes.held as f64));
    col("fallback_ticks".into(), &|s| Some(s.modes.fallback as f64));
    col("solver_failures".into(), &|s| {
        Some(s.modes.solver_failures as f64)
    });
    col("worst_criterion_ratio".into(), &|s| s.worst_criterion_ratio);
    cols
}

fn metric_stats(v: &[Option<f64>]) -> Option<MetricStats> {
    let mut x: Vec<f64> = v
        .iter()
        .flatten()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    let (mean, sd) = mean_sd(&x)?;
    x.sort_by(f64::total_cmp);
    Some(MetricStats {
        count: x.len() as u64,
        mean,
        sd,
        min: x[0],
        max: x[x.len() - 1],
        percentiles: JointMap(
            LEVELS
                .iter()
                .map(|p| (format!("p{p}"), percentile(&x, *p).unwrap_or(f64::NAN)))
                .collect(),
        ),
    })
}

/// Ranks (1-based, ties averaged) of `x`.
fn ranks(x: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..x.len()).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]).then(a.cmp(&b)));
    let mut r = vec![0.0; x.len()];
    let mut k = 0;
    while k < idx.len() {
        let mut e = k;
        while e + 1 < idx.len() && x[idx[e + 1]] == x[idx[k]] {
            e += 1;
        }
        let avg = (k + e) as f64 / 2.0 + 1.0;
        for &i in &idx[k..=e] {
            r[i] = avg;
        }
        k = e + 1;
    }
    r
}

/// Spearman's rho of the pairs where both are finite (`None` below 3 pairs or no spread).
pub fn spearman(a: &[Option<f64>], b: &[Option<f64>]) -> Option<f64> {
    let (x, y): (Vec<f64>, Vec<f64>) = a
        .iter()
        .zip(b)
        .filter_map(|(p, q)| match (p, q) {
            (Some(p), Some(q)) if p.is_finite() && q.is_finite() => Some((*p, *q)),
            _ => None,
        })
        .unzip();
    if x.len() < 3 {
        return None;
    }
    let (rx, ry) = (ranks(&x), ranks(&y));
    let (mx, _) = mean_sd(&rx)?;
    let (my, _) = mean_sd(&ry)?;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (p, q) in rx.iter().zip(&ry) {
        sxy += (p - mx) * (q - my);
        sxx += (p - mx) * (p - mx);
        syy += (q - my) * (q - my);
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

fn run_ref(m: &Merged, value: Option<f64>) -> RunRef {
    RunRef {
        index: m.summary.index,
        seed: m.summary.seed.clone(),
        status: m.summary.status.name().into(),
        value,
        command: format!("sms-sim mc run DIR --only {}", m.summary.index),
        reasons: m.summary.reasons.clone(),
    }
}

/// The scenario's criteria by metric name, SI.
fn criteria(c: &Campaign) -> JointMap<f64> {
    let mut out = Vec::new();
    if let Some(cr) = &c.scenario.criteria {
        for (field, list) in [
            ("final_error", &cr.final_error),
            ("final_rate", &cr.final_rate),
            ("max_abs_u", &cr.max_abs_u),
        ] {
            out.extend(list.iter().map(|(k, v)| (format!("{field}.{k}"), *v)));
        }
        if let Some(v) = cr.max_saturated_fraction {
            out.push(("saturated_fraction".into(), v));
        }
    }
    JointMap(out)
}

/// `stats.json` of the merged runs.
pub fn campaign_stats(c: &Campaign, runs: &[Merged], missing: &[u64]) -> CampaignStats {
    let cols = metrics(c, runs);
    let count = |s: Status| runs.iter().filter(|m| m.summary.status == s).count() as u64;
    let (passes, n) = (count(Status::Pass), runs.len() as u64);
    let crit = criteria(c);
    let mut worst = Vec::new();
    for (name, v) in &cols {
        if crit.get(name).is_none() && name != "worst_criterion_ratio" {
            continue;
        }
        let mut order: Vec<usize> = (0..runs.len()).filter(|&k| v[k].is_some()).collect();
        order.sort_by(|&a, &b| v[b].unwrap().total_cmp(&v[a].unwrap()).then(a.cmp(&b)));
        worst.push(Worst {
            metric: name.clone(),
            runs: order
                .iter()
                .take(5)
                .map(|&k| run_ref(&runs[k], v[k]))
                .collect(),
        });
    }
    let ratio = &cols.last().expect("worst_criterion_ratio").1;
    let mut sensitivity: Vec<Sensitivity> = c
        .params
        .iter()
        .enumerate()
        .filter_map(|(p, param)| {
            let x: Vec<Option<f64>> = runs.iter().map(|m| m.values[p]).collect();
            spearman(&x, ratio).map(|r| Sensitivity {
                parameter: param.name.clone(),
                spearman: r,
            })
        })
        .collect();
    sensitivity.sort_by(|a, b| b.spearman.abs().total_cmp(&a.spearman.abs()));
    let h = &c.manifest.header;
    CampaignStats {
        format: STATS_FORMAT.into(),
        version: 1,
        scenario_name: h.scenario_name.clone(),
        scenario_hash: h.scenario_hash.clone(),
        master_seed: h.master_seed,
        runs_planned: h.runs,
        runs_merged: n,
        missing: missing.to_vec(),
        pass: PassRate {
            passes,
            runs: n,
            rate: if n > 0 { passes as f64 / n as f64 } else { 0.0 },
            lower_90: clopper_pearson_lower(passes, n, 0.90),
            lower_95: clopper_pearson_lower(passes, n, 0.95),
        },
        fail: count(Status::Fail),
        error: count(Status::Error),
        criteria: crit,
        metrics: JointMap(
            cols.iter()
                .filter_map(|(name, v)| metric_stats(v).map(|s| (name.clone(), s)))
                .collect(),
        ),
        worst,
        not_passed: runs
            .iter()
            .filter(|m| m.summary.status != Status::Pass)
            .map(|m| run_ref(m, m.summary.worst_criterion_ratio))
            .collect(),
        sensitivity,
    }
}

/// A CSV field: quoted when it holds a comma, quote or newline.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn num(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x}"))
}

/// `runs.csv`: index, seed, status, each parameter, each metric, reasons; a missing run is a
/// row with status `missing`.
pub fn runs_csv(c: &Campaign, runs: &[Merged], missing: &[u64]) -> String {
    let cols = metrics(c, runs);
    let mut out = String::from("index,seed,status");
    for p in &c.params {
        let _ = write!(out, ",{}", field(&p.name));
    }
    for (name, _) in &cols {
        let _ = write!(out, ",{name}");
    }
    out.push_str(",reasons\n");
    let mut k = 0;
    for i in 0..c.manifest.header.runs {
        if missing.binary_search(&i).is_ok() {
            let seed = &c.manifest.runs[i as usize].seed;
            let blanks = ",".repeat(c.params.len() + cols.len());
            let _ = writeln!(out, "{i},{seed},missing{blanks},");
            continue;
        }
        let m = &runs[k];
        let _ = write!(out, "{i},{},{}", m.summary.seed, m.summary.status.name());
        for v in &m.values {
            let _ = write!(out, ",{}", num(*v));
        }
        for (_, v) in &cols {
            let _ = write!(out, ",{}", num(v[k]));
        }
        let _ = writeln!(out, ",{}", field(&m.summary.reasons.join("; ")));
        k += 1;
    }
    out
}

/// The percentile bands of each group's error at each envelope time, over completed runs.
fn bands(c: &Campaign, runs: &[Merged]) -> (f64, Vec<Vec<[f64; 4]>>) {
    let done: Vec<&RunSummary> = runs
        .iter()
        .map(|m| &m.summary)
        .filter(|s| s.status != Status::Error)
        .collect();
    let dt = done.first().map_or(0.0, |s| s.envelope.dt);
    let bands = c
        .groups
        .iter()
        .map(|g| {
            let series: Vec<&Vec<f64>> = done
                .iter()
                .filter_map(|s| s.envelope.groups.get(g.key))
                .collect();
            let len = series.iter().map(|v| v.len()).min().unwrap_or(0);
            (0..len)
                .map(|k| {
                    let mut x: Vec<f64> = series.iter().map(|v| v[k]).collect();
                    x.sort_by(f64::total_cmp);
                    let p = |l| percentile(&x, l).unwrap_or(f64::NAN);
                    [p(0.135), p(50.0), p(99.865), p(100.0)]
                })
                .collect()
        })
        .collect();
    (dt, bands)
}

fn envelopes_csv(c: &Campaign, dt: f64, bands: &[Vec<[f64; 4]>]) -> String {
    let mut out = String::from("t");
    for g in &c.groups {
        for p in ["p0.135", "p50", "p99.865", "max"] {
            let _ = write!(out, ",{}_{p}", g.key);
        }
    }
    out.push('\n');
    let len = bands.iter().map(Vec::len).min().unwrap_or(0);
    for k in 0..len {
        let _ = write!(out, "{}", k as f64 * dt);
        for b in bands {
            for v in b[k] {
                let _ = write!(out, ",{v}");
            }
        }
        out.push('\n');
    }
    out
}

fn figures(
    c: &Campaign,
    runs: &[Merged],
    st: &CampaignStats,
    dt: f64,
    bands: &[Vec<[f64; 4]>],
) -> Result<(), String> {
    let dir = c.dir.join("figures");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let cols = metrics(c, runs);
    let mut cdf = Vec::new();
    for (k, g) in c.groups.iter().enumerate() {
        let (unit, f) = group_unit(g.key);
        let name = format!("final_error.{}", g.key);
        let mut x: Vec<f64> = cols[k].1.iter().flatten().map(|v| v * f).collect();
        x.sort_by(f64::total_cmp);
        let n = x.len().max(1) as f64;
        let mut series = vec![Series {
            label: Some(format!("{} completed runs", x.len())),
            points: x
                .iter()
                .enumerate()
                .map(|(i, v)| (*v, (i + 1) as f64 / n))
                .collect(),
            color: color(k),
            mark: Mark::Line,
        }];
        if let Some(l) = st.criteria.get(&name) {
            series.push(Series {
                label: Some("requirement".into()),
                points: vec![(l * f, 0.0), (l * f, 1.0)],
                color: RGBColor(0, 0, 0),
                mark: Mark::Dashed,
            });
        }
        cdf.push(XyPanel {
            title: format!("{}: final error", g.title),
            x_label: format!("max |q - q_ref| over the group ({unit})"),
            y_label: "fraction of runs".into(),
            series,
        });
    }
    draw_xy(
        &dir.join("cdf_final_error.png"),
        "Final error, CDF over the campaign",
        &cdf,
        2,
    )?;
    let env: Vec<XyPanel> = c
        .groups
        .iter()
        .zip(bands)
        .map(|(g, b)| {
            let (unit, f) = group_unit(g.key);
            let line = |j: usize, label: &str, k: usize, mark| Series {
                label: Some(label.into()),
                points: b
                    .iter()
                    .enumerate()
                    .map(|(i, v)| (i as f64 * dt, v[j] * f))
                    .collect(),
                color: color(k),
                mark,
            };
            XyPanel {
                title: format!("{}: error envelope", g.title),
                x_label: "t (s)".into(),
                y_label: format!("max |q - q_ref| ({unit})"),
                series: vec![
                    line(3, "max", 3, Mark::Dashed),
                    line(2, "99.865 %", 1, Mark::Line),
                    line(1, "50 %", 0, Mark::Line),
                    line(0, "0.135 %", 2, Mark::Line),
                ],
            }
        })
        .collect();
    draw_xy(
        &dir.join("envelopes.png"),
        "Error envelopes over the campaign",
        &env,
        2,
    )?;
    let ratio = &cols.last().expect("ratio").1;
    let sens: Vec<XyPanel> = st
        .sensitivity
        .iter()
        .take(6)
        .filter_map(|s| {
            let p = c.params.iter().position(|p| p.name == s.parameter)?;
            let points = runs
                .iter()
                .zip(ratio)
                .filter_map(|(m, r)| Some((m.values[p]?, (*r)?)))
                .collect::<Vec<_>>();
            let (x0, x1) = points
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
                    (a.0.min(p.0), a.1.max(p.0))
                });
            Some(XyPanel {
                title: format!("{} (rho {:.2})", s.parameter, s.spearman),
                x_label: "applied value (SI)".into(),
                y_label: "worst criterion ratio".into(),
                series: vec![
                    Series {
                        label: None,
                        points,
                        color: color(0),
                        mark: Mark::Dots,
                    },
                    Series {
                        label: Some("pass limit".into()),
                        points: vec![(x0, 1.0), (x1, 1.0)],
                        color: RGBColor(0, 0, 0),
                        mark: Mark::Dashed,
                    },
                ],
            })
        })
        .collect();
    if !sens.is_empty() {
        draw_xy(
            &dir.join("sensitivity.png"),
            "Worst criterion ratio against the most influential dispersions",
            &sens,
            3,
        )?;
    }
    Ok(())
}

/// `timing.json` of the campaign: the runs' wall times summed by part, s (a measurement, not
/// deterministic: never part of the byte-identical merge). Runs without a timing are skipped.
fn timing_totals(c: &Campaign) -> serde_json::Value {
    let mut sum = Timing::default();
    let mut n = 0u64;
    for i in 0..c.manifest.header.runs {
        let Ok(t) = read::<Timing>(&c.run_dir(i).join("timing.json")) else {
            continue;
        };
        n += 1;
        sum.wall_s += t.wall_s;
        sum.controller_s += t.controller_s;
        sum.plant_s += t.plant_s;
        sum.record_s += t.record_s;
        sum.setup_s += t.setup_s;
        sum.output_s += t.output_s;
    }
    serde_json::json!({ "runs": n, "sum_over_runs": sum })
}

/// `sms-sim mc merge DIR`.
pub fn merge_command(dir: &Path, draw_figures: bool) -> Result<u8, CmdError> {
    let c = Campaign::open(dir)?;
    let (runs, missing) = collect(&c)?;
    let st = campaign_stats(&c, &runs, &missing);
    let failed = |e: String| CmdError::Failed(e);
    let write = |name: &str, text: &str| {
        crate::output::write_atomic(&dir.join(name), text.as_bytes())
            .map_err(|e| failed(format!("{}: {e}", dir.join(name).display())))
    };
    write("runs.csv", &runs_csv(&c, &runs, &missing))?;
    let (dt, b) = bands(&c, &runs);
    write("envelopes.csv", &envelopes_csv(&c, dt, &b))?;
    write_json(&dir.join("stats.json"), &st).map_err(failed)?;
    if draw_figures {
        figures(&c, &runs, &st, dt, &b).map_err(failed)?;
    }
    write_json(&dir.join("timing.json"), &timing_totals(&c)).map_err(failed)?;
    let p = &st.pass;
    println!(
        "{}: {} of {} runs merged; pass {} of {} ({:.2} %), lower bound {:.4} % (90 %), {:.4} % (95 %); {} fail, {} error",
        st.scenario_name,
        st.runs_merged,
        st.runs_planned,
        p.passes,
        p.runs,
        100.0 * p.rate,
        100.0 * p.lower_90,
        100.0 * p.lower_95,
        st.fail,
        st.error
    );
    if missing.is_empty() {
        Ok(0)
    } else {
        let list: Vec<String> = missing.iter().take(20).map(u64::to_string).collect();
        eprintln!(
            "sms-sim mc merge: {} runs missing (not finished): {}{}",
            missing.len(),
            list.join(", "),
            if missing.len() > 20 { ", ..." } else { "" }
        );
        Ok(1)
    }
}
