//! Our encoder against a real Cyclone DDS, byte for byte.
//!
//! `tests/golden/*.cdr` were written by Cyclone DDS's own serializer
//! (`scripts/dds/golden.sh`, cyclonedds 11.0.1) from declarations of the
//! unitree_go types made independently of this crate. In each
//! `*.pattern.cdr`, leaf number k of the message (every primitive in wire
//! order, array elements included, counted from 1) holds a value computed
//! from k and its type; `pattern` below fills our structs the same way,
//! leaf by leaf, so any field at a wrong offset, of a wrong width or in a
//! wrong order changes bytes. LowCmd and LowState carry the CRC the Python
//! side computed over its own C layout.

use randpol_go2_sdk::api::{Request, Response};
use randpol_go2_sdk::{
    BmsCmd, BmsState, ImuState, LowCmd, LowState, Message, MotorCmd, MotorState, Sample,
    SportModeState, TimeSpec, WirelessController,
};
use std::path::Path;

fn golden(name: &str) -> Vec<u8> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Leaf counter and the pattern's value for each primitive type, as
/// `pattern_value` in scripts/dds/unitree_go.py.
struct Pattern(u64);

trait Leaf {
    fn value(k: u64) -> Self;
}

impl Leaf for u8 {
    fn value(k: u64) -> Self {
        ((k * 37 + 11) % 256) as u8
    }
}
impl Leaf for u16 {
    fn value(k: u64) -> Self {
        ((k * 1009 + 7) % 65536) as u16
    }
}
impl Leaf for i16 {
    fn value(k: u64) -> Self {
        ((k * 1009 + 7) % 65536) as i64 as i16 ^ i16::MIN
    }
}
impl Leaf for u32 {
    fn value(k: u64) -> Self {
        ((k * 2_654_435_761 + 12_345) % (1 << 32)) as u32
    }
}
impl Leaf for i32 {
    fn value(k: u64) -> Self {
        (((k * 2_654_435_761 + 12_345) % (1 << 32)) as i64 - (1 << 31)) as i32
    }
}
impl Leaf for f32 {
    fn value(k: u64) -> Self {
        k as f32 * 0.5 - 100.0
    }
}

impl Pattern {
    fn set<T: Leaf>(&mut self, x: &mut T) {
        self.0 += 1;
        *x = T::value(self.0);
    }
    fn all<T: Leaf>(&mut self, xs: &mut [T]) {
        xs.iter_mut().for_each(|x| self.set(x));
    }

    fn motor_cmd(&mut self, m: &mut MotorCmd) {
        self.set(&mut m.mode);
        self.set(&mut m.q);
        self.set(&mut m.dq);
        self.set(&mut m.tau);
        self.set(&mut m.kp);
        self.set(&mut m.kd);
        self.all(&mut m.reserve);
    }
    fn bms_cmd(&mut self, b: &mut BmsCmd) {
        self.set(&mut b.off);
        self.all(&mut b.reserve);
    }
    fn low_cmd(&mut self, c: &mut LowCmd) {
        self.all(&mut c.head);
        self.set(&mut c.level_flag);
        self.set(&mut c.frame_reserve);
        self.all(&mut c.sn);
        self.all(&mut c.version);
        self.set(&mut c.bandwidth);
        c.motor_cmd.iter_mut().for_each(|m| self.motor_cmd(m));
        self.bms_cmd(&mut c.bms_cmd);
        self.all(&mut c.wireless_remote);
        self.all(&mut c.led);
        self.all(&mut c.fan);
        self.set(&mut c.gpio);
        self.set(&mut c.reserve);
        self.set(&mut c.crc);
    }
    fn imu(&mut self, s: &mut ImuState) {
        self.all(&mut s.quaternion);
        self.all(&mut s.gyroscope);
        self.all(&mut s.accelerometer);
        self.all(&mut s.rpy);
        self.set(&mut s.temperature);
    }
    fn motor_state(&mut self, m: &mut MotorState) {
        self.set(&mut m.mode);
        self.set(&mut m.q);
        self.set(&mut m.dq);
        self.set(&mut m.ddq);
        self.set(&mut m.tau_est);
        self.set(&mut m.q_raw);
        self.set(&mut m.dq_raw);
        self.set(&mut m.ddq_raw);
        self.set(&mut m.temperature);
        self.set(&mut m.lost);
        self.all(&mut m.reserve);
    }
    fn bms_state(&mut self, b: &mut BmsState) {
        self.set(&mut b.version_high);
        self.set(&mut b.version_low);
        self.set(&mut b.status);
        self.set(&mut b.soc);
        self.set(&mut b.current);
        self.set(&mut b.cycle);
        self.all(&mut b.bq_ntc);
        self.all(&mut b.mcu_ntc);
        self.all(&mut b.cell_vol);
    }
    fn low_state(&mut self, s: &mut LowState) {
        self.all(&mut s.head);
        self.set(&mut s.level_flag);
        self.set(&mut s.frame_reserve);
        self.all(&mut s.sn);
        self.all(&mut s.version);
        self.set(&mut s.bandwidth);
        self.imu(&mut s.imu_state);
        s.motor_state.iter_mut().for_each(|m| self.motor_state(m));
        self.bms_state(&mut s.bms_state);
        self.all(&mut s.foot_force);
        self.all(&mut s.foot_force_est);
        self.set(&mut s.tick);
        self.all(&mut s.wireless_remote);
        self.set(&mut s.bit_flag);
        self.set(&mut s.adc_reel);
        self.set(&mut s.temperature_ntc1);
        self.set(&mut s.temperature_ntc2);
        self.set(&mut s.power_v);
        self.set(&mut s.power_a);
        self.all(&mut s.fan_frequency);
        self.set(&mut s.reserve);
        self.set(&mut s.crc);
    }
    fn wireless(&mut self, w: &mut WirelessController) {
        self.set(&mut w.lx);
        self.set(&mut w.ly);
        self.set(&mut w.rx);
        self.set(&mut w.ry);
        self.set(&mut w.keys);
    }
    fn time(&mut self, t: &mut TimeSpec) {
        self.set(&mut t.sec);
        self.set(&mut t.nanosec);
    }
    fn sport(&mut self, s: &mut SportModeState) {
        self.time(&mut s.stamp);
        self.set(&mut s.error_code);
        self.imu(&mut s.imu_state);
        self.set(&mut s.mode);
        self.set(&mut s.progress);
        self.set(&mut s.gait_type);
        self.set(&mut s.foot_raise_height);
        self.all(&mut s.position);
        self.set(&mut s.body_height);
        self.all(&mut s.velocity);
        self.set(&mut s.yaw_speed);
        self.all(&mut s.range_obstacle);
        self.all(&mut s.foot_force);
        self.all(&mut s.foot_position_body);
        self.all(&mut s.foot_speed_body);
    }
}

fn pattern<M: Message>(fill: impl FnOnce(&mut Pattern, &mut M)) -> M {
    let mut m = M::default();
    fill(&mut Pattern(0), &mut m);
    m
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
