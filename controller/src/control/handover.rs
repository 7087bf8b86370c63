//! The hand-over of gains from the gain task (slow, background) to the command task (fast,
//! every tick): a seqlock double buffer on `core::sync::atomic`, no locks, no allocation, no
//! `unsafe` (Boehm, "Can seqlocks get along with programming language memory models?", MSPC
//! 2012, section 5: relaxed data words bracketed by a release fence after the odd sequence
//! store and an acquire fence before the second sequence load).
//!
//! Two slots of `AtomicU32` word pairs (f64 entries as bits), each with its own sequence
//! counter.
//! The single writer fills the slot that does not hold the newest gain, then publishes its
//! serial; the reader copies the newest slot and keeps the copy only when the slot's sequence
//! was even and unchanged across the copy. The command never waits: a copy is a few thousand
//! relaxed loads, and a reader that meets a slot being rewritten retries a bounded number of
//! times and otherwise keeps the gain it already holds.
//!
//! Why no torn gain is ever accepted (writer W, reader R, one slot, sequence s even before W's
//! round): W stores s + 1 (relaxed), fences (release), stores the words (relaxed), stores
//! s + 2 (release). R loads s1 (acquire), loads the words (relaxed), fences (acquire), loads s2
//! (relaxed), accepts when s1 = s2 is even.
//! - If R read any word stored by a round that started after the round R's s1 came from, that
//!   store follows W's release fence, so W's fence synchronizes with R's acquire fence: W's odd
//!   store happens before R's s2 load, and s2 >= s1 + 1: rejected.
//! - Otherwise every word R read was stored by the round that ended with the store of s1 (or
//!   earlier, impossible: R's acquire load of s1 synchronizes with that release store, so R
//!   sees at least that round's words). Accepted copies are therefore one round's words.
//!
//! This holds on one core (the command preempts the solver mid-round: the round is in the other
//! slot, the newest slot is untouched) and on two (the writer can reach the reader's slot only
//! after completing a whole other round, which the sequence check detects). A single writer is
//! enforced by [`GainHandover::publisher`]: at most one [`GainPublisher`] exists at a time.
//!
//! The protocol itself is [`SeqLock`], apart from what it protects: the gain slots here and the
//! state slot of [`crate::control::state_handover`], so that the fences and sequence checks are
//! written once.

use crate::control::compensation::Compensated;
use crate::control::gain::{Gain, Stamp};
use crate::control::health::{GainAge, Mode};
use core::sync::atomic::{fence, AtomicBool, AtomicU32, Ordering};

/// A reader's attempts before it keeps the gain it holds. A writer must complete a whole
/// publication into the other slot and start the next one into this slot to spoil an attempt,
/// so a second attempt already fails only under a reader stalled for two publications.
pub const READ_ATTEMPTS: usize = 4;

/// A 64-bit value as two 32-bit atomic words (32-bit atomics exist on every target the
/// controller builds for, the Cortex-M4F included; 64-bit ones do not). A seqlock needs no
/// atomicity across words: the sequence check rejects mixed copies.
pub type Word64 = [AtomicU32; 2];

/// A zero [`Word64`].
pub const fn word64() -> Word64 {
    [AtomicU32::new(0), AtomicU32::new(0)]
}

// Inlined across the crate boundary (the slot's generic code is compiled in the caller's
// crate): as calls, a gain's copy cost the Cortex-M7's command task 24 k instructions.
/// Relaxed store of `v` into `w` (inside a [`SeqLock::write`] round).
#[inline]
pub fn store64(w: &Word64, v: u64) {
    w[0].store(v as u32, Ordering::Relaxed);
    w[1].store((v >> 32) as u32, Ordering::Relaxed);
}

/// Relaxed load of `w` (inside a [`SeqLock::try_read`] attempt).
#[inline]
pub fn load64(w: &Word64) -> u64 {
    u64::from(w[0].load(Ordering::Relaxed)) | (u64::from(w[1].load(Ordering::Relaxed)) << 32)
}

/// The sequence counter of one seqlock slot and the two halves of the protocol of the module
/// notes: the single writer's round and one reader attempt. The words it protects are the
/// caller's, stored and loaded relaxed (with [`store64`], [`load64`]) inside the closures. The
/// counter is odd while a round is in progress and 0 only before the first round (it skips 0
/// when it wraps, after 2^31 rounds); a reader would be fooled only by exactly that many
/// rounds within one copy.
pub struct SeqLock(AtomicU32);

impl SeqLock {
    /// A lock no round was written through yet.
    pub const fn new() -> Self {
        SeqLock(AtomicU32::new(0))
    }

    /// The single writer's round: odd sequence, release fence, `store` (the words, relaxed),
    /// even sequence (release).
    pub fn write(&self, store: impl FnOnce()) {
        let s = self.0.load(Ordering::Relaxed);
        self.0.store(s.wrapping_add(1), Ordering::Relaxed);
        fence(Ordering::Release);
        store();
        let done = match s.wrapping_add(2) {
            0 => 2,
            n => n,
        };
        self.0.store(done, Ordering::Release);
    }

    /// One reader attempt: `load` (the words, relaxed) between the two sequence loads. `None`
    /// when no round was ever written, or one was in progress or overlapped the copy; then what
    /// `load` wrote is scratch.
    pub fn try_read<R>(&self, load: impl FnOnce() -> R) -> Option<R> {
        let s1 = self.0.load(Ordering::Acquire);
        if s1 == 0 || s1 & 1 == 1 {
            return None;
        }
        let r = load();
        fence(Ordering::Acquire);
        (self.0.load(Ordering::Relaxed) == s1).then_some(r)
    }
}

impl Default for SeqLock {
    fn default() -> Self {
        Self::new()
    }
}

/// One slot: the words of a [`Gain`] behind their [`SeqLock`].
struct Slot<const N: usize, const NX: usize> {
    seq: SeqLock,
    serial: Word64,
    tick: Word64,
    t: Word64,
    lead_ticks: Word64,
    lead_s: Word64,
    horizon_end: Word64,
    mode: AtomicU32,
    compensation: AtomicU32,
    /// X by columns (column-major like nalgebra): `x[j][i]` = X(i, j).
    x: [[Word64; N]; NX],
    x_ref: [Word64; NX],
}

impl<const N: usize, const NX: usize> Slot<N, NX> {
    const fn new() -> Self {
        Slot {
            seq: SeqLock::new(),
            serial: word64(),
            tick: word64(),
            t: word64(),
            lead_ticks: word64(),
            lead_s: word64(),
            horizon_end: word64(),
            mode: AtomicU32::new(0),
            compensation: AtomicU32::new(0),
            x: [const { [const { word64() }; N] }; NX],
            x_ref: [const { word64() }; NX],
        }
    }

    /// Store `g` with `serial` (the single writer only).
    fn write(&self, g: &Gain<N, NX>, serial: u64) {
        self.seq.write(|| {
            store64(&self.serial, serial);
            store64(&self.tick, g.state.tick);
            store64(&self.t, g.state.t.to_bits());
            store64(&self.lead_ticks, g.lead.ticks);
            store64(&self.lead_s, g.lead.seconds.to_bits());
            store64(&self.horizon_end, g.horizon_end.to_bits());
            self.mode.store(g.mode.code(), Ordering::Relaxed);
            self.compensation
                .store(g.compensation.code(), Ordering::Relaxed);
            // Column-major on both sides (`x[j][i]` = X(i, j)): one flat pass.
            for (v, w) in g.x.as_slice().iter().zip(self.x.as_flattened()) {
                store64(w, v.to_bits());
            }
            for (v, w) in g.x_ref.iter().zip(&self.x_ref) {
                store64(w, v.to_bits());
            }
        });
    }

    /// The serial of the slot's gain, written by this (the only) writer.
    fn own_serial(&self) -> u64 {
        load64(&self.serial)
    }

    /// Copy the slot into `dst` unless its serial is `held_serial`, if no write overlapped the
    /// copy (`dst` is scratch otherwise).
    fn read(&self, held_serial: u64, dst: &mut Gain<N, NX>) -> Attempt {
        let copied = self.seq.try_read(|| {
            let serial = load64(&self.serial);
            if serial == held_serial {
                return None;
            }
            dst.serial = serial;
            dst.state = Stamp {
                tick: load64(&self.tick),
                t: f64::from_bits(load64(&self.t)),
            };
            dst.lead = GainAge {
                ticks: load64(&self.lead_ticks),
                seconds: f64::from_bits(load64(&self.lead_s)),
            };
            dst.horizon_end = f64::from_bits(load64(&self.horizon_end));
            let mode = Mode::from_code(self.mode.load(Ordering::Relaxed));
            let compensation = Compensated::from_code(self.compensation.load(Ordering::Relaxed));
            for (v, w) in dst.x.as_mut_slice().iter_mut().zip(self.x.as_flattened()) {
                *v = f64::from_bits(load64(w));
            }
            for (v, w) in dst.x_ref.iter_mut().zip(&self.x_ref) {
                *v = f64::from_bits(load64(w));
            }
            Some((serial, mode, compensation))
        });
        match copied {
            None => Attempt::Overlapped,
            Some(None) => Attempt::Unchanged,
            Some(Some((serial, Some(m), Some(c)))) => {
                dst.mode = m;
                dst.compensation = c;
                Attempt::Copied(serial)
            }
            // A consistent slot always holds valid codes; a wrong one is treated as torn.
            Some(Some(_)) => Attempt::Overlapped,
        }
    }
}

/// One read attempt of a slot.
enum Attempt {
    Unchanged,
    Copied(u64),
    Overlapped,
}

/// What [`GainHandover::read_newest`] found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Read {
    /// Nothing was ever published.
    Empty,
    /// The newest gain has this serial, the one the reader already holds.
    Unchanged,
    /// A newer gain was copied (its serial).
    New(u64),
    /// Every attempt met a slot being rewritten: the reader keeps what it holds.
    Busy,
}

/// The way back (issue 25): the command task's report of the newest gain's first use (how
/// long after its snapshot it was first commanded with), numbered, for the gain task's
/// latency estimate. One seqlock slot written by the command task (the one reader of the
/// gains), read by the gain task.
struct FirstUseSlot {
    seq: AtomicU32,
    number: Word64,
    ticks: Word64,
    seconds: Word64,
}

impl FirstUseSlot {
    const fn new() -> Self {
        FirstUseSlot {
            seq: AtomicU32::new(0),
            number: word64(),
            ticks: word64(),
            seconds: word64(),
        }
    }

    /// The command task's report (the only writer of this slot).
    fn write(&self, age: GainAge) {
        let s = self.seq.load(Ordering::Relaxed);
        self.seq.store(s.wrapping_add(1), Ordering::Relaxed);
        fence(Ordering::Release);
        store64(&self.number, load64(&self.number).wrapping_add(1));
        store64(&self.ticks, age.ticks);
        store64(&self.seconds, age.seconds.to_bits());
        self.seq.store(s.wrapping_add(2), Ordering::Release);
    }

    /// The newest report and its number, if one was written and a copy came out whole.
    fn read(&self) -> Option<(u64, GainAge)> {
        for _ in 0..READ_ATTEMPTS {
            let s1 = self.seq.load(Ordering::Acquire);
            if s1 & 1 == 1 {
                continue;
            }
            let number = load64(&self.number);
            let age = GainAge {
                ticks: load64(&self.ticks),
                seconds: f64::from_bits(load64(&self.seconds)),
            };
            fence(Ordering::Acquire);
            if self.seq.load(Ordering::Relaxed) == s1 {
                return (number != 0).then_some((number, age));
            }
        }
        None
    }
}

/// Two slots, which one holds the newest gain, and the gain task's failure count.
pub struct GainHandover<const N: usize, const NX: usize> {
    slots: [Slot<N, NX>; 2],
    /// The command task's first-use reports, back to the gain task.
    first_use: FirstUseSlot,
    /// 0: nothing published; 1 or 2: the newest gain is in `slots[newest - 1]`.
    newest: AtomicU32,
    /// Gain solves failed since the newest publication (reset by each publication).
    failed_solves: AtomicU32,
    /// A [`GainPublisher`] exists.
    writer: AtomicBool,
}

impl<const N: usize, const NX: usize> GainHandover<N, NX> {
    /// Nothing published, at compile time: every word zero, so that a static or a caller's
    /// slot takes it by a `memset` where it lies (a 13 kB value for the 20-DoF robot: never on
    /// a flight stack).
    pub const fn new() -> Self {
        GainHandover {
            slots: [Slot::new(), Slot::new()],
            first_use: FirstUseSlot::new(),
            newest: AtomicU32::new(0),
            failed_solves: AtomicU32::new(0),
            writer: AtomicBool::new(false),
        }
    }

    /// The one writer, or `None` while another [`GainPublisher`] exists.
    pub fn publisher(&self) -> Option<GainPublisher<'_, N, NX>> {
        self.writer
            .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
            .ok()
            .map(|_| GainPublisher { handover: self })
    }

    /// Gain solves reported failed since the newest publication.
    pub fn failed_solves(&self) -> u64 {
        u64::from(self.failed_solves.load(Ordering::Acquire))
    }

    /// The command task (the one reader of the gains) reports the first use of the newest gain
    /// it took: how long after its snapshot it was first commanded with.
    pub fn report_first_use(&self, age: GainAge) {
        self.first_use.write(age);
    }

    /// Copy the newest gain into `dst` unless it is the one of serial `held_serial` the reader
    /// already holds (then only a few words are read). On [`Read::Busy`] and [`Read::Empty`]
    /// `dst` holds no valid gain (use it as scratch).
    pub fn read_newest(&self, held_serial: u64, dst: &mut Gain<N, NX>) -> Read {
        for _ in 0..READ_ATTEMPTS {
            let slot = match self.newest.load(Ordering::Acquire) {
                0 => return Read::Empty,
                i => &self.slots[(i as usize - 1) % 2],
            };
            match slot.read(held_serial, dst) {
                Attempt::Unchanged => return Read::Unchanged,
                Attempt::Copied(serial) => return Read::New(serial),
                Attempt::Overlapped => {}
            }
        }
        Read::Busy
    }
}

impl<const N: usize, const NX: usize> Default for GainHandover<N, NX> {
    fn default() -> Self {
        Self::new()
    }
}

/// The single writer of a [`GainHandover`] (the gain task).
pub struct GainPublisher<'a, const N: usize, const NX: usize> {
    handover: &'a GainHandover<N, NX>,
}

impl<const N: usize, const NX: usize> GainPublisher<'_, N, NX> {
    /// Publish `g` (its `serial` is ignored); returns the serial it was given (1, 2, ...).
    /// Writes the slot that does not hold the newest gain, so readers of the newest are never
    /// disturbed, then makes it the newest.
    pub fn publish(&mut self, g: &Gain<N, NX>) -> u64 {
        let h = self.handover;
        // Only a publisher stores `newest` and the slots' words: relaxed loads of them here
        // read this thread's (or a previous publisher's, ordered by `writer`) own stores.
        let (serial, next) = match h.newest.load(Ordering::Relaxed) {
            0 => (1, 0),
            i => {
                let newest = i as usize - 1;
                (h.slots[newest].own_serial().wrapping_add(1), 1 - newest)
            }
        };
        h.slots[next].write(g, serial);
        h.newest.store(next as u32 + 1, Ordering::Release);
        h.failed_solves.store(0, Ordering::Release);
        serial
    }

    /// The command task's newest first-use report, numbered 1, 2, ... (`None` before the first,
    /// or while it is being rewritten): for
    /// [`crate::control::gain_solver::GainSolver::observe_latency_report`].
    pub fn first_use(&self) -> Option<(u64, GainAge)> {
        self.handover.first_use.read()
    }

    /// A gain solve failed: nothing is published, the newest gain stays (and is now held).
    pub fn report_failure(&mut self) {
        let h = self.handover;
        let n = h.failed_solves.load(Ordering::Relaxed);
        h.failed_solves
            .store(n.saturating_add(1), Ordering::Release);
    }
}

impl<const N: usize, const NX: usize> Drop for GainPublisher<'_, N, NX> {
    fn drop(&mut self) {
        self.handover.writer.store(false, Ordering::Release);
    }
}
