//! The one-sided Clopper-Pearson lower bound of a pass rate (Clopper & Pearson, Biometrika
//! 26(4), 1934; the campaign form of Hanson & Beard, J. Spacecraft and Rockets 49(1), 2012):
//! with k passes in n runs, the largest p whose binomial tail P(X >= k | n, p) is at most
//! 1 - confidence, i.e. the (1 - confidence) quantile of Beta(k, n - k + 1).
//!
//! The regularized incomplete beta function I_x(a, b) by its continued fraction (modified Lentz,
//! Numerical Recipes 3rd ed. 6.4, Eq. 6.4.5, with the symmetry I_x(a, b) = 1 - I_{1-x}(b, a)
//! where the fraction converges slowly), ln Gamma by Lanczos (g = 7, 9 terms; Numerical Recipes
//! 6.1), and the quantile by bisection (monotone, 200 halvings at most: to the last bit).

/// ln Gamma(x) for x > 0 (Lanczos, g = 7, n = 9: about 15 significant digits).
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Gamma(x) Gamma(1 - x) = pi / sin(pi x).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + G + 0.5;
    let sum = C[1..]
        .iter()
        .enumerate()
        .fold(C[0], |s, (i, c)| s + c / (x + i as f64 + 1.0));
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

/// The continued fraction of I_x(a, b) (NR Eq. 6.4.5), modified Lentz.
fn beta_fraction(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..10_000 {
        let m = f64::from(m);
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        for coef in [aa, -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))] {
            d = 1.0 + coef * d;
            if d.abs() < TINY {
                d = TINY;
            }
            c = 1.0 + coef / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            h *= d * c;
        }
        // The last factor of the pair.
        if (d * c - 1.0).abs() < f64::EPSILON {
            break;
        }
    }
    h
}

/// The regularized incomplete beta function I_x(a, b), a, b > 0, x in [0, 1].
pub fn regularized_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let front = ln_front.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_fraction(a, b, x) / a
    } else {
        1.0 - front * beta_fraction(b, a, 1.0 - x) / b
    }
}

/// The `p` quantile of Beta(a, b): the x with I_x(a, b) = p, by bisection.
pub fn beta_quantile(p: f64, a: f64, b: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if regularized_beta(a, b, mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The one-sided Clopper-Pearson lower bound of the success probability at `confidence` (e.g.
/// 0.90) after `passes` successes in `runs` trials; 0 when nothing passed (or no runs), and
/// (1 - confidence)^(1/n) exactly when everything did.
pub fn clopper_pearson_lower(passes: u64, runs: u64, confidence: f64) -> f64 {
    if passes == 0 || runs == 0 || passes > runs {
        return 0.0;
    }
    let alpha = 1.0 - confidence;
    if passes == runs {
        return alpha.powf(1.0 / runs as f64);
    }
    beta_quantile(alpha, passes as f64, (runs - passes + 1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hanson & Beard's counts: zero failures in 852 runs shows 99.73 % at 90 % confidence, in
    /// 1,109 runs at 95 %.
    #[test]
    fn zero_failure_counts_of_the_issue() {
        assert!(clopper_pearson_lower(852, 852, 0.90) >= 0.9973);
        assert!(clopper_pearson_lower(851, 851, 0.90) < 0.9973);
        assert!(clopper_pearson_lower(1109, 1109, 0.95) >= 0.9973);
        assert!(clopper_pearson_lower(1108, 1108, 0.95) < 0.9973);
    }

    /// ln Gamma at integers is ln((n - 1)!).
    #[test]
    fn ln_gamma_of_integers_is_the_log_factorial() {
        let mut f = 0.0f64;
        for n in 1..60 {
            let got = ln_gamma(f64::from(n));
            assert!(
                (got - f).abs() <= 1e-13 * f.max(1.0),
                "n = {n}: {got} vs {f}"
            );
            f += f64::from(n).ln();
        }
    }

    /// The bound and the regularized beta agree with each other: I at the bound is 1 - c.
    #[test]
    fn the_bound_is_the_quantile() {
        for (k, n) in [(1u64, 10u64), (990, 1000), (500, 1000), (9_990, 10_000)] {
            let lo = clopper_pearson_lower(k, n, 0.95);
            let i = regularized_beta(k as f64, (n - k + 1) as f64, lo);
            assert!((i - 0.05).abs() < 1e-12, "k {k} n {n}: I = {i}");
        }
    }
}
