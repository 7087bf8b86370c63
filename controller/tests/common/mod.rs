//! Shared helpers of the controller's integration tests.
#![allow(dead_code, unused_imports)]

use nalgebra::SMatrix;

pub use test_support::Rng;

/// max |a - b| / max(max |b|, floor).
pub fn rel_err<const R: usize, const C: usize>(
    a: &SMatrix<f64, R, C>,
    b: &SMatrix<f64, R, C>,
    floor: f64,
) -> f64 {
    let scale = b.amax().max(floor);
    (a - b).amax() / scale
}
