//! The timing harness of `stage_times`: warm-up, batches of calls of at least ~50 us, and the
//! per-call statistics over the batches (the one percentile, `plant_sim::stats`).

use plant_sim::stats::percentile;
use std::time::{Duration, Instant};

/// Per-call time statistics of one stage, microseconds.
pub(super) struct Stat {
    pub(super) name: String,
    pub(super) median: f64,
    pub(super) min: f64,
    pub(super) p10: f64,
    pub(super) p90: f64,
    pub(super) batches: usize,
    pub(super) calls_per_batch: usize,
}

impl Stat {
    /// The statistics of `samples` (per-call us of batches of `calls_per_batch` calls), printed
    /// as they are taken. The measuring loops take at least 11 samples.
    fn of(name: &str, mut samples: Vec<f64>, calls_per_batch: usize) -> Stat {
        samples.sort_by(f64::total_cmp);
        let at = |p| percentile(&samples, p).expect("the measuring loops take samples");
        let s = Stat {
            name: name.to_string(),
            median: at(50.0),
            min: at(0.0),
            p10: at(10.0),
            p90: at(90.0),
            batches: samples.len(),
            calls_per_batch,
        };
        eprintln!(
            "{:<44} median {:>10.3} us  min {:>10.3}  p90 {:>10.3}  ({} x {})",
            s.name, s.median, s.min, s.p90, s.batches, s.calls_per_batch
        );
        s
    }
}

pub(super) fn measure(name: &str, budget: Duration, mut f: impl FnMut()) -> Stat {
    // Warm-up and a per-call estimate.
    let warm = budget / 5;
    let start = Instant::now();
    let mut n = 0usize;
    while n < 3 || start.elapsed() < warm {
        f();
        n += 1;
    }
    let per_call = start.elapsed().as_secs_f64() / n as f64;
    let calls = ((50e-6 / per_call).ceil() as usize).max(1);
    let mut samples = Vec::new();
    let start = Instant::now();
    while samples.len() < 11 || (start.elapsed() < budget && samples.len() < 20_000) {
        let t0 = Instant::now();
        for _ in 0..calls {
            f();
        }
        samples.push(t0.elapsed().as_secs_f64() * 1e6 / calls as f64);
    }
    Stat::of(name, samples, calls)
}

/// Per-call times of `f(k)` for k = 1, 2, ... len - 1 in order, pass after pass, until the
/// budget is spent; `f(0)` starts each pass and is not timed. Calls of a stage on this list take
/// tens of microseconds or more, so each is timed on its own.
pub(super) fn measure_sequence(
    name: &str,
    budget: Duration,
    len: usize,
    f: &mut dyn FnMut(usize),
) -> Stat {
    let mut samples = Vec::new();
    let start = Instant::now();
    let mut k = len;
    while samples.len() < 2 * len || start.elapsed() < budget {
        if k >= len {
            f(0);
            k = 1;
        }
        let t0 = Instant::now();
        f(k);
        samples.push(t0.elapsed().as_secs_f64() * 1e6);
        k += 1;
        if samples.len() >= 200_000 {
            break;
        }
    }
    Stat::of(name, samples, 1)
}
