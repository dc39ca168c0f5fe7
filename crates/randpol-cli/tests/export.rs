//! `randpol export`: the ONNX file, read back by an independent runtime
//! (tract), gives the same actions as the checkpoint's policy; the Go2
//! deploy files (`deploy.toml`, and Unitree RL Lab's `params/deploy.yaml`,
//! read back with a plain YAML parser) describe the task the policy was
//! trained on and agree with each other.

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
    // The file says which arrays are in which order and how an observation
    // element is formed.
    assert!(text.contains("# SDK motor order: motor_cmd[m].kp = stiffness[m]"));
    assert!(text.contains("# POLICY order (rad): motor_cmd[joint_ids_map[i]].q ="));
    assert!(text.contains("clip first, then scale"));
    assert!(!d.observation.scale_first);
    // normalizer_in_onnx tells the truth about the graph.
    let onnx = std::fs::read(run.join("exported/policy.onnx")).unwrap();
    let has_mean = onnx.windows(8).any(|w| w == b"obs_mean");
    assert_eq!(d.observation.normalizer_in_onnx, has_mean);
    // A missing target names itself.
    let (ok, _, err) = randpol(&["export", "/nonexistent/run"]);
    assert!(!ok && err.contains("/nonexistent/run"), "{err}");

    deploy_yaml_matches_deploy_toml(&run, &d);
}

/// `RUN_DIR/params/deploy.yaml` (beside `exported/`, where Unitree RL Lab's
/// deploy looks for it), read as plain YAML, carries the values of
/// `deploy.toml` in Unitree RL Lab's keys and orders.
fn deploy_yaml_matches_deploy_toml(run: &std::path::Path, d: &randpol_go2::deploy::DeployConfig) {
    use serde_norway::Value;
    let text = std::fs::read_to_string(run.join("params/deploy.yaml")).unwrap();
    let y: Value = serde_norway::from_str(&text).unwrap();
    let nums = |v: &Value| -> Vec<f64> {
        v.as_sequence()
            .unwrap_or_else(|| panic!("{v:?} is not a list"))
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let keys = |v: &Value| -> Vec<String> {
        v.as_mapping()
            .unwrap()
            .keys()
            .map(|k| k.as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(
        keys(&y),
        [
            "joint_ids_map",
            "step_dt",
            "stiffness",
            "damping",
            "default_joint_pos",
            "commands",
            "actions",
            "observations"
        ]
    );
    let ids: Vec<usize> = y["joint_ids_map"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect();
    assert_eq!(ids, d.joint_ids_map);
    assert_eq!(y["step_dt"].as_f64(), Some(d.step_dt));
    // Both gain arrays are in SDK order in both files.
    assert_eq!(nums(&y["stiffness"]), d.stiffness);
    assert_eq!(nums(&y["damping"]), d.damping);
    // Policy order in both files.
    assert_eq!(nums(&y["default_joint_pos"]), d.default_joint_pos);
    let ranges = &y["commands"]["base_velocity"]["ranges"];
    assert_eq!(nums(&ranges["lin_vel_x"]), d.lin_vel_x);
    assert_eq!(nums(&ranges["lin_vel_y"]), d.lin_vel_y);
    assert_eq!(nums(&ranges["ang_vel_z"]), d.ang_vel_z);
    assert!(ranges["heading"].is_null());
    let action = &y["actions"]["JointPositionAction"];
    assert_eq!(nums(&action["scale"]), vec![d.action_scale; 12]);
    assert_eq!(nums(&action["offset"]), d.default_joint_pos);
    assert!(action["clip"].is_null() && action["joint_ids"].is_null());
    let obs = &y["observations"];
    let names: Vec<&str> = d
        .observation
        .terms
        .iter()
        .map(|t| t.name.as_str())
        .collect();
    assert_eq!(keys(obs), names, "the terms in concatenation order");
    for t in &d.observation.terms {
        let term = &obs[t.name.as_str()];
        assert_eq!(nums(&term["scale"]), vec![t.scale; t.dim], "{}", t.name);
        assert_eq!(
            nums(&term["clip"]),
            [-d.observation.clip, d.observation.clip]
        );
        assert_eq!(term["history_length"].as_u64(), Some(1));
        assert!(term["params"].is_mapping(), "{}", t.name);
    }
    assert_eq!(
        obs["velocity_commands"]["params"]["command_name"].as_str(),
        Some("base_velocity")
    );

    // By hand, against docs/task.md: action scale 0.25, 50 Hz, the scales
    // 0.2 and 0.05, and the Go2 default pose read as the deploy reads it
    // (SDK motor joint_ids_map[i] holds policy joint i; Unitree's motor 0
    // is FR_hip, 3 FL_hip, 7 RR_thigh, 10 RL_thigh).
    assert_eq!(nums(&action["scale"]), [0.25; 12]);
    assert_eq!(y["step_dt"].as_f64(), Some(0.02));
    assert_eq!(nums(&obs["base_ang_vel"]["scale"]), [0.2; 3]);
    assert_eq!(nums(&obs["joint_vel_rel"]["scale"]), [0.05; 12]);
    assert_eq!(nums(&obs["joint_pos_rel"]["clip"]), [-100.0, 100.0]);
    let pose = nums(&y["default_joint_pos"]);
    let mut sdk = [f64::NAN; 12];
    for (i, &m) in ids.iter().enumerate() {
        sdk[m] = pose[i];
    }
    assert_eq!(
        (d.sdk_joint_names[0].as_str(), sdk[0]),
        ("FR_hip_joint", -0.1)
    );
    assert_eq!(
        (d.sdk_joint_names[3].as_str(), sdk[3]),
        ("FL_hip_joint", 0.1)
    );
    assert_eq!(
        (d.sdk_joint_names[7].as_str(), sdk[7]),
        ("RR_thigh_joint", 1.0)
    );
    assert_eq!(
        (d.sdk_joint_names[10].as_str(), sdk[10]),
        ("RL_thigh_joint", 1.0)
    );
    assert_eq!(
        (d.sdk_joint_names[1].as_str(), sdk[1]),
        ("FR_thigh_joint", 0.8)
    );
    assert_eq!(
        (d.sdk_joint_names[2].as_str(), sdk[2]),
        ("FR_calf_joint", -1.5)
    );
}
