//! The whole control step of the 20-DoF robot on the paper's regulation: the warm path equals
//! the cold path along a trajectory, no fallbacks, bad input gives the safe command.

mod regulator_common;

use controller::linalg::CarePath;
use controller::regulator::{Law, Mode, StepError};
use controller::State;
use regulator_common::*;

fn rel(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt();
    let den: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    num / den.max(f64::MIN_POSITIVE)
}

/// Along consecutive 1 ms states of the paper's regulation, the warm-started step (K- only,
/// chord steps with the previous Schur form) gives the K and u of a step solved from scratch
/// (cold CARE every step) to 1e-9 relative, without a fallback.
#[test]
fn warm_path_equals_cold_path_along_a_trajectory() {
    let traj = paper_trajectory(60, 1e-3);
    let mut warm = paper_controller(Law::FiniteTimeSdre);
    let mut cold = paper_controller(Law::FiniteTimeSdre);
    let (mut worst_k, mut worst_u) = (0.0f64, 0.0f64);
    for (k, (t, x)) in traj.iter().enumerate() {
        let hw = warm.step(*t, x);
        cold.reset();
        let hc = cold.step(*t, x);
        assert!(hw.ok() && hc.ok(), "step {k}: {hw:?} / {hc:?}");
        let cw = hw.care.unwrap();
        let cc = hc.care.unwrap();
        assert_eq!(cc.path, CarePath::Cold);
        if k > 0 {
            assert_eq!(cw.path, CarePath::Warm, "step {k}: {cw:?}");
            assert!(cw.fallback.is_none());
            assert!(cw.stabilizing.is_none() && cw.antistabilizing.is_some());
        }
        assert!(
            cw.antistabilizing.unwrap().residual <= 1e-10,
            "step {k}: {cw:?}"
        );
        assert!(hw.lyapunov_residual.unwrap() < 1e-12);
        assert_eq!(hw.mode, Mode::FiniteTime);
        // The step's command (from K(t) v, K(t) not formed) equals X (x_ref - x) with the
        // gain formed from K(t).
        let x_ref = warm.config().x_ref;
        let u_from_gain = *warm.gain_matrix().unwrap() * x.offset_to(&x_ref);
        let dg = rel(u_from_gain.as_slice(), warm.u.as_slice());
        assert!(dg < 1e-12, "step {k}: u from K v vs X dx: {dg:e}");
        let kw = *warm.riccati_matrix().unwrap();
        let kc = *cold.riccati_matrix().unwrap();
        let dk = rel(kw.as_slice(), kc.as_slice());
        let du = rel(warm.u.as_slice(), cold.u.as_slice());
        let (km_w, _) = warm.riccati_solutions();
        let (km_c, _) = cold.riccati_solutions();
        let dkm = rel(km_w.as_slice(), km_c.as_slice());
        worst_k = worst_k.max(dk);
        worst_u = worst_u.max(du);
        assert!(
            dk < 1e-9 && du < 1e-9 && dkm < 1e-9,
            "step {k}: K {dk:e} u {du:e} K- {dkm:e}"
        );
    }
    println!("worst relative difference warm vs cold: K {worst_k:.2e}, u {worst_u:.2e}");
}

#[test]
fn non_finite_state_gives_the_safe_command_and_an_error() {
    let mut c = paper_controller(Law::FiniteTimeSdre);
    let x = State::<20>::zeros();
    assert!(c.step(0.0, &x).ok());
    assert!(c.u.iter().any(|v| *v != 0.0));
    for (bad, (index, in_q)) in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY]
        .into_iter()
        .zip([(27, false), (3, true), (39, false)])
    {
        // x = [q; qd]: entry 27 is qd[7], 3 is q[3], 39 the last rate.
        let mut xb = x;
        if in_q {
            xb.q[index] = bad;
        } else {
            xb.qd[index - 20] = bad;
        }
        let h = c.step(0.001, &xb);
        assert_eq!(h.mode, Mode::Safe);
        assert_eq!(h.error, Some(StepError::NonFiniteState { index }));
        assert!(h.care.is_none());
        assert_eq!(h.source, None);
        assert!(c.u.iter().all(|v| *v == 0.0), "{:?}", c.u);
    }
    let h = c.step(f64::NAN, &x);
    assert_eq!(h.error, Some(StepError::NonFiniteTime));
    assert!(c.u.iter().all(|v| *v == 0.0));
    // And it recovers on the next good state, warm: a bad state touches no solver buffer.
    let h = c.step(0.002, &x);
    assert!(h.ok());
    assert_eq!(h.care.unwrap().path, CarePath::Warm);
}

/// Past Tf the controller keeps station with K+, warm-started from K- + E^-1.
#[test]
fn hand_over_to_station_keeping() {
    let mut c = paper_controller(Law::FiniteTimeSdre);
    let traj = paper_trajectory(5, 1e-3);
    let tf = c.config().tf;
    for (i, (_, x)) in traj.iter().enumerate() {
        // Times just before and after Tf on the same states.
        let t = tf - 2e-3 + i as f64 * 1e-3;
        let h = c.step(t, x);
        assert!(h.ok(), "{h:?}");
        let care = h.care.unwrap();
        if t < tf {
            assert_eq!(h.mode, Mode::FiniteTime);
        } else {
            assert_eq!(h.mode, Mode::StationKeeping);
            assert!(
                care.stabilizing.is_some() && care.antistabilizing.is_none(),
                "{care:?}"
            );
            assert!(care.fallback.is_none(), "{care:?}");
            assert!(care.stabilizing.unwrap().residual <= 1e-10);
            let (_, kp) = c.riccati_solutions();
            let kp = *kp;
            assert!(rel(c.riccati_matrix().unwrap().as_slice(), kp.as_slice()) == 0.0);
        }
    }
}

#[test]
fn a_configuration_that_cannot_fly_is_rejected_naming_the_entry() {
    use controller::models::SMS20;
    use controller::regulator::{ConfigError, Sms20Controller};
    let reject = |c| match Sms20Controller::new(SMS20, c) {
        Ok(_) => panic!("accepted"),
        Err(e) => e,
    };
    let mut c = paper_config(Law::FiniteTimeSdre);
    c.q[7] = -1.0;
    assert_eq!(
        reject(c),
        ConfigError::Weight {
            field: "Q",
            index: 7,
            value: -1.0
        }
    );
    let mut c = paper_config(Law::FiniteTimeSdre);
    c.r[19] = 0.0;
    assert_eq!(
        reject(c),
        ConfigError::Weight {
            field: "R",
            index: 19,
            value: 0.0
        }
    );
    let mut c = paper_config(Law::FiniteTimeSdre);
    c.f[3] = f64::INFINITY;
    assert!(matches!(
        reject(c),
        ConfigError::Weight {
            field: "F",
            index: 3,
            ..
        }
    ));
    let mut c = paper_config(Law::FiniteTimeSdre);
    c.tf = 0.0;
    assert_eq!(reject(c), ConfigError::FinalTime { value: 0.0 });
    let mut c = paper_config(Law::FiniteTimeSdre);
    c.x_ref[2] = f64::NAN;
    assert!(matches!(reject(c), ConfigError::Target { index: 2, .. }));
}
