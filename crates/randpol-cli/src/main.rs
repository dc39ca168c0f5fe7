//! `randpol`: train RANDPOL and PPO, count parameters, benchmark the learning phase.
//!
//! The binary only wires the crates together: the learning core
//! (`randpol-core`) and the tasks (`randpol-pendulum`, ...).

use anyhow::Result;
use clap::{Parser, Subcommand};
use randpol::{bench, config, group_thousands, train};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "randpol",
    version,
    about = "Randomized policy learning (RANDPOL) and PPO for legged locomotion"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train a policy; writes a run directory with the config, metrics and checkpoints.
    Train(train::TrainArgs),
    /// Print trainable and total parameter counts of a preset or config.
    Params {
        #[arg(long)]
        preset: Option<String>,
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: bench::BenchCommand,
    },
}

fn main() {
    let cli = Cli::parse();
    let result: Result<i32> = match cli.command {
        Command::Train(args) => train::run(args).map(train::Outcome::exit_code),
        Command::Params {
            preset,
            config,
            overrides,
        } => params(preset.as_deref(), config.as_deref(), &overrides).map(|()| 0),
        Command::Bench { what } => bench::run(what).map(|()| 0),
    };
    match result {
        Ok(0) => {}
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(1);
        }
    }
}

fn params(
    preset: Option<&str>,
    file: Option<&std::path::Path>,
    overrides: &[String],
) -> Result<()> {
    let cfg = config::TrainConfig::load(preset, file, overrides)?;
    let spec = cfg.task.spec();
    let critic_in = match cfg.model.critic_obs {
        randpol_core::config::CriticObs::Policy => spec.obs_dim,
        randpol_core::config::CriticObs::Privileged => spec.critic_obs_dim,
    };
    let (trainable, total) = randpol_core::algo::model::parameter_counts(
        cfg.algorithm.kind,
        &cfg.model,
        spec.obs_dim,
        critic_in,
        spec.action_dim,
    );
    let name = preset
        .map(str::to_string)
        .unwrap_or_else(|| file.unwrap().display().to_string());
    println!(
        "{name} ({:?}, obs {} / critic {} / actions {})",
        cfg.algorithm.kind, spec.obs_dim, critic_in, spec.action_dim
    );
    println!("trainable parameters: {}", group_thousands(trainable));
    println!("total parameters:     {}", group_thousands(total));
    Ok(())
}
