//! `deploy.toml` reading: every refusal names the file, the key and the
//! problem. The sample is the Go2 file `randpol export` writes, typed in
//! here so that this crate's tests need no MuJoCo; randpol-go2's tests load
//! the exporter's own output.

// The MJCF's joint ranges are its own four-decimal numbers, not pi fractions.
#![allow(clippy::approx_constant)]

use super::*;

const POLICY_NAMES: [&str; NUM_JOINTS] = [
    "FL_hip_joint",
    "FR_hip_joint",
    "RL_hip_joint",
    "RR_hip_joint",
    "FL_thigh_joint",
    "FR_thigh_joint",
    "RL_thigh_joint",
    "RR_thigh_joint",
    "FL_calf_joint",
    "FR_calf_joint",
    "RL_calf_joint",
    "RR_calf_joint",
];

pub(crate) fn go2_sample() -> DeployConfig {
    let hip = [-1.0472, 1.0472];
    let front_thigh = [-1.5708, 3.4907];
    let rear_thigh = [-0.5236, 4.5379];
    let calf = [-2.7227, -0.83776];
    let term = |kind: TermKind, offset: usize, scale: f64| ObservationTerm {
        name: kind.name().to_string(),
        offset,
        dim: kind.dim(),
        scale,
        source: "typed in by the test".to_string(),
    };
    DeployConfig {
        step_dt: 0.02,
        joint_ids_map: [3, 0, 9, 6, 4, 1, 10, 7, 5, 2, 11, 8],
        policy_joint_names: POLICY_NAMES.iter().map(|s| s.to_string()).collect(),
        sdk_joint_names: SDK_JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
        stiffness: [25.0; NUM_JOINTS],
        damping: [0.5; NUM_JOINTS],
        default_joint_pos: [
            0.1, -0.1, 0.1, -0.1, 0.8, 0.8, 1.0, 1.0, -1.5, -1.5, -1.5, -1.5,
        ],
        action_scale: 0.25,
        joint_pos_limits: [
            hip,
            hip,
            hip,
            hip,
            front_thigh,
            front_thigh,
            rear_thigh,
            rear_thigh,
            calf,
            calf,
            calf,
            calf,
        ],
        lin_vel_x: [0.0, 1.0],
        lin_vel_y: [0.0, 0.0],
        ang_vel_z: [-1.0, 1.0],
        observation: ObservationLayout {
            dim: 45,
            clip: 100.0,
            scale_first: false,
            normalizer_in_onnx: true,
            terms: vec![
                term(TermKind::BaseAngVel, 0, 0.2),
                term(TermKind::ProjectedGravity, 3, 1.0),
                term(TermKind::VelocityCommands, 6, 1.0),
                term(TermKind::JointPosRel, 9, 1.0),
                term(TermKind::JointVelRel, 21, 0.05),
                term(TermKind::LastAction, 33, 1.0),
            ],
        },
    }
}

fn sample_text() -> String {
    toml::to_string(&go2_sample()).unwrap()
}

/// Loads `text` as `dir/deploy.toml` and returns the error.
fn refusal(text: &str) -> DeployFileError {
    DeployConfig::from_toml_str(text, "exp/deploy.toml").expect_err("the file must be refused")
}

/// `sample_text()` with `from` (which must occur) replaced by `to`.
fn edited(from: &str, to: &str) -> String {
    let text = sample_text();
    assert!(text.contains(from), "{from:?} not in the sample");
    text.replacen(from, to, 1)
}

fn assert_refused(text: &str, key: &str, problem_part: &str) {
    let e = refusal(text);
    assert_eq!(e.path, Path::new("exp/deploy.toml"));
    assert_eq!(e.key, key, "{e}");
    assert!(e.problem.contains(problem_part), "{e}");
    let shown = e.to_string();
    assert!(
        shown.starts_with("exp/deploy.toml: key `") && shown.contains(key),
        "{shown}"
    );
}

#[test]
fn the_go2_sample_loads_and_round_trips() {
    let d = DeployConfig::from_toml_str(&sample_text(), "x.toml").unwrap();
    assert_eq!(d, go2_sample());
}

#[test]
fn a_file_from_disk_loads_and_a_missing_one_is_named() {
    let dir = std::env::temp_dir().join(format!("randpol-deploy-file-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("deploy.toml");
    std::fs::write(&path, sample_text()).unwrap();
    assert_eq!(DeployConfig::load(&path).unwrap(), go2_sample());
    std::fs::remove_file(&path).unwrap();
    let e = DeployConfig::load(&path).unwrap_err();
    assert_eq!((e.path.as_path(), e.key.as_str()), (path.as_path(), ""));
    assert!(e.problem.starts_with("cannot read"), "{e}");
    assert!(e.to_string().contains("deploy.toml: cannot read"), "{e}");
    std::fs::remove_dir(&dir).unwrap();
}

#[test]
fn a_file_without_joint_limits_is_told_to_re_export() {
    let text = sample_text();
    let line = text
        .lines()
        .find(|l| l.starts_with("joint_pos_limits = "))
        .unwrap();
    let old = text.replace(&format!("{line}\n"), "");
    assert_refused(&old, "joint_pos_limits", "re-export the run");
}

#[test]
fn unknown_keys_are_refused_with_their_table() {
    assert_refused(
        &edited(
            "action_scale = 0.25\n",
            "action_scale = 0.25\naction_clip = 1.0\n",
        ),
        "action_clip",
        "unknown field `action_clip`",
    );
    assert_refused(
        &edited("source = \"typed in by the test\"\n", "sauce = 1\n"),
        "observation.terms[0].sauce",
        "unknown field `sauce`",
    );
}

#[test]
fn missing_and_mistyped_keys_are_named() {
    assert_refused(
        &edited("action_scale = 0.25\n", ""),
        "action_scale",
        "missing field `action_scale`",
    );
    assert_refused(
        &edited("clip = 100.0\n", ""),
        "observation.clip",
        "missing field `clip`",
    );
    assert_refused(
        &edited("step_dt = 0.02", "step_dt = \"fast\""),
        "step_dt",
        "invalid type",
    );
    assert_refused(
        &edited("joint_ids_map = [3, ", "joint_ids_map = ["),
        "joint_ids_map",
        "invalid length 11",
    );
    assert_refused(&edited("step_dt = 0.02", "step_dt = = 0.02"), "step_dt", "");
}

#[test]
fn the_observation_terms_must_tile_its_width() {
    assert_refused(
        &edited("dim = 45", "dim = 48"),
        "observation.dim",
        "is 48, but the 6 terms add up to 45",
    );
    // The fourth term (joint_pos_rel) claims 11 elements.
    let text = sample_text();
    let at = text.find("name = \"joint_pos_rel\"").unwrap();
    let (head, tail) = text.split_at(at);
    let tail = tail.replacen("dim = 12", "dim = 11", 1);
    assert_refused(
        &format!("{head}{tail}"),
        "observation.terms[3].dim",
        "joint_pos_rel has 12 elements, not 11",
    );
    let tail = text[at..].replacen("offset = 9", "offset = 10", 1);
    assert_refused(
        &format!("{head}{tail}"),
        "observation.terms[3].offset",
        "the terms before it end at 9",
    );
    assert_refused(
        &edited("name = \"last_action\"", "name = \"gait_phase\""),
        "observation.terms[5].name",
        "`gait_phase` is not a term the runtime can compute",
    );
    assert_refused(
        &edited("clip = 100.0", "clip = 0.0"),
        "observation.clip",
        "must be finite and > 0",
    );
}

#[test]
fn the_joint_map_must_be_a_permutation_of_the_motors() {
    assert_refused(
        &edited("joint_ids_map = [3, 0,", "joint_ids_map = [3, 3,"),
        "joint_ids_map[1]",
        "SDK motor 3 appears twice",
    );
    assert_refused(
        &edited("joint_ids_map = [3,", "joint_ids_map = [12,"),
        "joint_ids_map[0]",
        "SDK motor 12 does not exist",
    );
    // A map that is a permutation but disagrees with the names.
    assert_refused(
        &edited("joint_ids_map = [3, 0,", "joint_ids_map = [0, 3,"),
        "policy_joint_names[0]",
        "is `FL_hip_joint`, but joint_ids_map[0] = 0 is SDK motor `FR_hip_joint`",
    );
}

#[test]
fn joint_names_must_be_the_go2s_twelve() {
    assert_refused(
        &edited(
            "\"FR_hip_joint\", \"FR_thigh_joint\"",
            "\"FR_thigh_joint\", \"FR_hip_joint\"",
        ),
        "sdk_joint_names[0]",
        "SDK motor 0 of the Go2 is `FR_hip_joint`",
    );
    assert_refused(
        &edited(
            "policy_joint_names = [\"FL_hip_joint\", ",
            "policy_joint_names = [",
        ),
        "policy_joint_names",
        "lists 11 joints, the Go2 has 12",
    );
}

#[test]
fn numbers_must_be_finite_and_ranges_ordered() {
    assert_refused(
        &edited("step_dt = 0.02", "step_dt = 0.0"),
        "step_dt",
        "must be > 0 s, is 0",
    );
    assert_refused(
        &edited(
            "stiffness = [25.0, 25.0, 25.0",
            "stiffness = [25.0, 25.0, nan",
        ),
        "stiffness[2]",
        "must be a finite gain >= 0, is NaN",
    );
    assert_refused(
        &edited("damping = [0.5", "damping = [-0.5"),
        "damping[0]",
        "finite gain >= 0, is -0.5",
    );
    assert_refused(
        &edited("action_scale = 0.25", "action_scale = inf"),
        "action_scale",
        "must be finite",
    );
    assert_refused(
        &edited("ang_vel_z = [-1.0, 1.0]", "ang_vel_z = [1.0, -1.0]"),
        "ang_vel_z",
        "has lo > hi",
    );
    assert_refused(
        &edited("[-2.7227, -0.83776]]", "[-0.83776, -2.7227]]"),
        "joint_pos_limits[11]",
        "has lo > hi",
    );
    // The default FL hip (0.1) outside a narrowed FL hip range.
    assert_refused(
        &edited(
            "joint_pos_limits = [[-1.0472, 1.0472]",
            "joint_pos_limits = [[-1.0472, 0.05]",
        ),
        "default_joint_pos[0]",
        "0.1 rad lies outside joint_pos_limits[0] = [-1.0472, 0.05] (FL_hip_joint)",
    );
}

#[test]
fn sdk_order_limits_follow_the_joint_map() {
    let d = go2_sample();
    let sdk = d.joint_pos_limits_sdk();
    // SDK motor 0 is FR hip (policy joint 1), motor 2 the FR calf (policy
    // 9), motor 7 the RR thigh (policy 7).
    assert_eq!(sdk[0], [-1.0472, 1.0472]);
    assert_eq!(sdk[2], [-2.7227, -0.83776]);
    assert_eq!(sdk[4], [-1.5708, 3.4907]);
    assert_eq!(sdk[7], [-0.5236, 4.5379]);
}

#[test]
fn term_kinds_know_their_names_and_widths() {
    let dims: usize = TermKind::ALL.iter().map(|k| k.dim()).sum();
    assert_eq!(dims, 45);
    for k in TermKind::ALL {
        assert_eq!(TermKind::from_name(k.name()), Some(k));
    }
    assert_eq!(TermKind::from_name("gait_phase"), None);
}
