//! A scripted gamepad: what a person's hands do on a timeline, turned into
//! the `wireless_remote` bytes a Go2 reports at each millisecond, so that a
//! test drives a deploy runtime through its own gamepad logic (button
//! edges, stick commands) instead of a back door.
//!
//! The script is TOML, one `[[event]]` table per action, in time order:
//!
//! ```toml
//! [[event]]          # stand up: L2 + A for 0.2 s
//! at = 1.0
//! press = ["L2", "A"]
//! hold = 0.2
//!
//! [[event]]          # walk forward at half stick
//! at = 4.0
//! ly = 0.5
//! ```
//!
//! - `at` (s): when the event starts; events must come in non-decreasing
//!   `at` order.
//! - `press`: buttons held from `at` for `hold` seconds (default
//!   [`DEFAULT_HOLD_S`]), then released. Names are those of
//!   [`Buttons::NAMED`] (any case) plus Unitree RL Lab's aliases `LT` (L2),
//!   `RT` (R2), `LB` (L1), `RB` (R1) and `Back` (Select).
//! - `lx`, `ly`, `rx`, `ry` (-1..1, right and up positive, as the Go2
//!   reports them): a stick moved at `at` stays there until a later event
//!   moves it, as a thumb holding it would.
//!
//! Times resolve to whole milliseconds, the simulator's step, so a press
//! at 1.0 s is seen from tick 1000 and released at tick 1200 exactly.

use randpol_go2_sdk::{Buttons, Gamepad};
use serde::Deserialize;

/// How long a `press` without `hold` is held (s): a deliberate tap, long
/// enough for any controller polling at 50 Hz or faster to see it.
pub const DEFAULT_HOLD_S: f64 = 0.1;

/// Aliases accepted besides [`Buttons::NAMED`]: the trigger DSL names of
/// Unitree RL Lab's deploy.
const ALIASES: [(&str, Buttons); 5] = [
    ("LT", Buttons::L2),
    ("RT", Buttons::R2),
    ("LB", Buttons::L1),
    ("RB", Buttons::R1),
    ("Back", Buttons::SELECT),
];

/// One action of a script, its times in milliseconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GamepadEvent {
    /// Start (ms).
    pub at_ms: u64,
    /// Buttons held from `at_ms` for `hold_ms`.
    pub press: Buttons,
    pub hold_ms: u64,
    /// Stick positions set at `at_ms`; `None` leaves a stick where it is.
    pub lx: Option<f32>,
    pub ly: Option<f32>,
    pub rx: Option<f32>,
    pub ry: Option<f32>,
}

/// A parsed script: the gamepad state at any millisecond.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GamepadScript {
    events: Vec<GamepadEvent>,
    /// `(from_ms, state)`, sorted, one entry per instant the state
    /// changes; the state before the first entry is the neutral pad.
    timeline: Vec<(u64, Gamepad)>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScriptFile {
    #[serde(default)]
    event: Vec<EventFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EventFile {
    at: f64,
    #[serde(default)]
    press: Vec<String>,
    hold: Option<f64>,
    lx: Option<f32>,
    ly: Option<f32>,
    rx: Option<f32>,
    ry: Option<f32>,
}

impl GamepadScript {
    /// Parses and checks a script (see the module docs for the format).
    /// Errors name the event (1-based, with its `at`) and what is wrong.
    pub fn from_toml_str(text: &str) -> Result<Self, String> {
        let file: ScriptFile =
            toml::from_str(text).map_err(|e| format!("gamepad script: {}", e.message()))?;
        let mut events = Vec::with_capacity(file.event.len());
        for (i, e) in file.event.iter().enumerate() {
            let at =
                |what: &str| format!("gamepad script: event {} (at = {}): {what}", i + 1, e.at);
            if !(e.at.is_finite() && e.at >= 0.0) {
                return Err(at("`at` must be a time >= 0 s"));
            }
            let mut press = Buttons::NONE;
            for name in &e.press {
                press = press | button(name).ok_or_else(|| at(&unknown_button(name)))?;
            }
            if e.hold.is_some() && e.press.is_empty() {
                return Err(at("`hold` without `press`"));
            }
            let hold = e.hold.unwrap_or(DEFAULT_HOLD_S);
            let hold_ms = to_ms(hold);
            if !(hold.is_finite() && hold > 0.0) || hold_ms == 0 {
                return Err(at("`hold` must be at least 0.001 s"));
            }
            for (name, v) in [("lx", e.lx), ("ly", e.ly), ("rx", e.rx), ("ry", e.ry)] {
                if let Some(v) = v
                    && !(v.is_finite() && (-1.0..=1.0).contains(&v))
                {
                    return Err(at(&format!("{name} = {v} is outside -1..1")));
                }
            }
            let moves_stick = [e.lx, e.ly, e.rx, e.ry].iter().any(Option::is_some);
            if e.press.is_empty() && !moves_stick {
                return Err(at("the event presses no button and moves no stick"));
            }
            events.push(GamepadEvent {
                at_ms: to_ms(e.at),
                press,
                hold_ms,
                lx: e.lx,
                ly: e.ly,
                rx: e.rx,
                ry: e.ry,
            });
            if i > 0 && e.at < file.event[i - 1].at {
                return Err(at(&format!(
                    "it comes after the event at {} s; events must be in time order",
                    file.event[i - 1].at
                )));
            }
        }
        Self::from_events(events)
    }

    /// A script from events already in milliseconds (in non-decreasing
    /// `at_ms` order).
    pub fn from_events(events: Vec<GamepadEvent>) -> Result<Self, String> {
        if let Some(i) = (1..events.len()).find(|&i| events[i].at_ms < events[i - 1].at_ms) {
            return Err(format!(
                "gamepad script: event {} (at {} ms) comes after the event at {} ms; events must be in time order",
                i + 1,
                events[i].at_ms,
                events[i - 1].at_ms
            ));
        }
        let mut instants: Vec<u64> = events
            .iter()
            .flat_map(|e| [e.at_ms, e.at_ms + e.hold_ms])
            .collect();
        instants.sort_unstable();
        instants.dedup();
        let timeline = instants
            .into_iter()
            .map(|t| (t, state_at(&events, t)))
            .collect();
        Ok(Self { events, timeline })
    }

    pub fn events(&self) -> &[GamepadEvent] {
        &self.events
    }

    /// The last instant (ms) at which the state changes; after it the pad
    /// stays as it is then.
    pub fn end_ms(&self) -> u64 {
        self.timeline.last().map_or(0, |&(t, _)| t)
    }

    /// The pad at millisecond `ms` (a binary search; no allocation).
    pub fn gamepad_at_ms(&self, ms: u64) -> Gamepad {
        let n = self.timeline.partition_point(|&(t, _)| t <= ms);
        if n == 0 {
            Gamepad::default()
        } else {
            self.timeline[n - 1].1
        }
    }

    /// The pad at `t` seconds, rounded to the millisecond.
    pub fn gamepad_at(&self, t: f64) -> Gamepad {
        self.gamepad_at_ms(to_ms(t.max(0.0)))
    }

    /// `LowState::wireless_remote` at millisecond `ms`.
    pub fn wireless_remote_at_ms(&self, ms: u64) -> [u8; 40] {
        self.gamepad_at_ms(ms).to_wireless_remote()
    }
}

/// The pad at `t` by replaying every event up to it: buttons of the
/// presses still held, each stick where the last event that moved it left
/// it (a later event of the same instant wins).
fn state_at(events: &[GamepadEvent], t: u64) -> Gamepad {
    let mut pad = Gamepad::default();
    for e in events.iter().take_while(|e| e.at_ms <= t) {
        if t < e.at_ms + e.hold_ms {
            pad.buttons = pad.buttons | e.press;
        }
        for (stick, v) in [
            (&mut pad.lx, e.lx),
            (&mut pad.ly, e.ly),
            (&mut pad.rx, e.rx),
            (&mut pad.ry, e.ry),
        ] {
            if let Some(v) = v {
                *stick = v;
            }
        }
    }
    pad
}

fn to_ms(t: f64) -> u64 {
    (t * 1000.0).round() as u64
}

/// A button by name, case-insensitively: the names of [`Buttons::NAMED`]
/// and the aliases LT, RT, LB, RB, Back.
pub fn button(name: &str) -> Option<Buttons> {
    Buttons::NAMED
        .iter()
        .chain(&ALIASES)
        .find(|(n, _)| n.eq_ignore_ascii_case(name))
        .map(|&(_, b)| b)
}

fn unknown_button(name: &str) -> String {
    let known: Vec<&str> = Buttons::NAMED.iter().map(|(n, _)| *n).collect();
    let aliases: Vec<&str> = ALIASES.iter().map(|(n, _)| *n).collect();
    format!(
        "unknown button '{name}'; known: {} (aliases {})",
        known.join(", "),
        aliases.join(", ")
    )
}
