//! The two-rate law of issue 13 in simulation (`plant_sim::two_rate`): the gain renewed every P
//! ticks from the state L ticks earlier. Checked against the per-tick law it must reduce to
//! (P = 1, L = 0), against the schedule's own definition (which state each gain comes from,
//! when it changes), and end to end through `sms-sim run` and `sms-sim gain-sweep`. Runs are
//! short (0.3 s to 1 s of simulated time).

use controller::models::SMS20;
use controller::regulator::{GainSource, Sms20Controller};
use controller::{JointKind, State};
use nalgebra::SVector;
use plant_sim::run::{build_models, command_options, controller_config, run, RunResult};
use plant_sim::scenario::{GainSchedule, Scenario};
use plant_sim::two_rate::{Schedule, TwoRateLaw};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_sms-sim");

fn scenario_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper_regulation.toml")
}

/// The paper's regulation, cut to `duration` s.
fn paper(duration: f64) -> Scenario {
    let rev: Vec<bool> = SMS20
        .joints
        .iter()
        .map(|j| j.kind == JointKind::Revolute)
        .collect();
    let mut s = Scenario::load(&scenario_file(), &rev).unwrap_or_else(|e| panic!("{e}"));
    s.duration = duration;
    s
}

/// The per-tick law's closed loop: the states both laws are fed below.
fn per_tick_run(duration: f64) -> (Scenario, RunResult<20>) {
    let s = paper(duration);
    let r = run::<20, 40, 80>(&SMS20, &s, |_, _| {}).expect("per-tick run");
    assert!(r.failure.is_none(), "{:?}", r.failure);
    (s, r)
}

fn two_rate(s: &Scenario, period_ticks: u64, latency_ticks: u64) -> TwoRateLaw<20, 40, 80> {
    let (_, ctrl) = build_models(&SMS20, s).unwrap();
    let period = std::num::NonZeroU64::new(period_ticks).unwrap();
    let schedule = Schedule::new(period, latency_ticks);
    TwoRateLaw::new(
        ctrl,
        controller_config::<20, 40>(s),
        command_options(s),
        schedule,
    )
    .unwrap()
}

/// P = 1, L = 0 is the per-tick law: fed the same states, the two-rate law's command agrees
/// with `Controller::step`'s to 1e-12 relative (inf norm) at every tick, with a fresh gain of
/// age 0. Not bit for bit: the per-tick step applies a fresh finite-time gain as
/// R^-1 B' (K(t) dx) (the paper-exact rounding the recorded trajectories come from), the
/// command law as the formed product X dx with X = R^-1 B' K(t); the two sums round
/// differently (observed: below 1e-14 relative). The solves themselves are the same calls on the same
/// states (both laws are armed by the controller's one arming).
#[test]
fn period_1_latency_0_equals_the_per_tick_law() {
    let (s, r) = per_tick_run(0.3);
    let (_, ctrl) = build_models(&SMS20, &s).unwrap();
    let mut per_tick =
        Box::new(Sms20Controller::new(ctrl, controller_config::<20, 40>(&s)).unwrap());
    let x0 = State::new(r.samples[0].q, r.samples[0].qd);
    per_tick.arm(0.0, &x0).unwrap();
    let mut law = two_rate(&s, 1, 0);
    law.arm(0.0, &x0).unwrap();
    let mut u = SVector::<f64, 20>::zeros();
    let mut worst = 0.0f64;
    for (k, smp) in r.samples.iter().enumerate() {
        let x = State::new(smp.q, smp.qd);
        per_tick.step(smp.t, &x);
        // The replay is the recorded run's own law, bit for bit.
        assert_eq!(per_tick.u, smp.u, "tick {k}: the per-tick replay differs");
        let h = law.step(smp.t, &x, &mut u);
        assert_eq!(h.source, Some(GainSource::Fresh), "tick {k}");
        assert_eq!(h.gain_age.map(|a| a.ticks), Some(0), "tick {k}");
        let rel = (u - smp.u).amax() / smp.u.amax();
        worst = worst.max(rel);
        assert!(
            rel <= 1e-12,
            "tick {k}: |u - u_per_tick| / |u_per_tick| = {rel:e}"
        );
    }
    println!(
        "largest relative command difference over {} ticks: {worst:e}",
        r.samples.len()
    );
}

/// Closed loop, P = 1, L = 0 against the per-tick law: the rounding difference of the command
/// stays at rounding level over 0.3 s (final states within 1e-9).
#[test]
fn period_1_latency_0_closed_loop_follows_the_per_tick_trajectory() {
    let (s, r) = per_tick_run(0.3);
    let s2 = Scenario {
        gain_schedule: GainSchedule::TwoRate {
            period_ticks: 1,
            latency_ticks: 0,
        },
        ..s
    };
    let r2 = run::<20, 40, 80>(&SMS20, &s2, |_, _| {}).unwrap();
    assert!(r2.failure.is_none());
    let dq = (r2.final_q - r.final_q).amax();
    let dqd = (r2.final_qd - r.final_qd).amax();
    println!("final |dq| {dq:e}, |dqd| {dqd:e}");
    assert!(dq <= 1e-9 && dqd <= 1e-9, "dq {dq:e}, dqd {dqd:e}");
}

/// Which state the gain held at tick k comes from: the snapshot of tick jP delivered at
/// jP + L, so the newest delivered by tick k (k >= L) is floor((k - L) / P) P; before the
/// first delivery the arming gain of tick 0.
fn expected_state_tick(k: u64, p: u64, l: u64) -> u64 {
    if k < l {
        0
    } else {
        (k - l) / p * p
    }
}

/// The schedule value answers as the definition above: snapshots on the multiples of P, each
/// delivered L later, the gain held at tick k that of the newest delivered snapshot (none before
/// the first delivery), never more than L / P + 1 snapshots in flight.
#[test]
fn the_schedule_value_is_the_definition() {
    for p in 1..=6u64 {
        for l in 0..=13u64 {
            let s = Schedule::new(std::num::NonZeroU64::new(p).unwrap(), l);
            assert_eq!((s.period_ticks(), s.latency_ticks()), (p, l));
            let mut in_flight = 0usize;
            for k in 0..60u64 {
                assert_eq!(s.takes_snapshot(k), k % p == 0);
                assert_eq!(s.delivery_tick(k), k + l);
                let want = (k >= l).then(|| expected_state_tick(k, p, l));
                assert_eq!(s.gain_state_tick(k), want, "P = {p}, L = {l}, tick {k}");
                // Snapshots taken by tick k (its own included) and not delivered before it:
                // what the law holds between taking tick k's snapshot and delivering its gain.
                let taken = k / p + 1;
                let delivered = if k > l { (k - l - 1) / p + 1 } else { 0 };
                in_flight = in_flight.max((taken - delivered) as usize);
            }
            assert_eq!(in_flight, s.most_in_flight(), "P = {p}, L = {l}");
        }
    }
}

/// P = 5 (L = 5, and L = 3): the gain matrix changes only on delivery ticks, every 5 ticks; the
/// health's age says which state it came from; a CARE report only where a solve ran.
#[test]
fn period_5_renews_the_gain_only_every_5_ticks() {
    let (s, r) = per_tick_run(0.1);
    for l in [5u64, 3] {
        let p = 5u64;
        let mut law = two_rate(&s, p, l);
        let x0 = State::new(r.samples[0].q, r.samples[0].qd);
        law.arm(0.0, &x0).unwrap();
        let mut u = SVector::<f64, 20>::zeros();
        let mut previous = law.command_law().held_gain().unwrap().x;
        let mut changes = 0;
        for (k, smp) in r.samples.iter().enumerate() {
            let k = k as u64;
            let h = law.step(smp.t, &State::new(smp.q, smp.qd), &mut u);
            let g = law.command_law().held_gain().unwrap();
            let want = expected_state_tick(k, p, l);
            assert_eq!(g.state.tick, want, "L = {l}, tick {k}: gain's state");
            assert_eq!(
                h.gain_age.unwrap().ticks,
                k - want,
                "L = {l}, tick {k}: age"
            );
            let delivery = k >= l && (k - l).is_multiple_of(p);
            assert_eq!(h.care.is_some(), delivery, "L = {l}, tick {k}: CARE report");
            if g.x != previous {
                assert!(
                    delivery,
                    "L = {l}: the gain changed at tick {k}, not a delivery"
                );
                changes += 1;
            }
            assert_eq!(h.source, Some(GainSource::Fresh));
            assert!(
                h.gain_age.unwrap().ticks < p + l,
                "at most L + P - 1 ticks old"
            );
            previous = g.x;
        }
        // 100 ticks: deliveries at l, l + 5, ...; the first re-solves x0 (warm) and may equal
        // the arming gain to the bit, every later one is a new state.
        let deliveries = (100 - l).div_ceil(p);
        assert!(
            changes + 1 >= deliveries,
            "L = {l}: {changes} changes, {deliveries} deliveries"
        );
    }
}

fn run_variant(name: &str, edit: &str, duration: &str) -> (PathBuf, std::process::Output) {
    let text = std::fs::read_to_string(scenario_file()).unwrap();
    let edited = text
        .replace("coriolis = ", &format!("{edit}\ncoriolis = "))
        .replace("duration = 10.0", &format!("duration = {duration}"));
    assert!(edited.contains(edit) && edited.contains(&format!("duration = {duration}")));
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("two_rate");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, edited).unwrap();
    let out = dir.join(name);
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(BIN)
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .arg(&file)
        .output()
        .unwrap();
    (out, o)
}

/// 1 s with P = 20, L = 20 through `sms-sim run`: completes healthy and finite; summary.json
/// and trajectory.csv name the schedule, and the gain ages run 20 .. 39 = P + L - 1 ticks in
/// steady state (0 .. 19 on the arming gain before the first delivery).
#[test]
fn a_1_s_run_with_period_20_reports_its_schedule_and_gain_ages() {
    let (out, o) = run_variant(
        "p20_l20",
        "gain_period_ticks = 20\ngain_latency_ticks = 20",
        "1.0",
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["completed"], true);
    let g = &s["gain"];
    assert_eq!(g["schedule"], "two_rate");
    assert_eq!(
        (g["period_ticks"].as_u64(), g["latency_ticks"].as_u64()),
        (Some(20), Some(20))
    );
    assert_eq!(g["gain_age_ticks"]["max"].as_f64(), Some(39.0));
    assert_eq!(g["fresh_steps"], 1000);
    for v in s["final_error"].as_object().unwrap().values() {
        assert!(v.as_f64().is_some_and(f64::is_finite), "{s}");
    }
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (age, source, p, l) = (
        col("gain_age_ticks"),
        col("gain_source"),
        col("gain_period_ticks"),
        col("gain_latency_ticks"),
    );
    let rows: Vec<Vec<&str>> = lines.map(|r| r.split(',').collect()).collect();
    assert_eq!(rows.len(), 1000);
    for (k, r) in rows.iter().enumerate() {
        let want = k as u64 - expected_state_tick(k as u64, 20, 20);
        assert_eq!(r[age], want.to_string(), "row {k}");
        assert_eq!((r[source], r[p], r[l]), ("fresh", "20", "20"), "row {k}");
        for v in &r[1..81] {
            assert!(v.parse::<f64>().is_ok_and(f64::is_finite), "row {k}: {v}");
        }
    }
}

/// `controller.max_gain_age_s` reaches the command law: with P = 20, L = 20 the gain ages run
/// 20 .. 39 ticks, so a 30 ms limit flies the arming LQR gain on the older ticks of every
/// period and the newest gain on the younger ones (the summary counts the same rows).
#[test]
fn the_gain_age_limit_of_the_scenario_sends_old_gains_to_the_fallback() {
    let (out, o) = run_variant(
        "p20_l20_age30",
        "gain_period_ticks = 20\ngain_latency_ticks = 20\nmax_gain_age_s = 0.03",
        "0.5",
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (age, source) = (col("gain_age_ticks"), col("gain_source"));
    let mut fallback = 0;
    for (k, line) in lines.enumerate() {
        let r: Vec<&str> = line.split(',').collect();
        let a: u64 = r[age].parse().unwrap();
        // 30 ticks is the limit itself: either side, by the rounding of the times.
        match a {
            0..=29 => assert_eq!(r[source], "fresh", "row {k}: age {a}"),
            31.. => assert_eq!(r[source], "fallback", "row {k}: age {a}"),
            30 => {}
        }
        fallback += usize::from(r[source] == "fallback");
    }
    assert!(fallback > 0);
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["gain"]["fallback_steps"].as_u64(), Some(fallback as u64));
    assert_eq!(s["completed"], true);
}

/// A bad period through the command line: one line naming the field and its value, status 2.
#[test]
fn a_bad_gain_period_fails_naming_the_field() {
    for (edit, named) in [
        ("gain_period_ticks = 0", "controller.gain_period_ticks = 0"),
        (
            "gain_latency_ticks = 2.5",
            "controller.gain_latency_ticks = 2.5",
        ),
        ("max_gain_age_s = 0.0", "controller.max_gain_age_s = 0"),
        ("max_gain_age_s = -0.1", "controller.max_gain_age_s = -0.1"),
    ] {
        let (out, o) = run_variant("bad_gain", edit, "1.0");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains(named) && err.contains("bad_gain.toml"),
            "{err}"
        );
        assert!(!out.exists());
    }
}

/// `sms-sim gain-sweep` on a 0.2 s cut: one row per schedule beside the per-tick law and Table
/// B.4, its ratios computed against the per-tick row, and the figure.
#[test]
fn gain_sweep_writes_its_table_and_figure() {
    let text = std::fs::read_to_string(scenario_file()).unwrap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("two_rate_sweep");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("short.toml");
    std::fs::write(&file, text.replace("duration = 10.0", "duration = 0.2")).unwrap();
    let out = dir.join("out");
    let o = Command::new(BIN)
        .args([
            "gain-sweep",
            "--periods",
            "1,5",
            "--zero-latency",
            "5",
            "--out",
        ])
        .arg(&out)
        .arg(&file)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let md = std::fs::read_to_string(out.join("gain_period.md")).unwrap();
    let rows = |prefix: &str| md.lines().filter(|l| l.starts_with(prefix)).count();
    assert_eq!(
        (
            rows("| per-tick"),
            rows("| two-rate"),
            rows("| paper Table B.4")
        ),
        (1, 3, 1),
        "{md}"
    );
    // The deviation table: one row per two-rate run.
    assert_eq!(
        rows("| 5 | 0 |") + rows("| 5 | 5 |") + rows("| 1 | 1 |"),
        3,
        "{md}"
    );
    assert!(
        md.contains("paper Table B.4") && md.contains("| two-rate | 5 | 0 |"),
        "{md}"
    );
    let sweep: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("gain_sweep.json")).unwrap())
            .unwrap();
    let runs = sweep["runs"].as_array().unwrap();
    let labels: Vec<&str> = runs.iter().map(|r| r["label"].as_str().unwrap()).collect();
    assert_eq!(labels, ["per_tick", "p1_l1", "p5_l5", "p5_l0"]);
    for r in runs {
        let label = r["label"].as_str().unwrap();
        let s: Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(label).join("summary.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(s["gain"]["period_ticks"], r["period_ticks"]);
        let m: Vec<f64> = r["group_max"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let base: Vec<f64> = runs[0]["group_max"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        for (g, rel) in r["relative_to_per_tick"]
            .as_array()
            .unwrap()
            .iter()
            .enumerate()
        {
            assert!((rel.as_f64().unwrap() - m[g] / base[g]).abs() <= 1e-15);
        }
    }
    let png = std::fs::read(out.join("gain_period.png")).unwrap_or_default();
    assert!(
        png.len() > 10_000 && png.starts_with(b"\x89PNG"),
        "{} bytes",
        png.len()
    );
}
