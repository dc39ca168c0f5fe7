//! Tests of the actuator randomization (docs/task.md, "Actuator
//! randomization"): each draw lands in its range, reaches MuJoCo (the
//! model field) or the motor law (the applied torque, the delay line), a
//! seed reproduces it, and with every part off nothing changes.

use randpol_core::env::VecEnv;

use crate::config::Go2TaskConfig;
use crate::env::*;
use crate::task_tests::{quiet, spread};
use crate::{DEFAULT_POSE, NUM_JOINTS, TORQUE_LIMITS};

/// Every value inside `[lo, hi]` and both ends approached within 10%.
fn covers(name: &str, v: &[f64], lo: f64, hi: f64) {
    let (a, z) = spread(v);
    let w = hi - lo;
    assert!(
        a >= lo && z <= hi,
        "{name}: [{a}, {z}] outside [{lo}, {hi}]"
    );
    assert!(
        a < lo + 0.1 * w && z > hi - 0.1 * w,
        "{name} only [{a}, {z}] of [{lo}, {hi}]"
    );
}

fn joints_on(cfg: &mut Go2TaskConfig) {
    cfg.randomization.joint_damping = true;
    cfg.randomization.joint_friction = true;
    cfg.randomization.armature = true;
}

fn actuator_on(cfg: &mut Go2TaskConfig) {
    cfg.randomization.kp_scale = true;
    cfg.randomization.kd_scale = true;
    cfg.randomization.torque_limit = true;
    cfg.randomization.action_latency = true;
}

#[test]
fn joint_damping_friction_and_armature_reach_each_buckets_model() {
    let mut cfg = quiet(128);
    joints_on(&mut cfg);
    let env = Go2VecEnv::new(&cfg).unwrap();
    let b = env.buckets().to_vec();
    assert_eq!(b.len(), 64);
    let dmp: Vec<f64> = b.iter().map(|p| p.joint_damping).collect();
    let fr: Vec<f64> = b.iter().map(|p| p.joint_frictionloss).collect();
    let arm: Vec<f64> = b.iter().map(|p| p.armature).collect();
    covers("joint damping", &dmp, 0.1, 2.0);
    covers("joint friction", &fr, 0.0, 0.3);
    covers("armature", &arm, 0.005, 0.02);
    let ids = env.ids().clone();
    for i in [0, 1, 63, 64, 127] {
        let p = b[i % 64];
        let m = env.model(i);
        for &dof in &ids.joint_dof_adr {
            assert_eq!(m.dof_damping()[dof], p.joint_damping, "env {i} dof {dof}");
            assert_eq!(m.dof_frictionloss()[dof], p.joint_frictionloss);
            assert_eq!(m.dof_armature()[dof], p.armature);
        }
        // The free joint keeps the model's zeros.
        for dof in ids.root_dof_adr..ids.root_dof_adr + 6 {
            assert_eq!(m.dof_damping()[dof], 0.0);
            assert_eq!(m.dof_armature()[dof], 0.0);
        }
    }
    // MuJoCo applies the drawn damping: the passive force of a moving
    // joint is -damping x velocity.
    let mut env = env;
    let dof = ids.joint_dof_adr[4];
    let d = env.data_mut(3);
    d.qvel_mut()[dof] = 2.0;
    d.forward();
    let expect = -b[3].joint_damping * 2.0;
    let got = env.data(3).qfrc_passive()[dof];
    assert!((got - expect).abs() < 1e-9, "{got} vs {expect}");

    // The armature reaches MuJoCo's derived constants (mj_setConst ran on
    // each bucket): the joint's inverse weight falls as its armature rises.
    let (lo, hi) = (0..64)
        .map(|k| (b[k].armature, k))
        .fold(((f64::INFINITY, 0), (f64::NEG_INFINITY, 0)), |(l, h), x| {
            (if x.0 < l.0 { x } else { l }, if x.0 > h.0 { x } else { h })
        });
    let w = |k: usize| env.model(k).dof_invweight0()[dof];
    assert!(w(lo.1) > w(hi.1), "invweight {} vs {}", w(lo.1), w(hi.1));

    // A seed reproduces the draws, another seed does not.
    let mut again = Go2VecEnv::new(&cfg).unwrap();
    again.reset(0, false);
    assert_eq!(again.buckets(), &b[..]);
    again.reset(5, false);
    assert_ne!(again.buckets()[0].joint_damping, b[0].joint_damping);
}

#[test]
fn joint_draws_leave_the_other_bucket_draws_as_they_were() {
    let mut before = quiet(64);
    before.randomization.friction = true;
    before.randomization.restitution = true;
    before.randomization.base_mass = true;
    let mut after = before.clone();
    joints_on(&mut after);
    let a = Go2VecEnv::new(&before).unwrap();
    let b = Go2VecEnv::new(&after).unwrap();
    for (x, y) in a.buckets().iter().zip(b.buckets()) {
        assert_eq!(
            (x.friction, x.restitution, x.base_mass_add),
            (y.friction, y.restitution, y.base_mass_add)
        );
        // Off: the model's own values (unitree_mujoco's damping 0.1,
        // armature 0.01; friction as `task.joint_frictionloss`).
        assert_eq!(
            (x.joint_damping, x.joint_frictionloss, x.armature),
            (0.1, 0.2, 0.01)
        );
    }
}

#[test]
fn gain_and_torque_limit_factors_reach_the_applied_torque() {
    let mut cfg = quiet(64);
    cfg.decimation = 1;
    cfg.randomization.kp_scale = true;
    cfg.randomization.kd_scale = true;
    cfg.randomization.torque_limit = true;
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    env.reset(3, false);
    let draws: Vec<ActuatorDraw> = (0..64).map(|i| env.actuator_draw(i)).collect();
    covers(
        "kp scale",
        &draws.iter().map(|d| d.kp_scale).collect::<Vec<_>>(),
        0.8,
        1.2,
    );
    covers(
        "kd scale",
        &draws.iter().map(|d| d.kd_scale).collect::<Vec<_>>(),
        0.8,
        1.2,
    );
    covers(
        "torque limit",
        &draws
            .iter()
            .map(|d| d.torque_limit_scale)
            .collect::<Vec<_>>(),
        0.8,
        1.0,
    );
    let mut again = Go2VecEnv::new(&cfg).unwrap();
    again.reset(3, false);
    assert!(
        (0..64).all(|i| again.actuator_draw(i) == draws[i]),
        "seed 3 again"
    );
    again.reset(8, false);
    assert_ne!(again.actuator_draw(0), draws[0], "another seed");
    let ids = env.ids().clone();
    // Give every joint a velocity so the damping term shows.
    for i in 0..64 {
        let d = env.data_mut(i);
        for (j, &dof) in ids.joint_dof_adr.iter().enumerate() {
            d.qvel_mut()[dof] = 0.5 - 0.1 * j as f64;
        }
        d.forward();
    }
    // Env 0 and env 1: a small action; env 2: one far past every limit.
    let mut actions = vec![0.0f32; 64 * 12];
    for j in 0..12 {
        actions[j] = 0.2;
        actions[12 + j] = -0.3;
        actions[24 + j] = 40.0;
    }
    let before: Vec<(Vec<f64>, Vec<f64>)> = (0..3)
        .map(|i| {
            let d = env.data(i);
            (
                ids.joint_qpos_adr.iter().map(|&a| d.qpos()[a]).collect(),
                ids.joint_dof_adr.iter().map(|&a| d.qvel()[a]).collect(),
            )
        })
        .collect();
    env.step(&actions);
    for (i, (q, qd)) in before.iter().enumerate() {
        let dr = draws[i];
        let tau = env.applied_torques(i);
        for j in 0..NUM_JOINTS {
            let target = 0.25 * f64::from(actions[12 * i + j]) + DEFAULT_POSE[j];
            let pd = 25.0 * dr.kp_scale * (target - q[j]) - 0.5 * dr.kd_scale * qd[j];
            let lim = TORQUE_LIMITS[j] * dr.torque_limit_scale;
            let expect = pd.clamp(-lim, lim);
            assert!(
                (tau[j] - expect).abs() < 1e-12,
                "env {i} joint {j}: {} vs {expect}",
                tau[j]
            );
            if i == 2 {
                assert_eq!(tau[j].abs(), lim, "env 2 joint {j} saturates");
            }
        }
    }
}

/// The MuJoCo state of every env, as bits.
fn states(env: &Go2VecEnv) -> Vec<u64> {
    (0..env.spec().num_envs)
        .flat_map(|i| {
            let d = env.data(i);
            d.qpos()
                .iter()
                .chain(d.qvel())
                .map(|x| x.to_bits())
                .collect::<Vec<_>>()
        })
        .collect()
}

fn action(t: usize, n: usize) -> Vec<f32> {
    (0..n * 12)
        .map(|k| ((k as f32 * 0.41 + t as f32 * 0.9).sin()) * 0.6)
        .collect()
}

#[test]
fn action_latency_applies_the_previous_targets_for_whole_physics_steps() {
    // 10 ms at 5 ms physics steps: two of each policy step's four physics
    // steps still hold the previous targets. The same physics is one
    // physics step per policy step fed [prev, prev, a, a].
    let mut lat = quiet(2);
    lat.randomization.action_latency = true;
    lat.randomization.action_latency_s = [0.01, 0.01];
    let mut a = Go2VecEnv::new(&lat).unwrap();
    let mut fine = quiet(2);
    fine.decimation = 1;
    let mut b = Go2VecEnv::new(&fine).unwrap();
    assert_eq!(a.actuator_draw(0).latency_steps, 2);
    assert_eq!(states(&a), states(&b));
    let mut prev = vec![0.0f32; 24];
    for t in 0..5 {
        let act = action(t, 2);
        a.step(&act);
        for x in [&prev, &prev, &act, &act] {
            b.step(x);
        }
        assert_eq!(states(&a), states(&b), "policy step {t}");
        prev = act;
    }
    // A whole policy step of latency is the previous action, applied late.
    let mut whole = quiet(2);
    whole.randomization.action_latency = true;
    whole.randomization.action_latency_s = [0.02, 0.02];
    let mut c = Go2VecEnv::new(&whole).unwrap();
    let mut d = Go2VecEnv::new(&quiet(2)).unwrap();
    c.step(&action(0, 2));
    d.step(&[0.0; 24]);
    for t in 1..4 {
        c.step(&action(t, 2));
        d.step(&action(t - 1, 2));
    }
    assert_eq!(states(&c), states(&d));
}

#[test]
fn action_latency_is_drawn_per_reset_in_whole_steps_and_bounded() {
    let mut cfg = quiet(64);
    cfg.randomization.action_latency = true;
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    env.reset(7, false);
    let steps: Vec<usize> = (0..64)
        .map(|i| env.actuator_draw(i).latency_steps)
        .collect();
    for s in 0..=4 {
        assert!(
            steps.contains(&s),
            "latency {s} steps never drawn: {steps:?}"
        );
    }
    assert!(steps.iter().all(|&s| s <= 4));
    let mut again = Go2VecEnv::new(&cfg).unwrap();
    again.reset(7, false);
    let steps2: Vec<usize> = (0..64)
        .map(|i| again.actuator_draw(i).latency_steps)
        .collect();
    assert_eq!(steps, steps2, "a seed reproduces the draws");

    cfg.randomization.action_latency_s = [0.0, 0.025];
    let err = Go2VecEnv::new(&cfg).err().unwrap();
    assert!(err.contains("randomization.action_latency_s"), "{err}");
    cfg.randomization.action_latency_s = [0.0, 0.02];
    cfg.randomization.joint_damping_range = [-0.1, 2.0];
    let err = Go2VecEnv::new(&cfg).err().unwrap();
    assert!(err.contains("randomization.joint_damping_range"), "{err}");
    cfg.randomization.joint_damping_range = [0.1, 2.0];
    cfg.randomization.torque_limit_scale_range = [0.0, 1.0];
    let err = Go2VecEnv::new(&cfg).err().unwrap();
    assert!(
        err.contains("randomization.torque_limit_scale_range"),
        "{err}"
    );
}

/// FNV-1a over every env's qpos and qvel, the policy and critic rows and
/// the rewards of 20 steps of the default task (4 envs, seed 4, staggered
/// episode lengths, randomization and noise as the defaults have them).
fn default_task_digest(cfg: &Go2TaskConfig) -> u64 {
    let mut env = Go2VecEnv::new(cfg).unwrap();
    env.reset(4, true);
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for t in 0..20 {
        env.step(&action(t, 4));
        for i in 0..4 {
            let d = env.data(i);
            d.qpos()
                .iter()
                .chain(d.qvel())
                .for_each(|x| eat(x.to_bits()));
        }
        let b = env.buffers();
        b.obs
            .iter()
            .chain(&b.critic_obs)
            .chain(&b.rewards)
            .for_each(|x| eat(u64::from(x.to_bits())));
    }
    h
}

#[test]
fn with_every_part_off_the_run_is_what_it_was() {
    // The digest the same probe gives on the code before the actuator
    // randomization existed (commit e2500ce): every part off draws
    // nothing and scales by exactly 1, so the default task is unchanged
    // to the bit. Widened ranges of parts that are off change nothing
    // either.
    const BEFORE: u64 = 0x9b18_aaa8_6e4e_9c46;
    let base = Go2TaskConfig {
        num_envs: 4,
        threads: 1,
        ..Default::default()
    };
    assert_eq!(default_task_digest(&base), BEFORE);
    let mut wide = base.clone();
    wide.randomization.kp_scale_range = [0.1, 3.0];
    wide.randomization.joint_damping_range = [1.0, 5.0];
    assert_eq!(default_task_digest(&wide), BEFORE);
}

#[test]
fn a_reset_clears_the_delay_line() {
    // A whole step of latency: after a NaN action ends env 0's episode,
    // the new episode's first step applies the default pose (zero action)
    // in all its physics steps, not the dead episode's targets.
    let mut cfg = quiet(2);
    cfg.randomization.action_latency = true;
    cfg.randomization.action_latency_s = [0.02, 0.02];
    let mut a = Go2VecEnv::new(&cfg).unwrap();
    a.step(&action(0, 2));
    let mut bad = action(1, 2);
    bad[3] = f32::NAN;
    a.step(&bad);
    assert_eq!(a.episode_step(0), 0, "env 0 was reset");
    assert_eq!(a.actuator_draw(0).prev_target, DEFAULT_POSE);
    // From here env 0 must move as a fresh env given [0, a3] does.
    let mut fresh = Go2VecEnv::new(&quiet(2)).unwrap();
    let q0: Vec<u64> = a.data(0).qpos().iter().map(|x| x.to_bits()).collect();
    let f0: Vec<u64> = fresh.data(0).qpos().iter().map(|x| x.to_bits()).collect();
    assert_eq!(q0, f0, "both start from the reset pose");
    let act = action(2, 2);
    a.step(&act);
    fresh.step(&[0.0; 24]);
    let q0: Vec<u64> = a.data(0).qpos().iter().map(|x| x.to_bits()).collect();
    let f0: Vec<u64> = fresh.data(0).qpos().iter().map(|x| x.to_bits()).collect();
    assert_eq!(
        q0, f0,
        "the first step after the reset held the default pose"
    );
}

#[test]
fn a_randomized_actuator_resumes_bit_identically_and_old_states_load() {
    let mut cfg = Go2TaskConfig {
        num_envs: 5,
        threads: 2,
        ..Default::default()
    };
    joints_on(&mut cfg);
    actuator_on(&mut cfg);
    let mut a = Go2VecEnv::new(&cfg).unwrap();
    a.reset(21, true);
    for t in 0..30 {
        a.step(&action(t, 5));
    }
    let text = serde_json::to_string(&a.save_state()).unwrap();
    for t in 30..60 {
        a.step(&action(t, 5));
    }
    let mut b = Go2VecEnv::new(&cfg).unwrap();
    b.reset(99, false);
    b.load_state(&serde_json::from_str(&text).unwrap()).unwrap();
    for t in 30..60 {
        b.step(&action(t, 5));
    }
    assert_eq!(states(&a), states(&b), "resumed run differs");
    assert_eq!(a.buffers().obs, b.buffers().obs);

    // A state written before these draws existed: three values per bucket
    // and no actuator entry. It loads onto the nominal actuator.
    let plain = Go2TaskConfig {
        num_envs: 5,
        threads: 2,
        ..Default::default()
    };
    let c = Go2VecEnv::new(&plain).unwrap();
    let mut old: serde_json::Value = c.save_state();
    for bucket in old["buckets"].as_array_mut().unwrap() {
        bucket.as_array_mut().unwrap().truncate(3);
    }
    for e in old["envs"].as_array_mut().unwrap() {
        e.as_object_mut().unwrap().remove("actuator");
    }
    let mut d = Go2VecEnv::new(&plain).unwrap();
    d.reset(3, false);
    d.load_state(&old).unwrap();
    assert_eq!(d.buckets(), c.buckets());
    assert_eq!(d.actuator_draw(2), ActuatorDraw::default());
    // A bucket of another length is refused.
    old["buckets"][0].as_array_mut().unwrap().truncate(2);
    let err = d.load_state(&old).unwrap_err();
    assert!(err.contains("bucket"), "{err}");
}
