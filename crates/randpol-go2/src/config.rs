//! Configuration of the Go2 velocity-tracking task. Every default is the
//! number docs/task.md gives (Unitree RL Lab's `Unitree-Go2-Velocity` with
//! the paper's command ranges).
//!
//! Unknown keys are rejected at every level so that a misspelt option fails
//! loudly instead of silently keeping its default.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

/// The reward weights are declared with their terms in `rewards.rs`.
pub use crate::rewards::RewardWeights;

/// A closed interval `[lo, hi]`, written as a two-element array.
pub type Range = [f64; 2];

/// Which ground the robot walks on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TaskVariant {
    /// A plane, no terrain curriculum.
    Flat,
    /// The paper's heightfield terrain (`terrain`) with its curriculum.
    Rough,
}

/// The whole task configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Go2TaskConfig {
    /// Robots stepped together.
    pub num_envs: usize,
    pub variant: TaskVariant,
    /// Episode length; the step count is `ceil(episode_length_s / step_dt)`.
    pub episode_length_s: f64,
    /// The physics step (s); the model's own is 0.005, as Isaac Lab's Go2
    /// task steps. A finer step costs collection time in proportion and
    /// moves the contact dynamics toward the 1 kHz physics of `randpol
    /// sim` (docs/deploy.md, "Physics step").
    pub physics_dt: f64,
    /// Physics steps per policy step.
    pub decimation: usize,
    /// Dry friction of each leg joint (N m), MuJoCo's `frictionloss`; the
    /// model's own is 0.2 (unitree_mujoco's value). Every joint with it
    /// adds one row to the constraint solver, 12 rows beside about 11 of a
    /// walking robot's foot contacts, so 0 (Isaac Lab's Go2, whose
    /// actuator friction is zero) takes about 0.8 of the time per `mj_step`
    /// and changes the standing height by 0.5 mm and an open-loop trot's
    /// speed by 0.02 m/s (docs/performance.md, "Lowering the floor").
    pub joint_frictionloss: f64,
    /// Joint target = `action_scale * a + default pose`.
    pub action_scale: f64,
    /// PD stiffness (N m / rad), applied at every physics step.
    pub kp: f64,
    /// PD damping (N m s / rad).
    pub kd: f64,
    /// Also clip each torque to Unitree's Go2HV torque-speed curve
    /// (docs/task.md, Actions): below 13.5 rad/s the limit is 20.2 N m when
    /// torque and velocity point the same way and 23.4 N m when they oppose;
    /// above, it falls linearly to 0 at 30 rad/s. The motor limits
    /// (23.7 / 45.43 N m) always apply as well.
    pub torque_speed_curve: bool,
    /// Uniform additive noise on the policy observation (the critic's never
    /// has any).
    pub observation_noise: bool,
    /// Worker threads for stepping; 0 = rayon's default (one per core).
    pub threads: usize,
    pub commands: CommandConfig,
    pub rewards: RewardWeights,
    pub randomization: RandomizationConfig,
    /// The heightfield and its curriculum; read only by the rough variant.
    /// Its `seed` fixes the map's layout independently of the run seed, so
    /// every seed of a sweep walks the same terrain (as Isaac Lab's
    /// generator does with a fixed `seed`).
    pub terrain: randpol_terrain::TerrainConfig,
}

impl Default for Go2TaskConfig {
    fn default() -> Self {
        Self {
            num_envs: 4096,
            variant: TaskVariant::Flat,
            episode_length_s: 20.0,
            physics_dt: crate::model::PHYSICS_DT,
            decimation: 4,
            joint_frictionloss: crate::model::JOINT_FRICTIONLOSS,
            action_scale: 0.25,
            kp: 25.0,
            kd: 0.5,
            torque_speed_curve: false,
            observation_noise: true,
            threads: 0,
            commands: CommandConfig::default(),
            rewards: RewardWeights::default(),
            randomization: RandomizationConfig::default(),
            terrain: randpol_terrain::TerrainConfig::default(),
        }
    }
}

/// Velocity commands `(vx, vy = 0, wz)` in the base frame and their
/// promotion curriculum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommandConfig {
    /// Each env draws a new command this often (and at every reset).
    pub resampling_time_s: f64,
    /// Probability that a draw makes the env a standing one (command
    /// exactly zero until its next draw).
    pub standing_fraction: f64,
    /// Forward-velocity range (m/s) at the start.
    pub lin_vel_x_init: Range,
    /// The widest the curriculum may make it.
    pub lin_vel_x_limit: Range,
    /// Yaw-rate range (rad/s) at the start.
    pub ang_vel_z_init: Range,
    pub ang_vel_z_limit: Range,
    /// Whether the ranges widen at all.
    pub curriculum: bool,
    /// Widening per promotion, on both ends (clamped to the limit).
    pub curriculum_step: f64,
    /// Promote when a tracking term's episode average exceeds this fraction
    /// of its weight.
    pub promotion_threshold: f64,
    /// The check runs once per this many policy steps of the whole batch.
    pub curriculum_interval_steps: usize,
    /// How a promotion widens the ranges.
    pub curriculum_rule: CurriculumRule,
    /// What happens when no env ends its episode on a check's step.
    pub missed_check: MissedCheck,
}

/// The command curriculum's promotion rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CurriculumRule {
    /// Unitree RL Lab's `lin_vel_cmd_levels` as docs/task.md (Commands)
    /// states it: vx and wz
    /// each widen by `curriculum_step` on both sides when their own tracking
    /// term passes the threshold.
    #[default]
    PerTerm,
    /// The RANDPOL authors' ForwardYaw rule: one gate on `track_lin_vel_xy`;
    /// a promotion raises vx's upper end by `curriculum_step` (the lower end
    /// stays) and sets wz to +/- min(new vx upper, wz limit).
    ForwardYaw,
}

/// A curriculum check on a step where no episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MissedCheck {
    /// Wait for the first later step on which an episode ends.
    #[default]
    Wait,
    /// Skip it until the next interval (Isaac Lab's behaviour).
    Skip,
}

impl Default for CommandConfig {
    fn default() -> Self {
        Self {
            resampling_time_s: 10.0,
            standing_fraction: 0.1,
            lin_vel_x_init: [0.0, 0.2],
            lin_vel_x_limit: [0.0, 1.0],
            ang_vel_z_init: [-0.2, 0.2],
            ang_vel_z_limit: [-1.0, 1.0],
            curriculum: true,
            curriculum_step: 0.1,
            promotion_threshold: 0.8,
            curriculum_interval_steps: 1000,
            curriculum_rule: CurriculumRule::PerTerm,
            missed_check: MissedCheck::Wait,
        }
    }
}

/// Domain randomization, simulation only; each part switches on its own.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomizationConfig {
    /// Robot geoms' sliding friction (the floor's is irrelevant: robot
    /// geoms have contact priority).
    pub friction: bool,
    pub friction_range: Range,
    /// Restitution, mapped onto the contact's solref damping ratio (see
    /// `env::restitution_to_dampratio`).
    pub restitution: bool,
    pub restitution_range: Range,
    /// Mass added to the base body (kg); its inertia scales with it.
    pub base_mass: bool,
    pub base_mass_add_range: Range,
    /// Model copies that carry the model-field draws; env `i` uses bucket
    /// `i % model_buckets`. Isaac Lab draws 64 materials.
    pub model_buckets: usize,
    /// Reset base position offset in x and y (m) and yaw (rad).
    pub reset_pose: bool,
    pub reset_xy_range: Range,
    pub reset_yaw_range: Range,
    /// Reset joint velocities (rad/s).
    pub reset_joint_vel: bool,
    pub reset_joint_vel_range: Range,
    /// Pushes: every U(interval) s per env, add U(velocity) m/s to the base's
    /// world x and y velocity.
    pub push: bool,
    pub push_interval_s: Range,
    pub push_velocity_range: Range,
    /// What the real Go2's actuators may differ in (docs/task.md, "Actuator
    /// randomization"); all off by default, so every preset written before
    /// them reproduces. The three joint properties are model fields, drawn
    /// per bucket (from a stream of their own, so turning them on leaves
    /// the friction, restitution and mass draws as they were).
    /// Viscous damping of each leg joint (N m s / rad), MuJoCo's
    /// `dof_damping`: unitree_mujoco's Go2 has 0.1, MuJoCo Menagerie's 2.0.
    pub joint_damping: bool,
    pub joint_damping_range: Range,
    /// Dry friction of each leg joint (N m), MuJoCo's `frictionloss`, in
    /// place of `task.joint_frictionloss`.
    pub joint_friction: bool,
    pub joint_friction_range: Range,
    /// Reflected rotor inertia of each leg joint (kg m^2), MuJoCo's
    /// `dof_armature`.
    pub armature: bool,
    pub armature_range: Range,
    // The four below are drawn per env at every reset, from the env's
    // stream.
    /// A factor on `task.kp` for the episode.
    pub kp_scale: bool,
    pub kp_scale_range: Range,
    /// A factor on `task.kd` for the episode.
    pub kd_scale: bool,
    pub kd_scale_range: Range,
    /// A factor on every torque limit (the motor limits and, where it is
    /// on, the torque-speed curve): a warm motor or a sagging battery gives
    /// less than the rated torque.
    pub torque_limit: bool,
    pub torque_limit_scale_range: Range,
    /// Delay (s) before a policy step's joint targets reach the motors,
    /// rounded to whole physics steps; the first steps of each policy step
    /// keep applying the previous targets. At most one policy step.
    pub action_latency: bool,
    pub action_latency_s: Range,
}

impl Default for RandomizationConfig {
    fn default() -> Self {
        Self {
            friction: true,
            friction_range: [0.3, 1.2],
            restitution: true,
            restitution_range: [0.0, 0.15],
            base_mass: true,
            base_mass_add_range: [-1.0, 3.0],
            model_buckets: 64,
            reset_pose: true,
            reset_xy_range: [-0.5, 0.5],
            reset_yaw_range: [-PI, PI],
            reset_joint_vel: true,
            reset_joint_vel_range: [-1.0, 1.0],
            push: true,
            push_interval_s: [5.0, 10.0],
            push_velocity_range: [-0.5, 0.5],
            joint_damping: false,
            joint_damping_range: [0.1, 2.0],
            joint_friction: false,
            joint_friction_range: [0.0, 0.3],
            armature: false,
            armature_range: [0.005, 0.02],
            kp_scale: false,
            kp_scale_range: [0.8, 1.2],
            kd_scale: false,
            kd_scale_range: [0.8, 1.2],
            torque_limit: false,
            torque_limit_scale_range: [0.8, 1.0],
            action_latency: false,
            action_latency_s: [0.0, 0.02],
        }
    }
}

impl RandomizationConfig {
    /// Every randomization switched off (the ranges keep their defaults).
    pub fn none() -> Self {
        let mut r = Self::default();
        r.switch_off();
        r
    }

    /// Switches every randomization off, keeping the ranges.
    pub fn switch_off(&mut self) {
        self.friction = false;
        self.restitution = false;
        self.base_mass = false;
        self.reset_pose = false;
        self.reset_joint_vel = false;
        self.push = false;
        self.joint_damping = false;
        self.joint_friction = false;
        self.armature = false;
        self.kp_scale = false;
        self.kd_scale = false;
        self.torque_limit = false;
        self.action_latency = false;
    }

    /// Whether any randomized quantity lives in the model (needs buckets).
    pub fn touches_model(&self) -> bool {
        self.friction || self.restitution || self.base_mass || self.touches_joints()
    }

    /// Whether a leg joint's model property is drawn per bucket.
    pub fn touches_joints(&self) -> bool {
        self.joint_damping || self.joint_friction || self.armature
    }

    /// The action latency's range in whole physics steps of `physics_dt`.
    pub fn latency_steps(&self, physics_dt: f64) -> [usize; 2] {
        self.action_latency_s
            .map(|s| (s / physics_dt).round().max(0.0) as usize)
    }
}

fn finite(key: &str, v: f64) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("go2 config: {key} must be finite, got {v}"))
    }
}

fn range(key: &str, r: Range) -> Result<(), String> {
    finite(key, r[0])?;
    finite(key, r[1])?;
    if r[0] > r[1] {
        return Err(format!(
            "go2 config: {key} must be [lo, hi] with lo <= hi, got {r:?}"
        ));
    }
    Ok(())
}

fn within(key: &str, inner: Range, outer_key: &str, outer: Range) -> Result<(), String> {
    if inner[0] < outer[0] || inner[1] > outer[1] {
        return Err(format!(
            "go2 config: {key} {inner:?} must lie inside {outer_key} {outer:?}"
        ));
    }
    Ok(())
}

impl Go2TaskConfig {
    /// The policy step (s): `physics_dt x decimation`.
    pub fn step_dt(&self) -> f64 {
        self.physics_dt * self.decimation as f64
    }

    /// Checks every value that would make the task meaningless; the error
    /// names the offending key.
    pub fn validate(&self) -> Result<(), String> {
        if self.num_envs == 0 {
            return Err("go2 config: num_envs must be at least 1".into());
        }
        finite("episode_length_s", self.episode_length_s)?;
        if self.episode_length_s <= 0.0 {
            return Err("go2 config: episode_length_s must be positive".into());
        }
        finite("physics_dt", self.physics_dt)?;
        // MuJoCo's contacts need several steps per solref time constant
        // (0.02 s); past 0.01 s the robot no longer stands.
        if !(self.physics_dt > 0.0 && self.physics_dt <= 0.01) {
            return Err(format!(
                "go2 config: physics_dt = {} must be in (0, 0.01] s",
                self.physics_dt
            ));
        }
        if self.decimation == 0 {
            return Err("go2 config: decimation must be at least 1".into());
        }
        finite("joint_frictionloss", self.joint_frictionloss)?;
        if self.joint_frictionloss < 0.0 {
            return Err(format!(
                "go2 config: joint_frictionloss = {} must be >= 0 (N m)",
                self.joint_frictionloss
            ));
        }
        finite("action_scale", self.action_scale)?;
        for (k, v) in [("kp", self.kp), ("kd", self.kd)] {
            finite(k, v)?;
            if v < 0.0 {
                return Err(format!("go2 config: {k} must be >= 0, got {v}"));
            }
        }

        let c = &self.commands;
        finite("commands.resampling_time_s", c.resampling_time_s)?;
        if c.resampling_time_s <= 0.0 {
            return Err("go2 config: commands.resampling_time_s must be positive".into());
        }
        if !(0.0..=1.0).contains(&c.standing_fraction) {
            return Err(format!(
                "go2 config: commands.standing_fraction must be in [0, 1], got {}",
                c.standing_fraction
            ));
        }
        range("commands.lin_vel_x_init", c.lin_vel_x_init)?;
        range("commands.lin_vel_x_limit", c.lin_vel_x_limit)?;
        range("commands.ang_vel_z_init", c.ang_vel_z_init)?;
        range("commands.ang_vel_z_limit", c.ang_vel_z_limit)?;
        within(
            "commands.lin_vel_x_init",
            c.lin_vel_x_init,
            "commands.lin_vel_x_limit",
            c.lin_vel_x_limit,
        )?;
        within(
            "commands.ang_vel_z_init",
            c.ang_vel_z_init,
            "commands.ang_vel_z_limit",
            c.ang_vel_z_limit,
        )?;
        finite("commands.curriculum_step", c.curriculum_step)?;
        if c.curriculum_step < 0.0 {
            return Err("go2 config: commands.curriculum_step must be >= 0".into());
        }
        finite("commands.promotion_threshold", c.promotion_threshold)?;
        if c.curriculum_interval_steps == 0 {
            return Err("go2 config: commands.curriculum_interval_steps must be at least 1".into());
        }

        let names = crate::rewards::REWARD_TERMS;
        for (name, w) in names.iter().zip(self.rewards.as_array()) {
            finite(&format!("rewards.{name}"), w)?;
        }

        let r = &self.randomization;
        range("randomization.friction_range", r.friction_range)?;
        if r.friction_range[0] <= 0.0 {
            return Err("go2 config: randomization.friction_range must be positive".into());
        }
        range("randomization.restitution_range", r.restitution_range)?;
        if r.restitution_range[0] < 0.0 || r.restitution_range[1] >= 1.0 {
            return Err(format!(
                "go2 config: randomization.restitution_range must lie in [0, 1), got {:?}",
                r.restitution_range
            ));
        }
        range("randomization.base_mass_add_range", r.base_mass_add_range)?;
        if r.base_mass_add_range[0] <= -6.0 {
            return Err(
                "go2 config: randomization.base_mass_add_range would leave the base without mass"
                    .into(),
            );
        }
        if r.model_buckets == 0 {
            return Err("go2 config: randomization.model_buckets must be at least 1".into());
        }
        range("randomization.reset_xy_range", r.reset_xy_range)?;
        range("randomization.reset_yaw_range", r.reset_yaw_range)?;
        range(
            "randomization.reset_joint_vel_range",
            r.reset_joint_vel_range,
        )?;
        range("randomization.push_interval_s", r.push_interval_s)?;
        if r.push_interval_s[0] <= 0.0 {
            return Err("go2 config: randomization.push_interval_s must be positive".into());
        }
        range("randomization.push_velocity_range", r.push_velocity_range)?;
        for (key, rg) in [
            ("joint_damping_range", r.joint_damping_range),
            ("joint_friction_range", r.joint_friction_range),
            ("armature_range", r.armature_range),
            ("action_latency_s", r.action_latency_s),
        ] {
            let key = format!("randomization.{key}");
            range(&key, rg)?;
            if rg[0] < 0.0 {
                return Err(format!("go2 config: {key} must be >= 0, got {rg:?}"));
            }
        }
        // A factor of 0 is a limp motor, not a different one.
        for (key, rg) in [
            ("kp_scale_range", r.kp_scale_range),
            ("kd_scale_range", r.kd_scale_range),
            ("torque_limit_scale_range", r.torque_limit_scale_range),
        ] {
            let key = format!("randomization.{key}");
            range(&key, rg)?;
            if rg[0] <= 0.0 {
                return Err(format!("go2 config: {key} must be positive, got {rg:?}"));
            }
        }
        // The delay line holds one policy step of targets.
        let max_latency = r.latency_steps(self.physics_dt)[1];
        if r.action_latency && max_latency > self.decimation {
            return Err(format!(
                "go2 config: randomization.action_latency_s {:?} reaches {max_latency} physics \
                 steps of {} s, more than one policy step (decimation = {})",
                r.action_latency_s, self.physics_dt, self.decimation
            ));
        }
        if self.variant == TaskVariant::Rough {
            self.terrain
                .validate()
                .map_err(|e| format!("go2 config: {e}"))?;
        }
        Ok(())
    }
}
