//! Symplectic balancing of the Hamiltonian for the cold start of badly scaled data (CAREX 2.1
//! with eps = 1e-8, where ||K+|| = 2e16; 4.4, the rotating axle, whose stiffnesses reach 7.6e11
//! against unit inertias): `H_s = T^-1 H T` with `T = diag(D, D^-1)`, `D` diagonal of powers of
//! two, chosen by the Parlett-Reinsch iteration (Parlett & Reinsch, "Balancing a matrix for
//! calculation of eigenvalues and eigenvectors", Numer. Math. 13, 1969; EISPACK BALANC) on the
//! pairs `(i, n + i)`. `H_s` is the Hamiltonian of `(D^-1 A D, D^-1 S D^-1, D Q D)`, its
//! solutions are `D K D`: the sign function and the extraction run on `H_s`, and `K = D^-1 K_s
//! D^-1` is refined on the original data. Powers of two keep every scaling exact, so `H_s` is
//! exactly Hamiltonian. Row `n + i` of `H` has the norm of column `i` and column `n + i` that
//! of row `i` (`Q`, `S` symmetric), so the iteration's factor for `n + i` is the reciprocal of
//! that for `i`: balancing the pairs is balancing `H` under the symplectic constraint.
//! During the cold start the workspace's `balance_d` holds `D` (the scratch is overwritten by the sign iteration).
//!
//! The fallback above refines `K` on the original data, which fails when the data themselves
//! are badly scaled (CAREX 4.4: ||A|| = 3e11, the Bartels-Stewart solve of the Newton step meets
//! a pivot below 8 eps max|T|). [`CareWorkspace::solve_cold_balanced`] instead scales the data,
//! `(D^-1 A D, D^-1 B, D Q D)`, runs the whole cold solve (sign function and Newton-Kleinman) on
//! them and unscales `K = D^-1 K_s D^-1`, checking residual and closed loop on the original
//! data. Its buffers are the caller's [`BalancedScratch`], so that `CareWorkspace` (and the
//! flight image, whose controller never calls it) does not grow.

use super::weights::Weight;
use super::{
    Accuracy, Branch, CareAllocator, CareOptions, CareReport, CareWorkspace, SolutionReport, Stored,
};
use crate::linalg::checks::check_shape;
use crate::linalg::error::LinalgError;
use nalgebra::{allocator::Allocator, DefaultAllocator, Dim, OMatrix, OVector};

/// The caller's buffers for [`CareWorkspace::solve_cold_balanced`]: the balanced data and the
/// scaling `D` (powers of two).
pub struct BalancedScratch<D: Dim, M: Dim>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D, M> + Allocator<D>,
{
    pub(super) a: OMatrix<f64, D, D>,
    pub(super) b: OMatrix<f64, D, M>,
    pub(super) q: OMatrix<f64, D, D>,
    d: OVector<f64, D>,
}

impl<D: Dim, M: Dim> BalancedScratch<D, M>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D, M> + Allocator<D>,
{
    /// Buffers for `n` states and `m` inputs.
    pub fn new(n: D, m: M) -> Self {
        BalancedScratch {
            a: OMatrix::zeros_generic(n, n),
            b: OMatrix::zeros_generic(n, m),
            q: OMatrix::zeros_generic(n, n),
            d: OVector::from_element_generic(n, nalgebra::Const::<1>, 1.0),
        }
    }

    /// The scaling `D` of the last balanced solve (powers of two).
    pub fn scaling(&self) -> &OVector<f64, D> {
        &self.d
    }

    /// `(D^-1 A D, D^-1 B, D Q D)` into the buffers (exact: `D` holds powers of two).
    fn scale(&mut self, a: &OMatrix<f64, D, D>, b: &OMatrix<f64, D, M>, q: Weight<'_, D>) {
        let d = &self.d;
        let (n, m) = (b.nrows(), b.ncols());
        for j in 0..n {
            for i in 0..n {
                self.a[(i, j)] = a[(i, j)] * d[j] / d[i];
                self.q[(i, j)] = q.at(i, j) * d[i] * d[j];
            }
        }
        for j in 0..m {
            for i in 0..n {
                self.b[(i, j)] = b[(i, j)] / d[i];
            }
        }
    }
}

/// Whether the cold start works on `H` or on the balanced `T^-1 H T`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Scaling {
    /// `H` as it is (the first attempt: the robot's path).
    None,
    /// `T^-1 H T`, when the first attempt found no stabilising solution.
    Balanced,
}

/// Parlett-Reinsch sweeps at most (each halves the imbalance by powers of two; EISPACK's
/// iteration converges in a few sweeps).
const MAX_SWEEPS: usize = 64;
/// Radix of the scaling factors.
const RADIX: f64 = 2.0;

impl<D: Dim, M: Dim, H: Dim> CareWorkspace<D, M, H>
where
    DefaultAllocator: CareAllocator<D, M, H>,
{
    /// Balance the Hamiltonian in `z` in place, `z <- T^-1 z T`, and leave `D` in `balance_d`.
    pub(super) fn balance_hamiltonian(&mut self) {
        let n = self.n();
        let h = 2 * n;
        self.balance_d.fill(1.0);
        let z = self.z.as_mut_slice();
        let d = self.balance_d.as_mut_slice();
        for _ in 0..MAX_SWEEPS {
            let mut converged = true;
            for i in 0..n {
                // 1-norms of column i and row i of H without the diagonal entry.
                let (mut c, mut r) = (0.0f64, 0.0f64);
                for j in (0..h).filter(|&j| j != i) {
                    c += z[i * h + j].abs();
                    r += z[j * h + i].abs();
                }
                let Some(f) = balancing_factor(c, r) else {
                    continue;
                };
                converged = false;
                d[i] *= f;
                // Column i and row n+i times f, row i and column n+i times 1/f.
                for j in 0..h {
                    z[i * h + j] *= f;
                    z[j * h + i] /= f;
                    z[j * h + n + i] *= f;
                    z[(n + i) * h + j] /= f;
                }
            }
            if converged {
                return;
            }
        }
    }

    /// Cold solve in balanced coordinates, for badly scaled data (CAREX 4.4): `D` from the
    /// symplectic balancing of the Hamiltonian (as the fallback of [`Self::solve_cold`]), then
    /// [`Self::solve_cold`] on `(D^-1 A D, D^-1 B, D Q D)`, whose Newton-Kleinman refinement
    /// thus runs on the balanced data, and `K = D^-1 K_s D^-1` (exact). The reported residuals,
    /// accuracies and closed-loop real parts are those of the unscaled solutions on the original
    /// data (a fresh residual and closed-loop factorisation there); `start_residual`,
    /// `iterations` are the balanced solve's. `K+` failing that check is an error; `K-` failing
    /// it is reported absent. Not for the control loop (the caller's `scratch` holds three
    /// `n x n`-sized buffers more).
    pub fn solve_cold_balanced(
        &mut self,
        a: &OMatrix<f64, D, D>,
        b: &OMatrix<f64, D, M>,
        q: Weight<'_, D>,
        r: &OMatrix<f64, M, M>,
        opts: &CareOptions,
        scratch: &mut BalancedScratch<D, M>,
    ) -> Result<CareReport, LinalgError> {
        let n = self.n();
        check_shape(&scratch.a, n, n, "CARE balanced scratch")?;
        check_shape(&scratch.b, n, self.g.ncols(), "CARE balanced scratch")?;
        self.stored = Stored::Nothing;
        self.history.clear();
        self.check_inputs(a, b, q, r)?;
        self.form_s()?;
        self.hamiltonian_into_z(a, q);
        self.balance_hamiltonian();
        scratch.d.copy_from(&self.balance_d);
        scratch.scale(a, b, q);
        // The scaled Q is a new matrix: checked as any other (an overflow is an error).
        let balanced =
            self.solve_cold(&scratch.a, &scratch.b, Weight::dense(&scratch.q)?, r, opts)?;
        // Back to the original data: G, S and the SDC structure of this call.
        self.check_inputs(a, b, q, r)?;
        let d = &scratch.d;
        let stabilizing = balanced
            .stabilizing
            .ok_or(LinalgError::NotReady {
                what: "CARE balanced solve without K+",
            })
            .and_then(|rep| self.unscaled(Branch::Stabilizing, rep, d, a, q, opts))?;
        let minus = match (balanced.antistabilizing, balanced.antistabilizing_error) {
            (_, Some(e)) => Err(e),
            (None, None) => Err(LinalgError::NotReady {
                what: "CARE balanced solve without K-",
            }),
            (Some(rep), None) => self
                .unscaled(Branch::Antistabilizing, rep, d, a, q, opts)
                .and_then(|rep| self.check_gap().map(|()| rep)),
        };
        let (antistabilizing, antistabilizing_error) = match minus {
            Ok(k) => (Some(k), None),
            Err(e) => (None, Some(e)),
        };
        self.stored = Stored::when(antistabilizing_error.is_none());
        Ok(CareReport {
            stabilizing: Some(stabilizing),
            antistabilizing,
            antistabilizing_error,
            ..balanced
        })
    }

    /// `K <- D^-1 K_s D^-1` for a branch solved on the balanced data, then its residual and
    /// closed loop on the original `a`, `q` (G of the original data in place): `rep` with those
    /// figures, or the error when the residual exceeds `opts.usable` or the closed loop is in
    /// the wrong half plane.
    fn unscaled(
        &mut self,
        branch: Branch,
        mut rep: SolutionReport,
        d: &OVector<f64, D>,
        a: &OMatrix<f64, D, D>,
        q: Weight<'_, D>,
        opts: &CareOptions,
    ) -> Result<SolutionReport, LinalgError> {
        let n = self.n();
        let k = &mut self.branches[branch.index()].k;
        for j in 0..n {
            for i in 0..n {
                k[(i, j)] /= d[i] * d[j];
            }
        }
        rep.residual = self.residual_of(branch, a, q);
        rep.accuracy = if rep.residual <= opts.accept {
            Accuracy::Converged
        } else if rep.residual <= opts.usable {
            Accuracy::Accepted
        } else {
            return Err(LinalgError::NoConvergence {
                what: "CARE balanced solve: residual on the original data",
                iterations: rep.iterations,
                residual: rep.residual,
            });
        };
        rep.closed_loop_real_part = self.factor_closed_loop(branch, a).map_err(|e| match e {
            LinalgError::NotStable { .. } => branch.no_solution(
                "balanced solution's closed loop is not Hurwitz on the original data",
                "balanced solution's closed loop is not anti-Hurwitz on the original data",
            ),
            e => e,
        })?;
        rep.schur_factorizations += 1;
        Ok(rep)
    }

    /// `K <- D^-1 K D^-1` for the `K_s` just extracted from the balanced sign function.
    pub(super) fn unbalance_solution(&mut self, branch: Branch) {
        let n = self.n();
        let d = self.balance_d.as_slice();
        let ks = self.branches[branch.index()].k.as_mut_slice();
        for j in 0..n {
            for i in 0..n {
                ks[j * n + i] /= d[i] * d[j];
            }
        }
    }
}

/// EISPACK BALANC's factor for a row of norm `r` and a column of norm `c` (off-diagonal): the
/// power of two `f` that brings `c f` and `r / f` within a factor of `RADIX`, when it reduces
/// `c + r` by at least 5 %; `None` otherwise (or for an empty row or column).
fn balancing_factor(c: f64, r: f64) -> Option<f64> {
    if !(c > 0.0 && r > 0.0 && c.is_finite() && r.is_finite()) {
        return None;
    }
    let (mut c2, mut f) = (c, 1.0f64);
    let s = c + r;
    // At most 2 x 1100 doublings span the exponent range of f64.
    for _ in 0..1100 {
        if c2 >= r / RADIX {
            break;
        }
        f *= RADIX;
        c2 *= RADIX * RADIX;
    }
    for _ in 0..1100 {
        if c2 < r * RADIX {
            break;
        }
        f /= RADIX;
        c2 /= RADIX * RADIX;
    }
    ((c2 + r) / f < 0.95 * s).then_some(f)
}
