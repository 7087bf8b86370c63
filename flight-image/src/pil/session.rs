//! The virtual time base's session: the plant in lock-step with the image's clock.
//!
//! Each tick the host writes the chunk the image reads at its tick interrupt (the state of the
//! plant's current tick, or what a fault makes of it) and reads the chunk the image writes
//! before it returns (its command, stamped with the image's clock and the tick's deadline).
//! The command reaches the plant if it was written before the next tick's deadline; the plant
//! then steps one tick with it (or with its hold or safe command) and the next state goes out.
//! The image's clock stops while the host works (a semihosting call takes no virtual time),
//! so a run is the same on any host, however loaded.
//!
//! The plant's ticks are a grid of the run's clock (the image's clock at its first boot),
//! `period_ns` apart, the first at the `Start` of the first boot; arming comes before it, as
//! the simulator and the bridge arm before their clocks run. A reset mid-run is virtual time
//! too: from the reset (the empty chunk the image writes just before it resets) through its
//! boot, `Hello` (with its time since the reset), arming and `Ready`, the plant keeps ticking
//! without answers (held, then safe); the image is then started at the next grid tick, its
//! new clock mapped onto the run's by the `Hello`.

use crate::link::chunk::{CHUNK_THREAD, CHUNK_TICK};
use crate::link::{
    encode, frame_len, Arm, Command, Final, FrameReader, Hello, Kind, LinkConfig, Payload, Ready,
    SeqTracker, Start, State, Stop, MAX_FRAME, TIME_BASE_VIRTUAL,
};
use crate::pil::evidence::{
    BootRecord, CommandFields, DecoderFields, FinalFields, RunRecord, SolveRecord, TickRecord,
};
use crate::pil::faults::{FaultPlan, RxFault, TxFault, NAN_ENTRY, RANGE_ENTRY};
use crate::pil::fifo::{Chunk, FifoLink};
use crate::pil::plant::{Answer, Plant, PlantState};
use crate::record::zeroed;
use crate::{SMS20_OK, SMS20_STATES};
use std::process::Child;
use std::time::Duration;

/// What a run is asked to do.
#[derive(Clone, Debug)]
pub struct Spec {
    pub config: LinkConfig,
    /// Virtual ns per control tick (the modelled instruction rate: `qemu.rs`).
    pub period_ns: u64,
    /// The timer unit of the target, ns (tick clocks are rounded up to it).
    pub timer_unit_ns: u64,
    /// Ticks to run.
    pub ticks: u64,
    pub q_limit: f64,
    pub qd_limit: f64,
    pub link_timeout_ticks: u32,
    pub faults: FaultPlan,
    /// Host time to wait for one chunk before giving up.
    pub chunk_timeout: Duration,
}

pub struct VirtualSession<'a> {
    link: &'a mut FifoLink,
    qemu: &'a mut Child,
    spec: &'a Spec,
    reader: FrameReader<MAX_FRAME>,
    frames_in: SeqTracker,
    seq_out: u32,
    /// Run clock = image clock + `offset_ns` (0 at the first boot).
    offset_ns: i64,
    /// The run clock of plant tick 0.
    origin_ns: i64,
    boot: u32,
    last_solve: Option<(u32, u32)>,
    rec: RunRecord,
}

/// A frame out of a chunk (a few per tick: their size does not matter).
#[allow(clippy::large_enum_variant)]
enum Frame {
    Command(Command),
    Hello(Hello),
    Ready(Ready),
    Final(Final),
}

impl<'a> VirtualSession<'a> {
    pub fn new(link: &'a mut FifoLink, qemu: &'a mut Child, spec: &'a Spec) -> Self {
        VirtualSession {
            link,
            qemu,
            spec,
            reader: FrameReader::new(),
            frames_in: SeqTracker::new(),
            seq_out: 0,
            offset_ns: 0,
            origin_ns: 0,
            boot: 0,
            last_solve: None,
            rec: RunRecord::default(),
        }
    }

    /// Fly the run: boot and arm the image, `spec.ticks` ticks, stop; the record.
    pub fn run(mut self, plant: &mut dyn Plant) -> Result<RunRecord, String> {
        self.boot_and_arm(plant, None)?;
        while plant.state().tick < self.spec.ticks {
            self.tick(plant)?;
        }
        self.stop()?;
        self.rec.host_decoder = DecoderFields::from(self.reader.counts());
        Ok(self.rec)
    }

    fn grid_ns(&self, tick: u64) -> i64 {
        self.origin_ns + tick as i64 * self.spec.period_ns as i64
    }

    fn frame_bytes<T: Payload>(&mut self, p: &T) -> Vec<u8> {
        self.seq_out += 1;
        let mut b = vec![0u8; frame_len::<T>()];
        encode(self.seq_out, p, &mut b);
        b
    }

    fn receive(&mut self) -> Result<(Chunk, Vec<Frame>), String> {
        let chunk = self.link.receive(self.qemu, self.spec.chunk_timeout)?;
        let frames = self.decode(&chunk.bytes);
        Ok((chunk, frames))
    }

    fn decode(&mut self, bytes: &[u8]) -> Vec<Frame> {
        let mut out = Vec::new();
        for &b in bytes {
            let Some(h) = self.reader.push(b) else {
                continue;
            };
            self.frames_in.note(h.seq);
            let f = match h.kind {
                Kind::Command => self.reader.payload().map(Frame::Command),
                Kind::Hello => self.reader.payload().map(Frame::Hello),
                Kind::Ready => self.reader.payload().map(Frame::Ready),
                Kind::Final => self.reader.payload().map(Frame::Final),
                _ => None,
            };
            out.extend(f);
        }
        out
    }

    /// The next thread chunk's frame of one kind (the boot exchange).
    fn expect<T>(&mut self, what: &str, pick: impl Fn(Frame) -> Option<T>) -> Result<T, String> {
        let (chunk, frames) = self.receive()?;
        if chunk.head.origin != CHUNK_THREAD {
            return Err(format!(
                "the image sent a tick's chunk where its {what} was due"
            ));
        }
        frames
            .into_iter()
            .find_map(pick)
            .ok_or_else(|| format!("no {what} from the image"))
    }

    /// `Hello`, `Arm`, `Ready`, `Start`; after a reset at run clock `reset_ns` of the state of
    /// tick `reset_tick`, the plant ticks on through it.
    fn boot_and_arm(
        &mut self,
        plant: &mut dyn Plant,
        reset: Option<(u64, u64)>,
    ) -> Result<(), String> {
        self.boot += 1;
        let hello = self.expect("Hello", |f| match f {
            Frame::Hello(h) => Some(h),
            _ => None,
        })?;
        if let Some((_, reset_ns)) = reset {
            let now = reset_ns as i64 + hello.since_reset_ns as i64;
            self.offset_ns = now - hello.clock_ns as i64;
            self.coast_until(plant, now)?;
        }
        let arming = plant.state();
        let arm = self.arm_record(&arming);
        let b = self.frame_bytes(&arm);
        self.link.send(&b)?;
        let ready = self.expect("Ready", |f| match f {
            Frame::Ready(r) => Some(r),
            _ => None,
        })?;
        let mut boot = BootRecord::of(self.boot, &hello, &ready);
        boot.arm_tick = arming.tick;
        boot.reset_tick = reset.map(|r| r.0);
        if ready.init_status != SMS20_OK {
            return Err(format!(
                "the image refused the configuration: code {}, entry {}",
                ready.config_error, ready.config_error_index
            ));
        }
        let ready_ns = ready.clock_ns as i64 + self.offset_ns;
        let first_tick = if reset.is_none() {
            // Before the clock runs: tick 0 one period after Ready.
            let unit = self.spec.timer_unit_ns as i64;
            let first = (ready_ns + self.spec.period_ns as i64 + unit - 1) / unit * unit;
            self.origin_ns = first - arming.tick as i64 * self.spec.period_ns as i64;
            arming.tick
        } else {
            let margin = ready_ns + self.spec.period_ns as i64;
            let mut k = plant.state().tick;
            while self.grid_ns(k) < margin {
                k += 1;
            }
            self.coast_until(plant, self.grid_ns(k))?;
            k
        };
        boot.first_tick = first_tick;
        boot.reset_to_first_tick_ns =
            reset.map(|(_, r)| (self.grid_ns(first_tick) - r as i64) as u64);
        let start = Start {
            first_tick,
            first_tick_clock_ns: (self.grid_ns(first_tick) - self.offset_ns) as u64,
        };
        let b = self.frame_bytes(&start);
        self.link.send(&b)?;
        self.rec.boots.push(boot);
        Ok(())
    }

    fn arm_record(&self, s: &PlantState) -> Arm {
        Arm {
            config: self.spec.config,
            x0: s.x,
            t0: s.t,
            tick0: s.tick,
            q_limit: self.spec.q_limit,
            qd_limit: self.spec.qd_limit,
            tick_period_ns: self.spec.period_ns,
            link_timeout_ticks: self.spec.link_timeout_ticks,
            time_base: TIME_BASE_VIRTUAL,
        }
    }

    /// Step the plant without answers through every grid tick at or before `run_ns` (the image
    /// is booting or being armed).
    fn coast_until(&mut self, plant: &mut dyn Plant, run_ns: i64) -> Result<(), String> {
        while self.grid_ns(plant.state().tick + 1) <= run_ns {
            let s = plant.state();
            let applied = plant.advance(Answer::Missing)?;
            self.rec.ticks.push(TickRecord {
                tick: s.tick,
                t: s.t,
                rx_fault: RxFault::None,
                tx_fault: TxFault::None,
                deadline_ns: None,
                sent_ns: None,
                on_time: None,
                command: None,
                delivered: false,
                applied,
            });
        }
        Ok(())
    }

    /// The state frame of `s` as the fault plan leaves it (empty: the link is down).
    fn state_bytes(&mut self, s: &PlantState, fault: RxFault) -> Vec<u8> {
        let mut st: State = zeroed();
        (st.tick, st.t, st.x) = (s.tick, s.t, s.x);
        match fault {
            RxFault::Cut => return Vec::new(),
            RxFault::Nan => st.x[NAN_ENTRY] = f64::NAN,
            RxFault::Range => st.x[RANGE_ENTRY] = 2.0 * self.spec.q_limit,
            RxFault::Inject(bits) => st.inject = bits,
            RxFault::None | RxFault::Corrupt(_) => {}
        }
        let mut b = self.frame_bytes(&st);
        if let RxFault::Corrupt(bit) = fault {
            b[bit / 8] ^= 1 << (bit % 8);
        }
        b
    }

    /// One tick: the state out, the image's chunk in, the plant one step.
    fn tick(&mut self, plant: &mut dyn Plant) -> Result<(), String> {
        let s = plant.state();
        let rx = self.spec.faults.rx(s.tick, frame_len::<State>());
        let b = self.state_bytes(&s, rx);
        self.link.send(&b)?;
        let mut chunk = self.link.receive(self.qemu, self.spec.chunk_timeout)?;
        if chunk.head.origin != CHUNK_TICK {
            return Err(format!("tick {}: the image sent a thread's chunk", s.tick));
        }
        let tx = self.spec.faults.tx(s.tick, frame_len::<Command>());
        if let TxFault::Corrupt(bit) = tx {
            if let Some(byte) = chunk.bytes.get_mut(bit / 8) {
                *byte ^= 1 << (bit % 8);
            }
        }
        let frames = self.decode(&chunk.bytes);
        let command = frames.iter().rev().find_map(|f| match f {
            Frame::Command(c) => Some(*c),
            _ => None,
        });
        let deadline = chunk.head.deadline_ns as i64 + self.offset_ns;
        let sent = chunk.head.clock_ns as i64 + self.offset_ns;
        let on_time = sent <= deadline + self.spec.period_ns as i64;
        if let Some(c) = &command {
            self.note_solve(&c.gain);
        }
        let resetting =
            matches!(rx, RxFault::Inject(bits) if bits & crate::link::inject::RESET != 0);
        let answer = match &command {
            _ if tx == TxFault::Cut || resetting || !on_time => Answer::Missing,
            None => Answer::Missing,
            Some(c) if c.tick != s.tick => Answer::Missing,
            Some(c) if c.status == SMS20_OK && c.check == crate::link::check::OK => {
                Answer::Command(c.u)
            }
            Some(_) => Answer::Withheld,
        };
        let applied = plant.advance(answer)?;
        self.rec.ticks.push(TickRecord {
            tick: s.tick,
            t: s.t,
            rx_fault: rx,
            tx_fault: tx,
            deadline_ns: Some(deadline as u64),
            sent_ns: Some(sent as u64),
            on_time: Some(on_time),
            command: command.as_ref().map(CommandFields::from),
            delivered: matches!(answer, Answer::Command(_) | Answer::Withheld),
            applied,
        });
        if resetting {
            self.boot_and_arm(plant, Some((s.tick, sent as u64)))?;
        }
        Ok(())
    }

    /// A gain report, recorded once per solve.
    fn note_solve(&mut self, g: &crate::link::GainReport) {
        if g.solves == 0 || self.last_solve == Some((self.boot, g.solves)) {
            return;
        }
        self.last_solve = Some((self.boot, g.solves));
        self.rec
            .solves
            .push(SolveRecord::of(g, self.boot, self.offset_ns));
    }

    /// `Stop`, the tick's empty chunk, `Final`, and QEMU's exit.
    fn stop(&mut self) -> Result<(), String> {
        let b = self.frame_bytes(&Stop { reserved: 0 });
        self.link.send(&b)?;
        let (chunk, _) = self.receive()?;
        if chunk.head.origin != CHUNK_TICK {
            return Err("the image's answer to Stop is not a tick's chunk".into());
        }
        let f = self.expect("Final", |f| match f {
            Frame::Final(f) => Some(f),
            _ => None,
        })?;
        self.note_solve(&f.gain);
        self.rec.final_record = Some(FinalFields::from(&f));
        for _ in 0..100 {
            if let Ok(Some(status)) = self.qemu.try_wait() {
                return if status.success() {
                    Ok(())
                } else {
                    Err(format!("QEMU ended with {status} after Final"))
                };
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        Err("QEMU did not exit after Final".into())
    }
}

const _: () = assert!(SMS20_STATES == 40);
