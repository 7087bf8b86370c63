//! The panel of a run's page (and of two runs overlaid): the run's outcome, the final errors
//! beside the paper's table, and the charts of `trajectory.csv` (positions, distance to the
//! target, the controller's modes, the gain's source and age, the margins, the forces, the step
//! time), read by column name.

use super::charts::{Buckets, Chart, ChartStyle, Reduce};
use super::{paragraphs, Section};
use crate::output::csv::Trajectory;
use crate::output::joints::{groups, Joints};
use crate::output::names::{mode_name, source_name};
use crate::output::summary::Summary;
use crate::output::tables::{compare_table, health_line, run_table};
use controller::regulator::{GainSource, Mode};
use std::path::Path;

/// The text and count columns of `trajectory.csv` that [`Trajectory`] does not read: the
/// controller's mode and gain at each step (`None`: the file has no such column).
#[derive(Clone, Debug, Default)]
pub struct StepColumns {
    pub mode: Option<Vec<String>>,
    pub gain_source: Option<Vec<String>>,
    pub gain_age_ticks: Option<Vec<Option<f64>>>,
    pub step_us: Option<Vec<Option<f64>>>,
}

impl StepColumns {
    /// Read the columns by their header names; an unparsable number names line and column.
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name);
        let (mode, source) = (col("mode"), col("gain_source"));
        let (age, step) = (col("gain_age_ticks"), col("step_us"));
        let mut out = StepColumns {
            mode: mode.map(|_| Vec::new()),
            gain_source: source.map(|_| Vec::new()),
            gain_age_ticks: age.map(|_| Vec::new()),
            step_us: step.map(|_| Vec::new()),
        };
        for (k, line) in lines.enumerate() {
            let f: Vec<&str> = line.split(',').collect();
            let field = |c: usize| f.get(c).copied().unwrap_or("");
            let number = |c: usize| -> Result<Option<f64>, String> {
                let s = field(c);
                if s.is_empty() {
                    return Ok(None);
                }
                s.parse().map(Some).map_err(|_| {
                    format!(
                        "{}: line {}: column '{}' = '{s}' is not a number",
                        path.display(),
                        k + 2,
                        header[c]
                    )
                })
            };
            if let (Some(v), Some(c)) = (&mut out.mode, mode) {
                v.push(field(c).to_string());
            }
            if let (Some(v), Some(c)) = (&mut out.gain_source, source) {
                v.push(field(c).to_string());
            }
            if let (Some(v), Some(c)) = (&mut out.gain_age_ticks, age) {
                v.push(number(c)?);
            }
            if let (Some(v), Some(c)) = (&mut out.step_us, step) {
                v.push(number(c)?);
            }
        }
        Ok(out)
    }
}

/// One finished run as the page reads it.
pub struct RunData<'a> {
    pub label: &'a str,
    pub summary: &'a Summary,
    pub trajectory: &'a Trajectory,
    pub steps: &'a StepColumns,
}

/// Rows per displayed chart point: the smallest of 1, 2, 5, 10, 20, 50, ... that gives at most
/// `points` points over `n` rows.
pub fn chart_buckets(n: usize, points: usize) -> Buckets {
    let need = n.div_ceil(points.max(1)).max(1);
    let mut stride = 1;
    for decade in [1usize, 10, 100, 1000, 10_000, 100_000] {
        if let Some(s) = [1, 2, 5].iter().map(|m| m * decade).find(|&s| s >= need) {
            stride = s;
            break;
        }
    }
    Buckets { n, stride }
}

/// Most points per chart series: at 1 kHz, one per 10 ms of a 10 s run.
pub const CHART_POINTS: usize = 1200;

/// The index of `value` in `known`, extended by the values met that it does not list.
fn category(known: &mut Vec<String>, value: &str) -> Option<f64> {
    if value.is_empty() {
        return None;
    }
    let k = match known.iter().position(|c| c == value) {
        Some(k) => k,
        None => {
            known.push(value.to_string());
            known.len() - 1
        }
    };
    Some(k as f64)
}

/// A step chart of a text column over the runs (`column` picks it), categories in `known`'s
/// order (nominal first) then as met; each point is the worst step of its interval.
fn category_chart(
    title: &str,
    runs: &[(&RunData, Buckets)],
    known: Vec<String>,
    column: impl Fn(&StepColumns) -> Option<&Vec<String>>,
) -> Option<Chart> {
    let mut known = known;
    let mut out: Option<Chart> = None;
    for (run, (r, b)) in runs.iter().enumerate() {
        let Some(values) = column(r.steps) else {
            continue;
        };
        let coded: Vec<Option<f64>> = values.iter().map(|v| category(&mut known, v)).collect();
        let x = time_of(r.trajectory, b);
        let label = if runs.len() > 1 { r.label } else { title };
        let c = Chart::time(title, "", x).with_series(
            label,
            // The categories are listed from nominal to degraded: the interval's largest
            // index is its worst step, so a single safe or fallback tick shows.
            b.reduce(Reduce::Max, |k| coded.get(k).copied().flatten()),
            run,
        );
        out = Some(match out {
            None => c,
            Some(prev) => prev.overlay(c),
        });
    }
    out.map(|mut c| {
        c.style = ChartStyle::Step;
        c.categories = known;
        c
    })
}

fn time_of(tr: &Trajectory, b: &Buckets) -> Vec<f64> {
    b.rows().into_iter().map(|r| tr.t[r]).collect()
}

/// A time chart per run of `series(run) -> [(label, values per row, reduce)]`, overlaid.
fn numeric_chart(
    title: &str,
    y_label: &str,
    runs: &[(&RunData, Buckets)],
    series: impl Fn(&RunData) -> Vec<(String, Vec<Option<f64>>, Reduce)>,
) -> Option<Chart> {
    let mut out: Option<Chart> = None;
    for (run, (r, b)) in runs.iter().enumerate() {
        let s = series(r);
        if s.is_empty() {
            continue;
        }
        let mut c = Chart::time(title, y_label, time_of(r.trajectory, b));
        for (label, values, how) in s {
            c = c.with_series(
                &label,
                b.reduce(how, |k| values.get(k).copied().flatten()),
                run,
            );
        }
        out = Some(match out {
            None => c,
            Some(prev) => prev.overlay(c),
        });
    }
    out
}

/// Every chart of the run page, in reading order.
pub fn run_charts(runs: &[RunData]) -> Vec<Chart> {
    let with_buckets: Vec<(&RunData, Buckets)> = runs
        .iter()
        .map(|r| (r, chart_buckets(r.trajectory.len(), CHART_POINTS)))
        .collect();
    let runs = &with_buckets[..];
    let joints = runs[0].0.summary.joints();
    let mut charts = Vec::new();
    let shown = |j: &Joints, i: usize, v: &[f64]| -> Vec<Option<f64>> {
        v.iter().map(|&x| Some(j.shown(i, x))).collect()
    };
    for g in groups(&joints) {
        let unit = joints.shown_unit(g.indices[0]);
        charts.extend(numeric_chart(
            &format!("{} ({unit})", g.title),
            unit,
            runs,
            |r| {
                g.indices
                    .iter()
                    .map(|&i| {
                        (
                            joints.names[i].clone(),
                            shown(&joints, i, &r.trajectory.q[i]),
                            Reduce::First,
                        )
                    })
                    .collect()
            },
        ));
    }
    charts.extend(
        numeric_chart(
            "distance to the target: max |q - q_ref| per group (m, deg)",
            "m, deg",
            runs,
            |r| {
                groups(&joints)
                    .iter()
                    .map(|g| {
                        let tr = r.trajectory;
                        let v = (0..tr.len())
                            .map(|k| {
                                g.indices
                                    .iter()
                                    .map(|&i| joints.shown(i, tr.q[i][k] - tr.q_ref[i]).abs())
                                    .reduce(f64::max)
                            })
                            .collect();
                        (g.title.to_string(), v, Reduce::First)
                    })
                    .collect()
            },
        )
        .map(|mut c| {
            c.log_y = true;
            c
        }),
    );
    let modes = [
        Mode::FiniteTime,
        Mode::StationKeeping,
        Mode::InfiniteHorizon,
        Mode::Lqr,
        Mode::Safe,
    ];
    charts.extend(category_chart(
        "controller mode",
        runs,
        modes.iter().map(|m| mode_name(*m).to_string()).collect(),
        |s| s.mode.as_ref(),
    ));
    let sources = [
        GainSource::Fresh,
        GainSource::Held { failed_solves: 0 },
        GainSource::Fallback,
    ];
    charts.extend(category_chart(
        "gain behind each command",
        runs,
        sources
            .iter()
            .map(|s| source_name(*s).to_string())
            .collect(),
        |s| s.gain_source.as_ref(),
    ));
    charts.extend(numeric_chart(
        "gain age (ticks, largest in each point's interval)",
        "ticks",
        runs,
        |r| {
            r.steps
                .gain_age_ticks
                .iter()
                .map(|v| ("gain age".to_string(), v.clone(), Reduce::Max))
                .collect()
        },
    ));
    charts.extend(margin_chart(runs));
    for g in groups(&joints) {
        let unit = if g.key == "base_position" { "N" } else { "N m" };
        charts.extend(numeric_chart(
            &format!("u: {} ({unit})", g.title),
            unit,
            runs,
            |r| {
                g.indices
                    .iter()
                    .map(|&i| {
                        (
                            joints.names[i].clone(),
                            r.trajectory.u[i].iter().map(|&x| Some(x)).collect(),
                            Reduce::First,
                        )
                    })
                    .collect()
            },
        ));
    }
    charts.extend(numeric_chart(
        "control step time (us, largest in each point's interval)",
        "us",
        runs,
        |r| {
            r.steps
                .step_us
                .iter()
                .map(|v| ("step".to_string(), v.clone(), Reduce::Max))
                .collect()
        },
    ));
    charts
}

/// The controller's margins and the simulation's PBH margins (smallest in each interval).
fn margin_chart(runs: &[(&RunData, Buckets)]) -> Option<Chart> {
    numeric_chart(
        "margins (section 4.1; smallest in each point's interval)",
        "margin",
        runs,
        |r| {
            let m = &r.trajectory.margins;
            [
                ("controller controllability", &m.controller_controllability),
                ("controller observability", &m.controller_observability),
                ("PBH controllability", &m.pbh_controllability),
                ("PBH observability", &m.pbh_observability),
            ]
            .into_iter()
            .filter(|(_, v)| v.iter().any(Option::is_some))
            .map(|(l, v)| (l.to_string(), v.clone(), Reduce::Min))
            .collect()
        },
    )
    .map(|mut c| {
        c.log_y = true;
        c
    })
}

/// The panel: each run's outcome, the final-error table, the charts.
pub fn run_sections(runs: &[RunData]) -> Result<Vec<Section>, String> {
    let mut out = Vec::new();
    for r in runs {
        let s = r.summary;
        let status = match (&s.failure, s.completed) {
            (Some(f), _) => format!("stopped early: {f}"),
            (None, true) => format!("completed, t = {:.3} s", s.t_end),
            (None, false) => format!("stopped at t = {:.3} s", s.t_end),
        };
        let head = format!(
            "{}\n{} (law {}), {status}\n{}",
            s.scenario,
            s.scenario_file,
            s.law,
            health_line(s)
        );
        out.push(Section::html(r.label, paragraphs(&head)));
    }
    let table = match runs {
        [a] => run_table(a.summary),
        [a, b] => compare_table((a.label, a.summary), (b.label, b.summary))?,
        _ => return Err(format!("a page shows one or two runs, not {}", runs.len())),
    };
    out.push(Section::html(
        "Final error against the paper's table",
        table.html(),
    ));
    out.extend(run_charts(runs).into_iter().map(Section::Chart));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chart_strides_are_round() {
        assert_eq!(chart_buckets(10_001, CHART_POINTS).stride, 10);
        assert_eq!(chart_buckets(60_000, CHART_POINTS).stride, 50);
        assert_eq!(chart_buckets(60_001, CHART_POINTS).stride, 100);
        assert_eq!(chart_buckets(500, CHART_POINTS).stride, 1);
        assert_eq!(chart_buckets(0, CHART_POINTS).stride, 1);
    }

    #[test]
    fn unknown_categories_are_added_in_order() {
        let mut k = vec!["a".to_string()];
        assert_eq!(category(&mut k, "b"), Some(1.0));
        assert_eq!(category(&mut k, "a"), Some(0.0));
        assert_eq!(category(&mut k, ""), None);
        assert_eq!(k, ["a", "b"]);
    }
}
