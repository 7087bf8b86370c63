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

use bench::rig;
use controller::linalg::CarePath;
use plant_sim::stats::percentile;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let steps: usize = rig::arg("--steps")
        .map(|v| v.parse().expect("--steps N"))
        .unwrap_or(100_000);
    assert!(steps > 0, "--steps must be positive");
    let out = rig::arg("--out")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| rig::root().join("bench/results/step_distribution.json"));
    let machine = rig::machine();

    let t0 = Instant::now();
    let (traj, in_loop_us) = rig::record_trajectory(steps);
    eprintln!(
        "recorded {} states in {:.1} s",
        traj.len(),
        t0.elapsed().as_secs_f64()
    );
    let host = Host::prepare();
    let m = run_steps(&traj, steps);
    let load_after = rig::loadavg();
    let report = report(&m, &traj, steps, &in_loop_us, &host, machine, load_after);
    print_summary(&report, &m, &host);
    rig::write_json(&out, &report);
    eprintln!("wrote {}", out.display());
}

/// How the host was set up for the measurement: the pinned core, SCHED_FIFO (opt-in,
/// `--realtime`: not used by bench/peers/run.sh on a shared machine), the load before.
struct Host {
    pinned: Result<usize, String>,
    realtime: Option<Result<(), String>>,
    load_before: f64,
}

impl Host {
    fn prepare() -> Host {
        let pinned = rig::pin_to_core(rig::arg("--core").and_then(|v| v.parse().ok()));
        match &pinned {
            Ok(c) => eprintln!("pinned to CPU {c}"),
            Err(e) => eprintln!("not pinned: {e}"),
        }
        let realtime = rig::flag("--realtime").then(rig::realtime_fifo);
        match &realtime {
            Some(Ok(())) => eprintln!("SCHED_FIFO priority 1"),
            Some(Err(e)) => eprintln!("not real-time: {e}"),
            None => {}
        }
        Host {
            pinned,
            realtime,
            load_before: rig::loadavg(),
        }
    }
}

/// What the timed steps did.
#[derive(Default)]
struct Measured {
    /// Wall time of each step, us, in order.
    times: Vec<f64>,
    /// Whether each step solved its CARE cold.
    is_cold: Vec<bool>,
    cold_us: Vec<f64>,
    cold_pass_start: usize,
    cold_other: usize,
    fallbacks: usize,
    errors: usize,
    passes: usize,
    first_error: Option<String>,
    max_residual: f64,
    /// Step times by work class (`work_class`).
    classes: BTreeMap<String, Vec<f64>>,
    wall_s: f64,
}

/// A fresh controller steps through the recorded states in order, pass after pass (each starts
/// with `reset()`), `steps` steps in all, each timed on its own.
fn run_steps(traj: &[rig::TrajectoryPoint], steps: usize) -> Measured {
    let scen = rig::scenario();
    let mut ctrl = rig::controller(&scen);
    let mut m = Measured {
        times: Vec::with_capacity(steps),
        is_cold: Vec::with_capacity(steps),
        ..Measured::default()
    };
    let started = Instant::now();
    for i in 0..steps {
        let k = i % traj.len();
        if k == 0 {
            ctrl.reset();
            m.passes += 1;
        }
        let p = &traj[k];
        let s = Instant::now();
        let h = ctrl.step(black_box(p.t), black_box(&p.x));
        let us = s.elapsed().as_secs_f64() * 1e6;
        black_box(&ctrl.u);
        m.times.push(us);
        m.is_cold
            .push(h.care.is_some_and(|c| c.path == CarePath::Cold));
        m.classes.entry(work_class(&h)).or_default().push(us);
        if let Some(e) = h.error {
            m.errors += 1;
            m.first_error
                .get_or_insert(format!("step {i} (t = {}): {e:?}", p.t));
        }
        if let Some(c) = h.care {
            m.max_residual = m.max_residual.max(c.max_residual());
            if c.path == CarePath::Cold {
                m.cold_us.push(us);
                if k == 0 {
                    m.cold_pass_start += 1;
                } else {
                    m.cold_other += 1;
                }
            }
            if c.fallback.is_some() {
                m.fallbacks += 1;
            }
        }
    }
    m.wall_s = started.elapsed().as_secs_f64();
    m
}

fn sorted(v: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = v.into_iter().collect();
    v.sort_by(f64::total_cmp);
    v
}

/// The saved report (also what is printed). Percentiles of an empty sample are JSON null.
fn report(
    m: &Measured,
    traj: &[rig::TrajectoryPoint],
    steps: usize,
    in_loop_us: &[f64],
    host: &Host,
    machine: Value,
    load_after: f64,
) -> Value {
    let all = sorted(m.times.iter().copied());
    let pc = |p: f64| percentile(&all, p);
    let mean = m.times.iter().sum::<f64>() / m.times.len() as f64;
    // Warm steps only (the cold ones are listed separately in `cold_us`).
    let warm = sorted(
        m.times
            .iter()
            .zip(&m.is_cold)
            .filter(|(_, &c)| !c)
            .map(|(&t, _)| t),
    );
    let wp = |p: f64| percentile(&warm, p);
    let in_loop = sorted(in_loop_us.iter().copied());
    let over_1ms = m.times.iter().filter(|&&t| t > 1000.0).count();
    // Per work class (CARE path, iterations, Schur factorisations): what the tail is made of.
    let class_json: Vec<Value> = m
        .classes
        .iter()
        .map(|(k, v)| {
            let v = sorted(v.iter().copied());
            json!({"class": k, "steps": v.len(), "p50_us": percentile(&v, 50.0),
                   "p99_us": percentile(&v, 99.0), "max_us": percentile(&v, 100.0)})
        })
        .collect();
    let (slow_over_1ms, slowest) = slowest_states(m, traj, steps);
    json!({
        "tool": "bench/src/bin/step_distribution.rs",
        "scenario": "scenarios/paper_regulation.toml",
        "machine": machine,
        "pinned_cpu": host.pinned.as_ref().ok(),
        "pinning_error": host.pinned.as_ref().err(),
        "sched_fifo": match &host.realtime { Some(Ok(())) => json!(true), Some(Err(e)) => json!(e), None => json!(false) },
        "loadavg_before": host.load_before,
        "loadavg_after": load_after,
        "steps": steps,
        "trajectory_states": traj.len(),
        "passes": m.passes,
        "wall_s": m.wall_s,
        "us": {"p50": pc(50.0), "p90": pc(90.0), "p99": pc(99.0), "p99_9": pc(99.9), "max": pc(100.0),
               "mean": mean, "min": pc(0.0)},
        "warm_only_us": {"p50": wp(50.0), "p99": wp(99.0), "p99_9": wp(99.9), "max": wp(100.0),
                         "count": warm.len()},
        "cold_steps": m.cold_pass_start + m.cold_other,
        "cold_pass_starts": m.cold_pass_start,
        "cold_elsewhere": m.cold_other,
        "cold_us": m.cold_us,
        "fallbacks": m.fallbacks,
        "errors": m.errors,
        "first_error": m.first_error,
        "steps_over_1ms": over_1ms,
        "max_care_residual": m.max_residual,
        "by_work_class": class_json,
        "states_with_median_over_1ms": slow_over_1ms,
        "slowest_states": slowest,
        "in_loop_recording_us": {"p50": percentile(&in_loop, 50.0),
                                 "p99": percentile(&in_loop, 99.0),
                                 "max": percentile(&in_loop, 100.0),
                                 "note": "step_us measured by plant_sim::run while recording (interleaved with the ABA plant)"},
    })
}

/// Trajectory states whose step is slowest (median over the passes): deterministic, not noise.
/// Returns how many have a median over 1 ms and the ten slowest.
fn slowest_states(
    m: &Measured,
    traj: &[rig::TrajectoryPoint],
    steps: usize,
) -> (usize, Vec<Value>) {
    let n = traj.len().min(steps);
    let mut per_state: Vec<(usize, f64)> = (0..n)
        .filter_map(|k| {
            let v = sorted(m.times.iter().skip(k).step_by(traj.len()).copied());
            percentile(&v, 50.0).map(|med| (k, med))
        })
        .collect();
    per_state.sort_by(|a, b| b.1.total_cmp(&a.1));
    let over = per_state.iter().filter(|s| s.1 > 1000.0).count();
    let slowest = per_state
        .iter()
        .take(10)
        .map(|&(k, us)| json!({"index": k, "t": traj[k].t, "median_us": us}))
        .collect();
    (over, slowest)
}

/// A time of the report, us, with one decimal; "-" for null (no samples).
fn us(v: &Value) -> String {
    v.as_f64().map_or("-".into(), |x| format!("{x:.1}"))
}

fn print_summary(r: &Value, m: &Measured, host: &Host) {
    println!(
        "step_distribution: {} steps over {} recorded states ({} passes), {:.1} s",
        r["steps"], r["trajectory_states"], m.passes, m.wall_s
    );
    println!(
        "pinned: {}",
        match &host.pinned {
            Ok(c) => format!("CPU {c}"),
            Err(e) => format!("no ({e})"),
        }
    );
    println!("{:<10} {:>10}", "", "us");
    for (name, key) in [
        ("p50", "p50"),
        ("p90", "p90"),
        ("p99", "p99"),
        ("p99.9", "p99_9"),
        ("max", "max"),
        ("mean", "mean"),
    ] {
        println!("{name:<10} {:>10}", us(&r["us"][key]));
    }
    let w = &r["warm_only_us"];
    println!(
        "warm steps only: p50 {} p99 {} p99.9 {} max {}",
        us(&w["p50"]),
        us(&w["p99"]),
        us(&w["p99_9"]),
        us(&w["max"])
    );
    println!(
        "cold steps: {} ({} pass starts, {} elsewhere), fallbacks {}, errors {}, > 1 ms: {}",
        m.cold_pass_start + m.cold_other,
        m.cold_pass_start,
        m.cold_other,
        m.fallbacks,
        m.errors,
        r["steps_over_1ms"]
    );
    println!(
        "max CARE residual {:.2e}; load average {:.2} -> {:.2}",
        m.max_residual,
        host.load_before,
        r["loadavg_after"].as_f64().unwrap_or(f64::NAN)
    );
    if let Some(e) = &m.first_error {
        println!("first error: {e}");
    }
    println!("by work class (path / iterations / Schur factorisations of the solution computed):");
    for c in r["by_work_class"].as_array().into_iter().flatten() {
        println!(
            "  {:<32} {:>7} steps  p50 {:>8}  p99 {:>8}  max {:>8}",
            c["class"].as_str().unwrap_or("?"),
            c["steps"],
            us(&c["p50_us"]),
            us(&c["p99_us"]),
            us(&c["max_us"])
        );
    }
    let slowest = r["slowest_states"].as_array().cloned().unwrap_or_default();
    println!(
        "trajectory states whose median step (over {} passes) exceeds 1 ms: {} of {}; slowest at t = {}",
        m.passes,
        r["states_with_median_over_1ms"],
        r["trajectory_states"].as_u64().unwrap_or(0).min(r["steps"].as_u64().unwrap_or(0)),
        slowest.iter().take(5).map(|s| format!("{:.3} s", s["t"].as_f64().unwrap_or(f64::NAN))).collect::<Vec<_>>().join(", ")
    );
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
