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
/// line is the only guess there is). When the
/// explorer cannot run (the start or goal lies inside an ellipse, or no path exists) the
/// result is empty and the reason is returned, so the caller falls back to its warm start
/// or the straight line and records why.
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
    match super::homotopy::explore_until(start, goal, ellipses, &settings, deadline) {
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
                .map(|p| InitialPath {
                    points: p.points,
                    signature: Some(p.signature),
                })
                .collect();
            (paths, why)
        }
        Err(e) => (vec![], Some(format!("homotopy explorer: {e}"))),
    }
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
}
