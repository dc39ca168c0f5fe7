//! `randpol bench learn`: the learning phase of both paper presets on
//! synthetic rollouts. `randpol bench env`: Go2 env steps per second against
//! the bare physics floor, standing and walking. `randpol bench walk`: env
//! steps and wall-clock until a preset's seeds walk.

use anyhow::Result;
use clap::Subcommand;
use randpol_core::bench::{LearnBench, bench_learning_phase};

use std::path::{Path, PathBuf};

use crate::config::TrainConfig;
use crate::train::ConfigSource;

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
        /// What drives the robots: `zero` (the default pose, a standing
        /// robot) and `policy` (the walking floor: --policy's actions,
        /// replayed by the floor).
        #[arg(long, value_delimiter = ',', default_value = "zero,policy")]
        actions: Vec<String>,
        /// The exported policy (`randpol export`'s folder) of the walking rows.
        #[arg(long, default_value = "assets/policies/go2-flat-randpol/exported")]
        policy: PathBuf,
        /// Leg-joint dry friction (N m, `task.joint_frictionloss`) to
        /// measure at, each a row: 0.2 is the model's, 0 removes the
        /// solver's 12 friction rows.
        #[arg(long, value_delimiter = ',', default_value = "0.2")]
        joint_frictionloss: Vec<f64>,
        /// Print the rows as a JSON array instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Headless rendering speed (MuJoCo's offscreen GL; Mesa's software GL
    /// without a GPU) at 50 frames a simulated second, against the physics
    /// of the same seconds.
    Render {
        /// Terrains to render on (rough: the heightfield cropped around the
        /// robot, as `play` draws it).
        #[arg(long, value_enum, value_delimiter = ',', default_value = "flat,rough")]
        terrains: Vec<crate::play::Terrain>,
        /// Frame sizes, WIDTHxHEIGHT.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "320x240,640x480,1280x720"
        )]
        sizes: Vec<String>,
        /// Simulated seconds per size.
        #[arg(long, default_value_t = 4.0)]
        seconds: f64,
        /// The exported policy that walks during the frames.
        #[arg(long, default_value = "assets/policies/go2-flat-randpol/exported")]
        policy: PathBuf,
        /// Print the rows as a JSON array instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Data parallelism: R ranks of one thread (under mpirun) against one
    /// rank of R threads over the same envs, per preset; the communication
    /// of an iteration; the projected iteration time of the paper's 4096
    /// envs on 8, 64 and 512 cores over 1 and 10 Gb/s networks.
    Scale {
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "go2-rough-randpol-paper,go2-rough-ppo-paper"
        )]
        presets: Vec<String>,
        #[arg(long, default_value_t = 2)]
        ranks: usize,
        /// Envs in all (each rank simulates its share).
        #[arg(long, default_value_t = 256)]
        envs: usize,
        /// Iterations per layout; the first (warm-up) is dropped.
        #[arg(long, default_value_t = 8)]
        iterations: usize,
        /// A config override for every run, e.g. --set task.joint_frictionloss=0.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Parent folder of the measured runs.
        #[arg(long, default_value = "runs/bench-scale")]
        out: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Train seeds of a preset until each meets the walking criterion (or
    /// its runner.max_iterations ends) and report env steps, wall-clock
    /// and env steps/s to walking. Rerunning resumes and skips walked seeds.
    Walk {
        #[command(flatten)]
        source: ConfigSource,
        #[arg(long, default_value_t = 3)]
        seeds: u64,
        #[arg(long, default_value_t = 1)]
        first_seed: u64,
        /// Parent folder of the seeds' runs (default runs/bench-walk-<preset>);
        /// `walk.json` is written there too.
        #[arg(long)]
        out: Option<PathBuf>,
        /// The exported policy whose actions drive the walking floor that
        /// collection is compared with (as `bench env --actions policy`).
        #[arg(long, default_value = "assets/policies/go2-flat-randpol/exported")]
        policy: PathBuf,
        /// Print the JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
}

/// One seed of `bench walk`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct WalkRow {
    pub seed: u64,
    pub run_dir: PathBuf,
    pub walked: bool,
    /// Where it walked, or where it stopped.
    pub iteration: u64,
    pub env_steps: f64,
    pub wall_clock_s: f64,
    pub env_steps_per_s: f64,
    /// Over the last 100 episodes at that iteration: what the criterion
    /// read, so a seed that did not walk says how far it was.
    pub track_lin_vel_xy: Option<f64>,
    pub falls: Option<f64>,
    /// Rough variant: each tile kind's falls (`Terrain/falls_<kind>`),
    /// the mean of the [`LAST_ROWS`] iterations up to that one.
    pub falls_by_tile_kind: Vec<(String, f64)>,
    /// Collection's env steps per second, over the same iterations.
    pub collection_env_steps_per_s: Option<f64>,
    /// `collection_env_steps_per_s` over the walking floor's.
    pub collection_to_floor: Option<f64>,
    /// The policy's passes and sampling (`Perf/act_time`) as a share of
    /// collection, over the same iterations.
    pub act_share: Option<f64>,
}

/// Iterations averaged for [`WalkRow`]'s falls by tile kind and
/// collection figures.
const LAST_ROWS: usize = 20;

/// Env steps per timed block of a floor measurement on `envs` envs and
/// `threads` workers: about 0.5 s of physics at ~8k env steps/s per thread.
fn floor_block_steps(envs: usize, threads: usize) -> usize {
    (4096 * threads / envs.max(1)).clamp(1, 64)
}

/// The median of `v` (the mean of the middle two for an even count).
fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

fn bench_walk(
    source: ConfigSource,
    seeds: u64,
    first_seed: u64,
    out: Option<PathBuf>,
    policy: &Path,
    json: bool,
) -> Result<i32> {
    use crate::metrics::Metrics;
    use crate::report::WalkingCriterion;
    use randpol_core::log_keys::{
        ITERATION, PERF_ACT_TIME, PERF_COLLECTION_TIME, TIME_ELAPSED, TOTAL_STEPS,
    };
    let name = source
        .name()
        .ok_or_else(|| anyhow::anyhow!("bench walk needs --preset or --config"))?;
    let cfg = source.load(&[])?;
    let (Some(criterion), crate::tasks::TaskConfig::Go2(task)) =
        (WalkingCriterion::for_task(&cfg.task), &cfg.task)
    else {
        anyhow::bail!("bench walk: the walking criterion is defined for the Go2 tasks only");
    };
    // Loaded before training, so a wrong --policy fails at once.
    let mut floor_policy = ExportedPolicy::load(policy)?;
    let steps_per_iteration = (task.num_envs * cfg.algorithm.num_steps_per_env) as f64;
    let parent = out.unwrap_or_else(|| PathBuf::from(format!("runs/bench-walk-{name}")));
    let code = crate::sweep::run(crate::sweep::SweepArgs {
        source,
        seeds,
        first_seed,
        out: Some(parent.clone()),
        no_eval: true,
        eval_episodes: 0,
        log_interval: 10,
        until_walking: true,
    })?;
    if code != 0 {
        return Ok(code);
    }
    // The floor of the runs' own env count, threads, terrain and friction,
    // measured after training so that nothing else runs beside it.
    let threads = if task.threads == 0 {
        rayon::current_num_threads()
    } else {
        task.threads
    };
    let floor = randpol_go2::bench::measure_walking(
        task,
        floor_block_steps(task.num_envs, threads),
        5,
        &mut |o, a| floor_policy.act(o, a),
    )
    .map_err(anyhow::Error::msg)?;
    let mut rows = Vec::new();
    for seed in first_seed..first_seed + seeds {
        let dir = parent.join(format!("{name}-s{seed}"));
        let m = Metrics::read(&dir.join("metrics.csv"))?;
        let (walked, iteration, env_steps, secs) = match m.first_walking(&criterion) {
            Some(p) => (true, p.iteration, p.env_steps, p.seconds),
            None => (
                false,
                m.last(ITERATION).unwrap_or(0.0).round() as u64,
                m.last(TOTAL_STEPS).unwrap_or(0.0),
                m.last(TIME_ELAPSED).unwrap_or(0.0),
            ),
        };
        let at = m.row_of_iteration(iteration);
        let last = at.and_then(|i| m.last_episodes(i));
        let window = at.map(|i| i.saturating_sub(LAST_ROWS - 1)..=i);
        let mean = |key: &str| window.clone().and_then(|w| m.mean_of_rows(key, w));
        let falls_by_tile_kind = randpol_terrain::TileKind::ALL
            .iter()
            .filter_map(|&k| {
                mean(&randpol_go2::log_keys::terrain_falls(k)).map(|f| (k.name().to_string(), f))
            })
            .collect();
        let collection_time = mean(PERF_COLLECTION_TIME);
        let collection = collection_time.map(|c| steps_per_iteration / c);
        rows.push(WalkRow {
            seed,
            run_dir: dir,
            walked,
            iteration,
            env_steps,
            wall_clock_s: secs,
            env_steps_per_s: env_steps / secs.max(1e-9),
            track_lin_vel_xy: last.map(|l| l.track_lin_vel_xy),
            falls: last.map(|l| l.falls),
            falls_by_tile_kind,
            collection_env_steps_per_s: collection,
            collection_to_floor: collection.map(|c| c / floor.floor_env_steps_per_s),
            act_share: mean(PERF_ACT_TIME).zip(collection_time).map(|(a, c)| a / c),
        });
    }
    let walked: Vec<&WalkRow> = rows.iter().filter(|r| r.walked).collect();
    let all_walked = walked.len() == rows.len();
    // Medians over every seed only when each one walked: a seed that ran
    // out of budget has no time to walking to take the median of.
    let med = |f: fn(&WalkRow) -> f64| {
        all_walked
            .then(|| median(rows.iter().map(f).collect()))
            .flatten()
    };
    let summary = serde_json::json!({
        "preset": name,
        "host": host_model(),
        "threads": rayon::current_num_threads(),
        "criterion": {
            "lin_vel_x_max": criterion.lin_vel_x_max,
            "ang_vel_z_max": criterion.ang_vel_z_max,
            "min_tracking": criterion.min_tracking,
            "max_falls": criterion.max_falls,
        },
        "seeds": rows,
        "walked": walked.len(),
        "median_env_steps": med(|r| r.env_steps),
        "median_wall_clock_s": med(|r| r.wall_clock_s),
        "median_env_steps_per_s": med(|r| r.env_steps_per_s),
        "walking_floor": {
            "policy": policy,
            "env_steps_per_s": floor.floor_env_steps_per_s,
            "solver_iterations_per_mj_step": floor.floor_solver_iterations,
            "mean_contacts": floor.floor_mean_contacts,
        },
    });
    let text = serde_json::to_string_pretty(&summary)?;
    randpol_core::checkpoint::write_atomic(&parent.join("walk.json"), text.as_bytes())
        .map_err(|e| anyhow::anyhow!("cannot write {}/walk.json: {e}", parent.display()))?;
    if json {
        println!("{text}");
        return Ok(0);
    }
    println!();
    println!(
        "{name}: env steps and wall-clock to the walking criterion ({}; {} threads)",
        host_model(),
        rayon::current_num_threads()
    );
    println!();
    println!(
        "| seed | walked | iteration | env steps | wall-clock s | env steps/s | linear tracking | falls |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let opt = |v: Option<f64>, pct: bool| match v {
        Some(x) if pct => format!("{:.1}%", 100.0 * x),
        Some(x) => format!("{x:.3}"),
        None => "-".into(),
    };
    for r in &rows {
        println!(
            "| {} | {} | {} | {:.0} | {:.1} | {:.0} | {} | {} |",
            r.seed,
            if r.walked { "yes" } else { "no (budget ended)" },
            r.iteration,
            r.env_steps,
            r.wall_clock_s,
            r.env_steps_per_s,
            opt(r.track_lin_vel_xy, false),
            opt(r.falls, true)
        );
    }
    match (med(|r| r.env_steps), med(|r| r.wall_clock_s)) {
        (Some(steps), Some(secs)) => println!(
            "| median | {}/{} | | {steps:.0} | {secs:.1} | {:.0} | | |",
            walked.len(),
            rows.len(),
            med(|r| r.env_steps_per_s).unwrap_or(0.0)
        ),
        _ => println!(
            "| median | {}/{} | | - | - | - | | |",
            walked.len(),
            rows.len()
        ),
    }
    println!(
        "(linear tracking and falls: the last 100 episodes at that iteration; walking needs >= {:.2} and <= {:.0}%)",
        criterion.min_tracking,
        100.0 * criterion.max_falls
    );
    println!();
    println!(
        "collection against the walking floor ({:.0} env steps/s: physics alone under {}'s actions), mean of the {LAST_ROWS} iterations up to that one:",
        floor.floor_env_steps_per_s,
        policy.display()
    );
    for r in &rows {
        println!(
            "  seed {}: collection {} env steps/s, {} of the floor; the policy's passes {} of collection",
            r.seed,
            r.collection_env_steps_per_s
                .map_or("-".into(), |c| format!("{c:.0}")),
            opt(r.collection_to_floor, false),
            opt(r.act_share, true)
        );
    }
    if rows.iter().any(|r| !r.falls_by_tile_kind.is_empty()) {
        println!();
        println!("falls by tile kind, mean of the {LAST_ROWS} iterations up to that one:");
        for r in &rows {
            let parts: Vec<String> = r
                .falls_by_tile_kind
                .iter()
                .map(|(k, f)| format!("{k} {:.0}%", 100.0 * f))
                .collect();
            println!("  seed {}: {}", r.seed, parts.join(", "));
        }
    }
    println!();
    println!("written: {}", parent.join("walk.json").display());
    Ok(0)
}

/// The CPU model `lscpu` would name (from /proc/cpuinfo), for timings.
pub(crate) fn host_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

/// An exported policy on every env's observation row, one row at a time
/// (tract's graph takes `[1, 45]`): the walking rows' driver, and
/// `randpol play`'s for an export folder.
pub(crate) struct ExportedPolicy {
    onnx: randpol_deploy::OnnxPolicy,
}

impl ExportedPolicy {
    fn load(dir: &Path) -> Result<Self> {
        let deploy = randpol_go2_sdk::deploy_file::DeployConfig::load(dir.join("deploy.toml"))
            .map_err(|e| anyhow::anyhow!("--policy: {e}"))?;
        let onnx =
            randpol_deploy::OnnxPolicy::load(dir.join("policy.onnx"), deploy.observation.dim)
                .map_err(|e| anyhow::anyhow!("--policy: {e}"))?;
        Ok(Self { onnx })
    }

    pub(crate) fn new(onnx: randpol_deploy::OnnxPolicy) -> Self {
        Self { onnx }
    }

    pub(crate) fn act(&mut self, obs: &[f32], actions: &mut [f32]) -> Result<(), String> {
        use randpol_deploy::Policy;
        let d = self.onnx.obs_dim();
        for (o, a) in obs
            .chunks(d)
            .zip(actions.chunks_mut(randpol_go2::NUM_JOINTS))
        {
            self.onnx.act(o, a).map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}

/// Measures every (variant, envs, threads, actions) row.
#[allow(clippy::too_many_arguments)]
fn bench_env(
    variants: &[String],
    envs: &[usize],
    threads: &[usize],
    steps: usize,
    rounds: usize,
    actions: &[String],
    policy: &Path,
    frictionloss: &[f64],
    json: bool,
) -> Result<()> {
    use randpol_go2::{Go2TaskConfig, TaskVariant};
    for a in actions {
        if a != "zero" && a != "policy" {
            anyhow::bail!("--actions: unknown driver {a:?} (allowed: zero, policy)");
        }
    }
    let mut exported = if actions.iter().any(|a| a == "policy") {
        Some(ExportedPolicy::load(policy)?)
    } else {
        None
    };
    let mut rows = Vec::new();
    if !json {
        println!(
            "Go2 env steps/s against the physics floor (best of {rounds} blocks; zero: the default pose; policy: {})",
            policy.display()
        );
        println!();
        println!(
            "| variant | actions | joint frictionloss | envs | threads | env steps/s | floor env steps/s | ratio | floor mj_step/s | base z env/floor | contacts env/floor | floor contacts (mean) | floor solver iterations / mj_step |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    }
    for v in variants {
        let variant = match v.as_str() {
            "flat" => TaskVariant::Flat,
            "rough" => TaskVariant::Rough,
            other => anyhow::bail!("--variants: unknown variant {other:?} (allowed: flat, rough)"),
        };
        for &n in envs {
            for (&t, &fl) in threads
                .iter()
                .flat_map(|t| frictionloss.iter().map(move |f| (t, f)))
            {
                let cfg = Go2TaskConfig {
                    num_envs: n,
                    threads: t,
                    variant,
                    joint_frictionloss: fl,
                    ..Default::default()
                };
                let steps = if steps > 0 {
                    steps
                } else {
                    floor_block_steps(n, t)
                };
                for a in actions {
                    let r = match (a.as_str(), exported.as_mut()) {
                        ("policy", Some(p)) => {
                            randpol_go2::bench::measure_walking(&cfg, steps, rounds, &mut |o, a| {
                                p.act(o, a)
                            })
                        }
                        _ => randpol_go2::bench::measure(&cfg, steps, rounds),
                    }
                    .map_err(anyhow::Error::msg)?;
                    if !json {
                        println!(
                            "| {} | {} | {} | {} | {} | {:.0} | {:.0} | {:.3} | {:.0} | {:.3}/{:.3} | {:.1}/{:.1} | {:.2} | {:.2} |",
                            r.variant,
                            r.actions,
                            r.joint_frictionloss,
                            r.envs,
                            r.threads,
                            r.env_steps_per_s,
                            r.floor_env_steps_per_s,
                            r.ratio,
                            r.floor_mj_steps_per_s,
                            r.env_base_z,
                            r.floor_base_z,
                            r.env_contacts,
                            r.floor_contacts,
                            r.floor_mean_contacts,
                            r.floor_solver_iterations
                        );
                    }
                    rows.push(r);
                }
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

fn bench_render(
    terrains: &[crate::play::Terrain],
    sizes: &[String],
    seconds: f64,
    policy: &Path,
    json: bool,
) -> Result<i32> {
    let parsed = sizes
        .iter()
        .map(|s| {
            s.split_once('x')
                .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
                .ok_or_else(|| anyhow::anyhow!("--sizes: {s:?} is not WIDTHxHEIGHT (e.g. 640x480)"))
        })
        .collect::<Result<Vec<(usize, usize)>>>()?;
    if !(seconds.is_finite() && seconds > 0.0) {
        anyhow::bail!("--seconds must be positive, not {seconds}");
    }
    let rows = crate::play::bench_render(policy, terrains, &parsed, seconds)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(0);
    }
    let gl_threads = std::env::var("LP_NUM_THREADS").unwrap_or_else(|_| "default".into());
    println!(
        "Headless rendering at 50 frames per simulated second ({}; LP_NUM_THREADS {gl_threads})",
        host_model()
    );
    println!();
    println!(
        "| terrain | size | frames | render s | ms / frame | frames / s | sim s per wall s (render) | env step s | bare mj_step s | render / mj_step |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        println!(
            "| {} | {}x{} | {} | {:.2} | {:.1} | {:.1} | {:.2} | {:.3} | {:.3} | {:.0} |",
            r.terrain,
            r.width,
            r.height,
            r.frames,
            r.render_s,
            r.ms_per_frame,
            r.frames as f64 / r.render_s,
            r.realtime_factor,
            r.simulate_s,
            r.mj_step_s,
            r.render_s / r.mj_step_s
        );
    }
    Ok(0)
}

pub fn run(cmd: BenchCommand) -> Result<i32> {
    match cmd {
        BenchCommand::Scale {
            presets,
            ranks,
            envs,
            iterations,
            overrides,
            out,
            json,
        } => crate::bench_scale::run(&presets, ranks, envs, iterations, &overrides, &out, json),
        BenchCommand::Render {
            terrains,
            sizes,
            seconds,
            policy,
            json,
        } => bench_render(&terrains, &sizes, seconds, &policy, json),
        BenchCommand::Walk {
            source,
            seeds,
            first_seed,
            out,
            policy,
            json,
        } => bench_walk(source, seeds, first_seed, out, &policy, json),
        BenchCommand::Env {
            variants,
            envs,
            threads,
            steps,
            rounds,
            actions,
            policy,
            joint_frictionloss,
            json,
        } => bench_env(
            &variants,
            &envs,
            &threads,
            steps,
            rounds,
            &actions,
            &policy,
            &joint_frictionloss,
            json,
        )
        .map(|()| 0),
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
            Ok(0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::median;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(vec![]), None);
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), Some(2.5));
    }
}
