//! Kernels for upper quasi-triangular matrices (the `T` of a real Schur form: upper triangular
//! but for 2x2 diagonal blocks), column-major slices: products and solves that skip the zero
//! lower part (about 1/6 of the dense flops for a product of two, 1/2 for one with a full
//! matrix). Golub & Van Loan, Matrix Computations, 4th ed., 3.1 and 7.6.
//!
//! The structure is described by column extents: rows `0..ext[j]` of column `j` may be
//! nonzero (`ext[j] = j + 2` for the first column of a 2x2 block, `j + 1` otherwise). Products
//! and solves of matrices with one block structure keep it.

use super::dense::{axpy, poison};

/// Column extents of the upper quasi-triangular `t` (n x n): a 2x2 block starts at `j` when the
/// subdiagonal entry `t[j + 1, j]` is nonzero.
pub(crate) fn extents(t: &[f64], n: usize, ext: &mut [usize]) {
    for (j, e) in ext.iter_mut().enumerate().take(n) {
        *e = if j + 1 < n && t[j * n + j + 1] != 0.0 {
            j + 2
        } else {
            j + 1
        };
    }
}

/// `out[0..len] = sum_k coef[k] a[:, k]` over a run of columns `k0..k1` of `a` whose extents are
/// at most `len`, four columns at a time (one pass over `out` per four columns).
#[inline(always)]
#[cfg(test)]
fn combine_columns(
    out: &mut [f64],
    a: &[f64],
    n: usize,
    ext: &[usize],
    coef: impl Fn(usize) -> f64,
    k0: usize,
    k1: usize,
) {
    let mut k = k0;
    while k + 4 <= k1 {
        // Columns k..k+4: rows below ext[k] of the later columns are handled by the shared
        // prefix of length ext[k] plus a tail for each column.
        let (c0, c1, c2, c3) = (coef(k), coef(k + 1), coef(k + 2), coef(k + 3));
        let e0 = ext[k];
        let a0 = &a[k * n..k * n + e0];
        let a1 = &a[(k + 1) * n..(k + 1) * n + e0];
        let a2 = &a[(k + 2) * n..(k + 2) * n + e0];
        let a3 = &a[(k + 3) * n..(k + 3) * n + e0];
        for ((((o, x0), x1), x2), x3) in out[..e0].iter_mut().zip(a0).zip(a1).zip(a2).zip(a3) {
            *o += c0 * x0 + c1 * x1 + c2 * x2 + c3 * x3;
        }
        for (kk, c) in [(k + 1, c1), (k + 2, c2), (k + 3, c3)] {
            let e = ext[kk];
            if e > e0 {
                axpy(&mut out[e0..e], c, &a[kk * n + e0..kk * n + e]);
            }
        }
        k += 4;
    }
    while k < k1 {
        let e = ext[k];
        axpy(&mut out[..e], coef(k), &a[k * n..k * n + e]);
        k += 1;
    }
}

/// `c = a b` for upper quasi-triangular `a`, `b` of one block structure `ext` (stored with
/// exact zeros below it); `c` gets the same structure (exact zeros below it). Register-blocked:
/// an 8 x 2 block of `c` is accumulated over the inner indices where both factors can be
/// nonzero (`p >= i0 - 1` for rows `i0..i0 + 8` of `a`, `p < ext[j]` for column `j` of `b`).
pub(crate) fn mul(a: &[f64], b: &[f64], c: &mut [f64], n: usize, ext: &[usize]) {
    if a.len() < n * n || b.len() < n * n || c.len() < n * n || ext.len() < n {
        poison(c);
        return;
    }
    let mut j = 0;
    while j < n {
        let two = j + 1 < n;
        let e = if two { ext[j].max(ext[j + 1]) } else { ext[j] }.min(n);
        let (cl, cr) = c.split_at_mut(j * n + n);
        let c0 = &mut cl[j * n..];
        let c1: &mut [f64] = if two { &mut cr[..n] } else { &mut [] };
        // Rows 0..e are all written below, the rows past each column's extent zeroed after.
        let mut i0 = 0;
        while i0 < e {
            let p0 = i0.saturating_sub(1);
            let b0 = &b[j * n + p0..j * n + e];
            let b1 = if two {
                &b[(j + 1) * n + p0..(j + 1) * n + e]
            } else {
                b0
            };
            let cols = a[p0 * n..e * n].chunks_exact(n);
            if i0 + 8 <= n {
                let mut s0 = [0.0f64; 8];
                let mut s1 = [0.0f64; 8];
                for (acol, (&x0, &x1)) in cols.zip(b0.iter().zip(b1)) {
                    let blk = &acol[i0..i0 + 8];
                    for r in 0..8 {
                        s0[r] += blk[r] * x0;
                        s1[r] += blk[r] * x1;
                    }
                }
                c0[i0..i0 + 8].copy_from_slice(&s0);
                if two {
                    c1[i0..i0 + 8].copy_from_slice(&s1);
                }
            } else {
                for i in i0..e {
                    let mut s0 = 0.0;
                    let mut s1 = 0.0;
                    for (acol, (&x0, &x1)) in
                        a[p0 * n..e * n].chunks_exact(n).zip(b0.iter().zip(b1))
                    {
                        s0 += acol[i] * x0;
                        s1 += acol[i] * x1;
                    }
                    c0[i] = s0;
                    if two {
                        c1[i] = s1;
                    }
                }
            }
            i0 += 8;
        }
        // Exact zeros below each column's extent.
        c0[ext[j].min(n)..].fill(0.0);
        if two {
            c1[ext[j + 1].min(n)..].fill(0.0);
        }
        j += 2;
    }
}

/// The column-by-column product (reference for [`mul`]).
#[cfg(test)]
pub(crate) fn mul_columns(a: &[f64], b: &[f64], c: &mut [f64], n: usize, ext: &[usize]) {
    for j in 0..n {
        let e = ext[j];
        let cj = &mut c[j * n..j * n + n];
        for v in cj.iter_mut() {
            *v = 0.0;
        }
        let bj = &b[j * n..j * n + e];
        combine_columns(cj, a, n, ext, |k| bj[k], 0, e);
    }
}

/// `c = a d` for upper quasi-triangular `a` (stored with exact zeros below its structure) and
/// a full `d`: 8 x 2 register blocks of `c`, each accumulated over the inner indices where its
/// rows of `a` can be nonzero (`p >= i0 - 1` for rows `i0..i0 + 8`).
pub(crate) fn mul_full(a: &[f64], d: &[f64], c: &mut [f64], n: usize, _ext: &[usize]) {
    if a.len() < n * n || d.len() < n * n || c.len() < n * n {
        poison(c);
        return;
    }
    let mut j = 0;
    while j < n {
        let two = j + 1 < n;
        let d0 = &d[j * n..j * n + n];
        let d1 = if two {
            &d[(j + 1) * n..(j + 1) * n + n]
        } else {
            d0
        };
        let (cl, cr) = c.split_at_mut(j * n + n);
        let c1: &mut [f64] = if two { &mut cr[..n] } else { &mut [] };
        let mut i0 = 0;
        while i0 < n {
            let p0 = i0.saturating_sub(1);
            let cols = a[p0 * n..n * n].chunks_exact(n);
            let b = d0[p0..].iter().zip(&d1[p0..]).map(|(&x0, &x1)| (x0, x1));
            accumulate_rows(cols.zip(b), i0, n, &mut cl[j * n..], c1);
            i0 += 8;
        }
        j += 2;
    }
}

/// `c = x p'` for a full `x` and upper quasi-triangular `p` (stored with exact zeros below its
/// structure): column `j` of `c` is `sum_k p[j, k] x[:, k]` over `k >= j - 1`, by 8 x 2
/// register blocks of `c`. With `symmetric` (the caller knows `x p'` is symmetric, e.g.
/// `x = p d` for a symmetric `d`) only the blocks on and below the diagonal are computed and
/// the upper triangle is their mirror, so `c` is exactly symmetric.
pub(crate) fn full_mul_transpose(x: &[f64], p: &[f64], c: &mut [f64], n: usize, symmetric: bool) {
    if x.len() < n * n || p.len() < n * n || c.len() < n * n {
        poison(c);
        return;
    }
    let mut j = 0;
    while j < n {
        let two = j + 1 < n;
        let j1 = if two { j + 1 } else { j };
        let k0 = j.saturating_sub(1);
        let (cl, cr) = c.split_at_mut(j * n + n);
        let c1: &mut [f64] = if two { &mut cr[..n] } else { &mut [] };
        let mut i0 = if symmetric { (j / 8) * 8 } else { 0 };
        while i0 < n {
            let cols = x[k0 * n..n * n].chunks_exact(n);
            let b = p[k0 * n..n * n].chunks_exact(n).map(|pc| (pc[j], pc[j1]));
            accumulate_rows(cols.zip(b), i0, n, &mut cl[j * n..], c1);
            i0 += 8;
        }
        j += 2;
    }
    if symmetric {
        for j in 1..n {
            let (left, right) = c.split_at_mut(j * n);
            for (i, v) in right[..j].iter_mut().enumerate() {
                *v = left[i * n + j];
            }
        }
    }
}

/// `c0[i0..i0 + 8] = sum a_col[i0..i0 + 8] b0`, `c1[..] = sum a_col[..] b1` over the pairs
/// `(a_col, (b0, b1))` (fewer rows at the bottom; `c1` empty for a single column).
#[inline(always)]
fn accumulate_rows<'a>(
    terms: impl Iterator<Item = (&'a [f64], (f64, f64))> + Clone,
    i0: usize,
    n: usize,
    c0: &mut [f64],
    c1: &mut [f64],
) {
    if i0 + 8 <= n {
        let mut s0 = [0.0f64; 8];
        let mut s1 = [0.0f64; 8];
        for (acol, (x0, x1)) in terms {
            let blk = &acol[i0..i0 + 8];
            for r in 0..8 {
                s0[r] += blk[r] * x0;
                s1[r] += blk[r] * x1;
            }
        }
        c0[i0..i0 + 8].copy_from_slice(&s0);
        if !c1.is_empty() {
            c1[i0..i0 + 8].copy_from_slice(&s1);
        }
    } else {
        for i in i0..n {
            let (mut s0, mut s1) = (0.0, 0.0);
            for (acol, (x0, x1)) in terms.clone() {
                s0 += acol[i] * x0;
                s1 += acol[i] * x1;
            }
            c0[i] = s0;
            if !c1.is_empty() {
                c1[i] = s1;
            }
        }
    }
}

/// Solve the 2x2 system `[[a, b], [c, d]] x = r` by Gaussian elimination with partial
/// pivoting; `None` for a (numerically) singular block.
#[inline]
fn solve2(a: f64, b: f64, c: f64, d: f64, r0: f64, r1: f64) -> Option<(f64, f64)> {
    let (a, b, c, d, r0, r1) = if c.abs() > a.abs() {
        (c, d, a, b, r1, r0)
    } else {
        (a, b, c, d, r0, r1)
    };
    if a == 0.0 {
        return None;
    }
    let l = c / a;
    let dd = d - l * b;
    if dd == 0.0 || !dd.is_finite() {
        return None;
    }
    let x1 = (r1 - l * r0) / dd;
    let x0 = (r0 - b * x1) / a;
    Some((x0, x1))
}

/// Back substitution `a x = x` in place on `x[0..e]` for upper quasi-triangular `a`; `inv`
/// holds `1 / a[k, k]` for the 1x1 blocks (empty: divide).
#[inline]
fn back_substitute(
    a: &[f64],
    n: usize,
    ext: &[usize],
    x: &mut [f64],
    e: usize,
    inv: &[f64],
) -> Result<(), usize> {
    let mut i = e;
    while i > 0 {
        // The diagonal block ending at row i - 1.
        let two = i >= 2 && ext[i - 2] == i;
        if two {
            let k = i - 2;
            let (p, q) = match solve2(
                a[k * n + k],
                a[(k + 1) * n + k],
                a[k * n + k + 1],
                a[(k + 1) * n + k + 1],
                x[k],
                x[k + 1],
            ) {
                Some(v) => v,
                None => return Err(k),
            };
            x[k] = p;
            x[k + 1] = q;
            let (head, _) = x.split_at_mut(k);
            axpy(head, -p, &a[k * n..k * n + k]);
            axpy(head, -q, &a[(k + 1) * n..(k + 1) * n + k]);
            i -= 2;
        } else {
            let k = i - 1;
            let d = a[k * n + k];
            if d == 0.0 {
                return Err(k);
            }
            let v = if inv.len() == n {
                x[k] * inv[k]
            } else {
                x[k] / d
            };
            x[k] = v;
            let (head, _) = x.split_at_mut(k);
            axpy(head, -v, &a[k * n..k * n + k]);
            i -= 1;
        }
    }
    Ok(())
}

/// Solve `a X = B` in place (`b` overwritten by `X`) for upper quasi-triangular `a` and `b` of
/// one block structure `ext` (`X` has it too). `Err(index)` of a singular diagonal block.
pub(crate) fn solve(a: &[f64], b: &mut [f64], n: usize, ext: &[usize]) -> Result<(), usize> {
    // Reciprocal pivots: one division per row instead of one per row and column.
    let mut buf = [0.0f64; RECIPROCALS];
    let inv: &[f64] = if n <= RECIPROCALS {
        for (k, v) in buf.iter_mut().enumerate().take(n) {
            let d = a[k * n + k];
            *v = if d == 0.0 { 0.0 } else { 1.0 / d };
        }
        &buf[..n]
    } else {
        &[]
    };
    for j in 0..n {
        let e = ext[j];
        back_substitute(a, n, ext, &mut b[j * n..j * n + n], e, inv)?;
        let nonfinite = b[j * n..j * n + e].iter().any(|v| !v.is_finite());
        if nonfinite {
            return Err(j);
        }
    }
    Ok(())
}

/// `a x = x` for one full vector (used by the condition estimate).
pub(crate) fn solve_vec(a: &[f64], x: &mut [f64], n: usize, ext: &[usize]) -> Result<(), usize> {
    back_substitute(a, n, ext, x, n, &[])
}

/// Orders up to which [`solve`] keeps reciprocal pivots on the stack.
const RECIPROCALS: usize = 64;

/// `a' x = x` for one full vector (forward substitution on the transpose).
pub(crate) fn solve_transpose_vec(
    a: &[f64],
    x: &mut [f64],
    n: usize,
    ext: &[usize],
) -> Result<(), usize> {
    let mut k = 0;
    while k < n {
        let two = ext[k] == k + 2;
        // Row k of a' is column k of a: x[k] -= a[0..k, k] . x[0..k].
        let dot = |c: usize, x: &[f64]| -> f64 { super::dense::dot(&a[c * n..c * n + k], &x[..k]) };
        if two {
            let r0 = x[k] - dot(k, x);
            let r1 = x[k + 1] - dot(k + 1, x);
            // Block of a' is the transpose of the block of a.
            let (p, q) = match solve2(
                a[k * n + k],
                a[k * n + k + 1],
                a[(k + 1) * n + k],
                a[(k + 1) * n + k + 1],
                r0,
                r1,
            ) {
                Some(v) => v,
                None => return Err(k),
            };
            x[k] = p;
            x[k + 1] = q;
            k += 2;
        } else {
            let d = a[k * n + k];
            if d == 0.0 {
                return Err(k);
            }
            x[k] = (x[k] - dot(k, x)) / d;
            k += 1;
        }
    }
    Ok(())
}

#[cfg(test)]
mod blocked_tests {
    use super::*;

    #[test]
    fn blocked_product_equals_column_product() {
        let mut rnd = crate::linalg::test_util::test_uniform(0x5851_f42d_4c95_7f2du64);
        for &n in &[1usize, 2, 3, 7, 8, 9, 16, 20, 23, 40] {
            for pattern in 0..3 {
                // Block structure: 2x2 blocks at every other position, none, or sparse.
                let mut starts = [false; 40];
                let mut j = 0;
                while j + 1 < n {
                    let two = match pattern {
                        0 => true,
                        1 => false,
                        _ => j % 5 == 1,
                    };
                    if two {
                        starts[j] = true;
                        j += 2;
                    } else {
                        j += 1;
                    }
                }
                let mk = |rnd: &mut dyn FnMut() -> f64| {
                    let mut t = [0.0; 1600];
                    for j in 0..n {
                        for i in 0..n {
                            let below = i > j + 1 || (i == j + 1 && !starts[j]);
                            if !below {
                                t[j * n + i] = rnd();
                            }
                        }
                    }
                    t
                };
                let a = mk(&mut rnd);
                let b = mk(&mut rnd);
                let mut ext = [0usize; 40];
                extents(&a, n, &mut ext);
                let mut c1 = [9.0; 1600];
                let mut c2 = [9.0; 1600];
                mul(&a, &b, &mut c1, n, &ext);
                mul_columns(&a, &b, &mut c2, n, &ext);
                for k in 0..n * n {
                    assert!(
                        (c1[k] - c2[k]).abs() <= 1e-14 * (1.0 + c2[k].abs()),
                        "{n} {pattern} {k}"
                    );
                    if c2[k] == 0.0 {
                        assert_eq!(c1[k], 0.0);
                    }
                }
                assert!(c1[n * n..].iter().all(|&v| v == 9.0));
                // With a full matrix on either side, against the dense triple loop.
                let full: [f64; 1600] = core::array::from_fn(|_| rnd());
                let mut c3 = [9.0; 1600];
                mul_full(&a, &full, &mut c3, n, &ext);
                let mut c4 = [9.0; 1600];
                full_mul_transpose(&full, &a, &mut c4, n, false);
                // x p' symmetric: x = p d with d symmetric.
                let mut d = full;
                for j in 0..n {
                    for i in 0..j {
                        d[j * n + i] = d[i * n + j];
                    }
                }
                let mut x = [0.0; 1600];
                mul_full(&a, &d, &mut x, n, &ext);
                let mut c5 = [9.0; 1600];
                full_mul_transpose(&x, &a, &mut c5, n, true);
                for j in 0..n {
                    for i in 0..n {
                        let (mut e3, mut e4) = (0.0, 0.0);
                        for k in 0..n {
                            e3 += a[k * n + i] * full[j * n + k];
                            e4 += full[k * n + i] * a[k * n + j];
                        }
                        let (g3, g4) = (c3[j * n + i], c4[j * n + i]);
                        assert!((g3 - e3).abs() <= 1e-14 * (1.0 + e3.abs()), "{n} {i} {j}");
                        assert!((g4 - e4).abs() <= 1e-14 * (1.0 + e4.abs()), "{n} {i} {j}");
                        let mut e5 = 0.0;
                        for k in 0..n {
                            e5 += x[k * n + i] * a[k * n + j];
                        }
                        assert!((c5[j * n + i] - e5).abs() <= 1e-13 * (1.0 + e5.abs()));
                        assert_eq!(c5[j * n + i], c5[i * n + j]);
                    }
                }
                assert!(c3[n * n..].iter().all(|&v| v == 9.0));
                assert!(c4[n * n..].iter().all(|&v| v == 9.0));
                assert!(c5[n * n..].iter().all(|&v| v == 9.0));
            }
        }
    }
}
