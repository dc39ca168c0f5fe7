//! One run directory, read: its recipe, method, size, metrics and
//! evaluation, and the walking criterion applied to its metrics.

use super::*;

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
            if col == TRAIN_MEAN_REWARD {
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
