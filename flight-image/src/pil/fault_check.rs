//! Each injected fault's outcome, checked against what the image and the plant must do
//! (`faults.rs`'s table): the facts measured, and what did not hold.

use crate::link::check;
use crate::pil::evidence::{RunRecord, TickRecord};
use crate::pil::faults::{Fault, FaultKind, FaultPlan, NAN_ENTRY, RANGE_ENTRY};
use crate::pil::plant::Applied;
use crate::{SMS20_ERR_STEP, SMS20_GAIN_FALLBACK, SMS20_GAIN_FRESH, SMS20_GAIN_HELD, SMS20_OK};
use crate::{SMS20_MODE_SAFE, SMS20_STEP_NON_FINITE_STATE};
use serde::Serialize;
use serde_json::{json, Value};

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FaultOutcome {
    pub fault: String,
    pub facts: Value,
    /// What did not hold (empty: the fault was handled as it must be).
    pub failures: Vec<String>,
}

/// The limits the checks hold the run to.
#[derive(Clone, Copy, Debug)]
pub struct Rules {
    pub link_timeout_ticks: u32,
    pub hold_ticks: u32,
}

fn at(rec: &RunRecord, tick: u64) -> Option<&TickRecord> {
    rec.ticks.iter().find(|t| t.tick == tick)
}

fn span(rec: &RunRecord, from: u64, to: u64) -> impl Iterator<Item = &TickRecord> {
    rec.ticks
        .iter()
        .filter(move |t| t.tick >= from && t.tick < to)
}

/// The plant's hold-then-safe rule after `from` (ticks without an answer from there).
fn plant_held_then_safe(
    rec: &RunRecord,
    from: u64,
    to: u64,
    hold: u32,
    f: &mut Vec<String>,
) -> Value {
    let applied: Vec<Applied> = span(rec, from, to).map(|t| t.applied).collect();
    let held = applied.iter().take_while(|a| **a == Applied::Held).count();
    let safe_after = applied[held..].iter().all(|a| *a == Applied::Safe);
    if held != (hold as usize).min(applied.len()) || !safe_after {
        f.push(format!(
            "the plant applied {applied:?} (hold {hold} ticks, then the safe command)"
        ));
    }
    json!({ "plant_held_ticks": held, "plant_safe_ticks": applied.len() - held })
}

/// The first tick at or after `from` whose command reached the plant.
fn resumed(rec: &RunRecord, from: u64) -> Option<u64> {
    rec.ticks
        .iter()
        .find(|t| t.tick >= from && t.delivered)
        .map(|t| t.tick)
}

fn link_lost(rec: &RunRecord, a: u64, n: u64, r: Rules, f: &mut Vec<String>) -> Value {
    let lost_at = span(rec, a, a + n)
        .find(|t| t.command.is_some_and(|c| c.check == check::LINK_LOST))
        .map(|t| t.tick);
    let expect = a + u64::from(r.link_timeout_ticks);
    if lost_at != Some(expect) && n > u64::from(r.link_timeout_ticks) {
        f.push(format!(
            "the image commanded the safe command for the lost link at {lost_at:?}, not at tick {expect} (after its {} ticks of timeout)",
            r.link_timeout_ticks
        ));
    }
    let every_tick = span(rec, expect, a + n).all(|t| {
        t.command
            .is_some_and(|c| c.check == check::LINK_LOST && c.max_abs_u == 0.0)
    });
    if !every_tick {
        f.push("the image did not send the safe command every tick while the link was lost".into());
    }
    let plant = plant_held_then_safe(rec, a, a + n, r.hold_ticks, f);
    let back = resumed(rec, a + n);
    if back != Some(a + n) {
        f.push(format!(
            "commands resumed at {back:?}, not at the first tick with a link ({})",
            a + n
        ));
    }
    let losses = at(rec, a + n)
        .and_then(|t| t.command)
        .map(|c| c.link.link_losses);
    json!({ "image_safe_from_tick": lost_at, "reaction_ticks": lost_at.map(|t| t - a),
            "plant": plant, "resumed_tick": back, "image_link_losses": losses })
}

fn crc_counter(rec: &RunRecord, t: u64) -> Option<u32> {
    rec.ticks
        .iter()
        .filter(|x| x.tick < t)
        .rev()
        .find_map(|x| x.command.map(|c| c.link.crc_errors))
}

fn corrupt_state(rec: &RunRecord, a: u64, k: u64, r: Rules, f: &mut Vec<String>) -> Value {
    let before = crc_counter(rec, a).unwrap_or(0);
    let after = at(rec, a + k)
        .and_then(|t| t.command)
        .map(|c| c.link.crc_errors);
    if after != Some(before + k as u32) {
        f.push(format!(
            "the image's CRC errors went {before} -> {after:?}, not +{k}"
        ));
    }
    if span(rec, a, a + k).any(|t| t.command.is_some()) {
        f.push("the image answered a corrupted state".into());
    }
    let plant = plant_held_then_safe(rec, a, a + k, r.hold_ticks, f);
    json!({ "image_crc_errors_before": before, "image_crc_errors_after": after, "plant": plant,
            "resumed_tick": resumed(rec, a + k) })
}

fn corrupt_command(rec: &RunRecord, a: u64, k: u64, r: Rules, f: &mut Vec<String>) -> Value {
    if span(rec, a, a + k).any(|t| t.delivered) {
        f.push("a corrupted command reached the plant".into());
    }
    let plant = plant_held_then_safe(rec, a, a + k, r.hold_ticks, f);
    json!({ "host_crc_errors": rec.host_decoder.crc_errors, "plant": plant,
            "resumed_tick": resumed(rec, a + k) })
}

fn reset(rec: &RunRecord, a: u64, r: Rules, f: &mut Vec<String>) -> Value {
    let Some(b) = rec.boots.iter().find(|b| b.reset_tick == Some(a)) else {
        f.push("no boot after the reset".into());
        return Value::Null;
    };
    if [b.init_status, b.arm_status] != [SMS20_OK; 2] {
        f.push(format!(
            "re-arming failed: init {}, arm {}",
            b.init_status, b.arm_status
        ));
    }
    let back = resumed(rec, a + 1);
    if back != Some(b.first_tick) {
        f.push(format!(
            "commands resumed at {back:?}, not at the rejoin ({})",
            b.first_tick
        ));
    }
    let plant = plant_held_then_safe(rec, a, b.first_tick, r.hold_ticks, f);
    json!({ "boot": b.boot, "arm_tick": b.arm_tick, "rejoin_tick": b.first_tick,
            "gap_ticks": b.first_tick - a, "reset_to_rejoin_ns": b.reset_to_first_tick_ns,
            "arm_instructions": b.arm_instructions, "plant": plant })
}

/// Failed solves: from the first failure's report until a solve succeeds again, the command
/// uses the held gain (while it is young) or the LQR fallback, never a fresh one; after the
/// window a solve succeeds and the command is fresh again.
fn fail_gain(rec: &RunRecord, a: u64, n: u64, f: &mut Vec<String>) -> Value {
    let in_window: Vec<_> = rec
        .solves
        .iter()
        .filter(|s| s.snapshot_tick >= a && s.snapshot_tick < a + n)
        .collect();
    let failed = in_window.iter().filter(|s| s.status != SMS20_OK).count();
    if failed == 0 || failed != in_window.len() {
        f.push(format!(
            "{failed} of the {} solves of the window failed (all must)",
            in_window.len()
        ));
    }
    let first_failure = in_window
        .first()
        .and_then(|s| rec.first_tick_after(s.end_ns));
    let recovery = rec
        .solves
        .iter()
        .find(|s| s.snapshot_tick >= a + n && s.status == SMS20_OK)
        .and_then(|s| rec.first_tick_after(s.end_ns));
    let (Some(from), Some(to)) = (first_failure, recovery) else {
        f.push(format!(
            "no failed solve reported ({first_failure:?}) or no solve succeeded after the window ({recovery:?})"
        ));
        return Value::Null;
    };
    let states: Vec<u32> = span(rec, from, to)
        .filter_map(|t| t.command.map(|c| c.gain_state))
        .collect();
    let count = |g: u32| states.iter().filter(|s| **s == g).count();
    if count(SMS20_GAIN_FRESH) > 0 || count(SMS20_GAIN_HELD) + count(SMS20_GAIN_FALLBACK) == 0 {
        f.push(format!(
            "between the first failure and the recovery the commands were {} fresh, {} held, {} fallback",
            count(SMS20_GAIN_FRESH),
            count(SMS20_GAIN_HELD),
            count(SMS20_GAIN_FALLBACK)
        ));
    }
    let fresh_again = span(rec, to, u64::MAX)
        .find(|t| t.command.is_some_and(|c| c.gain_state == SMS20_GAIN_FRESH))
        .map(|t| t.tick);
    if fresh_again != Some(to) {
        f.push(format!(
            "the first command after the recovery ({to}) was not fresh: {fresh_again:?}"
        ));
    }
    json!({ "solves_in_window": in_window.len(), "failed": failed,
            "first_failure_tick": from, "held_commands": count(SMS20_GAIN_HELD),
            "fallback_commands": count(SMS20_GAIN_FALLBACK), "fresh_again_tick": fresh_again })
}

fn bad_state(rec: &RunRecord, a: u64, want: u32, entry: usize, f: &mut Vec<String>) -> Value {
    let Some(c) = at(rec, a).and_then(|t| t.command) else {
        f.push("no answer to the bad state".into());
        return Value::Null;
    };
    let on_time = at(rec, a).and_then(|t| t.on_time);
    let mut ok = c.check == want
        && c.check_index == entry as i32
        && c.status == SMS20_ERR_STEP
        && c.mode == SMS20_MODE_SAFE
        && c.max_abs_u == 0.0
        && on_time == Some(true);
    if want == check::NON_FINITE {
        ok &= c.error == SMS20_STEP_NON_FINITE_STATE && c.error_index == entry as i32;
    }
    if !ok {
        f.push(format!("the answer was {c:?}, on time {on_time:?}"));
    }
    json!({ "check": c.check, "check_index": c.check_index, "health_error": c.error,
            "health_error_index": c.error_index, "status": c.status, "max_abs_u": c.max_abs_u,
            "on_time": on_time, "plant": at(rec, a).map(|t| t.applied) })
}

fn outcome(fault: &Fault, rec: &RunRecord, r: Rules) -> FaultOutcome {
    let mut f = Vec::new();
    let a = fault.at_tick;
    let facts = match fault.kind {
        FaultKind::LinkLost { ticks } => link_lost(rec, a, ticks, r, &mut f),
        FaultKind::CorruptState { frames } => corrupt_state(rec, a, frames, r, &mut f),
        FaultKind::CorruptCommand { frames } => corrupt_command(rec, a, frames, r, &mut f),
        FaultKind::Reset => reset(rec, a, r, &mut f),
        FaultKind::FailGain { ticks } => fail_gain(rec, a, ticks, &mut f),
        FaultKind::NanState => bad_state(rec, a, check::NON_FINITE, NAN_ENTRY, &mut f),
        FaultKind::RangeState => bad_state(rec, a, check::OUT_OF_RANGE, RANGE_ENTRY, &mut f),
    };
    FaultOutcome {
        fault: fault.spec.clone(),
        facts,
        failures: f,
    }
}

/// The outcome of every fault of `plan` in `rec`.
pub fn outcomes(plan: &FaultPlan, rec: &RunRecord, rules: Rules) -> Vec<FaultOutcome> {
    plan.faults.iter().map(|f| outcome(f, rec, rules)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pil::evidence::{CommandFields, LinkFields, TickRecord};
    use crate::pil::faults::{RxFault, TxFault};

    fn command(k: u64, chk: u32, u: f64) -> CommandFields {
        CommandFields {
            tick: k,
            check: chk,
            check_index: -1,
            status: if chk == check::OK {
                SMS20_OK
            } else {
                SMS20_ERR_STEP
            },
            mode: if chk == check::OK { 0 } else { SMS20_MODE_SAFE },
            error: 0,
            error_index: -1,
            gain_state: SMS20_GAIN_FRESH,
            gain_age_ticks: 2,
            instructions_to_seal: 9_000,
            previous_instructions: 12_000,
            link: LinkFields::default(),
            max_abs_u: u,
        }
    }

    /// Ticks 0-19; the link down over 5-14 (timeout 3: the image's safe command from tick 8);
    /// the plant holding `held` ticks after tick 5, then safe.
    fn link_loss_run(held: usize, safe_from: u64) -> RunRecord {
        let ticks = (0..20u64)
            .map(|k| {
                let cut = (5..15).contains(&k);
                let c = if !cut {
                    Some(command(k, check::OK, 1.0))
                } else if k >= safe_from {
                    Some(command(4, check::LINK_LOST, 0.0))
                } else {
                    None
                };
                let applied = match k {
                    _ if !cut => Applied::Command,
                    _ if ((k - 5) as usize) < held => Applied::Held,
                    _ => Applied::Safe,
                };
                TickRecord {
                    tick: k,
                    t: k as f64 * 1e-3,
                    rx_fault: if cut { RxFault::Cut } else { RxFault::None },
                    tx_fault: if cut { TxFault::Cut } else { TxFault::None },
                    deadline_ns: Some(k * 1_000_000),
                    sent_ns: Some(k * 1_000_000 + 1),
                    on_time: Some(true),
                    command: c,
                    delivered: !cut,
                    applied,
                }
            })
            .collect();
        RunRecord {
            ticks,
            ..RunRecord::default()
        }
    }

    #[test]
    fn a_lost_link_is_checked_against_the_rules() {
        let plan = FaultPlan {
            faults: vec![Fault::parse("link-lost@0.005:0.010", 1000.0).unwrap()],
        };
        let rules = Rules {
            link_timeout_ticks: 3,
            hold_ticks: 3,
        };
        let ok = outcomes(&plan, &link_loss_run(3, 8), rules);
        assert_eq!(ok[0].failures, Vec::<String>::new(), "{:?}", ok[0].facts);
        assert_eq!(ok[0].facts["reaction_ticks"], 3);
        // The image late with its safe command, or the plant holding too long: both caught.
        let late = outcomes(&plan, &link_loss_run(3, 10), rules);
        assert_eq!(late[0].failures.len(), 2, "{:?}", late[0].failures);
        let held = outcomes(&plan, &link_loss_run(4, 8), rules);
        assert_eq!(held[0].failures.len(), 1, "{:?}", held[0].failures);
    }

    #[test]
    fn a_bad_state_needs_the_safe_command_with_its_entry() {
        let plan = FaultPlan {
            faults: vec![Fault::parse("range-state@0.002", 1000.0).unwrap()],
        };
        let rules = Rules {
            link_timeout_ticks: 3,
            hold_ticks: 3,
        };
        let mut rec = link_loss_run(0, 99);
        rec.ticks.truncate(5);
        let mut c = command(2, check::OUT_OF_RANGE, 0.0);
        c.check_index = RANGE_ENTRY as i32;
        rec.ticks[2].command = Some(c);
        assert!(outcomes(&plan, &rec, rules)[0].failures.is_empty());
        c.max_abs_u = 0.5;
        rec.ticks[2].command = Some(c);
        assert_eq!(outcomes(&plan, &rec, rules)[0].failures.len(), 1);
    }
}
