//! The actuator (docs/task.md, Actions): the joint PD law, the motor torque
//! limits that always apply, and Unitree's Go2HV torque-speed curve that
//! `task.torque_speed_curve` adds. [`PdActuator`] is the one place a PD
//! torque is computed: the env's physics steps (through
//! [`PdActuator::scaled`] and [`PdActuator::clip_scaled`], for the actuator
//! randomization), the throughput floor of `bench` and the model tests
//! ([`PdActuator::torque`]) all use it.

use crate::TORQUE_LIMITS;
use crate::config::Go2TaskConfig;

/// Unitree Go2HV torque-speed curve constants (docs/task.md, Actions).
const CURVE_KNEE_SPEED: f64 = 13.5;
const CURVE_NO_LOAD_SPEED: f64 = 30.0;
const CURVE_TORQUE_SAME_DIR: f64 = 20.2;
const CURVE_TORQUE_OPPOSED: f64 = 23.4;

/// The torque-speed limit (N m) for torque `tau` at joint speed `qd`.
pub fn torque_speed_limit(tau: f64, qd: f64) -> f64 {
    let y = if tau * qd > 0.0 {
        CURVE_TORQUE_SAME_DIR
    } else {
        CURVE_TORQUE_OPPOSED
    };
    let s = qd.abs();
    if s < CURVE_KNEE_SPEED {
        y
    } else {
        y * ((CURVE_NO_LOAD_SPEED - s) / (CURVE_NO_LOAD_SPEED - CURVE_KNEE_SPEED)).max(0.0)
    }
}

/// The PD law `kp (target - q) - kd qd` with its limits: the joint's motor
/// limit ([`TORQUE_LIMITS`]) and, when `torque_speed_curve` is on, the
/// torque-speed curve ([`torque_speed_limit`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdActuator {
    /// Stiffness (N m / rad).
    pub kp: f64,
    /// Damping (N m s / rad).
    pub kd: f64,
    pub torque_speed_curve: bool,
}

impl PdActuator {
    /// Gains `kp`, `kd`, clipped to the motor limits only.
    pub fn new(kp: f64, kd: f64) -> Self {
        Self {
            kp,
            kd,
            torque_speed_curve: false,
        }
    }

    /// The task's actuator: `task.kp`, `task.kd`, `task.torque_speed_curve`.
    pub fn from_config(cfg: &Go2TaskConfig) -> Self {
        Self {
            kp: cfg.kp,
            kd: cfg.kd,
            torque_speed_curve: cfg.torque_speed_curve,
        }
    }

    /// The unclipped PD torque towards `target` at position `q`, velocity `qd`.
    #[inline]
    pub fn pd(&self, target: f64, q: f64, qd: f64) -> f64 {
        self.kp * (target - q) - self.kd * qd
    }

    /// The torque joint `joint` (policy order) applies: the PD torque,
    /// clipped to the limits.
    #[inline]
    pub fn torque(&self, joint: usize, target: f64, q: f64, qd: f64) -> f64 {
        self.clip(joint, self.pd(target, q, qd), qd)
    }

    /// Torque `tau` of joint `joint` (policy order) at joint speed `qd`,
    /// clipped to the limits; the gains play no part. Public so that a
    /// motor law other than this PD (the simulated robot's) is limited
    /// exactly as training limits it.
    #[inline]
    pub fn clip(&self, joint: usize, tau: f64, qd: f64) -> f64 {
        self.clip_scaled(joint, tau, qd, 1.0)
    }

    /// [`PdActuator::clip`] with every limit multiplied by `limit_scale`
    /// (the torque-limit randomization; 1 leaves the limits exact).
    #[inline]
    pub fn clip_scaled(&self, joint: usize, tau: f64, qd: f64, limit_scale: f64) -> f64 {
        let mut lim = TORQUE_LIMITS[joint];
        if self.torque_speed_curve {
            lim = lim.min(torque_speed_limit(tau, qd));
        }
        let lim = lim * limit_scale;
        tau.clamp(-lim, lim)
    }

    /// This actuator with its gains multiplied by `kp_scale` and `kd_scale`.
    pub fn scaled(&self, kp_scale: f64, kd_scale: f64) -> Self {
        Self {
            kp: self.kp * kp_scale,
            kd: self.kd * kd_scale,
            ..*self
        }
    }
}
