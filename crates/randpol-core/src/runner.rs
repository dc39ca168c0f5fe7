//! The on-policy runner: collect a rollout, learn from it, keep episode
//! statistics, as rsl_rl's `OnPolicyRunner` does. What acting and learning
//! mean is the algorithm's ([`OnPolicyAlgorithm`]; PPO by default).
//!
//! Timing follows rsl_rl: collection time covers acting and env steps;
//! learning time runs from the end of collection through the last optimizer
//! step, so the bootstrap value pass and GAE count as learning.

use crate::algo::{ActorCritic, OnPolicyAlgorithm, Ppo, UpdateStats};
use crate::config::{AlgorithmConfig, CriticObs, ModelConfig};
use crate::env::{EpisodeExtras, VecEnv};
use crate::normalizer::EmpiricalNormalizer;
use crate::rng::env_seed;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::time::Instant;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunnerConfig {
    pub max_iterations: usize,
    pub seed: u64,
    /// Write a checkpoint every this many iterations (and at the end).
    pub save_interval: usize,
    /// Worker threads for rayon and GEMM; 0 = one per core.
    pub threads: usize,
    /// Desynchronize resets by starting episodes at random lengths.
    pub random_episode_length: bool,
}

impl Default for RunnerConfig {
    fn default() -> Self {
        Self {
            max_iterations: 1000,
            seed: 1,
            save_interval: 50,
            threads: 0,
            random_episode_length: true,
        }
    }
}

/// Episodes kept for the running means (rsl_rl's `deque(maxlen=100)`).
pub const EPISODE_WINDOW: usize = 100;

/// Per-env episode accumulators and the last finished episodes.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct EpisodeStats {
    pub current_return: Vec<f64>,
    pub current_length: Vec<u64>,
    pub returns: VecDeque<f64>,
    pub lengths: VecDeque<f64>,
    pub finished: u64,
}

impl EpisodeStats {
    fn new(n: usize) -> Self {
        Self {
            current_return: vec![0.0; n],
            current_length: vec![0; n],
            ..Default::default()
        }
    }

    fn record(&mut self, rewards: &[f32], terminated: &[u8], truncated: &[u8]) {
        for e in 0..rewards.len() {
            self.current_return[e] += rewards[e] as f64;
            self.current_length[e] += 1;
            if terminated[e] != 0 || truncated[e] != 0 {
                if self.returns.len() == EPISODE_WINDOW {
                    self.returns.pop_front();
                    self.lengths.pop_front();
                }
                self.returns.push_back(self.current_return[e]);
                self.lengths.push_back(self.current_length[e] as f64);
                self.current_return[e] = 0.0;
                self.current_length[e] = 0;
                self.finished += 1;
            }
        }
    }

    pub fn mean_return(&self) -> Option<f64> {
        (!self.returns.is_empty())
            .then(|| self.returns.iter().sum::<f64>() / self.returns.len() as f64)
    }

    pub fn mean_length(&self) -> Option<f64> {
        (!self.lengths.is_empty())
            .then(|| self.lengths.iter().sum::<f64>() / self.lengths.len() as f64)
    }
}

/// What one iteration produced, for the console, CSV and TensorBoard.
#[derive(Debug, Clone, Default)]
pub struct IterationLog {
    pub iteration: usize,
    pub total_steps: u64,
    pub collection_time: f64,
    /// rsl_rl's learning time: the bootstrap value pass, GAE and the update.
    pub learning_time: f64,
    /// The part of `learning_time` spent on the bootstrap value pass and
    /// GAE; `learning_time - returns_time` is the learning time as the
    /// RANDPOL authors count it (critic fit and policy update only).
    pub returns_time: f64,
    pub update: UpdateStats,
    pub mean_reward: Option<f64>,
    pub mean_episode_length: Option<f64>,
    /// Episodes that ended during this iteration's collection: the weight of
    /// this iteration's `Episode_Reward/*` means when a report pools the
    /// last 100 episodes over several iterations.
    pub episodes_finished: u64,
    pub extras: EpisodeExtras,
}

impl IterationLog {
    /// Every scalar under rsl_rl's TensorBoard names.
    pub fn scalars(&self, steps_per_iteration: usize) -> Vec<(String, f64)> {
        use crate::log_keys::*;
        let mut v = vec![
            (LOSS_VALUE.to_string(), self.update.value_loss),
            (LOSS_SURROGATE.to_string(), self.update.surrogate_loss),
            (LOSS_ENTROPY.to_string(), self.update.entropy),
            (LOSS_LEARNING_RATE.to_string(), self.update.learning_rate),
            (POLICY_MEAN_STD.to_string(), self.update.mean_std),
            (POLICY_KL.to_string(), self.update.kl),
            (POLICY_CLIP_FRACTION.to_string(), self.update.clip_fraction),
            (PERF_COLLECTION_TIME.to_string(), self.collection_time),
            (PERF_LEARNING_TIME.to_string(), self.learning_time),
            (PERF_RETURNS_TIME.to_string(), self.returns_time),
            (
                PERF_TOTAL_FPS.to_string(),
                steps_per_iteration as f64 / (self.collection_time + self.learning_time).max(1e-12),
            ),
        ];
        if self.update.natural_learning_rate > 0.0 {
            v.push((
                LOSS_NATURAL_LEARNING_RATE.into(),
                self.update.natural_learning_rate,
            ));
        }
        if let Some(r) = self.mean_reward {
            v.push((TRAIN_MEAN_REWARD.into(), r));
        }
        if let Some(l) = self.mean_episode_length {
            v.push((TRAIN_MEAN_EPISODE_LENGTH.into(), l));
        }
        v.push((TRAIN_EPISODES.into(), self.episodes_finished as f64));
        for (k, m) in self.extras.means() {
            v.push((k.to_string(), m));
        }
        v
    }
}

/// The env loop around an [`OnPolicyAlgorithm`] (by default [`Ppo`]): the
/// runner steps the env, normalizes observations, checks the env's outputs,
/// keeps episode statistics, extras, counters and timing; the algorithm
/// acts, stores and learns.
pub struct OnPolicyRunner<A = Ppo> {
    pub algo_cfg: AlgorithmConfig,
    pub model_cfg: ModelConfig,
    pub runner_cfg: RunnerConfig,
    pub env: Box<dyn VecEnv>,
    pub algo: A,
    pub obs_normalizer: Option<EmpiricalNormalizer>,
    pub critic_normalizer: Option<EmpiricalNormalizer>,
    pub episodes: EpisodeStats,
    pub iteration: usize,
    pub total_steps: u64,
    critic_reads_policy_obs: bool,
    obs_n: Vec<f32>,
    critic_n: Vec<f32>,
    extras: EpisodeExtras,
}

impl OnPolicyRunner<Ppo> {
    /// Builds PPO (with the configured model, for `env`'s shapes) and resets
    /// the env from the run seed.
    pub fn new(
        algo_cfg: AlgorithmConfig,
        model_cfg: ModelConfig,
        runner_cfg: RunnerConfig,
        env: Box<dyn VecEnv>,
    ) -> Result<Self, String> {
        algo_cfg.validate("algorithm").map_err(|e| e.to_string())?;
        model_cfg
            .validate("model", algo_cfg.kind, algo_cfg.critic_fit)
            .map_err(|e| e.to_string())?;
        let ppo = Ppo::new(&algo_cfg, &model_cfg, &env.spec(), runner_cfg.seed)?;
        Self::with_algorithm(algo_cfg, model_cfg, runner_cfg, env, ppo)
    }
}

impl<A: OnPolicyAlgorithm> OnPolicyRunner<A> {
    /// A runner around `algo` (built for `env`'s shapes); resets the env
    /// from the run seed.
    pub fn with_algorithm(
        algo_cfg: AlgorithmConfig,
        model_cfg: ModelConfig,
        runner_cfg: RunnerConfig,
        mut env: Box<dyn VecEnv>,
        algo: A,
    ) -> Result<Self, String> {
        algo_cfg.validate("algorithm").map_err(|e| e.to_string())?;
        let spec = env.spec();
        let n = spec.num_envs;
        let critic_reads_policy_obs = model_cfg.critic_obs == CriticObs::Policy;
        let critic_in_dim = if critic_reads_policy_obs {
            spec.obs_dim
        } else {
            spec.critic_obs_dim
        };
        env.reset(env_seed(runner_cfg.seed), runner_cfg.random_episode_length);
        let mut runner = Self {
            obs_normalizer: algo_cfg.obs_normalization.then(|| {
                EmpiricalNormalizer::with_style(
                    spec.obs_dim,
                    algo_cfg.obs_normalizer,
                    algo_cfg.obs_norm_clip,
                )
            }),
            critic_normalizer: (algo_cfg.obs_normalization && !critic_reads_policy_obs).then(
                || {
                    EmpiricalNormalizer::with_style(
                        spec.critic_obs_dim,
                        algo_cfg.obs_normalizer,
                        algo_cfg.obs_norm_clip,
                    )
                },
            ),
            episodes: EpisodeStats::new(n),
            iteration: 0,
            total_steps: 0,
            critic_reads_policy_obs,
            obs_n: vec![0.0; n * spec.obs_dim],
            critic_n: vec![0.0; n * critic_in_dim],
            extras: EpisodeExtras::default(),
            algo_cfg,
            model_cfg,
            runner_cfg,
            env,
            algo,
        };
        runner.refresh_observations(true);
        Ok(runner)
    }

    /// Normalizes the env's current observations into the policy's inputs,
    /// folding them into the statistics first when `update_stats`.
    fn refresh_observations(&mut self, update_stats: bool) {
        let n = self.env.spec().num_envs;
        let buf = self.env.buffers();
        match &mut self.obs_normalizer {
            Some(norm) => {
                if update_stats {
                    norm.update(&buf.obs, n);
                }
                norm.normalize(&buf.obs, &mut self.obs_n);
            }
            None => self.obs_n.copy_from_slice(&buf.obs),
        }
        if self.critic_reads_policy_obs {
            self.critic_n.copy_from_slice(&self.obs_n);
        } else {
            match &mut self.critic_normalizer {
                Some(norm) => {
                    if update_stats {
                        norm.update(&buf.critic_obs, n);
                    }
                    norm.normalize(&buf.critic_obs, &mut self.critic_n);
                }
                None => self.critic_n.copy_from_slice(&buf.critic_obs),
            }
        }
    }

    /// After loading a checkpoint: rebuild the policy inputs from the
    /// restored env without touching the restored statistics.
    pub fn restore_observations(&mut self) {
        self.refresh_observations(false);
    }

    /// The critic's (normalized) inputs for the envs' current states: what
    /// the bootstrap value pass after a collection reads.
    pub fn critic_inputs(&self) -> &[f32] {
        &self.critic_n
    }

    pub fn steps_per_iteration(&self) -> usize {
        self.env.spec().num_envs * self.algo_cfg.num_steps_per_env
    }

    /// Steps every env `num_steps_per_env` times, the algorithm acting.
    pub fn collect(&mut self) -> Result<(), String> {
        let spec = self.env.spec();
        let (n, od) = (spec.num_envs, spec.obs_dim);
        let num_steps = self.algo_cfg.num_steps_per_env;
        for t in 0..num_steps {
            let actions = self.algo.act(&self.obs_n, &self.critic_n, t);
            self.env.step(actions);
            let buf = self.env.buffers();
            if let Some(e) = buf.rewards.iter().position(|r| !r.is_finite()) {
                return Err(format!(
                    "env {e} returned a non-finite reward ({}) at iteration {}, step {t}",
                    buf.rewards[e], self.iteration
                ));
            }
            if let Some(i) = buf.obs.iter().position(|x| !x.is_finite()) {
                return Err(format!(
                    "env {} returned a non-finite observation (entry {}) at iteration {}, step {t}",
                    i / od,
                    i % od,
                    self.iteration
                ));
            }
            self.episodes
                .record(&buf.rewards, &buf.terminated, &buf.truncated);
            self.algo
                .process_env_step(&buf.rewards, &buf.terminated, &buf.truncated, t);
            self.refresh_observations(true);
            self.env.drain_extras(&mut self.extras);
        }
        self.total_steps += (num_steps * n) as u64;
        Ok(())
    }

    /// The bootstrap value pass and GAE over the collected rollout.
    pub fn compute_returns(&mut self) {
        self.algo.compute_returns(&self.critic_n);
    }

    /// The bootstrap value pass, GAE and the update.
    pub fn learn(&mut self) -> Result<UpdateStats, String> {
        self.compute_returns();
        self.algo.update()
    }

    /// One full iteration: collection, then learning, both timed.
    pub fn run_iteration(&mut self) -> Result<IterationLog, String> {
        let start = Instant::now();
        self.extras.clear();
        let finished_before = self.episodes.finished;
        self.collect()?;
        let collection_time = start.elapsed().as_secs_f64();
        let learn_start = Instant::now();
        self.compute_returns();
        let returns_time = learn_start.elapsed().as_secs_f64();
        let update = self.algo.update()?;
        let learning_time = learn_start.elapsed().as_secs_f64();
        self.iteration += 1;
        Ok(IterationLog {
            iteration: self.iteration,
            total_steps: self.total_steps,
            collection_time,
            learning_time,
            returns_time,
            update,
            mean_reward: self.episodes.mean_return(),
            mean_episode_length: self.episodes.mean_length(),
            episodes_finished: self.episodes.finished - finished_before,
            extras: self.extras.clone(),
        })
    }

    pub fn model(&self) -> &dyn ActorCritic {
        self.algo.model()
    }

    pub fn model_mut(&mut self) -> &mut dyn ActorCritic {
        self.algo.model_mut()
    }
}
