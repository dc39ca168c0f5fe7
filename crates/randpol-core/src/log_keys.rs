//! The names under which a training run logs its scalars: rsl_rl's
//! TensorBoard tags, which are also the `metrics.csv` columns. The runner
//! writes them and `randpol report` reads them back, both through these
//! constants, so a renamed key cannot silently empty a table.

/// Iteration number (1-based), env steps so far and wall-clock seconds.
pub const ITERATION: &str = "iteration";
pub const TOTAL_STEPS: &str = "total_steps";
pub const TIME_ELAPSED: &str = "time_elapsed";

pub const LOSS_VALUE: &str = "Loss/value";
pub const LOSS_SURROGATE: &str = "Loss/surrogate";
pub const LOSS_ENTROPY: &str = "Loss/entropy";
pub const LOSS_LEARNING_RATE: &str = "Loss/learning_rate";
pub const LOSS_NATURAL_LEARNING_RATE: &str = "Loss/natural_learning_rate";
pub const POLICY_MEAN_STD: &str = "Policy/mean_std";
pub const POLICY_KL: &str = "Policy/kl";
pub const POLICY_CLIP_FRACTION: &str = "Policy/clip_fraction";
pub const PERF_COLLECTION_TIME: &str = "Perf/collection_time";
/// rsl_rl's learning time: returns (GAE) plus the update.
pub const PERF_LEARNING_TIME: &str = "Perf/learning_time";
/// The returns' share of [`PERF_LEARNING_TIME`].
pub const PERF_RETURNS_TIME: &str = "Perf/returns_time";
pub const PERF_TOTAL_FPS: &str = "Perf/total_fps";
/// The collection time broken down (seconds per iteration; they sum to
/// [`PERF_COLLECTION_TIME`]): the policy's forward passes, and the runner's
/// own work (normalizers, checks, storage); the env's parts follow.
pub const PERF_ACT_TIME: &str = "Perf/act_time";
pub const PERF_RUNNER_TIME: &str = "Perf/runner_time";
/// The env's step as wall-clock shares: its per-env parts' work divided by
/// the workers ([`crate::env::StepTimings`]), its serial pass, and the rest
/// of its wall-clock (workers idle or waiting on the slowest chunk).
pub const PERF_PHYSICS_TIME: &str = "Perf/physics_time";
pub const PERF_REWARDS_TIME: &str = "Perf/rewards_time";
pub const PERF_RESETS_TIME: &str = "Perf/resets_time";
pub const PERF_OBSERVATIONS_TIME: &str = "Perf/observations_time";
pub const PERF_SERIAL_TIME: &str = "Perf/serial_time";
pub const PERF_IDLE_TIME: &str = "Perf/idle_time";
/// The env's steps alone (its wall-clock, all parts), for env steps/s
/// against `randpol bench env`'s floor.
pub const PERF_ENV_TIME: &str = "Perf/env_time";
/// Mean return of the last 100 finished episodes.
pub const TRAIN_MEAN_REWARD: &str = "Train/mean_reward";
pub const TRAIN_MEAN_EPISODE_LENGTH: &str = "Train/mean_episode_length";
/// Episodes that finished in this iteration (the weight of its episode means).
pub const TRAIN_EPISODES: &str = "Train/episodes";

/// Prefix of a task's per-term episode sums (`Episode_Reward/<term>`).
pub const EPISODE_REWARD: &str = "Episode_Reward/";
/// Prefix of a task's termination fractions (`Episode_Termination/<cause>`).
pub const EPISODE_TERMINATION: &str = "Episode_Termination/";

/// Runs of more than one rank: the wall-clock inside collectives during
/// the iteration (waiting for the slowest rank included), the payload this
/// rank sent, and the ranks.
pub const PERF_COMM_TIME: &str = "Perf/comm_time";
pub const PERF_COMM_BYTES: &str = "Perf/comm_bytes";
pub const PERF_RANKS: &str = "Perf/ranks";
