//! Save and resume: the env's whole state as JSON, floats as IEEE bits, so
//! a resumed run is bit-identical to one that never stopped.

use rand_chacha::ChaCha8Rng;
use randpol_core::env::SavedStepBuffers;
use randpol_terrain::TerrainCurriculum;
use serde::{Deserialize, Serialize};

use super::randomization::ActuatorDraw;
use super::{
    BucketParams, CRITIC_OBS_DIM, CommandRanges, EnvScalars, Go2VecEnv, Logs, OBS_DIM, StepOutcome,
};
use crate::mujoco_rs::prelude::*;

const STATE_FORMAT: &str = "randpol-go2/v2";
/// MuJoCo state saved per env: everything `mj_step` reads, including the
/// solver's warm start, so a resumed run is bit-identical.
const MJ_STATE_SPEC: u32 = MjtState::mjSTATE_INTEGRATION as u32;

/// Serde adapters writing `f64` as its IEEE bits.
pub(super) mod bits {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u64(x.to_bits())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        u64::deserialize(d).map(f64::from_bits)
    }
}

pub(super) mod bits_array {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer, const N: usize>(x: &[f64; N], s: S) -> Result<S::Ok, S::Error> {
        x.iter()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>()
            .serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<[f64; N], D::Error> {
        let v = Vec::<u64>::deserialize(d)?;
        let n = v.len();
        let arr: [u64; N] = v
            .try_into()
            .map_err(|_| serde::de::Error::invalid_length(n, &"one value per reward term"))?;
        Ok(arr.map(f64::from_bits))
    }
}

impl EnvScalars {
    /// Every field, in the saved state's order (a change of order or of
    /// the fields needs a new [`STATE_FORMAT`]).
    fn visit(&mut self, f: &mut impl FnMut(&mut f64)) {
        let arrays: [&mut [f64]; 8] = [
            &mut self.command,
            &mut self.action,
            &mut self.tau,
            &mut self.cur_air,
            &mut self.last_air,
            &mut self.cur_contact,
            &mut self.last_contact,
            &mut self.episode_sums,
        ];
        for a in arrays {
            a.iter_mut().for_each(&mut *f);
        }
        for x in [
            &mut self.command_time_left,
            &mut self.push_time_left,
            &mut self.error_xy_sum,
            &mut self.error_yaw_sum,
            &mut self.error_steps,
            &mut self.error_xy_done,
            &mut self.error_yaw_done,
            &mut self.error_periods_done,
            &mut self.episode_error_xy,
            &mut self.episode_error_yaw,
            &mut self.episode_periods,
            &mut self.episode_steps,
        ] {
            f(x);
        }
    }

    fn num_f64() -> usize {
        let mut n = 0;
        Self::default().visit(&mut |_| n += 1);
        n
    }
}

impl BucketParams {
    fn to_bits(self) -> Vec<u64> {
        [
            self.friction,
            self.restitution,
            self.base_mass_add,
            self.joint_damping,
            self.joint_frictionloss,
            self.armature,
        ]
        .iter()
        .map(|x| x.to_bits())
        .collect()
    }

    /// Six values, or the first three of a state written before the joint
    /// properties were drawn (the joints then keep the model's `nominal`
    /// damping, dry friction and armature).
    fn from_bits(b: &[u64], nominal: [f64; 3]) -> Result<Self, String> {
        let v: Vec<f64> = b.iter().map(|&x| f64::from_bits(x)).collect();
        let joints = match v.len() {
            3 => nominal,
            6 => [v[3], v[4], v[5]],
            n => {
                return Err(format!(
                    "go2: a saved model bucket has {n} values, expected 6 (or 3)"
                ));
            }
        };
        Ok(Self {
            friction: v[0],
            restitution: v[1],
            base_mass_add: v[2],
            joint_damping: joints[0],
            joint_frictionloss: joints[1],
            armature: joints[2],
        })
    }
}

/// Serialized [`Go2VecEnv`]; floats as IEEE bits so a resume is exact
/// whatever JSON parser reads the file.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SavedState {
    format: String,
    num_envs: usize,
    buckets: Vec<Vec<u64>>,
    ranges: [u64; 4],
    common_step: u64,
    curriculum_pending: bool,
    logs: Logs,
    /// Absent in states of the flat variant (and of files written before
    /// the rough variant existed).
    #[serde(default)]
    terrain: Option<TerrainCurriculum>,
    envs: Vec<SavedEnv>,
    buffers: SavedStepBuffers,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SavedEnv {
    mujoco: Vec<u64>,
    rng: ChaCha8Rng,
    elapsed: u32,
    standing: bool,
    scalars: Vec<u64>,
    /// The episode's actuator draw and delay line; absent in states written
    /// before they existed (the nominal actuator then).
    #[serde(default)]
    actuator: Option<Vec<u64>>,
}

/// [`VecEnv::save_state`](randpol_core::env::VecEnv::save_state) of `env`.
pub(super) fn save(env: &Go2VecEnv) -> serde_json::Value {
    let envs = env
        .envs
        .iter()
        .map(|slot| {
            let mut s = slot.scalars;
            let mut scalars = Vec::with_capacity(EnvScalars::num_f64());
            s.visit(&mut |x| scalars.push(x.to_bits()));
            SavedEnv {
                mujoco: slot
                    .data
                    .state(MJ_STATE_SPEC)
                    .iter()
                    .map(|x| x.to_bits())
                    .collect(),
                rng: slot.rng.clone(),
                elapsed: slot.elapsed,
                standing: slot.standing,
                scalars,
                actuator: Some(
                    slot.actuator
                        .to_f64s()
                        .iter()
                        .map(|x| x.to_bits())
                        .collect(),
                ),
            }
        })
        .collect();
    let b = &env.buffers;
    let state = SavedState {
        format: STATE_FORMAT.into(),
        num_envs: env.consts.cfg.num_envs,
        buckets: env.buckets.iter().map(|b| b.to_bits()).collect(),
        ranges: [
            env.ranges.lin_vel_x[0].to_bits(),
            env.ranges.lin_vel_x[1].to_bits(),
            env.ranges.ang_vel_z[0].to_bits(),
            env.ranges.ang_vel_z[1].to_bits(),
        ],
        common_step: env.common_step,
        curriculum_pending: env.curriculum_pending,
        logs: env.logs,
        terrain: env.terrain_curriculum.clone(),
        envs,
        buffers: SavedStepBuffers::save(b),
    };
    serde_json::to_value(state).expect("go2 state is always representable as JSON")
}

/// [`VecEnv::load_state`](randpol_core::env::VecEnv::load_state) of `env`:
/// checks every size and the variant before changing anything but the
/// buckets.
pub(super) fn load(env: &mut Go2VecEnv, state: &serde_json::Value) -> Result<(), String> {
    let s =
        SavedState::deserialize(state).map_err(|e| format!("go2: malformed saved state: {e}"))?;
    if s.format != STATE_FORMAT {
        return Err(format!(
            "go2: saved state has format {:?}, expected {STATE_FORMAT:?}",
            s.format
        ));
    }
    let n = env.consts.cfg.num_envs;
    if s.num_envs != n || s.envs.len() != n {
        return Err(format!(
            "go2: saved state has {} envs, this env has {n}",
            s.num_envs
        ));
    }
    let mj_len = env.base_model.state_size(MJ_STATE_SPEC);
    let nsc = EnvScalars::num_f64();
    for (i, e) in s.envs.iter().enumerate() {
        let actuator_ok = e
            .actuator
            .as_ref()
            .is_none_or(|a| a.len() == ActuatorDraw::NUM_F64);
        if e.mujoco.len() != mj_len || e.scalars.len() != nsc || !actuator_ok {
            return Err(format!("go2: saved state of env {i} has the wrong size"));
        }
        if let Some(a) = &e.actuator {
            let v: Vec<f64> = a.iter().map(|&x| f64::from_bits(x)).collect();
            let latency = v[3];
            let sane = v.iter().all(|x| x.is_finite())
                && latency >= 0.0
                && latency.fract() == 0.0
                && latency as usize <= env.consts.cfg.decimation;
            if !sane {
                return Err(format!(
                    "go2: saved actuator draw of env {i} is not one this task can make \
                     (non-finite, or a latency of {latency} physics steps with decimation {})",
                    env.consts.cfg.decimation
                ));
            }
        }
    }
    s.buffers.check("go2", n, OBS_DIM, CRITIC_OBS_DIM)?;
    match (&env.consts.terrain, &s.terrain) {
        (None, None) => {}
        (Some(map), Some(tc)) if tc.matches(map) && tc.num_envs() == n => {}
        (Some(_), Some(_)) => {
            return Err(
                "go2: the saved terrain levels belong to another terrain layout \
                 (task.terrain differs from the checkpoint's)"
                    .into(),
            );
        }
        (Some(_), None) => {
            return Err("go2: the saved state is of the flat variant, this env is rough".into());
        }
        (None, Some(_)) => {
            return Err("go2: the saved state is of the rough variant, this env is flat".into());
        }
    }
    let nominal = env.nominal_joint_params();
    let buckets = s
        .buckets
        .iter()
        .map(|b| BucketParams::from_bits(b, nominal))
        .collect::<Result<Vec<_>, _>>()?;
    env.install_buckets(buckets)?;
    let mut buf = vec![0.0; mj_len];
    for (slot, e) in env.envs.iter_mut().zip(s.envs) {
        for (b, x) in buf.iter_mut().zip(&e.mujoco) {
            *b = f64::from_bits(*x);
        }
        slot.data
            .set_state(&buf, MJ_STATE_SPEC)
            .map_err(|e| format!("go2: could not restore a MuJoCo state: {e}"))?;
        slot.rng = e.rng;
        slot.elapsed = e.elapsed;
        slot.standing = e.standing;
        let mut it = e.scalars.iter();
        slot.scalars
            .visit(&mut |x| *x = f64::from_bits(*it.next().expect("length checked")));
        slot.actuator = match &e.actuator {
            Some(a) => {
                let v: [f64; ActuatorDraw::NUM_F64] = std::array::from_fn(|k| f64::from_bits(a[k]));
                ActuatorDraw::from_f64s(&v)
            }
            None => ActuatorDraw::default(),
        };
        slot.out = StepOutcome::default();
    }
    env.ranges = CommandRanges {
        lin_vel_x: [f64::from_bits(s.ranges[0]), f64::from_bits(s.ranges[1])],
        ang_vel_z: [f64::from_bits(s.ranges[2]), f64::from_bits(s.ranges[3])],
    };
    env.common_step = s.common_step;
    env.curriculum_pending = s.curriculum_pending;
    env.logs = s.logs;
    env.terrain_curriculum = s.terrain;
    if let Some(tc) = &env.terrain_curriculum {
        for (i, slot) in env.envs.iter_mut().enumerate() {
            slot.origin = tc.env_origin(i);
        }
    }
    s.buffers.restore(&mut env.buffers);
    Ok(())
}
