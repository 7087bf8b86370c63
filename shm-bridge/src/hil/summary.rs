//! What `sms-hil` leaves behind and prints: `hil-report.json`, the latency figure, the table
//! and the verdict.

use super::{HilArgs, HilError};
use crate::latency_figure::{latency_figure, Panel};
use crate::records::HilReport;
use crate::report::Analysis;
use plant_sim::stats::Percentiles;
use std::path::Path;

/// Writes the report and the figure, then prints the summary and the verdict.
pub(super) fn write_and_print(
    a: &HilArgs,
    ticks: u64,
    period_ns: u64,
    budget_ns: u64,
    an: &Analysis,
) -> Result<(), HilError> {
    let report_path = a.out.join("hil-report.json");
    an.report.write(&report_path)?;
    let png = a.out.join("latency.png");
    if !a.no_plot {
        let title = format!(
            "sms-hil: {} Hz, {} ticks, prefix {}",
            a.rate_hz, ticks, a.prefix
        );
        let s = &an.samples;
        latency_figure(
            &png,
            &title,
            &[
                Panel {
                    title: "controller compute time",
                    values_ns: &s.compute_ns,
                    reference: Some(("budget", budget_ns as f64 * 1e-3)),
                },
                Panel {
                    title: "round trip, state to command",
                    values_ns: &s.round_trip_ns,
                    reference: Some(("period", period_ns as f64 * 1e-3)),
                },
                Panel {
                    title: "plant wake-up lateness",
                    values_ns: &s.lateness_ns,
                    reference: None,
                },
                Panel {
                    title: "period jitter |period - T|",
                    values_ns: &s.jitter_ns,
                    reference: None,
                },
            ],
        )?;
    }
    print_summary(
        &an.report,
        &report_path,
        if a.no_plot { None } else { Some(&png) },
    );
    for v in &an.report.verdict {
        println!("  {v}");
    }
    println!("verdict: {}", if an.report.pass { "PASS" } else { "FAIL" });
    Ok(())
}

fn print_summary(r: &HilReport, report: &Path, png: Option<&Path>) {
    println!(
        "sms-hil: {:?} Hz, {} of {} ticks, prefix `{}`",
        r.rate_hz, r.ticks_run, r.ticks, r.prefix
    );
    println!(
        "  {:<22}{:>10}{:>10}{:>10}{:>10}{:>10}",
        "(microseconds)", "p50", "p99", "p99.9", "max", "count"
    );
    let g = r.gain_task.as_ref();
    let rows = [
        ("compute (command)", r.compute_us),
        ("round trip", r.round_trip_us),
        ("period jitter", r.period_jitter_us),
        ("wake-up lateness", r.wake_lateness_us),
        ("state delivery", r.state_delivery_us),
        ("gain solve", g.and_then(|g| g.gain_solve_us)),
        ("gain age (ticks)", g.and_then(|g| g.gain_age_ticks)),
    ];
    for (label, p) in rows.iter().take(if g.is_some() { 7 } else { 5 }) {
        let f = |v: fn(&Percentiles) -> f64| {
            p.as_ref()
                .map(|p| format!("{:.1}", v(p)))
                .unwrap_or("-".into())
        };
        println!(
            "  {:<22}{:>10}{:>10}{:>10}{:>10}{:>10}",
            label,
            f(|p| p.p50),
            f(|p| p.p99),
            f(|p| p.p999),
            f(|p| p.max),
            p.as_ref().map_or(0, |p| p.count)
        );
    }
    let c = &r.deadline_miss_causes;
    println!(
        "  deadline misses {} (compute {}, OS wake-up {}, unexplained {}); late commands {}; missing during injected faults {}",
        r.deadline_misses,
        c.compute_over_budget,
        c.os_wakeup_lateness,
        c.unexplained,
        r.late_commands,
        r.missing_commands.during_injected_faults
    );
    if let Some(g) = g {
        println!(
            "  gains: {} published ({:.0}/s), {} failed solves, padded to {} ms; commands: {} fresh, {} held, {} fallback, {} safe",
            g.gains_published,
            g.gains_per_s,
            g.failed_solves,
            g.gain_min_ms,
            g.fresh_commands,
            g.held_commands,
            g.fallback_commands,
            g.safe_commands
        );
    }
    if let Some(fe) = &r.final_error {
        println!(
            "  final error at t = {:?} s: max |q - target| = {:.3e}, max |qd| = {:.3e}",
            fe.t, fe.max_abs_q_error, fe.max_abs_qd
        );
    }
    println!("  report: {}", report.display());
    if let Some(p) = png {
        println!("  figure: {}", p.display());
    }
}
