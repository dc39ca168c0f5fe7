//! RustDDS against a real Cyclone DDS on loopback, both ways.
//!
//! The peers are Python programs on Cyclone DDS 11.0.1 (installed by
//! `make setup` into third_party/). `scripts/dds/peer.py` publishes `LowState_` with Unitree's
//! CRC, checks the CRC of every `LowCmd_` it receives and echoes the first
//! motor's command back in its state. The test passes only if our reader
//! decoded Cyclone's state with a valid CRC, Cyclone decoded our commands
//! with valid CRCs, and our command's values came back.
//! `scripts/dds/services.py` stands in for the robot's motion_switcher and
//! sport services, for the sport-mode release.
//!
//! The same exchange runs against Cyclone DDS 0.10.2, the robot's own
//! version, through a C peer (`scripts/dds/c-peer`, built on Debian's
//! 0.10.2 packages by `scripts/setup-cyclonedds-c.sh`), which behaves as
//! peer.py does.

use randpol_dds::RustDds;
use randpol_go2_sdk::api::{ReleaseTiming, release_sport_mode};
use randpol_go2_sdk::{
    LowCmd, LowState, SampleReader, SampleWriter, TOPIC_LOWCMD, TOPIC_LOWSTATE, Transport,
};
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

struct Peer {
    child: Child,
    lines: Receiver<String>,
}

impl Peer {
    fn start(domain: u16, commands: usize) -> Peer {
        Self::spawn(
            "peer.py",
            &[
                "--domain",
                &domain.to_string(),
                "--commands",
                &commands.to_string(),
                "--seconds",
                "30",
            ],
        )
    }

    /// The C peer on Cyclone DDS 0.10.2, with peer.py's flags and lines.
    fn start_c(domain: u16, commands: usize) -> Peer {
        let exe = root().join("third_party/cyclonedds-0.10.2/bin/lowlevel-peer");
        assert!(
            exe.is_file(),
            "{} is missing: run `make setup` (scripts/setup-cyclonedds-c.sh)",
            exe.display()
        );
        let mut cmd = Command::new(&exe);
        cmd.args(["--interface", "lo", "--domain", &domain.to_string()])
            .args(["--commands", &commands.to_string(), "--seconds", "30"]);
        Self::from_command(cmd, "lowlevel-peer")
    }

    fn spawn(script: &str, args: &[&str]) -> Peer {
        let cyclone = root().join("third_party/cyclonedds-11.0.1");
        assert!(
            cyclone.is_dir(),
            "{} is missing: run `make setup` (scripts/setup-cyclonedds.sh)",
            cyclone.display()
        );
        let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
        let mut cmd = Command::new(python);
        cmd.arg(root().join("scripts/dds").join(script))
            .args(["--interface", "lo"])
            .args(args)
            .env(
                "PYTHONPATH",
                format!(
                    "{}:{}",
                    cyclone.display(),
                    root().join("scripts/dds").display()
                ),
            );
        Self::from_command(cmd, script)
    }

    fn from_command(mut cmd: Command, name: &str) -> Peer {
        let mut child = cmd
            .stdout(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("start {name}: {e}"));
        let stdout = child.stdout.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        Peer { child, lines }
    }

    /// The next line whose event is `event`, within `timeout`.
    fn expect(&self, event: &str, timeout: Duration) -> String {
        let deadline = Instant::now() + timeout;
        let tag = format!("\"event\": \"{event}\"");
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) if line.contains(&tag) => return line,
                Ok(_) => continue,
                Err(e) => panic!("peer: no '{event}' line within {timeout:?} ({e})"),
            }
        }
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A domain of its own per test process, so parallel test runs on one
/// machine do not see each other. Kept below 100: a domain's well-known
/// UDP ports are 7400 + 250 d + ..., and above d = 100 they fall into
/// Linux's ephemeral range (32768-60999), where any other socket may
/// already hold them (Cyclone then fails to start: "failed to bind").
fn test_domain(offset: u16) -> u16 {
    2 + offset + 3 * (std::process::id() % 32) as u16
}

fn json_number(line: &str, key: &str) -> f64 {
    let tag = format!("\"{key}\": ");
    let at = line
        .find(&tag)
        .unwrap_or_else(|| panic!("no {key} in {line}"))
        + tag.len();
    let rest = &line[at..];
    let end = rest.find([',', '}']).unwrap();
    rest[..end].trim().parse().unwrap()
}

const COMMANDS: usize = 60;

#[test]
fn lowstate_from_cyclone_and_lowcmd_to_cyclone() {
    let domain = test_domain(0);
    exchange(Peer::start(domain, COMMANDS), domain);
}

#[test]
fn lowstate_and_lowcmd_with_the_robots_cyclone_0_10_2() {
    let domain = test_domain(2);
    let peer = Peer::start_c(domain, COMMANDS);
    let ready = exchange(peer, domain);
    assert!(ready.contains("\"cyclonedds\": \"0.10.2\""), "{ready}");
}

/// Both directions against `peer`; returns its "ready" line.
fn exchange(peer: Peer, domain: u16) -> String {
    let ready = peer.expect("ready", Duration::from_secs(20));

    let dds = RustDds::new(domain, Some("lo")).unwrap();
    let mut states = dds.reader::<LowState>(TOPIC_LOWSTATE).unwrap();
    let mut commands = dds.writer::<LowCmd>(TOPIC_LOWCMD).unwrap();

    // Cyclone -> Rust: its LowState decodes, with a valid CRC and the
    // pattern's values (bandwidth is leaf 9: (9 * 1009 + 7) % 65536).
    let mut state = LowState::default();
    let taken = states
        .wait_latest(&mut state, Duration::from_secs(15))
        .unwrap();
    assert!(taken.samples > 0, "no LowState from Cyclone within 15 s");
    assert_eq!(taken.undecodable, 0);
    assert!(state.crc_ok(), "Cyclone's LowState fails its CRC");
    assert_eq!(state.bandwidth, 9088);
    let first_tick = state.tick;

    // Rust -> Cyclone: commands with a CRC; the peer echoes motor 0's q and
    // kp into motor_state[0].q / .dq once it has checked the CRC.
    let mut cmd = LowCmd::stop();
    cmd.motor_cmd[0].q = 0.625;
    cmd.motor_cmd[0].kp = 42.0;
    cmd.fill_crc();
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut echoed = false;
    while Instant::now() < deadline {
        commands.write(&cmd).unwrap();
        std::thread::sleep(Duration::from_millis(5));
        if states.take_latest(&mut state).unwrap().samples > 0
            && state.motor_state[0].q == 0.625
            && state.motor_state[0].dq == 42.0
        {
            assert!(state.crc_ok());
            echoed = true;
            break;
        }
    }
    assert!(echoed, "Cyclone never echoed our LowCmd");
    assert!(state.tick > first_tick);

    // Keep commanding until the peer has checked COMMANDS of them.
    let done = loop {
        commands.write(&cmd).unwrap();
        std::thread::sleep(Duration::from_millis(5));
        if let Ok(line) = peer.lines.try_recv()
            && line.contains("\"event\": \"done\"")
        {
            break line;
        }
        assert!(Instant::now() < deadline, "peer did not finish");
    };
    assert_eq!(json_number(&done, "crc_bad"), 0.0, "{done}");
    assert!(json_number(&done, "received") >= COMMANDS as f64, "{done}");
    ready
}

#[test]
fn sport_mode_release_against_cyclone_services() {
    let domain = test_domain(1);
    let services = Peer::spawn(
        "services.py",
        &["--domain", &domain.to_string(), "--seconds", "30"],
    );
    services.expect("ready", Duration::from_secs(20));
    let dds = RustDds::new(domain, Some("lo")).unwrap();
    let timing = ReleaseTiming {
        stand_down: Duration::from_millis(100),
        after_release: Duration::from_millis(100),
        call_timeout: Duration::from_secs(15),
    };
    let mut said = Vec::new();
    let released = release_sport_mode(&dds, timing, |line| said.push(line.to_string())).unwrap();
    assert_eq!(released, vec!["normal".to_string()], "{said:?}");
    // The services saw CheckMode, StandDown, ReleaseMode, CheckMode, in order.
    let mut calls = Vec::new();
    loop {
        let line = services
            .lines
            .recv_timeout(Duration::from_secs(10))
            .expect("services.py output");
        if line.contains("\"event\": \"done\"") {
            assert!(line.contains("\"released\": true"), "{line}");
            break;
        }
        if line.contains("\"event\": \"request\"") {
            calls.push(json_number(&line, "api_id") as i64);
        }
    }
    assert_eq!(calls, vec![1001, 1005, 1003, 1001], "{said:?}");
}
