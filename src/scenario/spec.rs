//! The scenario file as written by a user (TOML, `deny_unknown_fields`). These types are
//! user data; [`super::validate`] turns them into runtime types. Keys are documented in
//! `docs/scenario-format.md`.

use serde::{Deserialize, Serialize};

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Scenario name (used in outputs).
    pub name: String,
    /// Master seed; every random stream of a run derives from it.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Control period (s).
    pub dt: f64,
    /// Largest number of closed-loop steps.
    pub max_steps: usize,
    /// The robot.
    pub robot: RobotSpec,
    /// Initial belief and filter.
    pub belief: BeliefSpec,
    /// Goal region and stopping test.
    pub goal: GoalSpec,
    /// Range-bearing sensor noise.
    pub sensor: SensorSpec,
    /// Landmarks.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub landmarks: Vec<LandmarkSpec>,
    /// Obstacles (polygons).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<ObstacleSpec>,
    /// The map the obstacles come from, and how they are covered by ellipses.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub world: Option<WorldSpec>,
    /// Planner.
    pub planner: PlannerSpec,
    /// The obstacle tracker (moving or appearing obstacles).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracker: Option<TrackerSpec>,
    /// What a run record keeps.
    #[serde(default)]
    pub output: OutputSpec,
    /// Faults injected into the closed loop (`docs/scenario-format.md`, `[faults]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub faults: Option<FaultsSpec>,
    /// Settings of the mode-aware planner variant (`docs/scenario-format.md`, `[modes]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub modes: Option<ModesSpec>,
}

/// `[modes]`: the mode-aware planner (`slap mc --planner mode-aware`).
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModesSpec {
    /// `λ_D`, the weight of the disambiguation term (cost units per confused step).
    /// Default 50.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub disambiguation_weight: Option<f64>,
    /// Distance (m) from a landmark of the disambiguation waypoints. Default 0.3.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub waypoint_standoff: Option<f64>,
}

/// `[faults]`: faults injected into the closed loop. Times in seconds; a window
/// `[start, end)` covers the steps `t` with `start ≤ t·dt < end`.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FaultsSpec {
    /// `[[faults.dropout]]`: landmarks give nothing in a window.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub dropout: Vec<DropoutSpec>,
    /// `[faults.outliers]`: readings replaced by garbage.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outliers: Option<OutliersSpec>,
    /// `[[faults.kidnap]]`: the true state jumps.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub kidnap: Vec<KidnapSpec>,
    /// `[[faults.depletion]]`: every likelihood underflows at a time.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub depletion: Vec<AtSpec>,
    /// `[[faults.track_loss]]`: the tracker gets no measurement of an obstacle in a window.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub track_loss: Vec<TrackLossSpec>,
    /// `[[faults.planner_failure]]`: every plan in a window fails.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub planner_failure: Vec<WindowSpec>,
}

/// A time window `[start, end)` (s).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WindowSpec {
    /// Start (s).
    pub start: f64,
    /// End (s), exclusive.
    pub end: f64,
}

/// `[[faults.dropout]]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DropoutSpec {
    /// Start (s).
    pub start: f64,
    /// End (s), exclusive.
    pub end: f64,
    /// Landmark indices; absent: every landmark.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub landmarks: Option<Vec<usize>>,
}

/// `[faults.outliers]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OutliersSpec {
    /// Probability that a visible reading is replaced by garbage.
    pub probability: f64,
    /// Largest garbage range (m). Default 10.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_range: Option<f64>,
    /// Start (s). Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start: Option<f64>,
    /// End (s), exclusive. Default: the whole run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end: Option<f64>,
}

/// `[[faults.kidnap]]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct KidnapSpec {
    /// Time (s).
    pub at: f64,
    /// Jump of the true state: `[dx, dy]` (m) or, for the mecanum base, `[dx, dy, dθ]`.
    pub offset: Vec<f64>,
}

/// `{ at = .. }`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AtSpec {
    /// Time (s).
    pub at: f64,
}

/// `[[faults.track_loss]]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrackLossSpec {
    /// Obstacle name.
    pub obstacle: String,
    /// Start (s).
    pub start: f64,
    /// End (s), exclusive.
    pub end: f64,
}

fn default_seed() -> u64 {
    1
}

/// `[robot]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// `"holonomic2d"` or `"mecanum"`.
    pub model: ModelKind,
    /// True initial state.
    pub start: Vec<f64>,
    /// Draw each run's true initial state from the prior instead (`start` is then only the
    /// nominal state the validation checks). Default false.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_from_prior: Option<bool>,
    /// Process noise σ_w: one number for every component, or one per component.
    pub process_noise: Scalar,
    /// Point robot: speed bound (m/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub u_max: Option<f64>,
    /// Point robot: body radius (m), for the barrier and collisions. Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Mecanum: wheel-speed bound (rad/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub omega_max: Option<f64>,
    /// Mecanum: wheel radius (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wheel_radius: Option<f64>,
    /// Mecanum: half wheel-base l_x (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half_length: Option<f64>,
    /// Mecanum: half track l_y (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half_width: Option<f64>,
    /// Mecanum: body balls for the barrier.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub balls: Option<Vec<BallSpec>>,
    /// Mecanum: the true rectangular footprint `[length, width]` (m) used for collisions.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub footprint: Option<[f64; 2]>,
    /// A registered model's own parameters (`[robot.params]`), handed to its factory.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub params: Option<toml::Table>,
}

/// A number or a list of numbers.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum Scalar {
    /// One value for every component.
    One(f64),
    /// One value per component.
    Each(Vec<f64>),
}

/// `{ offset = .., radius = .. }`.
#[derive(Debug, Clone, PartialEq, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BallSpec {
    /// Offset along the body axis (m).
    pub offset: f64,
    /// Radius (m).
    pub radius: f64,
}

/// `[belief]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BeliefSpec {
    /// Number of particles N.
    pub particles: usize,
    /// Mixture components (one = a single Gaussian or box).
    pub initial: Vec<ComponentSpec>,
    /// Resample when ESS < threshold·N. Default 0.5.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resample_threshold: Option<f64>,
    /// `"map"` (default, KDE mode) or `"mean"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimator: Option<EstimatorKind>,
    /// Probability that a reading is garbage (heavy-tailed likelihood). Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outlier_probability: Option<f64>,
    /// Roughening constant K after a depletion. Default 0 (off).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roughening: Option<f64>,
    /// Bandwidth factor of the regularised filter's kernel after every resampling. Default 0
    /// (off).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub regularization: Option<f64>,
    /// Fraction of particles injected when no particle explains a reading. Default 0 (off).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub injection_fraction: Option<f64>,
    /// `[[x_min, y_min], [x_max, y_max]]` for injected positions. Default: the bounding box
    /// of the start, the goal and the landmarks, grown by 1 m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub injection_region: Option<[[f64; 2]; 2]>,
    /// Radius (m) of the true mode for the evaluation: the belief mass within it of the true
    /// position (its disambiguation time is the first step it reaches 0.95). Default 0.3.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode_radius: Option<f64>,
}

/// `[[belief.initial]]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ComponentSpec {
    /// Mixture weight; weights sum to 1.
    #[serde(default = "one")]
    pub weight: f64,
    /// `"gaussian"` (default) or `"uniform"`.
    #[serde(default)]
    pub kind: ComponentKindSpec,
    /// Gaussian mean.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean: Option<Vec<f64>>,
    /// Gaussian standard deviation per component.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub std: Option<Vec<f64>>,
    /// Uniform lower corner.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub low: Option<Vec<f64>>,
    /// Uniform upper corner.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub high: Option<Vec<f64>>,
}

fn one() -> f64 {
    1.0
}

/// `[goal]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GoalSpec {
    /// Goal state (the first components of the state; 2 = position only).
    pub state: Vec<f64>,
    /// Goal region radius r (m).
    pub radius: f64,
    /// Stop when P(‖p − p_g‖ ≤ r) exceeds this.
    pub probability: f64,
    /// The goal test's settling rise (default [`DEFAULT_SETTLE_RISE`](super::DEFAULT_SETTLE_RISE);
    /// 1 = the paper's test): see [`Goal::passed`](super::Goal::passed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settle_rise: Option<f64>,
}

/// `[sensor]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// `"range_bearing"` (default), `"range_only"`, `"bearing_only"`, `"unlabelled"` or a
    /// registered sensor's name.
    #[serde(default, skip_serializing_if = "is_default")]
    pub kind: SensorKind,
    /// Range noise growth (required for the kinds with ranges).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range: Option<NoiseSpec>,
    /// Bearing noise growth (required for the kinds with bearings).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bearing: Option<NoiseSpec>,
    /// Landmarks beyond this give nothing (m). Required for `unlabelled`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_range: Option<f64>,
    /// Full opening angle of the field of view (rad), centred on the heading (models with a
    /// heading only). Default: all round.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field_of_view: Option<f64>,
    /// `unlabelled` only: probability `p_D ∈ (0, 1)` that a landmark within range and field
    /// of view gives a reading. Default 0.9.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detection_probability: Option<f64>,
    /// `"sum"` (default, the paper's) or `"softmin"`.
    #[serde(default, skip_serializing_if = "is_default")]
    pub info_aggregation: AggregationKind,
    /// Softmin temperature τ (cost units). Default 0.1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub softmin_temperature: Option<f64>,
    /// A registered sensor's own parameters (`[sensor.params]`), handed to its factory.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub params: Option<toml::Table>,
}

fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

/// `{ sigma0 = .., kappa = .. }`.
#[derive(Debug, Clone, PartialEq, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// σ_0.
    pub sigma0: f64,
    /// κ.
    pub kappa: f64,
}

/// `[[landmarks]]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LandmarkSpec {
    /// `[x, y]` (m).
    pub position: [f64; 2],
}

/// `[[obstacles]]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Optional name (default `obstacle_<i>`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Vertices `[[x, y], …]` (m), the pose at `t = 0` for a constant-velocity motion.
    pub polygon: Vec<[f64; 2]>,
    /// How it moves; absent: static.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub motion: Option<MotionSpec>,
    /// Time it appears (s); absent: there from the start.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub appears_at: Option<f64>,
}

/// `[world]`: obstacles from a map file (added to `[[obstacles]]`) and the bounds on every
/// obstacle's cover by ellipses (`docs/scenario-format.md`, `docs/geometry.md`).
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSpec {
    /// A ROS `map_server` YAML file (relative to the scenario file): its occupied cells
    /// become obstacles.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub map: Option<String>,
    /// A Gazebo world file (relative to the scenario file): its models' collision
    /// footprints become obstacles.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gazebo: Option<String>,
    /// Unknown map cells: `"occupied"` (default) or `"free"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unknown: Option<crate::import::UnknownCells>,
    /// Largest distance (m) by which a map obstacle's outline may grow when simplified.
    /// Default: the map's resolution.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub simplify_tolerance: Option<f64>,
    /// Largest `area(∪E) / area(Q ⊕ D(ρ))` of an obstacle's cover. Default 1.5.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cover_ratio: Option<f64>,
    /// Largest distance (m) a cover ellipse may reach beyond the inflated obstacle.
    /// Default 0.3.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cover_excess: Option<f64>,
    /// Largest number of ellipses in one obstacle's cover. Default 64.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cover_max_ellipses: Option<usize>,
}

/// `obstacles[i].motion = { kind = .., … }`: the keys that apply depend on `kind`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSpec {
    /// `"constant_velocity"`, `"spiral"` or `"path"`.
    pub kind: MotionKindSpec,
    /// Constant velocity: `[v_x, v_y]` at `t = 0` (m/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity: Option<[f64; 2]>,
    /// Constant velocity: turn rate of the velocity and the shape (rad/s). Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub turn_rate: Option<f64>,
    /// Spiral: centre (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub centre: Option<[f64; 2]>,
    /// Spiral: radius at `t = 0` (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Spiral: growth of the radius (m/s). Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radial_rate: Option<f64>,
    /// Spiral: angular speed (rad/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angular_rate: Option<f64>,
    /// Spiral: angle at `t = 0` (rad). Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase: Option<f64>,
    /// Path: `[[t, x, y], …]` (s, m), times strictly increasing.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub waypoints: Option<Vec<[f64; 3]>>,
}

/// `obstacles[i].motion.kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionKindSpec {
    /// Constant velocity with turn rate.
    ConstantVelocity,
    /// Centroid on a spiral.
    Spiral,
    /// Centroid on a piecewise-linear path.
    Path,
}

/// `[tracker]`.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerSpec {
    /// Standard deviation of a centroid measurement (m). Default 0.02.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub position_noise: Option<f64>,
    /// White-acceleration standard deviation of the CV model (m/s²). Default 0.5.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub process_noise: Option<f64>,
    /// Standard deviation of an orientation measurement (rad). Default 0.02.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angle_noise: Option<f64>,
    /// White angular-acceleration standard deviation (rad/s²). Default 0.5.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angle_process_noise: Option<f64>,
    /// `"imm"` (default: constant velocity and a coordinated turn) or
    /// `"constant_velocity"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<crate::world::TrackerModel>,
    /// IMM: white change of the turn rate (rad/s²). Default 0.3.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub turn_rate_noise: Option<f64>,
    /// IMM: model switching probability per measurement. Default 0.05.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub switch_probability: Option<f64>,
}

/// `[planner]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerSpec {
    /// Horizon K (steps).
    pub horizon: usize,
    /// K_min of the shrinking mode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_horizon: Option<usize>,
    /// `"shrinking"` (default) or `"receding"`.
    #[serde(default)]
    pub horizon_mode: crate::planner::HorizonMode,
    /// λ_I.
    pub info_weight: f64,
    /// Diagonal of V. Default 1 for every control component.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub effort_weight: Option<Vec<f64>>,
    /// Homotopy classes k.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub homotopy_classes: Option<usize>,
    /// Class-switch hysteresis factor (≤ 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hysteresis: Option<f64>,
    /// Consecutive steps held still with no collision-free plan (in a world where nothing
    /// moves) before the run stops as stuck. Default 20.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_held_steps: Option<usize>,
    /// Localisation detours the closed loop may make when the belief parked at the goal
    /// cannot pass the goal probability (0: none). Default 2.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub localise_detours: Option<usize>,
    /// How far above the goal probability a way must be forecast to go without a
    /// localisation detour. Default 0.03.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub localise_margin: Option<f64>,
    /// Whether the loop stops before the first step when the goal probability is out of
    /// reach of the linear-Gaussian bound. Default true.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certainty_check: Option<bool>,
    /// Whether the loop parks the particles' goal-disc centre, not the estimate, on the
    /// goal. Default true.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub park_cloud: Option<bool>,
    /// Terminal tolerance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_tolerance: Option<f64>,
    /// Wall-clock budget of one plan (ms); `inf` for none. Default: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_budget_ms: Option<f64>,
    /// Threads that optimise a plan's candidates side by side (≥ 1). Default: one per core.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub threads: Option<usize>,
    /// Arrival chosen by the straight line: the horizon is cut to this many times the
    /// straight-line time at top speed (≥ 1). Default: none (the scheduled horizon).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arrival_slack: Option<f64>,
    /// The cloud guard: the largest share of the particles' weight (in (0, 1)) the first
    /// control may drive into barrier ellipses. Default: 0.1, on while the belief is wider
    /// than `cloud_guard_spread`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cloud_guard: Option<f64>,
    /// The belief's spread (m) above which the cloud guard is on (0: always, `inf`: never).
    /// Default: 0.15.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cloud_guard_spread: Option<f64>,
    /// Barrier constants.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub barrier: Option<BarrierSpec>,
    /// Solver settings.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solver: Option<SolverSpec>,
    /// The belief margin on the body.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margin: Option<MarginSpec>,
    /// The belief clearance in the plan's cost.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clearance: Option<ClearanceSpec>,
}

/// `[planner.clearance]`: a soft chance constraint on the distance to every ellipse.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ClearanceSpec {
    /// `z` (standard deviations of the spread along the normal); 0 turns it off. Default 2.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigmas: Option<f64>,
    /// Weight of a squared shortfall (per m²). Default 3000.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub weight: Option<f64>,
    /// Largest clearance asked for (m). Default 0.15.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
}

/// `[planner.margin]`: the body grown by `z σ` of the belief's position spread.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MarginSpec {
    /// `z` (standard deviations); 0 turns the margin off. Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigmas: Option<f64>,
    /// Largest margin (m). Default 0.15.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// Margin levels above zero. Default 3.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub levels: Option<usize>,
    /// Newton iterations at most of a plan at a margin above zero. Default 30.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub newton_iterations: Option<usize>,
}

/// `[planner.barrier]`.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BarrierSpec {
    /// M.
    #[serde(rename = "M")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub m: Option<f64>,
    /// q.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub q: Option<f64>,
    /// m (axis segments).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axis_points: Option<usize>,
    /// n_s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line_samples: Option<usize>,
    /// ε (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub eps: Option<f64>,
    /// Weight of the axis term.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axis_weight: Option<f64>,
    /// Reach of the axis term (m). Default: unbounded (the paper's `1/d²`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reach: Option<f64>,
    /// Inflation polygon vertex count k (≥ 8).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inflate_k: Option<usize>,
    /// MVEE tolerance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mvee_tolerance: Option<f64>,
}

/// `[planner.solver]`.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    /// Inner tolerance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// Terminal constraint tolerance in the ALM.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub constraint_tolerance: Option<f64>,
    /// ALM outer iterations.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_outer_iterations: Option<usize>,
    /// PANOC iterations per outer iteration.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_inner_iterations: Option<usize>,
    /// L-BFGS memory.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lbfgs_memory: Option<usize>,
    /// Time limit per solve (ms).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_time_ms: Option<f64>,
    /// Time limit of the PANOC fallback after a failed Newton solve (ms). Default: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallback_time_ms: Option<f64>,
    /// ALM outer iterations of the PANOC fallback. Default 20.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallback_max_outer_iterations: Option<usize>,
    /// PANOC iterations per outer iteration of the fallback. Default 500.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallback_max_inner_iterations: Option<usize>,
}

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Particles kept per step in the run record (evenly strided). Default 200.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_particles: Option<usize>,
}

/// `robot.model`: a shipped model or the name of one registered in
/// [`super::Plugins`].
#[derive(Debug, Clone, PartialEq, Eq, Deserialize, Serialize)]
#[serde(from = "String", into = "String")]
pub enum ModelKind {
    /// Point robot (`"holonomic2d"`).
    Holonomic2d,
    /// Mecanum base, KUKA youBot (`"mecanum"`).
    Mecanum,
    /// Any other name: a model registered with [`super::Plugins::with_model`].
    Custom(String),
}

impl From<String> for ModelKind {
    fn from(name: String) -> Self {
        match name.as_str() {
            "holonomic2d" => Self::Holonomic2d,
            "mecanum" => Self::Mecanum,
            _ => Self::Custom(name),
        }
    }
}

impl From<ModelKind> for String {
    fn from(kind: ModelKind) -> Self {
        match kind {
            ModelKind::Holonomic2d => "holonomic2d".into(),
            ModelKind::Mecanum => "mecanum".into(),
            ModelKind::Custom(name) => name,
        }
    }
}

/// `sensor.kind`: a shipped sensor or the name of one registered in [`super::Plugins`].
#[derive(Debug, Clone, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(from = "String", into = "String")]
pub enum SensorKind {
    /// Labelled range-bearing landmarks with light-dark noise (`"range_bearing"`, SPEC §1).
    #[default]
    RangeBearing,
    /// Labelled range-only beacons (`"range_only"`).
    RangeOnly,
    /// Labelled bearing-only landmarks (`"bearing_only"`).
    BearingOnly,
    /// Range-bearing readings that do not say which landmark gave them (`"unlabelled"`).
    Unlabelled,
    /// Any other name: a sensor registered with [`super::Plugins::with_sensor`].
    Custom(String),
}

impl SensorKind {
    /// The names of the shipped kinds, as a scenario file writes them.
    pub const SHIPPED: [&'static str; 4] =
        ["range_bearing", "range_only", "bearing_only", "unlabelled"];
}

impl From<String> for SensorKind {
    fn from(name: String) -> Self {
        match name.as_str() {
            "range_bearing" => Self::RangeBearing,
            "range_only" => Self::RangeOnly,
            "bearing_only" => Self::BearingOnly,
            "unlabelled" => Self::Unlabelled,
            _ => Self::Custom(name),
        }
    }
}

impl From<SensorKind> for String {
    fn from(kind: SensorKind) -> Self {
        match kind {
            SensorKind::RangeBearing => "range_bearing".into(),
            SensorKind::RangeOnly => "range_only".into(),
            SensorKind::BearingOnly => "bearing_only".into(),
            SensorKind::Unlabelled => "unlabelled".into(),
            SensorKind::Custom(name) => name,
        }
    }
}

/// `belief.estimator`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    /// Particle of highest kernel density.
    Map,
    /// Weighted mean.
    Mean,
}

/// `belief.initial[].kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ComponentKindSpec {
    /// Gaussian with `mean`, `std`.
    #[default]
    Gaussian,
    /// Uniform box with `low`, `high`.
    Uniform,
}

/// `sensor.info_aggregation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AggregationKind {
    /// Sum over landmarks (the paper's).
    #[default]
    Sum,
    /// Smooth minimum.
    Softmin,
}
