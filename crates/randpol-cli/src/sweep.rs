//! `randpol sweep`: the seeds of one preset, one after another, into one
//! parent folder, then each seed's evaluation and the report over all of
//! them. A rerun after a crash (or Ctrl-C) skips finished seeds and resumes
//! the interrupted one from its last complete checkpoint, so a five-seed
//! reproduction survives anything short of losing the disk.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

use crate::train::{
    ConfigSource, Outcome, TrainArgs, list_checkpoints, newest_readable_checkpoint,
};

#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    /// The config of every seed (`--set` applies to each).
    #[command(flatten)]
    pub source: ConfigSource,
    /// How many seeds: 1, 2, ... N (or --first-seed onwards).
    #[arg(long, default_value_t = 5)]
    pub seeds: u64,
    #[arg(long, default_value_t = 1)]
    pub first_seed: u64,
    /// Parent folder (default runs/sweep-<preset>); seed s trains into <parent>/<name>-s<s>.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Skip the evaluation of each seed.
    #[arg(long)]
    pub no_eval: bool,
    /// Episodes per evaluation.
    #[arg(long, default_value_t = 250)]
    pub eval_episodes: usize,
    #[arg(long, default_value_t = 10)]
    pub log_interval: usize,
    /// Stop each seed at the first iteration that meets the walking
    /// criterion (`randpol train --until-walking`); such a seed counts as
    /// finished.
    #[arg(long)]
    pub until_walking: bool,
}

/// Whether the run in `dir` has met the walking criterion of its task.
pub fn has_walked(dir: &std::path::Path) -> bool {
    let (Ok(cfg), Ok(m)) = (
        crate::config::TrainConfig::load(None, Some(&dir.join("config.toml")), &[]),
        crate::metrics::Metrics::read(&dir.join("metrics.csv")),
    ) else {
        return false;
    };
    crate::report::WalkingCriterion::for_task(&cfg.task)
        .is_some_and(|c| m.first_walking(&c).is_some())
}

/// Returns the process exit code: 0, or the interrupt code when a signal
/// stopped a seed (its checkpoint is saved; rerun the same command).
pub fn run(args: SweepArgs) -> Result<i32> {
    let name = args
        .source
        .name()
        .context("sweep needs --preset or --config")?;
    // Fails on a bad key before the first seed starts.
    let cfg = args.source.load(&[])?;
    let parent = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/sweep-{name}")));
    std::fs::create_dir_all(&parent)
        .with_context(|| format!("cannot create {}", parent.display()))?;
    let max_it = cfg.runner.max_iterations;
    let mut dirs = Vec::new();
    for seed in args.first_seed..args.first_seed + args.seeds {
        let dir = parent.join(format!("{name}-s{seed}"));
        let mut outcome = Outcome::Completed;
        match newest_readable_checkpoint(&dir).0.map(|(it, _)| it) {
            Some(it) if it >= max_it || (args.until_walking && has_walked(&dir)) => {
                println!(
                    "sweep: seed {seed} already finished ({}), skipping",
                    dir.display()
                );
            }
            Some(it) => {
                println!(
                    "sweep: seed {seed} stopped at iteration {it}; resuming {}",
                    dir.display()
                );
                // The sweep's budget, which may have grown since the seed
                // stopped; its old evaluation is then out of date.
                std::fs::remove_file(dir.join("eval.json")).ok();
                outcome = crate::train::run(TrainArgs {
                    source: ConfigSource {
                        overrides: vec![format!("runner.max_iterations={max_it}")],
                        ..ConfigSource::default()
                    },
                    seed: None,
                    out: None,
                    resume: Some(dir.clone()),
                    log_interval: args.log_interval,
                    until_walking: args.until_walking,
                    stop_after: None,
                })?;
            }
            None => {
                println!("sweep: seed {seed} -> {}", dir.display());
                // A directory with metrics but no complete checkpoint holds
                // nothing to resume: start that seed over.
                if dir.exists() && list_checkpoints(&dir).is_empty() {
                    std::fs::remove_dir_all(&dir)
                        .with_context(|| format!("cannot clear {}", dir.display()))?;
                }
                outcome = crate::train::run(TrainArgs {
                    source: args.source.clone(),
                    seed: Some(seed),
                    out: Some(dir.clone()),
                    resume: None,
                    log_interval: args.log_interval,
                    until_walking: args.until_walking,
                    stop_after: None,
                })?;
            }
        }
        if outcome == Outcome::Interrupted {
            println!("sweep: stopped; rerun the same command to continue where it stopped");
            return Ok(outcome.exit_code());
        }
        if !args.no_eval && !dir.join("eval.json").is_file() {
            crate::eval::run(crate::eval::EvalArgs {
                target: dir.clone(),
                episodes: args.eval_episodes,
                seed: 1000,
                no_randomization: false,
                out: None,
                terrain_levels: crate::eval::TerrainLevels::Start,
                set: Vec::new(),
            })?;
        }
        dirs.push(dir);
    }
    crate::report::run(crate::report::ReportArgs {
        run_dirs: dirs,
        out: Some(parent.join("report")),
        no_clips: false,
    })?;
    Ok(0)
}
