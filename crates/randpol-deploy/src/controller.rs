//! [`Controller`]: one call per control tick (500 Hz to 1 kHz) turns the
//! newest [`LowState`] and the person's inputs into the [`LowCmd`] to send.
//!
//! The controller owns no clock and no thread: the caller passes the time
//! since start, so tests run it on a fake clock, and the network loop
//! decides the rate. The policy runs inside the tick once per `step_dt`
//! (a dense policy takes tens of microseconds under tract, well within a
//! 1 ms tick); between policy steps the last targets are held.
//!
//! A tick allocates nothing (the buffers live in the struct; a test counts
//! allocations), apart from what the [`Policy`] itself does.

use std::fmt;
use std::time::Duration;

use randpol_go2_sdk::deploy_file::NUM_JOINTS;
use randpol_go2_sdk::{DeployConfig, Gamepad, LowCmd, LowState, MOTOR_MODE_SERVO, MotorCmd};

use crate::command::{CommandConfig, CommandInput, VelocityCommand};
use crate::input::InputEvent;
use crate::log::LogRecord;
use crate::observation::{ObservationBuilder, projected_gravity};
use crate::policy::{Policy, PolicyError};
use crate::safety::{JointLimits, SafetyConfig, StateCheck, check_state};
use crate::state_machine::{
    Cause, Mode, MotorTargets, Outcome, Refusal, Request, StateMachine, Transition,
};

/// Everything about the runtime that is not in the deploy file.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControllerConfig {
    pub safety: SafetyConfig,
    pub command: CommandConfig,
}

/// Something the caller may want to print or record. Drained with
/// [`Controller::drain_events`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// The first valid state arrived: commands start now.
    FirstState {
        at: Duration,
    },
    Transition(Transition),
    /// A request that did not change the mode.
    Refused {
        at: Duration,
        request: Request,
        mode: Mode,
        why: Refusal,
    },
    /// The keyboard changed the velocity command.
    Command {
        at: Duration,
        command: VelocityCommand,
    },
}

impl fmt::Display for Event {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let secs = |d: &Duration| d.as_secs_f64();
        match self {
            Event::FirstState { at } => {
                write!(f, "{:9.3} s  first valid LowState: commanding", secs(at))
            }
            Event::Transition(t) => write!(
                f,
                "{:9.3} s  {} -> {} ({})",
                secs(&t.at),
                t.from,
                t.to,
                t.cause
            ),
            Event::Refused {
                at,
                request,
                mode,
                why,
            } => write!(
                f,
                "{:9.3} s  {request:?} refused in {mode}: {why}",
                secs(at)
            ),
            Event::Command { at, command: c } => write!(
                f,
                "{:9.3} s  command vx {:+.2} m/s, vy {:+.2} m/s, wz {:+.2} rad/s",
                secs(at),
                c.vx,
                c.vy,
                c.wz
            ),
        }
    }
}

/// Counts since start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counters {
    pub ticks: u64,
    /// States that passed every check and were used.
    pub valid_states: u64,
    /// States dropped for a wrong CRC.
    pub bad_crc: u64,
    /// States dropped for a NaN or infinite reading.
    pub not_finite: u64,
    /// States dropped for a quaternion far from unit length.
    pub bad_quaternion: u64,
    pub policy_steps: u64,
    pub commands: u64,
    /// Events that did not fit the buffer because nobody drained it.
    pub events_dropped: u64,
}

/// Events kept between drains; a tick makes a handful at most.
const EVENT_CAPACITY: usize = 64;

/// A deploy file the controller cannot run: the key and the problem.
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidDeploy {
    pub key: String,
    pub problem: String,
}

impl fmt::Display for InvalidDeploy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "deploy file key `{}`: {}", self.key, self.problem)
    }
}

impl std::error::Error for InvalidDeploy {}

/// The robot-side runtime, one [`Controller::tick`] per control period.
pub struct Controller<P: Policy> {
    policy: P,
    config: ControllerConfig,
    machine: StateMachine,
    command: CommandInput,
    observation: ObservationBuilder,
    limits: JointLimits,
    joint_ids_map: [usize; NUM_JOINTS],
    default_joint_pos: [f32; NUM_JOINTS],
    action_scale: f32,
    step_dt: Duration,

    /// The newest valid state, and when it arrived.
    state: LowState,
    state_at: Option<Duration>,
    /// When the first valid state arrived (for the start-up grace).
    first_state_at: Duration,
    gravity: [f64; 3],
    measured_q: [f32; NUM_JOINTS],

    obs: Vec<f32>,
    action: [f32; NUM_JOINTS],
    last_action: [f32; NUM_JOINTS],
    walk_q: [f32; NUM_JOINTS],
    next_policy_at: Duration,
    targets: MotorTargets,
    cmd: LowCmd,

    events: Vec<Event>,
    counters: Counters,
    last_policy_error: Option<PolicyError>,
    quitting: bool,
}

impl<P: Policy> Controller<P> {
    /// A controller in Passive that sends nothing until the first valid
    /// state. `policy` must take `deploy.observation.dim` inputs and give
    /// 12 outputs ([`crate::OnnxPolicy::load`] checks a file for that).
    pub fn new(
        deploy: &DeployConfig,
        policy: P,
        config: ControllerConfig,
    ) -> Result<Controller<P>, InvalidDeploy> {
        let observation = ObservationBuilder::new(deploy)
            .map_err(|(key, problem)| InvalidDeploy { key, problem })?;
        Ok(Controller {
            policy,
            config,
            machine: StateMachine::new(deploy),
            command: CommandInput::new(deploy, config.command),
            obs: vec![0.0; observation.dim()],
            observation,
            limits: JointLimits::new(&deploy.joint_pos_limits_sdk()),
            joint_ids_map: deploy.joint_ids_map,
            default_joint_pos: deploy.default_joint_pos.map(|v| v as f32),
            action_scale: deploy.action_scale as f32,
            step_dt: Duration::from_secs_f64(deploy.step_dt),
            state: LowState::default(),
            state_at: None,
            first_state_at: Duration::ZERO,
            gravity: [0.0, 0.0, -1.0],
            measured_q: [0.0; NUM_JOINTS],
            action: [0.0; NUM_JOINTS],
            last_action: [0.0; NUM_JOINTS],
            walk_q: [0.0; NUM_JOINTS],
            next_policy_at: Duration::ZERO,
            targets: MotorTargets::default(),
            cmd: LowCmd::stop(),
            events: Vec::with_capacity(EVENT_CAPACITY),
            counters: Counters::default(),
            last_policy_error: None,
            quitting: false,
        })
    }

    /// One control tick at `now` (time since start, monotonic). `state` is
    /// the newest `LowState` received since the last tick, if any; `inputs`
    /// are the keyboard (or scripted) events since then. Returns the command
    /// to send, CRC filled, or `None` before the first valid state.
    pub fn tick(
        &mut self,
        now: Duration,
        state: Option<&LowState>,
        inputs: &[InputEvent],
    ) -> Option<&LowCmd> {
        self.counters.ticks += 1;
        if let Some(s) = state {
            self.receive(now, s);
        }
        for &input in inputs {
            match input {
                InputEvent::Request(r) => self.request(now, r, Cause::Keyboard),
                InputEvent::Command(step) => {
                    self.command.on_key(step);
                    self.push(Event::Command {
                        at: now,
                        command: self.command.command(),
                    });
                }
                InputEvent::Quit => {
                    self.quitting = true;
                    self.damp(now, Cause::Quit);
                }
            }
        }
        let state_at = self.state_at?;

        // The safety rules come after the requests, so that they win.
        let silent = now.saturating_sub(state_at);
        let walking = self.mode() == Mode::Walk;
        let timeout =
            (self.config.safety).state_timeout_after(self.first_state_at, state_at, walking);
        if silent >= timeout {
            self.damp(now, Cause::StateTimeout { silent });
        }
        let gravity_z = self.gravity[2];
        if matches!(self.mode(), Mode::FixStand | Mode::Walk)
            && self.config.safety.tilted(gravity_z)
        {
            self.damp(now, Cause::BadOrientation { gravity_z });
        }
        if self.mode() == Mode::Walk && now >= self.next_policy_at {
            self.policy_step(now);
        }

        self.machine
            .targets(now, &self.measured_q, &self.walk_q, &mut self.targets);
        for m in 0..NUM_JOINTS {
            self.cmd.motor_cmd[m] = MotorCmd {
                mode: MOTOR_MODE_SERVO,
                q: self.limits.clamp(m, self.targets.q[m]),
                dq: 0.0,
                tau: 0.0,
                kp: self.targets.kp[m],
                kd: self.targets.kd[m],
                reserve: [0; 3],
            };
        }
        self.cmd.fill_crc();
        self.counters.commands += 1;
        Some(&self.cmd)
    }

    /// Checks a received state and, when valid, makes it the newest one and
    /// reads its gamepad.
    fn receive(&mut self, now: Duration, s: &LowState) {
        match check_state(s, self.config.safety.require_state_crc) {
            StateCheck::Valid => {}
            StateCheck::BadCrc => {
                self.counters.bad_crc += 1;
                return;
            }
            StateCheck::NotFinite => {
                self.counters.not_finite += 1;
                return;
            }
            StateCheck::BadQuaternion => {
                self.counters.bad_quaternion += 1;
                return;
            }
        }
        self.counters.valid_states += 1;
        if self.state_at.is_none() {
            self.first_state_at = now;
            self.push(Event::FirstState { at: now });
        }
        self.state.clone_from(s);
        self.state_at = Some(now);
        self.gravity = projected_gravity(s.imu_state.quaternion);
        for (q, m) in self.measured_q.iter_mut().zip(&s.motor_state) {
            *q = m.q;
        }
        let pad = Gamepad::from_wireless_remote(&s.wireless_remote);
        self.command.on_gamepad(&pad);
        if let Some(r) = self.machine.gamepad_request(pad.buttons) {
            self.request(now, r, Cause::Gamepad);
        }
    }

    fn request(&mut self, now: Duration, request: Request, cause: Cause) {
        let refused = if self.quitting {
            Some(Refusal::Quitting)
        } else if self.state_at.is_none() {
            Some(Refusal::NoStateYet)
        } else {
            match self.machine.request(now, request, cause, &self.measured_q) {
                Outcome::Changed(t) => {
                    if t.to == Mode::Walk {
                        // A fresh start: Unitree RL Lab also zeroes the
                        // previous action when the policy state is entered.
                        self.last_action = [0.0; NUM_JOINTS];
                        self.next_policy_at = now;
                    }
                    self.push(Event::Transition(t));
                    None
                }
                Outcome::Unchanged => None,
                Outcome::Refused(why) => Some(why),
            }
        };
        if let Some(why) = refused {
            self.push(Event::Refused {
                at: now,
                request,
                mode: self.mode(),
                why,
            });
        }
    }

    fn damp(&mut self, now: Duration, cause: Cause) {
        if let Some(t) = self.machine.damp(now, cause) {
            self.push(Event::Transition(t));
        }
    }

    fn policy_step(&mut self, now: Duration) {
        self.observation.build(
            &self.state,
            self.command.command(),
            &self.last_action,
            &mut self.obs,
        );
        if let Err(e) = self.policy.act(&self.obs, &mut self.action) {
            self.last_policy_error = Some(e);
            self.damp(now, Cause::PolicyFailed);
            return;
        }
        if let Some(joint) = self.action.iter().position(|a| !a.is_finite()) {
            self.damp(now, Cause::NonFiniteAction { joint });
            return;
        }
        self.counters.policy_steps += 1;
        self.last_action = self.action;
        for (i, &m) in self.joint_ids_map.iter().enumerate() {
            self.walk_q[m] = self.action_scale * self.action[i] + self.default_joint_pos[i];
        }
        self.next_policy_at += self.step_dt;
        if self.next_policy_at <= now {
            // The caller fell behind by a whole period: restart the
            // schedule instead of running the policy back to back.
            self.next_policy_at = now + self.step_dt;
        }
    }

    fn push(&mut self, e: Event) {
        if self.events.len() < EVENT_CAPACITY {
            self.events.push(e);
        } else {
            self.counters.events_dropped += 1;
        }
    }

    pub fn mode(&self) -> Mode {
        self.machine.mode()
    }

    /// The events since the last drain, oldest first.
    pub fn drain_events(&mut self) -> std::vec::Drain<'_, Event> {
        self.events.drain(..)
    }

    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    pub fn velocity_command(&self) -> VelocityCommand {
        self.command.command()
    }

    /// The last command [`Controller::tick`] returned (also before the
    /// first state: then it is [`LowCmd::stop`], never sent).
    pub fn last_command(&self) -> &LowCmd {
        &self.cmd
    }

    /// The observation of the last policy step.
    pub fn observation(&self) -> &[f32] {
        &self.obs
    }

    /// Why the policy failed, after a [`Cause::PolicyFailed`] transition.
    pub fn last_policy_error(&self) -> Option<&PolicyError> {
        self.last_policy_error.as_ref()
    }

    /// Whether [`InputEvent::Quit`] arrived: the caller should keep ticking
    /// (sending damping) for a moment, then exit.
    pub fn quit_requested(&self) -> bool {
        self.quitting
    }

    /// The values of a log line at `now`, per-joint values in policy order.
    pub fn log_record(&self, now: Duration) -> LogRecord {
        let policy = |f: &dyn Fn(usize) -> f32| -> [f32; NUM_JOINTS] {
            std::array::from_fn(|i| f(self.joint_ids_map[i]))
        };
        let motors = &self.state.motor_state;
        LogRecord {
            time: now,
            mode: self.mode(),
            command: self.command.command(),
            gyro: self.state.imu_state.gyroscope,
            gravity: self.gravity.map(|g| g as f32),
            q: policy(&|m| motors[m].q),
            dq: policy(&|m| motors[m].dq),
            action: if self.mode() == Mode::Walk {
                self.last_action
            } else {
                [0.0; NUM_JOINTS]
            },
            target: policy(&|m| self.cmd.motor_cmd[m].q),
        }
    }
}

#[cfg(test)]
#[path = "controller_tests.rs"]
mod tests;
