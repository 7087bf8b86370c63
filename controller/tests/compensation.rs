//! Gain freshness (issue 25, item 2), each piece against an independent truth: the state
//! prediction against the exact solution of the same linear model (nalgebra's matrix
//! exponential of the augmented closed loop), the command's extrapolation against X(t) formed
//! directly for a gain linear in time, the latency estimate against a sort of the same window,
//! and the solve for the expected use against a plain solve stamped at that time.

use controller::control::command::{CommandLaw, CommandOptions};
use controller::control::compensation::{
    Compensated, Compensation, CompensationError, Extrapolation, GainInterpolation, LatencyOptions,
    SolveTime, StatePrediction, MAX_EXTRAPOLATION,
};
use controller::control::gain::{Gain, Stamp};
use controller::control::gain_solver::GainSolver;
use controller::control::health::{GainAge, GainSource, Mode};
use controller::control::latency::LatencyEstimate;
use controller::control::prediction::PredictionWorkspace;
use controller::models::SMS20;
use controller::regulator::Law;
use controller::{Sdc, State};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use test_support::Rng;

const N: usize = 3;
const NX: usize = 6;

fn ms(seconds: f64) -> GainAge {
    GainAge { ticks: 0, seconds }
}

/// A random SDC pair of the paper's structure: A = [0 I; 0 A22], B = [0; M^-1] with M^-1
/// symmetric positive definite.
fn random_sdc(rng: &mut Rng) -> Sdc<N, NX> {
    let mut sdc = Sdc::<N, NX>::new();
    let a22 = rng.smatrix::<N, N>(2.0);
    let l = rng.smatrix::<N, N>(1.0);
    let minv = l * l.transpose() + SMatrix::<f64, N, N>::identity();
    sdc.a.fixed_view_mut::<N, N>(N, N).copy_from(&a22);
    sdc.b.fixed_view_mut::<N, N>(N, 0).copy_from(&minv);
    sdc
}

fn gain_with(x: SMatrix<f64, N, NX>, x_ref: SVector<f64, NX>, t: f64) -> Gain<N, NX> {
    Gain {
        x,
        x_ref,
        state: Stamp { tick: 0, t },
        mode: Mode::FiniteTime,
        horizon_end: 100.0,
        ..Gain::zeroed()
    }
}

/// exp(h M) z0 for the augmented closed loop z = [x; 1], z' = [A - B X, B X x_ref; 0, 0] z.
fn exact_prediction(sdc: &Sdc<N, NX>, g: &Gain<N, NX>, x0: &State<N>, h: f64) -> DVector<f64> {
    let bx = sdc.b * g.x;
    let mut m = DMatrix::<f64>::zeros(NX + 1, NX + 1);
    m.view_mut((0, 0), (NX, NX)).copy_from(&(sdc.a - bx));
    m.view_mut((0, NX), (NX, 1)).copy_from(&(bx * g.x_ref));
    let mut z0 = DVector::<f64>::zeros(NX + 1);
    z0.rows_mut(0, N).copy_from(&x0.q);
    z0.rows_mut(N, N).copy_from(&x0.qd);
    z0[NX] = 1.0;
    (m * h).exp() * z0
}

#[test]
fn prediction_matches_the_exact_solution_of_the_same_linear_model() {
    let mut rng = Rng::new(25);
    let mut ws = PredictionWorkspace::<N>::ZEROED;
    for case in 0..20 {
        let sdc = random_sdc(&mut rng);
        let g = gain_with(rng.smatrix(1.0), rng.vector(1.0), 0.0);
        let x0 = State::new(rng.vector(1.0), rng.vector(1.0));
        // 1 ms to 100 ms: one substep, a few, and many (not a multiple of the 2 ms substep).
        for h in [0.001, 0.013, 0.05, 0.1] {
            ws.predict(&sdc, &g, &x0, h).unwrap();
            let exact = exact_prediction(&sdc, &g, &x0, h);
            let got: Vec<f64> = ws.x.iter().copied().collect();
            let err = got
                .iter()
                .zip(exact.iter())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let scale = exact.amax().max(1.0);
            // RK4 with substeps of at most 2 ms: local error ~ (|lambda| h)^5 / 120.
            assert!(
                err <= 1e-9 * scale,
                "case {case}, h = {h}: |RK4 - exp| = {err:e} (scale {scale})"
            );
        }
    }
}

#[test]
fn prediction_of_no_time_is_the_snapshot_and_a_bad_horizon_is_an_error() {
    let mut rng = Rng::new(7);
    let sdc = random_sdc(&mut rng);
    let g = gain_with(rng.smatrix(1.0), rng.vector(1.0), 0.0);
    let x0 = State::new(rng.vector(1.0), rng.vector(1.0));
    let mut ws = PredictionWorkspace::<N>::ZEROED;
    ws.predict(&sdc, &g, &x0, 0.0).unwrap();
    assert_eq!(ws.x, x0);
    for bad in [-0.001, f64::NAN, f64::INFINITY] {
        assert!(ws.predict(&sdc, &g, &x0, bad).is_err(), "horizon {bad}");
    }
}

/// Two gains of a gain X(t) = X0 + (t - t0) D that is exactly linear in time, handed to the
/// law; with [`GainInterpolation::Extrapolate`] its command at t must be X(t) (x_ref - x).
fn linear_gains(
    rng: &mut Rng,
    interpolation: GainInterpolation,
) -> (
    CommandLaw<N, NX>,
    impl Fn(f64) -> SMatrix<f64, N, NX>,
    SVector<f64, NX>,
) {
    let (x0, d) = (rng.smatrix::<N, NX>(1.0), rng.smatrix::<N, NX>(10.0));
    let x_of = move |t: f64| x0 + d * (t - 1.0);
    let x_ref = rng.vector::<NX>(1.0);
    let mut law = CommandLaw::<N, NX>::new(CommandOptions::default()).unwrap();
    for t in [1.0, 1.005] {
        let mut g = gain_with(x_of(t), x_ref, t);
        g.compensation.interpolation = interpolation;
        law.accept(&g);
    }
    (law, x_of, x_ref)
}

#[test]
fn extrapolation_is_exact_for_a_gain_linear_in_time() {
    let mut rng = Rng::new(11);
    let (mut law, x_of, x_ref) = linear_gains(&mut rng, GainInterpolation::Extrapolate);
    let x = State::new(rng.vector(1.0), rng.vector(1.0));
    // Within the extrapolation's reach: 0 to 2 spacings past the newest gain.
    for t in [1.005, 1.006, 1.0075, 1.01, 1.015] {
        let mut u = SVector::<f64, N>::zeros();
        let h = law.command(x.check(Stamp { tick: 0, t }).unwrap(), &mut u);
        let want = x_of(t) * (x_ref - x.to_vector::<NX>());
        let err = (u - want).amax();
        assert!(
            err <= 1e-12 * want.amax(),
            "t = {t}: |u - X(t) dx| = {err:e}"
        );
        let c = h
            .compensation
            .expect("a fresh gain's command reports its compensation");
        let Extrapolation::Linear { fraction } = c.extrapolation else {
            panic!("t = {t}: not extrapolated: {c:?}");
        };
        assert!(
            (fraction - (t - 1.005) / 0.005).abs() < 1e-9,
            "t = {t}: s = {fraction}"
        );
        assert_eq!(h.source, Some(GainSource::Fresh));
    }
    // Past the reach: held at MAX_EXTRAPOLATION spacings.
    let mut u = SVector::<f64, N>::zeros();
    law.command(x.check(Stamp { tick: 0, t: 1.04 }).unwrap(), &mut u);
    let want = x_of(1.005 + MAX_EXTRAPOLATION * 0.005) * (x_ref - x.to_vector::<NX>());
    assert!((u - want).amax() <= 1e-12 * want.amax());
}

#[test]
fn a_held_gain_commands_its_own_x_bit_for_bit() {
    let mut rng = Rng::new(12);
    let (mut law, x_of, x_ref) = linear_gains(&mut rng, GainInterpolation::Hold);
    let x = State::new(rng.vector(1.0), rng.vector(1.0));
    let mut u = SVector::<f64, N>::zeros();
    let h = law.command(x.check(Stamp { tick: 0, t: 1.008 }).unwrap(), &mut u);
    let mut want = SVector::<f64, N>::zeros();
    want.gemv(1.0, &x_of(1.005), &x.offset_to(&x_ref), 0.0);
    assert_eq!(u, want);
    let c = h.compensation.unwrap();
    assert_eq!(c.extrapolation, Extrapolation::None);
    assert_eq!(c.gain, Compensated::NONE);
}

#[test]
fn the_first_use_of_each_gain_is_its_observed_latency() {
    let mut rng = Rng::new(13);
    let (mut law, _, _) = linear_gains(&mut rng, GainInterpolation::Hold);
    let x = State::new(rng.vector(1.0), rng.vector(1.0));
    assert_eq!(law.take_first_use(), None, "not commanded with yet");
    let mut u = SVector::<f64, N>::zeros();
    for (tick, t) in [(7, 1.012), (8, 1.013)] {
        law.command(x.check(Stamp { tick, t }).unwrap(), &mut u);
    }
    let age = law.take_first_use().expect("first use observed");
    assert!((age.seconds - 0.007).abs() < 1e-12, "{age:?}");
    assert_eq!(age.ticks, 7);
    assert_eq!(law.take_first_use(), None, "taken once");
}

#[test]
fn latency_estimate_is_the_percentile_of_its_window() {
    let options = LatencyOptions {
        percentile: 0.9,
        window: 16,
        initial_s: 0.004,
        max_s: 0.05,
    };
    let mut est = LatencyEstimate::new(options);
    assert_eq!(
        est.expected().seconds,
        0.004,
        "before the first observation"
    );
    let mut rng = Rng::new(3);
    let mut seen = Vec::new();
    for k in 0..40 {
        let s = 0.001 + 0.06 * rng.uniform();
        est.observe(ms(s));
        seen.push(s.min(options.max_s));
        // Ignored: no time, a clock that went back.
        est.observe(ms(f64::NAN));
        est.observe(ms(-0.001));
        let window: Vec<f64> = seen.iter().rev().take(16).copied().collect();
        let mut sorted = window.clone();
        sorted.sort_by(f64::total_cmp);
        let rank = (0.9 * sorted.len() as f64).ceil() as usize;
        assert_eq!(est.expected().seconds, sorted[rank - 1], "after {k}");
        assert_eq!(est.len(), window.len());
    }
    // A report seen twice counts once.
    let mut est = LatencyEstimate::new(LatencyOptions {
        percentile: 1.0,
        window: 4,
        ..options
    });
    est.observe_report(1, ms(0.010));
    est.observe_report(1, ms(0.010));
    est.observe_report(2, ms(0.020));
    assert_eq!(est.len(), 2);
    assert_eq!(est.expected().seconds, 0.020);
}

#[test]
fn compensation_checks_name_the_field_and_codes_round_trip() {
    let bad = |f: fn(&mut LatencyOptions)| {
        let mut c = Compensation::ALL;
        f(&mut c.latency);
        c.check().unwrap_err()
    };
    assert_eq!(
        bad(|l| l.percentile = 0.0),
        CompensationError::Percentile { value: 0.0 }
    );
    assert_eq!(
        bad(|l| l.window = 0),
        CompensationError::Window { value: 0 }
    );
    assert_eq!(
        bad(|l| l.max_s = 2.0),
        CompensationError::MaxLatency { value: 2.0 }
    );
    assert_eq!(
        bad(|l| l.initial_s = 0.5),
        CompensationError::InitialLatency { value: 0.5 }
    );
    assert!(Compensation::NONE.check().is_ok() && Compensation::ALL.check().is_ok());
    let mut codes = Vec::new();
    for solve_time in [SolveTime::Snapshot, SolveTime::ExpectedUse] {
        for state in [StatePrediction::Snapshot, StatePrediction::SdcModel] {
            for interpolation in [GainInterpolation::Hold, GainInterpolation::Extrapolate] {
                let c = Compensated {
                    solve_time,
                    state,
                    interpolation,
                };
                assert_eq!(Compensated::from_code(c.code()), Some(c));
                codes.push(c.code());
            }
        }
    }
    codes.sort();
    codes.dedup();
    assert_eq!(codes.len(), 8);
    assert_eq!(Compensated::from_code(8), None);
}

type Solver = GainSolver<20, 40, 80>;

fn armed_solver(c: &Compensation, x0: &State<20>) -> Box<Solver> {
    let config = test_support::regulation::paper_config(Law::FiniteTimeSdre);
    let mut s = Box::new(Solver::new(SMS20, config).unwrap());
    s.set_compensation(c).unwrap();
    s.solve(x0.check(Stamp { tick: 0, t: 0.0 }).unwrap())
        .unwrap();
    s
}

/// K(t) for the expected use: the gain of state x at t solved with a lead L is the gain of the
/// same state stamped t + L (the same warm start, the same arithmetic), and it ages from t.
#[test]
fn a_solve_for_the_expected_use_is_the_gain_of_that_time() {
    let x0 = test_support::regulation::paper_trajectory(50, 0.001)[49].1;
    let lead = GainAge {
        ticks: 20,
        seconds: 0.020,
    };
    let (t, tick) = (0.5, 500);
    let expected_use = Compensation {
        solve_time: SolveTime::ExpectedUse,
        ..Compensation::NONE
    };
    let mut led = armed_solver(&expected_use, &x0);
    let mut plain = armed_solver(&Compensation::NONE, &x0);
    let rep = led
        .solve_for(x0.check(Stamp { tick, t }).unwrap(), lead)
        .unwrap();
    plain
        .solve(x0.check(Stamp { tick, t: t + 0.020 }).unwrap())
        .unwrap();
    let (g, p) = (led.gain().unwrap(), plain.gain().unwrap());
    assert_eq!(g.x, p.x);
    assert_eq!(g.state, Stamp { tick, t });
    assert_eq!(g.lead, lead);
    assert_eq!(g.solved_for(), t + 0.020);
    assert_eq!(rep.compensation.solve_time, SolveTime::ExpectedUse);
    assert_eq!(rep.time_to_go, led.config().tf - (t + 0.020));
    // No lead asked: the snapshot's own gain, whatever the compensation.
    let mut none = armed_solver(&expected_use, &x0);
    none.solve_for(x0.check(Stamp { tick, t }).unwrap(), GainAge::ZERO)
        .unwrap();
    let mut own = armed_solver(&Compensation::NONE, &x0);
    own.solve(x0.check(Stamp { tick, t }).unwrap()).unwrap();
    assert_eq!(none.gain().unwrap().x, own.gain().unwrap().x);
    assert_eq!(none.gain().unwrap().compensation, Compensated::NONE);
}
