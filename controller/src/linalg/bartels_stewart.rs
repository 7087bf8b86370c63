//! The raw-slice kernels of the Bartels-Stewart method on a real Schur form (Bartels & Stewart,
//! CACM 15, 1972; Golub & Van Loan, 4th ed., 7.6.3): the quasi-triangular Lyapunov solve
//! `T' Y + Y T = W` and the split Sylvester solve of the exponential's Parlett recurrence, with
//! their 1x1 / 2x2 block solvers. The typed front end is `lyapunov.rs`.

use super::dense;

/// Size (1 or 2) of the diagonal block of quasi-triangular `t` starting at `k`.
#[inline]
pub(crate) fn block_size(t: &[f64], n: usize, k: usize) -> usize {
    if k + 1 < n && t[k * n + k + 1] != 0.0 {
        2
    } else {
        1
    }
}

/// Solve `T' Y + Y T = W` in place (`W` symmetric, full storage; overwritten by `Y`) for upper
/// quasi-triangular `T` (`tt = T'`). Column blocks left to right; within a column block, row
/// blocks top to bottom; the mirror image `Y_lk = Y_kl'` is written as soon as `Y_kl` is known.
pub(crate) fn tri_lyap(
    t: &[f64],
    tt: &[f64],
    w: &mut [f64],
    n: usize,
    smin: f64,
) -> Result<(), ()> {
    if t.len() < n * n || tt.len() < n * n || w.len() < n * n {
        return Err(());
    }
    let mut lc = 0;
    while lc < n {
        let lb = block_size(t, n, lc);
        let (left, right) = w.split_at_mut(lc * n);
        // Rows above the diagonal block: subtract Y[0..lc, j] T[j, c] for j < lc (a
        // matrix-vector product, four columns of Y per pass over the right-hand side).
        for cc in 0..lb {
            let c = lc + cc;
            let rc = &mut right[cc * n..cc * n + lc];
            let tcol = &t[c * n..c * n + lc];
            let left: &[f64] = left;
            dense::add_columns(rc, |j| -tcol[j], |j| &left[j * n..j * n + lc], 0, lc);
        }
        let tl = block(t, n, lc, lb);
        // Row blocks strictly above the diagonal block.
        let mut kc = 0;
        while kc < lc {
            let kb = block_size(t, n, kc);
            let tk = block(t, n, kc, kb);
            let mut r = [[0.0; 2]; 2];
            for (cc, rcol) in r.iter_mut().enumerate().take(lb) {
                for (a, v) in rcol.iter_mut().enumerate().take(kb) {
                    *v = right[cc * n + kc + a];
                }
            }
            let x = small_sylvester(&tk, kb, &tl, lb, &r, smin)?;
            for (cc, xcol) in x.iter().enumerate().take(lb) {
                for (a, &v) in xcol.iter().enumerate().take(kb) {
                    right[cc * n + kc + a] = v;
                    left[(kc + a) * n + lc + cc] = v;
                }
                // Forward update of the rows below this block in column lc + cc.
                let rc = &mut right[cc * n..cc * n + n];
                for (a, &v) in xcol.iter().enumerate().take(kb) {
                    if v != 0.0 {
                        let p = kc + a;
                        let trow = &tt[p * n + kc + kb..p * n + lc + lb];
                        for (ri, ti) in rc[kc + kb..lc + lb].iter_mut().zip(trow) {
                            *ri -= ti * v;
                        }
                    }
                }
            }
            kc += kb;
        }
        // Diagonal block: subtract Y[lc + b, j] T[j, c] for j < lc; by symmetry Y[lc + b, j]
        // is Y[j, lc + b], the solved rows 0..lc of column lc + b (contiguous).
        let mut r = [[0.0; 2]; 2];
        for (cc, rcol) in r.iter_mut().enumerate().take(lb) {
            let c = lc + cc;
            for (b, v) in rcol.iter_mut().enumerate().take(lb) {
                *v = right[cc * n + lc + b]
                    - super::dense::dot(&right[b * n..b * n + lc], &t[c * n..c * n + lc]);
            }
        }
        let mut x = small_sylvester(&tl, lb, &tl, lb, &r, smin)?;
        if lb == 2 {
            let s = 0.5 * (x[0][1] + x[1][0]);
            x[0][1] = s;
            x[1][0] = s;
        }
        for (cc, xcol) in x.iter().enumerate().take(lb) {
            for (b, &v) in xcol.iter().enumerate().take(lb) {
                right[cc * n + lc + b] = v;
            }
        }
        lc += lb;
    }
    Ok(())
}

/// Solve the Sylvester equation `A X - X B = C` in place for the diagonal blocks `A = T[..m, ..m]`
/// and `B = T[m.., m..]` of the upper quasi-triangular `t` (`n x n`, column-major), `X` the
/// `m x (n - m)` block `T[..m, m..]`'s place in `x` (leading dimension `n`; `C` on entry).
/// Bartels-Stewart back-substitution: column blocks of `B` left to right, row blocks of `A`
/// bottom up, each a 1x1..2x2 Sylvester solve. Errors when a block equation is singular to
/// working precision (`A` and `B` share an eigenvalue); the split that calls it keeps the
/// spectra apart.
pub(crate) fn tri_sylvester_split(t: &[f64], n: usize, m: usize, x: &mut [f64]) -> Result<(), ()> {
    if m == 0 || m >= n || t.len() < n * n || x.len() < n * n {
        return Err(());
    }
    let tmax = t.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let smin = (8.0 * f64::EPSILON * tmax).max(f64::MIN_POSITIVE);
    let mut jc = m;
    while jc < n {
        let jb = block_size(t, n, jc);
        // Known terms: C[:, c] + sum_{m <= k < jc} X[:, k] B[k, c].
        for c in jc..jc + jb {
            let (head, tail) = x.split_at_mut(c * n);
            let head: &[f64] = head;
            dense::add_columns(
                &mut tail[..m],
                |k| t[c * n + k],
                |k| &head[k * n..k * n + m],
                m,
                jc,
            );
        }
        // -B_jj as [col][row] (the small solver's `Tl`).
        let mut tl = [[0.0; 2]; 2];
        for (cc, col) in tl.iter_mut().enumerate().take(jb) {
            for (r, v) in col.iter_mut().enumerate().take(jb) {
                *v = -t[(jc + cc) * n + jc + r];
            }
        }
        // Row blocks of A from the bottom.
        let mut ic_end = m;
        while ic_end > 0 {
            // The block ending at ic_end - 1 starts at ic_end - 2 when T[ic_end-1, ic_end-2] != 0.
            let ib = if ic_end >= 2 && t[(ic_end - 2) * n + ic_end - 1] != 0.0 {
                2
            } else {
                1
            };
            let ic = ic_end - ib;
            // rhs = X[ic.., c] - sum_{r >= ic_end} A[ic.., r] X[r, c].
            let mut rr = [[0.0; 2]; 2];
            for (cc, rcol) in rr.iter_mut().enumerate().take(jb) {
                let xc = &x[(jc + cc) * n..(jc + cc) * n + m];
                for (a, v) in rcol.iter_mut().enumerate().take(ib) {
                    let row = ic + a;
                    let mut sum = xc[row];
                    for (r, xr) in xc.iter().enumerate().take(m).skip(ic_end) {
                        sum -= t[r * n + row] * xr;
                    }
                    *v = sum;
                }
            }
            // A_ii as the small solver's Tk' : tk[c][r] = Tk[r, c] = A[ic + c, ic + r].
            let mut tk = [[0.0; 2]; 2];
            for (c, col) in tk.iter_mut().enumerate().take(ib) {
                for (r, v) in col.iter_mut().enumerate().take(ib) {
                    *v = t[(ic + r) * n + ic + c];
                }
            }
            let y = small_sylvester(&tk, ib, &tl, jb, &rr, smin)?;
            for (cc, ycol) in y.iter().enumerate().take(jb) {
                for (a, &v) in ycol.iter().enumerate().take(ib) {
                    x[(jc + cc) * n + ic + a] = v;
                }
            }
            ic_end = ic;
        }
        jc += jb;
    }
    Ok(())
}

/// The `b x b` diagonal block of `t` at `k` as `[col][row]`.
#[inline]
fn block(t: &[f64], n: usize, k: usize, b: usize) -> [[f64; 2]; 2] {
    let mut m = [[0.0; 2]; 2];
    for (c, col) in m.iter_mut().enumerate().take(b) {
        for (r, v) in col.iter_mut().enumerate().take(b) {
            *v = t[(k + c) * n + k + r];
        }
    }
    m
}

/// Solve `Tk' X + X Tl = R` for `X` (`kb x lb`, both at most 2; matrices as `[col][row]`):
/// closed form for 1x1 and, when it is well conditioned, for 2x2 by 2x2 ([`sylvester_2x2`]);
/// otherwise Gaussian elimination with partial pivoting on the (at most 4x4) Kronecker system,
/// unrolled on fixed arrays. Errors when a pivot is below `smin` (the operator is singular to
/// working precision).
#[inline]
fn small_sylvester(
    tk: &[[f64; 2]; 2],
    kb: usize,
    tl: &[[f64; 2]; 2],
    lb: usize,
    r: &[[f64; 2]; 2],
    smin: f64,
) -> Result<[[f64; 2]; 2], ()> {
    let mut x = [[0.0; 2]; 2];
    if kb == 1 && lb == 1 {
        let d = tk[0][0] + tl[0][0];
        if !(d.abs() >= smin) {
            return Err(());
        }
        x[0][0] = r[0][0] / d;
        return Ok(x);
    }
    if kb == 2 && lb == 2 {
        if let Some(x) = sylvester_2x2(tk, tl, r) {
            return Ok(x);
        }
    }
    sylvester_kronecker(tk, kb, tl, lb, r, smin)
}

/// `Tk' X + X Tl = R` by Gaussian elimination with partial pivoting on the Kronecker system.
#[inline]
pub(crate) fn sylvester_kronecker(
    tk: &[[f64; 2]; 2],
    kb: usize,
    tl: &[[f64; 2]; 2],
    lb: usize,
    r: &[[f64; 2]; 2],
    smin: f64,
) -> Result<[[f64; 2]; 2], ()> {
    let mut x = [[0.0; 2]; 2];
    let m = kb * lb;
    // a[row][col], unknown u = ai + kb * b is X[ai, b].
    let mut a = [[0.0f64; 4]; 4];
    let mut rhs = [0.0f64; 4];
    for b in 0..lb {
        for ai in 0..kb {
            let u = ai + kb * b;
            rhs[u] = r[b][ai];
            // sum_p Tk[p, ai] X[p, b]
            for p in 0..kb {
                a[u][p + kb * b] += tk[ai][p];
            }
            // sum_q X[ai, q] Tl[q, b]
            for q in 0..lb {
                a[u][ai + kb * q] += tl[b][q];
            }
        }
    }
    for k in 0..m {
        let mut p = k;
        let mut pv = a[k][k].abs();
        for (i, row) in a.iter().enumerate().take(m).skip(k + 1) {
            if row[k].abs() > pv {
                pv = row[k].abs();
                p = i;
            }
        }
        if !(pv >= smin) {
            return Err(());
        }
        if p != k {
            a.swap(k, p);
            rhs.swap(k, p);
        }
        let inv = 1.0 / a[k][k];
        let rowk = a[k];
        for i in (k + 1)..m {
            let f = a[i][k] * inv;
            if f != 0.0 {
                for j in (k + 1)..m {
                    a[i][j] -= f * rowk[j];
                }
                rhs[i] -= f * rhs[k];
            }
        }
    }
    let mut z = [0.0f64; 4];
    for k in (0..m).rev() {
        let mut s = rhs[k];
        for j in (k + 1)..m {
            s -= a[k][j] * z[j];
        }
        z[k] = s / a[k][k];
    }
    for (u, &v) in z.iter().enumerate().take(m) {
        x[u / kb][u % kb] = v;
    }
    Ok(x)
}

/// `A X + X B = C` for 2x2 `A = Tk'`, `B = Tl` (`[col][row]` arrays) by eliminating one column
/// of `X`: with `P = (A + b11 I)(A + b22 I) - b12 b21 I = A^2 + tr(B) A + det(B) I`,
/// `P x1 = (A + b22 I) c1 - b21 c2` and `P x2 = (A + b11 I) c2 - b12 c1` (the two factors of
/// `P` commute), one 2x2 inverse for both columns; `det P` is the product of the four
/// eigenvalue sums `lambda_i(A) + mu_j(B)`, the Kronecker system's determinant. `None` when
/// rounding in forming `P` could be amplified more than 64 times (cancellation, or a nearly
/// singular operator): the caller then eliminates the 4x4 system with pivoting instead.
#[inline]
pub(crate) fn sylvester_2x2(
    tk: &[[f64; 2]; 2],
    tl: &[[f64; 2]; 2],
    r: &[[f64; 2]; 2],
) -> Option<[[f64; 2]; 2]> {
    // A = Tk' as rows: a[i][j] = A[i, j] = Tk[j, i] = tk[i][j] (tk is [col][row]).
    let (a11, a12, a21, a22) = (tk[0][0], tk[0][1], tk[1][0], tk[1][1]);
    let (b11, b12, b21, b22) = (tl[0][0], tl[1][0], tl[0][1], tl[1][1]);
    let (tr, det) = (b11 + b22, b11 * b22 - b12 * b21);
    // P = A^2 + tr A + det I.
    let p11 = a11 * a11 + a12 * a21 + tr * a11 + det;
    let p12 = a11 * a12 + a12 * a22 + tr * a12;
    let p21 = a21 * a11 + a22 * a21 + tr * a21;
    let p22 = a21 * a12 + a22 * a22 + tr * a22 + det;
    // Rounding in P is about eps times the sum of the magnitudes of its terms (`sigma`), so the
    // solution's relative error is about eps sigma |P| / |det P|: take the closed form while
    // that amplification is at most 64.
    let (at, dt) = (tr.abs(), b11.abs() * b22.abs() + b12.abs() * b21.abs());
    let sigma = (a11 * a11 + (a12 * a21).abs() + at * a11.abs() + dt)
        .max((a11 * a12).abs() + (a12 * a22).abs() + at * a12.abs())
        .max((a21 * a11).abs() + (a22 * a21).abs() + at * a21.abs())
        .max((a21 * a12).abs() + a22 * a22 + at * a22.abs() + dt);
    let pmax = p11.abs().max(p12.abs()).max(p21.abs()).max(p22.abs());
    let dp = p11 * p22 - p12 * p21;
    if !(dp.abs() * 64.0 > sigma * pmax) || !dp.is_finite() {
        return None;
    }
    // Columns of C: c1 = r[0], c2 = r[1].
    let (c1, c2) = (r[0], r[1]);
    let y1 = [
        (a11 + b22) * c1[0] + a12 * c1[1] - b21 * c2[0],
        a21 * c1[0] + (a22 + b22) * c1[1] - b21 * c2[1],
    ];
    let y2 = [
        (a11 + b11) * c2[0] + a12 * c2[1] - b12 * c1[0],
        a21 * c2[0] + (a22 + b11) * c2[1] - b12 * c1[1],
    ];
    let inv = 1.0 / dp;
    let solve = |y: [f64; 2]| {
        [
            (p22 * y[0] - p12 * y[1]) * inv,
            (p11 * y[1] - p21 * y[0]) * inv,
        ]
    };
    Some([solve(y1), solve(y2)])
}
