//! The contract between a trained policy and the robot: `deploy.toml`, the
//! file `randpol export` writes beside `policy.onnx`.
//!
//! It lives here, with the wire format, because both sides read it: the
//! exporter (which knows the training task and MuJoCo) writes it, and the
//! robot runtime (which must not link MuJoCo) builds the policy's
//! observation from a [`LowState`](crate::LowState) and turns the policy's
//! actions into [`MotorCmd`](crate::MotorCmd)s from it.
//!
//! Two joint orders appear: **policy order** (all hips, all thighs, all
//! calves; each FL FR RL RR) for actions, the default pose, the joint
//! limits and every per-joint observation term, and **SDK motor order**
//! ([`crate::motor`]: FR FL RR RL legs, each hip thigh calf; the
//! `motor_cmd` index) for the PD gains. `joint_ids_map[i]` is the SDK motor
//! of policy joint `i`.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// Joints a deploy file describes: the Go2's 12 leg motors.
pub const NUM_JOINTS: usize = crate::motor::NUM_LEG_MOTORS;

/// The Go2's joint names in SDK motor order (index = `motor_cmd` slot), as
/// a deploy file's `sdk_joint_names` must list them.
pub const SDK_JOINT_NAMES: [&str; NUM_JOINTS] = [
    "FR_hip_joint",
    "FR_thigh_joint",
    "FR_calf_joint",
    "FL_hip_joint",
    "FL_thigh_joint",
    "FL_calf_joint",
    "RR_hip_joint",
    "RR_thigh_joint",
    "RR_calf_joint",
    "RL_hip_joint",
    "RL_thigh_joint",
    "RL_calf_joint",
];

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
    /// PD gains per SDK motor (the robot's own PD runs them): SDK order,
    /// `motor_cmd[m].kp = stiffness[m]`.
    pub stiffness: [f64; NUM_JOINTS],
    pub damping: [f64; NUM_JOINTS],
    /// Joint target = `action_scale * action + default_joint_pos`, policy
    /// order; target `i` goes to `motor_cmd[joint_ids_map[i]].q`.
    pub default_joint_pos: [f64; NUM_JOINTS],
    pub action_scale: f64,
    /// Each joint's range `[lo, hi]` (rad), policy order: the runtime
    /// clamps every position target to it.
    pub joint_pos_limits: [[f64; 2]; NUM_JOINTS],
    /// Command limits the policy was trained up to: vx (m/s), vy, wz (rad/s).
    pub lin_vel_x: [f64; 2],
    pub lin_vel_y: [f64; 2],
    pub ang_vel_z: [f64; 2],
    pub observation: ObservationLayout,
}

/// The policy observation: terms in order, each element
/// `clamp(value, -clip, clip) * scale` (clip first, then scale, as the env's
/// `write_obs` computes it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationLayout {
    pub dim: usize,
    pub clip: f64,
    /// Always false: the clip comes before the scale. Named after Unitree RL
    /// Lab's `scale_first` (its default is false too). Absent in files
    /// written before the key existed, which meant the same.
    #[serde(default)]
    pub scale_first: bool,
    /// Whether `policy.onnx` normalizes its input itself (the training run's
    /// observation normalizer folded in as `Sub`, `Mul` and, with a clip,
    /// `Clip`); false when the run had no normalizer. Either way the runtime
    /// feeds the clipped, scaled observation and never normalizes it.
    pub normalizer_in_onnx: bool,
    pub terms: Vec<ObservationTerm>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationTerm {
    /// Isaac Lab's observation function name (Unitree RL Lab's deploy
    /// registers the same names); [`TermKind`] lists those a runtime builds.
    pub name: String,
    /// First index in the observation vector.
    pub offset: usize,
    pub dim: usize,
    pub scale: f64,
    /// What the runtime reads it from.
    pub source: String,
}

/// The observation terms a robot runtime knows how to compute, by their
/// Isaac Lab names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TermKind {
    /// `imu_state.gyroscope`.
    BaseAngVel,
    /// The IMU quaternion's inverse applied to (0, 0, -1).
    ProjectedGravity,
    /// The user's (vx, vy, wz).
    VelocityCommands,
    /// Joint positions minus the default pose, policy order.
    JointPosRel,
    /// Joint velocities, policy order.
    JointVelRel,
    /// The policy's previous raw output.
    LastAction,
}

impl TermKind {
    pub const ALL: [TermKind; 6] = [
        TermKind::BaseAngVel,
        TermKind::ProjectedGravity,
        TermKind::VelocityCommands,
        TermKind::JointPosRel,
        TermKind::JointVelRel,
        TermKind::LastAction,
    ];

    pub const fn name(self) -> &'static str {
        match self {
            TermKind::BaseAngVel => "base_ang_vel",
            TermKind::ProjectedGravity => "projected_gravity",
            TermKind::VelocityCommands => "velocity_commands",
            TermKind::JointPosRel => "joint_pos_rel",
            TermKind::JointVelRel => "joint_vel_rel",
            TermKind::LastAction => "last_action",
        }
    }

    /// How many elements the term contributes.
    pub const fn dim(self) -> usize {
        match self {
            TermKind::BaseAngVel | TermKind::ProjectedGravity | TermKind::VelocityCommands => 3,
            TermKind::JointPosRel | TermKind::JointVelRel | TermKind::LastAction => NUM_JOINTS,
        }
    }

    pub fn from_name(name: &str) -> Option<TermKind> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// A deploy file that cannot be used: which file, which key, what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct DeployFileError {
    pub path: PathBuf,
    /// Dotted key, with an index for array entries
    /// (`observation.terms[2].dim`); empty when the whole file is at fault.
    pub key: String,
    pub problem: String,
}

impl fmt::Display for DeployFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}: {}", self.path.display(), self.problem)
        } else {
            write!(
                f,
                "{}: key `{}`: {}",
                self.path.display(),
                self.key,
                self.problem
            )
        }
    }
}

impl std::error::Error for DeployFileError {}

/// Keys added to the format after files were first written, and what to do
/// about a file without them.
const ADDED_KEYS: [&str; 1] = ["joint_pos_limits"];

impl DeployConfig {
    /// Reads and checks `path` (a `deploy.toml`). Unknown keys are refused,
    /// and so is a file whose values do not describe a usable Go2 policy
    /// (see [`DeployConfig::validate`]).
    pub fn load(path: impl AsRef<Path>) -> Result<DeployConfig, DeployFileError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| DeployFileError {
            path: path.to_path_buf(),
            key: String::new(),
            problem: format!("cannot read: {e}"),
        })?;
        Self::from_toml_str(&text, path)
    }

    /// [`DeployConfig::load`] on text already read; `path` only names the
    /// file in errors.
    pub fn from_toml_str(
        text: &str,
        path: impl AsRef<Path>,
    ) -> Result<DeployConfig, DeployFileError> {
        let path = path.as_ref();
        let err = |key: String, problem: String| DeployFileError {
            path: path.to_path_buf(),
            key,
            problem,
        };
        // The raw table first, so that a key missing because the file
        // predates it gets advice rather than serde's bare "missing field".
        let table: toml::Table = toml::from_str(text).map_err(|e| {
            let key = e.span().map(|s| key_at(text, s.start)).unwrap_or_default();
            err(key, e.message().trim().to_string())
        })?;
        for key in ADDED_KEYS {
            if !table.contains_key(key) {
                return Err(err(
                    key.to_string(),
                    "missing: this file was written by an older `randpol export`; \
                     re-export the run (`randpol export RUN_DIR`) to get it"
                        .to_string(),
                ));
            }
        }
        let config: DeployConfig = toml::from_str(text).map_err(|e| {
            let message = e.message().trim().to_string();
            let key = match missing_field(&message) {
                Some(field) => {
                    let table = e
                        .span()
                        .map(|s| table_at(text, s.start))
                        .unwrap_or_default();
                    join_key(&table, field)
                }
                None => e.span().map(|s| key_at(text, s.start)).unwrap_or_default(),
            };
            err(key, message)
        })?;
        config
            .validate()
            .map_err(|(key, problem)| err(key, problem))?;
        Ok(config)
    }

    /// Checks what the types cannot: the observation terms tile
    /// `observation.dim` and are terms a runtime can build, the joint names
    /// and `joint_ids_map` agree with the Go2's motors, every number is
    /// finite, every range has `lo <= hi` and the default pose lies inside
    /// the joint limits. Returns the offending key and the problem.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let fail = |key: &str, problem: String| Err((key.to_string(), problem));
        if !(self.step_dt.is_finite() && self.step_dt > 0.0) {
            return fail("step_dt", format!("must be > 0 s, is {}", self.step_dt));
        }
        let mut seen = [false; NUM_JOINTS];
        for (i, &m) in self.joint_ids_map.iter().enumerate() {
            if m >= NUM_JOINTS {
                return fail(
                    &format!("joint_ids_map[{i}]"),
                    format!("SDK motor {m} does not exist (the Go2 has motors 0..{NUM_JOINTS})"),
                );
            }
            if seen[m] {
                return fail(
                    &format!("joint_ids_map[{i}]"),
                    format!(
                        "SDK motor {m} appears twice: the map must be a permutation of 0..{NUM_JOINTS}"
                    ),
                );
            }
            seen[m] = true;
        }
        for (key, names) in [
            ("policy_joint_names", &self.policy_joint_names),
            ("sdk_joint_names", &self.sdk_joint_names),
        ] {
            if names.len() != NUM_JOINTS {
                return fail(
                    key,
                    format!("lists {} joints, the Go2 has {NUM_JOINTS}", names.len()),
                );
            }
        }
        for (m, (name, want)) in self.sdk_joint_names.iter().zip(SDK_JOINT_NAMES).enumerate() {
            if name != want {
                return fail(
                    &format!("sdk_joint_names[{m}]"),
                    format!("is `{name}`, but SDK motor {m} of the Go2 is `{want}`"),
                );
            }
        }
        for (i, &m) in self.joint_ids_map.iter().enumerate() {
            if self.policy_joint_names[i] != self.sdk_joint_names[m] {
                return fail(
                    &format!("policy_joint_names[{i}]"),
                    format!(
                        "is `{}`, but joint_ids_map[{i}] = {m} is SDK motor `{}`",
                        self.policy_joint_names[i], self.sdk_joint_names[m]
                    ),
                );
            }
        }
        for (key, values) in [("stiffness", &self.stiffness), ("damping", &self.damping)] {
            if let Some(m) = values.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
                return fail(
                    &format!("{key}[{m}]"),
                    format!("must be a finite gain >= 0, is {}", values[m]),
                );
            }
        }
        if let Some(i) = self.default_joint_pos.iter().position(|v| !v.is_finite()) {
            return fail(
                &format!("default_joint_pos[{i}]"),
                format!("must be finite, is {}", self.default_joint_pos[i]),
            );
        }
        if !self.action_scale.is_finite() {
            return fail(
                "action_scale",
                format!("must be finite, is {}", self.action_scale),
            );
        }
        for (key, range) in [
            ("lin_vel_x", &self.lin_vel_x),
            ("lin_vel_y", &self.lin_vel_y),
            ("ang_vel_z", &self.ang_vel_z),
        ] {
            check_range(key, range)?;
        }
        for (i, range) in self.joint_pos_limits.iter().enumerate() {
            check_range(&format!("joint_pos_limits[{i}]"), range)?;
            let q = self.default_joint_pos[i];
            if !(range[0] <= q && q <= range[1]) {
                return fail(
                    &format!("default_joint_pos[{i}]"),
                    format!(
                        "{q} rad lies outside joint_pos_limits[{i}] = [{}, {}] ({})",
                        range[0], range[1], self.policy_joint_names[i]
                    ),
                );
            }
        }
        self.observation.validate()
    }

    /// `joint_pos_limits` in SDK motor order: entry `m` is the range of the
    /// policy joint that drives motor `m`.
    pub fn joint_pos_limits_sdk(&self) -> [[f64; 2]; NUM_JOINTS] {
        let mut out = [[0.0; 2]; NUM_JOINTS];
        for (i, &m) in self.joint_ids_map.iter().enumerate() {
            out[m] = self.joint_pos_limits[i];
        }
        out
    }
}

impl ObservationLayout {
    fn validate(&self) -> Result<(), (String, String)> {
        let fail = |key: String, problem: String| Err((key, problem));
        if !(self.clip.is_finite() && self.clip > 0.0) {
            return fail(
                "observation.clip".into(),
                format!("must be finite and > 0, is {}", self.clip),
            );
        }
        let mut next = 0;
        for (n, t) in self.terms.iter().enumerate() {
            let key = |field: &str| format!("observation.terms[{n}].{field}");
            let Some(kind) = TermKind::from_name(&t.name) else {
                let known: Vec<&str> = TermKind::ALL.iter().map(|k| k.name()).collect();
                return fail(
                    key("name"),
                    format!(
                        "`{}` is not a term the runtime can compute (it knows {})",
                        t.name,
                        known.join(", ")
                    ),
                );
            };
            if t.dim != kind.dim() {
                return fail(
                    key("dim"),
                    format!("{} has {} elements, not {}", t.name, kind.dim(), t.dim),
                );
            }
            if t.offset != next {
                return fail(
                    key("offset"),
                    format!(
                        "is {}, but the terms before it end at {next} (terms must be contiguous, in order)",
                        t.offset
                    ),
                );
            }
            if !t.scale.is_finite() {
                return fail(key("scale"), format!("must be finite, is {}", t.scale));
            }
            next += t.dim;
        }
        if self.dim != next {
            return fail(
                "observation.dim".into(),
                format!(
                    "is {}, but the {} terms add up to {next}",
                    self.dim,
                    self.terms.len()
                ),
            );
        }
        Ok(())
    }
}

fn check_range(key: &str, [lo, hi]: &[f64; 2]) -> Result<(), (String, String)> {
    if !(lo.is_finite() && hi.is_finite()) {
        return Err((key.to_string(), format!("[{lo}, {hi}] must be finite")));
    }
    if lo > hi {
        return Err((
            key.to_string(),
            format!("[{lo}, {hi}] has lo > hi (ranges are [lo, hi])"),
        ));
    }
    Ok(())
}

/// The field of serde's "missing field `x`" message.
fn missing_field(message: &str) -> Option<&str> {
    message
        .strip_prefix("missing field `")
        .and_then(|rest| rest.split('`').next())
}

fn join_key(table: &str, key: &str) -> String {
    if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    }
}

/// A table header line's name and whether it is an array-of-tables entry;
/// `None` for any other line (a nested array's `[lo, hi],` line included).
fn header(line: &str) -> Option<(&str, bool)> {
    let t = line.trim();
    let (inner, array) = match t.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
        Some(inner) => (inner, true),
        None => (t.strip_prefix('[')?.strip_suffix(']')?, false),
    };
    let inner = inner.trim();
    let named = inner.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        && inner
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    named.then_some((inner, array))
}

/// The table whose header is the last one before byte `at` of `text`,
/// array-of-tables entries numbered (`observation.terms[1]`).
fn table_at(text: &str, at: usize) -> String {
    let mut table = String::new();
    let mut counts: Vec<(&str, usize)> = Vec::new();
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        if start > at {
            break;
        }
        start += line.len();
        match header(line) {
            Some((name, true)) => {
                let n = match counts.iter_mut().find(|(k, _)| *k == name) {
                    Some((_, c)) => {
                        *c += 1;
                        *c
                    }
                    None => {
                        counts.push((name, 0));
                        0
                    }
                };
                table = format!("{name}[{n}]");
            }
            Some((name, false)) => table = name.to_string(),
            None => {}
        }
    }
    table
}

/// The dotted key whose value (or name) contains byte `at` of `text`: the
/// last `key =` line at or before it, in the table around it.
fn key_at(text: &str, at: usize) -> String {
    let mut key = "";
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        if start > at {
            break;
        }
        start += line.len();
        if header(line).is_some() {
            key = "";
        } else if let Some((k, _)) = line.split_once('=') {
            let k = k.trim();
            let bare = !k.is_empty()
                && k.chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
            if bare {
                key = k;
            }
        }
    }
    join_key(&table_at(text, at), key)
}

#[cfg(test)]
#[path = "deploy_file_tests.rs"]
mod tests;
