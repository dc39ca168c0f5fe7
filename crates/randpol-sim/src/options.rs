//! What can differ from the nominal robot: [`SimOptions`].
//!
//! Every default is the nominal robot (no latency, no sensor noise, the
//! model's own friction, no payload, flat ground, standing start), so an
//! options file only states what it shifts. Unknown keys are refused at
//! every level, as in the project's other configs.

use serde::{Deserialize, Serialize};

/// Longest latency accepted (ms). The command queue holds one entry per
/// millisecond of latency, allocated up front; a second of delay is far
/// past anything a network between a controller and a robot would add.
pub const MAX_LATENCY_MS: u32 = 1000;

/// Largest `kp_scale` accepted: twice the commanded gain is already far
/// past any motor's calibration error, and a typo (20 for 1.2) would
/// otherwise make a stiff, possibly unstable robot without a word.
pub const MAX_KP_SCALE: f64 = 2.0;

/// Why `ms` cannot be the physics step, if it cannot: the bridge ticks
/// every millisecond and records every 20, so a step must be whole
/// milliseconds dividing 20.
pub(crate) fn check_step_ms(ms: u32) -> Result<(), String> {
    if (1..=10).contains(&ms) && 20 % ms == 0 {
        Ok(())
    } else {
        Err("must be 1, 2, 4, 5 or 10".into())
    }
}

/// How the robot shifts from the nominal one, and the seed of its noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimOptions {
    /// The pose the robot starts in.
    pub start: StartPose,
    /// Delay (ms, whole physics steps) between a command's arrival
    /// ([`crate::SimRobot::apply_command`]) and the first physics step that
    /// uses it. 0: the next step uses it.
    pub latency_ms: u32,
    /// Gaussian noise on what the robot reports in `LowState`.
    pub noise: SensorNoise,
    /// Seed of the noise stream. Same options and seed, same state bytes.
    pub seed: u64,
    /// Sliding friction of the ground contact; `None` keeps the model's
    /// (0.8, the nominal value of the project's MJCF).
    pub friction: Option<f64>,
    /// Mass added to the base.
    pub payload: Payload,
    pub terrain: Terrain,
    /// Also limit each motor's torque with the Go2HV torque-speed curve, as
    /// training does when its `task.torque_speed_curve` is on (the
    /// reference presets turn it on; the task's default is off). The motor
    /// limits (23.7 / 45.43 N m) apply either way.
    pub torque_speed_curve: bool,
    /// The physics step (ms). 1 steps with every `LowState` at the
    /// bridge's 1 kHz; 2 is unitree_mujoco's C++ simulator (MuJoCo's
    /// default step), 5 its Python one and training's. Between physics
    /// steps the bridge publishes the same state again. Must divide 20 (the
    /// 50 Hz record) and be at most 10. `None`: 1 ms on the project's
    /// model, the file's own `timestep` with `model`.
    pub physics_step_ms: Option<u32>,
    /// A Go2 MJCF of the user's own (unitree_mujoco's, MuJoCo Menagerie's)
    /// in place of the project's model; see [`crate::model`] for what it
    /// must hold and what is added to it. `None`: the project's Go2.
    pub model: Option<std::path::PathBuf>,
    /// Viscous damping of the 12 leg joints (N m s/rad), replacing the
    /// model's (0.1 in the project's, 2 in Menagerie's). `None` keeps it.
    pub joint_damping: Option<f64>,
    /// Dry friction of the 12 leg joints (N m, MuJoCo's `frictionloss`),
    /// replacing the model's (0.2 in both). `None` keeps it.
    pub joint_frictionloss: Option<f64>,
    /// Factor on the `kp` of every `LowCmd` the motors apply: the robot's
    /// position gain off from what the controller asks for (1: as asked).
    pub kp_scale: f64,
    /// One sideways (or any) kick of the base's velocity.
    pub push: Option<Push>,
}

/// A change of the base's linear velocity, applied once between two
/// physics steps, as a shove would in a few milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Push {
    /// When (s after the first command the robot received: the clock a
    /// gamepad script and a protocol run on).
    pub at_s: f64,
    /// The change (m/s, base frame at that instant: x forward, y left, z
    /// up), added to the base's linear velocity.
    pub velocity: [f64; 3],
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            start: StartPose::Standing,
            latency_ms: 0,
            noise: SensorNoise::default(),
            seed: 0,
            friction: None,
            payload: Payload::default(),
            terrain: Terrain::Flat,
            torque_speed_curve: false,
            physics_step_ms: None,
            model: None,
            joint_damping: None,
            joint_frictionloss: None,
            kp_scale: 1.0,
            push: None,
        }
    }
}

/// The pose at time 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartPose {
    /// The model's `home` keyframe: the training default pose, base level,
    /// feet just clear of the ground. With no command the robot then
    /// collapses, as a real one would with its motors off.
    Standing,
    /// Legs folded at Unitree's crouch pose (hip 0, thigh 1.36, calf -2.65
    /// rad, the first pose of the Unitree RL Lab FixStand), the base
    /// lowered until the lowest shape just clears the ground, so the robot
    /// settles onto the floor as a powered-down Go2 lies.
    Lying,
}

/// Standard deviations of the Gaussian noise on each reported quantity;
/// 0 turns that noise off. The ground-truth getters of
/// [`crate::SimRobot`] and `SportModeState` never carry noise.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorNoise {
    /// Motor position (rad).
    pub joint_pos: f64,
    /// Motor velocity (rad/s).
    pub joint_vel: f64,
    /// Motor torque estimate (N m).
    pub joint_tau: f64,
    /// IMU angular velocity (rad/s), per axis.
    pub gyro: f64,
    /// IMU specific force (m/s^2), per axis.
    pub accel: f64,
    /// IMU orientation (rad): the reported quaternion is the true one
    /// turned by a small random rotation with this std per body axis; rpy
    /// is computed from the noisy quaternion.
    pub orientation: f64,
    /// Foot contact force (N).
    pub foot_force: f64,
}

impl SensorNoise {
    /// Whether any noise is on (the step then draws from the stream).
    pub fn any(&self) -> bool {
        [
            self.joint_pos,
            self.joint_vel,
            self.joint_tau,
            self.gyro,
            self.accel,
            self.orientation,
            self.foot_force,
        ]
        .iter()
        .any(|&s| s > 0.0)
    }
}

/// A point mass rigidly fixed to the base (a welded child body, so the
/// total mass grows by exactly `mass` and the base's center of mass and
/// inertia shift as the physics of an offset load says).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Payload {
    /// Added mass (kg); 0 adds nothing.
    pub mass: f64,
    /// Where it sits (m, base frame: x forward, y left, z up), measured from
    /// the base body's center of mass; `[0, 0, 0]` loads the base at its
    /// center and leaves its center of mass where it is.
    pub offset: [f64; 3],
}

/// The ground.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Terrain {
    /// The model's plane.
    #[default]
    Flat,
}

impl SimOptions {
    /// Reads options from TOML text (every key optional, unknown keys
    /// refused) and checks them.
    pub fn from_toml_str(text: &str) -> Result<Self, String> {
        let opts: Self =
            toml::from_str(text).map_err(|e| format!("sim options: {}", e.message()))?;
        opts.validate()?;
        Ok(opts)
    }

    /// Refuses values no robot has: negative or non-finite noise, mass or
    /// offset, non-positive friction, latency past [`MAX_LATENCY_MS`],
    /// negative joint damping or friction, a `kp_scale` outside
    /// (0, [`MAX_KP_SCALE`]], a push at a negative or non-finite time or of
    /// a non-finite velocity; each error names its key.
    pub fn validate(&self) -> Result<(), String> {
        if let Some(ms) = self.physics_step_ms {
            check_step_ms(ms).map_err(|e| format!("sim options: physics_step_ms = {ms} {e}"))?;
        }
        for (name, v) in [
            ("joint_damping", self.joint_damping),
            ("joint_frictionloss", self.joint_frictionloss),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v >= 0.0)
            {
                return Err(format!("sim options: {name} = {v} must be finite and >= 0"));
            }
        }
        if !(self.kp_scale.is_finite() && self.kp_scale > 0.0 && self.kp_scale <= MAX_KP_SCALE) {
            return Err(format!(
                "sim options: kp_scale = {} must be > 0 and at most {MAX_KP_SCALE}",
                self.kp_scale
            ));
        }
        if let Some(p) = self.push {
            if !(p.at_s.is_finite() && p.at_s >= 0.0) {
                return Err(format!(
                    "sim options: push.at_s = {} must be finite and >= 0 s",
                    p.at_s
                ));
            }
            if p.velocity.iter().any(|v| !v.is_finite()) {
                return Err(format!(
                    "sim options: push.velocity = {:?} must be finite",
                    p.velocity
                ));
            }
        }
        if self.latency_ms > MAX_LATENCY_MS {
            return Err(format!(
                "sim options: latency_ms = {} is above the {MAX_LATENCY_MS} ms limit",
                self.latency_ms
            ));
        }
        let n = &self.noise;
        for (name, v) in [
            ("joint_pos", n.joint_pos),
            ("joint_vel", n.joint_vel),
            ("joint_tau", n.joint_tau),
            ("gyro", n.gyro),
            ("accel", n.accel),
            ("orientation", n.orientation),
            ("foot_force", n.foot_force),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "sim options: noise.{name} = {v} must be a finite std >= 0"
                ));
            }
        }
        if let Some(f) = self.friction
            && !(f.is_finite() && f > 0.0)
        {
            return Err(format!(
                "sim options: friction = {f} must be finite and > 0"
            ));
        }
        let p = &self.payload;
        if !(p.mass.is_finite() && p.mass >= 0.0) {
            return Err(format!(
                "sim options: payload.mass = {} must be finite and >= 0 kg",
                p.mass
            ));
        }
        if p.offset.iter().any(|x| !x.is_finite()) {
            return Err(format!(
                "sim options: payload.offset = {:?} must be finite",
                p.offset
            ));
        }
        Ok(())
    }
}
