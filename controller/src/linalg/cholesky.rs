//! Cholesky `A = L L'` of a symmetric positive definite matrix (Golub & Van Loan, Matrix
//! Computations, 4th ed., Alg. 4.2.2), its triangular solves and inverse, with the condition
//! estimate of `condition.rs`.
//!
//! The kernels work in place on column-major slices; [`CholeskyWorkspace`] owns the buffers.

use super::checks::{check_finite, check_finite_slice, check_shape};
use super::condition::norm1_estimate;
use super::dense::filled;
use super::dense::{add_columns, axpy, dot, poison};
use super::error::LinalgError;
use super::lu::SolveReport;
use super::norms::norm1_slice;
use nalgebra::{allocator::Allocator, Const, DefaultAllocator, Dim, OMatrix, OVector};

/// In-place Cholesky `A = L L'` (lower triangle; the strict upper triangle is zeroed).
/// Returns the index of the first non-positive (or non-finite) pivot as error. Left-looking
/// (Golub & Van Loan 4th ed., Alg. 4.2.2, gaxpy form): column `j` is `A[j.., j]` less the
/// combination of the columns `k < j` of `L` with coefficients `L[j, k]`, four columns per pass
/// over column `j`, then scaled by its pivot.
pub(crate) fn chol_factor_slice(a: &mut [f64], n: usize) -> Result<(), usize> {
    if a.len() < n * n {
        return Err(0);
    }
    for j in 0..n {
        let (left, right) = a.split_at_mut(j * n);
        let colj = &mut right[..n];
        colj[..j].fill(0.0);
        let left: &[f64] = left;
        add_columns(
            &mut colj[j..],
            |k| -left[k * n + j],
            |k| &left[k * n + j..k * n + n],
            0,
            j,
        );
        let d = colj[j];
        if !(d > 0.0) || !d.is_finite() {
            return Err(j);
        }
        let l = super::norms::sqrt(d);
        colj[j] = l;
        let inv = 1.0 / l;
        for v in colj[j + 1..].iter_mut() {
            *v *= inv;
        }
    }
    Ok(())
}

/// Solve `L y = b` in place (forward substitution) for every column of `b`.
pub(crate) fn chol_forward_slice(l: &[f64], n: usize, b: &mut [f64]) {
    if n == 0 {
        return;
    }
    if l.len() < n * n {
        poison(b);
        return;
    }
    let mut inv = [0.0f64; RECIPROCALS];
    let inv = reciprocal_diagonal(l, n, &mut inv);
    // Two columns at a time: two independent substitution chains per pass over L.
    let mut pairs = b.chunks_exact_mut(2 * n);
    for xy in &mut pairs {
        let (x, y) = xy.split_at_mut(n);
        forward_pair(l, n, x, y, inv);
    }
    let rest = pairs.into_remainder();
    if rest.len() >= n {
        forward_from(l, n, &mut rest[..n], 0, inv);
    }
}

/// [`forward_from`] from row 0 for two columns `x` and `y` at once: the two chains of the
/// diagonal blocks interleave and the combined updates share the loads of `L`.
#[inline]
fn forward_pair(l: &[f64], n: usize, x: &mut [f64], y: &mut [f64], inv: &[f64]) {
    let (x, y) = (&mut x[..n], &mut y[..n]);
    let pivot = |v: f64, c: usize| {
        if inv.len() == n {
            v * inv[c]
        } else {
            v / l[c * n + c]
        }
    };
    let mut k = 0;
    while k + 4 <= n {
        for q in 0..4 {
            let c = k + q;
            let (xc, yc) = (pivot(x[c], c), pivot(y[c], c));
            x[c] = xc;
            y[c] = yc;
            for r in (c + 1)..(k + 4) {
                let lrc = l[c * n + r];
                x[r] -= xc * lrc;
                y[r] -= yc * lrc;
            }
        }
        let (cx, cy) = (
            [x[k], x[k + 1], x[k + 2], x[k + 3]],
            [y[k], y[k + 1], y[k + 2], y[k + 3]],
        );
        let r0 = k + 4;
        let col = |q: usize| &l[(k + q) * n + r0..(k + q) * n + n];
        let (l0, l1, l2, l3) = (col(0), col(1), col(2), col(3));
        for (((((xr, yr), a0), a1), a2), a3) in x[r0..]
            .iter_mut()
            .zip(y[r0..].iter_mut())
            .zip(l0)
            .zip(l1)
            .zip(l2)
            .zip(l3)
        {
            *xr -= cx[0] * a0 + cx[1] * a1 + cx[2] * a2 + cx[3] * a3;
            *yr -= cy[0] * a0 + cy[1] * a1 + cy[2] * a2 + cy[3] * a3;
        }
        k += 4;
    }
    while k < n {
        let (xk, yk) = (pivot(x[k], k), pivot(y[k], k));
        x[k] = xk;
        y[k] = yk;
        let lk = &l[k * n + k + 1..k * n + n];
        axpy(&mut x[k + 1..n], -xk, lk);
        axpy(&mut y[k + 1..n], -yk, lk);
        k += 1;
    }
}

/// Pivots kept as reciprocals by the many-column substitutions (a division per row instead
/// of one per row and column); larger orders divide.
const RECIPROCALS: usize = 64;

/// `1 / L[k, k]` for `k < n` into `buf` when `n <= RECIPROCALS` (else an empty slice).
fn reciprocal_diagonal<'a>(l: &[f64], n: usize, buf: &'a mut [f64; RECIPROCALS]) -> &'a [f64] {
    if n > RECIPROCALS {
        return &[];
    }
    for (k, v) in buf.iter_mut().enumerate().take(n) {
        *v = 1.0 / l[k * n + k];
    }
    &buf[..n]
}

/// `L y = x` in place for one column whose entries above `start` are zero (so are those of the
/// solution): four unknowns at a time, then one pass of their combined update over the rest.
/// `inv` holds the reciprocal pivots (empty: divide).
#[inline]
fn forward_from(l: &[f64], n: usize, x: &mut [f64], start: usize, inv: &[f64]) {
    let pivot = |x: f64, c: usize| {
        if inv.len() == n {
            x * inv[c]
        } else {
            x / l[c * n + c]
        }
    };
    let mut k = start;
    while k + 4 <= n {
        // The 4x4 diagonal block, in order.
        for q in 0..4 {
            let c = k + q;
            let xc = pivot(x[c], c);
            x[c] = xc;
            for r in (c + 1)..(k + 4) {
                x[r] -= xc * l[c * n + r];
            }
        }
        let c = [-x[k], -x[k + 1], -x[k + 2], -x[k + 3]];
        let r0 = k + 4;
        add_columns(
            &mut x[r0..n],
            |q| c[q],
            |q| &l[(k + q) * n + r0..(k + q) * n + n],
            0,
            4,
        );
        k += 4;
    }
    while k < n {
        let xk = pivot(x[k], k);
        x[k] = xk;
        axpy(&mut x[k + 1..n], -xk, &l[k * n + k + 1..k * n + n]);
        k += 1;
    }
}

/// Solve `L' x = y` in place (backward substitution) for every column of `b`.
pub(crate) fn chol_backward_slice(l: &[f64], n: usize, b: &mut [f64]) {
    if n == 0 {
        return;
    }
    if l.len() < n * n {
        poison(b);
        return;
    }
    for x in b.chunks_exact_mut(n) {
        for k in (0..n).rev() {
            let d = dot(&l[k * n + k + 1..k * n + n], &x[k + 1..]);
            x[k] = (x[k] - d) / l[k * n + k];
        }
    }
}

/// `A^-1` into `out` from the Cholesky factor `L` of `A` (`n x n`, lower triangle): first
/// `L^-1` by forward substitution on the identity (column `j` of `L^-1` is zero above row `j`,
/// n^3/6 multiply-adds), then `A^-1 = L^-T L^-1` in place, entry `(i, j)`, `i >= j`, the dot
/// product of columns `i` and `j` of `L^-1` from row `i` (another n^3/6); the upper triangle is
/// the mirror, so the result is exactly symmetric. Golub & Van Loan 4th ed. 4.2.
pub(crate) fn chol_inverse_slice(l: &[f64], n: usize, out: &mut [f64]) {
    if l.len() < n * n || out.len() < n * n {
        poison(out);
        return;
    }
    out[..n * n].fill(0.0);
    let mut inv = [0.0f64; RECIPROCALS];
    let inv = reciprocal_diagonal(l, n, &mut inv);
    for (j, x) in out.chunks_exact_mut(n).enumerate().take(n) {
        x[j] = 1.0;
        forward_from(l, n, x, j, inv);
    }
    // Ascending i within column j: entry (i, j) overwrites L^-1[i, j], which no later entry of
    // the column (rows > i) reads; columns > j are read only.
    for j in 0..n {
        let (left, right) = out.split_at_mut((j + 1) * n);
        let colj = &mut left[j * n..];
        colj[j] = dot(&colj[j..], &colj[j..]);
        for i in (j + 1)..n {
            let coli = &right[(i - j - 1) * n..(i - j) * n];
            colj[i] = dot(&coli[i..], &colj[i..]);
        }
    }
    for j in 1..n {
        let (left, right) = out.split_at_mut(j * n);
        for (i, v) in right[..j].iter_mut().enumerate() {
            *v = left[i * n + j];
        }
    }
}

/// Cholesky factorisation `A = L L'` of a symmetric positive definite matrix.
pub struct CholeskyWorkspace<D: Dim>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    l: OMatrix<f64, D, D>,
    v: OVector<f64, D>,
    w: OVector<f64, D>,
    /// The range of the pivots `L_jj` of the stored factorisation; `None` until one succeeds
    /// (and after one fails).
    pivots: Option<PivotRange>,
}

/// Smallest and largest diagonal entry of `L`: `(max / min)^2` bounds the 2-norm condition
/// number of `A` from below, for free.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PivotRange {
    pub min: f64,
    pub max: f64,
}

impl<const N: usize> CholeskyWorkspace<Const<N>> {
    /// [`Self::new`] of a fixed size, at compile time.
    pub const ZEROED: Self = CholeskyWorkspace {
        l: filled(0.0),
        v: filled(0.0),
        w: filled(0.0),
        pivots: None,
    };
}

impl<D: Dim> CholeskyWorkspace<D>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    pub fn new(n: D) -> Self {
        CholeskyWorkspace {
            l: OMatrix::zeros_generic(n, n),
            v: OVector::zeros_generic(n, nalgebra::Const::<1>),
            w: OVector::zeros_generic(n, nalgebra::Const::<1>),
            pivots: None,
        }
    }

    /// Estimate of `kappa_1(A)` for the factored matrix (Hager-Higham on `A^{-1} = L^-T L^-1`).
    pub fn cond1_estimate(&mut self, a: &OMatrix<f64, D, D>) -> f64 {
        let n = self.l.nrows();
        let l = self.l.as_slice();
        let solve = |x: &mut [f64]| {
            chol_forward_slice(l, n, x);
            chol_backward_slice(l, n, x);
        };
        let (est, _) = norm1_estimate(
            n,
            self.v.as_mut_slice(),
            self.w.as_mut_slice(),
            solve,
            solve,
        );
        est * norm1_sym_lower(a.as_slice(), n)
    }

    /// Factor `a` (only its lower triangle is read). Errors on non-finite input or when `a` is
    /// not positive definite (the failing pivot is named).
    pub fn factor(&mut self, a: &OMatrix<f64, D, D>) -> Result<(), LinalgError> {
        let n = self.l.nrows();
        self.pivots = None;
        check_shape(a, n, n, "Cholesky input")?;
        self.factor_slice(a.as_slice())
    }

    /// [`Self::factor`] of the column-major `n x n` matrix in `a` (at least `n^2` long).
    pub fn factor_slice(&mut self, a: &[f64]) -> Result<(), LinalgError> {
        let n = self.l.nrows();
        self.pivots = None;
        let Some(a) = a.get(..n * n) else {
            return Err(LinalgError::DimensionMismatch {
                what: "Cholesky input (slice shorter than n x n)",
                expected: (n * n, 1),
                got: (a.len(), 1),
            });
        };
        check_finite_slice(a, "Cholesky input")?;
        self.l.as_mut_slice().copy_from_slice(a);
        chol_factor_slice(self.l.as_mut_slice(), n).map_err(|index| {
            LinalgError::NotPositiveDefinite {
                what: "Cholesky input",
                index,
            }
        })?;
        let ls = self.l.as_slice();
        self.pivots = Some((0..n).map(|j| ls[j * n + j]).fold(
            PivotRange {
                min: f64::INFINITY,
                max: 0.0,
            },
            |r, d| PivotRange {
                min: r.min.min(d),
                max: r.max.max(d),
            },
        ));
        Ok(())
    }

    /// The pivot range of the stored factorisation (`None`: none stored).
    pub fn pivot_range(&self) -> Option<PivotRange> {
        self.pivots
    }

    /// [`LinalgError::NotReady`] unless a factorisation is stored (a solve before `factor`).
    fn require_factor(&self) -> Result<(), LinalgError> {
        self.pivots.map(|_| ()).ok_or(LinalgError::NotReady {
            what: "Cholesky: no stored factorisation (factor first)",
        })
    }

    /// The lower-triangular factor `L`.
    pub fn factor_l(&self) -> &OMatrix<f64, D, D> {
        &self.l
    }

    /// `A^-1` of the factored matrix into `out` (exactly symmetric; n^3/3 multiply-adds, a
    /// third of solving with the identity).
    pub fn inverse_to(&self, out: &mut OMatrix<f64, D, D>) -> Result<(), LinalgError> {
        self.require_factor()?;
        let n = self.l.nrows();
        check_shape(out, n, n, "Cholesky inverse output")?;
        chol_inverse_slice(self.l.as_slice(), n, out.as_mut_slice());
        check_finite(out, "Cholesky inverse")
    }

    /// `trace(A^-1) = ||L^-1||_F^2` of the factored matrix: column i of L^-1 by forward
    /// substitution from row i (the rows above are zero), column-oriented so the update runs
    /// down contiguous columns of L; n^3 / 6 multiply-adds, the workspace's vector as scratch.
    pub fn inverse_trace(&mut self) -> Result<f64, LinalgError> {
        self.require_factor()?;
        let n = self.l.nrows();
        let l = self.l.as_slice();
        // One reciprocal per pivot, then each column e_i of L^-1 by the blocked substitution
        // from row i (its entries above i are zero).
        let mut buf = [0.0; RECIPROCALS];
        let inv = reciprocal_diagonal(l, n, &mut buf);
        let y = self.v.as_mut_slice();
        let mut sum = 0.0;
        for i in 0..n {
            y[i..].fill(0.0);
            y[i] = 1.0;
            forward_from(l, n, y, i, inv);
            sum += y[i..].iter().map(|v| v * v).sum::<f64>();
        }
        Ok(sum)
    }

    /// Solve `A X = B` in place.
    pub fn solve_in_place<C: Dim>(&self, b: &mut OMatrix<f64, D, C>) -> Result<(), LinalgError>
    where
        DefaultAllocator: Allocator<D, C>,
    {
        self.require_factor()?;
        let n = self.l.nrows();
        check_shape(b, n, b.ncols(), "Cholesky right-hand side")?;
        chol_forward_slice(self.l.as_slice(), n, b.as_mut_slice());
        chol_backward_slice(self.l.as_slice(), n, b.as_mut_slice());
        check_finite(b, "Cholesky solution")
    }

    /// Solve `A x = b` for SPD `A` into `x`, with the backward error.
    pub fn solve<C: Dim>(
        &mut self,
        a: &OMatrix<f64, D, D>,
        b: &OMatrix<f64, D, C>,
        x: &mut OMatrix<f64, D, C>,
    ) -> Result<SolveReport, LinalgError>
    where
        DefaultAllocator: Allocator<D, C>,
    {
        let n = self.l.nrows();
        check_shape(b, n, b.ncols(), "Cholesky right-hand side")?;
        check_shape(x, n, b.ncols(), "Cholesky output")?;
        check_finite(b, "Cholesky right-hand side")?;
        self.factor(a)?;
        x.copy_from(b);
        self.solve_in_place(x)?;
        // Backward error from the symmetric A (lower triangle as stored in a).
        let (asl, xs, bs) = (a.as_slice(), x.as_slice(), b.as_slice());
        let mut res = 0.0f64;
        for (xj, bj) in xs.chunks_exact(n.max(1)).zip(bs.chunks_exact(n.max(1))) {
            let mut colres = 0.0;
            for i in 0..n {
                let mut s = -bj[i];
                for (k, xk) in xj.iter().enumerate() {
                    let aik = if i >= k {
                        asl[k * n + i]
                    } else {
                        asl[i * n + k]
                    };
                    s += aik * xk;
                }
                colres += s.abs();
            }
            res = res.max(colres);
        }
        let anorm = norm1_sym_lower(asl, n);
        let den = anorm * norm1_slice(xs, n) + norm1_slice(bs, n);
        let cond = self.cond1_estimate(a);
        Ok(SolveReport {
            residual: if den > 0.0 { res / den } else { 0.0 },
            cond1_estimate: cond,
            iterations: 1,
        })
    }
}

/// 1-norm of the symmetric matrix whose lower triangle is stored in `a`.
fn norm1_sym_lower(a: &[f64], n: usize) -> f64 {
    let mut m = 0.0f64;
    for j in 0..n {
        let mut s = 0.0;
        for i in 0..n {
            s += if i >= j { a[j * n + i] } else { a[i * n + j] }.abs();
        }
        m = m.max(s);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Forward substitution (four unknowns per block, then their combined update) against the
    /// residual `L Y - B` of every column, for orders on and off the block size.
    #[test]
    fn forward_substitution_solves_every_column() {
        let mut rnd = crate::linalg::test_util::test_uniform(0x3c6e_f372_fe94_f82bu64);
        for &n in &[1usize, 5, 8, 13, 40] {
            let mut l = [0.0; 40 * 40];
            for j in 0..n {
                l[j * n + j] = 1.0 + rnd().abs();
                for i in j + 1..n {
                    l[j * n + i] = rnd();
                }
            }
            for &m in &[1usize, 7, 40, 70] {
                let b0: [f64; 40 * 70] = core::array::from_fn(|_| rnd());
                let mut y = b0;
                chol_forward_slice(&l, n, &mut y[..n * m]);
                for j in 0..m {
                    for i in 0..n {
                        let mut r = -b0[j * n + i];
                        for k in 0..=i {
                            r += l[k * n + i] * y[j * n + k];
                        }
                        assert!(r.abs() <= 1e-12, "residual {r} at {i},{j} (n {n}, m {m})");
                    }
                }
                assert_eq!(&y[n * m..], &b0[n * m..]);
            }
        }
    }

    /// trace(A^-1) from the factor against the trace of nalgebra's LU inverse of A, for orders
    /// on and off the substitution's block size.
    #[test]
    fn inverse_trace_matches_the_trace_of_the_inverse() {
        use nalgebra::DMatrix;
        let mut rnd = crate::linalg::test_util::test_uniform(0x9e37_79b9_7f4a_7c15u64);
        for &n in &[1usize, 3, 8, 13, 40] {
            let l = DMatrix::from_fn(n, n, |i, j| match i.cmp(&j) {
                core::cmp::Ordering::Less => 0.0,
                core::cmp::Ordering::Equal => 0.5 + rnd().abs(),
                core::cmp::Ordering::Greater => rnd(),
            });
            let a = &l * l.transpose();
            let mut chol = CholeskyWorkspace::new(nalgebra::Dyn(n));
            chol.factor(&a).unwrap();
            let got = chol.inverse_trace().unwrap();
            let want = a.clone().try_inverse().unwrap().trace();
            assert!(
                (got - want).abs() <= 1e-11 * want.abs(),
                "n {n}: inverse trace {got}, LU inverse {want}"
            );
        }
    }
}
