//! The payloads of the link's frames, one `repr(C)` record per frame kind (`super::Kind`),
//! written by one end and read by the other through this one definition. Ticks are the
//! plant's control ticks (its sequence numbers); clocks are the image's virtual time in ns
//! (under QEMU `-icount shift=0`, one instruction per ns while the processor is busy).

use crate::record::Record;
use crate::{Sms20Config, Sms20Health, SMS20_DOF, SMS20_STATES};
use core::mem::size_of;

/// `Arm::time_base`: the plant in lock-step with the image's virtual clock (a state per tick
/// interrupt, exchanged by semihosting: `super::chunk`).
pub const TIME_BASE_VIRTUAL: u32 = 1;
/// `Arm::time_base`: the plant at its own rate in host time; states arrive on the UART and
/// each one's arrival runs the command task.
pub const TIME_BASE_REAL: u32 = 2;

/// `Hello::target`.
pub const TARGET_CORTEX_M7: u32 = 7;
pub const TARGET_CORTEX_A53: u32 = 53;

/// The fields of an [`Sms20Config`] with its tail padding explicit (the C struct ends in a
/// `uint32_t` and is padded to 8 bytes by the compiler: bytes that are not a field).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkConfig {
    pub q: [f64; SMS20_STATES],
    pub r: [f64; SMS20_DOF],
    pub f: [f64; SMS20_STATES],
    pub tf: f64,
    pub max_gain_age_s: f64,
    pub q_ref: [f64; SMS20_DOF],
    pub law: u32,
    pub reserved: u32,
}

impl From<&Sms20Config> for LinkConfig {
    fn from(c: &Sms20Config) -> Self {
        LinkConfig {
            q: c.q,
            r: c.r,
            f: c.f,
            tf: c.tf,
            max_gain_age_s: c.max_gain_age_s,
            q_ref: c.q_ref,
            law: c.law,
            reserved: 0,
        }
    }
}

impl From<&LinkConfig> for Sms20Config {
    fn from(c: &LinkConfig) -> Self {
        Sms20Config {
            q: c.q,
            r: c.r,
            f: c.f,
            tf: c.tf,
            max_gain_age_s: c.max_gain_age_s,
            q_ref: c.q_ref,
            law: c.law,
        }
    }
}

/// Host -> image, after [`Hello`]: the configuration, the arming state and the link's limits.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arm {
    /// The regulator's configuration (checked by `sms20_two_task_init`).
    pub config: LinkConfig,
    /// The arming state and its time and tick.
    pub x0: [f64; SMS20_STATES],
    pub t0: f64,
    pub tick0: u64,
    /// Largest |q_i| and |qd_i| the command task accepts (the image's state guard).
    pub q_limit: f64,
    pub qd_limit: f64,
    /// Virtual time between two control ticks, ns (the modelled instruction rate: 10^6 ns at
    /// 1000 MIPS, 2.5 x 10^5 at 250 MIPS under `-icount shift=0`). Real time base: the image's
    /// watchdog period.
    pub tick_period_ns: u64,
    /// Ticks without a valid state after which the image declares the link lost and commands
    /// the safe command.
    pub link_timeout_ticks: u32,
    /// `TIME_BASE_*`.
    pub time_base: u32,
}

/// Host -> image: start the command task. Virtual time base: the first tick's interrupt comes
/// at the image's clock `first_tick_clock_ns` (a grid point of the plant's clock); real time
/// base: the clock is unused and states drive the task.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start {
    pub first_tick: u64,
    pub first_tick_clock_ns: u64,
}

/// `State::inject`: test faults the image performs on itself when it receives the state (they
/// stand for faults a real flight computer meets without being asked).
pub mod inject {
    /// Reset the processor now (a watchdog or upset reset): the image answers nothing more and
    /// boots again.
    pub const RESET: u32 = 1 << 0;
    /// Hand this state to the gain task with a NaN in its first entry, so that the gain solve
    /// fails (nothing published; the command holds, then falls back), while the command task
    /// uses the state as received.
    pub const FAIL_GAIN_SOLVE: u32 = 1 << 1;
}

/// Host -> image: the plant's state of one tick.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    pub tick: u64,
    pub t: f64,
    pub x: [f64; SMS20_STATES],
    /// `inject::*` bits.
    pub inject: u32,
    pub reserved: u32,
}

/// Host -> image: end of the run; the image answers with [`Final`] and stops.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stop {
    pub reserved: u64,
}

/// Image -> host, at boot: who and where the image is.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hello {
    /// `TARGET_*`.
    pub target: u32,
    /// `super::LINK_VERSION`.
    pub link_version: u32,
    /// The image's clock, and the virtual time since its reset vector, ns.
    pub clock_ns: u64,
    pub since_reset_ns: u64,
    /// `.data` + `.bss` of the image (linker symbols), bytes.
    pub static_bytes: u64,
}

/// Image -> host: the outcome of arming (`sms20_two_task_init`, then `sms20_two_task_arm`: the
/// LQR fallback and the first gain, the cold solve of the arming state).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ready {
    pub init_status: i32,
    /// `Sms20ConfigError::code` and `index` of a refused configuration.
    pub config_error: i32,
    pub config_error_index: i32,
    pub arm_status: i32,
    pub clock_ns: u64,
    pub init_instructions: u64,
    pub arm_instructions: u64,
    /// Stack high-water marks (painting) of the boot exchange and `sms20_two_task_init`, and
    /// of `sms20_two_task_arm`, bytes from the stack's top.
    pub init_stack_bytes: u64,
    pub arm_stack_bytes: u64,
}

/// `Command::check`: what the command task made of the state.
pub mod check {
    /// Accepted: the regulator's command (or its safe command: `Sms20Health::error`).
    pub const OK: u32 = 0;
    /// An entry of the state is NaN or infinite (`check_index`): no law ran on it.
    pub const NON_FINITE: u32 = 1;
    /// |q_i| or |qd_i| above the limits of [`super::Arm`] (`check_index`): no law ran on it.
    pub const OUT_OF_RANGE: u32 = 2;
    /// No valid state for `Arm::link_timeout_ticks` ticks: the safe command, sent every tick
    /// (the tick is the last valid state's) until states come back.
    pub const LINK_LOST: u32 = 3;
}

/// The link's receive counters of the image, since its boot.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkCounters {
    pub frames_ok: u32,
    pub crc_errors: u32,
    /// Bytes discarded while looking for a frame's sync word.
    pub bytes_skipped: u32,
    /// Frames missing by the sender's frame sequence numbers.
    pub frames_missed: u32,
    /// Frames of a length, kind or version the image does not take.
    pub frames_refused: u32,
    /// States refused by the guard (non-finite, out of range) or older than the newest.
    pub states_rejected: u32,
    /// Ticks at which no valid state had arrived (virtual time base).
    pub ticks_without_state: u32,
    /// Times the link was declared lost.
    pub link_losses: u32,
}

impl LinkCounters {
    pub const ZERO: LinkCounters = LinkCounters {
        frames_ok: 0,
        crc_errors: 0,
        bytes_skipped: 0,
        frames_missed: 0,
        frames_refused: 0,
        states_rejected: 0,
        ticks_without_state: 0,
        link_losses: 0,
    };
}

/// The newest gain solve of the gain task, as the command task last saw it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GainReport {
    /// Gain solves completed since arming (the report is of the last of them).
    pub solves: u32,
    /// `sms20_gain_solve`'s return code and `Sms20GainHealth::error`, `error_index`.
    pub status: i32,
    pub error: u32,
    pub error_index: i32,
    /// Publications and failures since arming.
    pub published: u32,
    pub failed: u32,
    /// `Sms20GainHealth::care_path` (`SMS20_CARE_*`) with `care_fallback` in bit 8, and the
    /// Newton / chord steps of both Riccati solutions.
    pub care: u32,
    pub care_iterations: u32,
    /// The tick of the snapshot solved and the serial it was published with (0: none).
    pub snapshot_tick: u64,
    pub serial: u64,
    /// The solve's own instructions (the interrupts' taken out) and its duration in virtual
    /// time (interrupts included), ns.
    pub instructions: u64,
    pub duration_ns: u64,
    /// The image's clock at the end of the solve.
    pub end_clock_ns: u64,
}

/// Image -> host: the answer to one state.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// The tick of the state answered.
    pub tick: u64,
    /// Generalized forces to hold over the next tick.
    pub u: [f64; SMS20_DOF],
    /// `sms20_command`'s health (the gain's age and source, the safe command's reason).
    pub health: Sms20Health,
    /// `sms20_command`'s return code (`SMS20_ERR_STEP` also for a state the guard refused).
    pub status: i32,
    /// `check::*` and the state entry it names (-1: none).
    pub check: u32,
    pub check_index: i32,
    pub reserved: u32,
    /// The interrupt that ran this command: the timer's deadline (virtual time base) or the
    /// arrival of the state's last byte (real), image clock.
    pub irq_clock_ns: u64,
    /// Instructions from that interrupt to this frame's payload complete (before its CRC and
    /// its transmission).
    pub instructions_to_seal: u32,
    /// The previous command's instructions from its interrupt to its last byte handed to the
    /// link (0 for the first).
    pub previous_instructions: u32,
    pub link: LinkCounters,
    pub gain: GainReport,
}

/// Image -> host, the answer to [`Stop`]: what the image measured on itself.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Final {
    pub clock_ns: u64,
    pub instructions: u64,
    /// Stack high-water marks (painting) of the gain task (thread mode) and of the command
    /// task (the interrupt stack), bytes; and the bytes painted on each.
    pub thread_stack_bytes: u64,
    pub irq_stack_bytes: u64,
    pub thread_stack_painted: u64,
    pub irq_stack_painted: u64,
    /// Commands sent, and the last command's instructions from its interrupt to its last byte.
    pub commands: u64,
    pub last_instructions: u64,
    /// Instructions spent in the command task since arming.
    pub command_task_instructions: u64,
    pub link: LinkCounters,
    pub gain: GainReport,
}

const _: () = assert!(size_of::<LinkConfig>() == 8 * (2 * SMS20_STATES + 2 * SMS20_DOF + 2) + 8);
const _: () = assert!(size_of::<Arm>() == size_of::<LinkConfig>() + 8 * SMS20_STATES + 48);
const _: () = assert!(size_of::<Start>() == 16);
const _: () = assert!(size_of::<State>() == 16 + 8 * SMS20_STATES + 8);
const _: () = assert!(size_of::<Stop>() == 8);
const _: () = assert!(size_of::<Hello>() == 32);
const _: () = assert!(size_of::<Ready>() == 56);
const _: () = assert!(size_of::<LinkCounters>() == 32);
const _: () = assert!(size_of::<GainReport>() == 72);
const _: () = assert!(size_of::<Command>() == 8 + 8 * SMS20_DOF + 112 + 16 + 16 + 32 + 72);
const _: () = assert!(size_of::<Final>() == 72 + 32 + 72);

const _: () = assert!(size_of::<Sms20Health>() == 8 * 4 + 6 * 8 + 16 + 8 + 8);

// SAFETY: each is repr(C) of u32 / i32 / u64 / f64 fields, arrays and records of them, padding
// explicit (the sizes asserted above are the sums of the fields).
unsafe impl Record for LinkConfig {}
// SAFETY: as above (`Sms20Health`: eight 4-byte fields, six f64, the gain age's two 8-byte
// fields, two u32, the u64 reserved word).
unsafe impl Record for Sms20Health {}
// SAFETY: as above.
unsafe impl Record for Arm {}
// SAFETY: as above.
unsafe impl Record for Start {}
// SAFETY: as above.
unsafe impl Record for State {}
// SAFETY: as above.
unsafe impl Record for Stop {}
// SAFETY: as above.
unsafe impl Record for Hello {}
// SAFETY: as above.
unsafe impl Record for Ready {}
// SAFETY: as above.
unsafe impl Record for LinkCounters {}
// SAFETY: as above.
unsafe impl Record for GainReport {}
// SAFETY: as above.
unsafe impl Record for Command {}
// SAFETY: as above.
unsafe impl Record for Final {}
