//! The artefact the gain solver hands to the command law (Eq. 14 of the paper's section 3):
//! the gain matrix X = R^-1 B' K(t) of one solved state, the target it regulates to, the stamp
//! of the state it was solved from and the law's mode. One definition, used by the solver
//! that fills it, the hand-over that carries it and the command that applies it.

use crate::control::compensation::Compensated;
use crate::control::health::{GainAge, Mode};
use crate::control::state::State;
use crate::linalg::filled;
use nalgebra::{SMatrix, SVector};

/// When a state was taken: the control tick (counted by the caller, e.g. the plant's sequence
/// number) and its time in s from the start of the manoeuvre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stamp {
    pub tick: u64,
    pub t: f64,
}

/// A gain u = X (x_ref - x) for an `N`-input, `NX`-state law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gain<const N: usize, const NX: usize> {
    /// X = R^-1 B' K(t), K(t) the Riccati matrix of the state at `state` (Eq. 14).
    pub x: SMatrix<f64, N, NX>,
    /// The target x_ref the gain regulates to.
    pub x_ref: SVector<f64, NX>,
    /// The snapshot the gain was solved from; the gain ages from there.
    pub state: Stamp,
    /// How far after `state` the gain was solved for (the expected latency; zero for a gain of
    /// the snapshot itself): K(t) at `state.t + lead.seconds` with
    /// [`crate::control::compensation::SolveTime::ExpectedUse`], the state predicted to it with
    /// [`crate::control::compensation::StatePrediction::SdcModel`].
    pub lead: GainAge,
    /// The compensations it was solved with.
    pub compensation: Compensated,
    /// The end of the horizon its K(t) belongs to, s: Tf for a finite-time gain (the command
    /// extrapolates X no further), +infinity otherwise (K+ and the LQR gain have no time).
    pub horizon_end: f64,
    /// The law's mode at `state`.
    pub mode: Mode,
    /// Publication number given by the hand-over (1 for the first gain published; 0 for a gain
    /// never published, e.g. the single-task step's or the arming design).
    pub serial: u64,
}

impl<const N: usize, const NX: usize> Gain<N, NX> {
    /// Every byte zero, at compile time: a buffer to be filled (its mode, the first variant,
    /// means nothing until a gain is written into it).
    pub const BUFFER: Self = Gain {
        x: filled(0.0),
        x_ref: filled(0.0),
        state: Stamp { tick: 0, t: 0.0 },
        lead: GainAge::ZERO,
        compensation: Compensated::NONE,
        horizon_end: f64::INFINITY,
        mode: Mode::FiniteTime,
        serial: 0,
    };

    /// An all-zero gain (a buffer to be filled).
    pub fn zeroed() -> Self {
        Gain {
            x: SMatrix::zeros(),
            x_ref: SVector::zeros(),
            state: Stamp { tick: 0, t: 0.0 },
            lead: GainAge::ZERO,
            compensation: Compensated::NONE,
            horizon_end: f64::INFINITY,
            mode: Mode::Safe,
            serial: 0,
        }
    }

    /// The time the gain was solved for, s: its snapshot's plus its lead.
    pub fn solved_for(&self) -> f64 {
        self.state.t + self.lead.seconds
    }

    /// u = X (x_ref - x) (Eq. 17) into `u`.
    pub fn apply(&self, x: &State<N>, u: &mut SVector<f64, N>) {
        let dx = x.offset_to(&self.x_ref);
        u.gemv(1.0, &self.x, &dx, 0.0);
    }

    /// True when every entry of X and x_ref is finite.
    pub fn is_finite(&self) -> bool {
        self.x
            .iter()
            .chain(self.x_ref.iter())
            .all(|v| v.is_finite())
    }
}

impl<const N: usize, const NX: usize> Default for Gain<N, NX> {
    fn default() -> Self {
        Self::zeroed()
    }
}
