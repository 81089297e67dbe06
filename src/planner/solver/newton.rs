//! A structure-exploiting second-order solver: a primal–dual interior-point Newton (SQP)
//! method in the controls (single shooting) whose equality-constrained Newton step is
//! solved exactly in O(K) by a Riccati recursion (see `docs/solver.md`).
//!
//! The barrier subproblem for a barrier parameter `μ > 0` is
//!
//! ```text
//! min_u  φ_μ(u) = J(u) − μ Σ_{t,j} ln s_{tj}(u_t)   s.t.  F1(u) = x̂_K − x_g = 0,
//! ```
//!
//! with slacks `s = −c(u_t) > 0` of the saturation ([`super::interior`]). Newton on the
//! perturbed KKT conditions `∇J + Σ z ∇c + JF1ᵀ ν = 0`, `z s = μ`, with `δz` eliminated
//! (Nocedal & Wright, §19.3), gives the equality-constrained quadratic programme
//!
//! ```text
//! min_δu  ½ δuᵀ (H + Σ_j [z_j ∇²c_j + (z_j/s_j) ∇c_j ∇c_jᵀ] + δ_w I) δu + ∇φ_μᵀ δu
//! s.t.    JF1 δu + F1 = 0,
//! ```
//!
//! where `H` is the Gauss–Newton Hessian of `J` (exact stage Hessians of the information
//! and obstacle terms and of the effort; second derivatives of `f` dropped, exact for the
//! point robot; after a full, short step the obstacle blocks may be an earlier iterate's,
//! see [`SolverSettings::stale_hessian_step`]). In the states it is a discrete-time LQ
//! problem solved by
//! [`super::riccati`]; a failed stage Cholesky means the reduced Hessian is not positive
//! definite and triggers Levenberg–Marquardt regularisation `δ_w`. Without the homotopy
//! guard, `δ_w` is then the trust-region multiplier of a radius on the step
//! ([`SolverSettings::trust_region`]), so the step follows the negative curvature instead
//! of the inertia correction damping it away.
//!
//! Globalisation ([`super::line_search`]): fraction-to-boundary rule on `s` and `z`, Armijo
//! backtracking on the exact-penalty merit `φ_μ(u) + ρ‖F1(u)‖₁`, monotone (Fiacco–McCormick)
//! decrease of `μ` with IPOPT's superlinear rule (Wächter & Biegler 2006). Iterates stay
//! strictly inside the saturation set, so the returned plan satisfies it exactly.

use super::interior::InteriorSet;
use super::line_search::{search, Search};
use super::panoc::PanocSolver;
use super::riccati::{Adjoint, Curvature, Riccati, StageQp};
use super::{report, SolveReport, Solver, Start};
use crate::planner::derivatives::{info_hessians, stage_derivatives_with, StageDerivatives};
use crate::planner::problem::{rollout, terminal_residual, Problem, Workspace};
use crate::planner::settings::{SolverMethod, SolverSettings};
use crate::planner::status::PlanStatus;
use crate::{Error, Result};
use std::time::{Duration, Instant};

/// IPOPT constants: `κ_ε`, `κ_μ`, `θ_μ`, `τ_min`, `κ_Σ`, `s_max`.
const KAPPA_EPS: f64 = 10.0;
const KAPPA_MU: f64 = 0.2;
const THETA_MU: f64 = 1.5;
const TAU_MIN: f64 = 0.99;
const KAPPA_SIGMA: f64 = 1e10;
const S_MAX: f64 = 100.0;
/// IPOPT's "acceptable level": stop when the scaled optimality error stays below
/// `ACCEPTABLE_FACTOR × tolerance` (complementarity below `tolerance`, the terminal
/// constraint met) for `ACCEPTABLE_ITERATIONS` consecutive iterations. Guards against the
/// stall of the dual residual at `μ ≈ tolerance/10` with strongly active saturation.
const ACCEPTABLE_FACTOR: f64 = 1e4;
const ACCEPTABLE_ITERATIONS: usize = 5;
/// Stall test: relative merit decrease below which an accepted damped step (shortened by the
/// line search or Levenberg–Marquardt-shifted) counts as no progress, and how many such steps
/// in a row end the solve.
const STALL_DECREASE: f64 = 1e-10;
const STALL_ITERATIONS: usize = 5;
/// Stall test of a step the homotopy guard held back (a longer trial entered an ellipse):
/// such a step counts as no progress below this relative merit decrease. The iterate is then
/// pinned at an ellipse's edge, where the soft barrier's optimum lies inside: the guard's
/// optimum is on the ellipse, which the Newton step does not follow, so the solve crawls
/// along it with ever more damping (`docs/solver.md`, "Stall"), each step gaining a fraction
/// of the last.
const GUARD_STALL_DECREASE: f64 = 1e-5;
/// First Levenberg–Marquardt regulariser tried, its growth and its limit.
const REG_FIRST: f64 = 1e-4;
const REG_GROWTH: f64 = 8.0;
const REG_MAX: f64 = 1e12;
/// Step-length-driven damping (a trust region through its Levenberg–Marquardt dual): after an
/// accepted step of length `α ≤ LM_SHORT_STEP` the next Newton step starts from the shift
/// `max(LM_GROWTH · max(δ_w, δ_lm), REG_FIRST)` instead of 0; after `α ≥ LM_LONG_STEP` that
/// floor shrinks by `LM_GROWTH` (to 0 below `LM_OFF`). A line search that has to cut the
/// Newton step to an eighth says the quadratic model is not valid that far, so the next step
/// is bent toward the gradient and shortened before it is tried, instead of being cut again
/// (`docs/solver.md`, "Step-length-driven damping").
const LM_SHORT_STEP: f64 = 0.125;
const LM_LONG_STEP: f64 = 0.5;
const LM_GROWTH: f64 = 4.0;
const LM_OFF: f64 = 1e-6;
/// The trust region of a step on an indefinite Hessian ([`SolverSettings::trust_region`]):
/// the radius's growth after a full step, and the most extra Riccati factorisations spent
/// bisecting the shift between a failed and a passed one (each a fraction of an iteration's
/// stage derivatives). Chosen on the 20-seed replans of the shipped scenarios: growth 1.5,
/// 3 and 4, and 1, 2 and 5 bisections, were no better over all twelve (`docs/solver.md`).
const TR_GROWTH: f64 = 2.0;
const TR_BISECTIONS: usize = 3;
/// Iterates an obstacle Hessian serves at most before it is evaluated afresh
/// ([`SolverSettings::stale_hessian_step`]): the iterate it was computed at and the next
/// [`STALE_MAX_AGE`]. Of the limits 1, 2 and none, measured on the first plans of the
/// shipped scenarios (`docs/solver.md`), 2 saved instructions on every one, and more than 1
/// on three of the five where both were measured; no limit cost iterations where the barrier
/// dominates.
const STALE_MAX_AGE: usize = 2;
/// Largest `max |F1(u)|` (state units) at which a Newton iterate that stopped at its
/// iteration limit or stalled is kept instead of restarting PANOC; the terminal polish
/// (Gauss–Newton, quadratic from there) then tightens it, and the selection rules the plan out
/// if it still misses the goal tolerance. For the mecanum base the Gauss–Newton step meets the
/// *linearised* terminal constraint, so iterates carry `|F1| ≈ 1e-6…1e-4`.
const KEEP_TERMINAL_TOLERANCE: f64 = 1e-2;

/// Counters and multipliers of one Newton solve.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct NewtonOutcome {
    /// `Converged`, `IterationLimit`, `TimeLimit`, `Stalled` ([`STALL_ITERATIONS`] accepted
    /// steps in a row lowered the merit by less than [`STALL_DECREASE`], relative: typically
    /// the homotopy guard holds the iterate at the edge of an ellipse that the soft barrier's
    /// optimum would enter) or `NoAcceptableStep` (e.g. a singular terminal constraint).
    pub status: PlanStatus,
    /// Newton iterations (Riccati solves that led to an accepted step).
    pub iterations: usize,
    /// Number of barrier parameters `μ` used.
    pub barrier_updates: usize,
    /// Cost evaluations (stage-derivative evaluations plus line-search trials).
    pub evaluations: usize,
    /// Terminal multipliers `ν`.
    pub multipliers: Vec<f64>,
    /// `max |F1(u)|` at the returned iterate.
    pub terminal_infeasibility: f64,
    /// Whether the homotopy guard was active (the start was collision-free).
    pub guarded: bool,
}

/// Reusable memory of the Newton solver: stage derivatives, Riccati gains for
/// `1 + n_goal` right-hand sides, the step and line-search buffers — about
/// `K (n_x² + n_u n_x + (1 + n_goal)(n_u + n_x) + 4 n_u + 2 m)` floats for `m` saturation
/// constraints per step.
#[derive(Debug, Clone)]
pub(crate) struct NewtonWorkspace {
    nx: usize,
    pub(super) nu: usize,
    pub(super) horizon: usize,
    n1: usize,
    pub(super) mc: usize,
    pub(super) set: InteriorSet,
    pub(super) sd: StageDerivatives,
    pub(super) sd_trial: StageDerivatives,
    pub(super) j_trial: f64,
    pub(super) z: Vec<f64>,
    pub(super) dz: Vec<f64>,
    pub(super) slack: Vec<f64>,
    pub(super) slack_trial: Vec<f64>,
    pub(super) rhs_u: Vec<f64>,
    pub(super) trial: Vec<f64>,
    pub(super) resid: Vec<f64>,
    pub(super) resid_trial: Vec<f64>,
    pub(super) riccati: Riccati,
    pub(super) adjoint: Adjoint,
    /// The Newton step, its multipliers and dual step, kept while a second-order correction
    /// is tried (`line_search::second_order_correction`), and the correction's residual.
    pub(super) step_kept: Vec<f64>,
    pub(super) nu_kept: Vec<f64>,
    pub(super) dz_kept: Vec<f64>,
    pub(super) c_soc: Vec<f64>,
    /// The dynamics' curvature at the iterate (models that are not affine).
    curvature: Option<Curvature>,
    /// Whether trial points keep the current iterate's obstacle Hessian blocks
    /// ([`SolverSettings::stale_hessian_step`]).
    pub(super) stale_hessian: bool,
    /// The information term's Hessian blocks of this solve's problem when they do not
    /// depend on the state (`derivatives::info_hessians`), evaluated once per solve.
    pub(super) info_hessians: Option<Vec<f64>>,
}

impl NewtonWorkspace {
    /// Buffers for `p`.
    pub(crate) fn new(p: &Problem) -> Self {
        let (nx, nu, k, n1) = (p.nx(), p.nu(), p.horizon, p.goal.len());
        let set = InteriorSet::new(p.model.saturation());
        let mc = set.per_step(nu);
        Self {
            nx,
            nu,
            horizon: k,
            n1,
            mc,
            set,
            sd: StageDerivatives::new(nx, k),
            sd_trial: StageDerivatives::new(nx, k),
            j_trial: 0.0,
            z: vec![0.0; k * mc],
            dz: vec![0.0; k * mc],
            slack: vec![0.0; k * mc],
            slack_trial: vec![0.0; k * mc],
            rhs_u: vec![0.0; k * nu],
            trial: vec![0.0; k * nu],
            resid: vec![0.0; n1],
            resid_trial: vec![0.0; n1],
            riccati: Riccati::new(nx, nu, k, n1),
            adjoint: Adjoint::new(nx, nu, k),
            step_kept: vec![0.0; k * nu],
            nu_kept: vec![0.0; n1],
            dz_kept: vec![0.0; k * mc],
            c_soc: vec![0.0; n1],
            curvature: (!p.model.is_affine()).then(|| Curvature::new(nx, nu, k)),
            stale_hessian: false,
            info_hessians: None,
        }
    }

    /// Whether the buffers fit `p`.
    pub(crate) fn fits(&self, p: &Problem) -> bool {
        self.nx == p.nx()
            && self.nu == p.nu()
            && self.horizon == p.horizon
            && self.n1 == p.goal.len()
            && self.set == InteriorSet::new(p.model.saturation())
            && self.sd.fits(p)
    }
}

fn non_finite(what: &str, value: f64) -> Error {
    Error::NonFinite {
        quantity: format!("planner {what}"),
        step: 0,
        value,
    }
}

/// The state of one Newton solve between iterations.
struct Progress {
    mu: f64,
    /// [`SolverSettings::stale_hessian_step`].
    stale_step: f64,
    /// Iterates since the obstacle Hessian blocks were last evaluated.
    stale_age: usize,
    multipliers: Vec<f64>,
    rho: f64,
    reg_last: f64,
    /// The shift the next Newton step starts from (step-length-driven damping).
    lm: f64,
    /// Trust radius `Δ` on `‖δu‖₂` of the steps on an indefinite Hessian
    /// ([`SolverSettings::trust_region`]); infinite until the first such step is accepted.
    radius: f64,
    /// [`SolverSettings::trust_region`].
    trust_region: bool,
    acceptable_run: usize,
    stall_run: usize,
    j_cost: f64,
    guard: bool,
    exact_hessian: bool,
    /// Whether the next line search evaluates its first trial with the stage derivatives:
    /// whether the last one accepted its first trial (`line_search::search`).
    speculate: bool,
}

/// IPOPT's scaled optimality errors at the current iterate.
struct Optimality {
    dual_inf: f64,
    primal_inf: f64,
    s_d: f64,
    s_c: f64,
}

impl Optimality {
    fn of(nw: &NewtonWorkspace, u: &[f64], multipliers: &[f64]) -> Self {
        let (nu, k, n1, mc) = (nw.nu, nw.horizon, nw.n1, nw.mc);
        let m_total = (k * mc) as f64;
        let z1: f64 = nw.z.iter().sum();
        let nu1: f64 = multipliers.iter().map(|v| v.abs()).sum();
        let s_d = (S_MAX.max((nu1 + z1) / (n1 as f64 + m_total))) / S_MAX;
        let s_c = (S_MAX.max(z1 / m_total)) / S_MAX;
        let mut dual_inf = 0.0_f64;
        for t in 0..k {
            let ut = &u[t * nu..(t + 1) * nu];
            for i in 0..nu {
                let g = nw.adjoint.grad[t * nu + i] + nw.adjoint.vjp[t * nu + i];
                let g = nw
                    .set
                    .add_multiplier_gradient(ut, &nw.z[t * mc..(t + 1) * mc], i, g);
                dual_inf = dual_inf.max(g.abs());
            }
        }
        let primal_inf = nw.resid.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        Self {
            dual_inf,
            primal_inf,
            s_d,
            s_c,
        }
    }

    /// Complementarity `max |z s − μ|`.
    fn compl(nw: &NewtonWorkspace, mu: f64) -> f64 {
        nw.z.iter()
            .zip(&nw.slack)
            .fold(0.0_f64, |a, (z, s)| a.max((z * s - mu).abs()))
    }

    /// `E_μ`.
    fn err(&self, nw: &NewtonWorkspace, mu: f64) -> f64 {
        (self.dual_inf / self.s_d)
            .max(self.primal_inf)
            .max(Self::compl(nw, mu) / self.s_c)
    }
}

/// Pushes the guess inside the saturation set and sets up slacks, multipliers, the first
/// stage derivatives, the homotopy guard and the terminal residual.
fn initialise(
    p: &Problem,
    u: &mut [f64],
    y0: &[f64],
    settings: &SolverSettings,
    nw: &mut NewtonWorkspace,
    ws: &mut Workspace,
) -> Result<Progress> {
    let (nu, k, n1, mc) = (nw.nu, nw.horizon, nw.n1, nw.mc);
    for t in 0..k {
        nw.set.push_inside(&mut u[t * nu..(t + 1) * nu]);
    }
    let mu = settings.barrier_initial;
    let mut multipliers = vec![0.0; n1];
    if y0.len() == n1 && y0.iter().all(|v| v.is_finite()) {
        multipliers.copy_from_slice(y0);
    }
    for t in 0..k {
        nw.set.slacks(
            &u[t * nu..(t + 1) * nu],
            &mut nw.slack[t * mc..(t + 1) * mc],
        );
    }
    for (z, s) in nw.z.iter_mut().zip(&nw.slack) {
        *z = mu / s;
    }
    nw.info_hessians = info_hessians(p, nw.info_hessians.take());
    let info = nw.info_hessians.as_deref();
    let j_cost = stage_derivatives_with(p, u, ws, &mut nw.sd, None, info).total;
    if !j_cost.is_finite() {
        return Err(non_finite("cost", j_cost));
    }
    // Homotopy guard: from a collision-free start, no accepted step may carry the trajectory
    // into an ellipse (the barrier is soft; the paper keeps each plan in its initial class
    // by a limited line-search step). `stage_derivatives` left the rollout in `ws.xs`.
    let guard = p.has_obstacles() && !p.trajectory_enters_obstacle(&ws.xs);
    terminal_residual(p, u, ws, &mut nw.resid);
    Ok(Progress {
        mu,
        stale_step: settings.stale_hessian_step,
        stale_age: 0,
        multipliers,
        rho: 1.0,
        reg_last: 0.0,
        lm: 0.0,
        radius: f64::INFINITY,
        trust_region: settings.trust_region,
        acceptable_run: 0,
        stall_run: 0,
        j_cost,
        guard,
        exact_hessian: settings.exact_hessian,
        speculate: true,
    })
}

/// Runs the interior-point Newton method from `u` (overwritten). `y0` seeds the terminal
/// multipliers of the first optimality test. The solve stops at its iteration limit, or with
/// [`PlanStatus::TimeLimit`] at `deadline`: no iteration starts when the longest one so far
/// would end past it, and one that is still searching for a step at the deadline is
/// abandoned (the iterate only changes when a step is accepted, so the returned iterate is
/// the last accepted one: strictly feasible, and collision-free when the guard is on).
///
/// # Errors
/// [`Error::NonFinite`] when the cost or its derivatives are not finite at an accepted
/// iterate (trial points with a non-finite cost are rejected by the line search instead).
pub(crate) fn solve_newton(
    p: &Problem,
    u: &mut [f64],
    y0: &[f64],
    settings: &SolverSettings,
    nw: &mut NewtonWorkspace,
    ws: &mut Workspace,
    deadline: Option<Instant>,
) -> Result<NewtonOutcome> {
    let tol = settings.tolerance;
    let mu_min = tol / 10.0;
    let mut out = NewtonOutcome {
        status: PlanStatus::IterationLimit,
        iterations: 0,
        barrier_updates: 1,
        evaluations: 1,
        multipliers: Vec::new(),
        terminal_infeasibility: f64::INFINITY,
        guarded: false,
    };
    nw.stale_hessian = false;
    let mut st = initialise(p, u, y0, settings, nw, ws)?;
    out.guarded = st.guard;
    let mut longest = Duration::ZERO;
    for _ in 0..settings.max_newton_iterations {
        let began = Instant::now();
        if deadline.is_some_and(|d| began + longest > d) {
            out.status = PlanStatus::TimeLimit;
            break;
        }
        nw.adjoint
            .run(u, p.effort_weight, ws, &nw.sd, &st.multipliers);
        if nw.adjoint.grad.iter().any(|g| !g.is_finite()) {
            return Err(non_finite("gradient", f64::NAN));
        }
        if settings.exact_hessian {
            model_curvature(p, u, ws, nw);
        }
        let opt = Optimality::of(nw, u, &st.multipliers);
        if opt.err(nw, 0.0) <= tol && opt.primal_inf <= settings.constraint_tolerance {
            out.status = PlanStatus::Converged;
            break;
        }
        let acceptable = opt.err(nw, 0.0) <= ACCEPTABLE_FACTOR * tol
            && Optimality::compl(nw, 0.0) <= tol
            && opt.primal_inf <= settings.constraint_tolerance;
        st.acceptable_run = if acceptable { st.acceptable_run + 1 } else { 0 };
        if st.acceptable_run >= ACCEPTABLE_ITERATIONS {
            out.status = PlanStatus::Converged;
            break;
        }
        // IPOPT's monotone barrier update, repeated only at the first iteration (a warm start
        // may already solve several barrier problems); afterwards once per iteration, which
        // keeps the iterate near the central path (docs/solver.md: 93 → 38 iterations on the
        // comparison scenario's cold-started class_0).
        while st.mu > mu_min && opt.err(nw, st.mu) <= KAPPA_EPS * st.mu {
            st.mu = mu_min.max((KAPPA_MU * st.mu).min(st.mu.powf(THETA_MU)));
            out.barrier_updates += 1;
            if out.iterations > 0 {
                break;
            }
        }
        match step(p, u, nw, ws, &mut st, deadline, &mut out.evaluations) {
            Stepped::Accepted => {}
            Stepped::NoAcceptableStep => {
                out.status = PlanStatus::NoAcceptableStep;
                break;
            }
            Stepped::OutOfTime => {
                out.status = PlanStatus::TimeLimit;
                break;
            }
        }
        longest = longest.max(began.elapsed());
        out.iterations += 1;
        if st.stall_run >= STALL_ITERATIONS {
            out.status = PlanStatus::Stalled;
            break;
        }
    }
    out.multipliers = st.multipliers;
    out.terminal_infeasibility = nw.resid.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    Ok(out)
}

/// `Σ_i λ_{t+1,i} ∇²f_i(x_t, u_t)` at the iterate (rollout in `ws`, costates from the
/// adjoint pass) into `nw.curvature`; nothing for an affine model.
fn model_curvature(p: &Problem, u: &[f64], ws: &Workspace, nw: &mut NewtonWorkspace) {
    let Some(c) = nw.curvature.as_mut() else {
        return;
    };
    let (nx, nu) = (nw.nx, nw.nu);
    c.xx.iter_mut().for_each(|v| *v = 0.0);
    c.ux.iter_mut().for_each(|v| *v = 0.0);
    c.uu.iter_mut().for_each(|v| *v = 0.0);
    for t in 0..nw.horizon {
        p.model.add_curvature(
            ws.state(t),
            &u[t * nu..(t + 1) * nu],
            p.dt,
            &nw.adjoint.costate[t * nx..(t + 1) * nx],
            &mut c.xx[t * nx * nx..(t + 1) * nx * nx],
            &mut c.ux[t * nu * nx..(t + 1) * nu * nx],
            &mut c.uu[t * nu * nu..(t + 1) * nu * nu],
        );
    }
}

/// How one Newton step ended.
enum Stepped {
    /// A step was accepted: `u` and the state moved.
    Accepted,
    /// No shift up to `REG_MAX` gave an acceptable step.
    NoAcceptableStep,
    /// The deadline passed first (`u` unchanged).
    OutOfTime,
}

/// One Newton step with inertia correction (Levenberg–Marquardt on the controls): Riccati
/// step, line search, and on acceptance the update of `u`, slacks, multipliers and the
/// stall counter.
fn step(
    p: &Problem,
    u: &mut [f64],
    nw: &mut NewtonWorkspace,
    ws: &mut Workspace,
    st: &mut Progress,
    deadline: Option<Instant>,
    evaluations: &mut usize,
) -> Stepped {
    let mu = st.mu;
    let tau = TAU_MIN.max(1.0 - mu);
    let mut reg = st.lm;
    // The largest shift whose factorisation failed before the first line search of this
    // step (the Hessian is indefinite), and whether the trust radius then picks the shift.
    let mut failed: Option<f64> = None;
    let mut searched = false;
    let trust = st.trust_region && !st.guard;
    while reg <= REG_MAX {
        if deadline.is_some_and(|d| Instant::now() > d) {
            return Stepped::OutOfTime;
        }
        if !riccati_at(p, u, nw, ws, st, reg) {
            if !searched {
                failed = Some(reg);
            }
            reg = next_reg(reg, st.reg_last);
            continue;
        }
        if let (Some(lo), false, true) = (failed, searched, trust) {
            match shift_by_radius(p, u, nw, ws, st, (lo, reg), deadline) {
                Some(shift) => reg = shift,
                None => {
                    reg = next_reg(reg, st.reg_last);
                    continue;
                }
            }
        }
        searched = true;
        let found = search(
            p,
            u,
            ws,
            nw,
            mu,
            tau,
            &mut st.rho,
            st.j_cost,
            st.guard,
            deadline,
            &mut st.speculate,
            evaluations,
        );
        match found {
            Search::Accepted {
                alpha,
                blocked,
                corrected,
                alpha_z,
                merit0,
                merit,
            } => {
                // A damped step (shortened or regularised) that gains nothing counts toward a
                // stall; full Newton steps near convergence legitimately gain little.
                let damped = alpha < 1.0 || reg > 0.0;
                let floor = if blocked {
                    GUARD_STALL_DECREASE
                } else {
                    STALL_DECREASE
                };
                st.stall_run = if damped && merit0 - merit <= floor * merit0.abs().max(1.0) {
                    st.stall_run + 1
                } else {
                    0
                };
                if trust && failed.is_some() {
                    let length = norm2(&nw.riccati.step);
                    st.radius = if alpha >= 1.0 {
                        TR_GROWTH * length
                    } else {
                        alpha * length
                    };
                }
                accept(u, nw, st, alpha, alpha_z);
                keep_hessian_after(nw, st, alpha, reg);
                st.reg_last = reg;
                if alpha <= LM_SHORT_STEP {
                    st.lm = (LM_GROWTH * reg.max(st.lm)).max(REG_FIRST);
                } else if alpha >= LM_LONG_STEP {
                    let shrink = if corrected {
                        LM_GROWTH.sqrt()
                    } else {
                        LM_GROWTH
                    };
                    st.lm = if st.lm < LM_OFF { 0.0 } else { st.lm / shrink };
                }
                return Stepped::Accepted;
            }
            Search::OutOfTime => return Stepped::OutOfTime,
            Search::NotDescent => {}
            Search::NoDecrease => {
                // Restore the rollout and Jacobians of the current iterate for the
                // regularised retry (its stage derivatives `nw.sd` are untouched: the trials
                // write `nw.sd_trial`).
                rollout(p, u, ws, true);
            }
        }
        reg = next_reg(reg, st.reg_last);
    }
    Stepped::NoAcceptableStep
}

/// `‖v‖₂`.
fn norm2(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The Riccati step at the shift `reg` into `nw.riccati`; `false` when a pivot `Q_uu` is not
/// positive definite or the terminal system is singular.
fn riccati_at(
    p: &Problem,
    u: &[f64],
    nw: &mut NewtonWorkspace,
    ws: &Workspace,
    st: &Progress,
    reg: f64,
) -> bool {
    let qp = StageQp {
        u,
        ws,
        sd: &nw.sd,
        effort: p.effort_weight,
        set: nw.set,
        z: &nw.z,
        slack: &nw.slack,
        mu: st.mu,
        reg,
        resid: &nw.resid,
        curvature: nw.curvature.as_ref().filter(|_| st.exact_hessian),
    };
    nw.riccati.solve(&qp)
}

/// The shift of a trust-region step on an indefinite Hessian
/// ([`SolverSettings::trust_region`]). The step `δu(δ_w) = −(H + δ_w I)⁻¹ ∇φ` (on the
/// terminal constraint's null space) is defined for `δ_w` above the critical shift
/// `−λ_min(H)`, and lengthens toward the eigenvector of `λ_min` as `δ_w` falls to it: the
/// trust-region step of radius `Δ` is `δu(δ_w)` with `‖δu(δ_w)‖₂ = Δ` (Moré & Sorensen
/// 1983, the easy case). Between `lo`, the largest shift whose factorisation failed, and
/// `hi`, the smallest that passed (its step in `nw.riccati`), this bisects `ln δ_w` at most
/// [`TR_BISECTIONS`] times for the smallest shift tried whose step fits `Δ`, and leaves that
/// step in `nw.riccati`. `None` if its factorisation fails on the second try (it passed on
/// the first, from the same data).
fn shift_by_radius(
    p: &Problem,
    u: &[f64],
    nw: &mut NewtonWorkspace,
    ws: &Workspace,
    st: &Progress,
    (lo, hi): (f64, f64),
    deadline: Option<Instant>,
) -> Option<f64> {
    if !st.radius.is_finite() || norm2(&nw.riccati.step) >= st.radius {
        return Some(hi);
    }
    // A failed shift of 0 bounds nothing on the log scale: start two growth factors down.
    let (mut lo, mut hi) = (
        if lo > 0.0 {
            lo
        } else {
            hi / (REG_GROWTH * REG_GROWTH)
        },
        hi,
    );
    let mut in_buffers = hi;
    for _ in 0..TR_BISECTIONS {
        if deadline.is_some_and(|d| Instant::now() > d) {
            break;
        }
        let mid = (lo * hi).sqrt();
        if riccati_at(p, u, nw, ws, st, mid) {
            in_buffers = mid;
            if norm2(&nw.riccati.step) <= st.radius {
                hi = mid;
            } else {
                lo = mid;
            }
        } else {
            lo = mid;
        }
    }
    if in_buffers != hi && !riccati_at(p, u, nw, ws, st, hi) {
        return None;
    }
    Some(hi)
}

/// Whether the next trial keeps the obstacle Hessian blocks of the new iterate
/// ([`SolverSettings::stale_hessian_step`]): after a full, unshifted step whose largest
/// control change is at most that fraction of the saturation bound, and only while the
/// blocks are younger than [`STALE_MAX_AGE`] iterates.
fn keep_hessian_after(nw: &mut NewtonWorkspace, st: &mut Progress, alpha: f64, reg: f64) {
    st.stale_age = if nw.stale_hessian {
        st.stale_age + 1
    } else {
        0
    };
    let longest = nw.riccati.step.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    nw.stale_hessian = alpha >= 1.0
        && reg == 0.0
        && longest <= st.stale_step * nw.set.bound()
        && st.stale_age < STALE_MAX_AGE;
}

/// Moves to the accepted trial: controls, stage derivatives, residual, cost and slacks from
/// the trial buffers, `z ← z + α_z δz` (kept within `κ_Σ` of `μ/s`), `ν ← ν + α (ν⁺ − ν)`.
fn accept(u: &mut [f64], nw: &mut NewtonWorkspace, st: &mut Progress, alpha: f64, alpha_z: f64) {
    let mu = st.mu;
    u.copy_from_slice(&nw.trial);
    std::mem::swap(&mut nw.sd, &mut nw.sd_trial);
    std::mem::swap(&mut nw.resid, &mut nw.resid_trial);
    st.j_cost = nw.j_trial;
    nw.slack.copy_from_slice(&nw.slack_trial);
    for ((z, dz), s) in nw.z.iter_mut().zip(&nw.dz).zip(&nw.slack) {
        let zn = *z + alpha_z * dz;
        *z = zn.clamp(mu / (KAPPA_SIGMA * s), KAPPA_SIGMA * mu / s);
    }
    for (y, yn) in st.multipliers.iter_mut().zip(&nw.riccati.nu_new) {
        *y += alpha * (yn - *y);
    }
}

/// Next Levenberg–Marquardt regulariser (IPOPT's inertia-correction schedule).
fn next_reg(reg: f64, last: f64) -> f64 {
    if reg == 0.0 {
        if last == 0.0 {
            REG_FIRST
        } else {
            (last / 3.0).max(1e-20)
        }
    } else {
        reg * REG_GROWTH
    }
}

/// The default solver: the interior-point Newton method with, when
/// [`SolverSettings::fallback_max_outer_iterations`] is positive, a PANOC restart from the
/// original guess after a Newton solve that ends without a usable plan.
pub struct NewtonSolver {
    settings: SolverSettings,
    newton: Option<NewtonWorkspace>,
    ws: Option<Workspace>,
    fallback: Option<PanocSolver>,
}

impl NewtonSolver {
    /// A Newton solver with these settings (memory is sized on the first solve).
    pub fn new(settings: SolverSettings) -> Self {
        let fallback = (settings.fallback_max_outer_iterations > 0).then(|| {
            PanocSolver::new(SolverSettings {
                max_outer_iterations: settings.fallback_max_outer_iterations,
                max_inner_iterations: settings.fallback_max_inner_iterations,
                ..settings
            })
        });
        Self {
            settings,
            newton: None,
            ws: None,
            fallback,
        }
    }
}

impl Solver for NewtonSolver {
    fn solve(
        &mut self,
        p: &Problem,
        start: &mut Start,
        deadline: Option<Instant>,
    ) -> Result<SolveReport> {
        let t0 = Instant::now();
        let settings = &self.settings;
        let caller_deadline = deadline;
        let deadline = super::earliest(deadline, settings.max_time_ms, t0);
        let ws = Workspace::reuse(&mut self.ws, p);
        let u = &mut start.controls;
        p.project_controls(u);
        if !self.newton.as_ref().is_some_and(|w| w.fits(p)) {
            self.newton = Some(NewtonWorkspace::new(p));
        }
        let Some(nw) = self.newton.as_mut() else {
            return Err(Error::Solver("Newton workspace allocation".into()));
        };
        let guess = u.clone();
        let out = solve_newton(p, u, &start.multipliers, settings, nw, ws, deadline)?;
        // An iterate at the iteration limit, or one that stopped making progress, is kept when
        // it meets the terminal constraint: the interior-point iterates are strictly feasible
        // for the saturation and every accepted step lowered the merit, so it is a usable (if
        // not optimal) plan, and deterministic. PANOC restarts only when Newton found no
        // acceptable step or left the terminal constraint unmet. Without a PANOC fallback (the
        // default) every Newton exit is returned as it is.
        let keep = out.terminal_infeasibility <= KEEP_TERMINAL_TOLERANCE || self.fallback.is_none();
        let returned = match out.status {
            PlanStatus::IterationLimit | PlanStatus::Stalled => keep,
            // From a collision-free start, a Newton solve that finds no acceptable step is
            // almost always held by the homotopy guard (every step toward the goal enters an
            // ellipse); PANOC keeps the same guard and took 0.5–4 s to end the same way on
            // `dynamic.toml`. The iterate is returned as it is; the selection rules it out
            // unless the polish meets the goal.
            PlanStatus::NoAcceptableStep => out.guarded || keep,
            _ => true,
        };
        match self.fallback.as_mut() {
            Some(fallback) if !returned => {
                u.copy_from_slice(&guess);
                // The fallback's own time limit counts from its start, within what is left of
                // the per-solve limit (at least 1 ms).
                let fallback_deadline = match settings.fallback_time_ms {
                    Some(f) => {
                        let left = settings
                            .max_time_ms
                            .map_or(f, |m| (m - t0.elapsed().as_secs_f64() * 1e3).min(f));
                        Some(Instant::now() + Duration::from_secs_f64(left.max(1.0) / 1e3))
                    }
                    None => caller_deadline,
                };
                let mut r = fallback.solve(p, start, fallback_deadline)?;
                r.newton_iterations_before_fallback = out.iterations;
                r.solve_time_ms = t0.elapsed().as_secs_f64() * 1e3;
                Ok(r)
            }
            _ => Ok(report(
                p,
                u,
                ws,
                t0,
                out.status,
                SolverMethod::Newton,
                (out.barrier_updates, out.iterations, out.evaluations),
                out.multipliers,
            )),
        }
    }
}
