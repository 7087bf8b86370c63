//! CRC-32/ISO-HDLC, the CRC of Ethernet, zlib and PNG (polynomial 0x04C11DB7, reflected,
//! initial value and final XOR 0xFFFFFFFF; check value 0xCBF43926 for "123456789": Koopman,
//! "32-bit cyclic redundancy codes for Internet applications", DSN 2002, and the CRC catalogue
//! of R. Williams' "A painless guide to CRC error detection algorithms", section 15). Every
//! burst error of up to 32 bits and every odd number of bit errors is detected, and any 1-3
//! bit errors in a frame of up to 11,450 bytes (Hamming distance 4), which covers the
//! largest frame of the link ([`super::MAX_FRAME`]).
//!
//! Slicing by 8 (Kounavis and Berry, "A systematic approach to building high performance
//! software-based CRC generators", ISCC 2005): eight 256-entry tables built at compile time (8
//! kB of read-only data, in flash on the Cortex-M7), eight bytes per step, then byte by byte.
//! It is the command task's largest cost after the law itself (a state frame in, a command
//! frame out each tick): some 2 instructions per byte against 7-8 with one table, 40 bit by
//! bit.

/// The reflected polynomial.
const POLY: u32 = 0xEDB8_8320;

const fn tables() -> [[u32; 256]; 8] {
    let mut t = [[0u32; 256]; 8];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 { (c >> 1) ^ POLY } else { c >> 1 };
            k += 1;
        }
        t[0][i] = c;
        i += 1;
    }
    let mut s = 1;
    while s < 8 {
        let mut i = 0;
        while i < 256 {
            let prev = t[s - 1][i];
            t[s][i] = (prev >> 8) ^ t[0][(prev & 0xFF) as usize];
            i += 1;
        }
        s += 1;
    }
    t
}

static TABLES: [[u32; 256]; 8] = tables();

/// A CRC in progress: [`Crc32::update`] with each part of the message, then [`Crc32::finish`].
#[derive(Clone, Copy, Debug)]
pub struct Crc32(u32);

impl Crc32 {
    pub const fn new() -> Self {
        Crc32(0xFFFF_FFFF)
    }

    pub fn update(mut self, bytes: &[u8]) -> Self {
        let t = &TABLES;
        let mut c = self.0;
        let mut words = bytes.chunks_exact(8);
        for w in &mut words {
            let one = u32::from_le_bytes([w[0], w[1], w[2], w[3]]) ^ c;
            let two = u32::from_le_bytes([w[4], w[5], w[6], w[7]]);
            c = t[7][(one & 0xFF) as usize]
                ^ t[6][((one >> 8) & 0xFF) as usize]
                ^ t[5][((one >> 16) & 0xFF) as usize]
                ^ t[4][(one >> 24) as usize]
                ^ t[3][(two & 0xFF) as usize]
                ^ t[2][((two >> 8) & 0xFF) as usize]
                ^ t[1][((two >> 16) & 0xFF) as usize]
                ^ t[0][(two >> 24) as usize];
        }
        for &b in words.remainder() {
            c = t[0][((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8);
        }
        self.0 = c;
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

    /// The sliced CRC equals the bit-by-bit one at every length (every remainder of the eight-
    /// byte steps), and a message in parts equals the message whole.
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
        for n in (0..40).chain([64, 359, 1500]) {
            assert_eq!(crc32(&msg[..n]), bitwise(&msg[..n]), "length {n}");
        }
        let parts = Crc32::new()
            .update(&msg[..5])
            .update(&msg[5..700])
            .update(&msg[700..]);
        assert_eq!(parts.finish(), crc32(&msg));
    }
}
