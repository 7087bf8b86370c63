//! `sms-flight`: the flight-controller process.
//!
//! Loop: wait for the next state with a deadline; take the newest waiting state (older ones are
//! skipped unanswered and counted); check it and run the law through
//! [`crate::laws::seams::guarded_step`]; publish the command with the echoed sequence number, session
//! and compute time.
//!
//! Waiting (`--wait`): `event` (default) blocks on the plant's state-ready event (`ppoll` on
//! the iceoryx2 Listener's descriptor, no polling, so the two-task law's gain thread runs on the
//! same CPU meanwhile); `hybrid` sleeps with an absolute `clock_nanosleep` until `--guard-us`
//! before the next expected state (`tick_ns + T` of the last one), then busy-polls; `spin`
//! busy-polls all the time (lowest latency, one whole core). Once a state is overdue by half a
//! period every mode looks every 50 us so that a SCHED_FIFO controller never starves its CPU
//! while the plant is silent.
//!
//! Plant loss: no new state for `--plant-timeout-ticks` periods -> the controller declares the
//! plant lost, stops commanding (it publishes only in answer to a state), and idles polling once
//! a millisecond. A state arriving again resumes it; after `--lost-exit-ms` of silence it exits
//! with code 3. The final state of a run (`status::FINISHED`) makes it exit with code 0.

mod control_loop;
mod recorder;

pub use crate::records::WaitMode;
use crate::records::{write_json, RecordError};
use crate::rig_choice::{build, RigArgs, RigError};
use crate::timing::{install_stop_handler, setup_realtime, RtRequest};
use crate::transport::{open_flight, quiet_iceoryx_logs, TransportError};
use control_loop::ControlLoop;
use std::path::PathBuf;

/// Command line of `sms-flight`.
#[derive(clap::Parser, Debug, Clone)]
#[command(
    name = "sms-flight",
    about = "Flight-controller process of the HIL rehearsal"
)]
pub struct FlightArgs {
    /// Service prefix of this rehearsal (must match the plant's).
    #[arg(long, default_value = "sms")]
    pub prefix: String,
    /// Expected tick rate before the first state arrives (the plant's period is used after).
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Periods without a new state after which the plant is declared lost.
    #[arg(long, default_value_t = 3)]
    pub plant_timeout_ticks: u32,
    /// Silence after plant loss after which the controller exits (code 3).
    #[arg(long, default_value_t = 1000)]
    pub lost_exit_ms: u64,
    /// How long to wait for the first state (seconds; exit code 4 after).
    #[arg(long, default_value_t = 10.0)]
    pub startup_timeout_s: f64,
    /// How to wait for states.
    #[arg(long, value_enum, default_value_t = WaitMode::Event)]
    pub wait: WaitMode,
    /// Hybrid wait: start busy-polling this long before the next expected state.
    #[arg(long, default_value_t = 200)]
    pub guard_us: u64,
    /// Compute budget per step (microseconds; 0: half the period). Steps over it are flagged.
    #[arg(long, default_value_t = 0)]
    pub compute_budget_us: u64,
    /// Write the controller's statistics (JSON) here at exit.
    #[arg(long)]
    pub stats: Option<PathBuf>,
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

/// Runs the controller process; returns its exit code.
pub fn run(args: FlightArgs) -> i32 {
    match run_inner(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("sms-flight: error: {e}");
            2
        }
    }
}

/// Why `sms-flight` could not run (exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum FlightProcessError {
    #[error(transparent)]
    Rig(#[from] RigError),
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error(transparent)]
    Records(#[from] RecordError),
}

fn run_inner(args: FlightArgs) -> Result<i32, FlightProcessError> {
    install_stop_handler();
    quiet_iceoryx_logs();
    let rt = setup_realtime(&RtRequest {
        fifo_priority: args.rt_priority,
        lock_memory: args.mlock,
        cpu: args.cpu,
    });
    eprintln!("sms-flight: real-time set-up: {}", rt.summary());
    let rig = build(&args.rig)?;
    drop(rig.plant);
    let ports = open_flight(&args.prefix)?;
    let mut control = ControlLoop::new(&args, &ports, rig.law, rig.limits);
    let exit = control.run()?;
    let gain_task = control.finish_law();
    let rec = control.recorder();
    eprintln!(
        "sms-flight: exit ({}): {} states, {} commands, {} skipped, {} rejected",
        exit.name(),
        rec.states_received,
        rec.commands_sent,
        rec.skipped_count,
        rec.rejected.len()
    );
    if let Some(path) = &args.stats {
        write_json(path, &control.stats(&args, rt, exit, gain_task))?;
    }
    drop(control);
    drop(ports);
    Ok(exit.code())
}
