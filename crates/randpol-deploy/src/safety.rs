//! The safety rules. Each one ends in a state change to damping (or in a
//! dropped sample), never in a panic: a runtime that crashes leaves the
//! motors holding whatever it last sent.
//!
//! - A state whose CRC fails, or whose readings are not finite, is dropped
//!   and counted; it never reaches the observation or the timers.
//! - No valid state for [`SafetyConfig::state_timeout`] (50 ms by
//!   default, `--state-timeout-ms`): damping. Unitree RL Lab waits 1 s; at
//!   500 Hz that is 500 lost samples, while a walking policy falls within a
//!   few hundred ms of going blind. A gap that begins within
//!   [`SafetyConfig::startup_grace`] of the first valid state may last up
//!   to [`SafetyConfig::startup_state_timeout`] instead: unitree_mujoco's
//!   Python simulator stalls 20-80 ms at times while it warms up. The
//!   grace never applies in Walk: a walking policy acts on what it reads,
//!   so the 50 ms rule holds there from the first step.
//! - A body tilt past [`SafetyConfig::tilt_limit`] while standing or
//!   walking: damping (Unitree RL Lab's `bad_orientation`, 0.8 rad in the
//!   Go2 training task's termination too).
//! - A non-finite action or a failed policy call: damping.
//! - Every position target is clamped to the deploy file's joint limits.
//! - Nothing is sent before the first valid state.
//! - At start, [`lowcmd_taken`] tells whether another process already
//!   commands the robot, so the runtime can refuse to fight it.

use std::time::Duration;

use randpol_go2_sdk::deploy_file::NUM_JOINTS;
use randpol_go2_sdk::{LowCmd, LowState, SampleReader, TransportError};

/// The thresholds of the rules above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    /// Longest gap between valid states before damping.
    pub state_timeout: Duration,
    /// How long after the first valid state a gap may last up to
    /// `startup_state_timeout` (zero: no grace).
    pub startup_grace: Duration,
    /// Longest gap, during the start-up grace, before damping.
    pub startup_state_timeout: Duration,
    /// Largest body tilt (rad) from upright: damping when projected
    /// gravity's z exceeds `-cos(tilt_limit)`.
    pub tilt_limit: f64,
    /// Drop states with a wrong CRC. unitree_mujoco's Python simulator
    /// leaves the CRC at zero; only a run against it should turn this off.
    pub require_state_crc: bool,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        SafetyConfig {
            state_timeout: Duration::from_millis(50),
            startup_grace: Duration::from_millis(1000),
            // Above the Python simulator's 20-80 ms stalls, with room.
            startup_state_timeout: Duration::from_millis(250),
            tilt_limit: 0.8,
            require_state_crc: true,
        }
    }
}

impl SafetyConfig {
    /// The longest gap allowed after a valid state that came at `last`,
    /// the first one having come at `first`. A gap is judged by when it
    /// began, so one that starts inside the grace keeps the start-up bound
    /// after the grace ends.
    ///
    /// `walking`: the policy is running. The grace never applies then: a
    /// walking policy acts on the state it reads, and a quick Stand then
    /// Walk could otherwise reach Walk inside the grace.
    pub fn state_timeout_after(&self, first: Duration, last: Duration, walking: bool) -> Duration {
        if !walking && last.saturating_sub(first) < self.startup_grace {
            self.startup_state_timeout.max(self.state_timeout)
        } else {
            self.state_timeout
        }
    }

    /// Whether projected gravity's z component `gravity_z` (body frame; -1
    /// upright) means a tilt past the limit. A non-finite value counts as
    /// tilted.
    pub fn tilted(&self, gravity_z: f64) -> bool {
        gravity_z.is_nan() || gravity_z > -self.tilt_limit.cos()
    }
}

/// What a received [`LowState`] is good for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateCheck {
    Valid,
    /// The CRC does not match the rest of the message.
    BadCrc,
    /// An IMU or leg motor reading is NaN or infinite.
    NotFinite,
    /// The IMU quaternion is far from unit length (a zero quaternion from
    /// a publisher that does not fill it, or a broken sensor).
    BadQuaternion,
}

/// Checks everything the runtime reads from `state`.
pub fn check_state(state: &LowState, require_crc: bool) -> StateCheck {
    if require_crc && !state.crc_ok() {
        return StateCheck::BadCrc;
    }
    let imu = &state.imu_state;
    let legs = &state.motor_state[..NUM_JOINTS];
    let finite = imu.quaternion.iter().all(|v| v.is_finite())
        && imu.gyroscope.iter().all(|v| v.is_finite())
        && legs.iter().all(|m| m.q.is_finite() && m.dq.is_finite());
    if !finite {
        return StateCheck::NotFinite;
    }
    let norm2: f32 = imu.quaternion.iter().map(|v| v * v).sum();
    if !(0.81..=1.21).contains(&norm2) {
        return StateCheck::BadQuaternion;
    }
    StateCheck::Valid
}

/// Joint ranges in SDK motor order; clamps position targets into them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    lo: [f32; NUM_JOINTS],
    hi: [f32; NUM_JOINTS],
}

impl JointLimits {
    /// From `[lo, hi]` per SDK motor (`DeployConfig::joint_pos_limits_sdk`).
    pub fn new(sdk: &[[f64; 2]; NUM_JOINTS]) -> JointLimits {
        JointLimits {
            lo: sdk.map(|r| r[0] as f32),
            hi: sdk.map(|r| r[1] as f32),
        }
    }

    /// `q` clamped into motor `m`'s range (a NaN stays NaN; the callers
    /// never pass one).
    pub fn clamp(&self, m: usize, q: f32) -> f32 {
        q.max(self.lo[m]).min(self.hi[m])
    }
}

/// How long [`lowcmd_taken`] listens by default: Unitree RL Lab's 0.2 s.
pub const LOWCMD_LISTEN: Duration = Duration::from_millis(200);

/// Whether some other process already publishes on `rt/lowcmd`: listens on
/// `reader` for up to `listen` and reports whether anything arrived, even a
/// sample that does not decode. Call it before opening this process's own
/// writer; the listen must also cover the transport's discovery of a
/// remote writer.
pub fn lowcmd_taken<R: SampleReader<LowCmd>>(
    reader: &mut R,
    listen: Duration,
) -> Result<bool, TransportError> {
    let mut scratch = LowCmd::default();
    let taken = reader.wait_latest(&mut scratch, listen)?;
    Ok(taken.samples > 0 || taken.undecodable > 0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{LYING, state_at};
    use randpol_go2_sdk::Taken;
    use std::cell::Cell;

    /// A reader that answers every wait with `answer` and records the
    /// timeout it was given.
    struct FakeReader {
        answer: Result<Taken, TransportError>,
        asked: Cell<Option<Duration>>,
    }

    impl FakeReader {
        fn new(samples: usize, undecodable: usize) -> FakeReader {
            FakeReader {
                answer: Ok(Taken {
                    samples,
                    undecodable,
                }),
                asked: Cell::new(None),
            }
        }
    }

    impl SampleReader<LowCmd> for FakeReader {
        fn take_latest(&mut self, _: &mut LowCmd) -> Result<Taken, TransportError> {
            unreachable!("the check waits")
        }
        fn wait_latest(
            &mut self,
            _: &mut LowCmd,
            timeout: Duration,
        ) -> Result<Taken, TransportError> {
            self.asked.set(Some(timeout));
            match &self.answer {
                Ok(t) => Ok(*t),
                Err(e) => Err(TransportError::new(e.context.clone(), &e.reason)),
            }
        }
    }

    #[test]
    fn the_lowcmd_check_reports_another_publisher() {
        let mut quiet = FakeReader::new(0, 0);
        assert!(!lowcmd_taken(&mut quiet, LOWCMD_LISTEN).unwrap());
        assert_eq!(quiet.asked.get(), Some(Duration::from_millis(200)));
        let mut busy = FakeReader::new(3, 0);
        assert!(lowcmd_taken(&mut busy, Duration::from_millis(50)).unwrap());
        assert_eq!(busy.asked.get(), Some(Duration::from_millis(50)));
        // Someone publishing samples we cannot decode is still someone.
        assert!(lowcmd_taken(&mut FakeReader::new(0, 1), LOWCMD_LISTEN).unwrap());
        let mut broken = FakeReader::new(0, 0);
        broken.answer = Err(TransportError::new("rt/lowcmd reader", "socket closed"));
        let e = lowcmd_taken(&mut broken, LOWCMD_LISTEN).unwrap_err();
        assert_eq!(e.to_string(), "rt/lowcmd reader: socket closed");
    }

    #[test]
    fn the_tilt_limit_is_on_projected_gravity_z() {
        let s = SafetyConfig::default();
        // -cos(0.8) = -0.69671.
        assert!(!s.tilted(-1.0));
        assert!(!s.tilted(-0.6968));
        assert!(s.tilted(-0.6966));
        assert!(s.tilted(0.5), "upside down");
        assert!(s.tilted(f64::NAN));
        let loose = SafetyConfig {
            tilt_limit: 1.2,
            ..s
        };
        assert!(!loose.tilted(-0.6966));
    }

    #[test]
    fn states_are_checked_for_crc_finiteness_and_a_unit_quaternion() {
        let good = state_at(LYING);
        assert_eq!(check_state(&good, true), StateCheck::Valid);
        let mut s = good.clone();
        s.crc = 0;
        assert_eq!(check_state(&s, true), StateCheck::BadCrc);
        assert_eq!(
            check_state(&s, false),
            StateCheck::Valid,
            "CRC not required"
        );
        let mut s = good.clone();
        s.imu_state.gyroscope[2] = f32::INFINITY;
        assert_eq!(check_state(&s, false), StateCheck::NotFinite);
        // Only the 12 leg motors are read.
        let mut s = good.clone();
        s.motor_state[15].q = f32::NAN;
        assert_eq!(check_state(&s, false), StateCheck::Valid);
        let mut s = good.clone();
        s.imu_state.quaternion = [0.7, 0.0, 0.0, 0.0];
        assert_eq!(check_state(&s, false), StateCheck::BadQuaternion);
    }

    #[test]
    fn joint_limits_clamp_per_motor() {
        let mut sdk = [[-1.0, 1.0]; NUM_JOINTS];
        sdk[2] = [-2.7227, -0.83776];
        let l = JointLimits::new(&sdk);
        assert_eq!(l.clamp(2, -3.0), -2.7227);
        assert_eq!(l.clamp(2, 0.0), -0.83776);
        assert_eq!(l.clamp(2, -1.5), -1.5);
        assert_eq!(l.clamp(0, 1.5), 1.0);
    }
}
