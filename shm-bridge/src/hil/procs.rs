//! The children of a rehearsal: starting `sms-plant` and `sms-flight` with the rehearsal's
//! options, signalling them, and reaping them (killed if the run is abandoned).

use super::{HilArgs, HilError};
use crate::flight::WaitMode;
use crate::timing::{now_ns, sleep_ns};
use std::io::BufRead;
use std::os::unix::process::ExitStatusExt;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;

pub(super) struct Proc {
    pub child: Child,
    pub pid: u32,
    pub stats: Option<PathBuf>,
    pub exit: Option<String>,
    pub stopped: bool,
}

impl Proc {
    pub fn signal(&self, sig: libc::c_int) {
        if self.exit.is_none() {
            // SAFETY: sending a signal to our own child by pid.
            unsafe { libc::kill(self.pid as libc::pid_t, sig) };
        }
    }

    pub fn poll(&mut self) -> bool {
        if self.exit.is_some() {
            return true;
        }
        match self.child.try_wait() {
            Ok(Some(st)) => {
                self.exit = Some(match (st.code(), st.signal()) {
                    (Some(c), _) => format!("exit {c}"),
                    (None, Some(s)) => format!("signal {s}"),
                    _ => "unknown".into(),
                });
                true
            }
            _ => false,
        }
    }

    pub fn wait_for(&mut self, timeout_ns: u64) -> bool {
        let end = now_ns() + timeout_ns;
        while now_ns() < end {
            if self.poll() {
                return true;
            }
            sleep_ns(2_000_000);
        }
        self.poll()
    }

    /// SIGCONT (if stopped), SIGTERM, then SIGKILL.
    pub fn stop(&mut self, grace_ns: u64) {
        if self.poll() {
            return;
        }
        if self.stopped {
            self.signal(libc::SIGCONT);
            self.stopped = false;
        }
        self.signal(libc::SIGTERM);
        if !self.wait_for(grace_ns) {
            self.signal(libc::SIGKILL);
            self.wait_for(2_000_000_000);
        }
    }
}

/// Children of a run; killed if the run is abandoned.
pub(super) struct Procs {
    pub plant: Option<Proc>,
    pub flights: Vec<Proc>,
}

impl Drop for Procs {
    fn drop(&mut self) {
        for p in self.plant.iter_mut().chain(self.flights.iter_mut()) {
            if !p.poll() {
                p.signal(libc::SIGCONT);
                p.signal(libc::SIGKILL);
                let _ = p.child.wait();
            }
        }
    }
}

pub(super) struct Launcher {
    pub bin_dir: PathBuf,
    pub out: PathBuf,
    pub args: HilArgs,
    pub cpus: Option<[usize; 2]>,
}

pub(super) fn parse_cpus(s: &str, ncpu: usize) -> Result<Option<[usize; 2]>, HilError> {
    if s == "none" || ncpu < 2 {
        return Ok(None);
    }
    let v: Vec<usize> = s
        .split(',')
        .map(|x| x.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| HilError::Cpus(s.to_string()))?;
    match v.as_slice() {
        [p, f] if *p < ncpu && *f < ncpu => Ok(Some([*p, *f])),
        _ => Err(HilError::CpusAvailable {
            text: s.to_string(),
            ncpu,
        }),
    }
}

impl Launcher {
    /// Real-time options of a child; `which` is 0 for the plant, 1 for the controller.
    fn rt_args(&self, priority: i32, which: usize) -> Vec<String> {
        if self.args.no_rt {
            return vec![];
        }
        let mut v = vec![
            "--rt-priority".into(),
            priority.to_string(),
            "--mlock".into(),
        ];
        if let Some(cpu) = self.cpus.map(|c| c[which]) {
            v.push("--cpu".into());
            v.push(cpu.to_string());
        }
        v
    }

    fn log(&self, name: &str) -> Result<std::fs::File, HilError> {
        let p = self.out.join(name);
        std::fs::File::create(&p).map_err(|e| HilError::Io { path: p, source: e })
    }

    /// `program` (next to sms-hil, or in `--bin-dir`) could not be started.
    fn spawn_error(&self, program: &str, source: std::io::Error) -> HilError {
        HilError::Start {
            program: self.bin_dir.join(program),
            source,
        }
    }

    pub fn spawn_plant(
        &self,
        ticks: u64,
        corrupt: &[(u64, &'static str)],
    ) -> Result<(Proc, mpsc::Receiver<String>), HilError> {
        let a = &self.args;
        let mut cmd = Command::new(self.bin_dir.join("sms-plant"));
        cmd.arg("--prefix")
            .arg(&a.prefix)
            .arg("--rate-hz")
            .arg(format!("{:?}", a.rate_hz))
            .arg("--ticks")
            .arg(ticks.to_string())
            .arg("--out")
            .arg(&self.out)
            .arg("--safe")
            .arg(&a.safe)
            .arg("--hold-ticks")
            .arg(a.hold_ticks.to_string())
            .arg("--wake-spin-us")
            .arg(a.wake_spin_us.to_string());
        for (tick, kind) in corrupt {
            cmd.arg("--corrupt").arg(format!("{tick}:{kind}"));
        }
        if a.rig.flight.is_some() {
            // The flight image boots and arms on an emulated processor (a cold solve of some
            // 40 M instructions at tens of MIPS) before it answers the arming state.
            cmd.arg("--connect-timeout-s").arg("300");
        }
        cmd.args(self.rt_args(a.rt_priority + 1, 0));
        cmd.args(a.rig.to_args());
        cmd.stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(self.log("plant.log")?);
        let mut child = cmd.spawn().map_err(|e| self.spawn_error("sms-plant", e))?;
        let stdout = child.stdout.take().expect("stdout is piped");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stdout)
                .lines()
                .map_while(Result::ok)
            {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let pid = child.id();
        Ok((
            Proc {
                child,
                pid,
                stats: None,
                exit: None,
                stopped: false,
            },
            rx,
        ))
    }

    pub fn spawn_flight(&self, index: usize) -> Result<Proc, HilError> {
        let a = &self.args;
        let stats = self.out.join(format!("flight-{index}.json"));
        let mut cmd = Command::new(self.bin_dir.join("sms-flight"));
        cmd.arg("--prefix")
            .arg(&a.prefix)
            .arg("--rate-hz")
            .arg(format!("{:?}", a.rate_hz))
            .arg("--plant-timeout-ticks")
            .arg(a.plant_timeout_ticks.to_string())
            .arg("--lost-exit-ms")
            .arg(a.lost_exit_ms.to_string())
            .arg("--wait")
            .arg(match a.wait {
                WaitMode::Hybrid => "hybrid",
                WaitMode::Spin => "spin",
                WaitMode::Event => "event",
            })
            .arg("--guard-us")
            .arg(a.guard_us.to_string())
            .arg("--compute-budget-us")
            .arg(a.compute_budget_us.to_string())
            .arg("--stats")
            .arg(&stats);
        cmd.args(self.rt_args(a.rt_priority, 1));
        cmd.args(a.rig.to_args());
        cmd.stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(self.log(&format!("flight-{index}.log"))?);
        let child = cmd.spawn().map_err(|e| self.spawn_error("sms-flight", e))?;
        let pid = child.id();
        Ok(Proc {
            child,
            pid,
            stats: Some(stats),
            exit: None,
            stopped: false,
        })
    }
}
