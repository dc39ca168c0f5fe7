use super::*;
use mujoco_rs::prelude::*;

/// The task's PD gains (docs/task.md, Actions).
const KP: f64 = 25.0;
const KD: f64 = 0.5;

fn load() -> Go2Model {
    Go2Model::load().expect("the embedded Go2 model loads")
}

fn mjs(n: i64) -> usize {
    usize::try_from(n).expect("MuJoCo size")
}

/// One physics step of the task's actuation: the PD law on `target`,
/// clipped to the motor limits, written as torques.
fn pd_step(data: &mut MjData<&MjModel>, ids: &Go2Ids, target: &[f64; NUM_JOINTS]) {
    let actuator = env::PdActuator::new(KP, KD);
    for (i, &t) in target.iter().enumerate() {
        let q = data.qpos()[ids.joint_qpos_adr[i]];
        let qd = data.qvel()[ids.joint_dof_adr[i]];
        data.ctrl_mut()[ids.actuators[i]] = actuator.torque(i, t, q, qd);
    }
    data.step();
}

#[test]
fn model_loads_with_expected_sizes_and_options() {
    let go2 = load();
    let m = &go2.model;
    assert_eq!(mjs(m.nq()), 7 + NUM_JOINTS);
    assert_eq!(mjs(m.nv()), 6 + NUM_JOINTS);
    assert_eq!(mjs(m.nu()), NUM_JOINTS);
    assert_eq!(mjs(m.njnt()), 1 + NUM_JOINTS);
    assert_eq!(go2.ids.root_qpos_adr, 0);
    assert_eq!(go2.ids.root_dof_adr, 0);
    let opt = m.opt();
    assert_eq!(opt.timestep, 0.005);
    assert_eq!(opt.integrator, MjtIntegrator::mjINT_IMPLICITFAST as i32);
    assert_eq!(opt.cone, MjtCone::mjCONE_PYRAMIDAL as i32);
    assert_eq!(opt.solver, MjtSolver::mjSOL_NEWTON as i32);
}

#[test]
fn total_mass_is_the_published_one() {
    let go2 = load();
    let mass = go2.model.body_subtreemass()[go2.ids.base_body];
    println!("total mass {mass:.6} kg");
    assert!((mass - 15.206).abs() < 0.01, "total mass {mass}");
    // 6.921 + 4 x (0.678 + 1.152 + 0.241352): no stray geom density mass.
    assert!((mass - 15.206408).abs() < 1e-9, "total mass {mass}");
}

// The published ranges are data rounded to 4-5 decimals, not pi fractions.
#[allow(clippy::approx_constant)]
#[test]
fn joint_ranges_axes_and_dynamics() {
    let go2 = load();
    let (m, ids) = (&go2.model, &go2.ids);
    // docs/task.md, Actions: the same for left and right.
    let hip = [-1.0472, 1.0472];
    let front_thigh = [-1.5708, 3.4907];
    let rear_thigh = [-0.5236, 4.5379];
    let calf = [-2.7227, -0.83776];
    let want: [[f64; 2]; NUM_JOINTS] = [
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
    ];
    for (i, want) in want.iter().enumerate() {
        let j = ids.joints[i];
        let name = names::POLICY_JOINTS[i];
        assert_eq!(&m.jnt_range()[j], want, "{name} range");
        assert_eq!(&crate::JOINT_POS_LIMITS[i], want, "{name} range exported");
        let axis = if i < 4 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        assert_eq!(m.jnt_axis()[j], axis, "{name} axis");
        let dof = ids.joint_dof_adr[i];
        assert_eq!(m.dof_armature()[dof], 0.01, "{name} armature");
        assert_eq!(m.dof_damping()[dof], 0.1, "{name} damping");
        assert_eq!(m.dof_frictionloss()[dof], 0.2, "{name} frictionloss");
    }
}

#[test]
fn joint_orders_and_sdk_map() {
    let go2 = load();
    let ids = &go2.ids;
    // qpos follows the body tree FL FR RL RR, each hip thigh calf.
    let per_leg_base = [7, 10, 13, 16];
    for leg in 0..NUM_LEGS {
        for (part, name) in ["hip", "thigh", "calf"].iter().enumerate() {
            let i = part * NUM_LEGS + leg;
            assert_eq!(
                names::POLICY_JOINTS[i],
                format!("{}_{name}_joint", LEGS[leg])
            );
            assert_eq!(names::POLICY_ACTUATORS[i], format!("{}_{name}", LEGS[leg]));
            assert_eq!(
                ids.joint_qpos_adr[i],
                per_leg_base[leg] + part,
                "{}",
                names::POLICY_JOINTS[i]
            );
            assert_eq!(ids.joint_dof_adr[i], per_leg_base[leg] - 1 + part);
        }
    }
    // ctrl[i] drives policy joint i.
    assert_eq!(ids.actuators, std::array::from_fn(|i| i));

    // The SDK map is a permutation that sends each policy joint to the SDK
    // slot of the same name.
    let mut seen = [false; NUM_JOINTS];
    for (i, &sdk) in JOINT_IDS_MAP.iter().enumerate() {
        assert!(!seen[sdk]);
        seen[sdk] = true;
        assert_eq!(names::SDK_JOINTS[sdk], names::POLICY_JOINTS[i]);
    }
    // SDK order: FR FL RR RL, each hip thigh calf.
    for (k, leg) in ["FR", "FL", "RR", "RL"].iter().enumerate() {
        for (part, name) in ["hip", "thigh", "calf"].iter().enumerate() {
            assert_eq!(
                names::SDK_JOINTS[3 * k + part],
                format!("{leg}_{name}_joint")
            );
        }
    }
}

#[test]
fn torque_limits_match_the_motors() {
    let go2 = load();
    for (i, &limit) in TORQUE_LIMITS.iter().enumerate() {
        let act = go2.ids.actuators[i];
        let range = go2.model.actuator_ctrlrange()[act];
        assert_eq!(range, [-limit, limit], "{}", names::POLICY_ACTUATORS[i]);
        assert_eq!(go2.model.actuator_gear()[act][0], 1.0);
    }
}

#[test]
fn default_pose_and_home_keyframe() {
    let go2 = load();
    let (m, ids) = (&go2.model, &go2.ids);
    // Hips: left (FL, RL) +0.1, right (FR, RR) -0.1; thighs 0.8 front, 1.0
    // rear; calves -1.5.
    assert_eq!(DEFAULT_POSE[..4], [0.1, -0.1, 0.1, -0.1]);
    assert_eq!(DEFAULT_POSE[4..8], [0.8, 0.8, 1.0, 1.0]);
    assert_eq!(DEFAULT_POSE[8..], [-1.5; 4]);
    let nq = mjs(m.nq());
    let key = &m.key_qpos()[ids.home_key * nq..(ids.home_key + 1) * nq];
    assert_eq!(&key[3..7], &[1.0, 0.0, 0.0, 0.0], "home base is level");
    for (i, &q) in DEFAULT_POSE.iter().enumerate() {
        assert_eq!(key[ids.joint_qpos_adr[i]], q, "{}", names::POLICY_JOINTS[i]);
        let [lo, hi] = m.jnt_range()[ids.joints[i]];
        assert!(lo < q && q < hi);
    }
    // The keyframe starts the feet just above the floor: no penetration at
    // reset, and only a short drop (the rear legs, bent more, reach about
    // 1 cm less far than the front ones).
    let mut data = MjData::new(m);
    data.reset_keyframe(ids.home_key).unwrap();
    data.forward();
    for (leg, &g) in ids.foot_geoms.iter().enumerate() {
        assert_eq!(m.geom_size()[g][0], 0.022);
        let gap = data.geom_xpos()[g][2] - 0.022;
        assert!(
            (0.0..0.015).contains(&gap),
            "{} starts {gap} m above the floor",
            LEGS[leg]
        );
    }
    assert_eq!(data.ncon(), 0);
}

#[test]
fn only_robot_ground_pairs_can_collide() {
    let go2 = load();
    let (m, ids) = (&go2.model, &go2.ids);
    let (contype, conaff) = (m.geom_contype(), m.geom_conaffinity());
    let pairs = |a: usize, b: usize| (contype[a] & conaff[b]) != 0 || (contype[b] & conaff[a]) != 0;
    let ngeom = mjs(m.ngeom());
    let robot: Vec<usize> = (0..ngeom).filter(|&g| g != ids.floor_geom).collect();
    assert_eq!(robot.len(), 3 + 4 * 5, "trunk + 2 head + 5 per leg");
    for &a in &robot {
        assert!(pairs(a, ids.floor_geom), "geom {a} must touch the floor");
        for &b in &robot {
            assert!(!pairs(a, b), "robot geoms {a} and {b} would collide");
        }
    }
}

#[test]
fn stands_for_five_seconds_on_the_feet() {
    let go2 = load();
    let (m, ids) = (&go2.model, &go2.ids);
    let mut data = MjData::new(m);
    data.reset_keyframe(ids.home_key).unwrap();
    let steps = (5.0 / m.opt().timestep).round() as usize;
    for _ in 0..steps {
        pd_step(&mut data, ids, &DEFAULT_POSE);
    }

    let height = data.qpos()[ids.root_qpos_adr + 2];
    let mut foot_force = [0.0; NUM_LEGS];
    let mut touching = Vec::new();
    for (c, contact) in data.contact().iter().enumerate() {
        let (g1, g2) = (contact.geom1 as usize, contact.geom2 as usize);
        let other = if g1 == ids.floor_geom { g2 } else { g1 };
        assert!(
            g1 == ids.floor_geom || g2 == ids.floor_geom,
            "contact {g1}-{g2} off the floor"
        );
        let leg = ids.foot_geoms.iter().position(|&f| f == other);
        let leg = leg.unwrap_or_else(|| panic!("geom {other} touches the ground, not a foot"));
        touching.push(leg);
        foot_force[leg] += data.contact_force(c)[0];
    }
    let weight = data.model().body_subtreemass()[ids.base_body] * 9.81;
    println!(
        "after 5 s: base height {height:.4} m, normal force per foot (FL FR RL RR) {:.1?} N, \
         sum {:.1} N, weight {weight:.1} N",
        foot_force,
        foot_force.iter().sum::<f64>()
    );
    touching.sort_unstable();
    assert_eq!(touching, [0, 1, 2, 3], "exactly one contact per foot");
    for (leg, &f) in foot_force.iter().enumerate() {
        assert!(f > 0.15 * weight, "{} carries only {f} N", LEGS[leg]);
    }
    assert!((foot_force.iter().sum::<f64>() - weight).abs() < 0.02 * weight);
    assert!((0.25..=0.32).contains(&height), "base height {height}");
    // At rest: the solver settled rather than the robot sliding or rocking.
    let speed = data.qvel()[..6].iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(speed < 1e-2, "base still moving at {speed}");
}

#[test]
fn a_missing_name_is_reported_by_name() {
    let xml = GO2_XML.replace(r#"name="FR_foot""#, r#"name="FR_toe""#);
    let err = Go2Model::from_xml_str(&xml).unwrap_err();
    assert!(err.contains("geom named 'FR_foot'"), "{err}");

    let xml = GO2_XML.replace(r#"<key name="home""#, r#"<key name="rest""#);
    let err = Go2Model::from_xml_str(&xml).unwrap_err();
    assert!(err.contains("keyframe named 'home'"), "{err}");
}

#[test]
fn a_miswired_motor_is_rejected() {
    let xml = GO2_XML.replace(
        r#"<motor name="FL_hip" joint="FL_hip_joint""#,
        r#"<motor name="FL_hip" joint="FR_hip_joint""#,
    );
    let err = Go2Model::from_xml_str(&xml).unwrap_err();
    assert!(
        err.contains("actuator 'FL_hip' does not drive joint 'FL_hip_joint'"),
        "{err}"
    );
}

#[test]
fn the_linked_library_is_3_17_0() {
    // SAFETY: reads a constant string inside the library.
    let version = unsafe { std::ffi::CStr::from_ptr(mujoco_rs::mujoco_c::mj_versionString()) };
    assert_eq!(version.to_str().unwrap(), "3.17.0");
}

#[test]
fn a_broken_mjcf_is_an_error_not_a_panic() {
    let err = Go2Model::from_xml_str("<mujoco><worldbody><body></mujoco>").unwrap_err();
    assert!(err.contains("could not compile"), "{err}");
}

#[test]
fn physics_dt_constant_matches_the_model() {
    let m = crate::Go2Model::load().unwrap();
    assert_eq!(m.model.opt().timestep, crate::model::PHYSICS_DT);
}

#[test]
fn joint_frictionloss_constant_matches_the_model() {
    let m = crate::Go2Model::load().unwrap();
    for &dof in &m.ids.joint_dof_adr {
        assert_eq!(
            m.model.dof_frictionloss()[dof],
            crate::model::JOINT_FRICTIONLOSS
        );
    }
}

/// The MJCF with everything only pictures use taken out: the statistic
/// and visual blocks, the first asset block (sky, floor and body
/// materials) and every `material="..."` attribute.
fn without_visuals(xml: &str) -> String {
    let cut = |s: &str, from: &str, to: &str| -> String {
        let a = s
            .find(from)
            .unwrap_or_else(|| panic!("no {from} in the MJCF"));
        let b = a + s[a..].find(to).unwrap() + to.len();
        format!("{}{}", &s[..a], &s[b..])
    };
    let mut s = cut(xml, "<statistic", "/>");
    s = cut(&s, "<visual>", "</visual>");
    s = cut(&s, "<asset>", "</asset>");
    while let Some(a) = s.find(" material=\"") {
        let b = a + 11 + s[a + 11..].find('"').unwrap() + 1;
        s = format!("{}{}", &s[..a], &s[b..]);
    }
    s
}

#[test]
fn the_visual_settings_leave_the_physics_bit_identical() {
    let plain = without_visuals(GO2_XML);
    assert!(!plain.contains("material=") && !plain.contains("<visual>"));
    let a = load();
    let b = Go2Model::from_xml_str(&plain).unwrap();
    let run = |go2: &Go2Model| {
        let mut d = MjData::new(&go2.model);
        d.reset_keyframe(go2.ids.home_key).unwrap();
        // A trot-like swing of the thighs: contacts made and broken.
        for k in 0..400 {
            let mut target = DEFAULT_POSE;
            let phase = (k as f64 * 0.05).sin() * 0.3;
            target[4] += phase;
            target[7] += phase;
            target[5] -= phase;
            target[6] -= phase;
            pd_step(&mut d, &go2.ids, &target);
        }
        (d.qpos().to_vec(), d.qvel().to_vec())
    };
    let (qa, va) = run(&a);
    let (qb, vb) = run(&b);
    assert_eq!(qa, qb, "positions differ");
    assert_eq!(va, vb, "velocities differ");
}
