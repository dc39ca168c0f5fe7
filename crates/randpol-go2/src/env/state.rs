//! Save and resume: the env's whole state as JSON, floats as IEEE bits, so
//! a resumed run is bit-identical to one that never stopped.

use rand_chacha::ChaCha8Rng;
use randpol_core::env::SavedStepBuffers;
use randpol_terrain::TerrainCurriculum;
use serde::{Deserialize, Serialize};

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
    fn to_bits(self) -> [u64; 3] {
        [
            self.friction.to_bits(),
            self.restitution.to_bits(),
            self.base_mass_add.to_bits(),
        ]
    }

    fn from_bits(b: [u64; 3]) -> Self {
        Self {
            friction: f64::from_bits(b[0]),
            restitution: f64::from_bits(b[1]),
            base_mass_add: f64::from_bits(b[2]),
        }
    }
}

/// Serialized [`Go2VecEnv`]; floats as IEEE bits so a resume is exact
/// whatever JSON parser reads the file.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SavedState {
    format: String,
    num_envs: usize,
    buckets: Vec<[u64; 3]>,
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
        if e.mujoco.len() != mj_len || e.scalars.len() != nsc {
            return Err(format!("go2: saved state of env {i} has the wrong size"));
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
    env.install_buckets(
        s.buckets
            .iter()
            .map(|&b| BucketParams::from_bits(b))
            .collect(),
    )?;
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
