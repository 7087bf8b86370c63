//! `sms-sim view CAMPAIGN_DIR` (issue 27, item 3): on a small campaign made here with the real
//! commands (plan, run, merge, one worst run re-run with its trajectory), the page's embedded
//! numbers are the files' (pass count and bounds from stats.json; worst runs' indices and seeds
//! against the manifest; envelope samples against envelopes.csv; the CDFs against each run's own
//! summary.json), the replayed run's poses are the controller's FK of its trajectory rows, the
//! page asks for nothing but itself, and a campaign not merged or with a bad file is refused
//! naming the file (and line and field).

mod view_common;

use nalgebra::SVector;
use plant_sim::output::page::encode::decode_f64_base64;
use serde_json::Value;
use std::path::Path;
use view_common::{
    assert_self_contained, fk, json, ok, p, page_data, pose_error, rotation_of, small_campaign,
    view_error,
};

/// Columns of a CSV without quoted fields (envelopes.csv, trajectory.csv): header, rows.
fn plain_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

fn section<'a>(data: &'a Value, title_start: &str) -> &'a Value {
    data["sections"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["title"].as_str().unwrap_or("").starts_with(title_start))
        .unwrap_or_else(|| panic!("no section {title_start:?}"))
}

fn series(chart: &Value, k: usize) -> Vec<Option<f64>> {
    serde_json::from_value(chart["series"][k]["values"].clone()).unwrap()
}

fn near(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-15 * b.abs().max(1e-300)
}

/// Each group's display unit: metres for the base position, degrees for every angle.
fn factor(key: &str) -> f64 {
    if key == "base_position" {
        1.0
    } else {
        180.0 / std::f64::consts::PI
    }
}

fn check_envelopes(dir: &Path, data: &Value) {
    let (header, rows) = plain_csv(&dir.join("envelopes.csv"));
    let groups: Vec<&str> = header
        .iter()
        .filter_map(|h| h.strip_suffix("_p50"))
        .collect();
    assert_eq!(groups.len(), 4, "{header:?}");
    for g in groups {
        let c = section(data, &format!("{}: error envelope", g.replace('_', " ")));
        let x: Vec<f64> = serde_json::from_value(c["x"].clone()).unwrap();
        assert_eq!(x, rows.iter().map(|r| r[0]).collect::<Vec<_>>());
        for (k, band) in ["p0.135", "p50", "p99.865", "max"].iter().enumerate() {
            let col = header
                .iter()
                .position(|h| *h == format!("{g}_{band}"))
                .unwrap();
            for (v, r) in series(c, k).iter().zip(&rows) {
                assert!(near(v.unwrap(), r[col] * factor(g)), "{g} {band}");
            }
        }
    }
}

/// The CDF of each group's final error: the completed runs' own summary.json values, sorted.
fn check_cdfs(dir: &Path, data: &Value, runs: u64, stats: &Value) {
    for g in ["base_position", "base_attitude", "right_arm", "left_arm"] {
        let mut want: Vec<f64> = (0..runs)
            .map(|i| json(&dir.join(format!("run_{i:06}/summary.json"))))
            .filter(|s| s["status"] != "error")
            .map(|s| s["final_error"][g].as_f64().unwrap() * factor(g))
            .collect();
        want.sort_by(f64::total_cmp);
        let c = section(data, &format!("{}: final error, CDF", g.replace('_', " ")));
        let x: Vec<f64> = serde_json::from_value(c["x"].clone()).unwrap();
        let y = series(c, 0);
        let got: Vec<(f64, f64)> = x
            .iter()
            .zip(&y)
            .filter_map(|(x, y)| y.map(|y| (*x, y)))
            .collect();
        assert_eq!(got.len(), want.len());
        for (i, (gx, gy)) in got.iter().enumerate() {
            assert!(near(*gx, want[i]), "{g} run {i}");
            assert_eq!(*gy, (i + 1) as f64 / want.len() as f64);
        }
        let limit = stats["criteria"][format!("final_error.{g}")]
            .as_f64()
            .unwrap()
            * factor(g);
        let req: Vec<f64> = x
            .iter()
            .zip(series(c, 1))
            .filter_map(|(x, v)| v.map(|_| *x))
            .collect();
        assert_eq!(req.len(), 2);
        assert!(req.iter().all(|x| near(*x, limit)), "{g} requirement");
    }
}

/// The replay's frames are rows of the run's trajectory.csv, posed by the controller's FK.
fn check_replay(run_dir: &Path, track: &Value) {
    let (header, rows) = plain_csv(&run_dir.join("trajectory.csv"));
    let q0 = header.iter().position(|h| h.starts_with("q_")).unwrap();
    let frames: Vec<usize> = serde_json::from_value(track["rows"].clone()).unwrap();
    assert_eq!(
        *frames.last().unwrap(),
        rows.len() - 1,
        "the last row is shown"
    );
    let poses = decode_f64_base64(track["poses"].as_str().unwrap()).unwrap();
    let per_frame = 7 * (20 + 2);
    assert_eq!(poses.len(), frames.len() * per_frame);
    for (k, &row) in frames.iter().enumerate() {
        let q = SVector::<f64, 20>::from_fn(|i, _| rows[row][q0 + i]);
        for (b, x) in fk(&q).iter().enumerate() {
            let o = k * per_frame + 7 * b;
            let r = rotation_of([poses[o + 3], poses[o + 4], poses[o + 5], poses[o + 6]]);
            let (dp, dr) = pose_error([poses[o], poses[o + 1], poses[o + 2]], r, x);
            assert!(dp <= 1e-9 && dr <= 1e-12, "frame {k} body {b}");
        }
    }
}

#[test]
fn campaign_page_holds_the_merged_files_numbers() {
    let (dir, worst) = small_campaign("view_campaign");
    let out = ok(&["view", p(&dir)]);
    assert!(out.contains("index.html"), "{out}");
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    println!("page of a 6-run campaign: {} bytes", html.len());
    assert_self_contained(&html);
    let data = page_data(&html);
    let stats = json(&dir.join("stats.json"));
    assert_eq!(data["kind"], "campaign");
    let facts = &data["campaign"];
    assert_eq!(facts["pass"], stats["pass"], "pass count, rate, bounds");
    assert_eq!(facts["criteria"], stats["criteria"]);
    // The worst runs: every criterion's five worst, each once, with the manifest's seed and
    // the command that re-runs it with a trajectory.
    let manifest: Vec<Value> = std::fs::read_to_string(dir.join("manifest.jsonl"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let mut want: Vec<u64> = stats["worst"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|w| w["runs"].as_array().unwrap().iter())
        .map(|r| r["index"].as_u64().unwrap())
        .collect();
    want.sort();
    want.dedup();
    let rows = facts["worst"].as_array().unwrap();
    let mut got: Vec<u64> = rows.iter().map(|r| r["index"].as_u64().unwrap()).collect();
    assert_eq!(got[0], worst, "the worst criterion ratio first");
    got.sort();
    assert_eq!(got, want);
    for r in rows {
        let i = r["index"].as_u64().unwrap();
        assert_eq!(r["seed"], manifest[i as usize]["seed"], "run {i}");
        let cmd = format!(
            "sms-sim mc run {} --only {i} --trajectory-every 10",
            dir.display()
        );
        assert_eq!(r["command"], cmd);
        assert_eq!(
            r["replay"].is_null(),
            i != worst,
            "run {i}: replay only with a trajectory"
        );
    }
    check_envelopes(&dir, &data);
    check_cdfs(&dir, &data, 6, &stats);
    let tracks = data["tracks"].as_array().unwrap();
    assert_eq!(tracks.len(), 1);
    assert_eq!(tracks[0]["label"], format!("run {worst}"));
    check_replay(&dir.join(format!("run_{worst:06}")), &tracks[0]);
    assert!(data["target"].is_object(), "the run's target as a ghost");
    for title in [
        "Pass rate",
        "Criteria",
        "Sensitivity",
        "Statistics per metric",
    ] {
        section(&data, title);
    }
    bad_files_are_named(&dir);
}

/// Edit `file` of `dir` by `edit`, check the page is refused with an error containing each
/// of `want`, and restore the file.
fn refused_with(dir: &Path, file: &str, edit: impl Fn(&str) -> String, want: &[&str]) {
    let path = dir.join(file);
    let good = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, edit(&good)).unwrap();
    let _ = std::fs::remove_file(dir.join("index.html"));
    let e = view_error(dir);
    for w in want {
        assert!(e.contains(w), "{file}: {w:?} not in {e}");
    }
    std::fs::write(&path, good).unwrap();
}

fn bad_files_are_named(dir: &Path) {
    // A number that is not one: file, line, column, text.
    refused_with(
        dir,
        "envelopes.csv",
        |t| {
            let mut lines: Vec<String> = t.lines().map(String::from).collect();
            let mut f: Vec<&str> = lines[2].split(',').collect();
            f[1] = "oops";
            lines[2] = f.join(",");
            lines.join("\n") + "\n"
        },
        &[
            "envelopes.csv: line 3: column '",
            "= 'oops' is not a number",
        ],
    );
    // A missing field of stats.json: the file and the field.
    refused_with(
        dir,
        "stats.json",
        |t| t.replacen("\"lower_95\"", "\"lower_96\"", 1),
        &["stats.json", "lower_95"],
    );
    // A row short of fields in runs.csv: the file and the line.
    refused_with(
        dir,
        "runs.csv",
        |t| {
            let mut lines: Vec<&str> = t.lines().collect();
            lines[3] = "3,0x0,pass";
            lines.join("\n") + "\n"
        },
        &["runs.csv: line 4: 3 fields, the header has"],
    );
    // Not merged: stats.json gone.
    let stats = dir.join("stats.json");
    let kept = std::fs::read(&stats).unwrap();
    std::fs::remove_file(&stats).unwrap();
    let e = view_error(dir);
    assert!(
        e.contains("stats.json: missing") && e.contains("sms-sim mc merge"),
        "{e}"
    );
    std::fs::write(&stats, kept).unwrap();
}
