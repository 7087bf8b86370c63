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
    care_fields, check_init_pointers, command_record, controller_config, error_code,
    finite_or_zero, margin_fields, mode_code, reject, report_init, state_copied, Sms20Config,
    Sms20ConfigError, Sms20Health, SMS20_CONTROLLER_ALIGN, SMS20_DOF, SMS20_ERR_BUSY,
    SMS20_ERR_NULL, SMS20_ERR_STEP, SMS20_MARGINS_NONE, SMS20_MODE_SAFE, SMS20_OK, SMS20_STATES,
};
use controller::control::arming;
use controller::control::command::CommandLaw;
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
pub const SMS20_TWO_TASK_SIZE: usize = 505640;
/// ... and on a 32-bit one; checked against `size_of` at compile time.
#[cfg(target_pointer_width = "32")]
pub const SMS20_TWO_TASK_SIZE: usize = 504216;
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
