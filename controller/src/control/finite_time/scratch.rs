//! The scratch of the finite-time gain by name: `NX x NX` blocks it borrows from its caller for
//! one call (the gain solver lends the Riccati solver's, free after its call:
//! [`crate::linalg::CareWorkspace::lend`]), column-major slices of at least `NX^2`.

use crate::linalg::{LinalgError, EXPM_MATRICES};

/// How many blocks a caller lends ([`Blocks`]); the last one is spare.
pub const FINITE_TIME_SCRATCH: usize = 12;
const _: () = assert!(FINITE_TIME_SCRATCH == crate::linalg::LENT_BLOCKS);
const _: () = assert!(EXPM_MATRICES + 2 < FINITE_TIME_SCRATCH);

/// A caller's scratch ([`FINITE_TIME_SCRATCH`] blocks, as the Riccati solver lends them).
pub type Blocks<'a, 'b> = &'a mut [&'b mut [f64]; FINITE_TIME_SCRATCH];

/// The caller's blocks by role, each cut to `NX^2`.
pub(super) struct Scratch<'s> {
    /// The exponential's matrices. Outside the exponential, `expm[0]` is a product's scratch
    /// and `expm[1]` holds U' kappa U (kappa_f~ before the exponential, kappa~ after it).
    pub(super) expm: [&'s mut [f64]; EXPM_MATRICES],
    /// P = exp(T (t - Tf)); before the exponential, H' for the weight W = H H'.
    pub(super) phi: &'s mut [f64],
    /// The Lyapunov right-hand side W = U' S U, then kappa_f~ - E~.
    pub(super) w: &'s mut [f64],
}

impl<'s> Scratch<'s> {
    /// The caller's blocks cut to `NX^2` and named (an error names a short one).
    pub(super) fn of<const NX: usize>(
        blocks: &'s mut [&mut [f64]; FINITE_TIME_SCRATCH],
    ) -> Result<Self, LinalgError> {
        let nn = NX * NX;
        if let Some(short) = blocks.iter().find(|b| b.len() < nn) {
            return Err(LinalgError::DimensionMismatch {
                what: "finite-time scratch: a block shorter than NX x NX",
                expected: (nn, 1),
                got: (short.len(), 1),
            });
        }
        let [m0, m1, m2, m3, m4, m5, m6, m7, m8, phi, w, _spare] =
            blocks.each_mut().map(|b| &mut b[..nn]);
        Ok(Scratch {
            expm: [m0, m1, m2, m3, m4, m5, m6, m7, m8],
            phi,
            w,
        })
    }

    /// The first two blocks (a product and its transpose).
    pub(super) fn pair(self) -> (&'s mut [f64], &'s mut [f64]) {
        let [x, xt, ..] = self.expm;
        (x, xt)
    }
}
