//! The plant side of a processor-in-the-loop run, as the session sees it: a state per tick,
//! and one step per tick with what the image answered. [`SimPlant`] is the standalone
//! harness's: the plant-sim plant of a scenario in this process, with `sms-plant`'s rule for
//! answers that do not come (shm-bridge/README.md, "Timing loop": hold the last valid command
//! for `hold_ticks` ticks, then the safe command; a withheld command is the safe command at
//! once). The rig's relay (`sms-hil --flight`) puts `sms-plant` itself behind the same trait.

use crate::{SMS20_DOF, SMS20_STATES};
use nalgebra::SVector;
use plant_sim::integrate::State;
use plant_sim::plant::Plant as SimDynamics;
use serde::Serialize;

/// What arrived for the plant's current tick: the image's answer to the previous state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Answer {
    /// A valid command, in time.
    Command([f64; SMS20_DOF]),
    /// The image answered but withheld the command (a state it refused, the link lost): the
    /// safe command.
    Withheld,
    /// No answer in time.
    Missing,
}

/// What the plant applied over a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Applied {
    Command,
    /// The last valid command, held (a missing answer).
    Held,
    /// The safe command (zero force).
    Safe,
}

/// The state of one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    pub tick: u64,
    pub t: f64,
    pub x: [f64; SMS20_STATES],
}

/// A plant the session closes the loop with.
pub trait Plant {
    /// The current tick's state.
    fn state(&self) -> PlantState;
    /// Advance one tick with `answer` held over it (zero-order hold); what was applied.
    fn advance(&mut self, answer: Answer) -> Result<Applied, String>;
}

/// The hold rule of `sms-plant`, on its own.
#[derive(Clone, Copy, Debug)]
pub struct HoldRule {
    pub hold_ticks: u32,
    last: Option<[f64; SMS20_DOF]>,
    held: u32,
}

impl HoldRule {
    pub fn new(hold_ticks: u32) -> Self {
        HoldRule {
            hold_ticks,
            last: None,
            held: 0,
        }
    }

    /// The command to apply for `answer`, and what it is (`sms-plant`'s `accept` and
    /// `on_missing`: a withheld answer restarts the count of missing ones).
    pub fn apply(&mut self, answer: Answer) -> ([f64; SMS20_DOF], Applied) {
        match answer {
            Answer::Command(u) => {
                self.last = Some(u);
                self.held = 0;
                (u, Applied::Command)
            }
            Answer::Withheld => {
                self.held = 0;
                ([0.0; SMS20_DOF], Applied::Safe)
            }
            Answer::Missing => {
                self.held = self.held.saturating_add(1);
                match self.last {
                    Some(u) if self.held <= self.hold_ticks => (u, Applied::Held),
                    _ => ([0.0; SMS20_DOF], Applied::Safe),
                }
            }
        }
    }
}

/// One row of the trajectory: the tick's state and the command applied over it.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub t: f64,
    pub x: [f64; SMS20_STATES],
    pub u: [f64; SMS20_DOF],
    pub applied: Applied,
}

/// The plant-sim plant of a scenario in this process, at `dt` per tick.
pub struct SimPlant {
    dynamics: SimDynamics<SMS20_DOF>,
    x: State<SMS20_DOF>,
    tick: u64,
    dt: f64,
    hold: HoldRule,
    pub trajectory: Vec<Row>,
}

impl SimPlant {
    pub fn new(
        dynamics: SimDynamics<SMS20_DOF>,
        x0: State<SMS20_DOF>,
        hold_ticks: u32,
    ) -> SimPlant {
        let dt = dynamics.period();
        SimPlant {
            dynamics,
            x: x0,
            tick: 0,
            dt,
            hold: HoldRule::new(hold_ticks),
            trajectory: Vec::new(),
        }
    }
}

/// x = [q; qd] as an array.
pub fn stacked(x: &State<SMS20_DOF>) -> [f64; SMS20_STATES] {
    let mut a = [0.0; SMS20_STATES];
    a[..SMS20_DOF].copy_from_slice(x.q.as_slice());
    a[SMS20_DOF..].copy_from_slice(x.qd.as_slice());
    a
}

impl Plant for SimPlant {
    fn state(&self) -> PlantState {
        PlantState {
            tick: self.tick,
            t: self.tick as f64 * self.dt,
            x: stacked(&self.x),
        }
    }

    fn advance(&mut self, answer: Answer) -> Result<Applied, String> {
        let (u, applied) = self.hold.apply(answer);
        let s = self.state();
        self.trajectory.push(Row {
            t: s.t,
            x: s.x,
            u,
            applied,
        });
        self.x = self
            .dynamics
            .step(&self.x, &SVector::from(u), self.dt)
            .map_err(|e| format!("plant at tick {}: {e}", self.tick))?;
        self.tick += 1;
        Ok(applied)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bridge's rule: a valid command is applied; missing answers hold it `hold_ticks`
    /// times, then the safe command until the next valid one; a withheld one is safe at once.
    #[test]
    fn hold_then_safe() {
        let mut h = HoldRule::new(3);
        let u = [1.5; SMS20_DOF];
        assert_eq!(h.apply(Answer::Missing).1, Applied::Safe);
        assert_eq!(h.apply(Answer::Command(u)), (u, Applied::Command));
        for _ in 0..3 {
            assert_eq!(h.apply(Answer::Missing), (u, Applied::Held));
        }
        assert_eq!(h.apply(Answer::Missing), ([0.0; SMS20_DOF], Applied::Safe));
        assert_eq!(h.apply(Answer::Missing).1, Applied::Safe);
        assert_eq!(h.apply(Answer::Command(u)).1, Applied::Command);
        // A withheld answer is the safe command; the count of missing ones starts again, and
        // the last valid command is held after it.
        assert_eq!(h.apply(Answer::Withheld).1, Applied::Safe);
        assert_eq!(h.apply(Answer::Missing), (u, Applied::Held));
    }
}
