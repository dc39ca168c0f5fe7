//! A simulated Unitree Go2 that speaks the robot's low-level protocol, in
//! the manner of Unitree's unitree_mujoco simulator: the project's own Go2
//! model (randpol-go2's MJCF, the one policies are trained on) in MuJoCo
//! at a 1 ms physics step, or a Go2 MJCF of the user's own
//! ([`SimOptions::model`], see [`model`]), taking `LowCmd` motor commands and reporting
//! `LowState` and `SportModeState`, with a scripted gamepad. This crate is
//! the stepping core only: no network. A transport moves the messages
//! (`rt/lowcmd` in, `rt/lowstate` and `rt/sportmodestate` out) and paces
//! the loop; [`Pacer`] helps with the pacing.
//!
//! # The loop
//! One iteration per millisecond, whatever its pace:
//!
//! ```
//! use randpol_go2_sdk::{LowCmd, LowState, SportModeState, motor};
//! use randpol_sim::{SimOptions, SimRobot};
//!
//! let mut sim = SimRobot::new(SimOptions::default())?;
//! let (mut state, mut sport) = (LowState::default(), SportModeState::default());
//! let mut cmd = LowCmd::stop();
//! for m in 0..motor::NUM_LEG_MOTORS {
//!     cmd.motor_cmd[m].kd = 3.0; // Unitree RL Lab's Passive: damping only
//!     cmd.motor_cmd[m].q = 0.0;
//!     cmd.motor_cmd[m].dq = 0.0;
//! }
//! cmd.fill_crc();
//! for _ in 0..10 {
//!     // every LowCmd received since the last iteration (a bad CRC is dropped):
//!     sim.apply_command(&cmd);
//!     sim.step(); // 1 ms
//!     sim.write_state(&mut state); // publish on rt/lowstate
//!     sim.write_sport_state(&mut sport); // publish on rt/sportmodestate
//!     // pacer.wait(); // to run on wall-clock time
//! }
//! assert!(state.crc_ok());
//! assert_eq!(state.tick, 10);
//! # Ok::<(), String>(())
//! ```
//!
//! # The motor law
//! Each physics step, for each of the 12 leg motors (SDK order FR FL RR RL
//! x hip thigh calf), from the command the motor holds and the joint's
//! position `q` and velocity `dq` at the start of the step:
//!
//! `tau = tau_ff + kp (q* - q) + kd (dq* - dq)`
//!
//! clipped to the motor's torque limit (23.7 N m hip and thigh, 45.43 N m
//! calf) and, with `torque_speed_curve`, to the Go2HV torque-speed curve,
//! through the same function training clips its torques with
//! (`randpol_go2::env::PdActuator::clip`). A command holds until the next
//! one takes effect: the motor keeps running its law on the last command
//! at every step (as the motor's own controller does between frames), so
//! 500 Hz commands drive it as well as 1 kHz ones. Before the first
//! command the motors apply no torque.
//!
//! # What `LowState` carries
//! Filled: `motor_state[0..12]` `q`, `dq`, `tau_est` (the torque applied
//! in the last step); `imu_state` `quaternion` (w, x, y, z), `gyroscope`,
//! `accelerometer`, `rpy`; `foot_force` (ground normal force per foot in
//! newtons, rounded, SDK leg order FR FL RR RL); `tick` (ms of simulated
//! time); `wireless_remote` (the gamepad); `crc`. Sensor noise, when set,
//! is on the motor, IMU and foot-force values only. Left as the caller's
//! `LowState` holds them (zero by default): `head`, `level_flag`, `sn`,
//! `version`, motor `mode`, `ddq`, the raw values, temperatures and
//! `lost`, the IMU temperature, `bms_state`, `foot_force_est`, power,
//! fans. `SportModeState` gets `position` and `velocity` (of the IMU site,
//! world frame, no noise), `stamp`, `imu_state` and `foot_force`.
//!
//! # Where it differs from unitree_mujoco
//! - The model is this project's Go2 (its contacts, solver and joint
//!   friction as training uses them), stepped at 1 ms instead of the
//!   model default 2 ms, one step per bridge tick rather than two threads.
//! - A command whose CRC fails is dropped and counted (unitree_mujoco does
//!   not check). Latency, sensor noise, ground friction, payload, joint
//!   damping and dry friction, a Kp scale and a push are options.
//! - The stop sentinels (`PosStopF`, `VelStopF`) as targets switch their
//!   term off instead of entering the law as numbers.
//! - The torque limit is training's (with the optional torque-speed curve),
//!   not just the actuators' control range.
//! - Joint q/dq and orientation are read after the step (unitree_mujoco's
//!   sensors lag one physics step); `foot_force` is filled (in newtons; the
//!   real robot's unit is undocumented), and so is `wireless_remote` from
//!   the script.
//! - Only flat ground so far.

pub mod bridge;
mod command_queue;
pub mod gamepad_script;
pub mod model;
pub mod options;
pub mod pacer;
pub mod protocol;
pub mod robot;

pub use bridge::{BaseSample, BridgeConfig, BridgeReport, run_bridge};
pub use command_queue::LegCommand;
pub use gamepad_script::{DEFAULT_HOLD_S, GamepadEvent, GamepadScript};
pub use model::{DEFAULT_PHYSICS_STEP_MS, SimIds, sim_xml};
pub use options::{
    MAX_KP_SCALE, MAX_LATENCY_MS, Payload, Push, SensorNoise, SimOptions, StartPose, Terrain,
};
pub use pacer::{PaceTick, Pacer};
pub use protocol::{Protocol, ProtocolTable, SegmentScore};
pub use robot::{SimData, SimRobot, SimStats, rpy};

#[cfg(test)]
mod gamepad_script_tests;
#[cfg(test)]
mod tests;
