//! Refinement of a CARE solution on the stored closed-loop Schur form: Newton-Kleinman steps
//! (Kleinman, "On an iterative technique for Riccati equation computations", IEEE TAC 13,
//! 1968), each one Lyapunov solve `F' Delta + Delta F = -Res(K)` with `F = A - S K`, and the
//! chord variant of the warm start, which keeps the previous `F`'s Schur form and refactors it
//! only when the contraction is poor.

use super::weights::Weight;
use super::{
    Accuracy, Branch, CareAllocator, CareOptions, CareWorkspace, LoopOf, Scratch, SolutionReport,
};
use crate::linalg::checks::check_finite;
use crate::linalg::dense;
use crate::linalg::dense::symmetrize;
use crate::linalg::error::LinalgError;
use crate::linalg::lyapunov::LyapunovForm;
use nalgebra::{DefaultAllocator, Dim, OMatrix};

impl<D: Dim, M: Dim, H: Dim> CareWorkspace<D, M, H>
where
    DefaultAllocator: CareAllocator<D, M, H>,
{
    /// Factor the closed loop `A - S K` (after `residual_of`, which left `(KG)'` in `kgt`) and
    /// check the half plane of its spectrum. Returns the relevant extreme real part.
    pub(super) fn factor_closed_loop(
        &mut self,
        branch: Branch,
        a: &OMatrix<f64, D, D>,
    ) -> Result<f64, LinalgError> {
        self.closed_loop_of = LoopOf::Nothing;
        let lyap = &mut self.closed_loop;
        lyap.a.copy_from(a);
        let (n, m) = (self.g.nrows(), self.g.ncols());
        let Scratch { work, kgt, .. } = Scratch::of(
            self.z.as_mut_slice(),
            self.zlu.as_mut_slice(),
            self.zinv.as_mut_slice(),
            n,
            m,
        );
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
                kgt,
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
                kgt,
                n,
                1.0,
                lyap.a.as_mut_slice(),
            );
        }
        check_finite(&lyap.a, "CARE closed loop A - S K")?;
        lyap.refactor_stored(work)?;
        self.closed_loop_of = LoopOf::Current(branch);
        let x = branch
            .extreme_real_part(&self.closed_loop)
            .ok_or(LinalgError::NotReady {
                what: "CARE closed loop: no Schur form after its factorisation",
            })?;
        branch.check_half_plane(x)
    }

    /// One step `K += Delta` with `F' Delta + Delta F = -Res(K)`, `F` the stored closed loop
    /// (after `residual_of`, which left `Res(K)` in `res`).
    pub(super) fn lyapunov_step(&mut self, branch: Branch) -> Result<(), LinalgError> {
        let n = self.n();
        let Scratch {
            res, delta, w, tmp, ..
        } = Scratch::of(
            self.z.as_mut_slice(),
            self.zlu.as_mut_slice(),
            self.zinv.as_mut_slice(),
            n,
            self.g.ncols(),
        );
        // The step's operator is the branch's own closed loop (not the other branch's form).
        if self.closed_loop_of.branch() != Some(branch) {
            return Err(LinalgError::NotReady {
                what: "CARE Lyapunov step: the stored Schur form is not this branch's",
            });
        }
        for v in res.iter_mut() {
            *v = -*v;
        }
        self.closed_loop_of = LoopOf::Stale(branch);
        let sol = &mut self.branches[branch.index()];
        self.closed_loop
            .solve_raw(LyapunovForm::Transposed, res, delta, w, tmp)?;
        for (k, d) in sol.k.as_mut_slice().iter_mut().zip(delta.iter()) {
            *k += *d;
        }
        symmetrize(&mut sol.k);
        Ok(())
    }

    /// Newton-Kleinman refinement of the stored `K+` or `K-`: every step factors the current
    /// closed loop (checking its half plane) and solves one Lyapunov equation.
    pub(super) fn newton_refine(
        &mut self,
        branch: Branch,
        a: &OMatrix<f64, D, D>,
        q: Weight<'_, D>,
        opts: &CareOptions,
    ) -> Result<SolutionReport, LinalgError> {
        let mut rep = SolutionReport {
            accuracy: Accuracy::Converged,
            residual: f64::INFINITY,
            start_residual: f64::NAN,
            iterations: 0,
            schur_factorizations: 0,
            closed_loop_real_part: 0.0,
        };
        let mut prev = f64::INFINITY;
        loop {
            let rel = self.residual_of(branch, a, q);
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
                self.factor_closed_loop(branch, a).map_err(|e| match e {
                    LinalgError::NotStable { .. } => branch.no_solution(
                        "closed loop of the sign-function estimate is not Hurwitz",
                        "closed loop of the sign-function estimate is not anti-Hurwitz",
                    ),
                    e => e,
                })?;
            rep.schur_factorizations += 1;
            if rel <= opts.tol || rep.iterations >= opts.max_newton {
                break;
            }
            self.lyapunov_step(branch).map_err(|e| match e {
                LinalgError::SingularLyapunovOperator { .. } => branch.no_solution(
                    "closed loop has eigenvalues near the imaginary axis",
                    "closed loop has eigenvalues near the imaginary axis",
                ),
                e => e,
            })?;
            rep.iterations += 1;
            prev = rel;
        }
        if rep.residual <= opts.accept {
            Ok(rep)
        } else if rep.residual <= opts.usable {
            rep.accuracy = Accuracy::Accepted;
            Ok(rep)
        } else {
            Err(LinalgError::NoConvergence {
                what: "CARE Newton-Kleinman refinement",
                iterations: rep.iterations,
                residual: rep.residual,
            })
        }
    }

    /// Chord steps with the stored closed-loop Schur form; a fresh factorisation (a true
    /// Newton-Kleinman step) when the contraction is poor.
    /// `min_iterations` (0 or 1) forces a refinement even when the start meets `tol` (to renew
    /// the extrapolation's nodes).
    pub(super) fn warm_one(
        &mut self,
        branch: Branch,
        a: &OMatrix<f64, D, D>,
        q: Weight<'_, D>,
        opts: &CareOptions,
        min_iterations: usize,
    ) -> Result<SolutionReport, LinalgError> {
        // The stored form is the other branch's (or none): the first step is a Newton step,
        // whose factorisation sets the real part (0 until then).
        let foreign = self.closed_loop_of.branch() != Some(branch);
        let closed_loop_real_part = if foreign {
            0.0
        } else {
            branch
                .extreme_real_part(&self.closed_loop)
                .ok_or(LinalgError::NotReady {
                    what: "CARE warm start without a stored Schur form",
                })?
        };
        let mut rep = SolutionReport {
            accuracy: Accuracy::Converged,
            residual: f64::INFINITY,
            start_residual: f64::NAN,
            iterations: 0,
            schur_factorizations: 0,
            closed_loop_real_part,
        };
        let mut prev = f64::INFINITY;
        loop {
            let rel = self.residual_of(branch, a, q);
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
            if poor && rel <= opts.accept && rel > 0.5 * prev {
                return Ok(rep); // rounding-level stagnation
            }
            if poor || self.closed_loop_of.branch() != Some(branch) {
                rep.closed_loop_real_part = self.factor_closed_loop(branch, a)?;
                rep.schur_factorizations += 1;
            }
            self.lyapunov_step(branch)?;
            rep.iterations += 1;
            prev = rel;
        }
    }
}
