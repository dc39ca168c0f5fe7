//! The simulated robot's MuJoCo model: by default the project's Go2 MJCF
//! as training uses it, plus the IMU sensors and the payload, at a 1 ms
//! step (or the options' `physics_step_ms`), with the ground friction of
//! the options; or, with [`SimOptions::model`], a Go2 MJCF of the user's
//! own.
//!
//! Contacts, solver, integrator and joint dynamics are the model's own;
//! only the step changes (on the project's model), because a motor
//! controller and a 1 kHz bridge see the robot every millisecond. The step
//! is not a detail: the same policy walks about 0.15 m/s faster at 1 ms
//! than at training's 5 ms (docs/deploy.md, "Physics step").
//!
//! # A Go2 MJCF of one's own
//! unitree_mujoco's and MuJoCo Menagerie's Go2 use the names of Unitree's
//! URDF, and so does the project's; a file is read by those names:
//! - the 12 leg joints `{FR,FL,RR,RL}_{hip,thigh,calf}_joint`, hinges,
//!   each driven by exactly one actuator that is a plain torque motor
//!   (`<motor>`: gain 1, no bias, no activation, gear 1) of any name. SDK
//!   motor `m` is the joint `SDK_JOINTS[m]`, whatever order the file lists
//!   them in (Menagerie's actuators are FL FR RL RR, the SDK's FR FL RR RL).
//!   A position or velocity servo is refused, not converted: the robot's
//!   motors run the `LowCmd`'s own law `tau + kp (q* - q) + kd (dq* - dq)`,
//!   a servo would add a second feedback loop the robot does not have, and
//!   its `ctrlrange` is in radians, so no torque limit could be read off it.
//! - one free joint; its body is the base, whose collision shapes touching
//!   the ground are a fall, as the trunk and head are on the project's.
//! - per leg, a collision sphere on the calf joint's body: the foot (the
//!   one farthest from the body's origin if there are several).
//! - a site named `imu` for the IMU; without one, the IMU sits at the base
//!   body's origin (and the notes say so).
//! - the ground: every collision shape of the world body. A file without
//!   any (Menagerie's `go2.xml`, whose floor is in its `scene.xml`) gets a
//!   plane and a light, and the notes say so.
//!
//! The file's joint damping, armature and friction loss, its contacts,
//! solver, integrator and timestep stay as it has them (the options'
//! `joint_damping`, `joint_frictionloss`, `friction` and `physics_step_ms`
//! override theirs). Its keyframes are not used: the standing start is the
//! training default pose at the height where the feet just clear the
//! ground, so every model starts a test from the same pose.

use std::path::Path;

use randpol_go2::mujoco_rs::prelude::*;
use randpol_go2::{GO2_XML, Go2Ids, Go2Model, NUM_JOINTS, NUM_LEGS, names};

use crate::options::{SimOptions, Terrain, check_step_ms};

/// The default physics step (ms) on the project's model: one per
/// `LowState`, as unitree_mujoco's bridge publishes at 1 kHz.
pub const DEFAULT_PHYSICS_STEP_MS: u32 = 1;

/// Name of the payload body (present only with a payload).
pub const PAYLOAD_BODY: &str = "payload";

/// Names of what a file without ground gets.
pub const ADDED_FLOOR: &str = "randpol_floor";
pub const ADDED_LIGHT: &str = "randpol_light";

/// The IMU sensors' names: prefixed, because unitree_mujoco's Go2 has
/// sensors of its own called `imu_quat`, `frame_pos` and so on, and MuJoCo
/// refuses two of one name.
const QUAT_SENSOR: &str = "randpol_imu_quat";
const GYRO_SENSOR: &str = "randpol_imu_gyro";
const ACC_SENSOR: &str = "randpol_imu_acc";
const POS_SENSOR: &str = "randpol_frame_pos";
const VEL_SENSOR: &str = "randpol_frame_vel";

/// The IMU sensors, on the `imu` site (mounted on the base without
/// rotation). The framequat and gyro give the IMU's orientation and
/// body-frame rate, the accelerometer its specific force (+9.81 up at
/// rest), framepos/framelinvel the site's world position and velocity for
/// `SportModeState`, as unitree_mujoco's sensors of those kinds do.
fn sensors_xml() -> String {
    format!(
        r#"
  <sensor>
    <framequat name="{QUAT_SENSOR}" objtype="site" objname="imu"/>
    <gyro name="{GYRO_SENSOR}" site="imu"/>
    <accelerometer name="{ACC_SENSOR}" site="imu"/>
    <framepos name="{POS_SENSOR}" objtype="site" objname="imu"/>
    <framelinvel name="{VEL_SENSOR}" objtype="site" objname="imu"/>
  </sensor>
"#
    )
}

/// Where each IMU sensor's values start in `sensordata`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct SensorAdr {
    pub(crate) quat: usize,
    pub(crate) gyro: usize,
    pub(crate) acc: usize,
    pub(crate) pos: usize,
    pub(crate) vel: usize,
}

impl SensorAdr {
    fn resolve(model: &MjModel) -> Result<Self, String> {
        let adr = |name: &str| {
            model
                .name_to_id(MjtObjBase::mjOBJ_SENSOR, name)
                .and_then(|id| usize::try_from(model.sensor_adr()[id]).ok())
                .ok_or_else(|| format!("sim model: no sensor named '{name}'"))
        };
        Ok(Self {
            quat: adr(QUAT_SENSOR)?,
            gyro: adr(GYRO_SENSOR)?,
            acc: adr(ACC_SENSOR)?,
            pos: adr(POS_SENSOR)?,
            vel: adr(VEL_SENSOR)?,
        })
    }
}

/// The elements the simulated robot reads, on either kind of model.
/// Per-joint arrays are in policy order (randpol-go2's), per-leg arrays in
/// FL FR RL RR order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SimIds {
    /// The floating base: the free joint's body.
    pub base_body: usize,
    /// First qpos slot of the free joint (position, then quaternion).
    pub root_qpos_adr: usize,
    /// First qvel slot of the free joint (linear, then angular velocity).
    pub root_dof_adr: usize,
    /// The IMU's site.
    pub imu_site: usize,
    /// The leg joints.
    pub joints: [usize; NUM_JOINTS],
    pub joint_qpos_adr: [usize; NUM_JOINTS],
    pub joint_dof_adr: [usize; NUM_JOINTS],
    /// The torque motor of each leg joint.
    pub actuators: [usize; NUM_JOINTS],
    /// The foot spheres.
    pub foot_geoms: [usize; NUM_LEGS],
    /// Base shapes whose ground contact is a fall (the trunk and head).
    pub base_geoms: Vec<usize>,
    /// The ground: the world body's collision shapes.
    pub ground_geoms: Vec<usize>,
    /// The project model's `home` keyframe (the training default pose).
    pub home_key: Option<usize>,
}

impl SimIds {
    fn of_project(ids: &Go2Ids, model: &MjModel) -> Self {
        let mut base_geoms = vec![ids.trunk_geom];
        base_geoms.extend(ids.head_geoms);
        Self {
            base_body: ids.base_body,
            root_qpos_adr: ids.root_qpos_adr,
            root_dof_adr: ids.root_dof_adr,
            imu_site: ids.imu_site,
            joints: ids.joints,
            joint_qpos_adr: ids.joint_qpos_adr,
            joint_dof_adr: ids.joint_dof_adr,
            actuators: ids.actuators,
            foot_geoms: ids.foot_geoms,
            base_geoms,
            ground_geoms: ground_geoms(model),
            home_key: Some(ids.home_key),
        }
    }
}

/// The compiled model of some options, and what was learnt building it.
pub(crate) struct SimModel {
    pub(crate) model: MjModel,
    pub(crate) ids: SimIds,
    pub(crate) sensors: SensorAdr,
    /// The physics step in use (ms).
    pub(crate) step_ms: u32,
    /// What was added to or changed in a user's file, for the user.
    pub(crate) notes: Vec<String>,
}

/// The compiled model of `opts` and its addresses.
pub(crate) fn build(opts: &SimOptions) -> Result<SimModel, String> {
    opts.validate()?;
    match opts.terrain {
        Terrain::Flat => {}
    }
    let mut built = match &opts.model {
        None => build_project(opts)?,
        Some(path) => build_file(path, opts)?,
    };
    let m = &mut built.model;
    m.opt_mut().timestep = f64::from(built.step_ms) * 1e-3;
    if let Some(f) = opts.friction {
        // Robot geoms carry priority 1 (the project's feet and Menagerie's),
        // so their friction is the contact's; the ground is set too so that
        // the value holds whatever the mixing rule (as training's friction
        // randomization does).
        for g in m.geom_friction_mut() {
            g[0] = f;
        }
    }
    let dofs = built.ids.joint_dof_adr;
    if let Some(d) = opts.joint_damping {
        for &v in &dofs {
            m.dof_damping_mut()[v] = d;
        }
    }
    if let Some(f) = opts.joint_frictionloss {
        for &v in &dofs {
            m.dof_frictionloss_mut()[v] = f;
        }
    }
    Ok(built)
}

fn build_project(opts: &SimOptions) -> Result<SimModel, String> {
    let xml = sim_xml(opts)?;
    let go2 = Go2Model::from_xml_str(&xml)?;
    let sensors = SensorAdr::resolve(&go2.model)?;
    let ids = SimIds::of_project(&go2.ids, &go2.model);
    Ok(SimModel {
        step_ms: opts.physics_step_ms.unwrap_or(DEFAULT_PHYSICS_STEP_MS),
        model: go2.model,
        ids,
        sensors,
        notes: Vec::new(),
    })
}

/// The MJCF text of `opts` on the project's model: [`GO2_XML`] with the
/// IMU sensors and, with a payload, a point mass welded to the base.
pub fn sim_xml(opts: &SimOptions) -> Result<String, String> {
    let mut xml = GO2_XML.to_string();
    let end = xml
        .rfind("</mujoco>")
        .ok_or("sim model: the Go2 MJCF has no closing </mujoco>")?;
    xml.insert_str(end, &sensors_xml());
    let p = opts.payload;
    if p.mass > 0.0 {
        // The offset is from the base's center of mass, which only the
        // compiled model knows (its inertial frame).
        let plain = Go2Model::load()?;
        let com = plain.model.body_ipos()[plain.ids.base_body];
        let pos = [0, 1, 2].map(|k| com[k] + p.offset[k]);
        const ANCHOR: &str = r#"<freejoint name="root"/>"#;
        let at = xml
            .find(ANCHOR)
            .ok_or("sim model: the Go2 MJCF's base has no freejoint 'root'")?
            + ANCHOR.len();
        // A point mass has no inertia about its own center; MuJoCo only
        // asks that a body with joints has some, and this one is welded.
        xml.insert_str(
            at,
            &format!(
                r#"
      <body name="{PAYLOAD_BODY}" pos="{} {} {}">
        <inertial mass="{}" pos="0 0 0" diaginertia="0 0 0"/>
      </body>"#,
                pos[0], pos[1], pos[2], p.mass
            ),
        );
    }
    debug_assert!(xml.contains(names::IMU_SITE));
    Ok(xml)
}

/// A user's file: checked on a first compile, then the sensors, the ground
/// if it has none and the payload are added to its spec and it is compiled
/// again (MuJoCo's model editing keeps the file's own paths, so its meshes
/// load from beside it).
fn build_file(path: &Path, opts: &SimOptions) -> Result<SimModel, String> {
    let shown = path.display();
    if !path.is_file() {
        let hint = if path.components().any(|c| c.as_os_str() == "third_party") {
            " (this project's setup unpacks MuJoCo Menagerie's Go2 into \
             third_party/menagerie-go2: run `make setup`, or \
             scripts/setup-go2-model.sh)"
        } else {
            ""
        };
        return Err(format!("sim model: no file {shown}{hint}"));
    }
    // Checks the linked MuJoCo's version and installs the project's
    // warning handler, as every other model load does.
    Go2Model::load()?;
    let mut spec = MjSpec::from_xml(path)
        .map_err(|e| format!("sim model {shown}: MuJoCo cannot read it: {e}"))?;
    let first = spec
        .compile()
        .map_err(|e| format!("sim model {shown}: MuJoCo cannot compile it: {e}"))?;
    let shape = FileShape::read(&first).map_err(|e| format!("sim model {shown}: {e}"))?;

    let step_ms = match opts.physics_step_ms {
        Some(ms) => ms,
        None => {
            let dt = first.opt().timestep;
            let ms = (dt * 1e3).round();
            if (dt * 1e3 - ms).abs() > 1e-9 || check_step_ms(ms as u32).is_err() {
                return Err(format!(
                    "sim model {shown}: its timestep {dt} s is not a physics step the \
                     simulator can run (1, 2, 4, 5 or 10 ms: it publishes LowState every \
                     millisecond and records every 20); set physics_step_ms \
                     (`--physics-step-ms`)"
                ));
            }
            ms as u32
        }
    };

    let mut notes = vec![format!(
        "{shown}: physics step {step_ms} ms ({}); leg joints: damping {}, armature {}, \
         frictionloss {} (the file's{})",
        if opts.physics_step_ms.is_some() {
            "set by the options"
        } else {
            "the file's timestep"
        },
        summary(first.dof_damping(), &shape.dofs),
        summary(first.dof_armature(), &shape.dofs),
        summary(first.dof_frictionloss(), &shape.dofs),
        if opts.joint_damping.is_some() || opts.joint_frictionloss.is_some() {
            ", before the options' joint_damping / joint_frictionloss"
        } else {
            ""
        },
    )];
    if shape.ground == 0 {
        let world = spec.world_body_mut();
        world
            .add_geom()
            .with_name(ADDED_FLOOR)
            .with_type(MjtGeomBase::mjGEOM_PLANE)
            .with_size([0.0, 0.0, 0.05]);
        world
            .add_light()
            .with_name(ADDED_LIGHT)
            .with_pos([0.0, 0.0, 3.0])
            .with_dir([0.0, 0.0, -1.0])
            .with_type(MjtLightType::mjLIGHT_DIRECTIONAL);
        notes.push(format!(
            "{shown} has no ground (no collision shape on the world body): \
             added a plane '{ADDED_FLOOR}' at z = 0 and a light"
        ));
    }
    let base = spec
        .body_mut(&shape.base_name)
        .ok_or_else(|| format!("sim model {shown}: no body '{}'", shape.base_name))?;
    if !shape.has_imu_site {
        base.add_site().with_name(names::IMU_SITE);
        notes.push(format!(
            "{shown} has no site '{}': the IMU is at the origin of the base body '{}'",
            names::IMU_SITE,
            shape.base_name
        ));
    }
    let p = opts.payload;
    if p.mass > 0.0 {
        let com = first.body_ipos()[shape.base_body];
        base.add_body()
            .with_name(PAYLOAD_BODY)
            .with_pos([0, 1, 2].map(|k| com[k] + p.offset[k]))
            .with_mass(p.mass)
            .with_inertia([0.0; 3])
            .with_explicitinertial(true);
    }
    add_sensors(&mut spec);
    drop(first);
    let model = spec.compile().map_err(|e| {
        format!("sim model {shown}: MuJoCo cannot compile it with the IMU sensors: {e}")
    })?;
    let ids = resolve_file(&model).map_err(|e| format!("sim model {shown}: {e}"))?;
    let sensors = SensorAdr::resolve(&model)?;
    Ok(SimModel {
        model,
        ids,
        sensors,
        step_ms,
        notes,
    })
}

fn add_sensors(spec: &mut MjSpec) {
    for (name, kind) in [
        (QUAT_SENSOR, MjtSensor::mjSENS_FRAMEQUAT),
        (GYRO_SENSOR, MjtSensor::mjSENS_GYRO),
        (ACC_SENSOR, MjtSensor::mjSENS_ACCELEROMETER),
        (POS_SENSOR, MjtSensor::mjSENS_FRAMEPOS),
        (VEL_SENSOR, MjtSensor::mjSENS_FRAMELINVEL),
    ] {
        spec.add_sensor()
            .with_name(name)
            .with_type(kind)
            .with_objtype(MjtObjBase::mjOBJ_SITE)
            .with_objname(names::IMU_SITE);
    }
}

/// "2" when every leg joint has the same value, else "min..max".
fn summary(values: &[f64], dofs: &[usize; NUM_JOINTS]) -> String {
    let v: Vec<f64> = dofs.iter().map(|&d| values[d]).collect();
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if lo == hi {
        format!("{lo}")
    } else {
        format!("{lo}..{hi}")
    }
}

/// What the first compile of a file tells about it.
struct FileShape {
    base_body: usize,
    base_name: String,
    has_imu_site: bool,
    ground: usize,
    dofs: [usize; NUM_JOINTS],
}

impl FileShape {
    fn read(model: &MjModel) -> Result<Self, String> {
        let (base_body, _, _) = free_joint(model)?;
        let base_name = model
            .id_to_name(MjtObjBase::mjOBJ_BODY, base_body)
            .filter(|n| !n.is_empty())
            .ok_or(
                "the free joint's body has no name (the simulator adds its sensors to it by name)",
            )?
            .to_string();
        let ids = resolve_legs(model)?;
        Ok(Self {
            base_body,
            base_name,
            has_imu_site: model
                .name_to_id(MjtObjBase::mjOBJ_SITE, names::IMU_SITE)
                .is_some(),
            ground: ground_geoms(model).len(),
            dofs: ids.dofs,
        })
    }
}

fn collides(model: &MjModel, g: usize) -> bool {
    model.geom_contype()[g] != 0 || model.geom_conaffinity()[g] != 0
}

/// The world body's collision shapes.
fn ground_geoms(model: &MjModel) -> Vec<usize> {
    (0..model.geom_bodyid().len())
        .filter(|&g| model.geom_bodyid()[g] == 0 && collides(model, g))
        .collect()
}

/// The only free joint's body, qpos and dof address.
fn free_joint(model: &MjModel) -> Result<(usize, usize, usize), String> {
    let free: Vec<usize> = (0..model.jnt_type().len())
        .filter(|&j| model.jnt_type()[j] == MjtJoint::mjJNT_FREE)
        .collect();
    match free[..] {
        [j] => Ok((
            model.jnt_bodyid()[j] as usize,
            model.jnt_qposadr()[j] as usize,
            model.jnt_dofadr()[j] as usize,
        )),
        [] => Err("no free joint: the Go2's base must float (a <freejoint/> in its body)".into()),
        _ => Err(format!(
            "{} free joints: the simulator drives one robot, whose base is the only free body",
            free.len()
        )),
    }
}

/// The leg joints and their motors, found by name.
struct Legs {
    joints: [usize; NUM_JOINTS],
    dofs: [usize; NUM_JOINTS],
    actuators: [usize; NUM_JOINTS],
}

/// Finds the 12 leg joints by name and the torque motor on each; names
/// every mismatch at once, so one run tells a user all that must change.
fn resolve_legs(model: &MjModel) -> Result<Legs, String> {
    let mut problems = Vec::new();
    let mut legs = Legs {
        joints: [0; NUM_JOINTS],
        dofs: [0; NUM_JOINTS],
        actuators: [0; NUM_JOINTS],
    };
    let nu = model.actuator_trntype().len();
    for (i, name) in names::POLICY_JOINTS.iter().enumerate() {
        let Some(j) = model.name_to_id(MjtObjBase::mjOBJ_JOINT, name) else {
            problems.push(format!("no joint named '{name}'"));
            continue;
        };
        if model.jnt_type()[j] != MjtJoint::mjJNT_HINGE {
            problems.push(format!(
                "joint '{name}' is a {:?}, not a hinge",
                model.jnt_type()[j]
            ));
            continue;
        }
        legs.joints[i] = j;
        legs.dofs[i] = model.jnt_dofadr()[j] as usize;
        let on: Vec<usize> = (0..nu)
            .filter(|&a| {
                matches!(
                    model.actuator_trntype()[a],
                    MjtTrn::mjTRN_JOINT | MjtTrn::mjTRN_JOINTINPARENT
                ) && model.actuator_trnid()[a][0] as usize == j
            })
            .collect();
        let act_name = |a: usize| {
            model
                .id_to_name(MjtObjBase::mjOBJ_ACTUATOR, a)
                .filter(|n| !n.is_empty())
                .map_or(format!("#{a}"), |n| format!("'{n}'"))
        };
        match on[..] {
            [] => problems.push(format!("no actuator drives joint '{name}'")),
            [a] => match motor_kind(model, a) {
                Ok(()) => legs.actuators[i] = a,
                Err(kind) => problems.push(format!(
                    "actuator {} on joint '{name}' is {kind}, not a torque motor",
                    act_name(a)
                )),
            },
            _ => problems.push(format!(
                "joint '{name}' is driven by {} actuators ({})",
                on.len(),
                on.iter()
                    .map(|&a| act_name(a))
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        }
    }
    if problems.is_empty() {
        Ok(legs)
    } else {
        Err(format!(
            "{}. The simulated robot reads a Go2 by the SDK's joint names \
             ({{FR,FL,RR,RL}}_{{hip,thigh,calf}}_joint) and drives each with one \
             <motor> (gear 1): its motors apply the LowCmd's law \
             tau + kp (q* - q) + kd (dq* - dq) themselves",
            problems.join("; ")
        ))
    }
}

/// `Ok` for a plain torque motor, else what the actuator is instead.
fn motor_kind(model: &MjModel, a: usize) -> Result<(), String> {
    let gain = model.actuator_gainprm()[a][0];
    let bias = model.actuator_biasprm()[a];
    let gear = model.actuator_gear()[a][0];
    let (g, b, d) = (
        model.actuator_gaintype()[a],
        model.actuator_biastype()[a],
        model.actuator_dyntype()[a],
    );
    if d != MjtDyn::mjDYN_NONE {
        return Err(format!("an actuator with activation dynamics ({d:?})"));
    }
    if g == MjtGain::mjGAIN_FIXED && b == MjtBias::mjBIAS_AFFINE {
        if bias[1] != 0.0 && bias[1] == -gain {
            return Err(format!(
                "a position actuator (kp {gain}{})",
                if bias[2] != 0.0 {
                    format!(", kv {}", -bias[2])
                } else {
                    String::new()
                }
            ));
        }
        if bias[1] == 0.0 && bias[2] != 0.0 && bias[2] == -gain {
            return Err(format!("a velocity actuator (kv {gain})"));
        }
    }
    if g != MjtGain::mjGAIN_FIXED || b != MjtBias::mjBIAS_NONE || gain != 1.0 {
        return Err(format!("an actuator of gain {g:?} ({gain}) and bias {b:?}"));
    }
    if gear != 1.0 {
        return Err(format!(
            "a motor with gear {gear} (the LowCmd's torques are joint torques: gear must be 1)"
        ));
    }
    Ok(())
}

/// Every id the robot needs, on a compiled user's file.
fn resolve_file(model: &MjModel) -> Result<SimIds, String> {
    let (base_body, root_qpos_adr, root_dof_adr) = free_joint(model)?;
    let legs = resolve_legs(model)?;
    let body_geoms = |b: usize| {
        (0..model.geom_bodyid().len())
            .filter(move |&g| model.geom_bodyid()[g] as usize == b && collides(model, g))
    };
    let mut foot_geoms = [0; NUM_LEGS];
    for (l, foot) in foot_geoms.iter_mut().enumerate() {
        // Policy order lists the calves last: joints 8..12 are FL FR RL RR.
        let calf_joint = legs.joints[2 * NUM_LEGS + l];
        let calf = model.jnt_bodyid()[calf_joint] as usize;
        let far = |g: usize| {
            let p = model.geom_pos()[g];
            p[0] * p[0] + p[1] * p[1] + p[2] * p[2]
        };
        *foot = body_geoms(calf)
            .filter(|&g| model.geom_type()[g] == MjtGeomBase::mjGEOM_SPHERE)
            .max_by(|&a, &b| far(a).total_cmp(&far(b)))
            .ok_or_else(|| {
                format!(
                    "no foot on leg {}: the calf joint's body '{}' has no collision sphere",
                    randpol_go2::LEGS[l],
                    model
                        .id_to_name(MjtObjBase::mjOBJ_BODY, calf)
                        .unwrap_or("?")
                )
            })?;
    }
    let imu_site = model
        .name_to_id(MjtObjBase::mjOBJ_SITE, names::IMU_SITE)
        .ok_or("no site 'imu'")?;
    let adr = |slots: &[i32], j: usize| slots[j] as usize;
    Ok(SimIds {
        base_body,
        root_qpos_adr,
        root_dof_adr,
        imu_site,
        joint_qpos_adr: legs.joints.map(|j| adr(model.jnt_qposadr(), j)),
        joint_dof_adr: legs.dofs,
        joints: legs.joints,
        actuators: legs.actuators,
        foot_geoms,
        base_geoms: body_geoms(base_body).collect(),
        ground_geoms: ground_geoms(model),
        home_key: None,
    })
}
