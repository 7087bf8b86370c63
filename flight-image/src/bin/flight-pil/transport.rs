//! Where the link's bytes go: the virtual time base's named pipes (semihosting chunks,
//! `flight_image::link::chunk`) when the host made them, else the UART (real time base).
//! The image looks for the pipes at boot: the host decides the time base by making them or
//! not, and tells it again in [`Arm::time_base`], which the image checks.

use crate::platform;
use crate::semihosting::{File, MODE_READ_BINARY, MODE_WRITE_BINARY};
use core::sync::atomic::{AtomicUsize, Ordering};
use flight_image::link::chunk::{ChunkHeader, CHUNK_THREAD, CHUNK_TICK, RX_PIPE, TX_PIPE};
use flight_image::link::TIME_BASE_REAL;
use flight_image::link::TIME_BASE_VIRTUAL;
use flight_image::link::{encode, frame_len, FrameReader, Payload};
use flight_image::record::{bytes_of, from_bytes};

/// The pipes' semihosting handles (0: the UART is the link).
static RX: AtomicUsize = AtomicUsize::new(0);
static TX: AtomicUsize = AtomicUsize::new(0);

/// Bytes of a chunk's header.
pub const CHUNK_HEADER: usize = core::mem::size_of::<ChunkHeader>();

/// Open the link: the pipes if the host made them, else the UART. Returns the time base.
pub fn open() -> u32 {
    let rx = File::open(RX_PIPE, MODE_READ_BINARY);
    let tx = File::open(TX_PIPE, MODE_WRITE_BINARY);
    match (rx, tx) {
        (Some(rx), Some(tx)) => {
            RX.store(rx.into_raw(), Ordering::Relaxed);
            TX.store(tx.into_raw(), Ordering::Relaxed);
            TIME_BASE_VIRTUAL
        }
        _ => {
            platform::uart::init();
            TIME_BASE_REAL
        }
    }
}

pub fn is_virtual() -> bool {
    RX.load(Ordering::Relaxed) != 0
}

/// Send `buf[CHUNK_HEADER..CHUNK_HEADER + len]`, bytes already framed: one chunk (its header
/// written into the first `CHUNK_HEADER` bytes of `buf`, stamped with the clock now and the
/// deadline of the tick it answers, `None` from the thread) or the UART.
pub fn send(buf: &mut [u8], len: usize, deadline_ns: Option<u64>) -> Result<(), &'static [u8]> {
    if is_virtual() {
        let head = ChunkHeader {
            len: len as u32,
            origin: if deadline_ns.is_some() {
                CHUNK_TICK
            } else {
                CHUNK_THREAD
            },
            deadline_ns: deadline_ns.unwrap_or(0),
            clock_ns: platform::clock_ns(),
        };
        buf[..CHUNK_HEADER].copy_from_slice(bytes_of(&head));
        File::borrow_raw(TX.load(Ordering::Relaxed)).write(&buf[..CHUNK_HEADER + len])
    } else {
        platform::uart::write(&buf[CHUNK_HEADER..CHUNK_HEADER + len]);
        Ok(())
    }
}

/// Frame `payload` with sequence number `seq` and send it (the boot exchange, `Final`). Out
/// of line: its buffer is on the stack only during the call.
#[inline(never)]
pub fn send_frame<T: Payload>(seq: u32, payload: &T) -> Result<(), &'static [u8]> {
    let mut buf = [0u8; 256];
    let n = encode(seq, payload, &mut buf[CHUNK_HEADER..])
        .ok_or(b"flight-pil: frame too long\n\0".as_slice())?;
    send(&mut buf, n, None)
}

/// Read one chunk and push its bytes into `reader`, `each` called with every frame it
/// completes (virtual time base only: this blocks until the host writes the chunk).
pub fn read_chunk<const CAP: usize>(
    reader: &mut FrameReader<CAP>,
    mut each: impl FnMut(&FrameReader<CAP>, flight_image::link::FrameHead),
) -> Result<(), &'static [u8]> {
    let rx = File::borrow_raw(RX.load(Ordering::Relaxed));
    let mut head = [0u8; CHUNK_HEADER];
    rx.read_exact(&mut head)?;
    let head: ChunkHeader = from_bytes(&head).ok_or(b"flight-pil: chunk\n\0".as_slice())?;
    let mut left = head.len as usize;
    let mut piece = [0u8; 128];
    while left > 0 {
        let n = left.min(piece.len());
        rx.read_exact(&mut piece[..n])?;
        reader.push_slice(&piece[..n], &mut each);
        left -= n;
    }
    Ok(())
}

/// Wait until `reader` holds the host's next frame of kind `T` (boot exchange; frames of other
/// kinds are dropped): chunks on the virtual time base, the UART polled on the real one. The
/// caller then takes the payload with `reader.payload()`, where it wants it (an `Arm` is 1.4
/// kB: returned through `Option`s, its copies were most of arming's stack).
pub fn wait_for<T: Payload, const CAP: usize>(
    reader: &mut FrameReader<CAP>,
) -> Result<(), &'static [u8]> {
    loop {
        if is_virtual() {
            let mut seen = false;
            read_chunk(reader, |_, h| seen |= h.kind == T::KIND)?;
            // A chunk carries one frame in the boot exchange: the reader still holds it.
            if seen && reader.payload_kind() == Some(T::KIND) {
                return Ok(());
            }
        } else if let Some(b) = platform::uart::read_byte() {
            if reader.push(b).is_some_and(|h| h.kind == T::KIND) {
                return Ok(());
            }
        }
    }
}

const _: () = assert!(frame_len::<flight_image::link::Final>() + CHUNK_HEADER <= 256);
