//! Filter step 2, reweighting: multiply in the observation likelihood in log space
//! (SPEC §2).

use super::Particles;
use crate::model::Sensor;
use crate::{Error, Result};

/// Depletion bound on the best particle's `χ² = Σ_k (r_k/σ_k)²` over the visible readings:
/// `−2 ln(f64::MIN_POSITIVE) ≈ 1416.79`. Beyond it even the best particle's Gaussian
/// factor `exp(−χ²/2)` underflows double precision — "every likelihood underflows" in
/// SPEC §2 — and the observation is treated as uninformative (the filter reports depletion
/// instead of collapsing the belief onto one particle on the strength of a reading many
/// tens of standard deviations away from every particle).
pub const DEPLETION_CHI2: f64 = 1_416.792_837_064_528;

/// What [`reweight`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReweightReport {
    /// `ln Σ_i w^i p(z | x^i)`, the log of the filter's estimate of the observation density
    /// `p(z_t | z_{1:t−1})` (in units of ln(1/∏ reading units)); 0 when no reading is
    /// visible, `−∞` when every likelihood is exactly zero. Never NaN.
    pub log_evidence: f64,
    /// Every likelihood underflowed (all log-weights non-finite, or the best particle's `χ²`
    /// exceeds [`DEPLETION_CHI2`]); the weights were left unchanged.
    pub depleted: bool,
    /// Number of readings that entered the likelihood (`mask` entries that were `true`).
    pub visible: usize,
    /// The best particle's `χ² = Σ_k (r_k/σ_k)²` over the visible readings (0 when none is
    /// visible, `+∞` when no particle has a finite log-weight): how well the cloud explains
    /// the reading at all ([`super::ParticleFilter`]'s injection test).
    pub min_chi2: f64,
}

/// Adds the Gaussian log-likelihood of the visible readings to every log-weight and
/// renormalises with log-sum-exp.
///
/// For particle `i`, with `r = sensor.residual(z, h(x^i))` (angles wrapped) and
/// `σ = sensor.noise_std(x^i)` (state-dependent):
///
/// ```text
/// ℓ_i = Σ_{k visible} [ −½ (r_k/σ_k)² − ln σ_k − ½ ln 2π ]
/// ln w^i ← ln w^i + ℓ_i − LSE_j(ln w^j + ℓ_j),   LSE(a) = m + ln Σ exp(a_j − m), m = max a
/// ```
///
/// A particle whose `ℓ_i` is `−∞` (zero likelihood) gets weight zero; a NaN or `+∞` `ℓ_i`
/// (a sensor whose `observe` or `noise_std` gave NaN, or σ = 0) is an error. If no particle
/// keeps a finite log-weight, or the smallest `χ²` exceeds
/// [`DEPLETION_CHI2`], the weights are left as they were and `depleted` is set. Readings with
/// `mask[k] = false` are ignored and may hold any value (NaN included).
///
/// # Errors
/// [`Error::InvalidInput`] if `z` or `mask` does not have `sensor.dim_z()` entries, the
/// particles do not fit the sensor's state size, or a visible reading is not finite;
/// [`Error::NonFinite`] naming the particle if its log-likelihood is NaN or `+∞` (`step` 0:
/// the filter does not know the loop step). The particles are untouched then.
pub fn reweight(
    particles: &mut Particles,
    sensor: &dyn Sensor,
    z: &[f64],
    mask: &[bool],
) -> Result<ReweightReport> {
    reweight_robust(particles, sensor, z, mask, 0.0)
}

pub use crate::model::OUTLIER_HALF_WIDTH;

/// [`reweight`] with a heavy-tailed likelihood: each reading is an inlier with probability
/// `1 − ε` or an outlier (garbage) with probability `ε = outlier_probability` (the
/// "Gaussian + uniform" mixture of Thrun, Burgard and Fox, *Probabilistic Robotics*, §6.3):
///
/// ```text
/// p(z_k | x) = (1 − ε)·N(r_k; 0, σ_k²) + ε / (2 W σ_k),     W = OUTLIER_HALF_WIDTH
/// ```
///
/// summed in log space. A reading far from every particle then contributes about the same
/// factor to every weight instead of collapsing the cloud onto the particle nearest to the
/// garbage. With `ε = 0` this is exactly [`reweight`]. With `ε > 0` depletion means that no
/// particle has a single reading whose Gaussian term beats the outlier floor (nothing is
/// explained: a kidnapped robot, not an outlier); the weights are left unchanged then.
///
/// The per-particle terms are [`Sensor::log_likelihood`]'s: the formulas above for sensors
/// with labelled readings (its provided form), the likelihood marginalised over the data
/// association for unlabelled ones ([`crate::model::Association::Unlabelled`]).
///
/// # Errors
/// As [`reweight`]; [`Error::InvalidInput`] if `outlier_probability` is not in `[0, 1)`.
pub fn reweight_robust(
    particles: &mut Particles,
    sensor: &dyn Sensor,
    z: &[f64],
    mask: &[bool],
    outlier_probability: f64,
) -> Result<ReweightReport> {
    let eps = outlier_probability;
    if !(0.0..1.0).contains(&eps) {
        return Err(Error::InvalidInput(format!(
            "outlier probability must lie in [0, 1), got {eps}"
        )));
    }
    check_observation(sensor, z, mask)?;
    let visible = mask.iter().filter(|m| **m).count();
    if visible == 0 {
        return Ok(ReweightReport {
            log_evidence: 0.0,
            depleted: false,
            visible,
            min_chi2: 0.0,
        });
    }
    let mut scratch = vec![0.0; 3 * sensor.dim_z()];
    let mut log_w = Vec::with_capacity(particles.len());
    let mut min_chi2 = f64::INFINITY;
    let mut most_inliers = 0;
    for i in 0..particles.len() {
        let x = particles.state(i);
        let terms = sensor.log_likelihood(x, z, mask, eps, &mut scratch);
        let (chi2, ll, inliers) = (terms.chi2, terms.log_likelihood, terms.inliers);
        if ll.is_nan() || ll == f64::INFINITY {
            return Err(Error::NonFinite {
                quantity: format!(
                    "observation log-likelihood of particle {i} (sensor observe/noise_std)"
                ),
                step: 0,
                value: ll,
            });
        }
        let lw = particles.log_weights()[i] + ll;
        if lw.is_finite() {
            min_chi2 = min_chi2.min(chi2);
            most_inliers = most_inliers.max(inliers);
            log_w.push(lw);
        } else {
            log_w.push(f64::NEG_INFINITY);
        }
    }
    let lse = log_sum_exp(&log_w);
    let unexplained = if eps > 0.0 {
        most_inliers == 0
    } else {
        min_chi2 > DEPLETION_CHI2
    };
    if !lse.is_finite() || unexplained {
        return Ok(ReweightReport {
            log_evidence: lse,
            depleted: true,
            visible,
            min_chi2,
        });
    }
    log_w.iter_mut().for_each(|lw| *lw -= lse);
    particles.set_normalized_log_weights(&log_w);
    Ok(ReweightReport {
        log_evidence: lse,
        depleted: false,
        visible,
        min_chi2,
    })
}

/// `ln Σ exp(a_j)`, stable: `m + ln Σ exp(a_j − m)` with `m = max a`; `−∞` if every entry
/// is `−∞` (or the slice is empty). Entries must not be NaN or `+∞`.
pub fn log_sum_exp(a: &[f64]) -> f64 {
    let m = a.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + a.iter().map(|v| (v - m).exp()).sum::<f64>().ln()
}

/// Checks an observation against the sensor: sizes and finiteness of the visible readings.
pub(crate) fn check_observation(sensor: &dyn Sensor, z: &[f64], mask: &[bool]) -> Result<()> {
    let m = sensor.dim_z();
    if z.len() != m || mask.len() != m {
        return Err(Error::InvalidInput(format!(
            "observation has {} readings and mask {} entries, the sensor gives {m}",
            z.len(),
            mask.len()
        )));
    }
    if let Some(k) = (0..m).find(|&k| mask[k] && !z[k].is_finite()) {
        return Err(Error::InvalidInput(format!(
            "visible reading {k} is not finite ({})",
            z[k]
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{InfoAggregation, Landmark, NoiseGrowth, RangeBearing};
    use nalgebra::DMatrix;

    /// `z = (x_0, x_1)` repeated `copies` times with constant noise `sigma`.
    struct Repeated {
        copies: usize,
        sigma: f64,
    }

    impl Sensor for Repeated {
        fn dim_z(&self) -> usize {
            2 * self.copies
        }
        fn observe(&self, x: &[f64], z: &mut [f64]) {
            for c in z.chunks_exact_mut(2) {
                c.copy_from_slice(&x[..2]);
            }
        }
        fn jacobian(&self, _x: &[f64], h: &mut DMatrix<f64>) {
            h.fill(0.0);
        }
        fn noise_std(&self, _x: &[f64], std: &mut [f64]) {
            std.fill(self.sigma);
        }
        fn info_cost(&self, _x: &[f64], _s: &DMatrix<f64>, _grad: Option<&mut [f64]>) -> f64 {
            0.0
        }
    }

    fn grid_particles() -> Particles {
        let states: Vec<f64> = (0..50).flat_map(|i| [i as f64 * 0.1 - 2.5, 0.3]).collect();
        Particles::uniform_weights(2, states).unwrap()
    }

    #[test]
    fn depletion_constant_is_the_double_underflow_bound() {
        assert!((DEPLETION_CHI2 + 2.0 * f64::MIN_POSITIVE.ln()).abs() < 1e-9);
    }

    #[test]
    fn weights_are_the_normalised_gaussian_likelihood() {
        let mut p = grid_particles();
        let s = Repeated {
            copies: 1,
            sigma: 0.5,
        };
        let r = reweight(&mut p, &s, &[0.2, 0.3], &[true, true]).unwrap();
        let lik: Vec<f64> = (0..p.len())
            .map(|i| (-0.5 * ((p.state(i)[0] - 0.2) / 0.5).powi(2)).exp())
            .collect();
        let total: f64 = lik.iter().sum();
        for (w, l) in p.weights().iter().zip(&lik) {
            assert!((w - l / total).abs() < 1e-14);
        }
        // Evidence: (1/N) Σ N(z; x_i, σ²I) with both readings.
        let norm = 1.0 / (2.0 * std::f64::consts::PI * 0.25);
        let expected = (norm * total / 50.0).ln();
        assert!(
            (r.log_evidence - expected).abs() < 1e-12,
            "{} vs {expected}",
            r.log_evidence
        );
        assert!(!r.depleted && r.visible == 2);
    }

    #[test]
    fn tiny_densities_do_not_underflow() {
        // 400 copies of the reading with σ = 10: each density is ≈ 0.04, their product
        // ≈ 10^−1100 is 0 in double precision. The posterior is the same as one reading
        // with σ = 10/√400 = 0.5, which log space reproduces.
        let mut p = grid_particles();
        let mut q = grid_particles();
        let many = Repeated {
            copies: 400,
            sigma: 10.0,
        };
        let z: Vec<f64> = [0.2, 0.3].repeat(400);
        let linear: f64 = (0..800).map(|_| 0.04f64).product();
        assert_eq!(linear, 0.0);
        let r = reweight(&mut p, &many, &z, &vec![true; 800]).unwrap();
        reweight(
            &mut q,
            &Repeated {
                copies: 1,
                sigma: 0.5,
            },
            &[0.2, 0.3],
            &[true; 2],
        )
        .unwrap();
        assert!(!r.depleted && r.log_evidence.is_finite() && r.log_evidence < -2000.0);
        for (a, b) in p.weights().iter().zip(q.weights()) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn far_or_overflowing_reading_is_depletion_without_nan() {
        let s = Repeated {
            copies: 1,
            sigma: 0.1,
        };
        for z in [[1e3, 1e3], [1e300, -1e300]] {
            let mut p = Particles::new(2, vec![0.0, 0.0, 1.0, 0.0], vec![1.0, 3.0]).unwrap();
            let before = p.clone();
            let r = reweight(&mut p, &s, &z, &[true, true]).unwrap();
            assert!(r.depleted);
            assert!(!r.log_evidence.is_nan());
            assert_eq!(p, before);
        }
    }

    #[test]
    fn masked_readings_are_ignored_even_if_nan() {
        let mut p = grid_particles();
        let s = Repeated {
            copies: 1,
            sigma: 0.5,
        };
        let r = reweight(&mut p, &s, &[f64::NAN, 0.3], &[false, true]).unwrap();
        // Only y is observed and every particle has y = 0.3: weights stay uniform.
        assert!(p.weights().iter().all(|w| (w - 0.02).abs() < 1e-15));
        assert_eq!(r.visible, 1);
        let r = reweight(&mut p, &s, &[f64::NAN, f64::NAN], &[false, false]).unwrap();
        assert_eq!((r.log_evidence, r.visible, r.depleted), (0.0, 0, false));
        assert!(reweight(&mut p, &s, &[f64::NAN, 0.3], &[true, true]).is_err());
        assert!(reweight(&mut p, &s, &[0.3], &[true]).is_err());
    }

    #[test]
    fn bearing_residual_is_wrapped() {
        // Landmark straight behind: bearing π for the particle, reading −π + 0.01.
        let s = RangeBearing {
            landmarks: vec![Landmark {
                position: [-1.0, 0.0],
            }],
            range: NoiseGrowth {
                sigma0: 0.1,
                kappa: 0.0,
            },
            bearing: NoiseGrowth {
                sigma0: 0.05,
                kappa: 0.0,
            },
            max_range: None,
            heading_index: None,
            aggregation: InfoAggregation::Sum,
        };
        let mut p = Particles::uniform_weights(2, vec![0.0, 0.0, 0.0, 0.5]).unwrap();
        let r = reweight(&mut p, &s, &[1.0, -std::f64::consts::PI + 0.01], &[true; 2]).unwrap();
        assert!(!r.depleted);
        assert!(p.weights()[0] > 0.99, "{:?}", p.weights());
    }

    #[test]
    fn robust_likelihood_ignores_one_garbage_reading() {
        // Two readings of the position; the second is garbage 40 σ away from every particle.
        let s = Repeated {
            copies: 2,
            sigma: 0.1,
        };
        let z = [0.2, 0.3, 4.0, 0.3];
        let mut plain = grid_particles();
        let mut robust = grid_particles();
        let mut clean = grid_particles();
        reweight(&mut plain, &s, &z, &[true; 4]).unwrap();
        let r = reweight_robust(&mut robust, &s, &z, &[true; 4], 0.1).unwrap();
        reweight(&mut clean, &s, &z, &[true, true, false, false]).unwrap();
        assert!(!r.depleted);
        let best = |p: &Particles| {
            (0..p.len())
                .max_by(|&a, &b| p.weights()[a].total_cmp(&p.weights()[b]))
                .unwrap()
        };
        // Gaussian: the garbage drags the mode to the particle nearest x = 2.1 (the average);
        // robust: the mode stays where the good reading puts it (x = 0.2), as without it.
        assert!((plain.state(best(&plain))[0] - 2.1).abs() < 0.051);
        assert!((robust.state(best(&robust))[0] - 0.2).abs() < 0.051);
        assert_eq!(best(&robust), best(&clean));
        // Every reading unexplained by every particle: depletion, weights unchanged.
        let mut p = grid_particles();
        let before = p.clone();
        let far = [40.0, 40.0, 40.0, 40.0];
        assert!(
            reweight_robust(&mut p, &s, &far, &[true; 4], 0.1)
                .unwrap()
                .depleted
        );
        assert_eq!(p, before);
        assert!(reweight_robust(&mut p, &s, &z, &[true; 4], 1.0).is_err());
        // ε = 0 is the plain filter.
        let mut q = grid_particles();
        reweight_robust(&mut q, &s, &z, &[true; 4], 0.0).unwrap();
        assert_eq!(q, plain);
    }

    #[test]
    fn log_sum_exp_is_stable() {
        assert_eq!(
            log_sum_exp(&[f64::NEG_INFINITY, f64::NEG_INFINITY]),
            f64::NEG_INFINITY
        );
        assert!((log_sum_exp(&[-1000.0, -1000.0]) - (-1000.0 + 2f64.ln())).abs() < 1e-12);
        assert!((log_sum_exp(&[800.0, f64::NEG_INFINITY]) - 800.0).abs() < 1e-12);
    }
}
