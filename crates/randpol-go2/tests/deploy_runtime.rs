//! The robot runtime (randpol-deploy, which cannot link MuJoCo) against the
//! training env: the same simulated state read as a `LowState` gives the
//! observation the env computed, and the runtime's test fixture is the
//! deploy file export writes today.

use randpol_core::env::VecEnv;
use randpol_deploy::{ObservationBuilder, VelocityCommand};
use randpol_go2::deploy::{annotate_toml, deploy_config};
use randpol_go2::{Go2TaskConfig, Go2VecEnv, JOINT_IDS_MAP, NUM_JOINTS};
use randpol_go2_sdk::LowState;

const OBS_DIM: usize = 45;

/// The state of env `i` as a simulator bridge publishes it: the IMU at the
/// base (its site has no rotation relative to it), the joints in SDK slots.
fn low_state(env: &Go2VecEnv, i: usize) -> LowState {
    let ids = env.ids();
    let d = env.data(i);
    let (qp, qv) = (d.qpos(), d.qvel());
    let (a, v) = (ids.root_qpos_adr, ids.root_dof_adr);
    let mut s = LowState::default();
    s.imu_state.quaternion = std::array::from_fn(|k| qp[a + 3 + k] as f32);
    // The free joint's angular velocity is in the body frame, as a gyro's.
    s.imu_state.gyroscope = std::array::from_fn(|k| qv[v + 3 + k] as f32);
    for j in 0..NUM_JOINTS {
        let m = &mut s.motor_state[JOINT_IDS_MAP[j]];
        m.q = qp[ids.joint_qpos_adr[j]] as f32;
        m.dq = qv[ids.joint_dof_adr[j]] as f32;
    }
    s.fill_crc();
    s
}

#[test]
fn the_runtime_observation_of_a_simulated_state_is_the_envs() {
    let num_envs = 8;
    let cfg = Go2TaskConfig {
        num_envs,
        threads: 1,
        observation_noise: false,
        ..Default::default()
    };
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    env.reset(7, true);
    // Large, varied actions shake the robots off the default pose: tilted,
    // turning, joints moving.
    let actions: Vec<f32> = (0..num_envs * NUM_JOINTS)
        .map(|k| (k as f32 * 0.37).sin() * 1.5)
        .collect();
    for _ in 0..40 {
        env.step(&actions);
    }
    let builder = ObservationBuilder::new(&deploy_config(&cfg, true)).unwrap();
    let (mut tilt, mut spin, mut joint_speed, mut command) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for i in 0..num_envs {
        let s = low_state(&env, i);
        let c = env.command(i).map(|x| x as f32);
        let last_action = env.last_action(i).map(|x| x as f32);
        let mut ours = [0.0f32; OBS_DIM];
        builder.build(
            &s,
            VelocityCommand {
                vx: c[0],
                vy: c[1],
                wz: c[2],
            },
            &last_action,
            &mut ours,
        );
        let theirs = &env.buffers().obs[i * OBS_DIM..(i + 1) * OBS_DIM];
        for k in 0..OBS_DIM {
            assert!(
                (ours[k] - theirs[k]).abs() < 1e-6,
                "env {i}, observation element {k}: runtime {} vs env {}",
                ours[k],
                theirs[k]
            );
        }
        tilt = tilt.max(theirs[3].abs().max(theirs[4].abs()));
        spin = spin.max(theirs[0..3].iter().fold(0.0, |m, v| m.max(v.abs())));
        joint_speed = joint_speed.max(theirs[21..33].iter().fold(0.0, |m, v| m.max(v.abs())));
        command = command.max(c.iter().fold(0.0, |m, v| m.max(v.abs())));
    }
    // Nothing compared was trivially zero.
    assert!(tilt > 0.01, "no robot tilted ({tilt})");
    assert!(spin > 0.01, "no robot turned ({spin})");
    assert!(joint_speed > 0.01, "no joint moved ({joint_speed})");
    assert!(command > 0.01, "every command was zero ({command})");
}

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../randpol-deploy/tests/fixtures/deploy.toml"
);
const FIXTURE_HEADER: &str = "# The Go2 deploy file `randpol export` writes for the default task \
(normalizer folded in); randpol-go2's tests/deploy_runtime.rs checks it against the exporter.\n";

/// The runtime's tests read a deploy file without the exporter (which needs
/// MuJoCo); this keeps theirs from drifting from the real one. Set
/// RANDPOL_BLESS=1 to rewrite it after a deliberate format change.
#[test]
fn the_runtime_fixture_is_what_export_writes() {
    let d = deploy_config(&Go2TaskConfig::default(), true);
    let want = annotate_toml(&toml::to_string(&d).unwrap());
    if std::env::var_os("RANDPOL_BLESS").is_some() {
        std::fs::write(FIXTURE, format!("{FIXTURE_HEADER}{want}")).unwrap();
    }
    let text = std::fs::read_to_string(FIXTURE).unwrap();
    let body = text
        .strip_prefix(FIXTURE_HEADER)
        .expect("the fixture's header");
    assert_eq!(
        body, want,
        "{FIXTURE} differs from export's deploy.toml; rerun with RANDPOL_BLESS=1"
    );
}
