//! The virtual time base's transport: the bytes that cross the link in one control tick, as
//! one chunk on a named pipe, read and written by the image with semihosting (SYS_READ,
//! SYS_WRITE). Under QEMU `-icount` a semihosting call takes no virtual time however long the
//! host takes to answer it, so the exchange is instantaneous for the image and the plant runs
//! in lock-step with the image's clock:
//!
//! - at each tick interrupt the image reads one chunk from [`RX_PIPE`]: the bytes that arrived
//!   since the last tick (a state frame; nothing when the link is down; damaged bytes when the
//!   host corrupts them), and feeds them to its frame reader as a UART's bytes would be;
//! - it writes one chunk to [`TX_PIPE`] before the tick is over: the bytes it sent (a command
//!   frame, or none), stamped with its clock at the write, which the host compares with the
//!   next tick's time (the deadline).
//!
//! Before the command task starts (boot, arming) the image writes a chunk per frame it sends
//! and reads a chunk when it waits for one; the host answers each.

use crate::record::Record;

/// Host -> image pipe (in QEMU's working directory).
pub const RX_PIPE: &str = "pil-rx.fifo";
/// Image -> host pipe.
pub const TX_PIPE: &str = "pil-tx.fifo";

/// Before the bytes of a chunk.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ChunkHeader {
    /// Bytes that follow.
    pub len: u32,
    /// Image -> host: [`CHUNK_TICK`] for the chunk of a tick interrupt, [`CHUNK_THREAD`] for
    /// one the thread wrote (boot, `Final`). Host -> image: 0.
    pub origin: u32,
    /// Image -> host, a tick's chunk: the tick's deadline, image clock ns (0 otherwise).
    pub deadline_ns: u64,
    /// Image -> host: the image's clock when it wrote the chunk, ns. Host -> image: 0.
    pub clock_ns: u64,
}

/// `ChunkHeader::origin`.
pub const CHUNK_THREAD: u32 = 1;
pub const CHUNK_TICK: u32 = 2;

/// The most bytes a chunk carries (a host -> image chunk: one [`super::MAX_FRAME`] at most).
pub const MAX_CHUNK: usize = super::MAX_FRAME;

const _: () = assert!(core::mem::size_of::<ChunkHeader>() == 24);
// SAFETY: repr(C) of u32, u32, u64, u64: no padding.
unsafe impl Record for ChunkHeader {}
