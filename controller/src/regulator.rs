//! One control step of the regulators of the paper (section 3 and 5.3): state in, generalized
//! forces and health out, every buffer in the caller-owned [`Controller`].
//!
//! Finite-time SDRE: SDC (Eq. 12) -> CARE K+, K- (warm-started) -> E, kappa(t), K(t) ->
//! X = R^-1 B' K (Eq. 14) -> u = X (x_ref - x) (Eq. 17). Past Tf the infinite-horizon SDRE (K+)
//! keeps station. LQR: A, B frozen at the first state, K+ solved once.

use crate::dynamics::sdc::{sdc, CoriolisChoice, Sdc};
use crate::finite_time::FiniteTimeWorkspace;
use crate::linalg::{CareOptions, CarePath, CareReport, CareWorkspace, LinalgError};
use crate::multibody::data::Data;
use crate::multibody::model::Model;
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
    /// Relative residual of the E Lyapunov equation (finite-time mode).
    pub lyapunov_residual: f64,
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

/// All state and buffers of the regulator for an `N`-joint model, `NX = 2N` states and the
/// `NH = 2NX` Hamiltonian.
pub struct Controller<const N: usize, const NX: usize, const NH: usize> {
    pub model: Model<N>,
    pub config: Config<N, NX>,
    pub data: Data<N>,
    pub sdc: Sdc<N, NX>,
    care: CareWorkspace<Const<NX>, Const<N>, Const<NH>>,
    finite: FiniteTimeWorkspace<NX>,
    qm: SMatrix<f64, NX, NX>,
    rm: SMatrix<f64, N, N>,
    /// Riccati matrix K and gain X = R^-1 B' K of the last step when `k_formed` (see
    /// [`Self::riccati_matrix`]).
    k: SMatrix<f64, NX, NX>,
    gain: SMatrix<f64, N, NX>,
    k_formed: bool,
    /// Command of the last step.
    pub u: SVector<f64, N>,
    lqr_ready: bool,
    /// The finite-time workspace holds the E of the previous (successful) step.
    finite_valid: bool,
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
    Model(crate::multibody::model::ModelError),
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
            k_formed: true,
            u: SVector::zeros(),
            lqr_ready: false,
            finite_valid: false,
        })
    }

    /// Forget the warm start and the frozen LQR design (a new run).
    pub fn reset(&mut self) {
        self.care.invalidate();
        self.lqr_ready = false;
        self.finite_valid = false;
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
                self.finite_valid = false;
                self.finite.forget_kappa();
                self.k_formed = false;
                Health {
                    mode: Mode::Safe,
                    error: Some(e),
                    care: None,
                    lyapunov_residual: 0.0,
                    time_to_go: self.config.tf - t,
                }
            }
        }
    }

    fn try_step(&mut self, t: f64, x: &SVector<f64, NX>) -> Result<Health, StepError> {
        if let Some(index) = x.iter().position(|v| !v.is_finite()) {
            return Err(StepError::NonFiniteState { index });
        }
        if !t.is_finite() {
            return Err(StepError::NonFiniteTime);
        }
        let time_to_go = self.config.tf - t;
        let mut health = Health {
            mode: Mode::FiniteTime,
            error: None,
            care: None,
            lyapunov_residual: 0.0,
            time_to_go,
        };
        match self.config.law {
            Law::Lqr => {
                health.mode = Mode::Lqr;
                if !self.lqr_ready {
                    self.update_sdc(x)?;
                    let rep = self
                        .care
                        .solve_cold(
                            &self.sdc.a,
                            &self.sdc.b,
                            &self.qm,
                            &self.rm,
                            &self.config.care,
                        )
                        .map_err(StepError::Solver)?;
                    self.k.copy_from(self.care.stabilizing());
                    self.set_gain();
                    self.lqr_ready = true;
                    health.care = Some(rep);
                }
                self.apply_gain(x);
            }
            Law::InfiniteSdre | Law::FiniteTimeSdre => {
                self.update_sdc(x)?;
                let finite = self.config.law == Law::FiniteTimeSdre && time_to_go > 0.0;
                if finite {
                    // Only K- is needed: Acl = A - S K-, E and Phi from its Schur form.
                    let rep = self
                        .care
                        .solve_warm_antistabilizing(
                            &self.sdc.a,
                            &self.sdc.b,
                            &self.qm,
                            &self.rm,
                            &self.config.care,
                        )
                        .map_err(StepError::Solver)?;
                    health.care = Some(rep);
                    let cl = self
                        .care
                        .current_closed_loop_minus()
                        .ok_or(StepError::Solver(LinalgError::SchurFailed {
                            what: "finite-time step: no current Schur form of A - S K-",
                        }))?;
                    let ft = self
                        .finite
                        .kappa_factored(
                            cl,
                            self.care.g_matrix(),
                            self.care.antistabilizing(),
                            &self.config.f,
                            t,
                            self.config.tf,
                        )
                        .map_err(StepError::Solver)?;
                    // u = R^-1 B' K(t) (x_ref - x) from K(t) (x_ref - x), K(t) not formed
                    // (`riccati_matrix` forms it on demand).
                    let dx = self.config.x_ref - x;
                    let mut kdx = SVector::<f64, NX>::zeros();
                    self.finite
                        .riccati_times(self.care.antistabilizing(), &dx, &mut kdx)
                        .map_err(StepError::Solver)?;
                    self.u.gemv_tr(1.0, &self.sdc.b, &kdx, 0.0);
                    for i in 0..N {
                        self.u[i] /= self.config.r[i];
                    }
                    self.k_formed = false;
                    health.lyapunov_residual = ft.lyapunov_residual;
                    self.finite_valid = true;
                } else {
                    if self.finite_valid && self.care.has_solution() {
                        // Hand-over from the finite-time law: K+ = K- + E^-1 (last step's E)
                        // is the warm start of the stabilising solution.
                        if self
                            .finite
                            .stabilizing_from_identity(self.care.antistabilizing(), &mut self.k)
                            .is_ok()
                        {
                            let _ = self.care.seed_stabilizing(&self.k);
                        }
                    }
                    self.finite_valid = false;
                    let rep = self
                        .care
                        .solve_warm_stabilizing(
                            &self.sdc.a,
                            &self.sdc.b,
                            &self.qm,
                            &self.rm,
                            &self.config.care,
                        )
                        .map_err(StepError::Solver)?;
                    health.care = Some(rep);
                    health.mode = if self.config.law == Law::InfiniteSdre {
                        Mode::InfiniteHorizon
                    } else {
                        Mode::StationKeeping
                    };
                    self.k.copy_from(self.care.stabilizing());
                    self.set_gain();
                    self.apply_gain(x);
                }
            }
        }
        if self.u.iter().all(|v| v.is_finite()) {
            Ok(health)
        } else {
            Err(StepError::NonFiniteCommand)
        }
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
        if !self.k_formed {
            self.finite
                .riccati(self.care.antistabilizing(), &mut self.k)?;
            self.set_gain();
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
        self.k_formed = true;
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

/// The 20-DoF robot's controller.
pub type Sms20Controller = Controller<20, 40, 80>;
