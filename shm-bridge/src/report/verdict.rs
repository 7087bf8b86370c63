//! The verdict: every check of a rehearsal, one line each (`ok`, `FAIL` or `info`).

use super::RunData;
use crate::faults::FaultKind;
use crate::records::{HilReport, PlantExit};
use std::collections::BTreeSet;

/// Whether every check passed, and the lines that say so.
pub fn judge(d: &RunData, r: &HilReport) -> (bool, Vec<String>) {
    let mut pass = true;
    let mut lines = Vec::new();
    let mut check = |ok: bool, line: String| {
        pass &= ok;
        lines.push(line);
    };
    let killed_run = d
        .faults
        .iter()
        .any(|f| matches!(f.spec.kind, FaultKind::KillPlant | FaultKind::KillAll));
    let plant_finished = d
        .plant_stats
        .as_ref()
        .is_some_and(|s| s.exit_reason == PlantExit::Finished);
    if !killed_run && !plant_finished {
        check(
            false,
            format!("FAIL  plant did not finish its run ({})", d.plant_exit),
        );
    }
    let budget_us = d.compute_budget_ns as f64 * 1e-3;
    let c = r.deadline_miss_causes;
    if c.compute_over_budget > 0 {
        check(
            false,
            format!(
                "FAIL  {} deadline misses caused by compute time over the {budget_us:.0} us budget",
                c.compute_over_budget
            ),
        );
    } else {
        check(
            true,
            format!("ok    no deadline miss caused by compute time (budget {budget_us:.0} us)"),
        );
    }
    check(
        true,
        format!(
            "info  {} deadline misses outside injected faults: {} compute, {} OS wake-up lateness, {} unexplained; {} late commands",
            c.total(),
            c.compute_over_budget,
            c.os_wakeup_lateness,
            c.unexplained,
            r.late_commands
        ),
    );
    let pids: Vec<u32> = d.flights.iter().map(|f| f.pid).collect();
    let applied_pids: BTreeSet<u64> = d
        .timing
        .iter()
        .filter(|t| t.cmd_pid != 0)
        .map(|t| t.cmd_pid)
        .collect();
    let pids_ok = applied_pids
        .iter()
        .all(|p| pids.iter().any(|&q| q as u64 == *p));
    if r.foreign_commands > 0 || !pids_ok {
        check(
            false,
            format!(
                "FAIL  cross-talk: {} foreign commands, applied pids {applied_pids:?} vs controllers {pids:?}",
                r.foreign_commands
            ),
        );
    }
    if let Some(ip) = &r.inprocess {
        let rows = ip.compared_rows;
        if ip.bitwise_equal && ip.all_fresh {
            check(
                true,
                format!(
                    "ok    trajectory equals the in-process simulation bit for bit ({rows} states)"
                ),
            );
        } else if ip.bitwise_equal {
            check(true, format!("ok    trajectory equals the in-process simulation bit for bit up to the first missing command ({rows} states)"));
        } else {
            check(
                false,
                format!(
                    "FAIL  trajectory differs from the in-process simulation at row {:?}",
                    ip.first_difference_row
                ),
            );
        }
    }
    for f in &r.faults {
        let reaction = f
            .outcome
            .reaction_ticks()
            .map_or("null".to_string(), |t| t.to_string());
        let resumed = f
            .outcome
            .resume_ticks()
            .map_or(String::new(), |t| format!(", resumed after {t} ticks"));
        check(
            f.ok,
            format!(
                "{}  fault {} at {:?} s: reaction {reaction} ticks{resumed}",
                if f.ok { "ok  " } else { "FAIL" },
                f.outcome.kind_name(),
                f.at_s,
            ),
        );
    }
    (pass, lines)
}
