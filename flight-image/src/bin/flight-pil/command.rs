//! The command task: interrupt handlers above the gain task's thread mode. Virtual time base:
//! the tick interrupt reads the tick's chunk of received bytes, answers the newest state in it
//! and writes the tick's chunk of sent bytes. Real time base: the UART's receive interrupt
//! answers each state the moment its last byte arrives; the tick interrupt is the link's
//! watchdog.
//!
//! An answer: the state checked (the sender's frame sequence for lost frames, its tick against
//! the newest, every entry finite and within the limits of `Arm`), offered to the gain task as
//! its snapshot, `sms20_command` (u = X (x_ref - x) from the newest gain the hand-over holds,
//! held and fallback modes included: the controller's, unchanged), the command frame with its
//! health and telemetry, sent. A NaN state goes to `sms20_command` all the same, which answers
//! the safe command with the entry in its health; a state out of range gets the safe command
//! from the guard here. No valid state for `Arm::link_timeout_ticks` ticks: the link is lost,
//! and every tick from then on sends the safe command (`check::LINK_LOST`) until states come
//! back.

use crate::cell::{Local, Shared};
use crate::transport::{self, CHUNK_HEADER};
use crate::{gain, platform, slot};
use flight_image::link::{
    check, encode, inject, Command, FrameReader, Kind, LinkCounters, SeqTracker, State,
    MAX_FLIGHT_RX_FRAME, MAX_FLIGHT_TX_FRAME,
};
use flight_image::record::zeroed;
use flight_image::{
    sms20_command, Sms20Health, SMS20_DOF, SMS20_ERR_STEP, SMS20_MODE_SAFE, SMS20_STATES,
};

/// The limits of the guard and of the watchdog (from `Arm`).
#[derive(Clone, Copy)]
pub struct Limits {
    pub q_limit: f64,
    pub qd_limit: f64,
    pub link_timeout_ticks: u32,
}

struct Task {
    reader: FrameReader<MAX_FLIGHT_RX_FRAME>,
    frames_in: SeqTracker,
    tx_seq: u32,
    /// A chunk header's room, then the frames of this tick.
    tx: [u8; CHUNK_HEADER + MAX_FLIGHT_TX_FRAME],
    tx_len: usize,
    counters: LinkCounters,
    limits: Limits,
    newest_tick: Option<u64>,
    ticks_since_state: u32,
    link_lost: bool,
    previous_instructions: u32,
    commands: u64,
}

static TASK: Local<Task> = Local::new(Task {
    reader: FrameReader::new(),
    frames_in: SeqTracker::new(),
    tx_seq: 0,
    tx: [0; CHUNK_HEADER + MAX_FLIGHT_TX_FRAME],
    tx_len: 0,
    counters: LinkCounters::ZERO,
    limits: Limits {
        q_limit: 0.0,
        qd_limit: 0.0,
        link_timeout_ticks: 0,
    },
    newest_tick: None,
    ticks_since_state: 0,
    link_lost: false,
    previous_instructions: 0,
    commands: 0,
});

/// Instructions the command task has run since arming (read by the gain task, to take them
/// out of the solves they preempted).
static TASK_INSTRUCTIONS: Shared<u64> = Shared::new(0);

/// When the handler's interrupt came.
#[derive(Clone, Copy)]
struct Entry {
    /// Instruction count at the handler's first reading.
    i0: u64,
    /// Instructions between the interrupt and that reading.
    latency: u64,
    /// The interrupt's time (the tick's deadline, or the byte's arrival), clock ns.
    irq_clock_ns: u64,
}

impl Entry {
    fn now(deadline_ns: Option<u64>) -> Entry {
        let i0 = platform::instructions();
        let c = platform::clock_ns();
        let irq = deadline_ns.unwrap_or(c);
        Entry {
            i0,
            latency: c.saturating_sub(irq),
            irq_clock_ns: irq,
        }
    }

    fn elapsed(&self) -> u64 {
        platform::instructions() - self.i0 + self.latency
    }
}

/// Take the limits (arming, before interrupts are on).
pub fn configure(limits: Limits) {
    // SAFETY: interrupts are off: the thread is the task's only context.
    unsafe { TASK.get().limits = limits };
}

pub fn task_instructions() -> u64 {
    TASK_INSTRUCTIONS.with(|n| *n)
}

/// The tick interrupt at `deadline_ns`.
pub fn on_tick(deadline_ns: u64) {
    let entry = Entry::now(Some(deadline_ns));
    // SAFETY: the command task's handlers are its only context once interrupts are on.
    let task = unsafe { TASK.get() };
    task.tx_len = 0;
    if transport::is_virtual() {
        let mut newest: Option<State> = None;
        let mut stop = false;
        let (frames_in, counters) = (&mut task.frames_in, &mut task.counters);
        let read = transport::read_chunk(&mut task.reader, |r, h| {
            counters.frames_missed += frames_in.note(h.seq);
            match h.kind {
                Kind::State => newest = r.payload::<State>().or(newest),
                Kind::Stop => stop = true,
                _ => counters.frames_refused += 1,
            }
        });
        if read.is_err() || stop {
            return finish_run(task, entry);
        }
        match newest {
            Some(s) => answer(task, &s, entry),
            None => no_state(task, entry),
        }
    } else {
        no_state(task, entry);
    }
    send(task, entry);
}

/// A byte from the UART (real time base): a state completes an answer, sent at once.
pub fn on_rx(byte: u8) {
    // SAFETY: as `on_tick`.
    let task = unsafe { TASK.get() };
    let Some(head) = task.reader.push(byte) else {
        return;
    };
    let entry = Entry::now(None);
    task.tx_len = 0;
    task.counters.frames_missed += task.frames_in.note(head.seq);
    match head.kind {
        Kind::State => {
            if let Some(s) = task.reader.payload::<State>() {
                answer(task, &s, entry);
                send(task, entry);
            }
        }
        Kind::Stop => finish_run(task, entry),
        _ => task.counters.frames_refused += 1,
    }
}

/// The host's `Stop`: no more ticks; the gain task sends `Final` after its solve.
fn finish_run(task: &mut Task, entry: Entry) {
    platform::stop_ticks();
    gain::STOP.store(true, core::sync::atomic::Ordering::Relaxed);
    task.tx_len = 0;
    send(task, entry);
}

/// No valid state this tick: the watchdog.
fn no_state(task: &mut Task, entry: Entry) {
    task.counters.ticks_without_state += 1;
    task.ticks_since_state = task.ticks_since_state.saturating_add(1);
    if task.ticks_since_state <= task.limits.link_timeout_ticks {
        return;
    }
    if !task.link_lost {
        task.link_lost = true;
        task.counters.link_losses += 1;
    }
    let mut c = safe_command(task.newest_tick.unwrap_or(0));
    c.check = check::LINK_LOST;
    seal(task, &mut c, entry);
}

fn safe_command(tick: u64) -> Command {
    let mut health: Sms20Health = zeroed();
    health.mode = SMS20_MODE_SAFE;
    health.error_index = -1;
    let mut c: Command = zeroed();
    c.tick = tick;
    c.health = health;
    c.status = SMS20_ERR_STEP;
    c.check_index = -1;
    c
}

/// The guard: `(check, entry)` of a state.
fn guard(s: &State, l: &Limits) -> (u32, i32) {
    if let Some(i) = s.x.iter().position(|v| !v.is_finite()) {
        return (check::NON_FINITE, i as i32);
    }
    if !s.t.is_finite() {
        return (check::NON_FINITE, SMS20_STATES as i32);
    }
    let out = s.x.iter().enumerate().position(|(i, v)| {
        let limit = if i < SMS20_DOF { l.q_limit } else { l.qd_limit };
        v.abs() > limit
    });
    match out {
        Some(i) => (check::OUT_OF_RANGE, i as i32),
        None => (check::OK, -1),
    }
}

fn answer(task: &mut Task, s: &State, entry: Entry) {
    if s.inject & inject::RESET != 0 {
        // The reset's instant, for the host's record of the gap: an empty chunk.
        task.tx_len = 0;
        send(task, entry);
        platform::reset();
    }
    if task.newest_tick.is_some_and(|n| s.tick <= n) {
        task.counters.states_rejected += 1;
        return;
    }
    task.newest_tick = Some(s.tick);
    task.ticks_since_state = 0;
    task.link_lost = false;
    let (chk, index) = guard(s, &task.limits);
    let mut c = safe_command(s.tick);
    (c.check, c.check_index) = (chk, index);
    if chk == check::OK {
        gain::offer(s);
    } else {
        task.counters.states_rejected += 1;
    }
    if chk != check::OUT_OF_RANGE {
        // SAFETY: the slot is armed; the arrays have the sizes the entry point requires.
        c.status = unsafe {
            sms20_command(
                slot(),
                s.tick,
                s.t,
                s.x.as_ptr(),
                c.u.as_mut_ptr(),
                &mut c.health,
            )
        };
    }
    seal(task, &mut c, entry);
}

/// The command's telemetry, then its frame into the transmit buffer.
fn seal(task: &mut Task, c: &mut Command, entry: Entry) {
    let rc = task.reader.counts();
    task.counters.frames_ok = rc.frames;
    task.counters.crc_errors = rc.crc_errors;
    task.counters.bytes_skipped = rc.bytes_skipped;
    task.counters.frames_refused = task.counters.frames_refused.max(rc.refused);
    c.link = task.counters;
    c.gain = gain::latest_report();
    c.irq_clock_ns = entry.irq_clock_ns;
    c.previous_instructions = task.previous_instructions;
    c.instructions_to_seal = entry.elapsed() as u32;
    task.tx_seq += 1;
    let at = CHUNK_HEADER + task.tx_len;
    if let Some(n) = encode(task.tx_seq, c, &mut task.tx[at..]) {
        task.tx_len += n;
        task.commands += 1;
    }
}

/// Send this tick's bytes (an empty chunk on the virtual time base when there are none), and
/// account the handler's instructions.
fn send(task: &mut Task, entry: Entry) {
    if task.tx_len > 0 || transport::is_virtual() {
        // A failed write leaves the command unsent: the host sees no answer and holds.
        let deadline = Some(entry.irq_clock_ns);
        let _ = transport::send(&mut task.tx, task.tx_len, deadline);
    }
    let spent = entry.elapsed();
    if task.tx_len > 0 {
        task.previous_instructions = spent as u32;
    }
    TASK_INSTRUCTIONS.with(|n| *n += spent);
}

/// What the command task measured (for `Final`): commands sent, the last one's instructions,
/// the link's counters.
pub fn summary() -> (u64, u32, LinkCounters) {
    // SAFETY: called by the thread after the run stopped (no more command interrupts).
    let task = unsafe { TASK.get() };
    (task.commands, task.previous_instructions, task.counters)
}
