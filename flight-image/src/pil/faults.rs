//! The faults a processor-in-the-loop run injects (`--fault KIND@T[:D]`, T and D in s of plant
//! time), each at its tick:
//!
//! | fault | what the host does | what the image must do |
//! |---|---|---|
//! | `link-lost@T:D` | delivers nothing either way for D s (what the image sends is recorded, not delivered) | the safe command after its timeout, every tick until states come back; then answer again |
//! | `corrupt-state@T:N` | flips one bit of each of N state frames | refuse each by its CRC, count it, answer nothing |
//! | `corrupt-command@T:N` | flips one bit of each of N command frames before decoding them | (the host's decoder refuses and counts them) |
//! | `reset@T` | asks the image to reset at that state (`inject::RESET`) | boot, be armed again, rejoin |
//! | `fail-gain@T:D` | marks D s of states `inject::FAIL_GAIN_SOLVE` | fail those solves: hold the gain, then the LQR fallback |
//! | `nan-state@T` | a NaN in entry 7 of the state | the safe command, the entry in the health |
//! | `range-state@T` | entry 3 at twice `--q-limit` | the safe command, the entry in the check |

use crate::link::inject;
use serde::Serialize;

/// The state entry a `nan-state` fault spoils, and the one a `range-state` fault puts out of
/// range.
pub const NAN_ENTRY: usize = 7;
pub const RANGE_ENTRY: usize = 3;

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum FaultKind {
    LinkLost { ticks: u64 },
    CorruptState { frames: u64 },
    CorruptCommand { frames: u64 },
    Reset,
    FailGain { ticks: u64 },
    NanState,
    RangeState,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fault {
    pub spec: String,
    pub at_tick: u64,
    #[serde(flatten)]
    pub kind: FaultKind,
}

impl Fault {
    /// `KIND@T[:D]` at `rate_hz` ticks per s.
    pub fn parse(spec: &str, rate_hz: f64) -> Result<Fault, String> {
        let bad = |why: &str| format!("--fault {spec:?}: {why} (KIND@T[:D], T and D in s)");
        let (kind, when) = spec.split_once('@').ok_or_else(|| bad("no @"))?;
        let (t, d) = match when.split_once(':') {
            Some((t, d)) => (t, Some(d)),
            None => (when, None),
        };
        let secs = |v: &str| -> Result<f64, String> {
            let x: f64 = v
                .parse()
                .map_err(|_| bad(&format!("{v:?} is not a number")))?;
            if x.is_finite() && x >= 0.0 {
                Ok(x)
            } else {
                Err(bad(&format!("{v} is not a time >= 0")))
            }
        };
        let ticks = |v: f64| (v * rate_hz).round() as u64;
        let need = |d: Option<&'_ str>| -> Result<String, String> {
            d.map(String::from).ok_or_else(|| bad("needs :D"))
        };
        let at_tick = ticks(secs(t)?);
        let kind = match kind {
            "link-lost" => FaultKind::LinkLost {
                ticks: ticks(secs(&need(d)?)?).max(1),
            },
            "corrupt-state" => FaultKind::CorruptState {
                frames: need(d)?.parse().map_err(|_| bad("N frames"))?,
            },
            "corrupt-command" => FaultKind::CorruptCommand {
                frames: need(d)?.parse().map_err(|_| bad("N frames"))?,
            },
            "reset" => FaultKind::Reset,
            "fail-gain" => FaultKind::FailGain {
                ticks: ticks(secs(&need(d)?)?).max(1),
            },
            "nan-state" => FaultKind::NanState,
            "range-state" => FaultKind::RangeState,
            _ => return Err(bad(&format!("unknown fault {kind:?}"))),
        };
        Ok(Fault {
            spec: spec.to_string(),
            at_tick,
            kind,
        })
    }

    fn covers(&self, tick: u64, len: u64) -> bool {
        tick >= self.at_tick && tick < self.at_tick + len
    }
}

/// What the host does to the state frame of a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RxFault {
    None,
    /// Not delivered (the link is down).
    Cut,
    /// This bit of the frame flipped.
    Corrupt(usize),
    /// Entry 7 NaN.
    Nan,
    /// Entry 3 out of range.
    Range,
    /// `inject::*` bits set in the state.
    Inject(u32),
}

/// What the host does to the image's frames of a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TxFault {
    None,
    Cut,
    Corrupt(usize),
}

/// The run's faults.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FaultPlan {
    pub faults: Vec<Fault>,
}

/// A bit in a frame of `len` bytes, different for each of a fault's frames (in the payload or
/// the CRC: a header bit also fails the frame, but by its sync word or length).
fn bit(n: u64, len: usize) -> usize {
    let payload_bits = (len - crate::link::HEADER) * 8;
    crate::link::HEADER * 8 + ((n as usize * 977 + 131) % payload_bits)
}

impl FaultPlan {
    /// The host's action on the state frame of `tick` (`frame_len`: its length).
    pub fn rx(&self, tick: u64, frame_len: usize) -> RxFault {
        let mut inject_bits = 0;
        for f in &self.faults {
            match f.kind {
                FaultKind::LinkLost { ticks } if f.covers(tick, ticks) => return RxFault::Cut,
                FaultKind::CorruptState { frames } if f.covers(tick, frames) => {
                    return RxFault::Corrupt(bit(tick - f.at_tick, frame_len))
                }
                FaultKind::NanState if tick == f.at_tick => return RxFault::Nan,
                FaultKind::RangeState if tick == f.at_tick => return RxFault::Range,
                FaultKind::Reset if tick == f.at_tick => inject_bits |= inject::RESET,
                FaultKind::FailGain { ticks } if f.covers(tick, ticks) => {
                    inject_bits |= inject::FAIL_GAIN_SOLVE
                }
                _ => {}
            }
        }
        if inject_bits != 0 {
            RxFault::Inject(inject_bits)
        } else {
            RxFault::None
        }
    }

    /// The host's action on the image's frames answering the state of `tick`.
    pub fn tx(&self, tick: u64, frame_len: usize) -> TxFault {
        for f in &self.faults {
            match f.kind {
                FaultKind::LinkLost { ticks } if f.covers(tick, ticks) => return TxFault::Cut,
                FaultKind::CorruptCommand { frames } if f.covers(tick, frames) => {
                    return TxFault::Corrupt(bit(tick - f.at_tick, frame_len))
                }
                _ => {}
            }
        }
        TxFault::None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_to_their_ticks() {
        let f = Fault::parse("link-lost@2.5:0.1", 1000.0).unwrap();
        assert_eq!(
            (f.at_tick, f.kind),
            (2500, FaultKind::LinkLost { ticks: 100 })
        );
        let f = Fault::parse("corrupt-state@1:3", 1000.0).unwrap();
        assert_eq!(f.kind, FaultKind::CorruptState { frames: 3 });
        assert_eq!(Fault::parse("reset@0.2", 500.0).unwrap().at_tick, 100);
        for bad in [
            "reset",
            "reset@x",
            "link-lost@1",
            "warp@1",
            "fail-gain@-1:2",
        ] {
            assert!(Fault::parse(bad, 1000.0).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_plan_acts_on_the_ticks_of_each_fault_only() {
        let plan = FaultPlan {
            faults: [
                "link-lost@0.010:0.002",
                "fail-gain@0.020:0.003",
                "reset@0.021",
            ]
            .iter()
            .map(|s| Fault::parse(s, 1000.0).unwrap())
            .collect(),
        };
        assert_eq!(plan.rx(9, 360), RxFault::None);
        assert_eq!(plan.rx(10, 360), RxFault::Cut);
        assert_eq!(plan.tx(11, 424), TxFault::Cut);
        assert_eq!(plan.rx(12, 360), RxFault::None);
        assert_eq!(plan.rx(20, 360), RxFault::Inject(inject::FAIL_GAIN_SOLVE));
        assert_eq!(
            plan.rx(21, 360),
            RxFault::Inject(inject::FAIL_GAIN_SOLVE | inject::RESET)
        );
        assert_eq!(plan.rx(23, 360), RxFault::None);
        // Corrupted bits lie past the header and differ from frame to frame.
        let plan = FaultPlan {
            faults: vec![Fault::parse("corrupt-state@0:3", 1000.0).unwrap()],
        };
        let bits: Vec<_> = (0..3).map(|t| plan.rx(t, 360)).collect();
        for b in &bits {
            let RxFault::Corrupt(b) = b else { panic!() };
            assert!((96..360 * 8).contains(b));
        }
        assert_ne!(bits[0], bits[1]);
    }
}
