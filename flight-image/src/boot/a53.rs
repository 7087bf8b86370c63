//! Cortex-A53 start-up at EL1, shared by the images (`flight-replay`, `flight-pil`). QEMU's
//! `virt` machine enters an ELF's entry point at EL1 with the MMU and the caches off (ARM DDI
//! 0487, D1 "The AArch64 application level programmers' model", D8 "The AArch64 virtual memory
//! system architecture").
//!
//! `_start`, in order, all before any Rust code runs:
//! 1. Secondary cores (none on QEMU `virt` by default) park.
//! 2. Two stacks: SP_EL1 = `__irq_stack_top` (exception handlers), SP_EL0 =
//!    `__thread_stack_top` (the code the images run at EL1 with SPSel = 0), so that an
//!    interrupt's frame and its handler never sit on the stack of the code it interrupted.
//! 3. FP/SIMD on: CPACR_EL1.FPEN = 0b11 (D13.2.30).
//! 4. The vector table (`vectors`, VBAR_EL1).
//! 5. The MMU and the caches on (`mmu.rs`): an identity map, normal write-back cacheable
//!    memory for the RAM and Device-nGnRE for the peripherals. With the MMU off every data
//!    access is Device-nGnRnE, where an unaligned access faults whatever SCTLR_EL1.A says;
//!    the image is built without `+strict-align` (the workspace's `.cargo/config.toml`) and
//!    LLVM emits unaligned loads and stores (`ldr q`, `ldp` on packed data), so no Rust code
//!    may run before this step.
//! 6. `.bss` zeroed (with the caches on), then `flight_main` (the image's), with the virtual
//!    counter (CNTVCT_EL0) read at the reset vector as its argument.
//!
//! The vector table: an IRQ taken from the thread code (current EL with SP_EL0, offset 0x080)
//! saves the whole register file an interrupted function may hold live (x0-x18, x29, x30,
//! ELR_EL1, SPSR_EL1, FPCR, FPSR and all of q0-q31: AAPCS64 keeps only the low 64 bits of
//! v8-v15 across a call, so a handler's Rust code may clobber the high halves that
//! interrupted NEON code holds) on SP_EL1, calls `irq_dispatch` (every image defines it; one
//! that expects no interrupt ends the emulation) and returns. Every other entry ends the
//! emulation with status 3.

// Shared by two images, each of which uses a part of it.
#![allow(dead_code)]

use core::arch::{asm, global_asm};

#[path = "a53_mmu.rs"]
pub mod mmu;

global_asm!(
    r#"
    .section .text.boot, "ax"
    .global _start
_start:
    mrs x19, cntvct_el0
    mrs x0, mpidr_el1
    and x0, x0, #0xff
    cbnz x0, 9f
    ldr x0, =__irq_stack_top
    mov sp, x0
    ldr x0, =__thread_stack_top
    msr sp_el0, x0
    msr spsel, #0
    mov x0, #(3 << 20)
    msr cpacr_el1, x0
    isb
    adr x0, vectors
    msr vbar_el1, x0
    isb
    bl mmu_on
    ldr x0, =__sbss
    ldr x1, =__ebss
1:  cmp x0, x1
    b.hs 2f
    str xzr, [x0], #8
    b 1b
2:  mov x0, x19
    bl flight_main
9:  wfe
    b 9b

    .balign 0x800
vectors:
    /* current EL with SP_EL0: synchronous, IRQ, FIQ, SError */
    b fault
    .balign 0x80
    b irq_entry
    .balign 0x80
    .rept 14
    b fault
    .balign 0x80
    .endr

irq_entry:
    sub sp, sp, #720
    stp x0, x1, [sp, #0]
    stp x2, x3, [sp, #16]
    stp x4, x5, [sp, #32]
    stp x6, x7, [sp, #48]
    stp x8, x9, [sp, #64]
    stp x10, x11, [sp, #80]
    stp x12, x13, [sp, #96]
    stp x14, x15, [sp, #112]
    stp x16, x17, [sp, #128]
    stp x18, x29, [sp, #144]
    mrs x0, elr_el1
    stp x30, x0, [sp, #160]
    mrs x0, spsr_el1
    mrs x1, fpcr
    stp x0, x1, [sp, #176]
    mrs x0, fpsr
    str x0, [sp, #192]
    add x0, sp, #208
    stp q0, q1, [x0, #0]
    stp q2, q3, [x0, #32]
    stp q4, q5, [x0, #64]
    stp q6, q7, [x0, #96]
    stp q8, q9, [x0, #128]
    stp q10, q11, [x0, #160]
    stp q12, q13, [x0, #192]
    stp q14, q15, [x0, #224]
    stp q16, q17, [x0, #256]
    stp q18, q19, [x0, #288]
    stp q20, q21, [x0, #320]
    stp q22, q23, [x0, #352]
    stp q24, q25, [x0, #384]
    stp q26, q27, [x0, #416]
    stp q28, q29, [x0, #448]
    stp q30, q31, [x0, #480]
    bl irq_dispatch
    add x0, sp, #208
    ldp q0, q1, [x0, #0]
    ldp q2, q3, [x0, #32]
    ldp q4, q5, [x0, #64]
    ldp q6, q7, [x0, #96]
    ldp q8, q9, [x0, #128]
    ldp q10, q11, [x0, #160]
    ldp q12, q13, [x0, #192]
    ldp q14, q15, [x0, #224]
    ldp q16, q17, [x0, #256]
    ldp q18, q19, [x0, #288]
    ldp q20, q21, [x0, #320]
    ldp q22, q23, [x0, #352]
    ldp q24, q25, [x0, #384]
    ldp q26, q27, [x0, #416]
    ldp q28, q29, [x0, #448]
    ldp q30, q31, [x0, #480]
    ldr x0, [sp, #192]
    msr fpsr, x0
    ldp x0, x1, [sp, #176]
    msr spsr_el1, x0
    msr fpcr, x1
    ldp x30, x0, [sp, #160]
    msr elr_el1, x0
    ldp x18, x29, [sp, #144]
    ldp x16, x17, [sp, #128]
    ldp x14, x15, [sp, #112]
    ldp x12, x13, [sp, #96]
    ldp x10, x11, [sp, #80]
    ldp x8, x9, [sp, #64]
    ldp x6, x7, [sp, #48]
    ldp x4, x5, [sp, #32]
    ldp x2, x3, [sp, #16]
    ldp x0, x1, [sp, #0]
    add sp, sp, #720
    eret

    .global fault
fault:
    ldr x0, =__irq_stack_top
    mov sp, x0
    sub sp, sp, #16
    ldr x0, =0x20026
    str x0, [sp]
    mov x0, #3
    str x0, [sp, #8]
    mov x1, sp
    mov w0, #0x20
    hlt #0xf000
    b .
"#
);

/// Semihosting trap: operation in w0, parameter block in x1, result in x0.
///
/// # Safety
/// `arg` is a parameter block valid for `op`.
pub unsafe fn trap(op: usize, arg: usize) -> usize {
    let r;
    // SAFETY: the caller's contract; HLT 0xF000 is the AArch64 semihosting call.
    unsafe { asm!("hlt #0xf000", inout("x0") op => r, in("x1") arg, options(nostack)) };
    r
}

/// `n` iterations of a two-instruction loop.
pub fn spin(n: u64) {
    // SAFETY: a register-only loop.
    unsafe { asm!("1: subs {0}, {0}, #1", "b.ne 1b", inout(reg) n => _, options(nomem, nostack)) };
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

/// Interrupts on (DAIF.I cleared) and off.
pub fn enable_interrupts() {
    // SAFETY: the images' handlers are set up before this is called.
    unsafe { asm!("msr daifclr, #2", options(nomem, nostack)) };
}

pub fn disable_interrupts() {
    // SAFETY: masks IRQs.
    unsafe { asm!("msr daifset, #2", options(nomem, nostack)) };
}

/// Whether IRQs are masked (DAIF.I).
pub fn interrupts_masked() -> bool {
    let daif: u64;
    // SAFETY: reads DAIF.
    unsafe { asm!("mrs {0}, daif", out(reg) daif, options(nomem, nostack)) };
    daif & (1 << 7) != 0
}

pub fn wait_for_interrupt() {
    // SAFETY: sleeps until an interrupt is pending.
    unsafe { asm!("wfi", options(nomem, nostack)) };
}

/// PSCI SYSTEM_RESET (ARM DEN 0022, function 0x84000009), by HVC: QEMU `virt` implements
/// PSCI for an image it boots at EL1, resets the machine and enters `_start` again.
pub fn system_reset() -> ! {
    // SAFETY: the PSCI call does not return.
    unsafe { asm!("hvc #0", in("x0") 0x8400_0009u64, options(nostack)) };
    loop {
        wait_for_interrupt();
    }
}
