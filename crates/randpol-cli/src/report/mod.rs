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
use randpol_core::log_keys::*;
use randpol_go2::log_keys as go2_keys;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};
use std::sync::OnceLock;

use crate::config::{ModelSize, TrainConfig};
use crate::group_thousands;

mod figures;
mod groups;
mod runs;
mod stats;
mod tables;
#[cfg(test)]
mod tests;

pub use crate::metrics::Metrics;
pub use figures::font_file;
pub use groups::*;
pub use runs::*;
pub use stats::*;
pub use tables::*;

use figures::ensure_font;

#[derive(Args, Debug, Clone)]
pub struct ReportArgs {
    /// Run directories written by `randpol train` (any mix of algorithms and seeds).
    #[arg(required = true, value_name = "RUN_DIR")]
    pub run_dirs: Vec<PathBuf>,
    /// Output folder (default: <common parent of the run dirs>/report, or ./report).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Leave out the clips (clips/<method>.mp4 and .png: each method's best
    /// Go2 run walking the hardware protocol).
    #[arg(long)]
    pub no_clips: bool,
}

/// How many finished episodes Table I summarizes, as in the paper.
pub const LAST_EPISODES: f64 = 100.0;
/// Pixel size of reward.png, track_lin_vel.png and track_ang_vel.png.
pub const FIGURE_SIZE: (u32, u32) = (1200, 750);
/// Pixel size of curriculum.png (two panels side by side).
pub const CURRICULUM_FIGURE_SIZE: (u32, u32) = (1600, 650);
/// Overrides the font search: a path to a .ttf file.
pub const FONT_ENV: &str = "RANDPOL_FONT";

/// Table I's columns: heading, metrics.csv column, CSV / eval.json name.
pub const TABLE1_METRICS: [(&str, &str, &str); 5] = [
    ("mean reward", TRAIN_MEAN_REWARD, "mean_reward"),
    (
        "track_lin_vel_xy",
        go2_keys::TRACK_LIN_VEL_XY,
        "track_lin_vel_xy",
    ),
    (
        "track_ang_vel_z",
        go2_keys::TRACK_ANG_VEL_Z,
        "track_ang_vel_z",
    ),
    ("error_vel_xy", go2_keys::ERROR_VEL_XY, "error_vel_xy"),
    ("error_vel_yaw", go2_keys::ERROR_VEL_YAW, "error_vel_yaw"),
];

// ---------------------------------------------------------------------------
// metrics.csv

#[derive(Debug, Clone)]
pub struct Report {
    /// RANDPOL first, then PPO; algorithms without runs are left out.
    pub groups: Vec<Group>,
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
    if !args.no_clips {
        write_clips(&report, &out);
    }
    Ok(())
}

/// Per method, its best Go2 run (the highest evaluated mean reward, else
/// the highest final training reward) walking the hardware protocol (2 s a
/// command, no randomization): `clips/<method>.mp4` and a still at the
/// 1.0 m/s command, `clips/<method>.png`. A clip that cannot be made (no
/// checkpoint, another task, no renderer) is reported and skipped: the
/// tables stand without it.
fn write_clips(report: &Report, out: &Path) {
    use crate::play::PlayArgs;
    for g in &report.groups {
        let score = |r: &Run| {
            r.eval
                .and_then(|e| e[0])
                .or_else(|| r.metrics.last(TRAIN_MEAN_REWARD))
                .filter(|v| v.is_finite())
                .unwrap_or(f64::NEG_INFINITY)
        };
        // The walking criterion exists for the Go2 tasks only.
        let is_go2 = |r: &&Run| r.walking.is_some();
        let Some(best) = g
            .runs
            .iter()
            .filter(is_go2)
            .max_by(|a, b| score(a).total_cmp(&score(b)))
        else {
            continue;
        };
        let slug: String = g
            .label()
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() {
                    c.to_ascii_lowercase()
                } else {
                    '-'
                }
            })
            .collect();
        let slug = slug
            .split('-')
            .filter(|s| !s.is_empty())
            .collect::<Vec<_>>()
            .join("-");
        let dir = out.join("clips");
        let args = PlayArgs {
            targets: vec![best.dir.clone()],
            video: vec![
                dir.join(format!("{slug}.mp4")),
                dir.join(format!("{slug}.png")),
            ],
            commands: None,
            segment_s: 2.0,
            terrain: None,
            no_randomization: true,
            envs: 1,
            grid: false,
            seed: 1000,
            width: 640,
            height: 480,
            fps: 50.0,
            still_at: 7.0,
            viewer: false,
            screenshot_dir: PathBuf::from("."),
            camera: "follow".into(),
        };
        println!("clip of {} ({}):", g.label(), best.dir.display());
        if let Err(e) = crate::play::run(args.clone()) {
            eprintln!("warning: no clip for {}: {e:#}", g.label());
            // Without ffmpeg the MP4 fails before any frame; the still
            // needs only the renderer.
            let still = PlayArgs {
                video: args.video[1..].to_vec(),
                ..args
            };
            if let Err(e) = crate::play::run(still) {
                eprintln!("warning: no still either for {}: {e:#}", g.label());
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Font
