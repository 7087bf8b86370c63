//! Scaling-and-squaring Pade exponential against closed forms and scipy.
mod linalg_common;
use controller::linalg::{expm, expm_scaled, ExpmWorkspace, LinalgError};
use linalg_common::*;
use nalgebra::{DMatrix, Dyn, SMatrix, U40};

fn ex(a: &DMatrix<f64>) -> (DMatrix<f64>, controller::linalg::ExpmReport) {
    let n = a.nrows();
    let mut ws = ExpmWorkspace::new(Dyn(n));
    let mut e = DMatrix::zeros(n, n);
    let rep = expm(&mut ws, a, &mut e).expect("expm");
    (e, rep)
}

#[test]
fn diagonalisable_matrices_all_pade_degrees() {
    let mut rng = Rng::new(3);
    let n = 6;
    let v = rng.matrix(n, n, 1.0) + DMatrix::identity(n, n) * 2.0;
    let vi = v.clone().try_inverse().unwrap();
    let mut degrees = std::collections::BTreeSet::new();
    for &scale in &[1e-4, 5e-3, 0.05, 0.2, 0.5, 1.0, 3.0, 10.0] {
        let d: Vec<f64> = (0..n).map(|i| scale * (i as f64 - 2.5) / 2.5).collect();
        let a = &v * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(d.clone())) * &vi;
        let truth =
            &v * DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
                n,
                d.iter().map(|x| x.exp()),
            )) * &vi;
        let (e, rep) = ex(&a);
        degrees.insert(rep.degree);
        let tol = 1e-13 * (1.0 + a.norm()) * 50.0;
        assert!(
            rel_diff(&e, &truth) < tol,
            "scale {scale}: diff {:e} (degree {}, s {})",
            rel_diff(&e, &truth),
            rep.degree,
            rep.squarings
        );
    }
    assert!(degrees.len() >= 4, "degrees exercised: {degrees:?}");
}

#[test]
fn nilpotent_and_rotation_generators() {
    // Strictly upper triangular N (N^5 = 0): exp(N) = I + N + N^2/2 + N^3/6 + N^4/24.
    let mut rng = Rng::new(17);
    let mut nmat = rng.matrix(5, 5, 1.0) * 3.0;
    for i in 0..5 {
        for j in 0..=i {
            nmat[(i, j)] = 0.0;
        }
    }
    let id = DMatrix::<f64>::identity(5, 5);
    let n2 = &nmat * &nmat;
    let n3 = &n2 * &nmat;
    let n4 = &n3 * &nmat;
    let truth = &id + &nmat + &n2 / 2.0 + &n3 / 6.0 + &n4 / 24.0;
    let (e, _) = ex(&nmat);
    assert!(
        rel_diff(&e, &truth) < 1e-13,
        "nilpotent diff {:e}",
        rel_diff(&e, &truth)
    );

    // Rotation generator: exp([[0, -t], [t, 0]]) = [[cos t, -sin t], [sin t, cos t]].
    for &t in &[1e-3f64, 0.5, 2.0, 10.0, 100.0] {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, -t, t, 0.0]);
        let truth = DMatrix::from_row_slice(2, 2, &[t.cos(), -t.sin(), t.sin(), t.cos()]);
        let (e, _) = ex(&a);
        assert!(
            (&e - &truth).norm() < 1e-14 * (1.0 + t) * 20.0,
            "t={t}: {:e}",
            (&e - &truth).norm()
        );
    }
    // so(3) generator: Rodrigues' formula.
    let w = [0.3f64, -1.2, 0.7];
    let th = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    let k = DMatrix::from_row_slice(
        3,
        3,
        &[0.0, -w[2], w[1], w[2], 0.0, -w[0], -w[1], w[0], 0.0],
    );
    let truth = DMatrix::<f64>::identity(3, 3)
        + &k * (th.sin() / th)
        + &k * &k * ((1.0 - th.cos()) / (th * th));
    let (e, _) = ex(&k);
    assert!(rel_diff(&e, &truth) < 1e-14);
}

#[test]
fn exp_a_times_exp_minus_a_is_identity() {
    with_big_stack(|| {
        let mut rng = Rng::new(23);
        for &scale in &[0.1, 1.0, 8.0] {
            let a = rng.matrix(40, 40, 1.0) * (scale / 40f64.sqrt());
            let af = Box::new(SMatrix::<f64, 40, 40>::from_column_slice(a.as_slice()));
            let mut ws = Box::new(ExpmWorkspace::<U40>::new(U40));
            let mut e1 = Box::new(SMatrix::<f64, 40, 40>::zeros());
            let mut e2 = Box::new(SMatrix::<f64, 40, 40>::zeros());
            expm(&mut ws, &af, &mut e1).unwrap();
            let rep = expm_scaled(&mut ws, &af, -1.0, &mut e2).unwrap();
            let prod = DMatrix::from_column_slice(40, 40, (*e1 * *e2).as_slice());
            let err = (prod - DMatrix::<f64>::identity(40, 40)).norm();
            assert!(
                err < 1e-12 * (1.0 + scale * scale),
                "scale {scale}: {err:e} (s = {})",
                rep.squarings
            );
            // Fixed and Dyn give the same numbers.
            let (ed, _) = ex(&a);
            assert!(rel_diff(&DMatrix::from_column_slice(40, 40, e1.as_slice()), &ed) < 1e-15);
        }
    });
}

#[test]
fn scipy_fixtures() {
    let fx = load_json("controller/tests/data/expm_fixtures.json");
    for case in fx["cases"].as_array().unwrap() {
        let a = mat(&case["A"]).unwrap();
        let truth = mat(&case["E"]).unwrap();
        let (e, rep) = ex(&a);
        let d = rel_diff(&e, &truth);
        assert!(
            d < 1e-12 * (1.0 + rep.norm1),
            "{}: diff {d:e} (m {}, s {})",
            case["name"],
            rep.degree,
            rep.squarings
        );
    }
}

#[test]
fn zero_non_finite_and_overflow() {
    let (e, rep) = ex(&DMatrix::zeros(3, 3));
    assert_eq!(e, DMatrix::identity(3, 3));
    assert_eq!(rep.squarings, 0);
    let mut ws = ExpmWorkspace::new(Dyn(2));
    let mut out = DMatrix::zeros(2, 2);
    let mut a = DMatrix::<f64>::identity(2, 2);
    a[(0, 1)] = f64::NAN;
    assert!(matches!(
        expm(&mut ws, &a, &mut out),
        Err(LinalgError::NonFinite { .. })
    ));
    a[(0, 1)] = f64::NEG_INFINITY;
    assert!(matches!(
        expm(&mut ws, &a, &mut out),
        Err(LinalgError::NonFinite { .. })
    ));
    // exp(1000 I) overflows: an error, not Inf in the output.
    let big = DMatrix::<f64>::identity(2, 2) * 1000.0;
    assert!(expm(&mut ws, &big, &mut out).is_err());
    let huge = DMatrix::<f64>::identity(2, 2) * 1e300;
    assert!(expm(&mut ws, &huge, &mut out).is_err());
    assert!(expm_scaled(&mut ws, &DMatrix::identity(2, 2), f64::NAN, &mut out).is_err());
}

/// The quasi-triangular exponential (real Schur form input) equals the dense one on the same
/// `T`, and `U exp(tau T) U'` equals the dense `exp(tau A)`, over all Pade degrees and with
/// many squarings (the finite-time controller's `Acl (t - Tf)` has `||.||_1 ~ 1e4`).
#[test]
fn quasi_triangular_equals_dense() {
    use controller::linalg::{expm_quasi_triangular, LyapunovWorkspace};
    let mut rng = Rng::new(41);
    for &(n, shift) in &[(7usize, 0.0f64), (12, 1.5), (40, -0.5)] {
        // Random matrices have complex pairs: 2x2 blocks in T.
        let a = rng.matrix(n, n, 1.0) * 3.0 + DMatrix::identity(n, n) * shift;
        let mut lw = LyapunovWorkspace::new(Dyn(n));
        lw.factor(&a).unwrap();
        let (u, t) = lw.schur();
        let (u, t) = (u.clone(), t.clone());
        let blocks = (0..n - 1).filter(|&k| t[(k + 1, k)] != 0.0).count();
        assert!(blocks > 0, "test needs 2x2 blocks");
        let mut degrees = std::collections::BTreeSet::new();
        for &tau in &[1e-4, 1e-2, 0.1, 0.3, 1.0, -2.0, 5.0, -40.0] {
            let mut ws = ExpmWorkspace::new(Dyn(n));
            // One scaling and squaring for the whole T (the split is tested below).
            ws.allow_split = false;
            let mut eq = DMatrix::zeros(n, n);
            let mut ed = DMatrix::zeros(n, n);
            let rq = expm_quasi_triangular(&mut ws, &t, tau, &mut eq).expect("quasi-triangular");
            let rd = expm_scaled(&mut ws, &t, tau, &mut ed).expect("dense");
            assert_eq!((rq.degree, rq.squarings), (rd.degree, rd.squarings));
            degrees.insert(rq.degree);
            // Relative Frobenius difference, both sides divided by max |ed| first: exp(-40 T)
            // has entries near 1e160, whose squares overflow a plain `norm()`.
            let m = ed.amax().max(1e-300);
            let d = ((&eq - &ed) / m).norm() / (&ed / m).norm();
            assert!(
                d < 1e-12 * (1.0 + rq.squarings as f64),
                "n {n} tau {tau}: diff {d:e} {rq:?}"
            );
            // Structure: zero below the block structure of T.
            for j in 0..n {
                for i in (j + 1)..n {
                    if i > j + 1 || t[(j + 1, j)] == 0.0 {
                        assert_eq!(eq[(i, j)], 0.0);
                    }
                }
            }
            // Back in the original basis against the dense exponential of A.
            let mut ea = DMatrix::zeros(n, n);
            expm_scaled(&mut ws, &a, tau, &mut ea).unwrap();
            let back = &u * &eq * u.transpose();
            let m = ea.amax().max(1e-300);
            let d = ((&back - &ea) / m).norm() / (&ea / m).norm();
            assert!(
                d < 1e-11 * (1.0 + rq.squarings as f64),
                "n {n} tau {tau}: U e^T U' vs e^A {d:e}"
            );
            assert!(rq.denominator_cond1.is_finite() && rq.denominator_cond1 >= 1.0);
        }
        assert!(degrees.len() >= 3, "{degrees:?}");
    }
}

/// An upper quasi-triangular matrix whose diagonal blocks (complex pairs as non-standardised
/// 2x2 blocks, every third a real eigenvalue) have the real parts `re`, with a random strictly
/// upper part of size `coupling`.
fn quasi_triangular(rng: &mut Rng, re: &[f64], coupling: f64) -> DMatrix<f64> {
    let sizes: Vec<usize> = (0..re.len())
        .map(|k| if k % 3 == 2 { 1 } else { 2 })
        .collect();
    let n: usize = sizes.iter().sum();
    let mut t = rng.matrix(n, n, 1.0) * coupling;
    for j in 0..n {
        for i in (j + 1)..n {
            t[(i, j)] = 0.0;
        }
    }
    let mut k = 0;
    for (&a, &b) in re.iter().zip(&sizes) {
        if b == 2 {
            // [[a + d, w], [-w / 2, a - d]]: eigenvalues a +- i sqrt(w^2 / 2 - d^2).
            let w = 0.5 + 3.0 * rng.sym(1.0).abs();
            let d = 0.2 * w * rng.sym(1.0);
            t[(k, k)] = a + d;
            t[(k + 1, k + 1)] = a - d;
            t[(k, k + 1)] = w;
            t[(k + 1, k)] = -w / 2.0;
        } else {
            t[(k, k)] = a;
        }
        k += b;
    }
    t
}

/// The block Parlett split of the quasi-triangular exponential (fast leading modes, slow
/// trailing ones, as the closed loops of the finite-time controller) equals one scaling and
/// squaring of the whole matrix and the dense exponential, and is taken where it saves work.
#[test]
fn parlett_split_equals_the_whole_exponential() {
    use controller::linalg::expm_quasi_triangular;
    let mut rng = Rng::new(7);
    let mut splits = 0;
    let cases: [(&[f64], f64); 4] = [
        (
            &[
                240.0, 95.0, 34.0, 24.0, 12.0, 3.0, 2.9, 2.8, 1.0, 0.4, 0.2, 2.85,
            ],
            20.0,
        ),
        (&[60.0, 40.0, 30.0, 1.5, 1.2, 0.9, 0.5], 5.0),
        (&[0.3, 0.5, 0.2, 30.0, 45.0], 3.0),
        (&[-200.0, -80.0, -1.0, -0.5, -2.0], 10.0),
    ];
    for (re, coupling) in cases {
        let t = quasi_triangular(&mut rng, re, coupling);
        let n = t.nrows();
        // The decaying sign of tau (as exp(Acl (t - Tf)) with Acl anti-stable), and a short
        // step of the growing one.
        let decay = if re[0] > 0.0 { -1.0 } else { 1.0 };
        for tau in [10.0, 5.0, 1.0, 0.1, 1e-3, 0.0, -1e-3].map(|x: f64| decay * x) {
            let mut ws = ExpmWorkspace::new(Dyn(n));
            let (mut es, mut ew, mut ed) = (
                DMatrix::zeros(n, n),
                DMatrix::zeros(n, n),
                DMatrix::zeros(n, n),
            );
            let rs = expm_quasi_triangular(&mut ws, &t, tau, &mut es);
            ws.allow_split = false;
            let rw = expm_quasi_triangular(&mut ws, &t, tau, &mut ew);
            let rd = expm_scaled(&mut ws, &t, tau, &mut ed);
            let (rs, rw) = (rs.unwrap(), rw.unwrap());
            rd.unwrap();
            if rs.split > 0 {
                splits += 1;
                assert!(rs.split < n && t[(rs.split, rs.split - 1)] == 0.0, "{rs:?}");
            }
            let scale = ew.norm().max(1e-300);
            let d = (&es - &ew).norm() / scale;
            let dd = (&es - &ed).norm() / ed.norm().max(1e-300);
            assert!(
                d < 1e-11 * (1.0 + rw.squarings as f64) && dd < 1e-10,
                "n {n} tau {tau}: split {} vs whole {d:e}, vs dense {dd:e}",
                rs.split
            );
            // Quasi-triangular with T's structure.
            for j in 0..n {
                for i in (j + 2)..n {
                    assert_eq!(es[(i, j)], 0.0);
                }
            }
        }
    }
    assert!(splits >= 8, "split taken {splits} times");
}

#[test]
fn quasi_triangular_rejects_general_matrices() {
    use controller::linalg::expm_quasi_triangular;
    let mut ws = ExpmWorkspace::new(Dyn(4));
    let mut out = DMatrix::zeros(4, 4);
    let mut a = DMatrix::<f64>::identity(4, 4);
    a[(3, 1)] = 1.0;
    assert!(matches!(
        expm_quasi_triangular(&mut ws, &a, 1.0, &mut out),
        Err(LinalgError::NotQuasiTriangular { row: 3, col: 1, .. })
    ));
    let mut b = DMatrix::<f64>::identity(4, 4);
    b[(1, 0)] = 1.0;
    b[(2, 1)] = 1.0;
    assert!(expm_quasi_triangular(&mut ws, &b, 1.0, &mut out).is_err());
    b[(2, 1)] = f64::NAN;
    assert!(matches!(
        expm_quasi_triangular(&mut ws, &b, 1.0, &mut out),
        Err(LinalgError::NonFinite { .. })
    ));
}
