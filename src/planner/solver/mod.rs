//! The optimiser of the planning problem, behind the [`Solver`] trait: minimise `J(u)`
//! subject to the terminal equality `F1(u) = x̂_K − x_g = 0` and the per-step saturation,
//! from a starting point, and report how it went.
//!
//! - [`NewtonSolver`] (the default): a structure-exploiting interior-point Newton method
//!   (`newton.rs`: the loop; `riccati.rs`: the O(K) step and the adjoint; `interior.rs`: the
//!   saturation's interior-point operations; `line_search.rs`: the globalisation), with an
//!   optional PANOC restart when it ends without a usable plan.
//! - [`PanocSolver`] (`panoc.rs`): OpEn's ALM + PANOC, first order.
//!
//! Both end with the same Gauss–Newton polish of the terminal constraint (`polish.rs`).
//! Cost, gradient, `F1` and `JF1ᵀ d` are the exact functions of [`super::problem`]; no finite
//! differences enter a gradient or a stopping test (see `docs/solver.md` for the one
//! differenced second derivative in the Newton matrix).

mod interior;
mod line_search;
mod newton;
mod panoc;
mod polish;
mod riccati;

pub use newton::NewtonSolver;
pub use panoc::PanocSolver;

use super::problem::{Problem, Workspace};
use super::settings::{SolverMethod, SolverSettings};
use super::status::PlanStatus;
use crate::Result;
use std::time::{Duration, Instant};

/// Where a solve starts: the controls (flat, `K n_u`; overwritten by the solution) and the
/// terminal multipliers `ν` (length = goal components; zeros for a cold start).
#[derive(Debug, Clone, PartialEq)]
pub struct Start {
    /// Controls `u_0..u_{K−1}`, flat.
    pub controls: Vec<f64>,
    /// Initial terminal multipliers.
    pub multipliers: Vec<f64>,
}

impl Start {
    /// A cold start from `controls` (zero multipliers for `n_goal` terminal constraints).
    pub fn cold(controls: Vec<f64>, n_goal: usize) -> Self {
        Self {
            controls,
            multipliers: vec![0.0; n_goal],
        }
    }
}

/// An optimiser of the planning problem (SPEC §3).
pub trait Solver {
    /// Solves `problem` from `start`, overwriting `start.controls` with the solution (projected
    /// onto the saturation set, terminal constraint polished). Past `deadline` (or the
    /// solver's own per-solve time limit) the solve stops at the next iteration boundary with
    /// [`PlanStatus::TimeLimit`].
    ///
    /// # Errors
    /// [`crate::Error::NonFinite`] if a cost or gradient evaluation is not finite at an
    /// accepted iterate, [`crate::Error::Solver`] for other optimiser failures.
    fn solve(
        &mut self,
        problem: &Problem,
        start: &mut Start,
        deadline: Option<Instant>,
    ) -> Result<SolveReport>;
}

/// The solver `settings.method` names.
pub fn solver_for(settings: &SolverSettings) -> Box<dyn Solver + Send> {
    match settings.method {
        SolverMethod::Newton => Box::new(NewtonSolver::new(*settings)),
        SolverMethod::Panoc => Box::new(PanocSolver::new(*settings)),
    }
}

/// What a solve reports.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SolveReport {
    /// Exit status: `Converged`, `IterationLimit`, `TimeLimit`, `Stalled` or
    /// `NoAcceptableStep`.
    pub status: PlanStatus,
    /// The optimiser that produced the result (PANOC after a Newton fallback).
    pub method: SolverMethod,
    /// Newton iterations spent before a fallback to PANOC (0 otherwise).
    pub newton_iterations_before_fallback: usize,
    /// ALM outer iterations (PANOC), or barrier parameters used (Newton).
    pub outer_iterations: usize,
    /// PANOC iterations, all outer iterations together, or Newton iterations.
    pub inner_iterations: usize,
    /// Cost evaluations (Newton: stage-derivative evaluations plus line-search trials;
    /// PANOC: not counted, 0).
    pub evaluations: usize,
    /// Wall-clock time of the solve including the polish (ms).
    pub solve_time_ms: f64,
    /// Lagrange multipliers of the terminal constraint (for warm starts).
    pub multipliers: Vec<f64>,
    /// `‖x̂_K − x_g‖` over the goal components after the polish.
    pub terminal_residual: f64,
    /// Largest saturation violation over all steps.
    pub max_saturation_violation: f64,
}

/// The earlier of `deadline` and `t0 + ms`.
fn earliest(deadline: Option<Instant>, ms: Option<f64>, t0: Instant) -> Option<Instant> {
    let own = ms.map(|ms| t0 + Duration::from_secs_f64(ms.max(0.0) / 1e3));
    match (deadline, own) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// Polishes the terminal constraint and assembles the report.
#[allow(clippy::too_many_arguments)]
fn report(
    p: &Problem,
    u: &mut [f64],
    ws: &mut Workspace,
    t0: Instant,
    status: PlanStatus,
    method: SolverMethod,
    (outer, inner, evaluations): (usize, usize, usize),
    multipliers: Vec<f64>,
) -> SolveReport {
    let nu = p.nu();
    let sat = p.model.saturation();
    let terminal = polish::polish_terminal(p, u, ws);
    let max_sat = (0..p.horizon)
        .map(|t| sat.violation(&u[t * nu..(t + 1) * nu]))
        .fold(0.0, f64::max);
    SolveReport {
        status,
        method,
        newton_iterations_before_fallback: 0,
        outer_iterations: outer,
        inner_iterations: inner,
        evaluations,
        solve_time_ms: t0.elapsed().as_secs_f64() * 1e3,
        multipliers,
        terminal_residual: terminal,
        max_saturation_violation: max_sat,
    }
}
