//! Real Schur form `A = U T U'` by Householder reduction to Hessenberg form and the implicit
//! Francis double-shift QR iteration (Golub & Van Loan, Matrix Computations, 4th ed., Alg. 7.4.2
//! and 7.5.2; exceptional shifts and deflation test as in LAPACK `dlahqr`).
//!
//! Works in place on column-major slices, so it needs no dimension arithmetic (`DimSub`) and no
//! stack copies; `T` is upper quasi-triangular with 1x1 and 2x2 diagonal blocks and exact zeros
//! below the subdiagonal.

/// Reduce `t` (n x n, column-major) to real Schur form in place, accumulating the orthogonal
/// transformation into `u` (set to the identity first); `work` is `n x n` scratch. Returns the number of QR sweeps, or
/// `Err(sweeps)` when `max_sweeps` is exceeded or a non-finite value appears.
pub(crate) fn real_schur_slice(
    t: &mut [f64],
    u: &mut [f64],
    n: usize,
    max_sweeps: usize,
    work: &mut [f64],
) -> Result<usize, usize> {
    if t.len() < n * n || u.len() < n * n || work.len() < n * n {
        return Err(0);
    }
    for (k, v) in u.iter_mut().enumerate().take(n * n) {
        *v = if k % (n + 1) == 0 { 1.0 } else { 0.0 };
    }
    if n <= 1 {
        return Ok(0);
    }
    hessenberg(t, u, n, work);
    let eps = f64::EPSILON;
    let small = f64::MIN_POSITIVE * (n as f64 / eps);
    let mut sweeps = 0usize;
    let mut its = 0usize;
    let mut hi = n - 1;
    loop {
        // Deflation: find the start `l` of the unreduced block ending at `hi`.
        let mut l = hi;
        while l > 0 {
            let sub = t[(l - 1) * n + l].abs();
            let diag = t[(l - 1) * n + l - 1].abs() + t[l * n + l].abs();
            if sub <= small || sub <= eps * diag {
                t[(l - 1) * n + l] = 0.0;
                break;
            }
            l -= 1;
        }
        if l == hi {
            // 1x1 block converged.
            if hi == 0 {
                break;
            }
            hi -= 1;
            its = 0;
            continue;
        }
        if l + 1 == hi {
            // 2x2 block converged.
            if hi < 2 {
                break;
            }
            hi -= 2;
            its = 0;
            continue;
        }
        if sweeps >= max_sweeps {
            return Err(sweeps);
        }
        sweeps += 1;
        its += 1;
        // Shifts: trace s and determinant p of the trailing 2x2 (exceptional every 10 sweeps).
        let (s, p) = if its % 10 == 0 {
            let e = t[(hi - 1) * n + hi].abs() + t[(hi - 2) * n + hi - 1].abs();
            let h11 = 0.75 * e + t[hi * n + hi];
            (2.0 * h11, h11 * h11 + 0.4375 * e * e)
        } else {
            let (h11, h12) = (t[(hi - 1) * n + hi - 1], t[hi * n + hi - 1]);
            let (h21, h22) = (t[(hi - 1) * n + hi], t[hi * n + hi]);
            (h11 + h22, h11 * h22 - h12 * h21)
        };
        // First column of (H - s1 I)(H - s2 I).
        let (h00, h01) = (t[l * n + l], t[(l + 1) * n + l]);
        let (h10, h11) = (t[l * n + l + 1], t[(l + 1) * n + l + 1]);
        let h21 = t[(l + 1) * n + l + 2];
        let mut x = h00 * h00 + h01 * h10 - s * h00 + p;
        let mut y = h10 * (h00 + h11 - s);
        let mut z = h10 * h21;
        for k in l..hi {
            let nr = if k + 2 <= hi { 3 } else { 2 };
            if k > l {
                x = t[(k - 1) * n + k];
                y = t[(k - 1) * n + k + 1];
                z = if nr == 3 { t[(k - 1) * n + k + 2] } else { 0.0 };
            }
            let scale = x.abs() + y.abs() + z.abs();
            if scale == 0.0 {
                continue;
            }
            let (vx, vy, vz) = (x / scale, y / scale, z / scale);
            let norm = libm::sqrt(vx * vx + vy * vy + vz * vz);
            let alpha = if vx > 0.0 { -norm } else { norm };
            // Reflector P = I - 2 v v' / (v'v), v = x - alpha e1 (scaled).
            let v = [vx - alpha, vy, vz];
            let vtv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            if vtv == 0.0 {
                continue;
            }
            let f = 2.0 / vtv;
            if k > l {
                t[(k - 1) * n + k] = alpha * scale;
                t[(k - 1) * n + k + 1] = 0.0;
                if nr == 3 {
                    t[(k - 1) * n + k + 2] = 0.0;
                }
            }
            // Left: rows k..k+nr, columns k..n (full Schur form).
            if nr == 3 {
                let (v0, v1, v2) = (v[0], v[1], v[2]);
                for col in t[k * n..n * n].chunks_exact_mut(n) {
                    if let [c0, c1, c2, ..] = &mut col[k..] {
                        let d = f * (*c0 * v0 + *c1 * v1 + *c2 * v2);
                        *c0 -= d * v0;
                        *c1 -= d * v1;
                        *c2 -= d * v2;
                    }
                }
            } else {
                let (v0, v1) = (v[0], v[1]);
                for col in t[k * n..n * n].chunks_exact_mut(n) {
                    if let [c0, c1, ..] = &mut col[k..] {
                        let d = f * (*c0 * v0 + *c1 * v1);
                        *c0 -= d * v0;
                        *c1 -= d * v1;
                    }
                }
            }
            // Right: columns k..k+nr, rows 0..min(k+nr+1, hi+1).
            let rmax = (k + nr + 1).min(hi + 1);
            right_apply(t, n, k, nr, rmax, &v, f);
            right_apply(u, n, k, nr, n, &v, f);
        }
        if !t[l * n + l].is_finite() || !t[hi * n + hi].is_finite() {
            return Err(sweeps);
        }
    }
    // Exact zeros below the subdiagonal.
    for j in 0..n {
        for i in (j + 2)..n {
            t[j * n + i] = 0.0;
        }
    }
    Ok(sweeps)
}

/// `M[0..rows, k..k+nr] <- M[0..rows, k..k+nr] (I - f v v')`.
#[inline]
fn right_apply(m: &mut [f64], n: usize, k: usize, nr: usize, rows: usize, v: &[f64; 3], f: f64) {
    let (a, rest) = m.split_at_mut((k + 1) * n);
    let c0 = &mut a[k * n..k * n + rows];
    let (b, rest) = rest.split_at_mut(n);
    let c1 = &mut b[..rows];
    if nr == 3 {
        let c2 = &mut rest[..rows];
        for ((x0, x1), x2) in c0.iter_mut().zip(c1.iter_mut()).zip(c2.iter_mut()) {
            let d = f * (*x0 * v[0] + *x1 * v[1] + *x2 * v[2]);
            *x0 -= d * v[0];
            *x1 -= d * v[1];
            *x2 -= d * v[2];
        }
    } else {
        for (x0, x1) in c0.iter_mut().zip(c1.iter_mut()) {
            let d = f * (*x0 * v[0] + *x1 * v[1]);
            *x0 -= d * v[0];
            *x1 -= d * v[1];
        }
    }
}

/// Householder reduction to upper Hessenberg form, `t <- P' t P`, `u <- P` (Golub & Van Loan
/// 4th ed., Alg. 7.4.2). The reflectors are kept in `work` (`n x n`: `v_k` below the diagonal of
/// column `k`, `2 / v_k'v_k` on it; its last column is scratch) and `P = P_0 ... P_{n-3}` is
/// accumulated backwards (`P_k` applied to `P_{k+1} ... P_{n-3}`, which is the identity outside
/// rows and columns `k + 2..`), two thirds of the work of accumulating forwards.
fn hessenberg(t: &mut [f64], u: &mut [f64], n: usize, work: &mut [f64]) {
    let (refl, scratch) = work.split_at_mut((n - 1) * n);
    let kmax = n.saturating_sub(2);
    for k in 0..kmax {
        refl[k * n + k] = 0.0;
        // Reflector for t[k+1.., k].
        let col = &t[k * n + k + 1..k * n + n];
        let norm = super::fro_slice(col);
        if norm == 0.0 {
            continue;
        }
        let x0 = col[0];
        let alpha = if x0 > 0.0 { -norm } else { norm };
        let v0 = x0 - alpha;
        let mut vtv = v0 * v0;
        for x in &col[1..] {
            vtv += x * x;
        }
        if vtv == 0.0 {
            continue;
        }
        let f = 2.0 / vtv;
        {
            let v = &mut refl[k * n + k + 1..k * n + n];
            v.copy_from_slice(&t[k * n + k + 1..k * n + n]);
            v[0] = v0;
        }
        refl[k * n + k] = f;
        let v = &refl[k * n + k + 1..k * n + n];
        // Left: rows k+1..n, columns k+1..n.
        for c in t[(k + 1) * n..n * n].chunks_exact_mut(n) {
            let c = &mut c[k + 1..n];
            let d = f * super::dense::dot(c, v);
            for (ci, vi) in c.iter_mut().zip(v) {
                *ci -= d * vi;
            }
        }
        // Right: columns k+1..n, all rows: d = M v (column axpys), M -= f d v'.
        let m = &mut t[(k + 1) * n..n * n];
        let d = &mut scratch[..n];
        d.fill(0.0);
        for (col, vr) in m.chunks_exact(n).zip(v) {
            for (di, ci) in d.iter_mut().zip(col) {
                *di += ci * vr;
            }
        }
        for (col, vr) in m.chunks_exact_mut(n).zip(v) {
            let fv = f * vr;
            for (ci, di) in col.iter_mut().zip(d.iter()) {
                *ci -= fv * di;
            }
        }
        t[k * n + k + 1] = alpha;
        for x in t[k * n + k + 2..k * n + n].iter_mut() {
            *x = 0.0;
        }
    }
    // u = P_0 (P_1 (... P_{n-3})), u the identity on entry.
    for k in (0..kmax).rev() {
        let f = refl[k * n + k];
        if f == 0.0 {
            continue;
        }
        let v = &refl[k * n + k + 1..k * n + n];
        for c in u[(k + 1) * n..n * n].chunks_exact_mut(n) {
            let c = &mut c[k + 1..n];
            let d = f * super::dense::dot(c, v);
            for (ci, vi) in c.iter_mut().zip(v) {
                *ci -= d * vi;
            }
        }
    }
}

/// Real parts of the eigenvalues of the quasi-triangular `t`: `(min, max)`.
pub(crate) fn real_part_range(t: &[f64], n: usize) -> (f64, f64) {
    let (mut mn, mut mx) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut k = 0;
    while k < n {
        let (lo, hi, b) = block_real_parts(t, n, k);
        mn = mn.min(lo);
        mx = mx.max(hi);
        k += b;
    }
    (mn, mx)
}

/// The diagonal block of the quasi-triangular `t` (`n x n`) starting at `k`: the smallest and
/// largest real part of its eigenvalues, and its size (1 or 2).
pub(crate) fn block_real_parts(t: &[f64], n: usize, k: usize) -> (f64, f64, usize) {
    if k + 1 < n && t[k * n + k + 1] != 0.0 {
        let (a, b) = (t[k * n + k], t[(k + 1) * n + k]);
        let (c, d) = (t[k * n + k + 1], t[(k + 1) * n + k + 1]);
        let half = 0.5 * (a + d);
        let disc = 0.25 * (a - d) * (a - d) + b * c;
        if disc >= 0.0 {
            let r = libm::sqrt(disc);
            (half - r, half + r, 2)
        } else {
            (half, half, 2)
        }
    } else {
        (t[k * n + k], t[k * n + k], 1)
    }
}
