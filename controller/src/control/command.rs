//! The command law of the fast task (the paper's Eq. 17): u = X (x_ref - x) from the newest
//! gain, with the state checks and the degraded modes. No iteration: one matrix-vector product
//! and a few comparisons.
//!
//! Which gain: the newest solved gain (`Fresh`, or `Held` when solves failed since it was
//! published); when it is older than [`CommandOptions::max_gain_age_s`], the LQR gain designed
//! at arming for the current target (`Fallback`); the safe command (zero force) only for a bad
//! state, a non-finite command, or when no gain exists at all.

use crate::control::gain::{Gain, Stamp};
use crate::control::handover::{GainHandover, Read};
use crate::control::health::{CommandHealth, GainAge, GainSource, Mode, StepError, SAFE_COMMAND};
use crate::in_place::InPlace;
use nalgebra::SVector;

/// Limits of the command law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandOptions {
    /// A solved gain older than this (s since its state) gives way to the arming LQR gain.
    ///
    /// Default 0.1 s: longer than the slowest gain solve expected on flight hardware (a cold
    /// CARE restart takes 2-6 ms on the 2 GHz Xeon of issue 13, 5-10x that on a Cortex-A53
    /// class core: up to about 60 ms), so one slow or failed solve is held, not abandoned; and
    /// short beside the manoeuvre (Tf = 10 s, joint rates of a few deg/s), so a held SDRE gain
    /// is at most a few hundredths of a radian out of date when the fallback takes over.
    pub max_gain_age_s: f64,
}

impl Default for CommandOptions {
    fn default() -> Self {
        CommandOptions {
            max_gain_age_s: 0.1,
        }
    }
}

/// Options the command law cannot fly with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CommandOptionsError {
    /// `max_gain_age_s` must be finite and > 0.
    MaxGainAge { value: f64 },
}

/// The command law's state: the gain it holds, the arming fallback, the solver's failure count.
pub struct CommandLaw<const N: usize, const NX: usize> {
    options: CommandOptions,
    /// Two buffers: `copies[held]` is the newest solved gain, the other receives the next.
    copies: [Gain<N, NX>; 2],
    /// Which of `copies` holds a valid gain (`None` until the first gain).
    held: Option<usize>,
    /// Solves failed since the held gain.
    failed_solves: u64,
    /// The LQR gain designed at arming (`None` before arming).
    fallback: InPlace<Gain<N, NX>>,
}

impl<const N: usize, const NX: usize> CommandLaw<N, NX> {
    pub fn new(options: CommandOptions) -> Result<Self, CommandOptionsError> {
        let mut law = Self::UNCONFIGURED;
        law.configure(options)?;
        Ok(law)
    }

    /// Every buffer zero and `max_gain_age_s = 0` (no gain is ever young enough), at compile
    /// time: for a caller that places the law itself and then calls [`Self::configure`].
    pub const UNCONFIGURED: Self = CommandLaw {
        options: CommandOptions {
            max_gain_age_s: 0.0,
        },
        copies: [Gain::BUFFER, Gain::BUFFER],
        held: None,
        failed_solves: 0,
        fallback: InPlace::empty(Gain::BUFFER),
    };

    /// Check `options` and take them: a new run (no gain held, no fallback). On an error
    /// nothing changes.
    pub fn configure(&mut self, options: CommandOptions) -> Result<(), CommandOptionsError> {
        let a = options.max_gain_age_s;
        if !(a.is_finite() && a > 0.0) {
            return Err(CommandOptionsError::MaxGainAge { value: a });
        }
        self.options = options;
        self.reset();
        Ok(())
    }

    pub fn options(&self) -> &CommandOptions {
        &self.options
    }

    /// Forget the held gain, the failure count and the fallback (a new run).
    pub fn reset(&mut self) {
        self.held = None;
        self.failed_solves = 0;
        self.fallback.clear();
    }

    /// The fallback: the LQR gain designed at arming for the current target
    /// ([`crate::control::gain_solver::GainSolver::arm`]).
    pub fn set_fallback(&mut self, lqr: &Gain<N, NX>) {
        self.fallback.fill_from(lqr);
    }

    pub fn fallback(&self) -> Option<&Gain<N, NX>> {
        self.fallback.get()
    }

    /// The newest solved gain held.
    pub fn held_gain(&self) -> Option<&Gain<N, NX>> {
        self.held.map(|i| &self.copies[i])
    }

    /// Take the newest gain from the hand-over (two tasks), and its failure count.
    pub fn refresh(&mut self, handover: &GainHandover<N, NX>) -> Read {
        let held_serial = self.held_gain().map_or(0, |g| g.serial);
        let next = self.held.map_or(0, |i| 1 - i);
        let read = handover.read_newest(held_serial, &mut self.copies[next]);
        if let Read::New(_) = read {
            self.held = Some(next);
        }
        self.failed_solves = handover.failed_solves();
        read
    }

    /// The gain of this tick's own solve (single task).
    pub fn accept(&mut self, gain: &Gain<N, NX>) {
        let next = self.held.map_or(0, |i| 1 - i);
        self.copies[next].clone_from(gain);
        self.held = Some(next);
        self.failed_solves = 0;
    }

    /// This tick's own solve failed (single task): the held gain stays.
    pub fn note_failed_solve(&mut self) {
        self.failed_solves = self.failed_solves.saturating_add(1);
    }

    /// u = X (x_ref - x) at `now` into `u` from the gain the degraded modes choose; the safe
    /// command on a bad state, no gain, or a non-finite command.
    pub fn command(
        &self,
        now: Stamp,
        x: &SVector<f64, NX>,
        u: &mut SVector<f64, N>,
    ) -> CommandHealth {
        self.command_by(now, x, u, |g, _, x, u| g.apply(x, u))
    }

    /// [`Self::command`] with the product done by `apply(gain, source, x, u)` (the single-task
    /// step keeps the paper-exact arithmetic of a fresh finite-time gain).
    pub(crate) fn command_by(
        &self,
        now: Stamp,
        x: &SVector<f64, NX>,
        u: &mut SVector<f64, N>,
        apply: impl FnOnce(&Gain<N, NX>, GainSource, &SVector<f64, NX>, &mut SVector<f64, N>),
    ) -> CommandHealth {
        let gain_age = self.held_gain().map(|g| age(g.state, now));
        let safe = |u: &mut SVector<f64, N>, e| {
            u.fill(SAFE_COMMAND);
            CommandHealth {
                mode: Mode::Safe,
                source: None,
                gain_age,
                error: Some(e),
            }
        };
        if let Err(e) = check_state(now.t, x) {
            return safe(u, e);
        }
        let Some((gain, source)) = self.choose(gain_age) else {
            return safe(u, StepError::NoGain);
        };
        apply(gain, source, x, u);
        if !u.iter().all(|v| v.is_finite()) {
            return safe(u, StepError::NonFiniteCommand);
        }
        CommandHealth {
            mode: gain.mode,
            source: Some(source),
            gain_age,
            error: None,
        }
    }

    /// The held gain while it is young enough (fresh unless solves failed since), else the
    /// fallback, else the held gain however old, as held (a stale SDRE gain still regulates;
    /// zero force does not).
    fn choose(&self, gain_age: Option<GainAge>) -> Option<(&Gain<N, NX>, GainSource)> {
        let too_old = gain_age.is_none_or(|a| !(a.seconds <= self.options.max_gain_age_s));
        let held = GainSource::Held {
            failed_solves: self.failed_solves,
        };
        match (self.held_gain(), self.fallback.get()) {
            (_, Some(f)) if too_old => Some((f, GainSource::Fallback)),
            (Some(g), _) if too_old || self.failed_solves > 0 => Some((g, held)),
            (Some(g), _) => Some((g, GainSource::Fresh)),
            // No gain received (too_old holds), and no fallback.
            (None, _) => None,
        }
    }
}

/// Age at `now` of a gain solved from the state at `state`.
fn age(state: Stamp, now: Stamp) -> GainAge {
    GainAge {
        ticks: now.tick.saturating_sub(state.tick),
        seconds: now.t - state.t,
    }
}

/// The first non-finite entry of the state, then the time.
pub(crate) fn check_state<const NX: usize>(t: f64, x: &SVector<f64, NX>) -> Result<(), StepError> {
    if let Some(index) = x.iter().position(|v| !v.is_finite()) {
        return Err(StepError::NonFiniteState { index });
    }
    if !t.is_finite() {
        return Err(StepError::NonFiniteTime);
    }
    Ok(())
}
