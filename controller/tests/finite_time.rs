//! The finite-time SDRE closed form (paper section 3) against a direct backward integration of
//! the differential Riccati equation (paper Eq. 15: -Kdot = A'K + KA - KSK + Q, K(Tf) = F) on a
//! frozen SDC of the 20-DoF robot, by RK4 with a small step; K(Tf) = F; K(t) -> K+ far from Tf;
//! the Schur-basis flight path equals the dense reference path.

mod regulator_common;

use controller::dynamics::sdc::{sdc, Sdc};
use controller::finite_time::{FiniteTimeWorkspace, Problem};
use controller::linalg::{CareOptions, CareWorkspace, SchurForm, Weight};
use controller::models::SMS20;
use controller::regulator::Law;
use controller::Data;
use nalgebra::{SMatrix, SVector, U20, U40, U80};
use regulator_common::paper_config;

type M40 = SMatrix<f64, 40, 40>;

struct Frozen {
    a: Box<M40>,
    b: Box<SMatrix<f64, 40, 20>>,
    q: Box<M40>,
    r: Box<SMatrix<f64, 20, 20>>,
    s: Box<M40>,
    f: SVector<f64, 40>,
}

/// The robot's SDC at a moving, non-trivial state, with the paper's weights.
fn frozen() -> Frozen {
    let cfg = paper_config(Law::FiniteTimeSdre);
    let mut q = SVector::<f64, 20>::zeros();
    let mut qd = SVector::<f64, 20>::zeros();
    for i in 0..20 {
        q[i] = 0.3 * cfg.x_ref[i] + 0.01 * (i as f64).sin();
        qd[i] = 0.05 * ((i as f64) * 0.7).cos();
    }
    let mut data = Box::new(Data::<20>::new());
    let mut out = Box::new(Sdc::<20, 40>::new());
    sdc(&SMS20, &mut data, &mut out, &q, &qd, cfg.coriolis).unwrap();
    let r = Box::new(SMatrix::<f64, 20, 20>::from_diagonal(&cfg.r));
    let rinv = SMatrix::<f64, 20, 20>::from_diagonal(&cfg.r.map(|v| 1.0 / v));
    let s = Box::new(out.b * rinv * out.b.transpose());
    Frozen {
        a: Box::new(out.a),
        b: Box::new(out.b),
        q: Box::new(M40::from_diagonal(&cfg.q)),
        r,
        s,
        f: cfg.f,
    }
}

/// dK/dtau = A'K + KA - KSK + Q in time-to-go tau = Tf - t.
fn dre_rhs(p: &Frozen, k: &M40, out: &mut M40) {
    let ka = k * &*p.a;
    let ks = k * &*p.s;
    *out = ka + ka.transpose() - ks * k + &*p.q;
}

type Care = CareWorkspace<U40, U20, U80>;

/// The finite-time problem of the CARE's last anti-stabilising solve `k_minus` (closed loop
/// `cl`), with terminal weight diagonal `f` and horizon `tf`.
fn problem<'a>(
    cl: &'a SchurForm<U40>,
    care: &'a Care,
    k_minus: &'a M40,
    f: &'a SVector<f64, 40>,
    tf: f64,
) -> Problem<'a, 40, 20> {
    Problem {
        closed_loop: cl,
        g: care.g_matrix(),
        k_minus,
        f,
        tf,
    }
}

fn rel(a: &M40, b: &M40) -> f64 {
    (a - b).norm() / b.norm()
}

#[test]
fn closed_form_matches_backward_rk4_of_the_differential_riccati_equation() {
    let p = frozen();
    let opts = CareOptions::default();
    let mut care = Box::new(CareWorkspace::<U40, U20, U80>::new(U40, U20, U80).unwrap());
    care.solve_warm_antistabilizing(&p.a, &p.b, Weight::dense(&p.q).unwrap(), &p.r, &opts)
        .unwrap();
    let km = Box::new(*care.antistabilizing());
    let cl = care
        .current_closed_loop_minus()
        .expect("current Schur form of A - S K-");
    let mut ft = Box::new(FiniteTimeWorkspace::<40>::new());
    let tf = 10.0;
    let closed = |ft: &mut FiniteTimeWorkspace<40>, tau: f64| {
        let mut k = Box::new(M40::zeros());
        let rep = ft
            .gain_factored(&problem(cl, &care, &km, &p.f, tf), tf - tau, &mut k)
            .unwrap();
        assert!(rep.lyapunov_residual < 1e-12, "{rep:?}");
        k
    };
    // RK4 backwards from K(Tf) = F. The equation is stiff at Tf (|A - S F| ~ 1e7 / s with
    // R = 1e-3 on the base) and relaxes towards the closed-loop rates of K+ (~1e3 / s): the step
    // is h = 0.02 / |A - S K|_F (h |lambda| <= 0.02), at most 5e-5 s.
    let checkpoints = [1e-6, 1e-4, 1e-3, 1e-2, 0.1, 0.3];
    let mut k = Box::new(M40::from_diagonal(&p.f));
    let (mut k1, mut k2, mut k3, mut k4) = (
        Box::new(M40::zeros()),
        Box::new(M40::zeros()),
        Box::new(M40::zeros()),
        Box::new(M40::zeros()),
    );
    let mut tmp = Box::new(M40::zeros());
    let mut tau = 0.0f64;
    let mut worst = 0.0f64;
    for &target in &checkpoints {
        while tau < target - 1e-15 {
            let rate = (&*p.a - &*p.s * &*k).norm();
            let h = (0.02 / rate).min(5e-5).min(target - tau);
            dre_rhs(&p, &k, &mut k1);
            *tmp = &*k + &*k1 * (0.5 * h);
            dre_rhs(&p, &tmp, &mut k2);
            *tmp = &*k + &*k2 * (0.5 * h);
            dre_rhs(&p, &tmp, &mut k3);
            *tmp = &*k + &*k3 * h;
            dre_rhs(&p, &tmp, &mut k4);
            *k += (&*k1 + &*k2 * 2.0 + &*k3 * 2.0 + &*k4) * (h / 6.0);
            tau += h;
        }
        let kc = closed(&mut ft, tau);
        let d = rel(&kc, &k);
        worst = worst.max(d);
        println!("tau {tau:8.4}: |K_closed - K_rk4| / |K_rk4| = {d:.2e}");
        assert!(d < 1e-8, "tau {tau}: relative difference {d:e}");
    }
    println!("worst {worst:.2e}");
}

#[test]
fn terminal_value_and_infinite_horizon_limit() {
    let p = frozen();
    let opts = CareOptions::default();
    let mut care = Box::new(CareWorkspace::<U40, U20, U80>::new(U40, U20, U80).unwrap());
    care.solve_cold(&p.a, &p.b, Weight::dense(&p.q).unwrap(), &p.r, &opts)
        .unwrap();
    let kp = Box::new(*care.stabilizing());
    care.solve_warm_antistabilizing(&p.a, &p.b, Weight::dense(&p.q).unwrap(), &p.r, &opts)
        .unwrap();
    let km = Box::new(*care.antistabilizing());
    let cl = care.current_closed_loop_minus().unwrap();
    let mut ft = Box::new(FiniteTimeWorkspace::<40>::new());
    let mut k = Box::new(M40::zeros());
    // K(Tf) = F.
    ft.gain_factored(&problem(cl, &care, &km, &p.f, 10.0), 10.0, &mut k)
        .unwrap();
    let f = M40::from_diagonal(&p.f);
    assert!(rel(&k, &f) < 1e-10, "K(Tf) vs F: {:e}", rel(&k, &f));
    // Far from Tf: K -> K+ (the slowest closed-loop rate sets how far).
    let slow = cl.min_real_eig().unwrap();
    assert!(slow > 0.0);
    let far = 60.0 / slow;
    ft.gain_factored(&problem(cl, &care, &km, &p.f, 10.0), 10.0 - far, &mut k)
        .unwrap();
    assert!(
        rel(&k, &kp) < 1e-9,
        "K(Tf - {far}) vs K+: {:e}",
        rel(&k, &kp)
    );
    // The identity E = (K+ - K-)^-1.
    let mut kp_id = Box::new(M40::zeros());
    ft.stabilizing_from_identity(&km, &mut kp_id).unwrap();
    assert!(
        rel(&kp_id, &kp) < 1e-9,
        "K- + E^-1 vs K+: {:e}",
        rel(&kp_id, &kp)
    );
}

#[test]
fn schur_basis_path_equals_dense_reference() {
    let p = frozen();
    let opts = CareOptions::default();
    let mut care = Box::new(CareWorkspace::<U40, U20, U80>::new(U40, U20, U80).unwrap());
    care.solve_warm_antistabilizing(&p.a, &p.b, Weight::dense(&p.q).unwrap(), &p.r, &opts)
        .unwrap();
    let km = Box::new(*care.antistabilizing());
    let cl = care.current_closed_loop_minus().unwrap();
    let mut ft = Box::new(FiniteTimeWorkspace::<40>::new());
    let mut dense = Box::new(FiniteTimeWorkspace::<40>::new());
    let fm = Box::new(M40::from_diagonal(&p.f));
    let (mut k1, mut k2) = (Box::new(M40::zeros()), Box::new(M40::zeros()));
    for &ttg in &[0.0, 1e-3, 0.1, 1.0, 9.9] {
        let r1 = ft
            .gain_factored(&problem(cl, &care, &km, &p.f, 10.0), 10.0 - ttg, &mut k1)
            .unwrap();
        let r2 = dense
            .gain(&p.a, &p.s, &km, &fm, 10.0 - ttg, 10.0, &mut k2)
            .unwrap();
        let d = rel(&k1, &k2);
        assert!(d < 1e-10, "time to go {ttg}: {d:e} ({r1:?} / {r2:?})");
        assert!(rel(ft.e_matrix().unwrap(), &dense.e) < 1e-10);
    }
}
