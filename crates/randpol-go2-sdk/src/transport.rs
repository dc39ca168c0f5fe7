//! The seam between the protocol and whatever carries its samples.
//!
//! The deploy runtime and the simulator bridge are written against these
//! traits, not against a DDS crate, so that the transport can be swapped
//! (another DDS implementation, an in-process channel) without touching
//! them. The implementation the project ships is RustDDS, in the
//! `randpol-dds` crate.
//!
//! Samples cross the seam encoded ([`Sample`]): the transport never needs
//! to know a message's fields, and a sample that does not decode is the
//! receiver's to count and drop.

use crate::cdr::HEADER_LEN;
use crate::error::{DecodeError, EncodeError};
use crate::msg::Message;
use std::fmt;
use std::time::Duration;

/// Anything a transport can carry: a registered type name and an XCDR1
/// little-endian encoding. Every fixed-size [`Message`] is one; so are the
/// variable-length RPC types of [`crate::api`]. The method names differ from
/// [`Message`]'s so that both traits can be in scope.
pub trait Sample: Sized {
    /// The registered DDS type name, used verbatim by peers (named apart
    /// from [`Message::TYPE_NAME`], which it equals for messages, so the two
    /// traits can be in scope together).
    const DDS_TYPE_NAME: &'static str;
    /// Bytes [`write_sample`](Self::write_sample) needs for this value,
    /// encapsulation header included.
    fn sample_len(&self) -> usize;
    /// Writes header and body into `out[..sample_len()]`, returns the length.
    fn write_sample(&self, out: &mut [u8]) -> Result<usize, EncodeError>;
    /// Decodes a body whose header the transport has checked to be CDR_LE.
    /// On error `self` is unchanged.
    fn read_body(&mut self, body: &[u8]) -> Result<(), DecodeError>;
}

impl<M: Message> Sample for M {
    const DDS_TYPE_NAME: &'static str = <M as Message>::TYPE_NAME;
    fn sample_len(&self) -> usize {
        M::ENCODED_LEN
    }
    fn write_sample(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        self.encode(out)
    }
    fn read_body(&mut self, body: &[u8]) -> Result<(), DecodeError> {
        self.decode_body_into(body)
    }
}

/// Length of the encapsulation header that precedes every sample body.
pub const SAMPLE_HEADER_LEN: usize = HEADER_LEN;

/// A transport failure: what was being done and why it failed.
#[derive(Debug)]
pub struct TransportError {
    pub context: String,
    pub reason: String,
}

impl TransportError {
    pub fn new(context: impl Into<String>, reason: impl fmt::Display) -> Self {
        TransportError {
            context: context.into(),
            reason: reason.to_string(),
        }
    }
}

impl fmt::Display for TransportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.context, self.reason)
    }
}

impl std::error::Error for TransportError {}

/// One participant on one domain: it opens typed writers and readers on
/// named topics (`rt/lowcmd`, ...), registered under [`Sample::DDS_TYPE_NAME`].
pub trait Transport {
    type Writer<M: Sample>: SampleWriter<M>;
    type Reader<M: Sample>: SampleReader<M>;

    fn writer<M: Sample>(&self, topic: &str) -> Result<Self::Writer<M>, TransportError>;
    fn reader<M: Sample>(&self, topic: &str) -> Result<Self::Reader<M>, TransportError>;
}

/// Publishes samples of `M` on one topic.
pub trait SampleWriter<M: Sample> {
    /// Encodes and sends `msg` as it is (the caller fills any CRC first).
    fn write(&mut self, msg: &M) -> Result<(), TransportError>;
}

/// What one [`SampleReader::take_latest`] call found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Taken {
    /// Samples that arrived and decoded; the newest of them is in `into`.
    pub samples: usize,
    /// Samples that arrived but did not decode (wrong size, wrong header);
    /// they are dropped. A CRC check is the caller's: it needs the fields.
    pub undecodable: usize,
}

/// Receives samples of `M` from one topic. Never blocks unless asked to.
pub trait SampleReader<M: Sample> {
    /// Takes everything that has arrived since the last call and decodes
    /// the newest sample into `into` (left unchanged when none decoded).
    fn take_latest(&mut self, into: &mut M) -> Result<Taken, TransportError>;

    /// Blocks for up to `timeout` until a sample can be taken, then takes
    /// like [`take_latest`](Self::take_latest). Returns `samples == 0` on
    /// timeout.
    fn wait_latest(&mut self, into: &mut M, timeout: Duration) -> Result<Taken, TransportError>;
}
