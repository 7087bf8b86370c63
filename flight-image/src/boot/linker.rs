//! What the linker scripts (`flight-image/link/`) place, read from their symbols: the same
//! symbol names on both targets, so one reader for the Cortex-M7's and the Cortex-A53's start-up.

/// The stacks of the linker script: `(bottom, top)` of the thread stack (the M7's PSP, the
/// A53's SP_EL0) and of the interrupt stack (MSP, SP_EL1).
pub fn thread_stack() -> (usize, usize) {
    extern "C" {
        static __thread_stack_bottom: u8;
        static __thread_stack_top: u8;
    }
    // Only the symbols' addresses are taken.
    (
        core::ptr::addr_of!(__thread_stack_bottom) as usize,
        core::ptr::addr_of!(__thread_stack_top) as usize,
    )
}

pub fn irq_stack() -> (usize, usize) {
    extern "C" {
        static __irq_stack_bottom: u8;
        static __irq_stack_top: u8;
    }
    // Only the symbols' addresses are taken.
    (
        core::ptr::addr_of!(__irq_stack_bottom) as usize,
        core::ptr::addr_of!(__irq_stack_top) as usize,
    )
}

/// `.data` + `.bss` of the image, bytes.
pub fn static_bytes() -> u64 {
    extern "C" {
        static __sdata: u8;
        static __edata: u8;
        static __sbss: u8;
        static __ebss: u8;
    }
    // Only the symbols' addresses are taken.
    let (d0, d1, b0, b1) = (
        core::ptr::addr_of!(__sdata) as usize,
        core::ptr::addr_of!(__edata) as usize,
        core::ptr::addr_of!(__sbss) as usize,
        core::ptr::addr_of!(__ebss) as usize,
    );
    ((d1 - d0) + (b1 - b0)) as u64
}
