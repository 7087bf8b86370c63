//! Shared fixtures of the benchmarks: a fixed, non-trivial state of the 20-DoF robot, the same
//! one `scripts/pinocchio_bench.py` times Pinocchio at, for the side-by-side; and the
//! measurement rig of the bench binaries ([`rig`]).

pub mod rig;

use nalgebra::SVector;

/// Joint values of the benchmark state (m, rad), in the controller's coordinate order:
/// base px py pz rx ry rz, right arm 1..7, left arm 1..7. Arbitrary fixed values in the
/// ranges of the controller's tests (base within 2 m and 1 rad, arm joints within 2 rad, rates
/// within 1), no zeros and no symmetry between the arms, written out so the Python side uses
/// the very same numbers.
pub const Q: [f64; 20] = [
    0.62, -1.37, 0.41, 0.53, -0.28, 0.91, //
    -1.12, 0.47, 1.63, -0.85, 0.36, -1.48, 0.72, //
    0.95, -0.61, -1.27, 1.18, -0.44, 0.83, -0.19,
];
/// Joint rates (m/s, rad/s).
pub const QD: [f64; 20] = [
    0.31, -0.72, 0.15, -0.44, 0.27, 0.66, //
    -0.58, 0.83, -0.21, 0.49, -0.94, 0.12, 0.77, //
    0.36, -0.67, 0.92, -0.35, 0.58, -0.81, 0.24,
];
/// Joint accelerations (m/s^2, rad/s^2).
pub const QDD: [f64; 20] = [
    -0.22, 0.54, -0.87, 0.13, 0.69, -0.41, //
    0.78, -0.33, 0.46, -0.95, 0.18, 0.62, -0.57, //
    -0.29, 0.84, -0.16, 0.71, -0.63, 0.38, -0.92,
];

pub fn state() -> (SVector<f64, 20>, SVector<f64, 20>, SVector<f64, 20>) {
    (
        SVector::from_column_slice(&Q),
        SVector::from_column_slice(&QD),
        SVector::from_column_slice(&QDD),
    )
}
