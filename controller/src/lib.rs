//! Flight controller for the 20-DoF free-flying dual-arm space manipulator of Scalvini et al.,
//! "Finite-time SDRE regulation of anthropomorphic dual-arm space manipulator system in
//! free-flying conditions", Acta Astronautica 2024.
//!
//! `no_std`, no `alloc`: every buffer lives in a caller-owned workspace, every size is a const
//! generic, every fallible call returns a `Result`.
#![no_std]
#![forbid(unsafe_code)]

pub mod christoffel;
pub mod control;
pub mod coriolis;
pub mod crba;
pub mod data;
pub mod energy;
pub mod error;
pub mod fk;
pub mod joint;
pub mod linalg;
pub mod mass_matrix;
pub mod model;
pub mod paper;
pub mod rnea;
pub mod sdc;
pub mod spatial;

pub use control::{finite_time, regulator};
pub use data::Data;
pub use error::{DynamicsError, Input};
pub use model::{Inertia, Joint, JointKind, Model, Pose, ToolFrame};
pub use rnea::ToolWrench;
pub use sdc::{CoriolisChoice, Sdc};

/// Robots built at compile time from the workspace's `models/*.urdf` (one constant per file).
pub mod models {
    use crate::model::{Inertia, Joint, JointKind, Model, Pose, ToolFrame};
    include!(concat!(env!("OUT_DIR"), "/models.rs"));
}
