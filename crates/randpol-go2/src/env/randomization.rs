//! Domain randomization (docs/task.md, Domain randomization): the model
//! buckets and their draws (friction, restitution, base mass, the leg
//! joints' damping, dry friction and armature), the actuator's per-episode
//! draws (gain and torque-limit factors, action latency), and the random
//! parts of resets and of the interval pushes.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{Consts, Data, EnvSlot, Go2VecEnv};
use crate::config::{Go2TaskConfig, RandomizationConfig, Range};
use crate::mujoco_rs::mujoco_c;
use crate::mujoco_rs::prelude::*;
use crate::{Go2Ids, NUM_JOINTS};

/// A uniform draw from `r`.
pub(super) fn uniform(rng: &mut ChaCha8Rng, r: Range) -> f64 {
    r[0] + (r[1] - r[0]) * rng.random::<f64>()
}

/// MuJoCo has no restitution coefficient. Its contact behaves like a
/// mass-spring-damper whose damping ratio is `solref[1]` (with the default
/// positive solref, `(timeconst, dampratio)`). A linear spring-damper
/// released from an impact at damping ratio `z < 1` leaves with the
/// velocity ratio `e = exp(-pi z / sqrt(1 - z^2))`; inverting gives
/// `z = -ln e / sqrt(pi^2 + ln^2 e)`. So restitution 0 is MuJoCo's default
/// critically damped contact (`z = 1`) and 0.15 gives `z` = 0.52. The time
/// constant stays at MuJoCo's default 0.02 s.
pub fn restitution_to_dampratio(e: f64) -> f64 {
    if e <= 0.0 {
        return 1.0;
    }
    let l = e.ln();
    -l / (std::f64::consts::PI * std::f64::consts::PI + l * l).sqrt()
}

/// One model bucket's draws. A part that is off keeps its draw here
/// unused (the joint properties: the model's own values).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BucketParams {
    /// Sliding friction of every robot geom.
    pub friction: f64,
    pub restitution: f64,
    /// Mass added to the base (kg).
    pub base_mass_add: f64,
    /// Every leg joint's viscous damping (N m s / rad).
    pub joint_damping: f64,
    /// Every leg joint's dry friction (N m).
    pub joint_frictionloss: f64,
    /// Every leg joint's armature (kg m^2).
    pub armature: f64,
}

/// The stream of the friction, restitution and mass draws; the joints'
/// come from the next one down, so switching them on leaves the first
/// three draws of every bucket (and so every earlier run) unchanged.
const BUCKET_STREAM: u64 = u64::MAX;
const JOINT_BUCKET_STREAM: u64 = u64::MAX - 1;

/// One env's actuator for its episode: the gain and torque-limit factors
/// and the action latency drawn at its reset, and the delay line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorDraw {
    pub kp_scale: f64,
    pub kd_scale: f64,
    pub torque_limit_scale: f64,
    /// Physics steps at the start of each policy step that still apply
    /// the previous policy step's targets.
    pub latency_steps: usize,
    /// The previous policy step's joint targets (rad, policy order).
    pub prev_target: [f64; NUM_JOINTS],
}

impl Default for ActuatorDraw {
    /// The nominal actuator; the previous target is the default pose, what
    /// a zero action commands (the "last action" of a fresh episode).
    fn default() -> Self {
        Self {
            kp_scale: 1.0,
            kd_scale: 1.0,
            torque_limit_scale: 1.0,
            latency_steps: 0,
            prev_target: crate::DEFAULT_POSE,
        }
    }
}

impl ActuatorDraw {
    /// Values in the saved state.
    pub(super) const NUM_F64: usize = 4 + NUM_JOINTS;

    /// Every field as `f64`, in the saved state's order.
    pub(super) fn to_f64s(self) -> [f64; Self::NUM_F64] {
        let mut v = [0.0; Self::NUM_F64];
        v[0] = self.kp_scale;
        v[1] = self.kd_scale;
        v[2] = self.torque_limit_scale;
        v[3] = self.latency_steps as f64;
        v[4..].copy_from_slice(&self.prev_target);
        v
    }

    pub(super) fn from_f64s(v: &[f64; Self::NUM_F64]) -> Self {
        Self {
            kp_scale: v[0],
            kd_scale: v[1],
            torque_limit_scale: v[2],
            latency_steps: v[3] as usize,
            prev_target: std::array::from_fn(|i| v[4 + i]),
        }
    }
}

/// A reset's actuator: each part that is on is drawn from the env's
/// stream, in a fixed order (parts that are off draw nothing, so the
/// stream, and every earlier run, is as it was).
pub(super) fn draw_actuator(
    rng: &mut ChaCha8Rng,
    r: &RandomizationConfig,
    physics_dt: f64,
) -> ActuatorDraw {
    let mut a = ActuatorDraw::default();
    if r.kp_scale {
        a.kp_scale = uniform(rng, r.kp_scale_range);
    }
    if r.kd_scale {
        a.kd_scale = uniform(rng, r.kd_scale_range);
    }
    if r.torque_limit {
        a.torque_limit_scale = uniform(rng, r.torque_limit_scale_range);
    }
    if r.action_latency {
        let [lo, hi] = r.latency_steps(physics_dt);
        a.latency_steps = rng.random_range(lo..=hi);
    }
    a
}

/// Builds one bucket's model from the base model.
fn bucket_model(
    base: &MjModel,
    ids: &Go2Ids,
    cfg: &Go2TaskConfig,
    params: &BucketParams,
) -> Result<MjModel, String> {
    let mut m = base.clone();
    let r = &cfg.randomization;
    let ngeom = usize::try_from(m.ngeom()).unwrap_or(0);
    // The floor too: MuJoCo mixes two geoms' friction by taking the larger
    // one, so with the floor left at 1.0 every draw below 1.0 would have no
    // effect; solref's damping ratio is averaged (equal mix weights), so
    // setting both sides gives the contact exactly the drawn value. Each
    // bucket is its own model copy, so the floor change stays in the bucket.
    for g in 0..ngeom {
        if r.friction {
            m.geom_friction_mut()[g][0] = params.friction;
        }
        if r.restitution {
            m.geom_solref_mut()[g][1] = restitution_to_dampratio(params.restitution);
        }
    }
    for &dof in &ids.joint_dof_adr {
        if r.joint_damping {
            m.dof_damping_mut()[dof] = params.joint_damping;
        }
        if r.joint_friction {
            m.dof_frictionloss_mut()[dof] = params.joint_frictionloss;
        }
        if r.armature {
            m.dof_armature_mut()[dof] = params.armature;
        }
    }
    if r.base_mass {
        let b = ids.base_body;
        let m0 = m.body_mass()[b];
        let m1 = m0 + params.base_mass_add;
        m.body_mass_mut()[b] = m1;
        // Isaac Lab's `recompute_inertia`: the same shape, denser.
        let ratio = m1 / m0;
        for v in m.body_inertia_mut()[b].iter_mut() {
            *v *= ratio;
        }
    }
    // SAFETY: a scratch mjData made for this very model; mj_setConst
    // recomputes the derived constants (subtree masses, inverse weights)
    // that the changed masses and armatures feed, and the scratch is freed
    // right after.
    unsafe {
        let mp = m.ffi_mut() as *mut _;
        let dp = mujoco_c::mj_makeData(mp);
        if dp.is_null() {
            return Err("go2: MuJoCo could not allocate scratch data".into());
        }
        mujoco_c::mj_setConst(mp, dp);
        mujoco_c::mj_deleteData(dp);
    }
    Ok(m)
}

impl Go2VecEnv {
    /// The model-field draws of every bucket (env `i` uses `i % len`).
    pub fn buckets(&self) -> &[BucketParams] {
        &self.buckets
    }

    /// Env `i`'s actuator for its running episode.
    pub fn actuator_draw(&self, i: usize) -> ActuatorDraw {
        self.envs[i].actuator
    }

    /// Env `i`'s model (its bucket's).
    pub fn model(&self, i: usize) -> &MjModel {
        self.envs[i].data.model()
    }

    /// Env `i`'s shared model (its bucket's), to build more data on it.
    pub fn shared_model(&self, i: usize) -> Arc<MjModel> {
        self.models[i % self.models.len()].clone()
    }

    /// Draws the buckets of run `seed` (streams [`BUCKET_STREAM`] and
    /// [`JOINT_BUCKET_STREAM`]) and
    /// installs them.
    pub(super) fn draw_buckets(&mut self, seed: u64) -> Result<(), String> {
        let r = &self.consts.cfg.randomization;
        let nb = if r.touches_model() {
            r.model_buckets.min(self.consts.cfg.num_envs)
        } else {
            1
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(BUCKET_STREAM);
        let mut joint_rng = ChaCha8Rng::seed_from_u64(seed);
        joint_rng.set_stream(JOINT_BUCKET_STREAM);
        let nominal = self.nominal_joint_params();
        let buckets: Vec<BucketParams> = (0..nb)
            .map(|_| {
                let mut joint = |on: bool, range: Range, own: f64| {
                    if on {
                        uniform(&mut joint_rng, range)
                    } else {
                        own
                    }
                };
                BucketParams {
                    friction: uniform(&mut rng, r.friction_range),
                    restitution: uniform(&mut rng, r.restitution_range),
                    base_mass_add: uniform(&mut rng, r.base_mass_add_range),
                    joint_damping: joint(r.joint_damping, r.joint_damping_range, nominal[0]),
                    joint_frictionloss: joint(r.joint_friction, r.joint_friction_range, nominal[1]),
                    armature: joint(r.armature, r.armature_range, nominal[2]),
                }
            })
            .collect();
        self.install_buckets(buckets)
    }

    /// The base model's leg-joint damping, dry friction and armature (the
    /// first joint's: the model gives every leg joint the same).
    pub(super) fn nominal_joint_params(&self) -> [f64; 3] {
        let dof = self.consts.ids.joint_dof_adr[0];
        let m = &self.base_model;
        [
            m.dof_damping()[dof],
            m.dof_frictionloss()[dof],
            m.dof_armature()[dof],
        ]
    }

    /// Builds the buckets' models (unless they are the installed ones) and
    /// moves every env onto its bucket's.
    pub(super) fn install_buckets(&mut self, buckets: Vec<BucketParams>) -> Result<(), String> {
        if buckets == self.buckets && !self.models.is_empty() {
            return Ok(());
        }
        let c = &self.consts;
        let models = if c.cfg.randomization.touches_model() {
            buckets
                .iter()
                .map(|p| bucket_model(&self.base_model, &c.ids, &c.cfg, p).map(Arc::new))
                .collect::<Result<Vec<_>, _>>()?
        } else {
            vec![self.models[0].clone()]
        };
        for (i, slot) in self.envs.iter_mut().enumerate() {
            slot.data.swap_model(models[i % models.len()].clone());
        }
        self.models = models;
        self.buckets = buckets;
        Ok(())
    }
}

/// A reset's random offsets of the spawn pose: x, y (m) and yaw (rad), all
/// zero unless `reset_pose` is on.
pub(super) fn reset_pose_offsets(rng: &mut ChaCha8Rng, r: &RandomizationConfig) -> (f64, f64, f64) {
    if !r.reset_pose {
        return (0.0, 0.0, 0.0);
    }
    let dx = uniform(rng, r.reset_xy_range);
    let dy = uniform(rng, r.reset_xy_range);
    let yaw = uniform(rng, r.reset_yaw_range);
    (dx, dy, yaw)
}

/// A reset's random joint velocities, when `reset_joint_vel` is on.
pub(super) fn reset_joint_velocities(
    d: &mut Data,
    ids: &Go2Ids,
    rng: &mut ChaCha8Rng,
    r: &RandomizationConfig,
) {
    if r.reset_joint_vel {
        for i in 0..NUM_JOINTS {
            let v = uniform(rng, r.reset_joint_vel_range);
            d.qvel_mut()[ids.joint_dof_adr[i]] = v;
        }
    }
}

/// Advances the push timer by one policy step; when it runs out, adds a
/// random planar velocity to the base and draws the next interval.
pub(super) fn count_down_push(slot: &mut EnvSlot, c: &Consts) {
    let r = &c.cfg.randomization;
    if r.push {
        slot.scalars.push_time_left -= c.step_dt;
        if slot.scalars.push_time_left <= 1e-6 {
            let vx = uniform(&mut slot.rng, r.push_velocity_range);
            let vy = uniform(&mut slot.rng, r.push_velocity_range);
            let v = c.ids.root_dof_adr;
            let qv = slot.data.qvel_mut();
            qv[v] += vx;
            qv[v + 1] += vy;
            slot.scalars.push_time_left = uniform(&mut slot.rng, r.push_interval_s);
        }
    }
}
