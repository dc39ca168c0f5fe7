//! A training run's whole configuration: the core's algorithm, model and
//! runner sections plus the task, read from TOML that rejects unknown keys.

use anyhow::{Context, Result, anyhow, bail};
use randpol_core::config::{AlgorithmConfig, CriticObs, ModelConfig};
use randpol_core::runner::RunnerConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::tasks::TaskConfig;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    #[serde(default)]
    pub algorithm: AlgorithmConfig,
    #[serde(default)]
    pub model: ModelConfig,
    #[serde(default)]
    pub runner: RunnerConfig,
    pub task: TaskConfig,
}

/// The presets shipped in `configs/`, compiled in so the binary finds them
/// from any working directory.
pub const PRESETS: &[(&str, &str)] = &[
    (
        "pendulum-ppo",
        include_str!("../../../configs/pendulum-ppo.toml"),
    ),
    (
        "pendulum-randpol",
        include_str!("../../../configs/pendulum-randpol.toml"),
    ),
    (
        "go2-ppo-paper",
        include_str!("../../../configs/go2-ppo-paper.toml"),
    ),
    (
        "go2-ppo-paper-flat",
        include_str!("../../../configs/go2-ppo-paper-flat.toml"),
    ),
    (
        "go2-randpol-paper",
        include_str!("../../../configs/go2-randpol-paper.toml"),
    ),
    (
        "go2-randpol",
        include_str!("../../../configs/go2-randpol.toml"),
    ),
    (
        "go2-randpol-paper-flat",
        include_str!("../../../configs/go2-randpol-paper-flat.toml"),
    ),
    (
        "go2-randpol-paper-rough",
        include_str!("../../../configs/go2-randpol-paper-rough.toml"),
    ),
    ("go2-ppo", include_str!("../../../configs/go2-ppo.toml")),
    (
        "go2-randpol-mlp-critic",
        include_str!("../../../configs/go2-randpol-mlp-critic.toml"),
    ),
    (
        "go2-ppo-flat",
        include_str!("../../../configs/go2-ppo-flat.toml"),
    ),
    (
        "go2-randpol-flat",
        include_str!("../../../configs/go2-randpol-flat.toml"),
    ),
    (
        "go2-randpol-flat-mlp-critic",
        include_str!("../../../configs/go2-randpol-flat-mlp-critic.toml"),
    ),
    (
        "go2-randpol-flat-spec-text",
        include_str!("../../../configs/go2-randpol-flat-spec-text.toml"),
    ),
];

pub fn preset_text(name: &str) -> Result<&'static str> {
    PRESETS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| {
            let names: Vec<&str> = PRESETS.iter().map(|(n, _)| *n).collect();
            anyhow!(
                "unknown preset `{name}`; the presets are: {}",
                names.join(", ")
            )
        })
}

/// Parses the value of a `--set key=value` as TOML (number, bool, array,
/// quoted string), falling back to a bare string.
fn parse_value(raw: &str) -> toml::Value {
    match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").unwrap(),
        Err(_) => toml::Value::String(raw.to_string()),
    }
}

/// The dotted path of the first key called `name` in `table`.
fn find_key(table: &toml::Table, name: &str, prefix: &str) -> Option<String> {
    for (k, v) in table {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        if k == name {
            return Some(path);
        }
        if let Some(t) = v.as_table()
            && let Some(found) = find_key(t, name, &path)
        {
            return Some(found);
        }
    }
    None
}

/// Applies `key.path=value` to a parsed config table.
pub fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<()> {
    let (key, raw) = assignment.split_once('=').ok_or_else(|| {
        anyhow!(
            "--set `{assignment}`: expected key=value, for example algorithm.learning_rate=3e-4"
        )
    })?;
    let key = key.trim();
    let parts: Vec<&str> = key.split('.').collect();
    if parts.len() < 2 || parts.iter().any(|p| p.is_empty()) {
        bail!(
            "--set `{assignment}`: the key must name a section and a field, for example runner.seed=3"
        );
    }
    let mut cur = table;
    for p in &parts[..parts.len() - 1] {
        cur = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| anyhow!("--set `{assignment}`: `{p}` is a value, not a section"))?;
    }
    cur.insert(parts[parts.len() - 1].to_string(), parse_value(raw.trim()));
    Ok(())
}

impl TrainConfig {
    /// Parses `text` (from `origin`, for messages), applies `overrides`, validates.
    pub fn from_toml(text: &str, origin: &str, overrides: &[String]) -> Result<Self> {
        let mut table: toml::Table =
            toml::from_str(text).with_context(|| format!("{origin} is not valid TOML"))?;
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        let located = table.clone();
        let cfg: TrainConfig = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| {
                let msg = e.message().trim().to_string();
                // serde names an unknown field but not its section; find it.
                let path = msg
                    .strip_prefix("unknown field `")
                    .and_then(|r| r.split('`').next())
                    .and_then(|name| find_key(&located, name, ""));
                match path {
                    Some(p) => anyhow!("{origin}: unknown key `{p}`: {msg}"),
                    None => anyhow!("{origin}: {msg}"),
                }
            })
            .with_context(|| {
                if overrides.is_empty() {
                    "invalid config".to_string()
                } else {
                    format!("invalid config after --set {}", overrides.join(" --set "))
                }
            })?;
        cfg.validate()
            .with_context(|| format!("{origin}: invalid value"))?;
        Ok(cfg)
    }

    pub fn load(preset: Option<&str>, file: Option<&Path>, overrides: &[String]) -> Result<Self> {
        match (preset, file) {
            (Some(p), None) => {
                Self::from_toml(preset_text(p)?, &format!("preset `{p}`"), overrides)
            }
            (None, Some(f)) => {
                let text = std::fs::read_to_string(f)
                    .with_context(|| format!("cannot read config {}", f.display()))?;
                Self::from_toml(&text, &f.display().to_string(), overrides)
            }
            (Some(_), Some(_)) => bail!("give either --preset or --config, not both"),
            (None, None) => bail!("give --preset NAME or --config FILE"),
        }
    }

    pub fn validate(&self) -> Result<()> {
        self.algorithm.validate("algorithm")?;
        self.model
            .validate("model", self.algorithm.kind, self.algorithm.critic_fit)?;
        if self.runner.max_iterations == 0 {
            bail!("config key `runner.max_iterations` = 0: an integer >= 1");
        }
        if self.runner.save_interval == 0 {
            bail!("config key `runner.save_interval` = 0: an integer >= 1");
        }
        self.task.validate()?;
        Ok(())
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a config always serializes")
    }

    /// The critic's input width: the policy or the privileged observation.
    pub fn critic_in_dim(&self) -> usize {
        let spec = self.task.spec();
        match self.model.critic_obs {
            CriticObs::Policy => spec.obs_dim,
            CriticObs::Privileged => spec.critic_obs_dim,
        }
    }

    /// The network's input and output widths and its parameter counts, as
    /// the runner would build it, without building the task or any buffers.
    pub fn model_size(&self) -> ModelSize {
        let spec = self.task.spec();
        let critic_in_dim = self.critic_in_dim();
        let (trainable, total) = randpol_core::algo::model::parameter_counts(
            self.algorithm.kind,
            &self.model,
            spec.obs_dim,
            critic_in_dim,
            spec.action_dim,
        );
        ModelSize {
            obs_dim: spec.obs_dim,
            critic_in_dim,
            action_dim: spec.action_dim,
            trainable,
            total,
        }
    }
}

/// See [`TrainConfig::model_size`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelSize {
    pub obs_dim: usize,
    pub critic_in_dim: usize,
    pub action_dim: usize,
    pub trainable: usize,
    /// Trainable plus frozen (RANDPOL's random hidden layers).
    pub total: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_parses_and_validates() {
        for (name, text) in PRESETS {
            TrainConfig::from_toml(text, name, &[]).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        }
    }

    #[test]
    fn resolved_config_round_trips() {
        let c = TrainConfig::load(Some("pendulum-randpol"), None, &[]).unwrap();
        let again = TrainConfig::from_toml(&c.to_toml(), "resolved", &[]).unwrap();
        assert_eq!(c, again);
    }

    #[test]
    fn overrides_apply_and_unknown_keys_fail_naming_the_key() {
        let c = TrainConfig::load(
            Some("pendulum-ppo"),
            None,
            &[
                "algorithm.learning_rate=3e-4".into(),
                "runner.seed=7".into(),
                "model.activation=\"tanh\"".into(),
            ],
        )
        .unwrap();
        assert_eq!(c.algorithm.learning_rate, 3e-4);
        assert_eq!(c.runner.seed, 7);
        let e = TrainConfig::load(
            Some("pendulum-ppo"),
            None,
            &["algorithm.learning_rat=1".into()],
        )
        .unwrap_err();
        let msg = format!("{e:#}");
        assert!(
            msg.contains("unknown key `algorithm.learning_rat`"),
            "{msg}"
        );
        let e =
            TrainConfig::load(Some("pendulum-ppo"), None, &["task.num_env=3".into()]).unwrap_err();
        assert!(format!("{e:#}").contains("num_env"), "{e:#}");
    }

    #[test]
    fn wrong_types_and_ranges_fail_naming_the_key() {
        let e = TrainConfig::load(
            Some("pendulum-ppo"),
            None,
            &["algorithm.gamma=\"high\"".into()],
        )
        .unwrap_err();
        assert!(format!("{e:#}").contains("gamma"), "{e:#}");
        let e = TrainConfig::load(Some("pendulum-ppo"), None, &["algorithm.gamma=1.5".into()])
            .unwrap_err();
        let msg = format!("{e:#}");
        assert!(
            msg.contains("algorithm.gamma") && msg.contains("[0, 1]"),
            "{msg}"
        );
        let e = TrainConfig::load(
            Some("pendulum-ppo"),
            None,
            &["algorithm.schedule=\"cosine\"".into()],
        )
        .unwrap_err();
        let msg = format!("{e:#}");
        assert!(msg.contains("cosine") && msg.contains("adaptive"), "{msg}");
        let e = TrainConfig::load(Some("nope"), None, &[]).unwrap_err();
        assert!(format!("{e:#}").contains("pendulum-randpol"));
    }
}
