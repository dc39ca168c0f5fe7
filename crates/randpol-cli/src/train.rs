//! `randpol train`: a run directory with the resolved config, `metrics.csv`
//! (one row per iteration, every logged scalar) and atomic checkpoints;
//! `--resume` continues from the newest checkpoint that reads back whole.

use anyhow::{Context, Result, bail};
use clap::Args;
use randpol_core::checkpoint;
use randpol_core::runner::{IterationLog, OnPolicyRunner};
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::config::TrainConfig;

#[derive(Args, Debug, Clone)]
pub struct TrainArgs {
    /// A preset from configs/ (see `randpol train --preset help`).
    #[arg(long)]
    pub preset: Option<String>,
    /// A TOML config file.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one config key, e.g. --set algorithm.learning_rate=3e-4 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run directory (default runs/<preset>-s<seed>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue the run in this directory from its newest complete checkpoint.
    #[arg(long, value_name = "RUN_DIR")]
    pub resume: Option<PathBuf>,
    /// Print a line every this many iterations.
    #[arg(long, default_value_t = 10)]
    pub log_interval: usize,
    /// Stop after this many iterations in this invocation (for tests and smoke runs).
    #[arg(long, hide = true)]
    pub stop_after: Option<usize>,
}

/// Metrics kept in memory and rewritten atomically, so a kill never leaves a torn row.
struct MetricsCsv {
    path: PathBuf,
    columns: Vec<String>,
    rows: Vec<Vec<(String, f64)>>,
}

impl MetricsCsv {
    fn open(path: PathBuf, keep_through_iteration: usize) -> Result<Self> {
        let mut m = MetricsCsv {
            path,
            columns: Vec::new(),
            rows: Vec::new(),
        };
        if let Ok(text) = std::fs::read_to_string(&m.path) {
            let mut lines = text.lines();
            if let Some(h) = lines.next() {
                m.columns = h.split(',').map(str::to_string).collect();
                for line in lines {
                    let vals: Vec<&str> = line.split(',').collect();
                    if vals.len() != m.columns.len() {
                        continue;
                    }
                    let row: Vec<(String, f64)> = m
                        .columns
                        .iter()
                        .zip(vals)
                        .filter(|(_, v)| !v.is_empty())
                        .filter_map(|(c, v)| v.parse().ok().map(|x| (c.clone(), x)))
                        .collect();
                    let it = row
                        .iter()
                        .find(|(c, _)| c == "iteration")
                        .map(|x| x.1 as usize)
                        .unwrap_or(0);
                    if it <= keep_through_iteration {
                        m.rows.push(row);
                    }
                }
            }
        }
        Ok(m)
    }

    fn push(&mut self, row: Vec<(String, f64)>) -> Result<()> {
        for (k, _) in &row {
            if !self.columns.contains(k) {
                self.columns.push(k.clone());
            }
        }
        self.rows.push(row);
        let mut out = self.columns.join(",");
        out.push('\n');
        for r in &self.rows {
            let line: Vec<String> = self
                .columns
                .iter()
                .map(|c| {
                    r.iter()
                        .find(|(k, _)| k == c)
                        .map(|(_, v)| format!("{v}"))
                        .unwrap_or_default()
                })
                .collect();
            out.push_str(&line.join(","));
            out.push('\n');
        }
        checkpoint::write_atomic(&self.path, out.as_bytes())
            .with_context(|| format!("cannot write {}", self.path.display()))
    }
}

/// A statistic that may not exist yet (no finished episode), for the console.
fn or_dash(v: Option<f64>, decimals: usize) -> String {
    v.map(|x| format!("{x:.decimals$}"))
        .unwrap_or_else(|| "-".into())
}

fn checkpoint_path(dir: &Path, iteration: usize) -> PathBuf {
    dir.join("checkpoints")
        .join(format!("model_{iteration:06}.safetensors"))
}

/// Checkpoints of a run, newest first.
pub fn list_checkpoints(run_dir: &Path) -> Vec<(usize, PathBuf)> {
    let mut v: Vec<(usize, PathBuf)> = std::fs::read_dir(run_dir.join("checkpoints"))
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let it = name
                .strip_prefix("model_")?
                .strip_suffix(".safetensors")?
                .parse()
                .ok()?;
            Some((it, e.path()))
        })
        .collect();
    v.sort_by_key(|e| std::cmp::Reverse(e.0));
    v
}

fn row(log: &IterationLog, steps_per_iter: usize, elapsed: f64) -> Vec<(String, f64)> {
    let mut r = vec![
        ("iteration".to_string(), log.iteration as f64),
        ("total_steps".to_string(), log.total_steps as f64),
        ("time_elapsed".to_string(), elapsed),
    ];
    r.extend(log.scalars(steps_per_iter));
    r
}

pub fn run(args: TrainArgs) -> Result<()> {
    let (cfg, run_dir, resuming) = match &args.resume {
        Some(dir) => {
            if args.preset.is_some() || args.config.is_some() || !args.overrides.is_empty() {
                bail!(
                    "--resume takes its config from {}; drop --preset/--config/--set",
                    dir.display()
                );
            }
            let path = dir.join("config.toml");
            let cfg = TrainConfig::load(None, Some(&path), &[])?;
            (cfg, dir.clone(), true)
        }
        None => {
            let mut overrides = args.overrides.clone();
            if let Some(s) = args.seed {
                overrides.push(format!("runner.seed={s}"));
            }
            let cfg =
                TrainConfig::load(args.preset.as_deref(), args.config.as_deref(), &overrides)?;
            let name = args
                .preset
                .clone()
                .or_else(|| {
                    args.config
                        .as_ref()
                        .and_then(|p| p.file_stem())
                        .map(|s| s.to_string_lossy().into_owned())
                })
                .unwrap_or_else(|| "run".into());
            let dir = args
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from(format!("runs/{name}-s{}", cfg.runner.seed)));
            if !list_checkpoints(&dir).is_empty() {
                bail!(
                    "{} already holds a run; continue it with `randpol train --resume {}` or pick another --out",
                    dir.display(),
                    dir.display()
                );
            }
            (cfg, dir, false)
        }
    };
    if cfg.runner.threads > 0 {
        // Ignored if the global pool already exists (tests running in one process).
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(cfg.runner.threads)
            .build_global();
    }
    std::fs::create_dir_all(run_dir.join("checkpoints"))
        .with_context(|| format!("cannot create {}", run_dir.display()))?;
    let config_text = cfg.to_toml();
    if !resuming {
        checkpoint::write_atomic(&run_dir.join("config.toml"), config_text.as_bytes())
            .with_context(|| format!("cannot write {}/config.toml", run_dir.display()))?;
    }

    let env = cfg.task.build()?;
    let mut runner = OnPolicyRunner::new(
        cfg.algorithm.clone(),
        cfg.model.clone(),
        cfg.runner.clone(),
        env,
    )
    .map_err(anyhow::Error::msg)?;
    if resuming {
        let mut loaded = false;
        for (it, path) in list_checkpoints(&run_dir) {
            match checkpoint::load(&path, &mut runner) {
                Ok(()) => {
                    println!(
                        "resuming {} from iteration {it} ({})",
                        run_dir.display(),
                        path.display()
                    );
                    loaded = true;
                    break;
                }
                Err(e) => eprintln!("warning: {e}; trying the previous checkpoint"),
            }
        }
        if !loaded {
            bail!(
                "{} has no readable checkpoint to resume from",
                run_dir.display()
            );
        }
    }
    let mut metrics = MetricsCsv::open(run_dir.join("metrics.csv"), runner.iteration)?;
    let steps_per_iter = runner.steps_per_iteration();
    let max_it = cfg.runner.max_iterations;
    let start = Instant::now();
    let elapsed_before = metrics
        .rows
        .last()
        .and_then(|r| r.iter().find(|(k, _)| k == "time_elapsed"))
        .map(|x| x.1)
        .unwrap_or(0.0);
    let mut done_here = 0;
    let mut last_log: Option<IterationLog> = None;
    while runner.iteration < max_it {
        let log = runner
            .run_iteration()
            .map_err(anyhow::Error::msg)
            .with_context(|| format!("training {}", run_dir.display()))?;
        let elapsed = elapsed_before + start.elapsed().as_secs_f64();
        metrics.push(row(&log, steps_per_iter, elapsed))?;
        if log.iteration % cfg.runner.save_interval == 0 || log.iteration == max_it {
            checkpoint::save(
                &checkpoint_path(&run_dir, log.iteration),
                &runner,
                &config_text,
            )?;
        }
        if log.iteration % args.log_interval.max(1) == 0 || log.iteration == max_it {
            println!(
                "it {:>5}/{max_it} | steps {:>10} | mean reward {:>9} | ep len {:>6} | {:>8.0} steps/s | collect {:.3}s learn {:.3}s",
                log.iteration,
                log.total_steps,
                or_dash(log.mean_reward, 2),
                or_dash(log.mean_episode_length, 1),
                steps_per_iter as f64 / (log.collection_time + log.learning_time),
                log.collection_time,
                log.learning_time,
            );
        }
        last_log = Some(log);
        done_here += 1;
        if args.stop_after.is_some_and(|n| done_here >= n) {
            break;
        }
    }
    if let Some(log) = last_log {
        let (trainable, total) = (
            runner.model().layout().total,
            runner.model().layout().total + runner.model().frozen_layout().total,
        );
        println!();
        println!(
            "| run | iterations | env steps | mean reward (last 100 episodes) | mean episode length | learning s/iter | trainable | total | wall-clock s |"
        );
        println!("|---|---|---|---|---|---|---|---|---|");
        let learn_mean = metrics
            .rows
            .iter()
            .filter_map(|r| {
                r.iter()
                    .find(|(k, _)| k == "Perf/learning_time")
                    .map(|x| x.1)
            })
            .sum::<f64>()
            / metrics.rows.len().max(1) as f64;
        println!(
            "| {} | {} | {} | {} | {} | {:.4} | {} | {} | {:.1} |",
            run_dir.display(),
            log.iteration,
            log.total_steps,
            or_dash(log.mean_reward, 2),
            or_dash(log.mean_episode_length, 1),
            learn_mean,
            crate::group_thousands(trainable),
            crate::group_thousands(total),
            elapsed_before + start.elapsed().as_secs_f64(),
        );
    }
    Ok(())
}
