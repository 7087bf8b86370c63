//! The replay's instruction counter on the Cortex-A53: the PMU's event 0x08, INST_RETIRED (ARM
//! DDI 0487, D11), which QEMU implements exactly under `-icount`. Start-up is `src/boot/a53.rs`.

use crate::boot;
use core::arch::asm;
use core::sync::atomic::{AtomicU64, Ordering};
use flight_image::replay::COUNTER_PMU_INST_RETIRED;

pub const COUNTER: u32 = COUNTER_PMU_INST_RETIRED;

/// The MMU and the caches are on (the image is built without `+strict-align`).
pub fn check_start_up() -> Result<(), &'static [u8]> {
    if boot::mmu::check() {
        Ok(())
    } else {
        Err(b"flight-replay: the MMU or the caches are off\n\0")
    }
}

/// Enable the PMU with event counter 0 on INST_RETIRED (EL1 and EL0).
pub fn counter_start() {
    // SAFETY: PMU system registers, accessible at EL1.
    unsafe {
        asm!(
            "msr pmevtyper0_el0, {ev}",
            "msr pmcntenset_el0, {one}",
            "msr pmcr_el0, {pmcr}",
            "isb",
            ev = in(reg) 0x08u64,
            one = in(reg) 1u64,
            pmcr = in(reg) 0b11u64, // E: enable; P: reset the event counters
            options(nostack),
        )
    };
}

/// The last reading of the 32-bit event counter and the wraps seen (one thread only: plain
/// loads and stores).
static LAST: AtomicU64 = AtomicU64::new(0);
static WRAPS: AtomicU64 = AtomicU64::new(0);

/// Instructions retired since `counter_start`, the 32-bit counter extended in software: a
/// reading below the previous one is a wrap (readings are far less than 2^32 instructions
/// apart: one step is some 10^7).
pub fn count() -> u64 {
    let c: u64;
    // SAFETY: reads event counter 0.
    unsafe { asm!("isb", "mrs {0}, pmevcntr0_el0", out(reg) c, options(nomem, nostack)) };
    let c = c & 0xFFFF_FFFF;
    if c < LAST.load(Ordering::Relaxed) {
        WRAPS.store(WRAPS.load(Ordering::Relaxed) + 1, Ordering::Relaxed);
    }
    LAST.store(c, Ordering::Relaxed);
    (WRAPS.load(Ordering::Relaxed) << 32) | c
}

/// The replay expects no interrupt.
#[no_mangle]
pub extern "C" fn irq_dispatch() {
    crate::semihosting::exit(3)
}
