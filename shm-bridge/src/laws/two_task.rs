//! The two-task flight law of issue 13 (items 3 and 4), behind the bridge's [`FlightLaw`] seam:
//! a command task that answers every state within microseconds with the newest gain, beside a
//! gain task that solves continuously from the newest state. The pieces are the controller's
//! (`controller::control`: `GainSolver`, `CommandLaw`, the seqlock `GainHandover`; see the notes
//! in `control/mod.rs`); this file only runs them on two threads of one CPU.
//!
//! - Command task (the caller of [`FlightLaw::step`], `sms-flight`'s main thread at its
//!   SCHED_FIFO priority P): check the state (the one check), write the checked state into the
//!   controller's `StateHandover`, `CommandLaw::refresh` from the gain hand-over,
//!   `CommandLaw::command`. No lock, no allocation, no wait.
//! - Gain task (a thread at SCHED_FIFO P - 1 on the same CPU, started at arming): read the newest
//!   checked state from the state hand-over, `GainSolver::solve`, pad to `--gain-min-ms`
//!   (rehearsing a slower flight computer: the gain is as old as it would be there), publish
//!   through the gain hand-over (or report the failure), rest, again.
//!
//! Both hand-overs are the controller's seqlock (`handover::SeqLock`; Boehm, MSPC 2012,
//! section 5): the writer never waits, a reader that meets a write in progress retries or keeps
//! what it has. The command task preempts the gain task on one CPU, so the command task is
//! never the one that waits.
//!
//! Why the gain task rests after each solve ([`REST_FRACTION`]): the kernel gives SCHED_FIFO
//! threads 950 ms of each second (`sched_rt_runtime_us`); a CPU whose real-time threads never
//! sleep is throttled for the remaining 50 ms, the command thread with it. Resting a tenth of
//! each solve keeps the CPU's real-time load under about 91 %.

use crate::laws::seams::{clamp_command, ArmingError, FlightLaw};
use crate::messages::robot_bits as bits;
use crate::messages::{health, Health, DOF};
use crate::records::GainTaskStats;
use crate::timing::{now_ns, sleep_ns};
use controller::control::arming::{self, ArmError};
use controller::control::command::CommandLaw;
use controller::control::gain::Stamp;
use controller::control::gain_solver::GainSolver;
use controller::control::handover::GainHandover;
use controller::control::health::{CommandHealth, GainSource};
use controller::control::state_handover::StateHandover;
use controller::State;
use nalgebra::SVector;
use plant_sim::stats::Percentiles;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

/// States of the 20-DoF robot: [q; qd].
const NX: usize = 2 * DOF;
/// The robot's gain solver.
pub type Solver = GainSolver<DOF, NX, 80>;

/// The gain task rests this fraction of each solve's wall time before the next (see the module
/// notes: it keeps the CPU out of the kernel's real-time throttling).
pub const REST_FRACTION: f64 = 0.1;
/// The gain task's poll interval while no newer state has arrived.
const IDLE_POLL_NS: u64 = 50_000;
/// Samples kept (one per command or per solve: 17 minutes at 1 kHz).
const SAMPLE_LIMIT: usize = 1 << 20;

/// What the two tasks share.
#[derive(Default)]
struct Shared {
    handover: GainHandover<DOF, NX>,
    state: StateHandover<DOF>,
    stop: AtomicBool,
}

/// What the gain task recorded, handed back when it is joined.
#[derive(Default)]
struct GainRecord {
    /// Solve wall time with the padding, ns.
    solve_ns: Vec<u64>,
    /// The solver's own part, ns.
    solver_ns: Vec<u64>,
    solves: u64,
    failed: u64,
    published: u64,
    start_ns: u64,
    end_ns: u64,
    sched: String,
}

/// Which gain each command used.
#[derive(Default)]
struct SourceCounts {
    fresh: u64,
    held: u64,
    fallback: u64,
    safe: u64,
}

/// The two-task law of a scenario (built by [`crate::laws::scenario`]).
pub struct TwoTaskLaw {
    law: CommandLaw<DOF, NX>,
    /// The solver until arming moves it to the gain task.
    solver: Option<Box<Solver>>,
    shared: Arc<Shared>,
    gain_task: Option<JoinHandle<GainRecord>>,
    gain_min_ns: u64,
    max_abs_u: Option<[f64; DOF]>,
    tf: f64,
    /// Commands so far: the tick count of the stamps.
    ticks: u64,
    gain_age_ticks: Vec<u64>,
    sources: SourceCounts,
    stats: Option<GainTaskStats>,
}

impl TwoTaskLaw {
    pub fn new(
        solver: Box<Solver>,
        law: CommandLaw<DOF, NX>,
        gain_min_ms: f64,
        max_abs_u: Option<[f64; DOF]>,
    ) -> TwoTaskLaw {
        let tf = solver.config().tf;
        TwoTaskLaw {
            law,
            solver: Some(solver),
            shared: Arc::new(Shared::default()),
            gain_task: None,
            gain_min_ns: (gain_min_ms.max(0.0) * 1e6) as u64,
            max_abs_u,
            tf,
            ticks: 0,
            // Allocated at arming: the plant and sms-hil build the rig too, and drop the law.
            gain_age_ticks: Vec::new(),
            sources: SourceCounts::default(),
            stats: None,
        }
    }

    /// Stops and joins the gain task, and summarises both tasks (once; later calls return the
    /// same summary).
    fn stop_gain_task(&mut self) -> Option<GainTaskStats> {
        if let Some(h) = self.gain_task.take() {
            self.shared.stop.store(true, Ordering::Relaxed);
            let rec = h.join().unwrap_or_else(|_| GainRecord {
                sched: "the gain task panicked".into(),
                ..GainRecord::default()
            });
            self.stats = Some(self.summary(&rec));
        }
        self.stats.clone()
    }

    fn summary(&self, rec: &GainRecord) -> GainTaskStats {
        let us =
            |v: &[u64]| Percentiles::of(&v.iter().map(|&n| n as f64 * 1e-3).collect::<Vec<_>>());
        let ages: Vec<f64> = self.gain_age_ticks.iter().map(|&a| a as f64).collect();
        let run_s = rec.end_ns.saturating_sub(rec.start_ns) as f64 * 1e-9;
        GainTaskStats {
            gain_min_ms: self.gain_min_ns as f64 * 1e-6,
            solves: rec.solves,
            failed_solves: rec.failed,
            gains_published: rec.published,
            gains_per_s: if run_s > 0.0 {
                rec.published as f64 / run_s
            } else {
                0.0
            },
            gain_solve_us: us(&rec.solve_ns),
            gain_solver_only_us: us(&rec.solver_ns),
            gain_age_ticks: Percentiles::of(&ages),
            gain_age_max_ticks: self.gain_age_ticks.iter().copied().max().unwrap_or(0),
            fresh_commands: self.sources.fresh,
            held_commands: self.sources.held,
            fallback_commands: self.sources.fallback,
            safe_commands: self.sources.safe,
            max_gain_age_s: self.law.options().max_gain_age_s,
            gain_thread_sched: rec.sched.clone(),
        }
    }

    fn record(&mut self, h: &CommandHealth) {
        match h.source {
            Some(GainSource::Fresh) => self.sources.fresh += 1,
            Some(GainSource::Held { .. }) => self.sources.held += 1,
            Some(GainSource::Fallback) => self.sources.fallback += 1,
            None => self.sources.safe += 1,
        }
        if let Some(a) = h.gain_age {
            if self.gain_age_ticks.len() < SAMPLE_LIMIT {
                self.gain_age_ticks.push(a.ticks);
            }
        }
    }
}

impl Drop for TwoTaskLaw {
    fn drop(&mut self) {
        let _ = self.stop_gain_task();
    }
}

impl FlightLaw for TwoTaskLaw {
    /// Arming, before the clock runs (`arming::arm`: the LQR fallback of the arming state, the
    /// cold solve of that state, the first gain), then the gain task starts warm (also when
    /// arming failed: it then solves from the first state).
    fn prepare(&mut self, t: f64, q: &[f64; DOF], qd: &[f64; DOF]) -> Result<(), ArmingError> {
        let Some(mut solver) = self.solver.take() else {
            return Ok(());
        };
        self.gain_age_ticks.reserve_exact(SAMPLE_LIMIT);
        let armed = arm(&mut solver, &mut self.law, t, &State::from_arrays(q, qd));
        let shared = Arc::clone(&self.shared);
        let pad = self.gain_min_ns;
        let spawned = std::thread::Builder::new()
            .name("gain".into())
            .stack_size(16 << 20)
            .spawn(move || gain_task(solver, &shared, pad));
        match spawned {
            Ok(h) => self.gain_task = Some(h),
            Err(e) => {
                eprintln!("sms-flight: cannot start the gain task: {e}; the arming gain is held")
            }
        }
        armed
    }

    fn step(&mut self, t: f64, q: &[f64; DOF], qd: &[f64; DOF], u: &mut [f64; DOF]) -> Health {
        if self.solver.is_some() {
            // Never armed (a controller restarted mid-run sees no arming state): arm on this
            // state, a cold solve inside this tick, as the single-task law's first step.
            if let Err(e) = self.prepare(t, q, qd) {
                eprintln!("sms-flight: {e}");
            }
        }
        let x = State::from_arrays(q, qd);
        let now = Stamp {
            tick: self.ticks,
            t,
        };
        self.ticks += 1;
        let checked = x.check(now);
        // The command task is the state hand-over's one writer (the guard is taken per tick:
        // the law cannot hold a borrow of the shared part between ticks).
        if let (Ok(state), Some(mut w)) = (checked, self.shared.state.writer()) {
            w.write(state);
        }
        self.law.refresh(&self.shared.handover);
        let mut uv = SVector::<f64, DOF>::zeros();
        let h = match checked {
            Ok(state) => self.law.command(state, &mut uv),
            Err(e) => self.law.safe_command(now, e, &mut uv),
        };
        self.record(&h);
        u.copy_from_slice(uv.as_slice());
        clamp_command(u, self.max_abs_u.as_ref());
        command_health(&h, self.tf - t)
    }

    fn finish(&mut self) -> Option<GainTaskStats> {
        self.stop_gain_task()
    }
}

/// The bridge's health word of one command: the mode's bit, the gain's source and its age in
/// ticks; the safe command withholds (`LAW_ERROR`). Also the health of the in-process
/// reference ([`crate::laws::two_rate`]).
pub fn command_health(h: &CommandHealth, time_to_go: f64) -> Health {
    let mut flags = bits::of_mode(h.mode);
    match h.source {
        Some(GainSource::Held { .. }) => flags |= bits::GAIN_HELD,
        Some(GainSource::Fallback) => flags |= bits::GAIN_FALLBACK | health::LAW_FALLBACK,
        _ => {}
    }
    Health {
        flags,
        iterations: 0,
        residual: 0.0,
        time_to_go,
        ..Health::NOMINAL
    }
    .with_gain_age_ticks(h.gain_age.map(|a| a.ticks))
}

/// Arm the two laws' pieces at the arming state (the controller's one arming,
/// [`arming::arm`]); the error says which stage failed.
fn arm(
    solver: &mut Solver,
    law: &mut CommandLaw<DOF, NX>,
    t: f64,
    x: &State<DOF>,
) -> Result<(), ArmingError> {
    x.check(Stamp { tick: 0, t })
        .map_err(ArmError::State)
        .and_then(|state| arming::arm(solver, law, state))
        .map(|_| ())
        .map_err(ArmingError::Controller)
}

/// The gain task's scheduling: one SCHED_FIFO priority below the command task when that runs
/// under SCHED_FIFO (a spawned thread inherits its creator's policy, priority and CPU).
fn lower_own_priority() -> String {
    // SAFETY: queries and sets the calling thread's own scheduling; `param` is a valid pointer.
    unsafe {
        let mut param: libc::sched_param = std::mem::zeroed();
        if libc::sched_getscheduler(0) != libc::SCHED_FIFO
            || libc::sched_getparam(0, &mut param) != 0
        {
            return "SCHED_OTHER (the command task is not SCHED_FIFO)".into();
        }
        let prio = (param.sched_priority - 1).max(1);
        param.sched_priority = prio;
        if libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0 {
            format!("SCHED_FIFO priority {prio}")
        } else {
            format!(
                "SCHED_FIFO priority {} (lowering failed: {})",
                prio + 1,
                std::io::Error::last_os_error()
            )
        }
    }
}

/// The gain task: solve from the newest state not yet solved, pad, publish, rest; until stopped.
fn gain_task(mut solver: Box<Solver>, shared: &Shared, pad_ns: u64) -> GainRecord {
    let mut rec = GainRecord {
        solve_ns: Vec::with_capacity(SAMPLE_LIMIT / 8),
        solver_ns: Vec::with_capacity(SAMPLE_LIMIT / 8),
        sched: lower_own_priority(),
        start_ns: now_ns(),
        ..GainRecord::default()
    };
    let Some(mut publisher) = shared.handover.publisher() else {
        rec.sched.push_str("; no publisher (a second gain task?)");
        return rec;
    };
    let mut last: Option<u64> = None;
    while !shared.stop.load(Ordering::Relaxed) {
        let snapshot = match shared.state.read() {
            Some(s) if Some(s.at().tick) != last => s,
            _ => {
                sleep_ns(IDLE_POLL_NS);
                continue;
            }
        };
        last = Some(snapshot.at().tick);
        let c0 = now_ns();
        let solved = solver.solve(snapshot.checked());
        let c1 = now_ns();
        while now_ns() < c0 + pad_ns {
            std::hint::spin_loop();
        }
        match (solved, solver.gain()) {
            (Ok(_), Some(g)) => {
                publisher.publish(g);
                rec.published += 1;
            }
            _ => {
                publisher.report_failure();
                rec.failed += 1;
            }
        }
        rec.solves += 1;
        let c2 = now_ns();
        if rec.solve_ns.len() < SAMPLE_LIMIT {
            rec.solve_ns.push(c2 - c0);
            rec.solver_ns.push(c1 - c0);
        }
        sleep_ns(((c2 - c0) as f64 * REST_FRACTION) as u64);
    }
    rec.end_ns = now_ns();
    rec
}
