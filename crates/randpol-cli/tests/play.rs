//! `randpol play` through the binary: the committed flat policy filmed to
//! MP4, GIF and PNG; a run directory's robots side by side; and the errors
//! of bad input.

mod common;

use common::randpol;
use std::path::PathBuf;

fn committed_export() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/policies/go2-flat-randpol/exported")
}

/// The measured vx of the table row whose command starts with `cmd`.
fn measured_vx(stdout: &str, cmd: &str) -> f64 {
    let row = stdout
        .lines()
        .find(|l| l.contains(&format!("| {cmd} |")))
        .unwrap_or_else(|| panic!("no row for {cmd} in {stdout}"));
    row.split('|').nth(3).unwrap().trim().parse().unwrap()
}

#[test]
fn plays_the_committed_policy_into_videos() {
    let dir = common::temp_dir("play-export");
    let (mp4, gif, png) = (
        dir.join("walk.mp4"),
        dir.join("walk.gif"),
        dir.join("walk.png"),
    );
    let (ok, out, err) = randpol(&[
        "play",
        committed_export().to_str().unwrap(),
        "--commands",
        "0:0.0,0,0;0.5:0.8,0,0",
        "--segment-s",
        "2",
        "--no-randomization",
        "--width",
        "320",
        "--height",
        "240",
        "--video",
        mp4.to_str().unwrap(),
        "--video",
        gif.to_str().unwrap(),
        "--video",
        png.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    // 2.5 s at 50 frames a second; the policy walks the 0.8 m/s command.
    assert!(out.contains("125 frames for 2.5 s simulated"), "{out}");
    let vx = measured_vx(&out, "0.80, 0.00, 0.00");
    assert!(vx > 0.4, "the robot did not walk: vx {vx}\n{out}");
    for (p, what) in [
        (&mp4, "125 frames, 320x240"),
        (&gif, "125 frames, 320x240"),
        (&png, "1 frames, 320x240"),
    ] {
        assert!(p.is_file(), "{} missing", p.display());
        assert!(
            out.contains(&format!("wrote {} ({what}", p.display())),
            "{out}"
        );
    }
    assert_eq!(common::png_size(&png), (320, 240));
    // No partial files stay behind.
    let left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".partial"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn films_a_run_directorys_robots_side_by_side() {
    let dir = common::temp_dir("play-grid");
    let run = dir.join("run");
    let (ok, _, err) = randpol(&[
        "train",
        "--preset",
        "go2-flat-randpol",
        "--out",
        run.to_str().unwrap(),
        "--set",
        "task.num_envs=8",
        "--set",
        "runner.max_iterations=1",
        "--set",
        "algorithm.num_steps_per_env=8",
    ]);
    assert!(ok, "{err}");
    let png = dir.join("grid.png");
    let args = |envs: &str, grid: bool| {
        let mut a = vec![
            "play".to_string(),
            run.to_str().unwrap().into(),
            "--commands".into(),
            "0:0.5,0,0".into(),
            "--segment-s".into(),
            "0.2".into(),
            "--envs".into(),
            envs.into(),
            "--width".into(),
            "160".into(),
            "--height".into(),
            "120".into(),
            "--video".into(),
            png.to_str().unwrap().into(),
        ];
        if grid {
            a.push("--grid".into());
        }
        a
    };
    let run_args = |a: Vec<String>| randpol(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let (ok, _, err) = run_args(args("3", false));
    assert!(!ok);
    assert!(err.contains("add --grid"), "{err}");
    let (ok, out, err) = run_args(args("3", true));
    assert!(ok, "{err}");
    assert!(out.contains("run (iteration 1)"), "{out}");
    // 3 tiles: a 2 x 2 grid of 160 x 120.
    assert_eq!(common::png_size(&png), (320, 240));

    // The report's clip without ffmpeg: a warning naming it, and the
    // still made anyway.
    let report = dir.join("report");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_randpol"))
        .args([
            "report",
            run.to_str().unwrap(),
            "--out",
            report.to_str().unwrap(),
        ])
        .env("PATH", "/nonexistent")
        .output()
        .unwrap();
    let (ok, _, err) = common::outcome(&out);
    assert!(ok, "{err}");
    assert!(
        err.contains("cannot start ffmpeg") && err.contains("Debian package ffmpeg"),
        "{err}"
    );
    let clips = report.join("clips");
    assert!(!clips.join("randpol-closed-form-critic.mp4").exists());
    assert_eq!(
        common::png_size(&clips.join("randpol-closed-form-critic.png")),
        (640, 480)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_gets_a_clear_error() {
    let dir = common::temp_dir("play-errors");
    let export = committed_export();
    let export = export.to_str().unwrap();
    let out_mp4 = dir.join("x.mp4");
    let out_mp4 = out_mp4.to_str().unwrap();
    let fails = |args: &[&str], want: &str| {
        let (ok, _, err) = randpol(args);
        assert!(!ok, "{args:?} succeeded");
        assert!(err.contains(want), "{args:?}: {err}");
    };
    fails(
        &["play", export, "--camera", "overhead"],
        "unknown camera \"overhead\"",
    );
    fails(
        &["play", export, "--commands", "0:0.5,0"],
        "2 command values, not 3",
    );
    fails(
        &["play", export, "--commands", "2:0.5,0,0"],
        "must start at 0 s",
    );
    fails(
        &["play", export, "--video", "/proc/randpol/x.mp4"],
        "cannot create the folder /proc/randpol",
    );
    fails(
        &[
            "play",
            export,
            "--video",
            out_mp4,
            "--video",
            "/tmp/x.png",
            "--still-at",
            "99",
        ],
        "--still-at 99: must lie within the timeline's 48 s",
    );
    fails(&["play", export, "--fps", "0"], "must be above 0");
    fails(
        &["play", export, "--video", "clip.avi"],
        "must end in .mp4, .gif or .png",
    );
    fails(
        &["play", export, "--fps", "40", "--video", out_mp4],
        "divided by a whole number",
    );
    fails(
        &["play", dir.to_str().unwrap()],
        "neither a run directory (no checkpoints/) nor an export folder",
    );

    // A checkpoint of the pendulum is not a Go2 policy.
    let run = dir.join("pendulum");
    let (ok, _, err) = randpol(&[
        "train",
        "--preset",
        "pendulum-randpol",
        "--out",
        run.to_str().unwrap(),
        "--set",
        "runner.max_iterations=1",
    ]);
    assert!(ok, "{err}");
    fails(
        &["play", run.to_str().unwrap()],
        "another task (not the Go2)",
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
