//! Shared by the regulator tests: the paper's regulation of section 5.2 from `test_support`
//! (built from `controller::paper`: Table 3 weights, F = 20 Q) and its short closed loop on the
//! controller's own dynamics.
#![allow(dead_code, unused_imports)]

pub use test_support::regulation::{paper_config, paper_controller, paper_trajectory, plant_step};
