//! Closed-loop regression of the paper's regulation (section 5.2) through the `sms-sim run`
//! command, end to end: scenario file -> controller + plant -> summary.json, trajectory.csv, PNG.
//!
//! Every scenario runs at most once per test binary (a 10 s run is 10,000 control steps): each
//! outcome is shared through a `OnceLock`. Run with `cargo test --release -p plant-sim`.
//!
//! Final errors are q(10 s) - q_ref, compared in the paper's units: m for the base position, deg
//! for the base attitude and the arm joints.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const BIN: &str = env!("CARGO_BIN_EXE_sms-sim");

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("scenarios")
        .join(format!("{name}.toml"))
}

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("closed_loop")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.parent().unwrap()).unwrap();
    d
}

/// What `sms-sim run` left behind.
struct Outcome {
    dir: PathBuf,
    output: Output,
    summary: Value,
}

impl Outcome {
    fn stdout(&self) -> String {
        String::from_utf8_lossy(&self.output.stdout).into_owned()
    }
    fn joints(&self) -> Vec<String> {
        self.summary["joints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect()
    }
    /// Final error of each joint in the paper's units (m or deg).
    fn errors(&self) -> Vec<(String, f64)> {
        self.joints()
            .into_iter()
            .map(|n| {
                let v = self.summary["final_error"][&n].as_f64().unwrap();
                let v = if self.summary["units"][&n] == "rad" {
                    v.to_degrees()
                } else {
                    v
                };
                (n, v)
            })
            .collect()
    }
    /// Largest |final error| of each joint group: base position (m), base attitude, right arm,
    /// left arm (deg).
    fn group_max(&self) -> [(&'static str, f64); 4] {
        let e = self.errors();
        let m = |range: std::ops::Range<usize>| {
            e[range].iter().fold(0.0f64, |a, (_, v)| a.max(v.abs()))
        };
        [
            ("base position", m(0..3)),
            ("base attitude", m(3..6)),
            ("right arm", m(6..13)),
            ("left arm", m(13..20)),
        ]
    }
}

fn run_once(name: &str) -> Outcome {
    let dir = scratch(name);
    let output = Command::new(BIN)
        .arg("run")
        .arg(scenario(name))
        .arg("--out")
        .arg(&dir)
        .arg("--quiet")
        .output()
        .expect("sms-sim runs");
    assert!(
        output.status.success(),
        "sms-sim run {name}: status {:?}\nstdout:\n{}\nstderr:\n{}",
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json written");
    let summary: Value = serde_json::from_str(&text).expect("summary.json parses");
    println!("{name}:\n{}", String::from_utf8_lossy(&output.stdout));
    Outcome {
        dir,
        output,
        summary,
    }
}

fn f20() -> &'static Outcome {
    static CELL: OnceLock<Outcome> = OnceLock::new();
    CELL.get_or_init(|| run_once("paper_regulation"))
}
fn f100() -> &'static Outcome {
    static CELL: OnceLock<Outcome> = OnceLock::new();
    CELL.get_or_init(|| run_once("paper_regulation_f100"))
}
fn lqr() -> &'static Outcome {
    static CELL: OnceLock<Outcome> = OnceLock::new();
    CELL.get_or_init(|| run_once("lqr_comparison"))
}
fn depleted_fuel() -> &'static Outcome {
    static CELL: OnceLock<Outcome> = OnceLock::new();
    CELL.get_or_init(|| run_once("depleted_fuel"))
}
fn model_mismatch() -> &'static Outcome {
    static CELL: OnceLock<Outcome> = OnceLock::new();
    CELL.get_or_init(|| run_once("model_mismatch"))
}
fn open_loop_fl() -> &'static Outcome {
    static CELL: OnceLock<Outcome> = OnceLock::new();
    CELL.get_or_init(|| run_once("open_loop_fl"))
}

/// Regression bound of a joint: twice the magnitude observed when the test was written, and no
/// tighter than a floor per group (so that a tiny observed error does not make a brittle bound):
/// 1 mm base position, 0.005 deg base attitude, 0.002 deg arm joints.
fn bound(index: usize, observed: f64) -> f64 {
    let floor = match index {
        0..=2 => 1e-3,
        3..=5 => 5e-3,
        _ => 2e-3,
    };
    (2.0 * observed.abs()).max(floor)
}

fn check_regression(o: &Outcome, observed: &[f64; 20]) {
    let mut bad = Vec::new();
    for (i, ((name, e), obs)) in o.errors().iter().zip(observed).enumerate() {
        let b = bound(i, *obs);
        println!("{name:10} {e:+.5} (observed {obs:+.5}, bound {b:.5})");
        // (NaN fails too.)
        if e.abs() > b || e.is_nan() {
            bad.push(format!(
                "{name}: |{e:+.5}| > {b:.5} (observed {obs:+.5} when the test was written)"
            ));
        }
    }
    assert!(
        bad.is_empty(),
        "final errors out of their regression bounds:\n{}",
        bad.join("\n")
    );
}

/// Paper's weights as printed (Table 3, F = 20 Q). Observed final errors at t = 10 s
/// (m for base q1..q3, deg otherwise):
/// base   +0.02109 -0.00085 +0.02409 | -0.15706 -0.34835 +0.02859
/// right  -0.07322 -0.00054 -0.00441 -0.03928 -0.00126 -0.00013 -0.00168
/// left   -0.08861 +0.02344 +0.01381 -0.04306 +0.00360 +0.00013 -0.00162
/// The base ends about 2 cm past its target in x and z, still moving: with F = 20 Q the
/// finite-horizon LQ solution of an almost free 906 kg double integrator does not stop on it
/// (the F = 100 Q test below does).
const OBSERVED_F20: [f64; 20] = [
    0.02109, -0.00085, 0.02409, -0.15706, -0.34835, 0.02859, //
    -0.07322, -0.00054, -0.00441, -0.03928, -0.00126, -0.00013, -0.00168, //
    -0.08861, 0.02344, 0.01381, -0.04306, 0.00360, 0.00013, -0.00162,
];

/// Terminal weight F = 100 Q. Observed final errors at t = 10 s:
/// base   +0.00338 -0.00003 +0.00432 | -0.02529 -0.06261 -0.00265
/// right  -0.01197 -0.00132 -0.00120 -0.00621 -0.00034 -0.00002 -0.00025
/// left   -0.01649 +0.00306 +0.00206 -0.00828 +0.00054 +0.00003 -0.00033
const OBSERVED_F100: [f64; 20] = [
    0.00338, -0.00003, 0.00432, -0.02529, -0.06261, -0.00265, //
    -0.01197, -0.00132, -0.00120, -0.00621, -0.00034, -0.00002, -0.00025, //
    -0.01649, 0.00306, 0.00206, -0.00828, 0.00054, 0.00003, -0.00033,
];

#[test]
fn regulation_with_the_printed_weights_f20q_stays_within_its_regression_bounds() {
    let o = f20();
    check_regression(o, &OBSERVED_F20);
    assert_eq!(o.summary["health"]["safe_steps"], 0);
}

#[test]
fn regulation_with_f100q_stays_within_its_regression_bounds() {
    let o = f100();
    check_regression(o, &OBSERVED_F100);
    assert_eq!(o.summary["health"]["safe_steps"], 0);
}

/// Table B.4's magnitudes: arm joints within 0.03 deg (the table's largest is 0.029 deg), base
/// position within 5 mm, base attitude within 0.1 deg.
#[test]
fn regulation_with_f100q_reaches_the_magnitudes_of_table_b4() {
    let [(_, pos), (_, att), (_, right), (_, left)] = f100().group_max();
    println!("F = 100 Q: base position {pos:.5} m, attitude {att:.5} deg, right arm {right:.5} deg, left arm {left:.5} deg");
    assert!(
        right <= 0.03,
        "right arm: max |error| {right:.5} deg > 0.03 deg"
    );
    assert!(
        left <= 0.03,
        "left arm: max |error| {left:.5} deg > 0.03 deg"
    );
    assert!(pos <= 5e-3, "base position: max |error| {pos:.5} m > 5 mm");
    assert!(
        att <= 0.1,
        "base attitude: max |error| {att:.5} deg > 0.1 deg"
    );
}

/// Section 5.3: the SDRE ends closer to the target than the LQR (A, B frozen at x0, same Q, R)
/// in every joint group, with the printed weights and with F = 100 Q. Observed group maxima
/// (m / deg): LQR 0.0312 / 1.236 / 1.470 / 1.669; F = 20 Q 0.0241 / 0.348 / 0.073 / 0.089;
/// F = 100 Q 0.0043 / 0.063 / 0.012 / 0.016.
#[test]
fn sdre_ends_closer_to_the_target_than_lqr_in_every_joint_group() {
    let l = lqr().group_max();
    for (label, sdre) in [("F = 20 Q", f20()), ("F = 100 Q", f100())] {
        for ((group, s), (_, q)) in sdre.group_max().iter().zip(&l) {
            println!("{group:14} SDRE {label}: {s:.5}  LQR: {q:.5}");
            assert!(
                s < q,
                "{group}: SDRE ({label}) max |error| {s:.5} is not below the LQR's {q:.5}"
            );
        }
    }
}

#[test]
fn a_run_leaves_parseable_outputs() {
    let o = f20();
    let s = &o.summary;
    assert_eq!(
        s["scenario"],
        "Finite-time SDRE regulation, Table 3 weights (F = 20 Q)"
    );
    let joints = o.joints();
    assert_eq!(joints.len(), 20);
    assert_eq!(joints[0], "base_px");
    for field in ["final_error", "max_abs_u", "final_rate", "target", "units"] {
        for j in &joints {
            assert!(!s[field][j].is_null(), "summary.json: {field}.{j} missing");
        }
    }
    for p in ["p50", "p99", "max"] {
        let v = s["step_time_us"][p].as_f64().unwrap_or(f64::NAN);
        assert!(v.is_finite() && v > 0.0, "step_time_us.{p} = {v}");
    }
    let h = &s["health"];
    for f in ["cold_steps", "fallbacks", "safe_steps", "steps"] {
        assert!(h[f].is_u64(), "health.{f} missing");
    }
    assert_eq!(h["steps"], 10_000);
    let res = h["max_care_residual"].as_f64().unwrap();
    assert!(res > 0.0 && res <= 1e-8, "max CARE residual {res}");
    assert_eq!(s["completed"], true);
    assert!(s["failure"].is_null());
    assert_eq!(s["paper_table"], "B.4");
    assert!(s["max_abs_u"]["base_pz"].as_f64().unwrap() > 1.0);

    // trajectory.csv: t, q, qd, u, qdd of 20 joints, 14 health columns (10 of the regulator,
    // the gain's source and age, the schedule's P and L), 6 of the margins; one row per period.
    let csv = std::fs::read_to_string(o.dir.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 1 + 4 * 20 + 14 + 6, "header: {header:?}");
    assert_eq!(header[0], "t");
    assert_eq!(header[1], "q_base_px");
    assert!(
        header.contains(&"u_l_joint7")
            && header.contains(&"mode")
            && header.contains(&"care_path")
            && header.contains(&"step_us")
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 10_000);
    for (k, r) in rows.iter().enumerate().step_by(997) {
        let f: Vec<&str> = r.split(',').collect();
        assert_eq!(f.len(), header.len(), "row {k}");
        for (c, v) in f.iter().enumerate().take(81) {
            assert!(
                v.parse::<f64>().map(f64::is_finite).unwrap_or(false),
                "row {k} column {}: '{v}'",
                header[c]
            );
        }
    }
    let mode = header.iter().position(|h| *h == "mode").unwrap();
    assert_eq!(rows[0].split(',').nth(mode), Some("finite_time"));
    // The per-tick law: each tick's own gain (age 0), P = 1, L = 0, in the CSV and the summary.
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for r in rows.iter().step_by(997) {
        let f: Vec<&str> = r.split(',').collect();
        let gain = [
            "gain_source",
            "gain_age_ticks",
            "gain_period_ticks",
            "gain_latency_ticks",
        ]
        .map(|n| f[col(n)]);
        assert_eq!(gain, ["fresh", "0", "1", "0"]);
    }
    let g = &s["gain"];
    assert_eq!(g["schedule"], "per_tick");
    assert_eq!(
        (g["period_ticks"].as_u64(), g["latency_ticks"].as_u64()),
        (Some(1), Some(0))
    );
    assert_eq!(g["gain_age_ticks"]["max"].as_f64(), Some(0.0));
    assert_eq!(g["fresh_steps"], 10_000);

    for png in ["positions.png", "rates.png", "forces.png"] {
        let bytes = std::fs::read(o.dir.join(png)).unwrap_or_default();
        assert!(
            bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG"),
            "{png}: {} bytes",
            bytes.len()
        );
    }
    let report = std::fs::read_to_string(o.dir.join("report.md")).unwrap();
    assert!(report.contains("| base_px | m |"), "{report}");

    // The terminal table: each joint beside the paper's Table B.4.
    let out = o.stdout();
    assert!(out.contains("paper B.4"), "{out}");
    assert!(
        out.lines()
            .any(|l| l.starts_with("r_joint2") && l.contains("-0.0290")),
        "{out}"
    );
}

/// The paper's section 4.1 check in a run's outputs: summary.json's `margins` (smallest PBH
/// margins with their step and time, ranks full and unchanged, the tolerance stated, the
/// controller's own margins), the six CSV columns (their minima are the summary's, read back
/// by the CSV reader), `margins.png`; the LQR law reports no controller margins and the
/// open-loop test no margins at all.
#[test]
fn a_run_reports_its_controllability_and_observability_margins() {
    use plant_sim::output::csv::Trajectory;
    use plant_sim::output::joints::Joints;
    let o = f20();
    let m = &o.summary["margins"];
    assert_eq!(m["steps_checked"], 10_000);
    assert_eq!(m["failed_steps"], 0);
    assert!(m["rank_tolerance"].as_str().unwrap().contains("eps"));
    let tr = Trajectory::read_csv(
        &o.dir.join("trajectory.csv"),
        &Joints::from_model(&controller::models::SMS20),
        Vec::new(),
    )
    .unwrap();
    let min_of = |v: &[Option<f64>]| v.iter().flatten().copied().fold(f64::INFINITY, f64::min);
    let series = [
        ("controllability", &tr.margins.pbh_controllability),
        ("observability", &tr.margins.pbh_observability),
    ];
    for (name, col) in series {
        let p = &m[name];
        assert_eq!(p["rank_changed"], false, "{name}: {p}");
        assert_eq!(
            (p["min_rank"].as_u64(), p["states"].as_u64()),
            (Some(40), Some(40))
        );
        let (min, step) = (
            p["min_margin"].as_f64().unwrap(),
            p["step"].as_u64().unwrap(),
        );
        assert!(min > 0.0 && min <= 1.0, "{name}: {p}");
        assert_eq!(p["t"].as_f64().unwrap(), tr.t[step as usize]);
        assert_eq!(col[step as usize], Some(min));
        assert_eq!(min_of(col), min, "{name}: CSV minimum");
    }
    assert!(tr
        .margins
        .pbh_rank_controllability
        .iter()
        .all(|r| *r == Some(40.0)));
    // The controller's margins: the Gramian's in (0, 1], Table 3's weights 1 to 10 for
    // observability, and that is below the PBH observability margin (its lower bound when
    // ||[A; Q^1/2]|| = ||Q^1/2||, as here: A is small against sqrt(10)).
    let c = m["controller_controllability"]["value"].as_f64().unwrap();
    assert!(c > 0.0 && c <= 1.0);
    assert_eq!(min_of(&tr.margins.controller_controllability), c);
    let obs = m["controller_observability"]["value"].as_f64().unwrap();
    assert_eq!(obs, 0.1f64.sqrt());
    assert!(obs <= m["observability"]["min_margin"].as_f64().unwrap());
    let png = std::fs::read(o.dir.join("margins.png")).unwrap_or_default();
    assert!(png.len() > 10_000 && png.starts_with(b"\x89PNG"));
    assert!(o.stdout().contains("margins (PBH, 10000 steps)"));

    let l = &lqr().summary["margins"];
    assert!(l["controller_controllability"].is_null(), "{l}");
    assert_eq!(l["controllability"]["rank_changed"], false);
    assert!(open_loop_fl().summary["margins"].is_null());
}

#[test]
fn compare_overlays_two_runs_in_one_table() {
    let (a, b) = (f20(), lqr());
    let dir = scratch("compare_sdre_lqr");
    let out = Command::new(BIN)
        .arg("compare")
        .arg(&a.dir)
        .arg(&b.dir)
        .arg("--out")
        .arg(&dir)
        .arg("--labels")
        .arg("SDRE,LQR")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let header = stdout
        .lines()
        .find(|l| l.starts_with("joint"))
        .unwrap_or_default();
    for col in ["SDRE", "LQR", "paper B.4", "paper B.6"] {
        assert!(header.contains(col), "no column {col}: {stdout}");
    }
    for png in [
        "compare_positions.png",
        "compare_rates.png",
        "compare_forces.png",
    ] {
        let len = std::fs::metadata(dir.join(png))
            .map(|m| m.len())
            .unwrap_or(0);
        assert!(len > 10_000, "{png}: {len} bytes");
    }
}

/// Bad input: one error line naming the file and the field, exit status 2, no output directory.
#[test]
fn a_scenario_with_a_bad_field_fails_naming_it() {
    let good = std::fs::read_to_string(scenario("paper_regulation")).unwrap();
    let cases = [
        (
            "bad_weight",
            good.replace("r = \"[1e-3; 6, 10; 14]\"", "r = \"[1e-3; 6, 10; 13]\""),
            "controller.r",
        ),
        (
            "bad_duration",
            good.replace("duration = 10.0", "duration = -1.0"),
            "duration",
        ),
        (
            "misspelt_key",
            good.replace("tf = 10.0", "t_final = 10.0"),
            "t_final",
        ),
        (
            "bad_gain_period",
            good.replace("coriolis = ", "gain_period_ticks = 0\ncoriolis = "),
            "controller.gain_period_ticks = 0",
        ),
        (
            "bad_target",
            good.replace(
                "-60, 25, -10, -45, 15, -25, 0]",
                "-60, 25, -10, -45, 15, -25]",
            ),
            "target.q",
        ),
    ];
    for (name, text, field) in cases {
        assert_ne!(text, good, "{name}: the edit did not apply");
        let file = scratch(name).with_extension("toml");
        std::fs::write(&file, text).unwrap();
        let out = scratch(&format!("{name}_out"));
        let o = Command::new(BIN)
            .arg("run")
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        println!("{name}: {err}");
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(field),
            "{name}: the message does not name '{field}': {err}"
        );
        assert!(
            err.contains(&format!("{name}.toml")),
            "{name}: the message does not name the file: {err}"
        );
        assert_eq!(
            err.trim().lines().count(),
            1,
            "{name}: more than one line: {err}"
        );
        assert!(!out.exists(), "{name}: {} was created", out.display());
    }

    let missing = scratch("no_such_scenario").with_extension("toml");
    let out = scratch("no_such_out");
    let o = Command::new(BIN)
        .arg("run")
        .arg(&missing)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no_such_scenario.toml"), "{err}");
    assert!(!out.exists());
}

/// A run that breaks down mid-way (an absurd initial joint rate, 1e5 rad/s, under the LQR):
/// what was computed is written, the summary names the failure, the exit status is 1.
#[test]
fn a_run_that_fails_mid_way_writes_what_it_computed() {
    let good = std::fs::read_to_string(scenario("lqr_comparison")).unwrap();
    let text = good.replace(
        "[initial]",
        "[initial]\nqd = [0, 0, 0, 0, 0, 0, 1e5, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]",
    );
    assert_ne!(text, good);
    let file = scratch("blow_up").with_extension("toml");
    std::fs::write(&file, text).unwrap();
    let out = scratch("blow_up_out");
    let o = Command::new(BIN)
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    println!("{err}");
    assert_eq!(o.status.code(), Some(1), "{err}");
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let stopped = s["completed"] == false && s["failure"].is_string();
    assert!(
        stopped || s["health"]["safe_steps"].as_u64().unwrap_or(0) > 0,
        "{s}"
    );
    let rows = std::fs::read_to_string(out.join("trajectory.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(rows as u64, s["steps_run"].as_u64().unwrap());
    assert!(out.join("positions.png").exists());
}

/// The trajectory of a run, as bits: FNV-1a (64 bit) over the text of every `trajectory.csv`
/// column up to the health fields (t, q, qd, u, qdd and, open loop, the desired accelerations;
/// shortest round-trip decimals, so equal text is equal bits) and of the final errors in
/// `summary.json`. Health, residuals and wall times are left out: they are reports, not motion.
fn trajectory_hash(o: &Outcome) -> u64 {
    let text = std::fs::read_to_string(o.dir.join("trajectory.csv")).expect("trajectory.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let motion = header
        .iter()
        .position(|c| *c == "mode")
        .expect("mode column");
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut feed = |bytes: &[u8]| {
        for b in bytes {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for line in lines {
        for field in line.split(',').take(motion) {
            feed(field.as_bytes());
            feed(b",");
        }
        feed(b"\n");
    }
    for (name, e) in o.errors() {
        feed(name.as_bytes());
        feed(&e.to_bits().to_le_bytes());
    }
    h
}

/// Refactorings keep behaviour bit for bit: every shipped scenario's trajectory hashes to what it
/// did when this test was written (commit 5814bf3, x86-64 release build). A change that is meant
/// to move a trajectory (a new method, new weights) updates the hash in the same commit, and says
/// why; `PRINT_TRAJECTORY_HASHES=1` prints the current ones.
#[test]
fn every_scenario_trajectory_is_bit_identical_to_the_recorded_one() {
    let recorded: [(&str, fn() -> &'static Outcome, u64); 6] = [
        ("paper_regulation", f20, 0xae23375a4eef1758),
        ("paper_regulation_f100", f100, 0x8c2111de451a6dcb),
        ("lqr_comparison", lqr, 0xa3c48b62a5985bd6),
        ("depleted_fuel", depleted_fuel, 0x2bd3c8582f46adc9),
        ("model_mismatch", model_mismatch, 0xe328e569ed06a12b),
        ("open_loop_fl", open_loop_fl, 0xd798e08fe2f5d8c5),
    ];
    // Two runs at a time (the CI machine has two cores); each is its own process.
    std::thread::scope(|s| {
        for pair in recorded.chunks(2) {
            let handles: Vec<_> = pair.iter().map(|(_, f, _)| s.spawn(move || f())).collect();
            for h in handles {
                h.join().expect("scenario run");
            }
        }
    });
    let mut bad = Vec::new();
    for (name, outcome, want) in recorded {
        let got = trajectory_hash(outcome());
        if std::env::var_os("PRINT_TRAJECTORY_HASHES").is_some() {
            println!("(\"{name}\", {got:#018x}),");
        }
        if got != want {
            bad.push(format!(
                "{name}: trajectory hash {got:#018x}, recorded {want:#018x}"
            ));
        }
    }
    assert!(bad.is_empty(), "trajectories changed:\n{}", bad.join("\n"));
}
