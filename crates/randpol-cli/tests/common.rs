//! Shared helpers for the integration tests.
#![allow(dead_code)]

use randpol::config::TrainConfig;
use randpol_core::runner::OnPolicyRunner;

pub fn config(preset: &str, overrides: &[&str]) -> TrainConfig {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    TrainConfig::load(Some(preset), None, &o).unwrap()
}

pub fn runner_from(cfg: &TrainConfig) -> OnPolicyRunner {
    OnPolicyRunner::new(
        cfg.algorithm.clone(),
        cfg.model.clone(),
        cfg.runner.clone(),
        cfg.task.build().unwrap(),
    )
    .unwrap()
}

pub fn runner(preset: &str, overrides: &[&str]) -> OnPolicyRunner {
    runner_from(&config(preset, overrides))
}

pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("randpol-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
