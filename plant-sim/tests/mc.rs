//! `sms-sim mc` end to end on the small campaign `scenarios/campaigns/smoke.toml` (0.3 s runs):
//! the merge is the same bytes for any shard count and thread count, applied values equal the
//! sampled ones, `--only` re-runs bit for bit, a shard killed (SIGKILL) at any point loses
//! nothing, a parameter's draws do not depend on the others, failures are recorded, missing
//! runs are listed, bad specifications and bad inputs are refused naming file, field and value.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const BIN: &str = env!("CARGO_BIN_EXE_sms-sim");
const MERGED: [&str; 6] = [
    "runs.csv",
    "stats.json",
    "envelopes.csv",
    "figures/cdf_final_error.png",
    "figures/envelopes.png",
    "figures/sensitivity.png",
];

fn smoke() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/campaigns/smoke.toml")
}

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("mc").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sms(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("sms-sim runs")
}

fn ok(args: &[&str]) -> String {
    let o = sms(args);
    assert!(
        o.status.success(),
        "sms-sim {args:?}: {:?}\n{}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn p(d: &Path) -> &str {
    d.to_str().unwrap()
}

fn plan(scenario: &Path, dir: &Path, runs: u64) {
    let n = runs.to_string();
    ok(&[
        "mc",
        "plan",
        p(scenario),
        "--runs",
        &n,
        "--seed",
        "23",
        "--out",
        p(dir),
    ]);
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn manifest_runs(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("manifest.jsonl"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

const RUNS: u64 = 10;

/// The reference: the whole campaign on one shard, two threads, merged.
fn reference() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = scratch("reference");
        plan(&smoke(), &d, RUNS);
        ok(&["mc", "run", p(&d), "--jobs", "2"]);
        ok(&["mc", "merge", p(&d)]);
        d
    })
}

fn same_merge(a: &Path, b: &Path) {
    for f in MERGED {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(
            x == y,
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

#[test]
fn the_merge_is_the_same_bytes_for_any_shards_and_threads() {
    let r = reference();
    let d = scratch("three_shards");
    plan(&smoke(), &d, RUNS);
    for i in 0..3 {
        ok(&[
            "mc",
            "run",
            p(&d),
            "--shard",
            &format!("{i}/3"),
            "--jobs",
            "1",
        ]);
    }
    ok(&["mc", "merge", p(&d)]);
    same_merge(r, &d);
    let stats = json(&r.join("stats.json"));
    assert_eq!(stats["runs_merged"], RUNS);
    assert!(stats["missing"].as_array().unwrap().is_empty());
}

/// Basilisk #1164: values written to the run files but never applied. Here every value of
/// `applied.json` is read back from the plant and controller as built and must equal the
/// manifest's draw exactly.
#[test]
fn applied_values_equal_the_sampled_ones() {
    let r = reference();
    let runs = manifest_runs(r);
    for (i, line) in runs.iter().enumerate() {
        let applied = json(&r.join(format!("run_{i:06}/applied.json")));
        let (want, got) = (&line["values"], &applied["values"]);
        assert_eq!(want.as_object().unwrap().len(), 30);
        assert_eq!(want, got, "run {i}");
        assert_eq!(line["seed"], applied["seed"]);
    }
    // The draws really differ from run to run (and from the nominal).
    assert_ne!(runs[0]["values"], runs[1]["values"]);
}

#[test]
fn only_reruns_a_run_bit_for_bit() {
    let d = scratch("only");
    plan(&smoke(), &d, 3);
    ok(&["mc", "run", p(&d)]);
    let before = std::fs::read(d.join("run_000001/summary.json")).unwrap();
    ok(&[
        "mc",
        "run",
        p(&d),
        "--only",
        "1",
        "--trajectory-every",
        "10",
    ]);
    assert_eq!(
        before,
        std::fs::read(d.join("run_000001/summary.json")).unwrap()
    );
    let tr = std::fs::read_to_string(d.join("run_000001/trajectory.csv")).unwrap();
    assert_eq!(
        tr.lines().count(),
        1 + 30,
        "header and every 10th of 300 ticks"
    );
    assert!(tr.lines().next().unwrap().contains("q_meas_base_px"));
}

/// SIGKILL at a spread of moments (before, during and after runs), then a restart each time:
/// the campaign completes and merges to the reference's bytes.
#[test]
fn a_shard_killed_at_any_point_loses_nothing() {
    let r = reference();
    let d = scratch("killed");
    plan(&smoke(), &d, RUNS);
    for delay_ms in [5u64, 40, 90, 150, 230, 330, 460] {
        let mut child = Command::new(BIN)
            .args(["mc", "run", p(&d), "--jobs", "2"])
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        let _ = child.kill();
        let _ = child.wait();
    }
    ok(&["mc", "run", p(&d), "--jobs", "2"]);
    assert!(ok(&["mc", "status", p(&d)]).contains("missing: none"));
    ok(&["mc", "merge", p(&d)]);
    same_merge(r, &d);
    let leftovers: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".partial") || n.contains(".replaced"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

/// Each parameter draws from its own stream: a campaign with one more dispersed parameter
/// draws the same values for all the others.
#[test]
fn adding_a_parameter_changes_no_other_draws() {
    let d = scratch("extra");
    let text = std::fs::read_to_string(smoke()).unwrap()
        + "\"initial.qd.base_position\" = { dist = \"normal\", sd = 1e-3 }\n";
    let file = d.join("extra.toml");
    std::fs::write(&file, text).unwrap();
    let out = d.join("campaign");
    plan(&file, &out, RUNS);
    let (a, b) = (manifest_runs(reference()), manifest_runs(&out));
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x["seed"], y["seed"]);
        let (x, y) = (
            x["values"].as_object().unwrap(),
            y["values"].as_object().unwrap(),
        );
        assert_eq!(y.len(), x.len() + 3);
        for (k, v) in x {
            assert_eq!(&y[k], v, "{k}");
        }
    }
}

/// A scenario with `text` appended (or a line replaced) in a scratch directory.
fn variant(name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let d = scratch(name);
    let f = d.join(format!("{name}.toml"));
    std::fs::write(&f, edit(std::fs::read_to_string(smoke()).unwrap())).unwrap();
    f
}

#[test]
fn bad_dispersion_specs_give_named_errors() {
    let cases: [(&str, &str); 10] = [
        (
            "\"plant.bsae.mass\" = { dist = \"normal\", sd = 0.01 }",
            "no link 'bsae'",
        ),
        (
            "\"plant.base.mas\" = { dist = \"normal\", sd = 0.01 }",
            "\"plant.base.mas\": not a parameter name",
        ),
        (
            "\"initial.q.base_px\" = { dist = \"gauss\", sd = 1 }",
            "dist = \"gauss\": must be normal",
        ),
        (
            "\"initial.q.base_px\" = { dist = \"normal\", sd = -1 }",
            ".sd = -1: must be > 0",
        ),
        (
            "\"initial.q.base_px\" = { dist = \"normal\" }",
            ".sd: missing",
        ),
        (
            "\"initial.q.base_px\" = { dist = \"uniform\", bounds = [1, -1] }",
            "bounds = [1, -1]",
        ),
        (
            "\"initial.q.base_px\" = { dist = \"normal\", sd = 1, unit = \"deg\" }",
            "base_px is not an angle",
        ),
        (
            "\"controller.gain_period_ticks\" = { dist = \"normal\", sd = 2 }",
            "a tick count takes",
        ),
        (
            "\"plant.r_link1.inertia\" = { dist = \"normal\", sd = 0.1 }",
            "physical_inertia",
        ),
        (
            "\"initial.q.base_px\" = { dist = \"truncated_normal\", sd = 1, bounds = [5, 6] }",
            "of the normal's probability",
        ),
    ];
    for (k, (line, want)) in cases.iter().enumerate() {
        let f = variant(&format!("bad{k}"), |t| format!("{t}{line}\n"));
        let out = f.parent().unwrap().join("campaign");
        let o = sms(&["mc", "plan", p(&f), "--runs", "2", "--out", p(&out)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{line}: {err}");
        assert!(err.contains(want), "{line}: {err}");
        assert!(
            err.contains(&format!("bad{k}.toml")),
            "names the file: {err}"
        );
        assert!(!out.join("manifest.jsonl").exists());
    }
    // A physical dispersion too wide for any rigid body is redrawn, and the count recorded;
    // every inertia drawn is physical.
    let f = variant("wide_inertia", |t| {
        t.replace(
            "moments = { dist = \"normal\", sd = 0.05 }",
            "moments = { dist = \"normal\", sd = 0.4 }",
        )
    });
    let out = f.parent().unwrap().join("campaign");
    ok(&["mc", "plan", p(&f), "--runs", "40", "--out", p(&out)]);
    let runs = manifest_runs(&out);
    let redraws: u64 = runs
        .iter()
        .filter_map(|r| r["redraws"]["plant.base.inertia"].as_u64())
        .sum();
    assert!(redraws > 0);
    for r in &runs {
        let i = &r["values"]["plant.base.inertia"];
        let m = |a: usize, b: usize| i[a][b].as_f64().unwrap();
        let (ixx, iyy, izz) = (m(0, 0), m(1, 1), m(2, 2));
        assert!(ixx > 0.0 && iyy > 0.0 && izz > 0.0);
        assert!(ixx <= iyy + izz && iyy <= ixx + izz && izz <= ixx + iyy);
        assert!((m(0, 1) - m(1, 0)).abs() == 0.0);
    }
}

#[test]
fn a_changed_scenario_and_a_finished_campaign_are_refused() {
    let f = variant("changed", |t| t);
    let d = f.parent().unwrap().join("campaign");
    plan(&f, &d, 2);
    let again = sms(&["mc", "plan", p(&f), "--runs", "2", "--out", p(&d)]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("already holds a campaign"));
    std::fs::write(&f, std::fs::read_to_string(&f).unwrap() + "# edited\n").unwrap();
    let o = sms(&["mc", "run", p(&d)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("now hashes to") && err.contains("plan a new campaign"),
        "{err}"
    );
}

/// Runs that leave a bound are errors with their reason, kept in runs.csv and stats.json;
/// missing runs are listed and the merge says so in its exit status.
#[test]
fn failures_are_recorded_and_missing_runs_listed() {
    let f = variant("bounded", |t| {
        t.replace(
            "max_base_rate = { linear = 2.0, angular = 60.0 }",
            "max_base_rate = { linear = 0.01, angular = 60.0 }",
        )
    });
    let d = f.parent().unwrap().join("campaign");
    plan(&f, &d, 4);
    ok(&["mc", "run", p(&d), "--shard", "0/2"]);
    let o = sms(&["mc", "merge", p(&d)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("2 runs missing (not finished): 1, 3"));
    let stats = json(&d.join("stats.json"));
    assert_eq!(stats["missing"], serde_json::json!([1, 3]));
    assert_eq!(stats["error"], 2);
    let reason = stats["not_passed"][0]["reasons"][0].as_str().unwrap();
    assert!(
        reason.contains("left the bound criteria.max_base_rate.linear"),
        "{reason}"
    );
    let csv = std::fs::read_to_string(d.join("runs.csv")).unwrap();
    let status: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap())
        .collect();
    assert_eq!(status, ["error", "missing", "error", "missing"]);
}

/// The bad inputs of issue 23, tried as a new user would: refused before the first step with
/// the field and value named (not an allocation failure, a run without end, or a safe
/// command without a reason at every step).
#[test]
fn bad_run_inputs_are_refused_with_their_reason() {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper_regulation.toml");
    let text = std::fs::read_to_string(&base).unwrap();
    let cases = [
        (
            "duration = 10.0",
            "duration = 1e12",
            "1e15 control steps, at most 1e7",
        ),
        (
            "control_rate_hz = 1000.0",
            "control_rate_hz = 1e9",
            "control_rate_hz = 1000000000: must be at most",
        ),
        (
            "rk4_substeps = 1",
            "rk4_substeps = 1000000000",
            "plant.rk4_substeps = 1000000000: must be from 1 to 1000",
        ),
        ("duration = 10.0", "duration = 5000.0", "over sms-sim run's"),
        (
            "r = \"[1e-3; 6, 10; 14]\"",
            "r = \"[1e-300; 20]\"",
            "arming at the initial state: Fallback(Solver(NoConvergence",
        ),
    ];
    let d = scratch("bad_inputs");
    for (k, (from, to, want)) in cases.iter().enumerate() {
        let f = d.join(format!("bad{k}.toml"));
        std::fs::write(&f, text.replace(from, to)).unwrap();
        let out = d.join(format!("out{k}"));
        let o = sms(&["run", p(&f), "--out", p(&out), "--quiet"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{to}: {err}");
        assert!(
            err.contains(want) && err.contains(&format!("bad{k}.toml")),
            "{to}: {err}"
        );
        assert!(!out.join("trajectory.csv").exists());
    }
}

/// Every shipped campaign plans (its dispersions resolve on the robot), and a longer manifest
/// begins with the shorter one's lines.
#[test]
fn every_shipped_campaign_plans() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/campaigns");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let f = e.unwrap().path();
        if f.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let name = f.file_stem().unwrap().to_string_lossy().into_owned();
        let (a, b) = (
            scratch(&format!("plan_{name}_3")),
            scratch(&format!("plan_{name}_5")),
        );
        plan(&f, &a, 3);
        plan(&f, &b, 5);
        let (x, y) = (manifest_runs(&a), manifest_runs(&b));
        assert_eq!(x[..], y[..3], "{name}");
        n += 1;
    }
    assert!(n >= 3);
}
