//! `sms-sim mc`: dispersion campaigns (issue 23), NASA Trick's way: `plan` draws every run
//! into a manifest, `run` executes a shard of it (locally on J threads, or as one task of a
//! Slurm array: `scripts/mc-slurm.sh`), `status` lists what is missing, `merge` makes the
//! campaign's tables, statistics and figures.
//!
//! ```text
//! scenario.toml + [dispersions] --plan--> DIR/manifest.jsonl
//! DIR --run --shard I/K--> DIR/run_NNNNNN/{applied,summary,timing}.json  (atomic, resumable)
//! DIR --merge--> DIR/runs.csv, stats.json, envelopes.csv, figures/
//! ```

pub mod campaign;
pub mod merge;
pub mod outcome;
pub mod plan;
pub mod run;
pub mod sink;

use crate::commands::CmdError;
use std::path::Path;

/// `sms-sim mc status DIR [--shards K]`: the missing runs, or with K the shards that still
/// have some (space separated, for `scripts/mc-slurm.sh`); exit status 0 when none is missing.
pub fn status_command(dir: &Path, shards: Option<u64>) -> Result<u8, CmdError> {
    let c = campaign::Campaign::open(dir)?;
    let missing = c.missing();
    match shards {
        Some(0) => return Err(CmdError::Input("--shards 0: must be at least 1".into())),
        Some(k) => {
            let mut s: Vec<u64> = missing.iter().map(|i| i % k).collect();
            s.sort_unstable();
            s.dedup();
            let s: Vec<String> = s.iter().map(u64::to_string).collect();
            println!("{}", s.join(" "));
        }
        None => {
            let m: Vec<String> = missing.iter().map(u64::to_string).collect();
            println!(
                "{} of {} runs finished; missing: {}",
                c.manifest.header.runs - missing.len() as u64,
                c.manifest.header.runs,
                if m.is_empty() {
                    "none".to_string()
                } else {
                    m.join(",")
                }
            );
        }
    }
    Ok(u8::from(!missing.is_empty()))
}
