//! Continuous algebraic Riccati equation `A'K + K A - K S K + Q = 0`, `S = B R^-1 B'`: both the
//! stabilising solution `K+` (`A - S K+` Hurwitz) and the anti-stabilising one `K-`
//! (`A - S K-` anti-Hurwitz). Cold start: matrix sign function of the Hamiltonian with
//! determinantal scaling (Byers, "Solving the algebraic Riccati equation with the matrix sign
//! function", Linear Algebra Appl. 85, 1987; Gardiner & Laub, Int. J. Control 44, 1986), both
//! solutions from the one sign computation, then Newton-Kleinman refinement (Kleinman, IEEE TAC
//! 13, 1968). Warm start: Newton / chord iterations from the previous solutions (for a single
//! solution, from a polynomial extrapolation through the last refined ones), whose Lyapunov
//! equations reuse the stored real Schur form of the previous closed loop.
//!
//! Residuals are relative: `||A'K + KA - KSK + Q||_F / (||A'K||_F + ||KA||_F + ||KSK||_F +
//! ||Q||_F)` (`||A'K||_F = ||KA||_F` for symmetric `K`).

//!
//! The files of this folder: this one is the public face (options, reports, the workspace and
//! its queries, the cold and warm drivers); `sign.rs` the sign-function cold start and the
//! extraction of both solutions; `balance.rs` the symplectic balancing of the Hamiltonian that
//! the cold start falls back to when the plain one finds no stabilising solution; `newton.rs`
//! the Newton-Kleinman / chord refinement on the stored closed-loop Schur forms;
//! `warm_start.rs` the single-solution warm start from the polynomial extrapolation of the
//! last refined solutions; `residual.rs` the Riccati residual; `weights.rs` the checked
//! weights (Q's type, R and its factor); `scratch.rs` the call's scratch in the cold start's buffers.

mod balance;
mod closed_loop;
mod newton;
mod precise;
mod residual;
mod scratch;
mod sign;
mod warm_start;
mod weights;

pub use balance::BalancedScratch;
pub use residual::care_residual_norm1;
pub use scratch::{Lent, LENT_BLOCKS};

use crate::in_place::InPlace;
use crate::linalg::checks::{check_finite, check_finite_slice, check_shape};
use crate::linalg::cholesky::{chol_factor_slice, chol_forward_slice};
use crate::linalg::dense::{self, filled, symmetrize};
use crate::linalg::error::LinalgError;
use crate::linalg::lyapunov::SchurForm;
use balance::Scaling;
use closed_loop::{LoopOf, Stored};
use nalgebra::{allocator::Allocator, Const, DefaultAllocator, Dim, OMatrix, OVector};
use residual::sdc_half;
use scratch::Scratch;
use warm_start::History;
pub use weights::Weight;
use weights::{checked_factor, CheckedWeights};

/// Highest order of the warm start's polynomial extrapolation.
pub const MAX_EXTRAPOLATION_ORDER: usize = 5;

/// Tuning of the Riccati solver. `Default` gives the values documented on each field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CareOptions {
    /// Target relative residual: iterations stop below it (default `1e-12`).
    pub tol: f64,
    /// Largest relative residual returned as success, [`Accuracy::Converged`] (default `1e-10`).
    pub accept: f64,
    /// Largest relative residual of a cold solution still returned when the refinement ends
    /// above `accept` (ill-conditioned data, e.g. CAREX 2.4 ends at 1.3e-10), flagged
    /// [`Accuracy::Accepted`] with its residual; above it the solve is an error (default `1e-8`:
    /// about the square root of the rounding unit, the accuracy of a Riccati solution whose
    /// condition number is near `1e8`). The warm paths return only `Converged` solutions.
    pub usable: f64,
    /// Sign-function iterations allowed (default 100).
    pub max_sign_iterations: usize,
    /// Sign iteration stops when `||Z_{k+1} - Z_k||_1 <= sign_tol ||Z_{k+1}||_1` (default `1e-12`).
    pub sign_tol: f64,
    /// Newton-Kleinman refinement steps after the sign function (default 10).
    pub max_newton: usize,
    /// Warm iterations per solution before falling back to the cold method (default 4).
    pub max_warm_iterations: usize,
    /// A warm chord step with the stored Schur form that shrinks the residual by less than this
    /// factor triggers a fresh Schur factorisation of the current closed loop (default `0.1`: a
    /// chord step costs about a third of a factorisation).
    pub refresh_ratio: f64,
    /// Starting residual above which the warm path is not tried (default `1e-2`).
    pub warm_max_start_residual: f64,
    /// Single-solution warm solves start from the polynomial of this degree through the last
    /// `extrapolation_order + 1` solutions that were refined by an iteration (or the cold
    /// method) in their own call, evaluated at the current call (the solutions' ages in calls
    /// are the nodes): 0 is the last solution itself, 1 the line `2 K_k - K_{k-1}` when the last
    /// two calls iterated (default 5; each order starts a step of a smoothly varying problem
    /// about one order of the drift closer; orders above [`MAX_EXTRAPOLATION_ORDER`] act as
    /// it). A solution accepted as extrapolated, without an iteration, is not a node.
    pub extrapolation_order: usize,
}

impl Default for CareOptions {
    fn default() -> Self {
        CareOptions {
            tol: 1e-12,
            accept: 1e-10,
            usable: 1e-8,
            max_sign_iterations: 100,
            sign_tol: 1e-12,
            max_newton: 10,
            max_warm_iterations: 4,
            refresh_ratio: 0.1,
            warm_max_start_residual: 1e-2,
            extrapolation_order: 5,
        }
    }
}

/// Which method produced the solutions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CarePath {
    /// Sign function + Newton-Kleinman.
    Cold,
    /// Newton / chord iterations from the previous solutions.
    Warm,
}

/// How a returned solution compares with the documented levels of [`CareOptions`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Accuracy {
    /// Relative residual at most `CareOptions::accept`.
    Converged,
    /// The refinement ended above `accept` but at most `CareOptions::usable`: the solution is
    /// returned, its residual in [`SolutionReport::residual`].
    Accepted,
}

/// Per-solution figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolutionReport {
    /// Whether the residual met `accept` or only `usable`.
    pub accuracy: Accuracy,
    /// Relative residual of the returned solution (see the module header).
    pub residual: f64,
    /// Relative residual of the starting point (the previous solution on the warm path, the
    /// sign-function estimate on the cold one).
    pub start_residual: f64,
    /// Newton-Kleinman or chord steps taken (each one Lyapunov solve).
    pub iterations: usize,
    /// Real Schur factorisations of the closed loop computed for this solution.
    pub schur_factorizations: usize,
    /// Extreme real part of the closed-loop spectrum of the last factored closed loop: the
    /// largest (must be < 0) for `K+`, the smallest (must be > 0) for `K-`.
    pub closed_loop_real_part: f64,
}

/// What one call did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CareReport {
    pub path: CarePath,
    /// Why the warm path was abandoned for the cold one (`None`: it was not abandoned, or not
    /// tried).
    pub fallback: Option<LinalgError>,
    /// Sign-function iterations (0 on the warm path).
    pub sign_iterations: usize,
    /// `K+`, when this call computed it (a single-solution warm call computes one; a cold call,
    /// also as the fallback, both).
    pub stabilizing: Option<SolutionReport>,
    /// `K-`, when this call computed it.
    pub antistabilizing: Option<SolutionReport>,
    /// Why `K-` does not exist for this call's data, when a cold solve found `K+` but not
    /// `K-` (then `antistabilizing` is `None`, [`CareWorkspace::antistabilizing`] holds no
    /// solution and the warm start is dropped; the finite-time law, which needs `K-`, gets
    /// this as the error of [`CareWorkspace::solve_warm_antistabilizing`]).
    pub antistabilizing_error: Option<LinalgError>,
}

impl CareReport {
    /// The larger of the relative residuals of the solutions this call computed (0 if none).
    pub fn max_residual(&self) -> f64 {
        [self.stabilizing, self.antistabilizing]
            .iter()
            .flatten()
            .fold(0.0, |m, s| m.max(s.residual))
    }

    /// The report of one solution.
    pub(crate) fn solution(&self, branch: Branch) -> Option<&SolutionReport> {
        branch
            .pick(&self.stabilizing, &self.antistabilizing)
            .as_ref()
    }

    fn solution_mut(&mut self, branch: Branch) -> &mut Option<SolutionReport> {
        match branch {
            Branch::Stabilizing => &mut self.stabilizing,
            Branch::Antistabilizing => &mut self.antistabilizing,
        }
    }
}

/// Which of the two solutions: the index into [`CareWorkspace`]'s branches and the one place
/// where the two differ (the half plane of the closed loop, the error that names it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Branch {
    /// `K+`, `A - S K+` Hurwitz.
    Stabilizing = 0,
    /// `K-`, `A - S K-` anti-Hurwitz.
    Antistabilizing = 1,
}

impl Branch {
    fn index(self) -> usize {
        self as usize
    }

    /// The one of a pair `(for K+, for K-)` that belongs to this branch.
    fn pick<T>(self, stabilizing: T, antistabilizing: T) -> T {
        match self {
            Branch::Stabilizing => stabilizing,
            Branch::Antistabilizing => antistabilizing,
        }
    }

    /// "This branch's solution does not exist", with the reason for each branch.
    fn no_solution(self, stabilizing: &'static str, antistabilizing: &'static str) -> LinalgError {
        match self {
            Branch::Stabilizing => LinalgError::NoStabilizingSolution { what: stabilizing },
            Branch::Antistabilizing => LinalgError::NoAntiStabilizingSolution {
                what: antistabilizing,
            },
        }
    }

    /// The extreme real part of a factored closed loop that decides this branch: the largest
    /// for `K+`, the smallest for `K-` (`None`: nothing factored).
    fn extreme_real_part<D: Dim>(self, closed_loop: &SchurForm<D>) -> Option<f64>
    where
        DefaultAllocator: Allocator<D, D>,
    {
        match self {
            Branch::Stabilizing => closed_loop.max_real_eig(),
            Branch::Antistabilizing => closed_loop.min_real_eig(),
        }
    }

    /// `x`, the extreme real part, when the closed loop lies in this branch's half plane.
    fn check_half_plane(self, x: f64) -> Result<f64, LinalgError> {
        match self {
            Branch::Stabilizing if x < 0.0 => Ok(x),
            Branch::Stabilizing => Err(LinalgError::NotStable {
                what: "A - S K+ (must be Hurwitz)",
                max_real_part: x,
            }),
            Branch::Antistabilizing if x > 0.0 => Ok(x),
            Branch::Antistabilizing => Err(LinalgError::NotStable {
                what: "A - S K- (must be anti-Hurwitz)",
                max_real_part: -x,
            }),
        }
    }
}

/// One of the two solutions.
struct Solution<D: Dim>
where
    DefaultAllocator: Allocator<D, D>,
{
    /// `K+` or `K-`.
    k: OMatrix<f64, D, D>,
}

impl<const N: usize> Solution<Const<N>> {
    const ZEROED: Self = Solution { k: filled(0.0) };
}

/// The allocations a [`CareWorkspace`] of `D` states, `M` inputs and the `H = 2D` Hamiltonian
/// needs (its matrices and vectors): one name for the bound list every impl block of the
/// solver repeats. Implemented for every allocator that has them (`DefaultAllocator`).
pub trait CareAllocator<D: Dim, M: Dim, H: Dim>:
    Allocator<D, D>
    + Allocator<D>
    + Allocator<D, M>
    + Allocator<M, D>
    + Allocator<M, M>
    + Allocator<H, H>
    + Allocator<H>
{
}

impl<T, D: Dim, M: Dim, H: Dim> CareAllocator<D, M, H> for T where
    T: Allocator<D, D>
        + Allocator<D>
        + Allocator<D, M>
        + Allocator<M, D>
        + Allocator<M, M>
        + Allocator<H, H>
        + Allocator<H>
{
}

/// All buffers of the Riccati solver for `n` states, `m` inputs and the `h = 2n` Hamiltonian,
/// plus the last solutions and their closed-loop Schur forms (the warm start).
pub struct CareWorkspace<D: Dim, M: Dim, H: Dim>
where
    DefaultAllocator: CareAllocator<D, M, H>,
{
    g: OMatrix<f64, D, M>,
    gt: OMatrix<f64, M, D>,
    /// The input weight R of the last call that passed its checks, with its factor: a call
    /// with the same R skips those checks and the factorisation (Q, a [`Weight`], was
    /// checked when it was made).
    weights: InPlace<CheckedWeights<M>>,
    /// `K+` and `K-`, indexed by [`Branch`].
    branches: [Solution<D>; 2],
    /// Real Schur form of the last factored closed loop `A - S K` (reusable for Lyapunov
    /// solves: the chord steps, the finite-time equations), and whose it is.
    closed_loop: SchurForm<D>,
    closed_loop_of: LoopOf,
    /// The sign function's iterate, and after it `sign(H)` for the extraction.
    z: OMatrix<f64, H, H>,
    /// The sign function's LU factors and the extraction's `M`; outside them the `n x n`
    /// scratch `S` and `T3` ([`Scratch`]).
    zlu: OMatrix<f64, H, H>,
    /// The sign function's inverse and the extraction's `N`; outside them the `n x n` scratch
    /// of the refinement `Res(K)`, `Delta`, `T1`, `T2` ([`Scratch`]).
    zinv: OMatrix<f64, H, H>,
    hpiv: OVector<usize, H>,
    /// The symplectic balancing's diagonal `D` (powers of two) of the last balanced cold start
    /// ([`Scaling::Balanced`]); outside the scratch, which the sign iteration overwrites.
    balance_d: OVector<f64, D>,
    /// Whether the branches hold solutions a warm start can use.
    stored: Stored,
    /// `p > 0` when the current call's data has the SDC structure of a mechanical system,
    /// `n = 2p`, `A = [[0, I], [0, A22]]` and `G = [0; G2]` (exact zeros and identity, checked
    /// per call): the Riccati residual and the closed loop then use only the nonzero blocks.
    half: usize,
    /// Refined solutions of the single-solution warm path (the extrapolated warm start).
    history: History<D>,
}

impl<const N: usize, const M: usize, const H: usize> CareWorkspace<Const<N>, Const<M>, Const<H>> {
    /// [`CareWorkspace::new`] of a fixed size, at compile time (`H = 2 N` is the owner's to
    /// guarantee, as for [`CareWorkspace::zeroed`]).
    pub(crate) const ZEROED: Self = {
        assert!(M <= N, "CARE workspace: at most as many inputs as states");
        Self::ZEROED_BUFFERS
    };

    const ZEROED_BUFFERS: Self = CareWorkspace {
        g: filled(0.0),
        gt: filled(0.0),
        weights: InPlace::empty(CheckedWeights::ZEROED),
        branches: [Solution::ZEROED, Solution::ZEROED],
        closed_loop: SchurForm::ZEROED,
        closed_loop_of: LoopOf::Nothing,
        z: filled(0.0),
        zlu: filled(0.0),
        zinv: filled(0.0),
        hpiv: filled(0),
        balance_d: filled(1.0),
        stored: Stored::Nothing,
        half: 0,
        history: History::ZEROED,
    };
}

impl<D: Dim, M: Dim, H: Dim> CareWorkspace<D, M, H>
where
    DefaultAllocator: CareAllocator<D, M, H>,
{
    /// Buffers for `n` states and `m` inputs; `h` must be `2 n` (the Hamiltonian's size).
    pub fn new(n: D, m: M, h: H) -> Result<Self, LinalgError> {
        if h.value() != 2 * n.value() {
            return Err(LinalgError::DimensionMismatch {
                what: "CARE workspace: Hamiltonian dimension must be 2n",
                expected: (2 * n.value(), 2 * n.value()),
                got: (h.value(), h.value()),
            });
        }
        if m.value() > n.value() {
            // `K G` and its transpose live in the `n x n` scratch blocks ([`Scratch`]).
            return Err(LinalgError::DimensionMismatch {
                what: "CARE workspace: at most as many inputs as states (m <= n)",
                expected: (n.value(), n.value()),
                got: (n.value(), m.value()),
            });
        }
        Ok(Self::zeroed(n, m, h))
    }

    /// Buffers for `n` states, `m` inputs and `h` (the caller guarantees `h = 2 n`, e.g. by a
    /// compile-time assertion on fixed sizes), all zero; infallible, so that the value is
    /// built in the caller's place.
    pub(crate) fn zeroed(n: D, m: M, h: H) -> Self {
        let z = || OMatrix::<f64, D, D>::zeros_generic(n, n);
        let zh = || OMatrix::<f64, H, H>::zeros_generic(h, h);
        let solution = || Solution { k: z() };
        CareWorkspace {
            g: OMatrix::zeros_generic(n, m),
            gt: OMatrix::zeros_generic(m, n),
            weights: InPlace::empty(CheckedWeights::zeros(m)),
            branches: [solution(), solution()],
            closed_loop: SchurForm::new(n),
            closed_loop_of: LoopOf::Nothing,
            z: zh(),
            zlu: zh(),
            zinv: zh(),
            hpiv: OVector::from_element_generic(h, nalgebra::Const::<1>, 0usize),
            balance_d: OVector::from_element_generic(n, nalgebra::Const::<1>, 1.0),
            stored: Stored::Nothing,
            half: 0,
            history: History::new(n),
        }
    }

    /// States `n`.
    pub(super) fn n(&self) -> usize {
        self.g.nrows()
    }

    fn branch(&self, branch: Branch) -> &Solution<D> {
        &self.branches[branch.index()]
    }

    /// The stabilising solution `K+` of the last successful call.
    pub fn stabilizing(&self) -> &OMatrix<f64, D, D> {
        &self.branch(Branch::Stabilizing).k
    }

    /// The anti-stabilising solution `K-` of the last successful call (not a solution when its
    /// report's `antistabilizing_error` is set).
    pub fn antistabilizing(&self) -> &OMatrix<f64, D, D> {
        &self.branch(Branch::Antistabilizing).k
    }

    /// `S = B R^-1 B' = G G'` of the last call, formed on demand (the warm path works with
    /// `G`; not for the control loop: a 40 x 40 product and a matrix on the stack).
    pub fn s_matrix(&self) -> OMatrix<f64, D, D> {
        let mut s = self.branch(Branch::Stabilizing).k.clone();
        let (n, m) = (self.g.nrows(), self.g.ncols());
        dense::mul_sym(
            self.g.as_slice(),
            n,
            m,
            self.gt.as_slice(),
            s.as_mut_slice(),
        );
        s
    }

    /// `G = B L^-T` with `R = L L'`, so that `S = G G'` (last call).
    pub fn g_matrix(&self) -> &OMatrix<f64, D, M> {
        &self.g
    }

    /// Whether the workspace holds solutions a warm start can use.
    pub fn has_solution(&self) -> bool {
        self.stored.usable()
    }

    /// Forget the stored solutions: the next warm call runs the cold method.
    pub fn invalidate(&mut self) {
        self.stored = Stored::Nothing;
        self.history.clear();
    }

    /// The stored Schur form of a branch's closed loop when it is exactly that of the returned
    /// solution and the last call's `A`.
    fn current_closed_loop(&self, branch: Branch) -> Option<&SchurForm<D>> {
        self.offers_closed_loop(branch).then_some(&self.closed_loop)
    }

    /// The workspace holds solutions and its stored form is current for `branch`.
    fn offers_closed_loop(&self, branch: Branch) -> bool {
        self.stored.usable() && self.loop_is_current(branch)
    }

    /// The stored Schur form is that of `branch`'s solution and this call's data.
    pub(super) fn loop_is_current(&self, branch: Branch) -> bool {
        self.closed_loop_of == LoopOf::Current(branch)
    }

    /// The stored Schur form of `A - S K-` when it is exactly that of the returned `K-` and
    /// the last call's `A` (always so after [`Self::solve_warm_antistabilizing`]); `None`
    /// when it belongs to an earlier iterate.
    pub fn current_closed_loop_minus(&self) -> Option<&SchurForm<D>> {
        self.current_closed_loop(Branch::Antistabilizing)
    }

    /// The stored Schur form of `A - S K+` when it is exactly that of the returned `K+` and the
    /// last call's `A` (always so after [`Self::solve_warm_stabilizing`]).
    pub fn current_closed_loop_plus(&self) -> Option<&SchurForm<D>> {
        self.current_closed_loop(Branch::Stabilizing)
    }

    /// Replace the stored `K+` (the next warm start of the stabilising solution), e.g. by
    /// `K- + E^-1` from the finite-time identity `E = (K+ - K-)^-1`. Symmetrised; errors on
    /// a shape mismatch or non-finite entries (the stored solution is then unchanged).
    pub fn seed_stabilizing(&mut self, kp: &OMatrix<f64, D, D>) -> Result<(), LinalgError> {
        let n = self.n();
        check_shape(kp, n, n, "CARE K+ seed")?;
        check_finite(kp, "CARE K+ seed")?;
        let plus = &mut self.branches[Branch::Stabilizing.index()];
        plus.k.copy_from(kp);
        symmetrize(&mut plus.k);
        if self.closed_loop_of.branch() == Some(Branch::Stabilizing) {
            self.closed_loop_of = self.closed_loop_of.stale();
        }
        self.history.clear_if_of(Branch::Stabilizing);
        Ok(())
    }

    fn check_inputs(
        &mut self,
        a: &OMatrix<f64, D, D>,
        b: &OMatrix<f64, D, M>,
        q: Weight<'_, D>,
        r: &OMatrix<f64, M, M>,
    ) -> Result<(), LinalgError> {
        let n = self.n();
        let m = self.g.ncols();
        check_shape(a, n, n, "CARE A")?;
        check_shape(b, n, m, "CARE B")?;
        q.check_dim(n)?;
        check_shape(r, m, m, "CARE R")?;
        check_finite(a, "CARE A")?;
        check_finite(b, "CARE B")?;
        // R = L L', G' = L^-1 B', S = G G'.
        let l = checked_factor(&mut self.weights, r)?;
        b.transpose_to(&mut self.gt);
        chol_forward_slice(l.as_slice(), m, self.gt.as_mut_slice());
        self.gt.transpose_to(&mut self.g);
        check_finite(&self.g, "CARE G = B L^-T (R = L L')")?;
        self.half = sdc_half(a.as_slice(), self.g.as_slice(), n, m);
        // New data: no stored Schur form is that of this call's closed loop yet.
        self.closed_loop_of = self.closed_loop_of.stale();
        Ok(())
    }

    /// Certificate that `K+` is stabilising and `K-` anti-stabilising: `K+ - K-` positive
    /// definite (for controllable `(A, B)`, `E = (K+ - K-)^-1` solves
    /// `(A - S K+) E + E (A - S K+)' = -S`, so `E > 0` makes `A - S K+` Hurwitz).
    fn check_gap(&mut self) -> Result<(), LinalgError> {
        let n = self.n();
        let t2 = Scratch::of(
            self.z.as_mut_slice(),
            self.zlu.as_mut_slice(),
            self.zinv.as_mut_slice(),
            n,
            self.g.ncols(),
        )
        .t2;
        let (plus, minus) = (
            self.branches[Branch::Stabilizing.index()].k.as_slice(),
            self.branches[Branch::Antistabilizing.index()].k.as_slice(),
        );
        for ((d, p), m) in t2.iter_mut().zip(plus).zip(minus) {
            *d = p - m;
        }
        chol_factor_slice(t2, n).map_err(|_| LinalgError::NoAntiStabilizingSolution {
            what: "K+ - K- is not positive definite",
        })
    }

    /// `S = G G'` of the current call into the scratch (`zlu`, [`Scratch`]), only for the
    /// Hamiltonian (the warm path works with `G`); the sign iteration overwrites it.
    fn form_s(&mut self) -> Result<(), LinalgError> {
        let (n, m) = (self.n(), self.g.ncols());
        let s = Scratch::of(
            self.z.as_mut_slice(),
            self.zlu.as_mut_slice(),
            self.zinv.as_mut_slice(),
            n,
            self.g.ncols(),
        )
        .s;
        dense::mul_sym(self.g.as_slice(), n, m, self.gt.as_slice(), s);
        check_finite_slice(s, "CARE S = B R^-1 B'")
    }

    /// Solve from scratch: matrix sign function of the Hamiltonian, both solutions from its
    /// null spaces, Newton-Kleinman refinement of each.
    pub fn solve_cold(
        &mut self,
        a: &OMatrix<f64, D, D>,
        b: &OMatrix<f64, D, M>,
        q: Weight<'_, D>,
        r: &OMatrix<f64, M, M>,
        opts: &CareOptions,
    ) -> Result<CareReport, LinalgError> {
        self.stored = Stored::Nothing;
        self.check_inputs(a, b, q, r)?;
        self.cold(a, q, opts, None)
    }

    /// The cold method after the input checks; `fallback` is why the warm path was abandoned
    /// for it (`None`: it was not tried).
    fn cold(
        &mut self,
        a: &OMatrix<f64, D, D>,
        q: Weight<'_, D>,
        opts: &CareOptions,
        fallback: Option<LinalgError>,
    ) -> Result<CareReport, LinalgError> {
        self.stored = Stored::Nothing;
        self.history.clear();
        self.form_s()?;
        // Badly scaled data defeat the plain Hamiltonian: then once more on the balanced one
        // (the first error is the one reported when both fail; S is formed again, the first
        // attempt's sign iteration overwrote the scratch it lives in).
        let (sign_iterations, stabilizing, minus) = match self.cold_plus(a, q, opts, Scaling::None)
        {
            Ok(found) => found,
            Err(e) => {
                self.form_s()?;
                self.cold_plus(a, q, opts, Scaling::Balanced)
                    .map_err(|_| e)?
            }
        };
        let minus = minus
            .and_then(|()| self.newton_refine(Branch::Antistabilizing, a, q, opts))
            .and_then(|k| self.check_gap().map(|()| k));
        let (antistabilizing, antistabilizing_error) = match minus {
            Ok(k) => (Some(k), None),
            Err(e) => (None, Some(e)),
        };
        // The warm start needs both solutions.
        self.stored = Stored::when(antistabilizing_error.is_none());
        Ok(CareReport {
            path: CarePath::Cold,
            fallback,
            sign_iterations,
            stabilizing: Some(stabilizing),
            antistabilizing,
            antistabilizing_error,
        })
    }

    /// Warm start from the stored solutions (the previous call's), falling back to
    /// [`Self::solve_cold`] when they are missing, the iteration does not reach `tol` within
    /// `max_warm_iterations`, or the certificate `K+ - K- > 0` fails.
    pub fn solve_warm(
        &mut self,
        a: &OMatrix<f64, D, D>,
        b: &OMatrix<f64, D, M>,
        q: Weight<'_, D>,
        r: &OMatrix<f64, M, M>,
        opts: &CareOptions,
    ) -> Result<CareReport, LinalgError> {
        self.check_inputs(a, b, q, r)?;
        self.history.clear();
        if !self.stored.usable() {
            return self.cold(a, q, opts, None);
        }
        let both = self
            .warm_one(Branch::Stabilizing, a, q, opts, 0)
            .and_then(|plus| Ok((plus, self.warm_one(Branch::Antistabilizing, a, q, opts, 0)?)))
            .and_then(|both| self.check_gap().map(|()| both));
        match both {
            Ok((stabilizing, antistabilizing)) => Ok(CareReport {
                path: CarePath::Warm,
                fallback: None,
                sign_iterations: 0,
                stabilizing: Some(stabilizing),
                antistabilizing: Some(antistabilizing),
                antistabilizing_error: None,
            }),
            Err(e) => self.cold(a, q, opts, Some(e)),
        }
    }

    /// Warm start of the anti-stabilising solution `K-` alone (the finite-time SDRE needs only
    /// it): chord / Newton steps from the stored `K-` with the stored Schur form of the previous
    /// closed loop, then one real Schur factorisation of the final `A - S K-`, which certifies
    /// that it is anti-Hurwitz and is left in [`Self::current_closed_loop_minus`] for the
    /// finite-time Lyapunov equation and exponential. The stored `K+` is left as it was (a warm
    /// start, no longer a solution of this call's data). Falls back to the cold method (both
    /// solutions) when the warm start is missing, does not reach `accept` within
    /// `max_warm_iterations`, or the certificate fails.
    pub fn solve_warm_antistabilizing(
        &mut self,
        a: &OMatrix<f64, D, D>,
        b: &OMatrix<f64, D, M>,
        q: Weight<'_, D>,
        r: &OMatrix<f64, M, M>,
        opts: &CareOptions,
    ) -> Result<CareReport, LinalgError> {
        self.solve_warm_single(Branch::Antistabilizing, a, b, q, r, opts)
    }

    /// As [`Self::solve_warm_antistabilizing`] for the stabilising solution `K+` alone
    /// (infinite-horizon SDRE, station keeping); the final factorisation certifies that
    /// `A - S K+` is Hurwitz.
    pub fn solve_warm_stabilizing(
        &mut self,
        a: &OMatrix<f64, D, D>,
        b: &OMatrix<f64, D, M>,
        q: Weight<'_, D>,
        r: &OMatrix<f64, M, M>,
        opts: &CareOptions,
    ) -> Result<CareReport, LinalgError> {
        self.solve_warm_single(Branch::Stabilizing, a, b, q, r, opts)
    }
}
