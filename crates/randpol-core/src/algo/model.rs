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

    /// Estimates the actor readout's Fisher matrix from the kept features
    /// (`actor_step = "natural"`); only RANDPOL has one.
    fn prepare_natural_actor(&mut self, _st: &RolloutStorage, _damping: f64) -> Result<(), String> {
        Err(
            "actor_step = \"natural\" needs a fixed feature map (algorithm.kind = \"randpol\")"
                .into(),
        )
    }

    /// Turns the actor readout's gradient in the gradient buffer into its
    /// natural gradient under the policy std `std`; returns the range of the
    /// buffer it covers and `g . F^-1 g` (the step's KL per squared step
    /// size, times 2).
    fn natural_actor_gradient(&mut self, _std: &[f32]) -> (Range<usize>, f64) {
        (0..0, 0.0)
    }

    /// The policy mean as a chain of dense layers over normalized
    /// observations (for export to ONNX).
    fn policy_layers(&self) -> Vec<crate::nn::DenseLayer<'_>>;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algo::loss::LossCoefs;
    use crate::config::RandpolCritic;
    use crate::nn::DiagGaussian;

    const ENVS: usize = 8;
    const STEPS: usize = 2;
    const OBS: usize = 3;
    const CRITIC_IN: usize = 4;
    const ACT: usize = 2;

    fn pattern(i: usize, scale: f32) -> f32 {
        ((i * 37 % 23) as f32 / 11.0 - 1.0) * scale
    }

    /// A model and a filled rollout whose samples sit away from the loss's
    /// kinks (ratios and value changes inside the clip range).
    fn setup(kind: AlgorithmKind) -> (Box<dyn ActorCritic>, RolloutStorage, LossCoefs) {
        setup_with(kind, RandpolCritic::RandomFeatures, STEPS)
    }

    fn setup_with(
        kind: AlgorithmKind,
        randpol_critic: RandpolCritic,
        steps: usize,
    ) -> (Box<dyn ActorCritic>, RolloutStorage, LossCoefs) {
        let cfg = ModelConfig {
            actor_hidden: vec![6],
            critic_hidden: vec![5],
            init_std: 0.8,
            randpol_critic,
            ..Default::default()
        };
        let n = ENVS * steps;
        let shape = ModelShape {
            obs_dim: OBS,
            critic_in_dim: CRITIC_IN,
            action_dim: ACT,
            rollout_samples: n,
            act_batch: ENVS,
            minibatch: n,
        };
        let mut model = build_model(kind, &cfg, shape, 3);
        let mut st = RolloutStorage::new(
            ENVS,
            steps,
            OBS,
            CRITIC_IN,
            ACT,
            model.needs_stored_observations(),
        );
        let mut std = vec![0.0f32; ACT];
        model.effective_std(&mut std);
        let (mut mu, mut v) = (vec![0.0f32; ENVS * ACT], vec![0.0f32; ENVS]);
        for t in 0..steps {
            let obs: Vec<f32> = (0..ENVS * OBS).map(|i| pattern(i + 100 * t, 1.5)).collect();
            let cobs: Vec<f32> = (0..ENVS * CRITIC_IN)
                .map(|i| pattern(i + 7 + 100 * t, 1.5))
                .collect();
            model.act(&obs, &cobs, ENVS, &mut mu, &mut v, Some(t));
            let b = t * ENVS;
            if !st.obs.is_empty() {
                st.obs[b * OBS..(b + ENVS) * OBS].copy_from_slice(&obs);
                st.critic_obs[b * CRITIC_IN..(b + ENVS) * CRITIC_IN].copy_from_slice(&cobs);
            }
            for e in 0..ENVS {
                let s = b + e;
                for j in 0..ACT {
                    st.actions[s * ACT + j] = mu[e * ACT + j] + pattern(s * ACT + j, 0.9);
                    st.mu[s * ACT + j] = mu[e * ACT + j];
                    st.sigma[s * ACT + j] = std[j];
                }
                st.log_probs[s] = DiagGaussian::log_prob(
                    &mu[e * ACT..(e + 1) * ACT],
                    &std,
                    &st.actions[s * ACT..(s + 1) * ACT],
                ) + pattern(s + 3, 0.05);
                st.values[s] = v[e];
                st.returns[s] = v[e] + pattern(s + 5, 1.0);
                st.advantages[s] = pattern(s + 11, 1.2);
            }
        }
        let coefs = LossCoefs {
            clip_param: 0.2,
            value_loss_coef: 0.7,
            use_clipped_value_loss: true,
            inv_batch: 1.0 / n as f32,
        };
        (model, st, coefs)
    }

    fn loss(model: &mut dyn ActorCritic, st: &RolloutStorage, idx: &[u32], c: &LossCoefs) -> f64 {
        let s = model.minibatch_gradients(st, idx, c);
        (s.surrogate + c.value_loss_coef as f64 * s.value) / idx.len() as f64
    }

    /// The whole minibatch gradient (loss, readout or MLP backward, std)
    /// against central differences of the model's own loss.
    fn check(kind: AlgorithmKind) {
        check_model(setup(kind));
    }

    fn check_model((mut model, st, c): (Box<dyn ActorCritic>, RolloutStorage, LossCoefs)) {
        let total = model.layout().total;
        let idx: Vec<u32> = (0..(ENVS * STEPS) as u32).rev().collect();
        model.minibatch_gradients(&st, &idx, &c);
        let (_, g) = model.params_and_grads();
        let grads = g.to_vec();
        let n = model.layout().total;
        let h = 2e-3f32;
        for i in 0..n {
            let orig = model.params()[i];
            model.params_and_grads().0[i] = orig + h;
            let lp = loss(model.as_mut(), &st, &idx, &c);
            model.params_and_grads().0[i] = orig - h;
            let lm = loss(model.as_mut(), &st, &idx, &c);
            model.params_and_grads().0[i] = orig;
            let fd = (lp - lm) / (2.0 * h as f64);
            assert!(
                (fd - grads[i] as f64).abs() < 2e-3 * (1.0 + fd.abs()),
                "param {i} of {total}: finite difference {fd}, backward {}",
                grads[i]
            );
        }
    }

    #[test]
    fn randpol_readout_gradients_match_finite_differences() {
        check(AlgorithmKind::Randpol);
    }

    #[test]
    fn ppo_model_gradients_match_finite_differences() {
        check(AlgorithmKind::Ppo);
    }

    #[test]
    fn randpol_with_trained_critic_gradients_match_finite_differences() {
        check_model(setup_with(
            AlgorithmKind::Randpol,
            RandpolCritic::Mlp,
            STEPS,
        ));
    }

    /// The loss is a sum over rows: a minibatch's gradient is the sum of its
    /// halves' (with the same 1/batch), which checks how the fused chunks and
    /// tasks hand a trained critic its rows back.
    #[test]
    fn trained_critic_gradient_over_many_chunks_is_the_sum_of_its_halves() {
        let (mut model, st, c) = setup_with(AlgorithmKind::Randpol, RandpolCritic::Mlp, 200);
        let idx: Vec<u32> = (0..(ENVS * 200) as u32).map(|i| (i * 7) % 1600).collect();
        model.minibatch_gradients(&st, &idx, &c);
        let whole = model.params_and_grads().1.to_vec();
        let (lo, hi) = idx.split_at(700);
        model.minibatch_gradients(&st, lo, &c);
        let mut halves = model.params_and_grads().1.to_vec();
        model.minibatch_gradients(&st, hi, &c);
        for (h, g) in halves.iter_mut().zip(model.params_and_grads().1.iter()) {
            *h += g;
        }
        let critic = model.critic_range();
        assert!(critic.len() > 30, "the critic is an MLP");
        for i in 0..whole.len() {
            assert!(
                (whole[i] - halves[i]).abs() <= 1e-4 * (1.0 + whole[i].abs()),
                "param {i}: whole {} vs halves {}",
                whole[i],
                halves[i]
            );
        }
    }
}
