//! The checksum in the last field of [`LowCmd`] and [`LowState`].
//!
//! Unitree computes it over the in-memory C struct, not over the CDR bytes:
//! the struct (natural alignment, padding zero) is read as little-endian
//! 32-bit words, every word but the last one (the `crc` field itself) is
//! fed in, and each word enters most significant bit first into a CRC-32
//! with polynomial 0x04C11DB7, initial value 0xFFFFFFFF, no reflection and
//! no final XOR. That equals CRC-32/MPEG-2 over each word's big-endian
//! bytes; it is not the reflected IEEE CRC-32 of zlib or `crc32fast`.

use crate::msg::{LowCmd, LowState, Message};

const POLY: u32 = 0x04C1_1DB7;

/// The CRC of each byte value, most significant bit first (the usual
/// table of CRC-32/MPEG-2), built at compile time.
const TABLE: [u32; 256] = {
    let mut table = [0u32; 256];
    let mut b = 0;
    while b < 256 {
        let mut crc = (b as u32) << 24;
        let mut k = 0;
        while k < 8 {
            crc = if crc & 0x8000_0000 != 0 {
                (crc << 1) ^ POLY
            } else {
                crc << 1
            };
            k += 1;
        }
        table[b] = crc;
        b += 1;
    }
    table
};

/// Unitree's word-wise CRC-32 over `words`, as described in the module
/// docs. Computed a byte at a time over each word's big-endian bytes with
/// a table, which gives the same value as Unitree's bit loop (kept below
/// as the definition and checked against it) faster: `fill_crc` went from
/// 11.8 to 4.7 µs on a LowCmd and from 20.6 to 7.6 µs on a LowState
/// (`examples/crc_speed.rs`, AMD EPYC, other work running), a noticeable
/// part of a 1 kHz loop's budget; writing the C layout is most of the rest.
pub fn unitree_crc32(words: impl IntoIterator<Item = u32>) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for word in words {
        for byte in word.to_be_bytes() {
            crc = (crc << 8) ^ TABLE[((crc >> 24) as u8 ^ byte) as usize];
        }
    }
    crc
}

/// The checksum as Unitree's SDK writes it: each word fed in most
/// significant bit first.
#[cfg(test)]
pub(crate) fn unitree_crc32_bitwise(words: impl IntoIterator<Item = u32>) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for word in words {
        for bit in (0..32).rev() {
            let top = crc & 0x8000_0000 != 0;
            crc <<= 1;
            if top {
                crc ^= POLY;
            }
            if (word >> bit) & 1 != 0 {
                crc ^= POLY;
            }
        }
    }
    crc
}

/// The CRC of a C-layout buffer whose last 4 bytes are the `crc` field.
fn crc_of_c_layout(c: &[u8]) -> u32 {
    let covered = &c[..c.len() - 4];
    unitree_crc32(
        covered
            .chunks_exact(4)
            .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]])),
    )
}

/// `compute_crc`, `fill_crc` and `crc_ok` for a message whose last field is
/// its CRC over the rest of its C layout (LowCmd and LowState).
macro_rules! crc_protected {
    ($msg:ty) => {
        impl $msg {
            /// The CRC this message should carry (the current `crc` is ignored).
            pub fn compute_crc(&self) -> u32 {
                let mut c = [0u8; <$msg as Message>::C_SIZE];
                self.write_c_layout(&mut c)
                    .expect("a C_SIZE buffer holds the C layout");
                crc_of_c_layout(&c)
            }

            /// Sets `crc`; call it after the last change and before encoding
            /// (a controller's LowCmd, a simulator's LowState).
            pub fn fill_crc(&mut self) {
                self.crc = self.compute_crc();
            }

            /// Whether `crc` matches the rest of the message. Not every
            /// LowState publisher sets it (unitree_mujoco's Python bridge
            /// leaves it zero).
            pub fn crc_ok(&self) -> bool {
                self.crc == self.compute_crc()
            }
        }
    };
}

crc_protected!(LowCmd);
crc_protected!(LowState);

#[cfg(test)]
mod table_tests {
    use super::*;

    #[test]
    fn table_equals_the_bit_loop() {
        let mut x = 0x1234_5678u32;
        for len in [0usize, 1, 5, 202, 294] {
            let words: Vec<u32> = (0..len)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 17;
                    x ^= x << 5;
                    x
                })
                .collect();
            assert_eq!(
                unitree_crc32(words.iter().copied()),
                unitree_crc32_bitwise(words.iter().copied()),
                "{len} words"
            );
        }
        // CRC-32/MPEG-2's check value: "123456789" is not a whole number of
        // words, so check the byte table on it directly.
        let mut crc = 0xFFFF_FFFFu32;
        for &b in b"123456789" {
            crc = (crc << 8) ^ TABLE[((crc >> 24) as u8 ^ b) as usize];
        }
        assert_eq!(crc, 0x0376_E6E7);
    }
}
