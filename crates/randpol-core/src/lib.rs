//! randpol-core: the learning core of randpol.
//!
//! RANDPOL (frozen random hidden layers, trained linear readouts) and PPO,
//! both trained through one rsl_rl-style on-policy loop. This crate knows
//! nothing about any physics engine: tasks plug in through [`env::VecEnv`].
//!
//! Layout, one idea per module:
//! - [`env`]: the batched environment interface.
//! - [`linalg`]: the GEMM wrapper every dense layer goes through.
//! - [`nn`]: layers, their hand-written backward passes, the Gaussian policy.
//! - [`params`]: flat parameter buffers with named views.
//! - [`optim`]: Adam and gradient-norm clipping.
//! - [`normalizer`]: observation and reward normalization.
//! - [`storage`]: rollout storage and GAE.
//! - [`algo`]: the algorithm seam ([`algo::OnPolicyAlgorithm`]) and PPO
//!   behind it: the PPO loss, the two actor-critic models, the update.
//! - [`runner`]: the env loop around an algorithm: collection, episode
//!   statistics, observation normalization, resumable state.
//! - [`log_keys`]: the names of the logged scalars, shared by writer and readers.
//! - [`checkpoint`]: atomic safetensors checkpoints.
//! - [`comm`]: the collectives of a data-parallel run (a run of one by default).
//! - [`config`]: serde configs that reject unknown keys.

// Numerical kernels walk several parallel SoA arrays with one index; an
// index loop says that more plainly than zipped iterators.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

pub mod algo;
pub mod bench;
pub mod checkpoint;
pub mod comm;
pub mod config;
pub mod env;
pub mod linalg;
pub mod log_keys;
pub mod nn;
pub mod normalizer;
pub mod optim;
pub mod params;
pub mod rng;
pub mod runner;
pub mod storage;
