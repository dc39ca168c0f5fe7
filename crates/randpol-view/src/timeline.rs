//! The `--commands` timeline: `T:VX,VY,WZ;T:VX,VY,WZ;...`, each entry the
//! time (s) from which a command `[vx, vy, wz]` (m/s, m/s, rad/s, base
//! frame) holds, until the next entry or the end.

use std::fmt;

#[derive(Debug, Clone, PartialEq)]
pub struct TimelineError(pub String);

impl fmt::Display for TimelineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for TimelineError {}

/// Commands by start time, the first at 0 s.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandTimeline {
    entries: Vec<(f64, [f64; 3])>,
    duration_s: f64,
}

impl CommandTimeline {
    /// `duration_s` is when the script ends; it must lie after the last
    /// entry's start.
    pub fn new(entries: Vec<(f64, [f64; 3])>, duration_s: f64) -> Result<Self, TimelineError> {
        let Some(&(first, _)) = entries.first() else {
            return Err(TimelineError(
                "a command timeline needs one entry at least".into(),
            ));
        };
        if first != 0.0 {
            return Err(TimelineError(format!(
                "the first command must start at 0 s, not {first} s"
            )));
        }
        for w in entries.windows(2) {
            if w[1].0 <= w[0].0 {
                return Err(TimelineError(format!(
                    "start times must increase: {} s comes after {} s",
                    w[1].0, w[0].0
                )));
            }
        }
        for (t, c) in &entries {
            if !t.is_finite() || c.iter().any(|v| !v.is_finite()) {
                return Err(TimelineError(format!(
                    "the command at {t} s is not finite: {c:?}"
                )));
            }
        }
        let last = entries.last().map_or(0.0, |e| e.0);
        if !(duration_s.is_finite() && duration_s > last) {
            return Err(TimelineError(format!(
                "the timeline must last past its last start ({last} s), not {duration_s} s"
            )));
        }
        Ok(Self {
            entries,
            duration_s,
        })
    }

    /// Parses `T:VX,VY,WZ;...`; each command holds for `hold_last_s` after
    /// the last start, where the timeline ends.
    pub fn parse(text: &str, hold_last_s: f64) -> Result<Self, TimelineError> {
        let mut entries = Vec::new();
        for (k, item) in text.split(';').map(str::trim).enumerate() {
            if item.is_empty() {
                continue;
            }
            let bad = |why: &str| {
                TimelineError(format!(
                    "--commands entry {} ({item:?}): {why}; expected TIME:VX,VY,WZ, e.g. 0:0.5,0,0;5:1.0,0,0.5",
                    k + 1
                ))
            };
            let (t, cmd) = item.split_once(':').ok_or_else(|| bad("no ':'"))?;
            let t: f64 = t
                .trim()
                .parse()
                .map_err(|_| bad("the time is not a number"))?;
            let vals: Vec<&str> = cmd.split(',').map(str::trim).collect();
            if vals.len() != 3 {
                return Err(bad(&format!("{} command values, not 3", vals.len())));
            }
            let mut c = [0.0; 3];
            for (dst, v) in c.iter_mut().zip(&vals) {
                *dst = v
                    .parse()
                    .map_err(|_| bad(&format!("{v:?} is not a number")))?;
            }
            entries.push((t, c));
        }
        let last = entries.last().map_or(0.0, |e| e.0);
        Self::new(entries, last + hold_last_s)
    }

    /// The paper's hardware protocol: 0.25, 0.5, 0.75 and 1.0 m/s forward,
    /// then 0.5 m/s turning left and right at 0.5 rad/s, `segment_s` each.
    pub fn hardware(segment_s: f64) -> Self {
        let cmds = [
            [0.25, 0.0, 0.0],
            [0.5, 0.0, 0.0],
            [0.75, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.5, 0.0, 0.5],
            [0.5, 0.0, -0.5],
        ];
        let entries = cmds
            .iter()
            .enumerate()
            .map(|(k, &c)| (k as f64 * segment_s, c))
            .collect();
        Self::new(entries, cmds.len() as f64 * segment_s).expect("a valid built-in timeline")
    }

    /// The index of the entry in force at time `t` (s).
    pub fn segment_at(&self, t: f64) -> usize {
        self.entries
            .partition_point(|&(start, _)| start <= t)
            .saturating_sub(1)
    }

    /// The command at time `t` (s).
    pub fn command_at(&self, t: f64) -> [f64; 3] {
        self.entries[self.segment_at(t)].1
    }

    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    pub fn entries(&self) -> &[(f64, [f64; 3])] {
        &self.entries
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_looks_up() {
        let t = CommandTimeline::parse("0:0.5,0,0; 5:1.0,0,0.5", 3.0).unwrap();
        assert_eq!(t.duration_s(), 8.0);
        assert_eq!(t.command_at(0.0), [0.5, 0.0, 0.0]);
        assert_eq!(t.command_at(4.99), [0.5, 0.0, 0.0]);
        assert_eq!(t.command_at(5.0), [1.0, 0.0, 0.5]);
        assert_eq!(t.command_at(100.0), [1.0, 0.0, 0.5]);
    }

    #[test]
    fn hardware_protocol_segments() {
        let t = CommandTimeline::hardware(4.0);
        assert_eq!(t.duration_s(), 24.0);
        assert_eq!(t.command_at(13.0), [1.0, 0.0, 0.0]);
        assert_eq!(t.command_at(23.9), [0.5, 0.0, -0.5]);
    }

    #[test]
    fn malformed_timelines_say_what_is_wrong() {
        let err = |s: &str| CommandTimeline::parse(s, 1.0).unwrap_err().0;
        assert!(
            err("0:0.5,0").contains("2 command values, not 3"),
            "{}",
            err("0:0.5,0")
        );
        assert!(err("0 0.5,0,0").contains("no ':'"));
        assert!(err("x:0.5,0,0").contains("time is not a number"));
        assert!(err("0:0.5,a,0").contains("\"a\" is not a number"));
        assert!(err("1:0.5,0,0").contains("must start at 0 s"));
        assert!(err("0:0.5,0,0;3:1,0,0;2:1,0,0").contains("must increase"));
        assert!(err("").contains("one entry at least"));
        assert!(err("0:nan,0,0").contains("not finite"));
    }
}
