//! The run lifecycle end to end through the binary: train -> eval -> report
//! on the Go2 task, and a sweep that skips finished seeds and resumes an
//! interrupted one.

mod common;

use common::randpol;

use std::path::Path;

fn tiny_go2(preset: &str, out: &Path, seed: &str) {
    let (ok, _, err) = randpol(&[
        "train",
        "--preset",
        preset,
        "--out",
        out.to_str().unwrap(),
        "--seed",
        seed,
        "--set",
        "task.num_envs=16",
        "--set",
        "runner.max_iterations=3",
        "--set",
        "algorithm.num_steps_per_env=8",
    ]);
    assert!(ok, "{err}");
}

/// Last non-empty value of `column` in a run's metrics.csv (`None` when the
/// run never logged it).
fn last_value(run: &Path, column: &str) -> Option<f64> {
    let (header, rows) = common::read_metrics(&run.join("metrics.csv"));
    let k = header.iter().position(|c| c == column)?;
    rows.iter().rev().find_map(|r| r[k])
}

#[test]
fn train_eval_report_on_the_go2_task() {
    let root = common::temp_dir("pipeline");
    let runs = [
        ("go2-flat-randpol-lambda1", root.join("rp-s1"), "1"),
        ("go2-flat-randpol-lambda1", root.join("rp-s2"), "2"),
        ("go2-flat-ppo", root.join("ppo-s1"), "1"),
    ];
    for (preset, dir, seed) in &runs {
        tiny_go2(preset, dir, seed);
        let names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        for want in ["config.toml", "metrics.csv", "checkpoints"] {
            assert!(
                names.iter().any(|n| n == want),
                "{want} missing in {names:?}"
            );
        }
        assert!(
            names.iter().any(|n| n.starts_with("events.out.tfevents.")),
            "{names:?}"
        );
        assert!(dir.join("checkpoints/model_000003.safetensors").is_file());
    }

    // Eval: the fixed grid, 25 episodes = one per command.
    let (ok, stdout, err) = randpol(&["eval", runs[0].1.to_str().unwrap(), "--episodes", "25"]);
    assert!(ok, "{err}");
    assert!(
        stdout.contains("| mean reward | linear tracking |"),
        "{stdout}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(runs[0].1.join("eval.json")).unwrap())
            .unwrap();
    assert_eq!(v["episodes"], 25);
    assert_eq!(v["iteration"], 3);
    assert_eq!(v["per_command"].as_array().unwrap().len(), 25);
    let lin = v["track_lin_vel_xy"].as_f64().unwrap();
    let falls = v["fall_fraction"].as_f64().unwrap();
    assert!((0.0..=1.5).contains(&lin), "{lin}");
    assert!((0.0..=1.0).contains(&falls), "{falls}");
    // The grid's mean |cmd - v| for a robot that barely moves is near the
    // grid's mean command speed (0.5 m/s), and never above 2 m/s.
    let exy = v["error_vel_xy"].as_f64().unwrap();
    assert!(exy > 0.0 && exy < 2.0, "{exy}");
    // The same protocol and seed give the same numbers.
    let (ok, _, err) = randpol(&[
        "eval",
        runs[0]
            .1
            .join("checkpoints/model_000003.safetensors")
            .to_str()
            .unwrap(),
        "--episodes",
        "25",
        "--out",
        root.join("again.json").to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let w: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("again.json")).unwrap()).unwrap();
    assert_eq!(v["mean_reward"], w["mean_reward"]);
    // `--set task.*` plays the policy on a changed task (here a weakened
    // actuator), says so in the JSON, and refuses keys outside the task.
    let weak = root.join("weak.json");
    let (ok, stdout, err) = randpol(&[
        "eval",
        runs[0].1.to_str().unwrap(),
        "--episodes",
        "25",
        "--set",
        "task.randomization.kp_scale=true",
        "--set",
        "task.randomization.kp_scale_range=[0.3, 0.3]",
        "--out",
        weak.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("task changed: task.randomization.kp_scale=true"));
    let x: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&weak).unwrap()).unwrap();
    assert_eq!(x["task_overrides"].as_array().unwrap().len(), 2);
    assert_ne!(v["mean_reward"], x["mean_reward"]);
    assert!(v.get("task_overrides").is_none());
    let (ok, _, err) = randpol(&[
        "eval",
        runs[0].1.to_str().unwrap(),
        "--set",
        "algorithm.gamma=0.9",
    ]);
    assert!(!ok && err.contains("--set algorithm.gamma=0.9"), "{err}");
    let (ok, _, err) = randpol(&[
        "eval",
        runs[0].1.to_str().unwrap(),
        "--set",
        "task.randomization.kp_scael=true",
    ]);
    assert!(!ok && err.contains("kp_scael"), "{err}");
    for (extra, want) in [
        (
            vec!["--set", "task.commands.curriculum=true"],
            "task.commands.",
        ),
        (
            vec![
                "--set",
                "task.randomization.push=true",
                "--no-randomization",
            ],
            "--no-randomization",
        ),
    ] {
        let mut a = vec!["eval", runs[0].1.to_str().unwrap()];
        a.extend(extra);
        let (ok, _, err) = randpol(&a);
        assert!(!ok && err.contains(want), "{err}");
    }
    // Without --out, a changed task does not overwrite the run's eval.json.
    let (ok, stdout, err) = randpol(&[
        "eval",
        runs[0].1.to_str().unwrap(),
        "--episodes",
        "25",
        "--set",
        "task.randomization.kd_scale=true",
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("eval-set.json"), "{stdout}");
    let again: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(runs[0].1.join("eval.json")).unwrap())
            .unwrap();
    assert_eq!(again, v, "eval.json untouched");

    // Report over the three runs.
    let out = root.join("report");
    let mut args = vec!["report"];
    let dirs: Vec<String> = runs
        .iter()
        .map(|r| r.1.to_str().unwrap().to_string())
        .collect();
    args.extend(dirs.iter().map(String::as_str));
    args.extend(["--out", out.to_str().unwrap()]);
    let (ok, stdout, err) = randpol(&args);
    assert!(ok, "{err}");
    assert!(
        stdout.contains("RANDPOL") && stdout.contains("PPO"),
        "{stdout}"
    );
    for png in [
        "reward.png",
        "track_lin_vel.png",
        "track_ang_vel.png",
        "curriculum.png",
    ] {
        common::png_size(&out.join(png));
    }
    // Table I's mean reward is the mean over seeds of each run's last
    // Train/mean_reward (when a run has one: 3 tiny iterations may end no
    // episode, and then the cell is empty on both sides).
    let csv = std::fs::read_to_string(out.join("table1.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = csv
        .lines()
        .find(|l| l.starts_with("RANDPOL,"))
        .unwrap()
        .split(',')
        .collect();
    let col = header
        .iter()
        .position(|h| *h == "mean_reward_mean")
        .unwrap();
    if let (Some(a), Some(b)) = (
        last_value(&runs[0].1, "Train/mean_reward"),
        last_value(&runs[1].1, "Train/mean_reward"),
    ) {
        let want = (a + b) / 2.0;
        let got: f64 = row[col].parse().unwrap();
        assert!((got - want).abs() < 1e-9, "table {got} vs metrics {want}");
    }
    // go2-flat-randpol-lambda1 is the paper's RANDPOL: the actor readout (400 x 12
    // + 12), the std (12) and the critic readout (401) train, 5,225; plus
    // the frozen 45-500-400 (223,400) and 60-500-400 (230,900) features:
    // 459,525.
    let t2 = std::fs::read_to_string(out.join("table2.md")).unwrap();
    assert!(
        t2.contains("| RANDPOL | 2 |")
            && t2.contains("5,225")
            && t2.contains("459,525")
            && t2.contains("377,241"),
        "{t2}"
    );
}

#[test]
fn sweep_skips_finished_seeds_and_resumes_an_interrupted_one() {
    let root = common::temp_dir("sweep");
    let parent = root.join("sw");
    // Seed 2 was cut short after 1 of 3 iterations.
    let (ok, _, err) = randpol(&[
        "train",
        "--preset",
        "pendulum-randpol",
        "--seed",
        "2",
        "--out",
        parent.join("pendulum-randpol-s2").to_str().unwrap(),
        "--set",
        "runner.max_iterations=3",
        "--set",
        "runner.save_interval=1",
        "--stop-after",
        "1",
    ]);
    assert!(ok, "{err}");
    let sweep = |extra: &[&str]| {
        let mut a = vec![
            "sweep",
            "--preset",
            "pendulum-randpol",
            "--seeds",
            "2",
            "--out",
            parent.to_str().unwrap(),
            "--set",
            "runner.max_iterations=3",
            "--set",
            "runner.save_interval=1",
            "--eval-episodes",
            "10",
        ];
        a.extend(extra);
        randpol(&a)
    };
    let (ok, stdout, err) = sweep(&[]);
    assert!(ok, "{err}");
    assert!(stdout.contains("seed 1 ->"), "{stdout}");
    assert!(stdout.contains("seed 2 stopped at iteration 1"), "{stdout}");
    for s in [1, 2] {
        let d = parent.join(format!("pendulum-randpol-s{s}"));
        assert!(d.join("checkpoints/model_000003.safetensors").is_file());
        assert!(d.join("eval.json").is_file());
        let rows = std::fs::read_to_string(d.join("metrics.csv"))
            .unwrap()
            .lines()
            .count();
        assert_eq!(rows, 4, "seed {s}: header + 3 iterations");
    }
    assert!(parent.join("report/table1.md").is_file());
    common::png_size(&parent.join("report/reward.png"));
    let (ok, stdout, err) = sweep(&[]);
    assert!(ok, "{err}");
    assert_eq!(stdout.matches("already finished").count(), 2, "{stdout}");
    // A larger budget trains both seeds on and evaluates them again.
    for s in [1, 2] {
        let d = parent.join(format!("pendulum-randpol-s{s}"));
        std::fs::write(d.join("eval.json"), "stale").unwrap();
    }
    let (ok, stdout, err) = sweep(&["--set", "runner.max_iterations=4"]);
    assert!(ok, "{err}");
    assert_eq!(
        stdout.matches("stopped at iteration 3").count(),
        2,
        "{stdout}"
    );
    for s in [1, 2] {
        let d = parent.join(format!("pendulum-randpol-s{s}"));
        assert!(d.join("checkpoints/model_000004.safetensors").is_file());
        let eval = std::fs::read_to_string(d.join("eval.json")).unwrap();
        assert!(eval.contains("mean_reward"), "seed {s}: {eval}");
    }
}

/// Parameters of a checkpoint, bit for bit (the safetensors payload after
/// the header, which also carries the wall-clock-free run state).
fn tensors(path: &Path) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    bytes[8 + n..].to_vec()
}

#[test]
fn a_corrupt_newest_checkpoint_falls_back_and_the_run_ends_bit_identical() {
    let root = common::temp_dir("fallback");
    let train = |out: &Path, extra: &[&str]| {
        let mut a = vec![
            "train",
            "--preset",
            "pendulum-ppo",
            "--out",
            out.to_str().unwrap(),
            "--set",
            "runner.max_iterations=6",
            "--set",
            "runner.save_interval=2",
        ];
        a.extend(extra);
        randpol(&a)
    };
    let straight = root.join("straight");
    let (ok, _, err) = train(&straight, &[]);
    assert!(ok, "{err}");

    // Killed after iteration 5: checkpoints 2 and 4 exist; then the newest
    // one is cut in half (a crash of the disk, not of our atomic write).
    let cut = root.join("cut");
    let (ok, _, err) = train(&cut, &["--stop-after", "5"]);
    assert!(ok, "{err}");
    let newest = cut.join("checkpoints/model_000004.safetensors");
    let bytes = std::fs::read(&newest).unwrap();
    std::fs::write(&newest, &bytes[..bytes.len() / 2]).unwrap();
    let (ok, stdout, err) = randpol(&["train", "--resume", cut.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(
        err.contains("model_000004.safetensors") && err.contains("previous checkpoint"),
        "{err}"
    );
    assert!(stdout.contains("from iteration 2"), "{stdout}");
    let last = "checkpoints/model_000006.safetensors";
    assert!(
        tensors(&straight.join(last)) == tensors(&cut.join(last)),
        "the resumed run's final parameters differ from the uninterrupted run's"
    );
    let rows = std::fs::read_to_string(cut.join("metrics.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, 7, "header + 6 iterations");
}
