//! `randpol export`: the ONNX file, read back by an independent runtime
//! (tract), gives the same actions as the checkpoint's policy; the Go2
//! deploy file describes the task the policy was trained on.

mod common;

use common::randpol;
use randpol::config::TrainConfig;
use randpol_core::checkpoint;
use tract_onnx::prelude::*;

/// Trains `preset` briefly into `dir/run`, exports it, and compares tract's
/// actions on the ONNX file with the checkpoint policy's on `rows` inputs.
fn export_matches(name: &str, preset: &str, overrides: &[&str]) -> std::path::PathBuf {
    let dir = common::temp_dir(name);
    let run = dir.join("run");
    let mut args = vec!["train", "--preset", preset, "--out", run.to_str().unwrap()];
    for o in overrides {
        args.extend(["--set", o]);
    }
    let (ok, _, err) = randpol(&args);
    assert!(ok, "{err}");
    let (ok, stdout, err) = randpol(&["export", run.to_str().unwrap()]);
    assert!(ok, "{err}");
    let onnx = run.join("exported/policy.onnx");
    assert!(stdout.contains("policy.onnx"), "{stdout}");

    let ckpt = std::fs::read_dir(run.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .max()
        .unwrap();
    let cfg =
        TrainConfig::from_toml(&checkpoint::read_config(&ckpt).unwrap(), "ckpt", &[]).unwrap();
    let spec = cfg.task.spec();
    let (od, ad) = (spec.obs_dim, spec.action_dim);
    let mut policy = checkpoint::load_policy(
        &ckpt,
        &cfg.algorithm,
        &cfg.model,
        od,
        cfg.critic_in_dim(),
        ad,
        1,
    )
    .unwrap();
    let model = tract_onnx::onnx()
        .model_for_path(&onnx)
        .unwrap()
        .into_optimized()
        .unwrap()
        .into_runnable()
        .unwrap();
    let mut worst = 0.0f32;
    for r in 0..20 {
        let obs: Vec<f32> = (0..od)
            .map(|i| (((r * 31 + i * 17) % 41) as f32 - 20.0) * 0.07)
            .collect();
        let mut ours = vec![0.0f32; ad];
        policy.mean_actions(&obs, 1, &mut ours);
        let input: Tensor = tract_ndarray::Array2::from_shape_vec((1, od), obs)
            .unwrap()
            .into();
        let out = model.run(tvec!(input.into())).unwrap();
        let theirs = out[0].to_plain_array_view::<f32>().unwrap();
        assert_eq!(theirs.shape(), &[1, ad]);
        for (a, b) in ours.iter().zip(theirs.iter()) {
            worst = worst.max((a - b).abs() / (1.0 + a.abs()));
        }
    }
    assert!(
        worst < 1e-4,
        "{preset}: ONNX and checkpoint actions differ by {worst}"
    );
    run
}

#[test]
fn exported_onnx_gives_the_checkpoint_actions_for_ppo_and_randpol() {
    export_matches("export-ppo", "pendulum-ppo", &["runner.max_iterations=2"]);
    export_matches(
        "export-randpol",
        "pendulum-randpol",
        &["runner.max_iterations=2"],
    );
    // The RANDPOL authors' construction: a linear feature layer, zero
    // biases, a log-std, and the sqrt(var + 1e-8) normalizer with a clip
    // small enough that the test inputs reach it.
    export_matches(
        "export-randpol-reference",
        "pendulum-randpol",
        &[
            "runner.max_iterations=2",
            "model.feature_output_activation=false",
            "model.feature_bias_init=\"zero\"",
            "model.std_parametrization=\"log\"",
            "algorithm.obs_normalizer=\"running_mean_std\"",
            "algorithm.obs_norm_clip=0.5",
        ],
    );
}

#[test]
fn a_go2_export_writes_the_deploy_file() {
    let run = export_matches(
        "export-go2",
        "go2-flat-randpol-lambda1",
        &[
            "task.num_envs=8",
            "runner.max_iterations=1",
            "algorithm.num_steps_per_env=8",
        ],
    );
    let text = std::fs::read_to_string(run.join("exported/deploy.toml")).unwrap();
    let d: randpol_go2::deploy::DeployConfig = toml::from_str(&text).unwrap();
    assert_eq!(d.joint_ids_map, randpol_go2::JOINT_IDS_MAP);
    assert_eq!(d.step_dt, 0.02);
    assert_eq!(d.observation.dim, 45);
    assert_eq!(d.lin_vel_x, [0.0, 1.0]);
    assert_eq!(d.ang_vel_z, [-1.0, 1.0]);
    // A missing target names itself.
    let (ok, _, err) = randpol(&["export", "/nonexistent/run"]);
    assert!(!ok && err.contains("/nonexistent/run"), "{err}");
}
