//! The controller built where it lies: the all-zero `UNCONFIGURED` constant, then `configure`
//! in place (what the C interface's `sms20_init` does to a caller's slot, so that arming needs
//! no stack temporaries of the controller's size). Checked against controllers built by value
//! (`Controller::new`), the reference the scenario hashes were recorded with.

mod regulator_common;

use controller::control::arming::ArmError;
use controller::control::command::CommandOptions;
use controller::linalg::LinalgError;
use controller::models::SMS20;
use controller::regulator::{ConfigError, Health, Law, Mode, Sms20Controller, StepError};
use regulator_common::*;

/// An unconfigured controller (or one whose `configure` failed) commands the safe, zero force
/// (it has no gain); it cannot be armed, and says why.
#[test]
fn an_unconfigured_controller_commands_the_safe_force() {
    let mut c = Box::new(Sms20Controller::UNCONFIGURED);
    let traj = paper_trajectory(2, 1e-3);
    let (t, x) = traj[1];
    let safe = |c: &Sms20Controller, h: &Health| {
        !h.ok()
            && h.mode == Mode::Safe
            && h.error == Some(StepError::NoGain)
            && c.u.iter().all(|&v| v == 0.0)
    };
    let h = c.step(t, &x);
    assert!(safe(&c, &h), "{h:?}");
    assert!(matches!(
        c.arm(t, &x),
        Err(ArmError::Fallback(StepError::Solver(
            LinalgError::NotReady { .. }
        )))
    ));

    // A rejected configuration names the field and leaves the controller unconfigured.
    let mut bad = paper_config(Law::FiniteTimeSdre);
    bad.r[3] = 0.0;
    match c.configure(&SMS20, &bad, CommandOptions::default()) {
        Err(ConfigError::Weight { field, index, .. }) => assert_eq!((field, index), ("R", 3)),
        other => panic!("expected the R[3] rejection, got {other:?}"),
    }
    let h = c.step(t, &x);
    assert!(safe(&c, &h), "{h:?}");
}

/// `configure` in place is a new run: a controller configured from the constant, flown, and
/// configured again flies the paper's regulation bit for bit as a controller built by value
/// (`Controller::new`) does, every command and mode.
#[test]
fn configured_in_place_flies_as_built_by_value() {
    let traj = paper_trajectory(12, 1e-3);
    let config = paper_config(Law::FiniteTimeSdre);
    let mut by_value = paper_controller(Law::FiniteTimeSdre);
    let mut in_place = Box::new(Sms20Controller::UNCONFIGURED);
    in_place
        .configure(&SMS20, &config, CommandOptions::default())
        .expect("configure");
    // Fly part of the run once, so that the second configure has a warm start, gains, a
    // history and a tick count to forget.
    for (t, x) in &traj[..7] {
        assert!(in_place.step(*t, x).ok());
    }
    in_place
        .configure(&SMS20, &config, CommandOptions::default())
        .expect("configure again");
    for (k, (t, x)) in traj.iter().enumerate() {
        let (hv, hp) = (by_value.step(*t, x), in_place.step(*t, x));
        assert!(hv.ok() && hp.ok(), "step {k}: {hv:?} / {hp:?}");
        assert_eq!(hv.mode, hp.mode, "step {k}");
        assert_eq!(hv.care.map(|c| c.path), hp.care.map(|c| c.path), "step {k}");
        for (a, b) in by_value.u.iter().zip(in_place.u.iter()) {
            assert_eq!(a.to_bits(), b.to_bits(), "step {k}: u {a} vs {b}");
        }
    }
}
