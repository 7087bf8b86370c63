//! From the raw records of a rehearsal to `hil-report.json` ([`HilReport`]) and the verdict.
//!
//! Definitions (period T, tick k applies the answer to state k - 1):
//! * **missing command**: tick k had no valid-or-withheld answer to state k - 1 (it held or
//!   applied the safe command).
//! * **deadline miss**: a missing command outside an injected controller fault. Its cause
//!   ([`crate::records::MissCause`], chosen by [`misses::classify`]):
//!   - `compute_over_budget`: the answer came later and its compute time exceeded the budget;
//!   - `os_wakeup_lateness`: the answer came later with compute time within budget (the plant
//!     woke late, the controller was scheduled late, or delivery was late), or the controller
//!     skipped the state because it found a newer one waiting (it was scheduled late);
//!   - `unexplained`: no answer ever arrived and the controller did not report skipping it.
//! * **late command**: an answer that arrived after the tick that needed it.
//! * **reaction time** of a controller fault: see [`fault_outcomes`].
//!
//! Percentiles are exact nearest-rank over every recorded sample (`plant_sim::stats`).

pub mod fault_outcomes;
pub mod misses;
mod verdict;

use crate::faults::InjectedFault;
use crate::in_process::compare;
use crate::messages::DOF;
use crate::records::{
    CleanupReport, ControllerEntry, FinalError, FlightStats, GainTaskStats, HilReport, LateCommand,
    NodeEntry, PlantOverruns, PlantStats, RealtimeSummary, TimingRow, TrajectoryRow,
    TwoRateComparison,
};
use plant_sim::stats::Percentiles;
use plant_sim::two_rate::Schedule;
use std::num::NonZeroU64;

/// One controller process of the run.
#[derive(Debug, Clone)]
pub struct FlightRun {
    /// Process id.
    pub pid: u32,
    /// Its statistics file, if it wrote one (a killed controller does not).
    pub stats: Option<FlightStats>,
    /// How it ended ("exit 0", "killed", ...).
    pub exit: String,
}

/// Everything a rehearsal recorded.
#[derive(Debug, Clone)]
pub struct RunData {
    /// Service prefix.
    pub prefix: String,
    /// Rig description.
    pub description: String,
    /// Tick rate.
    pub rate_hz: f64,
    /// Tick period.
    pub period_ns: u64,
    /// Planned integration steps.
    pub ticks_planned: u64,
    /// Plant's hold setting.
    pub hold_ticks: u32,
    /// Controller's plant-loss timeout.
    pub plant_timeout_ticks: u32,
    /// Compute budget per step.
    pub compute_budget_ns: u64,
    /// plant-stats.json, if written.
    pub plant_stats: Option<PlantStats>,
    /// How the plant ended.
    pub plant_exit: String,
    /// timing.csv.
    pub timing: Vec<TimingRow>,
    /// trajectory.csv.
    pub traj: Vec<TrajectoryRow>,
    /// Controllers, in start order.
    pub flights: Vec<FlightRun>,
    /// Injected faults.
    pub faults: Vec<InjectedFault>,
    /// Start-up cleanup.
    pub cleanup: CleanupReport,
    /// Nodes of this prefix left after a `kill-all`.
    pub stale_after_kill: Option<Vec<NodeEntry>>,
    /// In-process reference trajectory of the same rig (compared bit for bit).
    pub reference: Option<Vec<TrajectoryRow>>,
    /// Two-task law: the in-process run of the same law at two rates (compared by final error).
    pub two_rate: Option<TwoRateRun>,
    /// Target positions.
    pub target_q: [f64; DOF],
    /// Coordinate names.
    pub joint_names: Vec<String>,
    /// Real-time set-up requested.
    pub realtime_requested: bool,
    /// `sms-hil`'s SCHED_FIFO while it supervised (`None`: not requested).
    pub supervisor_sched: Option<String>,
}

/// The in-process two-rate run a two-task rehearsal is compared with.
#[derive(Debug, Clone)]
pub struct TwoRateRun {
    /// P, ticks between snapshots, and L, ticks from a snapshot to its gain's first use.
    pub schedule: Schedule,
    /// Its trajectory.
    pub traj: Vec<TrajectoryRow>,
}

/// Issue 13: a two-task run's final error within 5 % of the in-process two-rate run's.
pub const TWO_RATE_LIMIT: f64 = 0.05;

/// The schedule of the in-process two-rate run that matches a two-task record: the period
/// P = rate / gains per second (rounded, >= 1); the latency L = mean gain age - (P - 1) / 2 (the
/// age of a gain renewed every P ticks runs L, L + 1, .., L + P - 1; rounded, >= 0).
pub fn two_rate_of(g: &GainTaskStats, rate_hz: f64) -> Schedule {
    let period = if g.gains_per_s > 0.0 {
        (rate_hz / g.gains_per_s).round().max(1.0) as u64
    } else {
        1
    };
    let mean_age = g.gain_age_ticks.map_or(0.0, |p| p.mean);
    let latency = (mean_age - (period as f64 - 1.0) / 2.0).round().max(0.0) as u64;
    Schedule::new(NonZeroU64::new(period).unwrap_or(NonZeroU64::MIN), latency)
}

fn two_rate_comparison(d: &RunData, bridge: Option<&FinalError>) -> Option<TwoRateComparison> {
    let run = d.two_rate.as_ref()?;
    let b = bridge?.max_abs_q_error;
    let last = run.traj.last()?;
    let r = (0..DOF)
        .map(|i| (last.q[i] - d.target_q[i]).abs())
        .fold(0.0f64, f64::max);
    Some(TwoRateComparison {
        gain_period_ticks: run.schedule.period_ticks(),
        gain_latency_ticks: run.schedule.latency_ticks(),
        bridge_max_abs_q_error: b,
        reference_max_abs_q_error: r,
        relative_difference: (b - r).abs() / r,
        limit: TWO_RATE_LIMIT,
    })
}

/// The samples behind the report's distributions (nanoseconds).
#[derive(Debug, Clone, Default)]
pub struct Samples {
    /// Controller wall time per step: applied answers, then late ones.
    pub compute_ns: Vec<u64>,
    /// Controller CPU time per step, the same answers.
    pub compute_cpu_ns: Vec<u64>,
    /// State publish to answer, applied answers.
    pub round_trip_ns: Vec<u64>,
    /// Of those, observed by the plant's poll.
    pub round_trip_exact: usize,
    /// Plant wake-up lateness per tick.
    pub lateness_ns: Vec<u64>,
    /// |period - T| between successive wake-ups.
    pub jitter_ns: Vec<u64>,
    /// State publish to controller receive, applied answers.
    pub delivery_ns: Vec<u64>,
}

/// Result of the analysis.
pub struct Analysis {
    /// The report (hil-report.json), verdict included.
    pub report: HilReport,
    /// Its samples, for the figure.
    pub samples: Samples,
}

/// Exact percentiles, in microseconds, of nanosecond samples (`None` for no sample).
pub fn percentiles_us(values_ns: &[u64]) -> Option<Percentiles> {
    let us: Vec<f64> = values_ns.iter().map(|&v| v as f64 * 1e-3).collect();
    Percentiles::of(&us)
}

/// The timing samples of a run, from the per-tick rows and the late answers.
pub fn samples(timing: &[TimingRow], late: &[LateCommand], period_ns: u64) -> Samples {
    let present = |v: i64| (v >= 0).then_some(v as u64);
    let mut compute_ns: Vec<u64> = timing
        .iter()
        .filter_map(|r| present(r.compute_ns))
        .collect();
    compute_ns.extend(late.iter().map(|l| l.compute_ns));
    let mut compute_cpu_ns: Vec<u64> = timing
        .iter()
        .filter_map(|r| present(r.compute_cpu_ns))
        .collect();
    compute_cpu_ns.extend(late.iter().map(|l| l.compute_cpu_ns));
    Samples {
        compute_ns,
        compute_cpu_ns,
        round_trip_ns: timing.iter().filter_map(|r| present(r.rt_ns)).collect(),
        round_trip_exact: timing.iter().filter(|r| r.rt_ns >= 0 && r.rt_exact).count(),
        lateness_ns: timing
            .iter()
            .map(|r| r.wake_ns.saturating_sub(r.sched_ns))
            .collect(),
        jitter_ns: timing
            .windows(2)
            .map(|w| (w[1].wake_ns as i64 - w[0].wake_ns as i64 - period_ns as i64).unsigned_abs())
            .collect(),
        delivery_ns: timing
            .iter()
            .filter_map(|r| present(r.flight_rx_delay_ns))
            .collect(),
    }
}

/// The last state against the target.
fn final_error(d: &RunData) -> Option<FinalError> {
    let r = d.traj.last()?;
    let mut per_joint = std::collections::BTreeMap::new();
    let (mut max_q, mut max_qd) = (0.0f64, 0.0f64);
    for i in 0..DOF {
        let e = r.q[i] - d.target_q[i];
        max_q = max_q.max(e.abs());
        max_qd = max_qd.max(r.qd[i].abs());
        let name = d.joint_names.get(i).cloned().unwrap_or(format!("q{i}"));
        per_joint.insert(name, e);
    }
    Some(FinalError {
        t: r.t,
        max_abs_q_error: max_q,
        max_abs_qd: max_qd,
        per_joint,
    })
}

fn realtime(d: &RunData) -> RealtimeSummary {
    RealtimeSummary {
        requested: d.realtime_requested,
        plant: d.plant_stats.as_ref().map(|s| s.realtime.clone()),
        controllers: d
            .flights
            .iter()
            .filter_map(|f| f.stats.as_ref().map(|s| s.realtime.clone()))
            .collect(),
        supervisor: d.supervisor_sched.clone(),
    }
}

/// Builds the report from the records, then judges it.
pub fn analyze(d: &RunData) -> Analysis {
    let late: &[LateCommand] = d
        .plant_stats
        .as_ref()
        .map(|s| s.late_commands.as_slice())
        .unwrap_or(&[]);
    let tally = misses::tally(d, late);
    let s = samples(&d.timing, late, d.period_ns);
    let budget = d.compute_budget_ns;
    let plant = d.plant_stats.as_ref();
    let mut report = HilReport {
        rate_hz: d.rate_hz,
        period_us: d.period_ns as f64 * 1e-3,
        prefix: d.prefix.clone(),
        rig: d.description.clone(),
        ticks: d.ticks_planned,
        ticks_run: plant.map(|s| s.ticks_done).unwrap_or(0),
        deadline_misses: tally.causes.total(),
        deadline_miss_causes: tally.causes,
        deadline_miss_details: tally.details,
        missing_commands: tally.missing,
        late_commands: late.len() as u64,
        held_commands: tally.held,
        safe_commands: tally.safe,
        foreign_commands: plant.map(|s| s.foreign_commands).unwrap_or(0),
        controllers: d
            .flights
            .iter()
            .map(|f| ControllerEntry {
                pid: f.pid,
                exit: f.exit.clone(),
                exit_reason: f.stats.as_ref().map(|s| s.exit_reason),
            })
            .collect(),
        plant_exit: d.plant_exit.clone(),
        plant_overruns: PlantOverruns {
            ticks: plant.map(|s| s.overrun_ticks).unwrap_or(0),
            skipped_periods: plant.map(|s| s.skipped_periods).unwrap_or(0),
        },
        compute_budget_us: budget as f64 * 1e-3,
        compute_over_budget_total: s.compute_ns.iter().filter(|&&c| c > budget).count() as u64,
        compute_us: percentiles_us(&s.compute_ns),
        compute_cpu_us: percentiles_us(&s.compute_cpu_ns),
        controller_stalls: d
            .flights
            .iter()
            .filter_map(|f| f.stats.as_ref())
            .map(|s| s.stalls)
            .sum(),
        round_trip_us: percentiles_us(&s.round_trip_ns),
        round_trip_exact_fraction: if s.round_trip_ns.is_empty() {
            0.0
        } else {
            s.round_trip_exact as f64 / s.round_trip_ns.len() as f64
        },
        period_jitter_us: percentiles_us(&s.jitter_ns),
        wake_lateness_us: percentiles_us(&s.lateness_ns),
        state_delivery_us: percentiles_us(&s.delivery_ns),
        final_error: final_error(d),
        gain_task: d
            .flights
            .iter()
            .find_map(|f| f.stats.as_ref().and_then(|s| s.gain_task.clone())),
        two_rate_reference: None,
        faults: d
            .faults
            .iter()
            .map(|f| fault_outcomes::fault_report(d, f, late))
            .collect(),
        inprocess: d
            .reference
            .as_ref()
            .filter(|_| !d.traj.is_empty())
            .map(|r| compare(&d.traj, r)),
        stale_cleanup: d.cleanup.clone(),
        realtime: realtime(d),
        pass: false,
        verdict: vec![],
    };
    report.two_rate_reference = two_rate_comparison(d, report.final_error.as_ref());
    let (pass, lines) = verdict::judge(d, &report);
    report.pass = pass;
    report.verdict = lines;
    Analysis { report, samples: s }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faults::{FaultKind, FaultSpec};
    use crate::messages::health;
    use crate::records::tests::{flight_stats, plant_stats, scratch};
    use crate::records::{CommandSource, Corruption};
    use crate::records::{
        ControllerFaultOutcome, FaultOutcome, FaultReport, KillAllOutcome, MissCause, MissReason,
        PlantKillOutcome, ResumeOutcome,
    };

    const T: u64 = 1_000_000;

    /// Six ticks: 1, 2 and 5 fresh; 3 missing (the answer to state 2 came late, its CPU time
    /// over the 500 us budget); 4 withheld (state 3 was corrupted out of range and rejected).
    fn run_data() -> RunData {
        let source = [
            CommandSource::Final,
            CommandSource::Fresh,
            CommandSource::Fresh,
            CommandSource::SafeMissing,
            CommandSource::SafeInvalid,
            CommandSource::Fresh,
        ];
        let timing: Vec<TimingRow> = (0..6u64)
            .map(|k| {
                let sched = T + k * T;
                let mut r = TimingRow::woken(k, sched, sched + 10_000 + k, 0);
                r.pub_ns = r.wake_ns + 5_000;
                r.source = source[k as usize];
                if r.source == CommandSource::Fresh || r.source == CommandSource::SafeInvalid {
                    r.cmd_pid = 77;
                    r.rt_ns = 20_000 + k as i64;
                    r.rt_exact = k != 2;
                    r.compute_ns = 1_000 * k as i64;
                    r.compute_cpu_ns = 900 * k as i64;
                    r.flight_rx_delay_ns = 1_500;
                }
                if r.source == CommandSource::SafeInvalid {
                    r.health = health::COMMAND_INVALID | health::STATE_OUT_OF_RANGE;
                }
                r
            })
            .collect();
        let traj: Vec<TrajectoryRow> = (0..6)
            .map(|k| TrajectoryRow {
                t: k as f64 * 1e-3,
                q: [0.5 - 0.01 * k as f64; DOF],
                qd: [-0.125; DOF],
                u: [1.0; DOF],
                source: source[(k + 1).min(5)],
                health: 0,
            })
            .collect();
        let mut plant = plant_stats();
        plant.fault = None;
        RunData {
            prefix: "t".into(),
            description: "constructed".into(),
            rate_hz: 1000.0,
            period_ns: T,
            ticks_planned: 5,
            hold_ticks: 0,
            plant_timeout_ticks: 3,
            compute_budget_ns: T / 2,
            plant_stats: Some(plant),
            plant_exit: "exit 0".into(),
            timing,
            reference: Some(traj.clone()),
            two_rate: None,
            traj,
            flights: vec![FlightRun {
                pid: 77,
                stats: Some(flight_stats()),
                exit: "exit 0".into(),
            }],
            faults: vec![InjectedFault {
                spec: FaultSpec {
                    kind: FaultKind::CorruptState(Corruption::OutOfRange),
                    at_s: 0.003,
                    duration_s: 0.0,
                },
                inject_ns: None,
                resume_ns: None,
                old_pid: None,
                new_pid: None,
                tick: Some(3),
            }],
            cleanup: CleanupReport::default(),
            stale_after_kill: None,
            target_q: [0.25; DOF],
            joint_names: (0..DOF).map(|i| format!("j{i}")).collect(),
            realtime_requested: true,
            supervisor_sched: Some("ok (priority 52)".into()),
        }
    }

    /// The constructed run, by hand: one compute-caused miss, one rejected corrupted state
    /// handled in one tick, exact percentiles of the applied and late compute times, and a
    /// failed verdict because of the miss.
    #[test]
    fn analysis_of_a_constructed_run() {
        let r = analyze(&run_data()).report;
        assert_eq!(r.deadline_misses, 1);
        assert_eq!(r.deadline_miss_causes.compute_over_budget, 1);
        let m = &r.deadline_miss_details[0];
        assert_eq!(
            (m.tick, m.cause, m.why),
            (3, MissCause::ComputeOverBudget, MissReason::CpuOverBudget)
        );
        let a = m.answer.expect("the late answer's timing");
        assert_eq!(
            (a.compute_us, a.compute_cpu_us, a.state_delivery_us),
            (900.0, 700.0, 0.9)
        );
        assert_eq!(m.plant_wake_lateness_us_of_previous_tick, Some(10.002));
        assert_eq!(
            (
                r.safe_commands.missing,
                r.safe_commands.withheld_by_controller
            ),
            (1, 1)
        );
        assert_eq!((r.missing_commands.total, r.late_commands), (1, 1));
        // Compute: ticks 1, 2, 4, 5 (1, 2, 4, 5 us) and the late answer (900 us).
        let c = r.compute_us.unwrap();
        assert_eq!((c.count, c.p50, c.max), (5, 4.0, 900.0));
        assert_eq!(r.compute_over_budget_total, 1);
        assert_eq!(r.round_trip_exact_fraction, 0.75);
        assert_eq!(r.period_jitter_us.unwrap().max, 0.001);
        let f = &r.faults[0];
        assert!(f.ok, "{f:?}");
        match &f.outcome {
            FaultOutcome::RangeState(o) => {
                assert_eq!((o.tick, o.reaction_ticks), (Some(3), Some(1)));
                assert!(o.rejected_by_controller && o.answer_in_time == Some(true));
                assert_eq!(o.health_flags, ["COMMAND_INVALID", "STATE_OUT_OF_RANGE"]);
            }
            other => panic!("{other:?}"),
        }
        let fe = r.final_error.as_ref().unwrap();
        assert!((fe.max_abs_q_error - 0.2).abs() < 1e-12);
        assert_eq!(fe.per_joint.len(), DOF);
        assert!(r.inprocess.as_ref().unwrap().bitwise_equal);
        assert!(!r.pass);
        assert!(r.verdict[0].starts_with("FAIL  1 deadline misses caused by compute"));
        assert!(r
            .verdict
            .iter()
            .any(|l| l.starts_with("ok    fault range-state")));
    }

    /// P and L of the matching two-rate run, by hand: 1000 Hz with 200 gains/s renews every 5
    /// ticks; a gain renewed every 5 ticks first used L ticks old averages L + 2 ticks, so a
    /// mean age of 9 is L = 7; one gain per tick at a mean age of 1 is the per-tick law one
    /// tick late; no gain at all is P = 1 (the arming gain, aging), L = the mean age.
    #[test]
    fn two_rate_period_and_latency_from_a_gain_record() {
        let ticks = |s: Schedule| (s.period_ticks(), s.latency_ticks());
        let mut g = crate::records::tests::gain_task_stats();
        g.gains_per_s = 200.0;
        g.gain_age_ticks = Percentiles::of(&[7.0, 8.0, 9.0, 10.0, 11.0]);
        assert_eq!(ticks(two_rate_of(&g, 1000.0)), (5, 7));
        g.gains_per_s = 999.2;
        g.gain_age_ticks = Percentiles::of(&[1.0; 4]);
        assert_eq!(ticks(two_rate_of(&g, 1000.0)), (1, 1));
        g.gains_per_s = 0.0;
        g.gain_age_ticks = Percentiles::of(&[2.0, 4.0]);
        assert_eq!(ticks(two_rate_of(&g, 1000.0)), (1, 3));
    }

    /// The report as `sms-hil` writes it, read back by the reader's function, is the same
    /// value: with a fault outcome of every shape, and with the key names of the README.
    #[test]
    fn hil_report_round_trips_through_its_file() {
        let mut r = analyze(&run_data()).report;
        let controller = ControllerFaultOutcome {
            signal: "SIGSTOP".into(),
            controller_pid: Some(77),
            first_tick_after_fault: Some(4),
            safe_command_tick: Some(5),
            reaction_ticks: Some(2),
            reaction_ms: Some(1.25),
            reaction_limit_ticks: Some(2),
            plant_kept_simulating: true,
            resume: Some(ResumeOutcome {
                resume_signal: "SIGCONT".into(),
                resumed: true,
                resume_tick: Some(9),
                resume_ticks: Some(3),
                resume_ms: Some(2.5),
                resumed_controller_pid: Some(77),
                fresh_commands_after_resume: Some(12),
                restarted_pid: None,
            }),
            safe_command_ticks: Some(4),
        };
        let killed = ControllerFaultOutcome {
            resume: None,
            reaction_ticks: None,
            ..controller.clone()
        };
        for outcome in [
            FaultOutcome::StallController(controller),
            FaultOutcome::KillController(killed),
            FaultOutcome::KillPlant(PlantKillOutcome {
                signal: "SIGKILL".into(),
                detected_by_controller: true,
                reaction_ticks: Some(4),
                controller_stalled_ms: Some(1.25),
                reaction_ms: Some(3.5),
                reaction_limit_ticks: Some(5),
                periods_since_last_state: Some(3.25),
                stopped_commanding: Some(true),
                commands_after_detection: Some(0),
                controller_exit: Some(crate::records::FlightExit::PlantLost),
            }),
            FaultOutcome::KillAll(KillAllOutcome {
                signal: "SIGKILL (plant and controller)".into(),
                stale_nodes_left: 1,
                stale_nodes: vec![NodeEntry {
                    name: "t/plant".into(),
                    pid: 5,
                    state: "dead".into(),
                }],
                note: "n".into(),
            }),
        ] {
            r.faults.push(FaultReport {
                outcome,
                at_s: 0.5,
                ok: true,
            });
        }
        let dir = scratch("report");
        let path = dir.join("hil-report.json");
        r.write(&path).unwrap();
        assert_eq!(HilReport::read(&path).unwrap(), r);
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(v["deadline_miss_causes"]["compute_over_budget"], 1);
        assert_eq!(
            v["deadline_miss_details"][0]["cause"],
            "compute_over_budget"
        );
        assert_eq!(
            v["deadline_miss_details"][0]["why"],
            "controller CPU time over budget"
        );
        assert_eq!(v["deadline_miss_details"][0]["compute_cpu_us"], 700.0);
        assert_eq!(v["faults"][0]["kind"], "range-state");
        assert_eq!(v["faults"][1]["kind"], "stall-controller");
        assert_eq!(v["faults"][1]["resume_ticks"], 3);
        assert_eq!(v["faults"][2]["reaction_ticks"], serde_json::Value::Null);
        assert_eq!(v["faults"][3]["controller_exit"], "plant-lost");
        assert_eq!(v["compute_us"]["p999"], 900.0);
        assert_eq!(v["controllers"][0]["exit_reason"], "plant-lost");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
