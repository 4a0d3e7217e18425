//! A fixed-layout binary form of the core's plain data, for checkpoints: every value of a type
//! takes exactly [`Wire::SIZE`] bytes (little endian), so the size of a whole learner's state
//! is a compile-time constant, and decoding checks every invariant (lengths within their
//! capacities, known enum tags) instead of trusting the bytes.

use crate::batch::{TrialOutcome, TrialStatus};
use crate::cem::{Cem, CemOptions};
use crate::fault::FaultCounts;
use crate::hal::ErrorKind;
use crate::kmeans::{Clustering, KMeansOptions};
use crate::score::Score;
use crate::series::Series;
use crate::trajectory::Action;

/// CRC-32 (ISO-HDLC) of stored records (checkpoints, calibrations), with the bytewise table
/// (1 KiB): the crate's faster slice-by-16 table leaves a panic path in the linked code (the
/// link proof refuses it).
pub(crate) const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// Writes the CRC-32 of `buf[..written]` into the 4 bytes after it (little endian); the bytes
/// then used, or `None` when `buf` is shorter.
pub(crate) fn seal(buf: &mut [u8], written: usize) -> Option<usize> {
    let crc = CRC.checksum(buf.get(..written)?);
    let end = written.checked_add(4)?;
    for (d, s) in buf.get_mut(written..end)?.iter_mut().zip(crc.to_le_bytes()) {
        *d = s;
    }
    Some(end)
}

/// The CRC-32 stored in the last 4 bytes of a sealed record and the one computed over the bytes
/// before them (`None` for fewer than 4 bytes).
pub(crate) fn crcs(record: &[u8]) -> Option<(u32, u32)> {
    let (body, tail) = record.split_at_checked(record.len().checked_sub(4)?)?;
    Some((u32::from_le_bytes(tail.try_into().ok()?), CRC.checksum(body)))
}

/// Why bytes could not be decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WireError {
    /// The bytes ended early.
    Truncated,
    /// A value is out of its range (a length beyond its capacity, an unknown tag).
    Invalid {
        /// What was being read.
        what: &'static str,
    },
}

/// Writes into a byte slice; writing past its end is recorded, not a panic.
pub(crate) struct Writer<'a> {
    buf: &'a mut [u8],
    pos: usize,
    overflow: bool,
}

impl<'a> Writer<'a> {
    pub(crate) fn new(buf: &'a mut [u8]) -> Self {
        Self {
            buf,
            pos: 0,
            overflow: false,
        }
    }

    /// Appends `K` bytes (a fixed size: one store, not a copy loop).
    pub(crate) fn bytes<const K: usize>(&mut self, b: &[u8; K]) {
        let end = self.pos.saturating_add(K);
        match self.buf.get_mut(self.pos..end).and_then(|d| <&mut [u8; K]>::try_from(d).ok()) {
            Some(dst) => *dst = *b,
            None => self.overflow = true,
        }
        self.pos = end;
    }

    /// Bytes written, or `None` if the slice was too short.
    pub(crate) fn finish(self) -> Option<usize> {
        (!self.overflow).then_some(self.pos)
    }
}

/// Reads from a byte slice.
pub(crate) struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub(crate) fn new(buf: &'a [u8]) -> Self {
        Self { buf, pos: 0 }
    }

    pub(crate) fn bytes<const K: usize>(&mut self) -> Result<[u8; K], WireError> {
        let end = self.pos.saturating_add(K);
        let src = self.buf.get(self.pos..end).ok_or(WireError::Truncated)?;
        self.pos = end;
        let mut out = [0u8; K];
        for (d, s) in out.iter_mut().zip(src) {
            *d = *s;
        }
        Ok(out)
    }
}

/// A type with a fixed-size binary form.
pub(crate) trait Wire: Sized {
    /// Bytes of every value.
    const SIZE: usize;
    /// Writes the value.
    fn put(&self, w: &mut Writer<'_>);
    /// Reads a value, checking its invariants.
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError>;
    /// Reads a value into `self` (large types override it to decode in place, without a
    /// temporary copy on the stack).
    fn take_into(&mut self, r: &mut Reader<'_>) -> Result<(), WireError> {
        *self = Self::take(r)?;
        Ok(())
    }
    /// Reads past a value, checking its invariants as [`Wire::take`] does, without keeping
    /// it (large types override it to check piece by piece, without a copy on the stack).
    fn check(r: &mut Reader<'_>) -> Result<(), WireError> {
        Self::take(r).map(drop)
    }
}

fn invalid<T>(what: &'static str) -> Result<T, WireError> {
    Err(WireError::Invalid { what })
}

impl Wire for u8 {
    const SIZE: usize = 1;
    fn put(&self, w: &mut Writer<'_>) {
        w.bytes(&[*self]);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        Ok(r.bytes::<1>()?[0])
    }
}

impl Wire for bool {
    const SIZE: usize = 1;
    fn put(&self, w: &mut Writer<'_>) {
        u8::from(*self).put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        match u8::take(r)? {
            0 => Ok(false),
            1 => Ok(true),
            _ => invalid("bool"),
        }
    }
}

impl Wire for u32 {
    const SIZE: usize = 4;
    fn put(&self, w: &mut Writer<'_>) {
        w.bytes(&self.to_le_bytes());
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        Ok(u32::from_le_bytes(r.bytes()?))
    }
}

/// As a u64, whatever the target's pointer width (a 32-bit target refuses what it cannot hold).
impl Wire for usize {
    const SIZE: usize = 8;
    fn put(&self, w: &mut Writer<'_>) {
        w.bytes(&u64::try_from(*self).unwrap_or(u64::MAX).to_le_bytes());
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        usize::try_from(u64::from_le_bytes(r.bytes()?)).or_else(|_| invalid("usize"))
    }
}

impl Wire for f32 {
    const SIZE: usize = 4;
    fn put(&self, w: &mut Writer<'_>) {
        self.to_bits().put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        Ok(f32::from_bits(u32::take(r)?))
    }
}

/// A tag byte, then the value or zeros: the same size either way.
impl<T: Wire + Default> Wire for Option<T> {
    const SIZE: usize = 1 + T::SIZE;
    fn put(&self, w: &mut Writer<'_>) {
        self.is_some().put(w);
        self.as_ref().unwrap_or(&T::default()).put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let some = bool::take(r)?;
        let v = T::take(r)?;
        Ok(some.then_some(v))
    }
    fn take_into(&mut self, r: &mut Reader<'_>) -> Result<(), WireError> {
        let some = bool::take(r)?;
        self.get_or_insert_with(T::default).take_into(r)?;
        if !some {
            *self = None;
        }
        Ok(())
    }
    fn check(r: &mut Reader<'_>) -> Result<(), WireError> {
        bool::check(r)?;
        T::check(r)
    }
}

impl<T: Wire + Copy + Default, const N: usize> Wire for [T; N] {
    // Evaluated at compile time: an overflow is a build error, not a runtime one.
    #[allow(clippy::arithmetic_side_effects)]
    const SIZE: usize = N * T::SIZE;
    fn put(&self, w: &mut Writer<'_>) {
        for v in self {
            v.put(w);
        }
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let mut out = [T::default(); N];
        for v in &mut out {
            *v = T::take(r)?;
        }
        Ok(out)
    }
    fn take_into(&mut self, r: &mut Reader<'_>) -> Result<(), WireError> {
        for v in self.iter_mut() {
            v.take_into(r)?;
        }
        Ok(())
    }
    fn check(r: &mut Reader<'_>) -> Result<(), WireError> {
        for _ in 0..N {
            T::check(r)?;
        }
        Ok(())
    }
}

/// Fields in order, each with its own [`Wire`] form.
macro_rules! wire_struct {
    ($ty:ty { $($field:ident),+ }) => {
        impl Wire for $ty {
            #[allow(clippy::arithmetic_side_effects)]
            const SIZE: usize = 0 $(+ wire_size_of_field(|v: &$ty| &v.$field))+;
            fn put(&self, w: &mut Writer<'_>) {
                $(self.$field.put(w);)+
            }
            fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
                Ok(Self { $($field: Wire::take(r)?),+ })
            }
        }
    };
}
pub(crate) use wire_struct;

/// The [`Wire::SIZE`] of a field, named through an accessor (for [`wire_struct`]).
pub(crate) const fn wire_size_of_field<S, F: Wire>(_: fn(&S) -> &F) -> usize {
    F::SIZE
}

wire_struct!(Score {
    reward,
    f1,
    silhouette,
    swapped
});
wire_struct!(FaultCounts {
    sensor_lost,
    actuator_fault,
    timeout,
    out_of_range,
    non_finite,
    other,
    bridged,
    retries,
    failed_trials
});
wire_struct!(TrialOutcome { status, faults });
wire_struct!(KMeansOptions {
    clusters,
    restarts,
    max_iterations,
    tolerance
});
wire_struct!(CemOptions {
    low,
    high,
    elite_fraction,
    min_elites,
    smoothing,
    sigma_floor,
    hold_when_uninformative,
    search_lead,
    lead_low,
    lead_high
});

impl<const W: usize> Wire for Action<W> {
    #[allow(clippy::arithmetic_side_effects)]
    const SIZE: usize = <[[f32; 3]; W]>::SIZE + f32::SIZE;
    fn put(&self, w: &mut Writer<'_>) {
        self.steps.put(w);
        self.lead.put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        Ok(Self {
            steps: Wire::take(r)?,
            lead: Wire::take(r)?,
        })
    }
}

const KINDS: [ErrorKind; 7] = ErrorKind::ALL;

impl Wire for ErrorKind {
    const SIZE: usize = 1;
    fn put(&self, w: &mut Writer<'_>) {
        let i = KINDS.iter().position(|k| k == self).unwrap_or(usize::MAX);
        u8::try_from(i).unwrap_or(u8::MAX).put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        KINDS
            .get(usize::from(u8::take(r)?))
            .copied()
            .ok_or(WireError::Invalid { what: "error kind" })
    }
}

/// Tag (0 not run, 1 ok, 2 failed) and the failure's kind (0 otherwise).
impl Wire for TrialStatus {
    const SIZE: usize = 2;
    fn put(&self, w: &mut Writer<'_>) {
        let (tag, kind) = match self {
            Self::NotRun => (0u8, ErrorKind::SensorLost),
            Self::Ok => (1, ErrorKind::SensorLost),
            Self::Failed(k) => (2, *k),
        };
        tag.put(w);
        kind.put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let (tag, kind) = (u8::take(r)?, ErrorKind::take(r)?);
        match tag {
            0 => Ok(Self::NotRun),
            1 => Ok(Self::Ok),
            2 => Ok(Self::Failed(kind)),
            _ => invalid("trial status"),
        }
    }
}

/// The whole capacity, then the length (at most the capacity).
impl<const T: usize> Wire for Series<T> {
    #[allow(clippy::arithmetic_side_effects)]
    const SIZE: usize = <[[f32; 3]; T]>::SIZE + usize::SIZE;
    fn put(&self, w: &mut Writer<'_>) {
        // The samples, then zeros up to the capacity (no temporary copy of the series).
        for sample in self.samples() {
            sample.put(w);
        }
        for _ in self.len()..T {
            [0.0f32; 3].put(w);
        }
        self.len().put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let all = <[[f32; 3]; T]>::take(r)?;
        let len = usize::take(r)?;
        let mut s = Series::new();
        for sample in all.get(..len).ok_or(WireError::Invalid { what: "series length" })? {
            s.push(*sample).or_else(|_| invalid("series length"))?;
        }
        Ok(s)
    }
    fn check(r: &mut Reader<'_>) -> Result<(), WireError> {
        <[[f32; 3]; T]>::check(r)?;
        if usize::take(r)? > T {
            return invalid("series length");
        }
        Ok(())
    }
}

impl<const N: usize, const K: usize, const T: usize> Wire for Clustering<N, K, T> {
    #[allow(clippy::arithmetic_side_effects)]
    const SIZE: usize = <[u8; N]>::SIZE + 2 * usize::SIZE + <[Series<T>; K]>::SIZE + <[usize; K]>::SIZE + f32::SIZE + u32::SIZE;
    fn put(&self, w: &mut Writer<'_>) {
        self.labels.put(w);
        self.len.put(w);
        self.clusters.put(w);
        self.centroids.put(w);
        self.sizes.put(w);
        self.inertia.put(w);
        self.iterations.put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let c = Self {
            labels: Wire::take(r)?,
            len: Wire::take(r)?,
            clusters: Wire::take(r)?,
            centroids: Wire::take(r)?,
            sizes: Wire::take(r)?,
            inertia: Wire::take(r)?,
            iterations: Wire::take(r)?,
        };
        Self::valid(&c.labels, c.len, c.clusters, &c.sizes)?;
        Ok(c)
    }
    fn check(r: &mut Reader<'_>) -> Result<(), WireError> {
        let labels = <[u8; N]>::take(r)?;
        let len = usize::take(r)?;
        let clusters = usize::take(r)?;
        <[Series<T>; K]>::check(r)?;
        let sizes = <[usize; K]>::take(r)?;
        f32::check(r)?;
        u32::check(r)?;
        Self::valid(&labels, len, clusters, &sizes)
    }
}

impl<const N: usize, const K: usize, const T: usize> Clustering<N, K, T> {
    /// The invariants of a decoded clustering.
    fn valid(labels: &[u8; N], len: usize, clusters: usize, sizes: &[usize; K]) -> Result<(), WireError> {
        let in_use = labels.get(..len).is_some_and(|l| l.iter().all(|&l| usize::from(l) < clusters));
        let labels_ok = in_use && labels.iter().all(|&l| usize::from(l) < K);
        if clusters > K || !labels_ok || sizes.iter().any(|&s| s > N) {
            return invalid("clustering");
        }
        Ok(())
    }
}

impl<const W: usize> Wire for Cem<W> {
    #[allow(clippy::arithmetic_side_effects)]
    const SIZE: usize = CemOptions::SIZE + 2 * Action::<W>::SIZE + u32::SIZE;
    fn put(&self, w: &mut Writer<'_>) {
        self.options().put(w);
        self.mean.put(w);
        self.sigma.put(w);
        self.updates.put(w);
    }
    fn take(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let mut cem = Cem::new(CemOptions::take(r)?).or_else(|_| invalid("CEM options"))?;
        cem.mean = Wire::take(r)?;
        cem.sigma = Wire::take(r)?;
        cem.updates = Wire::take(r)?;
        Ok(cem)
    }
}
