//! What a run leaves behind and what a person reads, one format per file: `trajectory.csv`
//! ([`csv`]), `summary.json` ([`summary`]), the final-error tables beside the paper's ([`tables`],
//! with the published values in [`paper_tables`]), the PNG figures ([`figures`]) and the
//! self-contained HTML pages of `sms-sim view` ([`page`]). The
//! commands under `crate::commands` decide what to write; these modules only know the formats.

pub mod campaign;
pub mod csv;
pub mod csv_table;
pub mod figures;
pub mod joints;
pub mod margins;
pub mod names;
pub mod page;
pub mod paper_tables;
pub mod summary;
pub mod tables;

use std::path::Path;

/// Write a file through a temporary name in the same directory, so no half-written file is left
/// under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}
