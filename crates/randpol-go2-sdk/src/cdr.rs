//! Plain CDR (XCDR1, little-endian) for fixed-layout structs, and the
//! zero-padded C layout of the same structs that the CRC runs over.
//!
//! Why this is written by hand rather than taken from a crate: the one
//! maintained pure-Rust CDR crate (`cdr-encoding`, the serde-based encoder
//! RustDDS uses) would need serde derives plus a big-array helper for the
//! 40-byte arrays, and still could not produce the second layout this
//! protocol needs, the C struct layout with its tail padding that the CRC
//! is computed over. Here one field walk serves both layouts, so they cannot
//! drift apart; the messages hold only fixed-size primitives, fixed arrays
//! and nested structs (no strings, sequences, optionals or unions), which
//! keeps the encoder to this one file. It writes into a caller's buffer and
//! never allocates.
//!
//! The rules, for primitives of 1, 2 or 4 bytes (the only ones used):
//! - CDR: each primitive starts at a multiple of its size, counted from the
//!   first byte after the 4-byte encapsulation header; a struct adds no
//!   padding of its own, and an array is its elements back to back.
//! - C: the same for primitives, and in addition a struct starts and ends on
//!   a multiple of its largest member's alignment (`sizeof` includes the tail
//!   padding). Every padding byte is zero.
//!
//! Because no primitive is wider than 4 bytes, where a field lands depends
//! only on the start offset modulo 4, which is what [`Field::CDR_ADV`]
//! tabulates so that sizes are compile-time constants.

use crate::error::{DecodeError, EncodeError};

/// Length of the encapsulation header in front of every CDR sample.
pub const HEADER_LEN: usize = 4;

/// The encapsulation header this crate writes: representation identifier
/// CDR_LE (`00 01`, plain XCDR1 little-endian) and options `00 00`.
pub const CDR_LE_HEADER: [u8; HEADER_LEN] = [0x00, 0x01, 0x00, 0x00];

/// At most this many bytes may follow the body (a sender may pad the
/// serialized payload to a multiple of 4; the header's options field then
/// says how many).
pub const MAX_TRAILING_PADDING: usize = 3;

#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Layout {
    Cdr,
    C,
}

/// Ran past the end of the output buffer (the public entry points check the
/// size first, so this only surfaces if a layout constant were wrong).
#[derive(Debug)]
pub(crate) struct Overflow;

pub(crate) struct Writer<'a> {
    buf: &'a mut [u8],
    pos: usize,
    layout: Layout,
}

impl<'a> Writer<'a> {
    fn new(buf: &'a mut [u8], layout: Layout) -> Self {
        Self {
            buf,
            pos: 0,
            layout,
        }
    }

    fn zero_pad(&mut self, align: usize) -> Result<(), Overflow> {
        let to = self.pos.next_multiple_of(align);
        self.buf.get_mut(self.pos..to).ok_or(Overflow)?.fill(0);
        self.pos = to;
        Ok(())
    }

    pub(crate) fn primitive<const N: usize>(&mut self, bytes: [u8; N]) -> Result<(), Overflow> {
        self.zero_pad(N)?;
        let end = self.pos + N;
        self.buf
            .get_mut(self.pos..end)
            .ok_or(Overflow)?
            .copy_from_slice(&bytes);
        self.pos = end;
        Ok(())
    }

    /// Struct boundary: aligns in the C layout, nothing in CDR.
    pub(crate) fn struct_boundary(&mut self, align: usize) -> Result<(), Overflow> {
        match self.layout {
            Layout::C => self.zero_pad(align),
            Layout::Cdr => Ok(()),
        }
    }
}

pub(crate) struct Reader<'a> {
    body: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    pub(crate) fn primitive<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        let start = self.pos.next_multiple_of(N);
        let end = start + N;
        let src = self.body.get(start..end).ok_or(DecodeError::TooShort {
            needed: HEADER_LEN + end,
            got: HEADER_LEN + self.body.len(),
        })?;
        let mut out = [0u8; N];
        out.copy_from_slice(src);
        self.pos = end;
        Ok(out)
    }
}

/// A type with a fixed CDR and C layout. Crate-private: the public face is
/// [`crate::Message`].
pub(crate) trait Field: Sized {
    /// Alignment in the C layout (largest member's).
    const C_ALIGN: usize;
    /// `sizeof` in the C layout, tail padding included.
    const C_SIZE: usize;
    /// `CDR_ADV[m]`: bytes this field takes in CDR, leading padding
    /// included, when it starts at an offset that is `m` modulo 4.
    const CDR_ADV: [usize; 4];

    fn zeroed() -> Self;
    fn write(&self, w: &mut Writer<'_>) -> Result<(), Overflow>;
    fn read(&mut self, r: &mut Reader<'_>) -> Result<(), DecodeError>;
}

const fn primitive_adv(size: usize) -> [usize; 4] {
    let mut adv = [0usize; 4];
    let mut m = 0;
    while m < 4 {
        adv[m] = m.next_multiple_of(size) - m + size;
        m += 1;
    }
    adv
}

macro_rules! primitive_field {
    ($($t:ty),*) => {$(
        impl Field for $t {
            const C_ALIGN: usize = size_of::<$t>();
            const C_SIZE: usize = size_of::<$t>();
            const CDR_ADV: [usize; 4] = primitive_adv(size_of::<$t>());

            fn zeroed() -> Self {
                0 as $t
            }
            fn write(&self, w: &mut Writer<'_>) -> Result<(), Overflow> {
                w.primitive(self.to_le_bytes())
            }
            fn read(&mut self, r: &mut Reader<'_>) -> Result<(), DecodeError> {
                *self = <$t>::from_le_bytes(r.primitive()?);
                Ok(())
            }
        }
    )*};
}

primitive_field!(u8, i8, u16, i16, u32, i32, f32);

impl<T: Field, const N: usize> Field for [T; N] {
    const C_ALIGN: usize = T::C_ALIGN;
    const C_SIZE: usize = N * T::C_SIZE;
    const CDR_ADV: [usize; 4] = {
        let mut adv = [0usize; 4];
        let mut m = 0;
        while m < 4 {
            let mut at = m;
            let mut i = 0;
            while i < N {
                at += T::CDR_ADV[at % 4];
                i += 1;
            }
            adv[m] = at - m;
            m += 1;
        }
        adv
    };

    fn zeroed() -> Self {
        core::array::from_fn(|_| T::zeroed())
    }
    fn write(&self, w: &mut Writer<'_>) -> Result<(), Overflow> {
        self.iter().try_for_each(|e| e.write(w))
    }
    fn read(&mut self, r: &mut Reader<'_>) -> Result<(), DecodeError> {
        self.iter_mut().try_for_each(|e| e.read(r))
    }
}

/// CDR body size of `T` as the top-level type (starting at offset 0).
pub(crate) const fn cdr_size<T: Field>() -> usize {
    T::CDR_ADV[0]
}

pub(crate) fn encode<T: Field>(value: &T, out: &mut [u8]) -> Result<usize, EncodeError> {
    let needed = HEADER_LEN + cdr_size::<T>();
    let too_small = EncodeError::BufferTooSmall {
        needed,
        got: out.len(),
    };
    let Some(dst) = out.get_mut(..needed) else {
        return Err(too_small);
    };
    let (header, body) = dst.split_at_mut(HEADER_LEN);
    header.copy_from_slice(&CDR_LE_HEADER);
    let mut w = Writer::new(body, Layout::Cdr);
    value.write(&mut w).map_err(|Overflow| too_small)?;
    debug_assert_eq!(w.pos, cdr_size::<T>());
    Ok(needed)
}

pub(crate) fn write_c_layout<T: Field>(value: &T, out: &mut [u8]) -> Result<usize, EncodeError> {
    let needed = T::C_SIZE;
    let too_small = EncodeError::BufferTooSmall {
        needed,
        got: out.len(),
    };
    let Some(dst) = out.get_mut(..needed) else {
        return Err(too_small);
    };
    let mut w = Writer::new(dst, Layout::C);
    value.write(&mut w).map_err(|Overflow| too_small)?;
    debug_assert_eq!(w.pos, needed);
    Ok(needed)
}

/// Checks the whole sample before touching `value`, so a failed decode
/// leaves `value` as it was.
pub(crate) fn decode_into<T: Field>(value: &mut T, buf: &[u8]) -> Result<(), DecodeError> {
    let body_len = cdr_size::<T>();
    if buf.len() < HEADER_LEN {
        return Err(DecodeError::TooShort {
            needed: HEADER_LEN + body_len,
            got: buf.len(),
        });
    }
    let (header, body) = buf.split_at(HEADER_LEN);
    let id = [header[0], header[1]];
    if id != [CDR_LE_HEADER[0], CDR_LE_HEADER[1]] {
        return Err(DecodeError::UnsupportedEncapsulation { id });
    }
    // The options field (header[2..4]) carries at most a padding count for
    // plain CDR; the length checks in decode_body_into make it unnecessary
    // to read.
    decode_body_into(value, body)
}

/// Decodes a body whose encapsulation a transport has already read (and
/// found to be little-endian plain CDR). Up to [`MAX_TRAILING_PADDING`]
/// bytes may follow it.
pub(crate) fn decode_body_into<T: Field>(value: &mut T, body: &[u8]) -> Result<(), DecodeError> {
    let body_len = cdr_size::<T>();
    if body.len() < body_len {
        return Err(DecodeError::TooShort {
            needed: HEADER_LEN + body_len,
            got: HEADER_LEN + body.len(),
        });
    }
    if body.len() - body_len > MAX_TRAILING_PADDING {
        return Err(DecodeError::TrailingBytes {
            expected: HEADER_LEN + body_len,
            got: HEADER_LEN + body.len(),
        });
    }
    let mut r = Reader { body, pos: 0 };
    value.read(&mut r)
}

/// Declares a message struct (all fields public, in wire order) and its
/// [`Field`] implementation. Debug, Clone, PartialEq and Default are
/// derived or generated; add further derives in the invocation.
macro_rules! wire_struct {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $(#[$fmeta:meta])* pub $field:ident : $ty:ty ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $ty, )*
        }

        impl Default for $name {
            /// Every field zero, as the C++ and Python SDKs construct it.
            fn default() -> Self {
                <Self as $crate::cdr::Field>::zeroed()
            }
        }

        impl $crate::cdr::Field for $name {
            const C_ALIGN: usize = {
                let mut align: usize = 1;
                $(
                    if <$ty as $crate::cdr::Field>::C_ALIGN > align {
                        align = <$ty as $crate::cdr::Field>::C_ALIGN;
                    }
                )*
                align
            };
            const C_SIZE: usize = {
                let mut at: usize = 0;
                $(
                    at = at.next_multiple_of(<$ty as $crate::cdr::Field>::C_ALIGN)
                        + <$ty as $crate::cdr::Field>::C_SIZE;
                )*
                at.next_multiple_of(<Self as $crate::cdr::Field>::C_ALIGN)
            };
            const CDR_ADV: [usize; 4] = {
                let mut adv = [0usize; 4];
                let mut m = 0;
                while m < 4 {
                    let mut at = m;
                    $( at += <$ty as $crate::cdr::Field>::CDR_ADV[at % 4]; )*
                    adv[m] = at - m;
                    m += 1;
                }
                adv
            };

            fn zeroed() -> Self {
                Self { $( $field: <$ty as $crate::cdr::Field>::zeroed(), )* }
            }
            fn write(
                &self,
                w: &mut $crate::cdr::Writer<'_>,
            ) -> Result<(), $crate::cdr::Overflow> {
                w.struct_boundary(<Self as $crate::cdr::Field>::C_ALIGN)?;
                $( $crate::cdr::Field::write(&self.$field, w)?; )*
                w.struct_boundary(<Self as $crate::cdr::Field>::C_ALIGN)
            }
            fn read(
                &mut self,
                r: &mut $crate::cdr::Reader<'_>,
            ) -> Result<(), $crate::error::DecodeError> {
                $( $crate::cdr::Field::read(&mut self.$field, r)?; )*
                Ok(())
            }
        }
    };
}

pub(crate) use wire_struct;
