//! Memory budget of one control step of the 20-DoF controller: the static workspace (the
//! `Sms20Controller` struct and its parts) and the measured stack high-water mark of `step`.
//!
//!     cargo run --release -p bench --bin stack_probe -- [--out bench/results/memory.json] \
//!         [--trajectory-steps 500]
//!
//! Stack measurement (stack painting), in a thread with a 64 MiB stack:
//! 1. `paint` (not inlined) owns a 4 MiB local array, which lies just below the frame of its
//!    caller `probe`, and fills it with a 64-bit pattern by volatile writes, then returns;
//! 2. `probe` calls `run_step` (not inlined), which runs one `Controller::step`; its frames
//!    reuse the memory the array occupied;
//! 3. `scan` (not inlined) reads the region back with volatile reads from the lowest address
//!    upwards: the first byte that differs from the pattern is the deepest the step reached.
//!
//! The high-water mark is `(address of a local of probe) - (deepest byte)`: the step's frames
//! plus the call into it. The same probe around an empty function gives the probe's own
//! overhead, reported as `probe_overhead_bytes` and subtracted in `net_bytes`. Reading the
//! region after `paint` returned reads stack memory no Rust object owns; that is what a stack
//! painter does, done with volatile reads of plain integers in a measurement tool only.
//!
//! Probed: the cold-start step (first step after `new`), a warm step (1 ms later), the
//! station-keeping hand-over past Tf, and every step of the first `--trajectory-steps` states
//! of the paper's regulation (maximum per CARE path).

use bench::rig;

use controller::dynamics::sdc::Sdc;
use controller::finite_time::{FactoredFiniteTime, FiniteTimeWorkspace, Problem};
use controller::linalg::{
    CarePath, CareWorkspace, CholeskyWorkspace, ExpmWorkspace, LyapunovForm, LyapunovWorkspace,
    Weight,
};
use controller::multibody::data::Data;
use controller::multibody::model::Model;
use controller::regulator::{Config, Health, Sms20Controller};
use controller::State;
use nalgebra::{Const, SMatrix};
use serde_json::json;
use std::hint::black_box;
use std::mem::size_of;

const PAINT_BYTES: usize = 4 << 20;
const WORDS: usize = PAINT_BYTES / 8;
const PATTERN: u64 = 0xA55A_C33C_5AA5_3CC3;
const THREAD_STACK: usize = 64 << 20;

/// Fill a `PAINT_BYTES` array just below the caller's frame with the pattern; return its
/// lowest address.
#[inline(never)]
fn paint() -> usize {
    let mut buf = core::mem::MaybeUninit::<[u64; WORDS]>::uninit();
    let p = buf.as_mut_ptr() as *mut u64;
    for i in 0..WORDS {
        // SAFETY: i < WORDS, inside the local array.
        unsafe { core::ptr::write_volatile(p.add(i), PATTERN) };
    }
    black_box(p) as usize
}

/// Lowest address in `[base, base + PAINT_BYTES)` whose byte differs from the pattern.
#[inline(never)]
fn scan(base: usize) -> Option<usize> {
    let p = base as *const u64;
    for i in 0..WORDS {
        // SAFETY: the region is part of this thread's mapped stack (painted just before).
        let w = unsafe { core::ptr::read_volatile(p.add(i)) };
        if w != PATTERN {
            // Little endian: byte k of the word is at address + k.
            let diff = w ^ PATTERN;
            let byte = diff.trailing_zeros() as usize / 8;
            return Some(base + 8 * i + byte);
        }
    }
    None
}

#[inline(never)]
fn run_step(ctrl: &mut Sms20Controller, t: f64, x: &State<20>) -> Health {
    ctrl.step(black_box(t), black_box(x))
}

#[inline(never)]
fn run_nothing(_ctrl: &mut Sms20Controller, _t: f64, _x: &State<20>) -> Health {
    black_box(Health {
        mode: controller::regulator::Mode::Safe,
        error: None,
        care: None,
        lyapunov_residual: None,
        margins: None,
        time_to_go: 0.0,
        source: None,
        gain_age: None,
        compensation: None,
    })
}

/// Stack bytes used by `f(ctrl, t, x)` below the frame of `probe`, and its health.
#[inline(never)]
fn probe(
    f: fn(&mut Sms20Controller, f64, &State<20>) -> Health,
    ctrl: &mut Sms20Controller,
    t: f64,
    x: &State<20>,
) -> (usize, Health) {
    let marker = 0u8;
    let top = black_box(&marker) as *const u8 as usize;
    let base = paint();
    assert!(
        base < top && top - base <= PAINT_BYTES + 4096,
        "paint region not just below the probe frame"
    );
    let h = f(ctrl, t, x);
    let deepest = scan(base).unwrap_or(top);
    assert!(
        deepest > base,
        "the step overflowed the {PAINT_BYTES}-byte painted region"
    );
    (top - deepest, h)
}

#[inline(never)]
fn run_dyn(f: &mut dyn FnMut()) {
    f()
}

/// Stack bytes used by the closure `f` below the frame of this function.
#[inline(never)]
fn probe_fn(f: &mut dyn FnMut()) -> usize {
    let marker = 0u8;
    let top = black_box(&marker) as *const u8 as usize;
    let base = paint();
    assert!(
        base < top && top - base <= PAINT_BYTES + 4096,
        "paint region not just below the probe frame"
    );
    run_dyn(f);
    let deepest = scan(base).unwrap_or(top);
    assert!(
        deepest > base,
        "overflowed the {PAINT_BYTES}-byte painted region"
    );
    top - deepest
}

/// Bytes between the probe's local and the top of the painted array (stack use shallower
/// than this is not seen).
#[inline(never)]
fn unpainted_band() -> usize {
    let marker = 0u8;
    let top = black_box(&marker) as *const u8 as usize;
    let base = paint();
    top - (base + PAINT_BYTES)
}

fn path(h: &Health) -> &'static str {
    match h.care {
        None => "none",
        Some(c) if c.fallback.is_some() => "fallback",
        Some(c) if c.path == CarePath::Cold => "cold",
        Some(_) => "warm",
    }
}

fn main() {
    let out = rig::arg("--out")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| rig::root().join("bench/results/memory.json"));
    let traj_steps: usize = rig::arg("--trajectory-steps")
        .map(|v| v.parse().expect("N"))
        .unwrap_or(500);
    let sizes = StaticSizes::of_controller();
    let probes = std::thread::Builder::new()
        .stack_size(THREAD_STACK)
        .spawn(move || Probes::run(traj_steps))
        .expect("spawn probe thread")
        .join()
        .expect("probe thread");
    print_report(&sizes, &probes);
    rig::write_json(&out, &report(&sizes, &probes));
    eprintln!("wrote {}", out.display());
}

/// The controller's static workspace: its parts and some building blocks, bytes.
struct StaticSizes {
    parts: Vec<(&'static str, usize)>,
    total: usize,
    sub: Vec<(&'static str, usize)>,
}

type Care = CareWorkspace<Const<40>, Const<20>, Const<80>>;

impl StaticSizes {
    fn of_controller() -> StaticSizes {
        let parts = [
            ("Model<20>", size_of::<Model<20>>()),
            ("Config<20, 40>", size_of::<Config<20, 40>>()),
            ("Data<20> (dynamics workspace)", size_of::<Data<20>>()),
            ("Sdc<20, 40> (A, B)", size_of::<Sdc<20, 40>>()),
            ("CareWorkspace<40, 20, 80>", size_of::<Care>()),
            (
                "FactoredFiniteTime<40> (finite-time flight path)",
                size_of::<FactoredFiniteTime<40>>(),
            ),
            ("Q, R, K, the gains, u and flags (rest)", 0),
        ];
        let total = size_of::<Sms20Controller>();
        let listed: usize = parts.iter().map(|p| p.1).sum();
        let mut parts: Vec<(&str, usize)> = parts.to_vec();
        parts.last_mut().unwrap().1 = total - listed;
        let sub = [
            (
                "LyapunovWorkspace<40> (2 in the CARE workspace)",
                size_of::<LyapunovWorkspace<Const<40>>>(),
            ),
            ("ExpmWorkspace<40>", size_of::<ExpmWorkspace<Const<40>>>()),
            (
                "CholeskyWorkspace<40>",
                size_of::<CholeskyWorkspace<Const<40>>>(),
            ),
            ("one 40x40 f64 matrix", size_of::<SMatrix<f64, 40, 40>>()),
            ("one 80x80 f64 matrix", size_of::<SMatrix<f64, 80, 80>>()),
        ];
        StaticSizes {
            parts,
            total,
            sub: sub.to_vec(),
        }
    }
}

/// A named probe of one step: name, stack bytes, CARE path, ok, mode.
type NamedStep = (&'static str, usize, &'static str, bool, String);

/// The stack high-water marks, measured on a thread with a large stack.
struct Probes {
    overhead: usize,
    named: Vec<NamedStep>,
    by_path: std::collections::BTreeMap<&'static str, (usize, usize)>,
    ntraj: usize,
    stages: Vec<(&'static str, usize)>,
    band: usize,
}

impl Probes {
    fn run(traj_steps: usize) -> Probes {
        let scen = rig::scenario();
        let mut ctrl = rig::controller(&scen);
        let (q, qd, qdd) = bench::state();
        let dt = 1.0 / scen.control_rate_hz;
        let x = State::new(q, qd);
        let x2 = State::new(q + qd * dt + qdd * (0.5 * dt * dt), qd + qdd * dt);
        let t = 0.5 * scen.tf;
        let (overhead, _) = probe(run_nothing, &mut ctrl, t, &x);
        let (cold, hc) = probe(run_step, &mut ctrl, t, &x);
        let (warm, hw) = probe(run_step, &mut ctrl, t + dt, &x2);
        let (station, hs) = probe(run_step, &mut ctrl, scen.tf + dt, &x);
        let named = vec![
            (
                "cold_start_step",
                cold,
                path(&hc),
                hc.ok(),
                format!("{:?}", hc.mode),
            ),
            (
                "warm_step",
                warm,
                path(&hw),
                hw.ok(),
                format!("{:?}", hw.mode),
            ),
            (
                "station_keeping_handover_step",
                station,
                path(&hs),
                hs.ok(),
                format!("{:?}", hs.mode),
            ),
        ];
        let (by_path, ntraj) = along_trajectory(&scen, traj_steps);
        let stages = stage_probes(&scen, &x, &x2, t);
        Probes {
            overhead,
            named,
            by_path,
            ntraj,
            stages,
            band: unpainted_band(),
        }
    }
}

/// Along the paper's trajectory, from a fresh controller: the deepest step per CARE path and the
/// number of steps of each; and the number of states.
fn along_trajectory(
    scen: &plant_sim::scenario::Scenario,
    traj_steps: usize,
) -> (
    std::collections::BTreeMap<&'static str, (usize, usize)>,
    usize,
) {
    let (traj, _) = rig::record_trajectory(traj_steps);
    let mut ctrl = rig::controller(scen);
    let mut by_path = std::collections::BTreeMap::<&str, (usize, usize)>::new();
    for p in &traj {
        let (b, h) = probe(run_step, &mut ctrl, p.t, &p.x);
        let e = by_path.entry(path(&h)).or_insert((0, 0));
        e.0 = e.0.max(b);
        e.1 += 1;
    }
    (by_path, traj.len())
}

/// The stages on their own (the same public functions, own boxed workspaces), at state `x`
/// and (warm) `x2`.
fn stage_probes(
    scen: &plant_sim::scenario::Scenario,
    x: &State<20>,
    x2: &State<20>,
    t: f64,
) -> Vec<(&'static str, usize)> {
    let (q, qd) = (x.q, x.qd);
    let model = &controller::models::SMS20;
    let cfg = plant_sim::run::controller_config::<20, 40>(scen);
    let mut data = Box::new(Data::<20>::new());
    let mut sd = Box::new(Sdc::<20, 40>::new());
    let mut care = Box::new(Care::new(Const::<40>, Const::<20>, Const::<80>).unwrap());
    let mut fin = Box::new(FiniteTimeWorkspace::<40>::new());
    let mut k = Box::new(SMatrix::<f64, 40, 40>::zeros());
    let qm = Box::new(SMatrix::<f64, 40, 40>::from_diagonal(&cfg.q));
    let rm = Box::new(SMatrix::<f64, 20, 20>::from_diagonal(&cfg.r));
    let (q2, qd2) = (x2.q, x2.qd);
    let mut stages = Vec::new();
    stages.push((
        "sdc (crba, Coriolis, M^-1, A, B)",
        probe_fn(&mut || {
            controller::dynamics::sdc::sdc(model, &mut data, &mut sd, &q, &qd, cfg.coriolis)
                .unwrap();
        }),
    ));
    stages.push((
        "CARE cold (sign function, both solutions)",
        probe_fn(&mut || {
            care.solve_cold(&sd.a, &sd.b, Weight::dense(&qm).unwrap(), &rm, &cfg.care)
                .unwrap();
        }),
    ));
    controller::dynamics::sdc::sdc(model, &mut data, &mut sd, &q2, &qd2, cfg.coriolis).unwrap();
    stages.push((
        "CARE warm K- (1 ms drift)",
        probe_fn(&mut || {
            care.solve_warm_antistabilizing(
                &sd.a,
                &sd.b,
                Weight::dense(&qm).unwrap(),
                &rm,
                &cfg.care,
            )
            .unwrap();
        }),
    ));
    let cl = care
        .current_closed_loop_minus()
        .expect("factored closed loop");
    let sm = &*Box::new(care.s_matrix());
    let (gm, km) = (care.g_matrix(), care.antistabilizing());
    stages.push((
        "finite-time gain (factored)",
        probe_fn(&mut || {
            let problem = Problem {
                closed_loop: cl,
                g: gm,
                k_minus: km,
                f: &cfg.f,
                tf: scen.tf,
            };
            fin.gain_factored(&problem, t, &mut k).unwrap();
        }),
    ));
    let mut lws = Box::new(LyapunovWorkspace::new(Const::<40>));
    let mut acl = Box::new(sd.a);
    acl.gemm(-1.0, sm, km, 1.0);
    stages.push((
        "Lyapunov: real Schur factorisation of Acl",
        probe_fn(&mut || {
            lws.factor(&acl).unwrap();
        }),
    ));
    stages.push((
        "Lyapunov: solve on the factored Acl",
        probe_fn(&mut || {
            lws.solve_factored(LyapunovForm::Standard, sm, &mut k)
                .unwrap();
        }),
    ));
    stages
}

fn print_report(sizes: &StaticSizes, p: &Probes) {
    let (parts, total, sub) = (&sizes.parts, sizes.total, &sizes.sub);
    let (overhead, named, by_path, ntraj, stages, band) =
        (p.overhead, &p.named, &p.by_path, p.ntraj, &p.stages, p.band);
    println!("Static workspace of one controller (Sms20Controller = Controller<20, 40, 80>):");
    for (n, b) in parts {
        println!("  {n:<60} {b:>9} B");
    }
    println!(
        "  {:<60} {total:>9} B ({:.1} KiB)",
        "total size_of::<Sms20Controller>()",
        total as f64 / 1024.0
    );
    for (n, b) in sub {
        println!("    {n:<74} {b:>9} B");
    }
    println!(
        "Stack high-water mark of one step (thread stack {} MiB, painted {} MiB):",
        THREAD_STACK >> 20,
        PAINT_BYTES >> 20
    );
    println!("  probe overhead (empty call): {overhead} B");
    for (n, b, p, ok, mode) in named {
        println!(
            "  {n:<32} {b:>8} B (net {:>8} B)  path {p}, mode {mode}, ok {ok}",
            b - overhead
        );
    }
    println!("  along the first {ntraj} states of the paper's regulation (max per CARE path):");
    for (p, (b, n)) in by_path {
        println!(
            "    {p:<10} {b:>8} B (net {:>8} B) over {n} steps",
            b - overhead
        );
    }
    println!("  stages alone (same public functions, own workspaces):");
    for (n, b) in stages {
        println!("    {n:<44} {b:>8} B");
    }
    println!("  (stack use shallower than {band} B below the probe's local is not seen)");
    let max_stack = max_stack(p);
    println!(
        "  worst case seen: {max_stack} B (net {} B)",
        max_stack - overhead
    );
}

/// The worst step seen (named steps and the trajectory), bytes.
fn max_stack(p: &Probes) -> usize {
    p.named
        .iter()
        .map(|n| n.1)
        .chain(p.by_path.values().map(|v| v.0))
        .max()
        .unwrap_or(0)
}

fn report(sizes: &StaticSizes, p: &Probes) -> serde_json::Value {
    let (parts, total, sub) = (&sizes.parts, sizes.total, &sizes.sub);
    let (overhead, named, by_path, ntraj, stages, band) =
        (p.overhead, &p.named, &p.by_path, p.ntraj, &p.stages, p.band);
    let max_stack = max_stack(p);
    json!({
        "tool": "bench/src/bin/stack_probe.rs",
        "machine": rig::machine(),
        "static_bytes": {
            "Sms20Controller": total,
            "parts": parts.iter().map(|(n, b)| json!({"part": n, "bytes": b})).collect::<Vec<_>>(),
            "building_blocks": sub.iter().map(|(n, b)| json!({"part": n, "bytes": b})).collect::<Vec<_>>(),
        },
        "stack": {
            "method": "paint 4 MiB below the probe frame with a 64-bit pattern (volatile), run one step in a \
                       non-inlined function from the same frame, scan for the deepest overwritten byte",
            "thread_stack_bytes": THREAD_STACK,
            "painted_bytes": PAINT_BYTES,
            "probe_overhead_bytes": overhead,
            "steps": named.iter().map(|(n, b, p, ok, mode)| json!({
                "step": n, "bytes": b, "net_bytes": b - overhead, "care_path": p, "ok": ok, "mode": mode})).collect::<Vec<_>>(),
            "unpainted_band_bytes": band,
            "stages": stages.iter().map(|(n, b)| json!({"stage": n, "bytes": b})).collect::<Vec<_>>(),
            "trajectory_states": ntraj,
            "trajectory_max_by_path": by_path.iter().map(|(p, (b, n))| json!({
                "care_path": p, "max_bytes": b, "net_bytes": b - overhead, "steps": n})).collect::<Vec<_>>(),
            "worst_bytes": max_stack,
            "worst_net_bytes": max_stack - overhead,
        },
    })
}
