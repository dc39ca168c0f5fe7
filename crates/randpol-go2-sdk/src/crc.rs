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

/// Unitree's word-wise CRC-32 over `words`, as described in the module
/// docs.
pub fn unitree_crc32(words: impl IntoIterator<Item = u32>) -> u32 {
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
