//! Cortex-M7 start-up and core peripherals, shared by the images (`flight-replay`,
//! `flight-pil`; ARMv7-M Architecture Reference Manual, ARM DDI 0403E: B1.5 the exception
//! model, B3.2 the System Control Block, B3.3 SysTick, B3.4 the NVIC).
//!
//! - The vector table: the initial main stack pointer (the interrupt stack, `__irq_stack_top`
//!   of `link/cortex-m7.ld`), the reset handler, the system exceptions, then the 32 external
//!   interrupts of the AN500. Every image defines `SysTick` and `Uart0Rx` (IRQ 0, the receive
//!   interrupt of the CMSDK UART 0) as `extern "C"` functions (one it does not expect ends the
//!   emulation); every other entry is `fault`.
//! - Reset: SysTick counting (full range, processor clock, no exception), the FPU on (CPACR
//!   CP10/CP11 full access, B3.2.20), thread mode on the process
//!   stack (PSP = `__thread_stack_top`, CONTROL.SPSEL = 1, B1.4.4) so that an interrupt's frame
//!   and its handler never sit on the stack of the code it interrupted, `.data` copied, `.bss`
//!   zeroed, then `flight_main` (the image's).
//! - A fault ends the emulation with status 3. Semihosting cannot run at HardFault priority
//!   (QEMU would report a lockup), so the handler returns into thread mode at `fault_exit`, by
//!   the stacked return address and xPSR.

// Shared by two images, each of which uses a part of it.
#![allow(dead_code)]

use core::arch::{asm, global_asm};

global_asm!(
    r#"
    .section .vector_table, "a"
    .global __vectors
__vectors:
    .word __irq_stack_top
    .word reset
    .rept 13
    .word fault
    .endr
    .word SysTick
    .word Uart0Rx
    .rept 31
    .word fault
    .endr

    .section .text.reset, "ax"
    .thumb
    .thumb_func
    .global reset
reset:
    /* SysTick from here on, full range, on the processor clock, no exception yet: an image
     * may keep its clock from the reset vector (flight-pil's m7.rs). */
    ldr r0, =0xE000E010
    ldr r1, =0x00FFFFFF
    str r1, [r0, #4]
    movs r1, #0
    str r1, [r0, #8]
    movs r1, #5
    str r1, [r0]
    ldr r0, =0xE000ED88
    ldr r1, [r0]
    orr r1, r1, #(0xF << 20)
    str r1, [r0]
    dsb
    isb
    ldr r0, =__thread_stack_top
    msr psp, r0
    movs r0, #2
    msr control, r0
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
4:  bl flight_main
    b .

    .thumb_func
    .global fault
fault:
    ldr r0, =fault_exit
    bic r0, r0, #1
    tst lr, #4
    ite eq
    mrseq r1, msp
    mrsne r1, psp
    str r0, [r1, #24]
    ldr r0, =0x01000000
    str r0, [r1, #28]
    bx lr

    .thumb_func
fault_exit:
    ldr r0, =__irq_stack_top
    msr msp, r0
    movs r0, #0
    msr control, r0
    isb
    ldr sp, =__irq_stack_top
    sub sp, sp, #8
    ldr r0, =0x20026
    str r0, [sp]
    movs r0, #3
    str r0, [sp, #4]
    mov r1, sp
    movs r0, #0x20
    bkpt 0xab
    b .

"#
);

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

#[path = "linker.rs"]
mod linker;
#[allow(unused_imports)] // each image takes what it reads (the replay: the thread stack only)
pub use linker::{irq_stack, static_bytes, thread_stack};

/// The System Control Block and SysTick registers used here (B3.2.2, B3.3.2).
pub mod scb {
    /// Interrupt Control and State: PENDSTSET (bit 26), a SysTick exception pending.
    pub const ICSR: *mut u32 = 0xE000_ED04 as *mut u32;
    pub const PENDSTSET: u32 = 1 << 26;
    /// Application Interrupt and Reset Control: SYSRESETREQ with the key.
    pub const AIRCR: *mut u32 = 0xE000_ED0C as *mut u32;
    /// System Handler Priority 3: SysTick's priority in bits 31:24.
    pub const SHPR3: *mut u32 = 0xE000_ED20 as *mut u32;
    pub const SYST_CSR: *mut u32 = 0xE000_E010 as *mut u32;
    pub const SYST_RVR: *mut u32 = 0xE000_E014 as *mut u32;
    pub const SYST_CVR: *mut u32 = 0xE000_E018 as *mut u32;
    /// NVIC: interrupt set-enable 0 (IRQs 0-31), priorities (one byte per IRQ).
    pub const NVIC_ISER0: *mut u32 = 0xE000_E100 as *mut u32;
    pub const NVIC_IPR: *mut u8 = 0xE000_E400 as *mut u8;
}

/// Request a system reset (AIRCR.SYSRESETREQ, B3.2.6): QEMU resets the machine and enters the
/// reset handler again.
pub fn system_reset() -> ! {
    // SAFETY: a write of the reset request with its key.
    unsafe {
        asm!("dsb");
        scb::AIRCR.write_volatile(0x05FA_0004);
        asm!("dsb");
    }
    loop {
        // SAFETY: waits for the reset.
        unsafe { asm!("wfi") };
    }
}

/// Interrupts on (PRIMASK cleared) and off.
pub fn enable_interrupts() {
    // SAFETY: the images' handlers are set up before this is called.
    unsafe { asm!("cpsie i", options(nomem, nostack)) };
}

pub fn wait_for_interrupt() {
    // SAFETY: sleeps until an interrupt is pending.
    unsafe { asm!("wfi", options(nomem, nostack)) };
}
