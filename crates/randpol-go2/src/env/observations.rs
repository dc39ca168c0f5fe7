//! The observations: the policy's and the critic's layouts, their scales
//! and noise (docs/task.md, Observations), and the base-frame readings they
//! and the rewards share.

use super::randomization::uniform;
use super::{Consts, Data, EnvSlot};
use crate::{DEFAULT_POSE, Go2Ids, NUM_JOINTS};

/// Policy observation width.
pub const OBS_DIM: usize = 45;
/// Critic observation width.
pub const CRITIC_OBS_DIM: usize = 60;

/// Policy observation layout (offsets into a row): base angular velocity x
/// 0.2, projected gravity, command, joint position - default, joint velocity
/// x 0.05, last action.
pub const OBS_ANG_VEL: usize = 0;
pub const OBS_GRAVITY: usize = 3;
pub const OBS_COMMAND: usize = 6;
pub const OBS_JOINT_POS: usize = 9;
pub const OBS_JOINT_VEL: usize = 21;
pub const OBS_LAST_ACTION: usize = 33;

/// Critic layout, in Unitree RL Lab's declaration order (docs/task.md,
/// Observations): base linear velocity, then the policy terms without
/// noise, with the joint torques (x 0.01) placed before the last action.
pub const CRITIC_LIN_VEL: usize = 0;
pub const CRITIC_ANG_VEL: usize = 3;
pub const CRITIC_GRAVITY: usize = 6;
pub const CRITIC_COMMAND: usize = 9;
pub const CRITIC_JOINT_POS: usize = 12;
pub const CRITIC_JOINT_VEL: usize = 24;
pub const CRITIC_TORQUE: usize = 36;
pub const CRITIC_LAST_ACTION: usize = 48;

pub const ANG_VEL_SCALE: f64 = 0.2;
pub const JOINT_VEL_SCALE: f64 = 0.05;
pub const TORQUE_SCALE: f64 = 0.01;
pub const OBS_CLIP: f64 = 100.0;
/// Uniform noise half-widths, added before scaling (Isaac Lab's order:
/// func, noise, clip, scale).
pub const NOISE_ANG_VEL: f64 = 0.2;
pub const NOISE_GRAVITY: f64 = 0.05;
pub const NOISE_JOINT_POS: f64 = 0.01;
pub const NOISE_JOINT_VEL: f64 = 1.5;

/// `v` (world) in the frame of unit quaternion `q` (w, x, y, z): `R^T v`.
pub fn rotate_inverse(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    // Rows of R^T are the columns of R.
    let r00 = 1.0 - 2.0 * (y * y + z * z);
    let r01 = 2.0 * (x * y - w * z);
    let r02 = 2.0 * (x * z + w * y);
    let r10 = 2.0 * (x * y + w * z);
    let r11 = 1.0 - 2.0 * (x * x + z * z);
    let r12 = 2.0 * (y * z - w * x);
    let r20 = 2.0 * (x * z - w * y);
    let r21 = 2.0 * (y * z + w * x);
    let r22 = 1.0 - 2.0 * (x * x + y * y);
    [
        r00 * v[0] + r10 * v[1] + r20 * v[2],
        r01 * v[0] + r11 * v[1] + r21 * v[2],
        r02 * v[0] + r12 * v[1] + r22 * v[2],
    ]
}

/// Base-frame kinematics read from `qpos`/`qvel` (the state after the step,
/// not the pre-integration `xquat`).
#[derive(Debug, Clone, Copy)]
pub(super) struct BaseState {
    pub(super) lin_vel_b: [f64; 3],
    pub(super) ang_vel_b: [f64; 3],
    pub(super) gravity_b: [f64; 3],
}

pub(super) fn base_state(d: &Data, ids: &Go2Ids) -> BaseState {
    let qp = d.qpos();
    let qv = d.qvel();
    let a = ids.root_qpos_adr;
    let v = ids.root_dof_adr;
    let quat = [qp[a + 3], qp[a + 4], qp[a + 5], qp[a + 6]];
    let n = (quat.iter().map(|x| x * x).sum::<f64>()).sqrt();
    let quat = quat.map(|x| x / n);
    BaseState {
        lin_vel_b: rotate_inverse(quat, [qv[v], qv[v + 1], qv[v + 2]]),
        // The free joint's angular velocity is already in the body frame.
        ang_vel_b: [qv[v + 3], qv[v + 4], qv[v + 5]],
        gravity_b: rotate_inverse(quat, [0.0, 0.0, -1.0]),
    }
}

/// Writes env `slot`'s policy row `obs` and critic row `critic`, drawing
/// the policy's noise from the env's stream when it is on.
pub(super) fn write_obs(slot: &mut EnvSlot, c: &Consts, obs: &mut [f32], critic: &mut [f32]) {
    let ids = &c.ids;
    let b = base_state(&slot.data, ids);
    let noise = c.cfg.observation_noise;
    let rng = &mut slot.rng;
    let mut n = |w: f64| {
        if noise { uniform(rng, [-w, w]) } else { 0.0 }
    };
    let put = |out: &mut [f32], i: usize, v: f64, scale: f64| {
        out[i] = (v.clamp(-OBS_CLIP, OBS_CLIP) * scale) as f32;
    };
    let (qp, qv) = (slot.data.qpos(), slot.data.qvel());
    let s = &slot.scalars;
    for k in 0..3 {
        put(
            obs,
            OBS_ANG_VEL + k,
            b.ang_vel_b[k] + n(NOISE_ANG_VEL),
            ANG_VEL_SCALE,
        );
        put(critic, CRITIC_ANG_VEL + k, b.ang_vel_b[k], ANG_VEL_SCALE);
    }
    for k in 0..3 {
        put(obs, OBS_GRAVITY + k, b.gravity_b[k] + n(NOISE_GRAVITY), 1.0);
        put(critic, CRITIC_GRAVITY + k, b.gravity_b[k], 1.0);
        put(obs, OBS_COMMAND + k, s.command[k], 1.0);
        put(critic, CRITIC_COMMAND + k, s.command[k], 1.0);
        put(critic, CRITIC_LIN_VEL + k, b.lin_vel_b[k], 1.0);
    }
    for i in 0..NUM_JOINTS {
        let q = qp[ids.joint_qpos_adr[i]] - DEFAULT_POSE[i];
        put(obs, OBS_JOINT_POS + i, q + n(NOISE_JOINT_POS), 1.0);
        put(critic, CRITIC_JOINT_POS + i, q, 1.0);
    }
    for i in 0..NUM_JOINTS {
        let qd = qv[ids.joint_dof_adr[i]];
        put(
            obs,
            OBS_JOINT_VEL + i,
            qd + n(NOISE_JOINT_VEL),
            JOINT_VEL_SCALE,
        );
        put(critic, CRITIC_JOINT_VEL + i, qd, JOINT_VEL_SCALE);
    }
    for i in 0..NUM_JOINTS {
        put(obs, OBS_LAST_ACTION + i, s.action[i], 1.0);
        put(critic, CRITIC_LAST_ACTION + i, s.action[i], 1.0);
        put(critic, CRITIC_TORQUE + i, s.tau[i], TORQUE_SCALE);
    }
}
