//! What one iteration of a data-parallel run sends through its
//! communicator, call by call, from the config alone: the per-step
//! normalizer reductions, the update's (advantage moments, the ridge fit's
//! and the Fisher matrix's normal equations, one gradient per minibatch)
//! and the runner's bookkeeping. `randpol bench scale` prints it at the
//! paper's shapes and feeds it to its cost model; a test holds it against
//! what the MPI communicator counts in a real run.
//!
//! Sizes are payloads as [`CommStats::bytes`](crate::comm::CommStats)
//! counts them: each collective's buffer, once (a sum is a reduction and a
//! broadcast of that buffer on the wire).

use super::model::{ModelShape, build_model};
use crate::config::{ActorStep, AlgorithmConfig, CriticFit, CriticObs, ModelConfig};
use crate::env::EnvSpec;

/// One kind of collective call: `calls` per iteration of `bytes` each.
#[derive(Debug, Clone, PartialEq)]
pub struct CommItem {
    pub what: &'static str,
    pub calls: u64,
    pub bytes: u64,
}

/// An iteration's collectives. The episode-log gather (a few hundred bytes
/// of JSON per rank, its size varying with the logged terms) is left out.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CommVolume {
    pub items: Vec<CommItem>,
    /// The floats one minibatch's gradient reduction carries.
    pub gradient_floats: usize,
}

impl CommVolume {
    pub fn calls(&self) -> u64 {
        self.items.iter().map(|i| i.calls).sum()
    }

    pub fn bytes(&self) -> u64 {
        self.items.iter().map(|i| i.calls * i.bytes).sum()
    }

    /// The item that moves the most bytes in one call.
    pub fn largest(&self) -> u64 {
        self.items.iter().map(|i| i.bytes).max().unwrap_or(0)
    }
}

/// The collectives of one PPO / RANDPOL iteration for `spec`'s shapes
/// (its `num_envs` per rank), with every minibatch taken (no KL early stop).
pub fn communication_per_iteration(
    algo: &AlgorithmConfig,
    model_cfg: &ModelConfig,
    spec: &EnvSpec,
) -> CommVolume {
    let critic_in = match model_cfg.critic_obs {
        CriticObs::Policy => spec.obs_dim,
        CriticObs::Privileged => spec.critic_obs_dim,
    };
    // A model of one env, only for its parameter layout.
    let shape = ModelShape {
        obs_dim: spec.obs_dim,
        critic_in_dim: critic_in,
        action_dim: spec.action_dim,
        rollout_samples: 1,
        act_batch: 1,
        minibatch: 1,
    };
    let model = build_model(algo.kind, model_cfg, shape, 0);
    let ridge = algo.critic_fit == CriticFit::Ridge;
    let gradient_floats = if ridge {
        model.critic_range().start
    } else {
        model.layout().total
    };
    let steps = algo.num_steps_per_env as u64;
    let mut items = Vec::new();
    // Shifted sums and sums of squares per column, and the row count.
    if algo.obs_normalization {
        let mut d = spec.obs_dim;
        if model_cfg.critic_obs == CriticObs::Privileged {
            d += spec.critic_obs_dim;
        }
        items.push(CommItem {
            what: "observation normalizers, per step",
            calls: steps,
            bytes: 8 * (2 * d as u64 + 1),
        });
    }
    if algo.reward_normalization {
        items.push(CommItem {
            what: "reward normalizer, per step",
            calls: steps,
            bytes: 24,
        });
    }
    if algo.normalize_advantage {
        items.push(CommItem {
            what: "advantage moments",
            calls: 1,
            bytes: 16,
        });
        items.push(CommItem {
            what: "advantage moments",
            calls: 1,
            bytes: 8,
        });
    }
    // The Gram matrix's upper triangle, the column sums, the count.
    let gram = |f: usize| 8 * (f as u64 * (f as u64 + 1) / 2 + f as u64 + 1);
    if ridge {
        let f = *model_cfg.critic_hidden.last().unwrap_or(&0);
        let small = if algo.ridge_standardize_returns { 3 } else { 1 };
        items.push(CommItem {
            what: "ridge fit: counts and target moments",
            calls: small,
            bytes: 8,
        });
        items.push(CommItem {
            what: "ridge fit: Gram matrix",
            calls: 1,
            bytes: gram(f),
        });
        items.push(CommItem {
            what: "ridge fit: right-hand side",
            calls: 1,
            bytes: 8 * (f as u64 + 1),
        });
    }
    if algo.actor_step == ActorStep::Natural {
        let f = *model_cfg.actor_hidden.last().unwrap_or(&0);
        items.push(CommItem {
            what: "natural step: count",
            calls: 1,
            bytes: 8,
        });
        items.push(CommItem {
            what: "natural step: Fisher matrix",
            calls: 1,
            bytes: gram(f),
        });
    }
    let minibatches = (algo.num_learning_epochs * algo.num_mini_batches) as u64;
    items.push(CommItem {
        what: "minibatch gradient",
        calls: minibatches,
        bytes: 4 * gradient_floats as u64,
    });
    items.push(CommItem {
        what: "minibatch loss sums",
        calls: minibatches,
        bytes: 48,
    });
    items.push(CommItem {
        what: "episode statistics",
        calls: 1,
        bytes: 40,
    });
    items.push(CommItem {
        what: "state fingerprint",
        calls: 1,
        bytes: 8,
    });
    items.push(CommItem {
        what: "stop and walking agreements",
        calls: 2,
        bytes: 8,
    });
    CommVolume {
        items,
        gradient_floats,
    }
}
