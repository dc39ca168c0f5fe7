//! Keys from the terminal the runtime runs in, as [`InputEvent`]s: the
//! RANDPOL authors' bindings (f stand, v walk, b passive, w/s forward
//! faster/slower, left/right arrows yaw rate up/down, space stop), plus
//! Ctrl-C to quit.
//!
//! The terminal is put in raw mode (keys arrive one by one, unechoed) and
//! read without blocking; dropping the [`Keyboard`] restores it. Raw mode
//! also turns Ctrl-C into a key rather than SIGINT, so it is mapped to
//! [`InputEvent::Quit`] here, and lines printed meanwhile need `\r\n`.

use std::io::{self, IsTerminal};
use std::time::Duration;

use crossterm::event::{self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use crossterm::terminal;

use crate::command::CommandStep;
use crate::input::InputEvent;
use crate::state_machine::Request;

/// The bindings, for a help line.
pub const KEY_HELP: &str = "f stand | v walk | b passive | w/s faster/slower | \
                            left/right turn | space stop | Ctrl-C quit";

/// The event a key press means, if any.
pub fn map_key(key: &KeyEvent) -> Option<InputEvent> {
    if key.kind == KeyEventKind::Release {
        return None;
    }
    if key.modifiers.contains(KeyModifiers::CONTROL) {
        return matches!(key.code, KeyCode::Char('c' | 'C')).then_some(InputEvent::Quit);
    }
    Some(match key.code {
        KeyCode::Char('f' | 'F') => InputEvent::Request(Request::Stand),
        KeyCode::Char('v' | 'V') => InputEvent::Request(Request::Walk),
        KeyCode::Char('b' | 'B') => InputEvent::Request(Request::Passive),
        KeyCode::Char('w' | 'W') => InputEvent::Command(CommandStep::Faster),
        KeyCode::Char('s' | 'S') => InputEvent::Command(CommandStep::Slower),
        KeyCode::Left => InputEvent::Command(CommandStep::TurnLeft),
        KeyCode::Right => InputEvent::Command(CommandStep::TurnRight),
        KeyCode::Char(' ') => InputEvent::Command(CommandStep::Stop),
        _ => return None,
    })
}

/// The terminal in raw mode, read without blocking.
#[derive(Debug)]
pub struct Keyboard {
    _raw: (),
}

impl Keyboard {
    /// Puts the terminal on stdin into raw mode. Fails when stdin is not a
    /// terminal (a pipe, a test harness, a service).
    pub fn open() -> io::Result<Keyboard> {
        if !io::stdin().is_terminal() {
            return Err(io::Error::other(
                "stdin is not a terminal: keyboard control needs one",
            ));
        }
        terminal::enable_raw_mode()?;
        Ok(Keyboard { _raw: () })
    }

    /// Appends the events of every key pressed since the last call; never
    /// waits.
    pub fn poll_into(&mut self, out: &mut Vec<InputEvent>) -> io::Result<()> {
        while event::poll(Duration::ZERO)? {
            if let Event::Key(key) = event::read()?
                && let Some(e) = map_key(&key)
            {
                out.push(e);
            }
        }
        Ok(())
    }
}

impl Drop for Keyboard {
    fn drop(&mut self) {
        // Nothing to do about a failure while dropping; the shell's `reset`
        // restores the terminal too.
        let _ = terminal::disable_raw_mode();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn press(code: KeyCode) -> KeyEvent {
        KeyEvent::new(code, KeyModifiers::NONE)
    }

    #[test]
    fn the_authors_keys_map_to_their_events() {
        use CommandStep::*;
        let cases = [
            (KeyCode::Char('f'), InputEvent::Request(Request::Stand)),
            (KeyCode::Char('v'), InputEvent::Request(Request::Walk)),
            (KeyCode::Char('b'), InputEvent::Request(Request::Passive)),
            (KeyCode::Char('w'), InputEvent::Command(Faster)),
            (KeyCode::Char('s'), InputEvent::Command(Slower)),
            (KeyCode::Left, InputEvent::Command(TurnLeft)),
            (KeyCode::Right, InputEvent::Command(TurnRight)),
            (KeyCode::Char(' '), InputEvent::Command(Stop)),
            (KeyCode::Char('F'), InputEvent::Request(Request::Stand)),
        ];
        for (code, want) in cases {
            assert_eq!(map_key(&press(code)), Some(want), "{code:?}");
        }
        assert_eq!(map_key(&press(KeyCode::Char('x'))), None);
        assert_eq!(map_key(&press(KeyCode::Up)), None);
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(map_key(&ctrl_c), Some(InputEvent::Quit));
        let ctrl_f = KeyEvent::new(KeyCode::Char('f'), KeyModifiers::CONTROL);
        assert_eq!(map_key(&ctrl_f), None);
        let mut release = press(KeyCode::Char('f'));
        release.kind = KeyEventKind::Release;
        assert_eq!(map_key(&release), None);
    }
}
