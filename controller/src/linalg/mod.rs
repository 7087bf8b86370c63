//! Dense linear algebra the regulator needs, written here so that it is bounded, allocation-free
//! and reports residuals: solves with condition estimates, Lyapunov, matrix exponential, CARE.
//! One decomposition per file: `lu`, `cholesky`, `qr`, the real Schur form (`schur`), with the
//! condition estimate (`condition`) and the raw-slice kernels (`dense`, `quasi_triangular`)
//! apart from the typed front ends.
//!
//! This file is the public face only (modules and re-exports): the error type is `error.rs`,
//! the input checks `checks.rs`, the norms `norms.rs`, so that no file of the room imports
//! from this one.
//!
//! Every routine is generic over nalgebra dimensions (`Const<N>` in flight, `Dyn` on the host)
//! and works on caller-owned workspaces: a call allocates nothing and never panics. Matrices are
//! column-major; the numerical kernels run on the contiguous column slices of the workspace.

pub(crate) mod bartels_stewart;
pub mod care;
pub(crate) mod checks;
pub mod cholesky;
pub(crate) mod condition;
pub(crate) mod dense;
pub(crate) mod error;
pub mod expm;
pub mod lu;
pub mod lyapunov;
pub(crate) mod norms;
pub(crate) mod qr;
pub(crate) mod quasi_triangular;
mod schur;
#[cfg(test)]
mod test_util;

pub use care::{
    Accuracy, BalancedScratch, CareAllocator, CareOptions, CarePath, CareReport, CareWorkspace,
    Lent, SolutionReport, Weight, LENT_BLOCKS,
};
pub use checks::all_finite;
pub use cholesky::{CholeskyWorkspace, PivotRange};
pub use error::LinalgError;
pub use expm::{
    expm, expm_quasi_triangular, expm_quasi_triangular_in, expm_scaled, ExpmReport, ExpmVectors,
    ExpmWorkspace, EXPM_MATRICES,
};
pub use lu::{LuReport, LuWorkspace, SolveReport};
pub use lyapunov::{lyapunov, LyapunovForm, LyapunovReport, LyapunovWorkspace, SchurForm};
pub use norms::{norm1, norm_fro};

pub(crate) use checks::check_finite;
pub(crate) use dense::{filled, symmetrize};
pub(crate) use norms::{fro_slice, sqrt};
