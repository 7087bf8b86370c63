//! `sms-sim mc run DIR --shard I/K [--jobs J] [--only 17,42] [--trajectory-every T]`: the runs
//! of shard I of K (the indices i with i mod K = I), J at a time. Each run is written into a
//! temporary directory (`applied.json`, `summary.json`, `timing.json`, optionally
//! `trajectory.csv`, then the `complete` marker) and renamed into `run_NNNNNN/` in one step,
//! so a killed shard leaves finished runs whole and unfinished ones as temporary directories
//! that the next start removes and redoes. `--only` re-runs the listed runs even when finished
//! (bit-identical: everything comes from the manifest).

use super::campaign::{Campaign, N};
use super::outcome::{error_summary, summarize};
use super::sink::{CampaignSink, TrajectoryWriter};
use crate::commands::CmdError;
use crate::dispersion::params::{read_back, Value};
use crate::output::campaign::manifest::{run_dir_name, COMPLETE_MARKER};
use crate::output::campaign::run_files::{Applied, RunSummary, Status, Timing};
use crate::run::{run_streamed, MarginCheck, RunEnd};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Stack of a worker thread, bytes (reserved, not committed).
const WORKER_STACK_BYTES: usize = 64 << 20;

/// Which runs a shard takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// `I/K` with 0 <= I < K.
    pub fn parse(text: &str) -> Result<Shard, String> {
        let bad = || format!("--shard {text}: expected I/K with 0 <= I < K, e.g. 0/4");
        let (i, k) = text.split_once('/').ok_or_else(bad)?;
        let (index, count): (u64, u64) = (
            i.trim().parse().map_err(|_| bad())?,
            k.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    pub fn owns(&self, run: u64) -> bool {
        run % self.count == self.index
    }
}

/// What `mc run` was asked to do.
pub struct RunRequest {
    pub shard: Shard,
    pub jobs: usize,
    pub only: Option<Vec<u64>>,
    /// Write every this many ticks a row of `trajectory.csv` (None: no trajectory).
    pub trajectory_every: Option<u64>,
    pub verbose: bool,
}

/// Parse `--only 17,42`.
pub fn parse_only(text: &str) -> Result<Vec<u64>, String> {
    text.split(',')
        .map(|p| {
            p.trim()
                .parse::<u64>()
                .map_err(|_| format!("--only {text}: '{p}' is not a run index"))
        })
        .collect()
}

/// Remove what killed runs of this shard left: temporary directories, and run directories
/// without the completion marker.
fn clean_partials(c: &Campaign, shard: Shard) -> Result<(), CmdError> {
    let entries = std::fs::read_dir(&c.dir)
        .map_err(|e| CmdError::Failed(format!("{}: {e}", c.dir.display())))?;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix("run_") else {
            continue;
        };
        let (num, partial) = match rest.split_once('.') {
            Some((n, _)) => (n, true),
            None => (rest, false),
        };
        let Ok(index) = num.parse::<u64>() else {
            continue;
        };
        let stale = partial || !e.path().join(COMPLETE_MARKER).is_file();
        if shard.owns(index) && stale {
            std::fs::remove_dir_all(e.path())
                .map_err(|err| CmdError::Failed(format!("{}: {err}", e.path().display())))?;
        }
    }
    Ok(())
}

/// `sms-sim mc run`. Returns 0 when every run of the shard is finished.
pub fn run_command(dir: &Path, req: &RunRequest) -> Result<u8, CmdError> {
    let c = Campaign::open(dir)?;
    let runs = c.manifest.header.runs;
    let todo: Vec<u64> = match &req.only {
        Some(list) => {
            if let Some(bad) = list.iter().find(|&&i| i >= runs) {
                return Err(CmdError::Input(format!(
                    "--only: run {bad} is not in the campaign (runs 0 to {})",
                    runs - 1
                )));
            }
            list.iter()
                .copied()
                .filter(|&i| req.shard.owns(i))
                .collect()
        }
        None => {
            clean_partials(&c, req.shard)?;
            (0..runs)
                .filter(|&i| req.shard.owns(i) && !c.is_complete(i))
                .collect()
        }
    };
    let next = AtomicUsize::new(0);
    let errors = Mutex::new(Vec::new());
    let counts = Mutex::new([0u64; 3]);
    let started = Instant::now();
    std::thread::scope(|scope| {
        for worker in 0..req.jobs.max(1).min(todo.len().max(1)) {
            let (c, todo, next, errors, counts) = (&c, &todo, &next, &errors, &counts);
            // The controller's workspaces are built on the stack before they are boxed: a
            // worker gets the main thread's room and more.
            let builder = std::thread::Builder::new().stack_size(WORKER_STACK_BYTES);
            let spawned = builder.spawn_scoped(scope, move || loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&index) = todo.get(k) else { break };
                match run_one(c, index, worker, req.trajectory_every) {
                    Ok(summary) => {
                        let slot = summary.status as usize;
                        if let Ok(mut n) = counts.lock() {
                            n[slot] += 1;
                        }
                        if req.verbose {
                            eprintln!("run {index}: {}", summary.status.name());
                        }
                    }
                    Err(e) => {
                        if let Ok(mut v) = errors.lock() {
                            v.push(e);
                        }
                    }
                }
            });
            if let Err(e) = spawned {
                if let Ok(mut v) = errors.lock() {
                    v.push(format!("cannot start worker {worker}: {e}"));
                }
            }
        }
    });
    let n = counts.into_inner().unwrap_or_default();
    let errors = errors.into_inner().unwrap_or_default();
    eprintln!(
        "sms-sim mc run: shard {}/{}: {} runs in {:.1} s ({} pass, {} fail, {} error), {} not written",
        req.shard.index,
        req.shard.count,
        n.iter().sum::<u64>(),
        started.elapsed().as_secs_f64(),
        n[Status::Pass as usize],
        n[Status::Fail as usize],
        n[Status::Error as usize],
        errors.len()
    );
    if errors.is_empty() {
        Ok(0)
    } else {
        Err(CmdError::Failed(errors.join("; ")))
    }
}

/// Run `index` and write its directory; the error is an I/O failure (the run is then not
/// finished, and the next start redoes it).
fn run_one(
    c: &Campaign,
    index: u64,
    worker: usize,
    trajectory_every: Option<u64>,
) -> Result<RunSummary, String> {
    let t0 = Instant::now();
    let line = &c.manifest.runs[index as usize];
    let tmp = c.dir.join(format!(
        "{}.partial-{}-{worker}",
        run_dir_name(index),
        std::process::id()
    ));
    let io = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).map_err(|e| io(&tmp, e))?;
    let setup = c.run_setup(index)?;
    let seed = setup.seed;
    let trajectory = match trajectory_every {
        Some(every) => Some(trajectory_writer(&tmp, c, &setup, every)?),
        None => None,
    };
    let q_ref = nalgebra::SVector::<f64, N>::from_column_slice(&setup.scenario.q_ref);
    let steps = (setup.scenario.duration * setup.scenario.control_rate_hz).round() as u64;
    let mut sink = CampaignSink::new(
        &c.groups,
        q_ref,
        c.scenario.criteria.as_ref(),
        steps,
        trajectory,
    );
    let setup_s = t0.elapsed().as_secs_f64();
    let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run_streamed::<N, 40, 80>(&setup, MarginCheck::Off, &mut sink, |_, _| {})
    }));
    sink.finish().map_err(|e| io(&tmp, e))?;
    let out_started = Instant::now();
    let (summary, applied, cost) = match ran {
        Ok(Ok(end)) => {
            let applied = read_back(&c.params, &end.readback, &c.nominal);
            (
                summarize(c, index, seed, &end, &sink),
                applied,
                end_cost(&end),
            )
        }
        Ok(Err(e)) => (
            error_summary(c, index, seed, format!("refused: {e}")),
            Vec::new(),
            Default::default(),
        ),
        Err(panic) => (
            error_summary(c, index, seed, format!("panic: {}", panic_text(&panic))),
            Vec::new(),
            Default::default(),
        ),
    };
    let applied = Applied {
        index,
        seed: line.seed.clone(),
        values: c
            .params
            .iter()
            .zip(applied)
            .map(|(p, v)| (p.name.clone(), v))
            .collect(),
    };
    write_json(&tmp.join("applied.json"), &applied)?;
    write_json(&tmp.join("summary.json"), &summary)?;
    let timing = Timing {
        wall_s: t0.elapsed().as_secs_f64(),
        controller_s: cost.0,
        plant_s: cost.1,
        record_s: cost.2,
        setup_s,
        output_s: out_started.elapsed().as_secs_f64(),
    };
    write_json(&tmp.join("timing.json"), &timing)?;
    std::fs::write(tmp.join(COMPLETE_MARKER), b"").map_err(|e| io(&tmp, e))?;
    commit(&tmp, &c.run_dir(index))?;
    Ok(summary)
}

fn end_cost(end: &RunEnd<N>) -> (f64, f64, f64) {
    (end.cost.controller_s, end.cost.plant_s, end.cost.record_s)
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into())
}

/// The decimated trajectory's file and header.
fn trajectory_writer(
    dir: &Path,
    c: &Campaign,
    setup: &crate::setup::RunSetup<N>,
    every: u64,
) -> Result<TrajectoryWriter, String> {
    let p = dir.join("trajectory.csv");
    let f = std::fs::File::create(&p).map_err(|e| format!("{}: {e}", p.display()))?;
    let mut out = std::io::BufWriter::new(f);
    let mut h = vec!["t".to_string()];
    let mut prefixes = vec!["q", "qd", "u"];
    if setup.sensors.is_some() {
        prefixes.extend(["q_meas", "qd_meas"]);
    }
    if setup.actuators.is_some() {
        prefixes.push("u_cmd");
    }
    for pre in prefixes {
        h.extend(c.joints.names.iter().map(|n| format!("{pre}_{n}")));
    }
    writeln!(out, "{}", h.join(",")).map_err(|e| format!("{}: {e}", p.display()))?;
    Ok(TrajectoryWriter {
        out,
        every: every.max(1),
    })
}

pub(super) fn write_json<T: serde::Serialize>(path: &Path, v: &T) -> Result<(), String> {
    let mut text =
        serde_json::to_string_pretty(v).map_err(|e| format!("{}: {e}", path.display()))?;
    text.push('\n');
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Rename the finished temporary directory into place (a finished run already there, from an
/// `--only` re-run, is moved aside first and removed after).
fn commit(tmp: &Path, dest: &Path) -> Result<(), String> {
    let io = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
    let old: Option<PathBuf> = dest.exists().then(|| {
        let mut o = dest.as_os_str().to_owned();
        o.push(format!(".replaced-{}", std::process::id()));
        PathBuf::from(o)
    });
    if let Some(o) = &old {
        std::fs::rename(dest, o).map_err(|e| io(dest, e))?;
    }
    std::fs::rename(tmp, dest).map_err(|e| io(tmp, e))?;
    if let Some(o) = &old {
        std::fs::remove_dir_all(o).map_err(|e| io(o, e))?;
    }
    Ok(())
}

/// Unused import guard for `Value` in signatures.
#[allow(dead_code)]
fn _value(_: Value) {}
