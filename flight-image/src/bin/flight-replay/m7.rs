//! Cortex-M7 start-up (ARMv7-M Architecture Reference Manual, B1.5 "exception model"):
//! the vector table's first two words are the initial stack pointer and the reset handler. The
//! reset handler enables the FPU (CP10, CP11 full access in CPACR, B3.2.20), copies `.data`,
//! zeroes `.bss` and enters `replay_main`. Every other exception ends the emulation with
//! status 3 (from thread mode: the handler returns into the exit call). SysTick (B3.3)
//! counts the processor clock; its wrap interrupt extends the 24-bit counter.

use core::arch::{asm, global_asm};
use core::sync::atomic::{AtomicU32, Ordering};
use flight_image::replay::COUNTER_SYSTICK;

pub const COUNTER: u32 = COUNTER_SYSTICK;

global_asm!(
    r#"
    .section .vector_table, "a"
    .global __vectors
__vectors:
    .word __stack_top
    .word reset
    .rept 13
    .word fault
    .endr
    .word systick
    .rept 16
    .word fault
    .endr

    .section .text.reset, "ax"
    .thumb
    .thumb_func
    .global reset
reset:
    ldr r0, =0xE000ED88
    ldr r1, [r0]
    orr r1, r1, #(0xF << 20)
    str r1, [r0]
    dsb
    isb
    ldr r0, =__sdata
    ldr r1, =__edata
    ldr r2, =__sidata
1:  cmp r0, r1
    bhs 2f
    ldr r3, [r2], #4
    str r3, [r0], #4
    b 1b
2:  ldr r0, =__sbss
    ldr r1, =__ebss
    movs r2, #0
3:  cmp r0, r1
    bhs 4f
    str r2, [r0], #4
    b 3b
4:  bl replay_main
    b .

    .thumb_func
fault:
    /* Semihosting cannot run at HardFault priority (QEMU would report a lockup): return to
     * thread mode at fault_exit, by the stacked return address (frame offset 24) and xPSR. */
    ldr r0, =fault_exit
    bic r0, r0, #1
    str r0, [sp, #24]
    ldr r0, =0x01000000
    str r0, [sp, #28]
    bx lr

    .thumb_func
fault_exit:
    ldr sp, =__stack_top
    sub sp, sp, #8
    ldr r0, =0x20026
    str r0, [sp]
    movs r0, #3
    str r0, [sp, #4]
    mov r1, sp
    movs r0, #0x20
    bkpt 0xab
    b .

    .thumb_func
systick:
    ldr r0, ={wraps}
    ldr r1, [r0]
    adds r1, r1, #1
    str r1, [r0]
    bx lr
"#,
    wraps = sym WRAPS,
);

/// SysTick wraps since `counter_start` (written by the SysTick handler only).
static WRAPS: AtomicU32 = AtomicU32::new(0);

const SYST_CSR: *mut u32 = 0xE000_E010 as *mut u32;
const SYST_RVR: *mut u32 = 0xE000_E014 as *mut u32;
const SYST_CVR: *mut u32 = 0xE000_E018 as *mut u32;
const RELOAD: u32 = 0x00FF_FFFF;

/// Semihosting trap: operation in r0, parameter block in r1, result in r0.
///
/// # Safety
/// `arg` is a parameter block valid for `op`.
pub unsafe fn trap(op: usize, arg: usize) -> usize {
    let r;
    // SAFETY: the caller's contract; BKPT 0xAB is the M-profile semihosting call.
    unsafe { asm!("bkpt 0xab", inout("r0") op => r, in("r1") arg, options(nostack)) };
    r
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

/// `n` iterations of a two-instruction loop.
pub fn spin(n: u64) {
    // SAFETY: a register-only loop.
    unsafe {
        asm!("1: subs {0}, {0}, #1", "bne 1b", inout(reg) n as u32 => _, options(nomem, nostack))
    };
}

pub fn stack_pointer() -> usize {
    let sp: usize;
    // SAFETY: reads sp.
    unsafe { asm!("mov {0}, sp", out(reg) sp, options(nomem, nostack)) };
    sp
}

pub fn stack_bottom() -> usize {
    extern "C" {
        static __stack_bottom: u8;
    }
    // Only the symbol's address is taken.
    core::ptr::addr_of!(__stack_bottom) as usize
}
