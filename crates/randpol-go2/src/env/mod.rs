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
//! The parts of the task live in this module's files: `observations`
//! (layout, scales, noise), `actuator` (the PD law and torque limits),
//! `contacts` (the contact sensor), `terminations` (the causes),
//! `commands` (sampling and the command curriculum), `randomization`
//! (model buckets, reset and push draws), `terrain` (the rough variant's
//! model and levels), `logs` (episode summaries and the batch logs) and
//! `state` (save and resume). `step` holds one env's part of a step (the
//! physics pass, its reset, the end of the step); this file holds the env
//! itself and the batch step around those parts.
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
//! # Readings of the sources (docs/task.md)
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
//!   `track_lin_vel_xy`, wz uses `track_ang_vel_z` (docs/task.md, Commands:
//!   both terms). By default, if no env ends on that exact step the check
//!   waits for the first step on which one does (`missed_check = "wait"`);
//!   Isaac Lab skips it (`"skip"`), which at small batches with staggered
//!   episodes can stall the curriculum. `curriculum_rule = "forward_yaw"` is
//!   the RANDPOL authors' rule instead: one gate on `track_lin_vel_xy`, vx's
//!   upper end up by the step, wz = +/- the new vx upper end. As in Isaac
//!   Lab, the envs resetting on the promotion step already draw from the
//!   widened ranges.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use randpol_core::comm::Communicator;
use randpol_core::env::{EnvSpec, EpisodeExtras, StepBuffers, StepTimings, VecEnv};
use rayon::prelude::*;

use randpol_terrain::{TerrainCurriculum, TerrainMap};

use crate::config::{Go2TaskConfig, TaskVariant};
use crate::mujoco_rs::prelude::*;
use crate::rewards::{self, NUM_TERMS};
use crate::{Go2Ids, Go2Model, NUM_JOINTS, NUM_LEGS};

mod actuator;
mod commands;
mod contacts;
mod hfield_cull;
mod hfield_sphere;
mod logs;
mod observations;
mod randomization;
mod state;
mod step;
mod terminations;
mod terrain;

pub use actuator::{PdActuator, torque_speed_limit};
pub use commands::{CommandRanges, forward_yaw_promotion, widen};
pub use contacts::{CONTACT_FORCE_THRESHOLD, CONTACT_HISTORY};
pub use hfield_cull::{cull_hfield_pairs, hfield_culling, set_hfield_culling};
pub use hfield_sphere::{
    hfield_sphere, hfield_sphere_contacts, mujoco_hfield_sphere, set_hfield_sphere_contacts,
};
pub use logs::EpisodeSummary;
pub use observations::{
    ANG_VEL_SCALE, CRITIC_ANG_VEL, CRITIC_COMMAND, CRITIC_GRAVITY, CRITIC_JOINT_POS,
    CRITIC_JOINT_VEL, CRITIC_LAST_ACTION, CRITIC_LIN_VEL, CRITIC_OBS_DIM, CRITIC_TORQUE,
    JOINT_VEL_SCALE, NOISE_ANG_VEL, NOISE_GRAVITY, NOISE_JOINT_POS, NOISE_JOINT_VEL, OBS_ANG_VEL,
    OBS_CLIP, OBS_COMMAND, OBS_DIM, OBS_GRAVITY, OBS_JOINT_POS, OBS_JOINT_VEL, OBS_LAST_ACTION,
    TORQUE_SCALE, rotate_inverse,
};
pub use randomization::{ActuatorDraw, BucketParams, restitution_to_dampratio};
pub use terminations::{TERMINATION_NAMES, TILT_LIMIT, Termination, Terminations};
pub use terrain::{hfield_model, terrain_model};

use contacts::{ContactHistory, GeomClass};
use logs::Logs;
use observations::write_obs;
use step::{finish_step, physics_step, reset_slot};
use terrain::CurriculumScratch;

/// Action width: one joint-position offset per joint.
pub const ACTION_DIM: usize = NUM_JOINTS;

/// Envs per piece of a parallel pass over `n` envs on `threads` workers:
/// sixteen pieces per worker. Rayon's adaptive split stops at about two
/// pieces per worker unless work is stolen, and the pieces of a rough or
/// falling batch differ in cost, so one worker sat idle at the end of
/// each pass (about 6% of collection); small fixed pieces even the load.
/// Results do not depend on the split.
pub fn chunk_envs(n: usize, threads: usize) -> usize {
    n.div_ceil(16 * threads.max(1)).max(1)
}

/// Read-only per-task constants the parallel passes share.
#[derive(Debug, Clone)]
struct Consts {
    cfg: Go2TaskConfig,
    step_dt: f64,
    max_episode_steps: u32,
    weights: [f64; NUM_TERMS],
    soft_limits: [[f64; 2]; NUM_JOINTS],
    ids: Go2Ids,
    home_qpos: Vec<f64>,
    geom_class: Vec<GeomClass>,
    /// The heightfield of the rough variant (its tile origins and heights).
    terrain: Option<Arc<TerrainMap>>,
    /// The PD law and torque limits (from `cfg`).
    actuator: PdActuator,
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

/// What the physics pass reports to the serial pass.
#[derive(Debug, Clone, Copy, Default)]
struct StepOutcome {
    reward: f64,
    done: bool,
    causes: Terminations,
}

impl StepOutcome {
    /// A failure (not only a time-out) ended the episode.
    fn terminated(&self) -> bool {
        self.causes.fell()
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
    scalars: EnvScalars,
    /// The episode's actuator draw and its delay line.
    actuator: ActuatorDraw,
    out: StepOutcome,
    /// This env's share of the step timings since the last drain (not
    /// state: a resume starts them at zero).
    work: StepWork,
}

/// Seconds one env spent in each part of its steps.
#[derive(Debug, Clone, Copy, Default)]
struct StepWork {
    physics: f64,
    rewards: f64,
    resets: f64,
    observations: f64,
}

/// The Go2 velocity-tracking task, on a plane or on the paper's terrain.
pub struct Go2VecEnv {
    consts: Consts,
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
    /// Envs per piece of a parallel pass ([`chunk_envs`]).
    chunk: usize,
    ranges: CommandRanges,
    common_step: u64,
    curriculum_pending: bool,
    logs: Logs,
    /// Wall-clock of the serial passes since the last drain.
    serial_wall: f64,
    /// The other ranks of a data-parallel run, whose finished episodes
    /// the command curriculum's check pools with this rank's.
    comm: Arc<dyn Communicator>,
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
        let (mut base_model, ids) = (go2.model, go2.ids);
        base_model.opt_mut().timestep = cfg.physics_dt;
        for &dof in &ids.joint_dof_adr {
            base_model.dof_frictionloss_mut()[dof] = cfg.joint_frictionloss;
        }
        let step_dt = cfg.step_dt();
        let max_episode_steps = (cfg.episode_length_s / step_dt - 1e-9).ceil() as u32;
        let nq = usize::try_from(base_model.nq()).map_err(|e| e.to_string())?;
        let home_qpos = base_model.key_qpos()[ids.home_key * nq..(ids.home_key + 1) * nq].to_vec();
        let ngeom = usize::try_from(base_model.ngeom()).map_err(|e| e.to_string())?;
        let geom_class = contacts::geom_classes(&ids, ngeom);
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
        let consts = Consts {
            cfg: cfg.clone(),
            step_dt,
            max_episode_steps,
            weights: cfg.rewards.as_array(),
            soft_limits: rewards::soft_limits(&hard),
            ids,
            home_qpos,
            geom_class,
            terrain,
            actuator: PdActuator::from_config(cfg),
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
                scalars: EnvScalars::default(),
                actuator: ActuatorDraw::default(),
                out: StepOutcome::default(),
                work: StepWork::default(),
            })
            .collect();
        let mut env = Self {
            consts,
            terrain_curriculum: None,
            curriculum_scratch: CurriculumScratch::with_capacity(n),
            base_model,
            buckets: Vec::new(),
            models: vec![model0],
            envs,
            buffers: StepBuffers::new(n, OBS_DIM, CRITIC_OBS_DIM),
            pool,
            chunk: chunk_envs(n, threads),
            ranges: CommandRanges::initial(&cfg.commands),
            common_step: 0,
            curriculum_pending: false,
            logs: Logs::default(),
            serial_wall: 0.0,
            comm: randpol_core::comm::single_process(),
        };
        env.reset(0, false);
        Ok(env)
    }

    pub fn config(&self) -> &Go2TaskConfig {
        &self.consts.cfg
    }

    /// Policy step length (s).
    pub fn step_dt(&self) -> f64 {
        self.consts.step_dt
    }

    pub fn ids(&self) -> &Go2Ids {
        &self.consts.ids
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
        self.envs[i].scalars.command
    }

    /// Sets env `i`'s command until its next resampling.
    pub fn set_command(&mut self, i: usize, command: [f64; 3]) {
        self.envs[i].scalars.command = command;
    }

    /// The action env `i` applied last (its "last action" observation).
    pub fn last_action(&self, i: usize) -> [f64; NUM_JOINTS] {
        self.envs[i].scalars.action
    }

    pub fn set_last_action(&mut self, i: usize, a: [f64; NUM_JOINTS]) {
        self.envs[i].scalars.action = a;
    }

    /// Torques of env `i`'s last physics step.
    pub fn applied_torques(&self, i: usize) -> [f64; NUM_JOINTS] {
        self.envs[i].scalars.tau
    }

    pub fn set_applied_torques(&mut self, i: usize, tau: [f64; NUM_JOINTS]) {
        self.envs[i].scalars.tau = tau;
    }

    /// Env `i`'s time-out counter.
    pub fn episode_step(&self, i: usize) -> usize {
        self.envs[i].elapsed as usize
    }

    /// The last finished episode of env `i` (read it on the step it ended:
    /// the next end overwrites it).
    pub fn last_episode(&self, i: usize) -> &EpisodeSummary {
        &self.envs[i].last_episode
    }

    /// Rewrites every observation from the current states (drawing fresh
    /// noise where it is on), without stepping.
    pub fn refresh_observations(&mut self) {
        let c = &self.consts;
        for (i, slot) in self.envs.iter_mut().enumerate() {
            write_obs(
                slot,
                c,
                &mut self.buffers.obs[i * OBS_DIM..(i + 1) * OBS_DIM],
                &mut self.buffers.critic_obs[i * CRITIC_OBS_DIM..(i + 1) * CRITIC_OBS_DIM],
            );
        }
    }

    /// The serial pass: logs and curriculum from the envs that finished.
    fn collect(&mut self) {
        self.count_curriculum_step();
        let len_s = self.consts.cfg.episode_length_s;
        let root = self.consts.ids.root_qpos_adr;
        let sc = &mut self.curriculum_scratch;
        sc.clear();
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
                let ep = EpisodeSummary::of(&slot.scalars, o.causes, len_s);
                self.logs.add_episode(&ep);
                lin += ep.reward_terms[rewards::TRACK_LIN];
                ang += ep.reward_terms[rewards::TRACK_ANG];
                slot.last_episode = ep;
                let tile = terrain::env_tile(
                    self.terrain_curriculum.as_ref(),
                    self.consts.terrain.as_deref(),
                    i,
                );
                if let Some(tile) = tile {
                    self.logs
                        .add_terrain_episode(tile.kind, tile.row, o.causes.fell());
                    sc.record(i, slot, root, len_s);
                }
            }
        }
        self.logs.episodes += done;
        self.check_command_curriculum(done, lin, ang);
        self.update_terrain_levels();
    }

    /// Runs on a pool worker: the parallel passes split without queueing
    /// through the injector.
    fn step_in_pool(&mut self, actions: &[f32]) {
        let c = &self.consts;
        let chunk = self.chunk;
        self.envs
            .par_iter_mut()
            .zip(actions.par_chunks(ACTION_DIM))
            .with_min_len(chunk)
            .with_max_len(chunk)
            .for_each(|(slot, a)| physics_step(slot, c, a));
        let serial = std::time::Instant::now();
        self.collect();
        self.serial_wall += serial.elapsed().as_secs_f64();
        let c = &self.consts;
        let ranges = self.ranges;
        self.envs
            .par_iter_mut()
            .zip(self.buffers.obs.par_chunks_mut(OBS_DIM))
            .zip(self.buffers.critic_obs.par_chunks_mut(CRITIC_OBS_DIM))
            .with_min_len(chunk)
            .with_max_len(chunk)
            .for_each(|((slot, o), co)| {
                let t0 = std::time::Instant::now();
                if slot.out.done {
                    reset_slot(slot, c, &ranges);
                }
                let t1 = std::time::Instant::now();
                finish_step(slot, c, &ranges, o, co);
                slot.work.resets += (t1 - t0).as_secs_f64();
                slot.work.observations += t1.elapsed().as_secs_f64();
            });
        self.logs.add_command_periods(&mut self.envs);
    }
}

impl VecEnv for Go2VecEnv {
    fn set_communicator(&mut self, comm: Arc<dyn Communicator>) {
        self.comm = comm;
    }

    fn reseed(&mut self, seed: u64) {
        for (i, slot) in self.envs.iter_mut().enumerate() {
            slot.rng = ChaCha8Rng::seed_from_u64(seed);
            slot.rng.set_stream(i as u64);
        }
    }

    fn spec(&self) -> EnvSpec {
        EnvSpec {
            num_envs: self.consts.cfg.num_envs,
            obs_dim: OBS_DIM,
            critic_obs_dim: CRITIC_OBS_DIM,
            action_dim: ACTION_DIM,
            max_episode_steps: self.consts.max_episode_steps as usize,
        }
    }

    fn reset(&mut self, seed: u64, random_episode_length: bool) {
        if let Err(e) = self.draw_buckets(seed) {
            // Only an allocation failure inside MuJoCo gets here.
            panic!("{e}");
        }
        self.ranges = CommandRanges::initial(&self.consts.cfg.commands);
        self.reset_terrain_levels(seed);
        let c = &self.consts;
        let ranges = self.ranges;
        let max = c.max_episode_steps;
        let chunk = self.chunk;
        let envs = &mut self.envs;
        let obs = &mut self.buffers.obs;
        let critic = &mut self.buffers.critic_obs;
        self.pool.install(|| {
            envs.par_iter_mut()
                .zip(obs.par_chunks_mut(OBS_DIM))
                .zip(critic.par_chunks_mut(CRITIC_OBS_DIM))
                .enumerate()
                .with_min_len(chunk)
                .with_max_len(chunk)
                .for_each(|(i, ((slot, o), co))| {
                    slot.rng = ChaCha8Rng::seed_from_u64(seed);
                    slot.rng.set_stream(i as u64);
                    // Cleared first so the reset flushes no command period
                    // of a previous run into the logs.
                    slot.scalars = EnvScalars::default();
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
        let n = self.consts.cfg.num_envs;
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
        self.logs.write(out);
        let r = self.ranges;
        out.set(crate::log_keys::LIN_VEL_X_MAX, r.lin_vel_x[1]);
        out.set(crate::log_keys::ANG_VEL_Z_MAX, r.ang_vel_z[1]);
        if let Some(tc) = &self.terrain_curriculum {
            out.set(crate::log_keys::TERRAIN_LEVELS, tc.mean_level());
        }
        self.logs = Logs::default();
    }

    fn drain_timings(&mut self) -> StepTimings {
        let mut t = StepTimings {
            serial_wall: std::mem::take(&mut self.serial_wall),
            threads: self.pool.current_num_threads().max(1),
            ..Default::default()
        };
        for slot in &mut self.envs {
            let w = std::mem::take(&mut slot.work);
            t.physics += w.physics;
            t.rewards += w.rewards;
            t.resets += w.resets;
            t.observations += w.observations;
        }
        t
    }

    fn save_state(&self) -> serde_json::Value {
        state::save(self)
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), String> {
        state::load(self, state)
    }
}
