//! The simulator on a network: [`run_bridge`] drives a [`SimRobot`] at
//! 1 kHz on wall-clock time and moves its messages through a
//! [`Transport`], as the robot does: `LowCmd` in from `rt/lowcmd`,
//! `LowState` out on `rt/lowstate` every millisecond, `SportModeState` on
//! `rt/sportmodestate` every other one.
//!
//! The gamepad script's clock starts at the first command the bridge
//! receives, not at start-up: a controller that takes a few seconds to
//! start and discover the simulator then still sees every button press.
//! Until then the pad is neutral.
//!
//! The bridge also records what a hardware test would measure (base
//! velocity in the body frame, yaw rate, height, falls) at 50 Hz on the
//! script's clock, for `sim2sim`'s table, and, when the controller stamps
//! its commands with the `tick` of the state they were computed from (in
//! `LowCmd::reserve`, `randpol deploy --stamp-commands`), the time from
//! publishing that state to receiving the command: the loop's latency
//! across both processes and the DDS hops.

use crate::gamepad_script::GamepadScript;
use crate::pacer::Pacer;
use crate::robot::{SimRobot, SimStats};
use randpol_go2_sdk::{
    LowCmd, LowState, SampleReader, SampleWriter, SportModeState, TOPIC_LOWCMD, TOPIC_LOWSTATE,
    TOPIC_SPORTMODESTATE, Transport, TransportError,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// One 50 Hz sample of the base, on the script's clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseSample {
    /// Seconds since the first command (the script's clock).
    pub t: f64,
    /// Body-frame linear velocity (m/s): forward, left, up.
    pub vel_body: [f64; 3],
    /// Yaw rate (rad/s).
    pub yaw_rate: f64,
    /// Base height above the ground (m).
    pub height: f64,
    /// The base (trunk or head) touches the ground, or it is tipped over.
    pub fallen: bool,
}

/// How long and what to record.
#[derive(Debug, Clone, Default)]
pub struct BridgeConfig {
    /// Stop this long after the first command; `None` runs until `stop`.
    pub duration_after_first_command: Option<Duration>,
    /// Stop if no command has come for this long since start-up (`None`:
    /// wait forever).
    pub first_command_timeout: Option<Duration>,
    /// The gamepad, on the clock that starts at the first command.
    pub gamepad: Option<GamepadScript>,
}

/// What a bridge run did.
#[derive(Debug, Clone, Default)]
pub struct BridgeReport {
    pub ticks: u64,
    /// 1 ms deadlines missed by more than a period (the loop ran late).
    pub overruns: u64,
    pub max_late: Duration,
    pub stats: SimStats,
    /// Received samples on `rt/lowcmd` that did not decode.
    pub undecodable: u64,
    /// Wall-clock time from start-up to the first command, if one came.
    pub first_command_after: Option<Duration>,
    /// 50 Hz base samples from the first command on.
    pub samples: Vec<BaseSample>,
    /// State published to stamped command received (µs), per command.
    pub latency_us: Vec<u32>,
    /// Extra physics steps taken to keep simulated time on the wall clock.
    pub catch_up_steps: u64,
    /// How far simulated time was behind the wall clock at the end (ms).
    pub lag_ms: u64,
}

/// Publish instants kept for the latency measurement (ms of ticks).
const STAMP_RING: usize = 4096;

/// Most physics steps one tick may take to catch up with the wall clock.
const MAX_CATCH_UP: usize = 20;

/// Records every 20 ticks (50 Hz).
const RECORD_EVERY: u64 = 20;

/// Runs `sim` on `transport` until the configured duration has passed
/// since the first command, or `stop` is set.
pub fn run_bridge<T: Transport>(
    sim: &mut SimRobot,
    transport: &T,
    cfg: &BridgeConfig,
    stop: &AtomicBool,
) -> Result<BridgeReport, TransportError> {
    let mut commands = transport.reader::<LowCmd>(TOPIC_LOWCMD)?;
    let mut states = transport.writer::<LowState>(TOPIC_LOWSTATE)?;
    let mut sport = transport.writer::<SportModeState>(TOPIC_SPORTMODESTATE)?;
    let mut cmd = LowCmd::default();
    let mut state = LowState::default();
    let mut sport_state = SportModeState::default();
    let mut report = BridgeReport::default();
    // One sample per 20 ms for the whole run, allocated up front so the
    // loop itself does not allocate.
    if let Some(d) = cfg.duration_after_first_command {
        report
            .samples
            .reserve(d.as_millis() as usize / RECORD_EVERY as usize + 2);
        report.latency_us.reserve(d.as_millis() as usize + 16);
    }
    let mut published = vec![Instant::now(); STAMP_RING];
    let started = Instant::now();
    let mut first_tick: Option<u64> = None;
    let mut pacer = Pacer::khz();
    let mut done = false;
    while !done && !stop.load(Ordering::Relaxed) {
        pacer.wait();
        let taken = commands.take_latest(&mut cmd)?;
        report.undecodable += taken.undecodable as u64;
        if taken.samples > 0 {
            let stamp = cmd.reserve as u64;
            if stamp > 0 && stamp <= sim.tick() && sim.tick() - stamp < STAMP_RING as u64 {
                let at = published[stamp as usize % STAMP_RING];
                if report.latency_us.len() < report.latency_us.capacity() {
                    report.latency_us.push(at.elapsed().as_micros() as u32);
                }
            }
            if first_tick.is_none() {
                first_tick = Some(sim.tick());
                report.first_command_after = Some(started.elapsed());
            }
            sim.apply_command(&cmd);
        }
        // Simulated time follows the wall clock, as a robot's does: when the
        // loop ran late (a busy machine), the physics catches up by several
        // 1 ms steps before the next state goes out, so the controller's
        // wall-clock timing (its policy period, its watchdog) meets the
        // physics it was trained on. Beyond MAX_CATCH_UP steps per tick
        // the simulation slows down instead, and the lag is reported.
        let due = started.elapsed().as_millis() as u64 + 1;
        // With a physics step longer than 1 ms, the ticks in between publish
        // the same state again (as unitree_mujoco's 1 kHz bridge does over
        // its 2 ms physics).
        for step in 0..MAX_CATCH_UP {
            if sim.tick() >= due {
                break;
            }
            let script_ms = first_tick.map(|t0| sim.tick() - t0);
            if let (Some(script), Some(ms)) = (&cfg.gamepad, script_ms) {
                sim.set_gamepad(script.gamepad_at_ms(ms));
            }
            sim.step();
            if step > 0 {
                report.catch_up_steps += 1;
            }
            match script_ms {
                Some(ms) => {
                    if ms.is_multiple_of(RECORD_EVERY) {
                        report.samples.push(BaseSample {
                            t: ms as f64 / 1000.0,
                            vel_body: sim.base_lin_vel_body(),
                            yaw_rate: sim.yaw_rate(),
                            height: sim.base_position()[2],
                            fallen: sim.fallen(),
                        });
                    }
                    if cfg
                        .duration_after_first_command
                        .is_some_and(|d| ms >= d.as_millis() as u64)
                    {
                        done = true;
                        break;
                    }
                }
                None => {
                    if cfg
                        .first_command_timeout
                        .is_some_and(|d| started.elapsed() >= d)
                    {
                        done = true;
                        break;
                    }
                }
            }
        }
        report.lag_ms = due.saturating_sub(sim.tick());
        sim.write_state(&mut state);
        states.write(&state)?;
        published[state.tick as usize % STAMP_RING] = Instant::now();
        if sim.tick().is_multiple_of(2) {
            sim.write_sport_state(&mut sport_state);
            sport.write(&sport_state)?;
        }
    }
    report.ticks = pacer.ticks();
    report.overruns = pacer.overruns();
    report.max_late = pacer.max_late();
    report.stats = sim.stats();
    Ok(report)
}
