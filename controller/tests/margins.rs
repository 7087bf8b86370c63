//! The controllability and observability margins of the finite-time gain solve
//! (`controller::control::health::Margins`, the paper's section 4.1) against independent truth:
//! the closed form of E for decoupled systems, the exact condition numbers of E (nalgebra's
//! inverse and symmetric eigensolver) and the identity E = (K+ - K-)^-1 for coupled ones, the
//! paper's Table 3 weights for the observability margin, and which modes report margins.

mod regulator_common;

use controller::control::health::{gramian_reciprocal_condition, Margins};
use controller::finite_time::{FiniteTimeWorkspace, Problem};
use controller::linalg::{CareOptions, CareWorkspace, CholeskyWorkspace, Weight};
use controller::regulator::{Law, Mode};
use nalgebra::{Const, SMatrix, SVector};
use regulator_common::{paper_config, paper_controller, paper_trajectory};

/// E~ = U' E U of the finite-time solve of (A, B, Q = diag(q), R = diag(r)), F = 20 Q, 1 s
/// before Tf, by the controller's own path (cold CARE, warm K-, Schur-basis Lyapunov), with the
/// CARE's K+ and K-.
struct Solve<const NX: usize> {
    e_schur: SMatrix<f64, NX, NX>,
    k_plus: SMatrix<f64, NX, NX>,
    k_minus: SMatrix<f64, NX, NX>,
}

fn finite_time_e<const NX: usize, const NU: usize, const NH: usize>(
    a: &SMatrix<f64, NX, NX>,
    b: &SMatrix<f64, NX, NU>,
    q: &SVector<f64, NX>,
    r: &SVector<f64, NU>,
) -> Solve<NX> {
    let mut care = CareWorkspace::new(Const::<NX>, Const::<NU>, Const::<NH>).unwrap();
    let (qm, rm) = (SMatrix::from_diagonal(q), SMatrix::from_diagonal(r));
    let opts = CareOptions::default();
    care.solve_cold(a, b, Weight::dense(&qm).unwrap(), &rm, &opts)
        .unwrap();
    let k_plus = *care.stabilizing();
    care.solve_warm_antistabilizing(a, b, Weight::dense(&qm).unwrap(), &rm, &opts)
        .unwrap();
    let mut ft = FiniteTimeWorkspace::<NX>::new();
    let cl = care.current_closed_loop_minus().unwrap();
    let f = q * 20.0;
    let problem = Problem {
        closed_loop: cl,
        g: care.g_matrix(),
        k_minus: care.antistabilizing(),
        f: &f,
        tf: 10.0,
    };
    ft.kappa_factored(&problem, 9.0).unwrap();
    Solve {
        e_schur: ft.flight().e_schur,
        k_plus,
        k_minus: *care.antistabilizing(),
    }
}

fn margin_of<const NX: usize>(e: &SMatrix<f64, NX, NX>) -> f64 {
    let mut chol = CholeskyWorkspace::new(Const::<NX>);
    gramian_reciprocal_condition(&mut chol, e)
}

/// Decoupled scalar systems x_i' = a_i x_i + b_i u_i, q_i = r_i = 1: the CARE is scalar,
/// k± = (a ± sqrt(a² + b²)) / b², Acl = sqrt(a² + b²), and E_i = b² / (2 sqrt(a² + b²)), so the
/// margin 1 / (trace(E) trace(E^-1)) is e1 e2 / (e1 + e2)². With b_2 = eps the second mode
/// loses controllability: the margin falls like eps² (a Gramian), to 0.
#[test]
fn decoupled_systems_have_the_closed_form_gramian_margin_falling_to_zero() {
    let (a1, a2) = (0.5, -0.3);
    let mut last = f64::INFINITY;
    for eps in [1.0, 0.3, 0.1, 0.03, 0.01, 1e-3] {
        let a = SMatrix::<f64, 2, 2>::new(a1, 0.0, 0.0, a2);
        let b = SMatrix::<f64, 2, 2>::new(1.0, 0.0, 0.0, eps);
        let s = finite_time_e::<2, 2, 4>(&a, &b, &SVector::repeat(1.0), &SVector::repeat(1.0));
        let e = |a: f64, b: f64| b * b / (2.0 * (a * a + b * b).sqrt());
        let (e1, e2) = (e(a1, 1.0), e(a2, eps));
        let exact = e1 * e2 / ((e1 + e2) * (e1 + e2));
        let got = margin_of(&s.e_schur);
        assert!(
            (got - exact).abs() <= 1e-9 * exact,
            "eps {eps}: margin {got:e}, closed form {exact:e}"
        );
        assert!(got < last, "eps {eps}: margin {got:e} not below {last:e}");
        last = got;
    }
    assert!(last < 1e-5, "{last:e}");
}

/// A coupled, open-loop unstable 4-state pair: E~ has the eigenvalues of E = (K+ - K-)^-1
/// (from the two CARE solutions, not from the Lyapunov equation), and the margin is
/// 1 / (sum lambda_i sum 1 / lambda_i) of those eigenvalues (nalgebra's symmetric eigensolver),
/// between rcond_2(E) / n² and rcond_2(E); the same in any orthogonal basis.
#[test]
fn a_coupled_pair_has_the_margin_of_the_eigenvalues_of_e_and_e_is_the_inverse_of_k_plus_minus_k_minus(
) {
    #[rustfmt::skip]
    let a = SMatrix::<f64, 4, 4>::new(
        0.2, 1.0, 0.0, 0.3,
        -0.4, 0.1, 0.7, 0.0,
        0.0, 0.5, -0.6, 1.2,
        0.1, 0.0, -0.9, 0.05,
    );
    #[rustfmt::skip]
    let b = SMatrix::<f64, 4, 2>::new(
        1.0, 0.0,
        0.3, 0.0,
        0.0, 0.02,
        0.0, 0.5,
    );
    let q = SVector::<f64, 4>::new(3.0, 1.0, 2.0, 0.5);
    let r = SVector::<f64, 2>::new(1.0, 4.0);
    let s = finite_time_e::<4, 2, 8>(&a, &b, &q, &r);
    let got = margin_of(&s.e_schur);

    let e_identity = (s.k_plus - s.k_minus).try_inverse().unwrap();
    let mut l1: Vec<f64> = e_identity.symmetric_eigenvalues().iter().copied().collect();
    let mut l2: Vec<f64> = s.e_schur.symmetric_eigenvalues().iter().copied().collect();
    l1.sort_by(f64::total_cmp);
    l2.sort_by(f64::total_cmp);
    for (x, y) in l1.iter().zip(&l2) {
        assert!(
            (x - y).abs() <= 1e-9 * l1[3],
            "eigenvalues {l1:?} vs {l2:?}"
        );
    }
    let exact = 1.0 / (l1.iter().sum::<f64>() * l1.iter().map(|v| 1.0 / v).sum::<f64>());
    assert!((got - exact).abs() <= 1e-9 * exact, "{got:e} vs {exact:e}");
    let rcond2 = l1[0] / l1[3];
    assert!(
        got >= rcond2 / 16.0 && got <= rcond2,
        "{got:e}, rcond_2 {rcond2:e}"
    );
    // E itself (U E~ U' = (K+ - K-)^-1, another basis) has the same margin.
    let other = margin_of(&e_identity);
    assert!((other - got).abs() <= 1e-8 * got, "{other:e} vs {got:e}");
}

/// Along the paper's regulation the finite-time steps report margins (controllability in
/// (0, 1], observability sqrt(1 / 10) from Table 3's weights, 1 to 10); station keeping past Tf
/// and the LQR law report none.
#[test]
fn finite_time_steps_report_margins_and_other_modes_none() {
    let cfg = paper_config(Law::FiniteTimeSdre);
    let expected_obs = (cfg.q.min() / cfg.q.max()).sqrt();
    assert!((expected_obs - 0.1f64.sqrt()).abs() < 1e-15);
    let mut c = paper_controller(Law::FiniteTimeSdre);
    let states = paper_trajectory(5, 0.001);
    for (t, x) in &states {
        let h = c.step(*t, x);
        assert_eq!(h.mode, Mode::FiniteTime);
        let m: Margins = h.margins.expect("finite-time margins");
        assert!(m.controllability > 0.0 && m.controllability <= 1.0, "{m:?}");
        assert_eq!(m.observability, expected_obs);
    }
    let (_, x) = states[states.len() - 1];
    let h = c.step(cfg.tf + 0.001, &x);
    assert_eq!(h.mode, Mode::StationKeeping);
    assert_eq!(h.margins, None);
    let mut lqr = paper_controller(Law::Lqr);
    for (t, x) in &states {
        assert_eq!(lqr.step(*t, x).margins, None);
    }
}
