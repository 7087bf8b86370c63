//! One two-rate law (issues 25 and 28): the bridge's in-process reference of a two-task
//! rehearsal (`rig_choice::build_two_rate` run by `in_process::simulate`) and `sms-sim run` with
//! a gain period (`plant_sim::run`) fly the same law, on the same schedule: a snapshot at every
//! multiple of P, its gain applied from L ticks later. Over a grid of P and L, L a multiple of P
//! or not, the two give the same states and the same commands bit for bit, and both are the
//! schedule's definition written out here with the controller's own pieces (`arming::arm`,
//! `GainSolver::solve`, `CommandLaw::accept` and `command`, as `controller::control`'s notes
//! say), run on the simulator's states. In process only (no iceoryx2), 150 ticks per point.

use controller::control::arming;
use controller::control::command::CommandLaw;
use controller::control::gain::Stamp;
use controller::control::gain_solver::GainSolver;
use controller::models::SMS20;
use controller::{JointKind, State};
use nalgebra::SVector;
use plant_sim::run::{build_models, command_options, controller_config, run, RunResult};
use plant_sim::scenario::{GainSchedule, Scenario};
use plant_sim::two_rate::Schedule;
use shm_bridge::in_process::simulate;
use shm_bridge::laws::seams::SafeCommand;
use shm_bridge::records::{CommandSource, TrajectoryRow};
use shm_bridge::rig_choice::{build_two_rate, RigArgs};
use std::num::NonZeroU64;
use std::path::Path;

const SCENARIO: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../scenarios/paper_regulation.toml"
);
const TICKS: u64 = 150;
const DT: f64 = 1e-3;

/// (P, L): the per-tick point, L below, equal to and above P, multiples and not.
const GRID: [(u64, u64); 7] = [(1, 0), (1, 3), (2, 1), (3, 2), (3, 6), (4, 7), (5, 12)];

fn schedule(p: u64, l: u64) -> Schedule {
    Schedule::new(NonZeroU64::new(p).unwrap(), l)
}

/// The paper's regulation, cut to `TICKS`, its gain renewed every P ticks L ticks late.
fn scenario(p: u64, l: u64) -> Scenario {
    let revolute: Vec<bool> = SMS20
        .joints
        .iter()
        .map(|j| j.kind == JointKind::Revolute)
        .collect();
    let mut s = Scenario::load(Path::new(SCENARIO), &revolute).unwrap();
    s.duration = TICKS as f64 * DT;
    s.gain_schedule = GainSchedule::TwoRate {
        period_ticks: p,
        latency_ticks: l,
    };
    s
}

fn sms_sim(p: u64, l: u64) -> RunResult<20> {
    let r = run::<20, 40, 80>(&SMS20, &scenario(p, l), |_, _| {}).unwrap();
    assert!(r.failure.is_none(), "{:?}", r.failure);
    assert_eq!(r.samples.len(), TICKS as usize);
    r
}

fn bridge_reference(p: u64, l: u64) -> Vec<TrajectoryRow> {
    let args = RigArgs {
        scenario: Some(SCENARIO.into()),
        ..RigArgs::default()
    };
    let mut rig = build_two_rate(&args, schedule(p, l)).unwrap();
    simulate(
        rig.plant.as_mut(),
        rig.law.as_mut(),
        &rig.limits,
        &SafeCommand::Zero,
        DT,
        TICKS,
    )
    .unwrap()
}

/// The schedule by its definition, on the states `xs` (tick k at k DT): armed on xs[0]; at
/// tick k with k >= L and (k - L) a multiple of P the state of tick k - L is solved and its
/// gain accepted; every tick commands with the newest gain.
fn by_definition(p: u64, l: u64, xs: &[State<20>]) -> Vec<SVector<f64, 20>> {
    let s = scenario(p, l);
    let (_, model) = build_models(&SMS20, &s).unwrap();
    let mut solver =
        Box::new(GainSolver::<20, 40, 80>::new(model, controller_config::<20, 40>(&s)).unwrap());
    let mut law = Box::new(CommandLaw::<20, 40>::new(command_options(&s)).unwrap());
    let arming_state = xs[0].check(stamp(0)).unwrap();
    arming::arm(&mut solver, &mut law, arming_state).unwrap();
    let mut u = SVector::zeros();
    let mut commands = Vec::new();
    for (k, x) in xs.iter().enumerate() {
        let k = k as u64;
        let checked = x.check(stamp(k)).unwrap();
        if k >= l && (k - l).is_multiple_of(p) {
            let old = &xs[(k - l) as usize];
            solver.solve(old.check(stamp(k - l)).unwrap()).unwrap();
            law.accept(solver.gain().unwrap());
        }
        law.command(checked, &mut u);
        commands.push(u);
    }
    commands
}

/// Tick `k` of the clock, at k DT as every loop here computes it.
fn stamp(k: u64) -> Stamp {
    Stamp {
        tick: k,
        t: k as f64 * DT,
    }
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn the_bridge_reference_and_sms_sim_fly_one_two_rate_law() {
    let mut last_qd = Vec::new();
    for (p, l) in GRID {
        let sim = sms_sim(p, l);
        let bridge = bridge_reference(p, l);
        assert_eq!(bridge.len(), TICKS as usize + 1, "P = {p}, L = {l}");
        for (k, (b, smp)) in bridge.iter().zip(&sim.samples).enumerate() {
            let at = format!("P = {p}, L = {l}, tick {k}");
            assert_eq!(b.source, CommandSource::Fresh, "{at}");
            assert!(same_bits(&b.q, smp.q.as_slice()), "{at}: q");
            assert!(same_bits(&b.qd, smp.qd.as_slice()), "{at}: qd");
            assert!(same_bits(&b.u, smp.u.as_slice()), "{at}: u");
            // The gain's age in the simulator's health: the ticks since the newest snapshot
            // delivered by tick k (the arming gain, of tick 0, before the first delivery).
            let k = k as u64;
            let gain_state = if k < l { 0 } else { (k - l) / p * p };
            let age = smp.health.and_then(|h| h.gain_age).map(|a| a.ticks);
            assert_eq!(age, Some(k - gain_state), "{at}");
        }
        let end = bridge.last().unwrap();
        assert!(
            same_bits(&end.q, sim.final_q.as_slice()),
            "P = {p}, L = {l}"
        );
        assert!(
            same_bits(&end.qd, sim.final_qd.as_slice()),
            "P = {p}, L = {l}"
        );

        let xs: Vec<State<20>> = sim
            .samples
            .iter()
            .map(|smp| State::new(smp.q, smp.qd))
            .collect();
        for (k, (u, smp)) in by_definition(p, l, &xs)
            .iter()
            .zip(&sim.samples)
            .enumerate()
        {
            assert!(
                same_bits(u.as_slice(), smp.u.as_slice()),
                "P = {p}, L = {l}, tick {k}: the definition's command differs"
            );
        }
        last_qd.push(sim.final_qd[0].to_bits());
    }
    // The grid's points are different laws: a comparison that ignored the schedule would fail.
    last_qd.sort_unstable();
    last_qd.dedup();
    assert_eq!(last_qd.len(), GRID.len(), "every (P, L) ends elsewhere");
}
