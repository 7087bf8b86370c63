//! The processor-in-the-loop image (issue 24): the two-task flight law on the emulated
//! Cortex-M7 (QEMU mps2-an500) and Cortex-A53 (QEMU virt), closing the loop with the host's
//! plant over the framed link of `flight_image::link`.
//!
//! - Boot (thread mode, interrupts off): the clock from the reset vector, the stacks painted,
//!   the link opened (`transport.rs`: the virtual time base's pipes, else the UART), `Hello`;
//!   `Arm` (the configuration, the arming state, the limits) -> `sms20_two_task_init` into the
//!   static slot, `sms20_two_task_arm` (the controller's one arming: the LQR fallback at the
//!   arming state, then its cold solve, the command's first gain) -> `Ready`; `Start`
//!   -> the command task's interrupts on.
//! - The command task (`command.rs`): interrupt handlers, one priority above thread mode.
//! - The gain task (`gain.rs`): thread mode, solving continuously from the newest snapshot.
//! - `Stop` -> the gain task ends its solve and sends `Final` (the stacks' high-water marks,
//!   the counters), and the image exits.
//!
//! A reset (`State::inject`'s `RESET`, standing for a watchdog or upset reset) starts all of
//! this again from the reset vector: the image boots, says `Hello`, and is armed afresh.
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
mod platform;
#[cfg(target_arch = "arm")]
#[path = "m7.rs"]
mod platform;

mod cell;
mod command;
mod gain;
mod stack;
mod transport;

use core::mem::MaybeUninit;
use flight_image::link::{Arm, Final, FrameReader, Hello, Ready, Start, LINK_VERSION, MAX_FRAME};
use flight_image::{
    sms20_two_task_arm, sms20_two_task_init, Sms20Config, Sms20ConfigError, Sms20GainHealth,
    Sms20TwoTask, SMS20_OK,
};

/// The two-task controller's slot: a static section, as a flight framework would place it.
static mut SLOT: MaybeUninit<Sms20TwoTask> = MaybeUninit::uninit();

pub fn slot() -> *mut Sms20TwoTask {
    core::ptr::addr_of_mut!(SLOT) as *mut Sms20TwoTask
}

/// Entered from the start-up code (`boot/`) with the stacks set, `.data` / `.bss` ready, the
/// FPU on (and on the A53 the MMU and the caches), interrupts off; `boot_count` is the A53's
/// virtual counter at the reset vector (unused on the M7, whose clock starts there).
#[no_mangle]
pub extern "C" fn flight_main(boot_count: u64) -> ! {
    platform::init(boot_count);
    match run() {
        Ok(()) => semihosting::exit(0),
        Err(msg) => {
            semihosting::write0(msg);
            semihosting::exit(1)
        }
    }
}

fn run() -> Result<(), &'static [u8]> {
    stack::paint();
    let (first_tick_clock_ns, period_ns) = boot()?;
    // The flight's own high-water mark from here (arming's is in `Ready`).
    stack::repaint_thread();
    if !transport::is_virtual() {
        platform::uart::enable_rx_interrupt();
    }
    platform::start_ticks(first_tick_clock_ns, period_ns);
    platform::enable_interrupts();
    gain::run();
    transport::send_frame(3, &final_record())
}

/// What arming keeps of `Arm` (the rest of it, 1.4 kB, is off the stack by then).
struct Armed {
    x0: [f64; flight_image::SMS20_STATES],
    t0: f64,
    tick0: u64,
    period_ns: u64,
}

/// The boot exchange and arming: the first tick's clock and the tick period.
#[inline(never)]
fn boot() -> Result<(u64, u64), &'static [u8]> {
    let time_base = transport::open();
    let hello = Hello {
        target: platform::TARGET,
        link_version: u32::from(LINK_VERSION),
        clock_ns: platform::clock_ns(),
        since_reset_ns: platform::since_reset_ns(),
        static_bytes: boot::static_bytes(),
    };
    transport::send_frame(1, &hello)?;
    let mut ready = Ready {
        init_status: 0,
        config_error: 0,
        config_error_index: -1,
        arm_status: -1,
        clock_ns: 0,
        init_instructions: 0,
        arm_instructions: 0,
        init_stack_bytes: 0,
        arm_stack_bytes: 0,
    };
    let mut armed = Armed {
        x0: [0.0; flight_image::SMS20_STATES],
        t0: 0.0,
        tick0: 0,
        period_ns: 0,
    };
    configure(time_base, &mut ready, &mut armed)?;
    ready.init_stack_bytes = stack::thread_high_water();
    if ready.init_status == SMS20_OK {
        arm(&armed, &mut ready);
    }
    ready.clock_ns = platform::clock_ns();
    transport::send_frame(2, &ready)?;
    if ready.init_status != SMS20_OK {
        return Err(b"flight-pil: the configuration was refused\n\0");
    }
    let start = receive_start()?;
    Ok((start.first_tick_clock_ns, armed.period_ns))
}

/// `Arm` received, the slot initialised with its configuration, the command task's limits
/// set; what arming needs next (into `armed`).
#[inline(never)]
fn configure(time_base: u32, ready: &mut Ready, armed: &mut Armed) -> Result<(), &'static [u8]> {
    // SAFETY: every field is an integer or a float: zero is a value of each.
    let mut config: Sms20Config = unsafe { core::mem::zeroed() };
    receive_arm(time_base, &mut config, armed)?;
    let mut error = Sms20ConfigError {
        code: 0,
        index: -1,
        value: 0.0,
    };
    let i0 = platform::instructions();
    // SAFETY: the slot is static and no task runs yet; config and error are live.
    ready.init_status = unsafe { sms20_two_task_init(slot(), &config, &mut error) };
    ready.init_instructions = platform::instructions() - i0;
    (ready.config_error, ready.config_error_index) = (error.code, error.index);
    Ok(())
}

/// The `Arm` frame: its configuration into `config`, what arming needs into `armed` (the
/// reader and the record stay in this frame, off the stack when the slot is initialised); the
/// command task's limits set.
#[inline(never)]
fn receive_arm(
    time_base: u32,
    config: &mut Sms20Config,
    armed: &mut Armed,
) -> Result<(), &'static [u8]> {
    let mut reader = FrameReader::<MAX_FRAME>::new();
    transport::wait_for::<Arm, MAX_FRAME>(&mut reader)?;
    let arm: Arm = reader
        .payload()
        .ok_or(b"flight-pil: no Arm\n\0".as_slice())?;
    if arm.time_base != time_base {
        return Err(b"flight-pil: Arm's time base is not the link's\n\0");
    }
    command::configure(command::Limits {
        q_limit: arm.q_limit,
        qd_limit: arm.qd_limit,
        link_timeout_ticks: arm.link_timeout_ticks,
    });
    *armed = Armed {
        x0: arm.x0,
        t0: arm.t0,
        tick0: arm.tick0,
        period_ns: arm.tick_period_ns,
    };
    *config = Sms20Config::from(&arm.config);
    Ok(())
}

/// Arming (the LQR fallback and the first gain, the cold solve of the arming state), counted.
#[inline(never)]
fn arm(a: &Armed, ready: &mut Ready) {
    // SAFETY: every field is an integer or a float: zero is a value of each.
    let mut gh: Sms20GainHealth = unsafe { core::mem::zeroed() };
    stack::repaint_thread();
    let i1 = platform::instructions();
    // SAFETY: the slot was initialised; no task runs yet; x0 and gh are live.
    ready.arm_status = unsafe { sms20_two_task_arm(slot(), a.tick0, a.t0, a.x0.as_ptr(), &mut gh) };
    ready.arm_instructions = platform::instructions() - i1;
    ready.arm_stack_bytes = stack::thread_high_water();
}

/// The host's `Start`.
#[inline(never)]
fn receive_start() -> Result<Start, &'static [u8]> {
    let mut reader = FrameReader::<MAX_FRAME>::new();
    transport::wait_for::<Start, MAX_FRAME>(&mut reader)?;
    reader
        .payload()
        .ok_or(b"flight-pil: no Start\n\0".as_slice())
}

/// What the image measured on itself, at the end.
fn final_record() -> Final {
    let (commands, last, link) = command::summary();
    Final {
        clock_ns: platform::clock_ns(),
        instructions: platform::instructions(),
        thread_stack_bytes: stack::thread_high_water(),
        irq_stack_bytes: stack::irq_high_water(),
        thread_stack_painted: stack::painted().0,
        irq_stack_painted: stack::painted().1,
        commands,
        last_instructions: u64::from(last),
        command_task_instructions: command::task_instructions(),
        link,
        gain: gain::latest_report(),
    }
}
