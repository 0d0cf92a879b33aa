//! The one seeded random-number generator of the crate: SplitMix64 (Steele,
//! Lea & Flood 2014) from `rand_xoshiro`, with the two conversions the
//! engine and the statistics use. Small, fast and the same on every platform,
//! so a seed names one placement, one run order, one set of optimiser starts.
//! Pure: `dem` and `doe` both import it and nothing else of each other.

use rand_core::{Rng as _, SeedableRng};
use rand_xoshiro::SplitMix64;

/// A seeded SplitMix64 stream.
#[derive(Debug, Clone)]
pub struct Rng(SplitMix64);

impl Rng {
    /// The scenarios' generator for `seed`: SplitMix64 started at
    /// `seed ^ 0x5DEE_CE66_D1CE_4E5B`.
    pub fn new(seed: u64) -> Self {
        Self::from_state(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }
    /// SplitMix64 started at `state` exactly (the design's run orders and
    /// the optimiser's starts).
    pub fn from_state(state: u64) -> Self {
        Rng(SplitMix64::seed_from_u64(state))
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }
    /// Uniform in [0, 1): the top 53 bits over 2^53.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published SplitMix64 stream (Vigna's reference `splitmix64.c`
    /// started at 1234567), so a seed keeps naming the same placements.
    #[test]
    fn the_stream_is_splitmix64() {
        let mut r = Rng::from_state(1234567);
        assert_eq!(r.next_u64(), 6457827717110365317);
        assert_eq!(r.next_u64(), 3203168211198807973);
        let u = Rng::from_state(7).uniform();
        assert!((0.0..1.0).contains(&u));
    }

    #[test]
    fn a_scenario_seed_is_mixed_before_it_starts() {
        assert_eq!(
            Rng::new(3).next_u64(),
            Rng::from_state(3 ^ 0x5DEE_CE66_D1CE_4E5B).next_u64()
        );
    }
}
