//! `randpol sim2sim EXPORT_DIR`: the hardware test before the hardware.
//! Starts `randpol sim` and `randpol deploy` as two processes that talk
//! real DDS on loopback, as a simulated robot and its controller would,
//! drives the robot through a test protocol with the simulator's scripted
//! gamepad (stand up, walk, the forward and turning commands) and prints
//! the paper's hardware table; then the same under each shift a real Go2
//! may bring, one per row: joint damping 0.1 and 2 (unitree_mujoco's and
//! Menagerie's Go2 differ that much), joint friction 0 and 0.3 N m, Kp
//! -20% and +20%, 20 ms command latency, a 1.5 kg payload, ground friction
//! 0.4, a sideways push while walking, the 2 ms and 5 ms physics steps.
//! Prints and writes the robustness table (per row the forward-velocity
//! MAE and RMSE, the yaw-rate error, falls) and each row's own protocol
//! table: `sim2sim.md` and `sim2sim.json` in the export folder.
//!
//! Every row runs the protocol on the wall clock (the controller is a real
//! process with real timing), so the full table takes about a minute per
//! row on the hardware protocol (14 min for 13 rows); `--rows` picks some.

use crate::sim::ProtocolKind;
use anyhow::{Context, Result, bail};
use clap::Args;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[derive(Args, Debug, Clone)]
pub struct Sim2SimArgs {
    /// The folder `randpol export` wrote (policy.onnx and deploy.toml), or
    /// the folder above it that holds `exported/`.
    pub export_dir: PathBuf,
    #[arg(long, value_enum, default_value = "hardware")]
    pub protocol: ProtocolKind,
    /// Only the nominal simulator, no shifted ones.
    #[arg(long, conflicts_with = "rows")]
    pub no_shifts: bool,
    /// Only these rows, by key, comma-separated (e.g. `nominal,push`):
    /// nominal, damping-0.1, damping-2, joint-friction-0,
    /// joint-friction-0.3, kp-0.8, kp-1.2, latency-20, payload-1.5,
    /// ground-friction-0.4, push, step-2ms, step-5ms.
    #[arg(long, value_delimiter = ',')]
    pub rows: Option<Vec<String>>,
    /// Run the simulator on this Go2 MJCF (`randpol sim --model`) instead
    /// of the project's model.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// DDS domain on loopback (default: one derived from the process id, so
    /// two runs on one machine do not meet).
    #[arg(long)]
    pub domain: Option<u16>,
    /// Where sim2sim.md/json and the logs go (default: the export folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The simulator's physics step (ms) for every row but the step rows:
    /// 1 (the default on the project's model), 2 (unitree_mujoco's C++
    /// simulator) or 5 (training's). Default with --model: the file's.
    #[arg(long)]
    pub physics_step_ms: Option<u32>,
}

/// One simulator variant: the nominal robot with at most one thing
/// changed.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Shift {
    /// What `--rows` selects it by.
    pub key: String,
    pub name: String,
    pub latency_ms: u32,
    /// Ground friction.
    pub friction: Option<f64>,
    pub payload_kg: f64,
    pub joint_damping: Option<f64>,
    pub joint_frictionloss: Option<f64>,
    pub kp_scale: Option<f64>,
    /// A sideways kick of the base's velocity (m/s), at [`PUSH_AT`].
    pub push_vy: Option<f64>,
    /// Overrides the run's physics step.
    pub physics_step_ms: Option<u32>,
}

/// The push row's kick: about what a person's shove of a 15 kg robot
/// gives, as the issue that asked for the row puts it.
pub const PUSH_VY: f64 = 0.5;

/// When the push lands: at the start of the scored part of the straight
/// segment whose command is nearest 0.5 m/s, once the gait has settled at
/// it, so that the segment's scores include the recovery.
fn push_at(protocol: &randpol_sim::Protocol) -> f64 {
    let s = protocol
        .segments
        .iter()
        .filter(|s| s.wz == 0.0)
        .min_by(|a, b| (a.vx - 0.5).abs().total_cmp(&(b.vx - 0.5).abs()))
        .or(protocol.segments.first())
        .expect("a protocol has segments");
    s.start + protocol.settle
}

impl Shift {
    pub fn all() -> Vec<Shift> {
        let s = |key: &str, name: &str| Shift {
            key: key.into(),
            name: name.into(),
            ..Shift::default()
        };
        vec![
            s("nominal", "nominal"),
            Shift {
                joint_damping: Some(0.1),
                ..s("damping-0.1", "joint damping 0.1")
            },
            Shift {
                joint_damping: Some(2.0),
                ..s("damping-2", "joint damping 2.0")
            },
            Shift {
                joint_frictionloss: Some(0.0),
                ..s("joint-friction-0", "joint friction 0")
            },
            Shift {
                joint_frictionloss: Some(0.3),
                ..s("joint-friction-0.3", "joint friction 0.3 N m")
            },
            Shift {
                kp_scale: Some(0.8),
                ..s("kp-0.8", "Kp -20%")
            },
            Shift {
                kp_scale: Some(1.2),
                ..s("kp-1.2", "Kp +20%")
            },
            Shift {
                latency_ms: 20,
                ..s("latency-20", "latency 20 ms")
            },
            Shift {
                payload_kg: 1.5,
                ..s("payload-1.5", "payload +1.5 kg")
            },
            Shift {
                friction: Some(0.4),
                ..s("ground-friction-0.4", "ground friction 0.4")
            },
            Shift {
                push_vy: Some(PUSH_VY),
                ..s("push", "push 0.5 m/s sideways")
            },
            Shift {
                physics_step_ms: Some(2),
                ..s("step-2ms", "physics step 2 ms")
            },
            Shift {
                physics_step_ms: Some(5),
                ..s("step-5ms", "physics step 5 ms")
            },
        ]
    }

    /// The rows of `keys` in table order; an unknown key is refused with
    /// the list of known ones.
    pub fn select(keys: &[String]) -> Result<Vec<Shift>> {
        let all = Shift::all();
        for k in keys {
            if !all.iter().any(|s| &s.key == k) {
                bail!(
                    "sim2sim --rows: no row '{k}' (rows: {})",
                    all.iter()
                        .map(|s| s.key.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
        }
        Ok(all.into_iter().filter(|s| keys.contains(&s.key)).collect())
    }
}

#[derive(Serialize)]
struct RunResult {
    shift: Shift,
    /// The physics step the row ran at (ms).
    physics_step_ms: Option<u32>,
    /// Mean absolute yaw-rate error (rad/s) over the turning segments
    /// (over every segment when the protocol has no turns).
    yaw_rate_mae: Option<f64>,
    /// Whether the push landed (push rows only).
    pushed: Option<bool>,
    table: Option<randpol_sim::ProtocolTable>,
    /// State published -> stamped command received, across both processes
    /// (µs): p50, p99, max.
    latency_us: Option<[u32; 3]>,
    sim_overruns: u64,
    sim_catch_up_steps: u64,
    sim_lag_ms: u64,
    deploy: Option<randpol_robot::DeploySummary>,
}

struct Killer(Child);

impl Drop for Killer {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn wait_exit(child: &mut Killer, what: &str, timeout: Duration) -> Result<()> {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(status) = child.0.try_wait()? {
            if !status.success() {
                bail!("{what} exited with {status}");
            }
            return Ok(());
        }
        if Instant::now() > deadline {
            bail!("{what} did not finish within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn run_one(
    exe: &Path,
    export: &Path,
    args: &Sim2SimArgs,
    shift: &Shift,
    domain: u16,
    out: &Path,
    tag: &str,
) -> Result<RunResult> {
    let record = out.join(format!("sim2sim-{tag}.sim.json"));
    let summary = out.join(format!("sim2sim-{tag}.deploy.json"));
    let log = out.join(format!("sim2sim-{tag}.csv"));
    let length = args.protocol.protocol().duration();
    let mut sim = Command::new(exe);
    sim.args(["sim", "--network", "lo", "--torque-speed-curve"])
        .args(["--domain", &domain.to_string()])
        .args(["--protocol", &args.protocol.name()])
        .args(["--latency-ms", &shift.latency_ms.to_string()])
        .args(["--payload", &shift.payload_kg.to_string()])
        .args(["--wait", "60"])
        .arg("--record")
        .arg(&record);
    if let Some(ms) = shift.physics_step_ms.or(args.physics_step_ms) {
        sim.args(["--physics-step-ms", &ms.to_string()]);
    }
    if let Some(m) = &args.model {
        sim.arg("--model").arg(m);
    }
    if let Some(f) = shift.friction {
        sim.args(["--friction", &f.to_string()]);
    }
    if let Some(d) = shift.joint_damping {
        sim.args(["--joint-damping", &d.to_string()]);
    }
    if let Some(f) = shift.joint_frictionloss {
        sim.args(["--joint-frictionloss", &f.to_string()]);
    }
    if let Some(k) = shift.kp_scale {
        sim.args(["--kp-scale", &k.to_string()]);
    }
    if let Some(vy) = shift.push_vy {
        let at = push_at(&args.protocol.protocol());
        sim.args(["--push-at", &at.to_string(), "--push-vy", &vy.to_string()]);
    }
    let mut sim = Killer(
        sim.stdout(Stdio::null())
            .spawn()
            .context("starting `randpol sim`")?,
    );
    let mut deploy = Killer(
        Command::new(exe)
            .arg("deploy")
            .arg(export)
            .args(["--network", "lo", "--no-keyboard", "--stamp-commands"])
            .args(["--domain", &domain.to_string()])
            // The simulator ends the run; the controller then hears nothing
            // and quits through damping.
            .args(["--quit-after-silence", "0.5"])
            .arg("--log")
            .arg(&log)
            .arg("--summary")
            .arg(&summary)
            .stdout(Stdio::null())
            .spawn()
            .context("starting `randpol deploy`")?,
    );
    let budget = Duration::from_secs_f64(length + 90.0);
    wait_exit(&mut sim, "randpol sim", budget)?;
    wait_exit(&mut deploy, "randpol deploy", Duration::from_secs(30))?;
    let rec: crate::sim::SimRecord = serde_json::from_slice(
        &std::fs::read(&record).with_context(|| format!("reading {}", record.display()))?,
    )
    .with_context(|| format!("parsing {}", record.display()))?;
    let deploy_summary = std::fs::read(&summary)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok());
    let yaw_rate_mae = rec.table.as_ref().map(yaw_rate_mae);
    Ok(RunResult {
        shift: shift.clone(),
        physics_step_ms: rec.options.physics_step_ms,
        yaw_rate_mae,
        pushed: shift.push_vy.map(|_| rec.pushed),
        table: rec.table,
        latency_us: rec.latency_us,
        sim_overruns: rec.overruns,
        sim_catch_up_steps: rec.catch_up_steps,
        sim_lag_ms: rec.lag_ms,
        deploy: deploy_summary,
    })
}

/// Pooled over the samples of the turning segments, or of all segments
/// when there are none.
fn yaw_rate_mae(t: &randpol_sim::ProtocolTable) -> f64 {
    let turning: Vec<_> = t.rows.iter().filter(|r| r.wz_cmd != 0.0).collect();
    let rows = if turning.is_empty() {
        t.rows.iter().collect()
    } else {
        turning
    };
    let n = rows.iter().map(|r| r.samples as f64).sum::<f64>().max(1.0);
    rows.iter()
        .map(|r| r.wz_mae * r.samples as f64)
        .sum::<f64>()
        / n
}

/// The robustness table: one line per row.
fn summary_markdown(results: &[RunResult]) -> String {
    let mut s = String::from(
        "| row | physics step (ms) | forward MAE (m/s) | forward RMSE (m/s) | yaw-rate MAE (rad/s) | fell |\n\
         |---|---|---|---|---|---|\n",
    );
    for r in results {
        let step = r.physics_step_ms.map_or("?".into(), |ms| ms.to_string());
        match &r.table {
            Some(t) => {
                s += &format!(
                    "| {} | {step} | {:.3} | {:.3} | {:.3} | {} |\n",
                    r.shift.name,
                    t.forward_mae,
                    t.forward_rmse,
                    r.yaw_rate_mae.unwrap_or(f64::NAN),
                    if t.fell { "yes" } else { "no" }
                )
            }
            None => s += &format!("| {} | {step} | - | - | - | - |\n", r.shift.name),
        }
    }
    s
}

pub fn run(args: Sim2SimArgs) -> Result<()> {
    let shifts: Vec<Shift> = match (&args.rows, args.no_shifts) {
        (Some(keys), _) => Shift::select(keys)?,
        (None, true) => Shift::all().into_iter().take(1).collect(),
        (None, false) => Shift::all(),
    };
    if let Some(m) = &args.model {
        // Refused here rather than once per row inside `randpol sim`.
        randpol_sim::SimRobot::new(randpol_sim::SimOptions {
            model: Some(m.clone()),
            physics_step_ms: args.physics_step_ms,
            ..randpol_sim::SimOptions::default()
        })
        .map_err(|e| anyhow::anyhow!("sim2sim --model: {e}"))?;
    }
    let (toml, _) = randpol_robot::export_files(&args.export_dir)?;
    let export = toml.parent().unwrap().to_path_buf();
    let out = args.out.clone().unwrap_or_else(|| export.clone());
    std::fs::create_dir_all(&out)?;
    let exe = std::env::current_exe().context("finding the randpol binary")?;
    let domain = args
        .domain
        // Below 100: higher domains' UDP ports fall into the ephemeral
        // range, where another socket may hold them.
        .unwrap_or(2 + (std::process::id() % 97) as u16);
    let mut results = Vec::new();
    let started = Instant::now();
    let mut details = String::new();
    let head = format!(
        "# sim2sim: {} through `randpol deploy` on `randpol sim` (DDS on loopback)\n\n\
         Protocol `{}`: stand (L2+A), walk (Start), each command held, scored after it settles. \
         Model: {}. Each row shifts one thing from the nominal robot; the push row kicks the \
         base {PUSH_VY} m/s sideways at {} s, as the scoring of the segment nearest 0.5 m/s \
         begins.\n\n",
        export.display(),
        args.protocol.name(),
        args.model
            .as_ref()
            .map_or("the project's Go2".to_string(), |p| format!(
                "`{}`",
                p.display()
            )),
        push_at(&args.protocol.protocol())
    );
    for (i, shift) in shifts.iter().enumerate() {
        println!("sim2sim: {} ...", shift.name);
        let tag = format!("{}-{}", args.protocol.name(), i);
        let r = run_one(&exe, &export, &args, shift, domain, &out, &tag)
            .with_context(|| format!("sim2sim run '{}'", shift.name))?;
        if let Some(t) = &r.table {
            let text = t.markdown(&shift.name);
            print!("{text}");
            details += &text;
        }
        let mut timing = format!(
            "sim: {} late ticks, {} catch-up steps, {} ms behind the wall clock at the end; ",
            r.sim_overruns, r.sim_catch_up_steps, r.sim_lag_ms
        );
        if let Some(l) = r.latency_us {
            timing += &format!(
                "state-to-command latency p50 {} us, p99 {} us, max {} us",
                l[0], l[1], l[2]
            );
        }
        if let Some(d) = &r.deploy {
            timing += &format!(
                "; deploy control period p50 {} us, p99 {} us; policy tick p50 {} us, p99 {} us",
                d.period_p50_us, d.period_p99_us, d.policy_tick_p50_us, d.policy_tick_p99_us
            );
        }
        println!("{timing}\n");
        details += &format!("\n{timing}.\n\n");
        results.push(r);
    }
    let table = summary_markdown(&results);
    let took = started.elapsed().as_secs_f64();
    println!(
        "sim2sim: robustness table ({} rows, {took:.0} s)\n\n{table}",
        results.len()
    );
    let md = format!(
        "{head}## Robustness\n\n{table}\n{} rows in {took:.0} s of wall time.\n\n## Per row\n\n{details}",
        results.len()
    );
    randpol_core::checkpoint::write_atomic(&out.join("sim2sim.md"), md.as_bytes())?;
    crate::sim::write_json(&out.join("sim2sim.json"), &results)?;
    println!("sim2sim: wrote {}", out.join("sim2sim.md").display());
    Ok(())
}
