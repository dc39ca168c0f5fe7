//! The `unitree_go::msg::dds_` message types, field for field in wire order.
//!
//! Integer widths follow the DDS IDL that Unitree's SDK is generated from.
//! Where Unitree's ROS 2 `.msg` files declare `int8` for a temperature or
//! an NTC reading, that IDL has an unsigned octet; the bytes on the wire
//! are the same, so these fields are `u8` here (cast with `as i8` to read
//! them signed).

use crate::cdr::{self, wire_struct};
use crate::error::{DecodeError, EncodeError};

/// A `unitree_go` message with a fixed wire layout.
pub trait Message: Sized + Default {
    /// The registered DDS type name (with `::`, ending in `_`); a DDS
    /// peer must use it verbatim, as Unitree's types are matched by name.
    const TYPE_NAME: &'static str;
    /// CDR (XCDR1) body size in bytes, when this is the sample's type.
    const CDR_SIZE: usize;
    /// A whole sample: encapsulation header plus body.
    const ENCODED_LEN: usize = cdr::HEADER_LEN + Self::CDR_SIZE;
    /// `sizeof` of the C struct (the layout the CRC covers).
    const C_SIZE: usize;

    /// Writes header and body into `out[..ENCODED_LEN]` and returns
    /// `ENCODED_LEN`. Does not allocate and does not touch the CRC field:
    /// call `fill_crc` first on [`LowCmd`] and [`LowState`].
    fn encode(&self, out: &mut [u8]) -> Result<usize, EncodeError>;

    /// Decodes a whole sample (header included) into `self`, reusing it.
    /// The sample is checked before any field is written, so on error
    /// `self` is unchanged. Up to 3 bytes of trailing padding are allowed.
    fn decode_into(&mut self, sample: &[u8]) -> Result<(), DecodeError>;

    /// Decodes the body of a sample whose encapsulation header a transport
    /// has already checked to be [`cdr::CDR_LE_HEADER`]'s (DDS hands the
    /// two over separately); otherwise like [`decode_into`](Self::decode_into).
    fn decode_body_into(&mut self, body: &[u8]) -> Result<(), DecodeError>;

    /// Decodes a whole sample (header included).
    fn decode(sample: &[u8]) -> Result<Self, DecodeError> {
        let mut value = Self::default();
        value.decode_into(sample)?;
        Ok(value)
    }

    /// Writes the C struct layout, every padding byte zero, into
    /// `out[..C_SIZE]` and returns `C_SIZE`.
    fn write_c_layout(&self, out: &mut [u8]) -> Result<usize, EncodeError>;
}

macro_rules! message {
    ($($name:ident => $type_name:literal),* $(,)?) => {$(
        impl Message for $name {
            const TYPE_NAME: &'static str = $type_name;
            const CDR_SIZE: usize = cdr::cdr_size::<$name>();
            const C_SIZE: usize = <$name as cdr::Field>::C_SIZE;

            fn encode(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
                cdr::encode(self, out)
            }
            fn decode_into(&mut self, sample: &[u8]) -> Result<(), DecodeError> {
                cdr::decode_into(self, sample)
            }
            fn decode_body_into(&mut self, body: &[u8]) -> Result<(), DecodeError> {
                cdr::decode_body_into(self, body)
            }
            fn write_c_layout(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
                cdr::write_c_layout(self, out)
            }
        }
    )*};
}

/// Number of motor slots in [`LowCmd`] and [`LowState`]; the Go2 uses the
/// first 12 ([`crate::motor`]).
pub const NUM_MOTORS: usize = 20;

wire_struct! {
    /// One motor's command: the motor applies
    /// `tau + kp * (q - q_meas) + kd * (dq - dq_meas)` (as the simulators
    /// model it).
    #[derive(Copy)]
    pub struct MotorCmd {
        /// [`crate::MOTOR_MODE_SERVO`] to drive the motor.
        pub mode: u8,
        /// Position target (rad), or [`crate::POS_STOP_F`].
        pub q: f32,
        /// Velocity target (rad/s), or [`crate::VEL_STOP_F`].
        pub dq: f32,
        /// Feed-forward torque (N m).
        pub tau: f32,
        pub kp: f32,
        pub kd: f32,
        pub reserve: [u32; 3],
    }
}

wire_struct! {
    /// Battery command. Leave `off` at [`crate::BMS_OFF_KEEP`] (0).
    #[derive(Copy)]
    pub struct BmsCmd {
        pub off: u8,
        pub reserve: [u8; 3],
    }
}

wire_struct! {
    /// The low-level command, published on [`crate::TOPIC_LOWCMD`].
    pub struct LowCmd {
        /// [`crate::HEAD`].
        pub head: [u8; 2],
        /// [`crate::LEVEL_FLAG_LOW`] for joint-level control.
        pub level_flag: u8,
        pub frame_reserve: u8,
        pub sn: [u32; 2],
        pub version: [u32; 2],
        pub bandwidth: u16,
        /// Indexed by SDK motor index ([`crate::motor`]).
        pub motor_cmd: [MotorCmd; NUM_MOTORS],
        pub bms_cmd: BmsCmd,
        pub wireless_remote: [u8; 40],
        pub led: [u8; 12],
        pub fan: [u8; 2],
        pub gpio: u8,
        pub reserve: u32,
        /// [`LowCmd::fill_crc`] sets it.
        pub crc: u32,
    }
}

wire_struct! {
    /// The body IMU.
    #[derive(Copy)]
    pub struct ImuState {
        /// Orientation quaternion, `[w, x, y, z]`.
        pub quaternion: [f32; 4],
        /// Angular velocity (rad/s), body frame.
        pub gyroscope: [f32; 3],
        /// Specific force (m/s^2), body frame.
        pub accelerometer: [f32; 3],
        /// Roll, pitch, yaw (rad).
        pub rpy: [f32; 3],
        pub temperature: u8,
    }
}

wire_struct! {
    /// One motor's measured state.
    #[derive(Copy)]
    pub struct MotorState {
        pub mode: u8,
        /// Position (rad).
        pub q: f32,
        /// Velocity (rad/s).
        pub dq: f32,
        /// Acceleration (rad/s^2).
        pub ddq: f32,
        /// Estimated torque (N m).
        pub tau_est: f32,
        pub q_raw: f32,
        pub dq_raw: f32,
        pub ddq_raw: f32,
        pub temperature: u8,
        pub lost: u32,
        pub reserve: [u32; 2],
    }
}

wire_struct! {
    /// Battery state.
    #[derive(Copy)]
    pub struct BmsState {
        pub version_high: u8,
        pub version_low: u8,
        pub status: u8,
        /// State of charge (%).
        pub soc: u8,
        pub current: i32,
        pub cycle: u16,
        pub bq_ntc: [u8; 2],
        pub mcu_ntc: [u8; 2],
        pub cell_vol: [u16; 15],
    }
}

wire_struct! {
    /// The low-level state, on [`crate::TOPIC_LOWSTATE`] (and the
    /// low-rate [`crate::TOPIC_LF_LOWSTATE`]).
    pub struct LowState {
        pub head: [u8; 2],
        pub level_flag: u8,
        pub frame_reserve: u8,
        pub sn: [u32; 2],
        pub version: [u32; 2],
        pub bandwidth: u16,
        pub imu_state: ImuState,
        /// Indexed by SDK motor index ([`crate::motor`]).
        pub motor_state: [MotorState; NUM_MOTORS],
        pub bms_state: BmsState,
        pub foot_force: [i16; 4],
        pub foot_force_est: [i16; 4],
        /// A time counter; unitree_mujoco's C++ simulator sets it to the
        /// simulated time in milliseconds.
        pub tick: u32,
        /// The gamepad; [`crate::Gamepad::from_wireless_remote`] decodes it.
        pub wireless_remote: [u8; 40],
        pub bit_flag: u8,
        pub adc_reel: f32,
        pub temperature_ntc1: u8,
        pub temperature_ntc2: u8,
        /// Battery voltage (V).
        pub power_v: f32,
        /// Battery current (A).
        pub power_a: f32,
        pub fan_frequency: [u16; 4],
        pub reserve: u32,
        /// [`LowState::crc_ok`] checks it.
        pub crc: u32,
    }
}

wire_struct! {
    /// The gamepad as its own topic ([`crate::TOPIC_WIRELESSCONTROLLER`]);
    /// `keys` uses the bit order of [`crate::Buttons`].
    #[derive(Copy)]
    pub struct WirelessController {
        pub lx: f32,
        pub ly: f32,
        pub rx: f32,
        pub ry: f32,
        pub keys: u16,
    }
}

wire_struct! {
    /// A time stamp inside [`SportModeState`].
    #[derive(Copy)]
    pub struct TimeSpec {
        pub sec: i32,
        pub nanosec: u32,
    }
}

wire_struct! {
    /// One point of the sport mode's planned path inside
    /// [`SportModeState`] (`unitree_go::msg::dds_::PathPoint_`).
    #[derive(Copy)]
    pub struct PathPoint {
        /// Time from now at which the body should be here (s).
        pub t_from_start: f32,
        pub x: f32,
        pub y: f32,
        pub yaw: f32,
        pub vx: f32,
        pub vy: f32,
        pub vyaw: f32,
    }
}

/// Number of [`PathPoint`]s at the end of [`SportModeState`].
pub const NUM_PATH_POINTS: usize = 10;

wire_struct! {
    /// The sport-mode (high-level) state on [`crate::TOPIC_SPORTMODESTATE`].
    /// The layout is that of Unitree's SDK2 IDL (its C++ header and its
    /// Python class), which ends in `path_point`; some ROS 2
    /// `SportModeState.msg` copies stop before it, and Unitree's readers
    /// drop a sample of that shorter shape. unitree_mujoco fills only
    /// `position` and `velocity` (of the IMU site, world frame).
    pub struct SportModeState {
        pub stamp: TimeSpec,
        pub error_code: u32,
        pub imu_state: ImuState,
        pub mode: u8,
        pub progress: f32,
        pub gait_type: u8,
        pub foot_raise_height: f32,
        /// World position (m).
        pub position: [f32; 3],
        pub body_height: f32,
        /// World linear velocity (m/s).
        pub velocity: [f32; 3],
        pub yaw_speed: f32,
        pub range_obstacle: [f32; 4],
        pub foot_force: [i16; 4],
        pub foot_position_body: [f32; 12],
        pub foot_speed_body: [f32; 12],
        /// The planned path (zero outside Unitree's sport mode).
        pub path_point: [PathPoint; NUM_PATH_POINTS],
    }
}

message! {
    MotorCmd => "unitree_go::msg::dds_::MotorCmd_",
    BmsCmd => "unitree_go::msg::dds_::BmsCmd_",
    LowCmd => "unitree_go::msg::dds_::LowCmd_",
    ImuState => "unitree_go::msg::dds_::IMUState_",
    MotorState => "unitree_go::msg::dds_::MotorState_",
    BmsState => "unitree_go::msg::dds_::BmsState_",
    LowState => "unitree_go::msg::dds_::LowState_",
    WirelessController => "unitree_go::msg::dds_::WirelessController_",
    SportModeState => "unitree_go::msg::dds_::SportModeState_",
    PathPoint => "unitree_go::msg::dds_::PathPoint_",
    TimeSpec => "unitree_go::msg::dds_::TimeSpec_",
}

impl MotorCmd {
    /// The idle command Unitree's low-level example starts from: servo
    /// mode, the position and velocity stop sentinels, zero gains and
    /// torque (so the motor applies no torque).
    pub fn stop() -> Self {
        Self {
            mode: crate::MOTOR_MODE_SERVO,
            q: crate::POS_STOP_F,
            dq: crate::VEL_STOP_F,
            ..Self::default()
        }
    }
}

impl LowCmd {
    /// A joint-level command with every one of the 20 motors at
    /// [`MotorCmd::stop`], [`crate::HEAD`] and [`crate::LEVEL_FLAG_LOW`],
    /// everything else zero (CRC included: call [`LowCmd::fill_crc`]).
    pub fn stop() -> Self {
        Self {
            head: crate::HEAD,
            level_flag: crate::LEVEL_FLAG_LOW,
            motor_cmd: [MotorCmd::stop(); NUM_MOTORS],
            ..Self::default()
        }
    }
}
