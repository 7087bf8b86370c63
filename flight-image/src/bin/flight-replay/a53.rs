//! Cortex-A53 start-up at EL1 (QEMU `virt` enters an ELF's entry point at EL1 with the MMU
//! off; ARM DDI 0487, D1 "The AArch64 application level programmers' model"): set the stack,
//! enable FP/SIMD (CPACR_EL1.FPEN = 0b11, D13.2.30) before any Rust code runs, install a vector
//! table whose every entry ends the emulation with status 3, zero `.bss` and enter
//! `replay_main`. Instructions are counted by the PMU's event 0x08, INST_RETIRED (D11), which
//! QEMU implements exactly under `-icount`.

use core::arch::{asm, global_asm};
use core::sync::atomic::{AtomicU64, Ordering};
use flight_image::replay::COUNTER_PMU_INST_RETIRED;

pub const COUNTER: u32 = COUNTER_PMU_INST_RETIRED;

global_asm!(
    r#"
    .section .text.boot, "ax"
    .global _start
_start:
    mrs x0, mpidr_el1
    and x0, x0, #0xff
    cbnz x0, 9f
    ldr x0, =__stack_top
    mov sp, x0
    mov x0, #(3 << 20)
    msr cpacr_el1, x0
    isb
    adr x0, vectors
    msr vbar_el1, x0
    isb
    ldr x0, =__sbss
    ldr x1, =__ebss
1:  cmp x0, x1
    b.hs 2f
    str xzr, [x0], #8
    b 1b
2:  bl replay_main
9:  wfe
    b 9b

    .balign 0x800
vectors:
    .rept 16
    b fault
    .balign 0x80
    .endr

fault:
    ldr x0, =__stack_top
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

pub fn stack_bottom() -> usize {
    extern "C" {
        static __stack_bottom: u8;
    }
    // Only the symbol's address is taken.
    core::ptr::addr_of!(__stack_bottom) as usize
}
