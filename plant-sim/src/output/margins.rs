//! `summary.json`'s `margins`: the paper's section 4.1 check over a run (issue 15 item 4). The
//! simulation's PBH test of the SDC pair at every step (`crate::pbh`): its smallest relative
//! margin with the time, step and eigenvalue where it occurred, and whether the numerical rank
//! ever changed; beside it the smallest of the controller's own margins (its health:
//! `controller::control::health::Margins`).

use crate::pbh::{PbhMargins, PbhTest, RANK_TOLERANCE};
use crate::run::Sample;
use serde::{Deserialize, Serialize};

/// What the margins mean, as written in `summary.json`.
pub const METHOD: &str = "PBH test at every step on the controller's SDC pair: min over the eigenvalues lambda of A of sigma_min([A - lambda I, B]) / ||[A, B]||_2 (controllability) and of sigma_min([A - lambda I; Q^1/2]) / ||[A; Q^1/2]||_2 (observability); docs/reference.md";

/// The check over the run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MarginsSummary {
    /// [`METHOD`].
    pub method: String,
    /// [`RANK_TOLERANCE`].
    pub rank_tolerance: String,
    /// Steps tested, steps whose test failed, and the first failure with its time.
    pub steps_checked: usize,
    pub failed_steps: usize,
    pub first_failure: Option<String>,
    /// Largest eigenvalue-cluster radius used: each `sigma_min` is exact to within it (absolute).
    pub max_cluster_radius: f64,
    /// `None` when no step's test succeeded.
    pub controllability: Option<PbhSummary>,
    pub observability: Option<PbhSummary>,
    /// Smallest of the controller's margins over the steps that reported them (`None`: none
    /// did, e.g. the LQR law).
    pub controller_controllability: Option<SmallestAt>,
    pub controller_observability: Option<SmallestAt>,
}

/// One PBH test over the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PbhSummary {
    /// Smallest relative margin, its step and time.
    pub min_margin: f64,
    pub step: usize,
    pub t: f64,
    /// There: `sigma_min`, the normalisation `||[A, B]||_2` (or `||[A; C]||_2`) and the
    /// eigenvalue (real, imaginary part) where it occurred.
    pub sigma_min: f64,
    pub norm: f64,
    pub lambda: [f64; 2],
    /// The number of states (full rank).
    pub states: usize,
    /// Numerical rank at the first step tested, its least and largest over the run.
    pub first_rank: usize,
    pub min_rank: usize,
    pub max_rank: usize,
    /// Whether the rank ever differed from the first step's.
    pub rank_changed: bool,
    /// Steps where the rank was below the number of states.
    pub rank_deficient_steps: usize,
}

/// The smallest value of a series, with its step and time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SmallestAt {
    pub value: f64,
    pub step: usize,
    pub t: f64,
}

impl PbhSummary {
    fn first(p: &PbhTest, step: usize, t: f64) -> Self {
        PbhSummary {
            min_margin: p.margin(),
            step,
            t,
            sigma_min: p.sigma_min,
            norm: p.norm,
            lambda: [p.lambda.re, p.lambda.im],
            states: p.states,
            first_rank: p.rank,
            min_rank: p.rank,
            max_rank: p.rank,
            rank_changed: false,
            rank_deficient_steps: usize::from(!p.full_rank()),
        }
    }

    fn note(&mut self, p: &PbhTest, step: usize, t: f64) {
        if p.margin() < self.min_margin {
            (self.min_margin, self.step, self.t) = (p.margin(), step, t);
            (self.sigma_min, self.norm) = (p.sigma_min, p.norm);
            self.lambda = [p.lambda.re, p.lambda.im];
        }
        self.min_rank = self.min_rank.min(p.rank);
        self.max_rank = self.max_rank.max(p.rank);
        self.rank_changed |= p.rank != self.first_rank;
        self.rank_deficient_steps += usize::from(!p.full_rank());
    }
}

fn note_test(slot: &mut Option<PbhSummary>, p: &PbhTest, step: usize, t: f64) {
    match slot {
        Some(s) => s.note(p, step, t),
        None => *slot = Some(PbhSummary::first(p, step, t)),
    }
}

fn note_smallest(slot: &mut Option<SmallestAt>, value: f64, step: usize, t: f64) {
    if slot.as_ref().is_none_or(|s| value < s.value) {
        *slot = Some(SmallestAt { value, step, t });
    }
}

/// The check over `samples`; `None` when no sample was tested (the open-loop test).
pub fn margins_summary<const N: usize>(samples: &[Sample<N>]) -> Option<MarginsSummary> {
    let mut m = MarginsSummary {
        method: METHOD.to_string(),
        rank_tolerance: RANK_TOLERANCE.to_string(),
        ..Default::default()
    };
    for (step, x) in samples.iter().enumerate() {
        if let Some(c) = x.health.as_ref().and_then(|h| h.margins) {
            note_smallest(
                &mut m.controller_controllability,
                c.controllability,
                step,
                x.t,
            );
            note_smallest(&mut m.controller_observability, c.observability, step, x.t);
        }
        let Some(result) = &x.pbh else { continue };
        m.steps_checked += 1;
        match result {
            Ok(PbhMargins {
                controllability,
                observability,
                cluster_radius,
            }) => {
                note_test(&mut m.controllability, controllability, step, x.t);
                note_test(&mut m.observability, observability, step, x.t);
                m.max_cluster_radius = m.max_cluster_radius.max(*cluster_radius);
            }
            Err(e) => {
                m.failed_steps += 1;
                if m.first_failure.is_none() {
                    m.first_failure = Some(format!("t = {:.3} s: {e}", x.t));
                }
            }
        }
    }
    (m.steps_checked > 0).then_some(m)
}

/// One line for the terminal and `report.md`.
pub fn margins_line(m: &MarginsSummary) -> String {
    let test = |name: &str, p: &Option<PbhSummary>| match p {
        Some(p) => format!(
            "{name} min {:.3e} at t = {:.3} s (rank {}..{} of {}{})",
            p.min_margin,
            p.t,
            p.min_rank,
            p.max_rank,
            p.states,
            if p.rank_changed {
                ", CHANGED"
            } else {
                ", unchanged"
            }
        ),
        None => format!("{name} not computed"),
    };
    let mut out = format!(
        "margins (PBH, {} steps): {}; {}",
        m.steps_checked,
        test("controllability", &m.controllability),
        test("observability", &m.observability)
    );
    if let (Some(c), Some(o)) = (&m.controller_controllability, &m.controller_observability) {
        out.push_str(&format!(
            "; controller: Gramian {:.3e} at t = {:.3} s, weight {:.3}",
            c.value, c.t, o.value
        ));
    }
    if m.failed_steps > 0 {
        out.push_str(&format!(
            "; {} steps failed (first: {})",
            m.failed_steps,
            m.first_failure.as_deref().unwrap_or("?")
        ));
    }
    out
}
