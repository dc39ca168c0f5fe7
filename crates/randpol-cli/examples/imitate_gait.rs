//! Diagnostic: can a linear readout on RANDPOL's frozen random features
//! represent a walking gait at all?
//!
//! Rolls out the deterministic policy of a walking PPO checkpoint on the
//! evaluation command grid, fits a readout by ridge regression from each
//! feature construction to PPO's actions (the normalized observation itself,
//! then RANDPOL's 45 -> 500 -> 400 ELU features at several init scales),
//! and runs each fitted readout as the policy. It separates the two ways
//! RANDPOL can fail to walk: if a fitted readout walks, the features can
//! express a gait and the problem is the policy-gradient search; if none
//! does, the features are the bottleneck.
//!
//! `cargo run --release --example imitate_gait -- CHECKPOINT [SCALE...]`

use anyhow::{Context, Result, bail};
use randpol::config::TrainConfig;
use randpol::eval::{first_episodes, go2_grid_env};
use randpol::tasks::TaskConfig;
use randpol_core::algo::ActorCritic;
use randpol_core::algo::model::ModelShape;
use randpol_core::algo::randpol_model::RandomFeatureActorCritic;
use randpol_core::algo::ridge::ridge_readout;
use randpol_core::checkpoint;
use randpol_core::nn::MlpWorkspace;
use randpol_core::normalizer::EmpiricalNormalizer;
use std::path::PathBuf;

const ENVS: usize = 250;
const OBS: usize = 45;
const ACT: usize = 12;
/// Rows per forward pass of the feature map.
const CHUNK: usize = 4096;

/// A feature map from normalized observations, or none (the observation itself).
struct Features {
    name: String,
    model: Option<RandomFeatureActorCritic>,
    /// The forward pass's buffers, made once: the cloned policy calls
    /// `compute` every step.
    ws: MlpWorkspace,
}

impl Features {
    fn dim(&self) -> usize {
        self.model.as_ref().map_or(OBS, |m| m.actor_features.dim())
    }

    fn compute(&mut self, x: &[f32], n: usize, out: &mut Vec<f32>) {
        out.clear();
        match &mut self.model {
            None => out.extend_from_slice(&x[..n * OBS]),
            Some(m) => {
                let ws = &mut self.ws;
                let f = m.actor_features.dim();
                for lo in (0..n).step_by(CHUNK) {
                    let rows = (n - lo).min(CHUNK);
                    m.actor_features.net.forward(
                        m.frozen(),
                        &x[lo * OBS..(lo + rows) * OBS],
                        rows,
                        ws,
                    );
                    out.extend_from_slice(&ws.outs.last().unwrap()[..rows * f]);
                }
            }
        }
    }
}

/// Runs `act` for one episode per env of the eval grid; returns (mean
/// |v_xy error|, falls, mean length).
fn run_policy(
    task: &randpol_go2::Go2TaskConfig,
    seed: u64,
    act: impl FnMut(&[f32], &mut [f32]),
) -> Result<(f64, f64, f64)> {
    // Randomization as trained.
    let mut env = go2_grid_env(task, ENVS, seed, false)?;
    let eps = first_episodes(&mut env, act)?;
    let n = eps.len() as f64;
    let err = eps.iter().map(|e| e.error_vel_xy).sum::<f64>() / n;
    let falls = eps.iter().filter(|e| e.causes.fell()).count() as f64 / n;
    let len = eps.iter().map(|e| e.length as f64).sum::<f64>() / n;
    Ok((err, falls, len))
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let ckpt = PathBuf::from(
        args.get(1)
            .context("usage: imitate_gait CHECKPOINT [SCALE...]")?,
    );
    let scales: Vec<f64> = if args.len() > 2 {
        args[2..]
            .iter()
            .map(|s| s.parse())
            .collect::<Result<_, _>>()?
    } else {
        vec![1.0, 2.0, 3.0]
    };
    let cfg = TrainConfig::from_toml(&checkpoint::read_config(&ckpt)?, "checkpoint config", &[])?;
    let TaskConfig::Go2(task) = &cfg.task else {
        bail!("a Go2 checkpoint is needed");
    };
    let mut teacher = checkpoint::load_policy(
        &ckpt,
        &cfg.algorithm,
        &cfg.model,
        OBS,
        cfg.critic_in_dim(),
        ACT,
        ENVS,
    )?;
    // RANDPOL's features read normalized observations; a teacher trained on
    // raw ones (rsl_rl's PPO default) gets a normalizer fitted on its rollout.
    let teacher_norm = teacher.normalizer().cloned();

    let mut obs_log = Vec::new();
    let mut act_log = Vec::new();
    let (err, falls, len) = run_policy(task, 7, |o, a| {
        teacher.mean_actions(o, ENVS, a);
        obs_log.extend_from_slice(o);
        act_log.extend_from_slice(a);
    })?;
    let s = act_log.len() / ACT;
    println!(
        "teacher (PPO, {}): xy error {err:.3} m/s, falls {:.1}%, length {len:.0}; {s} samples",
        ckpt.display(),
        100.0 * falls
    );
    let mut norm = teacher_norm.unwrap_or_else(|| {
        let mut n = EmpiricalNormalizer::new(OBS);
        n.update(&obs_log, s);
        n
    });
    let mut x = vec![0.0f32; obs_log.len()];
    norm.normalize(&obs_log, &mut x);

    let mut constructions = vec![Features {
        name: "normalized observation (linear policy)".into(),
        model: None,
        ws: MlpWorkspace::default(),
    }];
    for &scale in &scales {
        let mut m = cfg_model(scale);
        m.critic_hidden = vec![1];
        let shape = ModelShape {
            obs_dim: OBS,
            critic_in_dim: OBS,
            action_dim: ACT,
            rollout_samples: 0,
            act_batch: ENVS,
            minibatch: 1,
        };
        let model = RandomFeatureActorCritic::new(&m, shape, 1);
        constructions.push(Features {
            name: format!("RANDPOL features 45-500-400 ELU, init scale {scale}"),
            ws: model.actor_features.net.workspace(CHUNK),
            model: Some(model),
        });
    }

    println!("| features | held-out R^2 of the actions | xy error | falls | length |");
    println!("|---|---|---|---|---|");
    // Every fourth env is held out for the R^2 (rows are step-major: env = row % ENVS).
    for feat in &mut constructions {
        let f = feat.dim();
        let mut phi = Vec::new();
        feat.compute(&x, s, &mut phi);
        let train: Vec<usize> = (0..s).filter(|r| !(r % ENVS).is_multiple_of(4)).collect();
        let test: Vec<usize> = (0..s).filter(|r| (r % ENVS).is_multiple_of(4)).collect();
        let gather = |rows: &[usize], src: &[f32], w: usize| -> Vec<f32> {
            rows.iter()
                .flat_map(|&r| src[r * w..(r + 1) * w].iter().copied())
                .collect()
        };
        let phi_train = gather(&train, &phi, f);
        let mut readout = vec![0.0f32; ACT * (f + 1)];
        let mut ss_res = 0.0;
        let mut ss_tot = 0.0;
        for j in 0..ACT {
            let target: Vec<f32> = train.iter().map(|&r| act_log[r * ACT + j]).collect();
            let w = ridge_readout(&phi_train, &target, train.len(), f, 1e-6)
                .map_err(|e| anyhow::anyhow!(e))?;
            readout[j * (f + 1)..(j + 1) * (f + 1)].copy_from_slice(&w);
            let mean = test
                .iter()
                .map(|&r| act_log[r * ACT + j] as f64)
                .sum::<f64>()
                / test.len() as f64;
            for &r in &test {
                let pred = w[f] as f64
                    + (0..f)
                        .map(|k| w[k] as f64 * phi[r * f + k] as f64)
                        .sum::<f64>();
                let y = act_log[r * ACT + j] as f64;
                ss_res += (y - pred).powi(2);
                ss_tot += (y - mean).powi(2);
            }
        }
        let r2 = 1.0 - ss_res / ss_tot;
        let mut xn = vec![0.0f32; ENVS * OBS];
        let mut phi_step = Vec::new();
        let (err, falls, len) = run_policy(task, 8, |o, a| {
            norm.normalize(o, &mut xn);
            feat.compute(&xn, ENVS, &mut phi_step);
            for i in 0..ENVS {
                for j in 0..ACT {
                    let w = &readout[j * (f + 1)..(j + 1) * (f + 1)];
                    let p = &phi_step[i * f..(i + 1) * f];
                    a[i * ACT + j] = w[f] + w[..f].iter().zip(p).map(|(a, b)| a * b).sum::<f32>();
                }
            }
        })?;
        println!(
            "| {} | {r2:.3} | {err:.3} | {:.1}% | {len:.0} |",
            feat.name,
            100.0 * falls
        );
    }
    Ok(())
}

fn cfg_model(scale: f64) -> randpol_core::config::ModelConfig {
    let mut m = TrainConfig::load(Some("go2-flat-randpol-lambda1"), None, &[])
        .expect("the go2-flat-randpol-lambda1 preset loads")
        .model;
    m.feature_init_scale = scale;
    m
}
