//! The deploy files that travel with an exported Go2 policy: what a robot
//! runtime needs to build the policy's observation and turn its actions into
//! motor commands.
//!
//! - [`DeployConfig`], written as `deploy.toml` (the project's config
//!   format, every key commented by [`annotate_toml`]). Its types live in
//!   `randpol_go2_sdk::deploy_file`, so that the robot runtime reads the
//!   file without linking MuJoCo; they are re-exported here.
//! - [`RlLabDeploy`], the same values in Unitree RL Lab's `params/deploy.yaml`
//!   layout, which its C++ deploy (`State_RLBase`) loads beside
//!   `exported/policy.onnx`.
//!
//! Two joint orders appear (see [`crate::model`]): **policy order** (all
//! hips, all thighs, all calves; each FL FR RL RR) for actions, the default
//! pose and every per-joint observation term, and **SDK motor order**
//! (FR FL RR RL legs, each hip thigh calf; the `motor_cmd` index) for the PD
//! gains. `joint_ids_map[i]` is the SDK motor of policy joint `i`.

use crate::env::{
    ANG_VEL_SCALE, JOINT_VEL_SCALE, OBS_ANG_VEL, OBS_CLIP, OBS_COMMAND, OBS_DIM, OBS_GRAVITY,
    OBS_JOINT_POS, OBS_JOINT_VEL, OBS_LAST_ACTION,
};
use crate::{DEFAULT_POSE, Go2TaskConfig, JOINT_IDS_MAP, JOINT_POS_LIMITS, NUM_JOINTS, names};
pub use randpol_go2_sdk::deploy_file::{DeployConfig, ObservationLayout, ObservationTerm};
use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;
use std::fmt;

/// The deploy file of a policy trained on `task`; `normalizer_in_onnx` says
/// whether its `policy.onnx` carries an observation normalizer.
pub fn deploy_config(task: &Go2TaskConfig, normalizer_in_onnx: bool) -> DeployConfig {
    let term = |name: &str, offset: usize, dim: usize, scale: f64, source: &str| ObservationTerm {
        name: name.into(),
        offset,
        dim,
        scale,
        source: source.into(),
    };
    let mut stiffness = [0.0; NUM_JOINTS];
    let mut damping = [0.0; NUM_JOINTS];
    for &sdk in &JOINT_IDS_MAP {
        stiffness[sdk] = task.kp;
        damping[sdk] = task.kd;
    }
    DeployConfig {
        step_dt: task.step_dt(),
        joint_ids_map: JOINT_IDS_MAP,
        policy_joint_names: names::POLICY_JOINTS.iter().map(|s| s.to_string()).collect(),
        sdk_joint_names: names::SDK_JOINTS.iter().map(|s| s.to_string()).collect(),
        stiffness,
        damping,
        default_joint_pos: DEFAULT_POSE,
        action_scale: task.action_scale,
        joint_pos_limits: JOINT_POS_LIMITS,
        lin_vel_x: task.commands.lin_vel_x_limit,
        lin_vel_y: [0.0, 0.0],
        ang_vel_z: task.commands.ang_vel_z_limit,
        observation: ObservationLayout {
            dim: OBS_DIM,
            clip: OBS_CLIP,
            scale_first: false,
            normalizer_in_onnx,
            terms: vec![
                term(
                    "base_ang_vel",
                    OBS_ANG_VEL,
                    3,
                    ANG_VEL_SCALE,
                    "imu_state.gyroscope (body frame, rad/s)",
                ),
                term(
                    "projected_gravity",
                    OBS_GRAVITY,
                    3,
                    1.0,
                    "imu_state.quaternion (w, x, y, z): q^-1 (0, 0, -1)",
                ),
                term(
                    "velocity_commands",
                    OBS_COMMAND,
                    3,
                    1.0,
                    "the user's (vx, vy, wz)",
                ),
                term(
                    "joint_pos_rel",
                    OBS_JOINT_POS,
                    NUM_JOINTS,
                    1.0,
                    "motor_state[joint_ids_map[i]].q - default_joint_pos[i]",
                ),
                term(
                    "joint_vel_rel",
                    OBS_JOINT_VEL,
                    NUM_JOINTS,
                    JOINT_VEL_SCALE,
                    "motor_state[joint_ids_map[i]].dq",
                ),
                term(
                    "last_action",
                    OBS_LAST_ACTION,
                    NUM_JOINTS,
                    1.0,
                    "the policy's previous output",
                ),
            ],
        },
    }
}

/// The comment `deploy.toml` carries above key `key` of table `table` (""
/// for the top level; a table's own comment is keyed by its header name with
/// `key` empty).
fn toml_comment(table: &str, key: &str) -> Option<&'static [&'static str]> {
    Some(match (table, key) {
        ("", "step_dt") => &["Policy period (s): run policy.onnx once per step_dt."],
        ("", "joint_ids_map") => &[
            "Policy joint i is SDK motor joint_ids_map[i]: its command goes to",
            "motor_cmd[joint_ids_map[i]], its reading comes from motor_state[joint_ids_map[i]].",
        ],
        ("", "policy_joint_names") => {
            &["POLICY order: actions, default_joint_pos and every per-joint observation term."]
        }
        ("", "sdk_joint_names") => &["SDK motor order: index = motor_cmd / motor_state slot."],
        ("", "stiffness") => &["SDK motor order: motor_cmd[m].kp = stiffness[m] (N m / rad)."],
        ("", "damping") => &["SDK motor order: motor_cmd[m].kd = damping[m] (N m s / rad)."],
        ("", "default_joint_pos") => &[
            "POLICY order (rad): motor_cmd[joint_ids_map[i]].q =",
            "action_scale * action[i] + default_joint_pos[i].",
        ],
        ("", "action_scale") => &["Applied to the raw policy output; actions are not clipped."],
        ("", "joint_pos_limits") => &[
            "POLICY order: [lo, hi] (rad) of each joint, the model's joint range; the",
            "runtime clamps every position target to it.",
        ],
        ("", "lin_vel_x") => &[
            "Command ranges the policy was trained up to; clamp the user's command to them.",
            "vx (m/s).",
        ],
        ("", "lin_vel_y") => &["vy (m/s)."],
        ("", "ang_vel_z") => &["wz (rad/s)."],
        ("observation", "") => &[
            "The input `obs` [1, dim] of policy.onnx: the terms below concatenated in",
            "order, per-joint terms in POLICY order.",
        ],
        ("observation", "dim") => &["Width of `obs`."],
        ("observation", "clip") => {
            &["Every element is clamp(value, -clip, clip) * scale: clip first, then scale."]
        }
        ("observation", "scale_first") => &["false: the clip comes before the scale."],
        ("observation", "normalizer_in_onnx") => &[
            "true: the training run's observation normalizer is folded into policy.onnx;",
            "false: the run had none. Either way feed policy.onnx the clipped, scaled",
            "observation and do not normalize it again.",
        ],
        ("observation.terms", "") => &[
            "obs[offset .. offset + dim] = clamp(value, -clip, clip) * scale, value read",
            "from `source`.",
        ],
        _ => return None,
    })
}

/// `text` (a [`DeployConfig`] as the toml crate writes it) with a comment
/// line above each key and table that says what a reader cannot guess: the
/// joint order of each array, the clip-then-scale order, the normalizer.
pub fn annotate_toml(text: &str) -> String {
    let mut out = String::new();
    let mut table = String::new();
    let mut headers_seen = Vec::new();
    let push = |out: &mut String, lines: &[&str]| {
        for l in lines {
            out.push_str("# ");
            out.push_str(l);
            out.push('\n');
        }
    };
    for line in text.lines() {
        let t = line.trim();
        if t.starts_with('[') && t.ends_with(']') {
            table = t.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            if !headers_seen.contains(&table) {
                if let Some(c) = toml_comment(&table, "") {
                    push(&mut out, c);
                }
                headers_seen.push(table.clone());
            }
        } else if let Some((key, _)) = t.split_once('=')
            && let Some(c) = toml_comment(&table, key.trim())
        {
            push(&mut out, c);
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// The command group name Unitree RL Lab's `velocity_commands` term reads
/// its ranges from (`commands.<name>.ranges`).
pub const RL_LAB_COMMAND: &str = "base_velocity";

/// Unitree RL Lab's `params/deploy.yaml`, as its exporter
/// (`export_deploy_cfg.py`) writes it and its C++ deploy reads it: keys in
/// that file's order. `stiffness` and `damping` are in SDK motor order
/// (`motor_cmd[m].kp = stiffness[m]`); `default_joint_pos`, the action's
/// `scale`/`offset` and the per-joint observation terms are in policy order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RlLabDeploy {
    pub joint_ids_map: Vec<usize>,
    pub step_dt: f64,
    pub stiffness: Vec<f64>,
    pub damping: Vec<f64>,
    pub default_joint_pos: Vec<f64>,
    pub commands: RlLabCommands,
    pub actions: RlLabActions,
    pub observations: RlLabObservations,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RlLabCommands {
    pub base_velocity: RlLabVelocityCommand,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RlLabVelocityCommand {
    pub ranges: RlLabRanges,
}

/// The deploy clamps the joystick's (ly, -lx, -rx) to these.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RlLabRanges {
    pub lin_vel_x: [f64; 2],
    pub lin_vel_y: [f64; 2],
    pub ang_vel_z: [f64; 2],
    /// No heading command (always null).
    pub heading: Option<[f64; 2]>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RlLabActions {
    #[serde(rename = "JointPositionAction")]
    pub joint_position_action: RlLabJointPositionAction,
}

/// `processed = raw * scale + offset`, then the per-joint clip if any; the
/// deploy sends `processed[i]` to `motor_cmd[joint_ids_map[i]].q`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RlLabJointPositionAction {
    /// Per joint `[lo, hi]`; null, as randpol does not clip actions.
    pub clip: Option<Vec<[f64; 2]>>,
    pub joint_names: Vec<String>,
    /// Policy order.
    pub scale: Vec<f64>,
    /// Policy order: the default pose.
    pub offset: Vec<f64>,
    /// Null: every joint in `joint_ids_map`.
    pub joint_ids: Option<Vec<usize>>,
}

/// One observation term: each element `clamp(v, clip[0], clip[1]) *
/// scale[j]` (the deploy's default order, `scale_first: false`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RlLabObsTerm {
    pub params: BTreeMap<String, String>,
    pub clip: Option<[f64; 2]>,
    pub scale: Vec<f64>,
    pub history_length: usize,
}

/// The observation terms by name, in concatenation order: a YAML mapping
/// whose key order is the order of the policy input, so it is kept as a
/// list of pairs (serde's maps would not keep it).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RlLabObservations(pub Vec<(String, RlLabObsTerm)>);

impl Serialize for RlLabObservations {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (name, term) in &self.0 {
            m.serialize_entry(name, term)?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for RlLabObservations {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Ordered;
        impl<'de> Visitor<'de> for Ordered {
            type Value = RlLabObservations;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a mapping of observation terms")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Self::Value, A::Error> {
                let mut terms = Vec::new();
                while let Some(entry) = a.next_entry()? {
                    terms.push(entry);
                }
                Ok(RlLabObservations(terms))
            }
        }
        d.deserialize_map(Ordered)
    }
}

/// The Unitree RL Lab deploy file carrying the values of `d`.
pub fn rl_lab_deploy(d: &DeployConfig) -> RlLabDeploy {
    let o = &d.observation;
    let observations = o
        .terms
        .iter()
        .map(|t| {
            let mut params = BTreeMap::new();
            if t.name == "velocity_commands" {
                params.insert("command_name".to_string(), RL_LAB_COMMAND.to_string());
            }
            let term = RlLabObsTerm {
                params,
                clip: Some([-o.clip, o.clip]),
                scale: vec![t.scale; t.dim],
                history_length: 1,
            };
            (t.name.clone(), term)
        })
        .collect();
    RlLabDeploy {
        joint_ids_map: d.joint_ids_map.to_vec(),
        step_dt: d.step_dt,
        stiffness: d.stiffness.to_vec(),
        damping: d.damping.to_vec(),
        default_joint_pos: d.default_joint_pos.to_vec(),
        commands: RlLabCommands {
            base_velocity: RlLabVelocityCommand {
                ranges: RlLabRanges {
                    lin_vel_x: d.lin_vel_x,
                    lin_vel_y: d.lin_vel_y,
                    ang_vel_z: d.ang_vel_z,
                    heading: None,
                },
            },
        },
        actions: RlLabActions {
            joint_position_action: RlLabJointPositionAction {
                clip: None,
                joint_names: vec![".*".to_string()],
                scale: vec![d.action_scale; NUM_JOINTS],
                offset: d.default_joint_pos.to_vec(),
                joint_ids: None,
            },
        },
        observations: RlLabObservations(observations),
    }
}

/// `params/deploy.yaml` for `d`: `header` (each line made a comment), a
/// comment on the orders, then [`rl_lab_deploy`] as YAML.
pub fn rl_lab_yaml(d: &DeployConfig, header: &str) -> Result<String, serde_norway::Error> {
    assert!(
        !d.observation.scale_first,
        "Unitree RL Lab's scale_first key is left out: its default is clip first"
    );
    let mut out = String::new();
    for l in header.lines() {
        out.push_str(&format!("# {l}\n"));
    }
    let normalizer = if d.observation.normalizer_in_onnx {
        "is folded into policy.onnx: feed it the clipped, scaled observation"
    } else {
        "is absent (the run had none): policy.onnx takes the clipped, scaled observation"
    };
    out.push_str(&format!(
        "# Unitree RL Lab layout. SDK motor order: stiffness, damping. Policy order:\n\
         # default_joint_pos, actions scale/offset, joint_pos_rel, joint_vel_rel,\n\
         # last_action. joint_ids_map[i] = SDK motor of policy joint i. Each observation\n\
         # element is clipped, then scaled (scale_first false, the default).\n\
         # The observation normalizer {normalizer}.\n"
    ));
    out.push_str(&serde_norway::to_string(&rl_lab_deploy(d))?);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_deploy_file_matches_the_task() {
        let d = deploy_config(&Go2TaskConfig::default(), true);
        assert_eq!(d.step_dt, 0.02);
        assert_eq!(d.joint_ids_map, [3, 0, 9, 6, 4, 1, 10, 7, 5, 2, 11, 8]);
        // Policy joint 0 (FL hip) is SDK motor 3, whose name is FL_hip_joint.
        assert_eq!(
            d.sdk_joint_names[d.joint_ids_map[0]],
            d.policy_joint_names[0]
        );
        for i in 0..NUM_JOINTS {
            assert_eq!(
                d.sdk_joint_names[d.joint_ids_map[i]],
                d.policy_joint_names[i]
            );
        }
        assert_eq!(d.stiffness, [25.0; NUM_JOINTS]);
        assert_eq!(d.damping, [0.5; NUM_JOINTS]);
        assert_eq!(d.action_scale, 0.25);
        assert!(!d.observation.scale_first);
        assert!(d.observation.normalizer_in_onnx);
        let terms = &d.observation.terms;
        let covered: usize = terms.iter().map(|t| t.dim).sum();
        assert_eq!(covered, OBS_DIM);
        for w in terms.windows(2) {
            assert_eq!(w[0].offset + w[0].dim, w[1].offset, "terms are contiguous");
        }
        assert_eq!(d.joint_pos_limits, crate::JOINT_POS_LIMITS);
        // Calves (policy joints 8..12) bend backwards only.
        assert_eq!(d.joint_pos_limits[8], [-2.7227, -0.83776]);
        let text = toml::to_string(&d).unwrap();
        let back: DeployConfig = toml::from_str(&text).unwrap();
        assert_eq!(back, d);
    }

    #[test]
    fn the_robot_runtime_accepts_the_exported_file() {
        for normalizer in [false, true] {
            let d = deploy_config(&Go2TaskConfig::default(), normalizer);
            let text = format!(
                "# a header line\n{}",
                annotate_toml(&toml::to_string(&d).unwrap())
            );
            let back = DeployConfig::from_toml_str(&text, "exported/deploy.toml")
                .unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(back, d);
        }
    }

    #[test]
    fn deploy_toml_comments_every_key_with_its_order() {
        let d = deploy_config(&Go2TaskConfig::default(), false);
        let text = annotate_toml(&toml::to_string(&d).unwrap());
        let back: DeployConfig = toml::from_str(&text).unwrap();
        assert_eq!(back, d, "the comments change no value");
        // Every key outside the term tables, and every table header, has a
        // comment right above it (its first occurrence for headers).
        let lines: Vec<&str> = text.lines().collect();
        let mut table = "";
        let mut keys = 0;
        for (n, l) in lines.iter().enumerate() {
            if l.starts_with('[') {
                let first = !lines[..n].contains(l);
                table = l.trim_matches(|c| c == '[' || c == ']');
                assert!(!first || lines[n - 1].starts_with("# "), "{l} uncommented");
            } else if !l.starts_with('#') && l.contains(" = ") && table != "observation.terms" {
                assert!(n > 0 && lines[n - 1].starts_with("# "), "{l} uncommented");
                keys += 1;
            }
        }
        assert_eq!(keys, 12 + 4, "top-level and [observation] keys");
        let above = |key: &str| {
            let n = lines
                .iter()
                .position(|l| l.starts_with(&format!("{key} = ")))
                .unwrap();
            lines[..n]
                .iter()
                .rev()
                .take_while(|l| l.starts_with('#'))
                .copied()
                .collect::<Vec<_>>()
                .join(" ")
        };
        assert!(above("stiffness").contains("SDK motor order"));
        assert!(above("damping").contains("SDK motor order"));
        assert!(above("default_joint_pos").contains("POLICY order"));
        assert!(above("policy_joint_names").contains("POLICY order"));
        assert!(above("joint_pos_limits").contains("POLICY order"));
        assert!(above("clip").contains("clip first, then scale"));
        assert!(above("normalizer_in_onnx").contains("folded into policy.onnx"));
        assert!(text.contains("scale_first = false\n"));
        assert!(text.contains("normalizer_in_onnx = false\n"));
    }

    /// Unitree RL Lab's keys in its exporter's order; the observation terms
    /// its C++ deploy registers (`observations.h`).
    const RL_LAB_KEYS: [&str; 8] = [
        "joint_ids_map",
        "step_dt",
        "stiffness",
        "damping",
        "default_joint_pos",
        "commands",
        "actions",
        "observations",
    ];
    const RL_LAB_TERMS: [&str; 7] = [
        "base_ang_vel",
        "projected_gravity",
        "velocity_commands",
        "joint_pos_rel",
        "joint_vel_rel",
        "last_action",
        "gait_phase",
    ];

    #[test]
    fn the_rl_lab_yaml_carries_the_deploy_values() {
        let d = deploy_config(&Go2TaskConfig::default(), true);
        let text = rl_lab_yaml(&d, "a header\nof two lines").unwrap();
        assert!(text.starts_with("# a header\n# of two lines\n# Unitree RL Lab layout."));
        assert!(text.contains("normalizer is folded into policy.onnx"));
        let y: RlLabDeploy = serde_norway::from_str(&text).unwrap();
        assert_eq!(y, rl_lab_deploy(&d));

        // Field by field against the deploy.toml values.
        assert_eq!(y.joint_ids_map, d.joint_ids_map);
        assert_eq!(y.step_dt, d.step_dt);
        assert_eq!(y.stiffness, d.stiffness);
        assert_eq!(y.damping, d.damping);
        assert_eq!(y.default_joint_pos, d.default_joint_pos);
        let r = &y.commands.base_velocity.ranges;
        assert_eq!(
            (r.lin_vel_x, r.lin_vel_y, r.ang_vel_z),
            (d.lin_vel_x, d.lin_vel_y, d.ang_vel_z)
        );
        assert_eq!(r.heading, None);
        let a = &y.actions.joint_position_action;
        assert_eq!(a.scale, vec![d.action_scale; NUM_JOINTS]);
        assert_eq!(a.offset, d.default_joint_pos);
        assert_eq!((&a.clip, &a.joint_ids), (&None, &None));
        let obs = &y.observations.0;
        assert_eq!(obs.len(), d.observation.terms.len());
        for ((name, t), ours) in obs.iter().zip(&d.observation.terms) {
            assert_eq!(name, &ours.name, "concatenation order");
            assert!(RL_LAB_TERMS.contains(&name.as_str()), "{name}");
            assert_eq!(t.scale, vec![ours.scale; ours.dim], "{name}");
            assert_eq!(t.clip, Some([-d.observation.clip, d.observation.clip]));
            assert_eq!(t.history_length, 1);
            let cmd = (name == "velocity_commands").then_some(RL_LAB_COMMAND);
            assert_eq!(t.params.get("command_name").map(String::as_str), cmd);
        }
        // The deploy forms one input group only when the first term has
        // `params`; the key order is the exporter's.
        let v: serde_norway::Value = serde_norway::from_str(&text).unwrap();
        let m = v.as_mapping().unwrap();
        let keys: Vec<&str> = m.keys().map(|k| k.as_str().unwrap()).collect();
        assert_eq!(keys, RL_LAB_KEYS);
        let first = m["observations"]
            .as_mapping()
            .unwrap()
            .values()
            .next()
            .unwrap();
        assert!(first["params"].is_mapping());
        assert!(m["commands"]["base_velocity"]["ranges"]["heading"].is_null());

        // By hand, against docs/task.md: action scale 0.25, clip 100, the
        // scales 0.2 and 0.05, kp 25 / kd 0.5, 50 Hz.
        assert_eq!(a.scale, [0.25; NUM_JOINTS]);
        assert_eq!(y.step_dt, 0.02);
        assert_eq!((y.stiffness[0], y.damping[11]), (25.0, 0.5));
        assert_eq!(obs[0].1.scale, [0.2; 3]);
        assert_eq!(obs[0].1.clip, Some([-100.0, 100.0]));
        assert_eq!(obs[4].1.scale, [0.05; NUM_JOINTS]);
        let dims: Vec<usize> = obs.iter().map(|(_, t)| t.scale.len()).collect();
        assert_eq!(dims, [3, 3, 3, 12, 12, 12]);
        // The Go2 default pose, read as the deploy reads it: policy joint i
        // sits at SDK motor joint_ids_map[i]. FR (SDK 0-2), FL (3-5),
        // RR (6-8), RL (9-11), each hip thigh calf.
        let mut sdk_pose = [f64::NAN; NUM_JOINTS];
        for (i, &m) in y.joint_ids_map.iter().enumerate() {
            sdk_pose[m] = y.default_joint_pos[i];
        }
        assert_eq!(
            sdk_pose,
            [
                -0.1, 0.8, -1.5, 0.1, 0.8, -1.5, -0.1, 1.0, -1.5, 0.1, 1.0, -1.5
            ]
        );
        assert_eq!(
            y.default_joint_pos,
            [
                0.1, -0.1, 0.1, -0.1, 0.8, 0.8, 1.0, 1.0, -1.5, -1.5, -1.5, -1.5
            ]
        );

        let none = deploy_config(&Go2TaskConfig::default(), false);
        let text = rl_lab_yaml(&none, "").unwrap();
        assert!(text.contains("normalizer is absent"));
    }
}
