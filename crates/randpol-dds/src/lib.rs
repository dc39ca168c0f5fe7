//! The Go2's DDS transport: [`randpol_go2_sdk`]'s messages over RustDDS.
//!
//! [`RustDds`] implements the sdk's [`Transport`] trait. It is what the
//! deploy runtime (on the robot's network, domain 0) and the simulator (on
//! loopback, domain 1 by default) talk through. What it does to interoperate
//! with Unitree's side, which is Cyclone DDS (0.10.2 on the robot):
//!
//! - **Keyless topics** (`NO_KEY` entities): Unitree's types have no key.
//! - **Type names verbatim** ([`Sample::DDS_TYPE_NAME`],
//!   `unitree_go::msg::dds_::LowCmd_`, ...): with no type information in
//!   discovery, Cyclone matches a reader and a writer by topic and type
//!   name. RustDDS sends no `TYPE_INFORMATION` parameter, which matters
//!   because Cyclone 0.10.2 drops a whole discovery message whose type
//!   information it cannot parse.
//! - **XCDR1 little-endian** payloads, encoded by the sdk crate (this crate
//!   never sees a field), with encapsulation `CDR_LE`.
//! - **QoS that match any peer**: writers are reliable, readers best
//!   effort, both volatile with a short keep-last history. A reliable writer
//!   serves best-effort and reliable readers alike, and a best-effort reader
//!   accepts either kind of writer; Unitree's SDKs use DDS defaults.
//!
//! Allocation: RustDDS allocates per sample on both sides (its history
//! cache holds owned payloads), so each write and each received sample
//! costs one or two small allocations here too; the sdk's encoding itself
//! allocates nothing.

use randpol_go2_sdk::{
    CDR_LE_HEADER, HEADER_LEN, Sample, SampleReader, SampleWriter, Taken, Transport, TransportError,
};
use rustdds::bytes::Bytes;
use rustdds::no_key::{self, DataReader, DataWriter};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{
    DomainParticipant, DomainParticipantBuilder, Publisher, QosPolicies, QosPolicyBuilder,
    RepresentationIdentifier, Subscriber, TopicKind,
};
use std::marker::PhantomData;
use std::net::IpAddr;
use std::time::{Duration, Instant};

/// An encoded sample body as RustDDS carries it, with the representation
/// it arrived in. The sdk decodes it; keeping RustDDS's side to raw bytes
/// lets a reader count samples that do not decode instead of RustDDS
/// dropping them unseen.
#[derive(Debug, Clone)]
pub struct Payload {
    encoding: RepresentationIdentifier,
    body: Bytes,
}

/// RustDDS's (de)serializer hook for [`Payload`]: passes bytes through.
pub struct PassThrough;

#[derive(Debug)]
pub struct NeverFails;

impl std::fmt::Display for NeverFails {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("pass-through never fails")
    }
}

impl std::error::Error for NeverFails {}

impl no_key::SerializerAdapter<Payload> for PassThrough {
    type Error = NeverFails;

    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }

    fn to_bytes(value: &Payload) -> Result<Bytes, NeverFails> {
        Ok(value.body.clone())
    }
}

/// Big-endian CDR is accepted here only to be counted as undecodable: no
/// Unitree peer sends it, but a sample in it should show up in the counts.
const ACCEPTED: [RepresentationIdentifier; 2] = [
    RepresentationIdentifier::CDR_LE,
    RepresentationIdentifier::CDR_BE,
];

impl no_key::DeserializerAdapter<Payload> for PassThrough {
    type Error = NeverFails;
    type Decoded = Payload;

    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &ACCEPTED
    }

    fn transform_decoded(decoded: Payload) -> Payload {
        decoded
    }
}

#[derive(Clone)]
pub struct PassThroughDecoder;

impl<'de> no_key::Decode<'de, Payload> for PassThroughDecoder {
    type Error = NeverFails;

    fn decode_bytes(
        self,
        input_bytes: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> Result<Payload, NeverFails> {
        Ok(Payload {
            encoding,
            body: Bytes::copy_from_slice(input_bytes),
        })
    }
}

impl no_key::DefaultDecoder<Payload> for PassThrough {
    type Decoder = PassThroughDecoder;
    const DECODER: PassThroughDecoder = PassThroughDecoder;
}

/// Samples a reader keeps between two takes; the deploy loop takes every
/// millisecond or two, so a few are enough, and only the newest is used.
const READER_DEPTH: i32 = 8;

fn writer_qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(1),
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 })
        .build()
}

fn reader_qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: READER_DEPTH,
        })
        .build()
}

/// The IP addresses of network interface `name` (e.g. `lo`, `eth0`).
pub fn interface_addresses(name: &str) -> Result<Vec<IpAddr>, TransportError> {
    let context = format!("network interface '{name}'");
    let all = if_addrs::get_if_addrs().map_err(|e| TransportError::new(&context, e))?;
    let ips: Vec<IpAddr> = all
        .iter()
        .filter(|i| i.name == name)
        .map(|i| i.ip())
        .collect();
    if ips.is_empty() {
        let mut names: Vec<&str> = all.iter().map(|i| i.name.as_str()).collect();
        names.dedup();
        return Err(TransportError::new(
            context,
            format!(
                "no such interface with an IP address (this machine has: {})",
                names.join(", ")
            ),
        ));
    }
    Ok(ips)
}

/// One RustDDS participant on one domain.
pub struct RustDds {
    participant: DomainParticipant,
    publisher: Publisher,
    subscriber: Subscriber,
    domain: u16,
}

impl RustDds {
    /// Joins `domain`, on network interface `network` only when given
    /// (otherwise on every interface RustDDS finds).
    pub fn new(domain: u16, network: Option<&str>) -> Result<Self, TransportError> {
        let context = format!("DDS participant on domain {domain}");
        let mut builder = DomainParticipantBuilder::new(domain);
        if let Some(name) = network {
            builder = builder.with_only_networks(interface_addresses(name)?);
        }
        let participant = builder
            .build()
            .map_err(|e| TransportError::new(&context, e))?;
        let qos = QosPolicyBuilder::new().build();
        let publisher = participant
            .create_publisher(&qos)
            .map_err(|e| TransportError::new(&context, e))?;
        let subscriber = participant
            .create_subscriber(&qos)
            .map_err(|e| TransportError::new(&context, e))?;
        Ok(RustDds {
            participant,
            publisher,
            subscriber,
            domain,
        })
    }

    pub fn domain(&self) -> u16 {
        self.domain
    }

    fn topic<M: Sample>(
        &self,
        name: &str,
        qos: &QosPolicies,
    ) -> Result<rustdds::Topic, TransportError> {
        self.participant
            .create_topic(
                name.to_string(),
                M::DDS_TYPE_NAME.to_string(),
                qos,
                TopicKind::NoKey,
            )
            .map_err(|e| TransportError::new(format!("topic '{name}' ({})", M::DDS_TYPE_NAME), e))
    }
}

/// Writes `M` samples on one topic.
pub struct DdsWriter<M: Sample> {
    writer: DataWriter<Payload, PassThrough>,
    buf: Vec<u8>,
    topic: String,
    _m: PhantomData<M>,
}

/// Reads `M` samples from one topic.
pub struct DdsReader<M: Sample> {
    reader: DataReader<Payload, PassThrough>,
    topic: String,
    _m: PhantomData<M>,
}

impl Transport for RustDds {
    type Writer<M: Sample> = DdsWriter<M>;
    type Reader<M: Sample> = DdsReader<M>;

    fn writer<M: Sample>(&self, topic: &str) -> Result<DdsWriter<M>, TransportError> {
        let qos = writer_qos();
        let t = self.topic::<M>(topic, &qos)?;
        let writer = self
            .publisher
            .create_datawriter_no_key::<Payload, PassThrough>(&t, Some(qos))
            .map_err(|e| TransportError::new(format!("writer on '{topic}'"), e))?;
        Ok(DdsWriter {
            writer,
            buf: Vec::new(),
            topic: topic.to_string(),
            _m: PhantomData,
        })
    }

    fn reader<M: Sample>(&self, topic: &str) -> Result<DdsReader<M>, TransportError> {
        let qos = reader_qos();
        let t = self.topic::<M>(topic, &qos)?;
        let reader = self
            .subscriber
            .create_datareader_no_key::<Payload, PassThrough>(&t, Some(qos))
            .map_err(|e| TransportError::new(format!("reader on '{topic}'"), e))?;
        Ok(DdsReader {
            reader,
            topic: topic.to_string(),
            _m: PhantomData,
        })
    }
}

impl<M: Sample> SampleWriter<M> for DdsWriter<M> {
    fn write(&mut self, msg: &M) -> Result<(), TransportError> {
        // Grows once for fixed-size messages; RPC requests vary in length.
        self.buf.resize(msg.sample_len(), 0);
        let n = msg
            .write_sample(&mut self.buf)
            .map_err(|e| TransportError::new(format!("encoding for '{}'", self.topic), e))?;
        debug_assert_eq!(self.buf[..HEADER_LEN], CDR_LE_HEADER);
        let payload = Payload {
            encoding: RepresentationIdentifier::CDR_LE,
            body: Bytes::copy_from_slice(&self.buf[HEADER_LEN..n]),
        };
        self.writer
            .write(payload, None)
            .map_err(|e| TransportError::new(format!("writing on '{}'", self.topic), e))
    }
}

impl<M: Sample> SampleReader<M> for DdsReader<M> {
    fn take_latest(&mut self, into: &mut M) -> Result<Taken, TransportError> {
        let mut taken = Taken::default();
        loop {
            let sample = self
                .reader
                .take_next_sample()
                .map_err(|e| TransportError::new(format!("reading '{}'", self.topic), e))?;
            let Some(sample) = sample else { break };
            let payload = sample.value();
            // Each sample is decoded in arrival order, so `into` ends up with
            // the newest one that decodes; a failed decode leaves it as it was.
            let ok = payload.encoding == RepresentationIdentifier::CDR_LE
                && into.read_body(&payload.body).is_ok();
            if ok {
                taken.samples += 1;
            } else {
                taken.undecodable += 1;
            }
        }
        Ok(taken)
    }

    fn wait_latest(&mut self, into: &mut M, timeout: Duration) -> Result<Taken, TransportError> {
        // Polling at a fine period instead of registering with RustDDS's mio
        // event loop: this wait is for start-up (the first state, checking a
        // topic is free), not for the control loop, which takes without
        // waiting.
        // Undecodable samples are summed over the polls, so that a
        // publisher whose samples do not decode still shows up (the
        // lowcmd-taken check relies on it).
        let deadline = Instant::now() + timeout;
        let mut undecodable = 0;
        loop {
            let mut taken = self.take_latest(into)?;
            undecodable += taken.undecodable;
            if taken.samples > 0 || Instant::now() >= deadline {
                taken.undecodable = undecodable;
                return Ok(taken);
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}
