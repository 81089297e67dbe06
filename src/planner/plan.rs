//! The policy `π` of the closed loop: build the problem from the belief, optimise each
//! candidate initial guess, reject plans that enter an ellipse, pick the cheapest (with
//! hysteresis against switching class), and keep the solution as the next warm start.

use super::barrier::BarrierEllipse;
use super::problem::{evaluate, BodyBall, CostBreakdown, Problem, Workspace};
use super::settings::PlannerSettings;
use super::solver::{solve, SolveReport, SolveStatus, SolverCache};
use crate::model::{MotionModel, Sensor};
use crate::{Error, Result};
use nalgebra::DMatrix;
use std::time::Instant;

/// What the policy is given at one control step.
pub struct PlanRequest<'a> {
    /// Motion model.
    pub model: &'a dyn MotionModel,
    /// Sensor (information weight).
    pub sensor: &'a dyn Sensor,
    /// Time step (s).
    pub dt: f64,
    /// Horizon `K` for this plan.
    pub horizon: usize,
    /// MAP estimate `x̂_{t'}`.
    pub x_hat: &'a [f64],
    /// `S_0 = Σ_i w^i (x^i − x̂)(x^i − x̂)ᵀ`.
    pub s0: &'a DMatrix<f64>,
    /// Goal (first `goal.len()` state components).
    pub goal: &'a [f64],
    /// Body balls.
    pub balls: &'a [BodyBall],
    /// Barrier ellipses `[ball][t][i]` (empty: no obstacles).
    pub obstacles: &'a [Vec<Vec<BarrierEllipse>>],
    /// Initial paths to start from, each a polyline of planar points from the estimate to the
    /// goal (e.g. one per homotopy class). Empty: the straight line.
    pub paths: &'a [InitialPath],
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
/// `ellipses` (SPEC §3), shortest first. With no ellipses, the straight line. When the
/// explorer cannot run (the start or goal lies inside an ellipse, or no path exists) the
/// result is empty and the reason is returned, so the caller falls back to its warm start
/// or the straight line and records why.
pub fn candidate_paths(
    start: [f64; 2],
    goal: [f64; 2],
    ellipses: &[crate::geometry::Ellipse],
    classes: usize,
) -> (Vec<InitialPath>, Option<String>) {
    if ellipses.is_empty() {
        return (vec![], None);
    }
    let settings = super::homotopy::HomotopySettings {
        classes: classes.max(1),
        ..Default::default()
    };
    match super::homotopy::explore(start, goal, ellipses, &settings) {
        Ok(paths) => (
            paths
                .into_iter()
                .map(|p| InitialPath {
                    points: p.points,
                    signature: Some(p.signature),
                })
                .collect(),
            None,
        ),
        Err(e) => (vec![], Some(format!("homotopy explorer: {e}"))),
    }
}

/// Outcome of a plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// Converged, goal reached, collision-free.
    Converged,
    /// The optimiser stopped at its iteration limit; the plan reaches the goal and is
    /// collision-free but may not be optimal.
    IterationLimit,
    /// The optimiser stopped at its time limit (as above otherwise).
    TimeLimit,
    /// The optimiser stopped making progress (as above otherwise).
    Stalled,
    /// The optimiser found no acceptable step, yet the plan reaches the goal and is
    /// collision-free (as above otherwise).
    NoAcceptableStep,
    /// Every candidate's optimised plan enters an obstacle ellipse.
    NoCollisionFreePlan,
    /// The best plan misses the goal by more than the goal tolerance.
    GoalNotReached,
}

/// One optimised candidate.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Candidate {
    /// `"warm_start"`, `"straight"` or `"class_<i>"`.
    pub label: String,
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

/// A plan: the winning candidate and all candidates.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Plan {
    /// Outcome.
    pub status: PlanStatus,
    /// Index of the winning candidate in `candidates`.
    pub chosen: usize,
    /// All candidates, in the order they were optimised.
    pub candidates: Vec<Candidate>,
    /// `S_1..S_K` the information cost used (propagated along the winner's nominal).
    #[serde(skip)]
    pub moments: Vec<DMatrix<f64>>,
    /// Wall-clock time of the whole plan (ms).
    pub plan_time_ms: f64,
    /// Candidates ruled out by a numerical failure of their solve, with the reason.
    pub failures: Vec<String>,
}

impl Plan {
    /// The winning candidate.
    pub fn best(&self) -> &Candidate {
        &self.candidates[self.chosen]
    }
    /// The first control, to apply now.
    pub fn first_control(&self) -> &[f64] {
        &self.best().controls[0]
    }
}

/// An initial guess: label, controls, class signature, initial multipliers.
type Guess = (String, Vec<f64>, Option<Vec<f64>>, Vec<f64>);

struct WarmStart {
    controls: Vec<f64>,
    multipliers: Vec<f64>,
    signature: Option<Vec<f64>>,
}

/// The planner: settings, reusable workspace and solver cache, and the warm start.
pub struct Planner {
    /// Settings.
    pub settings: PlannerSettings,
    ws: Option<Workspace>,
    cache: Option<SolverCache>,
    warm: Option<WarmStart>,
    /// Plans since the straight line was last optimised next to a warm start.
    since_straight: usize,
}

/// Picks the cheapest acceptable candidate (collision-free, terminal residual within
/// `goal_tolerance`). A candidate whose optimised trajectory is in another homotopy class
/// (`classes`: winding angles about the obstacle centres) than the warm start must cost less
/// than `hysteresis ×` the warm start's cost to replace it; within one class the cheaper
/// wins. `None` when no candidate is acceptable.
pub fn select(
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
                let switching = cb.label == "warm_start"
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

fn rows(flat: &[f64], width: usize) -> Vec<Vec<f64>> {
    flat.chunks(width).map(|c| c.to_vec()).collect()
}

/// Whether the body balls' centres, interpolated densely along the trajectory, enter any
/// barrier ellipse of the matching time frame; see [`super::problem::trajectory_enters_obstacle`].
pub fn enters_obstacle(
    model: &dyn MotionModel,
    traj: &[Vec<f64>],
    balls: &[BodyBall],
    obstacles: &[Vec<Vec<BarrierEllipse>>],
) -> bool {
    super::problem::trajectory_enters_obstacle(model, &traj.concat(), balls, obstacles)
}

impl Planner {
    /// A planner with these settings and no warm start.
    pub fn new(settings: PlannerSettings) -> Self {
        Self {
            settings,
            ws: None,
            cache: None,
            warm: None,
            since_straight: 0,
        }
    }

    /// Forgets the warm start (e.g. after the robot was kidnapped).
    pub fn reset(&mut self) {
        self.warm = None;
        self.since_straight = 0;
    }

    /// Plans from `req`: optimises the warm start (the previous plan shifted by one step) if
    /// there is one, and every initial path (or the straight line — next to a warm start only
    /// when the warm start's plan is not acceptable or every `homotopy_every` plans), and
    /// picks the cheapest
    /// collision-free plan that reaches the goal. A candidate of a different homotopy class
    /// than the warm start wins only if its cost is below `hysteresis ×` the warm start's.
    ///
    /// # Errors
    /// [`Error::GoalUnreachable`] if the goal is farther than `K·dt·v_max`;
    /// [`Error::InvalidInput`] on inconsistent inputs; solver failures.
    pub fn plan(&mut self, req: &PlanRequest) -> Result<Plan> {
        let start = Instant::now();
        let model = req.model;
        let (nx, nu, k) = (model.state_dim(), model.control_dim(), req.horizon);
        let n = k * nu;
        let n1 = req.goal.len();
        let s = &self.settings;
        // Initial guesses.
        let mut guesses: Vec<Guess> = Vec::new();
        if let Some(w) = self.warm.take() {
            let mut u = vec![0.0; n];
            // Shift by one step; the tail is filled with zeros (slow down toward the goal).
            let avail = (w.controls.len() / nu).saturating_sub(1).min(k);
            u[..avail * nu].copy_from_slice(&w.controls[nu..(avail + 1) * nu]);
            let y = if w.multipliers.len() == n1 {
                w.multipliers
            } else {
                vec![0.0; n1]
            };
            guesses.push(("warm_start".into(), u, w.signature, y));
        }
        let straight = [[req.x_hat[0], req.x_hat[1]], [req.goal[0], req.goal[1]]];
        // With a warm start and no initial paths, the straight line is a second opinion: it is
        // optimised only when the warm start's plan is not acceptable, or every
        // `homotopy_every` plans (so a better class reachable by the straight line is found).
        let conditional_straight = !guesses.is_empty() && req.paths.is_empty();
        if req.paths.is_empty() {
            let u = controls_along_path(model, req.x_hat, req.goal, &straight, k, req.dt);
            guesses.push(("straight".into(), u, None, vec![0.0; n1]));
        } else {
            for (i, p) in req.paths.iter().enumerate() {
                let u = controls_along_path(model, req.x_hat, req.goal, &p.points, k, req.dt);
                guesses.push((format!("class_{i}"), u, p.signature.clone(), vec![0.0; n1]));
            }
        }
        if !self
            .ws
            .as_ref()
            .is_some_and(|w| w.state(0).len() == nx && w.xs.len() == (k + 1) * nx)
        {
            self.ws = Some(Workspace::new(nx, nu, k));
        }
        if !self.cache.as_ref().is_some_and(|c| c.fits(n, n1)) {
            self.cache = Some(SolverCache::new(n, n1, &s.solver));
        }
        let (Some(ws), Some(cache)) = (self.ws.as_mut(), self.cache.as_mut()) else {
            return Err(Error::Solver("workspace allocation".into()));
        };
        let mut candidates = Vec::with_capacity(guesses.len());
        let mut failures = Vec::new();
        let mut last_error = None;
        let mut moments_of = Vec::with_capacity(guesses.len());
        for (label, mut u, signature, y0) in guesses {
            if conditional_straight && label == "straight" {
                let acceptable = candidates.iter().any(|c: &Candidate| {
                    !c.enters_obstacle && c.solve.terminal_residual <= s.goal_tolerance
                });
                if acceptable && self.since_straight + 1 < s.homotopy_every.max(1) {
                    self.since_straight += 1;
                    continue;
                }
                self.since_straight = 0;
            }
            // S_t along this candidate's nominal (its initial guess).
            let moments = Problem::propagate_moments(model, req.x_hat, req.s0, &u, req.dt);
            let problem = Problem {
                model,
                sensor: req.sensor,
                dt: req.dt,
                horizon: k,
                x0: req.x_hat.to_vec(),
                goal: req.goal.to_vec(),
                info_weight: s.info_weight,
                effort_weight: s.effort_weight.clone(),
                moments,
                balls: req.balls.to_vec(),
                obstacles: req.obstacles.to_vec(),
                barrier: s.barrier,
            };
            problem.validate()?;
            let initial_cost = evaluate(&problem, &u, ws, None);
            let initial_trajectory = rows(&ws.xs, nx);
            let initial_controls = rows(&u, nu);
            // A numerical failure of one candidate (e.g. a non-finite barrier gradient where a
            // rollout meets an axis point) rules that candidate out, not the plan.
            let report = match solve(&problem, &mut u, &y0, &s.solver, cache, ws) {
                Ok(r) => r,
                Err(e @ (Error::NonFinite { .. } | Error::Solver(_))) => {
                    failures.push(format!("candidate {label}: {e}"));
                    last_error = Some(e);
                    continue;
                }
                Err(e) => return Err(e),
            };
            let cost = evaluate(&problem, &u, ws, None);
            if !cost.total.is_finite() {
                let e = Error::NonFinite {
                    quantity: format!("planned cost of candidate {label}"),
                    step: 0,
                    value: cost.total,
                };
                failures.push(e.to_string());
                last_error = Some(e);
                continue;
            }
            let trajectory = rows(&ws.xs, nx);
            let enters = enters_obstacle(model, &trajectory, req.balls, req.obstacles);
            candidates.push(Candidate {
                label,
                signature,
                initial_controls,
                initial_trajectory,
                initial_cost,
                controls: rows(&u, nu),
                trajectory,
                cost,
                solve: report,
                enters_obstacle: enters,
            });
            moments_of.push(problem.moments);
        }
        if candidates.is_empty() {
            return Err(
                last_error.unwrap_or_else(|| Error::Solver("no candidate to optimise".into()))
            );
        }
        // Selection, by the class of each optimised trajectory about the obstacle centres.
        let centres: Vec<[f64; 2]> = req
            .obstacles
            .first()
            .and_then(|f| f.first())
            .map(|es| {
                es.iter()
                    .map(|e| [e.ellipse.center[0], e.ellipse.center[1]])
                    .collect()
            })
            .unwrap_or_default();
        let classes: Vec<Vec<f64>> = candidates
            .iter()
            .map(|c| {
                let pts: Vec<[f64; 2]> = c.trajectory.iter().map(|x| [x[0], x[1]]).collect();
                super::homotopy::winding_angles(&pts, &centres)
            })
            .collect();
        let best = select(&candidates, &classes, s.hysteresis, s.goal_tolerance);
        let (chosen, status) = match best {
            Some(b) => {
                let st = match candidates[b].solve.status {
                    SolveStatus::Converged => PlanStatus::Converged,
                    SolveStatus::IterationLimit => PlanStatus::IterationLimit,
                    SolveStatus::TimeLimit => PlanStatus::TimeLimit,
                    SolveStatus::Stalled => PlanStatus::Stalled,
                    SolveStatus::NoAcceptableStep => PlanStatus::NoAcceptableStep,
                };
                (b, st)
            }
            None => {
                // Report the cheapest anyway, with a status that says it must not be used
                // blindly.
                let b = candidates
                    .iter()
                    .enumerate()
                    .min_by(|a, b| a.1.cost.total.total_cmp(&b.1.cost.total))
                    .map_or(0, |(i, _)| i);
                let st = if candidates.iter().all(|c| c.enters_obstacle) {
                    PlanStatus::NoCollisionFreePlan
                } else {
                    PlanStatus::GoalNotReached
                };
                (b, st)
            }
        };
        let win = &candidates[chosen];
        self.warm = Some(WarmStart {
            controls: win.controls.concat(),
            multipliers: win.solve.multipliers.clone(),
            signature: win.signature.clone(),
        });
        Ok(Plan {
            status,
            chosen,
            moments: moments_of.swap_remove(chosen),
            candidates,
            plan_time_ms: start.elapsed().as_secs_f64() * 1e3,
            failures,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{
        Holonomic2d, InfoAggregation, Landmark, Mecanum, MecanumGeometry, NoiseGrowth, RangeBearing,
    };

    fn sensor(heading: Option<usize>) -> RangeBearing {
        RangeBearing {
            landmarks: vec![Landmark {
                position: [1.0, 0.5],
            }],
            range: NoiseGrowth {
                sigma0: 0.01,
                kappa: 0.05,
            },
            bearing: NoiseGrowth {
                sigma0: 0.01,
                kappa: 0.05,
            },
            max_range: None,
            heading_index: heading,
            aggregation: InfoAggregation::Sum,
        }
    }

    fn candidate(label: &str, cost: f64, enters: bool) -> Candidate {
        let rep = SolveReport {
            status: SolveStatus::Converged,
            method: crate::planner::solver::SolverMethod::Newton,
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
            label: label.into(),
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
            candidate("warm_start", 100.0, false),
            candidate("class_0", 95.0, false),
            candidate("class_1", 80.0, false),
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
            candidate("class_0", 1.0, true),
            candidate("class_1", 2.0, true),
        ];
        assert_eq!(
            select(&bad, &[left.clone(), right.clone()], 0.9, 1e-6),
            None
        );
        let mut far = candidate("class_0", 1.0, false);
        far.solve.terminal_residual = 1e-3;
        assert_eq!(
            select(&[far, cands[1].clone()], &[left, right], 0.9, 1e-6),
            Some(1)
        );
    }

    /// A point robot whose dynamics are not finite for `u_x < −0.3` (a stand-in for any
    /// numerical failure of one candidate's rollout).
    struct Fragile(Holonomic2d);

    impl MotionModel for Fragile {
        fn name(&self) -> &str {
            "fragile"
        }
        fn state_dim(&self) -> usize {
            2
        }
        fn control_dim(&self) -> usize {
            2
        }
        fn noise_dim(&self) -> usize {
            2
        }
        fn step(&self, x: &[f64], u: &[f64], dt: f64, next: &mut [f64]) {
            self.0.step(x, u, dt, next);
            if u[0] < -0.3 {
                next[0] = f64::NAN;
            }
        }
        fn jacobians(
            &self,
            x: &[f64],
            u: &[f64],
            dt: f64,
            a: &mut DMatrix<f64>,
            b: &mut DMatrix<f64>,
        ) {
            self.0.jacobians(x, u, dt, a, b);
        }
        fn noise_gain(&self, x: &[f64], g: &mut DMatrix<f64>) {
            self.0.noise_gain(x, g);
        }
        fn saturation(&self) -> crate::model::Saturation {
            self.0.saturation()
        }
        fn max_planar_speed(&self) -> Option<f64> {
            self.0.max_planar_speed()
        }
    }

    #[test]
    fn a_candidate_whose_rollout_is_not_finite_is_ruled_out_not_the_plan() {
        let model = Fragile(Holonomic2d {
            process_noise: [0.01; 2],
            u_max: 1.0,
        });
        let sens = sensor(None);
        let s0 = DMatrix::from_row_slice(2, 2, &[0.05, 0.0, 0.0, 0.05]);
        let balls = [BodyBall {
            offset: 0.0,
            radius: 0.0,
        }];
        // The first path starts with a long step in −x (rollout not finite), the second is
        // the straight line.
        let paths = [
            InitialPath {
                points: vec![[0.0, 0.0], [-2.0, 0.0], [2.0, 2.0]],
                signature: None,
            },
            InitialPath {
                points: vec![[0.0, 0.0], [2.0, 2.0]],
                signature: None,
            },
        ];
        let req = PlanRequest {
            model: &model,
            sensor: &sens,
            dt: 0.2,
            horizon: 40,
            x_hat: &[0.0, 0.0],
            s0: &s0,
            goal: &[2.0, 2.0],
            balls: &balls,
            obstacles: &[],
            paths: &paths,
        };
        let plan = Planner::new(PlannerSettings::new(2)).plan(&req).unwrap();
        assert_eq!(plan.candidates.len(), 1);
        assert_eq!(plan.candidates[0].label, "class_1");
        assert_eq!(plan.status, PlanStatus::Converged);
        assert_eq!(plan.failures.len(), 1, "{:?}", plan.failures);
        assert!(
            plan.failures[0].starts_with("candidate class_0"),
            "{:?}",
            plan.failures
        );
        // With only the failing path, the plan itself fails with the typed error.
        let only_bad = PlanRequest {
            paths: &paths[..1],
            ..req
        };
        let err = Planner::new(PlannerSettings::new(2))
            .plan(&only_bad)
            .unwrap_err();
        assert!(matches!(err, Error::NonFinite { .. }), "{err}");
    }

    #[test]
    fn point_robot_plan_reaches_goal_and_bends_toward_landmark() {
        let model = Holonomic2d {
            process_noise: [0.01; 2],
            u_max: 1.0,
        };
        let sens = sensor(None);
        let s0 = DMatrix::from_row_slice(2, 2, &[0.05, 0.0, 0.0, 0.05]);
        let mut with_info = PlannerSettings::new(2);
        with_info.info_weight = 1.0;
        let mut no_info = with_info.clone();
        no_info.info_weight = 0.0;
        let balls = [BodyBall {
            offset: 0.0,
            radius: 0.0,
        }];
        let req = PlanRequest {
            model: &model,
            sensor: &sens,
            dt: 0.1,
            horizon: 40,
            x_hat: &[0.0, 0.0],
            s0: &s0,
            goal: &[2.0, 2.0],
            balls: &balls,
            obstacles: &[],
            paths: &[],
        };
        let p1 = Planner::new(with_info).plan(&req).unwrap();
        let p0 = Planner::new(no_info).plan(&req).unwrap();
        assert_eq!(p1.status, PlanStatus::Converged);
        assert!(p1.best().solve.terminal_residual < 1e-8);
        // Without information the optimum is the straight line at constant speed.
        for x in &p0.best().trajectory {
            assert!((x[0] - x[1]).abs() < 1e-6, "{x:?}");
        }
        // With it, the path bends toward the landmark at (1, 0.5): below the diagonal.
        let mid = &p1.best().trajectory[20];
        assert!(mid[0] - mid[1] > 0.05, "{mid:?}");
        // And it trades effort for information: it passes closer to the landmark, at more
        // effort than the straight line.
        let closest = |p: &Plan| {
            p.best()
                .trajectory
                .iter()
                .map(|x| (x[0] - 1.0).hypot(x[1] - 0.5))
                .fold(f64::INFINITY, f64::min)
        };
        assert!(
            closest(&p1) < closest(&p0) - 0.05,
            "{} vs {}",
            closest(&p1),
            closest(&p0)
        );
        assert!(p1.best().cost.effort > p0.best().cost.effort);
    }

    #[test]
    fn unreachable_goal_is_a_typed_error() {
        let model = Holonomic2d {
            process_noise: [0.01; 2],
            u_max: 1.0,
        };
        let sens = sensor(None);
        let s0 = DMatrix::identity(2, 2) * 0.01;
        let balls = [BodyBall {
            offset: 0.0,
            radius: 0.0,
        }];
        let req = PlanRequest {
            model: &model,
            sensor: &sens,
            dt: 0.1,
            horizon: 10,
            x_hat: &[0.0, 0.0],
            s0: &s0,
            goal: &[2.0, 2.0],
            balls: &balls,
            obstacles: &[],
            paths: &[],
        };
        let e = Planner::new(PlannerSettings::new(2))
            .plan(&req)
            .unwrap_err();
        match e {
            Error::GoalUnreachable {
                distance,
                reach,
                horizon,
                ..
            } => {
                assert!((distance - 8f64.sqrt()).abs() < 1e-12);
                assert!((reach - 1.0).abs() < 1e-12);
                assert_eq!(horizon, 10);
            }
            other => panic!("unexpected {other}"),
        }
    }

    #[test]
    fn mecanum_plan_reaches_goal_within_wheel_limits() {
        let model = Mecanum {
            geometry: MecanumGeometry::YOUBOT,
            process_noise: [0.01; 3],
            omega_max: 12.0,
        };
        let sens = sensor(Some(2));
        let s0 = DMatrix::identity(3, 3) * 0.01;
        let balls = [
            BodyBall {
                offset: 0.15,
                radius: 0.2,
            },
            BodyBall {
                offset: -0.15,
                radius: 0.2,
            },
        ];
        let mut st = PlannerSettings::new(4);
        st.effort_weight = vec![0.01; 4];
        let req = PlanRequest {
            model: &model,
            sensor: &sens,
            dt: 0.2,
            horizon: 50,
            x_hat: &[0.0, 0.0, 0.0],
            s0: &s0,
            goal: &[2.0, 1.0],
            balls: &balls,
            obstacles: &[],
            paths: &[],
        };
        let p = Planner::new(st).plan(&req).unwrap();
        let b = p.best();
        assert!(
            b.solve.terminal_residual < 1e-8,
            "{}",
            b.solve.terminal_residual
        );
        assert!(b.solve.max_saturation_violation < 1e-12);
        assert!(b.cost.total < b.initial_cost.total);
    }

    #[test]
    fn warm_start_is_used_on_the_next_plan() {
        let model = Holonomic2d {
            process_noise: [0.01; 2],
            u_max: 1.0,
        };
        let sens = sensor(None);
        let s0 = DMatrix::identity(2, 2) * 0.02;
        let balls = [BodyBall {
            offset: 0.0,
            radius: 0.0,
        }];
        let mut planner = Planner::new(PlannerSettings::new(2));
        let mk = |x: &'static [f64], k| PlanRequest {
            model: &model,
            sensor: &sens,
            dt: 0.1,
            horizon: k,
            x_hat: x,
            s0: &s0,
            goal: &[2.0, 2.0],
            balls: &balls,
            obstacles: &[],
            paths: &[],
        };
        let p1 = planner.plan(&mk(&[0.0, 0.0], 40)).unwrap();
        let x1 = p1.best().trajectory[1].clone();
        let x1: &'static [f64] = Box::leak(x1.into_boxed_slice());
        let p2 = planner.plan(&mk(x1, 39)).unwrap();
        assert_eq!(p2.candidates[0].label, "warm_start");
        // The warm start's plan is acceptable, so the straight line is not optimised again.
        assert_eq!(p2.candidates.len(), 1);
        // The shifted plan is (nearly) optimal already: fewer iterations than cold.
        assert!(p2.candidates[0].solve.inner_iterations <= p1.candidates[0].solve.inner_iterations);
        // ... except every `homotopy_every` plans.
        let every = planner.settings.homotopy_every;
        let mut labels = Vec::new();
        let mut x = p2.best().trajectory[1].clone();
        for k in 0..2 * every {
            let xs: &'static [f64] = Box::leak(x.clone().into_boxed_slice());
            let p = planner.plan(&mk(xs, 38 - k)).unwrap();
            labels.push(p.candidates.len());
            x = p.best().trajectory[1].clone();
        }
        // Plans 2..: the straight line comes back on the `every`-th plan after the last one.
        let with_straight: Vec<usize> = (0..labels.len()).filter(|&i| labels[i] == 2).collect();
        assert_eq!(with_straight, vec![every - 2, 2 * every - 2], "{labels:?}");
    }
}
