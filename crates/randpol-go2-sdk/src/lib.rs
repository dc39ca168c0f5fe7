//! The Unitree Go2 low-level protocol, in pure Rust: the `unitree_go`
//! DDS message types, their wire encoding, the command/state checksum, the
//! stop constants and the gamepad bytes; and `deploy.toml`, the file that
//! tells a robot runtime how a policy was trained ([`deploy_file`]). No DDS
//! and no MuJoCo here; a DDS transport sits behind the [`transport`] traits
//! elsewhere and moves these bytes.
//!
//! What it is built on (all public):
//! - The message types are those of Unitree's `unitree_go` IDL, as
//!   published in unitree_sdk2 (the C++ headers generated from it by
//!   Cyclone DDS 0.10.2, the version on the robot) and, field for field
//!   the same, as the `.msg` files of unitree_ros2. The types are keyless
//!   and `@final`; a peer matches them by their registered type names
//!   ([`Message::TYPE_NAME`]) and the topic names below.
//! - Samples are plain CDR as DDS-XTypes calls XCDR1, little-endian, with
//!   the encapsulation header `00 01 00 00`; this is what Cyclone DDS
//!   writes for these types. XCDR2 would not be the same bytes (it puts a
//!   length in front of each array of structs), so this crate writes and
//!   reads XCDR1 only. See `cdr.rs` for the alignment rules.
//! - The checksum is the word-wise CRC-32 in Unitree's SDK examples,
//!   computed over the zero-padded C struct rather than the CDR bytes (the
//!   two layouts differ: a C struct is padded to its alignment, a CDR
//!   struct is not). See [`unitree_crc32`].
//! - The stop values, header bytes and motor mode come from Unitree's
//!   low-level examples (C++ in unitree_sdk2, Python in
//!   unitree_sdk2_python); the motor order from their joint index tables;
//!   the `wireless_remote` layout from unitree_sdk2's joystick header and
//!   the unitree_mujoco simulator bridge.
//!
//! Not confirmed by any primary source yet, and to be settled by a test
//! against a real Cyclone DDS peer: the byte offsets and sizes as a
//! Cyclone peer produces them (computed here from the rules, not compared
//! with captured bytes), what the robot does with a bad CRC, what motor
//! mode 0 means, and what `BmsCmd::off = 0xA5` does. The `SportModeState`
//! layout is that of Unitree's SDK2 IDL, checked against Unitree's Python
//! SDK classes on Cyclone DDS 0.10.2 (crates/randpol-dds/tests/).
//!
//! ```
//! use randpol_go2_sdk::{LowCmd, LowState, Message};
//!
//! let mut cmd = LowCmd::stop();
//! cmd.motor_cmd[randpol_go2_sdk::motor::FR_THIGH].kp = 20.0;
//! cmd.fill_crc();
//! let mut buf = [0u8; LowCmd::ENCODED_LEN];
//! let n = cmd.encode(&mut buf).unwrap();
//! assert_eq!(n, 812);
//! let back = LowCmd::decode(&buf).unwrap();
//! assert!(back.crc_ok());
//! assert!(LowState::decode(&buf[..100]).is_err());
//! ```

pub mod api;
mod cdr;
mod crc;
pub mod deploy_file;
mod error;
mod gamepad;
mod msg;
pub mod transport;

pub use cdr::{CDR_LE_HEADER, HEADER_LEN, MAX_TRAILING_PADDING};
pub use crc::unitree_crc32;
pub use deploy_file::{
    DeployConfig, DeployFileError, ObservationLayout, ObservationTerm, TermKind,
};
pub use error::{DecodeError, EncodeError};
pub use gamepad::{Buttons, Gamepad};
pub use msg::{
    BmsCmd, BmsState, ImuState, LowCmd, LowState, Message, MotorCmd, MotorState, NUM_MOTORS,
    NUM_PATH_POINTS, PathPoint, SportModeState, TimeSpec, WirelessController,
};
pub use transport::{Sample, SampleReader, SampleWriter, Taken, Transport, TransportError};

/// Commands to the robot (or simulator): [`LowCmd`].
pub const TOPIC_LOWCMD: &str = "rt/lowcmd";
/// State from the robot (or simulator): [`LowState`].
pub const TOPIC_LOWSTATE: &str = "rt/lowstate";
/// A lower-rate copy of [`LowState`] on the robot (rate not documented).
pub const TOPIC_LF_LOWSTATE: &str = "rt/lf/lowstate";
/// [`SportModeState`]; unitree_mujoco publishes the base position and
/// velocity here.
pub const TOPIC_SPORTMODESTATE: &str = "rt/sportmodestate";
/// [`WirelessController`]; unitree_mujoco publishes it only when a gamepad
/// is attached.
pub const TOPIC_WIRELESSCONTROLLER: &str = "rt/wirelesscontroller";

/// DDS domain of the real robot.
pub const DOMAIN_ROBOT: u32 = 0;
/// unitree_mujoco's default DDS domain (its default interface is `lo`).
pub const DOMAIN_UNITREE_MUJOCO: u32 = 1;

/// `LowCmd::head`.
pub const HEAD: [u8; 2] = [0xFE, 0xEF];
/// `level_flag` for joint-level (low-level) control.
pub const LEVEL_FLAG_LOW: u8 = 0xFF;
/// `level_flag` value Unitree names high level.
pub const LEVEL_FLAG_HIGH: u8 = 0xEE;
/// `level_flag` value Unitree names trigger level.
pub const LEVEL_FLAG_TRIGGER: u8 = 0xF0;

/// Position "stop" sentinel for `MotorCmd::q`: no position target.
/// Exactly 2146000000.0 as an f32 (bytes `b9 d2 ff 4e`).
pub const POS_STOP_F: f32 = 2.146e9;
/// Velocity "stop" sentinel for `MotorCmd::dq`: no velocity target.
pub const VEL_STOP_F: f32 = 16000.0;
/// `MotorCmd::mode` that switches a motor to servo (PMSM) mode, used for
/// every motor in Unitree's examples. What mode 0 does is not documented.
pub const MOTOR_MODE_SERVO: u8 = 0x01;

/// `BmsCmd::off` to send: leave the battery alone.
pub const BMS_OFF_KEEP: u8 = 0;
/// The `BmsCmd::off` value Unitree's sources comment as "off"; by that
/// reading it switches the battery off. Never send it from a controller.
pub const BMS_OFF_SWITCH_OFF: u8 = 0xA5;

/// SDK motor indices of the Go2's 12 joints (slots 12..19 are unused):
/// legs FR, FL, RR, RL, each hip, thigh, calf. unitree_mujoco's Go2 model
/// uses the same order for its actuators and sensors.
pub mod motor {
    pub const FR_HIP: usize = 0;
    pub const FR_THIGH: usize = 1;
    pub const FR_CALF: usize = 2;
    pub const FL_HIP: usize = 3;
    pub const FL_THIGH: usize = 4;
    pub const FL_CALF: usize = 5;
    pub const RR_HIP: usize = 6;
    pub const RR_THIGH: usize = 7;
    pub const RR_CALF: usize = 8;
    pub const RL_HIP: usize = 9;
    pub const RL_THIGH: usize = 10;
    pub const RL_CALF: usize = 11;
    /// Motors the Go2 uses, `0..NUM_LEG_MOTORS`.
    pub const NUM_LEG_MOTORS: usize = 12;
}

#[cfg(test)]
mod tests;
