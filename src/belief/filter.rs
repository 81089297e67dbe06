//! The filter `τ` (SPEC §2): sequential importance resampling, as three named steps.

use super::predict::check_control;
use super::reweight::check_observation;
use super::{predict, resample_systematic, reweight_robust, roughen, Particles};
use crate::model::{MotionModel, Sensor};
use crate::{Error, Result};
use rand::Rng;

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
}

impl Default for FilterSettings {
    fn default() -> Self {
        Self {
            resample_threshold: 0.5,
            outlier_probability: 0.0,
            roughening: 0.0,
        }
    }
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
    /// (see [`reweight`]).
    pub depleted: bool,
    /// `ln p̂(z_t | z_{1:t−1})` from [`reweight`] (`−∞` if every likelihood was exactly 0,
    /// never NaN).
    pub log_evidence: f64,
}

/// Bootstrap SIR particle filter: [`predict`] → [`reweight`] → [`resample_systematic`] when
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
    /// [`predict`] and [`reweight`]); all inputs are checked before the particles change.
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
        let ess = particles.ess();
        let resampled = ess < self.settings.resample_threshold * particles.len() as f64;
        if resampled {
            resample_systematic(particles, rng);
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
        })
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
        ] {
            assert!(ParticleFilter::new(bad).is_err(), "{bad:?}");
        }
        let s: FilterSettings = serde_json::from_str(r#"{"resample_threshold": 0.25}"#).unwrap();
        assert_eq!(s.resample_threshold, 0.25);
        let d: FilterSettings = serde_json::from_str("{}").unwrap();
        assert_eq!(d, FilterSettings::default());
        assert!(serde_json::from_str::<FilterSettings>(r#"{"threshold": 0.2}"#).is_err());
    }
}
