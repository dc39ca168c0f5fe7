//! `randpol report RUN_DIR... [--out DIR]`: the paper's Table I (the last 100
//! episodes) and Table II (cost and size), mean and sample std across seeds
//! per method (PPO; RANDPOL with the paper's random-feature critic; RANDPOL
//! with a trained MLP critic), plus the learning-curve figures with a 95% confidence band.
//!
//! Conventions the tables follow:
//! - The std is the sample std (n - 1) across runs; with one run there is
//!   none, shown as `-` in Markdown and an empty cell in CSV.
//! - Table I's tracking and error columns pool the trailing iterations,
//!   weighted by the episodes each finished, until at least 100 episodes are
//!   covered; the row that crosses 100 counts whole, since which of its
//!   episodes came last is not logged.
//! - CSV files hold full-precision numbers without thousands separators; the
//!   Markdown rounds as the paper does.
//! - Counts that differ between the runs of one group (say, mixed model
//!   sizes) show as `min to max`.

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use plotters::coord::Shift;
use plotters::prelude::*;
use randpol_core::config::{AlgorithmKind, CriticFit, RandpolCritic};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};
use std::sync::OnceLock;

use crate::config::{ModelSize, TrainConfig};
use crate::group_thousands;

#[derive(Args, Debug, Clone)]
pub struct ReportArgs {
    /// Run directories written by `randpol train` (any mix of algorithms and seeds).
    #[arg(required = true, value_name = "RUN_DIR")]
    pub run_dirs: Vec<PathBuf>,
    /// Output folder (default: <common parent of the run dirs>/report, or ./report).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// How many finished episodes Table I summarizes, as in the paper.
pub const LAST_EPISODES: f64 = 100.0;
/// Pixel size of reward.png, track_lin_vel.png and track_ang_vel.png.
pub const FIGURE_SIZE: (u32, u32) = (1200, 750);
/// Pixel size of curriculum.png (two panels side by side).
pub const CURRICULUM_FIGURE_SIZE: (u32, u32) = (1600, 650);
/// Overrides the font search: a path to a .ttf file.
pub const FONT_ENV: &str = "RANDPOL_FONT";

const EPISODES: &str = "Train/episodes";
const MEAN_REWARD: &str = "Train/mean_reward";
const LIN_VEL_MAX: &str = "Curriculum/lin_vel_x_max";
const ANG_VEL_MAX: &str = "Curriculum/ang_vel_z_max";

/// Table I's columns: heading, metrics.csv column, CSV / eval.json name.
pub const TABLE1_METRICS: [(&str, &str, &str); 5] = [
    ("mean reward", MEAN_REWARD, "mean_reward"),
    (
        "track_lin_vel_xy",
        "Episode_Reward/track_lin_vel_xy",
        "track_lin_vel_xy",
    ),
    (
        "track_ang_vel_z",
        "Episode_Reward/track_ang_vel_z",
        "track_ang_vel_z",
    ),
    ("error_vel_xy", "Metrics/error_vel_xy", "error_vel_xy"),
    ("error_vel_yaw", "Metrics/error_vel_yaw", "error_vel_yaw"),
];

// ---------------------------------------------------------------------------
// metrics.csv

/// A run's `metrics.csv`: one row per iteration, `None` for an empty cell.
#[derive(Debug, Clone)]
pub struct Metrics {
    columns: Vec<String>,
    rows: Vec<Vec<Option<f64>>>,
}

impl Metrics {
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses the CSV that `randpol train` writes (`origin` names it in errors).
    pub fn parse(text: &str, origin: &str) -> Result<Self> {
        let mut lines = text.lines().filter(|l| !l.trim().is_empty());
        let header = lines
            .next()
            .ok_or_else(|| anyhow!("{origin} is empty (no header row, no iterations)"))?;
        let columns: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
        if !columns.iter().any(|c| c == "iteration") {
            bail!("{origin}: the header has no `iteration` column");
        }
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != columns.len() {
                bail!(
                    "{origin}, line {}: {} cells, the header has {}",
                    i + 2,
                    cells.len(),
                    columns.len()
                );
            }
            let row = cells
                .iter()
                .zip(&columns)
                .map(|(cell, col)| {
                    let cell = cell.trim();
                    if cell.is_empty() {
                        return Ok(None);
                    }
                    cell.parse::<f64>().map(Some).map_err(|_| {
                        anyhow!(
                            "{origin}, line {}: `{cell}` in {col} is not a number",
                            i + 2
                        )
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            rows.push(row);
        }
        if rows.is_empty() {
            bail!("{origin} has a header but no iterations");
        }
        let m = Metrics { columns, rows };
        if m.rows.iter().any(|r| m.cell(r, "iteration").is_none()) {
            bail!("{origin}: a row has no iteration number");
        }
        Ok(m)
    }

    fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    fn cell(&self, row: &[Option<f64>], name: &str) -> Option<f64> {
        row[self.column(name)?]
    }

    pub fn num_rows(&self) -> usize {
        self.rows.len()
    }

    /// The value of `name` in the last row that has one.
    pub fn last(&self, name: &str) -> Option<f64> {
        let c = self.column(name)?;
        self.rows.iter().rev().find_map(|r| r[c])
    }

    /// Mean of `name` over every row that has it.
    pub fn mean(&self, name: &str) -> Option<f64> {
        let c = self.column(name)?;
        let v: Vec<f64> = self.rows.iter().filter_map(|r| r[c]).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }

    /// `name` over the last 100 finished episodes: each row holds the mean
    /// over the episodes that ended in its iteration, so trailing rows are
    /// pooled with their episode counts as weights. Without an episode count
    /// column the last logged value stands in.
    pub fn last_episodes_mean(&self, name: &str) -> Option<f64> {
        let c = self.column(name)?;
        let Some(e) = self.column(EPISODES) else {
            return self.last(name);
        };
        let (mut sum, mut weight) = (0.0, 0.0);
        for row in self.rows.iter().rev() {
            let (Some(v), Some(n)) = (row[c], row[e]) else {
                continue;
            };
            if n <= 0.0 {
                continue;
            }
            sum += v * n;
            weight += n;
            if weight >= LAST_EPISODES {
                break;
            }
        }
        (weight > 0.0).then(|| sum / weight)
    }

    /// The first iteration at which a run meets the walking criterion:
    /// the command curriculum at its limits and, over the last 100 episodes
    /// up to that row, `track_lin_vel_xy` at least `min_tracking` and at
    /// most `max_falls` of the episodes ending in anything but a time-out.
    pub fn first_walking(&self, c: &WalkingCriterion) -> Option<WalkingPoint> {
        let col = |n: &str| self.column(n);
        let (vx, wz) = (
            col("Curriculum/lin_vel_x_max")?,
            col("Curriculum/ang_vel_z_max")?,
        );
        let (lin, out, eps) = (
            col("Episode_Reward/track_lin_vel_xy")?,
            col("Episode_Termination/time_out")?,
            col(EPISODES)?,
        );
        for i in 0..self.rows.len() {
            let row = &self.rows[i];
            let at_limits = row[vx].is_some_and(|v| v >= c.lin_vel_x_max - 1e-9)
                && row[wz].is_some_and(|v| v >= c.ang_vel_z_max - 1e-9);
            if !at_limits {
                continue;
            }
            let (mut sum_lin, mut sum_out, mut weight) = (0.0, 0.0, 0.0);
            for r in self.rows[..=i].iter().rev() {
                let (Some(l), Some(o), Some(n)) = (r[lin], r[out], r[eps]) else {
                    continue;
                };
                if n <= 0.0 {
                    continue;
                }
                sum_lin += l * n;
                sum_out += o * n;
                weight += n;
                if weight >= LAST_EPISODES {
                    break;
                }
            }
            if weight > 0.0
                && sum_lin / weight >= c.min_tracking
                && 1.0 - sum_out / weight <= c.max_falls
            {
                return Some(WalkingPoint {
                    iteration: self.cell(row, "iteration")?.round() as u64,
                    env_steps: self.cell(row, "total_steps")?,
                    seconds: self.cell(row, "time_elapsed")?,
                });
            }
        }
        None
    }

    /// `(env steps, value)` of every row that has `name`. Curves are drawn
    /// against env steps, not iterations, because RANDPOL's and PPO's
    /// iterations collect different numbers of steps (50 vs 24 per env).
    pub fn series(&self, name: &str) -> Vec<(u64, f64)> {
        let Some(c) = self.column(name) else {
            return Vec::new();
        };
        self.rows
            .iter()
            .filter_map(|r| Some((self.cell(r, "total_steps")?.round() as u64, r[c]?)))
            .collect()
    }
}

/// What "walking" means for a training run (docs/results.md): the
/// curriculum's limits reached, tracking and falls over the last 100 episodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkingCriterion {
    pub lin_vel_x_max: f64,
    pub ang_vel_z_max: f64,
    pub min_tracking: f64,
    pub max_falls: f64,
}

impl WalkingCriterion {
    /// For a Go2 run: its own command limits, linear tracking 1.2 (0.8 of
    /// the term's 1.5, the promotion threshold) and falls under 5%.
    pub fn for_task(task: &crate::tasks::TaskConfig) -> Option<Self> {
        match task {
            crate::tasks::TaskConfig::Go2(c) => Some(Self {
                lin_vel_x_max: c.commands.lin_vel_x_limit[1],
                ang_vel_z_max: c.commands.ang_vel_z_limit[1],
                min_tracking: 1.2,
                max_falls: 0.05,
            }),
            _ => None,
        }
    }
}

/// Where a run first met the walking criterion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkingPoint {
    pub iteration: u64,
    pub env_steps: f64,
    pub seconds: f64,
}

// ---------------------------------------------------------------------------
// Runs and groups

/// One run directory, read.
#[derive(Debug, Clone)]
pub struct Run {
    pub dir: PathBuf,
    pub method: Method,
    pub size: ModelSize,
    pub metrics: Metrics,
    /// `eval.json`'s values in [`TABLE1_METRICS`] order, when the file parses.
    pub eval: Option<[Option<f64>; 5]>,
    /// Every `algorithm.*` and `model.*` setting, key to value: what runs
    /// of one method must share for their seeds to be pooled.
    pub recipe: BTreeMap<String, String>,
    /// The walking criterion of its task (Go2 runs only), and where it was met.
    pub walking: Option<(WalkingCriterion, Option<WalkingPoint>)>,
}

/// The `algorithm` and `model` tables of a config, `section.key` to value.
fn recipe_of(cfg: &TrainConfig) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    if let Ok(t) = cfg.to_toml().parse::<toml::Table>() {
        for section in ["algorithm", "model"] {
            if let Some(toml::Value::Table(st)) = t.get(section) {
                for (k, v) in st {
                    out.insert(format!("{section}.{k}"), v.to_string());
                }
            }
        }
    }
    out
}

impl Run {
    pub fn load(dir: &Path) -> Result<Self> {
        if !dir.is_dir() {
            bail!("{} is not a directory", dir.display());
        }
        let config = dir.join("config.toml");
        let metrics = dir.join("metrics.csv");
        for f in [&config, &metrics] {
            if !f.is_file() {
                bail!(
                    "{} not found: {} does not look like a run directory written by `randpol train`",
                    f.display(),
                    dir.display()
                );
            }
        }
        let cfg = TrainConfig::load(None, Some(&config), &[])?;
        let metrics = Metrics::read(&metrics)?;
        Ok(Run {
            dir: dir.to_path_buf(),
            method: Method::of(
                cfg.algorithm.kind,
                cfg.model.randpol_critic,
                cfg.algorithm.critic_fit,
            ),
            size: cfg.model_size(),
            eval: read_eval(&dir.join("eval.json")),
            recipe: recipe_of(&cfg),
            walking: WalkingCriterion::for_task(&cfg.task).map(|c| (c, metrics.first_walking(&c))),
            metrics,
        })
    }

    /// Table I's five values for this run.
    pub fn table1(&self) -> [Option<f64>; 5] {
        TABLE1_METRICS.map(|(_, col, _)| {
            if col == MEAN_REWARD {
                // Already a mean over the last 100 episodes, kept by the runner.
                self.metrics.last(col)
            } else {
                self.metrics.last_episodes_mean(col)
            }
        })
    }
}

/// `eval.json` is optional and written by another command; one that is
/// missing or does not parse is left out of the report, not an error.
fn read_eval(path: &Path) -> Option<[Option<f64>; 5]> {
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let obj = v.as_object()?;
    Some(TABLE1_METRICS.map(|(_, _, key)| obj.get(key).and_then(|x| x.as_f64())))
}

/// What a report compares: the algorithm, and for RANDPOL its critic (the
/// paper's random features or a trained MLP), in table order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// RANDPOL with its critic readout solved in closed form (the authors' recipe).
    RandpolClosedForm,
    Randpol,
    RandpolMlpCritic,
    Ppo,
}

impl Method {
    pub const ALL: [Method; 4] = [
        Method::RandpolClosedForm,
        Method::Randpol,
        Method::RandpolMlpCritic,
        Method::Ppo,
    ];

    pub fn of(kind: AlgorithmKind, critic: RandpolCritic, critic_fit: CriticFit) -> Self {
        match (kind, critic, critic_fit) {
            (AlgorithmKind::Ppo, _, _) => Method::Ppo,
            (AlgorithmKind::Randpol, RandpolCritic::RandomFeatures, CriticFit::Ridge) => {
                Method::RandpolClosedForm
            }
            (AlgorithmKind::Randpol, RandpolCritic::RandomFeatures, CriticFit::Sgd) => {
                Method::Randpol
            }
            (AlgorithmKind::Randpol, RandpolCritic::Mlp, _) => Method::RandpolMlpCritic,
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Method::RandpolClosedForm => "RANDPOL (closed-form critic)",
            Method::Randpol => "RANDPOL",
            Method::RandpolMlpCritic => "RANDPOL (MLP critic)",
            Method::Ppo => "PPO",
        }
    }

    fn colour(self) -> RGBColor {
        match self {
            Method::RandpolClosedForm => RGBColor(148, 103, 189),
            Method::Randpol => RGBColor(31, 119, 180),
            Method::RandpolMlpCritic => RGBColor(44, 160, 44),
            Method::Ppo => RGBColor(214, 96, 20),
        }
    }
}

/// The runs of one method, in command-line order.
#[derive(Debug, Clone)]
pub struct Group {
    pub method: Method,
    pub runs: Vec<Run>,
}

/// Mean and sample std of a set of values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stat {
    pub n: usize,
    pub mean: f64,
    /// `None` for a single value.
    pub std: Option<f64>,
}

impl Stat {
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Stat> {
        let v: Vec<f64> = values.into_iter().collect();
        if v.is_empty() {
            return None;
        }
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let std = (n > 1)
            .then(|| (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt());
        Some(Stat { n, mean, std })
    }

    /// Half-width of the 95% confidence interval of the mean.
    pub fn ci95(&self) -> Option<f64> {
        let std = self.std?;
        Some(t_975(self.n - 1) * std / (self.n as f64).sqrt())
    }
}

/// Table II's numbers for one group.
#[derive(Debug, Clone, PartialEq)]
pub struct CostRow {
    pub seeds: usize,
    /// Seconds per iteration: each run's mean over its iterations, then across runs.
    pub learning_time: Option<Stat>,
    /// The same without the bootstrap value pass and GAE (the RANDPOL
    /// authors' definition), for runs that logged `Perf/returns_time`.
    pub learning_time_no_gae: Option<Stat>,
    pub trainable: Vec<u64>,
    pub total: Vec<u64>,
    pub iterations: Vec<u64>,
    pub env_steps: Vec<u64>,
    /// Seconds, the last row's `time_elapsed`.
    pub wall_clock: Option<Stat>,
}

impl Group {
    pub fn label(&self) -> &'static str {
        self.method.label()
    }

    /// Table I: mean and std across runs of each run's last-100-episode values.
    pub fn table1(&self) -> [Option<Stat>; 5] {
        let per_run: Vec<[Option<f64>; 5]> = self.runs.iter().map(Run::table1).collect();
        std::array::from_fn(|i| Stat::of(per_run.iter().filter_map(|r| r[i])))
    }

    /// The evaluation table's values, over the runs that have an `eval.json`.
    pub fn eval(&self) -> (usize, [Option<Stat>; 5]) {
        let per_run: Vec<[Option<f64>; 5]> = self.runs.iter().filter_map(|r| r.eval).collect();
        (
            per_run.len(),
            std::array::from_fn(|i| Stat::of(per_run.iter().filter_map(|r| r[i]))),
        )
    }

    pub fn cost(&self) -> CostRow {
        let last = |col: &str| -> Vec<u64> {
            self.runs
                .iter()
                .filter_map(|r| r.metrics.last(col))
                .map(|x| x.round() as u64)
                .collect()
        };
        CostRow {
            seeds: self.runs.len(),
            learning_time: Stat::of(
                self.runs
                    .iter()
                    .filter_map(|r| r.metrics.mean("Perf/learning_time")),
            ),
            learning_time_no_gae: Stat::of(self.runs.iter().filter_map(|r| {
                Some(r.metrics.mean("Perf/learning_time")? - r.metrics.mean("Perf/returns_time")?)
            })),
            trainable: self.runs.iter().map(|r| r.size.trainable as u64).collect(),
            total: self.runs.iter().map(|r| r.size.total as u64).collect(),
            iterations: last("iteration"),
            env_steps: last("total_steps"),
            wall_clock: Stat::of(
                self.runs
                    .iter()
                    .filter_map(|r| r.metrics.last("time_elapsed")),
            ),
        }
    }

    /// Per env-step count, the mean of `column` across the runs that logged
    /// it there, with a 95% band where at least two did. Seeds of one group
    /// share envs and steps per iteration, so their rows line up.
    pub fn curve(&self, column: &str) -> Vec<CurvePoint> {
        let mut at: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
        for run in &self.runs {
            for (steps, v) in run.metrics.series(column) {
                at.entry(steps).or_default().push(v);
            }
        }
        at.into_iter()
            .map(|(steps, v)| {
                let s = Stat::of(v).expect("every entry holds a value");
                CurvePoint {
                    env_steps: steps,
                    n: s.n,
                    mean: s.mean,
                    half_width: s.ci95(),
                }
            })
            .collect()
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    pub env_steps: u64,
    pub n: usize,
    pub mean: f64,
    /// `t_{0.975, n-1} * std / sqrt(n)`; `None` for a single run.
    pub half_width: Option<f64>,
}

/// The 0.975 quantile of Student's t with `df` degrees of freedom.
pub fn t_975(df: usize) -> f64 {
    // Exact to 9 decimals for small df, where the band is most sensitive;
    // beyond, the Cornish-Fisher expansion around the normal quantile is
    // within 2e-6 of the exact value.
    const TABLE: [f64; 30] = [
        12.706204736,
        4.302652730,
        3.182446305,
        2.776445105,
        2.570581836,
        2.446911851,
        2.364624252,
        2.306004135,
        2.262157163,
        2.228138852,
        2.200985160,
        2.178812830,
        2.160368656,
        2.144786688,
        2.131449546,
        2.119905299,
        2.109815578,
        2.100922040,
        2.093024054,
        2.085963447,
        2.079613845,
        2.073873068,
        2.068657610,
        2.063898562,
        2.059538553,
        2.055529439,
        2.051830516,
        2.048407142,
        2.045229642,
        2.042272456,
    ];
    assert!(df >= 1, "a t quantile needs at least one degree of freedom");
    if df <= TABLE.len() {
        return TABLE[df - 1];
    }
    let z: f64 = 1.959963984540054;
    let v = df as f64;
    z + (z.powi(3) + z) / (4.0 * v)
        + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * v * v)
        + (3.0 * z.powi(7) + 19.0 * z.powi(5) + 17.0 * z.powi(3) - 15.0 * z) / (384.0 * v.powi(3))
}

// ---------------------------------------------------------------------------
// The report

#[derive(Debug, Clone)]
pub struct Report {
    /// RANDPOL first, then PPO; algorithms without runs are left out.
    pub groups: Vec<Group>,
}

impl Group {
    /// The settings on which this group's runs disagree (empty when they
    /// are seeds of one recipe).
    pub fn differing_settings(&self) -> Vec<String> {
        let first = &self.runs[0].recipe;
        let mut keys = BTreeSet::new();
        for r in &self.runs[1..] {
            for k in first.keys().chain(r.recipe.keys()) {
                if first.get(k) != r.recipe.get(k) {
                    keys.insert(k.clone());
                }
            }
        }
        keys.into_iter().collect()
    }
}

/// A table in two renderings: rounded for Markdown, full precision for CSV.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub title: String,
    pub md_header: Vec<String>,
    pub md_rows: Vec<Vec<String>>,
    pub csv_header: Vec<String>,
    pub csv_rows: Vec<Vec<String>>,
}

impl Table {
    pub fn markdown(&self) -> String {
        let mut s = format!("## {}\n\n", self.title);
        let line = |cells: &[String]| format!("| {} |\n", cells.join(" | "));
        s.push_str(&line(&self.md_header));
        s.push_str(&line(&vec!["---".to_string(); self.md_header.len()]));
        for r in &self.md_rows {
            s.push_str(&line(r));
        }
        s
    }

    pub fn csv(&self) -> String {
        let line = |cells: &[String]| {
            let quoted: Vec<String> = cells.iter().map(|c| csv_field(c)).collect();
            format!("{}\n", quoted.join(","))
        };
        let mut s = line(&self.csv_header);
        for r in &self.csv_rows {
            s.push_str(&line(r));
        }
        s
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn md_stat(s: Option<Stat>, decimals: usize) -> String {
    match s {
        None => "-".into(),
        Some(Stat { mean, std, .. }) => {
            let std = std.map_or_else(|| "-".into(), |d| format!("{d:.decimals$}"));
            format!("{mean:.decimals$} ± {std}")
        }
    }
}

/// `[mean, std]` CSV cells, empty where there is no value.
fn csv_stat(s: Option<Stat>) -> [String; 2] {
    match s {
        None => [String::new(), String::new()],
        Some(Stat { mean, std, .. }) => [
            format!("{mean}"),
            std.map(|d| format!("{d}")).unwrap_or_default(),
        ],
    }
}

/// A count per run, or `min to max` when the runs disagree.
fn counts(values: &[u64], md: bool) -> String {
    let fmt = |x: u64| {
        if md {
            group_thousands(x as usize)
        } else {
            x.to_string()
        }
    };
    match (values.iter().min(), values.iter().max()) {
        (Some(&lo), Some(&hi)) if lo == hi => fmt(lo),
        (Some(&lo), Some(&hi)) => format!("{} to {}", fmt(lo), fmt(hi)),
        _ => if md { "-" } else { "" }.into(),
    }
}

impl Report {
    pub fn load(run_dirs: &[PathBuf]) -> Result<Self> {
        let runs = run_dirs
            .iter()
            .map(|d| Run::load(d))
            .collect::<Result<Vec<_>>>()?;
        let groups = Method::ALL
            .into_iter()
            .map(|method| Group {
                method,
                runs: runs
                    .iter()
                    .filter(|r| r.method == method)
                    .cloned()
                    .collect(),
            })
            .filter(|g| !g.runs.is_empty())
            .collect();
        Ok(Report { groups })
    }

    pub fn table1(&self) -> Table {
        self.metric_table(
            "Table I: last 100 episodes, mean ± std across seeds",
            self.groups.iter().map(|g| (g, g.runs.len(), g.table1())),
        )
    }

    /// The evaluation table, when at least one run has an `eval.json`.
    pub fn eval_table(&self) -> Option<Table> {
        let rows: Vec<_> = self
            .groups
            .iter()
            .map(|g| {
                let (n, s) = g.eval();
                (g, n, s)
            })
            .filter(|(_, n, _)| *n > 0)
            .collect();
        (!rows.is_empty())
            .then(|| self.metric_table("Evaluation (eval.json), mean ± std across seeds", rows))
    }

    fn metric_table<'a>(
        &self,
        title: &str,
        rows: impl IntoIterator<Item = (&'a Group, usize, [Option<Stat>; 5])>,
    ) -> Table {
        let mut t = Table {
            title: title.into(),
            md_header: vec!["algorithm".into(), "seeds".into()],
            md_rows: Vec::new(),
            csv_header: vec!["algorithm".into(), "seeds".into()],
            csv_rows: Vec::new(),
        };
        for (heading, _, key) in TABLE1_METRICS {
            t.md_header.push(heading.into());
            t.csv_header.push(format!("{key}_mean"));
            t.csv_header.push(format!("{key}_std"));
        }
        for (g, n, stats) in rows {
            let mut md = vec![g.label().to_string(), n.to_string()];
            let mut csv = md.clone();
            for s in stats {
                md.push(md_stat(s, 3));
                csv.extend(csv_stat(s));
            }
            t.md_rows.push(md);
            t.csv_rows.push(csv);
        }
        t
    }

    /// Per run: where it met the walking criterion, or where it stood.
    pub fn walking_table(&self) -> Option<Table> {
        let runs: Vec<(&Group, &Run)> = self
            .groups
            .iter()
            .flat_map(|g| g.runs.iter().map(move |r| (g, r)))
            .filter(|(_, r)| r.walking.is_some())
            .collect();
        let first = runs.first()?.1.walking?.0;
        let mut t = Table {
            title: format!(
                "Walking: curriculum at its limits (vx {}, wz {}), linear tracking >= {} and falls < {:.0}% over the last 100 episodes",
                first.lin_vel_x_max,
                first.ang_vel_z_max,
                first.min_tracking,
                first.max_falls * 100.0
            ),
            md_header: [
                "algorithm",
                "run",
                "walked at iteration",
                "env steps",
                "wall-clock (s)",
                "trained env steps",
            ]
            .map(String::from)
            .to_vec(),
            md_rows: Vec::new(),
            csv_header: [
                "algorithm",
                "run",
                "iteration",
                "env_steps",
                "seconds",
                "trained_env_steps",
            ]
            .map(String::from)
            .to_vec(),
            csv_rows: Vec::new(),
        };
        for (g, r) in runs {
            let point = r.walking.and_then(|(_, p)| p);
            let trained = r
                .metrics
                .last("total_steps")
                .map_or(String::new(), |x| format!("{x:.0}"));
            let run = r.dir.display().to_string();
            let (it, steps, secs) = match point {
                Some(p) => (
                    p.iteration.to_string(),
                    format!("{:.0}", p.env_steps),
                    format!("{:.0}", p.seconds),
                ),
                None => (String::new(), String::new(), String::new()),
            };
            let md_it = if point.is_some() {
                it.clone()
            } else {
                "not reached".into()
            };
            t.md_rows.push(vec![
                g.label().into(),
                run.clone(),
                md_it,
                steps.clone(),
                secs.clone(),
                trained.clone(),
            ]);
            t.csv_rows
                .push(vec![g.label().into(), run, it, steps, secs, trained]);
        }
        Some(t)
    }

    pub fn table2(&self) -> Table {
        let mut t = Table {
            title: "Table II: cost and size, mean ± std across seeds".into(),
            md_header: [
                "algorithm",
                "seeds",
                "learning time / iteration (s)",
                "without GAE (s)",
                "trainable parameters",
                "total parameters",
                "iterations",
                "env steps",
                "wall-clock (s)",
            ]
            .map(String::from)
            .to_vec(),
            md_rows: Vec::new(),
            csv_header: [
                "algorithm",
                "seeds",
                "learning_time_mean",
                "learning_time_std",
                "learning_time_no_gae_mean",
                "learning_time_no_gae_std",
                "trainable",
                "total",
                "iterations",
                "env_steps",
                "wall_clock_mean",
                "wall_clock_std",
            ]
            .map(String::from)
            .to_vec(),
            csv_rows: Vec::new(),
        };
        for g in &self.groups {
            let c = g.cost();
            t.md_rows.push(vec![
                g.label().into(),
                c.seeds.to_string(),
                md_stat(c.learning_time, 4),
                md_stat(c.learning_time_no_gae, 4),
                counts(&c.trainable, true),
                counts(&c.total, true),
                counts(&c.iterations, true),
                counts(&c.env_steps, true),
                md_stat(c.wall_clock, 1),
            ]);
            let [lt_mean, lt_std] = csv_stat(c.learning_time);
            let [ln_mean, ln_std] = csv_stat(c.learning_time_no_gae);
            let [wc_mean, wc_std] = csv_stat(c.wall_clock);
            t.csv_rows.push(vec![
                g.label().into(),
                c.seeds.to_string(),
                lt_mean,
                lt_std,
                ln_mean,
                ln_std,
                counts(&c.trainable, false),
                counts(&c.total, false),
                counts(&c.iterations, false),
                counts(&c.env_steps, false),
                wc_mean,
                wc_std,
            ]);
        }
        t
    }

    /// Writes the tables (`<name>.md`, `<name>.csv`) and figures into `out`;
    /// returns the Markdown of every table, for the console.
    pub fn write(&self, out: &Path) -> Result<String> {
        ensure_font()?;
        std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
        let mut tables = vec![("table1", self.table1()), ("table2", self.table2())];
        if let Some(t) = self.eval_table() {
            tables.push(("eval", t));
        }
        if let Some(t) = self.walking_table() {
            tables.push(("walking", t));
        }
        let mut console = String::new();
        for (name, t) in &tables {
            let md = t.markdown();
            write_file(&out.join(format!("{name}.md")), &md)?;
            write_file(&out.join(format!("{name}.csv")), &t.csv())?;
            let _ = writeln!(console, "{md}");
        }
        self.figures(out)?;
        Ok(console)
    }

    fn curves(&self, column: &str) -> Vec<Curve> {
        self.groups
            .iter()
            .map(|g| Curve {
                label: format!(
                    "{} ({} seed{})",
                    g.label(),
                    g.runs.len(),
                    if g.runs.len() == 1 { "" } else { "s" }
                ),
                colour: g.method.colour(),
                points: g.curve(column),
            })
            .collect()
    }

    fn figures(&self, out: &Path) -> Result<()> {
        let band = "mean across seeds, 95% confidence band";
        let single = |file: &str, title: &str, y: &str, column: &str| {
            draw_figure(
                &out.join(file),
                FIGURE_SIZE,
                &[Panel {
                    title: format!("{title} ({band})"),
                    y_desc: y.into(),
                    curves: self.curves(column),
                }],
            )
        };
        single(
            "reward.png",
            "Mean episodic reward",
            "mean reward (last 100 episodes)",
            MEAN_REWARD,
        )?;
        single(
            "track_lin_vel.png",
            "Linear velocity tracking",
            "track_lin_vel_xy (episode reward)",
            TABLE1_METRICS[1].1,
        )?;
        single(
            "track_ang_vel.png",
            "Yaw rate tracking",
            "track_ang_vel_z (episode reward)",
            TABLE1_METRICS[2].1,
        )?;
        draw_figure(
            &out.join("curriculum.png"),
            CURRICULUM_FIGURE_SIZE,
            &[
                Panel {
                    title: "Command curriculum: forward velocity".into(),
                    y_desc: "lin_vel_x_max (m/s)".into(),
                    curves: self.curves(LIN_VEL_MAX),
                },
                Panel {
                    title: "Command curriculum: yaw rate".into(),
                    y_desc: "ang_vel_z_max (rad/s)".into(),
                    curves: self.curves(ANG_VEL_MAX),
                },
            ],
        )
    }
}

fn write_file(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// `<common parent of the run dirs>/report`, or `./report` when they share
/// nothing below the file system root.
pub fn default_out_dir(run_dirs: &[PathBuf]) -> PathBuf {
    let parents: Vec<PathBuf> = run_dirs
        .iter()
        .map(|d| {
            let abs = std::path::absolute(d).unwrap_or_else(|_| d.clone());
            abs.parent().map(Path::to_path_buf).unwrap_or_default()
        })
        .collect();
    let Some(first) = parents.first() else {
        return PathBuf::from("report");
    };
    let mut common: Vec<Component> = first.components().collect();
    for p in &parents[1..] {
        let n = common
            .iter()
            .zip(p.components())
            .take_while(|(a, b)| **a == *b)
            .count();
        common.truncate(n);
    }
    if !common.iter().any(|c| matches!(c, Component::Normal(_))) {
        return PathBuf::from("report");
    }
    common.iter().collect::<PathBuf>().join("report")
}

pub fn run(args: ReportArgs) -> Result<()> {
    let report = Report::load(&args.run_dirs)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out_dir(&args.run_dirs));
    let console = report.write(&out)?;
    print!("{console}");
    for g in &report.groups {
        let keys = g.differing_settings();
        if !keys.is_empty() {
            eprintln!(
                "warning: the {} rows pool runs trained with different settings ({}); pass one recipe's seeds per report to compare recipes",
                g.label(),
                keys.join(", ")
            );
        }
    }
    println!(
        "wrote table1, table2{} (.md, .csv) and reward.png, track_lin_vel.png, track_ang_vel.png, curriculum.png to {}",
        if report.eval_table().is_some() {
            ", eval"
        } else {
            ""
        },
        out.display()
    );
    Ok(())
}

// ---------------------------------------------------------------------------
// Font

/// Where the font is looked for: `RANDPOL_FONT` alone when set; otherwise
/// `third_party/fonts/` of the checkout the executable was built in, found
/// as the MuJoCo rpath is (target/<profile>/ for the binary, one level deeper
/// for test binaries).
fn font_candidates() -> Vec<PathBuf> {
    if let Some(p) = std::env::var_os(FONT_ENV).filter(|p| !p.is_empty()) {
        return vec![PathBuf::from(p)];
    }
    let Some(exe_dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf))
    else {
        return Vec::new();
    };
    ["../..", "../../.."]
        .iter()
        .map(|up| exe_dir.join(up).join("third_party/fonts/DejaVuSans.ttf"))
        .collect()
}

/// Registers the figures' font with plotters, once per process.
fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            let candidates = font_candidates();
            let Some(path) = candidates.iter().find(|p| p.is_file()) else {
                let looked: Vec<String> =
                    candidates.iter().map(|p| p.display().to_string()).collect();
                return Err(format!(
                    "no font for the figures (looked for {}); run `make setup` (scripts/setup-fonts.sh) or set {FONT_ENV}=/path/to/font.ttf",
                    if looked.is_empty() {
                        "nothing: the executable's folder is unknown".into()
                    } else {
                        looked.join(", ")
                    }
                ));
            };
            let bytes =
                std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            // plotters keeps the font for the life of the process and wants
            // 'static bytes; this runs once, so the leak is bounded.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).map_err(
                |_| {
                    format!(
                        "{} is not a TrueType/OpenType font; run `make setup` or point {FONT_ENV} at a .ttf",
                        path.display()
                    )
                },
            )
        })
        .clone()
        .map_err(anyhow::Error::msg)
}

// ---------------------------------------------------------------------------
// Figures

struct Curve {
    label: String,
    colour: RGBColor,
    points: Vec<CurvePoint>,
}

struct Panel {
    title: String,
    y_desc: String,
    curves: Vec<Curve>,
}

fn draw_figure(path: &Path, size: (u32, u32), panels: &[Panel]) -> Result<()> {
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", path.display());
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    for (area, panel) in root.split_evenly((1, panels.len())).iter().zip(panels) {
        draw_panel(area, panel).map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))
}

/// The plotted range of `lo..hi`, padded so that lines do not touch the
/// frame and widened when every value is the same.
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(1.0) {
        let d = 0.5 * lo.abs().max(1.0);
        return (lo - d, hi + d);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

fn millions(steps: u64) -> f64 {
    steps as f64 / 1e6
}

fn draw_panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    panel: &Panel,
) -> Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>> {
    let points = || panel.curves.iter().flat_map(|c| c.points.iter());
    let has_data = points().next().is_some();
    let (x0, x1) = points().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        let x = millions(p.env_steps);
        (a.min(x), b.max(x))
    });
    let (y0, y1) = points().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        let h = p.half_width.unwrap_or(0.0);
        (a.min(p.mean - h), b.max(p.mean + h))
    });
    let (x0, x1) = if x1 > x0 { (x0, x1) } else { padded(x0, x1) };
    let (y0, y1) = padded(y0, y1);
    let title = if has_data {
        panel.title.clone()
    } else {
        format!("{} (no data in these runs)", panel.title)
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("env steps (millions)")
        .x_label_formatter(&|x| format!("{x:.1}"))
        .y_desc(panel.y_desc.as_str())
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    for c in panel.curves.iter().filter(|c| !c.points.is_empty()) {
        // A band per stretch of env steps logged by two or more runs.
        let mut stretch: Vec<&CurvePoint> = Vec::new();
        let mut bands: Vec<Vec<&CurvePoint>> = Vec::new();
        for p in &c.points {
            if p.half_width.is_some() {
                stretch.push(p);
            } else if !stretch.is_empty() {
                bands.push(std::mem::take(&mut stretch));
            }
        }
        bands.push(stretch);
        let fill = c.colour.mix(0.2).filled();
        chart.draw_series(bands.into_iter().filter(|b| !b.is_empty()).map(|b| {
            let upper = b
                .iter()
                .map(|p| (millions(p.env_steps), p.mean + p.half_width.unwrap_or(0.0)));
            let lower = b
                .iter()
                .rev()
                .map(|p| (millions(p.env_steps), p.mean - p.half_width.unwrap_or(0.0)));
            Polygon::new(upper.chain(lower).collect::<Vec<_>>(), fill)
        }))?;
        let colour = c.colour;
        chart
            .draw_series(LineSeries::new(
                c.points.iter().map(|p| (millions(p.env_steps), p.mean)),
                colour.stroke_width(2),
            ))?
            .label(c.label.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(3))
            });
    }
    if has_data {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .label_font(("sans-serif", 18))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// By hand: row 2 is at the limits but its last 100 episodes (rows 1-2:
    /// 60 at 1.0 and 50 at 1.4) track 1.18 < 1.2; row 3 (80 at 1.3 and
    /// row 2's 50 at 1.4 = 130 episodes) tracks 1.338 with falls
    /// 1 - (80 x 0.95 + 50 x 1) / 130 = 3.1%: walking at iteration 3. Row 4
    /// alone has 10% falls, so a run ending there with 100 episodes would not.
    #[test]
    fn first_walking_pools_the_last_100_episodes_at_the_limits() {
        let csv = "iteration,total_steps,time_elapsed,Train/episodes,Episode_Reward/track_lin_vel_xy,Episode_Termination/time_out,Curriculum/lin_vel_x_max,Curriculum/ang_vel_z_max
1,100,10,60,1.0,1.0,0.8,0.8
2,200,20,50,1.4,1.0,1.0,1.0
3,300,30,80,1.3,0.95,1.0,1.0
4,400,40,100,1.5,0.9,1.0,1.0
";
        let m = Metrics::parse(csv, "test").unwrap();
        let c = WalkingCriterion {
            lin_vel_x_max: 1.0,
            ang_vel_z_max: 1.0,
            min_tracking: 1.2,
            max_falls: 0.05,
        };
        let p = m.first_walking(&c).unwrap();
        assert_eq!((p.iteration, p.env_steps, p.seconds), (3, 300.0, 30.0));
        // Without row 3, row 4's own 100 episodes fall 10% of the time.
        let csv4: String = csv
            .lines()
            .filter(|l| !l.starts_with("3,"))
            .map(|l| format!("{l}\n"))
            .collect();
        assert_eq!(
            Metrics::parse(&csv4, "test").unwrap().first_walking(&c),
            None
        );
    }

    #[test]
    fn t_quantiles_match_the_tables_and_join_smoothly() {
        assert!((t_975(1) - 12.7062).abs() < 1e-4);
        assert!((t_975(4) - 2.7764).abs() < 1e-4);
        // Beyond the table: the expansion against tabulated values.
        assert!((t_975(40) - 2.021075).abs() < 1e-5);
        assert!((t_975(120) - 1.979930).abs() < 1e-5);
        assert!(t_975(30) > t_975(31) && t_975(31) > t_975(32));
        assert!((t_975(1_000_000) - 1.959964).abs() < 1e-5);
    }

    #[test]
    fn sample_std_and_band_by_hand() {
        // 1, 2, 3, 6: mean 3, squared deviations 4 + 1 + 0 + 9 = 14, /3.
        let s = Stat::of([1.0, 2.0, 3.0, 6.0]).unwrap();
        assert_eq!(s.n, 4);
        assert!((s.mean - 3.0).abs() < 1e-12);
        let sd = (14.0f64 / 3.0).sqrt();
        assert!((s.std.unwrap() - sd).abs() < 1e-12);
        assert!((s.ci95().unwrap() - 3.182446305 * sd / 2.0).abs() < 1e-9);
        let one = Stat::of([5.0]).unwrap();
        assert_eq!((one.std, one.ci95()), (None, None));
        assert_eq!(Stat::of([]), None);
    }

    #[test]
    fn trailing_rows_are_pooled_until_100_episodes() {
        let m = Metrics::parse(
            "iteration,Train/episodes,x\n1,200,9\n2,30,1\n3,0,\n4,50,2\n5,60,4\n",
            "test",
        )
        .unwrap();
        // 60 + 50 = 110 >= 100: rows 5 and 4 only, (4*60 + 2*50) / 110.
        assert!((m.last_episodes_mean("x").unwrap() - 340.0 / 110.0).abs() < 1e-12);
        let m = Metrics::parse("iteration,Train/episodes,x\n1,20,1\n2,30,3\n", "t").unwrap();
        // Fewer than 100 in all: everything, (20 + 90) / 50.
        assert!((m.last_episodes_mean("x").unwrap() - 2.2).abs() < 1e-12);
        let m = Metrics::parse("iteration,x\n1,1\n2,3\n3,\n", "t").unwrap();
        assert_eq!(m.last_episodes_mean("x"), Some(3.0));
        assert_eq!(m.last_episodes_mean("y"), None);
    }

    #[test]
    fn malformed_metrics_are_refused_with_the_line() {
        let e = Metrics::parse("", "m.csv").unwrap_err().to_string();
        assert!(e.contains("m.csv is empty"), "{e}");
        let e = Metrics::parse("iteration,x\n", "m.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no iterations"), "{e}");
        let e = Metrics::parse("iteration,x\n1,2\n2\n", "m.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3"), "{e}");
        let e = Metrics::parse("iteration,x\n1,abc\n", "m.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`abc` in x"), "{e}");
    }

    #[test]
    fn default_out_dir_is_the_common_parent() {
        let p = |s: &str| PathBuf::from(s);
        assert_eq!(
            default_out_dir(&[p("/r/runs/a-s1"), p("/r/runs/a-s2")]),
            p("/r/runs/report")
        );
        assert_eq!(
            default_out_dir(&[p("/r/runs/x/a"), p("/r/runs/y/b/")]),
            p("/r/runs/report")
        );
        assert_eq!(default_out_dir(&[p("/a"), p("/b")]), p("report"));
        let cwd = std::env::current_dir().unwrap();
        assert_eq!(
            default_out_dir(&[p("runs/a"), p("runs/b")]),
            cwd.join("runs/report")
        );
    }
}
