//! The on-policy runner: collect a rollout, learn from it, keep episode
//! statistics, as rsl_rl's `OnPolicyRunner` does. What acting and learning
//! mean is the algorithm's ([`OnPolicyAlgorithm`]; PPO by default).
//!
//! Timing follows rsl_rl: collection time covers acting and env steps;
//! learning time runs from the end of collection through the last optimizer
//! step, so the bootstrap value pass and GAE count as learning.

use crate::algo::{ActorCritic, OnPolicyAlgorithm, Ppo, UpdateStats};
use crate::comm::{CommStats, Communicator, Fingerprint, rank_seed, single_process};
use crate::config::{AlgorithmConfig, CriticObs, ModelConfig};
use crate::env::{EpisodeExtras, StepTimings, VecEnv};
use crate::normalizer::{EmpiricalNormalizer, update_all_across};
use crate::rng::env_seed;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::sync::Arc;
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

/// One iteration's collection time by part (seconds), to tell how much of
/// it the physics takes and how much is lost around it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CollectionBreakdown {
    /// The algorithm's `act` (policy and value forward passes, sampling).
    pub act: f64,
    /// Wall-clock inside `VecEnv::step`.
    pub env: f64,
    /// The env's own breakdown of `env` (all zero if it has none).
    pub env_parts: StepTimings,
}

impl CollectionBreakdown {
    /// `(key, seconds)` rows; with the env's parts, `physics + rewards +
    /// resets + observations + serial + idle = env`, and `act + env +
    /// runner = collection_time`.
    pub fn scalars(&self, collection_time: f64) -> Vec<(&'static str, f64)> {
        use crate::log_keys::*;
        let mut v = vec![
            (PERF_ACT_TIME, self.act),
            (PERF_ENV_TIME, self.env),
            (
                PERF_RUNNER_TIME,
                (collection_time - self.act - self.env).max(0.0),
            ),
        ];
        let p = &self.env_parts;
        if p.threads > 0 {
            let t = p.threads as f64;
            v.extend([
                (PERF_PHYSICS_TIME, p.physics / t),
                (PERF_REWARDS_TIME, p.rewards / t),
                (PERF_RESETS_TIME, p.resets / t),
                (PERF_OBSERVATIONS_TIME, p.observations / t),
                (PERF_SERIAL_TIME, p.serial_wall),
                (
                    PERF_IDLE_TIME,
                    (self.env - p.serial_wall - p.busy_wall()).max(0.0),
                ),
            ]);
        }
        v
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
    /// Where `collection_time` went.
    pub collection: CollectionBreakdown,
    /// What the collectives of a multi-rank run moved during the iteration
    /// (all zero for a run of one), and the ranks.
    pub comm: CommStats,
    pub ranks: usize,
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
        v.extend(
            self.collection
                .scalars(self.collection_time)
                .into_iter()
                .map(|(k, x)| (k.to_string(), x)),
        );
        if self.ranks > 1 {
            v.extend([
                (PERF_COMM_TIME.to_string(), self.comm.seconds),
                (PERF_COMM_BYTES.to_string(), self.comm.bytes as f64),
                (PERF_RANKS.to_string(), self.ranks as f64),
            ]);
        }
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
    comm: Arc<dyn Communicator>,
    /// The normalizers' reduction buffer (kept: a step allocates nothing).
    norm_scratch: Vec<f64>,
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
        Self::new_across(algo_cfg, model_cfg, runner_cfg, env, single_process())
    }

    /// [`new`](Self::new) as one rank of the data-parallel run `comm`.
    pub fn new_across(
        algo_cfg: AlgorithmConfig,
        model_cfg: ModelConfig,
        runner_cfg: RunnerConfig,
        env: Box<dyn VecEnv>,
        comm: Arc<dyn Communicator>,
    ) -> Result<Self, String> {
        algo_cfg.validate("algorithm").map_err(|e| e.to_string())?;
        model_cfg
            .validate("model", algo_cfg.kind, algo_cfg.critic_fit)
            .map_err(|e| e.to_string())?;
        let ppo = Ppo::new(&algo_cfg, &model_cfg, &env.spec(), runner_cfg.seed)?;
        Self::with_algorithm_across(algo_cfg, model_cfg, runner_cfg, env, ppo, comm)
    }
}

impl<A: OnPolicyAlgorithm> OnPolicyRunner<A> {
    /// A runner around `algo` (built for `env`'s shapes); resets the env
    /// from the run seed.
    pub fn with_algorithm(
        algo_cfg: AlgorithmConfig,
        model_cfg: ModelConfig,
        runner_cfg: RunnerConfig,
        env: Box<dyn VecEnv>,
        algo: A,
    ) -> Result<Self, String> {
        Self::with_algorithm_across(algo_cfg, model_cfg, runner_cfg, env, algo, single_process())
    }

    /// [`with_algorithm`](Self::with_algorithm) as one rank of the
    /// data-parallel run `comm`: the algorithm and the env join it, and
    /// this rank's envs are reset from its own seed
    /// ([`rank_seed`](crate::comm::rank_seed)); the model, drawn from the
    /// run seed, is the same on every rank.
    pub fn with_algorithm_across(
        algo_cfg: AlgorithmConfig,
        model_cfg: ModelConfig,
        runner_cfg: RunnerConfig,
        mut env: Box<dyn VecEnv>,
        mut algo: A,
        comm: Arc<dyn Communicator>,
    ) -> Result<Self, String> {
        algo_cfg.validate("algorithm").map_err(|e| e.to_string())?;
        algo.set_communicator(comm.clone())?;
        env.set_communicator(comm.clone());
        let spec = env.spec();
        let n = spec.num_envs;
        let critic_reads_policy_obs = model_cfg.critic_obs == CriticObs::Policy;
        let critic_in_dim = if critic_reads_policy_obs {
            spec.obs_dim
        } else {
            spec.critic_obs_dim
        };
        env.reset(
            env_seed(rank_seed(runner_cfg.seed, comm.rank())),
            runner_cfg.random_episode_length,
        );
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
            comm,
            norm_scratch: Vec::new(),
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
        if update_stats {
            // Both normalizers' batches in one reduction across ranks (the
            // critic has its own only when it reads the privileged obs).
            let (comm, scratch) = (self.comm.as_ref(), &mut self.norm_scratch);
            let obs = self.obs_normalizer.as_mut().map(|m| (m, &buf.obs[..]));
            let critic = self
                .critic_normalizer
                .as_mut()
                .map(|m| (m, &buf.critic_obs[..]));
            match (obs, critic) {
                (Some(a), Some(b)) => update_all_across(&mut [a, b], n, comm, scratch),
                (Some(a), None) | (None, Some(a)) => update_all_across(&mut [a], n, comm, scratch),
                (None, None) => {}
            }
        }
        match &mut self.obs_normalizer {
            Some(norm) => norm.normalize(&buf.obs, &mut self.obs_n),
            None => self.obs_n.copy_from_slice(&buf.obs),
        }
        if self.critic_reads_policy_obs {
            self.critic_n.copy_from_slice(&self.obs_n);
        } else {
            match &mut self.critic_normalizer {
                Some(norm) => norm.normalize(&buf.critic_obs, &mut self.critic_n),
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

    /// Env steps per iteration over every rank.
    pub fn steps_per_iteration(&self) -> usize {
        self.env.spec().num_envs * self.algo_cfg.num_steps_per_env * self.comm.size()
    }

    /// The run's communicator (a [`SingleProcess`](crate::comm::SingleProcess) unless built across ranks).
    pub fn communicator(&self) -> &Arc<dyn Communicator> {
        &self.comm
    }

    /// A fingerprint of the state every rank must share: the observation
    /// normalizers and the algorithm's parameters and optimizer state.
    pub fn sync_fingerprint(&self) -> u64 {
        let mut fp = Fingerprint::default();
        for n in [&self.obs_normalizer, &self.critic_normalizer]
            .into_iter()
            .flatten()
        {
            fp.f64s(&n.mean).f64s(&n.var).u64(n.count);
        }
        fp.u64(self.algo.sync_fingerprint())
            .u64(self.iteration as u64)
            .u64(self.total_steps);
        fp.value()
    }

    /// After a resume from another rank's checkpoint (the run had fewer
    /// ranks than now): this rank goes on from the copy of rank 0's envs it
    /// loaded, with random draws of its own from here on (the env's and the
    /// action noise, seeded from the rank and the iteration, so they repeat
    /// no earlier stream); the copies part within a few steps. Everything
    /// shared (model, optimizer, normalizers, counters, curricula) stays as
    /// loaded.
    pub fn fork_rank_state(&mut self) {
        let rank = self.comm.rank();
        let seed = rank_seed(self.runner_cfg.seed ^ ((self.iteration as u64) << 32), rank);
        self.env.reseed(env_seed(seed));
        self.algo.reseed(seed);
    }

    /// Checks that every rank holds what rank 0 holds (see
    /// [`sync_fingerprint`](Self::sync_fingerprint)); `when` says at which
    /// point, for the message. Collective.
    pub fn check_in_sync(&self, when: &str) -> Result<(), String> {
        if self.comm.size() == 1 {
            return Ok(());
        }
        let mine = self.sync_fingerprint().to_le_bytes();
        let all = self.comm.all_gather_bytes(&mine);
        if let Some(r) = all.iter().position(|b| b[..] != all[0][..]) {
            return Err(format!(
                "rank {r}'s parameters, optimizer or normalizer state differ from rank 0's {when}; the ranks no longer train one model"
            ));
        }
        Ok(())
    }

    /// Steps every env `num_steps_per_env` times, the algorithm acting.
    pub fn collect(&mut self) -> Result<CollectionBreakdown, String> {
        let spec = self.env.spec();
        let (n, od) = (spec.num_envs, spec.obs_dim);
        let num_steps = self.algo_cfg.num_steps_per_env;
        let mut parts = CollectionBreakdown::default();
        // Parts from before this collection (a reset, say) are not its own.
        self.env.drain_timings();
        for t in 0..num_steps {
            let t0 = Instant::now();
            let actions = self.algo.act(&self.obs_n, &self.critic_n, t);
            let t1 = Instant::now();
            self.env.step(actions);
            parts.act += (t1 - t0).as_secs_f64();
            parts.env += t1.elapsed().as_secs_f64();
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
        self.total_steps += (num_steps * n * self.comm.size()) as u64;
        parts.env_parts = self.env.drain_timings();
        Ok(parts)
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
        let comm_before = self.comm.stats();
        self.extras.clear();
        let finished_before = self.episodes.finished;
        let collection = self.collect()?;
        let collection_time = start.elapsed().as_secs_f64();
        let learn_start = Instant::now();
        self.compute_returns();
        let returns_time = learn_start.elapsed().as_secs_f64();
        let update = self.algo.update()?;
        let learning_time = learn_start.elapsed().as_secs_f64();
        self.iteration += 1;
        let mut log = IterationLog {
            iteration: self.iteration,
            total_steps: self.total_steps,
            collection_time,
            learning_time,
            returns_time,
            collection,
            update,
            mean_reward: self.episodes.mean_return(),
            mean_episode_length: self.episodes.mean_length(),
            episodes_finished: self.episodes.finished - finished_before,
            extras: self.extras.clone(),
            comm: CommStats::default(),
            ranks: self.comm.size(),
        };
        if self.comm.size() > 1 {
            self.pool_episode_statistics(&mut log)?;
            self.check_in_sync(&format!("after the update of iteration {}", self.iteration))?;
            log.comm = self.comm.stats().since(&comm_before);
        }
        Ok(log)
    }

    /// Replaces the log's episode figures by those of every rank's: the
    /// means over the union of the ranks' last-100-episode windows, the
    /// episodes finished on all ranks, the extras' sums and counts merged
    /// in rank order (so every rank, and its curriculum and stop decisions,
    /// sees the same numbers).
    fn pool_episode_statistics(&self, log: &mut IterationLog) -> Result<(), String> {
        let e = &self.episodes;
        let mut v = [
            e.returns.iter().sum::<f64>(),
            e.returns.len() as f64,
            e.lengths.iter().sum::<f64>(),
            e.lengths.len() as f64,
            log.episodes_finished as f64,
        ];
        self.comm.sum_f64(&mut v);
        log.mean_reward = (v[1] > 0.0).then(|| v[0] / v[1]);
        log.mean_episode_length = (v[3] > 0.0).then(|| v[2] / v[3]);
        log.episodes_finished = v[4] as u64;
        let mine = serde_json::to_vec(&log.extras).map_err(|e| e.to_string())?;
        let mut pooled = EpisodeExtras::default();
        for (r, bytes) in self.comm.all_gather_bytes(&mine).iter().enumerate() {
            let x: EpisodeExtras = serde_json::from_slice(bytes)
                .map_err(|e| format!("rank {r} sent unreadable episode logs: {e}"))?;
            pooled.merge(&x);
        }
        log.extras = pooled;
        Ok(())
    }

    pub fn model(&self) -> &dyn ActorCritic {
        self.algo.model()
    }

    pub fn model_mut(&mut self) -> &mut dyn ActorCritic {
        self.algo.model_mut()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log_keys::*;

    /// 2 workers; 1.0 s inside the env of a 1.5 s collection: the parts
    /// (2 x 0.6 + 0.2 + 0.1 + 0.1 CPU-s over 2 workers = 0.8 s busy, 0.05 s
    /// serial) leave 0.15 s idle, and 1.5 - 0.3 - 1.0 = 0.2 s is the runner's.
    #[test]
    fn the_collection_parts_add_up_to_its_time() {
        let b = CollectionBreakdown {
            act: 0.3,
            env: 1.0,
            env_parts: StepTimings {
                physics: 1.2,
                rewards: 0.2,
                resets: 0.1,
                observations: 0.1,
                serial_wall: 0.05,
                threads: 2,
            },
        };
        let v: std::collections::BTreeMap<_, _> = b.scalars(1.5).into_iter().collect();
        let want = [
            (PERF_ACT_TIME, 0.3),
            (PERF_ENV_TIME, 1.0),
            (PERF_RUNNER_TIME, 0.2),
            (PERF_PHYSICS_TIME, 0.6),
            (PERF_REWARDS_TIME, 0.1),
            (PERF_RESETS_TIME, 0.05),
            (PERF_OBSERVATIONS_TIME, 0.05),
            (PERF_SERIAL_TIME, 0.05),
            (PERF_IDLE_TIME, 0.15),
        ];
        assert_eq!(v.len(), want.len());
        for (k, x) in want {
            assert!((v[k] - x).abs() < 1e-12, "{k}: {} != {x}", v[k]);
        }
        let parts: f64 = [
            PERF_PHYSICS_TIME,
            PERF_REWARDS_TIME,
            PERF_RESETS_TIME,
            PERF_OBSERVATIONS_TIME,
            PERF_SERIAL_TIME,
            PERF_IDLE_TIME,
        ]
        .iter()
        .map(|k| v[k])
        .sum();
        assert!((parts - v[PERF_ENV_TIME]).abs() < 1e-12);
        assert!((v[PERF_ACT_TIME] + v[PERF_ENV_TIME] + v[PERF_RUNNER_TIME] - 1.5).abs() < 1e-12);
    }

    /// An env without a breakdown logs the runner's three parts only.
    #[test]
    fn an_env_without_timings_logs_act_env_and_runner() {
        let b = CollectionBreakdown {
            act: 0.1,
            env: 0.2,
            env_parts: StepTimings::default(),
        };
        let keys: Vec<_> = b.scalars(0.4).into_iter().map(|(k, _)| k).collect();
        assert_eq!(keys, [PERF_ACT_TIME, PERF_ENV_TIME, PERF_RUNNER_TIME]);
    }
}
