//! `stage_times --export`: the benchmark problem and our results as JSON for the Python peers
//! (`bench/peers/peers.py`).

use super::*;

pub(super) fn rows<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Value {
    Value::from(
        (0..R)
            .map(|i| (0..C).map(|j| m[(i, j)]).collect::<Vec<f64>>())
            .collect::<Vec<_>>(),
    )
}

pub(super) fn vecv<const R: usize>(v: &SVector<f64, R>) -> Value {
    Value::from(v.iter().copied().collect::<Vec<f64>>())
}

/// `--export`: the benchmark problem at (t, x) and at the criterion bench's mid-trajectory
/// state, for the Python peers.
pub(super) fn export_problems(b: &BenchState, traj: &TrajectoryFacts, p: &std::path::Path) {
    let (scen, x, x2, t, dt, qdd) = (&b.scen, &b.x, &b.x2, b.t, b.dt, &b.qdd);
    let (traj, traj_mid) = (&traj.points, traj.mid);
    let mut problem = problem_at(scen, x, t, qdd, Some((t + dt, x2)));
    problem["note"] = json!(
        "Benchmark problem of bench/src/bin/stage_times/main.rs; matrices row-major. x = [q; qd] \
         (bench::state), t, tf; SDC A, B (paper's C); diagonals of Q, R, F; x_ref; M, c, \
         Christoffel C, rnea tau at (q, qd, qdd); ours: K- (cold CARE), K+, S, Acl = A - S K-, \
         E (Acl E + E Acl' = S), tau = t - tf and Phi = expm(Acl tau), K and u of the step \
         (cold) and u of the warm step (warm start one period away)."
    );
    rig::write_json(p, &problem);
    eprintln!("wrote {}", p.display());
    // The criterion bench's mid-trajectory state (warm start from the previous period).
    let tp = p.with_file_name("problem_trajectory.json");
    let (pm, pk) = (&traj[traj_mid], &traj[traj_mid - 1]);
    let mut problem = problem_at(scen, &pm.x, pm.t, &SVector::zeros(), Some((pk.t, &pk.x)));
    problem["note"] = json!(
        "As problem.json at the state of the paper's regulation the criterion bench uses for its \
         single-state stages (state 150 of the first 300, t = 0.15 s); qdd = 0 (tau_rnea = c); \
         u_warm: the step warm-started from the previous period."
    );
    rig::write_json(&tp, &problem);
    eprintln!("wrote {}", tp.display());
}

/// Everything the Python peers need at (t, x), computed with fresh workspaces: the SDC, both
/// CARE solutions (cold), Acl, E, Phi, M, c, C, tau = rnea(q, qd, qdd), and the step's K and u
/// (cold) and u warm-started from the step at `prev`.
fn problem_at(
    scen: &plant_sim::scenario::Scenario,
    x: &State<20>,
    t: f64,
    qdd: &SVector<f64, 20>,
    prev: Option<(f64, &State<20>)>,
) -> Value {
    let model = &SMS20;
    let cfg = plant_sim::run::controller_config::<20, 40>(scen);
    let (q, qd) = (x.q, x.qd);
    let mut data = Box::new(Data::<20>::new());
    let mut sd = Box::new(Sdc::<20, 40>::new());
    crba(model, &mut data, &q).unwrap();
    let mass = data.mass;
    coriolis_matrix_christoffel(model, &mut data, &q, &qd).unwrap();
    let c_christoffel = data.coriolis;
    coriolis_vector(model, &mut data, &q, &qd).unwrap();
    let cvec = data.coriolis_vector;
    rnea(model, &mut data, &q, &qd, qdd, &[]).unwrap();
    let tau_rnea = data.tau;
    sdc(model, &mut data, &mut sd, &q, &qd, cfg.coriolis).unwrap();
    let qm = Box::new(M40::from_diagonal(&cfg.q));
    let rm = Box::new(SMatrix::<f64, 20, 20>::from_diagonal(&cfg.r));
    let mut care = Box::new(CareWorkspace::new(Const::<40>, Const::<20>, Const::<80>).unwrap());
    care.solve_cold(&sd.a, &sd.b, Weight::dense(&qm).unwrap(), &rm, &cfg.care)
        .expect("cold CARE");
    let mut acl = Box::new(sd.a);
    acl.gemm(-1.0, &care.s_matrix(), care.antistabilizing(), 1.0);
    let mut lws = Box::new(LyapunovWorkspace::new(Const::<40>));
    let mut e = Box::new(M40::zeros());
    lyapunov(
        &mut lws,
        &acl,
        &care.s_matrix(),
        LyapunovForm::Standard,
        &mut e,
    )
    .unwrap();
    let tau = t - scen.tf;
    let mut ews = Box::new(ExpmWorkspace::new(Const::<40>));
    let mut phi = Box::new(M40::zeros());
    expm_scaled(&mut ews, &acl, tau, &mut phi).unwrap();
    let mut ctrl = rig::controller(scen);
    let h = ctrl.step(t, x);
    assert!(h.ok(), "{h:?}");
    let u = ctrl.u;
    let k_step = Box::new(*ctrl.riccati_matrix().expect("K of the step"));
    let km_step = Box::new(*ctrl.riccati_solutions().0);
    let u_warm = match prev {
        Some((tp, xp)) => {
            ctrl.reset();
            ctrl.step(tp, xp);
            let h = ctrl.step(t, x);
            assert!(h.ok(), "{h:?}");
            (ctrl.u, format!("{:?}", h.care))
        }
        None => (u, "no warm step".to_string()),
    };
    let (u_warm, warm_care) = u_warm;
    json!({
        "q": vecv(&q), "qd": vecv(&qd), "qdd": vecv(qdd), "x": vecv(&x.to_vector::<40>()), "t": t, "tf": scen.tf,
        "A": rows(&sd.a), "B": rows(&sd.b),
        "Q_diag": vecv(&cfg.q), "R_diag": vecv(&cfg.r), "F_diag": vecv(&cfg.f), "x_ref": vecv(&cfg.x_ref),
        "M": rows(&mass), "c": vecv(&cvec), "C_christoffel": rows(&c_christoffel), "tau_rnea": vecv(&tau_rnea),
        "K_minus": rows(care.antistabilizing()), "K_plus": rows(care.stabilizing()), "S": rows(&care.s_matrix()),
        "Acl": rows(&*acl), "E": rows(&*e), "tau": tau, "Phi": rows(&*phi),
        "K_step": rows(&*k_step), "K_minus_step": rows(&*km_step),
        "u": vecv(&u), "u_warm": vecv(&u_warm), "u_warm_care_report": warm_care,
    })
}
