//! Unitree's request/response services (`unitree_api`), as much as a
//! low-level controller needs: releasing the robot's built-in sport
//! controller so that it stops sending its own motor commands.
//!
//! A service `S` listens on `rt/api/S/request` for [`Request`] samples and
//! answers on `rt/api/S/response` with a [`Response`] carrying the same
//! request id. A request names its function by `api_id`; parameters and
//! results are JSON text. On a Go2 the sport controller is released by
//! asking the `motion_switcher` service which mode is active (CheckMode)
//! and, while one is, laying the robot down (the `sport` service's
//! StandDown) and releasing the mode (ReleaseMode): see
//! [`release_sport_mode`].
//!
//! Unlike the `unitree_go` messages these types have variable-length
//! fields (a string and a sequence), so they are encoded here by hand, in
//! XCDR1 little-endian: 8-byte integers aligned to 8 within the body, a
//! string as its byte count (terminating NUL included) then the bytes and
//! the NUL, a sequence as its element count then the elements.

use crate::cdr::{CDR_LE_HEADER, HEADER_LEN};
use crate::error::{DecodeError, EncodeError};
use crate::transport::{Sample, SampleReader, SampleWriter, Transport, TransportError};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// The `motion_switcher` service: which built-in controller owns the motors.
pub const SERVICE_MOTION_SWITCHER: &str = "motion_switcher";
/// The `sport` service: the built-in locomotion controller.
pub const SERVICE_SPORT: &str = "sport";
/// motion_switcher: which mode is active (`{"form": .., "name": ..}`; an
/// empty name means none, the motors are free).
pub const API_CHECK_MODE: i64 = 1001;
/// motion_switcher: release the active mode.
pub const API_RELEASE_MODE: i64 = 1003;
/// sport: lie down (before releasing, so the robot does not drop).
pub const API_STAND_DOWN: i64 = 1005;

pub fn request_topic(service: &str) -> String {
    format!("rt/api/{service}/request")
}

pub fn response_topic(service: &str) -> String {
    format!("rt/api/{service}/response")
}

/// `unitree_api::msg::dds_::Request_`, its nested header flattened in wire
/// order (identity, lease, policy).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Request {
    pub id: i64,
    pub api_id: i64,
    pub lease_id: i64,
    pub priority: i32,
    pub noreply: bool,
    /// JSON text (empty for the calls made here).
    pub parameter: String,
    pub binary: Vec<u8>,
}

/// `unitree_api::msg::dds_::Response_`, flattened (identity, status).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Response {
    pub id: i64,
    pub api_id: i64,
    /// 0 on success.
    pub code: i32,
    /// JSON text.
    pub data: String,
    pub binary: Vec<i8>,
}

/// Lays XCDR1 fields out in a body (alignment counted from the body's
/// start). A counting writer only advances its position, so that
/// `sample_len` and `write_sample` share one layout and neither allocates.
struct BodyWriter<'a> {
    /// `None` counts; `Some` holds exactly the body's bytes.
    out: Option<&'a mut [u8]>,
    pos: usize,
}

impl<'a> BodyWriter<'a> {
    fn counting() -> Self {
        BodyWriter { out: None, pos: 0 }
    }
    fn emit(&mut self, bytes: &[u8]) {
        if let Some(out) = self.out.as_deref_mut() {
            out[self.pos..self.pos + bytes.len()].copy_from_slice(bytes);
        }
        self.pos += bytes.len();
    }
    fn align(&mut self, n: usize) {
        let to = self.pos.next_multiple_of(n);
        if let Some(out) = self.out.as_deref_mut() {
            out[self.pos..to].fill(0);
        }
        self.pos = to;
    }
    fn put<const N: usize>(&mut self, bytes: [u8; N]) {
        self.align(N);
        self.emit(&bytes);
    }
    fn string(&mut self, s: &str) {
        self.put((s.len() as u32 + 1).to_le_bytes());
        self.emit(s.as_bytes());
        self.emit(&[0]);
    }
    fn bytes(&mut self, b: impl ExactSizeIterator<Item = u8>) {
        self.put((b.len() as u32).to_le_bytes());
        for x in b {
            self.emit(&[x]);
        }
    }
}

struct BodyReader<'a> {
    body: &'a [u8],
    pos: usize,
}

impl<'a> BodyReader<'a> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        let start = self.pos.next_multiple_of(N);
        let src = self
            .body
            .get(start..start + N)
            .ok_or(DecodeError::TooShort {
                needed: HEADER_LEN + start + N,
                got: HEADER_LEN + self.body.len(),
            })?;
        self.pos = start + N;
        Ok(src.try_into().unwrap())
    }
    fn i64(&mut self) -> Result<i64, DecodeError> {
        self.take().map(i64::from_le_bytes)
    }
    fn i32(&mut self) -> Result<i32, DecodeError> {
        self.take().map(i32::from_le_bytes)
    }
    fn run(&mut self, field: &'static str) -> Result<&'a [u8], DecodeError> {
        let n = u32::from_le_bytes(self.take()?) as usize;
        let run =
            self.body
                .get(self.pos..self.pos.saturating_add(n))
                .ok_or(DecodeError::Malformed {
                    field,
                    why: "length runs past the end of the sample",
                })?;
        self.pos += n;
        Ok(run)
    }
    fn string(&mut self, field: &'static str) -> Result<String, DecodeError> {
        let run = self.run(field)?;
        let Some((&0, text)) = run.split_last() else {
            return Err(DecodeError::Malformed {
                field,
                why: "no terminating NUL",
            });
        };
        String::from_utf8(text.to_vec()).map_err(|_| DecodeError::Malformed {
            field,
            why: "not UTF-8",
        })
    }
}

/// A sample whose body `layout` writes: the shared half of `sample_len`
/// and `write_sample` for the variable-length service messages.
trait Layout {
    fn layout(&self, w: &mut BodyWriter);

    fn laid_out_len(&self) -> usize {
        let mut w = BodyWriter::counting();
        self.layout(&mut w);
        HEADER_LEN + w.pos
    }

    fn write_laid_out(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        let n = self.laid_out_len();
        let got = out.len();
        let dst = out
            .get_mut(..n)
            .ok_or(EncodeError::BufferTooSmall { needed: n, got })?;
        let (header, body) = dst.split_at_mut(HEADER_LEN);
        header.copy_from_slice(&CDR_LE_HEADER);
        self.layout(&mut BodyWriter {
            out: Some(body),
            pos: 0,
        });
        Ok(n)
    }
}

impl Layout for Request {
    fn layout(&self, w: &mut BodyWriter) {
        w.put(self.id.to_le_bytes());
        w.put(self.api_id.to_le_bytes());
        w.put(self.lease_id.to_le_bytes());
        w.put(self.priority.to_le_bytes());
        w.put([self.noreply as u8]);
        w.string(&self.parameter);
        w.bytes(self.binary.iter().copied());
    }
}

impl Sample for Request {
    const DDS_TYPE_NAME: &'static str = "unitree_api::msg::dds_::Request_";
    fn sample_len(&self) -> usize {
        self.laid_out_len()
    }
    fn write_sample(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        self.write_laid_out(out)
    }
    fn read_body(&mut self, body: &[u8]) -> Result<(), DecodeError> {
        let mut r = BodyReader { body, pos: 0 };
        let id = r.i64()?;
        let api_id = r.i64()?;
        let lease_id = r.i64()?;
        let priority = r.i32()?;
        let noreply = r.take::<1>()?[0] != 0;
        let parameter = r.string("parameter")?;
        let binary = r.run("binary")?.to_vec();
        *self = Request {
            id,
            api_id,
            lease_id,
            priority,
            noreply,
            parameter,
            binary,
        };
        Ok(())
    }
}

impl Layout for Response {
    fn layout(&self, w: &mut BodyWriter) {
        w.put(self.id.to_le_bytes());
        w.put(self.api_id.to_le_bytes());
        w.put(self.code.to_le_bytes());
        w.string(&self.data);
        w.bytes(self.binary.iter().map(|&b| b as u8));
    }
}

impl Sample for Response {
    const DDS_TYPE_NAME: &'static str = "unitree_api::msg::dds_::Response_";
    fn sample_len(&self) -> usize {
        self.laid_out_len()
    }
    fn write_sample(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        self.write_laid_out(out)
    }
    fn read_body(&mut self, body: &[u8]) -> Result<(), DecodeError> {
        let mut r = BodyReader { body, pos: 0 };
        let id = r.i64()?;
        let api_id = r.i64()?;
        let code = r.i32()?;
        let data = r.string("data")?;
        let binary = r.run("binary")?.iter().map(|&b| b as i8).collect();
        *self = Response {
            id,
            api_id,
            code,
            data,
            binary,
        };
        Ok(())
    }
}

/// The `name` value of a CheckMode answer such as `{"form":"0","name":"normal"}`.
pub fn mode_name(data: &str) -> Result<String, String> {
    let v: serde_json::Value = serde_json::from_str(data)
        .map_err(|e| format!("CheckMode answer {data:?} is not JSON: {e}"))?;
    match v.get("name") {
        Some(serde_json::Value::String(s)) => Ok(s.clone()),
        _ => Err(format!("CheckMode answer {data:?} has no string \"name\"")),
    }
}

/// One service's request writer and response reader.
pub struct ServiceClient<T: Transport> {
    service: &'static str,
    requests: T::Writer<Request>,
    responses: T::Reader<Response>,
}

impl<T: Transport> ServiceClient<T> {
    pub fn new(transport: &T, service: &'static str) -> Result<Self, TransportError> {
        Ok(ServiceClient {
            service,
            requests: transport.writer(&request_topic(service))?,
            responses: transport.reader(&response_topic(service))?,
        })
    }

    /// Calls `api_id` and waits up to `timeout` for its answer. The request
    /// is repeated every 200 ms: DDS discovery may not have matched the
    /// service's reader yet when the first one goes out, and volatile
    /// writers do not keep samples for late readers.
    pub fn call(&mut self, api_id: i64, timeout: Duration) -> Result<Response, TransportError> {
        let id = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos() as i64)
            .unwrap_or(api_id);
        let request = Request {
            id,
            api_id,
            ..Request::default()
        };
        let context = format!("{} api {api_id}", self.service);
        let deadline = Instant::now() + timeout;
        let mut answer = Response::default();
        while Instant::now() < deadline {
            self.requests.write(&request)?;
            let resend = Instant::now() + Duration::from_millis(200);
            while Instant::now() < resend.min(deadline) {
                let taken = self
                    .responses
                    .wait_latest(&mut answer, Duration::from_millis(20))?;
                if taken.samples > 0 && answer.id == id {
                    return Ok(answer);
                }
            }
        }
        Err(TransportError::new(
            context,
            format!("no answer within {timeout:?} (is the robot on this network and domain?)"),
        ))
    }
}

/// Waits in [`release_sport_mode`].
#[derive(Debug, Clone, Copy)]
pub struct ReleaseTiming {
    /// After StandDown, before ReleaseMode: the lie-down motion's time
    /// (Unitree's examples give it a few seconds).
    pub stand_down: Duration,
    /// After ReleaseMode, before checking again.
    pub after_release: Duration,
    /// Per service call.
    pub call_timeout: Duration,
}

impl Default for ReleaseTiming {
    fn default() -> Self {
        ReleaseTiming {
            stand_down: Duration::from_secs(3),
            after_release: Duration::from_secs(1),
            call_timeout: Duration::from_secs(5),
        }
    }
}

/// Releases the Go2's built-in controller: while motion_switcher reports an
/// active mode, lie down (sport StandDown), wait for it, release the mode
/// and check again. Returns the modes that were released. `say` gets one
/// line per step.
pub fn release_sport_mode<T: Transport>(
    transport: &T,
    timing: ReleaseTiming,
    mut say: impl FnMut(&str),
) -> Result<Vec<String>, TransportError> {
    const ATTEMPTS: usize = 5;
    let mut switcher = ServiceClient::new(transport, SERVICE_MOTION_SWITCHER)?;
    let mut sport = ServiceClient::new(transport, SERVICE_SPORT)?;
    let mut released = Vec::new();
    for _ in 0..ATTEMPTS {
        let answer = switcher.call(API_CHECK_MODE, timing.call_timeout)?;
        let name = mode_name(&answer.data)
            .map_err(|e| TransportError::new("motion_switcher CheckMode", e))?;
        if name.is_empty() {
            say("motion_switcher: no mode active, the motors are free");
            return Ok(released);
        }
        say(&format!(
            "motion_switcher: mode '{name}' active; standing down"
        ));
        let down = sport.call(API_STAND_DOWN, timing.call_timeout)?;
        if down.code != 0 {
            say(&format!("sport StandDown answered code {}", down.code));
        }
        std::thread::sleep(timing.stand_down);
        let release = switcher.call(API_RELEASE_MODE, timing.call_timeout)?;
        if release.code != 0 {
            return Err(TransportError::new(
                "motion_switcher ReleaseMode",
                format!("answered code {}", release.code),
            ));
        }
        say(&format!("motion_switcher: released '{name}'"));
        released.push(name);
        std::thread::sleep(timing.after_release);
    }
    Err(TransportError::new(
        "motion_switcher",
        format!("a mode is still active after {ATTEMPTS} releases"),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_layout_by_hand() {
        let r = Request {
            id: 0x0102_0304_0506_0708,
            api_id: 1001,
            lease_id: 0,
            priority: 0,
            noreply: true,
            parameter: "ab".into(),
            binary: vec![9],
        };
        let mut buf = vec![0u8; r.sample_len()];
        let n = r.write_sample(&mut buf).unwrap();
        // 8 + 8 + 8 + 4 + 1, pad to 32, string length 3 ("ab\0"), then the
        // sequence count at 40 (aligned from 39), one byte: 45 in the body.
        assert_eq!(n, HEADER_LEN + 45);
        let b = &buf[HEADER_LEN..];
        assert_eq!(b[0..8], 0x0102_0304_0506_0708i64.to_le_bytes());
        assert_eq!(b[8..16], 1001i64.to_le_bytes());
        assert_eq!(b[28], 1);
        assert_eq!(b[29..32], [0, 0, 0]);
        assert_eq!(b[32..36], 3u32.to_le_bytes());
        assert_eq!(&b[36..39], b"ab\0");
        assert_eq!(b[40..44], 1u32.to_le_bytes());
        assert_eq!(b[44], 9);
        let mut back = Request::default();
        back.read_body(b).unwrap();
        assert_eq!(back, r);
    }

    #[test]
    fn response_round_trip_and_errors() {
        let r = Response {
            id: -5,
            api_id: 1001,
            code: 3,
            data: r#"{"form":"0","name":"normal"}"#.into(),
            binary: vec![-1, 2],
        };
        let mut buf = vec![0u8; r.sample_len()];
        r.write_sample(&mut buf).unwrap();
        let mut back = Response::default();
        back.read_body(&buf[HEADER_LEN..]).unwrap();
        assert_eq!(back, r);
        assert_eq!(mode_name(&back.data).unwrap(), "normal");
        // A string length past the end is an error, and leaves `back` alone.
        let mut bad = buf[HEADER_LEN..].to_vec();
        bad[20..24].copy_from_slice(&1000u32.to_le_bytes());
        assert!(matches!(
            back.read_body(&bad),
            Err(DecodeError::Malformed { field: "data", .. })
        ));
        assert_eq!(back, r);
        assert!(mode_name("{}").is_err());
        assert_eq!(mode_name(r#"{"form":"0","name":""}"#).unwrap(), "");
    }
}
