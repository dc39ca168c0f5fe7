//! The run's CSV log at 50 Hz: what was commanded, what was measured and
//! what the policy did, for the hardware metrics (forward-velocity and
//! yaw-rate errors against the command).
//!
//! One line per period, flushed as it is written: a killed runtime loses at
//! most the line it was writing.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;
use std::time::Duration;

use randpol_go2_sdk::deploy_file::NUM_JOINTS;

use crate::command::VelocityCommand;
use crate::state_machine::Mode;

/// One log line's values; per-joint arrays in policy order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogRecord {
    /// Time since the runtime started.
    pub time: Duration,
    pub mode: Mode,
    pub command: VelocityCommand,
    /// `imu_state.gyroscope` (rad/s, body frame).
    pub gyro: [f32; 3],
    /// Gravity's direction in the body frame (-1 z upright).
    pub gravity: [f32; 3],
    pub q: [f32; NUM_JOINTS],
    pub dq: [f32; NUM_JOINTS],
    /// The policy's latest raw output (zero outside Walk).
    pub action: [f32; NUM_JOINTS],
    /// The position targets sent (rad).
    pub target: [f32; NUM_JOINTS],
}

/// Default log period: 50 Hz.
pub const LOG_PERIOD: Duration = Duration::from_millis(20);

/// Writes [`LogRecord`]s as CSV, at most one per period.
#[derive(Debug)]
pub struct CsvLog<W: Write> {
    out: W,
    period: Duration,
    next_due: Option<Duration>,
}

impl CsvLog<BufWriter<File>> {
    /// Creates (or truncates) `path`; `joint_names` (policy order) name the
    /// per-joint columns.
    pub fn create(path: impl AsRef<Path>, joint_names: &[String]) -> io::Result<Self> {
        CsvLog::new(BufWriter::new(File::create(path)?), joint_names)
    }
}

impl<W: Write> CsvLog<W> {
    /// Writes the header line to `out`.
    pub fn new(mut out: W, joint_names: &[String]) -> io::Result<Self> {
        write!(
            out,
            "t_s,mode,cmd_vx,cmd_vy,cmd_wz,gyro_x,gyro_y,gyro_z,gravity_x,gravity_y,gravity_z"
        )?;
        for prefix in ["q", "dq", "action", "target"] {
            for name in joint_names {
                write!(out, ",{prefix}_{name}")?;
            }
        }
        writeln!(out)?;
        out.flush()?;
        Ok(CsvLog {
            out,
            period: LOG_PERIOD,
            next_due: None,
        })
    }

    pub fn with_period(mut self, period: Duration) -> Self {
        self.period = period;
        self
    }

    /// Writes `record` if a period has passed since the last line written
    /// this way (the first call always writes); returns whether it did.
    /// After a gap the schedule restarts from `record.time` rather than
    /// catching up with a burst of lines.
    pub fn write_if_due(&mut self, record: &LogRecord) -> io::Result<bool> {
        if self.next_due.is_some_and(|due| record.time < due) {
            return Ok(false);
        }
        let mut next = self.next_due.unwrap_or(record.time) + self.period;
        if next <= record.time {
            next = record.time + self.period;
        }
        self.next_due = Some(next);
        self.write(record)?;
        Ok(true)
    }

    /// Writes `record` now, whatever the schedule.
    pub fn write(&mut self, r: &LogRecord) -> io::Result<()> {
        let c = r.command;
        write!(
            self.out,
            "{:.4},{},{},{},{}",
            r.time.as_secs_f64(),
            r.mode.name(),
            c.vx,
            c.vy,
            c.wz
        )?;
        for v in r.gyro.iter().chain(&r.gravity) {
            write!(self.out, ",{v}")?;
        }
        for v in r.q.iter().chain(&r.dq).chain(&r.action).chain(&r.target) {
            write!(self.out, ",{v}")?;
        }
        writeln!(self.out)?;
        self.out.flush()
    }

    pub fn into_inner(self) -> W {
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(ms: u64) -> LogRecord {
        LogRecord {
            time: Duration::from_millis(ms),
            mode: Mode::Walk,
            command: VelocityCommand {
                vx: 0.5,
                vy: 0.0,
                wz: -0.25,
            },
            gyro: [0.125, 0.0, -1.0],
            gravity: [0.0, 0.0, -1.0],
            q: std::array::from_fn(|i| i as f32),
            dq: [0.0; NUM_JOINTS],
            action: [0.5; NUM_JOINTS],
            target: [-1.5; NUM_JOINTS],
        }
    }

    fn names() -> Vec<String> {
        (0..NUM_JOINTS).map(|i| format!("j{i}")).collect()
    }

    #[test]
    fn one_line_per_20_ms_with_every_column() {
        let mut log = CsvLog::new(Vec::new(), &names()).unwrap();
        let mut written = 0;
        // A 1 kHz caller for 100 ms, then a 70 ms gap.
        for t in (0..100).chain(170..175) {
            written += log.write_if_due(&record(t)).unwrap() as usize;
        }
        let text = String::from_utf8(log.into_inner()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(written, 6);
        assert_eq!(lines.len(), 7);
        let header: Vec<&str> = lines[0].split(',').collect();
        assert_eq!(header.len(), 11 + 4 * NUM_JOINTS);
        assert_eq!(&header[..3], ["t_s", "mode", "cmd_vx"]);
        assert_eq!(header[11], "q_j0");
        assert_eq!(header[11 + 12 + 12 + 12 + 11], "target_j11");
        let times: Vec<&str> = lines[1..]
            .iter()
            .map(|l| l.split(',').next().unwrap())
            .collect();
        // Not a burst of catch-up lines after the gap.
        assert_eq!(
            times,
            ["0.0000", "0.0200", "0.0400", "0.0600", "0.0800", "0.1700"]
        );
        let row: Vec<&str> = lines[2].split(',').collect();
        assert_eq!(row.len(), header.len());
        assert_eq!(
            &row[1..8],
            ["Walk", "0.5", "0", "-0.25", "0.125", "0", "-1"]
        );
        assert_eq!((row[11], row[22]), ("0", "11"), "q in policy order");
        assert_eq!(row[row.len() - 1], "-1.5");
    }

    #[test]
    fn each_line_reaches_the_file_as_it_is_written() {
        let dir = std::env::temp_dir().join(format!("randpol-deploy-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("deploy_log.csv");
        let mut log = CsvLog::create(&path, &names()).unwrap();
        log.write_if_due(&record(0)).unwrap();
        log.write_if_due(&record(20)).unwrap();
        // Read while the log is still open: nothing waits in its buffer.
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 3);
        assert!(text.ends_with('\n'));
        drop(log);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
