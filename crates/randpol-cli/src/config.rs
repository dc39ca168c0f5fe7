//! A training run's whole configuration: the core's algorithm, model and
//! runner sections plus the task, read from TOML that rejects unknown keys.

use anyhow::{Context, Result, anyhow, bail};
use randpol_core::config::{AlgorithmConfig, CriticObs, ModelConfig};
use randpol_core::runner::RunnerConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Mutex;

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
/// from any working directory. Their names run on fixed axes,
/// `<robot>-<terrain>-<algorithm>[-<variant>]`; docs/presets.md has the
/// matrix of what each trains and why.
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
        "go2-flat-randpol",
        include_str!("../../../configs/go2-flat-randpol.toml"),
    ),
    (
        "go2-flat-randpol-fast",
        include_str!("../../../configs/go2-flat-randpol-fast.toml"),
    ),
    (
        "go2-flat-randpol-transfer",
        include_str!("../../../configs/go2-flat-randpol-transfer.toml"),
    ),
    (
        "go2-flat-randpol-2ms",
        include_str!("../../../configs/go2-flat-randpol-2ms.toml"),
    ),
    (
        "go2-flat-randpol-reference",
        include_str!("../../../configs/go2-flat-randpol-reference.toml"),
    ),
    (
        "go2-rough-randpol-reference",
        include_str!("../../../configs/go2-rough-randpol-reference.toml"),
    ),
    (
        "go2-rough-randpol-paper",
        include_str!("../../../configs/go2-rough-randpol-paper.toml"),
    ),
    (
        "go2-flat-randpol-spec-text",
        include_str!("../../../configs/go2-flat-randpol-spec-text.toml"),
    ),
    (
        "go2-flat-randpol-lambda1",
        include_str!("../../../configs/go2-flat-randpol-lambda1.toml"),
    ),
    (
        "go2-flat-randpol-mlp-critic",
        include_str!("../../../configs/go2-flat-randpol-mlp-critic.toml"),
    ),
    (
        "go2-rough-randpol-mlp-critic",
        include_str!("../../../configs/go2-rough-randpol-mlp-critic.toml"),
    ),
    (
        "go2-flat-ppo",
        include_str!("../../../configs/go2-flat-ppo.toml"),
    ),
    (
        "go2-rough-ppo",
        include_str!("../../../configs/go2-rough-ppo.toml"),
    ),
    (
        "go2-flat-ppo-reference",
        include_str!("../../../configs/go2-flat-ppo-reference.toml"),
    ),
    (
        "go2-rough-ppo-paper",
        include_str!("../../../configs/go2-rough-ppo-paper.toml"),
    ),
];

/// Files in `configs/` that presets (and `--config` files) name as `base`
/// but that do not train anything on their own.
pub const BASES: &[(&str, &str)] = &[
    ("go2-base", include_str!("../../../configs/go2-base.toml")),
    (
        "go2-ppo-base",
        include_str!("../../../configs/go2-ppo-base.toml"),
    ),
];

/// The presets' names before they moved onto fixed axes (old, new). For one
/// release an old name still resolves to its new name's config, with a note
/// on stderr.
pub const RENAMED: &[(&str, &str)] = &[
    ("go2-randpol", "go2-flat-randpol"),
    ("go2-randpol-paper-flat", "go2-flat-randpol-reference"),
    ("go2-randpol-paper-rough", "go2-rough-randpol-reference"),
    ("go2-randpol-paper", "go2-rough-randpol-paper"),
    ("go2-randpol-flat-spec-text", "go2-flat-randpol-spec-text"),
    ("go2-randpol-flat", "go2-flat-randpol-lambda1"),
    ("go2-randpol-flat-mlp-critic", "go2-flat-randpol-mlp-critic"),
    ("go2-randpol-mlp-critic", "go2-rough-randpol-mlp-critic"),
    ("go2-ppo-flat", "go2-flat-ppo"),
    ("go2-ppo", "go2-rough-ppo"),
    ("go2-ppo-paper-flat", "go2-flat-ppo-reference"),
    ("go2-ppo-paper", "go2-rough-ppo-paper"),
];

/// The new name of a renamed preset, saying so on stderr (once per name and
/// process).
fn follow_rename(name: &str) -> Option<&'static str> {
    static NOTED: Mutex<Vec<&'static str>> = Mutex::new(Vec::new());
    let &(old, new) = RENAMED.iter().find(|(old, _)| *old == name)?;
    let mut noted = NOTED.lock().unwrap_or_else(|e| e.into_inner());
    if !noted.contains(&old) {
        noted.push(old);
        eprintln!(
            "note: preset `{old}` is now `{new}`; the old name goes away in the next release (docs/presets.md)"
        );
    }
    Some(new)
}

fn preset_names() -> String {
    PRESETS
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

/// What a preset trains: the first line of its header comment.
pub fn preset_summary(text: &str) -> &str {
    text.lines()
        .next()
        .and_then(|l| l.strip_prefix('#'))
        .map_or("", str::trim)
}

/// The answer to `--preset help`: every preset with what it trains, and the
/// old names.
pub fn presets_help() -> String {
    let width = PRESETS.iter().map(|(n, _)| n.len()).max().unwrap_or(0);
    let mut s = String::from("the presets (configs/; docs/presets.md compares them):\n");
    for (name, text) in PRESETS {
        s += &format!("  {name:width$}  {}\n", preset_summary(text));
    }
    s += "renamed, the old names working until the next release:\n";
    for (old, new) in RENAMED {
        s += &format!("  {old} -> {new}\n");
    }
    s.trim_end().to_string()
}

/// A preset's text (`base` unresolved), following a rename.
pub fn preset_text(name: &str) -> Result<&'static str> {
    if name == "help" {
        bail!("{}", presets_help());
    }
    let name = follow_rename(name).unwrap_or(name);
    if let Some((_, t)) = PRESETS.iter().find(|(n, _)| *n == name) {
        return Ok(t);
    }
    if BASES.iter().any(|(n, _)| *n == name) {
        bail!(
            "`{name}` is a base that presets build on, not a preset; the presets are: {}",
            preset_names()
        );
    }
    bail!(
        "unknown preset `{name}`; the presets are: {} (`--preset help` says what each trains)",
        preset_names()
    )
}

/// A shipped file that a `base` key may name (a preset, a base or an old
/// name): its current name and its text.
fn builtin_base(name: &str) -> Option<(String, String)> {
    let name = follow_rename(name).unwrap_or(name);
    PRESETS
        .iter()
        .chain(BASES)
        .find(|(n, _)| *n == name)
        .map(|(n, t)| (n.to_string(), t.to_string()))
}

/// Merges `child` over `base`: tables key by key, recursively; any other
/// value (arrays included) replaces the base's.
fn merge_over(base: &mut toml::Table, child: toml::Table) {
    for (key, value) in child {
        match value {
            toml::Value::Table(child_table) => match base.get_mut(&key) {
                Some(toml::Value::Table(base_table)) => merge_over(base_table, child_table),
                _ => {
                    base.insert(key, toml::Value::Table(child_table));
                }
            },
            value => {
                base.insert(key, value);
            }
        }
    }
}

/// `table` (read from `origin`; `name` when it is a shipped file) with its
/// `base` chain resolved: the base's own resolution first, then each file
/// merged over it ([`merge_over`]), `base` keys removed. `lookup` gives a
/// base name's file: its name and text. Fails naming the file on a base
/// that is not a string, an unknown base and a cycle.
pub fn resolve_base(
    table: toml::Table,
    origin: &str,
    name: Option<&str>,
    lookup: &dyn Fn(&str) -> Option<(String, String)>,
) -> Result<toml::Table> {
    let mut chain: Vec<String> = vec![name.unwrap_or(origin).to_string()];
    let mut layers = vec![table];
    let mut file = origin.to_string();
    while let Some(base) = layers.last_mut().unwrap().remove("base") {
        let toml::Value::String(base) = base else {
            bail!(
                "{file}: `base` = {base}: the name of a preset in quotes, for example base = \"go2-flat-randpol\""
            );
        };
        let Some((base_name, text)) = lookup(&base) else {
            bail!(
                "{file}: base `{base}` is not a preset or a base in configs/; the presets are: {}",
                preset_names()
            );
        };
        if chain.contains(&base_name) {
            bail!(
                "{file}: base `{base}` makes a cycle: {} -> {base_name}",
                chain.join(" -> ")
            );
        }
        file = format!("configs/{base_name}.toml");
        let parsed: toml::Table =
            toml::from_str(&text).with_context(|| format!("{file} is not valid TOML"))?;
        chain.push(base_name);
        layers.push(parsed);
    }
    let mut merged = layers.pop().unwrap();
    while let Some(child) = layers.pop() {
        merge_over(&mut merged, child);
    }
    Ok(merged)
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
    /// A top-level `base = "<preset>"` names a preset (or a base in
    /// configs/) that this text is merged over ([`resolve_base`]).
    pub fn from_toml(text: &str, origin: &str, overrides: &[String]) -> Result<Self> {
        Self::from_toml_named(text, origin, None, overrides)
    }

    /// [`Self::from_toml`] of the shipped file `name`, if it is one (a
    /// cycle back to it is then caught at once).
    fn from_toml_named(
        text: &str,
        origin: &str,
        name: Option<&str>,
        overrides: &[String],
    ) -> Result<Self> {
        let table: toml::Table =
            toml::from_str(text).with_context(|| format!("{origin} is not valid TOML"))?;
        let mut table = resolve_base(table, origin, name, &builtin_base)?;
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
                    // A `base` below a [section] header belongs to that section.
                    Some(p) if p.ends_with(".base") => anyhow!(
                        "{origin}: unknown key `{p}`: {msg} (`base` goes at the top of the file, before any [section])"
                    ),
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
                let text = preset_text(p)?;
                let name = follow_rename(p).unwrap_or(p);
                Self::from_toml_named(text, &format!("preset `{name}`"), Some(name), overrides)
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
        for (name, _) in PRESETS {
            TrainConfig::load(Some(name), None, &[]).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        }
    }

    /// A lookup over hand-made files, as `builtin_base` is over configs/.
    fn files(
        files: &'static [(&'static str, &'static str)],
    ) -> impl Fn(&str) -> Option<(String, String)> {
        move |name| {
            files
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(n, t)| (n.to_string(), t.to_string()))
        }
    }

    fn resolve(
        text: &str,
        lookup: &dyn Fn(&str) -> Option<(String, String)>,
    ) -> Result<toml::Table> {
        resolve_base(toml::from_str(text).unwrap(), "my.toml", None, lookup)
    }

    #[test]
    fn a_base_chain_merges_tables_key_by_key_and_replaces_arrays() {
        let lookup = files(&[
            (
                "root",
                "[algorithm]\ngamma = 0.9\nlam = 0.9\n[model]\nactor_hidden = [64, 64]\n\
                 [task]\nname = \"pendulum\"\n[task.inner]\nx = 1\ny = 2\n",
            ),
            (
                "middle",
                "base = \"root\"\n[algorithm]\ngamma = 0.5\n[model]\nactor_hidden = [8]\n",
            ),
        ]);
        let merged = resolve(
            "base = \"middle\"\n[algorithm]\nlam = 0.1\n[task.inner]\ny = 3\n[runner]\nseed = 4\n",
            &lookup,
        )
        .unwrap();
        let want: toml::Table = toml::from_str(
            "[algorithm]\ngamma = 0.5\nlam = 0.1\n[model]\nactor_hidden = [8]\n\
             [task]\nname = \"pendulum\"\n[task.inner]\nx = 1\ny = 3\n[runner]\nseed = 4\n",
        )
        .unwrap();
        assert_eq!(merged, want);
        // No `base` left anywhere for the serde structs to reject.
        assert!(find_key(&merged, "base", "").is_none());
        // A file without `base` is itself.
        let plain = resolve("[runner]\nseed = 2\n", &lookup).unwrap();
        assert_eq!(plain, toml::from_str("[runner]\nseed = 2\n").unwrap());
    }

    #[test]
    fn a_base_cycle_fails_naming_the_file_and_the_chain() {
        let lookup = files(&[("a", "base = \"b\"\n"), ("b", "base = \"a\"\n")]);
        let msg = format!("{:#}", resolve("base = \"a\"\n", &lookup).unwrap_err());
        assert!(msg.starts_with("configs/b.toml: base `a`"), "{msg}");
        assert!(msg.contains("cycle: my.toml -> a -> b -> a"), "{msg}");
        let lookup = files(&[("self", "base = \"self\"\n")]);
        let msg = format!("{:#}", resolve("base = \"self\"\n", &lookup).unwrap_err());
        assert!(
            msg.contains("configs/self.toml: base `self` makes a cycle"),
            "{msg}"
        );
        // A shipped file that comes back to itself is caught at once.
        let err = resolve_base(
            toml::from_str("base = \"b\"\n").unwrap(),
            "preset `a`",
            Some("a"),
            &files(&[("a", "base = \"b\"\n"), ("b", "base = \"a\"\n")]),
        )
        .unwrap_err();
        assert!(format!("{err:#}").contains("cycle: a -> b -> a"), "{err:#}");
    }

    #[test]
    fn an_unknown_or_malformed_base_fails_naming_the_file() {
        let lookup = files(&[("a", "base = \"nope\"\n")]);
        let msg = format!("{:#}", resolve("base = \"nope\"\n", &lookup).unwrap_err());
        assert!(
            msg.starts_with("my.toml: base `nope` is not a preset"),
            "{msg}"
        );
        assert!(msg.contains("go2-flat-randpol"), "{msg}");
        let msg = format!("{:#}", resolve("base = \"a\"\n", &lookup).unwrap_err());
        assert!(msg.starts_with("configs/a.toml: base `nope`"), "{msg}");
        let msg = format!("{:#}", resolve("base = 3\n", &lookup).unwrap_err());
        assert!(msg.starts_with("my.toml: `base` = 3"), "{msg}");
        // Through the real presets, and a `base` under a section header.
        let e = TrainConfig::from_toml("base = \"go2-nope\"\n", "my.toml", &[]).unwrap_err();
        assert!(
            format!("{e:#}").contains("my.toml: base `go2-nope`"),
            "{e:#}"
        );
        let e = TrainConfig::from_toml(
            "[task]\nname = \"pendulum\"\nbase = \"pendulum-ppo\"\n",
            "my.toml",
            &[],
        )
        .unwrap_err();
        assert!(format!("{e:#}").contains("before any [section]"), "{e:#}");
    }

    #[test]
    fn a_config_text_may_build_on_a_preset_or_an_old_name() {
        let text = "base = \"go2-flat-randpol\"\n[runner]\nmax_iterations = 7\n";
        let c = TrainConfig::from_toml(text, "my.toml", &[]).unwrap();
        let want = TrainConfig::load(
            Some("go2-flat-randpol"),
            None,
            &["runner.max_iterations=7".into()],
        )
        .unwrap();
        assert_eq!(c, want);
        let old = TrainConfig::from_toml(
            &text.replace("go2-flat-randpol", "go2-randpol"),
            "my.toml",
            &[],
        )
        .unwrap();
        assert_eq!(old, want);
        // --set applies over the resolved chain.
        let c =
            TrainConfig::from_toml(text, "my.toml", &["runner.max_iterations=9".into()]).unwrap();
        assert_eq!(c.runner.max_iterations, 9);
    }

    #[test]
    fn old_names_resolve_to_their_new_presets() {
        for (old, new) in RENAMED {
            assert!(PRESETS.iter().any(|(n, _)| n == new), "{old} -> {new}");
            assert!(
                !PRESETS.iter().any(|(n, _)| n == old),
                "{old} is still a preset"
            );
            let a = TrainConfig::load(Some(old), None, &[]).unwrap();
            let b = TrainConfig::load(Some(new), None, &[]).unwrap();
            assert_eq!(a, b, "{old} -> {new}");
        }
    }

    #[test]
    fn bases_are_not_presets_and_help_lists_every_preset() {
        let e = TrainConfig::load(Some("go2-base"), None, &[]).unwrap_err();
        assert!(
            format!("{e:#}").contains("a base that presets build on"),
            "{e:#}"
        );
        let help = format!(
            "{:#}",
            TrainConfig::load(Some("help"), None, &[]).unwrap_err()
        );
        for (name, text) in PRESETS {
            assert!(
                !preset_summary(text).is_empty(),
                "{name} has no header line"
            );
            assert!(help.contains(&format!("  {name} ")), "{help}");
        }
        assert!(help.contains("go2-randpol -> go2-flat-randpol"), "{help}");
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
