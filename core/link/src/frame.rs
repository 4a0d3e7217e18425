//! Frames: `seq (u16 LE) | postcard message | CRC-32 (LE)`, COBS-encoded and ended by a zero
//! byte, so a receiver finds the next frame after any corruption.

use crc::{CRC_32_ISO_HDLC, Crc};
use serde::{Deserialize, Serialize};

/// Largest encoded message (bytes).
pub const MAX_PAYLOAD: usize = 64;
/// Sequence number and CRC around a message.
const OVERHEAD: usize = 6;
/// Largest frame on the wire, delimiter included.
pub const MAX_FRAME: usize = cobs::max_encoding_length(MAX_PAYLOAD + OVERHEAD) + 1;

const CRC32: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);

/// Why a frame could not be made or read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameError {
    /// The message does not fit [`MAX_PAYLOAD`].
    Encode,
    /// More than [`MAX_FRAME`] bytes without a delimiter.
    TooLong,
    /// Not valid COBS, or shorter than a sequence number and a CRC.
    Malformed,
    /// The CRC does not match: a byte was corrupted.
    Crc,
    /// The CRC matches but the message is not one of this version's.
    Decode,
}

/// Encodes `msg` with sequence number `seq` into `out`; returns the frame's length.
///
/// # Errors
/// [`FrameError::Encode`] when the message does not fit.
pub fn encode<M: Serialize>(seq: u16, msg: &M, out: &mut [u8; MAX_FRAME]) -> Result<usize, FrameError> {
    let mut raw = [0u8; MAX_PAYLOAD + OVERHEAD];
    let (head, body) = raw.split_at_mut(2);
    head.copy_from_slice(&seq.to_le_bytes());
    let len = postcard::to_slice(msg, body.get_mut(..MAX_PAYLOAD).ok_or(FrameError::Encode)?)
        .map_err(|_| FrameError::Encode)?
        .len();
    let end = len.checked_add(2).ok_or(FrameError::Encode)?;
    let crc = CRC32.checksum(raw.get(..end).ok_or(FrameError::Encode)?);
    let with_crc = end.checked_add(4).ok_or(FrameError::Encode)?;
    raw.get_mut(end..with_crc)
        .ok_or(FrameError::Encode)?
        .copy_from_slice(&crc.to_le_bytes());
    let n = cobs::try_encode(raw.get(..with_crc).ok_or(FrameError::Encode)?, out).map_err(|_| FrameError::Encode)?;
    *out.get_mut(n).ok_or(FrameError::Encode)? = 0;
    n.checked_add(1).ok_or(FrameError::Encode)
}

/// COBS decoding in place, up to the first zero; the decoded length, `None` for a malformed
/// frame. The same decoding as the `cobs` crate's, written here because its decoder indexes
/// where the firmware's link-time no-panic proof cannot see that it stays in bounds.
fn unstuff(buf: &mut [u8]) -> Option<usize> {
    if buf.is_empty() {
        return None;
    }
    let end = buf.iter().position(|b| *b == 0).unwrap_or(buf.len());
    let (mut src, mut dst) = (0usize, 0usize);
    while src < end {
        let code = *buf.get(src)?;
        let block_end = src.checked_add(usize::from(code)).filter(|e| *e <= end)?;
        src = src.saturating_add(1);
        while src < block_end {
            let b = *buf.get(src)?;
            *buf.get_mut(dst)? = b;
            (src, dst) = (src.saturating_add(1), dst.saturating_add(1));
        }
        if code != 0xFF && src < end {
            *buf.get_mut(dst)? = 0;
            dst = dst.saturating_add(1);
        }
    }
    Some(dst)
}

/// Decodes one frame (`frame` without its delimiter, decoded in place) into its sequence
/// number and message.
///
/// # Errors
/// [`FrameError::Malformed`], [`FrameError::Crc`] or [`FrameError::Decode`].
pub fn decode<M: for<'de> Deserialize<'de>>(frame: &mut [u8]) -> Result<(u16, M), FrameError> {
    let n = unstuff(frame).ok_or(FrameError::Malformed)?;
    let body_end = n.checked_sub(4).filter(|e| *e >= 2).ok_or(FrameError::Malformed)?;
    let raw = frame.get(..n).ok_or(FrameError::Malformed)?;
    let (body, crc) = raw.split_at(body_end);
    let crc_bytes = <[u8; 4]>::try_from(crc).map_err(|_| FrameError::Malformed)?;
    if CRC32.checksum(body) != u32::from_le_bytes(crc_bytes) {
        return Err(FrameError::Crc);
    }
    let (head, msg) = body.split_at(2);
    let seq = u16::from_le_bytes([head.first().copied().unwrap_or(0), head.get(1).copied().unwrap_or(0)]);
    let (m, rest) = postcard::take_from_bytes(msg).map_err(|_| FrameError::Decode)?;
    if !rest.is_empty() {
        return Err(FrameError::Decode);
    }
    Ok((seq, m))
}

/// Bytes received but not yet used, and the search for the next delimiter. Each byte is
/// searched once however the stream splits a frame into reads (one byte at a time from a
/// UART costs the same as the whole frame at once).
#[derive(Clone, Debug)]
pub struct FrameBuffer {
    buf: [u8; 2 * MAX_FRAME],
    len: usize,
    /// The first `scanned` bytes held hold no delimiter.
    scanned: usize,
}

impl Default for FrameBuffer {
    fn default() -> Self {
        Self {
            buf: [0; 2 * MAX_FRAME],
            len: 0,
            scanned: 0,
        }
    }
}

impl FrameBuffer {
    /// The free space to read into; call [`FrameBuffer::filled`] with the bytes read.
    pub fn space(&mut self) -> &mut [u8] {
        self.buf.get_mut(self.len..).unwrap_or(&mut [])
    }

    /// Records `n` bytes read into [`FrameBuffer::space`].
    pub fn filled(&mut self, n: usize) {
        self.len = self.len.saturating_add(n).min(self.buf.len());
    }

    /// Drops every byte held (after a reset of the link).
    pub fn clear(&mut self) {
        self.len = 0;
        self.scanned = 0;
    }

    /// Takes the next complete frame into `out` (without its delimiter) and returns its
    /// length, `Ok(None)` when no frame is complete yet.
    ///
    /// # Errors
    /// [`FrameError::TooLong`] when the bytes up to the next delimiter (or all bytes held,
    /// with none) exceed a frame; they are dropped.
    pub fn take(&mut self, out: &mut [u8; MAX_FRAME]) -> Result<Option<usize>, FrameError> {
        let held = self.buf.get(..self.len).unwrap_or(&[]);
        let from = self.scanned.min(self.len);
        let found = held.get(from..).and_then(|new| new.iter().position(|b| *b == 0));
        let Some(end) = found.map(|i| i.saturating_add(from)) else {
            if self.len >= MAX_FRAME {
                self.clear();
                return Err(FrameError::TooLong);
            }
            self.scanned = self.len;
            return Ok(None);
        };
        let result = match (held.get(..end), out.get_mut(..end)) {
            (Some(src), Some(dst)) => {
                dst.copy_from_slice(src);
                Ok(Some(end))
            }
            _ => Err(FrameError::TooLong),
        };
        let next = end.saturating_add(1);
        let rest = self.len.saturating_sub(next);
        for i in 0..rest {
            let b = self.buf.get(i.saturating_add(next)).copied().unwrap_or(0);
            if let Some(d) = self.buf.get_mut(i) {
                *d = b;
            }
        }
        self.len = rest;
        self.scanned = 0;
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::{Reply, Request, Snapshot, WireKind};

    fn roundtrip<M: Serialize + for<'de> Deserialize<'de> + PartialEq + core::fmt::Debug>(m: M) {
        let mut f = [0u8; MAX_FRAME];
        let n = encode(7, &m, &mut f).unwrap();
        assert_eq!(f[n - 1], 0);
        assert!(!f[..n - 1].contains(&0), "COBS leaves no zero inside a frame");
        let (seq, back): (u16, M) = decode(&mut f[..n - 1]).unwrap();
        assert_eq!((seq, back), (7, m));
    }

    #[test]
    fn unstuff_decodes_as_the_cobs_crate_does() {
        // Random buffers, short and long, with few and many zeros: the same verdict and bytes.
        let mut x = 0x2545_F491_4F6C_DD1Du64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for case in 0..20_000 {
            let len = (next() % 80) as usize;
            let zeros = case % 7;
            let mut buf = [0u8; 80];
            for b in &mut buf[..len] {
                *b = if next() % 8 < zeros { 0 } else { next() as u8 };
            }
            let mut theirs = buf;
            let expected = cobs::decode_in_place(&mut theirs[..len]).ok();
            let got = unstuff(&mut buf[..len]);
            assert_eq!(got, expected, "case {case}: {:?}", &theirs[..len]);
            if let Some(n) = got {
                assert_eq!(buf[..n], theirs[..n], "case {case}");
            }
        }
        for m in [Request::Tick, Request::Draw { count: 300 }] {
            let mut f = [0u8; MAX_FRAME];
            let n = encode(7, &m, &mut f).unwrap();
            assert_eq!(decode::<Request>(&mut f[..n - 1]).unwrap(), (7, m));
        }
    }

    #[test]
    fn a_frame_is_at_most_72_bytes_as_docs_hil_md_says() {
        assert_eq!(MAX_FRAME, 72);
    }

    #[test]
    fn every_message_round_trips_and_fits() {
        roundtrip(Request::Hello {
            version: 1,
            setup: u32::MAX,
        });
        roundtrip(Request::Command { angles: [0.0, -1.5, 2.25] });
        roundtrip(Request::Tick);
        roundtrip(Reply::State(Snapshot {
            joints: Ok(([1.0, f32::MAX, -0.0], [0.5; 3])),
            object: Err(WireKind(3)),
            period_us: Some(u32::MAX),
        }));
        roundtrip(Reply::Presented {
            class: Some(1),
            truth: Some(crate::protocol::Truth {
                factor: 1e300,
                noise_seed: u64::MAX,
            }),
        });
    }

    #[test]
    fn a_corrupted_byte_fails_the_crc_or_the_framing() {
        let mut f = [0u8; MAX_FRAME];
        let n = encode(3, &Request::StartTrial { angles: [0.1, 0.2, 0.3] }, &mut f).unwrap();
        for i in 0..n - 1 {
            for flip in [1u8, 0x80] {
                let mut g = f;
                g[i] ^= flip;
                if g[i] == 0 {
                    continue; // a new delimiter: the receiver sees two short frames instead
                }
                let r: Result<(u16, Request), _> = decode(&mut g[..n - 1]);
                assert!(
                    matches!(r, Err(FrameError::Crc | FrameError::Malformed)),
                    "byte {i} ^ {flip:#x}: {r:?}"
                );
            }
        }
    }

    #[test]
    fn the_buffer_splits_frames_and_drops_overlong_garbage() {
        let mut fb = FrameBuffer::default();
        let mut f = [0u8; MAX_FRAME];
        let a = encode(1, &Request::Tick, &mut f).unwrap();
        let mut two = [0u8; 2 * MAX_FRAME];
        two[..a].copy_from_slice(&f[..a]);
        two[a..2 * a].copy_from_slice(&f[..a]);
        let space = fb.space();
        space[..2 * a].copy_from_slice(&two[..2 * a]);
        fb.filled(2 * a);
        let mut out = [0u8; MAX_FRAME];
        for _ in 0..2 {
            let n = fb.take(&mut out).unwrap().unwrap();
            let (seq, m): (u16, Request) = decode(&mut out[..n]).unwrap();
            assert_eq!((seq, m), (1, Request::Tick));
        }
        assert_eq!(fb.take(&mut out), Ok(None));
        let space = fb.space();
        space[..MAX_FRAME].fill(0x55);
        fb.filled(MAX_FRAME);
        assert_eq!(fb.take(&mut out), Err(FrameError::TooLong));
        assert_eq!(fb.take(&mut out), Ok(None), "the garbage is gone");
    }

    /// The frames taken do not depend on how the stream splits its bytes into reads: one at a
    /// time, in uneven pieces, or all at once (the search resumes where it stopped).
    #[test]
    fn frames_are_the_same_however_the_bytes_arrive() {
        let mut f = [0u8; MAX_FRAME];
        let mut stream = [0u8; 3 * MAX_FRAME];
        let mut len = 0;
        for (seq, garbage) in [(1u16, 0usize), (2, 3), (3, 0)] {
            stream[len..len + garbage].fill(0x55); // a torn frame before this one: dropped as corrupt
            stream[len + garbage] = 0;
            len += if garbage > 0 { garbage + 1 } else { 0 };
            let n = encode(seq, &Request::Tick, &mut f).unwrap();
            stream[len..len + n].copy_from_slice(&f[..n]);
            len += n;
        }
        let frames = |piece: usize| {
            let (mut fb, mut out, mut got) = (FrameBuffer::default(), [0u8; MAX_FRAME], [0u8; 6]);
            let (mut at, mut k) = (0, 0);
            while at < len {
                let n = piece.min(len - at);
                fb.space()[..n].copy_from_slice(&stream[at..at + n]);
                fb.filled(n);
                at += n;
                while let Ok(Some(m)) = fb.take(&mut out) {
                    got[k] = m as u8;
                    k += 1;
                }
            }
            (got, k)
        };
        let whole = frames(len);
        assert_eq!(whole.1, 4, "three frames and the torn one: {whole:?}");
        for piece in [1, 2, 3, 5, 7, 13] {
            assert_eq!(frames(piece), whole, "{piece} bytes a read");
        }
    }
}
