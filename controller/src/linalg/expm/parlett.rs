//! Where to split the quasi-triangular exponential (Parlett's block recurrence, Higham,
//! "Functions of Matrices", SIAM 2008, section 9.1): the block boundary whose two diagonal
//! blocks have well separated eigenvalue real parts, chosen by a flop model of the scaling and
//! squaring of each block.

use super::{degree_and_scaling, MAX_SQUARINGS};
use crate::linalg::schur::block_real_parts;

/// Where to split the quasi-triangular `t` for `exp(tau t)`, if anywhere: the block boundary
/// `m` where the real parts of the eigenvalues of `T11 = t[..m, ..m]` and `T22 = t[m.., m..]`
/// are apart by at least half the smaller group's largest magnitude (the Sylvester equation
/// for `F12` is then well conditioned), choosing the cheapest such split by a flop model of
/// the scaling and squaring of each block, when it beats the whole matrix by a fifth.
/// `trail_norm` and `partial` (`n` each) are scratch.
pub(super) fn parlett_split(
    t: &[f64],
    n: usize,
    tau: f64,
    trail_norm: &mut [f64],
    partial: &mut [f64],
) -> Option<usize> {
    if !(4..=MAX_SPLIT_ORDER).contains(&n) || trail_norm.len() < n || partial.len() < n {
        return None;
    }
    let squarings = |norm: f64| -> f64 {
        match degree_and_scaling(norm * tau.abs()) {
            Ok((_, s)) => s as f64,
            Err(_) => MAX_SQUARINGS as f64,
        }
    };
    // Block Pade + squarings ~ (s + 8) products of m^3 / 6.
    let cost = |m: usize, s: f64| (s + 8.0) * (m * m * m) as f64 / 6.0;
    // 1-norms of the leading block t[..m, ..m] and of the trailing block t[m.., m..] at the
    // split points m (block boundaries, where t[m, m - 1] = 0), O(n^2) in all: the leading one
    // is a running maximum of whole column sums (`column_sum`), kept as the candidate loop
    // below advances; the trailing one keeps, for each column j >= m, the sum of rows
    // m..=j+1, one row added per step down.
    let column_sum = |j: usize| -> f64 {
        t[j * n..j * n + (j + 2).min(n)]
            .iter()
            .map(|v| v.abs())
            .sum::<f64>()
    };
    trailing_norms(t, n, trail_norm, partial);
    let (tail_lo, tail_hi) = tail_real_parts(t, n);
    // The trailing block from 0 is the whole matrix.
    let full = cost(n, squarings(trail_norm[0]));
    let mut best: Option<(usize, f64)> = None;
    let (mut lo1, mut hi1) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut lead_norm = 0.0f64;
    let mut m = 0;
    while m < n {
        let (l, h, b) = block_real_parts(t, n, m);
        lo1 = lo1.min(l);
        hi1 = hi1.max(h);
        for j in m..(m + b).min(n) {
            lead_norm = lead_norm.max(column_sum(j));
        }
        m += b;
        if m >= n {
            break;
        }
        let (lo2, hi2) = (tail_lo[m], tail_hi[m]);
        // Gap between the two real-part ranges, and the smaller group's magnitude.
        let (gap, small) = if lo1 > hi2 {
            (lo1 - hi2, hi2.abs().max(lo2.abs()))
        } else if lo2 > hi1 {
            (lo2 - hi1, hi1.abs().max(lo1.abs()))
        } else {
            continue;
        };
        if !(gap >= 0.5 * small && gap > 0.0) {
            continue;
        }
        let p = n - m;
        let c = cost(m, squarings(lead_norm))
            + cost(p, squarings(trail_norm[m]))
            + 2.0 * (m * p * n) as f64;
        if best.is_none_or(|(_, bc)| c < bc) {
            best = Some((m, c));
        }
    }
    match best {
        Some((m, c)) if c < 0.8 * full => Some(m),
        _ => None,
    }
}

/// `trail_norm[m]` <- the 1-norm of the trailing block `t[m.., m..]` for every `m`, one row
/// added per step up (`partial[j]`, for each column `j >= m`, the sum of rows `m..=j+1`).
fn trailing_norms(t: &[f64], n: usize, trail_norm: &mut [f64], partial: &mut [f64]) {
    for m in (0..n).rev() {
        let below = if m + 1 < n {
            t[m * n + m + 1].abs()
        } else {
            0.0
        };
        partial[m] = t[m * n + m].abs() + below;
        let mut best = partial[m];
        for (j, pj) in partial.iter_mut().enumerate().take(n).skip(m + 1) {
            *pj += t[j * n + m].abs();
            best = best.max(*pj);
        }
        trail_norm[m] = best;
    }
}

/// Real-part range of the eigenvalues of the blocks from position `k` to the end, for every
/// block start `k` (one backward pass; a block ending at row `i - 1` is 2x2 when
/// `t[i - 1, i - 2] != 0`).
fn tail_real_parts(t: &[f64], n: usize) -> ([f64; MAX_SPLIT_ORDER], [f64; MAX_SPLIT_ORDER]) {
    let mut tail_lo = [f64::INFINITY; MAX_SPLIT_ORDER];
    let mut tail_hi = [f64::NEG_INFINITY; MAX_SPLIT_ORDER];
    let (mut lo2, mut hi2) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut i = n;
    while i > 0 {
        let k = if i >= 2 && t[(i - 2) * n + i - 1] != 0.0 {
            i - 2
        } else {
            i - 1
        };
        let (l, h, _) = block_real_parts(t, n, k);
        lo2 = lo2.min(l);
        hi2 = hi2.max(h);
        (tail_lo[k], tail_hi[k]) = (lo2, hi2);
        i = k;
    }
    (tail_lo, tail_hi)
}

/// Largest order [`parlett_split`] considers (its two tables of real parts are on the stack;
/// larger matrices take one scaling and squaring).
const MAX_SPLIT_ORDER: usize = 64;
