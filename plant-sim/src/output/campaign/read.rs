//! A merged campaign read back from its directory, for `sms-sim view`: `manifest.jsonl`
//! ([`Manifest::read`]), `stats.json` ([`CampaignStats`]), `runs.csv` and `envelopes.csv`
//! (by column name, [`CsvTable`]). A campaign not merged yet is refused naming the missing file
//! and the command that makes it; a file of another campaign is refused naming both.

use super::manifest::{Manifest, MANIFEST_FILE};
use super::stats_file::{CampaignStats, STATS_FORMAT};
use crate::output::csv_table::CsvTable;
use std::path::{Path, PathBuf};

/// The files of a merged campaign.
#[derive(Clone, Debug)]
pub struct CampaignFiles {
    pub dir: PathBuf,
    pub manifest: Manifest,
    pub stats: CampaignStats,
    pub runs: CsvTable,
    pub envelopes: CsvTable,
}

/// Whether `dir` is a campaign's directory (it has a manifest).
pub fn is_campaign(dir: &Path) -> bool {
    dir.join(MANIFEST_FILE).exists()
}

/// `dir/name`, or the error that says the campaign is not merged.
fn merged_file(dir: &Path, name: &str) -> Result<PathBuf, String> {
    let p = dir.join(name);
    if p.exists() {
        Ok(p)
    } else {
        Err(format!(
            "{}: missing: the campaign is not merged; run `sms-sim mc merge {}` first",
            p.display(),
            dir.display()
        ))
    }
}

fn read_stats(path: &Path) -> Result<CampaignStats, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    // serde_json's message names the field and its line and column.
    let s: CampaignStats =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if s.format != STATS_FORMAT || s.version != 1 {
        return Err(format!(
            "{}: format \"{}\" version {}, this sms-sim reads \"{STATS_FORMAT}\" version 1",
            path.display(),
            s.format,
            s.version
        ));
    }
    Ok(s)
}

impl CampaignFiles {
    pub fn read(dir: &Path) -> Result<CampaignFiles, String> {
        let manifest = Manifest::read(dir)?;
        let stats_path = merged_file(dir, "stats.json")?;
        let stats = read_stats(&stats_path)?;
        let runs = CsvTable::read(&merged_file(dir, "runs.csv")?)?;
        let envelopes = CsvTable::read(&merged_file(dir, "envelopes.csv")?)?;
        let h = &manifest.header;
        if stats.scenario_hash != h.scenario_hash || stats.runs_planned != h.runs {
            return Err(format!(
                "{}: field scenario_hash / runs_planned = {} / {}, but {} says {} / {}: the files of two campaigns; run `sms-sim mc merge {}` again",
                stats_path.display(),
                stats.scenario_hash,
                stats.runs_planned,
                dir.join(MANIFEST_FILE).display(),
                h.scenario_hash,
                h.runs,
                dir.display()
            ));
        }
        if runs.rows.len() as u64 != h.runs {
            return Err(format!(
                "{}: {} rows, the manifest plans {} runs: run `sms-sim mc merge {}` again",
                runs.path.display(),
                runs.rows.len(),
                h.runs,
                dir.display()
            ));
        }
        Ok(CampaignFiles {
            dir: dir.to_path_buf(),
            manifest,
            stats,
            runs,
            envelopes,
        })
    }
}
