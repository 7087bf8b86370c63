//! Rehearsals over the real bridge: two processes, iceoryx2 shared memory, 1 kHz.
//!
//! Each test runs `sms-hil` (which starts `sms-plant` and `sms-flight`) for 1 to 1.5 s, with its
//! own service prefix (hence its own iceoryx2 namespace) and output directory, and asserts on the
//! recorded `hil-report.json`. Tests take a lock so that only one rehearsal (or one side-by-side
//! pair) runs at a time: the machine has two cores.
//!
//! Each test asserts what it claims and nothing the host's scheduling decides: a deadline miss
//! may happen at any tick of any run (the host takes the CPU away; the report attributes each),
//! so no test needs a run without one, and no test runs twice to get one. A rule that counts
//! ticks is checked on the ticks the records show, wherever the misses fell.

use serde_json::Value;
use shm_bridge::in_process::{compare, compare_full, replay, simulate};
use shm_bridge::records::{read_trajectory_csv, CommandSource};
use shm_bridge::rig_choice::{build, RigArgs};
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

fn fault<'a>(r: &'a Value, kind: &str) -> &'a Value {
    r["faults"]
        .as_array()
        .and_then(|a| a.iter().find(|f| f["kind"] == kind))
        .unwrap_or_else(|| panic!("fault {kind} missing from report: {}", r["faults"]))
}

/// Every check of the verdict passed, except perhaps the deadline check's compute line. These
/// tests are about transport and fault handling with the PD law (a step of microseconds);
/// whether a miss is the law's compute is the subject of
/// `compute_overruns_are_told_apart_from_os_lateness`. A thread's CPU time also counts the
/// interrupts served on its CPU when the kernel has no IRQ time accounting (the development VM's
/// has none; what that did to a PD step is in `docs/performance.md`, "HIL rig tests on a shared
/// host"), so the rule "CPU time over the budget is compute" can charge a PD step with the host's
/// work; that says nothing about faults or transport. Every other FAIL line fails the test.
fn assert_passed_but_for_compute(code: i32, r: &Value) {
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
    assert!(
        code == 1
            && fails.len() == 1
            && fails[0].contains("deadline misses caused by compute time"),
        "exit {code}: {}",
        r["verdict"]
    );
    eprintln!(
        "passed but for the compute line ({}, of the PD law): {}",
        r["deadline_miss_details"], fails[0]
    );
}

/// The plant's default hold of missing commands before the safe command.
const HOLD: u64 = shm_bridge::plant::DEFAULT_HOLD_TICKS as u64;

fn timing_sources(out: &Path) -> Vec<CommandSource> {
    let rows = shm_bridge::records::read_timing_csv(&out.join("timing.csv")).expect("timing.csv");
    rows.iter().map(|r| r.source).collect()
}

/// The plant's rule for missing answers, on the ticks the run recorded (row k of timing.csv is
/// tick k): the safe command at `safe_tick` follows the controller's last answer by exactly
/// HOLD held ticks, then safe ones, whenever the answers stopped (at the fault, or earlier when
/// the host had already kept the controller from answering).
fn assert_hold_then_safe(src: &[CommandSource], safe_tick: usize) {
    let last_answer = src[..safe_tick]
        .iter()
        .rposition(|&s| s == CommandSource::Fresh)
        .expect("an answer before the safe command");
    let h = HOLD as usize;
    let shown = &src[last_answer..(safe_tick + 2).min(src.len())];
    assert!(
        src[last_answer + 1..=last_answer + h]
            .iter()
            .all(|&s| s == CommandSource::Hold),
        "held ticks after the last answer at tick {last_answer}: {shown:?}"
    );
    assert!(
        src[last_answer + h + 1..=safe_tick]
            .iter()
            .all(|&s| s == CommandSource::SafeMissing),
        "safe ticks after the held ones: {shown:?}"
    );
}

/// A controller fault's reaction: within the limit the report states (2 + HOLD ticks after the
/// signal), by the plant's rule.
fn assert_reaction(f: &Value, src: &[CommandSource]) {
    assert_eq!(f["ok"], true, "{f}");
    let reaction = f["reaction_ticks"].as_u64().unwrap();
    assert_eq!(f["reaction_limit_ticks"], 2 + HOLD, "{f}");
    assert!(reaction <= 2 + HOLD, "reaction {reaction} ticks: {f}");
    assert_hold_then_safe(src, f["safe_command_tick"].as_u64().unwrap() as usize);
}

/// The bridge's trajectory is the in-process one: bit for bit up to the first missing command
/// (after it the two runs legitimately differ), and bit for bit over the whole run against the
/// in-process replay of the bridge's own schedule (`sim::replay`: the same held and safe
/// commands where the bridge had them). With no miss the two comparisons are the same one
/// (`in_process::tests::replay_of_an_all_fresh_schedule_is_the_plain_run`).
#[test]
fn bridge_trajectory_equals_in_process_simulation() {
    let _g = lock();
    let args = RigArgs::default();
    let (dt, ticks) = (1e-3, 1000u64);
    let (code, r, out) = run_hil("equality", ticks as f64 * dt, &[]);
    assert_eq!(r["ticks_run"], ticks, "{r}");
    let bridge = read_trajectory_csv(&out.join("trajectory.csv")).unwrap();
    let rows = ticks as usize + 1;
    assert_eq!(bridge.len(), rows);

    let mut rig = build(&args).unwrap();
    let reference = simulate(
        rig.plant.as_mut(),
        rig.law.as_mut(),
        &rig.limits,
        &shm_bridge::laws::seams::SafeCommand::Zero,
        dt,
        ticks,
    )
    .unwrap();
    let c = compare(&bridge, &reference);
    assert!(c.bitwise_equal, "{c:?}");
    assert_eq!(r["inprocess"]["bitwise_equal"], true, "{}", r["inprocess"]);
    assert_eq!(c.all_fresh, r["deadline_misses"] == 0, "{c:?}");

    let sources: Vec<CommandSource> = bridge.iter().map(|b| b.source).collect();
    let fl: shm_bridge::records::FlightStats =
        shm_bridge::records::read_json(&out.join("flight-0.json")).unwrap();
    let mut rig = build(&args).unwrap();
    let replayed = replay(
        rig.plant.as_mut(),
        rig.law.as_mut(),
        &rig.limits,
        &shm_bridge::laws::seams::SafeCommand::Zero,
        dt,
        &sources,
        &fl.skipped_seqs,
    )
    .unwrap();
    let full = compare_full(&bridge, &replayed);
    assert!(full.bitwise_equal && full.compared_rows == rows, "{full:?}");
    eprintln!(
        "{} deadline misses; equal to the plain run up to row {}, to the replay over all {rows}",
        r["deadline_misses"], c.compared_rows
    );
    assert_passed_but_for_compute(code, &r);
    cleanup(&out);
}

#[test]
fn controller_killed_plant_holds_then_applies_safe_command_within_two_ticks() {
    let _g = lock();
    let (code, r, out) = run_hil("kill", 1.5, &["--fault", "kill-controller@0.5"]);
    let f = fault(&r, "kill-controller");
    let src = timing_sources(&out);
    assert_reaction(f, &src);
    assert_eq!(f["plant_kept_simulating"], true);
    assert_eq!(r["ticks_run"], 1500);
    // From the safe tick on, every tick applied the safe command, and the plant kept moving:
    // with zero force the velocities stay constant and the positions drift.
    let safe_tick = f["safe_command_tick"].as_u64().unwrap() as usize;
    assert!(src[safe_tick..]
        .iter()
        .all(|&s| s == CommandSource::SafeMissing));
    let traj = read_trajectory_csv(&out.join("trajectory.csv")).unwrap();
    let (a, b) = (&traj[safe_tick], traj.last().unwrap());
    assert_eq!(a.qd, b.qd, "zero force keeps the velocities");
    assert_ne!(a.q, b.q, "the plant kept simulating");
    assert_passed_but_for_compute(code, &r);
    cleanup(&out);
}

#[test]
fn controller_stalled_then_continued_resumes() {
    let _g = lock();
    let (code, r, out) = run_hil("stall", 1.5, &["--fault", "stall-controller@0.5:0.3"]);
    let f = fault(&r, "stall-controller");
    let src = timing_sources(&out);
    assert_reaction(f, &src);
    assert_eq!(f["resumed"], true);
    let resume = f["resume_ticks"].as_u64().unwrap();
    assert!(resume <= 10, "resumed only after {resume} ticks: {f}");
    // Every tick from the reaction to the stalled controller's first answer after SIGCONT
    // applied the safe command, and the report counts them (about 300: the stall's length
    // depends on when the host ran sms-hil to send SIGSTOP and SIGCONT, so no number here).
    let safe_tick = f["safe_command_tick"].as_u64().unwrap() as usize;
    let resume_tick = f["resume_tick"].as_u64().unwrap() as usize;
    assert!(src[safe_tick..resume_tick]
        .iter()
        .all(|&s| s == CommandSource::SafeMissing));
    let safe_ticks = f["safe_command_ticks"].as_u64().unwrap() as usize;
    assert!(
        safe_ticks > 0 && safe_ticks <= resume_tick - safe_tick,
        "{f}"
    );
    assert_eq!(src[resume_tick], CommandSource::Fresh);
    assert_eq!(f["resumed_controller_pid"], f["controller_pid"]);
    assert!(r["held_commands"].as_u64().unwrap() >= HOLD, "{r}");
    assert_passed_but_for_compute(code, &r);
    cleanup(&out);
}

/// The restarted controller takes over: its answers are applied (the time it takes to start
/// is the host's, and is reported, not asserted).
#[test]
fn controller_restarted_resumes() {
    let _g = lock();
    let (code, r, out) = run_hil("restart", 1.5, &["--fault", "restart-controller@0.5:0.2"]);
    let f = fault(&r, "restart-controller");
    assert_reaction(f, &timing_sources(&out));
    assert_eq!(f["resumed"], true);
    assert_eq!(f["resumed_controller_pid"], f["restarted_pid"]);
    assert_ne!(f["restarted_pid"], f["controller_pid"]);
    eprintln!(
        "the restarted controller answered {} ms after its start",
        f["resume_ms"]
    );
    assert_eq!(r["controllers"].as_array().unwrap().len(), 2);
    assert_passed_but_for_compute(code, &r);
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
    // Within the timeout + 2 periods of the signal, but for the time the host kept the
    // controller off its CPU (its self-observed stalls, reported): the report's `ok`.
    let reaction_ms = f["reaction_ms"].as_f64().unwrap();
    let stalled_ms = f["controller_stalled_ms"].as_f64().unwrap();
    assert!(
        reaction_ms - stalled_ms <= 5.0,
        "controller noticed after {reaction_ms} ms, {stalled_ms} ms of it not run: {f}"
    );
    // The controller's own rule: lost after 3 periods without a state, never sooner.
    let silent = f["periods_since_last_state"].as_f64().unwrap();
    assert!(silent >= 3.0, "{f}");
    assert_eq!(f["stopped_commanding"], true);
    assert_eq!(f["controller_exit"], "plant-lost");
    assert_eq!(r["controllers"][0]["exit"], "exit 3");
    assert_eq!(f["ok"], true);
    assert_passed_but_for_compute(code, &r);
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
    assert_passed_but_for_compute(code, &r2);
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
        // SafeInvalid when the rejection came in time; when the host delayed it, the plant's
        // rule for a missing answer: the last valid command held (from the state before), or
        // the safe one. Never a command computed from the bad state.
        assert!(
            ["SafeInvalid", "Hold", "SafeMissing"].contains(&f["applied"].as_str().unwrap()),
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
    assert_passed_but_for_compute(code, &r);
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
    // A third rehearsal on A's prefix while A runs is refused: started once A's nodes are
    // alive (however long the host takes to start A), well before A's 1.5 s end.
    let started = std::time::Instant::now();
    while shm_bridge::transport::alive_nodes_with_prefix(&prefix("sideA"))
        .unwrap()
        .len()
        < 2
    {
        assert!(
            started.elapsed().as_secs() < 30,
            "rehearsal A did not start"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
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
        assert_passed_but_for_compute(code.unwrap_or(-1), r);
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

/// Every 250th law step burns 1.5 ms of CPU and says so in its health (`model::SPIKED`): each
/// such answer misses its deadline and is attributed to compute; a miss of any other answer is
/// attributed by its own evidence (the host may delay or charge any step), and the verdict
/// fails on the spikes.
#[test]
fn compute_overruns_are_told_apart_from_os_lateness() {
    let _g = lock();
    let (code, r, out) = run_hil("spike", 1.0, &["--spike-every=250", "--spike-us=1500"]);
    let stats: shm_bridge::records::PlantStats =
        shm_bridge::records::read_json(&out.join("plant-stats.json")).unwrap();
    let spiked = |h: u32| h & shm_bridge::laws::demo::SPIKED != 0;
    // Spikes at law steps 250, 500, 750 (1000 answers the last state, after which the plant
    // stops listening); fewer if the host made the controller skip states.
    let spikes: Vec<u64> = stats
        .late_commands
        .iter()
        .filter(|l| spiked(l.health))
        .map(|l| l.seq_echo)
        .collect();
    assert!((1..=4).contains(&spikes.len()), "{:?}", stats.late_commands);
    for l in stats.late_commands.iter().filter(|l| spiked(l.health)) {
        assert!(l.compute_cpu_ns >= 1_500_000, "{l:?}");
    }
    let details = r["deadline_miss_details"].as_array().unwrap();
    for d in details {
        let answered = d["compute_cpu_us"].as_f64();
        let spike = spikes.contains(&(d["tick"].as_u64().unwrap() - 1));
        let compute = d["cause"] == "compute_over_budget";
        // A spike's miss is compute; any miss is compute exactly when its answer's CPU time is
        // over the budget (the report's rule, on the evidence it shows).
        assert!(!spike || compute, "{d}");
        assert_eq!(compute, answered.is_some_and(|c| c > 500.0), "{d}");
    }
    let compute = r["deadline_miss_causes"]["compute_over_budget"]
        .as_u64()
        .unwrap();
    assert!(
        compute >= spikes.len() as u64,
        "{}",
        r["deadline_miss_causes"]
    );
    assert_eq!(code, 1, "a compute-caused miss fails the verdict");
    assert!(r["verdict"][0].as_str().unwrap().starts_with("FAIL"));
    cleanup(&out);
}

/// The real pair: the plant-sim plant (ABA + RK4) and the finite-time SDRE controller of the
/// paper's regulation scenario, over the bridge. The controller is armed (cold-started) on the
/// initial state before the clock runs. Three equalities, bit for bit, none needing a run
/// without a missed deadline: the bridge's trajectory and the in-process replay of its own
/// schedule, over the whole run (the law steps every state the controller took, as over the
/// bridge, so its warm starts evolve alike); the bridge and the in-process run up to the first
/// missing command; the in-process run and `sms-sim run`'s own loop (`plant_sim::run`), over
/// the whole run.
#[test]
fn real_controller_over_the_bridge_equals_in_process_simulation() {
    let _g = lock();
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/paper_regulation.toml"
    );
    let (dt, ticks) = (1e-3, 500u64);
    let (_, r, out) = run_hil(
        "real",
        ticks as f64 * dt,
        &[scenario, "--law-tasks", "one", "--compute-budget-us", "900"],
    );
    assert_eq!(r["ticks_run"], ticks, "{r}");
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
    let args = RigArgs {
        scenario: Some(scenario.into()),
        law_tasks: shm_bridge::records::LawTasks::One,
        ..RigArgs::default()
    };
    let fl: shm_bridge::records::FlightStats =
        shm_bridge::records::read_json(&out.join("flight-0.json")).unwrap();
    let sources: Vec<CommandSource> = bridge.iter().map(|b| b.source).collect();
    let mut rig = build(&args).unwrap();
    let replayed = replay(
        rig.plant.as_mut(),
        rig.law.as_mut(),
        &rig.limits,
        &shm_bridge::laws::seams::SafeCommand::Zero,
        dt,
        &sources,
        &fl.skipped_seqs,
    )
    .unwrap();
    let full = compare_full(&bridge, &replayed);
    assert!(
        full.bitwise_equal && full.compared_rows == ticks as usize + 1,
        "{full:?}"
    );
    eprintln!(
        "{} deadline misses; equal to the in-process run up to row {compared}, to the replay over all",
        r["deadline_misses"]
    );

    // The in-process run and the same scenario through sms-sim's loop.
    let mut rig = build(&args).unwrap();
    let in_process = simulate(
        rig.plant.as_mut(),
        rig.law.as_mut(),
        &rig.limits,
        &shm_bridge::laws::seams::SafeCommand::Zero,
        dt,
        ticks,
    )
    .unwrap();
    let revolute: Vec<bool> = controller::models::SMS20
        .joints
        .iter()
        .map(|j| j.kind == controller::JointKind::Revolute)
        .collect();
    let mut s = plant_sim::scenario::Scenario::load(Path::new(scenario), &revolute).unwrap();
    s.duration = ticks as f64 * dt;
    let sim = plant_sim::run::run::<20, 40, 80>(&controller::models::SMS20, &s, |_, _| {}).unwrap();
    // sms-sim samples the states that a command follows; the last state is its final_q.
    assert_eq!(in_process.len(), sim.samples.len() + 1);
    let last = in_process.last().unwrap();
    let states = sim
        .samples
        .iter()
        .map(|p| (p.q, p.qd))
        .chain([(sim.final_q, sim.final_qd)]);
    for (b, (q, qd)) in in_process.iter().zip(states) {
        for i in 0..20 {
            assert_eq!(b.q[i].to_bits(), q[i].to_bits(), "t = {}: q[{i}]", b.t);
            assert_eq!(b.qd[i].to_bits(), qd[i].to_bits(), "t = {}: qd[{i}]", b.t);
        }
    }
    assert_eq!(last.t, ticks as f64 * dt);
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

/// The allowance accepts a verdict whose only failure is the compute line ...
#[test]
fn compute_allowance_accepts_only_the_compute_line() {
    let r = serde_json::json!({
        "verdict": ["FAIL  2 deadline misses caused by compute time over the 500 us budget",
                    "ok    fault stall-controller at 0.5 s: reaction 2 ticks"],
        "deadline_miss_causes": {"compute_over_budget": 2},
    });
    assert_passed_but_for_compute(1, &r);
}

/// ... and nothing else: any other FAIL line, or an exit code other than a failed check's,
/// still fails the test.
#[test]
fn compute_allowance_rejects_other_failures() {
    let other = serde_json::json!({
        "verdict": ["FAIL  1 deadline misses caused by compute time over the 500 us budget",
                    "FAIL  cross-talk: 3 foreign commands"],
    });
    let fault = serde_json::json!({
        "verdict": ["ok    no deadline miss caused by compute time (budget 500 us)",
                    "FAIL  fault kill-controller at 0.5 s: reaction 6 ticks"],
    });
    let compute_only = serde_json::json!({
        "verdict": ["FAIL  1 deadline misses caused by compute time over the 500 us budget"],
    });
    for (code, r) in [(1, other), (1, fault), (2, compute_only)] {
        let caught = std::panic::catch_unwind(|| assert_passed_but_for_compute(code, &r));
        assert!(caught.is_err(), "accepted exit {code} with {r}");
    }
}
