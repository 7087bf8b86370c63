//! The two-task law of the C interface (issue 13 item 1, issue 14 item 6): a gain task at low
//! priority (`sms20_gain_solve`: SDC, CARE, finite time, X, published by the lock-free
//! hand-over) and a command task at high priority (`sms20_command`: u = X (x_ref - x) from the
//! newest gain, with the held and LQR fallback modes), on one `Sms20TwoTask` slot.
//!
//! The slot holds three parts, and each entry point touches only its own: the gain task the
//! solver (`gain`), the command task the command law (`command`), both the hand-over
//! (`handover`, shared through `&`: atomics only, the seqlock of
//! `controller::control::handover`). The entry points reach their part by raw field projection
//! (`addr_of_mut!`), never through a reference to the whole slot, so a command that preempts a
//! gain solve on one core, or runs beside it on another, aliases nothing. Arming
//! (`sms20_two_task_init`, `sms20_two_task_arm`) touches every part: call it before the tasks
//! start.

use crate::{
    care_fields, check_init_pointers, command_record, config_error, controller_config, error_code,
    finite_or_zero, margin_fields, mode_code, reject, report_init, state_copied, Sms20Config,
    Sms20ConfigError, Sms20Health, SMS20_CONTROLLER_ALIGN, SMS20_DOF, SMS20_ERR_BUSY,
    SMS20_ERR_CONFIG_COMPENSATION, SMS20_ERR_NULL, SMS20_ERR_STEP, SMS20_MARGINS_NONE,
    SMS20_MODE_SAFE, SMS20_OK, SMS20_STATES,
};
use controller::control::arming;
use controller::control::command::CommandLaw;
use controller::control::compensation::{
    Compensated, Compensation, CompensationError, GainInterpolation, LatencyOptions, SolveTime,
    StatePrediction,
};
use controller::control::gain::Stamp;
use controller::control::gain_solver::{GainSolver, SolveReport};
use controller::control::handover::GainHandover;
use controller::control::regulator::ConfigError;
use controller::models::SMS20;
use controller::regulator::StepError;
use core::mem::{align_of, size_of, MaybeUninit};
use core::ptr::{addr_of, addr_of_mut};
use nalgebra::SVector;

/// The two-task controller: opaque to C (`SMS20_TWO_TASK_SIZE` bytes aligned to
/// `SMS20_TWO_TASK_ALIGN`).
pub struct Sms20TwoTask {
    /// The gain task's: the solver, its workspaces and the last good gain.
    gain: GainSolver<SMS20_DOF, SMS20_STATES, 80>,
    /// The command task's.
    command: CommandPart,
    /// Shared by the two tasks (atomics only).
    handover: GainHandover<SMS20_DOF, SMS20_STATES>,
}

/// The command task's part: the law and the final time of the health's time to go.
struct CommandPart {
    law: CommandLaw<SMS20_DOF, SMS20_STATES>,
    tf: f64,
}

/// Bytes the caller must reserve for one two-task controller (`sms20_two_task_init`'s slot),
/// on a 64-bit target ...
#[cfg(target_pointer_width = "64")]
pub const SMS20_TWO_TASK_SIZE: usize = 507992;
/// ... and on a 32-bit one; checked against `size_of` at compile time.
#[cfg(target_pointer_width = "32")]
pub const SMS20_TWO_TASK_SIZE: usize = 506560;
/// Alignment in bytes the two-task slot must have.
pub const SMS20_TWO_TASK_ALIGN: usize = 8;

const _: [(); SMS20_TWO_TASK_SIZE] = [(); size_of::<Sms20TwoTask>()];
const _: () = assert!(SMS20_TWO_TASK_ALIGN == align_of::<Sms20TwoTask>());
const _: () = assert!(SMS20_TWO_TASK_ALIGN == SMS20_CONTROLLER_ALIGN);

/// Health of one gain solve (`sms20_gain_solve`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sms20GainHealth {
    /// The `SMS20_MODE_*` of the gain solved; `SMS20_MODE_SAFE` when the solve failed.
    pub mode: u32,
    /// One of the `SMS20_STEP_*` values (`SMS20_STEP_OK`: a gain was published).
    pub error: u32,
    /// The state entry for `SMS20_STEP_NON_FINITE_STATE`, else -1.
    pub error_index: i32,
    /// One of the `SMS20_CARE_*` values.
    pub care_path: u32,
    /// 1 when the warm Riccati path was abandoned for the cold one.
    pub care_fallback: u32,
    /// Newton-Kleinman / chord steps of the stabilising and the anti-stabilising solution.
    pub care_iterations_plus: u32,
    pub care_iterations_minus: u32,
    /// One of the `SMS20_MARGINS_*` values (as `Sms20Health::margins`).
    pub margins: u32,
    /// Relative residuals of the Riccati solutions (0 when not computed).
    pub care_residual_plus: f64,
    pub care_residual_minus: f64,
    /// Relative residual of the E Lyapunov equation (finite-time mode, else 0).
    pub lyapunov_residual: f64,
    /// The solve's controllability and observability margins (as in `Sms20Health`; 0 with
    /// `SMS20_MARGINS_NONE`).
    pub controllability_margin: f64,
    pub observability_margin: f64,
    /// Tf - t of the state solved, s.
    pub time_to_go: f64,
    /// Publication number of the gain published (1 for the first), 0 when nothing was.
    pub serial: u64,
    /// How far after the snapshot the gain was solved for, s: the expected latency it led by
    /// (0: the snapshot's own gain).
    pub lead_s: f64,
    /// The compensations it was solved with: bit 0 `solve_time_expected_use`, bit 1
    /// `state_sdc_model`, bit 2 `interpolation_extrapolate` (as `Sms20Compensation`).
    pub compensation: u32,
}

/// The gain-freshness compensations of the two-task law (issue 25;
/// `controller::control::compensation`), each 0 (off) or 1 (on); all off after
/// `sms20_two_task_init`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sms20Compensation {
    /// 1: K(t) evaluated at the snapshot's time plus the expected latency.
    pub solve_time_expected_use: u32,
    /// 1: the snapshot advanced by the expected latency through its SDC model.
    pub state_sdc_model: u32,
    /// 1: the command extrapolates X linearly from the two newest gains to its tick.
    pub interpolation_extrapolate: u32,
    /// Latency observations kept, 1 to 32 (the gains' first uses, reported by the command).
    pub latency_window: u32,
    /// The quantile of them taken as the expected latency, in (0, 1].
    pub latency_percentile: f64,
    /// The expected latency before the first observation, s (>= 0, <= `latency_max_s`).
    pub latency_initial_s: f64,
    /// The largest latency a gain is led by, s (> 0, at most 1).
    pub latency_max_s: f64,
}

/// Check `config` and build the two-task controller into `slot` (`SMS20_TWO_TASK_SIZE` bytes
/// aligned to `SMS20_TWO_TASK_ALIGN`), as `sms20_init` does. Returns `SMS20_OK` or an
/// `SMS20_ERR_*` code; `error` (may be null) receives the code, the entry and the value.
///
/// # Safety
/// `slot` is null or points to `SMS20_TWO_TASK_SIZE` writable bytes that no task uses yet;
/// `config` is null or points to an `Sms20Config`; `error` is null or points to a writable
/// `Sms20ConfigError`.
#[no_mangle]
pub unsafe extern "C" fn sms20_two_task_init(
    slot: *mut Sms20TwoTask,
    config: *const Sms20Config,
    error: *mut Sms20ConfigError,
) -> i32 {
    // SAFETY: the caller's contract on `slot`, `config`, `error`.
    unsafe {
        report_init(
            init_checked(slot as *mut MaybeUninit<Sms20TwoTask>, config),
            error,
        )
    }
}

/// Arm at the state `x` (`SMS20_STATES` doubles) of control tick `tick` at time `t`: the LQR
/// gain of A, B frozen there, the command's fallback when solved gains grow older than
/// `max_gain_age_s`, then the cold solve of `x`, the command's first gain (so that the first
/// `sms20_gain_solve` runs warm). Before the tasks start (it touches both tasks' parts).
/// Returns `SMS20_OK` (`gain_health`, may be null, receives the first gain's solve, serial 0:
/// not published), `SMS20_ERR_STEP` (arming failed: `gain_health` says why; without a fallback
/// the command holds old gains however old, without a first gain it flies the fallback until
/// a gain is published) or `SMS20_ERR_NULL`.
///
/// # Safety
/// `ctrl` is null or a slot `sms20_two_task_init` succeeded on, used by no task during the
/// call; `x` is null or points to `SMS20_STATES` doubles; `gain_health` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn sms20_two_task_arm(
    ctrl: *mut Sms20TwoTask,
    tick: u64,
    t: f64,
    x: *const f64,
    gain_health: *mut Sms20GainHealth,
) -> i32 {
    if ctrl.is_null() || x.is_null() {
        return SMS20_ERR_NULL;
    }
    // SAFETY: non-null, initialised, and no task runs (the caller's contract).
    let (ctrl, x) = unsafe { (&mut *ctrl, state_copied(x)) };
    let time_to_go = ctrl.command.tf - t;
    let armed = x
        .check(Stamp { tick, t })
        .map_err(arming::ArmError::State)
        .and_then(|state| arming::arm(&mut ctrl.gain, &mut ctrl.command.law, state));
    let (code, record) = match armed {
        Ok(armed) => (SMS20_OK, solved_record(&armed.first_gain, time_to_go, 0)),
        Err(e) => (SMS20_ERR_STEP, failed_record(e.step_error(), time_to_go)),
    };
    // SAFETY: null or writable by the caller's contract.
    unsafe { write_gain_health(gain_health, record) };
    code
}

/// Choose the gain-freshness compensations (`Sms20Compensation`), before the tasks start.
/// Returns `SMS20_OK` or `SMS20_ERR_CONFIG_COMPENSATION` (nothing changed; `error`, may be
/// null, receives the code, the field's number in `Sms20Compensation`, 0 to 6, and its value)
/// or `SMS20_ERR_NULL`.
///
/// # Safety
/// `ctrl` is null or a slot `sms20_two_task_init` succeeded on, used by no task during the
/// call; `c` is null or points to an `Sms20Compensation`; `error` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn sms20_two_task_set_compensation(
    ctrl: *mut Sms20TwoTask,
    c: *const Sms20Compensation,
    error: *mut Sms20ConfigError,
) -> i32 {
    let outcome = if ctrl.is_null() || c.is_null() {
        Err(config_error(SMS20_ERR_NULL, -1, 0.0))
    } else {
        // SAFETY: non-null, initialised, no task runs (the caller's contract).
        let (ctrl, c) = unsafe { (&mut *ctrl, &*c) };
        compensation_of(c).and_then(|comp| {
            ctrl.gain
                .set_compensation(&comp)
                .map_err(|e| compensation_error(c, e))
        })
    };
    // SAFETY: null or writable by the caller's contract.
    unsafe { report_init(outcome, error) }
}

/// The controller's compensation of `c`; a flag other than 0 or 1 is refused.
fn compensation_of(c: &Sms20Compensation) -> Result<Compensation, Sms20ConfigError> {
    let flag = |index: i32, v: u32| match v {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(config_error(
            SMS20_ERR_CONFIG_COMPENSATION,
            index,
            f64::from(v),
        )),
    };
    let solve_time = match flag(0, c.solve_time_expected_use)? {
        true => SolveTime::ExpectedUse,
        false => SolveTime::Snapshot,
    };
    let state = match flag(1, c.state_sdc_model)? {
        true => StatePrediction::SdcModel,
        false => StatePrediction::Snapshot,
    };
    let interpolation = match flag(2, c.interpolation_extrapolate)? {
        true => GainInterpolation::Extrapolate,
        false => GainInterpolation::Hold,
    };
    Ok(Compensation {
        solve_time,
        state,
        interpolation,
        latency: LatencyOptions {
            percentile: c.latency_percentile,
            window: c.latency_window as usize,
            initial_s: c.latency_initial_s,
            max_s: c.latency_max_s,
        },
    })
}

/// The field of `c` the controller refused, numbered as in `Sms20Compensation`.
fn compensation_error(c: &Sms20Compensation, e: CompensationError) -> Sms20ConfigError {
    let (index, value) = match e {
        CompensationError::Window { .. } => (3, f64::from(c.latency_window)),
        CompensationError::Percentile { value } => (4, value),
        CompensationError::InitialLatency { value } => (5, value),
        CompensationError::MaxLatency { value } => (6, value),
    };
    config_error(SMS20_ERR_CONFIG_COMPENSATION, index, value)
}

/// The gain task (low priority): solve the gain of the state snapshot `x` of control tick
/// `tick` at time `t` and publish it to the command task. Returns `SMS20_OK` (published),
/// `SMS20_ERR_STEP` (the solve failed: nothing published, the command holds the last good
/// gain; `gain_health` says why), `SMS20_ERR_BUSY` (another gain solve runs on this slot) or
/// `SMS20_ERR_NULL`. Bounded: every loop of the solve is capped.
///
/// # Safety
/// `ctrl` is null or an armed slot (a second concurrent call returns `SMS20_ERR_BUSY` without
/// touching the solver: the hand-over's one publisher guards it); `x` is null or points to
/// `SMS20_STATES` doubles; `gain_health` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn sms20_gain_solve(
    ctrl: *mut Sms20TwoTask,
    tick: u64,
    t: f64,
    x: *const f64,
    gain_health: *mut Sms20GainHealth,
) -> i32 {
    if ctrl.is_null() || x.is_null() {
        return SMS20_ERR_NULL;
    }
    // SAFETY: the hand-over is shared (atomics through `&`); the caller's contract.
    let handover = unsafe { &*addr_of!((*ctrl).handover) };
    let Some(mut publisher) = handover.publisher() else {
        return SMS20_ERR_BUSY;
    };
    // SAFETY: the gain part is this task's alone (the publisher is held: no other gain task).
    let (solver, x) = unsafe { (&mut *addr_of_mut!((*ctrl).gain), state_copied(x)) };
    let time_to_go = solver.config().tf - t;
    // The command task's newest first-use report: the latency the compensations lead by.
    if let Some((number, age)) = publisher.first_use() {
        solver.observe_latency_report(number, age);
    }
    // The caller's snapshot enters the controller here: checked here.
    let solved = x
        .check(Stamp { tick, t })
        .and_then(|state| solver.solve(state));
    let (code, record) = match solved {
        Ok(r) => match solver.gain() {
            Some(g) => {
                let serial = publisher.publish(g);
                (SMS20_OK, solved_record(&r, time_to_go, serial))
            }
            None => {
                publisher.report_failure();
                (SMS20_ERR_STEP, failed_record(StepError::NoGain, time_to_go))
            }
        },
        Err(e) => {
            publisher.report_failure();
            (SMS20_ERR_STEP, failed_record(e, time_to_go))
        }
    };
    // SAFETY: null or writable by the caller's contract.
    unsafe { write_gain_health(gain_health, record) };
    code
}

/// The command task (high priority): u = X (x_ref - x) at control tick `tick`, time `t`, state
/// `x` from the newest published gain (held after failed solves; the arming LQR gain when it is
/// older than `max_gain_age_s`) into `u` (`SMS20_DOF` doubles), the health (gain age and state)
/// to `health` (may be null). No iteration, never waits for the gain task. Returns `SMS20_OK`,
/// `SMS20_ERR_STEP` (the safe command: a bad state, a non-finite command or no gain) or
/// `SMS20_ERR_NULL`.
///
/// # Safety
/// `ctrl` is null or an armed slot; one command task per slot; `x`, `u` are null or point to
/// arrays of the sizes above; `health` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn sms20_command(
    ctrl: *mut Sms20TwoTask,
    tick: u64,
    t: f64,
    x: *const f64,
    u: *mut f64,
    health: *mut Sms20Health,
) -> i32 {
    if ctrl.is_null() || x.is_null() || u.is_null() {
        return SMS20_ERR_NULL;
    }
    // SAFETY: the command part is this task's alone, the hand-over shared through `&`; the
    // arrays by the caller's contract.
    let (part, handover, x, u) = unsafe {
        (
            &mut *addr_of_mut!((*ctrl).command),
            &*addr_of!((*ctrl).handover),
            state_copied(x),
            &mut *(u as *mut [f64; SMS20_DOF]),
        )
    };
    part.law.refresh(handover);
    let mut command = SVector::<f64, SMS20_DOF>::zeros();
    let now = Stamp { tick, t };
    let h = match x.check(now) {
        Ok(state) => part.law.command(state, &mut command),
        Err(e) => part.law.safe_command(now, e, &mut command),
    };
    u.copy_from_slice(command.as_slice());
    if !health.is_null() {
        let r = command_record(h.mode, h.error, h.source, h.gain_age, part.tf - t);
        // SAFETY: non-null, and the caller provides room for one Sms20Health.
        unsafe { health.write(r) };
    }
    if h.error.is_none() {
        SMS20_OK
    } else {
        SMS20_ERR_STEP
    }
}

/// The checks of `sms20_two_task_init` that need the pointers, then the controller's own.
unsafe fn init_checked(
    slot: *mut MaybeUninit<Sms20TwoTask>,
    config: *const Sms20Config,
) -> Result<(), Sms20ConfigError> {
    check_init_pointers(slot, SMS20_TWO_TASK_ALIGN, config)?;
    // SAFETY: non-null, aligned; the caller's contract says they point to what they say.
    let config = unsafe { &*config };
    let (config, options) = controller_config(config)?;
    // Built where it lies, part by part from their all-zero constants (memsets), then checked
    // and configured in place. A struct literal of the three parts was built on the stack and
    // copied: a 517 kB frame on the flight targets (`src/bin/flight-pil` measured it).
    let p = slot as *mut Sms20TwoTask;
    // SAFETY: the slot is writable and aligned (checked); each write initialises one field,
    // and together they initialise the whole struct (no padding between them is read).
    let two = unsafe {
        addr_of_mut!((*p).gain).write(GainSolver::UNCONFIGURED);
        addr_of_mut!((*p).command.law).write(CommandLaw::UNCONFIGURED);
        addr_of_mut!((*p).command.tf).write(config.tf);
        addr_of_mut!((*p).handover).write(const { GainHandover::new() });
        (*slot).assume_init_mut()
    };
    two.gain.configure(&SMS20, &config).map_err(reject)?;
    two.command
        .law
        .configure(options)
        .map_err(|e| reject(ConfigError::Command(e)))
}

fn solved_record(r: &SolveReport, time_to_go: f64, serial: u64) -> Sms20GainHealth {
    let c = care_fields(&r.care);
    let (margins, controllability_margin, observability_margin) = margin_fields(r.margins);
    Sms20GainHealth {
        mode: mode_code(r.mode),
        error: error_code(None).0,
        error_index: -1,
        care_path: c.path,
        care_fallback: c.fallback,
        care_iterations_plus: c.iterations_plus,
        care_iterations_minus: c.iterations_minus,
        margins,
        care_residual_plus: c.residual_plus,
        care_residual_minus: c.residual_minus,
        lyapunov_residual: r.lyapunov_residual.map_or(0.0, finite_or_zero),
        controllability_margin,
        observability_margin,
        time_to_go,
        serial,
        lead_s: r.lead.seconds,
        compensation: r.compensation.code(),
    }
}

fn failed_record(e: StepError, time_to_go: f64) -> Sms20GainHealth {
    let (error, error_index) = error_code(Some(e));
    let c = care_fields(&None);
    Sms20GainHealth {
        mode: SMS20_MODE_SAFE,
        error,
        error_index,
        care_path: c.path,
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
        serial: 0,
        lead_s: 0.0,
        compensation: Compensated::NONE.code(),
    }
}

/// # Safety
/// `out` is null or points to a writable `Sms20GainHealth`.
unsafe fn write_gain_health(out: *mut Sms20GainHealth, record: Sms20GainHealth) {
    if !out.is_null() {
        // SAFETY: non-null, and writable by the caller's contract.
        unsafe { out.write(record) };
    }
}
