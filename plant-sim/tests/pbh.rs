//! The PBH controllability / observability test of `plant_sim::pbh` (the paper's section 4.1
//! check) against independent truth: systems with a known uncontrollable or unobservable mode,
//! the closed form of a diagonal pair, a brute-force minimum over a grid of lambda, the smallest
//! singular value by a second method (the eigenvalues of the Hermitian M M^H), the structural
//! bound of the observability margin; and the controller's Gramian margin against the PBH margin
//! in ordering on a family that loses controllability.

use controller::control::health::gramian_reciprocal_condition;
use controller::dynamics::sdc::{sdc, CoriolisChoice, Sdc};
use controller::finite_time::{FiniteTimeWorkspace, Problem};
use controller::linalg::{CareOptions, CareWorkspace, CholeskyWorkspace, Weight};
use controller::models::SMS20;
use controller::Data;
use nalgebra::{Complex, Const, DMatrix, DVector, SMatrix, SVector};
use plant_sim::pbh::{
    cluster_radius, controllability_test, eigenvalue_representatives, observability_test,
    pbh_margins,
};

fn dm(rows: usize, cols: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(rows, cols, v)
}

/// sigma_min([A - lambda I, B]) by a second method: the square root of the least eigenvalue of
/// the Hermitian M M^H, written as the real symmetric [[Re, -Im], [Im, Re]] of twice the size.
fn sigma_min_by_gram(a: &DMatrix<f64>, b: &DMatrix<f64>, lambda: Complex<f64>) -> f64 {
    let n = a.nrows();
    let m = DMatrix::from_fn(n, n + b.ncols(), |i, j| {
        let v = if j < n {
            Complex::new(a[(i, j)], 0.0)
        } else {
            Complex::new(b[(i, j - n)], 0.0)
        };
        if i == j {
            v - lambda
        } else {
            v
        }
    });
    let g = &m * m.adjoint();
    let big = DMatrix::from_fn(2 * n, 2 * n, |i, j| {
        let z = g[(i % n, j % n)];
        match (i < n, j < n) {
            (true, true) | (false, false) => z.re,
            (true, false) => -z.im,
            (false, true) => z.im,
        }
    });
    big.symmetric_eigenvalues().min().max(0.0).sqrt()
}

/// A mode that B does not reach: row 2 of A is -2 e2' (e2 is a left eigenvector of -2) and
/// b_2 = 0, so [A + 2 I, B] has the zero row 2; and a mode C does not see: x3' = 3 x3 never
/// reaches x1 = y. Both margins are zero to rounding, the ranks n - 1, and the minimum is at
/// that eigenvalue.
#[test]
fn a_known_uncontrollable_or_unobservable_mode_gives_zero_margin_and_rank_deficiency() {
    let a = dm(3, 3, &[0.5, 1.0, 0.0, 0.0, -2.0, 0.0, 0.3, 0.0, 1.0]);
    let b = dm(3, 1, &[1.0, 0.0, 0.4]);
    let c = dm(1, 3, &[1.0, 0.0, 0.2]);
    let m = pbh_margins(&a, &b, &c).unwrap();
    assert!(m.controllability.margin() < 1e-14, "{m:?}");
    assert_eq!(m.controllability.rank, 2);
    assert!((m.controllability.lambda - Complex::new(-2.0, 0.0)).norm() < 1e-12);
    // The same A with an input on x2 is controllable.
    let b2 = dm(3, 1, &[1.0, 0.5, 0.4]);
    let m2 = pbh_margins(&a, &b2, &c).unwrap();
    assert!(
        m2.controllability.full_rank() && m2.controllability.margin() > 1e-3,
        "{m2:?}"
    );

    let a = dm(3, 3, &[1.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 3.0]);
    let c = dm(1, 3, &[1.0, 0.0, 0.0]);
    let o = observability_test(
        &a,
        &c,
        &eigenvalue_representatives(&a, cluster_radius(&a)).unwrap(),
    )
    .unwrap();
    assert!(o.margin() < 1e-14 && o.rank == 2, "{o:?}");
    assert!((o.lambda - Complex::new(3.0, 0.0)).norm() < 1e-12);
}

/// A diagonal pair A = diag(a_i), B = diag(b_i): [A - lambda I, B] has the singular values
/// sqrt(|a_i - lambda|² + b_i²), so the PBH minimum is min b_i at lambda = a_i, and it is also
/// the minimum over every complex lambda (the distance to uncontrollability): a brute-force
/// grid over the complex plane never goes below it and comes within its spacing of it.
#[test]
fn a_diagonal_pair_has_the_closed_form_margin_and_the_grid_minimum() {
    let (av, bv) = ([-1.0, 0.4, 2.0], [1.5, 0.2, 0.9]);
    let a = DMatrix::from_diagonal(&DVector::from_row_slice(&av));
    let b = DMatrix::from_diagonal(&DVector::from_row_slice(&bv));
    let lambdas = eigenvalue_representatives(&a, cluster_radius(&a)).unwrap();
    let t = controllability_test(&a, &b, &lambdas).unwrap();
    assert!((t.sigma_min - 0.2).abs() < 1e-14, "{t:?}");
    assert!((t.lambda - Complex::new(0.4, 0.0)).norm() < 1e-14);
    // ||[A, B]||_2 = max_i sqrt(a_i² + b_i²).
    let norm = av
        .iter()
        .zip(&bv)
        .map(|(a, b)| (a * a + b * b).sqrt())
        .fold(0.0, f64::max);
    assert!((t.norm - norm).abs() < 1e-14 * norm);
    let mut grid_min = f64::INFINITY;
    let h = 0.01;
    for i in -300..=300 {
        for k in -50..=50 {
            let l = Complex::new(i as f64 * h, k as f64 * h);
            grid_min = grid_min.min(sigma_min_by_gram(&a, &b, l));
        }
    }
    assert!(
        grid_min >= t.sigma_min - 1e-7,
        "{grid_min} < {}",
        t.sigma_min
    );
    assert!(grid_min <= t.sigma_min + h, "{grid_min} vs {}", t.sigma_min);
}

/// A coupled pair with complex eigenvalues: at every eigenvalue representative the SVD's
/// smallest singular value equals the second method's, and the test's minimum is theirs.
#[test]
fn the_svd_minimum_agrees_with_the_gram_eigenvalues_at_complex_eigenvalues() {
    let a = dm(
        4,
        4,
        &[
            0.0, 1.0, 0.0, 0.0, -4.0, -0.2, 0.5, 0.0, 0.0, 0.0, 0.1, 2.0, 0.3, 0.0, -2.0, 0.1,
        ],
    );
    let b = dm(4, 1, &[0.0, 1.0, 0.0, 0.05]);
    let lambdas = eigenvalue_representatives(&a, cluster_radius(&a)).unwrap();
    assert!(lambdas.iter().any(|l| l.im > 0.1), "{lambdas:?}");
    let t = controllability_test(&a, &b, &lambdas).unwrap();
    let second = lambdas
        .iter()
        .map(|&l| sigma_min_by_gram(&a, &b, l))
        .fold(f64::INFINITY, f64::min);
    assert!(
        (t.sigma_min - second).abs() <= 1e-9 * t.norm,
        "SVD {} vs Gram {second}",
        t.sigma_min
    );
    assert!(t.full_rank());
}

/// The paper's robot along a moving state: the observability margin is at least
/// sigma_min(Q^1/2) / ||[A; Q^1/2]||_2 (the structural bound behind the controller's
/// observability margin), both tests have full rank, and the eigenvalue clusters are few (the
/// SDC's zero eigenvalues share one evaluation).
#[test]
fn the_robots_sdc_is_controllable_and_observable_with_the_structural_bound() {
    let cfg = controller::paper::regulation_config(controller::regulator::Law::FiniteTimeSdre);
    let mut data = Box::new(Data::<20>::new());
    let mut s = Box::new(Sdc::<20, 40>::new());
    let c = DMatrix::from_diagonal(&DVector::from_iterator(40, cfg.q.iter().map(|v| v.sqrt())));
    for k in 0..4 {
        let q = SVector::<f64, 20>::from_fn(|i, _| 0.2 * k as f64 * cfg.x_ref[i]);
        let qd = SVector::<f64, 20>::from_fn(|i, _| 0.05 * k as f64 * ((i as f64) * 0.9).sin());
        for choice in [CoriolisChoice::PseudoInverse, CoriolisChoice::Christoffel] {
            sdc(&SMS20, &mut data, &mut s, &q, &qd, choice).unwrap();
            let a = DMatrix::from_column_slice(40, 40, s.a.as_slice());
            let b = DMatrix::from_column_slice(40, 20, s.b.as_slice());
            let m = pbh_margins(&a, &b, &c).unwrap();
            assert!(m.controllability.full_rank() && m.observability.full_rank());
            let bound = cfg.q.min().sqrt() / m.observability.norm;
            assert!(m.observability.margin() >= bound * (1.0 - 1e-12), "{m:?}");
            assert!(m.controllability.margin() > 1e-8, "{m:?}");
        }
    }
}

/// E~ of the controller's finite-time path for (A, B), Q = R = I.
fn controller_gramian_margin(a: &SMatrix<f64, 2, 2>, b: &SMatrix<f64, 2, 2>) -> f64 {
    let mut care = CareWorkspace::new(Const::<2>, Const::<2>, Const::<4>).unwrap();
    let (q, r) = (
        SMatrix::<f64, 2, 2>::identity(),
        SMatrix::<f64, 2, 2>::identity(),
    );
    let opts = CareOptions::default();
    care.solve_cold(a, b, Weight::dense(&q).unwrap(), &r, &opts)
        .unwrap();
    care.solve_warm_antistabilizing(a, b, Weight::dense(&q).unwrap(), &r, &opts)
        .unwrap();
    let mut ft = FiniteTimeWorkspace::<2>::new();
    let problem = Problem {
        closed_loop: care.current_closed_loop_minus().unwrap(),
        g: care.g_matrix(),
        k_minus: care.antistabilizing(),
        f: &SVector::repeat(20.0),
        tf: 10.0,
    };
    ft.kappa_factored(&problem, 9.0).unwrap();
    gramian_reciprocal_condition(
        &mut CholeskyWorkspace::new(Const::<2>),
        &ft.flight().e_schur,
    )
}

/// A coupled pair whose second input fades (B = [[1, 0], [0.5, eps]] on a coupled A): the
/// controller's Gramian margin and the simulation's PBH margin fall together as eps -> 0 (the
/// same ordering over the family), the Gramian one about quadratically, the PBH one linearly.
#[test]
fn the_controllers_gramian_margin_and_the_pbh_margin_order_a_fading_input_alike() {
    let a = SMatrix::<f64, 2, 2>::new(0.3, 0.0, 0.0, -0.7);
    let mut last = (f64::INFINITY, f64::INFINITY);
    let mut first = None;
    let epss = [1.0, 0.3, 0.1, 0.03, 0.01];
    for eps in epss {
        // Input 1 drives x1 only; input 2 (strength eps) x2: x2's mode fades.
        let b = SMatrix::<f64, 2, 2>::new(1.0, 0.0, 0.0, eps);
        let g = controller_gramian_margin(&a, &b);
        let ad = DMatrix::from_column_slice(2, 2, a.as_slice());
        let bd = DMatrix::from_column_slice(2, 2, b.as_slice());
        let p = controllability_test(
            &ad,
            &bd,
            &eigenvalue_representatives(&ad, cluster_radius(&ad)).unwrap(),
        )
        .unwrap()
        .margin();
        assert!(
            g < last.0 && p < last.1,
            "eps {eps}: {g:e} {p:e} after {last:?}"
        );
        last = (g, p);
        first.get_or_insert((g, p));
    }
    let (g0, p0) = first.unwrap();
    let ratio = epss[0] / epss[epss.len() - 1];
    // 100x weaker input: PBH about 100x, the Gramian about 10^4 x smaller.
    assert!(p0 / last.1 > 0.3 * ratio && p0 / last.1 < 3.0 * ratio);
    assert!(g0 / last.0 > 0.1 * ratio * ratio);
}
