//! The `shortest-path` baseline's policy (`docs/evaluation.md`): no optimisation. Each step
//! the shortest collision-free path from the estimate to the goal is found on the visibility
//! graph of the homotopy module (the same inflated ellipses,
//! [`crate::planner::homotopy::explore`] with one class), and a lookahead controller drives
//! toward the point one step's reach along it ([`ShortestPathController`]).

use super::decision::PlanSummary;
use crate::geometry::Ellipse;
use crate::model::{MotionModel, Saturation};
use crate::planner::homotopy::{explore, HomotopySettings};
use crate::planner::{CostBreakdown, PlanStatus};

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
    ) -> PlanSummary {
        let length: f64 = self
            .path
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        PlanSummary {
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
            time_budget_ms: None,
            budget_overrun_ms: None,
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
