//! What the regulator reports: the mode of the law, why a command is degraded or zero, how old
//! the gain behind it is, and the controllability and observability margins of its solve.

use crate::control::compensation::CommandCompensation;
use crate::linalg::{CarePath, CareReport, CholeskyWorkspace, LinalgError};
use crate::DynamicsError;
use nalgebra::{Const, SMatrix, SVector};

/// What the step is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    FiniteTime,
    /// t >= Tf: infinite-horizon SDRE for station keeping.
    StationKeeping,
    InfiniteHorizon,
    Lqr,
    /// No valid gain or a bad state: the safe command was output.
    Safe,
}

impl Mode {
    /// A stable code for the mode (the hand-over's words).
    pub fn code(self) -> u32 {
        match self {
            Mode::FiniteTime => 1,
            Mode::StationKeeping => 2,
            Mode::InfiniteHorizon => 3,
            Mode::Lqr => 4,
            Mode::Safe => 5,
        }
    }

    /// The mode of [`Self::code`].
    pub fn from_code(code: u32) -> Option<Mode> {
        Some(match code {
            1 => Mode::FiniteTime,
            2 => Mode::StationKeeping,
            3 => Mode::InfiniteHorizon,
            4 => Mode::Lqr,
            5 => Mode::Safe,
            _ => return None,
        })
    }
}

/// Why a step or a gain solve failed, or why a command is the safe command.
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
    /// No gain was ever published and no fallback was designed at arming.
    NoGain,
}

/// Which gain a command used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GainSource {
    /// The newest gain, and the newest gain solve succeeded.
    Fresh,
    /// The newest gain, held: `failed_solves` gain solves failed since it was published, or
    /// (with `failed_solves` 0 when no solve failed) it is older than the limit and there is
    /// no fallback.
    Held { failed_solves: u64 },
    /// The newest gain was older than the limit: the LQR gain designed at arming.
    Fallback,
}

/// Age of a gain at a command: since the state it was solved from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainAge {
    pub ticks: u64,
    pub seconds: f64,
}

impl GainAge {
    pub const ZERO: Self = GainAge {
        ticks: 0,
        seconds: 0.0,
    };
}

/// Health of one command (the fast task).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandHealth {
    /// The mode of the gain applied; `Safe` for the safe command.
    pub mode: Mode,
    /// The gain applied; `None` for the safe command.
    pub source: Option<GainSource>,
    /// Age of the newest solved gain the command holds (also when it was too old and the
    /// fallback was applied); `None` when no gain was ever received.
    pub gain_age: Option<GainAge>,
    /// Why the command is the safe command, or why the gain is held (the last solve's error,
    /// single-task step only).
    pub error: Option<StepError>,
    /// Which compensation of gain freshness the command used (issue 25: how the gain was
    /// solved ahead, whether X was extrapolated); `None` for the safe command and the fallback.
    pub compensation: Option<CommandCompensation>,
}

/// Health of one single-task step (gain solve and command in the same tick).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Health {
    pub mode: Mode,
    /// The gain solve's error (the command then holds the last good gain or falls back), or
    /// why the command is the safe command.
    pub error: Option<StepError>,
    /// Riccati path and figures of this step (`None` when no CARE was solved: LQR after its
    /// first step, or a failed step).
    pub care: Option<CareReport>,
    /// Relative residual of the E Lyapunov equation (`None` unless a finite-time gain was
    /// computed).
    pub lyapunov_residual: Option<f64>,
    /// Controllability and observability margins of this step's solve (`None` unless a
    /// finite-time gain was computed: see [`Margins`]).
    pub margins: Option<Margins>,
    /// Tf - t (negative after Tf).
    pub time_to_go: f64,
    /// The gain the command used (`None`: the safe command).
    pub source: Option<GainSource>,
    /// Age of the gain held (see [`CommandHealth::gain_age`]).
    pub gain_age: Option<GainAge>,
    /// Which compensation of gain freshness the command used (see
    /// [`CommandHealth::compensation`]).
    pub compensation: Option<CommandCompensation>,
}

impl Health {
    pub fn ok(&self) -> bool {
        self.error.is_none()
    }
    pub fn care_path(&self) -> Option<CarePath> {
        self.care.map(|c| c.path)
    }
}

/// The paper's Conditions 1 and 2 (section 4.1: (A, B) controllable, (A, Q^1/2) observable at
/// the state of the solve), as margins a finite-time gain solve gets for about one Cholesky
/// factorisation: each is a reciprocal condition number in [0, 1], 0 when the condition is lost
/// to working precision.
///
/// **Controllability** is a reciprocal condition number of E. In the finite-time mode E solves
/// Acl E + E Acl' = S (S = B R^-1 B' = G G', Acl = A - S K- anti-Hurwitz), i.e.
/// (-Acl) E + E (-Acl)' + G G' = 0 with -Acl Hurwitz: E is the controllability Gramian of
/// (-Acl, G), E = int_0^inf exp(-Acl s) G G' exp(-Acl' s) ds. It is positive definite if and only
/// if (-Acl, G) is controllable, which holds if and only if (A, B) is (a state feedback
/// -Acl = -A + G (G' K-) and the sign of A keep the controllable subspace; G = B R^-1/2 has
/// the range of B). E = (K+ - K-)^-1 where both solutions exist. The step has E in the Schur
/// basis of Acl, E~ = U' E U, with the eigenvalues of E; the margin is
/// `1 / (trace(E~) trace(E~^-1))`, exact from a Cholesky factorisation E~ = L L'
/// (trace(E~^-1) = ||L^-1||_F^2, n^3 / 6 multiply-adds more) and, unlike a norm of E~, the same
/// for every orthogonal basis (a 1-norm estimate of E~ jumps with the Schur basis from step to
/// step). With lambda_max <= trace(E) <= n lambda_max and 1 / lambda_min <= trace(E^-1) <=
/// n / lambda_min, it lies between `rcond_2(E) / n^2` and `rcond_2(E) = lambda_min /
/// lambda_max`. An E~ that does not factor (not positive definite to working precision) has
/// margin 0.
///
/// **Observability** is `sigma_min(Q^1/2) / sigma_max(Q^1/2) = sqrt(min q / max q)` of the
/// diagonal weight. With Q > 0 the pair (A, Q^1/2) is observable for every A (its first
/// Kalman block Q^1/2 already has rank n), and the PBH matrix `[A - lambda I; Q^1/2]` has
/// `sigma_min >= sigma_min(Q^1/2)` for every A and lambda ([X; C]' [X; C] >= C' C): this
/// margin is a lower bound of the PBH margin normalised by `||Q^1/2||_2`, for every state. A
/// zero weight gives 0 here though the pair may still be observable through A (the
/// simulation's PBH test decides then). A state-dependent figure would need K+, which the
/// finite-time step does not compute (and K- < 0 only covers A's anti-stable modes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margins {
    /// `1 / (trace(E) trace(E^-1))` of E (the Gramian of (-Acl, G)), in [0, 1].
    pub controllability: f64,
    /// Reciprocal condition of Q^1/2, in [0, 1].
    pub observability: f64,
}

impl Margins {
    /// The margins of a finite-time solve from its E~ = U' E U (`e_schur`, factored into
    /// `chol`) and the diagonal `q` of the state weight. Not inlined, so that instruction
    /// counts (`scripts/step_instructions.sh`) show its cost apart.
    #[inline(never)]
    pub fn of_finite_time<const NX: usize>(
        chol: &mut CholeskyWorkspace<Const<NX>>,
        e_schur: &SMatrix<f64, NX, NX>,
        q: &SVector<f64, NX>,
    ) -> Margins {
        Margins {
            controllability: gramian_reciprocal_condition(chol, e_schur),
            observability: weight_reciprocal_condition(q),
        }
    }
}

/// `1 / (trace(e) trace(e^-1))` of the symmetric `e` by its Cholesky factorisation (0 when it
/// does not factor or the product is not finite): in [rcond_2 / n^2, rcond_2] and invariant under
/// orthogonal similarity.
pub fn gramian_reciprocal_condition<const NX: usize>(
    chol: &mut CholeskyWorkspace<Const<NX>>,
    e: &SMatrix<f64, NX, NX>,
) -> f64 {
    if chol.factor(e).is_err() {
        return 0.0;
    }
    let trace: f64 = (0..NX).map(|i| e[(i, i)]).sum();
    let product = match chol.inverse_trace() {
        Ok(inverse_trace) => trace * inverse_trace,
        Err(_) => return 0.0,
    };
    // trace(E) trace(E^-1) >= lambda_max / lambda_min >= 1.
    if product.is_finite() && product > 0.0 {
        (1.0 / product).min(1.0)
    } else {
        0.0
    }
}

/// `sqrt(min q / max q)`: the reciprocal 2-norm condition of `diag(q)^1/2` (0 for a zero or
/// non-finite weight, or an all-zero one).
pub fn weight_reciprocal_condition<const NX: usize>(q: &SVector<f64, NX>) -> f64 {
    let (min, max) = q.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
        (lo.min(*v), hi.max(*v))
    });
    if max > 0.0 && max.is_finite() && min >= 0.0 {
        crate::linalg::sqrt(min / max)
    } else {
        0.0
    }
}

/// The safe command: zero generalized force (the plant coasts; no actuator is driven by a bad
/// state or when no gain exists).
pub const SAFE_COMMAND: f64 = 0.0;
