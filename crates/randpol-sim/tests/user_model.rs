//! The simulated robot on a Go2 model this project did not write: MuJoCo
//! Menagerie's `go2.xml`, as `make setup` unpacks it into
//! third_party/menagerie-go2 (scripts/setup-go2-model.sh), and copies of it
//! broken one way each, which must be refused with what is wrong.

use std::path::{Path, PathBuf};

use randpol_go2::mujoco_rs::prelude::*;
use randpol_go2::names;
use randpol_go2_sdk::motor::NUM_LEG_MOTORS;
use randpol_go2_sdk::{LowCmd, LowState, Message};
use randpol_sim::model::ADDED_FLOOR;
use randpol_sim::{SimOptions, SimRobot};

fn menagerie_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../third_party/menagerie-go2")
}

/// Menagerie's go2.xml; a missing one fails the test with what to run.
fn menagerie_go2() -> PathBuf {
    let xml = menagerie_dir().join("go2.xml");
    assert!(
        xml.is_file(),
        "{} is missing: run `make setup` (scripts/setup-go2-model.sh unpacks MuJoCo Menagerie's Go2 there)",
        xml.display()
    );
    xml
}

fn on(model: &Path) -> SimOptions {
    SimOptions {
        model: Some(model.to_path_buf()),
        ..SimOptions::default()
    }
}

/// Every leg at `pose` (hip, thigh, calf), SDK order, gains `kp`, `kd`:
/// Unitree RL Lab's FixStand at its end.
fn hold_pose(pose: [f32; 3], kp: f32, kd: f32) -> LowCmd {
    let mut cmd = LowCmd::default();
    for m in 0..NUM_LEG_MOTORS {
        let c = &mut cmd.motor_cmd[m];
        c.q = pose[m % 3];
        c.kp = kp;
        c.kd = kd;
    }
    cmd.fill_crc();
    cmd
}

/// A copy of go2.xml with `edit` applied, in a folder of its own, reading
/// the meshes from third_party (an absolute meshdir).
fn broken_copy(name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(menagerie_go2()).unwrap();
    let meshes = menagerie_dir().join("assets").canonicalize().unwrap();
    let text = text.replace(
        r#"meshdir="assets""#,
        &format!(r#"meshdir="{}""#, meshes.display()),
    );
    let edited = edit(text.clone());
    assert_ne!(edited, text, "the edit '{name}' changed nothing");
    let dir =
        std::env::temp_dir().join(format!("randpol-user-model-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("go2.xml");
    std::fs::write(&path, edited).unwrap();
    path
}

fn refusal(path: &Path) -> String {
    SimRobot::new(on(path))
        .err()
        .expect("the broken model was accepted")
}

#[test]
fn menagerie_go2_keeps_its_own_step_and_joint_properties_and_gets_a_floor() {
    let s = SimRobot::new(on(&menagerie_go2())).unwrap();
    let m = s.data().model();
    // No <option timestep>: MuJoCo's default 2 ms.
    assert_eq!(s.physics_step_ms(), 2);
    assert_eq!(m.opt().timestep, 0.002);
    assert_eq!(s.options().physics_step_ms, Some(2));
    for n in names::SDK_JOINTS {
        let j = m.name_to_id(MjtObjBase::mjOBJ_JOINT, n).unwrap();
        let d = m.jnt_dofadr()[j] as usize;
        assert_eq!(
            (
                m.dof_damping()[d],
                m.dof_armature()[d],
                m.dof_frictionloss()[d]
            ),
            (2.0, 0.01, 0.2),
            "{n}"
        );
    }
    // The file has no floor: one was added, and the notes say so.
    let floor = m.name_to_id(MjtObjBase::mjOBJ_GEOM, ADDED_FLOOR).unwrap();
    assert_eq!(m.geom_type()[floor], MjtGeomBase::mjGEOM_PLANE);
    assert_eq!(s.ids().ground_geoms, vec![floor]);
    let notes = s.model_notes().join("\n");
    assert!(
        notes.contains("no ground") && notes.contains(ADDED_FLOOR),
        "{notes}"
    );
    assert!(
        notes.contains("physics step 2 ms") && notes.contains("damping 2"),
        "{notes}"
    );
    // Same Go2: 6.921 kg base and four legs of 0.678 + 1.152 + 0.241352 kg.
    assert!(
        (s.total_mass() - 15.206408).abs() < 1e-9,
        "{}",
        s.total_mass()
    );
}

#[test]
fn each_sdk_motor_drives_the_menagerie_joint_of_its_name() {
    let s = SimRobot::new(on(&menagerie_go2())).unwrap();
    let m = s.data().model();
    for (k, n) in names::SDK_JOINTS.iter().enumerate() {
        let a = s.motor_actuator(k);
        let j = m.actuator_trnid()[a][0] as usize;
        assert_eq!(
            m.id_to_name(MjtObjBase::mjOBJ_JOINT, j),
            Some(*n),
            "motor {k}"
        );
    }
    // Menagerie lists its actuators FL FR RL RR: SDK motor 0 (FR hip) is
    // the file's fourth actuator, motor 3 (FL hip) its first.
    assert_eq!((s.motor_actuator(0), s.motor_actuator(3)), (3, 0));
    // Feet by SDK leg (FR FL RR RL), on the calf body of that leg.
    for (l, g) in s.foot_geoms().into_iter().enumerate() {
        let body = m.geom_bodyid()[g] as usize;
        let leg = ["FR", "FL", "RR", "RL"][l];
        assert_eq!(
            m.id_to_name(MjtObjBase::mjOBJ_BODY, body),
            Some(format!("{leg}_calf").as_str())
        );
    }
}

#[test]
fn menagerie_go2_stands_under_fixstand_and_reports_lowstate_in_sdk_order() {
    let mut s = SimRobot::new(on(&menagerie_go2())).unwrap();
    let pose = hold_pose([0.0, 0.8, -1.5], 60.0, 5.0);
    // 2 s at the file's 2 ms step.
    for _ in 0..1000 {
        s.apply_command(&pose);
        s.step();
        let z = s.base_position()[2];
        assert!(z > 0.25, "base at {z} m at t = {}", s.time());
        assert!(s.tilt() < 0.1, "tilt {} at t = {}", s.tilt(), s.time());
        assert!(!s.fallen(), "fell at t = {}", s.time());
    }
    assert_eq!(s.tick(), 2000);
    let sum: f64 = s.foot_forces().iter().sum();
    assert!((sum - 15.206408 * 9.81).abs() < 2.0, "feet carry {sum} N");
    assert!(
        s.foot_forces().iter().all(|&f| f > 20.0),
        "{:?}",
        s.foot_forces()
    );

    // A distinct angle per motor, then the state read back by joint name.
    let q: [f64; NUM_LEG_MOTORS] =
        std::array::from_fn(|m| 0.01 * (m as f64 + 1.0) + [0.0, 0.8, -1.5][m % 3]);
    let dq: [f64; NUM_LEG_MOTORS] = std::array::from_fn(|m| -0.1 * (m as f64 + 1.0));
    s.set_joint_state(&q, &dq);
    let mut st = LowState::default();
    s.write_state(&mut st);
    assert!(st.crc_ok());
    let mut bytes = [0u8; LowState::ENCODED_LEN];
    st.encode(&mut bytes).unwrap();
    let st = LowState::decode(&bytes).unwrap();
    let d = s.data();
    let m = d.model();
    for (k, n) in names::SDK_JOINTS.iter().enumerate() {
        let j = m.name_to_id(MjtObjBase::mjOBJ_JOINT, n).unwrap();
        let got = st.motor_state[k];
        assert_eq!(got.q, d.qpos()[m.jnt_qposadr()[j] as usize] as f32, "{n}");
        assert_eq!(got.q, q[k] as f32, "{n}");
        assert_eq!(got.dq, d.qvel()[m.jnt_dofadr()[j] as usize] as f32, "{n}");
    }
}

#[test]
fn a_renamed_joint_is_refused_by_name() {
    let path = broken_copy("renamed-joint", |t| {
        t.replace("FR_calf_joint", "FR_knee_joint")
    });
    let e = refusal(&path);
    assert!(e.contains("no joint named 'FR_calf_joint'"), "{e}");
    assert!(e.contains(&path.display().to_string()), "{e}");
}

#[test]
fn a_removed_actuator_is_refused_by_its_joint() {
    let path = broken_copy("removed-actuator", |t| {
        // The keyframe sets 12 controls, which MuJoCo would refuse first.
        let (from, to) = (
            t.find("<keyframe>").unwrap(),
            t.find("</keyframe>").unwrap(),
        );
        let t = format!("{}{}", &t[..from], &t[to + "</keyframe>".len()..]);
        t.replace(
            r#"<motor class="knee" name="RL_calf" joint="RL_calf_joint"/>"#,
            "",
        )
    });
    let e = refusal(&path);
    assert!(
        e.contains("no actuator drives joint 'RL_calf_joint'"),
        "{e}"
    );
}

#[test]
fn a_position_actuator_is_refused_with_its_gain() {
    let path = broken_copy("position-actuator", |t| {
        t.replace(
            r#"<motor class="abduction" name="FL_hip" joint="FL_hip_joint"/>"#,
            r#"<position name="FL_hip" joint="FL_hip_joint" kp="20"/>"#,
        )
    });
    let e = refusal(&path);
    assert!(
        e.contains("actuator 'FL_hip' on joint 'FL_hip_joint' is a position actuator (kp 20)"),
        "{e}"
    );
    assert!(e.contains("<motor>"), "{e}");
}

#[test]
fn a_motor_with_a_gear_is_refused() {
    let path = broken_copy("geared-motor", |t| {
        t.replace(
            r#"<motor class="knee" name="FR_calf" joint="FR_calf_joint"/>"#,
            r#"<motor class="knee" name="FR_calf" joint="FR_calf_joint" gear="2"/>"#,
        )
    });
    let e = refusal(&path);
    assert!(e.contains("'FR_calf'") && e.contains("gear 2"), "{e}");
}

#[test]
fn a_missing_model_file_says_to_run_make_setup() {
    let e = refusal(&menagerie_dir().join("no-such-go2.xml"));
    assert!(e.contains("no file") && e.contains("make setup"), "{e}");
}
