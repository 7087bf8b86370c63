//! The real time base's session: the plant at its rate in host time, the image on QEMU as
//! fast as the host emulates it, the link its UART (`uart.rs`).
//!
//! Tick k at `t0 + k T` of the host's monotonic clock: the command answering state k - 1 is
//! taken if it arrived before the tick (else the plant holds, then goes safe), the plant steps
//! one tick with it, and state k goes out on the UART; its last byte's receive interrupt runs
//! the image's command task. The image's clock counts its instructions (`-icount shift=0`), so
//! each command's clock against its arrival in host time gives the emulated processor's
//! effective instruction rate. The host sleeps to 200 us before each tick and spins the rest.

use crate::link::{encode, frame_len, Arm, Payload, Start, State, Stop, TIME_BASE_REAL};
use crate::pil::evidence::{
    BootRecord, CommandFields, DecoderFields, FinalFields, RunRecord, SolveRecord, TickRecord,
};
use crate::pil::faults::{RxFault, TxFault};
use crate::pil::plant::{Answer, Plant};
use crate::pil::session::Spec;
use crate::pil::uart::{Arrived, UartLink};
use crate::record::zeroed;
use crate::SMS20_OK;
use plant_sim::stats::Percentiles;
use serde::Serialize;
use std::time::{Duration, Instant};

/// What only the real time base measures.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RealFigures {
    /// Instructions the emulated processor ran per us of host time, over the run.
    pub effective_mips: f64,
    /// State sent to its command's arrival (late ones included), us.
    pub round_trip_us: Option<Percentiles>,
    /// The host's wake-up after each tick's time, us.
    pub plant_lateness_us: Option<Percentiles>,
    /// The command task's own time at the effective rate: its instructions / effective MIPS, us.
    pub command_task_us: Option<Percentiles>,
    /// States not sent because the image had not answered the last one sent yet (one state in
    /// flight: a state sent behind one the emulated UART is still delivering would only queue).
    pub states_not_sent: u64,
}

pub struct RealSession<'a> {
    link: &'a mut UartLink,
    spec: &'a Spec,
    seq_out: u32,
    rec: RunRecord,
}

impl<'a> RealSession<'a> {
    pub fn new(link: &'a mut UartLink, spec: &'a Spec) -> Self {
        RealSession {
            link,
            spec,
            seq_out: 0,
            rec: RunRecord::default(),
        }
    }

    fn send<T: Payload>(&mut self, p: &T) -> Result<(), String> {
        self.seq_out += 1;
        let mut b = vec![0u8; frame_len::<T>()];
        encode(self.seq_out, p, &mut b);
        self.link.send(&b)
    }

    fn wait<T>(&self, what: &str, pick: impl Fn(Arrived) -> Option<T>) -> Result<T, String> {
        let start = Instant::now();
        while start.elapsed() < self.spec.chunk_timeout {
            if let Some(f) = self.link.next(Duration::from_millis(100))? {
                if let Some(v) = pick(f) {
                    return Ok(v);
                }
            }
        }
        Err(format!("no {what} from the image on its UART"))
    }

    /// Boot, arm, fly `spec.ticks` ticks at `rate_hz`, stop.
    pub fn run(
        mut self,
        plant: &mut dyn Plant,
        rate_hz: f64,
    ) -> Result<(RunRecord, RealFigures), String> {
        let hello = self.wait("Hello", |f| match f {
            Arrived::Hello(h) => Some(h),
            _ => None,
        })?;
        let s0 = plant.state();
        let arm = Arm {
            config: self.spec.config,
            x0: s0.x,
            t0: s0.t,
            tick0: s0.tick,
            q_limit: self.spec.q_limit,
            qd_limit: self.spec.qd_limit,
            tick_period_ns: self.spec.period_ns,
            link_timeout_ticks: self.spec.link_timeout_ticks,
            time_base: TIME_BASE_REAL,
        };
        self.send(&arm)?;
        let ready = self.wait("Ready", |f| match f {
            Arrived::Ready(r) => Some(r),
            _ => None,
        })?;
        let mut boot = BootRecord::of(1, &hello, &ready);
        boot.arm_tick = s0.tick;
        boot.first_tick = s0.tick;
        self.rec.boots.push(boot);
        if ready.init_status != SMS20_OK {
            return Err(format!(
                "the image refused the configuration: code {}",
                ready.config_error
            ));
        }
        self.send(&Start {
            first_tick: s0.tick,
            first_tick_clock_ns: 0,
        })?;
        let figures = self.fly(plant, rate_hz)?;
        self.send(&Stop { reserved: 0 })?;
        // Without `Final` the run's figures stand; the report says it is missing.
        let f = self.wait("Final", |f| match f {
            Arrived::Final(f) => Some(f),
            _ => None,
        });
        self.rec.final_record = f.ok().map(|f| FinalFields::from(&f));
        self.rec.host_decoder = DecoderFields::from(self.link.counts());
        Ok((self.rec, figures))
    }

    fn fly(&mut self, plant: &mut dyn Plant, rate_hz: f64) -> Result<RealFigures, String> {
        let period = Duration::from_secs_f64(1.0 / rate_hz);
        let t0 = Instant::now() + Duration::from_millis(20);
        let mut lateness = Vec::new();
        let mut round_trip = Vec::new();
        let mut clocks: Vec<(u64, Instant)> = Vec::new();
        let mut pending: Option<(State, Instant)> = None;
        let mut last_solve = 0;
        let mut not_sent = 0u64;
        let mut in_flight: Option<u64> = None;
        let mut sent_at = std::collections::HashMap::new();
        for k in 0..=self.spec.ticks {
            let due = t0 + period * k as u32;
            let woke = wait_until(due);
            lateness.push(woke.duration_since(due).as_secs_f64() * 1e6);
            let mut answer = None;
            while let Some(f) = self.link.try_next() {
                if let Arrived::Command(c, at) = f {
                    clocks.push((c.irq_clock_ns, at));
                    if in_flight == Some(c.tick) {
                        in_flight = None;
                    }
                    if let Some(sent) = sent_at.remove(&c.tick) {
                        round_trip.push(at.duration_since(sent).as_secs_f64() * 1e6);
                    }
                    if c.gain.solves != last_solve {
                        last_solve = c.gain.solves;
                        self.rec.solves.push(SolveRecord::of(&c.gain, 1, 0));
                    }
                    if pending.is_some_and(|(s, _)| s.tick == c.tick) {
                        answer = Some((c, at));
                    } else if let Some(t) =
                        self.rec.ticks.iter_mut().rev().find(|t| t.tick == c.tick)
                    {
                        // A late answer: recorded with the tick it answers (not applied).
                        t.command = Some(CommandFields::from(&c));
                        t.sent_ns = Some(at.duration_since(t0).as_nanos() as u64);
                    }
                }
            }
            if let Some((s, _)) = pending.take() {
                let on_time = answer.is_some_and(|(_, at)| at <= due);
                let a = match answer {
                    Some((c, _))
                        if on_time && c.status == SMS20_OK && c.check == crate::link::check::OK =>
                    {
                        Answer::Command(c.u)
                    }
                    Some(_) if on_time => Answer::Withheld,
                    _ => Answer::Missing,
                };
                let applied = plant.advance(a)?;
                let ns = |i: Instant| i.duration_since(t0).as_nanos() as u64;
                self.rec.ticks.push(TickRecord {
                    tick: s.tick,
                    t: s.t,
                    rx_fault: RxFault::None,
                    tx_fault: TxFault::None,
                    deadline_ns: Some(ns(due)),
                    sent_ns: answer.map(|(_, at)| ns(at)),
                    on_time: Some(on_time),
                    command: answer.map(|(c, _)| CommandFields::from(&c)),
                    delivered: matches!(a, Answer::Command(_) | Answer::Withheld),
                    applied,
                });
            }
            if k == self.spec.ticks {
                break;
            }
            let p = plant.state();
            let mut st: State = zeroed();
            (st.tick, st.t, st.x) = (p.tick, p.t, p.x);
            if in_flight.is_some() {
                not_sent += 1;
                pending = Some((st, Instant::now()));
                continue;
            }
            self.send(&st)?;
            sent_at.insert(st.tick, Instant::now());
            in_flight = Some(st.tick);
            pending = Some((st, Instant::now()));
        }
        let mut f = figures(&clocks, &round_trip, &lateness, &self.rec);
        f.states_not_sent = not_sent;
        Ok(f)
    }
}

fn figures(
    clocks: &[(u64, Instant)],
    round_trip: &[f64],
    lateness: &[f64],
    rec: &RunRecord,
) -> RealFigures {
    let mips = match (clocks.first(), clocks.last()) {
        (Some(a), Some(b)) if b.1 > a.1 => {
            (b.0 - a.0) as f64 / (b.1.duration_since(a.1).as_nanos() as f64) * 1e3
        }
        _ => 0.0,
    };
    let task: Vec<f64> = rec
        .ticks
        .iter()
        .filter_map(|t| t.command)
        .filter(|c| c.previous_instructions > 0 && mips > 0.0)
        .map(|c| f64::from(c.previous_instructions) / mips)
        .collect();
    RealFigures {
        effective_mips: mips,
        round_trip_us: Percentiles::of(round_trip),
        plant_lateness_us: Percentiles::of(lateness),
        command_task_us: Percentiles::of(&task),
        states_not_sent: 0,
    }
}

/// Sleep to 200 us before `due`, spin the rest; the time woken.
fn wait_until(due: Instant) -> Instant {
    let tail = Duration::from_micros(200);
    let now = Instant::now();
    if due > now + tail {
        std::thread::sleep(due - now - tail);
    }
    loop {
        let now = Instant::now();
        if now >= due {
            return now;
        }
        std::hint::spin_loop();
    }
}
