//! The solvers and the whole control step of the 20-DoF robot's finite-time SDRE, on the
//! paper's regulation (section 5.2, Table 3 weights): CARE cold, CARE warm along consecutive
//! 1 ms states (the realistic drift), Lyapunov, the matrix exponential (dense and in the Schur
//! basis) and `Sms20Controller::step` along the first 0.3 s of the manoeuvre.
//!
//!     cargo bench -p bench --bench controller
//!
//! The states are generated once in the setup by running the loop (controller + the
//! controller's own dynamics as plant, `test_support::regulation`). Warm benchmarks
//! time consecutive states: each pass starts with an untimed cold solve at the first state.
//! Medians are in target/criterion/controller/<name>/new/estimates.json.

use controller::dynamics::sdc::{sdc, Sdc};
use controller::linalg::{
    expm_quasi_triangular, expm_scaled, lyapunov, CareOptions, CareWorkspace, ExpmWorkspace,
    LyapunovForm, LyapunovWorkspace, Weight,
};
use controller::models::SMS20;
use controller::regulator::Law;
use controller::{Data, State};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{SMatrix, U20, U40, U80};
use std::hint::black_box;
use std::time::{Duration, Instant};
use test_support::regulation::{paper_config, paper_controller, paper_trajectory};

type M40 = SMatrix<f64, 40, 40>;
type Care = CareWorkspace<U40, U20, U80>;

struct Problem {
    a: Box<M40>,
    b: Box<SMatrix<f64, 40, 20>>,
}

fn problems(traj: &[(f64, State<20>)]) -> Vec<Problem> {
    let coriolis = paper_config(Law::FiniteTimeSdre).coriolis;
    let mut data = Box::new(Data::<20>::new());
    let mut out = Box::new(Sdc::<20, 40>::new());
    traj.iter()
        .map(|(_, x)| {
            sdc(&SMS20, &mut data, &mut out, &x.q, &x.qd, coriolis).unwrap();
            Problem {
                a: Box::new(out.a),
                b: Box::new(out.b),
            }
        })
        .collect()
}

/// Time `iters` consecutive warm calls `f(k)` for k = 1, 2, ... (wrapping to a new pass with an
/// untimed `reset(0)` when the states run out).
fn consecutive<T: ?Sized>(
    iters: u64,
    len: usize,
    st: &mut T,
    mut reset: impl FnMut(&mut T, usize),
    mut f: impl FnMut(&mut T, usize),
) -> Duration {
    let mut total = Duration::ZERO;
    let mut k = len;
    for _ in 0..iters {
        if k >= len {
            reset(st, 0);
            k = 1;
        }
        let t = Instant::now();
        f(st, k);
        total += t.elapsed();
        k += 1;
    }
    total
}

fn bench(c: &mut Criterion) {
    let steps = 300;
    let traj = paper_trajectory(steps, 1e-3);
    let probs = problems(&traj);
    let cfg = paper_config(Law::FiniteTimeSdre);
    let w = Weights {
        q: Box::new(M40::from_diagonal(&cfg.q)),
        r: Box::new(SMatrix::<f64, 20, 20>::from_diagonal(&cfg.r)),
        opts: CareOptions::default(),
    };
    let mut g = c.benchmark_group("controller");
    let mut care = care_benches(&mut g, &probs, &w);
    // At mid-trajectory (t = steps / 2 ms), where the single-state benches run.
    let tau = -(cfg.tf - traj[steps / 2].0);
    closed_loop_benches(&mut g, &mut care, &probs[steps / 2], &w, tau);
    step_bench(&mut g, &traj);
    g.finish();
}

/// The weights and solver options of the paper's problem.
struct Weights {
    q: Box<M40>,
    r: Box<SMatrix<f64, 20, 20>>,
    opts: CareOptions,
}

type Group<'a> = criterion::BenchmarkGroup<'a, criterion::measurement::WallTime>;

/// CARE cold at mid-trajectory and warm along the consecutive states; returns the workspace
/// with the mid-trajectory solution for the closed-loop benches.
fn care_benches(g: &mut Group, probs: &[Problem], w: &Weights) -> Box<Care> {
    let (q, r, opts, steps) = (&w.q, &w.r, w.opts, probs.len());
    // Checked once, as the gain solver checks its weight once when configured: the CARE's
    // calls take it as proof, and the benches time the solves, not the check.
    let qw = Weight::dense(q).unwrap();
    let mut care = Box::new(Care::new(U40, U20, U80).unwrap());
    let mid = &probs[steps / 2];
    g.bench_function("care_cold", |bch| {
        bch.iter(|| {
            care.solve_cold(black_box(&mid.a), &mid.b, qw, &r, &opts)
                .unwrap()
        })
    });
    g.bench_function("care_warm_antistabilizing", |bch| {
        bch.iter_custom(|iters| {
            let mut ws = Box::new(Care::new(U40, U20, U80).unwrap());
            consecutive(
                iters,
                steps,
                &mut *ws,
                |ws, k| {
                    ws.invalidate();
                    ws.solve_warm_antistabilizing(&probs[k].a, &probs[k].b, qw, &r, &opts)
                        .unwrap();
                },
                |ws, k| {
                    black_box(
                        ws.solve_warm_antistabilizing(&probs[k].a, &probs[k].b, qw, &r, &opts)
                            .unwrap(),
                    );
                },
            )
        })
    });
    g.bench_function("care_warm_both", |bch| {
        bch.iter_custom(|iters| {
            let mut ws = Box::new(Care::new(U40, U20, U80).unwrap());
            consecutive(
                iters,
                steps,
                &mut *ws,
                |ws, k| {
                    ws.invalidate();
                    ws.solve_warm(&probs[k].a, &probs[k].b, qw, &r, &opts)
                        .unwrap();
                },
                |ws, k| {
                    black_box(
                        ws.solve_warm(&probs[k].a, &probs[k].b, qw, &r, &opts)
                            .unwrap(),
                    );
                },
            )
        })
    });

    care
}

/// Lyapunov and exponential of the finite-time closed loop Acl = A - S K- at `mid`, exponent
/// `tau` = t - tf.
fn closed_loop_benches(g: &mut Group, care: &mut Care, mid: &Problem, w: &Weights, tau: f64) {
    let (q, r, opts) = (&w.q, &w.r, w.opts);
    care.solve_warm_antistabilizing(&mid.a, &mid.b, Weight::dense(q).unwrap(), &r, &opts)
        .unwrap();
    let s = Box::new(care.s_matrix());
    let acl = Box::new(*mid.a - *s * *care.antistabilizing());
    let mut lws = Box::new(LyapunovWorkspace::<U40>::new(U40));
    let mut x = Box::new(M40::zeros());
    g.bench_function("lyapunov", |bch| {
        bch.iter(|| {
            lyapunov(
                &mut lws,
                black_box(&acl),
                &s,
                LyapunovForm::Standard,
                &mut x,
            )
            .unwrap()
        })
    });
    g.bench_function("lyapunov_stored_schur", |bch| {
        bch.iter(|| {
            lws.solve_factored(LyapunovForm::Standard, black_box(&s), &mut x)
                .unwrap()
        })
    });
    let mut ews = Box::new(ExpmWorkspace::<U40>::new(U40));
    let mut e = Box::new(M40::zeros());
    g.bench_function("expm_dense", |bch| {
        bch.iter(|| expm_scaled(&mut ews, black_box(&acl), tau, &mut e).unwrap())
    });
    let t = Box::new(*lws.schur().1);
    g.bench_function("expm_quasi_triangular", |bch| {
        bch.iter(|| expm_quasi_triangular(&mut ews, black_box(&t), tau, &mut e).unwrap())
    });
}

/// The whole step along the recorded trajectory.
fn step_bench(g: &mut Group, traj: &[(f64, State<20>)]) {
    let steps = traj.len();
    let mut ctrl = paper_controller(Law::FiniteTimeSdre);
    g.bench_function("sms20_step", |bch| {
        bch.iter_custom(|iters| {
            consecutive(
                iters,
                steps,
                &mut *ctrl,
                |ctrl, k| {
                    ctrl.reset();
                    ctrl.step(traj[k].0, &traj[k].1);
                },
                |ctrl, k| {
                    let h = ctrl.step(traj[k].0, black_box(&traj[k].1));
                    debug_assert!(h.ok());
                    black_box(h);
                },
            )
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4))
        .sample_size(20);
    targets = bench
}
criterion_main!(benches);
