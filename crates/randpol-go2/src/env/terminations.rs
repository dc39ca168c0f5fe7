//! Why an episode ends (docs/task.md, Terminations): the causes, their log
//! names, and the checks of a step.

use super::Data;
use super::contacts::CONTACT_FORCE_THRESHOLD;
use crate::mujoco_rs::prelude::*;

/// Tilt (rad) past which an episode ends: `acos(-g_z) > 0.8`.
pub const TILT_LIMIT: f64 = 0.8;

/// One cause of an episode's end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Termination {
    /// The episode reached `episode_length_s`: a truncation, unless a
    /// failure happened on the same step.
    TimeOut,
    /// The trunk or a head shape touched the ground.
    BaseContact,
    /// The tilt exceeded [`TILT_LIMIT`].
    BadOrientation,
    /// A non-finite action or state, or a MuJoCo bad-qpos/qvel/qacc/ctrl
    /// warning.
    Numerical,
}

impl Termination {
    /// Every cause, in log order.
    pub const ALL: [Self; 4] = [
        Self::TimeOut,
        Self::BaseContact,
        Self::BadOrientation,
        Self::Numerical,
    ];

    /// The log name (`Episode_Termination/<name>`).
    pub const fn name(self) -> &'static str {
        match self {
            Self::TimeOut => "time_out",
            Self::BaseContact => "base_contact",
            Self::BadOrientation => "bad_orientation",
            Self::Numerical => "numerical",
        }
    }

    /// A failure: every cause but the time-out. An episode with one is
    /// `terminated` (not bootstrapped), and evaluation counts it as a fall.
    pub const fn fell(self) -> bool {
        !matches!(self, Self::TimeOut)
    }

    const fn bit(self) -> u8 {
        1 << self as u8
    }
}

/// Termination causes, logged as `Episode_Termination/<name>`, in
/// [`Termination::ALL`] order.
pub const TERMINATION_NAMES: [&str; 4] = [
    Termination::TimeOut.name(),
    Termination::BaseContact.name(),
    Termination::BadOrientation.name(),
    Termination::Numerical.name(),
];

/// The set of causes that ended an episode on one step: several can
/// coincide (a time-out on the step the robot falls, say).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct Terminations {
    bits: u8,
}

impl Terminations {
    /// No cause: the episode goes on.
    pub const NONE: Self = Self { bits: 0 };

    pub fn contains(self, cause: Termination) -> bool {
        self.bits & cause.bit() != 0
    }

    pub fn insert(&mut self, cause: Termination) {
        self.bits |= cause.bit();
    }

    /// Adds `cause` when `hit`.
    pub fn set(&mut self, cause: Termination, hit: bool) {
        if hit {
            self.insert(cause);
        }
    }

    /// Some cause ended the episode.
    pub fn any(self) -> bool {
        self.bits != 0
    }

    /// Some failure ([`Termination::fell`]) ended the episode.
    pub fn fell(self) -> bool {
        self.iter().any(Termination::fell)
    }

    /// The causes present, in [`Termination::ALL`] order.
    pub fn iter(self) -> impl Iterator<Item = Termination> {
        Termination::ALL
            .into_iter()
            .filter(move |&t| self.contains(t))
    }
}

impl FromIterator<Termination> for Terminations {
    fn from_iter<I: IntoIterator<Item = Termination>>(causes: I) -> Self {
        let mut set = Self::NONE;
        for cause in causes {
            set.insert(cause);
        }
        set
    }
}

/// The causes of a step that ran to its end (the numerical check runs
/// during the physics steps, [`diverged`]): the time-out, a base contact
/// force `base_force` above the threshold, a tilt past [`TILT_LIMIT`].
pub(super) fn step_causes(timed_out: bool, base_force: f64, gravity_b: [f64; 3]) -> Terminations {
    let mut causes = Terminations::NONE;
    causes.set(Termination::TimeOut, timed_out);
    causes.set(
        Termination::BaseContact,
        base_force > CONTACT_FORCE_THRESHOLD,
    );
    causes.set(
        Termination::BadOrientation,
        (-gravity_b[2]).clamp(-1.0, 1.0).acos() > TILT_LIMIT,
    );
    causes
}

/// The state after a physics step is unusable: MuJoCo warned of a bad
/// qpos/qvel/qacc/ctrl, or a value is not finite.
pub(super) fn diverged(d: &Data) -> bool {
    mujoco_warned(d) || !state_finite(d)
}

fn mujoco_warned(d: &Data) -> bool {
    let w = &d.ffi().warning;
    [
        MjtWarning::mjWARN_BADQPOS,
        MjtWarning::mjWARN_BADQVEL,
        MjtWarning::mjWARN_BADQACC,
        MjtWarning::mjWARN_BADCTRL,
    ]
    .iter()
    .any(|&k| w[k as usize].number > 0)
}

fn state_finite(d: &Data) -> bool {
    d.qpos().iter().all(|x| x.is_finite())
        && d.qvel().iter().all(|x| x.is_finite())
        && d.qacc().iter().all(|x| x.is_finite())
}
