//! The deploy file that travels with an exported Go2 policy: what a robot
//! runtime needs to build the policy's observation and turn its actions into
//! motor commands, as Unitree RL Lab's `deploy.yaml` carries it (here TOML,
//! the project's config format).

use crate::env::{
    ANG_VEL_SCALE, JOINT_VEL_SCALE, OBS_ANG_VEL, OBS_CLIP, OBS_COMMAND, OBS_DIM, OBS_GRAVITY,
    OBS_JOINT_POS, OBS_JOINT_VEL, OBS_LAST_ACTION,
};
use crate::model::PHYSICS_DT;
use crate::{DEFAULT_POSE, Go2TaskConfig, JOINT_IDS_MAP, NUM_JOINTS, names};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeployConfig {
    /// Policy period (s): physics dt x decimation.
    pub step_dt: f64,
    /// Policy joint `i` drives SDK motor `joint_ids_map[i]`.
    pub joint_ids_map: [usize; NUM_JOINTS],
    /// Joint names in policy order and in SDK order.
    pub policy_joint_names: Vec<String>,
    pub sdk_joint_names: Vec<String>,
    /// PD gains per SDK motor (the robot's own PD runs them).
    pub stiffness: [f64; NUM_JOINTS],
    pub damping: [f64; NUM_JOINTS],
    /// Joint target = `action_scale * action + default_joint_pos`, policy order.
    pub default_joint_pos: [f64; NUM_JOINTS],
    pub action_scale: f64,
    /// Command limits the policy was trained up to: vx (m/s), vy, wz (rad/s).
    pub lin_vel_x: [f64; 2],
    pub lin_vel_y: [f64; 2],
    pub ang_vel_z: [f64; 2],
    pub observation: ObservationLayout,
}

/// The policy observation: terms in order, each `clip(scale * value)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationLayout {
    pub dim: usize,
    pub clip: f64,
    pub terms: Vec<ObservationTerm>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationTerm {
    pub name: String,
    /// First index in the observation vector.
    pub offset: usize,
    pub dim: usize,
    pub scale: f64,
    /// What the runtime reads it from.
    pub source: String,
}

/// The deploy file of a policy trained on `task`.
pub fn deploy_config(task: &Go2TaskConfig) -> DeployConfig {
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
        step_dt: PHYSICS_DT * task.decimation as f64,
        joint_ids_map: JOINT_IDS_MAP,
        policy_joint_names: names::POLICY_JOINTS.iter().map(|s| s.to_string()).collect(),
        sdk_joint_names: names::SDK_JOINTS.iter().map(|s| s.to_string()).collect(),
        stiffness,
        damping,
        default_joint_pos: DEFAULT_POSE,
        action_scale: task.action_scale,
        lin_vel_x: task.commands.lin_vel_x_limit,
        lin_vel_y: [0.0, 0.0],
        ang_vel_z: task.commands.ang_vel_z_limit,
        observation: ObservationLayout {
            dim: OBS_DIM,
            clip: OBS_CLIP,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_deploy_file_matches_the_task() {
        let d = deploy_config(&Go2TaskConfig::default());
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
        let terms = &d.observation.terms;
        let covered: usize = terms.iter().map(|t| t.dim).sum();
        assert_eq!(covered, OBS_DIM);
        for w in terms.windows(2) {
            assert_eq!(w[0].offset + w[0].dim, w[1].offset, "terms are contiguous");
        }
        let text = toml::to_string(&d).unwrap();
        let back: DeployConfig = toml::from_str(&text).unwrap();
        assert_eq!(back, d);
    }
}
