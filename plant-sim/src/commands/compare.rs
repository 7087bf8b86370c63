//! `sms-sim compare DIR1 DIR2`: read two finished runs back (`summary.json`,
//! `trajectory.csv`), overlay them in one figure per quantity and print both final errors side
//! by side.

use super::CmdError;
use crate::output::csv::Trajectory;
use crate::output::summary::read_summary;
use crate::output::tables::compare_table;
use crate::output::write_atomic;
use std::path::Path;

/// `sms-sim compare DIR1 DIR2 [--out DIR]`: figures of both runs overlaid and one table.
/// `labels` name the runs (default: the directory names). Returns the output directory.
pub fn compare_command(
    a: &Path,
    b: &Path,
    out: Option<&Path>,
    labels: Option<(String, String)>,
) -> Result<std::path::PathBuf, CmdError> {
    let input = CmdError::Input;
    let sa = read_summary(a).map_err(input)?;
    let sb = read_summary(b).map_err(input)?;
    let name = |p: &Path| {
        p.file_name()
            .map(|x| x.to_string_lossy().into_owned())
            .unwrap_or_else(|| p.display().to_string())
    };
    let (la, lb) = labels.unwrap_or_else(|| (name(a), name(b)));
    let table = compare_table((&la, &sa), (&lb, &sb)).map_err(input)?;
    let ja = sa.joints();
    let ta = Trajectory::read_csv(
        &a.join("trajectory.csv"),
        &ja,
        sa.joints
            .iter()
            .map(|n| *sa.target.get(n).unwrap_or(&f64::NAN))
            .collect(),
    )
    .map_err(input)?;
    let tb = Trajectory::read_csv(
        &b.join("trajectory.csv"),
        &ja,
        sb.joints
            .iter()
            .map(|n| *sb.target.get(n).unwrap_or(&f64::NAN))
            .collect(),
    )
    .map_err(input)?;
    let out = match out {
        Some(o) => o.to_path_buf(),
        None => {
            a.parent()
                .unwrap_or(Path::new("."))
                .join(format!("compare_{}_vs_{}", name(a), name(b)))
        }
    };
    if out.exists() && !out.is_dir() {
        return Err(CmdError::Input(format!(
            "--out {}: exists and is not a directory",
            out.display()
        )));
    }
    std::fs::create_dir_all(&out)
        .map_err(|e| CmdError::Failed(format!("--out {}: cannot create: {e}", out.display())))?;
    let md = format!(
        "{}\n\n{}\n{}\n",
        table.title,
        table.markdown(),
        table.notes.join("  \n")
    );
    write_atomic(&out.join("report.md"), md.as_bytes())
        .map_err(|e| CmdError::Failed(format!("{}: {e}", out.join("report.md").display())))?;
    println!("{}", table.text());
    crate::output::figures::compare_figures(&out, &ja, (&la, &ta), (&lb, &tb))
        .map_err(CmdError::Failed)?;
    println!("wrote {}", out.display());
    Ok(out)
}
