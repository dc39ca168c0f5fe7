//! The seam between the protocol and whatever carries its samples.
//!
//! The deploy runtime and the simulator bridge are written against these
//! traits, not against a DDS crate, so that the transport can be swapped
//! (another DDS implementation, an in-process channel) without touching
//! them. The implementation the project ships is RustDDS, in the
//! `randpol-dds` crate.
//!
//! Samples cross the seam as whole encoded messages ([`Message::encode`]
//! bytes, encapsulation header included): the transport never needs to
//! know a message's fields, and a sample that does not decode is the
//! receiver's to count and drop.

use crate::msg::Message;
use std::fmt;
use std::time::Duration;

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
/// named topics (`rt/lowcmd`, ...), registered under [`Message::TYPE_NAME`].
pub trait Transport {
    type Writer<M: Message>: SampleWriter<M>;
    type Reader<M: Message>: SampleReader<M>;

    fn writer<M: Message>(&self, topic: &str) -> Result<Self::Writer<M>, TransportError>;
    fn reader<M: Message>(&self, topic: &str) -> Result<Self::Reader<M>, TransportError>;
}

/// Publishes samples of `M` on one topic.
pub trait SampleWriter<M: Message> {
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
pub trait SampleReader<M: Message> {
    /// Takes everything that has arrived since the last call and decodes
    /// the newest sample into `into` (left unchanged when none decoded).
    fn take_latest(&mut self, into: &mut M) -> Result<Taken, TransportError>;

    /// Blocks for up to `timeout` until a sample can be taken, then takes
    /// like [`take_latest`](Self::take_latest). Returns `samples == 0` on
    /// timeout.
    fn wait_latest(&mut self, into: &mut M, timeout: Duration) -> Result<Taken, TransportError>;
}
