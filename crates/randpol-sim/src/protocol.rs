//! The hardware test, on the simulator: the gamepad presses a person makes
//! to stand the robot up, start the policy and drive it through a list of
//! velocity commands, and the table a hardware run reports (per command the
//! measured forward velocity, its mean absolute and root-mean-square error,
//! the yaw-rate error, falls).
//!
//! The presses are Unitree RL Lab's (L2+A stand, Start walk, L2+B passive)
//! and the sticks carry the command as its deploy reads them: forward
//! velocity = left stick up (`ly`), yaw rate = right stick left (`-rx`),
//! in m/s and rad/s unscaled.

use crate::bridge::BaseSample;
use crate::gamepad_script::{GamepadEvent, GamepadScript};
use randpol_go2_sdk::Buttons;
use serde::{Deserialize, Serialize};

/// One command held for a while.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// Forward velocity command (m/s).
    pub vx: f64,
    /// Yaw-rate command (rad/s).
    pub wz: f64,
    /// Start on the script's clock (s).
    pub start: f64,
    /// How long it is held (s); the first `settle` seconds are not scored.
    pub duration: f64,
}

/// The script of a test and the commands it scores.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Protocol {
    /// When L2+A is pressed (FixStand) and when Start is (Walk).
    pub stand_at: f64,
    pub walk_at: f64,
    pub segments: Vec<Segment>,
    /// Seconds at the start of each segment left out of its scores (the
    /// gait changing speed).
    pub settle: f64,
    /// When L2+B (Passive) ends the run.
    pub end_at: f64,
}

/// A button press lasts this long, as a thumb would.
const PRESS_S: f64 = 0.2;

impl Protocol {
    /// Stand (2 s through the crouch), walk, then each `(vx, wz)` for
    /// `hold` seconds, then stop and lie down.
    pub fn new(commands: &[(f64, f64)], hold: f64, settle: f64) -> Protocol {
        let stand_at = 0.5;
        let walk_at = stand_at + 3.0;
        let first = walk_at + 1.0;
        let segments: Vec<Segment> = commands
            .iter()
            .enumerate()
            .map(|(i, &(vx, wz))| Segment {
                vx,
                wz,
                start: first + i as f64 * hold,
                duration: hold,
            })
            .collect();
        let end_at = first + commands.len() as f64 * hold + 1.0;
        Protocol {
            stand_at,
            walk_at,
            segments,
            settle,
            end_at,
        }
    }

    /// The paper's hardware protocol: forward commands 0.25 to 1.0 m/s,
    /// then turning at 0.5 m/s both ways, 8 s each (3 s settling).
    pub fn hardware() -> Protocol {
        Protocol::new(
            &[
                (0.25, 0.0),
                (0.5, 0.0),
                (0.75, 0.0),
                (1.0, 0.0),
                (0.5, 0.5),
                (0.5, -0.5),
            ],
            8.0,
            3.0,
        )
    }

    /// The smoke test: 0.5 m/s for 10 s (2 s settling).
    pub fn smoke() -> Protocol {
        Protocol::new(&[(0.5, 0.0)], 10.0, 2.0)
    }

    /// Seconds of script, from the first command to the end.
    pub fn duration(&self) -> f64 {
        self.end_at + 0.5
    }

    pub fn script(&self) -> GamepadScript {
        let ms = |t: f64| (t * 1000.0).round() as u64;
        let press = |at: f64, b: Buttons| GamepadEvent {
            at_ms: ms(at),
            press: b,
            hold_ms: ms(PRESS_S),
            lx: None,
            ly: None,
            rx: None,
            ry: None,
        };
        let sticks = |at: f64, vx: f64, wz: f64| GamepadEvent {
            at_ms: ms(at),
            press: Buttons::NONE,
            hold_ms: 1,
            lx: Some(0.0),
            ly: Some(vx as f32),
            rx: Some(-wz as f32),
            ry: Some(0.0),
        };
        let mut events = vec![
            press(self.stand_at, Buttons::L2 | Buttons::A),
            press(self.walk_at, Buttons::START),
        ];
        events.extend(self.segments.iter().map(|s| sticks(s.start, s.vx, s.wz)));
        let last = self
            .segments
            .last()
            .map_or(self.walk_at, |s| s.start + s.duration);
        events.push(sticks(last, 0.0, 0.0));
        events.push(press(self.end_at, Buttons::L2 | Buttons::B));
        GamepadScript::from_events(events).expect("protocol events are in time order")
    }

    /// Scores `samples` (the bridge's 50 Hz record on the script's clock).
    pub fn evaluate(&self, samples: &[BaseSample]) -> ProtocolTable {
        let rows: Vec<SegmentScore> = self
            .segments
            .iter()
            .map(|s| {
                let from = s.start + self.settle;
                let to = s.start + s.duration;
                let window: Vec<&BaseSample> =
                    samples.iter().filter(|x| x.t >= from && x.t < to).collect();
                let n = window.len().max(1) as f64;
                let vx = window.iter().map(|x| x.vel_body[0]).sum::<f64>() / n;
                let mae = window
                    .iter()
                    .map(|x| (x.vel_body[0] - s.vx).abs())
                    .sum::<f64>()
                    / n;
                let rmse = (window
                    .iter()
                    .map(|x| (x.vel_body[0] - s.vx).powi(2))
                    .sum::<f64>()
                    / n)
                    .sqrt();
                let wz = window.iter().map(|x| x.yaw_rate).sum::<f64>() / n;
                let wz_err = window
                    .iter()
                    .map(|x| (x.yaw_rate - s.wz).abs())
                    .sum::<f64>()
                    / n;
                let fell = samples
                    .iter()
                    .any(|x| x.t >= s.start && x.t < to && x.fallen);
                SegmentScore {
                    vx_cmd: s.vx,
                    wz_cmd: s.wz,
                    samples: window.len(),
                    vx,
                    vx_mae: mae,
                    vx_rmse: rmse,
                    wz,
                    wz_mae: wz_err,
                    fell,
                }
            })
            .collect();
        // The forward-velocity summary over the straight segments, pooled
        // over their samples as a hardware log would be.
        let straight: Vec<&SegmentScore> = rows.iter().filter(|r| r.wz_cmd == 0.0).collect();
        let pooled = straight
            .iter()
            .map(|r| r.samples as f64)
            .sum::<f64>()
            .max(1.0);
        let forward_mae = straight
            .iter()
            .map(|r| r.vx_mae * r.samples as f64)
            .sum::<f64>()
            / pooled;
        let forward_rmse = (straight
            .iter()
            .map(|r| r.vx_rmse.powi(2) * r.samples as f64)
            .sum::<f64>()
            / pooled)
            .sqrt();
        // Lying on the floor before the stand-up counts as "fallen" to the
        // simulator; a fall is one after the policy has taken over.
        let falls = samples
            .iter()
            .any(|x| x.fallen && x.t >= self.walk_at && x.t <= self.end_at);
        ProtocolTable {
            rows,
            forward_mae,
            forward_rmse,
            fell: falls,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentScore {
    pub vx_cmd: f64,
    pub wz_cmd: f64,
    pub samples: usize,
    /// Mean measured forward velocity (body frame, m/s).
    pub vx: f64,
    pub vx_mae: f64,
    pub vx_rmse: f64,
    pub wz: f64,
    pub wz_mae: f64,
    /// The base touched the ground or tipped over during the segment.
    pub fell: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProtocolTable {
    pub rows: Vec<SegmentScore>,
    /// Over the straight (wz = 0) segments.
    pub forward_mae: f64,
    pub forward_rmse: f64,
    /// A fall between Start (walk) and the final L2+B.
    pub fell: bool,
}

impl ProtocolTable {
    pub fn markdown(&self, title: &str) -> String {
        let mut s = format!(
            "#### {title}\n\n| vx command (m/s) | wz command (rad/s) | measured vx (m/s) | vx MAE | vx RMSE | measured wz (rad/s) | wz MAE | fell |\n|---|---|---|---|---|---|---|---|\n"
        );
        for r in &self.rows {
            s += &format!(
                "| {:.2} | {:+.2} | {:.3} | {:.3} | {:.3} | {:+.3} | {:.3} | {} |\n",
                r.vx_cmd,
                r.wz_cmd,
                r.vx,
                r.vx_mae,
                r.vx_rmse,
                r.wz,
                r.wz_mae,
                if r.fell { "yes" } else { "no" }
            );
        }
        s += &format!(
            "\nForward commands: MAE {:.3} m/s, RMSE {:.3} m/s; falls: {}.\n",
            self.forward_mae,
            self.forward_rmse,
            if self.fell { "yes" } else { "none" }
        );
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64, vx: f64, wz: f64) -> BaseSample {
        BaseSample {
            t,
            vel_body: [vx, 0.0, 0.0],
            yaw_rate: wz,
            height: 0.3,
            fallen: false,
        }
    }

    #[test]
    fn script_presses_and_sticks() {
        let p = Protocol::new(&[(0.5, 0.0), (0.5, 0.5)], 4.0, 1.0);
        let s = p.script();
        assert!(s.gamepad_at(0.6).pressed(Buttons::L2 | Buttons::A));
        assert!(!s.gamepad_at(0.8).pressed(Buttons::A));
        assert!(s.gamepad_at(3.6).pressed(Buttons::START));
        let pad = s.gamepad_at(4.5 + 1.0);
        assert_eq!((pad.ly, pad.rx), (0.5, 0.0));
        let pad = s.gamepad_at(4.5 + 5.0);
        assert_eq!((pad.ly, pad.rx), (0.5, -0.5));
        let pad = s.gamepad_at(4.5 + 8.5);
        assert_eq!((pad.ly, pad.rx), (0.0, 0.0));
        assert!(
            s.gamepad_at(p.end_at + 0.1)
                .pressed(Buttons::L2 | Buttons::B)
        );
    }

    #[test]
    fn scores_by_hand() {
        // One segment 4.5..8.5 s, 1 s settling: scored 5.5..8.5.
        let p = Protocol::new(&[(0.5, 0.0)], 4.0, 1.0);
        let mut samples = vec![sample(5.0, 9.0, 0.0)]; // settling: ignored
        // Half the window at 0.4 m/s, half at 0.7: mean 0.55, errors 0.1
        // and 0.2, MAE 0.15, RMSE sqrt((0.01 + 0.04) / 2).
        for i in 0..150 {
            let t = 5.5 + i as f64 * 0.02;
            samples.push(sample(t, if i < 75 { 0.4 } else { 0.7 }, 0.1));
        }
        let table = p.evaluate(&samples);
        let r = &table.rows[0];
        assert_eq!(r.samples, 150);
        assert!((r.vx - 0.55).abs() < 1e-9);
        assert!((r.vx_mae - 0.15).abs() < 1e-9);
        assert!((r.vx_rmse - (0.025f64).sqrt()).abs() < 1e-9);
        assert!((r.wz_mae - 0.1).abs() < 1e-9);
        assert!(!r.fell && !table.fell);
        assert!((table.forward_mae - 0.15).abs() < 1e-9);
        let mut fallen = samples.clone();
        fallen[3].fallen = true;
        assert!(p.evaluate(&fallen).fell);
    }
}
