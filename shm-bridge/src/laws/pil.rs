//! The flight image on an emulated flight processor behind the bridge's [`FlightLaw`] seam
//! (issue 24: `sms-hil SCENARIO --flight qemu-m7|qemu-a53`): `sms-flight` runs this law, which
//! relays each state to the image over its UART (QEMU's character device on a Unix socket;
//! `flight_image::pil::uart`) and returns the image's command. The plant process, the report
//! and the verdict are those of `sms-flight`'s two-task law; the image runs the two tasks (its
//! command task in the UART's receive interrupt, its gain task in thread mode).
//!
//! This is the real time base: the plant at its rate in host time, QEMU as fast as the host
//! emulates (its instruction counters exact under `-icount shift=0`). The virtual time base
//! (the plant in lock-step with the image's clock) needs the plant to take its ticks from the
//! flight side instead of its clock, which `sms-plant` does not offer; it is flown by the
//! standalone harness, `flight-pil-host` (flight-image/README.md).

use crate::laws::seams::{ArmingError, FlightLaw};
use crate::messages::robot_bits as bits;
use crate::messages::{health, Health, DOF};
use crate::records::GainTaskStats;
use flight_image::link::{encode, frame_len, Arm, Payload, Start, State, Stop, TIME_BASE_REAL};
use flight_image::link::{Command, LinkConfig, Ready};
use flight_image::pil::qemu::{self, Qemu, Target, TimeBase};
use flight_image::pil::uart::{self, Arrived, UartLink};
use flight_image::record::zeroed;
use flight_image::{SMS20_GAIN_FALLBACK, SMS20_GAIN_FRESH, SMS20_GAIN_HELD, SMS20_OK};
use plant_sim::stats::Percentiles;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How long a step waits for the image's answer before it gives up on the state (the plant
/// has long applied its hold or safe command by then).
const ANSWER_TIMEOUT: Duration = Duration::from_millis(200);
/// How long arming may take in host time (boot, `sms20_two_task_init`, the LQR design and the
/// cold solve on an emulated processor).
const ARM_TIMEOUT: Duration = Duration::from_secs(120);

/// Where the image runs, and what it is armed with.
pub struct PilPlan {
    pub target: Target,
    pub elf: PathBuf,
    pub work: PathBuf,
    pub config: LinkConfig,
    pub rate_hz: f64,
    pub q_limit: f64,
    pub qd_limit: f64,
    pub max_gain_age_s: f64,
}

struct Running {
    /// Dropped in this order: the link, then QEMU.
    link: UartLink,
    _qemu: Qemu,
    seq: u32,
}

pub struct PilLaw {
    plan: PilPlan,
    run: Option<Running>,
    tf: f64,
    ages: Vec<f64>,
    sources: [u64; 4],
    solves: Vec<flight_image::link::GainReport>,
    /// (image clock, arrival) of each answer: the effective instruction rate.
    clocks: Vec<(u64, Instant)>,
    stats: Option<GainTaskStats>,
}

impl PilLaw {
    pub fn new(plan: PilPlan, tf: f64) -> PilLaw {
        PilLaw {
            plan,
            run: None,
            tf,
            ages: Vec::new(),
            sources: [0; 4],
            solves: Vec::new(),
            clocks: Vec::new(),
            stats: None,
        }
    }

    fn send<T: Payload>(r: &mut Running, p: &T) -> Result<(), String> {
        r.seq += 1;
        let mut b = vec![0u8; frame_len::<T>()];
        encode(r.seq, p, &mut b);
        r.link.send(&b)
    }

    fn wait<T>(r: &Running, what: &str, pick: impl Fn(Arrived) -> Option<T>) -> Result<T, String> {
        let start = Instant::now();
        while start.elapsed() < ARM_TIMEOUT && !crate::timing::stop_requested() {
            if let Some(v) = r.link.next(Duration::from_millis(100))?.and_then(&pick) {
                return Ok(v);
            }
        }
        Err(format!("no {what} from the image"))
    }

    /// Start QEMU, boot and arm the image on the state `x0` at `t0`.
    fn boot(&mut self, t0: f64, x0: [f64; 2 * DOF]) -> Result<(Running, Ready), String> {
        let p = &self.plan;
        let _ = std::fs::remove_dir_all(&p.work);
        std::fs::create_dir_all(&p.work).map_err(|e| format!("{}: {e}", p.work.display()))?;
        let (listener, serial) = uart::listen(&p.work)?;
        let mut q = Qemu(qemu::spawn(
            p.target,
            TimeBase::Real,
            &p.elf,
            &p.work,
            &serial,
        )?);
        let link = UartLink::accept(&listener, &mut q.0, Duration::from_secs(30))?;
        let mut r = Running {
            link,
            _qemu: q,
            seq: 0,
        };
        Self::wait(&r, "Hello", |f| {
            matches!(f, Arrived::Hello(_)).then_some(())
        })?;
        let arm = Arm {
            config: p.config,
            x0,
            t0,
            tick0: self.tick_of(t0),
            q_limit: p.q_limit,
            qd_limit: p.qd_limit,
            tick_period_ns: (1e9 / p.rate_hz) as u64,
            link_timeout_ticks: 5,
            time_base: TIME_BASE_REAL,
        };
        Self::send(&mut r, &arm)?;
        let ready = Self::wait(&r, "Ready", |f| match f {
            Arrived::Ready(r) => Some(r),
            _ => None,
        })?;
        if ready.init_status != SMS20_OK {
            return Err(format!(
                "the image refused the configuration (code {})",
                ready.config_error
            ));
        }
        Self::send(
            &mut r,
            &Start {
                first_tick: arm.tick0,
                first_tick_clock_ns: 0,
            },
        )?;
        Ok((r, ready))
    }

    fn tick_of(&self, t: f64) -> u64 {
        (t * self.plan.rate_hz).round().max(0.0) as u64
    }

    /// The image's answer to the state of `tick`, if it comes within the timeout.
    fn answer(&mut self, tick: u64) -> Option<Command> {
        let r = self.run.as_ref()?;
        let start = Instant::now();
        while start.elapsed() < ANSWER_TIMEOUT {
            match r.link.next(Duration::from_millis(1)) {
                Ok(Some(Arrived::Command(c, at))) => {
                    self.clocks.push((c.irq_clock_ns, at));
                    if self.solves.last().is_none_or(|g| g.solves != c.gain.solves) {
                        self.solves.push(c.gain);
                    }
                    if c.tick == tick {
                        return Some(c);
                    }
                }
                Ok(_) => {}
                Err(_) => return None,
            }
        }
        None
    }

    fn record(&mut self, c: &Command) {
        let slot = match c.health.gain_state {
            SMS20_GAIN_FRESH => 0,
            SMS20_GAIN_HELD => 1,
            SMS20_GAIN_FALLBACK => 2,
            _ => 3,
        };
        self.sources[slot] += 1;
        if c.health.gain_age_ticks != u64::MAX {
            self.ages.push(c.health.gain_age_ticks as f64);
        }
    }

    fn summary(&self) -> GainTaskStats {
        let (mips, run_s) = match (self.clocks.first(), self.clocks.last()) {
            (Some(a), Some(b)) if b.1 > a.1 => {
                let host = b.1.duration_since(a.1);
                (
                    (b.0 - a.0) as f64 / host.as_nanos() as f64 * 1e3,
                    host.as_secs_f64(),
                )
            }
            _ => (0.0, 0.0),
        };
        let ok: Vec<_> = self
            .solves
            .iter()
            .filter(|g| g.status == SMS20_OK)
            .collect();
        let us: Vec<f64> = ok
            .iter()
            .filter(|_| mips > 0.0)
            // The image's clock counts its instructions: at the effective rate, us.
            .map(|g| g.duration_ns as f64 / mips)
            .collect();
        GainTaskStats {
            gain_min_ms: 0.0,
            solves: self.solves.len() as u64,
            failed_solves: (self.solves.len() - ok.len()) as u64,
            gains_published: ok.len() as u64,
            gains_per_s: if run_s > 0.0 { ok.len() as f64 / run_s } else { 0.0 },
            gain_solve_us: Percentiles::of(&us),
            gain_solver_only_us: Percentiles::of(&us),
            gain_age_ticks: Percentiles::of(&self.ages),
            gain_age_max_ticks: self.ages.iter().fold(0.0f64, |m, a| m.max(*a)) as u64,
            fresh_commands: self.sources[0],
            held_commands: self.sources[1],
            fallback_commands: self.sources[2],
            safe_commands: self.sources[3],
            max_gain_age_s: self.plan.max_gain_age_s,
            gain_thread_sched: format!(
                "the flight image's thread mode on the emulated {} ({mips:.1} MIPS effective, host time)",
                self.plan.target.name()
            ),
        }
    }
}

fn state_vector(q: &[f64; DOF], qd: &[f64; DOF]) -> [f64; 2 * DOF] {
    let mut x = [0.0; 2 * DOF];
    x[..DOF].copy_from_slice(q);
    x[DOF..].copy_from_slice(qd);
    x
}

impl FlightLaw for PilLaw {
    /// Arming, before the clock runs: QEMU started, the image booted and armed on this state
    /// (`sms20_two_task_arm`: the LQR fallback, then the first gain). An image that booted but
    /// whose arming failed flies on (its fallback or its held gain), and the error says so.
    fn prepare(&mut self, t: f64, q: &[f64; DOF], qd: &[f64; DOF]) -> Result<(), ArmingError> {
        if self.run.is_some() {
            return Ok(());
        }
        let (run, ready) = self
            .boot(t, state_vector(q, qd))
            .map_err(|e| ArmingError::FlightImage(format!("the flight image did not arm: {e}")))?;
        self.run = Some(run);
        match ready.arm_status {
            SMS20_OK => Ok(()),
            s => Err(ArmingError::FlightImage(format!(
                "the flight image's sms20_two_task_arm failed (status {s}): no fallback or no first gain"
            ))),
        }
    }

    fn step(&mut self, t: f64, q: &[f64; DOF], qd: &[f64; DOF], u: &mut [f64; DOF]) -> Health {
        if self.run.is_none() {
            if let Err(e) = self.prepare(t, q, qd) {
                eprintln!("sms-flight: {e}");
            }
        }
        let tick = self.tick_of(t);
        let mut s: State = zeroed();
        (s.tick, s.t, s.x) = (tick, t, state_vector(q, qd));
        let sent = self.run.as_mut().map(|r| Self::send(r, &s));
        let Some(Ok(())) = sent else {
            return Health::invalid(health::LAW_ERROR);
        };
        let Some(c) = self.answer(tick) else {
            return Health::invalid(health::LAW_ERROR);
        };
        self.record(&c);
        u.copy_from_slice(&c.u);
        command_health(&c, self.tf - t)
    }

    fn finish(&mut self) -> Option<GainTaskStats> {
        if let Some(mut r) = self.run.take() {
            if Self::send(&mut r, &Stop { reserved: 0 }).is_ok() {
                let _ = Self::wait(&r, "Final", |f| match f {
                    Arrived::Final(f) => Some(f),
                    _ => None,
                });
            }
            self.stats = Some(self.summary());
        }
        self.stats.clone()
    }
}

/// The bridge's health word of the image's command: the mode's bit, the gain's source, its
/// age in ticks in `aux`, the command task's instructions (interrupt to the previous command
/// sent) in `iterations`; a refused state or the safe command withholds.
fn command_health(c: &Command, time_to_go: f64) -> Health {
    use flight_image::{
        SMS20_MODE_FINITE_TIME, SMS20_MODE_INFINITE_HORIZON, SMS20_MODE_LQR,
        SMS20_MODE_STATION_KEEPING,
    };
    let mut flags = match c.health.mode {
        SMS20_MODE_FINITE_TIME => bits::MODE_FINITE_TIME,
        SMS20_MODE_STATION_KEEPING => bits::MODE_STATION_KEEPING,
        SMS20_MODE_INFINITE_HORIZON => bits::MODE_INFINITE_HORIZON,
        SMS20_MODE_LQR => bits::MODE_LQR,
        _ => health::LAW_ERROR,
    };
    match c.health.gain_state {
        SMS20_GAIN_HELD => flags |= bits::GAIN_HELD,
        SMS20_GAIN_FALLBACK => flags |= bits::GAIN_FALLBACK | health::LAW_FALLBACK,
        _ => {}
    }
    if c.status != SMS20_OK || c.check != flight_image::link::check::OK {
        flags |= health::LAW_ERROR;
    }
    Health {
        flags,
        iterations: c.previous_instructions,
        residual: 0.0,
        time_to_go,
        ..Health::NOMINAL
    }
    // The image's u64::MAX means no gain was ever received (Health v3: the age without its bit).
    .with_gain_age_ticks((c.health.gain_age_ticks != u64::MAX).then_some(c.health.gain_age_ticks))
}
