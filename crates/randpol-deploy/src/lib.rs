//! The Go2 robot-side runtime logic, without the network: what `randpol
//! deploy` runs between receiving a `LowState` and sending a `LowCmd`.
//!
//! - [`Controller`] ([`controller`]): one tick per control period; it ties
//!   the rest together.
//! - [`state_machine`]: Unitree RL Lab's Passive / FixStand / Walk states
//!   and the Damping state of the safety rules, driven by the gamepad and
//!   by [`InputEvent`]s.
//! - [`safety`]: the rules that send the robot to Damping, the joint-limit
//!   clamp, and the check that nobody else commands the robot.
//! - [`observation`]: the policy input from a `LowState`, as the deploy
//!   file lays it out.
//! - [`command`]: the velocity command from the sticks or the keys.
//! - [`policy`]: `policy.onnx` under tract, behind the [`Policy`] trait.
//! - [`log`]: the 50 Hz CSV log.
//! - [`keyboard`]: the terminal's keys as [`InputEvent`]s.
//!
//! The deploy file itself (`deploy.toml`) is read by
//! [`randpol_go2_sdk::DeployConfig::load`]; the transport is behind
//! [`randpol_go2_sdk::transport`]'s traits.

pub mod command;
pub mod controller;
pub mod input;
pub mod keyboard;
pub mod log;
pub mod observation;
pub mod policy;
pub mod safety;
pub mod state_machine;

#[cfg(test)]
mod test_support;

pub use command::{CommandConfig, CommandStep, VelocityCommand};
pub use controller::{Controller, ControllerConfig, Counters, Event, InvalidDeploy};
pub use input::InputEvent;
pub use log::{CsvLog, LogRecord};
pub use observation::ObservationBuilder;
pub use policy::{OnnxPolicy, Policy, PolicyError};
pub use safety::{LOWCMD_LISTEN, SafetyConfig, lowcmd_taken};
pub use state_machine::{Cause, Mode, Request, Transition};
