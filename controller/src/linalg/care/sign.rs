//! The cold start: the matrix sign function of the Hamiltonian `H = [[A, -S], [-Q, -A']]` by
//! the Newton iteration with determinantal scaling (Byers, "Solving the algebraic Riccati
//! equation with the matrix sign function", Linear Algebra Appl. 85, 1987), and both solutions
//! from its null spaces, `(Z +- I)[I; K] = 0`, by least squares (Gardiner & Laub, Int. J.
//! Control 44, 1986). The iteration stops at `sign_tol` or, in its quadratic phase, when the
//! change stops halving (rounding-level stagnation; Higham, "Functions of Matrices", SIAM 2008,
//! ch. 5 on terminating the sign iterations). `cold_plus` is one attempt of the cold start (on
//! `H` or on the balanced `H`, see `balance.rs`): sign function, both extractions, `K+` refined.

use super::balance::Scaling;
use super::weights::Weight;
use super::{Branch, CareAllocator, CareOptions, CareWorkspace, SolutionReport};
use crate::linalg::checks::check_finite;
use crate::linalg::dense::symmetrize;
use crate::linalg::error::LinalgError;
use crate::linalg::lu::{lu_factor_slice, lu_inverse_slice, lu_logdet_slice};
use crate::linalg::qr::qr_lstsq_slice;
use nalgebra::{DefaultAllocator, Dim, OMatrix};

impl<D: Dim, M: Dim, H: Dim> CareWorkspace<D, M, H>
where
    DefaultAllocator: CareAllocator<D, M, H>,
{
    /// The sign function with `scaling`, both solutions extracted from it and `K+` refined:
    /// (sign iterations, `K+`'s report, whether `K-` was extracted).
    pub(super) fn cold_plus(
        &mut self,
        a: &OMatrix<f64, D, D>,
        q: Weight<'_, D>,
        opts: &CareOptions,
        scaling: Scaling,
    ) -> Result<(usize, SolutionReport, Result<(), LinalgError>), LinalgError> {
        let sign_iterations = self.sign_function(a, q, opts, scaling)?;
        self.extract(Branch::Stabilizing, scaling)?;
        // K+ is delivered whenever it exists; a missing K- is reported, not fatal.
        let minus = self.extract(Branch::Antistabilizing, scaling);
        let stabilizing = self.newton_refine(Branch::Stabilizing, a, q, opts)?;
        Ok((sign_iterations, stabilizing, minus))
    }

    /// `Z <- sign(H)`, `H = [[A, -S], [-Q, -A']]` (balanced first for `Scaling::Balanced`),
    /// by the scaled Newton iteration `Z <- (Z / c + c Z^-1) / 2`, `c = |det Z|^(1/2n)`,
    /// keeping `J Z` symmetric.
    ///
    /// Out of line: inlined into `cold_plus`, its spills stayed on the A53's stack under the
    /// refinement's Schur factorisations and Lyapunov solves, the deepest path of a control
    /// step (flight-image/README.md, "Memory budget", with the frame's size).
    #[inline(never)]
    pub(super) fn sign_function(
        &mut self,
        a: &OMatrix<f64, D, D>,
        q: Weight<'_, D>,
        opts: &CareOptions,
        scaling: Scaling,
    ) -> Result<usize, LinalgError> {
        let h = 2 * self.n();
        self.hamiltonian_into_z(a, q);
        if scaling == Scaling::Balanced {
            self.balance_hamiltonian();
        }
        let mut det_scaling = true;
        let mut prev_change = f64::INFINITY;
        for it in 1..=opts.max_sign_iterations {
            self.zlu.copy_from(&self.z);
            if lu_factor_slice(self.zlu.as_mut_slice(), h, self.hpiv.as_mut_slice()).is_err() {
                return Err(LinalgError::NoStabilizingSolution {
                    what: "Hamiltonian iterate singular (eigenvalue on the imaginary axis)",
                });
            }
            let c = if det_scaling {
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
            // Rounding-level stagnation in the quadratic (unscaled) phase: with eigenvalues of
            // H near the imaginary axis sign(H) is ill conditioned, and the iterates stall at
            // about eps cond(Z) above `sign_tol` (CAREX 2.5, eps = 1e-4: 8e-8), where the
            // change stops halving. The iterate is as good as it gets; Newton-Kleinman refines
            // the solutions extracted from it.
            if !det_scaling && change > 0.5 * prev_change && change <= 1e-2 * znorm {
                return Ok(it);
            }
            if change <= 1e-2 * znorm {
                det_scaling = false;
            }
            prev_change = change;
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

    /// `Z <- H = [[A, -S], [-Q, -A']]`, with `S` from the scratch (`zlu`, [`Self::form_s`]).
    pub(super) fn hamiltonian_into_z(&mut self, a: &OMatrix<f64, D, D>, q: Weight<'_, D>) {
        let n = self.n();
        let h = 2 * n;
        let z = self.z.as_mut_slice();
        let ssl = &self.zlu.as_slice()[..n * n];
        let asl = a.as_slice();
        for j in 0..n {
            for i in 0..n {
                z[j * h + i] = asl[j * n + i];
                z[(j + n) * h + i] = -ssl[j * n + i];
                z[j * h + i + n] = -q.at(i, j);
                z[(j + n) * h + i + n] = -asl[i * n + j];
            }
        }
    }

    /// Project `Z` onto the Hamiltonian matrices: `Z12`, `Z21` symmetric, `Z22 = -Z11'`.
    fn hamiltonian_symmetrize(&mut self) {
        let n = self.n();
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
    pub(super) fn extract(&mut self, branch: Branch, scaling: Scaling) -> Result<(), LinalgError> {
        let n = self.n();
        let h = 2 * n;
        let sgn = branch.pick(1.0, -1.0);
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
            return Err(branch.no_solution(
                "stable invariant subspace of the Hamiltonian is not a graph",
                "unstable invariant subspace of the Hamiltonian is not a graph",
            ));
        }
        {
            let ks = self.branches[branch.index()].k.as_mut_slice();
            let nn = self.zinv.as_slice();
            for j in 0..n {
                ks[j * n..j * n + n].copy_from_slice(&nn[j * h..j * h + n]);
            }
        }
        if scaling == Scaling::Balanced {
            self.unbalance_solution(branch);
        }
        let k = &mut self.branches[branch.index()].k;
        symmetrize(k);
        check_finite(k, "CARE sign-function solution")
    }
}
