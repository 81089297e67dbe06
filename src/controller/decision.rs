//! What a controller says: the decision of one step ([`Decision`]), what an observation
//! did to the belief ([`Observed`]) and where the mission stands ([`Status`]).

use crate::belief::FilterReport;
use crate::planner::{CostBreakdown, Plan, PlanStatus};
use serde::Serialize;

/// The plan behind a decision, as a run record keeps it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanSummary {
    /// Horizon `K` used.
    pub horizon: usize,
    /// Outcome.
    pub status: PlanStatus,
    /// Planned MAP trajectory `x̂_t..x̂_{t+K}`.
    pub trajectory: Vec<Vec<f64>>,
    /// Cost terms of the chosen plan.
    pub cost: CostBreakdown,
    /// Label of the chosen candidate.
    pub chosen: String,
    /// Number of candidates optimised.
    pub candidates: usize,
    /// Solver iterations (inner, all outer iterations) of the chosen candidate.
    pub iterations: usize,
    /// Wall-clock time of the whole plan (ms).
    pub plan_time_ms: f64,
    /// Terminal residual of the chosen plan.
    pub terminal_residual: f64,
    /// The plan's wall-clock budget (ms), when it had one (`planner.time_budget_ms`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_budget_ms: Option<f64>,
    /// How long after its deadline the plan returned (ms; 0 when on time), when it had one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub budget_overrun_ms: Option<f64>,
}

/// Why a decision holds the robot still (zero control) instead of following a plan.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Hold {
    /// The goal lies inside the predicted ellipse of an obstacle at the end of the horizon:
    /// no plan can end there, so the robot waits for it to clear.
    GoalBlocked {
        /// The obstacle's name.
        obstacle: String,
    },
    /// Every candidate entered an obstacle ellipse: no collision-free plan.
    NoCollisionFreePlan,
    /// The planner failed numerically (tolerated for a few steps in a row).
    PlannerFailed {
        /// The error.
        message: String,
    },
}

/// The decision of one step: the control to apply now, and why.
#[derive(Debug, Clone)]
pub struct Decision {
    /// `u_t`, to apply now.
    pub control: Vec<f64>,
    /// Why the control is zero, if the robot is held still.
    pub hold: Option<Hold>,
    /// The plan as a run record keeps it (absent when no plan was made: goal blocked or a
    /// tolerated planner failure).
    pub summary: Option<PlanSummary>,
    /// The whole plan (every candidate, its cost terms and solver report), when the
    /// paper's planner made one.
    pub plan: Option<Plan>,
    /// Wall-clock time of the decision's planning (ms), when it planned.
    pub plan_time_ms: Option<f64>,
    /// Whether the decision counts as not converged (a plan whose status is not
    /// `converged`, or a tolerated planner failure).
    pub unconverged: bool,
    /// Whether an injected fault ([`super::Agent::inject_planner_failure`]) replaced this
    /// decision's plan.
    pub injected_failure: bool,
    /// Notable events, in the order they happened (horizon extended, candidates ruled out,
    /// safe fallbacks, …).
    pub events: Vec<String>,
}

/// What an observation did to the belief.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Observed {
    /// The particle filter's diagnostics (`None` for a Gaussian belief).
    pub report: Option<FilterReport>,
    /// Notable events (depletion, particles injected, a forced depletion).
    pub events: Vec<String>,
}

/// Where the mission stands, from the controller's belief alone.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Status {
    /// Still on the way.
    Running,
    /// The goal probability exceeds the scenario's threshold, by the settled test of
    /// [`Goal::passed`](crate::scenario::Goal::passed): the controller believes it has
    /// arrived.
    Reached {
        /// `P(b, r, x_g)`.
        goal_probability: f64,
    },
    /// The goal lies inside the predicted ellipse of an obstacle.
    Blocked {
        /// The obstacle's name.
        obstacle: String,
    },
    /// The estimate has stayed at the goal while the goal probability stopped rising below
    /// the threshold: the belief cannot get narrow enough there (the goal is too far from
    /// what the sensor reads), so waiting longer cannot pass the goal test. Also from
    /// construction on, with `steps = 0`, when the goal probability is out of reach of the
    /// optimistic bound of [`crate::scenario::certify`] (`planner.certainty_check`): the
    /// simulator then stops before the first step, and a loop of your own should not send
    /// the robot.
    Uncertain {
        /// `P(b, r, x_g)` now.
        goal_probability: f64,
        /// The best goal probability reached while parked.
        best_goal_probability: f64,
        /// Consecutive steps parked at the goal without the goal probability rising.
        steps: usize,
        /// What the controller found, in words.
        reason: String,
    },
    /// The robot cannot go on: no collision-free path to the goal exists from the estimate
    /// (no collision-free plan for `planner.max_held_steps` steps in a row in a world that
    /// cannot change), or the cloud guard (`planner.cloud_guard`) scaled or replaced the
    /// plan's control on twice `planner.max_held_steps` steps without the estimate getting
    /// nearer the goal: the belief is too wide to move on safely where the robot is.
    Unreachable {
        /// The steps that showed it: held in a row without a plan, or held back by the cloud
        /// guard without progress.
        steps: usize,
        /// Why.
        reason: String,
    },
}
