//! The per-sample PPO loss and its gradient with respect to the policy mean,
//! the value and the std, for one chunk of a minibatch.
//!
//! `loss = mean(max(-A r, -A clip(r, 1-eps, 1+eps)))
//!        + c_v mean(max((V - R)^2, (V_old + clip(V - V_old, -eps, eps) - R)^2))
//!        - c_e mean(entropy)`, as rsl_rl's `update()` (no 1/2 on the value loss).
//! The entropy term does not depend on the sample (the std is
//! state-independent), so its gradient is added once per minibatch by the update.

#[cfg(test)]
use crate::nn::DiagGaussian;
use crate::nn::gaussian::HALF_LN_2PI;
use crate::storage::RolloutStorage;

/// Widest action space the loss handles without allocating (the Go2 has 12).
pub const MAX_ACTION_DIM: usize = 64;

#[derive(Debug, Clone, Copy)]
pub struct LossCoefs {
    pub clip_param: f32,
    pub value_loss_coef: f32,
    pub use_clipped_value_loss: bool,
    /// `1 / minibatch size`: every per-sample gradient carries the mean's factor.
    pub inv_batch: f32,
}

/// Sums over the samples of a chunk, combined across chunks in a fixed order.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LossSums {
    pub surrogate: f64,
    pub value: f64,
    pub kl: f64,
    /// Sum of `r - 1 - ln r` over the samples (the "k3" KL estimate).
    pub kl_sample: f64,
    pub clipped: u64,
    pub n: u64,
}

impl LossSums {
    pub fn add(&mut self, o: &LossSums) {
        self.surrogate += o.surrogate;
        self.value += o.value;
        self.kl += o.kl;
        self.kl_sample += o.kl_sample;
        self.clipped += o.clipped;
        self.n += o.n;
    }
}

/// For chunk samples `idx` with new means `mu` (`[c, A]`) and values `v` (`[c]`)
/// under the current `std`, writes `d loss / d mu` into `d_mu`, `d loss / d V`
/// into `d_v`, adds `d loss / d std` (log-prob part) into `d_std`, and returns
/// the chunk's sums.
#[allow(clippy::too_many_arguments)]
pub fn chunk_loss_grads(
    st: &RolloutStorage,
    idx: &[u32],
    mu: &[f32],
    v: &[f32],
    std: &[f32],
    c: &LossCoefs,
    d_mu: &mut [f32],
    d_v: &mut [f32],
    d_std: &mut [f64],
) -> LossSums {
    let a_dim = std.len();
    assert!(
        a_dim <= MAX_ACTION_DIM,
        "at most {MAX_ACTION_DIM} action dimensions"
    );
    let mut sums = LossSums::default();
    let eps = c.clip_param;
    // Everything that depends on the new std alone is computed once per
    // chunk; the per-sample work is then free of logarithms. The old std's
    // log-sum is recomputed only when it changes from one sample to the next
    // (it is the same for a whole rollout, the std being state-independent).
    let mut inv_var = [0.0f32; MAX_ACTION_DIM];
    let mut inv_std = [0.0f32; MAX_ACTION_DIM];
    let mut sum_ln_std = 0.0f32;
    for j in 0..a_dim {
        inv_std[j] = 1.0 / std[j];
        inv_var[j] = inv_std[j] * inv_std[j];
        sum_ln_std += std[j].ln();
    }
    let log_norm = sum_ln_std + a_dim as f32 * HALF_LN_2PI;
    let mut cached_sigma_old = [f32::NAN; MAX_ACTION_DIM];
    let mut cached_sum_ln_old = 0.0f32;
    let mut d_std_local = [0.0f32; MAX_ACTION_DIM];
    for (r, &s) in idx.iter().enumerate() {
        let s = s as usize;
        let mu_r = &mu[r * a_dim..(r + 1) * a_dim];
        let act = &st.actions[s * a_dim..(s + 1) * a_dim];
        let mu_old = &st.mu[s * a_dim..(s + 1) * a_dim];
        let sigma_old = &st.sigma[s * a_dim..(s + 1) * a_dim];
        let mut sq = 0.0f32;
        for j in 0..a_dim {
            let z = act[j] - mu_r[j];
            sq += z * z * inv_var[j];
        }
        let logp = -0.5 * sq - log_norm;
        let log_ratio = logp - st.log_probs[s];
        let ratio = log_ratio.exp();
        sums.kl_sample += (ratio - 1.0 - log_ratio) as f64;
        let adv = st.advantages[s];
        let clipped_ratio = ratio.clamp(1.0 - eps, 1.0 + eps);
        let unclipped = -adv * ratio;
        let clipped = -adv * clipped_ratio;
        sums.surrogate += unclipped.max(clipped) as f64;
        if (ratio - 1.0).abs() > eps {
            sums.clipped += 1;
        }
        // The max picks the clipped branch only when it is strictly larger;
        // that branch is flat in r outside [1-eps, 1+eps]. Inside, both
        // branches coincide, so the gradient is -A r either way.
        let active = unclipped >= clipped || (ratio >= 1.0 - eps && ratio <= 1.0 + eps);
        let d_logp = if active {
            -adv * ratio * c.inv_batch
        } else {
            0.0
        };
        for j in 0..a_dim {
            let diff = act[j] - mu_r[j];
            d_mu[r * a_dim + j] = d_logp * diff * inv_var[j];
            d_std_local[j] += d_logp * (diff * diff * inv_var[j] - 1.0) * inv_std[j];
        }
        // KL(old || new) = sum ln(s_new / s_old) + (s_old^2 + (mu_old - mu_new)^2) / (2 s_new^2) - 1/2
        if sigma_old != &cached_sigma_old[..a_dim] {
            cached_sigma_old[..a_dim].copy_from_slice(sigma_old);
            cached_sum_ln_old = sigma_old.iter().map(|x| x.ln()).sum();
        }
        let mut kl_q = 0.0f32;
        for j in 0..a_dim {
            let d = mu_old[j] - mu_r[j];
            kl_q += (sigma_old[j] * sigma_old[j] + d * d) * inv_var[j];
        }
        sums.kl += (sum_ln_std - cached_sum_ln_old + 0.5 * kl_q - 0.5 * a_dim as f32) as f64;

        let ret = st.returns[s];
        let v_new = v[r];
        let scale = c.value_loss_coef * c.inv_batch;
        if c.use_clipped_value_loss {
            let v_old = st.values[s];
            let v_clip = v_old + (v_new - v_old).clamp(-eps, eps);
            let l_unclipped = (v_new - ret) * (v_new - ret);
            let l_clipped = (v_clip - ret) * (v_clip - ret);
            sums.value += l_unclipped.max(l_clipped) as f64;
            let inside = (v_new - v_old).abs() <= eps;
            d_v[r] = if l_unclipped >= l_clipped || inside {
                2.0 * (v_new - ret) * scale
            } else {
                0.0
            };
        } else {
            sums.value += ((v_new - ret) * (v_new - ret)) as f64;
            d_v[r] = 2.0 * (v_new - ret) * scale;
        }
        sums.n += 1;
    }
    for j in 0..a_dim {
        d_std[j] += d_std_local[j] as f64;
    }
    sums
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One sample, one action dimension: storage with the given rollout values.
    fn one_sample(adv: f32, logp_old: f32, v_old: f32, ret: f32) -> RolloutStorage {
        let mut st = RolloutStorage::new(1, 1, 1, 1, 1, true);
        st.actions[0] = 0.3;
        st.mu[0] = 0.0;
        st.sigma[0] = 1.0;
        st.log_probs[0] = logp_old;
        st.advantages[0] = adv;
        st.values[0] = v_old;
        st.returns[0] = ret;
        st
    }

    fn coefs() -> LossCoefs {
        LossCoefs {
            clip_param: 0.2,
            value_loss_coef: 1.0,
            use_clipped_value_loss: true,
            inv_batch: 1.0,
        }
    }

    fn run(st: &RolloutStorage, mu: f32, v: f32) -> (LossSums, f32, f32) {
        let (mut dmu, mut dv, mut ds) = ([0.0f32], [0.0f32], [0.0f64]);
        let s = chunk_loss_grads(
            st,
            &[0],
            &[mu],
            &[v],
            &[1.0],
            &coefs(),
            &mut dmu,
            &mut dv,
            &mut ds,
        );
        (s, dmu[0], dv[0])
    }

    #[test]
    fn surrogate_clips_a_positive_advantage_above_one_plus_eps() {
        // logp_new(mu 0) = -0.045 - 0.9189 ; choose logp_old so r = e^0.5 = 1.6487 > 1.2.
        let logp_new = DiagGaussian::log_prob(&[0.0], &[1.0], &[0.3]);
        let st = one_sample(2.0, logp_new - 0.5, 0.0, 0.0);
        let (s, dmu, _) = run(&st, 0.0, 0.0);
        // max(-2 * 1.6487, -2 * 1.2) = -2.4, flat in r: no gradient.
        assert!((s.surrogate + 2.4).abs() < 1e-5, "{}", s.surrogate);
        assert_eq!(dmu, 0.0);
        assert_eq!(s.clipped, 1);
    }

    #[test]
    fn sample_kl_is_r_minus_one_minus_ln_r() {
        // ln r = 0.5: k3 = e^0.5 - 1 - 0.5 = 0.148721.
        let logp_new = DiagGaussian::log_prob(&[0.0], &[1.0], &[0.3]);
        let st = one_sample(2.0, logp_new - 0.5, 0.0, 0.0);
        let (s, _, _) = run(&st, 0.0, 0.0);
        assert!((s.kl_sample - 0.148_721).abs() < 1e-5, "{}", s.kl_sample);
    }

    #[test]
    fn surrogate_keeps_the_gradient_of_a_positive_advantage_below_one_minus_eps() {
        // r = e^-0.5 = 0.6065 < 0.8: max(-2*0.6065, -2*0.8) = -1.2131, unclipped branch.
        let logp_new = DiagGaussian::log_prob(&[0.0], &[1.0], &[0.3]);
        let st = one_sample(2.0, logp_new + 0.5, 0.0, 0.0);
        let (s, dmu, _) = run(&st, 0.0, 0.0);
        let r = (-0.5f32).exp();
        assert!((s.surrogate - (-2.0 * r) as f64).abs() < 1e-5);
        // d/dmu of -A r = -A r * (a - mu) / sigma^2
        assert!((dmu - (-2.0 * r * 0.3)).abs() < 1e-5, "{dmu}");
    }

    #[test]
    fn surrogate_clips_a_negative_advantage_below_one_minus_eps() {
        // A = -1, r = 0.6065: max(0.6065, 0.8) = 0.8 (clipped, flat).
        let logp_new = DiagGaussian::log_prob(&[0.0], &[1.0], &[0.3]);
        let st = one_sample(-1.0, logp_new + 0.5, 0.0, 0.0);
        let (s, dmu, _) = run(&st, 0.0, 0.0);
        assert!((s.surrogate - 0.8).abs() < 1e-5);
        assert_eq!(dmu, 0.0);
        // A = -1, r = 1.6487 > 1.2: max(1.6487, 1.2) = 1.6487, unclipped, gradient kept.
        let st = one_sample(-1.0, logp_new - 0.5, 0.0, 0.0);
        let (s, dmu, _) = run(&st, 0.0, 0.0);
        let r = 0.5f32.exp();
        assert!((s.surrogate - r as f64).abs() < 1e-5);
        assert!((dmu - r * 0.3).abs() < 1e-5);
    }

    #[test]
    fn value_loss_is_clipped_around_the_old_value() {
        // V_old 1, R 2, V_new 1.5: clip -> 1.2; max((1.5-2)^2, (1.2-2)^2) = 0.64, flat in V.
        let st = one_sample(0.0, 0.0, 1.0, 2.0);
        let (s, _, dv) = run(&st, 0.0, 1.5);
        assert!((s.value - 0.64).abs() < 1e-6, "{}", s.value);
        assert_eq!(dv, 0.0);
        // V_new 2.5 overshoots: unclipped (0.25) < clipped (0.64)? clipped is 1.2 -> 0.64 larger, flat.
        // V_new 0.5, R 2: unclipped 2.25 > clipped (0.8-2)^2 = 1.44: gradient 2 (V - R) = -3.
        let (s, _, dv) = run(&st, 0.0, 0.5);
        assert!((s.value - 2.25).abs() < 1e-6);
        assert!((dv + 3.0).abs() < 1e-6);
        // Inside the clip range: plain squared error and its gradient.
        let (s, _, dv) = run(&st, 0.0, 1.1);
        assert!((s.value - 0.81).abs() < 1e-6);
        assert!((dv + 1.8).abs() < 1e-6);
    }

    #[test]
    fn loss_gradients_match_finite_differences() {
        // Several samples, two action dims, inside and outside the clip range.
        let n = 6;
        let a_dim = 2;
        let mut st = RolloutStorage::new(n, 1, 1, 1, a_dim, true);
        for s in 0..n {
            for j in 0..a_dim {
                st.actions[s * a_dim + j] = ((s * 3 + j) as f32 * 0.7).sin();
                st.mu[s * a_dim + j] = ((s + j) as f32 * 0.3).cos() * 0.2;
                st.sigma[s * a_dim + j] = 0.8;
            }
            st.log_probs[s] = DiagGaussian::log_prob(
                &st.mu[s * a_dim..(s + 1) * a_dim],
                &st.sigma[s * a_dim..(s + 1) * a_dim],
                &st.actions[s * a_dim..(s + 1) * a_dim],
            ) + (s as f32 - 2.5) * 0.05;
            st.advantages[s] = (s as f32 - 2.0) * 0.7;
            st.values[s] = s as f32 * 0.1;
            st.returns[s] = 1.0 - s as f32 * 0.15;
        }
        let idx: Vec<u32> = (0..n as u32).collect();
        let mu: Vec<f32> = st.mu.iter().map(|m| m + 0.05).collect();
        let v: Vec<f32> = st
            .values
            .iter()
            .enumerate()
            .map(|(i, x)| x + 0.1 * (i as f32 - 3.0))
            .collect();
        let std = vec![0.9f32, 0.75];
        let c = LossCoefs {
            clip_param: 0.2,
            value_loss_coef: 0.7,
            use_clipped_value_loss: true,
            inv_batch: 1.0 / n as f32,
        };
        let loss = |mu: &[f32], v: &[f32], std: &[f32]| -> f64 {
            let (mut a, mut b, mut d) = (vec![0.0; n * a_dim], vec![0.0; n], vec![0.0; a_dim]);
            let s = chunk_loss_grads(&st, &idx, mu, v, std, &c, &mut a, &mut b, &mut d);
            (s.surrogate + 0.7 * s.value) / n as f64
        };
        let (mut dmu, mut dv, mut dstd) = (vec![0.0; n * a_dim], vec![0.0; n], vec![0.0; a_dim]);
        chunk_loss_grads(&st, &idx, &mu, &v, &std, &c, &mut dmu, &mut dv, &mut dstd);
        let h = 1e-3f32;
        for i in 0..mu.len() {
            let (mut p, mut m) = (mu.clone(), mu.clone());
            p[i] += h;
            m[i] -= h;
            let fd = (loss(&p, &v, &std) - loss(&m, &v, &std)) / (2.0 * h as f64);
            assert!(
                (fd - dmu[i] as f64).abs() < 2e-3,
                "mu {i}: {fd} vs {}",
                dmu[i]
            );
        }
        for i in 0..n {
            let (mut p, mut m) = (v.clone(), v.clone());
            p[i] += h;
            m[i] -= h;
            let fd = (loss(&mu, &p, &std) - loss(&mu, &m, &std)) / (2.0 * h as f64);
            assert!((fd - dv[i] as f64).abs() < 2e-3, "v {i}: {fd} vs {}", dv[i]);
        }
        for j in 0..a_dim {
            let (mut p, mut m) = (std.clone(), std.clone());
            p[j] += h;
            m[j] -= h;
            let fd = (loss(&mu, &v, &p) - loss(&mu, &v, &m)) / (2.0 * h as f64);
            assert!((fd - dstd[j]).abs() < 2e-3, "std {j}: {fd} vs {}", dstd[j]);
        }
    }
}
