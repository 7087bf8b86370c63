//! The link's codec against its own definition: a frame decodes to what was encoded, any
//! damaged frame is refused and counted while the frames around it still come through.

use super::*;
use crate::record::zeroed;

fn state(tick: u64) -> State {
    let mut s: State = zeroed();
    s.tick = tick;
    s.t = tick as f64 * 1e-3;
    for (i, v) in s.x.iter_mut().enumerate() {
        *v = (tick as f64 + 1.0) * (i as f64 - 19.5) * 1e-3;
    }
    s
}

fn frame_of<T: Payload>(seq: u32, p: &T) -> Vec<u8> {
    let mut b = vec![0u8; frame_len::<T>()];
    assert_eq!(encode(seq, p, &mut b), Some(b.len()));
    b
}

/// Everything `bytes` yields through a reader: (kind, seq, the state's tick if a state).
fn read_all<const CAP: usize>(r: &mut FrameReader<CAP>, bytes: &[u8]) -> Vec<(Kind, u32, u64)> {
    let mut out = Vec::new();
    for &b in bytes {
        if let Some(h) = r.push(b) {
            let tick = r.payload::<State>().map_or(u64::MAX, |s| s.tick);
            out.push((h.kind, h.seq, tick));
        }
    }
    out
}

/// The frame layout of the module notes, byte by byte, and the CRC over kind .. payload.
#[test]
fn frame_layout_is_the_documented_one() {
    let s = state(7);
    let f = frame_of(42, &s);
    assert_eq!(f.len(), 12 + 344 + 4);
    assert_eq!(&f[..4], &[0x1A, 0xCF, 0xFC, 0x1D]);
    assert_eq!(f[4], 5);
    assert_eq!(f[5], LINK_VERSION);
    assert_eq!(u16::from_le_bytes([f[6], f[7]]), 344);
    assert_eq!(u32::from_le_bytes([f[8], f[9], f[10], f[11]]), 42);
    assert_eq!(u64::from_le_bytes(f[12..20].try_into().unwrap()), 7);
    let crc = u32::from_le_bytes(f[356..360].try_into().unwrap());
    assert_eq!(crc, crc::crc32(&f[4..356]));
    assert!(encode(1, &s, &mut [0u8; 359]).is_none());
}

/// Frames of every kind come out whole, in order, with their sequence numbers, out of one
/// stream with noise between them.
#[test]
fn frames_round_trip_through_a_noisy_stream() {
    let mut stream = vec![0x00, 0x1A, 0xCF, 0x55];
    let hello = Hello {
        target: TARGET_CORTEX_M7,
        link_version: u32::from(LINK_VERSION),
        clock_ns: 123,
        since_reset_ns: 456,
        static_bytes: 789,
    };
    stream.extend(frame_of(1, &hello));
    stream.extend([0xFF; 9]);
    stream.extend(frame_of(2, &state(3)));
    stream.extend(frame_of(3, &state(4)));
    let mut r = FrameReader::<MAX_FRAME>::new();
    let mut got = Vec::new();
    for &b in &stream {
        if let Some(h) = r.push(b) {
            if h.kind == Kind::Hello {
                assert_eq!(r.payload::<Hello>(), Some(hello));
                assert_eq!(r.payload::<State>(), None);
            }
            got.push((h.kind, h.seq));
        }
    }
    assert_eq!(got, [(Kind::Hello, 1), (Kind::State, 2), (Kind::State, 3)]);
    let c = r.counts();
    assert_eq!((c.frames, c.crc_errors, c.bytes_skipped), (3, 0, 4 + 9));
}

/// Any one flipped bit of a frame is caught: the frame is refused (by its CRC, or its header
/// no longer parses) and the next frame still comes through.
#[test]
fn every_single_bit_error_is_refused_and_the_next_frame_survives() {
    let good = frame_of(10, &state(10));
    let next = frame_of(11, &state(11));
    for bit in 0..good.len() * 8 {
        let mut bad = good.clone();
        bad[bit / 8] ^= 1 << (bit % 8);
        let mut stream = bad;
        stream.extend(&next);
        let mut r = FrameReader::<MAX_FLIGHT_RX_FRAME>::new();
        let got = read_all(&mut r, &stream);
        assert_eq!(got, [(Kind::State, 11, 11)], "bit {bit}");
        let c = r.counts();
        let in_payload_or_crc = bit >= 8 * HEADER;
        if in_payload_or_crc {
            assert_eq!(c.crc_errors, 1, "bit {bit}");
        }
        assert_eq!(c.frames, 1);
    }
}

/// Bursts of up to 32 damaged bits are refused too (CRC-32 detects every burst that short),
/// and a truncated frame followed by a good one costs the truncated one only.
#[test]
fn bursts_and_truncation_are_refused() {
    let good = frame_of(5, &state(5));
    let next = frame_of(6, &state(6));
    for start in (8 * HEADER..good.len() * 8 - 32).step_by(37) {
        let mut bad = good.clone();
        for bit in start..start + 32 {
            bad[bit / 8] ^= 1 << (bit % 8);
        }
        let mut stream = bad;
        stream.extend(&next);
        let mut r = FrameReader::<MAX_FLIGHT_RX_FRAME>::new();
        assert_eq!(read_all(&mut r, &stream), [(Kind::State, 6, 6)]);
        assert_eq!(r.counts().crc_errors, 1);
    }
    for cut in [1, 5, 12, 100, good.len() - 1] {
        let mut stream = good[..cut].to_vec();
        stream.extend(&next);
        let mut r = FrameReader::<MAX_FLIGHT_RX_FRAME>::new();
        assert_eq!(
            read_all(&mut r, &stream),
            [(Kind::State, 6, 6)],
            "cut {cut}"
        );
    }
}

/// A frame too long for the reader's buffer, or of an unknown kind or version, is refused
/// before its CRC is read.
#[test]
fn frames_the_reader_cannot_take_are_refused() {
    let arm: Arm = zeroed();
    let mut r = FrameReader::<MAX_FLIGHT_RX_FRAME>::new();
    let mut stream = frame_of(1, &arm);
    stream.extend(frame_of(2, &state(2)));
    assert_eq!(read_all(&mut r, &stream), [(Kind::State, 2, 2)]);
    assert_eq!(r.counts().refused, 1);

    let mut wrong_version = frame_of(3, &state(3));
    wrong_version[5] = LINK_VERSION + 1;
    let mut unknown_kind = frame_of(4, &state(4));
    unknown_kind[4] = 99;
    let mut r = FrameReader::<MAX_FLIGHT_RX_FRAME>::new();
    let mut stream = wrong_version;
    stream.extend(unknown_kind);
    stream.extend(frame_of(5, &state(5)));
    assert_eq!(read_all(&mut r, &stream), [(Kind::State, 5, 5)]);
    assert_eq!(r.counts().refused, 2);
}

#[test]
fn sequence_gaps_are_counted() {
    let mut t = SeqTracker::default();
    assert_eq!(t.note(1), 0);
    assert_eq!(t.note(2), 0);
    assert_eq!(t.note(5), 2);
    // A restarted sender starts again at 1: no gap.
    assert_eq!(t.note(1), 0);
    assert_eq!(t.note(2), 0);
}

/// The C configuration survives the link's explicit-padding copy.
#[test]
fn configuration_round_trips() {
    let mut c = core::mem::MaybeUninit::uninit();
    // SAFETY: a pointer to writable memory for one Sms20Config.
    let code = unsafe { crate::sms20_config_paper(c.as_mut_ptr(), crate::SMS20_LAW_LQR) };
    assert_eq!(code, crate::SMS20_OK);
    // SAFETY: sms20_config_paper succeeded, so it wrote the struct.
    let c = unsafe { c.assume_init() };
    let l = LinkConfig::from(&c);
    assert_eq!(crate::Sms20Config::from(&l), c);
}

/// Pushing a stream as slices of any size gives the frames and counts of pushing it byte by
/// byte.
#[test]
fn slices_read_as_bytes_do() {
    let mut stream = vec![0x1A, 0x00];
    stream.extend(frame_of(1, &state(1)));
    let mut bad = frame_of(2, &state(2));
    bad[100] ^= 4;
    stream.extend(bad);
    stream.extend([0xCF; 5]);
    stream.extend(frame_of(3, &state(3)));
    stream.extend(&frame_of(4, &state(4))[..50]);
    let mut by_byte = FrameReader::<MAX_FLIGHT_RX_FRAME>::new();
    let want = read_all(&mut by_byte, &stream);
    assert_eq!(want.len(), 2);
    for piece in [1, 3, 7, 64, 361, 5000] {
        let mut r = FrameReader::<MAX_FLIGHT_RX_FRAME>::new();
        let mut got = Vec::new();
        for part in stream.chunks(piece) {
            r.push_slice(part, |r, h| {
                let tick = r.payload::<State>().map_or(u64::MAX, |s| s.tick);
                got.push((h.kind, h.seq, tick));
            });
        }
        assert_eq!(got, want, "pieces of {piece}");
        assert_eq!(r.counts(), by_byte.counts(), "pieces of {piece}");
    }
}
