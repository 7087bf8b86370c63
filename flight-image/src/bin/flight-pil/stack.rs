//! Stack use by painting: the top [`SPAN`] bytes of each stack (the thread's below the boot
//! frame, the interrupt stack's whole span) are filled with a pattern at boot; the deepest
//! word no longer holding it is the high-water mark. The linker script's stacks are far
//! larger (`link/`), and a mark of the whole span means at least that much.

use crate::boot;

const PAINT: u32 = 0x5AA5_C33C;
/// Bytes painted at the top of each stack: eight times the 8 KB budget.
const SPAN: usize = 64 * 1024;

struct Painted {
    thread: (usize, usize),
    irq: (usize, usize),
}

static PAINTED: crate::cell::Local<Painted> = crate::cell::Local::new(Painted {
    thread: (0, 0),
    irq: (0, 0),
});

fn fill(from: usize, to: usize) {
    let mut p = from & !3;
    while p + 4 <= to {
        // SAFETY: [from, to) is an unused part of a stack region of the linker script.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
}

/// Paint both stacks (boot, interrupts off).
#[inline(never)]
pub fn paint() {
    let (_, thread_top) = boot::thread_stack();
    let (_, irq_top) = boot::irq_stack();
    let below = (boot::stack_pointer() - 256) & !3;
    fill(thread_top - SPAN, below);
    fill(irq_top - SPAN, irq_top);
    // SAFETY: boot, interrupts off: the only access.
    unsafe {
        *PAINTED.get() = Painted {
            thread: (thread_top - SPAN, thread_top),
            irq: (irq_top - SPAN, irq_top),
        }
    };
}

/// Paint the thread stack again below the current frame: the high-water mark from now on.
#[inline(never)]
pub fn repaint_thread() {
    // SAFETY: the thread, interrupts off: the only access.
    let (bottom, _) = unsafe { PAINTED.get() }.thread;
    fill(bottom, (boot::stack_pointer() - 256) & !3);
}

fn high_water((bottom, top): (usize, usize)) -> u64 {
    let mut p = bottom;
    // SAFETY: reads of the painted span, as plain words.
    while p < top && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    (top - p) as u64
}

/// The thread stack's high-water mark, bytes from its top (the boot frames included).
pub fn thread_high_water() -> u64 {
    // SAFETY: read by the thread; written only at boot.
    high_water(unsafe { PAINTED.get() }.thread)
}

/// The interrupt stack's high-water mark, bytes from its top.
pub fn irq_high_water() -> u64 {
    // SAFETY: as `thread_high_water`.
    high_water(unsafe { PAINTED.get() }.irq)
}

/// Bytes painted on the thread and the interrupt stack.
pub fn painted() -> (u64, u64) {
    // SAFETY: as `thread_high_water`.
    let p = unsafe { PAINTED.get() };
    ((p.thread.1 - p.thread.0) as u64, (p.irq.1 - p.irq.0) as u64)
}
