//! The velocity command the policy is asked to follow, from the gamepad's
//! sticks or from the keyboard, whichever was used last.
//!
//! Unitree RL Lab's deploy reads the command straight off the sticks as
//! `(ly, -lx, -rx)` (forward, left, counter-clockwise positive), clamped to
//! the ranges the policy was trained on and not rescaled. A keyboard has no
//! resting position, so its keys step the command instead. Mixing the two
//! needs an owner: sticks that leave their dead zone take the command over,
//! and from then on their centre means "stop"; a key press hands it to the
//! keyboard, which steps from whatever the command was.

use randpol_go2_sdk::{DeployConfig, Gamepad};

/// Forward (m/s), left (m/s) and yaw rate (rad/s, counter-clockwise), the
/// policy's `velocity_commands`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityCommand {
    pub vx: f32,
    pub vy: f32,
    pub wz: f32,
}

impl VelocityCommand {
    pub const ZERO: VelocityCommand = VelocityCommand {
        vx: 0.0,
        vy: 0.0,
        wz: 0.0,
    };

    pub fn as_array(self) -> [f32; 3] {
        [self.vx, self.vy, self.wz]
    }
}

/// A keyboard change to the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandStep {
    Faster,
    Slower,
    TurnLeft,
    TurnRight,
    Stop,
}

/// How the inputs turn into a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandConfig {
    /// Stick values within this of 0 count as centred (read as 0): a real
    /// stick rarely rests at exactly 0, and the robot should then stand.
    pub stick_deadzone: f32,
    /// What one forward/backward key press adds to vx (m/s). 0.25 reaches
    /// each forward command of the paper's hardware protocol exactly.
    pub key_vx_step: f32,
    /// What one turn key press adds to wz (rad/s).
    pub key_wz_step: f32,
}

impl Default for CommandConfig {
    fn default() -> Self {
        CommandConfig {
            stick_deadzone: 0.05,
            key_vx_step: 0.25,
            key_wz_step: 0.25,
        }
    }
}

/// Which input set the command last.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandSource {
    Sticks,
    Keyboard,
}

/// The command and who owns it, clamped to a deploy file's ranges.
#[derive(Debug, Clone)]
pub struct CommandInput {
    config: CommandConfig,
    lo: [f32; 3],
    hi: [f32; 3],
    command: VelocityCommand,
    source: CommandSource,
}

impl CommandInput {
    pub fn new(deploy: &DeployConfig, config: CommandConfig) -> CommandInput {
        let ranges = [deploy.lin_vel_x, deploy.lin_vel_y, deploy.ang_vel_z];
        CommandInput {
            config,
            lo: ranges.map(|r| r[0] as f32),
            hi: ranges.map(|r| r[1] as f32),
            command: VelocityCommand::ZERO,
            source: CommandSource::Keyboard,
        }
    }

    pub fn command(&self) -> VelocityCommand {
        self.command
    }

    pub fn source(&self) -> CommandSource {
        self.source
    }

    /// Reads a new gamepad sample: sticks out of their dead zone take the
    /// command over; while they own it, it follows them (centre = zero).
    pub fn on_gamepad(&mut self, pad: &Gamepad) {
        let dz = self.config.stick_deadzone;
        let live = |v: f32| {
            if v.is_finite() && v.abs() > dz {
                v
            } else {
                0.0
            }
        };
        let (ly, lx, rx) = (live(pad.ly), live(pad.lx), live(pad.rx));
        if ly != 0.0 || lx != 0.0 || rx != 0.0 {
            self.source = CommandSource::Sticks;
        }
        if self.source == CommandSource::Sticks {
            self.set([ly, -lx, -rx]);
        }
    }

    /// Applies a key press; the keyboard owns the command from then on.
    pub fn on_key(&mut self, step: CommandStep) {
        self.source = CommandSource::Keyboard;
        let [vx, vy, wz] = self.command.as_array();
        let (sv, sw) = (self.config.key_vx_step, self.config.key_wz_step);
        self.set(match step {
            CommandStep::Faster => [vx + sv, vy, wz],
            CommandStep::Slower => [vx - sv, vy, wz],
            CommandStep::TurnLeft => [vx, vy, wz + sw],
            CommandStep::TurnRight => [vx, vy, wz - sw],
            CommandStep::Stop => [0.0; 3],
        });
    }

    fn set(&mut self, v: [f32; 3]) {
        // `+ 0.0` turns a negated centred stick (-0.0) into 0.0, which the
        // log and the event lines would otherwise print as "-0".
        let c: [f32; 3] = std::array::from_fn(|k| v[k].clamp(self.lo[k], self.hi[k]) + 0.0);
        self.command = VelocityCommand {
            vx: c[0],
            vy: c[1],
            wz: c[2],
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::go2_deploy;

    fn pad(lx: f32, ly: f32, rx: f32) -> Gamepad {
        Gamepad {
            lx,
            ly,
            rx,
            ..Gamepad::default()
        }
    }

    fn cmd(vx: f32, vy: f32, wz: f32) -> VelocityCommand {
        VelocityCommand { vx, vy, wz }
    }

    #[test]
    fn keys_step_the_command_within_its_ranges() {
        let mut c = CommandInput::new(&go2_deploy(), CommandConfig::default());
        assert_eq!(c.command(), VelocityCommand::ZERO);
        c.on_key(CommandStep::Faster);
        c.on_key(CommandStep::Faster);
        c.on_key(CommandStep::Slower);
        c.on_key(CommandStep::TurnLeft);
        assert_eq!(c.command(), cmd(0.25, 0.0, 0.25));
        for _ in 0..6 {
            c.on_key(CommandStep::Faster);
            c.on_key(CommandStep::TurnRight);
        }
        // vx up to 1 m/s, wz down to -1 rad/s (the fixture's ranges).
        assert_eq!(c.command(), cmd(1.0, 0.0, -1.0));
        for _ in 0..6 {
            c.on_key(CommandStep::Slower);
        }
        assert_eq!(c.command().vx, 0.0, "no backward walking: vx >= 0");
        c.on_key(CommandStep::Stop);
        assert_eq!(c.command(), VelocityCommand::ZERO);
    }

    #[test]
    fn sticks_take_over_out_of_their_dead_zone_and_keys_take_back() {
        let mut d = go2_deploy();
        d.lin_vel_y = [-0.4, 0.4];
        let mut c = CommandInput::new(&d, CommandConfig::default());
        c.on_key(CommandStep::Faster);
        // A resting stick inside the dead zone leaves the keyboard's command.
        c.on_gamepad(&pad(0.01, -0.04, 0.03));
        assert_eq!(
            (c.command().vx, c.source()),
            (0.25, CommandSource::Keyboard)
        );
        // (ly, -lx, -rx), clamped: vy to 0.4, wz to -1.
        c.on_gamepad(&pad(-0.9, 0.7, 1.5));
        assert_eq!(c.command(), cmd(0.7, 0.4, -1.0));
        assert_eq!(c.source(), CommandSource::Sticks);
        c.on_gamepad(&pad(0.2, 0.3, -0.5));
        assert_eq!(c.command(), cmd(0.3, -0.2, 0.5));
        // Back to centre: the sticks still own the command, now zero.
        c.on_gamepad(&pad(0.0, 0.0, 0.0));
        assert_eq!(c.command(), VelocityCommand::ZERO);
        c.on_key(CommandStep::TurnLeft);
        c.on_gamepad(&pad(0.0, 0.0, 0.0));
        assert_eq!(c.command(), cmd(0.0, 0.0, 0.25));
        // A NaN stick (a broken packet that passed its CRC) reads as centred.
        c.on_gamepad(&pad(f32::NAN, f32::NAN, f32::NAN));
        assert_eq!(c.command(), cmd(0.0, 0.0, 0.25));
    }
}
