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

use super::dense;
use super::lyapunov::{LyapunovForm, LyapunovWorkspace};
use super::solve::{chol_factor_slice, chol_forward_slice, qr_lstsq_slice};
use super::solve::{lu_factor_slice, lu_inverse_slice, lu_logdet_slice};
use super::{
    check_finite, check_shape, check_symmetric, fro_slice, norm1_slice, symmetrize, LinalgError,
};
use nalgebra::{allocator::Allocator, DefaultAllocator, Dim, OMatrix, OVector};

/// Highest order of the warm start's polynomial extrapolation.
pub const MAX_EXTRAPOLATION_ORDER: usize = 5;
/// Solutions kept for the extrapolation.
const HISTORY: usize = MAX_EXTRAPOLATION_ORDER + 1;
/// Solutions older than this many calls are not extrapolated from.
const MAX_HISTORY_AGE: usize = 16;
/// A call whose newest refined solution is this many calls old iterates at least once.
const REFRESH_AGE: usize = 4;

/// Tuning of the Riccati solver. `Default` gives the values documented on each field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CareOptions {
    /// Target relative residual: iterations stop below it (default `1e-12`).
    pub tol: f64,
    /// Largest relative residual returned as success (default `1e-10`).
    pub accept: f64,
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

/// Per-solution figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolutionReport {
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

/// Which solutions a call computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CareSolutions {
    /// Both `K+` and `K-`.
    Both,
    /// `K+` only (its `antistabilizing` report is empty: residual NaN, no iterations).
    StabilizingOnly,
    /// `K-` only (its `stabilizing` report is empty: residual NaN, no iterations).
    AntistabilizingOnly,
}

/// What one call did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CareReport {
    pub path: CarePath,
    /// Which solutions this call computed (a cold fallback always computes both).
    pub solutions: CareSolutions,
    /// The warm path was tried and abandoned for the cold one.
    pub fallback: bool,
    /// Why the warm path was abandoned.
    pub fallback_reason: Option<LinalgError>,
    /// Sign-function iterations (0 on the warm path).
    pub sign_iterations: usize,
    pub stabilizing: SolutionReport,
    pub antistabilizing: SolutionReport,
}

impl CareReport {
    /// The larger of the relative residuals of the solutions this call computed.
    pub fn max_residual(&self) -> f64 {
        match self.solutions {
            CareSolutions::Both => self.stabilizing.residual.max(self.antistabilizing.residual),
            CareSolutions::StabilizingOnly => self.stabilizing.residual,
            CareSolutions::AntistabilizingOnly => self.antistabilizing.residual,
        }
    }
}

impl SolutionReport {
    /// The report of a solution that was not computed by this call.
    pub const NOT_COMPUTED: SolutionReport = SolutionReport {
        residual: f64::NAN,
        start_residual: f64::NAN,
        iterations: 0,
        schur_factorizations: 0,
        closed_loop_real_part: f64::NAN,
    };
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Which {
    Plus,
    Minus,
}

/// All buffers of the Riccati solver for `n` states, `m` inputs and the `h = 2n` Hamiltonian,
/// plus the last solutions and their closed-loop Schur forms (the warm start).
pub struct CareWorkspace<D: Dim, M: Dim, H: Dim>
where
    DefaultAllocator: Allocator<D, D>
        + Allocator<D>
        + Allocator<D, M>
        + Allocator<M, D>
        + Allocator<M, M>
        + Allocator<H, H>
        + Allocator<H>,
{
    s: OMatrix<f64, D, D>,
    g: OMatrix<f64, D, M>,
    gt: OMatrix<f64, M, D>,
    rl: OMatrix<f64, M, M>,
    /// The weights of the last call that passed their checks (finite, symmetric, R positive
    /// definite, factored in `rl`), bit for bit: a call with the same weights skips those checks.
    q_checked: OMatrix<f64, D, D>,
    r_checked: OMatrix<f64, M, M>,
    weights_checked: bool,
    kp: OMatrix<f64, D, D>,
    km: OMatrix<f64, D, D>,
    kg: OMatrix<f64, D, M>,
    kgt: OMatrix<f64, M, D>,
    res: OMatrix<f64, D, D>,
    delta: OMatrix<f64, D, D>,
    t1: OMatrix<f64, D, D>,
    t2: OMatrix<f64, D, D>,
    t3: OMatrix<f64, D, D>,
    lyap_p: LyapunovWorkspace<D>,
    lyap_m: LyapunovWorkspace<D>,
    z: OMatrix<f64, H, H>,
    zlu: OMatrix<f64, H, H>,
    zinv: OMatrix<f64, H, H>,
    hpiv: OVector<usize, H>,
    valid: bool,
    /// `p > 0` when the current call's data has the SDC structure of a mechanical system,
    /// `n = 2p`, `A = [[0, I], [0, A22]]` and `G = [0; G2]` (exact zeros and identity, checked
    /// per call): the Riccati residual and the closed loop then use only the nonzero blocks.
    half: usize,
    /// The stored Schur form of `A - S K+` (`K-`) is that of the stored solution and the
    /// current call's data (not of an earlier iterate or call).
    plus_exact: bool,
    minus_exact: bool,
    /// Refined solutions of the single-solution warm path (the extrapolated warm start), newest
    /// first, with their ages in calls (1 = the last call's), how many are there, and of
    /// which solution.
    /// (A ring: `history_slot[j]` is the slot of the j-th newest, so a new solution moves no
    /// matrix.)
    history: [OMatrix<f64, D, D>; HISTORY],
    history_slot: [usize; HISTORY],
    history_age: [usize; HISTORY],
    history_len: usize,
    history_of: Which,
}

impl<D, M, H> CareWorkspace<D, M, H>
where
    D: Dim,
    M: Dim,
    H: Dim,
    DefaultAllocator: Allocator<D, D>
        + Allocator<D>
        + Allocator<D, M>
        + Allocator<M, D>
        + Allocator<M, M>
        + Allocator<H, H>
        + Allocator<H>,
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
        let z = || OMatrix::<f64, D, D>::zeros_generic(n, n);
        let zh = || OMatrix::<f64, H, H>::zeros_generic(h, h);
        Ok(CareWorkspace {
            s: z(),
            g: OMatrix::zeros_generic(n, m),
            gt: OMatrix::zeros_generic(m, n),
            rl: OMatrix::zeros_generic(m, m),
            q_checked: z(),
            r_checked: OMatrix::zeros_generic(m, m),
            weights_checked: false,
            kp: z(),
            km: z(),
            kg: OMatrix::zeros_generic(n, m),
            kgt: OMatrix::zeros_generic(m, n),
            res: z(),
            delta: z(),
            t1: z(),
            t2: z(),
            t3: z(),
            lyap_p: LyapunovWorkspace::new(n),
            lyap_m: LyapunovWorkspace::new(n),
            z: zh(),
            zlu: zh(),
            zinv: zh(),
            hpiv: OVector::from_element_generic(h, nalgebra::Const::<1>, 0usize),
            valid: false,
            half: 0,
            plus_exact: false,
            minus_exact: false,
            history: core::array::from_fn(|_| z()),
            history_slot: core::array::from_fn(|j| j),
            history_age: [0; HISTORY],
            history_len: 0,
            history_of: Which::Minus,
        })
    }

    /// The stabilising solution `K+` of the last successful call.
    pub fn stabilizing(&self) -> &OMatrix<f64, D, D> {
        &self.kp
    }

    /// The anti-stabilising solution `K-` of the last successful call.
    pub fn antistabilizing(&self) -> &OMatrix<f64, D, D> {
        &self.km
    }

    /// `S = B R^-1 B' = G G'` of the last call, formed on demand (the warm path works with
    /// `G`; not for the control loop: a 40 x 40 product and a matrix on the stack).
    pub fn s_matrix(&self) -> OMatrix<f64, D, D> {
        let mut s = self.s.clone();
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
        self.valid
    }

    /// Forget the stored solutions: the next warm call runs the cold method.
    pub fn invalidate(&mut self) {
        self.valid = false;
        self.history_len = 0;
    }

    /// Stored Schur form of the last factored `A - S K+` (reusable for Lyapunov solves).
    pub fn closed_loop_plus(&self) -> &LyapunovWorkspace<D> {
        &self.lyap_p
    }

    /// Stored Schur form of the last factored `A - S K-` (the finite-time `Acl`).
    pub fn closed_loop_minus(&self) -> &LyapunovWorkspace<D> {
        &self.lyap_m
    }

    /// Mutable access to the stored Schur form of `A - S K-`, e.g. to solve the finite-time
    /// Lyapunov equation with it ([`LyapunovWorkspace::solve_factored`]).
    pub fn closed_loop_minus_mut(&mut self) -> &mut LyapunovWorkspace<D> {
        &mut self.lyap_m
    }

    /// The stored Schur form of `A - S K-` when it is exactly that of the returned `K-` and
    /// the last call's `A` (always so after [`Self::solve_warm_antistabilizing`]); `None`
    /// when it belongs to an earlier iterate.
    pub fn current_closed_loop_minus(&self) -> Option<&LyapunovWorkspace<D>> {
        if self.valid && self.minus_exact {
            Some(&self.lyap_m)
        } else {
            None
        }
    }

    /// The stored Schur form of `A - S K+` when it is exactly that of the returned `K+` and the
    /// last call's `A` (always so after [`Self::solve_warm_stabilizing`]).
    pub fn current_closed_loop_plus(&self) -> Option<&LyapunovWorkspace<D>> {
        if self.valid && self.plus_exact {
            Some(&self.lyap_p)
        } else {
            None
        }
    }

    /// Replace the stored `K+` (the next warm start of the stabilising solution), e.g. by
    /// `K- + E^-1` from the finite-time identity `E = (K+ - K-)^-1`. Symmetrised; errors on
    /// a shape mismatch or non-finite entries (the stored solution is then unchanged).
    pub fn seed_stabilizing(&mut self, kp: &OMatrix<f64, D, D>) -> Result<(), LinalgError> {
        let n = self.s.nrows();
        check_shape(kp, n, n, "CARE K+ seed")?;
        check_finite(kp, "CARE K+ seed")?;
        self.kp.copy_from(kp);
        symmetrize(&mut self.kp);
        self.plus_exact = false;
        if self.history_of == Which::Plus {
            self.history_len = 0;
        }
        Ok(())
    }

    fn check_inputs(
        &mut self,
        a: &OMatrix<f64, D, D>,
        b: &OMatrix<f64, D, M>,
        q: &OMatrix<f64, D, D>,
        r: &OMatrix<f64, M, M>,
    ) -> Result<(), LinalgError> {
        let n = self.s.nrows();
        let m = self.g.ncols();
        check_shape(a, n, n, "CARE A")?;
        check_shape(b, n, m, "CARE B")?;
        check_shape(q, n, n, "CARE Q")?;
        check_shape(r, m, m, "CARE R")?;
        check_finite(a, "CARE A")?;
        check_finite(b, "CARE B")?;
        // The weights are usually the same every call: bit for bit the last checked ones (a
        // NaN never is) keep their checks and the factor L of R.
        let same = |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(u, v)| u.to_bits() == v.to_bits());
        if !(self.weights_checked
            && same(q.as_slice(), self.q_checked.as_slice())
            && same(r.as_slice(), self.r_checked.as_slice()))
        {
            self.weights_checked = false;
            check_finite(q, "CARE Q")?;
            check_finite(r, "CARE R")?;
            check_symmetric(q, 1e-10, "CARE Q")?;
            check_symmetric(r, 1e-10, "CARE R")?;
            // R = L L', G' = L^-1 B', S = G G'.
            self.rl.copy_from(r);
            chol_factor_slice(self.rl.as_mut_slice(), m).map_err(|index| {
                LinalgError::NotPositiveDefinite {
                    what: "CARE R",
                    index,
                }
            })?;
            self.q_checked.copy_from(q);
            self.r_checked.copy_from(r);
            self.weights_checked = true;
        }
        b.transpose_to(&mut self.gt);
        chol_forward_slice(self.rl.as_slice(), m, self.gt.as_mut_slice());
        self.gt.transpose_to(&mut self.g);
        check_finite(&self.g, "CARE G = B L^-T (R = L L')")?;
        self.half = sdc_half(a.as_slice(), self.g.as_slice(), n, m);
        // New data: no stored Schur form is that of this call's closed loop yet.
        self.plus_exact = false;
        self.minus_exact = false;
        Ok(())
    }

    /// Relative residual of `k` for the data of the current call; leaves the residual matrix
    /// in `res` and `(K G)'` in `kgt`.
    fn residual_of(&mut self, which: Which, a: &OMatrix<f64, D, D>, q: &OMatrix<f64, D, D>) -> f64 {
        let n = self.s.nrows();
        let k = match which {
            Which::Plus => &self.kp,
            Which::Minus => &self.km,
        };
        let m = self.g.ncols();
        let p = self.half;
        if p > 0 && 2 * p == n {
            // A = [[0, I], [0, A22]]: K A = [0, K[:, ..p] + K[:, p..] A22]; G = [0; G2]:
            // K G = K[:, p..] G2.
            let (ks, t1) = (k.as_slice(), self.t1.as_mut_slice());
            t1[..p * n].fill(0.0);
            t1[p * n..].copy_from_slice(&ks[..p * n]);
            dense::gemm_strided(
                1.0,
                &ks[p * n..],
                0,
                n,
                n,
                p,
                &a.as_slice()[p * n + p..],
                n,
                p,
                1.0,
                &mut t1[p * n..],
                n,
            );
            dense::gemm_strided(
                1.0,
                &ks[p * n..],
                0,
                n,
                n,
                p,
                &self.g.as_slice()[p..],
                n,
                m,
                0.0,
                self.kg.as_mut_slice(),
                n,
            );
        } else {
            dense::mul(k.as_slice(), n, n, a.as_slice(), n, self.t1.as_mut_slice()); // K A
            dense::mul(
                k.as_slice(),
                n,
                n,
                self.g.as_slice(),
                m,
                self.kg.as_mut_slice(),
            ); // K G
        }
        self.kg.transpose_to(&mut self.kgt);
        dense::mul_sym(
            self.kg.as_slice(),
            n,
            m,
            self.kgt.as_slice(),
            self.res.as_mut_slice(),
        ); // K S K
        self.res.neg_mut();
        let ksk = fro_slice(self.res.as_slice());
        let ka = fro_slice(self.t1.as_slice());
        let qn = fro_slice(q.as_slice());
        {
            let r = self.res.as_mut_slice();
            let p = self.t1.as_slice();
            let qs = q.as_slice();
            for j in 0..n {
                for i in 0..n {
                    r[j * n + i] += p[j * n + i] + p[i * n + j] + qs[j * n + i];
                }
            }
        }
        let num = fro_slice(self.res.as_slice());
        let den = 2.0 * ka + ksk + qn;
        if !num.is_finite() {
            f64::INFINITY
        } else if den > 0.0 {
            num / den
        } else {
            num
        }
    }

    /// Relative residual of an arbitrary symmetric `k` for `a`, `q` and the `S` of the last call.
    pub fn relative_residual(
        &mut self,
        a: &OMatrix<f64, D, D>,
        q: &OMatrix<f64, D, D>,
        k: &OMatrix<f64, D, D>,
    ) -> Result<f64, LinalgError> {
        let n = self.s.nrows();
        check_shape(a, n, n, "CARE A")?;
        check_shape(q, n, n, "CARE Q")?;
        check_shape(k, n, n, "CARE K")?;
        check_finite(k, "CARE K")?;
        core::mem::swap(&mut self.t3, &mut self.kp);
        self.kp.copy_from(k);
        // `a` need not be the last call's A: check its structure.
        let half = self.half;
        self.half = sdc_half(a.as_slice(), self.g.as_slice(), n, self.g.ncols());
        let r = self.residual_of(Which::Plus, a, q);
        self.half = half;
        core::mem::swap(&mut self.t3, &mut self.kp);
        Ok(r)
    }

    /// Factor the closed loop `A - S K` (after `residual_of`, which left `(KG)'` in `kgt`) and
    /// check the half plane of its spectrum. Returns the relevant extreme real part.
    fn factor_closed_loop(
        &mut self,
        which: Which,
        a: &OMatrix<f64, D, D>,
    ) -> Result<f64, LinalgError> {
        let lyap = match which {
            Which::Plus => &mut self.lyap_p,
            Which::Minus => &mut self.lyap_m,
        };
        match which {
            Which::Plus => self.plus_exact = false,
            Which::Minus => self.minus_exact = false,
        }
        lyap.a.copy_from(a);
        let (n, m) = (self.g.nrows(), self.g.ncols());
        let p = self.half;
        if p > 0 && 2 * p == n {
            // G = [0; G2]: only the lower block rows change.
            dense::gemm_strided(
                -1.0,
                self.g.as_slice(),
                p,
                n,
                p,
                m,
                self.kgt.as_slice(),
                m,
                n,
                1.0,
                &mut lyap.a.as_mut_slice()[p..],
                n,
            );
        } else {
            dense::gemm(
                -1.0,
                self.g.as_slice(),
                n,
                m,
                self.kgt.as_slice(),
                n,
                1.0,
                lyap.a.as_mut_slice(),
            );
        }
        check_finite(&lyap.a, "CARE closed loop A - S K")?;
        lyap.refactor_stored()?;
        match which {
            Which::Plus => self.plus_exact = true,
            Which::Minus => self.minus_exact = true,
        }
        match which {
            Which::Plus => {
                let x = lyap.max_real_eig();
                if x < 0.0 {
                    Ok(x)
                } else {
                    Err(LinalgError::NotStable {
                        what: "A - S K+ (must be Hurwitz)",
                        max_real_part: x,
                    })
                }
            }
            Which::Minus => {
                let x = lyap.min_real_eig();
                if x > 0.0 {
                    Ok(x)
                } else {
                    Err(LinalgError::NotStable {
                        what: "A - S K- (must be anti-Hurwitz)",
                        max_real_part: -x,
                    })
                }
            }
        }
    }

    /// One step `K += Delta` with `F' Delta + Delta F = -Res(K)`, `F` the stored closed loop
    /// (after `residual_of`, which left `Res(K)` in `res`).
    fn lyapunov_step(&mut self, which: Which) -> Result<(), LinalgError> {
        self.res.neg_mut();
        let lyap = match which {
            Which::Plus => &mut self.lyap_p,
            Which::Minus => &mut self.lyap_m,
        };
        match which {
            Which::Plus => self.plus_exact = false,
            Which::Minus => self.minus_exact = false,
        }
        lyap.solve_raw(LyapunovForm::Transposed, &self.res, &mut self.delta)?;
        let k = match which {
            Which::Plus => &mut self.kp,
            Which::Minus => &mut self.km,
        };
        *k += &self.delta;
        symmetrize(k);
        Ok(())
    }

    /// Newton-Kleinman refinement of the stored `K+` or `K-`: every step factors the current
    /// closed loop (checking its half plane) and solves one Lyapunov equation.
    fn newton_refine(
        &mut self,
        which: Which,
        a: &OMatrix<f64, D, D>,
        q: &OMatrix<f64, D, D>,
        opts: &CareOptions,
    ) -> Result<SolutionReport, LinalgError> {
        let mut rep = SolutionReport {
            residual: f64::INFINITY,
            start_residual: f64::NAN,
            iterations: 0,
            schur_factorizations: 0,
            closed_loop_real_part: 0.0,
        };
        let mut prev = f64::INFINITY;
        loop {
            let rel = self.residual_of(which, a, q);
            rep.residual = rel;
            if rep.iterations == 0 {
                rep.start_residual = rel;
            }
            if !rel.is_finite() {
                return Err(LinalgError::NonFinite {
                    what: "CARE Newton iterate",
                });
            }
            // Stagnation at the rounding level: stop (the previous Schur form stays stored).
            if rep.iterations >= 2 && rel > 0.5 * prev && rel <= opts.accept {
                break;
            }
            rep.closed_loop_real_part =
                self.factor_closed_loop(which, a)
                    .map_err(|e| match (e, which) {
                        (LinalgError::NotStable { .. }, Which::Plus) => {
                            LinalgError::NoStabilizingSolution {
                                what: "closed loop of the sign-function estimate is not Hurwitz",
                            }
                        }
                        (LinalgError::NotStable { .. }, Which::Minus) => {
                            LinalgError::NoAntiStabilizingSolution {
                                what:
                                    "closed loop of the sign-function estimate is not anti-Hurwitz",
                            }
                        }
                        (e, _) => e,
                    })?;
            rep.schur_factorizations += 1;
            if rel <= opts.tol || rep.iterations >= opts.max_newton {
                break;
            }
            self.lyapunov_step(which).map_err(|e| match (e, which) {
                (LinalgError::SingularLyapunovOperator { .. }, Which::Plus) => {
                    LinalgError::NoStabilizingSolution {
                        what: "closed loop has eigenvalues near the imaginary axis",
                    }
                }
                (LinalgError::SingularLyapunovOperator { .. }, Which::Minus) => {
                    LinalgError::NoAntiStabilizingSolution {
                        what: "closed loop has eigenvalues near the imaginary axis",
                    }
                }
                (e, _) => e,
            })?;
            rep.iterations += 1;
            prev = rel;
        }
        if rep.residual <= opts.accept {
            Ok(rep)
        } else {
            Err(LinalgError::NoConvergence {
                what: "CARE Newton-Kleinman refinement",
                iterations: rep.iterations,
                residual: rep.residual,
            })
        }
    }

    /// Certificate that `K+` is stabilising and `K-` anti-stabilising: `K+ - K-` positive
    /// definite (for controllable `(A, B)`, `E = (K+ - K-)^-1` solves
    /// `(A - S K+) E + E (A - S K+)' = -S`, so `E > 0` makes `A - S K+` Hurwitz).
    fn check_gap(&mut self) -> Result<(), LinalgError> {
        let n = self.s.nrows();
        self.t2.copy_from(&self.kp);
        self.t2 -= &self.km;
        chol_factor_slice(self.t2.as_mut_slice(), n).map_err(|_| {
            LinalgError::NoAntiStabilizingSolution {
                what: "K+ - K- is not positive definite",
            }
        })
    }

    /// Solve from scratch: matrix sign function of the Hamiltonian, both solutions from its
    /// null spaces, Newton-Kleinman refinement of each.
    pub fn solve_cold(
        &mut self,
        a: &OMatrix<f64, D, D>,
        b: &OMatrix<f64, D, M>,
        q: &OMatrix<f64, D, D>,
        r: &OMatrix<f64, M, M>,
        opts: &CareOptions,
    ) -> Result<CareReport, LinalgError> {
        self.valid = false;
        self.check_inputs(a, b, q, r)?;
        self.cold(a, q, opts, false, None)
    }

    fn cold(
        &mut self,
        a: &OMatrix<f64, D, D>,
        q: &OMatrix<f64, D, D>,
        opts: &CareOptions,
        fallback: bool,
        fallback_reason: Option<LinalgError>,
    ) -> Result<CareReport, LinalgError> {
        self.valid = false;
        self.history_len = 0;
        // S = G G' only for the Hamiltonian (the warm path works with G).
        let (n, m) = (self.s.nrows(), self.g.ncols());
        dense::mul_sym(
            self.g.as_slice(),
            n,
            m,
            self.gt.as_slice(),
            self.s.as_mut_slice(),
        );
        check_finite(&self.s, "CARE S = B R^-1 B'")?;
        let sign_iterations = self.sign_function(a, q, opts)?;
        self.extract(Which::Plus)?;
        self.extract(Which::Minus)?;
        let stabilizing = self.newton_refine(Which::Plus, a, q, opts)?;
        let antistabilizing = self.newton_refine(Which::Minus, a, q, opts)?;
        self.check_gap()?;
        self.valid = true;
        Ok(CareReport {
            path: CarePath::Cold,
            solutions: CareSolutions::Both,
            fallback,
            fallback_reason,
            sign_iterations,
            stabilizing,
            antistabilizing,
        })
    }

    /// `Z <- sign(H)`, `H = [[A, -S], [-Q, -A']]`, by the scaled Newton iteration
    /// `Z <- (Z / c + c Z^-1) / 2`, `c = |det Z|^(1/2n)`, keeping `J Z` symmetric.
    fn sign_function(
        &mut self,
        a: &OMatrix<f64, D, D>,
        q: &OMatrix<f64, D, D>,
        opts: &CareOptions,
    ) -> Result<usize, LinalgError> {
        let n = self.s.nrows();
        let h = 2 * n;
        {
            let z = self.z.as_mut_slice();
            let (asl, ssl, qsl) = (a.as_slice(), self.s.as_slice(), q.as_slice());
            for j in 0..n {
                for i in 0..n {
                    z[j * h + i] = asl[j * n + i];
                    z[(j + n) * h + i] = -ssl[j * n + i];
                    z[j * h + i + n] = -qsl[j * n + i];
                    z[(j + n) * h + i + n] = -asl[i * n + j];
                }
            }
        }
        let mut scaling = true;
        for it in 1..=opts.max_sign_iterations {
            self.zlu.copy_from(&self.z);
            if lu_factor_slice(self.zlu.as_mut_slice(), h, self.hpiv.as_mut_slice()).is_err() {
                return Err(LinalgError::NoStabilizingSolution {
                    what: "Hamiltonian iterate singular (eigenvalue on the imaginary axis)",
                });
            }
            let c = if scaling {
                let (_, logdet) = lu_logdet_slice(self.zlu.as_slice(), h, self.hpiv.as_slice());
                let c = libm::exp(logdet / h as f64);
                if c.is_finite() && c > 0.0 {
                    c
                } else {
                    1.0
                }
            } else {
                1.0
            };
            lu_inverse_slice(
                self.zlu.as_slice(),
                h,
                self.hpiv.as_slice(),
                self.zinv.as_mut_slice(),
            );
            // Z_new = (Z / c + c Z^-1) / 2; measure the change.
            let (a1, a2) = (0.5 / c, 0.5 * c);
            let mut change = 0.0f64;
            let mut znorm = 0.0f64;
            {
                let z = self.z.as_mut_slice();
                let zi = self.zinv.as_slice();
                for (zc, zic) in z.chunks_exact_mut(h).zip(zi.chunks_exact(h)) {
                    let mut cs = 0.0;
                    let mut ns = 0.0;
                    for (zv, ziv) in zc.iter_mut().zip(zic) {
                        let new = a1 * *zv + a2 * ziv;
                        cs += (new - *zv).abs();
                        ns += new.abs();
                        *zv = new;
                    }
                    change = change.max(cs);
                    znorm = znorm.max(ns);
                }
            }
            self.hamiltonian_symmetrize();
            if !change.is_finite() || !znorm.is_finite() {
                return Err(LinalgError::NonFinite {
                    what: "sign-function iterate",
                });
            }
            if change <= opts.sign_tol * znorm {
                return Ok(it);
            }
            if change <= 1e-2 * znorm {
                scaling = false;
            }
            if it == opts.max_sign_iterations {
                return Err(LinalgError::NoConvergence {
                    what: "Hamiltonian sign function (eigenvalues near the imaginary axis?)",
                    iterations: it,
                    residual: change / znorm,
                });
            }
        }
        Err(LinalgError::NoConvergence {
            what: "Hamiltonian sign function",
            iterations: opts.max_sign_iterations,
            residual: f64::INFINITY,
        })
    }

    /// Project `Z` onto the Hamiltonian matrices: `Z12`, `Z21` symmetric, `Z22 = -Z11'`.
    fn hamiltonian_symmetrize(&mut self) {
        let n = self.s.nrows();
        let h = 2 * n;
        let z = self.z.as_mut_slice();
        for j in 0..n {
            for i in 0..n {
                // Z11 and Z22 = -Z11'.
                if i <= j {
                    let z11_ij = z[j * h + i];
                    let z11_ji = z[i * h + j];
                    let z22_ji = z[(i + n) * h + j + n];
                    let z22_ij = z[(j + n) * h + i + n];
                    let n_ij = 0.5 * (z11_ij - z22_ji);
                    let n_ji = 0.5 * (z11_ji - z22_ij);
                    z[j * h + i] = n_ij;
                    z[i * h + j] = n_ji;
                    z[(i + n) * h + j + n] = -n_ij;
                    z[(j + n) * h + i + n] = -n_ji;
                }
                if i < j {
                    // Z12 (rows 0..n, cols n..2n) and Z21 (rows n..2n, cols 0..n) symmetric.
                    let v = 0.5 * (z[(j + n) * h + i] + z[(i + n) * h + j]);
                    z[(j + n) * h + i] = v;
                    z[(i + n) * h + j] = v;
                    let w = 0.5 * (z[j * h + i + n] + z[i * h + j + n]);
                    z[j * h + i + n] = w;
                    z[i * h + j + n] = w;
                }
            }
        }
    }

    /// From `Z = sign(H)`: `(Z + I)[I; K+] = 0` and `(Z - I)[I; K-] = 0`, i.e. the
    /// overdetermined `M K = N`, `M = [Z12; Z22 +- I]`, `N = -[Z11 +- I; Z21]`, solved in the
    /// least squares sense by Householder QR (Gardiner & Laub 1986). `M` and `N` live in the
    /// first `n` columns of the (now free) `zlu` and `zinv` buffers.
    fn extract(&mut self, which: Which) -> Result<(), LinalgError> {
        let n = self.s.nrows();
        let h = 2 * n;
        let sgn = match which {
            Which::Plus => 1.0,
            Which::Minus => -1.0,
        };
        {
            let z = self.z.as_slice();
            let mm = self.zlu.as_mut_slice();
            let nn = self.zinv.as_mut_slice();
            for j in 0..n {
                for i in 0..h {
                    let d = if i % n == j { sgn } else { 0.0 };
                    // Rows 0..n: Z12 | -(Z11 +- I);  rows n..2n: Z22 +- I | -Z21.
                    if i < n {
                        mm[j * h + i] = z[(j + n) * h + i];
                        nn[j * h + i] = -(z[j * h + i] + d);
                    } else {
                        mm[j * h + i] = z[(j + n) * h + i] + d;
                        nn[j * h + i] = -z[j * h + i];
                    }
                }
            }
        }
        if qr_lstsq_slice(
            self.zlu.as_mut_slice(),
            h,
            h,
            n,
            self.zinv.as_mut_slice(),
            n,
        )
        .is_err()
        {
            return Err(match which {
                Which::Plus => LinalgError::NoStabilizingSolution {
                    what: "stable invariant subspace of the Hamiltonian is not a graph",
                },
                Which::Minus => LinalgError::NoAntiStabilizingSolution {
                    what: "unstable invariant subspace of the Hamiltonian is not a graph",
                },
            });
        }
        let k = match which {
            Which::Plus => &mut self.kp,
            Which::Minus => &mut self.km,
        };
        {
            let ks = k.as_mut_slice();
            let nn = self.zinv.as_slice();
            for j in 0..n {
                ks[j * n..j * n + n].copy_from_slice(&nn[j * h..j * h + n]);
            }
        }
        symmetrize(k);
        check_finite(k, "CARE sign-function solution")
    }

    /// Warm start from the stored solutions (the previous call's), falling back to
    /// [`Self::solve_cold`] when they are missing, the iteration does not reach `tol` within
    /// `max_warm_iterations`, or the certificate `K+ - K- > 0` fails.
    pub fn solve_warm(
        &mut self,
        a: &OMatrix<f64, D, D>,
        b: &OMatrix<f64, D, M>,
        q: &OMatrix<f64, D, D>,
        r: &OMatrix<f64, M, M>,
        opts: &CareOptions,
    ) -> Result<CareReport, LinalgError> {
        self.check_inputs(a, b, q, r)?;
        self.history_len = 0;
        if !self.valid {
            return self.cold(a, q, opts, false, None);
        }
        let plus = self.warm_one(Which::Plus, a, q, opts, 0);
        let minus = match plus {
            Ok(_) => self.warm_one(Which::Minus, a, q, opts, 0),
            Err(e) => Err(e),
        };
        let gap = match (&plus, &minus) {
            (Ok(_), Ok(_)) => self.check_gap(),
            _ => Ok(()),
        };
        match (plus, minus, gap) {
            (Ok(stabilizing), Ok(antistabilizing), Ok(())) => Ok(CareReport {
                path: CarePath::Warm,
                solutions: CareSolutions::Both,
                fallback: false,
                fallback_reason: None,
                sign_iterations: 0,
                stabilizing,
                antistabilizing,
            }),
            (Err(e), _, _) | (_, Err(e), _) | (_, _, Err(e)) => {
                self.cold(a, q, opts, true, Some(e))
            }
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
        q: &OMatrix<f64, D, D>,
        r: &OMatrix<f64, M, M>,
        opts: &CareOptions,
    ) -> Result<CareReport, LinalgError> {
        self.solve_warm_single(Which::Minus, a, b, q, r, opts)
    }

    /// As [`Self::solve_warm_antistabilizing`] for the stabilising solution `K+` alone
    /// (infinite-horizon SDRE, station keeping); the final factorisation certifies that
    /// `A - S K+` is Hurwitz.
    pub fn solve_warm_stabilizing(
        &mut self,
        a: &OMatrix<f64, D, D>,
        b: &OMatrix<f64, D, M>,
        q: &OMatrix<f64, D, D>,
        r: &OMatrix<f64, M, M>,
        opts: &CareOptions,
    ) -> Result<CareReport, LinalgError> {
        self.solve_warm_single(Which::Plus, a, b, q, r, opts)
    }

    fn solve_warm_single(
        &mut self,
        which: Which,
        a: &OMatrix<f64, D, D>,
        b: &OMatrix<f64, D, M>,
        q: &OMatrix<f64, D, D>,
        r: &OMatrix<f64, M, M>,
        opts: &CareOptions,
    ) -> Result<CareReport, LinalgError> {
        self.check_inputs(a, b, q, r)?;
        // The start: the polynomial through the last refined solutions (see `history`),
        // evaluated at this call, into the solution slot.
        if self.history_of != which || !self.valid {
            self.history_len = 0;
        }
        for age in self.history_age[..self.history_len].iter_mut() {
            *age += 1;
        }
        while self.history_len > 0 && self.history_age[self.history_len - 1] > MAX_HISTORY_AGE {
            self.history_len -= 1;
        }
        let nodes = self.history_len.min(opts.extrapolation_order + 1);
        if nodes >= 2 {
            let k = match which {
                Which::Plus => &mut self.kp,
                Which::Minus => &mut self.km,
            };
            // Lagrange weight of node -age_j at 0.
            let ages = &self.history_age[..nodes];
            let mut w = [0.0f64; HISTORY];
            for (j, wj) in w.iter_mut().enumerate().take(nodes) {
                let aj = ages[j] as f64;
                *wj = ages
                    .iter()
                    .enumerate()
                    .filter(|&(i, _)| i != j)
                    .fold(1.0, |w, (_, &ai)| w * ai as f64 / (ai as f64 - aj));
            }
            // Two nodes per pass over the solution (the first pass assigns).
            let mut j = 0;
            while j < nodes {
                let h0 = self.history[self.history_slot[j]].as_slice();
                let ks = k.as_mut_slice();
                if j + 1 < nodes {
                    let h1 = self.history[self.history_slot[j + 1]].as_slice();
                    let (w0, w1) = (w[j], w[j + 1]);
                    for ((v, x0), x1) in ks.iter_mut().zip(h0).zip(h1) {
                        *v = if j == 0 { 0.0 } else { *v } + w0 * x0 + w1 * x1;
                    }
                } else {
                    for (v, x0) in ks.iter_mut().zip(h0) {
                        *v += w[j] * x0;
                    }
                }
                j += 2;
            }
        }
        // Renew the nodes before they are all far away: a call whose newest refined solution is
        // REFRESH_AGE calls old (or that has none) iterates at least once.
        let min_iterations =
            usize::from(self.history_len == 0 || self.history_age[0] >= REFRESH_AGE);
        let rep = self.solve_warm_single_inner(which, a, q, opts, min_iterations);
        match &rep {
            Ok(r) => {
                let one = match which {
                    Which::Plus => &r.stabilizing,
                    Which::Minus => &r.antistabilizing,
                };
                // A solution an iteration (or the cold method) produced in this call joins
                // the history; one accepted as extrapolated does not (its error would be
                // amplified by every later extrapolation).
                if one.iterations > 0 || r.path == CarePath::Cold {
                    self.history_slot.rotate_right(1);
                    self.history_age.rotate_right(1);
                    self.history[self.history_slot[0]].copy_from(match which {
                        Which::Plus => &self.kp,
                        Which::Minus => &self.km,
                    });
                    self.history_age[0] = 0;
                    self.history_len = (self.history_len + 1).min(HISTORY);
                    self.history_of = which;
                }
            }
            Err(_) => self.history_len = 0,
        }
        rep
    }

    fn solve_warm_single_inner(
        &mut self,
        which: Which,
        a: &OMatrix<f64, D, D>,
        q: &OMatrix<f64, D, D>,
        opts: &CareOptions,
        min_iterations: usize,
    ) -> Result<CareReport, LinalgError> {
        let mut rep = if self.valid {
            let warm = self
                .warm_one(which, a, q, opts, min_iterations)
                .and_then(|mut one| {
                    // `warm_one` returned right after `residual_of` of the final iterate.
                    if !self.is_exact(which) {
                        one.closed_loop_real_part = self.factor_closed_loop(which, a)?;
                        one.schur_factorizations += 1;
                    }
                    Ok(one)
                });
            match warm {
                Ok(one) => {
                    let (stabilizing, antistabilizing) = match which {
                        Which::Plus => (one, SolutionReport::NOT_COMPUTED),
                        Which::Minus => (SolutionReport::NOT_COMPUTED, one),
                    };
                    return Ok(CareReport {
                        path: CarePath::Warm,
                        solutions: match which {
                            Which::Plus => CareSolutions::StabilizingOnly,
                            Which::Minus => CareSolutions::AntistabilizingOnly,
                        },
                        fallback: false,
                        fallback_reason: None,
                        sign_iterations: 0,
                        stabilizing,
                        antistabilizing,
                    });
                }
                Err(e) => self.cold(a, q, opts, true, Some(e))?,
            }
        } else {
            self.cold(a, q, opts, false, None)?
        };
        // The cold method may end on a rounding-level stagnation with the Schur form of the
        // previous iterate: factor the final closed loop so the caller can reuse it.
        if !self.is_exact(which) {
            self.valid = false;
            let _ = self.residual_of(which, a, q);
            let x = self.factor_closed_loop(which, a)?;
            match which {
                Which::Plus => {
                    rep.stabilizing.closed_loop_real_part = x;
                    rep.stabilizing.schur_factorizations += 1;
                }
                Which::Minus => {
                    rep.antistabilizing.closed_loop_real_part = x;
                    rep.antistabilizing.schur_factorizations += 1;
                }
            }
            self.valid = true;
        }
        Ok(rep)
    }

    fn is_exact(&self, which: Which) -> bool {
        match which {
            Which::Plus => self.plus_exact,
            Which::Minus => self.minus_exact,
        }
    }

    /// Chord steps with the stored closed-loop Schur form; a fresh factorisation (a true
    /// Newton-Kleinman step) when the contraction is poor.
    /// `min_iterations` (0 or 1) forces a refinement even when the start meets `tol` (to renew
    /// the extrapolation's nodes).
    fn warm_one(
        &mut self,
        which: Which,
        a: &OMatrix<f64, D, D>,
        q: &OMatrix<f64, D, D>,
        opts: &CareOptions,
        min_iterations: usize,
    ) -> Result<SolutionReport, LinalgError> {
        let lyap = match which {
            Which::Plus => &self.lyap_p,
            Which::Minus => &self.lyap_m,
        };
        let mut rep = SolutionReport {
            residual: f64::INFINITY,
            start_residual: f64::NAN,
            iterations: 0,
            schur_factorizations: 0,
            closed_loop_real_part: match which {
                Which::Plus => lyap.max_real_eig(),
                Which::Minus => lyap.min_real_eig(),
            },
        };
        if !lyap.is_factored() {
            return Err(LinalgError::SchurFailed {
                what: "warm start without a stored Schur form",
            });
        }
        let mut prev = f64::INFINITY;
        loop {
            let rel = self.residual_of(which, a, q);
            rep.residual = rel;
            if rep.iterations == 0 {
                rep.start_residual = rel;
            }
            if !rel.is_finite() {
                return Err(LinalgError::NonFinite {
                    what: "CARE warm iterate",
                });
            }
            if rel <= opts.tol && rep.iterations >= min_iterations {
                return Ok(rep);
            }
            if rep.iterations == 0 && rel > opts.warm_max_start_residual {
                return Err(LinalgError::NoConvergence {
                    what: "CARE warm start too far from the solution",
                    iterations: 0,
                    residual: rel,
                });
            }
            if rep.iterations >= opts.max_warm_iterations {
                // Out of iterations: the result stands if it meets the acceptance level.
                if rel <= opts.accept {
                    return Ok(rep);
                }
                return Err(LinalgError::NoConvergence {
                    what: "CARE warm iteration",
                    iterations: rep.iterations,
                    residual: rel,
                });
            }
            // Refresh the Schur form (a true Newton step) when the chord contraction is poor,
            // or when at this contraction the remaining iterations would not reach `accept`.
            let poor = rep.iterations > 0 && {
                let ratio = rel / prev;
                let left = opts.max_warm_iterations.saturating_sub(rep.iterations);
                let projected = rel * libm::pow(ratio, left as f64);
                ratio > opts.refresh_ratio || projected > opts.accept
            };
            if poor {
                if rel <= opts.accept && rel > 0.5 * prev {
                    return Ok(rep); // rounding-level stagnation
                }
                rep.closed_loop_real_part = self.factor_closed_loop(which, a)?;
                rep.schur_factorizations += 1;
            }
            self.lyapunov_step(which)?;
            rep.iterations += 1;
            prev = rel;
        }
    }
}

/// `p` when `n = 2p`, `A = [[0, I_p], [0, *]]` and `G = [0; *]` exactly (column-major `a`,
/// `n x n`, and `g`, `n x m`), else 0.
fn sdc_half(a: &[f64], g: &[f64], n: usize, m: usize) -> usize {
    let p = n / 2;
    if p == 0 || 2 * p != n || a.len() < n * n || g.len() < n * m {
        return 0;
    }
    // Exact zeros (and ones) by sums of magnitudes, which vectorise and propagate a NaN.
    let zero = |x: &[f64]| x.iter().map(|v| v.abs()).sum::<f64>() == 0.0;
    if !zero(&a[..p * n]) {
        return 0;
    }
    for j in 0..p {
        let c = &a[(p + j) * n..(p + j) * n + p];
        if !(zero(&c[..j]) && c[j] == 1.0 && zero(&c[j + 1..])) {
            return 0;
        }
    }
    for j in 0..m {
        if !zero(&g[j * n..j * n + p]) {
            return 0;
        }
    }
    p
}

/// 1-norm of a square matrix (re-exported helper for reports).
pub fn care_residual_norm1<D: Dim>(m: &OMatrix<f64, D, D>) -> f64
where
    DefaultAllocator: Allocator<D, D>,
{
    norm1_slice(m.as_slice(), m.nrows())
}
