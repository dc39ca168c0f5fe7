//! A toy env shared by the core's integration tests.

#![allow(dead_code)] // each test binary uses its own part

use randpol_core::env::{EnvSpec, EpisodeExtras, StepBuffers, VecEnv};

pub const ENVS: usize = 8;
pub const OBS: usize = 3;
pub const CRITIC: usize = 4;
pub const ACT: usize = 2;
pub const EPISODE: usize = 7;

/// A point pushed by the actions, rewarded for staying near the origin;
/// truncated every `EPISODE` steps, terminated when it strays far.
pub struct ToyEnv {
    x: Vec<f32>,
    steps: Vec<usize>,
    buf: StepBuffers,
}

impl ToyEnv {
    pub fn boxed() -> Box<dyn VecEnv> {
        Box::new(Self {
            x: vec![0.0; ENVS],
            steps: vec![0; ENVS],
            buf: StepBuffers::new(ENVS, OBS, CRITIC),
        })
    }

    fn observe(&mut self) {
        for e in 0..ENVS {
            let (x, s) = (self.x[e], self.steps[e] as f32);
            self.buf.obs[e * OBS..(e + 1) * OBS].copy_from_slice(&[x, x * x, s / EPISODE as f32]);
            self.buf.critic_obs[e * CRITIC..(e + 1) * CRITIC].copy_from_slice(&[x, x * x, s, 1.0]);
        }
    }
}

impl VecEnv for ToyEnv {
    fn spec(&self) -> EnvSpec {
        EnvSpec {
            num_envs: ENVS,
            obs_dim: OBS,
            critic_obs_dim: CRITIC,
            action_dim: ACT,
            max_episode_steps: EPISODE,
        }
    }

    fn reset(&mut self, seed: u64, random_episode_length: bool) {
        for e in 0..ENVS {
            self.x[e] = ((seed as usize + e) % 5) as f32 * 0.1 - 0.2;
            self.steps[e] = if random_episode_length {
                e % EPISODE
            } else {
                0
            };
        }
        self.observe();
    }

    fn step(&mut self, actions: &[f32]) {
        for e in 0..ENVS {
            let (a0, a1) = (actions[e * ACT], actions[e * ACT + 1]);
            self.x[e] += 0.1 * (a0 - 0.5 * a1);
            self.steps[e] += 1;
            self.buf.rewards[e] = -self.x[e] * self.x[e] - 0.01 * (a0 * a0 + a1 * a1);
            let terminated = self.x[e].abs() > 2.0;
            let truncated = !terminated && self.steps[e] >= EPISODE;
            self.buf.terminated[e] = terminated as u8;
            self.buf.truncated[e] = truncated as u8;
            if terminated || truncated {
                self.x[e] = 0.0;
                self.steps[e] = 0;
            }
        }
        self.observe();
    }

    fn buffers(&self) -> &StepBuffers {
        &self.buf
    }

    fn drain_extras(&mut self, _out: &mut EpisodeExtras) {}

    fn save_state(&self) -> serde_json::Value {
        serde_json::json!({ "x": self.x, "steps": self.steps })
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), String> {
        let x: Vec<f32> = serde_json::from_value(state["x"].clone()).map_err(|e| e.to_string())?;
        let steps: Vec<usize> =
            serde_json::from_value(state["steps"].clone()).map_err(|e| e.to_string())?;
        self.x = x;
        self.steps = steps;
        self.observe();
        Ok(())
    }
}
