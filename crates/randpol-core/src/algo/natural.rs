//! A natural-gradient step for RANDPOL's actor readout (`actor_step = "natural"`).
//!
//! Why: the frozen features are strongly correlated. At the default init
//! range about 96% of their variance is a linear function of the 45 inputs
//! and their second-moment matrix has a condition number in the hundreds, so
//! a plain or Adam step (Adam scales each coordinate, not each direction)
//! moves the readout almost only along a few dominant directions and barely
//! along the ones that carry the features' nonlinearity. For a Gaussian
//! policy whose mean is linear in fixed features the Fisher information of
//! output j's readout is exactly `E[phi phi^T] / std_j^2` (with `phi` extended
//! by a constant 1 for the bias), so the natural gradient is one small solve:
//! `std_j^2 (E[phi phi^T] + damping)^-1 g_j`, the step Kakade (2001) and
//! Rajeswaran et al. (2017) use for linear and random-feature policies. The
//! matrix is estimated once per update from the features kept during
//! collection. The step size follows the KL-adaptive rule (see `update.rs`),
//! and no single step may move the policy by more than the target KL under
//! the quadratic model `KL = alpha^2 / 2 g . F^-1 g`: without that cap the
//! adaptive rule alone let one step jump to a KL of 1.4 and wreck a policy
//! (measured on the flat Go2 task, iteration 117 of a 1024-env run).

use super::ridge::{damped_cholesky, feature_second_moment_across};
use crate::comm::{Communicator, SingleProcess};
use faer::linalg::solvers::{Llt, Solve};

#[derive(Default)]
pub struct NaturalPreconditioner {
    llt: Option<Llt<f64>>,
    rhs: Option<faer::Mat<f64>>,
}

impl NaturalPreconditioner {
    /// Estimates and factorizes `E[phi phi^T]` over `s` kept feature rows.
    pub fn prepare(&mut self, phi: &[f32], s: usize, f: usize, damping: f64) -> Result<(), String> {
        self.prepare_across(phi, s, f, damping, &SingleProcess)
    }

    /// [`prepare`](Self::prepare) on the union of every rank's rows.
    pub fn prepare_across(
        &mut self,
        phi: &[f32],
        s: usize,
        f: usize,
        damping: f64,
        comm: &dyn Communicator,
    ) -> Result<(), String> {
        let mut count = [s as f64];
        comm.sum_f64(&mut count);
        if count[0] == 0.0 {
            return Err("natural actor step: empty rollout".into());
        }
        let a = feature_second_moment_across(&phi[..s * f], s, f, comm);
        self.llt = Some(damped_cholesky(
            a,
            damping,
            "natural actor step",
            "algorithm.natural_damping",
        )?);
        Ok(())
    }

    /// Replaces each output's gradient `[grad_w[j, :], grad_b[j]]` by
    /// `std_j^2 (E[phi phi^T] + damping)^-1` times it. Returns `g . F^-1 g`:
    /// a step of `alpha` times the natural gradient changes the policy by a
    /// KL of about `alpha^2 / 2` times this.
    pub fn apply(&mut self, grad_w: &mut [f32], grad_b: &mut [f32], std: &[f32]) -> f64 {
        let llt = self
            .llt
            .as_ref()
            .expect("NaturalPreconditioner::prepare runs before apply");
        let a = grad_b.len();
        let f = grad_w.len() / a;
        let rhs = self
            .rhs
            .get_or_insert_with(|| faer::Mat::<f64>::zeros(f + 1, a));
        for j in 0..a {
            for i in 0..f {
                rhs[(i, j)] = grad_w[j * f + i] as f64;
            }
            rhs[(f, j)] = grad_b[j] as f64;
        }
        llt.solve_in_place(rhs.as_mut());
        let mut quad = 0.0;
        for j in 0..a {
            let var = (std[j] as f64).powi(2);
            for i in 0..f {
                let nat = var * rhs[(i, j)];
                quad += grad_w[j * f + i] as f64 * nat;
                grad_w[j * f + i] = nat as f32;
            }
            let nat = var * rhs[(f, j)];
            quad += grad_b[j] as f64 * nat;
            grad_b[j] = nat as f32;
        }
        quad
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_with_the_feature_second_moment_times_the_variance() {
        // One feature taking 1 and 3: E[[phi,1][phi,1]^T] = [[5, 2], [2, 1]],
        // whose inverse is [[1, -2], [-2, 5]] (determinant 1).
        let phi = [1.0f32, 3.0];
        let mut p = NaturalPreconditioner::default();
        p.prepare(&phi, 2, 1, 0.0).unwrap();
        // Two outputs with gradients [1, 0] and [0, 1], std 2 and 0.5.
        let mut gw = [1.0f32, 0.0];
        let mut gb = [0.0f32, 1.0];
        let quad = p.apply(&mut gw, &mut gb, &[2.0, 0.5]);
        // g . F^-1 g = 1 * 4 + 1 * 1.25.
        assert!((quad - 5.25).abs() < 1e-9, "{quad}");
        let close = |x: f32, y: f32| (x - y).abs() < 1e-5;
        assert!(close(gw[0], 4.0) && close(gb[0], -8.0), "{gw:?} {gb:?}");
        assert!(close(gw[1], -0.5) && close(gb[1], 1.25), "{gw:?} {gb:?}");
    }

    #[test]
    fn damping_shrinks_only_the_feature_entries() {
        // Features 1 and -1: second moment [[1, 0], [0, 1]]; damping 1 adds
        // 1 x mean feature diagonal (1) to the feature entry only.
        let phi = [1.0f32, -1.0];
        let mut p = NaturalPreconditioner::default();
        p.prepare(&phi, 2, 1, 1.0).unwrap();
        let mut gw = [1.0f32];
        let mut gb = [1.0f32];
        p.apply(&mut gw, &mut gb, &[1.0]);
        assert!((gw[0] - 0.5).abs() < 1e-6 && (gb[0] - 1.0).abs() < 1e-6);
    }
}
