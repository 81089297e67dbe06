//! Run records (SPEC §6): what a closed-loop run reports, per step and per run. Output
//! writers read these and never reach back into the algorithms.

use serde::Serialize;

/// One closed-loop step `t`: the belief and state at `t`, the plan made there, the control
/// applied, and what the filter did with the next reading.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepRecord {
    /// Step index `t`.
    pub step: usize,
    /// Time `t·dt` (s).
    pub time: f64,
    /// True state `x_t`.
    pub true_state: Vec<f64>,
    /// Point estimate `x̂_t` (MAP or mean, per the scenario).
    pub estimate: Vec<f64>,
    /// Particles of `b_t`, at most `max_particles`, every `⌈N / max⌉`-th particle.
    pub particles: Vec<Vec<f64>>,
    /// Trace of the position covariance of `b_t` (m²).
    pub position_variance: f64,
    /// Goal probability `P(b_t, r, x_g)`.
    pub goal_probability: f64,
    /// Belief mass within `belief.mode_radius` of the true position: the weight of the
    /// true mode (`P(b_t, r_mode, x_t)`), for the disambiguation time.
    pub true_mode_weight: f64,
    /// The plan made at `t` (absent on the final record).
    pub plan: Option<StepPlan>,
    /// Control `u_t` applied (absent on the final record).
    pub control: Option<Vec<f64>>,
    /// Whether the true body met an obstacle on the way from `x_t` to `x_{t+1}`.
    pub collision: bool,
    /// Filter diagnostics of the update with `u_t`, `z_{t+1}`.
    pub filter: Option<FilterRecord>,
    /// Notable events (horizon extended, depletion, fallback, obstacle appeared, …).
    pub events: Vec<String>,
    /// True obstacle polygons `[[x, y], …]` (m) at this step's time, indexed like
    /// `world.obstacles` (empty for one not present yet). Only recorded when obstacles move
    /// or appear; empty (and left out of the JSON) otherwise.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<Vec<[f64; 2]>>,
    /// The tracker's estimated centroids `[x, y]` (m) after this step's measurement, indexed
    /// like `world.obstacles` (`null` for map obstacles and ones not tracked yet). Only when
    /// obstacles move or appear.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub tracked_centres: Vec<Option<[f64; 2]>>,
}

/// The plan part of a step record.
pub type StepPlan = crate::controller::PlanSummary;

/// Filter diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FilterRecord {
    /// ESS after reweighting, before resampling.
    pub ess: f64,
    /// Whether it resampled.
    pub resampled: bool,
    /// Whether every likelihood underflowed.
    pub depleted: bool,
    /// Particles replaced by random ones because no particle explained the reading.
    pub injected: usize,
}

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StopReason {
    /// The goal test passed: the goal probability exceeded the threshold, by the settled
    /// test of [`Goal::passed`](crate::scenario::Goal::passed).
    GoalProbabilityReached,
    /// `max_steps` were used up.
    MaxSteps,
    /// `max_steps` were used up while the goal lay inside the predicted ellipse of an obstacle
    /// (it moved onto the goal and stayed): no plan could end there.
    GoalBlocked {
        /// Name of the obstacle.
        obstacle: String,
    },
    /// The robot could not go on (`controller::Status::Unreachable`): held still for
    /// `planner.max_held_steps` steps in a row with no collision-free plan in a world where
    /// nothing moves (waiting cannot help), or held back by the cloud guard
    /// (`planner.cloud_guard`) on twice `planner.max_held_steps` steps without getting
    /// nearer the goal (the belief is too wide to move on safely there).
    Stuck {
        /// The steps that showed it: held still in a row, or held back by the cloud guard.
        steps: usize,
        /// What the controller found (e.g. no path in the free space from the estimate).
        reason: String,
    },
    /// The estimate stayed parked at the goal while the goal probability stopped rising
    /// below the threshold (`controller::Status::Uncertain`): the goal test cannot pass there.
    GoalUncertain {
        /// Consecutive steps parked without the goal probability rising.
        steps: usize,
        /// The best goal probability reached while parked.
        best_goal_probability: f64,
        /// What the controller found, in words.
        reason: String,
    },
    /// The planner failed; the message says why.
    PlannerError {
        /// The error.
        message: String,
    },
}

/// Order statistics of plan times (ms).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct TimeStats {
    /// Median.
    pub median: f64,
    /// 95th percentile (nearest rank).
    pub p95: f64,
    /// Maximum.
    pub max: f64,
}

impl TimeStats {
    /// Statistics of `v` (zeros when empty).
    pub fn of(v: &[f64]) -> Self {
        if v.is_empty() {
            return Self::default();
        }
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        let rank = |q: f64| s[((q * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1];
        let median = if s.len() % 2 == 1 {
            s[s.len() / 2]
        } else {
            0.5 * (s[s.len() / 2 - 1] + s[s.len() / 2])
        };
        Self {
            median,
            p95: rank(0.95),
            max: s[s.len() - 1],
        }
    }
}

/// Per-run summary. The truth (`reached_goal`, `distance_to_goal`, `collisions`) and the
/// belief (`believed_reached`, `final_goal_probability`) are reported apart; `success` needs
/// both and no collision.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// The goal test stopped the run (`believed_reached`), the true final position is inside
    /// the goal region (`reached_goal`), and the true body never met an obstacle
    /// (`collisions == 0`).
    pub success: bool,
    /// Whether the true final position is inside the goal region (ground truth).
    pub reached_goal: bool,
    /// Whether the goal probability passed the scenario's threshold (what the robot
    /// believes; the run stopped there).
    pub believed_reached: bool,
    /// Why it stopped.
    pub stop_reason: StopReason,
    /// Controls applied.
    pub steps: usize,
    /// Steps whose true motion met an obstacle.
    pub collisions: usize,
    /// Estimation error `‖p_true − p̂‖` at the end (m).
    pub estimation_error: f64,
    /// Distance of the true final position from the goal, `‖p_true − p_goal‖` (m).
    pub distance_to_goal: f64,
    /// Goal probability at the end.
    pub final_goal_probability: f64,
    /// True path length (m).
    pub path_length: f64,
    /// `Σ_t u_tᵀ V u_t` of the applied controls.
    pub effort: f64,
    /// Plan times (ms).
    pub plan_time_ms: TimeStats,
    /// Steps at which the filter was depleted.
    pub depletions: usize,
    /// Steps at which the filter injected random particles (`belief.injection_fraction`).
    pub injections: usize,
    /// Plans that were followed although their solve did not converge (iteration limit,
    /// terminal residual above tolerance, …). Steps held still are counted apart.
    pub unconverged_plans: usize,
    /// Steps at which the robot was held still (zero control) instead of following a plan:
    /// the sum of `no_plan_steps`, `planner_failure_steps` and `goal_blocked_steps`.
    pub held_still_steps: usize,
    /// Steps held still because no candidate plan was collision-free.
    pub no_plan_steps: usize,
    /// Steps held still after a (tolerated) numerical failure of the planner.
    pub planner_failure_steps: usize,
    /// Steps held still because the goal lay inside a predicted obstacle ellipse at the end
    /// of the horizon.
    pub goal_blocked_steps: usize,
    /// Faults injected by the scenario's `[faults]` (all zero without).
    pub faults: FaultCounts,
    /// First step at which the true mode held at least [`DISAMBIGUATED_WEIGHT`] of the
    /// belief ([`StepRecord::true_mode_weight`]); `None` if it never did.
    pub disambiguation_step: Option<usize>,
    /// How the plans kept their wall-clock budget (`planner.time_budget_ms`); absent when no
    /// plan had one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub budget: Option<BudgetCounts>,
}

/// How a run's plans kept their budgets ([`RunSummary::budget`]).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct BudgetCounts {
    /// Plans made with a budget.
    pub plans: usize,
    /// Of those, plans the budget cut short: status `time_limit` or `warm_start_tail`.
    pub cut: usize,
    /// Plans that returned after their deadline (any positive overrun).
    pub overruns: usize,
    /// The largest overrun (ms; 0 when none).
    pub max_overrun_ms: f64,
}

/// Belief mass on the true mode above which a run counts as disambiguated (0.95).
pub const DISAMBIGUATED_WEIGHT: f64 = 0.95;

/// What the scenario's `[faults]` injected into a run (`src/sim/faults.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct FaultCounts {
    /// Steps whose reading lost at least one landmark to a dropout.
    pub dropout_steps: usize,
    /// Readings replaced by outliers.
    pub outlier_readings: usize,
    /// Kidnappings (true-state jumps).
    pub kidnaps: usize,
    /// Filter updates forced to deplete.
    pub forced_depletions: usize,
    /// Obstacle measurements withheld from the tracker (obstacle-steps).
    pub track_loss_steps: usize,
    /// Plans forced to fail (each answered by the safe fallback or the stop).
    pub planner_failures: usize,
}

impl FaultCounts {
    /// Total number of injected faults.
    pub fn total(&self) -> usize {
        self.dropout_steps
            + self.outlier_readings
            + self.kidnaps
            + self.forced_depletions
            + self.track_loss_steps
            + self.planner_failures
    }
}

/// What the plots need of the world (static geometry), recorded with the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorldRecord {
    /// Landmarks `[x, y]`.
    pub landmarks: Vec<[f64; 2]>,
    /// Goal state.
    pub goal: Vec<f64>,
    /// Goal radius (m).
    pub goal_radius: f64,
    /// The true footprint.
    pub footprint: crate::model::Footprint,
    /// Obstacles: true polygon and the ellipse the homotopy explorer plans the centre around.
    pub obstacles: Vec<ObstacleRecord>,
    /// The barrier ellipses of the first body ball (what the planner avoids).
    pub barrier_ellipses: Vec<EllipseRecord>,
}

/// An obstacle in a run record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObstacleRecord {
    /// Name.
    pub name: String,
    /// True polygon `[[x, y], …]` (m).
    pub polygon: Vec<[f64; 2]>,
    /// Its ellipse: the first of its cover (the only one unless `ellipses` is present),
    /// inflated for the homotopy explorer.
    pub ellipse: EllipseRecord,
    /// Every ellipse of its cover when it has more than one (absent otherwise).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub ellipses: Vec<EllipseRecord>,
    /// Its motion (`{"kind": "static"}` for a fixed one).
    pub motion: crate::world::Motion,
    /// Time it appears (s).
    pub appears_at: f64,
}

/// An ellipse `{x : (x − c)ᵀ P (x − c) ≤ 1}` in a record.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct EllipseRecord {
    /// Centre `c` (m).
    pub center: [f64; 2],
    /// `P` row-major (1/m²).
    pub p: [[f64; 2]; 2],
}

impl From<&crate::geometry::Ellipse> for EllipseRecord {
    fn from(e: &crate::geometry::Ellipse) -> Self {
        Self {
            center: [e.center[0], e.center[1]],
            p: [[e.p[(0, 0)], e.p[(0, 1)]], [e.p[(1, 0)], e.p[(1, 1)]]],
        }
    }
}

impl EllipseRecord {
    /// `n` points on the boundary (for plots).
    pub fn outline(&self, n: usize) -> Vec<[f64; 2]> {
        let e = crate::geometry::Ellipse::new(
            nalgebra::Vector2::new(self.center[0], self.center[1]),
            nalgebra::Matrix2::new(self.p[0][0], self.p[0][1], self.p[1][0], self.p[1][1]),
        );
        (0..n)
            .map(|k| {
                let q = e.boundary_point(k as f64 / n as f64 * std::f64::consts::TAU, 1.0);
                [q[0], q[1]]
            })
            .collect()
    }
}

/// A whole run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunRecord {
    /// Scenario name.
    pub scenario: String,
    /// Model name.
    pub model: String,
    /// Seed of this run.
    pub seed: u64,
    /// Control period (s).
    pub dt: f64,
    /// `slap` version.
    pub version: String,
    /// Summary.
    pub summary: RunSummary,
    /// World geometry.
    pub world: WorldRecord,
    /// What `slap check` warned about the scenario (suspicious units, degenerate settings);
    /// never fatal.
    pub warnings: Vec<crate::scenario::Warning>,
    /// Per-step records, the last one without plan or control.
    pub steps: Vec<StepRecord>,
}

#[cfg(test)]
mod tests {
    use super::TimeStats;

    #[test]
    fn time_stats_median_and_nearest_rank_p95() {
        let t: Vec<f64> = (1..=20).rev().map(f64::from).collect();
        assert_eq!(
            TimeStats::of(&t),
            TimeStats {
                median: 10.5,
                p95: 19.0,
                max: 20.0
            }
        );
        let s = TimeStats::of(&[3.0, 1.0, 2.0]);
        assert_eq!((s.median, s.p95, s.max), (2.0, 3.0, 3.0));
        assert_eq!(TimeStats::of(&[]), TimeStats::default());
    }
}
