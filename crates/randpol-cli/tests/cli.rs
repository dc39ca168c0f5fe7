//! The `randpol` binary end to end.

mod common;

use std::process::Command;

fn randpol(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_randpol"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn params_prints_the_paper_counts() {
    let (ok, out, err) = randpol(&["params", "--preset", "go2-randpol-paper"]);
    assert!(ok, "{err}");
    assert!(out.contains("trainable parameters: 5,225"), "{out}");
    assert!(out.contains("total parameters:     459,525"), "{out}");
    let (ok, out, err) = randpol(&["params", "--preset", "go2-ppo-paper"]);
    assert!(ok, "{err}");
    assert!(out.contains("trainable parameters: 377,241"), "{out}");
    assert!(out.contains("total parameters:     377,241"), "{out}");
}

#[test]
fn a_bad_set_fails_before_anything_runs_naming_the_key() {
    let dir = common::temp_dir("badset");
    let out = dir.join("run");
    let (ok, _, err) = randpol(&[
        "train",
        "--preset",
        "pendulum-ppo",
        "--set",
        "algorithm.num_mini_batch=4",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("num_mini_batch"), "{err}");
    assert!(
        !out.exists(),
        "a failed config must not create the run directory"
    );
    let (ok, _, err) = randpol(&[
        "train",
        "--preset",
        "pendulum-ppo",
        "--set",
        "algorithm.clip_param=-1",
    ]);
    assert!(!ok && err.contains("algorithm.clip_param"), "{err}");
}

#[test]
fn train_writes_a_run_directory_and_resumes_it() {
    let dir = common::temp_dir("train");
    let out = dir.join("run");
    let o = out.to_str().unwrap();
    let (ok, stdout, err) = randpol(&[
        "train",
        "--preset",
        "pendulum-randpol",
        "--out",
        o,
        "--set",
        "runner.max_iterations=6",
        "--set",
        "runner.save_interval=2",
        "--stop-after",
        "4",
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("mean reward"), "{stdout}");
    assert!(out.join("config.toml").exists());
    let ck: Vec<_> = std::fs::read_dir(out.join("checkpoints"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(ck.len(), 2, "{ck:?}");
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    assert!(csv.lines().next().unwrap().contains("Loss/value"));
    // A second plain train into the same folder is refused; --resume continues.
    let (ok, _, err) = randpol(&["train", "--preset", "pendulum-randpol", "--out", o]);
    assert!(!ok && err.contains("--resume"), "{err}");
    let (ok, stdout, err) = randpol(&["train", "--resume", o]);
    assert!(ok, "{err}");
    assert!(
        stdout.contains("resuming") && stdout.contains("from iteration 4"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7, "{csv}");
}

#[test]
fn bench_learn_prints_the_json_fields() {
    let (ok, out, err) = randpol(&[
        "bench",
        "learn",
        "--envs",
        "64",
        "--iterations",
        "1",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in ["seconds_per_iter", "us_per_sample"] {
        assert!(v["ppo"][key].as_f64().unwrap() > 0.0, "{out}");
        assert!(v["randpol"][key].as_f64().unwrap() > 0.0, "{out}");
    }
    assert!(v["ratio_per_sample"].as_f64().unwrap() > 0.0);
    assert_eq!(v["ppo"]["samples_per_iter"], 64 * 24);
    assert_eq!(v["randpol"]["samples_per_iter"], 64 * 50);
}

#[test]
fn the_flat_go2_task_trains_end_to_end_on_mujoco() {
    let dir = common::temp_dir("go2");
    let out = dir.join("run");
    let (ok, stdout, err) = randpol(&[
        "train",
        "--preset",
        "go2-randpol-flat",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "task.num_envs=16",
        "--set",
        "runner.max_iterations=2",
        "--set",
        "algorithm.num_steps_per_env=8",
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("5,225"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.contains("Curriculum/lin_vel_x_max"), "{header}");
    // The paper presets name the rough variant, which is refused clearly until it exists.
    let (ok, _, err) = randpol(&[
        "train",
        "--preset",
        "go2-randpol-paper",
        "--out",
        dir.join("rough").to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("rough"), "{err}");
}
