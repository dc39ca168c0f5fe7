//! Unitree RL Lab's Go2 deploy states, as the RANDPOL authors ran them,
//! plus the damping state every safety rule ends in.
//!
//! - **Passive**: no stiffness, kd 3 on every motor (the legs fold slowly
//!   under gravity); the position target is the measured position.
//! - **FixStand**: kp 60/80/80, kd 5/4/4 (hip/thigh/calf); from the pose at
//!   entry, linearly to a crouch over 1 s, then to the standing pose over
//!   1 s, then hold.
//! - **Walk**: the policy's targets with the deploy file's gains.
//! - **Damping**: Passive's command, entered only by a safety rule (or on
//!   quitting) and left only by an explicit Passive or stand request, so a
//!   fault is never walked out of by accident.
//!
//! Requests (from the gamepad or the keyboard): stand from any state, walk
//! only from FixStand, passive from any state. The gamepad uses Unitree RL
//! Lab's buttons on rising edges: L2+A stand, Start walk, L2+B passive.

use std::fmt;
use std::time::Duration;

use randpol_go2_sdk::deploy_file::NUM_JOINTS;
use randpol_go2_sdk::{Buttons, DeployConfig};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Passive,
    FixStand,
    Walk,
    Damping,
}

impl Mode {
    pub const fn name(self) -> &'static str {
        match self {
            Mode::Passive => "Passive",
            Mode::FixStand => "FixStand",
            Mode::Walk => "Walk",
            Mode::Damping => "Damping",
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What a person can ask for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Request {
    Passive,
    Stand,
    Walk,
}

/// Why the mode changed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cause {
    Gamepad,
    Keyboard,
    /// No valid state for the timeout; `silent` is how long it had been.
    StateTimeout {
        silent: Duration,
    },
    /// Projected gravity's z went past `-cos(tilt_limit)`.
    BadOrientation {
        gravity_z: f64,
    },
    /// Policy output `joint` (policy order) was NaN or infinite.
    NonFiniteAction {
        joint: usize,
    },
    /// The policy call returned an error (`Controller::last_policy_error`).
    PolicyFailed,
    /// The user asked the runtime to exit.
    Quit,
}

impl fmt::Display for Cause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Cause::Gamepad => f.write_str("gamepad"),
            Cause::Keyboard => f.write_str("keyboard"),
            Cause::StateTimeout { silent } => write!(
                f,
                "no valid LowState for {:.1} ms",
                silent.as_secs_f64() * 1e3
            ),
            Cause::BadOrientation { gravity_z } => {
                write!(f, "body tilted (projected gravity z = {gravity_z:.3})")
            }
            Cause::NonFiniteAction { joint } => {
                write!(f, "policy output {joint} is not finite")
            }
            Cause::PolicyFailed => f.write_str("the policy call failed"),
            Cause::Quit => f.write_str("quit"),
        }
    }
}

/// A mode change at `at` (time since the runtime started).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    pub at: Duration,
    pub from: Mode,
    pub to: Mode,
    pub cause: Cause,
}

/// Why a request did not change the mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Walk is only entered from FixStand.
    WalkNeedsFixStand,
    /// No valid state has arrived yet, so there is no pose to start from.
    NoStateYet,
    /// The runtime is shutting down and stays in damping.
    Quitting,
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Refusal::WalkNeedsFixStand => "walk starts only from FixStand",
            Refusal::NoStateYet => "no valid LowState yet",
            Refusal::Quitting => "shutting down",
        })
    }
}

/// What a request did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    Changed(Transition),
    /// Already in the requested mode.
    Unchanged,
    Refused(Refusal),
}

/// Passive's (and Damping's) damping gain, every motor.
pub const PASSIVE_KD: f32 = 3.0;
/// FixStand's gains per leg part (hip, thigh, calf).
pub const STAND_KP: [f32; 3] = [60.0, 80.0, 80.0];
pub const STAND_KD: [f32; 3] = [5.0, 4.0, 4.0];
/// FixStand's two poses per leg (hip, thigh, calf; rad), the same for
/// every leg.
pub const CROUCH_POSE: [f32; 3] = [0.0, 1.36, -2.65];
pub const STAND_POSE: [f32; 3] = [0.0, 0.8, -1.5];
/// Each of FixStand's two interpolation legs takes this long.
pub const STAND_SEGMENT: Duration = Duration::from_secs(1);

/// Position targets and gains per SDK motor; velocity targets and
/// feed-forward torques are always zero.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorTargets {
    pub q: [f32; NUM_JOINTS],
    pub kp: [f32; NUM_JOINTS],
    pub kd: [f32; NUM_JOINTS],
}

/// The mode, when it was entered, and what FixStand started from.
#[derive(Debug, Clone)]
pub struct StateMachine {
    mode: Mode,
    entered_at: Duration,
    stand_from: [f32; NUM_JOINTS],
    walk_kp: [f32; NUM_JOINTS],
    walk_kd: [f32; NUM_JOINTS],
    buttons: Buttons,
}

impl StateMachine {
    /// Starts in Passive.
    pub fn new(deploy: &DeployConfig) -> StateMachine {
        StateMachine {
            mode: Mode::Passive,
            entered_at: Duration::ZERO,
            stand_from: [0.0; NUM_JOINTS],
            walk_kp: deploy.stiffness.map(|v| v as f32),
            walk_kd: deploy.damping.map(|v| v as f32),
            buttons: Buttons::NONE,
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// When the current mode was entered.
    pub fn entered_at(&self) -> Duration {
        self.entered_at
    }

    /// The request a new gamepad sample makes, from its rising edges;
    /// passive wins over the others when several arrive at once.
    pub fn gamepad_request(&mut self, buttons: Buttons) -> Option<Request> {
        let pressed = buttons.pressed_since(self.buttons);
        self.buttons = buttons;
        let l2 = buttons.contains(Buttons::L2);
        if l2 && pressed.contains(Buttons::B) {
            Some(Request::Passive)
        } else if l2 && pressed.contains(Buttons::A) {
            Some(Request::Stand)
        } else if pressed.contains(Buttons::START) {
            Some(Request::Walk)
        } else {
            None
        }
    }

    /// Applies `request` at `now`; `measured_q` (SDK order) is where
    /// FixStand starts from.
    pub fn request(
        &mut self,
        now: Duration,
        request: Request,
        cause: Cause,
        measured_q: &[f32; NUM_JOINTS],
    ) -> Outcome {
        let to = match (request, self.mode) {
            (Request::Passive, Mode::Passive)
            | (Request::Stand, Mode::FixStand)
            | (Request::Walk, Mode::Walk) => return Outcome::Unchanged,
            (Request::Walk, Mode::FixStand) => Mode::Walk,
            (Request::Walk, _) => return Outcome::Refused(Refusal::WalkNeedsFixStand),
            (Request::Stand, _) => Mode::FixStand,
            (Request::Passive, _) => Mode::Passive,
        };
        if to == Mode::FixStand {
            self.stand_from = *measured_q;
        }
        Outcome::Changed(self.enter(now, to, cause))
    }

    /// Enters Damping (a safety rule fired); `None` when already there.
    pub fn damp(&mut self, now: Duration, cause: Cause) -> Option<Transition> {
        (self.mode != Mode::Damping).then(|| self.enter(now, Mode::Damping, cause))
    }

    fn enter(&mut self, now: Duration, to: Mode, cause: Cause) -> Transition {
        let from = self.mode;
        self.mode = to;
        self.entered_at = now;
        Transition {
            at: now,
            from,
            to,
            cause,
        }
    }

    /// The motor targets of the current mode at `now`. `measured_q` is the
    /// latest valid reading and `walk_q` the latest policy targets, both SDK
    /// order. No clamping here: the controller clamps every target.
    pub fn targets(
        &self,
        now: Duration,
        measured_q: &[f32; NUM_JOINTS],
        walk_q: &[f32; NUM_JOINTS],
        out: &mut MotorTargets,
    ) {
        match self.mode {
            Mode::Passive | Mode::Damping => {
                out.q = *measured_q;
                out.kp = [0.0; NUM_JOINTS];
                out.kd = [PASSIVE_KD; NUM_JOINTS];
            }
            Mode::FixStand => {
                let t =
                    now.saturating_sub(self.entered_at).as_secs_f32() / STAND_SEGMENT.as_secs_f32();
                for m in 0..NUM_JOINTS {
                    let part = m % 3;
                    let (crouch, stand) = (CROUCH_POSE[part], STAND_POSE[part]);
                    out.q[m] = if t < 1.0 {
                        lerp(self.stand_from[m], crouch, t)
                    } else if t < 2.0 {
                        lerp(crouch, stand, t - 1.0)
                    } else {
                        stand
                    };
                    out.kp[m] = STAND_KP[part];
                    out.kd[m] = STAND_KD[part];
                }
            }
            Mode::Walk => {
                out.q = *walk_q;
                out.kp = self.walk_kp;
                out.kd = self.walk_kd;
            }
        }
    }
}

fn lerp(a: f32, b: f32, s: f32) -> f32 {
    a + (b - a) * s
}
