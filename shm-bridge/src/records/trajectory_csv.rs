//! `trajectory.csv`: one row per state, written by `sms-plant` (the bridge run) and by
//! `sms-hil` (the in-process reference runs), read back by the report and the tests.
//!
//! Tick semantics: state `x_k` at `t_k = k dt`; the command `u_k` on its row is the one held
//! over `[t_k, t_{k+1})`. A run of `ticks` steps has `ticks + 1` rows, the last one `Final`.

use super::error::{RecordError, RowReader};
use crate::messages::DOF;
use std::fmt::Write as _;
use std::path::Path;

/// Where the command applied over a step came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum CommandSource {
    /// The controller's answer to the previous state, in time and valid.
    Fresh = 0,
    /// No answer in time; the last valid command was held (`--hold-ticks`).
    Hold = 1,
    /// No answer in time; the safe command was applied.
    SafeMissing = 2,
    /// The answer withheld its command (rejected state, law error); the safe command was applied.
    SafeInvalid = 3,
    /// No command applied after this state (last state of the run).
    Final = 4,
}

impl CommandSource {
    /// From the numeric code in the trajectory and timing files.
    pub fn from_code(c: u8) -> Option<CommandSource> {
        Some(match c {
            0 => CommandSource::Fresh,
            1 => CommandSource::Hold,
            2 => CommandSource::SafeMissing,
            3 => CommandSource::SafeInvalid,
            4 => CommandSource::Final,
            _ => return None,
        })
    }
}

/// One state of a trajectory and the command held after it.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryRow {
    /// Simulated time, `k as f64 * dt`.
    pub t: f64,
    /// Positions.
    pub q: [f64; DOF],
    /// Velocities.
    pub qd: [f64; DOF],
    /// Command applied over the following step (zeros on the last row).
    pub u: [f64; DOF],
    /// Where `u` came from.
    pub source: CommandSource,
    /// Health flags of the controller step that produced `u` (0 if none).
    pub health: u32,
}

/// The column names: `t, q0.., qd0.., u0.., source, health`.
fn header() -> Vec<String> {
    let mut h = vec!["t".to_string()];
    for p in ["q", "qd", "u"] {
        h.extend((0..DOF).map(|i| format!("{p}{i}")));
    }
    h.push("source".into());
    h.push("health".into());
    h
}

/// Writes a trajectory as CSV. Numbers are written in Rust's shortest round-trip form, so
/// reading the file back gives the same bits.
pub fn write_trajectory_csv(path: &Path, rows: &[TrajectoryRow]) -> Result<(), RecordError> {
    let mut s = String::with_capacity(rows.len() * 1300 + 1000);
    s.push_str(&header().join(","));
    s.push('\n');
    for r in rows {
        let _ = write!(s, "{:?}", r.t);
        for v in r.q.iter().chain(r.qd.iter()).chain(r.u.iter()) {
            let _ = write!(s, ",{v:?}");
        }
        let _ = writeln!(s, ",{},{}", r.source as u8, r.health);
    }
    std::fs::write(path, s).map_err(|e| RecordError::io(path, e))
}

/// Reads a file written by [`write_trajectory_csv`]; an error names the line and the column.
pub fn read_trajectory_csv(path: &Path) -> Result<Vec<TrajectoryRow>, RecordError> {
    let text = std::fs::read_to_string(path).map_err(|e| RecordError::io(path, e))?;
    let header = header();
    let mut rows = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        let f = RowReader::new(path, n + 1, &header, line)?;
        let mut q = [0.0; DOF];
        let mut qd = [0.0; DOF];
        let mut u = [0.0; DOF];
        for i in 0..DOF {
            q[i] = f.parse(1 + i)?;
            qd[i] = f.parse(1 + DOF + i)?;
            u[i] = f.parse(1 + 2 * DOF + i)?;
        }
        rows.push(TrajectoryRow {
            t: f.parse(0)?,
            q,
            qd,
            u,
            source: f.source(1 + 3 * DOF)?,
            health: f.parse(2 + 3 * DOF)?,
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Awkward numbers (thirds, a negative zero, a subnormal, the largest finite) come back
    /// with the same bits; a row cut short, a bad number and an unknown source are errors that
    /// name the line and the column.
    #[test]
    fn trajectory_rows_round_trip_bit_for_bit_and_bad_rows_are_named() {
        let awkward = [1.0 / 3.0, -0.0, 5e-324, f64::MAX, -2.5e-17, 0.1];
        let row = |k: usize, source| TrajectoryRow {
            t: k as f64 * 1e-3,
            q: std::array::from_fn(|i| awkward[(i + k) % 6]),
            qd: std::array::from_fn(|i| -awkward[(i + 2 * k) % 6] * i as f64),
            u: std::array::from_fn(|i| awkward[(3 * i + k) % 6] / 7.0),
            source,
            health: (1 << 17) | k as u32,
        };
        let rows = vec![
            row(0, CommandSource::Fresh),
            row(1, CommandSource::Hold),
            row(2, CommandSource::SafeInvalid),
            row(3, CommandSource::Final),
        ];
        let dir = super::super::tests::scratch("trajectory");
        let path = dir.join("trajectory.csv");
        write_trajectory_csv(&path, &rows).unwrap();
        let back = read_trajectory_csv(&path).unwrap();
        assert_eq!(back.len(), rows.len());
        for (a, b) in back.iter().zip(&rows) {
            let bits = |r: &TrajectoryRow| -> Vec<u64> {
                let mut v = vec![r.t.to_bits()];
                v.extend(r.q.iter().chain(&r.qd).chain(&r.u).map(|x| x.to_bits()));
                v
            };
            assert_eq!(bits(a), bits(b));
            assert_eq!((a.source, a.health), (b.source, b.health));
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let header_line = text.lines().next().unwrap();
        let good = text.lines().nth(1).unwrap();
        let mut bad_number: Vec<&str> = good.split(',').collect();
        bad_number[3] = "0.5x";
        let mut bad_source: Vec<&str> = good.split(',').collect();
        bad_source[1 + 3 * DOF] = "9";
        for (line, want) in [
            (
                "1,2,3".to_string(),
                "trajectory.csv:2: expected 63 fields, found 3",
            ),
            (
                bad_number.join(","),
                "trajectory.csv:2: q2: `0.5x`: invalid float literal",
            ),
            (
                bad_source.join(","),
                "trajectory.csv:2: source: unknown command source code `9`",
            ),
        ] {
            std::fs::write(&path, format!("{header_line}\n{line}\n")).unwrap();
            let e = read_trajectory_csv(&path).unwrap_err().to_string();
            assert!(e.ends_with(want), "{e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
