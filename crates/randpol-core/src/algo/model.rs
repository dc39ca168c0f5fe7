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

    /// Range of the raw std parameter (`std` or `log_std`) in the trainable buffer.
    fn std_range(&self) -> Range<usize> {
        let l = self.layout();
        l.get("std")
            .or_else(|| l.get("log_std"))
            .expect("every model has a std")
            .range()
    }
    /// Whether the std tensor holds log-stds (`model.std_parametrization = "log"`).
    fn log_std(&self) -> bool {
        self.layout().get("log_std").is_some()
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

    /// Closed-form critic readout fit on the kept features, blended into the
    /// readout with weight `ema` (1 replaces it); only RANDPOL has one.
    fn fit_critic_ridge(
        &mut self,
        _st: &RolloutStorage,
        _opts: &super::ridge::RidgeOptions,
        _ema: f64,
        _comm: &dyn crate::comm::Communicator,
    ) -> Result<(), String> {
        Err(
            "critic_fit = \"ridge\" needs a fixed feature map (algorithm.kind = \"randpol\")"
                .into(),
        )
    }

    /// Estimates the actor readout's Fisher matrix from the kept features
    /// (`actor_step = "natural"`); only RANDPOL has one.
    fn prepare_natural_actor(
        &mut self,
        _st: &RolloutStorage,
        _damping: f64,
        _comm: &dyn crate::comm::Communicator,
    ) -> Result<(), String> {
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

    /// Writes the loss gradient with respect to the std, `d_std`, into the
    /// gradient buffer in the std tensor's own units: as is for a direct
    /// std, times the std for a log-std (chain rule).
    fn set_std_gradient(&mut self, d_std: &[f64]) {
        let sr = self.std_range();
        let log = self.log_std();
        let mut std_now = vec![0.0f32; sr.len()];
        self.effective_std(&mut std_now);
        let (_, grads) = self.params_and_grads();
        for ((g, d), s) in grads[sr].iter_mut().zip(d_std).zip(&std_now) {
            *g = if log {
                (*d * *s as f64) as f32
            } else {
                *d as f32
            };
        }
    }

    /// The std in use (the raw parameter clamped positive, or the
    /// exponential of the log-std).
    fn effective_std(&self, out: &mut [f32]) {
        let r = self.std_range();
        let log = self.log_std();
        for (o, &s) in out.iter_mut().zip(&self.params()[r]) {
            *o = if log {
                s.exp()
            } else {
                crate::nn::DiagGaussian::effective_std(s)
            };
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
        setup_cfg(kind, steps, |c| c.randpol_critic = randpol_critic)
    }

    fn setup_cfg(
        kind: AlgorithmKind,
        steps: usize,
        edit: impl Fn(&mut ModelConfig),
    ) -> (Box<dyn ActorCritic>, RolloutStorage, LossCoefs) {
        let mut cfg = ModelConfig {
            actor_hidden: vec![6],
            critic_hidden: vec![5],
            init_std: 0.8,
            ..Default::default()
        };
        edit(&mut cfg);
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

    /// The RANDPOL authors' construction, in this model's terms.
    fn reference_model(c: &mut ModelConfig) {
        c.actor_hidden = vec![7, 6];
        c.critic_hidden = vec![6, 5];
        c.feature_output_activation = false;
        c.feature_init_scale = 3f64.sqrt();
        c.feature_bias_init = crate::config::BiasInit::Zero;
        c.readout_init = crate::config::ReadoutInit::Zero;
        c.std_parametrization = crate::config::StdParametrization::Log;
    }

    #[test]
    fn log_std_gradients_match_finite_differences_in_log_space() {
        check_model(setup_cfg(AlgorithmKind::Randpol, STEPS, |c| {
            c.std_parametrization = crate::config::StdParametrization::Log;
        }));
        check_model(setup_cfg(AlgorithmKind::Ppo, STEPS, |c| {
            c.std_parametrization = crate::config::StdParametrization::Log;
        }));
    }

    #[test]
    fn reference_construction_gradients_match_finite_differences() {
        let (mut model, st, c) = setup_cfg(AlgorithmKind::Randpol, STEPS, reference_model);
        // Zero readouts have zero feature gradients only through the mean's
        // dependence; move them off zero so every entry is exercised.
        for (i, p) in model.params_and_grads().0.iter_mut().enumerate() {
            *p += pattern(i, 0.05);
        }
        check_model((model, st, c));
    }

    /// Zero biases, weights within sqrt(3)/sqrt(fan_in) (and reaching
    /// close to it), a linear feature layer, zero readouts: the mean action
    /// and the value start at exactly 0, and a feature equals the hand
    /// product W2 elu(W1 x) with no activation on top.
    #[test]
    fn reference_construction_draws_and_computes_the_features_by_hand() {
        let (mut model, _, _) = setup_cfg(AlgorithmKind::Randpol, STEPS, reference_model);
        let fl = model.frozen_layout().clone();
        let frozen = model.frozen().to_vec();
        for e in &fl.entries {
            let v = &frozen[e.range()];
            if e.name.ends_with("bias") {
                assert!(v.iter().all(|&b| b == 0.0), "{} not zero", e.name);
            } else {
                let fan_in = e.shape[1] as f32;
                let bound = 3f32.sqrt() / fan_in.sqrt();
                let max = v.iter().fold(0.0f32, |m, x| m.max(x.abs()));
                assert!(
                    max <= bound && max > 0.6 * bound,
                    "{}: max {max}, bound {bound}",
                    e.name
                );
            }
        }
        let x: Vec<f32> = (0..OBS).map(|i| pattern(i, 2.0)).collect();
        let cx: Vec<f32> = (0..CRITIC_IN).map(|i| pattern(i + 3, 2.0)).collect();
        let (mut mu, mut v) = (vec![1.0f32; ACT], vec![1.0f32; 1]);
        model.act(&x, &cx, 1, &mut mu, &mut v, None);
        assert!(mu.iter().all(|&m| m == 0.0) && v[0] == 0.0, "{mu:?} {v:?}");
        // Features by hand, through the export's layer view of the actor.
        let layers = model.policy_layers();
        assert_eq!(layers.len(), 3);
        assert!(layers[0].activation.is_some() && layers[1].activation.is_none());
        let elu = |z: f32| if z > 0.0 { z } else { z.exp() - 1.0 };
        let h: Vec<f32> = (0..7)
            .map(|o| elu((0..OBS).map(|i| layers[0].weight[o * OBS + i] * x[i]).sum()))
            .collect();
        let phi: Vec<f32> = (0..6)
            .map(|o| (0..7).map(|i| layers[1].weight[o * 7 + i] * h[i]).sum())
            .collect();
        // A readout that picks feature 2 into action 1 reads the feature back.
        let w = model.layout().get("actor.readout.weight").unwrap().range();
        model.params_and_grads().0[w.start + 6 + 2] = 1.0;
        model.mean_action(&x, 1, &mut mu);
        assert!((mu[1] - phi[2]).abs() < 1e-5, "{} vs {}", mu[1], phi[2]);
    }

    /// The reference critic fit blends the closed-form solution in with
    /// weight tau: from a zero readout, one fit gives tau times the full
    /// fit, a second 1 - (1 - tau)^2 of it.
    #[test]
    fn ridge_fit_with_ema_moves_the_readout_a_fraction_tau_of_the_way() {
        use crate::algo::ridge::RidgeOptions;
        use crate::config::RidgeScale;
        let (mut full, st, _) = setup_cfg(AlgorithmKind::Randpol, STEPS, reference_model);
        let (mut ema, _, _) = setup_cfg(AlgorithmKind::Randpol, STEPS, reference_model);
        let opts = RidgeOptions {
            lambda: 1e-2,
            scale: RidgeScale::Absolute,
            standardize: true,
        };
        full.fit_critic_ridge(&st, &opts, 1.0, &crate::comm::SingleProcess)
            .unwrap();
        ema.fit_critic_ridge(&st, &opts, 0.25, &crate::comm::SingleProcess)
            .unwrap();
        let r = full.critic_range();
        let (f, e1) = (
            full.params()[r.clone()].to_vec(),
            ema.params()[r.clone()].to_vec(),
        );
        assert!(f.iter().any(|x| x.abs() > 1e-3));
        for (a, b) in f.iter().zip(&e1) {
            assert!((0.25 * a - b).abs() < 1e-5 * (1.0 + a.abs()), "{a} {b}");
        }
        ema.fit_critic_ridge(&st, &opts, 0.25, &crate::comm::SingleProcess)
            .unwrap();
        for (a, b) in f.iter().zip(&ema.params()[r]) {
            assert!((0.4375 * a - b).abs() < 1e-5 * (1.0 + a.abs()), "{a} {b}");
        }
    }

    /// A KL threshold every minibatch exceeds stops the update after its
    /// first step (sample KL: the stored log-probs are off by a pattern, so
    /// the ratios are not 1), and a large entropy bonus pushes the log-std
    /// into its upper clamp in that one step.
    #[test]
    fn kl_early_stop_takes_one_step_and_the_log_std_is_clamped_after_it() {
        use crate::algo::PpoUpdate;
        use crate::config::{AlgorithmConfig, KlEstimator};
        let (mut model, mut st, _) = setup_cfg(AlgorithmKind::Randpol, STEPS, |c| {
            reference_model(c);
            c.init_std = 7.0;
        });
        let cfg = AlgorithmConfig {
            kind: AlgorithmKind::Randpol,
            num_mini_batches: 2,
            learning_rate: 0.5,
            schedule: crate::config::Schedule::Fixed,
            entropy_coef: 10.0,
            kl_early_stop: true,
            kl_threshold: 1e-9,
            kl_estimator: KlEstimator::Sample,
            ..Default::default()
        };
        let mcfg = ModelConfig {
            std_parametrization: crate::config::StdParametrization::Log,
            ..Default::default()
        };
        let mut update = PpoUpdate::new(&cfg, model.layout().total, 1).with_model(&mcfg);
        let stats = update.update(model.as_mut(), &mut st).unwrap();
        assert_eq!(stats.gradient_steps, 1);
        let r = model.std_range();
        assert!(model.log_std());
        let v = &model.params()[r];
        assert!(v.iter().all(|&x| x == 2.0), "{v:?}");
    }
}
