//! The standalone processor-in-the-loop harness (issue 24): the PIL image on QEMU against the
//! plant-sim plant of a scenario in this process, on the virtual time base.
//!
//! ```text
//! flight-pil-host run --target cortex-m7 --elf IMAGE --scenario TOML --mips 500 --out DIR
//!     [--duration S] [--fault KIND@T[:D]]... [--link-timeout-ticks N] [--hold-ticks N]
//!     [--q-limit Q] [--qd-limit QD]
//! ```
//!
//! Writes `DIR/report.json`, `DIR/trajectory.csv` (the plant: t, q, qd, u, what was applied),
//! `DIR/ticks.csv` (each tick: fault, deadline, send, the command's figures) and
//! `DIR/solves.csv` (each gain solve), prints the figures; exit 0 when every check passed, 1
//! when one failed, 2 when the run could not be made. `flight-pil-host table REPORT.json...`
//! prints the runs as one markdown table.

mod run;
mod table;

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("run") => run::run(&args[1..]),
        Some("table") => table::table(&args[1..]),
        _ => Err("usage: flight-pil-host run --target T --elf IMAGE --scenario TOML --mips R --out DIR [--duration S] [--fault KIND@T[:D]]...".into()),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("flight-pil-host: {e}");
            ExitCode::from(2)
        }
    }
}
