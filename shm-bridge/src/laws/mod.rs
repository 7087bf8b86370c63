//! The plants and flight laws the bridge runs, behind its two seams ([`seams`]):
//! - [`demo`]: the demonstration pair (double integrators under a PD law) and a deliberate
//!   compute overrun;
//! - [`scenario`]: the real pair of a scenario file, the plant-sim plant and the controller
//!   crate's regulator in one task;
//! - [`two_task`]: the same regulator as a command task and a gain task on two threads;
//! - [`two_rate`]: its in-process reference, the simulator's one two-rate law
//!   (`plant_sim::two_rate`) in one thread;
//! - [`pil`]: the flight image on an emulated flight processor as the law (`--flight`).

pub mod demo;
pub mod pil;
pub mod scenario;
pub mod seams;
pub mod two_rate;
pub mod two_task;
