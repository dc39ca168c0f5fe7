//! Where does sim2sim's forward-velocity error come from? One exported
//! policy, the same forward commands, three ways:
//!
//! 1. **train env**: the training env itself (0.005 s physics, the PD law
//!    every physics step, the policy every 4 steps), randomization and
//!    observation noise off, each env holding one command;
//! 2. **sim lockstep**: `randpol sim`'s robot (1 kHz physics, the motor law
//!    every 1 ms) driven by `randpol deploy`'s controller at 500 Hz on the
//!    simulated clock, through the hardware protocol's gamepad script, with
//!    no DDS and no wall clock in between;
//! 3. the same at a physics step of 2 ms (unitree_mujoco's C++ simulator)
//!    and 5 ms (training's), `SimOptions::physics_step_ms`.
//!
//! Nothing here is timed, so a busy machine gives the same numbers.
//!
//! ```text
//! cargo run --release -p randpol-sim --example tracking_probe -- assets/policies/go2-flat-randpol/exported
//! ```

use randpol_core::env::VecEnv;
use randpol_deploy::{Controller, ControllerConfig, OnnxPolicy, Policy};
use randpol_go2::{Go2TaskConfig, Go2VecEnv};
use randpol_go2_sdk::{DeployConfig, LowState};
use randpol_sim::{BaseSample, Protocol, SimOptions, SimRobot};
use std::path::PathBuf;
use std::time::Duration;

const COMMANDS: [f64; 4] = [0.25, 0.5, 0.75, 1.0];

fn main() {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .expect("usage: tracking_probe EXPORT_DIR"),
    );
    let deploy = DeployConfig::load(dir.join("deploy.toml")).expect("deploy.toml");
    let load = || OnnxPolicy::load(dir.join("policy.onnx"), deploy.observation.dim).unwrap();

    println!(
        "| setup | {} |",
        COMMANDS.map(|c| format!("vx {c}")).join(" | ")
    );
    println!("|---|---|---|---|---|");
    let train = train_env(&mut load(), true);
    row("train env, torque-speed curve", &train);
    let train = train_env(&mut load(), false);
    row("train env, no torque-speed curve", &train);
    for step_ms in [1, 2, 5] {
        let measured = sim_lockstep(&deploy, load(), step_ms);
        row(
            &format!("sim lockstep, physics step {step_ms} ms"),
            &measured,
        );
    }
}

fn row(name: &str, v: &[f64]) {
    println!(
        "| {name} | {} |",
        v.iter()
            .map(|x| format!("{x:.3}"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
}

/// Mean body-frame forward velocity over seconds 5-10 of each command.
fn train_env(policy: &mut OnnxPolicy, torque_speed_curve: bool) -> Vec<f64> {
    let mut cfg = Go2TaskConfig {
        num_envs: COMMANDS.len(),
        threads: 1,
        observation_noise: false,
        torque_speed_curve,
        ..Default::default()
    };
    cfg.randomization.switch_off();
    let c = &mut cfg.commands;
    c.curriculum = false;
    c.standing_fraction = 0.0;
    c.lin_vel_x_init = [0.0, 1.0];
    c.resampling_time_s = 100.0;
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    env.reset(1, false);
    for (i, &vx) in COMMANDS.iter().enumerate() {
        env.set_command(i, [vx, 0.0, 0.0]);
    }
    env.refresh_observations();
    let (obs_dim, act_dim) = (env.spec().obs_dim, env.spec().action_dim);
    let mut actions = vec![0.0f32; COMMANDS.len() * act_dim];
    let mut sums = vec![0.0; COMMANDS.len()];
    let steps = (10.0 / env.step_dt()).round() as usize;
    let mut counted = 0;
    for k in 0..steps {
        let obs = env.buffers().obs.clone();
        for i in 0..COMMANDS.len() {
            policy
                .act(
                    &obs[i * obs_dim..(i + 1) * obs_dim],
                    &mut actions[i * act_dim..(i + 1) * act_dim],
                )
                .unwrap();
        }
        env.step(&actions);
        if k * 2 >= steps {
            counted += 1;
            for (i, s) in sums.iter_mut().enumerate() {
                let ids = env.ids();
                let d = env.data(i);
                let (qp, qv) = (d.qpos(), d.qvel());
                let (a, v) = (ids.root_qpos_adr, ids.root_dof_adr);
                let q = [qp[a + 3], qp[a + 4], qp[a + 5], qp[a + 6]];
                let vel = randpol_go2::env::rotate_inverse(q, [qv[v], qv[v + 1], qv[v + 2]]);
                *s += vel[0];
            }
        }
    }
    sums.iter().map(|s| s / counted as f64).collect()
}

/// The hardware protocol's forward commands on the simulated robot with a
/// physics step of `step_ms`, stepped as the bridge steps it (a 1 ms clock:
/// physics whenever it is behind, a state every millisecond) and the
/// controller ticking every 2 ms as `randpol deploy` does.
fn sim_lockstep<P: Policy>(deploy: &DeployConfig, policy: P, step_ms: u32) -> Vec<f64> {
    let opts = SimOptions {
        torque_speed_curve: true,
        start: randpol_sim::StartPose::Lying,
        physics_step_ms: Some(step_ms),
        ..SimOptions::default()
    };
    let mut sim = SimRobot::new(opts).unwrap();
    let mut controller = Controller::new(deploy, policy, ControllerConfig::default()).unwrap();
    let protocol = Protocol::hardware();
    let script = protocol.script();
    let mut state = LowState::default();
    let mut first: Option<u64> = None;
    let mut samples = Vec::new();
    let end_ms = (protocol.duration() * 1000.0) as u64;
    for clock_ms in 0.. {
        if sim.tick() <= clock_ms {
            let script_ms = first.map(|t0| sim.tick() - t0);
            if let Some(ms) = script_ms {
                sim.set_gamepad(script.gamepad_at_ms(ms));
            }
            sim.step();
            if let Some(ms) = script_ms {
                if ms.is_multiple_of(20) {
                    samples.push(BaseSample {
                        t: ms as f64 / 1000.0,
                        vel_body: sim.base_lin_vel_body(),
                        yaw_rate: sim.yaw_rate(),
                        height: sim.base_position()[2],
                        fallen: sim.fallen(),
                    });
                }
                if ms >= end_ms {
                    break;
                }
            }
        }
        sim.write_state(&mut state);
        if clock_ms.is_multiple_of(2) {
            let now = Duration::from_millis(clock_ms);
            if let Some(cmd) = controller.tick(now, Some(&state), &[]) {
                sim.apply_command(cmd);
                first.get_or_insert(sim.tick());
            }
        }
    }
    let table = protocol.evaluate(&samples);
    assert!(!table.fell, "the robot fell");
    table
        .rows
        .iter()
        .filter(|r| r.wz_cmd == 0.0)
        .map(|r| r.vx)
        .collect()
}
