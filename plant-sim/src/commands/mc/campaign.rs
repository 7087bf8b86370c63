//! An opened campaign: its manifest, the scenario it was planned from (its hash checked), the
//! nominal setup and the resolved parameters. `mc plan` builds one from a scenario; `mc run`,
//! `mc status` and `mc merge` from a directory.

use crate::commands::run::scenario_model;
use crate::commands::CmdError;
use crate::dispersion::params::{apply, resolve, Param};
use crate::dispersion::rng::fnv1a64;
use crate::output::campaign::manifest::{parse_seed, run_dir_name, Manifest, COMPLETE_MARKER};
use crate::output::joints::{groups, Group, Joints};
use crate::scenario::Scenario;
use crate::setup::RunSetup;
use controller::Model;
use std::path::{Path, PathBuf};

/// The robot's size `sms-sim mc` flies (as `sms-sim run`).
pub const N: usize = 20;

pub struct Campaign {
    pub dir: PathBuf,
    pub manifest: Manifest,
    pub scenario: Scenario,
    pub nominal: RunSetup<N>,
    pub params: Vec<Param>,
    pub joints: Joints,
    pub groups: Vec<Group>,
}

/// FNV-1a 64 of the scenario file's bytes, then its model URDF's (when it names one), as
/// `fnv1a64:` and 16 hex digits.
pub fn scenario_hash(file: &Path, s: &Scenario) -> Result<String, CmdError> {
    let read = |p: &Path| {
        std::fs::read(p).map_err(|e| CmdError::Input(format!("{}: cannot read: {e}", p.display())))
    };
    let mut bytes = read(file)?;
    if let Some(m) = &s.model {
        bytes.extend(read(&file.parent().unwrap_or(Path::new(".")).join(m))?);
    }
    Ok(format!("fnv1a64:{:016x}", fnv1a64(&bytes)))
}

/// A loaded scenario: itself, its nominal setup, its parameters, its joints and groups.
pub type Loaded = (Scenario, RunSetup<N>, Vec<Param>, Joints, Vec<Group>);

/// The scenario's model, nominal setup, parameters and joint groups.
pub fn load_scenario(file: &Path) -> Result<Loaded, CmdError> {
    let (model, s): (Model<N>, Scenario) = scenario_model(file)?;
    let input = |e: String| CmdError::Input(format!("{}: {e}", file.display()));
    let nominal = RunSetup::nominal(&model, &s).map_err(input)?;
    let params = match &s.dispersions {
        Some(spec) => resolve(spec, &nominal).map_err(input)?,
        None => Vec::new(),
    };
    let joints = Joints::from_model(&nominal.plant_model);
    let g = groups(&joints);
    Ok((s, nominal, params, joints, g))
}

impl Campaign {
    /// Open `dir`: read its manifest, re-read the scenario it names and refuse it when its
    /// hash no longer matches.
    pub fn open(dir: &Path) -> Result<Campaign, CmdError> {
        let manifest = Manifest::read(dir).map_err(CmdError::Input)?;
        let file = PathBuf::from(&manifest.header.scenario);
        let (scenario, nominal, params, joints, groups) = load_scenario(&file)?;
        let hash = scenario_hash(&file, &scenario)?;
        if hash != manifest.header.scenario_hash {
            return Err(CmdError::Input(format!(
                "{}: the scenario {} now hashes to {hash}, the manifest was planned from {}: plan a new campaign",
                dir.display(),
                file.display(),
                manifest.header.scenario_hash
            )));
        }
        let names: Vec<&str> = params.iter().map(|p| p.name.as_str()).collect();
        if names != manifest.header.parameters {
            return Err(CmdError::Input(format!(
                "{}: the manifest's parameters differ from the scenario's dispersions",
                dir.display()
            )));
        }
        Ok(Campaign {
            dir: dir.to_path_buf(),
            manifest,
            scenario,
            nominal,
            params,
            joints,
            groups,
        })
    }

    /// Run `index` as it flies: the nominal setup with the manifest's values applied and its
    /// seed.
    pub fn run_setup(&self, index: u64) -> Result<RunSetup<N>, String> {
        let line = self
            .manifest
            .runs
            .get(index as usize)
            .ok_or_else(|| format!("manifest: no run {index}"))?;
        let seed = parse_seed(&line.seed).map_err(|e| format!("manifest run {index}: {e}"))?;
        let mut values = Vec::with_capacity(self.params.len());
        for p in &self.params {
            match line.values.get(&p.name) {
                Some(v) => values.push(v.clone()),
                None => return Err(format!("manifest run {index}: no value for {}", p.name)),
            }
        }
        let mut setup = self.nominal.clone();
        apply(&mut setup, &self.params, &values);
        setup.seed = seed;
        Ok(setup)
    }

    pub fn run_dir(&self, index: u64) -> PathBuf {
        self.dir.join(run_dir_name(index))
    }

    /// Whether run `index` is finished (its directory holds the completion marker).
    pub fn is_complete(&self, index: u64) -> bool {
        self.run_dir(index).join(COMPLETE_MARKER).is_file()
    }

    /// The runs not yet finished.
    pub fn missing(&self) -> Vec<u64> {
        (0..self.manifest.header.runs)
            .filter(|&i| !self.is_complete(i))
            .collect()
    }
}
