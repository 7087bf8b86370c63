//! LU with partial pivoting, solves, inverse and Cholesky (Golub & Van Loan, Matrix Computations,
//! 4th ed., Alg. 3.4.1, 3.4.2 and 4.2.2) with the 1-norm condition estimate of Hager (1984) as
//! refined by Higham (ACM TOMS 14, 1988, Alg. 4.1; LAPACK `dlacn2`).
//!
//! The kernels work in place on column-major slices; the workspace types own the buffers.

use super::dense::{add_columns, axpy, dot, poison};
use super::{check_finite, check_shape, norm1_slice, LinalgError};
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

/// Hager-Higham estimate of `||B||_1` for an operator given by `apply(x) = B x` and
/// `apply_t(x) = B' x` (in place on length-`n` vectors). Returns `(estimate, applications)`.
pub(crate) fn norm1_estimate(
    n: usize,
    x: &mut [f64],
    xi: &mut [f64],
    mut apply: impl FnMut(&mut [f64]),
    mut apply_t: impl FnMut(&mut [f64]),
) -> (f64, usize) {
    if n == 0 || x.len() < n || xi.len() < n {
        return (0.0, 0);
    }
    let x = &mut x[..n];
    let xi = &mut xi[..n];
    let nf = n as f64;
    for v in x.iter_mut() {
        *v = 1.0 / nf;
    }
    apply(x);
    let mut solves = 1;
    let mut est: f64 = x.iter().map(|v| v.abs()).sum();
    if n == 1 {
        return (est, solves);
    }
    for (s, v) in xi.iter_mut().zip(x.iter()) {
        *s = if *v >= 0.0 { 1.0 } else { -1.0 };
    }
    x.copy_from_slice(xi);
    apply_t(x);
    solves += 1;
    let mut jmax = argmax_abs(x);
    for _ in 1..5 {
        for v in x.iter_mut() {
            *v = 0.0;
        }
        x[jmax] = 1.0;
        apply(x);
        solves += 1;
        let est_old = est;
        est = x.iter().map(|v| v.abs()).sum();
        let mut same = true;
        for (s, v) in xi.iter().zip(x.iter()) {
            let sv = if *v >= 0.0 { 1.0 } else { -1.0 };
            if sv != *s {
                same = false;
                break;
            }
        }
        if same || est <= est_old {
            est = est.max(est_old);
            break;
        }
        for (s, v) in xi.iter_mut().zip(x.iter()) {
            *s = if *v >= 0.0 { 1.0 } else { -1.0 };
        }
        x.copy_from_slice(xi);
        apply_t(x);
        solves += 1;
        let jnew = argmax_abs(x);
        if x[jnew].abs() <= x[jmax].abs() || jnew == jmax {
            break;
        }
        jmax = jnew;
    }
    // Safeguard: x_i = (-1)^i (1 + i/(n-1)).
    for (i, v) in x.iter_mut().enumerate() {
        let s = if i % 2 == 0 { 1.0 } else { -1.0 };
        *v = s * (1.0 + i as f64 / (nf - 1.0));
    }
    apply(x);
    solves += 1;
    let alt = 2.0 * x.iter().map(|v| v.abs()).sum::<f64>() / (3.0 * nf);
    (est.max(alt), solves)
}

fn argmax_abs(x: &[f64]) -> usize {
    let mut j = 0;
    let mut m = -1.0;
    for (i, v) in x.iter().enumerate() {
        if v.abs() > m {
            m = v.abs();
            j = i;
        }
    }
    j
}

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
        let l = super::sqrt(d);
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

// ---------------------------------------------------------------------------------------------
// LU workspace.
// ---------------------------------------------------------------------------------------------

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
        self.report.ok_or(LinalgError::Singular {
            what: "LU (not factored)",
            index: 0,
            rcond: 0.0,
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

// ---------------------------------------------------------------------------------------------
// Cholesky workspace.
// ---------------------------------------------------------------------------------------------

/// Cholesky factorisation `A = L L'` of a symmetric positive definite matrix.
pub struct CholeskyWorkspace<D: Dim>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    l: OMatrix<f64, D, D>,
    v: OVector<f64, D>,
    w: OVector<f64, D>,
    factored: bool,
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
            factored: false,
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
        self.factored = false;
        check_shape(a, n, n, "Cholesky input")?;
        check_finite(a, "Cholesky input")?;
        self.l.copy_from(a);
        chol_factor_slice(self.l.as_mut_slice(), n).map_err(|index| {
            LinalgError::NotPositiveDefinite {
                what: "Cholesky input",
                index,
            }
        })?;
        self.factored = true;
        Ok(())
    }

    /// The lower-triangular factor `L`.
    pub fn factor_l(&self) -> &OMatrix<f64, D, D> {
        &self.l
    }

    /// `A^-1` of the factored matrix into `out` (exactly symmetric; n^3/3 multiply-adds, a
    /// third of solving with the identity).
    pub fn inverse_to(&self, out: &mut OMatrix<f64, D, D>) -> Result<(), LinalgError> {
        if !self.factored {
            return Err(LinalgError::NotPositiveDefinite {
                what: "Cholesky (not factored)",
                index: 0,
            });
        }
        let n = self.l.nrows();
        check_shape(out, n, n, "Cholesky inverse output")?;
        chol_inverse_slice(self.l.as_slice(), n, out.as_mut_slice());
        check_finite(out, "Cholesky inverse")
    }

    /// Solve `A X = B` in place.
    pub fn solve_in_place<C: Dim>(&self, b: &mut OMatrix<f64, D, C>) -> Result<(), LinalgError>
    where
        DefaultAllocator: Allocator<D, C>,
    {
        if !self.factored {
            return Err(LinalgError::NotPositiveDefinite {
                what: "Cholesky (not factored)",
                index: 0,
            });
        }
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

/// Least squares `min ||M X - B||_F` for a full-column-rank `rows x cols` matrix `M`
/// (`rows >= cols`), by Householder QR (Golub & Van Loan, Alg. 5.2.1 and 5.3.2). `m` (leading
/// dimension `ld >= rows`) is overwritten by the factors, `b` (`nrhs` columns, leading dimension
/// `ld`) by `Q' B`; its first `cols` rows then hold `X`. Errors with the column index when `R`
/// is numerically rank deficient (`|r_kk| <= rows * eps * max |r_jj|`).
pub(crate) fn qr_lstsq_slice(
    m: &mut [f64],
    ld: usize,
    rows: usize,
    cols: usize,
    b: &mut [f64],
    nrhs: usize,
) -> Result<(), usize> {
    if rows < cols || ld < rows || m.len() < ld * cols || b.len() < ld * nrhs {
        return Err(0);
    }
    let mut rmax = 0.0f64;
    for k in 0..cols {
        let (left, right) = m.split_at_mut((k + 1) * ld);
        let v = &mut left[k * ld + k..k * ld + rows];
        let norm = super::fro_slice(v);
        if norm == 0.0 {
            return Err(k);
        }
        let alpha = if v[0] > 0.0 { -norm } else { norm };
        // v = x - alpha e1, normalised so that v[0] = 1; H = I - tau v v'.
        let v0 = v[0] - alpha;
        let inv = 1.0 / v0;
        for x in v[1..].iter_mut() {
            *x *= inv;
        }
        let tau = -v0 / alpha;
        v[0] = 1.0;
        let v = &left[k * ld + k..k * ld + rows];
        let apply = |col: &mut [f64]| {
            let c = &mut col[k..rows];
            let f = tau * dot(c, v);
            if f != 0.0 {
                for (ci, vi) in c.iter_mut().zip(v) {
                    *ci -= f * vi;
                }
            }
        };
        for col in right.chunks_exact_mut(ld).take(cols - k - 1) {
            apply(col);
        }
        for col in b.chunks_exact_mut(ld).take(nrhs) {
            apply(col);
        }
        // Store r_kk (the reflector is no longer needed).
        left[k * ld + k] = alpha;
        rmax = rmax.max(alpha.abs());
    }
    let thresh = rows as f64 * f64::EPSILON * rmax;
    for k in 0..cols {
        if !(m[k * ld + k].abs() > thresh) {
            return Err(k);
        }
    }
    // Back substitution R X = (Q'B)[0..cols].
    for col in b.chunks_exact_mut(ld).take(nrhs) {
        for k in (0..cols).rev() {
            let xk = col[k] / m[k * ld + k];
            col[k] = xk;
            if xk != 0.0 {
                for (ci, ri) in col[..k].iter_mut().zip(&m[k * ld..k * ld + k]) {
                    *ci -= xk * ri;
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Forward substitution (four unknowns per block, then their combined update) against the
    /// residual `L Y - B` of every column, for orders on and off the block size.
    #[test]
    fn forward_substitution_solves_every_column() {
        let mut rnd = crate::linalg::test_uniform(0x3c6e_f372_fe94_f82bu64);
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
}
