//! `sms-sim view` without a browser (issue 27): the page of a 10 s, 1 kHz run is one file under
//! 5 MB that references nothing outside itself, its frames are exact rows of the run, and every
//! link and tool pose it carries is the controller's forward kinematics of that row; the shapes
//! lie along the links the FK places; a second run overlays; bad input is named. The browser's
//! side (what the page draws from these poses) is `view_browser.rs`.

mod view_common;

use nalgebra::{SVector, UnitQuaternion, Vector3};
use plant_sim::commands::view::{view_command, view_page, ViewArgs, DEFAULT_FPS};
use plant_sim::commands::CmdError;
use plant_sim::output::page::encode::decode_f64_base64;
use plant_sim::output::page::scene::SceneModel;
use std::path::PathBuf;
use std::sync::OnceLock;
use view_common::{
    assert_self_contained, fk, page_data, pose_error, rotation_of, run_scenario, scratch, RunDir,
};

/// The paper's regulation and the LQR comparison, 10 s at 1 kHz each, run once per binary.
fn runs() -> &'static (RunDir, RunDir) {
    static RUNS: OnceLock<(RunDir, RunDir)> = OnceLock::new();
    RUNS.get_or_init(|| {
        std::thread::scope(|s| {
            let a = s.spawn(|| run_scenario("view_page", "paper_regulation"));
            let b = s.spawn(|| run_scenario("view_page", "lqr_comparison"));
            (a.join().unwrap(), b.join().unwrap())
        })
    })
}

fn args(dir: &std::path::Path) -> ViewArgs {
    ViewArgs {
        dir: dir.to_path_buf(),
        compare: None,
        labels: None,
        out: None,
        model: None,
        fps: DEFAULT_FPS,
    }
}

/// Every pose of track `track` of the page against the controller's FK of its row of `run`.
fn check_track(data: &serde_json::Value, track: usize, run: &RunDir) -> usize {
    let tr = &data["tracks"][track];
    let rows: Vec<usize> = serde_json::from_value(tr["rows"].clone()).unwrap();
    let t: Vec<f64> = serde_json::from_value(tr["t"].clone()).unwrap();
    let poses = decode_f64_base64(tr["poses"].as_str().unwrap()).unwrap();
    let samples = &run.result.samples;
    let per_frame = 7 * (20 + 2);
    assert_eq!(poses.len(), rows.len() * per_frame);
    for (k, &row) in rows.iter().enumerate() {
        assert_eq!(t[k], samples[row].t, "frame {k} shows row {row}");
        let truth = fk(&samples[row].q);
        for (b, x) in truth.iter().enumerate() {
            let o = k * per_frame + 7 * b;
            let p = [poses[o], poses[o + 1], poses[o + 2]];
            let r = rotation_of([poses[o + 3], poses[o + 4], poses[o + 5], poses[o + 6]]);
            let (dp, dr) = pose_error(p, r, x);
            assert!(
                dp <= 1e-9 && dr <= 1e-12,
                "frame {k} (row {row}) body {b}: {dp:e} m, {dr:e}"
            );
        }
    }
    rows.len()
}

#[test]
fn page_of_a_10_s_run_is_one_small_file_of_exact_frames() {
    let (run, _) = runs();
    let html = view_page(&args(&run.dir)).unwrap().html().unwrap();
    println!(
        "page of a 10 s, 1 kHz run: {:.2} MB ({} bytes)",
        html.len() as f64 / 1e6,
        html.len()
    );
    assert!(html.len() < 5_000_000, "{} bytes", html.len());
    assert_self_contained(&html);
    let data = page_data(&html);
    // Decimation: every 20th row of 10,000 (50 frames per simulated second) and the last.
    let rows: Vec<usize> = serde_json::from_value(data["tracks"][0]["rows"].clone()).unwrap();
    let n = run.result.samples.len();
    assert_eq!(n, 10_000);
    let mut want: Vec<usize> = (0..n).step_by(20).collect();
    want.push(n - 1);
    assert_eq!(rows, want);
    assert_eq!(check_track(&data, 0, run), 501);
    // The ghost is the target pose.
    let target = decode_f64_base64(data["target"]["poses"].as_str().unwrap()).unwrap();
    for (b, x) in fk(&run.result.q_ref).iter().enumerate() {
        let o = 7 * b;
        let q = [target[o + 3], target[o + 4], target[o + 5], target[o + 6]];
        let (dp, dr) = pose_error([target[o], target[o + 1], target[o + 2]], rotation_of(q), x);
        assert!(dp <= 1e-9 && dr <= 1e-12, "target body {b}");
    }
    // The panel: the paper's table beside the run's errors, and the charts of the issue.
    let titles: Vec<String> = data["sections"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["title"].as_str().unwrap_or_default().to_string())
        .collect();
    for want in [
        "Final error against the paper's table",
        "controller mode",
        "gain age",
        "margins",
        "right arm (deg)",
    ] {
        assert!(
            titles.iter().any(|t| t.starts_with(want)),
            "no section {want:?} in {titles:?}"
        );
    }
    assert!(html.contains("paper B.4"));
}

#[test]
fn a_second_run_overlays_as_a_second_robot() {
    let (sdre, lqr) = runs();
    let mut a = args(&sdre.dir);
    a.compare = Some(lqr.dir.clone());
    a.labels = Some(("SDRE".into(), "LQR".into()));
    a.out = Some(scratch("view_page", "compare").join("index.html"));
    let (path, bytes) = view_command(&a).unwrap();
    println!("page of two 10 s runs: {:.2} MB", bytes as f64 / 1e6);
    let html = std::fs::read_to_string(path).unwrap();
    let data = page_data(&html);
    assert_eq!(data["kind"], "compare");
    assert_eq!(data["tracks"][0]["label"], "SDRE");
    assert_eq!(data["tracks"][1]["label"], "LQR");
    check_track(&data, 0, sdre);
    check_track(&data, 1, lqr);
    // Each chart of positions carries both runs' series.
    let chart = data["sections"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["title"] == "base position (m)")
        .unwrap();
    let runs: Vec<u64> = chart["series"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["run"].as_u64().unwrap())
        .collect();
    assert_eq!(runs, [0, 0, 0, 1, 1, 1]);
    assert!(html.contains("paper B.4") && html.contains("paper B.6"));
}

/// The file is read by column name: the same columns in another order give the same page.
#[test]
fn columns_are_read_by_name() {
    let (run, _) = runs();
    let shuffled = scratch("view_page", "shuffled");
    std::fs::copy(run.dir.join("summary.json"), shuffled.join("summary.json")).unwrap();
    let text = std::fs::read_to_string(run.dir.join("trajectory.csv")).unwrap();
    let reversed: String = text
        .lines()
        .map(|l| l.split(',').rev().collect::<Vec<_>>().join(",") + "\n")
        .collect();
    std::fs::write(shuffled.join("trajectory.csv"), reversed).unwrap();
    let page = |dir: &std::path::Path| {
        let mut a = args(dir);
        a.labels = Some(("run".into(), String::new()));
        page_data(&view_page(&a).unwrap().html().unwrap())
    };
    let (a, b) = (page(&run.dir), page(&shuffled));
    assert!(a["tracks"] == b["tracks"], "the 3D frames differ");
    assert!(a["sections"] == b["sections"], "the panel differs");
}

/// The shapes of models/sms20.urdf hang where the FK puts the joints: at random
/// configurations each arm cylinder runs from its joint to the next one.
#[test]
fn shapes_lie_along_the_links() {
    let model = controller::models::SMS20;
    let scene = SceneModel::new(&model, plant_sim::model_loader::DEFAULT_URDF).unwrap();
    let mut rng = test_support::Rng::new(27);
    for _ in 0..20 {
        let q: SVector<f64, 20> = rng.vector(2.0);
        let poses = fk(&q);
        let pos = |b: usize| poses[b].p;
        let link = |name: &str| model.joints.iter().position(|j| j.link == name).unwrap();
        let ends = |shape: &str| -> [Vector3<f64>; 2] {
            let s = scene.shapes.iter().find(|s| s.name == shape).unwrap();
            let half = s.geometry["cylinder"][1].as_f64().unwrap() / 2.0;
            let body = &poses[s.body.unwrap()];
            let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                s.q[3], s.q[0], s.q[1], s.q[2],
            ));
            let centre = Vector3::from(s.p);
            [half, -half].map(|h| body.act_point(&(centre + rot * Vector3::new(0.0, 0.0, h))))
        };
        for side in ["r", "l"] {
            let l = |k: usize| link(&format!("{side}_link{k}"));
            // (link carrying the cylinder, shape, the joints at its two ends)
            let segments = [
                (3, "upper_arm", pos(l(3)), pos(l(4))),
                (4, "forearm", pos(l(4)), pos(l(5))),
                (6, "wrist_link", pos(l(6)), pos(l(7))),
            ];
            for (k, name, a, b) in segments {
                let [top, bottom] = ends(&format!("{side}_link{k}/{name}"));
                assert!(
                    (top - a).norm() < 1e-12 && (bottom - b).norm() < 1e-12,
                    "{side} {name}"
                );
            }
            // The shoulder post ends at the shoulder joint.
            let post = if side == "r" { "right" } else { "left" };
            let [a, b] = ends(&format!("base/{post}_shoulder_post"));
            assert!(
                (a - pos(l(1))).norm().min((b - pos(l(1))).norm()) < 1e-12,
                "{post} post"
            );
            // The tool marker is centred on the tool frame.
            let tool = scene
                .shapes
                .iter()
                .find(|s| s.name == format!("{side}_tool/tool_point"))
                .unwrap();
            let t = poses[tool.body.unwrap()].act_point(&Vector3::from(tool.p));
            let k = 20 + model.tool_index(&format!("{side}_tool")).unwrap();
            assert!((t - poses[k].p).norm() < 1e-12, "{side} tool");
        }
    }
}

/// The open-loop test's file reads back (its rows once had one field fewer than its header:
/// the four gain columns were written as three) and has a page, with the open-loop mode.
#[test]
fn open_loop_run_has_a_page() {
    let run = run_scenario("view_page", "open_loop_fl");
    let text = std::fs::read_to_string(run.dir.join("trajectory.csv")).unwrap();
    let header = text.lines().next().unwrap().split(',').count();
    assert!(text.lines().all(|l| l.split(',').count() == header));
    let data = page_data(&view_page(&args(&run.dir)).unwrap().html().unwrap());
    let mode = data["sections"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["title"] == "controller mode")
        .unwrap();
    assert_eq!(
        mode["categories"].as_array().unwrap().last().unwrap(),
        "open_loop"
    );
    check_track(&data, 0, &run);
}

fn error_of(a: &ViewArgs) -> String {
    match view_page(a) {
        Ok(_) => panic!("expected an error"),
        Err(CmdError::Input(m)) => m,
        Err(e) => panic!("expected an input error, got {e:?}"),
    }
}

#[test]
fn bad_input_is_named() {
    let (run, _) = runs();
    let empty = scratch("view_page", "empty");
    assert!(error_of(&args(&empty)).contains("no summary.json"));
    let hil = scratch("view_page", "hil");
    std::fs::write(hil.join("hil-report.json"), "{}").unwrap();
    assert!(error_of(&args(&hil)).contains("sms-hil --view-only"));
    let mut a = args(&run.dir);
    a.fps = 0.0;
    assert!(error_of(&a).contains("--fps"));
    // A column missing from the trajectory is named.
    let broken = scratch("view_page", "broken");
    std::fs::copy(run.dir.join("summary.json"), broken.join("summary.json")).unwrap();
    let text = std::fs::read_to_string(run.dir.join("trajectory.csv")).unwrap();
    std::fs::write(
        broken.join("trajectory.csv"),
        text.replacen("q_r_joint4", "q_r_jointX", 1),
    )
    .unwrap();
    let e = error_of(&args(&broken));
    assert!(
        e.contains("trajectory.csv") && e.contains("q_r_joint4"),
        "{e}"
    );
    // A model whose coordinates are not the run's.
    let mut a = args(&run.dir);
    let other = scratch("view_page", "model").join("m.urdf");
    std::fs::write(
        &other,
        plant_sim::model_loader::DEFAULT_URDF.replace("\"r_joint7\"", "\"r_wrist\""),
    )
    .unwrap();
    a.model = Some(PathBuf::from(&other));
    let e = error_of(&a);
    assert!(e.contains("--model") && e.contains("r_wrist"), "{e}");
}
