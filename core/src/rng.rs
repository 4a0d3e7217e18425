//! Uniform and normal samplers on any `rand_core` generator, with no std and no heap.
//!
//! The samplers are stateless functions of the generator, so the same seed gives the same
//! numbers on every platform that has IEEE-754 `f32` and the same `libm`. [`Xoshiro`] is the
//! generator the learner runs on, with a state a checkpoint can keep.

use core::convert::Infallible;
use libm::{cosf, logf, sqrtf};
use rand_core::{Rng, TryRng};

/// Uniform in `[0, 1)` with 24 random bits.
pub fn unit<R: Rng + ?Sized>(rng: &mut R) -> f32 {
    crate::num::u32_f32(rng.next_u32() >> 8) * (1.0 / 16_777_216.0)
}

/// Uniform in `[low, high)`.
pub fn uniform<R: Rng + ?Sized>(rng: &mut R, low: f32, high: f32) -> f32 {
    low + (high - low) * unit(rng)
}

/// Uniform index in `0..n` (`n > 0`), by Lemire's multiply-shift (bias below 2^-32 · n).
pub fn index<R: Rng + ?Sized>(rng: &mut R, n: usize) -> usize {
    (u64::from(rng.next_u32()).wrapping_mul(n as u64) >> 32) as usize
}

/// Standard normal sample by the Box-Muller transform (cosine branch).
pub fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f32 {
    // u1 in (0, 1] so that ln(u1) is finite.
    let u1 = 1.0 - unit(rng);
    let u2 = unit(rng);
    sqrtf(-2.0 * logf(u1)) * cosf(core::f32::consts::TAU * u2)
}

/// Normal sample with mean `mean` and standard deviation `sigma`.
pub fn normal<R: Rng + ?Sized>(rng: &mut R, mean: f32, sigma: f32) -> f32 {
    mean + sigma * standard_normal(rng)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_core::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn normal_has_unit_moments() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let n = 200_000;
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let x = f64::from(standard_normal(&mut rng));
            assert!(x.is_finite());
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "var {var}");
    }

    #[test]
    fn uniform_and_index_stay_in_range() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        for _ in 0..10_000 {
            let u = uniform(&mut rng, -0.5, 0.5);
            assert!((-0.5..0.5).contains(&u));
            assert!(index(&mut rng, 7) < 7);
        }
    }
}

/// xoshiro256++ with a visible state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Xoshiro {
    s: [u64; 4],
}

impl Xoshiro {
    /// Seeded as `rand_xoshiro`'s `Xoshiro256PlusPlus::seed_from_u64`: the state from
    /// SplitMix64 (tested: the same stream).
    pub fn from_u64(seed: u64) -> Self {
        let mut z = seed;
        let mut s = [0u64; 4];
        for v in &mut s {
            // SplitMix64.
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            *v = x ^ (x >> 31);
        }
        Self { s }
    }

    /// The state as 32 little-endian bytes.
    pub fn to_bytes(&self) -> [u8; 32] {
        let mut out = [0u8; 32];
        for (chunk, v) in out.chunks_exact_mut(8).zip(self.s) {
            for (d, b) in chunk.iter_mut().zip(v.to_le_bytes()) {
                *d = b;
            }
        }
        out
    }

    /// The generator of a stored state.
    pub fn from_bytes(bytes: &[u8; 32]) -> Self {
        let mut s = [0u64; 4];
        for (v, chunk) in s.iter_mut().zip(bytes.chunks_exact(8)) {
            let mut b = [0u8; 8];
            for (d, x) in b.iter_mut().zip(chunk) {
                *d = *x;
            }
            *v = u64::from_le_bytes(b);
        }
        Self { s }
    }

    fn next(&mut self) -> u64 {
        let [mut s0, mut s1, mut s2, mut s3] = self.s;
        let result = s0.wrapping_add(s3).rotate_left(23).wrapping_add(s0);
        let t = s1 << 17;
        s2 ^= s0;
        s3 ^= s1;
        s1 ^= s2;
        s0 ^= s3;
        s2 ^= t;
        s3 = s3.rotate_left(45);
        self.s = [s0, s1, s2, s3];
        result
    }
}

impl TryRng for Xoshiro {
    type Error = Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        // As rand_xoshiro: the high half of the 64-bit output.
        Ok(u32::try_from(self.next() >> 32).unwrap_or(u32::MAX))
    }

    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        Ok(self.next())
    }

    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        for chunk in dst.chunks_mut(8) {
            for (d, b) in chunk.iter_mut().zip(self.next().to_le_bytes()) {
                *d = b;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod xoshiro_tests {
    use super::*;
    use rand_core::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn same_stream_as_rand_xoshiro_from_the_same_state() {
        let mut ours = Xoshiro::from_u64(42);
        let mut theirs = Xoshiro256PlusPlus::from_seed(ours.to_bytes());
        for _ in 0..1000 {
            assert_eq!(ours.next_u64(), theirs.next_u64());
            assert_eq!(ours.next_u32(), theirs.next_u32());
        }
        let back = Xoshiro::from_bytes(&ours.to_bytes());
        assert_eq!(back, ours);
    }

    #[test]
    fn seeded_as_rand_xoshiro_seeds() {
        for seed in [0, 1, 42, u64::MAX] {
            let (mut ours, mut theirs) = (Xoshiro::from_u64(seed), Xoshiro256PlusPlus::seed_from_u64(seed));
            for _ in 0..100 {
                assert_eq!(ours.next_u64(), theirs.next_u64());
            }
        }
    }
}
