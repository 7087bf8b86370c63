//! Riccati solver: CAREX benchmarks and scipy references, both solutions, warm = cold, errors.
mod linalg_common;
use controller::linalg::{Accuracy, CareOptions, CarePath, CareWorkspace, LinalgError, Weight};
use linalg_common::*;
use nalgebra::{DMatrix, DVector, Dyn, SMatrix, U20, U40, U80};

struct Sol {
    kp: DMatrix<f64>,
    km: DMatrix<f64>,
    rep: controller::linalg::CareReport,
}

fn solve_dyn(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<Sol, LinalgError> {
    let (n, m) = (a.nrows(), b.ncols());
    let mut ws = CareWorkspace::new(Dyn(n), Dyn(m), Dyn(2 * n))?;
    let rep = ws.solve_cold(a, b, Weight::dense(q)?, r, &CareOptions::default())?;
    Ok(Sol {
        kp: ws.stabilizing().clone(),
        km: ws.antistabilizing().clone(),
        rep,
    })
}

/// Independent relative residual (module-header definition), computed with plain nalgebra.
fn residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    k: &DMatrix<f64>,
) -> f64 {
    let s = b * r.clone().try_inverse().unwrap() * b.transpose();
    let res = a.transpose() * k + k * a - k * &s * k + q;
    res.norm() / (2.0 * (k * a).norm() + (k * &s * k).norm() + q.norm())
}

fn cond2(r: &DMatrix<f64>) -> f64 {
    let sv = r.clone().singular_values();
    sv.max() / sv.min()
}

fn s_of(b: &DMatrix<f64>, r: &DMatrix<f64>) -> DMatrix<f64> {
    b * r.clone().try_inverse().unwrap() * b.transpose()
}

/// All the properties both solutions must have.
fn check_properties(
    name: &str,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    sol: &Sol,
) {
    let rp = residual(a, b, q, r, &sol.kp);
    let rm = residual(a, b, q, r, &sol.km);
    // The residual itself cannot be evaluated better than cond(R) eps (S = B R^-1 B'): the
    // 1e-10 requirement holds for well-conditioned R, the nearly singular CAREX 2.2 R gets that.
    let tol = 1e-10f64.max(100.0 * cond2(r) * f64::EPSILON);
    assert!(
        sol.rep.stabilizing.unwrap().residual <= 1e-10
            && sol.rep.antistabilizing.unwrap().residual <= 1e-10,
        "{name}: reported residuals"
    );
    assert!(rp <= tol, "{name}: K+ residual {rp:e}");
    assert!(rm <= tol, "{name}: K- residual {rm:e}");
    assert!(
        (sol.rep.stabilizing.unwrap().residual - rp).abs() <= tol * 0.1 + 0.1 * rp,
        "{name}: reported K+ residual {:e} vs {rp:e}",
        sol.rep.stabilizing.unwrap().residual
    );
    assert!(
        (sol.rep.antistabilizing.unwrap().residual - rm).abs() <= tol * 0.1 + 0.1 * rm,
        "{name}: reported K- residual {:e} vs {rm:e}",
        sol.rep.antistabilizing.unwrap().residual
    );
    // Symmetric.
    assert!(
        rel_diff(&sol.kp, &sol.kp.transpose()) < 1e-14,
        "{name}: K+ symmetric"
    );
    assert!(
        rel_diff(&sol.km, &sol.km.transpose()) < 1e-14,
        "{name}: K- symmetric"
    );
    // K+ - K- positive definite.
    assert!(
        (&sol.kp - &sol.km).cholesky().is_some(),
        "{name}: K+ - K- not positive definite"
    );
    // Spectra of the closed loops.
    let s = s_of(b, r);
    let fp = a - &s * &sol.kp;
    let fm = a - &s * &sol.km;
    let mp = real_parts(&fp)
        .into_iter()
        .fold(f64::NEG_INFINITY, f64::max);
    let mm = real_parts(&fm).into_iter().fold(f64::INFINITY, f64::min);
    assert!(
        mp < 0.0,
        "{name}: A - S K+ has eigenvalue with real part {mp:e}"
    );
    assert!(
        mm > 0.0,
        "{name}: A - S K- has eigenvalue with real part {mm:e}"
    );
    // E identity: E = (K+ - K-)^-1 solves (A - S K+) E + E (A - S K+)' = -S.
    let e = (&sol.kp - &sol.km).try_inverse().unwrap();
    let lres = &fp * &e + &e * fp.transpose() + &s;
    let lrel = lres.norm() / (2.0 * fp.norm() * e.norm() + s.norm());
    assert!(lrel < 1e-9, "{name}: E identity residual {lrel:e}");
}

#[test]
fn carex_and_scipy_fixtures() {
    let fx = load_json("controller/tests/data/care_fixtures.json");
    let mut solved = 0;
    for case in fx["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let a = mat(&case["A"]).unwrap();
        let b = mat(&case["B"]).unwrap();
        let q = mat(&case["Q"]).unwrap();
        let r = mat(&case["R"]).unwrap();
        let kp_ref = mat(&case["Kp"]).unwrap();
        let km_ref = mat(&case["Km"]);
        let result = solve_dyn(&a, &b, &q, &r);
        let Some(km_ref) = km_ref else {
            // No anti-stabilising solution: K+ all the same (scipy's), K- reported absent.
            let sol = result.unwrap_or_else(|e| panic!("{name}: no K+: {e}"));
            assert!(
                sol.rep.antistabilizing.is_none() && sol.rep.antistabilizing_error.is_some(),
                "{name}: K- should be reported absent, got {:?}",
                sol.rep
            );
            let dp = rel_diff(&sol.kp, &kp_ref);
            assert!(dp < 1e-8, "{name}: K+ differs from scipy by {dp:e}");
            continue;
        };
        let sol = result.unwrap_or_else(|e| panic!("{name}: {e}"));
        check_properties(name, &a, &b, &q, &r, &sol);
        // Agreement with scipy (which solves the stabilising problem by a Schur method).
        let tol = 1e-8f64.max(1e3 * cond2(&r) * f64::EPSILON);
        let dp = rel_diff(&sol.kp, &kp_ref);
        assert!(dp < tol, "{name}: K+ differs from scipy by {dp:e}");
        if case["scipy_residual_Km"].as_f64().unwrap() < 1e-12 {
            let dm = rel_diff(&sol.km, &km_ref);
            assert!(dm < tol, "{name}: K- differs from scipy by {dm:e}");
        }
        println!(
            "{name:24} n={:2} sign its {:2} newton {}/{} res+ {:.1e} res- {:.1e} vs scipy {dp:.1e}",
            a.nrows(),
            sol.rep.sign_iterations,
            sol.rep.stabilizing.unwrap().iterations,
            sol.rep.antistabilizing.unwrap().iterations,
            sol.rep.stabilizing.unwrap().residual,
            sol.rep.antistabilizing.unwrap().residual
        );
        solved += 1;
    }
    assert!(solved >= 12);
}

#[test]
fn double_integrator_closed_form() {
    // A = [[0, 1], [0, 0]], B = [0; 1], Q = I, R = 1:
    // K+ = [[sqrt3, 1], [1, sqrt3]], K- = -[[sqrt3, -1], [-1, sqrt3]].
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let q = DMatrix::identity(2, 2);
    let r = DMatrix::identity(1, 1);
    let s3 = 3f64.sqrt();
    let sol = solve_dyn(&a, &b, &q, &r).unwrap();
    let kp = DMatrix::from_row_slice(2, 2, &[s3, 1.0, 1.0, s3]);
    let km = DMatrix::from_row_slice(2, 2, &[-s3, 1.0, 1.0, -s3]);
    assert!(rel_diff(&sol.kp, &kp) < 1e-14, "{}", sol.kp);
    assert!(rel_diff(&sol.km, &km) < 1e-14, "{}", sol.km);
    check_properties("double integrator", &a, &b, &q, &r, &sol);
}

#[test]
fn badly_scaled_state_transformation_identity() {
    // x -> T x, T = diag(10^k): K_s = T^-1 K T^-1 exactly (CAREX 4.x-style poor scaling).
    let fx = load_json("controller/tests/data/care_fixtures.json");
    let case = fx["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "carex_1_4")
        .unwrap();
    let (a, b, q, r) = (
        mat(&case["A"]).unwrap(),
        mat(&case["B"]).unwrap(),
        mat(&case["Q"]).unwrap(),
        mat(&case["R"]).unwrap(),
    );
    let base = solve_dyn(&a, &b, &q, &r).unwrap();
    for &span in &[1.0, 3.0] {
        let n = a.nrows();
        let t = DMatrix::from_diagonal(&nalgebra::DVector::from_fn(n, |i, _| {
            10f64.powf(span * (2.0 * i as f64 / (n - 1) as f64 - 1.0))
        }));
        let ti = t.clone().try_inverse().unwrap();
        let (as_, bs, qs) = (&t * &a * &ti, &t * &b, &ti * &q * &ti);
        let sol = solve_dyn(&as_, &bs, &qs, &r).unwrap();
        let kp_truth = &ti * &base.kp * &ti;
        let km_truth = &ti * &base.km * &ti;
        // Compare in the original coordinates, where the entries are O(1).
        let dp = rel_diff(&(&t * &sol.kp * &t), &base.kp);
        let dm = rel_diff(&(&t * &sol.km * &t), &base.km);
        assert!(
            dp < 1e-8 && dm < 1e-8,
            "span 10^{span}: dp {dp:e} dm {dm:e}"
        );
        let _ = (kp_truth, km_truth);
        check_properties("scaled carex 1.4", &as_, &bs, &qs, &r, &sol);
    }
}

#[test]
fn warm_path_equals_cold_path_on_a_robot_like_trajectory() {
    with_big_stack(|| {
        let mut rng = Rng::new(2024);
        let (a0, b0, q, r) = robot_like(20, &mut rng);
        let da = rng.matrix(40, 40, 1.0);
        let db = rng.matrix(40, 20, 1.0);
        let opts = CareOptions::default();
        let mut warm = Box::new(CareWorkspace::<U40, U20, U80>::new(U40, U20, U80).unwrap());
        let mut cold = Box::new(CareWorkspace::<U40, U20, U80>::new(U40, U20, U80).unwrap());
        let to_f =
            |m: &DMatrix<f64>| Box::new(SMatrix::<f64, 40, 40>::from_column_slice(m.as_slice()));
        let to_fb =
            |m: &DMatrix<f64>| Box::new(SMatrix::<f64, 40, 20>::from_column_slice(m.as_slice()));
        let qf = to_f(&q);
        let rf = Box::new(SMatrix::<f64, 20, 20>::from_column_slice(r.as_slice()));
        let mut warm_steps = 0;
        for step in 0..30 {
            // Structured drift of the SDC: A changes only in its lower-right block, B in its lower block.
            let t = step as f64 * 1e-3;
            let mut a = a0.clone();
            let mut b = b0.clone();
            for i in 20..40 {
                for j in 20..40 {
                    a[(i, j)] += 0.05 * t * da[(i, j)];
                }
                for j in 0..20 {
                    b[(i, j)] *= 1.0 + 0.05 * t * db[(i, j)];
                }
            }
            let (af, bf) = (to_f(&a), to_fb(&b));
            let rw = warm
                .solve_warm(&af, &bf, Weight::dense(&qf).unwrap(), &rf, &opts)
                .expect("warm");
            let rc = cold
                .solve_cold(&af, &bf, Weight::dense(&qf).unwrap(), &rf, &opts)
                .expect("cold");
            if step == 0 {
                assert_eq!(rw.path, CarePath::Cold, "no stored solution yet");
            } else {
                assert_eq!(rw.path, CarePath::Warm, "step {step}: {rw:?}");
                assert!(rw.fallback.is_none());
                warm_steps += 1;
            }
            let kpw = DMatrix::from_column_slice(40, 40, warm.stabilizing().as_slice());
            let kmw = DMatrix::from_column_slice(40, 40, warm.antistabilizing().as_slice());
            let kpc = DMatrix::from_column_slice(40, 40, cold.stabilizing().as_slice());
            let kmc = DMatrix::from_column_slice(40, 40, cold.antistabilizing().as_slice());
            assert!(
                rel_diff(&kpw, &kpc) < 1e-10,
                "step {step}: K+ warm vs cold {:e}",
                rel_diff(&kpw, &kpc)
            );
            assert!(
                rel_diff(&kmw, &kmc) < 1e-10,
                "step {step}: K- warm vs cold {:e}",
                rel_diff(&kmw, &kmc)
            );
            assert!(rw.max_residual() <= 1e-10 && rc.max_residual() <= 1e-10);
            if step % 10 == 0 {
                check_properties(
                    "robot warm",
                    &a,
                    &b,
                    &q,
                    &r,
                    &Sol {
                        kp: kpw,
                        km: kmw,
                        rep: rw,
                    },
                );
            }
        }
        assert_eq!(warm_steps, 29);
    });
}

#[test]
fn warm_path_falls_back_when_the_problem_jumps() {
    let mut rng = Rng::new(77);
    let (a, b, q, r) = robot_like(4, &mut rng);
    let opts = CareOptions::default();
    let mut ws = CareWorkspace::new(Dyn(8), Dyn(4), Dyn(16)).unwrap();
    ws.solve_warm(&a, &b, Weight::dense(&q).unwrap(), &r, &opts)
        .unwrap();
    // A completely different problem: the previous solutions are useless as a start.
    let (a2, b2, q2, r2) = robot_like(4, &mut rng);
    let q2 = q2 * 100.0;
    let rep = ws
        .solve_warm(&a2, &b2, Weight::dense(&q2).unwrap(), &r2, &opts)
        .unwrap();
    assert_eq!(rep.path, CarePath::Cold);
    assert!(rep.fallback.is_some(), "{rep:?}");
    let sol = Sol {
        kp: ws.stabilizing().clone(),
        km: ws.antistabilizing().clone(),
        rep,
    };
    check_properties("after fallback", &a2, &b2, &q2, &r2, &sol);
    // Small perturbation: the warm path is taken again.
    let a3 = &a2 * (1.0 + 1e-5);
    let rep = ws
        .solve_warm(&a3, &b2, Weight::dense(&q2).unwrap(), &r2, &opts)
        .unwrap();
    assert_eq!(rep.path, CarePath::Warm);
    assert!(rep.max_residual() <= 1e-10);
}

#[test]
fn fixed_size_equals_dyn() {
    with_big_stack(|| {
        let mut rng = Rng::new(31);
        let (a, b, q, r) = robot_like(20, &mut rng);
        let d = solve_dyn(&a, &b, &q, &r).unwrap();
        let mut ws = Box::new(CareWorkspace::<U40, U20, U80>::new(U40, U20, U80).unwrap());
        let af = Box::new(SMatrix::<f64, 40, 40>::from_column_slice(a.as_slice()));
        let bf = Box::new(SMatrix::<f64, 40, 20>::from_column_slice(b.as_slice()));
        let qf = Box::new(SMatrix::<f64, 40, 40>::from_column_slice(q.as_slice()));
        let rf = Box::new(SMatrix::<f64, 20, 20>::from_column_slice(r.as_slice()));
        let rep = ws
            .solve_cold(
                &af,
                &bf,
                Weight::dense(&qf).unwrap(),
                &rf,
                &CareOptions::default(),
            )
            .unwrap();
        assert!(rep.max_residual() <= 1e-10);
        let kp = DMatrix::from_column_slice(40, 40, ws.stabilizing().as_slice());
        let km = DMatrix::from_column_slice(40, 40, ws.antistabilizing().as_slice());
        assert!(rel_diff(&kp, &d.kp) < 1e-12 && rel_diff(&km, &d.km) < 1e-12);
        check_properties("robot fixed", &a, &b, &q, &r, &Sol { kp, km, rep });
    });
}

#[test]
fn errors_not_panics() {
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let q = DMatrix::identity(2, 2);
    let r = DMatrix::identity(1, 1);
    let opts = CareOptions::default();
    let mut ws = CareWorkspace::new(Dyn(2), Dyn(1), Dyn(4)).unwrap();
    ws.solve_cold(&a, &b, Weight::dense(&q).unwrap(), &r, &opts)
        .unwrap();
    for (i, j) in [(0, 0), (1, 0)] {
        for bad in [f64::NAN, f64::INFINITY] {
            let mut an = a.clone();
            an[(i, j)] = bad;
            assert!(matches!(
                ws.solve_warm(&an, &b, Weight::dense(&q).unwrap(), &r, &opts),
                Err(LinalgError::NonFinite { .. })
            ));
            let mut bn = b.clone();
            bn[(i, 0)] = bad;
            assert!(matches!(
                ws.solve_warm(&a, &bn, Weight::dense(&q).unwrap(), &r, &opts),
                Err(LinalgError::NonFinite { .. })
            ));
            let mut qn = q.clone();
            qn[(i, j)] = bad;
            assert!(matches!(
                Weight::dense(&qn),
                Err(LinalgError::NonFinite { .. })
            ));
        }
    }
    let rn = DMatrix::from_element(1, 1, f64::NAN);
    assert!(matches!(
        ws.solve_cold(&a, &b, Weight::dense(&q).unwrap(), &rn, &opts),
        Err(LinalgError::NonFinite { .. })
    ));
    // R not positive definite.
    let rneg = -DMatrix::<f64>::identity(1, 1);
    assert!(matches!(
        ws.solve_cold(&a, &b, Weight::dense(&q).unwrap(), &rneg, &opts),
        Err(LinalgError::NotPositiveDefinite { .. })
    ));
    // Q not symmetric.
    let qu = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]);
    assert!(matches!(
        Weight::dense(&qu),
        Err(LinalgError::NotSymmetric { .. })
    ));
    // The workspace keeps the checks of the last accepted R (bit for bit): good weights solve
    // again after the rejected ones, and a bad R right after them is still rejected.
    assert!(ws
        .solve_cold(&a, &b, Weight::dense(&q).unwrap(), &r, &opts)
        .is_ok());
    assert!(ws
        .solve_warm(&a, &b, Weight::dense(&q).unwrap(), &r, &opts)
        .is_ok());
    assert!(matches!(
        ws.solve_warm(&a, &b, Weight::dense(&q).unwrap(), &rneg, &opts),
        Err(LinalgError::NotPositiveDefinite { .. })
    ));
    let mut q_nan = q.clone();
    q_nan[(1, 1)] = f64::NAN;
    assert!(matches!(
        Weight::dense(&q_nan),
        Err(LinalgError::NonFinite { .. })
    ));
    // Q is checked once, where its Weight is made; a diagonal is checked for finite, >= 0
    // entries and the error names the first that is not.
    let d = DVector::from_vec(vec![1.0, 2.0]);
    for (bad, index) in [(-1.0, 0), (f64::NAN, 1)] {
        let mut dn = d.clone();
        dn[index] = bad;
        match Weight::diagonal(&dn) {
            Err(LinalgError::NotPositiveDefinite { index: i, .. }) => assert_eq!(i, index),
            Err(LinalgError::NonFinite { .. }) => assert!(bad.is_nan()),
            other => panic!("diagonal {dn:?}: {:?}", other.map(|w| w.dim())),
        }
    }
    // A weight of the wrong size is refused by the call.
    let q3 = DMatrix::<f64>::identity(3, 3);
    assert!(matches!(
        ws.solve_warm(&a, &b, Weight::dense(&q3).unwrap(), &r, &opts),
        Err(LinalgError::DimensionMismatch { .. })
    ));
    // Wrong shapes.
    assert!(matches!(
        ws.solve_cold(
            &a,
            &DMatrix::zeros(3, 1),
            Weight::dense(&q).unwrap(),
            &r,
            &opts
        ),
        Err(LinalgError::DimensionMismatch { .. })
    ));
    assert!(CareWorkspace::new(Dyn(2), Dyn(1), Dyn(3)).is_err());
    // No stabilising solution: B = 0 with an unstable A (not stabilisable).
    let au = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 2.0]);
    let bz = DMatrix::zeros(2, 1);
    let e = ws
        .solve_cold(&au, &bz, Weight::dense(&q).unwrap(), &r, &opts)
        .unwrap_err();
    assert!(
        matches!(
            e,
            LinalgError::NoStabilizingSolution { .. }
                | LinalgError::NoAntiStabilizingSolution { .. }
                | LinalgError::NoConvergence { .. }
        ),
        "{e:?}"
    );
    // Hamiltonian eigenvalues on the imaginary axis: A = [[0, 1], [-1, 0]], Q = 0, B = 0.
    let ar = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0]);
    let e = ws
        .solve_cold(
            &ar,
            &bz,
            Weight::dense(&DMatrix::zeros(2, 2)).unwrap(),
            &r,
            &opts,
        )
        .unwrap_err();
    println!("imaginary-axis Hamiltonian: {e}");
    // After an error the workspace holds no solution; the next warm call runs cold.
    assert!(!ws.has_solution());
    let rep = ws
        .solve_warm(&a, &b, Weight::dense(&q).unwrap(), &r, &opts)
        .unwrap();
    assert_eq!(rep.path, CarePath::Cold);
    assert!(rep.fallback.is_none());
}

/// The SDC-structured residual and closed loop (`A = [[0, I], [0, A22]]`, `B = [0; B2]`, used
/// whenever the data has that exact structure) against the generic dense path: the same problem
/// with the sign of the first state flipped (`x' = P x`, so `A' = P A P` has `-1` in its identity
/// block and runs the generic path) has `K' = P K P`; and the structured residual of a perturbed
/// `K` equals the independent dense residual.
#[test]
fn structured_residual_equals_generic() {
    with_big_stack(|| {
        let mut rng = Rng::new(4242);
        let (a, b, q, r) = robot_like(20, &mut rng);
        let mut p = DMatrix::<f64>::identity(40, 40);
        p[(0, 0)] = -1.0;
        let (a2, b2, q2) = (&p * &a * &p, &p * &b, &p * &q * &p);
        let f =
            |m: &DMatrix<f64>| Box::new(SMatrix::<f64, 40, 40>::from_column_slice(m.as_slice()));
        let fb =
            |m: &DMatrix<f64>| Box::new(SMatrix::<f64, 40, 20>::from_column_slice(m.as_slice()));
        let rf = Box::new(SMatrix::<f64, 20, 20>::from_column_slice(r.as_slice()));
        let opts = CareOptions::default();
        let mut ws = Box::new(CareWorkspace::<U40, U20, U80>::new(U40, U20, U80).unwrap());
        let mut ws2 = Box::new(CareWorkspace::<U40, U20, U80>::new(U40, U20, U80).unwrap());
        let rep = ws
            .solve_cold(&f(&a), &fb(&b), Weight::dense(&f(&q)).unwrap(), &rf, &opts)
            .unwrap();
        let rep2 = ws2
            .solve_cold(
                &f(&a2),
                &fb(&b2),
                Weight::dense(&f(&q2)).unwrap(),
                &rf,
                &opts,
            )
            .unwrap();
        assert!(rep.max_residual() <= 1e-10 && rep2.max_residual() <= 1e-10);
        for (k, k2) in [
            (ws.stabilizing(), ws2.stabilizing()),
            (ws.antistabilizing(), ws2.antistabilizing()),
        ] {
            let k = DMatrix::from_column_slice(40, 40, k.as_slice());
            let k2 = DMatrix::from_column_slice(40, 40, k2.as_slice());
            let d = rel_diff(&(&p * &k * &p), &k2);
            assert!(d < 1e-10, "structured vs generic K: {d:e}");
        }
        // Residual of a perturbed K: structured (A has the structure) vs independent dense.
        let kp = DMatrix::from_column_slice(40, 40, ws.stabilizing().as_slice());
        let e = rng.matrix(40, 40, 1.0);
        let kpert = &kp + (&e + e.transpose()) * (1e-4 * kp.norm() / e.norm());
        let r1 = ws
            .relative_residual(&f(&a), Weight::dense(&f(&q)).unwrap(), &f(&kpert))
            .unwrap();
        let r0 = residual(&a, &b, &q, &r, &kpert);
        assert!(r0 > 1e-8, "perturbation too small: {r0:e}");
        assert!(
            (r1 - r0).abs() <= 1e-10 * r0,
            "structured {r1:e} vs dense {r0:e}"
        );
        // Same for the generic path (flipped problem).
        let r2 = ws2
            .relative_residual(
                &f(&a2),
                Weight::dense(&f(&q2)).unwrap(),
                &f(&(&p * &kpert * &p)),
            )
            .unwrap();
        assert!(
            (r2 - r0).abs() <= 1e-10 * r0,
            "generic {r2:e} vs dense {r0:e}"
        );
    });
}

/// The warm start extrapolates through the refined solutions by their ages. With Q = a(s) Q0
/// and R = a(s) R0 the solutions are exactly a(s) K0, so for a cubic a(s) the extrapolated
/// start is the solution to rounding once four refined solutions are stored: the calls then take
/// no iteration but every fourth (which renews the nodes), and the skipped calls leave gaps
/// between the nodes that the extrapolation accounts for.
#[test]
fn warm_start_extrapolation_is_exact_for_a_polynomial_path() {
    let mut rng = Rng::new(99);
    let (a, b, q0, r0) = robot_like(4, &mut rng);
    let opts = CareOptions {
        extrapolation_order: 3,
        ..CareOptions::default()
    };
    let mut ws = CareWorkspace::new(Dyn(8), Dyn(4), Dyn(16)).unwrap();
    let alpha = |s: f64| 1.0 + 2e-3 * s + 1e-4 * s * s - 2e-6 * s * s * s;
    let (mut skipped, mut exact_starts) = (0, 0);
    for step in 0..60 {
        let al = alpha(step as f64);
        let (q, r) = (&q0 * al, &r0 * al);
        let rep = ws
            .solve_warm_antistabilizing(&a, &b, Weight::dense(&q).unwrap(), &r, &opts)
            .unwrap();
        let one = rep.antistabilizing.unwrap();
        assert!(one.residual <= opts.accept, "step {step}: {rep:?}");
        if step >= 6 {
            assert_eq!(rep.path, CarePath::Warm, "step {step}: {rep:?}");
            if one.iterations == 0 {
                skipped += 1;
            }
            if one.start_residual < 1e-13 {
                exact_starts += 1;
            }
        }
    }
    // Of the 54 calls after the first refined solutions all start exact, and three in four
    // skip the iteration.
    assert!(exact_starts == 54, "exact starts {exact_starts} of 54");
    assert!(skipped >= 39, "calls without iteration {skipped} of 54");
}

/// A call reports exactly the solutions it computed: a cold call both, a single-solution warm
/// call only its own (the other is `None`, not a NaN placeholder), each residual the
/// independent one of the stored matrix, and `max_residual` that of the computed ones. The
/// double integrator with Q = I, R = 1 has K+ = [[sqrt 3, 1], [1, sqrt 3]] (analytic).
#[test]
fn a_report_holds_exactly_the_solutions_the_call_computed() {
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let q = DMatrix::identity(2, 2);
    let r = DMatrix::identity(1, 1);
    let opts = CareOptions::default();
    let mut ws = CareWorkspace::new(Dyn(2), Dyn(1), Dyn(4)).unwrap();
    // A warm call with nothing stored runs the cold method without a fallback.
    let cold = ws
        .solve_warm_antistabilizing(&a, &b, Weight::dense(&q).unwrap(), &r, &opts)
        .unwrap();
    assert_eq!(cold.path, CarePath::Cold);
    assert!(cold.fallback.is_none(), "{cold:?}");
    let (p, m) = (cold.stabilizing.unwrap(), cold.antistabilizing.unwrap());
    assert_eq!(cold.max_residual(), p.residual.max(m.residual));
    let s3 = 3.0f64.sqrt();
    let kp_true = DMatrix::from_row_slice(2, 2, &[s3, 1.0, 1.0, s3]);
    assert!(rel_diff(ws.stabilizing(), &kp_true) < 1e-13);
    // The same data again: warm, K- only.
    let warm = ws
        .solve_warm_antistabilizing(&a, &b, Weight::dense(&q).unwrap(), &r, &opts)
        .unwrap();
    assert_eq!(warm.path, CarePath::Warm);
    assert!(warm.stabilizing.is_none(), "{warm:?}");
    let m = warm.antistabilizing.unwrap();
    assert_eq!(warm.max_residual(), m.residual);
    let km = ws.antistabilizing().clone();
    assert!(residual(&a, &b, &q, &r, &km) <= 1e-12);
    assert!(m.closed_loop_real_part > 0.0, "{m:?}");
    assert!(ws.current_closed_loop_minus().is_some());
    // K+ only.
    let warm = ws
        .solve_warm_stabilizing(&a, &b, Weight::dense(&q).unwrap(), &r, &opts)
        .unwrap();
    assert!(warm.antistabilizing.is_none(), "{warm:?}");
    let p = warm.stabilizing.unwrap();
    assert!(p.closed_loop_real_part < 0.0, "{p:?}");
    assert!(rel_diff(ws.stabilizing(), &kp_true) < 1e-13);
    assert!(ws.current_closed_loop_plus().is_some());
    // After `invalidate` no stored solution is offered.
    ws.invalidate();
    assert!(!ws.has_solution());
    assert!(ws.current_closed_loop_minus().is_none());
}

/// Largest real part of the spectrum of `m` (nalgebra's Schur form, independent of the solver's).
fn max_real_eig(m: &DMatrix<f64>) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .fold(f64::NEG_INFINITY, |x, e| x.max(e.re))
}

/// The BB01AD / CAREX examples (Abels & Benner, SLICOT Working Note 1999-14) with their
/// default parameters that the cold solve used to reject: `(name, A, B, Q, R, exact K+)`.
#[allow(clippy::type_complexity)]
fn carex_hard() -> Vec<(
    &'static str,
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    Option<DMatrix<f64>>,
)> {
    let m = |r: usize, c: usize, v: &[f64]| DMatrix::from_row_slice(r, c, v);
    let mut out = Vec::new();
    // 1.2: Laub 1979 Ex. 2; (A, B) has the uncontrollable mode -0.5, so no K-.
    let q12 = m(2, 2, &[9.0, 6.0, 6.0, 4.0]);
    out.push((
        "carex_1_2",
        m(2, 2, &[4.0, 3.0, -4.5, -3.5]),
        m(2, 1, &[1.0, -1.0]),
        q12.clone(),
        m(1, 1, &[1.0]),
        Some(q12 * (1.0 + 2f64.sqrt())),
    ));
    // 1.6: the committed fixture (BB01106.dat), Q = C'C, R = I.
    let fx = load_json("controller/tests/data/care_fixtures.json");
    let c16 = fx["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "carex_1_6")
        .unwrap();
    let get = |k: &str| mat(&c16[k]).unwrap();
    out.push(("carex_1_6", get("A"), get("B"), get("Q"), get("R"), None));
    // 2.1: Kenney, Laub & Wette 1989 Ex. 1, eps = 1e-6; the mode -2 is uncontrollable.
    let d = 1e-6f64;
    let (dd, s) = (d * d, (1.0 + d * d).sqrt());
    let s2 = 2.0 + s;
    out.push((
        "carex_2_1",
        m(2, 2, &[1.0, 0.0, 0.0, -2.0]),
        m(2, 1, &[d, 0.0]),
        m(2, 2, &[1.0, 1.0, 1.0, 1.0]),
        m(1, 1, &[1.0]),
        Some(m(
            2,
            2,
            &[
                (1.0 + s) / dd,
                1.0 / s2,
                1.0 / s2,
                (1.0 - dd / (s2 * s2)) / 4.0,
            ],
        )),
    ));
    // 2.4: A = [d+1 1; 1 d+1], B = R = I, Q = d^2 I, d = 1e-7 (ill conditioned as d -> 0).
    let d = 1e-7f64;
    let d1 = d + 1.0;
    let x1 = (2.0 * d1 + (2.0 * d1 * d1 + 2.0).sqrt() + 2f64.sqrt() * d) / 2.0;
    let x2 = x1 / (x1 - d1);
    out.push((
        "carex_2_4",
        m(2, 2, &[d1, 1.0, 1.0, d1]),
        DMatrix::identity(2, 2),
        DMatrix::identity(2, 2) * (d * d),
        DMatrix::identity(2, 2),
        Some(m(2, 2, &[x1, x2, x2, x1])),
    ));
    // 4.3: string of l = 30 masses, mu = 4, delta = 4, kappa = 1; n = 60, m = 2, Q = I, R = I.
    let (l, mu, delta, kappa) = (30usize, 4.0, 4.0, 1.0);
    let n = 2 * l;
    let mut a = DMatrix::zeros(n, n);
    for i in 0..l {
        a[(i, l + i)] = 1.0;
        let diag = if i == 0 || i == l - 1 { 1.0 } else { 2.0 };
        a[(l + i, i)] = -kappa * diag / mu;
        if i + 1 < l {
            a[(l + i, i + 1)] = kappa / mu;
            a[(l + i + 1, i)] = kappa / mu;
        }
        a[(l + i, l + i)] = -delta / mu;
    }
    let mut b = DMatrix::zeros(n, 2);
    b[(l, 0)] = 1.0 / mu;
    b[(n - 1, 1)] = -1.0 / mu;
    out.push((
        "carex_4_3",
        a,
        b,
        DMatrix::identity(n, n),
        DMatrix::identity(2, 2),
        None,
    ));
    out
}

/// The stabilising solution is returned whenever it exists: the relative residual (independent
/// nalgebra evaluation) at most 1e-10, the exact X of BB01AD where it is known, A - S K+
/// Hurwitz (nalgebra's eigenvalues); K- either a certified anti-stabilising solution or
/// reported absent with its reason.
#[test]
fn carex_stabilizing_solution_whenever_it_exists() {
    for (name, a, b, q, r, exact) in carex_hard() {
        let sol = solve_dyn(&a, &b, &q, &r).unwrap_or_else(|e| panic!("{name}: no K+: {e}"));
        let plus = sol.rep.stabilizing.unwrap();
        let rp = residual(&a, &b, &q, &r, &sol.kp);
        assert!(rp <= 1e-10, "{name}: residual of K+ {rp:e}");
        assert!(
            (plus.residual - rp).abs() <= 0.1 * rp + 1e-15,
            "{name}: reported residual {:e} vs {rp:e}",
            plus.residual
        );
        if let Some(x) = exact {
            let e = rel_diff(&sol.kp, &x);
            assert!(e <= 1e-8, "{name}: K+ differs from the exact X by {e:e}");
        }
        let s = s_of(&b, &r);
        let xp = max_real_eig(&(&a - &s * &sol.kp));
        assert!(xp < 0.0, "{name}: A - S K+ has an eigenvalue at {xp:e}");
        match (sol.rep.antistabilizing, sol.rep.antistabilizing_error) {
            (Some(minus), None) => {
                let rm = residual(&a, &b, &q, &r, &sol.km);
                assert!(
                    rm <= 1e-8 && minus.residual <= 1e-8,
                    "{name}: K- residual {rm:e}"
                );
                let eigs = (&a - &s * &sol.km).complex_eigenvalues();
                let xm = eigs.iter().fold(f64::INFINITY, |x, e| x.min(e.re));
                assert!(xm > 0.0, "{name}: A - S K- has an eigenvalue at {xm:e}");
            }
            (None, Some(e)) => println!("{name}: K- absent: {e}"),
            other => panic!("{name}: K- neither returned nor reported absent: {other:?}"),
        }
        println!(
            "{name:10} n={:2} res+ {rp:.1e} accuracy {:?}",
            a.nrows(),
            plus.accuracy
        );
    }
}

/// 1.2 and 2.1 have an uncontrollable stable mode, so -A is not stabilisable and K- cannot
/// exist: it must be reported absent with the no-anti-stabilising-solution reason.
#[test]
fn missing_antistabilizing_solution_is_reported_with_its_reason() {
    for (name, a, b, q, r, _) in carex_hard().into_iter().take(3) {
        if name == "carex_1_6" {
            continue;
        }
        let sol = solve_dyn(&a, &b, &q, &r).unwrap();
        assert!(sol.rep.antistabilizing.is_none(), "{name}");
        assert!(
            matches!(
                sol.rep.antistabilizing_error,
                Some(LinalgError::NoAntiStabilizingSolution { .. })
            ),
            "{name}: {:?}",
            sol.rep.antistabilizing_error
        );
        // The finite-time law's solve (K- alone) gets the absence as its error.
        let (n, m) = (a.nrows(), b.ncols());
        let mut ws = CareWorkspace::new(Dyn(n), Dyn(m), Dyn(2 * n)).unwrap();
        let e = ws.solve_warm_antistabilizing(
            &a,
            &b,
            Weight::dense(&q).unwrap(),
            &r,
            &CareOptions::default(),
        );
        assert!(
            matches!(e, Err(LinalgError::NoAntiStabilizingSolution { .. })),
            "{name}: {e:?}"
        );
        // K+ alone is delivered, repeatedly (the warm start is dropped, each call is cold).
        for _ in 0..2 {
            let rep = ws
                .solve_warm_stabilizing(
                    &a,
                    &b,
                    Weight::dense(&q).unwrap(),
                    &r,
                    &CareOptions::default(),
                )
                .unwrap();
            assert_eq!(rep.path, CarePath::Cold, "{name}");
            assert!(
                residual(&a, &b, &q, &r, ws.stabilizing()) <= 1e-10,
                "{name}"
            );
        }
    }
}

/// The acceptance level: with `accept` tighter than the refinement reaches, the solution comes
/// back flagged `Accepted` with its achieved residual (<= `usable`); with `usable` tighter still,
/// the solve is an error.
#[test]
fn acceptance_level_returns_a_flagged_solution_or_an_error() {
    let (_, a, b, q, r, _) = carex_hard().swap_remove(0);
    let strict = CareOptions {
        tol: 0.0,
        accept: 0.0,
        max_newton: 2,
        ..CareOptions::default()
    };
    let mut ws = CareWorkspace::new(Dyn(2), Dyn(1), Dyn(4)).unwrap();
    let rep = ws
        .solve_cold(&a, &b, Weight::dense(&q).unwrap(), &r, &strict)
        .unwrap();
    let plus = rep.stabilizing.unwrap();
    assert_eq!(plus.accuracy, Accuracy::Accepted);
    let rp = residual(&a, &b, &q, &r, ws.stabilizing());
    assert!(plus.residual > 0.0 && plus.residual <= strict.usable);
    assert!((plus.residual - rp).abs() <= 0.1 * rp + 1e-16);
    // The default options converge on the same problem.
    let rep = ws
        .solve_cold(
            &a,
            &b,
            Weight::dense(&q).unwrap(),
            &r,
            &CareOptions::default(),
        )
        .unwrap();
    assert_eq!(rep.stabilizing.unwrap().accuracy, Accuracy::Converged);
    let stricter = CareOptions {
        usable: 0.0,
        ..strict
    };
    let e = ws.solve_cold(&a, &b, Weight::dense(&q).unwrap(), &r, &stricter);
    assert!(matches!(e, Err(LinalgError::NoConvergence { .. })), "{e:?}");
}

/// The bits of a matrix, for exact comparisons.
fn bits(m: &DMatrix<f64>) -> Vec<u64> {
    m.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn diagonal_weight_solves_bit_for_bit_as_its_dense_matrix() {
    // The flight path passes Q as its diagonal (no dense copy): every figure of the solve must
    // be the dense matrix's, bit for bit (cold, warm, single-branch warm; the SDC structure of
    // robot_like and a general A; n = 2 mod 4 and 0 mod 4, where the Frobenius norm's partial
    // sums fall differently).
    let mut rng = Rng::new(0x5eed);
    for m in [1, 2, 3, 4, 5] {
        let (a0, b0, q, r) = robot_like(m, &mut rng);
        let n = 2 * m;
        let general = (&a0 + rng.matrix(n, n, 0.2), &b0 + rng.matrix(n, m, 0.2));
        for (what, a0, b) in [
            ("sdc", a0.clone(), b0.clone()),
            ("general", general.0, general.1),
        ] {
            let d = q.diagonal();
            let (wd, wq) = (Weight::diagonal(&d).unwrap(), Weight::dense(&q).unwrap());
            let opts = CareOptions::default();
            let mut by_diag = CareWorkspace::new(Dyn(n), Dyn(m), Dyn(2 * n)).unwrap();
            let mut by_dense = CareWorkspace::new(Dyn(n), Dyn(m), Dyn(2 * n)).unwrap();
            for step in 0..4 {
                let a = &a0 * (1.0 + 1e-4 * step as f64);
                let (rd, rq) = match step {
                    0 => (
                        by_diag.solve_cold(&a, &b, wd, &r, &opts),
                        by_dense.solve_cold(&a, &b, wq, &r, &opts),
                    ),
                    1 => (
                        by_diag.solve_warm(&a, &b, wd, &r, &opts),
                        by_dense.solve_warm(&a, &b, wq, &r, &opts),
                    ),
                    2 => (
                        by_diag.solve_warm_antistabilizing(&a, &b, wd, &r, &opts),
                        by_dense.solve_warm_antistabilizing(&a, &b, wq, &r, &opts),
                    ),
                    _ => (
                        by_diag.solve_warm_stabilizing(&a, &b, wd, &r, &opts),
                        by_dense.solve_warm_stabilizing(&a, &b, wq, &r, &opts),
                    ),
                };
                let at = format!("{what} n = {n}, step {step}");
                assert_eq!(format!("{rd:?}"), format!("{rq:?}"), "{at}");
                assert!(rd.is_ok(), "{at}: {rd:?}");
                assert_eq!(
                    bits(by_diag.stabilizing()),
                    bits(by_dense.stabilizing()),
                    "{at}"
                );
                assert_eq!(
                    bits(by_diag.antistabilizing()),
                    bits(by_dense.antistabilizing()),
                    "{at}"
                );
                let k = by_diag.stabilizing().clone();
                let (ed, eq) = (
                    by_diag.relative_residual(&a, wd, &k).unwrap(),
                    by_dense.relative_residual(&a, wq, &k).unwrap(),
                );
                assert_eq!(ed.to_bits(), eq.to_bits(), "{at}");
            }
        }
    }
}
