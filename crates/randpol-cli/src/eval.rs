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
//!   buckets, reset pose, pushes, the actuator's parts, observation noise)
//!   unless `--no-randomization`, which switches all of it off. `--set
//!   task.KEY=VALUE` changes the task the policy is played on (say, a
//!   policy trained without the actuator randomization evaluated with it);
//!   only `task.` keys, since the rest shapes the checkpoint itself.
//! - Metrics, per episode as training logs them, then averaged over
//!   episodes: return, `track_lin_vel_xy` and `track_ang_vel_z` (weighted
//!   sum / 20 s), `error_vel_xy` = mean |cmd_xy - v_xy|, `error_vel_yaw` =
//!   mean |cmd_wz - w_z|; plus the fall fraction and the mean length.
//!
//! - Terrain (rough variant): each env's level is drawn as training starts
//!   them, uniform in [0, `max_init_level`], unless `--terrain-levels all`
//!   spreads them uniformly over every row, as Isaac Lab's play configs do;
//!   the levels stay fixed for the episode. The falls, tracking and return
//!   are also broken down by the tile kind of the env's column and by level.
//!
//! Other tasks (the pendulum) report the mean return of one episode per env.

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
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
    /// Where to write the JSON (default: eval.json in the run directory;
    /// eval-all-levels.json with `--terrain-levels all`, eval-set.json
    /// with `--set`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Rough variant: the levels the episodes are played on.
    #[arg(long, value_enum, default_value_t = TerrainLevels::Start)]
    pub terrain_levels: TerrainLevels,
    /// Change a task key for the evaluation, e.g. --set
    /// task.randomization.kp_scale=true (repeatable; `task.` keys only, and
    /// not `task.num_envs` or `task.commands.*`, which the protocol sets).
    #[arg(long = "set", value_name = "task.KEY=VALUE")]
    pub set: Vec<String>,
}

/// Which terrain levels a rough evaluation plays on.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TerrainLevels {
    /// Where training starts its envs: uniform in [0, max_init_level].
    Start,
    /// Uniform over every row of the map.
    All,
}

/// Averages over the episodes played on one tile kind or one level.
#[derive(Debug, Clone, Serialize, Default)]
pub struct TerrainResult {
    /// The tile kind (`flat`, `random_rough`, ...) or `level <k>`.
    pub name: String,
    pub episodes: usize,
    pub mean_level: f64,
    pub mean_reward: f64,
    pub track_lin_vel_xy: f64,
    pub track_ang_vel_z: f64,
    pub fall_fraction: f64,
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
    /// The `--set` changes to the run's task, when there were any.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub task_overrides: Vec<String>,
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
    /// Rough variant: the levels played on, and the results by the tile
    /// kind of the env's column and by level.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub terrain_levels: Option<TerrainLevels>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub per_tile_kind: Vec<TerrainResult>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub per_level: Vec<TerrainResult>,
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
    checkpoint_config_with(path, &[])
}

/// [`checkpoint_config`] with `task.KEY=VALUE` changes applied; any other
/// key is refused, since the algorithm and model keys shape the
/// checkpoint's tensors.
pub fn checkpoint_config_with(path: &Path, task_overrides: &[String]) -> Result<TrainConfig> {
    if let Some(bad) = task_overrides.iter().find(|o| !o.starts_with("task.")) {
        bail!(
            "--set {bad}: an evaluation may change only the task (task.KEY=VALUE); \
             the other keys describe the trained checkpoint"
        );
    }
    // The protocol sets these itself (one env per episode, held commands).
    for fixed in ["task.num_envs", "task.commands."] {
        if let Some(bad) = task_overrides.iter().find(|o| o.starts_with(fixed)) {
            bail!(
                "--set {bad}: the evaluation protocol fixes {fixed}* (see `randpol eval --help`)"
            );
        }
    }
    let text = checkpoint::read_config(path)?;
    TrainConfig::from_toml(
        &text,
        &format!("the config stored in {}", path.display()),
        task_overrides,
    )
}

pub fn run(args: EvalArgs) -> Result<EvalResult> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let switched_back_off = |o: &&String| {
        o.starts_with("task.randomization.") || o.starts_with("task.observation_noise")
    };
    if let Some(bad) = args.set.iter().find(switched_back_off)
        && args.no_randomization
    {
        bail!("--set {bad} with --no-randomization: the flag would switch it off again");
    }
    let (ckpt, run_dir) = resolve(&args.target)?;
    let cfg = checkpoint_config_with(&ckpt, &args.set)?;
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
        task_overrides: args.set.clone(),
        metrics,
    };

    print_table(&result);
    let out = args.out.clone().unwrap_or_else(|| {
        run_dir
            .unwrap_or_else(|| ckpt.parent().map(Path::to_path_buf).unwrap_or_default())
            .join(match args.terrain_levels {
                // Not eval.json: the report's Table I reads that one, and
                // it is the protocol on the run's own task, on the levels
                // training starts on.
                _ if !args.set.is_empty() => "eval-set.json",
                TerrainLevels::Start => "eval.json",
                TerrainLevels::All => "eval-all-levels.json",
            })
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
    let rough = task.variant == randpol_go2::TaskVariant::Rough;
    let mut task = task.clone();
    if args.terrain_levels == TerrainLevels::All {
        if !rough {
            bail!("--terrain-levels all: this run's task is not the rough variant");
        }
        task.terrain.max_init_level = task.terrain.num_rows.saturating_sub(1);
    }
    let mut env = go2_grid_env(&task, n, args.seed, args.no_randomization)?;
    // Read before the first step: the curriculum moves an env's level when
    // its episode ends.
    let tiles: Vec<randpol_terrain::Tile> = (0..n).filter_map(|i| env.terrain_tile(i)).collect();
    let eps = first_episodes(&mut env, |obs, actions| {
        policy.mean_actions(obs, n, actions)
    })?;
    let grid = eval_grid();
    let all: Vec<usize> = (0..n).collect();
    let total = summarize(&eps, &all, [f64::NAN; 3]);
    let per_command = grid
        .iter()
        .enumerate()
        .filter_map(|(k, &cmd)| {
            let idx: Vec<usize> = (k..n).step_by(grid.len()).collect();
            (!idx.is_empty()).then(|| summarize(&eps, &idx, cmd))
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
        terrain_levels: rough.then_some(args.terrain_levels),
        // Kinds alphabetically; levels by number ("level 10" after "level 9").
        per_tile_kind: terrain_groups(&tiles, &eps, |t| (0, t.kind.name().to_string())),
        per_level: terrain_groups(&tiles, &eps, |t| (t.row, format!("level {}", t.row))),
    })
}

/// The means over the episodes `idx` of `eps`, as one command's row.
fn summarize(
    eps: &[randpol_go2::env::EpisodeSummary],
    idx: &[usize],
    command: [f64; 3],
) -> CommandResult {
    let term = |i: usize, name: &str| eps[i].reward_term(name).unwrap_or(f64::NAN);
    CommandResult {
        command,
        episodes: idx.len(),
        mean_reward: mean(idx.iter().map(|&i| eps[i].episode_return)),
        track_lin_vel_xy: mean(idx.iter().map(|&i| term(i, "track_lin_vel_xy"))),
        track_ang_vel_z: mean(idx.iter().map(|&i| term(i, "track_ang_vel_z"))),
        error_vel_xy: mean(idx.iter().map(|&i| eps[i].error_vel_xy)),
        error_vel_yaw: mean(idx.iter().map(|&i| eps[i].error_vel_yaw)),
        fall_fraction: mean(
            idx.iter()
                .map(|&i| f64::from(u8::from(eps[i].causes.fell()))),
        ),
    }
}

/// Results grouped by `key` of each episode's tile, a sort key and the
/// group's name, in sort-key order; empty off the terrain.
fn terrain_groups(
    tiles: &[randpol_terrain::Tile],
    eps: &[randpol_go2::env::EpisodeSummary],
    key: impl Fn(&randpol_terrain::Tile) -> (usize, String),
) -> Vec<TerrainResult> {
    let mut groups: std::collections::BTreeMap<(usize, String), Vec<usize>> = Default::default();
    for (i, t) in tiles.iter().enumerate() {
        groups.entry(key(t)).or_default().push(i);
    }
    groups
        .into_iter()
        .map(|((_, name), idx)| {
            let r = summarize(eps, &idx, [f64::NAN; 3]);
            TerrainResult {
                name,
                episodes: r.episodes,
                mean_level: mean(idx.iter().map(|&i| tiles[i].row as f64)),
                mean_reward: r.mean_reward,
                track_lin_vel_xy: r.track_lin_vel_xy,
                track_ang_vel_z: r.track_ang_vel_z,
                fall_fraction: r.fall_fraction,
            }
        })
        .collect()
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
    if !result.task_overrides.is_empty() {
        println!("task changed: {}", result.task_overrides.join(", "));
    }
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
    if let Some(levels) = r.terrain_levels {
        println!();
        println!(
            "terrain levels: {}",
            match levels {
                TerrainLevels::Start => "where training starts (uniform in 0..=max_init_level)",
                TerrainLevels::All => "uniform over every row",
            }
        );
        println!();
        println!(
            "| tile kind / level | episodes | mean level | mean reward | lin tracking | yaw tracking | falls |"
        );
        println!("|---|---|---|---|---|---|---|");
        for t in r.per_tile_kind.iter().chain(&r.per_level) {
            println!(
                "| {} | {} | {:.2} | {:.2} | {:.3} | {:.3} | {:.0}% |",
                t.name,
                t.episodes,
                t.mean_level,
                t.mean_reward,
                t.track_lin_vel_xy,
                t.track_ang_vel_z,
                100.0 * t.fall_fraction
            );
        }
    }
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
