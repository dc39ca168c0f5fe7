//! `randpol bench learn`: the learning phase of both paper presets on synthetic rollouts.

use anyhow::Result;
use clap::Subcommand;
use randpol_core::bench::{LearnBench, bench_learning_phase};

use crate::config::TrainConfig;

#[derive(Subcommand)]
pub enum BenchCommand {
    /// Learning-phase time per iteration (GAE through the last optimizer step)
    /// for PPO (4096 x 24) and RANDPOL (4096 x 50) at the paper's shapes.
    Learn {
        /// Timed iterations per algorithm (after one warm-up).
        #[arg(long, default_value_t = 3)]
        iterations: usize,
        /// Envs per rollout (the paper: 4096).
        #[arg(long, default_value_t = 4096)]
        envs: usize,
        /// Worker threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
}

fn one(preset: &str, envs: usize, iterations: usize) -> Result<LearnBench> {
    let cfg = TrainConfig::load(Some(preset), None, &[])?;
    let spec = cfg.task.spec();
    bench_learning_phase(
        &cfg.algorithm,
        &cfg.model,
        envs,
        spec.obs_dim,
        spec.critic_obs_dim,
        spec.action_dim,
        iterations,
        cfg.runner.seed,
    )
    .map_err(anyhow::Error::msg)
}

pub fn run(cmd: BenchCommand) -> Result<()> {
    match cmd {
        BenchCommand::Learn {
            iterations,
            envs,
            threads,
            json,
        } => {
            if let Some(t) = threads {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build_global()
                    .map_err(|e| anyhow::anyhow!("cannot start {t} worker threads: {e}"))?;
            }
            let threads = rayon::current_num_threads();
            let ppo = one("go2-ppo-paper", envs, iterations)?;
            let randpol = one("go2-randpol-paper", envs, iterations)?;
            let ratio = randpol.us_per_sample / ppo.us_per_sample;
            if json {
                let v = serde_json::json!({
                    "threads": threads,
                    "ppo": ppo,
                    "randpol": randpol,
                    "ratio_per_sample": ratio,
                    "ratio_per_iter": randpol.seconds_per_iter / ppo.seconds_per_iter,
                });
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                println!(
                    "learning phase per iteration ({threads} threads, {iterations} timed iterations each, synthetic rollouts)"
                );
                println!();
                println!(
                    "| algorithm | envs x steps | samples | s / iter (min-max) | us / sample |"
                );
                println!("|---|---|---|---|---|");
                for (name, b) in [
                    ("PPO (512,256,128)", &ppo),
                    ("RANDPOL (500,400 frozen)", &randpol),
                ] {
                    println!(
                        "| {name} | {} x {} | {} | {:.3} ({:.3}-{:.3}) | {:.2} |",
                        b.num_envs,
                        b.num_steps,
                        b.samples_per_iter,
                        b.seconds_per_iter,
                        b.min_seconds,
                        b.max_seconds,
                        b.us_per_sample
                    );
                }
                println!();
                println!("RANDPOL / PPO per sample: {ratio:.3}");
                println!(
                    "RANDPOL / PPO per iteration: {:.3}",
                    randpol.seconds_per_iter / ppo.seconds_per_iter
                );
            }
            Ok(())
        }
    }
}
