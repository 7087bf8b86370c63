//! The campaign's figures (`sms-sim mc merge`, PNG by plotters with the bundled font):
//! - `cdf_final_error.png`: per joint group, the empirical CDF of the final error over the
//!   completed runs, its requirement dashed;
//! - `envelopes.png`: per group, the error's percentile bands over time (0.135 / 50 / 99.865 %,
//!   and the largest);
//! - `sensitivity.png`: the worst criterion ratio of each run against the parameters it
//!   depends on most (largest |Spearman rho|), the pass line dashed.

use crate::output::figures::{register_font, COLORS};
use plotters::prelude::*;
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    Line,
    Dashed,
    Dots,
}

pub struct Series {
    pub label: Option<String>,
    pub points: Vec<(f64, f64)>,
    pub color: RGBColor,
    pub mark: Mark,
}

pub struct XyPanel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

pub fn color(k: usize) -> RGBColor {
    COLORS[k % COLORS.len()]
}

fn bounds(p: &XyPanel) -> (f64, f64, f64, f64) {
    let pts = || {
        p.series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|(x, y)| x.is_finite() && y.is_finite())
    };
    let (mut x0, mut x1, mut y0, mut y1) = pts().fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), (x, y)| (a.min(*x), b.max(*x), c.min(*y), d.max(*y)),
    );
    if !x0.is_finite() {
        return (0.0, 1.0, 0.0, 1.0);
    }
    let pad = |lo: &mut f64, hi: &mut f64| {
        let span = *hi - *lo;
        let d = if span > 0.0 {
            0.05 * span
        } else {
            lo.abs().max(1e-12) * 0.1
        };
        *lo -= d;
        *hi += d;
    };
    pad(&mut x0, &mut x1);
    pad(&mut y0, &mut y1);
    (x0, x1, y0, y1)
}

fn label(v: f64, lo: f64, hi: f64) -> String {
    let m = lo.abs().max(hi.abs());
    if !(1e-2..1e4).contains(&m) {
        format!("{v:.1e}")
    } else if m < 1.0 {
        format!("{v:.3}")
    } else {
        format!("{v:.1}")
    }
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &XyPanel,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let (x0, x1, y0, y1) = bounds(p);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(75)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_label_formatter(&|v: &f64| label(*v, x0, x1))
        .y_label_formatter(&|v: &f64| label(*v, y0, y1))
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| e.to_string())?;
    let mut labelled = false;
    for s in &p.series {
        let style = ShapeStyle {
            color: s.color.to_rgba(),
            filled: s.mark == Mark::Dots,
            stroke_width: if s.mark == Mark::Dots { 1 } else { 2 },
        };
        let pts = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite());
        let drawn = match s.mark {
            Mark::Line => chart.draw_series(LineSeries::new(pts, style)),
            Mark::Dashed => chart.draw_series(DashedLineSeries::new(pts, 8, 5, style)),
            Mark::Dots => chart.draw_series(pts.map(|p| Circle::new(p, 2, style))),
        }
        .map_err(|e| e.to_string())?;
        if let Some(l) = &s.label {
            drawn
                .label(l.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            labelled = true;
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Draw `panels` on a grid of `cols` columns into the PNG at `path`.
pub fn draw_xy(path: &Path, title: &str, panels: &[XyPanel], cols: usize) -> Result<(), String> {
    register_font()?;
    let cols = cols.clamp(1, panels.len().max(1));
    let rows = panels.len().div_ceil(cols).max(1);
    let fail = |e: String| format!("{}: {e}", path.display());
    let root =
        BitMapBackend::new(path, (640 * cols as u32, 440 * rows as u32 + 50)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let root = root
        .titled(title, ("sans-serif", 24))
        .map_err(|e| fail(e.to_string()))?;
    for (a, p) in root.split_evenly((rows, cols)).iter().zip(panels) {
        panel(a, p).map_err(fail)?;
    }
    root.present().map_err(|e| fail(e.to_string()))
}
