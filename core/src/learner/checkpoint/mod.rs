//! Checkpoint and restore: the learner's whole state at any request boundary (between two
//! trials, two draws or two iterations), written into a caller-provided buffer of
//! [`Learner::CHECKPOINT_SIZE`] bytes and read back exactly, so that learning survives a power
//! cycle. Layout: magic `CPLN`, format version, the five capacities, the payload length (all
//! u32 little endian), the payload in the fixed layout of [`crate::wire`], then a CRC-32
//! (ISO-HDLC) of everything before it.

use super::requests::{Pass, Stage};
use super::{IterationRecord, Learned, Learner, LearnerOptions, StopReason};
use crate::learner::evaluator::Evaluator;
use crate::score::Score;
use crate::wire::{self, Reader, Wire, WireError, Writer};
use wire_impls::{put_history, take_history_into};

mod wire_impls;

/// First bytes of every checkpoint.
pub const CHECKPOINT_MAGIC: [u8; 4] = *b"CPLN";
/// Version of the checkpoint layout; a checkpoint of another version is refused.
pub const CHECKPOINT_VERSION: u32 = 5;
/// Magic, version, capacities W, T, N, M, I, payload length.
const HEADER: usize = 4 + 4 + 5 * 4 + 4;

/// Why a checkpoint could not be written or restored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CheckpointError {
    /// The buffer is smaller than [`Learner::CHECKPOINT_SIZE`].
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
        /// Bytes given.
        given: usize,
    },
    /// The bytes do not start with [`CHECKPOINT_MAGIC`].
    NotACheckpoint,
    /// Written in another layout version.
    Version {
        /// The version found.
        found: u32,
    },
    /// Written by a learner of other capacities (W, T, N, M, I).
    Capacities,
    /// The stored CRC does not match the bytes (corrupted).
    Crc {
        /// CRC stored in the checkpoint.
        stored: u32,
        /// CRC of the bytes.
        computed: u32,
    },
    /// The payload does not decode, or its values break an invariant.
    Invalid {
        /// What was wrong.
        what: &'static str,
    },
    /// An action is being scored slice by slice ([`Learner::work`]): checkpoint after its
    /// last slice (a checkpoint from before its last trial restores to that trial).
    WorkPending,
}

impl From<WireError> for CheckpointError {
    fn from(e: WireError) -> Self {
        match e {
            WireError::Truncated => Self::Invalid { what: "payload truncated" },
            WireError::Invalid { what } => Self::Invalid { what },
        }
    }
}

impl core::fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::BufferTooSmall { needed, given } => write!(f, "checkpoint buffer of {given} bytes, {needed} needed"),
            Self::NotACheckpoint => write!(f, "not a checkpoint (magic)"),
            Self::Version { found } => write!(f, "checkpoint version {found}, this build reads {CHECKPOINT_VERSION}"),
            Self::Capacities => write!(f, "checkpoint of a learner with other capacities"),
            Self::Crc { stored, computed } => write!(f, "checkpoint corrupted: CRC {stored:08x} stored, {computed:08x} computed"),
            Self::Invalid { what } => write!(f, "checkpoint invalid: {what}"),
            Self::WorkPending => write!(f, "no checkpoint while an action is being scored: finish its work first"),
        }
    }
}

impl core::error::Error for CheckpointError {}

impl<const W: usize, const T: usize, const N: usize, const M: usize, const I: usize, const K: usize> Learner<W, T, N, M, I, K> {
    #[allow(clippy::arithmetic_side_effects)]
    const PAYLOAD: usize = LearnerOptions::SIZE
        + crate::cem::Cem::<W>::SIZE
        + <[crate::trajectory::Action<W>; M]>::SIZE
        + <[f32; M]>::SIZE
        + <[Option<Score>; M]>::SIZE
        + Evaluator::<T, N, K>::SIZE
        + <[IterationRecord; I]>::SIZE
        + usize::SIZE
        + 2 * Option::<Learned<W, T, K>>::SIZE
        + Option::<StopReason>::SIZE
        + crate::fault::FaultCounts::SIZE
        + u32::SIZE
        + Stage::SIZE
        + Pass::<W, T, M, K>::SIZE
        + usize::SIZE;

    /// Bytes of a checkpoint of this learner (a compile-time constant).
    #[allow(clippy::arithmetic_side_effects)]
    pub const CHECKPOINT_SIZE: usize = HEADER + Self::PAYLOAD + 4;

    fn capacities() -> [u32; 5] {
        [W, T, N, M, I].map(|c| u32::try_from(c).unwrap_or(u32::MAX))
    }

    /// Writes the whole state into `buf`; returns the bytes written
    /// ([`Learner::CHECKPOINT_SIZE`]). Valid between any two requests, except while an
    /// action's scoring is in progress ([`Request::Work`](super::Request::Work)).
    ///
    /// # Errors
    /// [`CheckpointError::BufferTooSmall`], [`CheckpointError::WorkPending`].
    pub fn checkpoint(&self, buf: &mut [u8]) -> Result<usize, CheckpointError> {
        if self.eval.slicing() {
            return Err(CheckpointError::WorkPending);
        }
        let (needed, given) = (Self::CHECKPOINT_SIZE, buf.len());
        let too_small = CheckpointError::BufferTooSmall { needed, given };
        let (body, _) = buf.split_at_mut_checked(needed.saturating_sub(4)).ok_or(too_small)?;
        let mut w = Writer::new(body);
        w.bytes(&CHECKPOINT_MAGIC);
        CHECKPOINT_VERSION.put(&mut w);
        Self::capacities().put(&mut w);
        u32::try_from(Self::PAYLOAD).unwrap_or(u32::MAX).put(&mut w);
        self.options.put(&mut w);
        self.cem.put(&mut w);
        self.actions.put(&mut w);
        self.rewards.put(&mut w);
        self.scores.put(&mut w);
        self.eval.put(&mut w);
        put_history(&self.history, &mut w);
        self.last_best.put(&mut w);
        self.best_ever.put(&mut w);
        self.stopped.put(&mut w);
        self.faults.put(&mut w);
        self.consecutive.put(&mut w);
        self.stage.put(&mut w);
        self.pass.put(&mut w);
        self.proposed.put(&mut w);
        let written = w.finish().ok_or(too_small)?;
        wire::seal(buf, written).ok_or(too_small)
    }

    /// A learner restored exactly from a checkpoint (continue with [`Learner::next_request`]
    /// or [`Learner::step`]).
    ///
    /// # Errors
    /// [`CheckpointError`]: too short, not a checkpoint, another version or capacities, a CRC
    /// mismatch, or values that break an invariant (checked options included).
    pub fn restore(buf: &[u8]) -> Result<Self, CheckpointError> {
        let mut learner = Self::BLANK;
        learner.restore_into(buf)?;
        Ok(learner)
    }

    /// Restores a checkpoint into this learner (any learner, [`Learner::BLANK`] included: every
    /// field is overwritten), decoding in place (no copy of the learner on the stack: for small
    /// stacks). On an error the learner holds part of the checkpoint and reports itself
    /// finished; build it again before use.
    ///
    /// # Errors
    /// As [`Learner::restore`].
    pub fn restore_into(&mut self, buf: &[u8]) -> Result<(), CheckpointError> {
        let mut r = Self::verified(buf)?;
        let result = self
            .take_payload_into(&mut r)
            .map_err(CheckpointError::from)
            .and_then(|()| self.check());
        if result.is_err() {
            self.stopped = Some(StopReason::Iterations);
        }
        result
    }

    /// Checks a checkpoint completely (header, CRC, every value and every invariant that
    /// [`Learner::restore_into`] checks) without decoding it anywhere, and returns the options
    /// it was made with: a host can refuse a bad or foreign checkpoint before it touches a
    /// live learner. A buffer that passes restores without error.
    ///
    /// # Errors
    /// As [`Learner::restore`].
    pub fn verify_checkpoint(buf: &[u8]) -> Result<LearnerOptions, CheckpointError> {
        let mut r = Self::verified(buf)?;
        let facts = Self::check_payload(&mut r).map_err(CheckpointError::from)?;
        facts.check::<T, N, M, I>()?;
        Ok(facts.options)
    }

    /// Reads past the payload, keeping only what the invariants need.
    fn check_payload(r: &mut Reader<'_>) -> Result<Invariants, WireError> {
        let options = LearnerOptions::take(r)?;
        crate::cem::Cem::<W>::check(r)?;
        <[crate::trajectory::Action<W>; M]>::check(r)?;
        <[f32; M]>::check(r)?;
        <[Option<Score>; M]>::check(r)?;
        Evaluator::<T, N, K>::check(r)?;
        <[IterationRecord; I]>::check(r)?;
        let history = usize::take(r)?;
        if history > I {
            return Err(WireError::Invalid { what: "history length" });
        }
        <[Option<Learned<W, T, K>>; 2]>::check(r)?;
        Option::<StopReason>::check(r)?;
        crate::fault::FaultCounts::check(r)?;
        u32::check(r)?;
        let stage = Stage::take(r)?;
        let rescores = Pass::<W, T, M, K>::check_counting_rescores(r)?;
        let proposed = usize::take(r)?;
        Ok(Invariants {
            options,
            stage,
            history,
            rescores,
            proposed,
        })
    }

    /// A reader at the payload of a checkpoint whose header and CRC are right.
    fn verified(buf: &[u8]) -> Result<Reader<'_>, CheckpointError> {
        let needed = Self::CHECKPOINT_SIZE;
        let bytes = buf
            .get(..needed)
            .ok_or(CheckpointError::BufferTooSmall { needed, given: buf.len() })?;
        let mut r = Reader::new(bytes);
        if r.bytes::<4>()? != CHECKPOINT_MAGIC {
            return Err(CheckpointError::NotACheckpoint);
        }
        let found = u32::take(&mut r)?;
        if found != CHECKPOINT_VERSION {
            return Err(CheckpointError::Version { found });
        }
        if <[u32; 5]>::take(&mut r)? != Self::capacities() || usize::try_from(u32::take(&mut r)?).ok() != Some(Self::PAYLOAD) {
            return Err(CheckpointError::Capacities);
        }
        let (stored, computed) = wire::crcs(bytes).ok_or(CheckpointError::Invalid { what: "CRC" })?;
        if stored != computed {
            return Err(CheckpointError::Crc { stored, computed });
        }
        Ok(r)
    }

    fn take_payload_into(&mut self, r: &mut Reader<'_>) -> Result<(), WireError> {
        self.options.take_into(r)?;
        self.cem.take_into(r)?;
        self.actions.take_into(r)?;
        self.rewards.take_into(r)?;
        self.scores.take_into(r)?;
        self.eval.take_into(r)?;
        take_history_into(&mut self.history, r)?;
        self.last_best.take_into(r)?;
        self.best_ever.take_into(r)?;
        self.stopped.take_into(r)?;
        self.faults.take_into(r)?;
        self.consecutive.take_into(r)?;
        self.stage.take_into(r)?;
        self.pass.take_into(r)?;
        self.proposed.take_into(r)
    }

    /// The invariants a restored learner must hold beyond what decoding checked.
    fn check(&self) -> Result<(), CheckpointError> {
        Invariants {
            options: self.options,
            stage: self.stage,
            history: self.history.len(),
            rescores: self.pass.rescores,
            proposed: self.proposed,
        }
        .check::<T, N, M, I>()
    }
}

/// The values of a learner's state that its cross-field invariants are about.
struct Invariants {
    options: LearnerOptions,
    stage: Stage,
    history: usize,
    rescores: usize,
    proposed: usize,
}

impl Invariants {
    fn check<const T: usize, const N: usize, const M: usize, const I: usize>(&self) -> Result<(), CheckpointError> {
        let o = &self.options;
        o.validate::<T, N, M, I>()
            .map_err(|_| CheckpointError::Invalid { what: "learner options" })?;
        let (n, m) = (o.environments, o.actions_in(1).max(o.actions));
        let stage_ok = match self.stage {
            Stage::Draw { failed } | Stage::RescoreDraw { failed } => failed <= o.draw_retries,
            Stage::Act { action, received } | Stage::Rescore { action, received, .. } => action < m && received < n,
        };
        if !stage_ok || self.history > o.iterations || self.rescores > m {
            return Err(CheckpointError::Invalid { what: "learner stage" });
        }
        if self.proposed > o.actions_in(1) {
            return Err(CheckpointError::Invalid { what: "proposed actions" });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
