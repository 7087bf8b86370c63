//! `timing.csv`: one row per plant tick, written by `sms-plant` after its run and read back by
//! `sms-hil`'s report. Absent values are `-1` in the signed columns.

use super::error::{RecordError, RowReader};
use super::CommandSource;
use std::fmt::Write as _;
use std::path::Path;

const HEADER: &str = "tick,sched_ns,wake_ns,pub_ns,source,cmd_pid,rt_ns,rt_exact,compute_ns,compute_cpu_ns,flight_rx_delay_ns,health,late_drained,skipped_periods";

/// One row of timing.csv.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingRow {
    /// Tick number.
    pub tick: u64,
    /// Scheduled wake-up.
    pub sched_ns: u64,
    /// Actual wake-up.
    pub wake_ns: u64,
    /// State publish time.
    pub pub_ns: u64,
    /// Source of the command applied at this tick (the step from k-1 to k).
    pub source: CommandSource,
    /// Controller pid of the applied command (0: none).
    pub cmd_pid: u64,
    /// Round trip of the applied command (ns, -1: none); see `rt_exact`.
    pub rt_ns: i64,
    /// The answer was observed while polling right after the publish (round trip = observed -
    /// published); otherwise round trip = controller send time - published.
    pub rt_exact: bool,
    /// Compute time reported with the applied command (ns, -1: none).
    pub compute_ns: i64,
    /// Controller thread CPU time over the same span (ns, -1: none).
    pub compute_cpu_ns: i64,
    /// Controller receive time - state publish time (ns, -1: none).
    pub flight_rx_delay_ns: i64,
    /// Health flags of the applied command.
    pub health: u32,
    /// Late answers drained at this tick.
    pub late_drained: u32,
    /// Whole periods skipped because this wake-up was more than a period late.
    pub skipped_periods: u32,
}

impl TimingRow {
    /// A tick woken at `wake_ns` whose command is not known yet (the last tick's `Final`).
    pub fn woken(tick: u64, sched_ns: u64, wake_ns: u64, skipped_periods: u32) -> TimingRow {
        TimingRow {
            tick,
            sched_ns,
            wake_ns,
            pub_ns: 0,
            source: CommandSource::Final,
            cmd_pid: 0,
            rt_ns: -1,
            rt_exact: false,
            compute_ns: -1,
            compute_cpu_ns: -1,
            flight_rx_delay_ns: -1,
            health: 0,
            late_drained: 0,
            skipped_periods,
        }
    }
}

/// Writes timing.csv.
pub fn write_timing_csv(path: &Path, rows: &[TimingRow]) -> Result<(), RecordError> {
    let mut s = String::with_capacity(rows.len() * 120 + 200);
    s.push_str(HEADER);
    s.push('\n');
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.tick,
            r.sched_ns,
            r.wake_ns,
            r.pub_ns,
            r.source as u8,
            r.cmd_pid,
            r.rt_ns,
            r.rt_exact as u8,
            r.compute_ns,
            r.compute_cpu_ns,
            r.flight_rx_delay_ns,
            r.health,
            r.late_drained,
            r.skipped_periods
        );
    }
    std::fs::write(path, s).map_err(|e| RecordError::io(path, e))
}

/// Reads timing.csv; an error names the line and the column.
pub fn read_timing_csv(path: &Path) -> Result<Vec<TimingRow>, RecordError> {
    let text = std::fs::read_to_string(path).map_err(|e| RecordError::io(path, e))?;
    let header: Vec<String> = HEADER.split(',').map(str::to_string).collect();
    let mut rows = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        let f = RowReader::new(path, n + 1, &header, line)?;
        rows.push(TimingRow {
            tick: f.parse(0)?,
            sched_ns: f.parse(1)?,
            wake_ns: f.parse(2)?,
            pub_ns: f.parse(3)?,
            source: f.source(4)?,
            cmd_pid: f.parse(5)?,
            rt_ns: f.parse(6)?,
            rt_exact: f.parse::<u8>(7)? != 0,
            compute_ns: f.parse(8)?,
            compute_cpu_ns: f.parse(9)?,
            flight_rx_delay_ns: f.parse(10)?,
            health: f.parse(11)?,
            late_drained: f.parse(12)?,
            skipped_periods: f.parse(13)?,
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timing_rows_round_trip_through_the_file() {
        let mut a = TimingRow::woken(7, 1_000, 1_250, 0);
        a.pub_ns = 1_300;
        a.source = CommandSource::Fresh;
        a.cmd_pid = 4242;
        a.rt_ns = 180_000;
        a.rt_exact = true;
        a.compute_ns = 90_000;
        a.compute_cpu_ns = 88_000;
        a.flight_rx_delay_ns = 3_000;
        a.health = 1 << 17;
        let mut b = TimingRow::woken(8, 2_000, 4_100, 2);
        b.source = CommandSource::SafeMissing;
        b.late_drained = 1;
        let dir = std::env::temp_dir().join(format!("shm-bridge-timing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("timing.csv");
        write_timing_csv(&path, &[a, b]).unwrap();
        assert_eq!(read_timing_csv(&path).unwrap(), vec![a, b]);
        std::fs::write(&path, format!("{HEADER}\n1,2,3\n")).unwrap();
        let e = read_timing_csv(&path).unwrap_err().to_string();
        assert!(
            e.ends_with("timing.csv:2: expected 14 fields, found 3"),
            "{e}"
        );
        std::fs::write(
            &path,
            format!("{HEADER}\n1,2,3,4,0,5,-6,1,7,8,-9,10,11,x\n"),
        )
        .unwrap();
        let e = read_timing_csv(&path).unwrap_err().to_string();
        assert!(e.contains("timing.csv:2: skipped_periods: `x`"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
