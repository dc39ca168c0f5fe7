//! Our encoder against a real Cyclone DDS, byte for byte.
//!
//! `tests/golden/*.cdr` were written by Cyclone DDS's own serializer
//! (`scripts/dds/golden.sh`, cyclonedds 11.0.1) from declarations of the
//! unitree_go types made independently of this crate. In each
//! `*.pattern.cdr`, leaf number k of the message (every primitive in wire
//! order, array elements included, counted from 1) holds a value computed
//! from k and its type; `pattern` (tests/pattern/) fills our structs the
//! same way, leaf by leaf, so any field at a wrong offset, of a wrong width or in a
//! wrong order changes bytes. LowCmd and LowState carry the CRC the Python
//! side computed over its own C layout.

mod pattern;

use pattern::{Pattern, pattern};
use randpol_go2_sdk::api::{Request, Response};
use randpol_go2_sdk::{LowCmd, LowState, Message, Sample};
use std::path::Path;

fn golden(name: &str) -> Vec<u8> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Our encoding of `m` equals Cyclone's file, and Cyclone's file decodes
/// to `m`.
fn check<M: Message + std::fmt::Debug + PartialEq>(m: &M, file: &str) {
    let want = golden(file);
    let mut ours = vec![0u8; M::ENCODED_LEN];
    let n = m.encode(&mut ours).unwrap();
    assert_eq!(
        n,
        want.len(),
        "{file}: our length {n}, Cyclone's {}",
        want.len()
    );
    if let Some(i) = (0..n).find(|&i| ours[i] != want[i]) {
        panic!(
            "{file}: first differing byte at {i} (body offset {}): ours {:#04x}, Cyclone's {:#04x}",
            i - 4,
            ours[i],
            want[i]
        );
    }
    assert_eq!(&M::decode(&want).unwrap(), m, "{file}: decoded");
}

#[test]
fn motor_cmd_matches_cyclone() {
    check(&pattern(Pattern::motor_cmd), "MotorCmd_.pattern.cdr");
}

#[test]
fn bms_cmd_matches_cyclone() {
    check(&pattern(Pattern::bms_cmd), "BmsCmd_.pattern.cdr");
}

#[test]
fn imu_state_matches_cyclone() {
    check(&pattern(Pattern::imu), "IMUState_.pattern.cdr");
}

#[test]
fn motor_state_matches_cyclone() {
    check(&pattern(Pattern::motor_state), "MotorState_.pattern.cdr");
}

#[test]
fn bms_state_matches_cyclone() {
    check(&pattern(Pattern::bms_state), "BmsState_.pattern.cdr");
}

#[test]
fn wireless_controller_matches_cyclone() {
    check(
        &pattern(Pattern::wireless),
        "WirelessController_.pattern.cdr",
    );
}

#[test]
fn path_point_matches_cyclone() {
    check(&pattern(Pattern::path_point), "PathPoint_.pattern.cdr");
}

#[test]
fn sport_mode_state_matches_cyclone() {
    check(&pattern(Pattern::sport), "SportModeState_.pattern.cdr");
}

#[test]
fn low_cmd_and_its_crc_match_cyclone() {
    let mut cmd: LowCmd = pattern(Pattern::low_cmd);
    cmd.fill_crc();
    check(&cmd, "LowCmd_.pattern.cdr");
    assert!(
        LowCmd::decode(&golden("LowCmd_.pattern.cdr"))
            .unwrap()
            .crc_ok()
    );
}

#[test]
fn low_state_and_its_crc_match_cyclone() {
    let mut state: LowState = pattern(Pattern::low_state);
    state.fill_crc();
    check(&state, "LowState_.pattern.cdr");
}

#[test]
fn stop_command_matches_cyclone() {
    let mut stop = LowCmd::stop();
    stop.fill_crc();
    assert_eq!(stop.crc, 0x06e5_77cd);
    check(&stop, "LowCmd_.stop.cdr");
}

/// Encodes `s` through the transport's [`Sample`] path, header included.
fn sample_bytes<S: Sample>(s: &S) -> Vec<u8> {
    let mut out = vec![0u8; s.sample_len()];
    let n = s.write_sample(&mut out).unwrap();
    out.truncate(n);
    out
}

#[test]
fn rpc_request_matches_cyclone() {
    let req = Request {
        id: 0x0102_0304_0506_0708,
        api_id: 1003,
        lease_id: -7,
        priority: 5,
        noreply: true,
        parameter: r#"{"k":1}"#.into(),
        binary: vec![1, 2, 3],
    };
    let want = golden("Request_.cdr");
    assert_eq!(sample_bytes(&req), want);
    let mut back = Request::default();
    back.read_body(&want[4..]).unwrap();
    assert_eq!(back, req);
}

#[test]
fn rpc_response_matches_cyclone() {
    let resp = Response {
        id: -2,
        api_id: 1001,
        code: 3,
        data: r#"{"form":"0","name":"normal"}"#.into(),
        binary: vec![-1, 2],
    };
    let want = golden("Response_.cdr");
    assert_eq!(sample_bytes(&resp), want);
    let mut back = Response::default();
    back.read_body(&want[4..]).unwrap();
    assert_eq!(back, resp);
}
