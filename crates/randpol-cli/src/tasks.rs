//! The tasks the CLI can train on, and how each is built.

use anyhow::{Result, bail};
use randpol_core::env::{EnvSpec, VecEnv};
use randpol_pendulum::{PendulumConfig, PendulumVecEnv};
use serde::{Deserialize, Serialize};

/// Shapes of the Go2 velocity-tracking task (SPEC.md section 2): the
/// 45-dim policy observation, the 60-dim privileged critic observation and
/// 12 joint-position actions at 1000 policy steps per episode.
pub const GO2_OBS_DIM: usize = 45;
pub const GO2_CRITIC_OBS_DIM: usize = 60;
pub const GO2_ACTION_DIM: usize = 12;
pub const GO2_EPISODE_STEPS: usize = 1000;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Go2TaskConfig {
    pub num_envs: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "name", rename_all = "kebab-case")]
pub enum TaskConfig {
    Pendulum(PendulumConfig),
    Go2(Go2TaskConfig),
}

impl TaskConfig {
    pub fn validate(&self) -> Result<()> {
        match self {
            TaskConfig::Pendulum(c) => c.validate().map_err(|e| anyhow::anyhow!("task: {e}")),
            TaskConfig::Go2(c) => {
                if c.num_envs == 0 {
                    bail!("config key `task.num_envs` = 0: an integer >= 1");
                }
                Ok(())
            }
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
                obs_dim: GO2_OBS_DIM,
                critic_obs_dim: GO2_CRITIC_OBS_DIM,
                action_dim: GO2_ACTION_DIM,
                max_episode_steps: GO2_EPISODE_STEPS,
            },
        }
    }

    pub fn build(&self) -> Result<Box<dyn VecEnv>> {
        match self {
            TaskConfig::Pendulum(c) => Ok(Box::new(PendulumVecEnv::new(c))),
            TaskConfig::Go2(_) => bail!(
                "the Go2 MuJoCo task is not part of this build yet; its presets exist for `randpol params` \
                 and `randpol bench learn`. Train on pendulum-ppo or pendulum-randpol for now"
            ),
        }
    }
}
