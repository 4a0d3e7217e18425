//! Uniform and normal samplers on any `rand_core` generator, with no std and no heap.
//!
//! The samplers are stateless functions of the generator, so the same seed gives the same
//! numbers on every platform that has IEEE-754 `f32` and the same `libm`.

use libm::{cosf, logf, sqrtf};
use rand_core::Rng;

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
