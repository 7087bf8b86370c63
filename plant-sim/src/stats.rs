//! Order statistics of measured samples (step times, latencies), the one percentile definition
//! of the host tools: `sms-sim`'s summary, the HIL report and the benchmarks use it.

use serde::{Deserialize, Serialize};

pub mod binomial;

/// Nearest-rank percentile of `sorted` (ascending), `p` in [0, 100]: the smallest sample with at
/// least p % of the samples at or below it. `None` for no samples.
pub fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    // p n / 100 in that order, and a few ulps off before the ceiling: 99.9 % of 1,000 samples is
    // rank 999, not the 1,000 that (0.999 * 1000 = 999.0000000000001).ceil() would give.
    let exact = p * sorted.len() as f64 / 100.0;
    let rank = (exact - exact * 4.0 * f64::EPSILON).ceil() as usize;
    Some(sorted[rank.clamp(1, sorted.len()) - 1])
}

/// The usual summary of a latency sample, in the samples' unit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    pub count: u64,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
    pub mean: f64,
}

impl Percentiles {
    /// The summary of `samples` (any order; non-finite samples are a caller bug and sort last).
    /// `None` for no samples.
    pub fn of(samples: &[f64]) -> Option<Percentiles> {
        let mut sorted = samples.to_vec();
        sorted.sort_by(f64::total_cmp);
        let at = |p| percentile(&sorted, p);
        Some(Percentiles {
            count: sorted.len() as u64,
            p50: at(50.0)?,
            p90: at(90.0)?,
            p99: at(99.0)?,
            p999: at(99.9)?,
            max: at(100.0)?,
            mean: sorted.iter().sum::<f64>() / sorted.len() as f64,
        })
    }
}

/// Mean and sample standard deviation (n - 1 in the denominator; 0 for one sample), summed in
/// the order given. `None` for no samples.
pub fn mean_sd(samples: &[f64]) -> Option<(f64, f64)> {
    if samples.is_empty() {
        return None;
    }
    let n = samples.len() as f64;
    let mean = samples.iter().sum::<f64>() / n;
    let ss = samples.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>();
    let sd = if samples.len() > 1 {
        (ss / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    Some((mean, sd))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_on_one_to_a_hundred() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 50.0), Some(50.0));
        assert_eq!(percentile(&v, 99.0), Some(99.0));
        assert_eq!(percentile(&v, 99.9), Some(100.0));
        assert_eq!(percentile(&v, 0.0), Some(1.0));
        assert_eq!(percentile(&v[..1], 99.0), Some(1.0));
        let thousand: Vec<f64> = (1..=1000).map(f64::from).collect();
        assert_eq!(percentile(&thousand, 99.9), Some(999.0));
        let ten_thousand: Vec<f64> = (1..=10_000).map(f64::from).collect();
        assert_eq!(percentile(&ten_thousand, 99.9), Some(9990.0));
        assert_eq!(percentile(&ten_thousand, 99.99), Some(9999.0));
        assert_eq!(percentile(&[], 50.0), None);
    }

    #[test]
    fn summary_of_an_unsorted_sample() {
        let p = Percentiles::of(&[3.0, 1.0, 2.0, 10.0]).unwrap();
        assert_eq!((p.count, p.p50, p.max, p.mean), (4, 2.0, 10.0, 4.0));
        assert_eq!(Percentiles::of(&[]), None);
    }
}
