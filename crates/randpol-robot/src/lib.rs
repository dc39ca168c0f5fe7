//! The program that runs an exported policy on a Go2 (or on `randpol sim`):
//! it loads `policy.onnx` and `deploy.toml` (the folder `randpol export`
//! writes), joins the robot's DDS domain, optionally releases the robot's
//! built-in sport controller, and runs [`randpol_deploy::Controller`] in
//! [`runtime::run`]'s paced loop until Ctrl-C, which goes through damping.
//!
//! Two front ends share [`DeployArgs`] and [`deploy`]: the `randpol-robot`
//! binary of this crate, which links no MuJoCo and is what goes onto the
//! robot's computer, and `randpol deploy` in the main CLI.

pub mod runtime;

use anyhow::{Context, Result, bail};
use clap::Args;
use randpol_dds::RustDds;
use randpol_deploy::keyboard::KEY_HELP;
use randpol_deploy::{Controller, ControllerConfig, OnnxPolicy, SafetyConfig};
use randpol_go2_sdk::DeployConfig;
use randpol_go2_sdk::api::{ReleaseTiming, release_sport_mode};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

pub use runtime::{RuntimeOptions, RuntimeReport, run};

#[derive(Args, Debug, Clone)]
pub struct DeployArgs {
    /// The folder `randpol export` wrote (with policy.onnx and deploy.toml),
    /// or the folder above it that holds `exported/`.
    pub export_dir: PathBuf,
    /// Network interface the robot is on (e.g. eth0; `lo` for `randpol sim`).
    /// Default: every interface.
    #[arg(long)]
    pub network: Option<String>,
    /// DDS domain: 0 on the real robot, 1 for `randpol sim` (its default).
    #[arg(long, default_value_t = randpol_go2_sdk::DOMAIN_ROBOT as u16)]
    pub domain: u16,
    /// Control rate (Hz): one LowCmd per tick; the policy runs every step_dt.
    #[arg(long, default_value_t = 500.0)]
    pub rate: f64,
    /// Write the 50 Hz CSV log here.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// On a real Go2: ask its motion_switcher service to release the built-in
    /// sport controller first (the robot lies down, then its motors are free).
    #[arg(long)]
    pub release_sport_mode: bool,
    /// Do not read keys from the terminal (the gamepad still works).
    #[arg(long)]
    pub no_keyboard: bool,
    /// Quit (through damping) this many seconds after the first state.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Tilt (rad) past which the robot goes to damping.
    #[arg(long, default_value_t = 0.8)]
    pub tilt_limit: f64,
    /// Accept states without a valid CRC (only for a simulator that does
    /// not fill it, such as unitree_mujoco's Python one).
    #[arg(long)]
    pub no_state_crc: bool,
    /// Damping when no valid LowState has come for this long (ms). 50 is
    /// the rule for the robot; a simulator that stalls may need more.
    #[arg(long, default_value_t = 50.0, value_name = "MS")]
    pub state_timeout_ms: f64,
    /// For this long after the first valid LowState (ms; 0: not at all), a
    /// gap may last up to --startup-state-timeout-ms instead.
    #[arg(long, default_value_t = 1000.0, value_name = "MS")]
    pub startup_grace_ms: f64,
    /// The longest gap between LowStates during the start-up grace (ms).
    /// Default: 250, or --state-timeout-ms when that is longer.
    #[arg(long, value_name = "MS")]
    pub startup_state_timeout_ms: Option<f64>,
    /// Skip the check that no other process sends on rt/lowcmd.
    #[arg(long)]
    pub allow_shared_lowcmd: bool,
    /// Test instrumentation for `randpol sim2sim`: stamp each command with
    /// the tick of the state it was computed from (in `reserve`).
    #[arg(long, hide = true)]
    pub stamp_commands: bool,
    /// Quit (through damping) when no state has come for this many seconds
    /// (for scripted runs against a simulator that stops).
    #[arg(long)]
    pub quit_after_silence: Option<f64>,
    /// Write the run's counters and timing as JSON here when it ends.
    #[arg(long)]
    pub summary: Option<PathBuf>,
}

/// What `--summary` writes.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct DeploySummary {
    pub ticks: u64,
    pub policy_steps: u64,
    pub valid_states: u64,
    pub bad_crc: u64,
    pub period_p50_us: u64,
    pub period_p99_us: u64,
    pub period_max_us: u64,
    pub policy_tick_p50_us: u64,
    pub policy_tick_p99_us: u64,
    pub state_to_command_p50_us: u64,
    pub state_to_command_p99_us: u64,
    pub final_mode: String,
}

/// The longest --state-timeout-ms: Unitree's own deploy code gives up
/// after 1 s without a state, and a walking policy is long down by then.
pub const MAX_STATE_TIMEOUT_MS: f64 = 1000.0;
/// --startup-state-timeout-ms when not given (and --state-timeout-ms is
/// shorter): above the 20-80 ms stalls of unitree_mujoco's Python
/// simulator, with room to spare.
pub const DEFAULT_STARTUP_STATE_TIMEOUT: Duration = Duration::from_millis(250);
/// The longest --startup-state-timeout-ms.
pub const MAX_STARTUP_STATE_TIMEOUT_MS: f64 = 2000.0;
/// The longest --startup-grace-ms: the grace covers a simulator's warm-up,
/// not a run.
pub const MAX_STARTUP_GRACE_MS: f64 = 10_000.0;

/// A duration flag in milliseconds, checked to be finite and in
/// `min..=max` (`min` excluded when `zero_ok` is false and `min` is 0).
fn millis_flag(flag: &str, value: f64, zero_ok: bool, max: f64) -> Result<Duration> {
    if !value.is_finite() {
        bail!("{flag} {value} is not a finite number of milliseconds");
    }
    if value < 0.0 || (value == 0.0 && !zero_ok) {
        let lowest = if zero_ok { "0" } else { "above 0" };
        bail!("{flag} {value} must be {lowest} (milliseconds)");
    }
    if value > max {
        bail!("{flag} {value} is above its limit of {max} ms");
    }
    Ok(Duration::from_secs_f64(value / 1e3))
}

/// The safety settings of `args`, each checked; an error names its flag.
pub fn safety_config(args: &DeployArgs) -> Result<SafetyConfig> {
    let state_timeout = millis_flag(
        "--state-timeout-ms",
        args.state_timeout_ms,
        false,
        MAX_STATE_TIMEOUT_MS,
    )?;
    let startup_state_timeout = match args.startup_state_timeout_ms {
        Some(value) => millis_flag(
            "--startup-state-timeout-ms",
            value,
            false,
            MAX_STARTUP_STATE_TIMEOUT_MS,
        )?,
        None => DEFAULT_STARTUP_STATE_TIMEOUT.max(state_timeout),
    };
    let startup_grace = millis_flag(
        "--startup-grace-ms",
        args.startup_grace_ms,
        true,
        MAX_STARTUP_GRACE_MS,
    )?;
    if startup_state_timeout < state_timeout {
        bail!(
            "--startup-state-timeout-ms {} is below --state-timeout-ms {}: the start-up bound \
             is meant to be the looser one",
            startup_state_timeout.as_secs_f64() * 1e3,
            args.state_timeout_ms
        );
    }
    Ok(SafetyConfig {
        state_timeout,
        startup_grace,
        startup_state_timeout,
        tilt_limit: args.tilt_limit,
        require_state_crc: !args.no_state_crc,
    })
}

/// `deploy.toml` and `policy.onnx` of an export folder.
pub fn export_files(dir: &Path) -> Result<(PathBuf, PathBuf)> {
    for d in [dir.to_path_buf(), dir.join("exported")] {
        let toml = d.join("deploy.toml");
        if toml.is_file() {
            let onnx = d.join("policy.onnx");
            if !onnx.is_file() {
                bail!("{} has deploy.toml but no policy.onnx", d.display());
            }
            return Ok((toml, onnx));
        }
    }
    bail!(
        "{}: no deploy.toml here or in exported/ (write one with `randpol export RUN_DIR`)",
        dir.display()
    )
}

/// Prints a line; in the keyboard's raw mode a newline alone does not
/// return the carriage.
fn say_line(raw: bool) -> impl FnMut(&str) {
    move |s: &str| {
        if raw {
            print!("{s}\r\n");
        } else {
            println!("{s}");
        }
    }
}

/// Runs `args` until Ctrl-C (or its duration) and prints the summary.
pub fn deploy(args: &DeployArgs) -> Result<RuntimeReport> {
    // Flags first: a mistyped value should not wait for the policy to load.
    let safety = safety_config(args)?;
    let (toml_path, onnx_path) = export_files(&args.export_dir)?;
    let deploy = DeployConfig::load(&toml_path).map_err(|e| anyhow::anyhow!("{e}"))?;
    let policy =
        OnnxPolicy::load(&onnx_path, deploy.observation.dim).map_err(|e| anyhow::anyhow!("{e}"))?;
    let config = ControllerConfig {
        safety,
        ..ControllerConfig::default()
    };
    let mut controller =
        Controller::new(&deploy, policy, config).map_err(|e| anyhow::anyhow!("{e}"))?;
    if !(args.rate >= 50.0 && args.rate <= 2000.0) {
        bail!("--rate {} is outside 50..2000 Hz", args.rate);
    }

    let dds =
        RustDds::new(args.domain, args.network.as_deref()).map_err(|e| anyhow::anyhow!("{e}"))?;
    println!(
        "deploy: {} on DDS domain {} ({}), {} Hz",
        onnx_path.display(),
        args.domain,
        args.network.as_deref().unwrap_or("all interfaces"),
        args.rate
    );
    if args.release_sport_mode {
        release_sport_mode(&dds, ReleaseTiming::default(), |s| println!("deploy: {s}"))
            .map_err(|e| anyhow::anyhow!("releasing the sport controller: {e}"))?;
    }

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // Without the keyboard's raw mode Ctrl-C is a signal; with it, a key
        // the controller maps to quit. Either way: damping, then exit.
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed))
            .context("installing the Ctrl-C handler")?;
    }
    let keyboard = !args.no_keyboard && std::io::stdin().is_terminal();
    if !args.no_keyboard && !keyboard {
        println!("deploy: stdin is not a terminal, so no keyboard control (gamepad only)");
    }
    if keyboard {
        println!("deploy: keys: {KEY_HELP}");
    }
    println!(
        "deploy: gamepad: L2+A stand, Start walk, L2+B passive; left stick vx, right stick yaw"
    );
    let opts = RuntimeOptions {
        rate_hz: args.rate,
        keyboard,
        log: args.log.clone(),
        duration: args.duration.map(Duration::from_secs_f64),
        lowcmd_listen: (!args.allow_shared_lowcmd).then_some(Duration::from_millis(500)),
        stamp_commands: args.stamp_commands,
        quit_after_silence: args.quit_after_silence.map(Duration::from_secs_f64),
        ..RuntimeOptions::default()
    };
    let mut say = say_line(keyboard);
    let report = runtime::run(&dds, &deploy, &mut controller, &opts, &stop, &mut say)?;
    let c = &report.counters;
    println!(
        "deploy: {} ticks, {} policy steps; states valid {}, bad CRC {}, non-finite {}; ended in {}",
        report.ticks, c.policy_steps, c.valid_states, c.bad_crc, c.not_finite, report.final_mode
    );
    println!(
        "deploy: tick period p50 {} us, p99 {} us, max {} us; policy tick p50 {} us, p99 {} us",
        report.period.quantile_us(0.5),
        report.period.quantile_us(0.99),
        report.period.max_us(),
        report.policy_tick.quantile_us(0.5),
        report.policy_tick.quantile_us(0.99)
    );
    if let Some(path) = &args.summary {
        let summary = DeploySummary {
            ticks: report.ticks,
            policy_steps: c.policy_steps,
            valid_states: c.valid_states,
            bad_crc: c.bad_crc,
            period_p50_us: report.period.quantile_us(0.5),
            period_p99_us: report.period.quantile_us(0.99),
            period_max_us: report.period.max_us(),
            policy_tick_p50_us: report.policy_tick.quantile_us(0.5),
            policy_tick_p99_us: report.policy_tick.quantile_us(0.99),
            state_to_command_p50_us: report.state_to_command.quantile_us(0.5),
            state_to_command_p99_us: report.state_to_command.quantile_us(0.99),
            final_mode: report.final_mode.to_string(),
        };
        randpol_core::checkpoint::write_atomic(path, &serde_json::to_vec_pretty(&summary)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: DeployArgs,
    }

    fn parse(flags: &[&str]) -> DeployArgs {
        let argv = ["randpol-robot", "export"].iter().chain(flags);
        Cli::try_parse_from(argv).unwrap().args
    }

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn the_defaults_are_the_robots_rule_with_a_one_second_grace() {
        let safety = safety_config(&parse(&[])).unwrap();
        assert_eq!(safety.state_timeout, ms(50));
        assert_eq!(safety.startup_grace, ms(1000));
        assert_eq!(safety.startup_state_timeout, ms(250));
        assert!(safety.require_state_crc);
        assert_eq!(safety.state_timeout, SafetyConfig::default().state_timeout);
    }

    #[test]
    fn the_flags_reach_the_safety_config() {
        let safety = safety_config(&parse(&[
            "--state-timeout-ms",
            "120",
            "--startup-grace-ms",
            "0",
            "--startup-state-timeout-ms",
            "300.5",
            "--no-state-crc",
        ]))
        .unwrap();
        assert_eq!(safety.state_timeout, ms(120));
        assert_eq!(safety.startup_grace, Duration::ZERO);
        assert_eq!(safety.startup_state_timeout, Duration::from_micros(300_500));
        assert!(!safety.require_state_crc);
    }

    #[test]
    fn bad_values_are_refused_naming_their_flag() {
        for (flags, says) in [
            (
                &["--state-timeout-ms", "0"][..],
                "--state-timeout-ms 0 must be above 0",
            ),
            (
                &["--state-timeout-ms=-5"],
                "--state-timeout-ms -5 must be above 0",
            ),
            (
                &["--state-timeout-ms", "NaN"],
                "--state-timeout-ms NaN is not a finite",
            ),
            (
                &["--state-timeout-ms", "inf"],
                "--state-timeout-ms inf is not a finite",
            ),
            (
                &["--state-timeout-ms", "1001"],
                "--state-timeout-ms 1001 is above its limit",
            ),
            (
                &["--startup-grace-ms=-1"],
                "--startup-grace-ms -1 must be 0",
            ),
            (
                &["--startup-grace-ms", "10001"],
                "--startup-grace-ms 10001 is above",
            ),
            (
                &["--startup-state-timeout-ms", "0"],
                "--startup-state-timeout-ms 0 must be above 0",
            ),
            (
                &["--startup-state-timeout-ms", "2001"],
                "--startup-state-timeout-ms 2001 is above",
            ),
            (
                &[
                    "--state-timeout-ms",
                    "300",
                    "--startup-state-timeout-ms",
                    "250",
                ],
                "--startup-state-timeout-ms 250 is below --state-timeout-ms 300",
            ),
        ] {
            let err = safety_config(&parse(flags)).unwrap_err().to_string();
            assert!(err.contains(says), "{flags:?}: {err}");
        }
        // Without --startup-state-timeout-ms, a longer --state-timeout-ms
        // raises the start-up bound with it.
        let longer = safety_config(&parse(&["--state-timeout-ms", "300"])).unwrap();
        assert_eq!(longer.startup_state_timeout, ms(300));
        // At the limits, and a start-up bound equal to the timeout.
        let edge = [
            "--state-timeout-ms",
            "1000",
            "--startup-state-timeout-ms",
            "1000",
        ];
        assert!(safety_config(&parse(&edge)).is_ok());
        assert!(safety_config(&parse(&["--startup-grace-ms", "10000"])).is_ok());
    }
}
