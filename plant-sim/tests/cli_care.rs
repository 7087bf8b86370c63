//! `sms-sim care` on problems with known solutions, and its errors.

use serde_json::Value;
use std::io::Write;
use std::process::{Command, Stdio};

fn care(input: &str) -> (Value, Option<i32>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sms-sim"))
        .arg("care")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("sms-sim starts");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    (
        serde_json::from_slice(&out.stdout).expect("one JSON document"),
        out.status.code(),
    )
}

#[test]
fn double_integrator_has_its_closed_form() {
    // A = [[0,1],[0,0]], B = [0;1], Q = I, R = 1: K+ = [[sqrt3, 1], [1, sqrt3]], K- = -[[sqrt3, -1], [-1, sqrt3]]
    // (K- is the negated stabilising solution of the problem with -A).
    let (v, code) = care(r#"{"A": [[0,1],[0,0]], "B": [[0],[1]], "Q": [[1,0],[0,1]], "R": [[1]]}"#);
    assert_eq!(code, Some(0));
    let s3 = 3f64.sqrt();
    let kp = [[s3, 1.0], [1.0, s3]];
    let km = [[-s3, 1.0], [1.0, -s3]];
    for i in 0..2 {
        for j in 0..2 {
            assert!(
                (v["stabilizing"][i][j].as_f64().unwrap() - kp[i][j]).abs() < 1e-12,
                "{v}"
            );
            assert!(
                (v["antistabilizing"][i][j].as_f64().unwrap() - km[i][j]).abs() < 1e-12,
                "{v}"
            );
        }
    }
    assert!(v["residual_stabilizing"].as_f64().unwrap() < 1e-12);
    assert!(v["residual_antistabilizing"].as_f64().unwrap() < 1e-12);
    assert!(v["antistabilizing_error"].is_null(), "{v}");
}

#[test]
fn a_64_state_problem_is_solved() {
    // A chain of 32 double integrators with a weak coupling, m = 32: the size limit of the command.
    let n = 64;
    let m = 32;
    let a: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if j == i + 1 && i % 2 == 0 {
                        1.0
                    } else if j == i && i % 2 == 1 {
                        -0.01 * i as f64
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    let b: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..m)
                .map(|j| if i == 2 * j + 1 { 1.0 } else { 0.0 })
                .collect()
        })
        .collect();
    let q: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
        .collect();
    let r: Vec<Vec<f64>> = (0..m)
        .map(|i| (0..m).map(|j| if i == j { 0.5 } else { 0.0 }).collect())
        .collect();
    let input = serde_json::json!({"A": a, "B": b, "Q": q, "R": r}).to_string();
    let (v, code) = care(&input);
    assert_eq!(code, Some(0), "{v}");
    assert!(v["residual_stabilizing"].as_f64().unwrap() <= 1e-10);
    assert!(v["residual_antistabilizing"].as_f64().unwrap() <= 1e-10);
    assert_eq!(v["stabilizing"].as_array().unwrap().len(), 64);
}

#[test]
fn malformed_and_unsolvable_problems_exit_nonzero_with_a_reason() {
    let (v, code) = care(r#"{"A": [[0,1],[0,0]], "B": [[0],[1]], "Q": [[1,0],[0,1]]}"#);
    assert_eq!(code, Some(1));
    assert!(v["error"].as_str().unwrap().contains("`R`"), "{v}");
    let (v, code) = care(r#"{"A": [[0,1],[0,0]], "B": [[0],[1]], "Q": [[1,0]], "R": [[1]]}"#);
    assert_eq!(code, Some(1));
    assert!(v["error"].as_str().unwrap().contains("Q has 1 rows"), "{v}");
    // Uncontrollable unstable mode: x1' = x1 with no input reaching it has no stabilising solution.
    let (v, code) =
        care(r#"{"A": [[1,0],[0,-1]], "B": [[0],[1]], "Q": [[1,0],[0,1]], "R": [[1]]}"#);
    assert_eq!(code, Some(1), "{v}");
    assert!(v["error"].as_str().unwrap().contains("stabilising"), "{v}");
}

#[test]
fn carex_1_2_gives_k_plus_and_reports_k_minus_absent() {
    // CAREX 1.2 (BB01AD; Laub 1979, Ex. 2): (A, B) has the uncontrollable stable mode -0.5, so
    // the anti-stabilising solution cannot exist; K+ = (1 + sqrt 2) Q exactly.
    let (v, code) =
        care(r#"{"A": [[4,3],[-4.5,-3.5]], "B": [[1],[-1]], "Q": [[9,6],[6,4]], "R": [[1]]}"#);
    assert_eq!(code, Some(0), "{v}");
    let q = [[9.0, 6.0], [6.0, 4.0]];
    for i in 0..2 {
        for j in 0..2 {
            let exact = (1.0 + 2f64.sqrt()) * q[i][j];
            let got = v["stabilizing"][i][j].as_f64().unwrap();
            assert!((got - exact).abs() <= 1e-10 * exact.abs(), "{v}");
        }
    }
    assert!(v["residual_stabilizing"].as_f64().unwrap() <= 1e-10, "{v}");
    assert_eq!(v["accuracy_stabilizing"], "converged", "{v}");
    assert!(v["antistabilizing"].is_null(), "{v}");
    assert!(v["residual_antistabilizing"].is_null(), "{v}");
    assert!(
        v["antistabilizing_error"]
            .as_str()
            .unwrap()
            .contains("no anti-stabilising solution"),
        "{v}"
    );
}

/// The CAREX problems of `controller/tests/data/carex_fixtures.json` (every BB01AD example and
/// sweep point) that fit the command (n <= 64), each as a JSON problem on stdin.
fn carex_problems() -> Vec<(String, String, serde_json::Value)> {
    let fx = test_support::fixtures::load_json("controller/tests/data/carex_fixtures.json");
    let dense = |v: &Value| {
        let (r, c) = (v["rows"].as_u64().unwrap(), v["cols"].as_u64().unwrap());
        let mut m = vec![vec![0.0f64; c as usize]; r as usize];
        for e in v["ij"].as_array().unwrap() {
            m[e[0].as_u64().unwrap() as usize][e[1].as_u64().unwrap() as usize] =
                e[2].as_f64().unwrap();
        }
        m
    };
    fx["cases"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["n"].as_u64().unwrap() <= plant_sim::commands::care::MAX_N as u64)
        .map(|c| {
            let input = serde_json::json!({
                "A": dense(&c["A"]), "B": dense(&c["B"]), "Q": dense(&c["Q"]), "R": dense(&c["R"]),
            });
            (
                c["name"].as_str().unwrap().to_string(),
                input.to_string(),
                c.clone(),
            )
        })
        .collect()
}

/// `sms-sim care` exits 0 with K+ wherever scipy solves (the rotating axle 4.4 through the
/// balanced fallback), its reported residual within max(1e-10, 10 x scipy's) where the fixture
/// has scipy's residual, K- either a matrix or null with its reason; exit 1 with an error where
/// no stabilising solution exists (2.5, eps = 0).
#[test]
fn carex_problems_exit_0_wherever_scipy_solves() {
    let problems = carex_problems();
    assert!(problems.len() >= 60, "{} problems", problems.len());
    let mut wrong = Vec::new();
    for (name, input, case) in &problems {
        let (v, code) = care(input);
        let none_exists = !case["no_stabilizing_solution"].is_null();
        let scipy_solves = case["scipy"]["Kp_absent"].is_null();
        if none_exists && !(code == Some(1) && v["error"].is_string()) {
            wrong.push(format!(
                "{name}: expected exit 1 with an error, got {code:?}"
            ));
        }
        if none_exists || !scipy_solves {
            continue;
        }
        let bound = case["scipy"]["residual_Kp"]
            .as_f64()
            .map_or(1e-8, |s| (10.0 * s).max(1e-10));
        if name.starts_with("4.4") && v["coordinates"] != "balanced" {
            wrong.push(format!(
                "{name}: expected the balanced fallback, got {}",
                v["coordinates"]
            ));
        }
        let n = case["n"].as_u64().unwrap() as usize;
        let km_consistent = match (&v["antistabilizing"], &v["antistabilizing_error"]) {
            (Value::Array(rows), Value::Null) => rows.len() == n,
            (Value::Null, Value::String(_)) => true,
            _ => false,
        };
        if code != Some(0)
            || v["stabilizing"].as_array().map(Vec::len) != Some(n)
            || !(v["residual_stabilizing"].as_f64().unwrap_or(1.0) <= bound.min(1e-8))
            || !km_consistent
        {
            wrong.push(format!(
                "{name}: exit {code:?}: {}",
                v.to_string().chars().take(300).collect::<String>()
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}
