//! `randpol eval RUN_DIR|CHECKPOINT`: the deterministic policy (the
//! Gaussian's mean) on a fixed protocol, printing Table I's five metrics and
//! writing them to `eval.json`.
//!
//! # The Go2 protocol
//! - Commands: the grid vx in {0, 0.25, 0.5, 0.75, 1.0} m/s x wz in {-1,
//!   -0.5, 0, 0.5, 1} rad/s (25 commands spanning the curriculum's limits),
//!   env `i` holding command `i % 25` for its whole episode (no resampling,
//!   no standing envs, no curriculum).
//! - Episodes: `--episodes` envs (default 250, 10 per command), one episode
//!   each, all starting at step 0 (no random initial lengths); an episode
//!   ends at the 20 s time-out or at a fall. Each env's first episode counts.
//! - Seeds: `--seed` (default 1000, apart from the training seeds) drives
//!   resets, randomization draws and observation noise.
//! - Randomization as in the run's config (friction, restitution, mass
//!   buckets, reset pose, pushes, observation noise) unless
//!   `--no-randomization`, which switches all of it off.
//! - Metrics, per episode as training logs them, then averaged over
//!   episodes: return, `track_lin_vel_xy` and `track_ang_vel_z` (weighted
//!   sum / 20 s), `error_vel_xy` = mean |cmd_xy - v_xy|, `error_vel_yaw` =
//!   mean |cmd_wz - w_z|; plus the fall fraction and the mean length.
//!
//! Other tasks (the pendulum) report the mean return of one episode per env.

use anyhow::{Context, Result, bail};
use clap::Args;
use randpol_core::checkpoint::{self, InferencePolicy};
use randpol_core::env::VecEnv;
use randpol_go2::Go2VecEnv;
use serde::Serialize;
use std::path::{Path, PathBuf};

use crate::config::TrainConfig;
use crate::tasks::TaskConfig;
use crate::train::newest_readable_checkpoint;

/// Forward velocities of the evaluation grid (m/s).
pub const EVAL_VX: [f64; 5] = [0.0, 0.25, 0.5, 0.75, 1.0];
/// Yaw rates of the evaluation grid (rad/s).
pub const EVAL_WZ: [f64; 5] = [-1.0, -0.5, 0.0, 0.5, 1.0];

#[derive(Args, Debug, Clone)]
pub struct EvalArgs {
    /// A run directory (its newest complete checkpoint) or a checkpoint file.
    pub target: PathBuf,
    /// Episodes (one per env).
    #[arg(long, default_value_t = 250)]
    pub episodes: usize,
    #[arg(long, default_value_t = 1000)]
    pub seed: u64,
    /// Switch off every randomization and the observation noise.
    #[arg(long)]
    pub no_randomization: bool,
    /// Where to write the JSON (default: eval.json in the run directory).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Averages over one command of the grid.
#[derive(Debug, Clone, Serialize, Default)]
pub struct CommandResult {
    pub command: [f64; 3],
    pub episodes: usize,
    pub mean_reward: f64,
    pub track_lin_vel_xy: f64,
    pub track_ang_vel_z: f64,
    pub error_vel_xy: f64,
    pub error_vel_yaw: f64,
    pub fall_fraction: f64,
}

/// What `eval.json` holds; the top-level metric names are Table I's.
#[derive(Debug, Clone, Serialize)]
pub struct EvalResult {
    pub checkpoint: String,
    pub iteration: usize,
    pub total_steps: u64,
    pub episodes: usize,
    pub seed: u64,
    pub randomization: bool,
    #[serde(flatten)]
    pub metrics: EvalMetrics,
}

/// What a task's protocol measured (the metrics a task cannot report, such
/// as the pendulum's tracking terms, stay `None`).
#[derive(Debug, Clone, Serialize, Default)]
pub struct EvalMetrics {
    pub mean_reward: f64,
    pub track_lin_vel_xy: Option<f64>,
    pub track_ang_vel_z: Option<f64>,
    pub error_vel_xy: Option<f64>,
    pub error_vel_yaw: Option<f64>,
    pub fall_fraction: Option<f64>,
    pub mean_episode_length: f64,
    pub per_command: Vec<CommandResult>,
}

/// The checkpoint to evaluate and the run directory it belongs to, if any.
pub(crate) fn resolve(target: &Path) -> Result<(PathBuf, Option<PathBuf>)> {
    if target.is_dir() {
        let (newest, refused) = newest_readable_checkpoint(target);
        for e in refused {
            eprintln!("warning: {e}; trying the previous checkpoint");
        }
        return match newest {
            Some((_, path)) => Ok((path, Some(target.to_path_buf()))),
            None => bail!("{} holds no readable checkpoint", target.display()),
        };
    }
    if !target.is_file() {
        bail!(
            "{} is neither a run directory nor a checkpoint file",
            target.display()
        );
    }
    let run_dir = target
        .parent()
        .filter(|p| p.file_name().is_some_and(|n| n == "checkpoints"))
        .and_then(Path::parent)
        .map(Path::to_path_buf);
    Ok((target.to_path_buf(), run_dir))
}

fn mean(xs: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = xs.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 { f64::NAN } else { s / n as f64 }
}

/// The deterministic policy of checkpoint `ckpt` (trained with `cfg`), for
/// `batch` rows at a time.
pub fn checkpoint_policy(ckpt: &Path, cfg: &TrainConfig, batch: usize) -> Result<InferencePolicy> {
    let spec = cfg.task.spec();
    Ok(checkpoint::load_policy(
        ckpt,
        &cfg.algorithm,
        &cfg.model,
        spec.obs_dim,
        cfg.critic_in_dim(),
        spec.action_dim,
        batch,
    )?)
}

/// The config a checkpoint was trained with: its own copy in the header.
pub fn checkpoint_config(path: &Path) -> Result<TrainConfig> {
    let text = checkpoint::read_config(path)?;
    TrainConfig::from_toml(
        &text,
        &format!("the config stored in {}", path.display()),
        &[],
    )
}

pub fn run(args: EvalArgs) -> Result<EvalResult> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let (ckpt, run_dir) = resolve(&args.target)?;
    let cfg = checkpoint_config(&ckpt)?;
    let mut policy = checkpoint_policy(&ckpt, &cfg, args.episodes)?;
    let metrics = match &cfg.task {
        TaskConfig::Go2(task) => eval_go2(task, &mut policy, &args)?,
        other => eval_generic(other, &mut policy, &args)?,
    };
    let result = EvalResult {
        checkpoint: ckpt.display().to_string(),
        iteration: policy.iteration,
        total_steps: policy.total_steps,
        episodes: args.episodes,
        seed: args.seed,
        randomization: !args.no_randomization,
        metrics,
    };

    print_table(&result);
    let out = args.out.clone().unwrap_or_else(|| {
        run_dir
            .unwrap_or_else(|| ckpt.parent().map(Path::to_path_buf).unwrap_or_default())
            .join("eval.json")
    });
    let text = serde_json::to_string_pretty(&result)?;
    checkpoint::write_atomic(&out, text.as_bytes())
        .with_context(|| format!("cannot write {}", out.display()))?;
    println!("wrote {}", out.display());
    Ok(result)
}

/// The 25 commands `[vx, 0, wz]`, vx-major.
pub fn eval_grid() -> Vec<[f64; 3]> {
    EVAL_VX
        .iter()
        .flat_map(|&vx| EVAL_WZ.iter().map(move |&wz| [vx, 0.0, wz]))
        .collect()
}

/// `task` for `n` envs whose commands the caller sets: the curriculum off
/// (its limits from the start), no standing envs, no resampling within an
/// episode, and optionally no randomization or observation noise. Shared by
/// the evaluation grid and `randpol play`.
pub fn held_command_task(
    task: &randpol_go2::Go2TaskConfig,
    n: usize,
    no_randomization: bool,
) -> randpol_go2::Go2TaskConfig {
    let mut t = task.clone();
    t.num_envs = n;
    let c = &mut t.commands;
    c.curriculum = false;
    c.lin_vel_x_init = c.lin_vel_x_limit;
    c.ang_vel_z_init = c.ang_vel_z_limit;
    c.standing_fraction = 0.0;
    // Longer than an episode: one command per episode.
    c.resampling_time_s = t.episode_length_s + 1.0;
    if no_randomization {
        t.randomization.switch_off();
        t.observation_noise = false;
    }
    t
}

/// The evaluation grid, one command per env for its whole episode: env `i`
/// holds command `i % 25`, no resampling, no standing envs, no curriculum.
pub fn go2_grid_env(
    task: &randpol_go2::Go2TaskConfig,
    n: usize,
    seed: u64,
    no_randomization: bool,
) -> Result<Go2VecEnv> {
    let t = held_command_task(task, n, no_randomization);
    let mut env = Go2VecEnv::new(&t).map_err(|e| anyhow::anyhow!("Go2 task: {e}"))?;
    env.reset(seed, false);
    let grid = eval_grid();
    for i in 0..n {
        env.set_command(i, grid[i % grid.len()]);
    }
    env.refresh_observations();
    Ok(env)
}

/// Runs every env of `env` for one episode, `act(obs, actions)` choosing
/// the actions each step; returns each env's first episode.
pub fn first_episodes(
    env: &mut Go2VecEnv,
    mut act: impl FnMut(&[f32], &mut [f32]),
) -> Result<Vec<randpol_go2::env::EpisodeSummary>> {
    let n = env.spec().num_envs;
    let a = env.spec().action_dim;
    let mut actions = vec![0.0f32; n * a];
    let mut finished: Vec<Option<randpol_go2::env::EpisodeSummary>> = vec![None; n];
    let max_steps = env.spec().max_episode_steps;
    for _ in 0..max_steps {
        act(&env.buffers().obs, &mut actions);
        env.step(&actions);
        let b = env.buffers();
        for (i, f) in finished.iter_mut().enumerate() {
            if f.is_none() && (b.terminated[i] != 0 || b.truncated[i] != 0) {
                *f = Some(*env.last_episode(i));
            }
        }
        if finished.iter().all(Option::is_some) {
            break;
        }
    }
    finished
        .into_iter()
        .map(|f| f.context("an evaluation episode did not end by its time-out"))
        .collect()
}

fn eval_go2(
    task: &randpol_go2::Go2TaskConfig,
    policy: &mut InferencePolicy,
    args: &EvalArgs,
) -> Result<EvalMetrics> {
    let n = args.episodes;
    let mut env = go2_grid_env(task, n, args.seed, args.no_randomization)?;
    let eps = first_episodes(&mut env, |obs, actions| {
        policy.mean_actions(obs, n, actions)
    })?;
    let grid = eval_grid();
    let fell = |e: &randpol_go2::env::EpisodeSummary| e.causes.fell();
    let term =
        |e: &randpol_go2::env::EpisodeSummary, name: &str| e.reward_term(name).unwrap_or(f64::NAN);
    let summarize = |idx: &[usize], command: [f64; 3]| CommandResult {
        command,
        episodes: idx.len(),
        mean_reward: mean(idx.iter().map(|&i| eps[i].episode_return)),
        track_lin_vel_xy: mean(idx.iter().map(|&i| term(&eps[i], "track_lin_vel_xy"))),
        track_ang_vel_z: mean(idx.iter().map(|&i| term(&eps[i], "track_ang_vel_z"))),
        error_vel_xy: mean(idx.iter().map(|&i| eps[i].error_vel_xy)),
        error_vel_yaw: mean(idx.iter().map(|&i| eps[i].error_vel_yaw)),
        fall_fraction: mean(idx.iter().map(|&i| f64::from(u8::from(fell(&eps[i]))))),
    };
    let all: Vec<usize> = (0..n).collect();
    let total = summarize(&all, [f64::NAN; 3]);
    let per_command = grid
        .iter()
        .enumerate()
        .filter_map(|(k, &cmd)| {
            let idx: Vec<usize> = (k..n).step_by(grid.len()).collect();
            (!idx.is_empty()).then(|| summarize(&idx, cmd))
        })
        .collect();
    Ok(EvalMetrics {
        mean_reward: total.mean_reward,
        track_lin_vel_xy: Some(total.track_lin_vel_xy),
        track_ang_vel_z: Some(total.track_ang_vel_z),
        error_vel_xy: Some(total.error_vel_xy),
        error_vel_yaw: Some(total.error_vel_yaw),
        fall_fraction: Some(total.fall_fraction),
        mean_episode_length: mean(eps.iter().map(|e| f64::from(e.length))),
        per_command,
    })
}

fn eval_generic(
    task: &TaskConfig,
    policy: &mut InferencePolicy,
    args: &EvalArgs,
) -> Result<EvalMetrics> {
    let n = args.episodes;
    let task = match task {
        TaskConfig::Pendulum(c) => TaskConfig::Pendulum(randpol_pendulum::PendulumConfig {
            num_envs: n,
            ..c.clone()
        }),
        TaskConfig::Go2(_) => unreachable!("the Go2 task has its own protocol"),
    };
    let mut env = task.build()?;
    env.reset(args.seed, false);
    let a = env.spec().action_dim;
    let mut actions = vec![0.0f32; n * a];
    let mut returns = vec![0.0f64; n];
    let mut lengths = vec![0u64; n];
    let mut done = vec![false; n];
    for _ in 0..env.spec().max_episode_steps {
        policy.mean_actions(&env.buffers().obs, n, &mut actions);
        env.step(&actions);
        let b = env.buffers();
        for i in 0..n {
            if !done[i] {
                returns[i] += f64::from(b.rewards[i]);
                lengths[i] += 1;
                done[i] = b.terminated[i] != 0 || b.truncated[i] != 0;
            }
        }
    }
    Ok(EvalMetrics {
        mean_reward: mean(returns.iter().copied()),
        mean_episode_length: mean(lengths.iter().map(|&l| l as f64)),
        ..Default::default()
    })
}

fn print_table(result: &EvalResult) {
    let r = &result.metrics;
    let f = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |x| format!("{x:.3}"));
    println!(
        "evaluation of {} (iteration {}, {} episodes, seed {}, randomization {})",
        result.checkpoint,
        result.iteration,
        result.episodes,
        result.seed,
        if result.randomization { "on" } else { "off" }
    );
    println!();
    println!(
        "| mean reward | linear tracking | yaw tracking | forward-velocity error | yaw-rate error | falls | mean length |"
    );
    println!("|---|---|---|---|---|---|---|");
    println!(
        "| {:.3} | {} | {} | {} | {} | {} | {:.1} |",
        r.mean_reward,
        f(r.track_lin_vel_xy),
        f(r.track_ang_vel_z),
        f(r.error_vel_xy),
        f(r.error_vel_yaw),
        r.fall_fraction
            .map_or_else(|| "-".to_string(), |x| format!("{:.1}%", 100.0 * x)),
        r.mean_episode_length
    );
    if !r.per_command.is_empty() {
        println!();
        println!(
            "| vx | wz | episodes | mean reward | lin tracking | yaw tracking | xy error | yaw error | falls |"
        );
        println!("|---|---|---|---|---|---|---|---|---|");
        for c in &r.per_command {
            println!(
                "| {:.2} | {:.2} | {} | {:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {:.0}% |",
                c.command[0],
                c.command[2],
                c.episodes,
                c.mean_reward,
                c.track_lin_vel_xy,
                c.track_ang_vel_z,
                c.error_vel_xy,
                c.error_vel_yaw,
                100.0 * c.fall_fraction
            );
        }
    }
}
