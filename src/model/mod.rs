//! Robot motion models and sensors (SPEC §1).
//!
//! Process: `x_{t+1} = f(x_t, u_t) + G(x_t) w_t √dt`, `w_t ~ N(0, I)`.
//! Observation: `z_t = h(x_t) + v_t`, `v_t ~ N(0, Σ_v(x_t))`.
//!
//! A model gives `f`, its exact Jacobians `A = ∂f/∂x`, `B = ∂f/∂u` and the noise gain `G`;
//! a sensor gives `h`, `H = ∂h/∂x`, the noise and the information weight of the paper's
//! Lemma 1. [`check`] holds any implementation against central finite differences, so a
//! user-defined model is tested the same way as the shipped ones.
//!
//! Convention shared by every model: the first two state components are the planar
//! position `(p_x, p_y)` (goal test, obstacles, plots), and a heading, if the model has one,
//! is reported by [`MotionModel::heading_index`].

pub mod check;
mod holonomic;
mod landmarks;
mod mecanum;
mod range_bearing;
mod visibility;

pub use holonomic::Holonomic2d;
pub use landmarks::{Association, LandmarkSensor, ReadingKind, MAX_LANDMARK_SENSOR_STATE};
pub use mecanum::{Mecanum, MecanumGeometry};
pub use range_bearing::{InfoAggregation, Landmark, NoiseGrowth, RangeBearing};
pub use visibility::Visibility;

/// The true body of a robot, used to judge collisions (the scenario's `robot.radius` or the
/// mecanum base's `footprint`; the planner's barrier uses the covering balls instead).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Footprint {
    /// A disc at the position (radius 0: a point).
    Disc {
        /// Radius (m).
        radius: f64,
    },
    /// A rectangle centred at the position, long side along the heading.
    Rectangle {
        /// Length along the heading (m).
        length: f64,
        /// Width (m).
        width: f64,
    },
}

use nalgebra::DMatrix;

/// Per-step control bound (saturation), enforced by the planner as a projection.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Saturation {
    /// `‖u_t‖₂ ≤ radius` (point robot velocity).
    Ball {
        /// Largest control norm, in control units (m/s for the point robot).
        radius: f64,
    },
    /// `|u_{t,j}| ≤ limit` for every component (mecanum wheel speeds, rad/s).
    Box {
        /// Largest absolute value of each component.
        limit: f64,
    },
}

impl Saturation {
    /// Projects one control onto the set, in place.
    pub fn project(&self, u: &mut [f64]) {
        match *self {
            Saturation::Ball { radius } => {
                let n = u.iter().map(|v| v * v).sum::<f64>().sqrt();
                if n > radius {
                    let s = radius / n;
                    u.iter_mut().for_each(|v| *v *= s);
                }
            }
            Saturation::Box { limit } => u.iter_mut().for_each(|v| *v = v.clamp(-limit, limit)),
        }
    }

    /// How far one control lies outside the set (0 inside).
    pub fn violation(&self, u: &[f64]) -> f64 {
        match *self {
            Saturation::Ball { radius } => {
                (u.iter().map(|v| v * v).sum::<f64>().sqrt() - radius).max(0.0)
            }
            Saturation::Box { limit } => u
                .iter()
                .map(|v| (v.abs() - limit).max(0.0))
                .fold(0.0, f64::max),
        }
    }
}

/// A discrete-time robot motion model `x_{t+1} = f(x_t, u_t) + G(x_t) w_t √dt`.
///
/// Required: sizes, `f`, its exact Jacobians, the noise gain and the saturation. Provided:
/// heading/angle handling for models without a heading.
///
/// Implementations must be pure functions of their arguments (no interior state), so plans
/// and filters can call them from any thread.
pub trait MotionModel: Send + Sync {
    /// Short name used in outputs, e.g. `"holonomic2d"`.
    fn name(&self) -> &str;
    /// `n_x`.
    fn state_dim(&self) -> usize;
    /// `n_u`.
    fn control_dim(&self) -> usize;
    /// Dimension of the process noise `w_t` (columns of `G`).
    fn noise_dim(&self) -> usize;
    /// Noiseless step `next = f(x, u)` over `dt` seconds.
    fn step(&self, x: &[f64], u: &[f64], dt: f64, next: &mut [f64]);
    /// Exact Jacobians `a = ∂f/∂x` (`n_x × n_x`) and `b = ∂f/∂u` (`n_x × n_u`) at `(x, u)`.
    fn jacobians(&self, x: &[f64], u: &[f64], dt: f64, a: &mut DMatrix<f64>, b: &mut DMatrix<f64>);
    /// Noise gain `G(x)` (`n_x × noise_dim`); the step adds `G w √dt`.
    fn noise_gain(&self, x: &[f64], g: &mut DMatrix<f64>);
    /// The per-step control bound.
    fn saturation(&self) -> Saturation;
    /// An upper bound on the planar speed `‖ṗ‖` (m/s) under saturation, used to reject an
    /// unreachable goal before solving. `None` when the model cannot bound it.
    fn max_planar_speed(&self) -> Option<f64>;
    /// A planar speed (m/s) the model reaches in *every* direction under saturation without
    /// turning (the largest disc inside its set of planar velocities), used to choose
    /// horizons the straight-line initial guesses can follow. Provided: the upper bound,
    /// right for a model whose set is a disc.
    fn sure_planar_speed(&self) -> Option<f64> {
        self.max_planar_speed()
    }
    /// Adds the costate-weighted second derivatives of the step, `Σ_i λ_i ∇²f_i(x, u)`, into
    /// `hxx` (`n_x × n_x`), `hux` (`n_u × n_x`, rows `u`) and `huu` (`n_u × n_u`), row-major:
    /// the part of the Lagrangian's Hessian that a Gauss–Newton step drops, used by the
    /// planner's Newton method (`docs/solver.md`).
    ///
    /// Provided: central differences of [`MotionModel::jacobians`] (step `1e-6·max(1, |·|)`),
    /// symmetrised; exact for a model affine in `(x, u)`. Override it with the analytic
    /// derivatives where they are cheap, and [`MotionModel::is_affine`] for a linear model.
    #[allow(clippy::too_many_arguments)]
    fn add_curvature(
        &self,
        x: &[f64],
        u: &[f64],
        dt: f64,
        lam: &[f64],
        hxx: &mut [f64],
        hux: &mut [f64],
        huu: &mut [f64],
    ) {
        curvature_by_differences(self, x, u, dt, lam, hxx, hux, huu);
    }
    /// Whether `f` is affine in `(x, u)`, so [`MotionModel::add_curvature`] adds nothing.
    fn is_affine(&self) -> bool {
        false
    }
    /// Index of the heading component, if the state has one (angles are wrapped there).
    fn heading_index(&self) -> Option<usize> {
        None
    }
    /// Wraps angle components into (−π, π] after a step or a noise draw.
    fn normalize(&self, x: &mut [f64]) {
        if let Some(i) = self.heading_index() {
            x[i] = wrap_angle(x[i]);
        }
    }
    /// A control that moves `x` to `target` in one step, as nearly as the model allows
    /// (least squares), before saturation.
    ///
    /// Provided for models affine in `u` (both shipped models are): one Gauss–Newton step from
    /// `u = 0`, `u = B⁺·(target − f(x, 0))`, exact when `B` has full row rank. Override it for
    /// models that are not affine in the control.
    fn control_toward(&self, x: &[f64], target: &[f64], dt: f64, u: &mut [f64]) {
        let (nx, nu) = (self.state_dim(), self.control_dim());
        let zero = vec![0.0; nu];
        let mut f0 = vec![0.0; nx];
        self.step(x, &zero, dt, &mut f0);
        let mut r = vec![0.0; nx];
        self.difference(target, &f0, &mut r);
        let mut a = DMatrix::zeros(nx, nx);
        let mut b = DMatrix::zeros(nx, nu);
        self.jacobians(x, &zero, dt, &mut a, &mut b);
        let sol = b
            .pseudo_inverse(1e-12)
            .map(|bp| bp * nalgebra::DVector::from_column_slice(&r));
        match sol {
            Ok(v) => u.copy_from_slice(v.as_slice()),
            Err(_) => u.iter_mut().for_each(|v| *v = 0.0),
        }
    }
    /// `out = a − b`, with angle components wrapped.
    fn difference(&self, a: &[f64], b: &[f64], out: &mut [f64]) {
        for ((o, x), y) in out.iter_mut().zip(a).zip(b) {
            *o = x - y;
        }
        if let Some(i) = self.heading_index() {
            out[i] = wrap_angle(out[i]);
        }
    }
}

/// A sensor `z = h(x) + v`, `v ~ N(0, diag(σ²(x)))`, and the information weight of the
/// planning cost.
///
/// The planner only needs [`Sensor::info_cost`]: `cost_info(x) = tr(W(x) S)` with
/// `W = Hᵀ R H` (SPEC §3) and its exact gradient in `x`.
pub trait Sensor: Send + Sync {
    /// Short name used in outputs and messages, e.g. `"range_bearing"`.
    fn name(&self) -> &str {
        "sensor"
    }
    /// Planar positions of the landmarks the sensor observes (m), for records, plots and
    /// scenario checks. Provided: none.
    fn landmarks(&self) -> Vec<[f64; 2]> {
        Vec::new()
    }
    /// The sensor as the shipped [`RangeBearing`] model, if it is one (the IPOPT
    /// reference of `slap plan` rebuilds that model only). Provided: `None`.
    fn as_range_bearing(&self) -> Option<&RangeBearing> {
        None
    }
    /// Dimension of `z` (all readings, visible or not).
    fn dim_z(&self) -> usize;
    /// Noiseless reading `z = h(x)`.
    fn observe(&self, x: &[f64], z: &mut [f64]);
    /// Observation Jacobian `H = ∂h/∂x` (`dim_z × n_x`).
    fn jacobian(&self, x: &[f64], h: &mut DMatrix<f64>);
    /// Standard deviation of each reading's noise at `x`.
    fn noise_std(&self, x: &[f64], std: &mut [f64]);
    /// Which readings exist at the true state `x` (e.g. within `max_range`).
    fn visible(&self, x: &[f64], mask: &mut [bool]) {
        let _ = x;
        mask.iter_mut().for_each(|m| *m = true);
    }
    /// `out = z − ẑ` with angular components wrapped into (−π, π].
    fn residual(&self, z: &[f64], zhat: &[f64], out: &mut [f64]) {
        for ((o, a), b) in out.iter_mut().zip(z).zip(zhat) {
            *o = a - b;
        }
    }
    /// The Gaussian log-likelihood terms of the readings `z` with `mask[k] = true` at the
    /// state `x`: `(χ², Σ_k (ln σ_k + ½ ln 2π))` with `χ² = Σ_k (r_k/σ_k)²`,
    /// `r = residual(z, h(x))`, `σ = noise_std(x)`, each summed over `k` in reading order, so
    /// `ln p(z | x) = −½χ² − second`. `scratch` holds at least
    /// `3·dim_z` numbers.
    ///
    /// Provided from [`Sensor::observe`], [`Sensor::noise_std`] and [`Sensor::residual`];
    /// a sensor may override it with a fused loop (the particle filter calls it once per
    /// particle), which must give the same numbers.
    fn likelihood_terms(
        &self,
        x: &[f64],
        z: &[f64],
        mask: &[bool],
        scratch: &mut [f64],
    ) -> (f64, f64) {
        gaussian_likelihood_terms(self, x, z, mask, scratch)
    }

    /// The log-likelihood `ln p(z | x)` of the readings `z` with `mask[k] = true` at the state
    /// `x`, for the particle filter (called once per particle and reading), with an outlier
    /// probability `ε = outlier_probability` in `[0, 1)`.
    ///
    /// Provided for readings whose slots are labelled (slot `k` is always the same quantity,
    /// independent Gaussian noise `σ_k(x)`):
    ///
    /// * `ε = 0`: from [`Sensor::likelihood_terms`], `ln p = −½χ² − Σ_k (ln σ_k + ½ ln 2π)`;
    /// * `ε > 0`: each reading is an inlier with probability `1 − ε` or garbage
    ///   ("Gaussian + uniform", Thrun, Burgard and Fox, *Probabilistic Robotics*, §6.3):
    ///   `p(z_k | x) = (1 − ε) N(r_k; 0, σ_k²) + ε/(2 W σ_k)`, `W =` [`OUTLIER_HALF_WIDTH`],
    ///   summed in log space; `inliers` counts the readings whose Gaussian term beats that
    ///   floor.
    ///
    /// A sensor whose readings carry no label (the slot does not say which landmark a
    /// reading came from) overrides it with the likelihood marginalised over the data
    /// association ([`LandmarkSensor`] with [`Association::Unlabelled`]). `scratch` holds at
    /// least `3·dim_z` numbers.
    fn log_likelihood(
        &self,
        x: &[f64],
        z: &[f64],
        mask: &[bool],
        outlier_probability: f64,
        scratch: &mut [f64],
    ) -> LikelihoodTerms {
        labelled_log_likelihood(self, x, z, mask, outlier_probability, scratch)
    }

    /// Draws a simulated reading at the true state `x` into `z` and which readings exist into
    /// `mask` (`dim_z` entries each), from `rng`.
    ///
    /// Provided: `z = h(x) + v`, `v ~ N(0, diag σ²(x))` ([`Sensor::observe`],
    /// [`Sensor::noise_std`]), one standard-normal draw per slot in slot order (visible or
    /// not, so the stream does not depend on visibility), angular components wrapped by
    /// [`Sensor::residual`]`(z, 0)`; `mask` from [`Sensor::visible`]. A sensor whose readings
    /// carry no label overrides it to put its readings in slots that say nothing about which
    /// landmark gave them.
    fn simulate(&self, x: &[f64], rng: &mut dyn rand::Rng, z: &mut [f64], mask: &mut [bool]) {
        gaussian_simulate(self, x, rng, z, mask)
    }

    /// Data association for a filter that needs labelled readings (the EKF): the readings `z`
    /// (`mask`) rewritten into landmark order, given the Gaussian belief `N(x, cov)`, or
    /// `None` when the readings are labelled already (provided: `None`).
    /// [`Association::Unlabelled`] sensors assign each reading to its nearest landmark in
    /// the Mahalanobis sense (docs/belief.md).
    fn associate(
        &self,
        x: &[f64],
        cov: &DMatrix<f64>,
        z: &[f64],
        mask: &[bool],
    ) -> Option<(Vec<f64>, Vec<bool>)> {
        let _ = (x, cov, z, mask);
        None
    }

    /// How differently the readings at the states `a` and `b` look: a smooth discrepancy
    /// `Δ(a, b) ≥ 0` (0 when a robot at `a` and one at `b` would read alike), with its exact
    /// gradients added into `grad_a` and `grad_b`; the mode-aware planner's disambiguation
    /// term (`crate::planner::ModeAware`). Provided: `None` (not defined, the term is off).
    /// The landmark sensors define it as half the squared maximum mean discrepancy of the
    /// predicted reading sets (docs/belief.md, "Reading discrepancy").
    fn reading_discrepancy(
        &self,
        a: &[f64],
        b: &[f64],
        grad_a: Option<&mut [f64]>,
        grad_b: Option<&mut [f64]>,
    ) -> Option<f64> {
        let _ = (a, b, grad_a, grad_b);
        None
    }

    /// Information cost `tr(W(x) S)` at the MAP state `x` for the deviation second moment
    /// `S` (`n_x × n_x`), and, when `grad` is given, its gradient in `x` added into `grad`.
    fn info_cost(&self, x: &[f64], s: &DMatrix<f64>, grad: Option<&mut [f64]>) -> f64;

    /// Whether [`Sensor::info_hessian`] does not depend on `x` for states of dimension `n`
    /// (only on `S`), so that a solver may evaluate it once per stage and plan instead of at
    /// every iterate. Provided: `false`. [`RangeBearing`] without a heading state and with
    /// the summed aggregation says `true`: its cost is quadratic in the robot's position.
    fn info_hessian_is_constant(&self, n: usize) -> bool {
        let _ = n;
        false
    }

    /// Hessian `∇²_x tr(W(x) S)` of [`Sensor::info_cost`], added into `hess` (`n_x × n_x`,
    /// row-major), for second-order (Newton / Riccati) planner steps.
    ///
    /// Provided: the central difference of the exact gradient, symmetrised, with relative
    /// step [`INFO_HESSIAN_STEP`] — exact up to rounding when the cost is quadratic in `x`,
    /// `O(h²)` otherwise. Override it with the analytic Hessian when there is one
    /// ([`RangeBearing`] does); [`check::check_info_hessian`] holds either against finite
    /// differences of the gradient.
    fn info_hessian(&self, x: &[f64], s: &DMatrix<f64>, hess: &mut [f64]) {
        let n = x.len();
        let mut xp = x.to_vec();
        let mut gp = vec![0.0; n];
        let mut gm = vec![0.0; n];
        for i in 0..n {
            let step = INFO_HESSIAN_STEP * x[i].abs().max(1.0);
            gp.iter_mut().for_each(|v| *v = 0.0);
            gm.iter_mut().for_each(|v| *v = 0.0);
            xp[i] = x[i] + step;
            self.info_cost(&xp, s, Some(&mut gp));
            xp[i] = x[i] - step;
            self.info_cost(&xp, s, Some(&mut gm));
            xp[i] = x[i];
            for r in 0..n {
                let d = 0.5 * (gp[r] - gm[r]) / (2.0 * step);
                hess[r * n + i] += d;
                hess[i * n + r] += d;
            }
        }
    }
}

/// The provided [`Sensor::likelihood_terms`]: labelled Gaussian readings.
pub(crate) fn gaussian_likelihood_terms<S: Sensor + ?Sized>(
    s: &S,
    x: &[f64],
    z: &[f64],
    mask: &[bool],
    scratch: &mut [f64],
) -> (f64, f64) {
    let m = s.dim_z();
    let (zhat, rest) = scratch.split_at_mut(m);
    let (std, rest) = rest.split_at_mut(m);
    let res = &mut rest[..m];
    s.observe(x, zhat);
    s.noise_std(x, std);
    s.residual(z, zhat, res);
    let (mut chi2, mut log_norm) = (0.0, 0.0);
    for k in (0..m).filter(|&k| mask[k]) {
        let e = res[k] / std[k];
        chi2 += e * e;
        log_norm += std[k].ln() + HALF_LN_2PI;
    }
    (chi2, log_norm)
}

/// The provided [`Sensor::log_likelihood`]: labelled readings, Gaussian or Gaussian + uniform.
pub(crate) fn labelled_log_likelihood<S: Sensor + ?Sized>(
    s: &S,
    x: &[f64],
    z: &[f64],
    mask: &[bool],
    outlier_probability: f64,
    scratch: &mut [f64],
) -> LikelihoodTerms {
    let eps = outlier_probability;
    if eps == 0.0 {
        let (chi2, log_norm) = s.likelihood_terms(x, z, mask, scratch);
        return LikelihoodTerms {
            log_likelihood: -0.5 * chi2 - log_norm,
            chi2,
            inliers: 0,
        };
    }
    let m = s.dim_z();
    let (zhat, rest) = scratch.split_at_mut(m);
    let (std, rest) = rest.split_at_mut(m);
    let res = &mut rest[..m];
    s.observe(x, zhat);
    s.noise_std(x, std);
    s.residual(z, zhat, res);
    let (ln_in, ln_floor) = ((1.0 - eps).ln(), (eps / (2.0 * OUTLIER_HALF_WIDTH)).ln());
    let (mut chi2, mut robust, mut inliers) = (0.0, 0.0, 0);
    for k in (0..m).filter(|&k| mask[k]) {
        let e = res[k] / std[k];
        chi2 += e * e;
        let gauss = ln_in - 0.5 * e * e - HALF_LN_2PI;
        if gauss > ln_floor {
            inliers += 1;
        }
        robust += ln_add_exp(gauss, ln_floor) - std[k].ln();
    }
    LikelihoodTerms {
        log_likelihood: robust,
        chi2,
        inliers,
    }
}

/// The provided [`Sensor::simulate`]: labelled readings with Gaussian noise.
pub(crate) fn gaussian_simulate<S: Sensor + ?Sized>(
    s: &S,
    x: &[f64],
    rng: &mut dyn rand::Rng,
    z: &mut [f64],
    mask: &mut [bool],
) {
    let nz = s.dim_z();
    let mut noisy = vec![0.0; nz];
    s.observe(x, &mut noisy);
    let mut std = vec![0.0; nz];
    s.noise_std(x, &mut std);
    mask.iter_mut().for_each(|m| *m = true);
    s.visible(x, mask);
    for (v, sd) in noisy.iter_mut().zip(&std) {
        let e: f64 = rand_distr::Distribution::sample(&rand_distr::StandardNormal, rng);
        *v += sd * e;
    }
    let zero = vec![0.0; nz];
    s.residual(&noisy, &zero, z);
}

/// What [`Sensor::log_likelihood`] gives the particle filter for one particle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LikelihoodTerms {
    /// `ln p(z | x)` over the visible readings; `−∞` for a zero likelihood. NaN or `+∞` (a
    /// broken sensor) is an error for the filter.
    pub log_likelihood: f64,
    /// `χ²` of the visible readings under their best explanation (labelled readings:
    /// `Σ_k (r_k/σ_k)²`; unlabelled: each reading's smallest `χ²` over the landmarks), for
    /// the depletion and injection tests.
    pub chi2: f64,
    /// With an outlier probability `ε > 0`: readings whose inlier term beats the outlier
    /// floor (0 when `ε = 0`).
    pub inliers: usize,
}

/// Half-width (in standard deviations) of the uniform outlier component of the robust
/// likelihood ([`Sensor::log_likelihood`] with `ε > 0`): its density is
/// `1/(2·OUTLIER_HALF_WIDTH·σ_k)`.
pub const OUTLIER_HALF_WIDTH: f64 = 10.0;

/// `ln(eᵃ + eᵇ)`, stable (the maximum is factored out), as `belief::log_sum_exp(&[a, b])`
/// computes it, bit for bit.
pub(crate) fn ln_add_exp(a: f64, b: f64) -> f64 {
    let m = f64::NEG_INFINITY.max(a).max(b);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + (0.0 + (a - m).exp() + (b - m).exp()).ln()
}

/// The readings of one sensor update, in the sensor's layout: `z` has
/// [`Sensor::dim_z`] numbers and `mask[k]` says whether reading `k` was received (a
/// landmark out of range, a dropout or an unsent reading is `false`; its `z[k]` is ignored).
/// For [`RangeBearing`], readings `2j` and `2j + 1` are the range (m) and bearing (rad) of
/// landmark `j`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Readings {
    /// The values.
    pub z: Vec<f64>,
    /// Which values were received.
    pub mask: Vec<bool>,
}

impl Readings {
    /// Nothing received (a sensor of `dim_z` readings).
    pub fn none(dim_z: usize) -> Self {
        Self {
            z: vec![0.0; dim_z],
            mask: vec![false; dim_z],
        }
    }

    /// Every reading of `z` received.
    pub fn all(z: Vec<f64>) -> Self {
        let mask = vec![true; z.len()];
        Self { z, mask }
    }

    /// How many readings were received.
    pub fn received(&self) -> usize {
        self.mask.iter().filter(|m| **m).count()
    }
}

/// Relative step of the provided finite-difference [`Sensor::info_hessian`].
pub const INFO_HESSIAN_STEP: f64 = 6e-6;

/// `½ ln 2π`, the per-reading constant of a Gaussian log-density.
pub const HALF_LN_2PI: f64 = 0.918_938_533_204_672_7;

/// Wraps an angle into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    if a > -PI && a <= PI {
        return a;
    }
    let mut r = (a + PI).rem_euclid(2.0 * PI) - PI;
    if r <= -PI {
        r += 2.0 * PI;
    }
    r
}

/// `Σ_i λ_i ∇²f_i` by central differences of the Jacobians (the provided
/// [`MotionModel::add_curvature`]): column `k` of each block is the difference of `λᵀA` or
/// `λᵀB` along `x_k` or `u_k`; the diagonal blocks are symmetrised.
#[allow(clippy::too_many_arguments)]
pub(crate) fn curvature_by_differences<M: MotionModel + ?Sized>(
    m: &M,
    x: &[f64],
    u: &[f64],
    dt: f64,
    lam: &[f64],
    hxx: &mut [f64],
    hux: &mut [f64],
    huu: &mut [f64],
) {
    let (nx, nu) = (m.state_dim(), m.control_dim());
    let (mut ap, mut bp) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
    let (mut am, mut bm) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
    let (mut dxx, mut dux, mut duu) = (vec![0.0; nx * nx], vec![0.0; nu * nx], vec![0.0; nu * nu]);
    for k in 0..nx + nu {
        let (mut xp, mut xm, mut up, mut um) = (x.to_vec(), x.to_vec(), u.to_vec(), u.to_vec());
        let h = if k < nx {
            let h = 1e-6 * x[k].abs().max(1.0);
            xp[k] += h;
            xm[k] -= h;
            h
        } else {
            let h = 1e-6 * u[k - nx].abs().max(1.0);
            up[k - nx] += h;
            um[k - nx] -= h;
            h
        };
        m.jacobians(&xp, &up, dt, &mut ap, &mut bp);
        m.jacobians(&xm, &um, dt, &mut am, &mut bm);
        let da = |j: usize| {
            (0..nx)
                .map(|i| lam[i] * (ap[(i, j)] - am[(i, j)]))
                .sum::<f64>()
                / (2.0 * h)
        };
        let db = |j: usize| {
            (0..nx)
                .map(|i| lam[i] * (bp[(i, j)] - bm[(i, j)]))
                .sum::<f64>()
                / (2.0 * h)
        };
        if k < nx {
            for j in 0..nx {
                dxx[j * nx + k] = da(j);
            }
            for j in 0..nu {
                dux[j * nx + k] = db(j);
            }
        } else {
            for j in 0..nu {
                duu[j * nu + (k - nx)] = db(j);
            }
        }
    }
    for i in 0..nx {
        for j in 0..nx {
            hxx[i * nx + j] += 0.5 * (dxx[i * nx + j] + dxx[j * nx + i]);
        }
    }
    for (h, d) in hux.iter_mut().zip(&dux) {
        *h += d;
    }
    for i in 0..nu {
        for j in 0..nu {
            huu[i * nu + j] += 0.5 * (duu[i * nu + j] + duu[j * nu + i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wrap_angle_range() {
        for k in -20..=20 {
            let a = 0.37 + k as f64 * 2.0 * PI;
            assert!((wrap_angle(a) - 0.37).abs() < 1e-9, "{a}");
        }
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
    }

    #[test]
    fn saturation_projection() {
        let b = Saturation::Ball { radius: 1.0 };
        let mut u = [3.0, 4.0];
        b.project(&mut u);
        assert!((u[0] - 0.6).abs() < 1e-15 && (u[1] - 0.8).abs() < 1e-15);
        assert!(b.violation(&u) < 1e-15);
        assert!((b.violation(&[3.0, 4.0]) - 4.0).abs() < 1e-15);
        let bx = Saturation::Box { limit: 2.0 };
        let mut w = [3.0, -5.0, 1.0, 0.0];
        bx.project(&mut w);
        assert_eq!(w, [2.0, -2.0, 1.0, 0.0]);
        assert_eq!(bx.violation(&[3.0, -5.0]), 3.0);
    }
}
