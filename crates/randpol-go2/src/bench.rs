//! Env throughput against the bare physics floor (`randpol bench env`).
//!
//! The floor is what the env cannot go below on the same model and threads:
//! `decimation` x `mj_step` per env step and nothing else (no rewards,
//! contact scan, observations, resets). It starts from the env's own states
//! after a short settle, and its `ctrl` runs the same PD law (12
//! multiply-adds per physics step against ~15 us of `mj_step`), because a
//! floor timing a collapsed robot would time other contacts and solver work.
//!
//! A standing robot under zero actions is not the load training puts on
//! the solver, so [`measure_walking`] measures a second floor: a policy
//! drives the env, the floor replays the actions it took from the same
//! start states, with the env's own actuator (torque-speed curve included),
//! and counts the contacts and solver iterations it sees.

use std::time::Instant;

use randpol_core::env::VecEnv;
use rayon::prelude::*;
use serde::Serialize;

use crate::env::PdActuator;
use crate::mujoco_rs::prelude::*;
use crate::{DEFAULT_POSE, Go2TaskConfig, Go2VecEnv, NUM_JOINTS};

/// One row of the table.
#[derive(Debug, Clone, Serialize)]
pub struct Throughput {
    pub variant: String,
    /// The leg joints' dry friction (N m) the row ran with.
    pub joint_frictionloss: f64,
    pub envs: usize,
    pub threads: usize,
    pub env_steps_per_s: f64,
    pub floor_env_steps_per_s: f64,
    /// `env_steps_per_s / floor_env_steps_per_s`.
    pub ratio: f64,
    /// `floor_env_steps_per_s x decimation`.
    pub floor_mj_steps_per_s: f64,
    /// Mean base height at the end, env and floor (they should agree).
    pub env_base_z: f64,
    pub floor_base_z: f64,
    /// Mean contacts per env at the end, env and floor.
    pub env_contacts: f64,
    pub floor_contacts: f64,
    /// What drove the robots: `zero` (the default pose) or `policy`.
    pub actions: String,
    /// Solver iterations per `mj_step` in the floor, averaged over envs
    /// and steps (summed over constraint islands).
    pub floor_solver_iterations: f64,
    /// Contacts per env in the floor, averaged over envs and steps.
    pub floor_mean_contacts: f64,
}

/// One floor block's loads, summed over envs and `mj_step`s.
#[derive(Default, Clone, Copy)]
struct Load {
    steps: f64,
    solver_iterations: f64,
    contacts: f64,
}

impl Load {
    fn add(&mut self, d: &MjData<std::sync::Arc<MjModel>>) {
        let islands = usize::try_from(d.nisland()).unwrap_or(0).max(1);
        let it: i32 = d.solver_niter()[..islands.min(d.solver_niter().len())]
            .iter()
            .sum();
        self.steps += 1.0;
        self.solver_iterations += f64::from(it);
        self.contacts += d.ncon() as f64;
    }

    fn merge(mut self, o: Load) -> Load {
        self.steps += o.steps;
        self.solver_iterations += o.solver_iterations;
        self.contacts += o.contacts;
        self
    }
}

/// The workers a measurement of `cfg` runs on (`threads = 0`: rayon's default).
fn worker_threads(cfg: &Go2TaskConfig) -> usize {
    if cfg.threads == 0 {
        rayon::current_num_threads()
    } else {
        cfg.threads
    }
}

/// The floor itself, shared by both measurements: the env's models and
/// ids, a PD law, and a pool of the measurement's workers.
struct Floor {
    pool: rayon::ThreadPool,
    ids: crate::Go2Ids,
    actuator: PdActuator,
    decimation: usize,
    min_len: usize,
}

impl Floor {
    fn new(cfg: &Go2TaskConfig, env: &Go2VecEnv, actuator: PdActuator) -> Result<Self, String> {
        let threads = worker_threads(cfg);
        Ok(Floor {
            pool: rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| e.to_string())?,
            ids: env.ids().clone(),
            actuator,
            decimation: cfg.decimation,
            // The env's own split of the batch.
            min_len: crate::env::chunk_envs(cfg.num_envs, threads),
        })
    }

    /// `steps` env steps of every `datas[i]`, each `decimation` x (the PD
    /// law toward `target(step, i)`, then `mj_step`) and nothing else.
    /// Returns the env steps per second and the loads the solver saw.
    fn run(
        &self,
        datas: &mut [MjData<std::sync::Arc<MjModel>>],
        steps: usize,
        target: impl Fn(usize, usize) -> [f64; NUM_JOINTS] + Sync,
    ) -> (f64, Load) {
        let (ids, actuator) = (&self.ids, &self.actuator);
        let t = Instant::now();
        let load = self.pool.install(|| {
            let mut total = Load::default();
            for step in 0..steps {
                let l = datas
                    .par_iter_mut()
                    .enumerate()
                    .with_min_len(self.min_len)
                    .with_max_len(self.min_len)
                    .map(|(i, d)| {
                        let target = target(step, i);
                        let mut l = Load::default();
                        for _ in 0..self.decimation {
                            for (j, &tg) in target.iter().enumerate() {
                                let q = d.qpos()[ids.joint_qpos_adr[j]];
                                let qd = d.qvel()[ids.joint_dof_adr[j]];
                                d.ctrl_mut()[ids.actuators[j]] = actuator.torque(j, tg, q, qd);
                            }
                            d.step();
                            l.add(d);
                        }
                        l
                    })
                    .reduce(Load::default, Load::merge);
                total = total.merge(l);
            }
            total
        });
        (
            (datas.len() * steps) as f64 / t.elapsed().as_secs_f64(),
            load,
        )
    }
}

/// Steps `cfg.num_envs` envs (zero actions: the default pose) on
/// `cfg.threads` threads for `rounds` alternating blocks of `steps` env
/// steps and of floor steps, and keeps the best block of each: noise on a
/// shared machine then hits both sides alike.
pub fn measure(cfg: &Go2TaskConfig, steps: usize, rounds: usize) -> Result<Throughput, String> {
    let envs = cfg.num_envs;
    let mut env = Go2VecEnv::new(cfg)?;
    env.reset(1, true);
    let actions = vec![0.0f32; envs * NUM_JOINTS];
    for _ in 0..25 {
        env.step(&actions);
    }
    let spec = MjtState::mjSTATE_INTEGRATION as u32;
    let mut datas: Vec<_> = (0..envs)
        .map(|i| {
            let mut d = MjData::new(env.shared_model(i));
            d.set_state(&env.data(i).state(spec), spec)
                .map_err(|e| e.to_string())?;
            Ok(d)
        })
        .collect::<Result<_, String>>()?;
    // The task's PD law and motor limits, without the torque-speed curve.
    let floor = Floor::new(cfg, &env, PdActuator::new(cfg.kp, cfg.kd))?;
    let mut load = Load::default();
    let (mut env_rate, mut floor_rate) = (0.0f64, 0.0f64);
    for _ in 0..rounds.max(1) {
        let t = Instant::now();
        for _ in 0..steps {
            env.step(&actions);
        }
        env_rate = env_rate.max((envs * steps) as f64 / t.elapsed().as_secs_f64());
        let (rate, l) = floor.run(&mut datas, steps, |_, _| DEFAULT_POSE);
        floor_rate = floor_rate.max(rate);
        load = load.merge(l);
    }
    Ok(row(cfg, &env, &datas, env_rate, floor_rate, load, "zero"))
}

/// Observation rows `[num_envs, 45]` in, action rows `[num_envs, 12]` out.
pub type BatchPolicy<'a> = dyn FnMut(&[f32], &mut [f32]) -> Result<(), String> + 'a;

/// The walking floor: `policy` (observation rows `[num_envs, 45]` in,
/// action rows `[num_envs, 12]` out), under commands drawn from the
/// curriculum's full ranges, drives the env for `rounds` blocks of
/// `steps` env steps, each block timed on the env's steps alone; the floor
/// then replays the block's actions from the block's start states, with the
/// env's actuator (torque-speed curve included) and `decimation` x `mj_step`
/// per env step and nothing else. The best block of each counts. The env's
/// pushes and resets are not replayed, so the floor's trajectories drift
/// from the env's within a block; they start each block from its states.
pub fn measure_walking(
    cfg: &Go2TaskConfig,
    steps: usize,
    rounds: usize,
    policy: &mut BatchPolicy<'_>,
) -> Result<Throughput, String> {
    // Commands over the curriculum's full ranges: the gait of a policy
    // that has walked, not of the first iterations' slow commands.
    let mut walking_cfg = cfg.clone();
    let c = &mut walking_cfg.commands;
    c.lin_vel_x_init = c.lin_vel_x_limit;
    c.ang_vel_z_init = c.ang_vel_z_limit;
    let cfg = &walking_cfg;
    let envs = cfg.num_envs;
    let mut env = Go2VecEnv::new(cfg)?;
    env.reset(1, true);
    let mut actions = vec![0.0f32; envs * NUM_JOINTS];
    // Past the first steps' settling, into the policy's gait.
    for _ in 0..50 {
        policy(&env.buffers().obs, &mut actions)?;
        env.step(&actions);
    }
    let spec = MjtState::mjSTATE_INTEGRATION as u32;
    let mut datas: Vec<_> = (0..envs)
        .map(|i| MjData::new(env.shared_model(i)))
        .collect();
    let floor = Floor::new(cfg, &env, PdActuator::from_config(cfg))?;
    let scale = cfg.action_scale;
    let mut recorded = vec![0.0f32; steps * envs * NUM_JOINTS];
    let (mut env_rate, mut floor_rate) = (0.0f64, 0.0f64);
    let mut load = Load::default();
    for _ in 0..rounds.max(1) {
        for (i, d) in datas.iter_mut().enumerate() {
            d.set_state(&env.data(i).state(spec), spec)
                .map_err(|e| e.to_string())?;
        }
        let mut env_secs = 0.0;
        for block in recorded.chunks_mut(envs * NUM_JOINTS) {
            policy(&env.buffers().obs, block)?;
            let t = Instant::now();
            env.step(block);
            env_secs += t.elapsed().as_secs_f64();
        }
        env_rate = env_rate.max((envs * steps) as f64 / env_secs);
        let recorded = &recorded;
        let (rate, l) = floor.run(&mut datas, steps, |step, i| {
            let a = &recorded[(step * envs + i) * NUM_JOINTS..][..NUM_JOINTS];
            std::array::from_fn(|j| scale * f64::from(a[j]) + DEFAULT_POSE[j])
        });
        floor_rate = floor_rate.max(rate);
        load = load.merge(l);
    }
    Ok(row(cfg, &env, &datas, env_rate, floor_rate, load, "policy"))
}

fn row(
    cfg: &Go2TaskConfig,
    env: &Go2VecEnv,
    datas: &[MjData<std::sync::Arc<MjModel>>],
    env_rate: f64,
    floor_rate: f64,
    load: Load,
    actions: &str,
) -> Throughput {
    let ids = env.ids();
    let envs = cfg.num_envs;
    let dec = cfg.decimation;
    let z = ids.root_qpos_adr + 2;
    let mean = |it: &mut dyn Iterator<Item = f64>| {
        let (s, k) = it.fold((0.0, 0usize), |(s, k), x| (s + x, k + 1));
        s / k.max(1) as f64
    };
    let steps = load.steps.max(1.0);
    Throughput {
        variant: format!("{:?}", cfg.variant).to_lowercase(),
        joint_frictionloss: cfg.joint_frictionloss,
        envs,
        threads: worker_threads(cfg),
        env_steps_per_s: env_rate,
        floor_env_steps_per_s: floor_rate,
        ratio: env_rate / floor_rate,
        floor_mj_steps_per_s: floor_rate * dec as f64,
        env_base_z: mean(&mut (0..envs).map(|i| env.data(i).qpos()[z] - env.origin(i)[2])),
        floor_base_z: mean(
            &mut datas
                .iter()
                .enumerate()
                .map(|(i, d)| d.qpos()[z] - env.origin(i)[2]),
        ),
        env_contacts: mean(&mut (0..envs).map(|i| env.data(i).ncon() as f64)),
        floor_contacts: mean(&mut datas.iter().map(|d| d.ncon() as f64)),
        actions: actions.to_string(),
        floor_solver_iterations: load.solver_iterations / steps,
        floor_mean_contacts: load.contacts / steps,
    }
}
