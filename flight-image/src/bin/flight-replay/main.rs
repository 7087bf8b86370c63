//! The bare-metal flight image run on QEMU (`scripts/flight-targets.sh`): arm the controller
//! on the paper's regulation through the C interface, step through the states recorded on the
//! host, and write the command, the health and the instruction count of every step.
//!
//! Input and output are files on the host, read and written by semihosting (ARM's
//! "Semihosting for AArch32 and AArch64", SYS_OPEN / SYS_READ / SYS_WRITE / SYS_EXIT_EXTENDED);
//! the records are `flight_image::replay`. Stack use is measured by painting: the free stack
//! below this function's frame is filled with a pattern before `sms20_init` and again before
//! the steps, and the deepest overwritten word after each is the high-water mark.
//!
//! One start-up per target, shared with the processor-in-the-loop image (`src/boot/`: the
//! Cortex-M7's `m7.rs`, the Cortex-A53's `a53.rs` with its MMU set-up), each with its linker
//! script in `link/`; the instruction counters are this image's (`m7.rs`, `a53.rs` here).
#![no_std]
#![no_main]

#[cfg(target_arch = "aarch64")]
#[path = "../../boot/a53.rs"]
mod boot;
#[cfg(target_arch = "arm")]
#[path = "../../boot/m7.rs"]
mod boot;
#[path = "../../boot/semihosting.rs"]
mod semihosting;

#[cfg(target_arch = "aarch64")]
#[path = "a53.rs"]
mod arch;
#[cfg(target_arch = "arm")]
#[path = "m7.rs"]
mod arch;

use core::mem::MaybeUninit;
use flight_image::replay::{
    bytes_of, from_bytes, InputHead, InputStep, OutputStep, OutputTail, INPUT_FILE, MAGIC,
    OUTPUT_FILE,
};
use flight_image::{
    sms20_config_paper, sms20_init, sms20_step, Sms20Config, Sms20Controller, Sms20Health,
    SMS20_LAW_FINITE_TIME_SDRE, SMS20_OK,
};
use semihosting::{exit, File};

/// The controller's slot: a static section, as a flight framework would place it.
static mut SLOT: MaybeUninit<Sms20Controller> = MaybeUninit::uninit();

const PAINT: u32 = 0x5AA5_C33C;

/// Entered from the start-up code with the stacks set, `.data` / `.bss` initialised and the
/// FPU enabled (and, on the A53, the MMU and the caches on).
#[no_mangle]
pub extern "C" fn flight_main() -> ! {
    match arch::check_start_up().and_then(|()| run()) {
        Ok(()) => exit(0),
        Err(msg) => {
            semihosting::write0(msg);
            exit(1)
        }
    }
}

fn run() -> Result<(), &'static [u8]> {
    arch::counter_start();
    let per_tick = calibrate();
    let input = File::open(INPUT_FILE, semihosting::MODE_READ_BINARY)
        .ok_or(b"flight-replay: cannot open replay_in.bin\n\0".as_slice())?;
    let output = File::open(OUTPUT_FILE, semihosting::MODE_WRITE_BINARY)
        .ok_or(b"flight-replay: cannot create replay_out.bin\n\0".as_slice())?;
    let head: InputHead = read_record(&input)?;
    if head.magic != MAGIC {
        return Err(b"flight-replay: replay_in.bin is not a replay input\n\0");
    }
    let slot = core::ptr::addr_of_mut!(SLOT);
    // The frame the measured calls start from.
    let top = boot::stack_pointer();

    let painted = paint();
    let c0 = arch::count();
    let init_status = arm(slot);
    let init_instructions = arch::count().wrapping_sub(c0) * per_tick;
    let init_stack = high_water(top);
    if init_status != SMS20_OK {
        semihosting::write0(b"flight-replay: sms20_init failed\n\0");
    }

    paint();
    let mut steps = 0;
    if init_status == SMS20_OK {
        let arming = InputStep { t: 0.0, x: head.x0 };
        timed_step(slot as *mut Sms20Controller, &arming, per_tick, &output)?;
        while steps < head.steps {
            let s: InputStep = read_record(&input)?;
            timed_step(slot as *mut Sms20Controller, &s, per_tick, &output)?;
            steps += 1;
        }
    }
    let tail = OutputTail {
        magic: MAGIC,
        init_status,
        counter: arch::COUNTER,
        instructions_per_tick: per_tick as u32,
        init_instructions,
        init_stack_bytes: init_stack,
        step_stack_bytes: high_water(top),
        painted_bytes: painted,
        steps,
        _pad: 0,
    };
    output.write(bytes_of(&tail))
}

/// Arm on the paper's regulation (Table 3, `controller::paper`) through the C interface.
#[inline(never)]
fn arm(slot: *mut MaybeUninit<Sms20Controller>) -> i32 {
    let mut config = MaybeUninit::<Sms20Config>::uninit();
    // SAFETY: both pointers are to live, writable memory of the right types.
    unsafe {
        let s = sms20_config_paper(config.as_mut_ptr(), SMS20_LAW_FINITE_TIME_SDRE);
        if s != SMS20_OK {
            return s;
        }
        sms20_init(
            slot as *mut Sms20Controller,
            config.as_ptr(),
            core::ptr::null_mut(),
        )
    }
}

/// One step, its instruction count, its record written.
fn timed_step(
    ctrl: *mut Sms20Controller,
    s: &InputStep,
    per_tick: u64,
    output: &File,
) -> Result<(), &'static [u8]> {
    let mut out = OutputStep {
        u: [0.0; 20],
        health: zero_health(),
        status: 0,
        _pad: 0,
        instructions: 0,
    };
    let c0 = arch::count();
    out.status = step(ctrl, s, &mut out);
    out.instructions = arch::count().wrapping_sub(c0) * per_tick;
    output.write(bytes_of(&out))
}

#[inline(never)]
fn step(ctrl: *mut Sms20Controller, s: &InputStep, out: &mut OutputStep) -> i32 {
    // SAFETY: ctrl is the slot sms20_init succeeded on; the arrays have the sizes required.
    unsafe { sms20_step(ctrl, s.t, s.x.as_ptr(), out.u.as_mut_ptr(), &mut out.health) }
}

fn zero_health() -> Sms20Health {
    // SAFETY: every field is an integer or a float; zero is a value of each.
    unsafe { core::mem::zeroed() }
}

fn read_record<T: flight_image::replay::Record>(f: &File) -> Result<T, &'static [u8]> {
    let mut buf = [0u8; 512];
    let n = core::mem::size_of::<T>();
    f.read_exact(&mut buf[..n])?;
    from_bytes(&buf[..n]).ok_or(b"flight-replay: short record\n\0".as_slice())
}

/// Counter units per instruction count: a loop of a known number of instructions, timed.
fn calibrate() -> u64 {
    const LOOP_INSTRUCTIONS: u64 = 2_000_000;
    let c0 = arch::count();
    boot::spin(LOOP_INSTRUCTIONS / 2);
    let ticks = arch::count().wrapping_sub(c0).max(1);
    // Rounded: the loop's few set-up instructions and the timer reads are below one tick.
    (LOOP_INSTRUCTIONS + ticks / 2) / ticks
}

/// Fill the free stack below the caller's frame with the pattern; bytes painted.
#[inline(never)]
fn paint() -> u64 {
    let bottom = boot::thread_stack().0;
    // Leave this function's own frame (above its stack pointer) and a margin alone.
    let end = (boot::stack_pointer() - 256) & !3;
    let mut p = bottom;
    while p < end {
        // SAFETY: [stack_bottom, sp - 256) is the unused part of the stack region of the
        // linker script; no live object is there.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
    (end - bottom) as u64
}

/// Bytes between `top` (the stack pointer of the frame the measured calls were made from) and
/// the deepest word no longer painted.
#[inline(never)]
fn high_water(top: usize) -> u64 {
    let bottom = boot::thread_stack().0;
    let mut p = bottom;
    // SAFETY: reads of the stack region below the live frames, as plain words.
    while unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    top.saturating_sub(p) as u64
}
