//! `flight-pil-host run`: one closed-loop run on the virtual time base, its report and checks.

use flight_image::pil::evidence::RunRecord;
use flight_image::pil::fault_check::{self, Rules};
use flight_image::pil::faults::{Fault, FaultPlan};
use flight_image::pil::fifo::FifoLink;
use flight_image::pil::plant::{Applied, SimPlant};
use flight_image::pil::qemu::{self, Qemu, Target, TimeBase};
use flight_image::pil::realtime::{RealFigures, RealSession};
use flight_image::pil::report::{self, FinalError, RealBudget, Summary};
use flight_image::pil::scenario::{max_abs_q_error, PilScenario};
use flight_image::pil::session::{Spec, VirtualSession};
use flight_image::pil::uart::{self, UartLink};
use flight_image::{SMS20_DOF, SMS20_STATES};
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The final error's limit against the in-process two-rate law (issue 24).
const FINAL_ERROR_LIMIT: f64 = 0.05;

fn flag<'a>(args: &'a [String], name: &str) -> Option<&'a str> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(String::as_str)
}

fn all<'a>(args: &'a [String], name: &str) -> Vec<&'a str> {
    args.windows(2)
        .filter(|w| w[0] == name)
        .map(|w| w[1].as_str())
        .collect()
}

fn required<'a>(args: &'a [String], name: &str) -> Result<&'a str, String> {
    flag(args, name).ok_or_else(|| format!("missing {name}"))
}

fn number<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> Result<T, String> {
    match flag(args, name) {
        None => Ok(default),
        Some(v) => v.parse().map_err(|_| format!("{name} {v:?}: not a number")),
    }
}

/// What `run` was asked to do.
struct Options {
    target: Target,
    elf: PathBuf,
    scenario_path: PathBuf,
    out: PathBuf,
    mips: f64,
    duration: f64,
    time_base: TimeBase,
    hold_ticks: u32,
    spec: Spec,
    sc: PilScenario,
}

fn options(args: &[String]) -> Result<Options, String> {
    let target = Target::parse(required(args, "--target")?)?;
    let mips: f64 = number(args, "--mips", 500.0)?;
    let scenario_path = PathBuf::from(required(args, "--scenario")?);
    let sc = PilScenario::load(&scenario_path)?;
    let rate = sc.rate_hz();
    let duration: f64 = number(args, "--duration", sc.scenario.duration)?;
    let unit = target.timer_unit_ns();
    let mut period_ns = (mips * 1e6 / rate).round() as u64;
    if !(mips.is_finite() && mips > 0.0 && period_ns.is_multiple_of(unit)) {
        return Err(format!(
            "--mips {mips}: the tick of {period_ns} instructions is not a multiple of the {}'s timer unit ({unit} ns)",
            target.name()
        ));
    }
    let faults = FaultPlan {
        faults: all(args, "--fault")
            .into_iter()
            .map(|s| Fault::parse(s, rate))
            .collect::<Result<_, _>>()?,
    };
    let time_base = match flag(args, "--time-base").unwrap_or("virtual") {
        "virtual" => TimeBase::Virtual,
        "real" if faults.faults.is_empty() => TimeBase::Real,
        "real" => return Err("--fault: the faults run on the virtual time base".into()),
        other => return Err(format!("--time-base {other:?}: virtual or real")),
    };
    if time_base == TimeBase::Real {
        // The image's watchdog tick: 1 ms of its clock (its instructions, while it runs).
        period_ns = (1e9 / rate).round() as u64;
    }
    let spec = Spec {
        config: sc.config,
        period_ns,
        timer_unit_ns: unit,
        ticks: (duration * rate).round() as u64,
        q_limit: number(args, "--q-limit", 10.0)?,
        qd_limit: number(args, "--qd-limit", 100.0)?,
        link_timeout_ticks: number(args, "--link-timeout-ticks", 5)?,
        faults,
        chunk_timeout: Duration::from_secs(120),
    };
    Ok(Options {
        target,
        elf: PathBuf::from(required(args, "--elf")?),
        scenario_path,
        out: PathBuf::from(required(args, "--out")?),
        mips,
        duration,
        time_base,
        hold_ticks: number(args, "--hold-ticks", 3)?,
        spec,
        sc,
    })
}

/// QEMU started, the run flown on its time base: the record, the real time base's figures,
/// the plant, the host's seconds.
fn fly(o: &Options) -> Result<(RunRecord, Option<RealFigures>, SimPlant, f64), String> {
    let work = o.out.join("work");
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work).map_err(|e| format!("{}: {e}", work.display()))?;
    let (dynamics, x0) = o.sc.plant()?;
    let mut plant = SimPlant::new(dynamics, x0, o.hold_ticks);
    let wall = Instant::now();
    let (rec, real) = match o.time_base {
        TimeBase::Virtual => {
            let mut link = FifoLink::create(&work)?;
            let mut qemu = Qemu(qemu::spawn(o.target, o.time_base, &o.elf, &work, "none")?);
            let rec = VirtualSession::new(&mut link, &mut qemu.0, &o.spec).run(&mut plant)?;
            (rec, None)
        }
        TimeBase::Real => {
            let (listener, serial) = uart::listen(&work)?;
            let mut qemu = Qemu(qemu::spawn(o.target, o.time_base, &o.elf, &work, &serial)?);
            let mut link = UartLink::accept(&listener, &mut qemu.0, Duration::from_secs(30))?;
            let (rec, fig) =
                RealSession::new(&mut link, &o.spec).run(&mut plant, o.sc.rate_hz())?;
            (rec, Some(fig))
        }
    };
    Ok((rec, real, plant, wall.elapsed().as_secs_f64()))
}

/// The image's final error beside the in-process two-task law: on the image's own schedule
/// (virtual time base, one boot) and at one matched P and L.
fn final_error(
    o: &Options,
    rec: &RunRecord,
    plant: &SimPlant,
    summary: &Summary,
) -> Result<FinalError, String> {
    let (sc, ticks) = (&o.sc, o.spec.ticks);
    let (p, l) = report::two_rate_of(&summary.gain, sc.rate_hz());
    let reference = sc.two_rate_reference(p, l, ticks)?;
    let last_image = plant_final(plant, ticks)?;
    let image_err = max_abs_q_error(&last_image, &sc.target_q);
    let ref_err = max_abs_q_error(reference.last().ok_or("no reference")?, &sc.target_q);
    let scheduled = match (o.time_base, rec.schedule()) {
        (TimeBase::Virtual, Some(sched)) => {
            let xs = sc.schedule_reference(&sched, ticks)?;
            let mut states: Vec<[f64; SMS20_STATES]> =
                plant.trajectory.iter().map(|r| r.x).collect();
            states.push(last_image);
            let dev = states
                .iter()
                .zip(&xs)
                .flat_map(|(a, b)| a.iter().zip(b).map(|(p, q)| (p - q).abs()))
                .fold(0.0f64, f64::max);
            let err = max_abs_q_error(xs.last().ok_or("no reference")?, &sc.target_q);
            Some((err, dev, states == xs))
        }
        _ => None,
    };
    Ok(FinalError {
        image: image_err,
        schedule_reference: scheduled.map(|s| s.0),
        schedule_difference: scheduled.map(|s| (image_err - s.0).abs() / s.0),
        schedule_trajectory_max_abs_difference: scheduled.map(|s| s.1),
        schedule_bit_identical: scheduled.map(|s| s.2),
        reference: ref_err,
        reference_period_ticks: p,
        reference_latency_ticks: l,
        relative_difference: (image_err - ref_err).abs() / ref_err,
        limit: FINAL_ERROR_LIMIT,
    })
}

pub fn run(args: &[String]) -> Result<bool, String> {
    let o = options(args)?;
    let rate = o.sc.rate_hz();
    let (rec, real, plant, host_s) = fly(&o)?;
    let (summary_period, budget) = match &real {
        // A tick of host time is this many of the image's instructions.
        Some(f) => (
            (f.effective_mips * 1e6 / rate).max(1.0) as u64,
            Some(RealBudget {
                effective_mips: f.effective_mips,
                budget_us: 0.5e6 / rate,
            }),
        ),
        None => (o.spec.period_ns, None),
    };
    let summary = report::summarize(&rec, summary_period, rate, budget);
    let final_error = final_error(&o, &rec, &plant, &summary)?;
    let rules = Rules {
        link_timeout_ticks: o.spec.link_timeout_ticks,
        hold_ticks: o.hold_ticks,
    };
    let fault_outcomes = fault_check::outcomes(&o.spec.faults, &rec, rules);
    let mut failures = checks(
        &summary,
        &final_error,
        o.spec.faults.faults.is_empty(),
        o.time_base == TimeBase::Real,
    );
    for f in &fault_outcomes {
        failures.extend(f.failures.iter().map(|e| format!("{}: {e}", f.fault)));
    }
    let out = &o.out;
    write_trajectory(&out.join("trajectory.csv"), &plant)?;
    write_solves(&out.join("solves.csv"), &rec)?;
    write_ticks(&out.join("ticks.csv"), &rec)?;
    let report = json!({
        "target": o.target.name(),
        "cpu": o.target.description(),
        "time_base": match o.time_base {
            TimeBase::Virtual => "virtual: QEMU -icount shift=0,sleep=off (1 instruction per ns of virtual time); the plant in lock-step",
            TimeBase::Real => "real: QEMU -icount shift=0,sleep=on as fast as the host emulates; the plant at its rate in host time; the link the UART on a Unix socket",
        },
        "real_time": real,
        "host_load": load_average(),
        "modelled_mips": o.mips,
        "tick_period_instructions": o.spec.period_ns,
        "scenario": o.scenario_path.display().to_string(),
        "duration_s": o.duration,
        "ticks": o.spec.ticks,
        "host_seconds": host_s,
        "faults": o.spec.faults,
        "fault_outcomes": fault_outcomes,
        "summary": summary,
        "final_error": final_error,
        "failures": failures,
        "pass": failures.is_empty(),
    });
    let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
    std::fs::write(out.join("report.json"), text + "\n")
        .map_err(|e| format!("{}: {e}", out.display()))?;
    for f in &fault_outcomes {
        println!("  fault {}: {}", f.fault, f.facts);
    }
    if let Some(f) = &real {
        println!(
            "  real time base: effective {:.1} MIPS, round trip p50 {:.0} us, plant lateness p99.9 {:.0} us (load {})",
            f.effective_mips,
            f.round_trip_us.map_or(f64::NAN, |p| p.p50),
            f.plant_lateness_us.map_or(f64::NAN, |p| p.p999),
            load_average()
        );
    }
    let base = match o.time_base {
        TimeBase::Virtual => format!("{} MIPS (virtual time)", o.mips),
        TimeBase::Real => "the host's emulation speed (real time)".to_string(),
    };
    print_summary(o.target, &base, &summary, &final_error, host_s, &failures);
    Ok(failures.is_empty())
}

/// The host's load average (1, 5, 15 min) during the run, for the real time base's figures.
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

/// The plant's state after `ticks` ticks: the step of the last row from its state.
fn plant_final(plant: &SimPlant, ticks: u64) -> Result<[f64; SMS20_STATES], String> {
    use flight_image::pil::plant::Plant;
    let s = plant.state();
    if s.tick != ticks {
        return Err(format!("the run ended at tick {} of {ticks}", s.tick));
    }
    Ok(s.x)
}

/// The verdict's checks (empty: pass). On the real time base a late command is the host's
/// unless the command task's own instructions at the effective rate exceed half a tick
/// (`misses_not_injected` counts those).
fn checks(s: &Summary, f: &FinalError, no_faults: bool, real: bool) -> Vec<String> {
    let mut out = Vec::new();
    if s.final_record.is_none() {
        out.push("the image sent no Final (its stacks and counters are missing)".into());
    }
    let d = &s.deadlines;
    if d.late > 0 && !real {
        out.push(format!("{} commands sent after their deadline", d.late));
    }
    if d.misses_not_injected > 0 {
        out.push(format!(
            "{} ticks without an answer that no injected fault explains",
            d.misses_not_injected
        ));
    }
    if let (true, Some(d), Some(r)) = (no_faults, f.schedule_difference, f.schedule_reference) {
        if !(d.is_finite() && d <= f.limit) {
            out.push(format!(
                "final error {:.4} is {:.1} % from the in-process two-rate law's {r:.4} on the image's schedule (limit {:.0} %)",
                f.image,
                100.0 * d,
                100.0 * f.limit
            ));
        }
    }
    out
}

fn write_trajectory(path: &Path, plant: &SimPlant) -> Result<(), String> {
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?,
    );
    let mut head = vec!["t".to_string()];
    head.extend((0..SMS20_DOF).map(|i| format!("q{i}")));
    head.extend((0..SMS20_DOF).map(|i| format!("qd{i}")));
    head.extend((0..SMS20_DOF).map(|i| format!("u{i}")));
    head.push("applied".into());
    let io = |e: std::io::Error| format!("{}: {e}", path.display());
    writeln!(w, "{}", head.join(",")).map_err(io)?;
    for r in &plant.trajectory {
        let mut line = format!("{:?}", r.t);
        for v in r.x.iter().chain(r.u.iter()) {
            line.push_str(&format!(",{v:?}"));
        }
        let a = match r.applied {
            Applied::Command => "command",
            Applied::Held => "held",
            Applied::Safe => "safe",
        };
        writeln!(w, "{line},{a}").map_err(io)?;
    }
    w.flush().map_err(io)
}

fn write_solves(path: &Path, rec: &flight_image::pil::evidence::RunRecord) -> Result<(), String> {
    let mut text = String::from(
        "solve,boot,snapshot_tick,status,error,care,care_iterations,instructions,duration_ns,end_ns\n",
    );
    for s in &rec.solves {
        text.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            s.solve,
            s.boot,
            s.snapshot_tick,
            s.status,
            s.error,
            s.care,
            s.care_iterations,
            s.instructions,
            s.duration_ns,
            s.end_ns
        ));
    }
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

/// One row per tick: the fault, the deadline and the send, the command's figures, what the
/// plant applied.
fn write_ticks(path: &Path, rec: &flight_image::pil::evidence::RunRecord) -> Result<(), String> {
    let mut text = String::from("tick,rx_fault,tx_fault,deadline_ns,sent_ns,on_time,check,status,mode,gain_state,gain_age_ticks,instructions_to_seal,previous_instructions,crc_errors,link_losses,delivered,applied\n");
    let opt = |v: Option<u64>| v.map_or(String::new(), |v| v.to_string());
    for t in &rec.ticks {
        let c = t.command.as_ref();
        let f = |g: &dyn Fn(&flight_image::pil::evidence::CommandFields) -> String| {
            c.map_or(String::new(), g)
        };
        text.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            t.tick,
            serde_json::to_string(&t.rx_fault)
                .unwrap_or_default()
                .replace(',', ";"),
            serde_json::to_string(&t.tx_fault)
                .unwrap_or_default()
                .replace(',', ";"),
            opt(t.deadline_ns),
            opt(t.sent_ns),
            t.on_time.map_or(String::new(), |b| b.to_string()),
            f(&|c| c.check.to_string()),
            f(&|c| c.status.to_string()),
            f(&|c| c.mode.to_string()),
            f(&|c| c.gain_state.to_string()),
            f(&|c| if c.gain_age_ticks == u64::MAX {
                String::new()
            } else {
                c.gain_age_ticks.to_string()
            }),
            f(&|c| c.instructions_to_seal.to_string()),
            f(&|c| c.previous_instructions.to_string()),
            f(&|c| c.link.crc_errors.to_string()),
            f(&|c| c.link.link_losses.to_string()),
            t.delivered,
            serde_json::to_string(&t.applied)
                .unwrap_or_default()
                .trim_matches('"'),
        ));
    }
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

fn print_summary(
    target: Target,
    base: &str,
    s: &Summary,
    f: &FinalError,
    host_s: f64,
    failures: &[String],
) {
    let d = &s.deadlines;
    println!(
        "{} at {base}: {} states, {} answered on time ({} withheld), {} late, misses {:?}",
        target.name(),
        d.states,
        d.answered_on_time,
        d.withheld,
        d.late,
        d.misses_by_cause
    );
    if let Some(p) = &s.command_instructions {
        println!(
            "  command task, interrupt to command sent: p50 {:.0}, p99.9 {:.0}, max {:.0} instructions",
            p.p50, p.p999, p.max
        );
    }
    let g = &s.gain;
    if let (Some(i), Some(t)) = (&g.instructions, &g.duration_ticks) {
        println!(
            "  gain solves: {} ({} failed), instructions p50 {:.0} max {:.0}, duration p50 {:.1} max {:.1} ticks, {:.1} gains/s",
            g.solves, g.failed, i.p50, i.max, t.p50, t.max, g.gains_per_s
        );
    }
    if let Some(a) = &g.age_ticks {
        println!(
            "  gain age p50 {:.0}, p99 {:.0}, max {:.0} ticks; commands fresh {}, held {}, fallback {}, safe {}",
            a.p50, a.p99, a.max, g.fresh_commands, g.held_commands, g.fallback_commands, g.safe_commands
        );
    }
    if let Some(fr) = &s.final_record {
        println!(
            "  stacks: thread {} B, interrupt {} B; static {} B",
            fr.thread_stack_bytes,
            fr.irq_stack_bytes,
            s.boots.first().map_or(0, |b| b.static_bytes)
        );
    }
    if let (Some(r), Some(d), Some(dev), Some(same)) = (
        f.schedule_reference,
        f.schedule_difference,
        f.schedule_trajectory_max_abs_difference,
        f.schedule_bit_identical,
    ) {
        println!(
            "  final max |q - q_ref| {:.5}; in-process law on the image's schedule {r:.5}: {:.2} % (trajectories {}; max |dx| {dev:.1e})",
            f.image,
            100.0 * d,
            if same { "bit-identical" } else { "differ" }
        );
    }
    println!(
        "  in-process two-rate law at one P {} and L {} (matched as the bridge matches them) {:.5}: {:.2} %",
        f.reference_period_ticks,
        f.reference_latency_ticks,
        f.reference,
        100.0 * f.relative_difference
    );
    println!("  host time {host_s:.1} s");
    for e in failures {
        println!("  FAIL: {e}");
    }
    println!("  {}", if failures.is_empty() { "PASS" } else { "FAIL" });
}
