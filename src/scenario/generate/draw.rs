//! Portable random draws for the scenario generator, and the record of what was drawn.
//!
//! Every draw is integer arithmetic on the 64-bit outputs of a ChaCha8 stream, plus IEEE
//! `+ − × ÷ √` and `round`, which every platform computes to the same bit: no `rand`
//! distribution (their algorithms may change between versions) and no `sin`, `cos`, `exp`
//! or `ln` (the platform's libm may differ in the last bit). So a scenario file depends only
//! on `(family, seed, index)` and the generator version.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;
use std::collections::BTreeMap;

/// Seed number `index` (0-based) derived from `master`: SplitMix64's `(index + 1)`-th output,
/// `mix(master + (index + 1)·γ)` — the same function as `eval::run_seed`, written out here
/// because the scenario layer must not use `eval` (the files pinned in `tests/integration/generate.rs`,
/// generated with `run_seed`, would change if the two differed).
pub(super) fn index_seed(master: u64, index: usize) -> u64 {
    const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut z = master.wrapping_add((index as u64).wrapping_add(1).wrapping_mul(GAMMA));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A random stream and the named parameters drawn from it (the manifest's `params`).
pub(super) struct Draw {
    rng: ChaCha8Rng,
    params: BTreeMap<String, Value>,
}

impl Draw {
    /// ChaCha8 seeded with `seed` (`SeedableRng::seed_from_u64`, portable), stream `stream`.
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Self {
            rng,
            params: BTreeMap::new(),
        }
    }

    /// The parameters noted so far.
    pub fn into_params(self) -> BTreeMap<String, Value> {
        self.params
    }

    /// Notes a drawn parameter under `key` for the manifest.
    pub fn note(&mut self, key: &str, value: impl Into<Value>) {
        self.params.insert(key.to_string(), value.into());
    }

    /// Uniform in `[0, 1)`: the top 53 bits of one output.
    pub fn unit(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1_u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform on the grid `lo, lo + step, …` up to `hi` (inclusive): the round numbers a
    /// user writes (`step` > 0).
    pub fn grid(&mut self, lo: f64, hi: f64, step: f64) -> f64 {
        let n = ((hi - lo) / step + 1e-9).floor().max(0.0) as u64;
        round_to(lo + step * self.below(n + 1) as f64, step)
    }

    /// Uniform integer in `0..n` (`n` ≥ 1; 0 for `n` = 0). The modulo bias is below 2⁻⁵⁰
    /// for the small `n` used here.
    pub fn below(&mut self, n: u64) -> u64 {
        if n == 0 {
            0
        } else {
            self.rng.next_u64() % n
        }
    }

    /// Uniform integer in `lo..=hi`.
    pub fn int(&mut self, lo: usize, hi: usize) -> usize {
        lo + self.below((hi.saturating_sub(lo) + 1) as u64) as usize
    }

    /// `true` with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    /// One of `items`, uniformly (`items` not empty; the first for an empty slice is never
    /// asked for, the default is returned instead).
    pub fn pick<T: Copy + Default>(&mut self, items: &[T]) -> T {
        items
            .get(self.below(items.len() as u64) as usize)
            .copied()
            .unwrap_or_default()
    }

    /// A uniformly distributed unit vector: a point of the unit disc by rejection,
    /// normalised (only `√`).
    pub fn direction(&mut self) -> [f64; 2] {
        loop {
            let (x, y) = (self.uniform(-1.0, 1.0), self.uniform(-1.0, 1.0));
            let r2 = x * x + y * y;
            if r2 > 0.01 && r2 <= 1.0 {
                let r = r2.sqrt();
                return [x / r, y / r];
            }
        }
    }
}

/// `v` rounded to a multiple of `step` (> 0).
pub(super) fn round_to(v: f64, step: f64) -> f64 {
    let q = (v / step).round() * step;
    // Clean the representation: 0.30000000000000004 becomes 0.3 (digits of `step`).
    let digits = decimals(step);
    let scale = [1.0, 10.0, 100.0, 1000.0, 10_000.0, 100_000.0][digits.min(5)];
    let v = (q * scale).round() / scale;
    // No `-0.0` in the files.
    if v == 0.0 {
        0.0
    } else {
        v
    }
}

/// Decimal places of a step such as 0.05 (2) or 0.001 (3); at most 5.
fn decimals(step: f64) -> usize {
    let mut s = step;
    let mut d = 0;
    while d < 5 && (s - s.round()).abs() > 1e-9 {
        s *= 10.0;
        d += 1;
    }
    d
}

/// A coordinate rounded to 1 mm, as the files store them.
pub(super) fn mm(v: f64) -> f64 {
    round_to(v, 0.001)
}

/// A point rounded to 1 mm.
pub(super) fn mm2(p: [f64; 2]) -> [f64; 2] {
    [mm(p[0]), mm(p[1])]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_repeat_for_a_seed_and_differ_between_streams() {
        let take = |seed, stream| {
            let mut d = Draw::new(seed, stream);
            (0..8).map(|_| d.unit()).collect::<Vec<_>>()
        };
        assert_eq!(take(7, 1), take(7, 1));
        assert_ne!(take(7, 1), take(7, 2));
        assert_ne!(take(7, 1), take(8, 1));
    }

    #[test]
    fn grid_values_are_round_and_in_range() {
        let mut d = Draw::new(1, 0);
        for _ in 0..200 {
            let v = d.grid(0.3, 1.5, 0.05);
            assert!((0.3..=1.5).contains(&v), "{v}");
            assert_eq!(v, round_to(v, 0.05));
            assert!(format!("{v}").len() <= 4, "{v} is not a round number");
        }
        let hits: std::collections::BTreeSet<u64> = (0..400)
            .map(|_| (d.grid(0.0, 0.2, 0.1) * 10.0) as u64)
            .collect();
        assert_eq!(hits.into_iter().collect::<Vec<_>>(), vec![0, 1, 2]);
    }

    #[test]
    fn directions_are_unit_vectors_in_every_quadrant() {
        let mut d = Draw::new(3, 0);
        let mut quadrants = [0; 4];
        for _ in 0..400 {
            let [x, y] = d.direction();
            assert!(((x * x + y * y) - 1.0).abs() < 1e-12);
            quadrants[usize::from(x < 0.0) + 2 * usize::from(y < 0.0)] += 1;
        }
        assert!(quadrants.iter().all(|&q| q > 60), "{quadrants:?}");
    }

    #[test]
    fn rounding_to_mm() {
        assert_eq!(mm(1.23456), 1.235);
        assert!(mm(-0.0004).is_sign_positive());
        assert_eq!(round_to(0.1 + 0.2, 0.1), 0.3);
    }
}
