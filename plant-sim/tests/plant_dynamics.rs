//! The plant's own dynamics: the articulated-body algorithm against the controller's CRBA and
//! Coriolis vector, conservation laws of free motion, the integrators' orders, the zero-order
//! hold of the open-loop feedback-linearisation test (paper section 5.1) and bad input.
//! Run with `cargo test --release -p plant-sim -- --nocapture` to see the numbers.

use controller::dynamics::coriolis::{coriolis_matrix_pinv, coriolis_vector};
use controller::dynamics::crba::crba;
use controller::dynamics::energy::{kinetic_energy, momentum};
use controller::models::SMS20;
use controller::{Data, Model};
use nalgebra::{SVector, Vector3};
use plant_sim::aba::{aba, invariants, AbaWorkspace, PlantError, PlantInput};
use plant_sim::integrate::{dopri5_step, rk4, rk4_step, Dopri5, Dopri5Config, State};
use plant_sim::plant::{IntegratorChoice, Plant};
use std::time::Instant;
use test_support::Rng;

const N: usize = 20;
type V = SVector<f64, N>;

/// The reference forward dynamics from the controller's code path: M^-1 (tau - c).
fn reference_qdd(model: &Model<N>, data: &mut Data<N>, q: &V, qd: &V, tau: &V) -> V {
    crba(model, data, q).unwrap();
    let m = data.mass;
    coriolis_vector(model, data, q, qd).unwrap();
    m.cholesky()
        .expect("M is positive definite")
        .solve(&(tau - data.coriolis_vector))
}

fn rel(a: &V, b: &V) -> f64 {
    (a - b).norm() / b.norm()
}

/// The plant override of a depleted-fuel scenario: base mass and inertia scaled.
fn scaled_base(scale: f64) -> Model<N> {
    let mut m = SMS20;
    let base = m.joints.iter().position(|j| j.inertia.mass > 0.0).unwrap();
    m.joints[base].inertia.mass *= scale;
    for row in m.joints[base].inertia.inertia_com.iter_mut() {
        for x in row.iter_mut() {
            *x *= scale;
        }
    }
    m
}

#[test]
fn aba_equals_inverse_mass_times_tau_minus_c_at_random_states() {
    let mut rng = Rng::new(0x9E37_79B9_7F4A_7C15);
    let mut ws = Box::new(AbaWorkspace::<N>::new());
    let mut data = Box::new(Data::<N>::new());
    let depleted = scaled_base(0.7);
    let mut worst = 0.0f64;
    for k in 0..200 {
        let model = if k % 2 == 0 { &SMS20 } else { &depleted };
        // |base_ry| < 1.2 keeps the virtual Euler joints away from gimbal lock.
        let q = rng.vector(1.2);
        let qd = rng.vector(1.0);
        let tau = rng.vector(20.0);
        let qdd = aba(model, &mut ws, &q, &qd, &tau).unwrap();
        let r = reference_qdd(model, &mut data, &q, &qd, &tau);
        worst = worst.max(rel(&qdd, &r));
    }
    println!("ABA vs M^-1 (tau - c): worst relative difference {worst:.2e} over 200 states");
    assert!(worst < 1e-10, "{worst:e}");
    assert_ne!(
        aba(
            &SMS20,
            &mut ws,
            &V::zeros(),
            &V::zeros(),
            &V::from_element(1.0)
        )
        .unwrap(),
        aba(
            &depleted,
            &mut ws,
            &V::zeros(),
            &V::zeros(),
            &V::from_element(1.0)
        )
        .unwrap(),
        "the override model is the one used"
    );

    // The ABA's own energy and momentum agree with the controller's.
    let (q, qd) = (rng.vector(1.0), rng.vector(1.0));
    let inv = invariants(&SMS20, &mut ws, &q, &qd).unwrap();
    let e = kinetic_energy(&SMS20, &mut data, &q, &qd).unwrap();
    let h = momentum(&SMS20, &mut data, &q, &qd).unwrap();
    assert!((inv.kinetic_energy - e).abs() <= 1e-12 * e);
    assert!((inv.linear - h.f).norm() <= 1e-12 * h.f.norm());
    assert!((inv.angular - h.m).norm() <= 1e-12 * h.m.norm());

    // A quick timing (printed, not asserted).
    let (q, qd, tau) = (rng.vector(1.0), rng.vector(1.0), rng.vector(10.0));
    let calls = 20_000;
    let t0 = Instant::now();
    let mut acc = 0.0;
    for _ in 0..calls {
        acc += aba(&SMS20, &mut ws, &q, &qd, &tau).unwrap()[7];
    }
    let t_aba = t0.elapsed().as_secs_f64() / calls as f64;
    let t0 = Instant::now();
    for _ in 0..calls {
        acc += reference_qdd(&SMS20, &mut data, &q, &qd, &tau)[7];
    }
    let t_ref = t0.elapsed().as_secs_f64() / calls as f64;
    println!(
        "one ABA call: {:.2} us; CRBA + coriolis_vector + Cholesky solve: {:.2} us ({acc:.1}); workspace {} bytes",
        t_aba * 1e6,
        t_ref * 1e6,
        AbaWorkspace::<N>::BYTES
    );
}

#[test]
fn non_finite_input_gives_an_error_not_a_nan() {
    let mut ws = Box::new(AbaWorkspace::<N>::new());
    let z = V::zeros();
    let mut bad = z;
    bad[4] = f64::NAN;
    assert_eq!(
        aba(&SMS20, &mut ws, &bad, &z, &z),
        Err(PlantError::NonFinite {
            input: PlantInput::Q,
            index: 4
        })
    );
    bad[4] = f64::INFINITY;
    assert_eq!(
        aba(&SMS20, &mut ws, &z, &bad, &z),
        Err(PlantError::NonFinite {
            input: PlantInput::Qd,
            index: 4
        })
    );
    bad[4] = f64::NEG_INFINITY;
    assert_eq!(
        aba(&SMS20, &mut ws, &z, &z, &bad),
        Err(PlantError::NonFinite {
            input: PlantInput::Tau,
            index: 4
        })
    );
    // Finite but extreme input overflows: an error, not a NaN.
    let huge = V::from_element(1e300);
    assert!(matches!(
        aba(&SMS20, &mut ws, &z, &huge, &z),
        Err(PlantError::Overflow)
    ));
    // A massless robot has no articulated inertia.
    let mut empty = SMS20;
    for j in empty.joints.iter_mut() {
        j.inertia = controller::Inertia::ZERO;
    }
    assert!(matches!(
        aba(&empty, &mut ws, &z, &z, &z),
        Err(PlantError::NonPositiveArticulatedInertia { .. })
    ));
    // The plant rejects a bad torque, state or period.
    for choice in [
        IntegratorChoice::Rk4 { substeps: 1 },
        IntegratorChoice::Dopri5(Dopri5Config::default()),
    ] {
        let mut plant = Plant::new(SMS20, choice).unwrap();
        let x = State::zeros();
        let mut u = z;
        u[11] = f64::NAN;
        assert_eq!(
            plant.step(&x, &u, 1e-3),
            Err(PlantError::NonFinite {
                input: PlantInput::Tau,
                index: 11
            })
        );
        assert!(matches!(
            plant.step(&x, &z, f64::NAN),
            Err(PlantError::InvalidStep { .. })
        ));
        assert!(matches!(
            plant.step(&x, &z, -1e-3),
            Err(PlantError::InvalidStep { .. })
        ));
        let xb = State::new(bad, z);
        assert!(matches!(
            plant.step(&xb, &z, 1e-3),
            Err(PlantError::NonFinite {
                input: PlantInput::Q,
                ..
            })
        ));
        let r = plant.step_with(0.0, &x, 1e-3, |_, _| Ok(V::from_element(f64::NAN)));
        assert!(matches!(
            r,
            Err(PlantError::NonFinite {
                input: PlantInput::Tau,
                ..
            })
        ));
        let r = plant.step_with(0.0, &x, 1e-3, |_, _| Err(PlantError::Control("no".into())));
        assert_eq!(r, Err(PlantError::Control("no".into())));
        // After the errors the plant still works.
        assert!(plant.tick(&x, &z).unwrap().is_finite());
    }
    assert!(Dopri5::new(Dopri5Config {
        rtol: f64::NAN,
        ..Dopri5Config::default()
    })
    .is_err());
    assert!(Plant::new(SMS20, IntegratorChoice::Rk4 { substeps: 0 }).is_err());
}

#[test]
fn sms_sim_dynamics_answers_qdd_when_given_tau() {
    let mut rng = Rng::new(77);
    let (q, qd, tau): (V, V, V) = (rng.vector(1.0), rng.vector(1.0), rng.vector(10.0));
    let line = |tau: Option<&[f64]>| {
        let mut v = serde_json::json!({"q": q.as_slice(), "qd": qd.as_slice()});
        if let Some(t) = tau {
            v["tau"] = serde_json::json!(t);
        }
        v.to_string()
    };
    let input = [
        line(Some(tau.as_slice())),
        line(None),
        line(Some(&[1.0, 2.0])),
    ]
    .join("\n");
    let mut out = Vec::new();
    let errors = plant_sim::commands::dynamics::run(&SMS20, input.as_bytes(), &mut out).unwrap();
    assert_eq!(errors, 1);
    let lines: Vec<serde_json::Value> = String::from_utf8(out)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let mut ws = Box::new(AbaWorkspace::<N>::new());
    let want = aba(&SMS20, &mut ws, &q, &qd, &tau).unwrap();
    let got: Vec<f64> = lines[0]["qdd"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(got, want.as_slice());
    assert!(lines[0]["M"].is_array());
    assert!(lines[1].get("qdd").is_none() && lines[1]["M"].is_array());
    let e = lines[2]["error"].as_str().unwrap();
    assert!(
        e.starts_with("line 3:") && e.contains("\"tau\"") && e.contains("expected 20"),
        "{e}"
    );
}

/// Largest relative drifts of kinetic energy, linear and angular momentum along `states`,
/// measured with the controller's (RNEA-based) energy and momentum, independent of the ABA.
fn drifts(states: &[State<N>]) -> (f64, f64, f64) {
    let mut data = Box::new(Data::<N>::new());
    let mut eval = |x: &State<N>| {
        let e = kinetic_energy(&SMS20, &mut data, &x.q, &x.qd).unwrap();
        let h = momentum(&SMS20, &mut data, &x.q, &x.qd).unwrap();
        (e, h.f, h.m)
    };
    let (e0, p0, l0) = eval(&states[0]);
    let (mut de, mut dp, mut dl) = (0.0f64, 0.0f64, 0.0f64);
    for x in &states[1..] {
        let (e, p, l): (f64, Vector3<f64>, Vector3<f64>) = eval(x);
        de = de.max((e - e0).abs() / e0);
        dp = dp.max((p - p0).norm() / p0.norm());
        dl = dl.max((l - l0).norm() / l0.norm());
    }
    (de, dp, dl)
}

#[test]
fn free_motion_conserves_energy_and_momentum() {
    let mut rng = Rng::new(12345);
    let x0 = State::new(rng.vector(0.8), rng.vector(0.5));
    let duration = 3.0;

    // RK4 through the plant at 1 kHz, tau = 0 held.
    let mut plant = Plant::new(SMS20, IntegratorChoice::Rk4 { substeps: 1 }).unwrap();
    let periods = (duration / plant.period()).round() as usize;
    let mut x = x0;
    let mut rk_states = vec![x0];
    for k in 0..periods {
        x = plant.tick(&x, &V::zeros()).unwrap();
        if (k + 1) % 100 == 0 {
            rk_states.push(x);
        }
    }
    let (de, dp, dl) = drifts(&rk_states);
    println!(
        "free motion {duration} s, RK4 h = 1 ms: energy {de:.2e}, linear momentum {dp:.2e}, angular momentum {dl:.2e} (max relative drift)"
    );
    assert!(de < 1e-9 && dp < 1e-9 && dl < 1e-9);

    // Adaptive DP5(4) over the same interval, sampled every 0.1 s (FSAL within a call, the
    // step carried over between calls).
    let mut ws = Box::new(AbaWorkspace::<N>::new());
    let mut f = |_t: f64, s: &State<N>| aba(&SMS20, &mut ws, &s.q, &s.qd, &V::zeros());
    let mut dp5 = Dopri5::new(Dopri5Config {
        rtol: 1e-10,
        atol: 1e-12,
        ..Dopri5Config::default()
    })
    .unwrap();
    let mut x = x0;
    let mut dp_states = vec![x0];
    for k in 0..30 {
        x = dp5
            .integrate(&mut f, 0.1 * k as f64, &x, 0.1 * (k + 1) as f64)
            .unwrap();
        dp_states.push(x);
    }
    let (de, dp, dl) = drifts(&dp_states);
    println!(
        "free motion {duration} s, DP5(4) rtol 1e-10: energy {de:.2e}, linear momentum {dp:.2e}, angular momentum {dl:.2e}; {:?}",
        dp5.stats
    );
    assert!(de < 1e-9 && dp < 1e-9 && dl < 1e-9);
    // The two integrators agree on the trajectory.
    let diff = (x.q - rk_states.last().unwrap().q).amax();
    println!("RK4 vs DP5 final q difference {diff:.2e}");
    assert!(diff < 1e-8);
}

/// q'' = -w^2 q, exact solution known.
fn oscillator_error(
    integrate: impl FnOnce(
        &mut dyn FnMut(f64, &State<2>) -> Result<SVector<f64, 2>, PlantError>,
    ) -> State<2>,
) -> f64 {
    let w = SVector::<f64, 2>::new(1.0, 2.5);
    let mut f = |_t: f64, s: &State<2>| Ok(-s.q.component_mul(&w).component_mul(&w));
    let x = integrate(&mut f);
    let t1 = 3.0;
    let exact_q = SVector::<f64, 2>::from_fn(|i, _| (w[i] * t1).cos());
    let exact_qd = SVector::<f64, 2>::from_fn(|i, _| -w[i] * (w[i] * t1).sin());
    (x.q - exact_q).amax().max((x.qd - exact_qd).amax())
}

fn oscillator_x0() -> State<2> {
    State::new(SVector::from_element(1.0), SVector::zeros())
}

fn dp5_fixed<const M: usize, F>(f: &mut F, x0: &State<M>, t1: f64, steps: usize) -> State<M>
where
    F: FnMut(f64, &State<M>) -> Result<SVector<f64, M>, PlantError>,
{
    let h = t1 / steps as f64;
    let mut x = *x0;
    let mut k1 = State::new(x.qd, f(0.0, &x).unwrap());
    for k in 0..steps {
        let st = dopri5_step(f, k as f64 * h, &x, &k1, h).unwrap();
        x = st.x;
        k1 = st.k_end;
    }
    x
}

#[test]
fn integrators_converge_at_their_order_on_an_oscillator() {
    let rk = |steps: usize| {
        oscillator_error(|f| {
            rk4(
                &mut |t, s: &State<2>| f(t, s),
                0.0,
                &oscillator_x0(),
                3.0,
                steps,
            )
            .unwrap()
        })
    };
    let (e1, e2) = (rk(60), rk(120));
    let p_rk4 = (e1 / e2).log2();
    let dp = |steps: usize| {
        oscillator_error(|f| {
            dp5_fixed(&mut |t, s: &State<2>| f(t, s), &oscillator_x0(), 3.0, steps)
        })
    };
    let (d1, d2) = (dp(30), dp(60));
    let p_dp5 = (d1 / d2).log2();
    println!("oscillator: RK4 h=0.05/0.025 errors {e1:.2e}/{e2:.2e}, order {p_rk4:.2}; DP5 fixed h=0.1/0.05 errors {d1:.2e}/{d2:.2e}, order {p_dp5:.2}");
    assert!((p_rk4 - 4.0).abs() < 0.3, "{p_rk4}");
    assert!((p_dp5 - 5.0).abs() < 0.3, "{p_dp5}");

    // Adaptive: error against tolerance and against the number of steps taken.
    let adaptive = |tol: f64| {
        let mut d = Dopri5::new(Dopri5Config {
            rtol: tol,
            atol: tol,
            ..Dopri5Config::default()
        })
        .unwrap();
        let err = oscillator_error(|f| {
            d.integrate(&mut |t, s: &State<2>| f(t, s), 0.0, &oscillator_x0(), 3.0)
                .unwrap()
        });
        (err, d.stats)
    };
    let mut rows = Vec::new();
    for tol in [1e-5, 1e-7, 1e-9, 1e-11] {
        let (err, st) = adaptive(tol);
        println!(
            "oscillator DP5(4) tol {tol:.0e}: error {err:.2e}, {} accepted + {} rejected steps",
            st.accepted, st.rejected
        );
        assert!(err < 50.0 * tol, "tolerance {tol:e}: error {err:e}");
        rows.push((err, st.accepted as f64));
    }
    let (a, b) = (rows[0], rows[3]);
    let p_obs = (a.0 / b.0).ln() / (b.1 / a.1).ln();
    println!("oscillator DP5(4) adaptive: observed order (error vs steps) {p_obs:.2}");
    assert!(p_obs > 4.0 && p_obs < 6.0, "{p_obs}");
}

#[test]
fn integrators_converge_at_their_order_on_the_robot() {
    let mut rng = Rng::new(2024);
    let x0 = State::new(rng.vector(0.8), rng.vector(0.8));
    let t1 = 1.0;
    let mut ws = Box::new(AbaWorkspace::<N>::new());
    let mut f = |_t: f64, s: &State<N>| aba(&SMS20, &mut ws, &s.q, &s.qd, &V::zeros());
    let reference = rk4(&mut f, 0.0, &x0, t1, 8000).unwrap();
    let err = |x: &State<N>| (x.q - reference.q).amax().max((x.qd - reference.qd).amax());
    let (r1, r2) = (
        err(&rk4(&mut f, 0.0, &x0, t1, 50).unwrap()),
        err(&rk4(&mut f, 0.0, &x0, t1, 100).unwrap()),
    );
    let (d1, d2) = (
        err(&dp5_fixed(&mut f, &x0, t1, 50)),
        err(&dp5_fixed(&mut f, &x0, t1, 100)),
    );
    // DP5's error constant is small: on this state its error is 1e-12 at h = 1/100 and reaches
    // the round-off floor of the comparison (~3e-14, the reference's and the sum's) near
    // h = 1/200, where the observed order would mean nothing. Guard that the finer step's
    // error is well above that floor.
    assert!(
        d2 > 3e-13,
        "DP5 error {d2:e} at h = 1/100 is near round-off"
    );
    let (p_rk4, p_dp5) = ((r1 / r2).log2(), (d1 / d2).log2());
    println!("robot, 1 s free motion vs RK4 h = 1/8000: RK4 h=1/50, 1/100 errors {r1:.2e}/{r2:.2e}, order {p_rk4:.2}; DP5 fixed h=1/50, 1/100 errors {d1:.2e}/{d2:.2e}, order {p_dp5:.2}");
    assert!((p_rk4 - 4.0).abs() < 0.4, "{p_rk4}");
    assert!((p_dp5 - 5.0).abs() < 0.4, "{p_dp5}");

    let mut rows = Vec::new();
    for tol in [1e-8, 1e-11] {
        let mut d = Dopri5::new(Dopri5Config {
            rtol: tol,
            atol: tol,
            ..Dopri5Config::default()
        })
        .unwrap();
        let e = err(&d.integrate(&mut f, 0.0, &x0, t1).unwrap());
        println!(
            "robot DP5(4) tol {tol:.0e}: error {e:.2e}, {} accepted + {} rejected steps",
            d.stats.accepted, d.stats.rejected
        );
        assert!(e < 100.0 * tol);
        rows.push((e, d.stats.accepted as f64));
    }
    let p_obs = (rows[0].0 / rows[1].0).ln() / (rows[1].1 / rows[0].1).ln();
    println!("robot DP5(4) adaptive: observed order (error vs steps) {p_obs:.2}");
    assert!(p_obs > 4.0 && p_obs < 6.0, "{p_obs}");
}

// The open-loop feedback-linearisation test of the paper's section 5.1.
const T: f64 = 5.0;
const T_END: f64 = 10.0;

/// The regulation targets (model README, table of section 5.2), m and rad.
fn theta() -> V {
    let d = std::f64::consts::PI / 180.0;
    V::from_column_slice(&[
        1.0,
        0.0,
        1.0,
        40.0 * d,
        0.0,
        -25.0 * d,
        -60.0 * d,
        -25.0 * d,
        10.0 * d,
        -45.0 * d,
        -15.0 * d,
        25.0 * d,
        0.0,
        -60.0 * d,
        25.0 * d,
        -10.0 * d,
        -45.0 * d,
        15.0 * d,
        -25.0 * d,
        0.0,
    ])
}

/// qdd_des(t) on the segment chosen at the period start `t0`: the cubic's acceleration for a
/// period that starts before T, zero afterwards (so that the discontinuity at T falls on a
/// period boundary and not inside a step).
fn qdd_des(t0: f64, t: f64, th: &V) -> V {
    if t0 < T - 1e-9 {
        th * (6.0 * (T - 2.0 * t) / (T * T * T))
    } else {
        V::zeros()
    }
}

/// tau = M(q) qdd_des + C(q, qd) qd with the paper's C (Eq. 7), the controller's dynamics.
fn fl_torque(data: &mut Data<N>, x: &State<N>, qdd: &V) -> V {
    crba(&SMS20, data, &x.q).unwrap();
    let m = data.mass;
    coriolis_matrix_pinv(&SMS20, data, &x.q, &x.qd).unwrap();
    m * qdd + data.coriolis * x.qd
}

struct FlRun {
    /// Time and joint of the largest acceleration error.
    worst_at: (f64, usize),
    /// max_t |qdd(t) - qdd_des(t)|_inf / peak, sampled at the period boundaries under the
    /// torque acting there.
    acc_error: f64,
    /// The same, per joint relative to its own peak (joints that move).
    acc_error_joint: f64,
    /// |q(10 s) - theta|_inf and |qd(10 s)|_inf.
    final_q: f64,
    final_qd: f64,
}

fn fl_run(rate_hz: f64, per_stage: bool) -> FlRun {
    let th = theta();
    let peak_j = th.map(|x| 6.0 * x.abs() / (T * T));
    let peak = peak_j.amax();
    let mut plant = Plant::new(SMS20, IntegratorChoice::Rk4 { substeps: 1 })
        .unwrap()
        .with_control_rate(rate_hz)
        .unwrap();
    let dt = plant.period();
    let periods = (T_END * rate_hz).round() as usize;
    let mut data = Box::new(Data::<N>::new());
    let mut x = State::<N>::zeros();
    let (mut acc_error, mut acc_error_joint) = (0.0f64, 0.0f64);
    let mut worst_at = (0.0, 0);
    let mut record = |t: f64, e: &V| {
        if e.amax() / peak > acc_error {
            worst_at = (t, e.iamax());
        }
        acc_error = acc_error.max(e.amax() / peak);
        for j in 0..N {
            if peak_j[j] > 0.0 {
                acc_error_joint = acc_error_joint.max(e[j].abs() / peak_j[j]);
            }
        }
    };
    for k in 0..periods {
        let t0 = k as f64 * dt;
        let t1 = (k + 1) as f64 * dt;
        if per_stage {
            // The acceleration at the period start, with the torque of that instant.
            let want = qdd_des(t0, t0, &th);
            let u = fl_torque(&mut data, &x, &want);
            record(t0, &(plant.acceleration(&x, &u).unwrap() - want));
            let data = &mut data;
            let th = &th;
            x = plant
                .step_with(t0, &x, dt, |t, s| {
                    Ok(fl_torque(data, s, &qdd_des(t0, t, th)))
                })
                .unwrap();
            let want = qdd_des(t0, t1, th);
            let u = fl_torque(data, &x, &want);
            record(t1, &(plant.acceleration(&x, &u).unwrap() - want));
        } else {
            let u = fl_torque(&mut data, &x, &qdd_des(t0, t0, &th));
            // At the period start the held torque gives qdd_des(t0) exactly; by the end of the
            // period the state has moved on and qdd_des too: that is the ZOH error.
            record(
                t0,
                &(plant.acceleration(&x, &u).unwrap() - qdd_des(t0, t0, &th)),
            );
            x = plant.step(&x, &u, dt).unwrap();
            record(
                t1,
                &(plant.acceleration(&x, &u).unwrap() - qdd_des(t0, t1, &th)),
            );
        }
    }
    FlRun {
        worst_at,
        acc_error,
        acc_error_joint,
        final_q: (x.q - th).amax(),
        final_qd: x.qd.amax(),
    }
}

#[test]
fn feedback_linearisation_zoh_error_and_per_stage_recompute() {
    let zoh1 = fl_run(1000.0, false);
    let zoh2 = fl_run(2000.0, false);
    let stage = fl_run(1000.0, true);
    for (name, r) in [
        ("ZOH 1 kHz", &zoh1),
        ("ZOH 2 kHz", &zoh2),
        ("per-stage 1 kHz", &stage),
    ] {
        println!(
            "FL {name}: acceleration error {:.3e} of the peak (at t = {:.3} s, joint {}; worst joint {:.3e} of its own peak); at 10 s |q - theta| {:.2e}, |qd| {:.2e}",
            r.acc_error, r.worst_at.0, SMS20.joints[r.worst_at.1].name, r.acc_error_joint, r.final_q, r.final_qd
        );
    }
    let ratio = zoh1.acc_error / zoh2.acc_error;
    println!("FL ZOH error ratio 1 kHz / 2 kHz: {ratio:.3}");
    assert!(
        zoh1.acc_error > 1e-5 && zoh1.acc_error < 3e-2,
        "{}",
        zoh1.acc_error
    );
    assert!(ratio > 1.7 && ratio < 2.3, "{ratio}");
    assert!(stage.acc_error < 1e-9, "{}", stage.acc_error);
    assert!(stage.final_q < 1e-9 && stage.final_qd < 1e-9);
    assert!(zoh1.final_q > 10.0 * stage.final_q);
}

#[test]
fn rk4_step_matches_rk4_and_plant_step() {
    // The plant's ZOH step is one RK4 step of the ABA with the torque held.
    let mut rng = Rng::new(5);
    let x = State::new(rng.vector(0.5), rng.vector(0.5));
    let u = rng.vector(5.0);
    let mut ws = Box::new(AbaWorkspace::<N>::new());
    let mut f = |_t: f64, s: &State<N>| aba(&SMS20, &mut ws, &s.q, &s.qd, &u);
    let a = rk4_step(&mut f, 0.0, &x, 1e-3).unwrap();
    let mut plant = Plant::new(SMS20, IntegratorChoice::Rk4 { substeps: 1 }).unwrap();
    assert_eq!(plant.step(&x, &u, 1e-3).unwrap(), a);
    assert_eq!(plant.evaluations(), 4);
    // DP5 through the plant agrees with RK4 over one period to the methods' accuracy.
    let mut p5 = Plant::new(SMS20, IntegratorChoice::Dopri5(Dopri5Config::default())).unwrap();
    let b = p5.step(&x, &u, 1e-3).unwrap();
    // (relative to the change over the period: light wrist links accelerate fast).
    let (dq, dqd) = (
        (a.q - b.q).amax() / (a.q - x.q).amax(),
        (a.qd - b.qd).amax() / (a.qd - x.qd).amax(),
    );
    println!(
        "one 1 ms period, RK4 vs DP5(4) (default tolerances): relative difference q {dq:.2e}, qd {dqd:.2e}; {:?}",
        p5.adaptive_stats()
    );
    assert!(dq < 1e-7 && dqd < 1e-7);
}
