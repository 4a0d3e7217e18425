//! The plant's flight recorder (`plant --record FILE`): every frame in and out with its time,
//! sequence number, size and message, and every line of the plant's log (the faults injected,
//! the bad frames, gaps and duplicates detected) as `foxglove.Log`, streamed to an MCAP file.
//! It is written as it goes, unchunked, and flushed at every logged event and every
//! [`FLUSH_EVERY`] frames, so a plant that dies leaves a file that readers open up to its last
//! flush (docs/hil.md, "The flight recorder").

use crate::replay::mcap::{FileOut, stamp};
use causal_probe_link::protocol::{Reply, Request};
use foxglove::schemas::{Log, log::Level};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Frames between two flushes of the file.
pub const FLUSH_EVERY: u64 = 1000;

const FRAME_SCHEMA: &str = r#"{"title":"causal_probe.LinkFrame","type":"object","properties":{"dir":{"type":"string","description":"in (a request) or out (a reply)"},"seq":{"type":"integer"},"bytes":{"type":"integer","description":"on the wire, framing included"},"kind":{"type":"string","description":"the message's name (docs/hil.md)"}}}"#;

/// A request's name, as the recorder and docs/hil.md give it.
pub fn request_name(r: &Request) -> &'static str {
    match r {
        Request::Hello { .. } => "Hello",
        Request::Begin { .. } => "Begin",
        Request::Draw { .. } => "Draw",
        Request::Present { .. } => "Present",
        Request::StartTrial { .. } => "StartTrial",
        Request::Command { .. } => "Command",
        Request::Tick => "Tick",
    }
}

/// A reply's name.
pub fn reply_name(r: &Reply) -> &'static str {
    match r {
        Reply::Hello { .. } => "Hello",
        Reply::Begun => "Begun",
        Reply::Drawn { .. } => "Drawn",
        Reply::Presented { .. } => "Presented",
        Reply::State(_) => "State",
        Reply::Refused(_) => "Refused",
        Reply::Gap { .. } => "Gap",
    }
}

/// Why the recorder could not write.
#[derive(Debug, thiserror::Error)]
#[error("{}: the flight recorder cannot write: {why}", path.display())]
pub struct RecordError {
    /// The file.
    pub path: PathBuf,
    /// What failed.
    pub why: String,
}

/// A frame's direction on the plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dir {
    /// A request from the flight side.
    In,
    /// A reply to it.
    Out,
}

/// The plant's flight recorder: one MCAP file, written as the plant serves.
pub struct LinkRecorder {
    file: FileOut,
    path: PathBuf,
    frames: u16,
    log: u16,
    written: u64,
}

impl std::fmt::Debug for LinkRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LinkRecorder").field("path", &self.path).finish_non_exhaustive()
    }
}

impl LinkRecorder {
    /// A new recording at `path`, its times counted from `started`.
    ///
    /// # Errors
    /// [`RecordError`] when the file cannot be created.
    pub fn create(path: &Path, started: Instant) -> Result<Self, RecordError> {
        let err = |why: String| RecordError {
            path: path.to_path_buf(),
            why,
        };
        let mut file = FileOut::create(path, mcap::WriteOptions::new().use_chunks(false), started).map_err(err)?;
        let frames = file
            .json_channel("/link/frames", "causal_probe.LinkFrame", FRAME_SCHEMA)
            .map_err(err)?;
        let log = file.typed::<Log>("/link/log").map_err(err)?;
        Ok(Self {
            file,
            path: path.to_path_buf(),
            frames,
            log,
            written: 0,
        })
    }

    /// Puts everything recorded so far on disk (the plant calls it after each connection).
    pub fn flush(&mut self) {
        self.file.flush();
    }

    /// Records a frame: its direction, sequence number, bytes on the wire and message name.
    pub fn frame(&mut self, dir: Dir, seq: u16, bytes: u64, kind: &str) {
        let dir = if dir == Dir::In { "in" } else { "out" };
        let v = serde_json::json!({ "dir": dir, "seq": seq, "bytes": bytes, "kind": kind });
        self.file.json(self.frames, &v);
        self.written += 1;
        if self.written.is_multiple_of(FLUSH_EVERY) {
            self.file.flush();
        }
    }

    /// Records a line of the plant's log (`warning`: a fault injected or detected), and flushes.
    pub fn event(&mut self, warning: bool, text: &str) {
        let now = self.file.now();
        let msg = Log {
            timestamp: Some(stamp(now)),
            level: if warning { Level::Warning } else { Level::Info } as i32,
            message: text.into(),
            name: "plant".into(),
            ..Log::default()
        };
        self.file.message(self.log, now, &msg);
        self.file.flush();
    }

    /// Finishes the file (its summary and footer).
    ///
    /// # Errors
    /// [`RecordError`]: the first write that failed, or the finish.
    pub fn finish(self) -> Result<(), RecordError> {
        let path = self.path;
        self.file.finish().map_err(|why| RecordError { path, why })
    }
}
