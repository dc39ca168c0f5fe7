//! The Go2 velocity-tracking task as a batched [`VecEnv`] on MuJoCo.
//!
//! # Layout
//! One `MjData` per env. Every env's MuJoCo model is one of a few shared
//! copies ("buckets", `Arc<MjModel>`): model fields that domain
//! randomization changes (friction, restitution, base mass) are drawn once
//! per bucket at [`VecEnv::reset`], and env `i` uses bucket
//! `i % model_buckets`, as Isaac Lab's 64 material buckets do. A copy per
//! env would not fit once the model carries a large heightfield.
//!
//! # Determinism
//! Each env owns its own ChaCha8 stream (seed, stream = env index), and an
//! env's step reads nothing of any other env, so trajectories do not depend
//! on how rayon splits the batch or on the thread count. Batch-wide work
//! (logging, the command curriculum) runs serially, in env order, between
//! the two parallel passes of a step:
//! 1. physics (decimation x PD + `mj_step`), rewards, terminations;
//! 2. serial: episode logs, curriculum, the step's reward/done buffers;
//! 3. resets of finished envs, command resampling, pushes, observations.
//!
//! # Order of a step (Isaac Lab's `ManagerBasedRLEnv.step`)
//! Physics, counters, terminations, rewards, resets (curriculum first, then
//! the new episode's commands), command timers, interval pushes,
//! observations.
//!
//! # Readings of the sources (SPEC.md section 2, go2-task-sources.md A2-A8)
//! - **Observation noise** is added before clipping and scaling, Isaac Lab's
//!   order (func, noise, clip, scale): the +/-0.2 rad/s on the angular
//!   velocity shows as +/-0.04 in the observation, the +/-1.5 rad/s on joint
//!   velocities as +/-0.075.
//! - **Critic order** is Unitree RL Lab's declaration order: the joint
//!   torques come before the last action (see the `CRITIC_*` offsets).
//! - **Contacts** follow Isaac Lab's contact sensor: a body touches when its
//!   ground-contact force exceeds 1 N; terminations, `undesired_contacts`
//!   and `feet_slide` take the maximum over the last 3 physics steps; the
//!   feet's air/contact timers advance every physics step. Head shapes are
//!   both a base contact (termination) and undesired-contact bodies.
//! - **Joint acceleration** is MuJoCo's `qacc` of the last physics step;
//!   applied torques are the last physics step's clipped PD torques.
//! - **Terminations**: a time-out is `truncated` unless a failure happened on
//!   the same step. `Episode_Termination/<cause>` is the fraction of the
//!   episodes ended since the last drain that had that cause (causes can
//!   coincide, so they may sum above 1). `numerical` counts envs whose
//!   state turned non-finite or for which MuJoCo flagged a bad
//!   qpos/qvel/qacc/ctrl: such an env gets reward 0, `terminated`, and the
//!   observation of a fresh reset; no other env is touched.
//! - **`Episode_Reward/<term>`**: each ended episode's weighted sum divided by
//!   `episode_length_s` (20 s), averaged over episodes.
//! - **`Metrics/error_vel_xy`, `Metrics/error_vel_yaw`**: the mean of `|cmd_xy - v_xy|`
//!   and `|cmd_wz - w_z|` over each command period, logged when the command
//!   is resampled or the episode ends, averaged over periods. (Isaac Lab
//!   itself sums the errors over the whole episode, divides by the steps of
//!   one full period and logs at reset only; the per-period mean is the
//!   quantity that sum approximates.)
//! - **Command curriculum**: Unitree RL Lab's rule on the batch step counter.
//!   Every `curriculum_interval_steps` (1000) policy steps of the batch, the
//!   envs ending their episodes on that step are averaged: a range widens
//!   by 0.1 per side (clamped to its limit) when its tracking term's
//!   episode sum / 20 s exceeds 0.8 x the term's weight. vx uses
//!   `track_lin_vel_xy`, wz uses `track_ang_vel_z` (SPEC: both terms). By
//!   default, if no env ends on that exact step the check waits for the
//!   first step on which one does (`missed_check = "wait"`); Isaac Lab
//!   skips it (`"skip"`), which at small batches with staggered episodes
//!   can stall the curriculum. `curriculum_rule = "forward_yaw"` is the
//!   RANDPOL authors' rule instead: one gate on `track_lin_vel_xy`, vx's
//!   upper end up by the step, wz = +/- the new vx upper end. As in Isaac
//!   Lab, the envs resetting on the promotion step already draw from the
//!   widened ranges.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use randpol_core::env::{EnvSpec, EpisodeExtras, SavedStepBuffers, StepBuffers, VecEnv};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use randpol_terrain::{TerrainCurriculum, TerrainMap};

use crate::config::{
    CommandConfig, CurriculumRule, Go2TaskConfig, MissedCheck, Range, TaskVariant,
};
use crate::mujoco_rs::mujoco_c;
use crate::mujoco_rs::prelude::*;
use crate::rewards::{self, NUM_TERMS, REWARD_TERMS, RewardInputs};
use crate::{DEFAULT_POSE, GO2_XML, Go2Ids, Go2Model, NUM_JOINTS, NUM_LEGS, TORQUE_LIMITS, names};

/// Policy observation width.
pub const OBS_DIM: usize = 45;
/// Critic observation width.
pub const CRITIC_OBS_DIM: usize = 60;
pub const ACTION_DIM: usize = NUM_JOINTS;

/// Policy observation layout (offsets into a row): base angular velocity x
/// 0.2, projected gravity, command, joint position - default, joint velocity
/// x 0.05, last action.
pub const OBS_ANG_VEL: usize = 0;
pub const OBS_GRAVITY: usize = 3;
pub const OBS_COMMAND: usize = 6;
pub const OBS_JOINT_POS: usize = 9;
pub const OBS_JOINT_VEL: usize = 21;
pub const OBS_LAST_ACTION: usize = 33;

/// Critic layout, in Unitree RL Lab's declaration order (go2-task-sources.md
/// A3): base linear velocity, then the policy terms without noise, with the
/// joint torques (x 0.01) placed before the last action.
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

/// Contact force (N) above which a body counts as touching (Isaac Lab's
/// contact sensor threshold and the termination/penalty thresholds).
pub const CONTACT_FORCE_THRESHOLD: f64 = 1.0;
/// Physics steps the contact-force history spans (Isaac Lab's
/// `history_length = 3`): contact terms take the maximum over them.
pub const CONTACT_HISTORY: usize = 3;
/// Tilt (rad) past which an episode ends: `acos(-g_z) > 0.8`.
pub const TILT_LIMIT: f64 = 0.8;

/// Termination causes, logged as `Episode_Termination/<name>`.
pub const TERMINATION_NAMES: [&str; 4] =
    ["time_out", "base_contact", "bad_orientation", "numerical"];
const TERM_TIME_OUT: usize = 0;
const TERM_BASE_CONTACT: usize = 1;
const TERM_BAD_ORIENTATION: usize = 2;
const TERM_NUMERICAL: usize = 3;

/// Ground-contact bodies of `undesired_contacts`, Isaac Lab's `Head_.*`,
/// `.*_hip`, `.*_thigh`, `.*_calf`: 2 head shapes, then hips, thighs and
/// calves per leg (the foot sphere on the calf body is not part of it).
const NUM_UNDESIRED: usize = 2 + 3 * NUM_LEGS;

const STATE_FORMAT: &str = "randpol-go2/v2";
/// MuJoCo state saved per env: everything `mj_step` reads, including the
/// solver's warm start, so a resumed run is bit-identical.
const MJ_STATE_SPEC: u32 = MjtState::mjSTATE_INTEGRATION as u32;

/// Unitree Go2HV torque-speed curve constants (go2-task-sources.md A5).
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

/// One model bucket's draws.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BucketParams {
    /// Sliding friction of every robot geom.
    pub friction: f64,
    pub restitution: f64,
    /// Mass added to the base (kg).
    pub base_mass_add: f64,
}

impl BucketParams {
    fn to_bits(self) -> [u64; 3] {
        [
            self.friction.to_bits(),
            self.restitution.to_bits(),
            self.base_mass_add.to_bits(),
        ]
    }

    fn from_bits(b: [u64; 3]) -> Self {
        Self {
            friction: f64::from_bits(b[0]),
            restitution: f64::from_bits(b[1]),
            base_mass_add: f64::from_bits(b[2]),
        }
    }
}

/// Current command ranges (the curriculum's state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandRanges {
    pub lin_vel_x: Range,
    pub ang_vel_z: Range,
}

/// One promotion: both ends move out by `step`, clamped to `limit`.
pub fn widen(range: Range, limit: Range, step: f64) -> Range {
    [
        (range[0] - step).max(limit[0]),
        (range[1] + step).min(limit[1]),
    ]
}

/// One promotion of the ForwardYaw rule: vx's upper end moves up by the
/// step (clamped to its limit), and the yaw range becomes +/- the new vx
/// upper end, clamped to the yaw limit.
pub fn forward_yaw_promotion(r: CommandRanges, cc: &CommandConfig) -> CommandRanges {
    let upper = (r.lin_vel_x[1] + cc.curriculum_step).min(cc.lin_vel_x_limit[1]);
    CommandRanges {
        lin_vel_x: [r.lin_vel_x[0], upper],
        ang_vel_z: [
            (-upper).max(cc.ang_vel_z_limit[0]),
            upper.min(cc.ang_vel_z_limit[1]),
        ],
    }
}

/// What each geom means to the task.
#[derive(Debug, Clone, Copy, PartialEq)]
enum GeomClass {
    Other,
    Foot(usize),
    /// The trunk: termination only.
    Trunk,
    /// A head shape: termination and one undesired-contact body.
    Head(usize),
    /// A hip, thigh or calf shape: one undesired-contact body.
    Limb(usize),
}

/// Read-only per-task constants the parallel passes share.
#[derive(Debug, Clone)]
struct Consts {
    cfg: Go2TaskConfig,
    physics_dt: f64,
    step_dt: f64,
    max_episode_steps: u32,
    weights: [f64; NUM_TERMS],
    soft_limits: [[f64; 2]; NUM_JOINTS],
    ids: Go2Ids,
    home_qpos: Vec<f64>,
    geom_class: Vec<GeomClass>,
    /// The heightfield of the rough variant (its tile origins and heights).
    terrain: Option<Arc<TerrainMap>>,
}

/// Per-env task state outside MuJoCo, all `f64` so it saves as bits in one
/// pass ([`EnvScalars::visit`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct EnvScalars {
    command: [f64; 3],
    command_time_left: f64,
    push_time_left: f64,
    /// The action applied in the last step (observed as "last action").
    action: [f64; NUM_JOINTS],
    /// Torques of the last physics step.
    tau: [f64; NUM_JOINTS],
    cur_air: [f64; NUM_LEGS],
    last_air: [f64; NUM_LEGS],
    cur_contact: [f64; NUM_LEGS],
    last_contact: [f64; NUM_LEGS],
    /// Weighted, dt-scaled reward sums of the running episode.
    episode_sums: [f64; NUM_TERMS],
    /// Tracking-error sums of the running command period.
    error_xy_sum: f64,
    error_yaw_sum: f64,
    error_steps: f64,
    /// Per-period mean errors finished since the serial pass last read them.
    error_xy_done: f64,
    error_yaw_done: f64,
    error_periods_done: f64,
    /// Sums of the finished periods' mean errors within the running
    /// episode, and their count (for [`EpisodeSummary`]).
    episode_error_xy: f64,
    episode_error_yaw: f64,
    episode_periods: f64,
    /// Policy steps of the running episode (unlike the time-out counter,
    /// it starts at 0 even after a randomized first reset).
    episode_steps: f64,
}

impl EnvScalars {
    fn visit(&mut self, f: &mut impl FnMut(&mut f64)) {
        let arrays: [&mut [f64]; 8] = [
            &mut self.command,
            &mut self.action,
            &mut self.tau,
            &mut self.cur_air,
            &mut self.last_air,
            &mut self.cur_contact,
            &mut self.last_contact,
            &mut self.episode_sums,
        ];
        for a in arrays {
            a.iter_mut().for_each(&mut *f);
        }
        for x in [
            &mut self.command_time_left,
            &mut self.push_time_left,
            &mut self.error_xy_sum,
            &mut self.error_yaw_sum,
            &mut self.error_steps,
            &mut self.error_xy_done,
            &mut self.error_yaw_done,
            &mut self.error_periods_done,
            &mut self.episode_error_xy,
            &mut self.episode_error_yaw,
            &mut self.episode_periods,
            &mut self.episode_steps,
        ] {
            f(x);
        }
    }

    fn num_f64() -> usize {
        let mut n = 0;
        Self::default().visit(&mut |_| n += 1);
        n
    }
}

/// One finished episode of one env, in the units of the batch logs: each
/// reward term's weighted sum / `episode_length_s` (as
/// `Episode_Reward/<term>`), and the command metrics as the mean over the
/// episode's command periods (as `Metrics/error_vel_*`). Evaluation reads
/// these per episode, where the batch logs only keep means.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EpisodeSummary {
    /// Policy steps in the episode.
    pub length: u32,
    /// Undiscounted return (sum of the step rewards).
    pub episode_return: f64,
    /// `[term]`, in [`REWARD_TERMS`] order.
    pub reward_terms: [f64; NUM_TERMS],
    pub error_vel_xy: f64,
    pub error_vel_yaw: f64,
    /// Termination causes, in [`TERMINATION_NAMES`] order.
    pub causes: [bool; 4],
}

impl EpisodeSummary {
    /// A term by its name in [`REWARD_TERMS`].
    pub fn reward_term(&self, name: &str) -> Option<f64> {
        REWARD_TERMS
            .iter()
            .position(|t| *t == name)
            .map(|k| self.reward_terms[k])
    }
}

/// What the physics pass reports to the serial pass.
#[derive(Debug, Clone, Copy, Default)]
struct StepOutcome {
    reward: f64,
    done: bool,
    causes: [bool; 4],
}

impl StepOutcome {
    fn terminated(&self) -> bool {
        self.causes[TERM_BASE_CONTACT]
            || self.causes[TERM_BAD_ORIENTATION]
            || self.causes[TERM_NUMERICAL]
    }
}

/// Each env's MuJoCo data, on its bucket's shared model.
pub type Data = MjData<Arc<MjModel>>;

struct EnvSlot {
    data: Data,
    /// The episode that ended last (valid from the step it ended on).
    last_episode: EpisodeSummary,
    /// Where the episode spawns: the terrain tile's origin (world xyz), or
    /// the world origin on the flat variant. Set by the serial pass before
    /// a reset reads it.
    origin: [f64; 3],
    rng: ChaCha8Rng,
    /// Steps counted towards the time-out (may start above 0).
    elapsed: u32,
    standing: bool,
    s: EnvScalars,
    out: StepOutcome,
}

/// Batch-wide logs accumulated between [`VecEnv::drain_extras`] calls.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Logs {
    #[serde(with = "bits_array")]
    reward_sums: [f64; NUM_TERMS],
    episodes: u64,
    terminations: [u64; 4],
    #[serde(with = "bits")]
    error_xy: f64,
    #[serde(with = "bits")]
    error_yaw: f64,
    error_periods: u64,
}

/// Serde adapters writing `f64` as its IEEE bits.
mod bits {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u64(x.to_bits())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        u64::deserialize(d).map(f64::from_bits)
    }
}

mod bits_array {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer, const N: usize>(x: &[f64; N], s: S) -> Result<S::Ok, S::Error> {
        x.iter()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>()
            .serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<[f64; N], D::Error> {
        let v = Vec::<u64>::deserialize(d)?;
        let n = v.len();
        let arr: [u64; N] = v
            .try_into()
            .map_err(|_| serde::de::Error::invalid_length(n, &"one value per reward term"))?;
        Ok(arr.map(f64::from_bits))
    }
}

/// The Go2 velocity-tracking task, on a plane or on the paper's terrain.
pub struct Go2VecEnv {
    c: Consts,
    /// Terrain levels (rough variant only); updated in the serial pass.
    terrain_curriculum: Option<TerrainCurriculum>,
    /// Scratch for the terrain curriculum's batch update, kept so a step
    /// allocates nothing.
    curriculum_scratch: CurriculumScratch,
    base_model: MjModel,
    buckets: Vec<BucketParams>,
    models: Vec<Arc<MjModel>>,
    envs: Vec<EnvSlot>,
    buffers: StepBuffers,
    pool: Arc<rayon::ThreadPool>,
    /// Smallest piece of the batch a worker takes.
    min_chunk: usize,
    ranges: CommandRanges,
    common_step: u64,
    curriculum_pending: bool,
    logs: Logs,
}

fn uniform(rng: &mut ChaCha8Rng, r: Range) -> f64 {
    r[0] + (r[1] - r[0]) * rng.random::<f64>()
}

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
struct BaseState {
    lin_vel_b: [f64; 3],
    ang_vel_b: [f64; 3],
    gravity_b: [f64; 3],
}

fn base_state(d: &Data, ids: &Go2Ids) -> BaseState {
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

fn mujoco_warned(d: &Data) -> bool {
    let w = &d.ffi().warning;
    [
        MjtWarning::mjWARN_BADQPOS,
        MjtWarning::mjWARN_BADQVEL,
        MjtWarning::mjWARN_BADQACC,
        MjtWarning::mjWARN_BADCTRL,
    ]
    .iter()
    .any(|&k| w[k as usize].number > 0)
}

fn state_finite(d: &Data) -> bool {
    d.qpos().iter().all(|x| x.is_finite())
        && d.qvel().iter().all(|x| x.is_finite())
        && d.qacc().iter().all(|x| x.is_finite())
}

impl Consts {
    /// The PD law (and limits) for one joint.
    #[inline]
    fn torque(&self, i: usize, target: f64, q: f64, qd: f64) -> f64 {
        let tau = self.cfg.kp * (target - q) - self.cfg.kd * qd;
        let mut lim = TORQUE_LIMITS[i];
        if self.cfg.torque_speed_curve {
            lim = lim.min(torque_speed_limit(tau, qd));
        }
        tau.clamp(-lim, lim)
    }
}

/// The physics pass of one env: returns after the step's rewards and
/// termination flags are in `slot.out`.
fn physics_step(slot: &mut EnvSlot, c: &Consts, action: &[f32]) {
    let ids = &c.ids;
    let prev_action = slot.s.action;
    let mut act = [0.0; NUM_JOINTS];
    let mut finite = true;
    for (a, &x) in act.iter_mut().zip(action) {
        *a = f64::from(x);
        finite &= a.is_finite();
    }
    let target: [f64; NUM_JOINTS] =
        std::array::from_fn(|i| c.cfg.action_scale * act[i] + DEFAULT_POSE[i]);

    let mut base_force = 0.0_f64;
    let mut undesired = [0.0_f64; NUM_UNDESIRED];
    let mut foot_hist = [0.0_f64; NUM_LEGS];
    let dec = c.cfg.decimation;
    let d = &mut slot.data;
    let mut bad = !finite;
    for k in 0..dec {
        if bad {
            break;
        }
        for (i, &t) in target.iter().enumerate() {
            let q = d.qpos()[ids.joint_qpos_adr[i]];
            let qd = d.qvel()[ids.joint_dof_adr[i]];
            let tau = c.torque(i, t, q, qd);
            slot.s.tau[i] = tau;
            d.ctrl_mut()[ids.actuators[i]] = tau;
        }
        d.step();
        if mujoco_warned(d) || !state_finite(d) {
            bad = true;
            break;
        }
        let in_history = k + CONTACT_HISTORY >= dec;
        let mut foot_now = [0.0_f64; NUM_LEGS];
        for (ci, con) in d.contact().iter().enumerate() {
            let (g1, g2) = (con.geom1 as usize, con.geom2 as usize);
            let other = if g1 == ids.floor_geom {
                g2
            } else if g2 == ids.floor_geom {
                g1
            } else {
                continue;
            };
            let class = c.geom_class[other];
            if class == GeomClass::Other {
                continue;
            }
            let f = d.contact_force(ci);
            let f = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
            match class {
                GeomClass::Foot(l) => foot_now[l] += f,
                GeomClass::Trunk if in_history => base_force = base_force.max(f),
                GeomClass::Head(u) if in_history => {
                    base_force = base_force.max(f);
                    undesired[u] = undesired[u].max(f);
                }
                GeomClass::Limb(u) if in_history => undesired[u] = undesired[u].max(f),
                _ => {}
            }
        }
        // Isaac Lab's contact sensor air/contact timers, per physics step.
        let s = &mut slot.s;
        for l in 0..NUM_LEGS {
            let contact = foot_now[l] > CONTACT_FORCE_THRESHOLD;
            if in_history {
                foot_hist[l] = foot_hist[l].max(foot_now[l]);
            }
            let dt = c.physics_dt;
            if contact && s.cur_air[l] > 0.0 {
                s.last_air[l] = s.cur_air[l] + dt;
            }
            if !contact && s.cur_contact[l] > 0.0 {
                s.last_contact[l] = s.cur_contact[l] + dt;
            }
            s.cur_air[l] = if contact { 0.0 } else { s.cur_air[l] + dt };
            s.cur_contact[l] = if contact { s.cur_contact[l] + dt } else { 0.0 };
        }
    }

    slot.s.action = act;
    slot.elapsed += 1;
    slot.s.episode_steps += 1.0;
    let mut out = StepOutcome::default();
    if bad {
        out.causes[TERM_NUMERICAL] = true;
        out.done = true;
        slot.out = out;
        return;
    }

    let d = &slot.data;
    let b = base_state(d, ids);
    let mut x = RewardInputs {
        command: slot.s.command,
        lin_vel_b: b.lin_vel_b,
        ang_vel_b: b.ang_vel_b,
        gravity_b: b.gravity_b,
        q_default: DEFAULT_POSE,
        tau: slot.s.tau,
        action: act,
        prev_action,
        soft_limits: c.soft_limits,
        last_air_time: slot.s.last_air,
        last_contact_time: slot.s.last_contact,
        ..Default::default()
    };
    let (qp, qv, qa) = (d.qpos(), d.qvel(), d.qacc());
    for i in 0..NUM_JOINTS {
        x.q[i] = qp[ids.joint_qpos_adr[i]];
        x.qd[i] = qv[ids.joint_dof_adr[i]];
        x.qdd[i] = qa[ids.joint_dof_adr[i]];
    }
    for (l, &hist) in foot_hist.iter().enumerate() {
        let cc = slot.s.cur_contact[l];
        // Isaac Lab's `compute_first_contact(step_dt)`: touched down within
        // the last policy step.
        x.first_contact[l] = cc > 0.0 && cc < c.step_dt + 1e-8;
        x.foot_contact[l] = hist > CONTACT_FORCE_THRESHOLD;
        if x.foot_contact[l] {
            let mut vel = [0.0; 6];
            // SAFETY: both pointers come from live wrappers of the same
            // model/data pair, and the geom id was resolved on this model.
            unsafe {
                mujoco_c::mj_objectVelocity(
                    d.model().ffi(),
                    d.ffi(),
                    MjtObj::mjOBJ_GEOM as i32,
                    ids.foot_geoms[l] as i32,
                    &mut vel,
                    0,
                );
            }
            x.foot_speed_xy[l] = (vel[3] * vel[3] + vel[4] * vel[4]).sqrt();
        }
    }
    x.undesired_contacts = undesired
        .iter()
        .filter(|&&f| f > CONTACT_FORCE_THRESHOLD)
        .count() as u32;

    let terms = rewards::compute(&x);
    let mut reward = 0.0;
    for ((sum, term), w) in slot.s.episode_sums.iter_mut().zip(terms).zip(c.weights) {
        let r = term * w * c.step_dt;
        *sum += r;
        reward += r;
    }
    out.reward = reward;

    // Command metrics of the running period.
    let cmd = slot.s.command;
    slot.s.error_xy_sum +=
        ((cmd[0] - b.lin_vel_b[0]).powi(2) + (cmd[1] - b.lin_vel_b[1]).powi(2)).sqrt();
    slot.s.error_yaw_sum += (cmd[2] - b.ang_vel_b[2]).abs();
    slot.s.error_steps += 1.0;

    out.causes[TERM_TIME_OUT] = slot.elapsed >= c.max_episode_steps;
    out.causes[TERM_BASE_CONTACT] = base_force > CONTACT_FORCE_THRESHOLD;
    out.causes[TERM_BAD_ORIENTATION] = (-b.gravity_b[2]).clamp(-1.0, 1.0).acos() > TILT_LIMIT;
    out.done = out.causes.iter().any(|&x| x);
    slot.out = out;
}

fn flush_command_period(s: &mut EnvScalars) {
    if s.error_steps > 0.0 {
        let (xy, yaw) = (
            s.error_xy_sum / s.error_steps,
            s.error_yaw_sum / s.error_steps,
        );
        s.error_xy_done += xy;
        s.error_yaw_done += yaw;
        s.error_periods_done += 1.0;
        s.episode_error_xy += xy;
        s.episode_error_yaw += yaw;
        s.episode_periods += 1.0;
    }
    s.error_xy_sum = 0.0;
    s.error_yaw_sum = 0.0;
    s.error_steps = 0.0;
}

fn resample_command(slot: &mut EnvSlot, c: &Consts, ranges: &CommandRanges) {
    flush_command_period(&mut slot.s);
    let vx = uniform(&mut slot.rng, ranges.lin_vel_x);
    let wz = uniform(&mut slot.rng, ranges.ang_vel_z);
    slot.standing = slot.rng.random::<f64>() < c.cfg.commands.standing_fraction;
    slot.s.command = if slot.standing {
        [0.0; 3]
    } else {
        [vx, 0.0, wz]
    };
    slot.s.command_time_left = c.cfg.commands.resampling_time_s;
}

/// Starts a new episode in `slot`: pose, joint velocities, commands, timers.
fn reset_slot(slot: &mut EnvSlot, c: &Consts, ranges: &CommandRanges) {
    let r = &c.cfg.randomization;
    let ids = &c.ids;
    let d = &mut slot.data;
    d.reset();
    d.qpos_mut().copy_from_slice(&c.home_qpos);
    let (mut dx, mut dy, mut yaw) = (0.0, 0.0, 0.0);
    if r.reset_pose {
        dx = uniform(&mut slot.rng, r.reset_xy_range);
        dy = uniform(&mut slot.rng, r.reset_xy_range);
        yaw = uniform(&mut slot.rng, r.reset_yaw_range);
    }
    let a = ids.root_qpos_adr;
    let qp = d.qpos_mut();
    // The terrain crate puts a tile's origin at the highest sample within
    // 1 m of its centre, and the offsets stay within 0.5 m, so no foot
    // starts inside the ground.
    qp[a] += slot.origin[0] + dx;
    qp[a + 1] += slot.origin[1] + dy;
    qp[a + 2] += slot.origin[2];
    let (s, co) = (0.5 * yaw).sin_cos();
    qp[a + 3..a + 7].copy_from_slice(&[co, 0.0, 0.0, s]);
    if r.reset_joint_vel {
        for i in 0..NUM_JOINTS {
            let v = uniform(&mut slot.rng, r.reset_joint_vel_range);
            d.qvel_mut()[ids.joint_dof_adr[i]] = v;
        }
    }
    d.forward();

    // Keep the finished periods' metrics for the serial pass.
    let (ex, ey, en) = (
        slot.s.error_xy_done,
        slot.s.error_yaw_done,
        slot.s.error_periods_done,
    );
    let error_xy_sum = slot.s.error_xy_sum;
    let error_yaw_sum = slot.s.error_yaw_sum;
    let error_steps = slot.s.error_steps;
    slot.s = EnvScalars {
        error_xy_done: ex,
        error_yaw_done: ey,
        error_periods_done: en,
        error_xy_sum,
        error_yaw_sum,
        error_steps,
        ..Default::default()
    };
    slot.elapsed = 0;
    resample_command(slot, c, ranges);
    // That flush closed the previous episode's last period.
    slot.s.episode_error_xy = 0.0;
    slot.s.episode_error_yaw = 0.0;
    slot.s.episode_periods = 0.0;
    slot.s.push_time_left = uniform(&mut slot.rng, r.push_interval_s);
}

/// Command timers, pushes and observations: the end of every env's step.
fn finish_step(
    slot: &mut EnvSlot,
    c: &Consts,
    ranges: &CommandRanges,
    obs: &mut [f32],
    critic: &mut [f32],
) {
    slot.s.command_time_left -= c.step_dt;
    if slot.s.command_time_left <= 0.0 {
        resample_command(slot, c, ranges);
    }
    let r = &c.cfg.randomization;
    if r.push {
        slot.s.push_time_left -= c.step_dt;
        if slot.s.push_time_left <= 1e-6 {
            let vx = uniform(&mut slot.rng, r.push_velocity_range);
            let vy = uniform(&mut slot.rng, r.push_velocity_range);
            let v = c.ids.root_dof_adr;
            let qv = slot.data.qvel_mut();
            qv[v] += vx;
            qv[v + 1] += vy;
            slot.s.push_time_left = uniform(&mut slot.rng, r.push_interval_s);
        }
    }
    write_obs(slot, c, obs, critic);
}

fn write_obs(slot: &mut EnvSlot, c: &Consts, obs: &mut [f32], critic: &mut [f32]) {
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
        put(obs, OBS_COMMAND + k, slot.s.command[k], 1.0);
        put(critic, CRITIC_COMMAND + k, slot.s.command[k], 1.0);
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
        put(obs, OBS_LAST_ACTION + i, slot.s.action[i], 1.0);
        put(critic, CRITIC_LAST_ACTION + i, slot.s.action[i], 1.0);
        put(critic, CRITIC_TORQUE + i, slot.s.tau[i], TORQUE_SCALE);
    }
}

#[derive(Default)]
struct CurriculumScratch {
    env_ids: Vec<usize>,
    walked: Vec<f64>,
    commanded: Vec<f64>,
}

/// The Go2 MJCF with its plane swapped for `map`'s heightfield, under the
/// same geom name, so every contact rule keyed on the floor applies as is.
/// The heights are copied into `hfield_data` after compiling: as XML text
/// they would be ~20 MB to parse.
pub fn terrain_model(map: &TerrainMap) -> Result<Go2Model, String> {
    const PLANE: &str =
        r#"<geom name="floor" type="plane" size="0 0 0.05" contype="1" conaffinity="0"/>"#;
    if !GO2_XML.contains(PLANE) {
        return Err("go2: the MJCF's floor geom changed; update terrain_model".into());
    }
    let hf = map.mujoco_hfield();
    let geom = hf.mjcf_geom(
        names::FLOOR_GEOM,
        "terrain",
        r#"contype="1" conaffinity="0""#,
    );
    let xml = GO2_XML.replacen(PLANE, &geom, 1).replacen(
        "<worldbody>",
        &format!("<asset>{}</asset>\n  <worldbody>", hf.mjcf_asset("terrain")),
        1,
    );
    let mut go2 = Go2Model::from_xml_str(&xml)?;
    let adr = usize::try_from(go2.model.hfield_adr()[0]).map_err(|e| e.to_string())?;
    let dst = &mut go2.model.hfield_data_mut()[adr..adr + hf.data.len()];
    dst.copy_from_slice(&hf.data);
    Ok(go2)
}

/// Builds one bucket's model from the base model.
fn bucket_model(
    base: &MjModel,
    ids: &Go2Ids,
    cfg: &Go2TaskConfig,
    p: &BucketParams,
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
            m.geom_friction_mut()[g][0] = p.friction;
        }
        if r.restitution {
            m.geom_solref_mut()[g][1] = restitution_to_dampratio(p.restitution);
        }
    }
    if r.base_mass {
        let b = ids.base_body;
        let m0 = m.body_mass()[b];
        let m1 = m0 + p.base_mass_add;
        m.body_mass_mut()[b] = m1;
        // Isaac Lab's `recompute_inertia`: the same shape, denser.
        let ratio = m1 / m0;
        for v in m.body_inertia_mut()[b].iter_mut() {
            *v *= ratio;
        }
    }
    // SAFETY: a scratch mjData made for this very model; mj_setConst
    // recomputes the derived constants (subtree masses, inverse weights)
    // that the changed masses feed, and the scratch is freed right after.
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
    /// Builds the task and resets it with seed 0.
    pub fn new(cfg: &Go2TaskConfig) -> Result<Self, String> {
        cfg.validate()?;
        let terrain = match cfg.variant {
            TaskVariant::Flat => None,
            TaskVariant::Rough => Some(Arc::new(
                TerrainMap::generate(&cfg.terrain).map_err(|e| format!("go2 config: {e}"))?,
            )),
        };
        let go2 = match &terrain {
            None => Go2Model::load()?,
            Some(map) => terrain_model(map)?,
        };
        let (base_model, ids) = (go2.model, go2.ids);
        let physics_dt = base_model.opt().timestep;
        let step_dt = cfg.step_dt(physics_dt);
        let max_episode_steps = (cfg.episode_length_s / step_dt - 1e-9).ceil() as u32;
        let nq = usize::try_from(base_model.nq()).map_err(|e| e.to_string())?;
        let home_qpos = base_model.key_qpos()[ids.home_key * nq..(ids.home_key + 1) * nq].to_vec();

        let ngeom = usize::try_from(base_model.ngeom()).map_err(|e| e.to_string())?;
        let mut geom_class = vec![GeomClass::Other; ngeom];
        geom_class[ids.trunk_geom] = GeomClass::Trunk;
        for (u, &g) in ids.head_geoms.iter().enumerate() {
            geom_class[g] = GeomClass::Head(u);
        }
        for l in 0..NUM_LEGS {
            geom_class[ids.foot_geoms[l]] = GeomClass::Foot(l);
            geom_class[ids.hip_geoms[l]] = GeomClass::Limb(2 + l);
            geom_class[ids.thigh_geoms[l]] = GeomClass::Limb(2 + NUM_LEGS + l);
            for &g in &ids.calf_geoms[l] {
                geom_class[g] = GeomClass::Limb(2 + 2 * NUM_LEGS + l);
            }
        }
        let hard: [[f64; 2]; NUM_JOINTS] =
            std::array::from_fn(|i| base_model.jnt_range()[ids.joints[i]]);

        let pool = Arc::new(
            rayon::ThreadPoolBuilder::new()
                .num_threads(cfg.threads)
                .build()
                .map_err(|e| format!("go2: could not start the worker threads: {e}"))?,
        );
        let threads = pool.current_num_threads().max(1);
        let n = cfg.num_envs;
        let c = Consts {
            cfg: cfg.clone(),
            physics_dt,
            step_dt,
            max_episode_steps,
            weights: cfg.rewards.as_array(),
            soft_limits: rewards::soft_limits(&hard),
            ids,
            home_qpos,
            geom_class,
            terrain,
        };
        let model0 = Arc::new(base_model.clone());
        let envs = (0..n)
            .map(|_| EnvSlot {
                data: MjData::new(model0.clone()),
                last_episode: EpisodeSummary::default(),
                origin: [0.0; 3],
                rng: ChaCha8Rng::seed_from_u64(0),
                elapsed: 0,
                standing: false,
                s: EnvScalars::default(),
                out: StepOutcome::default(),
            })
            .collect();
        let ranges = CommandRanges {
            lin_vel_x: cfg.commands.lin_vel_x_init,
            ang_vel_z: cfg.commands.ang_vel_z_init,
        };
        let mut env = Self {
            c,
            terrain_curriculum: None,
            curriculum_scratch: CurriculumScratch {
                env_ids: Vec::with_capacity(n),
                walked: Vec::with_capacity(n),
                commanded: Vec::with_capacity(n),
            },
            base_model,
            buckets: Vec::new(),
            models: vec![model0],
            envs,
            buffers: StepBuffers::new(n, OBS_DIM, CRITIC_OBS_DIM),
            pool,
            min_chunk: (n / (4 * threads)).max(1),
            ranges,
            common_step: 0,
            curriculum_pending: false,
            logs: Logs::default(),
        };
        env.reset(0, false);
        Ok(env)
    }

    pub fn config(&self) -> &Go2TaskConfig {
        &self.c.cfg
    }

    /// Policy step length (s).
    pub fn step_dt(&self) -> f64 {
        self.c.step_dt
    }

    pub fn ids(&self) -> &Go2Ids {
        &self.c.ids
    }

    /// Env `i`'s MuJoCo data (for tests, evaluation and viewers).
    pub fn data(&self, i: usize) -> &MjData<Arc<MjModel>> {
        &self.envs[i].data
    }

    /// Mutable access to env `i`'s MuJoCo data. Call
    /// [`Go2VecEnv::refresh_observations`] after editing the state so the
    /// buffers match it.
    pub fn data_mut(&mut self, i: usize) -> &mut MjData<Arc<MjModel>> {
        &mut self.envs[i].data
    }

    pub fn command(&self, i: usize) -> [f64; 3] {
        self.envs[i].s.command
    }

    /// Sets env `i`'s command until its next resampling.
    pub fn set_command(&mut self, i: usize, command: [f64; 3]) {
        self.envs[i].s.command = command;
    }

    /// The action env `i` applied last (its "last action" observation).
    pub fn last_action(&self, i: usize) -> [f64; NUM_JOINTS] {
        self.envs[i].s.action
    }

    pub fn set_last_action(&mut self, i: usize, a: [f64; NUM_JOINTS]) {
        self.envs[i].s.action = a;
    }

    /// Env `i`'s feet (FL FR RL RR): the last completed air time and the
    /// last completed contact time (s), as Isaac Lab's contact sensor keeps them.
    pub fn feet_last_air_and_contact_time(&self, i: usize) -> ([f64; NUM_LEGS], [f64; NUM_LEGS]) {
        (self.envs[i].s.last_air, self.envs[i].s.last_contact)
    }

    /// Torques of env `i`'s last physics step.
    pub fn applied_torques(&self, i: usize) -> [f64; NUM_JOINTS] {
        self.envs[i].s.tau
    }

    pub fn set_applied_torques(&mut self, i: usize, tau: [f64; NUM_JOINTS]) {
        self.envs[i].s.tau = tau;
    }

    /// Env `i`'s time-out counter.
    pub fn episode_step(&self, i: usize) -> usize {
        self.envs[i].elapsed as usize
    }

    pub fn command_ranges(&self) -> CommandRanges {
        self.ranges
    }

    pub fn set_command_ranges(&mut self, r: CommandRanges) {
        self.ranges = r;
    }

    /// The model-field draws of every bucket (env `i` uses `i % len`).
    pub fn buckets(&self) -> &[BucketParams] {
        &self.buckets
    }

    /// Env `i`'s model (its bucket's).
    pub fn model(&self, i: usize) -> &MjModel {
        self.envs[i].data.model()
    }

    /// Env `i`'s shared model (its bucket's), to build more data on it.
    pub fn shared_model(&self, i: usize) -> Arc<MjModel> {
        self.models[i % self.models.len()].clone()
    }

    /// Rewrites every observation from the current states (drawing fresh
    /// noise where it is on), without stepping.
    pub fn refresh_observations(&mut self) {
        let c = &self.c;
        for (i, slot) in self.envs.iter_mut().enumerate() {
            write_obs(
                slot,
                c,
                &mut self.buffers.obs[i * OBS_DIM..(i + 1) * OBS_DIM],
                &mut self.buffers.critic_obs[i * CRITIC_OBS_DIM..(i + 1) * CRITIC_OBS_DIM],
            );
        }
    }

    fn draw_buckets(&mut self, seed: u64) -> Result<(), String> {
        let r = &self.c.cfg.randomization;
        let nb = if r.touches_model() {
            r.model_buckets.min(self.c.cfg.num_envs)
        } else {
            1
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(u64::MAX);
        let buckets: Vec<BucketParams> = (0..nb)
            .map(|_| BucketParams {
                friction: uniform(&mut rng, r.friction_range),
                restitution: uniform(&mut rng, r.restitution_range),
                base_mass_add: uniform(&mut rng, r.base_mass_add_range),
            })
            .collect();
        self.install_buckets(buckets)
    }

    fn install_buckets(&mut self, buckets: Vec<BucketParams>) -> Result<(), String> {
        if buckets == self.buckets && !self.models.is_empty() {
            return Ok(());
        }
        let c = &self.c;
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

    /// The serial pass: logs and curriculum from the envs that finished.
    fn collect(&mut self) {
        self.common_step += 1;
        let cc = &self.c.cfg.commands;
        if cc.curriculum
            && self
                .common_step
                .is_multiple_of(cc.curriculum_interval_steps as u64)
        {
            self.curriculum_pending = true;
        }
        let len_s = self.c.cfg.episode_length_s;
        let root = self.c.ids.root_qpos_adr;
        let terrain = self.terrain_curriculum.is_some();
        let sc = &mut self.curriculum_scratch;
        sc.env_ids.clear();
        sc.walked.clear();
        sc.commanded.clear();
        let mut done = 0u64;
        let mut lin = 0.0;
        let mut ang = 0.0;
        for (i, slot) in self.envs.iter_mut().enumerate() {
            let o = slot.out;
            self.buffers.rewards[i] = o.reward as f32;
            let term = o.terminated();
            self.buffers.terminated[i] = u8::from(o.done && term);
            self.buffers.truncated[i] = u8::from(o.done && !term);
            if o.done {
                done += 1;
                let st = &slot.s;
                let (mut exy, mut eyaw, mut np) = (
                    st.episode_error_xy,
                    st.episode_error_yaw,
                    st.episode_periods,
                );
                if st.error_steps > 0.0 {
                    exy += st.error_xy_sum / st.error_steps;
                    eyaw += st.error_yaw_sum / st.error_steps;
                    np += 1.0;
                }
                let np = np.max(1.0);
                let ep = EpisodeSummary {
                    length: st.episode_steps as u32,
                    episode_return: st.episode_sums.iter().sum(),
                    reward_terms: st.episode_sums.map(|x| x / len_s),
                    error_vel_xy: exy / np,
                    error_vel_yaw: eyaw / np,
                    causes: o.causes,
                };
                for (sum, term) in self.logs.reward_sums.iter_mut().zip(ep.reward_terms) {
                    *sum += term;
                }
                lin += ep.reward_terms[rewards::TRACK_LIN];
                ang += ep.reward_terms[rewards::TRACK_ANG];
                for (k, &hit) in o.causes.iter().enumerate() {
                    self.logs.terminations[k] += u64::from(hit);
                }
                slot.last_episode = ep;
                if terrain {
                    // The terrain curriculum's inputs (Isaac Lab's
                    // `terrain_levels_vel`): distance from the tile origin,
                    // and |command| x the nominal episode length. A diverged
                    // env (numerical reset) has no meaningful position: NaN
                    // compares false, so its level stays.
                    let qp = slot.data.qpos();
                    let (dx, dy) = (qp[root] - slot.origin[0], qp[root + 1] - slot.origin[1]);
                    let cmd = slot.s.command;
                    sc.env_ids.push(i);
                    sc.walked.push((dx * dx + dy * dy).sqrt());
                    sc.commanded
                        .push((cmd[0] * cmd[0] + cmd[1] * cmd[1]).sqrt() * len_s);
                }
            }
        }
        self.logs.episodes += done;
        if self.curriculum_pending && done > 0 {
            self.curriculum_pending = false;
            let (lin, ang) = (lin / done as f64, ang / done as f64);
            let w = &self.c.cfg.rewards;
            let lin_passed = lin > cc.promotion_threshold * w.track_lin_vel_xy;
            match cc.curriculum_rule {
                CurriculumRule::PerTerm => {
                    if lin_passed {
                        self.ranges.lin_vel_x = widen(
                            self.ranges.lin_vel_x,
                            cc.lin_vel_x_limit,
                            cc.curriculum_step,
                        );
                    }
                    if ang > cc.promotion_threshold * w.track_ang_vel_z {
                        self.ranges.ang_vel_z = widen(
                            self.ranges.ang_vel_z,
                            cc.ang_vel_z_limit,
                            cc.curriculum_step,
                        );
                    }
                }
                CurriculumRule::ForwardYaw => {
                    if lin_passed {
                        self.ranges = forward_yaw_promotion(self.ranges, cc);
                    }
                }
            }
        }
        if cc.missed_check == MissedCheck::Skip {
            self.curriculum_pending = false;
        }
        self.update_terrain_levels();
    }

    /// Applies the terrain curriculum to the episodes the serial pass
    /// collected (promote past half a tile, demote below half the commanded
    /// distance), then sets their new origins for the resets that follow.
    fn update_terrain_levels(&mut self) {
        let Some(tc) = self.terrain_curriculum.as_mut() else {
            return;
        };
        let sc = &self.curriculum_scratch;
        tc.update(&sc.env_ids, &sc.walked, &sc.commanded);
        for &i in &sc.env_ids {
            self.envs[i].origin = tc.env_origin(i);
        }
    }

    /// The last finished episode of env `i` (read it on the step it ended:
    /// the next end overwrites it).
    pub fn last_episode(&self, i: usize) -> &EpisodeSummary {
        &self.envs[i].last_episode
    }

    /// Terrain level of every env (rough variant), for tests and logs.
    pub fn terrain_levels(&self) -> Option<&[usize]> {
        self.terrain_curriculum.as_ref().map(|t| t.levels())
    }

    /// The terrain map (rough variant).
    pub fn terrain(&self) -> Option<&TerrainMap> {
        self.c.terrain.as_deref()
    }

    /// Env `i`'s spawn origin (world xyz).
    pub fn origin(&self, i: usize) -> [f64; 3] {
        self.envs[i].origin
    }

    /// Runs on a pool worker: the parallel passes split without queueing
    /// through the injector.
    fn step_in_pool(&mut self, actions: &[f32]) {
        let c = &self.c;
        let min_chunk = self.min_chunk;
        self.envs
            .par_iter_mut()
            .zip(actions.par_chunks(ACTION_DIM))
            .with_min_len(min_chunk)
            .for_each(|(slot, a)| physics_step(slot, c, a));
        self.collect();
        let c = &self.c;
        let ranges = self.ranges;
        self.envs
            .par_iter_mut()
            .zip(self.buffers.obs.par_chunks_mut(OBS_DIM))
            .zip(self.buffers.critic_obs.par_chunks_mut(CRITIC_OBS_DIM))
            .with_min_len(min_chunk)
            .for_each(|((slot, o), co)| {
                if slot.out.done {
                    reset_slot(slot, c, &ranges);
                }
                finish_step(slot, c, &ranges, o, co);
            });
        self.collect_metrics();
    }

    fn collect_metrics(&mut self) {
        for slot in &mut self.envs {
            let s = &mut slot.s;
            if s.error_periods_done > 0.0 {
                self.logs.error_xy += s.error_xy_done;
                self.logs.error_yaw += s.error_yaw_done;
                self.logs.error_periods += s.error_periods_done as u64;
                s.error_xy_done = 0.0;
                s.error_yaw_done = 0.0;
                s.error_periods_done = 0.0;
            }
        }
    }
}

impl VecEnv for Go2VecEnv {
    fn spec(&self) -> EnvSpec {
        EnvSpec {
            num_envs: self.c.cfg.num_envs,
            obs_dim: OBS_DIM,
            critic_obs_dim: CRITIC_OBS_DIM,
            action_dim: ACTION_DIM,
            max_episode_steps: self.c.max_episode_steps as usize,
        }
    }

    fn reset(&mut self, seed: u64, random_episode_length: bool) {
        if let Err(e) = self.draw_buckets(seed) {
            // Only an allocation failure inside MuJoCo gets here.
            panic!("{e}");
        }
        self.ranges = CommandRanges {
            lin_vel_x: self.c.cfg.commands.lin_vel_x_init,
            ang_vel_z: self.c.cfg.commands.ang_vel_z_init,
        };
        let n = self.c.cfg.num_envs;
        // Its own stream of the run seed: levels and columns must not shift
        // when the per-env streams change.
        self.terrain_curriculum = self
            .c
            .terrain
            .as_ref()
            .map(|map| TerrainCurriculum::new(map, n, seed ^ 0x7465_7272_6169_6e00));
        for (i, slot) in self.envs.iter_mut().enumerate() {
            slot.origin = match &self.terrain_curriculum {
                Some(tc) => tc.env_origin(i),
                None => [0.0; 3],
            };
        }
        let c = &self.c;
        let ranges = self.ranges;
        let max = c.max_episode_steps;
        let min_chunk = self.min_chunk;
        let envs = &mut self.envs;
        let obs = &mut self.buffers.obs;
        let critic = &mut self.buffers.critic_obs;
        self.pool.install(|| {
            envs.par_iter_mut()
                .zip(obs.par_chunks_mut(OBS_DIM))
                .zip(critic.par_chunks_mut(CRITIC_OBS_DIM))
                .enumerate()
                .with_min_len(min_chunk)
                .for_each(|(i, ((slot, o), co))| {
                    slot.rng = ChaCha8Rng::seed_from_u64(seed);
                    slot.rng.set_stream(i as u64);
                    // Cleared first so the reset flushes no command period
                    // of a previous run into the logs.
                    slot.s = EnvScalars::default();
                    reset_slot(slot, c, &ranges);
                    if random_episode_length {
                        // Staggered counters keep the batch's time-outs from
                        // all landing on the same step.
                        slot.elapsed = slot.rng.random_range(0..max);
                    }
                    slot.out = StepOutcome::default();
                    write_obs(slot, c, o, co);
                });
        });
        self.buffers.rewards.fill(0.0);
        self.buffers.terminated.fill(0);
        self.buffers.truncated.fill(0);
        self.common_step = 0;
        self.curriculum_pending = false;
        self.logs = Logs::default();
    }

    fn step(&mut self, actions: &[f32]) {
        let n = self.c.cfg.num_envs;
        assert_eq!(
            actions.len(),
            n * ACTION_DIM,
            "go2: expected {} actions ([num_envs, 12]), got {}",
            n * ACTION_DIM,
            actions.len()
        );
        // One entry into the pool per step, the serial pass included: each
        // `install` from outside queues a job in rayon's injector, whose
        // block list allocates every 63 jobs.
        let pool = Arc::clone(&self.pool);
        pool.install(|| self.step_in_pool(actions));
    }

    fn buffers(&self) -> &StepBuffers {
        &self.buffers
    }

    fn drain_extras(&mut self, out: &mut EpisodeExtras) {
        let l = &self.logs;
        if l.episodes > 0 {
            for (t, name) in REWARD_TERMS.iter().enumerate() {
                out.add_weighted(
                    &format!("Episode_Reward/{name}"),
                    l.reward_sums[t],
                    l.episodes,
                );
            }
            for (k, name) in TERMINATION_NAMES.iter().enumerate() {
                out.add_weighted(
                    &format!("Episode_Termination/{name}"),
                    l.terminations[k] as f64,
                    l.episodes,
                );
            }
        }
        if l.error_periods > 0 {
            out.add_weighted("Metrics/error_vel_xy", l.error_xy, l.error_periods);
            out.add_weighted("Metrics/error_vel_yaw", l.error_yaw, l.error_periods);
        }
        let r = self.ranges;
        out.set("Curriculum/lin_vel_x_max", r.lin_vel_x[1]);
        out.set("Curriculum/ang_vel_z_max", r.ang_vel_z[1]);
        if let Some(tc) = &self.terrain_curriculum {
            out.set("Curriculum/terrain_levels", tc.mean_level());
        }
        self.logs = Logs::default();
    }

    fn save_state(&self) -> serde_json::Value {
        let envs = self
            .envs
            .iter()
            .map(|slot| {
                let mut s = slot.s;
                let mut scalars = Vec::with_capacity(EnvScalars::num_f64());
                s.visit(&mut |x| scalars.push(x.to_bits()));
                SavedEnv {
                    mujoco: slot
                        .data
                        .state(MJ_STATE_SPEC)
                        .iter()
                        .map(|x| x.to_bits())
                        .collect(),
                    rng: slot.rng.clone(),
                    elapsed: slot.elapsed,
                    standing: slot.standing,
                    scalars,
                }
            })
            .collect();
        let b = &self.buffers;
        let state = SavedState {
            format: STATE_FORMAT.into(),
            num_envs: self.c.cfg.num_envs,
            buckets: self.buckets.iter().map(|b| b.to_bits()).collect(),
            ranges: [
                self.ranges.lin_vel_x[0].to_bits(),
                self.ranges.lin_vel_x[1].to_bits(),
                self.ranges.ang_vel_z[0].to_bits(),
                self.ranges.ang_vel_z[1].to_bits(),
            ],
            common_step: self.common_step,
            curriculum_pending: self.curriculum_pending,
            logs: self.logs,
            terrain: self.terrain_curriculum.clone(),
            envs,
            buffers: SavedStepBuffers::save(b),
        };
        serde_json::to_value(state).expect("go2 state is always representable as JSON")
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), String> {
        let s = SavedState::deserialize(state)
            .map_err(|e| format!("go2: malformed saved state: {e}"))?;
        if s.format != STATE_FORMAT {
            return Err(format!(
                "go2: saved state has format {:?}, expected {STATE_FORMAT:?}",
                s.format
            ));
        }
        let n = self.c.cfg.num_envs;
        if s.num_envs != n || s.envs.len() != n {
            return Err(format!(
                "go2: saved state has {} envs, this env has {n}",
                s.num_envs
            ));
        }
        let mj_len = self.base_model.state_size(MJ_STATE_SPEC);
        let nsc = EnvScalars::num_f64();
        for (i, e) in s.envs.iter().enumerate() {
            if e.mujoco.len() != mj_len || e.scalars.len() != nsc {
                return Err(format!("go2: saved state of env {i} has the wrong size"));
            }
        }
        s.buffers.check("go2", n, OBS_DIM, CRITIC_OBS_DIM)?;
        match (&self.c.terrain, &s.terrain) {
            (None, None) => {}
            (Some(map), Some(tc)) if tc.matches(map) && tc.num_envs() == n => {}
            (Some(_), Some(_)) => {
                return Err(
                    "go2: the saved terrain levels belong to another terrain layout \
                     (task.terrain differs from the checkpoint's)"
                        .into(),
                );
            }
            (Some(_), None) => {
                return Err(
                    "go2: the saved state is of the flat variant, this env is rough".into(),
                );
            }
            (None, Some(_)) => {
                return Err(
                    "go2: the saved state is of the rough variant, this env is flat".into(),
                );
            }
        }
        self.install_buckets(
            s.buckets
                .iter()
                .map(|&b| BucketParams::from_bits(b))
                .collect(),
        )?;
        let mut buf = vec![0.0; mj_len];
        for (slot, e) in self.envs.iter_mut().zip(s.envs) {
            for (b, x) in buf.iter_mut().zip(&e.mujoco) {
                *b = f64::from_bits(*x);
            }
            slot.data
                .set_state(&buf, MJ_STATE_SPEC)
                .map_err(|e| format!("go2: could not restore a MuJoCo state: {e}"))?;
            slot.rng = e.rng;
            slot.elapsed = e.elapsed;
            slot.standing = e.standing;
            let mut it = e.scalars.iter();
            slot.s
                .visit(&mut |x| *x = f64::from_bits(*it.next().expect("length checked")));
            slot.out = StepOutcome::default();
        }
        self.ranges = CommandRanges {
            lin_vel_x: [f64::from_bits(s.ranges[0]), f64::from_bits(s.ranges[1])],
            ang_vel_z: [f64::from_bits(s.ranges[2]), f64::from_bits(s.ranges[3])],
        };
        self.common_step = s.common_step;
        self.curriculum_pending = s.curriculum_pending;
        self.logs = s.logs;
        self.terrain_curriculum = s.terrain;
        if let Some(tc) = &self.terrain_curriculum {
            for (i, slot) in self.envs.iter_mut().enumerate() {
                slot.origin = tc.env_origin(i);
            }
        }
        s.buffers.restore(&mut self.buffers);
        Ok(())
    }
}

/// Serialized [`Go2VecEnv`]; floats as IEEE bits so a resume is exact
/// whatever JSON parser reads the file.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SavedState {
    format: String,
    num_envs: usize,
    buckets: Vec<[u64; 3]>,
    ranges: [u64; 4],
    common_step: u64,
    curriculum_pending: bool,
    logs: Logs,
    /// Absent in states of the flat variant (and of files written before
    /// the rough variant existed).
    #[serde(default)]
    terrain: Option<TerrainCurriculum>,
    envs: Vec<SavedEnv>,
    buffers: SavedStepBuffers,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SavedEnv {
    mujoco: Vec<u64>,
    rng: ChaCha8Rng,
    elapsed: u32,
    standing: bool,
    scalars: Vec<u64>,
}
