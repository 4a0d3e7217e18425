//! A learner's checkpoint with the calibration of its learned action, in one record under one
//! CRC-32: after a power cycle the rover gets the action and the curve fitted for it back
//! together, never one without the other (a power cut between two separate writes) or a curve
//! beside another action. Layout: magic `CPLC`, version (u32 little endian), the learner's
//! checkpoint (`Learner::CHECKPOINT_SIZE` bytes, sealed), the stored calibration
//! ([`ResponseCurve::STORED_SIZE`] bytes, sealed), then a CRC-32 (ISO-HDLC) of everything before it.

use super::{CalibrationError, ResponseCurve};
use crate::learner::{CheckpointError, Learner, LearnerOptions};
use crate::series::Series;
use crate::wire;

/// First bytes of a calibrated checkpoint.
pub const CALIBRATED_MAGIC: [u8; 4] = *b"CPLC";
/// Version of the calibrated checkpoint's layout; another version is refused.
pub const CALIBRATED_VERSION: u32 = 1;
/// Magic and version.
const HEADER: usize = 4 + 4;

/// Why a calibrated checkpoint could not be written or restored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CalibratedError {
    /// The buffer is shorter than [`CalibratedCheckpoint::SIZE`].
    Buffer {
        /// Bytes needed.
        needed: usize,
        /// Bytes given.
        given: usize,
    },
    /// The record's own envelope is wrong: another magic or version, or a CRC mismatch.
    Record {
        /// What is wrong.
        what: &'static str,
    },
    /// The learner has not finished learning: it has no final action a calibration belongs to.
    NotLearned,
    /// The calibration's series have another number of samples than the learned action's.
    Mismatch {
        /// Samples of the calibration's series.
        calibration: usize,
        /// Samples of the learned action's centroids.
        learned: usize,
    },
    /// The learner's checkpoint inside the record.
    Checkpoint(CheckpointError),
    /// The calibration inside the record (or the one given to write).
    Calibration(CalibrationError),
}

impl core::fmt::Display for CalibratedError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Buffer { needed, given } => write!(f, "a calibrated checkpoint takes {needed} bytes, the buffer has {given}"),
            Self::Record { what } => write!(f, "not a valid calibrated checkpoint: {what}"),
            Self::NotLearned => write!(f, "the learner has not finished learning: no action to calibrate"),
            Self::Mismatch { calibration, learned } => write!(
                f,
                "the calibration's series have {calibration} samples, the learned action's {learned}"
            ),
            Self::Checkpoint(e) => write!(f, "its learner checkpoint: {e}"),
            Self::Calibration(e) => write!(f, "its calibration: {e}"),
        }
    }
}

impl core::error::Error for CalibratedError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Checkpoint(e) => Some(e),
            Self::Calibration(e) => Some(e),
            _ => None,
        }
    }
}

/// The calibrated checkpoint of a [`Learner`] of these capacities (a namespace: its size and
/// the functions that write, check and restore it).
pub struct CalibratedCheckpoint<const W: usize, const T: usize, const N: usize, const M: usize, const I: usize, const K: usize = 2>;

impl<const W: usize, const T: usize, const N: usize, const M: usize, const I: usize, const K: usize>
    CalibratedCheckpoint<W, T, N, M, I, K>
{
    /// Bytes of the record (a compile-time constant).
    #[allow(clippy::arithmetic_side_effects)]
    pub const SIZE: usize = HEADER + Learner::<W, T, N, M, I, K>::CHECKPOINT_SIZE + ResponseCurve::<T>::STORED_SIZE + 4;

    /// The record's learner checkpoint and stored calibration within `buf` (at least `SIZE`).
    fn parts(buf: &[u8]) -> Option<(&[u8], &[u8])> {
        let body = buf.get(HEADER..Self::SIZE.checked_sub(4)?)?;
        body.split_at_checked(Learner::<W, T, N, M, I, K>::CHECKPOINT_SIZE)
    }

    /// Writes `learner`, which has finished learning, and `curve`, the calibration of its final
    /// action, into `buf`; returns the bytes written ([`Self::SIZE`]).
    ///
    /// # Errors
    /// [`CalibratedError::Buffer`]; [`CalibratedError::NotLearned`] for a learner that has not
    /// stopped or has no final action; [`CalibratedError::Calibration`] for a curve without
    /// knots; [`CalibratedError::Mismatch`]; the learner's checkpoint errors.
    pub fn write(learner: &Learner<W, T, N, M, I, K>, curve: &ResponseCurve<T>, buf: &mut [u8]) -> Result<usize, CalibratedError> {
        let too_small = CalibratedError::Buffer {
            needed: Self::SIZE,
            given: buf.len(),
        };
        check_pair(learner, curve)?;
        let (head, rest) = buf.split_at_mut_checked(HEADER).ok_or(too_small)?;
        let (ckpt, rest) = rest
            .split_at_mut_checked(Learner::<W, T, N, M, I, K>::CHECKPOINT_SIZE)
            .ok_or(too_small)?;
        let (cal, _) = rest.split_at_mut_checked(ResponseCurve::<T>::STORED_SIZE).ok_or(too_small)?;
        for (d, s) in head
            .iter_mut()
            .zip(CALIBRATED_MAGIC.iter().chain(&CALIBRATED_VERSION.to_le_bytes()))
        {
            *d = *s;
        }
        learner.checkpoint(ckpt).map_err(CalibratedError::Checkpoint)?;
        curve.store(cal).map_err(CalibratedError::Calibration)?;
        wire::seal(buf, Self::SIZE.saturating_sub(4)).ok_or(too_small)
    }

    /// Checks the record's magic, version and CRC; returns its two parts.
    fn verified(buf: &[u8]) -> Result<(&[u8], &[u8]), CalibratedError> {
        let record = buf.get(..Self::SIZE).ok_or(CalibratedError::Buffer {
            needed: Self::SIZE,
            given: buf.len(),
        })?;
        if record.get(..4) != Some(&CALIBRATED_MAGIC[..]) {
            return Err(CalibratedError::Record {
                what: "not a calibrated checkpoint (magic)",
            });
        }
        if record.get(4..8) != Some(&CALIBRATED_VERSION.to_le_bytes()[..]) {
            return Err(CalibratedError::Record { what: "layout version" });
        }
        match wire::crcs(record) {
            Some((stored, computed)) if stored == computed => {}
            _ => {
                return Err(CalibratedError::Record {
                    what: "CRC mismatch (corrupted)",
                });
            }
        }
        Self::parts(record).ok_or(CalibratedError::Record { what: "layout" })
    }

    /// Restores `learner` and `curve` from a calibrated checkpoint, each decoded in place (no
    /// copy of either on the stack). On an error `curve` reads no value, and `learner` is as
    /// [`Learner::restore_into`] leaves it after an error (untouched when the record's own
    /// envelope is wrong).
    ///
    /// # Errors
    /// [`CalibratedError::Buffer`], [`CalibratedError::Record`], the errors of the learner's
    /// checkpoint and of the stored calibration, and [`CalibratedError::NotLearned`] or
    /// [`CalibratedError::Mismatch`] for a pair that [`Self::write`] would refuse.
    pub fn restore_into(learner: &mut Learner<W, T, N, M, I, K>, curve: &mut ResponseCurve<T>, buf: &[u8]) -> Result<(), CalibratedError> {
        curve.len = 0;
        let (ckpt, cal) = Self::verified(buf)?;
        learner.restore_into(ckpt).map_err(CalibratedError::Checkpoint)?;
        curve.load_into(cal).map_err(CalibratedError::Calibration)?;
        check_pair(learner, curve).inspect_err(|_| curve.len = 0)
    }

    /// The options of the learner in a calibrated checkpoint, after checking the whole record
    /// without decoding it (envelope, the learner's checkpoint as
    /// [`Learner::verify_checkpoint`] checks it, the calibration's header and CRC). Whether the
    /// curve's knots hold and fit the action is checked by [`Self::restore_into`].
    ///
    /// # Errors
    /// [`CalibratedError::Buffer`], [`CalibratedError::Record`], the learner's checkpoint
    /// errors, [`CalibratedError::Calibration`] for a stored calibration whose header or CRC is
    /// wrong.
    pub fn verify(buf: &[u8]) -> Result<LearnerOptions, CalibratedError> {
        let (ckpt, cal) = Self::verified(buf)?;
        let options = Learner::<W, T, N, M, I, K>::verify_checkpoint(ckpt).map_err(CalibratedError::Checkpoint)?;
        ResponseCurve::<T>::verified(cal).map_err(CalibratedError::Calibration)?;
        Ok(options)
    }
}

/// A learner that has finished, with a final action, and a curve of its series' length.
fn check_pair<const W: usize, const T: usize, const N: usize, const M: usize, const I: usize, const K: usize>(
    learner: &Learner<W, T, N, M, I, K>,
    curve: &ResponseCurve<T>,
) -> Result<(), CalibratedError> {
    let learned = learner.stopped().and(learner.last_best()).ok_or(CalibratedError::NotLearned)?;
    let (knot, _) = curve.knots().next().ok_or(CalibratedError::Calibration(CalibrationError::Empty))?;
    let (calibration, learned) = (knot.len(), learned.centroids().first().map_or(0, Series::len));
    if calibration != learned {
        return Err(CalibratedError::Mismatch { calibration, learned });
    }
    Ok(())
}

#[cfg(test)]
mod tests;
