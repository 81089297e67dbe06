//! The planner (SPEC §3): the optimisation problem, its cost terms, the solver, the
//! homotopy explorer and the policy that puts them together.
//!
//! - [`problem`]: the problem `J(u)`, its rollout and exact adjoint gradient, the terminal
//!   constraint; [`barrier`]: the obstacle barrier (OBF) and its line integral;
//!   [`obstacles`]: the ellipse frames a plan shares and the dense collision check;
//!   `derivatives`: the second-order stage data for Newton.
//! - [`solver`]: the [`Solver`] trait, the interior-point Newton solver and PANOC.
//! - [`candidate`]: initial guesses, their labels, selection; [`plan`]: the policy
//!   [`Planner::plan`]; [`status`]: how a solve or a plan ended.
//! - [`homotopy`]: visibility graph, winding-angle classes, Yen + dedupe.

pub mod barrier;
mod body;
pub mod candidate;
pub(crate) mod derivatives;
pub mod homotopy;
pub mod index;
pub mod obstacles;
pub mod plan;
pub mod problem;
pub mod settings;
pub mod solver;
pub mod status;

pub use barrier::{BarrierEllipse, BarrierSettings};
pub use candidate::{
    candidate_paths, controls_along_path, select, Candidate, CandidateLabel, InitialPath,
};
pub use index::ObstacleIndex;
pub use obstacles::Obstacles;
pub use plan::{enters_obstacle, Plan, PlanRequest, Planner};
pub use problem::{evaluate, BodyBall, CostBreakdown, Problem, Workspace};
pub use settings::{HorizonMode, PlannerSettings, SolverMethod, SolverSettings};
pub use solver::{solver_for, NewtonSolver, PanocSolver, SolveReport, Solver, Start};
pub use status::PlanStatus;
