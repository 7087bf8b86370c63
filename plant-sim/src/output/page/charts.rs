//! The charts of a page (drawn by uPlot in the page): time histories decimated for display, step
//! charts of categories (the controller's modes), histograms. Decimation keeps what a reader
//! looks for: a series is sampled at the start of each bucket of rows, or takes the bucket's
//! maximum (gain age, compute time: the worst tick shows) or minimum (margins).

use serde::Serialize;

/// How a chart draws its series.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ChartStyle {
    Line,
    /// Held values (piecewise constant), e.g. a mode index.
    Step,
    /// Bars at the x values (histogram bin centres).
    Bars,
}

/// One chart: shared x values, one or more series.
#[derive(Clone, Debug, Serialize)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x: Vec<f64>,
    pub series: Vec<Series>,
    pub style: ChartStyle,
    pub log_y: bool,
    /// Names of the integer y values 0, 1, ... (a categorical step chart), else empty.
    pub categories: Vec<String>,
    /// Whether x is the run's time (the page draws its time cursor and seeks on click).
    pub time_axis: bool,
}

/// One series of a chart; `None` is a gap (no value at that x).
#[derive(Clone, Debug, Serialize)]
pub struct Series {
    pub label: String,
    pub values: Vec<Option<f64>>,
    /// Which run it belongs to (0: the page's run, 1: the run overlaid): the page dashes 1.
    pub run: usize,
    /// CSS colour, or `None` for the page's palette by position.
    pub color: Option<String>,
}

impl Chart {
    /// A time chart with x = `t` (s).
    pub fn time(title: &str, y_label: &str, t: Vec<f64>) -> Self {
        Chart {
            title: title.to_string(),
            x_label: "t (s)".into(),
            y_label: y_label.to_string(),
            x: t,
            series: Vec::new(),
            style: ChartStyle::Line,
            log_y: false,
            categories: Vec::new(),
            time_axis: true,
        }
    }

    pub fn with_series(mut self, label: &str, values: Vec<Option<f64>>, run: usize) -> Self {
        self.series.push(Series {
            label: label.to_string(),
            values,
            run,
            color: None,
        });
        self
    }

    /// This chart with the series of `other` (another run's chart of the same quantity) on the
    /// union of both x grids (gaps where a run has no sample), marked as run 1.
    pub fn overlay(self, other: Chart) -> Chart {
        let mut x: Vec<f64> = self.x.iter().chain(&other.x).copied().collect();
        x.sort_by(f64::total_cmp);
        x.dedup();
        let spread = |from: &[f64], v: &[Option<f64>]| -> Vec<Option<f64>> {
            let mut out = vec![None; x.len()];
            for (xi, vi) in from.iter().zip(v) {
                if let Ok(k) = x.binary_search_by(|p| p.total_cmp(xi)) {
                    out[k] = *vi;
                }
            }
            out
        };
        let mut series: Vec<Series> = self
            .series
            .iter()
            .map(|s| Series {
                values: spread(&self.x, &s.values),
                ..s.clone()
            })
            .collect();
        series.extend(other.series.iter().map(|s| Series {
            values: spread(&other.x, &s.values),
            run: 1,
            ..s.clone()
        }));
        Chart { x, series, ..self }
    }
}

/// A value for display: 6 significant digits (about 10 characters in JSON), `None` when not
/// finite.
pub fn shown(v: f64) -> Option<f64> {
    if !v.is_finite() {
        return None;
    }
    format!("{v:.5e}").parse().ok()
}

/// How a bucket of rows becomes one displayed value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reduce {
    /// The value at the bucket's first row (smooth signals: positions, forces).
    First,
    /// The largest value in the bucket (the worst tick of an age or a compute time).
    Max,
    /// The smallest value in the bucket (the worst step of a margin).
    Min,
}

/// Buckets of `stride` consecutive rows over `n` rows; the display x of each is its first row.
#[derive(Clone, Copy, Debug)]
pub struct Buckets {
    pub n: usize,
    pub stride: usize,
}

impl Buckets {
    /// Buckets giving at most `points` values for `n` rows.
    pub fn at_most(n: usize, points: usize) -> Self {
        Buckets {
            n,
            stride: n.div_ceil(points.max(1)).max(1),
        }
    }

    /// The first row of each bucket.
    pub fn rows(&self) -> Vec<usize> {
        (0..self.n).step_by(self.stride).collect()
    }

    /// `value(row)` reduced over each bucket (values that are `None` or not finite are left
    /// out; an empty bucket is a gap).
    pub fn reduce(&self, how: Reduce, value: impl Fn(usize) -> Option<f64>) -> Vec<Option<f64>> {
        self.rows()
            .into_iter()
            .map(|start| {
                let end = (start + self.stride).min(self.n);
                let finite = |r: usize| value(r).filter(|v| v.is_finite());
                let v = match how {
                    Reduce::First => finite(start),
                    Reduce::Max => (start..end).filter_map(finite).reduce(f64::max),
                    Reduce::Min => (start..end).filter_map(finite).reduce(f64::min),
                };
                v.and_then(shown)
            })
            .collect()
    }
}

/// A histogram of `values` in `bins` equal bins over [lo, hi] (the values' range, or
/// [`lo`, `hi`] when given): (bin centres, counts). Values outside a given range go to the end
/// bins, so every value is counted.
pub fn histogram(values: &[f64], bins: usize, range: Option<(f64, f64)>) -> (Vec<f64>, Vec<u64>) {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let (lo, hi) = range.unwrap_or_else(|| {
        finite
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            })
    });
    if finite.is_empty() || bins == 0 || hi < lo || hi.is_nan() || lo.is_nan() {
        return (Vec::new(), Vec::new());
    }
    let width = if hi > lo {
        (hi - lo) / bins as f64
    } else {
        1.0
    };
    let mut counts = vec![0u64; bins];
    for v in finite {
        let k = ((v - lo) / width).floor().clamp(0.0, (bins - 1) as f64) as usize;
        counts[k] += 1;
    }
    let centres = (0..bins).map(|k| lo + (k as f64 + 0.5) * width).collect();
    (centres, counts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_keep_the_worst_tick() {
        let v = [1.0, 5.0, 2.0, 0.5, 3.0, 4.0, 9.0];
        let b = Buckets { n: 7, stride: 3 };
        assert_eq!(b.rows(), vec![0, 3, 6]);
        let get = |r: usize| Some(v[r]);
        assert_eq!(
            b.reduce(Reduce::Max, get),
            vec![Some(5.0), Some(4.0), Some(9.0)]
        );
        assert_eq!(
            b.reduce(Reduce::Min, get),
            vec![Some(1.0), Some(0.5), Some(9.0)]
        );
        assert_eq!(
            b.reduce(Reduce::First, get),
            vec![Some(1.0), Some(0.5), Some(9.0)]
        );
        assert_eq!(Buckets::at_most(10001, 1000).stride, 11);
        assert_eq!(Buckets::at_most(10001, 1000).rows().len(), 910);
    }

    #[test]
    fn histogram_counts_every_value() {
        let v = [0.0, 0.1, 0.2, 0.9, 1.0, 5.0, f64::NAN];
        let (c, n) = histogram(&v, 2, Some((0.0, 1.0)));
        assert_eq!(c, vec![0.25, 0.75]);
        assert_eq!(n, vec![3, 3]);
        let (_, n) = histogram(&v, 4, None);
        assert_eq!(n.iter().sum::<u64>(), 6);
    }

    #[test]
    fn overlay_aligns_two_grids() {
        let a = Chart::time("q", "m", vec![0.0, 1.0, 2.0]).with_series(
            "a",
            vec![Some(1.0), Some(2.0), Some(3.0)],
            0,
        );
        let b = Chart::time("q", "m", vec![0.0, 1.5]).with_series("b", vec![Some(7.0), None], 0);
        let c = a.overlay(b);
        assert_eq!(c.x, vec![0.0, 1.0, 1.5, 2.0]);
        assert_eq!(
            c.series[0].values,
            vec![Some(1.0), Some(2.0), None, Some(3.0)]
        );
        assert_eq!(c.series[1].values, vec![Some(7.0), None, None, None]);
        assert_eq!(c.series[1].run, 1);
    }
}
