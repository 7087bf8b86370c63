//! Errors of the dynamics algorithms. Each names the offending input and its index.

/// Which input of a dynamics call was bad.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Input {
    Q,
    Qd,
    Qdd,
    ExternalWrench,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DynamicsError {
    /// `input[index]` is NaN or infinite.
    NonFinite { input: Input, index: usize },
    /// An external wrench names a tool frame the model does not have.
    ToolFrameOutOfRange { frame: usize },
    /// The mass matrix lost positive definiteness (a numerical breakdown or a bad model).
    MassMatrixNotPositiveDefinite,
    /// A computed quantity came out non-finite (overflow from extreme but finite inputs).
    Overflow,
}

impl core::fmt::Display for DynamicsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            DynamicsError::NonFinite { input, index } => {
                write!(f, "non-finite {input:?}[{index}]")
            }
            DynamicsError::ToolFrameOutOfRange { frame } => {
                write!(f, "no tool frame with index {frame}")
            }
            DynamicsError::MassMatrixNotPositiveDefinite => {
                write!(f, "mass matrix is not positive definite")
            }
            DynamicsError::Overflow => write!(f, "dynamics overflowed to a non-finite value"),
        }
    }
}

/// Reject a vector with a NaN or infinite entry, naming the entry.
pub(crate) fn check_finite<const N: usize>(
    x: &nalgebra::SVector<f64, N>,
    input: Input,
) -> Result<(), DynamicsError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(DynamicsError::NonFinite { input, index }),
        None => Ok(()),
    }
}
