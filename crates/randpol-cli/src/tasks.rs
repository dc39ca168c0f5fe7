//! The tasks the CLI can train on, and how each is built.

use anyhow::Result;
use randpol_core::env::{EnvSpec, VecEnv};
use randpol_go2::{Go2TaskConfig, Go2VecEnv};
use randpol_pendulum::{PendulumConfig, PendulumVecEnv};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "name", rename_all = "kebab-case")]
pub enum TaskConfig {
    Pendulum(PendulumConfig),
    Go2(Box<Go2TaskConfig>),
}

impl TaskConfig {
    pub fn validate(&self) -> Result<()> {
        match self {
            TaskConfig::Pendulum(c) => c.validate().map_err(|e| anyhow::anyhow!("task: {e}")),
            TaskConfig::Go2(c) => c.validate().map_err(|e| anyhow::anyhow!("task: {e}")),
        }
    }

    /// The task's shapes, known without building it.
    pub fn spec(&self) -> EnvSpec {
        match self {
            TaskConfig::Pendulum(c) => EnvSpec {
                num_envs: c.num_envs,
                obs_dim: randpol_pendulum::OBS_DIM,
                critic_obs_dim: randpol_pendulum::CRITIC_OBS_DIM,
                action_dim: randpol_pendulum::ACTION_DIM,
                max_episode_steps: randpol_pendulum::MAX_EPISODE_STEPS,
            },
            TaskConfig::Go2(c) => EnvSpec {
                num_envs: c.num_envs,
                obs_dim: randpol_go2::env::OBS_DIM,
                critic_obs_dim: randpol_go2::env::CRITIC_OBS_DIM,
                action_dim: randpol_go2::env::ACTION_DIM,
                max_episode_steps: (c.episode_length_s / c.step_dt()).round() as usize,
            },
        }
    }

    pub fn build(&self) -> Result<Box<dyn VecEnv>> {
        match self {
            TaskConfig::Pendulum(c) => Ok(Box::new(PendulumVecEnv::new(c))),
            TaskConfig::Go2(c) => Ok(Box::new(
                Go2VecEnv::new(c).map_err(|e| anyhow::anyhow!("Go2 task: {e}"))?,
            )),
        }
    }
}
