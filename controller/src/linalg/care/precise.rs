//! One Newton-Kleinman step on a compensated Riccati residual, for a solution whose closed loop
//! has an eigenvalue near the imaginary axis (CAREX 2.4: `-1.4e-7`): there the step turns the
//! rounding of the residual (~eps ||KA||) into an error of ~eps / |lambda|, and a residual
//! accurate to about eps^2 removes it. The residual `A'K + KA - (KG)(KG)' + Q` is accumulated
//! entry by entry with error-free transformations (TwoSum, TwoProduct by FMA; Ogita, Rump &
//! Oishi, "Accurate sum and dot product", SIAM J. Sci. Comput. 26, 2005, Algorithm 4.3 Dot2),
//! `KG` kept as an unevaluated sum `hi + lo` in the caller's [`BalancedScratch`]. Not for the
//! control loop.

use super::balance::BalancedScratch;
use super::scratch::Scratch;
use super::weights::Weight;
use super::{Branch, CareAllocator, CareOptions, CareWorkspace, SolutionReport};
use crate::linalg::checks::check_shape;
use crate::linalg::error::LinalgError;
use nalgebra::{DefaultAllocator, Dim, OMatrix};

/// A sum `s + c` accumulated without losing the rounding errors of its terms (Dot2).
#[derive(Clone, Copy, Default)]
struct Compensated {
    s: f64,
    c: f64,
}

impl Compensated {
    /// `self += x y`.
    fn add_product(&mut self, x: f64, y: f64) {
        let p = x * y;
        let ep = libm::fma(x, y, -p);
        self.add(p);
        self.c += ep;
    }

    /// `self += x`.
    fn add(&mut self, x: f64) {
        let s = self.s + x;
        let z = s - self.s;
        self.c += (self.s - (s - z)) + (x - z);
        self.s = s;
    }

    fn value(self) -> f64 {
        self.s + self.c
    }
}

impl<D: Dim, M: Dim, H: Dim> CareWorkspace<D, M, H>
where
    DefaultAllocator: CareAllocator<D, M, H>,
{
    /// After a successful solve of `a`, `q` (the same call's data): one Newton-Kleinman step
    /// on the compensated residual of `K+` with the stored closed-loop Schur form, kept when
    /// the (ordinary) residual afterwards is at most `opts.accept` and no larger than before;
    /// otherwise (or when the step fails) `K+` is restored. Returns the report of the `K+` now
    /// stored, with its residual and a fresh closed-loop factorisation when the step is kept.
    /// Bounded work: three O(n^2 (n + m)) loops and one Lyapunov solve.
    pub fn refine_stabilizing_precise(
        &mut self,
        rep: SolutionReport,
        a: &OMatrix<f64, D, D>,
        q: Weight<'_, D>,
        opts: &CareOptions,
        scratch: &mut BalancedScratch<D, M>,
    ) -> Result<SolutionReport, LinalgError> {
        let branch = Branch::Stabilizing;
        let (n, m) = (self.n(), self.g.ncols());
        check_shape(&scratch.a, n, n, "CARE precise refinement scratch")?;
        check_shape(&scratch.b, n, m, "CARE precise refinement scratch")?;
        let before = self.residual_of(branch, a, q);
        // The step's operator is K+'s closed loop; the one stored form may be K-'s (the cold
        // method refines K- last).
        if !self.loop_is_current(branch) {
            self.factor_closed_loop(branch, a)?;
        }
        // KG = hi + lo: hi in scratch.b, lo in the first n m entries of scratch.a.
        let k = &self.branches[branch.index()].k;
        for l in 0..m {
            for i in 0..n {
                let mut acc = Compensated::default();
                for j in 0..n {
                    acc.add_product(k[(i, j)], self.g[(j, l)]);
                }
                let hi = acc.value();
                scratch.b[(i, l)] = hi;
                scratch.a.as_mut_slice()[l * n + i] = (acc.s - hi) + acc.c;
            }
        }
        let (hi, lo) = (&scratch.b, &scratch.a.as_slice()[..n * m]);
        // Res(K) where `residual_of` leaves it and the Lyapunov step reads it (the scratch).
        let res = Scratch::of(
            self.z.as_mut_slice(),
            self.zlu.as_mut_slice(),
            self.zinv.as_mut_slice(),
            n,
            self.g.ncols(),
        )
        .res;
        for j in 0..n {
            for i in 0..n {
                let mut acc = Compensated::default();
                for l in 0..n {
                    acc.add_product(a[(l, i)], k[(l, j)]);
                    acc.add_product(k[(i, l)], a[(l, j)]);
                }
                for l in 0..m {
                    acc.add_product(-hi[(i, l)], hi[(j, l)]);
                    acc.add_product(-hi[(i, l)], lo[l * n + j]);
                    acc.add_product(-lo[l * n + i], hi[(j, l)]);
                }
                acc.add(q.at(i, j));
                res[j * n + i] = acc.value();
            }
        }
        // K before the step, to restore it if the step does not pay.
        scratch.q.copy_from(&self.branches[branch.index()].k);
        // A failed step (a singular Lyapunov operator on badly scaled data, CAREX 4.4) counts
        // as a step that does not pay.
        let after = match self.lyapunov_step(branch) {
            Ok(()) => self.residual_of(branch, a, q),
            Err(_) => f64::INFINITY,
        };
        if !(after <= opts.accept && after <= before) {
            self.branches[branch.index()].k.copy_from(&scratch.q);
            self.residual_of(branch, a, q);
            self.factor_closed_loop(branch, a)?;
            return Ok(rep);
        }
        let closed_loop_real_part = self.factor_closed_loop(branch, a)?;
        Ok(SolutionReport {
            residual: after,
            iterations: rep.iterations + 1,
            schur_factorizations: rep.schur_factorizations + 1,
            closed_loop_real_part,
            ..rep
        })
    }
}
