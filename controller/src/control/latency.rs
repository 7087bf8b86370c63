//! The gain task's latency, estimated online (issue 25, item 2): the time from a snapshot to
//! the first command that applies its gain, observed for each gain (by the command task, which
//! sees the first use, and handed back to the gain task), as a running high percentile of the
//! last few observations, bounded above ([`LatencyOptions`]).
//!
//! Why a high percentile and not the mean: the solve time of a warm CARE varies (a refresh or a
//! cold restart costs several warm solves), and a gain solved for a little later than it is
//! used is extrapolated back by the command as well as forward; but a gain used long after the
//! time it was solved for is the stale gain this corrects. Fixed-size (at most
//! [`MAX_LATENCY_WINDOW`] observations, a selection over them per estimate by counting), no
//! allocation.

use crate::control::compensation::{LatencyOptions, MAX_LATENCY_WINDOW};
use crate::control::health::GainAge;

/// The last observations and the estimate's options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatencyEstimate {
    options: LatencyOptions,
    /// A ring of the last `options.window` observations; `ring[..len]` valid, `next` the slot
    /// the next one goes to.
    ring: [GainAge; MAX_LATENCY_WINDOW],
    len: usize,
    next: usize,
    /// The number of the last hand-over report taken ([`Self::observe_report`]).
    last_report: u64,
}

impl LatencyEstimate {
    /// No observation yet, the default options.
    pub const EMPTY: Self = LatencyEstimate {
        options: LatencyOptions::DEFAULT,
        ring: [GainAge::ZERO; MAX_LATENCY_WINDOW],
        len: 0,
        next: 0,
        last_report: 0,
    };

    /// An empty estimate with `options` (checked by [`crate::control::compensation::Compensation::check`]; a
    /// window above the buffer is cut to it).
    pub fn new(options: LatencyOptions) -> Self {
        LatencyEstimate {
            options: LatencyOptions {
                window: options.window.clamp(1, MAX_LATENCY_WINDOW),
                ..options
            },
            ..Self::EMPTY
        }
    }

    /// Forget every observation (a new run).
    pub fn clear(&mut self) {
        *self = Self::new(self.options);
    }

    /// Observations held (at most the window).
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Take one observed latency. A non-finite or negative one (a clock that went back, a
    /// state with a bad time) is ignored; one above `max_s` counts as `max_s`.
    pub fn observe(&mut self, age: GainAge) {
        if !(age.seconds.is_finite() && age.seconds >= 0.0) {
            return;
        }
        let age = if age.seconds > self.options.max_s {
            GainAge {
                seconds: self.options.max_s,
                ..age
            }
        } else {
            age
        };
        self.ring[self.next] = age;
        self.next = (self.next + 1) % self.options.window;
        self.len = (self.len + 1).min(self.options.window);
    }

    /// Take the hand-over's report `number` (1, 2, ...) if it is not the one taken last: the
    /// gain task reads the newest report before each solve and may see the same twice.
    pub fn observe_report(&mut self, number: u64, age: GainAge) {
        if number != self.last_report {
            self.last_report = number;
            self.observe(age);
        }
    }

    /// The expected latency: the `percentile` of the observations (the smallest observation
    /// with at least that fraction of them at or below it), by seconds; `initial_s` (and no
    /// ticks) before the first.
    pub fn expected(&self) -> GainAge {
        if self.len == 0 {
            return GainAge {
                ticks: 0,
                seconds: self.options.initial_s,
            };
        }
        // Rank ceil(p n), 1-based: p = 1 is the largest, p -> 0 the smallest.
        let rank =
            (ceil_rank(self.options.percentile * self.len as f64) as usize).clamp(1, self.len);
        // The rank-th smallest: the smallest observation with at least `rank` of them at or
        // below it. By counting, not sorting a copy: at most 32 x 32 comparisons and no buffer
        // on the stack (this runs under the gain solve's frames).
        let held = &self.ring[..self.len];
        let mut chosen = held[0];
        let mut found = false;
        for c in held {
            let at_or_below = held.iter().filter(|o| o.seconds <= c.seconds).count();
            if at_or_below >= rank && (!found || c.seconds < chosen.seconds) {
                chosen = *c;
                found = true;
            }
        }
        chosen
    }
}

/// ceil of the non-negative, small argument of a rank (`core` has no `f64::ceil`).
fn ceil_rank(v: f64) -> f64 {
    let t = v as u64 as f64;
    if t < v {
        t + 1.0
    } else {
        t
    }
}
