//! Our warm step timed in blocks on request, for a driver that interleaves it with a peer in one
//! run (issue 25, item 5: `bench/peers/interleaved.py`, A B A B): the same step as
//! `stage_times`' `controller/step_warm` (bench::state() and its state 1 ms later, alternating,
//! t = Tf / 2, no extrapolation of the CARE warm start).
//!
//!     step_blocks [--core K]     then on stdin: one line "MS" per block, "quit" to end
//!
//! For each line it steps for about MS milliseconds in batches of `BATCH` steps and answers
//! one line: `median_us p10_us p90_us steps` of the per-step time of its batches. The
//! process stays up between blocks, so a block's figure holds no start-up.

use bench::rig;
use controller::State;
use plant_sim::stats::percentile;
use std::hint::black_box;
use std::io::{BufRead, Write};
use std::time::{Duration, Instant};

/// Steps per timed batch (a warm step is ~0.3-2 ms here: a batch of 4 is a few ms).
const BATCH: usize = 4;

fn main() {
    let pinned = rig::pin_to_core(rig::arg("--core").and_then(|v| v.parse().ok()));
    let scen = rig::scenario();
    let (q, qd, qdd) = bench::state();
    let dt = 1.0 / scen.control_rate_hz;
    let x = State::new(q, qd);
    let x2 = State::new(q + qd * dt + qdd * (0.5 * dt * dt), qd + qdd * dt);
    let t = 0.5 * scen.tf;
    let mut ctrl = rig::controller(&scen);
    let mut care = ctrl.config().care;
    care.extrapolation_order = 0;
    ctrl.set_care_options(care);
    ctrl.step(t, &x);
    let mut flip = false;
    let mut step = move || {
        flip = !flip;
        let h = if flip {
            ctrl.step(t + dt, black_box(&x2))
        } else {
            ctrl.step(t, black_box(&x))
        };
        assert!(h.ok(), "{h:?}");
    };
    eprintln!("step_blocks: pinned {pinned:?}");
    let stdin = std::io::stdin();
    let mut out = std::io::stdout().lock();
    for line in stdin.lock().lines() {
        let line = line.expect("stdin");
        let line = line.trim();
        if line == "quit" {
            break;
        }
        let ms: f64 = line.parse().expect("a block length in ms, or quit");
        let budget = Duration::from_secs_f64(ms / 1e3);
        let mut per_step = Vec::new();
        let start = Instant::now();
        while per_step.len() < 5 || start.elapsed() < budget {
            let s = Instant::now();
            for _ in 0..BATCH {
                step();
            }
            per_step.push(s.elapsed().as_secs_f64() * 1e6 / BATCH as f64);
        }
        per_step.sort_by(f64::total_cmp);
        let p = |f: f64| percentile(&per_step, f).unwrap_or(f64::NAN);
        writeln!(
            out,
            "{} {} {} {}",
            p(50.0),
            p(10.0),
            p(90.0),
            per_step.len() * BATCH
        )
        .unwrap();
        out.flush().unwrap();
    }
}
