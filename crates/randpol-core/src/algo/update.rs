//! One PPO update over a filled rollout: advantage normalization, one
//! shuffle replayed every epoch, per-minibatch adaptive KL learning rate,
//! gradient-norm clipping and Adam, as rsl_rl's `PPO.update()`.

use super::loss::{LossCoefs, LossSums};
use super::model::ActorCritic;
use crate::comm::{Communicator, SingleProcess};
use crate::config::{
    ActorStep, AlgorithmConfig, CriticFit, KlEstimator, ModelConfig, NATURAL_LR_RANGE, Schedule,
    Shuffle,
};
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
    /// Minibatch steps taken (fewer than epochs x minibatches after a KL
    /// early stop).
    #[serde(default)]
    pub gradient_steps: u64,
}

/// rsl_rl's adaptive schedule: divide by 1.5 above twice the target KL,
/// multiply by 1.5 below half of it, clamped to [1e-5, 1e-2].
pub fn adapt_learning_rate(lr: f64, kl: f64, desired_kl: f64) -> f64 {
    adapt_learning_rate_within(lr, kl, desired_kl, (1e-5, 1e-2))
}

/// The RANDPOL authors' once-per-update rule (`schedule = "kl_capped"`).
pub fn capped_learning_rate(lr: f64, kl: f64, cfg: &AlgorithmConfig) -> f64 {
    let lr = if kl > cfg.kl_threshold {
        lr * cfg.lr_scale_down
    } else if kl < cfg.kl_threshold / 2.0 {
        lr * cfg.lr_scale_up
    } else {
        lr
    };
    lr.clamp(cfg.lr_min, cfg.learning_rate)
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
    /// `[ln min_std, max_log_std]` when the model holds log-stds.
    #[serde(skip)]
    log_std_bounds: Option<(f32, f32)>,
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
            log_std_bounds: None,
        }
    }

    /// Takes the log-std clamp of a `std_parametrization = "log"` model.
    pub fn with_model(mut self, model: &ModelConfig) -> Self {
        if model.std_parametrization == crate::config::StdParametrization::Log {
            self.log_std_bounds = Some((model.min_std.ln() as f32, model.max_log_std as f32));
        }
        self
    }

    fn shuffle(&mut self, total: usize, mb: usize, minibatches: usize) {
        self.perm.clear();
        self.perm.extend(0..total as u32);
        self.perm.shuffle(&mut self.shuffle_rng);
        self.perm.truncate(mb * minibatches);
        // The loss is a mean over each minibatch, so the order inside one does
        // not change the math; visiting its samples in storage order turns
        // RANDPOL's random feature reads into a forward sweep the hardware
        // prefetcher follows.
        for chunk in self.perm.chunks_mut(mb) {
            chunk.sort_unstable();
        }
    }

    /// Runs every epoch and minibatch on `st` (returns and advantages already computed).
    pub fn update(
        &mut self,
        model: &mut dyn ActorCritic,
        st: &mut RolloutStorage,
    ) -> Result<UpdateStats, String> {
        self.update_across(model, st, &SingleProcess)
    }

    /// [`update`](Self::update) as one rank of a data-parallel run: each
    /// rank's minibatch is its share of a global minibatch `size` times as
    /// large. The advantage moments, the ridge fit's and the Fisher matrix's
    /// normal equations are pooled, and every minibatch's gradient and loss
    /// sums are summed across ranks before the KL rule, the clip and the
    /// optimizer see them, so every rank takes the same step.
    pub fn update_across(
        &mut self,
        model: &mut dyn ActorCritic,
        st: &mut RolloutStorage,
        comm: &dyn Communicator,
    ) -> Result<UpdateStats, String> {
        let cfg = self.cfg.clone();
        if cfg.normalize_advantage {
            st.normalize_advantages_across(comm);
        }
        let ridge = cfg.critic_fit == CriticFit::Ridge;
        if ridge {
            let opts = super::ridge::RidgeOptions {
                lambda: cfg.ridge_lambda,
                scale: cfg.ridge_scale,
                standardize: cfg.ridge_standardize_returns,
            };
            model.fit_critic_ridge(st, &opts, cfg.critic_ema, comm)?;
        }
        let natural = cfg.actor_step == ActorStep::Natural;
        if natural {
            model.prepare_natural_actor(st, cfg.natural_damping, comm)?;
        }
        let total = st.num_samples();
        let mb = total / cfg.num_mini_batches;
        if mb == 0 {
            return Err(format!(
                "rollout of {total} samples cannot be split into {} minibatches",
                cfg.num_mini_batches
            ));
        }
        // rsl_rl: one permutation per update, replayed by every epoch;
        // leftovers dropped.
        self.shuffle(total, mb, cfg.num_mini_batches);

        let coefs = LossCoefs {
            clip_param: cfg.clip_param as f32,
            value_loss_coef: cfg.value_loss_coef as f32,
            use_clipped_value_loss: cfg.use_clipped_value_loss,
            inv_batch: 1.0 / mb as f32,
        };
        let std_range = model.std_range();
        let log_std = model.log_std();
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
        let global_mb = (mb * comm.size()) as f64;
        let mut std = vec![0.0f32; a_dim];
        let mut steps = 0usize;
        let mut perm = std::mem::take(&mut self.perm);
        'epochs: for epoch in 0..cfg.num_learning_epochs {
            if epoch > 0 && cfg.shuffle == Shuffle::EveryEpoch {
                self.perm = perm;
                self.shuffle(total, mb, cfg.num_mini_batches);
                perm = std::mem::take(&mut self.perm);
            }
            for k in 0..cfg.num_mini_batches {
                let idx = &perm[k * mb..(k + 1) * mb];
                let mut sums = model.minibatch_gradients(st, idx, &coefs);
                if comm.size() > 1 {
                    let (_, grads) = model.params_and_grads();
                    sums = all_reduce_minibatch(comm, &mut grads[trained.clone()], sums);
                }
                let kl = match cfg.kl_estimator {
                    KlEstimator::Analytic => sums.kl,
                    KlEstimator::Sample => sums.kl_sample,
                } / global_mb;
                if cfg.schedule == Schedule::Adaptive {
                    self.learning_rate =
                        adapt_learning_rate(self.learning_rate, kl, cfg.desired_kl);
                }
                model.effective_std(&mut std);
                let entropy = DiagGaussian::entropy(&std) as f64;
                let (params, grads) = model.params_and_grads();
                for (j, g) in grads[std_range.clone()].iter_mut().enumerate() {
                    let raw = params[std_range.start + j];
                    if log_std {
                        // d(-c_e * entropy)/d(ln std_j) = -c_e
                        *g = (*g as f64 - cfg.entropy_coef) as f32;
                    } else if raw > MIN_STD {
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
                if let (true, Some((lo, hi))) = (log_std, self.log_std_bounds) {
                    for p in &mut params[std_range.clone()] {
                        *p = p.clamp(lo, hi);
                    }
                }

                stats.value_loss += sums.value / global_mb;
                stats.surrogate_loss += sums.surrogate / global_mb;
                stats.entropy += entropy;
                stats.kl += kl;
                stats.clip_fraction += sums.clipped as f64 / global_mb;
                steps += 1;
                if cfg.kl_early_stop && kl > cfg.kl_threshold {
                    break 'epochs;
                }
            }
        }
        self.perm = perm;
        stats.gradient_steps = steps as u64;
        let n = steps as f64;
        stats.value_loss /= n;
        stats.surrogate_loss /= n;
        stats.entropy /= n;
        stats.kl /= n;
        stats.clip_fraction /= n;
        if cfg.schedule == Schedule::KlCapped {
            self.learning_rate = capped_learning_rate(self.learning_rate, stats.kl, &cfg);
        }
        stats.learning_rate = self.learning_rate;
        if natural {
            stats.natural_learning_rate = self.natural_learning_rate;
        }
        model.effective_std(&mut std);
        stats.mean_std = std.iter().map(|&s| s as f64).sum::<f64>() / a_dim as f64;
        Ok(stats)
    }
}

/// Averages one minibatch's gradient (each rank's is a mean over its share)
/// and sums its loss sums across ranks.
fn all_reduce_minibatch(comm: &dyn Communicator, grads: &mut [f32], s: LossSums) -> LossSums {
    comm.sum_f32(grads);
    let inv = 1.0 / comm.size() as f32;
    for g in grads.iter_mut() {
        *g *= inv;
    }
    let mut v = [
        s.surrogate,
        s.value,
        s.kl,
        s.kl_sample,
        s.clipped as f64,
        s.n as f64,
    ];
    comm.sum_f64(&mut v);
    LossSums {
        surrogate: v[0],
        value: v[1],
        kl: v[2],
        kl_sample: v[3],
        clipped: v[4] as u64,
        n: v[5] as u64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capped_schedule_halves_above_the_threshold_and_creeps_up_below_half_of_it() {
        let cfg = AlgorithmConfig {
            learning_rate: 3e-4,
            ..Default::default()
        };
        // Defaults: threshold 0.02, x0.5 / x1.02, floor 3e-5, cap = learning_rate.
        assert!((capped_learning_rate(2e-4, 0.03, &cfg) - 1e-4).abs() < 1e-15);
        assert!((capped_learning_rate(2e-4, 0.005, &cfg) - 2.04e-4).abs() < 1e-15);
        assert_eq!(capped_learning_rate(2e-4, 0.015, &cfg), 2e-4);
        assert_eq!(capped_learning_rate(3e-4, 0.001, &cfg), 3e-4); // at the cap
        assert_eq!(capped_learning_rate(4e-5, 0.5, &cfg), 3e-5); // floor
    }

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
