//! The gain task: thread mode, the lowest priority, solving continuously. It takes the newest
//! state snapshot the command task left, solves its gain (`sms20_gain_solve`: SDC, CARE,
//! finite time, X, published through the controller's seqlock hand-over, which the command
//! task reads under its interrupt), reports the solve, and starts again; it sleeps (`wfi`)
//! only when no newer snapshot exists.
//!
//! The snapshot and the report are each one small record shared with the command task, copied
//! inside a critical section (a few hundred instructions with interrupts masked; the command
//! task's interrupt waits at most that long, which its latency figure includes). The gain
//! itself crosses by the controller's lock-free hand-over, never under a mask.

use crate::cell::Shared;
use crate::platform;
use crate::slot;
use core::sync::atomic::{AtomicBool, Ordering};
use flight_image::link::{inject, GainReport, State};
use flight_image::{sms20_gain_solve, Sms20GainHealth, SMS20_OK, SMS20_STATES};

/// The newest state the command task accepted (tick, time, state, injected faults), and
/// whether the gain task has taken it.
struct Snapshot {
    state: Option<State>,
    taken: bool,
}

static SNAPSHOT: Shared<Snapshot> = Shared::new(Snapshot {
    state: None,
    taken: false,
});
static REPORT: Shared<GainReport> = Shared::new(GainReport {
    solves: 0,
    status: 0,
    error: 0,
    error_index: -1,
    published: 0,
    failed: 0,
    care: 0,
    care_iterations: 0,
    snapshot_tick: 0,
    serial: 0,
    instructions: 0,
    duration_ns: 0,
    end_clock_ns: 0,
});
/// Set by the command task on the host's `Stop`: the gain task ends after its solve.
pub static STOP: AtomicBool = AtomicBool::new(false);

/// The command task's side: a newer state for the gain task.
pub fn offer(s: &State) {
    SNAPSHOT.with(|snap| {
        snap.state = Some(*s);
        snap.taken = false;
    });
}

/// The command task's side: the newest report.
pub fn latest_report() -> GainReport {
    REPORT.with(|r| *r)
}

/// The gain task's side: the snapshot if it is new.
fn take() -> Option<State> {
    SNAPSHOT.with(|snap| {
        if snap.taken {
            return None;
        }
        snap.taken = true;
        snap.state
    })
}

/// Solve one snapshot and report it. The solve's own instructions exclude the command task's,
/// which preempts it (`crate::command::task_instructions`).
fn solve(s: &State) {
    let mut x: [f64; SMS20_STATES] = s.x;
    if s.inject & inject::FAIL_GAIN_SOLVE != 0 {
        x[0] = f64::NAN;
    }
    // SAFETY: every field is an integer or a float: zero is a value of each.
    let mut health: Sms20GainHealth = unsafe { core::mem::zeroed() };
    let (c0, i0, h0) = (
        platform::clock_ns(),
        platform::instructions(),
        crate::command::task_instructions(),
    );
    // SAFETY: the slot was armed; x and health are live and of the sizes required.
    let status = unsafe { sms20_gain_solve(slot(), s.tick, s.t, x.as_ptr(), &mut health) };
    let (c1, i1, h1) = (
        platform::clock_ns(),
        platform::instructions(),
        crate::command::task_instructions(),
    );
    REPORT.with(|r| {
        r.solves += 1;
        r.status = status;
        r.error = health.error;
        r.error_index = health.error_index;
        if status == SMS20_OK {
            r.published += 1;
        } else {
            r.failed += 1;
        }
        r.care = health.care_path | (health.care_fallback << 8);
        r.care_iterations = health.care_iterations_plus + health.care_iterations_minus;
        r.snapshot_tick = s.tick;
        r.serial = health.serial;
        r.instructions = (i1 - i0).saturating_sub(h1 - h0);
        r.duration_ns = c1 - c0;
        r.end_clock_ns = c1;
    });
}

/// The gain task: until the host stops the run. With no new snapshot it sleeps with
/// interrupts masked (`wfi` wakes on a pending interrupt all the same), so that a snapshot
/// offered between the look and the sleep cannot be slept through.
pub fn run() {
    while !STOP.load(Ordering::Relaxed) {
        let next = platform::critical(|| {
            let s = take();
            if s.is_none() {
                platform::wait_for_interrupt();
            }
            s
        });
        if let Some(s) = next {
            solve(&s);
        }
    }
}
