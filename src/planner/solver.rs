//! The optimiser behind [`solve`]: by default the structure-exploiting interior-point Newton
//! method of [`super::newton`] (Riccati step, O(K) per iteration); as a fallback, and on
//! request, OpEn's augmented Lagrangian (ALM) around PANOC, with the terminal equality
//! `F1(u) = x̂_K − x_g ∈ {0}` in the ALM and the saturation as the set PANOC projects onto.
//! Both are followed by a Gauss–Newton polish of the terminal constraint.
//!
//! Cost, gradient, `F1` and `JF1ᵀ d` are the exact functions of [`super::problem`]; no finite
//! differences enter a gradient or a stopping test (see `docs/solver.md` for the one
//! differenced second derivative in the Newton matrix).

use super::newton::{solve_newton, NewtonStatus, NewtonWorkspace};
use super::problem::{
    evaluate, rollout, terminal_residual, terminal_vjp, trajectory_enters_obstacle, Problem,
    Workspace,
};
pub use super::settings::{SolverMethod, SolverSettings};
use crate::model::Saturation;
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};
use optimization_engine::alm::{
    AlmCache, AlmFactory, AlmOptimizer, AlmProblem, NO_JACOBIAN_MAPPING, NO_MAPPING,
};
use optimization_engine::constraints::{Ball2, CartesianProduct, Constraint, Rectangle, Zero};
use optimization_engine::core::ExitStatus;
use optimization_engine::panoc::PANOCCache;
use optimization_engine::{FunctionCallResult, SolverError};
use std::cell::RefCell;
use std::time::{Duration, Instant};

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SolveStatus {
    /// All tolerances met.
    Converged,
    /// Stopped by an iteration limit.
    IterationLimit,
    /// Stopped by the time limit.
    TimeLimit,
    /// Stopped because accepted steps no longer lowered the merit (Newton; usually the
    /// homotopy guard holding the plan at the edge of an obstacle ellipse).
    Stalled,
    /// Newton found no acceptable step from a collision-free start (usually the homotopy
    /// guard: every step toward the goal enters an ellipse); the iterate is returned as is.
    NoAcceptableStep,
}

/// Largest `max |F1(u)|` (state units) at which a Newton iterate that stopped at its
/// iteration limit or stalled is kept instead of restarting PANOC; the terminal polish
/// (Gauss–Newton, quadratic from there) then tightens it, and the selection rules the plan out
/// if it still misses the goal tolerance. For the mecanum base the Gauss–Newton step meets the
/// *linearised* terminal constraint, so iterates carry `|F1| ≈ 1e-6…1e-4`.
const KEEP_TERMINAL_TOLERANCE: f64 = 1e-2;

/// What a solve reports.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SolveReport {
    /// Exit status.
    pub status: SolveStatus,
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

/// Reusable solver memory: OpEn's ALM cache sized for `K·n_u` variables and the Newton
/// workspace (allocated on the first Newton solve of a problem size).
pub struct SolverCache {
    n: usize,
    n1: usize,
    alm: AlmCache,
    newton: Option<NewtonWorkspace>,
}

impl SolverCache {
    /// Cache for `n` decision variables and `n1` terminal constraints.
    pub fn new(n: usize, n1: usize, settings: &SolverSettings) -> Self {
        let panoc = PANOCCache::new(n, settings.tolerance, settings.lbfgs_memory);
        Self {
            n,
            n1,
            alm: AlmCache::new(panoc, n1, 0),
            newton: None,
        }
    }
    /// Whether it fits a problem of these sizes.
    pub fn fits(&self, n: usize, n1: usize) -> bool {
        self.n == n && self.n1 == n1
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

/// Solves `p` from the initial guess in `u` (overwritten by the solution), with initial
/// multipliers `y0` (length = goal components).
///
/// # Errors
/// [`Error::NonFinite`] if a cost or gradient evaluation is not finite, [`Error::Solver`]
/// for other optimiser failures.
pub fn solve(
    p: &Problem,
    u: &mut [f64],
    y0: &[f64],
    settings: &SolverSettings,
    cache: &mut SolverCache,
    ws: &mut Workspace,
) -> Result<SolveReport> {
    let start = Instant::now();
    let nu = p.nu();
    let sat = p.model.saturation();
    for t in 0..p.horizon {
        sat.project(&mut u[t * nu..(t + 1) * nu]);
    }
    let mut fallback_after = 0;
    if settings.method == SolverMethod::Newton {
        if !cache.newton.as_ref().is_some_and(|w| w.fits(p)) {
            cache.newton = Some(NewtonWorkspace::new(p));
        }
        if let Some(nw) = cache.newton.as_mut() {
            let guess = u.to_vec();
            let out = solve_newton(p, u, y0, settings, nw, ws, start)?;
            // An iterate at the iteration limit, or one that stopped making progress, is
            // kept when it meets the terminal constraint: the interior-point iterates are
            // strictly feasible for the saturation and every accepted step lowered the merit,
            // so it is a usable (if not optimal) plan, and deterministic. PANOC restarts only
            // when Newton found no acceptable step or left the terminal constraint unmet.
            let usable = out.terminal_infeasibility <= KEEP_TERMINAL_TOLERANCE;
            // Without a PANOC fallback (the default) every Newton exit is returned as it is.
            let keep = usable || settings.fallback_max_outer_iterations == 0;
            let status = match out.status {
                NewtonStatus::Converged => Some(SolveStatus::Converged),
                NewtonStatus::TimeLimit => Some(SolveStatus::TimeLimit),
                NewtonStatus::IterationLimit if keep => Some(SolveStatus::IterationLimit),
                NewtonStatus::Stalled if keep => Some(SolveStatus::Stalled),
                // From a collision-free start, a Newton solve that finds no acceptable step is
                // almost always held by the homotopy guard (every step toward the goal enters
                // an ellipse); PANOC keeps the same guard and took 0.5–4 s to end the same way
                // on `dynamic.toml`. The iterate is returned as it is; the selection rules it
                // out unless the polish meets the goal.
                NewtonStatus::Failed if out.guarded || keep => Some(SolveStatus::NoAcceptableStep),
                NewtonStatus::IterationLimit | NewtonStatus::Stalled | NewtonStatus::Failed => None,
            };
            if let Some(status) = status {
                return Ok(finish(
                    p,
                    u,
                    ws,
                    start,
                    status,
                    SolverMethod::Newton,
                    0,
                    (out.barrier_updates, out.iterations, out.evaluations),
                    out.multipliers,
                ));
            }
            fallback_after = out.iterations;
            u.copy_from_slice(&guess);
        }
    }
    let mut fallback = *settings;
    if settings.method == SolverMethod::Newton {
        fallback.max_outer_iterations = settings.fallback_max_outer_iterations;
        fallback.max_inner_iterations = settings.fallback_max_inner_iterations;
    }
    if let (SolverMethod::Newton, Some(f)) = (settings.method, settings.fallback_time_ms) {
        let left = settings
            .max_time_ms
            .map_or(f, |m| (m - start.elapsed().as_secs_f64() * 1e3).min(f));
        fallback.max_time_ms = Some(left.max(1.0));
    }
    let (status, outer, inner, multipliers) = solve_panoc(p, u, y0, &fallback, cache, ws)?;
    Ok(finish(
        p,
        u,
        ws,
        start,
        status,
        SolverMethod::Panoc,
        fallback_after,
        (outer, inner, 0),
        multipliers,
    ))
}

/// Polishes the terminal constraint and assembles the report.
#[allow(clippy::too_many_arguments)]
fn finish(
    p: &Problem,
    u: &mut [f64],
    ws: &mut Workspace,
    start: Instant,
    status: SolveStatus,
    method: SolverMethod,
    newton_iterations_before_fallback: usize,
    (outer, inner, evaluations): (usize, usize, usize),
    multipliers: Vec<f64>,
) -> SolveReport {
    let nu = p.nu();
    let sat = p.model.saturation();
    let terminal = polish_terminal(p, u, ws);
    let max_sat = (0..p.horizon)
        .map(|t| sat.violation(&u[t * nu..(t + 1) * nu]))
        .fold(0.0, f64::max);
    SolveReport {
        status,
        method,
        newton_iterations_before_fallback,
        outer_iterations: outer,
        inner_iterations: inner,
        evaluations,
        solve_time_ms: start.elapsed().as_secs_f64() * 1e3,
        multipliers,
        terminal_residual: terminal,
        max_saturation_violation: max_sat,
    }
}

/// ALM + PANOC from `u` (already projected onto the saturation set).
fn solve_panoc(
    p: &Problem,
    u: &mut [f64],
    y0: &[f64],
    settings: &SolverSettings,
    cache: &mut SolverCache,
    ws: &mut Workspace,
) -> Result<RawReport> {
    let n = p.n_decision();
    let sat = p.model.saturation();
    let (lo, hi);
    match sat {
        Saturation::Ball { radius } => {
            let nu = p.nu();
            let mut set = CartesianProduct::new_with_capacity(p.horizon);
            for t in 0..p.horizon {
                set = set.add_constraint((t + 1) * nu, Ball2::new(None, radius));
            }
            solve_with(p, u, y0, settings, cache, ws, set)
        }
        Saturation::Box { limit } => {
            lo = vec![-limit; n];
            hi = vec![limit; n];
            solve_with(
                p,
                u,
                y0,
                settings,
                cache,
                ws,
                Rectangle::new(Some(&lo), Some(&hi)),
            )
        }
    }
}

type RawReport = (SolveStatus, usize, usize, Vec<f64>);

/// Cost added (PANOC path only) at points whose trajectory enters an obstacle ellipse when
/// the start did not: far above any plan's cost, finite so OpEn keeps going.
const CROSSING_PENALTY: f64 = 1e12;

fn solve_with<C: Constraint>(
    p: &Problem,
    u: &mut [f64],
    y0: &[f64],
    settings: &SolverSettings,
    cache: &mut SolverCache,
    ws: &mut Workspace,
    bounds: C,
) -> Result<RawReport> {
    let n1 = p.goal.len();
    // Homotopy guard (as in the Newton line search): from a collision-free start, a point
    // whose trajectory enters an ellipse gets a prohibitive (finite) cost, so PANOC's line
    // search refuses it.
    rollout(p, u, ws, false);
    let guard = !p.obstacles.is_empty()
        && !trajectory_enters_obstacle(p.model, &ws.xs, &p.balls, &p.obstacles);
    let wsc = RefCell::new(std::mem::replace(ws, Workspace::new(0, 0, 0)));
    let f = |u: &[f64], cost: &mut f64| -> FunctionCallResult {
        let mut w = wsc.borrow_mut();
        *cost = evaluate(p, u, &mut w, None).total;
        if guard && trajectory_enters_obstacle(p.model, &w.xs, &p.balls, &p.obstacles) {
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
    let mut opt = AlmOptimizer::new(&mut cache.alm, problem)
        .with_delta_tolerance(settings.constraint_tolerance)
        .with_epsilon_tolerance(settings.tolerance)
        .with_max_outer_iterations(settings.max_outer_iterations)
        .with_max_inner_iterations(settings.max_inner_iterations)
        .with_initial_inner_tolerance(1e-3_f64.max(settings.tolerance))
        .with_inner_tolerance_update_factor(0.1)
        .with_initial_penalty(settings.initial_penalty)
        .with_penalty_update_factor(settings.penalty_update_factor)
        .with_initial_lagrange_multipliers(y0);
    if let Some(ms) = settings.max_time_ms {
        opt = opt.with_max_duration(Duration::from_secs_f64(ms.max(0.0) / 1e3));
    }
    let result = opt.solve(u);
    *ws = wsc.into_inner();
    let r = result.map_err(solver_error)?;
    let status = match r.exit_status() {
        ExitStatus::Converged => SolveStatus::Converged,
        ExitStatus::NotConvergedIterations => SolveStatus::IterationLimit,
        ExitStatus::NotConvergedOutOfTime => SolveStatus::TimeLimit,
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

/// Gauss–Newton polish of the terminal equality: `Δu = −Jᵀ(J Jᵀ)⁻¹ F1` over the controls
/// that are not at their saturation bound, then projection. Accepted only while the residual
/// decreases; returns the final `‖F1‖`. Changes the cost by O(‖F1‖) only.
fn polish_terminal(p: &Problem, u: &mut [f64], ws: &mut Workspace) -> f64 {
    let n1 = p.goal.len();
    let n = p.n_decision();
    let nu = p.nu();
    let sat = p.model.saturation();
    let mut r = vec![0.0; n1];
    terminal_residual(p, u, ws, &mut r);
    let mut norm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut jrow = vec![0.0; n];
    let mut d = vec![0.0; n1];
    for _ in 0..4 {
        if norm < 1e-13 {
            break;
        }
        // Free coordinates: strictly inside the saturation set.
        let free: Vec<bool> = (0..n)
            .map(|i| {
                let t = i / nu;
                let ut = &u[t * nu..(t + 1) * nu];
                match sat {
                    Saturation::Ball { radius } => {
                        ut.iter().map(|v| v * v).sum::<f64>().sqrt() < radius * (1.0 - 1e-9)
                    }
                    Saturation::Box { limit } => u[i].abs() < limit * (1.0 - 1e-9),
                }
            })
            .collect();
        let mut j = DMatrix::zeros(n1, n);
        for row in 0..n1 {
            d.iter_mut().for_each(|v| *v = 0.0);
            d[row] = 1.0;
            terminal_vjp(p, u, &d, ws, &mut jrow);
            for c in 0..n {
                if free[c] {
                    j[(row, c)] = jrow[c];
                }
            }
        }
        let jjt = &j * j.transpose();
        let Some(chol) = jjt.cholesky() else { break };
        let lam = chol.solve(&DVector::from_column_slice(&r));
        let du = j.transpose() * lam;
        let mut trial = u.to_vec();
        for (t, dv) in trial.iter_mut().zip(du.iter()) {
            *t -= dv;
        }
        for t in 0..p.horizon {
            sat.project(&mut trial[t * nu..(t + 1) * nu]);
        }
        let mut rt = vec![0.0; n1];
        terminal_residual(p, &trial, ws, &mut rt);
        let nt = rt.iter().map(|v| v * v).sum::<f64>().sqrt();
        if nt.is_nan() || nt >= norm {
            break;
        }
        u.copy_from_slice(&trial);
        r = rt;
        norm = nt;
    }
    norm
}
