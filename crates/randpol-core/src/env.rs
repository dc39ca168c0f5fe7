//! The batched environment interface every task implements.
//!
//! The learning core drives `N` environments in lock step. All buffers are
//! structure-of-arrays, row-major `[num_envs, dim]`, in `f32`, so that a
//! policy forward pass reads them directly as a matrix.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Per-step outputs of a [`VecEnv`], owned by the env and overwritten by each step.
#[derive(Debug, Clone, Default)]
pub struct StepBuffers {
    /// Policy observation, `[num_envs, obs_dim]`.
    pub obs: Vec<f32>,
    /// Critic (privileged) observation, `[num_envs, critic_obs_dim]`.
    pub critic_obs: Vec<f32>,
    /// Reward of the last step, `[num_envs]`.
    pub rewards: Vec<f32>,
    /// 1 where the episode ended in a failure state (no bootstrap).
    pub terminated: Vec<u8>,
    /// 1 where the episode hit its time limit (bootstrapped).
    pub truncated: Vec<u8>,
}

impl StepBuffers {
    pub fn new(num_envs: usize, obs_dim: usize, critic_obs_dim: usize) -> Self {
        Self {
            obs: vec![0.0; num_envs * obs_dim],
            critic_obs: vec![0.0; num_envs * critic_obs_dim],
            rewards: vec![0.0; num_envs],
            terminated: vec![0; num_envs],
            truncated: vec![0; num_envs],
        }
    }
}

/// [`StepBuffers`] as an env checkpoint stores them: floats as IEEE bits,
/// so a resume is exact whatever JSON parser reads the file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedStepBuffers {
    obs: Vec<u32>,
    critic_obs: Vec<u32>,
    rewards: Vec<u32>,
    terminated: Vec<u8>,
    truncated: Vec<u8>,
}

impl SavedStepBuffers {
    pub fn save(b: &StepBuffers) -> Self {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect();
        Self {
            obs: bits(&b.obs),
            critic_obs: bits(&b.critic_obs),
            rewards: bits(&b.rewards),
            terminated: b.terminated.clone(),
            truncated: b.truncated.clone(),
        }
    }

    /// Checks every length against `num_envs` rows; the error names `task`
    /// and the field.
    pub fn check(
        &self,
        task: &str,
        num_envs: usize,
        obs_dim: usize,
        critic_obs_dim: usize,
    ) -> Result<(), String> {
        let n = num_envs;
        for (name, got, want) in [
            ("obs", self.obs.len(), n * obs_dim),
            ("critic_obs", self.critic_obs.len(), n * critic_obs_dim),
            ("rewards", self.rewards.len(), n),
            ("terminated", self.terminated.len(), n),
            ("truncated", self.truncated.len(), n),
        ] {
            if got != want {
                return Err(format!(
                    "{task}: saved state field buffers.{name} has length {got}, expected {want}"
                ));
            }
        }
        Ok(())
    }

    /// Overwrites `b` (call [`check`](Self::check) first).
    pub fn restore(self, b: &mut StepBuffers) {
        let floats = |v: Vec<u32>| v.into_iter().map(f32::from_bits).collect();
        b.obs = floats(self.obs);
        b.critic_obs = floats(self.critic_obs);
        b.rewards = floats(self.rewards);
        b.terminated = self.terminated;
        b.truncated = self.truncated;
    }
}

/// Scalars an env logs during an iteration (`Episode_Reward/<term>`,
/// `Metrics/...`, `Curriculum/...`), averaged over the events that produced
/// them, as rsl_rl averages `extras["log"]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeExtras {
    entries: BTreeMap<String, (f64, u64)>,
}

impl EpisodeExtras {
    /// Adds one observation of `key`.
    pub fn add(&mut self, key: &str, value: f64) {
        self.add_weighted(key, value, 1);
    }

    /// Adds `count` observations whose sum is `sum`.
    pub fn add_weighted(&mut self, key: &str, sum: f64, count: u64) {
        if let Some(e) = self.entries.get_mut(key) {
            e.0 += sum;
            e.1 += count;
        } else {
            self.entries.insert(key.to_string(), (sum, count));
        }
    }

    /// Replaces `key` by a single value (for levels and other states, not events).
    pub fn set(&mut self, key: &str, value: f64) {
        // In place when present: envs set their states every step.
        match self.entries.get_mut(key) {
            Some(e) => *e = (value, 1),
            None => {
                self.entries.insert(key.to_string(), (value, 1));
            }
        }
    }

    pub fn mean(&self, key: &str) -> Option<f64> {
        self.entries
            .get(key)
            .filter(|e| e.1 > 0)
            .map(|e| e.0 / e.1 as f64)
    }

    /// Iterates `(key, mean)` in key order.
    pub fn means(&self) -> impl Iterator<Item = (&str, f64)> {
        self.entries
            .iter()
            .filter(|(_, e)| e.1 > 0)
            .map(|(k, e)| (k.as_str(), e.0 / e.1 as f64))
    }

    pub fn merge(&mut self, other: &EpisodeExtras) {
        for (k, (s, c)) in &other.entries {
            self.add_weighted(k, *s, *c);
        }
    }

    pub fn clear(&mut self) {
        self.entries.clear();
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

/// Where an env's steps spent their time since the last
/// [`VecEnv::drain_timings`], for the collection breakdown in
/// `metrics.csv` (`Perf/*_time`).
///
/// The parts are per-env work summed over envs (CPU-seconds inside the
/// parallel passes); divided by `threads` they are the wall-clock the pool
/// would need with no idle worker, so the gap to the step's wall-clock is
/// idle and scheduling time.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepTimings {
    /// Physics: the decimation loop (control law and simulator steps).
    pub physics: f64,
    /// Rewards, terminations and the other reads of the new state.
    pub rewards: f64,
    /// Resets of finished episodes (state, randomization draws, commands).
    pub resets: f64,
    /// Command timers, pushes and writing the observations.
    pub observations: f64,
    /// Wall-clock of the serial work between the parallel passes (episode
    /// logs, curricula).
    pub serial_wall: f64,
    /// Workers of the parallel passes (0: the env reports no breakdown).
    pub threads: usize,
}

impl StepTimings {
    /// The parts' sum divided by the workers: the parallel passes' wall-clock
    /// with every worker busy.
    pub fn busy_wall(&self) -> f64 {
        if self.threads == 0 {
            return 0.0;
        }
        (self.physics + self.rewards + self.resets + self.observations) / self.threads as f64
    }
}

/// Shapes of a task, known before any env is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EnvSpec {
    pub num_envs: usize,
    pub obs_dim: usize,
    pub critic_obs_dim: usize,
    pub action_dim: usize,
    /// Policy steps per episode before truncation.
    pub max_episode_steps: usize,
}

/// `N` environments stepped together, with auto-reset.
///
/// After [`VecEnv::step`], [`VecEnv::buffers`] holds the observation that the
/// *next* action must be computed from: for an env whose episode just ended,
/// that is already the first observation of its new episode (auto-reset),
/// while `rewards`, `terminated` and `truncated` describe the step that ended.
pub trait VecEnv: Send {
    fn spec(&self) -> EnvSpec;

    /// Resets every env, seeding all randomness from `seed`. When
    /// `random_episode_length` is set, each env's elapsed-step counter starts
    /// at a uniform integer in `[0, max_episode_steps)` so resets desynchronize.
    fn reset(&mut self, seed: u64, random_episode_length: bool);

    /// Applies `actions` (`[num_envs, action_dim]`) and advances one policy step.
    fn step(&mut self, actions: &[f32]);

    fn buffers(&self) -> &StepBuffers;

    /// Moves the extras logged since the last call into `out`.
    fn drain_extras(&mut self, out: &mut EpisodeExtras);

    /// Moves the step timings summed since the last call out; an env that
    /// does not measure them returns the default (no breakdown).
    fn drain_timings(&mut self) -> StepTimings {
        StepTimings::default()
    }

    /// Joins a data-parallel run: an env whose decisions read statistics
    /// over its envs (a curriculum promoted on the batch's mean score)
    /// combines them across `comm`'s ranks from here on. Envs whose every
    /// decision is per env need nothing, which is this default.
    fn set_communicator(&mut self, _comm: std::sync::Arc<dyn crate::comm::Communicator>) {}

    /// Draws everything random from here on (resets, commands, pushes)
    /// from `seed`, leaving the envs' state as it is: a rank that goes on
    /// from a copy of another rank's envs (a resume with more ranks than
    /// the checkpoint's) then makes draws of its own. An env without such
    /// draws needs nothing, which is this default.
    fn reseed(&mut self, _seed: u64) {}

    /// Complete state (physics, counters, RNG) for bit-identical resume.
    fn save_state(&self) -> serde_json::Value;

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), String>;
}
