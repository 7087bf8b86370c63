//! The files of a campaign (issue 23, `sms-sim mc`), one typed definition each, used by the
//! writer and the reader: `manifest.jsonl` ([`manifest`]), a run's `applied.json`,
//! `summary.json` and `timing.json` ([`run_files`]), the merged `stats.json` ([`stats_file`]);
//! `runs.csv` and `envelopes.csv` are written by `commands::mc::merge` (their columns are in
//! `docs/monte_carlo.md`); the figures ([`figures`]).

pub mod figures;
pub mod manifest;
pub mod run_files;
pub mod stats_file;
