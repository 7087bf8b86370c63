//! The control room: the regulators of the paper's section 3 (finite-time SDRE, its
//! infinite-horizon station keeping, LQR) on top of the dynamics and the linear algebra.

pub mod finite_time;
pub mod regulator;
