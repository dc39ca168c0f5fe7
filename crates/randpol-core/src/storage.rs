//! Rollout storage and generalized advantage estimation.
//!
//! Sample `s = t * num_envs + e` is env `e` at step `t`. Observations are
//! stored already normalized, with the normalizer statistics of the moment
//! they arrived (rsl_rl 2.x semantics): this is what lets RANDPOL keep the
//! frozen features it computed while acting, with numbers identical to a
//! recomputation from the stored observations.

use crate::comm::{Communicator, SingleProcess};

#[derive(Debug, Clone)]
pub struct RolloutStorage {
    pub num_envs: usize,
    pub num_steps: usize,
    pub obs_dim: usize,
    pub critic_obs_dim: usize,
    pub action_dim: usize,
    /// `[S, obs_dim]`, normalized; empty when the model keeps features instead.
    pub obs: Vec<f32>,
    /// `[S, critic_obs_dim]`, normalized; empty when the model keeps features instead.
    pub critic_obs: Vec<f32>,
    pub actions: Vec<f32>,
    /// Rewards as the learner sees them: normalized, with the time-out bootstrap added.
    pub rewards: Vec<f32>,
    pub dones: Vec<u8>,
    pub values: Vec<f32>,
    pub log_probs: Vec<f32>,
    pub mu: Vec<f32>,
    pub sigma: Vec<f32>,
    pub returns: Vec<f32>,
    pub advantages: Vec<f32>,
}

impl RolloutStorage {
    pub fn new(
        num_envs: usize,
        num_steps: usize,
        obs_dim: usize,
        critic_obs_dim: usize,
        action_dim: usize,
        keep_observations: bool,
    ) -> Self {
        let s = num_envs * num_steps;
        let keep = |d: usize| {
            if keep_observations {
                vec![0.0; s * d]
            } else {
                Vec::new()
            }
        };
        Self {
            num_envs,
            num_steps,
            obs_dim,
            critic_obs_dim,
            action_dim,
            obs: keep(obs_dim),
            critic_obs: keep(critic_obs_dim),
            actions: vec![0.0; s * action_dim],
            rewards: vec![0.0; s],
            dones: vec![0; s],
            values: vec![0.0; s],
            log_probs: vec![0.0; s],
            mu: vec![0.0; s * action_dim],
            sigma: vec![0.0; s * action_dim],
            returns: vec![0.0; s],
            advantages: vec![0.0; s],
        }
    }

    pub fn num_samples(&self) -> usize {
        self.num_envs * self.num_steps
    }

    /// GAE backward pass with `last_values = V(obs after the last step)`;
    /// a done cuts the bootstrap (time-outs were already credited with
    /// `gamma V(s_t)` in their reward). Returns are the unnormalized value
    /// targets; advantages are `returns - values`.
    pub fn compute_returns(&mut self, last_values: &[f32], gamma: f32, lam: f32) {
        let n = self.num_envs;
        let t_max = self.num_steps;
        for e in 0..n {
            let mut adv = 0.0f32;
            for t in (0..t_max).rev() {
                let s = t * n + e;
                let next_v = if t + 1 == t_max {
                    last_values[e]
                } else {
                    self.values[s + n]
                };
                let nonterm = 1.0 - self.dones[s] as f32;
                let delta = self.rewards[s] + nonterm * gamma * next_v - self.values[s];
                adv = delta + nonterm * gamma * lam * adv;
                self.returns[s] = adv + self.values[s];
            }
        }
        for s in 0..t_max * n {
            self.advantages[s] = self.returns[s] - self.values[s];
        }
    }

    /// `(A - mean) / (std + 1e-8)` over the whole batch, with the unbiased std.
    pub fn normalize_advantages(&mut self) {
        self.normalize_advantages_across(&SingleProcess);
    }

    /// [`normalize_advantages`](Self::normalize_advantages) with the mean
    /// and std of the union of every rank's rollout.
    pub fn normalize_advantages_across(&mut self, comm: &dyn Communicator) {
        let mut m = [
            self.advantages.iter().map(|&a| a as f64).sum::<f64>(),
            self.advantages.len() as f64,
        ];
        comm.sum_f64(&mut m);
        let n = m[1];
        if n < 2.0 {
            return;
        }
        let mean = m[0] / n;
        let mut ss = [self
            .advantages
            .iter()
            .map(|&a| (a as f64 - mean).powi(2))
            .sum::<f64>()];
        comm.sum_f64(&mut ss);
        let var = ss[0] / (n - 1.0);
        let inv = 1.0 / (var.sqrt() + 1e-8);
        for a in &mut self.advantages {
            *a = ((*a as f64 - mean) * inv) as f32;
        }
    }
}

/// The time-out bootstrap: a truncated step's reward gets `gamma V(s_t)`,
/// the value of the observation the action was taken from, since the env
/// has already auto-reset and the true final state is gone.
#[inline]
pub fn bootstrap_time_out(reward: f32, value_before_step: f32, truncated: bool, gamma: f32) -> f32 {
    if truncated {
        reward + gamma * value_before_step
    } else {
        reward
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn storage(rewards: &[f32], values: &[f32], dones: &[u8]) -> RolloutStorage {
        let mut s = RolloutStorage::new(1, rewards.len(), 1, 1, 1, true);
        s.rewards.copy_from_slice(rewards);
        s.values.copy_from_slice(values);
        s.dones.copy_from_slice(dones);
        s
    }

    #[test]
    fn gae_on_a_hand_worked_rollout() {
        // gamma 0.9, lambda 0.5, three steps, no dones, last value 4.
        let mut s = storage(&[1.0, 2.0, 3.0], &[0.5, 1.0, 2.0], &[0, 0, 0]);
        s.compute_returns(&[4.0], 0.9, 0.5);
        // delta2 = 3 + 0.9*4 - 2 = 4.6 ; A2 = 4.6
        // delta1 = 2 + 0.9*2 - 1 = 2.8 ; A1 = 2.8 + 0.45*4.6 = 4.87
        // delta0 = 1 + 0.9*1 - 0.5 = 1.4 ; A0 = 1.4 + 0.45*4.87 = 3.5915
        let want_adv = [3.5915f32, 4.87, 4.6];
        for t in 0..3 {
            assert!(
                (s.advantages[t] - want_adv[t]).abs() < 1e-5,
                "t {t}: {}",
                s.advantages[t]
            );
            assert!((s.returns[t] - (want_adv[t] + s.values[t])).abs() < 1e-5);
        }
    }

    #[test]
    fn a_termination_cuts_the_bootstrap() {
        // Done at t = 1: its delta ignores V(t=2) and A(t=2).
        let mut s = storage(&[1.0, 2.0, 3.0], &[0.5, 1.0, 2.0], &[0, 1, 0]);
        s.compute_returns(&[4.0], 0.9, 0.5);
        // A2 = 4.6 ; delta1 = 2 - 1 = 1, A1 = 1 ; A0 = 1.4 + 0.45*1 = 1.85
        assert!((s.advantages[2] - 4.6).abs() < 1e-5);
        assert!((s.advantages[1] - 1.0).abs() < 1e-6);
        assert!((s.advantages[0] - 1.85).abs() < 1e-5);
    }

    #[test]
    fn a_time_out_adds_gamma_times_the_pre_step_value() {
        assert_eq!(bootstrap_time_out(1.0, 2.0, true, 0.99), 1.0 + 0.99 * 2.0);
        assert_eq!(bootstrap_time_out(1.0, 2.0, false, 0.99), 1.0);
        // In the rollout the time-out step is a done, so GAE sees r + gamma V(s_t) and stops there.
        let r = bootstrap_time_out(1.0, 3.0, true, 0.9);
        let mut s = storage(&[r], &[3.0], &[1]);
        s.compute_returns(&[100.0], 0.9, 0.95);
        assert!((s.returns[0] - (1.0 + 0.9 * 3.0)).abs() < 1e-6);
    }

    #[test]
    fn advantages_normalize_with_the_unbiased_std() {
        let mut s = storage(&[0.0; 4], &[0.0; 4], &[0; 4]);
        s.advantages.copy_from_slice(&[1.0, 2.0, 3.0, 4.0]);
        s.normalize_advantages();
        let std = (5.0f64 / 3.0).sqrt();
        assert!((s.advantages[0] as f64 - (-1.5 / std)).abs() < 1e-6);
    }
}
