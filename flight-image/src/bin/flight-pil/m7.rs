//! The PIL image's platform on the Cortex-M7 (QEMU mps2-an500): the clock, the tick interrupt
//! and the UART (ARMv7-M ARM B3.3 SysTick, B3.4 NVIC; ARM DDI 0479C, the CMSDK APB UART).
//!
//! SysTick is both the clock and the command task's tick. It counts the processor clock (25
//! MHz on the AN500: 40 ns of virtual time, 40 instructions under `-icount shift=0`, per
//! count) down from its reload value; each reload is a SysTick exception, which adds the
//! period just ended to the clock's base. From reset (`boot/m7.rs` starts it before `.data`
//! and `.bss`, so the clock counts from the reset vector) to [`start_ticks`] the period is the
//! full 2^24 counts and the exception only keeps the clock; then the period is the control
//! tick's and each exception runs the command task (`crate::command::on_tick`) with the
//! tick's deadline, the clock value at the reload.
//!
//! The command task's exceptions (SysTick, the UART's receive interrupt) share one priority,
//! above thread mode, where the gain task runs: they never preempt each other. A clock read in
//! one of them, or in thread mode with interrupts masked, sees a reload whose exception has
//! not run yet by its pending bit (ICSR.PENDSTSET).
//!
//! M7 instruction counts are clock counts: one instruction per ns of virtual time while the
//! processor runs (it only sleeps, `wfi`, in the gain task's loop between solves).

use crate::boot::scb::{
    ICSR, NVIC_IPR, NVIC_ISER0, PENDSTSET, SHPR3, SYST_CSR, SYST_CVR, SYST_RVR,
};
use crate::cell::Shared;
use core::arch::asm;
use core::sync::atomic::{AtomicBool, Ordering};
use flight_image::link::TARGET_CORTEX_M7;

pub use crate::boot::{enable_interrupts, system_reset, wait_for_interrupt};

pub const TARGET: u32 = TARGET_CORTEX_M7;

/// Virtual ns per SysTick count (mps2's 25 MHz processor clock; `flight-replay` calibrates the
/// same 40 instructions per count).
const NS_PER_COUNT: u64 = 40;
/// The command task's exception priority (the upper bits of the byte; 0 is the highest).
const PRIORITY_COMMAND: u8 = 0x80;
/// The boot period: SysTick's full 24-bit range.
const BOOT_PERIOD: u64 = 1 << 24;

struct Clock {
    /// Counts at the start of the current period.
    base: u64,
    /// Counts of the current period (SysTick's reload value + 1), and of the next ones.
    period: u64,
    next: u64,
}

static CLOCK: Shared<Clock> = Shared::new(Clock {
    base: 0,
    period: BOOT_PERIOD,
    next: BOOT_PERIOD,
});
/// The exceptions run the command task.
static TICKING: AtomicBool = AtomicBool::new(false);

/// Start keeping the clock (SysTick runs from reset; its exception is enabled here) and set
/// the command task's priority (`_boot_count`: the A53's; the M7's clock starts at reset).
pub fn init(_boot_count: u64) {
    // SAFETY: the System Control Space registers of B3.2, B3.3, B3.4.
    unsafe {
        let shpr3 = SHPR3.read_volatile();
        SHPR3.write_volatile((shpr3 & 0x00FF_FFFF) | (u32::from(PRIORITY_COMMAND) << 24));
        NVIC_IPR.write_volatile(PRIORITY_COMMAND);
        SYST_CSR.write_volatile(0b111);
    }
}

/// `f` with interrupts masked (PRIMASK), restored after.
pub fn critical<R>(f: impl FnOnce() -> R) -> R {
    let primask: u32;
    // SAFETY: reads PRIMASK and masks interrupts.
    unsafe { asm!("mrs {0}, primask", "cpsid i", out(reg) primask, options(nomem, nostack)) };
    let r = f();
    if primask & 1 == 0 {
        // SAFETY: interrupts were enabled before.
        unsafe { asm!("cpsie i", options(nomem, nostack)) };
    }
    r
}

/// The clock in counts (interrupts masked or in the command task's exceptions).
fn counts(c: &Clock) -> u64 {
    // SAFETY: reads of SysTick's current value and of ICSR.
    unsafe {
        let cvr = u64::from(SYST_CVR.read_volatile());
        if ICSR.read_volatile() & PENDSTSET != 0 {
            // Reloaded, its exception not yet run: the period has ended.
            let after = u64::from(SYST_CVR.read_volatile());
            c.base + c.period + (c.period - 1 - after)
        } else {
            c.base + (c.period - 1 - cvr)
        }
    }
}

/// The image's clock: virtual ns since the reset.
pub fn clock_ns() -> u64 {
    CLOCK.with(|c| counts(c)) * NS_PER_COUNT
}

/// Instructions since the reset (the clock: see the module notes).
pub fn instructions() -> u64 {
    clock_ns()
}

/// Virtual time since the reset vector (the clock starts there).
pub fn since_reset_ns() -> u64 {
    clock_ns()
}

/// Start the command task's ticks: the first at the clock `first_ns`, then every `period_ns`
/// (multiples of 40 ns; a first deadline already past, or less than a count away, becomes one
/// period from now). Returns the first deadline, clock ns. The first interval is loaded by a
/// write of CVR (which the next count reloads from RVR, without an exception); RVR is then set
/// to the period, which the first reload takes.
pub fn start_ticks(first_ns: u64, period_ns: u64) -> u64 {
    let period = (period_ns / NS_PER_COUNT).clamp(2, BOOT_PERIOD);
    CLOCK.with(|c| {
        let now = counts(c) + 1;
        let first = first_ns.div_ceil(NS_PER_COUNT);
        let interval = if first > now + 1 && first - now <= BOOT_PERIOD {
            first - now
        } else {
            period
        };
        // SAFETY: SysTick's registers.
        unsafe {
            SYST_RVR.write_volatile((interval - 1) as u32);
            SYST_CVR.write_volatile(0);
            while SYST_CVR.read_volatile() == 0 {}
            SYST_RVR.write_volatile((period - 1) as u32);
        }
        c.base = now;
        c.period = interval;
        c.next = period;
        TICKING.store(true, Ordering::Relaxed);
        (c.base + interval) * NS_PER_COUNT
    })
}

/// Reset the processor (AIRCR.SYSRESETREQ).
pub fn reset() -> ! {
    system_reset()
}

/// No more command ticks (the clock keeps running).
pub fn stop_ticks() {
    TICKING.store(false, Ordering::Relaxed);
}

/// The SysTick exception: the period ended; with the ticks on, the command task at the
/// deadline that was the reload.
#[no_mangle]
pub extern "C" fn SysTick() {
    let deadline = CLOCK.with(|c| {
        c.base += c.period;
        c.period = c.next;
        c.base * NS_PER_COUNT
    });
    if TICKING.load(Ordering::Relaxed) {
        crate::command::on_tick(deadline);
    }
}

/// The CMSDK APB UART 0 (0x4000_4000; `-serial` 0): a one-byte receive buffer, no FIFO.
pub mod uart {
    const BASE: usize = 0x4000_4000;
    const DATA: *mut u32 = BASE as *mut u32;
    const STATE: *mut u32 = (BASE + 0x4) as *mut u32;
    const CTRL: *mut u32 = (BASE + 0x8) as *mut u32;
    const INTCLEAR: *mut u32 = (BASE + 0xC) as *mut u32;
    const BAUDDIV: *mut u32 = (BASE + 0x10) as *mut u32;
    const TXFULL: u32 = 1 << 0;
    const RXFULL: u32 = 1 << 1;
    const TX_EN: u32 = 1 << 0;
    const RX_EN: u32 = 1 << 1;
    const RX_INTEN: u32 = 1 << 3;
    const RX_INT: u32 = 1 << 1;

    /// Transmit and receive on, no interrupt (the boot exchange polls).
    pub fn init() {
        // SAFETY: the UART's registers.
        unsafe {
            BAUDDIV.write_volatile(16);
            CTRL.write_volatile(TX_EN | RX_EN);
        }
    }

    /// The receive interrupt on (IRQ 0): `Uart0Rx` takes each byte.
    pub fn enable_rx_interrupt() {
        // SAFETY: the UART's and the NVIC's registers.
        unsafe {
            CTRL.write_volatile(TX_EN | RX_EN | RX_INTEN);
            super::NVIC_ISER0.write_volatile(1 << 0);
        }
    }

    pub fn write(bytes: &[u8]) {
        for &b in bytes {
            // SAFETY: the UART's registers.
            unsafe {
                while STATE.read_volatile() & TXFULL != 0 {}
                DATA.write_volatile(u32::from(b));
            }
        }
    }

    /// A received byte, if one is waiting.
    pub fn read_byte() -> Option<u8> {
        // SAFETY: the UART's registers.
        unsafe { (STATE.read_volatile() & RXFULL != 0).then(|| DATA.read_volatile() as u8) }
    }

    /// The receive interrupt: the byte to the command task.
    #[no_mangle]
    pub extern "C" fn Uart0Rx() {
        // SAFETY: the UART's registers.
        unsafe { INTCLEAR.write_volatile(RX_INT) };
        while let Some(b) = read_byte() {
            crate::command::on_rx(b);
        }
    }
}
