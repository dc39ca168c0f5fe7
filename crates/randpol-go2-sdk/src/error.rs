//! Encode and decode errors.

use std::fmt;

/// Encoding needs a larger output buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EncodeError {
    BufferTooSmall { needed: usize, got: usize },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BufferTooSmall { needed, got } => {
                write!(
                    f,
                    "output buffer too small: needs {needed} bytes, has {got}"
                )
            }
        }
    }
}

impl std::error::Error for EncodeError {}

/// Why a received sample could not be decoded. Sizes count the 4-byte
/// encapsulation header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecodeError {
    /// Fewer bytes than the header plus the message's fixed body.
    TooShort { needed: usize, got: usize },
    /// The representation identifier is not CDR_LE (`00 01`).
    UnsupportedEncapsulation { id: [u8; 2] },
    /// More than 3 bytes after the body: not alignment padding, so most
    /// likely another type or another representation (an XCDR2 body of an
    /// array of structs is longer than the XCDR1 one).
    TrailingBytes { expected: usize, got: usize },
    /// A variable-length field (string, sequence) that does not parse:
    /// which one, and why.
    Malformed {
        field: &'static str,
        why: &'static str,
    },
}

/// The representation identifiers of DDS-XTypes (big-endian on the wire).
fn encapsulation_name(id: [u8; 2]) -> &'static str {
    match u16::from_be_bytes(id) {
        0x0000 => "CDR_BE (XCDR1 big-endian)",
        0x0001 => "CDR_LE (XCDR1 little-endian)",
        0x0002 => "PL_CDR_BE",
        0x0003 => "PL_CDR_LE",
        0x0006 => "CDR2_BE (XCDR2)",
        0x0007 => "CDR2_LE (XCDR2)",
        0x0008 => "D_CDR2_BE (XCDR2)",
        0x0009 => "D_CDR2_LE (XCDR2)",
        0x000a => "PL_CDR2_BE (XCDR2)",
        0x000b => "PL_CDR2_LE (XCDR2)",
        _ => "unknown",
    }
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::TooShort { needed, got } => write!(
                f,
                "sample too short: needs {needed} bytes (header included), got {got}"
            ),
            Self::UnsupportedEncapsulation { id } => write!(
                f,
                "unsupported encapsulation {:02x} {:02x} ({}); only CDR_LE 00 01 is decoded",
                id[0],
                id[1],
                encapsulation_name(*id)
            ),
            Self::TrailingBytes { expected, got } => write!(
                f,
                "sample is {got} bytes but this type takes {expected} (plus at most 3 padding \
                 bytes): wrong type or representation"
            ),
            Self::Malformed { field, why } => write!(f, "malformed `{field}`: {why}"),
        }
    }
}

impl std::error::Error for DecodeError {}
