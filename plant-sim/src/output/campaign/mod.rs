//! The files of a campaign (issue 23, `sms-sim mc`), one typed definition each, used by the
//! writer and the reader (`sms-sim view` reads a merged campaign through [`read`]): `manifest.jsonl` ([`manifest`]), a run's `applied.json`,
//! `summary.json` and `timing.json` ([`run_files`]), the merged `stats.json` ([`stats_file`]);
//! `runs.csv` and `envelopes.csv` are written by `commands::mc::merge` (their columns are in
//! `docs/monte_carlo.md`); the figures ([`figures`]).

pub mod figures;
pub mod manifest;
pub mod read;
pub mod run_files;
pub mod stats_file;

/// The unit a group's error is shown in (figures, the campaign page) and its factor from SI:
/// metres for the base position, degrees for every angle group.
pub fn group_unit(key: &str) -> (&'static str, f64) {
    if key == "base_position" {
        ("m", 1.0)
    } else {
        ("deg", 1f64.to_degrees())
    }
}
