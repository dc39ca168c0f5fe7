//! The learning core's configuration: serde structs that reject unknown
//! keys, with the rsl_rl / paper defaults, and range checks that name the key.

use crate::nn::Activation;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AlgorithmKind {
    /// Full MLP actor and critic, everything trained.
    Ppo,
    /// Frozen random hidden layers, trained linear readouts and std.
    Randpol,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Schedule {
    Fixed,
    /// rsl_rl's adaptive-KL learning rate (per minibatch, /1.5 or x1.5).
    Adaptive,
    /// The RANDPOL authors' rule: once per update, on the mean KL of the
    /// minibatches run, x`lr_scale_down` above `kl_threshold`, x`lr_scale_up`
    /// below half of it, within [`lr_min`, `learning_rate`]: it starts at its
    /// cap and can only fall below it and creep back.
    KlCapped,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum KlEstimator {
    /// The closed-form KL between the old and new Gaussians (rsl_rl's).
    #[default]
    Analytic,
    /// The sample estimate `mean(r - 1 - ln r)` of the minibatch's
    /// probability ratios before the step (the RANDPOL authors' "k3").
    Sample,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Shuffle {
    /// One permutation per update, replayed by every epoch (rsl_rl's).
    #[default]
    OncePerUpdate,
    /// A fresh permutation every epoch (the RANDPOL authors' code).
    EveryEpoch,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RidgeScale {
    /// `ridge_lambda` times the mean squared feature: scale-free.
    #[default]
    Relative,
    /// `ridge_lambda` added as is to the diagonal of `X^T X` (the RANDPOL
    /// authors' fit; at 10^5 samples it is almost plain least squares).
    Absolute,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ObsNormalizerStyle {
    /// rsl_rl's `(x - mean) / (std + 0.01)`.
    #[default]
    RslRl,
    /// `(x - mean) / sqrt(var + 1e-8)` (gym's and the RANDPOL authors'
    /// `RunningMeanStd`).
    RunningMeanStd,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CriticFit {
    /// SGD on the clipped value loss with the shared optimizer (the paper).
    Sgd,
    /// Closed-form regularized least squares of the readout on the features.
    Ridge,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActorStep {
    /// Adam on the actor's trainable tensors with the shared learning rate (the paper).
    Adam,
    /// RANDPOL only: the readout moves along its natural gradient (the
    /// features' second-moment matrix solved against the gradient), with a
    /// KL-adaptive step size; the std keeps Adam.
    Natural,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RandpolCritic {
    /// Frozen random hidden layers under a trained linear readout (the paper).
    #[default]
    RandomFeatures,
    /// A fully trained MLP of the `critic_hidden` widths (the actor stays
    /// RANDPOL's): separates what the actor's search finds from what the
    /// random-feature critic can represent.
    Mlp,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CriticObs {
    /// The critic reads the privileged observation.
    Privileged,
    /// The critic reads the policy observation.
    Policy,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AlgorithmConfig {
    pub kind: AlgorithmKind,
    pub num_steps_per_env: usize,
    pub num_learning_epochs: usize,
    pub num_mini_batches: usize,
    pub gamma: f64,
    pub lam: f64,
    pub learning_rate: f64,
    pub schedule: Schedule,
    pub desired_kl: f64,
    pub clip_param: f64,
    pub entropy_coef: f64,
    pub value_loss_coef: f64,
    pub max_grad_norm: f64,
    pub use_clipped_value_loss: bool,
    pub normalize_advantage: bool,
    pub obs_normalization: bool,
    pub reward_normalization: bool,
    pub critic_fit: CriticFit,
    /// Ridge strength, relative to the mean squared feature (scale-free).
    pub ridge_lambda: f64,
    pub actor_step: ActorStep,
    /// Damping of the natural step's second-moment matrix, relative to its
    /// mean feature diagonal (scale-free, like `ridge_lambda`).
    pub natural_damping: f64,
    /// First step size of the natural step; it then follows the adaptive-KL
    /// rule towards `desired_kl` within [1e-4, 1].
    pub natural_learning_rate: f64,
    /// Lag-one correlation of the exploration noise across policy steps
    /// (0 = white noise, rsl_rl's). Each action is still drawn from the
    /// policy's Gaussian; only successive draws are correlated, so a leg
    /// perturbation lasts long enough (0.9: about 0.2 s at 50 Hz) to move
    /// the robot instead of being filtered out by the PD loop.
    pub exploration_correlation: f64,
    /// `schedule = "kl_capped"`: the KL above which the learning rate is
    /// halved (and, with `kl_early_stop`, the update stops).
    pub kl_threshold: f64,
    pub lr_scale_down: f64,
    pub lr_scale_up: f64,
    /// `schedule = "kl_capped"`: the floor; `learning_rate` is the cap.
    pub lr_min: f64,
    /// Leave every epoch as soon as a minibatch's KL (before its step, which
    /// is still applied) exceeds `kl_threshold`.
    pub kl_early_stop: bool,
    /// Which KL the schedule and the early stop read.
    pub kl_estimator: KlEstimator,
    pub shuffle: Shuffle,
    /// `critic_fit = "ridge"`: how `ridge_lambda` is scaled.
    pub ridge_scale: RidgeScale,
    /// `critic_fit = "ridge"`: fit the z-scored returns (mean 0, unbiased
    /// std 1), then map the solution back.
    pub ridge_standardize_returns: bool,
    /// `critic_fit = "ridge"`: weight of the new fit in the readout,
    /// `w <- (1 - tau) w + tau w_fit` (1 = replace it).
    pub critic_ema: f64,
    pub obs_normalizer: ObsNormalizerStyle,
    /// Clip normalized observations to +/- this (absent: no clip).
    pub obs_norm_clip: Option<f64>,
    /// Restart each env's discounted return at its episode's end (rsl_rl
    /// never does; the RANDPOL authors' code does).
    pub reward_norm_reset_on_done: bool,
    /// Clip normalized rewards to +/- this (absent: no clip).
    pub reward_norm_clip: Option<f64>,
}

/// Bounds of the natural step size under the adaptive-KL rule.
pub const NATURAL_LR_RANGE: (f64, f64) = (1e-4, 1.0);

impl Default for AlgorithmConfig {
    /// rsl_rl's PPO defaults (as Isaac Lab's Go2 config sets them).
    fn default() -> Self {
        Self {
            kind: AlgorithmKind::Ppo,
            num_steps_per_env: 24,
            num_learning_epochs: 5,
            num_mini_batches: 4,
            gamma: 0.99,
            lam: 0.95,
            learning_rate: 1e-3,
            schedule: Schedule::Adaptive,
            desired_kl: 0.01,
            clip_param: 0.2,
            entropy_coef: 0.01,
            value_loss_coef: 1.0,
            max_grad_norm: 1.0,
            use_clipped_value_loss: true,
            normalize_advantage: true,
            obs_normalization: true,
            reward_normalization: false,
            critic_fit: CriticFit::Sgd,
            ridge_lambda: 1e-3,
            actor_step: ActorStep::Adam,
            natural_damping: 0.1,
            natural_learning_rate: 0.05,
            exploration_correlation: 0.0,
            kl_threshold: 0.02,
            lr_scale_down: 0.5,
            lr_scale_up: 1.02,
            lr_min: 3e-5,
            kl_early_stop: false,
            kl_estimator: KlEstimator::Analytic,
            shuffle: Shuffle::OncePerUpdate,
            ridge_scale: RidgeScale::Relative,
            ridge_standardize_returns: false,
            critic_ema: 1.0,
            obs_normalizer: ObsNormalizerStyle::RslRl,
            obs_norm_clip: None,
            reward_norm_reset_on_done: false,
            reward_norm_clip: None,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelConfig {
    /// PPO: the trained hidden widths. RANDPOL: the frozen hidden widths,
    /// the last one being the feature dimension.
    pub actor_hidden: Vec<usize>,
    pub critic_hidden: Vec<usize>,
    pub activation: Activation,
    pub init_std: f64,
    pub critic_obs: CriticObs,
    /// RANDPOL: frozen weights and biases are U[-s/sqrt(fan_in), s/sqrt(fan_in)].
    pub feature_init_scale: f64,
    /// RANDPOL: the critic's own init scale (default: `feature_init_scale`).
    /// A value function of the tracking rewards depends on products such as
    /// command x velocity, which near-linear features barely express.
    pub critic_feature_init_scale: Option<f64>,
    /// RANDPOL: the critic's construction.
    pub randpol_critic: RandpolCritic,
    /// RANDPOL: whether the last frozen layer (the features) is followed by
    /// the activation. The RANDPOL authors' features are a fixed linear map
    /// of the previous layer's activated units (false).
    pub feature_output_activation: bool,
    /// RANDPOL: how the frozen biases are drawn.
    pub feature_bias_init: BiasInit,
    /// RANDPOL: how the actor and critic readouts start.
    pub readout_init: ReadoutInit,
    /// How the policy's std is held as a trainable tensor.
    pub std_parametrization: StdParametrization,
    /// `std_parametrization = "log"`: after every optimizer step (and at
    /// construction and load) the log-std is clamped to
    /// [ln `min_std`, `max_log_std`].
    pub min_std: f64,
    pub max_log_std: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BiasInit {
    /// U[-s/sqrt(fan_in), s/sqrt(fan_in)], like the weights.
    #[default]
    Uniform,
    Zero,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ReadoutInit {
    /// PyTorch's `nn.Linear` default, U[-1/sqrt(fan_in), 1/sqrt(fan_in)].
    #[default]
    Uniform,
    /// Zero weights and bias: mean action 0 and value 0 at the start.
    Zero,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StdParametrization {
    /// The std itself (rsl_rl's `noise_std_type = "scalar"`), floored at 1e-6.
    #[default]
    Direct,
    /// Its logarithm (tensor `log_std`), clamped after every step.
    Log,
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self {
            actor_hidden: vec![512, 256, 128],
            critic_hidden: vec![512, 256, 128],
            activation: Activation::Elu,
            init_std: 1.0,
            critic_obs: CriticObs::Privileged,
            feature_init_scale: 1.0,
            critic_feature_init_scale: None,
            randpol_critic: RandpolCritic::RandomFeatures,
            feature_output_activation: true,
            feature_bias_init: BiasInit::Uniform,
            readout_init: ReadoutInit::Uniform,
            std_parametrization: StdParametrization::Direct,
            min_std: 0.2,
            max_log_std: 2.0,
        }
    }
}

/// A range error in a config, naming the key and what it accepts.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("config key `{key}` = {value}: {allowed}")]
pub struct ConfigError {
    pub key: String,
    pub value: String,
    pub allowed: String,
}

fn check(
    ok: bool,
    key: &str,
    value: impl std::fmt::Display,
    allowed: &str,
) -> Result<(), ConfigError> {
    if ok {
        Ok(())
    } else {
        Err(ConfigError {
            key: key.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        })
    }
}

impl AlgorithmConfig {
    pub fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        let k = |name: &str| format!("{prefix}.{name}");
        check(
            self.num_steps_per_env >= 1,
            &k("num_steps_per_env"),
            self.num_steps_per_env,
            "an integer >= 1",
        )?;
        check(
            self.num_learning_epochs >= 1,
            &k("num_learning_epochs"),
            self.num_learning_epochs,
            "an integer >= 1",
        )?;
        check(
            self.num_mini_batches >= 1,
            &k("num_mini_batches"),
            self.num_mini_batches,
            "an integer >= 1",
        )?;
        check(
            (0.0..=1.0).contains(&self.gamma),
            &k("gamma"),
            self.gamma,
            "a number in [0, 1]",
        )?;
        check(
            (0.0..=1.0).contains(&self.lam),
            &k("lam"),
            self.lam,
            "a number in [0, 1]",
        )?;
        check(
            self.learning_rate > 0.0 && self.learning_rate < 1.0,
            &k("learning_rate"),
            self.learning_rate,
            "a number in (0, 1)",
        )?;
        check(
            self.desired_kl > 0.0,
            &k("desired_kl"),
            self.desired_kl,
            "a number > 0",
        )?;
        check(
            self.clip_param > 0.0,
            &k("clip_param"),
            self.clip_param,
            "a number > 0",
        )?;
        check(
            self.entropy_coef >= 0.0,
            &k("entropy_coef"),
            self.entropy_coef,
            "a number >= 0",
        )?;
        check(
            self.value_loss_coef >= 0.0,
            &k("value_loss_coef"),
            self.value_loss_coef,
            "a number >= 0",
        )?;
        check(
            self.max_grad_norm > 0.0,
            &k("max_grad_norm"),
            self.max_grad_norm,
            "a number > 0",
        )?;
        check(
            self.ridge_lambda >= 0.0,
            &k("ridge_lambda"),
            self.ridge_lambda,
            "a number >= 0",
        )?;
        check(
            (0.0..1.0).contains(&self.exploration_correlation),
            &k("exploration_correlation"),
            self.exploration_correlation,
            "a number in [0, 1)",
        )?;
        check(
            self.natural_damping >= 0.0,
            &k("natural_damping"),
            self.natural_damping,
            "a number >= 0",
        )?;
        check(
            self.natural_learning_rate >= NATURAL_LR_RANGE.0
                && self.natural_learning_rate <= NATURAL_LR_RANGE.1,
            &k("natural_learning_rate"),
            self.natural_learning_rate,
            &format!(
                "a number in [{:e}, {}]",
                NATURAL_LR_RANGE.0, NATURAL_LR_RANGE.1
            ),
        )?;
        check(
            self.kl_threshold > 0.0,
            &k("kl_threshold"),
            self.kl_threshold,
            "a number > 0",
        )?;
        check(
            self.lr_scale_down > 0.0 && self.lr_scale_down <= 1.0,
            &k("lr_scale_down"),
            self.lr_scale_down,
            "a number in (0, 1]",
        )?;
        check(
            self.lr_scale_up >= 1.0,
            &k("lr_scale_up"),
            self.lr_scale_up,
            "a number >= 1",
        )?;
        check(
            self.lr_min > 0.0 && self.lr_min <= self.learning_rate,
            &k("lr_min"),
            self.lr_min,
            "a number in (0, learning_rate]",
        )?;
        check(
            self.critic_ema > 0.0 && self.critic_ema <= 1.0,
            &k("critic_ema"),
            self.critic_ema,
            "a number in (0, 1]",
        )?;
        if let Some(c) = self.obs_norm_clip {
            check(c > 0.0, &k("obs_norm_clip"), c, "a number > 0")?;
        }
        if let Some(c) = self.reward_norm_clip {
            check(c > 0.0, &k("reward_norm_clip"), c, "a number > 0")?;
        }
        check(
            !(self.kind == AlgorithmKind::Ppo && self.actor_step == ActorStep::Natural),
            &k("actor_step"),
            "\"natural\"",
            "\"adam\" for PPO (the natural step needs a fixed feature map: kind = \"randpol\")",
        )?;
        check(
            !(self.kind == AlgorithmKind::Ppo && self.critic_fit == CriticFit::Ridge),
            &k("critic_fit"),
            "\"ridge\"",
            "\"sgd\" for PPO (ridge needs a fixed feature map: kind = \"randpol\")",
        )?;
        Ok(())
    }
}

impl ModelConfig {
    pub fn validate(
        &self,
        prefix: &str,
        kind: AlgorithmKind,
        critic_fit: CriticFit,
    ) -> Result<(), ConfigError> {
        let k = |name: &str| format!("{prefix}.{name}");
        let min = if kind == AlgorithmKind::Randpol { 1 } else { 0 };
        check(
            self.actor_hidden.len() >= min && self.actor_hidden.iter().all(|&w| w > 0),
            &k("actor_hidden"),
            format!("{:?}", self.actor_hidden),
            "a list of positive widths (RANDPOL needs at least one frozen layer)",
        )?;
        check(
            self.critic_hidden.len() >= min && self.critic_hidden.iter().all(|&w| w > 0),
            &k("critic_hidden"),
            format!("{:?}", self.critic_hidden),
            "a list of positive widths (RANDPOL needs at least one frozen layer)",
        )?;
        check(
            self.init_std > 0.0,
            &k("init_std"),
            self.init_std,
            "a number > 0",
        )?;
        check(
            self.feature_init_scale > 0.0,
            &k("feature_init_scale"),
            self.feature_init_scale,
            "a number > 0",
        )?;
        if self.std_parametrization == StdParametrization::Log {
            check(
                self.min_std > 0.0 && self.min_std.ln() < self.max_log_std,
                &k("min_std"),
                self.min_std,
                "a number > 0 with ln(min_std) < max_log_std",
            )?;
            check(
                self.init_std.ln() <= self.max_log_std,
                &k("init_std"),
                self.init_std,
                "at most exp(max_log_std)",
            )?;
        }
        if let Some(s) = self.critic_feature_init_scale {
            check(s > 0.0, &k("critic_feature_init_scale"), s, "a number > 0")?;
        }
        check(
            !(self.randpol_critic == RandpolCritic::Mlp && critic_fit == CriticFit::Ridge),
            &k("randpol_critic"),
            "\"mlp\"",
            "\"random_features\" with algorithm.critic_fit = \"ridge\" (the closed-form fit needs a fixed feature map)",
        )?;
        Ok(())
    }
}
