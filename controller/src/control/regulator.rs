//! The regulators of the paper (section 3 and 5.3), configured, and the single-task step: the
//! gain solve ([`GainSolver`]) and the command ([`CommandLaw`]) in the same tick, for
//! paper-exact runs. Two tasks use the same pieces through a [`crate::control::handover`].
//!
//! Finite-time SDRE: SDC (Eq. 12) -> CARE K+, K- (warm-started) -> E, kappa(t), K(t) ->
//! X = R^-1 B' K (Eq. 14) -> u = X (x_ref - x) (Eq. 17). Past Tf the infinite-horizon SDRE (K+)
//! keeps station. LQR: A, B frozen at the first state, K+ solved once.

use crate::control::arming::{self, ArmError, Armed};
use crate::control::command::{CommandLaw, CommandOptions};
use crate::control::gain::Stamp;
use crate::control::gain_solver::{GainSolver, SolveReport};
use crate::control::state::{CheckedState, State};
use crate::linalg::{filled, CareOptions, LinalgError};
use crate::multibody::model::Model;
use nalgebra::{SMatrix, SVector};

pub use crate::control::config::{Config, ConfigError, Law};
pub use crate::control::health::{
    GainAge, GainSource, Health, Margins, Mode, StepError, SAFE_COMMAND,
};

/// The single-task regulator for an `N`-joint model, `NX = 2N` states and the `NH = 2NX`
/// Hamiltonian: every tick solves the gain of its own state and applies it.
pub struct Controller<const N: usize, const NX: usize, const NH: usize> {
    /// Configured or not: its robot ([`GainSolver::model`]) says so, and nothing else.
    solver: GainSolver<N, NX, NH>,
    law: CommandLaw<N, NX>,
    /// Ticks since construction (the single task counts its own).
    ticks: u64,
    /// Command of the last step.
    pub u: SVector<f64, N>,
}

impl<const N: usize, const NX: usize, const NH: usize> Controller<N, NX, NH> {
    /// A controller for `model` with `config` and the default [`CommandOptions`], checked.
    pub fn new(model: Model<N>, config: Config<N, NX>) -> Result<Self, ConfigError> {
        Self::with_options(model, config, CommandOptions::default())
    }

    /// A controller with explicit command-law options: [`Self::unconfigured`] then
    /// [`Self::configure`].
    pub fn with_options(
        model: Model<N>,
        config: Config<N, NX>,
        options: CommandOptions,
    ) -> Result<Self, ConfigError> {
        let mut c = Self::UNCONFIGURED;
        c.configure(&model, &config, options)?;
        Ok(c)
    }

    /// No model, every buffer zero (an all-zero value), at compile time: the first half of
    /// [`Self::with_options`], for a caller that places the controller itself (the C
    /// interface's slot takes it by a copy of constant memory, a `memset`, instead of the
    /// megabytes of stack temporaries a by-value constructor builds) and then calls
    /// [`Self::configure`] there. Until a `configure` succeeds every step is the safe command
    /// (no gain: [`StepError::NoGain`]) and arming is [`LinalgError::NotReady`].
    pub const UNCONFIGURED: Self = Controller {
        solver: GainSolver::UNCONFIGURED,
        law: CommandLaw::UNCONFIGURED,
        ticks: 0,
        u: filled(0.0),
    };

    /// Check `model`, `config` and `options` and take them, where the controller lies: a new
    /// run (no warm start, no gain, not armed; the tick count restarts). On an error the
    /// controller is left unconfigured, with no gain (every step the safe command).
    pub fn configure(
        &mut self,
        model: &Model<N>,
        config: &Config<N, NX>,
        options: CommandOptions,
    ) -> Result<(), ConfigError> {
        let configured = self
            .solver
            .configure(model, config)
            .and_then(|()| self.law.configure(options).map_err(ConfigError::Command));
        if configured.is_err() {
            self.solver.unconfigure();
            self.law.reset();
        }
        self.ticks = 0;
        self.u.fill(0.0);
        configured
    }

    /// A [`Self::configure`] succeeded (the robot is set).
    pub fn is_configured(&self) -> bool {
        self.solver.model().is_some()
    }

    /// The configuration the controller was built with (fixed: the weight matrices are
    /// cached from it).
    pub fn config(&self) -> &Config<N, NX> {
        self.solver.config()
    }

    /// Replace the Riccati solver's options (nothing is cached from them).
    pub fn set_care_options(&mut self, care: CareOptions) {
        self.solver.set_care_options(care);
    }

    /// The gain solver (its workspaces and the last good gain).
    pub fn solver(&self) -> &GainSolver<N, NX, NH> {
        &self.solver
    }

    /// The command law (the gain it holds and the arming fallback).
    pub fn command_law(&self) -> &CommandLaw<N, NX> {
        &self.law
    }

    /// Forget the warm start, the gains and the arming design (a new run).
    pub fn reset(&mut self) {
        self.solver.reset();
        self.law.reset();
    }

    /// One control step at time `t` (s from the start of the manoeuvre) and `state`, checked
    /// here (the one check of the step): solve the gain of this state, then command. The
    /// command is in `self.u`. A failed solve holds the last good gain (or falls back to the
    /// arming LQR gain when it is too old); the safe command only for a bad state, a
    /// non-finite command or no gain at all.
    ///
    /// Always inlined, as is [`Self::step_checked`]: out of line, they kept the returned
    /// `Health` in frames of their own under the whole gain solve (`sms20_step` on the flight
    /// targets; flight-image/README.md, "Memory budget").
    #[inline(always)]
    pub fn step(&mut self, t: f64, state: &State<N>) -> Health {
        let now = Stamp {
            tick: self.ticks,
            t,
        };
        self.ticks = self.ticks.wrapping_add(1);
        match state.check(now) {
            Ok(checked) => self.step_checked(checked),
            Err(e) => self.reject(now, e),
        }
    }

    /// The step of a checked state: the gain solve, then the command.
    #[inline(always)]
    fn step_checked(&mut self, state: CheckedState<'_, N>) -> Health {
        let solved = self.solve(state);
        // By reference: moved out into an `Option`, the report had a second copy in this
        // frame, on the stack under the whole gain solve.
        let report = solved.as_ref().ok();
        let error = solved.as_ref().err().copied();
        let Self { solver, law, u, .. } = self;
        let fresh = report.is_some();
        let ch = law.command_by(state, u, |g, source, x, u| {
            // A gain solved this tick: the paper-exact arithmetic of the per-tick law.
            if fresh && source == GainSource::Fresh && solver.paper_command(x, u).is_ok() {
                return;
            }
            g.apply(x, u);
        });
        Health {
            mode: ch.mode,
            error: ch.error.or(error),
            care: report.and_then(|r| r.care),
            lyapunov_residual: report.and_then(|r| r.lyapunov_residual),
            margins: report.and_then(|r| r.margins),
            time_to_go: self.solver.config().tf - state.at().t,
            source: ch.source,
            gain_age: ch.gain_age,
            compensation: ch.compensation,
        }
    }

    /// The step of a state the entry check rejected: no solve, the safe command.
    fn reject(&mut self, now: Stamp, error: StepError) -> Health {
        let ch = self.law.safe_command(now, error, &mut self.u);
        Health {
            mode: ch.mode,
            error: ch.error,
            care: None,
            lyapunov_residual: None,
            margins: None,
            time_to_go: self.solver.config().tf - now.t,
            source: ch.source,
            gain_age: ch.gain_age,
            compensation: ch.compensation,
        }
    }

    /// Arm at `state` at time `t`, before the clock starts ([`arming::arm`]: the LQR fallback
    /// of A, B frozen there, the command's when solved gains grow older than
    /// [`CommandOptions::max_gain_age_s`], then the cold solve of the state, so that the
    /// first step runs warm). Arming takes the controller's tick 0, as the step it replaces
    /// did: the first step is tick 1. Unarmed, a failed solve holds the last good gain however
    /// old (the LQR law designs its gain at its first state).
    pub fn arm(&mut self, t: f64, state: &State<N>) -> Result<Armed, ArmError> {
        let at = Stamp {
            tick: self.ticks,
            t,
        };
        self.ticks = self.ticks.wrapping_add(1);
        let checked = state.check(at).map_err(ArmError::State)?;
        if !self.is_configured() {
            return Err(ArmError::Fallback(NOT_CONFIGURED));
        }
        arming::arm(&mut self.solver, &mut self.law, checked)
    }

    /// Solve this tick's gain and hand it to the command law.
    fn solve(&mut self, state: CheckedState<'_, N>) -> Result<SolveReport, StepError> {
        if !self.is_configured() {
            return Err(NOT_CONFIGURED);
        }
        match self.solver.solve(state) {
            Ok(r) => {
                if let Some(g) = self.solver.gain() {
                    self.law.accept(g);
                }
                if let (None, Some(lqr)) = (self.law.fallback(), self.solver.lqr_gain()) {
                    self.law.set_fallback(lqr);
                }
                Ok(r)
            }
            Err(e) => {
                self.law.note_failed_solve();
                Err(e)
            }
        }
    }

    /// The Riccati matrix K of the last successful step (K(t) in finite-time mode).
    pub fn riccati_matrix(&self) -> Result<&SMatrix<f64, NX, NX>, LinalgError> {
        self.solver.riccati_matrix()
    }

    /// The gain X = R^-1 B' K of the last successful step (Eq. 14).
    pub fn gain_matrix(&self) -> Result<&SMatrix<f64, N, NX>, LinalgError> {
        self.solver
            .gain()
            .map(|g| &g.x)
            .ok_or(LinalgError::NotReady {
                what: "gain matrix: no successful step",
            })
    }

    /// The anti-stabilising and stabilising CARE solutions of the last step.
    pub fn riccati_solutions(&self) -> (&SMatrix<f64, NX, NX>, &SMatrix<f64, NX, NX>) {
        self.solver.riccati_solutions()
    }

    /// Size of the controller's state and buffers, bytes (all static).
    pub const BYTES: usize = core::mem::size_of::<Self>();
}

/// A step or arming of a controller no [`Controller::configure`] succeeded on.
const NOT_CONFIGURED: StepError = StepError::Solver(LinalgError::NotReady {
    what: "controller not configured",
});

/// The 20-DoF robot's controller.
pub type Sms20Controller = Controller<20, 40, 80>;
