//! The regulator's configuration (the paper's section 3 and Table 3 give its fields): which law,
//! the weights Q, R, F, the final time Tf and the target, checked before anything is flown.

use crate::control::command::CommandOptionsError;
use crate::dynamics::sdc::CoriolisChoice;
use crate::linalg::{filled, CareOptions, LinalgError};
use nalgebra::SVector;

/// Which regulator runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Law {
    /// Finite-time SDRE up to Tf, then infinite-horizon SDRE.
    FiniteTimeSdre,
    /// Infinite-horizon SDRE throughout.
    InfiniteSdre,
    /// LQR with A, B frozen at the first state of the run (section 5.3).
    Lqr,
}

/// The regulator's fixed configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config<const N: usize, const NX: usize> {
    pub law: Law,
    /// Diagonal of Q (state weight), NX entries, >= 0.
    pub q: SVector<f64, NX>,
    /// Diagonal of R (input weight), N entries, > 0.
    pub r: SVector<f64, N>,
    /// Diagonal of F (terminal weight), NX entries, >= 0.
    pub f: SVector<f64, NX>,
    /// Final time Tf of the finite-time problem, s.
    pub tf: f64,
    /// Target state x_ref = [q_ref; 0].
    pub x_ref: SVector<f64, NX>,
    pub coriolis: CoriolisChoice,
    pub care: CareOptions,
}

/// A configuration that cannot be flown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConfigError {
    /// `field[index]` is out of range or not finite.
    Weight {
        field: &'static str,
        index: usize,
        value: f64,
    },
    FinalTime {
        value: f64,
    },
    Target {
        index: usize,
        value: f64,
    },
    Model(crate::multibody::model::ModelError),
    Solver(LinalgError),
    Command(CommandOptionsError),
}

impl<const N: usize, const NX: usize> Config<N, NX> {
    /// Every field zero (its first variant for the enums), at compile time: the placeholder of
    /// an unconfigured controller, never flown (`check` rejects it: R = 0).
    pub(crate) const UNSET: Self = Config {
        law: Law::FiniteTimeSdre,
        q: filled(0.0),
        r: filled(0.0),
        f: filled(0.0),
        tf: 0.0,
        x_ref: filled(0.0),
        coriolis: CoriolisChoice::PseudoInverse,
        care: CareOptions {
            tol: 0.0,
            accept: 0.0,
            usable: 0.0,
            max_sign_iterations: 0,
            sign_tol: 0.0,
            max_newton: 0,
            max_warm_iterations: 0,
            refresh_ratio: 0.0,
            warm_max_start_residual: 0.0,
            extrapolation_order: 0,
        },
    };

    /// The first weight, final time or target entry that cannot be flown.
    pub fn check(&self) -> Result<(), ConfigError> {
        check_weight("Q", self.q.as_slice(), |v| v >= 0.0)?;
        check_weight("F", self.f.as_slice(), |v| v >= 0.0)?;
        check_weight("R", self.r.as_slice(), |v| v > 0.0)?;
        if !(self.tf.is_finite() && self.tf > 0.0) {
            return Err(ConfigError::FinalTime { value: self.tf });
        }
        if let Some(i) = self.x_ref.iter().position(|v| !v.is_finite()) {
            return Err(ConfigError::Target {
                index: i,
                value: self.x_ref[i],
            });
        }
        Ok(())
    }
}

/// The first entry of a weight diagonal that is not finite or fails `ok`.
fn check_weight(
    field: &'static str,
    w: &[f64],
    ok: impl Fn(f64) -> bool,
) -> Result<(), ConfigError> {
    match w.iter().position(|&v| !(v.is_finite() && ok(v))) {
        Some(index) => Err(ConfigError::Weight {
            field,
            index,
            value: w[index],
        }),
        None => Ok(()),
    }
}
