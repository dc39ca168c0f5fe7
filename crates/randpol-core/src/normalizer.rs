//! Observation and reward normalization with rsl_rl's semantics, and the
//! RANDPOL authors' variants as options.

use crate::comm::{Communicator, SingleProcess};
use crate::config::ObsNormalizerStyle;
use serde::{Deserialize, Serialize};

/// rsl_rl's `EmpiricalNormalization`: the exact running mean and population
/// variance of everything seen (batches pooled across envs), applied as
/// `(x - mean) / (std + eps)` with `eps = 0.01` added to the std. With
/// [`ObsNormalizerStyle::RunningMeanStd`] it is `(x - mean) / sqrt(var +
/// 1e-8)` instead, and `clip` bounds the result to `[-clip, clip]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EmpiricalNormalizer {
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    pub count: u64,
    pub eps: f64,
    /// Stop updating once `count` reaches this many samples.
    pub until: Option<u64>,
    #[serde(default)]
    pub style: ObsNormalizerStyle,
    #[serde(default)]
    pub clip: Option<f32>,
    /// The f32 mean and `1 / (std + eps)` of the hot path, refilled in
    /// place when stale, so a step allocates nothing.
    #[serde(skip)]
    cache: (Vec<f32>, Vec<f32>),
    #[serde(skip)]
    cache_fresh: bool,
    /// The reduction buffer of [`update_across`](Self::update_across) over
    /// several ranks, kept so a step allocates nothing; emptied after each
    /// use, so equal statistics compare equal.
    #[serde(skip)]
    reduce: Vec<f64>,
}

/// Equal statistics and formula; the f32 cache and the reduction buffer
/// are scratch and do not count.
impl PartialEq for EmpiricalNormalizer {
    fn eq(&self, other: &Self) -> bool {
        self.mean == other.mean
            && self.var == other.var
            && self.count == other.count
            && self.eps == other.eps
            && self.until == other.until
            && self.style == other.style
            && self.clip == other.clip
    }
}

impl EmpiricalNormalizer {
    pub fn new(dim: usize) -> Self {
        Self {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 0,
            eps: 1e-2,
            until: None,
            style: ObsNormalizerStyle::RslRl,
            clip: None,
            cache: (Vec::new(), Vec::new()),
            cache_fresh: false,
            reduce: Vec::new(),
        }
    }

    /// A normalizer of the given formula and output clip.
    pub fn with_style(dim: usize, style: ObsNormalizerStyle, clip: Option<f64>) -> Self {
        let mut n = Self::new(dim);
        n.style = style;
        if style == ObsNormalizerStyle::RunningMeanStd {
            n.eps = 1e-8;
        }
        n.clip = clip.map(|c| c as f32);
        n
    }

    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    pub fn std(&self) -> Vec<f64> {
        self.var.iter().map(|v| v.sqrt()).collect()
    }

    /// Folds a batch (`[rows, dim]`) into the statistics (Chan's parallel combine).
    pub fn update(&mut self, x: &[f32], rows: usize) {
        self.update_across(x, rows, &SingleProcess);
    }

    /// [`update`](Self::update) where the batch is the union of every
    /// rank's `rows`; every rank ends with the same statistics. With one
    /// rank this is `update`'s two passes (batch mean, then the spread
    /// about it); across ranks see [`update_all_across`].
    pub fn update_across(&mut self, x: &[f32], rows: usize, comm: &dyn Communicator) {
        if comm.size() > 1 {
            let mut sums = std::mem::take(&mut self.reduce);
            update_all_across(&mut [(&mut *self, x)], rows, comm, &mut sums);
            sums.clear();
            self.reduce = sums;
            return;
        }
        if rows == 0 || !self.updating() {
            return;
        }
        let d = self.dim();
        let n = rows as f64;
        self.fold_batch(rows as u64, |j, _| {
            let mut s = 0.0f64;
            for r in 0..rows {
                s += x[r * d + j] as f64;
            }
            let mean_x = s / n;
            let mut ss = 0.0f64;
            for r in 0..rows {
                let e = x[r * d + j] as f64 - mean_x;
                ss += e * e;
            }
            (mean_x, ss / n)
        });
    }

    /// Whether batches still update the statistics (`count` below `until`).
    fn updating(&self) -> bool {
        self.until.is_none_or(|u| self.count < u)
    }

    /// Chan's parallel combine of a batch of `n` samples into the
    /// statistics; `column(j, m)` gives column `j`'s batch mean and
    /// population variance, `m` being its running mean before the batch.
    fn fold_batch(&mut self, n: u64, mut column: impl FnMut(usize, f64) -> (f64, f64)) {
        self.count += n;
        let rate = n as f64 / self.count as f64;
        for j in 0..self.dim() {
            let (mean_x, var_x) = column(j, self.mean[j]);
            let delta = mean_x - self.mean[j];
            let new_mean = self.mean[j] + rate * delta;
            self.var[j] += rate * (var_x - self.var[j] + delta * (mean_x - new_mean));
            self.mean[j] = new_mean;
        }
        self.cache_fresh = false;
    }

    /// Drops the cached f32 copy after the statistics were replaced wholesale.
    pub fn invalidate(&mut self) {
        self.cache_fresh = false;
    }

    /// The f32 `(mean, 1 / (std + eps))` (or `1 / sqrt(var + eps)`) that
    /// [`normalize`](Self::normalize) applies before its clip; an export
    /// folds exactly these into its graph.
    pub fn f32_mean_and_inv_std(&self) -> (Vec<f32>, Vec<f32>) {
        let mut out = (Vec::new(), Vec::new());
        self.write_f32_mean_and_inv_std(&mut out.0, &mut out.1);
        out
    }

    fn write_f32_mean_and_inv_std(&self, mean: &mut Vec<f32>, inv: &mut Vec<f32>) {
        mean.clear();
        mean.extend(self.mean.iter().map(|&m| m as f32));
        inv.clear();
        inv.extend(self.var.iter().map(|&v| match self.style {
            ObsNormalizerStyle::RslRl => (1.0 / (v.sqrt() + self.eps)) as f32,
            ObsNormalizerStyle::RunningMeanStd => (1.0 / (v + self.eps).sqrt()) as f32,
        }));
    }

    fn cache(&mut self) -> (&[f32], &[f32]) {
        if !self.cache_fresh {
            let (mut mean, mut inv) = std::mem::take(&mut self.cache);
            self.write_f32_mean_and_inv_std(&mut mean, &mut inv);
            self.cache = (mean, inv);
            self.cache_fresh = true;
        }
        (&self.cache.0, &self.cache.1)
    }

    /// Writes the normalized `x` into `out` (both `[rows, dim]`).
    pub fn normalize(&mut self, x: &[f32], out: &mut [f32]) {
        let d = self.dim();
        let clip = self.clip;
        let (mean, inv) = self.cache();
        for (xr, or) in x.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
            for j in 0..d {
                or[j] = (xr[j] - mean[j]) * inv[j];
            }
            if let Some(c) = clip {
                for o in or.iter_mut() {
                    *o = o.clamp(-c, c);
                }
            }
        }
    }
}

/// Folds each normalizer's batch (`x`, `[rows, dim]` on this rank) into
/// its statistics, the batch being the union of every rank's rows, with
/// one reduction across ranks for all of them: the shifted sums
/// `sum (x - m)` and `sum (x - m)^2` about each column's running mean `m`
/// (the same on every rank), from which the batch's mean and variance
/// follow exactly (the shift keeps the subtraction of the squared mean
/// from cancelling digits). One call per step instead of two per
/// normalizer matters when a message costs a network latency
/// (docs/scaling.md). A normalizer past its `until` is left out (its count,
/// shared by all ranks, says so on every rank). With one rank each gets
/// its own two-pass [`update`](EmpiricalNormalizer::update).
pub fn update_all_across(
    items: &mut [(&mut EmpiricalNormalizer, &[f32])],
    rows: usize,
    comm: &dyn Communicator,
    scratch: &mut Vec<f64>,
) {
    if comm.size() == 1 {
        for (norm, x) in items.iter_mut() {
            norm.update(x, rows);
        }
        return;
    }
    scratch.clear();
    for (norm, x) in items.iter() {
        if !norm.updating() {
            continue;
        }
        let d = norm.dim();
        let at = scratch.len();
        scratch.resize(at + 2 * d, 0.0);
        for j in 0..d {
            let m = norm.mean[j];
            let (mut s1, mut s2) = (0.0f64, 0.0f64);
            for r in 0..rows {
                let e = x[r * d + j] as f64 - m;
                s1 += e;
                s2 += e * e;
            }
            scratch[at + j] = s1;
            scratch[at + d + j] = s2;
        }
    }
    scratch.push(rows as f64);
    comm.sum_f64(scratch);
    let n = scratch[scratch.len() - 1];
    if n == 0.0 {
        return;
    }
    let mut at = 0;
    for (norm, _) in items.iter_mut() {
        if !norm.updating() {
            continue;
        }
        let d = norm.dim();
        norm.fold_batch(n as u64, |j, m| {
            let shift = scratch[at + j] / n;
            (
                m + shift,
                (scratch[at + d + j] / n - shift * shift).max(0.0),
            )
        });
        at += 2 * d;
    }
}

/// Reward scaling by the running std of the discounted return, as rsl_rl's
/// `EmpiricalDiscountedVariationNormalization`: each env keeps
/// `R <- gamma R + r` (never reset, as there), an [`EmpiricalNormalizer`]
/// tracks the spread of `R`, and rewards are divided by its std. With
/// `reset_on_done` an env's `R` restarts at 0 after its episode ends (the
/// RANDPOL authors' rule), and `clip` bounds the scaled rewards.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RewardNormalizer {
    pub gamma: f64,
    pub discounted: Vec<f64>,
    pub stats: EmpiricalNormalizer,
    started: bool,
    #[serde(default)]
    pub reset_on_done: bool,
    #[serde(default)]
    pub clip: Option<f32>,
    #[serde(skip)]
    scratch: Vec<f32>,
}

impl RewardNormalizer {
    pub fn new(num_envs: usize, gamma: f64) -> Self {
        Self {
            gamma,
            discounted: vec![0.0; num_envs],
            stats: EmpiricalNormalizer::new(1),
            started: false,
            reset_on_done: false,
            clip: None,
            scratch: Vec::new(),
        }
    }

    /// Updates the statistics with this step's rewards, scales them in place
    /// and, with `reset_on_done`, restarts the return of every env whose
    /// `done[e]` is set (after this step's reward has entered it).
    pub fn normalize_step(&mut self, rewards: &mut [f32], done: &[bool]) {
        self.normalize_step_across(rewards, done, &SingleProcess);
    }

    /// [`normalize_step`](Self::normalize_step) with the returns' statistics
    /// pooled over every rank's envs.
    pub fn normalize_step_across(
        &mut self,
        rewards: &mut [f32],
        done: &[bool],
        comm: &dyn Communicator,
    ) {
        self.normalize_in_place_across(rewards, comm);
        if let Some(c) = self.clip {
            for r in rewards.iter_mut() {
                *r = r.clamp(-c, c);
            }
        }
        if self.reset_on_done {
            for (d, &end) in self.discounted.iter_mut().zip(done) {
                if end {
                    *d = 0.0;
                }
            }
        }
    }

    /// Updates the statistics with this step's rewards and scales them in place.
    pub fn normalize_in_place(&mut self, rewards: &mut [f32]) {
        self.normalize_in_place_across(rewards, &SingleProcess);
    }

    fn normalize_in_place_across(&mut self, rewards: &mut [f32], comm: &dyn Communicator) {
        self.scratch.clear();
        for (d, &r) in self.discounted.iter_mut().zip(rewards.iter()) {
            *d = if self.started {
                *d * self.gamma + r as f64
            } else {
                r as f64
            };
            self.scratch.push(*d as f32);
        }
        self.started = true;
        self.stats
            .update_across(&self.scratch, self.scratch.len(), comm);
        let std = self.stats.var[0].sqrt();
        if std > 0.0 {
            let inv = (1.0 / std) as f32;
            for r in rewards.iter_mut() {
                *r *= inv;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_mean_std_style_divides_by_sqrt_var_plus_eps_and_clips() {
        let mut n =
            EmpiricalNormalizer::with_style(2, ObsNormalizerStyle::RunningMeanStd, Some(10.0));
        // Column 0: {0, 2} -> mean 1, var 1. Column 1: {5, 5} -> var 0.
        n.update(&[0.0, 5.0, 2.0, 5.0], 2);
        let mut out = [0.0f32; 2];
        n.normalize(&[4.0, 5.0], &mut out);
        // (4 - 1) / sqrt(1 + 1e-8) = 3; (5 - 5) / sqrt(1e-8) = 0.
        assert!((out[0] - 3.0).abs() < 1e-6 && out[1] == 0.0, "{out:?}");
        // A constant column is where the clip acts: 1e-4 / 1e-4 = 1, 1 / 1e-4 = 1e4 -> 10.
        n.normalize(&[1.0, 5.0001], &mut out);
        assert_eq!(out[0], 0.0);
        n.normalize(&[1.0, 6.0], &mut out);
        assert_eq!(out[1], 10.0);
        // rsl_rl's formula on the same statistics: 3 / (1 + 0.01).
        let mut r = EmpiricalNormalizer::new(2);
        r.update(&[0.0, 5.0, 2.0, 5.0], 2);
        r.normalize(&[4.0, 5.0], &mut out);
        assert!((out[0] - 3.0 / 1.01).abs() < 1e-6);
    }

    #[test]
    fn reward_normalizer_can_restart_the_return_at_episode_ends_and_clip() {
        let mut rn = RewardNormalizer::new(2, 0.5);
        rn.reset_on_done = true;
        rn.clip = Some(2.0);
        let mut r = vec![1.0f32, 3.0];
        // Returns {1, 3}: std 1; env 1 ends here. 3 is clipped to 2.
        rn.normalize_step(&mut r, &[false, true]);
        assert!(
            (r[0] - 1.0).abs() < 1e-6 && (r[1] - 2.0).abs() < 1e-6,
            "{r:?}"
        );
        assert_eq!(rn.discounted, vec![1.0, 0.0]);
        let mut r = vec![1.0f32, 1.0];
        rn.normalize_step(&mut r, &[false, false]);
        // Returns now {1.5, 1} (env 1 restarted); pooled {1, 3, 1.5, 1}:
        // mean 1.625, var (0.390625 + 1.890625 + 0.015625 + 0.390625) / 4 = 0.671875.
        let s = 0.671875f64.sqrt() as f32;
        assert!(
            (r[0] - 1.0 / s).abs() < 1e-5 && (r[1] - 1.0 / s).abs() < 1e-5,
            "{r:?}"
        );
        assert_eq!(rn.discounted, vec![1.5, 1.0]);
    }

    #[test]
    fn running_statistics_match_a_two_pass_computation() {
        let dim = 3;
        let batches: Vec<Vec<f32>> = (0..5)
            .map(|b| {
                (0..(4 + b) * dim)
                    .map(|i| ((i * 31 + b * 7) % 23) as f32 * 0.37 - 3.0 + b as f32)
                    .collect()
            })
            .collect();
        let mut norm = EmpiricalNormalizer::new(dim);
        let mut all: Vec<f32> = Vec::new();
        for b in &batches {
            norm.update(b, b.len() / dim);
            all.extend(b);
        }
        let rows = all.len() / dim;
        assert_eq!(norm.count, rows as u64);
        for j in 0..dim {
            let mean: f64 = (0..rows).map(|r| all[r * dim + j] as f64).sum::<f64>() / rows as f64;
            let var: f64 = (0..rows)
                .map(|r| (all[r * dim + j] as f64 - mean).powi(2))
                .sum::<f64>()
                / rows as f64;
            assert!((norm.mean[j] - mean).abs() < 1e-9, "mean {j}");
            assert!((norm.var[j] - var).abs() < 1e-9, "var {j}");
        }
        let mut out = vec![0.0f32; dim];
        norm.normalize(&all[..dim], &mut out);
        let want = (all[0] as f64 - norm.mean[0]) / (norm.var[0].sqrt() + 0.01);
        assert!((out[0] as f64 - want).abs() < 1e-5);
    }

    #[test]
    fn normalizer_freezes_after_until() {
        let mut norm = EmpiricalNormalizer::new(1);
        norm.until = Some(2);
        norm.update(&[1.0, 3.0], 2);
        norm.update(&[100.0], 1);
        assert_eq!(norm.count, 2);
        assert!((norm.mean[0] - 2.0).abs() < 1e-12);
    }

    #[test]
    fn reward_normalizer_divides_by_discounted_return_std() {
        let mut rn = RewardNormalizer::new(2, 0.5);
        let mut r = vec![1.0f32, 3.0];
        rn.normalize_in_place(&mut r);
        // Discounted returns {1, 3}: population std 1, so rewards pass unchanged.
        assert!((r[0] - 1.0).abs() < 1e-6 && (r[1] - 3.0).abs() < 1e-6);
        let mut r = vec![1.0f32, 1.0];
        rn.normalize_in_place(&mut r);
        // Returns now {1.5, 2.5}; pooled over {1, 3, 1.5, 2.5}: mean 2, var 0.625.
        let s = 0.625f64.sqrt() as f32;
        assert!((r[0] - 1.0 / s).abs() < 1e-5);
    }
}
