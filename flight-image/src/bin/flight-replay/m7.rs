//! The replay's instruction counter on the Cortex-M7: SysTick (ARMv7-M ARM B3.3) on the
//! processor clock, its wrap interrupt extending the 24-bit counter. Start-up is
//! `src/boot/m7.rs`.

use crate::boot::scb::{SYST_CSR, SYST_CVR, SYST_RVR};
use core::sync::atomic::{AtomicU32, Ordering};
use flight_image::replay::COUNTER_SYSTICK;

pub const COUNTER: u32 = COUNTER_SYSTICK;

/// SysTick wraps since `counter_start` (written by the SysTick handler only).
static WRAPS: AtomicU32 = AtomicU32::new(0);

const RELOAD: u32 = 0x00FF_FFFF;

/// Nothing to check on the M7.
pub fn check_start_up() -> Result<(), &'static [u8]> {
    Ok(())
}

/// The SysTick exception: one more wrap of the counter.
#[no_mangle]
pub extern "C" fn SysTick() {
    WRAPS.store(WRAPS.load(Ordering::Relaxed) + 1, Ordering::Relaxed);
}

/// Start SysTick on the processor clock, full 24-bit range, wrap interrupt on.
pub fn counter_start() {
    // SAFETY: the SysTick registers of the System Control Space.
    unsafe {
        SYST_RVR.write_volatile(RELOAD);
        SYST_CVR.write_volatile(0);
        SYST_CSR.write_volatile(0b111);
        // The first reload (CVR = 0 until the first tick) comes before any count is taken.
        while SYST_CVR.read_volatile() == 0 {}
    }
}

/// SysTick ticks since `counter_start` (wraps included).
pub fn count() -> u64 {
    loop {
        let w0 = WRAPS.load(Ordering::SeqCst);
        // SAFETY: a read of the SysTick current-value register.
        let cvr = unsafe { SYST_CVR.read_volatile() };
        if WRAPS.load(Ordering::SeqCst) == w0 {
            return u64::from(w0) * u64::from(RELOAD + 1) + u64::from(RELOAD - cvr);
        }
    }
}

/// The replay expects no UART interrupt.
#[no_mangle]
pub extern "C" fn Uart0Rx() {
    crate::semihosting::exit(3)
}
