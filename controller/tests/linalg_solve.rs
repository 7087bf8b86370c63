//! LU / inverse / condition estimate / Cholesky against independent truth.
mod linalg_common;
use controller::linalg::{
    CholeskyWorkspace, LinalgError, LuWorkspace, LyapunovForm, LyapunovWorkspace,
};
use linalg_common::*;
use nalgebra::{DMatrix, Dyn, SMatrix, U1, U7};

fn true_cond1(a: &DMatrix<f64>) -> f64 {
    let inv = a.clone().try_inverse().expect("invertible");
    let n1 = |m: &DMatrix<f64>| m.column_iter().map(|c| c.abs().sum()).fold(0.0, f64::max);
    n1(a) * n1(&inv)
}

#[test]
fn lu_solve_residual_and_condition_estimate() {
    let mut rng = Rng::new(0x1234_5678);
    for &n in &[1usize, 2, 5, 17, 40, 80] {
        let a = rng.matrix(n, n, 1.0) + DMatrix::identity(n, n) * 0.1;
        let b = rng.matrix(n, 3, 1.0);
        let mut ws = LuWorkspace::new(Dyn(n));
        let mut x = DMatrix::zeros(n, 3);
        let rep = ws.solve(&a, &b, &mut x).expect("solve");
        let res = (&a * &x - &b).norm() / (a.norm() * x.norm() + b.norm());
        assert!(res < 1e-14, "n={n} residual {res:e}");
        assert!(
            rep.residual < 1e-14,
            "n={n} reported residual {:e}",
            rep.residual
        );
        let kappa = true_cond1(&a);
        let est = rep.cond1_estimate;
        // Hager-Higham is a lower bound and rarely off by more than a factor of 3.
        assert!(
            est <= kappa * (1.0 + 1e-8) && est >= kappa / 10.0,
            "n={n} est {est:e} true {kappa:e}"
        );
        // Transposed solve.
        let mut xt = b.clone();
        ws.solve_transpose_in_place(&mut xt).expect("solve t");
        let rt = (a.transpose() * &xt - &b).norm() / (a.norm() * xt.norm());
        assert!(rt < 1e-14, "transpose residual {rt:e}");
    }
}

#[test]
fn condition_estimate_on_hilbert_matrices() {
    for n in 2..=10usize {
        let a = DMatrix::from_fn(n, n, |i, j| 1.0 / (i + j + 1) as f64);
        let mut ws = LuWorkspace::new(Dyn(n));
        match ws.factor(&a) {
            Ok(rep) => {
                let kappa = true_cond1(&a);
                let est = rep.cond1_estimate;
                assert!(
                    est >= kappa / 10.0 && est <= kappa * 10.0,
                    "n={n} est {est:e} true {kappa:e}"
                );
            }
            Err(e) => panic!("Hilbert {n}: {e}"),
        }
    }
    // Hilbert 14 is singular to working precision (kappa ~ 1e18).
    let n = 14;
    let a = DMatrix::from_fn(n, n, |i, j| 1.0 / (i + j + 1) as f64);
    let mut ws = LuWorkspace::new(Dyn(n));
    assert!(matches!(ws.factor(&a), Err(LinalgError::Singular { .. })));
}

#[test]
fn inverse_matches_and_fixed_equals_dyn() {
    let mut rng = Rng::new(99);
    let a = rng.matrix(7, 7, 1.0) + DMatrix::identity(7, 7);
    let mut ws = LuWorkspace::new(Dyn(7));
    let mut inv = DMatrix::zeros(7, 7);
    let rep = ws.inverse(&a, &mut inv).expect("inverse");
    assert!(rep.residual < 1e-14);
    let truth = a.clone().try_inverse().unwrap();
    assert!(rel_diff(&inv, &truth) < 1e-12);

    let af: SMatrix<f64, 7, 7> = SMatrix::from_iterator(a.iter().cloned());
    let mut wsf = LuWorkspace::<U7>::new(U7);
    let mut invf = SMatrix::<f64, 7, 7>::zeros();
    wsf.inverse(&af, &mut invf).expect("fixed inverse");
    assert_eq!(
        invf.as_slice(),
        inv.as_slice(),
        "fixed and Dyn paths must agree bit for bit"
    );
    let (sign, logdet) = wsf.log_determinant().unwrap();
    let det = a.determinant();
    assert!((sign * logdet.exp() - det).abs() < 1e-12 * det.abs());
}

#[test]
fn singular_and_non_finite_are_errors() {
    let mut a = DMatrix::<f64>::zeros(3, 3);
    a[(0, 0)] = 1.0;
    a[(1, 1)] = 1.0; // rank 2
    let mut ws = LuWorkspace::new(Dyn(3));
    assert!(matches!(
        ws.factor(&a),
        Err(LinalgError::Singular { index: 2, .. })
    ));
    a[(2, 2)] = f64::NAN;
    assert!(matches!(ws.factor(&a), Err(LinalgError::NonFinite { .. })));
    a[(2, 2)] = f64::INFINITY;
    assert!(matches!(ws.factor(&a), Err(LinalgError::NonFinite { .. })));
    // Using an unfactored / failed workspace is an error, not a panic.
    let mut b = DMatrix::<f64>::zeros(3, 1);
    assert!(ws.solve_in_place(&mut b).is_err());
    // Wrong sizes.
    let mut ws4 = LuWorkspace::new(Dyn(4));
    assert!(matches!(
        ws4.factor(&DMatrix::identity(3, 3)),
        Err(LinalgError::DimensionMismatch { .. })
    ));
    // NaN right-hand side.
    let mut x = DMatrix::zeros(3, 1);
    let bnan = DMatrix::from_element(3, 1, f64::NAN);
    assert!(ws.solve(&DMatrix::identity(3, 3), &bnan, &mut x).is_err());
    // Zero-sized problems do not panic.
    let mut ws0 = LuWorkspace::new(Dyn(0));
    let _ = ws0.factor(&DMatrix::zeros(0, 0));
}

#[test]
fn cholesky_solve_spd_and_rejects_indefinite() {
    let mut rng = Rng::new(42);
    for &n in &[1usize, 3, 20, 40] {
        let x = rng.matrix(n, n, 1.0);
        let a = &x * x.transpose() + DMatrix::identity(n, n) * 0.01;
        let b = rng.matrix(n, 2, 1.0);
        let mut ws = CholeskyWorkspace::new(Dyn(n));
        let mut sol = DMatrix::zeros(n, 2);
        let rep = ws.solve(&a, &b, &mut sol).expect("spd solve");
        let res = (&a * &sol - &b).norm() / (a.norm() * sol.norm() + b.norm());
        assert!(res < 1e-14, "n={n} residual {res:e}");
        assert!(rep.residual < 1e-14);
        let kappa = true_cond1(&a);
        assert!(rep.cond1_estimate <= kappa * (1.0 + 1e-8) && rep.cond1_estimate >= kappa / 10.0);
        let l = ws.factor_l();
        assert!(rel_diff(&(l * l.transpose()), &a) < 1e-14);
        // The inverse from the factor: A A^-1 = I to the conditioning, and exactly symmetric.
        let mut inv = DMatrix::zeros(n, n);
        ws.inverse_to(&mut inv).expect("spd inverse");
        assert_eq!(inv, inv.transpose(), "n={n}: inverse not exactly symmetric");
        let err = (&a * &inv - DMatrix::identity(n, n)).norm() / kappa;
        assert!(err < 1e-14, "n={n}: ||A A^-1 - I|| / kappa = {err:e}");
    }
    let mut a = DMatrix::<f64>::identity(3, 3);
    a[(2, 2)] = -1.0;
    let mut ws = CholeskyWorkspace::new(Dyn(3));
    assert!(matches!(
        ws.factor(&a),
        Err(LinalgError::NotPositiveDefinite { index: 2, .. })
    ));
    a[(2, 2)] = f64::NAN;
    assert!(matches!(ws.factor(&a), Err(LinalgError::NonFinite { .. })));
    let _ = U1;
}

/// A solve before its factorisation (or after a failed one) is API misuse, reported as
/// `NotReady`, not as a numerical failure of the matrix: LU, Cholesky, Lyapunov.
#[test]
fn a_solve_before_its_factorisation_is_out_of_order() {
    let n = 3;
    let mut b = DMatrix::<f64>::identity(n, n);
    let lu = LuWorkspace::new(Dyn(n));
    assert!(matches!(
        lu.solve_in_place(&mut b),
        Err(LinalgError::NotReady { .. })
    ));
    let mut chol = CholeskyWorkspace::new(Dyn(n));
    assert!(matches!(
        chol.solve_in_place(&mut b),
        Err(LinalgError::NotReady { .. })
    ));
    // A failed factorisation leaves none stored.
    assert!(chol.factor(&(-DMatrix::identity(n, n))).is_err());
    assert!(chol.pivot_range().is_none());
    let mut out = DMatrix::zeros(n, n);
    assert!(matches!(
        chol.inverse_to(&mut out),
        Err(LinalgError::NotReady { .. })
    ));
    let mut lyap = LyapunovWorkspace::new(Dyn(n));
    assert!(!lyap.is_factored() && lyap.max_real_eig().is_none());
    let c = DMatrix::identity(n, n);
    assert!(matches!(
        lyap.solve_factored(LyapunovForm::Standard, &c, &mut out),
        Err(LinalgError::NotReady { .. })
    ));
    // Once factored, the same calls succeed.
    lyap.factor(&(-DMatrix::identity(n, n))).unwrap();
    assert_eq!(lyap.max_real_eig(), Some(-1.0));
    lyap.solve_factored(LyapunovForm::Standard, &c, &mut out)
        .unwrap();
    // -X - X = I.
    assert!((&out + DMatrix::identity(n, n) * 0.5).amax() < 1e-15);
}

/// The pivot range of a Cholesky factorisation bounds the 2-norm condition number from
/// below, `(max L_jj / min L_jj)^2 <= kappa_2(A)` (the SVD's, independent), with equality for
/// a diagonal matrix.
#[test]
fn cholesky_pivot_range_bounds_the_condition_number() {
    let mut chol = CholeskyWorkspace::new(Dyn(3));
    chol.factor(&DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![
        1.0, 4.0, 9.0,
    ])))
    .unwrap();
    let p = chol.pivot_range().unwrap();
    assert_eq!((p.min, p.max), (1.0, 3.0));
    let mut rng = Rng::new(0x9e37_79b9);
    for &n in &[2usize, 7, 20] {
        let g = rng.matrix(n, n, 1.0);
        let a = &g * g.transpose() + DMatrix::identity(n, n) * 1e-3;
        let mut chol = CholeskyWorkspace::new(Dyn(n));
        chol.factor(&a).unwrap();
        let p = chol.pivot_range().unwrap();
        let sv = a.clone().singular_values();
        let kappa = sv.max() / sv.min();
        assert!((p.max / p.min).powi(2) <= kappa * (1.0 + 1e-10), "n={n}");
    }
}
