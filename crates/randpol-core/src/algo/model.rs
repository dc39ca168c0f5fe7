//! What the PPO update needs from an actor-critic.

use super::loss::{LossCoefs, LossSums};
use super::mlp_model::MlpActorCritic;
use super::randpol_model::RandomFeatureActorCritic;
use crate::config::{AlgorithmKind, ModelConfig};
use crate::params::ParamLayout;
use crate::storage::RolloutStorage;
use std::ops::Range;

/// Input and output sizes of a model, and how many rollout samples it keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelShape {
    pub obs_dim: usize,
    /// What the critic reads (the privileged or the policy observation).
    pub critic_in_dim: usize,
    pub action_dim: usize,
    /// Rollout samples (`num_envs * num_steps`); RANDPOL keeps features for each.
    pub rollout_samples: usize,
    /// Rows of one acting call (`num_envs`).
    pub act_batch: usize,
    /// Rows of one minibatch.
    pub minibatch: usize,
}

pub trait ActorCritic: Send {
    /// The trainable tensors (a flat buffer: actor part, `std`, critic part).
    fn layout(&self) -> &ParamLayout;
    fn params(&self) -> &[f32];
    /// Parameters and their gradient buffer, borrowed together for the optimizer.
    fn params_and_grads(&mut self) -> (&mut [f32], &mut [f32]);
    /// The frozen tensors (empty for PPO).
    fn frozen_layout(&self) -> &ParamLayout;
    fn frozen(&self) -> &[f32];
    fn frozen_mut(&mut self) -> &mut [f32];

    /// Range of the raw std parameter in the trainable buffer.
    fn std_range(&self) -> Range<usize> {
        self.layout()
            .get("std")
            .expect("every model has a std")
            .range()
    }
    /// Range of the critic's trainable tensors.
    fn critic_range(&self) -> Range<usize> {
        self.layout().prefix_range("critic")
    }

    /// Policy mean and value for `n` rows. With `slot = Some(t)` the rows are
    /// rollout step `t` (RANDPOL keeps their features for the update).
    fn act(
        &mut self,
        obs: &[f32],
        critic_in: &[f32],
        n: usize,
        mu: &mut [f32],
        values: &mut [f32],
        slot: Option<usize>,
    );

    /// Values only (the bootstrap pass after the last step).
    fn values(&mut self, critic_in: &[f32], n: usize, values: &mut [f32]);

    /// Deterministic action (the mean) for `n` rows, for evaluation and export checks.
    fn mean_action(&mut self, obs: &[f32], n: usize, mu: &mut [f32]);

    /// Fills the gradient buffer with the gradient of the PPO loss over
    /// minibatch `idx` (the entropy term excluded; the update adds it).
    fn minibatch_gradients(
        &mut self,
        st: &RolloutStorage,
        idx: &[u32],
        coefs: &LossCoefs,
    ) -> LossSums;

    /// Values of rollout samples `idx` under the current critic (diagnostics, tests).
    fn rollout_values(&mut self, st: &RolloutStorage, idx: &[u32], out: &mut [f32]);

    /// Closed-form critic readout fit on the kept features; only RANDPOL has one.
    fn fit_critic_ridge(&mut self, _st: &RolloutStorage, _lambda: f64) -> Result<(), String> {
        Err(
            "critic_fit = \"ridge\" needs a fixed feature map (algorithm.kind = \"randpol\")"
                .into(),
        )
    }

    /// Whether the rollout storage must keep observations (PPO re-runs the
    /// networks on them; RANDPOL keeps features instead).
    fn needs_stored_observations(&self) -> bool;

    /// The std in use (raw parameter clamped positive).
    fn effective_std(&self, out: &mut [f32]) {
        let r = self.std_range();
        for (o, &s) in out.iter_mut().zip(&self.params()[r]) {
            *o = crate::nn::DiagGaussian::effective_std(s);
        }
    }
}

/// Builds the configured model; `seed` drives the frozen draw and the init.
pub fn build_model(
    kind: AlgorithmKind,
    cfg: &ModelConfig,
    shape: ModelShape,
    seed: u64,
) -> Box<dyn ActorCritic> {
    match kind {
        AlgorithmKind::Ppo => Box::new(MlpActorCritic::new(cfg, shape, seed)),
        AlgorithmKind::Randpol => Box::new(RandomFeatureActorCritic::new(cfg, shape, seed)),
    }
}

/// `(trainable, total)` parameter counts of a configuration, without
/// allocating rollout buffers.
pub fn parameter_counts(
    kind: AlgorithmKind,
    cfg: &ModelConfig,
    obs_dim: usize,
    critic_in_dim: usize,
    action_dim: usize,
) -> (usize, usize) {
    let shape = ModelShape {
        obs_dim,
        critic_in_dim,
        action_dim,
        rollout_samples: 0,
        act_batch: 1,
        minibatch: 1,
    };
    let m = build_model(kind, cfg, shape, 0);
    (m.layout().total, m.layout().total + m.frozen_layout().total)
}

/// Copies rows `idx` of `src` (`[*, dim]`) into `dst` (`[idx.len(), dim]`).
pub fn gather_rows(src: &[f32], dim: usize, idx: &[u32], dst: &mut [f32]) {
    use rayon::prelude::*;
    dst[..idx.len() * dim]
        .par_chunks_mut(dim * 256)
        .zip(idx.par_chunks(256))
        .for_each(|(d, ix)| {
            for (row, &s) in d.chunks_exact_mut(dim).zip(ix) {
                let s = s as usize;
                row.copy_from_slice(&src[s * dim..(s + 1) * dim]);
            }
        });
}
