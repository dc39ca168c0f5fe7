//! The TensorBoard writer, read back by the independent parser in common.

mod common;

use common::tfevents;
use randpol::tensorboard::{EventWriter, FILE_VERSION, masked_crc};

fn scalars(pairs: &[(&str, f64)]) -> Vec<(String, f64)> {
    pairs.iter().map(|(k, v)| (k.to_string(), *v)).collect()
}

#[test]
fn both_crc32c_implementations_give_the_check_value() {
    assert_eq!(tfevents::crc32c(b"123456789"), 0xE306_9283);
    assert_eq!(crc32c::crc32c(b"123456789"), 0xE306_9283);
    for data in [&b""[..], b"a", b"123456789", &[0xffu8; 300]] {
        assert_eq!(masked_crc(data), tfevents::masked_crc(data), "{data:?}");
    }
}

#[test]
fn written_events_read_back_exactly() {
    let dir = common::temp_dir("tfevents");
    let long_tag = format!("Episode_Reward/{}", "x".repeat(200));
    let mut w = EventWriter::create(&dir).unwrap();
    w.write_scalars(
        1,
        1_700_000_000.25,
        &scalars(&[("Loss/value", 0.25), ("Train/mean_reward", -1234.5)]),
    )
    .unwrap();
    w.write_scalars(1 << 40, 1_700_000_001.5, &scalars(&[(&long_tag, 0.1)]))
        .unwrap();
    w.write_scalars(3, 1_700_000_002.0, &[]).unwrap();
    w.sync().unwrap();

    let name = w.path().file_name().unwrap().to_str().unwrap().to_string();
    let secs: u64 = name
        .strip_prefix("events.out.tfevents.")
        .and_then(|r| r.split('.').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{name}"));
    let now = randpol::tensorboard::unix_time() as u64;
    assert!(secs <= now && now - secs < 60, "{name}");
    assert!(name.ends_with(".randpol"), "{name}");

    let ev = tfevents::read(w.path()).unwrap();
    assert_eq!(ev.len(), 4);
    assert_eq!(ev[0].file_version.as_deref(), Some(FILE_VERSION));
    assert_eq!(ev[0].file_version.as_deref(), Some("brain.Event:2"));
    assert!(ev[0].values.is_empty());
    assert!((ev[0].wall_time - now as f64).abs() < 60.0);

    assert_eq!(ev[1].step, 1);
    assert_eq!(ev[1].wall_time, 1_700_000_000.25);
    assert_eq!(ev[1].file_version, None);
    assert_eq!(
        ev[1].values,
        vec![
            ("Loss/value".to_string(), 0.25f32),
            ("Train/mean_reward".to_string(), -1234.5f32)
        ]
    );
    // A step past 32 bits and a tag whose length takes two varint bytes.
    assert_eq!(ev[2].step, 1 << 40);
    assert_eq!(ev[2].values, vec![(long_tag, 0.1f64 as f32)]);
    assert_eq!(ev[3].step, 3);
    assert!(ev[3].values.is_empty());
}

#[test]
fn a_restart_marker_is_a_session_log_start_at_its_step() {
    let dir = common::temp_dir("tfevents-restart");
    let mut w = EventWriter::create(&dir).unwrap();
    w.write_restart(51, 2.5).unwrap();
    w.write_scalars(51, 3.0, &scalars(&[("a", 1.0)])).unwrap();
    let ev = tfevents::read(w.path()).unwrap();
    assert_eq!(ev.len(), 3);
    assert_eq!((ev[1].step, ev[1].wall_time), (51, 2.5));
    assert_eq!(ev[1].session_status, Some(1));
    assert!(ev[1].values.is_empty() && ev[1].file_version.is_none());
    assert_eq!(ev[2].session_status, None);
}

#[test]
fn the_reader_catches_a_flipped_byte_and_a_cut_record() {
    let dir = common::temp_dir("tfevents-corrupt");
    let mut w = EventWriter::create(&dir).unwrap();
    w.write_scalars(7, 1.0, &scalars(&[("a", 1.0)])).unwrap();
    let bytes = std::fs::read(w.path()).unwrap();
    assert_eq!(tfevents::parse(&bytes).unwrap().len(), 2);
    let mut flipped = bytes.clone();
    let n = flipped.len();
    flipped[n - 6] ^= 0x01;
    let e = tfevents::parse(&flipped).unwrap_err();
    assert!(e.contains("data CRC"), "{e}");
    // The second record starts after the first's header, data and CRC.
    let first_len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let mut bad_len = bytes.clone();
    bad_len[12 + first_len + 4] ^= 0x01;
    let e = tfevents::parse(&bad_len).unwrap_err();
    assert!(e.contains("length CRC"), "{e}");
    assert!(tfevents::parse(&bytes[..n - 1]).is_err());
}

#[test]
fn a_second_writer_in_the_same_second_gets_its_own_later_sorting_file() {
    let dir = common::temp_dir("tfevents-two");
    let a = EventWriter::create(&dir).unwrap();
    let b = EventWriter::create(&dir).unwrap();
    let c = EventWriter::create(&dir).unwrap();
    assert!(a.path() < b.path() && b.path() < c.path());
    assert_eq!(tfevents::files(&dir).len(), 3);
    for p in tfevents::files(&dir) {
        assert_eq!(tfevents::read(&p).unwrap().len(), 1);
    }
}
