//! `randpol sim --model` and `randpol sim2sim --model` on a Go2 model this
//! project did not write: MuJoCo Menagerie's go2.xml, which `make setup`
//! unpacks into third_party/menagerie-go2 (scripts/setup-go2-model.sh);
//! and the refusals a user meets with a model that does not fit, or a
//! robustness row that does not exist, before anything starts.
//!
//! The policy is the committed export in assets/policies/go2-flat-randpol-2ms
//! (trained at a 2 ms physics step, Menagerie's own).

use std::path::{Path, PathBuf};
use std::process::Command;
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

fn menagerie_go2() -> PathBuf {
    let xml = root().join("third_party/menagerie-go2/go2.xml");
    assert!(
        xml.is_file(),
        "{} is missing: run `make setup` (scripts/setup-go2-model.sh unpacks MuJoCo Menagerie's Go2 there)",
        xml.display()
    );
    xml
}

/// A DDS domain of this test process's own, below 100 (see robot.rs), and
/// apart from robot.rs's 2..98 pattern by its offset.
fn domain(offset: u32) -> String {
    (3 + offset + 5 * (std::process::id() % 18)).to_string()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("randpol-sim-model-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// go2.xml with a position servo on FL_hip, its meshes read from
/// third_party.
fn position_actuator_copy(dir: &Path) -> PathBuf {
    let xml = menagerie_go2();
    let meshes = xml.parent().unwrap().join("assets").canonicalize().unwrap();
    let text = std::fs::read_to_string(&xml)
        .unwrap()
        .replace(
            r#"meshdir="assets""#,
            &format!(r#"meshdir="{}""#, meshes.display()),
        )
        .replace(
            r#"<motor class="abduction" name="FL_hip" joint="FL_hip_joint"/>"#,
            r#"<position name="FL_hip" joint="FL_hip_joint" kp="20"/>"#,
        );
    assert!(text.contains("<position"));
    let path = dir.join("go2-position.xml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn sim_on_menagerie_go2_says_what_it_added_and_what_it_kept() {
    // No controller: the simulator loads the model, reports, then gives up
    // waiting for LowCmd after 1 s.
    let run = randpol()
        .arg("sim")
        .arg("--model")
        .arg(menagerie_go2())
        .args(["--domain", &domain(0), "--wait", "1"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(stderr.contains("no LowCmd"), "{stderr}");
    assert!(
        stdout.contains("has no ground") && stdout.contains("added a plane"),
        "{stdout}"
    );
    assert!(
        stdout.contains("physics step 2 ms (the file's timestep)")
            && stdout.contains("damping 2, armature 0.01, frictionloss 0.2"),
        "{stdout}"
    );
}

#[test]
fn sim_refuses_a_model_that_does_not_fit_before_it_touches_the_network() {
    let dir = scratch("refusals");
    let started = Instant::now();
    let run = randpol()
        .arg("sim")
        .arg("--model")
        .arg(position_actuator_copy(&dir))
        .args(["--domain", &domain(1)])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(
        stderr.contains("actuator 'FL_hip' on joint 'FL_hip_joint' is a position actuator (kp 20)"),
        "{stderr}"
    );

    let run = randpol()
        .arg("sim")
        .arg("--model")
        .arg(root().join("third_party/menagerie-go2/go2-missing.xml"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(
        stderr.contains("no file") && stderr.contains("make setup"),
        "{stderr}"
    );

    // sim2sim checks the model and the rows once, before its first run.
    let run = randpol()
        .arg("sim2sim")
        .arg(policy())
        .arg("--model")
        .arg(position_actuator_copy(&dir))
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(
        stderr.contains("sim2sim --model") && stderr.contains("position actuator"),
        "{stderr}"
    );
    let run = randpol()
        .arg("sim2sim")
        .arg(policy())
        .args(["--rows", "nominal,damping-3"])
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(
        stderr.contains("no row 'damping-3'") && stderr.contains("damping-2"),
        "{stderr}"
    );
    assert!(!dir.join("sim2sim.json").exists());
    assert!(started.elapsed() < Duration::from_secs(30));
}

#[test]
fn sim2sim_on_menagerie_go2_stands_up_and_walks_without_falling() {
    let out = scratch("menagerie");
    let run = randpol()
        .arg("sim2sim")
        .arg(policy())
        .arg("--model")
        .arg(menagerie_go2())
        .args([
            "--protocol",
            "smoke",
            "--rows",
            "nominal",
            "--domain",
            &domain(2),
        ])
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
    let r = &results[0];
    assert_eq!(r["shift"]["key"], "nominal");
    assert_eq!(r["physics_step_ms"], 2, "Menagerie's own step");
    let table = &r["table"];
    assert_eq!(table["fell"], false, "{stdout}");
    let row = &table["rows"][0];
    assert!(row["samples"].as_u64().unwrap() >= 390, "{row}");
    // Measured 0.17 m/s for the 0.5 commanded: Menagerie's joint damping 2
    // is 20 times the damping this policy was trained with (issue 28); it
    // walks forward, slowly, and stays up.
    let vx = row["vx"].as_f64().unwrap();
    assert!(vx > 0.08, "measured vx {vx} m/s:\n{stdout}");

    // The deploy's FixStand stood the robot up before Start (3.5 s on the
    // script's clock): the base is up off the floor at 3.2 s.
    let rec: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("sim2sim-smoke-0.sim.json")).unwrap())
            .unwrap();
    assert_eq!(
        rec["options"]["model"],
        menagerie_go2().display().to_string()
    );
    let standing = rec["samples"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| (s[0].as_f64().unwrap() - 3.2).abs() < 1e-6)
        .expect("a sample at 3.2 s");
    let height = standing[5].as_f64().unwrap();
    assert!(height > 0.25, "base at {height} m after FixStand");
    let md = std::fs::read_to_string(out.join("sim2sim.md")).unwrap();
    assert!(
        md.contains("## Robustness") && md.contains("| nominal | 2 |"),
        "{md}"
    );
}
