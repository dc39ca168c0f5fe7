//! `randpol train`: a run directory with the resolved config, `metrics.csv`
//! and a TensorBoard event file (one row / record per iteration, every
//! logged scalar) and atomic checkpoints; `--resume` continues from the
//! newest checkpoint that reads back whole. Ctrl-C stops after the
//! iteration in flight, saves it and exits with status 130.

use anyhow::{Context, Result, bail};
use clap::Args;
use randpol_core::algo::OnPolicyAlgorithm;
use randpol_core::checkpoint;
use randpol_core::config::AlgorithmKind;
use randpol_core::log_keys::*;
use randpol_core::runner::{IterationLog, OnPolicyRunner};
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::config::TrainConfig;
use crate::console::{self, Console, or_dash};
use crate::interrupt;
use crate::metrics::MetricsCsv;
use crate::tensorboard::{self, EventWriter};

/// Where a run's config comes from: `train`, `sweep` and `params` share these flags.
#[derive(Args, Debug, Clone, Default)]
pub struct ConfigSource {
    /// A preset from configs/ (see `randpol train --preset help`).
    #[arg(long)]
    pub preset: Option<String>,
    /// A TOML config file.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one config key, e.g. --set algorithm.learning_rate=3e-4 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
}

impl ConfigSource {
    /// The resolved config, with `extra` overrides applied after the user's.
    pub fn load(&self, extra: &[String]) -> Result<TrainConfig> {
        let mut overrides = self.overrides.clone();
        overrides.extend_from_slice(extra);
        TrainConfig::load(self.preset.as_deref(), self.config.as_deref(), &overrides)
    }

    /// A run's name: the preset's, or the config file's stem.
    pub fn name(&self) -> Option<String> {
        self.preset.clone().or_else(|| {
            self.config
                .as_deref()
                .and_then(Path::file_stem)
                .map(|s| s.to_string_lossy().into_owned())
        })
    }
}

#[derive(Args, Debug, Clone)]
pub struct TrainArgs {
    #[command(flatten)]
    pub source: ConfigSource,
    #[arg(long, conflicts_with = "resume")]
    pub seed: Option<u64>,
    /// Run directory (default runs/<preset>-s<seed>).
    #[arg(long, conflicts_with = "resume")]
    pub out: Option<PathBuf>,
    /// Continue the run in this directory from its newest complete checkpoint
    /// (with `--set runner.max_iterations=N`, up to a new iteration budget).
    #[arg(long, value_name = "RUN_DIR")]
    pub resume: Option<PathBuf>,
    /// Print a summary every this many iterations.
    #[arg(long, default_value_t = 10)]
    pub log_interval: usize,
    /// Stop (with a checkpoint) at the first iteration that meets the
    /// walking criterion (Go2 tasks: the command curriculum at its limits,
    /// linear tracking at least 1.2 and falls under 5% over the last 100
    /// episodes), or at runner.max_iterations if none does.
    #[arg(long)]
    pub until_walking: bool,
    /// Stop after this many iterations in this invocation (for tests and smoke runs).
    #[arg(long, hide = true)]
    pub stop_after: Option<usize>,
}

fn checkpoint_path(dir: &Path, iteration: usize) -> PathBuf {
    dir.join("checkpoints")
        .join(format!("model_{iteration:06}.safetensors"))
}

/// The newest checkpoint of a run that reads back whole, and why each newer
/// one was refused (for the caller to report or not).
pub fn newest_readable_checkpoint(
    run_dir: &Path,
) -> (Option<(usize, PathBuf)>, Vec<checkpoint::CheckpointError>) {
    let mut refused = Vec::new();
    for (it, path) in list_checkpoints(run_dir) {
        match checkpoint::verify(&path) {
            Ok(()) => return (Some((it, path)), refused),
            Err(e) => refused.push(e),
        }
    }
    (None, refused)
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

/// One metrics row; `iteration` comes first, the TensorBoard step, which
/// the event file does not repeat as a scalar.
fn row(log: &IterationLog, steps_per_iter: usize, elapsed: f64) -> Vec<(String, f64)> {
    let mut r = vec![
        (ITERATION.to_string(), log.iteration as f64),
        (TOTAL_STEPS.to_string(), log.total_steps as f64),
        (TIME_ELAPSED.to_string(), elapsed),
    ];
    r.extend(log.scalars(steps_per_iter));
    r
}

/// How a run that did not fail ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Reached `max_iterations` or `--stop-after`.
    Completed,
    /// Stopped by a signal after saving the last finished iteration.
    Interrupted,
}

impl Outcome {
    pub fn exit_code(self) -> i32 {
        match self {
            Outcome::Completed => 0,
            Outcome::Interrupted => interrupt::EXIT_CODE,
        }
    }
}

/// The one config key `--resume` accepts a `--set` for.
const RESUME_OVERRIDABLE: &str = "runner.max_iterations";

pub fn run(args: TrainArgs) -> Result<Outcome> {
    let (cfg, run_dir, resuming) = match &args.resume {
        Some(dir) => {
            // Everything but the iteration budget is fixed by the run: any
            // other change would make the resumed run a different one.
            let path = dir.join("config.toml");
            let key = |o: &str| o.split_once('=').map_or(o, |(k, _)| k).trim().to_string();
            let refused = if args.source.preset.is_some() {
                Some("--preset".to_string())
            } else if args.source.config.is_some() {
                Some("--config".to_string())
            } else {
                args.source
                    .overrides
                    .iter()
                    .find(|o| key(o) != RESUME_OVERRIDABLE)
                    .map(|o| format!("--set {o}"))
            };
            if let Some(flag) = refused {
                bail!(
                    "`{flag}` cannot change a resumed run: {} fixes its config (only --set {RESUME_OVERRIDABLE}=N may, to train it longer)",
                    path.display()
                );
            }
            let cfg = TrainConfig::load(None, Some(&path), &args.source.overrides)?;
            (cfg, dir.clone(), true)
        }
        None => {
            let seed: Vec<String> = args
                .seed
                .map(|s| format!("runner.seed={s}"))
                .into_iter()
                .collect();
            let cfg = args.source.load(&seed)?;
            let name = args.source.name().unwrap_or_else(|| "run".into());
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
    // Resolved before anything is written, so a task without a criterion
    // leaves no run directory behind.
    let walking = match args.until_walking {
        false => None,
        true => Some(
            crate::report::WalkingCriterion::for_task(&cfg.task).context(
                "--until-walking: the walking criterion is defined for the Go2 tasks only",
            )?,
        ),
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
    // The algorithm seam: one arm per implementation of
    // `OnPolicyAlgorithm`. PPO's serves both kinds; RANDPOL is a model
    // choice inside it. A new algorithm adds its arm here, built with
    // `OnPolicyRunner::with_algorithm`.
    match cfg.algorithm.kind {
        AlgorithmKind::Ppo | AlgorithmKind::Randpol => {
            let runner = OnPolicyRunner::new(
                cfg.algorithm.clone(),
                cfg.model.clone(),
                cfg.runner.clone(),
                env,
            )
            .map_err(anyhow::Error::msg)?;
            train_runner(
                runner,
                &cfg,
                &run_dir,
                resuming,
                &config_text,
                &args,
                walking,
            )
        }
    }
}

/// Resumes (when asked), trains, logs, checkpoints and prints the summary:
/// everything after the runner is built, for any algorithm.
fn train_runner<A: OnPolicyAlgorithm>(
    mut runner: OnPolicyRunner<A>,
    cfg: &TrainConfig,
    run_dir: &Path,
    resuming: bool,
    config_text: &str,
    args: &TrainArgs,
    walking: Option<crate::report::WalkingCriterion>,
) -> Result<Outcome> {
    if resuming {
        let mut loaded = false;
        for (it, path) in list_checkpoints(run_dir) {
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
        if !args.source.overrides.is_empty() {
            // Only once the run is known to go on, so a refused resume
            // leaves the run's config as it was.
            if cfg.runner.max_iterations < runner.iteration {
                bail!(
                    "runner.max_iterations = {} is below the iteration {} the run resumes from",
                    cfg.runner.max_iterations,
                    runner.iteration
                );
            }
            let path = run_dir.join("config.toml");
            checkpoint::write_atomic(&path, config_text.as_bytes())
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
    }
    let mut metrics = MetricsCsv::open(run_dir.join("metrics.csv"), runner.iteration)?;
    let mut events = EventWriter::create(run_dir).with_context(|| {
        format!(
            "cannot create a TensorBoard event file in {}",
            run_dir.display()
        )
    })?;
    // A run killed without its final checkpoint logged iterations past the
    // one resumed from; this run logs them again (with the same values,
    // resume being bit-identical), and the marker makes TensorBoard drop
    // the old copies. A fresh run over an unfinished one (no checkpoint,
    // so allowed) marks step 1, which retires the old file whole, as the
    // CSV's rows are.
    events
        .write_restart(runner.iteration as i64 + 1, tensorboard::unix_time())
        .with_context(|| format!("cannot write {}", events.path().display()))?;
    // The rows so far, for the walking criterion, which pools the last
    // 100 episodes over as many iterations as they take.
    let mut walking = match walking {
        None => None,
        Some(c) => {
            let path = run_dir.join("metrics.csv");
            let rows = if runner.iteration > 0 {
                crate::metrics::Metrics::read(&path)?
            } else {
                crate::metrics::Metrics::empty()
            };
            if let Some(p) = rows.first_walking(&c) {
                println!(
                    "{} already met the walking criterion at iteration {}",
                    run_dir.display(),
                    p.iteration
                );
                return Ok(Outcome::Completed);
            }
            Some((c, rows))
        }
    };
    let steps_per_iter = runner.steps_per_iteration();
    let max_it = cfg.runner.max_iterations;
    let elapsed_before = metrics.last(TIME_ELAPSED).unwrap_or(0.0);
    // Installed only now: until here nothing needs saving, and a signal's
    // default action ends setup (the MuJoCo build, say) at once.
    if let Err(e) = interrupt::install() {
        eprintln!(
            "warning: cannot catch Ctrl-C ({e}); an interrupt will end training without a final checkpoint"
        );
    }
    interrupt::reset();
    let mut console = Console::new(runner.iteration, max_it);
    let start = Instant::now();
    let mut last_saved = runner.iteration;
    let mut done_here = 0;
    let mut last_log: Option<IterationLog> = None;
    while runner.iteration < max_it && !interrupt::requested() {
        interrupt::in_iteration(true);
        let log = runner.run_iteration();
        interrupt::in_iteration(false);
        let log = log
            .map_err(anyhow::Error::msg)
            .with_context(|| format!("training {}", run_dir.display()))?;
        let elapsed = elapsed_before + start.elapsed().as_secs_f64();
        let r = row(&log, steps_per_iter, elapsed);
        metrics.push(&r)?;
        let walked = walking.as_mut().is_some_and(|(c, rows)| {
            rows.push_row(&r);
            rows.first_walking(c).is_some()
        });
        events
            .write_scalars(log.iteration as i64, tensorboard::unix_time(), &r[1..])
            .with_context(|| format!("cannot write {}", events.path().display()))?;
        if log.iteration % cfg.runner.save_interval == 0 || log.iteration == max_it || walked {
            save(run_dir, &runner, config_text, &mut metrics, &mut events)?;
            last_saved = log.iteration;
        }
        done_here += 1;
        let eta = console::eta_secs(
            start.elapsed().as_secs_f64(),
            done_here,
            max_it - log.iteration,
        );
        console.iteration(&log, steps_per_iter, eta);
        if log.iteration % args.log_interval.max(1) == 0 || log.iteration == max_it {
            if !console.is_bar() {
                console.print(&console::plain_line(&log, max_it, steps_per_iter));
            }
            console.print(&console::summary_block(
                &log,
                max_it,
                steps_per_iter,
                elapsed,
                eta,
            ));
        }
        if walked {
            console.print(&format!(
                "walking criterion met at iteration {} ({} env steps, {:.0} s)",
                log.iteration, log.total_steps, elapsed
            ));
        }
        last_log = Some(log);
        if walked || args.stop_after.is_some_and(|n| done_here >= n) {
            break;
        }
    }
    // A signal during the last iteration of the run changes nothing: the
    // run is complete and saved.
    let interrupted = interrupt::requested() && runner.iteration < max_it;
    if interrupted && last_saved != runner.iteration {
        save(run_dir, &runner, config_text, &mut metrics, &mut events)?;
        last_saved = runner.iteration;
    }
    metrics.sync()?;
    events
        .sync()
        .with_context(|| format!("cannot sync {}", events.path().display()))?;
    console.finish();
    if let Some(log) = last_log {
        let (trainable, total) = (
            runner.model().layout().total,
            runner.model().layout().total + runner.model().frozen_layout().total,
        );
        console.print("");
        console.print(
            "| run | iterations | env steps | mean reward (last 100 episodes) | mean episode length | learning s/iter | trainable | total | wall-clock s |",
        );
        console.print("|---|---|---|---|---|---|---|---|---|");
        console.print(&format!(
            "| {} | {} | {} | {} | {} | {:.4} | {} | {} | {:.1} |",
            run_dir.display(),
            log.iteration,
            log.total_steps,
            or_dash(log.mean_reward, 2),
            or_dash(log.mean_episode_length, 1),
            metrics.mean(PERF_LEARNING_TIME).unwrap_or(0.0),
            crate::group_thousands(trainable),
            crate::group_thousands(total),
            elapsed_before + start.elapsed().as_secs_f64(),
        ));
    }
    if !interrupted {
        return Ok(Outcome::Completed);
    }
    console.print("");
    if last_saved == 0 {
        console.print("stopped before the first iteration finished; nothing to resume");
    } else {
        console.print(&format!(
            "stopped at iteration {last_saved}/{max_it}; saved {}\ncontinue with: randpol train --resume {}",
            checkpoint_path(run_dir, last_saved).display(),
            run_dir.display()
        ));
    }
    Ok(Outcome::Interrupted)
}

/// A checkpoint, with the rows logged so far forced to disk alongside it.
fn save<A: OnPolicyAlgorithm>(
    run_dir: &Path,
    runner: &OnPolicyRunner<A>,
    config_text: &str,
    metrics: &mut MetricsCsv,
    events: &mut EventWriter,
) -> Result<()> {
    checkpoint::save(
        &checkpoint_path(run_dir, runner.iteration),
        runner,
        config_text,
    )?;
    metrics.sync()?;
    events
        .sync()
        .with_context(|| format!("cannot sync {}", events.path().display()))
}
