//! A run's report: deadlines and every miss with its cause, the command task's instructions,
//! the gain solves, the gain's age and source, the image's memory, the final error against the
//! in-process two-rate law, and each fault's outcome (`faults_check`), with a verdict.

use crate::pil::evidence::{
    BootRecord, DecoderFields, FinalFields, LinkFields, RunRecord, TickRecord,
};
use crate::pil::faults::{RxFault, TxFault};
use crate::pil::plant::Applied;
use crate::{SMS20_GAIN_FALLBACK, SMS20_GAIN_FRESH, SMS20_GAIN_HELD};
use plant_sim::stats::Percentiles;
use serde::Serialize;
use std::collections::BTreeMap;

/// Why a tick's plant step had no valid answer from the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MissCause {
    /// The image reset at this state, or was booting and being armed again after a reset.
    ImageReset,
    /// An injected link loss: the state or the command was not delivered.
    LinkCut,
    /// An injected corruption of the state frame: the image refused it by its CRC.
    StateCorrupted,
    /// An injected corruption of the command frame: the host refused it by its CRC.
    CommandCorrupted,
    /// The command was sent after the next tick's deadline: the command task's compute (its
    /// instructions at the processor's rate exceed half a tick).
    Compute,
    /// Real time base: no answer by the next tick though the command task's own time was
    /// within half a tick: the host (the emulation or the plant not scheduled in time).
    HostLateness,
    /// Nothing recorded explains it.
    Unexplained,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Miss {
    pub tick: u64,
    pub cause: MissCause,
    pub applied: Applied,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Deadlines {
    /// Ticks with a state for the running image (not booting).
    pub states: u64,
    /// ... answered before the next tick's deadline (a valid command or a withheld one).
    pub answered_on_time: u64,
    /// ... of them the safe command by the image's own decision (a refused state, a lost link).
    pub withheld: u64,
    pub late: u64,
    /// Plant ticks without a valid answer, by cause.
    pub misses_by_cause: BTreeMap<String, u64>,
    /// The misses no injected fault explains (must be none).
    pub misses_not_injected: u64,
    /// The first 100 misses.
    pub misses: Vec<Miss>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GainSummary {
    pub solves: u64,
    pub published: u64,
    pub failed: u64,
    /// The published solves' own instructions (the command task's taken out).
    pub instructions: Option<Percentiles>,
    /// The published solves' duration in control ticks (the command task included).
    pub duration_ticks: Option<Percentiles>,
    pub gains_per_s: f64,
    /// Gain age at each command, ticks.
    pub age_ticks: Option<Percentiles>,
    pub fresh_commands: u64,
    pub held_commands: u64,
    pub fallback_commands: u64,
    pub safe_commands: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FinalError {
    /// max_i |q_i(end) - q_ref_i| of the image's run.
    pub image: f64,
    /// ... of the in-process two-rate law with the image's own schedule (each solve's snapshot
    /// tick and delivery tick as flown), the check's reference; its difference from the
    /// image's, relative; the largest |x_image - x_reference| over the run; whether the two
    /// trajectories are the same bit for bit. `None` after a reset.
    pub schedule_reference: Option<f64>,
    pub schedule_difference: Option<f64>,
    pub schedule_trajectory_max_abs_difference: Option<f64>,
    pub schedule_bit_identical: Option<bool>,
    /// ... of the in-process two-rate law at one period P and latency L matched to the run as
    /// the bridge matches them (`two_rate_of`), and the difference.
    pub reference: f64,
    pub reference_period_ticks: u64,
    pub reference_latency_ticks: u64,
    pub relative_difference: f64,
    pub limit: f64,
}

/// Figures of a run before the reference and the faults are compared.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub deadlines: Deadlines,
    /// The command task's instructions from its interrupt to its last byte sent.
    pub command_instructions: Option<Percentiles>,
    /// ... to its frame's payload complete.
    pub command_instructions_to_seal: Option<Percentiles>,
    pub gain: GainSummary,
    pub image_link: Option<LinkFields>,
    pub host_decoder: DecoderFields,
    pub boots: Vec<BootRecord>,
    pub final_record: Option<FinalFields>,
}

fn pct(v: &[f64]) -> Option<Percentiles> {
    Percentiles::of(v)
}

/// What decides a late answer's cause on the real time base: the command task's instructions
/// at the effective rate against half a tick.
#[derive(Clone, Copy, Debug)]
pub struct RealBudget {
    pub effective_mips: f64,
    pub budget_us: f64,
}

/// The cause of a tick whose step had no valid answer.
fn cause(t: &TickRecord, real: Option<RealBudget>) -> MissCause {
    if let Some(b) = real {
        let own_us = t
            .command
            .map(|c| f64::from(c.instructions_to_seal) / b.effective_mips);
        return match own_us {
            Some(us) if us > b.budget_us => MissCause::Compute,
            _ => MissCause::HostLateness,
        };
    }
    match (t.rx_fault, t.tx_fault) {
        _ if t.deadline_ns.is_none() => MissCause::ImageReset,
        (RxFault::Inject(b), _) if b & crate::link::inject::RESET != 0 => MissCause::ImageReset,
        (RxFault::Cut, _) | (_, TxFault::Cut) => MissCause::LinkCut,
        (RxFault::Corrupt(_), _) => MissCause::StateCorrupted,
        (_, TxFault::Corrupt(_)) => MissCause::CommandCorrupted,
        _ if t.on_time == Some(false) => MissCause::Compute,
        _ => MissCause::Unexplained,
    }
}

fn deadlines(ticks: &[TickRecord], real: Option<RealBudget>) -> Deadlines {
    let mut d = Deadlines {
        states: 0,
        answered_on_time: 0,
        withheld: 0,
        late: 0,
        misses_by_cause: BTreeMap::new(),
        misses_not_injected: 0,
        misses: Vec::new(),
    };
    for t in ticks {
        if t.deadline_ns.is_some() {
            d.states += 1;
        }
        if t.on_time == Some(false) {
            d.late += 1;
        }
        if t.delivered {
            d.answered_on_time += 1;
            if t.applied == Applied::Safe {
                d.withheld += 1;
            }
            continue;
        }
        let c = cause(t, real);
        let name = serde_json::to_value(c)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default();
        *d.misses_by_cause.entry(name).or_default() += 1;
        if matches!(c, MissCause::Compute | MissCause::Unexplained) {
            // (`HostLateness` is counted apart: it is the host's, not the image's.)
            d.misses_not_injected += 1;
        }
        if d.misses.len() < 100 {
            d.misses.push(Miss {
                tick: t.tick,
                cause: c,
                applied: t.applied,
            });
        }
    }
    d
}

fn gain_summary(rec: &RunRecord, period_ns: u64, rate_hz: f64) -> GainSummary {
    let solves = &rec.solves;
    let ok: Vec<_> = solves
        .iter()
        .filter(|s| s.status == crate::SMS20_OK)
        .collect();
    let published = ok.len() as u64;
    let commands: Vec<_> = rec.ticks.iter().filter_map(|t| t.command).collect();
    let count = |state: u32| commands.iter().filter(|c| c.gain_state == state).count() as u64;
    let ages: Vec<f64> = commands
        .iter()
        .filter(|c| c.gain_age_ticks != u64::MAX)
        .map(|c| c.gain_age_ticks as f64)
        .collect();
    let run_s = rec.ticks.len() as f64 / rate_hz;
    GainSummary {
        solves: solves.len() as u64,
        published,
        failed: solves.len() as u64 - published,
        instructions: pct(&ok.iter().map(|s| s.instructions as f64).collect::<Vec<_>>()),
        duration_ticks: pct(&ok
            .iter()
            .map(|s| s.duration_ns as f64 / period_ns as f64)
            .collect::<Vec<_>>()),
        gains_per_s: if run_s > 0.0 {
            published as f64 / run_s
        } else {
            0.0
        },
        age_ticks: pct(&ages),
        fresh_commands: count(SMS20_GAIN_FRESH),
        held_commands: count(SMS20_GAIN_HELD),
        fallback_commands: count(SMS20_GAIN_FALLBACK),
        safe_commands: commands.len() as u64
            - count(SMS20_GAIN_FRESH)
            - count(SMS20_GAIN_HELD)
            - count(SMS20_GAIN_FALLBACK),
    }
}

/// The figures of `rec` (`period_ns` per tick, `rate_hz` ticks per s of plant time; `real`:
/// the real time base's budget for the misses' causes).
pub fn summarize(
    rec: &RunRecord,
    period_ns: u64,
    rate_hz: f64,
    real: Option<RealBudget>,
) -> Summary {
    let mut handler: Vec<f64> = rec
        .ticks
        .iter()
        .filter_map(|t| t.command)
        .filter(|c| c.previous_instructions > 0)
        .map(|c| f64::from(c.previous_instructions))
        .collect();
    if let Some(f) = &rec.final_record {
        handler.push(f.last_instructions as f64);
    }
    let seal: Vec<f64> = rec
        .ticks
        .iter()
        .filter_map(|t| t.command)
        .map(|c| f64::from(c.instructions_to_seal))
        .collect();
    Summary {
        deadlines: deadlines(&rec.ticks, real),
        command_instructions: pct(&handler),
        command_instructions_to_seal: pct(&seal),
        gain: gain_summary(rec, period_ns, rate_hz),
        image_link: rec.final_record.map(|f| f.link),
        host_decoder: rec.host_decoder,
        boots: rec.boots.clone(),
        final_record: rec.final_record,
    }
}

/// P and L of the in-process two-rate law matched to a run, as the bridge matches them
/// (shm-bridge `report::two_rate_of`): P = rate / gains per s, L = mean gain age - (P - 1) / 2.
pub fn two_rate_of(g: &GainSummary, rate_hz: f64) -> (u64, u64) {
    let period = if g.gains_per_s > 0.0 {
        (rate_hz / g.gains_per_s).round().max(1.0) as u64
    } else {
        1
    };
    let mean_age = g.age_ticks.map_or(0.0, |p| p.mean);
    let latency = (mean_age - (period as f64 - 1.0) / 2.0).round().max(0.0) as u64;
    (period, latency)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pil::evidence::{CommandFields, LinkFields};

    fn tick(
        k: u64,
        rx: RxFault,
        tx: TxFault,
        on_time: Option<bool>,
        delivered: bool,
    ) -> TickRecord {
        TickRecord {
            tick: k,
            t: k as f64 * 1e-3,
            rx_fault: rx,
            tx_fault: tx,
            deadline_ns: on_time.map(|_| k * 1_000_000),
            sent_ns: on_time.map(|_| k * 1_000_000 + 10_000),
            on_time,
            command: Some(CommandFields {
                tick: k,
                check: 0,
                check_index: -1,
                status: 0,
                mode: 0,
                error: 0,
                error_index: -1,
                gain_state: SMS20_GAIN_FRESH,
                gain_age_ticks: 3,
                instructions_to_seal: 9_000,
                previous_instructions: 12_000,
                link: LinkFields::default(),
                max_abs_u: 1.0,
            }),
            delivered,
            applied: if delivered {
                Applied::Command
            } else {
                Applied::Held
            },
        }
    }

    /// Each tick without a valid answer gets the cause its record shows, rule by rule; only
    /// the ones no injected fault explains count against the image.
    #[test]
    fn misses_are_attributed_rule_by_rule() {
        let ticks = [
            tick(0, RxFault::None, TxFault::None, Some(true), true),
            tick(1, RxFault::Cut, TxFault::Cut, Some(true), false),
            tick(2, RxFault::Corrupt(100), TxFault::None, Some(true), false),
            tick(3, RxFault::None, TxFault::Corrupt(100), Some(true), false),
            tick(
                4,
                RxFault::Inject(crate::link::inject::RESET),
                TxFault::None,
                Some(true),
                false,
            ),
            tick(5, RxFault::None, TxFault::None, None, false),
            tick(6, RxFault::None, TxFault::None, Some(false), false),
            tick(7, RxFault::None, TxFault::None, Some(true), false),
        ];
        let d = deadlines(&ticks, None);
        let causes: Vec<_> = d.misses.iter().map(|m| (m.tick, m.cause)).collect();
        assert_eq!(
            causes,
            [
                (1, MissCause::LinkCut),
                (2, MissCause::StateCorrupted),
                (3, MissCause::CommandCorrupted),
                (4, MissCause::ImageReset),
                (5, MissCause::ImageReset),
                (6, MissCause::Compute),
                (7, MissCause::Unexplained),
            ]
        );
        assert_eq!(d.misses_not_injected, 2);
        assert_eq!((d.states, d.answered_on_time, d.late), (7, 1, 1));
        // Real time base: a late answer is the image's only when its own instructions at the
        // effective rate exceed the budget (9,000 instructions at 10 MIPS: 900 us > 500 us).
        let slow = RealBudget {
            effective_mips: 10.0,
            budget_us: 500.0,
        };
        let fast = RealBudget {
            effective_mips: 100.0,
            ..slow
        };
        assert_eq!(cause(&ticks[6], Some(slow)), MissCause::Compute);
        assert_eq!(cause(&ticks[6], Some(fast)), MissCause::HostLateness);
    }

    /// The bridge's matching of P and L: P = rate / gains per s, L = mean age - (P - 1) / 2.
    #[test]
    fn two_rate_schedule_is_matched_as_the_bridge_matches_it() {
        let mut g = GainSummary {
            solves: 0,
            published: 0,
            failed: 0,
            instructions: None,
            duration_ticks: None,
            gains_per_s: 100.0,
            age_ticks: Percentiles::of(&[10.0, 14.0]),
            fresh_commands: 0,
            held_commands: 0,
            fallback_commands: 0,
            safe_commands: 0,
        };
        assert_eq!(two_rate_of(&g, 1000.0), (10, 8));
        g.gains_per_s = 0.0;
        assert_eq!(two_rate_of(&g, 1000.0), (1, 12));
    }
}
