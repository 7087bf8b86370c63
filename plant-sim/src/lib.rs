//! Host side of the project, in three rooms:
//! - the simulation (this crate's root modules): models loaded from URDF files at run time
//!   (`model_loader`), the independent plant used to check the controller (`aba`
//!   articulated-body forward dynamics, `integrate`, `plant` zero-order-hold stepping),
//!   scenario files (`scenario`), the closed-loop run (`run`, with the per-tick law or the two-rate law of `two_rate`),
//!   campaign realism (`actuators`, `sensors`, the per-run `setup` and its `dispersion`) and
//!   order statistics (`stats`);
//! - `commands`: the `sms-sim` subcommands (`run`, `compare`, `dynamics`, `care`, `gain-sweep`,
//!   `mc`, `view`);
//! - `output`: the formats a run writes and a person reads (CSV, JSON summary, tables beside
//!   the paper's, figures, the self-contained HTML pages of `output::page`).

pub mod aba;
pub mod actuators;
pub mod commands;
pub mod dispersion;
pub mod integrate;
pub mod model_loader;
pub mod output;
pub mod pbh;
pub mod plant;
pub mod run;
pub mod scenario;
pub mod sensors;
pub mod setup;
pub mod stats;
pub mod two_rate;
