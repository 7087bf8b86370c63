//! What each injected fault did, from the records, and whether it was handled in time.
//!
//! Reaction time of a controller fault: ticks from the first tick after the signal to the first
//! tick that applied the safe command, both counted (1 = the very next tick).

use super::RunData;
use crate::faults::{FaultKind, InjectedFault};
use crate::messages::health;
use crate::records::{
    CommandSource, ControllerFaultOutcome, CorruptStateOutcome, Corruption, FaultOutcome,
    FaultReport, KillAllOutcome, LateCommand, PlantExit, PlantKillOutcome, ResumeOutcome,
};

/// The outcome of fault `f` and whether it was handled.
pub fn fault_report(d: &RunData, f: &InjectedFault, late: &[LateCommand]) -> FaultReport {
    let (outcome, ok) = match f.spec.kind {
        FaultKind::KillController => {
            let (c, ok) = controller_fault(d, f);
            (FaultOutcome::KillController(c), ok)
        }
        FaultKind::StallController => {
            let (c, ok) = controller_fault(d, f);
            (FaultOutcome::StallController(c), ok)
        }
        FaultKind::RestartController => {
            let (c, ok) = controller_fault(d, f);
            (FaultOutcome::RestartController(c), ok)
        }
        FaultKind::KillPlant => {
            let (p, ok) = plant_kill(d, f);
            (FaultOutcome::KillPlant(p), ok)
        }
        FaultKind::KillAll => (FaultOutcome::KillAll(kill_all(d)), true),
        FaultKind::CorruptState(c) => {
            let (o, ok) = corrupt_state(d, c, late);
            let outcome = match c {
                Corruption::Nan => FaultOutcome::NanState(o),
                Corruption::Inf => FaultOutcome::InfState(o),
                Corruption::OutOfRange => FaultOutcome::RangeState(o),
            };
            (outcome, ok)
        }
    };
    FaultReport {
        outcome,
        at_s: f.spec.at_s,
        ok,
    }
}

/// The plant ran every planned tick.
pub fn plant_completed(d: &RunData) -> bool {
    d.plant_stats
        .as_ref()
        .is_some_and(|s| s.exit_reason == PlantExit::Finished && s.ticks_done == d.ticks_planned)
}

/// Kill, stall or restart of the controller: the plant must apply the safe command within
/// 2 + hold ticks and keep simulating; a stalled or restarted controller must come back.
fn controller_fault(d: &RunData, f: &InjectedFault) -> (ControllerFaultOutcome, bool) {
    let tm = &d.timing;
    let inj = f.inject_ns.unwrap_or(u64::MAX);
    let first = tm.iter().position(|r| r.wake_ns > inj);
    let safe = first.and_then(|a| {
        tm[a..]
            .iter()
            .position(|r| r.source == CommandSource::SafeMissing)
            .map(|b| a + b)
    });
    let kept = plant_completed(d);
    let mut o = ControllerFaultOutcome {
        signal: if f.spec.kind == FaultKind::StallController {
            "SIGSTOP"
        } else {
            "SIGKILL"
        }
        .into(),
        controller_pid: f.old_pid,
        first_tick_after_fault: first.map(|a| tm[a].tick),
        safe_command_tick: None,
        reaction_ticks: None,
        reaction_ms: None,
        reaction_limit_ticks: None,
        plant_kept_simulating: kept,
        resume: None,
        safe_command_ticks: None,
    };
    let mut ok = kept;
    match (first, safe) {
        (Some(a), Some(b)) => {
            let ticks = tm[b].tick - tm[a].tick + 1;
            let limit = 2 + d.hold_ticks as u64;
            o.safe_command_tick = Some(tm[b].tick);
            o.reaction_ticks = Some(ticks);
            o.reaction_ms = Some(tm[b].wake_ns.saturating_sub(inj) as f64 * 1e-6);
            o.reaction_limit_ticks = Some(limit);
            ok &= ticks <= limit;
            // Safe-command ticks from the reaction up to the resume (or the end).
            let end = f
                .resume_ns
                .and_then(|res| tm.iter().position(|r| r.wake_ns > res))
                .unwrap_or(tm.len());
            let n = tm[b..end.max(b)]
                .iter()
                .filter(|r| r.source == CommandSource::SafeMissing)
                .count();
            o.safe_command_ticks = Some(n as u64);
        }
        _ => ok = false,
    }
    if let Some(res) = f.resume_ns {
        let r = resume(d, f, res);
        ok &= r.resumed;
        o.resume = Some(r);
    }
    (o, ok)
}

/// The first fresh command after a SIGCONT or a restart at `res`.
fn resume(d: &RunData, f: &InjectedFault, res: u64) -> ResumeOutcome {
    let tm = &d.timing;
    let c = tm.iter().position(|r| r.wake_ns > res);
    let fresh = c.and_then(|c| {
        tm[c..]
            .iter()
            .position(|r| r.source == CommandSource::Fresh)
            .map(|x| c + x)
    });
    let mut r = ResumeOutcome {
        resume_signal: if f.spec.kind == FaultKind::StallController {
            "SIGCONT"
        } else {
            "restart"
        }
        .into(),
        resumed: false,
        resume_tick: None,
        resume_ticks: None,
        resume_ms: None,
        resumed_controller_pid: None,
        fresh_commands_after_resume: None,
        restarted_pid: None,
    };
    if let (Some(c), Some(x)) = (c, fresh) {
        r.resumed = true;
        r.resume_tick = Some(tm[x].tick);
        r.resume_ticks = Some(tm[x].tick - tm[c].tick + 1);
        r.resume_ms = Some(tm[x].wake_ns.saturating_sub(res) as f64 * 1e-6);
        r.resumed_controller_pid = Some(tm[x].cmd_pid);
        let after = tm[x..]
            .iter()
            .filter(|r| r.source == CommandSource::Fresh)
            .count();
        r.fresh_commands_after_resume = Some(after as u64);
    }
    if f.spec.kind == FaultKind::RestartController {
        r.restarted_pid = f.new_pid;
    }
    r
}

/// Plant killed: the last controller must declare it lost within the timeout + 2 periods and
/// send nothing after. The periods the host did not run the controller in (its self-observed
/// stalls between the signal and the detection) are the host's: a controller kept off its CPU
/// can neither receive nor miss a state. They are reported and not counted against the limit.
fn plant_kill(d: &RunData, f: &InjectedFault) -> (PlantKillOutcome, bool) {
    let t_ns = d.period_ns;
    let inj = f.inject_ns.unwrap_or(u64::MAX);
    let stats = d.flights.last().and_then(|fl| fl.stats.as_ref());
    let lost = stats.and_then(|s| s.plant_lost.iter().find(|x| x.detected_ns >= inj));
    let mut o = PlantKillOutcome {
        signal: "SIGKILL".into(),
        detected_by_controller: false,
        reaction_ticks: None,
        controller_stalled_ms: None,
        reaction_ms: None,
        reaction_limit_ticks: None,
        periods_since_last_state: None,
        stopped_commanding: None,
        commands_after_detection: None,
        controller_exit: None,
    };
    let (Some(s), Some(l)) = (stats, lost) else {
        return (o, false);
    };
    let det = l.detected_ns;
    let periods = |ns: u64| (ns as f64 / t_ns as f64).ceil() as u64;
    let ticks = periods(det - inj);
    let stalled = overlap_ns(&s.stall_windows_ns, inj, det);
    let limit = d.plant_timeout_ticks as u64 + 2;
    let stopped = s.last_command_tx_ns < det;
    o.detected_by_controller = true;
    o.reaction_ticks = Some(ticks);
    o.controller_stalled_ms = Some(stalled as f64 * 1e-6);
    o.reaction_ms = Some((det - inj) as f64 * 1e-6);
    o.reaction_limit_ticks = Some(limit);
    o.periods_since_last_state = Some((det - l.last_rx_ns) as f64 / t_ns as f64);
    o.stopped_commanding = Some(stopped);
    o.commands_after_detection = Some(if stopped { 0 } else { 1 });
    o.controller_exit = Some(s.exit_reason);
    (o, periods(det - inj - stalled) <= limit && stopped)
}

/// How much of `[from, to]` the windows cover (overlapping windows counted once).
fn overlap_ns(windows: &[[u64; 2]], from: u64, to: u64) -> u64 {
    let mut w: Vec<(u64, u64)> = windows
        .iter()
        .map(|&[a, b]| (a.max(from), b.min(to)))
        .filter(|(a, b)| a < b)
        .collect();
    w.sort_unstable();
    let (mut covered, mut reach) = (0, from);
    for (a, b) in w {
        let a = a.max(reach);
        if b > a {
            covered += b - a;
            reach = b;
        }
    }
    covered
}

/// Both killed: the run ends; what is left is cleaned by the next start.
fn kill_all(d: &RunData) -> KillAllOutcome {
    let left = d.stale_after_kill.clone().unwrap_or_default();
    KillAllOutcome {
        signal: "SIGKILL (plant and controller)".into(),
        stale_nodes_left: left.len(),
        stale_nodes: left,
        note: "run ended by the fault; the next start with this prefix cleans up".into(),
    }
}

/// One corrupted state: the controller must reject it with the right reason, and the next tick
/// must fly nothing computed from it: the safe command for the rejection in time, and when the
/// rejection came too late the plant's rule for a missing answer (the last valid command, from
/// the state before, held for `--hold-ticks`, or the safe command).
fn corrupt_state(d: &RunData, c: Corruption, late: &[LateCommand]) -> (CorruptStateOutcome, bool) {
    let tick = d
        .plant_stats
        .as_ref()
        .and_then(|s| s.corruptions.iter().find(|x| x.kind == c))
        .map(|x| x.tick);
    let want = match c {
        Corruption::OutOfRange => health::STATE_OUT_OF_RANGE,
        Corruption::Nan | Corruption::Inf => health::STATE_NONFINITE,
    };
    // The controller's verdict on the bad state: from its statistics, or from its answer as the
    // plant received it (in time or late).
    let from_stats = d
        .flights
        .iter()
        .filter_map(|f| f.stats.as_ref())
        .flat_map(|s| s.rejected_states.iter())
        .find(|x| Some(x.seq) == tick)
        .map(|x| x.flags);
    let next = tick.and_then(|t| d.timing.iter().find(|r| r.tick == t + 1));
    let from_answer = next
        .filter(|r| r.source == CommandSource::SafeInvalid)
        .map(|r| r.health)
        .or_else(|| {
            late.iter()
                .find(|l| Some(l.seq_echo) == tick)
                .map(|l| l.health)
        });
    let flags = from_stats.or(from_answer).unwrap_or(0);
    let rejected = flags & health::COMMAND_INVALID != 0 && flags & want != 0;
    let mut o = CorruptStateOutcome {
        tick,
        rejected_by_controller: rejected,
        health_flags: health_names(flags).iter().map(|s| s.to_string()).collect(),
        safe_command_tick: None,
        applied: None,
        answer_in_time: None,
        reaction_ticks: None,
    };
    let Some(r) = next else {
        return (o, false);
    };
    // In time, the answer withholds its command (SafeInvalid); if the answer missed the deadline
    // the plant held the last valid command (Hold) or applied the safe one (SafeMissing). Either
    // way nothing computed from the bad state flew.
    let good = matches!(
        r.source,
        CommandSource::SafeInvalid | CommandSource::SafeMissing | CommandSource::Hold
    );
    o.safe_command_tick = Some(r.tick);
    o.applied = Some(format!("{:?}", r.source));
    o.answer_in_time = Some(r.source == CommandSource::SafeInvalid);
    o.reaction_ticks = good.then_some(1);
    (o, good && rejected)
}

/// The names of the health bits set in `flags`.
pub fn health_names(flags: u32) -> Vec<&'static str> {
    let table = [
        (health::COMMAND_INVALID, "COMMAND_INVALID"),
        (health::STATE_NONFINITE, "STATE_NONFINITE"),
        (health::STATE_OUT_OF_RANGE, "STATE_OUT_OF_RANGE"),
        (health::LAW_ERROR, "LAW_ERROR"),
        (health::COMMAND_NONFINITE, "COMMAND_NONFINITE"),
        (health::LAW_FALLBACK, "LAW_FALLBACK"),
        (health::COMPUTE_OVER_BUDGET, "COMPUTE_OVER_BUDGET"),
        (health::SKIPPED_STALE_STATES, "SKIPPED_STALE_STATES"),
        (health::ARMING_ACK, "ARMING_ACK"),
    ];
    table
        .iter()
        .filter(|(b, _)| flags & b != 0)
        .map(|(_, n)| *n)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::overlap_ns;

    /// Windows are clipped to the span and counted once where they overlap.
    #[test]
    fn stalls_cover_the_union_of_their_windows_within_the_span() {
        assert_eq!(overlap_ns(&[], 10, 20), 0);
        assert_eq!(overlap_ns(&[[0, 12], [15, 30]], 10, 20), 2 + 5);
        assert_eq!(overlap_ns(&[[11, 18], [12, 14], [16, 19]], 10, 20), 8);
        assert_eq!(overlap_ns(&[[0, 5], [25, 30]], 10, 20), 0);
    }
}
