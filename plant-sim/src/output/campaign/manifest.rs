//! `manifest.jsonl` of a campaign (`sms-sim mc plan`): a header line, then one line per run
//! with its index, seed and drawn values. The runner executes what it says (NASA Trick's
//! Monte Carlo: generate the runs, leave their execution to a scheduler).
//!
//! Header: `{"format": "sms-sim-mc-manifest", "version": 1, "sms_sim": "0.1.0", "scenario":
//! PATH, "scenario_hash": "fnv1a64:HEX", "scenario_name": NAME, "master_seed": S, "runs": N,
//! "parameters": [NAME, ...], "run_memory_bytes": B}`. Run line: `{"index": I, "seed": "0xHEX",
//! "values": {NAME: VALUE, ...}, "redraws": {NAME: COUNT, ...}}` (redraws listed when
//! non-zero). A value is a number (SI units), a whole number of ticks, or a 3x3 inertia
//! (kg m^2, rows).

use crate::dispersion::params::Value;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

pub const MANIFEST_FORMAT: &str = "sms-sim-mc-manifest";
pub const MANIFEST_VERSION: u32 = 1;
pub const MANIFEST_FILE: &str = "manifest.jsonl";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestHeader {
    pub format: String,
    pub version: u32,
    /// The `sms-sim` version that planned the campaign.
    pub sms_sim: String,
    /// The scenario file, absolute: `mc run` reads it and checks its hash.
    pub scenario: String,
    /// FNV-1a 64 of the scenario's bytes (and its model URDF's, when it names one).
    pub scenario_hash: String,
    pub scenario_name: String,
    pub master_seed: u64,
    pub runs: u64,
    /// Every dispersed parameter, in the order of the values.
    pub parameters: Vec<String>,
    /// Upper bound of one run's memory, bytes, known before it starts.
    pub run_memory_bytes: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestRun {
    pub index: u64,
    /// The run's seed, `0x` and 16 hex digits.
    pub seed: String,
    pub values: BTreeMap<String, Value>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub redraws: BTreeMap<String, u32>,
}

/// A seed as the manifest writes it.
pub fn seed_text(seed: u64) -> String {
    format!("{seed:#018x}")
}

/// A seed from the manifest's text (`0x` hex, or decimal).
pub fn parse_seed(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let r = match t.strip_prefix("0x").or_else(|| t.strip_prefix("0X")) {
        Some(h) => u64::from_str_radix(h, 16),
        None => t.parse(),
    };
    r.map_err(|_| format!("seed '{text}' is not a 64-bit number (decimal or 0x hex)"))
}

/// A parsed manifest.
#[derive(Clone, Debug, PartialEq)]
pub struct Manifest {
    pub header: ManifestHeader,
    pub runs: Vec<ManifestRun>,
}

impl Manifest {
    /// The manifest's text: header and run lines, each one JSON object and a newline.
    pub fn to_text(&self) -> Result<String, String> {
        let mut out = serde_json::to_string(&self.header).map_err(|e| e.to_string())?;
        out.push('\n');
        for r in &self.runs {
            out.push_str(&serde_json::to_string(r).map_err(|e| e.to_string())?);
            out.push('\n');
        }
        Ok(out)
    }

    /// Read `DIR/manifest.jsonl`; every error names the file and line.
    pub fn read(dir: &Path) -> Result<Manifest, String> {
        let path = dir.join(MANIFEST_FILE);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let mut lines = text.lines();
        let first = lines
            .next()
            .ok_or_else(|| format!("{}: empty", path.display()))?;
        let header: ManifestHeader = serde_json::from_str(first)
            .map_err(|e| format!("{}: line 1 (header): {e}", path.display()))?;
        if header.format != MANIFEST_FORMAT || header.version != MANIFEST_VERSION {
            return Err(format!(
                "{}: format \"{}\" version {}, this sms-sim reads \"{MANIFEST_FORMAT}\" version {MANIFEST_VERSION}",
                path.display(),
                header.format,
                header.version
            ));
        }
        let mut runs = Vec::with_capacity(header.runs as usize);
        for (k, line) in lines.enumerate() {
            let r: ManifestRun = serde_json::from_str(line)
                .map_err(|e| format!("{}: line {}: {e}", path.display(), k + 2))?;
            if r.index != k as u64 {
                return Err(format!(
                    "{}: line {}: index {}, expected {k}",
                    path.display(),
                    k + 2,
                    r.index
                ));
            }
            runs.push(r);
        }
        if runs.len() as u64 != header.runs {
            return Err(format!(
                "{}: {} run lines, the header says {}",
                path.display(),
                runs.len(),
                header.runs
            ));
        }
        Ok(Manifest { header, runs })
    }
}

/// The directory of run `index`: `run_NNNNNN`.
pub fn run_dir_name(index: u64) -> String {
    format!("run_{index:06}")
}

/// The completion marker a finished run's directory holds (written last, before the rename).
pub const COMPLETE_MARKER: &str = "complete";
