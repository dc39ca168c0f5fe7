//! A TensorBoard event file writer for scalars.
//!
//! Written by hand: the crates that write event files are stale
//! (`tensorboard-rs` still builds on protobuf 2 and image 0.23, `tfrecord`
//! on an old prost and a generated copy of TensorFlow's protos), and scalars
//! need only five protobuf fields. Encoding those by hand costs a few dozen
//! lines and keeps prost, its build step and the .proto files out of the
//! dependency tree.
//!
//! Format: a TFRecord stream (per record: u64 LE length, masked CRC32C of
//! those 8 bytes, the data, masked CRC32C of the data) whose records are
//! `tensorflow.Event` messages. The first record carries only the file
//! version; each later one holds one iteration's scalars as a `Summary`,
//! except the restart marker `randpol train` writes first.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// `Event.file_version` of the first record; TensorBoard reads files that
/// announce version 2.
pub const FILE_VERSION: &str = "brain.Event:2";

/// TFRecord's CRC mask, so that CRCs of data that itself holds CRCs do not
/// degenerate.
pub fn masked_crc(data: &[u8]) -> u32 {
    let crc = crc32c::crc32c(data);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn varint_len(mut v: u64) -> usize {
    let mut n = 1;
    while v >= 0x80 {
        v >>= 7;
        n += 1;
    }
    n
}

// Protobuf keys: (field number << 3) | wire type (0 varint, 1 fixed64,
// 2 length-delimited, 5 fixed32), after TensorFlow's event.proto and
// summary.proto.
const EVENT_WALL_TIME: u8 = (1 << 3) | 1;
const EVENT_STEP: u8 = 2 << 3;
const EVENT_FILE_VERSION: u8 = (3 << 3) | 2;
const EVENT_SUMMARY: u8 = (5 << 3) | 2;
const EVENT_SESSION_LOG: u8 = (7 << 3) | 2;
const SESSION_LOG_STATUS: u8 = 1 << 3;
const SESSION_LOG_START: u8 = 1;
const SUMMARY_VALUE: u8 = (1 << 3) | 2;
const VALUE_TAG: u8 = (1 << 3) | 2;
const VALUE_SIMPLE_VALUE: u8 = (2 << 3) | 5;

fn value_len(tag: &str) -> usize {
    1 + varint_len(tag.len() as u64) + tag.len() + 1 + 4
}

/// Appends the `Event` for one step's scalars to `out`. The scalars are
/// walked twice (lengths first, as protobuf prefixes them), hence `Clone`.
fn encode_scalars_event<'a, I>(out: &mut Vec<u8>, wall_time: f64, step: i64, scalars: I)
where
    I: IntoIterator<Item = (&'a str, f64)> + Clone,
{
    out.push(EVENT_WALL_TIME);
    out.extend_from_slice(&wall_time.to_le_bytes());
    out.push(EVENT_STEP);
    // int64 is encoded as its two's complement bit pattern.
    put_varint(out, step as u64);
    let summary_len: usize = scalars
        .clone()
        .into_iter()
        .map(|(tag, _)| {
            let n = value_len(tag);
            1 + varint_len(n as u64) + n
        })
        .sum();
    out.push(EVENT_SUMMARY);
    put_varint(out, summary_len as u64);
    for (tag, v) in scalars {
        out.push(SUMMARY_VALUE);
        put_varint(out, value_len(tag) as u64);
        out.push(VALUE_TAG);
        put_varint(out, tag.len() as u64);
        out.extend_from_slice(tag.as_bytes());
        out.push(VALUE_SIMPLE_VALUE);
        out.extend_from_slice(&(v as f32).to_le_bytes());
    }
}

fn encode_file_version_event(out: &mut Vec<u8>, wall_time: f64) {
    out.push(EVENT_WALL_TIME);
    out.extend_from_slice(&wall_time.to_le_bytes());
    out.push(EVENT_FILE_VERSION);
    put_varint(out, FILE_VERSION.len() as u64);
    out.extend_from_slice(FILE_VERSION.as_bytes());
}

fn encode_restart_event(out: &mut Vec<u8>, wall_time: f64, step: i64) {
    out.push(EVENT_WALL_TIME);
    out.extend_from_slice(&wall_time.to_le_bytes());
    out.push(EVENT_STEP);
    put_varint(out, step as u64);
    out.push(EVENT_SESSION_LOG);
    out.push(2);
    out.push(SESSION_LOG_STATUS);
    out.push(SESSION_LOG_START);
}

const HEADER_LEN: usize = 12;

/// Encodes one record into `buf` (cleared first): room for the header,
/// the data from `encode`, then the header filled in and the data CRC.
fn record(buf: &mut Vec<u8>, encode: impl FnOnce(&mut Vec<u8>)) {
    buf.clear();
    buf.resize(HEADER_LEN, 0);
    encode(buf);
    let len = (buf.len() - HEADER_LEN) as u64;
    buf[..8].copy_from_slice(&len.to_le_bytes());
    let len_crc = masked_crc(&buf[..8]);
    buf[8..HEADER_LEN].copy_from_slice(&len_crc.to_le_bytes());
    let data_crc = masked_crc(&buf[HEADER_LEN..]);
    buf.extend_from_slice(&data_crc.to_le_bytes());
}

pub fn unix_time() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// One event file, written unbuffered: each record goes out in a single
/// `write`, so a killed process loses at most the record in flight and a
/// reader never waits on data sitting in a user-space buffer.
pub struct EventWriter {
    path: PathBuf,
    file: File,
    buf: Vec<u8>,
}

impl EventWriter {
    /// Creates `events.out.tfevents.<unix secs>.<hostname>.randpol` in
    /// `dir`. TensorBoard reads a directory's event files in name order, so
    /// a run resumed within the second its previous file was created takes
    /// the next free second instead of a suffix, which would sort wrongly;
    /// no file is ever shared by two processes.
    pub fn create(dir: &Path) -> io::Result<Self> {
        let now = unix_time();
        let host: String = gethostname::gethostname()
            .to_string_lossy()
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let host = if host.is_empty() { "localhost" } else { &host };
        let mut secs = now as u64;
        let (path, file) = loop {
            let path = dir.join(format!("events.out.tfevents.{secs}.{host}.randpol"));
            match File::options().write(true).create_new(true).open(&path) {
                Ok(f) => break (path, f),
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists && secs < now as u64 + 1000 => {
                    secs += 1
                }
                Err(e) => return Err(e),
            }
        };
        let mut w = EventWriter {
            path,
            file,
            buf: Vec::with_capacity(4096),
        };
        record(&mut w.buf, |b| encode_file_version_event(b, now));
        w.file.write_all(&w.buf)?;
        Ok(w)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes one record holding every `(tag, value)` of `step`.
    pub fn write_scalars(
        &mut self,
        step: i64,
        wall_time: f64,
        scalars: &[(String, f64)],
    ) -> io::Result<()> {
        let pairs = scalars.iter().map(|(k, v)| (k.as_str(), *v));
        record(&mut self.buf, |b| {
            encode_scalars_event(b, wall_time, step, pairs)
        });
        self.file.write_all(&self.buf)
    }

    /// Marks a restart at `step`: a `SessionLog` START, on which TensorBoard
    /// drops the events of step `step` and later that it has read so far.
    /// A run writes it at its first iteration, so the iterations a killed
    /// run logged past its last checkpoint show once, from the run that
    /// redid them.
    pub fn write_restart(&mut self, step: i64, wall_time: f64) -> io::Result<()> {
        record(&mut self.buf, |b| encode_restart_event(b, wall_time, step));
        self.file.write_all(&self.buf)
    }

    /// Forces the records to disk (at checkpoints, and when stopping).
    pub fn sync(&mut self) -> io::Result<()> {
        self.file.sync_data()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_matches_the_standard_check_value() {
        assert_eq!(crc32c::crc32c(b"123456789"), 0xE306_9283);
    }

    #[test]
    fn the_mask_of_the_check_string_matches_a_value_worked_by_hand() {
        // ((0xE3069283 >> 15) | (0xE3069283 << 17)) + 0xa282ead8 mod 2^32.
        assert_eq!(masked_crc(b"123456789"), 0xC78A_B0E5);
    }

    #[test]
    fn varints_take_seven_bits_per_byte() {
        for (v, bytes) in [
            (0u64, vec![0u8]),
            (127, vec![0x7f]),
            (128, vec![0x80, 0x01]),
            (300, vec![0xac, 0x02]),
            (u64::MAX, [vec![0xff; 9], vec![0x01]].concat()),
        ] {
            let mut out = Vec::new();
            put_varint(&mut out, v);
            assert_eq!(out, bytes, "{v}");
            assert_eq!(varint_len(v), bytes.len(), "{v}");
        }
    }
}
