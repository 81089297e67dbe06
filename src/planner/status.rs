//! How a solve and a plan ended: one status type for both.

/// Outcome of a solve ([`super::Solver`]) and of a plan ([`super::Planner::plan`]). A solve
/// ends with one of the first five; a plan carries its winner's, or one of the last three
/// when no candidate is acceptable.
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
    /// The optimiser stopped making progress (as above otherwise): accepted steps no longer
    /// lowered the merit, usually the homotopy guard holding the plan at the edge of an
    /// obstacle ellipse.
    Stalled,
    /// The optimiser found no acceptable step (usually the homotopy guard: every step toward
    /// the goal enters an ellipse); as a plan status, the plan still reaches the goal and is
    /// collision-free (as above otherwise).
    NoAcceptableStep,
    /// The time budget ran out before any candidate gave a usable plan, and the previous plan
    /// shifted by one step (not optimised again) is returned: it is still collision-free
    /// against the current ellipses; its terminal residual is reported.
    WarmStartTail,
    /// Every candidate's optimised plan enters an obstacle ellipse.
    NoCollisionFreePlan,
    /// The best plan misses the goal by more than the goal tolerance.
    GoalNotReached,
}

impl PlanStatus {
    /// Whether a plan with this status may be executed: collision-free and reaching the goal
    /// (every status but [`PlanStatus::NoCollisionFreePlan`] and
    /// [`PlanStatus::GoalNotReached`]).
    pub fn is_usable(self) -> bool {
        !matches!(
            self,
            PlanStatus::NoCollisionFreePlan | PlanStatus::GoalNotReached
        )
    }
}
