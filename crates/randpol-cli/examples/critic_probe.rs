//! Diagnostic: how well can a linear readout on frozen random features fit
//! the value targets of a walking policy, next to a trained MLP critic?
//!
//! Loads a checkpoint trained with `model.randpol_critic = "mlp"`, collects
//! rollouts with its stochastic policy exactly as training does (no update,
//! so policy and critic stay fixed), computes the GAE returns the update
//! would regress on, and fits ridge readouts on random-feature maps of the
//! stored (normalized) critic observations: RANDPOL's ELU networks at
//! several widths and init scales, the RANDPOL authors' construction (a
//! linear 400 layer on 500 ELU units, sqrt(3) init, zero biases), sparse
//! random ELU units (each reading a
//! few inputs), and random Fourier features cos(w x + b),
//! w ~ N(0, I / bandwidth^2), b ~ U(0, 2 pi). Every fourth env is held out.
//! The table gives, on the held-out envs, the R^2 of the returns and the
//! advantage error: the variance of the difference between a
//! construction's values and the MLP critic's, over the variance of the MLP
//! critic's advantages (returns minus its values). Near or above 1, a
//! critic's advantages are mostly its own error.
//!
//! A second table asks what a plain policy-gradient step would do with each
//! critic's advantages: the gradient of the actor readout, `sum_i A_i
//! (a_i - mu_i) / sigma^2 phi_i^T` (normalized advantages, the actor's frozen
//! features `phi` plus a bias), summed over the rollouts on the even envs and
//! on the odd envs separately. Its entries are the cosine between a
//! critic's gradient on one half and the MLP critic's (at lambda 0.95, and
//! at lambda 1) on the other, averaged over both pairings, and the cosine
//! between a critic's own halves. The halves share no samples, so the MLP
//! critic's own entry is what sampling noise leaves of a good estimator's
//! agreement; a critic far below it points the actor elsewhere. Two
//! approximations: the critics were fitted on three quarters of the envs,
//! so part of each half is in-sample; and time-outs keep the MLP critic's
//! `gamma V(s_t)` in their stored reward (the storage holds no truncation
//! flags), so no estimator here is entirely free of the MLP critic's values.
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
use randpol_core::storage::RolloutStorage;
use std::path::PathBuf;

/// Rows per forward pass of a feature map.
const CHUNK: usize = 4096;

/// A frozen ELU network of `widths` over `in_dim` inputs, drawn at `scale`.
fn feature_map(in_dim: usize, widths: &[usize], scale: f32, seed: u64) -> (Mlp, Vec<f32>) {
    feature_map_with(in_dim, widths, scale, seed, true, false)
}

/// The same with the choices of the RANDPOL authors' construction: whether
/// the last layer is activated and whether the biases are zero.
fn feature_map_with(
    in_dim: usize,
    widths: &[usize],
    scale: f32,
    seed: u64,
    activate_output: bool,
    zero_biases: bool,
) -> (Mlp, Vec<f32>) {
    let mut layout = ParamLayout::default();
    let mut dims = vec![in_dim];
    dims.extend(widths);
    let net = Mlp::register(&mut layout, "f", &dims, Activation::Elu, activate_output);
    let mut w = vec![0.0f32; layout.total];
    net.init_uniform_fan_in(&mut stream(seed, Stream::FrozenFeatures), &mut w, scale);
    if zero_biases {
        net.zero_biases(&mut w);
    }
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

/// One ELU layer of units, each reading `k` inputs drawn at random:
/// `elu(sum_j w_j x_j + b)`, `w ~ N(0, 1)`, `b ~ U(-2, 2)`. A dense random
/// unit sees any one direction of a 60-dim input at weight ~ 1/sqrt(60);
/// a sparse one resolves functions of a few inputs (the tracking errors).
struct SparseUnits {
    in_dim: usize,
    units: Vec<(Vec<(usize, f32)>, f32)>,
}

impl SparseUnits {
    /// Draws `f` units over the inputs that vary in `x` (`n` rows): a
    /// constant input (an unused observation slot) would give constant units.
    fn draw(x: &[f32], n: usize, in_dim: usize, f: usize, k: usize, seed: u64) -> Self {
        let live: Vec<usize> = (0..in_dim)
            .filter(|&j| {
                let first = x[j];
                x.chunks_exact(in_dim).take(n).any(|r| r[j] != first)
            })
            .collect();
        let mut rng = stream(seed, Stream::FrozenFeatures);
        let units = (0..f)
            .map(|_| {
                let taps = rand::seq::index::sample(&mut rng, live.len(), k)
                    .into_iter()
                    .map(|j| (live[j], rng.sample::<f64, _>(StandardNormal) as f32))
                    .collect();
                (taps, rng.random_range(-2.0f32..2.0))
            })
            .collect();
        Self { in_dim, units }
    }

    fn dim(&self) -> usize {
        self.units.len()
    }

    fn apply(&self, x: &[f32], n: usize) -> Vec<f32> {
        let f = self.dim();
        let act = Activation::Elu;
        let mut out = vec![0.0f32; n * f];
        for (row, xr) in out.chunks_exact_mut(f).zip(x.chunks_exact(self.in_dim)) {
            for (o, (taps, b)) in row.iter_mut().zip(&self.units) {
                *o = act.apply(taps.iter().map(|&(j, w)| w * xr[j]).sum::<f32>() + b);
            }
        }
        out
    }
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
    let cd = runner.algo.storage.critic_obs_dim;
    let (mut x, mut y, mut v, mut env_of) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut rollouts = Vec::new();
    for _ in 0..iterations {
        runner.collect().map_err(|e| anyhow::anyhow!(e))?;
        runner.compute_returns();
        let st = &runner.algo.storage;
        let s = st.num_samples();
        let last_critic_in = runner.critic_inputs().to_vec();
        let mut last_v = vec![0.0f32; n_envs];
        runner
            .algo
            .model
            .values(&last_critic_in, n_envs, &mut last_v);
        let st = &runner.algo.storage;
        rollouts.push(Rollout {
            storage: st.clone(),
            last_critic_in,
            last_v,
        });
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

    // Name, features of every sample, their width, and (for the ones the
    // gradient table uses) how to compute them on other rows.
    let mut fits: Vec<(String, Vec<f32>, usize, Option<FeatureMap>)> = Vec::new();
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
        let (phi, f) = (features(&net, &w, &x, s, cd), net.out_dim());
        let map = (scale == 1.0).then(|| FeatureMap::Dense(std::sync::Arc::new((net, w))));
        fits.push((name, phi, f, map));
    }
    // The authors' construction (go2-rough-randpol-paper): 500 ELU units drawn at
    // U(+/- sqrt(3)/sqrt(fan_in)) with zero biases, then a linear map to 400.
    {
        let (net, w) = feature_map_with(cd, &[500, 400], 3f32.sqrt(), 1, false, true);
        let (phi, f) = (features(&net, &w, &x, s, cd), net.out_dim());
        fits.push((
            format!("the authors' features {cd}-500-400 (linear 400 layer, sqrt(3) init, zero biases), ridge"),
            phi,
            f,
            Some(FeatureMap::Dense(std::sync::Arc::new((net, w)))),
        ));
    }
    // The paper's features plus every product of two of the first 12 critic
    // inputs (base linear and angular velocity, gravity, command): the
    // tracking rewards are quadratic in these.
    {
        // The first construction above is the paper's.
        let base = &fits[0].1;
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
            None,
        ));
    }
    for (f, k) in [(2000, 1), (2000, 2), (2000, 3), (4000, 2)] {
        let units = std::sync::Arc::new(SparseUnits::draw(&x, s, cd, f, k, 1));
        fits.push((
            format!("sparse random ELU features, {f} units of {k} inputs, ridge"),
            units.apply(&x, s),
            f,
            (k == 2).then_some(FeatureMap::Sparse(units)),
        ));
    }
    for bw in [2.0, 4.0, 8.0] {
        fits.push((
            format!("random Fourier features, 2000, bandwidth {bw}, ridge"),
            fourier_features(&x, s, cd, 2000, bw),
            2000,
            None,
        ));
    }
    let mut fitted: Vec<(String, Vec<f32>, FeatureMap)> = Vec::new();
    for (name, phi, f, map) in fits {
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
        if let Some(map) = map {
            fitted.push((name, sol, map));
        }
    }
    gradient_table(&runner, &rollouts, &fitted, cd)
}

/// How to recompute a fitted construction's features for the gradient table.
#[derive(Clone)]
enum FeatureMap {
    /// The frozen ELU network (and its weights) the readout was fitted on.
    Dense(std::sync::Arc<(Mlp, Vec<f32>)>),
    /// The very units the readout was fitted on.
    Sparse(std::sync::Arc<SparseUnits>),
}

impl FeatureMap {
    fn compute(&self, x: &[f32], n: usize, cd: usize) -> (Vec<f32>, usize) {
        match self {
            FeatureMap::Dense(nw) => {
                let (net, w) = &**nw;
                (features(net, w, x, n, cd), net.out_dim())
            }
            FeatureMap::Sparse(units) => (units.apply(x, n), units.dim()),
        }
    }
}

/// Per rollout, a critic's values of every sample and of the states after the last step.
type RolloutValues = Vec<(Vec<f32>, Vec<f32>)>;

/// One collection's storage (with the MLP critic's values and the checkpoint's lambda
/// returns) and what its bootstrap pass read.
struct Rollout {
    storage: RolloutStorage,
    last_critic_in: Vec<f32>,
    last_v: Vec<f32>,
}

/// Normalized GAE advantages of `r` with `values` / `last_values` in place
/// of the MLP critic's, through the storage's own GAE pass.
fn advantages(r: &Rollout, values: &[f32], last_values: &[f32], gamma: f32, lam: f32) -> Vec<f32> {
    // GAE reads only rewards, dones and values: no copy of the observations.
    let src = &r.storage;
    let mut st = RolloutStorage::new(src.num_envs, src.num_steps, 0, 0, 0, false);
    st.rewards.copy_from_slice(&src.rewards);
    st.dones.copy_from_slice(&src.dones);
    st.values.copy_from_slice(values);
    st.compute_returns(last_values, gamma, lam);
    st.normalize_advantages();
    st.advantages
}

/// The actor's frozen features of every sample plus a constant 1, `[S, F + 1]`.
fn actor_features(runner: &OnPolicyRunner, obs: &[f32], s: usize) -> (Vec<f32>, usize) {
    let layers = runner.model().policy_layers();
    let hidden = &layers[..layers.len() - 1];
    let mut h = obs.to_vec();
    for l in hidden {
        let mut out = vec![0.0f32; s * l.out_dim];
        randpol_core::linalg::matmul(
            &mut out,
            &h,
            randpol_core::linalg::Op::N,
            l.weight,
            randpol_core::linalg::Op::T,
            s,
            l.in_dim,
            l.out_dim,
            false,
        );
        for row in out.chunks_exact_mut(l.out_dim) {
            for (o, b) in row.iter_mut().zip(l.bias) {
                *o = l.activation.map_or(*o + b, |a| a.apply(*o + b));
            }
        }
        h = out;
    }
    let f = hidden
        .last()
        .map_or(runner.algo.storage.obs_dim, |l| l.out_dim);
    let mut phi = Vec::with_capacity(s * (f + 1));
    for row in h.chunks_exact(f) {
        phi.extend_from_slice(row);
        phi.push(1.0);
    }
    (phi, f + 1)
}

fn cosine(a: &[f64], b: &[f64]) -> f64 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let na: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let nb: f64 = b.iter().map(|x| x * x).sum::<f64>().sqrt();
    dot / (na * nb)
}

/// Prints, per advantage estimator, the cross-half cosine of its readout
/// gradient with the MLP critic's (see the module docs).
fn gradient_table(
    runner: &OnPolicyRunner,
    rollouts: &[Rollout],
    fitted: &[(String, Vec<f32>, FeatureMap)],
    cd: usize,
) -> Result<()> {
    let gamma = runner.algo_cfg.gamma as f32;
    let a = runner.algo.storage.action_dim;
    // Per rollout: features, and the score factor (a - mu) / sigma^2.
    let per_rollout: Vec<(Vec<f32>, usize, Vec<f32>)> = rollouts
        .iter()
        .map(|r| {
            let st = &r.storage;
            let s = st.num_samples();
            let (phi, f) = actor_features(runner, &st.obs[..s * st.obs_dim], s);
            let score: Vec<f32> = (0..s * a)
                .map(|k| (st.actions[k] - st.mu[k]) / (st.sigma[k] * st.sigma[k]))
                .collect();
            (phi, f, score)
        })
        .collect();
    // Readout values of a fitted feature critic over `x` rows.
    let values_of = |map: &FeatureMap, sol: &[f32], x: &[f32], n: usize| -> Vec<f32> {
        let (phi, f) = map.compute(x, n, cd);
        phi.chunks_exact(f)
            .map(|row| sol[f] + row.iter().zip(&sol[..f]).map(|(p, b)| p * b).sum::<f32>())
            .collect()
    };
    // Estimator name -> per-rollout (values, last values).
    let mut estimators: Vec<(String, f32, RolloutValues)> = Vec::new();
    for lam in [0.95f32, 1.0] {
        estimators.push((
            "trained MLP critic".into(),
            lam,
            rollouts
                .iter()
                .map(|r| (r.storage.values.clone(), r.last_v.clone()))
                .collect(),
        ));
    }
    for (name, sol, map) in fitted {
        let vals: RolloutValues = rollouts
            .iter()
            .map(|r| {
                let st = &r.storage;
                let s = st.num_samples();
                (
                    values_of(map, sol, &st.critic_obs[..s * cd], s),
                    values_of(map, sol, &r.last_critic_in, st.num_envs),
                )
            })
            .collect();
        for lam in [0.95f32, 1.0] {
            estimators.push((name.clone(), lam, vals.clone()));
        }
    }
    for lam in [0.95f32, 1.0] {
        estimators.push((
            "no critic (V = 0)".into(),
            lam,
            rollouts
                .iter()
                .map(|r| {
                    (
                        vec![0.0; r.storage.num_samples()],
                        vec![0.0; r.storage.num_envs],
                    )
                })
                .collect(),
        ));
    }
    // Gradient over the even and the odd envs, summed over rollouts.
    let gradient = |vals: &RolloutValues, lam: f32| -> [Vec<f64>; 2] {
        let mut g = [Vec::new(), Vec::new()];
        for (r, ((phi, f, score), (v, lv))) in rollouts.iter().zip(per_rollout.iter().zip(vals)) {
            let adv = advantages(r, v, lv, gamma, lam);
            let n = r.storage.num_envs;
            for (half, gh) in g.iter_mut().enumerate() {
                if gh.is_empty() {
                    *gh = vec![0.0f64; a * f];
                }
                for smp in (0..adv.len()).filter(|s| (s % n) % 2 == half) {
                    let p = &phi[smp * f..(smp + 1) * f];
                    for j in 0..a {
                        let u = (adv[smp] * score[smp * a + j]) as f64;
                        for (o, x) in gh[j * f..(j + 1) * f].iter_mut().zip(p) {
                            *o += u * *x as f64;
                        }
                    }
                }
            }
        }
        g
    };
    let reference = gradient(&estimators[0].2, 0.95);
    let reference_mc = gradient(&estimators[1].2, 1.0);
    let cross =
        |g: &[Vec<f64>; 2], r: &[Vec<f64>; 2]| 0.5 * (cosine(&g[0], &r[1]) + cosine(&g[1], &r[0]));
    println!();
    println!(
        "| advantages from | lambda | cosine with the MLP critic's gradient, lambda 0.95 | same, lambda 1 | between its own halves |"
    );
    println!("|---|---|---|---|---|");
    for (name, lam, vals) in &estimators {
        let g = gradient(vals, *lam);
        println!(
            "| {name} | {lam} | {:.3} | {:.3} | {:.3} |",
            cross(&g, &reference),
            cross(&g, &reference_mc),
            cosine(&g[0], &g[1])
        );
    }
    Ok(())
}
