//! `sms-hil`: runs one rehearsal. Cleans stale iceoryx2 resources, starts `sms-plant` and
//! `sms-flight`, injects the requested faults, stops both, and writes `hil-report.json`, the
//! latency figure and a verdict.

mod procs;
mod summary;

use crate::faults::{FaultKind, FaultSpec, InjectedFault};
use crate::flight::WaitMode;
use crate::in_process::simulate;
use crate::latency_figure::FigureError;
use crate::laws::seams::{PlantError, SafeCommand, SafeCommandError};
use crate::messages::DOF;
use crate::option_error::OptionError;
use crate::plant::check_rate;
use crate::records::{
    read_json_if_present, read_timing_csv, read_trajectory_csv, CleanupReport, FlightStats,
    GainTaskStats, NodeEntry, PlantStats, RecordError, TrajectoryRow,
};
use crate::report::{analyze, two_rate_of, FlightRun, RunData, TwoRateRun};
use crate::rig_choice::{build, build_two_rate, Rig, RigArgs, RigError};
use crate::timing::{now_ns, sleep_ns, stop_supervising_at_fifo, supervise_at_fifo};
use crate::transport::{
    alive_nodes_with_prefix, cleanup_dead_nodes, nodes_with_prefix, quiet_iceoryx_logs,
    TransportError,
};
use procs::{parse_cpus, Launcher, Proc, Procs};
use std::path::{Path, PathBuf};
use std::sync::mpsc;

/// Command line of `sms-hil`.
#[derive(clap::Parser, Debug, Clone)]
#[command(
    name = "sms-hil",
    about = "Two-process HIL rehearsal over iceoryx2: plant and flight controller at a fixed rate, with deadline evidence and fault injection"
)]
pub struct HilArgs {
    /// Scenario file to fly (the real plant and controller); same as `--scenario`. Without one
    /// the rehearsal runs the demonstration pair (double integrators and a PD law).
    #[arg(value_name = "SCENARIO")]
    pub scenario_file: Option<PathBuf>,
    /// Output directory (hil-report.json, latency.png, trajectory.csv, timing.csv, logs).
    #[arg(long)]
    pub out: PathBuf,
    /// Tick rate in Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Simulated (and wall-clock) duration in seconds.
    #[arg(long, default_value_t = 10.0)]
    pub duration_s: f64,
    /// Service prefix; rehearsals with different prefixes share nothing.
    #[arg(long, default_value = "sms")]
    pub prefix: String,
    /// Fault to inject (repeatable): kill-controller@T, stall-controller@T:D,
    /// restart-controller@T:D, kill-plant@T, kill-all@T, nan-state@T, inf-state@T, range-state@T
    /// (seconds after the first tick).
    #[arg(long = "fault", value_parser = FaultSpec::parse)]
    pub faults: Vec<FaultSpec>,
    /// Safe command of the plant: `zero`, `hold-last` or 20 comma-separated forces.
    #[arg(long, default_value = "zero")]
    pub safe: String,
    /// Missing commands during which the plant holds the last valid one before the safe command.
    #[arg(long, default_value_t = crate::plant::DEFAULT_HOLD_TICKS)]
    pub hold_ticks: u32,
    /// The plant's clock sleeps until this long before each tick, then spins to it (0: off).
    #[arg(long, default_value_t = crate::plant::DEFAULT_WAKE_SPIN_US)]
    pub wake_spin_us: u64,
    /// Compute budget per control step in microseconds (0: half the period).
    #[arg(long, default_value_t = 0)]
    pub compute_budget_us: u64,
    /// Do not ask for SCHED_FIFO, mlockall and CPU pinning.
    #[arg(long)]
    pub no_rt: bool,
    /// CPUs to pin the plant and the controller to, `PLANT,FLIGHT`, or `none` (needs 2 CPUs).
    #[arg(long, default_value = "0,1")]
    pub cpus: String,
    /// SCHED_FIFO priority of the controller (the plant gets one more).
    #[arg(long, default_value_t = 50)]
    pub rt_priority: i32,
    /// How the controller waits for states.
    #[arg(long, value_enum, default_value_t = WaitMode::Event)]
    pub wait: WaitMode,
    /// Hybrid wait: the controller starts busy-polling this long before the next state is due.
    #[arg(long, default_value_t = 200)]
    pub guard_us: u64,
    /// Periods without a state after which the controller declares the plant lost.
    #[arg(long, default_value_t = 3)]
    pub plant_timeout_ticks: u32,
    /// Silence after plant loss after which the controller exits.
    #[arg(long, default_value_t = 1000)]
    pub lost_exit_ms: u64,
    /// Directory holding sms-plant and sms-flight (default: next to sms-hil).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
    /// Skip the PNG figure.
    #[arg(long)]
    pub no_plot: bool,
    /// After the rehearsal, also write OUT/index.html: one self-contained page (opens offline)
    /// with the robot in 3D, the verdict, the deadline histograms, modes and gain sources.
    #[arg(long)]
    pub view: bool,
    /// Run nothing: write OUT/index.html of the rehearsal already in OUT.
    #[arg(long)]
    pub view_only: bool,
    /// Plant and law selection (forwarded to both processes).
    #[command(flatten)]
    pub rig: RigArgs,
}

/// A scheduled action on the children; the index is the fault's.
#[derive(Debug, Clone, Copy)]
enum Act {
    KillFlight(usize),
    StopFlight(usize),
    ContFlight(usize),
    RestartFlight(usize),
    KillPlant(usize),
    KillAll(usize),
}

/// The checked options of a rehearsal.
struct Plan {
    args: HilArgs,
    safe: SafeCommand,
    rig: Rig,
    ticks: u64,
    period_ns: u64,
    budget_ns: u64,
    bin_dir: PathBuf,
}

/// How the supervised run ended.
#[derive(Default)]
struct Ending {
    /// Nodes of the prefix left after a `kill-all`.
    stale_after_kill: Option<Vec<NodeEntry>>,
    /// The plant did not end within its run time and a margin.
    timed_out: bool,
}

/// Why a rehearsal could not run (`sms-hil` exits with 2; a rehearsal that ran and failed a
/// check exits with 1 and has its report).
#[derive(Debug, thiserror::Error)]
pub enum HilError {
    #[error(transparent)]
    Option(#[from] OptionError),
    #[error(transparent)]
    SafeCommand(#[from] SafeCommandError),
    #[error("give the scenario once: as SCENARIO or as --scenario")]
    ScenarioTwice,
    #[error("--fault {kind}@{at_s}: must end before the run does (--duration-s {duration_s})")]
    FaultAfterEnd {
        kind: &'static str,
        at_s: f64,
        duration_s: f64,
    },
    #[error("--cpus: expected PLANT,FLIGHT or none, got `{0}`")]
    Cpus(String),
    #[error("--cpus: expected two CPU numbers below {ncpu}, got `{text}`")]
    CpusAvailable { text: String, ncpu: usize },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot locate the directory of sms-hil: {0}")]
    BinDir(String),
    #[error("cannot start {}: {source}", program.display())]
    Start {
        program: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("prefix `{prefix}` is in use by running processes {pids:?}; choose another --prefix")]
    PrefixInUse { prefix: String, pids: Vec<i64> },
    #[error("sms-plant ended before its clock started (see {})", log.display())]
    PlantEndedBeforeClock { log: PathBuf },
    #[error("sms-plant did not start its clock within 20 s")]
    ClockTimeout,
    #[error("no controller was started")]
    NoController,
    #[error("the plant was not started")]
    NoPlant,
    #[error(transparent)]
    Rig(#[from] RigError),
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error(transparent)]
    Records(#[from] RecordError),
    #[error(transparent)]
    Figure(#[from] FigureError),
    /// The in-process reference run's plant failed.
    #[error("in-process reference run: {0}")]
    Reference(#[from] PlantError),
    /// The rehearsal's page (`--view`, `--view-only`): the file and what is wrong with it.
    #[error("rehearsal page: {0}")]
    Page(#[from] crate::view::PageError),
}

/// Runs `sms-hil`; returns its exit code (0: every check passed, 1: a check failed, 2: error).
pub fn run(args: HilArgs) -> i32 {
    match run_inner(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("sms-hil: error: {e}");
            2
        }
    }
}

fn run_inner(args: HilArgs) -> Result<i32, HilError> {
    if args.view_only {
        crate::view::write_and_say(&args.out)?;
        return Ok(0);
    }
    quiet_iceoryx_logs();
    let plan = plan(args)?;
    let a = &plan.args;
    let cleanup = clean_stale_resources(&a.prefix)?;
    let (mut injected, corrupt) = injected_faults(a, plan.ticks);
    let launcher = Launcher {
        bin_dir: plan.bin_dir.clone(),
        out: a.out.clone(),
        args: a.clone(),
        cpus: parse_cpus(
            &a.cpus,
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
        )?,
    };
    let (plant, lines) = launcher.spawn_plant(plan.ticks, &corrupt)?;
    let mut procs = Procs {
        plant: Some(plant),
        flights: vec![launcher.spawn_flight(0)?],
    };
    let t0 = wait_for_clock(&lines, &a.out)?;
    // Above the plant while the children run, back to SCHED_OTHER for the analysis (seconds of
    // CPU that other rehearsals on the machine must not wait for).
    let supervisor = (!a.no_rt).then(|| supervise_at_fifo(a.rt_priority + 2));
    let ending = supervise(&plan, &launcher, &mut procs, &mut injected, t0);
    stop_controllers(&mut procs, &injected, a.lost_exit_ms);
    stop_supervising_at_fifo();
    let data = collect(&plan, &mut procs, injected, cleanup, ending?, supervisor)?;
    let an = analyze(&data);
    summary::write_and_print(&plan.args, plan.ticks, plan.period_ns, plan.budget_ns, &an)?;
    if plan.args.view {
        crate::view::write_and_say(&plan.args.out)?;
    }
    Ok(if an.report.pass { 0 } else { 1 })
}

/// Checks the options, builds the rig once (a bad scenario fails here, before any process
/// starts) and clears the files of a previous run from the output directory.
fn plan(mut a: HilArgs) -> Result<Plan, HilError> {
    if let Some(path) = a.scenario_file.take() {
        if a.rig.scenario.as_ref().is_some_and(|s| *s != path) {
            return Err(HilError::ScenarioTwice);
        }
        // Children run from the same working directory, but an absolute path survives any change.
        let canonical = std::fs::canonicalize(&path).map_err(|e| HilError::Io {
            path: path.clone(),
            source: e,
        })?;
        a.rig.scenario = Some(canonical);
    }
    check_rate(a.rate_hz)?;
    if !(a.duration_s.is_finite() && a.duration_s > 0.0) {
        return Err(OptionError::new("--duration-s", "> 0", a.duration_s).into());
    }
    let safe = SafeCommand::parse(&a.safe)?;
    for f in &a.faults {
        if f.at_s + f.duration_s >= a.duration_s {
            return Err(HilError::FaultAfterEnd {
                kind: f.kind.name(),
                at_s: f.at_s,
                duration_s: a.duration_s,
            });
        }
    }
    let rig = build(&a.rig)?;
    let ticks = ((a.duration_s * a.rate_hz).round() as u64).max(1);
    let period_ns = (1e9 / a.rate_hz).round() as u64;
    let budget_ns = if a.compute_budget_us > 0 {
        a.compute_budget_us * 1000
    } else {
        period_ns / 2
    };
    std::fs::create_dir_all(&a.out).map_err(|e| HilError::Io {
        path: a.out.clone(),
        source: e,
    })?;
    remove_previous_outputs(&a.out);
    let bin_dir = match &a.bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()
            .map_err(|e| HilError::BinDir(e.to_string()))?
            .parent()
            .ok_or_else(|| HilError::BinDir("it has no parent directory".into()))?
            .to_path_buf(),
    };
    Ok(Plan {
        args: a,
        safe,
        rig,
        ticks,
        period_ns,
        budget_ns,
        bin_dir,
    })
}

/// Removes the files a rehearsal writes (and only those) from `out`.
fn remove_previous_outputs(out: &Path) {
    let Ok(rd) = std::fs::read_dir(out) else {
        return;
    };
    for e in rd.flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        let ours = matches!(
            n.as_str(),
            "trajectory.csv"
                | "timing.csv"
                | "plant-stats.json"
                | "hil-report.json"
                | "latency.png"
                | "plant.log"
        ) || (n.starts_with("flight-") && (n.ends_with(".json") || n.ends_with(".log")));
        if ours {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Phase 1: removes the stale resources of killed runs; refuses a prefix in use.
fn clean_stale_resources(prefix: &str) -> Result<CleanupReport, HilError> {
    let cleanup = cleanup_dead_nodes(prefix)?;
    if cleanup.dead_nodes_found > 0 {
        eprintln!(
            "sms-hil: removed stale resources of {} dead iceoryx2 nodes ({} of prefix `{}`){}",
            cleanup.removed,
            cleanup.dead_nodes_with_prefix,
            prefix,
            if cleanup.failed > 0 {
                format!(", {} failed", cleanup.failed)
            } else {
                String::new()
            }
        );
    }
    let alive = alive_nodes_with_prefix(prefix)?;
    if !alive.is_empty() {
        return Err(HilError::PrefixInUse {
            prefix: prefix.to_string(),
            pids: alive.iter().map(|n| n.pid).collect(),
        });
    }
    Ok(cleanup)
}

/// Phase 2: the faults to carry out; those carried by the plant (corrupted states) are given to
/// it at start as `(tick, kind)`.
fn injected_faults(a: &HilArgs, ticks: u64) -> (Vec<InjectedFault>, Vec<(u64, &'static str)>) {
    let mut injected: Vec<InjectedFault> = a
        .faults
        .iter()
        .map(|s| InjectedFault {
            spec: *s,
            inject_ns: None,
            resume_ns: None,
            old_pid: None,
            new_pid: None,
            tick: None,
        })
        .collect();
    let mut corrupt = Vec::new();
    for f in injected.iter_mut() {
        if let FaultKind::CorruptState(c) = f.spec.kind {
            let tick =
                ((f.spec.at_s * a.rate_hz).round() as u64).clamp(1, ticks.saturating_sub(1).max(1));
            f.tick = Some(tick);
            corrupt.push((tick, c.name()));
        }
    }
    (injected, corrupt)
}

/// Phase 3: waits for the plant's clock to start (`t0_ns=` on its stdout).
fn wait_for_clock(lines: &mpsc::Receiver<String>, out: &Path) -> Result<u64, HilError> {
    let start_deadline = now_ns() + 20_000_000_000;
    loop {
        match lines.recv_timeout(std::time::Duration::from_millis(10)) {
            Ok(line) => {
                if let Some(v) = line
                    .split_whitespace()
                    .find_map(|w| w.strip_prefix("t0_ns="))
                    .and_then(|v| v.parse::<u64>().ok())
                {
                    return Ok(v);
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(HilError::PlantEndedBeforeClock {
                    log: out.join("plant.log"),
                });
            }
        }
        if now_ns() > start_deadline {
            return Err(HilError::ClockTimeout);
        }
    }
}

/// The fault schedule from the plant's clock: (time, action), in time order.
fn schedule(injected: &[InjectedFault], t0: u64) -> Vec<(u64, Act)> {
    let mut actions: Vec<(u64, Act)> = Vec::new();
    for (i, f) in injected.iter().enumerate() {
        let at = t0 + (f.spec.at_s * 1e9) as u64;
        let until = at + (f.spec.duration_s * 1e9) as u64;
        match f.spec.kind {
            FaultKind::KillController => actions.push((at, Act::KillFlight(i))),
            FaultKind::StallController => {
                actions.push((at, Act::StopFlight(i)));
                actions.push((until, Act::ContFlight(i)));
            }
            FaultKind::RestartController => {
                actions.push((at, Act::KillFlight(i)));
                actions.push((until, Act::RestartFlight(i)));
            }
            FaultKind::KillPlant => actions.push((at, Act::KillPlant(i))),
            FaultKind::KillAll => actions.push((at, Act::KillAll(i))),
            FaultKind::CorruptState(_) => {}
        }
    }
    actions.sort_by_key(|x| x.0);
    actions
}

/// Phase 4: carries out the fault schedule until the plant ends (or a `kill-all` ends the run,
/// or the plant overruns its time by 15 s).
fn supervise(
    plan: &Plan,
    launcher: &Launcher,
    procs: &mut Procs,
    injected: &mut [InjectedFault],
    t0: u64,
) -> Result<Ending, HilError> {
    let actions = schedule(injected, t0);
    let mut next_action = 0;
    let run_end = t0 + (plan.ticks + 1) * plan.period_ns + 15_000_000_000;
    let mut ending = Ending::default();
    loop {
        let now = now_ns();
        let mut aborted = false;
        while next_action < actions.len() && actions[next_action].0 <= now {
            aborted |= act(actions[next_action].1, launcher, procs, injected)?;
            next_action += 1;
        }
        for f in procs.flights.iter_mut() {
            f.poll();
        }
        if aborted {
            if let Some(p) = procs.plant.as_mut() {
                p.wait_for(2_000_000_000);
            }
            for f in procs.flights.iter_mut() {
                f.wait_for(2_000_000_000);
            }
            ending.stale_after_kill = Some(nodes_with_prefix(&plan.args.prefix)?);
            return Ok(ending);
        }
        if procs.plant.as_mut().map(|p| p.poll()).unwrap_or(true) {
            return Ok(ending);
        }
        if now > run_end {
            ending.timed_out = true;
            if let Some(p) = procs.plant.as_mut() {
                p.stop(1_000_000_000);
            }
            return Ok(ending);
        }
        sleep_ns(1_000_000);
    }
}

/// Carries out one action; `true` when it ended the run (`kill-all`).
///
/// Each time recorded is taken after the signal was sent: sms-hil is an ordinary process on a
/// shared machine and can be preempted at any point, and a time taken before the signal would
/// move the fault earlier than it happened by however long that took (a stall of one period
/// there made a handled fault look one tick too slow).
fn act(
    act: Act,
    launcher: &Launcher,
    procs: &mut Procs,
    injected: &mut [InjectedFault],
) -> Result<bool, HilError> {
    match act {
        Act::KillFlight(i) => {
            let f = last_flight(procs)?;
            injected[i].old_pid = Some(f.pid);
            f.signal(libc::SIGKILL);
            injected[i].inject_ns = Some(now_ns());
        }
        Act::StopFlight(i) => {
            let f = last_flight(procs)?;
            injected[i].old_pid = Some(f.pid);
            f.signal(libc::SIGSTOP);
            injected[i].inject_ns = Some(now_ns());
            f.stopped = true;
        }
        Act::ContFlight(i) => {
            let f = last_flight(procs)?;
            f.signal(libc::SIGCONT);
            injected[i].resume_ns = Some(now_ns());
            f.stopped = false;
        }
        Act::RestartFlight(i) => {
            if let Some(f) = procs.flights.last_mut() {
                f.wait_for(200_000_000);
            }
            let n = procs.flights.len();
            let f = launcher.spawn_flight(n)?;
            injected[i].resume_ns = Some(now_ns());
            injected[i].new_pid = Some(f.pid);
            procs.flights.push(f);
        }
        Act::KillPlant(i) => {
            if let Some(p) = procs.plant.as_ref() {
                p.signal(libc::SIGKILL);
            }
            injected[i].inject_ns = Some(now_ns());
        }
        Act::KillAll(i) => {
            injected[i].old_pid = procs.flights.last().map(|f| f.pid);
            if let Some(p) = procs.plant.as_ref() {
                p.signal(libc::SIGKILL);
            }
            for f in &procs.flights {
                f.signal(libc::SIGKILL);
            }
            injected[i].inject_ns = Some(now_ns());
            return Ok(true);
        }
    }
    Ok(false)
}

fn last_flight(procs: &mut Procs) -> Result<&mut Proc, HilError> {
    procs.flights.last_mut().ok_or(HilError::NoController)
}

/// Phase 5: lets the controllers end by themselves (final state or plant loss), then stops
/// them.
fn stop_controllers(procs: &mut Procs, injected: &[InjectedFault], lost_exit_ms: u64) {
    let plant_killed = injected
        .iter()
        .any(|f| f.spec.kind == FaultKind::KillPlant && f.inject_ns.is_some());
    let grace = if plant_killed {
        (lost_exit_ms + 3000) * 1_000_000
    } else {
        3_000_000_000
    };
    for f in procs.flights.iter_mut() {
        if f.stopped {
            f.signal(libc::SIGCONT);
            f.stopped = false;
        }
    }
    let end = now_ns() + grace;
    for f in procs.flights.iter_mut() {
        let left = end.saturating_sub(now_ns());
        if !f.wait_for(left) {
            f.stop(1_000_000_000);
        }
    }
}

/// Phase 6: reads what the processes wrote and runs the in-process reference.
fn collect(
    plan: &Plan,
    procs: &mut Procs,
    injected: Vec<InjectedFault>,
    cleanup: CleanupReport,
    ending: Ending,
    supervisor_sched: Option<String>,
) -> Result<RunData, HilError> {
    let a = &plan.args;
    let plant_proc = procs.plant.as_mut().ok_or(HilError::NoPlant)?;
    plant_proc.poll();
    let mut plant_exit = plant_proc.exit.clone().unwrap_or_else(|| "running".into());
    if ending.timed_out {
        plant_exit = format!("timed out ({plant_exit})");
    }
    let plant_stats: Option<PlantStats> = read_stats(&a.out.join("plant-stats.json"));
    let timing = if a.out.join("timing.csv").exists() {
        read_timing_csv(&a.out.join("timing.csv"))?
    } else {
        vec![]
    };
    let traj = if a.out.join("trajectory.csv").exists() {
        read_trajectory_csv(&a.out.join("trajectory.csv"))?
    } else {
        vec![]
    };
    let mut flights = Vec::new();
    for f in &procs.flights {
        let stats: Option<FlightStats> = f.stats.as_deref().and_then(read_stats);
        flights.push(FlightRun {
            pid: f.pid,
            stats,
            exit: f.exit.clone().unwrap_or_else(|| "running".into()),
        });
    }
    // A two-task run is compared with the same law at two rates in process (final error: the
    // gain's age over the bridge depends on scheduling); any other run bit for bit.
    let two_rate_gains = flights
        .iter()
        .find_map(|f| f.stats.as_ref().and_then(|s| s.gain_task.as_ref()));
    let (reference, two_rate) = match (traj.is_empty(), plan.rig.two_tasks, two_rate_gains) {
        (true, _, _) => (None, None),
        (false, false, _) => (Some(reference_run(plan)?), None),
        (false, true, None) => (None, None),
        (false, true, Some(g)) => (None, Some(two_rate_run(plan, g)?)),
    };
    let mut target_q = [0.0; DOF];
    target_q.copy_from_slice(&plan.rig.target_q);
    Ok(RunData {
        prefix: a.prefix.clone(),
        description: plan.rig.description.clone(),
        rate_hz: a.rate_hz,
        period_ns: plan.period_ns,
        ticks_planned: plan.ticks,
        hold_ticks: a.hold_ticks,
        plant_timeout_ticks: a.plant_timeout_ticks,
        compute_budget_ns: plan.budget_ns,
        plant_stats,
        plant_exit,
        timing,
        traj,
        flights,
        faults: injected,
        cleanup,
        stale_after_kill: ending.stale_after_kill,
        reference,
        two_rate,
        target_q,
        joint_names: plan.rig.joint_names.clone(),
        realtime_requested: !a.no_rt,
        supervisor_sched,
    })
}

/// A process's statistics file: absent when the process was killed; a file that does not parse
/// (cut short by a kill while writing) is reported and treated as absent, so that the report
/// still says what the other records show.
fn read_stats<T: serde::de::DeserializeOwned>(path: &Path) -> Option<T> {
    match read_json_if_present(path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("sms-hil: warning: {e} (treated as absent)");
            None
        }
    }
}

/// The same rig in process, without clocks: what the bridge must equal bit for bit.
fn reference_run(plan: &Plan) -> Result<Vec<TrajectoryRow>, HilError> {
    let mut r = build(&plan.args.rig)?;
    Ok(simulate(
        r.plant.as_mut(),
        r.law.as_mut(),
        &r.limits,
        &plan.safe,
        1.0 / plan.args.rate_hz,
        plan.ticks,
    )?)
}

/// The in-process run of the two-task law at two rates, P and L matched to the bridge's gain
/// record ([`crate::report::two_rate_of`]).
fn two_rate_run(plan: &Plan, g: &GainTaskStats) -> Result<TwoRateRun, HilError> {
    let schedule = two_rate_of(g, plan.args.rate_hz);
    let mut r = build_two_rate(&plan.args.rig, schedule)?;
    let traj = simulate(
        r.plant.as_mut(),
        r.law.as_mut(),
        &r.limits,
        &plan.safe,
        1.0 / plan.args.rate_hz,
        plan.ticks,
    )?;
    Ok(TwoRateRun { schedule, traj })
}
