//! `sms-plant`: the plant process. Owns the clock of the rehearsal.
//!
//! Tick loop (period T, absolute grid `t0 + k T`):
//! 1. `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` to the tick; record the wake-up lateness.
//!    A wake-up later than a whole period skips the missed grid points (the simulation does one
//!    step per executed tick; simulated time never jumps).
//! 2. Take the command that answers the previous tick's state (`seq_echo == k - 1`, same
//!    session): if valid, apply it; if it withheld its command (rejected state), apply the safe
//!    command; if it is missing, hold the last valid one for `--hold-ticks` ticks (default 3) and
//!    then apply the safe command. Older answers arriving now are counted as late commands.
//! 3. Advance the plant by one step with that command held (zero-order hold) and publish state k.
//! 4. Poll for the answer for up to `--answer-window-us` (measures the round trip precisely),
//!    then sleep to the next tick. An answer that comes later is still applied at the next tick
//!    if it arrives before that tick's wake-up.
//!
//! Everything the loop records lives in memory allocated before the clock starts; the files
//! (`trajectory.csv`, `timing.csv`, `plant-stats.json`) are written after the run.

mod inbox;
mod ticks;

use crate::laws::seams::{SafeCommand, SafeCommandError};
use crate::messages::{health, status, StateMsg};
use crate::option_error::OptionError;
use crate::records::{
    write_json, write_timing_csv, write_trajectory_csv, Corruption, PlantExit, PlantStats,
    RecordError,
};
use crate::rig_choice::{build, RigArgs, RigError};
use crate::timing::{
    install_stop_handler, now_ns, setup_realtime, sleep_ns, stop_requested, RtRequest,
};
use crate::transport::{open_plant, quiet_iceoryx_logs, PlantPorts, TransportError};
use std::io::Write as _;
use std::path::PathBuf;
use ticks::{Clock, TickLoop};

/// Missing commands held before the safe command. Three ticks at 1 kHz: the operating system's
/// wake-up lateness on the development host reaches a few milliseconds at p99.9 (issue 13's
/// measurement, in `README.md`, "Timing loop"), so one or two missing answers are usually the
/// host, not the controller, and holding the last command (a few ms old on a 10 s manoeuvre)
/// rides through them; a dead or stalled controller is still caught within 3 ms + one tick, and
/// the plant applies the safe command from then on.
pub const DEFAULT_HOLD_TICKS: u32 = 3;

/// The clock's busy tail: sleep until 75 us before a tick, then spin to it, so that the kernel's
/// ordinary wake-up latency falls inside the tail (the interleaved comparison with and without
/// it is in `README.md`, "Evidence"). Cost: 75 us of spinning per period, 7.5 % of the plant's
/// CPU at 1 kHz.
pub const DEFAULT_WAKE_SPIN_US: u64 = 75;

/// Why `sms-plant` could not run (exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum PlantProcessError {
    #[error(transparent)]
    Option(#[from] OptionError),
    #[error(transparent)]
    SafeCommand(#[from] SafeCommandError),
    #[error("{}: {source}", path.display())]
    OutputDirectory {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Rig(#[from] RigError),
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error(transparent)]
    Records(#[from] RecordError),
}

/// A `--corrupt` value that is not `TICK:nan|inf|range`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CorruptSpecError {
    #[error("--corrupt: expected TICK:nan|inf|range, got `{0}`")]
    Shape(String),
    #[error("--corrupt: tick `{tick}`: {reason}")]
    Tick { tick: String, reason: String },
    #[error("--corrupt: kind `{0}` is not nan, inf or range")]
    Kind(String),
}

fn parse_corruption(s: &str) -> Result<(u64, Corruption), CorruptSpecError> {
    let (tick, kind) = s
        .split_once(':')
        .ok_or_else(|| CorruptSpecError::Shape(s.to_string()))?;
    let tick: u64 = tick
        .parse()
        .map_err(|e: std::num::ParseIntError| CorruptSpecError::Tick {
            tick: tick.to_string(),
            reason: e.to_string(),
        })?;
    let kind = match kind {
        "nan" => Corruption::Nan,
        "inf" => Corruption::Inf,
        "range" => Corruption::OutOfRange,
        _ => return Err(CorruptSpecError::Kind(kind.to_string())),
    };
    Ok((tick, kind))
}

/// Command line of `sms-plant`.
#[derive(clap::Parser, Debug, Clone)]
#[command(
    name = "sms-plant",
    about = "Plant process of the HIL rehearsal: fixed-rate clock, zero-order hold, safe command"
)]
pub struct PlantArgs {
    /// Service prefix of this rehearsal (must match the controller's).
    #[arg(long, default_value = "sms")]
    pub prefix: String,
    /// Tick rate in Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Number of integration steps (ticks after tick 0).
    #[arg(long, default_value_t = 10_000)]
    pub ticks: u64,
    /// Directory for trajectory.csv, timing.csv and plant-stats.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Safe command: `zero`, `hold-last` or 20 comma-separated generalized forces.
    #[arg(long, default_value = "zero")]
    pub safe: String,
    /// Consecutive missing commands during which the last valid command is held before the safe
    /// command is applied (default 3; see `DEFAULT_HOLD_TICKS`).
    #[arg(long, default_value_t = DEFAULT_HOLD_TICKS)]
    pub hold_ticks: u32,
    /// Sleep until this long before each tick, then spin to it (0: sleep to the tick itself;
    /// default `DEFAULT_WAKE_SPIN_US`).
    #[arg(long, default_value_t = DEFAULT_WAKE_SPIN_US)]
    pub wake_spin_us: u64,
    /// How long to poll for the answer after publishing a state (microseconds, capped at T/2).
    #[arg(long, default_value_t = 250)]
    pub answer_window_us: u64,
    /// How long to wait for a controller at start (seconds).
    #[arg(long, default_value_t = 10.0)]
    pub connect_timeout_s: f64,
    /// Corrupt the state published at TICK: `TICK:nan`, `TICK:inf` or `TICK:range` (repeatable).
    #[arg(long = "corrupt", value_parser = parse_corruption)]
    pub corrupt: Vec<(u64, Corruption)>,
    /// SCHED_FIFO priority (omit to stay SCHED_OTHER).
    #[arg(long)]
    pub rt_priority: Option<i32>,
    /// CPU to pin the process to.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Lock all memory (mlockall).
    #[arg(long)]
    pub mlock: bool,
    /// Plant and law selection.
    #[command(flatten)]
    pub rig: RigArgs,
}

impl PlantExit {
    /// The process exit code of this ending.
    pub fn code(self) -> i32 {
        match self {
            PlantExit::Finished => 0,
            PlantExit::Terminated => 130,
            PlantExit::PlantFault => 5,
        }
    }
}

/// Why the plant stopped before its clock started (exit code in brackets).
enum NotStarted {
    /// SIGTERM / SIGINT (130).
    Stopped,
    /// No controller, or no answer to the arming state, in time (4).
    NoController,
}

impl NotStarted {
    fn code(self) -> i32 {
        match self {
            NotStarted::Stopped => 130,
            NotStarted::NoController => 4,
        }
    }
}

fn publish(ports: &PlantPorts, mut msg: StateMsg) -> Result<u64, TransportError> {
    let sample = ports
        .states
        .loan_uninit()
        .map_err(|e| TransportError::Send {
            what: "loan state sample",
            detail: format!("{e:?}"),
        })?;
    let pub_ns = now_ns();
    msg.pub_ns = pub_ns;
    sample
        .write_payload(msg)
        .send()
        .map_err(|e| TransportError::Send {
            what: "send state",
            detail: format!("{e:?}"),
        })?;
    // Wake a controller blocked on the event; one that polls ignores it. A failed notification
    // only costs that controller its wake-up (it times out and looks at the states anyway).
    let _ = ports.state_ready.notify();
    Ok(pub_ns)
}

/// Runs the plant process; returns its exit code.
pub fn run(args: PlantArgs) -> i32 {
    match run_inner(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("sms-plant: error: {e}");
            2
        }
    }
}

fn run_inner(args: PlantArgs) -> Result<i32, PlantProcessError> {
    install_stop_handler();
    quiet_iceoryx_logs();
    check_rate(args.rate_hz)?;
    let safe = SafeCommand::parse(&args.safe)?;
    std::fs::create_dir_all(&args.out).map_err(|e| PlantProcessError::OutputDirectory {
        path: args.out.clone(),
        source: e,
    })?;
    let period_ns = (1e9 / args.rate_hz).round() as u64;
    let clock = Clock {
        period_ns,
        dt: 1.0 / args.rate_hz,
        answer_window_ns: (args.answer_window_us * 1000).min(period_ns / 2),
        wake_spin_ns: (args.wake_spin_us * 1000).min(period_ns / 2),
        ticks: args.ticks,
    };

    let rt = setup_realtime(&RtRequest {
        fifo_priority: args.rt_priority,
        lock_memory: args.mlock,
        cpu: args.cpu,
    });
    eprintln!("sms-plant: real-time set-up: {}", rt.summary());

    let rig = build(&args.rig)?;
    drop(rig.law);
    // Everything the loop writes is allocated here.
    let mut run = TickLoop::new(&args, clock, safe, rig.plant);

    let ports = open_plant(&args.prefix)?;
    let session = (now_ns() << 16) ^ ((std::process::id() as u64) << 1) | 1;
    let connect_deadline = now_ns() + (args.connect_timeout_s * 1e9) as u64;
    if let Some(why) = connect_and_arm(&ports, &args, &run, session, connect_deadline)? {
        return Ok(why.code());
    }

    let t0 = now_ns() + 2 * period_ns;
    println!(
        "sms-plant: started t0_ns={t0} period_ns={period_ns} ticks={} session={session}",
        clock.ticks
    );
    let _ = std::io::stdout().flush();

    let exit = run.run(&ports, session, t0)?;
    run.linger(&ports, session);
    let stats = run.stats(&args, rt, t0, session, exit);
    write_outputs(&args, &run, &stats)?;
    drop(ports);
    Ok(exit.code())
}

/// `--rate-hz` of the plant and of `sms-hil`: a finite rate in [1, 100000] Hz.
pub fn check_rate(rate_hz: f64) -> Result<(), OptionError> {
    if rate_hz.is_finite() && (1.0..=100_000.0).contains(&rate_hz) {
        Ok(())
    } else {
        Err(OptionError::new("--rate-hz", "in [1, 100000]", rate_hz))
    }
}

/// Waits for a controller, then hand-shakes (the arming state and its acknowledgement) so that
/// the first tick already has a listener whose law is armed.
fn connect_and_arm(
    ports: &PlantPorts,
    args: &PlantArgs,
    run: &TickLoop,
    session: u64,
    deadline_ns: u64,
) -> Result<Option<NotStarted>, TransportError> {
    while !ports.controller_attached() {
        if stop_requested() {
            return Ok(Some(NotStarted::Stopped));
        }
        if now_ns() > deadline_ns {
            eprintln!(
                "sms-plant: no controller attached to prefix `{}`",
                args.prefix
            );
            return Ok(Some(NotStarted::NoController));
        }
        sleep_ns(1_000_000);
    }
    let (q0, qd0) = run.plant_state();
    let msg = StateMsg {
        seq: 0,
        session,
        t: 0.0,
        q: q0,
        qd: qd0,
        status: status::ARMING,
        reserved: 0,
        period_ns: run.clock().period_ns,
        tick_ns: 0,
        pub_ns: 0,
    };
    let mut last_arm_ns = 0;
    loop {
        if stop_requested() {
            return Ok(Some(NotStarted::Stopped));
        }
        let now = now_ns();
        if now > deadline_ns {
            eprintln!("sms-plant: controller attached but never answered the arming state");
            return Ok(Some(NotStarted::NoController));
        }
        if now - last_arm_ns > 5_000_000 {
            publish(ports, msg)?;
            last_arm_ns = now;
        }
        let mut armed = false;
        while let Ok(Some(s)) = ports.commands.receive() {
            let c = *s.payload();
            if c.session_echo == session && c.health.flags & health::ARMING_ACK != 0 {
                armed = true;
            }
        }
        if armed {
            return Ok(None);
        }
        sleep_ns(100_000);
    }
}

fn write_outputs(args: &PlantArgs, run: &TickLoop, stats: &PlantStats) -> Result<(), RecordError> {
    write_trajectory_csv(&args.out.join("trajectory.csv"), run.trajectory())?;
    write_timing_csv(&args.out.join("timing.csv"), run.timing())?;
    write_json(&args.out.join("plant-stats.json"), stats)
}
