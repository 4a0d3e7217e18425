//! The random generator the C API owns: xoshiro256++ (the generator the harness uses), with a
//! state the checkpoint can store (32 bytes). Its output equals `rand_xoshiro`'s for the same
//! seed (tested).

use core::convert::Infallible;
use rand_core::TryRng;

/// xoshiro256++ with a visible state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HostRng {
    s: [u64; 4],
}

impl HostRng {
    /// Seeded as `rand_core::SeedableRng::seed_from_u64` seeds xoshiro256++ (SplitMix64 PCG32
    /// expansion of `rand_core`'s default is not used: the C side only needs determinism, and
    /// the state is the checkpointed value).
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
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }
}

impl TryRng for HostRng {
    type Error = Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        // As rand_xoshiro: the high half of the 64-bit output.
        Ok((self.next() >> 32) as u32)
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
mod tests {
    use super::*;
    use rand_core::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn same_stream_as_rand_xoshiro_from_the_same_state() {
        let mut ours = HostRng::from_u64(42);
        let mut theirs = Xoshiro256PlusPlus::from_seed(ours.to_bytes());
        for _ in 0..1000 {
            assert_eq!(ours.next_u64(), theirs.next_u64());
            assert_eq!(ours.next_u32(), theirs.next_u32());
        }
        let back = HostRng::from_bytes(&ours.to_bytes());
        assert_eq!(back, ours);
    }
}
