//! The one two-rate law (issue 13; issues 25 and 28 make it one): the fast command task
//! u = X (x_ref - x) every tick (the paper's Eq. 17) beside a slow gain task (SDC, Eq. 12 ->
//! CARE -> finite-time K(t) -> X, Eq. 14) that renews X every P ticks from a state L ticks old,
//! in one thread. The simulator (`sms-sim run` with a gain period) and the bridge's in-process
//! reference of a two-task rehearsal (`shm-bridge`'s `laws::two_rate`) both run this type.
//!
//! The schedule ([`Schedule`]) models a gain task that takes a snapshot, solves it for L ticks
//! and publishes: the snapshot of tick jP is solved and its gain applied from tick jP + L until
//! the next gain arrives (P ticks later). In steady state a command's gain is therefore L to
//! L + P - 1 ticks old. Before the first delivery (ticks 0 .. L - 1) the command uses the gain
//! of the initial state solved at arming, before the clock starts (the per-tick run's cold
//! start on x0). Why this schedule and not "at tick jP the gain of state jP - L" (what the
//! bridge ran before, the same when L is a multiple of P): a gain task's clock is its
//! snapshots, since a solve starts from the state it takes, and its publications follow them by
//! however long the solve takes. Publications on the grid jP with L not a multiple of P would
//! need snapshots between the grid points (and, for the first ones, before the clock started);
//! the bridge's gain task takes its first snapshot at the first state after arming, tick 0.
//!
//! The pieces are the controller's own (`controller::control`: `GainSolver`, `CommandLaw`),
//! called as its module notes ("Two rates in one thread") say; P = 1, L = 0 is the per-tick law
//! up to the rounding of u (X dx here, R^-1 B' (K dx) in the paper-exact `Controller::step`).

use controller::control::arming::{self, ArmError, Armed};
use controller::control::command::{CommandLaw, CommandOptions};
use controller::control::compensation::{Compensation, CompensationError};
use controller::control::gain::Stamp;
use controller::control::gain_solver::{GainSolver, SolveReport};
use controller::regulator::{Config, ConfigError, Health, StepError};
use controller::{Model, Snapshot, State};
use nalgebra::SVector;
use std::collections::VecDeque;
use std::num::NonZeroU64;

/// When the gain task takes its snapshots and when their gains arrive, in control ticks from
/// the first tick after arming (tick 0): a snapshot at every multiple of the period, its gain
/// applied from `latency` ticks later. A value: the law asks it, tick by tick, what to do.
///
/// The place to extend the schedule (issue 25's gain solved for the time it is applied asks
/// each snapshot's [`Schedule::delivery_tick`], the tick its gain will be used from).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Schedule {
    period: NonZeroU64,
    latency: u64,
}

impl Schedule {
    /// A snapshot every `period` ticks, its gain applied `latency` ticks after it.
    pub fn new(period: NonZeroU64, latency: u64) -> Schedule {
        Schedule { period, latency }
    }

    /// P: ticks between snapshots.
    pub fn period_ticks(self) -> u64 {
        self.period.get()
    }

    /// L: ticks from a snapshot to the first command with its gain.
    pub fn latency_ticks(self) -> u64 {
        self.latency
    }

    /// Whether the gain task takes a snapshot (starts a solve) at `tick`.
    pub fn takes_snapshot(self, tick: u64) -> bool {
        tick.is_multiple_of(self.period.get())
    }

    /// The tick from which the gain of the snapshot taken at `snapshot_tick` is applied.
    pub fn delivery_tick(self, snapshot_tick: u64) -> u64 {
        snapshot_tick + self.latency
    }

    /// The snapshot whose gain the command holds at `tick` (`None`: the arming gain, before
    /// the first delivery).
    pub fn gain_state_tick(self, tick: u64) -> Option<u64> {
        let p = self.period.get();
        tick.checked_sub(self.latency).map(|k| k / p * p)
    }

    /// Snapshots taken and not yet delivered, at most (L / P + 1).
    pub fn most_in_flight(self) -> usize {
        (self.latency / self.period.get()) as usize + 1
    }
}

/// The two-rate regulator for an `N`-joint model, `NX = 2N` states, `NH = 2NX`.
pub struct TwoRateLaw<const N: usize, const NX: usize, const NH: usize> {
    /// On the heap: about a megabyte of workspaces.
    solver: Box<GainSolver<N, NX, NH>>,
    law: CommandLaw<N, NX>,
    schedule: Schedule,
    /// Snapshots taken for a gain solve whose gain has not yet arrived, oldest first (at most
    /// [`Schedule::most_in_flight`]).
    pending: VecDeque<Snapshot<N>>,
    /// Ticks since the clock started.
    tick: u64,
}

impl<const N: usize, const NX: usize, const NH: usize> TwoRateLaw<N, NX, NH> {
    /// A two-rate law for `model` with `config`, the command law's `options` and `schedule`.
    pub fn new(
        model: Model<N>,
        config: Config<N, NX>,
        options: CommandOptions,
        schedule: Schedule,
    ) -> Result<Self, String> {
        let err = |e: ConfigError| format!("controller: {e:?}");
        Ok(TwoRateLaw {
            solver: Box::new(GainSolver::new(model, config).map_err(err)?),
            law: CommandLaw::new(options).map_err(|e| err(ConfigError::Command(e)))?,
            schedule,
            pending: VecDeque::with_capacity(schedule.most_in_flight()),
            tick: 0,
        })
    }

    pub fn schedule(&self) -> Schedule {
        self.schedule
    }

    /// The configuration the gain solver was built with.
    pub fn config(&self) -> &Config<N, NX> {
        self.solver.config()
    }

    /// The command law (the gain it holds, the arming fallback).
    pub fn command_law(&self) -> &CommandLaw<N, NX> {
        &self.law
    }

    /// The gain-freshness compensation of the gain solves (issue 25; [`Compensation::NONE`]
    /// until set): the latency it leads by is the one this schedule shows, observed at each
    /// gain's first command.
    pub fn set_compensation(&mut self, c: &Compensation) -> Result<(), CompensationError> {
        self.solver.set_compensation(c)
    }

    /// Arm at the initial state `x` at time `t`, before the clock starts ([`arming::arm`]: the
    /// LQR fallback of A, B frozen there, then the gain of `x` itself, cold, as the per-tick
    /// run's first solve), which the command uses until the first scheduled gain arrives.
    pub fn arm(&mut self, t: f64, x: &State<N>) -> Result<Armed, ArmError> {
        let state = x.check(Stamp { tick: 0, t }).map_err(ArmError::State)?;
        arming::arm(&mut self.solver, &mut self.law, state)
    }

    /// One control tick at time `t` and state `x`, checked here: take the snapshot if a solve
    /// starts now, deliver the gain due now, then command into `u` with the newest gain. A
    /// state the check rejects gets the safe command and is no snapshot (the gain task goes on
    /// from the snapshots it has).
    pub fn step(&mut self, t: f64, x: &State<N>, u: &mut SVector<f64, N>) -> Health {
        let now = Stamp { tick: self.tick, t };
        self.tick += 1;
        let checked = x.check(now);
        if let Ok(state) = checked {
            if self.schedule.takes_snapshot(now.tick) {
                self.pending.push_back(state.snapshot());
            }
        }
        let solved = self.deliver(now.tick);
        let (report, solve_error) = match solved {
            Some(Ok(r)) => (Some(r), None),
            Some(Err(e)) => (None, Some(e)),
            None => (None, None),
        };
        let ch = match checked {
            Ok(state) => self.law.command(state, u),
            Err(e) => self.law.safe_command(now, e, u),
        };
        Health {
            mode: ch.mode,
            error: ch.error.or(solve_error),
            care: report.and_then(|r| r.care),
            lyapunov_residual: report.and_then(|r| r.lyapunov_residual),
            margins: report.and_then(|r| r.margins),
            time_to_go: self.solver.config().tf - t,
            source: ch.source,
            gain_age: ch.gain_age,
            compensation: ch.compensation,
        }
    }

    /// Solve the snapshot whose gain is due at `tick` and hand the gain to the command law (a
    /// failed solve keeps the last good gain, held); `None` when no gain is due.
    fn deliver(&mut self, tick: u64) -> Option<Result<SolveReport, StepError>> {
        let due = self
            .pending
            .front()
            .is_some_and(|s| self.schedule.delivery_tick(s.at().tick) == tick);
        if !due {
            return None;
        }
        let snapshot = self.pending.pop_front()?;
        // The latency of the gain before, first commanded with since: the gain task's own.
        if let Some(age) = self.law.take_first_use() {
            self.solver.observe_latency(age);
        }
        let result = self.solver.solve(snapshot.checked());
        match (&result, self.solver.gain()) {
            (Ok(_), Some(g)) => self.law.accept(g),
            _ => self.law.note_failed_solve(),
        }
        Some(result)
    }
}
