//! Run the flight image on an emulated target and compare it with the host:
//!
//!     flight-targets run --target cortex-m7|cortex-a53 --elf IMAGE --states CSV --steps N \
//!         --out REPORT.json [--work DIR] [--tolerance 1e-9]
//!     flight-targets table REPORT.json...     # the README table of the reports
//!     flight-targets buffers                  # what each controller buffer costs (size_of)
//!     flight-targets callgrind --dir DIR --out REPORT.json   # x86-64 counts beside them
//!
//! `run` writes the first N states of CSV (a `trajectory.csv` of `sms-sim run`: columns `t`,
//! `q_*`, `qd_*`, `u_*`) as the image's input, runs QEMU with semihosting and exact instruction
//! counting (`-icount shift=0`), reads the image's commands, health and counts, runs the same
//! states through the same C interface on the host, and writes the report. It fails (status 1)
//! when a command differs by more than the tolerance (relative, per step: the largest entry of
//! |u_target - u_host| over the largest |u_host|) or a step's mode or status differs.

use flight_image::replay::{
    bytes_of, from_bytes, InputHead, InputStep, OutputStep, OutputTail, COUNTER_PMU_INST_RETIRED,
    COUNTER_SYSTICK, INPUT_FILE, MAGIC, OUTPUT_FILE,
};
use flight_image::{
    sms20_config_paper, sms20_init, sms20_step, Sms20Config, Sms20Controller, Sms20Health,
    SMS20_DOF, SMS20_LAW_FINITE_TIME_SDRE, SMS20_OK, SMS20_STATES,
};
use plant_sim::stats::percentile;
use serde_json::{json, Value};
use std::mem::MaybeUninit;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

/// An emulated target: its QEMU command and the clock and IPC of the time estimate.
struct Target {
    name: &'static str,
    rust_target: &'static str,
    cpu: &'static str,
    qemu: &'static [&'static str],
    clock_hz: f64,
    /// Assumed instructions per cycle for the time estimate: an assumption, not a measurement
    /// (QEMU counts instructions, not cycles).
    assumed_ipc: f64,
}

const TARGETS: [Target; 2] = [
    Target {
        name: "cortex-m7",
        rust_target: "thumbv7em-none-eabihf",
        cpu: "Cortex-M7 (double-precision FPv5), QEMU mps2-an500",
        qemu: &["qemu-system-arm", "-M", "mps2-an500", "-cpu", "cortex-m7"],
        clock_hz: 600e6,
        assumed_ipc: 1.0,
    },
    Target {
        name: "cortex-a53",
        rust_target: "aarch64-unknown-none",
        cpu: "Cortex-A53, QEMU virt",
        qemu: &[
            "qemu-system-aarch64",
            "-M",
            "virt",
            "-cpu",
            "cortex-a53",
            "-m",
            "256M",
            // No network card: virt's default virtio NIC needs an option ROM (efi-virtio.rom,
            // Debian's ipxe-qemu) that a QEMU installed without its recommendations lacks.
            "-nic",
            "none",
        ],
        clock_hz: 1.2e9,
        assumed_ipc: 1.0,
    },
];

/// The recorded run: times, states and the simulator's commands.
struct Recorded {
    t: Vec<f64>,
    x: Vec<[f64; SMS20_STATES]>,
    u: Vec<[f64; SMS20_DOF]>,
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("run") => run(&args[1..]),
        Some("table") => table(&args[1..]),
        Some("buffers") => buffers(),
        Some("callgrind") => callgrind(&args[1..]),
        _ => Err("usage: flight-targets run --target T --elf IMAGE --states CSV --steps N --out REPORT.json | table REPORT.json... | buffers".into()),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("flight-targets: {e}");
            ExitCode::from(2)
        }
    }
}

fn flag<'a>(args: &'a [String], name: &str) -> Option<&'a str> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(String::as_str)
}

fn required<'a>(args: &'a [String], name: &str) -> Result<&'a str, String> {
    flag(args, name).ok_or_else(|| format!("missing {name}"))
}

fn run(args: &[String]) -> Result<bool, String> {
    let name = required(args, "--target")?;
    let target = TARGETS
        .iter()
        .find(|t| t.name == name)
        .ok_or_else(|| format!("--target {name}: not cortex-m7 or cortex-a53"))?;
    let elf = PathBuf::from(required(args, "--elf")?);
    let csv = PathBuf::from(required(args, "--states")?);
    let steps: usize = parse(required(args, "--steps")?, "--steps")?;
    let out = PathBuf::from(required(args, "--out")?);
    let tolerance: f64 = parse(flag(args, "--tolerance").unwrap_or("1e-9"), "--tolerance")?;
    let work = flag(args, "--work")
        .map(PathBuf::from)
        .unwrap_or_else(|| out.with_extension("work"));

    let rec = read_csv(&csv, steps)?;
    std::fs::create_dir_all(&work).map_err(|e| format!("{}: {e}", work.display()))?;
    write_input(&work.join(INPUT_FILE), &rec)?;
    run_qemu(target, &elf, &work)?;
    let (outs, tail) = read_output(&work.join(OUTPUT_FILE), steps)?;
    let host = host_run(&rec)?;
    let report = report(target, &elf, &rec, &outs, &tail, &host, tolerance)?;
    let pass = report["pass"] == json!(true);
    let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
    std::fs::write(&out, text + "\n").map_err(|e| format!("{}: {e}", out.display()))?;
    println!(
        "{}: {} steps, max relative difference of u {:e}, modes {}, {}",
        target.name,
        steps,
        report["max_rel_diff_u"].as_f64().unwrap_or(f64::NAN),
        if report["modes_match"] == json!(true) {
            "match"
        } else {
            "DIFFER"
        },
        if pass { "PASS" } else { "FAIL" }
    );
    Ok(pass)
}

fn parse<T: std::str::FromStr>(s: &str, what: &str) -> Result<T, String> {
    s.parse().map_err(|_| format!("{what}: cannot read {s:?}"))
}

/// The first `steps` rows of a `trajectory.csv`.
fn read_csv(path: &Path, steps: usize) -> Result<Recorded, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let cols = |prefix: &str| -> Vec<usize> {
        (0..header.len())
            .filter(|&i| header[i].starts_with(prefix))
            .collect()
    };
    let (q, qd, u) = (cols("q_"), cols("qd_"), cols("u_"));
    if header.first() != Some(&"t")
        || q.len() != SMS20_DOF
        || qd.len() != SMS20_DOF
        || u.len() != SMS20_DOF
    {
        return Err(format!(
            "{}: expected columns t, {SMS20_DOF} q_*, {SMS20_DOF} qd_*, {SMS20_DOF} u_*",
            path.display()
        ));
    }
    let mut rec = Recorded {
        t: vec![],
        x: vec![],
        u: vec![],
    };
    for (k, line) in lines.take(steps).enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let num = |i: usize| -> Result<f64, String> {
            f.get(i).and_then(|s| s.parse().ok()).ok_or_else(|| {
                format!(
                    "{} row {}: column {} is not a number",
                    path.display(),
                    k + 2,
                    header[i]
                )
            })
        };
        rec.t.push(num(0)?);
        let mut x = [0.0; SMS20_STATES];
        for j in 0..SMS20_DOF {
            x[j] = num(q[j])?;
            x[SMS20_DOF + j] = num(qd[j])?;
        }
        rec.x.push(x);
        let mut uu = [0.0; SMS20_DOF];
        for j in 0..SMS20_DOF {
            uu[j] = num(u[j])?;
        }
        rec.u.push(uu);
    }
    if rec.t.len() < steps {
        return Err(format!(
            "{}: {} rows, {steps} asked",
            path.display(),
            rec.t.len()
        ));
    }
    Ok(rec)
}

fn write_input(path: &Path, rec: &Recorded) -> Result<(), String> {
    let head = InputHead {
        magic: MAGIC,
        steps: rec.t.len() as u32,
        x0: rec.x[0],
    };
    let mut bytes = bytes_of(&head).to_vec();
    for k in 0..rec.t.len() {
        bytes.extend_from_slice(bytes_of(&InputStep {
            t: rec.t[k],
            x: rec.x[k],
        }));
    }
    std::fs::write(path, bytes).map_err(|e| format!("{}: {e}", path.display()))
}

fn run_qemu(target: &Target, elf: &Path, work: &Path) -> Result<(), String> {
    let elf = std::fs::canonicalize(elf).map_err(|e| format!("{}: {e}", elf.display()))?;
    let mut cmd = Command::new(target.qemu[0]);
    cmd.args(&target.qemu[1..])
        .args(["-nographic", "-monitor", "none", "-serial", "none"])
        .args(["-semihosting-config", "enable=on,target=native"])
        .args(["-icount", "shift=0"])
        .arg("-kernel")
        .arg(&elf)
        .current_dir(work);
    let status = cmd.status().map_err(|e| {
        format!(
            "{}: {e} (is QEMU installed? scripts/flight-targets.sh installs it)",
            target.qemu[0]
        )
    })?;
    if status.success() {
        Ok(())
    } else {
        Err(format!(
            "{} ended with {status} (3: a CPU exception in the image)",
            target.qemu[0]
        ))
    }
}

fn read_output(path: &Path, steps: usize) -> Result<(Vec<OutputStep>, OutputTail), String> {
    let b = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let n = std::mem::size_of::<OutputStep>();
    let tail_at = b.len().saturating_sub(std::mem::size_of::<OutputTail>());
    let tail: OutputTail = from_bytes(&b[tail_at..]).ok_or("replay_out.bin: no tail")?;
    if tail.magic != MAGIC {
        return Err(format!(
            "{}: the image did not finish (no tail record)",
            path.display()
        ));
    }
    if tail.init_status != SMS20_OK {
        return Err(format!(
            "the image's sms20_init returned {}",
            tail.init_status
        ));
    }
    if tail.steps as usize != steps || tail_at != (steps + 1) * n {
        return Err(format!(
            "{}: {} steps, {steps} expected",
            path.display(),
            tail.steps
        ));
    }
    let outs = (0..=steps)
        .map(|k| from_bytes::<OutputStep>(&b[k * n..]).ok_or("short step record"))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((outs, tail))
}

/// The same arming and steps through the same C interface on the host.
fn host_run(rec: &Recorded) -> Result<Vec<(i32, [f64; SMS20_DOF], Sms20Health)>, String> {
    let mut config = MaybeUninit::<Sms20Config>::uninit();
    let mut slot: Box<MaybeUninit<Sms20Controller>> = Box::new(MaybeUninit::uninit());
    // SAFETY: pointers to live, writable memory of the right types and sizes.
    unsafe {
        if sms20_config_paper(config.as_mut_ptr(), SMS20_LAW_FINITE_TIME_SDRE) != SMS20_OK
            || sms20_init(slot.as_mut_ptr(), config.as_ptr(), std::ptr::null_mut()) != SMS20_OK
        {
            return Err("host sms20_init failed".into());
        }
    }
    let ctrl = slot.as_mut_ptr();
    let states =
        std::iter::once((0.0, rec.x[0])).chain(rec.t.iter().copied().zip(rec.x.iter().copied()));
    Ok(states
        .map(|(t, x)| {
            let mut u = [0.0; SMS20_DOF];
            // SAFETY: all-zero bytes are a value of Sms20Health (integers and floats).
            let mut h: Sms20Health = unsafe { std::mem::zeroed() };
            // SAFETY: ctrl was initialised by sms20_init; the arrays have the required sizes.
            let s = unsafe { sms20_step(ctrl, t, x.as_ptr(), u.as_mut_ptr(), &mut h) };
            (s, u, h)
        })
        .collect())
}

/// Relative difference of two commands: the largest entry of |a - b| over the largest |b|.
fn rel_diff(a: &[f64; SMS20_DOF], b: &[f64; SMS20_DOF]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    if diff == 0.0 {
        0.0
    } else {
        diff / scale.max(f64::MIN_POSITIVE)
    }
}

fn report(
    target: &Target,
    elf: &Path,
    rec: &Recorded,
    outs: &[OutputStep],
    tail: &OutputTail,
    host: &[(i32, [f64; SMS20_DOF], Sms20Health)],
    tolerance: f64,
) -> Result<Value, String> {
    let mut max_rel = 0.0f64;
    let mut worst_step = 0;
    let mut modes_match = true;
    for (k, (o, (s, u, h))) in outs.iter().zip(host).enumerate() {
        let d = rel_diff(&o.u, u);
        if !(d <= max_rel) {
            max_rel = d;
            worst_step = k;
        }
        modes_match &= o.status == *s && o.health.mode == h.mode && o.health.error == h.error;
    }
    // The host's C-interface run against the simulator's own (sms-sim wrote u_* beside x).
    let host_vs_sim = host[1..]
        .iter()
        .zip(&rec.u)
        .map(|((_, u, _), us)| rel_diff(u, us))
        .fold(0.0f64, f64::max);
    let cold = outs[0].instructions as f64;
    let mut warm: Vec<f64> = outs[1..].iter().map(|o| o.instructions as f64).collect();
    warm.sort_by(f64::total_cmp);
    let p50 = percentile(&warm, 50.0).ok_or("no steps")?;
    let max = *warm.last().ok_or("no steps")?;
    let (static_bytes, sections) = static_ram(elf)?;
    let us = |instr: f64| instr / (target.assumed_ipc * target.clock_hz) * 1e6;
    let counting = match tail.counter {
        COUNTER_SYSTICK => format!(
            "SysTick on the processor clock under -icount shift=0 (1 ns of virtual time per instruction); {} instructions per tick, calibrated on the target against a loop of known length",
            tail.instructions_per_tick
        ),
        COUNTER_PMU_INST_RETIRED => "PMU event 0x08 INST_RETIRED (exact under -icount shift=0)".to_string(),
        c => format!("unknown counter {c}"),
    };
    let pass = max_rel <= tolerance && modes_match;
    Ok(json!({
        "target": target.rust_target,
        "cpu": target.cpu,
        "steps": rec.t.len(),
        "max_rel_diff_u": max_rel,
        "max_rel_diff_u_step": worst_step,
        "rel_diff_definition": "per step max_i |u_target_i - u_host_i| / max_i |u_host_i|; step 0 is the arming (cold-start) step",
        "modes_match": modes_match,
        "tolerance": tolerance,
        "pass": pass,
        "host_vs_sms_sim_max_rel_diff_u": host_vs_sim,
        "instructions_per_step": {
            "p50": p50 as u64,
            "max": max as u64,
            "cold_start": cold as u64,
            "over": "the recorded steps (warm); cold_start is the arming step at t = 0",
        },
        "init_instructions": tail.init_instructions,
        "instruction_counting": counting,
        "static_bytes": static_bytes,
        "static_sections": sections,
        "stack_bytes": tail.step_stack_bytes,
        "init_stack_bytes": tail.init_stack_bytes,
        "stack_measurement": format!("painting: {} bytes below the replay loop's frame painted before the calls, deepest overwritten word after them; stack_bytes over every step, init_stack_bytes for sms20_init alone", tail.painted_bytes),
        "estimated_us_per_step": {
            "clock_hz": target.clock_hz,
            "assumed_ipc": target.assumed_ipc,
            "note": "an estimate: instructions / (assumed IPC x clock); QEMU counts instructions, not cycles",
            "p50": us(p50),
            "max": us(max),
            "cold_start": us(cold),
        },
    }))
}

/// Writable allocated sections of an ELF file (`.data`, `.bss`): their total and each size.
fn static_ram(path: &Path) -> Result<(u64, Value), String> {
    let b = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let bad = || format!("{}: not an ELF file", path.display());
    if b.get(..4) != Some(b"\x7fELF") {
        return Err(bad());
    }
    let wide = b[4] == 2;
    let rd = |off: usize, n: usize| -> Result<u64, String> {
        let s = b.get(off..off + n).ok_or_else(bad)?;
        Ok(s.iter().rev().fold(0u64, |v, &x| (v << 8) | u64::from(x)))
    };
    let w = if wide { 8 } else { 4 };
    let (shoff, shentsize, shnum, shstrndx) = if wide {
        (rd(0x28, 8)?, rd(0x3A, 2)?, rd(0x3C, 2)?, rd(0x3E, 2)?)
    } else {
        (rd(0x20, 4)?, rd(0x2E, 2)?, rd(0x30, 2)?, rd(0x32, 2)?)
    };
    // Section header fields: name (4), type (4), flags (w), addr (w), offset (w), size (w).
    let field = |i: u64, off: usize, n: usize| rd((shoff + i * shentsize) as usize + off, n);
    let strtab = field(shstrndx, 8 + 2 * w, w)? as usize;
    let mut total = 0;
    let mut sections = serde_json::Map::new();
    for i in 0..shnum {
        let flags = field(i, 8, w)?;
        const SHF_WRITE: u64 = 1;
        const SHF_ALLOC: u64 = 2;
        if flags & (SHF_WRITE | SHF_ALLOC) != SHF_WRITE | SHF_ALLOC {
            continue;
        }
        let size = field(i, 8 + 3 * w, w)?;
        let name_at = strtab + field(i, 0, 4)? as usize;
        let name: String = b[name_at..]
            .iter()
            .take_while(|&&c| c != 0)
            .map(|&c| c as char)
            .collect();
        total += size;
        sections.insert(name, json!(size));
    }
    Ok((total, Value::Object(sections)))
}

/// The README table of one or more reports.
fn table(paths: &[String]) -> Result<bool, String> {
    println!("| target | cpu | steps | max rel. diff. u | instructions/step p50 | max | cold start | static RAM (B) | stack/step (B) | stack of sms20_init (B) | est. us/step p50 (clock, assumed IPC) |");
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for p in paths {
        let text = std::fs::read_to_string(p).map_err(|e| format!("{p}: {e}"))?;
        let r: Value = serde_json::from_str(&text).map_err(|e| format!("{p}: {e}"))?;
        let i = &r["instructions_per_step"];
        let e = &r["estimated_us_per_step"];
        let num = |v: &Value| v.as_u64().map_or("-".to_string(), |n| n.to_string());
        let diff = r["max_rel_diff_u"]
            .as_f64()
            .map_or("-".to_string(), |d| format!("{d:e}"));
        let est = e["p50"].as_f64().map_or("-".to_string(), |us| {
            format!(
                "{us:.0} ({} MHz, IPC {})",
                e["clock_hz"].as_f64().unwrap_or(0.0) / 1e6,
                e["assumed_ipc"]
            )
        });
        println!(
            "| {} | {} | {} | {diff} | {} | {} | {} | {} | {} | {} | {est} |",
            r["target"].as_str().unwrap_or("?"),
            r["cpu"].as_str().unwrap_or("?"),
            r["steps"],
            num(&i["p50"]),
            num(&i["max"]),
            num(&i["cold_start"]),
            num(&r["static_bytes"]),
            num(&r["stack_bytes"]),
            num(&r["init_stack_bytes"]),
        );
    }
    Ok(true)
}

/// What each buffer of the controller costs on this host (64-bit; a 32-bit target differs in
/// the `usize` index arrays only). The parts are `size_of` of the controller's public types;
/// the buffers inside the solver workspaces are private fields, listed from their declared
/// types (`controller/src/linalg/care/mod.rs`, `lyapunov.rs`, `expm.rs`,
/// `controller/src/control/finite_time/kappa.rs`), with a
/// check that the listed buffers add up to the workspace's `size_of`.
fn buffers() -> Result<bool, String> {
    use controller::control::gain::Gain;
    use controller::dynamics::sdc::Sdc;
    use controller::finite_time::FINITE_TIME_SCRATCH;
    use controller::finite_time::{FactoredFiniteTime, FiniteTimeWorkspace};
    use controller::linalg::{
        CareWorkspace, CholeskyWorkspace, ExpmVectors, ExpmWorkspace, LyapunovWorkspace, SchurForm,
    };
    use controller::multibody::data::Data;
    use controller::multibody::model::Model;
    use controller::regulator::Config;
    use nalgebra::{Const, SMatrix};
    use std::mem::size_of;
    type Care = CareWorkspace<Const<40>, Const<20>, Const<80>>;
    let m40 = size_of::<SMatrix<f64, 40, 40>>();
    let m80 = size_of::<SMatrix<f64, 80, 80>>();
    let m40x20 = size_of::<SMatrix<f64, 40, 20>>();
    let m20 = size_of::<SMatrix<f64, 20, 20>>();
    let lyap = size_of::<LyapunovWorkspace<Const<40>>>();
    let schur = size_of::<SchurForm<Const<40>>>();
    let expm = size_of::<ExpmWorkspace<Const<40>>>();
    let expm_vectors = size_of::<ExpmVectors<Const<40>>>();
    let chol = size_of::<CholeskyWorkspace<Const<40>>>();
    let total = size_of::<Sms20Controller>();
    let parts = [
        ("Model<20>", size_of::<Model<20>>()),
        ("Config<20, 40>", size_of::<Config<20, 40>>()),
        ("Data<20> (dynamics)", size_of::<Data<20>>()),
        ("Sdc<20, 40> (A, B)", size_of::<Sdc<20, 40>>()),
        ("CareWorkspace<40, 20, 80>", size_of::<Care>()),
        (
            "FactoredFiniteTime<40> (finite-time flight path)",
            size_of::<FactoredFiniteTime<40>>(),
        ),
    ];
    let listed: usize = parts.iter().map(|p| p.1).sum();
    println!("| part | buffers | bytes |\n|---|---|---:|");
    for (name, b) in parts {
        println!("| {name} | | {b} |");
    }
    let gain = size_of::<Gain<20, 40>>();
    println!("| Controller, the rest | R, K (20x20, 40x40; Q is the configuration's diagonal); gains: the solver's 2 and its LQR design, the command law's 2 and its fallback (6 x Gain<20, 40> of {gain} B: X 20x40, x_ref, stamp); u; flags | {} |", total - listed);
    println!("| **Sms20Controller** | | **{total}** |");
    let usz = size_of::<usize>();
    let groups: [(&str, &str, usize, usize); 4] = [
        ("CareWorkspace<40, 20, 80>", "branches K+ and K- (2 x 40x40); g, gt (2 x 40x20); weights.r, weights.l (2 x 20x20: the checked R, its Cholesky factor; Q is the caller's Weight, checked when made, not kept); balance_d (40: the cold start's balancing)", 2 * m40 + 2 * m40x20 + 2 * m20 + 40 * 8, 0),
        ("CareWorkspace<40, 20, 80>", "the closed loop of the last factored branch (1 SchurForm<40>: the warm Schur form, no scratch of its own)", schur, 0),
        ("CareWorkspace<40, 20, 80>", "z, zlu, zinv (3 x 80x80: the cold path's sign function; outside it the call's 40x40 scratch: S, T3, Res, Delta, T1, T2, K G, (K G)', the closed loop's Schur work, W and product; between calls the finite-time gain's 12 blocks); hpiv (80 usize)", 3 * m80 + 80 * usz, 0),
        ("CareWorkspace<40, 20, 80>", "history (6 symmetric 40x40 as lower triangles: 3 x 40x40 + 3 x 40)", 3 * m40 + 3 * 40 * 8, size_of::<Care>()),
    ];
    let mut care_sum = 0;
    for (part, what, b, whole) in groups {
        care_sum += b;
        println!("| {part} | {what} | {b} |");
        if whole > 0 {
            println!("| {part} | scalars and flags | {} |", whole - care_sum);
        }
    }
    let ft = size_of::<FactoredFiniteTime<40>>();
    let ft_listed = expm_vectors + 2 * chol + m40 + 40 * usz;
    println!("| FactoredFiniteTime<40> | expm (ExpmVectors<40>: ipiv, x1, x2, ext; its 9 matrices are blocks of the CARE's scratch) | {expm_vectors} |");
    println!(
        "| FactoredFiniteTime<40> | chol, chol_kappa (2 CholeskyWorkspace<40>) | {} |",
        2 * chol
    );
    println!("| FactoredFiniteTime<40> | e_schur (40x40); ext (40 usize); its {FINITE_TIME_SCRATCH} scratch blocks (the exponential's 9, P, W, kappa~) are the CARE's | {} |", m40 + 40 * usz);
    println!("| FactoredFiniteTime<40> | flags | {} |", ft - ft_listed);
    let dense = size_of::<FiniteTimeWorkspace<40>>();
    println!("| FiniteTimeWorkspace<40> (the dense reference path, not in the controller) | FactoredFiniteTime<40>; its own scratch ({FINITE_TIME_SCRATCH} x 40x40), ut; expm (ExpmWorkspace<40>); lyap (LyapunovWorkspace<40>); acl, kappa, e, phi (4 x 40x40) | {dense} |");
    println!("| SchurForm<40> | a, u, ut, t, tt, t2, t2t (7 x 40x40); scalars | {schur} |");
    println!("| LyapunovWorkspace<40> (not in the controller) | SchurForm<40>; w, tmp, tmp2 (3 x 40x40) | {lyap} |");
    println!("| ExpmWorkspace<40> | a, a2, a4, a6, u, v, tmp, b1, b2 (9 x 40x40); ipiv, x1, x2, ext | {expm} |");
    println!("| CholeskyWorkspace<40> | l (40x40); v, w | {chol} |");
    let lyap_listed = 10 * m40;
    let schur_listed = 7 * m40;
    let expm_listed = 9 * m40 + 40 * (2 * usz + 2 * 8);
    let ok = care_sum <= size_of::<Care>()
        && size_of::<Care>() - care_sum < 256
        && ft_listed <= ft
        && ft - ft_listed < 64
        && dense == ft + (FINITE_TIME_SCRATCH + 1 + 4) * m40 + expm + lyap
        && lyap_listed <= lyap
        && lyap - lyap_listed < 64
        && lyap == schur + 3 * m40
        && schur_listed <= schur
        && schur - schur_listed < 64
        && expm_listed <= expm
        && expm - expm_listed < 64;
    println!(
        "\nlisted buffers against size_of: {}",
        if ok {
            "complete (only scalars and flags unlisted)"
        } else {
            "MISMATCH: a workspace changed; update this table"
        }
    );
    Ok(ok)
}

/// The x86-64 instruction counts of the C program's steps under
/// `valgrind --tool=callgrind --collect-atstart=no --toggle-collect=sms20_step
/// --dump-after=sms20_step`: one dump per `sms20_step` call (`callgrind.out.PID.K`, K = 1 the
/// arming step), its `totals:` line the step's instructions.
fn callgrind(args: &[String]) -> Result<bool, String> {
    let dir = PathBuf::from(required(args, "--dir")?);
    let out = PathBuf::from(required(args, "--out")?);
    let mut dumps: Vec<(u64, u64)> = vec![];
    for entry in std::fs::read_dir(&dir).map_err(|e| format!("{}: {e}", dir.display()))? {
        let path = entry.map_err(|e| e.to_string())?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let Some(k) = name
            .strip_prefix("callgrind.out.")
            .and_then(|r| r.split_once('.'))
            .and_then(|(_, k)| k.parse::<u64>().ok())
        else {
            continue;
        };
        let text =
            std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let total = text
            .lines()
            .find_map(|l| l.strip_prefix("totals:"))
            .and_then(|v| v.trim().parse::<u64>().ok())
            .ok_or_else(|| format!("{}: no totals line", path.display()))?;
        dumps.push((k, total));
    }
    dumps.sort();
    if dumps.len() < 2 {
        return Err(format!("{}: fewer than two step dumps", dir.display()));
    }
    let cold = dumps[0].1;
    let mut warm: Vec<f64> = dumps[1..].iter().map(|d| d.1 as f64).collect();
    warm.sort_by(f64::total_cmp);
    let p50 = percentile(&warm, 50.0).ok_or("no steps")?;
    let report = json!({
        "target": "x86_64-unknown-linux-gnu",
        "cpu": "x86-64 (baseline ISA), the host build of the static library",
        "steps": warm.len(),
        "instructions_per_step": {
            "p50": p50 as u64,
            "max": *warm.last().unwrap_or(&0.0) as u64,
            "cold_start": cold,
            "over": "the recorded steps (warm); cold_start is the arming step at t = 0",
        },
        "instruction_counting": "valgrind callgrind, inside sms20_step only (--toggle-collect), one dump per call",
    });
    let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
    std::fs::write(&out, text + "\n").map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(true)
}
