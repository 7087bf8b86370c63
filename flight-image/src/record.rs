//! Plain-number records that cross a boundary as bytes (files by semihosting, frames on the
//! link): `repr(C)` structs of fixed-width integer and float fields with explicit padding, so
//! that every field has the same size and offset on the Cortex-M7, the A53 and the host
//! (little-endian on all three), and every byte pattern is a value.

/// The plain-number records of this crate.
///
/// # Safety
/// Only for `repr(C)` types of integer and float fields (and arrays and records of them) with
/// no implicit padding: every byte is initialised and every byte pattern is a value.
pub unsafe trait Record: Copy {}

/// The bytes of a record.
pub fn bytes_of<T: Record>(r: &T) -> &[u8] {
    // SAFETY: T: Record, so every byte of it is initialised.
    unsafe { core::slice::from_raw_parts(r as *const T as *const u8, core::mem::size_of::<T>()) }
}

/// A record from its bytes (`None` if `b` is too short).
pub fn from_bytes<T: Record>(b: &[u8]) -> Option<T> {
    if b.len() < core::mem::size_of::<T>() {
        return None;
    }
    // SAFETY: long enough; T: Record, so every byte pattern is a value of T.
    Some(unsafe { core::ptr::read_unaligned(b.as_ptr() as *const T) })
}

/// A record of all-zero bytes (a value of every [`Record`]).
pub fn zeroed<T: Record>() -> T {
    // SAFETY: T: Record, so the all-zero pattern is a value of T.
    unsafe { core::mem::zeroed() }
}
