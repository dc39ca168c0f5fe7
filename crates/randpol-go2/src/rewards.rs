//! The 16 reward terms of Unitree RL Lab's Go2 velocity task (docs/task.md,
//! "Rewards") as pure functions of a step's quantities, so that each can be
//! checked on constructed values without MuJoCo.
//!
//! Every function returns the *unweighted* term; the env multiplies by the
//! weight and the policy step (0.02 s), as Isaac Lab's reward manager does.
//! All joint arrays are in policy order.
//!
//! A term is declared once, in the `reward_terms!` list at the end of
//! this file: its name (the config key `task.rewards.<name>` and the log key
//! `Episode_Reward/<name>`), its default weight and how it is computed.
//! The weights struct, the names, the index enum and [`compute`] are all
//! generated from that list, so adding a term touches this file only and a
//! term cannot get its neighbour's weight.

use serde::{Deserialize, Serialize};

use crate::{NUM_JOINTS, NUM_LEGS};

/// Declares the reward terms: `name: default_weight => |inputs| value`.
/// Generates [`Term`], [`NUM_TERMS`], [`REWARD_TERMS`], [`RewardWeights`]
/// (with `Default` and `as_array`) and [`compute`], all in declaration
/// order.
macro_rules! reward_terms {
    ($( $(#[doc = $doc:literal])* $name:ident : $weight:expr => |$x:ident| $value:expr ),+ $(,)?) => {
        /// A reward term's index in [`RewardTerms`] and
        /// [`RewardWeights::as_array`].
        #[allow(non_camel_case_types)]
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        #[repr(usize)]
        pub enum Term {
            $( $name ),+
        }

        pub const NUM_TERMS: usize = [$( Term::$name ),+].len();

        /// Term names in declaration order; logged as `Episode_Reward/<name>`.
        pub const REWARD_TERMS: [&str; NUM_TERMS] = [$( stringify!($name) ),+];

        /// Weights of the reward terms (`task.rewards.<name>`). Each term
        /// adds `value * weight * step_dt`.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields, default)]
        pub struct RewardWeights {
            $( $(#[doc = $doc])* pub $name: f64, )+
        }

        impl Default for RewardWeights {
            fn default() -> Self {
                Self { $( $name: $weight ),+ }
            }
        }

        impl RewardWeights {
            /// The weights in [`REWARD_TERMS`] order.
            pub fn as_array(&self) -> [f64; NUM_TERMS] {
                [$( self.$name ),+]
            }
        }

        /// All raw terms, in [`REWARD_TERMS`] order.
        pub fn compute(inputs: &RewardInputs) -> RewardTerms {
            [$( { let $x = inputs; $value } ),+]
        }
    };
}

/// Raw term values in [`REWARD_TERMS`] order.
pub type RewardTerms = [f64; NUM_TERMS];

/// Index of the two tracking terms (the curriculum reads their sums).
pub const TRACK_LIN: usize = Term::track_lin_vel_xy as usize;
pub const TRACK_ANG: usize = Term::track_ang_vel_z as usize;

/// `std^2` of both tracking kernels (std = sqrt(0.25)).
pub const TRACKING_STD_SQ: f64 = 0.25;
/// `feet_air_time`: air time counted against this (s).
pub const FEET_AIR_TIME_THRESHOLD: f64 = 0.5;
/// `feet_air_time` pays nothing while `|cmd_xy|` is at most this (m/s).
pub const FEET_AIR_TIME_MIN_COMMAND: f64 = 0.1;
/// `air_time_variance` clips both times at this (s).
pub const AIR_TIME_VARIANCE_CLIP: f64 = 0.5;
/// `joint_pos`: multiplier while standing still.
pub const STAND_STILL_SCALE: f64 = 5.0;
/// `joint_pos`: "standing still" means `|v_xy|` at most this (m/s).
pub const STAND_STILL_VELOCITY: f64 = 0.3;
/// Soft joint limits are this fraction of the range, about its middle.
pub const SOFT_JOINT_LIMIT_FACTOR: f64 = 0.9;

/// Everything the 16 terms read for one env after one policy step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RewardInputs {
    /// `(vx, vy, wz)` command.
    pub command: [f64; 3],
    /// Base linear velocity in the base frame.
    pub lin_vel_b: [f64; 3],
    /// Base angular velocity in the base frame.
    pub ang_vel_b: [f64; 3],
    /// Gravity direction (unit) in the base frame.
    pub gravity_b: [f64; 3],
    /// Joint positions.
    pub q: [f64; NUM_JOINTS],
    /// Default joint positions.
    pub q_default: [f64; NUM_JOINTS],
    pub qd: [f64; NUM_JOINTS],
    pub qdd: [f64; NUM_JOINTS],
    /// Applied (clipped) joint torques.
    pub tau: [f64; NUM_JOINTS],
    pub action: [f64; NUM_JOINTS],
    pub prev_action: [f64; NUM_JOINTS],
    /// Soft limits `[lo, hi]` per joint.
    pub soft_limits: [[f64; 2]; NUM_JOINTS],
    /// Feet that touched down within the last policy step.
    pub first_contact: [bool; NUM_LEGS],
    pub last_air_time: [f64; NUM_LEGS],
    pub last_contact_time: [f64; NUM_LEGS],
    /// Feet whose contact force exceeded 1 N within the sensor history.
    pub foot_contact: [bool; NUM_LEGS],
    /// World-frame horizontal speed of each foot.
    pub foot_speed_xy: [f64; NUM_LEGS],
    /// Bodies other than the feet and base touching the ground.
    pub undesired_contacts: u32,
}

fn sq(x: f64) -> f64 {
    x * x
}

fn sum_sq(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

pub fn track_lin_vel_xy(cmd: [f64; 3], lin_vel_b: [f64; 3]) -> f64 {
    (-(sq(cmd[0] - lin_vel_b[0]) + sq(cmd[1] - lin_vel_b[1])) / TRACKING_STD_SQ).exp()
}

pub fn track_ang_vel_z(cmd: [f64; 3], ang_vel_b: [f64; 3]) -> f64 {
    (-sq(cmd[2] - ang_vel_b[2]) / TRACKING_STD_SQ).exp()
}

pub fn lin_vel_z_l2(lin_vel_b: [f64; 3]) -> f64 {
    sq(lin_vel_b[2])
}

pub fn ang_vel_xy_l2(ang_vel_b: [f64; 3]) -> f64 {
    sq(ang_vel_b[0]) + sq(ang_vel_b[1])
}

pub fn action_rate_l2(action: &[f64], prev: &[f64]) -> f64 {
    action.iter().zip(prev).map(|(a, p)| sq(a - p)).sum()
}

/// Sum over joints of how far each is outside its soft limits.
pub fn joint_pos_limits(q: &[f64], soft: &[[f64; 2]]) -> f64 {
    q.iter()
        .zip(soft)
        .map(|(&q, &[lo, hi])| (lo - q).max(0.0) + (q - hi).max(0.0))
        .sum()
}

pub fn energy(qd: &[f64], tau: &[f64]) -> f64 {
    qd.iter().zip(tau).map(|(v, t)| v.abs() * t.abs()).sum()
}

pub fn flat_orientation_l2(gravity_b: [f64; 3]) -> f64 {
    sq(gravity_b[0]) + sq(gravity_b[1])
}

/// `|q - q_default|` (not squared), times [`STAND_STILL_SCALE`] when the
/// whole command is zero and the base moves at most
/// [`STAND_STILL_VELOCITY`]: standing envs are pushed back to the default
/// pose harder.
pub fn joint_position_penalty(cmd: [f64; 3], lin_vel_b: [f64; 3], q: &[f64], q0: &[f64]) -> f64 {
    let dev = q.iter().zip(q0).map(|(a, b)| sq(a - b)).sum::<f64>().sqrt();
    let cmd_norm = sum_sq(&cmd).sqrt();
    let speed = (sq(lin_vel_b[0]) + sq(lin_vel_b[1])).sqrt();
    if cmd_norm > 0.0 || speed > STAND_STILL_VELOCITY {
        dev
    } else {
        STAND_STILL_SCALE * dev
    }
}

/// Pays `last_air_time - 0.5` on each touchdown, only while the command asks
/// to move: long steps are rewarded, shuffling is penalized.
pub fn feet_air_time(cmd: [f64; 3], first_contact: &[bool], last_air_time: &[f64]) -> f64 {
    if (sq(cmd[0]) + sq(cmd[1])).sqrt() <= FEET_AIR_TIME_MIN_COMMAND {
        return 0.0;
    }
    first_contact
        .iter()
        .zip(last_air_time)
        .filter(|(c, _)| **c)
        .map(|(_, t)| t - FEET_AIR_TIME_THRESHOLD)
        .sum()
}

/// Unbiased variance (torch.var's default) of `v` clipped at `max`.
fn clipped_variance(v: &[f64], max: f64) -> f64 {
    let n = v.len() as f64;
    let mean = v.iter().map(|x| x.min(max)).sum::<f64>() / n;
    v.iter().map(|x| sq(x.min(max) - mean)).sum::<f64>() / (n - 1.0)
}

/// Variance across the feet of the last air and contact times (each
/// clipped at 0.5 s): a regular gait has all four alike.
pub fn air_time_variance(last_air_time: &[f64], last_contact_time: &[f64]) -> f64 {
    clipped_variance(last_air_time, AIR_TIME_VARIANCE_CLIP)
        + clipped_variance(last_contact_time, AIR_TIME_VARIANCE_CLIP)
}

pub fn feet_slide(contact: &[bool], foot_speed_xy: &[f64]) -> f64 {
    contact
        .iter()
        .zip(foot_speed_xy)
        .filter(|(c, _)| **c)
        .map(|(_, s)| s)
        .sum()
}

/// Soft limits from hard `[lo, hi]` ranges: the same middle, 0.9 of the width.
pub fn soft_limits(hard: &[[f64; 2]; NUM_JOINTS]) -> [[f64; 2]; NUM_JOINTS] {
    hard.map(|[lo, hi]| {
        let mid = 0.5 * (lo + hi);
        let half = 0.5 * (hi - lo) * SOFT_JOINT_LIMIT_FACTOR;
        [mid - half, mid + half]
    })
}

reward_terms! {
    /// Tracking of the commanded (vx, vy), exp(-err^2 / 0.25).
    track_lin_vel_xy: 1.5 => |x| track_lin_vel_xy(x.command, x.lin_vel_b),
    /// Tracking of the commanded yaw rate, exp(-err^2 / 0.25).
    track_ang_vel_z: 0.75 => |x| track_ang_vel_z(x.command, x.ang_vel_b),
    /// Vertical base velocity squared (Isaac Lab's `lin_vel_z_l2`).
    base_linear_velocity: -2.0 => |x| lin_vel_z_l2(x.lin_vel_b),
    /// Roll and pitch rates squared (`ang_vel_xy_l2`).
    base_angular_velocity: -0.05 => |x| ang_vel_xy_l2(x.ang_vel_b),
    /// Joint velocities squared.
    joint_vel: -0.001 => |x| sum_sq(&x.qd),
    /// Joint accelerations squared.
    joint_acc: -2.5e-7 => |x| sum_sq(&x.qdd),
    /// Applied joint torques squared.
    joint_torques: -2e-4 => |x| sum_sq(&x.tau),
    /// Change of the action since the last step, squared.
    action_rate: -0.1 => |x| action_rate_l2(&x.action, &x.prev_action),
    /// Distance outside the soft joint limits.
    dof_pos_limits: -10.0 => |x| joint_pos_limits(&x.q, &x.soft_limits),
    /// Mechanical power, sum |qd| |tau|.
    energy: -2e-5 => |x| energy(&x.qd, &x.tau),
    /// Horizontal components of gravity in the base frame, squared.
    flat_orientation_l2: -2.5 => |x| flat_orientation_l2(x.gravity_b),
    /// Distance from the default pose, five times while standing still.
    joint_pos: -0.7 => |x| joint_position_penalty(x.command, x.lin_vel_b, &x.q, &x.q_default),
    /// Air time beyond 0.5 s at each touchdown, while asked to move.
    feet_air_time: 0.1 => |x| feet_air_time(x.command, &x.first_contact, &x.last_air_time),
    /// Variance across the feet of air and contact times.
    air_time_variance: -1.0 => |x| air_time_variance(&x.last_air_time, &x.last_contact_time),
    /// Horizontal speed of the feet in contact.
    feet_slide: -0.1 => |x| feet_slide(&x.foot_contact, &x.foot_speed_xy),
    /// Bodies other than the feet and base touching the ground.
    undesired_contacts: -1.0 => |x| f64::from(x.undesired_contacts),
}
