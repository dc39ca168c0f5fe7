//! Shared helpers for the integration tests.
#![allow(dead_code)]

use randpol::config::TrainConfig;
use randpol_core::runner::OnPolicyRunner;

pub fn config(preset: &str, overrides: &[&str]) -> TrainConfig {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    TrainConfig::load(Some(preset), None, &o).unwrap()
}

pub fn runner_from(cfg: &TrainConfig) -> OnPolicyRunner {
    OnPolicyRunner::new(
        cfg.algorithm.clone(),
        cfg.model.clone(),
        cfg.runner.clone(),
        cfg.task.build().unwrap(),
    )
    .unwrap()
}

pub fn runner(preset: &str, overrides: &[&str]) -> OnPolicyRunner {
    runner_from(&config(preset, overrides))
}

pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("randpol-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A reader of TensorBoard event files that shares no code with the
/// writer: its own bit-by-bit CRC32C and protobuf decoding, strict about
/// every byte, so a framing or encoding slip in the writer fails a test.
pub mod tfevents {
    use std::path::{Path, PathBuf};

    pub fn crc32c(data: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in data {
            crc ^= b as u32;
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ 0x82F6_3B78
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    pub fn masked_crc(data: &[u8]) -> u32 {
        let c = crc32c(data);
        // (c >> 15) | (c << 17), as TFRecord's spec writes it.
        c.rotate_right(15).wrapping_add(0xa282_ead8)
    }

    #[derive(Debug, Default, Clone, PartialEq)]
    pub struct Event {
        pub wall_time: f64,
        pub step: i64,
        pub file_version: Option<String>,
        /// `SessionLog.status` (1 = START, a restart marker).
        pub session_status: Option<u64>,
        pub values: Vec<(String, f32)>,
    }

    impl Event {
        pub fn value(&self, tag: &str) -> Option<f32> {
            self.values.iter().find(|(t, _)| t == tag).map(|v| v.1)
        }
    }

    struct Reader<'a> {
        buf: &'a [u8],
        pos: usize,
    }

    impl<'a> Reader<'a> {
        fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
            let end = self.pos.checked_add(n).filter(|&e| e <= self.buf.len());
            let end = end.ok_or_else(|| format!("{n} bytes wanted at {}", self.pos))?;
            let s = &self.buf[self.pos..end];
            self.pos = end;
            Ok(s)
        }

        fn varint(&mut self) -> Result<u64, String> {
            let mut v = 0u64;
            for shift in (0..64).step_by(7) {
                let b = self.take(1)?[0];
                v |= ((b & 0x7f) as u64) << shift;
                if b & 0x80 == 0 {
                    return Ok(v);
                }
            }
            Err("varint longer than 10 bytes".into())
        }

        fn done(&self) -> bool {
            self.pos == self.buf.len()
        }

        /// Next (field number, wire type).
        fn key(&mut self) -> Result<(u64, u64), String> {
            let k = self.varint()?;
            Ok((k >> 3, k & 7))
        }

        fn bytes(&mut self) -> Result<&'a [u8], String> {
            let n = self.varint()? as usize;
            self.take(n)
        }
    }

    fn decode_value(buf: &[u8]) -> Result<(String, f32), String> {
        let mut r = Reader { buf, pos: 0 };
        let (mut tag, mut value) = (None, None);
        while !r.done() {
            match r.key()? {
                (1, 2) => {
                    tag = Some(String::from_utf8(r.bytes()?.to_vec()).map_err(|e| e.to_string())?)
                }
                (2, 5) => value = Some(f32::from_le_bytes(r.take(4)?.try_into().unwrap())),
                k => return Err(format!("unexpected Value field {k:?}")),
            }
        }
        Ok((
            tag.ok_or("Value without tag")?,
            value.ok_or("Value without simple_value")?,
        ))
    }

    fn decode_event(buf: &[u8]) -> Result<Event, String> {
        let mut r = Reader { buf, pos: 0 };
        let mut e = Event::default();
        while !r.done() {
            match r.key()? {
                (1, 1) => e.wall_time = f64::from_le_bytes(r.take(8)?.try_into().unwrap()),
                (2, 0) => e.step = r.varint()? as i64,
                (3, 2) => {
                    e.file_version =
                        Some(String::from_utf8(r.bytes()?.to_vec()).map_err(|e| e.to_string())?)
                }
                (5, 2) => {
                    let mut s = Reader {
                        buf: r.bytes()?,
                        pos: 0,
                    };
                    while !s.done() {
                        match s.key()? {
                            (1, 2) => e.values.push(decode_value(s.bytes()?)?),
                            k => return Err(format!("unexpected Summary field {k:?}")),
                        }
                    }
                }
                (7, 2) => {
                    let mut s = Reader {
                        buf: r.bytes()?,
                        pos: 0,
                    };
                    while !s.done() {
                        match s.key()? {
                            (1, 0) => e.session_status = Some(s.varint()?),
                            k => return Err(format!("unexpected SessionLog field {k:?}")),
                        }
                    }
                }
                k => return Err(format!("unexpected Event field {k:?}")),
            }
        }
        Ok(e)
    }

    /// Every record of an event file, checking both CRCs of each.
    pub fn parse(bytes: &[u8]) -> Result<Vec<Event>, String> {
        let mut r = Reader { buf: bytes, pos: 0 };
        let mut out = Vec::new();
        while !r.done() {
            let at = r.pos;
            let len_bytes = r.take(8)?;
            let len_crc = u32::from_le_bytes(r.take(4)?.try_into().unwrap());
            if len_crc != masked_crc(len_bytes) {
                return Err(format!("record at {at}: length CRC mismatch"));
            }
            let len = u64::from_le_bytes(len_bytes.try_into().unwrap()) as usize;
            let data = r.take(len)?;
            let data_crc = u32::from_le_bytes(r.take(4)?.try_into().unwrap());
            if data_crc != masked_crc(data) {
                return Err(format!("record at {at}: data CRC mismatch"));
            }
            out.push(decode_event(data).map_err(|e| format!("record at {at}: {e}"))?);
        }
        Ok(out)
    }

    pub fn read(path: &Path) -> Result<Vec<Event>, String> {
        parse(&std::fs::read(path).map_err(|e| e.to_string())?)
            .map_err(|e| format!("{}: {e}", path.display()))
    }

    /// The scalar events of a run directory as TensorBoard shows them:
    /// files in name order, and a restart marker at step `s` dropping the
    /// events of step `s` and later read before it.
    pub fn run_events(dir: &Path) -> Vec<Event> {
        let mut all: Vec<Event> = Vec::new();
        for p in files(dir) {
            let ev = read(&p).unwrap();
            assert_eq!(ev[0].file_version.as_deref(), Some("brain.Event:2"));
            for e in ev.into_iter().skip(1) {
                if e.session_status == Some(1) {
                    all.retain(|x| x.step < e.step);
                } else {
                    all.push(e);
                }
            }
        }
        all
    }

    /// The event files of a run directory, in name order (TensorBoard's).
    pub fn files(dir: &Path) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("events.out.tfevents."))
            })
            .collect();
        v.sort();
        v
    }
}

/// `metrics.csv` as (header, rows); an empty cell reads as `None`.
pub fn read_metrics(path: &std::path::Path) -> (Vec<String>, Vec<Vec<Option<f64>>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| {
            let cells: Vec<Option<f64>> = l
                .split(',')
                .map(|c| (!c.is_empty()).then(|| c.parse().unwrap()))
                .collect();
            assert_eq!(cells.len(), header.len(), "ragged row {l:?}");
            cells
        })
        .collect();
    (header, rows)
}

/// Runs the `randpol` binary: (success, stdout, stderr).
pub fn randpol(args: &[&str]) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_randpol"))
        .args(args)
        .output()
        .unwrap();
    outcome(&out)
}

/// A finished process as (success, stdout, stderr).
pub fn outcome(out: &std::process::Output) -> (bool, String, String) {
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Checks a PNG file (signature, more than 10 kB, an IHDR chunk first) and
/// returns its (width, height).
pub fn png_size(path: &std::path::Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{} is not a PNG",
        path.display()
    );
    assert!(
        bytes.len() > 10_000,
        "{} is only {} bytes",
        path.display(),
        bytes.len()
    );
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes(b.try_into().unwrap());
    (be(&bytes[16..20]), be(&bytes[20..24]))
}
