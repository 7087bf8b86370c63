//! The gain solver of the slow task (the paper's section 3 up to Eq. 14): from a state
//! snapshot and its time, SDC (Eq. 12) -> CARE K+, K- (warm-started) -> E, kappa(t), K(t) ->
//! X = R^-1 B' K(t), into a [`Gain`] the command applies. Past Tf the infinite-horizon SDRE
//! (K+) keeps station. LQR: A, B frozen at arming, K+ solved once.
//!
//! Every loop is capped: the CARE's sign iteration, Newton and chord steps by
//! [`crate::linalg::CareOptions`], the Schur QR sweeps and the exponential's squarings inside
//! the linear algebra; the rest is fixed-size. A failed solve leaves the last good gain in
//! place (nothing is published) and keeps the warm start unless the CARE itself failed (the
//! CARE then holds no solution and its next solve runs cold).

use crate::control::compensation::{
    Compensated, Compensation, CompensationError, SolveTime, StatePrediction,
};
use crate::control::config::{Config, ConfigError, Law};
use crate::control::finite_time::{FactoredFiniteTime, FiniteTimeReport, Problem};
use crate::control::gain::{Gain, Stamp};
use crate::control::health::{GainAge, Margins, Mode, StepError};
use crate::control::latency::LatencyEstimate;
use crate::control::prediction::PredictionWorkspace;
use crate::control::state::{CheckedState, State};
use crate::dynamics::sdc::{sdc, Sdc};
use crate::in_place::InPlace;
use crate::linalg::dense::{gemv, gemv_tr};
use crate::linalg::{filled, CareOptions, CareReport, CareWorkspace, LinalgError, Weight};
use crate::multibody::data::Data;
use crate::multibody::model::{Inertia, Joint, JointKind, Model, Pose, ToolFrame, MAX_TOOL_FRAMES};
use nalgebra::{Const, SMatrix, SVector};

/// What the Riccati buffers of the [`GainSolver`] hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Solution {
    /// Nothing: a new or reset solver, or a failed solve.
    None,
    /// `k` holds K+ (infinite horizon, station keeping, LQR) and `gain` its X.
    Infinite,
    /// `k` holds the finite-time K(t), `gain` its X, and the finite-time workspace this
    /// solve's kappa(t) and E (E seeds the hand-over to station keeping).
    FiniteTime,
}

/// The robot of a configured solver. `repr(C, u8)`, so that the unconfigured value is the tag
/// 0 followed by nothing: an `Option<Model>` would keep `None` in a niche of the model's joint
/// enums, one non-zero byte that makes the all-zero [`GainSolver::UNCONFIGURED`] a constant
/// of its own in the image instead of a `memset`.
#[repr(C, u8)]
enum Robot<const N: usize> {
    Unset,
    Set(Model<N>),
}

impl<const N: usize> Robot<N> {
    /// A `Set` robot of placeholder joints: a first [`Self::set`] switches to it and copies
    /// the model over it at once (LLVM keeps only the tag of this store).
    const PLACEHOLDER: Self = {
        const JOINT: Joint = Joint {
            name: "",
            link: "",
            kind: JointKind::Revolute,
            parent: None,
            placement: Pose::IDENTITY,
            axis: [0.0; 3],
            screw_home: [0.0; 6],
            home: Pose::IDENTITY,
            inertia: Inertia::ZERO,
        };
        Robot::Set(Model {
            name: "",
            joints: [JOINT; N],
            tools: [ToolFrame::UNUSED; MAX_TOOL_FRAMES],
            n_tools: 0,
        })
    };

    /// `*self = Robot::Set(*model)`, written where it lies: that expression built the whole
    /// enum on the stack and copied it, the deepest frame of arming in
    /// place (`sms20_init`, flight-image/README.md "Memory budget"). Here the model is copied
    /// straight into the `Set` payload.
    fn set(&mut self, model: &Model<N>) {
        if let Robot::Unset = self {
            *self = Self::PLACEHOLDER;
        }
        if let Robot::Set(m) = self {
            *m = *model;
        }
    }
}

/// Which CARE solve a step runs (the inputs are always this step's SDC A, B and the weights).
#[derive(Clone, Copy)]
enum CareSolve {
    Cold,
    WarmStabilizing,
    WarmAntistabilizing,
}

/// Figures of one successful gain solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveReport {
    pub mode: Mode,
    /// Riccati path and figures (`None` when no CARE was solved: LQR after arming).
    pub care: Option<CareReport>,
    /// Relative residual of the E Lyapunov equation (finite-time mode only).
    pub lyapunov_residual: Option<f64>,
    /// Controllability and observability margins (finite-time mode only: [`Margins`]).
    pub margins: Option<Margins>,
    /// Tf - t of the time the gain was solved for (negative after Tf).
    pub time_to_go: f64,
    /// How far after the snapshot the gain was solved for, and with what.
    pub lead: GainAge,
    pub compensation: Compensated,
}

/// What one solve is for: the snapshot's stamp (the gain ages from it), the lead it is solved
/// ahead by, the time of its K(t), the state it linearises at, and the compensations done.
#[derive(Clone, Copy)]
struct Plan {
    at: Stamp,
    lead: GainAge,
    t: f64,
    compensated: Compensated,
}

/// Which state a solve linearises at: the caller's snapshot, or the solver's prediction of it.
#[derive(Clone, Copy)]
enum At<'a, const N: usize> {
    Snapshot(&'a State<N>),
    Predicted,
}

/// All state and buffers of the gain solve for an `N`-joint model, `NX = 2N` states and the
/// `NH = 2NX` Hamiltonian (every matrix lives here, none on the stack).
pub struct GainSolver<const N: usize, const NX: usize, const NH: usize> {
    /// The robot ([`Robot::Unset`] until [`Self::configure`] succeeds).
    model: Robot<N>,
    /// Private: `rm` is cached from it, and Q is taken as checked from it ([`Self::config`]
    /// reads it).
    config: Config<N, NX>,
    pub data: Data<N>,
    pub sdc: Sdc<N, NX>,
    care: CareWorkspace<Const<NX>, Const<N>, Const<NH>>,
    finite: FactoredFiniteTime<NX>,
    rm: SMatrix<f64, N, N>,
    /// Riccati matrix K of the last successful solve, as `solution` says.
    k: SMatrix<f64, NX, NX>,
    solution: Solution,
    /// Two gain buffers: `gains[good]` is the gain of the last successful solve (the last good
    /// gain), the other receives the next solve's.
    gains: [Gain<N, NX>; 2],
    good: Option<usize>,
    /// The LQR gain designed at arming (A, B frozen at the arming state).
    lqr: InPlace<Gain<N, NX>>,
    /// Gain freshness (issue 25): what to lead the gains by, and the latency observed.
    compensation: Compensation,
    latency: LatencyEstimate,
    prediction: PredictionWorkspace<N>,
    /// What the solve under way is for (kept here, not passed down the solve's frames: the
    /// flight targets' stack).
    plan: Plan,
}

impl<const N: usize, const NX: usize, const NH: usize> GainSolver<N, NX, NH> {
    const SIZES_MATCH: () = assert!(
        NX == 2 * N && NH == 2 * NX,
        "the gain solver needs NX = 2 N and NH = 2 NX"
    );

    /// A gain solver for `model` with `config`, checked: [`Self::unconfigured`] then
    /// [`Self::configure`].
    pub fn new(model: Model<N>, config: Config<N, NX>) -> Result<Self, ConfigError> {
        let mut solver = Self::UNCONFIGURED;
        solver.configure(&model, &config)?;
        Ok(solver)
    }

    /// No model, every buffer zero (an all-zero value), at compile time: the first half of
    /// [`Self::new`], for a caller that places the solver itself (a static or C-owned slot
    /// takes it by a copy of constant memory, no stack temporaries) and then calls
    /// [`Self::configure`] there. Until then every solve and arming is an error.
    pub const UNCONFIGURED: Self = {
        let () = Self::SIZES_MATCH;
        GainSolver {
            model: Robot::Unset,
            config: Config::UNSET,
            data: Data::ZEROED,
            sdc: Sdc::ZEROED,
            care: CareWorkspace::ZEROED,
            finite: FactoredFiniteTime::ZEROED,
            rm: filled(0.0),
            k: filled(0.0),
            solution: Solution::None,
            gains: [Gain::BUFFER, Gain::BUFFER],
            good: None,
            lqr: InPlace::empty(Gain::BUFFER),
            compensation: Compensation::NONE,
            latency: LatencyEstimate::EMPTY,
            prediction: PredictionWorkspace::ZEROED,
            plan: Plan::of_snapshot(Stamp { tick: 0, t: 0.0 }),
        }
    };

    /// Check `model` and `config` and take them, where the solver lies: a new run (no warm
    /// start, no gain, not armed). On an error nothing changes.
    pub fn configure(
        &mut self,
        model: &Model<N>,
        config: &Config<N, NX>,
    ) -> Result<(), ConfigError> {
        model.validate().map_err(ConfigError::Model)?;
        config.check()?;
        self.model.set(model);
        self.config = *config;
        self.data.reset();
        self.sdc.set_constant_blocks();
        self.finite.set_expm_options();
        self.rm.fill(0.0);
        for i in 0..N {
            self.rm[(i, i)] = config.r[i];
        }
        self.reset();
        Ok(())
    }

    /// The robot model (`None` until configured).
    pub fn model(&self) -> Option<&Model<N>> {
        match &self.model {
            Robot::Set(model) => Some(model),
            Robot::Unset => None,
        }
    }

    /// Back to no robot, as [`Self::UNCONFIGURED`] (every solve and arming an error) and the
    /// run forgotten; the configuration's buffers keep their values until the next
    /// [`Self::configure`].
    pub fn unconfigure(&mut self) {
        self.model = Robot::Unset;
        self.reset();
    }

    /// The configuration the solver was built with (fixed: R's matrix is cached from it, and
    /// Q is taken from it as checked).
    pub fn config(&self) -> &Config<N, NX> {
        &self.config
    }

    /// Replace the Riccati solver's options (iteration caps, tolerances, warm-start
    /// extrapolation); nothing is cached from them.
    pub fn set_care_options(&mut self, care: CareOptions) {
        self.config.care = care;
    }

    /// The gain-freshness compensation (issue 25): checked and taken, the latency observed so
    /// far forgotten. On an error nothing changes. [`Compensation::NONE`] until set; kept by
    /// [`Self::configure`] and [`Self::reset`].
    pub fn set_compensation(&mut self, c: &Compensation) -> Result<(), CompensationError> {
        c.check()?;
        self.compensation = *c;
        self.latency = LatencyEstimate::new(c.latency);
        Ok(())
    }

    pub fn compensation(&self) -> &Compensation {
        &self.compensation
    }

    /// One observed latency: from a snapshot to the first command that applied its gain.
    pub fn observe_latency(&mut self, age: GainAge) {
        self.latency.observe(age);
    }

    /// The hand-over's first-use report `number` (taken once: [`LatencyEstimate::observe_report`]).
    pub fn observe_latency_report(&mut self, number: u64, age: GainAge) {
        self.latency.observe_report(number, age);
    }

    /// The latency estimate.
    pub fn latency(&self) -> &LatencyEstimate {
        &self.latency
    }

    /// What [`Self::solve`] leads its gain by: the expected latency when the compensation uses
    /// it, else zero.
    pub fn expected_lead(&self) -> GainAge {
        if self.compensation.leads() {
            self.latency.expected()
        } else {
            GainAge::ZERO
        }
    }

    /// Forget the warm start, the last gain, the arming design and the latency observed (a new
    /// run).
    pub fn reset(&mut self) {
        self.latency.clear();
        self.care.invalidate();
        self.finite.forget_kappa();
        self.lqr.clear();
        self.good = None;
        self.solution = Solution::None;
    }

    /// The fallback half of arming ([`crate::control::arming::arm`] is the whole): the LQR gain
    /// of A, B frozen at `state` for the target x_ref (the LQR law's gain, and the command's
    /// fallback when solved gains grow too old). One cold CARE; the warm start is then dropped,
    /// so the first solve after it is the cold solve of an unarmed run.
    pub fn arm(&mut self, state: CheckedState<'_, N>) -> Result<&Gain<N, NX>, StepError> {
        self.plan = Plan::of_snapshot(state.at());
        self.lqr.clear();
        self.update_sdc(At::Snapshot(state.state()))?;
        let rep = self.solve_care(CareSolve::Cold);
        self.care.invalidate();
        self.solution = Solution::None;
        rep?;
        self.k.copy_from(self.care.stabilizing());
        let i = self.form_gain(Mode::Lqr)?;
        Ok(self.lqr.fill_from(&self.gains[i]))
    }

    /// The arming design ([`Self::arm`]).
    pub fn lqr_gain(&self) -> Option<&Gain<N, NX>> {
        self.lqr.get()
    }

    /// Solve the gain of the checked `state` (its t in s from the start of the manoeuvre) for
    /// the time it is expected to be applied: [`Self::solve_for`] with [`Self::expected_lead`].
    pub fn solve(&mut self, state: CheckedState<'_, N>) -> Result<SolveReport, StepError> {
        self.solve_for(state, self.expected_lead())
    }

    /// Solve the gain of the checked `state` to be applied `lead` after it: K(t) at
    /// `t + lead` ([`SolveTime::ExpectedUse`]) and the state predicted to then
    /// ([`StatePrediction::SdcModel`]) as the compensation says (a zero lead, or neither: the
    /// gain of the snapshot itself, issue 13's). On success the gain is [`Self::gain`]; on
    /// failure the last good gain stays there and nothing else of it changes.
    pub fn solve_for(
        &mut self,
        state: CheckedState<'_, N>,
        lead: GainAge,
    ) -> Result<SolveReport, StepError> {
        self.plan = self.plan(state.at(), lead);
        let x = state.state();
        // A prediction needs a gain in flight; without one the gain is of the snapshot's state.
        let predicting = self.plan.compensated.state == StatePrediction::SdcModel;
        let at = if predicting && self.predict(x, lead.seconds)? {
            At::Predicted
        } else {
            self.plan.compensated.state = StatePrediction::Snapshot;
            At::Snapshot(x)
        };
        let time_to_go = self.config.tf - self.plan.t;
        let result = match self.config.law {
            Law::Lqr => self.lqr_solve(at),
            Law::FiniteTimeSdre if time_to_go > 0.0 => self.finite_time_solve(at),
            Law::FiniteTimeSdre => self.infinite_horizon_solve(at, Mode::StationKeeping),
            Law::InfiniteSdre => self.infinite_horizon_solve(at, Mode::InfiniteHorizon),
        };
        let (mode, care, lyapunov_residual, margins) = result.inspect_err(|_| {
            // No E or kappa to reuse; the CARE keeps its warm start unless it failed itself.
            self.solution = Solution::None;
            self.finite.forget_kappa();
        })?;
        Ok(SolveReport {
            mode,
            care,
            lyapunov_residual,
            margins,
            time_to_go,
            lead: self.plan.lead,
            compensation: self.plan.compensated,
        })
    }

    /// The plan of a solve of the snapshot at `at` led by `lead` under the compensation (the
    /// state prediction still to be done).
    fn plan(&self, at: Stamp, lead: GainAge) -> Plan {
        let c = &self.compensation;
        if !(c.leads() && lead.seconds > 0.0) || self.config.law == Law::Lqr {
            return Plan {
                compensated: Compensated {
                    interpolation: c.interpolation,
                    ..Compensated::NONE
                },
                ..Plan::of_snapshot(at)
            };
        }
        Plan {
            at,
            lead,
            t: match c.solve_time {
                SolveTime::ExpectedUse => at.t + lead.seconds,
                SolveTime::Snapshot => at.t,
            },
            compensated: c.choices(),
        }
    }

    /// The snapshot `x` advanced by `horizon` s through its SDC model under the last good
    /// gain (the commands in flight), into the prediction workspace; `false` (nothing done)
    /// without a gain in flight.
    #[inline(never)]
    fn predict(&mut self, x: &State<N>, horizon: f64) -> Result<bool, StepError> {
        let Some(i) = self.good else {
            return Ok(false);
        };
        self.update_sdc(At::Snapshot(x))?;
        let Self {
            prediction,
            sdc,
            gains,
            ..
        } = self;
        prediction
            .predict(sdc, &gains[i], x, horizon)
            .map_err(StepError::Solver)?;
        Ok(true)
    }

    /// The gain of the last successful solve (`None` before the first, or after a reset).
    pub fn gain(&self) -> Option<&Gain<N, NX>> {
        self.good.map(|i| &self.gains[i])
    }

    /// LQR: the arming design (armed here at the first state if not yet armed), restamped.
    /// Out of line, as are the other laws' solves: inlined, the moves of their reports made
    /// `solve` a large frame on the A53 under every CARE solve (flight-image/README.md,
    /// "Memory budget", with its size).
    #[inline(never)]
    fn lqr_solve(&mut self, x: At<'_, N>) -> Solved {
        let mut care = None;
        if self.lqr.is_none() {
            self.update_sdc(x)?;
            let rep = self.solve_care(CareSolve::Cold)?;
            self.k.copy_from(self.care.stabilizing());
            let i = self.form_gain(Mode::Lqr)?;
            self.lqr.fill_from(&self.gains[i]);
            care = Some(rep);
        }
        let i = self.good.map_or(0, |i| 1 - i);
        if let Some(lqr) = self.lqr.get() {
            self.gains[i].clone_from(lqr);
            self.gains[i].state = self.plan.at;
            self.gains[i].compensation = self.plan.compensated;
        }
        self.good = Some(i);
        self.solution = Solution::Infinite;
        Ok((Mode::Lqr, care, None, None))
    }

    /// Finite-time SDRE before Tf: only K- is needed (Acl = A - S K-, E and Phi from its Schur
    /// form), then K(t) = K- + kappa(t)^-1 and X; the margins from this solve's E~. Out of
    /// line (see [`Self::lqr_solve`]).
    #[inline(never)]
    fn finite_time_solve(&mut self, x: At<'_, N>) -> Solved {
        self.update_sdc(x)?;
        let care = self.solve_care(CareSolve::WarmAntistabilizing)?;
        let ft = self
            .finite_time_gain(self.plan.t)
            .map_err(StepError::Solver)?;
        self.good = Some(self.form_gain(Mode::FiniteTime)?);
        self.solution = Solution::FiniteTime;
        let margins = self.finite.margins(&self.config.q);
        Ok((
            Mode::FiniteTime,
            Some(care),
            Some(ft.lyapunov_residual),
            Some(margins),
        ))
    }

    /// kappa(t) and K(t) into `k` from this solve's K- and its closed-loop Schur form, in the
    /// Riccati solver's scratch (free after its call).
    fn finite_time_gain(&mut self, t: f64) -> Result<FiniteTimeReport, LinalgError> {
        let mut lent = self.care.lend();
        let cl = lent.closed_loop_minus.ok_or(NO_CLOSED_LOOP)?;
        let problem = Problem {
            closed_loop: cl,
            g: lent.g,
            k_minus: lent.k_minus,
            f: &self.config.f,
            tf: self.config.tf,
        };
        self.finite
            .gain_factored(&problem, t, &mut self.k, &mut lent.scratch)
    }

    /// Infinite-horizon SDRE (and station keeping past Tf): warm K+ and its X. Out of line
    /// (see [`Self::lqr_solve`]).
    #[inline(never)]
    fn infinite_horizon_solve(&mut self, x: At<'_, N>, mode: Mode) -> Solved {
        self.update_sdc(x)?;
        if self.solution == Solution::FiniteTime && self.care.has_solution() {
            self.seed_from_finite_time();
        }
        // The finite-time E is used once, by the hand-over.
        self.solution = Solution::None;
        let care = self.solve_care(CareSolve::WarmStabilizing)?;
        self.k.copy_from(self.care.stabilizing());
        self.good = Some(self.form_gain(mode)?);
        self.solution = Solution::Infinite;
        Ok((mode, Some(care), None, None))
    }

    /// Hand-over from the finite-time law: K+ = K- + E^-1 (last solve's E) is the warm start
    /// of the stabilising solution (ignored when E does not factor: the solve then starts from
    /// its own warm start).
    fn seed_from_finite_time(&mut self) {
        let mut lent = self.care.lend();
        let Some(cl) = lent.closed_loop_minus else {
            return;
        };
        if self
            .finite
            .stabilizing_from_identity(&cl.ut, lent.k_minus, &mut self.k, &mut lent.scratch)
            .is_ok()
        {
            let _ = self.care.seed_stabilizing(&self.k);
        }
    }

    /// One CARE solve on this step's SDC pair and the weights (Q the configuration's
    /// diagonal, checked by [`Self::configure`]).
    fn solve_care(&mut self, which: CareSolve) -> Result<CareReport, StepError> {
        let Self {
            care,
            sdc,
            rm,
            config,
            ..
        } = self;
        let (a, b, opts) = (&sdc.a, &sdc.b, &config.care);
        let q = Weight::configured_diagonal(&config.q);
        match which {
            CareSolve::Cold => care.solve_cold(a, b, q, rm, opts),
            CareSolve::WarmStabilizing => care.solve_warm_stabilizing(a, b, q, rm, opts),
            CareSolve::WarmAntistabilizing => care.solve_warm_antistabilizing(a, b, q, rm, opts),
        }
        .map_err(StepError::Solver)
    }

    /// The SDC pair A(x), B(x) at the snapshot or the predicted state.
    fn update_sdc(&mut self, x: At<'_, N>) -> Result<(), StepError> {
        let Self {
            model,
            data,
            sdc: pair,
            config,
            prediction,
            ..
        } = self;
        let Robot::Set(model) = model else {
            return Err(StepError::Solver(LinalgError::NotReady {
                what: "gain solver not configured",
            }));
        };
        let x = match x {
            At::Snapshot(x) => x,
            At::Predicted => &prediction.x,
        };
        sdc(model, data, pair, &x.q, &x.qd, config.coriolis).map_err(StepError::Dynamics)
    }

    /// X = R^-1 B' K (R diagonal, Eq. 14), stamped with the plan's (`self.plan`) snapshot, lead
    /// and compensations, with the target, into the gain buffer that does not hold the last good
    /// gain; its index, or an error for a non-finite X (the last good gain untouched either
    /// way).
    fn form_gain(&mut self, mode: Mode) -> Result<usize, StepError> {
        let i = self.good.map_or(0, |i| 1 - i);
        let g = &mut self.gains[i];
        // The SDC's B = [0; M^-1] (NX = 2N) with M^-1 exactly symmetric (mirrored by its
        // Cholesky inverse): B' K = M^-1 K[N.., :], a quarter of the dense product.
        crate::linalg::dense::gemm_strided(
            1.0,
            self.sdc.b.as_slice(),
            N,
            NX,
            N,
            N,
            &self.k.as_slice()[N..],
            NX,
            NX,
            0.0,
            g.x.as_mut_slice(),
            N,
        );
        let rinv = self.config.r.map(|r| 1.0 / r);
        for col in g.x.as_mut_slice().chunks_exact_mut(N) {
            for (x, ri) in col.iter_mut().zip(rinv.iter()) {
                *x *= ri;
            }
        }
        g.x_ref.copy_from(&self.config.x_ref);
        let plan = &self.plan;
        g.state = plan.at;
        g.lead = plan.lead;
        g.compensation = plan.compensated;
        g.horizon_end = match mode {
            Mode::FiniteTime => self.config.tf,
            _ => f64::INFINITY,
        };
        g.mode = mode;
        g.serial = 0;
        if g.is_finite() {
            Ok(i)
        } else {
            Err(StepError::Solver(LinalgError::NonFinite {
                what: "gain X = R^-1 B' K",
            }))
        }
    }

    /// The paper-exact command of the last successful solve at its own state `x`: in
    /// finite-time mode u = R^-1 B' (K(t) (x_ref - x)) (K(t) applied to the vector, the
    /// rounding of the per-tick law the recorded trajectories come from), else X (x_ref - x).
    pub fn paper_command(
        &mut self,
        x: &State<N>,
        u: &mut SVector<f64, N>,
    ) -> Result<(), StepError> {
        let dx = x.offset_to(&self.config.x_ref);
        match (self.solution, self.good) {
            (Solution::None, _) | (_, None) => {
                return Err(StepError::Solver(LinalgError::NotReady {
                    what: "paper command: no successful solve",
                }))
            }
            (Solution::Infinite, Some(i)) => gemv(u, &self.gains[i].x, &dx, 0.0),
            (Solution::FiniteTime, Some(_)) => {
                // kappa(t) pairs with the Riccati solver's K- and closed loop, untouched since
                // the finite-time solve (`Solution::FiniteTime`).
                let cl = self
                    .care
                    .current_closed_loop_minus()
                    .ok_or(StepError::Solver(NO_CLOSED_LOOP))?;
                let mut kdx = SVector::<f64, NX>::zeros();
                self.finite
                    .riccati_times(&cl.ut, self.care.antistabilizing(), &dx, &mut kdx)
                    .map_err(StepError::Solver)?;
                gemv_tr(u, &self.sdc.b, &kdx);
                for i in 0..N {
                    u[i] /= self.config.r[i];
                }
            }
        }
        Ok(())
    }

    /// The Riccati matrix K of the last successful solve (K(t) in finite-time mode, K+
    /// otherwise).
    pub fn riccati_matrix(&self) -> Result<&SMatrix<f64, NX, NX>, LinalgError> {
        match self.solution {
            Solution::None => Err(LinalgError::NotReady {
                what: "Riccati matrix: no successful solve since the last failure or reset",
            }),
            Solution::Infinite | Solution::FiniteTime => Ok(&self.k),
        }
    }

    /// The anti-stabilising and stabilising CARE solutions of the last solve.
    pub fn riccati_solutions(&self) -> (&SMatrix<f64, NX, NX>, &SMatrix<f64, NX, NX>) {
        (self.care.antistabilizing(), self.care.stabilizing())
    }

    /// Size of the solver's state and buffers, bytes (all static).
    pub const BYTES: usize = core::mem::size_of::<Self>();
}

impl Plan {
    /// The gain of the snapshot at `at` itself (issue 13's).
    const fn of_snapshot(at: Stamp) -> Self {
        Plan {
            at,
            lead: GainAge::ZERO,
            t: at.t,
            compensated: Compensated::NONE,
        }
    }
}

/// The finite-time law without the current Schur form of A - S K-.
const NO_CLOSED_LOOP: LinalgError = LinalgError::NotReady {
    what: "finite-time step: no current Schur form of A - S K-",
};

/// Mode, CARE figures, Lyapunov residual and margins of one successful solve of one law.
type Solved = Result<(Mode, Option<CareReport>, Option<f64>, Option<Margins>), StepError>;
