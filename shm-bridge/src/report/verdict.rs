//! The verdict: every check of a rehearsal, one line each (`ok`, `FAIL` or `info`).

use super::RunData;
use crate::faults::FaultKind;
use crate::records::{Comparison, HilReport, PlantExit, TwoRateComparison};
use std::collections::BTreeSet;

/// The verdict's lines, and whether any failed.
struct Lines {
    pass: bool,
    lines: Vec<String>,
}

impl Lines {
    fn check(&mut self, ok: bool, line: String) {
        self.pass &= ok;
        self.lines.push(line);
    }
}

/// Whether every check passed, and the lines that say so.
pub fn judge(d: &RunData, r: &HilReport) -> (bool, Vec<String>) {
    let mut v = Lines {
        pass: true,
        lines: Vec::new(),
    };
    plant_finished(&mut v, d);
    deadline(&mut v, d, r);
    cross_talk(&mut v, d, r);
    if let Some(ip) = &r.inprocess {
        inprocess(&mut v, ip);
    }
    if let Some(tr) = &r.two_rate_reference {
        two_rate(&mut v, tr);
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
        v.check(
            f.ok,
            format!(
                "{}  fault {} at {:?} s: reaction {reaction} ticks{resumed}",
                if f.ok { "ok  " } else { "FAIL" },
                f.outcome.kind_name(),
                f.at_s,
            ),
        );
    }
    (v.pass, v.lines)
}

/// The plant must run to its end, unless a fault killed it.
fn plant_finished(v: &mut Lines, d: &RunData) {
    let killed_run = d
        .faults
        .iter()
        .any(|f| matches!(f.spec.kind, FaultKind::KillPlant | FaultKind::KillAll));
    let finished = d
        .plant_stats
        .as_ref()
        .is_some_and(|s| s.exit_reason == PlantExit::Finished);
    if !killed_run && !finished {
        v.check(
            false,
            format!("FAIL  plant did not finish its run ({})", d.plant_exit),
        );
    }
}

/// No deadline miss may be the controller's compute time; the others are counted.
fn deadline(v: &mut Lines, d: &RunData, r: &HilReport) {
    let budget_us = d.compute_budget_ns as f64 * 1e-3;
    let c = r.deadline_miss_causes;
    if c.compute_over_budget > 0 {
        v.check(
            false,
            format!(
                "FAIL  {} deadline misses caused by compute time over the {budget_us:.0} us budget",
                c.compute_over_budget
            ),
        );
    } else {
        v.check(
            true,
            format!("ok    no deadline miss caused by compute time (budget {budget_us:.0} us)"),
        );
    }
    v.check(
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
}

/// Every applied command came from one of this run's controllers, and none of another session.
fn cross_talk(v: &mut Lines, d: &RunData, r: &HilReport) {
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
        v.check(
            false,
            format!(
                "FAIL  cross-talk: {} foreign commands, applied pids {applied_pids:?} vs controllers {pids:?}",
                r.foreign_commands
            ),
        );
    }
}

/// The trajectory equals the in-process run bit for bit (up to the first missing command).
fn inprocess(v: &mut Lines, ip: &Comparison) {
    let rows = ip.compared_rows;
    if ip.bitwise_equal && ip.all_fresh {
        v.check(
            true,
            format!(
                "ok    trajectory equals the in-process simulation bit for bit ({rows} states)"
            ),
        );
    } else if ip.bitwise_equal {
        v.check(true, format!("ok    trajectory equals the in-process simulation bit for bit up to the first missing command ({rows} states)"));
    } else {
        v.check(
            false,
            format!(
                "FAIL  trajectory differs from the in-process simulation at row {:?}",
                ip.first_difference_row
            ),
        );
    }
}

/// A two-task run ends within the limit of the in-process two-rate run's final error.
fn two_rate(v: &mut Lines, tr: &TwoRateComparison) {
    let ok = tr.relative_difference <= tr.limit;
    v.check(
        ok,
        format!(
            "{}  final max |q - target| {:.4} vs {:.4} in process at two rates (gain every {} ticks, {} ticks old): {:.1} % apart (limit {:.0} %)",
            if ok { "ok  " } else { "FAIL" },
            tr.bridge_max_abs_q_error,
            tr.reference_max_abs_q_error,
            tr.gain_period_ticks,
            tr.gain_latency_ticks,
            tr.relative_difference * 100.0,
            tr.limit * 100.0
        ),
    );
}
