//! LU with partial pivoting, solves, inverse and log-determinant (Golub & Van Loan, Matrix
//! Computations, 4th ed., Alg. 3.4.1 and 3.4.2), with the 1-norm condition estimate of
//! `condition.rs` on every factorisation.
//!
//! The kernels work in place on column-major slices; [`LuWorkspace`] owns the buffers and the
//! factorisation is a value it holds (queried through its methods).

use super::checks::{check_finite, check_shape};
use super::condition::norm1_estimate;
use super::dense::{dot, poison};
use super::error::LinalgError;
use super::norms::norm1_slice;
use nalgebra::{allocator::Allocator, DefaultAllocator, Dim, OMatrix, OVector};

/// Reciprocal condition numbers below this are "singular to working precision".
pub const RCOND_SINGULAR: f64 = f64::EPSILON;

// ---------------------------------------------------------------------------------------------
// Kernels on column-major slices.
// ---------------------------------------------------------------------------------------------

/// In-place LU with partial pivoting, `P A = L U`; `ipiv[k]` is the row swapped with row `k` at
/// step `k` (LAPACK convention). Returns the index of the first exactly-zero pivot as error.
pub(crate) fn lu_factor_slice(a: &mut [f64], n: usize, ipiv: &mut [usize]) -> Result<(), usize> {
    if a.len() < n * n || ipiv.len() < n {
        return Err(0);
    }
    let mut zero_pivot = None;
    for k in 0..n {
        // Pivot search in column k, rows k..n.
        let col = &a[k * n..k * n + n];
        let mut p = k;
        let mut pmax = 0.0;
        for (i, v) in col.iter().enumerate().skip(k) {
            if v.abs() > pmax {
                pmax = v.abs();
                p = i;
            }
        }
        ipiv[k] = p;
        if pmax == 0.0 {
            if zero_pivot.is_none() {
                zero_pivot = Some(k);
            }
            continue;
        }
        if p != k {
            for j in 0..n {
                a.swap(j * n + k, j * n + p);
            }
        }
        let (left, right) = a.split_at_mut((k + 1) * n);
        let colk = &mut left[k * n..];
        let inv = 1.0 / colk[k];
        for v in colk[k + 1..].iter_mut() {
            *v *= inv;
        }
        let colk = &colk[k + 1..];
        for colj in right.chunks_exact_mut(n) {
            let f = colj[k];
            if f != 0.0 {
                for (x, l) in colj[k + 1..].iter_mut().zip(colk.iter()) {
                    *x -= f * l;
                }
            }
        }
    }
    match zero_pivot {
        Some(k) => Err(k),
        None => Ok(()),
    }
}

/// Solve `A X = B` in place for `nrhs` columns, given the LU factors of `A`.
pub(crate) fn lu_solve_slice(lu: &[f64], n: usize, ipiv: &[usize], b: &mut [f64]) {
    if n == 0 {
        return;
    }
    if lu.len() < n * n || ipiv.len() < n {
        poison(b);
        return;
    }
    for x in b.chunks_exact_mut(n) {
        for k in 0..n {
            let p = ipiv[k];
            if p != k && p < n {
                x.swap(k, p);
            }
        }
        // L y = P b (unit lower).
        for k in 0..n {
            let xk = x[k];
            if xk != 0.0 {
                let l = &lu[k * n + k + 1..k * n + n];
                for (xi, li) in x[k + 1..].iter_mut().zip(l) {
                    *xi -= xk * li;
                }
            }
        }
        // U x = y.
        for k in (0..n).rev() {
            let xk = x[k] / lu[k * n + k];
            x[k] = xk;
            if xk != 0.0 {
                let u = &lu[k * n..k * n + k];
                for (xi, ui) in x[..k].iter_mut().zip(u) {
                    *xi -= xk * ui;
                }
            }
        }
    }
}

/// Solve `A' x = b` in place (one or more columns), given the LU factors of `A`.
pub(crate) fn lu_solve_t_slice(lu: &[f64], n: usize, ipiv: &[usize], b: &mut [f64]) {
    if n == 0 {
        return;
    }
    if lu.len() < n * n || ipiv.len() < n {
        poison(b);
        return;
    }
    for x in b.chunks_exact_mut(n) {
        // U' y = b: forward, column k of U is row k of U'.
        for k in 0..n {
            let u = &lu[k * n..k * n + k];
            let d = dot(u, &x[..k]);
            x[k] = (x[k] - d) / lu[k * n + k];
        }
        // L' z = y: backward.
        for k in (0..n).rev() {
            let l = &lu[k * n + k + 1..k * n + n];
            let d = dot(l, &x[k + 1..]);
            x[k] -= d;
        }
        for k in (0..n).rev() {
            let p = ipiv[k];
            if p != k && p < n {
                x.swap(k, p);
            }
        }
    }
}

/// `out = A^{-1}` from the LU factors (`A^{-1} = U^{-1} L^{-1} P`, LAPACK `dgetri` order).
pub(crate) fn lu_inverse_slice(lu: &[f64], n: usize, ipiv: &[usize], out: &mut [f64]) {
    if n == 0 {
        return;
    }
    if lu.len() < n * n || ipiv.len() < n || out.len() < n * n {
        poison(out);
        return;
    }
    for (j, x) in out.chunks_exact_mut(n).enumerate() {
        for v in x.iter_mut() {
            *v = 0.0;
        }
        x[j] = 1.0;
        // L^{-1} e_j has zeros above row j.
        for k in j..n {
            let xk = x[k];
            if xk != 0.0 {
                let l = &lu[k * n + k + 1..k * n + n];
                for (xi, li) in x[k + 1..].iter_mut().zip(l) {
                    *xi -= xk * li;
                }
            }
        }
        for k in (0..n).rev() {
            let xk = x[k] / lu[k * n + k];
            x[k] = xk;
            if xk != 0.0 {
                let u = &lu[k * n..k * n + k];
                for (xi, ui) in x[..k].iter_mut().zip(u) {
                    *xi -= xk * ui;
                }
            }
        }
    }
    // Undo the row interchanges as column interchanges, last first.
    for k in (0..n).rev() {
        let p = ipiv[k];
        if p != k && p < n {
            for i in 0..n {
                out.swap(k * n + i, p * n + i);
            }
        }
    }
}

/// `log |det A|` and the sign of `det A` from the LU factors.
pub(crate) fn lu_logdet_slice(lu: &[f64], n: usize, ipiv: &[usize]) -> (f64, f64) {
    let mut sign = 1.0;
    let mut log = 0.0;
    for k in 0..n.min(ipiv.len()) {
        let d = lu[k * n + k];
        if d < 0.0 {
            sign = -sign;
        }
        if ipiv[k] != k {
            sign = -sign;
        }
        log += libm::log(d.abs());
    }
    (sign, log)
}

/// What an LU factorisation found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LuReport {
    /// `||A||_1`.
    pub norm1: f64,
    /// Estimate of `kappa_1(A) = ||A||_1 ||A^{-1}||_1` (a lower bound, usually within a factor 3).
    pub cond1_estimate: f64,
    /// Triangular solves the estimator used (its "iterations").
    pub estimator_solves: usize,
}

/// Result of a solve or an inverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveReport {
    /// Normwise relative backward error `||A X - B||_1 / (||A||_1 ||X||_1 + ||B||_1)`
    /// (for the inverse, `B = I`).
    pub residual: f64,
    /// Condition estimate of `A` (see [`LuReport`]).
    pub cond1_estimate: f64,
    /// Estimator solves (the iteration count of this direct method).
    pub iterations: usize,
}

/// LU factorisation with partial pivoting of an `n x n` matrix, owning all of its buffers.
pub struct LuWorkspace<D: Dim>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    a: OMatrix<f64, D, D>,
    lu: OMatrix<f64, D, D>,
    ipiv: OVector<usize, D>,
    v: OVector<f64, D>,
    w: OVector<f64, D>,
    report: Option<LuReport>,
}

impl<D: Dim> LuWorkspace<D>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    /// Buffers for `n x n` matrices (`n = D::name()` for fixed sizes, `Dyn(n)` on the host).
    pub fn new(n: D) -> Self {
        LuWorkspace {
            a: OMatrix::zeros_generic(n, n),
            lu: OMatrix::zeros_generic(n, n),
            ipiv: OVector::from_element_generic(n, nalgebra::Const::<1>, 0usize),
            v: OVector::zeros_generic(n, nalgebra::Const::<1>),
            w: OVector::zeros_generic(n, nalgebra::Const::<1>),
            report: None,
        }
    }

    pub fn dim(&self) -> usize {
        self.a.nrows()
    }

    /// Factor `a` (copied into the workspace) and estimate its condition number. Errors on
    /// non-finite input, wrong size, an exact zero pivot, or `rcond < eps`.
    pub fn factor(&mut self, a: &OMatrix<f64, D, D>) -> Result<LuReport, LinalgError> {
        let n = self.dim();
        self.report = None;
        check_shape(a, n, n, "LU input")?;
        check_finite(a, "LU input")?;
        self.a.copy_from(a);
        self.lu.copy_from(a);
        self.factor_in_place()
    }

    fn factor_in_place(&mut self) -> Result<LuReport, LinalgError> {
        let n = self.dim();
        let norm1 = norm1_slice(self.a.as_slice(), n);
        if let Err(index) = lu_factor_slice(self.lu.as_mut_slice(), n, self.ipiv.as_mut_slice()) {
            return Err(LinalgError::Singular {
                what: "LU",
                index,
                rcond: 0.0,
            });
        }
        let (inv_est, solves) = inv_norm1_estimate(
            self.lu.as_slice(),
            n,
            self.ipiv.as_slice(),
            self.v.as_mut_slice(),
            self.w.as_mut_slice(),
        );
        let cond = norm1 * inv_est;
        if !cond.is_finite() || cond * RCOND_SINGULAR > 1.0 {
            return Err(LinalgError::Singular {
                what: "LU",
                index: n,
                rcond: if cond.is_finite() && cond > 0.0 {
                    1.0 / cond
                } else {
                    0.0
                },
            });
        }
        let r = LuReport {
            norm1,
            cond1_estimate: cond,
            estimator_solves: solves,
        };
        self.report = Some(r);
        Ok(r)
    }

    fn ready(&self) -> Result<LuReport, LinalgError> {
        self.report.ok_or(LinalgError::NotReady {
            what: "LU: no stored factorisation (factor first)",
        })
    }

    /// Solve `A X = B` in place with the stored factors (`B` is overwritten by `X`).
    pub fn solve_in_place<C: Dim>(&self, b: &mut OMatrix<f64, D, C>) -> Result<(), LinalgError>
    where
        DefaultAllocator: Allocator<D, C>,
    {
        self.ready()?;
        let n = self.dim();
        check_shape(b, n, b.ncols(), "LU right-hand side")?;
        lu_solve_slice(
            self.lu.as_slice(),
            n,
            self.ipiv.as_slice(),
            b.as_mut_slice(),
        );
        Ok(())
    }

    /// Solve `A' X = B` in place with the stored factors.
    pub fn solve_transpose_in_place<C: Dim>(
        &self,
        b: &mut OMatrix<f64, D, C>,
    ) -> Result<(), LinalgError>
    where
        DefaultAllocator: Allocator<D, C>,
    {
        self.ready()?;
        let n = self.dim();
        check_shape(b, n, b.ncols(), "LU right-hand side")?;
        lu_solve_t_slice(
            self.lu.as_slice(),
            n,
            self.ipiv.as_slice(),
            b.as_mut_slice(),
        );
        Ok(())
    }

    /// Factor `a` and solve `a x = b` into `x`, with the backward error and condition estimate.
    pub fn solve<C: Dim>(
        &mut self,
        a: &OMatrix<f64, D, D>,
        b: &OMatrix<f64, D, C>,
        x: &mut OMatrix<f64, D, C>,
    ) -> Result<SolveReport, LinalgError>
    where
        DefaultAllocator: Allocator<D, C>,
    {
        let n = self.dim();
        check_shape(b, n, b.ncols(), "solve right-hand side")?;
        check_shape(x, n, b.ncols(), "solve output")?;
        check_finite(b, "solve right-hand side")?;
        let r = self.factor(a)?;
        x.copy_from(b);
        self.solve_in_place(x)?;
        // Residual column by column without a scratch matrix: ||A x_j - b_j||_1.
        let mut res = 0.0f64;
        let (asl, xs, bs) = (self.a.as_slice(), x.as_slice(), b.as_slice());
        for (xj, bj) in xs.chunks_exact(n.max(1)).zip(bs.chunks_exact(n.max(1))) {
            let rv = self.v.as_mut_slice();
            rv.copy_from_slice(bj);
            for (k, xk) in xj.iter().enumerate() {
                for (ri, aik) in rv.iter_mut().zip(&asl[k * n..k * n + n]) {
                    *ri -= aik * xk;
                }
            }
            res = res.max(rv.iter().map(|v| v.abs()).sum());
        }
        let den = r.norm1 * norm1_slice(xs, n) + norm1_slice(bs, n);
        let residual = if den > 0.0 { res / den } else { 0.0 };
        check_finite(x, "solve output")?;
        Ok(SolveReport {
            residual,
            cond1_estimate: r.cond1_estimate,
            iterations: r.estimator_solves,
        })
    }

    /// Factor `a` and write `a^{-1}` into `out`.
    pub fn inverse(
        &mut self,
        a: &OMatrix<f64, D, D>,
        out: &mut OMatrix<f64, D, D>,
    ) -> Result<SolveReport, LinalgError> {
        let r = self.factor(a)?;
        self.inverse_to(out)?;
        // ||A X - I||_1 column by column.
        let n = self.dim();
        let mut res = 0.0f64;
        let (asl, xs) = (self.a.as_slice(), out.as_slice());
        for (j, xj) in xs.chunks_exact(n.max(1)).enumerate() {
            let rv = self.v.as_mut_slice();
            for (i, v) in rv.iter_mut().enumerate() {
                *v = if i == j { -1.0 } else { 0.0 };
            }
            for (k, xk) in xj.iter().enumerate() {
                for (ri, aik) in rv.iter_mut().zip(&asl[k * n..k * n + n]) {
                    *ri += aik * xk;
                }
            }
            res = res.max(rv.iter().map(|v| v.abs()).sum());
        }
        let den = r.norm1 * norm1_slice(xs, n) + 1.0;
        Ok(SolveReport {
            residual: res / den,
            cond1_estimate: r.cond1_estimate,
            iterations: r.estimator_solves,
        })
    }

    /// Write the inverse of the factored matrix into `out`.
    pub fn inverse_to(&self, out: &mut OMatrix<f64, D, D>) -> Result<(), LinalgError> {
        self.ready()?;
        let n = self.dim();
        check_shape(out, n, n, "inverse output")?;
        lu_inverse_slice(
            self.lu.as_slice(),
            n,
            self.ipiv.as_slice(),
            out.as_mut_slice(),
        );
        check_finite(out, "inverse output")
    }

    /// `(sign, log|det A|)` of the factored matrix.
    pub fn log_determinant(&self) -> Result<(f64, f64), LinalgError> {
        self.ready()?;
        Ok(lu_logdet_slice(
            self.lu.as_slice(),
            self.dim(),
            self.ipiv.as_slice(),
        ))
    }
}

/// Higham's estimate of `||A^{-1}||_1` from the LU factors (Alg. 4.1 of Higham 1988: at most
/// five power-method steps on `sign(A^{-1} x)`, plus the alternating-sign safeguard vector).
/// `x`, `xi` are length-`n` scratch vectors. Returns `(estimate, solves used)`.
pub(crate) fn inv_norm1_estimate(
    lu: &[f64],
    n: usize,
    ipiv: &[usize],
    x: &mut [f64],
    xi: &mut [f64],
) -> (f64, usize) {
    norm1_estimate(
        n,
        x,
        xi,
        |v| lu_solve_slice(lu, n, ipiv, v),
        |v| lu_solve_t_slice(lu, n, ipiv, v),
    )
}
