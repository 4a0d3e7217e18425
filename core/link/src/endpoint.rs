//! One end of a link: frames written to and read from an `embedded-io` stream, with counts
//! of everything sent, received and lost, shared by the flight side and the plant.

use crate::frame::{self, FrameBuffer, FrameError, MAX_FRAME};
use embedded_io::{Read, Write};
use serde::{Deserialize, Serialize};

/// Reads of the stream allowed while waiting for one frame (each read returns at least one
/// byte or an error, and a frame has at most [`MAX_FRAME`] bytes; garbage is dropped).
const MAX_READS: usize = 4 * MAX_FRAME;

/// Why a frame was not sent or received.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkIoError<E> {
    /// The stream failed (a read timeout shows here with the stream's `TimedOut` kind).
    Io(E),
    /// The stream ended: the other side closed it or died.
    Closed,
    /// A frame was malformed or corrupted.
    Frame(FrameError),
}

/// Counts of a link's traffic and faults, on one side.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkStats {
    /// Frames sent.
    pub frames_out: u64,
    /// Bytes sent.
    pub bytes_out: u64,
    /// Good frames received.
    pub frames_in: u64,
    /// Bytes received.
    pub bytes_in: u64,
    /// Frames dropped for a bad CRC, bad framing or an unknown message.
    pub corrupt: u64,
    /// Waits for a reply that ran out of time.
    pub timeouts: u64,
    /// Replies dropped for another sequence number than expected (late replies).
    pub stale: u64,
    /// Sequence gaps (requests that never arrived), as reported by the plant.
    pub gaps: u64,
    /// Handshakes after a fault (the flight side) or received (the plant).
    pub resyncs: u64,
    /// Times the stream ended or failed.
    pub disconnects: u64,
    /// Requests that came twice (a duplicated frame), answered again without being served
    /// again (the plant).
    pub duplicates: u64,
}

impl LinkStats {
    /// Adds `o`, field by field (saturating): the totals of several connections.
    pub fn add(&mut self, o: &Self) {
        let pairs = [
            (&mut self.frames_out, o.frames_out),
            (&mut self.bytes_out, o.bytes_out),
            (&mut self.frames_in, o.frames_in),
            (&mut self.bytes_in, o.bytes_in),
            (&mut self.corrupt, o.corrupt),
            (&mut self.timeouts, o.timeouts),
            (&mut self.stale, o.stale),
            (&mut self.gaps, o.gaps),
            (&mut self.resyncs, o.resyncs),
            (&mut self.disconnects, o.disconnects),
            (&mut self.duplicates, o.duplicates),
        ];
        for (total, v) in pairs {
            *total = total.saturating_add(v);
        }
    }
}

/// A framed stream.
#[derive(Clone, Debug)]
pub struct Endpoint<L> {
    io: L,
    rx: FrameBuffer,
    /// Traffic and faults so far.
    pub stats: LinkStats,
}

impl<L: Read + Write> Endpoint<L> {
    /// A framed stream over `io`.
    pub fn new(io: L) -> Self {
        Self {
            io,
            rx: FrameBuffer::default(),
            stats: LinkStats::default(),
        }
    }

    /// The stream.
    pub fn io(&mut self) -> &mut L {
        &mut self.io
    }

    /// Drops bytes received but not yet read (after the link was reset).
    pub fn discard_input(&mut self) {
        self.rx.clear();
    }

    /// Encodes and sends one message.
    ///
    /// # Errors
    /// The stream's error, or [`FrameError::Encode`].
    pub fn send<M: Serialize>(&mut self, seq: u16, msg: &M) -> Result<(), LinkIoError<L::Error>> {
        let mut f = [0u8; MAX_FRAME];
        let n = frame::encode(seq, msg, &mut f).map_err(LinkIoError::Frame)?;
        self.send_raw(f.get(..n).unwrap_or(&[]))
    }

    /// Sends bytes of an already encoded frame (a fault injector may have changed them).
    ///
    /// # Errors
    /// The stream's error.
    pub fn send_raw(&mut self, bytes: &[u8]) -> Result<(), LinkIoError<L::Error>> {
        let sent = self.io.write_all(bytes).and_then(|()| self.io.flush());
        if let Err(e) = sent {
            self.stats.disconnects = self.stats.disconnects.saturating_add(1);
            return Err(LinkIoError::Io(e));
        }
        self.stats.frames_out = self.stats.frames_out.saturating_add(1);
        self.stats.bytes_out = self.stats.bytes_out.saturating_add(bytes.len() as u64);
        Ok(())
    }

    /// Receives the next good frame. A corrupted frame is counted and reported, so the caller
    /// decides whether to keep waiting.
    ///
    /// # Errors
    /// The stream's error (a timeout included), [`LinkIoError::Closed`], or the frame's error.
    pub fn recv<M: for<'de> Deserialize<'de>>(&mut self) -> Result<(u16, M), LinkIoError<L::Error>> {
        let mut f = [0u8; MAX_FRAME];
        for _ in 0..MAX_READS {
            match self.rx.take(&mut f) {
                Ok(Some(n)) => return self.decoded(f.get_mut(..n).unwrap_or(&mut [])),
                Ok(None) => {}
                Err(e) => return Err(self.corrupt(e)),
            }
            let got = self.io.read(self.rx.space());
            match got {
                Ok(0) => {
                    self.stats.disconnects = self.stats.disconnects.saturating_add(1);
                    return Err(LinkIoError::Closed);
                }
                Ok(n) => {
                    self.rx.filled(n);
                    self.stats.bytes_in = self.stats.bytes_in.saturating_add(n as u64);
                }
                Err(e) => return Err(LinkIoError::Io(e)),
            }
        }
        Err(self.corrupt(FrameError::TooLong))
    }

    fn decoded<M: for<'de> Deserialize<'de>>(&mut self, f: &mut [u8]) -> Result<(u16, M), LinkIoError<L::Error>> {
        match frame::decode(f) {
            Ok(m) => {
                self.stats.frames_in = self.stats.frames_in.saturating_add(1);
                Ok(m)
            }
            Err(e) => Err(self.corrupt(e)),
        }
    }

    fn corrupt(&mut self, e: FrameError) -> LinkIoError<L::Error> {
        self.stats.corrupt = self.stats.corrupt.saturating_add(1);
        LinkIoError::Frame(e)
    }
}
