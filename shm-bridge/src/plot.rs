//! The latency histogram figure (PNG, plotters' bitmap backend).
//!
//! plotters draws text through a font backend (system fonts or a font file); the bridge needs
//! neither: labels are drawn with a built-in 5x7 pixel font, so the figure renders the same on
//! any machine with no font installed.

use crate::report::percentiles_us;
use plant_sim::stats::Percentiles;
use plotters::prelude::*;
use std::path::Path;

/// Column-major 5x7 glyphs, bit 0 = top row.
fn glyph(c: char) -> [u8; 5] {
    match c.to_ascii_uppercase() {
        '0' => [0x3E, 0x51, 0x49, 0x45, 0x3E],
        '1' => [0x00, 0x42, 0x7F, 0x40, 0x00],
        '2' => [0x42, 0x61, 0x51, 0x49, 0x46],
        '3' => [0x21, 0x41, 0x45, 0x4B, 0x31],
        '4' => [0x18, 0x14, 0x12, 0x7F, 0x10],
        '5' => [0x27, 0x45, 0x45, 0x45, 0x39],
        '6' => [0x3C, 0x4A, 0x49, 0x49, 0x30],
        '7' => [0x01, 0x71, 0x09, 0x05, 0x03],
        '8' => [0x36, 0x49, 0x49, 0x49, 0x36],
        '9' => [0x06, 0x49, 0x49, 0x29, 0x1E],
        'A' => [0x7E, 0x11, 0x11, 0x11, 0x7E],
        'B' => [0x7F, 0x49, 0x49, 0x49, 0x36],
        'C' => [0x3E, 0x41, 0x41, 0x41, 0x22],
        'D' => [0x7F, 0x41, 0x41, 0x22, 0x1C],
        'E' => [0x7F, 0x49, 0x49, 0x49, 0x41],
        'F' => [0x7F, 0x09, 0x09, 0x09, 0x01],
        'G' => [0x3E, 0x41, 0x49, 0x49, 0x7A],
        'H' => [0x7F, 0x08, 0x08, 0x08, 0x7F],
        'I' => [0x00, 0x41, 0x7F, 0x41, 0x00],
        'J' => [0x20, 0x40, 0x41, 0x3F, 0x01],
        'K' => [0x7F, 0x08, 0x14, 0x22, 0x41],
        'L' => [0x7F, 0x40, 0x40, 0x40, 0x40],
        'M' => [0x7F, 0x02, 0x0C, 0x02, 0x7F],
        'N' => [0x7F, 0x04, 0x08, 0x10, 0x7F],
        'O' => [0x3E, 0x41, 0x41, 0x41, 0x3E],
        'P' => [0x7F, 0x09, 0x09, 0x09, 0x06],
        'Q' => [0x3E, 0x41, 0x51, 0x21, 0x5E],
        'R' => [0x7F, 0x09, 0x19, 0x29, 0x46],
        'S' => [0x46, 0x49, 0x49, 0x49, 0x31],
        'T' => [0x01, 0x01, 0x7F, 0x01, 0x01],
        'U' => [0x3F, 0x40, 0x40, 0x40, 0x3F],
        'V' => [0x1F, 0x20, 0x40, 0x20, 0x1F],
        'W' => [0x3F, 0x40, 0x38, 0x40, 0x3F],
        'X' => [0x63, 0x14, 0x08, 0x14, 0x63],
        'Y' => [0x07, 0x08, 0x70, 0x08, 0x07],
        'Z' => [0x61, 0x51, 0x49, 0x45, 0x43],
        '.' => [0x00, 0x60, 0x60, 0x00, 0x00],
        ',' => [0x00, 0x50, 0x30, 0x00, 0x00],
        ':' => [0x00, 0x36, 0x36, 0x00, 0x00],
        '=' => [0x14, 0x14, 0x14, 0x14, 0x14],
        '-' => [0x08, 0x08, 0x08, 0x08, 0x08],
        '+' => [0x08, 0x08, 0x3E, 0x08, 0x08],
        '/' => [0x20, 0x10, 0x08, 0x04, 0x02],
        '%' => [0x23, 0x13, 0x08, 0x64, 0x62],
        '<' => [0x08, 0x14, 0x22, 0x41, 0x00],
        '>' => [0x00, 0x41, 0x22, 0x14, 0x08],
        '(' => [0x00, 0x1C, 0x22, 0x41, 0x00],
        ')' => [0x00, 0x41, 0x22, 0x1C, 0x00],
        '|' => [0x00, 0x00, 0x7F, 0x00, 0x00],
        _ => [0; 5],
    }
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// Draws `text` with its top-left corner at (x, y), `scale` pixels per font pixel.
fn text(area: &Area, x: i32, y: i32, s: &str, scale: i32, color: &RGBColor) {
    for (n, c) in s.chars().enumerate() {
        let g = glyph(c);
        let gx = x + n as i32 * 6 * scale;
        for (col, bits) in g.iter().enumerate() {
            for row in 0..7 {
                if bits >> row & 1 == 1 {
                    let px = gx + col as i32 * scale;
                    let py = y + row * scale;
                    let _ = area.draw(&Rectangle::new(
                        [(px, py), (px + scale, py + scale)],
                        color.filled(),
                    ));
                }
            }
        }
    }
}

fn text_width(s: &str, scale: i32) -> i32 {
    s.chars().count() as i32 * 6 * scale
}

/// Round `x` up to 1, 2 or 5 times a power of ten.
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

/// One histogram panel.
pub struct Panel<'a> {
    /// Title (upper case reads best in the pixel font).
    pub title: &'a str,
    /// Values in nanoseconds.
    pub values_ns: &'a [u64],
    /// A reference line (label, microseconds), e.g. the compute budget.
    pub reference: Option<(&'a str, f64)>,
}

const BLUE: RGBColor = RGBColor(31, 119, 180);
const ORANGE: RGBColor = RGBColor(255, 127, 14);
const RED: RGBColor = RGBColor(214, 39, 40);
const GREY: RGBColor = RGBColor(150, 150, 150);
const LIGHT: RGBColor = RGBColor(225, 225, 225);
const GREEN: RGBColor = RGBColor(44, 160, 44);

/// Histogram bins inside the axis (one more, drawn apart, holds what lies beyond it).
const BINS: usize = 100;
/// Width of the overflow bar.
const OVERFLOW_W: i32 = 12;

/// Where a panel's plot sits and how values and counts map to pixels.
struct Frame {
    left: i32,
    top: i32,
    pw: i32,
    ph: i32,
    /// Width of the bars' area (the overflow bar is right of it).
    plot_w: i32,
    /// Value at the right end of the axis (microseconds).
    xmax: f64,
    /// Decades of the logarithmic count axis.
    decades: f64,
}

impl Frame {
    fn x_of(&self, v: f64) -> i32 {
        self.left + 1 + (v / self.xmax * self.plot_w as f64) as i32
    }

    fn y_of(&self, c: f64) -> i32 {
        let f = if c <= 0.0 {
            0.0
        } else {
            (c.log10() + 1.0) / (self.decades + 1.0)
        };
        self.top + self.ph - (f * self.ph as f64).round() as i32
    }
}

fn draw_panel(area: &Area, p: &Panel) {
    let (w, h) = area.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);
    let s = percentiles_us(p.values_ns);
    let (left, right, top, bottom) = (70, 20, 58, 62);
    let (pw, ph) = (w - left - right, h - top - bottom);
    text(area, left, 10, p.title, 2, &BLACK);
    let header = match &s {
        Some(s) => format!(
            "N={}  P50={}  P99={}  P99.9={}  MAX={} US",
            s.count,
            fmt_num(s.p50),
            fmt_num(s.p99),
            fmt_num(s.p999),
            fmt_num(s.max)
        ),
        None => "N=0".to_string(),
    };
    text(area, left, 32, &header, 1, &BLACK);
    let _ = area.draw(&Rectangle::new(
        [(left, top), (left + pw, top + ph)],
        BLACK.stroke_width(1),
    ));
    let Some(s) = s else {
        text(area, left + 20, top + ph / 2, "NO DATA", 2, &GREY);
        return;
    };
    let xmax = x_range(&s, p.reference);
    let counts = histogram(p.values_ns, xmax);
    let cmax = *counts.iter().max().unwrap_or(&1) as f64;
    let f = Frame {
        left,
        top,
        pw,
        ph,
        plot_w: pw - OVERFLOW_W - 4,
        xmax,
        decades: (cmax.max(1.0).log10().ceil()).max(1.0),
    };
    draw_count_axis(area, &f);
    draw_bars(area, &f, &counts);
    draw_value_axis(area, &f);
    draw_markers(area, &f, &s, p.reference);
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

/// Counts per bin of `xmax / BINS` microseconds; the last bin holds everything beyond.
fn histogram(values_ns: &[u64], xmax: f64) -> Vec<u64> {
    let mut counts = vec![0u64; BINS + 1];
    for &v in values_ns {
        let us = v as f64 * 1e-3;
        let b = ((us / xmax) * BINS as f64).floor();
        let b = if b >= BINS as f64 {
            BINS
        } else {
            b.max(0.0) as usize
        };
        counts[b] += 1;
    }
    counts
}

/// Grid and count labels: 1, 10, 100, ...
fn draw_count_axis(area: &Area, f: &Frame) {
    for d in 0..=(f.decades as i32) {
        let c = 10f64.powi(d);
        let y = f.y_of(c);
        let _ = area.draw(&PathElement::new(
            vec![(f.left + 1, y), (f.left + f.pw - 1, y)],
            LIGHT,
        ));
        let lbl = format!("{}", c as u64);
        text(
            area,
            f.left - 6 - text_width(&lbl, 1),
            y - 3,
            &lbl,
            1,
            &BLACK,
        );
    }
    text(area, 6, f.top + f.ph / 2 - 20, "COUNT", 1, &GREY);
    text(area, 6, f.top + f.ph / 2 - 8, "(LOG)", 1, &GREY);
}

fn draw_bars(area: &Area, f: &Frame, counts: &[u64]) {
    let (left, top, ph, plot_w) = (f.left, f.top, f.ph, f.plot_w);
    for (b, &c) in counts.iter().enumerate().take(BINS) {
        if c == 0 {
            continue;
        }
        let x0 = left + 1 + (b as f64 * plot_w as f64 / BINS as f64) as i32;
        let x1 = left + 1 + ((b + 1) as f64 * plot_w as f64 / BINS as f64) as i32 - 1;
        let _ = area.draw(&Rectangle::new(
            [(x0, f.y_of(c as f64)), (x1.max(x0), top + ph - 1)],
            BLUE.mix(0.75).filled(),
        ));
    }
    if counts[BINS] > 0 {
        let x0 = left + f.pw - OVERFLOW_W - 1;
        let _ = area.draw(&Rectangle::new(
            [
                (x0, f.y_of(counts[BINS] as f64)),
                (left + f.pw - 2, top + ph - 1),
            ],
            RED.filled(),
        ));
    }
}

fn draw_value_axis(area: &Area, f: &Frame) {
    let (left, top, pw, ph) = (f.left, f.top, f.pw, f.ph);
    for i in 0..=5 {
        let v = f.xmax * i as f64 / 5.0;
        let x = f.x_of(v);
        let _ = area.draw(&PathElement::new(
            vec![(x, top + ph), (x, top + ph + 4)],
            BLACK,
        ));
        let lbl = fmt_num(v);
        text(
            area,
            x - text_width(&lbl, 1) / 2,
            top + ph + 8,
            &lbl,
            1,
            &BLACK,
        );
    }
    text(
        area,
        left + pw - OVERFLOW_W - 6,
        top + ph + 20,
        ">",
        1,
        &RED,
    );
    let axis = "MICROSECONDS";
    text(
        area,
        left + pw / 2 - text_width(axis, 1) / 2,
        top + ph + 22,
        axis,
        1,
        &BLACK,
    );
}

/// Percentile lines, the dashed reference line, and their legend.
fn draw_markers(area: &Area, f: &Frame, s: &Percentiles, reference: Option<(&str, f64)>) {
    let (top, ph) = (f.top, f.ph);
    let marker = |v: f64, color: &RGBColor| {
        if v <= f.xmax {
            let x = f.x_of(v);
            let _ = area.draw(&PathElement::new(
                vec![(x, top + 1), (x, top + ph - 1)],
                color.stroke_width(2),
            ));
        }
    };
    marker(s.p50, &GREEN);
    marker(s.p99, &ORANGE);
    marker(s.p999, &RED);
    let mut lx = f.left;
    let ly = top + ph + 38;
    let mut legend = |label: &str, color: &RGBColor| {
        let _ = area.draw(&Rectangle::new(
            [(lx, ly), (lx + 10, ly + 7)],
            color.filled(),
        ));
        text(area, lx + 14, ly, label, 1, &BLACK);
        lx += 14 + text_width(label, 1) + 16;
    };
    legend("P50", &GREEN);
    legend("P99", &ORANGE);
    legend("P99.9", &RED);
    legend("> BEYOND AXIS", &RED);
    if let Some((label, r)) = reference {
        if r <= f.xmax {
            let x = f.x_of(r);
            for yy in (top + 1..top + ph - 1).step_by(8) {
                let _ = area.draw(&PathElement::new(
                    vec![(x, yy), (x, (yy + 4).min(top + ph - 1))],
                    BLACK.stroke_width(2),
                ));
            }
        }
        let l = format!("DASHED: {label} {}", fmt_num(r));
        legend(&l, &BLACK);
    }
}

/// Writes a 2x2 figure of histogram panels to `path` (PNG).
pub fn latency_figure(path: &Path, title: &str, panels: &[Panel]) -> Result<(), String> {
    let root = BitMapBackend::new(path, (1400, 980)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    text(&root, 20, 12, title, 2, &BLACK);
    let body = root.margin(40, 0, 0, 0);
    let cells = body.split_evenly((2, 2));
    for (cell, p) in cells.iter().zip(panels.iter()) {
        draw_panel(cell, p);
    }
    root.present()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(())
}
