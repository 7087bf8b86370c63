//! Whose closed loop the Riccati solver's one stored Schur form is, and whether its stored
//! solutions can start a warm call.

use super::Branch;

/// Whose closed loop the one stored Schur form is (the flight path solves one branch per call,
/// so one form serves both: a branch that finds the other's starts with a fresh factorisation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum LoopOf {
    Nothing,
    /// Of an earlier iterate or call of the branch (the chord steps' operator).
    Stale(Branch),
    /// Of the branch's stored solution and the current call's data.
    Current(Branch),
}

impl LoopOf {
    pub(super) fn branch(self) -> Option<Branch> {
        match self {
            LoopOf::Nothing => None,
            LoopOf::Stale(b) | LoopOf::Current(b) => Some(b),
        }
    }

    pub(super) fn stale(self) -> Self {
        self.branch().map_or(LoopOf::Nothing, LoopOf::Stale)
    }
}

/// Whether the branches hold solutions a warm start can use (both, from a successful cold
/// solve or the warm calls after it), or none (before the first solve, after a failed or
/// invalidated one).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Stored {
    Nothing,
    Solutions,
}

impl Stored {
    /// `Solutions` when `usable`.
    pub(super) fn when(usable: bool) -> Self {
        if usable {
            Stored::Solutions
        } else {
            Stored::Nothing
        }
    }

    pub(super) fn usable(self) -> bool {
        self == Stored::Solutions
    }
}
