//! Closed-form critic readout: regularized least squares on frozen features.
//!
//! Solves `(G / S + lambda m I') w = Phi^T R / S` with `Phi = [features, 1]`,
//! `G = Phi^T Phi`, `m` the mean diagonal of `G / S` (so `lambda` is
//! scale-free), and `I'` the identity without the bias entry (the bias is not
//! shrunk). The Gram matrix goes through the GEMM; the solve is a Cholesky
//! factorization from faer.

use crate::linalg::{Op, matmul};
use faer::linalg::solvers::{Llt, Solve};

/// `Phi^T Phi / S` for `Phi = [phi, 1]`: an `(f + 1) x (f + 1)` matrix whose
/// last row and column are the feature means.
pub fn feature_second_moment(phi: &[f32], s: usize, f: usize) -> faer::Mat<f64> {
    let mut gram = vec![0.0f32; f * f];
    matmul(&mut gram, phi, Op::T, phi, Op::N, f, s, f, false);
    let mut col_sums = vec![0.0f32; f];
    crate::nn::column_sums_into(phi, s, f, &mut col_sums);
    let n = f + 1;
    let inv_s = 1.0 / s.max(1) as f64;
    let mut a = faer::Mat::<f64>::zeros(n, n);
    for i in 0..f {
        for j in 0..f {
            a[(i, j)] = gram[i * f + j] as f64 * inv_s;
        }
        a[(i, f)] = col_sums[i] as f64 * inv_s;
        a[(f, i)] = col_sums[i] as f64 * inv_s;
    }
    a[(f, f)] = 1.0;
    a
}

/// Adds `lambda` times the mean feature diagonal to the feature diagonal (not
/// to the bias entry) and factorizes. `what` names the caller and `knob` the
/// config key to raise, for the error message.
pub fn damped_cholesky(
    mut a: faer::Mat<f64>,
    lambda: f64,
    what: &str,
    knob: &str,
) -> Result<Llt<f64>, String> {
    let f = a.nrows() - 1;
    let mean_diag = (0..f).map(|i| a[(i, i)]).sum::<f64>() / f.max(1) as f64;
    let shrink = lambda * mean_diag.max(1e-12);
    for i in 0..f {
        a[(i, i)] += shrink;
    }
    a.llt(faer::Side::Lower).map_err(|e| {
        format!(
            "{what}: the regularized feature second-moment matrix is not positive definite ({e:?}); raise {knob}"
        )
    })
}

/// Returns `f + 1` coefficients: the `f` feature weights, then the bias.
pub fn ridge_readout(
    phi: &[f32],
    targets: &[f32],
    s: usize,
    f: usize,
    lambda: f64,
) -> Result<Vec<f32>, String> {
    if s == 0 {
        return Err("ridge critic fit: empty rollout".into());
    }
    let a = feature_second_moment(phi, s, f);
    let mut rhs = vec![0.0f32; f];
    matmul(&mut rhs, phi, Op::T, targets, Op::N, f, s, 1, false);
    let target_sum: f64 = targets.iter().map(|&t| t as f64).sum();
    let n = f + 1;
    let inv_s = 1.0 / s as f64;
    let llt = damped_cholesky(a, lambda, "ridge critic fit", "algorithm.ridge_lambda")?;
    let mut b = faer::Mat::<f64>::zeros(n, 1);
    for i in 0..f {
        b[(i, 0)] = rhs[i] as f64 * inv_s;
    }
    b[(f, 0)] = target_sum * inv_s;
    let w = llt.solve(&b);
    let out: Vec<f32> = (0..n).map(|i| w[(i, 0)] as f32).collect();
    if out.iter().any(|x| !x.is_finite()) {
        return Err(
            "ridge critic fit produced non-finite weights; raise algorithm.ridge_lambda".into(),
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_an_exact_linear_target() {
        // targets = 2 x0 - x1 + 0.5, noise-free: tiny lambda gives the weights back.
        let s = 200;
        let f = 2;
        let phi: Vec<f32> = (0..s * f)
            .map(|i| ((i * 17 % 29) as f32 - 14.0) * 0.1)
            .collect();
        let t: Vec<f32> = (0..s)
            .map(|r| 2.0 * phi[r * 2] - phi[r * 2 + 1] + 0.5)
            .collect();
        let w = ridge_readout(&phi, &t, s, f, 1e-9).unwrap();
        assert!(
            (w[0] - 2.0).abs() < 1e-3 && (w[1] + 1.0).abs() < 1e-3 && (w[2] - 0.5).abs() < 1e-3,
            "{w:?}"
        );
    }
}
