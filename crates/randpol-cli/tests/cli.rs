//! The `randpol` binary end to end.

mod common;

use common::{randpol, tfevents};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn list_dir(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().into_string().unwrap())
        .collect();
    v.sort();
    v
}

#[test]
fn params_prints_the_paper_counts() {
    let (ok, out, err) = randpol(&["params", "--preset", "go2-rough-randpol-paper"]);
    assert!(ok, "{err}");
    assert!(out.contains("trainable parameters: 5,225"), "{out}");
    assert!(out.contains("total parameters:     459,525"), "{out}");
    let (ok, out, err) = randpol(&["params", "--preset", "go2-rough-ppo-paper"]);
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
    refused(
        "pendulum-ppo",
        &["algorithm.clip_param=-1"],
        &["algorithm.clip_param"],
    );
    // An option that only RANDPOL's fixed features support, asked of PPO.
    refused(
        "pendulum-ppo",
        &["algorithm.actor_step=\"natural\""],
        &["algorithm.actor_step", "randpol"],
    );
    // A closed-form critic fit asked of a trained critic.
    refused(
        "pendulum-randpol",
        &[
            "model.randpol_critic=\"mlp\"",
            "algorithm.critic_fit=\"ridge\"",
        ],
        &["model.randpol_critic", "random_features"],
    );
}

/// `randpol train --preset PRESET --set ...` fails, its error naming every
/// one of `names`.
fn refused(preset: &str, sets: &[&str], names: &[&str]) {
    let mut args = vec!["train", "--preset", preset];
    for s in sets {
        args.extend(["--set", s]);
    }
    let (ok, _, err) = randpol(&args);
    assert!(!ok && names.iter().all(|n| err.contains(n)), "{err}");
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
    // A finished run trains longer under a raised budget, and its
    // config.toml records the new one; no other key may change on resume.
    let before = std::fs::read_to_string(out.join("config.toml")).unwrap();
    let (ok, _, err) = randpol(&["train", "--resume", o, "--set", "algorithm.lam=0.9"]);
    assert!(
        !ok && err.contains("algorithm.lam=0.9") && err.contains("runner.max_iterations"),
        "{err}"
    );
    // A budget below the checkpoint is refused and leaves config.toml alone.
    let (ok, _, err) = randpol(&["train", "--resume", o, "--set", "runner.max_iterations=3"]);
    assert!(!ok && err.contains("below the iteration 6"), "{err}");
    assert_eq!(
        std::fs::read_to_string(out.join("config.toml")).unwrap(),
        before
    );
    let (ok, stdout, err) = randpol(&["train", "--resume", o, "--set", "runner.max_iterations=8"]);
    assert!(ok, "{err}");
    assert!(stdout.contains("from iteration 6"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 9, "{csv}");
    let cfg = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(cfg.contains("max_iterations = 8"), "{cfg}");
}

#[test]
fn train_logs_the_same_scalars_to_tensorboard_as_to_metrics_csv() {
    let dir = common::temp_dir("tb");
    let out = dir.join("run");
    let o = out.to_str().unwrap();
    // First an unfinished run of another seed that leaves no checkpoint, so
    // a fresh run may reuse the folder: its rows and events must not show.
    let (ok, _, err) = randpol(&[
        "train",
        "--preset",
        "pendulum-ppo",
        "--out",
        o,
        "--seed",
        "7",
        "--stop-after",
        "3",
    ]);
    assert!(ok, "{err}");
    assert!(list_dir(&out.join("checkpoints")).is_empty());
    let (ok, stdout, err) = randpol(&[
        "train",
        "--preset",
        "pendulum-ppo",
        "--out",
        o,
        "--set",
        "runner.max_iterations=5",
        "--log-interval",
        "2",
    ]);
    assert!(ok, "{err}");
    // Not a terminal: plain lines and the summary block, no bar.
    assert!(stdout.contains("it     2/5 |"), "{stdout}");
    assert!(stdout.contains("Learning iteration 4/5"), "{stdout}");
    assert!(stdout.contains("Episode_Reward/pendulum_cost:"), "{stdout}");
    assert!(!stdout.contains('\x1b'), "escape codes in a pipe: {stdout}");

    let (header, rows) = common::read_metrics(&out.join("metrics.csv"));
    assert_eq!(tfevents::files(&out).len(), 2);
    let events = tfevents::run_events(&out);
    assert_eq!(rows.len(), 5);
    assert_eq!(events.len(), rows.len());
    for (row, ev) in rows.iter().zip(&events) {
        assert_eq!(row[0], Some(ev.step as f64));
        let want: Vec<(String, f32)> = header
            .iter()
            .zip(row)
            .skip(1)
            .filter_map(|(k, v)| v.map(|v| (k.clone(), v as f32)))
            .collect();
        let mut got = ev.values.clone();
        got.sort_by(|a, b| a.0.cmp(&b.0));
        let mut want = want;
        want.sort_by(|a, b| a.0.cmp(&b.0));
        assert_eq!(got, want, "step {}", ev.step);
        assert!(ev.value("Loss/value").is_some() && ev.value("iteration").is_none());
    }
    let steps: Vec<i64> = events.iter().map(|e| e.step).collect();
    assert_eq!(steps, vec![1, 2, 3, 4, 5]);
    assert!(events.windows(2).all(|w| w[0].wall_time <= w[1].wall_time));
}

#[cfg(unix)]
#[test]
fn ctrl_c_saves_the_last_iteration_and_the_run_resumes_from_it() {
    let dir = common::temp_dir("sigint");
    let out = dir.join("run");
    let o = out.to_str().unwrap();
    let log = std::fs::File::create(dir.join("stdout.txt")).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_randpol"))
        .args([
            "train",
            "--preset",
            "pendulum-ppo",
            "--out",
            o,
            "--set",
            "runner.max_iterations=100000",
            // No periodic checkpoint: the one found afterwards must be the
            // one written on the way out.
            "--set",
            "runner.save_interval=100000",
        ])
        .stdout(Stdio::from(log))
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let csv = out.join("metrics.csv");
    let t0 = Instant::now();
    loop {
        let rows = std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count().saturating_sub(1));
        if rows >= 3 {
            break;
        }
        if let Some(s) = child.try_wait().unwrap() {
            panic!("randpol exited early with {s}");
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "no rows after 60 s");
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let t1 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t1.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            panic!("randpol did not stop within 30 s of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stdout = std::fs::read_to_string(dir.join("stdout.txt")).unwrap();
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
    assert_eq!(status.code(), Some(130), "{stdout}\n{stderr}");

    let (_, rows) = common::read_metrics(&csv);
    let last = rows.last().unwrap()[0].unwrap() as usize;
    assert_eq!(last, rows.len(), "rows 1..=last, none missing");
    assert_eq!(
        list_dir(&out.join("checkpoints")),
        vec![format!("model_{last:06}.safetensors")]
    );
    assert!(
        stdout.contains(&format!("stopped at iteration {last}/100000"))
            && stdout.contains(&format!("randpol train --resume {o}")),
        "{stdout}"
    );
    let steps: Vec<i64> = tfevents::run_events(&out).iter().map(|e| e.step).collect();
    assert_eq!(steps, (1..=last as i64).collect::<Vec<_>>());

    let (ok, stdout, err) = randpol(&["train", "--resume", o, "--stop-after", "2"]);
    assert!(ok, "{err}");
    assert!(
        stdout.contains(&format!("from iteration {last} ")),
        "{stdout}"
    );
    let (_, rows) = common::read_metrics(&csv);
    let iterations: Vec<usize> = rows.iter().map(|r| r[0].unwrap() as usize).collect();
    assert_eq!(iterations, (1..=last + 2).collect::<Vec<_>>());
    // A stop by signal leaves no overlap; the restart marker drops nothing.
    let files = tfevents::files(&out);
    assert_eq!(files.len(), 2);
    let resumed = tfevents::read(&files[1]).unwrap();
    assert_eq!(resumed[1].session_status, Some(1));
    assert_eq!(resumed[1].step, last as i64 + 1);
    assert_eq!(tfevents::read(&files[0]).unwrap().len(), last + 2);
    let steps: Vec<i64> = tfevents::run_events(&out).iter().map(|e| e.step).collect();
    assert_eq!(steps, (1..=last as i64 + 2).collect::<Vec<_>>());
}

#[test]
fn a_resume_past_a_lost_tail_logs_those_iterations_again_identically() {
    let dir = common::temp_dir("tail");
    let out = dir.join("run");
    let o = out.to_str().unwrap();
    // --stop-after leaves iterations 6..=8 logged but not checkpointed,
    // as a kill -9 would.
    let (ok, _, err) = randpol(&[
        "train",
        "--preset",
        "pendulum-ppo",
        "--out",
        o,
        "--set",
        "runner.max_iterations=10",
        "--set",
        "runner.save_interval=5",
        "--stop-after",
        "8",
    ]);
    assert!(ok, "{err}");
    let (header, before) = common::read_metrics(&out.join("metrics.csv"));
    let first = tfevents::read(&tfevents::files(&out)[0]).unwrap();
    // Version, restart marker at 1, iterations 1..=8: `first[1 + it]`.
    assert_eq!(first.len(), 10);
    assert_eq!((first[1].session_status, first[1].step), (Some(1), 1));
    let (ok, stdout, err) = randpol(&["train", "--resume", o]);
    assert!(ok, "{err}");
    assert!(stdout.contains("from iteration 5 "), "{stdout}");
    let (header_after, after) = common::read_metrics(&out.join("metrics.csv"));
    assert_eq!(header_after, header);
    assert_eq!(after.len(), 10);
    let events = tfevents::run_events(&out);
    let steps: Vec<i64> = events.iter().map(|e| e.step).collect();
    assert_eq!(steps, (1..=10).collect::<Vec<_>>());
    // Timings differ between the two runs; everything learned does not.
    let learned = |k: &&String| !k.starts_with("Perf/") && *k != "time_elapsed";
    for it in 6..=8 {
        for (c, k) in header.iter().enumerate().filter(|(_, k)| learned(k)) {
            assert_eq!(before[it - 1][c], after[it - 1][c], "{k} at {it}");
            assert_eq!(
                first[1 + it].value(k),
                events[it - 1].value(k),
                "{k} at {it}"
            );
        }
        assert_eq!(first[1 + it].step, it as i64);
        assert!(events[it - 1].wall_time > first[1 + it].wall_time);
    }
}

#[test]
fn bench_env_measures_the_standing_and_the_walking_floor() {
    let policy = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/policies/go2-flat-randpol/exported"
    );
    let (ok, out, err) = randpol(&[
        "bench",
        "env",
        "--variants",
        "flat",
        "--envs",
        "8",
        "--threads",
        "1",
        "--steps",
        "4",
        "--rounds",
        "1",
        "--policy",
        policy,
        "--joint-frictionloss",
        "0.2,0",
        "--json",
    ]);
    assert!(ok, "{err}");
    let rows: Vec<serde_json::Value> = serde_json::from_str(&out).unwrap();
    let actions: Vec<(&str, f64)> = rows
        .iter()
        .map(|r| {
            (
                r["actions"].as_str().unwrap(),
                r["joint_frictionloss"].as_f64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        actions,
        [
            ("zero", 0.2),
            ("policy", 0.2),
            ("zero", 0.0),
            ("policy", 0.0)
        ]
    );
    for r in &rows {
        for k in [
            "env_steps_per_s",
            "floor_env_steps_per_s",
            "floor_solver_iterations",
            "floor_mean_contacts",
        ] {
            assert!(r[k].as_f64().unwrap() > 0.0, "{k}: {r}");
        }
    }
    let (ok, _, err) = randpol(&[
        "bench",
        "env",
        "--variants",
        "flat",
        "--envs",
        "8",
        "--threads",
        "1",
        "--actions",
        "zero",
        "--joint-frictionloss=-0.5",
    ]);
    assert!(!ok);
    assert!(err.contains("joint_frictionloss"), "{err}");
    let (ok, _, err) = randpol(&["bench", "env", "--actions", "random", "--envs", "8"]);
    assert!(!ok);
    assert!(err.contains("--actions") && err.contains("random"), "{err}");
    let (ok, _, err) = randpol(&["bench", "env", "--policy", "/nonexistent", "--envs", "8"]);
    assert!(!ok);
    assert!(
        err.contains("--policy") && err.contains("/nonexistent"),
        "{err}"
    );
}

/// `bench walk` through its whole path on a budget too small to walk: the
/// seeds train (`sweep --until-walking`), the table says they did not walk,
/// `walk.json` holds them; a rerun skips the finished seeds.
#[test]
fn bench_walk_reports_seeds_that_ran_out_of_budget() {
    let dir = common::temp_dir("walk");
    let out = dir.join("walk");
    let policy = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/policies/go2-flat-randpol/exported"
    );
    let args = [
        "bench",
        "walk",
        "--preset",
        "go2-flat-randpol",
        "--seeds",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--policy",
        policy,
        "--set",
        "task.num_envs=8",
        "--set",
        "runner.max_iterations=1",
        "--set",
        "algorithm.num_steps_per_env=4",
    ];
    let (ok, stdout, err) = randpol(&args);
    assert!(ok, "{err}");
    assert!(
        stdout.contains("| 1 | no (budget ended) | 1 | 32 |"),
        "{stdout}"
    );
    assert!(stdout.contains("| median | 0/2 |"), "{stdout}");
    // What the criterion read: no episode has ended in 4 steps.
    assert!(stdout.contains("| linear tracking | falls |"), "{stdout}");
    for seed in ["1", "2"] {
        let row = stdout
            .lines()
            .find(|l| l.starts_with(&format!("| {seed} | no (budget ended) |")))
            .unwrap_or_else(|| panic!("no row for seed {seed}: {stdout}"));
        assert!(row.ends_with("| - | - |"), "{row}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("walk.json")).unwrap()).unwrap();
    assert!(v["seeds"][0]["falls"].is_null(), "{v}");
    assert_eq!(v["walked"], 0);
    assert_eq!(v["seeds"].as_array().unwrap().len(), 2);
    assert!(v["median_env_steps"].is_null());
    // Collection against the walking floor of the runs' own 8 envs.
    let floor = v["walking_floor"]["env_steps_per_s"].as_f64().unwrap();
    assert!(floor > 0.0, "{v}");
    let seed = &v["seeds"][0];
    let collection = seed["collection_env_steps_per_s"].as_f64().unwrap();
    let ratio = seed["collection_to_floor"].as_f64().unwrap();
    assert!((ratio - collection / floor).abs() < 1e-9 * ratio, "{v}");
    let act = seed["act_share"].as_f64().unwrap();
    assert!(act > 0.0 && act < 1.0, "{v}");
    assert!(
        stdout.contains("collection against the walking floor"),
        "{stdout}"
    );
    let (ok, _, err) = randpol(&[
        "bench",
        "walk",
        "--preset",
        "go2-flat-randpol",
        "--policy",
        "/nonexistent",
        "--out",
        dir.join("no-policy").to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(
        err.contains("--policy") && err.contains("/nonexistent"),
        "{err}"
    );
    assert!(
        !dir.join("no-policy").exists(),
        "trained before the policy failed"
    );
    let (ok, stdout, err) = randpol(&args);
    assert!(ok, "{err}");
    assert!(stdout.contains("already finished"), "{stdout}");
    // Pendulum has no walking criterion.
    let pendulum = dir.join("pendulum");
    let (ok, _, err) = randpol(&[
        "train",
        "--preset",
        "pendulum-ppo",
        "--until-walking",
        "--out",
        pendulum.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("--until-walking"), "{err}");
    assert!(!pendulum.exists());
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
        "go2-flat-randpol-lambda1",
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
    // RANDPOL: the actor readout (400 x 12 + 12), the std and the critic
    // readout (401) train.
    assert!(stdout.contains("5,225"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.contains("Curriculum/lin_vel_x_max"), "{header}");
    // The collection breakdown: the env's parts add up to its time, and
    // with the act and runner parts to the collection time.
    let m = randpol::metrics::Metrics::read(&out.join("metrics.csv")).unwrap();
    let last = |k: &str| m.last(k).unwrap_or_else(|| panic!("no {k} in {header}"));
    let env_parts: f64 = [
        "Perf/physics_time",
        "Perf/rewards_time",
        "Perf/resets_time",
        "Perf/observations_time",
        "Perf/serial_time",
        "Perf/idle_time",
    ]
    .iter()
    .map(|k| last(k))
    .sum();
    assert!(last("Perf/physics_time") > 0.0);
    assert!(
        (env_parts - last("Perf/env_time")).abs() < 1e-9,
        "{env_parts}"
    );
    let collection = last("Perf/act_time") + last("Perf/env_time") + last("Perf/runner_time");
    assert!((collection - last("Perf/collection_time")).abs() < 1e-9);
    // The paper presets name the rough variant: a tiny run on the terrain
    // logs the terrain curriculum.
    let rough = dir.join("rough");
    let (ok, _, err) = randpol(&[
        "train",
        "--preset",
        "go2-rough-randpol-paper",
        "--out",
        rough.to_str().unwrap(),
        "--set",
        "task.num_envs=16",
        "--set",
        "runner.max_iterations=1",
        "--set",
        "algorithm.num_steps_per_env=4",
        "--set",
        "task.terrain.num_rows=3",
        "--set",
        "task.terrain.num_cols=4",
    ]);
    assert!(ok, "{err}");
    let csv = std::fs::read_to_string(rough.join("metrics.csv")).unwrap();
    assert!(
        csv.lines()
            .next()
            .unwrap()
            .contains("Curriculum/terrain_levels"),
        "{csv}"
    );
    // Its evaluation over every row of the 3-row map, by tile kind and level.
    let json = dir.join("rough-eval.json");
    let (ok, stdout, err) = randpol(&[
        "eval",
        rough.to_str().unwrap(),
        "--episodes",
        "12",
        "--terrain-levels",
        "all",
        "--out",
        json.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("| tile kind / level |"), "{stdout}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["terrain_levels"], "all");
    let count = |key: &str| -> u64 {
        v[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|g| g["episodes"].as_u64().unwrap())
            .sum()
    };
    assert_eq!(
        (count("per_tile_kind"), count("per_level")),
        (12, 12),
        "{v}"
    );
    for g in v["per_level"].as_array().unwrap() {
        let name = g["name"].as_str().unwrap();
        let level: f64 = name.strip_prefix("level ").unwrap().parse().unwrap();
        assert!(
            level < 3.0 && g["mean_level"].as_f64() == Some(level),
            "{g}"
        );
    }
    // Without --out it keeps clear of eval.json, which Table I reads.
    let (ok, _, err) = randpol(&[
        "eval",
        rough.to_str().unwrap(),
        "--episodes",
        "4",
        "--terrain-levels",
        "all",
    ]);
    assert!(ok, "{err}");
    assert!(rough.join("eval-all-levels.json").is_file());
    assert!(!rough.join("eval.json").exists());
    // The flat run has no rows to spread over: a clear refusal.
    let (ok, _, err) = randpol(&["eval", out.to_str().unwrap(), "--terrain-levels", "all"]);
    assert!(!ok && err.contains("not the rough variant"), "{err}");
}

/// A binary built without the `mpi` feature, started by a launcher as one
/// of several ranks, refuses with what to do instead of training alone N
/// times into one run directory.
#[cfg(not(feature = "mpi"))]
#[test]
fn train_under_a_launcher_without_mpi_support_says_how_to_build_it() {
    let dir = common::temp_dir("no-mpi");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_randpol"))
        .args(["train", "--preset", "pendulum-randpol", "--out"])
        .arg(&dir)
        .env("OMPI_COMM_WORLD_RANK", "0")
        .env("OMPI_COMM_WORLD_SIZE", "2")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("built without MPI support") && err.contains("--features mpi"),
        "{err}"
    );
    assert!(!dir.join("config.toml").exists());
}
