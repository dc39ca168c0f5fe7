//! The diagonal Gaussian policy head with a state-independent, directly
//! parameterized standard deviation (rsl_rl's `noise_std_type = "scalar"`).

use rand::Rng;
use rand_distr::StandardNormal;

/// Half of ln(2 pi).
pub const HALF_LN_2PI: f32 = 0.918_938_5;

/// Smallest std the head will use: the raw parameter is clamped here so a
/// gradient step that drives it through zero cannot produce NaNs.
pub const MIN_STD: f32 = 1e-6;

pub struct DiagGaussian;

/// The std tensor's name and initial raw value under a parametrization.
pub fn std_tensor(cfg: &crate::config::ModelConfig) -> (&'static str, f32) {
    match cfg.std_parametrization {
        crate::config::StdParametrization::Direct => ("std", cfg.init_std as f32),
        crate::config::StdParametrization::Log => {
            ("log_std", clamp_log_std(cfg, cfg.init_std.ln()))
        }
    }
}

/// The log-std clamp `[ln min_std, max_log_std]` of `std_parametrization = "log"`.
pub fn clamp_log_std(cfg: &crate::config::ModelConfig, x: f64) -> f32 {
    x.clamp(cfg.min_std.ln(), cfg.max_log_std) as f32
}

impl DiagGaussian {
    /// The std actually used for a raw parameter value.
    #[inline]
    pub fn effective_std(raw: f32) -> f32 {
        raw.max(MIN_STD)
    }

    /// Log-density of `a` summed over action dimensions.
    #[inline]
    pub fn log_prob(mu: &[f32], std: &[f32], a: &[f32]) -> f32 {
        let mut s = 0.0f32;
        for j in 0..mu.len() {
            let z = (a[j] - mu[j]) / std[j];
            s += -0.5 * z * z - std[j].ln() - HALF_LN_2PI;
        }
        s
    }

    /// Entropy summed over action dimensions.
    pub fn entropy(std: &[f32]) -> f32 {
        std.iter().map(|s| 0.5 + HALF_LN_2PI + s.ln()).sum()
    }

    /// KL(old || new) summed over action dimensions (the closed form
    /// `torch.distributions.kl_divergence` uses).
    #[inline]
    pub fn kl(mu_old: &[f32], std_old: &[f32], mu_new: &[f32], std_new: &[f32]) -> f32 {
        let mut s = 0.0f32;
        for j in 0..mu_old.len() {
            let d = mu_old[j] - mu_new[j];
            s += (std_new[j] / std_old[j]).ln()
                + (std_old[j] * std_old[j] + d * d) / (2.0 * std_new[j] * std_new[j])
                - 0.5;
        }
        s
    }

    /// Draws `a = mu + std * eps` into `out` and returns the log-prob.
    #[inline]
    pub fn sample<R: Rng>(rng: &mut R, mu: &[f32], std: &[f32], out: &mut [f32]) -> f32 {
        let mut lp = 0.0f32;
        for j in 0..mu.len() {
            let eps: f32 = rng.sample(StandardNormal);
            out[j] = mu[j] + std[j] * eps;
            lp += -0.5 * eps * eps - std[j].ln() - HALF_LN_2PI;
        }
        lp
    }

    /// Like [`sample`](Self::sample), but the standardized noise `eps` of
    /// each dimension follows an AR(1) process across calls:
    /// `eps <- rho eps + sqrt(1 - rho^2) xi`. Its marginal stays N(0, 1), so
    /// each action is still distributed N(mu, std^2) and the returned
    /// log-prob is that density; `rho = 0` is white noise.
    #[inline]
    pub fn sample_correlated<R: Rng>(
        rng: &mut R,
        mu: &[f32],
        std: &[f32],
        rho: f32,
        eps: &mut [f32],
        out: &mut [f32],
    ) -> f32 {
        let fresh = (1.0 - rho * rho).sqrt();
        let mut lp = 0.0f32;
        for j in 0..mu.len() {
            let xi: f32 = rng.sample(StandardNormal);
            let e = rho * eps[j] + fresh * xi;
            eps[j] = e;
            out[j] = mu[j] + std[j] * e;
            lp += -0.5 * e * e - std[j].ln() - HALF_LN_2PI;
        }
        lp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entropy_of_unit_std_is_1_4189_per_dimension() {
        let e = DiagGaussian::entropy(&[1.0; 29]);
        assert!((e - 29.0 * 1.418_938_5).abs() < 1e-4, "{e}");
    }

    #[test]
    fn log_prob_and_kl_match_hand_values() {
        // N(0.5 | mu 0, std 2): -0.5*(0.25)^2 - ln 2 - 0.9189385
        let lp = DiagGaussian::log_prob(&[0.0], &[2.0], &[0.5]);
        assert!((lp - (-0.03125 - std::f32::consts::LN_2 - HALF_LN_2PI)).abs() < 1e-6);
        // KL(N(0,1) || N(1,2)) = ln 2 + (1 + 1)/8 - 0.5
        let kl = DiagGaussian::kl(&[0.0], &[1.0], &[1.0], &[2.0]);
        assert!((kl - (std::f32::consts::LN_2 + 0.25 - 0.5)).abs() < 1e-6);
        assert_eq!(
            DiagGaussian::kl(&[0.3, -1.0], &[0.7, 1.1], &[0.3, -1.0], &[0.7, 1.1]),
            0.0
        );
    }

    #[test]
    fn correlated_noise_keeps_unit_variance_and_has_the_asked_lag_one_correlation() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (mut eps, mut out) = ([0.0f32], [0.0f32]);
        let n = 200_000;
        let (mut prev, mut sum_sq, mut sum_lag) = (0.0f64, 0.0f64, 0.0f64);
        for _ in 0..n {
            DiagGaussian::sample_correlated(&mut rng, &[0.0], &[1.0], 0.9, &mut eps, &mut out);
            let x = out[0] as f64;
            sum_sq += x * x;
            sum_lag += x * prev;
            prev = x;
        }
        let var = sum_sq / n as f64;
        let rho = sum_lag / sum_sq;
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
        assert!((rho - 0.9).abs() < 0.01, "lag-1 correlation {rho}");
    }
}
