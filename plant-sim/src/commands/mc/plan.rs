//! `sms-sim mc plan SCENARIO --runs N --seed S --out DIR`: draw every run's values and write
//! `DIR/manifest.jsonl` (and a copy of the scenario, `DIR/scenario.toml`, for the record).
//! Run i's seed is `run_seed(S, i)`; each parameter draws from its own stream, keyed by its
//! name, so the manifest of N runs is the first N lines of the manifest of more, and adding a
//! parameter changes no other parameter's values.

use super::campaign::{load_scenario, scenario_hash, N};
use crate::commands::CmdError;
use crate::dispersion::params::sample;
use crate::dispersion::rng::run_seed;
use crate::dispersion::spec::DEFAULT_MAX_REDRAWS;
use crate::output::campaign::manifest::{
    seed_text, Manifest, ManifestHeader, ManifestRun, MANIFEST_FILE, MANIFEST_FORMAT,
    MANIFEST_VERSION,
};
use crate::setup::RunSetup;
use std::path::Path;

/// Most runs one manifest may hold.
pub const MAX_RUNS: u64 = 1_000_000;

/// An upper bound of one run's memory, bytes: the controller (gain solver, command law, the
/// two-rate snapshots), the plant, the sensors' delay line, the sink (envelope grid, trajectory
/// buffer) and the setup copies. Fixed before the run: nothing grows with its duration.
pub fn run_memory_bytes(setup: &RunSetup<N>, groups: usize) -> u64 {
    use controller::control::command::CommandLaw;
    use controller::control::gain_solver::GainSolver;
    use std::mem::size_of;
    let snapshots = match setup.scenario.gain_schedule {
        crate::scenario::GainSchedule::TwoRate {
            period_ticks,
            latency_ticks,
        } => latency_ticks / period_ticks + 1,
        crate::scenario::GainSchedule::PerTick => 0,
    };
    let delay = setup
        .sensors
        .as_ref()
        .map_or(0, |s| s.delay_ticks.iter().copied().max().unwrap_or(0) + 1);
    let controller = size_of::<GainSolver<N, 40, 80>>()
        + size_of::<CommandLaw<N, 40>>()
        + snapshots as usize * (size_of::<[f64; 40]>() + 16);
    let plant = size_of::<controller::Model<N>>() + size_of::<crate::aba::AbaWorkspace<N>>();
    let sensors = delay as usize * size_of::<crate::integrate::State<N>>();
    let sink = groups * (super::sink::ENVELOPE_POINTS as usize + 1) * 8 + 64 * 1024;
    let setups = 4 * size_of::<RunSetup<N>>();
    (controller + plant + sensors + sink + setups) as u64
}

/// `sms-sim mc plan`.
pub fn plan_command(scenario: &Path, runs: u64, seed: u64, out: &Path) -> Result<u8, CmdError> {
    if runs == 0 || runs > MAX_RUNS {
        return Err(CmdError::Input(format!(
            "--runs {runs}: must be from 1 to {MAX_RUNS}"
        )));
    }
    if out.join(MANIFEST_FILE).exists() {
        return Err(CmdError::Input(format!(
            "--out {}: already holds a campaign (its manifest and runs are kept): choose another directory",
            out.display()
        )));
    }
    let file = std::fs::canonicalize(scenario)
        .map_err(|e| CmdError::Input(format!("{}: {e}", scenario.display())))?;
    let (s, nominal, params, _, groups) = load_scenario(&file)?;
    let spec = s
        .dispersions
        .clone()
        .unwrap_or(crate::dispersion::spec::DispersionSpec {
            max_redraws: DEFAULT_MAX_REDRAWS,
            entries: Vec::new(),
        });
    let mut lines = Vec::with_capacity(runs as usize);
    for index in 0..runs {
        let rs = run_seed(seed, index);
        let drawn = sample(&params, &spec, &nominal, rs)
            .map_err(|e| CmdError::Input(format!("{}: run {index}: {e}", file.display())))?;
        lines.push(ManifestRun {
            index,
            seed: seed_text(rs),
            values: params
                .iter()
                .zip(&drawn)
                .map(|(p, d)| (p.name.clone(), d.value.clone()))
                .collect(),
            redraws: params
                .iter()
                .zip(&drawn)
                .filter(|(_, d)| d.redraws > 0)
                .map(|(p, d)| (p.name.clone(), d.redraws))
                .collect(),
        });
    }
    let header = ManifestHeader {
        format: MANIFEST_FORMAT.into(),
        version: MANIFEST_VERSION,
        sms_sim: env!("CARGO_PKG_VERSION").into(),
        scenario: file.display().to_string(),
        scenario_hash: scenario_hash(&file, &s)?,
        scenario_name: s.name.clone(),
        master_seed: seed,
        runs,
        parameters: params.iter().map(|p| p.name.clone()).collect(),
        run_memory_bytes: run_memory_bytes(&nominal, groups.len()),
    };
    let bytes = header.run_memory_bytes;
    let m = Manifest {
        header,
        runs: lines,
    };
    let text = m.to_text().map_err(CmdError::Failed)?;
    std::fs::create_dir_all(out)
        .map_err(|e| CmdError::Failed(format!("--out {}: cannot create: {e}", out.display())))?;
    let copy = std::fs::read(&file).map_err(|e| CmdError::Failed(e.to_string()))?;
    crate::output::write_atomic(&out.join("scenario.toml"), &copy)
        .map_err(|e| CmdError::Failed(format!("{}: {e}", out.display())))?;
    crate::output::write_atomic(&out.join(MANIFEST_FILE), text.as_bytes())
        .map_err(|e| CmdError::Failed(format!("{}: {e}", out.display())))?;
    let redrawn: u64 = m
        .runs
        .iter()
        .map(|r| r.redraws.values().map(|&v| u64::from(v)).sum::<u64>())
        .sum();
    println!(
        "planned {runs} runs of \"{}\" ({} dispersed parameters, {redrawn} redraws), master seed {seed}; one run needs at most {:.1} MB; wrote {}",
        s.name,
        params.len(),
        bytes as f64 / 1e6,
        out.join(MANIFEST_FILE).display()
    );
    Ok(0)
}
