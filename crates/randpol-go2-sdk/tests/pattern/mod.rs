//! The leaf pattern shared by the tests that compare randpol's messages
//! with a reference serializer (golden.rs: Cyclone DDS 11.0.1 through
//! scripts/dds/unitree_go.py; unitree_sdk.rs and randpol-dds's
//! unitree_sdk.rs: Unitree's own classes through scripts/dds/unitree_sdk.py).
//! Leaf number k of a message (every primitive in wire order, array
//! elements included, counted from 1) holds a value computed from k and
//! its type, the same formula on both sides, so a field at a wrong offset,
//! of a wrong width, signedness or order changes bytes and values.

#![allow(dead_code)] // each test binary uses a part

use randpol_go2_sdk::{
    BmsCmd, BmsState, ImuState, LowCmd, LowState, Message, MotorCmd, MotorState, PathPoint,
    SportModeState, TimeSpec, WirelessController,
};

/// Leaf counter and the pattern's value for each primitive type, as
/// `pattern_value` in scripts/dds/unitree_go.py.
pub struct Pattern(pub u64);

pub trait Leaf {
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

    pub fn motor_cmd(&mut self, m: &mut MotorCmd) {
        self.set(&mut m.mode);
        self.set(&mut m.q);
        self.set(&mut m.dq);
        self.set(&mut m.tau);
        self.set(&mut m.kp);
        self.set(&mut m.kd);
        self.all(&mut m.reserve);
    }
    pub fn bms_cmd(&mut self, b: &mut BmsCmd) {
        self.set(&mut b.off);
        self.all(&mut b.reserve);
    }
    pub fn low_cmd(&mut self, c: &mut LowCmd) {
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
    pub fn imu(&mut self, s: &mut ImuState) {
        self.all(&mut s.quaternion);
        self.all(&mut s.gyroscope);
        self.all(&mut s.accelerometer);
        self.all(&mut s.rpy);
        self.set(&mut s.temperature);
    }
    pub fn motor_state(&mut self, m: &mut MotorState) {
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
    pub fn bms_state(&mut self, b: &mut BmsState) {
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
    pub fn low_state(&mut self, s: &mut LowState) {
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
    pub fn wireless(&mut self, w: &mut WirelessController) {
        self.set(&mut w.lx);
        self.set(&mut w.ly);
        self.set(&mut w.rx);
        self.set(&mut w.ry);
        self.set(&mut w.keys);
    }
    pub fn time(&mut self, t: &mut TimeSpec) {
        self.set(&mut t.sec);
        self.set(&mut t.nanosec);
    }
    pub fn path_point(&mut self, p: &mut PathPoint) {
        self.set(&mut p.t_from_start);
        self.set(&mut p.x);
        self.set(&mut p.y);
        self.set(&mut p.yaw);
        self.set(&mut p.vx);
        self.set(&mut p.vy);
        self.set(&mut p.vyaw);
    }
    pub fn sport(&mut self, s: &mut SportModeState) {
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
        s.path_point.iter_mut().for_each(|p| self.path_point(p));
    }
}

pub fn pattern<M: Message>(fill: impl FnOnce(&mut Pattern, &mut M)) -> M {
    let mut m = M::default();
    fill(&mut Pattern(0), &mut m);
    m
}

/// Unitree's CRC helper packs these LowState octets as signed chars, so
/// it fails on values above 127 (see scripts/dds/unitree_sdk.py); the
/// tests against it clear their top bit on both sides.
pub fn crc_safe_low_state(s: &mut LowState) {
    s.imu_state.temperature &= 0x7F;
    for m in &mut s.motor_state {
        m.temperature &= 0x7F;
    }
    for v in s
        .bms_state
        .bq_ntc
        .iter_mut()
        .chain(&mut s.bms_state.mcu_ntc)
    {
        *v &= 0x7F;
    }
    s.temperature_ntc1 &= 0x7F;
    s.temperature_ntc2 &= 0x7F;
}
