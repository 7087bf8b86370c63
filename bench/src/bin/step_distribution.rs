//! Distribution of the whole control step's wall time along the paper's regulation trajectory.
//!
//!     cargo run --release -p bench --bin step_distribution -- \
//!         [--steps 100000] [--out bench/results/step_distribution.json] [--core K] [--realtime]
//!
//! The trajectory is recorded once with `plant_sim::run` (scenarios/paper_regulation.toml,
//! ABA plant + controller, 10 s at 1 kHz = 10,000 states; fewer when `--steps` is smaller).
//! Then a fresh controller steps through the recorded states in order, pass after pass, until
//! `--steps` steps are done. Each pass starts with `reset()` (the state jumps from t = 10 s back
//! to t = 0, so the previous pass's warm start is meaningless): its first step is the cold start,
//! every other step warm-starts from the previous period (1 ms of real drift). Each step is timed
//! with `Instant` on one pinned core where permitted; printed and saved are p50 / p90 / p99 /
//! p99.9 / max, the cold steps (pass starts and fallbacks) and errors. `--realtime` (opt-in)
//! also runs the steps under SCHED_FIFO priority 1, to tell preemption from the step's own tail.

#[path = "common/mod.rs"]
mod common;

use controller::linalg::CarePath;
use serde_json::json;
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let steps: usize = common::arg("--steps")
        .map(|v| v.parse().expect("--steps N"))
        .unwrap_or(100_000);
    assert!(steps > 0, "--steps must be positive");
    let out = common::arg("--out")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| common::root().join("bench/results/step_distribution.json"));
    let machine = common::machine();

    let t0 = Instant::now();
    let (traj, in_loop_us) = common::record_trajectory(steps);
    eprintln!(
        "recorded {} states in {:.1} s",
        traj.len(),
        t0.elapsed().as_secs_f64()
    );

    let pinned = common::pin_to_core(common::arg("--core").and_then(|v| v.parse().ok()));
    match &pinned {
        Ok(c) => eprintln!("pinned to CPU {c}"),
        Err(e) => eprintln!("not pinned: {e}"),
    }
    // Opt-in only (`--realtime`): not used by bench/peers/run.sh on a shared machine.
    let realtime = if common::flag("--realtime") {
        Some(common::realtime_fifo())
    } else {
        None
    };
    match &realtime {
        Some(Ok(())) => eprintln!("SCHED_FIFO priority 1"),
        Some(Err(e)) => eprintln!("not real-time: {e}"),
        None => {}
    }
    let load_before = common::loadavg();
    let scen = common::scenario();
    let mut ctrl = common::controller(&scen);
    let mut times = Vec::with_capacity(steps);
    let (mut cold_pass_start, mut cold_other, mut fallbacks, mut errors, mut passes) =
        (0usize, 0, 0, 0, 0);
    let mut first_error = None;
    let mut cold_us = Vec::new();
    let mut is_cold = Vec::with_capacity(steps);
    let mut max_residual = 0.0f64;
    let mut classes = std::collections::BTreeMap::<String, Vec<f64>>::new();
    let started = Instant::now();
    for i in 0..steps {
        let k = i % traj.len();
        if k == 0 {
            ctrl.reset();
            passes += 1;
        }
        let p = &traj[k];
        let s = Instant::now();
        let h = ctrl.step(black_box(p.t), black_box(&p.x));
        let us = s.elapsed().as_secs_f64() * 1e6;
        black_box(&ctrl.u);
        times.push(us);
        is_cold.push(h.care.is_some_and(|c| c.path == CarePath::Cold));
        classes.entry(work_class(&h)).or_default().push(us);
        if let Some(e) = h.error {
            errors += 1;
            first_error.get_or_insert(format!("step {i} (t = {}): {e:?}", p.t));
        }
        if let Some(c) = h.care {
            max_residual = max_residual.max(c.max_residual());
            if c.path == CarePath::Cold {
                cold_us.push(us);
                if k == 0 {
                    cold_pass_start += 1;
                } else {
                    cold_other += 1;
                }
            }
            if c.fallback.is_some() {
                fallbacks += 1;
            }
        }
    }
    let wall = started.elapsed().as_secs_f64();
    let load_after = common::loadavg();

    let mut sorted = times.clone();
    sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let pc = |p: f64| common::percentile(&sorted, p);
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    // Warm steps only (the cold ones are listed separately in `cold_us`).
    let mut warm_sorted: Vec<f64> = times
        .iter()
        .zip(&is_cold)
        .filter(|(_, &c)| !c)
        .map(|(&t, _)| t)
        .collect();
    warm_sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let wp = |p: f64| common::percentile(&warm_sorted, p);
    let mut in_loop = in_loop_us.clone();
    in_loop.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let over_1ms = times.iter().filter(|&&t| t > 1000.0).count();
    // Per work class (CARE path, iterations, Schur factorisations): what the tail is made of.
    let class_json: Vec<serde_json::Value> = classes
        .iter_mut()
        .map(|(k, v)| {
            v.sort_by(|a, b| a.partial_cmp(b).unwrap());
            json!({"class": k, "steps": v.len(), "p50_us": common::percentile(v, 50.0),
                   "p99_us": common::percentile(v, 99.0), "max_us": common::percentile(v, 100.0)})
        })
        .collect();
    // Trajectory states whose step is slowest (median over the passes): deterministic, not noise.
    let n = traj.len().min(steps);
    let mut per_state: Vec<(usize, f64)> = (0..n)
        .map(|k| {
            let mut v: Vec<f64> = times.iter().skip(k).step_by(traj.len()).copied().collect();
            v.sort_by(|a, b| a.partial_cmp(b).unwrap());
            (k, common::percentile(&v, 50.0))
        })
        .collect();
    per_state.sort_by(|a, b| b.1.partial_cmp(&a.1).unwrap());
    let slow_over_1ms = per_state.iter().filter(|s| s.1 > 1000.0).count();
    let slowest: Vec<serde_json::Value> = per_state
        .iter()
        .take(10)
        .map(|&(k, us)| json!({"index": k, "t": traj[k].t, "median_us": us}))
        .collect();

    println!(
        "step_distribution: {steps} steps over {} recorded states ({passes} passes), {wall:.1} s",
        traj.len()
    );
    println!(
        "pinned: {}",
        match &pinned {
            Ok(c) => format!("CPU {c}"),
            Err(e) => format!("no ({e})"),
        }
    );
    println!("{:<10} {:>10}", "", "us");
    for (name, v) in [
        ("p50", pc(50.0)),
        ("p90", pc(90.0)),
        ("p99", pc(99.0)),
        ("p99.9", pc(99.9)),
        ("max", pc(100.0)),
        ("mean", mean),
    ] {
        println!("{name:<10} {v:>10.1}");
    }
    println!(
        "warm steps only: p50 {:.1} p99 {:.1} p99.9 {:.1} max {:.1}",
        wp(50.0),
        wp(99.0),
        wp(99.9),
        wp(100.0)
    );
    println!(
        "cold steps: {} ({} pass starts, {} elsewhere), fallbacks {fallbacks}, errors {errors}, > 1 ms: {over_1ms}",
        cold_pass_start + cold_other,
        cold_pass_start,
        cold_other
    );
    println!(
        "max CARE residual {max_residual:.2e}; load average {load_before:.2} -> {load_after:.2}"
    );
    if let Some(e) = &first_error {
        println!("first error: {e}");
    }
    println!("by work class (path / iterations / Schur factorisations of the solution computed):");
    for c in &class_json {
        println!(
            "  {:<32} {:>7} steps  p50 {:>8.1}  p99 {:>8.1}  max {:>8.1}",
            c["class"].as_str().unwrap(),
            c["steps"],
            c["p50_us"].as_f64().unwrap(),
            c["p99_us"].as_f64().unwrap(),
            c["max_us"].as_f64().unwrap()
        );
    }
    println!(
        "trajectory states whose median step (over {passes} passes) exceeds 1 ms: {slow_over_1ms} of {n}; slowest at t = {}",
        slowest.iter().take(5).map(|s| format!("{:.3} s", s["t"].as_f64().unwrap())).collect::<Vec<_>>().join(", ")
    );

    let report = json!({
        "tool": "bench/src/bin/step_distribution.rs",
        "scenario": "scenarios/paper_regulation.toml",
        "machine": machine,
        "pinned_cpu": pinned.as_ref().ok(),
        "pinning_error": pinned.as_ref().err(),
        "sched_fifo": match &realtime { Some(Ok(())) => json!(true), Some(Err(e)) => json!(e), None => json!(false) },
        "loadavg_before": load_before,
        "loadavg_after": load_after,
        "steps": steps,
        "trajectory_states": traj.len(),
        "passes": passes,
        "wall_s": wall,
        "us": {"p50": pc(50.0), "p90": pc(90.0), "p99": pc(99.0), "p99_9": pc(99.9), "max": pc(100.0),
               "mean": mean, "min": pc(0.0)},
        "warm_only_us": {"p50": wp(50.0), "p99": wp(99.0), "p99_9": wp(99.9), "max": wp(100.0),
                         "count": warm_sorted.len()},
        "cold_steps": cold_pass_start + cold_other,
        "cold_pass_starts": cold_pass_start,
        "cold_elsewhere": cold_other,
        "cold_us": cold_us,
        "fallbacks": fallbacks,
        "errors": errors,
        "first_error": first_error,
        "steps_over_1ms": over_1ms,
        "max_care_residual": max_residual,
        "by_work_class": class_json,
        "states_with_median_over_1ms": slow_over_1ms,
        "slowest_states": slowest,
        "in_loop_recording_us": {"p50": common::percentile(&in_loop, 50.0),
                                 "p99": common::percentile(&in_loop, 99.0),
                                 "max": common::percentile(&in_loop, 100.0),
                                 "note": "step_us measured by plant_sim::run while recording (interleaved with the ABA plant)"},
    });
    common::write_json(&out, &report);
    eprintln!("wrote {}", out.display());
}

/// "path/iterations/schur" of the Riccati solution a step computed (the anti-stabilising one in
/// finite-time mode, the stabilising one in station keeping), or the mode when none was solved.
fn work_class(h: &controller::regulator::Health) -> String {
    match h.care {
        None => format!("{:?}", h.mode),
        Some(c) => {
            let path = if c.fallback.is_some() {
                "fallback"
            } else if c.path == CarePath::Cold {
                "cold"
            } else {
                "warm"
            };
            // K- when the call computed it (the finite-time law), else K+.
            match c.antistabilizing.or(c.stabilizing) {
                Some(r) => format!(
                    "{path}/{} it/{} schur",
                    r.iterations, r.schur_factorizations
                ),
                None => path.to_string(),
            }
        }
    }
}
