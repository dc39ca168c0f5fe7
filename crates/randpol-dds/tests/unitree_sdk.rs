//! RustDDS against Unitree's own Python SDK on loopback, both ways.
//!
//! The peer is `scripts/dds/unitree_peer.py live`: Unitree's
//! `ChannelFactoryInitialize` / `ChannelPublisher` / `ChannelSubscriber`
//! and message classes (PyPI unitree-sdk2 1.0.1) on Cyclone DDS 0.10.2's
//! Python binding, the robot's version, installed by `make setup`
//! (scripts/setup-unitree-sdk.sh). Both sides send the leaf pattern of
//! randpol-go2-sdk's tests/pattern/ and compare what they receive with it
//! field for field, CRC included (Unitree's CRC helper on its side).
//!
//! - robot role (as unitree_mujoco's simulator): Unitree publishes
//!   `LowState_` and `SportModeState_`, we publish `LowCmd_`.
//! - controller role (as Unitree's deploy code against `randpol sim`): we
//!   publish `LowState_` and `SportModeState_`, Unitree publishes `LowCmd_`.
//!
//! A test passes only if every sample each side took matched and each side
//! took at least `SAMPLES` of every type it reads.

#[path = "../../randpol-go2-sdk/tests/pattern/mod.rs"]
mod pattern;

use pattern::{Pattern, crc_safe_low_state, pattern};
use randpol_dds::RustDds;
use randpol_go2_sdk::{
    LowCmd, LowState, SampleReader, SampleWriter, SportModeState, TOPIC_LOWCMD, TOPIC_LOWSTATE,
    TOPIC_SPORTMODESTATE, Transport,
};
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Samples of each type either side must take.
const SAMPLES: usize = 50;

struct Peer {
    child: Child,
    lines: Receiver<String>,
    seen: Vec<String>,
}

impl Peer {
    fn start(role: &str, domain: u16) -> Peer {
        let python = root().join("third_party/unitree-sdk2-1.0.1/bin/python");
        assert!(
            python.is_file(),
            "{} is missing: run `make setup` (scripts/setup-unitree-sdk.sh installs Unitree's \
             Python SDK on Cyclone DDS 0.10.2)",
            python.display()
        );
        let mut child = Command::new(python)
            .arg(root().join("scripts/dds/unitree_peer.py"))
            .args(["live", "--role", role, "--interface", "lo"])
            .args(["--domain", &domain.to_string()])
            .args(["--samples", &SAMPLES.to_string(), "--seconds", "30"])
            .env("PYTHONPATH", root().join("scripts/dds"))
            .stdout(Stdio::piped())
            .spawn()
            .expect("start unitree_peer.py");
        let stdout = child.stdout.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        Peer {
            child,
            lines,
            seen: Vec::new(),
        }
    }

    /// The next line whose event is `event`, within `timeout`.
    fn expect(&mut self, event: &str, timeout: Duration) -> String {
        let deadline = Instant::now() + timeout;
        let tag = format!("\"event\": \"{event}\"");
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if line.contains(&tag) {
                        return line;
                    }
                }
                Err(e) => panic!(
                    "unitree_peer.py: no '{event}' line within {timeout:?} ({e}); it said: {:?}",
                    self.seen
                ),
            }
        }
    }

    /// The "done" line if the peer has printed it.
    fn poll_done(&mut self) -> Option<String> {
        while let Ok(line) = self.lines.try_recv() {
            self.seen.push(line.clone());
            if line.contains("\"event\": \"done\"") {
                return Some(line);
            }
        }
        None
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Domains 98 to 101: clear of cyclone_peer.rs's 2 to 97 (so the two
/// test binaries never share one), and still below Linux's ephemeral
/// port range (domain 101's ports end near 32680).
fn test_domain(offset: u16) -> u16 {
    98 + offset + 2 * (std::process::id() % 2) as u16
}

fn low_cmd() -> LowCmd {
    let mut c: LowCmd = pattern(Pattern::low_cmd);
    c.fill_crc();
    c
}

fn low_state() -> LowState {
    let mut s: LowState = pattern(Pattern::low_state);
    crc_safe_low_state(&mut s);
    s.fill_crc();
    s
}

#[test]
fn unitree_sdk_as_the_robot_lowstate_and_sportmodestate_in_lowcmd_out() {
    let domain = test_domain(0);
    let mut peer = Peer::start("robot", domain);
    let ready = peer.expect("ready", Duration::from_secs(20));
    assert!(ready.contains("\"cyclonedds\": \"0.10.2\""), "{ready}");

    let dds = RustDds::new(domain, Some("lo")).unwrap();
    let mut states = dds.reader::<LowState>(TOPIC_LOWSTATE).unwrap();
    let mut sports = dds.reader::<SportModeState>(TOPIC_SPORTMODESTATE).unwrap();
    let mut commands = dds.writer::<LowCmd>(TOPIC_LOWCMD).unwrap();

    let cmd = low_cmd();
    let want_sport: SportModeState = pattern(Pattern::sport);
    let mut state = LowState::default();
    let mut sport = SportModeState::default();
    let (mut good_states, mut good_sports) = (0, 0);
    // Past the peer's own 30 s, so that its "done" line, with its counts,
    // is what a failure shows.
    let deadline = Instant::now() + Duration::from_secs(40);
    let done = loop {
        commands.write(&cmd).unwrap();
        let taken = states.take_latest(&mut state).unwrap();
        assert_eq!(
            taken.undecodable, 0,
            "LowState_ samples we could not decode"
        );
        if taken.samples > 0 {
            // Unitree's side counts tick up and recomputes its CRC.
            let mut want = low_state();
            want.tick = state.tick;
            want.crc = state.crc;
            assert!(state.crc_ok(), "Unitree's LowState_ fails our CRC check");
            assert_eq!(state, want, "Unitree's LowState_");
            good_states += taken.samples;
        }
        let taken = sports.take_latest(&mut sport).unwrap();
        assert_eq!(
            taken.undecodable, 0,
            "SportModeState_ samples we could not decode"
        );
        if taken.samples > 0 {
            let mut want = want_sport.clone();
            want.stamp.sec = sport.stamp.sec;
            assert_eq!(sport, want, "Unitree's SportModeState_");
            good_sports += taken.samples;
        }
        if let Some(done) = peer.poll_done() {
            break done;
        }
        assert!(
            Instant::now() < deadline,
            "unitree_peer.py did not finish; it said: {:?}",
            peer.seen
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    assert!(done.contains("\"ok\": true"), "{done}\n{:?}", peer.seen);
    assert!(
        good_states >= SAMPLES && good_sports >= SAMPLES,
        "took {good_states} LowState_ and {good_sports} SportModeState_"
    );
}

#[test]
fn unitree_sdk_as_the_controller_lowcmd_in_lowstate_and_sportmodestate_out() {
    let domain = test_domain(1);
    let mut peer = Peer::start("controller", domain);
    let ready = peer.expect("ready", Duration::from_secs(20));
    assert!(ready.contains("\"cyclonedds\": \"0.10.2\""), "{ready}");

    let dds = RustDds::new(domain, Some("lo")).unwrap();
    let mut states = dds.writer::<LowState>(TOPIC_LOWSTATE).unwrap();
    let mut sports = dds.writer::<SportModeState>(TOPIC_SPORTMODESTATE).unwrap();
    let mut commands = dds.reader::<LowCmd>(TOPIC_LOWCMD).unwrap();

    let want_cmd = low_cmd();
    let mut state = low_state();
    let mut sport: SportModeState = pattern(Pattern::sport);
    let mut cmd = LowCmd::default();
    let mut good_cmds = 0;
    // Past the peer's own 30 s, so that its "done" line, with its counts,
    // is what a failure shows.
    let deadline = Instant::now() + Duration::from_secs(40);
    let done = loop {
        state.tick = state.tick.wrapping_add(1);
        state.fill_crc();
        states.write(&state).unwrap();
        sport.stamp.sec += 1;
        sports.write(&sport).unwrap();
        let taken = commands.take_latest(&mut cmd).unwrap();
        assert_eq!(taken.undecodable, 0, "LowCmd_ samples we could not decode");
        if taken.samples > 0 {
            assert!(cmd.crc_ok(), "Unitree's LowCmd_ fails our CRC check");
            assert_eq!(cmd, want_cmd, "Unitree's LowCmd_");
            good_cmds += taken.samples;
        }
        if let Some(done) = peer.poll_done() {
            break done;
        }
        assert!(
            Instant::now() < deadline,
            "unitree_peer.py did not finish; it said: {:?}",
            peer.seen
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    assert!(done.contains("\"ok\": true"), "{done}\n{:?}", peer.seen);
    assert!(good_cmds >= SAMPLES, "took {good_cmds} LowCmd_");
}
