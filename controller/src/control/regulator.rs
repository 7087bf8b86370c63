//! One control step of the regulators of the paper (section 3 and 5.3): state in, generalized
//! forces and health out, every buffer in the caller-owned [`Controller`].
//!
//! Finite-time SDRE: SDC (Eq. 12) -> CARE K+, K- (warm-started) -> E, kappa(t), K(t) ->
//! X = R^-1 B' K (Eq. 14) -> u = X (x_ref - x) (Eq. 17). Past Tf the infinite-horizon SDRE (K+)
//! keeps station. LQR: A, B frozen at the first state, K+ solved once.

use crate::control::finite_time::{FiniteTimeReport, FiniteTimeWorkspace};
use crate::data::Data;
use crate::linalg::{CareOptions, CarePath, CareReport, CareWorkspace, LinalgError};
use crate::model::Model;
use crate::sdc::{sdc, CoriolisChoice, Sdc};
use crate::DynamicsError;
use nalgebra::{Const, SMatrix, SVector};

/// Which regulator runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Law {
    /// Finite-time SDRE up to Tf, then infinite-horizon SDRE.
    FiniteTimeSdre,
    /// Infinite-horizon SDRE throughout.
    InfiniteSdre,
    /// LQR with A, B frozen at the first state of the run (section 5.3).
    Lqr,
}

/// The regulator's fixed configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config<const N: usize, const NX: usize> {
    pub law: Law,
    /// Diagonal of Q (state weight), NX entries, >= 0.
    pub q: SVector<f64, NX>,
    /// Diagonal of R (input weight), N entries, > 0.
    pub r: SVector<f64, N>,
    /// Diagonal of F (terminal weight), NX entries, >= 0.
    pub f: SVector<f64, NX>,
    /// Final time Tf of the finite-time problem, s.
    pub tf: f64,
    /// Target state x_ref = [q_ref; 0].
    pub x_ref: SVector<f64, NX>,
    pub coriolis: CoriolisChoice,
    pub care: CareOptions,
}

/// What the step is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    FiniteTime,
    /// t >= Tf: infinite-horizon SDRE for station keeping.
    StationKeeping,
    InfiniteHorizon,
    Lqr,
    /// The step failed; the safe command was output.
    Safe,
}

/// Why a step produced the safe command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepError {
    /// The state had a NaN or infinite entry at this index.
    NonFiniteState {
        index: usize,
    },
    /// Time was not finite.
    NonFiniteTime,
    Dynamics(DynamicsError),
    Solver(LinalgError),
    /// The computed command was not finite.
    NonFiniteCommand,
}

/// Health of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Health {
    pub mode: Mode,
    pub error: Option<StepError>,
    /// Riccati path and figures of this step (`None` when no CARE was solved: LQR after its
    /// first step, or a failed step).
    pub care: Option<CareReport>,
    /// Relative residual of the E Lyapunov equation (`None` unless a finite-time gain was
    /// computed).
    pub lyapunov_residual: Option<f64>,
    /// Tf - t (negative after Tf).
    pub time_to_go: f64,
}

impl Health {
    pub fn ok(&self) -> bool {
        self.error.is_none()
    }
    pub fn care_path(&self) -> Option<CarePath> {
        self.care.map(|c| c.path)
    }
}

/// The safe command: zero generalized force (the plant coasts; no actuator is driven by a bad
/// state or a failed solve).
pub const SAFE_COMMAND: f64 = 0.0;

/// What the Riccati buffers of the [`Controller`] hold after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Solution {
    /// Nothing to form: a new or reset controller, or a failed step.
    None,
    /// `k` and `gain` hold K and X of the last step.
    Formed,
    /// The finite-time workspace holds this step's kappa(t) factored and its E; K(t) and X are
    /// in `k` and `gain` when `formed` (formed on demand by [`Controller::riccati_matrix`]).
    FiniteTime { formed: bool },
}

/// What the last successful step solved, for its [`Health`].
struct Solved {
    care: Option<CareReport>,
    lyapunov_residual: Option<f64>,
}

/// Which CARE solve a step runs (the inputs are always this step's SDC A, B and the weights).
#[derive(Clone, Copy)]
enum CareSolve {
    Cold,
    WarmStabilizing,
    WarmAntistabilizing,
}

/// All state and buffers of the regulator for an `N`-joint model, `NX = 2N` states and the
/// `NH = 2NX` Hamiltonian.
pub struct Controller<const N: usize, const NX: usize, const NH: usize> {
    pub model: Model<N>,
    /// Private: `qm` and `rm` are cached from it ([`Self::config`] reads it).
    config: Config<N, NX>,
    pub data: Data<N>,
    pub sdc: Sdc<N, NX>,
    care: CareWorkspace<Const<NX>, Const<N>, Const<NH>>,
    finite: FiniteTimeWorkspace<NX>,
    qm: SMatrix<f64, NX, NX>,
    rm: SMatrix<f64, N, N>,
    /// Riccati matrix K and gain X = R^-1 B' K of the last step, as `solution` says (see
    /// [`Self::riccati_matrix`]).
    k: SMatrix<f64, NX, NX>,
    gain: SMatrix<f64, N, NX>,
    solution: Solution,
    /// Command of the last step.
    pub u: SVector<f64, N>,
    /// The LQR gain, designed at the first state of an LQR run (A, B frozen there).
    lqr_gain: Option<SMatrix<f64, N, NX>>,
}

/// A configuration that cannot be flown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConfigError {
    /// `field[index]` is out of range or not finite.
    Weight {
        field: &'static str,
        index: usize,
        value: f64,
    },
    FinalTime {
        value: f64,
    },
    Target {
        index: usize,
        value: f64,
    },
    Model(crate::model::ModelError),
    Solver(LinalgError),
}

impl<const N: usize, const NX: usize, const NH: usize> Controller<N, NX, NH> {
    const SIZES_MATCH: () = assert!(
        NX == 2 * N && NH == 2 * NX,
        "Controller needs NX = 2 N and NH = 2 NX"
    );

    /// A controller for `model` with `config`, checked.
    pub fn new(model: Model<N>, config: Config<N, NX>) -> Result<Self, ConfigError> {
        let () = Self::SIZES_MATCH;
        model.validate().map_err(ConfigError::Model)?;
        check_weight("Q", config.q.as_slice(), |v| v >= 0.0)?;
        check_weight("F", config.f.as_slice(), |v| v >= 0.0)?;
        check_weight("R", config.r.as_slice(), |v| v > 0.0)?;
        if !(config.tf.is_finite() && config.tf > 0.0) {
            return Err(ConfigError::FinalTime { value: config.tf });
        }
        if let Some(i) = config.x_ref.iter().position(|v| !v.is_finite()) {
            return Err(ConfigError::Target {
                index: i,
                value: config.x_ref[i],
            });
        }
        let care = CareWorkspace::new(Const::<NX>, Const::<N>, Const::<NH>)
            .map_err(ConfigError::Solver)?;
        Ok(Controller {
            model,
            config,
            data: Data::new(),
            sdc: Sdc::new(),
            care,
            finite: FiniteTimeWorkspace::new(),
            qm: SMatrix::from_diagonal(&config.q),
            rm: SMatrix::from_diagonal(&config.r),
            k: SMatrix::zeros(),
            gain: SMatrix::zeros(),
            solution: Solution::None,
            u: SVector::zeros(),
            lqr_gain: None,
        })
    }

    /// The configuration the controller was built with (fixed: the weight matrices are
    /// cached from it).
    pub fn config(&self) -> &Config<N, NX> {
        &self.config
    }

    /// Replace the Riccati solver's options (iteration caps, tolerances, warm-start
    /// extrapolation); nothing is cached from them.
    pub fn set_care_options(&mut self, care: CareOptions) {
        self.config.care = care;
    }

    /// Forget the warm start and the frozen LQR design (a new run).
    pub fn reset(&mut self) {
        self.care.invalidate();
        self.lqr_gain = None;
        self.solution = Solution::None;
    }

    /// One control step at time `t` (s from the start of the manoeuvre) and state x = [q; qd].
    /// The command is in `self.u`: on any failure it is the safe command and the health says why.
    pub fn step(&mut self, t: f64, x: &SVector<f64, NX>) -> Health {
        match self.try_step(t, x) {
            Ok(h) => h,
            Err(e) => {
                self.u.fill(SAFE_COMMAND);
                // A failed step leaves no half-updated warm start behind, and no K to form.
                self.care.invalidate();
                self.finite.forget_kappa();
                self.solution = Solution::None;
                Health {
                    mode: Mode::Safe,
                    error: Some(e),
                    care: None,
                    lyapunov_residual: None,
                    time_to_go: self.config.tf - t,
                }
            }
        }
    }

    fn try_step(&mut self, t: f64, x: &SVector<f64, NX>) -> Result<Health, StepError> {
        check_state(t, x)?;
        let time_to_go = self.config.tf - t;
        let (mode, solved) = match self.config.law {
            Law::Lqr => (Mode::Lqr, self.lqr_step(x)?),
            Law::FiniteTimeSdre if time_to_go > 0.0 => {
                (Mode::FiniteTime, self.finite_time_step(t, x)?)
            }
            Law::FiniteTimeSdre => (Mode::StationKeeping, self.infinite_horizon_step(x)?),
            Law::InfiniteSdre => (Mode::InfiniteHorizon, self.infinite_horizon_step(x)?),
        };
        if !self.u.iter().all(|v| v.is_finite()) {
            return Err(StepError::NonFiniteCommand);
        }
        Ok(Health {
            mode,
            error: None,
            care: solved.care,
            lyapunov_residual: solved.lyapunov_residual,
            time_to_go,
        })
    }

    /// LQR: A, B frozen at the first state, K+ solved once (cold), u = X (x_ref - x).
    fn lqr_step(&mut self, x: &SVector<f64, NX>) -> Result<Solved, StepError> {
        let mut care = None;
        if self.lqr_gain.is_none() {
            self.update_sdc(x)?;
            care = Some(self.solve_care(CareSolve::Cold)?);
            self.k.copy_from(self.care.stabilizing());
            self.set_gain();
            self.lqr_gain = Some(self.gain);
        }
        if let Some(gain) = &self.lqr_gain {
            let dx = self.config.x_ref - x;
            self.u.gemv(1.0, gain, &dx, 0.0);
        }
        self.solution = Solution::Formed;
        Ok(Solved {
            care,
            lyapunov_residual: None,
        })
    }

    /// Finite-time SDRE before Tf: only K- is needed (Acl = A - S K-, E and Phi from its Schur
    /// form); u = R^-1 B' K(t) (x_ref - x) from K(t) (x_ref - x), K(t) not formed
    /// ([`Self::riccati_matrix`] forms it on demand).
    fn finite_time_step(&mut self, t: f64, x: &SVector<f64, NX>) -> Result<Solved, StepError> {
        self.update_sdc(x)?;
        let care = self.solve_care(CareSolve::WarmAntistabilizing)?;
        let ft = self.factor_kappa(t).map_err(StepError::Solver)?;
        self.command_from_kappa(x).map_err(StepError::Solver)?;
        self.solution = Solution::FiniteTime { formed: false };
        Ok(Solved {
            care: Some(care),
            lyapunov_residual: Some(ft.lyapunov_residual),
        })
    }

    /// kappa(t) of this step's K- and its closed-loop Schur form.
    fn factor_kappa(&mut self, t: f64) -> Result<FiniteTimeReport, LinalgError> {
        let cl = self
            .care
            .current_closed_loop_minus()
            .ok_or(LinalgError::NotReady {
                what: "finite-time step: no current Schur form of A - S K-",
            })?;
        self.finite.kappa_factored(
            cl,
            self.care.g_matrix(),
            self.care.antistabilizing(),
            &self.config.f,
            t,
            self.config.tf,
        )
    }

    /// u = R^-1 B' (K(t) (x_ref - x)) after [`Self::factor_kappa`].
    fn command_from_kappa(&mut self, x: &SVector<f64, NX>) -> Result<(), LinalgError> {
        let dx = self.config.x_ref - x;
        let mut kdx = SVector::<f64, NX>::zeros();
        self.finite
            .riccati_times(self.care.antistabilizing(), &dx, &mut kdx)?;
        self.u.gemv_tr(1.0, &self.sdc.b, &kdx, 0.0);
        for i in 0..N {
            self.u[i] /= self.config.r[i];
        }
        Ok(())
    }

    /// Infinite-horizon SDRE (and station keeping past Tf): warm K+, u = X (x_ref - x).
    fn infinite_horizon_step(&mut self, x: &SVector<f64, NX>) -> Result<Solved, StepError> {
        self.update_sdc(x)?;
        if matches!(self.solution, Solution::FiniteTime { .. }) && self.care.has_solution() {
            self.seed_from_finite_time();
        }
        // The finite-time E is used once, by the hand-over.
        self.solution = Solution::None;
        let care = self.solve_care(CareSolve::WarmStabilizing)?;
        self.k.copy_from(self.care.stabilizing());
        self.set_gain();
        self.apply_gain(x);
        self.solution = Solution::Formed;
        Ok(Solved {
            care: Some(care),
            lyapunov_residual: None,
        })
    }

    /// Hand-over from the finite-time law: K+ = K- + E^-1 (last step's E) is the warm start
    /// of the stabilising solution (ignored when E does not factor: the solve then starts from
    /// its own warm start).
    fn seed_from_finite_time(&mut self) {
        if self
            .finite
            .stabilizing_from_identity(self.care.antistabilizing(), &mut self.k)
            .is_ok()
        {
            let _ = self.care.seed_stabilizing(&self.k);
        }
    }

    /// One CARE solve on this step's SDC pair and the weights.
    fn solve_care(&mut self, which: CareSolve) -> Result<CareReport, StepError> {
        let Self {
            care,
            sdc,
            qm,
            rm,
            config,
            ..
        } = self;
        let (a, b, opts) = (&sdc.a, &sdc.b, &config.care);
        match which {
            CareSolve::Cold => care.solve_cold(a, b, qm, rm, opts),
            CareSolve::WarmStabilizing => care.solve_warm_stabilizing(a, b, qm, rm, opts),
            CareSolve::WarmAntistabilizing => care.solve_warm_antistabilizing(a, b, qm, rm, opts),
        }
        .map_err(StepError::Solver)
    }

    fn update_sdc(&mut self, x: &SVector<f64, NX>) -> Result<(), StepError> {
        let q: SVector<f64, N> = x.fixed_rows::<N>(0).into_owned();
        let qd: SVector<f64, N> = x.fixed_rows::<N>(N).into_owned();
        sdc(
            &self.model,
            &mut self.data,
            &mut self.sdc,
            &q,
            &qd,
            self.config.coriolis,
        )
        .map_err(StepError::Dynamics)
    }

    /// u = X (x_ref - x), Eq. 17.
    fn apply_gain(&mut self, x: &SVector<f64, NX>) {
        let dx = self.config.x_ref - x;
        self.u.gemv(1.0, &self.gain, &dx, 0.0);
    }

    /// The Riccati matrix K of the last step (in finite-time mode the step computes
    /// K(t) (x_ref - x) only; K(t) is formed here, once, on demand). An error after a failed
    /// step.
    pub fn riccati_matrix(&mut self) -> Result<&SMatrix<f64, NX, NX>, LinalgError> {
        match self.solution {
            Solution::None => {
                return Err(LinalgError::NotReady {
                    what: "Riccati matrix: no successful step since the last failure or reset",
                })
            }
            Solution::Formed | Solution::FiniteTime { formed: true } => {}
            Solution::FiniteTime { formed: false } => {
                self.finite
                    .riccati(self.care.antistabilizing(), &mut self.k)?;
                self.set_gain();
                self.solution = Solution::FiniteTime { formed: true };
            }
        }
        Ok(&self.k)
    }

    /// The gain X = R^-1 B' K of the last successful step (Eq. 14; formed on demand as
    /// [`Self::riccati_matrix`]).
    pub fn gain_matrix(&mut self) -> Result<&SMatrix<f64, N, NX>, LinalgError> {
        self.riccati_matrix()?;
        Ok(&self.gain)
    }

    /// X = R^-1 B' K (R diagonal).
    fn set_gain(&mut self) {
        self.gain.gemm_tr(1.0, &self.sdc.b, &self.k, 0.0);
        for i in 0..N {
            let ri = 1.0 / self.config.r[i];
            for j in 0..NX {
                self.gain[(i, j)] *= ri;
            }
        }
    }

    /// The anti-stabilising and stabilising CARE solutions of the last step.
    pub fn riccati_solutions(&self) -> (&SMatrix<f64, NX, NX>, &SMatrix<f64, NX, NX>) {
        (self.care.antistabilizing(), self.care.stabilizing())
    }

    /// Size of the controller's state and buffers, bytes (all static).
    pub const BYTES: usize = core::mem::size_of::<Self>();
}

/// The first entry of a weight diagonal that is not finite or fails `ok`.
fn check_weight(
    field: &'static str,
    w: &[f64],
    ok: impl Fn(f64) -> bool,
) -> Result<(), ConfigError> {
    match w.iter().position(|&v| !(v.is_finite() && ok(v))) {
        Some(index) => Err(ConfigError::Weight {
            field,
            index,
            value: w[index],
        }),
        None => Ok(()),
    }
}

/// The first non-finite entry of the state, then the time.
fn check_state<const NX: usize>(t: f64, x: &SVector<f64, NX>) -> Result<(), StepError> {
    if let Some(index) = x.iter().position(|v| !v.is_finite()) {
        return Err(StepError::NonFiniteState { index });
    }
    if !t.is_finite() {
        return Err(StepError::NonFiniteTime);
    }
    Ok(())
}

/// The 20-DoF robot's controller.
pub type Sms20Controller = Controller<20, 40, 80>;
