//! The PIL image's platform on the Cortex-A53 (QEMU virt): the clock, the instruction counter,
//! the tick interrupt through the GIC, and the UART (ARM DDI 0487: D11 the generic timer, D11
//! the PMU; ARM IHI 0048B, GICv2; ARM DDI 0183G, the PL011).
//!
//! - Clock: the virtual counter CNTVCT_EL0 (62.5 MHz on QEMU 7.2's `virt`: 16 ns per count),
//!   which follows QEMU's virtual clock and keeps counting through a reset.
//! - Instructions: PMU event counter 0 on INST_RETIRED (exact under `-icount`), 32 bits wide,
//!   extended in software (read with interrupts masked).
//! - Ticks: the EL1 virtual timer (CNTV_CVAL_EL0, an absolute compare, so the deadlines never
//!   drift), PPI 27 through the GICv2 (distributor 0x0800_0000, CPU interface 0x0801_0000).
//!   `irq_dispatch` (called by `boot/a53.rs`'s IRQ entry on the interrupt stack) sets the next
//!   deadline and runs the command task; the PL011's receive interrupt (SPI 1, INTID 33) hands
//!   bytes to the command task. Both at one priority: they never preempt each other.

use crate::cell::Shared;
use core::arch::asm;
use core::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use flight_image::link::TARGET_CORTEX_A53;

pub use crate::boot::{enable_interrupts, system_reset, wait_for_interrupt};

pub const TARGET: u32 = TARGET_CORTEX_A53;

const GICD: usize = 0x0800_0000;
const GICC: usize = 0x0801_0000;
const INTID_VIRTUAL_TIMER: u32 = 27;
const INTID_UART: u32 = 33;
/// The command task's interrupt priority (lower is more urgent; the CPU interface lets through
/// everything below 0xF0).
const PRIORITY_COMMAND: u8 = 0x80;

/// CNTVCT_EL0 at the reset vector, and ns per count.
static BOOT_COUNT: AtomicU64 = AtomicU64::new(0);
static NS_PER_COUNT: AtomicU64 = AtomicU64::new(16);

struct Ticks {
    /// The next deadline and the period, counter units.
    deadline: u64,
    period: u64,
}

static TICKS: Shared<Ticks> = Shared::new(Ticks {
    deadline: 0,
    period: 0,
});
static TICKING: AtomicBool = AtomicBool::new(false);

struct Pmu {
    last: u64,
    wraps: u64,
}

static PMU: Shared<Pmu> = Shared::new(Pmu { last: 0, wraps: 0 });

fn read_cntvct() -> u64 {
    let c: u64;
    // SAFETY: reads the virtual counter.
    unsafe { asm!("isb", "mrs {0}, cntvct_el0", out(reg) c, options(nomem, nostack)) };
    c
}

fn mmio_write(addr: usize, v: u32) {
    // SAFETY: a device register of the GIC or the UART (device memory in the MMU's map).
    unsafe { (addr as *mut u32).write_volatile(v) }
}

fn mmio_read(addr: usize) -> u32 {
    // SAFETY: as `mmio_write`.
    unsafe { (addr as *const u32).read_volatile() }
}

/// The clock's origin and rate, the PMU on INST_RETIRED, the GIC's distributor and CPU
/// interface on; `boot_count` is CNTVCT_EL0 at the reset vector.
pub fn init(boot_count: u64) {
    let frq: u64;
    // SAFETY: reads the counter frequency; PMU registers, accessible at EL1.
    unsafe {
        asm!("mrs {0}, cntfrq_el0", out(reg) frq, options(nomem, nostack));
        asm!(
            "msr pmevtyper0_el0, {ev}",
            "msr pmcntenset_el0, {one}",
            "msr pmcr_el0, {pmcr}",
            "isb",
            ev = in(reg) 0x08u64,
            one = in(reg) 1u64,
            pmcr = in(reg) 0b11u64, // E: enable; P: reset the event counters
            options(nostack),
        );
    }
    BOOT_COUNT.store(boot_count, Ordering::Relaxed);
    NS_PER_COUNT.store((1_000_000_000 / frq.max(1)).max(1), Ordering::Relaxed);
    mmio_write(GICD, 1);
    mmio_write(GICC + 0x004, 0xF0);
    mmio_write(GICC, 1);
    for id in [INTID_VIRTUAL_TIMER, INTID_UART] {
        let p = GICD + 0x400 + id as usize;
        // SAFETY: the priority byte of the interrupt (GICD_IPRIORITYR, byte-accessible).
        unsafe { (p as *mut u8).write_volatile(PRIORITY_COMMAND) };
    }
    // SPI 33 to CPU 0 (GICD_ITARGETSR, byte-accessible).
    // SAFETY: the target byte of the interrupt.
    unsafe { ((GICD + 0x800 + INTID_UART as usize) as *mut u8).write_volatile(1) };
}

/// `f` with IRQs masked, restored after.
pub fn critical<R>(f: impl FnOnce() -> R) -> R {
    let masked = crate::boot::interrupts_masked();
    crate::boot::disable_interrupts();
    let r = f();
    if !masked {
        crate::boot::enable_interrupts();
    }
    r
}

/// The image's clock: virtual ns (CNTVCT since QEMU started).
pub fn clock_ns() -> u64 {
    read_cntvct() * NS_PER_COUNT.load(Ordering::Relaxed)
}

/// Virtual time since the reset vector.
pub fn since_reset_ns() -> u64 {
    (read_cntvct() - BOOT_COUNT.load(Ordering::Relaxed)) * NS_PER_COUNT.load(Ordering::Relaxed)
}

/// Instructions retired since `init`.
pub fn instructions() -> u64 {
    PMU.with(|p| {
        let c: u64;
        // SAFETY: reads event counter 0.
        unsafe { asm!("isb", "mrs {0}, pmevcntr0_el0", out(reg) c, options(nomem, nostack)) };
        let c = c & 0xFFFF_FFFF;
        if c < p.last {
            p.wraps += 1;
        }
        p.last = c;
        (p.wraps << 32) | c
    })
}

fn set_compare(deadline: u64) {
    // SAFETY: the EL1 virtual timer: compare value, then enabled and unmasked.
    unsafe {
        asm!("msr cntv_cval_el0, {0}", "msr cntv_ctl_el0, {1}", "isb",
            in(reg) deadline, in(reg) 1u64, options(nomem, nostack))
    };
}

/// Start the command task's ticks: the first at the clock `first_ns`, then every `period_ns`
/// (multiples of 16 ns; a first deadline already past becomes one period from now). Returns
/// the first deadline, clock ns.
pub fn start_ticks(first_ns: u64, period_ns: u64) -> u64 {
    let ns = NS_PER_COUNT.load(Ordering::Relaxed);
    let period = (period_ns / ns).max(1);
    let first = TICKS.with(|t| {
        let now = read_cntvct();
        let asked = first_ns.div_ceil(ns);
        t.period = period;
        t.deadline = if asked > now { asked } else { now + period };
        TICKING.store(true, Ordering::Relaxed);
        set_compare(t.deadline);
        t.deadline
    });
    mmio_write(GICD + 0x100, 1 << INTID_VIRTUAL_TIMER);
    first * ns
}

/// No more command ticks.
pub fn stop_ticks() {
    TICKING.store(false, Ordering::Relaxed);
    // SAFETY: disables the virtual timer.
    unsafe { asm!("msr cntv_ctl_el0, {0}", "isb", in(reg) 0u64, options(nomem, nostack)) };
}

/// The IRQ: acknowledge, run the command task for the timer or the UART, end.
#[no_mangle]
pub extern "C" fn irq_dispatch() {
    let iar = mmio_read(GICC + 0x00C);
    match iar & 0x3FF {
        INTID_VIRTUAL_TIMER => {
            let deadline = TICKS.with(|t| {
                let d = t.deadline;
                t.deadline += t.period;
                set_compare(t.deadline);
                d
            });
            if TICKING.load(Ordering::Relaxed) {
                crate::command::on_tick(deadline * NS_PER_COUNT.load(Ordering::Relaxed));
            }
        }
        INTID_UART => {
            // Cleared first, then drained: QEMU's PL011 raises its receive interrupt when the
            // FIFO fills to its trigger level, so a clear after the drain could drop the
            // interrupt of bytes that came during it, and the link would stall.
            uart::clear_interrupt();
            while let Some(b) = uart::read_byte() {
                crate::command::on_rx(b);
            }
        }
        1023 => return,
        _ => {}
    }
    mmio_write(GICC + 0x010, iar);
}

/// Reset through PSCI.
pub fn reset() -> ! {
    system_reset()
}

/// The PL011 UART (0x0900_0000; `-serial` 0), its 16-byte FIFOs on.
pub mod uart {
    const BASE: usize = 0x0900_0000;
    const DR: usize = BASE;
    const FR: usize = BASE + 0x018;
    const IBRD: usize = BASE + 0x024;
    const FBRD: usize = BASE + 0x028;
    const LCR_H: usize = BASE + 0x02C;
    const CR: usize = BASE + 0x030;
    const IMSC: usize = BASE + 0x038;
    const ICR: usize = BASE + 0x044;
    const RXFE: u32 = 1 << 4;
    const TXFF: u32 = 1 << 5;
    const RXIM_RTIM: u32 = (1 << 4) | (1 << 6);

    /// 8 data bits, FIFOs on, transmit and receive on, no interrupt (the boot exchange polls).
    pub fn init() {
        super::mmio_write(CR, 0);
        super::mmio_write(IBRD, 1);
        super::mmio_write(FBRD, 0);
        super::mmio_write(LCR_H, (0b11 << 5) | (1 << 4));
        super::mmio_write(CR, (1 << 0) | (1 << 8) | (1 << 9));
    }

    /// The receive (and receive timeout) interrupt on, through the GIC.
    pub fn enable_rx_interrupt() {
        super::mmio_write(IMSC, RXIM_RTIM);
        super::mmio_write(super::GICD + 0x104, 1 << (super::INTID_UART - 32));
    }

    pub fn clear_interrupt() {
        super::mmio_write(ICR, RXIM_RTIM);
    }

    pub fn write(bytes: &[u8]) {
        for &b in bytes {
            while super::mmio_read(FR) & TXFF != 0 {}
            super::mmio_write(DR, u32::from(b));
        }
    }

    /// A received byte, if one is waiting.
    pub fn read_byte() -> Option<u8> {
        (super::mmio_read(FR) & RXFE == 0).then(|| super::mmio_read(DR) as u8)
    }
}
