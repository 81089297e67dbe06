//! Per-run seeds of a Monte Carlo, derived from the scenario's master seed.

/// SplitMix64's increment (the golden-ratio constant `⌊2⁶⁴/φ⌋`, odd).
const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function (Steele, Lea, Flood 2014; Vigna's reference code): a
/// bijective mix of 64 bits.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Seed of Monte Carlo run `index` (0-based): the `(index + 1)`-th output of a SplitMix64
/// generator whose state starts at `master`,
///
/// ```text
/// seed_i = mix(master + (i + 1)·γ),   γ = 0x9E3779B97F4A7C15 (wrapping arithmetic)
/// ```
///
/// It depends only on `master` and `index` — not on the number of runs, the shard or the
/// thread that runs it — and distinct indices give distinct seeds (`mix` is a bijection and
/// `γ` is odd, so `i ↦ master + (i+1)γ` is injective modulo 2⁶⁴).
///
/// ```
/// use slap::eval::run_seed;
/// assert_eq!(run_seed(0, 0), 0xE220_A839_7B1D_CDAF); // SplitMix64(0)'s first output
/// assert_ne!(run_seed(1, 0), run_seed(1, 1));
/// ```
pub fn run_seed(master: u64, index: usize) -> u64 {
    mix(master.wrapping_add((index as u64).wrapping_add(1).wrapping_mul(GAMMA)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_splitmix64_reference_sequence() {
        // First outputs of Vigna's splitmix64.c seeded with 1234567.
        let expected = [
            6_457_827_717_110_365_317_u64,
            3_203_168_211_198_807_973,
            9_817_491_932_198_370_423,
            4_593_380_528_125_082_431,
            16_408_922_859_458_223_821,
        ];
        for (i, e) in expected.iter().enumerate() {
            assert_eq!(run_seed(1_234_567, i), *e, "output {i}");
        }
    }
}
