//! The command law of the fast task (the paper's Eq. 17): u = X (x_ref - x) from the newest
//! gain, with the degraded modes. No iteration: one matrix-vector product and a few
//! comparisons. The state arrives checked ([`CheckedState`]); a state the entry check rejected
//! gets [`CommandLaw::safe_command`].
//!
//! Which gain: the newest solved gain (`Fresh`, or `Held` when solves failed since it was
//! published); when it is older than [`CommandOptions::max_gain_age_s`], the LQR gain designed
//! at arming for the current target (`Fallback`); the safe command (zero force) only for a bad
//! state, a non-finite command, or when no gain exists at all.
//!
//! Gain freshness (issue 25): a fresh gain solved with
//! [`GainInterpolation::Extrapolate`] is extrapolated linearly in time from the gain before it
//! (the law keeps both: its two buffers), u = (1 + s) X1 dx - s X0 dx with
//! s = (t - t1) / (t1 - t0), t1 and t0 the times they were solved for (one more product, a few
//! microseconds). The law also notes each gain's first use, the latency the gain task
//! estimates ([`crate::control::latency`]): [`CommandLaw::take_first_use`], or through the
//! hand-over by [`CommandLaw::refresh`].

use crate::control::compensation::{
    CommandCompensation, Extrapolation, GainInterpolation, MAX_EXTRAPOLATION,
};
use crate::control::gain::{Gain, Stamp};
use crate::control::handover::{GainHandover, Read};
use crate::control::health::{CommandHealth, GainAge, GainSource, Mode, StepError, SAFE_COMMAND};
use crate::control::state::{CheckedState, State};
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

/// Where the newest gain's first use stands (the latency the gain task estimates).
#[derive(Clone, Copy, Debug, PartialEq)]
enum FirstUse {
    /// Taken (or no gain yet).
    Taken,
    /// The newest gain has not been commanded with yet.
    Pending,
    /// Its first command came this long after its snapshot; not yet taken.
    Observed(GainAge),
}

/// The command law's state: the gain it holds, the arming fallback, the solver's failure count.
pub struct CommandLaw<const N: usize, const NX: usize> {
    options: CommandOptions,
    /// Two buffers: `copies[held]` is the newest solved gain, the other receives the next (and
    /// until then holds the gain before it).
    copies: [Gain<N, NX>; 2],
    /// Which of `copies` holds a valid gain (`None` until the first gain).
    held: Option<usize>,
    /// The other buffer holds the gain received before the held one (the older of the two an
    /// extrapolation uses); false until there are two, and after a read that spoilt it.
    older_valid: bool,
    first_use: FirstUse,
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
        older_valid: false,
        first_use: FirstUse::Taken,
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
        self.older_valid = false;
        self.first_use = FirstUse::Taken;
        self.failed_solves = 0;
        self.fallback.clear();
    }

    /// The fallback: the LQR gain designed at arming for the current target
    /// ([`crate::control::arming::arm`]).
    pub fn set_fallback(&mut self, lqr: &Gain<N, NX>) {
        self.fallback.fill_from(lqr);
    }

    /// No fallback (arming drops the previous one before it designs the next).
    pub fn clear_fallback(&mut self) {
        self.fallback.clear();
    }

    pub fn fallback(&self) -> Option<&Gain<N, NX>> {
        self.fallback.get()
    }

    /// The newest solved gain held.
    pub fn held_gain(&self) -> Option<&Gain<N, NX>> {
        self.held.map(|i| &self.copies[i])
    }

    /// The gain received before the held one (the older gain of an extrapolation).
    pub fn older_gain(&self) -> Option<&Gain<N, NX>> {
        match (self.held, self.older_valid) {
            (Some(i), true) => Some(&self.copies[1 - i]),
            _ => None,
        }
    }

    /// Take the newest gain from the hand-over (two tasks), and its failure count; hand the
    /// gain task the first use of the gain before, once ([`Self::take_first_use`]).
    pub fn refresh(&mut self, handover: &GainHandover<N, NX>) -> Read {
        if let Some(age) = self.take_first_use() {
            handover.report_first_use(age);
        }
        let held_serial = self.held_gain().map_or(0, |g| g.serial);
        let next = self.held.map_or(0, |i| 1 - i);
        let read = handover.read_newest(held_serial, &mut self.copies[next]);
        match read {
            Read::New(_) => self.took(next),
            // The other buffer was written and is scratch now.
            Read::Busy => self.older_valid = false,
            Read::Empty | Read::Unchanged => {}
        }
        self.failed_solves = handover.failed_solves();
        read
    }

    /// The gain of this tick's own solve (single task).
    pub fn accept(&mut self, gain: &Gain<N, NX>) {
        let next = self.held.map_or(0, |i| 1 - i);
        self.copies[next].clone_from(gain);
        self.took(next);
        self.failed_solves = 0;
    }

    /// `copies[next]` is the newest gain now, the one held before it the older.
    fn took(&mut self, next: usize) {
        self.older_valid = self.held.is_some();
        self.held = Some(next);
        self.first_use = FirstUse::Pending;
    }

    /// How long after its snapshot the newest gain was first commanded with (once per gain;
    /// `None` before that first command, or when already taken): the latency a gain solver
    /// estimates ([`crate::control::gain_solver::GainSolver::observe_latency`]).
    pub fn take_first_use(&mut self) -> Option<GainAge> {
        match self.first_use {
            FirstUse::Observed(age) => {
                self.first_use = FirstUse::Taken;
                Some(age)
            }
            FirstUse::Taken | FirstUse::Pending => None,
        }
    }

    /// The newest gain's first use is not a latency of the gain task (the arming gain).
    pub fn forget_first_use(&mut self) {
        self.first_use = FirstUse::Taken;
    }

    /// This tick's own solve failed (single task): the held gain stays.
    pub fn note_failed_solve(&mut self) {
        self.failed_solves = self.failed_solves.saturating_add(1);
    }

    /// u = X (x_ref - x) for the checked `state` into `u` from the gain the degraded modes
    /// choose (extrapolated when its compensation says so); the safe command when there is no
    /// gain or the command is not finite.
    pub fn command(
        &mut self,
        state: CheckedState<'_, N>,
        u: &mut SVector<f64, N>,
    ) -> CommandHealth {
        self.command_by(state, u, |g, _, x, u| g.apply(x, u))
    }

    /// The safe command at `now` for a state the entry check rejected with `error` (the health
    /// still says how old the held gain is).
    pub fn safe_command(
        &self,
        now: Stamp,
        error: StepError,
        u: &mut SVector<f64, N>,
    ) -> CommandHealth {
        safe(u, self.gain_age(now), error)
    }

    /// [`Self::command`] with the product done by `apply(gain, source, x, u)` (the single-task
    /// step keeps the paper-exact arithmetic of a fresh finite-time gain).
    pub(crate) fn command_by(
        &mut self,
        state: CheckedState<'_, N>,
        u: &mut SVector<f64, N>,
        apply: impl FnOnce(&Gain<N, NX>, GainSource, &State<N>, &mut SVector<f64, N>),
    ) -> CommandHealth {
        let gain_age = self.gain_age(state.at());
        if let (FirstUse::Pending, Some(age)) = (self.first_use, gain_age) {
            self.first_use = FirstUse::Observed(age);
        }
        let Some((gain, source)) = self.choose(gain_age) else {
            return safe(u, gain_age, StepError::NoGain);
        };
        apply(gain, source, state.state(), u);
        let compensation = match source {
            GainSource::Fallback => None,
            GainSource::Fresh | GainSource::Held { .. } => {
                let extrapolation = match (source, self.older_gain()) {
                    (GainSource::Fresh, Some(older)) => {
                        extrapolate(gain, older, state.at().t, state.state(), u)
                    }
                    _ => Extrapolation::None,
                };
                Some(CommandCompensation {
                    gain: gain.compensation,
                    lead: gain.lead,
                    extrapolation,
                })
            }
        };
        if !u.iter().all(|v| v.is_finite()) {
            return safe(u, gain_age, StepError::NonFiniteCommand);
        }
        CommandHealth {
            mode: gain.mode,
            source: Some(source),
            gain_age,
            error: None,
            compensation,
        }
    }

    /// Age at `now` of the held gain (`None`: no gain received).
    fn gain_age(&self, now: Stamp) -> Option<GainAge> {
        self.held_gain().map(|g| age(g.state, now))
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

/// The fraction s that extrapolates the newest gain `g1` from `older` to `t` (module notes), if
/// `g1` asks for it and the two are of one mode and target and solved for different times.
fn extrapolation_fraction<const N: usize, const NX: usize>(
    g1: &Gain<N, NX>,
    older: &Gain<N, NX>,
    t: f64,
) -> Option<f64> {
    let asked = g1.compensation.interpolation == GainInterpolation::Extrapolate;
    let spacing = g1.solved_for() - older.solved_for();
    if !(asked && g1.mode == older.mode && spacing > 0.0 && g1.x_ref == older.x_ref) {
        return None;
    }
    let s = (t.min(g1.horizon_end) - g1.solved_for()) / spacing;
    s.is_finite().then(|| s.clamp(-1.0, MAX_EXTRAPOLATION))
}

/// `u` (= X1 dx of the newest gain `g1`) extrapolated from `older` to `t`:
/// u = (1 + s) X1 dx - s X0 dx. Out of line: its vectors stay off the frames of the
/// single-task step, which never extrapolates.
#[inline(never)]
fn extrapolate<const N: usize, const NX: usize>(
    g1: &Gain<N, NX>,
    older: &Gain<N, NX>,
    t: f64,
    x: &State<N>,
    u: &mut SVector<f64, N>,
) -> Extrapolation {
    let Some(s) = extrapolation_fraction(g1, older, t) else {
        return Extrapolation::None;
    };
    let mut u0 = SVector::<f64, N>::zeros();
    older.apply(x, &mut u0);
    for (ui, u0i) in u.iter_mut().zip(u0.iter()) {
        *ui = (1.0 + s) * *ui - s * u0i;
    }
    Extrapolation::Linear { fraction: s }
}

/// Age at `now` of a gain solved from the state at `state`.
fn age(state: Stamp, now: Stamp) -> GainAge {
    GainAge {
        ticks: now.tick.saturating_sub(state.tick),
        seconds: now.t - state.t,
    }
}

/// The safe command into `u`, and its health.
fn safe<const N: usize>(
    u: &mut SVector<f64, N>,
    gain_age: Option<GainAge>,
    error: StepError,
) -> CommandHealth {
    u.fill(SAFE_COMMAND);
    CommandHealth {
        mode: Mode::Safe,
        source: None,
        gain_age,
        error: Some(error),
        compensation: None,
    }
}
