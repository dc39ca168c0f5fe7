//! Closed-form critic readout: regularized least squares on frozen features.
//!
//! Solves `(G / S + c I') w = Phi^T R / S` with `Phi = [features, 1]`,
//! `G = Phi^T Phi` and `I'` the identity without the bias entry (the bias is
//! not shrunk). The shrinkage `c` is either `lambda m`, `m` the mean diagonal
//! of `G / S` (scale-free, [`RidgeScale::Relative`]), or `lambda / S`, which
//! is `lambda` added to the diagonal of `G` itself ([`RidgeScale::Absolute`],
//! the RANDPOL authors' fit). With `standardize`, the targets are z-scored
//! (unbiased std, floored at 1e-6) before the solve and the solution mapped
//! back (`w std`, `b std + mean`). The Gram matrix goes through the GEMM; the
//! solve is a Cholesky factorization from faer, in f64 (the authors solve in
//! f32).

use crate::comm::{Communicator, SingleProcess};
use crate::config::RidgeScale;

use crate::linalg::{Op, matmul};
use faer::linalg::solvers::{Llt, Solve};

/// `Phi^T Phi / S` for `Phi = [phi, 1]`: an `(f + 1) x (f + 1)` matrix whose
/// last row and column are the feature means.
pub fn feature_second_moment(phi: &[f32], s: usize, f: usize) -> faer::Mat<f64> {
    feature_second_moment_across(phi, s, f, &SingleProcess)
}

/// [`feature_second_moment`] of the union of every rank's `s` rows: the
/// Gram matrices, column sums and row counts are summed across ranks.
pub fn feature_second_moment_across(
    phi: &[f32],
    s: usize,
    f: usize,
    comm: &dyn Communicator,
) -> faer::Mat<f64> {
    let mut gram = vec![0.0f32; f * f];
    matmul(&mut gram, phi, Op::T, phi, Op::N, f, s, f, false);
    let mut col_sums = vec![0.0f32; f];
    crate::nn::column_sums_into(phi, s, f, &mut col_sums);
    let n = f + 1;
    let mut a = faer::Mat::<f64>::zeros(n, n);
    if comm.size() == 1 {
        let inv_s = 1.0 / s.max(1) as f64;
        for i in 0..f {
            for j in 0..f {
                a[(i, j)] = gram[i * f + j] as f64 * inv_s;
            }
            a[(i, f)] = col_sums[i] as f64 * inv_s;
            a[(f, i)] = col_sums[i] as f64 * inv_s;
        }
        a[(f, f)] = 1.0;
        return a;
    }
    // One reduction: the Gram matrix's upper triangle (it is symmetric, so
    // half the bytes), the column sums, the row count.
    let tri = f * (f + 1) / 2;
    let mut sums = Vec::with_capacity(tri + f + 1);
    for i in 0..f {
        sums.extend(gram[i * f + i..(i + 1) * f].iter().map(|&x| x as f64));
    }
    sums.extend(col_sums.iter().map(|&x| x as f64));
    sums.push(s as f64);
    comm.sum_f64(&mut sums);
    let inv_s = 1.0 / sums[tri + f].max(1.0);
    let mut k = 0;
    for i in 0..f {
        for j in i..f {
            let x = sums[k] * inv_s;
            a[(i, j)] = x;
            a[(j, i)] = x;
            k += 1;
        }
        a[(i, f)] = sums[tri + i] * inv_s;
        a[(f, i)] = sums[tri + i] * inv_s;
    }
    a[(f, f)] = 1.0;
    a
}

/// Adds `lambda` times the mean feature diagonal to the feature diagonal (not
/// to the bias entry) and factorizes. `what` names the caller and `knob` the
/// config key to raise, for the error message.
pub fn damped_cholesky(
    a: faer::Mat<f64>,
    lambda: f64,
    what: &str,
    knob: &str,
) -> Result<Llt<f64>, String> {
    let f = a.nrows() - 1;
    let mean_diag = (0..f).map(|i| a[(i, i)]).sum::<f64>() / f.max(1) as f64;
    shrunk_cholesky(a, lambda * mean_diag.max(1e-12), what, knob)
}

/// Adds `shrink` to the feature diagonal (not to the bias entry) and factorizes.
pub fn shrunk_cholesky(
    mut a: faer::Mat<f64>,
    shrink: f64,
    what: &str,
    knob: &str,
) -> Result<Llt<f64>, String> {
    let f = a.nrows() - 1;
    for i in 0..f {
        a[(i, i)] += shrink;
    }
    a.llt(faer::Side::Lower).map_err(|e| {
        format!(
            "{what}: the regularized feature second-moment matrix is not positive definite ({e:?}); raise {knob}"
        )
    })
}

/// How a ridge readout is fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RidgeOptions {
    pub lambda: f64,
    pub scale: RidgeScale,
    pub standardize: bool,
}

/// Returns `f + 1` coefficients: the `f` feature weights, then the bias
/// (relative `lambda`, raw targets).
pub fn ridge_readout(
    phi: &[f32],
    targets: &[f32],
    s: usize,
    f: usize,
    lambda: f64,
) -> Result<Vec<f32>, String> {
    ridge_readout_with(
        phi,
        targets,
        s,
        f,
        &RidgeOptions {
            lambda,
            scale: RidgeScale::Relative,
            standardize: false,
        },
    )
}

/// [`ridge_readout`] under explicit options.
pub fn ridge_readout_with(
    phi: &[f32],
    targets: &[f32],
    s: usize,
    f: usize,
    opts: &RidgeOptions,
) -> Result<Vec<f32>, String> {
    ridge_readout_across(phi, targets, s, f, opts, &SingleProcess)
}

/// [`ridge_readout_with`] fit to the union of every rank's rows: the target
/// moments and the normal equations are summed across ranks, so every rank
/// solves the same system and gets the same readout.
pub fn ridge_readout_across(
    phi: &[f32],
    targets: &[f32],
    s: usize,
    f: usize,
    opts: &RidgeOptions,
    comm: &dyn Communicator,
) -> Result<Vec<f32>, String> {
    let mut count = [s as f64];
    comm.sum_f64(&mut count);
    let total = count[0];
    if total == 0.0 {
        return Err("ridge critic fit: empty rollout".into());
    }
    let (mean, std) = if opts.standardize {
        let mut m = [targets[..s].iter().map(|&t| t as f64).sum::<f64>()];
        comm.sum_f64(&mut m);
        let mean = m[0] / total;
        let mut ss = [targets[..s]
            .iter()
            .map(|&t| (t as f64 - mean).powi(2))
            .sum::<f64>()];
        comm.sum_f64(&mut ss);
        let std = (ss[0] / (total.max(2.0) - 1.0)).sqrt().max(1e-6);
        (mean, std)
    } else {
        (0.0, 1.0)
    };
    let scaled: Vec<f32>;
    let targets = if opts.standardize {
        scaled = targets[..s]
            .iter()
            .map(|&t| ((t as f64 - mean) / std) as f32)
            .collect();
        &scaled[..]
    } else {
        &targets[..s]
    };
    let a = feature_second_moment_across(phi, s, f, comm);
    let mut rhs = vec![0.0f32; f];
    matmul(&mut rhs, phi, Op::T, targets, Op::N, f, s, 1, false);
    let target_sum: f64 = targets.iter().map(|&t| t as f64).sum();
    let mut b_sums: Vec<f64> = rhs.iter().map(|&x| x as f64).collect();
    b_sums.push(target_sum);
    comm.sum_f64(&mut b_sums);
    let n = f + 1;
    let inv_s = 1.0 / total;
    let (what, knob) = ("ridge critic fit", "algorithm.ridge_lambda");
    let mut b = faer::Mat::<f64>::zeros(n, 1);
    for i in 0..f {
        b[(i, 0)] = b_sums[i] * inv_s;
    }
    b[(f, 0)] = b_sums[f] * inv_s;
    let w = match opts.scale {
        RidgeScale::Relative => damped_cholesky(a, opts.lambda, what, knob)?.solve(&b),
        RidgeScale::Absolute => {
            // An absolute lambda is tiny next to the Gram matrix, which is
            // accumulated in f32: on features of a low-dimensional input it
            // can come out a rounding error short of positive definite.
            // Then solve it by LU, as the authors' `torch.linalg.solve` does.
            let shrink = opts.lambda * inv_s;
            match shrunk_cholesky(a.clone(), shrink, what, knob) {
                Ok(llt) => llt.solve(&b),
                Err(_) => {
                    let mut a = a;
                    for i in 0..f {
                        a[(i, i)] += shrink;
                    }
                    a.partial_piv_lu().solve(&b)
                }
            }
        }
    };
    let out: Vec<f32> = (0..n)
        .map(|i| {
            let x = w[(i, 0)] * std;
            (if i == f { x + mean } else { x }) as f32
        })
        .collect();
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

    /// One feature, four samples, by hand. phi = [0, 1, 2, 3], targets
    /// [1, 3, 2, 6]: mean 3, unbiased std sqrt(14/3). With X = [phi, 1],
    /// X^T X = [[14, 6], [6, 4]] and the z-scored targets' X^T y~ =
    /// [7 / std, 0]. Absolute lambda = 2 on the feature entry only:
    /// [[16, 6], [6, 4]] beta = [7 / std, 0] gives beta_w = 1 / std,
    /// i.e. w = 1 after mapping back and b = -1.5 + 3 = 1.5. Relative
    /// lambda (2 / 4) / (14 / 4) = 1 / 7 is the same shrinkage on the raw
    /// targets.
    #[test]
    fn absolute_and_relative_ridge_with_z_scored_targets_match_a_hand_solve() {
        let phi = [0.0f32, 1.0, 2.0, 3.0];
        let t = [1.0f32, 3.0, 2.0, 6.0];
        let abs = ridge_readout_with(
            &phi,
            &t,
            4,
            1,
            &RidgeOptions {
                lambda: 2.0,
                scale: RidgeScale::Absolute,
                standardize: true,
            },
        )
        .unwrap();
        assert!(
            (abs[0] - 1.0).abs() < 1e-5 && (abs[1] - 1.5).abs() < 1e-5,
            "{abs:?}"
        );
        // Raw targets, the same shrinkage: (X^T X + 2 I') beta = X^T t = [25, 12]:
        // [[16, 6], [6, 4]] beta = [25, 12] -> beta_w = (100 - 72) / 28 = 1, b = 1.5.
        let rel = ridge_readout(&phi, &t, 4, 1, 1.0 / 7.0).unwrap();
        assert!(
            (rel[0] - 1.0).abs() < 1e-5 && (rel[1] - 1.5).abs() < 1e-5,
            "{rel:?}"
        );
        // Without shrinkage it is least squares: slope 1.4, intercept 0.9.
        let ols = ridge_readout(&phi, &t, 4, 1, 0.0).unwrap();
        assert!(
            (ols[0] - 1.4).abs() < 1e-5 && (ols[1] - 0.9).abs() < 1e-5,
            "{ols:?}"
        );
    }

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
