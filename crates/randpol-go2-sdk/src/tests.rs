//! Layout, encoding, CRC, constant and gamepad tests.
//!
//! The expected sizes, offsets and CRC values below were worked out from
//! Unitree's published definitions (the C++ headers, and the struct-packing
//! formats of unitree_sdk2_python's CRC helper), not captured from a live
//! Cyclone DDS. Until the golden test against a real Cyclone DDS peer
//! exists, read every "CDR offset" here as the alignment rules' answer.

use crate::*;
use std::fmt::Debug;

// ---------------------------------------------------------------- helpers

/// A float whose lowest byte is nonzero, so the first changed byte of an
/// encoding is the float's first byte.
const MARK_F32: f32 = f32::from_bits(0x4000_0001);
const MARK_U32: u32 = 0x1122_3344;
const MARK_U16: u16 = 0x5566;
const MARK_U8: u8 = 0xAB;

fn encoded<M: Message>(m: &M) -> Vec<u8> {
    let mut buf = vec![0xEE; M::ENCODED_LEN];
    assert_eq!(m.encode(&mut buf), Ok(M::ENCODED_LEN));
    buf
}

fn c_layout<M: Message>(m: &M) -> Vec<u8> {
    let mut buf = vec![0xEE; M::C_SIZE];
    assert_eq!(m.write_c_layout(&mut buf), Ok(M::C_SIZE));
    buf
}

fn first_difference(a: &[u8], b: &[u8]) -> usize {
    a.iter()
        .zip(b)
        .position(|(x, y)| x != y)
        .expect("the marked field changes the bytes")
}

/// Offset in the CDR body (after the header) of the field `mark` sets.
fn cdr_offset<M: Message>(mark: impl FnOnce(&mut M)) -> usize {
    let mut m = M::default();
    mark(&mut m);
    first_difference(&encoded(&M::default()), &encoded(&m)) - HEADER_LEN
}

/// Offset in the C layout of the field `mark` sets.
fn c_offset<M: Message>(mark: impl FnOnce(&mut M)) -> usize {
    let mut m = M::default();
    mark(&mut m);
    first_difference(&c_layout(&M::default()), &c_layout(&m))
}

/// A small deterministic generator (64-bit LCG, high bits).
struct Lcg(u64);

impl Lcg {
    fn next_u32(&mut self) -> u32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 32) as u32
    }
}

/// A valid sample of `M` with pseudo-random contents. Every byte is below
/// 0x40, so every f32 in it is finite and non-negative and the decoded
/// structs compare equal with `==`.
fn random_sample<M: Message>(seed: u64) -> Vec<u8> {
    let mut rng = Lcg(seed);
    let mut buf = CDR_LE_HEADER.to_vec();
    buf.extend((0..M::CDR_SIZE).map(|_| (rng.next_u32() & 0x3F) as u8));
    buf
}

fn round_trip<M: Message + PartialEq + Debug>() {
    for seed in 1..=5 {
        let input = random_sample::<M>(seed);
        let first = M::decode(&input).expect("a well-formed sample decodes");
        let bytes = encoded(&first);
        assert_eq!(bytes.len(), input.len());
        assert_eq!(&bytes[..HEADER_LEN], &CDR_LE_HEADER);
        let second = M::decode(&bytes).expect("an encoded sample decodes");
        assert_eq!(first, second, "{} round trip", M::TYPE_NAME);
        assert_eq!(encoded(&second), bytes, "{} re-encoding", M::TYPE_NAME);
        // Only padding bytes may differ from the input, and they are zero.
        for (i, (&a, &b)) in input.iter().zip(&bytes).enumerate() {
            assert!(a == b || b == 0, "{} byte {i}", M::TYPE_NAME);
        }
    }
}

// ------------------------------------------------------------------ sizes

#[test]
fn lowcmd_cdr_body_is_808_bytes_and_812_with_the_header() {
    assert_eq!(LowCmd::CDR_SIZE, 808);
    assert_eq!(LowCmd::ENCODED_LEN, 812);
    assert_eq!(encoded(&LowCmd::default()).len(), 812);
}

#[test]
fn lowstate_cdr_body_is_1176_bytes_and_1180_with_the_header() {
    assert_eq!(LowState::CDR_SIZE, 1176);
    assert_eq!(LowState::ENCODED_LEN, 1180);
    assert_eq!(encoded(&LowState::default()).len(), 1180);
}

#[test]
fn c_struct_sizes_are_812_for_lowcmd_and_1180_for_lowstate() {
    assert_eq!(LowCmd::C_SIZE, 812);
    assert_eq!(LowState::C_SIZE, 1180);
    // The nested structs, as the CRC packing formats lay them out:
    // MotorCmd `B3x5f3I`, MotorState `B3x7fb3x3I`, IMU `13fb3x`,
    // BmsState `4BiH4b15H`, BmsCmd `4B`.
    assert_eq!(MotorCmd::C_SIZE, 36);
    assert_eq!(MotorState::C_SIZE, 48);
    assert_eq!(ImuState::C_SIZE, 56);
    assert_eq!(BmsState::C_SIZE, 44);
    assert_eq!(BmsCmd::C_SIZE, 4);
}

#[test]
fn wireless_controller_is_18_cdr_bytes_and_20_in_c() {
    // Four floats and a u16; not listed with a size in the sources, but
    // there is nothing to align.
    assert_eq!(WirelessController::CDR_SIZE, 18);
    assert_eq!(WirelessController::C_SIZE, 20);
}

#[test]
fn sport_mode_state_is_512_cdr_bytes_516_with_the_header_and_in_c() {
    // Unitree's SDK2 IDL: 232 bytes up to foot_speed_body (4-aligned
    // throughout, so CDR and C agree after the 8-byte stamp and the u8/f32
    // pairs), then path_point[10] of 7 floats = 280 bytes. Unitree's
    // Python SDK serializes a zero SportModeState_ to 516 bytes.
    assert_eq!(PathPoint::CDR_SIZE, 28);
    assert_eq!(PathPoint::C_SIZE, 28);
    assert_eq!(SportModeState::CDR_SIZE, 232 + 280);
    assert_eq!(SportModeState::ENCODED_LEN, 516);
    assert_eq!(SportModeState::C_SIZE, 516);
    let at = |mark: fn(&mut SportModeState)| cdr_offset(mark);
    assert_eq!(at(|m| m.foot_speed_body[11] = MARK_F32), 228);
    assert_eq!(at(|m| m.path_point[0].t_from_start = MARK_F32), 232);
    assert_eq!(at(|m| m.path_point[1].t_from_start = MARK_F32), 260);
    assert_eq!(at(|m| m.path_point[9].vyaw = MARK_F32), 508);
}

#[test]
fn encode_writes_exactly_encoded_len_bytes_for_every_message() {
    fn check<M: Message>() {
        let mut buf = vec![0u8; M::ENCODED_LEN + 8];
        assert_eq!(M::default().encode(&mut buf), Ok(M::ENCODED_LEN));
        assert!(buf[M::ENCODED_LEN..].iter().all(|&b| b == 0));
    }
    check::<MotorCmd>();
    check::<BmsCmd>();
    check::<LowCmd>();
    check::<ImuState>();
    check::<MotorState>();
    check::<BmsState>();
    check::<LowState>();
    check::<WirelessController>();
    check::<SportModeState>();
    check::<PathPoint>();
}

// ---------------------------------------------------------------- offsets

#[test]
fn lowcmd_fields_sit_at_their_cdr_offsets() {
    // The CDR offsets computed from the alignment rules; a real Cyclone
    // DDS sample is still to confirm them (golden test, later).
    assert_eq!(cdr_offset(|m: &mut LowCmd| m.bandwidth = MARK_U16), 20);
    assert_eq!(
        cdr_offset(|m: &mut LowCmd| m.motor_cmd[0].mode = MARK_U8),
        22
    );
    assert_eq!(cdr_offset(|m: &mut LowCmd| m.motor_cmd[0].q = MARK_F32), 24);
    assert_eq!(
        cdr_offset(|m: &mut LowCmd| m.motor_cmd[1].mode = MARK_U8),
        56
    );
    assert_eq!(cdr_offset(|m: &mut LowCmd| m.bms_cmd.off = MARK_U8), 740);
    assert_eq!(
        cdr_offset(|m: &mut LowCmd| m.wireless_remote[0] = MARK_U8),
        744
    );
    assert_eq!(cdr_offset(|m: &mut LowCmd| m.gpio = MARK_U8), 798);
    assert_eq!(cdr_offset(|m: &mut LowCmd| m.reserve = MARK_U32), 800);
    assert_eq!(cdr_offset(|m: &mut LowCmd| m.crc = MARK_U32), 804);
}

#[test]
fn lowcmd_crc_is_the_last_four_bytes_of_the_sample() {
    let cmd = LowCmd {
        crc: 0xDDCC_BBAA,
        ..LowCmd::default()
    };
    let bytes = encoded(&cmd);
    assert_eq!(&bytes[HEADER_LEN + 804..], &[0xAA, 0xBB, 0xCC, 0xDD]);
}

#[test]
fn lowcmd_fields_sit_at_their_c_offsets() {
    assert_eq!(c_offset(|m: &mut LowCmd| m.bandwidth = MARK_U16), 20);
    assert_eq!(c_offset(|m: &mut LowCmd| m.motor_cmd[0].mode = MARK_U8), 24);
    assert_eq!(c_offset(|m: &mut LowCmd| m.motor_cmd[0].q = MARK_F32), 28);
    assert_eq!(c_offset(|m: &mut LowCmd| m.motor_cmd[1].mode = MARK_U8), 60);
    assert_eq!(c_offset(|m: &mut LowCmd| m.bms_cmd.off = MARK_U8), 744);
    assert_eq!(
        c_offset(|m: &mut LowCmd| m.wireless_remote[0] = MARK_U8),
        748
    );
    assert_eq!(c_offset(|m: &mut LowCmd| m.gpio = MARK_U8), 802);
    assert_eq!(c_offset(|m: &mut LowCmd| m.reserve = MARK_U32), 804);
    assert_eq!(c_offset(|m: &mut LowCmd| m.crc = MARK_U32), 808);
}

#[test]
fn lowstate_fields_sit_at_their_cdr_offsets() {
    // Computed from the alignment rules, unconfirmed by a captured sample.
    let at = |mark: fn(&mut LowState)| cdr_offset(mark);
    assert_eq!(at(|m| m.imu_state.quaternion[0] = MARK_F32), 24);
    assert_eq!(at(|m| m.imu_state.temperature = MARK_U8), 76);
    assert_eq!(at(|m| m.motor_state[0].mode = MARK_U8), 77);
    assert_eq!(at(|m| m.motor_state[0].q = MARK_F32), 80);
    assert_eq!(at(|m| m.motor_state[0].lost = MARK_U32), 112);
    assert_eq!(at(|m| m.motor_state[1].mode = MARK_U8), 124);
    assert_eq!(at(|m| m.bms_state.version_high = MARK_U8), 1036);
    assert_eq!(at(|m| m.foot_force[0] = 0x0102), 1080);
    assert_eq!(at(|m| m.tick = MARK_U32), 1096);
    assert_eq!(at(|m| m.wireless_remote[0] = MARK_U8), 1100);
    assert_eq!(at(|m| m.bit_flag = MARK_U8), 1140);
    assert_eq!(at(|m| m.adc_reel = MARK_F32), 1144);
    assert_eq!(at(|m| m.power_v = MARK_F32), 1152);
    assert_eq!(at(|m| m.fan_frequency[0] = MARK_U16), 1160);
    assert_eq!(at(|m| m.crc = MARK_U32), 1172);
}

#[test]
fn lowstate_fields_sit_at_their_c_offsets() {
    let at = |mark: fn(&mut LowState)| c_offset(mark);
    assert_eq!(at(|m| m.imu_state.quaternion[0] = MARK_F32), 24);
    assert_eq!(at(|m| m.imu_state.temperature = MARK_U8), 76);
    assert_eq!(at(|m| m.motor_state[0].mode = MARK_U8), 80);
    assert_eq!(at(|m| m.motor_state[0].q = MARK_F32), 84);
    assert_eq!(at(|m| m.motor_state[0].lost = MARK_U32), 116);
    assert_eq!(at(|m| m.motor_state[1].mode = MARK_U8), 128);
    assert_eq!(at(|m| m.bms_state.version_high = MARK_U8), 1040);
    assert_eq!(at(|m| m.foot_force[0] = 0x0102), 1084);
    assert_eq!(at(|m| m.tick = MARK_U32), 1100);
    assert_eq!(at(|m| m.wireless_remote[0] = MARK_U8), 1104);
    assert_eq!(at(|m| m.bit_flag = MARK_U8), 1144);
    assert_eq!(at(|m| m.adc_reel = MARK_F32), 1148);
    assert_eq!(at(|m| m.power_v = MARK_F32), 1156);
    assert_eq!(at(|m| m.fan_frequency[0] = MARK_U16), 1164);
    assert_eq!(at(|m| m.crc = MARK_U32), 1176);
}

#[test]
fn padding_bytes_are_zero_in_both_layouts() {
    // All-0x3F fields leave only the padding at zero.
    let body = vec![0x3F; LowCmd::CDR_SIZE];
    let sample = [CDR_LE_HEADER.as_slice(), &body].concat();
    let cmd = LowCmd::decode(&sample).unwrap();
    let cdr = encoded(&cmd);
    // CDR: one byte after motor_cmd[0].mode (22), three after each later
    // mode, one after gpio (798).
    assert_eq!(cdr[HEADER_LEN + 23], 0);
    assert_eq!(&cdr[HEADER_LEN + 57..HEADER_LEN + 60], &[0, 0, 0]);
    assert_eq!(cdr[HEADER_LEN + 799], 0);
    let zeros = cdr[HEADER_LEN..].iter().filter(|&&b| b == 0).count();
    assert_eq!(zeros, 1 + 19 * 3 + 1);
    // C: two after bandwidth, three after each mode, one after gpio.
    let c = c_layout(&cmd);
    assert_eq!(&c[22..24], &[0, 0]);
    assert_eq!(c.iter().filter(|&&b| b == 0).count(), 2 + 20 * 3 + 1);
}

// ------------------------------------------------------------ round trips

#[test]
fn every_message_survives_a_decode_encode_round_trip() {
    round_trip::<MotorCmd>();
    round_trip::<BmsCmd>();
    round_trip::<LowCmd>();
    round_trip::<ImuState>();
    round_trip::<MotorState>();
    round_trip::<BmsState>();
    round_trip::<LowState>();
    round_trip::<WirelessController>();
    round_trip::<SportModeState>();
    round_trip::<PathPoint>();
}

#[test]
fn a_hand_built_lowstate_comes_back_field_for_field() {
    let mut s = LowState {
        head: HEAD,
        ..LowState::default()
    };
    s.imu_state.quaternion = [0.9, 0.1, -0.2, 0.3];
    s.imu_state.gyroscope = [-1.5, 2.5, 0.25];
    s.imu_state.temperature = 40;
    for (i, m) in s.motor_state.iter_mut().enumerate() {
        m.q = i as f32 * 0.1 - 1.0;
        m.dq = -(i as f32);
        m.tau_est = 0.5 * i as f32;
        m.temperature = (-5i8) as u8; // a signed reading survives as its byte
        m.lost = i as u32;
    }
    s.bms_state.current = -1200;
    s.bms_state.cell_vol[14] = 3700;
    s.foot_force = [-1, 2, -3, 4];
    s.tick = 123_456;
    s.wireless_remote[39] = 7;
    s.power_v = 28.8;
    s.fan_frequency = [1, 2, 3, 4];
    s.fill_crc();
    let back = LowState::decode(&encoded(&s)).unwrap();
    assert_eq!(back, s);
    assert!(back.crc_ok());
    assert_eq!(back.motor_state[3].temperature as i8, -5);
}

#[test]
fn decode_into_reuses_the_value() {
    let mut a = LowCmd::stop();
    a.motor_cmd[5].kp = 33.0;
    let mut target = LowCmd::default();
    target.decode_into(&encoded(&a)).unwrap();
    assert_eq!(target, a);
}

// -------------------------------------------------------------------- CRC

#[test]
fn crc_of_the_all_zero_lowcmd_is_0x4b5a4880() {
    assert_eq!(LowCmd::default().compute_crc(), 0x4B5A_4880);
    assert_eq!(LowCmd::default().compute_crc(), 1_264_208_000);
}

#[test]
fn crc_of_the_all_zero_lowstate_is_0x85f11ea6() {
    assert_eq!(LowState::default().compute_crc(), 0x85F1_1EA6);
    assert_eq!(LowState::default().compute_crc(), 2_247_171_750);
}

#[test]
fn crc_of_the_stop_lowcmd_is_0x06e577cd() {
    let cmd = LowCmd::stop();
    // The vector's input: head FE EF, level_flag FF, 20 motors at mode 1,
    // q = 2.146e9, dq = 16000, everything else zero.
    assert_eq!(cmd.head, [0xFE, 0xEF]);
    assert_eq!(cmd.level_flag, 0xFF);
    assert!(cmd.motor_cmd.iter().all(|m| m.mode == 1
        && m.q == 2.146e9
        && m.dq == 16000.0
        && m.kp == 0.0
        && m.kd == 0.0
        && m.tau == 0.0));
    assert_eq!(cmd.compute_crc(), 0x06E5_77CD);
    assert_eq!(cmd.compute_crc(), 115_701_709);
}

#[test]
fn the_crc_ignores_the_crc_field_and_covers_every_byte_before_it() {
    let mut cmd = LowCmd::stop();
    cmd.fill_crc();
    assert!(cmd.crc_ok());
    let good = cmd.crc;
    cmd.crc ^= 1;
    assert!(!cmd.crc_ok());
    assert_eq!(cmd.compute_crc(), good);
    cmd.crc = good;
    // The last covered field (reserve, C bytes 804..808) and the first.
    cmd.reserve = 1;
    assert!(!cmd.crc_ok());
    cmd.reserve = 0;
    cmd.head[0] ^= 0x80;
    assert!(!cmd.crc_ok());
    cmd.head[0] ^= 0x80;
    assert!(cmd.crc_ok());
}

#[test]
fn lowstate_fill_crc_makes_crc_ok_true() {
    let mut s = LowState::default();
    assert!(!s.crc_ok());
    s.motor_state[11].q = 1.25;
    s.fill_crc();
    assert!(s.crc_ok());
    s.motor_state[11].q = 1.5;
    assert!(!s.crc_ok());
}

/// CRC-32/MPEG-2 over bytes, written the textbook way.
fn crc32_mpeg2(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in bytes {
        crc ^= u32::from(b) << 24;
        for _ in 0..8 {
            crc = if crc & 0x8000_0000 != 0 {
                (crc << 1) ^ 0x04C1_1DB7
            } else {
                crc << 1
            };
        }
    }
    crc
}

#[test]
fn the_word_crc_equals_crc32_mpeg2_over_big_endian_words() {
    assert_eq!(crc32_mpeg2(b"123456789"), 0x0376_E6E7);
    let mut rng = Lcg(42);
    for len in [0usize, 1, 5, 202, 294] {
        let words: Vec<u32> = (0..len).map(|_| rng.next_u32()).collect();
        let be: Vec<u8> = words.iter().flat_map(|w| w.to_be_bytes()).collect();
        assert_eq!(
            unitree_crc32(words.iter().copied()),
            crc32_mpeg2(&be),
            "{len} words"
        );
    }
}

// -------------------------------------------------------------- constants

#[test]
fn the_stop_sentinels_have_the_sdk_bit_patterns() {
    assert_eq!(POS_STOP_F, 2_146_000_000.0);
    assert_eq!(POS_STOP_F.to_le_bytes(), [0xB9, 0xD2, 0xFF, 0x4E]);
    assert_eq!(VEL_STOP_F.to_le_bytes(), [0x00, 0x00, 0x7A, 0x46]);
    assert_eq!(MOTOR_MODE_SERVO, 1);
    assert_eq!(
        (LEVEL_FLAG_LOW, LEVEL_FLAG_HIGH, LEVEL_FLAG_TRIGGER),
        (0xFF, 0xEE, 0xF0)
    );
    // BMS_OFF_SWITCH_OFF's meaning is UNCONFIRMED beyond a source comment;
    // the stop command must not carry it.
    assert_eq!(LowCmd::stop().bms_cmd.off, BMS_OFF_KEEP);
}

#[test]
fn the_stop_command_encodes_the_sentinels_at_motor_zero() {
    let bytes = encoded(&LowCmd::stop());
    let body = &bytes[HEADER_LEN..];
    assert_eq!(&body[..4], &[0xFE, 0xEF, 0xFF, 0x00]);
    assert_eq!(body[22], MOTOR_MODE_SERVO);
    assert_eq!(&body[24..28], &[0xB9, 0xD2, 0xFF, 0x4E]);
    assert_eq!(&body[28..32], &[0x00, 0x00, 0x7A, 0x46]);
}

#[test]
fn type_names_are_the_registered_unitree_go_names() {
    assert_eq!(LowCmd::TYPE_NAME, "unitree_go::msg::dds_::LowCmd_");
    assert_eq!(LowState::TYPE_NAME, "unitree_go::msg::dds_::LowState_");
    assert_eq!(MotorCmd::TYPE_NAME, "unitree_go::msg::dds_::MotorCmd_");
    assert_eq!(MotorState::TYPE_NAME, "unitree_go::msg::dds_::MotorState_");
    assert_eq!(ImuState::TYPE_NAME, "unitree_go::msg::dds_::IMUState_");
    assert_eq!(BmsCmd::TYPE_NAME, "unitree_go::msg::dds_::BmsCmd_");
    assert_eq!(BmsState::TYPE_NAME, "unitree_go::msg::dds_::BmsState_");
    assert_eq!(
        WirelessController::TYPE_NAME,
        "unitree_go::msg::dds_::WirelessController_"
    );
    assert_eq!(
        SportModeState::TYPE_NAME,
        "unitree_go::msg::dds_::SportModeState_"
    );
    assert_eq!(TOPIC_LOWCMD, "rt/lowcmd");
    assert_eq!(TOPIC_LOWSTATE, "rt/lowstate");
    assert_eq!(TOPIC_LF_LOWSTATE, "rt/lf/lowstate");
    assert_eq!(TOPIC_SPORTMODESTATE, "rt/sportmodestate");
    assert_eq!(TOPIC_WIRELESSCONTROLLER, "rt/wirelesscontroller");
}

#[test]
fn samples_start_with_the_cdr_le_encapsulation_header() {
    // UNCONFIRMED: which representations the robot's Cyclone DDS 0.10.2
    // accepts is not documented; XCDR1 little-endian is what Cyclone
    // itself writes for these @final types, so it is what we send.
    assert_eq!(&encoded(&LowCmd::stop())[..4], &[0x00, 0x01, 0x00, 0x00]);
}

// ---------------------------------------------------------------- gamepad

fn hand_made_remote() -> [u8; 40] {
    let mut b = [0u8; 40];
    b[0] = 0x55; // header bytes: ignored
    b[1] = 0xAA;
    b[2] = 0b0010_0001; // R1 (bit 0), L2 (bit 5)
    b[3] = 0b1001_0010; // B (bit 1), up (bit 4), left (bit 7)
    b[4..8].copy_from_slice(&0.5f32.to_le_bytes()); // lx
    b[8..12].copy_from_slice(&(-0.25f32).to_le_bytes()); // rx
    b[12..16].copy_from_slice(&1.0f32.to_le_bytes()); // ry
    b[16..20].copy_from_slice(&0.75f32.to_le_bytes()); // l2 analog
    b[20..24].copy_from_slice(&(-1.0f32).to_le_bytes()); // ly
    b[30] = 0x99; // unused bytes: ignored
    b
}

#[test]
fn the_gamepad_decodes_a_hand_made_wireless_remote() {
    let pad = Gamepad::from_wireless_remote(&hand_made_remote());
    assert_eq!(pad.lx, 0.5);
    assert_eq!(pad.rx, -0.25);
    assert_eq!(pad.ry, 1.0);
    assert_eq!(pad.l2, 0.75);
    assert_eq!(pad.ly, -1.0);
    assert_eq!(
        pad.buttons,
        Buttons::R1 | Buttons::L2 | Buttons::B | Buttons::UP | Buttons::LEFT
    );
    assert!(pad.pressed(Buttons::L2 | Buttons::B));
    for b in [
        Buttons::A,
        Buttons::L1,
        Buttons::START,
        Buttons::R2,
        Buttons::DOWN,
    ] {
        assert!(!pad.pressed(b), "{b:?}");
    }
    assert_eq!(
        format!("{:?}", pad.buttons),
        "Buttons(R1 | L2 | B | Up | Left)"
    );
}

#[test]
fn every_button_bit_lands_on_its_byte_and_bit() {
    for (i, (name, b)) in Buttons::NAMED.into_iter().enumerate() {
        let mut bytes = [0u8; 40];
        bytes[2 + i / 8] = 1 << (i % 8);
        let pad = Gamepad::from_wireless_remote(&bytes);
        assert_eq!(pad.buttons, b, "{name}");
        assert_eq!(b.0, 1 << i, "{name}");
    }
    // Byte 2, as listed: R1 L1 Start Select R2 L2 F1 F2; byte 3: A B X Y
    // up right down left.
    assert_eq!(Buttons::F2.0, 0x0080);
    assert_eq!(Buttons::A.0, 0x0100);
    assert_eq!(Buttons::LEFT.0, 0x8000);
}

#[test]
fn the_gamepad_writes_back_the_bytes_it_reads() {
    let pad = Gamepad::from_wireless_remote(&hand_made_remote());
    let mut expected = hand_made_remote();
    expected[0] = 0;
    expected[1] = 0;
    expected[30] = 0;
    assert_eq!(pad.to_wireless_remote(), expected);
}

#[test]
fn wireless_controller_keys_use_the_same_bits_as_the_remote() {
    let msg = WirelessController {
        lx: 0.1,
        ly: 0.2,
        rx: 0.3,
        ry: 0.4,
        keys: (Buttons::START | Buttons::A).0,
    };
    let pad = Gamepad::from_wireless_controller(&msg);
    assert!(pad.pressed(Buttons::START) && pad.pressed(Buttons::A));
    assert_eq!(
        (pad.lx, pad.ly, pad.rx, pad.ry, pad.l2),
        (0.1, 0.2, 0.3, 0.4, 0.0)
    );
    let via_remote = Gamepad::from_wireless_remote(&pad.to_wireless_remote());
    assert_eq!(via_remote, pad);
}

#[test]
fn button_edges_are_rising_and_falling() {
    let before = Buttons::L2;
    let now = Buttons::L2 | Buttons::A;
    assert_eq!(now.pressed_since(before), Buttons::A);
    assert_eq!(before.released_since(now), Buttons::A);
    assert_eq!(now.pressed_since(now), Buttons::NONE);
}

// ---------------------------------------------------------- malformed input

#[test]
fn decode_rejects_an_empty_buffer() {
    assert_eq!(
        LowCmd::decode(&[]),
        Err(DecodeError::TooShort {
            needed: 812,
            got: 0
        })
    );
}

#[test]
fn decode_rejects_a_sample_one_byte_short() {
    let bytes = encoded(&LowState::default());
    let err = LowState::decode(&bytes[..1179]).unwrap_err();
    assert_eq!(
        err,
        DecodeError::TooShort {
            needed: 1180,
            got: 1179
        }
    );
    assert!(err.to_string().contains("1180") && err.to_string().contains("1179"));
}

#[test]
fn decode_returns_an_error_for_every_truncation_without_panicking() {
    let bytes = encoded(&LowState::default());
    for len in 0..bytes.len() {
        assert!(LowState::decode(&bytes[..len]).is_err(), "length {len}");
    }
    let bytes = encoded(&SportModeState::default());
    for len in 0..bytes.len() {
        assert!(
            SportModeState::decode(&bytes[..len]).is_err(),
            "length {len}"
        );
    }
}

#[test]
fn decode_rejects_an_xcdr2_header() {
    let mut bytes = encoded(&LowCmd::stop());
    bytes[1] = 0x07; // CDR2_LE
    let err = LowCmd::decode(&bytes).unwrap_err();
    assert_eq!(
        err,
        DecodeError::UnsupportedEncapsulation { id: [0x00, 0x07] }
    );
    assert!(err.to_string().contains("XCDR2"));
}

#[test]
fn decode_rejects_a_big_endian_header() {
    let mut bytes = encoded(&LowCmd::stop());
    bytes[1] = 0x00; // CDR_BE
    assert_eq!(
        LowCmd::decode(&bytes),
        Err(DecodeError::UnsupportedEncapsulation { id: [0x00, 0x00] })
    );
}

#[test]
fn decode_rejects_an_xcdr2_sized_body_under_an_xcdr1_header() {
    // XCDR2 puts a length header (and the alignment it shifts) before
    // motor_cmd: LowCmd's XCDR2 body is 816 bytes, 8 more than XCDR1's.
    let mut bytes = encoded(&LowCmd::stop());
    bytes.extend([0u8; 8]);
    assert_eq!(
        LowCmd::decode(&bytes),
        Err(DecodeError::TrailingBytes {
            expected: 812,
            got: 820
        })
    );
}

#[test]
fn decode_accepts_up_to_three_bytes_of_trailing_padding() {
    // This crate's reading of the options field (a padding count of at
    // most 3), UNCONFIRMED against a real Cyclone DDS sample.
    let msg = WirelessController {
        keys: 9,
        ..Default::default()
    };
    let mut bytes = encoded(&msg);
    for pad in 1..=3 {
        bytes.push(0);
        bytes[3] = pad; // options: padding count
        assert_eq!(WirelessController::decode(&bytes), Ok(msg), "{pad}");
    }
    bytes.push(0);
    assert!(WirelessController::decode(&bytes).is_err());
}

#[test]
fn a_failed_decode_leaves_the_target_unchanged() {
    let kept = LowCmd::stop();
    let mut target = kept.clone();
    let other = LowCmd {
        gpio: 3,
        ..LowCmd::default()
    };
    let bytes = encoded(&other);
    assert!(target.decode_into(&bytes[..bytes.len() - 1]).is_err());
    assert_eq!(target, kept);
}

#[test]
fn encode_rejects_a_buffer_one_byte_small() {
    let mut buf = [0u8; 811];
    assert_eq!(
        LowCmd::stop().encode(&mut buf),
        Err(EncodeError::BufferTooSmall {
            needed: 812,
            got: 811
        })
    );
    let mut c = [0u8; 1179];
    assert_eq!(
        LowState::default().write_c_layout(&mut c),
        Err(EncodeError::BufferTooSmall {
            needed: 1180,
            got: 1179
        })
    );
}
