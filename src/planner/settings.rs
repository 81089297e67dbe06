//! Planner settings: nested groups with defaults in one place.

use super::barrier::BarrierSettings;
use super::solver::SolverSettings;

/// How the horizon evolves in the closed loop (SPEC §5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum HorizonMode {
    /// Terminal time fixed: `K` counts down by one per step to `K_min`, then stays.
    #[default]
    Shrinking,
    /// `K` fixed.
    Receding,
}

/// Everything the planner needs besides the problem data.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PlannerSettings {
    /// Initial horizon `K` (steps).
    pub horizon: usize,
    /// Smallest horizon `K_min` of the shrinking mode (steps).
    pub min_horizon: usize,
    /// Shrinking or receding.
    pub horizon_mode: HorizonMode,
    /// `λ_I`, weight of the information cost (0 switches it off).
    pub info_weight: f64,
    /// Diagonal of `V`, one entry per control component (cost per unit control², per step).
    pub effort_weight: Vec<f64>,
    /// Obstacle barrier constants.
    pub barrier: BarrierSettings,
    /// Optimiser settings.
    pub solver: SolverSettings,
    /// Terminal residual above which a plan counts as not reaching the goal (state units).
    pub goal_tolerance: f64,
    /// Number of homotopy classes to optimise (`k`) when there are obstacles.
    pub homotopy_classes: usize,
    /// In the closed loop, the homotopy classes are explored again every this many steps
    /// (and whenever the plan fails); in between only the warm start is optimised.
    pub homotopy_every: usize,
    /// In the closed loop, switching to another homotopy class needs its cost to be below
    /// `hysteresis × cost of the current class` (≤ 1).
    pub hysteresis: f64,
    /// In the closed loop, after this many consecutive steps held still with no
    /// collision-free plan, in a world where nothing moves or is still to appear, the
    /// controller reports the goal unreachable and the run stops (waiting cannot help).
    pub max_held_steps: usize,
}

impl PlannerSettings {
    /// Defaults for a model with `nu` controls.
    pub fn new(nu: usize) -> Self {
        Self {
            horizon: 40,
            min_horizon: 5,
            horizon_mode: HorizonMode::Shrinking,
            info_weight: 1.0,
            effort_weight: vec![1.0; nu],
            barrier: BarrierSettings::default(),
            solver: SolverSettings::default(),
            goal_tolerance: 1e-6,
            homotopy_classes: 3,
            homotopy_every: 10,
            hysteresis: 0.9,
            max_held_steps: 20,
        }
    }

    /// Horizon at closed-loop step `t` (0-based).
    pub fn horizon_at(&self, t: usize) -> usize {
        match self.horizon_mode {
            HorizonMode::Shrinking => self.horizon.saturating_sub(t).max(self.min_horizon),
            HorizonMode::Receding => self.horizon,
        }
    }
}
