//! `randpol export RUN_DIR|CHECKPOINT`: the deterministic policy as ONNX
//! (`policy.onnx`: input `obs` [1, obs_dim], output `actions` [1, action_dim],
//! the observation normalizer folded in) and, for the Go2, the deploy file
//! a robot runtime needs (`deploy.toml`), both written atomically into
//! `RUN_DIR/exported/` unless `--out` says otherwise. For the Go2 it also
//! writes the same values as Unitree RL Lab's `params/deploy.yaml`, beside
//! that folder: its C++ deploy loads `POLICY_DIR/params/deploy.yaml` and
//! `POLICY_DIR/exported/policy.onnx`, so the run directory itself is a
//! policy directory it can load.

use anyhow::{Context, Result};
use clap::Args;
use randpol_core::checkpoint;
use std::path::PathBuf;

use crate::eval::{checkpoint_config, checkpoint_policy, resolve};
use crate::tasks::TaskConfig;

#[derive(Args, Debug, Clone)]
pub struct ExportArgs {
    /// A run directory (its newest complete checkpoint) or a checkpoint file.
    pub target: PathBuf,
    /// Output folder (default: `exported/` in the run directory). A Go2
    /// export also writes `params/deploy.yaml` beside it (in its parent).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// What was written.
#[derive(Debug, Clone)]
pub struct Exported {
    pub checkpoint: PathBuf,
    pub onnx: PathBuf,
    pub deploy: Option<PathBuf>,
    /// Unitree RL Lab's `params/deploy.yaml`, beside `onnx`'s folder.
    pub deploy_yaml: Option<PathBuf>,
}

pub fn run(args: ExportArgs) -> Result<Exported> {
    let (ckpt, run_dir) = resolve(&args.target)?;
    let cfg = checkpoint_config(&ckpt)?;
    let spec = cfg.task.spec();
    let policy = checkpoint_policy(&ckpt, &cfg, 1)?;
    let out = args.out.clone().unwrap_or_else(|| {
        run_dir
            .unwrap_or_else(|| ckpt.parent().map(PathBuf::from).unwrap_or_default())
            .join("exported")
    });
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let producer = format!("randpol {}", env!("CARGO_PKG_VERSION"));
    let onnx = out.join("policy.onnx");
    checkpoint::write_atomic(&onnx, &randpol_export::policy_to_onnx(&policy, &producer))
        .with_context(|| format!("cannot write {}", onnx.display()))?;
    println!(
        "wrote {} (iteration {}, {:?}, obs [1, {}] -> actions [1, {}])",
        onnx.display(),
        policy.iteration,
        cfg.algorithm.kind,
        spec.obs_dim,
        spec.action_dim
    );
    let (deploy, deploy_yaml) = match &cfg.task {
        TaskConfig::Go2(task) => {
            let d = randpol_go2::deploy::deploy_config(task, policy.normalizer().is_some());
            let header = format!("Deploy file of {} (written by {producer}).", ckpt.display());
            let text = format!(
                "# {header}\n{}",
                randpol_go2::deploy::annotate_toml(&toml::to_string(&d)?)
            );
            let path = out.join("deploy.toml");
            checkpoint::write_atomic(&path, text.as_bytes())
                .with_context(|| format!("cannot write {}", path.display()))?;
            println!("wrote {}", path.display());
            let params = match out.parent() {
                Some(p) => p.join("params"),
                None => out.join("params"),
            };
            std::fs::create_dir_all(&params)
                .with_context(|| format!("cannot create {}", params.display()))?;
            let yaml = params.join("deploy.yaml");
            let text = randpol_go2::deploy::rl_lab_yaml(&d, &header)?;
            checkpoint::write_atomic(&yaml, text.as_bytes())
                .with_context(|| format!("cannot write {}", yaml.display()))?;
            println!("wrote {}", yaml.display());
            (Some(path), Some(yaml))
        }
        _ => (None, None),
    };
    Ok(Exported {
        checkpoint: ckpt,
        onnx,
        deploy,
        deploy_yaml,
    })
}
