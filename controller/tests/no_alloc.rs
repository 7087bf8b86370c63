//! Fails if a dynamics call touches the heap: a counting global allocator records every
//! allocation made by this thread while the dynamics run.

mod common;

use common::Rng;
use controller::dynamics::christoffel::coriolis_matrix_christoffel;
use controller::dynamics::coriolis::{coriolis_matrix_pinv, coriolis_vector};
use controller::dynamics::crba::crba;
use controller::dynamics::fk::forward_kinematics;
use controller::dynamics::mass_matrix::mass_matrix_rnea;
use controller::dynamics::rnea::rnea;
use controller::dynamics::sdc::{sdc, CoriolisChoice, Sdc};
use controller::models::SMS20;
use controller::Data;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.with(|a| a.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if ARMED.with(|a| a.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    f();
    ARMED.with(|a| a.set(false));
    COUNT.with(|c| c.get())
}

#[test]
fn the_counter_sees_a_heap_allocation() {
    // The instrument itself works: a Vec is counted.
    let n = allocations(|| {
        let v: Vec<u64> = std::hint::black_box(vec![1, 2, 3]);
        drop(v);
    });
    assert!(n >= 1);
}

#[test]
fn dynamics_calls_do_not_allocate() {
    let mut rng = Rng::new(11);
    let q = rng.vector::<20>(1.0);
    let qd = rng.vector::<20>(1.0);
    let qdd = rng.vector::<20>(1.0);
    let mut data = Box::new(Data::<20>::new());
    let mut out = Box::new(Sdc::<20, 40>::new());
    let n = allocations(|| {
        forward_kinematics(&SMS20, &mut data, &q).unwrap();
        rnea(&SMS20, &mut data, &q, &qd, &qdd, &[]).unwrap();
        mass_matrix_rnea(&SMS20, &mut data, &q).unwrap();
        crba(&SMS20, &mut data, &q).unwrap();
        coriolis_vector(&SMS20, &mut data, &q, &qd).unwrap();
        coriolis_matrix_pinv(&SMS20, &mut data, &q, &qd).unwrap();
        coriolis_matrix_christoffel(&SMS20, &mut data, &q, &qd).unwrap();
        sdc(
            &SMS20,
            &mut data,
            &mut out,
            &q,
            &qd,
            CoriolisChoice::PseudoInverse,
        )
        .unwrap();
        sdc(
            &SMS20,
            &mut data,
            &mut out,
            &q,
            &qd,
            CoriolisChoice::Christoffel,
        )
        .unwrap();
    });
    assert_eq!(n, 0, "a dynamics call allocated {n} times");
}

#[path = "regulator_common/mod.rs"]
mod regulator_common;

/// A whole `Sms20Controller::step` allocates nothing: the cold first step, warm finite-time
/// steps, the station-keeping hand-over past Tf, and a failed step (non-finite state).
#[test]
fn whole_controller_step_does_not_allocate() {
    use controller::regulator::Law;
    let traj = regulator_common::paper_trajectory(8, 1e-3);
    let mut c = regulator_common::paper_controller(Law::FiniteTimeSdre);
    let tf = c.config().tf;
    let mut bad = traj[3].1;
    bad.q[5] = f64::NAN;
    let mut healths = Vec::with_capacity(16);
    let n = allocations(|| {
        for (t, x) in &traj[..5] {
            healths.push(c.step(*t, x));
        }
        healths.push(c.step(tf - 1e-3, &traj[5].1));
        healths.push(c.step(tf + 1e-3, &traj[6].1));
        healths.push(c.step(tf + 2e-3, &bad));
        healths.push(c.step(tf + 3e-3, &traj[7].1));
    });
    assert_eq!(n, 0, "the control step allocated {n} times");
    assert!(
        healths.iter().filter(|h| h.ok()).count() == 8,
        "{healths:?}"
    );
    assert!(healths[7].error.is_some());
}

/// The two tasks' pieces allocate nothing, each on its own: arming, the gain solve (warm,
/// station keeping, a state rejected at the entry), the state and gain hand-overs, and the
/// command's refresh and command (fresh, held, fallback, safe).
#[test]
fn gain_solve_and_command_do_not_allocate_separately() {
    use controller::control::arming;
    use controller::control::command::{CommandLaw, CommandOptions};
    use controller::control::gain::Stamp;
    use controller::control::gain_solver::GainSolver;
    use controller::control::handover::GainHandover;
    use controller::control::state_handover::StateHandover;
    use controller::regulator::{GainSource, Law};
    let traj = regulator_common::paper_trajectory(6, 1e-3);
    let cfg = regulator_common::paper_config(Law::FiniteTimeSdre);
    let tf = cfg.tf;
    let mut solver =
        Box::new(GainSolver::<20, 40, 80>::new(controller::models::SMS20, cfg).unwrap());
    let handover = Box::new(GainHandover::<20, 40>::new());
    let mut law = Box::new(CommandLaw::<20, 40>::new(CommandOptions::default()).unwrap());
    let mut publisher = handover.publisher().unwrap();
    let states = Box::new(StateHandover::<20>::new());
    let mut writer = states.writer().unwrap();
    let at = |tick: u64, t: f64| Stamp { tick, t };
    let mut bad = traj[4].1;
    bad.qd[5] = f64::NAN;
    let mut oks = 0;
    let n = allocations(|| {
        let first = traj[0].1.check(at(0, 0.0)).unwrap();
        oks += usize::from(arming::arm(&mut solver, &mut law, first).is_ok());
        for (k, (t, x)) in traj[1..4].iter().enumerate() {
            writer.write(x.check(at(k as u64 + 1, *t)).unwrap());
            let snapshot = states.read().unwrap();
            oks += usize::from(solver.solve(snapshot.checked()).is_ok());
        }
        let x4 = traj[4].1.check(at(4, tf - 1e-3)).unwrap();
        oks += usize::from(solver.solve(x4).is_ok());
        let x5 = traj[5].1.check(at(5, tf + 1e-3)).unwrap();
        oks += usize::from(solver.solve(x5).is_ok());
        if bad.check(at(6, tf + 2e-3)).is_err() {
            publisher.report_failure();
        }
    });
    assert_eq!(n, 0, "the gain solve allocated {n} times");
    assert_eq!(oks, 6);
    let gain = *solver.gain().unwrap();
    let mut u = nalgebra::SVector::<f64, 20>::zeros();
    let mut healths = Vec::with_capacity(8);
    let x = traj[5].1;
    let n = allocations(|| {
        publisher.publish(&gain);
        law.refresh(&handover);
        healths.push(law.command(x.check(at(6, tf + 2e-3)).unwrap(), &mut u));
        publisher.report_failure();
        law.refresh(&handover);
        healths.push(law.command(x.check(at(7, tf + 3e-3)).unwrap(), &mut u));
        healths.push(law.command(x.check(at(999, tf + 1.0)).unwrap(), &mut u));
        let now = at(8, tf + 4e-3);
        let e = bad.check(now).unwrap_err();
        healths.push(law.safe_command(now, e, &mut u));
    });
    assert_eq!(n, 0, "the command allocated {n} times");
    let sources: Vec<_> = healths.iter().map(|h| h.source).collect();
    assert_eq!(
        sources,
        [
            Some(GainSource::Fresh),
            Some(GainSource::Held { failed_solves: 1 }),
            Some(GainSource::Fallback),
            None
        ]
    );
}
