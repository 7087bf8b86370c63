//! Flight controller for the 20-DoF free-flying dual-arm space manipulator of Scalvini et al.,
//! "Finite-time SDRE regulation of anthropomorphic dual-arm space manipulator system in
//! free-flying conditions", Acta Astronautica 2024.
//!
//! `no_std`, no `alloc`: every buffer lives in a caller-owned workspace, every size is a const
//! generic, every fallible call returns a `Result`.
#![no_std]
#![forbid(unsafe_code)]

pub mod control;
pub mod dynamics;
pub mod in_place;
pub mod linalg;
pub mod multibody;
pub mod paper;

pub use control::state::{CheckedState, Snapshot, State};
pub use control::{finite_time, regulator};
pub use dynamics::error::{DynamicsError, Input};
pub use dynamics::rnea::ToolWrench;
pub use dynamics::sdc::{CoriolisChoice, Sdc};
pub use multibody::data::Data;
pub use multibody::model::{Inertia, Joint, JointKind, Model, Pose, ToolFrame};

/// Robots built at compile time from the workspace's `models/*.urdf` (one constant per file).
pub mod models {
    use crate::multibody::model::{Inertia, Joint, JointKind, Model, Pose, ToolFrame};
    include!(concat!(env!("OUT_DIR"), "/models.rs"));
}
