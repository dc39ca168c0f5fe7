//! Velocity commands (docs/task.md, Commands): their ranges and the
//! command curriculum that widens them, resampling, and the tracking-error
//! metrics of each command period.

use rand::Rng;

use super::observations::BaseState;
use super::randomization::uniform;
use super::{Consts, EnvScalars, EnvSlot, Go2VecEnv};
use crate::config::{CommandConfig, CurriculumRule, MissedCheck, Range, RewardWeights};

/// Current command ranges (the curriculum's state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandRanges {
    pub lin_vel_x: Range,
    pub ang_vel_z: Range,
}

impl CommandRanges {
    /// The ranges a run starts from.
    pub fn initial(cc: &CommandConfig) -> Self {
        Self {
            lin_vel_x: cc.lin_vel_x_init,
            ang_vel_z: cc.ang_vel_z_init,
        }
    }
}

/// One promotion: both ends move out by `step`, clamped to `limit`.
pub fn widen(range: Range, limit: Range, step: f64) -> Range {
    [
        (range[0] - step).max(limit[0]),
        (range[1] + step).min(limit[1]),
    ]
}

/// One promotion of the ForwardYaw rule: vx's upper end moves up by the
/// step (clamped to its limit), and the yaw range becomes +/- the new vx
/// upper end, clamped to the yaw limit.
pub fn forward_yaw_promotion(r: CommandRanges, cc: &CommandConfig) -> CommandRanges {
    let upper = (r.lin_vel_x[1] + cc.curriculum_step).min(cc.lin_vel_x_limit[1]);
    CommandRanges {
        lin_vel_x: [r.lin_vel_x[0], upper],
        ang_vel_z: [
            (-upper).max(cc.ang_vel_z_limit[0]),
            upper.min(cc.ang_vel_z_limit[1]),
        ],
    }
}

/// The command curriculum's check: `ranges` after the episodes whose mean
/// tracking terms (per `episode_length_s`) are `lin` and `ang`.
fn promote(
    ranges: CommandRanges,
    cc: &CommandConfig,
    w: &RewardWeights,
    lin: f64,
    ang: f64,
) -> CommandRanges {
    let mut ranges = ranges;
    let lin_passed = lin > cc.promotion_threshold * w.track_lin_vel_xy;
    match cc.curriculum_rule {
        CurriculumRule::PerTerm => {
            if lin_passed {
                ranges.lin_vel_x = widen(ranges.lin_vel_x, cc.lin_vel_x_limit, cc.curriculum_step);
            }
            if ang > cc.promotion_threshold * w.track_ang_vel_z {
                ranges.ang_vel_z = widen(ranges.ang_vel_z, cc.ang_vel_z_limit, cc.curriculum_step);
            }
        }
        CurriculumRule::ForwardYaw => {
            if lin_passed {
                ranges = forward_yaw_promotion(ranges, cc);
            }
        }
    }
    ranges
}

impl Go2VecEnv {
    pub fn command_ranges(&self) -> CommandRanges {
        self.ranges
    }

    pub fn set_command_ranges(&mut self, r: CommandRanges) {
        self.ranges = r;
    }

    /// Counts one batch step; every `curriculum_interval_steps` a check of
    /// the command curriculum falls due.
    pub(super) fn count_curriculum_step(&mut self) {
        self.common_step += 1;
        let cc = &self.consts.cfg.commands;
        if cc.curriculum
            && self
                .common_step
                .is_multiple_of(cc.curriculum_interval_steps as u64)
        {
            self.curriculum_pending = true;
        }
    }

    /// Runs a due check on the `done` episodes that ended this step, whose
    /// tracking terms sum to `lin` and `ang`; with `missed_check = "skip"`
    /// a check that found no episode is dropped.
    /// In a data-parallel run the check reads every rank's episodes: the
    /// due flag follows the batch step counter, the same on every rank, so
    /// every rank joins the same reductions.
    pub(super) fn check_command_curriculum(&mut self, done: u64, lin: f64, ang: f64) {
        let (mut done, mut lin, mut ang) = (done, lin, ang);
        if self.curriculum_pending && self.comm.size() > 1 {
            let mut v = [done as f64, lin, ang];
            self.comm.sum_f64(&mut v);
            (done, lin, ang) = (v[0] as u64, v[1], v[2]);
        }
        let cc = &self.consts.cfg.commands;
        if self.curriculum_pending && done > 0 {
            self.curriculum_pending = false;
            let (lin, ang) = (lin / done as f64, ang / done as f64);
            self.ranges = promote(self.ranges, cc, &self.consts.cfg.rewards, lin, ang);
        }
        if cc.missed_check == MissedCheck::Skip {
            self.curriculum_pending = false;
        }
    }
}

/// Adds one policy step's tracking errors (base state `b`) to the running
/// command period.
pub(super) fn add_tracking_errors(s: &mut EnvScalars, b: &BaseState) {
    let cmd = s.command;
    s.error_xy_sum +=
        ((cmd[0] - b.lin_vel_b[0]).powi(2) + (cmd[1] - b.lin_vel_b[1]).powi(2)).sqrt();
    s.error_yaw_sum += (cmd[2] - b.ang_vel_b[2]).abs();
    s.error_steps += 1.0;
}

/// Closes the running command period: its mean errors join the finished
/// periods of the batch logs and of the episode.
fn flush_command_period(s: &mut EnvScalars) {
    if s.error_steps > 0.0 {
        let (xy, yaw) = (
            s.error_xy_sum / s.error_steps,
            s.error_yaw_sum / s.error_steps,
        );
        s.error_xy_done += xy;
        s.error_yaw_done += yaw;
        s.error_periods_done += 1.0;
        s.episode_error_xy += xy;
        s.episode_error_yaw += yaw;
        s.episode_periods += 1.0;
    }
    s.error_xy_sum = 0.0;
    s.error_yaw_sum = 0.0;
    s.error_steps = 0.0;
}

/// Draws env `slot`'s next command from `ranges` (zero for a standing env)
/// and restarts its resampling timer.
pub(super) fn resample_command(slot: &mut EnvSlot, c: &Consts, ranges: &CommandRanges) {
    flush_command_period(&mut slot.scalars);
    let vx = uniform(&mut slot.rng, ranges.lin_vel_x);
    let wz = uniform(&mut slot.rng, ranges.ang_vel_z);
    slot.standing = slot.rng.random::<f64>() < c.cfg.commands.standing_fraction;
    slot.scalars.command = if slot.standing {
        [0.0; 3]
    } else {
        [vx, 0.0, wz]
    };
    slot.scalars.command_time_left = c.cfg.commands.resampling_time_s;
}

/// Advances the resampling timer by one policy step; resamples when it runs out.
pub(super) fn count_down_command(slot: &mut EnvSlot, c: &Consts, ranges: &CommandRanges) {
    slot.scalars.command_time_left -= c.step_dt;
    if slot.scalars.command_time_left <= 0.0 {
        resample_command(slot, c, ranges);
    }
}
