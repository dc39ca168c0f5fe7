//! `randpol train`: a run directory with the resolved config, `metrics.csv`
//! and a TensorBoard event file (one row / record per iteration, every
//! logged scalar) and atomic checkpoints; `--resume` continues from the
//! newest checkpoint that reads back whole. Ctrl-C stops after the
//! iteration in flight, saves it and exits with status 130.

use anyhow::{Context, Result, bail};
use clap::Args;
use randpol_core::algo::OnPolicyAlgorithm;
use randpol_core::checkpoint;
use randpol_core::comm::{Communicator, single_process};
use randpol_core::config::AlgorithmKind;
use randpol_core::log_keys::*;
use randpol_core::runner::{IterationLog, OnPolicyRunner};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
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
    run_across(args, single_process())
}

/// What rank 0 settles before any rank builds anything (the resolved
/// config, the run directory), broadcast so that every rank trains exactly
/// rank 0's run, with no shared file system needed.
#[derive(Serialize, Deserialize)]
struct Plan {
    config_toml: String,
    run_dir: PathBuf,
    resuming: bool,
}

/// `randpol train` as one rank of the data-parallel run `comm` (a run of
/// one for [`SingleProcess`](randpol_core::comm::SingleProcess)): every
/// rank simulates its own envs and takes the same updates; rank 0 alone
/// reads and writes the run directory and prints.
pub fn run_across(args: TrainArgs, comm: Arc<dyn Communicator>) -> Result<Outcome> {
    let root = comm.rank() == 0;
    let mut plan_bytes = Vec::new();
    let mut settled = None;
    if root {
        let (cfg, run_dir, resuming, walking) = settle(&args)?;
        plan_bytes = serde_json::to_vec(&Plan {
            config_toml: cfg.to_toml(),
            run_dir: run_dir.clone(),
            resuming,
        })?;
        settled = Some((cfg, walking));
    }
    comm.broadcast_bytes(&mut plan_bytes);
    let plan: Plan = serde_json::from_slice(&plan_bytes).context("rank 0's run plan")?;
    let (cfg, walking) = match settled {
        Some(s) => s,
        None => (
            TrainConfig::from_toml(&plan.config_toml, "rank 0's resolved config", &[])?,
            None,
        ),
    };
    let (run_dir, resuming) = (plan.run_dir, plan.resuming);
    if cfg.runner.threads > 0 {
        // Ignored if the global pool already exists (tests running in one process).
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(cfg.runner.threads)
            .build_global();
    }
    if root && comm.size() > 1 {
        println!(
            "data-parallel run: {} ({} envs per rank, {} in all)",
            comm.describe(),
            cfg.task.spec().num_envs,
            cfg.task.spec().num_envs * comm.size()
        );
        if let Some(note) = crate::launch::oversubscription_note(cfg.runner.threads) {
            println!("note: {note}");
        }
    }
    let config_text = cfg.to_toml();
    let env = cfg.task.build()?;
    // The algorithm seam: one arm per implementation of
    // `OnPolicyAlgorithm`. PPO's serves both kinds; RANDPOL is a model
    // choice inside it. A new algorithm adds its arm here, built with
    // `OnPolicyRunner::with_algorithm_across`.
    match cfg.algorithm.kind {
        AlgorithmKind::Ppo | AlgorithmKind::Randpol => {
            let runner = OnPolicyRunner::new_across(
                cfg.algorithm.clone(),
                cfg.model.clone(),
                cfg.runner.clone(),
                env,
                comm,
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

/// Rank 0's part before anything is built: the config (the run's own when
/// resuming, with only the iteration budget open to change), the run
/// directory and its config file, and the walking criterion.
fn settle(
    args: &TrainArgs,
) -> Result<(
    TrainConfig,
    PathBuf,
    bool,
    Option<crate::report::WalkingCriterion>,
)> {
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
    std::fs::create_dir_all(run_dir.join("checkpoints"))
        .with_context(|| format!("cannot create {}", run_dir.display()))?;
    let config_text = cfg.to_toml();
    if !resuming {
        checkpoint::write_atomic(&run_dir.join("config.toml"), config_text.as_bytes())
            .with_context(|| format!("cannot write {}/config.toml", run_dir.display()))?;
    }

    Ok((cfg, run_dir, resuming, walking))
}

/// Resumes (when asked), trains, logs, checkpoints and prints the summary:
/// everything after the runner is built, for any algorithm. In a run of
/// several ranks, every decision that leads to a collective (stop, save,
/// the walking criterion) is agreed on before it is acted on, and only
/// rank 0 touches the run directory or the console.
fn train_runner<A: OnPolicyAlgorithm>(
    mut runner: OnPolicyRunner<A>,
    cfg: &TrainConfig,
    run_dir: &Path,
    resuming: bool,
    config_text: &str,
    args: &TrainArgs,
    walking: Option<crate::report::WalkingCriterion>,
) -> Result<Outcome> {
    let comm = runner.communicator().clone();
    let root = comm.rank() == 0;
    if resuming {
        if comm.size() == 1 {
            resume_single(&mut runner, run_dir)?;
        } else {
            resume_ranks(&mut runner, run_dir)?;
        }
        if root && !args.source.overrides.is_empty() {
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
    runner
        .check_in_sync(&format!(
            "at iteration {} before training",
            runner.iteration
        ))
        .map_err(anyhow::Error::msg)?;
    let mut files = match root {
        false => None,
        true => {
            let metrics = MetricsCsv::open(run_dir.join("metrics.csv"), runner.iteration)?;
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
            Some(RunFiles { metrics, events })
        }
    };
    // The rows so far, for the walking criterion, which pools the last
    // 100 episodes over as many iterations as they take (rank 0's).
    let mut already_walked = false;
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
                already_walked = true;
            }
            Some((c, rows))
        }
    };
    if agree(comm.as_ref(), already_walked) {
        return Ok(Outcome::Completed);
    }
    let steps_per_iter = runner.steps_per_iteration();
    let max_it = cfg.runner.max_iterations;
    let elapsed_before = files
        .as_ref()
        .and_then(|f| f.metrics.last(TIME_ELAPSED))
        .unwrap_or(0.0);
    // Installed only now: until here nothing needs saving, and a signal's
    // default action ends setup (the MuJoCo build, say) at once.
    if let Err(e) = interrupt::install() {
        eprintln!(
            "warning: cannot catch Ctrl-C ({e}); an interrupt will end training without a final checkpoint"
        );
    }
    interrupt::reset();
    interrupt::describe_run(run_dir, comm.size(), root);
    let mut console = root.then(|| Console::new(runner.iteration, max_it));
    let say = |console: &Option<Console>, text: &str| {
        if let Some(c) = console {
            c.print(text);
        }
    };
    let start = Instant::now();
    let mut last_saved = runner.iteration;
    let mut done_here = 0;
    let mut last_log: Option<IterationLog> = None;
    let mut stop = false;
    loop {
        // A signal on any rank stops every rank at the same iteration.
        stop = stop || agree(comm.as_ref(), interrupt::requested());
        if runner.iteration >= max_it || stop {
            break;
        }
        interrupt::in_iteration(true);
        let log = runner.run_iteration();
        interrupt::in_iteration(false);
        let log = log
            .map_err(anyhow::Error::msg)
            .with_context(|| format!("training {}", run_dir.display()))?;
        let elapsed = elapsed_before + start.elapsed().as_secs_f64();
        let r = row(&log, steps_per_iter, elapsed);
        let mut walked = false;
        if let Some(f) = files.as_mut() {
            f.metrics.push(&r)?;
            walked = walking.as_mut().is_some_and(|(c, rows)| {
                rows.push_row(&r);
                rows.first_walking(c).is_some()
            });
            f.events
                .write_scalars(log.iteration as i64, tensorboard::unix_time(), &r[1..])
                .with_context(|| format!("cannot write {}", f.events.path().display()))?;
        }
        let walked = agree(comm.as_ref(), walked);
        if log.iteration % cfg.runner.save_interval == 0 || log.iteration == max_it || walked {
            save(run_dir, &runner, config_text, files.as_mut())?;
            last_saved = log.iteration;
        }
        done_here += 1;
        let eta = console::eta_secs(
            start.elapsed().as_secs_f64(),
            done_here,
            max_it - log.iteration,
        );
        if let Some(console) = &console {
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
        }
        if walked {
            say(
                &console,
                &format!(
                    "walking criterion met at iteration {} ({} env steps, {:.0} s)",
                    log.iteration, log.total_steps, elapsed
                ),
            );
        }
        last_log = Some(log);
        if walked || args.stop_after.is_some_and(|n| done_here >= n) {
            break;
        }
    }
    // A signal during the last iteration of the run changes nothing: the
    // run is complete and saved.
    let interrupted = stop && runner.iteration < max_it;
    if interrupted && last_saved != runner.iteration {
        save(run_dir, &runner, config_text, files.as_mut())?;
        last_saved = runner.iteration;
    }
    if let Some(f) = files.as_mut() {
        f.sync()?;
    }
    if let Some(c) = console.as_mut() {
        c.finish();
    }
    if let (Some(log), Some(f)) = (last_log, files.as_ref()) {
        let (trainable, total) = (
            runner.model().layout().total,
            runner.model().layout().total + runner.model().frozen_layout().total,
        );
        say(&console, "");
        say(
            &console,
            "| run | iterations | env steps | mean reward (last 100 episodes) | mean episode length | learning s/iter | trainable | total | wall-clock s |",
        );
        say(&console, "|---|---|---|---|---|---|---|---|---|");
        say(
            &console,
            &format!(
                "| {} | {} | {} | {} | {} | {:.4} | {} | {} | {:.1} |",
                run_dir.display(),
                log.iteration,
                log.total_steps,
                or_dash(log.mean_reward, 2),
                or_dash(log.mean_episode_length, 1),
                f.metrics.mean(PERF_LEARNING_TIME).unwrap_or(0.0),
                crate::group_thousands(trainable),
                crate::group_thousands(total),
                elapsed_before + start.elapsed().as_secs_f64(),
            ),
        );
    }
    if !interrupted {
        return Ok(Outcome::Completed);
    }
    say(&console, "");
    if last_saved == 0 {
        say(
            &console,
            "stopped before the first iteration finished; nothing to resume",
        );
    } else {
        say(
            &console,
            &format!(
                "stopped at iteration {last_saved}/{max_it}; saved {}\ncontinue with: randpol train --resume {}",
                checkpoint_path(run_dir, last_saved).display(),
                run_dir.display()
            ),
        );
    }
    Ok(Outcome::Interrupted)
}

/// True on every rank when `local` holds on any (a no-op for one rank).
fn agree(comm: &dyn Communicator, local: bool) -> bool {
    let mut v = [f64::from(u8::from(local))];
    comm.sum_f64(&mut v);
    v[0] > 0.0
}

/// Rank 0's open logs.
struct RunFiles {
    metrics: MetricsCsv,
    events: EventWriter,
}

impl RunFiles {
    fn sync(&mut self) -> Result<()> {
        self.metrics.sync()?;
        self.events
            .sync()
            .with_context(|| format!("cannot sync {}", self.events.path().display()))
    }
}

/// The newest checkpoint of the run that loads, the newer ones refused
/// with a warning.
fn resume_single<A: OnPolicyAlgorithm>(
    runner: &mut OnPolicyRunner<A>,
    run_dir: &Path,
) -> Result<()> {
    for (it, path) in list_checkpoints(run_dir) {
        match checkpoint::load(&path, runner) {
            Ok(old_ranks) => {
                println!(
                    "resuming {} from iteration {it} ({})",
                    run_dir.display(),
                    path.display()
                );
                if old_ranks > 1 {
                    println!("{}", rank_change_note(old_ranks, 1));
                }
                return Ok(());
            }
            Err(e) => eprintln!("warning: {e}; trying the previous checkpoint"),
        }
    }
    bail!(
        "{} has no readable checkpoint to resume from",
        run_dir.display()
    )
}

/// What a resume with `size` ranks does to a run that `old` ranks wrote.
fn rank_change_note(old: usize, size: usize) -> String {
    let ranks = |a: usize, b: usize| match a == b {
        true => format!("rank {a}"),
        false => format!("ranks {a}-{b}"),
    };
    let kept = ranks(0, old.min(size) - 1);
    let rest = if size > old {
        format!(
            "; {} start from copies of rank 0's envs with random draws of their own",
            ranks(old, size - 1)
        )
    } else {
        format!("; the envs of {} are dropped", ranks(size, old - 1))
    };
    format!(
        "note: the checkpoint was written by {old} rank{} and this run has {size}: {kept} go{} on with {} own envs{rest}. The model, optimizer and normalizers carry over, but the run is no longer the one an uninterrupted {old}-rank run would have been.",
        if old == 1 { "" } else { "s" },
        if old.min(size) == 1 { "es" } else { "" },
        if old.min(size) == 1 { "its" } else { "their" },
    )
}

/// A rank's own file beside the run's checkpoint `main` (rank 0's).
pub fn rank_checkpoint_path(main: &Path, rank: usize) -> PathBuf {
    let name = main.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let stem = name.strip_suffix(".safetensors").unwrap_or(name);
    main.with_file_name(format!("{stem}.rank{rank}.safetensors"))
}

/// Resume of a run of several ranks: rank 0 finds the newest checkpoint
/// whose every needed part reads back whole and sends each rank its part:
/// its own file when the checkpoint has one for it (same rank count, or a
/// rank below the old count), rank 0's otherwise, which that rank then
/// continues from as a copy with draws of its own.
fn resume_ranks<A: OnPolicyAlgorithm>(
    runner: &mut OnPolicyRunner<A>,
    run_dir: &Path,
) -> Result<()> {
    let comm = runner.communicator().clone();
    let size = comm.size();
    // The bytes each rank resumes from, on rank 0.
    let mut parts: Vec<Vec<u8>> = Vec::new();
    let mut header = Vec::new();
    if comm.rank() == 0 {
        let mut found = None;
        for (it, path) in list_checkpoints(run_dir) {
            match read_rank_parts(&path, size) {
                Ok((old_ranks, files)) => {
                    found = Some((it, path, old_ranks, files));
                    break;
                }
                Err(e) => eprintln!("warning: {e:#}; trying the previous checkpoint"),
            }
        }
        let Some((it, path, old_ranks, files)) = found else {
            bail!(
                "{} has no readable checkpoint to resume from",
                run_dir.display()
            );
        };
        println!(
            "resuming {} from iteration {it} ({}, written by {old_ranks} rank{})",
            run_dir.display(),
            path.display(),
            if old_ranks == 1 { "" } else { "s" }
        );
        if old_ranks != size {
            println!("{}", rank_change_note(old_ranks, size));
        }
        header = serde_json::to_vec(&(path, old_ranks))?;
        parts = files;
    }
    comm.broadcast_bytes(&mut header);
    let (path, old_ranks): (PathBuf, usize) = serde_json::from_slice(&header)?;
    let mine = comm.scatter_bytes(&parts);
    let rank = comm.rank();
    let label = if rank < old_ranks && rank > 0 {
        rank_checkpoint_path(&path, rank)
    } else {
        path
    };
    checkpoint::load_bytes(&label, &mine, runner)
        .map_err(|e| anyhow::anyhow!("rank {rank}: {e}"))?;
    if rank >= old_ranks {
        runner.fork_rank_state();
    }
    Ok(())
}

/// The bytes each of `size` ranks resumes from, for the checkpoint `main`
/// (each one checked to read back whole), and the ranks that wrote it.
fn read_rank_parts(main: &Path, size: usize) -> Result<(usize, Vec<Vec<u8>>)> {
    let main_bytes = checkpoint::read(main)?;
    let old_ranks = checkpoint::verify_bytes(main, &main_bytes)?;
    let mut parts = vec![main_bytes.clone()];
    for rank in 1..size {
        if rank < old_ranks {
            let p = rank_checkpoint_path(main, rank);
            let bytes = checkpoint::read(&p)?;
            checkpoint::verify_bytes(&p, &bytes)?;
            parts.push(bytes);
        } else {
            parts.push(main_bytes.clone());
        }
    }
    Ok((old_ranks, parts))
}

/// A checkpoint, with the rows logged so far forced to disk alongside it.
/// With several ranks, rank 0 writes every rank's part: the other ranks'
/// files first and its own, the one a resume looks for, last, so a
/// checkpoint that is listed has all its parts.
fn save<A: OnPolicyAlgorithm>(
    run_dir: &Path,
    runner: &OnPolicyRunner<A>,
    config_text: &str,
    files: Option<&mut RunFiles>,
) -> Result<()> {
    let main = checkpoint_path(run_dir, runner.iteration);
    let comm = runner.communicator();
    if comm.size() == 1 {
        checkpoint::save(&main, runner, config_text)?;
    } else {
        let label = match comm.rank() {
            0 => main.clone(),
            r => rank_checkpoint_path(&main, r),
        };
        let bytes = checkpoint::to_bytes(&label, runner, config_text)?;
        let parts = comm.gather_bytes(&bytes);
        for (rank, part) in parts.iter().enumerate().skip(1) {
            let p = rank_checkpoint_path(&main, rank);
            checkpoint::write_atomic(&p, part)
                .with_context(|| format!("cannot write {}", p.display()))?;
        }
        if let Some(own) = parts.first() {
            checkpoint::write_atomic(&main, own)
                .with_context(|| format!("cannot write {}", main.display()))?;
        }
    }
    match files {
        Some(f) => f.sync(),
        None => Ok(()),
    }
}
