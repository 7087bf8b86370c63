//! The hand-over of the newest checked state from the command task (fast, every tick) to the
//! gain task (slow, background), the other direction of [`crate::control::handover`]: one slot
//! of the same 32-bit atomic words behind the same seqlock ([`SeqLock`]; Boehm, MSPC 2012,
//! section 5; the argument is in that module's notes), no locks, no allocation, no `unsafe`.
//!
//! The command task checks the state it receives ([`crate::control::state::State::check`]) and
//! writes the checked state; the gain task reads a [`Snapshot`], which it solves without a check
//! of its own. The proof survives the copy: every word in the slot was written from a checked
//! state, and the sequence check hands out only copies of one write. The writer never waits;
//! the reader retries [`READ_ATTEMPTS`] times while a write is in progress and otherwise tries
//! again on its next round (on one core the command task preempts the gain task, so it is
//! always the gain task that waits).

use crate::control::gain::Stamp;
use crate::control::handover::{load64, store64, word64, SeqLock, Word64, READ_ATTEMPTS};
use crate::control::state::{CheckedState, Snapshot, State};
use core::sync::atomic::{AtomicBool, Ordering};

/// The slot: the words of one checked state and its stamp, behind their [`SeqLock`].
pub struct StateHandover<const N: usize> {
    lock: SeqLock,
    tick: Word64,
    t: Word64,
    q: [Word64; N],
    qd: [Word64; N],
    /// A [`StateWriter`] exists.
    writer: AtomicBool,
}

impl<const N: usize> StateHandover<N> {
    pub fn new() -> Self {
        StateHandover {
            lock: SeqLock::new(),
            tick: word64(),
            t: word64(),
            q: core::array::from_fn(|_| word64()),
            qd: core::array::from_fn(|_| word64()),
            writer: AtomicBool::new(false),
        }
    }

    /// The one writer (the command task), or `None` while another [`StateWriter`] exists.
    pub fn writer(&self) -> Option<StateWriter<'_, N>> {
        self.writer
            .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
            .ok()
            .map(|_| StateWriter { handover: self })
    }

    /// The newest state, if one was written and a copy came out whole within [`READ_ATTEMPTS`]
    /// (kept only when the sequence was even and unchanged across the copy).
    pub fn read(&self) -> Option<Snapshot<N>> {
        for _ in 0..READ_ATTEMPTS {
            let copy = self.lock.try_read(|| {
                let at = Stamp {
                    tick: load64(&self.tick),
                    t: f64::from_bits(load64(&self.t)),
                };
                let mut state = State::<N>::ZERO;
                for (v, w) in state.q.iter_mut().zip(&self.q) {
                    *v = f64::from_bits(load64(w));
                }
                for (v, w) in state.qd.iter_mut().zip(&self.qd) {
                    *v = f64::from_bits(load64(w));
                }
                Snapshot::from_parts(at, state)
            });
            if copy.is_some() {
                return copy;
            }
            core::hint::spin_loop();
        }
        None
    }
}

impl<const N: usize> Default for StateHandover<N> {
    fn default() -> Self {
        Self::new()
    }
}

/// The single writer of a [`StateHandover`] (the command task).
pub struct StateWriter<'a, const N: usize> {
    handover: &'a StateHandover<N>,
}

impl<const N: usize> StateWriter<'_, N> {
    /// Make `state` the newest (one [`SeqLock::write`] round).
    pub fn write(&mut self, state: CheckedState<'_, N>) {
        let h = self.handover;
        let (at, x) = (state.at(), state.state());
        h.lock.write(|| {
            store64(&h.tick, at.tick);
            store64(&h.t, at.t.to_bits());
            for (v, w) in x.q.iter().zip(&h.q) {
                store64(w, v.to_bits());
            }
            for (v, w) in x.qd.iter().zip(&h.qd) {
                store64(w, v.to_bits());
            }
        });
    }
}

impl<const N: usize> Drop for StateWriter<'_, N> {
    fn drop(&mut self) {
        self.handover.writer.store(false, Ordering::Release);
    }
}
