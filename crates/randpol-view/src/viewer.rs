//! The interactive viewer's window and keyboard.
//!
//! The window shows the same frames the videos get (MuJoCo's offscreen
//! renderer, the arrows, the overlay), copied into a plain pixel window
//! (minifb, X11 or Wayland, loaded at run time). Why not mujoco-rs's own
//! viewer: it keeps every key for its own bindings and offers no key
//! callback outside its egui build, and the arrow keys must set the
//! robot's command here.

use minifb::{Key, KeyRepeat, Window, WindowOptions};

use crate::ViewError;

/// What a key asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewerAction {
    /// Up / Down: forward velocity +- [`KeyboardCommand::STEP_VX`].
    Faster,
    Slower,
    /// Left / Right: yaw rate +- [`KeyboardCommand::STEP_WZ`] (left turns
    /// counter-clockwise, positive).
    TurnLeft,
    TurnRight,
    /// Space: the zero command.
    Stop,
    /// R: a new episode.
    Reset,
    /// P: freeze the simulation (the window stays live).
    Pause,
    /// M: a quarter of real time, or back.
    SlowMotion,
    /// F: the current frame to a PNG.
    Screenshot,
    /// Q or Escape.
    Quit,
}

/// The key map, printed when the viewer opens.
pub const KEY_HELP: &str = "keys: Up/Down forward velocity, Left/Right turn, Space stop, R reset, P pause, M slow motion, F screenshot, Q or Esc quit";

/// The action of `key`, if it has one.
pub fn key_action(key: Key) -> Option<ViewerAction> {
    Some(match key {
        Key::Up => ViewerAction::Faster,
        Key::Down => ViewerAction::Slower,
        Key::Left => ViewerAction::TurnLeft,
        Key::Right => ViewerAction::TurnRight,
        Key::Space => ViewerAction::Stop,
        Key::R => ViewerAction::Reset,
        Key::P => ViewerAction::Pause,
        Key::M => ViewerAction::SlowMotion,
        Key::F => ViewerAction::Screenshot,
        Key::Q | Key::Escape => ViewerAction::Quit,
        _ => return None,
    })
}

/// The command the keys steer, within the policy's trained limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyboardCommand {
    pub command: [f64; 3],
    pub vx_limits: [f64; 2],
    pub wz_limits: [f64; 2],
}

impl KeyboardCommand {
    pub const STEP_VX: f64 = 0.1;
    pub const STEP_WZ: f64 = 0.1;

    pub fn new(vx_limits: [f64; 2], wz_limits: [f64; 2]) -> Self {
        Self {
            command: [0.0; 3],
            vx_limits,
            wz_limits,
        }
    }

    /// Applies a command key; true when the command changed.
    pub fn apply(&mut self, action: ViewerAction) -> bool {
        let before = self.command;
        let [vx, _, wz] = &mut self.command;
        // Rounded to the step so repeated presses land on 0.1, 0.2, ...
        let step = |v: f64, d: f64| ((v + d) * 10.0).round() / 10.0;
        match action {
            ViewerAction::Faster => *vx = step(*vx, Self::STEP_VX),
            ViewerAction::Slower => *vx = step(*vx, -Self::STEP_VX),
            ViewerAction::TurnLeft => *wz = step(*wz, Self::STEP_WZ),
            ViewerAction::TurnRight => *wz = step(*wz, -Self::STEP_WZ),
            ViewerAction::Stop => self.command = [0.0; 3],
            _ => {}
        }
        self.command[0] = self.command[0].clamp(self.vx_limits[0], self.vx_limits[1]);
        self.command[2] = self.command[2].clamp(self.wz_limits[0], self.wz_limits[1]);
        self.command != before
    }
}

/// A window showing RGB frames and reporting key presses.
pub struct ViewerWindow {
    window: Window,
    pixels: Vec<u32>,
    width: usize,
    height: usize,
}

impl ViewerWindow {
    pub fn open(title: &str, width: usize, height: usize) -> Result<Self, ViewError> {
        let window = Window::new(title, width, height, WindowOptions::default()).map_err(|e| {
            ViewError(format!(
                "cannot open the viewer's window ({e}): it needs a display (X11 or Wayland; \
                 DISPLAY is {}); on a machine without one, run it under xvfb-run or film with --video",
                std::env::var("DISPLAY").unwrap_or_else(|_| "unset".into())
            ))
        })?;
        Ok(Self {
            window,
            pixels: vec![0; width * height],
            width,
            height,
        })
    }

    pub fn is_open(&self) -> bool {
        self.window.is_open()
    }

    /// Shows `rgb` and returns the actions of the keys pressed since the
    /// last call; the arrow keys repeat while held, the others do not.
    pub fn show(&mut self, rgb: &[u8]) -> Result<Vec<ViewerAction>, ViewError> {
        for (p, c) in self.pixels.iter_mut().zip(rgb.chunks(3)) {
            *p = (u32::from(c[0]) << 16) | (u32::from(c[1]) << 8) | u32::from(c[2]);
        }
        self.window
            .update_with_buffer(&self.pixels, self.width, self.height)
            .map_err(|e| ViewError(format!("the viewer's window: {e}")))?;
        let arrows = [Key::Up, Key::Down, Key::Left, Key::Right];
        let repeated = self
            .window
            .get_keys_pressed(KeyRepeat::Yes)
            .into_iter()
            .filter(|k| arrows.contains(k));
        let once = self
            .window
            .get_keys_pressed(KeyRepeat::No)
            .into_iter()
            .filter(|k| !arrows.contains(k));
        Ok(repeated.chain(once).filter_map(key_action).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_step_the_command_within_its_limits() {
        let mut k = KeyboardCommand::new([0.0, 1.0], [-1.0, 1.0]);
        assert!(k.apply(ViewerAction::Faster));
        assert!(k.apply(ViewerAction::Faster));
        assert_eq!(k.command, [0.2, 0.0, 0.0]);
        assert!(k.apply(ViewerAction::TurnRight));
        assert_eq!(k.command, [0.2, 0.0, -0.1]);
        for _ in 0..20 {
            k.apply(ViewerAction::Faster);
        }
        assert_eq!(k.command[0], 1.0);
        assert!(
            !k.apply(ViewerAction::Faster),
            "at the limit nothing changes"
        );
        assert!(k.apply(ViewerAction::Stop));
        assert_eq!(k.command, [0.0; 3]);
        assert!(
            !k.apply(ViewerAction::Slower),
            "vx stops at its lower limit 0"
        );
        assert!(!k.apply(ViewerAction::Pause));
    }

    #[test]
    fn the_key_map() {
        assert_eq!(key_action(Key::Up), Some(ViewerAction::Faster));
        assert_eq!(key_action(Key::Escape), Some(ViewerAction::Quit));
        assert_eq!(key_action(Key::F), Some(ViewerAction::Screenshot));
        assert_eq!(key_action(Key::A), None);
    }
}
