//! What `physics_options` and `step_profile` both drive the Go2 with: the
//! task's PD law, an open-loop trot, and text edits of the shipped MJCF.
//! Included by each example with `#[path]` (a folder without `main.rs` is
//! not an example of its own).

use std::f64::consts::PI;

use randpol_go2::mujoco_rs::prelude::*;
use randpol_go2::{DEFAULT_POSE, GO2_XML, Go2Ids, NUM_JOINTS, NUM_LEGS};

/// The task's PD gains.
pub const KP: f64 = 25.0;
pub const KD: f64 = 0.5;

/// One `mj_step` under the PD law toward `target`.
pub fn pd_step(data: &mut MjData<&MjModel>, ids: &Go2Ids, target: &[f64; NUM_JOINTS]) {
    let actuator = randpol_go2::env::PdActuator::new(KP, KD);
    for (i, &t) in target.iter().enumerate() {
        let q = data.qpos()[ids.joint_qpos_adr[i]];
        let qd = data.qvel()[ids.joint_dof_adr[i]];
        data.ctrl_mut()[ids.actuators[i]] = actuator.torque(i, t, q, qd);
    }
    data.step();
}

/// Trot targets: diagonal pairs (FL+RR, FR+RL) swing in antiphase, the
/// swinging pair bends its knees to lift the feet.
pub fn trot_target(t: f64, freq: f64, amp: f64) -> [f64; NUM_JOINTS] {
    let phase = (2.0 * PI * freq * t).sin();
    let mut target = DEFAULT_POSE;
    for leg in 0..NUM_LEGS {
        let s = if leg == 0 || leg == 3 { phase } else { -phase };
        target[NUM_LEGS + leg] += amp * s;
        target[2 * NUM_LEGS + leg] -= 2.0 * amp * s.max(0.0);
    }
    target
}

/// The shipped MJCF with text edits `OLD=>NEW`, several joined by `;;`.
pub fn with_edits(edits: &str) -> String {
    let mut xml = GO2_XML.to_string();
    for edit in edits.split(";;") {
        let (old, new) = edit
            .split_once("=>")
            .unwrap_or_else(|| panic!("{edit}: expected OLD=>NEW"));
        assert!(xml.contains(old), "{old}: not in the MJCF");
        xml = xml.replace(old, new);
    }
    xml
}
