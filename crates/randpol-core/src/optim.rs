//! Adam (PyTorch's update, eps 1e-8) and gradient-norm clipping.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Adam {
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    /// First and second moments, one per parameter of the flat buffer.
    pub m: Vec<f32>,
    pub v: Vec<f32>,
    /// Steps taken.
    pub t: u64,
}

impl Adam {
    pub fn new(num_params: usize) -> Self {
        Self {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            m: vec![0.0; num_params],
            v: vec![0.0; num_params],
            t: 0,
        }
    }

    /// One step over `params[range]` with `grads[range]`.
    ///
    /// Matches `torch.optim.Adam` (non-fused): `p -= lr / bc1 * m / (sqrt(v) / sqrt(bc2) + eps)`.
    pub fn step(
        &mut self,
        params: &mut [f32],
        grads: &[f32],
        lr: f64,
        range: std::ops::Range<usize>,
    ) {
        self.t += 1;
        let t = self.t as i32;
        let bc1 = 1.0 - self.beta1.powi(t);
        let bc2 = 1.0 - self.beta2.powi(t);
        let step_size = (lr / bc1) as f32;
        let bc2_sqrt = bc2.sqrt() as f32;
        let (b1, b2, eps) = (self.beta1 as f32, self.beta2 as f32, self.eps as f32);
        for i in range {
            let g = grads[i];
            let m = b1 * self.m[i] + (1.0 - b1) * g;
            let v = b2 * self.v[i] + (1.0 - b2) * g * g;
            self.m[i] = m;
            self.v[i] = v;
            params[i] -= step_size * m / (v.sqrt() / bc2_sqrt + eps);
        }
    }
}

/// Scales `grads` so their joint L2 norm is at most `max_norm`, as
/// `torch.nn.utils.clip_grad_norm_` does (coefficient `max_norm / (norm + 1e-6)`,
/// applied only when below 1). Returns the norm before clipping.
pub fn clip_grad_norm(grads: &mut [f32], max_norm: f64) -> f64 {
    let norm = grads
        .iter()
        .map(|&g| (g as f64) * (g as f64))
        .sum::<f64>()
        .sqrt();
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        let c = coef as f32;
        for g in grads.iter_mut() {
            *g *= c;
        }
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adam_first_step_moves_each_parameter_by_lr() {
        // After one step m_hat = g and v_hat = g^2, so the move is lr * g / (|g| + eps).
        let mut adam = Adam::new(3);
        let mut p = vec![1.0f32, 2.0, 3.0];
        adam.step(&mut p, &[0.5, -2.0, 0.0], 0.1, 0..3);
        assert!((p[0] - 0.9).abs() < 1e-6);
        assert!((p[1] - 2.1).abs() < 1e-6);
        assert_eq!(p[2], 3.0);
    }

    #[test]
    fn adam_second_step_matches_hand_computation() {
        let mut adam = Adam::new(1);
        let mut p = vec![0.0f32];
        adam.step(&mut p, &[1.0], 0.01, 0..1);
        adam.step(&mut p, &[3.0], 0.01, 0..1);
        // m = 0.9*0.1 + 0.1*3 = 0.39, v = 0.999*0.001 + 0.001*9 = 0.009999
        let m = 0.39f64;
        let v: f64 = 0.999 * 0.001 + 0.001 * 9.0;
        let bc1 = 1.0 - 0.81;
        let bc2: f64 = 1.0 - 0.999f64 * 0.999;
        let second = 0.01 / bc1 * m / (v.sqrt() / bc2.sqrt() + 1e-8);
        let want = -0.01 - second;
        assert!((p[0] as f64 - want).abs() < 1e-6, "{} vs {want}", p[0]);
    }

    #[test]
    fn clip_grad_norm_scales_only_above_the_limit() {
        let mut g = vec![3.0f32, 4.0];
        let n = clip_grad_norm(&mut g, 1.0);
        assert!((n - 5.0).abs() < 1e-9);
        assert!((g[0] - 0.6).abs() < 1e-5 && (g[1] - 0.8).abs() < 1e-5);
        let mut g = vec![0.3f32, 0.4];
        clip_grad_norm(&mut g, 1.0);
        assert_eq!(g, vec![0.3, 0.4]);
    }
}
