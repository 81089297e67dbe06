//! The planner (SPEC §3): the optimisation problem, its cost terms, the solver.

pub mod barrier;
pub mod problem;
pub mod solver;

pub use barrier::{BarrierEllipse, BarrierSettings};
pub use problem::{evaluate, BodyBall, CostBreakdown, Problem, Workspace};
pub use solver::{solve, SolveReport, SolveStatus, SolverCache, SolverSettings};
