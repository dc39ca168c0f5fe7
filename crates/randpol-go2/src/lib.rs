//! The Unitree Go2 on MuJoCo 3.17: the robot model (`assets/go2.xml`,
//! written for this project from published physical data) and the names,
//! joint orders and per-joint constants, and the velocity-tracking task
//! itself ([`Go2VecEnv`], configured by [`Go2TaskConfig`]; flat variant).
//!
//! Linking: MuJoCo's shared library lives in `third_party/mujoco-3.17.0/lib`,
//! which `make setup` (`scripts/setup-mujoco.sh`) fills. This crate's build
//! script refuses to build without it (saying to run `make setup`) and puts
//! it on the library search path; `.cargo/config.toml` records an rpath, so
//! binaries run without `LD_LIBRARY_PATH`. The linker script in
//! `mujoco-link/` explains why mujoco-rs is pointed there.

// The task (docs/task.md): `config` (its every number), `rewards` (the 16
// terms as pure functions), `env` (the batched env on MuJoCo), `bench` (its
// throughput against the physics floor), `log_keys` (what it logs).
pub mod bench;
pub mod config;
pub mod deploy;
pub mod env;
pub mod log_keys;
pub mod model;
pub mod rewards;

pub use config::{CommandConfig, Go2TaskConfig, RandomizationConfig, RewardWeights, TaskVariant};
pub use env::Go2VecEnv;
pub use model::{
    DEFAULT_POSE, GO2_XML, Go2Ids, Go2Model, JOINT_IDS_MAP, JOINT_POS_LIMITS, LEGS, NUM_JOINTS,
    NUM_LEGS, TORQUE_LIMITS, names,
};
/// Re-exported so dependents use exactly the mujoco-rs this crate links.
pub use mujoco_rs;

#[cfg(test)]
mod actuator_randomization_tests;
#[cfg(test)]
mod rough_tests;
#[cfg(test)]
mod task_tests;
#[cfg(test)]
mod tests;
