//! One env's part of a step, run in the parallel passes: the physics pass
//! (decimation x PD + `mj_step`, contacts, rewards, terminations), the
//! reset of a finished episode, and the end of every step (command timer,
//! push, observations).

use super::observations::{base_state, write_obs};
use super::randomization::{self, uniform};
use super::{
    CONTACT_HISTORY, CommandRanges, Consts, ContactHistory, EnvScalars, EnvSlot, StepOutcome,
    Termination, commands, contacts, terminations,
};
use crate::rewards::{self, RewardInputs};
use crate::{DEFAULT_POSE, NUM_JOINTS};

/// The physics pass of one env: returns after the step's rewards and
/// termination flags are in `slot.out`.
pub(super) fn physics_step(slot: &mut EnvSlot, c: &Consts, action: &[f32]) {
    let start = std::time::Instant::now();
    let ids = &c.ids;
    let prev_action = slot.scalars.action;
    let mut act = [0.0; NUM_JOINTS];
    let mut finite = true;
    for (a, &x) in act.iter_mut().zip(action) {
        *a = f64::from(x);
        finite &= a.is_finite();
    }
    let target: [f64; NUM_JOINTS] =
        std::array::from_fn(|i| c.cfg.action_scale * act[i] + DEFAULT_POSE[i]);

    let mut history = ContactHistory::default();
    let dec = c.cfg.decimation;
    let d = &mut slot.data;
    let draw = slot.actuator;
    let pd = c.actuator.scaled(draw.kp_scale, draw.kd_scale);
    let mut bad = !finite;
    for k in 0..dec {
        if bad {
            break;
        }
        // The action latency: the first physics steps still see the
        // previous policy step's targets.
        let targets = if k < draw.latency_steps {
            &draw.prev_target
        } else {
            &target
        };
        for (i, &t) in targets.iter().enumerate() {
            let q = d.qpos()[ids.joint_qpos_adr[i]];
            let qd = d.qvel()[ids.joint_dof_adr[i]];
            let tau = pd.clip_scaled(i, pd.pd(t, q, qd), qd, draw.torque_limit_scale);
            slot.scalars.tau[i] = tau;
            d.ctrl_mut()[ids.actuators[i]] = tau;
        }
        d.step();
        if terminations::diverged(d) {
            bad = true;
            break;
        }
        let in_history = k + CONTACT_HISTORY >= dec;
        let foot_now = history.record(d, ids, &c.geom_class, in_history);
        contacts::advance_foot_timers(&mut slot.scalars, &foot_now, c.cfg.physics_dt);
    }

    slot.actuator.prev_target = target;
    let physics_done = std::time::Instant::now();
    slot.work.physics += (physics_done - start).as_secs_f64();
    slot.scalars.action = act;
    slot.elapsed += 1;
    slot.scalars.episode_steps += 1.0;
    let mut out = StepOutcome::default();
    if bad {
        out.causes.insert(Termination::Numerical);
        out.done = true;
        slot.out = out;
        return;
    }

    let d = &slot.data;
    let b = base_state(d, ids);
    let mut x = RewardInputs {
        command: slot.scalars.command,
        lin_vel_b: b.lin_vel_b,
        ang_vel_b: b.ang_vel_b,
        gravity_b: b.gravity_b,
        q_default: DEFAULT_POSE,
        tau: slot.scalars.tau,
        action: act,
        prev_action,
        soft_limits: c.soft_limits,
        last_air_time: slot.scalars.last_air,
        last_contact_time: slot.scalars.last_contact,
        ..Default::default()
    };
    let (qp, qv, qa) = (d.qpos(), d.qvel(), d.qacc());
    for i in 0..NUM_JOINTS {
        x.q[i] = qp[ids.joint_qpos_adr[i]];
        x.qd[i] = qv[ids.joint_dof_adr[i]];
        x.qdd[i] = qa[ids.joint_dof_adr[i]];
    }
    history.reward_inputs(&mut x, d, ids, &slot.scalars.cur_contact, c.step_dt);

    let terms = rewards::compute(&x);
    let mut reward = 0.0;
    for ((sum, term), w) in slot
        .scalars
        .episode_sums
        .iter_mut()
        .zip(terms)
        .zip(c.weights)
    {
        let r = term * w * c.step_dt;
        *sum += r;
        reward += r;
    }
    out.reward = reward;

    commands::add_tracking_errors(&mut slot.scalars, &b);

    out.causes = terminations::step_causes(
        slot.elapsed >= c.max_episode_steps,
        history.base_force,
        b.gravity_b,
    );
    out.done = out.causes.any();
    slot.out = out;
    slot.work.rewards += physics_done.elapsed().as_secs_f64();
}

/// Starts a new episode in `slot`: pose, joint velocities, commands, timers.
pub(super) fn reset_slot(slot: &mut EnvSlot, c: &Consts, ranges: &CommandRanges) {
    let r = &c.cfg.randomization;
    let ids = &c.ids;
    let d = &mut slot.data;
    d.reset();
    d.qpos_mut().copy_from_slice(&c.home_qpos);
    let (dx, dy, yaw) = randomization::reset_pose_offsets(&mut slot.rng, r);
    let a = ids.root_qpos_adr;
    let qp = d.qpos_mut();
    // The terrain crate puts a tile's origin at the highest sample within
    // 1 m of its centre, and the offsets stay within 0.5 m, so no foot
    // starts inside the ground.
    qp[a] += slot.origin[0] + dx;
    qp[a + 1] += slot.origin[1] + dy;
    qp[a + 2] += slot.origin[2];
    let (s, co) = (0.5 * yaw).sin_cos();
    qp[a + 3..a + 7].copy_from_slice(&[co, 0.0, 0.0, s]);
    randomization::reset_joint_velocities(d, ids, &mut slot.rng, r);
    d.forward();

    // Keep the finished periods' metrics for the serial pass.
    let (ex, ey, en) = (
        slot.scalars.error_xy_done,
        slot.scalars.error_yaw_done,
        slot.scalars.error_periods_done,
    );
    let error_xy_sum = slot.scalars.error_xy_sum;
    let error_yaw_sum = slot.scalars.error_yaw_sum;
    let error_steps = slot.scalars.error_steps;
    slot.scalars = EnvScalars {
        error_xy_done: ex,
        error_yaw_done: ey,
        error_periods_done: en,
        error_xy_sum,
        error_yaw_sum,
        error_steps,
        ..Default::default()
    };
    slot.elapsed = 0;
    commands::resample_command(slot, c, ranges);
    // That flush closed the previous episode's last period.
    slot.scalars.episode_error_xy = 0.0;
    slot.scalars.episode_error_yaw = 0.0;
    slot.scalars.episode_periods = 0.0;
    slot.scalars.push_time_left = uniform(&mut slot.rng, r.push_interval_s);
    // Last, so that with these parts off the stream is as it always was.
    slot.actuator = randomization::draw_actuator(&mut slot.rng, r, c.cfg.physics_dt);
}

/// Command timers, pushes and observations: the end of every env's step.
pub(super) fn finish_step(
    slot: &mut EnvSlot,
    c: &Consts,
    ranges: &CommandRanges,
    obs: &mut [f32],
    critic: &mut [f32],
) {
    commands::count_down_command(slot, c, ranges);
    randomization::count_down_push(slot, c);
    write_obs(slot, c, obs, critic);
}
