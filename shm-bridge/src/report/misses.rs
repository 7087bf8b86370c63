//! Missing commands and the cause of each deadline miss.
//!
//! A tick k without an answer to state k - 1 is a missing command; outside an injected
//! controller fault it is a deadline miss. [`classify`] reads the evidence the two processes
//! recorded about it ([`MissEvidence`]) and names the reason, which has one [`MissCause`].

use super::RunData;
use crate::faults::FaultKind;
use crate::records::{
    AnswerTiming, CommandSource, LateCommand, MissCounts, MissDetail, MissReason, MissingCommands,
    SafeCommands, TimingRow,
};
use std::collections::HashSet;

/// Details kept in the report.
const DETAIL_LIMIT: usize = 50;

/// What the records say about one missing command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissEvidence {
    /// The answer, if it came later.
    pub answer: Option<LateCommand>,
    /// How late the plant woke at the tick that published the state.
    pub plant_late_ns: u64,
    /// The controller reported skipping the state for a newer one.
    pub skipped_by_controller: bool,
    /// A stall (self-observed by the controller) overlaps publish .. deadline.
    pub stalled: bool,
    /// Grid points this tick's wake-up skipped.
    pub skipped_periods: u32,
}

/// The reason for a deadline miss, from its evidence, the compute budget and the period.
pub fn classify(e: &MissEvidence, budget_ns: u64, period_ns: u64) -> MissReason {
    let plant_late = e.plant_late_ns > period_ns / 2;
    match e.answer {
        Some(l) if l.compute_cpu_ns > budget_ns => MissReason::CpuOverBudget,
        Some(l) if l.compute_ns > budget_ns => MissReason::PreemptedDuringStep,
        Some(_) if plant_late => MissReason::PlantPublishedLate,
        Some(_) if e.stalled => MissReason::AnswerAfterStall,
        Some(_) => MissReason::DeliveredLate,
        None if e.skipped_by_controller => MissReason::SkippedForNewer,
        None if e.stalled => MissReason::NoAnswerAfterStall,
        None if plant_late || e.skipped_periods > 0 => MissReason::PlantWokeLate,
        None => MissReason::NoAnswerNoStall,
    }
}

/// Missing commands of a run, counted and attributed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MissTally {
    pub causes: MissCounts,
    pub details: Vec<MissDetail>,
    pub missing: MissingCommands,
    pub held: u64,
    pub safe: SafeCommands,
}

/// Windows `[from, to]` (ns) in which missing commands belong to an injected controller fault.
fn fault_windows(d: &RunData) -> Vec<(u64, u64)> {
    let t_ns = d.period_ns;
    let mut windows = Vec::new();
    for f in &d.faults {
        let Some(inj) = f.inject_ns else { continue };
        match f.spec.kind {
            FaultKind::KillController => windows.push((inj, u64::MAX)),
            FaultKind::StallController => {
                windows.push((inj, f.resume_ns.map(|r| r + 2 * t_ns).unwrap_or(u64::MAX)))
            }
            // A restarted controller needs time to start: until its first fresh answer.
            FaultKind::RestartController => {
                let resume = f.resume_ns.unwrap_or(u64::MAX);
                let end = d
                    .timing
                    .iter()
                    .find(|r| r.wake_ns > resume && r.source == CommandSource::Fresh)
                    .map(|r| r.wake_ns)
                    .unwrap_or(u64::MAX);
                windows.push((inj, end));
            }
            _ => {}
        }
    }
    windows
}

/// Stalls the controllers observed in their own loops (from their statistics and as echoed
/// in their commands to the plant).
fn stall_windows(d: &RunData) -> Vec<(u64, u64)> {
    let flights = d
        .flights
        .iter()
        .filter_map(|f| f.stats.as_ref())
        .flat_map(|s| s.stall_windows_ns.iter());
    let plant = d
        .plant_stats
        .iter()
        .flat_map(|s| s.controller_stalls_ns.iter());
    flights.chain(plant).map(|w| (w[0], w[1])).collect()
}

/// Counts the commands applied per source, and attributes every missing one.
pub fn tally(d: &RunData, late: &[LateCommand]) -> MissTally {
    let skipped: HashSet<u64> = d
        .flights
        .iter()
        .filter_map(|f| f.stats.as_ref())
        .flat_map(|s| s.skipped_seqs.iter().copied())
        .collect();
    let stalls = stall_windows(d);
    let faults = fault_windows(d);
    let in_fault = |wake: u64| faults.iter().any(|&(a, b)| wake >= a && wake <= b);
    let mut t = MissTally::default();
    for (i, r) in d.timing.iter().enumerate() {
        match r.source {
            CommandSource::Hold => t.held += 1,
            CommandSource::SafeMissing => t.safe.missing += 1,
            CommandSource::SafeInvalid => t.safe.withheld_by_controller += 1,
            _ => {}
        }
        if r.tick == 0 || !matches!(r.source, CommandSource::Hold | CommandSource::SafeMissing) {
            continue;
        }
        t.missing.total += 1;
        if in_fault(r.wake_ns) {
            t.missing.during_injected_faults += 1;
            continue;
        }
        let prev = i.checked_sub(1).map(|p| &d.timing[p]);
        let e = evidence(r, prev, late, &skipped, &stalls);
        let why = classify(&e, d.compute_budget_ns, d.period_ns);
        t.causes.add(why.cause());
        if t.details.len() < DETAIL_LIMIT {
            t.details.push(detail(r, prev, &e, why));
        }
    }
    t
}

fn evidence(
    r: &TimingRow,
    prev: Option<&TimingRow>,
    late: &[LateCommand],
    skipped: &HashSet<u64>,
    stalls: &[(u64, u64)],
) -> MissEvidence {
    let seq = r.tick - 1;
    let published = prev.map(|p| p.pub_ns).unwrap_or(r.sched_ns);
    MissEvidence {
        answer: late.iter().find(|l| l.seq_echo == seq).copied(),
        plant_late_ns: prev
            .map(|p| p.wake_ns.saturating_sub(p.sched_ns))
            .unwrap_or(0),
        skipped_by_controller: skipped.contains(&seq),
        stalled: stalls.iter().any(|&(a, b)| a < r.wake_ns && b > published),
        skipped_periods: r.skipped_periods,
    }
}

fn detail(
    r: &TimingRow,
    prev: Option<&TimingRow>,
    e: &MissEvidence,
    why: MissReason,
) -> MissDetail {
    let us = |ns: u64| ns as f64 * 1e-3;
    MissDetail {
        tick: r.tick,
        cause: why.cause(),
        why,
        plant_wake_lateness_us_of_previous_tick: prev.map(|_| us(e.plant_late_ns)),
        this_tick_wake_lateness_us: us(r.wake_ns.saturating_sub(r.sched_ns)),
        answer: e.answer.map(|l| AnswerTiming {
            compute_us: us(l.compute_ns),
            compute_cpu_us: us(l.compute_cpu_ns),
            state_delivery_us: us(l.rx_ns.saturating_sub(l.state_pub_ns)),
            answer_sent_after_publish_us: us(l.tx_ns.saturating_sub(l.state_pub_ns)),
            answer_observed_tick: l.observed_tick,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::MissCause;

    const T: u64 = 1_000_000;
    const BUDGET: u64 = 500_000;

    fn answer(compute_ns: u64, compute_cpu_ns: u64) -> Option<LateCommand> {
        Some(LateCommand {
            seq_echo: 9,
            observed_tick: 11,
            observed_ns: 0,
            compute_ns,
            compute_cpu_ns,
            state_pub_ns: 0,
            rx_ns: 0,
            tx_ns: 0,
            controller_pid: 1,
            health: 0,
        })
    }

    fn quiet(answer: Option<LateCommand>) -> MissEvidence {
        MissEvidence {
            answer,
            plant_late_ns: 0,
            skipped_by_controller: false,
            stalled: false,
            skipped_periods: 0,
        }
    }

    /// Every rule of the README's attribution, each on the evidence that selects it, and the
    /// precedence between rules when several apply.
    #[test]
    fn each_miss_reason_on_the_evidence_that_selects_it() {
        use MissReason::*;
        let c = |e: MissEvidence| classify(&e, BUDGET, T);
        // A late answer: its CPU time decides first, then its wall time, then the host.
        assert_eq!(c(quiet(answer(900_000, 600_000))), CpuOverBudget);
        assert_eq!(c(quiet(answer(900_000, 400_000))), PreemptedDuringStep);
        let late_plant = |a| MissEvidence {
            plant_late_ns: T / 2 + 1,
            ..quiet(a)
        };
        assert_eq!(c(late_plant(answer(100, 100))), PlantPublishedLate);
        // CPU over budget outranks a late plant: the law was too slow whatever else happened.
        assert_eq!(c(late_plant(answer(900_000, 600_000))), CpuOverBudget);
        let stalled = |a| MissEvidence {
            stalled: true,
            ..quiet(a)
        };
        assert_eq!(c(stalled(answer(100, 100))), AnswerAfterStall);
        assert_eq!(c(quiet(answer(100, 100))), DeliveredLate);
        // Exactly T/2 of plant lateness is not "late".
        let half = MissEvidence {
            plant_late_ns: T / 2,
            ..quiet(answer(100, 100))
        };
        assert_eq!(c(half), DeliveredLate);
        // The budget itself is within budget.
        assert_eq!(c(quiet(answer(BUDGET, BUDGET))), DeliveredLate);
        // No answer: the controller's own report of skipping decides first.
        let skipped = MissEvidence {
            skipped_by_controller: true,
            stalled: true,
            ..quiet(None)
        };
        assert_eq!(c(skipped), SkippedForNewer);
        assert_eq!(c(stalled(None)), NoAnswerAfterStall);
        assert_eq!(c(late_plant(None)), PlantWokeLate);
        let overrun = MissEvidence {
            skipped_periods: 1,
            ..quiet(None)
        };
        assert_eq!(c(overrun), PlantWokeLate);
        assert_eq!(c(quiet(None)), NoAnswerNoStall);
    }

    fn text<T: serde::Serialize>(v: T) -> String {
        serde_json::to_string(&v).unwrap()
    }

    #[test]
    fn each_reason_has_the_cause_and_text_of_the_report() {
        use MissReason::*;
        assert_eq!(CpuOverBudget.cause(), MissCause::ComputeOverBudget);
        assert_eq!(NoAnswerNoStall.cause(), MissCause::Unexplained);
        for r in [
            PreemptedDuringStep,
            PlantPublishedLate,
            AnswerAfterStall,
            DeliveredLate,
            SkippedForNewer,
            NoAnswerAfterStall,
            PlantWokeLate,
        ] {
            assert_eq!(r.cause(), MissCause::OsWakeupLateness, "{r:?}");
        }
        // The JSON text is the README's and the scripts' interface.
        assert_eq!(
            text(MissCause::ComputeOverBudget),
            "\"compute_over_budget\""
        );
        assert_eq!(text(MissCause::OsWakeupLateness), "\"os_wakeup_lateness\"");
        assert_eq!(text(MissCause::Unexplained), "\"unexplained\"");
        assert_eq!(
            text(SkippedForNewer),
            "\"controller woke late and found a newer state waiting\""
        );
        assert_eq!(text(CpuOverBudget), "\"controller CPU time over budget\"");
    }
}
