//! The panel of a campaign's page (`sms-sim view CAMPAIGN_DIR`, issue 27), from the merged
//! files only ([`CampaignFiles`]): the pass rate with its Clopper-Pearson bounds, the criteria,
//! the statistics of every metric, the error envelopes over time (percentile bands, maximum,
//! requirement), the CDF of each group's final error against its requirement, the sensitivity
//! ranking and the worst runs, each with the command that re-runs it with a trajectory (or a
//! button that replays it in the 3D view when its trajectory is there).
//!
//! The numbers a script or test checks are also in the page's data as [`CampaignFacts`].
//! Envelope and CDF values are the files' numbers (to the bit, in the unit shown), not rounded
//! for display: a campaign's charts are small (at most 201 envelope samples per group, one CDF
//! point per run).

use super::charts::{Chart, ChartStyle};
use super::{escape_html, html_table, paragraphs, Section};
use crate::output::campaign::group_unit;
use crate::output::campaign::read::CampaignFiles;
use crate::output::campaign::stats_file::{CampaignStats, PassRate, LEVELS};
use crate::output::summary::JointMap;
use serde::Serialize;

/// Sensitivity rows shown (the rest are summarised in one line).
const SENSITIVITY_ROWS: usize = 25;

/// The campaign's headline numbers, as the page shows them.
#[derive(Clone, Debug, Serialize)]
pub struct CampaignFacts {
    pub pass: PassRate,
    pub fail: u64,
    pub error: u64,
    pub missing: Vec<u64>,
    pub criteria: JointMap<f64>,
    pub worst: Vec<WorstRun>,
}

/// One row of the worst-runs table.
#[derive(Clone, Debug, Serialize)]
pub struct WorstRun {
    pub index: u64,
    pub seed: String,
    pub status: String,
    /// The metrics whose five worst runs include this one (worst criterion ratio first).
    pub worst_for: Vec<String>,
    pub worst_criterion_ratio: Option<f64>,
    pub reasons: Vec<String>,
    /// Re-runs it bit for bit with a decimated trajectory (into its directory).
    pub command: String,
    /// The page's track that replays it (its `trajectory.csv` was there), if any.
    pub replay: Option<usize>,
}

/// The worst runs: the union of every criterion's five worst, worst criterion ratio first.
/// `dir` is the campaign directory as the commands should name it.
pub fn worst_runs(stats: &CampaignStats, dir: &str) -> Vec<WorstRun> {
    let mut lists: Vec<_> = stats.worst.iter().collect();
    lists.sort_by_key(|w| w.metric != "worst_criterion_ratio");
    let mut out: Vec<WorstRun> = Vec::new();
    for w in lists {
        for r in &w.runs {
            if let Some(row) = out.iter_mut().find(|x| x.index == r.index) {
                row.worst_for.push(w.metric.clone());
                continue;
            }
            let ratio = stats
                .worst
                .iter()
                .find(|x| x.metric == "worst_criterion_ratio")
                .and_then(|x| x.runs.iter().find(|y| y.index == r.index))
                .and_then(|y| y.value)
                .or_else(|| {
                    let np = stats.not_passed.iter().find(|y| y.index == r.index);
                    np.and_then(|y| y.value)
                });
            out.push(WorstRun {
                index: r.index,
                seed: r.seed.clone(),
                status: r.status.clone(),
                worst_for: vec![w.metric.clone()],
                worst_criterion_ratio: ratio,
                reasons: r.reasons.clone(),
                command: rerun_command(dir, r.index),
                replay: None,
            });
        }
    }
    out
}

/// The command that re-runs run `index` of the campaign in `dir` with a trajectory.
pub fn rerun_command(dir: &str, index: u64) -> String {
    format!("sms-sim mc run {dir} --only {index} --trajectory-every 10")
}

fn pct(x: f64) -> String {
    format!("{:.2} %", 100.0 * x)
}

fn summary_html(f: &CampaignFiles) -> String {
    let (s, h) = (&f.stats, &f.manifest.header);
    let p = &s.pass;
    let mut text = format!(
        "PASS {} of {} runs ({})\nOne-sided Clopper-Pearson lower bound of the pass probability: {} at 90 % confidence, {} at 95 %\n{} fail a criterion, {} are errors, {} missing of {} planned\n",
        p.passes,
        p.runs,
        pct(p.rate),
        pct(p.lower_90),
        pct(p.lower_95),
        s.fail,
        s.error,
        s.missing.len(),
        s.runs_planned
    );
    if !s.missing.is_empty() {
        let list: Vec<String> = s.missing.iter().map(u64::to_string).collect();
        text += &format!("missing runs: {}\n", list.join(", "));
    }
    text += &format!(
        "scenario {} ({}), master seed {}, {} dispersed parameters\n",
        h.scenario,
        h.scenario_hash,
        h.master_seed,
        h.parameters.len()
    );
    paragraphs(&text)
}

/// A limit in SI and, for an angle (a final error or rate of an angle group), in degrees.
fn limit_text(metric: &str, v: f64) -> String {
    let (kind, group) = metric.split_once('.').unwrap_or((metric, ""));
    let angle = matches!(kind, "final_error" | "final_rate") && group_unit(group).0 == "deg";
    match (angle, kind) {
        (true, "final_rate") => format!("{v:.6} ({:.4} deg/s)", v.to_degrees()),
        (true, _) => format!("{v:.6} ({:.4} deg)", v.to_degrees()),
        _ => format!("{v:.6}"),
    }
}

fn criteria_html(s: &CampaignStats) -> String {
    if s.criteria.0.is_empty() {
        return paragraphs("The scenario has no [criteria]: every completed run passes.");
    }
    let rows: Vec<Vec<String>> = s
        .criteria
        .0
        .iter()
        .map(|(m, v)| vec![m.clone(), limit_text(m, *v)])
        .collect();
    html_table(&["metric", "limit (SI)"], &rows, 1)
}

fn g(v: f64) -> String {
    format!("{v:.4e}")
}

fn stats_html(s: &CampaignStats) -> String {
    let mut head = vec![
        "metric (SI)".to_string(),
        "n".into(),
        "mean".into(),
        "sd".into(),
    ];
    head.push("min".into());
    head.extend(LEVELS.iter().map(|l| format!("p{l}")));
    head.extend(["max".to_string(), "limit".to_string()]);
    let rows: Vec<Vec<String>> = s
        .metrics
        .0
        .iter()
        .map(|(name, m)| {
            let mut r = vec![
                name.clone(),
                m.count.to_string(),
                g(m.mean),
                g(m.sd),
                g(m.min),
            ];
            r.extend(m.percentiles.0.iter().map(|(_, v)| g(*v)));
            r.push(g(m.max));
            r.push(s.criteria.get(name).map(|v| g(*v)).unwrap_or_default());
            r
        })
        .collect();
    let h: Vec<&str> = head.iter().map(String::as_str).collect();
    html_table(&h, &rows, 1)
}

/// The group keys of `envelopes.csv` (`KEY_p50` columns), in file order.
fn envelope_groups(f: &CampaignFiles) -> Vec<String> {
    f.envelopes
        .header
        .iter()
        .filter_map(|h| h.strip_suffix("_p50").map(str::to_string))
        .collect()
}

fn title_of(key: &str) -> String {
    key.replace('_', " ")
}

/// One chart per group: the 0.135 / 50 / 99.865 % bands and the maximum over time, and the
/// final-error requirement as a level line.
fn envelope_charts(f: &CampaignFiles) -> Result<Vec<Chart>, String> {
    let e = &f.envelopes;
    let t = e.required_numbers(e.column("t")?)?;
    let mut out = Vec::new();
    for key in envelope_groups(f) {
        let (unit, k) = group_unit(&key);
        let mut c = Chart::time(
            &format!(
                "{}: error envelope over the campaign ({unit})",
                title_of(&key)
            ),
            &format!("max |q - q_ref| ({unit})"),
            t.clone(),
        );
        for (col, label) in [
            ("p0.135", "0.135 %"),
            ("p50", "50 %"),
            ("p99.865", "99.865 %"),
            ("max", "max"),
        ] {
            let v = e.numbers_of(&format!("{key}_{col}"))?;
            c = c.with_series(label, v.iter().map(|x| x.map(|x| x * k)).collect(), 0);
        }
        if let Some(l) = f.stats.criteria.get(&format!("final_error.{key}")) {
            c = c.with_series("requirement at t_end", vec![Some(l * k); t.len()], 0);
            c.series.last_mut().expect("pushed").color = Some("#e0452b".into());
        }
        out.push(c);
    }
    Ok(out)
}

/// One chart per group: the fraction of completed runs whose final error is at most x, and the
/// requirement as a vertical line (two points at its x).
fn cdf_charts(f: &CampaignFiles) -> Result<Vec<Chart>, String> {
    let mut out = Vec::new();
    for key in envelope_groups(f) {
        let metric = format!("final_error.{key}");
        let (unit, k) = group_unit(&key);
        let mut x: Vec<f64> = f
            .runs
            .numbers_of(&metric)?
            .into_iter()
            .flatten()
            .map(|v| v * k)
            .collect();
        x.sort_by(f64::total_cmp);
        let n = x.len();
        let mut pts: Vec<(f64, Option<f64>, Option<f64>)> = x
            .iter()
            .enumerate()
            .map(|(i, v)| (*v, Some((i + 1) as f64 / n as f64), None))
            .collect();
        if let Some(l) = f.stats.criteria.get(&metric) {
            pts.push((l * k, None, Some(0.0)));
            pts.push((l * k, None, Some(1.0)));
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        let mut c = Chart {
            title: format!(
                "{}: final error, CDF over {n} completed runs",
                title_of(&key)
            ),
            x_label: format!("final max |q - q_ref| ({unit})"),
            y_label: "fraction of runs".into(),
            x: pts.iter().map(|p| p.0).collect(),
            series: Vec::new(),
            style: ChartStyle::Line,
            log_y: false,
            categories: Vec::new(),
            time_axis: false,
        }
        .with_series("runs", pts.iter().map(|p| p.1).collect(), 0);
        if f.stats.criteria.get(&metric).is_some() {
            c = c.with_series("requirement", pts.iter().map(|p| p.2).collect(), 0);
            c.series.last_mut().expect("pushed").color = Some("#e0452b".into());
        }
        out.push(c);
    }
    Ok(out)
}

fn sensitivity_html(s: &CampaignStats) -> String {
    if s.sensitivity.is_empty() {
        return paragraphs("No parameter varies over the completed runs.");
    }
    let rows: Vec<Vec<String>> = s
        .sensitivity
        .iter()
        .take(SENSITIVITY_ROWS)
        .enumerate()
        .map(|(k, x)| {
            vec![
                (k + 1).to_string(),
                x.parameter.clone(),
                format!("{:+.3}", x.spearman),
            ]
        })
        .collect();
    let n = s.pass.runs.max(1) as f64;
    let mut html = paragraphs(&format!(
        "Spearman's rho of each dispersed parameter against the worst criterion ratio, over the completed runs; |rho| under 3 / sqrt(n) = {:.3} is within three standard errors of none. {} of {} parameters shown.",
        3.0 / n.sqrt(),
        rows.len(),
        s.sensitivity.len()
    ));
    html += &html_table(&["rank", "parameter", "rho"], &rows, 2);
    html
}

fn worst_html(rows: &[WorstRun]) -> String {
    let mut out = String::from(
        "<table class=\"plain\"><thead><tr><th class=\"num\">run</th><th>seed</th><th>status</th><th class=\"num\">worst ratio</th><th>among the 5 worst of</th><th>reasons</th><th>replay</th></tr></thead><tbody>\n",
    );
    for r in rows {
        let replay = match r.replay {
            Some(i) => format!(
                "<button type=\"button\" data-track=\"{i}\">replay run {}</button>",
                r.index
            ),
            None => format!("<code>{}</code>", escape_html(&r.command)),
        };
        out += &format!(
            "<tr><td class=\"num\">{}</td><td><code>{}</code></td><td>{}</td><td class=\"num\">{}</td><td>{}</td><td>{}</td><td>{replay}</td></tr>\n",
            r.index,
            escape_html(&r.seed),
            escape_html(&r.status),
            r.worst_criterion_ratio.map_or(String::new(), |v| format!("{v:.3}")),
            escape_html(&r.worst_for.join(", ")),
            escape_html(&r.reasons.join("; "))
        );
    }
    out + "</tbody></table>\n"
}

/// The panel of the campaign's page and its facts; `worst` as from [`worst_runs`], with the
/// replays the caller found.
pub fn campaign_sections(
    f: &CampaignFiles,
    worst: Vec<WorstRun>,
) -> Result<(Vec<Section>, CampaignFacts), String> {
    let s = &f.stats;
    let mut sections = vec![
        Section::html("Pass rate", summary_html(f)),
        Section::html("Criteria", criteria_html(s)),
        Section::html(
            "Worst runs (re-run one with its trajectory by the command shown)",
            worst_html(&worst),
        ),
    ];
    sections.extend(envelope_charts(f)?.into_iter().map(Section::Chart));
    sections.extend(cdf_charts(f)?.into_iter().map(Section::Chart));
    sections.push(Section::html(
        "Sensitivity: which dispersion matters",
        sensitivity_html(s),
    ));
    sections.push(Section::html(
        "Statistics per metric (completed runs; nearest-rank percentiles)",
        stats_html(s),
    ));
    let facts = CampaignFacts {
        pass: s.pass.clone(),
        fail: s.fail,
        error: s.error,
        missing: s.missing.clone(),
        criteria: JointMap(s.criteria.0.clone()),
        worst,
    };
    Ok((sections, facts))
}
