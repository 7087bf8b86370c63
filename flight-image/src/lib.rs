//! The C interface a flight framework (cFS, F Prime, a vendor RTOS) links against: the 20-DoF
//! controller in a caller-owned slot, configured by a checked struct, one step per call with a
//! health record out of every step. `include/sms20.h` is generated from this file by cbindgen
//! (`flight-image/cbindgen.toml`; `tests/header.rs` fails when the committed header drifts).
//!
//! Built for the host (`rlib`, `staticlib`: the C program of `c/` links it), for the Cortex-M7
//! (`thumbv7em-none-eabihf`, double-precision FPU) and the Cortex-A53 (`aarch64-unknown-none`);
//! `src/bin/flight-replay/` is the bare-metal image that runs on QEMU (`README.md`).
//!
//! Pointers from C are checked (null, alignment of the slot) before they become references;
//! every entry point returns an error code, none panics.
#![cfg_attr(target_os = "none", no_std)]

use controller::control::command::CommandOptions;
use controller::linalg::{CarePath, CareReport};
use controller::models::SMS20;
use controller::paper::regulation_config;
pub use controller::regulator::Sms20Controller;
use controller::regulator::{Config, GainAge, GainSource, Health, Law, Margins, Mode, StepError};
use controller::State;
use core::mem::{align_of, size_of, MaybeUninit};
use nalgebra::SVector;

/// The processor-in-the-loop link (not part of the C interface).
/// cbindgen:ignore
pub mod link;
/// cbindgen:ignore
#[cfg(feature = "host-tools")]
pub mod pil;
/// cbindgen:ignore
pub mod record;
pub mod replay;
pub mod two_task;
pub use two_task::*;

/// Joints (generalized forces) of the controller.
pub const SMS20_DOF: usize = 20;
/// States x = [q; qd].
pub const SMS20_STATES: usize = 40;

/// Bytes the caller must reserve for one controller (`sms20_init`'s slot). The value is the
/// `size_of` of the Rust type on a 64-bit target (x86-64, AArch64) ...
#[cfg(target_pointer_width = "64")]
pub const SMS20_CONTROLLER_SIZE: usize = 494552;
/// ... and on a 32-bit one (Cortex-M7); checked against `size_of` at compile time.
#[cfg(target_pointer_width = "32")]
pub const SMS20_CONTROLLER_SIZE: usize = 493120;
/// Alignment in bytes the slot must have.
pub const SMS20_CONTROLLER_ALIGN: usize = 8;

// The header's numbers are the Rust layout: a change of the controller fails the build here
// (update the constants and regenerate the header); the compiler names the new size.
const _: [(); SMS20_CONTROLLER_SIZE] = [(); size_of::<Sms20Controller>()];
const _: () = assert!(SMS20_CONTROLLER_ALIGN == align_of::<Sms20Controller>());

/// `Sms20Config::law`: finite-time SDRE up to Tf, then infinite-horizon SDRE (the paper's).
pub const SMS20_LAW_FINITE_TIME_SDRE: u32 = 0;
/// `Sms20Config::law`: infinite-horizon SDRE throughout.
pub const SMS20_LAW_INFINITE_SDRE: u32 = 1;
/// `Sms20Config::law`: LQR with A, B frozen at the first state (section 5.3).
pub const SMS20_LAW_LQR: u32 = 2;

/// Success.
pub const SMS20_OK: i32 = 0;
/// A pointer argument was null.
pub const SMS20_ERR_NULL: i32 = 1;
/// The controller slot is not aligned to `SMS20_CONTROLLER_ALIGN`.
pub const SMS20_ERR_ALIGN: i32 = 2;
/// `Sms20Config::q[index]` is negative or not finite.
pub const SMS20_ERR_CONFIG_Q: i32 = 3;
/// `Sms20Config::r[index]` is not positive or not finite.
pub const SMS20_ERR_CONFIG_R: i32 = 4;
/// `Sms20Config::f[index]` is negative or not finite.
pub const SMS20_ERR_CONFIG_F: i32 = 5;
/// `Sms20Config::tf` is not positive or not finite.
pub const SMS20_ERR_CONFIG_TF: i32 = 6;
/// `Sms20Config::q_ref[index]` is not finite.
pub const SMS20_ERR_CONFIG_Q_REF: i32 = 7;
/// `Sms20Config::law` is none of the `SMS20_LAW_*` values.
pub const SMS20_ERR_CONFIG_LAW: i32 = 8;
/// The built-in robot model failed its validation (a build defect, not the caller's).
pub const SMS20_ERR_MODEL: i32 = 9;
/// The solver workspace could not be set up (a build defect, not the caller's).
pub const SMS20_ERR_SOLVER_SETUP: i32 = 10;
/// A step produced the safe command (zero force): `Sms20Health::error` says why.
pub const SMS20_ERR_STEP: i32 = 11;
/// `Sms20ConfigError::code`: `Sms20Config::max_gain_age_s` is not finite and positive
/// (`value` says it).
pub const SMS20_ERR_CONFIG_MAX_GAIN_AGE: i32 = 12;
/// `sms20_gain_solve`: another call of it is running on the same controller (one gain task
/// per controller); nothing was solved.
pub const SMS20_ERR_BUSY: i32 = 13;
/// `sms20_two_task_set_compensation`: a field of `Sms20Compensation` is out of range
/// (`Sms20ConfigError::index` is its number, 0 to 6, `value` its value).
pub const SMS20_ERR_CONFIG_COMPENSATION: i32 = 14;

/// `Sms20Health::gain_state`: no gain was applied (the safe command).
pub const SMS20_GAIN_NONE: u32 = 0;
/// `Sms20Health::gain_state`: the newest solved gain, and the newest gain solve succeeded.
pub const SMS20_GAIN_FRESH: u32 = 1;
/// `Sms20Health::gain_state`: the newest solved gain, held: gain solves failed since
/// (`gain_failed_solves`), or it is older than `max_gain_age_s` and no fallback was designed.
pub const SMS20_GAIN_HELD: u32 = 2;
/// `Sms20Health::gain_state`: the newest gain was older than `max_gain_age_s`: the LQR gain
/// designed at arming.
pub const SMS20_GAIN_FALLBACK: u32 = 3;

/// `Sms20Health::mode`: finite-time SDRE (t < Tf).
pub const SMS20_MODE_FINITE_TIME: u32 = 0;
/// `Sms20Health::mode`: t >= Tf, infinite-horizon SDRE keeps station.
pub const SMS20_MODE_STATION_KEEPING: u32 = 1;
/// `Sms20Health::mode`: the infinite-horizon SDRE law.
pub const SMS20_MODE_INFINITE_HORIZON: u32 = 2;
/// `Sms20Health::mode`: the LQR law.
pub const SMS20_MODE_LQR: u32 = 3;
/// `Sms20Health::mode`: the step failed; the safe command (zero force) was output.
pub const SMS20_MODE_SAFE: u32 = 4;

/// `Sms20Health::error`: none.
pub const SMS20_STEP_OK: u32 = 0;
/// `Sms20Health::error`: state entry `error_index` is NaN or infinite.
pub const SMS20_STEP_NON_FINITE_STATE: u32 = 1;
/// `Sms20Health::error`: the time was not finite.
pub const SMS20_STEP_NON_FINITE_TIME: u32 = 2;
/// `Sms20Health::error`: the dynamics failed (mass matrix, overflow).
pub const SMS20_STEP_DYNAMICS: u32 = 3;
/// `Sms20Health::error`: a Riccati / Lyapunov / exponential solve failed.
pub const SMS20_STEP_SOLVER: u32 = 4;
/// `Sms20Health::error`: the computed command was not finite.
pub const SMS20_STEP_NON_FINITE_COMMAND: u32 = 5;
/// `Sms20Health::error`: no gain was ever solved and no fallback was designed at arming.
pub const SMS20_STEP_NO_GAIN: u32 = 6;

/// `Sms20Health::margins`: no margins this step (not a finite-time gain solve: LQR, infinite
/// horizon, station keeping, a failed step, or a command without a solve).
pub const SMS20_MARGINS_NONE: u32 = 0;
/// `Sms20Health::margins`: the finite-time solve's controllability and observability margins.
pub const SMS20_MARGINS_FINITE_TIME: u32 = 1;

/// `Sms20Health::care_path`: no Riccati equation was solved this step (LQR after its first
/// step, or a failed step).
pub const SMS20_CARE_NONE: u32 = 0;
/// `Sms20Health::care_path`: warm start from the previous step's solutions.
pub const SMS20_CARE_WARM: u32 = 1;
/// `Sms20Health::care_path`: cold solve (sign function).
pub const SMS20_CARE_COLD: u32 = 2;

/// The regulator's configuration (the paper's section 3). `sms20_config_paper` fills it with
/// the paper's Table 3 problem; `sms20_init` checks every field.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sms20Config {
    /// Diagonal of the state weight Q, >= 0.
    pub q: [f64; SMS20_STATES],
    /// Diagonal of the input weight R, > 0.
    pub r: [f64; SMS20_DOF],
    /// Diagonal of the terminal weight F, >= 0.
    pub f: [f64; SMS20_STATES],
    /// Final time Tf of the finite-time problem, s, > 0.
    pub tf: f64,
    /// A solved gain older than this (s since its state) gives way to the LQR gain designed at
    /// arming, > 0 (`sms20_config_paper`: 0.1 s, the controller's default).
    pub max_gain_age_s: f64,
    /// Target joint positions (m for the base position, rad otherwise), reached at rest.
    pub q_ref: [f64; SMS20_DOF],
    /// One of the `SMS20_LAW_*` values.
    pub law: u32,
}

/// Which configuration field `sms20_init` rejected.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sms20ConfigError {
    /// `SMS20_OK` or one of the `SMS20_ERR_*` codes; the code names the field.
    pub code: i32,
    /// Entry of the array field, -1 for a scalar field or no error.
    pub index: i32,
    /// The rejected value (0 when not a number: the law, a pointer).
    pub value: f64,
}

/// Health of one step (`sms20_step`) or one command (`sms20_command`: no Riccati figures).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sms20Health {
    /// One of the `SMS20_MODE_*` values.
    pub mode: u32,
    /// One of the `SMS20_STEP_*` values.
    pub error: u32,
    /// The state entry for `SMS20_STEP_NON_FINITE_STATE`, else -1.
    pub error_index: i32,
    /// One of the `SMS20_CARE_*` values.
    pub care_path: u32,
    /// 1 when the warm Riccati path was abandoned for the cold one this step.
    pub care_fallback: u32,
    /// Newton-Kleinman / chord steps of the stabilising and the anti-stabilising solution.
    pub care_iterations_plus: u32,
    pub care_iterations_minus: u32,
    /// One of the `SMS20_MARGINS_*` values: whether the two margins below are this step's.
    pub margins: u32,
    /// Relative residuals of the stabilising and the anti-stabilising Riccati solutions (0 when
    /// not computed this step).
    pub care_residual_plus: f64,
    pub care_residual_minus: f64,
    /// Relative residual of the E Lyapunov equation (finite-time mode, else 0).
    pub lyapunov_residual: f64,
    /// The paper's Condition 1 (section 4.1), as a margin in [0, 1]: 1 / (trace(E) trace(E^-1))
    /// of E, the controllability Gramian of (-(A - S K-), B R^-1/2), between rcond_2(E) / 1600
    /// and rcond_2(E), 0 when (A, B) is uncontrollable to working precision
    /// (`SMS20_MARGINS_FINITE_TIME`, else 0).
    pub controllability_margin: f64,
    /// The paper's Condition 2: sqrt(min q / max q), the reciprocal condition of Q^1/2, a lower
    /// bound of the PBH observability margin of (A, Q^1/2) for every state
    /// (`SMS20_MARGINS_FINITE_TIME`, else 0).
    pub observability_margin: f64,
    /// Tf - t, s (negative after Tf).
    pub time_to_go: f64,
    /// Age of the newest solved gain the command holds, in control ticks and in s since the
    /// state it was solved from (also when the fallback was applied); `UINT64_MAX` and
    /// +infinity when no gain was received yet.
    pub gain_age_ticks: u64,
    pub gain_age_s: f64,
    /// One of the `SMS20_GAIN_*` values: the gain the command applied.
    pub gain_state: u32,
    /// Gain solves failed since the held gain was solved (saturates at `UINT32_MAX`).
    pub gain_failed_solves: u32,
    /// Zero.
    pub reserved: u64,
}

/// Fill `config` with the paper's regulation problem (Table 3 weights, F = 20 Q, Tf = 10 s, the
/// target of section 5.2) for `law`. Returns `SMS20_OK`, `SMS20_ERR_NULL` or
/// `SMS20_ERR_CONFIG_LAW`.
///
/// # Safety
/// `config` is null or points to writable memory for one `Sms20Config`.
#[no_mangle]
pub unsafe extern "C" fn sms20_config_paper(config: *mut Sms20Config, law: u32) -> i32 {
    let Some(law) = law_of(law) else {
        return SMS20_ERR_CONFIG_LAW;
    };
    if config.is_null() {
        return SMS20_ERR_NULL;
    }
    let c = regulation_config(law);
    let out = Sms20Config {
        q: c.q.into(),
        r: c.r.into(),
        f: c.f.into(),
        tf: c.tf,
        max_gain_age_s: CommandOptions::default().max_gain_age_s,
        q_ref: core::array::from_fn(|i| c.x_ref[i]),
        law: law_code(law),
    };
    // SAFETY: non-null, and the caller provides room for one Sms20Config.
    unsafe { config.write(out) };
    SMS20_OK
}

/// Check `config` and build the controller into `slot` (`SMS20_CONTROLLER_SIZE` bytes aligned
/// to `SMS20_CONTROLLER_ALIGN`). Returns `SMS20_OK` or an `SMS20_ERR_*` code; `error` (may be
/// null) receives the code, the rejected entry and its value.
///
/// # Safety
/// `slot` is null or points to `SMS20_CONTROLLER_SIZE` writable bytes; `config` is null or
/// points to an `Sms20Config`; `error` is null or points to a writable `Sms20ConfigError`.
#[no_mangle]
pub unsafe extern "C" fn sms20_init(
    slot: *mut Sms20Controller,
    config: *const Sms20Config,
    error: *mut Sms20ConfigError,
) -> i32 {
    // SAFETY: the caller's contract on `config`, `slot`, `error`.
    unsafe {
        report_init(
            init_checked(slot as *mut MaybeUninit<Sms20Controller>, config),
            error,
        )
    }
}

/// The outcome of an init entry point to the caller: the code, and the error (or `SMS20_OK`)
/// into `error` when it is not null.
///
/// # Safety
/// `error` is null or points to a writable `Sms20ConfigError`.
pub(crate) unsafe fn report_init(
    outcome: Result<(), Sms20ConfigError>,
    error: *mut Sms20ConfigError,
) -> i32 {
    let e = outcome.err().unwrap_or(config_error(SMS20_OK, -1, 0.0));
    if !error.is_null() {
        // SAFETY: non-null, and the caller provides room for one Sms20ConfigError.
        unsafe { error.write(e) };
    }
    e.code
}

/// The pointer checks of an init entry point: both non-null, the slot aligned to `align`.
pub(crate) fn check_init_pointers<T>(
    slot: *mut T,
    align: usize,
    config: *const Sms20Config,
) -> Result<(), Sms20ConfigError> {
    if slot.is_null() || config.is_null() {
        return Err(config_error(SMS20_ERR_NULL, -1, 0.0));
    }
    if (slot as usize) % align != 0 {
        return Err(config_error(SMS20_ERR_ALIGN, -1, 0.0));
    }
    Ok(())
}

/// One control step at time `t` (s from the start of the manoeuvre) and state `x` =
/// [q; qd] (`SMS20_STATES` doubles): the generalized forces go to `u` (`SMS20_DOF` doubles), the
/// health to `health` (may be null). Returns `SMS20_OK` when the command came from the
/// regulator, `SMS20_ERR_STEP` when it is the safe command (zero force, `health` says why), or
/// `SMS20_ERR_NULL`.
///
/// # Safety
/// `ctrl` is null or a slot `sms20_init` succeeded on; `x`, `u` are null or point to arrays of
/// the sizes above (`x` is read in place during the call and must not change until it
/// returns); `health` is null or points to a writable `Sms20Health`.
#[no_mangle]
pub unsafe extern "C" fn sms20_step(
    ctrl: *mut Sms20Controller,
    t: f64,
    x: *const f64,
    u: *mut f64,
    health: *mut Sms20Health,
) -> i32 {
    if ctrl.is_null() || x.is_null() || u.is_null() {
        return SMS20_ERR_NULL;
    }
    // SAFETY: non-null; the caller's contract says they point to what their types say.
    let (ctrl, x, u) = unsafe {
        (
            &mut *ctrl,
            state_in_place(x),
            &mut *(u as *mut [f64; SMS20_DOF]),
        )
    };
    let h = ctrl.step(t, x);
    u.copy_from_slice(ctrl.u.as_slice());
    if !health.is_null() {
        // SAFETY: non-null, and the caller provides room for one Sms20Health.
        unsafe { health.write(health_record(&h)) };
    }
    if h.ok() {
        SMS20_OK
    } else {
        SMS20_ERR_STEP
    }
}

/// The caller's state array x = [q; qd] read in place as the controller's [`State`]: a copy
/// (320 B) would sit in the entry point's frame under the whole step. A `State<N>` has the
/// layout of `[f64; 2 N]`, q first: it is `repr(C)` of two `SVector<f64, N>`, each the layout of
/// `[f64; N]` (nalgebra's `Matrix` is `repr(C)` around its storage, `ArrayStorage`
/// `repr(transparent)` around `[[f64; N]; 1]`), so no padding between them; checked below.
///
/// # Safety
/// `x` is non-null and points to `SMS20_STATES` doubles that stay unchanged while the
/// reference lives.
pub(crate) unsafe fn state_in_place<'a>(x: *const f64) -> &'a State<SMS20_DOF> {
    const {
        assert!(size_of::<SVector<f64, SMS20_DOF>>() == size_of::<[f64; SMS20_DOF]>());
        assert!(size_of::<State<SMS20_DOF>>() == size_of::<[f64; SMS20_STATES]>());
        assert!(align_of::<State<SMS20_DOF>>() == align_of::<f64>());
        assert!(core::mem::offset_of!(State<SMS20_DOF>, qd) == size_of::<[f64; SMS20_DOF]>());
    }
    // SAFETY: the caller's contract, and the same size, alignment and field offsets (above)
    // of a type that holds only the array's doubles.
    unsafe { &*(x as *const State<SMS20_DOF>) }
}

/// A copy of the caller's state array x = [q; qd], for the entry points whose contract lets the
/// caller change the array while the call runs (the two tasks' snapshots).
///
/// # Safety
/// `x` is non-null and points to `SMS20_STATES` doubles.
pub(crate) unsafe fn state_copied(x: *const f64) -> State<SMS20_DOF> {
    // SAFETY: the caller's contract; the layout is checked in `state_in_place`.
    unsafe { *state_in_place(x) }
}

/// Forget the warm start and the frozen LQR design (a new manoeuvre from the same slot).
///
/// # Safety
/// `ctrl` is null or a slot `sms20_init` succeeded on.
#[no_mangle]
pub unsafe extern "C" fn sms20_reset(ctrl: *mut Sms20Controller) -> i32 {
    if ctrl.is_null() {
        return SMS20_ERR_NULL;
    }
    // SAFETY: non-null, and an initialised controller by the caller's contract.
    unsafe { (*ctrl).reset() };
    SMS20_OK
}

/// The checks of `sms20_init` that need the pointers, then the controller's own.
unsafe fn init_checked(
    slot: *mut MaybeUninit<Sms20Controller>,
    config: *const Sms20Config,
) -> Result<(), Sms20ConfigError> {
    check_init_pointers(slot, SMS20_CONTROLLER_ALIGN, config)?;
    // SAFETY: non-null, aligned; the caller's contract says they point to what they say.
    let (slot, config) = unsafe { (&mut *slot, &*config) };
    let (config, options) = controller_config(config)?;
    // The all-zero unconfigured controller is a constant: the slot takes it by a copy of
    // constant memory (a memset), then it is checked and configured where it lies. No
    // controller-sized temporaries on the stack.
    let ctrl = slot.write(Sms20Controller::UNCONFIGURED);
    ctrl.configure(&SMS20, &config, options).map_err(reject)
}

/// The controller's configuration and command options from the C one (the law checked here,
/// the rest by the controller); the Coriolis factorisation and the solver options are the
/// paper's (`regulation_config`).
pub(crate) fn controller_config(
    c: &Sms20Config,
) -> Result<(Config<SMS20_DOF, SMS20_STATES>, CommandOptions), Sms20ConfigError> {
    let Some(law) = law_of(c.law) else {
        return Err(config_error(SMS20_ERR_CONFIG_LAW, -1, 0.0));
    };
    let mut config = regulation_config(law);
    config.q = SVector::from(c.q);
    config.r = SVector::from(c.r);
    config.f = SVector::from(c.f);
    config.tf = c.tf;
    config.x_ref = State::new(SVector::from(c.q_ref), SVector::zeros()).to_vector();
    let options = CommandOptions {
        max_gain_age_s: c.max_gain_age_s,
    };
    Ok((config, options))
}

/// The C error of a rejected configuration.
pub(crate) fn reject(e: controller::regulator::ConfigError) -> Sms20ConfigError {
    use controller::regulator::ConfigError as E;
    match e {
        E::Weight {
            field,
            index,
            value,
        } => {
            let code = match field {
                "Q" => SMS20_ERR_CONFIG_Q,
                "R" => SMS20_ERR_CONFIG_R,
                _ => SMS20_ERR_CONFIG_F,
            };
            config_error(code, index as i32, value)
        }
        E::FinalTime { value } => config_error(SMS20_ERR_CONFIG_TF, -1, value),
        E::Target { index, value } => config_error(SMS20_ERR_CONFIG_Q_REF, index as i32, value),
        E::Model(_) => config_error(SMS20_ERR_MODEL, -1, 0.0),
        E::Solver(_) => config_error(SMS20_ERR_SOLVER_SETUP, -1, 0.0),
        E::Command(controller::control::command::CommandOptionsError::MaxGainAge { value }) => {
            config_error(SMS20_ERR_CONFIG_MAX_GAIN_AGE, -1, value)
        }
    }
}

pub(crate) fn config_error(code: i32, index: i32, value: f64) -> Sms20ConfigError {
    Sms20ConfigError { code, index, value }
}

fn law_of(code: u32) -> Option<Law> {
    match code {
        SMS20_LAW_FINITE_TIME_SDRE => Some(Law::FiniteTimeSdre),
        SMS20_LAW_INFINITE_SDRE => Some(Law::InfiniteSdre),
        SMS20_LAW_LQR => Some(Law::Lqr),
        _ => None,
    }
}

fn law_code(law: Law) -> u32 {
    match law {
        Law::FiniteTimeSdre => SMS20_LAW_FINITE_TIME_SDRE,
        Law::InfiniteSdre => SMS20_LAW_INFINITE_SDRE,
        Law::Lqr => SMS20_LAW_LQR,
    }
}

/// The C health record of one step.
pub fn health_record(h: &Health) -> Sms20Health {
    let mut r = command_record(h.mode, h.error, h.source, h.gain_age, h.time_to_go);
    r.lyapunov_residual = h.lyapunov_residual.map_or(0.0, finite_or_zero);
    (r.margins, r.controllability_margin, r.observability_margin) = margin_fields(h.margins);
    let c = care_fields(&h.care);
    (r.care_path, r.care_fallback) = (c.path, c.fallback);
    (r.care_iterations_plus, r.care_iterations_minus) = (c.iterations_plus, c.iterations_minus);
    (r.care_residual_plus, r.care_residual_minus) = (c.residual_plus, c.residual_minus);
    r
}

/// `(SMS20_MARGINS_*, controllability, observability)` of a solve's margins.
pub(crate) fn margin_fields(m: Option<Margins>) -> (u32, f64, f64) {
    match m {
        Some(m) => (
            SMS20_MARGINS_FINITE_TIME,
            finite_or_zero(m.controllability),
            finite_or_zero(m.observability),
        ),
        None => (SMS20_MARGINS_NONE, 0.0, 0.0),
    }
}

/// The C health record of a command (no Riccati figures: `SMS20_CARE_NONE`, zeros).
pub(crate) fn command_record(
    mode: Mode,
    error: Option<StepError>,
    source: Option<GainSource>,
    gain_age: Option<GainAge>,
    time_to_go: f64,
) -> Sms20Health {
    let (error, error_index) = error_code(error);
    let (gain_state, failed) = match source {
        None => (SMS20_GAIN_NONE, 0),
        Some(GainSource::Fresh) => (SMS20_GAIN_FRESH, 0),
        Some(GainSource::Held { failed_solves }) => (SMS20_GAIN_HELD, failed_solves),
        Some(GainSource::Fallback) => (SMS20_GAIN_FALLBACK, 0),
    };
    Sms20Health {
        mode: mode_code(mode),
        error,
        error_index,
        care_path: SMS20_CARE_NONE,
        care_fallback: 0,
        care_iterations_plus: 0,
        care_iterations_minus: 0,
        margins: SMS20_MARGINS_NONE,
        care_residual_plus: 0.0,
        care_residual_minus: 0.0,
        lyapunov_residual: 0.0,
        controllability_margin: 0.0,
        observability_margin: 0.0,
        time_to_go,
        gain_age_ticks: gain_age.map_or(u64::MAX, |a| a.ticks),
        gain_age_s: gain_age.map_or(f64::INFINITY, |a| a.seconds),
        gain_state,
        gain_failed_solves: u32::try_from(failed).unwrap_or(u32::MAX),
        reserved: 0,
    }
}

pub(crate) fn mode_code(mode: Mode) -> u32 {
    match mode {
        Mode::FiniteTime => SMS20_MODE_FINITE_TIME,
        Mode::StationKeeping => SMS20_MODE_STATION_KEEPING,
        Mode::InfiniteHorizon => SMS20_MODE_INFINITE_HORIZON,
        Mode::Lqr => SMS20_MODE_LQR,
        Mode::Safe => SMS20_MODE_SAFE,
    }
}

/// `SMS20_STEP_*` and the state entry of an error.
pub(crate) fn error_code(error: Option<StepError>) -> (u32, i32) {
    match error {
        None => (SMS20_STEP_OK, -1),
        Some(StepError::NonFiniteState { index }) => (SMS20_STEP_NON_FINITE_STATE, index as i32),
        Some(StepError::NonFiniteTime) => (SMS20_STEP_NON_FINITE_TIME, -1),
        Some(StepError::Dynamics(_)) => (SMS20_STEP_DYNAMICS, -1),
        Some(StepError::Solver(_)) => (SMS20_STEP_SOLVER, -1),
        Some(StepError::NonFiniteCommand) => (SMS20_STEP_NON_FINITE_COMMAND, -1),
        Some(StepError::NoGain) => (SMS20_STEP_NO_GAIN, -1),
    }
}

/// The Riccati figures of a health record.
pub(crate) struct CareFields {
    pub path: u32,
    pub fallback: u32,
    pub iterations_plus: u32,
    pub iterations_minus: u32,
    pub residual_plus: f64,
    pub residual_minus: f64,
}

pub(crate) fn care_fields(care: &Option<CareReport>) -> CareFields {
    let Some(c) = care else {
        return CareFields {
            path: SMS20_CARE_NONE,
            fallback: 0,
            iterations_plus: 0,
            iterations_minus: 0,
            residual_plus: 0.0,
            residual_minus: 0.0,
        };
    };
    CareFields {
        path: match c.path {
            CarePath::Warm => SMS20_CARE_WARM,
            CarePath::Cold => SMS20_CARE_COLD,
        },
        fallback: u32::from(c.fallback.is_some()),
        iterations_plus: c.stabilizing.map_or(0, |s| s.iterations as u32),
        iterations_minus: c.antistabilizing.map_or(0, |s| s.iterations as u32),
        residual_plus: c.stabilizing.map_or(0.0, |s| finite_or_zero(s.residual)),
        residual_minus: c
            .antistabilizing
            .map_or(0.0, |s| finite_or_zero(s.residual)),
    }
}

/// A residual the step did not compute (or a non-finite one) is 0 in the C record, with 0
/// iterations: C callers compare residuals against limits, and NaN compares false.
pub(crate) fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

#[cfg(all(target_os = "none", not(test)))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}
