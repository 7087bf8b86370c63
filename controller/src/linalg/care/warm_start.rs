//! The single-solution warm start (the flight path): the start is the polynomial through the
//! last solutions refined in their own call, evaluated at the current call (Lagrange
//! interpolation with the solutions' ages in calls as the nodes), then the chord / Newton
//! steps of `newton.rs`, then one real Schur factorisation of the final closed loop that
//! certifies its half plane and is left for the caller.

use super::weights::Weight;
use super::{
    Branch, CareAllocator, CareOptions, CarePath, CareReport, CareWorkspace, Stored,
    MAX_EXTRAPOLATION_ORDER,
};
use crate::linalg::dense::filled;
use crate::linalg::error::LinalgError;
use nalgebra::{allocator::Allocator, Const, DefaultAllocator, Dim, OMatrix, OVector};

/// Solutions kept for the extrapolation.
const HISTORY: usize = MAX_EXTRAPOLATION_ORDER + 1;
/// Solutions older than this many calls are not extrapolated from.
const MAX_HISTORY_AGE: usize = 16;
/// A call whose newest refined solution is this many calls old iterates at least once.
const REFRESH_AGE: usize = 4;

/// Refined solutions of the single-solution warm path, newest first, with their ages in calls
/// (1 = the last call's), how many are there, and of which branch. A ring: the j-th newest is
/// in slot `(head + j) % HISTORY`, so a new solution moves no matrix.
///
/// The solutions are symmetric (every refinement step symmetrises exactly), so each is kept as
/// its lower triangle, two to a matrix: slot `2p` is the lower triangle of `pairs[p]` with its
/// diagonal; slot `2p + 1` keeps its diagonal in `diagonals[p]` and the strict lower part of
/// its column `c` (rows `c+1..n`) in rows `0..n-1-c` of column `n-1-c` of `pairs[p]` (the
/// strict upper triangle), contiguously. Half the memory of full matrices, the same numbers.
pub(super) struct History<D: Dim>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    pairs: [OMatrix<f64, D, D>; PAIRS],
    diagonals: [OVector<f64, D>; PAIRS],
    head: usize,
    age: [usize; HISTORY],
    len: usize,
    of: Branch,
}

/// Matrices of the packed history (two solutions each).
const PAIRS: usize = HISTORY.div_ceil(2);

impl<const N: usize> History<Const<N>> {
    /// [`History::new`] of a fixed size, at compile time.
    pub(super) const ZEROED: Self = History {
        pairs: [filled(0.0); PAIRS],
        diagonals: [filled(0.0); PAIRS],
        head: 0,
        age: [0; HISTORY],
        len: 0,
        of: Branch::Stabilizing,
    };
}

impl<D: Dim> History<D>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    pub(super) fn new(n: D) -> Self {
        History {
            pairs: core::array::from_fn(|_| OMatrix::zeros_generic(n, n)),
            diagonals: core::array::from_fn(|_| OVector::zeros_generic(n, Const::<1>)),
            head: 0,
            age: [0; HISTORY],
            len: 0,
            of: Branch::Stabilizing,
        }
    }

    pub(super) fn clear(&mut self) {
        self.len = 0;
    }

    /// Forget the history when it is of `branch` (whose stored solution was replaced).
    pub(super) fn clear_if_of(&mut self, branch: Branch) {
        if self.of == branch {
            self.len = 0;
        }
    }

    /// One call later: every node ages by one, nodes too old drop out, and a history of the
    /// other branch (or of solutions no longer valid) is forgotten.
    fn advance(&mut self, branch: Branch, stored: Stored) {
        if self.of != branch || !stored.usable() {
            self.len = 0;
        }
        for age in self.age[..self.len].iter_mut() {
            *age += 1;
        }
        while self.len > 0 && self.age[self.len - 1] > MAX_HISTORY_AGE {
            self.len -= 1;
        }
    }

    /// The slot of the j-th newest node.
    fn slot(&self, j: usize) -> usize {
        (self.head + j) % HISTORY
    }

    /// Column `c` of the solution in `slot` below the diagonal: its diagonal entry and rows
    /// `c+1..n`.
    fn column(&self, slot: usize, c: usize) -> (f64, &[f64]) {
        let (pair, diagonal) = (self.pairs[slot / 2].as_slice(), &self.diagonals[slot / 2]);
        let n = diagonal.nrows();
        if slot % 2 == 0 {
            (pair[c * n + c], &pair[c * n + c + 1..(c + 1) * n])
        } else {
            let j = n - 1 - c;
            (diagonal[c], &pair[j * n..j * n + j])
        }
    }

    /// `k` <- the polynomial of degree `order` (at most) through the newest nodes, at this
    /// call; `k` is left as it is with fewer than two nodes.
    fn extrapolate_into(&self, k: &mut OMatrix<f64, D, D>, order: usize) {
        let nodes = self.len.min(order + 1);
        if nodes < 2 {
            return;
        }
        // Lagrange weight of node -age_j at 0.
        let ages = &self.age[..nodes];
        let mut w = [0.0f64; HISTORY];
        for (j, wj) in w.iter_mut().enumerate().take(nodes) {
            let aj = ages[j] as f64;
            *wj = ages
                .iter()
                .enumerate()
                .filter(|&(i, _)| i != j)
                .fold(1.0, |w, (_, &ai)| w * ai as f64 / (ai as f64 - aj));
        }
        let n = k.nrows();
        let ks = k.as_mut_slice();
        for c in 0..n {
            // The lower triangle, two nodes per pass over it (the first pass assigns).
            let (diag, below) = ks[c * n + c..(c + 1) * n].split_at_mut(1);
            let mut j = 0;
            while j < nodes {
                let (d0, h0) = self.column(self.slot(j), c);
                if j + 1 < nodes {
                    let (d1, h1) = self.column(self.slot(j + 1), c);
                    let (w0, w1) = (w[j], w[j + 1]);
                    if j == 0 {
                        diag[0] = 0.0 + w0 * d0 + w1 * d1;
                        for ((v, x0), x1) in below.iter_mut().zip(h0).zip(h1) {
                            *v = 0.0 + w0 * x0 + w1 * x1;
                        }
                    } else {
                        diag[0] = diag[0] + w0 * d0 + w1 * d1;
                        for ((v, x0), x1) in below.iter_mut().zip(h0).zip(h1) {
                            *v = *v + w0 * x0 + w1 * x1;
                        }
                    }
                } else {
                    diag[0] += w[j] * d0;
                    for (v, x0) in below.iter_mut().zip(h0) {
                        *v += w[j] * x0;
                    }
                }
                j += 2;
            }
        }
        // The upper triangle: the same numbers (the nodes are exactly symmetric).
        for c in 0..n {
            for r in c + 1..n {
                ks[r * n + c] = ks[c * n + r];
            }
        }
    }

    /// Renew the nodes before they are all far away: a call whose newest refined solution is
    /// `REFRESH_AGE` calls old (or that has none) iterates at least once.
    fn min_iterations(&self) -> usize {
        usize::from(self.len == 0 || self.age[0] >= REFRESH_AGE)
    }

    /// `k`, refined in this call, becomes the newest node (its lower triangle: `k` is
    /// symmetric).
    fn push(&mut self, k: &OMatrix<f64, D, D>, branch: Branch) {
        self.head = (self.head + HISTORY - 1) % HISTORY;
        self.age.rotate_right(1);
        let slot = self.head;
        let n = k.nrows();
        let ks = k.as_slice();
        let (pair, diagonal) = (
            self.pairs[slot / 2].as_mut_slice(),
            &mut self.diagonals[slot / 2],
        );
        for c in 0..n {
            let below = &ks[c * n + c + 1..(c + 1) * n];
            let to = if slot % 2 == 0 {
                pair[c * n + c] = ks[c * n + c];
                &mut pair[c * n + c + 1..(c + 1) * n]
            } else {
                let j = n - 1 - c;
                diagonal[c] = ks[c * n + c];
                &mut pair[j * n..j * n + j]
            };
            for (d, s) in to.iter_mut().zip(below) {
                *d = *s;
            }
        }
        self.age[0] = 0;
        self.len = (self.len + 1).min(HISTORY);
        self.of = branch;
    }
}

impl<D: Dim, M: Dim, H: Dim> CareWorkspace<D, M, H>
where
    DefaultAllocator: CareAllocator<D, M, H>,
{
    pub(super) fn solve_warm_single(
        &mut self,
        branch: Branch,
        a: &OMatrix<f64, D, D>,
        b: &OMatrix<f64, D, M>,
        q: Weight<'_, D>,
        r: &OMatrix<f64, M, M>,
        opts: &CareOptions,
    ) -> Result<CareReport, LinalgError> {
        self.check_inputs(a, b, q, r)?;
        // The start: the polynomial through the last refined solutions, evaluated at this
        // call, into the solution slot.
        self.history.advance(branch, self.stored);
        self.history.extrapolate_into(
            &mut self.branches[branch.index()].k,
            opts.extrapolation_order,
        );
        let min_iterations = self.history.min_iterations();
        let rep = self.solve_warm_single_inner(branch, a, q, opts, min_iterations);
        match &rep {
            Ok(r) => {
                // A solution an iteration (or the cold method) produced in this call joins
                // the history; one accepted as extrapolated does not (its error would be
                // amplified by every later extrapolation).
                let iterated = r.solution(branch).is_some_and(|one| one.iterations > 0);
                if iterated || r.path == CarePath::Cold {
                    self.history.push(&self.branches[branch.index()].k, branch);
                }
            }
            Err(_) => self.history.clear(),
        }
        rep
    }

    fn solve_warm_single_inner(
        &mut self,
        branch: Branch,
        a: &OMatrix<f64, D, D>,
        q: Weight<'_, D>,
        opts: &CareOptions,
        min_iterations: usize,
    ) -> Result<CareReport, LinalgError> {
        let mut rep = if self.stored.usable() {
            let warm = self
                .warm_one(branch, a, q, opts, min_iterations)
                .and_then(|mut one| {
                    // `warm_one` returned right after `residual_of` of the final iterate.
                    if !self.loop_is_current(branch) {
                        one.closed_loop_real_part = self.factor_closed_loop(branch, a)?;
                        one.schur_factorizations += 1;
                    }
                    Ok(one)
                });
            match warm {
                Ok(one) => {
                    let mut rep = CareReport {
                        path: CarePath::Warm,
                        fallback: None,
                        sign_iterations: 0,
                        stabilizing: None,
                        antistabilizing: None,
                        antistabilizing_error: None,
                    };
                    *rep.solution_mut(branch) = Some(one);
                    return Ok(rep);
                }
                Err(e) => self.cold(a, q, opts, Some(e))?,
            }
        } else {
            self.cold(a, q, opts, None)?
        };
        // The finite-time law needs K-: its absence is this call's error.
        if let (Branch::Antistabilizing, Some(e)) = (branch, rep.antistabilizing_error) {
            return Err(e);
        }
        let stored = self.stored;
        // The cold method may end on a rounding-level stagnation with the Schur form of the
        // previous iterate: factor the final closed loop so the caller can reuse it.
        if !self.loop_is_current(branch) {
            self.stored = Stored::Nothing;
            let _ = self.residual_of(branch, a, q);
            let x = self.factor_closed_loop(branch, a)?;
            if let Some(one) = rep.solution_mut(branch) {
                one.closed_loop_real_part = x;
                one.schur_factorizations += 1;
            }
            self.stored = stored;
        }
        Ok(rep)
    }
}
