//! The paper's regulation problem (section 5.2 and Table 3), defined once: the flight image's
//! defaults, the tests and the shipped scenario files (`scenarios/paper_regulation.toml`, checked
//! against these constants by `plant-sim/tests/scenario_files.rs`) all use it.
//!
//! Weights exactly as printed: Q = diag(10 x6, 8 x14, 1 x20), R = diag(1e-3 x6, 10 x14),
//! F = 20 Q; Tf = 10 s; the target pose of section 5.2 at rest.

use crate::control::config::{Config, Law};
use crate::control::state::State;
use crate::linalg::CareOptions;
use crate::CoriolisChoice;
use nalgebra::SVector;

/// Joints of the paper's robot (a 6-DoF free base and two 7-DoF arms) and its state size.
pub const DOF: usize = 20;
pub const STATES: usize = 2 * DOF;

/// Final time of the finite-time problem, s.
pub const TF: f64 = 10.0;

/// The terminal weight of Table 3 as a multiple of Q.
pub const F_OVER_Q: f64 = 20.0;

/// Diagonal of Q (Table 3): 10 on the base pose, 8 on the arm joints, 1 on every velocity.
pub const Q_DIAG: [f64; STATES] = runs([(10.0, 6), (8.0, 14), (1.0, 20)]);

/// Diagonal of R (Table 3): 1e-3 on the base forces and torques, 10 on the arm joints.
pub const R_DIAG: [f64; DOF] = runs([(1e-3, 6), (10.0, 14), (0.0, 0)]);

/// Target of section 5.2 as printed: base position in m, base attitude and arm joints in deg.
pub const TARGET_PRINTED: [f64; DOF] = [
    1.0, 0.0, 1.0, 40.0, 0.0, -25.0, // base
    -60.0, -25.0, 10.0, -45.0, -15.0, 25.0, 0.0, // right arm
    -60.0, 25.0, -10.0, -45.0, 15.0, -25.0, 0.0, // left arm
];

/// Number of leading coordinates of [`TARGET_PRINTED`] in metres (the base position); the rest
/// are angles in degrees.
pub const PRINTED_IN_METRES: usize = 3;

/// The target joint positions in SI units (m, rad), converted as the scenario parser does.
pub fn target_q() -> SVector<f64, DOF> {
    SVector::from_fn(|i, _| {
        let v = TARGET_PRINTED[i];
        if i < PRINTED_IN_METRES {
            v
        } else {
            v.to_radians()
        }
    })
}

/// The regulator configuration of the paper's regulation with `law`: Table 3 weights, Tf, the
/// section 5.2 target at rest, the paper's Coriolis factorisation (Eq. 7).
pub fn regulation_config(law: Law) -> Config<DOF, STATES> {
    let q = SVector::from(Q_DIAG);
    let x_ref = State::new(target_q(), SVector::zeros()).to_vector();
    Config {
        law,
        q,
        r: SVector::from(R_DIAG),
        f: q * F_OVER_Q,
        tf: TF,
        x_ref,
        coriolis: CoriolisChoice::PseudoInverse,
        care: CareOptions::default(),
    }
}

/// A diagonal written as three `(value, count)` runs.
const fn runs<const K: usize>(r: [(f64, usize); 3]) -> [f64; K] {
    let mut v = [0.0; K];
    let mut i = 0;
    let mut run = 0;
    while run < r.len() {
        let mut c = 0;
        while c < r[run].1 {
            v[i] = r[run].0;
            i += 1;
            c += 1;
        }
        run += 1;
    }
    assert!(i == K, "the runs must fill the diagonal");
    v
}
