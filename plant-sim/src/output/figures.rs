//! The figures of a run as PNG (plotters, bitmap backend, the bundled DejaVu Sans font), the
//! equivalents of the paper's section 5 figures:
//! - `positions.png`, `rates.png`: base position, base attitude, right arm, left arm, solid
//!   lines with the targets dashed (Figs. 8, 9; Figs. 13, 14 for the depleted-fuel run);
//! - `forces.png`: generalized forces, base forces, base torques, each arm's torques (Fig. 10);
//! - open-loop test: `accelerations.png` (plant acceleration, desired dashed) and
//!   `acceleration_error.png` (Figs. 6, 7);
//! - `sms-sim compare`: `compare_positions.png`, `compare_rates.png`, `compare_forces.png`, two
//!   runs overlaid (Fig. 12: SDRE in colour, the other run in black).

use super::csv::Trajectory;
use super::joints::{groups, Group, Joints};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::OnceLock;

/// DejaVu Sans (Bitstream Vera license, `assets/DejaVuSans-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Makes the bundled font the `"sans-serif"` of every plotters figure of the process (once;
/// later calls return the first result). Also used by the bridge's latency figure.
pub fn register_font() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| "the bundled font cannot be read".to_string())
    })
    .clone()
}

/// Colours of the joints of a panel (up to 7 per group, then repeated).
pub(crate) const COLORS: [RGBColor; 7] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

/// One line of a panel.
pub struct Line {
    pub label: Option<String>,
    pub t: Vec<f64>,
    pub y: Vec<f64>,
    pub color: RGBColor,
    pub dashed: bool,
    pub width: u32,
}

/// One plot.
pub struct Panel {
    pub title: String,
    pub y_label: String,
    pub lines: Vec<Line>,
}

/// At most this many points per line (every k-th sample, plus the last).
const MAX_POINTS: usize = 2500;

fn thin(t: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = t.len().min(y.len());
    let step = n.div_ceil(MAX_POINTS).max(1);
    let mut idx: Vec<usize> = (0..n).step_by(step).collect();
    if n > 0 && idx.last() != Some(&(n - 1)) {
        idx.push(n - 1);
    }
    (
        idx.iter().map(|&k| t[k]).collect(),
        idx.iter().map(|&k| y[k]).collect(),
    )
}

fn range(lines: &[Line]) -> (f64, f64, f64, f64) {
    let (mut t0, mut t1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for l in lines {
        for (&t, &y) in l.t.iter().zip(&l.y) {
            if t.is_finite() && y.is_finite() {
                t0 = t0.min(t);
                t1 = t1.max(t);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    if !t0.is_finite() {
        return (0.0, 1.0, -1.0, 1.0);
    }
    if t1 <= t0 {
        t1 = t0 + 1.0;
    }
    let span = y1 - y0;
    let pad = if span > 0.0 {
        0.06 * span
    } else {
        (y0.abs() * 0.1).max(1e-9)
    };
    (t0, t1, y0 - pad, y1 + pad)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let (t0, t1, y0, y1) = range(&p.lines);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .y_label_formatter(&|v: &f64| tick(*v, y0, y1))
        .x_desc("t (s)")
        .y_desc(p.y_label.as_str())
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| e.to_string())?;
    let mut labelled = false;
    for l in &p.lines {
        let style = ShapeStyle {
            color: l.color.to_rgba(),
            filled: false,
            stroke_width: l.width,
        };
        let pts =
            l.t.iter()
                .copied()
                .zip(l.y.iter().copied())
                .filter(|(t, y)| t.is_finite() && y.is_finite());
        if l.dashed {
            chart
                .draw_series(DashedLineSeries::new(pts, 8, 5, style))
                .map_err(|e| e.to_string())?;
        } else {
            let series = chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(|e| e.to_string())?;
            if let Some(label) = &l.label {
                let c = l.color;
                let w = l.width;
                series.label(label.as_str()).legend(move |(x, y)| {
                    PathElement::new(
                        vec![(x, y), (x + 20, y)],
                        ShapeStyle {
                            color: c.to_rgba(),
                            filled: false,
                            stroke_width: w + 1,
                        },
                    )
                });
                labelled = true;
            }
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Tick label: exponent form when the axis' numbers are very small or large.
fn tick(v: f64, y0: f64, y1: f64) -> String {
    let m = y0.abs().max(y1.abs());
    if !(1e-2..1e5).contains(&m) {
        format!("{v:.2e}")
    } else if m < 1.0 {
        format!("{v:.3}")
    } else {
        format!("{v:.1}")
    }
}

/// Draw panels on a grid of `cols` columns into a PNG.
pub fn draw(path: &Path, title: &str, panels: &[Panel], cols: usize) -> Result<(), String> {
    register_font()?;
    let cols = cols.clamp(1, panels.len().max(1));
    let rows = panels.len().div_ceil(cols).max(1);
    let (w, h) = (800 * cols as u32, 520 * rows as u32 + 50);
    let fail = |e: String| format!("{}: {e}", path.display());
    {
        let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let root = root
            .titled(title, ("sans-serif", 28))
            .map_err(|e| fail(e.to_string()))?;
        let areas = root.split_evenly((rows, cols));
        for (a, p) in areas.iter().zip(panels) {
            draw_panel(a, p).map_err(fail)?;
        }
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    Ok(())
}

/// What a panel shows of each joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    Position,
    Rate,
    Force,
    Acceleration,
    AccelerationError,
}

impl Quantity {
    fn series<'a>(&self, tr: &'a Trajectory) -> &'a [Vec<f64>] {
        match self {
            Quantity::Position => &tr.q,
            Quantity::Rate => &tr.qd,
            Quantity::Force => &tr.u,
            Quantity::Acceleration => &tr.qdd,
            Quantity::AccelerationError => &tr.qdd_err_hold,
        }
    }

    /// Panel title and y label of group `g`.
    fn labels(&self, j: &Joints, g: &Group) -> (String, String) {
        let rev = j.revolute[g.indices[0]];
        let (lin, ang) = match self {
            Quantity::Position => ("m", "deg"),
            Quantity::Rate => ("m/s", "deg/s"),
            Quantity::Force => ("N", "N m"),
            Quantity::Acceleration | Quantity::AccelerationError => ("m/s²", "deg/s²"),
        };
        let arm = |what: &str| format!("{} joint {what}", capitalize(g.title));
        let title = match (self, g.key) {
            (Quantity::Position, "base_position") => "Base position".to_string(),
            (Quantity::Position, "base_attitude") => "Base attitude (XYZ Euler angles)".to_string(),
            (Quantity::Position, _) => arm("angles"),
            (Quantity::Rate, "base_position") => "Base velocity".to_string(),
            (Quantity::Rate, "base_attitude") => "Base Euler angle rates".to_string(),
            (Quantity::Rate, _) => arm("rates"),
            (Quantity::Force, "base_position") => "Base forces".to_string(),
            (Quantity::Force, "base_attitude") => "Base torques".to_string(),
            (Quantity::Force, _) => arm("torques"),
            (Quantity::Acceleration, "base_position") => "Base linear acceleration".to_string(),
            (Quantity::Acceleration, "base_attitude") => {
                "Base Euler angle acceleration".to_string()
            }
            (Quantity::Acceleration, _) => arm("accelerations"),
            (Quantity::AccelerationError, "base_position") => {
                "Base linear acceleration error".to_string()
            }
            (Quantity::AccelerationError, "base_attitude") => {
                "Base Euler angle acceleration error".to_string()
            }
            (Quantity::AccelerationError, _) => arm("acceleration error"),
        };
        let unit = if rev { ang } else { lin };
        let sym = match self {
            Quantity::Position => "q",
            Quantity::Rate => "qd",
            Quantity::Force => "u",
            Quantity::Acceleration => "qdd",
            Quantity::AccelerationError => "qdd - qdd_des",
        };
        (title, format!("{sym} ({unit})"))
    }
}

fn capitalize(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}

fn short(name: &str) -> String {
    name.strip_prefix("base_")
        .or_else(|| name.strip_prefix("r_"))
        .or_else(|| name.strip_prefix("l_"))
        .unwrap_or(name)
        .to_string()
}

/// Values of joint i in the unit the figures show: angles (and their rates and accelerations)
/// in deg; forces and torques stay in N and N m.
fn shown(q: Quantity, j: &Joints, i: usize, v: &[f64]) -> Vec<f64> {
    if q == Quantity::Force {
        v.to_vec()
    } else {
        v.iter().map(|&x| j.shown(i, x)).collect()
    }
}

/// Panels of one run: one per joint group; dashed targets for positions, dashed desired
/// accelerations for the open-loop accelerations.
fn run_panels(j: &Joints, tr: &Trajectory, q: Quantity) -> Vec<Panel> {
    let data = q.series(tr);
    groups(j)
        .iter()
        .map(|g| {
            let (title, y_label) = q.labels(j, g);
            let mut lines = Vec::new();
            for (c, &i) in g.indices.iter().enumerate() {
                let color = COLORS[c % COLORS.len()];
                let (t, y) = thin(&tr.t, &shown(q, j, i, &data[i]));
                lines.push(Line {
                    label: Some(short(&j.names[i])),
                    t,
                    y,
                    color,
                    dashed: false,
                    width: 2,
                });
                if q == Quantity::Position && i < tr.q_ref.len() && !tr.t.is_empty() {
                    let r = j.shown(i, tr.q_ref[i]);
                    lines.push(Line {
                        label: None,
                        t: vec![tr.t[0], *tr.t.last().unwrap()],
                        y: vec![r, r],
                        color,
                        dashed: true,
                        width: 1,
                    });
                }
                if q == Quantity::Acceleration && !tr.qdd_des.is_empty() {
                    let (t, y) = thin(&tr.t, &shown(q, j, i, &tr.qdd_des[i]));
                    lines.push(Line {
                        label: None,
                        t,
                        y,
                        color: RGBColor(0, 0, 0),
                        dashed: true,
                        width: 1,
                    });
                }
            }
            Panel {
                title,
                y_label,
                lines,
            }
        })
        .collect()
}

/// Write the figures of one run into `dir`; returns the file names.
pub fn run_figures(
    dir: &Path,
    scenario: &str,
    j: &Joints,
    tr: &Trajectory,
) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut figure = |name: &str, title: String, q: Quantity| -> Result<(), String> {
        draw(&dir.join(name), &title, &run_panels(j, tr, q), 2)?;
        out.push(name.to_string());
        Ok(())
    };
    figure(
        "positions.png",
        format!("{scenario}: positions (dashed: target)"),
        Quantity::Position,
    )?;
    figure("rates.png", format!("{scenario}: rates"), Quantity::Rate)?;
    figure(
        "forces.png",
        format!("{scenario}: generalized forces"),
        Quantity::Force,
    )?;
    if !tr.qdd_des.is_empty() {
        figure(
            "accelerations.png",
            format!("{scenario}: accelerations (dashed black: desired)"),
            Quantity::Acceleration,
        )?;
        figure(
            "acceleration_error.png",
            format!("{scenario}: acceleration error at the end of each hold period"),
            Quantity::AccelerationError,
        )?;
    }
    if let Some(panels) = margin_panels(tr) {
        draw(
            &dir.join("margins.png"),
            &format!("{scenario}: controllability and observability margins (section 4.1)"),
            &panels,
            2,
        )?;
        out.push("margins.png".to_string());
    }
    Ok(out)
}

/// `margins.png`: log10 of the simulation's PBH margins (blue) and the controller's own margins
/// (orange: the Gramian's reciprocal condition, the weight's bound) over the run, one panel for
/// controllability and one for observability; `None` when the run has no margins.
fn margin_panels(tr: &Trajectory) -> Option<Vec<Panel>> {
    let m = &tr.margins;
    let log_line = |label: &str, v: &[Option<f64>], color: RGBColor| -> Option<Line> {
        let (t, y): (Vec<f64>, Vec<f64>) =
            tr.t.iter()
                .zip(v)
                .filter_map(|(t, v)| v.filter(|x| *x > 0.0).map(|x| (*t, x.log10())))
                .unzip();
        let (t, y) = thin(&t, &y);
        (!t.is_empty()).then(|| Line {
            label: Some(label.to_string()),
            t,
            y,
            color,
            dashed: false,
            width: 2,
        })
    };
    let (blue, orange) = (COLORS[0], COLORS[1]);
    let panel = |title: &str, pbh: &[Option<f64>], ctrl: &[Option<f64>], ctrl_label: &str| Panel {
        title: title.to_string(),
        y_label: "log10 margin".to_string(),
        lines: [
            log_line("simulation: PBH", pbh, blue),
            log_line(ctrl_label, ctrl, orange),
        ]
        .into_iter()
        .flatten()
        .collect(),
    };
    let panels = vec![
        panel(
            "controllability of (A, B)",
            &m.pbh_controllability,
            &m.controller_controllability,
            "controller: 1 / cond(E)",
        ),
        panel(
            "observability of (A, Q^1/2)",
            &m.pbh_observability,
            &m.controller_observability,
            "controller: 1 / cond(Q^1/2)",
        ),
    ];
    panels.iter().any(|p| !p.lines.is_empty()).then_some(panels)
}

/// Overlay two runs: `a` in colour, `b` in black (dashed targets in grey); returns file names.
pub fn compare_figures(
    dir: &Path,
    j: &Joints,
    a: (&str, &Trajectory),
    b: (&str, &Trajectory),
) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    for (name, q, what) in [
        ("compare_positions.png", Quantity::Position, "positions"),
        ("compare_rates.png", Quantity::Rate, "rates"),
        ("compare_forces.png", Quantity::Force, "generalized forces"),
    ] {
        let panels: Vec<Panel> = groups(j)
            .iter()
            .map(|g| {
                let (title, y_label) = q.labels(j, g);
                let mut lines = Vec::new();
                for (c, &i) in g.indices.iter().enumerate() {
                    let color = COLORS[c % COLORS.len()];
                    let (t, y) = thin(&b.1.t, &shown(q, j, i, &q.series(b.1)[i]));
                    let label = (c == 0).then(|| b.0.to_string());
                    lines.push(Line {
                        label,
                        t,
                        y,
                        color: RGBColor(0, 0, 0),
                        dashed: false,
                        width: 1,
                    });
                    let (t, y) = thin(&a.1.t, &shown(q, j, i, &q.series(a.1)[i]));
                    lines.push(Line {
                        label: Some(format!("{} {}", a.0, short(&j.names[i]))),
                        t,
                        y,
                        color,
                        dashed: false,
                        width: 2,
                    });
                    if q == Quantity::Position && i < a.1.q_ref.len() && !a.1.t.is_empty() {
                        let r = j.shown(i, a.1.q_ref[i]);
                        let t_end =
                            a.1.t
                                .last()
                                .unwrap()
                                .max(b.1.t.last().copied().unwrap_or(0.0));
                        lines.push(Line {
                            label: None,
                            t: vec![a.1.t[0], t_end],
                            y: vec![r, r],
                            color: RGBColor(150, 150, 150),
                            dashed: true,
                            width: 1,
                        });
                    }
                }
                Panel {
                    title,
                    y_label,
                    lines,
                }
            })
            .collect();
        let title = format!("{} (colour) vs {} (black): {what}", a.0, b.0);
        draw(&dir.join(name), &title, &panels, 2)?;
        out.push(name.to_string());
    }
    Ok(out)
}

/// One joint group of `gain_period.png`: (gain period in ms, final error over the per-tick
/// law's) with the latency equal to the period, and with zero latency.
pub struct SweepLine {
    pub label: String,
    pub latency_equal_period: Vec<(f64, f64)>,
    pub zero_latency: Vec<(f64, f64)>,
}

/// `gain_period.png` of `sms-sim gain-sweep`: each group's final error relative to the per-tick
/// law against the gain period (log scale), solid with filled dots for L = P, open circles for
/// L = 0; dashed black at 1 (the per-tick law), dashed grey at 1.05 (issue 13's 5 % target).
pub fn sweep_figure(path: &Path, title: &str, lines: &[SweepLine]) -> Result<(), String> {
    register_font()?;
    let fail = |e: String| format!("{}: {e}", path.display());
    let pts = || {
        lines
            .iter()
            .flat_map(|l| l.latency_equal_period.iter().chain(&l.zero_latency))
            .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0)
    };
    let x1 = pts().fold(1.0f64, |m, p| m.max(p.0)) * 1.3;
    let x0 = pts().fold(1.0f64, |m, p| m.min(p.0)) / 1.3;
    let y1 = pts().fold(1.06f64, |m, p| m.max(p.1));
    let y0 = pts().fold(0.94f64, |m, p| m.min(p.1));
    let pad = 0.05 * (y1 - y0);
    let root = BitMapBackend::new(path, (1000, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d((x0..x1).log_scale(), (y0 - pad)..(y1 + pad))
        .map_err(|e| fail(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("gain period P (ms); latency L = P, open circles L = 0")
        .y_desc("final error / per-tick law's (max over the group)")
        .x_label_formatter(&|v: &f64| format!("{v}"))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    for (level, color) in [(1.0, RGBColor(0, 0, 0)), (1.05, RGBColor(150, 150, 150))] {
        let style = ShapeStyle {
            color: color.to_rgba(),
            filled: false,
            stroke_width: 1,
        };
        chart
            .draw_series(DashedLineSeries::new(
                [(x0, level), (x1, level)],
                8,
                5,
                style,
            ))
            .map_err(|e| fail(e.to_string()))?;
    }
    for (k, l) in lines.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        let style = ShapeStyle {
            color: c.to_rgba(),
            filled: false,
            stroke_width: 2,
        };
        chart
            .draw_series(LineSeries::new(
                l.latency_equal_period.iter().copied(),
                style,
            ))
            .map_err(|e| fail(e.to_string()))?
            .label(l.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        chart
            .draw_series(
                l.latency_equal_period
                    .iter()
                    .map(|&p| Circle::new(p, 4, style.filled())),
            )
            .map_err(|e| fail(e.to_string()))?;
        chart
            .draw_series(l.zero_latency.iter().map(|&p| Circle::new(p, 7, style)))
            .map_err(|e| fail(e.to_string()))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    root.present().map_err(|e| fail(e.to_string()))
}
