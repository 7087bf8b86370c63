//! Whose closed loop the Riccati solver's one stored Schur form is.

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
