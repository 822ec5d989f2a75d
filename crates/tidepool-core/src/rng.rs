//! Seeded, reproducible random streams: every random choice in Tidepool comes from a
//! ChaCha stream derived from the run's master seed and a label, never from the clock.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The random generator used everywhere (portable and reproducible across platforms).
pub type Rng = ChaCha8Rng;

/// SplitMix64 finaliser: mixes a 64-bit value into a well-spread one.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A sub-seed for `(label, index)` under `master`, so that e.g. scenario 3 or the
/// mission of planner "entropy" on field 7 gets the same stream at any thread count.
pub fn derive_seed(master: u64, label: &str, index: u64) -> u64 {
    let mut h = mix(master);
    for b in label.bytes() {
        h = mix(h ^ u64::from(b));
    }
    mix(h ^ index.wrapping_mul(0xA24B_AED4_963E_E407))
}

/// A generator for `(label, index)` under `master`.
pub fn stream(master: u64, label: &str, index: u64) -> Rng {
    Rng::seed_from_u64(derive_seed(master, label, index))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng as _;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u64 = stream(7, "scenario", 1).random();
        let b: u64 = stream(7, "scenario", 1).random();
        let c: u64 = stream(7, "scenario", 2).random();
        let d: u64 = stream(7, "mission", 1).random();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
    }
}
