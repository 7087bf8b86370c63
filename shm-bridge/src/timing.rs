//! Clock, absolute sleeps and the optional real-time set-up, on top of libc.
//!
//! All times are `CLOCK_MONOTONIC` nanoseconds. The tick loop sleeps with
//! `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`, so a late wake-up does not shift the grid
//! (iceoryx2's WaitSet interval would round the period up to whole milliseconds).

use crate::records::RtReport;
use std::sync::atomic::{AtomicBool, Ordering};

/// Current `CLOCK_MONOTONIC` time in nanoseconds.
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid out-pointer; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// CPU time consumed by the calling thread (`CLOCK_THREAD_CPUTIME_ID`), nanoseconds.
pub fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid out-pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until the absolute `CLOCK_MONOTONIC` time `deadline_ns`; returns at once if it has
/// passed. A signal interrupting the sleep resumes it unless a stop was requested.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: valid timespec, null remainder is allowed with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR || stop_requested() {
            return;
        }
    }
}

/// Sleeps for `ns` nanoseconds (relative).
pub fn sleep_ns(ns: u64) {
    sleep_until_ns(now_ns() + ns);
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_stop_signal(_sig: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Installs SIGTERM and SIGINT handlers that only raise the stop flag (async-signal-safe).
pub fn install_stop_handler() {
    // SAFETY: the handler only stores to an atomic.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_stop_signal as *const () as usize;
        libc::sigemptyset(&mut sa.sa_mask);
        sa.sa_flags = 0;
        libc::sigaction(libc::SIGTERM, &sa, std::ptr::null_mut());
        libc::sigaction(libc::SIGINT, &sa, std::ptr::null_mut());
    }
}

/// Whether SIGTERM or SIGINT was received.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// What real-time set-up a process asks for.
#[derive(Debug, Clone, Default)]
pub struct RtRequest {
    /// SCHED_FIFO priority (1..=99), `None` to stay SCHED_OTHER.
    pub fifo_priority: Option<i32>,
    /// Lock all current and future memory (`mlockall`).
    pub lock_memory: bool,
    /// Pin the process to this CPU.
    pub cpu: Option<usize>,
}

/// The calling thread at SCHED_FIFO `priority`, its children starting as SCHED_OTHER
/// (`SCHED_RESET_ON_FORK`: a child asks for its own policy): `sms-hil` while it supervises a
/// rehearsal, so that the times it records of its signals are the signals' own and not its
/// wait for a CPU on a busy host. "ok (priority P)" or the error.
pub fn supervise_at_fifo(priority: i32) -> String {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: valid sched_param for the calling thread.
    let rc = unsafe {
        libc::sched_setscheduler(0, libc::SCHED_FIFO | libc::SCHED_RESET_ON_FORK, &param)
    };
    if rc == 0 {
        format!("ok (priority {priority})")
    } else {
        format!("failed: {}", errno_string())
    }
}

/// The calling thread back to SCHED_OTHER (after [`supervise_at_fifo`]).
pub fn stop_supervising_at_fifo() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: valid sched_param for the calling thread; SCHED_OTHER takes priority 0.
    unsafe { libc::sched_setscheduler(0, libc::SCHED_OTHER, &param) };
}

fn errno_string() -> String {
    std::io::Error::last_os_error().to_string()
}

/// Applies the requested real-time set-up to the calling process, reporting each step. Nothing
/// here is fatal: a machine without the permission runs the rehearsal without it and says so.
pub fn setup_realtime(req: &RtRequest) -> RtReport {
    let cpu_affinity = match req.cpu {
        None => "not requested".to_string(),
        Some(cpu) => {
            let ncpu = std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1);
            if cpu >= ncpu {
                format!("skipped: CPU {cpu} not available ({ncpu} CPUs)")
            } else {
                // SAFETY: plain cpu_set_t manipulation and syscall on our own pid.
                let rc = unsafe {
                    let mut set: libc::cpu_set_t = std::mem::zeroed();
                    libc::CPU_ZERO(&mut set);
                    libc::CPU_SET(cpu, &mut set);
                    libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
                };
                if rc == 0 {
                    format!("ok (CPU {cpu})")
                } else {
                    format!("failed: {}", errno_string())
                }
            }
        }
    };
    let mlockall = if req.lock_memory {
        // SAFETY: mlockall has no memory-safety preconditions.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        if rc == 0 {
            "ok".to_string()
        } else {
            format!("failed: {}", errno_string())
        }
    } else {
        "not requested".to_string()
    };
    let sched_fifo = match req.fifo_priority {
        None => "not requested".to_string(),
        Some(prio) => {
            let param = libc::sched_param {
                sched_priority: prio,
            };
            // SAFETY: valid sched_param for our own pid.
            let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
            if rc == 0 {
                format!("ok (priority {prio})")
            } else {
                format!("failed: {}", errno_string())
            }
        }
    };
    RtReport {
        sched_fifo,
        mlockall,
        cpu_affinity,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absolute_sleep_does_not_return_early() {
        let start = now_ns();
        let deadline = start + 2_000_000;
        sleep_until_ns(deadline);
        assert!(now_ns() >= deadline);
        // A deadline in the past returns at once.
        let t = now_ns();
        sleep_until_ns(t - 1_000_000);
        assert!(now_ns() - t < 1_000_000_000);
    }
}
