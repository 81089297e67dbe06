//! The planner (SPEC §3): the optimisation problem, its cost terms, the solver, the
//! homotopy explorer and the policy that puts them together.

pub mod barrier;
pub mod homotopy;
pub mod newton;
pub mod plan;
pub mod problem;
pub mod settings;
pub mod solver;

pub use barrier::{BarrierEllipse, BarrierSettings};
pub use plan::{
    candidate_paths, controls_along_path, select, Candidate, InitialPath, Plan, PlanRequest,
    PlanStatus, Planner,
};
pub use problem::{
    evaluate, stage_derivatives, BodyBall, CostBreakdown, Problem, StageDerivatives, Workspace,
};
pub use settings::{HorizonMode, PlannerSettings};
pub use solver::{solve, SolveReport, SolveStatus, SolverCache, SolverMethod, SolverSettings};
