//! Shared by the page tests (`view_page.rs`, `view_browser.rs`): a shipped scenario run into a
//! directory as `sms-sim run` writes it, the controller's forward kinematics of a row (the
//! truth the page must show), and the page's embedded data read back from its HTML.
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
