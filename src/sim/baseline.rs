//! The closed loop's baseline variants (`docs/evaluation.md`): which controller picks `u_t`
//! and which belief `b_t` the loop keeps. The paper's loop is the default of both; the
//! Monte Carlo's `shortest-path` and `gaussian` planners change one each.
//!
//! - [`ControllerKind::ShortestPath`]: no optimisation. Each step the shortest collision-free
//!   path from the estimate to the goal is found on the visibility graph of the homotopy
//!   module (the same inflated ellipses, [`crate::planner::homotopy::explore`] with one
//!   class), and a lookahead controller drives toward the point one step's reach along it
//!   ([`ShortestPathController`]).
//! - [`BeliefKind::Gaussian`]: the belief is a single Gaussian updated by the EKF
//!   ([`GaussianBelief`]), initialised by moment-matching the prior; the planner receives its
//!   mean as `x̂` and its covariance as `S_0` (for a Gaussian the second moment about the mean
//!   *is* the covariance, so no particles are drawn for the plan).

use super::run::{initial_particles, subsample};
use super::StepPlan;
use crate::belief::{
    estimate, Estimator, FilterReport, GaussianBelief, ParticleFilter, Particles, UpdateOptions,
};
use crate::geometry::Ellipse;
use crate::model::{MotionModel, Saturation, Sensor};
use crate::planner::homotopy::{explore, HomotopySettings};
use crate::planner::{CostBreakdown, PlanStatus};
use crate::scenario::Scenario;
use crate::Result;
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Random stream (of the run's seed) of the pictures of a Gaussian belief: the samples drawn
/// for the run record's `particles`. Far from the loop's own streams (0–4), and used for
/// pictures only, so it changes nothing else in the run.
pub const STREAM_GAUSSIAN_PICTURE: u64 = 100;

/// Who picks the control.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ControllerKind {
    /// The paper's planner `π` (SPEC §3, §5).
    #[default]
    Planner,
    /// Shortest visibility path and a lookahead tracking controller on the estimate.
    ShortestPath,
}

/// Which belief the loop keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BeliefKind {
    /// The weighted particle set and the SIR filter (SPEC §2).
    #[default]
    Particles,
    /// One Gaussian, updated by the EKF.
    Gaussian,
}

/// A closed-loop variant: the default is the paper's loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LoopVariant {
    /// Controller.
    pub controller: ControllerKind,
    /// Belief.
    pub belief: BeliefKind,
}

/// The belief a run keeps, behind the few operations the loop needs.
pub(super) enum RunBelief {
    Particles {
        particles: Particles,
        filter: ParticleFilter,
    },
    Gaussian {
        belief: GaussianBelief,
        pictures: Box<ChaCha8Rng>,
        picture_count: usize,
    },
}

impl RunBelief {
    /// The initial belief of a run with `seed`: the sampled prior, or its moment match.
    pub(super) fn new(scenario: &Scenario, seed: u64, kind: BeliefKind) -> Result<Self> {
        Ok(match kind {
            BeliefKind::Particles => Self::Particles {
                particles: initial_particles(scenario, seed)?,
                filter: ParticleFilter::new(scenario.belief.filter)?,
            },
            BeliefKind::Gaussian => {
                let mut pictures = ChaCha8Rng::seed_from_u64(seed);
                pictures.set_stream(STREAM_GAUSSIAN_PICTURE);
                Self::Gaussian {
                    belief: GaussianBelief::moment_match(&scenario.belief.initial)?,
                    pictures: Box::new(pictures),
                    picture_count: scenario.belief.particles.min(scenario.max_output_particles),
                }
            }
        })
    }

    /// `x̂`: the scenario's estimator on particles, the mean of a Gaussian.
    pub(super) fn estimate(&self, model: &dyn MotionModel, estimator: Estimator) -> Vec<f64> {
        match self {
            Self::Particles { particles, .. } => estimate(particles, model, estimator),
            Self::Gaussian { belief, .. } => belief.mean.clone(),
        }
    }

    /// `P(b, r, x_g)`.
    pub(super) fn goal_probability(&self, goal_xy: [f64; 2], radius: f64) -> f64 {
        match self {
            Self::Particles { particles, .. } => particles.goal_probability(goal_xy, radius),
            Self::Gaussian { belief, .. } => belief.goal_probability(goal_xy, radius),
        }
    }

    /// The states recorded for pictures: a subsample of the particles, or draws from the
    /// Gaussian (stream [`STREAM_GAUSSIAN_PICTURE`]).
    pub(super) fn pictures(&mut self, model: &dyn MotionModel, max: usize) -> Vec<Vec<f64>> {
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
    pub(super) fn position_variance(&self, model: &dyn MotionModel) -> f64 {
        match self {
            Self::Particles { particles, .. } => {
                let c = particles.covariance(model);
                c[(0, 0)] + c[(1, 1)]
            }
            Self::Gaussian { belief, .. } => belief.position_variance(),
        }
    }

    /// `S_0`, the second moment about `x̂` (SPEC §3).
    pub(super) fn second_moment_about(
        &self,
        x_hat: &[f64],
        model: &dyn MotionModel,
    ) -> DMatrix<f64> {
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
    #[allow(clippy::too_many_arguments)] // τ's inputs, the models, the options and the rng
    pub(super) fn update(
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

/// The `shortest-path` baseline's controller.
///
/// **Replanning rule:** every step, from the current estimate `x̂_t`, the shortest path to the
/// goal on the visibility graph of the inflated ellipses (the homotopy explorer with one
/// class; the straight segment without obstacles). When no path can be found — the estimate
/// lies inside an inflated ellipse, or the goal is walled in — the rest of the last path
/// found is followed from its point nearest to `x̂_t` (the straight segment to the goal if
/// there was none), and the step records an event.
///
/// **Tracking:** the target is the point at arc length `ℓ = v_max·dt` along the path (one
/// step's reach at the model's largest planar speed; the goal itself when the path is
/// shorter), with the heading of `x̂_t` kept; `u = B⁺ (target ⊖ f(x̂_t, 0))`
/// ([`MotionModel::control_toward`], exact for both shipped models), scaled down uniformly
/// (direction kept) until it satisfies the saturation. It is a proportional controller with
/// gain `1/dt` toward a lookahead point, saturated at `u_max` (holonomic) or `ω_max` (mecanum).
#[derive(Debug, Clone, Default)]
pub struct ShortestPathController {
    last: Option<Vec<[f64; 2]>>,
}

/// One step of the [`ShortestPathController`].
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingStep {
    /// The control to apply.
    pub control: Vec<f64>,
    /// The path followed, from (near) the estimate to the goal (m).
    pub path: Vec<[f64; 2]>,
    /// Why the path was not replanned, if it was not.
    pub event: Option<String>,
}

impl ShortestPathController {
    /// The control at estimate `x_hat` toward `goal_xy` among `ellipses` (see the type docs).
    pub fn step(
        &mut self,
        model: &dyn MotionModel,
        x_hat: &[f64],
        goal_xy: [f64; 2],
        ellipses: &[Ellipse],
        dt: f64,
    ) -> TrackingStep {
        let p = [x_hat[0], x_hat[1]];
        let settings = HomotopySettings {
            classes: 1,
            ..Default::default()
        };
        let (path, event) = if ellipses.is_empty() {
            (vec![p, goal_xy], None)
        } else {
            match explore(p, goal_xy, ellipses, &settings) {
                Ok(paths) => (paths[0].points.clone(), None),
                Err(e) => {
                    let rest = self
                        .last
                        .as_deref()
                        .map(|l| remainder(l, p))
                        .unwrap_or_else(|| vec![p, goal_xy]);
                    (
                        rest,
                        Some(format!(
                            "shortest path not replanned ({e}): following the previous one"
                        )),
                    )
                }
            }
        };
        let reach = model.max_planar_speed().map_or(f64::INFINITY, |v| v * dt);
        let target_xy = point_along(&path, reach);
        let mut target = x_hat.to_vec();
        target[0] = target_xy[0];
        target[1] = target_xy[1];
        let mut control = vec![0.0; model.control_dim()];
        model.control_toward(x_hat, &target, dt, &mut control);
        scale_into(model.saturation(), &mut control);
        self.last = Some(path.clone());
        TrackingStep {
            control,
            path,
            event,
        }
    }
}

impl TrackingStep {
    /// The step record's plan: the path as the planned trajectory (positions, with the
    /// estimate's other components), the time to compute it, status `converged`. The cost
    /// terms are zero: the baseline evaluates no cost.
    pub fn record(
        &self,
        x_hat: &[f64],
        dt: f64,
        plan_time_ms: f64,
        v_max: Option<f64>,
    ) -> StepPlan {
        let length: f64 = self
            .path
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        StepPlan {
            horizon: v_max.map_or(1, |v| (length / (v * dt)).ceil() as usize),
            status: PlanStatus::Converged,
            trajectory: self
                .path
                .iter()
                .map(|q| {
                    let mut s = x_hat.to_vec();
                    s[0] = q[0];
                    s[1] = q[1];
                    s
                })
                .collect(),
            cost: CostBreakdown::default(),
            chosen: "shortest_path".into(),
            candidates: 1,
            iterations: 0,
            plan_time_ms,
            terminal_residual: 0.0,
        }
    }
}

/// Scales `u` by one factor `s ∈ (0, 1]` so that it satisfies `sat` (the direction is kept,
/// unlike the per-component clamp of a box).
pub fn scale_into(sat: Saturation, u: &mut [f64]) {
    let s = match sat {
        Saturation::Ball { radius } => {
            let n = u.iter().map(|v| v * v).sum::<f64>().sqrt();
            if n > radius {
                radius / n
            } else {
                1.0
            }
        }
        Saturation::Box { limit } => {
            let m = u.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            if m > limit {
                limit / m
            } else {
                1.0
            }
        }
    };
    u.iter_mut().for_each(|v| *v *= s);
}

/// The point at arc length `s` (m) along the polyline (its end if it is shorter).
fn point_along(path: &[[f64; 2]], s: f64) -> [f64; 2] {
    let mut left = s;
    for w in path.windows(2) {
        let l = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        if l >= left && l > 0.0 {
            let t = left / l;
            return [
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            ];
        }
        left -= l;
    }
    path.last().copied().unwrap_or([0.0, 0.0])
}

/// The polyline from its point nearest to `p` on, starting at `p`.
fn remainder(path: &[[f64; 2]], p: [f64; 2]) -> Vec<[f64; 2]> {
    let mut best = (f64::INFINITY, 0, p);
    for (i, w) in path.windows(2).enumerate() {
        let (d, q) = nearest_on_segment(w[0], w[1], p);
        if d < best.0 {
            best = (d, i, q);
        }
    }
    let mut out = vec![p, best.2];
    out.extend_from_slice(&path[(best.1 + 1).min(path.len())..]);
    out
}

fn nearest_on_segment(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> (f64, [f64; 2]) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = [a[0] + t * dx, a[1] + t * dy];
    ((p[0] - q[0]).hypot(p[1] - q[1]), q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Holonomic2d, Mecanum, MecanumGeometry};
    use nalgebra::{Matrix2, Vector2};

    #[test]
    fn point_along_and_remainder() {
        let path = [[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]];
        assert_eq!(point_along(&path, 0.5), [0.5, 0.0]);
        assert_eq!(point_along(&path, 2.0), [1.0, 1.0]);
        assert_eq!(point_along(&path, 10.0), [1.0, 2.0]);
        let r = remainder(&path, [1.2, 0.5]);
        assert_eq!(r, vec![[1.2, 0.5], [1.0, 0.5], [1.0, 2.0]]);
    }

    #[test]
    fn holonomic_moves_one_step_along_the_path_at_full_speed() {
        let model = Holonomic2d {
            process_noise: [0.0; 2],
            u_max: 1.0,
        };
        let disc = Ellipse::new(Vector2::new(1.0, 0.0), Matrix2::identity() * 4.0);
        let mut c = ShortestPathController::default();
        let s = c.step(&model, &[0.0, 0.0], [2.0, 0.0], &[disc], 0.1);
        assert!(s.event.is_none());
        // Full speed, and around the disc (not straight through it along +x).
        let speed = s.control[0].hypot(s.control[1]);
        assert!((speed - 1.0).abs() < 1e-12, "{speed}");
        assert!(s.control[1].abs() > 0.3, "{:?}", s.control);
        // The path avoids the ellipse at every vertex and ends at the goal.
        assert_eq!(*s.path.last().unwrap(), [2.0, 0.0]);
        assert!(s.path[1..s.path.len() - 1]
            .iter()
            .all(|q| disc.value(&Vector2::new(q[0], q[1])) > 1.0));
        // Near the goal it lands on it (no overshoot).
        let s = c.step(&model, &[1.97, 0.0], [2.0, 0.0], &[], 0.1);
        assert!((s.control[0] - 0.3).abs() < 1e-12 && s.control[1].abs() < 1e-12);
        // From inside the ellipse no path exists: the previous one is followed.
        let s = c.step(&model, &[1.0, 0.1], [2.0, 0.0], &[disc], 0.1);
        assert!(s.event.is_some());
        assert_eq!(s.path[0], [1.0, 0.1]);
    }

    #[test]
    fn mecanum_translates_without_turning_within_the_wheel_bound() {
        let model = Mecanum {
            geometry: MecanumGeometry::YOUBOT,
            process_noise: [0.0; 3],
            omega_max: 12.0,
        };
        let mut c = ShortestPathController::default();
        let x = [0.0, 0.0, 0.7];
        let s = c.step(&model, &x, [3.0, 3.0], &[], 0.2);
        assert!(s.control.iter().all(|w| w.abs() <= 12.0 + 1e-12));
        let mut next = [0.0; 3];
        model.step(&x, &s.control, 0.2, &mut next);
        // Moves along the diagonal, heading unchanged.
        assert!(
            (next[0] - next[1]).abs() < 1e-12 && next[0] > 0.0,
            "{next:?}"
        );
        assert!((next[2] - 0.7).abs() < 1e-12);
    }

    #[test]
    fn scaling_keeps_the_direction() {
        let mut u = [24.0, -6.0, 12.0, 0.0];
        scale_into(Saturation::Box { limit: 12.0 }, &mut u);
        assert_eq!(u, [12.0, -3.0, 6.0, 0.0]);
        let mut v = [3.0, 4.0];
        scale_into(Saturation::Ball { radius: 1.0 }, &mut v);
        assert!((v[0] - 0.6).abs() < 1e-15 && (v[1] - 0.8).abs() < 1e-15);
        let mut w = [0.1, 0.2];
        scale_into(Saturation::Ball { radius: 1.0 }, &mut w);
        assert_eq!(w, [0.1, 0.2]);
    }
}
