//! The one place that knows the Go2 model's names, joint orders and the
//! task's per-joint constants.
//!
//! Task code never spells a MuJoCo name or a qpos address itself: it asks
//! [`Go2Ids`] (resolved once from these names when the model loads). A
//! renamed element in `assets/go2.xml` then fails [`Go2Model::load`] with
//! the name, instead of silently reading the wrong slot of `qpos`.
//!
//! Three joint orders exist and are easy to mix up:
//! - **policy order** (Isaac Lab's, used for actions, observations and every
//!   `[_; NUM_JOINTS]` array in this crate): all hips, then all thighs, then
//!   all calves, each leg FL FR RL RR. The actuators in the MJCF are listed
//!   in this order, so `ctrl[i]` is policy joint `i`.
//! - **qpos order** (MuJoCo's, from the body tree): FL FR RL RR, each leg
//!   hip thigh calf. Use [`Go2Ids::joint_qpos_adr`] / [`Go2Ids::joint_dof_adr`]
//!   to move between the two.
//! - **SDK motor order** (Unitree's, on the real robot): FR FL RR RL, each
//!   leg hip thigh calf. [`JOINT_IDS_MAP`] maps policy index to SDK index.

use mujoco_rs::mujoco_c::{mj_version, mjVERSION_HEADER};
use mujoco_rs::prelude::*;

/// The MJCF, compiled into the binary so a model never depends on the
/// working directory or an install location.
/// The physics step of `assets/go2.xml` (s), known without loading the model
/// (a test checks it against the compiled model).
pub const PHYSICS_DT: f64 = 0.005;

/// The leg joints' `frictionloss` in `assets/go2.xml` (N m); a test checks
/// it against the compiled model.
pub const JOINT_FRICTIONLOSS: f64 = 0.2;

pub const GO2_XML: &str = include_str!("../assets/go2.xml");

/// Actuated joints.
pub const NUM_JOINTS: usize = 12;
/// Legs, always in the order FL, FR, RL, RR wherever an array is per leg.
pub const NUM_LEGS: usize = 4;

/// Leg prefixes in per-leg array order.
pub const LEGS: [&str; NUM_LEGS] = ["FL", "FR", "RL", "RR"];

/// MuJoCo names of every element the task code refers to.
pub mod names {
    use super::{NUM_JOINTS, NUM_LEGS};

    /// The floating base (trunk) body.
    pub const BASE_BODY: &str = "base";
    /// The base's free joint: qpos = position (3) + quaternion (w, x, y, z),
    /// qvel = linear velocity (world frame) + angular velocity (body frame).
    pub const ROOT_JOINT: &str = "root";
    /// The trunk box: its touching the ground is the base-contact termination.
    pub const TRUNK_GEOM: &str = "trunk";
    /// The two head shapes, on the base body.
    pub const HEAD_GEOMS: [&str; 2] = ["head_upper", "head_lower"];
    /// The IMU's mounting point on the base (no rotation relative to it).
    pub const IMU_SITE: &str = "imu";
    /// The ground (a plane in the flat variant; a terrain variant should give
    /// its heightfield geom this name).
    pub const FLOOR_GEOM: &str = "floor";
    /// The keyframe holding the default pose, base level, feet just clear.
    pub const HOME_KEY: &str = "home";

    /// Hip (abduction) bodies, per leg.
    pub const HIP_BODIES: [&str; NUM_LEGS] = ["FL_hip", "FR_hip", "RL_hip", "RR_hip"];
    /// Thigh bodies, per leg.
    pub const THIGH_BODIES: [&str; NUM_LEGS] = ["FL_thigh", "FR_thigh", "RL_thigh", "RR_thigh"];
    /// Calf bodies, per leg; each also carries its foot sphere.
    pub const CALF_BODIES: [&str; NUM_LEGS] = ["FL_calf", "FR_calf", "RL_calf", "RR_calf"];

    /// Foot spheres (r 0.022 m), per leg.
    pub const FOOT_GEOMS: [&str; NUM_LEGS] = ["FL_foot", "FR_foot", "RL_foot", "RR_foot"];
    /// Hip cylinders, per leg.
    pub const HIP_GEOMS: [&str; NUM_LEGS] =
        ["FL_hip_geom", "FR_hip_geom", "RL_hip_geom", "RR_hip_geom"];
    /// Thigh boxes, per leg.
    pub const THIGH_GEOMS: [&str; NUM_LEGS] = [
        "FL_thigh_geom",
        "FR_thigh_geom",
        "RL_thigh_geom",
        "RR_thigh_geom",
    ];
    /// Calf shells (upper, lower), per leg. The foot sphere is not one.
    pub const CALF_GEOMS: [[&str; 2]; NUM_LEGS] = [
        ["FL_calf_upper", "FL_calf_lower"],
        ["FR_calf_upper", "FR_calf_lower"],
        ["RL_calf_upper", "RL_calf_lower"],
        ["RR_calf_upper", "RR_calf_lower"],
    ];

    /// Joints in policy order.
    pub const POLICY_JOINTS: [&str; NUM_JOINTS] = [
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

    /// Torque motors in policy order; motor `i` drives `POLICY_JOINTS[i]`.
    pub const POLICY_ACTUATORS: [&str; NUM_JOINTS] = [
        "FL_hip", "FR_hip", "RL_hip", "RR_hip", "FL_thigh", "FR_thigh", "RL_thigh", "RR_thigh",
        "FL_calf", "FR_calf", "RL_calf", "RR_calf",
    ];

    /// Joints in Unitree SDK motor order (index = `motor_cmd` slot). These
    /// are also the names a deploy file lists; the SDK crate owns them so
    /// that the robot runtime checks deploy files against the same list.
    pub const SDK_JOINTS: [&str; NUM_JOINTS] = randpol_go2_sdk::deploy_file::SDK_JOINT_NAMES;
}

/// Policy joint `i` is SDK motor `JOINT_IDS_MAP[i]`: a deployment writes
/// `motor_cmd[JOINT_IDS_MAP[i]].q = target[i]` (Unitree RL Lab's
/// `joint_ids_map` convention, which every exported policy carries).
pub const JOINT_IDS_MAP: [usize; NUM_JOINTS] = [3, 0, 9, 6, 4, 1, 10, 7, 5, 2, 11, 8];

/// The task's default joint pose (rad), policy order. Left hips +0.1 and
/// right hips -0.1 both turn the feet slightly outward, because a positive
/// hip angle moves the foot towards +y on either side.
pub const DEFAULT_POSE: [f64; NUM_JOINTS] = [
    0.1, -0.1, 0.1, -0.1, 0.8, 0.8, 1.0, 1.0, -1.5, -1.5, -1.5, -1.5,
];

/// Joint ranges `[lo, hi]` (rad), policy order, as `assets/go2.xml` sets
/// them (a test compares them with the compiled model): hips +/-60 deg, front
/// thighs -90..200 deg, rear thighs -30..260 deg, calves -156..-48 deg.
/// Export writes them into the deploy file, where the robot runtime, which
/// cannot read the MJCF, clamps its position targets to them.
#[allow(clippy::approx_constant)]
pub const JOINT_POS_LIMITS: [[f64; 2]; NUM_JOINTS] = {
    let hip = [-1.0472, 1.0472];
    let front_thigh = [-1.5708, 3.4907];
    let rear_thigh = [-0.5236, 4.5379];
    let calf = [-2.7227, -0.83776];
    [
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
    ]
};

/// Motor torque limits (N m), policy order: 23.7 for hips and thighs, 45.43
/// for the calves (whose extra reduction roughly doubles the torque).
pub const TORQUE_LIMITS: [f64; NUM_JOINTS] = [
    23.7, 23.7, 23.7, 23.7, 23.7, 23.7, 23.7, 23.7, 45.43, 45.43, 45.43, 45.43,
];

/// Every id and address the task needs, resolved from [`names`].
///
/// Per-leg arrays are in [`LEGS`] order, per-joint arrays in policy order.
/// Ids are `usize` to index MuJoCo's slices directly.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Go2Ids {
    /// [`names::BASE_BODY`].
    pub base_body: usize,
    /// [`names::ROOT_JOINT`].
    pub root_joint: usize,
    /// First qpos slot of the free joint (position, then quaternion w x y z).
    pub root_qpos_adr: usize,
    /// First qvel slot of the free joint (linear, then angular velocity).
    pub root_dof_adr: usize,
    /// [`names::TRUNK_GEOM`].
    pub trunk_geom: usize,
    /// [`names::HEAD_GEOMS`].
    pub head_geoms: [usize; 2],
    /// [`names::IMU_SITE`].
    pub imu_site: usize,
    /// [`names::FLOOR_GEOM`].
    pub floor_geom: usize,
    /// [`names::HOME_KEY`].
    pub home_key: usize,
    /// [`names::HIP_BODIES`].
    pub hip_bodies: [usize; NUM_LEGS],
    /// [`names::THIGH_BODIES`].
    pub thigh_bodies: [usize; NUM_LEGS],
    /// [`names::CALF_BODIES`].
    pub calf_bodies: [usize; NUM_LEGS],
    /// [`names::FOOT_GEOMS`].
    pub foot_geoms: [usize; NUM_LEGS],
    /// [`names::HIP_GEOMS`].
    pub hip_geoms: [usize; NUM_LEGS],
    /// [`names::THIGH_GEOMS`].
    pub thigh_geoms: [usize; NUM_LEGS],
    /// [`names::CALF_GEOMS`].
    pub calf_geoms: [[usize; 2]; NUM_LEGS],
    /// [`names::POLICY_JOINTS`].
    pub joints: [usize; NUM_JOINTS],
    /// qpos slot of each policy joint.
    pub joint_qpos_adr: [usize; NUM_JOINTS],
    /// qvel (dof) slot of each policy joint.
    pub joint_dof_adr: [usize; NUM_JOINTS],
    /// [`names::POLICY_ACTUATORS`]; equals `0..12` in the shipped MJCF.
    pub actuators: [usize; NUM_JOINTS],
}

impl Go2Ids {
    /// Resolves every name in [`names`] on `model`, and checks that each
    /// policy actuator drives the joint of the same policy index (an MJCF
    /// whose motors are wired to other joints would otherwise train a policy
    /// on permuted torques without any visible error).
    ///
    /// Useful on its own for model variants built from [`GO2_XML`] (for
    /// example with a heightfield in place of the floor).
    pub fn resolve(model: &MjModel) -> Result<Self, String> {
        let id = |kind: MjtObjBase, what: &str, name: &str| {
            model.name_to_id(kind, name).ok_or_else(|| {
                format!("Go2 model: no {what} named '{name}' (names are listed in randpol-go2's model.rs)")
            })
        };
        let body = |n: &str| id(MjtObjBase::mjOBJ_BODY, "body", n);
        let geom = |n: &str| id(MjtObjBase::mjOBJ_GEOM, "geom", n);
        let joint = |n: &str| id(MjtObjBase::mjOBJ_JOINT, "joint", n);
        let actuator = |n: &str| id(MjtObjBase::mjOBJ_ACTUATOR, "actuator", n);

        let root_joint = joint(names::ROOT_JOINT)?;
        if model.jnt_type()[root_joint] != MjtJoint::mjJNT_FREE {
            return Err(format!(
                "Go2 model: joint '{}' is not a free joint",
                names::ROOT_JOINT
            ));
        }
        let joints = all(&names::POLICY_JOINTS, joint)?;
        let actuators = all(&names::POLICY_ACTUATORS, actuator)?;
        for (i, (&act, &jnt)) in actuators.iter().zip(&joints).enumerate() {
            let [target, _] = model.actuator_trnid()[act];
            if usize::try_from(target) != Ok(jnt) {
                return Err(format!(
                    "Go2 model: actuator '{}' does not drive joint '{}' (policy index {i})",
                    names::POLICY_ACTUATORS[i],
                    names::POLICY_JOINTS[i]
                ));
            }
        }
        let adr = |slots: &[i32], j: usize| usize::try_from(slots[j]).expect("joint address");
        let mut calf_geoms = [[0; 2]; NUM_LEGS];
        for (out, pair) in calf_geoms.iter_mut().zip(&names::CALF_GEOMS) {
            *out = all(pair, geom)?;
        }

        Ok(Self {
            base_body: body(names::BASE_BODY)?,
            root_joint,
            root_qpos_adr: adr(model.jnt_qposadr(), root_joint),
            root_dof_adr: adr(model.jnt_dofadr(), root_joint),
            trunk_geom: geom(names::TRUNK_GEOM)?,
            head_geoms: all(&names::HEAD_GEOMS, geom)?,
            imu_site: id(MjtObjBase::mjOBJ_SITE, "site", names::IMU_SITE)?,
            floor_geom: geom(names::FLOOR_GEOM)?,
            home_key: id(MjtObjBase::mjOBJ_KEY, "keyframe", names::HOME_KEY)?,
            hip_bodies: all(&names::HIP_BODIES, body)?,
            thigh_bodies: all(&names::THIGH_BODIES, body)?,
            calf_bodies: all(&names::CALF_BODIES, body)?,
            foot_geoms: all(&names::FOOT_GEOMS, geom)?,
            hip_geoms: all(&names::HIP_GEOMS, geom)?,
            thigh_geoms: all(&names::THIGH_GEOMS, geom)?,
            calf_geoms,
            joint_qpos_adr: joints.map(|j| adr(model.jnt_qposadr(), j)),
            joint_dof_adr: joints.map(|j| adr(model.jnt_dofadr(), j)),
            joints,
            actuators,
        })
    }
}

/// The compiled Go2 model and its resolved ids: what an env builds its
/// `MjData`s from.
///
/// `model` is a plain `MjModel` so the caller picks the sharing scheme
/// (`Arc<MjModel>` across rollout threads, or a few per-bucket copies for
/// domain randomization); the ids stay valid for any copy of it.
#[derive(Debug)]
pub struct Go2Model {
    /// The compiled MuJoCo model.
    pub model: MjModel,
    /// Ids and addresses of every named element.
    pub ids: Go2Ids,
}

impl Go2Model {
    /// Compiles the embedded [`GO2_XML`] and resolves every name.
    ///
    /// ```
    /// use randpol_go2::{DEFAULT_POSE, Go2Model};
    /// use randpol_go2::mujoco_rs::prelude::*;
    ///
    /// let go2 = Go2Model::load()?;
    /// let mut data = MjData::new(&go2.model);
    /// data.reset_keyframe(go2.ids.home_key).unwrap();
    /// // Policy joint 0 (FL_hip) through its qpos slot.
    /// assert_eq!(data.qpos()[go2.ids.joint_qpos_adr[0]], DEFAULT_POSE[0]);
    /// # Ok::<(), String>(())
    /// ```
    pub fn load() -> Result<Self, String> {
        Self::from_xml_str(GO2_XML)
    }

    /// Compiles an MJCF variant of the Go2 (same names, e.g. other terrain)
    /// and resolves every name.
    ///
    /// The XML is loaded from memory, so it cannot `<include>` files or
    /// reference mesh/heightfield files by path.
    pub fn from_xml_str(xml: &str) -> Result<Self, String> {
        check_mujoco_version()?;
        install_warning_handler();
        let model = MjModel::from_xml_string(xml)
            .map_err(|e| format!("Go2 model: MuJoCo could not compile the MJCF: {e}"))?;
        let ids = Go2Ids::resolve(&model)?;
        Ok(Self { model, ids })
    }
}

/// MuJoCo warnings seen so far (all threads).
static MUJOCO_WARNINGS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// MuJoCo's default warning handler prints to stdout and appends to
/// MUJOCO_LOG.TXT in the working directory, once per warning: at thousands
/// of envs a diverging batch would flood both. The env already resets such
/// envs and counts them (`Episode_Termination/numerical`), so this handler
/// only reports the first few warnings and then every 1000th on stderr.
unsafe extern "C" fn on_mujoco_warning(msg: *const std::os::raw::c_char) {
    let n = MUJOCO_WARNINGS.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
    if n <= 5 || n.is_multiple_of(1000) {
        // SAFETY: MuJoCo passes a NUL-terminated message.
        let text = unsafe { std::ffi::CStr::from_ptr(msg) }.to_string_lossy();
        eprintln!(
            "MuJoCo warning #{n}: {text} (the env resets the affected env and counts it as Episode_Termination/numerical)"
        );
    }
}

/// How many MuJoCo warnings this process has seen.
pub fn mujoco_warning_count() -> u64 {
    MUJOCO_WARNINGS.load(std::sync::atomic::Ordering::Relaxed)
}

fn install_warning_handler() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // SAFETY: written once, before any model of ours steps; MuJoCo reads
        // the pointer when it warns.
        unsafe {
            crate::mujoco_rs::mujoco_c::mju_user_warning = Some(on_mujoco_warning);
        }
    });
}

/// Looks up every name of `list` with `lookup`, keeping the order.
fn all<const N: usize>(
    list: &[&str; N],
    lookup: impl Fn(&str) -> Result<usize, String>,
) -> Result<[usize; N], String> {
    let mut out = [0; N];
    for (slot, name) in out.iter_mut().zip(list) {
        *slot = lookup(name)?;
    }
    Ok(out)
}

/// Turns a wrong MuJoCo library, which mujoco-rs would report with a panic
/// at the first model load, into an error that says how to fix it. It
/// happens when the loader finds another MuJoCo first (LD_LIBRARY_PATH) or
/// when third_party/ was filled by hand rather than by the setup script,
/// which checks the version.
fn check_mujoco_version() -> Result<(), String> {
    // SAFETY: mj_version only reads a constant inside the library.
    let linked = unsafe { mj_version() };
    if u32::try_from(linked) == Ok(mjVERSION_HEADER) {
        return Ok(());
    }
    let fmt = |v: u32| format!("{}.{}.{}", v / 1_000_000, v / 1000 % 1000, v % 1000);
    Err(format!(
        "the loaded libmujoco is version {}, but randpol needs exactly {} (mujoco-rs's bindings). \
         Unset LD_LIBRARY_PATH if it points at another MuJoCo, and run `make setup` \
         (scripts/setup-mujoco.sh) to install the right one into third_party/.",
        u32::try_from(linked).map_or_else(|_| linked.to_string(), fmt),
        fmt(mjVERSION_HEADER),
    ))
}
