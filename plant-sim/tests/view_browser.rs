//! `sms-sim view` in a real browser (issue 27): headless Chromium (`test_support::chromium`,
//! SwiftShader WebGL) opens the page from its file and must ask the network for nothing but the
//! file itself, reach "ready" without an error, place every link and tool at the controller's
//! forward kinematics of the frame's row (1e-9 m, read back from three.js's `matrixWorld` at
//! sampled frames), and draw the robot where a pinhole camera computed here says it is: the
//! base's foil, the right arm orange, the left arm blue, the red and green tool points.
//!
//! Needs Chromium, so it is ignored by `cargo test --workspace`; `.ci/steps/50-view.sh`
//! installs the browser and runs `cargo test --workspace --release --test view_browser --
//! --ignored`.

mod view_common;

use nalgebra::{Matrix3, SVector, Vector3};
use plant_sim::commands::view::{view_command, ViewArgs, DEFAULT_FPS};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use test_support::chromium::{Browser, Screenshot};
use view_common::{fk, run_scenario, RunDir};

const WIDTH: u32 = 1280;
const HEIGHT: u32 = 800;

fn write_page(a: &RunDir, b: Option<&RunDir>, name: &str) -> PathBuf {
    let out = a.dir.parent().unwrap().join(name);
    let args = ViewArgs {
        dir: a.dir.clone(),
        compare: b.map(|b| b.dir.clone()),
        labels: b.map(|_| ("SDRE".to_string(), "LQR".to_string())),
        out: Some(out.clone()),
        model: None,
        fps: DEFAULT_FPS,
    };
    let (path, bytes) = view_command(&args).unwrap();
    println!("{name}: {:.2} MB", bytes as f64 / 1e6);
    path.canonicalize().unwrap()
}

/// Open `page`, wait for "ready"; check that it asked for nothing but itself and met no error.
fn open(page: &Path) -> Browser {
    open_at(page, "")
}

/// As [`open`], with a URL fragment (`#t=4&camera=fixed`; empty: none). The fragment is not
/// part of the request.
fn open_at(page: &Path, fragment: &str) -> Browser {
    let mut b = Browser::launch(WIDTH, HEIGHT).unwrap();
    let url = format!("file://{}", page.display());
    let start = Instant::now();
    b.open(&format!("{url}{fragment}"))
        .unwrap_or_else(|e| panic!("{e}\n{}", b.log_tail()));
    b.wait_until(
        "window.smsView !== undefined && window.smsView.ready === true",
        Duration::from_secs(90),
    )
    .unwrap_or_else(|e| panic!("{e}\n{}", b.log_tail()));
    let ready_ms = b.eval("smsView.readyMs").unwrap();
    println!(
        "{}: ready {ready_ms} ms after navigation started (the page's performance.now(); stages {}); {:.0} ms from the test's navigate command",
        page.file_name().unwrap().to_string_lossy(),
        b.eval("smsView.timings").unwrap(),
        start.elapsed().as_secs_f64() * 1e3
    );
    let urls = b.requested_urls();
    assert!(!urls.is_empty(), "the page itself is a request");
    for u in &urls {
        assert!(
            u == &url || u.starts_with("data:"),
            "the page asked for {u}"
        );
    }
    assert_eq!(
        b.eval("smsView.errors").unwrap(),
        Value::Array(vec![]),
        "page errors"
    );
    assert!(b.page_errors().is_empty(), "{:?}", b.page_errors());
    assert_eq!(b.eval("smsView.webgl").unwrap(), Value::Bool(true), "WebGL");
    b
}

/// The frames to check: both ends, quarters, and a spread of others.
fn sampled(n: usize) -> Vec<usize> {
    let mut k: Vec<usize> = vec![0, 1, n / 4, n / 2, 3 * n / 4, n - 2, n - 1];
    k.extend((0..12).map(|i| (i * 7919 + 13) % n));
    k.sort();
    k.dedup();
    k
}

/// At sampled frames of track `i`, every body and tool as the page draws it (its
/// `matrixWorld`, column-major) against the controller's FK of the frame's row.
fn check_frames(b: &mut Browser, i: usize, run: &RunDir) -> usize {
    let tracks = b.eval("smsView.tracks()").unwrap();
    let rows: Vec<usize> = serde_json::from_value(tracks[i]["rows"].clone()).unwrap();
    let mut worst: (f64, f64) = (0.0, 0.0);
    let frames = sampled(rows.len());
    for &k in &frames {
        let got = b
            .eval(&format!("smsView.seekFrame({i}, {k}); smsView.poses({i})"))
            .unwrap();
        assert_eq!(got["frame"], k, "the page shows frame {k}");
        let (dp, dr) = drawn_against_fk(
            &got,
            &run.result.samples[rows[k]].q,
            &format!("track {i} frame {k} (row {})", rows[k]),
        );
        worst = (worst.0.max(dp), worst.1.max(dr));
    }
    println!(
        "track {i}: {} sampled frames of {}, largest position difference {:e} m, rotation {:e}",
        frames.len(),
        rows.len(),
        worst.0,
        worst.1
    );
    frames.len()
}

/// Every body and tool of `got` (`smsView.poses(i)`: `matrixWorld`, column-major) against the
/// controller's FK at `q`: 1e-9 m, rotation 1e-12; the largest differences.
fn drawn_against_fk(got: &Value, q: &SVector<f64, 20>, what: &str) -> (f64, f64) {
    let truth = fk(q);
    let drawn: Vec<&Value> = got["bodies"]
        .as_array()
        .unwrap()
        .iter()
        .chain(got["tools"].as_array().unwrap())
        .collect();
    assert_eq!(drawn.len(), truth.len());
    let mut worst: (f64, f64) = (0.0, 0.0);
    for (n, (m, x)) in drawn.iter().zip(&truth).enumerate() {
        let e: Vec<f64> = serde_json::from_value((*m).clone()).unwrap();
        let dp = (0..3)
            .map(|r| (e[12 + r] - x.p[r]).abs())
            .fold(0.0, f64::max);
        let mut dr: f64 = 0.0;
        for r in 0..3 {
            for c in 0..3 {
                dr = dr.max((e[4 * c + r] - x.r[(r, c)]).abs());
            }
        }
        assert!(
            dp <= 1e-9 && dr <= 1e-12,
            "{what} body {n}: {dp:e} m, rotation {dr:e}"
        );
        worst = (worst.0.max(dp), worst.1.max(dr));
    }
    worst
}

/// The page opened at a moment (`#t=4&camera=fixed`) shows the frame of t = 4 s, drawn at the
/// FK of its row, with the camera fixed.
fn check_open_at_a_moment(page: &Path, run: &RunDir) {
    let mut b = open_at(page, "#t=4&camera=fixed");
    let tracks = b.eval("smsView.tracks()").unwrap();
    let t: Vec<f64> = serde_json::from_value(tracks[0]["t"].clone()).unwrap();
    let rows: Vec<usize> = serde_json::from_value(tracks[0]["rows"].clone()).unwrap();
    let k = t
        .iter()
        .position(|&x| (x - 4.0).abs() < 1e-9)
        .expect("a displayed frame at t = 4 s");
    let got = b.eval("smsView.poses(0)").unwrap();
    assert_eq!(got["frame"], k, "#t=4 shows the frame of t = 4 s");
    drawn_against_fk(&got, &run.result.samples[rows[k]].q, "#t=4");
    assert_eq!(
        b.eval("document.getElementById('camera').value").unwrap(),
        "fixed"
    );
    println!(
        "#t=4&camera=fixed: frame {k} (row {}), camera fixed",
        rows[k]
    );
}

/// Pixel of world point `p` seen by a three.js PerspectiveCamera at `eye` looking at `at`
/// (up = z, vertical field of view `fov_deg`), in a canvas at (`left`, `top`) of size `w` x `h`.
struct Pinhole {
    eye: Vector3<f64>,
    axes: Matrix3<f64>,
    tan_half: f64,
    viewport: [f64; 4],
}

impl Pinhole {
    fn new(eye: Vector3<f64>, at: Vector3<f64>, fov_deg: f64, viewport: [f64; 4]) -> Self {
        let z = (eye - at).normalize();
        let x = Vector3::z().cross(&z).normalize();
        let y = z.cross(&x);
        Pinhole {
            eye,
            axes: Matrix3::from_columns(&[x, y, z]),
            tan_half: (fov_deg.to_radians() / 2.0).tan(),
            viewport,
        }
    }
    fn pixel(&self, p: &Vector3<f64>) -> (f64, f64) {
        let c = self.axes.transpose() * (p - self.eye);
        let [left, top, w, h] = self.viewport;
        let ndc_x = c.x / -c.z / (self.tan_half * w / h);
        let ndc_y = c.y / -c.z / self.tan_half;
        (
            left + (ndc_x + 1.0) / 2.0 * w,
            top + (1.0 - ndc_y) / 2.0 * h,
        )
    }
}

fn is_dark([r, g, b]: [u8; 3]) -> bool {
    r.max(g).max(b) < 110
}

/// The robot at home (frame 0) from a known camera, the ghost hidden: each part's colour where
/// the pinhole projection of its FK position falls.
fn check_screenshot(b: &mut Browser, run: &RunDir, save: &Path) {
    b.eval("document.getElementById('show-target').click(); smsView.seekFrame(0, 0)")
        .unwrap();
    let (eye, at, fov) = ([4.0, -3.0, -0.3], [0.4, 0.0, -0.1], 35.0);
    let v = b
        .eval(&format!("smsView.setCamera({eye:?}, {at:?}, {fov})"))
        .unwrap();
    let num = |k: &str| v[k].as_f64().unwrap();
    assert_eq!(num("dpr"), 1.0);
    let cam = Pinhole::new(
        Vector3::from(eye),
        Vector3::from(at),
        fov,
        [num("left"), num("top"), num("width"), num("height")],
    );
    // Let the page's animation loop draw a frame, then capture.
    b.eval("new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))")
        .unwrap();
    let shot: Screenshot = b.screenshot().unwrap();
    std::fs::write(save, &shot.png).unwrap();
    assert_eq!((shot.width, shot.height), (WIDTH, HEIGHT));
    let poses = fk(&run.result.samples[0].q);
    let model = controller::models::SMS20;
    let body = |link: &str| model.joints.iter().position(|j| j.link == link).unwrap();
    let tool = |name: &str| 20 + model.tool_index(name).unwrap();
    let mid = |a: usize, b: usize| (poses[a].p + poses[b].p) / 2.0;
    type Check = (&'static str, Vector3<f64>, fn([u8; 3]) -> bool);
    let checks: [Check; 5] = [
        ("base (foil)", poses[body("base")].p, |[r, _, b]| {
            r > 110 && r as i32 > b as i32 + 40
        }),
        (
            "right upper arm (orange)",
            mid(body("r_link3"), body("r_link4")),
            |[r, _, b]| r as i32 > b as i32 + 40,
        ),
        (
            "left upper arm (blue)",
            mid(body("l_link3"), body("l_link4")),
            |[r, _, b]| b as i32 > r as i32 + 40,
        ),
        ("right tool (red)", poses[tool("r_tool")].p, |[r, g, b]| {
            r as i32 > g as i32 + 40 && r as i32 > b as i32 + 40
        }),
        ("left tool (green)", poses[tool("l_tool")].p, |[r, g, b]| {
            g as i32 > r as i32 + 40 && g as i32 > b as i32 + 20
        }),
    ];
    for (what, p, colour) in checks {
        let (x, y) = cam.pixel(&p);
        let px = shot
            .pixel(x, y)
            .unwrap_or_else(|| panic!("{what} projects off the image ({x}, {y})"));
        assert!(
            colour(px),
            "{what} at pixel ({x:.0}, {y:.0}) is {px:?} ({})",
            save.display()
        );
    }
    // Not blank: the canvas corner is the dark background, and the robot covers a good part.
    let [left, top, w, h] = cam.viewport;
    let corner = shot.pixel(left + w - 4.0, top + h - 4.0).unwrap();
    assert!(is_dark(corner), "canvas corner {corner:?}");
    let mut lit = 0usize;
    let mut all = 0usize;
    for yy in (top as u32..(top + h) as u32).step_by(4) {
        for xx in (left as u32..(left + w) as u32).step_by(4) {
            all += 1;
            lit += usize::from(!is_dark(shot.pixel(xx as f64, yy as f64).unwrap()));
        }
    }
    let share = lit as f64 / all as f64;
    println!("screenshot: {:.1} % of the 3D view is robot", 100.0 * share);
    assert!(
        share > 0.03,
        "only {:.2} % of the view is drawn",
        100.0 * share
    );
}

#[test]
#[ignore = "needs Chromium: .ci/steps/50-view.sh installs it and runs this with --ignored"]
fn the_page_draws_the_controllers_kinematics_offline() {
    let (sdre, lqr) = std::thread::scope(|s| {
        let a = s.spawn(|| run_scenario("view_browser", "paper_regulation"));
        let b = s.spawn(|| run_scenario("view_browser", "lqr_comparison"));
        (a.join().unwrap(), b.join().unwrap())
    });
    let single = write_page(&sdre, None, "run.html");
    let mut b = open(&single);
    check_frames(&mut b, 0, &sdre);
    check_screenshot(&mut b, &sdre, &single.with_extension("png"));
    drop(b);
    check_open_at_a_moment(&single, &sdre);

    let compare = write_page(&sdre, Some(&lqr), "compare.html");
    let mut b = open(&compare);
    check_frames(&mut b, 0, &sdre);
    check_frames(&mut b, 1, &lqr);
}

/// A campaign's page (`sms-sim view CAMPAIGN_DIR`): opened offline, it reaches "ready" without
/// an error, draws its charts, and the worst run (re-run with its trajectory) replays from its
/// button with every link and tool at the FK of its trajectory rows.
#[test]
#[ignore = "needs Chromium: .ci/steps/50-view.sh installs it and runs this with --ignored"]
fn the_campaign_page_opens_offline_and_replays_its_worst_run() {
    let (dir, worst) = view_common::small_campaign("view_browser");
    view_common::ok(&["view", view_common::p(&dir)]);
    let page = dir.join("index.html").canonicalize().unwrap();
    let mut b = open(&page);
    assert_eq!(b.eval("smsView.tracks().length").unwrap(), Value::from(1));
    // 4 envelope and 4 CDF charts, one per joint group.
    let charts = b
        .eval("document.querySelectorAll('.chart').length")
        .unwrap();
    assert_eq!(charts, Value::from(8));
    let label = b
        .eval("document.querySelector('button[data-track=\"0\"]').textContent")
        .unwrap();
    assert_eq!(label, Value::from(format!("replay run {worst}")));
    b.eval("document.querySelector('button[data-track=\"0\"]').click(); true")
        .unwrap();
    let csv = std::fs::read_to_string(dir.join(format!("run_{worst:06}/trajectory.csv"))).unwrap();
    let q0 = csv
        .lines()
        .next()
        .unwrap()
        .split(',')
        .position(|h| h.starts_with("q_"))
        .unwrap();
    let q_rows: Vec<SVector<f64, 20>> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            SVector::from_fn(|i, _| f[q0 + i])
        })
        .collect();
    let tracks = b.eval("smsView.tracks()").unwrap();
    let rows: Vec<usize> = serde_json::from_value(tracks[0]["rows"].clone()).unwrap();
    for k in sampled(rows.len()) {
        let got = b
            .eval(&format!("smsView.seekFrame(0, {k}); smsView.poses(0)"))
            .unwrap();
        drawn_against_fk(&got, &q_rows[rows[k]], &format!("run {worst} frame {k}"));
    }
    assert_eq!(b.eval("smsView.errors").unwrap(), Value::Array(vec![]));
}
