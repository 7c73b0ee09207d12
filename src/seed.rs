//! Seed mixing for reproducible worlds: every random choice is seeded from explicit seeds
//! through this one function, never from the clock or the thread schedule.

/// SplitMix64 step of `seed` advanced by `i`: independent, well-spread seeds (for patch ids,
/// for the draws of one id, for a patch's generator) from a single seed.
#[must_use]
pub fn mix(seed: u64, i: u64) -> u64 {
    let mut z = seed.wrapping_add(i.wrapping_add(1).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    #[test]
    fn mix_spreads_neighbouring_inputs() {
        let seeds: std::collections::BTreeSet<u64> = (0..1000).map(|i| super::mix(42, i)).collect();
        assert_eq!(seeds.len(), 1000);
        assert_ne!(super::mix(42, 0), super::mix(43, 0));
    }
}
