//! Rehearsals over the real bridge: two processes, iceoryx2 shared memory, 1 kHz.
//!
//! Each test runs `sms-hil` (which starts `sms-plant` and `sms-flight`) for 1 to 1.5 s, with its
//! own service prefix and output directory, and asserts on the recorded `hil-report.json`.
//! Tests take a lock so that only one rehearsal (or one side-by-side pair) runs at a time: the
//! machine has two cores.

use serde_json::Value;
use shm_bridge::records::{read_trajectory_csv, CommandSource};
use shm_bridge::rig::{build, RigArgs};
use shm_bridge::sim::{compare, compare_full, replay, simulate};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Mutex;

static SERIAL: Mutex<()> = Mutex::new(());

fn lock() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes a passing test's output (a failing test keeps it for inspection).
fn cleanup(out: &PathBuf) {
    let _ = std::fs::remove_dir_all(out);
}

fn out_dir(name: &str) -> PathBuf {
    shm_bridge::transport::quiet_iceoryx_logs();
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("hil-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn prefix(name: &str) -> String {
    format!("t{}-{name}", std::process::id())
}

fn hil_command(name: &str, out: &PathBuf, duration_s: f64, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sms-hil"));
    c.arg("--out")
        .arg(out)
        .arg("--prefix")
        .arg(prefix(name))
        .arg("--duration-s")
        .arg(duration_s.to_string())
        .arg("--no-plot")
        .args(extra);
    c
}

fn report_of(out: &Path, o: &Output) -> Value {
    let text = std::fs::read_to_string(out.join("hil-report.json")).unwrap_or_else(|e| {
        panic!(
            "no report in {} ({e})\nstdout:\n{}\nstderr:\n{}",
            out.display(),
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    });
    let v: Value = serde_json::from_str(&text).expect("report is JSON");
    // The typed reader reads every real report, and loses nothing of it.
    let typed = shm_bridge::records::HilReport::read(&out.join("hil-report.json"))
        .unwrap_or_else(|e| panic!("typed reader: {e}"));
    assert_eq!(serde_json::to_value(&typed).unwrap(), v);
    v
}

/// Runs one rehearsal; returns (exit code, report).
fn run_hil(name: &str, duration_s: f64, extra: &[&str]) -> (i32, Value, PathBuf) {
    let out = out_dir(name);
    let o = hil_command(name, &out, duration_s, extra)
        .output()
        .expect("sms-hil starts");
    let r = report_of(&out, &o);
    eprintln!("{}", String::from_utf8_lossy(&o.stdout));
    (o.status.code().unwrap_or(-1), r, out)
}

/// [`run_hil`] with one injected controller fault (`--fault SPEC`, its kind the part of `spec`
/// before `@`), run once more when the report says the fault was not handled (`ok` false). On
/// this shared VM the host can take the plant's virtual CPU away for milliseconds right at the
/// fault and push its reaction past the limit (seen about once in 35 runs). A real regression
/// fails both runs. The test's own assertions apply to the run returned.
fn run_fault_rehearsal(name: &str, duration_s: f64, spec: &str) -> (i32, Value, PathBuf) {
    let kind = spec.split('@').next().unwrap_or(spec);
    let first = run_hil(name, duration_s, &["--fault", spec]);
    let handled = fault(&first.1, kind);
    if handled["ok"] == true {
        return first;
    }
    eprintln!("WARNING: fault {kind} not handled in the first rehearsal ({handled}); running it once more");
    cleanup(&first.2);
    run_hil(name, duration_s, &["--fault", spec])
}

fn fault<'a>(r: &'a Value, kind: &str) -> &'a Value {
    r["faults"]
        .as_array()
        .and_then(|a| a.iter().find(|f| f["kind"] == kind))
        .unwrap_or_else(|| panic!("fault {kind} missing from report: {}", r["faults"]))
}

/// The rehearsal's verdict passed, or its only failure is at most [`HOST_STEAL_MISSES`] steps
/// over the compute budget. These tests are about transport and fault handling with the PD law
/// (a step of about 1 us). On this VM a thread's CPU time can include time the host took the
/// virtual CPU away (a 1 us PD step was once measured at 544 us of CPU time), so a few such
/// "compute" misses say nothing about the law. Compute overruns themselves are tested by
/// `compute_overruns_are_told_apart_from_os_lateness`. Every other FAIL line still fails.
fn assert_passed_but_for_host_steal(code: i32, r: &Value) {
    if code == 0 {
        return;
    }
    let fails: Vec<&str> = r["verdict"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|l| l.as_str())
        .filter(|l| l.starts_with("FAIL"))
        .collect();
    let compute = r["deadline_miss_causes"]["compute_over_budget"]
        .as_u64()
        .unwrap_or(u64::MAX);
    assert!(
        fails.len() == 1
            && fails[0].contains("deadline misses caused by compute time")
            && compute <= HOST_STEAL_MISSES,
        "exit {code}: {}",
        r["verdict"]
    );
    eprintln!(
        "passed but for {compute} compute misses of a 1 us law (host steal): {}",
        fails[0]
    );
}

/// Compute-budget misses of the PD law that a test attributes to the host (see
/// [`assert_passed_but_for_host_steal`]).
const HOST_STEAL_MISSES: u64 = 3;

/// The plant's default hold of missing commands before the safe command.
const HOLD: u64 = shm_bridge::plant::DEFAULT_HOLD_TICKS as u64;

fn timing_sources(out: &Path) -> Vec<u8> {
    let rows = shm_bridge::records::read_timing_csv(&out.join("timing.csv")).expect("timing.csv");
    rows.iter().map(|r| r.source as u8).collect()
}

#[test]
fn bridge_trajectory_equals_in_process_simulation() {
    let _g = lock();
    let args = RigArgs::default();
    let dt = 1e-3;
    let mut clean_run = false;
    // A shared two-core host misses a deadline every few hundred ticks; a miss-free run is
    // sought with one 1 s run, then up to four 0.5 s runs.
    for (attempt, ticks) in [1000u64, 500, 500, 500, 500].into_iter().enumerate() {
        let (code, r, out) = run_hil("equality", ticks as f64 * dt, &[]);
        assert_eq!(r["ticks_run"], ticks, "{r}");
        let bridge = read_trajectory_csv(&out.join("trajectory.csv")).unwrap();
        let rows = ticks as usize + 1;
        assert_eq!(bridge.len(), rows);

        // 1. Against the plain in-process run: equal bit for bit up to the first missing
        //    command, and over the whole run when no deadline was missed.
        let mut rig = build(&args).unwrap();
        let reference = simulate(
            rig.plant.as_mut(),
            rig.law.as_mut(),
            &rig.limits,
            &shm_bridge::model::SafeCommand::Zero,
            dt,
            ticks,
        )
        .unwrap();
        let c = compare(&bridge, &reference);
        assert!(c.bitwise_equal, "attempt {attempt}: {c:?}");
        assert_eq!(r["inprocess"]["bitwise_equal"], true, "{}", r["inprocess"]);

        // 2. Against a replay with the bridge's own command sources: equal over the whole run
        //    even where deadlines were missed (the PD law has no internal state).
        let sources: Vec<CommandSource> = bridge.iter().map(|b| b.source).collect();
        let mut rig = build(&args).unwrap();
        let replayed = replay(
            rig.plant.as_mut(),
            rig.law.as_mut(),
            &rig.limits,
            &shm_bridge::model::SafeCommand::Zero,
            dt,
            &sources,
        )
        .unwrap();
        let full = compare_full(&bridge, &replayed);
        assert!(
            full.bitwise_equal && full.compared_rows == rows,
            "attempt {attempt}: {full:?}"
        );

        if c.all_fresh {
            assert_eq!(c.compared_rows, rows);
            assert_eq!(r["deadline_misses"], 0);
            assert_eq!(code, 0, "{}", r["verdict"]);
            eprintln!("attempt {attempt}: no deadline missed; {rows} states equal bit for bit");
            clean_run = true;
            cleanup(&out);
            break;
        }
        cleanup(&out);
        eprintln!(
            "attempt {attempt}: {} deadline misses (OS: {}), equal up to row {}; retrying for a miss-free run",
            r["deadline_misses"], r["deadline_miss_causes"]["os_wakeup_lateness"], c.compared_rows
        );
        let compute = r["deadline_miss_causes"]["compute_over_budget"].as_u64();
        assert!(
            compute.is_some_and(|c| c <= HOST_STEAL_MISSES),
            "{}",
            r["deadline_miss_details"]
        );
    }
    if !clean_run {
        eprintln!("WARNING: no miss-free run in 5 attempts on this machine; equality was checked up to the first miss and by replay");
    }
}

#[test]
fn controller_killed_plant_holds_then_applies_safe_command_within_two_ticks() {
    let _g = lock();
    let (code, r, out) = run_fault_rehearsal("kill", 1.5, "kill-controller@0.5");
    let f = fault(&r, "kill-controller");
    assert_eq!(f["ok"], true, "{f}");
    let reaction = f["reaction_ticks"].as_u64().unwrap();
    assert!(
        (1 + HOLD..=2 + HOLD).contains(&reaction),
        "reaction {reaction} ticks: {f}"
    );
    assert_eq!(f["plant_kept_simulating"], true);
    assert_eq!(r["ticks_run"], 1500);
    // From the safe tick on, every tick applied the safe command, and the plant kept moving:
    // with zero force the velocities stay constant and the positions drift.
    let safe_tick = f["safe_command_tick"].as_u64().unwrap() as usize;
    let src = timing_sources(&out);
    assert!(src[safe_tick..]
        .iter()
        .all(|&s| s == CommandSource::SafeMissing as u8));
    let traj = read_trajectory_csv(&out.join("trajectory.csv")).unwrap();
    let (a, b) = (&traj[safe_tick], traj.last().unwrap());
    assert_eq!(a.qd, b.qd, "zero force keeps the velocities");
    assert_ne!(a.q, b.q, "the plant kept simulating");
    assert_passed_but_for_host_steal(code, &r);
    cleanup(&out);
}

#[test]
fn controller_stalled_then_continued_resumes() {
    let _g = lock();
    let (code, r, out) = run_fault_rehearsal("stall", 1.5, "stall-controller@0.5:0.3");
    let f = fault(&r, "stall-controller");
    assert_eq!(f["ok"], true, "{f}");
    let reaction = f["reaction_ticks"].as_u64().unwrap();
    assert!(
        (1 + HOLD..=2 + HOLD).contains(&reaction),
        "reaction {reaction} ticks: {f}"
    );
    assert_eq!(f["resumed"], true);
    let resume = f["resume_ticks"].as_u64().unwrap();
    assert!(resume <= 10, "resumed only after {resume} ticks: {f}");
    // About 300 ticks of safe command during the stall, fresh commands again after it.
    let safe_ticks = f["safe_command_ticks"].as_u64().unwrap();
    assert!((250..=350).contains(&safe_ticks), "{f}");
    let src = timing_sources(&out);
    // The hold-then-safe rule: the HOLD ticks before the first safe one held the last command,
    // the one before them was the controller's last answer, and every tick of the stall after
    // them applied the safe command.
    let safe_tick = f["safe_command_tick"].as_u64().unwrap() as usize;
    let h = HOLD as usize;
    assert!(
        src[safe_tick - h..safe_tick]
            .iter()
            .all(|&s| s == CommandSource::Hold as u8),
        "{:?}",
        &src[safe_tick - h - 1..safe_tick + 2]
    );
    assert_eq!(src[safe_tick - h - 1], CommandSource::Fresh as u8);
    assert_eq!(src[safe_tick], CommandSource::SafeMissing as u8);
    let r_held = r["held_commands"].as_u64().unwrap();
    assert!(r_held >= HOLD, "{r_held} held ticks");
    let resume_tick = f["resume_tick"].as_u64().unwrap() as usize;
    let fresh_after = src[resume_tick..].iter().filter(|&&s| s == 0).count();
    assert!(fresh_after as f64 > 0.9 * (src.len() - resume_tick) as f64);
    assert_eq!(f["resumed_controller_pid"], f["controller_pid"]);
    assert_passed_but_for_host_steal(code, &r);
    cleanup(&out);
}

#[test]
fn controller_restarted_resumes() {
    let _g = lock();
    let (code, r, out) = run_fault_rehearsal("restart", 1.5, "restart-controller@0.5:0.2");
    let f = fault(&r, "restart-controller");
    assert_eq!(f["ok"], true, "{f}");
    let reaction = f["reaction_ticks"].as_u64().unwrap();
    assert!(
        (1 + HOLD..=2 + HOLD).contains(&reaction),
        "reaction {reaction} ticks: {f}"
    );
    assert_eq!(f["resumed"], true);
    assert_eq!(f["resumed_controller_pid"], f["restarted_pid"]);
    assert_ne!(f["restarted_pid"], f["controller_pid"]);
    let ms = f["resume_ms"].as_f64().unwrap();
    assert!(ms < 1000.0, "restarted controller took {ms} ms to command");
    assert_eq!(r["controllers"].as_array().unwrap().len(), 2);
    assert_passed_but_for_host_steal(code, &r);
    cleanup(&out);
}

#[test]
fn plant_killed_controller_notices_and_stops_commanding() {
    let _g = lock();
    let (code, r, out) = run_hil(
        "plantkill",
        1.0,
        &["--fault", "kill-plant@0.5", "--lost-exit-ms", "300"],
    );
    let f = fault(&r, "kill-plant");
    assert_eq!(f["detected_by_controller"], true, "{f}");
    let reaction = f["reaction_ticks"].as_u64().unwrap();
    assert!(
        reaction <= 5,
        "controller noticed after {reaction} ticks: {f}"
    );
    assert_eq!(f["stopped_commanding"], true);
    assert_eq!(f["controller_exit"], "plant-lost");
    assert_eq!(r["controllers"][0]["exit"], "exit 3");
    assert_eq!(f["ok"], true);
    assert_passed_but_for_host_steal(code, &r);
    cleanup(&out);
}

#[test]
fn stale_resources_of_a_killed_run_are_cleaned_at_next_start() {
    let _g = lock();
    let name = "stale";
    let (_code, r1, out1) = run_hil(name, 1.0, &["--fault", "kill-all@0.3"]);
    let f = fault(&r1, "kill-all");
    let left = f["stale_nodes_left"].as_u64().unwrap();
    assert!(
        left >= 2,
        "kill -9 of both should leave their nodes behind: {f}"
    );
    let dead: Vec<_> = shm_bridge::transport::nodes_with_prefix(&prefix(name))
        .unwrap()
        .into_iter()
        .filter(|n| n.state == "dead")
        .collect();
    assert_eq!(dead.len(), 2, "{dead:?}");

    // Same prefix again: cleaned at start with no manual step, and the run works.
    let (code, r2, out2) = run_hil(name, 0.5, &[]);
    let c = &r2["stale_cleanup"];
    assert!(c["dead_nodes_with_prefix"].as_u64().unwrap() >= 2, "{c}");
    let names: Vec<&str> = c["removed_names"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|v| v.as_str())
        .collect();
    assert!(
        names.iter().any(|n| n.ends_with("/sms-plant"))
            && names.iter().any(|n| n.ends_with("/sms-flight")),
        "{c}"
    );
    assert_eq!(r2["ticks_run"], 500);
    assert_passed_but_for_host_steal(code, &r2);
    assert!(shm_bridge::transport::nodes_with_prefix(&prefix(name))
        .unwrap()
        .is_empty());
    cleanup(&out1);
    cleanup(&out2);
}

#[test]
fn nonfinite_and_out_of_range_states_are_rejected() {
    let _g = lock();
    let (code, r, out) = run_hil(
        "badstate",
        1.2,
        &[
            "--fault",
            "nan-state@0.3",
            "--fault",
            "inf-state@0.6",
            "--fault",
            "range-state@0.9",
        ],
    );
    for (kind, flag) in [
        ("nan-state", "STATE_NONFINITE"),
        ("inf-state", "STATE_NONFINITE"),
        ("range-state", "STATE_OUT_OF_RANGE"),
    ] {
        let f = fault(&r, kind);
        assert_eq!(f["ok"], true, "{f}");
        assert_eq!(f["reaction_ticks"], 1, "{f}");
        assert_eq!(f["rejected_by_controller"], true);
        // SafeInvalid when the rejection came in time; SafeMissing if the OS delayed it.
        assert!(
            f["applied"] == "SafeInvalid" || f["applied"] == "SafeMissing",
            "{f}"
        );
        let flags: Vec<&str> = f["health_flags"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|v| v.as_str())
            .collect();
        assert!(
            flags.contains(&"COMMAND_INVALID") && flags.contains(&flag),
            "{f}"
        );
    }
    // The law never ran on a bad state, and nothing else was withheld.
    let fl: shm_bridge::records::FlightStats =
        shm_bridge::records::read_json(&out.join("flight-0.json")).unwrap();
    assert_eq!(fl.rejected_states.len(), 3);
    assert_eq!(fl.law_calls + 3, fl.commands_sent);
    let withheld = r["safe_commands"]["withheld_by_controller"]
        .as_u64()
        .unwrap();
    assert!(
        withheld <= 3,
        "only the three rejections withhold a command: {withheld}"
    );
    assert_passed_but_for_host_steal(code, &r);
    cleanup(&out);
}

#[test]
fn two_rehearsals_with_different_prefixes_do_not_cross_talk() {
    let _g = lock();
    let (oa, ob) = (out_dir("sideA"), out_dir("sideB"));
    let mut a = hil_command(
        "sideA",
        &oa,
        1.5,
        &["--kp", "100", "--kd", "20", "--q0-scale", "0.5"],
    )
    .stdout(std::process::Stdio::null())
    .spawn()
    .unwrap();
    let mut b = hil_command(
        "sideB",
        &ob,
        1.5,
        &["--kp=36", "--kd=12", "--q0-scale=-0.3"],
    )
    .stdout(std::process::Stdio::null())
    .spawn()
    .unwrap();
    // A third rehearsal on A's prefix while A runs is refused.
    std::thread::sleep(std::time::Duration::from_millis(700));
    let oc = out_dir("sideC");
    let c = hil_command("sideA", &oc, 0.3, &[]).output().unwrap();
    let ca = a.wait().unwrap();
    let cb = b.wait().unwrap();
    assert_eq!(
        c.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&c.stderr)
    );
    assert!(String::from_utf8_lossy(&c.stderr).contains("in use"));

    let ra: Value =
        serde_json::from_str(&std::fs::read_to_string(oa.join("hil-report.json")).unwrap())
            .unwrap();
    let rb: Value =
        serde_json::from_str(&std::fs::read_to_string(ob.join("hil-report.json")).unwrap())
            .unwrap();
    for (r, code) in [(&ra, ca.code()), (&rb, cb.code())] {
        assert_eq!(r["foreign_commands"], 0, "{r}");
        assert_eq!(r["ticks_run"], 1500);
        assert_eq!(r["inprocess"]["bitwise_equal"], true, "{}", r["inprocess"]);
        assert_passed_but_for_host_steal(code.unwrap_or(-1), r);
    }
    assert_ne!(ra["controllers"][0]["pid"], rb["controllers"][0]["pid"]);
    // Each trajectory is its own closed loop: different gains and initial states end apart.
    let ta = read_trajectory_csv(&oa.join("trajectory.csv")).unwrap();
    let tb = read_trajectory_csv(&ob.join("trajectory.csv")).unwrap();
    assert!(ta[0].q[0] > 0.0 && tb[0].q[0] < 0.0);
    assert!(ta
        .iter()
        .zip(tb.iter())
        .skip(1)
        .all(|(x, y)| x.u[0] != y.u[0] || x.source != CommandSource::Fresh));
    for d in [&oa, &ob, &oc] {
        cleanup(d);
    }
}

#[test]
fn compute_overruns_are_told_apart_from_os_lateness() {
    let _g = lock();
    // Every 250th law step burns 1.5 ms of CPU: three or four misses that are the law's fault
    // (fewer when the controller skipped states, since the law counts its own steps: a loaded
    // host makes it skip some); the rest of the misses, if any, are not.
    let (code, r, out) = run_hil("spike", 1.0, &["--spike-every=250", "--spike-us=1500"]);
    let compute = r["deadline_miss_causes"]["compute_over_budget"]
        .as_u64()
        .unwrap();
    // A compute miss below the spike's 1.5 ms of CPU is the host taking the virtual CPU away
    // (see `assert_passed_but_for_host_steal`): at most HOST_STEAL_MISSES of those.
    let mut steal = 0;
    for d in r["deadline_miss_details"].as_array().unwrap() {
        let cpu = d["compute_cpu_us"].as_f64();
        if d["cause"] == "compute_over_budget" {
            if cpu.unwrap() < 1500.0 {
                steal += 1;
            }
        } else if let Some(cpu) = cpu {
            assert!(cpu < 500.0, "{d}");
        }
    }
    assert!(steal <= HOST_STEAL_MISSES, "{}", r["deadline_miss_details"]);
    let spikes = compute - steal;
    assert!((1..=4).contains(&spikes), "{}", r["deadline_miss_details"]);
    assert_eq!(code, 1, "a compute-caused miss fails the verdict");
    assert!(r["verdict"][0].as_str().unwrap().starts_with("FAIL"));
    cleanup(&out);
}

/// The real pair: the plant-sim plant (ABA + RK4) and the finite-time SDRE controller of the
/// paper's regulation scenario, over the bridge. The controller is armed (cold-started) on the
/// initial state before the clock runs, so the first tick is answered; the trajectory equals the
/// in-process run of the same scenario bit for bit up to the first missed deadline, and equals
/// `sms-sim run`'s own loop (plant_sim::run) there too.
#[test]
fn real_controller_over_the_bridge_equals_in_process_simulation() {
    let _g = lock();
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/paper_regulation.toml"
    );
    // The first tick must be answered for the comparison to say anything; on a loaded shared
    // host a 1 ms deadline is sometimes missed by scheduling alone, so up to three attempts.
    let mut attempt = 0;
    let (r, out) = loop {
        attempt += 1;
        let (_, r, out) = run_hil(
            "real",
            0.5,
            &[scenario, "--law-tasks", "one", "--compute-budget-us", "900"],
        );
        let answered = r["inprocess"]["compared_rows"].as_u64().unwrap_or(0) >= 2;
        if answered || attempt == 3 {
            break (r, out);
        }
        eprintln!("attempt {attempt}: first tick not answered, again");
        cleanup(&out);
    };
    assert_eq!(r["ticks_run"], 500, "{r}");
    assert!(
        r["rig"].as_str().unwrap_or("").contains("paper_regulation"),
        "{}",
        r["rig"]
    );
    assert_eq!(r["inprocess"]["bitwise_equal"], true, "{}", r["inprocess"]);
    assert_eq!(
        r["safe_commands"]["withheld_by_controller"], 0,
        "{}",
        r["safe_commands"]
    );
    let bridge = read_trajectory_csv(&out.join("trajectory.csv")).unwrap();
    let compared = r["inprocess"]["compared_rows"].as_u64().unwrap() as usize;
    assert!(
        compared >= 2,
        "the first tick was not answered: {}",
        r["inprocess"]
    );

    // The same scenario through sms-sim's loop.
    let revolute: Vec<bool> = controller::models::SMS20
        .joints
        .iter()
        .map(|j| j.kind == controller::JointKind::Revolute)
        .collect();
    let mut s = plant_sim::scenario::Scenario::load(Path::new(scenario), &revolute).unwrap();
    s.duration = 0.5;
    let sim = plant_sim::run::run::<20, 40, 80>(&controller::models::SMS20, &s, |_, _| {}).unwrap();
    for (b, p) in bridge.iter().zip(&sim.samples).take(compared) {
        for i in 0..20 {
            assert_eq!(b.q[i], p.q[i], "t = {}: q[{i}]", b.t);
            assert_eq!(b.qd[i], p.qd[i], "t = {}: qd[{i}]", b.t);
        }
    }
    // The controller's margins crossed the process boundary in its health: the plant's smallest
    // is one the in-process controller computed at one of these states, bit for bit, and the
    // observability margin is Table 3's sqrt(1 / 10).
    let stats: shm_bridge::records::PlantStats = serde_json::from_str(
        &std::fs::read_to_string(out.join("plant-stats.json")).expect("plant-stats.json"),
    )
    .expect("plant-stats.json parses");
    let m = stats.smallest_margins.expect("margins in the commands");
    assert_eq!(m.observability, 0.1f64.sqrt());
    let in_process: Vec<f64> = sim
        .samples
        .iter()
        .filter_map(|p| p.health.and_then(|h| h.margins))
        .map(|x| x.controllability)
        .collect();
    // Up to the first missing command (a loaded host misses deadlines) the states, hence the
    // margins, are the in-process ones; after it the plant's minimum, over every tick, is at
    // most the smallest of those compared ticks'.
    let compared_margins: Vec<f64> = sim
        .samples
        .iter()
        .take(compared)
        .filter_map(|p| p.health.and_then(|h| h.margins))
        .map(|x| x.controllability)
        .collect();
    let compared_min = compared_margins
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!(
        in_process.contains(&m.controllability)
            || (m.controllability_tick as usize >= compared
                && m.controllability > 0.0
                && m.controllability <= compared_min),
        "{m:?} neither among the in-process margins nor, after the first missing command \
         (tick {compared}), at most their smallest {compared_min:e}"
    );
    cleanup(&out);
}

/// The host-steal allowance accepts a verdict whose only failure is a few compute misses ...
#[test]
fn host_steal_allowance_accepts_only_a_few_compute_misses() {
    let r = serde_json::json!({
        "verdict": ["FAIL  2 deadline misses caused by compute time over the 500 us budget",
                    "ok    fault stall-controller at 0.5 s: reaction 2 ticks"],
        "deadline_miss_causes": {"compute_over_budget": 2},
    });
    assert_passed_but_for_host_steal(1, &r);
}

/// ... and nothing else: any other FAIL line, or more compute misses, still fails the test.
#[test]
fn host_steal_allowance_rejects_other_failures() {
    let other = serde_json::json!({
        "verdict": ["FAIL  1 deadline misses caused by compute time over the 500 us budget",
                    "FAIL  cross-talk: 3 foreign commands"],
        "deadline_miss_causes": {"compute_over_budget": 1},
    });
    let many = serde_json::json!({
        "verdict": ["FAIL  40 deadline misses caused by compute time over the 500 us budget"],
        "deadline_miss_causes": {"compute_over_budget": 40},
    });
    for r in [other, many] {
        let caught = std::panic::catch_unwind(|| assert_passed_but_for_host_steal(1, &r));
        assert!(caught.is_err(), "accepted {r}");
    }
}
