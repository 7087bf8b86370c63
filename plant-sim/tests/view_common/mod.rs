//! Shared by the page tests (`view_page.rs`, `view_browser.rs`): a shipped scenario run into a
//! directory as `sms-sim run` writes it, the controller's forward kinematics of a row (the
//! truth the page must show), the page's embedded data read back from its HTML, and a small
//! campaign made with the real `sms-sim mc` commands (`view_campaign.rs`, `view_browser.rs`).
#![allow(dead_code)]

use controller::dynamics::fk::forward_kinematics;
use controller::multibody::spatial::Transform;
use controller::{Data, Model};
use nalgebra::SVector;
use plant_sim::output::csv::{write_csv, Trajectory};
use plant_sim::output::joints::Joints;
use plant_sim::output::summary::summarize;
use plant_sim::run::RunResult;
use plant_sim::scenario::Scenario;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn scenario_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("scenarios")
        .join(format!("{name}.toml"))
}

pub fn scratch(test: &str, name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(test).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A finished run and the directory its files are in.
pub struct RunDir {
    pub dir: PathBuf,
    pub result: RunResult<20>,
}

/// Run the shipped scenario `name` (its full duration; without the PBH margin check, which the
/// page does not need to be drawn) and write `trajectory.csv` and `summary.json` with the
/// writers `sms-sim run` uses.
pub fn run_scenario(test: &str, name: &str) -> RunDir {
    let model = controller::models::SMS20;
    let file = scenario_file(name);
    let joints = Joints::from_model(&model);
    let s = Scenario::load(&file, &joints.revolute).unwrap();
    let r = plant_sim::run::run::<20, 40, 80>(&model, &s, |_, _| {}).unwrap();
    let dir = scratch(test, name);
    let tr = Trajectory::from_run(&r, None);
    write_csv(&dir.join("trajectory.csv"), &joints, &r, &tr).unwrap();
    let summary = summarize(&s, &file, &joints, &r, &tr);
    std::fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(&summary).unwrap(),
    )
    .unwrap();
    RunDir { dir, result: r }
}

/// World poses of every link and then every tool frame at `q`: the controller's FK.
pub fn fk(q: &SVector<f64, 20>) -> Vec<Transform> {
    let model: Model<20> = controller::models::SMS20;
    let mut data = Box::new(Data::<20>::new());
    forward_kinematics(&model, &mut data, q).unwrap();
    data.world_pose
        .iter()
        .chain(&data.world_tool_pose[..model.n_tools])
        .copied()
        .collect()
}

/// Self-contained: the browser is told to refuse every fetch, and nothing asks for one.
pub fn assert_self_contained(html: &str) {
    assert!(html.contains(r#"content="default-src 'none';"#));
    for external in [
        "<script src",
        "<link",
        "<iframe",
        "@import",
        "url(",
        " src=\"",
        " href=\"",
    ] {
        assert!(!html.contains(external), "the page contains {external:?}");
    }
}

/// The JSON block of a page.
pub fn page_data(html: &str) -> serde_json::Value {
    let open = r#"<script type="application/json" id="sms-data">"#;
    let start = html.find(open).expect("the page has its data block") + open.len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).unwrap()
}

/// Largest |a - b| over the position and (as a matrix) the rotation.
pub fn pose_error(page_p: [f64; 3], page_r: [[f64; 3]; 3], truth: &Transform) -> (f64, f64) {
    let dp = (0..3)
        .map(|i| (page_p[i] - truth.p[i]).abs())
        .fold(0.0, f64::max);
    let dr = (0..9)
        .map(|k| (page_r[k / 3][k % 3] - truth.r[(k / 3, k % 3)]).abs())
        .fold(0.0, f64::max);
    (dp, dr)
}

/// The rotation matrix of the unit quaternion (x, y, z, w), as three.js's
/// `Matrix4.makeRotationFromQuaternion` writes it.
pub fn rotation_of(q: [f64; 4]) -> [[f64; 3]; 3] {
    let [x, y, z, w] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

// ---- campaigns, made with the real `sms-sim mc` commands ------------------------------------

const BIN: &str = env!("CARGO_BIN_EXE_sms-sim");

pub fn sms(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("sms-sim runs")
}

pub fn ok(args: &[&str]) -> String {
    let o = sms(args);
    assert!(
        o.status.code().is_some_and(|c| c <= 1),
        "sms-sim {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The error `sms-sim view DIR` gives (exit status 2: bad input, nothing written).
pub fn view_error(dir: &Path) -> String {
    let o = sms(&["view", p(dir)]);
    assert_eq!(o.status.code(), Some(2), "{:?}", o);
    assert!(!dir.join("index.html").exists());
    String::from_utf8_lossy(&o.stderr).into_owned()
}

pub fn p(d: &Path) -> &str {
    d.to_str().unwrap()
}

pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn smoke_campaign() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/campaigns/smoke.toml")
}

/// Plan, run and merge a 6-run smoke campaign; re-run its worst run with a trajectory.
/// Checks on the way that the page is refused until the merge. Returns the directory and
/// the worst run's index.
pub fn small_campaign(test: &str) -> (PathBuf, u64) {
    let dir = scratch(test, "mc6");
    let smoke = smoke_campaign();
    let args = [
        "mc",
        "plan",
        p(&smoke),
        "--runs",
        "6",
        "--seed",
        "3",
        "--out",
        p(&dir),
    ];
    ok(&args);
    ok(&["mc", "run", p(&dir), "--jobs", "2"]);
    let e = view_error(&dir);
    assert!(e.contains("stats.json: missing"), "{e}");
    assert!(
        e.contains(&format!("sms-sim mc merge {}", dir.display())),
        "{e}"
    );
    ok(&["mc", "merge", p(&dir)]);
    let stats = json(&dir.join("stats.json"));
    let worst = stats["worst"]
        .as_array()
        .unwrap()
        .iter()
        .find(|w| w["metric"] == "worst_criterion_ratio")
        .unwrap()["runs"][0]["index"]
        .as_u64()
        .unwrap();
    let w = worst.to_string();
    ok(&[
        "mc",
        "run",
        p(&dir),
        "--only",
        &w,
        "--trajectory-every",
        "10",
    ]);
    (dir, worst)
}
