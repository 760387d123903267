//! A tiny seeded generator for callers: SplitMix64.
//!
//! The detector itself only ever sees a `rand_core::RngCore`; this is the one
//! we hand to tests, the simulator and the firmware so a board and a PC draw
//! the same numbers from the same seed. SplitMix64 (Steele, Lea & Flood 2014,
//! in Vigna's reference form) keeps one `u64` of state, has no bad seeds and
//! costs two multiplications per output on either a Cortex-M4 or an x86. It
//! is not cryptographic, and need not be.

use rand_core::{RngCore, SeedableRng, impls};

/// SplitMix64: state += golden gamma, then a multiply-xorshift finaliser.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

/// Weyl-sequence increment: 2^64 / golden ratio, odd.
const GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

impl SplitMix64 {
    /// A generator whose first output is Vigna's `splitmix64()` after
    /// `x = seed`.
    pub const fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits (also `RngCore::next_u64`, but `const`).
    pub const fn next(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GAMMA);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
}

impl RngCore for SplitMix64 {
    /// The high half of a 64-bit output: SplitMix64's high bits are its best.
    fn next_u32(&mut self) -> u32 {
        (self.next() >> 32) as u32
    }

    fn next_u64(&mut self) -> u64 {
        self.next()
    }

    fn fill_bytes(&mut self, dest: &mut [u8]) {
        impls::fill_bytes_via_next(self, dest);
    }

    fn try_fill_bytes(&mut self, dest: &mut [u8]) -> Result<(), rand_core::Error> {
        self.fill_bytes(dest);
        Ok(())
    }
}

impl SeedableRng for SplitMix64 {
    type Seed = [u8; 8];

    /// The seed bytes are the little-endian initial state.
    fn from_seed(seed: Self::Seed) -> Self {
        SplitMix64::new(u64::from_le_bytes(seed))
    }

    /// Overridden so `seed_from_u64(s)` is exactly `SplitMix64::new(s)`
    /// (rand_core's default would first scramble the seed through a PCG).
    fn seed_from_u64(state: u64) -> Self {
        SplitMix64::new(state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_reference_outputs() {
        // Vigna's splitmix64.c with x = 0 (values also checked against an
        // independent Python transcription of the same C code).
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xe220_a839_7b1d_cdaf);
        assert_eq!(r.next_u64(), 0x6e78_9e6a_a1b9_65f4);
        assert_eq!(r.next_u64(), 0x06c4_5d18_8009_454f);
    }

    #[test]
    fn seeding_paths_agree() {
        let a = SplitMix64::seed_from_u64(0x1234_5678_9abc_def0);
        let b = SplitMix64::from_seed(0x1234_5678_9abc_def0u64.to_le_bytes());
        assert_eq!(a, b);
        assert_eq!(a, SplitMix64::new(0x1234_5678_9abc_def0));
    }

    #[test]
    fn u32_is_high_half_and_bytes_are_le_words() {
        let mut a = SplitMix64::new(42);
        let mut b = a.clone();
        let w = b.next_u64();
        assert_eq!(a.next_u32(), (w >> 32) as u32);
        let mut c = SplitMix64::new(42);
        let mut bytes = [0u8; 11];
        c.fill_bytes(&mut bytes);
        // rand_core fills whole words, and a tail of ≤ 4 bytes from next_u32.
        let mut d = SplitMix64::new(42);
        let w0 = d.next_u64().to_le_bytes();
        let w1 = ((d.next_u64() >> 32) as u32).to_le_bytes();
        assert_eq!(bytes[..8], w0);
        assert_eq!(bytes[8..], w1[..3]);
    }
}
