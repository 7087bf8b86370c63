//! Rigid-body dynamics algorithms on a [`crate::multibody::model::Model`] and its
//! [`crate::multibody::data::Data`], one per file, each named for what it computes: forward
//! kinematics, inverse dynamics (RNEA), the mass matrix (CRBA, and the paper's RNEA columns),
//! Coriolis terms (paper Eq. 7 and Christoffel-consistent), energy and momentum, and the
//! state-dependent coefficients of the SDRE.

pub mod christoffel;
pub mod coriolis;
pub mod crba;
pub mod energy;
pub mod error;
pub mod fk;
pub mod mass_matrix;
pub mod rnea;
pub mod sdc;
