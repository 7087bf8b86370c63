//! The C programs of `c/` compile against the committed header and the static library with the
//! system's `cc` and fly the recorded states of the paper's regulation through the C interface:
//! the single-task step matches the commands the Rust simulator recorded (`fixtures/`, from
//! `sms-sim run`); the two-task entry points match the Rust two-task law (`GainSolver`,
//! `GainHandover`, `CommandLaw` of `controller::control`) run on the same schedule, bit for bit.

use controller::control::arming;
use controller::control::command::{CommandLaw, CommandOptions};
use controller::control::gain::Stamp;
use controller::control::gain_solver::GainSolver;
use controller::control::handover::GainHandover;
use controller::models::SMS20;
use controller::paper::regulation_config;
use controller::regulator::Law;
use controller::State;
use nalgebra::SVector;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn fixture() -> PathBuf {
    dir().join("fixtures/paper_regulation_head.csv")
}

/// Compile `c/NAME.c` against the header and the static library, run it with `args`.
fn run_c(name: &str, args: &[&str]) -> Output {
    // `cargo test` builds the rlib only: build the static library the C program links
    // (target/release/deps/c_program-HASH -> target/release/libflight_image.a).
    let build = Command::new(env!("CARGO"))
        .args(["build", "--release", "-q", "-p", "flight-image", "--lib"])
        .status()
        .expect("cargo build");
    assert!(build.success(), "cargo build -p flight-image --lib failed");
    let exe = std::env::current_exe().unwrap();
    let lib = exe
        .parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("libflight_image.a");
    assert!(lib.exists(), "{} not built", lib.display());
    let out = std::env::temp_dir().join(format!("sms20_{name}_{}", std::process::id()));
    let cc = Command::new("cc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-O2", "-I"])
        .arg(dir().join("include"))
        .arg(dir().join(format!("c/{name}.c")))
        .arg(&lib)
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&out)
        .output()
        .expect("cc");
    assert!(
        cc.status.success(),
        "cc: {}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let run = Command::new(&out)
        .args(args)
        .output()
        .expect("run the C program");
    let _ = std::fs::remove_file(&out);
    assert!(
        run.status.success(),
        "{}{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    run
}

#[test]
fn c_program_flies_the_paper_regulation() {
    let run = run_c("paper_regulation", &[fixture().to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("100 steps"), "{stdout}");
}

/// t and x = [q; qd] of every row of a trajectory CSV.
fn states(path: &Path) -> Vec<(f64, State<20>)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let cols = |prefix: &str| -> Vec<usize> {
        (0..header.len())
            .filter(|&i| header[i].starts_with(prefix))
            .collect()
    };
    let (q, qd) = (cols("q_"), cols("qd_"));
    assert_eq!((q.len(), qd.len()), (20, 20));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|s| s.parse().unwrap()).collect();
            (
                v[0],
                State::new(
                    SVector::from_fn(|i, _| v[q[i]]),
                    SVector::from_fn(|i, _| v[qd[i]]),
                ),
            )
        })
        .collect()
}

/// The Rust two-task law on the schedule of `c/two_task_regulation.c`: armed on the first
/// state, a gain solve published on every tick k with k % period == 0, a command every tick.
fn rust_two_task(states: &[(f64, State<20>)], period: u64) -> Vec<[f64; 20]> {
    let mut solver = Box::new(
        GainSolver::<20, 40, 80>::new(SMS20, regulation_config(Law::FiniteTimeSdre)).unwrap(),
    );
    let handover = Box::new(GainHandover::<20, 40>::new());
    let mut law = Box::new(CommandLaw::<20, 40>::new(CommandOptions::default()).unwrap());
    let arming = states[0].1.check(Stamp { tick: 0, t: 0.0 }).unwrap();
    arming::arm(&mut solver, &mut law, arming).unwrap();
    let mut out = Vec::new();
    for (k, (t, x)) in states.iter().enumerate() {
        let now = Stamp {
            tick: k as u64,
            t: *t,
        };
        let x = x.check(now).unwrap();
        if now.tick % period == 0 {
            let mut publisher = handover.publisher().unwrap();
            solver.solve(x).unwrap();
            publisher.publish(solver.gain().unwrap());
        }
        law.refresh(&handover);
        let mut u = SVector::<f64, 20>::zeros();
        let h = law.command(x, &mut u);
        assert!(h.error.is_none(), "tick {k}: {h:?}");
        out.push(u.into());
    }
    out
}

#[test]
fn c_two_task_program_matches_the_rust_two_task_law() {
    let period = 5;
    let run = run_c(
        "two_task_regulation",
        &[fixture().to_str().unwrap(), &period.to_string()],
    );
    let expected = rust_two_task(&states(&fixture()), period);
    let stdout = String::from_utf8_lossy(&run.stdout);
    let rows: Vec<Vec<&str>> = stdout.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), expected.len(), "{stdout}");
    for (k, (row, u)) in rows.iter().zip(&expected).enumerate() {
        assert_eq!(row[0].parse::<usize>().unwrap(), k);
        // Fresh, of age k mod P ticks (the C program checks it too), finite-time mode.
        assert_eq!(
            row[1].parse::<u32>().unwrap(),
            flight_image::SMS20_GAIN_FRESH
        );
        assert_eq!(row[2].parse::<u64>().unwrap(), k as u64 % period);
        assert_eq!(
            row[3].parse::<u32>().unwrap(),
            flight_image::SMS20_MODE_FINITE_TIME
        );
        let c: Vec<f64> = row[4..].iter().map(|s| s.parse().unwrap()).collect();
        assert_eq!(c.len(), 20);
        for j in 0..20 {
            assert_eq!(
                c[j].to_bits(),
                u[j].to_bits(),
                "tick {k}, u[{j}]: {} vs {}",
                c[j],
                u[j]
            );
        }
    }
}
