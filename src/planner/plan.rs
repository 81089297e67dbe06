//! The policy `π` of the closed loop: build the problem from the belief, optimise each
//! candidate initial guess, reject plans that enter an ellipse, pick the cheapest (with
//! hysteresis against switching class), and keep the solution as the next warm start.

use super::barrier::BarrierEllipse;
use super::candidate::{controls_along_path, select, Candidate, CandidateLabel, InitialPath};
use super::index::ObstacleIndex;
use super::obstacles::Obstacles;
use super::problem::{evaluate, terminal_from_last_rollout, BodyBall, Problem, Workspace};
use super::settings::{PlannerSettings, SolverSettings};
use super::solver::{solver_for, SolveReport, Solver, Start};
use super::status::PlanStatus;
use crate::model::{MotionModel, Sensor};
use crate::{Error, Result};
use nalgebra::DMatrix;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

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

impl<'a> PlanRequest<'a> {
    /// The planning problem of one candidate (the one constructor of [`Problem`]): this
    /// request's model, sensor, estimate, goal, body and obstacle frames (borrowed, shared by
    /// every candidate of a plan) with their spatial `index` if given (built from these frames
    /// and `settings.barrier`, [`ObstacleIndex::new`]; without one every segment's barrier sums
    /// over every ellipse), the weights and barrier constants of `settings`, and `S_1..S_K`
    /// propagated along the candidate's `nominal` controls (its initial guess; the paper's
    /// ensemble of deviations).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] on inconsistent sizes or non-finite numbers (or an index built for
    /// other frames), [`Error::GoalUnreachable`] when the goal is farther than `K·dt·v_max`.
    pub fn problem<'p>(
        &self,
        settings: &'p PlannerSettings,
        index: Option<&'p ObstacleIndex>,
        nominal: &[f64],
    ) -> Result<Problem<'p>>
    where
        'a: 'p,
    {
        let moments = Problem::propagate_moments(self.model, self.x_hat, self.s0, nominal, self.dt);
        let problem = Problem {
            model: self.model,
            sensor: self.sensor,
            dt: self.dt,
            horizon: self.horizon,
            x0: self.x_hat,
            goal: self.goal,
            info_weight: settings.info_weight,
            effort_weight: &settings.effort_weight,
            moments,
            balls: self.balls,
            obstacles: match index {
                Some(idx) => Obstacles::indexed(self.obstacles, idx),
                None => Obstacles::new(self.obstacles),
            },
            barrier: settings.barrier,
            clearance: settings.clearance.is_on().then_some(settings.clearance),
        };
        problem.validate()?;
        Ok(problem)
    }
}

/// The centres of the current ellipses (first frame), about which classes are compared.
fn centres(req: &PlanRequest) -> Vec<[f64; 2]> {
    req.obstacles
        .first()
        .and_then(|f| f.first())
        .map(|es| {
            es.iter()
                .map(|e| [e.ellipse.center[0], e.ellipse.center[1]])
                .collect()
        })
        .unwrap_or_default()
}

/// The homotopy class of a trajectory: its planar winding angles about `centres`.
fn trajectory_class(trajectory: &[Vec<f64>], centres: &[[f64; 2]]) -> Vec<f64> {
    let pts: Vec<[f64; 2]> = trajectory.iter().map(|x| [x[0], x[1]]).collect();
    super::homotopy::winding_angles(&pts, centres)
}

/// Why the explored path of `guess` need not be optimised, if it need not: the path is a
/// homotopy class from the explorer (it has a signature), the warm start (optimised first)
/// converged to an acceptable plan of class `warm_class`, and the path is in that class
/// (winding angles about `centres`, as [`select`] compares them). Optimised from the path it
/// would most likely reach the same local optimum, at the price of a solve from a cold start;
/// the exploration is for the other classes. A path without a signature (the mode-aware
/// variant's waypoints through a landmark, a caller's own path) is there for more than its
/// class and is always optimised.
fn redundant(
    guess: &InitialGuess,
    warm_class: Option<&[f64]>,
    centres: &[[f64; 2]],
) -> Option<String> {
    guess.signature.as_ref()?;
    let (path, warm) = (guess.path.as_ref()?, warm_class?);
    let tol = super::homotopy::DEFAULT_SIGNATURE_TOLERANCE;
    super::homotopy::same_class(&super::homotopy::winding_angles(path, centres), warm, tol).then(
        || {
            format!(
                "candidate {}: not optimised, its path is in the class of the warm start's converged plan",
                guess.label
            )
        },
    )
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
    /// Candidates ruled out by a numerical failure of their solve, or not optimised because
    /// the time budget was spent, with the reason.
    pub failures: Vec<String>,
    /// The plan's time budget (ms): from its start to its deadline; `None` without one.
    pub time_budget_ms: Option<f64>,
    /// How far past its deadline the plan returned (ms; 0 when on time or without a deadline).
    /// The planner stops solving ahead of the deadline by a reserve for the work after a
    /// solve, so a positive value is scheduling jitter or a reserve estimate that was short.
    pub budget_overrun_ms: f64,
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

/// One candidate's initial guess, before it is optimised.
struct InitialGuess {
    label: CandidateLabel,
    signature: Option<Vec<f64>>,
    /// The planar path it follows (an explored class), if any.
    path: Option<Vec<[f64; 2]>>,
    start: Start,
}

/// The previous plan, kept as the next warm start.
#[derive(Clone)]
struct PreviousPlan {
    controls: Vec<f64>,
    /// The plan's states `x_0 … x_K`, flat (for [`track_previous`]).
    states: Vec<f64>,
    multipliers: Vec<f64>,
    signature: Option<Vec<f64>>,
    /// Shift the controls by one step before use (a plan of the previous step); `false`
    /// for a guess of this step's own ([`Planner::seed`]).
    shift: bool,
}

/// A planner's warm start, saved by [`Planner::checkpoint`].
#[derive(Clone)]
pub struct Checkpoint {
    warm: Option<PreviousPlan>,
    since_straight: usize,
}

impl std::fmt::Debug for Checkpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Checkpoint")
            .field("warm_start", &self.warm.is_some())
            .finish_non_exhaustive()
    }
}

/// The candidates optimised so far in one plan.
#[derive(Default)]
struct Optimised {
    candidates: Vec<Candidate>,
    moments: Vec<Vec<DMatrix<f64>>>,
    failures: Vec<String>,
    last_error: Option<Error>,
    /// Whether the time budget cut a solve short or left a candidate out.
    out_of_time: bool,
}

/// Reserve kept between a solve's deadline and the plan's for the work after each solve
/// (polish, evaluation, dense check), at least this fraction of the budget.
const RESERVE_FRACTION: f64 = 0.05;

/// The planner: settings, reusable workspace and solver, and the warm start.
pub struct Planner {
    /// Settings.
    pub settings: PlannerSettings,
    /// One solver with its memory per thread that optimises candidates (the first is the
    /// calling thread's).
    lanes: Vec<Lane>,
    warm: Option<PreviousPlan>,
    /// Plans since the straight line was last optimised next to a warm start.
    since_straight: usize,
    /// Recent time of the work after a solve (the deadline reserve).
    finish_time: Duration,
}

/// A solver and its memory: what one thread needs to optimise candidates.
#[derive(Default)]
struct Lane {
    ws: Option<Workspace>,
    /// The solver and the settings it was built with (rebuilt when `settings.solver` changes).
    solver: Option<(SolverSettings, Box<dyn Solver + Send + Sync>)>,
}

/// What became of one candidate of a plan.
enum Outcome {
    /// Optimised (and evaluated along its solution), with the time of the work after its
    /// solve.
    Solved {
        candidate: Box<Candidate>,
        moments: Vec<DMatrix<f64>>,
        finish: Duration,
    },
    /// Ruled out by a numerical failure of its solve (the message names the candidate), and
    /// whether the solve had been cut by the deadline.
    Failed {
        message: String,
        error: Error,
        out_of_time: bool,
    },
    /// Not optimised, for the reason given (redundant, or the time budget was spent).
    Skipped { message: String, out_of_time: bool },
}

impl Lane {
    /// Optimises one candidate from `guess` and evaluates it along its solution (or, on a
    /// numerical failure of its solve, says so).
    ///
    /// # Errors
    /// Invalid problems and errors other than numerical failures of the solve.
    fn optimise(
        &mut self,
        settings: &PlannerSettings,
        req: &PlanRequest,
        index: Option<&ObstacleIndex>,
        guess: &InitialGuess,
        deadline: Option<Instant>,
    ) -> Result<Outcome> {
        let (nx, nu) = (req.model.state_dim(), req.model.control_dim());
        let label = guess.label;
        let mut start = guess.start.clone();
        // S_t along this candidate's nominal (its initial guess).
        let problem = req.problem(settings, index, &start.controls)?;
        let ws = Workspace::reuse(&mut self.ws, &problem);
        let initial_cost = evaluate(&problem, &start.controls, ws, None);
        let initial_trajectory = rows(&ws.xs, nx);
        let initial_controls = rows(&start.controls, nu);
        if !self
            .solver
            .as_ref()
            .is_some_and(|(s, _)| *s == settings.solver)
        {
            self.solver = Some((settings.solver, solver_for(&settings.solver)));
        }
        let Some((_, solver)) = self.solver.as_mut() else {
            return Err(Error::Solver("solver allocation".into()));
        };
        // A numerical failure of one candidate (e.g. a non-finite barrier gradient where a
        // rollout meets an axis point) rules that candidate out, not the plan.
        let report = match solver.solve(&problem, &mut start, deadline) {
            Ok(r) => r,
            Err(e @ (Error::NonFinite { .. } | Error::Solver(_))) => {
                return Ok(Outcome::Failed {
                    message: format!("candidate {label}: {e}"),
                    error: e,
                    out_of_time: false,
                })
            }
            Err(e) => return Err(e),
        };
        let solved = Instant::now();
        let u = &start.controls;
        let cost = evaluate(&problem, u, ws, None);
        if !cost.total.is_finite() {
            let e = Error::NonFinite {
                quantity: format!("planned cost of candidate {label}"),
                step: 0,
                value: cost.total,
            };
            return Ok(Outcome::Failed {
                message: e.to_string(),
                error: e,
                out_of_time: report.status == PlanStatus::TimeLimit,
            });
        }
        let trajectory = rows(&ws.xs, nx);
        let enters = problem.trajectory_enters_obstacle(&ws.xs);
        let candidate = Candidate {
            label,
            signature: guess.signature.clone(),
            initial_controls,
            initial_trajectory,
            initial_cost,
            controls: rows(u, nu),
            trajectory,
            cost,
            solve: report,
            enters_obstacle: enters,
        };
        Ok(Outcome::Solved {
            candidate: Box::new(candidate),
            moments: problem.moments,
            finish: solved.elapsed(),
        })
    }
}

/// The shifted warm start `u` (its first `avail` controls the previous plan's from step
/// `skip` on) repaired when, rolled out from this step's estimate, it enters an obstacle
/// that the previous plan's own states `states` cleared: the estimate moved off that plan
/// (a point estimate of a wide belief jumps by a tenth of a metre from one step to the
/// next), and the same controls carry the offset — and, with a heading, its rotation —
/// along the whole horizon, into a wall the plan passed close by. The repair tracks the
/// previous plan instead: each control moves the state towards the previous plan's state
/// at that step in one step ([`MotionModel::control_toward`], then saturated), for the
/// first `avail` steps. It replaces `u` only if its own rollout is collision-free; the
/// solve then starts collision-free, with the homotopy guard on (`docs/solver.md`),
/// instead of from inside an ellipse. Nothing changes when the shifted controls are clear.
fn track_previous(req: &PlanRequest, states: &[f64], skip: usize, avail: usize, u: &mut [f64]) {
    let model = req.model;
    let (nx, nu, k) = (model.state_dim(), model.control_dim(), req.horizon);
    if req.obstacles.is_empty()
        || avail == 0
        || req.x_hat.len() != nx
        || states.len() < (avail + skip + 1) * nx
    {
        return;
    }
    let obstacles = Obstacles::new(req.obstacles);
    let mut xs = vec![0.0; (k + 1) * nx];
    let roll = |u: &[f64], xs: &mut [f64]| {
        xs[..nx].copy_from_slice(req.x_hat);
        for t in 0..k {
            let (head, tail) = xs.split_at_mut((t + 1) * nx);
            model.step(
                &head[t * nx..],
                &u[t * nu..(t + 1) * nu],
                req.dt,
                &mut tail[..nx],
            );
        }
    };
    roll(u, &mut xs);
    if !obstacles.trajectory_enters(model, &xs, req.balls) {
        return;
    }
    // The previous plan's states from this step on, `x̄_{skip} … x̄_{skip + avail}`.
    let previous = &states[skip * nx..(skip + avail + 1) * nx];
    if obstacles.trajectory_enters(model, previous, req.balls) {
        return;
    }
    let sat = model.saturation();
    let mut tracked = u.to_vec();
    xs[..nx].copy_from_slice(req.x_hat);
    for t in 0..k {
        let (head, tail) = xs.split_at_mut((t + 1) * nx);
        let x = &head[t * nx..];
        let ut = &mut tracked[t * nu..(t + 1) * nu];
        if t < avail {
            model.control_toward(x, &previous[(t + 1) * nx..(t + 2) * nx], req.dt, ut);
            sat.project(ut);
        }
        model.step(x, ut, req.dt, &mut tail[..nx]);
    }
    if tracked.iter().all(|v| v.is_finite()) && !obstacles.trajectory_enters(model, &xs, req.balls)
    {
        u.copy_from_slice(&tracked);
    }
}

fn rows(flat: &[f64], width: usize) -> Vec<Vec<f64>> {
    flat.chunks(width).map(|c| c.to_vec()).collect()
}

impl Planner {
    /// A planner with these settings and no warm start.
    pub fn new(settings: PlannerSettings) -> Self {
        Self {
            settings,
            lanes: vec![Lane::default()],
            warm: None,
            since_straight: 0,
            finish_time: Duration::ZERO,
        }
    }

    /// Whether the next plan starts from a warm start (the previous plan).
    pub fn has_warm_start(&self) -> bool {
        self.warm.is_some()
    }

    /// Forgets the warm start (e.g. after the robot was kidnapped).
    pub fn reset(&mut self) {
        self.warm = None;
        self.since_straight = 0;
    }

    /// The warm start as it is now, to be put back by [`Self::restore`]: the closed loop
    /// plans a step again with a smaller belief margin, from the same warm start.
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            warm: self.warm.clone(),
            since_straight: self.since_straight,
        }
    }

    /// Puts back the warm start of a [`Self::checkpoint`].
    pub fn restore(&mut self, checkpoint: Checkpoint) {
        self.warm = checkpoint.warm;
        self.since_straight = checkpoint.since_straight;
    }

    /// Makes `candidate` — an optimised candidate of a plan of *this* step — the next plan's
    /// warm start, its controls as they are (not shifted by a step). The closed loop plans a
    /// step again with a smaller belief margin from the last iterate of a margin that
    /// failed, where that iterate already clears the smaller margin's ellipses.
    pub fn seed(&mut self, candidate: &Candidate) {
        self.warm = Some(PreviousPlan {
            controls: candidate.controls.concat(),
            states: candidate.trajectory.concat(),
            multipliers: candidate.solve.multipliers.clone(),
            signature: candidate.signature.clone(),
            shift: false,
        });
    }

    /// Plans from `req`: optimises the warm start (the previous plan shifted by one step) if
    /// there is one, and every initial path (or the straight line — next to a warm start only
    /// when the warm start's plan is not acceptable or every `homotopy_every` plans), and
    /// picks the cheapest
    /// collision-free plan that reaches the goal. A candidate of a different homotopy class
    /// than the warm start wins only if its cost is below `hysteresis ×` the warm start's.
    ///
    /// With `settings.time_budget_ms` the plan is anytime ([`Self::plan_until`], the deadline
    /// counted from this call).
    ///
    /// # Errors
    /// [`Error::GoalUnreachable`] if the goal is farther than `K·dt·v_max`;
    /// [`Error::InvalidInput`] on inconsistent inputs; solver failures.
    pub fn plan(&mut self, req: &PlanRequest) -> Result<Plan> {
        let start = Instant::now();
        let deadline = self
            .settings
            .time_budget_ms
            .map(|ms| start + Duration::from_secs_f64(ms.max(0.0) / 1e3));
        self.plan_until(req, deadline)
    }

    /// [`Self::plan`] with an explicit wall-clock `deadline` (e.g. counted from the start of
    /// the control period, before estimation and homotopy exploration), `None` for none.
    ///
    /// Anytime: the candidates are optimised in order (the warm start first) and each solve
    /// stops at the deadline minus a reserve for the work after it (the recent time of such
    /// work, between 5 % and 50 % of the budget) with its last accepted iterate, which is then polished
    /// and checked like any other; candidates not started in time are left out (listed in
    /// `failures`). A plan is never returned unchecked: when no candidate is acceptable and
    /// time ran out, the previous plan shifted by one step is returned if it is still
    /// collision-free ([`PlanStatus::WarmStartTail`]), else the usual
    /// [`PlanStatus::NoCollisionFreePlan`] / [`PlanStatus::GoalNotReached`]. The first
    /// candidate always runs (with an expired deadline its solve stops at once).
    ///
    /// # Errors
    /// As [`Self::plan`].
    pub fn plan_until(&mut self, req: &PlanRequest, deadline: Option<Instant>) -> Result<Plan> {
        let start = Instant::now();
        let (guesses, conditional_straight) = self.initial_guesses(req);
        // Explored paths are the second opinion the straight line would give (the straight
        // line's class among them when it is free): its schedule starts again from here.
        if !req.paths.is_empty() {
            self.since_straight = 0;
        }
        let tail = guesses
            .first()
            .filter(|g| g.label == CandidateLabel::WarmStart)
            .map(|g| g.start.clone());
        // One spatial index per plan, shared by every candidate.
        let index = (!req.obstacles.is_empty())
            .then(|| ObstacleIndex::new(req.obstacles, &self.settings.barrier));
        let reserve = deadline.map(|d| {
            let budget = d.saturating_duration_since(start);
            self.finish_time
                .max(budget.mul_f64(RESERVE_FRACTION))
                .min(budget / 2)
        });
        let solve_deadline = deadline
            .zip(reserve)
            .map(|(d, r)| d.checked_sub(r).unwrap_or(d));
        let mut done = Optimised::default();
        // Classes are compared about the current ellipses' centres; the warm start's class
        // once its plan converged to an acceptable one (see [`redundant`]).
        let centres = centres(req);
        let mut guesses = guesses.into_iter().peekable();
        // The warm start first, alone: its plan decides which other guesses are worth a solve.
        let mut warm_class: Option<Vec<f64>> = None;
        if let Some(guess) = guesses.next_if(|g| g.label == CandidateLabel::WarmStart) {
            let outcome = self.lanes[0].optimise(
                &self.settings,
                req,
                index.as_ref(),
                &guess,
                solve_deadline,
            )?;
            self.record(&mut done, outcome);
            if !req.paths.is_empty() {
                let tol = self.settings.goal_tolerance;
                warm_class = done
                    .candidates
                    .last()
                    .filter(|c| {
                        c.label == CandidateLabel::WarmStart
                            && c.solve.status == PlanStatus::Converged
                            && !c.enters_obstacle
                            && c.solve.terminal_residual <= tol
                    })
                    .map(|c| trajectory_class(&c.trajectory, &centres));
            }
        }
        let mut rest = Vec::new();
        for guess in guesses {
            if conditional_straight && guess.label == CandidateLabel::Straight {
                let s = &self.settings;
                let acceptable = done.candidates.iter().any(|c: &Candidate| {
                    !c.enters_obstacle && c.solve.terminal_residual <= s.goal_tolerance
                });
                if acceptable && self.since_straight + 1 < s.homotopy_every.max(1) {
                    self.since_straight += 1;
                    continue;
                }
                self.since_straight = 0;
            }
            rest.push(match redundant(&guess, warm_class.as_deref(), &centres) {
                Some(why) => Err(why),
                None => Ok(guess),
            });
        }
        let started = !done.candidates.is_empty() || !done.failures.is_empty();
        for outcome in self.optimise_all(req, index.as_ref(), &rest, solve_deadline, started)? {
            self.record(&mut done, outcome);
        }
        let (chosen, status) = match self.choose(&centres, &done.candidates) {
            Some((c, s)) if s.is_usable() || !done.out_of_time => (c, s),
            fallback => match tail
                .filter(|_| done.out_of_time)
                .and_then(|t| self.tail(req, index.as_ref(), t, &mut done))
            {
                Some(c) => (c, PlanStatus::WarmStartTail),
                None => match fallback {
                    Some(cs) => cs,
                    None => {
                        return Err(done
                            .last_error
                            .unwrap_or_else(|| Error::Solver("no candidate to optimise".into())))
                    }
                },
            },
        };
        let win = &done.candidates[chosen];
        self.warm = Some(PreviousPlan {
            controls: win.controls.concat(),
            states: win.trajectory.concat(),
            multipliers: win.solve.multipliers.clone(),
            signature: win.signature.clone(),
            shift: true,
        });
        let finished = Instant::now();
        Ok(Plan {
            status,
            chosen,
            moments: done.moments.swap_remove(chosen),
            candidates: done.candidates,
            plan_time_ms: (finished - start).as_secs_f64() * 1e3,
            failures: done.failures,
            time_budget_ms: deadline
                .map(|d| d.saturating_duration_since(start).as_secs_f64() * 1e3),
            budget_overrun_ms: deadline.map_or(0.0, |d| {
                finished.saturating_duration_since(d).as_secs_f64() * 1e3
            }),
        })
    }

    /// The previous plan shifted by one step, as a candidate, if it is collision-free against
    /// the current ellipses (its index in `done`); `None` otherwise.
    fn tail(
        &mut self,
        req: &PlanRequest,
        index: Option<&ObstacleIndex>,
        start: Start,
        done: &mut Optimised,
    ) -> Option<usize> {
        let (nx, nu) = (req.model.state_dim(), req.model.control_dim());
        let problem = req.problem(&self.settings, index, &start.controls).ok()?;
        let ws = Workspace::reuse(&mut self.lanes[0].ws, &problem);
        let cost = evaluate(&problem, &start.controls, ws, None);
        if !cost.total.is_finite() || problem.trajectory_enters_obstacle(&ws.xs) {
            return None;
        }
        let trajectory = rows(&ws.xs, nx);
        let mut resid = vec![0.0; req.goal.len()];
        terminal_from_last_rollout(&problem, ws, &mut resid);
        let sat = req.model.saturation();
        let controls = rows(&start.controls, nu);
        let report = SolveReport {
            status: PlanStatus::WarmStartTail,
            method: self.settings.solver.method,
            newton_iterations_before_fallback: 0,
            outer_iterations: 0,
            inner_iterations: 0,
            evaluations: 1,
            solve_time_ms: 0.0,
            multipliers: start.multipliers,
            terminal_residual: resid.iter().map(|v| v * v).sum::<f64>().sqrt(),
            max_saturation_violation: controls
                .iter()
                .map(|c| sat.violation(c))
                .fold(0.0, f64::max),
        };
        done.candidates.push(Candidate {
            label: CandidateLabel::WarmStartTail,
            signature: None,
            initial_controls: controls.clone(),
            initial_trajectory: trajectory.clone(),
            initial_cost: cost,
            controls,
            trajectory,
            cost,
            solve: report,
            enters_obstacle: false,
        });
        done.moments.push(problem.moments);
        Some(done.candidates.len() - 1)
    }

    /// The initial guesses of a plan: the warm start (shifted previous plan) if there is one,
    /// then one per initial path, or the straight line. The flag says whether the straight
    /// line is conditional (a second opinion next to a warm start, see [`Self::plan`]).
    fn initial_guesses(&mut self, req: &PlanRequest) -> (Vec<InitialGuess>, bool) {
        let model = req.model;
        let (nu, k, n1) = (model.control_dim(), req.horizon, req.goal.len());
        let mut guesses = Vec::new();
        if let Some(w) = self.warm.take() {
            let mut u = vec![0.0; k * nu];
            // Shift by one step (a plan of the previous step); the tail is filled with zeros
            // (slow down toward the goal).
            let skip = usize::from(w.shift);
            let avail = (w.controls.len() / nu).saturating_sub(skip).min(k);
            u[..avail * nu].copy_from_slice(&w.controls[skip * nu..(avail + skip) * nu]);
            track_previous(req, &w.states, skip, avail, &mut u);
            let multipliers = if w.multipliers.len() == n1 {
                w.multipliers
            } else {
                vec![0.0; n1]
            };
            guesses.push(InitialGuess {
                label: CandidateLabel::WarmStart,
                signature: w.signature,
                path: None,
                start: Start {
                    controls: u,
                    multipliers,
                },
            });
        }
        let straight = [[req.x_hat[0], req.x_hat[1]], [req.goal[0], req.goal[1]]];
        // With a warm start and no initial paths, the straight line is a second opinion: it is
        // optimised only when the warm start's plan is not acceptable, or every
        // `homotopy_every` plans (so a better class reachable by the straight line is found).
        let conditional_straight = !guesses.is_empty() && req.paths.is_empty();
        if req.paths.is_empty() {
            let u = controls_along_path(model, req.x_hat, req.goal, &straight, k, req.dt);
            guesses.push(InitialGuess {
                label: CandidateLabel::Straight,
                signature: None,
                path: None,
                start: Start::cold(u, n1),
            });
        } else {
            for (i, p) in req.paths.iter().enumerate() {
                let u = controls_along_path(model, req.x_hat, req.goal, &p.points, k, req.dt);
                guesses.push(InitialGuess {
                    label: CandidateLabel::Class(i),
                    signature: p.signature.clone(),
                    path: Some(p.points.clone()),
                    start: Start::cold(u, n1),
                });
            }
        }
        (guesses, conditional_straight)
    }

    /// Optimises the guesses after the warm start (`Err`: a guess ruled out before, with the
    /// reason), on up to [`PlannerSettings::threads`] threads, and returns their outcomes in
    /// the guesses' order: the plan is the same whichever thread finishes first, and the same
    /// as on one thread (each solve depends only on its guess). A guess is left out when the
    /// solves' `deadline` has passed before it starts, unless it is the plan's first
    /// (`started`: something was optimised or ruled out before these).
    ///
    /// # Errors
    /// The first error in the guesses' order that is not a numerical failure of a solve.
    fn optimise_all(
        &mut self,
        req: &PlanRequest,
        index: Option<&ObstacleIndex>,
        guesses: &[std::result::Result<InitialGuess, String>],
        deadline: Option<Instant>,
        started: bool,
    ) -> Result<Vec<Outcome>> {
        let solves = guesses.iter().filter(|g| g.is_ok()).count();
        let threads = if solves > 1 {
            self.settings.thread_count().min(solves)
        } else {
            1
        };
        if self.lanes.len() < threads {
            self.lanes.resize_with(threads, Lane::default);
        }
        let next = AtomicUsize::new(0);
        let settings = &self.settings;
        // One worker: takes the next guess until none is left (or its solve errs).
        let work = |lane: &mut Lane| {
            let mut out = Vec::new();
            loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(item) = guesses.get(i) else { break };
                let outcome = match item {
                    Err(why) => Ok(Outcome::Skipped {
                        message: why.clone(),
                        out_of_time: false,
                    }),
                    Ok(guess)
                        if (started || i > 0) && deadline.is_some_and(|d| Instant::now() >= d) =>
                    {
                        Ok(Outcome::Skipped {
                            message: format!(
                                "candidate {}: not optimised, the time budget was spent",
                                guess.label
                            ),
                            out_of_time: true,
                        })
                    }
                    Ok(guess) => lane.optimise(settings, req, index, guess, deadline),
                };
                let failed = outcome.is_err();
                out.push((i, outcome));
                if failed {
                    break;
                }
            }
            out
        };
        let mut results = match self.lanes.split_first_mut() {
            Some((first, others)) if threads > 1 => std::thread::scope(|scope| {
                let work = &work;
                let handles: Vec<_> = others[..threads - 1]
                    .iter_mut()
                    .map(|lane| scope.spawn(move || work(lane)))
                    .collect();
                let mut all = work(first);
                for handle in handles {
                    match handle.join() {
                        Ok(out) => all.extend(out),
                        Err(panic) => std::panic::resume_unwind(panic),
                    }
                }
                all
            }),
            Some((first, _)) => work(first),
            None => Vec::new(),
        };
        results.sort_by_key(|(i, _)| *i);
        // Up to the first error, as a plan on one thread would have stopped there.
        results.into_iter().map(|(_, outcome)| outcome).collect()
    }

    /// Records one candidate's outcome in `done`; a solved candidate's finishing time feeds
    /// the deadline reserve (halved each candidate, so one slow pass, e.g. preempted, does
    /// not shorten every later solve).
    fn record(&mut self, done: &mut Optimised, outcome: Outcome) {
        match outcome {
            Outcome::Solved {
                candidate,
                moments,
                finish,
            } => {
                done.out_of_time |= candidate.solve.status == PlanStatus::TimeLimit;
                done.candidates.push(*candidate);
                done.moments.push(moments);
                self.finish_time = finish.max(self.finish_time / 2);
            }
            Outcome::Failed {
                message,
                error,
                out_of_time,
            } => {
                done.out_of_time |= out_of_time;
                done.failures.push(message);
                done.last_error = Some(error);
            }
            Outcome::Skipped {
                message,
                out_of_time,
            } => {
                done.out_of_time |= out_of_time;
                done.failures.push(message);
            }
        }
    }

    /// The winner and the plan's status: by the class of each optimised trajectory about the
    /// obstacle centres, [`select`]; when no candidate is acceptable, the cheapest anyway with
    /// a status that says it must not be used blindly. `None` without candidates.
    fn choose(
        &self,
        centres: &[[f64; 2]],
        candidates: &[Candidate],
    ) -> Option<(usize, PlanStatus)> {
        if candidates.is_empty() {
            return None;
        }
        let s = &self.settings;
        let classes: Vec<Vec<f64>> = candidates
            .iter()
            .map(|c| trajectory_class(&c.trajectory, centres))
            .collect();
        Some(
            match select(candidates, &classes, s.hysteresis, s.goal_tolerance) {
                Some(b) => (b, candidates[b].solve.status),
                None => {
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
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{
        Holonomic2d, InfoAggregation, Landmark, Mecanum, MecanumGeometry, NoiseGrowth, RangeBearing,
    };

    /// The point robot of these tests: 1 m/s, σ_w = 0.01.
    fn point_robot() -> Holonomic2d {
        Holonomic2d {
            process_noise: [0.01; 2],
            u_max: 1.0,
        }
    }

    /// A point body: one ball of radius 0 at the position.
    const POINT_BODY: [BodyBall; 1] = [BodyBall {
        offset: 0.0,
        radius: 0.0,
    }];

    /// The set-up several tests share: the point robot, the landmark sensor, `S_0 = 0.02 I`
    /// and a point body, planning to (2, 2) at `dt = 0.1` s.
    struct ToGoal {
        model: Holonomic2d,
        sens: RangeBearing,
        s0: DMatrix<f64>,
        balls: [BodyBall; 1],
    }

    impl ToGoal {
        fn new() -> Self {
            Self {
                model: point_robot(),
                sens: sensor(None),
                s0: DMatrix::identity(2, 2) * 0.02,
                balls: POINT_BODY,
            }
        }

        /// A request from `x_hat` with horizon `k` among `obstacles`, from `paths`.
        fn request<'a>(
            &'a self,
            x_hat: &'a [f64],
            k: usize,
            obstacles: &'a [Vec<Vec<BarrierEllipse>>],
            paths: &'a [InitialPath],
        ) -> PlanRequest<'a> {
            PlanRequest {
                model: &self.model,
                sensor: &self.sens,
                dt: 0.1,
                horizon: k,
                x_hat,
                s0: &self.s0,
                goal: &[2.0, 2.0],
                balls: &self.balls,
                obstacles,
                paths,
            }
        }
    }

    /// One range-bearing landmark at (1, 0.5), light-dark noise σ0 = 0.01, κ = 0.05.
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
        let model = Fragile(point_robot());
        let sens = sensor(None);
        let s0 = DMatrix::from_row_slice(2, 2, &[0.05, 0.0, 0.0, 0.05]);
        let balls = POINT_BODY;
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
        assert_eq!(plan.candidates[0].label, CandidateLabel::Class(1));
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
        let model = point_robot();
        let sens = sensor(None);
        let s0 = DMatrix::from_row_slice(2, 2, &[0.05, 0.0, 0.0, 0.05]);
        let mut with_info = PlannerSettings::new(2);
        with_info.info_weight = 1.0;
        let mut no_info = with_info.clone();
        no_info.info_weight = 0.0;
        let balls = POINT_BODY;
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
        let model = point_robot();
        let sens = sensor(None);
        let s0 = DMatrix::identity(2, 2) * 0.01;
        let balls = POINT_BODY;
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

    /// A spent budget: the first candidate still runs (its solve stops at once and the
    /// polished guess is checked like any plan), the others are left out and listed, and the
    /// plan says time ran out and by how much it overran.
    #[test]
    fn an_expired_budget_gives_a_checked_plan_and_skips_the_rest() {
        let fx = ToGoal::new();
        let paths = [
            InitialPath {
                points: vec![[0.0, 0.0], [1.0, 1.8], [2.0, 2.0]],
                signature: None,
            },
            InitialPath {
                points: vec![[0.0, 0.0], [1.8, 0.4], [2.0, 2.0]],
                signature: None,
            },
        ];
        let req = fx.request(&[0.0, 0.0], 40, &[], &paths);
        let mut settings = PlannerSettings::new(2);
        settings.time_budget_ms = Some(1e-6);
        let plan = Planner::new(settings).plan(&req).unwrap();
        assert_eq!(plan.candidates.len(), 1);
        assert_eq!(plan.candidates[0].solve.inner_iterations, 0);
        assert_eq!(plan.status, PlanStatus::TimeLimit);
        assert!(plan.best().solve.terminal_residual <= 1e-6);
        assert_eq!(plan.failures.len(), 1, "{:?}", plan.failures);
        assert!(plan.failures[0].contains("class_1: not optimised"));
        assert!(plan.time_budget_ms.is_some_and(|b| b < 1e-3));
        assert!(plan.budget_overrun_ms > 0.0);
        // Without a budget the same request converges and reports none.
        let plan = Planner::new(PlannerSettings::new(2)).plan(&req).unwrap();
        assert_eq!(plan.status, PlanStatus::Converged);
        assert_eq!((plan.time_budget_ms, plan.budget_overrun_ms), (None, 0.0));
    }

    /// When time runs out and no candidate is acceptable, the previous plan shifted by one
    /// step is returned, checked, with its own label and status; it is not used when time did
    /// not run out.
    #[test]
    fn out_of_time_without_an_acceptable_candidate_returns_the_warm_start_tail() {
        let fx = ToGoal::new();
        let mk = |x: &'static [f64], k| fx.request(x, k, &[], &[]);
        let mut planner = Planner::new(PlannerSettings::new(2));
        let first = planner.plan(&mk(&[0.0, 0.0], 40)).unwrap();
        let x1: &'static [f64] = Box::leak(first.best().trajectory[1].clone().into_boxed_slice());
        // No candidate can meet a zero goal tolerance exactly: without a budget that is
        // goal_not_reached, with a spent one the tail.
        let mut strict = planner.settings.clone();
        strict.goal_tolerance = 0.0;
        let mut no_budget = Planner::new(strict.clone());
        no_budget.plan(&mk(&[0.0, 0.0], 40)).unwrap();
        let p = no_budget.plan(&mk(x1, 39)).unwrap();
        assert_eq!(p.status, PlanStatus::GoalNotReached);
        strict.time_budget_ms = Some(1e-6);
        planner.settings = strict;
        let p = planner.plan(&mk(x1, 39)).unwrap();
        assert_eq!(p.status, PlanStatus::WarmStartTail);
        assert_eq!(p.best().label, CandidateLabel::WarmStartTail);
        let shifted: Vec<Vec<f64>> = first.best().controls[1..].to_vec();
        assert_eq!(p.best().controls, shifted);
        assert!(!p.best().enters_obstacle);
        assert_eq!(p.first_control(), &first.best().controls[1][..]);
    }

    /// A warm start shifted to an estimate that jumped 0.2 m towards a disc: the previous
    /// plan's controls carry the jump along the whole horizon into the disc, which the
    /// previous plan's own states passed 0.05 m below. The repair tracks the previous
    /// states instead (back onto them within the speed bound, 0.1 m per step): clear of the
    /// disc, ending where the previous plan ended. Without the jump, or when the previous
    /// plan itself entered the disc, the controls stay as shifted.
    #[test]
    fn a_warm_start_carried_into_an_obstacle_by_a_jump_of_the_estimate_tracks_the_previous_plan() {
        use crate::geometry::Ellipse;
        use nalgebra::{Matrix2, Vector2};
        let fx = ToGoal::new();
        let disc = Ellipse::new(Vector2::new(1.0, 0.35), Matrix2::identity() / 0.09);
        let obstacles = [vec![vec![BarrierEllipse::new(disc, 10)]]];
        let k = 19;
        // The previous plan: 20 steps of 0.09 m along y = 0 from the origin; this step's
        // warm start is its controls from step 1 on.
        let states: Vec<f64> = (0..=20).flat_map(|t| [0.09 * t as f64, 0.0]).collect();
        let shifted: Vec<f64> = (0..k).flat_map(|_| [0.9, 0.0]).collect();
        let rollout = |x0: &[f64], u: &[f64]| {
            let mut xs = x0.to_vec();
            for t in 0..k {
                let mut next = [0.0; 2];
                fx.model
                    .step(&xs[2 * t..2 * t + 2], &u[2 * t..2 * t + 2], 0.1, &mut next);
                xs.extend(next);
            }
            xs
        };
        let check = Obstacles::new(&obstacles);
        let jumped = [0.09, 0.2];
        let req = fx.request(&jumped, k, &obstacles, &[]);
        assert!(check.trajectory_enters(&fx.model, &rollout(&jumped, &shifted), &fx.balls));
        let mut u = shifted.clone();
        track_previous(&req, &states, 1, k, &mut u);
        assert_ne!(u, shifted);
        let xs = rollout(&jumped, &u);
        assert!(!check.trajectory_enters(&fx.model, &xs, &fx.balls));
        assert!(
            u.chunks(2).all(|c| c[0].hypot(c[1]) <= 1.0 + 1e-12),
            "{u:?}"
        );
        let end = &xs[2 * k..];
        assert!(
            (end[0] - 1.8).abs() < 1e-9 && end[1].abs() < 1e-9,
            "{end:?}"
        );
        // On the previous plan: nothing to repair.
        let on = [0.09, 0.0];
        let mut same = shifted.clone();
        track_previous(
            &fx.request(&on, k, &obstacles, &[]),
            &states,
            1,
            k,
            &mut same,
        );
        assert_eq!(same, shifted);
        // A previous plan that entered the disc itself is not tracked.
        let through: Vec<f64> = (0..=20).flat_map(|t| [0.09 * t as f64, 0.2]).collect();
        let mut kept = shifted.clone();
        track_previous(&req, &through, 1, k, &mut kept);
        assert_eq!(kept, shifted);
    }

    /// On an exploration step the explored path in the class of the warm start's converged
    /// plan is not optimised again (its solve from a cold start would reach the same local
    /// optimum); the other class is. When the warm start did not converge, every path is.
    #[test]
    fn an_explored_path_in_the_warm_starts_class_is_not_optimised_again() {
        use crate::geometry::Ellipse;
        use nalgebra::{Matrix2, Vector2};
        let fx = ToGoal::new();
        // A disc of radius 0.3 m on the straight line from (0, 0) to (2, 2).
        let disc = Ellipse::new(Vector2::new(1.0, 1.0), Matrix2::identity() / 0.09);
        let obstacles = [vec![vec![BarrierEllipse::new(disc, 10)]]];
        let centre = [[1.0, 1.0]];
        let explored = |points: Vec<[f64; 2]>| InitialPath {
            signature: Some(crate::planner::homotopy::winding_angles(&points, &centre)),
            points,
        };
        let paths_from = |x: [f64; 2]| {
            [
                explored(vec![x, [0.4, 1.6], [2.0, 2.0]]),
                explored(vec![x, [1.6, 0.4], [2.0, 2.0]]),
            ]
        };
        let req = |x: &'static [f64], k, paths: &'static [InitialPath]| {
            fx.request(x, k, &obstacles, paths)
        };
        let leak_paths =
            |x: &[f64]| -> &'static [InitialPath] { Box::leak(Box::new(paths_from([x[0], x[1]]))) };
        let mut planner = Planner::new(PlannerSettings::new(2));
        let p1 = planner
            .plan(&req(&[0.0, 0.0], 40, leak_paths(&[0.0, 0.0])))
            .unwrap();
        assert_eq!(p1.status, PlanStatus::Converged);
        assert_eq!(p1.candidates.len(), 2, "no warm start yet: both classes");
        let won = p1.best().label;
        let x1: &'static [f64] = Box::leak(p1.best().trajectory[1].clone().into_boxed_slice());
        let checkpoint = planner.checkpoint();
        let p2 = planner.plan(&req(x1, 39, leak_paths(x1))).unwrap();
        let labels: Vec<CandidateLabel> = p2.candidates.iter().map(|c| c.label).collect();
        let other = if won == CandidateLabel::Class(0) {
            CandidateLabel::Class(1)
        } else {
            CandidateLabel::Class(0)
        };
        assert_eq!(labels, vec![CandidateLabel::WarmStart, other]);
        assert_eq!(p2.failures.len(), 1, "{:?}", p2.failures);
        assert!(
            p2.failures[0].starts_with(&format!(
                "candidate {won}: not optimised, its path is in the class"
            )),
            "{:?}",
            p2.failures
        );
        assert_eq!(p2.best().label, CandidateLabel::WarmStart);
        // A warm start stopped short of convergence is no reason to skip its class.
        planner.restore(checkpoint);
        planner.settings.solver.max_newton_iterations = 1;
        let p3 = planner.plan(&req(x1, 39, leak_paths(x1))).unwrap();
        assert_ne!(p3.candidates[0].solve.status, PlanStatus::Converged);
        assert_eq!(p3.candidates.len(), 3, "{:?}", p3.failures);
        assert!(p3.failures.is_empty(), "{:?}", p3.failures);
        // Paths without a signature (not explored classes, e.g. waypoints) are all optimised.
        let mut planner = Planner::new(PlannerSettings::new(2));
        let unsigned = |x: &[f64]| -> &'static [InitialPath] {
            Box::leak(Box::new(paths_from([x[0], x[1]]).map(|p| InitialPath {
                signature: None,
                ..p
            })))
        };
        planner
            .plan(&req(&[0.0, 0.0], 40, unsigned(&[0.0, 0.0])))
            .unwrap();
        let p4 = planner.plan(&req(x1, 39, unsigned(x1))).unwrap();
        assert_eq!(p4.candidates.len(), 3, "{:?}", p4.failures);
    }

    /// The plan without its wall-clock fields, to compare plans made on different threads.
    fn untimed(mut plan: Plan) -> Plan {
        plan.plan_time_ms = 0.0;
        for c in &mut plan.candidates {
            c.solve.solve_time_ms = 0.0;
        }
        plan
    }

    /// Candidates optimised side by side give the plan one thread gives, bit for bit and in
    /// the same order (a cold plan among three paths around a disc, then a warm one; and a
    /// candidate whose solve fails between two that succeed).
    #[test]
    fn candidates_optimised_on_several_threads_give_the_plan_of_one_thread() {
        use crate::geometry::Ellipse;
        use nalgebra::{Matrix2, Vector2};
        let fx = ToGoal::new();
        let disc = Ellipse::new(Vector2::new(1.0, 1.0), Matrix2::identity() / 0.09);
        let obstacles = [vec![vec![BarrierEllipse::new(disc, 10)]]];
        let paths = [
            InitialPath {
                points: vec![[0.0, 0.0], [0.4, 1.6], [2.0, 2.0]],
                signature: None,
            },
            InitialPath {
                points: vec![[0.0, 0.0], [1.6, 0.4], [2.0, 2.0]],
                signature: None,
            },
            InitialPath {
                points: vec![[0.0, 0.0], [-0.5, 1.0], [1.0, 2.6], [2.0, 2.0]],
                signature: None,
            },
        ];
        let plans = |threads: usize| {
            let mut settings = PlannerSettings::new(2);
            settings.threads = Some(threads);
            let mut planner = Planner::new(settings);
            let first = planner
                .plan(&fx.request(&[0.0, 0.0], 40, &obstacles, &paths))
                .unwrap();
            let x1 = first.best().trajectory[1].clone();
            let second = planner
                .plan(&fx.request(&x1, 39, &obstacles, &paths))
                .unwrap();
            (untimed(first), untimed(second))
        };
        let (one_a, one_b) = plans(1);
        assert_eq!(one_a.candidates.len(), 3, "{:?}", one_a.failures);
        assert_eq!(one_b.candidates.len(), 4, "{:?}", one_b.failures);
        for threads in [2, 3, 8] {
            let (a, b) = plans(threads);
            assert_eq!(a, one_a, "{threads} threads, cold plan");
            assert_eq!(b, one_b, "{threads} threads, warm plan");
        }
        // A failing solve between two that succeed: the same failure, in the same place.
        let model = Fragile(point_robot());
        let bad = [
            paths[0].clone(),
            InitialPath {
                points: vec![[0.0, 0.0], [-2.0, 0.0], [2.0, 2.0]],
                signature: None,
            },
            paths[1].clone(),
        ];
        let fragile = |threads: usize| {
            let mut settings = PlannerSettings::new(2);
            settings.threads = Some(threads);
            let req = PlanRequest {
                model: &model,
                paths: &bad,
                ..fx.request(&[0.0, 0.0], 40, &obstacles, &bad)
            };
            untimed(Planner::new(settings).plan(&req).unwrap())
        };
        let one = fragile(1);
        assert_eq!(one.failures.len(), 1, "{:?}", one.failures);
        assert!(
            one.failures[0].starts_with("candidate class_1"),
            "{:?}",
            one.failures
        );
        let labels: Vec<_> = one.candidates.iter().map(|c| c.label).collect();
        assert_eq!(labels, [CandidateLabel::Class(0), CandidateLabel::Class(2)]);
        assert_eq!(fragile(3), one);
    }

    /// A plan with explored paths is the second opinion the straight line would give: the
    /// straight line's schedule (every `homotopy_every` plans next to a warm start) starts
    /// again after it, so it is not optimised on the plan after an exploration.
    #[test]
    fn an_exploration_restarts_the_straight_lines_schedule() {
        let fx = ToGoal::new();
        let mk = |x: &'static [f64], k, paths: &'static [InitialPath]| fx.request(x, k, &[], paths);
        let leak = |x: Vec<f64>| -> &'static [f64] { Box::leak(x.into_boxed_slice()) };
        let mut planner = Planner::new(PlannerSettings::new(2));
        let every = planner.settings.homotopy_every;
        let mut x = leak(vec![0.0, 0.0]);
        let mut k = 60;
        let mut step = |planner: &mut Planner, x: &mut &'static [f64], paths| {
            let p = planner.plan(&mk(x, k, paths)).unwrap();
            *x = leak(p.best().trajectory[1].clone());
            k -= 1;
            p.candidates.iter().map(|c| c.label).collect::<Vec<_>>()
        };
        step(&mut planner, &mut x, &[]);
        // Up to the plan before the straight line's turn …
        for _ in 0..every - 2 {
            assert_eq!(
                step(&mut planner, &mut x, &[]),
                vec![CandidateLabel::WarmStart]
            );
        }
        // … then an exploration …
        let explored: &'static [InitialPath] = Box::leak(Box::new([InitialPath {
            points: vec![[x[0], x[1]], [1.0, 1.4], [2.0, 2.0]],
            signature: None,
        }]));
        let labels = step(&mut planner, &mut x, explored);
        assert_eq!(labels[0], CandidateLabel::WarmStart);
        // … and the straight line waits another `homotopy_every` plans.
        for i in 0..every - 1 {
            let labels = step(&mut planner, &mut x, &[]);
            assert_eq!(
                labels,
                vec![CandidateLabel::WarmStart],
                "plan {i} after the exploration"
            );
        }
        assert!(step(&mut planner, &mut x, &[]).contains(&CandidateLabel::Straight));
    }

    #[test]
    fn a_seeded_candidate_is_the_next_warm_start_unshifted_and_a_restore_shifts_again() {
        let fx = ToGoal::new();
        let mut planner = Planner::new(PlannerSettings::new(2));
        let req = fx.request(&[0.0, 0.0], 40, &[], &[]);
        let p1 = planner.plan(&req).unwrap();
        let checkpoint = planner.checkpoint();
        let seed = p1.best().clone();
        // Seeded, the same step's plan starts from the candidate's own controls.
        planner.seed(&seed);
        let p2 = planner.plan(&req).unwrap();
        assert_eq!(p2.candidates[0].label, CandidateLabel::WarmStart);
        assert_eq!(p2.candidates[0].initial_controls, seed.controls);
        // Restored, the warm start is the previous plan shifted by one step, zero-padded.
        planner.restore(checkpoint);
        let p3 = planner.plan(&req).unwrap();
        let mut shifted = seed.controls[1..].to_vec();
        shifted.push(vec![0.0; 2]);
        assert_eq!(p3.candidates[0].initial_controls, shifted);
        assert_ne!(shifted, seed.controls);
    }

    #[test]
    fn warm_start_is_used_on_the_next_plan() {
        let fx = ToGoal::new();
        let mut planner = Planner::new(PlannerSettings::new(2));
        let mk = |x: &'static [f64], k| fx.request(x, k, &[], &[]);
        let p1 = planner.plan(&mk(&[0.0, 0.0], 40)).unwrap();
        let x1 = p1.best().trajectory[1].clone();
        let x1: &'static [f64] = Box::leak(x1.into_boxed_slice());
        let p2 = planner.plan(&mk(x1, 39)).unwrap();
        assert_eq!(p2.candidates[0].label, CandidateLabel::WarmStart);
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
