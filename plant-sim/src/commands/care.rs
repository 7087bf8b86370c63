//! `sms-sim care`: one CARE problem as JSON on stdin, both solutions and their residuals as JSON
//! on stdout, by the same generic solver that flies (`controller::linalg::CareWorkspace`), here
//! on heap-backed `Dyn` matrices. Only K+ is required: without K-, `"antistabilizing": null`
//! and `"antistabilizing_error"` says why (exit 0); `"accuracy_*"` is `"converged"` or
//! `"accepted"` (see `CareOptions::usable`). Where the plain cold solve fails, the cold solve in
//! balanced coordinates (`CareWorkspace::solve_cold_balanced`) runs, and `"coordinates"` says
//! which one answered (`"original"` or `"balanced"`). K+ then gets one Newton step on the
//! compensated residual (`CareWorkspace::refine_stabilizing_precise`), kept where it pays.

use controller::linalg::{
    Accuracy, BalancedScratch, CareOptions, CareWorkspace, SolutionReport, Weight,
};
use nalgebra::{DMatrix, Dyn};
use serde::Deserialize;
use serde_json::{json, Value};

/// Largest state dimension accepted.
pub const MAX_N: usize = 64;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
struct Problem {
    A: Vec<Vec<f64>>,
    B: Vec<Vec<f64>>,
    Q: Vec<Vec<f64>>,
    R: Vec<Vec<f64>>,
}

fn matrix(
    name: &str,
    rows: &[Vec<f64>],
    nrows: usize,
    ncols: usize,
) -> Result<DMatrix<f64>, String> {
    if rows.len() != nrows {
        return Err(format!("{name} has {} rows, expected {nrows}", rows.len()));
    }
    for (i, r) in rows.iter().enumerate() {
        if r.len() != ncols {
            return Err(format!(
                "{name} row {i} has {} entries, expected {ncols}",
                r.len()
            ));
        }
        if let Some(j) = r.iter().position(|v| !v.is_finite()) {
            return Err(format!("{name}[{i}][{j}] is not finite"));
        }
    }
    Ok(DMatrix::from_fn(nrows, ncols, |i, j| rows[i][j]))
}

fn rows(m: &DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|i| Value::Array((0..m.ncols()).map(|j| json!(m[(i, j)])).collect()))
            .collect(),
    )
}

/// Solve the problem in `input`; `Err` carries the message for `{"error": ...}`.
pub fn solve(input: &str) -> Result<Value, String> {
    let p: Problem = serde_json::from_str(input).map_err(|e| format!("malformed JSON: {e}"))?;
    let n = p.A.len();
    if n == 0 || n > MAX_N {
        return Err(format!("A has {n} rows: n must be 1 to {MAX_N}"));
    }
    let m = p.B.first().map_or(0, |r| r.len());
    if m == 0 || m > n {
        return Err(format!("B has {m} columns: m must be 1 to n = {n}"));
    }
    let a = matrix("A", &p.A, n, n)?;
    let b = matrix("B", &p.B, n, m)?;
    let q = matrix("Q", &p.Q, n, n)?;
    let r = matrix("R", &p.R, m, m)?;
    let q = Weight::dense(&q).map_err(|e| e.to_string())?;
    let mut ws = CareWorkspace::new(Dyn(n), Dyn(m), Dyn(2 * n)).map_err(|e| e.to_string())?;
    let opts = CareOptions::default();
    // The flown solver first, so that its answer is the one reported wherever it has one; the
    // balanced coordinates only where it fails (badly scaled data, CAREX 4.4), reporting the
    // first error when both fail.
    let mut scratch = BalancedScratch::new(Dyn(n), Dyn(m));
    let (mut rep, coordinates) = match ws.solve_cold(&a, &b, q, &r, &opts) {
        Ok(rep) => (rep, "original"),
        Err(e) => {
            let rep = ws
                .solve_cold_balanced(&a, &b, q, &r, &opts, &mut scratch)
                .map_err(|_| e.to_string())?;
            (rep, "balanced")
        }
    };
    // One more Newton step on the compensated residual, kept where it lowers the residual
    // (CAREX 2.4: a closed-loop eigenvalue at -1.4e-7 turns the residual's rounding into error).
    if let Some(plus) = rep.stabilizing {
        rep.stabilizing = Some(
            ws.refine_stabilizing_precise(plus, &a, q, &opts, &mut scratch)
                .map_err(|e| e.to_string())?,
        );
    }
    let accuracy = |s: Option<SolutionReport>| {
        s.map(|s| match s.accuracy {
            Accuracy::Converged => "converged",
            Accuracy::Accepted => "accepted",
        })
    };
    Ok(json!({
        "stabilizing": rows(ws.stabilizing()),
        "antistabilizing": rep.antistabilizing.map(|_| rows(ws.antistabilizing())),
        "antistabilizing_error": rep.antistabilizing_error.map(|e| e.to_string()),
        "residual_stabilizing": rep.stabilizing.map(|s| s.residual),
        "residual_antistabilizing": rep.antistabilizing.map(|s| s.residual),
        "accuracy_stabilizing": accuracy(rep.stabilizing),
        "accuracy_antistabilizing": accuracy(rep.antistabilizing),
        "coordinates": coordinates,
        "iterations": {
            "sign": rep.sign_iterations,
            "newton_stabilizing": rep.stabilizing.map(|s| s.iterations),
            "newton_antistabilizing": rep.antistabilizing.map(|s| s.iterations),
        },
    }))
}
