//! Planner settings: nested groups with defaults in one place.

use super::barrier::BarrierSettings;
use super::clearance::ClearanceSettings;

/// Which optimiser [`super::solver_for`] builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SolverMethod {
    /// Interior-point Newton with a Riccati step; falls back to [`SolverMethod::Panoc`] when
    /// it does not converge within its iteration limit.
    #[default]
    Newton,
    /// OpEn's ALM + PANOC (first order, L-BFGS).
    Panoc,
}

/// Optimiser settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SolverSettings {
    /// Optimiser.
    pub method: SolverMethod,
    /// Largest number of Newton iterations before falling back to PANOC.
    pub max_newton_iterations: usize,
    /// Initial barrier parameter `μ_0` of the Newton method (cost units).
    pub barrier_initial: f64,
    /// Newton's Hessian includes the dynamics' costate-weighted curvature `λᵀ∂²f`
    /// ([`crate::model::MotionModel::add_curvature`]; exact Newton) instead of dropping it
    /// (Gauss–Newton). No effect for affine models (the point robot).
    pub exact_hessian: bool,
    /// Obstacle Hessians kept across small Newton steps (a chord step in the barrier's
    /// curvature): after a full, unshifted Newton step whose largest control change is at
    /// most this fraction of the saturation bound, the next iterate's stage derivatives take
    /// the barrier's value and gradient exactly but keep its Hessian blocks from an earlier
    /// iterate (at most two back), which skips the axis sums' second derivatives
    /// (`docs/solver.md`, "Barrier Hessians kept across small steps"). The gradient, the
    /// stopping test and the line search are exact, so the solution is the same to the
    /// tolerance. 0 turns it off.
    pub stale_hessian_step: f64,
    /// A trust-region step where the Hessian is indefinite and the homotopy guard is off (a
    /// start inside an ellipse, or no obstacles): the Levenberg–Marquardt shift is then the
    /// smallest one tried, between the largest that failed the factorisation and the
    /// smallest that passed, whose step fits a trust radius that doubles after a full step
    /// and shrinks to the accepted length after a cut one. Near the critical shift `−λ_min`
    /// the step turns toward the direction of most negative curvature, which the inertia
    /// shift alone damps away (`docs/solver.md`, "A trust-region step on an indefinite
    /// Hessian"). `false`: the shift of the inertia test, as IPOPT.
    pub trust_region: bool,
    /// Inner (PANOC) tolerance on the fixed-point residual.
    pub tolerance: f64,
    /// Tolerance on the terminal constraint in the ALM, `‖F1(u)‖` (state units).
    pub constraint_tolerance: f64,
    /// Largest number of ALM outer iterations.
    pub max_outer_iterations: usize,
    /// Largest number of PANOC iterations per outer iteration.
    pub max_inner_iterations: usize,
    /// L-BFGS memory.
    pub lbfgs_memory: usize,
    /// Initial ALM penalty.
    pub initial_penalty: f64,
    /// Factor by which the penalty grows when the constraint does not decrease enough.
    pub penalty_update_factor: f64,
    /// Wall-clock limit per solve (ms); `None` for no limit.
    pub max_time_ms: Option<f64>,
    /// Wall-clock limit of the PANOC fallback after a failed Newton solve (ms); `None` (the
    /// default) for no time limit. A time limit makes the result depend on the machine's
    /// speed, so a run where it triggers is not bit-reproducible; the iteration caps below
    /// bound the fallback deterministically instead.
    pub fallback_time_ms: Option<f64>,
    /// ALM outer iterations of the PANOC fallback after a Newton solve that ends without a
    /// usable plan; 0 (the default) turns the fallback off and returns the Newton iterate
    /// with its status. On 20 seeds of six shipped scenarios (`docs/solver.md`) the fallback
    /// never changed a run but cost up to 4.7 s per replan, so it is opt-in.
    pub fallback_max_outer_iterations: usize,
    /// PANOC iterations per outer iteration of the fallback. With the outer cap this bounds
    /// the fallback's work (e.g. 20 × 500): a candidate that Newton cannot solve rarely wins,
    /// and an unbounded first-order solve can take seconds.
    pub fallback_max_inner_iterations: usize,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            method: SolverMethod::Newton,
            max_newton_iterations: 100,
            barrier_initial: 0.1,
            exact_hessian: true,
            stale_hessian_step: 0.05,
            trust_region: true,
            tolerance: 1e-8,
            constraint_tolerance: 1e-9,
            max_outer_iterations: 60,
            max_inner_iterations: 3000,
            lbfgs_memory: 10,
            initial_penalty: 10.0,
            penalty_update_factor: 5.0,
            max_time_ms: None,
            fallback_time_ms: None,
            fallback_max_outer_iterations: 0,
            fallback_max_inner_iterations: 500,
        }
    }
}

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

/// The belief margin (`[planner.margin]`, `docs/barrier.md`): in the closed loop the body
/// balls are grown by a margin that follows the belief's position spread, so that the barrier
/// and the dense check guard the robot where it may be, not only where the estimate is.
///
/// ```text
/// σ = sqrt(λ_max(S_pos))       S = E[(x − x̂)(x − x̂)ᵀ] over the particles, its position block
/// m = min(⌈z σ / Δ⌉ Δ, m_max)  Δ = m_max / L   (the smallest of the L levels that covers z σ)
/// ```
///
/// The ellipses of every level are computed once, when the scenario is loaded (the covers of
/// the polygons inflated by `r_ball + ℓΔ`, `ℓ = 1 … L`). A level that would put the estimate's
/// body or the goal inside an ellipse is stepped down (to no margin at worst), so the margin
/// never makes a plan impossible that was possible without it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MarginSettings {
    /// `z`, the margin in standard deviations of the position spread; 0 (the default) turns
    /// the margin off (the paper's barrier around the estimate's body).
    pub sigmas: f64,
    /// `m_max`, the largest margin (m). Default 0.15 m.
    pub max: f64,
    /// `L`, the number of margin levels above zero (≥ 1). Default 3.
    pub levels: usize,
    /// Newton iterations at most of a plan at a margin above zero (at no margin the solver's
    /// own cap, `SolverSettings::max_newton_iterations`, holds). A level whose plan finds no
    /// collision-free trajectory within them is given up sooner, and the step is planned
    /// again one level lower: most such plans ran to the full 100 iterations and failed
    /// anyway (`docs/barrier.md`, "Belief margin"). Default 30.
    pub newton_iterations: usize,
}

impl Default for MarginSettings {
    fn default() -> Self {
        Self {
            sigmas: 0.0,
            max: 0.15,
            levels: 3,
            newton_iterations: 30,
        }
    }
}

impl MarginSettings {
    /// Whether the margin is on.
    pub fn is_on(&self) -> bool {
        self.sigmas > 0.0 && self.max > 0.0 && self.levels > 0
    }

    /// The margin of level `l` (m): `l · m_max / L`.
    pub fn margin(&self, level: usize) -> f64 {
        self.max * level.min(self.levels) as f64 / self.levels.max(1) as f64
    }

    /// The level whose margin covers `z σ` for the position spread `sigma` (m): the smallest
    /// `ℓ` with `ℓΔ ≥ zσ`, at most `L`; 0 when the margin is off.
    pub fn level_for(&self, sigma: f64) -> usize {
        if !self.is_on() {
            return 0;
        }
        let step = self.max / self.levels as f64;
        let want = self.sigmas * sigma / step;
        if want.is_nan() || want >= self.levels as f64 {
            return self.levels;
        }
        // The smallest level at or above `want` (a level within 1e-9 counts as reached).
        (want - 1e-9).ceil().max(0.0) as usize
    }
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
    /// Wall-clock budget of one plan (ms), `None` for none. When it runs out the planner
    /// returns what it has, checked: the best collision-free iterate reaching the goal
    /// ([`super::PlanStatus::TimeLimit`]), else the previous plan shifted by one step if it is
    /// still collision-free ([`super::PlanStatus::WarmStartTail`]). Default none (scenario
    /// files and [`PlannerSettings::new`]): a wall-clock deadline makes a run depend on the
    /// machine's speed and load, and runs are bit-reproducible only without one; set it (e.g.
    /// [`TIME_BUDGET_FRACTION`] of the control period) for real-time use (`docs/deviations.md`).
    pub time_budget_ms: Option<f64>,
    /// Threads that optimise a plan's candidates side by side (the warm start first, alone;
    /// then the explored classes or the straight line), `None` (default): one per core
    /// ([`std::thread::available_parallelism`]). The plan does not depend on it: every
    /// candidate's solve depends on its guess only, and the outcomes are taken in the guesses'
    /// order. Only the wall-clock time does, which with a time budget can change what is
    /// optimised in time. `slap mc` with more than one job runs each plan on one thread.
    pub threads: Option<usize>,
    /// In the closed loop, the arrival chosen rather than imposed by the horizon (issue 13):
    /// at the first plan the robot commits to arrive within this many times the straight
    /// line's time at top speed (`⌈s · n⌉` steps for a straight line of `n` steps at
    /// `max_planar_speed`), and every horizon is cut to what is left of it (not below
    /// `min_horizon`; the controller still extends it when the way is longer). `None`
    /// (default): the scheduled horizon, the paper's arrival at step `horizon`.
    pub arrival_slack: Option<f64>,
    /// In the closed loop on a particle belief, the cloud guard (issue 13): the plan's first
    /// control is scaled down (¾, ½, ¼, 0) while it would drive more than this share of the
    /// particles' weight into an obstacle's barrier ellipse, or deeper into one (a chance
    /// constraint on the next step, `docs/deviations.md`), as long as the belief is wider
    /// than [`Self::cloud_guard_spread`]. Default: [`CLOUD_GUARD_SHARE`]; `None`: off.
    pub cloud_guard: Option<f64>,
    /// The belief's spread (m, the square root of the larger eigenvalue of its position
    /// covariance about the estimate) above which the cloud guard is on: 0 for always, `∞`
    /// for never. Default [`CLOUD_GUARD_SPREAD`]: where the belief clearance's cap
    /// ([`ClearanceSettings::max`]) no longer covers its two standard deviations by far, the
    /// plan cannot keep the belief off the ellipses and the guard checks each step on the
    /// particles themselves (`docs/deviations.md`, "The cloud guard").
    pub cloud_guard_spread: f64,
    /// In the closed loop, after this many consecutive steps held still with no
    /// collision-free plan, in a world where nothing moves or is still to appear, the
    /// controller reports the goal unreachable and the run stops (waiting cannot help).
    pub max_held_steps: usize,
    /// In the closed loop, how many localisation detours the robot may make when the belief
    /// parked at the goal stops getting narrower below the goal probability (0: none, the
    /// run then stops `goal_uncertain`; `docs/deviations.md`, "Localisation detours").
    pub localise_detours: usize,
    /// How far above the goal probability a way to the goal must be forecast for the robot
    /// to go without a localisation detour (the first plan's, and the belief's parked at
    /// the goal): the linear-Gaussian forecast is optimistic by a few hundredths
    /// (`docs/deviations.md`, "Localisation detours"). With a goal probability of `1 − δ`
    /// or more no way passes, and a detour forecast to pass is made whenever one exists.
    pub localise_margin: f64,
    /// Before the first step, whether the controller stops with the verdict `goal_uncertain`
    /// when the goal probability is out of reach of an optimistic linear-Gaussian bound
    /// (`crate::scenario::certify`; `docs/deviations.md`, "A goal out of reach, told
    /// before the first step"). Default on; off: the robot is sent anyway.
    pub certainty_check: bool,
    /// In the closed loop on a particle belief, the cloud parked at the goal (issue 13): once
    /// one step can put the centre of the particles' densest goal-sized disc near the
    /// estimate on the goal, the step does so instead of taking the plan's first control,
    /// which parks the estimate (the highest-density particle) there. Default on; off: the
    /// paper's loop, the plan's first control at every step (`docs/deviations.md`, "The
    /// cloud parked at the goal").
    pub park_cloud: bool,
    /// The closed loop's belief margin on the body (off by default).
    pub margin: MarginSettings,
    /// The belief clearance, a soft chance constraint in the plan's cost (on by default;
    /// [`super::ClearanceSettings`]).
    pub clearance: ClearanceSettings,
}

/// Default of [`PlannerSettings::localise_margin`]: measured on the generated suite, run
/// seeds 1–3 (`docs/robustness.md`), 478 → 486 of 552 solvable runs against 0.
pub const LOCALISE_MARGIN: f64 = 0.03;

/// Recommended plan budget as a fraction of the control period `dt` (`scripts/replans.py
/// --budget-fraction`); not applied by default.
pub const TIME_BUDGET_FRACTION: f64 = 0.25;

/// The cloud guard's default share ([`PlannerSettings::cloud_guard`]): at most a tenth of
/// the particles' weight driven into barrier ellipses by one step.
pub const CLOUD_GUARD_SHARE: f64 = 0.1;

/// The belief's spread (m) above which the cloud guard is on by default
/// ([`PlannerSettings::cloud_guard_spread`]).
pub const CLOUD_GUARD_SPREAD: f64 = 0.15;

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
            time_budget_ms: None,
            threads: None,
            arrival_slack: None,
            cloud_guard: Some(CLOUD_GUARD_SHARE),
            cloud_guard_spread: CLOUD_GUARD_SPREAD,
            max_held_steps: 20,
            localise_detours: 2,
            localise_margin: LOCALISE_MARGIN,
            certainty_check: true,
            park_cloud: true,
            margin: MarginSettings::default(),
            clearance: ClearanceSettings::default(),
        }
    }

    /// The threads a plan may use: [`Self::threads`], or one per core (at least 1).
    pub fn thread_count(&self) -> usize {
        // Asked once per process: on Linux the answer reads the affinity mask and the cgroup
        // quota, tens of microseconds a plan would otherwise pay.
        static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
        self.threads
            .unwrap_or_else(|| {
                *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
            })
            .max(1)
    }

    /// Horizon at closed-loop step `t` (0-based).
    pub fn horizon_at(&self, t: usize) -> usize {
        match self.horizon_mode {
            HorizonMode::Shrinking => self.horizon.saturating_sub(t).max(self.min_horizon),
            HorizonMode::Receding => self.horizon,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::MarginSettings;

    #[test]
    fn the_margin_level_is_the_smallest_that_covers_z_sigma() {
        let m = MarginSettings {
            sigmas: 2.0,
            ..MarginSettings::default()
        };
        assert!(m.is_on());
        for (sigma, level) in [
            (0.0, 0),
            (1e-9, 1),
            (0.02, 1),   // z σ = 0.04 ≤ 0.05
            (0.025, 1),  // exactly the first level
            (0.0251, 2), // just above it
            (0.05, 2),
            (0.075, 3),
            (1.0, 3), // beyond the largest level: the largest
            (f64::INFINITY, 3),
            (f64::NAN, 3), // an unknown spread: the largest
        ] {
            assert_eq!(m.level_for(sigma), level, "σ = {sigma}");
        }
        assert_eq!(m.margin(0), 0.0);
        assert!((m.margin(2) - 0.1).abs() < 1e-15);
        assert_eq!(m.margin(7), m.margin(3));
        let off = MarginSettings::default();
        assert!(!off.is_on());
        assert_eq!(off.level_for(1.0), 0);
    }
}
