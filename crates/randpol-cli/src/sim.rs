//! `randpol sim`: the project's MuJoCo Go2 behind the robot's own DDS
//! protocol (randpol-sim's bridge on randpol-dds), for trying a deploy
//! before a robot, the way unitree_mujoco is used.

use anyhow::{Context, Result, anyhow};
use clap::{Args, ValueEnum};
use randpol_dds::RustDds;
use randpol_sim::{BridgeConfig, GamepadScript, Protocol, SimOptions, SimRobot, run_bridge};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProtocolKind {
    /// The paper's hardware test: 0.25-1.0 m/s forward, then turns at 0.5 m/s.
    Hardware,
    /// 0.5 m/s for 10 s.
    Smoke,
}

impl ProtocolKind {
    /// The name the `--protocol` flag takes.
    pub fn name(self) -> String {
        self.to_possible_value()
            .expect("every protocol has a flag name")
            .get_name()
            .to_string()
    }

    pub fn protocol(self) -> Protocol {
        match self {
            ProtocolKind::Hardware => Protocol::hardware(),
            ProtocolKind::Smoke => Protocol::smoke(),
        }
    }
}

#[derive(Args, Debug, Clone)]
pub struct SimArgs {
    /// DDS domain (unitree_mujoco's default is 1; the robot's is 0).
    #[arg(long, default_value_t = randpol_go2_sdk::DOMAIN_UNITREE_MUJOCO as u16)]
    pub domain: u16,
    /// Network interface.
    #[arg(long, default_value = "lo")]
    pub network: String,
    /// Simulator options (TOML: start, latency_ms, noise, seed, friction,
    /// payload, torque_speed_curve, physics_step_ms, model, joint_damping,
    /// joint_frictionloss, kp_scale, push); the flags below override it.
    #[arg(long)]
    pub options: Option<PathBuf>,
    /// A Go2 MJCF of your own (unitree_mujoco's or MuJoCo Menagerie's
    /// go2.xml) instead of the project's model: joints found by the SDK's
    /// names, each driven by a torque <motor>; its own timestep and joint
    /// damping, armature and friction loss; a floor added if it has none.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Viscous damping of the 12 leg joints (N m s/rad), replacing the
    /// model's.
    #[arg(long)]
    pub joint_damping: Option<f64>,
    /// Dry friction of the 12 leg joints (N m, MuJoCo's frictionloss),
    /// replacing the model's.
    #[arg(long)]
    pub joint_frictionloss: Option<f64>,
    /// Factor on the kp of every LowCmd the motors apply (0.8: a robot 20%
    /// softer than commanded).
    #[arg(long)]
    pub kp_scale: Option<f64>,
    /// Push the base once, this many seconds after the first LowCmd (the
    /// gamepad script's clock), by --push-vy.
    #[arg(long, requires = "push_vy")]
    pub push_at: Option<f64>,
    /// The push: a change of the base's sideways velocity (m/s, base
    /// frame, + to the left).
    #[arg(long, requires = "push_at")]
    pub push_vy: Option<f64>,
    /// Command latency (ms).
    #[arg(long)]
    pub latency_ms: Option<u32>,
    /// Ground friction.
    #[arg(long)]
    pub friction: Option<f64>,
    /// Payload on the base (kg).
    #[arg(long)]
    pub payload: Option<f64>,
    /// Start standing in the home pose instead of lying down.
    #[arg(long)]
    pub standing: bool,
    /// Limit motor torques with the Go2's torque-speed curve too, as the
    /// reference presets train with (the real motors have one).
    #[arg(long)]
    pub torque_speed_curve: bool,
    /// The physics step (ms): 1 (one per state at 1 kHz; the default on
    /// the project's model), 2 (unitree_mujoco's C++ simulator), 5
    /// (training's); must divide 20. Default with --model: the file's.
    #[arg(long)]
    pub physics_step_ms: Option<u32>,
    /// A gamepad script (TOML `[[event]]` list), on a clock that starts at
    /// the first LowCmd.
    #[arg(long, conflicts_with = "protocol")]
    pub gamepad: Option<PathBuf>,
    /// Drive the robot through a test protocol with the scripted gamepad and
    /// score it (needs a controller: `randpol deploy`).
    #[arg(long, value_enum)]
    pub protocol: Option<ProtocolKind>,
    /// Stop this many seconds after the first LowCmd (default: the
    /// protocol's length, or run until Ctrl-C).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Give up if no LowCmd arrives within this many seconds.
    #[arg(long, default_value_t = 120.0)]
    pub wait: f64,
    /// Write the run's record (base samples, protocol scores, timing) as JSON.
    #[arg(long)]
    pub record: Option<PathBuf>,
}

/// What `--record` writes (and `sim2sim` reads back).
#[derive(Serialize, Deserialize)]
pub struct SimRecord {
    pub options: SimOptions,
    pub protocol: Option<ProtocolKind>,
    pub table: Option<randpol_sim::ProtocolTable>,
    pub ticks: u64,
    pub overruns: u64,
    pub max_late_us: u64,
    /// Extra physics steps that kept simulated time on the wall clock, and
    /// the lag left at the end (ms).
    pub catch_up_steps: u64,
    pub lag_ms: u64,
    pub commands_received: u64,
    pub commands_dropped_crc: u64,
    pub first_command_after_s: Option<f64>,
    /// State-to-command latency percentiles (µs): p50, p99, max.
    pub latency_us: Option<[u32; 3]>,
    /// t, vx, vy, vz (body), yaw rate, height, fallen.
    pub samples: Vec<(f64, f64, f64, f64, f64, f64, bool)>,
    /// Whether the options' push landed.
    #[serde(default)]
    pub pushed: bool,
}

pub fn load_options(args: &SimArgs) -> Result<SimOptions> {
    let mut opts = match &args.options {
        Some(p) => SimOptions::from_toml_str(
            &std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
        )
        .map_err(|e| anyhow!("{}: {e}", p.display()))?,
        None => SimOptions::default(),
    };
    if !args.standing && args.options.is_none() {
        opts.start = randpol_sim::StartPose::Lying;
    }
    if let Some(l) = args.latency_ms {
        opts.latency_ms = l;
    }
    if let Some(f) = args.friction {
        opts.friction = Some(f);
    }
    if let Some(m) = args.payload {
        opts.payload.mass = m;
    }
    if args.torque_speed_curve {
        opts.torque_speed_curve = true;
    }
    if let Some(ms) = args.physics_step_ms {
        opts.physics_step_ms = Some(ms);
    }
    if let Some(m) = &args.model {
        opts.model = Some(m.clone());
    }
    if let Some(d) = args.joint_damping {
        opts.joint_damping = Some(d);
    }
    if let Some(f) = args.joint_frictionloss {
        opts.joint_frictionloss = Some(f);
    }
    if let Some(k) = args.kp_scale {
        opts.kp_scale = k;
    }
    if let (Some(at_s), Some(vy)) = (args.push_at, args.push_vy) {
        opts.push = Some(randpol_sim::Push {
            at_s,
            velocity: [0.0, vy, 0.0],
        });
    }
    opts.validate()
        .map_err(|e| anyhow!("simulator options: {e}"))?;
    Ok(opts)
}

fn percentiles(v: &[u32]) -> Option<[u32; 3]> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_unstable();
    let q = |p: f64| s[((p * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1];
    Some([q(0.5), q(0.99), *s.last().unwrap()])
}

pub fn run(args: SimArgs) -> Result<SimRecord> {
    let opts = load_options(&args)?;
    let protocol = args.protocol.map(ProtocolKind::protocol);
    let gamepad = match (&protocol, &args.gamepad) {
        (Some(p), _) => Some(p.script()),
        (None, Some(path)) => Some(
            GamepadScript::from_toml_str(
                &std::fs::read_to_string(path)
                    .with_context(|| format!("reading {}", path.display()))?,
            )
            .map_err(|e| anyhow!("{}: {e}", path.display()))?,
        ),
        (None, None) => None,
    };
    let duration = args
        .duration
        .or(protocol.as_ref().map(Protocol::duration))
        .map(Duration::from_secs_f64);
    let mut sim = SimRobot::new(opts).map_err(|e| anyhow!("simulator: {e}"))?;
    // The record keeps the options as run (the physics step resolved).
    let opts = sim.options().clone();
    for note in sim.model_notes() {
        println!("sim: {note}");
    }
    let dds = RustDds::new(args.domain, Some(&args.network)).map_err(|e| anyhow!("{e}"))?;
    println!(
        "sim: Go2 ({}) on DDS domain {} ({}), 1 kHz, physics step {} ms; waiting for LowCmd on rt/lowcmd",
        opts.model
            .as_ref()
            .map_or("the project's model".to_string(), |p| p
                .display()
                .to_string()),
        args.domain,
        args.network,
        sim.physics_step_ms()
    );
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed))
            .context("installing the Ctrl-C handler")?;
    }
    let cfg = BridgeConfig {
        duration_after_first_command: duration,
        first_command_timeout: Some(Duration::from_secs_f64(args.wait)),
        gamepad,
    };
    let report = run_bridge(&mut sim, &dds, &cfg, &stop).map_err(|e| anyhow!("{e}"))?;
    if report.first_command_after.is_none() && !stop.load(Ordering::Relaxed) {
        anyhow::bail!(
            "no LowCmd on rt/lowcmd within {} s (is `randpol deploy --domain {} --network {}` running?)",
            args.wait,
            args.domain,
            args.network
        );
    }
    let table = protocol.as_ref().map(|p| p.evaluate(&report.samples));
    let record = SimRecord {
        options: opts,
        protocol: args.protocol,
        table,
        ticks: report.ticks,
        overruns: report.overruns,
        max_late_us: report.max_late.as_micros() as u64,
        catch_up_steps: report.catch_up_steps,
        lag_ms: report.lag_ms,
        commands_received: report.stats.received,
        commands_dropped_crc: report.stats.dropped_crc,
        first_command_after_s: report.first_command_after.map(|d| d.as_secs_f64()),
        latency_us: percentiles(&report.latency_us),
        pushed: sim.pushed(),
        samples: report
            .samples
            .iter()
            .map(|s| {
                (
                    s.t,
                    s.vel_body[0],
                    s.vel_body[1],
                    s.vel_body[2],
                    s.yaw_rate,
                    s.height,
                    s.fallen,
                )
            })
            .collect(),
    };
    println!(
        "sim: {} ticks ({} overruns, max {} us late, {} catch-up steps, {} ms behind at the end), {} commands ({} bad CRC)",
        record.ticks,
        record.overruns,
        record.max_late_us,
        record.catch_up_steps,
        record.lag_ms,
        record.commands_received,
        record.commands_dropped_crc
    );
    if let Some(t) = &record.table {
        print!("{}", t.markdown("sim protocol"));
    }
    if let Some(path) = &args.record {
        write_json(path, &record)?;
    }
    Ok(record)
}

/// Writes `value` as JSON through the checkpoints' atomic write, so a
/// killed run leaves either the old file or the new one.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    randpol_core::checkpoint::write_atomic(path, &serde_json::to_vec_pretty(value)?)
        .with_context(|| format!("writing {}", path.display()))
}
