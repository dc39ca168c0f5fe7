//! Our messages against Unitree's own Python SDK classes, byte for byte.
//!
//! The reference is `unitree_sdk2py.idl` from PyPI `unitree-sdk2` 1.0.1 on
//! the Python binding of Cyclone DDS 0.10.2 (the robot's version), set up
//! by `make setup` (scripts/setup-unitree-sdk.sh) in third_party/.
//! `scripts/dds/unitree_peer.py bytes DIR` fills Unitree's class of every
//! type randpol writes or reads with the leaf pattern of tests/pattern/,
//! serializes it, and checks the bytes we wrote: Unitree's class must
//! deserialize them to its own pattern sample and serialize them back
//! unchanged, and Unitree's CRC helper must accept the CRC we put in
//! LowCmd_ and LowState_. Here, Unitree's bytes must decode to our pattern
//! (so its CRC equals ours) and re-encode to the same bytes.

mod pattern;

use pattern::{Pattern, crc_safe_low_state, pattern};
use randpol_go2_sdk::api::{Request, Response};
use randpol_go2_sdk::{
    BmsCmd, BmsState, ImuState, LowCmd, LowState, Message, MotorCmd, MotorState, PathPoint, Sample,
    SportModeState, TimeSpec, WirelessController,
};
use std::collections::BTreeMap;
use std::fmt::Debug;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Unitree's SDK's Python launcher, or a panic saying how to get it.
fn unitree_python() -> PathBuf {
    let exe = root().join("third_party/unitree-sdk2-1.0.1/bin/python");
    assert!(
        exe.is_file(),
        "{} is missing: run `make setup` (scripts/setup-unitree-sdk.sh installs Unitree's \
         Python SDK on Cyclone DDS 0.10.2)",
        exe.display()
    );
    exe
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

/// The values of scripts/dds/unitree_sdk.py's `request()`/`response()`.
fn request() -> Request {
    Request {
        id: 0x0102_0304_0506_0708,
        api_id: 1003,
        lease_id: -7,
        priority: 5,
        noreply: true,
        parameter: r#"{"k":1}"#.into(),
        binary: vec![1, 2, 3],
    }
}

fn response() -> Response {
    Response {
        id: -2,
        api_id: 1001,
        code: 3,
        data: r#"{"form":"0","name":"normal"}"#.into(),
        binary: vec![-1, 2],
    }
}

fn sample_bytes<S: Sample>(s: &S) -> Vec<u8> {
    let mut out = vec![0u8; s.sample_len()];
    let n = s.write_sample(&mut out).unwrap();
    out.truncate(n);
    out
}

/// Our samples, by Unitree's type name (the peer's file stems).
fn ours() -> Vec<(&'static str, Vec<u8>)> {
    vec![
        ("MotorCmd_", sample_bytes(&pattern(Pattern::motor_cmd))),
        ("BmsCmd_", sample_bytes(&pattern(Pattern::bms_cmd))),
        ("LowCmd_", sample_bytes(&low_cmd())),
        ("IMUState_", sample_bytes(&pattern(Pattern::imu))),
        ("MotorState_", sample_bytes(&pattern(Pattern::motor_state))),
        ("BmsState_", sample_bytes(&pattern(Pattern::bms_state))),
        ("LowState_", sample_bytes(&low_state())),
        (
            "WirelessController_",
            sample_bytes(&pattern(Pattern::wireless)),
        ),
        ("TimeSpec_", sample_bytes(&pattern(Pattern::time))),
        ("PathPoint_", sample_bytes(&pattern(Pattern::path_point))),
        ("SportModeState_", sample_bytes(&pattern(Pattern::sport))),
        ("Request_", sample_bytes(&request())),
        ("Response_", sample_bytes(&response())),
    ]
}

struct Exchange {
    /// The peer's JSON line per type.
    verdicts: BTreeMap<String, String>,
    /// Unitree's serialized samples per type.
    unitree: BTreeMap<String, Vec<u8>>,
}

/// Runs the peer once per test binary: writes our samples, lets Unitree's
/// classes check them and write theirs.
fn exchange() -> &'static Exchange {
    static ONCE: OnceLock<Exchange> = OnceLock::new();
    ONCE.get_or_init(|| {
        let python = unitree_python();
        let dir =
            std::env::temp_dir().join(format!("randpol-unitree-bytes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (stem, bytes) in ours() {
            std::fs::write(dir.join(format!("{stem}.randpol.cdr")), bytes).unwrap();
        }
        let out = Command::new(python)
            .arg(root().join("scripts/dds/unitree_peer.py"))
            .arg("bytes")
            .arg(&dir)
            .env("PYTHONPATH", root().join("scripts/dds"))
            .output()
            .expect("start unitree_peer.py");
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let mut verdicts = BTreeMap::new();
        for line in stdout.lines() {
            if let Some(stem) = json_string(line, "type") {
                verdicts.insert(stem, line.to_string());
            }
        }
        assert!(
            stdout.contains("\"event\": \"done\""),
            "unitree_peer.py did not finish (status {}):\n{stdout}\n{stderr}",
            out.status
        );
        let mut unitree = BTreeMap::new();
        for (stem, _) in ours() {
            let path = dir.join(format!("{stem}.unitree.cdr"));
            let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            unitree.insert(stem.to_string(), bytes);
        }
        let _ = std::fs::remove_dir_all(&dir);
        Exchange { verdicts, unitree }
    })
}

fn json_string(line: &str, key: &str) -> Option<String> {
    let tag = format!("\"{key}\": \"");
    let at = line.find(&tag)? + tag.len();
    let end = line[at..].find('"')?;
    Some(line[at..at + end].to_string())
}

/// Unitree's class accepted our bytes of `stem` (values, bytes, CRC).
fn unitree_accepts(stem: &str) {
    let line = exchange()
        .verdicts
        .get(stem)
        .unwrap_or_else(|| panic!("no verdict on {stem} from unitree_peer.py"));
    assert!(
        line.contains("\"ok\": true"),
        "Unitree's {stem} class on our bytes: {line}"
    );
}

fn unitree_bytes(stem: &str) -> &'static [u8] {
    &exchange().unitree[stem]
}

/// Both ways for a fixed-layout message: Unitree accepted ours, and
/// Unitree's bytes decode to our value and re-encode unchanged.
fn both_ways<M: Message + Debug + PartialEq>(stem: &str, ours: M) {
    unitree_accepts(stem);
    let theirs = unitree_bytes(stem);
    assert_eq!(
        theirs.len(),
        M::ENCODED_LEN,
        "{stem}: Unitree's sample is {} bytes, ours {}",
        theirs.len(),
        M::ENCODED_LEN
    );
    let decoded = M::decode(theirs).unwrap_or_else(|e| panic!("{stem}: {e}"));
    assert_eq!(decoded, ours, "{stem}: Unitree's sample decoded");
    let mut again = vec![0u8; M::ENCODED_LEN];
    decoded.encode(&mut again).unwrap();
    if let Some(i) = (0..again.len()).find(|&i| again[i] != theirs[i]) {
        panic!(
            "{stem}: re-encoded differs at byte {i}: ours {:#04x}, Unitree's {:#04x}",
            again[i], theirs[i]
        );
    }
}

#[test]
fn sport_mode_state_with_path_points_both_ways() {
    let ours: SportModeState = pattern(Pattern::sport);
    assert_eq!(unitree_bytes("SportModeState_").len(), 516);
    both_ways("SportModeState_", ours);
}

#[test]
fn path_point_both_ways() {
    both_ways::<PathPoint>("PathPoint_", pattern(Pattern::path_point));
}

#[test]
fn low_cmd_both_ways_with_unitrees_crc() {
    let ours = low_cmd();
    both_ways("LowCmd_", ours.clone());
    assert!(LowCmd::decode(unitree_bytes("LowCmd_")).unwrap().crc_ok());
    assert!(
        exchange().verdicts["LowCmd_"].contains(&format!("\"unitree_crc\": {}", ours.crc)),
        "{}",
        exchange().verdicts["LowCmd_"]
    );
}

#[test]
fn low_state_both_ways_with_unitrees_crc() {
    let ours = low_state();
    both_ways("LowState_", ours.clone());
    assert!(
        LowState::decode(unitree_bytes("LowState_"))
            .unwrap()
            .crc_ok()
    );
    assert!(
        exchange().verdicts["LowState_"].contains(&format!("\"unitree_crc\": {}", ours.crc)),
        "{}",
        exchange().verdicts["LowState_"]
    );
}

#[test]
fn nested_structs_both_ways() {
    both_ways::<MotorCmd>("MotorCmd_", pattern(Pattern::motor_cmd));
    both_ways::<BmsCmd>("BmsCmd_", pattern(Pattern::bms_cmd));
    both_ways::<ImuState>("IMUState_", pattern(Pattern::imu));
    both_ways::<MotorState>("MotorState_", pattern(Pattern::motor_state));
    both_ways::<BmsState>("BmsState_", pattern(Pattern::bms_state));
    both_ways::<TimeSpec>("TimeSpec_", pattern(Pattern::time));
}

#[test]
fn wireless_controller_both_ways() {
    both_ways::<WirelessController>("WirelessController_", pattern(Pattern::wireless));
}

#[test]
fn rpc_request_and_response_both_ways() {
    for (stem, ours) in [
        ("Request_", sample_bytes(&request())),
        ("Response_", sample_bytes(&response())),
    ] {
        unitree_accepts(stem);
        assert_eq!(unitree_bytes(stem), ours, "{stem}: Unitree's bytes");
    }
    let mut req = Request::default();
    req.read_body(&unitree_bytes("Request_")[4..]).unwrap();
    assert_eq!(req, request());
    let mut resp = Response::default();
    resp.read_body(&unitree_bytes("Response_")[4..]).unwrap();
    assert_eq!(resp, response());
}
