//! The page of a rehearsal (issue 27; `sms-hil --view`, `sms-hil --view-only`): the same
//! self-contained page as `sms-sim view` (`plant_sim::output::page`), built from the
//! rehearsal's own files through their typed readers: `hil-report.json` (verdict, deadline
//! evidence, gain task, final error), `timing.csv` (one row per tick: the deadline histograms,
//! the command source, the mode and gain source of each command) and `trajectory.csv` (the
//! robot in 3D, when the rig is the real pair: its coordinates are the built-in robot's).
//!
//! The gain's age is in the report as a distribution (`gain_task.gain_age_ticks`); the files
//! carry no per-tick age, so the page shows its percentiles and, per tick, the gain source
//! (fresh, held, fallback) from each command's health bits.

use crate::messages::robot_bits as bits;
use crate::records::{read_timing_csv, HilReport, RecordError, TimingRow};
use crate::records::{read_trajectory_csv, CommandSource, TrajectoryRow};
use plant_sim::output::page::charts::{histogram, shown, Buckets, Chart, ChartStyle, Reduce};
use plant_sim::output::page::run::{chart_buckets, CHART_POINTS};
use plant_sim::output::page::scene::{frame_rows, still, track, SceneModel};
use plant_sim::output::page::{html_table, paragraphs, Page, Section};
use plant_sim::stats::Percentiles;
use std::path::{Path, PathBuf};

/// Displayed frames per second of rehearsal time in the 3D view.
const FPS: f64 = 50.0;
/// Bins of each deadline histogram.
const BINS: usize = 60;

/// Why the rehearsal's page could not be made: a record file that does not read (its file,
/// line and column), or the page builder's own message (`plant_sim::output::page`: the model's
/// shapes, the output file).
#[derive(Debug, thiserror::Error)]
pub enum PageError {
    #[error(transparent)]
    Record(#[from] RecordError),
    #[error("{0}")]
    Build(String),
}

impl From<String> for PageError {
    fn from(message: String) -> Self {
        PageError::Build(message)
    }
}

/// The rehearsal in `dir` as a page.
pub fn hil_page(dir: &Path) -> Result<Page, PageError> {
    let report = HilReport::read(&dir.join("hil-report.json"))?;
    let timing = read_timing_csv(&dir.join("timing.csv"))?;
    let trajectory = read_trajectory_csv(&dir.join("trajectory.csv"))?;
    let mut sections = vec![
        Section::html("Verdict", verdict_html(&report)),
        Section::html("Deadline evidence", evidence_html(&report)),
    ];
    if let Some(g) = &report.gain_task {
        sections.push(Section::html("Gain task (two tasks)", gain_html(g)));
    }
    if let Some(f) = &report.final_error {
        sections.push(Section::html("Final error", final_error_html(f)));
    }
    if !report.deadline_miss_details.is_empty() {
        sections.push(Section::html("Deadline misses", misses_html(&report)));
    }
    sections.extend(
        deadline_histograms(&timing, report.rate_hz)
            .into_iter()
            .map(Section::Chart),
    );
    sections.extend(
        tick_charts(&timing, report.rate_hz, report.gain_task.is_some())
            .into_iter()
            .map(Section::Chart),
    );
    let (scene, tracks, target) = match robot(&report, &trajectory)? {
        Some((s, t, g)) => (Some(s), vec![t], g),
        None => (None, Vec::new(), None),
    };
    Ok(Page {
        title: format!("HIL rehearsal: {}", report.rig),
        subtitle: format!(
            "{} Hz, {} of {} ticks, {}",
            report.rate_hz,
            report.ticks_run,
            report.ticks,
            if report.pass { "PASS" } else { "FAIL" }
        ),
        kind: "hil".into(),
        scene,
        tracks,
        target,
        sections,
        campaign: None,
    })
}

/// Write `dir/index.html`; its path and size.
pub fn write_hil_page(dir: &Path) -> Result<(PathBuf, usize), PageError> {
    let page = hil_page(dir)?;
    let out = dir.join("index.html");
    let bytes = page.write(&out)?;
    Ok((out, bytes))
}

/// `sms-hil --view`, `--view-only`: write `dir/index.html` and say where, and how large.
pub fn write_and_say(dir: &Path) -> Result<(), PageError> {
    let (path, bytes) = write_hil_page(dir)?;
    println!("wrote {} ({:.2} MB)", path.display(), bytes as f64 / 1e6);
    Ok(())
}

type Robot = (
    SceneModel,
    plant_sim::output::page::scene::Track,
    Option<plant_sim::output::page::scene::Track>,
);

/// The robot, its motion and its target, when the rehearsal's coordinates are the built-in
/// robot's (the real pair); `None` for the demonstration pair (20 double integrators).
fn robot(report: &HilReport, rows: &[TrajectoryRow]) -> Result<Option<Robot>, PageError> {
    let model = controller::models::SMS20;
    let Some(f) = &report.final_error else {
        return Ok(None);
    };
    let names: Vec<&str> = model.joints.iter().map(|j| j.name).collect();
    if rows.is_empty() || !names.iter().all(|n| f.per_joint.contains_key(*n)) {
        return Ok(None);
    }
    let scene = SceneModel::new(&model, controller::models::SMS20_URDF)?;
    let t: Vec<f64> = rows.iter().map(|r| r.t).collect();
    let stride = ((report.rate_hz / FPS).floor() as usize).max(1);
    let q_at = |k: usize| nalgebra::SVector::<f64, 20>::from_column_slice(&rows[k].q);
    let motion = track(
        &model,
        "rehearsal",
        &t,
        &frame_rows(rows.len(), stride),
        q_at,
    )?;
    // The report's final error is q - target at the last state, per coordinate.
    let last = rows.len() - 1;
    let target =
        nalgebra::SVector::<f64, 20>::from_fn(|i, _| rows[last].q[i] - f.per_joint[names[i]]);
    Ok(Some((
        scene,
        motion,
        Some(still(&model, "target", &target)?),
    )))
}

fn verdict_html(r: &HilReport) -> String {
    let mut lines = format!(
        "{}\n{} Hz ({} us period), {} of {} ticks run, plant: {}\n",
        if r.pass { "PASS" } else { "FAIL" },
        r.rate_hz,
        r.period_us,
        r.ticks_run,
        r.ticks,
        r.plant_exit
    );
    for v in &r.verdict {
        lines += v;
        lines.push('\n');
    }
    if let Some(c) = &r.two_rate_reference {
        lines += &format!(
            "in-process two-rate reference (P = {}, L = {} ticks): final max |q - target| {:.4} here, {:.4} in process ({:.2} %, limit {:.0} %)\n",
            c.gain_period_ticks,
            c.gain_latency_ticks,
            c.bridge_max_abs_q_error,
            c.reference_max_abs_q_error,
            100.0 * c.relative_difference,
            100.0 * c.limit
        );
    }
    if let Some(c) = &r.inprocess {
        lines += &format!(
            "in-process run: {} of {} rows compared, bitwise equal: {}, largest difference {:e}\n",
            c.compared_rows, c.bridge_rows, c.bitwise_equal, c.max_abs_diff
        );
    }
    paragraphs(&lines)
}

fn pct_row(name: &str, p: &Option<Percentiles>) -> Vec<String> {
    let mut row = vec![name.to_string()];
    match p {
        Some(p) => row.extend(
            [p.p50, p.p99, p.p999, p.max]
                .iter()
                .map(|v| format!("{v:.1}"))
                .chain([p.count.to_string()]),
        ),
        None => row.extend(["-"; 5].map(String::from)),
    }
    row
}

fn evidence_html(r: &HilReport) -> String {
    let c = &r.deadline_miss_causes;
    let counts = html_table(
        &["", "ticks"],
        &[
            vec!["deadline misses".into(), r.deadline_misses.to_string()],
            vec![
                "  caused by compute".into(),
                c.compute_over_budget.to_string(),
            ],
            vec![
                "  OS wake-up lateness".into(),
                c.os_wakeup_lateness.to_string(),
            ],
            vec!["  unexplained".into(), c.unexplained.to_string()],
            vec!["late answers".into(), r.late_commands.to_string()],
            vec!["held commands".into(), r.held_commands.to_string()],
            vec![
                "safe commands (missing / withheld)".into(),
                format!(
                    "{} / {}",
                    r.safe_commands.missing, r.safe_commands.withheld_by_controller
                ),
            ],
        ],
        1,
    );
    let times = html_table(
        &["us", "p50", "p99", "p99.9", "max", "samples"],
        &[
            pct_row("command compute (wall)", &r.compute_us),
            pct_row("command compute (CPU)", &r.compute_cpu_us),
            pct_row("round trip", &r.round_trip_us),
            pct_row("plant wake-up lateness", &r.wake_lateness_us),
            pct_row("period jitter", &r.period_jitter_us),
            pct_row("state delivery", &r.state_delivery_us),
        ],
        1,
    );
    format!(
        "{counts}{times}<p class=\"note\">compute budget {} us per step</p>",
        r.compute_budget_us
    )
}

fn gain_html(g: &crate::records::GainTaskStats) -> String {
    let times = html_table(
        &["", "p50", "p99", "p99.9", "max", "samples"],
        &[
            pct_row("gain solve (us, padding included)", &g.gain_solve_us),
            pct_row("solver only (us)", &g.gain_solver_only_us),
            pct_row("gain age at each command (ticks)", &g.gain_age_ticks),
        ],
        1,
    );
    let counts = html_table(
        &["", ""],
        &[
            vec![
                "gains published".into(),
                format!("{} ({:.0} per s)", g.gains_published, g.gains_per_s),
            ],
            vec!["failed solves".into(), g.failed_solves.to_string()],
            vec![
                "commands: fresh / held / fallback / safe".into(),
                format!(
                    "{} / {} / {} / {}",
                    g.fresh_commands, g.held_commands, g.fallback_commands, g.safe_commands
                ),
            ],
            vec![
                "largest gain age".into(),
                format!(
                    "{} ticks (fallback beyond {} s)",
                    g.gain_age_max_ticks, g.max_gain_age_s
                ),
            ],
            vec![
                "solve padded to at least".into(),
                format!("{} ms", g.gain_min_ms),
            ],
        ],
        1,
    );
    times + &counts
}

fn final_error_html(f: &crate::records::FinalError) -> String {
    let model = controller::models::SMS20;
    // The robot's coordinate order when they are its coordinates, else the report's.
    let mut names: Vec<&str> = model.joints.iter().map(|j| j.name).collect();
    if !names.iter().all(|n| f.per_joint.contains_key(*n)) {
        names = f.per_joint.keys().map(String::as_str).collect();
    }
    let rows: Vec<Vec<String>> = names
        .iter()
        .map(|&name| {
            let e = f.per_joint[name];
            let revolute = model
                .joints
                .iter()
                .find(|j| j.name == name)
                .is_some_and(|j| j.kind == controller::JointKind::Revolute);
            let (v, unit) = if revolute {
                (e.to_degrees(), "deg")
            } else {
                (e, "m")
            };
            vec![name.to_string(), unit.into(), format!("{v:+.4}")]
        })
        .collect();
    format!(
        "<p>t = {:.3} s: max |q - target| {:.4}, max |qd| {:.4} (SI)</p>{}",
        f.t,
        f.max_abs_q_error,
        f.max_abs_qd,
        html_table(&["coordinate", "unit", "q - target"], &rows, 2)
    )
}

fn misses_html(r: &HilReport) -> String {
    let text = |v: serde_json::Value| match v {
        serde_json::Value::String(s) => s,
        other => other.to_string(),
    };
    let rows: Vec<Vec<String>> = r
        .deadline_miss_details
        .iter()
        .map(|m| {
            vec![
                m.tick.to_string(),
                text(serde_json::to_value(m.cause).unwrap_or_default()),
                text(serde_json::to_value(m.why).unwrap_or_default()),
                format!("{:.1}", m.this_tick_wake_lateness_us),
            ]
        })
        .collect();
    let shown = if r.deadline_misses as usize > rows.len() {
        format!("the first {} of {}", rows.len(), r.deadline_misses)
    } else {
        format!("all {}", rows.len())
    };
    format!(
        "<details><summary>{shown}, with their causes</summary>{}</details>",
        html_table(&["tick", "cause", "why", "wake-up lateness (us)"], &rows, 3)
    )
}

/// A histogram chart of `values` (us), counts on a log axis (empty bins are gaps).
fn histogram_chart(title: &str, values: &[f64]) -> Option<Chart> {
    let (centres, counts) = histogram(values, BINS, None);
    if centres.is_empty() {
        return None;
    }
    let mut c = Chart::time(title, "ticks", centres).with_series(
        "ticks",
        counts
            .iter()
            .map(|&n| (n > 0).then_some(n as f64))
            .collect(),
        0,
    );
    c.x_label = "us".into();
    c.style = ChartStyle::Bars;
    c.log_y = true;
    c.time_axis = false;
    Some(c)
}

/// Per-tick values in us (`None` for the ticks that have none).
fn per_tick_us(timing: &[TimingRow], rate_hz: f64) -> [(&'static str, Vec<Option<f64>>); 5] {
    let ns = |v: i64| (v >= 0).then_some(v as f64 / 1e3);
    let period_ns = 1e9 / rate_hz;
    [
        (
            "command compute (us)",
            timing.iter().map(|r| ns(r.compute_ns)).collect(),
        ),
        (
            "round trip (us)",
            timing.iter().map(|r| ns(r.rt_ns)).collect(),
        ),
        (
            "plant wake-up lateness (us)",
            timing
                .iter()
                .map(|r| Some(r.wake_ns.saturating_sub(r.sched_ns) as f64 / 1e3))
                .collect(),
        ),
        (
            "period jitter |wake-up interval - T| (us)",
            timing
                .iter()
                .enumerate()
                .map(|(k, r)| {
                    let prev = timing.get(k.checked_sub(1)?)?;
                    Some(((r.wake_ns as f64 - prev.wake_ns as f64) - period_ns).abs() / 1e3)
                })
                .collect(),
        ),
        (
            "state delivery (us)",
            timing.iter().map(|r| ns(r.flight_rx_delay_ns)).collect(),
        ),
    ]
}

fn deadline_histograms(timing: &[TimingRow], rate_hz: f64) -> Vec<Chart> {
    per_tick_us(timing, rate_hz)
        .iter()
        .filter_map(|(title, v)| {
            let values: Vec<f64> = v.iter().flatten().copied().collect();
            histogram_chart(&format!("histogram: {title}"), &values)
        })
        .collect()
}

fn source_name(s: CommandSource) -> &'static str {
    match s {
        CommandSource::Fresh => "fresh",
        CommandSource::Hold => "hold",
        CommandSource::SafeMissing => "safe_missing",
        CommandSource::SafeInvalid => "safe_invalid",
        CommandSource::Final => "final",
    }
}

/// The mode in a command's health word (the law's bits), as an index of [`MODES`].
const MODES: [&str; 5] = [
    "finite_time",
    "station_keeping",
    "infinite_horizon",
    "lqr",
    "none",
];
fn mode_index(health: u32) -> f64 {
    let mode_bits = [
        bits::MODE_FINITE_TIME,
        bits::MODE_STATION_KEEPING,
        bits::MODE_INFINITE_HORIZON,
        bits::MODE_LQR,
    ];
    mode_bits
        .iter()
        .position(|b| health & b != 0)
        .unwrap_or(MODES.len() - 1) as f64
}

const GAIN_SOURCES: [&str; 3] = ["fresh", "held", "fallback"];
fn gain_source_index(health: u32) -> f64 {
    if health & bits::GAIN_FALLBACK != 0 {
        2.0
    } else if health & bits::GAIN_HELD != 0 {
        1.0
    } else {
        0.0
    }
}

fn category_chart(title: &str, x: Vec<f64>, values: Vec<Option<f64>>, names: &[&str]) -> Chart {
    let mut c = Chart::time(title, "", x).with_series(title, values, 0);
    c.style = ChartStyle::Step;
    c.categories = names.iter().map(|s| s.to_string()).collect();
    c
}

/// Per-tick charts: the command source, mode and gain source (categories), and the times
/// (largest in each point's interval).
fn tick_charts(timing: &[TimingRow], rate_hz: f64, two_tasks: bool) -> Vec<Chart> {
    let b: Buckets = chart_buckets(timing.len(), CHART_POINTS);
    let x: Vec<f64> = b
        .rows()
        .iter()
        .map(|&k| timing[k].tick as f64 / rate_hz)
        .collect();
    // A category over a bucket: its worst (largest index) value, so one held tick shows.
    let worst = |f: &dyn Fn(&TimingRow) -> Option<f64>| b.reduce(Reduce::Max, |k| f(&timing[k]));
    let sources = ["fresh", "hold", "safe_missing", "safe_invalid", "final"];
    let source_index = |r: &TimingRow| {
        sources
            .iter()
            .position(|s| *s == source_name(r.source))
            .map(|i| i as f64)
    };
    let answered = |r: &TimingRow| r.source == CommandSource::Fresh;
    let mut charts = vec![
        category_chart(
            "command applied at each tick",
            x.clone(),
            worst(&|r| source_index(r)),
            &sources,
        ),
        category_chart(
            "controller mode",
            x.clone(),
            worst(&|r| answered(r).then(|| mode_index(r.health))),
            &MODES,
        ),
    ];
    if two_tasks {
        charts.push(category_chart(
            "gain behind each command",
            x.clone(),
            worst(&|r| answered(r).then(|| gain_source_index(r.health))),
            &GAIN_SOURCES,
        ));
    }
    for (title, v) in per_tick_us(timing, rate_hz) {
        let mut c = Chart::time(
            &format!("{title}, largest in each point's interval"),
            "us",
            x.clone(),
        )
        .with_series(title, b.reduce(Reduce::Max, |k| v[k]), 0);
        c.log_y = title.starts_with("plant") || title.starts_with("period");
        if c.log_y {
            // Zero lateness has no logarithm: drawn as a gap.
            for s in &mut c.series {
                for v in &mut s.values {
                    *v = v.filter(|x| *x > 0.0).and_then(shown);
                }
            }
        }
        charts.push(c);
    }
    charts
}
