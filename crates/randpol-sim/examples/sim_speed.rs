//! How fast the simulated robot runs on one core: a 1 kHz bridge loop
//! (command in, step, `LowState` and `SportModeState` out) as fast as it
//! goes, holding the standing pose, against the bare physics step.
//!
//! `cargo run --release -p randpol-sim --example sim_speed [-- SECONDS]`
//! (simulated seconds, default 20).

use std::time::Instant;

use randpol_go2_sdk::{LowCmd, LowState, SportModeState, motor};
use randpol_sim::{SimOptions, SimRobot};

fn main() -> Result<(), String> {
    let secs: f64 = match std::env::args().nth(1) {
        Some(a) => a.parse().map_err(|e| format!("SECONDS: {e}"))?,
        None => 20.0,
    };
    let steps = (secs * 1000.0) as u64;
    let mut cmd = LowCmd::stop();
    for m in 0..motor::NUM_LEG_MOTORS {
        let c = &mut cmd.motor_cmd[m];
        c.q = [0.0, 0.8, -1.5][m % 3];
        c.dq = 0.0;
        c.kp = 60.0;
        c.kd = 5.0;
    }
    cmd.fill_crc();

    let mut sim = SimRobot::new(SimOptions::default())?;
    let (mut state, mut sport) = (LowState::default(), SportModeState::default());
    let t0 = Instant::now();
    for _ in 0..steps {
        sim.apply_command(&cmd);
        sim.step();
        sim.write_state(&mut state);
        sim.write_sport_state(&mut sport);
    }
    let bridge = t0.elapsed().as_secs_f64();

    // The floor under it: the same model and state, the same PD written
    // straight into ctrl, then MuJoCo's own mj_step; no command queue,
    // limits, contact readout, sensors or messages.
    let mut data = sim.data().clone();
    let ids = sim.ids().clone();
    let pose = randpol_go2::DEFAULT_POSE;
    let t0 = Instant::now();
    for _ in 0..steps {
        for (j, &target) in pose.iter().enumerate() {
            let q = data.qpos()[ids.joint_qpos_adr[j]];
            let dq = data.qvel()[ids.joint_dof_adr[j]];
            data.ctrl_mut()[ids.actuators[j]] = 60.0 * (target - q) - 5.0 * dq;
        }
        data.step();
    }
    let bare = t0.elapsed().as_secs_f64();

    println!(
        "{steps} steps ({secs} s simulated): bridge loop {:.0} steps/s ({:.1} us/step, {:.1}x real time); PD + mj_step floor {:.0} steps/s ({:.1} us/step); base z at the end {:.3} m",
        steps as f64 / bridge,
        bridge / steps as f64 * 1e6,
        steps as f64 / bridge / 1000.0,
        steps as f64 / bare,
        bare / steps as f64 * 1e6,
        sim.base_position()[2],
    );
    Ok(())
}
