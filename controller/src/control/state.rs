//! The robot's state x = [q; qd] (joint positions and rates: the state of the paper's Eq. 12)
//! as one type, and the proof that it was checked.
//!
//! A state is checked once, where it enters the controller ([`State::check`]: every entry and
//! the time finite); the check yields a [`CheckedState`], which the gain solver and the command
//! law take as that proof instead of checking again. A command task that hands the state on to
//! a gain task keeps it as a [`Snapshot`] (owned, still checked: only a checked state makes one),
//! through [`crate::control::state_handover`] or a queue of its own.

use crate::control::gain::Stamp;
use crate::control::health::StepError;
use crate::linalg::filled;
use nalgebra::SVector;

/// The state of an `N`-joint robot: positions `q` and rates `qd`, x = [q; qd].
///
/// `repr(C)` of two `[f64; N]`-laid-out vectors: the layout of x as 2N contiguous doubles, q
/// first, so that a caller's `[q; qd]` array can be read in place (the C interface does).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State<const N: usize> {
    pub q: SVector<f64, N>,
    pub qd: SVector<f64, N>,
}

impl<const N: usize> State<N> {
    /// At rest at q = 0.
    pub const ZERO: Self = State {
        q: filled(0.0),
        qd: filled(0.0),
    };

    pub fn new(q: SVector<f64, N>, qd: SVector<f64, N>) -> Self {
        State { q, qd }
    }

    pub fn zeros() -> Self {
        Self::ZERO
    }

    /// The state of the arrays `q`, `qd` (a message's fields).
    pub fn from_arrays(q: &[f64; N], qd: &[f64; N]) -> Self {
        State {
            q: SVector::from(*q),
            qd: SVector::from(*qd),
        }
    }

    /// The state of the stacked vector x = [q; qd] (`NX = 2N`).
    pub fn from_vector<const NX: usize>(x: &SVector<f64, NX>) -> Self {
        const { assert!(NX == 2 * N, "x = [q; qd] has 2N entries") };
        State {
            q: x.fixed_rows::<N>(0).into_owned(),
            qd: x.fixed_rows::<N>(N).into_owned(),
        }
    }

    /// x = [q; qd] stacked into one vector (`NX = 2N`), for a caller that needs it whole (a
    /// dense reference computation, a file).
    pub fn to_vector<const NX: usize>(&self) -> SVector<f64, NX> {
        const { assert!(NX == 2 * N, "x = [q; qd] has 2N entries") };
        let mut x = SVector::<f64, NX>::zeros();
        x.fixed_rows_mut::<N>(0).copy_from(&self.q);
        x.fixed_rows_mut::<N>(N).copy_from(&self.qd);
        x
    }

    /// The entries of x = [q; qd] in order.
    pub fn iter(&self) -> impl Iterator<Item = &f64> {
        self.q.iter().chain(self.qd.iter())
    }

    pub fn is_finite(&self) -> bool {
        self.iter().all(|v| v.is_finite())
    }

    /// x_ref - x (`NX = 2N`), entry by entry: the state error a gain multiplies (Eq. 17).
    pub fn offset_to<const NX: usize>(&self, x_ref: &SVector<f64, NX>) -> SVector<f64, NX> {
        const { assert!(NX == 2 * N, "x = [q; qd] has 2N entries") };
        let mut dx = *x_ref;
        let (dq, dqd) = dx.as_mut_slice().split_at_mut(N);
        for (d, v) in dq.iter_mut().zip(self.q.iter()) {
            *d -= v;
        }
        for (d, v) in dqd.iter_mut().zip(self.qd.iter()) {
            *d -= v;
        }
        dx
    }

    /// The check at the controller's entry: the first non-finite entry of x = [q; qd]
    /// ([`StepError::NonFiniteState`] with its index in x), then the time of `at`
    /// ([`StepError::NonFiniteTime`]). The checked state borrows this one.
    pub fn check(&self, at: Stamp) -> Result<CheckedState<'_, N>, StepError> {
        if let Some(index) = self.iter().position(|v| !v.is_finite()) {
            return Err(StepError::NonFiniteState { index });
        }
        if !at.t.is_finite() {
            return Err(StepError::NonFiniteTime);
        }
        Ok(CheckedState { at, state: self })
    }
}

impl<const N: usize> Default for State<N> {
    fn default() -> Self {
        Self::ZERO
    }
}

/// A state and its stamp, checked ([`State::check`]: every entry of x and the time finite).
/// Nothing else makes one, so a function that takes it needs no check of its own.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckedState<'a, const N: usize> {
    at: Stamp,
    state: &'a State<N>,
}

impl<'a, const N: usize> CheckedState<'a, N> {
    /// When the state was taken.
    pub fn at(&self) -> Stamp {
        self.at
    }

    pub fn state(&self) -> &'a State<N> {
        self.state
    }

    /// An owned copy, still checked (for a gain task that solves it later).
    pub fn snapshot(&self) -> Snapshot<N> {
        Snapshot {
            at: self.at,
            state: *self.state,
        }
    }
}

/// An owned checked state: what a command task hands to a gain task (through
/// [`crate::control::state_handover`], or a queue of states waiting for their solve).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Snapshot<const N: usize> {
    at: Stamp,
    state: State<N>,
}

impl<const N: usize> Snapshot<N> {
    /// Only for words copied whole from a snapshot (the state hand-over's seqlock).
    pub(crate) fn from_parts(at: Stamp, state: State<N>) -> Self {
        Snapshot { at, state }
    }

    /// The checked state of the snapshot, borrowed.
    pub fn checked(&self) -> CheckedState<'_, N> {
        CheckedState {
            at: self.at,
            state: &self.state,
        }
    }

    pub fn at(&self) -> Stamp {
        self.at
    }

    pub fn state(&self) -> &State<N> {
        &self.state
    }
}
