//! The control room: the regulators of the paper's section 3 (finite-time SDRE, its
//! infinite-horizon station keeping, LQR) on top of the dynamics and the linear algebra, as two
//! pieces that run in one task or two:
//! - [`state`]: the state x = [q; qd], checked once where it enters ([`state::CheckedState`]);
//! - [`gain_solver`]: the slow gain solve, state snapshot -> X (SDC, CARE, finite time);
//! - [`command`]: the fast command law u = X (x_ref - x) with the degraded modes;
//! - [`arming`]: the LQR fallback and the cold first gain, before the clock starts;
//! - [`handover`]: the lock-free seqlock double buffer that carries the [`gain::Gain`] between
//!   them, and [`state_handover`] the seqlock that carries the checked state the other way;
//! - [`regulator`]: the configuration and the single-task step built from the two;
//! - [`health`]: modes, errors and health reports; [`finite_time`]: the finite-time Riccati
//!   solution.

pub mod arming;
pub mod command;
pub mod compensation;
pub mod config;
pub mod finite_time;
pub mod gain;
pub mod gain_solver;
pub mod handover;
pub mod health;
pub mod latency;
pub mod prediction;
pub mod regulator;
pub mod state;
pub mod state_handover;

// How the pieces are called (issue 13):
//
// Every state is checked once where it enters: `let checked = state.check(stamp)`; a rejected
// state gets `law.safe_command(stamp, error, &mut u)`, a checked one goes on as the proof.
//
// Two tasks on one controller core (sms-flight): share one `GainHandover` and one
// `StateHandover` (e.g. in an `Arc` or a `static`), `arming::arm(&mut solver, &mut law,
// checked)` once, then
//   gain thread (lower SCHED_FIFO priority), owns `GainSolver` and `handover.publisher()`:
//     loop { let snapshot = state_handover.read() (newest checked state);
//            match solver.solve(snapshot.checked()) {
//                Ok(_) => { publisher.publish(solver.gain().unwrap()); }
//                Err(e) => { publisher.report_failure(); log e } } }
//   command thread (higher priority), owns `CommandLaw` and `state_handover.writer()`:
//     on each state: checked; writer.write(checked); law.refresh(&handover);
//     let h = law.command(checked, &mut u);
//     // h.gain_age.ticks / seconds, h.source (Fresh / Held / Fallback), h.mode, h.error
// The command never waits for the solver: `refresh` is a bounded copy, `command` one product.
//
// Two rates in one thread (`plant_sim::two_rate`, run by sms-sim with a gain period and by the
// bridge's in-process reference of a two-task run: a snapshot every P ticks, its gain applied
// from L ticks later, as the gain task above takes a state and publishes when solved): take
// the snapshot (`checked.snapshot()`) on ticks k with k % P == 0; on ticks k with k >= L and
// (k - L) % P == 0 call `solver.solve(snapshot[k - L].checked())` and on success
// `law.accept(solver.gain().unwrap())` (on failure `law.note_failed_solve()`); every tick
// `law.command(checked[k], &mut u)`. P = 1, L = 0 is the per-tick law up to the rounding of
// u = X dx (the paper-exact single-task `regulator::Controller::step` keeps R^-1 B' (K(t) dx)).
