//! The two-task law (issue 13): over the real bridge (`sms-hil` starting both processes, the
//! real plant and controller of the paper's regulation), and its one-thread two-rate reference
//! in process.
//!
//! The rehearsals take a lock so that only one runs at a time (two cores). They assert what the
//! law guarantees by construction (every state answered from the newest gain, a padded solve at
//! least as long as its padding, the degraded modes as the command law's rules say) and the
//! final error against the in-process two-rate run; never a speed. On a shared host states can
//! go unanswered because the OS did not run a process, as many as the host decides: those are
//! counted and attributed, and none may be the command task's compute.

use serde_json::Value;
use shm_bridge::in_process::simulate;
use shm_bridge::messages::robot_bits as bits;
use shm_bridge::records::{
    read_json, read_timing_csv, read_trajectory_csv, CommandSource, FlightStats, HilReport,
    TrajectoryRow,
};
use shm_bridge::rig_choice::{build, build_two_rate, RigArgs};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

static SERIAL: Mutex<()> = Mutex::new(());

/// A snapshot every `p` ticks, its gain applied `l` ticks later.
fn schedule(p: u64, l: u64) -> plant_sim::two_rate::Schedule {
    plant_sim::two_rate::Schedule::new(std::num::NonZeroU64::new(p).unwrap(), l)
}

fn lock() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

const SCENARIO: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../scenarios/paper_regulation.toml"
);

/// Runs `sms-hil` on the paper's regulation; returns (exit code, report, output directory).
fn rehearse(name: &str, duration_s: f64, extra: &[&str]) -> (i32, Value, PathBuf) {
    shm_bridge::transport::quiet_iceoryx_logs();
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("two-task-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_sms-hil"))
        .arg(SCENARIO)
        .arg("--out")
        .arg(&out)
        .arg("--prefix")
        .arg(format!("t{}-{name}", std::process::id()))
        .arg("--duration-s")
        .arg(duration_s.to_string())
        .arg("--no-plot")
        .args(extra)
        .output()
        .expect("sms-hil starts");
    let path = out.join("hil-report.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "no report in {} ({e})\nstdout:\n{}\nstderr:\n{}",
            out.display(),
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    });
    eprintln!("{}", String::from_utf8_lossy(&o.stdout));
    let v: Value = serde_json::from_str(&text).expect("report is JSON");
    let typed = HilReport::read(&path).unwrap_or_else(|e| panic!("typed reader: {e}"));
    assert_eq!(
        serde_json::to_value(&typed).unwrap(),
        v,
        "the typed reader loses nothing"
    );
    (o.status.code().unwrap_or(-1), v, out)
}

/// No miss caused by compute, and every missing command a deadline miss the report attributes
/// (no fault was injected).
fn assert_answered(r: &Value) {
    let c = &r["deadline_miss_causes"];
    assert_eq!(c["compute_over_budget"], 0, "{}", r["verdict"]);
    let missing = r["missing_commands"]["total"].as_u64().unwrap();
    assert_eq!(r["deadline_misses"].as_u64(), Some(missing), "{c}");
    eprintln!(
        "{missing} of {} states unanswered in time: {c}",
        r["ticks_run"]
    );
}

fn flight_stats(out: &Path) -> FlightStats {
    read_json(&out.join("flight-0.json")).expect("flight-0.json")
}

fn target_q() -> [f64; 20] {
    let rig = build(&RigArgs {
        scenario: Some(SCENARIO.into()),
        ..RigArgs::default()
    })
    .unwrap();
    rig.target_q
}

fn max_abs_error(q: &[f64; 20], target: &[f64; 20]) -> f64 {
    (0..20)
        .map(|i| (q[i] - target[i]).abs())
        .fold(0.0, f64::max)
}

/// The default rig is the two-task law; it answers every state from the newest gain (every
/// applied command fresh or held by the plant's rule for an attributed miss), records a gain
/// age at each command, publishes gains throughout, and ends where the in-process two-rate run
/// of its own gain record ends.
#[test]
fn two_task_rig_answers_every_state_with_the_real_controller() {
    let _g = lock();
    let (_, r, out) = rehearse("answers", 1.0, &[]);
    assert_eq!(r["ticks_run"], 1000, "{r}");
    assert_answered(&r);
    let g = &r["gain_task"];
    let commands = g["fresh_commands"].as_u64().unwrap()
        + g["held_commands"].as_u64().unwrap()
        + g["fallback_commands"].as_u64().unwrap()
        + g["safe_commands"].as_u64().unwrap();
    let f = flight_stats(&out);
    assert_eq!(commands, f.law_calls, "one gain source per command: {g}");
    assert_eq!(g["safe_commands"], 0, "{g}");
    assert_eq!(g["failed_solves"], 0, "{g}");
    // Every command held a gain, and its age is the ticks since the gain's state: at least one
    // (the state being answered cannot have been solved yet).
    assert_eq!(g["gain_age_ticks"]["count"].as_u64(), Some(f.law_calls));
    assert!(g["gain_age_ticks"]["p50"].as_f64().unwrap() >= 1.0, "{g}");
    assert!(g["gains_published"].as_u64().unwrap() > 0, "{g}");
    assert_eq!(
        g["gain_solve_us"]["count"].as_u64(),
        g["solves"].as_u64(),
        "{g}"
    );
    // The law ran as two tasks, waiting on the plant's event.
    assert_eq!(f.law_tasks, shm_bridge::records::LawTasks::Two);
    assert_eq!(f.wait, shm_bridge::records::WaitMode::Event);
    assert!(
        r["inprocess"].is_null(),
        "no bitwise comparison for two tasks"
    );
    let tr = &r["two_rate_reference"];
    assert!(
        tr["relative_difference"].as_f64().unwrap() <= 0.05,
        "final error vs the in-process two-rate run: {tr}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// A gain solve padded to 20 ms (a flight computer ~50x slower than this host): the command
/// still answers every state, the gains are at least 20 ticks old, and the manoeuvre still
/// converges: the error shrinks, and ends as the in-process two-rate run's.
#[test]
fn slowed_gain_still_converges_with_gains_about_20_ticks_old() {
    let _g = lock();
    let (_, r, out) = rehearse("slow", 1.5, &["--gain-min-ms", "20"]);
    assert_answered(&r);
    let g = &r["gain_task"];
    assert_eq!(g["gain_min_ms"], 20.0);
    // Every padded solve takes at least its padding.
    assert!(
        g["gain_solve_us"]["p50"].as_f64().unwrap() >= 20_000.0,
        "{g}"
    );
    // A gain is published >= 20 ms after its state, so commands after the first padded gain
    // hold gains >= 20 ticks old (the first ticks use the arming gain, younger).
    let p50 = g["gain_age_ticks"]["p50"].as_f64().unwrap();
    assert!((20.0..=60.0).contains(&p50), "gain age p50 {p50}: {g}");
    assert_eq!(
        g["fallback_commands"], 0,
        "20 ms is under the 100 ms age limit: {g}"
    );
    let traj = read_trajectory_csv(&out.join("trajectory.csv")).unwrap();
    let target = target_q();
    let (first, last) = (
        max_abs_error(&traj[0].q, &target),
        max_abs_error(&traj.last().unwrap().q, &target),
    );
    assert!(last < first, "error {first} -> {last}");
    let tr = &r["two_rate_reference"];
    assert!(tr["gain_period_ticks"].as_u64().unwrap() >= 20, "{tr}");
    assert!(
        tr["relative_difference"].as_f64().unwrap() <= 0.05,
        "final error vs the in-process two-rate run: {tr}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// Gains slower than the age limit (150 ms > 100 ms): the command falls back to the arming LQR
/// gain whenever the newest gain is too old, and the report counts it; no solve fails, so no
/// command is held (held means "solves failed since the gain"); the fallback bit is in the
/// health of exactly the commands the report counts as fallback.
#[test]
fn gains_older_than_the_limit_fall_back_and_are_counted() {
    let _g = lock();
    let (_, r, out) = rehearse("fallback", 1.0, &["--gain-min-ms", "150"]);
    assert_answered(&r);
    let g = &r["gain_task"];
    let fallback = g["fallback_commands"].as_u64().unwrap();
    assert!(fallback > 0, "{g}");
    assert!(g["fresh_commands"].as_u64().unwrap() > 0, "{g}");
    assert_eq!(
        (&g["failed_solves"], &g["held_commands"]),
        (&0.into(), &0.into())
    );
    assert!(g["gain_age_max_ticks"].as_u64().unwrap() > 100, "{g}");
    let rows = read_timing_csv(&out.join("timing.csv")).unwrap();
    let flagged = rows
        .iter()
        .filter(|t| t.source == CommandSource::Fresh && t.health & bits::GAIN_FALLBACK != 0)
        .count() as u64;
    let missing = r["missing_commands"]["total"].as_u64().unwrap();
    // Applied fallback commands are the law's fallback commands, but for a missed answer.
    assert!(
        flagged <= fallback && fallback <= flagged + missing,
        "{flagged} flagged, {fallback} counted, {missing} missing"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// The two-rate law renewing its gain at every tick from the current state (P = 1, L = 0) is
/// the per-tick law up to the rounding of u = X dx against R^-1 B' (K dx): in process, 200
/// ticks of the paper's regulation, the two trajectories agree to 1e-9.
#[test]
fn two_rate_law_at_every_tick_is_the_per_tick_law() {
    let _g = lock();
    let args = RigArgs {
        scenario: Some(SCENARIO.into()),
        law_tasks: shm_bridge::records::LawTasks::One,
        ..RigArgs::default()
    };
    let run = |mut rig: shm_bridge::rig_choice::Rig| {
        simulate(
            rig.plant.as_mut(),
            rig.law.as_mut(),
            &rig.limits,
            &shm_bridge::laws::seams::SafeCommand::Zero,
            1e-3,
            200,
        )
        .unwrap()
    };
    let per_tick = run(build(&args).unwrap());
    let two_rate = run(build_two_rate(&args, schedule(1, 0)).unwrap());
    let mut worst = 0.0f64;
    for (a, b) in per_tick.iter().zip(&two_rate) {
        for i in 0..20 {
            worst = worst
                .max((a.q[i] - b.q[i]).abs())
                .max((a.qd[i] - b.qd[i]).abs());
        }
    }
    assert!(worst < 1e-9, "largest difference {worst}");
    // And a slower renewal is a different law: the comparison can fail.
    let slow = run(build_two_rate(&args, schedule(20, 5)).unwrap());
    let last = |t: &[TrajectoryRow]| t.last().unwrap().qd[0];
    assert_ne!(last(&per_tick), last(&slow));
}
