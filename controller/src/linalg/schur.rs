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
///
/// The QR sweeps work on a row-major copy of the Hessenberg matrix (in `work`): the reflectors'
/// left products, which run over every column to the right of the bulge, then touch
/// contiguous rows and vectorise; the right products touch only the rows down to the bulge.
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
    u[..n * n].fill(0.0);
    for i in 0..n {
        u[i * n + i] = 1.0;
    }
    if n <= 1 {
        return Ok(0);
    }
    hessenberg(t, u, n, work);
    // r = t in row-major order: r[i n + j] = T(i, j).
    let r = &mut work[..n * n];
    super::dense::transpose(t, n, n, r);
    let result = francis_qr(r, u, n, max_sweeps);
    for j in 0..n {
        for i in 0..n {
            // Exact zeros below the subdiagonal.
            t[j * n + i] = if i > j + 1 { 0.0 } else { r[i * n + j] };
        }
    }
    result
}

/// Implicit double-shift QR sweeps on the row-major upper Hessenberg `r` (`r[i n + j]`),
/// accumulating the right products into the column-major `u`.
fn francis_qr(r: &mut [f64], u: &mut [f64], n: usize, max_sweeps: usize) -> Result<usize, usize> {
    let at = |i: usize, j: usize| i * n + j;
    let eps = f64::EPSILON;
    let small = f64::MIN_POSITIVE * (n as f64 / eps);
    let hnorm = super::fro_slice(&r[..n * n]);
    let mut sweeps = 0usize;
    let mut its = 0usize;
    let mut hi = n - 1;
    loop {
        let l = deflation_start(r, n, hi, its, small, hnorm);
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
        let (s, p) = shifts(r, n, l, hi, its);
        double_shift_sweep(r, u, n, l, hi, s, p);
        if !r[at(l, l)].is_finite() || !r[at(hi, hi)].is_finite() {
            return Err(sweeps);
        }
    }
    Ok(sweeps)
}

/// Deflation (LAPACK dlahqr): the start `l` of the unreduced block ending at `hi`, setting the
/// negligible subdiagonal entry below it to zero. A subdiagonal entry is negligible against its
/// diagonal neighbours (or, when both vanish, the adjacent subdiagonals), confirmed by the
/// Ahues-Tisseur test, which declines when setting it to zero would perturb an eigenvalue by
/// more than rounding.
fn deflation_start(
    r: &mut [f64],
    n: usize,
    hi: usize,
    its: usize,
    small: f64,
    hnorm: f64,
) -> usize {
    let at = |i: usize, j: usize| i * n + j;
    let eps = f64::EPSILON;
    let mut l = hi;
    while l > 0 {
        let sub = r[at(l, l - 1)].abs();
        if sub <= small {
            r[at(l, l - 1)] = 0.0;
            break;
        }
        let (hkk, hk1) = (r[at(l, l)], r[at(l - 1, l - 1)]);
        let mut tst = hk1.abs() + hkk.abs();
        if tst == 0.0 {
            if l >= 2 {
                tst += r[at(l - 1, l - 2)].abs();
            }
            if l + 1 < n {
                tst += r[at(l + 1, l)].abs();
            }
        }
        // A block that has not deflated for STALLED sweeps (a defective eigenvalue: the
        // subdiagonals of a Jordan block stall above the local threshold) deflates at the
        // norm-wise backward-stable level eps ||H||.
        if its >= STALLED && sub <= eps * hnorm {
            r[at(l, l - 1)] = 0.0;
            break;
        }
        if sub <= eps * tst {
            let up = r[at(l - 1, l)].abs();
            let (ab, ba) = (sub.max(up), sub.min(up));
            let gap = (hk1 - hkk).abs();
            let (aa, bb) = (hkk.abs().max(gap), hkk.abs().min(gap));
            let scale = aa + ab;
            if ba * (ab / scale) <= small.max(eps * (bb * (aa / scale))) {
                r[at(l, l - 1)] = 0.0;
                break;
            }
        }
        l -= 1;
    }
    l
}

/// Shifts of the sweep on the block `l..=hi`: trace `s` and determinant `p` of the trailing
/// 2x2; exceptional shifts (LAPACK dlahqr) from the bottom every 20 and from the top every 10
/// sweeps without a deflation (`its`).
fn shifts(r: &[f64], n: usize, l: usize, hi: usize, its: usize) -> (f64, f64) {
    let at = |i: usize, j: usize| i * n + j;
    let (h11, h12, h21, h22) = if its % 20 == 0 {
        let e = r[at(hi, hi - 1)].abs() + r[at(hi - 1, hi - 2)].abs();
        let h = 0.75 * e + r[at(hi, hi)];
        (h, -0.4375 * e, e, h)
    } else if its % 10 == 0 {
        let e = r[at(l + 1, l)].abs() + r[at(l + 2, l + 1)].abs();
        let h = 0.75 * e + r[at(l, l)];
        (h, -0.4375 * e, e, h)
    } else {
        (
            r[at(hi - 1, hi - 1)],
            r[at(hi - 1, hi)],
            r[at(hi, hi - 1)],
            r[at(hi, hi)],
        )
    };
    let (s, p) = (h11 + h22, h11 * h22 - h12 * h21);
    (s, p)
}

/// One implicit double-shift sweep on the block `l..=hi` with the shifts' trace `s` and
/// determinant `p`: the bulge of the first column of `(H - s1 I)(H - s2 I)` chased down by
/// 3x3 reflectors, applied to the full Schur form and accumulated into `u`.
fn double_shift_sweep(r: &mut [f64], u: &mut [f64], n: usize, l: usize, hi: usize, s: f64, p: f64) {
    let at = |i: usize, j: usize| i * n + j;
    // First column of (H - s1 I)(H - s2 I).
    let (h00, h01) = (r[at(l, l)], r[at(l, l + 1)]);
    let (h10, h11) = (r[at(l + 1, l)], r[at(l + 1, l + 1)]);
    let h21 = r[at(l + 2, l + 1)];
    let mut x = h00 * h00 + h01 * h10 - s * h00 + p;
    let mut y = h10 * (h00 + h11 - s);
    let mut z = h10 * h21;
    for k in l..hi {
        let nr = if k + 2 <= hi { 3 } else { 2 };
        if k > l {
            x = r[at(k, k - 1)];
            y = r[at(k + 1, k - 1)];
            z = if nr == 3 { r[at(k + 2, k - 1)] } else { 0.0 };
        }
        let Some((refl, beta)) = reflector(x, y, z) else {
            continue;
        };
        if k > l {
            r[at(k, k - 1)] = beta;
            r[at(k + 1, k - 1)] = 0.0;
            if nr == 3 {
                r[at(k + 2, k - 1)] = 0.0;
            }
        }
        // Left: rows k..k+nr, columns k..n (full Schur form): contiguous in `r`.
        reflect_lines(r, n, k, nr, k, n, refl);
        // Right: columns k..k+nr, rows 0..=min(k+nr, hi).
        reflect_rows(r, n, k, nr, 0, (k + nr).min(hi) + 1, refl);
        // U: columns k..k+nr, all rows (contiguous in the column-major `u`).
        reflect_lines(u, n, k, nr, 0, n, refl);
    }
}

/// Sweeps without a deflation after which the norm-wise deflation test applies.
const STALLED: usize = 30;

/// The reflector that maps `[x, y, z]` to `[beta, 0, 0]`, or `None` for the zero vector.
#[inline]
fn reflector(x: f64, y: f64, z: f64) -> Option<(Reflector, f64)> {
    // Scaled only when the squares could overflow or underflow.
    let big = x.abs().max(y.abs()).max(z.abs());
    if big == 0.0 {
        return None;
    }
    if (1e-150..=1e150).contains(&big) {
        Some(reflector_in_range(x, y, z))
    } else {
        Some(reflector_scaled(x, y, z, big))
    }
}

/// [`reflector`] of `[x, y, z] / big` (largest magnitude 1), its `beta` scaled back.
#[cold]
fn reflector_scaled(x: f64, y: f64, z: f64, big: f64) -> (Reflector, f64) {
    let (refl, beta) = reflector_in_range(x / big, y / big, z / big);
    (refl, beta * big)
}

/// [`reflector`] for a nonzero `[x, y, z]` whose largest magnitude is in `[1e-150, 1e150]`:
/// one division and one square root on the sweep's critical path (each reflector needs the
/// previous one's products).
#[inline(always)]
fn reflector_in_range(x: f64, y: f64, z: f64) -> (Reflector, f64) {
    let norm = super::norms::sqrt(x * x + y * y + z * z);
    let alpha = if x > 0.0 { -norm } else { norm };
    // w = (x - alpha e1) / v0 with v0 = x0 - alpha (|v0| >= norm > 0); tau = 2 v0^2 / v'v
    // = -v0 / alpha. 1 / v0 and 1 / alpha come from the one reciprocal of alpha v0, which is
    // between 1e-300 and 3.4e300 in magnitude in this range (no overflow or underflow).
    let v0 = x - alpha;
    let inv = 1.0 / (alpha * v0);
    let inv_v0 = alpha * inv;
    let (w1, w2) = (y * inv_v0, z * inv_v0);
    let tau = -v0 * (v0 * inv);
    let refl = Reflector {
        w1,
        w2,
        tau,
        t1: tau * w1,
        t2: tau * w2,
    };
    (refl, alpha)
}

/// Right product on the row-major `r`: columns `k..k+nr`, rows `lo..hi` (one strided triple
/// per row).
#[inline]
fn reflect_rows(r: &mut [f64], n: usize, k: usize, nr: usize, lo: usize, hi: usize, p: Reflector) {
    for row in r[lo * n..hi * n].chunks_exact_mut(n) {
        if nr == 3 {
            if let [a0, a1, a2, ..] = &mut row[k..] {
                p.apply3(a0, a1, a2);
            }
        } else if let [a0, a1, ..] = &mut row[k..] {
            p.apply2(a0, a1);
        }
    }
}

/// A 3-element Householder reflector `I - tau w w'` with `w = [1, w1, w2]` (`w2` unused for a
/// 2-element one); `t1 = tau w1`, `t2 = tau w2`.
#[derive(Clone, Copy)]
struct Reflector {
    w1: f64,
    w2: f64,
    tau: f64,
    t1: f64,
    t2: f64,
}

impl Reflector {
    /// `[a0, a1, a2] <- (I - tau w w') [a0, a1, a2]`.
    #[inline(always)]
    fn apply3(&self, a0: &mut f64, a1: &mut f64, a2: &mut f64) {
        let s = *a0 + self.w1 * *a1 + self.w2 * *a2;
        *a0 -= self.tau * s;
        *a1 -= self.t1 * s;
        *a2 -= self.t2 * s;
    }

    /// The 2-element reflector on `[a0, a1]`.
    #[inline(always)]
    fn apply2(&self, a0: &mut f64, a1: &mut f64) {
        let s = *a0 + self.w1 * *a1;
        *a0 -= self.tau * s;
        *a1 -= self.t1 * s;
    }
}

/// Apply the reflector to the `nr` (2 or 3) consecutive storage lines `k..k+nr` (lines of
/// length `n`: columns of a column-major or rows of a row-major matrix), entries `lo..hi`.
#[inline]
fn reflect_lines(m: &mut [f64], n: usize, k: usize, nr: usize, lo: usize, hi: usize, p: Reflector) {
    let (a, rest) = m.split_at_mut((k + 1) * n);
    let x0 = &mut a[k * n + lo..k * n + hi];
    let (b, rest) = rest.split_at_mut(n);
    let x1 = &mut b[lo..hi];
    if nr == 3 {
        let x2 = &mut rest[lo..hi];
        for ((a0, a1), a2) in x0.iter_mut().zip(x1.iter_mut()).zip(x2.iter_mut()) {
            p.apply3(a0, a1, a2);
        }
    } else {
        for (a0, a1) in x0.iter_mut().zip(x1.iter_mut()) {
            p.apply2(a0, a1);
        }
    }
}

/// Householder reduction to upper Hessenberg form, `t <- P' t P`, `u <- P` (Golub & Van Loan
/// 4th ed., Alg. 7.4.2). Each two-sided step `H t H` (`H = I - f v v'`) is one rank-2 update,
/// `t - v (f w' - f^2 g v') - f d v'` with `w = t' v`, `d = t v`, `g = v' d`: two passes over the
/// trailing columns instead of four. The reflectors are kept in `work` (`n x n`: `v_k` below the
/// diagonal of column `k`, `2 / v_k'v_k` on it; its last two columns are scratch) and
/// `P = P_0 ... P_{n-3}` is accumulated backwards (`P_k` applied to `P_{k+1} ... P_{n-3}`, which
/// is the identity outside rows and columns `k + 2..`), two thirds of the work of accumulating
/// forwards.
///
/// Out of line: inlined into `real_schur_slice`, its spills stayed on the A53's stack under
/// the QR sweeps and their callees, the deepest point of a cold control step
/// (flight-image/README.md, "Memory budget", with the figures). `francis_qr` stays inlined:
/// out of line it cost the x86-64 build more instructions per step than it saved the A53's
/// stack (the same section).
#[inline(never)]
fn hessenberg(t: &mut [f64], u: &mut [f64], n: usize, work: &mut [f64]) {
    let kmax = n.saturating_sub(2);
    let (refl, scratch) = work.split_at_mut(kmax * n);
    let (d, w) = scratch.split_at_mut(n);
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
        let m = &mut t[(k + 1) * n..n * n];
        two_sided_reflect(m, n, k + 1, v, f, d, w);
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
            super::dense::axpy(c, -d, v);
        }
    }
}

/// `M <- H M H` restricted to the trailing columns: `m` holds columns `r0..n` of an `n x n`
/// column-major matrix, `H = I - f v v'` acts on rows and columns `r0..n` (`v` has `n - r0`
/// entries). `d` (`n`) and `w` (`n`) are scratch.
fn two_sided_reflect(
    m: &mut [f64],
    n: usize,
    r0: usize,
    v: &[f64],
    f: f64,
    d: &mut [f64],
    w: &mut [f64],
) {
    let nc = n - r0;
    d[..n].fill(0.0);
    // Pass 1, four columns at a time: w_j = v' m_j (rows r0..n) and d = M v (all rows).
    let mut j = 0;
    while j + 4 <= nc {
        let c = &m[j * n..(j + 4) * n];
        let (c0, c1, c2, c3) = (&c[..n], &c[n..2 * n], &c[2 * n..3 * n], &c[3 * n..]);
        let (v0, v1, v2, v3) = (v[j], v[j + 1], v[j + 2], v[j + 3]);
        let (top, bottom) = d.split_at_mut(r0);
        for ((((di, x0), x1), x2), x3) in top.iter_mut().zip(c0).zip(c1).zip(c2).zip(c3) {
            *di += x0 * v0 + x1 * v1 + x2 * v2 + x3 * v3;
        }
        let mut s = [0.0f64; 4];
        for (((((di, vi), x0), x1), x2), x3) in bottom
            .iter_mut()
            .zip(v)
            .zip(&c0[r0..])
            .zip(&c1[r0..])
            .zip(&c2[r0..])
            .zip(&c3[r0..])
        {
            *di += x0 * v0 + x1 * v1 + x2 * v2 + x3 * v3;
            s[0] += x0 * vi;
            s[1] += x1 * vi;
            s[2] += x2 * vi;
            s[3] += x3 * vi;
        }
        w[j..j + 4].copy_from_slice(&s);
        j += 4;
    }
    while j < nc {
        let c = &m[j * n..(j + 1) * n];
        w[j] = super::dense::dot(&c[r0..], v);
        super::dense::axpy(&mut d[..n], v[j], c);
        j += 1;
    }
    let g = super::dense::dot(&d[r0..n], v);
    // Pass 2: m_j -= (f v_j) d + (f w_j - f^2 g v_j) v (the second term on rows r0..n only).
    for (j, c) in m.chunks_exact_mut(n).take(nc).enumerate() {
        let b = f * v[j];
        let a = f * w[j] - f * b * g;
        let (top, bottom) = c.split_at_mut(r0);
        super::dense::axpy(top, -b, &d[..r0]);
        for ((ci, di), vi) in bottom.iter_mut().zip(&d[r0..n]).zip(v) {
            *ci -= b * di + a * vi;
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
            let r = super::norms::sqrt(disc);
            (half - r, half + r, 2)
        } else {
            (half, half, 2)
        }
    } else {
        (t[k * n + k], t[k * n + k], 1)
    }
}
