//! The robot side end to end, through the `randpol` binary: `deploy` on
//! `sim` over real DDS (sim2sim's smoke protocol), the refusal to run
//! beside another controller (a real Cyclone DDS peer publishing on
//! rt/lowcmd), and a broken export named for what is wrong.
//!
//! The policy is the committed export in assets/policies/go2-flat-randpol-2ms,
//! trained with the physics at 2 ms so that it tracks on the simulator's
//! 1 ms physics (docs/deploy.md gives the command that made it and why).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn policy() -> PathBuf {
    root().join("assets/policies/go2-flat-randpol-2ms")
}

fn randpol() -> Command {
    Command::new(env!("CARGO_BIN_EXE_randpol"))
}

/// A DDS domain of this test process's own (and per test), so parallel
/// runs on one machine do not meet.
/// Below 100, so that the domain's UDP ports stay out of the ephemeral
/// port range (see randpol-dds's tests/cyclone_peer.rs).
fn domain(offset: u32) -> String {
    (2 + offset + 3 * (std::process::id() % 32)).to_string()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("randpol-robot-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn sim2sim_smoke_walks_at_half_a_metre_per_second() {
    let out = scratch("sim2sim");
    let run = randpol()
        .arg("sim2sim")
        .arg(policy())
        .args(["--protocol", "smoke", "--no-shifts", "--domain", &domain(0)])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "sim2sim failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("sim2sim.json")).unwrap()).unwrap();
    let table = &results[0]["table"];
    let row = &table["rows"][0];
    assert_eq!(row["vx_cmd"], 0.5);
    // 8 s scored at 50 Hz.
    assert!(row["samples"].as_u64().unwrap() >= 390, "{row}");
    assert_eq!(table["fell"], false, "{stdout}");
    // Measured: 0.051-0.057 m/s (about 0.55 m/s walked for 0.5).
    let mae = row["vx_mae"].as_f64().unwrap();
    assert!(mae < 0.15, "forward-velocity MAE {mae} m/s:\n{stdout}");
    // The command path really was measured across both processes.
    let latency = results[0]["latency_us"][0].as_u64().unwrap();
    assert!(latency > 0 && latency < 20_000, "{latency} us");
    assert!(out.join("sim2sim.md").is_file());
}

#[test]
fn deploy_refuses_when_another_process_sends_lowcmd() {
    let cyclone = root().join("third_party/cyclonedds-11.0.1");
    assert!(cyclone.is_dir(), "run `make setup` first");
    let d = domain(1);
    let mut peer = Command::new(std::env::var("PYTHON").unwrap_or_else(|_| "python3".into()))
        .arg(root().join("scripts/dds/peer.py"))
        .args(["--domain", &d, "--interface", "lo", "--publish-lowcmd"])
        .args(["--commands", "1000000", "--seconds", "40"])
        .env(
            "PYTHONPATH",
            format!(
                "{}:{}",
                cyclone.display(),
                root().join("scripts/dds").display()
            ),
        )
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(peer.stdout.take().unwrap()).lines();
    let ready = lines.next().unwrap().unwrap();
    assert!(ready.contains("ready"), "{ready}");
    let started = Instant::now();
    let run = randpol()
        .arg("deploy")
        .arg(policy())
        .args(["--domain", &d, "--network", "lo", "--no-keyboard"])
        .output()
        .unwrap();
    let _ = peer.kill();
    let _ = peer.wait();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        !run.status.success(),
        "deploy ran beside another controller"
    );
    assert!(
        stderr.contains("already sending on rt/lowcmd"),
        "unexpected error: {stderr}"
    );
    assert!(started.elapsed() < Duration::from_secs(20));
}

fn copy_export(to: &Path) {
    let from = policy().join("exported");
    std::fs::create_dir_all(to).unwrap();
    for f in ["policy.onnx", "deploy.toml"] {
        std::fs::copy(from.join(f), to.join(f)).unwrap();
    }
}

#[test]
fn deploy_names_what_is_wrong_with_an_export() {
    let dir = scratch("broken");
    copy_export(&dir);
    let toml = dir.join("deploy.toml");
    let text = std::fs::read_to_string(&toml).unwrap();
    std::fs::write(
        &toml,
        text.replace("step_dt = 0.02", "step_dt = 0.02\nstep_hz = 50"),
    )
    .unwrap();
    let run = randpol()
        .arg("deploy")
        .arg(&dir)
        .args(["--no-keyboard", "--domain", &domain(2)])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(
        stderr.contains("deploy.toml") && stderr.contains("step_hz"),
        "{stderr}"
    );

    // An observation width the ONNX file does not take.
    copy_export(&dir);
    let text = std::fs::read_to_string(&toml).unwrap();
    std::fs::write(&toml, text.replace("dim = 45", "dim = 48")).unwrap();
    let run = randpol()
        .arg("deploy")
        .arg(&dir)
        .args(["--no-keyboard", "--domain", &domain(2)])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(stderr.contains("observation"), "{stderr}");
}
