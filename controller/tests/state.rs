//! The state type x = [q; qd]: its one check at the controller's entry (the errors name the
//! entry of x, then the time), its stacking against nalgebra's own, and the seqlock that hands
//! the checked state from the command task to the gain task.

use controller::control::gain::Stamp;
use controller::control::state_handover::StateHandover;
use controller::regulator::StepError;
use controller::State;
use nalgebra::SVector;
use std::sync::atomic::{AtomicBool, Ordering};
use test_support::Rng;

fn at(tick: u64) -> Stamp {
    Stamp {
        tick,
        t: tick as f64 * 1e-3,
    }
}

fn random_state(rng: &mut Rng) -> State<20> {
    State::new(rng.vector::<20>(2.0), rng.vector::<20>(1.0))
}

/// The check names the first non-finite entry by its index in x = [q; qd] (q first), before the
/// time; a finite state with a finite time passes and carries its stamp.
#[test]
fn the_check_names_the_first_bad_entry_of_x_then_the_time() {
    let mut rng = Rng::new(3);
    let x = random_state(&mut rng);
    let ok = x.check(at(7)).expect("finite");
    assert_eq!(ok.at(), at(7));
    assert_eq!(ok.state(), &x);
    for index in [0, 5, 19, 20, 27, 39] {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut xb = x;
            if index < 20 {
                xb.q[index] = bad;
            } else {
                xb.qd[index - 20] = bad;
            }
            // A later bad entry and a bad time do not change which error is named.
            xb.qd[19] = if index == 39 { bad } else { f64::NAN };
            let nan_time = Stamp {
                tick: 1,
                t: f64::NAN,
            };
            assert_eq!(
                xb.check(nan_time).unwrap_err(),
                StepError::NonFiniteState { index },
                "entry {index} = {bad}"
            );
        }
    }
    for t in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(
            x.check(Stamp { tick: 0, t }).unwrap_err(),
            StepError::NonFiniteTime
        );
    }
}

/// Stacking and splitting agree with nalgebra's own rows of the stacked vector, and the state
/// error x_ref - x is nalgebra's subtraction of the stacked vector, bit for bit.
#[test]
fn stacking_splitting_and_the_error_match_the_stacked_vector() {
    let mut rng = Rng::new(5);
    for _ in 0..20 {
        let x = random_state(&mut rng);
        let v: SVector<f64, 40> = x.to_vector();
        assert_eq!(v.fixed_rows::<20>(0), x.q);
        assert_eq!(v.fixed_rows::<20>(20), x.qd);
        assert_eq!(State::<20>::from_vector(&v), x);
        assert!(x
            .iter()
            .zip(v.iter())
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        let x_ref = rng.vector::<40>(3.0);
        let dx = x.offset_to(&x_ref);
        let want = x_ref - v;
        assert!(dx
            .iter()
            .zip(want.iter())
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}

/// A snapshot keeps the checked state and its stamp whole.
#[test]
fn a_snapshot_is_the_checked_state() {
    let mut rng = Rng::new(9);
    let x = random_state(&mut rng);
    let snapshot = x.check(at(4)).unwrap().snapshot();
    assert_eq!(snapshot.at(), at(4));
    assert_eq!(snapshot.state(), &x);
    assert_eq!(snapshot.checked(), x.check(at(4)).unwrap());
}

/// Under a writer rewriting the hand-over as fast as it can, every copy a reader accepts is one
/// write's: all its entries and its time carry that write's tick; the newest state is read whole
/// once the writer is done; there is one writer at a time.
#[test]
fn state_handover_never_hands_out_a_torn_state() {
    const WRITES: u64 = 200_000;
    let handover = Box::new(StateHandover::<20>::new());
    assert!(handover.read().is_none(), "nothing written yet");
    let done = AtomicBool::new(false);
    let accepted = std::thread::scope(|sc| {
        let h = &*handover;
        let done = &done;
        let reader = sc.spawn(move || {
            let mut accepted = 0u64;
            let mut last = 0u64;
            while !done.load(Ordering::Acquire) {
                if let Some(s) = h.read() {
                    let k = s.at().tick;
                    let v = k as f64;
                    assert!(
                        s.state().iter().all(|&e| e == v) && s.at().t == v * 1e-3,
                        "torn copy at tick {k}"
                    );
                    assert!(k >= last, "went back from tick {last} to {k}");
                    last = k;
                    accepted += 1;
                }
            }
            accepted
        });
        let mut writer = h.writer().expect("the one writer");
        assert!(h.writer().is_none(), "a second writer");
        for k in 1..=WRITES {
            let v = SVector::<f64, 20>::repeat(k as f64);
            let x = State::new(v, v);
            writer.write(x.check(at(k)).unwrap());
        }
        done.store(true, Ordering::Release);
        reader.join().unwrap()
    });
    eprintln!("{accepted} copies accepted under contention");
    assert!(accepted > 0, "the reader never got a copy");
    let s = handover.read().expect("a quiet slot reads");
    assert_eq!(s.at(), at(WRITES));
    assert!(s.state().iter().all(|&e| e == WRITES as f64));
    assert!(handover.writer().is_some(), "the writer was released");
}
