//! `randpol sim2sim EXPORT_DIR`: the hardware test before the hardware.
//! Starts `randpol sim` and `randpol deploy` as two processes that talk
//! real DDS on loopback, as a simulated robot and its controller would,
//! drives the robot through a test protocol with the simulator's scripted
//! gamepad (stand up, walk, the forward and turning commands) and prints
//! the paper's hardware table; then the same under shifts the robot will
//! bring (20 ms latency, friction 0.4, a 1.5 kg payload). Writes
//! `sim2sim.md` and `sim2sim.json` into the export folder.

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
    #[arg(long)]
    pub no_shifts: bool,
    /// DDS domain on loopback (default: one derived from the process id, so
    /// two runs on one machine do not meet).
    #[arg(long)]
    pub domain: Option<u16>,
    /// Where sim2sim.md/json and the logs go (default: the export folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The simulator's physics step (ms) for every run: 1 (default), 2
    /// (unitree_mujoco's C++ simulator) or 5 (training's).
    #[arg(long, default_value_t = 1)]
    pub physics_step_ms: u32,
}

/// One simulator variant.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Shift {
    pub name: String,
    pub latency_ms: u32,
    pub friction: Option<f64>,
    pub payload_kg: f64,
}

impl Shift {
    fn all() -> Vec<Shift> {
        let s = |name: &str, latency_ms, friction, payload_kg| Shift {
            name: name.into(),
            latency_ms,
            friction,
            payload_kg,
        };
        vec![
            s("nominal", 0, None, 0.0),
            s("latency 20 ms", 20, None, 0.0),
            s("friction 0.4", 0, Some(0.4), 0.0),
            s("payload +1.5 kg", 0, None, 1.5),
        ]
    }
}

#[derive(Serialize)]
struct RunResult {
    shift: Shift,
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
        .args(["--physics-step-ms", &args.physics_step_ms.to_string()])
        .args(["--wait", "60"])
        .arg("--record")
        .arg(&record);
    if let Some(f) = shift.friction {
        sim.args(["--friction", &f.to_string()]);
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
    Ok(RunResult {
        shift: shift.clone(),
        table: rec.table,
        latency_us: rec.latency_us,
        sim_overruns: rec.overruns,
        sim_catch_up_steps: rec.catch_up_steps,
        sim_lag_ms: rec.lag_ms,
        deploy: deploy_summary,
    })
}

pub fn run(args: Sim2SimArgs) -> Result<()> {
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
    let shifts: Vec<Shift> = if args.no_shifts {
        Shift::all().into_iter().take(1).collect()
    } else {
        Shift::all()
    };
    let mut results = Vec::new();
    let mut md = format!(
        "# sim2sim: {} through `randpol deploy` on `randpol sim` (DDS on loopback)\n\n\
         Protocol `{}`: stand (L2+A), walk (Start), each command held, scored after it settles. \
         Physics step {} ms.\n\n",
        export.display(),
        args.protocol.name(),
        args.physics_step_ms
    );
    for (i, shift) in shifts.iter().enumerate() {
        println!("sim2sim: {} ...", shift.name);
        let tag = format!("{}-{}", args.protocol.name(), i);
        let r = run_one(&exe, &export, &args, shift, domain, &out, &tag)
            .with_context(|| format!("sim2sim run '{}'", shift.name))?;
        if let Some(t) = &r.table {
            let text = t.markdown(&shift.name);
            print!("{text}");
            md += &text;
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
        md += &format!("\n{timing}.\n\n");
        results.push(r);
    }
    randpol_core::checkpoint::write_atomic(&out.join("sim2sim.md"), md.as_bytes())?;
    crate::sim::write_json(&out.join("sim2sim.json"), &results)?;
    println!("sim2sim: wrote {}", out.join("sim2sim.md").display());
    Ok(())
}
