//! Seeded random streams. Each concern (placement, thresholds, noise) draws from its own
//! stream derived from the run seed and a fixed name, so adding draws to one concern never
//! shifts the numbers another concern sees, and a seed gives the same world on every platform.

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

/// The generator used everywhere in the simulator (PCG: portable and fast).
pub type SimRng = Pcg64Mcg;

/// A stream for `purpose`, derived from `seed` (FNV-1a of the name mixed into the seed).
pub fn stream(seed: u64, purpose: &str) -> SimRng {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in purpose.bytes() {
        hash ^= byte as u64;
        hash = hash.wrapping_mul(0x0100_0000_01b3);
    }
    SimRng::seed_from_u64(seed ^ hash.rotate_left(17))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(stream(7, "placement"), |r, _| Some(r.random()))
            .collect();
        let b: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(stream(7, "placement"), |r, _| Some(r.random()))
            .collect();
        let c: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(stream(7, "noise"), |r, _| Some(r.random()))
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }
}
