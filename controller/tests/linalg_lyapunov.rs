//! Bartels-Stewart Lyapunov solver against an independent Kronecker solve and scipy.
mod linalg_common;
use controller::linalg::{lyapunov, LinalgError, LyapunovForm, LyapunovWorkspace};
use linalg_common::*;
use nalgebra::{DMatrix, Dyn, SMatrix, U40};

/// Independent truth: vec(A X + X A') = (I kron A + A kron I) vec(X), solved by dense LU.
fn kron_solve(a: &DMatrix<f64>, c: &DMatrix<f64>, form: LyapunovForm) -> DMatrix<f64> {
    let n = a.nrows();
    let a = match form {
        LyapunovForm::Standard => a.clone(),
        LyapunovForm::Transposed => a.transpose(),
    };
    let id = DMatrix::<f64>::identity(n, n);
    let k = id.kronecker(&a) + a.kronecker(&id);
    let v = DMatrix::from_column_slice(n * n, 1, c.as_slice());
    let x = k.lu().solve(&v).expect("kron solve");
    DMatrix::from_column_slice(n, n, x.as_slice())
}

fn stable(n: usize, rng: &mut Rng) -> DMatrix<f64> {
    rng.matrix(n, n, 1.0) - DMatrix::identity(n, n) * (1.5 * (n as f64).sqrt())
}

fn sym(n: usize, rng: &mut Rng) -> DMatrix<f64> {
    let c = rng.matrix(n, n, 1.0);
    &c + c.transpose()
}

#[test]
fn both_forms_match_kronecker_truth() {
    let mut rng = Rng::new(7);
    for &n in &[1usize, 2, 3, 6, 11] {
        for form in [LyapunovForm::Standard, LyapunovForm::Transposed] {
            let a = stable(n, &mut rng);
            let c = sym(n, &mut rng);
            let mut ws = LyapunovWorkspace::new(Dyn(n));
            let mut x = DMatrix::zeros(n, n);
            let rep = lyapunov(&mut ws, &a, &c, form, &mut x).expect("lyapunov");
            let truth = kron_solve(&a, &c, form);
            assert!(
                rel_diff(&x, &truth) < 1e-11,
                "n={n} {form:?} diff {:e}",
                rel_diff(&x, &truth)
            );
            let r = match form {
                LyapunovForm::Standard => &a * &x + &x * a.transpose() - &c,
                LyapunovForm::Transposed => a.transpose() * &x + &x * &a - &c,
            };
            let rel = r.norm() / (2.0 * a.norm() * x.norm() + c.norm());
            assert!(rel < 1e-14, "independent residual {rel:e}");
            assert!(rep.residual < 1e-14 && (rep.residual - rel).abs() < 1e-14);
            assert!(rep.max_real_eig < 0.0);
        }
    }
}

#[test]
fn complex_eigenvalue_blocks_and_unstable_but_regular_operators() {
    // Rotation-dominated A (2x2 Schur blocks), and an unstable A whose operator is still regular.
    let mut rng = Rng::new(11);
    let n = 8;
    let mut a = rng.matrix(n, n, 1.0) * 0.1;
    for k in 0..n / 2 {
        let w = 1.0 + k as f64;
        a[(2 * k, 2 * k + 1)] += w;
        a[(2 * k + 1, 2 * k)] -= w;
        a[(2 * k, 2 * k)] -= 0.3;
        a[(2 * k + 1, 2 * k + 1)] -= 0.3;
    }
    for shift in [0.0, 2.0] {
        let a = &a + DMatrix::identity(n, n) * shift; // shift 2: anti-stable
        let c = sym(n, &mut rng);
        let mut ws = LyapunovWorkspace::new(Dyn(n));
        let mut x = DMatrix::zeros(n, n);
        let rep = lyapunov(&mut ws, &a, &c, LyapunovForm::Standard, &mut x).expect("lyapunov");
        assert!(rep.residual < 1e-13, "residual {:e}", rep.residual);
        assert!(rel_diff(&x, &kron_solve(&a, &c, LyapunovForm::Standard)) < 1e-11);
    }
}

#[test]
fn scipy_fixtures() {
    let fx = load_json("controller/tests/data/lyapunov_fixtures.json");
    for case in fx["cases"].as_array().unwrap() {
        let a = mat(&case["A"]).unwrap();
        let c = mat(&case["C"]).unwrap();
        let truth = mat(&case["X"]).unwrap();
        let n = a.nrows();
        let mut ws = LyapunovWorkspace::new(Dyn(n));
        let mut x = DMatrix::zeros(n, n);
        let rep = lyapunov(&mut ws, &a, &c, LyapunovForm::Standard, &mut x).expect("lyapunov");
        assert!(
            rep.residual < 1e-13,
            "{}: residual {:e}",
            case["name"],
            rep.residual
        );
        assert!(
            rel_diff(&x, &truth) < 1e-10,
            "{}: diff {:e}",
            case["name"],
            rel_diff(&x, &truth)
        );
    }
}

#[test]
fn fixed_40_equals_dyn_and_factor_reuse() {
    with_big_stack(|| {
        let mut rng = Rng::new(5);
        let a = stable(40, &mut rng);
        let c1 = sym(40, &mut rng);
        let c2 = sym(40, &mut rng);
        let mut wsd = LyapunovWorkspace::new(Dyn(40));
        let mut xd = DMatrix::zeros(40, 40);
        lyapunov(&mut wsd, &a, &c1, LyapunovForm::Transposed, &mut xd).unwrap();

        let af = Box::new(SMatrix::<f64, 40, 40>::from_column_slice(a.as_slice()));
        let c1f = Box::new(SMatrix::<f64, 40, 40>::from_column_slice(c1.as_slice()));
        let c2f = Box::new(SMatrix::<f64, 40, 40>::from_column_slice(c2.as_slice()));
        let mut wsf = Box::new(LyapunovWorkspace::<U40>::new(U40));
        let mut xf = Box::new(SMatrix::<f64, 40, 40>::zeros());
        let rep = lyapunov(&mut wsf, &af, &c1f, LyapunovForm::Transposed, &mut xf).unwrap();
        assert!(rep.residual < 1e-14);
        assert!(rel_diff(&DMatrix::from_column_slice(40, 40, xf.as_slice()), &xd) < 1e-13);
        // Second right-hand side with the stored factorisation, both forms.
        for form in [LyapunovForm::Standard, LyapunovForm::Transposed] {
            let rep2 = wsf.solve_factored(form, &c2f, &mut xf).unwrap();
            assert!(rep2.residual < 1e-14);
            let truth = kron_solve(&a, &c2, form);
            assert!(rel_diff(&DMatrix::from_column_slice(40, 40, xf.as_slice()), &truth) < 1e-11);
        }
    });
}

#[test]
fn singular_operator_and_bad_input_are_errors() {
    // Eigenvalues +1 and -1: lambda_1 + lambda_2 = 0.
    let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    let c = DMatrix::identity(2, 2);
    let mut ws = LyapunovWorkspace::new(Dyn(2));
    let mut x = DMatrix::zeros(2, 2);
    assert!(matches!(
        lyapunov(&mut ws, &a, &c, LyapunovForm::Standard, &mut x),
        Err(LinalgError::SingularLyapunovOperator { .. })
    ));
    let mut an = a.clone();
    an[(0, 1)] = f64::NAN;
    assert!(matches!(
        lyapunov(&mut ws, &an, &c, LyapunovForm::Standard, &mut x),
        Err(LinalgError::NonFinite { .. })
    ));
    let a = -DMatrix::<f64>::identity(2, 2);
    let mut cn = c.clone();
    cn[(1, 1)] = f64::INFINITY;
    assert!(matches!(
        lyapunov(&mut ws, &a, &cn, LyapunovForm::Standard, &mut x),
        Err(LinalgError::NonFinite { .. })
    ));
    let cu = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 0.0, 1.0]);
    assert!(matches!(
        lyapunov(&mut ws, &a, &cu, LyapunovForm::Standard, &mut x),
        Err(LinalgError::NotSymmetric { .. })
    ));
    let c3 = DMatrix::identity(3, 3);
    assert!(matches!(
        lyapunov(&mut ws, &a, &c3, LyapunovForm::Standard, &mut x),
        Err(LinalgError::DimensionMismatch { .. })
    ));
    // A solve before any factorisation is an error, not a panic.
    let mut fresh = LyapunovWorkspace::new(Dyn(2));
    assert!(fresh
        .solve_factored(LyapunovForm::Standard, &c, &mut x)
        .is_err());
}

/// The real Schur form of `a` in `ws`: U'U = I and U T U' = A to 10 n eps (backward stable),
/// T quasi-triangular (exact zeros below the subdiagonal, no two consecutive subdiagonal
/// entries). Returns T.
fn assert_real_schur_form<'a>(
    what: &str,
    a: &DMatrix<f64>,
    ws: &'a LyapunovWorkspace<Dyn>,
) -> &'a DMatrix<f64> {
    let n = a.nrows();
    let (u, t) = ws.schur();
    let eps = f64::EPSILON * n as f64;
    let orth = (u.transpose() * u - DMatrix::identity(n, n)).norm();
    assert!(orth < 10.0 * eps, "{what}: ||U'U - I|| = {orth:e}");
    let back = (u * t * u.transpose() - a).norm() / a.norm();
    assert!(
        back < 10.0 * eps,
        "{what}: ||U T U' - A|| / ||A|| = {back:e}"
    );
    for j in 0..n {
        for i in (j + 2)..n {
            assert_eq!(t[(i, j)], 0.0, "{what}: T[{i},{j}]");
        }
        if j + 2 < n {
            assert!(t[(j + 1, j)] == 0.0 || t[(j + 2, j + 1)] == 0.0, "{what}");
        }
    }
    t
}

/// The real Schur form behind every solve: `U` orthogonal, `U T U' = A`, `T` upper
/// quasi-triangular (1x1 and 2x2 blocks, no two consecutive subdiagonal entries), and its
/// eigenvalues' real parts those of nalgebra's independent eigenvalue routine.
#[test]
fn real_schur_form_invariants() {
    let mut rng = Rng::new(5);
    for &n in &[2usize, 5, 12, 40] {
        for trial in 0..3 {
            let a = rng.matrix(n, n, 1.0) * (1.0 + 10.0 * trial as f64);
            let mut ws = LyapunovWorkspace::new(Dyn(n));
            ws.factor(&a).unwrap();
            let t = assert_real_schur_form(&format!("n {n}"), &a, &ws);
            let mut ours = real_parts(t);
            let mut truth = real_parts(&a);
            ours.sort_by(|x, y| x.partial_cmp(y).unwrap());
            truth.sort_by(|x, y| x.partial_cmp(y).unwrap());
            let scale = a.norm();
            for (x, y) in ours.iter().zip(&truth) {
                assert!(
                    (x - y).abs() < 1e-10 * scale,
                    "n {n}: {ours:?} vs {truth:?}"
                );
            }
        }
    }
}

/// Defective matrices: A = Q J Q' with a Jordan block of size 2 to 4 (eigenvalue -20, unit
/// superdiagonal) among distinct eigenvalues and large couplings, Q orthogonal,
/// like the CAREX 1.6 closed loop whose triple eigenvalue -20 stalled the QR iteration for 900
/// sweeps: a Jordan block's computed subdiagonals stay above the local deflation threshold.
/// The factorisation must converge, backward stable, with the block's eigenvalues near -20.
/// The CAREX closed loop itself (`schur_stall_carex_1_6.json`) is the first case.
#[test]
fn real_schur_form_of_defective_matrices() {
    let stalled = mat(&load_json("controller/tests/data/schur_stall_carex_1_6.json")["A"]).unwrap();
    let n = stalled.nrows();
    let mut ws = LyapunovWorkspace::new(Dyn(n));
    ws.factor(&stalled)
        .expect("CAREX 1.6 closed loop: Schur form");
    assert_real_schur_form("CAREX 1.6 closed loop", &stalled, &ws);
    let mut rng = Rng::new(11);
    // Couplings as large as the conditioning of the other eigenvalues allows.
    for &(n, jordan, coupling) in &[
        (6usize, 2usize, 1e4),
        (10, 3, 1e3),
        (30, 3, 30.0),
        (30, 4, 30.0),
    ] {
        for _ in 0..4 {
            let mut j = DMatrix::zeros(n, n);
            for c in 0..n {
                j[(c, c)] = if c < jordan {
                    -20.0
                } else {
                    -50.0 * (c + 1) as f64
                };
                for r in 0..c {
                    j[(r, c)] = if c < jordan {
                        if r + 1 == c {
                            1.0
                        } else {
                            0.0
                        }
                    } else {
                        coupling * rng.sym(1.0)
                    };
                }
            }
            let q = rng.matrix(n, n, 1.0).qr().q();
            let a = &q * &j * q.transpose();
            let mut ws = LyapunovWorkspace::new(Dyn(n));
            ws.factor(&a)
                .unwrap_or_else(|e| panic!("n {n}, Jordan block {jordan}: {e}"));
            let t = assert_real_schur_form(&format!("n {n}, Jordan block {jordan}"), &a, &ws);
            // Real parts of the eigenvalues of T's diagonal blocks.
            let mut re = Vec::new();
            let mut k = 0;
            while k < n {
                if k + 1 < n && t[(k + 1, k)] != 0.0 {
                    let (p, q2) = (t[(k, k)], t[(k + 1, k + 1)]);
                    let disc = 0.25 * (p - q2) * (p - q2) + t[(k, k + 1)] * t[(k + 1, k)];
                    let h = 0.5 * (p + q2);
                    let r = disc.max(0.0).sqrt();
                    re.extend([h - r, h + r]);
                    k += 2;
                } else {
                    re.push(t[(k, k)]);
                    k += 1;
                }
            }
            // A Jordan block's eigenvalues move by about (eps ||A|| / its coupling)^(1/k); the
            // other eigenvalues are at least 80 away.
            let near = re.iter().filter(|&&x| (x + 20.0).abs() < 0.5).count();
            assert_eq!(near, jordan, "n {n}: {re:?}");
        }
    }
}
