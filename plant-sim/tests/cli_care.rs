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
