//! Env throughput against the bare physics floor (`randpol bench env`).
//!
//! The floor is what the env cannot go below on the same model and threads:
//! `decimation` x `mj_step` per env step and nothing else (no rewards,
//! contact scan, observations, resets). It starts from the env's own states
//! after a short settle, and its `ctrl` runs the same PD law (12
//! multiply-adds per physics step against ~15 us of `mj_step`), because a
//! floor timing a collapsed robot would time other contacts and solver work.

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
}

/// Steps `cfg.num_envs` envs (zero actions: the default pose) on
/// `cfg.threads` threads for `rounds` alternating blocks of `steps` env
/// steps and of floor steps, and keeps the best block of each: noise on a
/// shared machine then hits both sides alike.
pub fn measure(cfg: &Go2TaskConfig, steps: usize, rounds: usize) -> Result<Throughput, String> {
    let envs = cfg.num_envs;
    let threads = if cfg.threads == 0 {
        rayon::current_num_threads()
    } else {
        cfg.threads
    };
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
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    let dec = cfg.decimation;
    let ids = env.ids().clone();
    // The task's PD law and motor limits, without the torque-speed curve.
    let actuator = PdActuator::new(cfg.kp, cfg.kd);
    let min_len = (envs / (4 * threads)).max(1);
    let mut floor_block = || {
        let t = Instant::now();
        pool.install(|| {
            for _ in 0..steps {
                datas.par_iter_mut().with_min_len(min_len).for_each(|d| {
                    for _ in 0..dec {
                        for (i, &target) in DEFAULT_POSE.iter().enumerate() {
                            let q = d.qpos()[ids.joint_qpos_adr[i]];
                            let qd = d.qvel()[ids.joint_dof_adr[i]];
                            d.ctrl_mut()[ids.actuators[i]] = actuator.torque(i, target, q, qd);
                        }
                        d.step();
                    }
                });
            }
        });
        (envs * steps) as f64 / t.elapsed().as_secs_f64()
    };
    let (mut env_rate, mut floor_rate) = (0.0f64, 0.0f64);
    for _ in 0..rounds.max(1) {
        let t = Instant::now();
        for _ in 0..steps {
            env.step(&actions);
        }
        env_rate = env_rate.max((envs * steps) as f64 / t.elapsed().as_secs_f64());
        floor_rate = floor_rate.max(floor_block());
    }
    let z = ids.root_qpos_adr + 2;
    let mean = |it: &mut dyn Iterator<Item = f64>| {
        let (s, k) = it.fold((0.0, 0usize), |(s, k), x| (s + x, k + 1));
        s / k.max(1) as f64
    };
    Ok(Throughput {
        variant: format!("{:?}", cfg.variant).to_lowercase(),
        envs,
        threads,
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
    })
}
