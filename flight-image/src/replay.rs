//! The records of a replay run, one definition for the bare-metal image that writes them
//! (`src/bin/flight-replay`) and the host tool that writes its input and reads its output
//! (`src/bin/flight-targets.rs`). Files cross the boundary by semihosting, little-endian, and
//! every field has the same size and offset on the Cortex-M7, the A53 and the host (`repr(C)`
//! of fixed-width fields, asserted below).

pub use crate::record::{bytes_of, from_bytes, Record};
use crate::{Sms20Health, SMS20_DOF, SMS20_STATES};

/// Input file the image reads (in QEMU's working directory).
pub const INPUT_FILE: &str = "replay_in.bin";
/// Output file the image writes.
pub const OUTPUT_FILE: &str = "replay_out.bin";
/// First word of both files.
pub const MAGIC: u32 = 0x5253_4D53; // "SMSR"

/// Head of the input: the arming state and the number of states that follow (each an
/// [`InputStep`]). The image arms as the simulator does (`plant-sim`'s run): `sms20_init`, then
/// one step at t = 0 on the initial state (the cold start), so that every recorded step runs
/// warm. The output holds `steps + 1` [`OutputStep`]s, the arming step first, then the tail.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputHead {
    pub magic: u32,
    pub steps: u32,
    pub x0: [f64; SMS20_STATES],
}

/// One recorded state and its time.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputStep {
    pub t: f64,
    pub x: [f64; SMS20_STATES],
}

/// How the image counted instructions.
pub const COUNTER_SYSTICK: u32 = 1;
pub const COUNTER_PMU_INST_RETIRED: u32 = 2;

/// One step's result on the target.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputStep {
    pub u: [f64; SMS20_DOF],
    pub health: Sms20Health,
    /// `sms20_step`'s return code.
    pub status: i32,
    pub _pad: u32,
    /// Instructions of the `sms20_step` call (see [`OutputTail::counter`]).
    pub instructions: u64,
}

/// Written after the steps: arming and the memory measured on the target.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputTail {
    pub magic: u32,
    /// `sms20_init`'s return code.
    pub init_status: i32,
    /// `COUNTER_*`.
    pub counter: u32,
    /// Timer ticks per instruction count unit: the SysTick count is multiplied by this (1 for
    /// the PMU); calibrated on the target against a loop of known length.
    pub instructions_per_tick: u32,
    /// Instructions of `sms20_init` (checks, model validation, the controller moved into place).
    pub init_instructions: u64,
    /// Stack high-water marks (painting) of `sms20_init` and of all the steps, bytes.
    pub init_stack_bytes: u64,
    pub step_stack_bytes: u64,
    /// Bytes painted (the stack available below `replay_main`'s frame).
    pub painted_bytes: u64,
    /// Recorded steps run (the arming step not counted).
    pub steps: u32,
    pub _pad: u32,
}

const _: () = assert!(core::mem::size_of::<InputHead>() == 8 + 8 * SMS20_STATES);
const _: () = assert!(core::mem::size_of::<InputStep>() == 8 * (1 + SMS20_STATES));
const _: () = assert!(core::mem::size_of::<Sms20Health>() == 112);
const _: () = assert!(core::mem::size_of::<OutputStep>() == 8 * SMS20_DOF + 112 + 16);
const _: () = assert!(core::mem::size_of::<OutputTail>() == 56);

// SAFETY: each is repr(C) of u32 / i32 / u64 / f64 fields and arrays, padding explicit (sizes
// asserted above).
unsafe impl Record for InputHead {}
// SAFETY: as above.
unsafe impl Record for InputStep {}
// SAFETY: as above.
unsafe impl Record for OutputStep {}
// SAFETY: as above.
unsafe impl Record for OutputTail {}
