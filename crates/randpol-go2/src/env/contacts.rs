//! Ground contacts, read as Isaac Lab's contact sensor reads them
//! (docs/task.md, Rewards and Terminations): which geom is which body, the
//! force history of a policy step, the feet's air/contact timers and the
//! contact inputs of the rewards.

use super::{Data, EnvScalars, Go2VecEnv};
use crate::mujoco_rs::mujoco_c;
use crate::mujoco_rs::prelude::*;
use crate::rewards::RewardInputs;
use crate::{Go2Ids, NUM_LEGS};

/// Contact force (N) above which a body counts as touching (Isaac Lab's
/// contact sensor threshold and the termination/penalty thresholds).
pub const CONTACT_FORCE_THRESHOLD: f64 = 1.0;
/// Physics steps the contact-force history spans (Isaac Lab's
/// `history_length = 3`): contact terms take the maximum over them.
pub const CONTACT_HISTORY: usize = 3;

/// Ground-contact bodies of `undesired_contacts`, Isaac Lab's `Head_.*`,
/// `.*_hip`, `.*_thigh`, `.*_calf`: 2 head shapes, then hips, thighs and
/// calves per leg (the foot sphere on the calf body is not part of it).
const NUM_UNDESIRED: usize = 2 + 3 * NUM_LEGS;

/// What each geom means to the task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum GeomClass {
    Other,
    Foot(usize),
    /// The trunk: termination only.
    Trunk,
    /// A head shape: termination and one undesired-contact body.
    Head(usize),
    /// A hip, thigh or calf shape: one undesired-contact body.
    Limb(usize),
}

/// The class of each of the model's `ngeom` geoms.
pub(super) fn geom_classes(ids: &Go2Ids, ngeom: usize) -> Vec<GeomClass> {
    let mut geom_class = vec![GeomClass::Other; ngeom];
    geom_class[ids.trunk_geom] = GeomClass::Trunk;
    for (u, &g) in ids.head_geoms.iter().enumerate() {
        geom_class[g] = GeomClass::Head(u);
    }
    for l in 0..NUM_LEGS {
        geom_class[ids.foot_geoms[l]] = GeomClass::Foot(l);
        geom_class[ids.hip_geoms[l]] = GeomClass::Limb(2 + l);
        geom_class[ids.thigh_geoms[l]] = GeomClass::Limb(2 + NUM_LEGS + l);
        for &g in &ids.calf_geoms[l] {
            geom_class[g] = GeomClass::Limb(2 + 2 * NUM_LEGS + l);
        }
    }
    geom_class
}

/// The largest ground-contact forces (N) over the history window of one
/// policy step (its last [`CONTACT_HISTORY`] physics steps).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct ContactHistory {
    /// The trunk and the head shapes (base contact).
    pub(super) base_force: f64,
    /// Each undesired-contact body.
    undesired: [f64; NUM_UNDESIRED],
    /// Each foot's total force.
    feet: [f64; NUM_LEGS],
}

impl ContactHistory {
    /// Reads the contacts of the physics step just taken; its forces count
    /// towards the maxima when `in_history`. Returns each foot's total
    /// ground force of this physics step.
    pub(super) fn record(
        &mut self,
        d: &Data,
        ids: &Go2Ids,
        geom_class: &[GeomClass],
        in_history: bool,
    ) -> [f64; NUM_LEGS] {
        let mut foot_now = [0.0_f64; NUM_LEGS];
        for (ci, con) in d.contact().iter().enumerate() {
            let (g1, g2) = (con.geom1 as usize, con.geom2 as usize);
            let other = if g1 == ids.floor_geom {
                g2
            } else if g2 == ids.floor_geom {
                g1
            } else {
                continue;
            };
            let class = geom_class[other];
            if class == GeomClass::Other {
                continue;
            }
            let f = d.contact_force(ci);
            let f = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
            match class {
                GeomClass::Foot(l) => foot_now[l] += f,
                GeomClass::Trunk if in_history => self.base_force = self.base_force.max(f),
                GeomClass::Head(u) if in_history => {
                    self.base_force = self.base_force.max(f);
                    self.undesired[u] = self.undesired[u].max(f);
                }
                GeomClass::Limb(u) if in_history => {
                    self.undesired[u] = self.undesired[u].max(f);
                }
                _ => {}
            }
        }
        if in_history {
            for (hist, &now) in self.feet.iter_mut().zip(&foot_now) {
                *hist = hist.max(now);
            }
        }
        foot_now
    }

    /// The rewards' contact inputs: first contacts (from the feet's contact
    /// timers `cur_contact`), feet in contact over the history, their
    /// sliding speeds and the number of undesired contacts.
    pub(super) fn reward_inputs(
        &self,
        x: &mut RewardInputs,
        d: &Data,
        ids: &Go2Ids,
        cur_contact: &[f64; NUM_LEGS],
        step_dt: f64,
    ) {
        for (l, &hist) in self.feet.iter().enumerate() {
            let cc = cur_contact[l];
            // Isaac Lab's `compute_first_contact(step_dt)`: touched down within
            // the last policy step.
            x.first_contact[l] = cc > 0.0 && cc < step_dt + 1e-8;
            x.foot_contact[l] = hist > CONTACT_FORCE_THRESHOLD;
            if x.foot_contact[l] {
                let mut vel = [0.0; 6];
                // SAFETY: both pointers come from live wrappers of the same
                // model/data pair, and the geom id was resolved on this model.
                unsafe {
                    mujoco_c::mj_objectVelocity(
                        d.model().ffi(),
                        d.ffi(),
                        MjtObj::mjOBJ_GEOM as i32,
                        ids.foot_geoms[l] as i32,
                        &mut vel,
                        0,
                    );
                }
                x.foot_speed_xy[l] = (vel[3] * vel[3] + vel[4] * vel[4]).sqrt();
            }
        }
        x.undesired_contacts = self
            .undesired
            .iter()
            .filter(|&&f| f > CONTACT_FORCE_THRESHOLD)
            .count() as u32;
    }
}

/// Isaac Lab's contact sensor air/contact timers, advanced by one physics
/// step of `dt` from the feet's forces `foot_now`.
pub(super) fn advance_foot_timers(s: &mut EnvScalars, foot_now: &[f64; NUM_LEGS], dt: f64) {
    for (l, &force) in foot_now.iter().enumerate() {
        let contact = force > CONTACT_FORCE_THRESHOLD;
        if contact && s.cur_air[l] > 0.0 {
            s.last_air[l] = s.cur_air[l] + dt;
        }
        if !contact && s.cur_contact[l] > 0.0 {
            s.last_contact[l] = s.cur_contact[l] + dt;
        }
        s.cur_air[l] = if contact { 0.0 } else { s.cur_air[l] + dt };
        s.cur_contact[l] = if contact { s.cur_contact[l] + dt } else { 0.0 };
    }
}

impl Go2VecEnv {
    /// Env `i`'s feet (FL FR RL RR): the last completed air time and the
    /// last completed contact time (s), as Isaac Lab's contact sensor keeps them.
    pub fn feet_last_air_and_contact_time(&self, i: usize) -> ([f64; NUM_LEGS], [f64; NUM_LEGS]) {
        let s = &self.envs[i].scalars;
        (s.last_air, s.last_contact)
    }
}
