//! The belief a controller keeps: the weighted particle set of the paper (SPEC §2) or, for
//! the `gaussian` baseline of `docs/evaluation.md`, one Gaussian updated by the EKF
//! ([`GaussianBelief`]), initialised by moment-matching the prior; the planner then
//! receives its mean as `x̂` and its covariance as `S_0` (for a Gaussian the second moment
//! about the mean *is* the covariance, so no particles are drawn for the plan).

use super::streams::{stream, STREAM_GAUSSIAN_PICTURE, STREAM_PRIOR};
use crate::belief::{
    estimate, Estimator, FilterReport, GaussianBelief, ParticleFilter, Particles, UpdateOptions,
};
use crate::model::{MotionModel, Sensor};
use crate::scenario::Scenario;
use crate::Result;
use nalgebra::DMatrix;
use rand_chacha::ChaCha8Rng;

/// Which belief a controller keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BeliefKind {
    /// The weighted particle set and the SIR filter (SPEC §2).
    #[default]
    Particles,
    /// One Gaussian, updated by the EKF.
    Gaussian,
}

/// The initial particles of a run with `seed`: the prior sampled from its own random stream,
/// so `slap plan` and the first step of `slap run` see the same belief.
///
/// # Errors
/// As [`crate::belief::InitialBelief::sample`].
pub fn initial_particles(scenario: &Scenario, seed: u64) -> Result<Particles> {
    let mut rng = stream(seed, STREAM_PRIOR);
    scenario
        .belief
        .initial
        .sample(scenario.belief.particles, &mut rng)
}

/// A controller's belief `b_t`.
#[derive(Debug, Clone)]
pub enum Belief {
    /// The weighted particle set and its filter.
    Particles {
        /// The particles `{x^i, w^i}`.
        particles: Particles,
        /// The SIR filter `τ`.
        filter: ParticleFilter,
    },
    /// One Gaussian (the `gaussian` baseline).
    Gaussian {
        /// Mean and covariance.
        belief: GaussianBelief,
        /// Draws for pictures (stream [`STREAM_GAUSSIAN_PICTURE`]).
        pictures: Box<ChaCha8Rng>,
        /// How many states a picture holds.
        picture_count: usize,
    },
}

impl Belief {
    /// The initial belief of a run with `seed`: the sampled prior, or its moment match.
    ///
    /// # Errors
    /// Sampling the prior; invalid filter settings; a prior that cannot be moment-matched.
    pub fn new(scenario: &Scenario, seed: u64, kind: BeliefKind) -> Result<Self> {
        Ok(match kind {
            BeliefKind::Particles => Self::Particles {
                particles: initial_particles(scenario, seed)?,
                filter: ParticleFilter::new(scenario.belief.filter)?,
            },
            BeliefKind::Gaussian => Self::Gaussian {
                belief: GaussianBelief::moment_match(&scenario.belief.initial)?,
                pictures: Box::new(stream(seed, STREAM_GAUSSIAN_PICTURE)),
                picture_count: scenario.belief.particles.min(scenario.max_output_particles),
            },
        })
    }

    /// The particles, if this is a particle belief.
    pub fn particles(&self) -> Option<&Particles> {
        match self {
            Self::Particles { particles, .. } => Some(particles),
            Self::Gaussian { .. } => None,
        }
    }

    /// `x̂`: the scenario's estimator on particles, the mean of a Gaussian.
    pub fn estimate(&self, model: &dyn MotionModel, estimator: Estimator) -> Vec<f64> {
        match self {
            Self::Particles { particles, .. } => estimate(particles, model, estimator),
            Self::Gaussian { belief, .. } => belief.mean.clone(),
        }
    }

    /// `P(b, r, x_g)`.
    pub fn goal_probability(&self, goal_xy: [f64; 2], radius: f64) -> f64 {
        match self {
            Self::Particles { particles, .. } => particles.goal_probability(goal_xy, radius),
            Self::Gaussian { belief, .. } => belief.goal_probability(goal_xy, radius),
        }
    }

    /// At most `max` states for pictures: every `⌈N / max⌉`-th particle, or draws from the
    /// Gaussian (stream [`STREAM_GAUSSIAN_PICTURE`]; drawing advances it).
    pub fn pictures(&mut self, model: &dyn MotionModel, max: usize) -> Vec<Vec<f64>> {
        match self {
            Self::Particles { particles, .. } => subsample(particles, max),
            Self::Gaussian {
                belief,
                pictures,
                picture_count,
            } => belief.sample(model, (*picture_count).min(max), pictures.as_mut()),
        }
    }

    /// Trace of the position covariance (m²).
    pub fn position_variance(&self, model: &dyn MotionModel) -> f64 {
        match self {
            Self::Particles { particles, .. } => {
                let c = particles.covariance(model);
                c[(0, 0)] + c[(1, 1)]
            }
            Self::Gaussian { belief, .. } => belief.position_variance(),
        }
    }

    /// `S_0`, the second moment about `x̂` (SPEC §3).
    pub fn second_moment_about(&self, x_hat: &[f64], model: &dyn MotionModel) -> DMatrix<f64> {
        match self {
            Self::Particles { particles, .. } => particles.second_moment_about(x_hat, model),
            Self::Gaussian { belief, .. } => {
                // Σ = E[(x − μ)(x − μ)ᵀ]; about another point add the outer product of the offset.
                let mut d = vec![0.0; x_hat.len()];
                model.difference(&belief.mean, x_hat, &mut d);
                let d = nalgebra::DVector::from_vec(d);
                &belief.cov + &d * d.transpose()
            }
        }
    }

    /// `b_{t+1} = τ(b_t, u_t, z_{t+1})`; the particle filter's diagnostics, `None` for the EKF.
    /// A forced depletion (fault injection) makes the particle filter treat every likelihood
    /// as underflowed; the EKF has no particles to deplete, so it drops that reading instead
    /// (prediction only).
    ///
    /// # Errors
    /// The filter's errors (sizes of `z`/`mask`, non-finite values).
    #[allow(clippy::too_many_arguments)] // τ's inputs, the models, the options and the rng
    pub fn update(
        &mut self,
        model: &dyn MotionModel,
        sensor: &dyn Sensor,
        u: &[f64],
        dt: f64,
        z: &[f64],
        mask: &[bool],
        options: UpdateOptions,
        rng: &mut ChaCha8Rng,
    ) -> Result<Option<FilterReport>> {
        match self {
            Self::Particles { particles, filter } => filter
                .update_with(particles, model, sensor, u, dt, z, mask, options, rng)
                .map(Some),
            Self::Gaussian { belief, .. } => {
                let mut next = belief.clone();
                next.predict(model, u, dt)?;
                if !options.force_depletion {
                    next.update(model, sensor, z, mask)?;
                }
                *belief = next;
                Ok(None)
            }
        }
    }
}

/// Every `⌈N / max⌉`-th particle's state (all of them when `N ≤ max`).
pub fn subsample(p: &Particles, max: usize) -> Vec<Vec<f64>> {
    let stride = p.len().div_ceil(max.max(1)).max(1);
    (0..p.len())
        .step_by(stride)
        .map(|i| p.state(i).to_vec())
        .collect()
}
