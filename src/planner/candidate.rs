//! Candidates of a plan: where their initial guesses come from (the warm start, the
//! straight line, one path per homotopy class), how a path becomes controls, what an
//! optimised candidate records, and how the winner is selected (SPEC §3).

use super::problem::CostBreakdown;
use super::solver::SolveReport;
use crate::model::MotionModel;
use std::fmt;

/// Where a candidate's initial guess came from. Written as `"warm_start"`, `"straight"` or
/// `"class_<i>"` (in records and messages).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CandidateLabel {
    /// The previous plan shifted by one step.
    WarmStart,
    /// The straight line from the estimate to the goal.
    Straight,
    /// The initial path of homotopy class `i` (index into the request's paths).
    Class(usize),
    /// The previous plan shifted by one step, returned as it is when the time budget ran out
    /// ([`super::PlanStatus::WarmStartTail`]).
    WarmStartTail,
}

impl fmt::Display for CandidateLabel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CandidateLabel::WarmStart => f.write_str("warm_start"),
            CandidateLabel::Straight => f.write_str("straight"),
            CandidateLabel::Class(i) => write!(f, "class_{i}"),
            CandidateLabel::WarmStartTail => f.write_str("warm_start_tail"),
        }
    }
}

impl serde::Serialize for CandidateLabel {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// An initial path for one candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialPath {
    /// Polyline (m), first point at the estimate, last at the goal.
    pub points: Vec<[f64; 2]>,
    /// Homotopy invariant of the path (per-obstacle winding angles), if known.
    pub signature: Option<Vec<f64>>,
}

/// Initial paths in up to `classes` distinct homotopy classes from `start` to `goal` around
/// `ellipses` (SPEC §3), shortest first. With no ellipses, none (the planner's straight
/// line is the only guess there is). A start inside ellipses is pushed out of them first
/// (`exit_point`) and the paths begin at the start itself. When the explorer cannot run
/// (the goal lies inside an ellipse, the start inside ellipses it cannot be pushed out of,
/// or no path exists) the result is empty and the reason is returned, so the caller falls
/// back to its warm start or the straight line and records why.
pub fn candidate_paths(
    start: [f64; 2],
    goal: [f64; 2],
    ellipses: &[crate::geometry::Ellipse],
    classes: usize,
) -> (Vec<InitialPath>, Option<String>) {
    candidate_paths_until(start, goal, ellipses, classes, None)
}

/// [`candidate_paths`] by a `deadline` ([`explore_until`](super::homotopy::explore_until)):
/// an enumeration stopped there returns the classes found so far and says so in the second
/// element (`"homotopy explorer: stopped at the deadline with n of k classes"`).
pub fn candidate_paths_until(
    start: [f64; 2],
    goal: [f64; 2],
    ellipses: &[crate::geometry::Ellipse],
    classes: usize,
    deadline: Option<std::time::Instant>,
) -> (Vec<InitialPath>, Option<String>) {
    if ellipses.is_empty() {
        return (vec![], None);
    }
    let settings = super::homotopy::HomotopySettings {
        classes: classes.max(1),
        ..Default::default()
    };
    // A start inside explorer ellipses (the estimate may be clear of every barrier
    // ellipse while inside the wider explorer ones of a body with several balls) is pushed
    // out of them first; the paths then begin at the start itself.
    let exit = exit_point(start, ellipses);
    let from = exit.unwrap_or(start);
    match super::homotopy::explore_until(from, goal, ellipses, &settings, deadline) {
        Ok((paths, cut)) => {
            let why = cut.then(|| {
                format!(
                    "homotopy explorer: stopped at the deadline with {} of {} classes",
                    paths.len(),
                    settings.classes
                )
            });
            let paths = paths
                .into_iter()
                .map(|p| {
                    let mut points = p.points;
                    if exit.is_some_and(|e| e != start) {
                        points.insert(0, start);
                    }
                    InitialPath {
                        points,
                        signature: Some(p.signature),
                    }
                })
                .collect();
            (paths, why)
        }
        Err(e) => (vec![], Some(format!("homotopy explorer: {e}"))),
    }
}

/// Level set the explorer's start is pushed out to ([`exit_point`]).
const EXIT_LEVEL: f64 = 1.05;

/// `start` moved out of every ellipse that holds it (`r(start) ≤ 1`): along the ray from
/// each holding ellipse's centre to its [`EXIT_LEVEL`] level set, repeated while another
/// ellipse holds the point (a few rounds). `Some(start)` when no ellipse holds it, `None`
/// when the rounds do not find a point outside all of them (the explorer then says why).
///
/// The ray from the centre is not the nearest way out, but it is one that leaves the
/// ellipse where the start already lies towards its edge, and the planner (with the
/// barrier ellipses, not the explorer's) decides the actual trajectory from there.
fn exit_point(start: [f64; 2], ellipses: &[crate::geometry::Ellipse]) -> Option<[f64; 2]> {
    const ROUNDS: usize = 8;
    let mut x = nalgebra::Vector2::new(start[0], start[1]);
    for _ in 0..ROUNDS {
        let Some(e) = ellipses.iter().find(|e| e.value(&x) <= 1.0) else {
            return Some([x[0], x[1]]);
        };
        let d = x - e.center;
        let r = e.value(&x);
        // At the centre there is no ray: leave along the minor axis (the nearest edge).
        x = if r > 1e-12 {
            e.center + d * (EXIT_LEVEL / r).sqrt()
        } else {
            e.center + (e.axes().xi[0] - e.center) * EXIT_LEVEL.sqrt()
        };
    }
    ellipses
        .iter()
        .all(|e| e.value(&x) > 1.0)
        .then_some([x[0], x[1]])
}

/// One optimised candidate.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Candidate {
    /// Where the initial guess came from.
    pub label: CandidateLabel,
    /// Homotopy invariant of the initial path, if known.
    pub signature: Option<Vec<f64>>,
    /// Initial controls (`K` rows).
    pub initial_controls: Vec<Vec<f64>>,
    /// Initial MAP trajectory (`K + 1` rows).
    pub initial_trajectory: Vec<Vec<f64>>,
    /// Cost of the initial guess.
    pub initial_cost: CostBreakdown,
    /// Optimised controls.
    pub controls: Vec<Vec<f64>>,
    /// Optimised MAP trajectory.
    pub trajectory: Vec<Vec<f64>>,
    /// Optimised cost.
    pub cost: CostBreakdown,
    /// Solver report.
    pub solve: SolveReport,
    /// Whether the optimised plan enters an obstacle ellipse (dense check).
    pub enters_obstacle: bool,
}

/// Picks the cheapest acceptable candidate (collision-free, terminal residual within
/// `goal_tolerance`). A candidate whose optimised trajectory is in another homotopy class
/// (`classes`: winding angles about the obstacle centres) than the warm start must cost less
/// than `hysteresis ×` the warm start's cost to replace it; within one class the cheaper
/// wins. `None` when no candidate is acceptable.
pub(crate) fn select(
    candidates: &[Candidate],
    classes: &[Vec<f64>],
    hysteresis: f64,
    goal_tolerance: f64,
) -> Option<usize> {
    let ok = |c: &Candidate| !c.enters_obstacle && c.solve.terminal_residual <= goal_tolerance;
    let tol = super::homotopy::DEFAULT_SIGNATURE_TOLERANCE;
    let mut best: Option<usize> = None;
    for (i, c) in candidates.iter().enumerate() {
        if !ok(c) {
            continue;
        }
        best = match best {
            None => Some(i),
            Some(b) => {
                let cb = &candidates[b];
                let switching = cb.label == CandidateLabel::WarmStart
                    && !super::homotopy::same_class(&classes[i], &classes[b], tol);
                let threshold = if switching { hysteresis } else { 1.0 };
                if c.cost.total < threshold * cb.cost.total {
                    Some(i)
                } else {
                    Some(b)
                }
            }
        };
    }
    best
}

/// Turns a planar polyline into a control sequence of `K` steps: the path is resampled by
/// arc length into `K + 1` points and each step's control moves the rolled-out state toward
/// the next point ([`MotionModel::control_toward`]), then saturated. The heading target
/// goes linearly from the start heading to the goal heading (if the goal names one).
pub fn controls_along_path(
    model: &dyn MotionModel,
    x0: &[f64],
    goal: &[f64],
    path: &[[f64; 2]],
    horizon: usize,
    dt: f64,
) -> Vec<f64> {
    let (nx, nu) = (model.state_dim(), model.control_dim());
    let pts = super::homotopy::resample(path, horizon);
    let sat = model.saturation();
    let mut u = vec![0.0; horizon * nu];
    let mut x = x0.to_vec();
    let mut next = vec![0.0; nx];
    let mut target = x0.to_vec();
    let heading = model.heading_index();
    for t in 0..horizon {
        target[0] = pts[t + 1][0];
        target[1] = pts[t + 1][1];
        if let Some(h) = heading {
            let goal_heading = goal.get(h).copied();
            target[h] = match goal_heading {
                Some(g) => {
                    let d = crate::model::wrap_angle(g - x0[h]);
                    x0[h] + d * (t + 1) as f64 / horizon as f64
                }
                None => x0[h],
            };
        }
        let ut = &mut u[t * nu..(t + 1) * nu];
        model.control_toward(&x, &target, dt, ut);
        sat.project(ut);
        model.step(&x, ut, dt, &mut next);
        std::mem::swap(&mut x, &mut next);
    }
    u
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_written_as_before() {
        assert_eq!(CandidateLabel::WarmStart.to_string(), "warm_start");
        assert_eq!(CandidateLabel::Straight.to_string(), "straight");
        assert_eq!(CandidateLabel::Class(3).to_string(), "class_3");
        let json = serde_json::to_string(&[CandidateLabel::Class(12), CandidateLabel::WarmStart]);
        assert_eq!(json.ok().as_deref(), Some(r#"["class_12","warm_start"]"#));
    }

    fn candidate(label: CandidateLabel, cost: f64, enters: bool) -> Candidate {
        let rep = SolveReport {
            status: crate::planner::PlanStatus::Converged,
            method: crate::planner::SolverMethod::Newton,
            newton_iterations_before_fallback: 0,
            outer_iterations: 1,
            inner_iterations: 1,
            evaluations: 1,
            solve_time_ms: 0.0,
            multipliers: vec![],
            terminal_residual: 0.0,
            max_saturation_violation: 0.0,
        };
        Candidate {
            label,
            signature: None,
            initial_controls: vec![],
            initial_trajectory: vec![],
            initial_cost: CostBreakdown::default(),
            controls: vec![],
            trajectory: vec![],
            cost: CostBreakdown {
                total: cost,
                ..Default::default()
            },
            solve: rep,
            enters_obstacle: enters,
        }
    }

    #[test]
    fn selection_applies_hysteresis_only_across_classes() {
        let left = vec![1.2];
        let right = vec![-1.2];
        let cands = [
            candidate(CandidateLabel::WarmStart, 100.0, false),
            candidate(CandidateLabel::Class(0), 95.0, false),
            candidate(CandidateLabel::Class(1), 80.0, false),
        ];
        // Another class 5% cheaper does not beat the warm start at hysteresis 0.9 …
        assert_eq!(
            select(&cands[..2], &[left.clone(), right.clone()], 0.9, 1e-6),
            Some(0)
        );
        // … 20% cheaper does.
        assert_eq!(
            select(
                &[cands[0].clone(), cands[2].clone()],
                &[left.clone(), right.clone()],
                0.9,
                1e-6
            ),
            Some(1)
        );
        // Within the warm start's own class the cheaper wins outright.
        assert_eq!(
            select(&cands[..2], &[left.clone(), left.clone()], 0.9, 1e-6),
            Some(1)
        );
        // Colliding or goal-missing candidates never win; none acceptable gives None.
        let bad = [
            candidate(CandidateLabel::Class(0), 1.0, true),
            candidate(CandidateLabel::Class(1), 2.0, true),
        ];
        assert_eq!(
            select(&bad, &[left.clone(), right.clone()], 0.9, 1e-6),
            None
        );
        let mut far = candidate(CandidateLabel::Class(0), 1.0, false);
        far.solve.terminal_residual = 1e-3;
        assert_eq!(
            select(&[far, cands[1].clone()], &[left, right], 0.9, 1e-6),
            Some(1)
        );
    }

    fn disc(c: [f64; 2], r: f64) -> crate::geometry::Ellipse {
        crate::geometry::Ellipse::new(
            nalgebra::Vector2::new(c[0], c[1]),
            nalgebra::Matrix2::identity() / (r * r),
        )
    }

    #[test]
    fn a_start_inside_explorer_ellipses_is_pushed_out_and_the_paths_begin_there() {
        let ellipses = [disc([0.0, 0.0], 1.0), disc([2.5, 0.3], 0.5)];
        let start = [-0.3, 0.1];
        let goal = [5.0, 0.0];
        // The explorer alone refuses such a start.
        let settings = crate::planner::homotopy::HomotopySettings::default();
        assert!(crate::planner::homotopy::explore(start, goal, &ellipses, &settings).is_err());
        let (paths, why) = candidate_paths(start, goal, &ellipses, 2);
        assert!(why.is_none(), "{why:?}");
        // The explorer's own paths from the exit point, with the start in front.
        let exit = paths[0].points[1];
        let own = crate::planner::homotopy::explore(exit, goal, &ellipses, &settings).unwrap();
        assert_eq!(paths.len(), own.len().min(2));
        for (p, o) in paths.iter().zip(&own) {
            assert_eq!(p.points[1..], o.points[..]);
        }
        for p in &paths {
            assert_eq!(p.points[0], start);
            let exit = nalgebra::Vector2::new(p.points[1][0], p.points[1][1]);
            for e in &ellipses {
                assert!(e.value(&exit) > 1.0, "{exit:?} inside");
            }
            assert_eq!(*p.points.last().unwrap(), goal);
        }
        // Along the ray from the first disc's centre to its 1.05 level set: at 1.05^½ m.
        let exit = paths[0].points[1];
        assert!(
            (exit[0].hypot(exit[1]) - 1.05f64.sqrt()).abs() < 1e-12,
            "{exit:?}"
        );
        assert!((exit[1] / exit[0] + 0.1 / 0.3).abs() < 1e-12);
        // Outside every ellipse the paths are the explorer's own.
        let outside = [-2.0, 0.0];
        let (paths, _) = candidate_paths(outside, goal, &ellipses, 2);
        let own = crate::planner::homotopy::explore(outside, goal, &ellipses, &settings).unwrap();
        assert_eq!(paths[0].points, own[0].points);
    }

    proptest::proptest! {
        /// The exit point is outside every ellipse, or there is none; a point outside them
        /// all is its own exit.
        #[test]
        fn the_exit_point_is_outside_every_ellipse(
            cx in -2.0f64..2.0, cy in -2.0f64..2.0, r1 in 0.2f64..2.0,
            a in 0.1f64..1.5, b in 0.1f64..1.5, th in 0.0f64..3.2,
            dx in -1.0f64..1.0, dy in -1.0f64..1.0, sx in -3.0f64..3.0, sy in -3.0f64..3.0,
        ) {
            let (c, s) = (th.cos(), th.sin());
            let rot = nalgebra::Matrix2::new(c, -s, s, c);
            let p = rot * nalgebra::Matrix2::new(1.0 / (a * a), 0.0, 0.0, 1.0 / (b * b)) * rot.transpose();
            let ellipses = [
                disc([cx, cy], r1),
                crate::geometry::Ellipse::new(nalgebra::Vector2::new(cx + dx, cy + dy), p),
            ];
            let start = [sx, sy];
            match exit_point(start, &ellipses) {
                Some(x) => {
                    let v = nalgebra::Vector2::new(x[0], x[1]);
                    for e in &ellipses {
                        proptest::prop_assert!(e.value(&v) > 1.0);
                    }
                    let sv = nalgebra::Vector2::new(sx, sy);
                    if ellipses.iter().all(|e| e.value(&sv) > 1.0) {
                        proptest::prop_assert_eq!(x, start);
                    }
                }
                None => {
                    let sv = nalgebra::Vector2::new(sx, sy);
                    proptest::prop_assert!(ellipses.iter().any(|e| e.value(&sv) <= 1.0));
                }
            }
        }
    }
}
