//! Inverted-pendulum swing-up (the Gymnasium `Pendulum-v1` task) as a
//! batched [`VecEnv`].
//!
//! The task is small and fully understood, which makes it the reference
//! problem for checking that the learning code works at all: a correct PPO
//! must move the mean return from roughly -1200 (random torques) to roughly
//! -150 (swung up and balanced). For such a comparison to mean anything the
//! dynamics must match the published task exactly, so the constants and the
//! update order below reproduce `Pendulum-v1` term by term, including its
//! quirks (the reward is computed from the state *before* the update, and the
//! angle is never wrapped in the state, only inside the cost).
//!
//! Physics runs in `f64` per env and only the outputs are rounded to `f32`:
//! the state then evolves identically whatever the buffer precision, and a
//! saved state can be restored bit for bit.

use std::f64::consts::PI;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use randpol_core::env::{EnvSpec, EpisodeExtras, SavedStepBuffers, StepBuffers, VecEnv};
use serde::{Deserialize, Serialize};

/// Gravitational acceleration (m/s^2). `Pendulum-v1` defaults to 10, not 9.81.
pub const GRAVITY: f64 = 10.0;
/// Point mass at the tip of the rod (kg).
pub const MASS: f64 = 1.0;
/// Rod length (m).
pub const LENGTH: f64 = 1.0;
/// Integration step (s); one policy step is one physics step.
pub const DT: f64 = 0.05;
/// Angular velocity bound (rad/s), applied after each velocity update.
pub const MAX_SPEED: f64 = 8.0;
/// Torque bound (N m), applied to the scaled action.
pub const MAX_TORQUE: f64 = 2.0;
/// Policy steps before the episode is truncated (10 s of simulated time).
pub const MAX_EPISODE_STEPS: usize = 200;

/// Policy observation width: `(cos th, sin th, thdot)`.
pub const OBS_DIM: usize = 3;
/// The critic sees exactly what the policy sees: the task has no hidden state.
pub const CRITIC_OBS_DIM: usize = 3;
/// One torque per env.
pub const ACTION_DIM: usize = 1;

/// Extras key under which each finished episode's reward rate is logged.
pub const EXTRAS_KEY: &str = "Episode_Reward/pendulum_cost";

/// Version tag written into [`VecEnv::save_state`] so that a state from an
/// incompatible layout is refused instead of being misread.
const STATE_FORMAT: &str = "randpol-pendulum/v2";

/// Configuration of a [`PendulumVecEnv`], read from the run's config file.
///
/// Unknown keys are rejected so that a misspelt option fails loudly instead
/// of silently keeping its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PendulumConfig {
    /// Number of pendulums stepped together.
    pub num_envs: usize,
    /// Multiplies each action before it is clipped to `[-2, 2]` N m. With the
    /// default 1.0 the policy outputs torques directly, as in Gymnasium; a
    /// larger value lets a unit-variance Gaussian policy reach full torque.
    pub action_scale: f32,
}

impl Default for PendulumConfig {
    fn default() -> Self {
        Self {
            num_envs: 64,
            action_scale: 1.0,
        }
    }
}

impl PendulumConfig {
    /// Checks the values that would make the env meaningless.
    pub fn validate(&self) -> Result<(), String> {
        if self.num_envs == 0 {
            return Err("pendulum: num_envs must be at least 1".to_string());
        }
        if !self.action_scale.is_finite() {
            return Err(format!(
                "pendulum: action_scale must be finite, got {}",
                self.action_scale
            ));
        }
        Ok(())
    }
}

/// Wraps an angle into `[-pi, pi)`, as `((x + pi) mod 2pi) - pi` with a
/// floored modulo. The cost needs the wrapped angle because the state itself
/// is left unwrapped: a pendulum that has spun around `k` times is just as
/// upright as one that never moved.
#[inline]
pub fn angle_normalize(x: f64) -> f64 {
    (x + PI).rem_euclid(2.0 * PI) - PI
}

/// `num_envs` independent pendulums with shared auto-reset logic.
///
/// All randomness (initial states, the optional random start of the episode
/// counters) comes from a single ChaCha8 stream seeded in
/// [`VecEnv::reset`] and consumed in env-index order, so a run is a pure
/// function of its seed and its actions.
#[derive(Debug, Clone)]
pub struct PendulumVecEnv {
    num_envs: usize,
    action_scale: f64,
    /// Pole angle (rad), 0 = upright; never wrapped.
    th: Vec<f64>,
    /// Angular velocity (rad/s).
    thdot: Vec<f64>,
    /// Steps counted towards truncation; may start above 0 after a reset with
    /// `random_episode_length`.
    elapsed: Vec<u32>,
    /// Steps actually simulated in the current episode. Differs from
    /// `elapsed` only in the first episode after a randomized reset, and is
    /// what the logged reward rate is normalized by.
    episode_steps: Vec<u32>,
    /// Sum of rewards of the current episode.
    episode_reward: Vec<f64>,
    rng: ChaCha8Rng,
    buffers: StepBuffers,
    /// Episode reward rates logged since the last drain, kept as a plain sum
    /// and count so that recording an episode end never allocates.
    pending_sum: f64,
    pending_count: u64,
}

impl PendulumVecEnv {
    /// Builds the envs and resets them with seed 0, so that the buffers hold
    /// valid observations even before the caller's own [`VecEnv::reset`].
    ///
    /// # Panics
    /// If the config fails [`PendulumConfig::validate`].
    pub fn new(config: &PendulumConfig) -> Self {
        if let Err(e) = config.validate() {
            panic!("{e}");
        }
        let n = config.num_envs;
        let mut env = Self {
            num_envs: n,
            action_scale: f64::from(config.action_scale),
            th: vec![0.0; n],
            thdot: vec![0.0; n],
            elapsed: vec![0; n],
            episode_steps: vec![0; n],
            episode_reward: vec![0.0; n],
            rng: ChaCha8Rng::seed_from_u64(0),
            buffers: StepBuffers::new(n, OBS_DIM, CRITIC_OBS_DIM),
            pending_sum: 0.0,
            pending_count: 0,
        };
        env.reset(0, false);
        env
    }

    /// Puts env `env` into the state `(th, thdot)` and rewrites its
    /// observation to match, leaving counters and episode sums alone. Meant
    /// for tests and for evaluating a policy from chosen start states.
    ///
    /// # Panics
    /// If `env >= num_envs`.
    pub fn set_state(&mut self, env: usize, th: f64, thdot: f64) {
        self.th[env] = th;
        self.thdot[env] = thdot;
        self.write_obs(env);
    }

    /// Current `(th, thdot)` of env `env`, in full `f64` precision.
    pub fn state(&self, env: usize) -> (f64, f64) {
        (self.th[env], self.thdot[env])
    }

    /// Value of env `env`'s truncation counter: the episode ends when a step
    /// brings it to [`MAX_EPISODE_STEPS`].
    pub fn episode_step(&self, env: usize) -> usize {
        self.elapsed[env] as usize
    }

    /// Draws a fresh start state for one env: any angle on the circle, so the
    /// policy has to learn the swing-up from every position, and a small
    /// velocity in `[-1, 1)` rad/s.
    fn reset_env(&mut self, env: usize) {
        self.th[env] = self.rng.random_range(-PI..PI);
        self.thdot[env] = self.rng.random_range(-1.0..1.0);
        self.elapsed[env] = 0;
        self.episode_steps[env] = 0;
        self.episode_reward[env] = 0.0;
    }

    #[inline]
    fn write_obs(&mut self, env: usize) {
        let (s, c) = self.th[env].sin_cos();
        let o = [c as f32, s as f32, self.thdot[env] as f32];
        self.buffers.obs[env * OBS_DIM..(env + 1) * OBS_DIM].copy_from_slice(&o);
        self.buffers.critic_obs[env * CRITIC_OBS_DIM..(env + 1) * CRITIC_OBS_DIM]
            .copy_from_slice(&o);
    }
}

impl VecEnv for PendulumVecEnv {
    fn spec(&self) -> EnvSpec {
        EnvSpec {
            num_envs: self.num_envs,
            obs_dim: OBS_DIM,
            critic_obs_dim: CRITIC_OBS_DIM,
            action_dim: ACTION_DIM,
            max_episode_steps: MAX_EPISODE_STEPS,
        }
    }

    fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    fn reset(&mut self, seed: u64, random_episode_length: bool) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        for env in 0..self.num_envs {
            self.reset_env(env);
            if random_episode_length {
                // Staggered counters stop all envs from truncating on the
                // same step, which would otherwise make every rollout of a
                // PPO iteration see the same phase of the episode.
                self.elapsed[env] = self.rng.random_range(0..MAX_EPISODE_STEPS as u32);
            }
            self.write_obs(env);
        }
        self.buffers.rewards.fill(0.0);
        self.buffers.terminated.fill(0);
        self.buffers.truncated.fill(0);
        self.pending_sum = 0.0;
        self.pending_count = 0;
    }

    fn step(&mut self, actions: &[f32]) {
        assert_eq!(
            actions.len(),
            self.num_envs * ACTION_DIM,
            "pendulum: expected {} actions ([num_envs, 1]), got {}",
            self.num_envs * ACTION_DIM,
            actions.len()
        );
        for (env, &a) in actions.iter().enumerate() {
            let th = self.th[env];
            let thdot = self.thdot[env];
            let u = (f64::from(a) * self.action_scale).clamp(-MAX_TORQUE, MAX_TORQUE);

            // The cost charges the state the action was chosen in, not the
            // one it leads to.
            let wrapped = angle_normalize(th);
            let cost = wrapped * wrapped + 0.1 * thdot * thdot + 0.001 * u * u;

            // Semi-implicit Euler: the velocity is updated (and clipped)
            // first, and the angle advances with the new velocity.
            let accel =
                3.0 * GRAVITY / (2.0 * LENGTH) * th.sin() + 3.0 / (MASS * LENGTH * LENGTH) * u;
            let new_thdot = (thdot + accel * DT).clamp(-MAX_SPEED, MAX_SPEED);
            self.th[env] = th + new_thdot * DT;
            self.thdot[env] = new_thdot;

            let reward = -cost;
            self.buffers.rewards[env] = reward as f32;
            self.buffers.terminated[env] = 0; // the pendulum has no failure state
            self.episode_reward[env] += reward;
            self.episode_steps[env] += 1;
            self.elapsed[env] += 1;

            if self.elapsed[env] as usize >= MAX_EPISODE_STEPS {
                self.buffers.truncated[env] = 1;
                // Reward per simulated second, so that episodes shortened by
                // a randomized start are comparable with full ones.
                let seconds = f64::from(self.episode_steps[env]) * DT;
                self.pending_sum += self.episode_reward[env] / seconds;
                self.pending_count += 1;
                self.reset_env(env);
            } else {
                self.buffers.truncated[env] = 0;
            }
            self.write_obs(env);
        }
    }

    fn buffers(&self) -> &StepBuffers {
        &self.buffers
    }

    fn drain_extras(&mut self, out: &mut EpisodeExtras) {
        if self.pending_count > 0 {
            out.add_weighted(EXTRAS_KEY, self.pending_sum, self.pending_count);
        }
        self.pending_sum = 0.0;
        self.pending_count = 0;
    }

    fn save_state(&self) -> serde_json::Value {
        let state = SavedState {
            format: STATE_FORMAT.to_string(),
            num_envs: self.num_envs,
            th_bits: f64_bits(&self.th),
            thdot_bits: f64_bits(&self.thdot),
            elapsed: self.elapsed.clone(),
            episode_steps: self.episode_steps.clone(),
            episode_reward_bits: f64_bits(&self.episode_reward),
            rng: self.rng.clone(),
            buffers: SavedStepBuffers::save(&self.buffers),
            pending_sum_bits: self.pending_sum.to_bits(),
            pending_count: self.pending_count,
        };
        serde_json::to_value(state).expect("pendulum state is always representable as JSON")
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), String> {
        let s = SavedState::deserialize(state)
            .map_err(|e| format!("pendulum: malformed saved state: {e}"))?;
        if s.format != STATE_FORMAT {
            return Err(format!(
                "pendulum: saved state has format {:?}, expected {STATE_FORMAT:?}",
                s.format
            ));
        }
        if s.num_envs != self.num_envs {
            return Err(format!(
                "pendulum: saved state has num_envs {}, this env has {}",
                s.num_envs, self.num_envs
            ));
        }
        let n = self.num_envs;
        let lengths = [
            ("th_bits", s.th_bits.len(), n),
            ("thdot_bits", s.thdot_bits.len(), n),
            ("elapsed", s.elapsed.len(), n),
            ("episode_steps", s.episode_steps.len(), n),
            ("episode_reward_bits", s.episode_reward_bits.len(), n),
        ];
        for (name, got, want) in lengths {
            if got != want {
                return Err(format!(
                    "pendulum: saved state field {name} has length {got}, expected {want}"
                ));
            }
        }
        s.buffers.check("pendulum", n, OBS_DIM, CRITIC_OBS_DIM)?;
        if let Some(e) = s
            .elapsed
            .iter()
            .position(|&c| c as usize >= MAX_EPISODE_STEPS)
        {
            return Err(format!(
                "pendulum: saved state env {e} has step counter {} >= {MAX_EPISODE_STEPS}",
                s.elapsed[e]
            ));
        }

        // Everything is checked; only now is the env overwritten, so a
        // rejected state leaves it untouched.
        self.th = f64_from_bits(&s.th_bits);
        self.thdot = f64_from_bits(&s.thdot_bits);
        self.elapsed = s.elapsed;
        self.episode_steps = s.episode_steps;
        self.episode_reward = f64_from_bits(&s.episode_reward_bits);
        self.rng = s.rng;
        s.buffers.restore(&mut self.buffers);
        self.pending_sum = f64::from_bits(s.pending_sum_bits);
        self.pending_count = s.pending_count;
        Ok(())
    }
}

/// Serialized form of [`PendulumVecEnv`].
///
/// Floats are stored as their IEEE bit patterns: JSON text parsers are not
/// all exact for every float, and a resumed run must continue bit for bit.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SavedState {
    format: String,
    num_envs: usize,
    th_bits: Vec<u64>,
    thdot_bits: Vec<u64>,
    elapsed: Vec<u32>,
    episode_steps: Vec<u32>,
    episode_reward_bits: Vec<u64>,
    rng: ChaCha8Rng,
    buffers: SavedStepBuffers,
    pending_sum_bits: u64,
    pending_count: u64,
}

fn f64_bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn f64_from_bits(v: &[u64]) -> Vec<f64> {
    v.iter().map(|&b| f64::from_bits(b)).collect()
}

#[cfg(test)]
mod tests;
