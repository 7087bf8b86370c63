//! The whole finite-time SDRE step along the paper's regulation against scipy (issue 16's
//! accuracy bar: u within 1e-9 relative of the scipy step). The committed fixture
//! `controller/tests/data/step_scipy.json` (written by `scripts/gen_step_scipy_fixture.py`) holds
//! the consecutive states of the regulation's first 0.3 s (test_support::paper_trajectory) and,
//! at every 25th of them, the u and K(t) of `bench/peers/sdre_step_scipy.py` (Pinocchio's SDC,
//! scipy's CARE, Lyapunov solver and expm). Our controller steps through all the states in
//! order, so the sampled steps are warm ones, as in flight.
//!
//! `cargo test --release -p controller --test step_scipy -- --ignored export_states` writes the
//! states for the generator (to `$STEP_SCIPY_STATES`).

use controller::regulator::Law;
use serde_json::{json, Value};
use test_support::fixtures;
use test_support::regulation::{paper_controller, paper_trajectory};

const FIXTURE: &str = "controller/tests/data/step_scipy.json";
/// States exported (0.3 s at 1 kHz) and the spacing of the scipy samples.
const STATES: usize = 300;
const DT: f64 = 1e-3;

fn rel(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    let n: f64 = b.iter().map(|y| y * y).sum();
    (d / n).sqrt()
}

fn floats(v: &Value, what: &str) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("{FIXTURE}: {what} is not an array"))
        .iter()
        .flat_map(|e| match e.as_array() {
            Some(row) => row.iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>(),
            None => vec![e.as_f64().unwrap_or_else(|| panic!("{FIXTURE}: {what}"))],
        })
        .collect()
}

/// u and K(t) of our step within 1e-9 relative of scipy's at every sampled state.
#[test]
fn step_matches_scipy_along_the_regulation() {
    let fx = fixtures::load_json(FIXTURE);
    let states = fx["x"].as_array().expect("x");
    let times = floats(&fx["t"], "t");
    let samples = fx["samples"].as_array().expect("samples");
    assert!(samples.len() >= 10 && states.len() == times.len());
    let mut ctrl = paper_controller(Law::FiniteTimeSdre);
    let mut next = 0;
    let (mut worst_u, mut worst_k) = (0.0f64, 0.0f64);
    for (k, (x, t)) in states.iter().zip(&times).enumerate() {
        let x = nalgebra::SVector::<f64, 40>::from_column_slice(&floats(x, "x"));
        let x = controller::State::<20>::from_vector(&x);
        let h = ctrl.step(*t, &x);
        assert!(h.ok(), "step {k}: {h:?}");
        let Some(s) = samples.get(next) else { continue };
        if s["index"].as_u64() != Some(k as u64) {
            continue;
        }
        next += 1;
        // K(t) as scipy forms it: row-major, symmetric either way.
        let du = rel(ctrl.u.as_slice(), &floats(&s["u"], "u"));
        let dk = rel(
            ctrl.riccati_matrix().unwrap().as_slice(),
            &floats(&s["K"], "K"),
        );
        assert!(du <= 1e-9, "step {k} (t = {t}): u vs scipy {du:e}");
        assert!(dk <= 1e-9, "step {k} (t = {t}): K(t) vs scipy {dk:e}");
        worst_u = worst_u.max(du);
        worst_k = worst_k.max(dk);
    }
    assert_eq!(next, samples.len(), "every sample index visited");
    eprintln!("worst relative difference to scipy: u {worst_u:.2e}, K(t) {worst_k:.2e}");
}

/// Writes the states and the problem for `scripts/gen_step_scipy_fixture.py`.
#[test]
#[ignore = "fixture generation: run by scripts/gen_step_scipy_fixture.py"]
fn export_states() {
    let out = std::env::var("STEP_SCIPY_STATES").expect("STEP_SCIPY_STATES=path");
    let cfg = test_support::regulation::paper_config(Law::FiniteTimeSdre);
    let traj = paper_trajectory(STATES, DT);
    let v = json!({
        "t": traj.iter().map(|(t, _)| *t).collect::<Vec<_>>(),
        "x": traj.iter().map(|(_, x)| x.iter().copied().collect()).collect::<Vec<Vec<f64>>>(),
        "Q_diag": cfg.q.as_slice(),
        "R_diag": cfg.r.as_slice(),
        "F_diag": cfg.f.as_slice(),
        "x_ref": cfg.x_ref.as_slice(),
        "tf": cfg.tf,
    });
    std::fs::write(&out, serde_json::to_string(&v).unwrap()).unwrap();
}
