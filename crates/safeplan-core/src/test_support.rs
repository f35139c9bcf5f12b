//! Helpers of the unit tests: seeded uniform numbers without a random-number crate, so that a
//! test's points do not move when a dependency's generator changes.

/// `n` numbers in `[0, 1)` from a 64-bit linear congruential generator started at `seed`.
pub(crate) fn uniform_numbers(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect()
}
