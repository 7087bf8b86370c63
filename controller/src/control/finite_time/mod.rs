//! Finite-time SDRE by the Lyapunov-based closed form of the paper's section 3 (Eqs. 15-19 and
//! the closed form after them; Nguyen & Gajic 2010): with K- the anti-stabilising CARE solution,
//! Acl = A - S K-, E solving Acl E + E Acl' = S, kappa(Tf) = (F - K-)^-1,
//! kappa(t) = E + exp(Acl (t - Tf)) (kappa(Tf) - E) exp(Acl' (t - Tf)), and K(t) = K- + kappa^-1,
//! so that K(Tf) = F and K -> K+ far from Tf (E = (K+ - K-)^-1).
//!
//! The flight path ([`FactoredFiniteTime`]) works in the real Schur basis of Acl = U T U' (the
//! factorisation the Riccati solver leaves behind): T E~ + E~ T' = U' S U,
//! exp(Acl tau) = U exp(T tau) U' with the quasi-triangular exponential, and
//! kappa = U [E~ + e^{T tau} (U' kappa_f U - E~) e^{T' tau}] U', so only a few dense products
//! remain.
//!
//! One role per file: `problem.rs` the inputs of one gain and its figures; `scratch.rs` the
//! caller's scratch blocks by name; `kappa.rs` kappa(t) (Eq. 19's closed form); `riccati.rs`
//! K(t) = K- + kappa^-1 and what else follows from a factored kappa or E; `reference.rs` the
//! dense reference path ([`FiniteTimeWorkspace`]: its own Schur form, the dense exponential;
//! tests and benches only, behind the `reference` feature).

mod kappa;
mod problem;
#[cfg(any(test, feature = "reference"))]
mod reference;
mod riccati;
mod scratch;

pub use kappa::FactoredFiniteTime;
pub use problem::{FiniteTimeReport, Problem};
#[cfg(any(test, feature = "reference"))]
pub use reference::FiniteTimeWorkspace;
pub use scratch::{Blocks, FINITE_TIME_SCRATCH};
