//! The two-rate law of issue 13 in one thread, for simulation: the fast command task
//! u = X (x_ref - x) every tick (the paper's Eq. 17) beside a slow gain task (SDC, Eq. 12 ->
//! CARE -> finite-time K(t) -> X, Eq. 14) that renews X every P ticks from a state L ticks old.
//!
//! The schedule models a gain processor that takes a state snapshot every P ticks and needs L
//! ticks to solve it: the snapshot of tick jP is solved and its gain applied from tick jP + L
//! until the next gain arrives (P ticks later). In steady state a command's gain is therefore
//! L to L + P - 1 ticks old. Before the first delivery (ticks 0 .. L - 1) the command uses the
//! gain of the initial state solved at arming, before the clock starts (the per-tick run's cold
//! start on x0). The pieces are the controller's own (`controller::control`: `GainSolver`,
//! `CommandLaw`), called as its module notes ("Two rates in one thread") say; P = 1, L = 0 is
//! the per-tick law up to the rounding of u (X dx here, R^-1 B' (K dx) in the paper-exact
//! `Controller::step`).

use controller::control::arming::{self, ArmError, Armed};
use controller::control::command::{CommandLaw, CommandOptions};
use controller::control::compensation::{Compensation, CompensationError};
use controller::control::gain::Stamp;
use controller::control::gain_solver::{GainSolver, SolveReport};
use controller::regulator::{Config, ConfigError, Health, StepError};
use controller::{Model, Snapshot, State};
use nalgebra::SVector;
use std::collections::VecDeque;

/// The gain task's schedule, in control ticks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Schedule {
    /// A gain solve starts every this many ticks (>= 1).
    pub period_ticks: u64,
    /// A solve's gain is applied this many ticks after its state was taken (>= 0).
    pub latency_ticks: u64,
}

/// The two-rate regulator for an `N`-joint model, `NX = 2N` states, `NH = 2NX`.
pub struct TwoRateLaw<const N: usize, const NX: usize, const NH: usize> {
    /// On the heap: about a megabyte of workspaces.
    solver: Box<GainSolver<N, NX, NH>>,
    law: CommandLaw<N, NX>,
    schedule: Schedule,
    /// Snapshots taken for a gain solve whose gain has not yet arrived, oldest first (at most
    /// L / P + 1 of them).
    pending: VecDeque<Snapshot<N>>,
    /// Ticks since the clock started.
    tick: u64,
}

impl<const N: usize, const NX: usize, const NH: usize> TwoRateLaw<N, NX, NH> {
    /// A two-rate law for `model` with `config`, the command law's `options` and `schedule`
    /// (a period of 0 ticks is refused: no gain would ever be solved).
    pub fn new(
        model: Model<N>,
        config: Config<N, NX>,
        options: CommandOptions,
        schedule: Schedule,
    ) -> Result<Self, String> {
        if schedule.period_ticks == 0 {
            return Err("gain period: 0 ticks (must be at least 1)".into());
        }
        let err = |e: ConfigError| format!("controller: {e:?}");
        let capacity = (schedule.latency_ticks / schedule.period_ticks) as usize + 1;
        Ok(TwoRateLaw {
            solver: Box::new(GainSolver::new(model, config).map_err(err)?),
            law: CommandLaw::new(options).map_err(|e| err(ConfigError::Command(e)))?,
            schedule,
            pending: VecDeque::with_capacity(capacity),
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
            if now.tick % self.schedule.period_ticks == 0 {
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
            .is_some_and(|s| s.at().tick + self.schedule.latency_ticks == tick);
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
