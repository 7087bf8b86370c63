//! The measurement rig shared by the bench binaries (`stage_times`, `step_distribution`,
//! `stack_probe`): the paper's regulation scenario and controller, the recorded trajectory, core
//! pinning, machine facts and the command-line and JSON chores. Percentiles come from
//! `plant_sim::stats`, the workspace's one definition.

use controller::models::SMS20;
use controller::regulator::Sms20Controller;
use controller::JointKind;
use controller::State;
use plant_sim::run::{controller_config, run};
use plant_sim::scenario::Scenario;
use std::path::PathBuf;

/// The workspace root (the parent of `bench/`).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// The paper's regulation (section 5.2, Table 3 weights): 10 s at 1 kHz.
pub fn scenario() -> Scenario {
    let path = root().join("scenarios").join("paper_regulation.toml");
    let rev: Vec<bool> = SMS20
        .joints
        .iter()
        .map(|j| j.kind == JointKind::Revolute)
        .collect();
    Scenario::load(&path, &rev).unwrap_or_else(|e| panic!("{e}"))
}

/// A controller with the scenario's configuration, on the heap (it is about a megabyte).
pub fn controller(s: &Scenario) -> Box<Sms20Controller> {
    let (_, ctrl_model) = plant_sim::run::build_models(&SMS20, s).expect("scenario models");
    Box::new(
        Sms20Controller::new(ctrl_model, controller_config::<20, 40>(s))
            .expect("controller config"),
    )
}

/// One recorded control period: time and state x = [q; qd].
pub struct TrajectoryPoint {
    pub t: f64,
    pub x: State<20>,
}

/// Run the paper's regulation closed loop in process (ABA plant + controller) for at most
/// `max_states` control periods and return the visited states, with the in-loop step times
/// (us) that `plant_sim::run` measured.
pub fn record_trajectory(max_states: usize) -> (Vec<TrajectoryPoint>, Vec<f64>) {
    let mut s = scenario();
    let full = (s.duration * s.control_rate_hz).round() as usize;
    if max_states < full {
        s.duration = max_states as f64 / s.control_rate_hz;
    }
    let r = run::<20, 40, 80>(&SMS20, &s, |_, _| {}).expect("closed-loop run");
    if let Some(f) = &r.failure {
        panic!("closed-loop run failed: {f}");
    }
    let pts = r
        .samples
        .iter()
        .map(|p| TrajectoryPoint {
            t: p.t,
            x: State::new(p.q, p.qd),
        })
        .collect();
    let us = r.samples.iter().map(|p| p.step_us).collect();
    (pts, us)
}

/// Pin the calling thread to one CPU: `want` if given, else the last CPU it may run on.
/// Returns the CPU, or why pinning was not possible.
pub fn pin_to_core(want: Option<usize>) -> Result<usize, String> {
    // SAFETY: cpu_set_t is plain data; the calls get its exact size and a valid pointer.
    unsafe {
        let mut set: libc::cpu_set_t = core::mem::zeroed();
        if libc::sched_getaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Err(format!(
                "sched_getaffinity: {}",
                std::io::Error::last_os_error()
            ));
        }
        let allowed: Vec<usize> = (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect();
        let cpu = match want {
            Some(c) if allowed.contains(&c) => c,
            Some(c) => return Err(format!("CPU {c} is not in the allowed set {allowed:?}")),
            None => *allowed.last().ok_or("empty affinity set")?,
        };
        let mut one: libc::cpu_set_t = core::mem::zeroed();
        libc::CPU_SET(cpu, &mut one);
        if libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &one) != 0 {
            return Err(format!(
                "sched_setaffinity(CPU {cpu}): {}",
                std::io::Error::last_os_error()
            ));
        }
        Ok(cpu)
    }
}

/// `lscpu`'s model name (from /proc/cpuinfo) and the number of online CPUs.
pub fn machine() -> serde_json::Value {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpuinfo
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, v)| v.trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    // Online CPUs of the machine (not the affinity mask of a pinned thread).
    // SAFETY: sysconf has no preconditions.
    let cores = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    serde_json::json!({ "cpu_model": model, "cpus": cores, "loadavg": loadavg() })
}

/// The 1-minute load average (a noise indicator on a shared machine).
pub fn loadavg() -> f64 {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(f64::NAN)
}

/// Value of `--name V` on the command line.
pub fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

/// Whether `--name` is on the command line.
pub fn flag(name: &str) -> bool {
    std::env::args().any(|a| a == name)
}

/// Write pretty JSON, creating the parent directory.
pub fn write_json(path: &std::path::Path, v: &serde_json::Value) {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).expect("create output directory");
    }
    std::fs::write(path, serde_json::to_string_pretty(v).unwrap() + "\n").expect("write JSON");
}

/// Opt-in: run the calling thread under SCHED_FIFO at priority 1 (so other work on the pinned
/// core cannot preempt it; the kernel's RT throttling still leaves others 5 %). Returns why not
/// when the call is not permitted.
pub fn realtime_fifo() -> Result<(), String> {
    let p = libc::sched_param { sched_priority: 1 };
    // SAFETY: valid pointer to an initialised sched_param; pid 0 = the calling thread.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &p) } == 0 {
        Ok(())
    } else {
        Err(format!(
            "sched_setscheduler(SCHED_FIFO): {}",
            std::io::Error::last_os_error()
        ))
    }
}
