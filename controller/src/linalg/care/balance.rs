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
//! During the cold start `t3`'s diagonal holds `D` (`t3` is free until the refinement).

use super::{Branch, CareWorkspace};
use nalgebra::{allocator::Allocator, DefaultAllocator, Dim};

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
    /// Balance the Hamiltonian in `z` in place, `z <- T^-1 z T`, and leave `D` on the diagonal
    /// of `t3`.
    pub(super) fn balance_hamiltonian(&mut self) {
        let n = self.s.nrows();
        let h = 2 * n;
        self.t3.fill_with_identity();
        let z = self.z.as_mut_slice();
        let d = self.t3.as_mut_slice();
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
                d[i * n + i] *= f;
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

    /// `K <- D^-1 K D^-1` for the `K_s` just extracted from the balanced sign function.
    pub(super) fn unbalance_solution(&mut self, branch: Branch) {
        let n = self.s.nrows();
        let d = self.t3.as_slice();
        let ks = self.branches[branch.index()].k.as_mut_slice();
        for j in 0..n {
            for i in 0..n {
                ks[j * n + i] /= d[i * n + i] * d[j * n + j];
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
