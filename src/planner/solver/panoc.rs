//! OpEn's augmented Lagrangian (ALM) around PANOC (first order, L-BFGS), the original
//! solver: the terminal equality `F1(u) = x̂_K − x_g ∈ {0}` in the ALM and the saturation as
//! the set PANOC projects onto (`Ball2` per step, or a `Rectangle`). Cost, gradient, `F1` and
//! `JF1ᵀ d` are the exact functions of [`crate::planner::problem`].

use super::{report, SolveReport, Solver, Start};
use crate::model::Saturation;
use crate::planner::problem::{evaluate, rollout, terminal_residual, terminal_vjp};
use crate::planner::problem::{Problem, Workspace};
use crate::planner::settings::{SolverMethod, SolverSettings};
use crate::planner::status::PlanStatus;
use crate::{Error, Result};
use optimization_engine::alm::{
    AlmCache, AlmFactory, AlmOptimizer, AlmProblem, NO_JACOBIAN_MAPPING, NO_MAPPING,
};
use optimization_engine::constraints::{Ball2, CartesianProduct, Constraint, Rectangle, Zero};
use optimization_engine::core::ExitStatus;
use optimization_engine::panoc::PANOCCache;
use optimization_engine::{FunctionCallResult, SolverError};
use std::cell::RefCell;
use std::time::Instant;

/// Cost added at points whose trajectory enters an obstacle ellipse when the start did not:
/// far above any plan's cost, finite so OpEn keeps going.
const CROSSING_PENALTY: f64 = 1e12;

/// ALM + PANOC with its reusable memory: OpEn's ALM cache sized for `K·n_u` variables and
/// `n_goal` terminal constraints (reallocated when the problem size changes).
pub struct PanocSolver {
    settings: SolverSettings,
    cache: Option<(usize, usize, AlmCache)>,
    ws: Option<Workspace>,
}

impl PanocSolver {
    /// A PANOC solver with these settings (memory is sized on the first solve).
    pub fn new(settings: SolverSettings) -> Self {
        Self {
            settings,
            cache: None,
            ws: None,
        }
    }
}

fn solver_error(e: SolverError) -> Error {
    match e {
        SolverError::NotFiniteComputation(what) => Error::NonFinite {
            quantity: format!("planner {what}"),
            step: 0,
            value: f64::NAN,
        },
        other => Error::Solver(other.to_string()),
    }
}

impl Solver for PanocSolver {
    fn solve(
        &mut self,
        p: &Problem,
        start: &mut Start,
        deadline: Option<Instant>,
    ) -> Result<SolveReport> {
        let t0 = Instant::now();
        let deadline = super::earliest(deadline, self.settings.max_time_ms, t0);
        let (n, n1) = (p.n_decision(), p.goal.len());
        if !self
            .cache
            .as_ref()
            .is_some_and(|(cn, cn1, _)| *cn == n && *cn1 == n1)
        {
            let panoc = PANOCCache::new(n, self.settings.tolerance, self.settings.lbfgs_memory);
            self.cache = Some((n, n1, AlmCache::new(panoc, n1, 0)));
        }
        let Some((_, _, cache)) = self.cache.as_mut() else {
            return Err(Error::Solver("ALM cache allocation".into()));
        };
        let ws = Workspace::reuse(&mut self.ws, p);
        let u = &mut start.controls;
        p.project_controls(u);
        let run = Run {
            p,
            y0: &start.multipliers,
            settings: &self.settings,
            deadline,
        };
        let (status, outer, inner, multipliers) = match p.model.saturation() {
            Saturation::Ball { radius } => {
                let nu = p.nu();
                let mut set = CartesianProduct::new_with_capacity(p.horizon);
                for t in 0..p.horizon {
                    set = set.add_constraint((t + 1) * nu, Ball2::new(None, radius));
                }
                run.solve_with(u, cache, ws, set)?
            }
            Saturation::Box { limit } => {
                let (lo, hi) = (vec![-limit; n], vec![limit; n]);
                run.solve_with(u, cache, ws, Rectangle::new(Some(&lo), Some(&hi)))?
            }
        };
        Ok(report(
            p,
            u,
            ws,
            t0,
            status,
            SolverMethod::Panoc,
            (outer, inner, 0),
            multipliers,
        ))
    }
}

/// One ALM + PANOC run's inputs.
struct Run<'a, 'p> {
    p: &'a Problem<'p>,
    y0: &'a [f64],
    settings: &'a SolverSettings,
    deadline: Option<Instant>,
}

impl Run<'_, '_> {
    /// ALM + PANOC from `u` (already projected onto the saturation set `bounds`): status,
    /// outer and inner iterations, multipliers.
    fn solve_with<C: Constraint>(
        &self,
        u: &mut [f64],
        cache: &mut AlmCache,
        ws: &mut Workspace,
        bounds: C,
    ) -> Result<(PlanStatus, usize, usize, Vec<f64>)> {
        let (p, settings) = (self.p, self.settings);
        let n1 = p.goal.len();
        // Homotopy guard (as in the Newton line search): from a collision-free start, a point
        // whose trajectory enters an ellipse gets a prohibitive (finite) cost, so PANOC's line
        // search refuses it.
        rollout(p, u, ws, false);
        let guard = p.has_obstacles() && !p.trajectory_enters_obstacle(&ws.xs);
        let wsc = RefCell::new(std::mem::replace(ws, Workspace::new(0, 0, 0)));
        let f = |u: &[f64], cost: &mut f64| -> FunctionCallResult {
            let mut w = wsc.borrow_mut();
            *cost = evaluate(p, u, &mut w, None).total;
            if guard && p.trajectory_enters_obstacle(&w.xs) {
                *cost += CROSSING_PENALTY;
            }
            if cost.is_finite() {
                Ok(())
            } else {
                Err(SolverError::NotFiniteComputation("cost"))
            }
        };
        let df = |u: &[f64], grad: &mut [f64]| -> FunctionCallResult {
            evaluate(p, u, &mut wsc.borrow_mut(), Some(grad));
            if grad.iter().all(|g| g.is_finite()) {
                Ok(())
            } else {
                Err(SolverError::NotFiniteComputation("gradient"))
            }
        };
        let f1 = |u: &[f64], out: &mut [f64]| -> FunctionCallResult {
            terminal_residual(p, u, &mut wsc.borrow_mut(), out);
            Ok(())
        };
        let jf1t = |u: &[f64], d: &[f64], out: &mut [f64]| -> FunctionCallResult {
            terminal_vjp(p, u, d, &mut wsc.borrow_mut(), out);
            Ok(())
        };
        let factory = AlmFactory::new(
            f,
            df,
            Some(f1),
            Some(jf1t),
            NO_MAPPING,
            NO_JACOBIAN_MAPPING,
            Some(Zero::new()),
            0,
        );
        let problem = AlmProblem::new(
            bounds,
            Some(Zero::new()),
            Some(Ball2::new(None, 1e12)),
            |u: &[f64], xi: &[f64], c: &mut f64| factory.psi(u, xi, c),
            |u: &[f64], xi: &[f64], g: &mut [f64]| factory.d_psi(u, xi, g),
            Some(f1),
            NO_MAPPING,
            n1,
            0,
        );
        let mut opt = AlmOptimizer::new(cache, problem)
            .with_delta_tolerance(settings.constraint_tolerance)
            .with_epsilon_tolerance(settings.tolerance)
            .with_max_outer_iterations(settings.max_outer_iterations)
            .with_max_inner_iterations(settings.max_inner_iterations)
            .with_initial_inner_tolerance(1e-3_f64.max(settings.tolerance))
            .with_inner_tolerance_update_factor(0.1)
            .with_initial_penalty(settings.initial_penalty)
            .with_penalty_update_factor(settings.penalty_update_factor)
            .with_initial_lagrange_multipliers(self.y0);
        if let Some(d) = self.deadline {
            opt = opt.with_max_duration(d.saturating_duration_since(Instant::now()));
        }
        let result = opt.solve(u);
        *ws = wsc.into_inner();
        let r = result.map_err(solver_error)?;
        let status = match r.exit_status() {
            ExitStatus::Converged => PlanStatus::Converged,
            ExitStatus::NotConvergedIterations => PlanStatus::IterationLimit,
            ExitStatus::NotConvergedOutOfTime => PlanStatus::TimeLimit,
        };
        let y = r
            .lagrange_multipliers()
            .clone()
            .unwrap_or_else(|| vec![0.0; n1]);
        Ok((
            status,
            r.num_outer_iterations(),
            r.num_inner_iterations(),
            y,
        ))
    }
}
