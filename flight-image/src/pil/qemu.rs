//! QEMU for the processor-in-the-loop image: the machine of each target, and the time base's
//! options.
//!
//! - Virtual time base: `-icount shift=0,sleep=off,align=off`. One instruction is one ns of
//!   virtual time while the processor runs; a `wfi` jumps the clock to the next timer deadline
//!   at once (`sleep=off`), so nothing depends on how fast the host emulates, and a
//!   semihosting call (the link's chunks) takes no virtual time at all. A modelled instruction
//!   rate of R MIPS is the control tick of R x 10^3 instructions (`tick_period_ns`): at 1000
//!   MIPS, 10^6; at 250 MIPS, 2.5 x 10^5. (`-icount shift=N` would model 1000 / 2^N MIPS with a
//!   1 ms tick of virtual time; the tick in instructions is the same thing for every R.)
//! - Real time base: `-icount shift=0,sleep=on,align=off`: the instruction counters stay exact,
//!   QEMU runs as fast as the host emulates (the guest's clock is then its instruction count,
//!   and runs at the emulation's speed, not the host's), an idle guest sleeps in host time; the
//!   link is the UART, `-serial` to the host's socket.

use std::path::Path;
use std::process::{Child, Command, Stdio};

/// A target's machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    CortexM7,
    CortexA53,
}

impl Target {
    pub fn parse(name: &str) -> Result<Target, String> {
        match name {
            "cortex-m7" | "qemu-m7" | "m7" => Ok(Target::CortexM7),
            "cortex-a53" | "qemu-a53" | "a53" => Ok(Target::CortexA53),
            _ => Err(format!("target {name:?}: not cortex-m7 or cortex-a53")),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Target::CortexM7 => "cortex-m7",
            Target::CortexA53 => "cortex-a53",
        }
    }

    pub fn rust_target(self) -> &'static str {
        match self {
            Target::CortexM7 => "thumbv7em-none-eabihf",
            Target::CortexA53 => "aarch64-unknown-none",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Target::CortexM7 => "Cortex-M7 (double-precision FPv5), QEMU mps2-an500",
            Target::CortexA53 => "Cortex-A53, QEMU virt (MMU and caches on)",
        }
    }

    fn machine(self) -> &'static [&'static str] {
        match self {
            Target::CortexM7 => &["qemu-system-arm", "-M", "mps2-an500", "-cpu", "cortex-m7"],
            Target::CortexA53 => &[
                "qemu-system-aarch64",
                "-M",
                "virt",
                "-cpu",
                "cortex-a53",
                "-m",
                "256M",
                "-nic",
                "none",
            ],
        }
    }

    /// The virtual timer's unit on the target, ns (SysTick at 25 MHz; the generic timer at
    /// 62.5 MHz): tick periods are multiples of it.
    pub fn timer_unit_ns(self) -> u64 {
        match self {
            Target::CortexM7 => 40,
            Target::CortexA53 => 16,
        }
    }
}

/// Which clock the run follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeBase {
    Virtual,
    Real,
}

/// Start QEMU on `elf` in `work` (the working directory, where the virtual time base's pipes
/// are): the UART to `serial` (a QEMU chardev spec such as `tcp:127.0.0.1:PORT`; `none`),
/// QEMU's own output to `work/qemu.log`.
pub fn spawn(
    target: Target,
    time_base: TimeBase,
    elf: &Path,
    work: &Path,
    serial: &str,
) -> Result<Child, String> {
    let elf = std::fs::canonicalize(elf).map_err(|e| format!("{}: {e}", elf.display()))?;
    let log = std::fs::File::create(work.join("qemu.log"))
        .map_err(|e| format!("{}: {e}", work.display()))?;
    let icount = match time_base {
        TimeBase::Virtual => "shift=0,sleep=off,align=off",
        TimeBase::Real => "shift=0,sleep=on,align=off",
    };
    let m = target.machine();
    let mut cmd = Command::new(m[0]);
    // SAFETY: the hook only calls async-signal-safe system calls (sched_setscheduler,
    // sched_setaffinity) between fork and exec.
    unsafe {
        use std::os::unix::process::CommandExt;
        cmd.pre_exec(ordinary_scheduling);
    }
    cmd.args(&m[1..])
        .args(["-nographic", "-monitor", "none", "-serial", serial])
        .args(["-semihosting-config", "enable=on,target=native"])
        .args(["-icount", icount])
        .arg("-kernel")
        .arg(&elf)
        .current_dir(work)
        .stdin(Stdio::null())
        .stdout(log.try_clone().map_err(|e| e.to_string())?)
        .stderr(log)
        .spawn()
        .map_err(|e| {
            format!(
                "{}: {e} (is QEMU installed? scripts/flight-targets.sh installs it)",
                m[0]
            )
        })
}

/// QEMU runs as an ordinary process on every CPU, whatever its parent is (`sms-flight` runs
/// SCHED_FIFO pinned to one CPU: QEMU's threads would inherit both, and a busy emulator at the
/// command task's priority on its CPU would starve it), and dies with its parent (a parent
/// killed by a signal cannot drop its `Qemu`).
fn ordinary_scheduling() -> std::io::Result<()> {
    // SAFETY: plain system calls on the calling (child) process with valid arguments.
    unsafe {
        libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
        let param = libc::sched_param { sched_priority: 0 };
        libc::sched_setscheduler(0, libc::SCHED_OTHER, &param);
        let mut all: libc::cpu_set_t = std::mem::zeroed();
        for cpu in 0..libc::CPU_SETSIZE as usize {
            libc::CPU_SET(cpu, &mut all);
        }
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &all);
    }
    Ok(())
}

/// A QEMU child killed (by its pid) and reaped when dropped.
pub struct Qemu(pub Child);

impl Drop for Qemu {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let _ = self.0.kill();
        }
        let _ = self.0.wait();
    }
}
