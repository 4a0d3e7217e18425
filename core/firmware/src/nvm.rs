//! Non-volatile storage of the session: the learner's checkpoint and what else a restart
//! needs ([`Resume`]), sealed by a CRC-32 and replaced atomically. On this board it is a host
//! file by semihosting (QEMU's flash does not outlive the emulator); a rover keeps it in two
//! flash or MRAM sectors written alternately, behind the same `load` and `save`.

use crate::host::{self, File};
use crate::session::{Failure, FwLearner, fail};
use causal_probe_core::hal::ErrorKind;
use causal_probe_core::learner::CheckpointError;
use causal_probe_link::session::{Resume, SessionConfig};
use static_cell::ConstStaticCell;

/// Room for the resume record.
const RESUME_ROOM: usize = 256;
/// Header: CRC-32 of the rest, then the resume record's length.
const HEADER: usize = 8;
/// The storage image's capacity.
const IMAGE: usize = HEADER + RESUME_ROOM + FwLearner::CHECKPOINT_SIZE;

static IMAGE_BUF: ConstStaticCell<[u8; IMAGE]> = ConstStaticCell::new([0; IMAGE]);

const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// Copies `bytes` into `image` at `at` (as far as it reaches).
fn put(image: &mut [u8], at: usize, bytes: &[u8]) {
    for (d, s) in image.iter_mut().skip(at).zip(bytes) {
        *d = *s;
    }
}

/// The storage and its image buffer.
pub struct Nvm {
    image: Option<&'static mut [u8; IMAGE]>,
}

impl Nvm {
    /// The storage (its buffer taken once).
    pub fn new() -> Self {
        Self {
            image: IMAGE_BUF.try_take(),
        }
    }

    /// Restores `learner` from storage when it holds a checkpoint of this session (same seed
    /// and options); the rest of the state to resume with. `None`: start afresh.
    pub fn load(&mut self, cfg: &SessionConfig, learner: &mut FwLearner) -> Option<Resume> {
        let image = self.image.as_deref_mut()?;
        let len = File::read_only(c"nvm.bin").ok()?.read_all(image).ok()?;
        let body = image.get(4..len)?;
        let crc = u32::from_le_bytes(image.get(..4)?.try_into().ok()?);
        if CRC.checksum(body) != crc {
            return None;
        }
        let n = usize::try_from(u32::from_le_bytes(image.get(4..HEADER)?.try_into().ok()?)).ok()?;
        let resume: Resume = postcard::from_bytes(image.get(HEADER..HEADER.checked_add(n)?)?).ok()?;
        let checkpoint = image.get(HEADER.checked_add(n)?..len)?;
        if resume.seed != cfg.seed || FwLearner::verify_checkpoint(checkpoint).ok()? != cfg.learner {
            return None;
        }
        learner.restore_into(checkpoint).ok()?;
        Some(resume)
    }

    /// Keeps `resume` and `learner`'s checkpoint; `false` when the learner is between slices
    /// of a scoring (no checkpoint then: the next request's is taken).
    ///
    /// # Errors
    /// The image does not fit, or the host cannot write it.
    pub fn save(&mut self, resume: &Resume, learner: &FwLearner) -> Result<bool, Failure> {
        let image = self.image.as_deref_mut().ok_or(fail("storage", ErrorKind::InvalidConfig))?;
        let room = image
            .get_mut(HEADER..HEADER + RESUME_ROOM)
            .ok_or(fail("storage", ErrorKind::OutOfRange))?;
        let n = postcard::to_slice(resume, room)
            .map_err(|_| fail("storage", ErrorKind::OutOfRange))?
            .len();
        let at = HEADER + n;
        let used = match learner.checkpoint(image.get_mut(at..).unwrap_or(&mut [])) {
            Ok(used) => used,
            Err(CheckpointError::WorkPending) => return Ok(false),
            Err(_) => return Err(fail("checkpoint", ErrorKind::OutOfRange)),
        };
        let len = at + used;
        put(image, 4, &u32::try_from(n).unwrap_or(u32::MAX).to_le_bytes());
        let crc = CRC.checksum(image.get(4..len).unwrap_or(&[]));
        put(image, 0, &crc.to_le_bytes());
        let bytes = image.get(..len).unwrap_or(&[]);
        let written = File::create(c"nvm.tmp").and_then(|mut f| f.write_all(bytes));
        written
            .and_then(|()| host::rename(c"nvm.tmp", c"nvm.bin"))
            .map_err(|_| fail("storage", ErrorKind::Other))?;
        Ok(true)
    }

    /// Writes the finished learner's checkpoint to `learner.ckpt`, for the host's results.
    ///
    /// # Errors
    /// The host cannot write it.
    pub fn save_final(&mut self, learner: &FwLearner) -> Result<(), Failure> {
        let image = self.image.as_deref_mut().ok_or(fail("storage", ErrorKind::InvalidConfig))?;
        let used = learner.checkpoint(image).map_err(|_| fail("checkpoint", ErrorKind::OutOfRange))?;
        let bytes = image.get(..used).unwrap_or(&[]);
        File::create(c"learner.ckpt")
            .and_then(|mut f| f.write_all(bytes))
            .map_err(|_| fail("report", ErrorKind::Other))
    }
}
