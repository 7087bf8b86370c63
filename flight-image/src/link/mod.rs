//! The framed binary link between the flight image on an emulated processor and the host
//! that closes the loop with the plant (issue 24, processor in the loop). One definition for
//! both ends: the image (`src/bin/flight-pil/`) and the host (`pil` of the host tools, the
//! relay) encode and decode with this module.
//!
//! A frame, little-endian:
//!
//! | bytes | field |
//! |---|---|
//! | 4 | sync word 1A CF FC 1D (the CCSDS attached sync marker, CCSDS 131.0-B) |
//! | 1 | kind ([`Kind`]) |
//! | 1 | version ([`LINK_VERSION`]) |
//! | 2 | payload length, bytes |
//! | 4 | the sender's frame sequence number (1, 2, ... per direction; a gap is a lost frame) |
//! | n | payload: the record of its kind ([`records`]) |
//! | 4 | CRC-32 ([`crc`]) of kind, version, length, sequence number and payload |
//!
//! A receiver that meets a bad CRC, an unknown kind or version, or a length the kind does not
//! have drops the frame's first byte and looks for the next sync word ([`FrameReader`]), so a
//! corrupted or truncated frame costs that frame only. The payloads carry the plant's tick:
//! a state its own, a command the tick of the state it answers.
//!
//! Two transports carry the bytes. Real time base: a UART (QEMU character device to a socket),
//! a plain byte stream. Virtual time base: semihosting file I/O on two named pipes, a
//! [`chunk::ChunkHeader`] before the bytes of each tick (`chunk`).

pub mod chunk;
pub mod crc;
pub mod records;

use crate::record::{bytes_of, from_bytes, Record};
use core::mem::size_of;
pub use records::*;

/// The sync word that starts every frame.
pub const SYNC: [u8; 4] = [0x1A, 0xCF, 0xFC, 0x1D];
/// The frame layout and the records of this module; a receiver refuses other versions.
pub const LINK_VERSION: u8 = 2;
/// Bytes before the payload, and after it.
pub const HEADER: usize = 12;
pub const TRAILER: usize = 4;

/// What a frame carries, and which way.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    /// Image -> host: [`Hello`].
    Hello = 1,
    /// Host -> image: [`Arm`].
    Arm = 2,
    /// Image -> host: [`Ready`].
    Ready = 3,
    /// Host -> image: [`Start`].
    Start = 4,
    /// Host -> image: [`State`].
    State = 5,
    /// Image -> host: [`Command`].
    Command = 6,
    /// Host -> image: [`Stop`].
    Stop = 7,
    /// Image -> host: [`Final`].
    Final = 8,
}

impl Kind {
    pub fn from_code(code: u8) -> Option<Kind> {
        Some(match code {
            1 => Kind::Hello,
            2 => Kind::Arm,
            3 => Kind::Ready,
            4 => Kind::Start,
            5 => Kind::State,
            6 => Kind::Command,
            7 => Kind::Stop,
            8 => Kind::Final,
            _ => return None,
        })
    }

    /// The payload length of the kind.
    pub fn payload_len(self) -> usize {
        match self {
            Kind::Hello => size_of::<Hello>(),
            Kind::Arm => size_of::<Arm>(),
            Kind::Ready => size_of::<Ready>(),
            Kind::Start => size_of::<Start>(),
            Kind::State => size_of::<State>(),
            Kind::Command => size_of::<Command>(),
            Kind::Stop => size_of::<Stop>(),
            Kind::Final => size_of::<Final>(),
        }
    }
}

/// A payload record and its kind.
pub trait Payload: Record {
    const KIND: Kind;
}

macro_rules! payloads {
    ($($t:ident),*) => {$(impl Payload for $t { const KIND: Kind = Kind::$t; })*};
}
payloads!(Hello, Arm, Ready, Start, State, Command, Stop, Final);

/// Bytes of a frame carrying `T`.
pub const fn frame_len<T: Payload>() -> usize {
    HEADER + size_of::<T>() + TRAILER
}

/// The longest frame of the link (an [`Arm`]).
pub const MAX_FRAME: usize = frame_len::<Arm>();
/// The longest frame the host sends once armed (a [`State`]): the image's receive buffer
/// while it flies.
pub const MAX_FLIGHT_RX_FRAME: usize = frame_len::<State>();
/// The longest frame the image sends once armed (a [`Command`] or [`Final`]).
pub const MAX_FLIGHT_TX_FRAME: usize = frame_len::<Command>();

const _: () = assert!(frame_len::<Final>() <= MAX_FLIGHT_TX_FRAME);
const _: () = assert!(frame_len::<Stop>() <= MAX_FLIGHT_RX_FRAME);
const _: () = assert!(frame_len::<Start>() <= MAX_FLIGHT_RX_FRAME);

/// Write the frame of `payload` with sequence number `seq` into `out`; its length, or `None`
/// when `out` is too short.
pub fn encode<T: Payload>(seq: u32, payload: &T, out: &mut [u8]) -> Option<usize> {
    let n = frame_len::<T>();
    let out = out.get_mut(..n)?;
    let len = size_of::<T>() as u16;
    out[..4].copy_from_slice(&SYNC);
    out[4] = T::KIND as u8;
    out[5] = LINK_VERSION;
    out[6..8].copy_from_slice(&len.to_le_bytes());
    out[8..12].copy_from_slice(&seq.to_le_bytes());
    out[HEADER..n - TRAILER].copy_from_slice(bytes_of(payload));
    let crc = crc::crc32(&out[4..n - TRAILER]);
    out[n - TRAILER..].copy_from_slice(&crc.to_le_bytes());
    Some(n)
}

/// A frame [`FrameReader`] accepted: its kind and sequence number (the payload stays in the
/// reader until the next byte is pushed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameHead {
    pub kind: Kind,
    pub seq: u32,
}

/// What a [`FrameReader`] refused, since it was made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReaderCounts {
    pub frames: u32,
    pub crc_errors: u32,
    /// Bytes dropped while looking for a sync word (a refused frame's bytes among them).
    pub bytes_skipped: u32,
    /// Headers with an unknown kind or version, or a length not the kind's.
    pub refused: u32,
}

/// Frames out of a byte stream, into a buffer of `CAP` bytes (frames longer than that are
/// refused): push bytes one at a time; a complete frame with a good CRC comes out of
/// [`Self::push`], and its payload is read with [`Self::payload`] before the next push.
///
/// A byte costs a store and a comparison until the frame reaches the next point where there
/// is something to check (each byte of the sync word, the end of the header, the end of the
/// frame), so that the command task pays a few instructions per received byte.
pub struct FrameReader<const CAP: usize> {
    buf: [u8; CAP],
    /// Bytes held in `buf`: a prefix of a frame, from its sync word.
    n: usize,
    /// The next look comes when `n` reaches this.
    need: usize,
    /// `buf` holds a whole accepted frame (cleared by the next push).
    complete: bool,
    counts: ReaderCounts,
}

impl<const CAP: usize> FrameReader<CAP> {
    pub const fn new() -> Self {
        FrameReader {
            buf: [0; CAP],
            n: 0,
            need: 1,
            complete: false,
            counts: ReaderCounts {
                frames: 0,
                crc_errors: 0,
                bytes_skipped: 0,
                refused: 0,
            },
        }
    }

    pub fn counts(&self) -> ReaderCounts {
        self.counts
    }

    /// Take one byte; the frame it completes, if any.
    #[inline]
    pub fn push(&mut self, byte: u8) -> Option<FrameHead> {
        if self.complete {
            self.complete = false;
            self.n = 0;
            self.need = 1;
        }
        if self.n < CAP {
            self.buf[self.n] = byte;
            self.n += 1;
        }
        if self.n < self.need {
            return None;
        }
        self.settle()
    }

    /// Take `bytes` (the same as a [`Self::push`] of each, a copy at a time up to the next
    /// point to check); `each` is called with every frame they complete, whose payload
    /// [`Self::payload`] reads during the call.
    pub fn push_slice(&mut self, mut bytes: &[u8], mut each: impl FnMut(&Self, FrameHead)) {
        while !bytes.is_empty() {
            if self.complete {
                self.complete = false;
                self.n = 0;
                self.need = 1;
            }
            let take = self.need.saturating_sub(self.n).clamp(1, bytes.len());
            let take = take.min(CAP - self.n);
            if take == 0 {
                // A full buffer always settles (every `need` fits): unreachable, but never
                // loop on it.
                bytes = &bytes[1..];
                continue;
            }
            self.buf[self.n..self.n + take].copy_from_slice(&bytes[..take]);
            self.n += take;
            bytes = &bytes[take..];
            if self.n >= self.need {
                if let Some(h) = self.settle() {
                    each(self, h);
                }
            }
        }
    }

    /// The kind of the complete frame the reader holds, if it holds one.
    pub fn payload_kind(&self) -> Option<Kind> {
        if self.complete {
            Kind::from_code(self.buf[4])
        } else {
            None
        }
    }

    /// The payload of the frame [`Self::push`] just returned, as `T` (`None` if the frame is
    /// of another kind).
    pub fn payload<T: Payload>(&self) -> Option<T> {
        if !self.complete || self.buf[4] != T::KIND as u8 {
            return None;
        }
        from_bytes(&self.buf[HEADER..HEADER + size_of::<T>()])
    }

    /// Drop bytes that cannot start a frame; check a frame that is complete.
    fn settle(&mut self) -> Option<FrameHead> {
        loop {
            match self.examine() {
                Examined::NeedMore(need) => {
                    self.need = need;
                    return None;
                }
                Examined::Drop => self.drop_first(),
                Examined::Accept(head) => {
                    self.counts.frames += 1;
                    self.complete = true;
                    return Some(head);
                }
            }
        }
    }

    fn examine(&mut self) -> Examined {
        let n = self.n;
        let sync = n.min(SYNC.len());
        if self.buf[..sync] != SYNC[..sync] {
            return Examined::Drop;
        }
        if n < HEADER {
            return Examined::NeedMore(if n < SYNC.len() { n + 1 } else { HEADER });
        }
        let len = usize::from(u16::from_le_bytes([self.buf[6], self.buf[7]]));
        let kind = Kind::from_code(self.buf[4]);
        let fits = HEADER + len + TRAILER <= CAP;
        if self.buf[5] != LINK_VERSION || kind.is_none_or(|k| k.payload_len() != len) || !fits {
            self.counts.refused += 1;
            return Examined::Drop;
        }
        let end = HEADER + len;
        if n < end + TRAILER {
            return Examined::NeedMore(end + TRAILER);
        }
        let crc = u32::from_le_bytes([
            self.buf[end],
            self.buf[end + 1],
            self.buf[end + 2],
            self.buf[end + 3],
        ]);
        if crc::crc32(&self.buf[4..end]) != crc {
            self.counts.crc_errors += 1;
            return Examined::Drop;
        }
        let seq = u32::from_le_bytes([self.buf[8], self.buf[9], self.buf[10], self.buf[11]]);
        match kind {
            Some(kind) => Examined::Accept(FrameHead { kind, seq }),
            None => Examined::Drop,
        }
    }

    /// Drop the first byte held and those after it up to the next place a sync word could
    /// start (one shift, so a refused frame costs a pass over its bytes, not one per byte).
    fn drop_first(&mut self) {
        let n = self.n;
        let starts = |i: usize| {
            let m = (n - i).min(SYNC.len());
            self.buf[i..i + m] == SYNC[..m]
        };
        let next = (1..n).find(|&i| starts(i)).unwrap_or(n);
        self.buf.copy_within(next..n, 0);
        self.n = n - next;
        self.counts.bytes_skipped += next as u32;
    }
}

impl<const CAP: usize> Default for FrameReader<CAP> {
    fn default() -> Self {
        Self::new()
    }
}

enum Examined {
    /// Look again when this many bytes are held.
    NeedMore(usize),
    Drop,
    Accept(FrameHead),
}

/// Sequence-number bookkeeping of one direction: frames missing between two received ones.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SeqTracker {
    last: Option<u32>,
}

impl SeqTracker {
    pub const fn new() -> Self {
        SeqTracker { last: None }
    }

    /// A frame with sequence number `seq` arrived: how many were missed before it (a number
    /// at or below the last one, a restarted sender, counts none).
    pub fn note(&mut self, seq: u32) -> u32 {
        let missed = match self.last {
            Some(last) if seq > last => seq - last - 1,
            _ => 0,
        };
        self.last = Some(seq);
        missed
    }
}

#[cfg(test)]
mod tests;
