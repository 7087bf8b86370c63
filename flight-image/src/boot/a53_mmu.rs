//! The A53's address map: an identity map (virtual = physical) in one level-1 translation
//! table of 1 GiB blocks, and the MMU and the caches switched on (ARM DDI 0487, D8.2 "the
//! VMSAv8-64 translation table format", D8.5 "memory region attributes"; D13.2.113 SCTLR_EL1,
//! D13.2.131 TCR_EL1, D13.2.97 MAIR_EL1).
//!
//! | virtual = physical | what is there on QEMU `virt` | memory type |
//! |---|---|---|
//! | 0x0000_0000 - 0x3FFF_FFFF | flash, GIC (0x0800_0000), PL011 UART (0x0900_0000), virtio, PCIe windows | Device-nGnRE, never executed (PXN, UXN) |
//! | 0x4000_0000 - 0x7FFF_FFFF | the RAM (`-m 256M`: 0x4000_0000 - 0x4FFF_FFFF): code, data, stacks | Normal, inner and outer write-back, read- and write-allocate, inner shareable |
//! | 0x8000_0000 - 0xFFFF_FFFF | nothing | unmapped (a translation fault) |
//!
//! TCR_EL1: T0SZ = 32 (a 4 GiB space, so the walk starts at level 1 with four entries),
//! 4 KiB granule, table walks inner and outer write-back cacheable and inner shareable, EPD1
//! (no TTBR1 walks: nothing lives in the upper half), IPS = 32 bits. MAIR_EL1: attribute 0
//! Device-nGnRE (0x04), attribute 1 Normal write-back (0xFF). SCTLR_EL1: M (the MMU), C (data
//! and unified caches), I (instruction cache) set; A (alignment checking) cleared, so that
//! unaligned accesses to normal memory are allowed (the image is built without
//! `+strict-align`); the reset values of the other bits are kept.
//!
//! Before the MMU goes on: the TLBs and the instruction cache are invalidated (a real core
//! comes out of reset with them in an unknown state; QEMU models neither, but the sequence is
//! the architecture's). The data cache needs no invalidation here: nothing was cached while
//! it was off, and the loader wrote the image, this table included, to memory.
//!
//! For later work (NEON kernels): normal memory makes unaligned `ld1`/`ldr q` legal and
//! lets the data cache hold the controller's matrices; nothing else has to change here. A finer
//! map (4 KiB or 2 MiB pages, for example to make the code read-only or to guard the stacks)
//! needs a level-2 or level-3 table below the RAM's entry.

use core::arch::{asm, global_asm};

/// Block descriptor bits of the VMSAv8-64 level-1 format (D8.3.1).
mod desc {
    /// Bits 1:0 = 0b01: a block (1 GiB at level 1).
    pub const BLOCK: u64 = 0b01;
    /// AttrIndx (bits 4:2): the MAIR_EL1 attribute.
    pub const fn attr(index: u64) -> u64 {
        index << 2
    }
    /// SH (bits 9:8) = 0b11: inner shareable.
    pub const INNER_SHAREABLE: u64 = 0b11 << 8;
    /// AF (bit 10): the access flag set, so that the first access does not fault.
    pub const ACCESS_FLAG: u64 = 1 << 10;
    /// PXN (bit 53) and UXN (bit 54): never executed at EL1 or EL0.
    pub const NEVER_EXECUTE: u64 = (1 << 53) | (1 << 54);
}

/// MAIR_EL1 attribute indices.
const ATTR_DEVICE: u64 = 0;
const ATTR_NORMAL: u64 = 1;
/// Attribute 0: Device-nGnRE; attribute 1: Normal, inner and outer write-back non-transient,
/// read- and write-allocate.
const MAIR: u64 = 0x04 | (0xFF << 8);
/// T0SZ = 32, IRGN0 = ORGN0 = 0b01, SH0 = 0b11, TG0 = 0b00 (4 KiB), EPD1 = 1, IPS = 0b000.
const TCR: u64 = 32 | (0b01 << 8) | (0b01 << 10) | (0b11 << 12) | (1 << 23);
/// SCTLR_EL1.M, .C, .I.
const SCTLR_SET: u64 = (1 << 0) | (1 << 2) | (1 << 12);

const fn device_block(base: u64) -> u64 {
    base | desc::BLOCK | desc::attr(ATTR_DEVICE) | desc::ACCESS_FLAG | desc::NEVER_EXECUTE
}

const fn normal_block(base: u64) -> u64 {
    base | desc::BLOCK | desc::attr(ATTR_NORMAL) | desc::INNER_SHAREABLE | desc::ACCESS_FLAG
}

/// A level-1 table of four entries (bits 31:30 of the address), aligned to 64 bytes (a table
/// of fewer than eight entries must be).
#[repr(C, align(64))]
pub struct Level1Table(pub [u64; 4]);

/// The identity map of the module notes (read-only data: the walker only reads it).
#[no_mangle]
pub static TRANSLATION_TABLE: Level1Table =
    Level1Table([device_block(0), normal_block(0x4000_0000), 0, 0]);

global_asm!(
    r#"
    .section .text.boot, "ax"
    .global mmu_on
mmu_on:
    ldr x0, ={mair}
    msr mair_el1, x0
    ldr x0, ={tcr}
    msr tcr_el1, x0
    adrp x0, {table}
    add x0, x0, :lo12:{table}
    msr ttbr0_el1, x0
    dsb ish
    isb
    tlbi vmalle1
    ic iallu
    dsb nsh
    isb
    mrs x0, sctlr_el1
    ldr x1, ={set}
    orr x0, x0, x1
    bic x0, x0, #2
    msr sctlr_el1, x0
    isb
    ret
"#,
    mair = const MAIR,
    tcr = const TCR,
    set = const SCTLR_SET,
    table = sym TRANSLATION_TABLE,
);

/// Whether the MMU and both caches are on (SCTLR_EL1.M, .C, .I) and an unaligned load from
/// normal memory works (with the MMU off it would fault: the image then ends with status 3).
pub fn check() -> bool {
    let sctlr: u64;
    // SAFETY: reads SCTLR_EL1.
    unsafe { asm!("mrs {0}, sctlr_el1", out(reg) sctlr, options(nomem, nostack)) };
    let words = [0x0706_0504_0302_0100u64, 0x0F0E_0D0C_0B0A_0908];
    let v: u64;
    // SAFETY: an 8-byte load at offset 1 of a 16-byte array: inside it, unaligned.
    unsafe {
        asm!("ldur {0}, [{1}, #1]", out(reg) v, in(reg) words.as_ptr(), options(readonly, nostack))
    };
    sctlr & SCTLR_SET == SCTLR_SET && v == 0x0807_0605_0403_0201
}
