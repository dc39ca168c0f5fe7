//! `randpol report` on synthetic run directories with hand-computed answers.
//!
//! Two RANDPOL seeds (40 iterations each) and three PPO seeds (30, 35 and 40
//! iterations). Every row before the last few carries generic values; the
//! trailing rows are spelled out so that Table I's 100-episode pooling can be
//! computed by hand:
//! - RANDPOL s1: last two rows 60 and 50 episodes (110 >= 100: both pooled);
//! - RANDPOL s2: last row 120 episodes (alone);
//! - PPO A: 40, 40, then a row with no episode, then 30 (three rows pooled);
//! - PPO B: no `Train/episodes` column, last row without tracking values
//!   (the row before it stands);
//! - PPO C: last row exactly 100 episodes (alone; the row before must not count).

mod common;

use randpol::report::{self, Report, Stat};
use std::path::{Path, PathBuf};
use std::process::Command;

const COLUMNS: [&str; 13] = [
    "iteration",
    "total_steps",
    "time_elapsed",
    "Perf/learning_time",
    // 0.01 s in every row: Table II's GAE-free column is 0.01 below.
    "Perf/returns_time",
    "Train/mean_reward",
    "Train/episodes",
    "Episode_Reward/track_lin_vel_xy",
    "Episode_Reward/track_ang_vel_z",
    "Metrics/error_vel_xy",
    "Metrics/error_vel_yaw",
    "Curriculum/lin_vel_x_max",
    "Curriculum/ang_vel_z_max",
];

/// One synthetic run: generic rows, then `tail` overriding the last rows'
/// episodes and Table I values `[episodes, lin, ang, err_xy, err_yaw]`
/// (`None` = empty cells).
struct Synth {
    preset: &'static str,
    iterations: usize,
    steps_per_iteration: usize,
    seconds_per_iteration: f64,
    /// Mean of Perf/learning_time; each row is off by a ramp that averages out.
    learning_time: f64,
    final_reward: f64,
    with_episodes: bool,
    tail: Vec<Option<[f64; 5]>>,
    phase: f64,
}

/// Train/mean_reward away from the last row: a rising, wiggling curve.
fn generic_reward(s: &Synth, i: usize) -> f64 {
    s.final_reward * i as f64 / s.iterations as f64 + 2.0 * (0.5 * i as f64 + s.phase).sin()
}

fn metrics_csv(s: &Synth) -> String {
    let columns: Vec<&str> = COLUMNS
        .iter()
        .copied()
        .filter(|c| s.with_episodes || *c != "Train/episodes")
        .collect();
    let mut out = columns.join(",") + "\n";
    let n = s.iterations;
    for i in 1..=n {
        let x = i as f64;
        let mut cells: Vec<String> = vec![
            i.to_string(),
            (i * s.steps_per_iteration).to_string(),
            format!("{}", x * s.seconds_per_iteration),
            format!("{}", s.learning_time + 0.001 * (x - (n as f64 + 1.0) / 2.0)),
            "0.01".to_string(),
        ];
        // The first two iterations finish no episode, as in a real run.
        let early = i <= 2;
        let reward = if i == n {
            Some(s.final_reward)
        } else if early {
            None
        } else {
            Some(generic_reward(s, i))
        };
        cells.push(reward.map(|r| format!("{r}")).unwrap_or_default());
        let tail_index = (i + s.tail.len()).checked_sub(n + 1);
        let table1: Option<[f64; 5]> = match tail_index {
            Some(k) => s.tail[k],
            None if early => None,
            None => Some([
                20.0,
                0.3 + 0.02 * x + 0.05 * (0.7 * x + s.phase).sin(),
                0.2 + 0.01 * x + 0.03 * (0.9 * x + s.phase).cos(),
                0.8 - 0.01 * x,
                0.9 - 0.012 * x,
            ]),
        };
        if s.with_episodes {
            cells.push(table1.map(|v| v[0]).unwrap_or(0.0).to_string());
        }
        for k in 1..5 {
            cells.push(table1.map(|v| format!("{}", v[k])).unwrap_or_default());
        }
        cells.push(format!("{}", (0.5 + 0.02 * x).min(1.0)));
        cells.push(format!("{}", (0.5 + 0.015 * x).min(1.0)));
        out += &(cells.join(",") + "\n");
    }
    out
}

fn write_run(dir: &Path, s: &Synth) {
    std::fs::create_dir_all(dir.join("checkpoints")).unwrap();
    let cfg = common::config(s.preset, &[]);
    std::fs::write(dir.join("config.toml"), cfg.to_toml()).unwrap();
    std::fs::write(dir.join("metrics.csv"), metrics_csv(s)).unwrap();
}

fn randpol(phase: f64) -> Synth {
    Synth {
        // The paper's recipe: random-feature critic, 5,225 trainable.
        preset: "go2-flat-randpol-spec-text",
        iterations: 40,
        steps_per_iteration: 1024 * 50,
        seconds_per_iteration: 2.5,
        learning_time: 0.05,
        final_reward: 21.0,
        with_episodes: true,
        tail: Vec::new(),
        phase,
    }
}

fn ppo(iterations: usize, phase: f64) -> Synth {
    Synth {
        preset: "go2-flat-ppo",
        iterations,
        steps_per_iteration: 1024 * 24,
        seconds_per_iteration: 4.0,
        learning_time: 0.07,
        final_reward: 28.0,
        with_episodes: true,
        tail: Vec::new(),
        phase,
    }
}

/// The five runs, in the order given on the command line (PPO and RANDPOL
/// interleaved, to check the grouping).
fn synth_runs() -> Vec<(&'static str, Synth)> {
    let r1 = Synth {
        tail: vec![
            Some([50.0, 1.0, 0.40, 0.30, 0.50]),
            Some([60.0, 1.2, 0.62, 0.19, 0.39]),
        ],
        ..randpol(0.0)
    };
    let r2 = Synth {
        final_reward: 22.0,
        seconds_per_iteration: 2.6,
        learning_time: 0.06,
        tail: vec![Some([120.0, 1.3, 0.60, 0.28, 0.36])],
        ..randpol(1.0)
    };
    let pa = Synth {
        tail: vec![
            Some([30.0, 1.0, 0.80, 0.30, 0.40]),
            None,
            Some([40.0, 1.5, 0.70, 0.25, 0.30]),
            Some([40.0, 1.6, 0.75, 0.20, 0.20]),
        ],
        ..ppo(30, 0.5)
    };
    let pb = Synth {
        final_reward: 30.0,
        learning_time: 0.075,
        with_episodes: false,
        tail: vec![Some([0.0, 1.35, 0.66, 0.24, 0.22]), None],
        ..ppo(35, 1.5)
    };
    let pc = Synth {
        final_reward: 35.0,
        learning_time: 0.08,
        tail: vec![
            Some([20.0, 2.0, 2.0, 2.0, 2.0]),
            Some([100.0, 1.45, 0.71, 0.21, 0.19]),
        ],
        ..ppo(40, 2.5)
    };
    vec![
        ("ppo-s1", pa),
        ("randpol-s1", r1),
        ("ppo-s2", pb),
        ("randpol-s2", r2),
        ("ppo-s3", pc),
    ]
}

/// Writes the runs under `<root>/runs/` and returns their directories.
fn make_runs(root: &Path) -> Vec<PathBuf> {
    synth_runs()
        .into_iter()
        .map(|(name, s)| {
            let d = root.join("runs").join(name);
            write_run(&d, &s);
            d
        })
        .collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9 * b.abs().max(1.0)
}

fn assert_stat(s: Option<Stat>, n: usize, mean: f64, std: f64) {
    let s = s.expect("a value");
    assert_eq!(s.n, n, "{s:?}");
    assert!(close(s.mean, mean), "mean {} != {mean}", s.mean);
    assert!(close(s.std.unwrap(), std), "std {:?} != {std}", s.std);
}

#[test]
fn randpol_under_a_trained_critic_is_its_own_group() {
    let root = common::temp_dir("report-methods");
    let mut dirs = make_runs(&root);
    let d = root.join("runs").join("randpol-mlp-s1");
    write_run(
        &d,
        &Synth {
            preset: "go2-flat-randpol-mlp-critic",
            ..randpol(0.5)
        },
    );
    dirs.push(d);
    let report = Report::load(&dirs).unwrap();
    let labels: Vec<&str> = report.groups.iter().map(|g| g.label()).collect();
    assert_eq!(labels, ["RANDPOL", "RANDPOL (MLP critic)", "PPO"]);
    let sizes: Vec<usize> = report.groups.iter().map(|g| g.runs.len()).collect();
    assert_eq!(sizes, [2, 1, 3]);
    // The authors' recipe (closed-form critic readout) is a group of its own, first.
    let d = root.join("runs").join("randpol-reference-s1");
    write_run(
        &d,
        &Synth {
            preset: "go2-flat-randpol-reference",
            ..randpol(0.5)
        },
    );
    dirs.push(d);
    let report = Report::load(&dirs).unwrap();
    let labels: Vec<&str> = report.groups.iter().map(|g| g.label()).collect();
    assert_eq!(
        labels,
        [
            "RANDPOL (closed-form critic)",
            "RANDPOL",
            "RANDPOL (MLP critic)",
            "PPO"
        ]
    );
}

#[test]
fn a_group_of_two_recipes_names_the_settings_they_differ_in() {
    let root = common::temp_dir("report-recipes");
    let dirs = make_runs(&root);
    let report = Report::load(&dirs).unwrap();
    // Seeds of one preset per method: nothing to warn about.
    assert!(
        report
            .groups
            .iter()
            .all(|g| g.differing_settings().is_empty()),
        "{:?}",
        report
            .groups
            .iter()
            .map(|g| g.differing_settings())
            .collect::<Vec<_>>()
    );
    // The SPEC-text RANDPOL and the lambda-1 flat preset are both "RANDPOL".
    let d = root.join("runs").join("randpol-lambda1-s1");
    write_run(
        &d,
        &Synth {
            preset: "go2-flat-randpol-lambda1",
            ..randpol(0.5)
        },
    );
    let mut dirs = dirs;
    dirs.push(d);
    let report = Report::load(&dirs).unwrap();
    let rp = &report.groups[0];
    assert_eq!((rp.label(), rp.runs.len()), ("RANDPOL", 3));
    let keys = rp.differing_settings();
    for k in [
        "algorithm.lam",
        "algorithm.num_steps_per_env",
        "algorithm.actor_step",
    ] {
        assert!(keys.iter().any(|x| x == k), "{k} missing from {keys:?}");
    }
    assert!(!keys.iter().any(|x| x == "model.actor_hidden"), "{keys:?}");
}

#[test]
fn table1_pools_the_last_100_episodes_and_takes_std_across_seeds() {
    let root = common::temp_dir("report-table1");
    let report = Report::load(&make_runs(&root)).unwrap();
    let labels: Vec<&str> = report.groups.iter().map(|g| g.label()).collect();
    assert_eq!(labels, ["RANDPOL", "PPO"]);
    let (r, p) = (&report.groups[0], &report.groups[1]);
    let names: Vec<String> = p
        .runs
        .iter()
        .map(|r| r.dir.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["ppo-s1", "ppo-s2", "ppo-s3"]);

    // Per run, by hand.
    let r1 = r.runs[0].table1().map(Option::unwrap);
    // (50 * 1.0 + 60 * 1.2) / 110 etc.
    let want = [
        21.0,
        122.0 / 110.0,
        57.2 / 110.0,
        26.4 / 110.0,
        48.4 / 110.0,
    ];
    for (g, w) in r1.iter().zip(want) {
        assert!(close(*g, w), "RANDPOL s1 {r1:?} != {want:?}");
    }
    let pa = p.runs[0].table1().map(Option::unwrap);
    // (30 a + 40 b + 40 c) / 110, the empty row skipped.
    let want = [
        28.0,
        154.0 / 110.0,
        82.0 / 110.0,
        27.0 / 110.0,
        32.0 / 110.0,
    ];
    for (g, w) in pa.iter().zip(want) {
        assert!(close(*g, w), "PPO A {pa:?} != {want:?}");
    }
    assert_eq!(
        p.runs[1].table1().map(Option::unwrap),
        [30.0, 1.35, 0.66, 0.24, 0.22]
    );
    assert_eq!(
        p.runs[2].table1().map(Option::unwrap),
        [35.0, 1.45, 0.71, 0.21, 0.19]
    );

    // Across seeds: two values a, b have std |a - b| / sqrt(2).
    let t = r.table1();
    let s2 = std::f64::consts::SQRT_2;
    assert_stat(t[0], 2, 21.5, 1.0 / s2);
    assert_stat(
        t[1],
        2,
        (122.0 / 110.0 + 1.3) / 2.0,
        (1.3 - 122.0 / 110.0) / s2,
    );
    assert_stat(t[2], 2, 0.56, 0.08 / s2);
    assert_stat(t[3], 2, 0.26, 0.04 / s2);
    assert_stat(t[4], 2, 0.40, 0.08 / s2);
    let t = p.table1();
    // 28, 30, 35: mean 31, squared deviations 9 + 1 + 16 = 26, / 2.
    assert_stat(t[0], 3, 31.0, 13.0f64.sqrt());
    // 1.4, 1.35, 1.45: deviations 0, -0.05, 0.05.
    assert_stat(t[1], 3, 1.4, 0.05);
    // 82/110 = 0.745455, 0.66, 0.71: mean 0.705152, std 0.042933.
    let s = t[2].unwrap();
    assert_eq!(s.n, 3);
    assert!((s.mean - 0.705152).abs() < 1e-6, "{s:?}");
    assert!((s.std.unwrap() - 0.042933).abs() < 1e-6, "{s:?}");

    let md = report.table1().markdown();
    assert!(
        md.contains("| RANDPOL | 2 | 21.500 ± 0.707 | 1.205 ± 0.135 | 0.560 ± 0.057 | 0.260 ± 0.028 | 0.400 ± 0.057 |"),
        "{md}"
    );
    assert!(
        md.contains("| PPO | 3 | 31.000 ± 3.606 | 1.400 ± 0.050 | 0.705 ± 0.043 | 0.232 ± 0.019 | 0.234 ± 0.052 |"),
        "{md}"
    );
    // Kept when a test fails (the panic skips this), for a look at the files.
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn table2_counts_parameters_and_averages_learning_time() {
    let root = common::temp_dir("report-table2");
    let report = Report::load(&make_runs(&root)).unwrap();
    let r = report.groups[0].cost();
    // Runs' means 0.05 and 0.06 (the ramp averages out; its last row is not it).
    assert_stat(r.learning_time, 2, 0.055, 0.01 / std::f64::consts::SQRT_2);
    assert_eq!((r.trainable[0], r.total[0]), (5_225, 459_525));
    assert_eq!(r.iterations, [40, 40]);
    assert_eq!(r.env_steps, [2_048_000, 2_048_000]);
    // 40 * 2.5 and 40 * 2.6.
    assert_stat(r.wall_clock, 2, 102.0, 4.0 / std::f64::consts::SQRT_2);
    let p = report.groups[1].cost();
    assert_stat(p.learning_time, 3, 0.075, 0.005);
    assert_stat(p.learning_time_no_gae, 3, 0.065, 0.005);
    assert_eq!((p.trainable[0], p.total[0]), (377_241, 377_241));
    assert_eq!(p.iterations, [30, 35, 40]);
    // 120, 140, 160 s.
    assert_stat(p.wall_clock, 3, 140.0, 20.0);

    let md = report.table2().markdown();
    assert!(
        md.contains(
            "| RANDPOL | 2 | 0.0550 ± 0.0071 | 0.0450 ± 0.0071 | 5,225 | 459,525 | 40 | 2,048,000 | 102.0 ± 2.8 |"
        ),
        "{md}"
    );
    assert!(
        md.contains(
            "| PPO | 3 | 0.0750 ± 0.0050 | 0.0650 ± 0.0050 | 377,241 | 377,241 | 30 to 40 | 737,280 to 983,040 | 140.0 ± 20.0 |"
        ),
        "{md}"
    );
    let _ = std::fs::remove_dir_all(&root);
}

fn csv_rows(text: &str) -> Vec<Vec<String>> {
    text.lines()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

#[test]
fn write_produces_tables_csv_and_figures() {
    let root = common::temp_dir("report-write");
    let report = Report::load(&make_runs(&root)).unwrap();
    let out = root.join("out");
    let console = report.write(&out).unwrap();
    assert!(console.contains("## Table I") && console.contains("## Table II"));
    assert_eq!(
        std::fs::read_to_string(out.join("table1.md")).unwrap(),
        report.table1().markdown()
    );
    assert_eq!(
        std::fs::read_to_string(out.join("table2.md")).unwrap(),
        report.table2().markdown()
    );
    assert!(!out.join("eval.md").exists(), "no run has an eval.json");

    let t1 = csv_rows(&std::fs::read_to_string(out.join("table1.csv")).unwrap());
    assert_eq!(t1.len(), 3);
    assert_eq!(
        t1[0][..4],
        ["algorithm", "seeds", "mean_reward_mean", "mean_reward_std"]
    );
    assert_eq!(t1[0].len(), 12);
    assert_eq!(t1[1][..2], ["RANDPOL", "2"]);
    assert_eq!(t1[2][..2], ["PPO", "3"]);
    let num = |s: &str| s.parse::<f64>().unwrap();
    assert!(close(num(&t1[1][2]), 21.5));
    assert!(close(num(&t1[1][3]), 1.0 / std::f64::consts::SQRT_2));
    assert!(close(num(&t1[2][4]), 1.4) && close(num(&t1[2][5]), 0.05));
    let t2 = csv_rows(&std::fs::read_to_string(out.join("table2.csv")).unwrap());
    assert_eq!(
        t2[0],
        [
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
            "wall_clock_std"
        ]
    );
    assert_eq!(t2[1][6..10], ["5225", "459525", "40", "2048000"]);
    assert_eq!(
        t2[2][6..10],
        ["377241", "377241", "30 to 40", "737280 to 983040"]
    );
    assert!(close(num(&t2[2][2]), 0.075) && close(num(&t2[2][4]), 0.065));
    assert!(close(num(&t2[2][10]), 140.0));

    for f in ["reward.png", "track_lin_vel.png", "track_ang_vel.png"] {
        assert_eq!(common::png_size(&out.join(f)), report::FIGURE_SIZE, "{f}");
    }
    assert_eq!(
        common::png_size(&out.join("curriculum.png")),
        report::CURRICULUM_FIGURE_SIZE
    );
    assert_eq!(report::FIGURE_SIZE, (1200, 750));
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn curves_average_the_runs_that_reach_each_env_step_count() {
    let root = common::temp_dir("report-curves");
    let report = Report::load(&make_runs(&root)).unwrap();
    let ppo = &report.groups[1];
    let runs = synth_runs();
    let curve = ppo.curve("Train/mean_reward");
    // Iterations 1 and 2 have no reward in any run; x is env steps
    // (1024 envs x 24 steps per PPO iteration).
    let at = |it: u64| it * 1024 * 24;
    assert_eq!(curve.first().unwrap().env_steps, at(3));
    assert_eq!(curve.last().unwrap().env_steps, at(40));
    // Past 35 only the 40-iteration run: its value, no band.
    let last = curve.last().unwrap();
    assert_eq!((last.n, last.mean, last.half_width), (1, 35.0, None));
    // At 30 all three: A's last row (28) and B's and C's generic values.
    let at30 = curve.iter().find(|p| p.env_steps == at(30)).unwrap();
    let v = [
        28.0,
        generic_reward(&runs[2].1, 30),
        generic_reward(&runs[4].1, 30),
    ];
    let mean = v.iter().sum::<f64>() / 3.0;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
    assert_eq!(at30.n, 3);
    assert!(close(at30.mean, mean));
    // t_{0.975, 2} = 4.302653.
    assert!((at30.half_width.unwrap() - 4.302653 * sd / 3.0f64.sqrt()).abs() < 1e-5);
    // Between 31 and 35 two runs (B, C).
    let at33 = curve.iter().find(|p| p.env_steps == at(33)).unwrap();
    assert_eq!(at33.n, 2);
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn eval_json_adds_a_table_and_a_broken_one_is_skipped() {
    let root = common::temp_dir("report-eval");
    let dirs = make_runs(&root);
    std::fs::write(
        dirs[1].join("eval.json"),
        r#"{"mean_reward": 20.5, "track_lin_vel_xy": 1.25, "track_ang_vel_z": 0.5,
            "error_vel_xy": 0.25, "error_vel_yaw": 0.375, "episodes": 100}"#,
    )
    .unwrap();
    std::fs::write(dirs[0].join("eval.json"), "{ not json").unwrap();
    let report = Report::load(&dirs).unwrap();
    let t = report.eval_table().expect("one run has an eval.json");
    assert_eq!(t.md_rows.len(), 1, "PPO's eval.json does not parse: no row");
    assert_eq!(
        t.md_rows[0],
        [
            "RANDPOL",
            "1",
            "20.500 ± -",
            "1.250 ± -",
            "0.500 ± -",
            "0.250 ± -",
            "0.375 ± -"
        ]
    );
    assert_eq!(
        t.csv_rows[0],
        [
            "RANDPOL", "1", "20.5", "", "1.25", "", "0.5", "", "0.25", "", "0.375", ""
        ]
    );
    let out = root.join("out");
    report.write(&out).unwrap();
    assert!(
        std::fs::read_to_string(out.join("eval.md"))
            .unwrap()
            .contains("| RANDPOL | 1 | 20.500 ± - |")
    );
    assert!(out.join("eval.csv").is_file());
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn missing_files_and_empty_metrics_are_named() {
    let root = common::temp_dir("report-errors");
    let dirs = make_runs(&root);
    std::fs::remove_file(dirs[2].join("metrics.csv")).unwrap();
    let e = format!("{:#}", Report::load(&dirs).unwrap_err());
    assert!(e.contains("ppo-s2/metrics.csv not found"), "{e}");

    std::fs::write(dirs[2].join("metrics.csv"), "").unwrap();
    let e = format!("{:#}", Report::load(&dirs).unwrap_err());
    assert!(e.contains("ppo-s2/metrics.csv is empty"), "{e}");

    std::fs::remove_file(dirs[3].join("config.toml")).unwrap();
    let e = format!("{:#}", Report::load(&dirs[3..]).unwrap_err());
    assert!(e.contains("randpol-s2/config.toml not found"), "{e}");

    let e = format!("{:#}", Report::load(&[root.join("nowhere")]).unwrap_err());
    assert!(e.contains("nowhere is not a directory"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}

fn randpol_cmd(args: &[&str], env: &[(&str, &str)]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_randpol"))
        .args(args)
        // The font search must not depend on the caller's environment.
        .env_remove(report::FONT_ENV)
        .envs(env.iter().copied())
        .output()
        .unwrap();
    common::outcome(&out)
}

#[test]
fn the_binary_prints_both_tables_and_writes_next_to_the_runs() {
    let root = common::temp_dir("report-bin");
    let dirs = make_runs(&root);
    let args: Vec<&str> = std::iter::once("report")
        .chain(dirs.iter().map(|d| d.to_str().unwrap()))
        .collect();
    let (ok, out, err) = randpol_cmd(&args, &[]);
    assert!(ok, "{err}");
    assert!(out.contains("| RANDPOL | 2 | 21.500 ± 0.707 |"), "{out}");
    assert!(out.contains("| PPO | 3 | 31.000 ± 3.606 |"), "{out}");
    assert!(
        out.contains("| RANDPOL | 2 | 0.0550 ± 0.0071 | 0.0450 ± 0.0071 | 5,225 | 459,525 |"),
        "{out}"
    );
    // The default output folder: the runs' common parent.
    let report_dir = root.join("runs").join("report");
    for f in [
        "table1.md",
        "table1.csv",
        "table2.md",
        "table2.csv",
        "reward.png",
        "curriculum.png",
    ] {
        assert!(report_dir.join(f).is_file(), "{f} missing: {out}");
    }

    let (ok, _, err) = randpol_cmd(
        &[
            "report",
            dirs[0].to_str().unwrap(),
            "--out",
            root.join("o").to_str().unwrap(),
        ],
        &[(report::FONT_ENV, "/no/such/font.ttf")],
    );
    assert!(!ok);
    assert!(
        err.contains("/no/such/font.ttf") && err.contains("make setup"),
        "{err}"
    );
    let not_a_font = dirs[0].join("metrics.csv");
    let (ok, _, err) = randpol_cmd(
        &[
            "report",
            dirs[0].to_str().unwrap(),
            "--out",
            root.join("o").to_str().unwrap(),
        ],
        &[(report::FONT_ENV, not_a_font.to_str().unwrap())],
    );
    assert!(!ok);
    assert!(err.contains("is not a TrueType/OpenType font"), "{err}");

    let (ok, _, err) = randpol_cmd(&["report"], &[]);
    assert!(!ok && err.contains("RUN_DIR"), "{err}");
    let _ = std::fs::remove_dir_all(&root);
}
