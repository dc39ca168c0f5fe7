//! PPO as an [`OnPolicyAlgorithm`], as rsl_rl's `algorithms/ppo.py`: the
//! Gaussian's draws, the rollout storage, reward normalization, the
//! time-out bootstrap, GAE and the update. RANDPOL is PPO with a
//! random-feature model ([`build_model`] picks it from the config).

use super::model::{ActorCritic, ModelShape, build_model};
use super::on_policy::OnPolicyAlgorithm;
use super::update::{PpoUpdate, UpdateStats};
use crate::checkpoint::{CheckpointError, CheckpointReader, CheckpointWriter};
use crate::comm::{Communicator, Fingerprint, rank_seed, single_process};
use crate::config::{AlgorithmConfig, CriticObs, ModelConfig};
use crate::env::EnvSpec;
use crate::nn::DiagGaussian;
use crate::normalizer::RewardNormalizer;
use crate::rng::{Stream, stream};
use crate::storage::{RolloutStorage, bootstrap_time_out};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::Deserialize;
use std::sync::Arc;

pub struct Ppo {
    pub cfg: AlgorithmConfig,
    pub model: Box<dyn ActorCritic>,
    pub update: PpoUpdate,
    pub storage: RolloutStorage,
    pub reward_normalizer: Option<RewardNormalizer>,
    pub action_rng: ChaCha8Rng,
    /// Standardized exploration noise per env and action dimension, kept
    /// across steps when `exploration_correlation > 0` (empty otherwise).
    pub exploration_noise: Vec<f32>,
    mu: Vec<f32>,
    values: Vec<f32>,
    actions: Vec<f32>,
    std: Vec<f32>,
    rewards: Vec<f32>,
    done: Vec<bool>,
    /// The run seed, for [`rank_seed`](crate::comm::rank_seed).
    seed: u64,
    comm: Arc<dyn Communicator>,
}

/// PPO's run-state entries in a checkpoint (format 1's keys).
#[derive(Deserialize)]
struct PpoState {
    learning_rate: f64,
    /// The natural actor step's size; absent in checkpoints written before it existed.
    #[serde(default)]
    natural_learning_rate: Option<f64>,
    adam_t: u64,
    action_rng: ChaCha8Rng,
    /// The correlated exploration noise in flight (empty for white noise).
    #[serde(default)]
    exploration_noise: Vec<f32>,
    shuffle_rng: ChaCha8Rng,
    reward_normalizer: Option<RewardNormalizer>,
}

/// A checkpoint's PPO part, read and checked.
pub struct PpoRestored {
    params: Vec<f32>,
    adam_m: Vec<f32>,
    adam_v: Vec<f32>,
    frozen: Vec<f32>,
    state: PpoState,
}

impl Ppo {
    /// Builds the configured model (seeded from `seed`) for `spec`'s shapes,
    /// its optimizer and a rollout storage of `num_steps_per_env` steps.
    pub fn new(
        cfg: &AlgorithmConfig,
        model_cfg: &ModelConfig,
        spec: &EnvSpec,
        seed: u64,
    ) -> Result<Self, String> {
        let n = spec.num_envs;
        let t = cfg.num_steps_per_env;
        let critic_in_dim = if model_cfg.critic_obs == CriticObs::Policy {
            spec.obs_dim
        } else {
            spec.critic_obs_dim
        };
        let samples = n * t;
        let minibatch = samples / cfg.num_mini_batches;
        if minibatch == 0 {
            return Err(format!(
                "algorithm.num_mini_batches = {} exceeds the {samples} samples of a rollout",
                cfg.num_mini_batches
            ));
        }
        let shape = ModelShape {
            obs_dim: spec.obs_dim,
            critic_in_dim,
            action_dim: spec.action_dim,
            rollout_samples: samples,
            act_batch: n,
            minibatch,
        };
        let model = build_model(cfg.kind, model_cfg, shape, seed);
        let storage = RolloutStorage::new(
            n,
            t,
            spec.obs_dim,
            critic_in_dim,
            spec.action_dim,
            model.needs_stored_observations(),
        );
        let update = PpoUpdate::new(cfg, model.layout().total, seed).with_model(model_cfg);
        Ok(Self {
            reward_normalizer: cfg.reward_normalization.then(|| {
                let mut rn = RewardNormalizer::new(n, cfg.gamma);
                rn.reset_on_done = cfg.reward_norm_reset_on_done;
                rn.clip = cfg.reward_norm_clip.map(|c| c as f32);
                rn
            }),
            action_rng: stream(seed, Stream::ActionNoise),
            exploration_noise: Vec::new(),
            mu: vec![0.0; n * spec.action_dim],
            values: vec![0.0; n],
            actions: vec![0.0; n * spec.action_dim],
            std: vec![0.0; spec.action_dim],
            rewards: vec![0.0; n],
            done: vec![false; n],
            cfg: cfg.clone(),
            model,
            update,
            storage,
            seed,
            comm: single_process(),
        })
    }
}

impl OnPolicyAlgorithm for Ppo {
    type Restored = PpoRestored;

    fn act(&mut self, obs: &[f32], critic_obs: &[f32], step: usize) -> &[f32] {
        let (n, a) = (self.storage.num_envs, self.storage.action_dim);
        let (od, cd) = (self.storage.obs_dim, self.storage.critic_obs_dim);
        let rho = self.cfg.exploration_correlation as f32;
        // The parameters do not move during a rollout: the same std every step.
        self.model.effective_std(&mut self.std);
        if rho > 0.0 && self.exploration_noise.is_empty() {
            self.exploration_noise = (0..n * a)
                .map(|_| self.action_rng.sample(StandardNormal))
                .collect();
        }
        self.model.act(
            obs,
            critic_obs,
            n,
            &mut self.mu,
            &mut self.values,
            Some(step),
        );
        let base = step * n;
        if rho > 0.0 {
            for e in 0..n {
                self.storage.log_probs[base + e] = DiagGaussian::sample_correlated(
                    &mut self.action_rng,
                    &self.mu[e * a..(e + 1) * a],
                    &self.std,
                    rho,
                    &mut self.exploration_noise[e * a..(e + 1) * a],
                    &mut self.actions[e * a..(e + 1) * a],
                );
            }
        } else {
            for e in 0..n {
                self.storage.log_probs[base + e] = DiagGaussian::sample(
                    &mut self.action_rng,
                    &self.mu[e * a..(e + 1) * a],
                    &self.std,
                    &mut self.actions[e * a..(e + 1) * a],
                );
            }
        }
        let st = &mut self.storage;
        if !st.obs.is_empty() {
            st.obs[base * od..(base + n) * od].copy_from_slice(obs);
            st.critic_obs[base * cd..(base + n) * cd].copy_from_slice(critic_obs);
        }
        st.actions[base * a..(base + n) * a].copy_from_slice(&self.actions);
        st.mu[base * a..(base + n) * a].copy_from_slice(&self.mu);
        for e in 0..n {
            st.sigma[(base + e) * a..(base + e + 1) * a].copy_from_slice(&self.std);
        }
        st.values[base..base + n].copy_from_slice(&self.values);
        &self.actions
    }

    fn process_env_step(
        &mut self,
        rewards: &[f32],
        terminated: &[u8],
        truncated: &[u8],
        step: usize,
    ) {
        let (n, a) = (self.storage.num_envs, self.storage.action_dim);
        let gamma = self.cfg.gamma as f32;
        let rho = self.cfg.exploration_correlation as f32;
        let base = step * n;
        self.rewards.copy_from_slice(rewards);
        for e in 0..n {
            let done = terminated[e] != 0 || truncated[e] != 0;
            self.done[e] = done;
            self.storage.dones[base + e] = done as u8;
            // A new episode starts from fresh (stationary) noise.
            if done && rho > 0.0 {
                for x in &mut self.exploration_noise[e * a..(e + 1) * a] {
                    *x = self.action_rng.sample(StandardNormal);
                }
            }
        }
        if let Some(rn) = &mut self.reward_normalizer {
            rn.normalize_step_across(&mut self.rewards, &self.done, self.comm.as_ref());
        }
        for e in 0..n {
            self.storage.rewards[base + e] =
                bootstrap_time_out(self.rewards[e], self.values[e], truncated[e] != 0, gamma);
        }
    }

    fn compute_returns(&mut self, critic_obs: &[f32]) {
        let n = self.storage.num_envs;
        self.model.values(critic_obs, n, &mut self.values);
        self.storage
            .compute_returns(&self.values, self.cfg.gamma as f32, self.cfg.lam as f32);
    }

    fn update(&mut self) -> Result<UpdateStats, String> {
        self.update
            .update_across(self.model.as_mut(), &mut self.storage, self.comm.as_ref())
    }

    fn model(&self) -> &dyn ActorCritic {
        self.model.as_ref()
    }

    fn model_mut(&mut self) -> &mut dyn ActorCritic {
        self.model.as_mut()
    }

    fn save_checkpoint(&self, out: &mut CheckpointWriter) -> Result<(), String> {
        let model = self.model.as_ref();
        let params = model.params();
        let adam = &self.update.adam;
        for e in &model.layout().entries {
            let r = e.range();
            out.tensor_f32(format!("param/{}", e.name), &e.shape, &params[r.clone()])?;
            out.tensor_f32(format!("adam_m/{}", e.name), &e.shape, &adam.m[r.clone()])?;
            out.tensor_f32(format!("adam_v/{}", e.name), &e.shape, &adam.v[r])?;
        }
        let frozen = model.frozen();
        for e in &model.frozen_layout().entries {
            out.tensor_f32(format!("frozen/{}", e.name), &e.shape, &frozen[e.range()])?;
        }
        out.state("learning_rate", &self.update.learning_rate)?;
        out.state(
            "natural_learning_rate",
            &Some(self.update.natural_learning_rate),
        )?;
        out.state("adam_t", &adam.t)?;
        out.state("action_rng", &self.action_rng)?;
        out.state("exploration_noise", &self.exploration_noise)?;
        out.state("shuffle_rng", &self.update.shuffle_rng)?;
        out.state("reward_normalizer", &self.reward_normalizer)
    }

    fn read_checkpoint(&self, ckpt: &CheckpointReader<'_>) -> Result<PpoRestored, CheckpointError> {
        let layout = self.model.layout();
        let params = ckpt.read_layout("param", layout)?;
        let adam_m = ckpt.read_layout("adam_m", layout)?;
        let adam_v = ckpt.read_layout("adam_v", layout)?;
        let frozen = ckpt.read_layout("frozen", self.model.frozen_layout())?;
        let state: PpoState = ckpt.state()?;
        if state.reward_normalizer.is_some() != self.reward_normalizer.is_some() {
            return Err(ckpt.error("reward normalization setting differs from this config"));
        }
        Ok(PpoRestored {
            params,
            adam_m,
            adam_v,
            frozen,
            state,
        })
    }

    fn apply_checkpoint(&mut self, r: PpoRestored) {
        let (p, _) = self.model.params_and_grads();
        p.copy_from_slice(&r.params);
        self.model.frozen_mut().copy_from_slice(&r.frozen);
        let s = r.state;
        self.update.adam.m = r.adam_m;
        self.update.adam.v = r.adam_v;
        self.update.adam.t = s.adam_t;
        self.update.learning_rate = s.learning_rate;
        if let Some(lr) = s.natural_learning_rate {
            self.update.natural_learning_rate = lr;
        }
        self.update.shuffle_rng = s.shuffle_rng;
        self.action_rng = s.action_rng;
        self.exploration_noise = s.exploration_noise;
        self.reward_normalizer = s.reward_normalizer;
    }

    fn set_communicator(&mut self, comm: Arc<dyn Communicator>) -> Result<(), String> {
        let rank = comm.rank();
        if rank > 0 {
            let seed = rank_seed(self.seed, rank);
            self.action_rng = stream(seed, Stream::ActionNoise);
            self.update.shuffle_rng = stream(seed, Stream::Shuffle);
        }
        self.comm = comm;
        Ok(())
    }

    fn reseed(&mut self, seed: u64) {
        self.action_rng = stream(seed, Stream::ActionNoise);
        self.update.shuffle_rng = stream(seed, Stream::Shuffle);
    }

    fn sync_fingerprint(&self) -> u64 {
        let mut fp = Fingerprint::default();
        let adam = &self.update.adam;
        fp.f32s(self.model.params())
            .f32s(self.model.frozen())
            .f32s(&adam.m)
            .f32s(&adam.v)
            .u64(adam.t)
            .f64s(&[self.update.learning_rate, self.update.natural_learning_rate]);
        if let Some(rn) = &self.reward_normalizer {
            fp.f64s(&rn.stats.mean)
                .f64s(&rn.stats.var)
                .u64(rn.stats.count);
        }
        fp.value()
    }
}
