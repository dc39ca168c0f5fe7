//! The simulated robot against hand computations: the motor law and its
//! limits, what happens to commands (CRC, latency), the model options, the
//! physics of standing and sinking, the reported state, determinism.

use randpol_go2::env::rotate_inverse;
use randpol_go2::mujoco_rs::prelude::*;
use randpol_go2::names;
use randpol_go2_sdk::motor::{self, NUM_LEG_MOTORS};
use randpol_go2_sdk::{
    LowCmd, LowState, Message, MotorCmd, POS_STOP_F, SportModeState, VEL_STOP_F,
};

use crate::model::PAYLOAD_BODY;
use crate::{GamepadScript, Payload, SensorNoise, SimOptions, SimRobot, StartPose, rpy};

/// The Go2's total mass in this model (kg): 6.921 + 4 x (0.678 + 1.152 +
/// 0.241352), base plus four hips, thighs and calves.
const GO2_MASS: f64 = 15.206408;
const GRAVITY: f64 = 9.81;

fn sim(opts: SimOptions) -> SimRobot {
    SimRobot::new(opts).expect("the sim model builds")
}

/// A command with each leg motor set by `f(motor, cmd)` from all-zero,
/// its CRC filled.
fn command(f: impl Fn(usize, &mut MotorCmd)) -> LowCmd {
    let mut cmd = LowCmd::default();
    for m in 0..NUM_LEG_MOTORS {
        f(m, &mut cmd.motor_cmd[m]);
    }
    cmd.fill_crc();
    cmd
}

/// Every leg at `pose` (hip, thigh, calf) with gains `kp`, `kd`.
fn hold_pose(pose: [f32; 3], kp: f32, kd: f32) -> LowCmd {
    command(|m, c| {
        c.q = pose[m % 3];
        c.kp = kp;
        c.kd = kd;
    })
}

/// Torque only: motor `m` gets `tau(m)`.
fn torques(tau: impl Fn(usize) -> f32) -> LowCmd {
    command(|m, c| c.tau = tau(m))
}

fn ctrl_of(sim: &SimRobot, actuator: &str) -> f64 {
    let id = sim
        .data()
        .model()
        .name_to_id(MjtObjBase::mjOBJ_ACTUATOR, actuator)
        .expect("actuator name");
    sim.data().ctrl()[id]
}

/// `names::SDK_JOINTS[m]` without `_joint`: the model's actuator names.
fn sdk_actuator(m: usize) -> &'static str {
    names::SDK_JOINTS[m].trim_end_matches("_joint")
}

#[test]
fn the_motor_law_on_one_motor_matches_the_hand_computation() {
    let mut s = sim(SimOptions::default());
    let (mut q, mut dq) = s.joint_state();
    q[motor::FL_THIGH] = 0.875;
    dq[motor::FL_THIGH] = 0.5;
    s.set_joint_state(&q, &dq);
    s.apply_command(&command(|m, c| {
        if m == motor::FL_THIGH {
            *c = MotorCmd {
                q: 1.0,
                dq: 0.25,
                tau: 2.0,
                kp: 20.0,
                kd: 1.0,
                ..MotorCmd::default()
            };
        }
    }));
    s.step();
    // 2 + 20 (1 - 0.875) + 1 (0.25 - 0.5) = 2 + 2.5 - 0.25
    assert_eq!(ctrl_of(&s, "FL_thigh"), 4.25);
    assert_eq!(s.applied_torques()[motor::FL_THIGH], 4.25);
    for m in (0..NUM_LEG_MOTORS).filter(|&m| m != motor::FL_THIGH) {
        assert_eq!(ctrl_of(&s, sdk_actuator(m)), 0.0, "motor {m}");
    }
}

#[test]
fn every_sdk_motor_drives_the_actuator_of_its_name() {
    let mut s = sim(SimOptions::default());
    s.apply_command(&torques(|m| m as f32 + 1.0));
    s.step();
    for m in 0..NUM_LEG_MOTORS {
        assert_eq!(ctrl_of(&s, sdk_actuator(m)), m as f64 + 1.0, "motor {m}");
    }
}

#[test]
fn torques_are_clamped_to_each_motors_limit() {
    let mut s = sim(SimOptions::default());
    // Far targets with a stiff gain: every motor saturates, hips and thighs
    // at 23.7 N m, calves at 45.43; odd motors the other way.
    s.apply_command(&command(|m, c| {
        c.q = if m % 2 == 0 { 10.0 } else { -10.0 };
        c.kp = 1000.0;
    }));
    s.step();
    for m in 0..NUM_LEG_MOTORS {
        let limit = if m % 3 == 2 { 45.43 } else { 23.7 };
        let sign = if m % 2 == 0 { 1.0 } else { -1.0 };
        assert_eq!(s.applied_torques()[m], sign * limit, "motor {m}");
        assert_eq!(ctrl_of(&s, sdk_actuator(m)), sign * limit, "motor {m}");
    }
}

#[test]
fn the_torque_speed_curve_limits_as_training_does() {
    let mut s = sim(SimOptions {
        torque_speed_curve: true,
        ..SimOptions::default()
    });
    let (q, mut dq) = s.joint_state();
    dq[motor::FR_THIGH] = 20.0;
    dq[motor::FL_THIGH] = 20.0;
    s.set_joint_state(&q, &dq);
    s.apply_command(&torques(|m| match m {
        motor::FR_THIGH => 30.0,
        motor::FL_THIGH => -30.0,
        _ => 0.0,
    }));
    s.step();
    // Past the 13.5 rad/s knee the limit falls linearly to 0 at 30 rad/s:
    // 20.2 (30 - 20) / 16.5 with torque along the motion, 23.4 x the same
    // against it.
    let along = 20.2 * 10.0 / 16.5;
    let against = 23.4 * 10.0 / 16.5;
    let tau = s.applied_torques();
    assert!(
        (tau[motor::FR_THIGH] - along).abs() < 1e-12,
        "{}",
        tau[motor::FR_THIGH]
    );
    assert!(
        (tau[motor::FL_THIGH] + against).abs() < 1e-12,
        "{}",
        tau[motor::FL_THIGH]
    );
}

#[test]
fn a_stop_sentinel_turns_its_term_off() {
    let mut s = sim(SimOptions::default());
    s.apply_command(&command(|m, c| {
        if m == motor::RR_HIP {
            *c = MotorCmd {
                q: POS_STOP_F,
                dq: VEL_STOP_F,
                tau: 1.5,
                kp: 60.0,
                kd: 5.0,
                ..MotorCmd::default()
            };
        }
    }));
    s.step();
    assert_eq!(s.applied_torques()[motor::RR_HIP], 1.5);
}

#[test]
fn a_command_whose_crc_fails_is_dropped_and_counted() {
    let mut s = sim(SimOptions::default());
    let good = torques(|m| if m == 0 { 5.0 } else { 0.0 });
    let mut bad_crc = good.clone();
    bad_crc.crc ^= 1;
    let mut tampered = good.clone();
    tampered.motor_cmd[0].tau = 20.0;
    assert!(!s.apply_command(&bad_crc));
    assert!(!s.apply_command(&tampered));
    s.step();
    assert_eq!(s.applied_torques()[0], 0.0);
    let st = s.stats();
    assert_eq!((st.received, st.dropped_crc, st.applied), (2, 2, 0));

    assert!(s.apply_command(&good));
    s.step();
    assert_eq!(s.applied_torques()[0], 5.0);
    let st = s.stats();
    assert_eq!((st.received, st.dropped_crc, st.applied), (3, 2, 1));
}

#[test]
fn a_command_takes_effect_latency_ms_after_it_arrives_not_before() {
    let mut s = sim(SimOptions {
        latency_ms: 20,
        ..SimOptions::default()
    });
    for _ in 0..7 {
        s.step();
    }
    assert!(s.apply_command(&torques(|m| if m == 0 { 3.0 } else { 0.0 })));
    // Arrived at tick 7: the steps from ticks 7..=26 still run the old
    // (empty) command, the step from tick 27 the new one.
    for tick in 7..27 {
        assert_eq!(s.tick(), tick);
        s.step();
        assert_eq!(s.applied_torques()[0], 0.0, "step from tick {tick}");
        assert_eq!(s.commands_in_flight(), 1);
    }
    s.step();
    assert_eq!(s.applied_torques()[0], 3.0);
    assert_eq!(s.commands_in_flight(), 0);
    // It holds with no further command.
    s.step();
    assert_eq!(s.applied_torques()[0], 3.0);
}

#[test]
fn without_latency_a_command_takes_effect_at_the_next_step() {
    let mut s = sim(SimOptions::default());
    s.step();
    s.apply_command(&torques(|_| 1.0));
    assert_eq!(s.applied_torques()[0], 0.0);
    s.step();
    assert_eq!(s.applied_torques(), [1.0; NUM_LEG_MOTORS]);
}

#[test]
fn commands_due_on_the_same_tick_collapse_into_the_latest() {
    let mut s = sim(SimOptions {
        latency_ms: 3,
        ..SimOptions::default()
    });
    for tick in 0..20u64 {
        for k in 0..5 {
            s.apply_command(&torques(|_| (tick * 10 + k) as f32 * 0.01));
        }
        assert!(s.commands_in_flight() <= 4);
        s.step();
        // The step from tick t runs the last command of tick t - 3.
        let expect = if tick >= 3 {
            ((tick - 3) * 10 + 4) as f32 * 0.01
        } else {
            0.0
        };
        assert_eq!(s.applied_torques()[0], f64::from(expect), "tick {tick}");
    }
    let st = s.stats();
    assert_eq!((st.received, st.superseded, st.applied), (100, 80, 17));
}

#[test]
fn a_non_finite_command_leaves_its_motor_without_torque() {
    let mut s = sim(SimOptions::default());
    s.apply_command(&torques(|m| if m == 0 { f32::NAN } else { 2.0 }));
    s.step();
    let tau = s.applied_torques();
    assert_eq!(tau[0], 0.0);
    assert!(tau[1..].iter().all(|&t| t == 2.0));
    assert_eq!(s.stats().nonfinite, 1);
}

#[test]
fn the_physics_step_is_one_millisecond() {
    let mut s = sim(SimOptions::default());
    assert_eq!(s.data().model().opt().timestep, 0.001);
    for _ in 0..1000 {
        s.step();
    }
    assert_eq!(s.tick(), 1000);
    assert_eq!(s.time(), 1.0);
    assert!((s.data().time() - 1.0).abs() < 1e-9);
}

#[test]
fn a_longer_physics_step_keeps_the_tick_in_milliseconds() {
    let mut s = sim(SimOptions {
        physics_step_ms: Some(5),
        ..SimOptions::default()
    });
    assert_eq!(s.data().model().opt().timestep, 0.005);
    for _ in 0..200 {
        s.step();
    }
    assert_eq!(s.tick(), 1000);
    assert_eq!(s.time(), 1.0);
    assert!((s.data().time() - 1.0).abs() < 1e-9);
    for bad in [0, 3, 20] {
        let e = SimRobot::new(SimOptions {
            physics_step_ms: Some(bad),
            ..SimOptions::default()
        })
        .err()
        .expect("refused");
        assert!(e.contains("physics_step_ms"), "{e}");
    }
}

#[test]
fn a_payload_adds_exactly_its_mass_where_it_is_put() {
    let nominal = sim(SimOptions::default());
    assert!((nominal.total_mass() - GO2_MASS).abs() < 1e-12);
    let offset = [0.05, -0.01, 0.03];
    let loaded = sim(SimOptions {
        payload: Payload { mass: 1.5, offset },
        ..SimOptions::default()
    });
    assert!((loaded.total_mass() - nominal.total_mass() - 1.5).abs() < 1e-12);

    // At tick 0 the base is level and unrotated, so the payload's world
    // position is the base's center of mass plus the offset.
    let d = loaded.data();
    let body = |n: &str| d.model().name_to_id(MjtObjBase::mjOBJ_BODY, n).unwrap();
    let (p, b) = (
        d.xipos()[body(PAYLOAD_BODY)],
        d.xipos()[body(names::BASE_BODY)],
    );
    for k in 0..3 {
        assert!((p[k] - b[k] - offset[k]).abs() < 1e-12, "axis {k}");
    }
}

#[test]
fn the_friction_option_sets_every_foot_contact() {
    let mut s = sim(SimOptions {
        friction: Some(0.4),
        ..SimOptions::default()
    });
    let pose = hold_pose([0.0, 0.8, -1.5], 60.0, 5.0);
    for _ in 0..300 {
        s.apply_command(&pose);
        s.step();
    }
    let feet = s.foot_geoms();
    let d = s.data();
    let mut n = 0;
    for c in d.contact() {
        if feet.contains(&(c.geom1 as usize)) || feet.contains(&(c.geom2 as usize)) {
            assert_eq!(c.friction[0], 0.4);
            n += 1;
        }
    }
    assert_eq!(n, 4, "all four feet on the ground");
}

#[test]
fn holding_the_standing_pose_keeps_the_base_up_and_upright_for_2_s() {
    let mut s = sim(SimOptions::default());
    let pose = hold_pose([0.0, 0.8, -1.5], 60.0, 5.0);
    for _ in 0..2000 {
        s.apply_command(&pose);
        s.step();
        let z = s.base_position()[2];
        assert!(z > 0.25, "base at {z} m at t = {}", s.time());
        assert!(s.tilt() < 0.1, "tilt {} at t = {}", s.tilt(), s.time());
        assert!(!s.fallen());
    }
    // Standing still: the feet carry the weight, m g = 15.206408 x 9.81.
    let sum: f64 = s.foot_forces().iter().sum();
    assert!((sum - GO2_MASS * GRAVITY).abs() < 1.0, "feet carry {sum} N");
    let v = s.base_lin_vel_world();
    assert!(v.iter().all(|x| x.abs() < 0.01), "{v:?}");
}

#[test]
fn passive_damping_lets_the_robot_sink() {
    let mut s = sim(SimOptions::default());
    // Unitree RL Lab's Passive state: kp 0, kd 3.
    let passive = hold_pose([0.0, 0.0, 0.0], 0.0, 3.0);
    let z0 = s.base_position()[2];
    for _ in 0..2000 {
        s.apply_command(&passive);
        s.step();
    }
    let z = s.base_position()[2];
    assert!(z < 0.15, "sank only from {z0} to {z} m");
    assert!(s.fallen(), "the trunk rests on the ground");
}

#[test]
fn the_lying_start_folds_the_legs_just_above_the_ground() {
    let mut s = sim(SimOptions {
        start: StartPose::Lying,
        ..SimOptions::default()
    });
    let (q, _) = s.joint_state();
    for m in 0..NUM_LEG_MOTORS {
        assert_eq!(q[m], [0.0, 1.36, -2.65][m % 3], "motor {m}");
    }
    assert_eq!(s.data().ncon(), 0, "nothing touches at tick 0");
    let z = s.base_position()[2];
    assert!(z < 0.15, "{z}");
    for _ in 0..500 {
        s.step();
    }
    assert!(
        s.foot_forces().iter().all(|&f| f > 1.0),
        "{:?}",
        s.foot_forces()
    );
}

#[test]
fn the_state_verifies_and_reports_the_model_through_the_joint_map() {
    let mut s = sim(SimOptions::default());
    let pose = hold_pose([0.0, 0.8, -1.5], 60.0, 5.0);
    for _ in 0..1500 {
        s.apply_command(&pose);
        s.step();
    }
    let mut st = LowState::default();
    s.write_state(&mut st);
    assert!(st.crc_ok());
    let mut bytes = [0u8; LowState::ENCODED_LEN];
    st.encode(&mut bytes).unwrap();
    assert!(LowState::decode(&bytes).unwrap().crc_ok());
    assert_eq!(st.tick, 1500);

    let d = s.data();
    let m = d.model();
    for k in 0..NUM_LEG_MOTORS {
        let j = m
            .name_to_id(MjtObjBase::mjOBJ_JOINT, names::SDK_JOINTS[k])
            .unwrap();
        let qa = m.jnt_qposadr()[j] as usize;
        let va = m.jnt_dofadr()[j] as usize;
        assert_eq!(st.motor_state[k].q, d.qpos()[qa] as f32, "motor {k}");
        assert_eq!(st.motor_state[k].dq, d.qvel()[va] as f32, "motor {k}");
        assert_eq!(st.motor_state[k].tau_est, s.applied_torques()[k] as f32);
    }
    // The IMU site has no rotation on the base: its quaternion is the
    // base's, and at rest it feels gravity's reaction, -9.81 g_body.
    let base = s.base_quat();
    for (&got, &want) in st.imu_state.quaternion.iter().zip(&base) {
        assert!((f64::from(got) - want).abs() < 1e-6);
    }
    let g = s.gravity_body();
    for (k, &gk) in g.iter().enumerate() {
        let expect = -GRAVITY * gk;
        let got = f64::from(st.imu_state.accelerometer[k]);
        assert!((got - expect).abs() < 0.05, "axis {k}: {got} vs {expect}");
        assert!(f64::from(st.imu_state.gyroscope[k]).abs() < 0.01);
    }
    let r = rpy(base);
    assert_eq!(st.imu_state.rpy, r.map(|x| x as f32));
    // foot_force in SDK leg order, newtons rounded.
    for (l, &f) in s.foot_forces().iter().enumerate() {
        assert_eq!(st.foot_force[l], f.round() as i16);
    }
    let sum: i32 = st.foot_force.iter().map(|&f| i32::from(f)).sum();
    assert!((f64::from(sum) - GO2_MASS * GRAVITY).abs() < 3.0, "{sum}");
    // Fields the sim leaves alone stay zero.
    assert_eq!(st.head, [0, 0]);
    assert_eq!(st.bms_state.soc, 0);
}

#[test]
fn the_front_feet_are_the_first_two_foot_forces() {
    let mut s = sim(SimOptions::default());
    // Lift the front legs by folding them (thigh up, calf in) while the
    // rear hold the stance: only the rear feet (SDK legs 2, 3) keep load.
    let cmd = command(|m, c| {
        let front = m < 6;
        c.q = if front {
            [0.0, 1.5, -2.7][m % 3]
        } else {
            [0.0, 0.8, -1.5][m % 3]
        };
        c.kp = 60.0;
        c.kd = 5.0;
    });
    for _ in 0..150 {
        s.apply_command(&cmd);
        s.step();
    }
    let f = s.foot_forces();
    assert!(f[2] > 10.0 && f[3] > 10.0, "{f:?}");
    assert!(f[0] < f[2] && f[1] < f[3], "{f:?}");
}

#[test]
fn the_sport_state_has_the_imu_sites_world_position_and_velocity() {
    let mut s = sim(SimOptions::default());
    let mut sp = SportModeState::default();
    s.write_sport_state(&mut sp);
    // Tick 0: the home keyframe's base at (0, 0, 0.325), level; the site
    // sits at (-0.02557, 0, 0.04232) on it.
    let expect = [-0.02557, 0.0, 0.325 + 0.04232];
    for (&got, &want) in sp.position.iter().zip(&expect) {
        assert!((f64::from(got) - want).abs() < 1e-6);
    }
    assert_eq!(sp.velocity, [0.0; 3]);
    for _ in 0..1250 {
        s.step();
    }
    s.write_sport_state(&mut sp);
    assert_eq!((sp.stamp.sec, sp.stamp.nanosec), (1, 250_000_000));
    let d = s.data();
    let site = d.site_xpos()[s.ids().imu_site];
    assert_eq!(sp.position, site.map(|x| x as f32));
}

#[test]
fn rpy_of_known_quaternions() {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let yaw = rpy([h, 0.0, 0.0, h]);
    assert!(yaw[0].abs() < 1e-12 && yaw[1].abs() < 1e-12);
    assert!((yaw[2] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    let (s, c) = 0.15f64.sin_cos();
    let roll = rpy([c, s, 0.0, 0.0]);
    assert!((roll[0] - 0.3).abs() < 1e-12 && roll[2].abs() < 1e-12);
    let pitch = rpy([c, 0.0, s, 0.0]);
    assert!((pitch[1] - 0.3).abs() < 1e-12);
}

#[test]
fn the_scripted_gamepad_reaches_the_state_on_the_robots_clock() {
    let mut s = sim(SimOptions::default());
    s.set_gamepad_script(
        GamepadScript::from_toml_str("[[event]]\nat = 1.0\npress = [\"L2\", \"A\"]\nhold = 0.2\n")
            .unwrap(),
    );
    let mut st = LowState::default();
    for _ in 0..999 {
        s.step();
    }
    s.write_state(&mut st);
    assert_eq!(st.wireless_remote, [0; 40]);
    s.step();
    s.write_state(&mut st);
    // L2 is bit 5 of byte 2, A bit 0 of byte 3.
    assert_eq!(&st.wireless_remote[2..4], &[0x20, 0x01]);
    assert!(st.crc_ok());
}

/// Noise on, latency, payload and friction: the options that add state.
fn shifted(seed: u64) -> SimOptions {
    SimOptions {
        latency_ms: 5,
        noise: SensorNoise {
            joint_pos: 0.01,
            joint_vel: 0.1,
            joint_tau: 0.05,
            gyro: 0.02,
            accel: 0.05,
            orientation: 0.01,
            foot_force: 2.0,
        },
        seed,
        friction: Some(0.6),
        payload: Payload {
            mass: 1.0,
            offset: [0.02, 0.0, 0.0],
        },
        ..SimOptions::default()
    }
}

/// The encoded LowState of every step of a fixed run.
fn run_bytes(opts: SimOptions, steps: usize) -> Vec<Vec<u8>> {
    let mut s = sim(opts);
    let mut st = LowState::default();
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        if k % 2 == 0 {
            let kp = 20.0 + (k % 40) as f32;
            s.apply_command(&hold_pose([0.0, 0.8, -1.5], kp, 4.0));
        }
        s.step();
        s.write_state(&mut st);
        let mut bytes = vec![0u8; LowState::ENCODED_LEN];
        st.encode(&mut bytes).unwrap();
        out.push(bytes);
    }
    out
}

#[test]
fn same_options_and_seed_give_identical_state_bytes() {
    let a = run_bytes(shifted(7), 600);
    let b = run_bytes(shifted(7), 600);
    assert!(a == b, "two runs of the same options and seed differ");
    let c = run_bytes(shifted(8), 600);
    assert!(
        a.iter().zip(&c).all(|(x, y)| x != y),
        "the seed moves the noise"
    );
}

#[test]
fn reset_replays_the_run_from_tick_0() {
    let mut s = sim(shifted(3));
    let mut first = LowState::default();
    let mut again = LowState::default();
    let pose = hold_pose([0.0, 0.8, -1.5], 40.0, 4.0);
    for _ in 0..200 {
        s.apply_command(&pose);
        s.step();
    }
    s.write_state(&mut first);
    s.reset().unwrap();
    assert_eq!((s.tick(), s.stats().steps), (0, 0));
    for _ in 0..200 {
        s.apply_command(&pose);
        s.step();
    }
    s.write_state(&mut again);
    assert!(first == again);
}

#[test]
fn sensor_noise_has_the_std_it_is_given() {
    let mut s = sim(SimOptions {
        noise: SensorNoise {
            joint_pos: 0.01,
            ..SensorNoise::default()
        },
        seed: 11,
        ..SimOptions::default()
    });
    let pose = hold_pose([0.0, 0.8, -1.5], 60.0, 5.0);
    let mut st = LowState::default();
    let (mut sum, mut sum2, mut n) = (0.0, 0.0, 0.0);
    for _ in 0..2000 {
        s.apply_command(&pose);
        s.step();
        s.write_state(&mut st);
        let (q, dq) = s.joint_state();
        for m in 0..NUM_LEG_MOTORS {
            let e = f64::from(st.motor_state[m].q) - q[m];
            sum += e;
            sum2 += e * e;
            n += 1.0;
            // The other quantities stay exact.
            assert_eq!(st.motor_state[m].dq, dq[m] as f32);
        }
    }
    let mean = sum / n;
    let std = (sum2 / n - mean * mean).sqrt();
    // 24000 draws: the std is known to about 0.5%, the mean to 6.5e-5.
    assert!((std - 0.01).abs() < 0.0005, "std {std}");
    assert!(mean.abs() < 3e-4, "mean {mean}");
}

#[test]
fn options_default_to_the_nominal_robot_and_refuse_bad_values() {
    assert_eq!(
        SimOptions::from_toml_str("").unwrap(),
        SimOptions::default()
    );
    let o = SimOptions::from_toml_str(
        "latency_ms = 20\nfriction = 0.4\nstart = \"lying\"\n[payload]\nmass = 1.5\n[noise]\ngyro = 0.02\n",
    )
    .unwrap();
    assert_eq!(o.latency_ms, 20);
    assert_eq!(o.friction, Some(0.4));
    assert_eq!(o.start, StartPose::Lying);
    assert_eq!(o.payload.mass, 1.5);
    assert_eq!(o.noise.gyro, 0.02);
    for (text, why) in [
        ("latency = 20", "latency"),
        ("[noise]\ngyroscope = 0.1", "gyroscope"),
        ("[noise]\ngyro = -0.1", "noise.gyro"),
        ("friction = 0.0", "friction"),
        ("latency_ms = 5000", "latency_ms"),
        ("[payload]\nmass = -1.0", "payload.mass"),
        ("terrain = \"rough\"", "rough"),
    ] {
        let e = SimOptions::from_toml_str(text).unwrap_err();
        assert!(e.contains(why), "{text}: {e}");
    }
}

#[test]
fn the_pacer_waits_at_least_a_period_per_tick() {
    let mut p = crate::Pacer::new(std::time::Duration::from_millis(1));
    let t0 = std::time::Instant::now();
    for _ in 0..20 {
        p.wait();
    }
    // A lower bound only: an upper one would fail on a loaded machine.
    assert!(t0.elapsed() >= std::time::Duration::from_millis(20));
    assert_eq!(p.ticks(), 20);
}

#[test]
fn the_pacer_counts_a_loop_that_overran_its_period() {
    let mut p = crate::Pacer::new(std::time::Duration::from_millis(1));
    p.wait();
    std::thread::sleep(std::time::Duration::from_millis(5));
    let t = p.wait();
    assert!(t.overrun);
    assert!(
        t.late >= std::time::Duration::from_millis(3),
        "{:?}",
        t.late
    );
    assert_eq!(p.overruns(), 1);
    assert!(p.lag() >= std::time::Duration::from_millis(3));
}

/// The 12 leg dofs' addresses, SDK order, found by the joints' names.
fn leg_dofs(s: &SimRobot) -> Vec<usize> {
    let m = s.data().model();
    names::SDK_JOINTS
        .iter()
        .map(|n| {
            let j = m.name_to_id(MjtObjBase::mjOBJ_JOINT, n).unwrap();
            m.jnt_dofadr()[j] as usize
        })
        .collect()
}

#[test]
fn joint_damping_and_frictionloss_reach_every_leg_dof_and_only_those() {
    let nominal = sim(SimOptions::default());
    let m = nominal.data().model();
    for &d in &leg_dofs(&nominal) {
        // The project's MJCF: unitree_mujoco's damping 0.1, frictionloss 0.2.
        assert_eq!(m.dof_damping()[d], 0.1);
        assert_eq!(m.dof_frictionloss()[d], 0.2);
    }
    let shifted = sim(SimOptions {
        joint_damping: Some(2.0),
        joint_frictionloss: Some(0.3),
        ..SimOptions::default()
    });
    let m = shifted.data().model();
    let legs = leg_dofs(&shifted);
    for &d in &legs {
        assert_eq!(m.dof_damping()[d], 2.0);
        assert_eq!(m.dof_frictionloss()[d], 0.3);
    }
    // The base's six dofs keep their (zero) damping and friction.
    let root = shifted.ids().root_dof_adr;
    for d in root..root + 6 {
        assert!(!legs.contains(&d));
        assert_eq!((m.dof_damping()[d], m.dof_frictionloss()[d]), (0.0, 0.0));
    }
    let zero = sim(SimOptions {
        joint_frictionloss: Some(0.0),
        ..SimOptions::default()
    });
    let m = zero.data().model();
    assert!(
        leg_dofs(&zero)
            .iter()
            .all(|&d| m.dof_frictionloss()[d] == 0.0)
    );
}

#[test]
fn kp_scale_scales_the_position_term_of_the_motor_law_only() {
    let mut s = sim(SimOptions {
        kp_scale: 0.8,
        ..SimOptions::default()
    });
    let (mut q, mut dq) = s.joint_state();
    q[motor::FL_THIGH] = 0.875;
    dq[motor::FL_THIGH] = 0.5;
    s.set_joint_state(&q, &dq);
    s.apply_command(&command(|m, c| {
        if m == motor::FL_THIGH {
            *c = MotorCmd {
                q: 1.0,
                dq: 0.25,
                tau: 2.0,
                kp: 20.0,
                kd: 1.0,
                ..MotorCmd::default()
            };
        }
    }));
    s.step();
    // 2 + 0.8 x 20 (1 - 0.875) + 1 (0.25 - 0.5) = 2 + 2 - 0.25
    assert_eq!(s.applied_torques()[motor::FL_THIGH], 3.75);
    assert_eq!(ctrl_of(&s, "FL_thigh"), 3.75);
}

#[test]
fn the_push_changes_the_base_velocity_by_the_set_amount_once() {
    let pose = hold_pose([0.0, 0.8, -1.5], 60.0, 5.0);
    let push = crate::Push {
        at_s: 0.3,
        velocity: [0.0, 0.5, 0.0],
    };
    let mut calm = sim(SimOptions::default());
    let mut pushed = sim(SimOptions {
        push: Some(push),
        ..SimOptions::default()
    });
    // Ticks before the first command do not count towards the push's time.
    for _ in 0..50 {
        calm.step();
        pushed.step();
    }
    for k in 1..=600 {
        calm.apply_command(&pose);
        pushed.apply_command(&pose);
        calm.step();
        pushed.step();
        // The first command came at tick 50; the push lands at the end of
        // the step that reaches tick 50 + 300.
        if k < 300 {
            assert!(!pushed.pushed());
            assert_eq!(calm.base_lin_vel_world(), pushed.base_lin_vel_world());
        }
        if k == 300 {
            assert!(pushed.pushed());
            // Same physics up to here: the difference is the kick, turned
            // from the base frame into the world by the base's attitude.
            let (a, b) = (calm.base_lin_vel_world(), pushed.base_lin_vel_world());
            let body = rotate_inverse(pushed.base_quat(), [b[0] - a[0], b[1] - a[1], b[2] - a[2]]);
            for (k, (&got, want)) in body.iter().zip(push.velocity).enumerate() {
                assert!((got - want).abs() < 1e-9, "axis {k}: {got} vs {want}");
            }
        }
    }
    // Once only, and the robot stays on its feet after a 0.5 m/s shove.
    assert!(pushed.pushed() && !pushed.fallen());
}

#[test]
fn the_new_options_refuse_bad_values_by_name() {
    for (text, why) in [
        ("joint_damping = -0.1", "joint_damping"),
        ("joint_frictionloss = nan", "joint_frictionloss"),
        ("kp_scale = 0.0", "kp_scale"),
        ("kp_scale = 20.0", "kp_scale"),
        (
            "[push]\nat_s = -1.0\nvelocity = [0.0, 0.5, 0.0]",
            "push.at_s",
        ),
        (
            "[push]\nat_s = 1.0\nvelocity = [0.0, inf, 0.0]",
            "push.velocity",
        ),
        ("[push]\nat_s = 1.0", "velocity"),
        ("physics_step_ms = 3", "physics_step_ms"),
    ] {
        let e = SimOptions::from_toml_str(text).unwrap_err();
        assert!(e.contains(why), "{text}: {e}");
    }
    let o = SimOptions::from_toml_str(
        "joint_damping = 2.0\njoint_frictionloss = 0.3\nkp_scale = 1.2\nphysics_step_ms = 2\n\
         [push]\nat_s = 12.0\nvelocity = [0.0, 0.5, 0.0]\n",
    )
    .unwrap();
    assert_eq!(o.joint_damping, Some(2.0));
    assert_eq!(o.joint_frictionloss, Some(0.3));
    assert_eq!(o.kp_scale, 1.2);
    assert_eq!(o.physics_step_ms, Some(2));
    assert_eq!(o.push.unwrap().velocity, [0.0, 0.5, 0.0]);
}
