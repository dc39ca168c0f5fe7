//! The gamepad, as it arrives in `LowState::wireless_remote` (40 bytes) or
//! as the [`WirelessController`] message.
//!
//! `wireless_remote` layout (little-endian):
//!
//! | bytes | content |
//! |---|---|
//! | 0-1 | header (zero in the simulator) |
//! | 2-3 | buttons, a `u16` in the bit order of [`Buttons`] |
//! | 4-7 | `lx` (f32) |
//! | 8-11 | `rx` |
//! | 12-15 | `ry` |
//! | 16-19 | `l2`, the analog left trigger (the simulators leave it 0) |
//! | 20-23 | `ly` |
//! | 24-39 | unused |
//!
//! Sticks run -1..1, right and up positive (the simulator negates the
//! joystick's raw y axes to get "up = +1"). The unitree_rl_lab deploy
//! turns them into the velocity command `(ly, -lx, -rx)` and reads its
//! `LT`/`RT` triggers from the [`Buttons::L2`]/[`Buttons::R2`] bits.

use crate::msg::WirelessController;
use std::fmt;
use std::ops::{BitAnd, BitOr};

/// Pressed buttons as a bit set; the same bits as `WirelessController::keys`.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Buttons(pub u16);

impl Buttons {
    pub const NONE: Buttons = Buttons(0);
    pub const R1: Buttons = Buttons(1 << 0);
    pub const L1: Buttons = Buttons(1 << 1);
    pub const START: Buttons = Buttons(1 << 2);
    pub const SELECT: Buttons = Buttons(1 << 3);
    pub const R2: Buttons = Buttons(1 << 4);
    pub const L2: Buttons = Buttons(1 << 5);
    pub const F1: Buttons = Buttons(1 << 6);
    pub const F2: Buttons = Buttons(1 << 7);
    pub const A: Buttons = Buttons(1 << 8);
    pub const B: Buttons = Buttons(1 << 9);
    pub const X: Buttons = Buttons(1 << 10);
    pub const Y: Buttons = Buttons(1 << 11);
    pub const UP: Buttons = Buttons(1 << 12);
    pub const RIGHT: Buttons = Buttons(1 << 13);
    pub const DOWN: Buttons = Buttons(1 << 14);
    pub const LEFT: Buttons = Buttons(1 << 15);

    /// Every button with its name, in bit order.
    pub const NAMED: [(&'static str, Buttons); 16] = [
        ("R1", Self::R1),
        ("L1", Self::L1),
        ("Start", Self::START),
        ("Select", Self::SELECT),
        ("R2", Self::R2),
        ("L2", Self::L2),
        ("F1", Self::F1),
        ("F2", Self::F2),
        ("A", Self::A),
        ("B", Self::B),
        ("X", Self::X),
        ("Y", Self::Y),
        ("Up", Self::UP),
        ("Right", Self::RIGHT),
        ("Down", Self::DOWN),
        ("Left", Self::LEFT),
    ];

    /// Whether every button in `other` is pressed.
    pub const fn contains(self, other: Buttons) -> bool {
        self.0 & other.0 == other.0
    }

    /// The buttons pressed now but not in `previous` (rising edges).
    pub const fn pressed_since(self, previous: Buttons) -> Buttons {
        Buttons(self.0 & !previous.0)
    }

    /// The buttons released since `previous` (falling edges).
    pub const fn released_since(self, previous: Buttons) -> Buttons {
        Buttons(previous.0 & !self.0)
    }
}

impl BitOr for Buttons {
    type Output = Buttons;
    fn bitor(self, rhs: Buttons) -> Buttons {
        Buttons(self.0 | rhs.0)
    }
}

impl BitAnd for Buttons {
    type Output = Buttons;
    fn bitand(self, rhs: Buttons) -> Buttons {
        Buttons(self.0 & rhs.0)
    }
}

impl fmt::Debug for Buttons {
    /// `Buttons(L2 | A)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Buttons(")?;
        let mut first = true;
        for (name, b) in Self::NAMED {
            if self.contains(b) {
                if !first {
                    f.write_str(" | ")?;
                }
                f.write_str(name)?;
                first = false;
            }
        }
        f.write_str(")")
    }
}

/// The decoded gamepad.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Gamepad {
    pub buttons: Buttons,
    pub lx: f32,
    pub ly: f32,
    pub rx: f32,
    pub ry: f32,
    /// Analog left trigger; only `wireless_remote` carries it.
    pub l2: f32,
}

/// Byte offsets inside `wireless_remote`.
const BUTTONS_AT: usize = 2;
const LX_AT: usize = 4;
const RX_AT: usize = 8;
const RY_AT: usize = 12;
const L2_AT: usize = 16;
const LY_AT: usize = 20;

impl Gamepad {
    /// Decodes `LowState::wireless_remote` (or `LowCmd`'s field of the same
    /// layout). The floats are taken as they are, not range-checked.
    pub fn from_wireless_remote(bytes: &[u8; 40]) -> Gamepad {
        let f = |at: usize| {
            f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
        };
        Gamepad {
            buttons: Buttons(u16::from_le_bytes([
                bytes[BUTTONS_AT],
                bytes[BUTTONS_AT + 1],
            ])),
            lx: f(LX_AT),
            ly: f(LY_AT),
            rx: f(RX_AT),
            ry: f(RY_AT),
            l2: f(L2_AT),
        }
    }

    /// The 40 bytes a simulator would put into `wireless_remote` (header
    /// and unused bytes zero).
    pub fn to_wireless_remote(&self) -> [u8; 40] {
        let mut out = [0u8; 40];
        out[BUTTONS_AT..BUTTONS_AT + 2].copy_from_slice(&self.buttons.0.to_le_bytes());
        for (at, v) in [
            (LX_AT, self.lx),
            (RX_AT, self.rx),
            (RY_AT, self.ry),
            (L2_AT, self.l2),
            (LY_AT, self.ly),
        ] {
            out[at..at + 4].copy_from_slice(&v.to_le_bytes());
        }
        out
    }

    /// From the `rt/wirelesscontroller` message (no analog trigger: `l2` is 0).
    pub fn from_wireless_controller(msg: &WirelessController) -> Gamepad {
        Gamepad {
            buttons: Buttons(msg.keys),
            lx: msg.lx,
            ly: msg.ly,
            rx: msg.rx,
            ry: msg.ry,
            l2: 0.0,
        }
    }

    /// Whether every button in `b` is pressed.
    pub fn pressed(&self, b: Buttons) -> bool {
        self.buttons.contains(b)
    }
}
