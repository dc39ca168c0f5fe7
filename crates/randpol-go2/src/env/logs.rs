//! Episode summaries and the batch logs (`Episode_Reward/<term>`,
//! `Episode_Termination/<cause>`, `Metrics/error_vel_*`) that
//! [`VecEnv::drain_extras`](randpol_core::env::VecEnv::drain_extras) hands out.

use randpol_core::env::EpisodeExtras;
use randpol_terrain::TileKind;
use serde::{Deserialize, Serialize};

use super::{EnvScalars, EnvSlot, Termination, Terminations, state};
use crate::rewards::{NUM_TERMS, REWARD_TERMS};

/// One finished episode of one env, in the units of the batch logs: each
/// reward term's weighted sum / `episode_length_s` (as
/// `Episode_Reward/<term>`), and the command metrics as the mean over the
/// episode's command periods (as `Metrics/error_vel_*`). Evaluation reads
/// these per episode, where the batch logs only keep means.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EpisodeSummary {
    /// Policy steps in the episode.
    pub length: u32,
    /// Undiscounted return (sum of the step rewards).
    pub episode_return: f64,
    /// `[term]`, in [`REWARD_TERMS`] order.
    pub reward_terms: [f64; NUM_TERMS],
    pub error_vel_xy: f64,
    pub error_vel_yaw: f64,
    /// What ended the episode (several causes can coincide).
    pub causes: Terminations,
}

impl EpisodeSummary {
    /// A term by its name in [`REWARD_TERMS`].
    pub fn reward_term(&self, name: &str) -> Option<f64> {
        REWARD_TERMS
            .iter()
            .position(|t| *t == name)
            .map(|k| self.reward_terms[k])
    }

    /// The episode that `st` holds, ended by `causes`, with `len_s` the
    /// nominal episode length; the running command period counts as one
    /// more period.
    pub(super) fn of(st: &EnvScalars, causes: Terminations, len_s: f64) -> Self {
        let (mut exy, mut eyaw, mut np) = (
            st.episode_error_xy,
            st.episode_error_yaw,
            st.episode_periods,
        );
        if st.error_steps > 0.0 {
            exy += st.error_xy_sum / st.error_steps;
            eyaw += st.error_yaw_sum / st.error_steps;
            np += 1.0;
        }
        let np = np.max(1.0);
        Self {
            length: st.episode_steps as u32,
            episode_return: st.episode_sums.iter().sum(),
            reward_terms: st.episode_sums.map(|x| x / len_s),
            error_vel_xy: exy / np,
            error_vel_yaw: eyaw / np,
            causes,
        }
    }
}

/// The log keys, composed once: the env drains its logs every step.
struct LogKeys {
    rewards: [String; NUM_TERMS],
    terminations: [String; 4],
    terrain_falls: [String; 4],
    terrain_levels: [String; 4],
}

static KEYS: std::sync::LazyLock<LogKeys> = std::sync::LazyLock::new(|| LogKeys {
    rewards: REWARD_TERMS.map(|t| format!("{}{t}", randpol_core::log_keys::EPISODE_REWARD)),
    terminations: Termination::ALL.map(|c| {
        format!(
            "{}{}",
            randpol_core::log_keys::EPISODE_TERMINATION,
            c.name()
        )
    }),
    terrain_falls: TileKind::ALL.map(crate::log_keys::terrain_falls),
    terrain_levels: TileKind::ALL.map(crate::log_keys::terrain_level),
});

/// Batch-wide logs accumulated between drains.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Logs {
    #[serde(with = "state::bits_array")]
    reward_sums: [f64; NUM_TERMS],
    pub(super) episodes: u64,
    /// Episodes per cause, in [`Termination::ALL`] order.
    terminations: [u64; 4],
    #[serde(with = "state::bits")]
    error_xy: f64,
    #[serde(with = "state::bits")]
    error_yaw: f64,
    error_periods: u64,
    /// Rough variant: ended episodes, falls and the sum of their terrain
    /// levels, per tile kind of the env's column ([`TileKind::ALL`] order).
    /// Isaac Lab logs only the mean level; these say where the falls are.
    #[serde(default)]
    terrain_episodes: [u64; 4],
    #[serde(default)]
    terrain_falls: [u64; 4],
    #[serde(default)]
    terrain_level_sums: [u64; 4],
}

impl Logs {
    /// Adds one ended episode's reward terms and causes (the episode count
    /// is added per step).
    pub(super) fn add_episode(&mut self, ep: &EpisodeSummary) {
        for (sum, term) in self.reward_sums.iter_mut().zip(ep.reward_terms) {
            *sum += term;
        }
        for (count, cause) in self.terminations.iter_mut().zip(Termination::ALL) {
            *count += u64::from(ep.causes.contains(cause));
        }
    }

    /// Adds one ended episode on the terrain: its column's kind, its level
    /// (the one it was played on, before the curriculum moves it) and
    /// whether it fell.
    pub(super) fn add_terrain_episode(&mut self, kind: TileKind, level: usize, fell: bool) {
        let k = TileKind::ALL
            .iter()
            .position(|&t| t == kind)
            .expect("TileKind::ALL lists every kind");
        self.terrain_episodes[k] += 1;
        self.terrain_falls[k] += u64::from(fell);
        self.terrain_level_sums[k] += level as u64;
    }

    /// Moves the command periods the envs finished this step into the logs.
    pub(super) fn add_command_periods(&mut self, envs: &mut [EnvSlot]) {
        for slot in envs {
            let s = &mut slot.scalars;
            if s.error_periods_done > 0.0 {
                self.error_xy += s.error_xy_done;
                self.error_yaw += s.error_yaw_done;
                self.error_periods += s.error_periods_done as u64;
                s.error_xy_done = 0.0;
                s.error_yaw_done = 0.0;
                s.error_periods_done = 0.0;
            }
        }
    }

    /// The episode means (`Episode_Reward/*`, `Episode_Termination/*`) and
    /// the command metrics, for the ones that have data.
    pub(super) fn write(&self, out: &mut EpisodeExtras) {
        let keys = &*KEYS;
        if self.episodes > 0 {
            for (key, &sum) in keys.rewards.iter().zip(&self.reward_sums) {
                out.add_weighted(key, sum, self.episodes);
            }
            for (key, &count) in keys.terminations.iter().zip(&self.terminations) {
                out.add_weighted(key, count as f64, self.episodes);
            }
        }
        for k in 0..TileKind::ALL.len() {
            let n = self.terrain_episodes[k];
            if n > 0 {
                out.add_weighted(&keys.terrain_falls[k], self.terrain_falls[k] as f64, n);
                out.add_weighted(
                    &keys.terrain_levels[k],
                    self.terrain_level_sums[k] as f64,
                    n,
                );
            }
        }
        if self.error_periods > 0 {
            out.add_weighted(
                crate::log_keys::ERROR_VEL_XY,
                self.error_xy,
                self.error_periods,
            );
            out.add_weighted(
                crate::log_keys::ERROR_VEL_YAW,
                self.error_yaw,
                self.error_periods,
            );
        }
    }
}
