//! CRC-32/ISO-HDLC, the CRC of Ethernet, zlib and PNG (polynomial 0x04C11DB7, reflected,
//! initial value and final XOR 0xFFFFFFFF; check value 0xCBF43926 for "123456789": Koopman,
//! "32-bit cyclic redundancy codes for Internet applications", DSN 2002, and the CRC catalogue
//! of R. Williams' "A painless guide to CRC error detection algorithms", section 15). Every
//! burst error of up to 32 bits and every odd number of bit errors is detected, and any 1-3
//! bit errors in a frame of up to 11,450 bytes (Hamming distance 4), which covers the
//! largest frame of the link ([`super::MAX_FRAME`]).
//!
//! Byte-wise with a 256-entry table built at compile time (1 kB of read-only data, in flash
//! on the Cortex-M7): about 8 instructions per byte, against some 40 bit by bit.

/// The reflected polynomial.
const POLY: u32 = 0xEDB8_8320;

const fn table() -> [u32; 256] {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 { (c >> 1) ^ POLY } else { c >> 1 };
            k += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
}

static TABLE: [u32; 256] = table();

/// A CRC in progress: [`Crc32::update`] with each part of the message, then [`Crc32::finish`].
#[derive(Clone, Copy, Debug)]
pub struct Crc32(u32);

impl Crc32 {
    pub const fn new() -> Self {
        Crc32(0xFFFF_FFFF)
    }

    pub fn update(mut self, bytes: &[u8]) -> Self {
        for &b in bytes {
            self.0 = TABLE[((self.0 ^ u32::from(b)) & 0xFF) as usize] ^ (self.0 >> 8);
        }
        self
    }

    pub fn finish(self) -> u32 {
        self.0 ^ 0xFFFF_FFFF
    }
}

impl Default for Crc32 {
    fn default() -> Self {
        Self::new()
    }
}

/// The CRC-32 of `bytes`.
pub fn crc32(bytes: &[u8]) -> u32 {
    Crc32::new().update(bytes).finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same CRC bit by bit, straight from the definition (no table).
    fn bitwise(bytes: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in bytes {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 != 0 { (c >> 1) ^ POLY } else { c >> 1 };
            }
        }
        !c
    }

    /// The catalogue's check value, and the empty message.
    #[test]
    fn check_value_of_the_catalogue() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
        // zlib.crc32(b"The quick brown fox jumps over the lazy dog") in Python.
        assert_eq!(
            crc32(b"The quick brown fox jumps over the lazy dog"),
            0x414F_A339
        );
    }

    /// The table-driven CRC equals the bit-by-bit one, and a message in parts equals the
    /// message whole.
    #[test]
    fn table_equals_bitwise_and_parts_equal_the_whole() {
        let mut x = 0x1234_5678u32;
        let msg: Vec<u8> = (0..1500)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                x as u8
            })
            .collect();
        for n in [0, 1, 7, 64, 359, 1500] {
            assert_eq!(crc32(&msg[..n]), bitwise(&msg[..n]), "length {n}");
        }
        let parts = Crc32::new()
            .update(&msg[..5])
            .update(&msg[5..700])
            .update(&msg[700..]);
        assert_eq!(parts.finish(), crc32(&msg));
    }
}
