//! The rehearsal's page (issue 27, `sms-hil --view`): built from the files of a real
//! rehearsal (the paper's regulation over the bridge, two tasks, 2 s), it carries the robot at
//! the controller's FK of the plant's trajectory rows, the target ghost at the scenario's target
//! (recovered from the report's final error), deadline histograms that count every tick, and
//! the per-tick command source; the demonstration pair's page has no robot. The browser part
//! (ignored without Chromium; `.ci/steps/50-view.sh`) opens the page offline and reads the poses
//! back from three.js.

use controller::dynamics::fk::forward_kinematics;
use controller::multibody::spatial::Transform;
use controller::Data;
use nalgebra::SVector;
use serde_json::Value;
use shm_bridge::records::read_timing_csv;
use shm_bridge::records::read_trajectory_csv;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

const SCENARIO: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../scenarios/paper_regulation.toml"
);

/// `sms-hil ... --out DIR --view` (without real-time scheduling: the page, not the timing, is
/// under test); the output directory.
fn rehearse(name: &str, extra: &[&str]) -> PathBuf {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("view-{name}"));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_sms-hil"))
        .args(extra)
        .arg("--out")
        .arg(&out)
        .args(["--prefix", &format!("v{}-{name}", std::process::id())])
        .args(["--duration-s", "2", "--no-rt", "--no-plot", "--view"])
        .output()
        .expect("sms-hil starts");
    assert!(
        out.join("index.html").exists(),
        "no page\nstdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

fn real_pair() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| rehearse("real", &[SCENARIO]))
}

fn page_data(dir: &Path) -> Value {
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    let open = r#"<script type="application/json" id="sms-data">"#;
    let start = html.find(open).unwrap() + open.len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).unwrap()
}

fn fk(q: &SVector<f64, 20>) -> Vec<Transform> {
    let model = controller::models::SMS20;
    let mut data = Box::new(Data::<20>::new());
    forward_kinematics(&model, &mut data, q).unwrap();
    data.world_pose
        .iter()
        .chain(&data.world_tool_pose[..model.n_tools])
        .copied()
        .collect()
}

fn decode(b64: &str) -> Vec<f64> {
    plant_sim::output::page::encode::decode_f64_base64(b64).unwrap()
}

/// Largest position difference of the poses of one frame (px py pz qx qy qz qw each).
fn position_error(poses: &[f64], truth: &[Transform]) -> f64 {
    truth
        .iter()
        .enumerate()
        .flat_map(|(b, x)| (0..3).map(move |i| (poses[7 * b + i] - x.p[i]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn rehearsal_page_shows_the_flown_robot_and_every_tick() {
    let dir = real_pair();
    let data = page_data(dir);
    assert_eq!(data["kind"], "hil");
    // The robot: every frame is a trajectory row, its poses the controller's FK of it.
    let rows = read_trajectory_csv(&dir.join("trajectory.csv")).unwrap();
    let tr = &data["tracks"][0];
    let frames: Vec<usize> = serde_json::from_value(tr["rows"].clone()).unwrap();
    let poses = decode(tr["poses"].as_str().unwrap());
    assert_eq!(frames[0], 0);
    assert_eq!(*frames.last().unwrap(), rows.len() - 1);
    let per_frame = 7 * 22;
    for (k, &r) in frames.iter().enumerate() {
        let q = SVector::<f64, 20>::from_column_slice(&rows[r].q);
        let e = position_error(&poses[k * per_frame..], &fk(&q));
        assert!(e <= 1e-9, "frame {k} (row {r}): {e:e} m");
    }
    // The ghost: the scenario's own target (the page knows it from the report's final error).
    let model = controller::models::SMS20;
    let revolute: Vec<bool> = model
        .joints
        .iter()
        .map(|j| j.kind == controller::JointKind::Revolute)
        .collect();
    let s = plant_sim::scenario::Scenario::load(Path::new(SCENARIO), &revolute).unwrap();
    let target = decode(data["target"]["poses"].as_str().unwrap());
    let e = position_error(&target, &fk(&SVector::from_column_slice(&s.q_ref)));
    assert!(e <= 1e-9, "target ghost {e:e} m from the scenario's target");
    // The deadline histograms count every tick that has a compute time.
    let timing = read_timing_csv(&dir.join("timing.csv")).unwrap();
    let sections = data["sections"].as_array().unwrap();
    let chart = |title: &str| {
        sections
            .iter()
            .find(|c| c["title"].as_str().is_some_and(|t| t.starts_with(title)))
            .unwrap_or_else(|| panic!("no chart {title}"))
    };
    let counted: f64 = chart("histogram: command compute")["series"][0]["values"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(Value::as_f64)
        .sum();
    let with_compute = timing.iter().filter(|r| r.compute_ns >= 0).count();
    assert_eq!(counted as usize, with_compute);
    for title in [
        "histogram: round trip",
        "histogram: plant wake-up",
        "controller mode",
        "gain behind each command",
        "command applied at each tick",
    ] {
        chart(title);
    }
    assert!(sections
        .iter()
        .any(|s| s["title"] == "Gain task (two tasks)"));
}

#[test]
fn demonstration_pair_page_has_no_robot() {
    let dir = rehearse("demo", &[]);
    let data = page_data(&dir);
    assert!(data["scene"].is_null() && data["tracks"].as_array().unwrap().is_empty());
    assert!(data["sections"]
        .as_array()
        .unwrap()
        .iter()
        .any(|s| s["title"] == "Deadline evidence"));
    // --view-only rewrites the page of a finished rehearsal without running one.
    std::fs::remove_file(dir.join("index.html")).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_sms-hil"))
        .args(["--view-only", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.join("index.html").exists());
    // A directory without a rehearsal is named.
    let empty = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("view-empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_sms-hil"))
        .args(["--view-only", "--out"])
        .arg(&empty)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("hil-report.json"));
}

#[test]
#[ignore = "needs Chromium: .ci/steps/50-view.sh installs it and runs this with --ignored"]
fn rehearsal_page_opens_offline_and_draws_the_kinematics() {
    let dir = real_pair();
    let page = dir.join("index.html").canonicalize().unwrap();
    let url = format!("file://{}", page.display());
    let mut b = test_support::chromium::Browser::launch(1280, 800).unwrap();
    b.open(&url).unwrap();
    b.wait_until(
        "window.smsView !== undefined && window.smsView.ready === true",
        Duration::from_secs(90),
    )
    .unwrap_or_else(|e| panic!("{e}\n{}", b.log_tail()));
    println!(
        "rehearsal page: ready {} ms, stages {}",
        b.eval("smsView.readyMs").unwrap(),
        b.eval("smsView.timings").unwrap()
    );
    for u in b.requested_urls() {
        assert!(u == url || u.starts_with("data:"), "the page asked for {u}");
    }
    assert_eq!(b.eval("smsView.errors").unwrap(), Value::Array(vec![]));
    assert!(b.page_errors().is_empty(), "{:?}", b.page_errors());
    let rows = read_trajectory_csv(&dir.join("trajectory.csv")).unwrap();
    let frames: Vec<usize> =
        serde_json::from_value(b.eval("smsView.tracks()[0].rows").unwrap()).unwrap();
    for k in [0, frames.len() / 3, frames.len() - 1] {
        let got = b
            .eval(&format!("smsView.seekFrame(0, {k}); smsView.poses(0)"))
            .unwrap();
        let truth = fk(&SVector::from_column_slice(&rows[frames[k]].q));
        let drawn: Vec<Vec<f64>> = got["bodies"]
            .as_array()
            .unwrap()
            .iter()
            .chain(got["tools"].as_array().unwrap())
            .map(|m| serde_json::from_value(m.clone()).unwrap())
            .collect();
        for (m, x) in drawn.iter().zip(&truth) {
            for i in 0..3 {
                assert!((m[12 + i] - x.p[i]).abs() <= 1e-9, "frame {k}");
            }
        }
    }
}
