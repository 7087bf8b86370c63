//! Host side of the project: models loaded from URDF files at run time, the `sms-sim` command's
//! subcommands, and the independent plant used to check the controller (articulated-body
//! forward dynamics, integrators, zero-order-hold stepping).

pub mod aba;
pub mod care_cmd;
pub mod dynamics_cmd;
pub mod figures;
pub mod integrate;
pub mod model_loader;
pub mod paper;
pub mod plant;
pub mod report;
pub mod run;
pub mod scenario;
pub mod stats;
