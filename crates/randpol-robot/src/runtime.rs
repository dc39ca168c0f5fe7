//! The control loop: [`run`] paces a [`Controller`] at a fixed rate on a
//! [`Transport`], newest `LowState` in, `LowCmd` out, keys and the 50 Hz
//! log on the side, and measures its own timing.
//!
//! Start-up follows Unitree RL Lab's deploy: wait for the robot's first
//! state, listen on `rt/lowcmd` and refuse to run when another process
//! already commands the robot; then send nothing until the first valid
//! state (the controller's rule: a state with a bad CRC does not count).
//! Leaving (Ctrl-C, the duration, a quit key) goes through damping: the
//! loop keeps sending the damping command for [`QUIT_DAMPING`] before it
//! returns, so the motors never go from a stiff pose to silence.

use anyhow::{Context, Result, bail};
use randpol_deploy::keyboard::Keyboard;
use randpol_deploy::{Controller, CsvLog, InputEvent, Mode, Policy, lowcmd_taken};
use randpol_go2_sdk::{
    DeployConfig, LowCmd, LowState, SampleReader, SampleWriter, TOPIC_LOWCMD, TOPIC_LOWSTATE,
    Transport,
};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How long damping is sent before the loop returns.
pub const QUIT_DAMPING: Duration = Duration::from_millis(500);

#[derive(Debug, Clone)]
pub struct RuntimeOptions {
    /// Control rate (Hz): a command per tick.
    pub rate_hz: f64,
    /// Read keys from the terminal (needs stdin to be one).
    pub keyboard: bool,
    /// The 50 Hz CSV log.
    pub log: Option<PathBuf>,
    /// Quit (through damping) this long after the first valid state.
    pub duration: Option<Duration>,
    /// How long to wait for the first valid state before giving up.
    pub first_state_timeout: Duration,
    /// How long to listen on `rt/lowcmd` for another controller first
    /// (`None`: do not check).
    pub lowcmd_listen: Option<Duration>,
    /// Test instrumentation: put the `tick` of the state each command was
    /// computed from into the command's `reserve` field (CRC refilled), so
    /// a simulator can measure the state-to-command latency. Never needed
    /// on a robot.
    pub stamp_commands: bool,
    /// Quit (through damping) when no valid state has come for this long
    /// after the first one: for scripted runs against a simulator that
    /// ends. `None`: keep damping until Ctrl-C, as on a robot.
    pub quit_after_silence: Option<Duration>,
}

impl Default for RuntimeOptions {
    fn default() -> Self {
        RuntimeOptions {
            rate_hz: 500.0,
            keyboard: true,
            log: None,
            duration: None,
            first_state_timeout: Duration::from_secs(15),
            lowcmd_listen: Some(Duration::from_millis(500)),
            stamp_commands: false,
            quit_after_silence: None,
        }
    }
}

/// Microsecond histogram with fixed bins: percentiles without allocating
/// in the loop.
pub struct Histogram {
    bins: Vec<u32>,
    overflow: u32,
    count: u64,
    max_us: u64,
}

impl Histogram {
    /// Bins of 1 µs up to `max_us`.
    pub fn new(max_us: usize) -> Self {
        Histogram {
            bins: vec![0; max_us],
            overflow: 0,
            count: 0,
            max_us: 0,
        }
    }

    pub fn record(&mut self, d: Duration) {
        let us = d.as_micros() as u64;
        self.count += 1;
        self.max_us = self.max_us.max(us);
        match self.bins.get_mut(us as usize) {
            Some(b) => *b += 1,
            None => self.overflow += 1,
        }
    }

    pub fn count(&self) -> u64 {
        self.count
    }

    pub fn max_us(&self) -> u64 {
        self.max_us
    }

    /// The `p`-quantile (0..1) in µs; values past the last bin count as
    /// the maximum.
    pub fn quantile_us(&self, p: f64) -> u64 {
        if self.count == 0 {
            return 0;
        }
        let rank = ((p * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (us, &n) in self.bins.iter().enumerate() {
            seen += n as u64;
            if seen >= rank {
                return us as u64;
            }
        }
        self.max_us
    }
}

/// What a run did, for the summary and for sim2sim.
pub struct RuntimeReport {
    pub ticks: u64,
    /// Intervals between tick starts.
    pub period: Histogram,
    /// Ticks that ran the policy: the whole tick (observation, inference,
    /// targets, CRC).
    pub policy_tick: Histogram,
    /// Receiving a new state to sending the command computed from it,
    /// within this process.
    pub state_to_command: Histogram,
    pub final_mode: Mode,
    pub counters: randpol_deploy::Counters,
}

/// Runs `controller` on `transport` until `stop` is set, a quit key, or
/// the duration; returns the timing report. `say` gets one line per event.
pub fn run<T: Transport, P: Policy>(
    transport: &T,
    deploy: &DeployConfig,
    controller: &mut Controller<P>,
    opts: &RuntimeOptions,
    stop: &AtomicBool,
    say: &mut dyn FnMut(&str),
) -> Result<RuntimeReport> {
    // The first state first: it proves DDS discovery with the robot's
    // participant has happened, so that the listen below hears another
    // controller on the same network within Unitree RL Lab's fraction of a
    // second (RustDDS can take seconds to discover a peer; listening before
    // that would hear nothing and prove nothing).
    let mut states = transport.reader::<LowState>(TOPIC_LOWSTATE)?;
    let mut state = LowState::default();
    if states
        .wait_latest(&mut state, opts.first_state_timeout)?
        .samples
        == 0
    {
        bail!(
            "no LowState on {TOPIC_LOWSTATE} within {:?}: is the robot (or `randpol sim`) on \
             this network interface and DDS domain?",
            opts.first_state_timeout
        );
    }
    if let Some(listen) = opts.lowcmd_listen {
        let mut others = transport.reader::<LowCmd>(TOPIC_LOWCMD)?;
        if lowcmd_taken(&mut others, listen)? {
            bail!(
                "another process is already sending on {TOPIC_LOWCMD} (heard within {listen:?}): \
                 stop it first (on a real Go2 the built-in sport controller counts: see \
                 --release-sport-mode); refusing to run"
            );
        }
    }
    let mut commands = transport.writer::<LowCmd>(TOPIC_LOWCMD)?;
    // The state that ended the wait is the first tick's fresh state.
    let mut pending_first = true;
    let mut keyboard = if opts.keyboard {
        Some(Keyboard::open().context("keyboard control (use --no-keyboard without a terminal)")?)
    } else {
        None
    };
    let mut log = match &opts.log {
        Some(path) => Some(
            CsvLog::create(path, &deploy.policy_joint_names)
                .with_context(|| format!("creating the log {}", path.display()))?,
        ),
        None => None,
    };

    let period = Duration::from_secs_f64(1.0 / opts.rate_hz);
    let mut report = RuntimeReport {
        ticks: 0,
        period: Histogram::new(20_000),
        policy_tick: Histogram::new(20_000),
        state_to_command: Histogram::new(20_000),
        final_mode: Mode::Passive,
        counters: Default::default(),
    };
    let mut stamped = LowCmd::default();
    let mut inputs: Vec<InputEvent> = Vec::with_capacity(16);
    let mut line = String::with_capacity(160);
    let start = Instant::now();
    let mut next = start;
    let mut last_tick: Option<Instant> = None;
    let mut first_state: Option<Duration> = None;
    let mut quit_at: Option<Duration> = None;
    let mut last_fresh = Duration::ZERO;
    loop {
        next += period;
        let now_i = Instant::now();
        if now_i < next {
            std::thread::sleep(next - now_i);
        } else if now_i - next > period {
            // Fell behind by more than a tick: restart the schedule rather
            // than sending a burst.
            next = now_i;
        }
        let tick_start = Instant::now();
        if let Some(prev) = last_tick {
            report.period.record(tick_start - prev);
        }
        last_tick = Some(tick_start);
        let now = tick_start - start;

        let fresh = states.take_latest(&mut state)?.samples > 0 || pending_first;
        pending_first = false;
        inputs.clear();
        if let Some(k) = keyboard.as_mut() {
            k.poll_into(&mut inputs)?;
        }
        if fresh {
            last_fresh = now;
        }
        let duration_over =
            matches!((first_state, opts.duration), (Some(f), Some(d)) if now >= f + d);
        let silent_over = first_state.is_some()
            && opts
                .quit_after_silence
                .is_some_and(|s| now >= last_fresh + s);
        if quit_at.is_none() && (stop.load(Ordering::Relaxed) || duration_over || silent_over) {
            inputs.push(InputEvent::Quit);
        }
        let policy_steps = controller.counters().policy_steps;
        let sent = match controller.tick(now, fresh.then_some(&state), &inputs) {
            Some(cmd) => {
                let out = if opts.stamp_commands {
                    stamped.clone_from(cmd);
                    stamped.reserve = state.tick;
                    stamped.fill_crc();
                    &stamped
                } else {
                    cmd
                };
                commands.write(out)?;
                true
            }
            None => false,
        };
        if sent && fresh {
            report.state_to_command.record(tick_start.elapsed());
        }
        if controller.counters().policy_steps > policy_steps {
            report.policy_tick.record(tick_start.elapsed());
        }
        for event in controller.drain_events() {
            if first_state.is_none() && matches!(event, randpol_deploy::Event::FirstState { .. }) {
                first_state = Some(now);
            }
            line.clear();
            use std::fmt::Write as _;
            let _ = write!(line, "{event}");
            say(&line);
        }
        if let Some(l) = log.as_mut() {
            l.write_if_due(&controller.log_record(now))?;
        }
        report.ticks += 1;
        if controller.quit_requested() && quit_at.is_none() {
            quit_at = Some(now);
        }
        if let Some(q) = quit_at
            && now >= q + QUIT_DAMPING
        {
            break;
        }
        if first_state.is_none()
            && controller.counters().valid_states == 0
            && now > opts.first_state_timeout
        {
            bail!(
                "no valid LowState on {TOPIC_LOWSTATE} within {:?} ({} received with a bad CRC): \
                 is the robot (or `randpol sim`) on this network interface and DDS domain?",
                opts.first_state_timeout,
                controller.counters().bad_crc
            );
        }
    }
    drop(keyboard);
    report.final_mode = controller.mode();
    report.counters = *controller.counters();
    Ok(report)
}
