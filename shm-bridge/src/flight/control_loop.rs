//! The controller's loop, one named function per phase: take the newest waiting state
//! ([`ControlLoop::take_newest`]); answer it ([`ControlLoop::acknowledge_arming`] or
//! [`ControlLoop::answer`]); or, with no state, wait according to the mode
//! ([`ControlLoop::idle`]). Stalls of the loop itself are recorded on the way (a loop iteration
//! that runs more than [`STALL_THRESHOLD_NS`] after it planned to).

use super::recorder::{Recorder, STALL_THRESHOLD_NS};
use super::{FlightArgs, WaitMode};
use crate::laws::seams::{guarded_step, FlightLaw, StateLimits};
use crate::messages::{health, status, CommandMsg, Health, StateMsg, DOF};
use crate::records::{
    FlightExit, FlightStats, GainTaskStats, PlantLost, PlantRecovered, RejectedState, RtReport,
};
use crate::timing::{now_ns, sleep_ns, sleep_until_ns, stop_requested, thread_cpu_ns};
use crate::transport::{FlightPorts, StateListener, TransportError};

/// Poll interval once a state is overdue.
const SLOW_POLL_NS: u64 = 50_000;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Startup,
    Active,
    Lost { since_ns: u64 },
}

/// The newest waiting state, when it was taken, and how many older ones it replaced.
struct Taken {
    state: StateMsg,
    rx_ns: u64,
    skipped: u32,
}

pub(super) struct ControlLoop<'a> {
    ports: &'a FlightPorts,
    law: Box<dyn FlightLaw + Send>,
    limits: StateLimits,
    pid: u64,
    wait: WaitMode,
    guard_ns: u64,
    compute_budget_us: u64,
    plant_timeout_ticks: u32,
    lost_exit_ns: u64,
    startup_timeout_ns: u64,
    prefix: String,
    period_ns: u64,
    mode: Mode,
    last_rx_ns: u64,
    last_tick_ns: u64,
    last_seq: u64,
    /// When the loop plans to run again (0: not measured, e.g. while sleeping on purpose).
    resume_at: u64,
    u: [f64; DOF],
    rec: Recorder,
}

impl<'a> ControlLoop<'a> {
    pub fn new(
        args: &FlightArgs,
        ports: &'a FlightPorts,
        law: Box<dyn FlightLaw + Send>,
        limits: StateLimits,
    ) -> ControlLoop<'a> {
        ControlLoop {
            ports,
            law,
            limits,
            pid: std::process::id() as u64,
            wait: args.wait,
            guard_ns: args.guard_us * 1000,
            compute_budget_us: args.compute_budget_us,
            plant_timeout_ticks: args.plant_timeout_ticks,
            lost_exit_ns: args.lost_exit_ms * 1_000_000,
            startup_timeout_ns: (args.startup_timeout_s * 1e9) as u64,
            prefix: args.prefix.clone(),
            period_ns: (1e9 / args.rate_hz.max(1.0)).round() as u64,
            mode: Mode::Startup,
            last_rx_ns: 0,
            last_tick_ns: 0,
            last_seq: 0,
            resume_at: 0,
            u: [0.0; DOF],
            rec: Recorder::new(now_ns()),
        }
    }

    pub fn recorder(&self) -> &Recorder {
        &self.rec
    }

    /// Steps over this are flagged (`--compute-budget-us`, or half the plant's period).
    fn budget_ns(&self) -> u64 {
        if self.compute_budget_us > 0 {
            self.compute_budget_us * 1000
        } else {
            self.period_ns / 2
        }
    }

    /// Runs until the final state, plant loss, start-up timeout or a stop signal.
    pub fn run(&mut self) -> Result<FlightExit, TransportError> {
        loop {
            // `now` is taken before draining: a state published before it is seen by this
            // drain, so silence up to `now` is real silence (no false "plant lost" after our own
            // stall).
            let now = now_ns();
            if self.resume_at > 0 && now > self.resume_at + STALL_THRESHOLD_NS {
                self.rec.stall(self.resume_at, now);
            }
            if stop_requested() {
                return Ok(FlightExit::Terminated);
            }
            match self.take_newest(now) {
                Some(t) if t.state.status & status::FINISHED != 0 => {
                    return Ok(FlightExit::Finished)
                }
                Some(t) if t.state.status & status::ARMING != 0 => self.acknowledge_arming(&t)?,
                Some(t) => self.answer(&t)?,
                None => {
                    if let Some(exit) = self.idle(now) {
                        return Ok(exit);
                    }
                }
            }
        }
    }

    /// Drains the state service; keeps the newest state and counts the running states it
    /// replaced as skipped (unanswered).
    fn take_newest(&mut self, now: u64) -> Option<Taken> {
        let mut newest: Option<StateMsg> = None;
        let mut skipped = 0u32;
        loop {
            match self.ports.states.receive() {
                Ok(Some(s)) => {
                    let m = *s.payload();
                    if let Some(prev) = newest {
                        if prev.status & status::RUNNING != 0 {
                            skipped += 1;
                            self.rec.skipped(prev.seq);
                        }
                    }
                    newest = Some(m);
                    self.rec.states_received += 1;
                }
                Ok(None) => break,
                Err(_) => {
                    self.rec.receive_errors += 1;
                    break;
                }
            }
        }
        let drained = now_ns();
        if drained > now + STALL_THRESHOLD_NS {
            self.rec.stall(now, drained);
        }
        if let Some(m) = &newest {
            self.note_late_pickup(m, skipped, drained);
        }
        newest.map(|state| Taken {
            state,
            rx_ns: drained,
            skipped,
        })
    }

    /// A running state taken more than [`STALL_THRESHOLD_NS`] after its publish, or after
    /// states this controller never saw (overwritten in the subscriber's buffer): the controller
    /// did not run when they came (blocked in the event wait, or preempted), a stall from the
    /// first state it missed to now. The loop's own check cannot see this while it blocks.
    fn note_late_pickup(&mut self, m: &StateMsg, skipped: u32, drained: u64) {
        if self.mode != Mode::Active || m.status & status::RUNNING == 0 {
            return;
        }
        let unseen = m.seq.saturating_sub(self.last_seq + 1 + skipped as u64);
        if unseen > 0 {
            self.rec.stall(self.last_tick_ns + self.period_ns, drained);
        } else if drained > m.pub_ns + STALL_THRESHOLD_NS {
            self.rec.stall(m.pub_ns, drained);
        }
    }

    /// The command skeleton echoing `t`'s state (an arming acknowledgement until filled in).
    fn command_for(&self, t: &Taken) -> CommandMsg {
        CommandMsg {
            seq_echo: t.state.seq,
            session_echo: t.state.session,
            u: [0.0; DOF],
            health: Health::invalid(health::ARMING_ACK),
            compute_ns: 0,
            compute_cpu_ns: 0,
            state_pub_ns: t.state.pub_ns,
            rx_ns: t.rx_ns,
            tx_ns: 0,
            controller_pid: self.pid,
            stall_start_ns: self.rec.last_stall[0],
            stall_end_ns: self.rec.last_stall[1],
        }
    }

    /// The arming state: prepare the law on the first one (its cold start, before the clock
    /// runs) and acknowledge it.
    fn acknowledge_arming(&mut self, t: &Taken) -> Result<(), TransportError> {
        let m = &t.state;
        if self.rec.arming_acks == 0 {
            if let Err(e) = self.law.prepare(m.t, &m.q, &m.qd) {
                eprintln!("sms-flight: {e}; the law flies on (it solves from the first state)");
            }
        }
        send(self.ports, self.command_for(t))?;
        self.rec.arming_acks += 1;
        self.resume_at = now_ns();
        Ok(())
    }

    /// A running state: check it, run the law, publish the command with its timing.
    fn answer(&mut self, t: &Taken) -> Result<(), TransportError> {
        let m = &t.state;
        if let Mode::Lost { since_ns } = self.mode {
            eprintln!("sms-flight: plant back (state {}), resuming", m.seq);
            self.rec.recovered.push(PlantRecovered {
                at_ns: t.rx_ns,
                seq: m.seq,
                lost_for_ns: t.rx_ns - since_ns,
            });
        }
        self.mode = Mode::Active;
        self.last_rx_ns = t.rx_ns;
        self.last_tick_ns = m.tick_ns;
        self.last_seq = m.seq;
        if m.period_ns > 0 {
            self.period_ns = m.period_ns;
        }
        let cpu0 = thread_cpu_ns();
        let c0 = now_ns();
        let mut h = guarded_step(
            self.law.as_mut(),
            &self.limits,
            m.t,
            &m.q,
            &m.qd,
            &mut self.u,
        );
        let compute_ns = now_ns() - c0;
        let compute_cpu_ns = thread_cpu_ns().saturating_sub(cpu0);
        if h.flags & (health::STATE_NONFINITE | health::STATE_OUT_OF_RANGE) != 0 {
            eprintln!(
                "sms-flight: state {} rejected (health flags {:#x})",
                m.seq, h.flags
            );
            self.rec.rejected(RejectedState {
                seq: m.seq,
                flags: h.flags,
                rx_ns: t.rx_ns,
            });
        } else {
            self.rec.law_calls += 1;
        }
        if compute_ns > self.budget_ns() {
            h.flags |= health::COMPUTE_OVER_BUDGET;
            self.rec.over_budget += 1;
        }
        if t.skipped > 0 {
            h.flags |= health::SKIPPED_STALE_STATES;
        }
        self.rec.compute(compute_ns);
        let mut cmd = self.command_for(t);
        cmd.u = self.u;
        cmd.health = h;
        cmd.compute_ns = compute_ns;
        cmd.compute_cpu_ns = compute_cpu_ns;
        let tx = send(self.ports, cmd)?;
        self.rec.sent(tx);
        self.resume_at = now_ns();
        Ok(())
    }

    /// No state waiting: wait as the mode says; `Some` ends the run.
    fn idle(&mut self, now: u64) -> Option<FlightExit> {
        match self.mode {
            Mode::Startup => {
                if now - self.rec.start_ns > self.startup_timeout_ns {
                    eprintln!(
                        "sms-flight: no state from a plant on prefix `{}`",
                        self.prefix
                    );
                    return Some(FlightExit::NoPlant);
                }
                self.resume_at = 0;
                sleep_ns(200_000);
            }
            Mode::Active => self.wait_for_state(now),
            Mode::Lost { since_ns } => {
                if now - since_ns > self.lost_exit_ns {
                    return Some(FlightExit::PlantLost);
                }
                self.resume_at = 0;
                sleep_ns(1_000_000);
            }
        }
        None
    }

    /// Active and no state yet: declare the plant lost after the timeout; otherwise sleep until
    /// the guard before the next expected state (hybrid), poll slowly once it is overdue, or
    /// spin.
    fn wait_for_state(&mut self, now: u64) {
        let period_ns = self.period_ns;
        if now.saturating_sub(self.last_rx_ns) > self.plant_timeout_ticks as u64 * period_ns {
            eprintln!(
                "sms-flight: plant lost (no state for {:.2} ms after state {}); commanding stopped",
                (now - self.last_rx_ns) as f64 * 1e-6,
                self.last_seq
            );
            self.rec.lost.push(PlantLost {
                detected_ns: now,
                last_rx_ns: self.last_rx_ns,
                last_seq: self.last_seq,
            });
            self.mode = Mode::Lost { since_ns: now };
            self.resume_at = 0;
            return;
        }
        let expected = self.last_tick_ns + period_ns;
        if self.wait == WaitMode::Event {
            // Block until the plant's notification, at most until the state is overdue by half a
            // period (then once per slow-poll interval), so that the plant-loss check still runs.
            let until = (expected + period_ns / 2).max(now + SLOW_POLL_NS);
            self.wait_for_event(until - now);
        } else if now > expected + period_ns / 2 {
            self.resume_at = now_ns() + SLOW_POLL_NS;
            sleep_ns(SLOW_POLL_NS);
        } else if self.wait == WaitMode::Hybrid && now + self.guard_ns < expected {
            self.resume_at = expected - self.guard_ns;
            sleep_until_ns(expected - self.guard_ns);
        } else {
            std::hint::spin_loop();
            self.resume_at = now_ns();
        }
    }

    /// Blocks on the state-ready event for up to `timeout_ns`, no polling; the notifications
    /// carry nothing, the next drain looks at the states. The wait is not a stall.
    fn wait_for_event(&mut self, timeout_ns: u64) {
        let r = wait_readable(&self.ports.state_ready, timeout_ns)
            .and_then(|_| self.ports.state_ready.try_wait(|_| {}).map_err(|_| ()));
        if r.is_err() {
            // A broken listener must not turn into a busy loop.
            self.rec.receive_errors += 1;
            sleep_ns(SLOW_POLL_NS);
        }
        self.resume_at = now_ns();
    }

    /// Ends the law's own tasks (the two-task law's gain thread) and returns their record.
    pub fn finish_law(&mut self) -> Option<GainTaskStats> {
        self.law.finish()
    }

    /// The run's `flight-N.json`.
    pub fn stats(
        &self,
        args: &FlightArgs,
        rt: RtReport,
        exit: FlightExit,
        gain_task: Option<GainTaskStats>,
    ) -> FlightStats {
        self.rec.stats(
            self.pid,
            &args.prefix,
            rt,
            args.wait,
            args.plant_timeout_ticks,
            self.budget_ns(),
            exit,
            gain_task,
        )
    }
}

fn send(ports: &FlightPorts, mut cmd: CommandMsg) -> Result<u64, TransportError> {
    let sample = ports
        .commands
        .loan_uninit()
        .map_err(|e| TransportError::Send {
            what: "loan command sample",
            detail: format!("{e:?}"),
        })?;
    let tx = now_ns();
    cmd.tx_ns = tx;
    sample
        .write_payload(cmd)
        .send()
        .map_err(|e| TransportError::Send {
            what: "send command",
            detail: format!("{e:?}"),
        })?;
    Ok(tx)
}

/// Waits until the listener's descriptor is readable (a notification came) or `timeout_ns`
/// passed. `ppoll` sleeps on a high-resolution timer; the Listener's own `timed_wait` is a
/// socket receive timeout (`SO_RCVTIMEO`), which Linux counts in scheduler ticks (4 ms at
/// HZ = 250), too coarse for the plant-loss check of a few periods.
fn wait_readable(listener: &StateListener, timeout_ns: u64) -> Result<bool, ()> {
    use iceoryx2::prelude::FileDescriptorBased;
    let mut pfd = libc::pollfd {
        // SAFETY: the descriptor is only read here, not stored or closed.
        fd: unsafe { listener.file_descriptor().native_handle() },
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = libc::timespec {
        tv_sec: (timeout_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (timeout_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: one valid pollfd, a valid timespec, no signal mask.
    let rc = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
    match rc {
        n if n > 0 => Ok(true),
        0 => Ok(false),
        _ if std::io::Error::last_os_error().raw_os_error() == Some(libc::EINTR) => Ok(false),
        _ => Err(()),
    }
}
