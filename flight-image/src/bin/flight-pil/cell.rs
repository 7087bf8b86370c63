//! State shared between the image's two contexts on its one core: the thread (the gain task)
//! and the interrupt handlers (the command task; all of them at one priority, so they never
//! preempt each other).

use core::cell::UnsafeCell;

/// A static owned by one context: the command task's state is touched only by its handlers
/// once interrupts are on, and by the thread before that (arming, interrupts off).
pub struct Local<T>(UnsafeCell<T>);

// SAFETY: every access goes through `Local::get`, whose contract is that only one context
// uses the value (on one core: no two references are live at once).
unsafe impl<T> Sync for Local<T> {}

impl<T> Local<T> {
    pub const fn new(v: T) -> Self {
        Local(UnsafeCell::new(v))
    }

    /// # Safety
    /// Only the value's one context calls this, and never while a reference it returned
    /// earlier is still in use.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn get(&self) -> &mut T {
        // SAFETY: the caller's contract.
        unsafe { &mut *self.0.get() }
    }
}

/// A value the two contexts share, read and written only with interrupts masked (a critical
/// section of a few dozen instructions: the snapshot of a state, the report of a gain solve).
pub struct Shared<T>(UnsafeCell<T>);

// SAFETY: every access goes through `Shared::with`, which masks interrupts on the one core
// (the handler cannot run in the middle) or is called from a handler (the thread cannot run).
unsafe impl<T> Sync for Shared<T> {}

impl<T> Shared<T> {
    pub const fn new(v: T) -> Self {
        Shared(UnsafeCell::new(v))
    }

    /// `f` on the value, with interrupts masked (from the thread) or from a handler.
    pub fn with<R>(&self, f: impl FnOnce(&mut T) -> R) -> R {
        crate::platform::critical(|| {
            // SAFETY: interrupts are masked or this is a handler: no other access runs.
            f(unsafe { &mut *self.0.get() })
        })
    }
}
