//! The two-task law of issue 13: the gain solver, the seqlock hand-over and the command law,
//! with its degraded modes, on the paper's regulation of the 20-DoF robot.

mod regulator_common;

use controller::control::arming::{self, ArmError};
use controller::control::command::{CommandLaw, CommandOptions, CommandOptionsError};
use controller::control::gain::{Gain, Stamp};
use controller::control::gain_solver::GainSolver;
use controller::control::handover::{GainHandover, Read};
use controller::dynamics::sdc::{sdc, Sdc};
use controller::linalg::{CareOptions, CarePath, CareWorkspace, Weight};
use controller::models::SMS20;
use controller::regulator::{GainSource, Law, Mode, StepError};
use controller::{CheckedState, Data, State};
use nalgebra::{SMatrix, SVector};
use regulator_common::*;

/// x_ref of the paper's regulation: the target pose at rest.
fn paper_target() -> nalgebra::SVector<f64, 40> {
    controller::paper::regulation_config(Law::FiniteTimeSdre).x_ref
}

type Solver = GainSolver<20, 40, 80>;
type Law20 = CommandLaw<20, 40>;

fn rel(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt();
    let den: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    num / den.max(f64::MIN_POSITIVE)
}

fn solver(law: Law) -> Box<Solver> {
    Box::new(Solver::new(SMS20, paper_config(law)).expect("solver"))
}

fn stamp(tick: u64) -> Stamp {
    Stamp {
        tick,
        t: tick as f64 * 1e-3,
    }
}

/// `x` checked at `at` (a good state of the trajectory).
fn checked(x: &State<20>, at: Stamp) -> CheckedState<'_, 20> {
    x.check(at).expect("a finite state")
}

/// CARE options no solve can meet (nothing is accepted, no warm or Newton step): every CARE
/// fails with NoConvergence.
fn failing_care() -> CareOptions {
    CareOptions {
        tol: 0.0,
        accept: 0.0,
        usable: 0.0,
        max_newton: 0,
        max_warm_iterations: 0,
        ..CareOptions::default()
    }
}

/// X = R^-1 B' K formed independently (nalgebra products, R^-1 as a diagonal matrix).
fn independent_gain(b: &SMatrix<f64, 40, 20>, k: &SMatrix<f64, 40, 40>) -> SMatrix<f64, 20, 40> {
    let r = paper_config(Law::FiniteTimeSdre).r;
    let r_inv = SMatrix::<f64, 20, 20>::from_diagonal(&r.map(|v| 1.0 / v));
    r_inv * b.transpose() * k
}

/// A gain published by the solver and read through the hand-over commands
/// u = X (x_ref - x) at a later state: X equals R^-1 B' K(t) formed independently from the
/// solver's K(t), and u equals X (x_ref - x) of that independent X; the health is fresh with
/// the age of the state the gain came from.
#[test]
fn command_from_a_published_gain_is_x_times_the_error() {
    let traj = paper_trajectory(6, 1e-3);
    let mut s = solver(Law::FiniteTimeSdre);
    let handover = Box::new(GainHandover::<20, 40>::new());
    let mut publisher = handover.publisher().expect("the one publisher");
    let mut law = Box::new(Law20::new(CommandOptions::default()).unwrap());
    for (k, (t, x)) in traj.iter().enumerate().take(3) {
        let at = Stamp {
            tick: k as u64,
            t: *t,
        };
        let rep = s.solve(checked(x, at)).expect("solve");
        assert_eq!(rep.mode, Mode::FiniteTime);
        let serial = publisher.publish(s.gain().unwrap());
        assert_eq!(serial, k as u64 + 1);
    }
    let x_ind = independent_gain(&s.sdc.b, s.riccati_matrix().unwrap());
    let published = *s.gain().unwrap();
    let dg = rel(published.x.as_slice(), x_ind.as_slice());
    assert!(dg < 1e-12, "X vs R^-1 B' K: {dg:e}");

    assert_eq!(law.refresh(&handover), Read::New(3));
    assert_eq!(law.refresh(&handover), Read::Unchanged);
    let (t5, x5) = traj[5];
    let mut u = SVector::<f64, 20>::zeros();
    let h = law.command(checked(&x5, Stamp { tick: 5, t: t5 }), &mut u);
    assert_eq!(h.error, None);
    assert_eq!(h.source, Some(GainSource::Fresh));
    assert_eq!(h.mode, Mode::FiniteTime);
    let age = h.gain_age.unwrap();
    assert_eq!(age.ticks, 3);
    assert!((age.seconds - 3e-3).abs() < 1e-15, "{age:?}");
    let u_ind = x_ind * x5.offset_to(&paper_target());
    let du = rel(u.as_slice(), u_ind.as_slice());
    assert!(du < 1e-12, "u vs independent X (x_ref - x): {du:e}");
    // The copy read through the hand-over is the published gain, bit for bit.
    assert_eq!(law.held_gain().unwrap().x, published.x);
    assert_eq!(law.held_gain().unwrap().state, published.state);
}

/// The single-task step equals the solver + command pieces: its u is the paper-exact
/// R^-1 B' (K(t) dx) and agrees with the published X (x_ref - x) to rounding.
#[test]
fn single_task_step_agrees_with_the_two_pieces() {
    let traj = paper_trajectory(4, 1e-3);
    let mut c = paper_controller(Law::FiniteTimeSdre);
    let mut s = solver(Law::FiniteTimeSdre);
    for (k, (t, x)) in traj.iter().enumerate() {
        let h = c.step(*t, x);
        assert!(h.ok(), "{h:?}");
        assert_eq!(h.source, Some(GainSource::Fresh));
        assert_eq!(h.gain_age.unwrap().ticks, 0);
        let at = Stamp {
            tick: k as u64,
            t: *t,
        };
        s.solve(checked(x, at)).unwrap();
        let mut u = SVector::<f64, 20>::zeros();
        s.gain().unwrap().apply(x, &mut u);
        let du = rel(u.as_slice(), c.u.as_slice());
        assert!(du < 1e-12, "step {k}: {du:e}");
        assert_eq!(s.gain().unwrap().x, c.gain_matrix().unwrap().clone());
    }
}

/// A failed gain solve publishes nothing; the command holds the last good gain bit for bit and
/// says so, with its age; the next good solve is fresh again.
#[test]
fn failed_solve_holds_the_last_good_gain() {
    let traj = paper_trajectory(5, 1e-3);
    let mut s = solver(Law::FiniteTimeSdre);
    let handover = Box::new(GainHandover::<20, 40>::new());
    let mut publisher = handover.publisher().unwrap();
    let mut law = Box::new(Law20::new(CommandOptions::default()).unwrap());
    s.solve(checked(&traj[0].1, stamp(0))).unwrap();
    publisher.publish(s.gain().unwrap());
    let good = *s.gain().unwrap();

    s.set_care_options(failing_care());
    let err = s.solve(checked(&traj[1].1, stamp(1))).unwrap_err();
    assert!(matches!(err, StepError::Solver(_)), "{err:?}");
    publisher.report_failure();
    // The solver's own last good gain is untouched too.
    assert_eq!(s.gain().unwrap(), &good);
    assert!(s.solve(checked(&traj[2].1, stamp(2))).is_err());
    publisher.report_failure();

    law.refresh(&handover);
    let mut u = SVector::<f64, 20>::zeros();
    let x = traj[3].1;
    let h = law.command(checked(&x, stamp(3)), &mut u);
    assert_eq!(h.source, Some(GainSource::Held { failed_solves: 2 }));
    assert_eq!(h.mode, Mode::FiniteTime);
    assert_eq!(h.error, None);
    assert_eq!(h.gain_age.unwrap().ticks, 3);
    let held = law.held_gain().unwrap();
    assert_eq!(held.x, good.x);
    assert_eq!(held.x_ref, good.x_ref);
    assert_eq!(held.state, good.state);
    assert_eq!(u, good.x * x.offset_to(&good.x_ref));
    assert!(u.iter().any(|v| *v != 0.0));

    s.set_care_options(CareOptions::default());
    s.solve(checked(&traj[4].1, stamp(4))).unwrap();
    publisher.publish(s.gain().unwrap());
    law.refresh(&handover);
    let h = law.command(checked(&traj[4].1, stamp(4)), &mut u);
    assert_eq!(h.source, Some(GainSource::Fresh));
    assert_eq!(h.gain_age.unwrap().ticks, 0);
}

/// A gain older than the limit gives way to the LQR gain designed at arming: that gain is
/// R^-1 B' K+ of a fresh cold CARE of A, B frozen at the arming state; just inside the limit
/// the held gain stays.
#[test]
fn a_stale_gain_falls_back_to_the_arming_lqr_gain() {
    let traj = paper_trajectory(3, 1e-3);
    let x0 = traj[0].1;
    let mut s = solver(Law::FiniteTimeSdre);
    let mut law = Box::new(Law20::new(CommandOptions::default()).unwrap());
    let armed = arming::arm(&mut s, &mut law, checked(&x0, stamp(0))).unwrap();
    assert_eq!(armed.first_gain.mode, Mode::FiniteTime);
    assert_eq!(armed.first_gain.care.unwrap().path, CarePath::Cold);
    let lqr = *law.fallback().unwrap();
    assert_eq!(lqr.mode, Mode::Lqr);
    // The first gain is the cold solve of x0 itself, held by the law.
    assert_eq!(law.held_gain().unwrap().state, stamp(0));
    assert_eq!(law.held_gain().unwrap().mode, Mode::FiniteTime);

    // The independent design: SDC at x0, a cold CARE in a workspace of its own, X from K+.
    let mut data = Box::new(Data::<20>::new());
    let mut sd = Box::new(Sdc::<20, 40>::new());
    let cfg = paper_config(Law::Lqr);
    sdc(&SMS20, &mut data, &mut sd, &x0.q, &x0.qd, cfg.coriolis).unwrap();
    let mut care = Box::new(
        CareWorkspace::new(
            nalgebra::Const::<40>,
            nalgebra::Const::<20>,
            nalgebra::Const::<80>,
        )
        .unwrap(),
    );
    let qm = SMatrix::<f64, 40, 40>::from_diagonal(&cfg.q);
    let rm = SMatrix::<f64, 20, 20>::from_diagonal(&cfg.r);
    let rep = care
        .solve_cold(
            &sd.a,
            &sd.b,
            Weight::dense(&qm).unwrap(),
            &rm,
            &CareOptions::default(),
        )
        .unwrap();
    assert_eq!(rep.path, CarePath::Cold);
    let x_lqr = independent_gain(&sd.b, care.stabilizing());
    assert!(rel(lqr.x.as_slice(), x_lqr.as_slice()) < 1e-10);

    // A solved gain at t = 1 ms, then commands at ages just inside and past the limit.
    s.solve(checked(&traj[1].1, stamp(1))).unwrap();
    law.accept(s.gain().unwrap());
    let limit = CommandOptions::default().max_gain_age_s;
    let x = traj[2].1;
    let mut u = SVector::<f64, 20>::zeros();
    let inside = Stamp {
        tick: 1 + 99,
        t: 1e-3 + limit * 0.99,
    };
    let h = law.command(checked(&x, inside), &mut u);
    assert_eq!(h.source, Some(GainSource::Fresh));
    assert_eq!(h.mode, Mode::FiniteTime);
    let past = Stamp {
        tick: 1 + 101,
        t: 1e-3 + limit * 1.01,
    };
    let h = law.command(checked(&x, past), &mut u);
    assert_eq!(h.source, Some(GainSource::Fallback));
    assert_eq!(h.mode, Mode::Lqr);
    assert_eq!(h.error, None);
    assert_eq!(h.gain_age.unwrap().ticks, 101);
    let u_ind = x_lqr * x.offset_to(&paper_target());
    let du = rel(u.as_slice(), u_ind.as_slice());
    assert!(du < 1e-10, "fallback u vs fresh LQR design: {du:e}");
}

/// Zero force only for a bad state, a non-finite command, or no gain at all: an armed law
/// with nothing published uses the fallback; a held stale gain without a fallback still
/// regulates.
#[test]
fn zero_force_only_for_a_bad_state_a_bad_command_or_no_gain() {
    let traj = paper_trajectory(2, 1e-3);
    let x = traj[1].1;
    let mut u = SVector::<f64, 20>::repeat(1.0);
    let mut law = Box::new(Law20::new(CommandOptions::default()).unwrap());
    let h = law.command(checked(&x, stamp(1)), &mut u);
    assert_eq!(
        (h.mode, h.source, h.error),
        (Mode::Safe, None, Some(StepError::NoGain))
    );
    assert!(u.iter().all(|v| *v == 0.0));

    // Unarmed, a gain far past the limit is held (a stale SDRE gain beats zero force).
    let mut s = solver(Law::FiniteTimeSdre);
    s.solve(checked(&traj[0].1, stamp(0))).unwrap();
    law.accept(s.gain().unwrap());
    let h = law.command(checked(&x, stamp(10_000)), &mut u);
    assert_eq!(h.source, Some(GainSource::Held { failed_solves: 0 }));
    assert_eq!(h.gain_age.unwrap().ticks, 10_000);
    assert!(u.iter().any(|v| *v != 0.0));

    // A fallback designed (the fallback half of arming), nothing published: the fallback.
    let mut armed = Box::new(Law20::new(CommandOptions::default()).unwrap());
    let first = checked(&traj[0].1, stamp(0));
    armed.set_fallback(s.arm(first).unwrap());
    let h = armed.command(checked(&x, stamp(1)), &mut u);
    assert_eq!(h.source, Some(GainSource::Fallback));
    assert_eq!(h.gain_age, None);
    assert!(u.iter().any(|v| *v != 0.0));

    // A bad state: the entry check names the entry of x = [q; qd] (or the time), and the law
    // gives the safe command even with a gain.
    for (i, bad) in [(3, f64::NAN), (27, f64::INFINITY)] {
        let mut xb = x;
        if i < 20 {
            xb.q[i] = bad;
        } else {
            xb.qd[i - 20] = bad;
        }
        let e = xb.check(stamp(2)).unwrap_err();
        assert_eq!(e, StepError::NonFiniteState { index: i });
        let h = law.safe_command(stamp(2), e, &mut u);
        assert_eq!(h.error, Some(StepError::NonFiniteState { index: i }));
        assert_eq!(h.mode, Mode::Safe);
        assert_eq!(
            h.gain_age.unwrap().ticks,
            2,
            "the held gain's age is reported"
        );
        assert!(u.iter().all(|v| *v == 0.0));
    }
    let nan_time = Stamp {
        tick: 2,
        t: f64::NAN,
    };
    assert_eq!(x.check(nan_time).unwrap_err(), StepError::NonFiniteTime);
    // A finite state whose command overflows.
    let huge = State::new(SVector::repeat(-1e306), SVector::repeat(-1e306));
    let h = law.command(checked(&huge, stamp(2)), &mut u);
    assert_eq!(h.error, Some(StepError::NonFiniteCommand));
    assert!(u.iter().all(|v| *v == 0.0));
}

/// Arming says which stage failed, and leaves no fallback behind it: a state rejected at the
/// entry designs nothing; a fallback whose CARE fails replaces the previous fallback by none.
#[test]
fn arming_reports_the_stage_that_failed() {
    let traj = paper_trajectory(1, 1e-3);
    let x0 = traj[0].1;
    let mut c = paper_controller(Law::FiniteTimeSdre);
    let mut bad = x0;
    bad.qd[2] = f64::NAN;
    assert_eq!(
        c.arm(0.0, &bad),
        Err(ArmError::State(StepError::NonFiniteState { index: 22 }))
    );
    assert_eq!(
        c.arm(f64::INFINITY, &x0),
        Err(ArmError::State(StepError::NonFiniteTime))
    );
    assert!(c.command_law().fallback().is_none());

    let mut s = solver(Law::FiniteTimeSdre);
    let mut law = Box::new(Law20::new(CommandOptions::default()).unwrap());
    arming::arm(&mut s, &mut law, checked(&x0, stamp(0))).unwrap();
    assert!(law.fallback().is_some() && law.held_gain().is_some());
    s.set_care_options(failing_care());
    let e = arming::arm(&mut s, &mut law, checked(&x0, stamp(0))).unwrap_err();
    assert!(
        matches!(e, ArmError::Fallback(StepError::Solver(_))),
        "{e:?}"
    );
    assert!(
        law.fallback().is_none(),
        "a failed arming keeps no fallback"
    );
}

/// The single-task step on a failed solve holds the last good gain (not zero force), and a bad
/// state no longer throws the warm start away.
#[test]
fn single_task_step_holds_on_a_failed_solve_and_keeps_the_warm_start() {
    let traj = paper_trajectory(6, 1e-3);
    let mut c = paper_controller(Law::FiniteTimeSdre);
    for (t, x) in &traj[..3] {
        assert!(c.step(*t, x).ok());
    }
    let good = *c.gain_matrix().unwrap();
    c.set_care_options(failing_care());
    let (t, x) = traj[3];
    let h = c.step(t, &x);
    assert!(matches!(h.error, Some(StepError::Solver(_))), "{h:?}");
    assert_eq!(h.source, Some(GainSource::Held { failed_solves: 1 }));
    assert_eq!(h.mode, Mode::FiniteTime);
    assert_eq!(h.gain_age.unwrap().ticks, 1);
    assert_eq!(c.u, good * x.offset_to(&paper_target()));
    c.set_care_options(CareOptions::default());
    // The failed CARE holds no solution: its next solve runs cold, and is fresh.
    let h = c.step(traj[4].0, &traj[4].1);
    assert!(h.ok(), "{h:?}");
    assert_eq!(h.care_path(), Some(CarePath::Cold));
    // A bad state: the safe command, and the warm start survives.
    let mut bad = traj[5].1;
    bad.q[0] = f64::NAN;
    let h = c.step(traj[5].0, &bad);
    assert_eq!(h.mode, Mode::Safe);
    let h = c.step(traj[5].0, &traj[5].1);
    assert_eq!(h.care_path(), Some(CarePath::Warm), "{h:?}");
}

#[test]
fn command_options_are_checked() {
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        match Law20::new(CommandOptions {
            max_gain_age_s: bad,
        }) {
            Err(CommandOptionsError::MaxGainAge { value }) => {
                assert_eq!(value.to_bits(), bad.to_bits())
            }
            Ok(_) => panic!("max_gain_age_s = {bad} accepted"),
        }
    }
}

/// A gain whose every entry (X, x_ref, tick, t) encodes the serial `n`.
fn serial_gain(n: u64, g: &mut Gain<20, 40>) {
    g.x.fill(n as f64);
    g.x_ref.fill(-(n as f64));
    g.state = Stamp {
        tick: n,
        t: n as f64 * 1e-3,
    };
    g.mode = Mode::FiniteTime;
}

/// The serial a copy encodes if it is one publication's words, else `None` (torn).
fn consistent_serial(g: &Gain<20, 40>) -> Option<u64> {
    let n = g.serial;
    let ok = g.x.iter().all(|v| *v == n as f64)
        && g.x_ref.iter().all(|v| *v == -(n as f64))
        && g.state.tick == n
        && g.state.t == n as f64 * 1e-3;
    ok.then_some(n)
}

#[test]
fn the_torn_gain_detector_sees_a_mixed_copy() {
    let mut g = Gain::<20, 40>::zeroed();
    serial_gain(7, &mut g);
    g.serial = 7;
    assert_eq!(consistent_serial(&g), Some(7));
    g.x[(19, 39)] = 8.0;
    assert_eq!(consistent_serial(&g), None);
}

/// Many thousands of hand-overs under contention: one writer publishing back to back, two
/// readers copying continuously; every accepted copy is one publication's words, serials
/// never go backwards, and the readers saw most of the publications.
#[test]
fn handover_under_contention_never_yields_a_torn_gain() {
    const PUBLICATIONS: u64 = 20_000;
    let handover = Box::new(GainHandover::<20, 40>::new());
    let done = std::sync::atomic::AtomicBool::new(false);
    let results = std::thread::scope(|sc| {
        let h = &*handover;
        let done = &done;
        let readers: Vec<_> = (0..2)
            .map(|_| {
                sc.spawn(move || {
                    let mut dst = Box::new(Gain::<20, 40>::zeroed());
                    let (mut held, mut new, mut busy, mut torn) = (0u64, 0u64, 0u64, 0u64);
                    loop {
                        let finished = done.load(std::sync::atomic::Ordering::Acquire);
                        match h.read_newest(held, &mut dst) {
                            Read::New(n) => {
                                match consistent_serial(&dst) {
                                    Some(m) if m == n && n > held => {}
                                    _ => torn += 1,
                                }
                                held = n;
                                new += 1;
                            }
                            Read::Busy => busy += 1,
                            Read::Empty | Read::Unchanged => {}
                        }
                        if finished {
                            break (held, new, busy, torn);
                        }
                    }
                })
            })
            .collect();
        let mut publisher = h.publisher().unwrap();
        assert!(h.publisher().is_none(), "a second writer");
        let mut g = Box::new(Gain::<20, 40>::zeroed());
        for n in 1..=PUBLICATIONS {
            serial_gain(n, &mut g);
            assert_eq!(publisher.publish(&g), n);
            if n % 64 == 0 {
                std::thread::yield_now();
            }
        }
        done.store(true, std::sync::atomic::Ordering::Release);
        readers
            .into_iter()
            .map(|r| r.join().unwrap())
            .collect::<Vec<_>>()
    });
    for (held, new, busy, torn) in results {
        println!("reader: {new} new copies, {busy} busy, last serial {held}");
        assert_eq!(torn, 0, "torn or out-of-order gains accepted");
        assert_eq!(
            held, PUBLICATIONS,
            "the reader ends on the last publication"
        );
        assert!(new >= 100, "too few hand-overs exercised: {new}");
    }
    assert!(handover.publisher().is_some(), "the writer was released");
}

/// The seqlock on its own, for a payload other than a gain (the bridge's state snapshot): no
/// copy before the first round; while a writer rewrites two words with one value as fast as it
/// can (until the reader has accepted a thousand copies), every accepted copy has both words of
/// one round, and the rounds it saw never go backwards.
#[test]
fn seqlock_hands_out_whole_rounds_of_any_payload() {
    use controller::control::handover::{load64, store64, word64, SeqLock};
    use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
    let lock = SeqLock::new();
    let words = [word64(), word64()];
    assert_eq!(
        lock.try_read(|| load64(&words[0])),
        None,
        "nothing written yet"
    );
    let (done, accepted) = (AtomicBool::new(false), AtomicU64::new(0));
    let rounds = std::thread::scope(|sc| {
        sc.spawn(|| {
            let mut last = 0u64;
            while !done.load(Ordering::Acquire) {
                if let Some((a, b)) = lock.try_read(|| (load64(&words[0]), load64(&words[1]))) {
                    assert_eq!(a, b, "a copy mixing two rounds");
                    assert!(a >= last, "round {a} after round {last}");
                    last = a;
                    accepted.fetch_add(1, Ordering::Relaxed);
                }
            }
        });
        let mut k = 0u64;
        while accepted.load(Ordering::Relaxed) < 1000 {
            k += 1;
            lock.write(|| {
                store64(&words[0], k);
                store64(&words[1], k);
            });
        }
        done.store(true, Ordering::Release);
        k
    });
    println!("{rounds} rounds written while the reader accepted 1000 copies");
    assert_eq!(
        lock.try_read(|| (load64(&words[0]), load64(&words[1]))),
        Some((rounds, rounds)),
        "a quiet lock reads the last round whole"
    );
}
