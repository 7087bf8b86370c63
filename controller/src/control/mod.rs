//! The control room: the regulators of the paper's section 3 (finite-time SDRE, its
//! infinite-horizon station keeping, LQR) on top of the dynamics and the linear algebra, as two
//! pieces that run in one task or two:
//! - [`gain_solver`]: the slow gain solve, state snapshot -> X (SDC, CARE, finite time);
//! - [`command`]: the fast command law u = X (x_ref - x) with the degraded modes;
//! - [`handover`]: the lock-free seqlock double buffer that carries the [`gain::Gain`] between
//!   them;
//! - [`regulator`]: the configuration and the single-task step built from the two;
//! - [`health`]: modes, errors and health reports; [`finite_time`]: the finite-time Riccati
//!   solution.

pub mod command;
pub mod finite_time;
pub mod gain;
pub mod gain_solver;
pub mod handover;
pub mod health;
pub mod regulator;
