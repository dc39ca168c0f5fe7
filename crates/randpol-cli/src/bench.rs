//! `randpol bench learn`: the learning phase of both paper presets on
//! synthetic rollouts. `randpol bench env`: Go2 env steps per second against
//! the bare physics floor.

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
    /// Go2 env steps per second against the bare physics floor (4 x mj_step
    /// per env step), flat and rough, over env counts and thread counts.
    Env {
        /// Variants to measure.
        #[arg(long, value_delimiter = ',', default_value = "flat,rough")]
        variants: Vec<String>,
        #[arg(long, value_delimiter = ',', default_value = "256,1024,4096")]
        envs: Vec<usize>,
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        threads: Vec<usize>,
        /// Env steps per timed block.
        #[arg(long, default_value_t = 0)]
        steps: usize,
        /// Alternating env/floor blocks; the best of each counts.
        #[arg(long, default_value_t = 3)]
        rounds: usize,
        /// Print the rows as a JSON array instead of the table.
        #[arg(long)]
        json: bool,
    },
}

/// Measures every (variant, envs, threads) row.
fn bench_env(
    variants: &[String],
    envs: &[usize],
    threads: &[usize],
    steps: usize,
    rounds: usize,
    json: bool,
) -> Result<()> {
    use randpol_go2::{Go2TaskConfig, TaskVariant};
    let mut rows = Vec::new();
    if !json {
        println!(
            "Go2 env steps/s against the physics floor (zero actions, best of {rounds} blocks)"
        );
        println!();
        println!(
            "| variant | envs | threads | env steps/s | floor env steps/s | ratio | floor mj_step/s | base z env/floor | contacts env/floor |"
        );
        println!("|---|---|---|---|---|---|---|---|---|");
    }
    for v in variants {
        let variant = match v.as_str() {
            "flat" => TaskVariant::Flat,
            "rough" => TaskVariant::Rough,
            other => anyhow::bail!("--variants: unknown variant {other:?} (allowed: flat, rough)"),
        };
        for &n in envs {
            for &t in threads {
                let cfg = Go2TaskConfig {
                    num_envs: n,
                    threads: t,
                    variant,
                    ..Default::default()
                };
                // About 0.5 s of physics per block at ~8k env steps/s per thread.
                let steps = if steps > 0 {
                    steps
                } else {
                    (4096 * t / n).clamp(1, 64)
                };
                let r =
                    randpol_go2::bench::measure(&cfg, steps, rounds).map_err(anyhow::Error::msg)?;
                if !json {
                    println!(
                        "| {} | {} | {} | {:.0} | {:.0} | {:.3} | {:.0} | {:.3}/{:.3} | {:.1}/{:.1} |",
                        r.variant,
                        r.envs,
                        r.threads,
                        r.env_steps_per_s,
                        r.floor_env_steps_per_s,
                        r.ratio,
                        r.floor_mj_steps_per_s,
                        r.env_base_z,
                        r.floor_base_z,
                        r.env_contacts,
                        r.floor_contacts
                    );
                }
                rows.push(r);
            }
        }
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    }
    Ok(())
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
        BenchCommand::Env {
            variants,
            envs,
            threads,
            steps,
            rounds,
            json,
        } => bench_env(&variants, &envs, &threads, steps, rounds, json),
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
            let ppo = one("go2-rough-ppo-paper", envs, iterations)?;
            let randpol = one("go2-rough-randpol-paper", envs, iterations)?;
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
