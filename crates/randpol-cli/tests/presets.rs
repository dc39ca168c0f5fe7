//! The presets in configs/: their names, and that each resolves to exactly
//! the config it had before the presets moved to inheritance
//! (tests/fixtures/presets/<old name>.toml, written by `TrainConfig::to_toml`
//! from the old, self-contained files), so runs reproduce bit for bit.

mod common;

use common::randpol;
use randpol::config::{PRESETS, RENAMED, TrainConfig};
use std::collections::BTreeSet;
use std::path::PathBuf;

fn fixtures() -> Vec<(String, String)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/presets");
    let mut v: Vec<(String, String)> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| {
            let path = e.unwrap().path();
            let name = path.file_stem().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read_to_string(&path).unwrap())
        })
        .collect();
    v.sort();
    v
}

/// Its new name, for an old name; else itself.
fn current(name: &str) -> &str {
    RENAMED
        .iter()
        .find(|(old, _)| *old == name)
        .map_or(name, |(_, new)| new)
}

#[test]
fn every_old_preset_resolves_to_its_frozen_config_field_for_field() {
    let fixtures = fixtures();
    // One fixture per old name (a preset added later needs none).
    let old_names: BTreeSet<&str> = fixtures.iter().map(|(n, _)| n.as_str()).collect();
    let want: BTreeSet<&str> = RENAMED
        .iter()
        .map(|(old, _)| *old)
        .chain(
            PRESETS
                .iter()
                .map(|(n, _)| *n)
                .filter(|n| n.starts_with("pendulum-")),
        )
        .collect();
    assert_eq!(old_names, want);
    let reached: BTreeSet<&str> = old_names.iter().map(|n| current(n)).collect();
    let presets: BTreeSet<&str> = PRESETS.iter().map(|(n, _)| *n).collect();
    assert!(
        reached.is_subset(&presets),
        "{reached:?} not all in {presets:?}"
    );
    for (old, text) in &fixtures {
        let frozen = TrainConfig::from_toml(text, old, &[]).unwrap();
        let new = current(old);
        for name in [old.as_str(), new] {
            let now = TrainConfig::load(Some(name), None, &[]).unwrap();
            assert_eq!(
                now, frozen,
                "preset `{name}` differs from the fixture {old}.toml"
            );
            // The same text too: what a run writes as its config.toml.
            assert_eq!(now.to_toml(), frozen.to_toml(), "{name}");
        }
    }
}

#[test]
fn preset_names_run_on_fixed_axes() {
    let variants = [
        "",
        "-reference",
        "-paper",
        "-spec-text",
        "-lambda1",
        "-mlp-critic",
        "-2ms",
        "-fast",
        "-transfer",
    ];
    for (name, _) in PRESETS {
        if let Some(algo) = name.strip_prefix("pendulum-") {
            assert!(["ppo", "randpol"].contains(&algo), "{name}");
            continue;
        }
        let rest = name
            .strip_prefix("go2-")
            .unwrap_or_else(|| panic!("{name}"));
        let (terrain, rest) = rest.split_once('-').unwrap();
        let cfg = TrainConfig::load(Some(name), None, &[]).unwrap();
        let variant = match rest.strip_prefix("randpol") {
            Some(v) => {
                assert_eq!(
                    cfg.algorithm.kind,
                    randpol_core::config::AlgorithmKind::Randpol
                );
                v
            }
            None => {
                let v = rest.strip_prefix("ppo").unwrap_or_else(|| panic!("{name}"));
                assert_eq!(cfg.algorithm.kind, randpol_core::config::AlgorithmKind::Ppo);
                v
            }
        };
        assert!(variants.contains(&variant), "{name}");
        // The terrain in the name is the one it trains on.
        let toml = cfg.to_toml();
        assert!(
            toml.contains(&format!("variant = \"{terrain}\"")),
            "{name}: {toml}"
        );
        // `-paper` and only `-paper` is the paper's 4096 envs x 1000 iterations.
        let paper = cfg.runner.max_iterations == 1000 && toml.contains("num_envs = 4096");
        assert_eq!(paper, variant == "-paper", "{name}");
    }
}

#[test]
fn an_old_name_works_and_names_its_new_one_on_stderr() {
    let (ok, old_out, old_err) = randpol(&["params", "--preset", "go2-randpol"]);
    assert!(ok, "{old_err}");
    let (ok, new_out, new_err) = randpol(&["params", "--preset", "go2-flat-randpol"]);
    assert!(ok, "{new_err}");
    // The same config, under the name given.
    assert_eq!(
        old_out.replacen("go2-randpol ", "go2-flat-randpol ", 1),
        new_out
    );
    assert!(!new_err.contains("note:"), "{new_err}");
    let lines: Vec<&str> = old_err.lines().collect();
    assert_eq!(lines.len(), 1, "{old_err}");
    assert!(
        lines[0].contains("`go2-randpol` is now `go2-flat-randpol`"),
        "{old_err}"
    );
}

#[test]
fn preset_help_lists_the_new_names_and_the_old_ones() {
    let (ok, out, _) = randpol(&["train", "--preset", "help"]);
    assert!(ok, "`--preset help` is an answer, exit status 0");
    for (name, _) in PRESETS {
        assert!(out.contains(name), "{name}: {out}");
    }
    for (old, new) in RENAMED {
        assert!(out.contains(&format!("{old} -> {new}")), "{out}");
    }
}

#[test]
fn a_config_file_builds_on_a_preset() {
    let dir = common::temp_dir("preset-base");
    let file = dir.join("mine.toml");
    std::fs::write(
        &file,
        "base = \"go2-flat-ppo\"\n[runner]\nseed = 5\n[task.commands]\nlin_vel_x_init = [0.0, 0.3]\n",
    )
    .unwrap();
    let mine = TrainConfig::load(None, Some(&file), &[]).unwrap();
    let want = TrainConfig::load(
        Some("go2-flat-ppo"),
        None,
        &[
            "runner.seed=5".into(),
            "task.commands.lin_vel_x_init=[0.0, 0.3]".into(),
        ],
    )
    .unwrap();
    assert_eq!(mine, want);
    std::fs::write(&file, "base = \"go2-cycle\"\n").unwrap();
    let e = TrainConfig::load(None, Some(&file), &[]).unwrap_err();
    let msg = format!("{e:#}");
    assert!(msg.contains("mine.toml: base `go2-cycle`"), "{msg}");
}
