//! Householder QR least squares (Golub & Van Loan, Matrix Computations, 4th ed., Alg. 5.2.1
//! and 5.3.2), the CARE's extraction of the solutions from the matrix sign function.

use super::dense::dot;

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
