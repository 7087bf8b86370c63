//! Register-blocked dense product for the small column-major matrices of the control step
//! (40 x 40, 40 x 20). nalgebra's product of statically sized matrices runs column by column
//! (one axpy per entry of the right factor, every axpy a load and store of the whole output
//! column); this kernel keeps an 8 x 2 block of the output in registers over the whole inner
//! dimension. Safe code only: the slices are split with `chunks_exact`, so the inner loops
//! carry no bounds checks.

use nalgebra::{
    allocator::Allocator, ArrayStorage, DefaultAllocator, Dim, OMatrix, SMatrix, SVector,
};

/// `sum_i a[i] b[i]` over the shorter length, with four independent partial sums (a serial
/// floating-point sum is one dependent add per element; four chains let the adds overlap and
/// vectorise). Used by every dot-product-shaped inner loop of the solvers.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().min(b.len());
    let (a, b) = (&a[..len], &b[..len]);
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    for (x, y) in ra.iter().zip(rb) {
        acc[0] += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// `dst = src'` for the column-major `rows x cols` `src` (`dst` is `cols x rows`).
#[inline]
pub(crate) fn transpose(src: &[f64], rows: usize, cols: usize, dst: &mut [f64]) {
    for j in 0..cols {
        for i in 0..rows {
            dst[i * cols + j] = src[j * rows + i];
        }
    }
}

/// `y += alpha x` over the shorter length.
#[inline(always)]
pub(crate) fn axpy(y: &mut [f64], alpha: f64, x: &[f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// What a kernel does with its output when the slices do not fit the shape it was given (a
/// caller's bug, never data): every output entry becomes NaN, so the finiteness checks
/// downstream (every solver checks its result) report an error instead of the step flying on
/// stale numbers.
#[cold]
pub(crate) fn poison(out: &mut [f64]) {
    out.fill(f64::NAN);
}

/// `y += sum_k coef(k) col(k)` for `k` in `k0..k1`, four columns per pass over `y` (a
/// matrix-vector product by columns; every column at least as long as `y`).
#[inline(always)]
pub(crate) fn add_columns<'a>(
    y: &mut [f64],
    coef: impl Fn(usize) -> f64,
    col: impl Fn(usize) -> &'a [f64],
    k0: usize,
    k1: usize,
) {
    let mut k = k0;
    while k + 4 <= k1 {
        let (c0, c1, c2, c3) = (coef(k), coef(k + 1), coef(k + 2), coef(k + 3));
        let (x0, x1, x2, x3) = (col(k), col(k + 1), col(k + 2), col(k + 3));
        for ((((yi, a0), a1), a2), a3) in y.iter_mut().zip(x0).zip(x1).zip(x2).zip(x3) {
            *yi += c0 * a0 + c1 * a1 + c2 * a2 + c3 * a3;
        }
        k += 4;
    }
    while k < k1 {
        axpy(y, coef(k), col(k));
        k += 1;
    }
}

/// `C = beta C + alpha A B` with `A` `n x k`, `B` `k x m`, `C` `n x m`, all column-major and
/// contiguous. `beta == 0` overwrites `C` (NaN in `C` does not propagate). A slice shorter than
/// its shape poisons `C` ([`poison`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn gemm(
    alpha: f64,
    a: &[f64],
    n: usize,
    k: usize,
    b: &[f64],
    m: usize,
    beta: f64,
    c: &mut [f64],
) {
    gemm_impl(alpha, a, n, k, b, m, beta, c, false);
}

/// `C = A B` for a product known to be symmetric (`A` `n x k`, `B` `k x n`, e.g. `U Y U'` or
/// `X' X`): only the lower triangle (by 8-row blocks) is computed, the upper one is its mirror,
/// so `C` is exactly symmetric and costs a little over half a product.
pub(crate) fn mul_sym(a: &[f64], n: usize, k: usize, b: &[f64], c: &mut [f64]) {
    if c.len() < n * n {
        poison(c);
        return;
    }
    gemm_impl(1.0, a, n, k, b, n, 0.0, c, true);
    for j in 1..n {
        let (left, right) = c.split_at_mut(j * n);
        for (i, v) in right[..j].iter_mut().enumerate() {
            *v = left[i * n + j];
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn gemm_impl(
    alpha: f64,
    a: &[f64],
    n: usize,
    k: usize,
    b: &[f64],
    m: usize,
    beta: f64,
    c: &mut [f64],
    lower: bool,
) {
    if n == 0 || m == 0 {
        return;
    }
    if a.len() < n * k || b.len() < k * m || c.len() < n * m {
        poison(c);
        return;
    }
    gemm_ld(alpha, a, 0, n, n, k, b, k, m, beta, c, n, lower);
}

/// `C = beta C + alpha A B` on sub-blocks: `A` `n x k` starting at row `a_row` of a
/// column-major array with leading dimension `lda` and at least `k` whole columns (column `p`
/// of `A` is `a[p lda + a_row..p lda + a_row + n]`), `B` `k x m` with leading dimension `ldb`,
/// `C` `n x m` with `ldc`. A slice too short or a block that does not fit poisons `C`
/// ([`poison`]).
#[allow(clippy::too_many_arguments)]
pub(crate) fn gemm_strided(
    alpha: f64,
    a: &[f64],
    a_row: usize,
    lda: usize,
    n: usize,
    k: usize,
    b: &[f64],
    ldb: usize,
    m: usize,
    beta: f64,
    c: &mut [f64],
    ldc: usize,
) {
    gemm_ld(alpha, a, a_row, lda, n, k, b, ldb, m, beta, c, ldc, false);
}

#[allow(clippy::too_many_arguments)]
fn gemm_ld(
    alpha: f64,
    a: &[f64],
    a_row: usize,
    lda: usize,
    n: usize,
    k: usize,
    b: &[f64],
    ldb: usize,
    m: usize,
    beta: f64,
    c: &mut [f64],
    ldc: usize,
    lower: bool,
) {
    if n == 0 || m == 0 {
        return;
    }
    if a_row + n > lda || ldb < k || ldc < n {
        poison(c);
        return;
    }
    let need = |rows: usize, ld: usize, cols: usize| {
        if cols == 0 {
            0
        } else {
            (cols - 1) * ld + rows
        }
    };
    if a.len() < k * lda || b.len() < need(k, ldb, m) || c.len() < need(n, ldc, m) {
        poison(c);
        return;
    }
    if k == 0 {
        for j in 0..m {
            scale(beta, &mut c[j * ldc..j * ldc + n]);
        }
        return;
    }
    let a = &a[..k * lda];
    let nb = n - n % 8;
    let mut j = 0;
    while j + 1 < m {
        let b0 = &b[j * ldb..j * ldb + k];
        let b1 = &b[(j + 1) * ldb..(j + 1) * ldb + k];
        let (cl, cr) = c.split_at_mut((j + 1) * ldc);
        let c0 = &mut cl[j * ldc..j * ldc + n];
        let c1 = &mut cr[..n];
        let first = if lower { (j / 8) * 8 } else { 0 };
        column_pair(alpha, a, a_row, lda, first, nb, [b0, b1], beta, [c0, c1]);
        j += 2;
    }
    if j < m {
        // An odd last column.
        let b0 = &b[j * ldb..j * ldb + k];
        let c0 = &mut c[j * ldc..j * ldc + n];
        let first = if lower { (j / 8) * 8 } else { 0 };
        column_single(alpha, a, a_row, lda, first, nb, b0, beta, c0);
    }
}

/// Two columns of `C = alpha A B + beta C` (rows `first..n` of `c0`, `c1`, `n = c0.len()`),
/// eight rows per pass while `nb` allows: one pass over A serves both columns. A's columns are
/// those of the array `a` (leading dimension `lda`), its rows `r0..r0 + n` of each.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn column_pair(
    alpha: f64,
    a: &[f64],
    r0: usize,
    lda: usize,
    first: usize,
    nb: usize,
    [b0, b1]: [&[f64]; 2],
    beta: f64,
    [c0, c1]: [&mut [f64]; 2],
) {
    let n = c0.len();
    let cols = || a.chunks_exact(lda);
    let mut i0 = first;
    while i0 < nb {
        let mut s0 = [0.0f64; 8];
        let mut s1 = [0.0f64; 8];
        for (acol, (&x0, &x1)) in cols().zip(b0.iter().zip(b1)) {
            let blk = &acol[r0 + i0..r0 + i0 + 8];
            for r in 0..8 {
                s0[r] += blk[r] * x0;
                s1[r] += blk[r] * x1;
            }
        }
        store(alpha, beta, &s0, &mut c0[i0..i0 + 8]);
        store(alpha, beta, &s1, &mut c1[i0..i0 + 8]);
        i0 += 8;
    }
    for i in nb.max(first)..n {
        let mut s0 = 0.0;
        let mut s1 = 0.0;
        for (acol, (&x0, &x1)) in cols().zip(b0.iter().zip(b1)) {
            let v = acol[r0 + i];
            s0 += v * x0;
            s1 += v * x1;
        }
        c0[i] = out(alpha, beta, s0, c0[i]);
        c1[i] = out(alpha, beta, s1, c1[i]);
    }
}

/// One column of `C = alpha A B + beta C`, as [`column_pair`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn column_single(
    alpha: f64,
    a: &[f64],
    r0: usize,
    lda: usize,
    first: usize,
    nb: usize,
    b0: &[f64],
    beta: f64,
    c0: &mut [f64],
) {
    let n = c0.len();
    let cols = || a.chunks_exact(lda);
    let mut i0 = first;
    while i0 < nb {
        let mut s0 = [0.0f64; 8];
        for (acol, &x0) in cols().zip(b0) {
            let blk = &acol[r0 + i0..r0 + i0 + 8];
            for r in 0..8 {
                s0[r] += blk[r] * x0;
            }
        }
        store(alpha, beta, &s0, &mut c0[i0..i0 + 8]);
        i0 += 8;
    }
    for i in nb.max(first)..n {
        let mut s0 = 0.0;
        for (acol, &x0) in cols().zip(b0) {
            s0 += acol[r0 + i] * x0;
        }
        c0[i] = out(alpha, beta, s0, c0[i]);
    }
}

/// `C = A B` (see [`gemm`]).
pub(crate) fn mul(a: &[f64], n: usize, k: usize, b: &[f64], m: usize, c: &mut [f64]) {
    gemm(1.0, a, n, k, b, m, 0.0, c);
}

#[inline(always)]
fn out(alpha: f64, beta: f64, s: f64, c: f64) -> f64 {
    if beta == 0.0 {
        alpha * s
    } else {
        beta * c + alpha * s
    }
}

#[inline(always)]
fn store(alpha: f64, beta: f64, s: &[f64; 8], c: &mut [f64]) {
    if beta == 0.0 {
        for (cv, &sv) in c.iter_mut().zip(s) {
            *cv = alpha * sv;
        }
    } else {
        for (cv, &sv) in c.iter_mut().zip(s) {
            *cv = beta * *cv + alpha * sv;
        }
    }
}

fn scale(beta: f64, c: &mut [f64]) {
    for v in c.iter_mut() {
        *v = if beta == 0.0 { 0.0 } else { beta * *v };
    }
}

/// A fixed-size matrix with every entry `zero`, usable in a `const` (nalgebra's `zeros` is not
/// a `const fn`): the compile-time buffers of an unconfigured controller, which a slot takes
/// by a copy of constant memory instead of stack temporaries.
pub(crate) const fn filled<T: Copy, const R: usize, const C: usize>(zero: T) -> SMatrix<T, R, C> {
    SMatrix::from_array_storage(ArrayStorage([[zero; R]; C]))
}

/// Replace a square matrix by its symmetric part `(M + M') / 2`.
pub(crate) fn symmetrize<D: Dim>(m: &mut OMatrix<f64, D, D>)
where
    DefaultAllocator: Allocator<D, D>,
{
    let n = m.nrows();
    let s = m.as_mut_slice();
    for j in 0..n {
        for i in (j + 1)..n {
            let v = 0.5 * (s[j * n + i] + s[i * n + j]);
            s[j * n + i] = v;
            s[i * n + j] = v;
        }
    }
}

/// `y = A x + beta y` (nalgebra's `gemv`). Not inlined: on the Cortex-A53 the unrolled 40 x 40
/// products kept kilobytes of spills in the frame of the step's command path.
#[inline(never)]
pub(crate) fn gemv<const R: usize, const C: usize>(
    y: &mut SVector<f64, R>,
    a: &SMatrix<f64, R, C>,
    x: &SVector<f64, C>,
    beta: f64,
) {
    y.gemv(1.0, a, x, beta);
}

/// `y = A' x` (nalgebra's `gemv_tr`), not inlined for the same reason as [`gemv`].
#[inline(never)]
pub(crate) fn gemv_tr<const R: usize, const C: usize>(
    y: &mut SVector<f64, C>,
    a: &SMatrix<f64, R, C>,
    x: &SVector<f64, R>,
) {
    y.gemv_tr(1.0, a, x, 0.0);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(
        alpha: f64,
        a: &[f64],
        n: usize,
        k: usize,
        b: &[f64],
        m: usize,
        beta: f64,
        c: &mut [f64],
    ) {
        for j in 0..m {
            for i in 0..n {
                let mut s = 0.0;
                for p in 0..k {
                    s += a[p * n + i] * b[j * k + p];
                }
                c[j * n + i] = if beta == 0.0 {
                    alpha * s
                } else {
                    beta * c[j * n + i] + alpha * s
                };
            }
        }
    }

    /// A shape the slices cannot hold is a caller's bug: the output becomes NaN (so the solvers'
    /// finiteness checks report it), never a silently unchanged buffer.
    #[test]
    fn misfit_shapes_poison_the_output() {
        let a = [1.0; 16];
        let b = [1.0; 16];
        let mut c = [2.0; 16];
        gemm(1.0, &a, 4, 4, &b[..8], 4, 0.0, &mut c); // B shorter than 4 x 4
        assert!(c.iter().all(|v| v.is_nan()));
        let mut c = [2.0; 16];
        gemm_strided(1.0, &a, 2, 4, 3, 4, &b, 4, 4, 0.0, &mut c, 4); // rows 2..5 of lda 4
        assert!(c.iter().all(|v| v.is_nan()));
        let mut c = [2.0; 8];
        mul_sym(&a, 4, 4, &b, &mut c); // C shorter than 4 x 4
        assert!(c.iter().all(|v| v.is_nan()));
        let mut c = [2.0; 16];
        crate::linalg::quasi_triangular::mul(&a, &b[..8], &mut c, 4, &[1, 2, 3, 4]);
        assert!(c.iter().all(|v| v.is_nan()));
        let mut x = [2.0; 8];
        crate::linalg::cholesky::chol_forward_slice(&a[..8], 4, &mut x); // L shorter than 4 x 4
        assert!(x.iter().all(|v| v.is_nan()));
        // Empty shapes are not misfits: nothing to write.
        let mut c = [2.0; 4];
        gemm(1.0, &a, 0, 4, &b, 4, 0.0, &mut c);
        assert_eq!(c, [2.0; 4]);
    }

    #[test]
    fn matches_naive_product() {
        let mut rnd = crate::linalg::test_util::test_uniform(0x2545_f491_4f6c_dd1du64);
        for &(n, k, m) in &[
            (40, 40, 40),
            (40, 20, 40),
            (20, 40, 40),
            (40, 40, 20),
            (7, 5, 3),
            (9, 1, 1),
            (16, 3, 5),
            (1, 1, 1),
            (3, 0, 2),
        ] {
            let a: [f64; 1600] = core::array::from_fn(|_| rnd());
            let b: [f64; 1600] = core::array::from_fn(|_| rnd());
            let c0: [f64; 1600] = core::array::from_fn(|_| rnd());
            for &(alpha, beta) in &[(1.0, 0.0), (-1.0, 1.0), (0.5, -2.0)] {
                let mut c1 = c0;
                let mut c2 = c0;
                gemm(alpha, &a, n, k, &b, m, beta, &mut c1);
                naive(alpha, &a, n, k, &b, m, beta, &mut c2);
                for i in 0..n * m {
                    assert!(
                        (c1[i] - c2[i]).abs() <= 1e-13 * (1.0 + c2[i].abs()),
                        "{n} {k} {m} {i}"
                    );
                }
                assert_eq!(&c1[n * m..], &c0[n * m..]);
            }
        }
    }

    #[test]
    fn strided_product_matches_naive_on_blocks() {
        let mut rnd = crate::linalg::test_util::test_uniform(0x1234_5678_9abc_def1u64);
        // Blocks of 40 x 40 storage: A = X[20.., 0..20], B = Y[20.., 20..], C = Z[0.., 20..].
        let x: [f64; 1600] = core::array::from_fn(|_| rnd());
        let y: [f64; 1600] = core::array::from_fn(|_| rnd());
        let z0: [f64; 1600] = core::array::from_fn(|_| rnd());
        for &(n, k, m) in &[(20, 20, 20), (40, 20, 20), (17, 9, 11)] {
            let mut z = z0;
            gemm_strided(
                -0.5,
                &x,
                20,
                40,
                n.min(20),
                k,
                &y[20 * 40 + 20..],
                40,
                m,
                1.0,
                &mut z[20 * 40..],
                40,
            );
            let n = n.min(20);
            for j in 0..40 {
                for i in 0..40 {
                    let mut e = z0[j * 40 + i];
                    if j >= 20 && j < 20 + m && i < n {
                        let mut s = 0.0;
                        for p in 0..k {
                            s += x[p * 40 + 20 + i] * y[(20 + (j - 20)) * 40 + 20 + p];
                        }
                        e += -0.5 * s;
                    }
                    assert!((z[j * 40 + i] - e).abs() <= 1e-13, "{n} {k} {m} {i} {j}");
                }
            }
        }
    }

    #[test]
    fn symmetric_product_matches_full() {
        let mut rnd = crate::linalg::test_util::test_uniform(0x9e37_79b9_7f4a_7c15u64);
        for &(n, k) in &[
            (40, 40),
            (40, 20),
            (20, 40),
            (7, 3),
            (9, 9),
            (17, 5),
            (1, 1),
            (2, 0),
        ] {
            // C = X X' with X n x k (A = X, B = X').
            let x: [f64; 1600] = core::array::from_fn(|_| rnd());
            let mut xt = [0.0; 1600];
            for i in 0..n {
                for p in 0..k {
                    xt[i * k + p] = x[p * n + i];
                }
            }
            let mut c1 = [7.0; 1600];
            let mut c2 = [7.0; 1600];
            mul_sym(&x, n, k, &xt, &mut c1);
            naive(1.0, &x, n, k, &xt, n, 0.0, &mut c2);
            for j in 0..n {
                for i in 0..n {
                    assert_eq!(c1[j * n + i], c1[i * n + j]);
                    let e = c2[j * n + i];
                    assert!(
                        (c1[j * n + i] - e).abs() <= 1e-13 * (1.0 + e.abs()),
                        "{n} {k}"
                    );
                }
            }
            assert!(c1[n * n..].iter().all(|&v| v == 7.0));
        }
    }
}
