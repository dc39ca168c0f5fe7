//! What the person at the robot asks for, whatever device it came from:
//! the keyboard reader produces these, and a test or a scripted run can
//! feed them to the controller directly. (The gamepad arrives inside
//! `LowState` and is decoded by the controller itself.)

use crate::command::CommandStep;
use crate::state_machine::Request;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputEvent {
    /// A mode change (keyboard: f stand, v walk, b passive).
    Request(Request),
    /// A velocity command step (w/s forward, arrows yaw rate, space stop).
    Command(CommandStep),
    /// Leave: go to damping and stay there (Ctrl-C; in the terminal's raw
    /// mode it arrives as a key, not as a signal).
    Quit,
}
