//! # slap — Non-Gaussian SLAP
//!
//! Simultaneous localization and planning under non-Gaussian uncertainty, after
//! Rafieisakhaei, Chakravorty and Kumar. A robot starts from a particle belief and plans, at
//! every control step (receding horizon), the controls `u_{t'..t'+K−1}` that minimise
//!
//! ```text
//! J(u) = Σ_{t=t'+1}^{t'+K} [ λ_I·tr(W(x̂_t) S_t) + u_{t−1}ᵀ V u_{t−1} + cost_obst(x̂_{t−1}, x̂_t) ]
//! s.t.   x̂_{t+1} = f(x̂_t, u_t),   x̂_{t'+K} = x_g,   u_t ∈ U (saturation)
//! ```
//!
//! where `S_t` is the second moment of the particle deviations propagated along the nominal
//! trajectory and `W = Hᵀ R H` the observation-space weight of the paper's Lemma 1: the plan
//! compresses the bundle of predicted observation particles (it visits landmarks) while it
//! reaches the goal with little effort. The formulation, with every open choice fixed, is
//! `docs/SPEC.md`; the deviations are in `docs/deviations.md`.
//!
//! ## A scenario in code, run, and its record
//!
//! A scenario is what a TOML file holds ([`scenario::spec`]); constructors fill every key a
//! user does not care about with a documented default, and the spec writes itself back as a
//! file `slap run` reads:
//!
//! ```
//! use slap::scenario::spec::{LandmarkSpec, ObstacleSpec};
//! use slap::scenario::ScenarioSpec;
//!
//! let mut spec = ScenarioSpec::point_robot("walkthrough", [0.0, 0.0], [2.0, 1.0]);
//! spec.landmarks.push(LandmarkSpec { position: [2.2, -0.3] });
//! spec.obstacles.push(ObstacleSpec::polygon(vec![[0.9, 0.2], [1.2, 0.2], [1.2, 0.7], [0.9, 0.7]]));
//! spec.planner.info_weight = 5.0;          // λ_I: how much localisation is worth
//! let toml = spec.to_toml()?;              // save it, edit it, `slap run` it
//! let scenario = spec.validate()?;         // every value checked; errors name the key
//!
//! let run = slap::sim::run(&scenario, 7)?; // the closed loop, seed 7
//! let s = &run.summary;
//! assert_eq!(s.collisions, 0);
//! println!(
//!     "success {} after {} steps: {:.2} m from the goal, estimation error {:.3} m",
//!     s.success, s.steps, s.distance_to_goal, s.estimation_error
//! );
//! // Per step: the truth, the estimate, a subsample of the particles, the plan.
//! let first = &run.steps[0];
//! assert_eq!(first.true_state, vec![0.0, 0.0]);
//! assert!(first.plan.as_ref().is_some_and(|p| p.horizon > 0));
//! # let _ = toml;
//! # Ok::<(), slap::Error>(())
//! ```
//!
//! ## The agent on its own
//!
//! The closed loop is an [`controller::Agent`] (the [`controller::Controller`]: belief,
//! planner, tracker; never the true state) between decisions and observations, and an
//! environment that is either [`sim::Environment`] or a real robot:
//!
//! ```
//! use slap::controller::{Agent, Controller};
//! use slap::model::{Readings, Sensor};
//!
//! let scenario = slap::scenario::load(std::path::Path::new("scenarios/convex.toml"))?;
//! let mut ctl = Controller::new(&scenario, 1)?;
//! let decision = ctl.act(0.0)?;                    // u_0 and the plan behind it
//! let plan = decision.summary.as_ref().expect("a plan");
//! assert_eq!(plan.trajectory.len(), plan.horizon + 1);
//! let mut z = vec![0.0; scenario.sensor.dim_z()];  // the robot's reading after u_0
//! scenario.sensor.observe(&[0.1, 0.1], &mut z);
//! ctl.observe(&decision.control, &Readings::all(z))?;
//! println!("estimate {:?}, P(goal) {:.3}", ctl.estimate(), ctl.goal_probability());
//! # Ok::<(), slap::Error>(())
//! ```
//!
//! ## Modules
//!
//! They mirror the method, in layer order (each uses only those before it,
//! `ARCHITECTURE.md`, checked by `tests/integration/layers.rs`): [`model`] (motion and sensing,
//! [`model::MotionModel`], [`model::Sensor`], the body) and [`geometry`] (polygons, MVEE
//! ellipses); [`error`] and [`files`] (atomic writes); [`belief`] (particles, the filter,
//! estimators) and [`planner`] (the optimisation problem, its solver, the homotopy
//! explorer); [`world`] (obstacles, their motion, the tracker); [`import`](mod@crate::import)
//! (Gazebo worlds and occupancy grids into obstacles); [`scenario`] (files
//! validated into runtime types, [`scenario::Plugins`] for your own models); [`controller`]
//! (the agent); [`sim`] (the simulated world, the loop, run records); [`eval`] (Monte
//! Carlo, statistics, comparisons); [`output`] (JSON, HTML, plots with the `plots`
//! feature); [`protocol`] (the JSON-lines protocol of `slap serve`). The command-line program (`src/bin/slap/`: its commands, the `slap bench`
//! timing suite) is built on these modules and is not part of the library. Errors are one
//! type, [`Error`], that names the file, key or quantity involved.
//!
//! Cargo features: `cli` (default; the `slap` program, progress bars, `plots` and `mcap`),
//! `plots` (SVG/PNG figures) and `mcap` (MCAP recordings for Foxglove). `default-features =
//! false` builds the library alone.
//!
//! ## Public items
//!
//! What a library user reaches, by module; everything else is private or `pub(crate)`.
//! `tests/integration/public_items.rs` fails when a module exports a name this list lacks, or the list
//! names one the module does not export. Two items are public only for the binary's
//! `slap bench` timing suite, hidden from these docs and outside any compatibility promise:
//! `planner::derivatives` and `planner::terminal_from_last_rollout`.
//!
//! - [`model`] — [`Holonomic2d`](model::Holonomic2d), [`Association`](model::Association),
//!   [`LandmarkSensor`](model::LandmarkSensor), [`ReadingKind`](model::ReadingKind),
//!   [`MAX_LANDMARK_SENSOR_STATE`](model::MAX_LANDMARK_SENSOR_STATE),
//!   [`Mecanum`](model::Mecanum), [`MecanumGeometry`](model::MecanumGeometry),
//!   [`InfoAggregation`](model::InfoAggregation), [`Landmark`](model::Landmark),
//!   [`NoiseGrowth`](model::NoiseGrowth), [`RangeBearing`](model::RangeBearing),
//!   [`Visibility`](model::Visibility), [`check`](model::check),
//!   [`Footprint`](model::Footprint), [`Saturation`](model::Saturation),
//!   [`MotionModel`](model::MotionModel), [`Sensor`](model::Sensor),
//!   [`LikelihoodTerms`](model::LikelihoodTerms),
//!   [`OUTLIER_HALF_WIDTH`](model::OUTLIER_HALF_WIDTH), [`Readings`](model::Readings),
//!   [`INFO_HESSIAN_STEP`](model::INFO_HESSIAN_STEP), [`HALF_LN_2PI`](model::HALF_LN_2PI),
//!   [`wrap_angle`](model::wrap_angle)
//! - [`geometry`] — [`cover`](geometry::cover), [`Cover`](geometry::Cover),
//!   [`CoverQuality`](geometry::CoverQuality), [`CoverSettings`](geometry::CoverSettings),
//!   [`DEFAULT_COVER_EXCESS`](geometry::DEFAULT_COVER_EXCESS),
//!   [`DEFAULT_COVER_MAX_ELLIPSES`](geometry::DEFAULT_COVER_MAX_ELLIPSES),
//!   [`DEFAULT_COVER_RATIO`](geometry::DEFAULT_COVER_RATIO),
//!   [`convex_pieces`](geometry::convex_pieces), [`is_convex`](geometry::is_convex),
//!   [`ring_area`](geometry::ring_area), [`Axes`](geometry::Axes),
//!   [`Ellipse`](geometry::Ellipse), [`GridObstacles`](geometry::GridObstacles),
//!   [`OccupancyGrid`](geometry::OccupancyGrid), [`convex_hull`](geometry::convex_hull),
//!   [`inflate`](geometry::inflate), [`DEFAULT_INFLATE_K`](geometry::DEFAULT_INFLATE_K),
//!   [`MIN_INFLATE_K`](geometry::MIN_INFLATE_K), [`mvee`](geometry::mvee),
//!   [`obstacle_ellipse`](geometry::obstacle_ellipse), [`MveeResult`](geometry::MveeResult),
//!   [`DEFAULT_MVEE_TOL`](geometry::DEFAULT_MVEE_TOL),
//!   [`MVEE_MAX_ITERATIONS`](geometry::MVEE_MAX_ITERATIONS), [`Polygon`](geometry::Polygon),
//!   [`GeometryError`](geometry::GeometryError)
//! - [`error`] — [`Error`](error::Error), [`Result`](error::Result),
//!   [`ImportError`](error::ImportError)
//! - [`files`] — [`write_atomic`](files::write_atomic), [`write_json`](files::write_json)
//! - [`belief`] — [`EkfReport`](belief::EkfReport), [`GaussianBelief`](belief::GaussianBelief),
//!   [`estimate`](belief::estimate), [`Estimator`](belief::Estimator),
//!   [`inconsistency_chi2`](belief::inconsistency_chi2),
//!   [`FilterReport`](belief::FilterReport), [`FilterSettings`](belief::FilterSettings),
//!   [`certainty_bound`](belief::certainty_bound),
//!   [`certainty_bound_along`](belief::certainty_bound_along),
//!   [`BoundSource`](belief::BoundSource), [`goal_mass`](belief::goal_mass),
//!   [`isotropic_mass`](belief::isotropic_mass), [`step_variance`](belief::step_variance),
//!   [`variance_for`](belief::variance_for), [`Forecast`](belief::Forecast),
//!   [`FORECAST_PARK_STEPS`](belief::FORECAST_PARK_STEPS),
//!   [`ParticleFilter`](belief::ParticleFilter), [`UpdateOptions`](belief::UpdateOptions),
//!   [`COLLAPSE_ESS_FRACTION`](belief::COLLAPSE_ESS_FRACTION),
//!   [`INCONSISTENCY_TAIL`](belief::INCONSISTENCY_TAIL), [`Component`](belief::Component),
//!   [`ComponentKind`](belief::ComponentKind), [`InitialBelief`](belief::InitialBelief),
//!   [`kde_map_index`](belief::kde_map_index), [`map_estimate`](belief::map_estimate),
//!   [`silverman_bandwidth`](belief::silverman_bandwidth),
//!   [`KdeEvaluation`](belief::KdeEvaluation),
//!   [`Particles`](belief::Particles), [`predict`](belief::predict),
//!   [`resample_systematic`](belief::resample_systematic), [`roughen`](belief::roughen),
//!   [`regularize`](belief::regularize), [`regularize_bandwidth`](belief::regularize_bandwidth),
//!   [`log_sum_exp`](belief::log_sum_exp), [`reweight`](belief::reweight),
//!   [`reweight_robust`](belief::reweight_robust), [`ReweightReport`](belief::ReweightReport),
//!   [`DEPLETION_CHI2`](belief::DEPLETION_CHI2),
//!   [`OUTLIER_HALF_WIDTH`](belief::OUTLIER_HALF_WIDTH)
//! - [`planner`] — [`BarrierEllipse`](planner::BarrierEllipse),
//!   [`BarrierSettings`](planner::BarrierSettings),
//!   [`candidate_paths`](planner::candidate_paths),
//!   [`candidate_paths_until`](planner::candidate_paths_until),
//!   [`controls_along_path`](planner::controls_along_path), [`Candidate`](planner::Candidate),
//!   [`CandidateLabel`](planner::CandidateLabel), [`InitialPath`](planner::InitialPath),
//!   [`ObstacleIndex`](planner::ObstacleIndex),
//!   [`disambiguation_waypoints`](planner::disambiguation_waypoints),
//!   [`find_modes`](planner::find_modes), [`Mode`](planner::Mode),
//!   [`ModeAware`](planner::ModeAware), [`Modes`](planner::Modes),
//!   [`MAX_MODES`](planner::MAX_MODES), [`MIN_MODE_WEIGHT`](planner::MIN_MODE_WEIGHT),
//!   [`Obstacles`](planner::Obstacles), [`CHECK_SUBSTEPS`](planner::CHECK_SUBSTEPS),
//!   [`Plan`](planner::Plan), [`PlanRequest`](planner::PlanRequest),
//!   [`Checkpoint`](planner::Checkpoint), [`MarginSettings`](planner::MarginSettings),
//!   [`ClearanceSettings`](planner::ClearanceSettings),
//!   [`CLEARANCE_WEIGHT`](planner::CLEARANCE_WEIGHT),
//!   [`Planner`](planner::Planner), [`evaluate`](planner::evaluate),
//!   [`BodyBall`](planner::BodyBall), [`CostBreakdown`](planner::CostBreakdown),
//!   [`Problem`](planner::Problem), [`Workspace`](planner::Workspace),
//!   [`HorizonMode`](planner::HorizonMode), [`PlannerSettings`](planner::PlannerSettings),
//!   [`SolverMethod`](planner::SolverMethod), [`SolverSettings`](planner::SolverSettings),
//!   [`TIME_BUDGET_FRACTION`](planner::TIME_BUDGET_FRACTION),
//!   [`LOCALISE_MARGIN`](planner::LOCALISE_MARGIN),
//!   [`CLOUD_GUARD_SHARE`](planner::CLOUD_GUARD_SHARE),
//!   [`CLOUD_GUARD_SPREAD`](planner::CLOUD_GUARD_SPREAD),
//!   [`solver_for`](planner::solver_for), [`NewtonSolver`](planner::NewtonSolver),
//!   [`PanocSolver`](planner::PanocSolver), [`SolveReport`](planner::SolveReport),
//!   [`Solver`](planner::Solver), [`Start`](planner::Start),
//!   [`PlanStatus`](planner::PlanStatus), [`homotopy`](planner::homotopy)
//! - [`world`] — [`Motion`](world::Motion), [`Obstacle`](world::Obstacle),
//!   [`Pose`](world::Pose), [`true_polygons`](world::true_polygons),
//!   [`Measurement`](world::Measurement), [`Prediction`](world::Prediction),
//!   [`Track`](world::Track), [`Tracker`](world::Tracker),
//!   [`TrackerSettings`](world::TrackerSettings), [`TrackerModel`](world::TrackerModel),
//!   [`TurnFilter`](world::TurnFilter), [`coordinated_turn`](world::coordinated_turn),
//!   [`INITIAL_TURN_PROBABILITY`](world::INITIAL_TURN_PROBABILITY),
//!   [`INITIAL_RATE_STD`](world::INITIAL_RATE_STD), [`World`](world::World),
//!   [`WorldEllipses`](world::WorldEllipses), [`COLLISION_SUBSTEPS`](world::COLLISION_SUBSTEPS)
//! - [`import`](mod@crate::import) — [`read_gazebo`](crate::import::read_gazebo),
//!   [`GazeboWorld`](crate::import::GazeboWorld),
//!   [`ImportedObstacle`](crate::import::ImportedObstacle),
//!   [`map_obstacles`](crate::import::map_obstacles), [`read_map`](crate::import::read_map),
//!   [`MapFile`](crate::import::MapFile), [`UnknownCells`](crate::import::UnknownCells),
//!   [`MAX_MAP_CELLS`](crate::import::MAX_MAP_CELLS),
//!   [`ImportError`](crate::import::ImportError)
//! - [`scenario`] — [`IN_CODE`](scenario::IN_CODE),
//!   [`check_free_path`](scenario::check_free_path),
//!   [`MAX_VERDICT_ELLIPSES`](scenario::MAX_VERDICT_ELLIPSES),
//!   [`import_scenario`](scenario::import_scenario),
//!   [`write_scenario`](scenario::write_scenario), [`ImportOptions`](scenario::ImportOptions),
//!   [`ImportReport`](scenario::ImportReport), [`ImportSource`](scenario::ImportSource),
//!   [`DEFAULT_BODY_RADIUS`](scenario::DEFAULT_BODY_RADIUS),
//!   [`IMPORT_DT`](scenario::IMPORT_DT), [`IMPORT_BARRIER_M`](scenario::IMPORT_BARRIER_M),
//!   [`IMPORT_AXIS_WEIGHT`](scenario::IMPORT_AXIS_WEIGHT),
//!   [`IMPORT_REACH`](scenario::IMPORT_REACH), [`MAX_COVER_ELLIPSES`](scenario::MAX_COVER_ELLIPSES),
//!   [`MAX_MAP_OBSTACLES`](scenario::MAX_MAP_OBSTACLES),
//!   [`MAX_OBSTACLES`](scenario::MAX_OBSTACLES), [`ModelFactory`](scenario::ModelFactory),
//!   [`Plugins`](scenario::Plugins), [`SensorContext`](scenario::SensorContext),
//!   [`SensorFactory`](scenario::SensorFactory), [`ScenarioSpec`](scenario::ScenarioSpec),
//!   [`validate`](scenario::validate), [`validate_with`](scenario::validate_with),
//!   [`MAX_BARRIER_POINTS`](scenario::MAX_BARRIER_POINTS),
//!   [`MAX_BARRIER_Q`](scenario::MAX_BARRIER_Q), [`MAX_COORDINATE`](scenario::MAX_COORDINATE),
//!   [`MAX_HOMOTOPY_CLASSES`](scenario::MAX_HOMOTOPY_CLASSES),
//!   [`MAX_HORIZON`](scenario::MAX_HORIZON), [`MAX_PLAN_THREADS`](scenario::MAX_PLAN_THREADS),
//!   [`MAX_INNER_ITERATIONS`](scenario::MAX_INNER_ITERATIONS),
//!   [`MAX_LANDMARKS`](scenario::MAX_LANDMARKS),
//!   [`MAX_LBFGS_MEMORY`](scenario::MAX_LBFGS_MEMORY),
//!   [`MAX_MARGIN`](scenario::MAX_MARGIN),
//!   [`MAX_MARGIN_LEVELS`](scenario::MAX_MARGIN_LEVELS),
//!   [`MAX_OUTER_ITERATIONS`](scenario::MAX_OUTER_ITERATIONS),
//!   [`MAX_PARTICLES`](scenario::MAX_PARTICLES),
//!   [`MAX_POLYGON_VERTICES`](scenario::MAX_POLYGON_VERTICES),
//!   [`MAX_STEPS`](scenario::MAX_STEPS),
//!   [`PLUGIN_DERIVATIVE_TOLERANCE`](scenario::PLUGIN_DERIVATIVE_TOLERANCE),
//!   [`warnings`](scenario::warnings), [`warnings_given`](scenario::warnings_given),
//!   [`Warning`](scenario::Warning),
//!   [`WARN_BEARING_SIGMA0_ABOVE`](scenario::WARN_BEARING_SIGMA0_ABOVE),
//!   [`WARN_DT_ABOVE`](scenario::WARN_DT_ABOVE),
//!   [`WARN_PARTICLES_BELOW`](scenario::WARN_PARTICLES_BELOW), [`certify`](scenario::certify),
//!   [`faults`](scenario::faults),
//!   [`generate`](scenario::generate), [`spec`](scenario::spec),
//!   [`Scenario`](scenario::Scenario), [`MarginLayer`](scenario::MarginLayer),
//!   [`LayerRef`](scenario::LayerRef), [`Robot`](scenario::Robot),
//!   [`BeliefConfig`](scenario::BeliefConfig), [`ModeSettings`](scenario::ModeSettings),
//!   [`Goal`](scenario::Goal), [`DEFAULT_SETTLE_RISE`](scenario::DEFAULT_SETTLE_RISE),
//!   [`load`](scenario::load), [`load_with`](scenario::load_with),
//!   [`from_bytes`](scenario::from_bytes), [`from_toml`](scenario::from_toml),
//!   [`parse`](scenario::parse)
//! - [`controller`] — [`arrival_overdue`](controller::arrival_overdue),
//!   [`check_finite`](controller::check_finite), [`Controller`](controller::Controller),
//!   [`PolicyKind`](controller::PolicyKind), [`Variant`](controller::Variant),
//!   [`EXPLORE_BUDGET_SHARE`](controller::EXPLORE_BUDGET_SHARE),
//!   [`MARGIN_BUDGET_SHARE`](controller::MARGIN_BUDGET_SHARE),
//!   [`GOAL_PROGRESS`](controller::GOAL_PROGRESS),
//!   [`MAX_CONSECUTIVE_PLANNER_FAILURES`](controller::MAX_CONSECUTIVE_PLANNER_FAILURES),
//!   [`MIN_OVERDUE_HORIZON`](controller::MIN_OVERDUE_HORIZON),
//!   [`PARKED_PATIENCE`](controller::PARKED_PATIENCE),
//!   [`CLOUD_PROGRESS`](controller::CLOUD_PROGRESS),
//!   [`CLOUD_PATIENCE`](controller::CLOUD_PATIENCE),
//!   [`initial_particles`](controller::initial_particles),
//!   [`subsample`](controller::subsample), [`Belief`](controller::Belief),
//!   [`BeliefKind`](controller::BeliefKind), [`Decision`](controller::Decision),
//!   [`Hold`](controller::Hold), [`Observed`](controller::Observed),
//!   [`PlanSummary`](controller::PlanSummary), [`Status`](controller::Status),
//!   [`first_plan`](controller::first_plan), [`FirstPlanInput`](controller::FirstPlanInput),
//!   [`scale_into`](controller::scale_into),
//!   [`ShortestPathController`](controller::ShortestPathController),
//!   [`TrackingStep`](controller::TrackingStep), [`streams`](controller::streams),
//!   [`Agent`](controller::Agent)
//! - [`sim`] — [`sense`](sim::sense), [`true_start`](sim::true_start),
//!   [`true_step`](sim::true_step), [`Environment`](sim::Environment), [`Motion`](sim::Motion),
//!   [`FaultSettings`](sim::FaultSettings), [`Faults`](sim::Faults),
//!   [`BudgetCounts`](sim::BudgetCounts), [`FaultCounts`](sim::FaultCounts),
//!   [`RunRecord`](sim::RunRecord),
//!   [`RunSummary`](sim::RunSummary), [`StepPlan`](sim::StepPlan),
//!   [`StepRecord`](sim::StepRecord), [`StopReason`](sim::StopReason),
//!   [`TimeStats`](sim::TimeStats), [`DISAMBIGUATED_WEIGHT`](sim::DISAMBIGUATED_WEIGHT),
//!   [`record`](fn@sim::record), [`run`](sim::run), [`run_observed`](sim::run_observed),
//!   [`run_variant`](sim::run_variant), [`simulate`](sim::simulate),
//!   [`world_record`](sim::world_record), [`Observer`](sim::Observer),
//!   [`Recorder`](sim::Recorder), [`Simulation`](sim::Simulation), [`faults`](sim::faults)
//! - [`eval`] — [`compare`](eval::compare), [`mcnemar_exact`](eval::mcnemar_exact),
//!   [`CompareOptions`](eval::CompareOptions), [`Comparison`](eval::Comparison),
//!   [`Paired`](eval::Paired), [`PlannerRow`](eval::PlannerRow),
//!   [`merge_runs`](eval::merge_runs), [`monte_carlo`](eval::monte_carlo),
//!   [`monte_carlo_resuming`](eval::monte_carlo_resuming),
//!   [`read_resumable`](eval::read_resumable), [`read_runs`](eval::read_runs),
//!   [`scenario_hash`](eval::scenario_hash), [`summarize`](eval::summarize),
//!   [`Experiment`](eval::Experiment), [`McOptions`](eval::McOptions),
//!   [`McProvenance`](eval::McProvenance), [`McResult`](eval::McResult),
//!   [`McSettings`](eval::McSettings), [`McSummary`](eval::McSummary),
//!   [`McTiming`](eval::McTiming), [`PlannerChoice`](eval::PlannerChoice),
//!   [`Resumed`](eval::Resumed), [`RunLine`](eval::RunLine), [`RunOutcome`](eval::RunOutcome),
//!   [`Shard`](eval::Shard), [`StopCounts`](eval::StopCounts), [`StopKind`](eval::StopKind),
//!   [`RUNS_FILE`](eval::RUNS_FILE), [`Provenance`](eval::Provenance),
//!   [`run_seed`](eval::run_seed), [`stats`](eval::stats)
//! - [`output`] — [`charts`](output::charts), [`compare`](output::compare),
//!   [`html`](output::html), [`mcap`](output::mcap), [`plot`](output::plot)
//! - [`protocol`] — [`Session`](protocol::Session), [`ErrorCode`](protocol::ErrorCode),
//!   [`WireError`](protocol::WireError), [`wire`](protocol::wire),
//!   [`PROTOCOL`](protocol::PROTOCOL), [`PROTOCOL_VERSION`](protocol::PROTOCOL_VERSION),
//!   [`REQUESTS`](protocol::REQUESTS), [`MAX_REQUEST_BYTES`](protocol::MAX_REQUEST_BYTES),
//!   [`too_large_line`](protocol::too_large_line)

#![forbid(unsafe_code)]
// The Public items list spells every link target out, also where rustdoc could infer it.
#![allow(rustdoc::redundant_explicit_links)]
#![warn(missing_docs)]
// No `unwrap`/`expect`/`panic!` in library code: what a user's data reaches returns typed
// errors (unit tests may unwrap). Indexing is not linted crate-wide (hundreds of provably
// in-bounds uses in the numerical kernels); tests/integration/fuzz.rs is the check there.
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::todo,
        clippy::unimplemented,
        clippy::unreachable
    )
)]

pub mod belief;
pub mod controller;
pub mod error;
pub mod eval;
pub mod files;
pub mod geometry;
pub mod import;
pub mod model;
pub mod output;
pub mod planner;
pub mod protocol;
pub mod scenario;
pub mod sim;
pub mod world;

pub use error::{Error, Result};
/// The linear-algebra crate of slap's public types (`DMatrix` in the model traits).
pub use nalgebra;
/// The TOML crate of [`scenario::spec`] (registered models read `toml::Table` parameters).
pub use toml;
