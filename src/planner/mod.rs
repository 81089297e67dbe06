//! The planner (SPEC §3): the optimisation problem, its cost terms, the solver, the
//! homotopy explorer and the policy that puts them together.
//!
//! One concept per file, the modules private, the items a library user needs re-exported here:
//!
//! - `problem.rs`: [`Problem`] `J(u)`, its rollout and exact adjoint gradient ([`evaluate`]),
//!   the terminal constraint; `barrier.rs`: the obstacle barrier (OBF) and its line integral
//!   ([`BarrierSettings`], [`BarrierEllipse`]); `obstacles.rs`: the ellipse frames a plan
//!   shares and the dense collision check ([`Obstacles`]); `index.rs`: their spatial index
//!   ([`ObstacleIndex`]); `derivatives.rs`: the second-order stage data for Newton.
//! - `solver/`: the [`Solver`] trait, [`NewtonSolver`] (interior point, Riccati step) and
//!   [`PanocSolver`].
//! - `candidate.rs`: initial guesses and their labels ([`CandidateLabel`]), selection;
//!   `plan.rs`: the policy [`Planner::plan`] on a [`PlanRequest`]; `status.rs`: how a solve
//!   or a plan ended ([`PlanStatus`]); `settings.rs`: [`PlannerSettings`].
//! - [`homotopy`]: visibility graph, winding-angle classes, Yen + dedupe.
//! - `modes.rs`: the mode-aware information term ([`ModeAware`], [`find_modes`],
//!   [`disambiguation_waypoints`]), entered through the sensor's information-cost hook.

mod barrier;
mod body;
mod candidate;
mod clearance;
#[cfg(test)]
pub(crate) mod fixtures;
// Public for the binary's `slap bench` timing suite (it times the stage derivatives and
// replays control files), hidden from the documentation and not part of the API.
#[doc(hidden)]
pub mod derivatives;
pub mod homotopy;
mod index;
mod modes;
mod obstacles;
mod plan;
mod problem;
mod settings;
mod solver;
mod status;

pub use barrier::{BarrierEllipse, BarrierSettings};
pub use candidate::{
    candidate_paths, candidate_paths_until, controls_along_path, Candidate, CandidateLabel,
    InitialPath,
};
pub use clearance::{ClearanceSettings, CLEARANCE_WEIGHT};
pub use index::ObstacleIndex;
pub use modes::{
    disambiguation_waypoints, find_modes, Mode, ModeAware, Modes, MAX_MODES, MIN_MODE_WEIGHT,
};
pub(crate) use obstacles::{ball_centre_at, body_in_ellipses};
pub use obstacles::{Obstacles, CHECK_SUBSTEPS};
pub use plan::{Checkpoint, Plan, PlanRequest, Planner};
#[cfg(feature = "plots")]
#[doc(hidden)]
pub use problem::terminal_from_last_rollout;
pub use problem::{evaluate, BodyBall, CostBreakdown, Problem, Workspace};
pub use settings::{
    HorizonMode, MarginSettings, PlannerSettings, SolverMethod, SolverSettings, CLOUD_GUARD_SHARE,
    CLOUD_GUARD_SPREAD, LOCALISE_MARGIN, TIME_BUDGET_FRACTION,
};
pub use solver::{solver_for, NewtonSolver, PanocSolver, SolveReport, Solver, Start};
pub use status::PlanStatus;
