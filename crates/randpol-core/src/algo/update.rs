//! One PPO update over a filled rollout: advantage normalization, one
//! shuffle replayed every epoch, per-minibatch adaptive KL learning rate,
//! gradient-norm clipping and Adam, as rsl_rl's `PPO.update()`.

use super::loss::LossCoefs;
use super::model::ActorCritic;
use crate::config::{ActorStep, AlgorithmConfig, CriticFit, NATURAL_LR_RANGE, Schedule};
use crate::nn::DiagGaussian;
use crate::nn::gaussian::MIN_STD;
use crate::optim::{Adam, clip_grad_norm};
use crate::rng::{Stream, stream};
use crate::storage::RolloutStorage;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Means over every gradient step of an update, as rsl_rl logs them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct UpdateStats {
    pub value_loss: f64,
    pub surrogate_loss: f64,
    pub entropy: f64,
    pub kl: f64,
    pub clip_fraction: f64,
    pub learning_rate: f64,
    pub mean_std: f64,
    /// The natural step size after the update (0 when the actor uses Adam).
    #[serde(default)]
    pub natural_learning_rate: f64,
}

/// rsl_rl's adaptive schedule: divide by 1.5 above twice the target KL,
/// multiply by 1.5 below half of it, clamped to [1e-5, 1e-2].
pub fn adapt_learning_rate(lr: f64, kl: f64, desired_kl: f64) -> f64 {
    adapt_learning_rate_within(lr, kl, desired_kl, (1e-5, 1e-2))
}

/// The same rule within other bounds (the natural step's sizes are in other units).
pub fn adapt_learning_rate_within(lr: f64, kl: f64, desired_kl: f64, bounds: (f64, f64)) -> f64 {
    if kl > 2.0 * desired_kl {
        (lr / 1.5).max(bounds.0)
    } else if kl > 0.0 && kl < desired_kl / 2.0 {
        (lr * 1.5).min(bounds.1)
    } else {
        lr
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PpoUpdate {
    pub cfg: AlgorithmConfig,
    pub learning_rate: f64,
    pub adam: Adam,
    pub shuffle_rng: ChaCha8Rng,
    /// The natural actor step's current size (`actor_step = "natural"`).
    #[serde(default)]
    pub natural_learning_rate: f64,
    #[serde(skip)]
    perm: Vec<u32>,
}

impl PpoUpdate {
    pub fn new(cfg: &AlgorithmConfig, num_params: usize, seed: u64) -> Self {
        Self {
            cfg: cfg.clone(),
            learning_rate: cfg.learning_rate,
            adam: Adam::new(num_params),
            shuffle_rng: stream(seed, Stream::Shuffle),
            natural_learning_rate: cfg.natural_learning_rate,
            perm: Vec::new(),
        }
    }

    /// Runs every epoch and minibatch on `st` (returns and advantages already computed).
    pub fn update(
        &mut self,
        model: &mut dyn ActorCritic,
        st: &mut RolloutStorage,
    ) -> Result<UpdateStats, String> {
        let cfg = self.cfg.clone();
        if cfg.normalize_advantage {
            st.normalize_advantages();
        }
        let ridge = cfg.critic_fit == CriticFit::Ridge;
        if ridge {
            model.fit_critic_ridge(st, cfg.ridge_lambda)?;
        }
        let natural = cfg.actor_step == ActorStep::Natural;
        if natural {
            model.prepare_natural_actor(st, cfg.natural_damping)?;
        }
        let total = st.num_samples();
        let mb = total / cfg.num_mini_batches;
        if mb == 0 {
            return Err(format!(
                "rollout of {total} samples cannot be split into {} minibatches",
                cfg.num_mini_batches
            ));
        }
        // One permutation per update, replayed by every epoch; leftovers dropped.
        self.perm.clear();
        self.perm.extend(0..total as u32);
        self.perm.shuffle(&mut self.shuffle_rng);
        self.perm.truncate(mb * cfg.num_mini_batches);
        // The loss is a mean over each minibatch, so the order inside one does
        // not change the math; visiting its samples in storage order turns
        // RANDPOL's random feature reads into a forward sweep the hardware
        // prefetcher follows.
        for chunk in self.perm.chunks_mut(mb) {
            chunk.sort_unstable();
        }

        let coefs = LossCoefs {
            clip_param: cfg.clip_param as f32,
            value_loss_coef: cfg.value_loss_coef as f32,
            use_clipped_value_loss: cfg.use_clipped_value_loss,
            inv_batch: 1.0 / mb as f32,
        };
        let std_range = model.std_range();
        let a_dim = std_range.len();
        let critic = model.critic_range();
        // With a ridge critic the optimizer and the clip see only the actor part.
        let trained = if ridge {
            0..critic.start
        } else {
            0..model.layout().total
        };
        // With the natural actor step, Adam and the norm clip see only the std
        // and the critic: the natural step's size is set by the KL instead.
        let adam_range = if natural {
            std_range.start..trained.end
        } else {
            trained.clone()
        };
        let mut stats = UpdateStats::default();
        let mut std = vec![0.0f32; a_dim];
        let steps = cfg.num_learning_epochs * cfg.num_mini_batches;
        let perm = std::mem::take(&mut self.perm);
        for _epoch in 0..cfg.num_learning_epochs {
            for k in 0..cfg.num_mini_batches {
                let idx = &perm[k * mb..(k + 1) * mb];
                let sums = model.minibatch_gradients(st, idx, &coefs);
                let kl = sums.kl / mb as f64;
                if cfg.schedule == Schedule::Adaptive {
                    self.learning_rate =
                        adapt_learning_rate(self.learning_rate, kl, cfg.desired_kl);
                }
                model.effective_std(&mut std);
                let entropy = DiagGaussian::entropy(&std) as f64;
                let (params, grads) = model.params_and_grads();
                for (j, g) in grads[std_range.clone()].iter_mut().enumerate() {
                    let raw = params[std_range.start + j];
                    if raw > MIN_STD {
                        // d(-c_e * entropy)/d std_j = -c_e / std_j
                        *g += (-cfg.entropy_coef / raw as f64) as f32;
                    } else {
                        *g = 0.0;
                    }
                }
                if ridge {
                    grads[critic.clone()].fill(0.0);
                }
                clip_grad_norm(&mut grads[adam_range.clone()], cfg.max_grad_norm);
                if natural {
                    self.natural_learning_rate = adapt_learning_rate_within(
                        self.natural_learning_rate,
                        kl,
                        cfg.desired_kl,
                        NATURAL_LR_RANGE,
                    );
                    // `std` holds this minibatch's std (set above, before any step).
                    let (readout, quad) = model.natural_actor_gradient(&std);
                    let mut lr = self.natural_learning_rate;
                    if quad > 0.0 {
                        lr = lr.min((2.0 * cfg.desired_kl / quad).sqrt());
                    }
                    let lr = lr as f32;
                    let (params, grads) = model.params_and_grads();
                    for i in readout {
                        params[i] -= lr * grads[i];
                    }
                }
                let (params, grads) = model.params_and_grads();
                self.adam
                    .step(params, grads, self.learning_rate, adam_range.clone());

                stats.value_loss += sums.value / mb as f64;
                stats.surrogate_loss += sums.surrogate / mb as f64;
                stats.entropy += entropy;
                stats.kl += kl;
                stats.clip_fraction += sums.clipped as f64 / mb as f64;
            }
        }
        self.perm = perm;
        let n = steps as f64;
        stats.value_loss /= n;
        stats.surrogate_loss /= n;
        stats.entropy /= n;
        stats.kl /= n;
        stats.clip_fraction /= n;
        stats.learning_rate = self.learning_rate;
        if natural {
            stats.natural_learning_rate = self.natural_learning_rate;
        }
        model.effective_std(&mut std);
        stats.mean_std = std.iter().map(|&s| s as f64).sum::<f64>() / a_dim as f64;
        Ok(stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn learning_rate_schedule_follows_rsl_rl() {
        let d = 0.01;
        assert!((adapt_learning_rate(1e-3, 0.03, d) - 1e-3 / 1.5).abs() < 1e-15);
        assert!((adapt_learning_rate(1e-3, 0.004, d) - 1.5e-3).abs() < 1e-15);
        assert_eq!(adapt_learning_rate(1e-3, 0.01, d), 1e-3);
        assert_eq!(adapt_learning_rate(1e-3, 0.02, d), 1e-3); // exactly 2x: unchanged
        assert_eq!(adapt_learning_rate(1e-3, 0.005, d), 1e-3); // exactly half: unchanged
        assert_eq!(adapt_learning_rate(1e-3, 0.0, d), 1e-3); // zero KL: unchanged
        assert_eq!(adapt_learning_rate(1.2e-5, 1.0, d), 1e-5);
        assert_eq!(adapt_learning_rate(9e-3, 1e-6, d), 1e-2);
    }
}
