//! Median wall time of every stage of the control step at the fixed benchmark state
//! (`bench::state`), the same stages as the criterion benches (`benches/dynamics.rs`,
//! `benches/controller.rs`), as JSON, for the side-by-side with the peers (`bench/peers/run.sh`).
//!
//!     cargo run --release -p bench --bin stage_times -- \
//!         [--out target/peers/ours.json] [--export target/peers/problem.json] \
//!         [--budget-ms 1500] [--core K] [--quick]
//!
//! Each stage: a warm-up, then batches of calls (a batch lasts at least ~50 us, so the clock's
//! own cost is negligible) until the time budget is spent; the figures are the median, min,
//! p10 and p90 of the per-call time over the batches. The thread is pinned to one core when
//! permitted. `--export` writes the problem (state, time, A, B, Q, R, F, x_ref, M, c, C, the
//! closed loop and the exponent) and our results (K-, K+, E, K, u) for the Python peers.
//!
//! Stage inputs, at x = [Q; QD] of `bench::state()` and t = 5 s of the paper's regulation
//! (Tf = 10 s, Table 3 weights, scenarios/paper_regulation.toml):
//! - CARE: the SDC A(x), B(x) (paper's C) with the scenario's Q, R (40 states, 20 inputs).
//!   Warm: solves alternate between x and x' = x advanced by one 1 ms period (q += qd dt +
//!   qdd dt^2 / 2, qd += qdd dt), so each one starts from the other's solution (realistic drift).
//! - Lyapunov: Acl E + E Acl' = S with Acl = A - S K-; expm: exp(Acl (t - Tf)).
//! - Step: the whole `Controller::step` (SDC, CARE, finite-time gain, command); warm alternates
//!   x / x' as above, cold resets the warm start before every step.

use bench::rig;
use controller::dynamics::christoffel::coriolis_matrix_christoffel;
use controller::dynamics::coriolis::{coriolis_matrix_pinv, coriolis_vector};
use controller::dynamics::crba::crba;
use controller::dynamics::fk::forward_kinematics;
use controller::dynamics::mass_matrix::mass_matrix_rnea;
use controller::dynamics::rnea::rnea;
use controller::dynamics::sdc::sdc;
use controller::finite_time::{FiniteTimeWorkspace, Problem};
use controller::linalg::{
    expm_quasi_triangular, expm_scaled, lyapunov, CareOptions, CarePath, CareWorkspace,
    ExpmWorkspace, LyapunovForm, LyapunovWorkspace, Weight,
};
use controller::models::SMS20;
use controller::regulator::Health;
use controller::{CoriolisChoice, Data, Sdc, State};
use nalgebra::{Const, SMatrix, SVector};
use serde_json::{json, Value};
use std::hint::black_box;
use std::time::Duration;

mod export;
mod timing;

use export::export_problems;
use timing::{measure, measure_sequence, Stat};

type M40 = SMatrix<f64, 40, 40>;

fn main() {
    let quick = rig::flag("--quick");
    let budget = Duration::from_millis(
        rig::arg("--budget-ms")
            .and_then(|v| v.parse().ok())
            .unwrap_or(if quick { 100 } else { 1500 }),
    );
    let out = rig::arg("--out").map(std::path::PathBuf::from);
    let export = rig::arg("--export").map(std::path::PathBuf::from);
    let pinned = rig::pin_to_core(rig::arg("--core").and_then(|v| v.parse().ok()));
    match &pinned {
        Ok(c) => eprintln!("pinned to CPU {c}"),
        Err(e) => eprintln!("not pinned: {e}"),
    }
    let load_before = rig::loadavg();

    let b = BenchState::new(budget);
    let mut stats = Vec::new();
    dynamics_stages(&b, &mut stats);
    let solvers = solver_stages(&b, &mut stats);
    let steps = step_stages(&b, &mut stats);
    let traj = trajectory_stages(&b, &mut stats);
    let load_after = rig::loadavg();

    let stage_json: Vec<Value> = stats
        .iter()
        .map(|s| {
            json!({"stage": s.name, "median_us": s.median, "min_us": s.min, "p10_us": s.p10,
                   "p90_us": s.p90, "batches": s.batches, "calls_per_batch": s.calls_per_batch})
        })
        .collect();
    let (cold_rep, warm_minus, warm_both) = (solvers.cold, solvers.warm_minus, solvers.warm_both);
    let (step_counts, seq_warm, seq_step) = (steps.warm_counts, traj.seq_warm, traj.seq_step);
    let counts = |c: [usize; 3]| json!({"calls": c[0], "warm": c[1], "fallback": c[2]});
    let report = json!({
        "tool": "bench/src/bin/stage_times/main.rs",
        "machine": rig::machine(),
        "pinned_cpu": pinned.as_ref().ok(),
        "pinning_error": pinned.as_ref().err(),
        "loadavg_before": load_before,
        "loadavg_after": load_after,
        "budget_ms_per_stage": budget.as_millis() as u64,
        "t": b.t, "tf": b.tf,
        "stages": stage_json,
        "care_cold": {"sign_iterations": cold_rep.sign_iterations,
                      "residual_stabilizing": cold_rep.stabilizing.map(|s| s.residual),
                      "residual_antistabilizing": cold_rep.antistabilizing.map(|s| s.residual)},
        "care_warm_antistabilizing_counts": counts(warm_minus),
        "care_warm_both_counts": counts(warm_both),
        "step_warm_counts": counts(step_counts),
        "step_cold_cold_paths": steps.cold_paths,
        "trajectory_states": traj.points.len(),
        "trajectory_mid_t": traj.points[traj.mid].t,
        "trajectory_care_warm_antistabilizing_counts": counts(seq_warm),
        "trajectory_step_counts": counts(seq_step),
        "step_health": {"cold": format!("{:?}", steps.h_cold), "warm": format!("{:?}", steps.h_warm)},
        "u_cold_vs_warm_relative": steps.du,
    });
    println!("{}", serde_json::to_string(&report).unwrap());
    if let Some(p) = &out {
        rig::write_json(p, &report);
        eprintln!("wrote {}", p.display());
    }
    if let Some(p) = &export {
        export_problems(&b, &traj, p);
    }
}

/// The benchmark's inputs: x = [Q; QD] of `bench::state()` at t = Tf / 2, x' one control period
/// later, the paper's scenario and its controller configuration, the time budget per stage.
struct BenchState {
    budget: Duration,
    scen: plant_sim::scenario::Scenario,
    cfg: controller::regulator::Config<20, 40>,
    q: SVector<f64, 20>,
    qd: SVector<f64, 20>,
    qdd: SVector<f64, 20>,
    q2: SVector<f64, 20>,
    qd2: SVector<f64, 20>,
    x: State<20>,
    x2: State<20>,
    dt: f64,
    t: f64,
    tf: f64,
}

impl BenchState {
    fn new(budget: Duration) -> BenchState {
        let scen = rig::scenario();
        let cfg = plant_sim::run::controller_config::<20, 40>(&scen);
        let (q, qd, qdd) = bench::state();
        let dt = 1.0 / scen.control_rate_hz;
        let q2 = q + qd * dt + qdd * (0.5 * dt * dt);
        let qd2 = qd + qdd * dt;
        let x = State::new(q, qd);
        let x2 = State::new(q2, qd2);
        let t = 0.5 * scen.tf;
        let tf = scen.tf;
        BenchState {
            budget,
            scen,
            cfg,
            q,
            qd,
            qdd,
            q2,
            qd2,
            x,
            x2,
            dt,
            t,
            tf,
        }
    }
}

/// Tally of a CARE solve: [calls, warm without fallback, fallback].
fn count(rep: controller::linalg::CareReport, wc: &mut [usize; 3]) {
    wc[0] += 1;
    if rep.path == CarePath::Warm && rep.fallback.is_none() {
        wc[1] += 1;
    }
    if rep.fallback.is_some() {
        wc[2] += 1;
    }
}

/// Tally of a whole step's CARE solve; the step must be healthy.
fn note(h: &Health, wc: &mut [usize; 3]) {
    assert!(h.ok(), "{h:?}");
    if let Some(c) = h.care {
        count(c, wc);
    }
}

/// The dynamics stages (benches/dynamics.rs) at (q, qd, qdd).
fn dynamics_stages(b: &BenchState, stats: &mut Vec<Stat>) {
    let (budget, q, qd, qdd) = (b.budget, b.q, b.qd, b.qdd);
    let model = &SMS20;
    let mut data = Box::new(Data::<20>::new());
    let mut sd = Box::new(Sdc::<20, 40>::new());
    let dyn_stage = |s: &str| format!("dynamics/{s}");
    stats.push(measure(
        &dyn_stage("mass_matrix_algorithm1"),
        budget,
        || mass_matrix_rnea(model, &mut data, black_box(&q)).unwrap(),
    ));
    stats.push(measure(&dyn_stage("mass_matrix_crba"), budget, || {
        crba(model, &mut data, black_box(&q)).unwrap()
    }));
    stats.push(measure(&dyn_stage("coriolis_vector"), budget, || {
        coriolis_vector(model, &mut data, black_box(&q), black_box(&qd)).unwrap()
    }));
    stats.push(measure(&dyn_stage("coriolis_matrix_paper"), budget, || {
        coriolis_matrix_pinv(model, &mut data, black_box(&q), black_box(&qd)).unwrap()
    }));
    stats.push(measure(
        &dyn_stage("coriolis_matrix_christoffel"),
        budget,
        || coriolis_matrix_christoffel(model, &mut data, black_box(&q), black_box(&qd)).unwrap(),
    ));
    stats.push(measure(&dyn_stage("rnea"), budget, || {
        rnea(
            model,
            &mut data,
            black_box(&q),
            black_box(&qd),
            black_box(&qdd),
            &[],
        )
        .unwrap()
    }));
    stats.push(measure(&dyn_stage("forward_kinematics"), budget, || {
        forward_kinematics(model, &mut data, black_box(&q)).unwrap()
    }));
    for (name, choice) in [
        ("sdc_paper", CoriolisChoice::PseudoInverse),
        ("sdc_christoffel", CoriolisChoice::Christoffel),
    ] {
        stats.push(measure(&dyn_stage(name), budget, || {
            sdc(
                model,
                &mut data,
                &mut sd,
                black_box(&q),
                black_box(&qd),
                choice,
            )
            .unwrap()
        }));
    }
}

/// What the solver stages report besides their times.
struct SolverFacts {
    cold: controller::linalg::CareReport,
    warm_minus: [usize; 3],
    warm_both: [usize; 3],
}

/// CARE, Lyapunov, expm and the finite-time gain (benches/controller.rs) at x (warm: x and x').
fn solver_stages(b: &BenchState, stats: &mut Vec<Stat>) -> SolverFacts {
    let (budget, q, qd, q2, qd2, cfg) = (b.budget, b.q, b.qd, b.q2, b.qd2, &b.cfg);
    let model = &SMS20;
    let mut data = Box::new(Data::<20>::new());
    let mut sd = Box::new(Sdc::<20, 40>::new());
    let qm = Box::new(SMatrix::<f64, 40, 40>::from_diagonal(&cfg.q));
    let rm = Box::new(SMatrix::<f64, 20, 20>::from_diagonal(&cfg.r));
    let opts = cfg.care;
    sdc(model, &mut data, &mut sd, &q, &qd, cfg.coriolis).unwrap();
    let (a1, b1) = (Box::new(sd.a), Box::new(sd.b));
    sdc(model, &mut data, &mut sd, &q2, &qd2, cfg.coriolis).unwrap();
    let (a2, b2) = (Box::new(sd.a), Box::new(sd.b));
    let mut care = Box::new(CareWorkspace::new(Const::<40>, Const::<20>, Const::<80>).unwrap());
    let cold_rep = care
        .solve_cold(&a1, &b1, Weight::dense(&qm).unwrap(), &rm, &opts)
        .expect("cold CARE at the benchmark state");
    eprintln!(
        "cold CARE: sign iterations {}, residuals K+ {:.2e} K- {:.2e}",
        cold_rep.sign_iterations,
        cold_rep.stabilizing.map_or(f64::NAN, |s| s.residual),
        cold_rep.antistabilizing.map_or(f64::NAN, |s| s.residual)
    );
    let k_minus = Box::new(*care.antistabilizing());
    let s_mat = Box::new(care.s_matrix());
    stats.push(measure("controller/care_cold", budget, || {
        black_box(
            care.solve_cold(black_box(&a1), &b1, Weight::dense(&qm).unwrap(), &rm, &opts)
                .unwrap(),
        );
    }));
    // Warm: alternate x' and x, each solve starting from the other's solution.
    let mut warm_counts = [0usize; 3]; // [calls, warm without fallback, fallback]
    let mut flip = false;
    care.solve_cold(&a1, &b1, Weight::dense(&qm).unwrap(), &rm, &opts)
        .unwrap();
    // x and x' alternate: no trajectory to extrapolate along, each solve starts from the
    // other's solution (the trajectory/ stages below extrapolate along consecutive states).
    let alt_opts = CareOptions {
        extrapolation_order: 0,
        ..opts
    };
    stats.push(measure(
        "controller/care_warm_antistabilizing",
        budget,
        || {
            flip = !flip;
            let (a, b) = if flip { (&a2, &b2) } else { (&a1, &b1) };
            let rep = care
                .solve_warm_antistabilizing(
                    black_box(a),
                    b,
                    Weight::dense(&qm).unwrap(),
                    &rm,
                    &alt_opts,
                )
                .unwrap();
            count(rep, &mut warm_counts);
        },
    ));
    let warm_minus = warm_counts;
    let mut warm_counts = [0usize; 3];
    care.solve_cold(&a1, &b1, Weight::dense(&qm).unwrap(), &rm, &opts)
        .unwrap();
    flip = false;
    stats.push(measure("controller/care_warm_both", budget, || {
        flip = !flip;
        let (a, b) = if flip { (&a2, &b2) } else { (&a1, &b1) };
        let rep = care
            .solve_warm(black_box(a), b, Weight::dense(&qm).unwrap(), &rm, &opts)
            .unwrap();
        count(rep, &mut warm_counts);
    }));
    let warm_both = warm_counts;

    closed_loop_stages(
        b,
        stats,
        &mut care,
        (&a1, &b1),
        (&s_mat, &k_minus),
        (&qm, &rm),
    );
    SolverFacts {
        cold: cold_rep,
        warm_minus,
        warm_both,
    }
}

type Care = CareWorkspace<Const<40>, Const<20>, Const<80>>;

/// Lyapunov, expm and the finite-time gain on the closed loop Acl = A - S K- at x (A, B:
/// `ab`; S, K-: `sk`; the weights Q, R: `w`), timed with `care` as the flight path leaves it.
fn closed_loop_stages(
    b: &BenchState,
    stats: &mut Vec<Stat>,
    care: &mut Care,
    ab: (&M40, &SMatrix<f64, 40, 20>),
    sk: (&M40, &M40),
    w: (&M40, &SMatrix<f64, 20, 20>),
) {
    let (budget, t, tf, cfg, opts) = (b.budget, b.t, b.tf, &b.cfg, b.cfg.care);
    let ((a1, b1), (s_mat, k_minus), (qm, rm)) = (ab, sk, w);
    // Closed loop Acl = A - S K- at x and the exponent t - Tf.
    let mut acl = Box::new(*a1);
    acl.gemm(-1.0, &s_mat, &k_minus, 1.0);
    let tau = t - tf;
    let mut lws = Box::new(LyapunovWorkspace::new(Const::<40>));
    let mut e = Box::new(M40::zeros());
    let lrep = lyapunov(&mut lws, &acl, &s_mat, LyapunovForm::Standard, &mut e).unwrap();
    eprintln!("Lyapunov residual {:.2e}", lrep.residual);
    stats.push(measure("controller/lyapunov", budget, || {
        black_box(
            lyapunov(
                &mut lws,
                black_box(&acl),
                &s_mat,
                LyapunovForm::Standard,
                &mut e,
            )
            .unwrap(),
        );
    }));
    lws.factor(&acl).unwrap();
    stats.push(measure("controller/lyapunov_stored_schur", budget, || {
        black_box(
            lws.solve_factored(LyapunovForm::Standard, black_box(&s_mat), &mut e)
                .unwrap(),
        );
    }));
    let mut ews = Box::new(ExpmWorkspace::new(Const::<40>));
    let mut phi = Box::new(M40::zeros());
    stats.push(measure("controller/expm_dense", budget, || {
        black_box(expm_scaled(&mut ews, black_box(&acl), tau, &mut phi).unwrap());
    }));
    let tq = Box::new(*lws.schur().1);
    stats.push(measure("controller/expm_quasi_triangular", budget, || {
        black_box(expm_quasi_triangular(&mut ews, black_box(&tq), tau, &mut phi).unwrap());
    }));
    let mut fin = Box::new(FiniteTimeWorkspace::<40>::new());
    let mut kt = Box::new(M40::zeros());
    let fmat = Box::new(M40::from_diagonal(&cfg.f));
    stats.push(measure("controller/finite_time_gain_dense", budget, || {
        black_box(
            fin.gain(black_box(&a1), &s_mat, &k_minus, &fmat, t, tf, &mut kt)
                .unwrap(),
        );
    }));
    // The flight path: K- warm with its closed-loop Schur form left in the workspace.
    care.solve_cold(&a1, &b1, Weight::dense(&qm).unwrap(), &rm, &opts)
        .unwrap();
    care.solve_warm_antistabilizing(&a1, &b1, Weight::dense(&qm).unwrap(), &rm, &opts)
        .unwrap();
    if let Some(cl) = care.current_closed_loop_minus() {
        let (gm, km) = (care.g_matrix(), care.antistabilizing());
        stats.push(measure(
            "controller/finite_time_gain_factored",
            budget,
            || {
                let problem = Problem {
                    closed_loop: black_box(cl),
                    g: gm,
                    k_minus: km,
                    f: &cfg.f,
                    tf,
                };
                black_box(fin.gain_factored(&problem, t, &mut kt).unwrap());
            },
        ));
    }
}

/// What the whole-step stages report besides their times.
struct StepFacts {
    cold_paths: usize,
    warm_counts: [usize; 3],
    h_cold: Health,
    h_warm: Health,
    du: f64,
}

/// The whole `Controller::step`, cold and warm (alternating x / x'), and the cross-check of the
/// command at (t, x): cold step against the warm step from x'.
fn step_stages(b: &BenchState, stats: &mut Vec<Stat>) -> StepFacts {
    let (budget, x, x2, t, dt, cfg) = (b.budget, b.x, b.x2, b.t, b.dt, &b.cfg);
    let mut ctrl = rig::controller(&b.scen);
    let mut cold_paths = 0usize;
    stats.push(measure("controller/step_cold", budget, || {
        ctrl.reset();
        let h = ctrl.step(t, black_box(&x));
        assert!(h.ok(), "{h:?}");
        if h.care_path() == Some(CarePath::Cold) {
            cold_paths += 1;
        }
    }));
    ctrl.reset();
    ctrl.step(t, &x);
    let mut step_counts = [0usize; 3];
    let mut flip = false;
    // Alternating x / x' as above: start from the other's solution, no extrapolation.
    let mut no_extrapolation = ctrl.config().care;
    no_extrapolation.extrapolation_order = 0;
    ctrl.set_care_options(no_extrapolation);
    stats.push(measure("controller/step_warm", budget, || {
        flip = !flip;
        let h = if flip {
            ctrl.step(t + dt, black_box(&x2))
        } else {
            ctrl.step(t, black_box(&x))
        };
        note(&h, &mut step_counts);
    }));

    // Our answer at (t, x) for the cross-check: cold step, then the warm step from x'.
    let mut restored = ctrl.config().care;
    restored.extrapolation_order = cfg.care.extrapolation_order;
    ctrl.set_care_options(restored);
    ctrl.reset();
    let h_cold = ctrl.step(t, &x);
    let u_cold = ctrl.u;
    ctrl.step(t + dt, &x2);
    let h_warm = ctrl.step(t, &x);
    let u_warm = ctrl.u;
    let du = (u_cold - u_warm).norm() / u_cold.norm();
    eprintln!(
        "step u at (t, x): |u| = {:.6e}, cold vs warm relative difference {du:.2e}",
        u_cold.norm()
    );
    StepFacts {
        cold_paths,
        warm_counts: step_counts,
        h_cold,
        h_warm,
        du,
    }
}

/// The criterion bench's states and what their stages report besides their times.
struct TrajectoryFacts {
    points: Vec<rig::TrajectoryPoint>,
    mid: usize,
    seq_warm: [usize; 3],
    seq_step: [usize; 3],
}

/// The criterion bench's states (benches/controller.rs): the first 300 states of the paper's
/// regulation; single-state stages at state 150, warm CARE and the step along the consecutive
/// states (each pass starts with an untimed cold solve at the first state).
fn trajectory_stages(b: &BenchState, stats: &mut Vec<Stat>) -> TrajectoryFacts {
    let (budget, cfg) = (b.budget, &b.cfg);
    let model = &SMS20;
    let mut data = Box::new(Data::<20>::new());
    let mut sd = Box::new(Sdc::<20, 40>::new());
    let qm = Box::new(SMatrix::<f64, 40, 40>::from_diagonal(&cfg.q));
    let rm = Box::new(SMatrix::<f64, 20, 20>::from_diagonal(&cfg.r));
    let opts = cfg.care;
    let mut care = Box::new(CareWorkspace::new(Const::<40>, Const::<20>, Const::<80>).unwrap());
    let mut ctrl = rig::controller(&b.scen);
    let (traj, _) = rig::record_trajectory(300);
    let traj_mid = traj.len() / 2;
    let probs: Vec<(Box<M40>, Box<SMatrix<f64, 40, 20>>)> = traj
        .iter()
        .map(|p| {
            sdc(model, &mut data, &mut sd, &p.x.q, &p.x.qd, cfg.coriolis).unwrap();
            (Box::new(sd.a), Box::new(sd.b))
        })
        .collect();
    let (ma, mb) = (&probs[traj_mid].0, &probs[traj_mid].1);
    stats.push(measure("trajectory/care_cold", budget, || {
        black_box(
            care.solve_cold(black_box(ma), mb, Weight::dense(&qm).unwrap(), &rm, &opts)
                .unwrap(),
        );
    }));
    let mut seq_warm = [0usize; 3];
    stats.push(measure_sequence(
        "trajectory/care_warm_antistabilizing",
        budget,
        probs.len(),
        &mut |k| {
            if k == 0 {
                care.invalidate();
            }
            let rep = care
                .solve_warm_antistabilizing(
                    &probs[k].0,
                    &probs[k].1,
                    Weight::dense(&qm).unwrap(),
                    &rm,
                    &opts,
                )
                .unwrap();
            if k > 0 {
                count(rep, &mut seq_warm);
            }
        },
    ));
    stats.push(measure_sequence(
        "trajectory/care_warm_both",
        budget,
        probs.len(),
        &mut |k| {
            if k == 0 {
                care.invalidate();
            }
            black_box(
                care.solve_warm(
                    &probs[k].0,
                    &probs[k].1,
                    Weight::dense(&qm).unwrap(),
                    &rm,
                    &opts,
                )
                .unwrap(),
            );
        },
    ));
    mid_state_stages(b, stats, &mut care, (ma, mb), (&qm, &rm), traj[traj_mid].t);
    let mut seq_step = [0usize; 3];
    stats.push(measure_sequence(
        "trajectory/sms20_step",
        budget,
        traj.len(),
        &mut |k| {
            if k == 0 {
                ctrl.reset();
            }
            let h = ctrl.step(traj[k].t, black_box(&traj[k].x));
            if k > 0 {
                note(&h, &mut seq_step);
            }
        },
    ));
    TrajectoryFacts {
        points: traj,
        mid: traj_mid,
        seq_warm,
        seq_step,
    }
}

/// Lyapunov and expm at the criterion bench's mid-trajectory state (A, B: `ab`; Q, R: `w`;
/// time `t_mid`).
fn mid_state_stages(
    b: &BenchState,
    stats: &mut Vec<Stat>,
    care: &mut Care,
    ab: (&M40, &SMatrix<f64, 40, 20>),
    w: (&M40, &SMatrix<f64, 20, 20>),
    t_mid: f64,
) {
    let (budget, tf, opts) = (b.budget, b.tf, b.cfg.care);
    let ((ma, mb), (qm, rm)) = (ab, w);
    let mut lws = Box::new(LyapunovWorkspace::new(Const::<40>));
    let mut e = Box::new(M40::zeros());
    let mut ews = Box::new(ExpmWorkspace::new(Const::<40>));
    let mut phi = Box::new(M40::zeros());
    care.solve_cold(ma, mb, Weight::dense(&qm).unwrap(), &rm, &opts)
        .unwrap();
    let mut acl_m = Box::new(*ma);
    acl_m.gemm(-1.0, &care.s_matrix(), care.antistabilizing(), 1.0);
    let s_m = Box::new(care.s_matrix());
    stats.push(measure("trajectory/lyapunov", budget, || {
        black_box(
            lyapunov(
                &mut lws,
                black_box(&acl_m),
                &s_m,
                LyapunovForm::Standard,
                &mut e,
            )
            .unwrap(),
        );
    }));
    stats.push(measure("trajectory/lyapunov_stored_schur", budget, || {
        black_box(
            lws.solve_factored(LyapunovForm::Standard, black_box(&s_m), &mut e)
                .unwrap(),
        );
    }));
    let tau_m = -(tf - t_mid);
    stats.push(measure("trajectory/expm_dense", budget, || {
        black_box(expm_scaled(&mut ews, black_box(&acl_m), tau_m, &mut phi).unwrap());
    }));
    let tq_m = Box::new(*lws.schur().1);
    stats.push(measure("trajectory/expm_quasi_triangular", budget, || {
        black_box(expm_quasi_triangular(&mut ews, black_box(&tq_m), tau_m, &mut phi).unwrap());
    }));
}
