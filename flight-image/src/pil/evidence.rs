//! What a processor-in-the-loop run records: one row per tick, one per gain solve, one per
//! boot of the image, and the image's own `Final` (the session fills them; `report` sums them
//! up). Times are ns of the run's virtual clock (the image's clock at its first boot).

use crate::link::{Command, Final, GainReport, Hello, LinkCounters, ReaderCounts, Ready};
use crate::pil::faults::{RxFault, TxFault};
use crate::pil::plant::Applied;
use serde::Serialize;

/// The fields of a command frame a report needs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CommandFields {
    /// The tick of the state answered.
    pub tick: u64,
    /// `check::*`, its entry; `sms20_command`'s status; the health's mode, error and entry,
    /// gain state (`SMS20_GAIN_*`) and gain age (ticks; `u64::MAX` before any gain).
    pub check: u32,
    pub check_index: i32,
    pub status: i32,
    pub mode: u32,
    pub error: u32,
    pub error_index: i32,
    pub gain_state: u32,
    pub gain_age_ticks: u64,
    /// Instructions from the interrupt to the frame's payload complete, and the previous
    /// command's from its interrupt to its last byte sent.
    pub instructions_to_seal: u32,
    pub previous_instructions: u32,
    pub link: LinkFields,
    pub max_abs_u: f64,
}

impl From<&Command> for CommandFields {
    fn from(c: &Command) -> Self {
        CommandFields {
            tick: c.tick,
            check: c.check,
            check_index: c.check_index,
            status: c.status,
            mode: c.health.mode,
            error: c.health.error,
            error_index: c.health.error_index,
            gain_state: c.health.gain_state,
            gain_age_ticks: c.health.gain_age_ticks,
            instructions_to_seal: c.instructions_to_seal,
            previous_instructions: c.previous_instructions,
            link: LinkFields::from(&c.link),
            max_abs_u: c.u.iter().fold(0.0, |m: f64, v| m.max(v.abs())),
        }
    }
}

/// The image's link counters (`LinkCounters`), for the report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct LinkFields {
    pub frames_ok: u32,
    pub crc_errors: u32,
    pub bytes_skipped: u32,
    pub frames_missed: u32,
    pub frames_refused: u32,
    pub states_rejected: u32,
    pub ticks_without_state: u32,
    pub link_losses: u32,
}

impl From<&LinkCounters> for LinkFields {
    fn from(l: &LinkCounters) -> Self {
        LinkFields {
            frames_ok: l.frames_ok,
            crc_errors: l.crc_errors,
            bytes_skipped: l.bytes_skipped,
            frames_missed: l.frames_missed,
            frames_refused: l.frames_refused,
            states_rejected: l.states_rejected,
            ticks_without_state: l.ticks_without_state,
            link_losses: l.link_losses,
        }
    }
}

/// The host decoder's counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct DecoderFields {
    pub frames: u32,
    pub crc_errors: u32,
    pub bytes_skipped: u32,
    pub refused: u32,
}

impl From<ReaderCounts> for DecoderFields {
    fn from(c: ReaderCounts) -> Self {
        DecoderFields {
            frames: c.frames,
            crc_errors: c.crc_errors,
            bytes_skipped: c.bytes_skipped,
            refused: c.refused,
        }
    }
}

/// One tick of the plant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TickRecord {
    pub tick: u64,
    pub t: f64,
    pub rx_fault: RxFault,
    pub tx_fault: TxFault,
    /// The image's chunk of this tick: its deadline and its write, run ns (`None`: the image
    /// was booting or being armed, and read no state).
    pub deadline_ns: Option<u64>,
    pub sent_ns: Option<u64>,
    /// Sent before the next tick's deadline.
    pub on_time: Option<bool>,
    /// The command the image sent (also when the host did not deliver it: a cut link, a
    /// corrupted frame is `None`).
    pub command: Option<CommandFields>,
    /// The command reached the plant (sent, on time, not cut, decoded).
    pub delivered: bool,
    pub applied: Applied,
}

/// One gain solve of the image (its `GainReport`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SolveRecord {
    /// The solve's number since its boot's arming, and the boot.
    pub solve: u32,
    pub boot: u32,
    pub snapshot_tick: u64,
    pub status: i32,
    pub error: u32,
    /// `SMS20_CARE_*` (bit 8: the warm path fell back to the cold one) and the Newton / chord
    /// steps.
    pub care: u32,
    pub care_iterations: u32,
    pub instructions: u64,
    /// Virtual time from start to end (the command task's interrupts included), ns.
    pub duration_ns: u64,
    pub end_ns: u64,
}

impl SolveRecord {
    pub fn of(g: &GainReport, boot: u32, offset_ns: i64) -> SolveRecord {
        SolveRecord {
            solve: g.solves,
            boot,
            snapshot_tick: g.snapshot_tick,
            status: g.status,
            error: g.error,
            care: g.care,
            care_iterations: g.care_iterations,
            instructions: g.instructions,
            duration_ns: g.duration_ns,
            end_ns: (g.end_clock_ns as i64 + offset_ns) as u64,
        }
    }
}

/// One boot of the image and its arming.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BootRecord {
    pub boot: u32,
    /// The tick whose state asked for the reset that led to this boot (`None`: the first).
    pub reset_tick: Option<u64>,
    /// The plant's tick of the arming state, and the first tick the image answered after it.
    pub arm_tick: u64,
    pub first_tick: u64,
    /// Virtual time from the reset to the first tick, ns.
    pub reset_to_first_tick_ns: Option<u64>,
    pub static_bytes: u64,
    pub init_status: i32,
    pub config_error: i32,
    pub arm_status: i32,
    pub init_instructions: u64,
    /// `sms20_two_task_arm`: the LQR fallback and the first (cold) gain.
    pub arm_instructions: u64,
    pub init_stack_bytes: u64,
    pub arm_stack_bytes: u64,
}

impl BootRecord {
    pub fn of(boot: u32, hello: &Hello, ready: &Ready) -> BootRecord {
        BootRecord {
            boot,
            reset_tick: None,
            arm_tick: 0,
            first_tick: 0,
            reset_to_first_tick_ns: None,
            static_bytes: hello.static_bytes,
            init_status: ready.init_status,
            config_error: ready.config_error,
            arm_status: ready.arm_status,
            init_instructions: ready.init_instructions,
            arm_instructions: ready.arm_instructions,
            init_stack_bytes: ready.init_stack_bytes,
            arm_stack_bytes: ready.arm_stack_bytes,
        }
    }
}

/// The image's `Final`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FinalFields {
    pub thread_stack_bytes: u64,
    pub irq_stack_bytes: u64,
    pub thread_stack_painted: u64,
    pub irq_stack_painted: u64,
    pub commands: u64,
    pub last_instructions: u64,
    pub command_task_instructions: u64,
    pub instructions: u64,
    pub link: LinkFields,
}

impl From<&Final> for FinalFields {
    fn from(f: &Final) -> Self {
        FinalFields {
            thread_stack_bytes: f.thread_stack_bytes,
            irq_stack_bytes: f.irq_stack_bytes,
            thread_stack_painted: f.thread_stack_painted,
            irq_stack_painted: f.irq_stack_painted,
            commands: f.commands,
            last_instructions: f.last_instructions,
            command_task_instructions: f.command_task_instructions,
            instructions: f.instructions,
            link: LinkFields::from(&f.link),
        }
    }
}

/// Everything a run recorded.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RunRecord {
    pub ticks: Vec<TickRecord>,
    pub solves: Vec<SolveRecord>,
    pub boots: Vec<BootRecord>,
    pub final_record: Option<FinalFields>,
    pub host_decoder: DecoderFields,
}

impl RunRecord {
    /// The first tick whose deadline comes after `ns` (run clock): the first command that
    /// can use what the image finished at `ns`.
    pub fn first_tick_after(&self, ns: u64) -> Option<u64> {
        self.ticks
            .iter()
            .find(|t| t.deadline_ns.is_some_and(|d| d > ns))
            .map(|t| t.tick)
    }

    /// The gain solves of the first boot as the image flew them (the schedule of
    /// `PilScenario::schedule_reference`): `None` after a reset.
    pub fn schedule(&self) -> Option<Vec<crate::pil::scenario::Delivery>> {
        if self.boots.len() != 1 {
            return None;
        }
        // Solves that ended after the last tick (the one `Final` reports) changed nothing.
        Some(
            self.solves
                .iter()
                .filter_map(|s| {
                    Some(crate::pil::scenario::Delivery {
                        snapshot_tick: s.snapshot_tick,
                        available_tick: self.first_tick_after(s.end_ns)?,
                        published: s.status == crate::SMS20_OK,
                    })
                })
                .collect(),
        )
    }
}
