//! A simulated Unitree Go2 that speaks the robot's low-level protocol (in
//! progress): its options, the scripted gamepad and the wall-clock pacer.

pub mod gamepad_script;
pub mod options;
pub mod pacer;

pub use gamepad_script::{DEFAULT_HOLD_S, GamepadEvent, GamepadScript};
pub use options::{MAX_LATENCY_MS, Payload, SensorNoise, SimOptions, StartPose, Terrain};
pub use pacer::{PaceTick, Pacer};

#[cfg(test)]
mod gamepad_script_tests;
