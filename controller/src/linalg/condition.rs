//! The 1-norm condition estimate of Hager (1984) as refined by Higham (ACM TOMS 14, 1988,
//! Alg. 4.1; LAPACK `dlacn2`): `||B||_1` of an operator known only through `B x` and `B' x`,
//! applied to `A^-1` through its factors by the callers (`lu::inv_norm1_estimate`, the Cholesky
//! and Pade solves).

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
