//! Statistics of a Monte Carlo: proportions with Wilson intervals, means with Student-t
//! intervals. Every sum runs over the values in the order given (the callers sort runs by
//! index first), so the numbers do not depend on how the runs were scheduled.

use serde::Serialize;

/// Least-squares slope of `ln y` on `ln x` over the points with `x, y > 0` (NaN with fewer
/// than two): the exponent `a` of a power law `y = c·xᵃ` (`slap bench --scaling`).
///
/// ```
/// let pts: Vec<(f64, f64)> = [30.0, 60.0, 480.0].iter().map(|&x: &f64| (x, 0.3 * x.powf(1.5))).collect();
/// assert!((slap::eval::stats::log_log_slope(&pts) - 1.5).abs() < 1e-12);
/// ```
pub fn log_log_slope(points: &[(f64, f64)]) -> f64 {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return f64::NAN;
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    sxy / sxx
}

/// `z_{0.975}`, the two-sided 95% normal quantile.
pub const Z95: f64 = 1.959_963_984_540_054;

/// `t_{0.975}(ν)` for `ν = 1..=30` (standard tables, 6 significant digits).
const T975: [f64; 30] = [
    12.7062, 4.30265, 3.18245, 2.77645, 2.57058, 2.44691, 2.36462, 2.30600, 2.26216, 2.22814,
    2.20099, 2.17881, 2.16037, 2.14479, 2.13145, 2.11991, 2.10982, 2.10092, 2.09302, 2.08596,
    2.07961, 2.07387, 2.06866, 2.06390, 2.05954, 2.05553, 2.05183, 2.04841, 2.04523, 2.04227,
];

/// The two-sided 95% quantile `t_{0.975}(ν)` of Student's t with `ν ≥ 1` degrees of freedom:
/// a table for `ν ≤ 30`, beyond it the Cornish–Fisher expansion
/// `z + (z³+z)/(4ν) + (5z⁵+16z³+3z)/(96ν²) + (3z⁷+19z⁵+17z³−15z)/(384ν³)`
/// (Abramowitz & Stegun 26.7.5; error below 1e-5 for `ν > 30`).
///
/// # Panics
/// Never; `ν = 0` is treated as `ν = 1`.
///
/// ```
/// let t = slap::eval::stats::t975(10);
/// assert!((t - 2.228139).abs() < 1e-4);
/// ```
pub fn t975(nu: usize) -> f64 {
    let nu = nu.max(1);
    if nu <= T975.len() {
        return T975[nu - 1];
    }
    let (z, n) = (Z95, nu as f64);
    let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
    z + (z3 + z) / (4.0 * n)
        + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * n * n)
        + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * n * n * n)
}

/// Wilson's score interval at 95% for `k` successes in `n` trials (Wilson 1927):
///
/// ```text
/// centre = (p̂ + z²/2n) / (1 + z²/n),   half = z/(1 + z²/n) · √(p̂(1−p̂)/n + z²/4n²)
/// ```
///
/// Unlike the normal (Wald) interval it stays inside `[0, 1]` and is not degenerate at
/// `k = 0` or `k = n`. `None` for `n = 0`.
///
/// ```
/// let [lo, hi] = slap::eval::stats::wilson95(19, 20).unwrap();
/// assert!((lo - 0.7639).abs() < 1e-4 && (hi - 0.9911).abs() < 1e-4); // 19/20 → [0.764, 0.991]
/// ```
pub fn wilson95(k: usize, n: usize) -> Option<[f64; 2]> {
    if n == 0 {
        return None;
    }
    let (nf, z2) = (n as f64, Z95 * Z95);
    let p = k as f64 / nf;
    let denom = 1.0 + z2 / nf;
    let centre = (p + z2 / (2.0 * nf)) / denom;
    let half = Z95 / denom * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    Some([(centre - half).max(0.0), (centre + half).min(1.0)])
}

/// A proportion `count / n` with its Wilson 95% interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Proportion {
    /// Number of runs with the property.
    pub count: usize,
    /// Number of runs.
    pub n: usize,
    /// `count / n` (`null` when `n = 0`).
    pub rate: Option<f64>,
    /// Wilson 95% interval `[lo, hi]` (`null` when `n = 0`).
    pub wilson95: Option<[f64; 2]>,
}

impl Proportion {
    /// The proportion of `true` among `flags`.
    pub fn of(flags: impl IntoIterator<Item = bool>) -> Self {
        let (mut count, mut n) = (0, 0);
        for f in flags {
            n += 1;
            count += usize::from(f);
        }
        Self {
            count,
            n,
            rate: (n > 0).then(|| count as f64 / n as f64),
            wilson95: wilson95(count, n),
        }
    }
}

/// Location and spread of a sample, with a 95% Student-t interval for the mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeanStats {
    /// Number of (finite) values.
    pub n: usize,
    /// Values left out because they were not finite (recorded as `null` in `runs.jsonl`).
    pub missing: usize,
    /// Arithmetic mean.
    pub mean: Option<f64>,
    /// Sample standard deviation (`n − 1` in the denominator; `null` for `n < 2`).
    pub std: Option<f64>,
    /// `mean ± t_{0.975}(n−1)·std/√n` (`null` for `n < 2`).
    pub ci95: Option<[f64; 2]>,
    /// Median (mean of the middle two for even `n`).
    pub median: Option<f64>,
    /// Smallest value.
    pub min: Option<f64>,
    /// Largest value.
    pub max: Option<f64>,
}

impl MeanStats {
    /// Statistics of `values` (`None` entries count as missing). Sums run in the given order.
    pub fn of(values: impl IntoIterator<Item = Option<f64>>) -> Self {
        let all: Vec<Option<f64>> = values.into_iter().collect();
        let v: Vec<f64> = all
            .iter()
            .filter_map(|x| x.filter(|x| x.is_finite()))
            .collect();
        let missing = all.len() - v.len();
        let n = v.len();
        if n == 0 {
            return Self {
                n,
                missing,
                mean: None,
                std: None,
                ci95: None,
                median: None,
                min: None,
                max: None,
            };
        }
        let nf = n as f64;
        let mean = v.iter().sum::<f64>() / nf;
        let std = (n >= 2)
            .then(|| (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (nf - 1.0)).sqrt());
        let ci95 = std.map(|s| {
            let half = t975(n - 1) * s / nf.sqrt();
            [mean - half, mean + half]
        });
        let mut sorted = v.clone();
        sorted.sort_by(f64::total_cmp);
        let median = if n % 2 == 1 {
            sorted[n / 2]
        } else {
            0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
        };
        Self {
            n,
            missing,
            mean: Some(mean),
            std,
            ci95,
            median: Some(median),
            min: Some(sorted[0]),
            max: Some(sorted[n - 1]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_log_slope_of_power_laws() {
        for a in [0.5, 1.0, 2.0] {
            let pts: Vec<(f64, f64)> = [30.0, 60.0, 120.0, 480.0]
                .iter()
                .map(|&x: &f64| (x, 0.3 * x.powf(a)))
                .collect();
            assert!((log_log_slope(&pts) - a).abs() < 1e-12);
        }
        // Points with x or y ≤ 0 are left out; fewer than two usable points give NaN.
        assert!(log_log_slope(&[(1.0, 1.0)]).is_nan());
        assert!(log_log_slope(&[(0.0, 1.0), (2.0, 4.0)]).is_nan());
        assert!((log_log_slope(&[(1.0, 1.0), (-1.0, 3.0), (2.0, 4.0)]) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn wilson_matches_published_values() {
        // 19/20: [0.7639, 0.9911]; 0/10: [0, 0.2775]; 10/10: [0.7225, 1]; 5/10: [0.2366, 0.7634]
        // (the values in Newcombe 1998 and the usual calculators).
        let cases = [
            (19, 20, [0.76387, 0.99112]),
            (0, 10, [0.0, 0.27753]),
            (10, 10, [0.72247, 1.0]),
            (5, 10, [0.23659, 0.76341]),
        ];
        for (k, n, [lo, hi]) in cases {
            let [a, b] = wilson95(k, n).unwrap();
            assert!(
                (a - lo).abs() < 5e-5 && (b - hi).abs() < 5e-5,
                "{k}/{n}: [{a}, {b}]"
            );
        }
        assert_eq!(wilson95(0, 0), None);
    }

    #[test]
    fn t_quantiles_match_tables_and_the_normal_limit() {
        for (nu, t) in [(1, 12.7062), (5, 2.57058), (30, 2.04227), (40, 2.02108)] {
            assert!((t975(nu) - t).abs() < 1e-4, "nu {nu}: {}", t975(nu));
        }
        for (nu, t) in [(60, 2.00030), (120, 1.97993), (1000, 1.96234)] {
            assert!((t975(nu) - t).abs() < 1e-4, "nu {nu}: {}", t975(nu));
        }
        assert!((t975(1_000_000) - Z95).abs() < 1e-5);
    }

    #[test]
    fn mean_stats_of_a_small_sample() {
        let s = MeanStats::of(
            [1.0, 2.0, 3.0, 4.0, f64::NAN]
                .map(Some)
                .into_iter()
                .chain([None]),
        );
        assert_eq!((s.n, s.missing), (4, 2));
        assert_eq!(s.mean, Some(2.5));
        assert_eq!(s.median, Some(2.5));
        let sd = (5.0_f64 / 3.0).sqrt();
        assert!((s.std.unwrap() - sd).abs() < 1e-15);
        let [lo, hi] = s.ci95.unwrap();
        assert!(
            (hi - 2.5 - 3.18245 * sd / 2.0).abs() < 1e-12 && (2.5 - lo - (hi - 2.5)).abs() < 1e-12
        );
        let one = MeanStats::of([Some(7.0)]);
        assert_eq!((one.mean, one.std, one.ci95), (Some(7.0), None, None));
    }
}
