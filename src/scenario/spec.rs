//! The scenario file as written by a user (TOML, `deny_unknown_fields`). These types are
//! user data; [`super::validate`] turns them into runtime types. Keys are documented in
//! `docs/scenario-format.md`.

use serde::Deserialize;

/// A whole scenario file.
#[derive(Debug, Clone, Deserialize)]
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
    #[serde(default)]
    pub landmarks: Vec<LandmarkSpec>,
    /// Obstacles (polygons).
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// The map the obstacles come from, and how they are covered by ellipses.
    pub world: Option<WorldSpec>,
    /// Planner.
    pub planner: PlannerSpec,
    /// The obstacle tracker (moving or appearing obstacles).
    pub tracker: Option<TrackerSpec>,
    /// What a run record keeps.
    #[serde(default)]
    pub output: OutputSpec,
    /// Faults injected into the closed loop (`docs/scenario-format.md`, `[faults]`).
    pub faults: Option<FaultsSpec>,
}

/// `[faults]`: faults injected into the closed loop. Times in seconds; a window
/// `[start, end)` covers the steps `t` with `start ≤ t·dt < end`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultsSpec {
    /// `[[faults.dropout]]`: landmarks give nothing in a window.
    #[serde(default)]
    pub dropout: Vec<DropoutSpec>,
    /// `[faults.outliers]`: readings replaced by garbage.
    pub outliers: Option<OutliersSpec>,
    /// `[[faults.kidnap]]`: the true state jumps.
    #[serde(default)]
    pub kidnap: Vec<KidnapSpec>,
    /// `[[faults.depletion]]`: every likelihood underflows at a time.
    #[serde(default)]
    pub depletion: Vec<AtSpec>,
    /// `[[faults.track_loss]]`: the tracker gets no measurement of an obstacle in a window.
    #[serde(default)]
    pub track_loss: Vec<TrackLossSpec>,
    /// `[[faults.planner_failure]]`: every plan in a window fails.
    #[serde(default)]
    pub planner_failure: Vec<WindowSpec>,
}

/// A time window `[start, end)` (s).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindowSpec {
    /// Start (s).
    pub start: f64,
    /// End (s), exclusive.
    pub end: f64,
}

/// `[[faults.dropout]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DropoutSpec {
    /// Start (s).
    pub start: f64,
    /// End (s), exclusive.
    pub end: f64,
    /// Landmark indices; absent: every landmark.
    pub landmarks: Option<Vec<usize>>,
}

/// `[faults.outliers]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutliersSpec {
    /// Probability that a visible reading is replaced by garbage.
    pub probability: f64,
    /// Largest garbage range (m). Default 10.
    pub max_range: Option<f64>,
    /// Start (s). Default 0.
    pub start: Option<f64>,
    /// End (s), exclusive. Default: the whole run.
    pub end: Option<f64>,
}

/// `[[faults.kidnap]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KidnapSpec {
    /// Time (s).
    pub at: f64,
    /// Jump of the true state: `[dx, dy]` (m) or, for the mecanum base, `[dx, dy, dθ]`.
    pub offset: Vec<f64>,
}

/// `{ at = .. }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AtSpec {
    /// Time (s).
    pub at: f64,
}

/// `[[faults.track_loss]]`.
#[derive(Debug, Clone, Deserialize)]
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
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// `"holonomic2d"` or `"mecanum"`.
    pub model: ModelKind,
    /// True initial state.
    pub start: Vec<f64>,
    /// Process noise σ_w: one number for every component, or one per component.
    pub process_noise: Scalar,
    /// Point robot: speed bound (m/s).
    pub u_max: Option<f64>,
    /// Point robot: body radius (m), for the barrier and collisions. Default 0.
    pub radius: Option<f64>,
    /// Mecanum: wheel-speed bound (rad/s).
    pub omega_max: Option<f64>,
    /// Mecanum: wheel radius (m).
    pub wheel_radius: Option<f64>,
    /// Mecanum: half wheel-base l_x (m).
    pub half_length: Option<f64>,
    /// Mecanum: half track l_y (m).
    pub half_width: Option<f64>,
    /// Mecanum: body balls for the barrier.
    pub balls: Option<Vec<BallSpec>>,
    /// Mecanum: the true rectangular footprint `[length, width]` (m) used for collisions.
    pub footprint: Option<[f64; 2]>,
}

/// A number or a list of numbers.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum Scalar {
    /// One value for every component.
    One(f64),
    /// One value per component.
    Each(Vec<f64>),
}

/// `{ offset = .., radius = .. }`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BallSpec {
    /// Offset along the body axis (m).
    pub offset: f64,
    /// Radius (m).
    pub radius: f64,
}

/// `[belief]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeliefSpec {
    /// Number of particles N.
    pub particles: usize,
    /// Mixture components (one = a single Gaussian or box).
    pub initial: Vec<ComponentSpec>,
    /// Resample when ESS < threshold·N. Default 0.5.
    pub resample_threshold: Option<f64>,
    /// `"map"` (default, KDE mode) or `"mean"`.
    pub estimator: Option<EstimatorKind>,
    /// Probability that a reading is garbage (heavy-tailed likelihood). Default 0.
    pub outlier_probability: Option<f64>,
    /// Roughening constant K after a depletion. Default 0 (off).
    pub roughening: Option<f64>,
    /// Fraction of particles injected when no particle explains a reading. Default 0 (off).
    pub injection_fraction: Option<f64>,
    /// `[[x_min, y_min], [x_max, y_max]]` for injected positions. Default: the bounding box
    /// of the start, the goal and the landmarks, grown by 1 m.
    pub injection_region: Option<[[f64; 2]; 2]>,
}

/// `[[belief.initial]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComponentSpec {
    /// Mixture weight; weights sum to 1.
    #[serde(default = "one")]
    pub weight: f64,
    /// `"gaussian"` (default) or `"uniform"`.
    #[serde(default)]
    pub kind: ComponentKindSpec,
    /// Gaussian mean.
    pub mean: Option<Vec<f64>>,
    /// Gaussian standard deviation per component.
    pub std: Option<Vec<f64>>,
    /// Uniform lower corner.
    pub low: Option<Vec<f64>>,
    /// Uniform upper corner.
    pub high: Option<Vec<f64>>,
}

fn one() -> f64 {
    1.0
}

/// `[goal]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalSpec {
    /// Goal state (the first components of the state; 2 = position only).
    pub state: Vec<f64>,
    /// Goal region radius r (m).
    pub radius: f64,
    /// Stop when P(‖p − p_g‖ ≤ r) exceeds this.
    pub probability: f64,
}

/// `[sensor]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Range noise growth.
    pub range: NoiseSpec,
    /// Bearing noise growth.
    pub bearing: NoiseSpec,
    /// Landmarks beyond this give nothing (m).
    pub max_range: Option<f64>,
    /// `"sum"` (default, the paper's) or `"softmin"`.
    #[serde(default)]
    pub info_aggregation: AggregationKind,
    /// Softmin temperature τ (cost units). Default 0.1.
    pub softmin_temperature: Option<f64>,
}

/// `{ sigma0 = .., kappa = .. }`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// σ_0.
    pub sigma0: f64,
    /// κ.
    pub kappa: f64,
}

/// `[[landmarks]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LandmarkSpec {
    /// `[x, y]` (m).
    pub position: [f64; 2],
}

/// `[[obstacles]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Optional name (default `obstacle_<i>`).
    pub name: Option<String>,
    /// Vertices `[[x, y], …]` (m), the pose at `t = 0` for a constant-velocity motion.
    pub polygon: Vec<[f64; 2]>,
    /// How it moves; absent: static.
    pub motion: Option<MotionSpec>,
    /// Time it appears (s); absent: there from the start.
    pub appears_at: Option<f64>,
}

/// `[world]`: obstacles from a map file (added to `[[obstacles]]`) and the bounds on every
/// obstacle's cover by ellipses (`docs/scenario-format.md`, `docs/geometry.md`).
#[derive(Debug, Clone, Default, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSpec {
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
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSpec {
    /// `"constant_velocity"`, `"spiral"` or `"path"`.
    pub kind: MotionKindSpec,
    /// Constant velocity: `[v_x, v_y]` at `t = 0` (m/s).
    pub velocity: Option<[f64; 2]>,
    /// Constant velocity: turn rate of the velocity and the shape (rad/s). Default 0.
    pub turn_rate: Option<f64>,
    /// Spiral: centre (m).
    pub centre: Option<[f64; 2]>,
    /// Spiral: radius at `t = 0` (m).
    pub radius: Option<f64>,
    /// Spiral: growth of the radius (m/s). Default 0.
    pub radial_rate: Option<f64>,
    /// Spiral: angular speed (rad/s).
    pub angular_rate: Option<f64>,
    /// Spiral: angle at `t = 0` (rad). Default 0.
    pub phase: Option<f64>,
    /// Path: `[[t, x, y], …]` (s, m), times strictly increasing.
    pub waypoints: Option<Vec<[f64; 3]>>,
}

/// `obstacles[i].motion.kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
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
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerSpec {
    /// Standard deviation of a centroid measurement (m). Default 0.02.
    pub position_noise: Option<f64>,
    /// White-acceleration standard deviation of the CV model (m/s²). Default 0.5.
    pub process_noise: Option<f64>,
    /// Standard deviation of an orientation measurement (rad). Default 0.02.
    pub angle_noise: Option<f64>,
    /// White angular-acceleration standard deviation (rad/s²). Default 0.5.
    pub angle_process_noise: Option<f64>,
}

/// `[planner]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerSpec {
    /// Horizon K (steps).
    pub horizon: usize,
    /// K_min of the shrinking mode.
    pub min_horizon: Option<usize>,
    /// `"shrinking"` (default) or `"receding"`.
    #[serde(default)]
    pub horizon_mode: crate::planner::HorizonMode,
    /// λ_I.
    pub info_weight: f64,
    /// Diagonal of V.
    pub effort_weight: Vec<f64>,
    /// Homotopy classes k.
    pub homotopy_classes: Option<usize>,
    /// Class-switch hysteresis factor (≤ 1).
    pub hysteresis: Option<f64>,
    /// Terminal tolerance.
    pub goal_tolerance: Option<f64>,
    /// Barrier constants.
    pub barrier: Option<BarrierSpec>,
    /// Solver settings.
    pub solver: Option<SolverSpec>,
}

/// `[planner.barrier]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BarrierSpec {
    /// M.
    #[serde(rename = "M")]
    pub m: Option<f64>,
    /// q.
    pub q: Option<f64>,
    /// m (axis segments).
    pub axis_points: Option<usize>,
    /// n_s.
    pub line_samples: Option<usize>,
    /// ε (m).
    pub eps: Option<f64>,
    /// Weight of the axis term.
    pub axis_weight: Option<f64>,
    /// Inflation polygon vertex count k (≥ 8).
    pub inflate_k: Option<usize>,
    /// MVEE tolerance.
    pub mvee_tolerance: Option<f64>,
}

/// `[planner.solver]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    /// Inner tolerance.
    pub tolerance: Option<f64>,
    /// Terminal constraint tolerance in the ALM.
    pub constraint_tolerance: Option<f64>,
    /// ALM outer iterations.
    pub max_outer_iterations: Option<usize>,
    /// PANOC iterations per outer iteration.
    pub max_inner_iterations: Option<usize>,
    /// L-BFGS memory.
    pub lbfgs_memory: Option<usize>,
    /// Time limit per solve (ms).
    pub max_time_ms: Option<f64>,
    /// Time limit of the PANOC fallback after a failed Newton solve (ms). Default: none.
    pub fallback_time_ms: Option<f64>,
    /// ALM outer iterations of the PANOC fallback. Default 20.
    pub fallback_max_outer_iterations: Option<usize>,
    /// PANOC iterations per outer iteration of the fallback. Default 500.
    pub fallback_max_inner_iterations: Option<usize>,
}

/// `[output]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Particles kept per step in the run record (evenly strided). Default 200.
    pub max_particles: Option<usize>,
}

/// `robot.model`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// Point robot.
    Holonomic2d,
    /// Mecanum base (KUKA youBot).
    Mecanum,
}

/// `belief.estimator`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    /// Particle of highest kernel density.
    Map,
    /// Weighted mean.
    Mean,
}

/// `belief.initial[].kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ComponentKindSpec {
    /// Gaussian with `mean`, `std`.
    #[default]
    Gaussian,
    /// Uniform box with `low`, `high`.
    Uniform,
}

/// `sensor.info_aggregation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AggregationKind {
    /// Sum over landmarks (the paper's).
    #[default]
    Sum,
    /// Smooth minimum.
    Softmin,
}
