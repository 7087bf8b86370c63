//! `sms-sim dynamics`: one JSON state per input line -> M, c, C (paper Eq. 7) and the
//! Christoffel-consistent C per output line; with an optional `"tau"` the line also gets the
//! forward dynamics `"qdd"` from the plant's articulated-body algorithm (not M^-1), in the
//! command's gravity field (zero by default: orbit). M, c and C never contain gravity. A bad line
//! gets an error line; later lines are still answered. Every output line states the coordinate
//! order, `"joints"`: the joint names, depth-first from the root link, siblings in document order.

use crate::aba::{aba_with_gravity, AbaWorkspace};
use controller::dynamics::christoffel::coriolis_matrix_christoffel;
use controller::dynamics::coriolis::coriolis_matrix_pinv;
use controller::dynamics::crba::crba;
use controller::{Data, Model};
use nalgebra::{SMatrix, SVector, Vector3};
use serde::Deserialize;
use serde_json::{json, Value};
use std::io::{BufRead, Write};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StateLine {
    q: Vec<f64>,
    qd: Vec<f64>,
    tau: Option<Vec<f64>>,
}

fn rows<const N: usize>(m: &SMatrix<f64, N, N>) -> Value {
    Value::Array(
        (0..N)
            .map(|i| Value::Array((0..N).map(|j| json!(m[(i, j)])).collect()))
            .collect(),
    )
}

fn vector<const N: usize>(name: &str, v: &[f64]) -> Result<SVector<f64, N>, String> {
    if v.len() != N {
        return Err(format!(
            "field \"{name}\" has {} numbers, expected {N}",
            v.len()
        ));
    }
    Ok(SVector::from_column_slice(v))
}

/// The answer to one input line.
fn answer<const N: usize>(
    model: &Model<N>,
    gravity: &Vector3<f64>,
    data: &mut Data<N>,
    ws: &mut AbaWorkspace<N>,
    line: &str,
) -> Result<Value, String> {
    let s: StateLine = serde_json::from_str(line).map_err(|e| format!("malformed JSON: {e}"))?;
    let q = vector::<N>("q", &s.q)?;
    let qd = vector::<N>("qd", &s.qd)?;
    let tau = s
        .tau
        .as_deref()
        .map(|t| vector::<N>("tau", t))
        .transpose()?;
    crba(model, data, &q).map_err(|e| e.to_string())?;
    let m = rows(&data.mass);
    coriolis_matrix_pinv(model, data, &q, &qd).map_err(|e| e.to_string())?;
    let c: Vec<f64> = data.coriolis_vector.iter().copied().collect();
    let c_paper = rows(&data.coriolis);
    coriolis_matrix_christoffel(model, data, &q, &qd).map_err(|e| e.to_string())?;
    let mut out = json!({"M": m, "c": c, "C": c_paper, "C_christoffel": rows(&data.coriolis)});
    if let Some(tau) = tau {
        let qdd = aba_with_gravity(model, ws, &q, &qd, &tau, gravity).map_err(|e| e.to_string())?;
        out["qdd"] = Value::Array(qdd.iter().map(|x| json!(x)).collect());
    }
    Ok(out)
}

/// Answer every line of `input` on `output` in orbit (no gravity); returns the number of lines
/// answered with an error.
pub fn run<const N: usize>(
    model: &Model<N>,
    input: impl BufRead,
    output: impl Write,
) -> std::io::Result<usize> {
    run_with_gravity(model, &Vector3::zeros(), input, output)
}

/// Answer every line of `input` on `output`, forward dynamics in the field `gravity` (m/s^2, in
/// N); returns the number of lines answered with an error.
pub fn run_with_gravity<const N: usize>(
    model: &Model<N>,
    gravity: &Vector3<f64>,
    input: impl BufRead,
    mut output: impl Write,
) -> std::io::Result<usize> {
    let joints = Value::Array(model.joints.iter().map(|j| json!(j.name)).collect());
    let field = json!([gravity.x, gravity.y, gravity.z]);
    let mut data = Box::new(Data::<N>::new());
    let mut ws = Box::new(AbaWorkspace::<N>::new());
    let mut errors = 0;
    for (k, line) in input.lines().enumerate() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        let mut out = match answer(model, gravity, &mut data, &mut ws, &line) {
            Ok(v) => v,
            Err(e) => {
                errors += 1;
                json!({"error": format!("line {}: {e}", k + 1)})
            }
        };
        out["joints"] = joints.clone();
        out["gravity"] = field.clone();
        writeln!(output, "{out}")?;
    }
    output.flush()?;
    Ok(errors)
}
