//! Learning-phase timing on synthetic rollouts (no env): what `randpol bench
//! learn` reports. The timed span is rsl_rl's learning time: the bootstrap
//! value pass, GAE and every epoch and minibatch of the update.

use crate::algo::model::ModelShape;
use crate::algo::{PpoUpdate, build_model};
use crate::config::{AlgorithmConfig, CriticObs, ModelConfig};
use crate::nn::DiagGaussian;
use crate::rng::{Stream, stream};
use crate::storage::RolloutStorage;
use rand::Rng;
use rand_distr::StandardNormal;
use serde::Serialize;
use std::time::Instant;

#[derive(Debug, Clone, Serialize)]
pub struct LearnBench {
    pub num_envs: usize,
    pub num_steps: usize,
    pub samples_per_iter: usize,
    pub seconds_per_iter: f64,
    pub us_per_sample: f64,
    /// Fastest and slowest timed iteration.
    pub min_seconds: f64,
    pub max_seconds: f64,
}

/// Times `iters` learning phases (after one untimed warm-up) of the
/// configured algorithm at `num_envs` x `algo.num_steps_per_env`.
pub fn bench_learning_phase(
    algo: &AlgorithmConfig,
    model_cfg: &ModelConfig,
    num_envs: usize,
    obs_dim: usize,
    critic_obs_dim: usize,
    action_dim: usize,
    iters: usize,
    seed: u64,
) -> Result<LearnBench, String> {
    algo.validate("algorithm").map_err(|e| e.to_string())?;
    let t_steps = algo.num_steps_per_env;
    let samples = num_envs * t_steps;
    let critic_in = if model_cfg.critic_obs == CriticObs::Policy {
        obs_dim
    } else {
        critic_obs_dim
    };
    let shape = ModelShape {
        obs_dim,
        critic_in_dim: critic_in,
        action_dim,
        rollout_samples: samples,
        act_batch: num_envs,
        minibatch: samples / algo.num_mini_batches,
    };
    let mut model = build_model(algo.kind, model_cfg, shape, seed);
    let mut st = RolloutStorage::new(
        num_envs,
        t_steps,
        obs_dim,
        critic_in,
        action_dim,
        model.needs_stored_observations(),
    );
    let mut update = PpoUpdate::new(algo, model.layout().total, seed);
    let mut rng = stream(seed, Stream::Env);
    let mut obs = vec![0.0f32; num_envs * obs_dim];
    let mut cobs = vec![0.0f32; num_envs * critic_in];
    let mut mu = vec![0.0f32; num_envs * action_dim];
    let mut values = vec![0.0f32; num_envs];
    let mut std = vec![0.0f32; action_dim];
    let mut times = Vec::with_capacity(iters);
    for it in 0..=iters {
        // Synthetic collection (untimed): Gaussian observations, actions from
        // the current policy, random rewards, rare dones.
        model.effective_std(&mut std);
        for t in 0..t_steps {
            for x in obs.iter_mut().chain(cobs.iter_mut()) {
                *x = rng.sample(StandardNormal);
            }
            model.act(&obs, &cobs, num_envs, &mut mu, &mut values, Some(t));
            let base = t * num_envs;
            if !st.obs.is_empty() {
                st.obs[base * obs_dim..(base + num_envs) * obs_dim].copy_from_slice(&obs);
                st.critic_obs[base * critic_in..(base + num_envs) * critic_in]
                    .copy_from_slice(&cobs);
            }
            for e in 0..num_envs {
                let s = base + e;
                let (a0, a1) = (s * action_dim, (s + 1) * action_dim);
                st.log_probs[s] = DiagGaussian::sample(
                    &mut rng,
                    &mu[e * action_dim..(e + 1) * action_dim],
                    &std,
                    &mut st.actions[a0..a1],
                );
                st.mu[a0..a1].copy_from_slice(&mu[e * action_dim..(e + 1) * action_dim]);
                st.sigma[a0..a1].copy_from_slice(&std);
                st.values[s] = values[e];
                st.rewards[s] = rng.random_range(-1.0..1.0);
                st.dones[s] = (rng.random_range(0..1000) == 0) as u8;
            }
        }
        let start = Instant::now();
        model.values(&cobs, num_envs, &mut values);
        st.compute_returns(&values, algo.gamma as f32, algo.lam as f32);
        update.update(model.as_mut(), &mut st)?;
        let dt = start.elapsed().as_secs_f64();
        if it > 0 {
            times.push(dt);
        }
    }
    let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
    Ok(LearnBench {
        num_envs,
        num_steps: t_steps,
        samples_per_iter: samples,
        seconds_per_iter: mean,
        us_per_sample: mean / samples as f64 * 1e6,
        min_seconds: times.iter().cloned().fold(f64::INFINITY, f64::min),
        max_seconds: times.iter().cloned().fold(0.0, f64::max),
    })
}
