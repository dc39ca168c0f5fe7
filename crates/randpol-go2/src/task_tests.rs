//! Tests of the task: config, reward terms, observations, terminations,
//! curriculum, randomization, robustness, determinism and resume.

use std::f64::consts::PI;

use randpol_core::env::{EpisodeExtras, VecEnv};

use crate::config::{
    CommandConfig, CurriculumRule, Go2TaskConfig, MissedCheck, RandomizationConfig, TaskVariant,
};
use crate::env::*;
use crate::rewards::{self, RewardInputs};
use crate::{DEFAULT_POSE, NUM_JOINTS, NUM_LEGS};

const DT: f64 = 0.02;

pub(crate) fn quiet(num_envs: usize) -> Go2TaskConfig {
    Go2TaskConfig {
        num_envs,
        threads: 1,
        observation_noise: false,
        randomization: RandomizationConfig::none(),
        ..Default::default()
    }
}

fn zeros(n: usize) -> Vec<f32> {
    vec![0.0; n * ACTION_DIM]
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

// ---------------------------------------------------------------- config

#[test]
fn config_defaults_are_the_spec_values_and_valid() {
    let c = Go2TaskConfig::default();
    c.validate().unwrap();
    assert_eq!(c.num_envs, 4096);
    assert_eq!((c.episode_length_s, c.decimation), (20.0, 4));
    assert_eq!((c.action_scale, c.kp, c.kd), (0.25, 25.0, 0.5));
    assert_eq!(c.commands.lin_vel_x_init, [0.0, 0.2]);
    assert_eq!(c.commands.ang_vel_z_limit, [-1.0, 1.0]);
    assert_eq!(c.rewards.track_lin_vel_xy, 1.5);
    assert_eq!(c.rewards.joint_acc, -2.5e-7);
    assert_eq!(c.randomization.friction_range, [0.3, 1.2]);
    assert_eq!(c.randomization.model_buckets, 64);

    let text = serde_json::to_string(&c).unwrap();
    let back: Go2TaskConfig = serde_json::from_str(&text).unwrap();
    assert_eq!(back, c);
    let partial: Go2TaskConfig =
        serde_json::from_str(r#"{"num_envs": 8, "commands": {"standing_fraction": 0.2}}"#).unwrap();
    assert_eq!(partial.num_envs, 8);
    assert_eq!(partial.commands.standing_fraction, 0.2);
    assert_eq!(partial.commands.resampling_time_s, 10.0);
}

#[test]
fn a_finer_physics_step_reaches_the_model_and_keeps_the_policy_step() {
    let c = Go2TaskConfig {
        num_envs: 2,
        threads: 1,
        physics_dt: 0.002,
        decimation: 10,
        ..Default::default()
    };
    assert_eq!(c.step_dt(), 0.02);
    let env = Go2VecEnv::new(&c).unwrap();
    assert_eq!(env.data(0).model().opt().timestep, 0.002);
    assert_eq!(env.step_dt(), 0.02);
    assert_eq!(env.spec().max_episode_steps, 1000);
    for bad in [0.0, -0.001, 0.02, f64::NAN] {
        let e = Go2TaskConfig {
            physics_dt: bad,
            ..c.clone()
        }
        .validate()
        .unwrap_err();
        assert!(e.contains("physics_dt"), "{e}");
    }
}

#[test]
fn config_errors_name_the_key() {
    let err = serde_json::from_str::<Go2TaskConfig>(r#"{"rewards": {"track_lin": 1}}"#)
        .unwrap_err()
        .to_string();
    assert!(err.contains("track_lin"), "{err}");

    let mut c = Go2TaskConfig::default();
    c.randomization.friction_range = [1.0, 0.5];
    let err = c.validate().unwrap_err();
    assert!(err.contains("randomization.friction_range"), "{err}");

    let mut c = Go2TaskConfig::default();
    c.rewards.energy = f64::NAN;
    assert!(c.validate().unwrap_err().contains("rewards.energy"));

    let mut c = Go2TaskConfig::default();
    c.commands.lin_vel_x_init = [0.0, 2.0];
    assert!(
        c.validate()
            .unwrap_err()
            .contains("commands.lin_vel_x_init")
    );

    let mut c = Go2TaskConfig {
        variant: TaskVariant::Rough,
        num_envs: 1,
        ..Default::default()
    };
    c.terrain.num_rows = 0;
    let err = c.validate().unwrap_err();
    assert!(err.contains("terrain.num_rows"), "{err}");
    let err = Go2VecEnv::new(&c).err().unwrap();
    assert!(err.contains("terrain.num_rows"), "{err}");
}

// ---------------------------------------------------------------- rewards

fn standing_inputs() -> RewardInputs {
    RewardInputs {
        gravity_b: [0.0, 0.0, -1.0],
        q: DEFAULT_POSE,
        q_default: DEFAULT_POSE,
        soft_limits: [[-10.0, 10.0]; NUM_JOINTS],
        ..Default::default()
    }
}

/// The one declaration in `rewards.rs` links name, config key, weight and
/// term: the TOML keys are the log names in order, and each weight sits at
/// its term's index (the 16 values of Unitree RL Lab's table, by hand).
#[test]
fn each_reward_term_is_declared_once_with_its_weight() {
    use rewards::{REWARD_TERMS, Term};
    let w = crate::config::RewardWeights::default();
    let toml = toml::to_string(&w).unwrap();
    let keys: Vec<&str> = toml
        .lines()
        .map(|l| l.split(" = ").next().unwrap())
        .collect();
    assert_eq!(keys, REWARD_TERMS);
    let expected = [
        1.5, 0.75, -2.0, -0.05, -0.001, -2.5e-7, -2e-4, -0.1, -10.0, -2e-5, -2.5, -0.7, 0.1, -1.0,
        -0.1, -1.0,
    ];
    assert_eq!(w.as_array(), expected);
    assert_eq!(w.as_array()[Term::feet_slide as usize], w.feet_slide);
    assert_eq!(REWARD_TERMS[Term::joint_pos as usize], "joint_pos");
    let e = toml::from_str::<crate::config::RewardWeights>("joint_poss = 1.0")
        .unwrap_err()
        .to_string();
    assert!(e.contains("joint_poss"), "{e}");
}

#[test]
fn perfect_tracking_pays_the_full_weight() {
    let w = crate::config::RewardWeights::default();
    let mut x = standing_inputs();
    x.command = [0.7, 0.0, -0.4];
    x.lin_vel_b = [0.7, 0.0, 0.0];
    x.ang_vel_b = [0.0, 0.0, -0.4];
    let t = rewards::compute(&x);
    assert_eq!(t[rewards::TRACK_LIN], 1.0);
    assert_eq!(t[rewards::TRACK_ANG], 1.0);
    assert!(close(t[0] * w.track_lin_vel_xy * DT, 0.03, 1e-15));
    assert!(close(t[1] * w.track_ang_vel_z * DT, 0.015, 1e-15));
    // Every penalty is zero on this state.
    for (k, v) in t.iter().enumerate().skip(2) {
        assert_eq!(*v, 0.0, "{}", rewards::REWARD_TERMS[k]);
    }
    // An error of 0.5 m/s in x: exp(-0.25 / 0.25).
    x.lin_vel_b = [0.2, 0.0, 0.0];
    assert!(close(rewards::compute(&x)[0], (-1.0f64).exp(), 1e-15));
    x.ang_vel_b = [0.0, 0.0, 0.1];
    assert!(close(rewards::compute(&x)[1], (-1.0f64).exp(), 1e-15));
}

#[test]
fn every_penalty_on_a_constructed_state() {
    let mut x = standing_inputs();
    x.command = [0.5, 0.0, 0.0];
    x.lin_vel_b = [0.5, 0.0, 0.3];
    x.ang_vel_b = [0.1, -0.2, 0.0];
    x.gravity_b = [0.1, 0.2, -0.97];
    x.qd = [1.0; NUM_JOINTS];
    x.qd[0] = -2.0;
    x.qdd = [10.0; NUM_JOINTS];
    x.tau = [2.0; NUM_JOINTS];
    x.action = [0.5; NUM_JOINTS];
    x.prev_action = [0.25; NUM_JOINTS];
    // A known joint-position error: 0.3 on one joint, 0.4 on another.
    x.q[3] += 0.3;
    x.q[9] -= 0.4;
    // Joint 0 is 0.05 above its soft limit, joint 1 0.1 below.
    x.soft_limits[0] = [-1.0, x.q[0] - 0.05];
    x.soft_limits[1] = [x.q[1] + 0.1, 1.0];
    x.first_contact = [true, false, true, false];
    x.last_air_time = [0.7, 0.1, 0.3, 0.4];
    x.last_contact_time = [0.2, 0.2, 0.6, 0.2];
    x.foot_contact = [true, true, false, false];
    x.foot_speed_xy = [0.1, 0.2, 5.0, 5.0];
    x.undesired_contacts = 3;

    let t = rewards::compute(&x);
    let want = [
        1.0,
        1.0,
        0.09,
        0.05,
        4.0 + 11.0,
        12.0 * 100.0,
        12.0 * 4.0,
        12.0 * 0.0625,
        0.15,
        2.0 * 2.0 + 11.0 * 2.0,
        0.05,
        0.5,
        (0.7 - 0.5) + (0.3 - 0.5),
        {
            // Clipped at 0.5: air [0.5, 0.1, 0.3, 0.4], contact [0.2, 0.2, 0.5, 0.2].
            let var = |v: [f64; 4]| {
                let m = v.iter().sum::<f64>() / 4.0;
                v.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / 3.0
            };
            var([0.5, 0.1, 0.3, 0.4]) + var([0.2, 0.2, 0.5, 0.2])
        },
        0.3,
        3.0,
    ];
    for k in 0..rewards::NUM_TERMS {
        assert!(
            close(t[k], want[k], 1e-12),
            "{}: {} vs {}",
            rewards::REWARD_TERMS[k],
            t[k],
            want[k]
        );
    }
    // The joint-position penalty in reward units: -0.7 * 0.5 * 0.02.
    let w = crate::config::RewardWeights::default();
    assert!(close(t[11] * w.joint_pos * DT, -0.007, 1e-15));

    // Standing still (zero command, slow base) multiplies it by 5.
    x.command = [0.0; 3];
    x.lin_vel_b = [0.2, 0.1, 0.0];
    assert!(close(rewards::compute(&x)[11], 2.5, 1e-12));
    // ...and feet_air_time pays nothing without a moving command.
    assert_eq!(rewards::compute(&x)[12], 0.0);
    x.lin_vel_b = [0.4, 0.0, 0.0];
    assert!(close(rewards::compute(&x)[11], 0.5, 1e-12));
}

#[test]
fn soft_limits_are_ninety_percent_about_the_middle() {
    let mut hard = [[-1.0, 1.0]; NUM_JOINTS];
    hard[4] = [-0.5, 4.5];
    let s = rewards::soft_limits(&hard);
    assert!(close(s[0][0], -0.9, 1e-12) && close(s[0][1], 0.9, 1e-12));
    assert!(close(s[4][0], -0.25, 1e-12) && close(s[4][1], 4.25, 1e-12));
}

#[test]
fn torque_speed_curve_and_restitution_mapping() {
    assert_eq!(torque_speed_limit(5.0, 1.0), 20.2);
    assert_eq!(torque_speed_limit(-5.0, 1.0), 23.4);
    assert!(close(torque_speed_limit(5.0, 21.75), 10.1, 1e-12));
    assert_eq!(torque_speed_limit(5.0, 31.0), 0.0);

    assert_eq!(restitution_to_dampratio(0.0), 1.0);
    let z = restitution_to_dampratio(0.15);
    assert!(close(z, 0.5169, 1e-3), "{z}");
    // The inverse formula gives e back.
    let e = (-PI * z / (1.0 - z * z).sqrt()).exp();
    assert!(close(e, 0.15, 1e-12));
    assert!(restitution_to_dampratio(0.05) > z);
}

// ---------------------------------------------------------------- observations

#[test]
fn observations_on_a_hand_built_state() {
    let mut env = Go2VecEnv::new(&quiet(2)).unwrap();
    assert_eq!(env.spec().obs_dim, 45);
    assert_eq!(env.spec().critic_obs_dim, 60);
    assert_eq!(env.buffers().obs.len(), 2 * 45);
    assert_eq!(env.buffers().critic_obs.len(), 2 * 60);

    let ids = env.ids().clone();
    // Base yawed +90 degrees: world +x velocity is base -y.
    let yaw = PI / 2.0;
    {
        let d = env.data_mut(1);
        let qp = d.qpos_mut();
        qp[3..7].copy_from_slice(&[(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()]);
        for i in 0..NUM_JOINTS {
            qp[ids.joint_qpos_adr[i]] = DEFAULT_POSE[i] + 0.01 * i as f64;
        }
        let qv = d.qvel_mut();
        qv[0..6].copy_from_slice(&[1.0, 0.0, 0.5, 0.3, -0.2, 0.7]);
        for i in 0..NUM_JOINTS {
            qv[ids.joint_dof_adr[i]] = 2.0 - 0.5 * i as f64;
        }
    }
    env.set_command(1, [0.4, 0.0, -0.3]);
    let a: [f64; NUM_JOINTS] = std::array::from_fn(|i| 0.1 * i as f64 - 0.5);
    env.set_last_action(1, a);
    env.set_applied_torques(1, [10.0; NUM_JOINTS]);
    env.refresh_observations();

    let o = &env.buffers().obs[45..90];
    let c = &env.buffers().critic_obs[60..120];
    let f = |x: f64| x as f32;
    assert_eq!(&o[0..3], &[f(0.3 * 0.2), f(-0.2 * 0.2), f(0.7 * 0.2)]);
    for k in 0..3 {
        assert!((o[OBS_GRAVITY + k] - [0.0, 0.0, -1.0][k]).abs() < 1e-6);
    }
    assert_eq!(&o[6..9], &[0.4f32, 0.0, -0.3]);
    for i in 0..NUM_JOINTS {
        assert!((o[OBS_JOINT_POS + i] - f(0.01 * i as f64)).abs() < 1e-6);
        assert_eq!(o[OBS_JOINT_VEL + i], f((2.0 - 0.5 * i as f64) * 0.05));
        assert_eq!(o[OBS_LAST_ACTION + i], f(a[i]));
        assert_eq!(c[CRITIC_TORQUE + i], f(10.0 * 0.01));
        assert_eq!(c[CRITIC_LAST_ACTION + i], f(a[i]));
    }
    // Critic: base-frame linear velocity, then the noise-free policy terms.
    assert!((c[0] - 0.0).abs() < 1e-6 && (c[1] + 1.0).abs() < 1e-6 && (c[2] - 0.5).abs() < 1e-6);
    assert_eq!(&c[CRITIC_ANG_VEL..CRITIC_ANG_VEL + 3], &o[0..3]);
    assert_eq!(&c[CRITIC_GRAVITY..CRITIC_COMMAND + 3], &o[3..9]);
    assert_eq!(&c[CRITIC_JOINT_POS..CRITIC_JOINT_VEL + 12], &o[9..33]);

    // Clip at 100 before the scale.
    env.data_mut(1).qvel_mut()[ids.joint_dof_adr[0]] = 1e4;
    env.refresh_observations();
    assert_eq!(env.buffers().obs[45 + OBS_JOINT_VEL], 5.0);
}

#[test]
fn observation_noise_has_the_spec_widths() {
    let mut cfg = quiet(64);
    cfg.observation_noise = true;
    let env = Go2VecEnv::new(&cfg).unwrap();
    let n = 64;
    let obs = &env.buffers().obs;
    let critic = &env.buffers().critic_obs;
    let mut max = [0.0f64; 4];
    for e in 0..n {
        let o = &obs[e * 45..(e + 1) * 45];
        let c = &critic[e * 60..(e + 1) * 60];
        for k in 0..3 {
            max[0] = max[0].max(f64::from((o[k] - c[CRITIC_ANG_VEL + k]).abs()));
            max[1] = max[1].max(f64::from((o[3 + k] - c[CRITIC_GRAVITY + k]).abs()));
        }
        for i in 0..12 {
            max[2] = max[2].max(f64::from((o[9 + i] - c[12 + i]).abs()));
            max[3] = max[3].max(f64::from((o[21 + i] - c[24 + i]).abs()));
        }
        assert_eq!(&o[6..9], &c[9..12], "no noise on commands");
    }
    // Noise before scaling: +/-0.2 rad/s shows as +/-0.04, +/-1.5 as +/-0.075.
    let want = [0.2 * 0.2, 0.05, 0.01, 1.5 * 0.05];
    for k in 0..4 {
        assert!(max[k] <= want[k] * 1.0001, "{k}: {} > {}", max[k], want[k]);
        assert!(max[k] > want[k] * 0.9, "{k}: {} only", max[k]);
    }
}

// ---------------------------------------------------------------- episodes

#[test]
fn stands_five_seconds_under_zero_actions() {
    let mut cfg = Go2TaskConfig {
        num_envs: 8,
        threads: 2,
        ..Default::default()
    };
    cfg.randomization.push = false;
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    env.reset(3, false);
    let a = zeros(8);
    for step in 0..250 {
        env.step(&a);
        let b = env.buffers();
        assert!(
            b.terminated.iter().chain(&b.truncated).all(|&x| x == 0),
            "an episode ended at step {step}"
        );
        assert!(b.obs.iter().all(|x| x.is_finite()));
    }
    for i in 0..8 {
        let h = env.data(i).qpos()[2];
        assert!((0.25..=0.32).contains(&h), "env {i} base height {h}");
        assert_eq!(env.episode_step(i), 250);
    }
}

#[test]
fn time_out_truncates_and_logs() {
    let mut cfg = quiet(3);
    cfg.episode_length_s = 0.1;
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    assert_eq!(env.spec().max_episode_steps, 5);
    let a = zeros(3);
    for _ in 0..4 {
        env.step(&a);
        assert_eq!(env.buffers().truncated, [0, 0, 0]);
    }
    env.step(&a);
    assert_eq!(env.buffers().truncated, [1, 1, 1]);
    assert_eq!(env.buffers().terminated, [0, 0, 0]);
    assert_eq!(env.episode_step(0), 0);
    let mut x = EpisodeExtras::default();
    env.drain_extras(&mut x);
    assert_eq!(x.mean("Episode_Termination/time_out"), Some(1.0));
    assert_eq!(x.mean("Episode_Termination/base_contact"), Some(0.0));
    // Episode sums are divided by the episode length in seconds: standing
    // with small commands tracks at nearly the full 1.5 per second, scaled by
    // the 0.1 s of the episode over its 0.1 s length.
    let lin = x.mean("Episode_Reward/track_lin_vel_xy").unwrap();
    assert!(lin > 1.0 && lin <= 1.5, "{lin}");
    assert!(x.mean("Metrics/error_vel_xy").is_some());
}

#[test]
fn tilt_terminates() {
    let mut env = Go2VecEnv::new(&quiet(2)).unwrap();
    let roll: f64 = 1.0;
    env.data_mut(0).qpos_mut()[3..7].copy_from_slice(&[
        (roll / 2.0).cos(),
        (roll / 2.0).sin(),
        0.0,
        0.0,
    ]);
    env.data_mut(0).qpos_mut()[2] = 0.5;
    env.step(&zeros(2));
    assert_eq!(env.buffers().terminated, [1, 0]);
    let mut x = EpisodeExtras::default();
    env.drain_extras(&mut x);
    assert_eq!(x.mean("Episode_Termination/bad_orientation"), Some(1.0));
    assert_eq!(x.mean("Episode_Termination/base_contact"), Some(0.0));
    // The env restarted level.
    let g = &env.buffers().obs[OBS_GRAVITY..OBS_GRAVITY + 3];
    assert!((g[2] + 1.0).abs() < 1e-3, "{g:?}");
}

#[test]
fn base_contact_terminates() {
    let mut env = Go2VecEnv::new(&quiet(2)).unwrap();
    let ids = env.ids().clone();
    // Level, legs folded up over the back, the head sphere 2 mm into the
    // floor: a head (base) contact without any tilt.
    let d = env.data_mut(1);
    d.qpos_mut()[2] = 0.105;
    for i in 0..NUM_JOINTS {
        let q = [
            0.0, 0.0, 0.0, 0.0, 3.0, 3.0, 3.0, 3.0, -0.9, -0.9, -0.9, -0.9,
        ][i];
        d.qpos_mut()[ids.joint_qpos_adr[i]] = q;
    }
    env.step(&zeros(2));
    assert_eq!(env.buffers().terminated, [0, 1]);
    let mut x = EpisodeExtras::default();
    env.drain_extras(&mut x);
    assert_eq!(x.mean("Episode_Termination/base_contact"), Some(1.0));
    assert_eq!(x.mean("Episode_Termination/bad_orientation"), Some(0.0));

    // The trunk alone (head lifted by a nose-up pitch) ends it as well. The
    // motors are off so the folded legs' swing cannot lift the trunk.
    let mut cfg = quiet(1);
    cfg.kp = 0.0;
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    let pitch: f64 = -0.3;
    let d = env.data_mut(0);
    d.qpos_mut()[2] = 0.11;
    d.qpos_mut()[3..7].copy_from_slice(&[(pitch / 2.0).cos(), 0.0, (pitch / 2.0).sin(), 0.0]);
    for i in 0..NUM_JOINTS {
        let q = [
            0.0, 0.0, 0.0, 0.0, 3.0, 3.0, 3.0, 3.0, -0.9, -0.9, -0.9, -0.9,
        ][i];
        d.qpos_mut()[ids.joint_qpos_adr[i]] = q;
    }
    d.forward();
    let touching: Vec<usize> = d.contact().iter().map(|c| c.geom2 as usize).collect();
    assert!(touching.contains(&ids.trunk_geom), "{touching:?}");
    assert!(!touching.contains(&ids.head_geoms[1]), "{touching:?}");
    env.step(&zeros(1));
    assert_eq!(env.buffers().terminated, [1]);
}

#[test]
fn nan_in_one_env_resets_that_env_only() {
    let cfg = Go2TaskConfig {
        num_envs: 4,
        threads: 2,
        ..Default::default()
    };
    let mut clean = Go2VecEnv::new(&cfg).unwrap();
    let mut hit = Go2VecEnv::new(&cfg).unwrap();
    clean.reset(5, false);
    hit.reset(5, false);
    let a = vec![0.3f32; 4 * 12];
    for _ in 0..3 {
        clean.step(&a);
        hit.step(&a);
    }
    hit.data_mut(2).qvel_mut()[7] = f64::NAN;
    let warnings = crate::model::mujoco_warning_count();
    clean.step(&a);
    hit.step(&a);
    // MuJoCo's warning reached our handler (not its stdout/log-file default).
    assert!(crate::model::mujoco_warning_count() > warnings);
    let (bc, bh) = (clean.buffers(), hit.buffers());
    assert_eq!(bh.terminated, [0, 0, 1, 0]);
    assert_eq!(bh.rewards[2], 0.0);
    assert!(bh.obs.iter().chain(&bh.critic_obs).all(|x| x.is_finite()));
    assert_eq!(hit.episode_step(2), 0, "env 2 started over");
    for e in [0, 1, 3] {
        assert_eq!(bc.obs[e * 45..(e + 1) * 45], bh.obs[e * 45..(e + 1) * 45]);
        assert_eq!(bc.rewards[e], bh.rewards[e]);
    }
    let mut x = EpisodeExtras::default();
    hit.drain_extras(&mut x);
    assert_eq!(x.mean("Episode_Termination/numerical"), Some(1.0));
    // It keeps going.
    for _ in 0..10 {
        hit.step(&a);
        assert!(hit.buffers().obs.iter().all(|x| x.is_finite()));
    }

    // A NaN action is caught the same way.
    let mut bad = a.clone();
    bad[12] = f32::NAN;
    hit.step(&bad);
    assert_eq!(hit.buffers().terminated[1], 1);
    assert_eq!(hit.buffers().rewards[1], 0.0);
    assert!(hit.buffers().obs.iter().all(|x| x.is_finite()));
}

// ---------------------------------------------------------------- commands

#[test]
fn widen_promotes_and_stops_at_the_limits() {
    let mut r = [0.0, 0.2];
    for _ in 0..20 {
        r = widen(r, [0.0, 1.0], 0.1);
    }
    assert_eq!(r, [0.0, 1.0]);
    let r = widen([-0.2, 0.2], [-1.0, 1.0], 0.1);
    assert!(close(r[0], -0.3, 1e-12) && close(r[1], 0.3, 1e-12));
}

#[test]
fn command_curriculum_promotes_to_its_limits_and_stops() {
    // Standing envs only: a standing robot tracks a zero command perfectly,
    // so every check promotes until the limits hold the ranges.
    let mut cfg = quiet(2);
    cfg.episode_length_s = 0.2;
    cfg.commands.standing_fraction = 1.0;
    cfg.commands.curriculum_interval_steps = 10;
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    let a = zeros(2);
    let mut seen = Vec::new();
    for _ in 0..12 {
        for _ in 0..10 {
            env.step(&a);
        }
        seen.push(env.command_ranges().lin_vel_x[1]);
    }
    let r = env.command_ranges();
    assert_eq!(r.lin_vel_x, [0.0, 1.0]);
    assert_eq!(r.ang_vel_z, [-1.0, 1.0]);
    assert!(close(seen[0], 0.3, 1e-9), "{seen:?}");
    assert!(close(seen[1], 0.4, 1e-9), "{seen:?}");
    let mut x = EpisodeExtras::default();
    env.drain_extras(&mut x);
    assert_eq!(x.mean("Curriculum/lin_vel_x_max"), Some(1.0));
    assert_eq!(x.mean("Curriculum/ang_vel_z_max"), Some(1.0));

    // Poor tracking (a command the standing robot ignores) promotes nothing.
    let mut cfg = quiet(2);
    cfg.episode_length_s = 0.2;
    cfg.commands.standing_fraction = 0.0;
    cfg.commands.lin_vel_x_init = [0.9, 1.0];
    cfg.commands.ang_vel_z_init = [0.9, 1.0];
    cfg.commands.curriculum_interval_steps = 10;
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    for _ in 0..30 {
        env.step(&a);
    }
    assert_eq!(env.command_ranges().lin_vel_x, [0.9, 1.0]);
    assert_eq!(env.command_ranges().ang_vel_z, [0.9, 1.0]);
}

/// The ForwardYaw rule: +0.2 on vx's upper end, yaw tied to it; four
/// promotions from [0, 0.2] / [-0.2, 0.2] reach [0, 1] / [-1, 1].
#[test]
fn forward_yaw_promotion_ties_yaw_to_the_forward_range() {
    let cc = CommandConfig {
        curriculum_rule: CurriculumRule::ForwardYaw,
        curriculum_step: 0.2,
        ..Default::default()
    };
    let mut r = CommandRanges {
        lin_vel_x: cc.lin_vel_x_init,
        ang_vel_z: cc.ang_vel_z_init,
    };
    let mut uppers = Vec::new();
    for _ in 0..6 {
        r = forward_yaw_promotion(r, &cc);
        uppers.push(r.lin_vel_x[1]);
        assert_eq!(r.lin_vel_x[0], 0.0);
        assert_eq!(r.ang_vel_z, [-r.lin_vel_x[1], r.lin_vel_x[1]]);
    }
    for (u, want) in uppers.iter().zip([0.4, 0.6, 0.8, 1.0, 1.0, 1.0]) {
        assert!(close(*u, want, 1e-12), "{uppers:?}");
    }
}

/// In the env: standing envs track perfectly, so every check promotes
/// under ForwardYaw (yaw following vx, whatever the yaw term says). With
/// `missed_check = "skip"` a check on a step where no episode ends does
/// nothing, and the next one comes an interval later.
#[test]
fn forward_yaw_curriculum_in_the_env_and_skipped_checks() {
    let mut cfg = quiet(2);
    cfg.episode_length_s = 0.2; // 10 steps
    cfg.commands.standing_fraction = 1.0;
    cfg.commands.curriculum_interval_steps = 10;
    cfg.commands.curriculum_rule = CurriculumRule::ForwardYaw;
    cfg.commands.curriculum_step = 0.2;
    cfg.commands.missed_check = MissedCheck::Skip;
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    let a = zeros(2);
    for _ in 0..10 {
        env.step(&a);
    }
    let r = env.command_ranges();
    assert!(close(r.lin_vel_x[1], 0.4, 1e-12) && close(r.ang_vel_z[0], -0.4, 1e-12));

    // Episodes of 15 steps against checks every 10: the checks at 10, 20
    // (no episode ends) are skipped, the one at 30 promotes.
    cfg.episode_length_s = 0.3;
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    let mut seen = Vec::new();
    for _ in 0..30 {
        env.step(&a);
        seen.push(env.command_ranges().lin_vel_x[1]);
    }
    assert!(
        close(seen[28], 0.2, 1e-12) && close(seen[29], 0.4, 1e-12),
        "{seen:?}"
    );
    // Waiting instead promotes on step 15, the first step an episode ends.
    cfg.commands.missed_check = MissedCheck::Wait;
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    for _ in 0..15 {
        env.step(&a);
    }
    assert!(close(env.command_ranges().lin_vel_x[1], 0.4, 1e-12));
}

#[test]
fn commands_resample_with_standing_envs() {
    let mut cfg = quiet(400);
    cfg.commands.resampling_time_s = 0.02;
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    let mut standing = 0;
    let mut vx = Vec::new();
    for i in 0..400 {
        let c = env.command(i);
        assert_eq!(c[1], 0.0);
        if c == [0.0; 3] {
            standing += 1;
        } else {
            assert!((0.0..=0.2).contains(&c[0]) && (-0.2..=0.2).contains(&c[2]));
            vx.push(c[0]);
        }
    }
    assert!((20..=60).contains(&standing), "{standing} standing of 400");
    let before: Vec<_> = (0..400).map(|i| env.command(i)).collect();
    env.step(&zeros(400));
    let changed = (0..400).filter(|&i| env.command(i) != before[i]).count();
    assert!(changed > 300, "only {changed} commands changed");
}

// ---------------------------------------------------------------- randomization

pub(crate) fn spread(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo, hi)
}

#[test]
fn reset_pose_and_joint_velocities_spread() {
    let mut cfg = quiet(256);
    cfg.randomization.reset_pose = true;
    cfg.randomization.reset_joint_vel = true;
    let env = Go2VecEnv::new(&cfg).unwrap();
    let ids = env.ids().clone();
    let (mut xs, mut ys, mut yaws, mut vs) = (vec![], vec![], vec![], vec![]);
    for i in 0..256 {
        let qp = env.data(i).qpos();
        xs.push(qp[0]);
        ys.push(qp[1]);
        yaws.push(2.0 * qp[6].atan2(qp[3]));
        assert!(close(qp[4], 0.0, 0.0) && close(qp[5], 0.0, 0.0));
        for j in 0..NUM_JOINTS {
            vs.push(env.data(i).qvel()[ids.joint_dof_adr[j]]);
        }
    }
    for (name, v, lo, hi) in [
        ("x", &xs, -0.5, 0.5),
        ("y", &ys, -0.5, 0.5),
        ("yaw", &yaws, -PI, PI),
        ("joint vel", &vs, -1.0, 1.0),
    ] {
        let (a, b) = spread(v);
        let w = hi - lo;
        assert!(a >= lo - 1e-9 && b <= hi + 1e-9, "{name} [{a}, {b}]");
        assert!(
            a < lo + 0.05 * w && b > hi - 0.05 * w,
            "{name} only [{a}, {b}]"
        );
    }
}

#[test]
fn model_buckets_spread_friction_restitution_and_mass() {
    let mut cfg = quiet(128);
    cfg.randomization.friction = true;
    cfg.randomization.restitution = true;
    cfg.randomization.base_mass = true;
    let env = Go2VecEnv::new(&cfg).unwrap();
    let ids = env.ids().clone();
    let b = env.buckets();
    let b_copy = b.to_vec();
    assert_eq!(b.len(), 64);
    let fr: Vec<f64> = b.iter().map(|p| p.friction).collect();
    let re: Vec<f64> = b.iter().map(|p| p.restitution).collect();
    let ma: Vec<f64> = b.iter().map(|p| p.base_mass_add).collect();
    for (name, v, lo, hi) in [
        ("friction", &fr, 0.3, 1.2),
        ("restitution", &re, 0.0, 0.15),
        ("mass", &ma, -1.0, 3.0),
    ] {
        let (a, z) = spread(v);
        let w = hi - lo;
        assert!(a >= lo && z <= hi, "{name}");
        assert!(
            a < lo + 0.1 * w && z > hi - 0.1 * w,
            "{name} only [{a}, {z}]"
        );
    }
    let base_mass = 6.921;
    for i in [0, 1, 63, 64, 127] {
        let p = b[i % 64];
        let m = env.model(i);
        for g in [ids.trunk_geom, ids.foot_geoms[2], ids.calf_geoms[1][0]] {
            assert_eq!(m.geom_friction()[g][0], p.friction);
            assert_eq!(
                m.geom_solref()[g][1],
                restitution_to_dampratio(p.restitution)
            );
        }
        assert!(close(
            m.body_mass()[ids.base_body],
            base_mass + p.base_mass_add,
            1e-12
        ));
        let total = m.body_subtreemass()[ids.base_body];
        assert!(
            close(total, 15.206408 + p.base_mass_add, 1e-9),
            "subtree mass {total}"
        );
    }
    // What the contacts see: MuJoCo takes the larger friction of the two
    // geoms, so the floor must carry the draw as well.
    let mut env = env;
    let a = zeros(128);
    for _ in 0..5 {
        env.step(&a);
    }
    for i in [0, 5, 70] {
        let p = b_copy[i % 64];
        let d = env.data(i);
        assert!(d.ncon() > 0);
        for con in d.contact().iter() {
            assert_eq!(con.friction[0], p.friction, "env {i}");
            assert!(close(
                con.solref[1],
                restitution_to_dampratio(p.restitution),
                1e-12
            ));
        }
    }
    // Different seeds draw different buckets.
    let mut env2 = Go2VecEnv::new(&cfg).unwrap();
    env2.reset(9, false);
    assert_ne!(env2.buckets()[0], env.buckets()[0]);
}

#[test]
fn pushes_add_the_drawn_velocity() {
    let mut with = quiet(200);
    with.randomization.push = true;
    with.randomization.push_interval_s = [0.02, 0.02];
    let mut without = with.clone();
    without.randomization.push = false;
    let mut a = Go2VecEnv::new(&with).unwrap();
    let mut b = Go2VecEnv::new(&without).unwrap();
    a.step(&zeros(200));
    b.step(&zeros(200));
    let mut dv = Vec::new();
    for i in 0..200 {
        for k in 0..2 {
            dv.push(a.data(i).qvel()[k] - b.data(i).qvel()[k]);
        }
        assert_eq!(a.data(i).qvel()[2], b.data(i).qvel()[2]);
    }
    let (lo, hi) = spread(&dv);
    assert!(lo >= -0.5 - 1e-9 && hi <= 0.5 + 1e-9);
    assert!(lo < -0.45 && hi > 0.45, "[{lo}, {hi}]");
}

#[test]
fn higher_restitution_bounces_more() {
    // The robot upside down, its trunk 10 cm above the floor, no motor
    // torque: the rebound is the contact's own, not the legs' PD spring.
    let bounce = |e: f64| {
        let mut cfg = quiet(1);
        cfg.randomization.restitution = true;
        cfg.randomization.restitution_range = [e, e];
        let mut env = Go2VecEnv::new(&cfg).unwrap();
        let d = env.data_mut(0);
        d.qpos_mut()[2] = 0.057 + 0.10;
        d.qpos_mut()[3..7].copy_from_slice(&[0.0, 1.0, 0.0, 0.0]);
        let mut up = 0.0f64;
        let mut impact = 0.0f64;
        for _ in 0..100 {
            d.step();
            let vz = d.qvel()[2];
            impact = impact.min(vz);
            if d.ncon() > 0 {
                up = up.max(vz);
            }
        }
        (up, impact)
    };
    let ((b0, i0), (b1, i1)) = (bounce(0.0), bounce(0.15));
    println!(
        "rebound/impact speed: restitution 0 -> {b0:.4}/{i0:.4} m/s, 0.15 -> {b1:.4}/{i1:.4} m/s"
    );
    // MuJoCo's soft contact (and the body's rotation on landing) leaves
    // some rebound even when critically damped, so the measured ratio is not
    // e itself; what the mapping guarantees is the ordering.
    assert!(b1 > 1.5 * b0, "{b0} vs {b1}");
}

// ---------------------------------------------------------------- determinism

fn rollout(env: &mut Go2VecEnv, steps: usize, salt: f32) -> Vec<u32> {
    let n = env.spec().num_envs;
    let mut out = Vec::new();
    for t in 0..steps {
        let a: Vec<f32> = (0..n * 12)
            .map(|k| ((k as f32 * 0.37 + t as f32 * 1.3 + salt).sin()) * 0.8)
            .collect();
        env.step(&a);
        let b = env.buffers();
        out.extend(
            b.obs
                .iter()
                .chain(&b.critic_obs)
                .chain(&b.rewards)
                .map(|x| x.to_bits()),
        );
        out.extend(
            b.terminated
                .iter()
                .chain(&b.truncated)
                .map(|&x| u32::from(x)),
        );
    }
    out
}

#[test]
fn same_seed_same_trajectories_whatever_the_thread_count() {
    let cfg = Go2TaskConfig {
        num_envs: 6,
        threads: 1,
        ..Default::default()
    };
    let mut a = Go2VecEnv::new(&cfg).unwrap();
    let mut b = Go2VecEnv::new(&Go2TaskConfig {
        threads: 2,
        ..cfg.clone()
    })
    .unwrap();
    a.reset(11, true);
    b.reset(11, true);
    assert_eq!(a.buffers().obs, b.buffers().obs);
    let (ra, rb) = (rollout(&mut a, 40, 0.0), rollout(&mut b, 40, 0.0));
    assert!(ra == rb, "trajectories differ");
    let mut c = Go2VecEnv::new(&cfg).unwrap();
    c.reset(12, true);
    assert!(
        rollout(&mut c, 40, 0.0) != ra,
        "another seed gives another run"
    );
}

#[test]
fn save_and_load_resume_bit_identically() {
    let cfg = Go2TaskConfig {
        num_envs: 5,
        threads: 2,
        ..Default::default()
    };
    let mut a = Go2VecEnv::new(&cfg).unwrap();
    a.reset(21, true);
    rollout(&mut a, 30, 0.5);
    // Through JSON text, as a checkpoint file would.
    let text = serde_json::to_string(&a.save_state()).unwrap();
    let after_a = rollout(&mut a, 30, 0.9);

    let mut b = Go2VecEnv::new(&cfg).unwrap();
    b.reset(99, false);
    b.load_state(&serde_json::from_str(&text).unwrap()).unwrap();
    let after_b = rollout(&mut b, 30, 0.9);
    assert!(after_a == after_b, "resumed run differs");

    let mut wrong = Go2VecEnv::new(&Go2TaskConfig { num_envs: 4, ..cfg }).unwrap();
    let err = wrong
        .load_state(&serde_json::from_str(&text).unwrap())
        .unwrap_err();
    assert!(err.contains("envs"), "{err}");
}

#[test]
fn feet_lift_and_land_under_a_gait() {
    // A crude open-loop trot (2 Hz, diagonal pairs) exercises the air- and
    // contact-time trackers that feet_air_time and air_time_variance read.
    // Stance feet of such a trot chatter (a step or two off the ground now
    // and then), so the test looks at the longest phases seen.
    let mut env = Go2VecEnv::new(&quiet(1)).unwrap();
    let mut longest_air = [0.0f64; NUM_LEGS];
    let mut longest_contact = [0.0f64; NUM_LEGS];
    for t in 0..150 {
        let ph = t as f64 * 0.02 * 2.0 * PI * 2.0;
        let mut a = [0.0f32; 12];
        for l in 0..NUM_LEGS {
            let s = if l == 0 || l == 3 {
                ph.sin()
            } else {
                -ph.sin()
            };
            // Targets of examples/physics_options.rs (amplitude 0.3 rad),
            // in action units (/ 0.25).
            a[4 + l] = (1.2 * s) as f32;
            a[8 + l] = (-2.4 * s.max(0.0)) as f32;
        }
        env.step(&a);
        assert_eq!(env.buffers().terminated[0], 0, "fell at step {t}");
        let (air, contact) = env.feet_last_air_and_contact_time(0);
        for l in 0..NUM_LEGS {
            longest_air[l] = longest_air[l].max(air[l]);
            longest_contact[l] = longest_contact[l].max(contact[l]);
        }
    }
    println!("longest air {longest_air:.3?} s, longest contact {longest_contact:.3?} s");
    for l in 0..NUM_LEGS {
        // Every foot lifts for more than a chatter of one or two physics
        // steps and lands again, all within the 0.5 s cycle.
        assert!(
            longest_air[l] > 0.04 && longest_air[l] < 0.5,
            "{l}: {longest_air:?}"
        );
        assert!(
            longest_contact[l] > 0.04 && longest_contact[l] < 0.5,
            "{l}: {longest_contact:?}"
        );
    }
    // The trot's swings proper, on most feet.
    assert!(
        longest_air.iter().filter(|&&a| a > 0.15).count() >= 2,
        "{longest_air:?}"
    );
}

// ---------------------------------------------------------------- timings

/// The step timings cover the parts of the steps since the last drain:
/// each part is positive once envs have stepped and reset, the parts'
/// busy wall-clock fits inside the steps' own wall-clock (per-env work is
/// measured on its worker, inside the pass), and a drain empties them.
#[test]
fn step_timings_fit_inside_the_steps_and_drain_to_zero() {
    let cfg = Go2TaskConfig {
        threads: 2,
        ..quiet(8)
    };
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    env.reset(3, true);
    env.drain_timings();
    // Actions far off the default pose make the robots fall, so resets happen.
    let actions = vec![3.0f32; 8 * ACTION_DIM];
    let start = std::time::Instant::now();
    for _ in 0..60 {
        env.step(&actions);
    }
    let wall = start.elapsed().as_secs_f64();
    let t = env.drain_timings();
    assert_eq!(t.threads, 2);
    for (name, x) in [
        ("physics", t.physics),
        ("rewards", t.rewards),
        ("resets", t.resets),
        ("observations", t.observations),
        ("serial", t.serial_wall),
    ] {
        assert!(x > 0.0, "{name} is {x}");
    }
    assert!(t.physics > t.rewards, "{t:?}");
    assert!(t.busy_wall() + t.serial_wall <= wall, "{t:?} in {wall} s");
    let again = env.drain_timings();
    assert_eq!(
        again.physics + again.rewards + again.resets + again.observations,
        0.0
    );
    assert_eq!(again.serial_wall, 0.0);
}

/// `joint_frictionloss` reaches every env's model (buckets included), only
/// on the leg joints, and a negative value is refused by name.
#[test]
fn joint_frictionloss_sets_every_env_model() {
    let mut cfg = Go2TaskConfig {
        num_envs: 4,
        threads: 1,
        joint_frictionloss: 0.0,
        ..Default::default()
    };
    let env = Go2VecEnv::new(&cfg).unwrap();
    for i in 0..4 {
        let m = env.data(i).model();
        for (dof, &f) in m.dof_frictionloss().iter().enumerate() {
            assert_eq!(f, 0.0, "env {i} dof {dof}");
        }
    }
    let shipped = Go2VecEnv::new(&quiet(2)).unwrap();
    let m = shipped.data(1).model();
    let legs: Vec<f64> = env
        .ids()
        .joint_dof_adr
        .iter()
        .map(|&d| m.dof_frictionloss()[d])
        .collect();
    assert_eq!(legs, vec![0.2; NUM_JOINTS]);
    cfg.joint_frictionloss = -0.1;
    let err = Go2VecEnv::new(&cfg).err().unwrap();
    assert!(err.contains("joint_frictionloss"), "{err}");
}
