//! `latency.png`: the rehearsal's timing distributions as histograms (plotters, bitmap backend,
//! plant-sim's bundled font, as every figure of the project), one panel per distribution:
//! counts on a logarithmic axis, the 50th, 99th and 99.9th percentiles as vertical lines, an
//! optional dashed reference (the compute budget, the period), and what lies beyond the axis in
//! one red bar at its right end.

use crate::report::percentiles_us;
use plant_sim::output::figures::register_font;
use plant_sim::stats::Percentiles;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One histogram panel.
pub struct Panel<'a> {
    pub title: &'a str,
    /// Values in nanoseconds.
    pub values_ns: &'a [u64],
    /// A reference line (label, microseconds), e.g. the compute budget.
    pub reference: Option<(&'a str, f64)>,
}

/// The figure could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct FigureError {
    pub path: PathBuf,
    /// plotters' own message (its error types are generic over the backend).
    pub message: String,
}

const BLUE: RGBColor = RGBColor(31, 119, 180);
const ORANGE: RGBColor = RGBColor(255, 127, 14);
const RED: RGBColor = RGBColor(214, 39, 40);
const GREEN: RGBColor = RGBColor(44, 160, 44);

/// Histogram bins inside the axis (one more, drawn apart, holds what lies beyond it).
pub const BINS: usize = 100;

/// Writes a 2x2 figure of histogram panels to `path` (PNG).
pub fn latency_figure(path: &Path, title: &str, panels: &[Panel]) -> Result<(), FigureError> {
    let fail = |message: String| FigureError {
        path: path.to_path_buf(),
        message,
    };
    register_font().map_err(fail)?;
    let root = BitMapBackend::new(path, (1400, 980)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let root = root
        .titled(title, ("sans-serif", 26))
        .map_err(|e| fail(e.to_string()))?;
    for (cell, p) in root.split_evenly((2, 2)).iter().zip(panels) {
        draw_panel(cell, p).map_err(|e| fail(e.0))?;
    }
    root.present().map_err(|e| fail(e.to_string()))
}

type Cell<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// plotters' message of a failed drawing call (named with the file by [`latency_figure`]).
struct Drawing(String);

fn err(e: &dyn std::fmt::Display) -> Drawing {
    Drawing(e.to_string())
}

fn draw_panel(area: &Cell, p: &Panel) -> Result<(), Drawing> {
    let Some(s) = percentiles_us(p.values_ns) else {
        area.titled(&format!("{}: no sample", p.title), ("sans-serif", 20))
            .map_err(|e| err(&e))?;
        return Ok(());
    };
    let xmax = x_range(&s, p.reference);
    let counts = histogram(p.values_ns, xmax);
    let cmax = counts.iter().copied().max().unwrap_or(1).max(1) as f64;
    // The bar beyond the axis sits in the last 4 % of the panel's width.
    let (x_end, overflow_x0) = (xmax * 1.04, xmax * 1.01);
    let caption = format!(
        "{}: n = {}, p50 {}, p99 {}, p99.9 {}, max {} us",
        p.title,
        s.count,
        fmt_num(s.p50),
        fmt_num(s.p99),
        fmt_num(s.p999),
        fmt_num(s.max)
    );
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..x_end, (0.5..cmax * 2.0).log_scale())
        .map_err(|e| err(&e))?;
    let x_desc = match p.reference {
        Some((label, r)) if r > xmax => format!(
            "microseconds (red bar: beyond the axis, as the {label}, {} us)",
            fmt_num(r)
        ),
        _ => "microseconds (red bar: beyond the axis)".to_string(),
    };
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("count")
        .y_label_formatter(&|v: &f64| format!("{v:.0}"))
        .x_label_formatter(&|v: &f64| fmt_num(*v))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| err(&e))?;
    let width = xmax / BINS as f64;
    let bars = counts[..BINS].iter().enumerate().filter(|(_, &c)| c > 0);
    chart
        .draw_series(bars.map(|(b, &c)| {
            let x0 = b as f64 * width;
            Rectangle::new([(x0, 0.5), (x0 + width, c as f64)], BLUE.mix(0.75).filled())
        }))
        .map_err(|e| err(&e))?;
    if counts[BINS] > 0 {
        let bar = [(overflow_x0, 0.5), (x_end, counts[BINS] as f64)];
        chart
            .draw_series([Rectangle::new(bar, RED.filled())])
            .map_err(|e| err(&e))?;
    }
    draw_markers(&mut chart, &s, p.reference, xmax, cmax * 2.0)
}

type Chart<'a> = ChartContext<
    'a,
    BitMapBackend<'a>,
    Cartesian2d<
        plotters::coord::types::RangedCoordf64,
        plotters::coord::combinators::LogCoord<f64>,
    >,
>;

/// Percentile lines and the dashed reference line, with their legend.
fn draw_markers<'a>(
    chart: &mut Chart<'a>,
    s: &Percentiles,
    reference: Option<(&str, f64)>,
    xmax: f64,
    ytop: f64,
) -> Result<(), Drawing> {
    for (name, v, color) in [
        ("p50", s.p50, GREEN),
        ("p99", s.p99, ORANGE),
        ("p99.9", s.p999, RED),
    ] {
        let style = color.stroke_width(2);
        let x = v.min(xmax);
        chart
            .draw_series(LineSeries::new([(x, 0.5), (x, ytop)], style))
            .map_err(|e| err(&e))?
            .label(format!("{name} {} us", fmt_num(v)))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    if let Some((label, r)) = reference.filter(|&(_, r)| r <= xmax) {
        let style = BLACK.stroke_width(2);
        chart
            .draw_series(DashedLineSeries::new([(r, 0.5), (r, ytop)], 8, 5, style))
            .map_err(|e| err(&e))?
            .label(format!("{label} {} us (dashed)", fmt_num(r)))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| err(&e))
}

/// Rounds `x` up to 1, 2 or 5 times a power of ten.
fn nice_ceil(x: f64) -> f64 {
    if x <= 0.0 || !x.is_finite() {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if m * p >= x {
            return m * p;
        }
    }
    10.0 * p
}

fn fmt_num(v: f64) -> String {
    if v >= 100.0 {
        format!("{v:.0}")
    } else if v >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// The axis runs up to the 99.9th percentile with room (the rest goes to the overflow bar),
/// stretched to show a reference line that is near.
fn x_range(s: &Percentiles, reference: Option<(&str, f64)>) -> f64 {
    let mut xmax = (s.p999 * 1.3).max(s.p50 * 3.0).max(1.0);
    if let Some((_, r)) = reference {
        if r > xmax && r < 4.0 * xmax {
            xmax = r * 1.1;
        }
    }
    nice_ceil(xmax)
}

/// Counts per bin of `xmax / BINS` microseconds; the last of the `BINS + 1` holds everything
/// at or beyond `xmax`.
pub fn histogram(values_ns: &[u64], xmax: f64) -> Vec<u64> {
    let mut counts = vec![0u64; BINS + 1];
    for &v in values_ns {
        let b = (v as f64 * 1e-3 / xmax * BINS as f64).floor();
        counts[if b >= BINS as f64 { BINS } else { b as usize }] += 1;
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every sample lands in exactly one bin: the one its value names, or the overflow bin.
    #[test]
    fn histogram_bins_each_sample_once() {
        let xmax = 100.0; // us: bins of 1 us
        let values_ns = [0, 999, 1_000, 50_500, 99_999, 100_000, 7_000_000];
        let c = histogram(&values_ns, xmax);
        assert_eq!(c.iter().sum::<u64>(), values_ns.len() as u64);
        assert_eq!((c[0], c[1], c[50], c[99], c[BINS]), (2, 1, 1, 1, 2));
        assert_eq!(nice_ceil(130.0), 200.0);
        assert_eq!(nice_ceil(0.03), 0.05);
    }

    /// The figure is written as a PNG of the stated size, with an empty panel among them.
    #[test]
    fn latency_figure_writes_a_png() {
        let dir = crate::records::tests::scratch("figure");
        let path = dir.join("latency.png");
        let compute: Vec<u64> = (0..5000).map(|k| 2_000 + (k * 37 % 9_000)).collect();
        let lateness = [0, 10_000, 3_000_000];
        latency_figure(
            &path,
            "sms-hil test",
            &[
                Panel {
                    title: "controller compute time",
                    values_ns: &compute,
                    reference: Some(("budget", 12.0)),
                },
                Panel {
                    title: "round trip",
                    values_ns: &[],
                    reference: None,
                },
                Panel {
                    title: "plant wake-up lateness",
                    values_ns: &lateness,
                    reference: None,
                },
            ],
        )
        .unwrap();
        let png = std::fs::read(&path).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR: width and height, big-endian, at bytes 16..24.
        let dim = |i: usize| u32::from_be_bytes(png[i..i + 4].try_into().unwrap());
        assert_eq!((dim(16), dim(20)), (1400, 980));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
