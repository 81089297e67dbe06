//! The filter `τ` (SPEC §2): sequential importance resampling, as three named steps.

use super::predict::check_control;
use super::reweight::check_observation;
use super::{predict, resample_systematic, reweight_robust, roughen, Particles};
use crate::model::{MotionModel, Sensor};
use crate::{Error, Result};
use rand::{Rng, RngExt};

/// Settings of the particle filter.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FilterSettings {
    /// Resample when `ESS < resample_threshold·N` (dimensionless, in `[0, 1]`; default 0.5,
    /// SPEC §2). 0 never resamples, 1 resamples whenever any weights differ.
    pub resample_threshold: f64,
    /// Probability `ε` that a reading is garbage, for the heavy-tailed likelihood of
    /// [`super::reweight_robust`] (in `[0, 1)`; default 0, the plain Gaussian likelihood).
    pub outlier_probability: f64,
    /// Roughening constant `K` applied after a depletion or a collapse of the ESS below
    /// [`COLLAPSE_ESS_FRACTION`]`·N` ([`super::roughen`]; ≥ 0, default 0: off, a depleted
    /// update keeps the predicted particles as they are).
    pub roughening: f64,
    /// Bandwidth factor `c` of the regularised filter ([`super::regularize`]): after every
    /// resampling each particle moves by `h·L·ε`, `ε ~ N(0, I)`, `L Lᵀ` the weighted
    /// covariance before the resampling, `h = c·A·N^(−1/(d+4))` (Musso, Oudjane, Le Gland
    /// 2001); ≥ 0, default 0 (off: the bootstrap filter of SPEC §2).
    pub regularization: f64,
    /// Fraction of the particles replaced by random ones when the cloud cannot explain a
    /// reading (a depletion, or the best particle's `χ²` beyond [`inconsistency_chi2`]: a
    /// kidnapped robot); in `[0, 1)`, default 0 (off). See [`ParticleFilter::update_with`].
    pub injection_fraction: f64,
    /// Where injected particles go: positions (state components 0 and 1) uniform in the box
    /// `[[x_min, y_min], [x_max, y_max]]` (m); the other components are kept.
    pub injection_region: [[f64; 2]; 2],
}

impl Default for FilterSettings {
    fn default() -> Self {
        Self {
            resample_threshold: 0.5,
            outlier_probability: 0.0,
            roughening: 0.0,
            regularization: 0.0,
            injection_fraction: 0.0,
            injection_region: [[0.0, 0.0], [0.0, 0.0]],
        }
    }
}

/// Tail probability of [`inconsistency_chi2`]: a consistent filter calls one reading in
/// 10 000 inconsistent.
pub const INCONSISTENCY_TAIL: f64 = 1e-4;

/// The `1 − `[`INCONSISTENCY_TAIL`] quantile of the `χ²` distribution with `k` degrees of
/// freedom (Wilson–Hilferty: `k (1 − 2/(9k) + z √(2/(9k)))³`, `z = Φ⁻¹(1 − 10⁻⁴) = 3.719`;
/// 16.2 for k = 1 against the exact 15.1, 19.3 for k = 2 against 18.4, 82.3 for k = 40
/// against 82.1: slightly conservative). When even the best
/// particle's `χ²` over the `k` visible readings exceeds it, no particle explains the reading.
pub fn inconsistency_chi2(k: usize) -> f64 {
    const Z: f64 = 3.719_016_485_455_709;
    let k = k.max(1) as f64;
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + Z * a.sqrt()).powi(3)
}

/// With roughening on, a resampled cloud whose ESS fell below this fraction of `N` is
/// roughened too (sample impoverishment, e.g. after a kidnapping).
pub const COLLAPSE_ESS_FRACTION: f64 = 0.05;

/// Per-update switches of [`ParticleFilter::update_with`] (fault injection).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct UpdateOptions {
    /// Treat every likelihood as underflowed (forced depletion): the reading is not used
    /// and the depletion recovery runs.
    pub force_depletion: bool,
}

impl FilterSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] if `resample_threshold` is not in `[0, 1]`.
    pub fn validate(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.resample_threshold) {
            return Err(Error::InvalidInput(format!(
                "resample_threshold must lie in [0, 1], got {}",
                self.resample_threshold
            )));
        }
        if !(0.0..1.0).contains(&self.outlier_probability) {
            return Err(Error::InvalidInput(format!(
                "outlier_probability must lie in [0, 1), got {}",
                self.outlier_probability
            )));
        }
        if !(self.roughening.is_finite() && self.roughening >= 0.0) {
            return Err(Error::InvalidInput(format!(
                "roughening must be finite and ≥ 0, got {}",
                self.roughening
            )));
        }
        if !(self.regularization.is_finite() && self.regularization >= 0.0) {
            return Err(Error::InvalidInput(format!(
                "regularization must be finite and ≥ 0, got {}",
                self.regularization
            )));
        }
        if !(0.0..1.0).contains(&self.injection_fraction) {
            return Err(Error::InvalidInput(format!(
                "injection_fraction must lie in [0, 1), got {}",
                self.injection_fraction
            )));
        }
        let [lo, hi] = self.injection_region;
        if self.injection_fraction > 0.0
            && !(0..2).all(|j| lo[j].is_finite() && hi[j].is_finite() && lo[j] < hi[j])
        {
            return Err(Error::InvalidInput(format!(
                "injection_region must be a finite box [[x_min, y_min], [x_max, y_max]] with \
                 min < max, got {:?}",
                self.injection_region
            )));
        }
        Ok(())
    }
}

/// Diagnostics of one [`ParticleFilter::update`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterReport {
    /// Effective sample size `1/Σ(w^i)²` after reweighting, before any resampling.
    pub ess_before_resample: f64,
    /// Whether systematic resampling ran.
    pub resampled: bool,
    /// Every likelihood underflowed; the predicted particles kept their previous weights
    /// (see [`reweight`](super::reweight)).
    pub depleted: bool,
    /// `ln p̂(z_t | z_{1:t−1})` from [`reweight`](super::reweight) (`−∞` if every likelihood was exactly 0,
    /// never NaN), before any injection.
    pub log_evidence: f64,
    /// The best particle's `χ²` over the visible readings, before any injection.
    pub min_chi2: f64,
    /// Particles replaced by random ones (0 unless injection is on and the reading was
    /// unexplained).
    pub injected: usize,
}

/// Bootstrap SIR particle filter: [`predict`] → [`reweight`](super::reweight) → [`resample_systematic`] when
/// the effective sample size is low.
///
/// ```
/// use rand::SeedableRng;
/// use slap::belief::{ParticleFilter, Particles};
/// use slap::model::{Holonomic2d, InfoAggregation, Landmark, NoiseGrowth, RangeBearing};
/// let model = Holonomic2d { process_noise: [0.05, 0.05], u_max: 1.0 };
/// let sensor = RangeBearing {
///     landmarks: vec![Landmark { position: [1.0, 1.0] }],
///     range: NoiseGrowth { sigma0: 0.1, kappa: 0.01 },
///     bearing: NoiseGrowth { sigma0: 0.05, kappa: 0.01 },
///     max_range: None,
///     heading_index: None,
///     aggregation: InfoAggregation::Sum,
/// };
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
/// let mut particles = Particles::uniform_weights(2, vec![0.0; 2 * 100]).unwrap();
/// let filter = ParticleFilter::default();
/// let report = filter
///     .update(&mut particles, &model, &sensor, &[0.1, 0.0], 0.1, &[1.4, 0.8], &[true; 2], &mut rng)
///     .unwrap();
/// assert!(!report.depleted && report.ess_before_resample <= 100.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ParticleFilter {
    /// The settings.
    pub settings: FilterSettings,
}

impl ParticleFilter {
    /// A filter with validated settings.
    ///
    /// # Errors
    /// As [`FilterSettings::validate`].
    pub fn new(settings: FilterSettings) -> Result<Self> {
        settings.validate()?;
        Ok(Self { settings })
    }

    /// One step of `τ`: `b_{t+1} = τ(b_t, u_t, z_{t+1})`. Predicts with control `u` over
    /// `dt` seconds, reweights by the readings `z` whose `mask` entry is `true`, and
    /// resamples systematically if `ESS < resample_threshold·N`.
    ///
    /// Depletion (every likelihood underflowed) is a reported outcome, not an error: the
    /// predicted particles keep their previous weights and the next step goes on.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] if sizes do not fit or inputs are not finite (see
    /// [`predict`] and [`reweight`](super::reweight)); all inputs are checked before the particles change.
    #[allow(clippy::too_many_arguments)] // the arguments are τ's inputs (b, u, z), the models and the rng
    pub fn update<R: Rng + ?Sized>(
        &self,
        particles: &mut Particles,
        model: &dyn MotionModel,
        sensor: &dyn Sensor,
        u: &[f64],
        dt: f64,
        z: &[f64],
        mask: &[bool],
        rng: &mut R,
    ) -> Result<FilterReport> {
        self.update_with(
            particles,
            model,
            sensor,
            u,
            dt,
            z,
            mask,
            UpdateOptions::default(),
            rng,
        )
    }

    /// [`ParticleFilter::update`] with per-update [`UpdateOptions`]. After a depletion
    /// (natural or forced), or a collapse of the ESS, the particles are roughened with
    /// `settings.roughening` (after any resampling).
    ///
    /// **Injection** (a re-initialisation in part, for a kidnapped robot; off unless
    /// `settings.injection_fraction = f > 0`): when the update depletes, or no particle
    /// explains the reading (`min_i χ²_i >` [`inconsistency_chi2`]`(visible)`), the cloud is
    /// resampled to equal weights, `⌈f N⌉` evenly spaced particles get positions drawn
    /// uniformly from `settings.injection_region`, and the reading reweights the new cloud
    /// (not after a forced depletion, whose reading is unused). The old particles see the
    /// reading twice — the heuristic of augmented MCL (Thrun, Burgard, Fox 2005, §8.3.5),
    /// with a per-reading consistency test in place of its likelihood averages so that the
    /// filter stays stateless: a consistent filter injects after one reading in 10⁴.
    ///
    /// # Errors
    /// As [`ParticleFilter::update`].
    #[allow(clippy::too_many_arguments)] // update's arguments and the options
    pub fn update_with<R: Rng + ?Sized>(
        &self,
        particles: &mut Particles,
        model: &dyn MotionModel,
        sensor: &dyn Sensor,
        u: &[f64],
        dt: f64,
        z: &[f64],
        mask: &[bool],
        options: UpdateOptions,
        rng: &mut R,
    ) -> Result<FilterReport> {
        check_control(particles, model, u, dt)?;
        check_observation(sensor, z, mask)?;
        predict(particles, model, u, dt, rng)?;
        let rw = if options.force_depletion {
            super::ReweightReport {
                log_evidence: f64::NEG_INFINITY,
                depleted: true,
                visible: 0,
                min_chi2: f64::INFINITY,
            }
        } else {
            reweight_robust(
                particles,
                sensor,
                z,
                mask,
                self.settings.outlier_probability,
            )?
        };
        let unexplained =
            rw.depleted || (rw.visible > 0 && rw.min_chi2 > inconsistency_chi2(rw.visible));
        let mut injected = 0;
        if self.settings.injection_fraction > 0.0 && unexplained && !particles.is_empty() {
            injected = self.inject(particles, rng);
            particles.normalize_states(model);
            if !options.force_depletion {
                reweight_robust(
                    particles,
                    sensor,
                    z,
                    mask,
                    self.settings.outlier_probability,
                )?;
            }
        }
        let ess = particles.ess();
        let resampled = ess < self.settings.resample_threshold * particles.len() as f64;
        if resampled {
            let kernel = (self.settings.regularization > 0.0).then(|| particles.covariance(model));
            resample_systematic(particles, rng);
            if let Some(cov) = kernel {
                super::regularize(particles, &cov, self.settings.regularization, rng);
                particles.normalize_states(model);
            }
        }
        // Roughening: after a depletion, or when the cloud collapsed onto a few particles
        // (ESS below COLLAPSE_ESS_FRACTION·N, e.g. after a kidnapping).
        let collapsed = ess < COLLAPSE_ESS_FRACTION * particles.len() as f64;
        if self.settings.roughening > 0.0 && (rw.depleted || collapsed) {
            roughen(particles, self.settings.roughening, rng);
            particles.normalize_states(model);
        }
        Ok(FilterReport {
            ess_before_resample: ess,
            resampled,
            depleted: rw.depleted,
            log_evidence: rw.log_evidence,
            min_chi2: rw.min_chi2,
            injected,
        })
    }

    /// Resamples to equal weights and moves `⌈f N⌉` evenly spaced particles to uniform
    /// positions in the injection region; returns how many.
    fn inject<R: Rng + ?Sized>(&self, particles: &mut Particles, rng: &mut R) -> usize {
        resample_systematic(particles, rng);
        let n = particles.len();
        let m = ((self.settings.injection_fraction * n as f64).ceil() as usize).clamp(1, n);
        let [lo, hi] = self.settings.injection_region;
        for j in 0..m {
            let x = particles.state_mut(j * n / m);
            for (k, v) in x.iter_mut().take(2).enumerate() {
                *v = lo[k] + (hi[k] - lo[k]) * rng.random::<f64>();
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_default_validate_and_deserialise() {
        assert_eq!(FilterSettings::default().resample_threshold, 0.5);
        for bad in [
            FilterSettings {
                resample_threshold: 1.5,
                ..FilterSettings::default()
            },
            FilterSettings {
                resample_threshold: f64::NAN,
                ..FilterSettings::default()
            },
            FilterSettings {
                outlier_probability: 1.0,
                ..FilterSettings::default()
            },
            FilterSettings {
                roughening: -0.1,
                ..FilterSettings::default()
            },
            FilterSettings {
                injection_fraction: 1.0,
                ..FilterSettings::default()
            },
            FilterSettings {
                injection_fraction: 0.1,
                ..FilterSettings::default() // an empty region
            },
        ] {
            assert!(ParticleFilter::new(bad).is_err(), "{bad:?}");
        }
        let s: FilterSettings = serde_json::from_str(r#"{"resample_threshold": 0.25}"#).unwrap();
        assert_eq!(s.resample_threshold, 0.25);
        let d: FilterSettings = serde_json::from_str("{}").unwrap();
        assert_eq!(d, FilterSettings::default());
        assert!(serde_json::from_str::<FilterSettings>(r#"{"threshold": 0.2}"#).is_err());
    }

    #[test]
    fn inconsistency_quantile_is_close_to_the_exact_chi2_quantile() {
        // Exact 1 − 1e-4 quantiles of χ²_k (k = 1, 2, 4, 10, 40).
        for (k, exact) in [
            (1, 15.137),
            (2, 18.421),
            (4, 23.513),
            (10, 35.564),
            (40, 82.062),
        ] {
            let q = inconsistency_chi2(k);
            // Wilson–Hilferty errs on the safe side (fewer injections), by ≤ 7 % at k = 1.
            assert!(q >= exact && q < 1.08 * exact, "k = {k}: {q} vs {exact}");
        }
        assert!((1..50).all(|k| inconsistency_chi2(k + 1) > inconsistency_chi2(k)));
    }

    /// A range-only sensor with one landmark at the origin and σ = 0.02.
    struct Range;
    impl Sensor for Range {
        fn dim_z(&self) -> usize {
            1
        }
        fn observe(&self, x: &[f64], z: &mut [f64]) {
            z[0] = x[0].hypot(x[1]);
        }
        fn jacobian(&self, x: &[f64], h: &mut nalgebra::DMatrix<f64>) {
            let r = x[0].hypot(x[1]).max(1e-9);
            h[(0, 0)] = x[0] / r;
            h[(0, 1)] = x[1] / r;
        }
        fn noise_std(&self, _: &[f64], std: &mut [f64]) {
            std[0] = 0.02;
        }
        fn info_cost(&self, _: &[f64], _: &nalgebra::DMatrix<f64>, _: Option<&mut [f64]>) -> f64 {
            0.0
        }
    }

    #[test]
    fn an_unexplained_reading_injects_particles_that_can_explain_it() {
        use rand::SeedableRng;
        let model = crate::model::Holonomic2d {
            process_noise: [0.01, 0.01],
            u_max: 1.0,
        };
        let n = 400;
        let cloud = |_| {
            // All particles near (1, 0): range 1 ± 0.02; the robot is really 2 m out.
            let mut states = Vec::with_capacity(2 * n);
            for i in 0..n {
                states.extend([1.0 + 0.001 * (i % 7) as f64, 0.001 * (i % 5) as f64]);
            }
            Particles::uniform_weights(2, states).unwrap()
        };
        let settings = FilterSettings {
            injection_fraction: 0.1,
            injection_region: [[-3.0, -3.0], [3.0, 3.0]],
            ..FilterSettings::default()
        };
        let on = ParticleFilter::new(settings).unwrap();
        let off = ParticleFilter::default();
        let z = [2.0];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut p = cloud(0);
        let r = on
            .update(
                &mut p,
                &model,
                &Range,
                &[0.0, 0.0],
                0.1,
                &z,
                &[true],
                &mut rng,
            )
            .unwrap();
        assert!(r.min_chi2 > inconsistency_chi2(1), "{}", r.min_chi2);
        assert_eq!(r.injected, n / 10);
        // The weight now sits on injected particles near the 2 m circle.
        let (mut near, mut total) = (0.0, 0.0);
        for (i, w) in p.weights().iter().enumerate() {
            total += w;
            if (p.state(i)[0].hypot(p.state(i)[1]) - 2.0).abs() < 0.1 {
                near += w;
            }
        }
        assert!(near > 0.99 * total, "{near} of {total}");
        // Off: no injection, the weight stays on the old cloud.
        let mut q = cloud(0);
        let r = off
            .update(
                &mut q,
                &model,
                &Range,
                &[0.0, 0.0],
                0.1,
                &z,
                &[true],
                &mut rng,
            )
            .unwrap();
        assert_eq!(r.injected, 0);
        assert!((0..n).all(|i| q.state(i)[0] < 1.2));
        // A reading the cloud explains injects nothing.
        let mut c = cloud(0);
        let r = on
            .update(
                &mut c,
                &model,
                &Range,
                &[0.0, 0.0],
                0.1,
                &[1.01],
                &[true],
                &mut rng,
            )
            .unwrap();
        assert_eq!(r.injected, 0, "{}", r.min_chi2);
    }
}
