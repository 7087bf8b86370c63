//! The control steps that `scripts/step_instructions.sh` counts with callgrind (issue 16): the
//! paper's regulation is recorded (as in `step_distribution`), then a fresh controller steps
//! through the first `--steps` recorded states in order inside [`counted_steps`], the one
//! function callgrind collects (`--collect-atstart=no --toggle-collect=...counted_steps*`), so
//! the recording, set-up and output are not counted. No timing: instruction counts are the
//! measure (deterministic on a shared machine).
//!
//!     cargo run --release -p bench --bin step_instructions -- [--steps 300]

use bench::rig;
use controller::regulator::Sms20Controller;
use std::hint::black_box;

fn main() {
    let steps: usize = rig::arg("--steps")
        .map(|v| v.parse().expect("--steps N"))
        .unwrap_or(300);
    assert!(steps > 0, "--steps must be positive");
    let (traj, _) = rig::record_trajectory(steps);
    let mut ctrl = rig::controller(&rig::scenario());
    let (errors, cold) = counted_steps(&mut ctrl, &traj[..steps.min(traj.len())]);
    println!(
        "step_instructions: {} steps, {} errors, {} cold CARE solves",
        steps.min(traj.len()),
        errors,
        cold
    );
}

/// The counted region: one pass of control steps through the recorded states, the first one
/// cold. Returns the steps that reported an error and the cold CARE solves.
#[inline(never)]
fn counted_steps(ctrl: &mut Sms20Controller, traj: &[rig::TrajectoryPoint]) -> (usize, usize) {
    let mut errors = 0;
    let mut cold = 0;
    for p in traj {
        let h = ctrl.step(black_box(p.t), black_box(&p.x));
        black_box(&ctrl.u);
        errors += usize::from(h.error.is_some());
        cold += usize::from(
            h.care
                .is_some_and(|c| c.path == controller::linalg::CarePath::Cold),
        );
    }
    (errors, cold)
}
