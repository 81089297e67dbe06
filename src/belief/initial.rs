//! Initial beliefs (SPEC §2): mixtures of axis-aligned Gaussians and uniform boxes.

use super::Particles;
use crate::{Error, Result};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};

/// A mixture prior `b_0 = Σ_k π_k p_k(x)`; a single Gaussian, a Gaussian mixture and a
/// uniform box are all special cases.
///
/// ```
/// use rand::SeedableRng;
/// use slap::belief::{Component, ComponentKind, InitialBelief};
/// let prior = InitialBelief {
///     components: vec![
///         Component { weight: 0.25, kind: ComponentKind::Gaussian { mean: vec![-2.0, 0.0], std: vec![0.1, 0.1] } },
///         Component { weight: 0.75, kind: ComponentKind::Uniform { low: vec![1.0, -1.0], high: vec![3.0, 1.0] } },
///     ],
/// };
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
/// let p = prior.sample(8, &mut rng).unwrap();
/// // Systematic allocation: exactly 2 of 8 particles from the first component.
/// assert_eq!((0..8).filter(|&i| p.state(i)[0] < 0.0).count(), 2);
/// ```
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InitialBelief {
    /// Mixture components; weights are positive and sum to one.
    pub components: Vec<Component>,
}

/// One mixture component: its weight `π_k` and its distribution.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Component {
    /// Mixture weight `π_k` (positive; all weights sum to one).
    pub weight: f64,
    /// The distribution.
    #[serde(flatten)]
    pub kind: ComponentKind,
}

/// Distribution of one component, per state component in state units (m, rad).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ComponentKind {
    /// Axis-aligned Gaussian `N(mean, diag(std²))`.
    Gaussian {
        /// Mean, one entry per state component.
        mean: Vec<f64>,
        /// Standard deviation (> 0), one entry per state component.
        std: Vec<f64>,
    },
    /// Uniform on the box `[low, high)`.
    Uniform {
        /// Lower corner.
        low: Vec<f64>,
        /// Upper corner (each entry > the corresponding `low`).
        high: Vec<f64>,
    },
}

/// Tolerance on `|Σ π_k − 1|`.
const WEIGHT_SUM_TOLERANCE: f64 = 1e-9;

impl InitialBelief {
    /// Checks the prior against a state dimension `dim`: at least one component, weights
    /// positive and finite summing to one within 1e-9, vectors of length `dim`, all
    /// entries finite, `std > 0`, `low < high`.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the component index and field.
    pub fn validate(&self, dim: usize) -> Result<()> {
        if self.components.is_empty() {
            return Err(Error::InvalidInput(
                "initial belief has no components".into(),
            ));
        }
        let bad = |k: usize, field: &str, what: String| {
            Err(Error::InvalidInput(format!(
                "initial belief component {k}: `{field}` {what}"
            )))
        };
        for (k, c) in self.components.iter().enumerate() {
            if !(c.weight.is_finite() && c.weight > 0.0) {
                return bad(
                    k,
                    "weight",
                    format!("must be positive and finite, got {}", c.weight),
                );
            }
            let (fields, pair): ([&str; 2], [&Vec<f64>; 2]) = match &c.kind {
                ComponentKind::Gaussian { mean, std } => (["mean", "std"], [mean, std]),
                ComponentKind::Uniform { low, high } => (["low", "high"], [low, high]),
            };
            for (field, v) in fields.iter().zip(pair) {
                if v.len() != dim {
                    return bad(k, field, format!("has {} entries, expected {dim}", v.len()));
                }
                if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                    return bad(k, field, format!("entry {i} is not finite ({})", v[i]));
                }
            }
            match &c.kind {
                ComponentKind::Gaussian { std, .. } => {
                    if let Some(i) = std.iter().position(|s| *s <= 0.0) {
                        return bad(k, "std", format!("entry {i} must be > 0, got {}", std[i]));
                    }
                }
                ComponentKind::Uniform { low, high } => {
                    if let Some(i) = low.iter().zip(high).position(|(l, h)| l >= h) {
                        return bad(
                            k,
                            "high",
                            format!("entry {i} must exceed `low` ({} ≥ {})", low[i], high[i]),
                        );
                    }
                }
            }
        }
        let total: f64 = self.components.iter().map(|c| c.weight).sum();
        if (total - 1.0).abs() > WEIGHT_SUM_TOLERANCE {
            return Err(Error::InvalidInput(format!(
                "initial belief component weights sum to {total}, expected 1"
            )));
        }
        Ok(())
    }

    /// State dimension implied by the first component (0 without components).
    pub fn dim(&self) -> usize {
        self.components.first().map_or(0, |c| match &c.kind {
            ComponentKind::Gaussian { mean, .. } => mean.len(),
            ComponentKind::Uniform { low, .. } => low.len(),
        })
    }

    /// Draws exactly `n` equal-weight particles.
    ///
    /// Component `k` receives `n_k = ⌊n·C_k + ½⌋ − ⌊n·C_{k−1} + ½⌋` particles, with
    /// `C_k = Σ_{j≤k} π_j` (systematic allocation with a fixed offset), so the counts are
    /// deterministic, within one of `n·π_k`, and sum to `n`; particles are ordered by
    /// component. Angles are not wrapped: call [`Particles::normalize_states`] if a
    /// Gaussian heading can leave (−π, π].
    ///
    /// # Errors
    /// [`Error::InvalidInput`] if `n = 0` or [`InitialBelief::validate`] fails for
    /// [`InitialBelief::dim`].
    pub fn sample<R: Rng + ?Sized>(&self, n: usize, rng: &mut R) -> Result<Particles> {
        let dim = self.dim();
        self.validate(dim)?;
        if n == 0 {
            return Err(Error::InvalidInput("cannot sample zero particles".into()));
        }
        let total: f64 = self.components.iter().map(|c| c.weight).sum();
        let mut states = Vec::with_capacity(n * dim);
        let mut cumulative = 0.0;
        let mut allocated = 0usize;
        for (k, c) in self.components.iter().enumerate() {
            cumulative += c.weight / total;
            let upto = if k + 1 == self.components.len() {
                n
            } else {
                ((n as f64 * cumulative + 0.5).floor() as usize).min(n)
            };
            for _ in allocated..upto {
                match &c.kind {
                    ComponentKind::Gaussian { mean, std } => {
                        for (m, s) in mean.iter().zip(std) {
                            let e: f64 = StandardNormal.sample(rng);
                            states.push(m + s * e);
                        }
                    }
                    ComponentKind::Uniform { low, high } => {
                        for (l, h) in low.iter().zip(high) {
                            let t: f64 = rng.random();
                            states.push(l + (h - l) * t);
                        }
                    }
                }
            }
            allocated = upto;
        }
        Particles::uniform_weights(dim, states)
    }

    /// Draws one state from the mixture: the component by one uniform `u ∈ [0, 1)` against
    /// the cumulative normalised weights (component `k` when `C_{k−1} ≤ u < C_k`), then its
    /// coordinates as in [`InitialBelief::sample`]. Unlike `sample(1, ·)` (which always
    /// allocates its one particle to the first component) every component is drawn with
    /// probability `π_k`. Angles are not wrapped.
    ///
    /// # Errors
    /// As [`InitialBelief::validate`] for [`InitialBelief::dim`].
    pub fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<Vec<f64>> {
        self.validate(self.dim())?;
        let total: f64 = self.components.iter().map(|c| c.weight).sum();
        let u: f64 = rng.random();
        let mut cumulative = 0.0;
        let last = self.components.len() - 1;
        let chosen = self
            .components
            .iter()
            .enumerate()
            .find(|(k, c)| {
                cumulative += c.weight / total;
                *k == last || u < cumulative
            })
            .map(|(_, c)| c)
            .ok_or_else(|| Error::InvalidInput("initial belief has no components".into()))?;
        Ok(match &chosen.kind {
            ComponentKind::Gaussian { mean, std } => mean
                .iter()
                .zip(std)
                .map(|(m, s)| {
                    let e: f64 = StandardNormal.sample(rng);
                    m + s * e
                })
                .collect(),
            ComponentKind::Uniform { low, high } => low
                .iter()
                .zip(high)
                .map(|(l, h)| {
                    let t: f64 = rng.random();
                    l + (h - l) * t
                })
                .collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn draw_picks_components_by_weight() {
        let b = InitialBelief {
            components: vec![
                gaussian(0.25, vec![-5.0, 0.0], vec![0.1, 0.1]),
                uniform(0.75, vec![4.0, 0.0], vec![6.0, 1.0]),
            ],
        };
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let n = 20_000;
        let mut right = 0;
        for _ in 0..n {
            let x = b.draw(&mut rng).unwrap();
            if x[0] > 0.0 {
                assert!((4.0..6.0).contains(&x[0]) && (0.0..1.0).contains(&x[1]));
                right += 1;
            } else {
                assert!((x[0] + 5.0).abs() < 1.0);
            }
        }
        // 0.75 ± 5 standard errors of a proportion over 20 000 draws.
        let p = right as f64 / n as f64;
        assert!(
            (p - 0.75).abs() < 5.0 * (0.75f64 * 0.25 / n as f64).sqrt(),
            "{p}"
        );
        assert!(InitialBelief { components: vec![] }.draw(&mut rng).is_err());
    }

    fn gaussian(weight: f64, mean: Vec<f64>, std: Vec<f64>) -> Component {
        Component {
            weight,
            kind: ComponentKind::Gaussian { mean, std },
        }
    }

    fn uniform(weight: f64, low: Vec<f64>, high: Vec<f64>) -> Component {
        Component {
            weight,
            kind: ComponentKind::Uniform { low, high },
        }
    }

    fn message(b: &InitialBelief, dim: usize) -> String {
        b.validate(dim).unwrap_err().to_string()
    }

    #[test]
    fn validation_names_component_and_field() {
        let ok = gaussian(0.5, vec![0.0, 0.0], vec![1.0, 1.0]);
        let case = |c: Component| InitialBelief {
            components: vec![ok.clone(), c],
        };
        let m = message(&case(gaussian(0.5, vec![0.0], vec![1.0, 1.0])), 2);
        assert!(m.contains("component 1") && m.contains("`mean`"), "{m}");
        let m = message(&case(gaussian(0.5, vec![0.0, 0.0], vec![1.0, 0.0])), 2);
        assert!(
            m.contains("component 1") && m.contains("`std`") && m.contains("entry 1"),
            "{m}"
        );
        let m = message(&case(uniform(0.5, vec![0.0, 1.0], vec![1.0, 1.0])), 2);
        assert!(m.contains("component 1") && m.contains("`high`"), "{m}");
        let m = message(&case(uniform(0.5, vec![0.0, f64::NAN], vec![1.0, 2.0])), 2);
        assert!(m.contains("`low`") && m.contains("not finite"), "{m}");
        let m = message(&case(gaussian(-0.5, vec![0.0, 0.0], vec![1.0, 1.0])), 2);
        assert!(m.contains("component 1") && m.contains("`weight`"), "{m}");
        let m = message(&case(gaussian(0.4, vec![0.0, 0.0], vec![1.0, 1.0])), 2);
        assert!(m.contains("sum to"), "{m}");
        assert!(case(ok.clone()).validate(2).is_ok());
        assert!(case(ok.clone()).validate(3).is_err());
        assert!(InitialBelief { components: vec![] }.validate(2).is_err());
    }

    #[test]
    fn allocation_is_systematic_and_exact() {
        let b = InitialBelief {
            components: vec![
                uniform(0.3, vec![-3.0], vec![-2.0]),
                uniform(0.7, vec![2.0], vec![3.0]),
            ],
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for n in [1, 2, 3, 10, 11, 1000, 1001] {
            let p = b.sample(n, &mut rng).unwrap();
            assert_eq!(p.len(), n);
            let left = (0..n).filter(|&i| p.state(i)[0] < 0.0).count();
            assert!(
                (left as f64 - 0.3 * n as f64).abs() <= 0.5 + 1e-12,
                "n={n} left={left}"
            );
            assert!((0..n).all(|i| {
                let x = p.state(i)[0];
                (-3.0..-2.0).contains(&x) || (2.0..3.0).contains(&x)
            }));
            assert!(p
                .weights()
                .iter()
                .all(|w| (w - 1.0 / n as f64).abs() < 1e-15));
        }
        assert!(b.sample(0, &mut rng).is_err());
    }

    #[test]
    fn gaussian_moments_and_reproducibility() {
        let b = InitialBelief {
            components: vec![gaussian(1.0, vec![1.0, -2.0], vec![0.5, 2.0])],
        };
        let n = 20_000;
        let p = b.sample(n, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        let q = b.sample(n, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        assert_eq!(p, q);
        let model = crate::model::Holonomic2d {
            process_noise: [0.0; 2],
            u_max: 1.0,
        };
        let (m, c) = (p.mean(&model), p.covariance(&model));
        // 4 standard errors: σ/√n for the mean, σ²·√(2/n) for the variance.
        assert!((m[0] - 1.0).abs() < 4.0 * 0.5 / (n as f64).sqrt());
        assert!((m[1] + 2.0).abs() < 4.0 * 2.0 / (n as f64).sqrt());
        assert!((c[(0, 0)] - 0.25).abs() < 4.0 * 0.25 * (2.0 / n as f64).sqrt());
        assert!((c[(1, 1)] - 4.0).abs() < 4.0 * 4.0 * (2.0 / n as f64).sqrt());
    }

    #[test]
    fn deserialises_flat_components() {
        let b: InitialBelief = serde_json::from_str(
            r#"{"components": [
                {"weight": 0.5, "kind": "gaussian", "mean": [0, 0], "std": [1, 1]},
                {"weight": 0.5, "kind": "uniform", "low": [0, 0], "high": [1, 1]}
            ]}"#,
        )
        .unwrap();
        assert_eq!(
            b.components[1],
            uniform(0.5, vec![0.0, 0.0], vec![1.0, 1.0])
        );
        assert!(b.validate(2).is_ok());
    }
}
