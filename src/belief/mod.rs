//! Particle beliefs and the filter `τ` (SPEC §2); the maths is in `docs/belief.md`.
//!
//! - [`Particles`]: the weighted set `{x^i, w^i}` with its moments, ESS and goal probability.
//! - [`InitialBelief`]: Gaussian / mixture / uniform-box priors, sampled reproducibly.
//! - The filter as named steps on log-weights (after ParticleFilters.jl): [`predict`],
//!   [`reweight`], [`resample_systematic`], composed by [`ParticleFilter::update`] with
//!   typed diagnostics ([`FilterReport`]: ESS, resampling, depletion, log evidence).
//! - [`GaussianBelief`]: a single Gaussian updated by an extended Kalman filter (the
//!   `gaussian` baseline of the evaluation).
//! - Point estimates: [`Estimator`] and [`estimate`]; the MAP is the particle of highest
//!   kernel density ([`map_estimate`]).
//!
//! Every stochastic function takes its `rng` as an argument; with a seeded
//! `rand_chacha::ChaCha8Rng` the results are bit-identical from run to run.

mod ekf;
mod estimator;
mod filter;
mod forecast;
#[cfg(test)]
pub(crate) use forecast::fixtures;
mod initial;
mod kde;
mod particles;
mod predict;
mod resample;
mod reweight;

pub use ekf::{EkfReport, GaussianBelief};
pub use estimator::{estimate, Estimator};
pub use filter::{
    inconsistency_chi2, FilterReport, FilterSettings, ParticleFilter, UpdateOptions,
    COLLAPSE_ESS_FRACTION, INCONSISTENCY_TAIL,
};
pub use forecast::{
    certainty_bound, certainty_bound_along, goal_mass, isotropic_mass, step_variance, variance_for,
    BoundSource, Forecast, FORECAST_PARK_STEPS,
};
pub use initial::{Component, ComponentKind, InitialBelief};
pub use kde::{kde_map_index, map_estimate, silverman_bandwidth, KdeEvaluation};
pub use particles::Particles;
pub use predict::predict;
pub use resample::resample_systematic;
pub use resample::{regularize, regularize_bandwidth, roughen};
pub use reweight::{
    log_sum_exp, reweight, reweight_robust, ReweightReport, DEPLETION_CHI2, OUTLIER_HALF_WIDTH,
};
