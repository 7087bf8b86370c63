//! The plant's tick loop (period T, absolute grid `t0 + k T`), one named function per phase:
//! wake up ([`TickLoop::wake`]), apply the answer to the previous state
//! ([`TickLoop::apply_answer`]), advance and publish state k ([`TickLoop::publish_state`]),
//! poll briefly for its answer ([`TickLoop::poll_answer`]).

use super::inbox::{Inbox, Pending};
use super::{publish, PlantArgs};
use crate::faults::corrupt;
use crate::laws::seams::{PlantModel, SafeCommand};
use crate::messages::{all_finite, status, StateMsg, DOF};
use crate::records::{
    CommandSource, Corruption, CorruptionRecord, PlantExit, PlantStats, RtReport, SmallestMargins,
    TimingRow, TrajectoryRow,
};
use crate::timing::{now_ns, sleep_ns, sleep_until_ns, stop_requested};
use crate::transport::{PlantPorts, TransportError};

/// The fixed numbers of the clock.
#[derive(Debug, Clone, Copy)]
pub(super) struct Clock {
    pub period_ns: u64,
    pub dt: f64,
    /// How long to poll for the answer after a publish.
    pub answer_window_ns: u64,
    /// Sleep until this long before a tick, then spin to it (0: sleep to the tick).
    pub wake_spin_ns: u64,
    /// Integration steps (ticks after tick 0).
    pub ticks: u64,
}

/// The command a tick applies, where it came from and what the next state says about it.
struct Applied {
    u: [f64; DOF],
    source: CommandSource,
    health: u32,
    status: u32,
}

/// Everything the loop reads and writes; the records are allocated before the clock starts.
pub(super) struct TickLoop {
    clock: Clock,
    safe: SafeCommand,
    hold_ticks: u32,
    corrupt: Vec<(u64, Corruption)>,
    plant: Box<dyn PlantModel + Send>,
    inbox: Inbox,
    traj: Vec<TrajectoryRow>,
    timing: Vec<TimingRow>,
    corruptions: Vec<CorruptionRecord>,
    last_valid: Option<[f64; DOF]>,
    consecutive_missing: u32,
    prev_pub_ns: u64,
    fault: Option<String>,
    overrun_ticks: u64,
    skipped_total: u64,
    invalid_commands: u64,
    /// The smallest margins the applied commands carried.
    smallest_margins: Option<SmallestMargins>,
}

impl TickLoop {
    pub fn new(
        args: &PlantArgs,
        clock: Clock,
        safe: SafeCommand,
        plant: Box<dyn PlantModel + Send>,
    ) -> TickLoop {
        TickLoop {
            clock,
            safe,
            hold_ticks: args.hold_ticks,
            corrupt: args.corrupt.clone(),
            plant,
            inbox: Inbox::with_capacity(),
            traj: Vec::with_capacity(clock.ticks as usize + 1),
            timing: Vec::with_capacity(clock.ticks as usize + 1),
            corruptions: Vec::new(),
            last_valid: None,
            consecutive_missing: 0,
            prev_pub_ns: 0,
            fault: None,
            overrun_ticks: 0,
            skipped_total: 0,
            invalid_commands: 0,
            smallest_margins: None,
        }
    }

    pub fn clock(&self) -> &Clock {
        &self.clock
    }

    pub fn plant_state(&self) -> ([f64; DOF], [f64; DOF]) {
        self.plant.state()
    }

    pub fn trajectory(&self) -> &[TrajectoryRow] {
        &self.traj
    }

    pub fn timing(&self) -> &[TimingRow] {
        &self.timing
    }

    /// Runs ticks 0..=ticks from `t0`; returns why the loop ended.
    pub fn run(
        &mut self,
        ports: &PlantPorts,
        session: u64,
        t0: u64,
    ) -> Result<PlantExit, TransportError> {
        let period_ns = self.clock.period_ns;
        let mut sched = t0;
        for k in 0..=self.clock.ticks {
            let (mut rec, skipped) = self.wake(k, sched);
            let stopping = stop_requested();
            let mut state_status = status::RUNNING;
            if k >= 1 {
                state_status |= self.apply_answer(ports, session, k, &mut rec);
            }
            let last = k == self.clock.ticks || stopping;
            let (pub_ns, last) =
                self.publish_state(ports, session, k, sched, state_status, last, rec)?;
            if last {
                return Ok(self.exit(stopping));
            }
            self.poll_answer(ports, session, k, pub_ns);
            sched += period_ns * (1 + skipped);
        }
        Ok(PlantExit::Finished)
    }

    /// Sleeps to the tick and records the lateness. A wake-up later than a whole period skips
    /// the missed grid points (the simulation does one step per executed tick; simulated time
    /// never jumps).
    fn wake(&mut self, k: u64, sched: u64) -> (TimingRow, u64) {
        let period_ns = self.clock.period_ns;
        let wake = self.sleep_to(sched);
        let skipped = if wake >= sched + period_ns {
            (wake - sched) / period_ns
        } else {
            0
        };
        if skipped > 0 {
            self.overrun_ticks += 1;
            self.skipped_total += skipped;
        }
        (TimingRow::woken(k, sched, wake, skipped as u32), skipped)
    }

    /// Sleeps to `sched` (with `--wake-spin-us`: to that long before it, then spins, so that the
    /// kernel's wake-up latency falls inside the tail); returns the wake-up time.
    fn sleep_to(&self, sched: u64) -> u64 {
        let tail = self.clock.wake_spin_ns;
        sleep_until_ns(sched.saturating_sub(tail));
        let mut now = now_ns();
        while tail > 0 && now < sched {
            std::hint::spin_loop();
            now = now_ns();
        }
        now
    }

    /// Takes the answer to state k - 1 and advances the plant one step with it (or with the
    /// held or safe command); returns the status bits of the state this step produces.
    fn apply_answer(
        &mut self,
        ports: &PlantPorts,
        session: u64,
        k: u64,
        rec: &mut TimingRow,
    ) -> u32 {
        self.inbox.late_this_tick = 0;
        self.inbox.drain(&ports.commands, session, k - 1, k, false);
        rec.late_drained = self.inbox.late_this_tick;
        let pending = self
            .inbox
            .pending
            .take()
            .filter(|p| p.cmd.seq_echo == k - 1);
        let applied = match pending {
            Some(p) => self.accept(p, rec),
            None => self.on_missing(),
        };
        rec.source = applied.source;
        rec.health = applied.health;
        if let Some(row) = self.traj.last_mut() {
            row.u = applied.u;
            row.source = applied.source;
            row.health = applied.health;
        }
        if let Err(e) = self.plant.advance(&applied.u, self.clock.dt) {
            self.fault = Some(format!("plant model error at tick {k}: {e}"));
        }
        applied.status
    }

    /// The answer came in time: valid -> apply it; withheld (rejected state) -> safe command.
    fn accept(&mut self, p: Pending, rec: &mut TimingRow) -> Applied {
        rec.cmd_pid = p.cmd.controller_pid;
        // Exact when seen while polling right after the publish; otherwise the controller's send
        // time (same clock) minus the publish time, which leaves out only the command's own
        // delivery (about a microsecond).
        rec.rt_ns = if p.exact {
            p.observed_ns as i64 - self.prev_pub_ns as i64
        } else {
            p.cmd.tx_ns as i64 - self.prev_pub_ns as i64
        };
        rec.rt_exact = p.exact;
        rec.compute_ns = p.cmd.compute_ns as i64;
        rec.compute_cpu_ns = p.cmd.compute_cpu_ns as i64;
        rec.flight_rx_delay_ns = p.cmd.rx_ns as i64 - p.cmd.state_pub_ns as i64;
        self.consecutive_missing = 0;
        if p.cmd.health.command_valid() && all_finite(&p.cmd.u) {
            self.last_valid = Some(p.cmd.u);
            if let Some(m) = p.cmd.health.margins() {
                self.smallest_margins = Some(SmallestMargins::note(
                    self.smallest_margins,
                    m,
                    p.cmd.seq_echo,
                ));
            }
            Applied {
                u: p.cmd.u,
                source: CommandSource::Fresh,
                health: p.cmd.health.flags,
                status: 0,
            }
        } else {
            self.invalid_commands += 1;
            Applied {
                u: self.safe.command(self.last_valid.as_ref()),
                source: CommandSource::SafeInvalid,
                health: p.cmd.health.flags,
                status: status::SAFE_COMMAND_ACTIVE,
            }
        }
    }

    /// No answer in time: hold the last valid command for `--hold-ticks` ticks, then the safe
    /// command.
    fn on_missing(&mut self) -> Applied {
        self.consecutive_missing = self.consecutive_missing.saturating_add(1);
        match self.last_valid {
            Some(lv) if self.consecutive_missing <= self.hold_ticks => Applied {
                u: lv,
                source: CommandSource::Hold,
                health: 0,
                status: status::HOLDING_COMMAND,
            },
            _ => Applied {
                u: self.safe.command(self.last_valid.as_ref()),
                source: CommandSource::SafeMissing,
                health: 0,
                status: status::SAFE_COMMAND_ACTIVE,
            },
        }
    }

    /// Records state k and publishes it (corrupted, if a fault asks for it); returns the
    /// publish time and whether it was the run's last state (`last`, or a plant fault).
    #[allow(clippy::too_many_arguments)]
    fn publish_state(
        &mut self,
        ports: &PlantPorts,
        session: u64,
        k: u64,
        sched: u64,
        mut state_status: u32,
        last: bool,
        mut rec: TimingRow,
    ) -> Result<(u64, bool), TransportError> {
        let (q, qd) = self.plant.state();
        if self.fault.is_none() && (!all_finite(&q) || !all_finite(&qd)) {
            self.fault = Some(format!("plant state not finite at tick {k}"));
        }
        // A plant fault ends the run at this tick.
        let last = last || self.fault.is_some();
        if self.fault.is_some() {
            state_status |= status::PLANT_FAULT;
        }
        if last {
            state_status |= status::FINISHED;
        }
        let t = k as f64 * self.clock.dt;
        self.traj.push(TrajectoryRow {
            t,
            q,
            qd,
            u: [0.0; DOF],
            source: CommandSource::Final,
            health: 0,
        });
        let mut msg = StateMsg {
            seq: k,
            session,
            t,
            q,
            qd,
            status: state_status,
            reserved: 0,
            period_ns: self.clock.period_ns,
            tick_ns: sched,
            pub_ns: 0,
        };
        if let Some(&(_, c)) = self.corrupt.iter().find(|(tick, _)| *tick == k) {
            corrupt(&mut msg, c);
            self.corruptions.push(CorruptionRecord { tick: k, kind: c });
        }
        let pub_ns = publish(ports, msg)?;
        rec.pub_ns = pub_ns;
        self.prev_pub_ns = pub_ns;
        self.timing.push(rec);
        Ok((pub_ns, last))
    }

    /// Polls for the answer briefly: an exact round trip, and a clean decision at the next tick.
    fn poll_answer(&mut self, ports: &PlantPorts, session: u64, k: u64, pub_ns: u64) {
        let window_end = pub_ns + self.clock.answer_window_ns;
        loop {
            if self.inbox.drain(&ports.commands, session, k, k, true) {
                break;
            }
            if now_ns() >= window_end {
                break;
            }
            std::hint::spin_loop();
        }
    }

    fn exit(&self, stopping: bool) -> PlantExit {
        if let Some(f) = &self.fault {
            eprintln!("sms-plant: {f}");
            PlantExit::PlantFault
        } else if stopping {
            PlantExit::Terminated
        } else {
            PlantExit::Finished
        }
    }

    /// Answers still in flight after the last tick are classified as late, not lost.
    pub fn linger(&mut self, ports: &PlantPorts, session: u64) {
        let linger_end = now_ns() + 3 * self.clock.period_ns;
        let last_expected = self.timing.len() as u64;
        while now_ns() < linger_end {
            self.inbox.drain(
                &ports.commands,
                session,
                last_expected,
                last_expected,
                false,
            );
            sleep_ns(20_000);
        }
    }

    /// The run's `plant-stats.json`.
    pub fn stats(
        &self,
        args: &PlantArgs,
        rt: RtReport,
        t0_ns: u64,
        session: u64,
        exit: PlantExit,
    ) -> PlantStats {
        PlantStats {
            prefix: args.prefix.clone(),
            rate_hz: args.rate_hz,
            period_ns: self.clock.period_ns,
            dt: self.clock.dt,
            ticks_planned: self.clock.ticks,
            ticks_done: self.timing.len() as u64 - 1,
            t0_ns,
            session,
            pid: std::process::id(),
            safe_command: self.safe.to_arg(),
            hold_ticks: self.hold_ticks,
            wake_spin_ns: self.clock.wake_spin_ns,
            answer_window_ns: self.clock.answer_window_ns,
            realtime: rt,
            exit_reason: exit,
            fault: self.fault.clone(),
            overrun_ticks: self.overrun_ticks,
            skipped_periods: self.skipped_total,
            invalid_commands: self.invalid_commands,
            foreign_commands: self.inbox.foreign,
            foreign_pids: self.inbox.foreign_pids.clone(),
            receive_errors: self.inbox.receive_errors,
            late_commands: self.inbox.late.clone(),
            controller_stalls_ns: self.inbox.stalls.clone(),
            corruptions: self.corruptions.clone(),
            smallest_margins: self.smallest_margins,
        }
    }
}
