//! Diagnostic: how well can a linear readout on frozen random features fit
//! the value targets of a walking policy, next to a trained MLP critic?
//!
//! Loads a checkpoint trained with `model.randpol_critic = "mlp"`, collects
//! rollouts with its stochastic policy exactly as training does (no update,
//! so policy and critic stay fixed), computes the GAE returns the update
//! would regress on, and fits ridge readouts on random-feature maps of the
//! stored (normalized) critic observations: RANDPOL's ELU networks at
//! several widths and init scales, and random Fourier features
//! cos(w x + b), w ~ N(0, I / bandwidth^2), b ~ U(0, 2 pi). Every fourth env
//! is held out. The table gives, on the held-out envs, the R^2 of the
//! returns and the advantage error: the variance of the difference between
//! a construction's values and the MLP critic's, over the variance of the
//! MLP critic's advantages (returns minus its values). Near or above 1, a
//! critic's advantages are mostly its own error.
//!
//! `cargo run --release --example critic_probe -- CHECKPOINT [ITERATIONS]`

use anyhow::{Context, Result, bail};
use rand::Rng;
use rand_distr::StandardNormal;
use randpol::config::TrainConfig;
use randpol_core::algo::ridge::ridge_readout;
use randpol_core::checkpoint;
use randpol_core::config::RandpolCritic;
use randpol_core::nn::{Activation, Mlp, MlpWorkspace};
use randpol_core::params::ParamLayout;
use randpol_core::rng::{Stream, stream};
use randpol_core::runner::OnPolicyRunner;
use std::path::PathBuf;

/// Rows per forward pass of a feature map.
const CHUNK: usize = 4096;

/// A frozen ELU network of `widths` over `in_dim` inputs, drawn at `scale`.
fn feature_map(in_dim: usize, widths: &[usize], scale: f32, seed: u64) -> (Mlp, Vec<f32>) {
    let mut layout = ParamLayout::default();
    let mut dims = vec![in_dim];
    dims.extend(widths);
    let net = Mlp::register(&mut layout, "f", &dims, Activation::Elu, true);
    let mut w = vec![0.0f32; layout.total];
    net.init_uniform_fan_in(&mut stream(seed, Stream::FrozenFeatures), &mut w, scale);
    (net, w)
}

fn features(net: &Mlp, w: &[f32], x: &[f32], n: usize, in_dim: usize) -> Vec<f32> {
    let f = net.out_dim();
    let mut ws: MlpWorkspace = net.workspace(CHUNK);
    let mut out = Vec::with_capacity(n * f);
    for lo in (0..n).step_by(CHUNK) {
        let rows = (n - lo).min(CHUNK);
        net.forward(w, &x[lo * in_dim..(lo + rows) * in_dim], rows, &mut ws);
        out.extend_from_slice(&ws.outs.last().unwrap()[..rows * f]);
    }
    out
}

/// `cos(x W^T + b)` with `W` Gaussian of std `1 / bandwidth`, `b` uniform.
fn fourier_features(x: &[f32], n: usize, in_dim: usize, f: usize, bandwidth: f64) -> Vec<f32> {
    let mut rng = stream(2, Stream::FrozenFeatures);
    let w: Vec<f32> = (0..f * in_dim)
        .map(|_| (rng.sample::<f64, _>(StandardNormal) / bandwidth) as f32)
        .collect();
    let b: Vec<f32> = (0..f)
        .map(|_| rng.random_range(0.0..std::f32::consts::TAU))
        .collect();
    let mut out = vec![0.0f32; n * f];
    randpol_core::linalg::matmul(
        &mut out,
        x,
        randpol_core::linalg::Op::N,
        &w,
        randpol_core::linalg::Op::T,
        n,
        in_dim,
        f,
        false,
    );
    for row in out.chunks_exact_mut(f) {
        for (o, bb) in row.iter_mut().zip(&b) {
            *o = (*o + bb).cos();
        }
    }
    out
}

fn variance(x: impl Iterator<Item = f64> + Clone) -> f64 {
    let n = x.clone().count() as f64;
    let mean = x.clone().sum::<f64>() / n;
    x.map(|v| (v - mean).powi(2)).sum::<f64>() / n
}

fn r2(pred: &[f64], y: &[f64]) -> f64 {
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let ss_res: f64 = pred.iter().zip(y).map(|(p, t)| (t - p).powi(2)).sum();
    let ss_tot: f64 = y.iter().map(|t| (t - mean).powi(2)).sum();
    1.0 - ss_res / ss_tot
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let ckpt = PathBuf::from(
        args.get(1)
            .context("usage: critic_probe CHECKPOINT [ITERATIONS]")?,
    );
    let iterations: usize = args.get(2).map_or(Ok(4), |s| s.parse())?;
    let cfg = TrainConfig::from_toml(&checkpoint::read_config(&ckpt)?, "checkpoint config", &[])?;
    if cfg.model.randpol_critic != RandpolCritic::Mlp {
        bail!(
            "the probe compares against a trained critic: give a model.randpol_critic = \"mlp\" checkpoint"
        );
    }
    let mut runner = OnPolicyRunner::new(
        cfg.algorithm.clone(),
        cfg.model.clone(),
        cfg.runner.clone(),
        cfg.task.build()?,
    )
    .map_err(|e| anyhow::anyhow!(e))?;
    checkpoint::load(&ckpt, &mut runner)?;
    runner.restore_observations();
    let n_envs = runner.env.spec().num_envs;
    let cd = runner.storage.critic_obs_dim;
    let (mut x, mut y, mut v, mut env_of) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for _ in 0..iterations {
        runner.collect().map_err(|e| anyhow::anyhow!(e))?;
        runner.compute_returns();
        let st = &runner.storage;
        let s = st.num_samples();
        x.extend_from_slice(&st.critic_obs[..s * cd]);
        y.extend(st.returns[..s].iter().map(|&r| r as f64));
        v.extend(st.values[..s].iter().map(|&r| r as f64));
        // Rows are step-major: env = row % envs.
        env_of.extend((0..s).map(|r| r % n_envs));
    }
    let s = y.len();
    let train: Vec<usize> = (0..s).filter(|&r| env_of[r] % 4 != 0).collect();
    let test: Vec<usize> = (0..s).filter(|&r| env_of[r] % 4 == 0).collect();
    let y_test: Vec<f64> = test.iter().map(|&r| y[r]).collect();
    let v_test: Vec<f64> = test.iter().map(|&r| v[r]).collect();
    println!(
        "{s} samples ({} train, {} held out) from {iterations} rollouts of {}",
        train.len(),
        test.len(),
        ckpt.display()
    );
    let adv_var = variance(y_test.iter().zip(&v_test).map(|(y, v)| y - v));
    let report = |name: &str, pred: &[f64]| {
        let err = variance(pred.iter().zip(&v_test).map(|(p, v)| p - v));
        println!(
            "| {name} | {:.3} | {:.2} |",
            r2(pred, &y_test),
            err / adv_var
        );
    };
    println!("| critic | held-out R^2 of the returns | advantage error |");
    println!("|---|---|---|");
    report("the trained MLP critic's values", &v_test);

    let mut fits: Vec<(String, Vec<f32>, usize)> = Vec::new();
    let constructions: Vec<(Vec<usize>, f32)> = vec![
        (vec![500, 400], 1.0),
        (vec![500, 400], 3.0),
        (vec![500, 2000], 1.0),
        (vec![2000], 3.0),
    ];
    for (widths, scale) in constructions {
        let (net, w) = feature_map(cd, &widths, scale, 1);
        let name = format!(
            "random ELU features {cd}-{}, init scale {scale}, ridge",
            widths
                .iter()
                .map(|w| w.to_string())
                .collect::<Vec<_>>()
                .join("-")
        );
        fits.push((name, features(&net, &w, &x, s, cd), net.out_dim()));
    }
    // The paper's features plus every product of two of the first 12 critic
    // inputs (base linear and angular velocity, gravity, command): the
    // tracking rewards are quadratic in these.
    {
        let (net, w) = feature_map(cd, &[500, 400], 1.0, 1);
        let base = features(&net, &w, &x, s, cd);
        let q = 12;
        let pairs: Vec<(usize, usize)> = (0..q).flat_map(|i| (i..q).map(move |j| (i, j))).collect();
        let f = 400 + pairs.len();
        let mut phi = Vec::with_capacity(s * f);
        for r in 0..s {
            phi.extend_from_slice(&base[r * 400..(r + 1) * 400]);
            let xr = &x[r * cd..r * cd + q];
            phi.extend(pairs.iter().map(|&(i, j)| xr[i] * xr[j]));
        }
        fits.push((
            format!(
                "the paper's 60-500-400 features plus the {} products of the first {q} inputs",
                pairs.len()
            ),
            phi,
            f,
        ));
    }
    for bw in [2.0, 4.0, 8.0] {
        fits.push((
            format!("random Fourier features, 2000, bandwidth {bw}, ridge"),
            fourier_features(&x, s, cd, 2000, bw),
            2000,
        ));
    }
    for (name, phi, f) in fits {
        let phi_train: Vec<f32> = train
            .iter()
            .flat_map(|&r| phi[r * f..(r + 1) * f].iter().copied())
            .collect();
        let y_train: Vec<f32> = train.iter().map(|&r| y[r] as f32).collect();
        let sol = ridge_readout(&phi_train, &y_train, train.len(), f, 1e-3)
            .map_err(|e| anyhow::anyhow!(e))?;
        let pred: Vec<f64> = test
            .iter()
            .map(|&r| {
                sol[f] as f64
                    + phi[r * f..(r + 1) * f]
                        .iter()
                        .zip(&sol[..f])
                        .map(|(a, b)| *a as f64 * *b as f64)
                        .sum::<f64>()
            })
            .collect();
        report(&name, &pred);
    }
    Ok(())
}
