//! The factor's value from one trial of a learned action: the action's response curve, the
//! mean series of objects at [`KNOTS`] ranks of the value, fitted on objects of known value in
//! simulation after learning and read at the point nearest a new series (docs/classify.md,
//! "The factor's value").

use crate::num::count_f32;
use crate::series::Series;
use crate::wire::{self, Reader, Wire, WireError, Writer};

mod calibrated;
pub use calibrated::{CALIBRATED_MAGIC, CALIBRATED_VERSION, CalibratedCheckpoint, CalibratedError};

/// Knots of a response curve.
pub const KNOTS: usize = 16;
/// Most objects one fit takes.
pub const MAX_FIT: usize = 512;
/// Fewest objects one fit takes.
pub const MIN_FIT: usize = 4;

/// Why a calibration cannot be fitted, or a series not read by one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CalibrationError {
    /// Fewer than [`MIN_FIT`] or more than [`MAX_FIT`] objects, or as many values as series not.
    Count {
        /// Series given.
        series: usize,
        /// Values given.
        values: usize,
    },
    /// A series of another length than the first (or empty).
    Length {
        /// Its index (`usize::MAX`: the series being read).
        index: usize,
        /// Its samples.
        len: usize,
    },
    /// A non-finite sample or value.
    NonFinite {
        /// The object's index (`usize::MAX`: the series being read).
        index: usize,
    },
    /// A curve without knots.
    Empty,
    /// A buffer too short to store a curve in ([`ResponseCurve::STORED_SIZE`]).
    Buffer {
        /// Bytes needed.
        needed: usize,
        /// Bytes given.
        given: usize,
    },
    /// Stored bytes that do not decode.
    Stored {
        /// What is wrong.
        what: &'static str,
    },
}

impl core::fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Count { series, values } => write!(
                f,
                "{series} series and {values} values: a calibration takes {MIN_FIT} to {MAX_FIT} objects, one value each"
            ),
            Self::Length { index, len } => write!(f, "series {index} has {len} samples, not the first series' number (and > 0)"),
            Self::NonFinite { index } => write!(f, "object {index}'s series or value is not finite"),
            Self::Empty => write!(f, "a response curve without knots"),
            Self::Buffer { needed, given } => write!(f, "a stored response curve takes {needed} bytes, the buffer has {given}"),
            Self::Stored { what } => write!(f, "the stored response curve does not decode: {what}"),
        }
    }
}

impl core::error::Error for CalibrationError {}

impl From<WireError> for CalibrationError {
    fn from(e: WireError) -> Self {
        match e {
            WireError::Truncated => Self::Stored {
                what: "the bytes end early",
            },
            WireError::Invalid { what } => Self::Stored { what },
        }
    }
}

/// Checks the fit's input; returns the common length.
fn check<const T: usize>(series: &[Series<T>], values: &[f32]) -> Result<usize, CalibrationError> {
    let n = series.len();
    if n != values.len() || !(MIN_FIT..=MAX_FIT).contains(&n) {
        return Err(CalibrationError::Count {
            series: n,
            values: values.len(),
        });
    }
    let len = series.first().map_or(0, Series::len);
    for (index, (s, v)) in series.iter().zip(values).enumerate() {
        if s.len() != len || len == 0 {
            return Err(CalibrationError::Length { index, len: s.len() });
        }
        if !s.is_finite() || !v.is_finite() {
            return Err(CalibrationError::NonFinite { index });
        }
    }
    Ok(len)
}

/// Checks knot `index` of a curve: a series of the first knot's length (`first_len`, set by the
/// first), not empty, finite, with a finite value.
fn check_knot<const T: usize>(index: usize, s: &Series<T>, v: f32, first_len: &mut Option<usize>) -> Result<(), CalibrationError> {
    if s.is_empty() || *first_len.get_or_insert(s.len()) != s.len() {
        return Err(CalibrationError::Length { index, len: s.len() });
    }
    if !s.is_finite() || !v.is_finite() {
        return Err(CalibrationError::NonFinite { index });
    }
    Ok(())
}

/// Insertion sort by the first entry (bounded: at most [`MAX_FIT`]² steps; no panic path).
fn sort_by_first(pairs: &mut [[f32; 2]]) {
    for i in 1..pairs.len() {
        let mut j = i;
        while j > 0 {
            let Some([a, b]) = pairs.get_mut(j.saturating_sub(1)..=j) else {
                break;
            };
            if a[0] <= b[0] {
                break;
            }
            core::mem::swap(a, b);
            j = j.saturating_sub(1);
        }
    }
}

/// The response curve of a learned action: the mean series of the objects at [`KNOTS`] ranks of
/// the factor's value, joined by straight segments in series space. A series is read at the
/// nearest point of the curve, its value interpolated along that segment (and extrapolated up
/// to one segment beyond the end knots), so a response that changes direction in series space
/// as the value grows is followed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResponseCurve<const T: usize> {
    knots: [Series<T>; KNOTS],
    values: [f32; KNOTS],
    len: usize,
}

impl<const T: usize> ResponseCurve<T> {
    /// Fits the curve on `series` of objects whose factor has `values`: the objects sorted by
    /// value and cut into [`KNOTS`] groups of equal size (fewer for fewer than two objects a
    /// group), each group's mean series and mean value a knot.
    ///
    /// # Errors
    /// [`CalibrationError`]: a count out of range, series of mixed lengths, a non-finite
    /// sample or value.
    pub fn fit(series: &[Series<T>], values: &[f32]) -> Result<Self, CalibrationError> {
        let len = check(series, values)?;
        let n = series.len();
        // (value, index) pairs, sorted by value.
        let mut order = [[0.0f32; 2]; MAX_FIT];
        for (i, (o, &v)) in order.iter_mut().zip(values).enumerate() {
            *o = [v, count_f32(i)];
        }
        let used = order.get_mut(..n).unwrap_or(&mut []);
        sort_by_first(used);
        let groups = KNOTS.min(n / 2).max(1);
        let mut c = Self {
            knots: [Series::new(); KNOTS],
            values: [0.0; KNOTS],
            len: groups,
        };
        for (g, (knot, value)) in c.knots.iter_mut().zip(c.values.iter_mut()).enumerate().take(groups) {
            let cut = |g: usize| n.saturating_mul(g).checked_div(groups).unwrap_or(0);
            let (lo, hi) = (cut(g), cut(g.saturating_add(1)));
            knot.fill_from_flat(core::iter::repeat(0.0), len);
            let mut sum = 0.0f32;
            for [v, i] in used.iter().skip(lo).take(hi.saturating_sub(lo)) {
                if let Some(s) = series.get(crate::num::floor_count(*i)) {
                    knot.add_assign(s);
                }
                sum += v;
            }
            let k = count_f32(hi.saturating_sub(lo).max(1));
            knot.scale(1.0 / k);
            *value = sum / k;
        }
        Ok(c)
    }

    /// A curve from its knots (as [`ResponseCurve::knots`] gives them: a stored calibration).
    ///
    /// # Errors
    /// [`CalibrationError::Count`] for none or more than [`KNOTS`];
    /// [`CalibrationError::Length`] for knots of mixed or no length;
    /// [`CalibrationError::NonFinite`].
    pub fn from_knots<'a>(knots: impl Iterator<Item = (&'a Series<T>, f32)>) -> Result<Self, CalibrationError> {
        let mut c = Self::BLANK;
        let mut first_len = None;
        for (index, (s, v)) in knots.enumerate() {
            let (Some(slot), Some(value)) = (c.knots.get_mut(index), c.values.get_mut(index)) else {
                return Err(CalibrationError::Count {
                    series: index.saturating_add(1),
                    values: index.saturating_add(1),
                });
            };
            check_knot(index, s, v, &mut first_len)?;
            (*slot, *value) = (*s, v);
            c.len = index.saturating_add(1);
        }
        if c.len == 0 {
            return Err(CalibrationError::Count { series: 0, values: 0 });
        }
        Ok(c)
    }

    /// The knots in use: each one's mean series and mean value.
    pub fn knots(&self) -> impl Iterator<Item = (&Series<T>, f32)> {
        self.knots.iter().zip(self.values.iter().copied()).take(self.len)
    }

    /// The factor's value at the point of the curve nearest to `series`.
    ///
    /// # Errors
    /// [`CalibrationError::Length`] for a series of another length than the fit's,
    /// [`CalibrationError::NonFinite`], [`CalibrationError::Empty`] for a curve without knots.
    pub fn value(&self, series: &Series<T>) -> Result<f32, CalibrationError> {
        if self.len == 0 {
            return Err(CalibrationError::Empty);
        }
        let first = self.knots.first().map_or(0, Series::len);
        if series.len() != first {
            return Err(CalibrationError::Length {
                index: usize::MAX,
                len: series.len(),
            });
        }
        if !series.is_finite() {
            return Err(CalibrationError::NonFinite { index: usize::MAX });
        }
        let (Some(k0), Some(&v0)) = (self.knots.first(), self.values.first()) else {
            return Err(CalibrationError::Empty);
        };
        let mut best = (series.distance_sq(k0), v0);
        for g in 1..self.len {
            let (Some(a), Some(b), Some(&va), Some(&vb)) = (
                self.knots.get(g.saturating_sub(1)),
                self.knots.get(g),
                self.values.get(g.saturating_sub(1)),
                self.values.get(g),
            ) else {
                break;
            };
            let (mut ab, mut ax) = (0.0f32, 0.0f32);
            for ((p, q), x) in a.flat().iter().zip(b.flat()).zip(series.flat()) {
                ab += (q - p) * (q - p);
                ax += (x - p) * (q - p);
            }
            // The end segments reach one segment's length beyond their end knots, whose values
            // are their groups' means, not the extremes.
            let low = if g == 1 { -1.0 } else { 0.0 };
            let high = if g.saturating_add(1) == self.len { 2.0 } else { 1.0 };
            let t = if ab > 0.0 { (ax / ab).clamp(low, high) } else { 0.0 };
            let d: f32 = a
                .flat()
                .iter()
                .zip(b.flat())
                .zip(series.flat())
                .map(|((p, q), x)| {
                    let e = x - (p + t * (q - p));
                    e * e
                })
                .sum();
            if d < best.0 {
                best = (d, va + t * (vb - va));
            }
        }
        Ok(best.1)
    }
}

/// First bytes of a stored calibration.
pub const CALIBRATION_MAGIC: [u8; 4] = *b"CPCV";
/// Version of the stored calibration's layout; another version is refused.
pub const CALIBRATION_VERSION: u32 = 1;
/// Magic, version, the samples capacity T (u32 little endian each).
const HEADER: usize = 4 + 4 + 4;

impl<const T: usize> ResponseCurve<T> {
    /// A curve without knots: storage to load a stored one into ([`ResponseCurve::load_into`]);
    /// it reads no value.
    pub const BLANK: Self = Self {
        knots: [Series::new(); KNOTS],
        values: [0.0; KNOTS],
        len: 0,
    };

    /// Bytes of a stored curve: magic [`CALIBRATION_MAGIC`], [`CALIBRATION_VERSION`], the
    /// capacity T, every knot's series at capacity, the values, the knot count (little endian),
    /// then a CRC-32 (ISO-HDLC) of everything before it: a record for non-volatile memory or an
    /// uplink, the same bytes on every target ([`CalibratedCheckpoint`] carries it inside the learner's).
    #[allow(clippy::arithmetic_side_effects)]
    pub const STORED_SIZE: usize = HEADER + <[Series<T>; KNOTS]>::SIZE + <[f32; KNOTS]>::SIZE + usize::SIZE + 4;

    /// Writes the curve into `buf`; returns the bytes written ([`Self::STORED_SIZE`]).
    ///
    /// # Errors
    /// [`CalibrationError::Buffer`] when `buf` is shorter.
    pub fn store(&self, buf: &mut [u8]) -> Result<usize, CalibrationError> {
        let too_small = CalibrationError::Buffer {
            needed: Self::STORED_SIZE,
            given: buf.len(),
        };
        let (body, _) = buf.split_at_mut_checked(Self::STORED_SIZE.saturating_sub(4)).ok_or(too_small)?;
        let mut w = Writer::new(body);
        w.bytes(&CALIBRATION_MAGIC);
        CALIBRATION_VERSION.put(&mut w);
        u32::try_from(T).unwrap_or(u32::MAX).put(&mut w);
        self.knots.put(&mut w);
        self.values.put(&mut w);
        self.len.put(&mut w);
        let written = w.finish().ok_or(too_small)?;
        wire::seal(buf, written).ok_or(too_small)
    }

    /// Reads a stored curve, checking it as [`ResponseCurve::from_knots`] does.
    ///
    /// # Errors
    /// As [`ResponseCurve::load_into`].
    pub fn load(buf: &[u8]) -> Result<Self, CalibrationError> {
        let mut c = Self::BLANK;
        c.load_into(buf)?;
        Ok(c)
    }

    /// Reads a stored curve into this one, decoding in place (no copy of the curve on the
    /// stack: for small stacks). On an error the curve has no knots and reads no value.
    ///
    /// # Errors
    /// [`CalibrationError::Stored`] for bytes that end early, another magic, version or
    /// capacity, a CRC mismatch or a knot count beyond [`KNOTS`]; the errors of
    /// [`ResponseCurve::from_knots`] for knots it would refuse.
    pub fn load_into(&mut self, buf: &[u8]) -> Result<(), CalibrationError> {
        self.len = 0;
        let mut r = Self::verified(buf)?;
        self.knots.take_into(&mut r)?;
        self.values.take_into(&mut r)?;
        let len = usize::take(&mut r)?;
        if len > KNOTS {
            return Err(CalibrationError::Stored { what: "knot count" });
        }
        if len == 0 {
            return Err(CalibrationError::Count { series: 0, values: 0 });
        }
        let mut first_len = None;
        for (index, (s, v)) in self.knots.iter().zip(self.values.iter()).take(len).enumerate() {
            check_knot(index, s, *v, &mut first_len)?;
        }
        self.len = len;
        Ok(())
    }

    /// A reader at the knots of a stored curve whose header and CRC are right.
    fn verified(buf: &[u8]) -> Result<Reader<'_>, CalibrationError> {
        let bytes = buf.get(..Self::STORED_SIZE).ok_or(CalibrationError::Stored {
            what: "the bytes end early",
        })?;
        let mut r = Reader::new(bytes);
        if r.bytes::<4>()? != CALIBRATION_MAGIC {
            return Err(CalibrationError::Stored {
                what: "not a stored calibration (magic)",
            });
        }
        if u32::take(&mut r)? != CALIBRATION_VERSION {
            return Err(CalibrationError::Stored { what: "layout version" });
        }
        if usize::try_from(u32::take(&mut r)?).ok() != Some(T) {
            return Err(CalibrationError::Stored { what: "samples capacity" });
        }
        let (stored, computed) = wire::crcs(bytes).ok_or(CalibrationError::Stored { what: "CRC" })?;
        if stored != computed {
            return Err(CalibrationError::Stored {
                what: "CRC mismatch (corrupted)",
            });
        }
        Ok(r)
    }
}

#[cfg(test)]
mod tests;
