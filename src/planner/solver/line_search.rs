//! Globalisation of the Newton step (`docs/solver.md`, "Globalisation"): the dual step,
//! the fraction-to-the-boundary rule on slacks and multipliers, and Armijo backtracking on
//! the exact-penalty merit
//!
//! ```text
//! φ_μ(u) + ρ‖F1(u)‖₁ = J(u) − μ Σ ln s(u) + ρ‖F1(u)‖₁,   ρ ≥ 2‖ν‖∞
//! ```
//!
//! (Nocedal & Wright §18.3, §19.3), with the homotopy guard: from a collision-free start no
//! trial whose trajectory enters an ellipse is accepted.

use super::newton::NewtonWorkspace;
use crate::planner::derivatives::stage_derivatives_with;
use crate::planner::problem::{evaluate, terminal_from_last_rollout, Problem, Workspace};
use std::time::Instant;

/// Armijo constant.
const ARMIJO: f64 = 1e-4;
/// Smallest accepted step length.
const MIN_STEP: f64 = 1e-12;
/// `‖F1‖₁` (state units) at a rejected trial below which no second-order correction is tried:
/// rounding, not curvature, of a terminal constraint already met (an affine model's full step
/// meets it to this level), so the corrected step would be the step itself.
const SOC_MIN_RESIDUAL: f64 = 1e-12;
/// At most this many corrections in a row (IPOPT's `max_soc`), each only while the terminal
/// residual falls by the factor `κ_soc` = [`KAPPA_SOC`].
const MAX_SOC: usize = 4;
/// `κ_soc`: a correction is repeated only if the last one at least halved the terminal
/// residual. IPOPT's 0.99 repeats corrections that gain 1–2 %: on the youBot's first plans
/// those cost 2–3 evaluations per rejected step and were then backtracked anyway
/// (`docs/solver.md`, "Second-order correction").
const KAPPA_SOC: f64 = 0.5;

/// How the search along one Newton step ended.
pub(super) enum Search {
    /// A trial met the Armijo condition: step length `alpha`, step length `alpha_z` of the
    /// constraint multipliers, and the merit before and at the trial. The trial's slacks,
    /// residual and stage derivatives are in the `_trial` buffers of the workspace.
    Accepted {
        alpha: f64,
        /// The homotopy guard refused a longer trial of this step (its trajectory entered
        /// an ellipse): the iterate is held at an ellipse's edge.
        blocked: bool,
        /// The accepted trial is the second-order correction of the first.
        corrected: bool,
        alpha_z: f64,
        merit0: f64,
        merit: f64,
    },
    /// The step is not a descent direction of the merit (regularise and retry).
    NotDescent,
    /// No trial down to [`MIN_STEP`] was acceptable (the trials overwrote the rollout in
    /// `ws`).
    NoDecrease,
    /// The deadline passed before a trial was accepted (the iterate is unchanged; the trials
    /// may have overwritten the rollout in `ws`).
    OutOfTime,
}

/// What the search needs to know about a Newton step `d = nw.riccati.step` at `u`.
pub(super) struct Direction {
    /// Largest step length keeping slacks at a fraction `τ` of their value.
    pub alpha_max: f64,
    /// Step length of the constraint multipliers `z` (fraction to the boundary).
    pub alpha_z: f64,
    /// Merit `φ_μ(u) + ρ‖F1(u)‖₁` at `u`.
    pub merit0: f64,
    /// `∇φ_μᵀd`.
    pub gd: f64,
    /// `‖F1(u)‖₁`.
    pub l1: f64,
}

impl Direction {
    /// The merit's directional derivative `∇φ_μᵀd − ρ‖F1‖₁`.
    pub fn slope(&self, rho: f64) -> f64 {
        self.gd - rho * self.l1
    }
}

/// The dual step `δz`, the fraction-to-the-boundary lengths and the merit's value and
/// gradient along the Newton step, with the penalty update `ρ ← max(ρ, 2‖ν‖∞)`; `None` when
/// the step is not a descent direction of the merit.
pub(super) fn direction(
    u: &[f64],
    nw: &mut NewtonWorkspace,
    mu: f64,
    tau: f64,
    rho: &mut f64,
    j_cost: f64,
) -> Option<Direction> {
    let (nu, k, mc) = (nw.nu, nw.horizon, nw.mc);
    let set = nw.set;
    let (alpha_max, alpha_z) = dual_step(u, nw, mu, tau);
    // Merit and its directional derivative.
    *rho = rho.max(
        2.0 * nw
            .riccati
            .nu_new
            .iter()
            .fold(0.0_f64, |a, v| a.max(v.abs())),
    );
    let mut log_sum = 0.0;
    for s in &nw.slack {
        log_sum += s.ln();
    }
    let l1 = l1_norm(&nw.resid);
    let merit0 = j_cost - mu * log_sum + *rho * l1;
    nw.rhs_u.copy_from_slice(&nw.adjoint.grad);
    for t in 0..k {
        set.add_barrier_terms(
            &u[t * nu..(t + 1) * nu],
            &nw.z[t * mc..(t + 1) * mc],
            &nw.slack[t * mc..(t + 1) * mc],
            mu,
            None,
            &mut nw.rhs_u[t * nu..(t + 1) * nu],
        );
    }
    let gd: f64 = nw
        .rhs_u
        .iter()
        .zip(&nw.riccati.step)
        .map(|(g, d)| g * d)
        .sum::<f64>();
    let dir = Direction {
        alpha_max,
        alpha_z,
        merit0,
        gd,
        l1,
    };
    let slope = dir.slope(*rho);
    (!slope.is_nan() && slope <= 0.0).then_some(dir)
}

/// The dual step `δz = μ/s − z + (z/s) ∇cᵀδu` (from `δs = −∇cᵀδu`) of the step
/// `nw.riccati.step` into `nw.dz`, and the fraction-to-the-boundary lengths of the slacks
/// (exact for the quadratic ball slack) and of `z`.
fn dual_step(u: &[f64], nw: &mut NewtonWorkspace, mu: f64, tau: f64) -> (f64, f64) {
    let (nu, k, mc) = (nw.nu, nw.horizon, nw.mc);
    let set = nw.set;
    let step = &nw.riccati.step;
    for t in 0..k {
        let ut = &u[t * nu..(t + 1) * nu];
        let d = &step[t * nu..(t + 1) * nu];
        for j in 0..mc {
            let (z, s) = (nw.z[t * mc + j], nw.slack[t * mc + j]);
            nw.dz[t * mc + j] = mu / s - z + z / s * set.grad_dot(ut, j, d);
        }
    }
    let mut alpha_max = 1.0_f64;
    for t in 0..k {
        let ut = &u[t * nu..(t + 1) * nu];
        let d = &step[t * nu..(t + 1) * nu];
        alpha_max = alpha_max.min(set.max_step(ut, d, &nw.slack[t * mc..(t + 1) * mc], tau));
    }
    let mut alpha_z = 1.0_f64;
    for (z, dz) in nw.z.iter().zip(&nw.dz) {
        if *dz < 0.0 {
            alpha_z = alpha_z.min(-tau * z / dz);
        }
    }
    (alpha_max, alpha_z)
}

/// A second-order correction of the `rejected` first trial `u + α d` (IPOPT's, Wächter & Biegler
/// 2006 §2.4; Nocedal & Wright §15.6): the same LQ step with the terminal residual replaced
/// by `c_soc = α F1(u) + F1(u + α d)`, which only re-solves the `n_goal × n_goal` system of the
/// Riccati step ([`super::riccati::Riccati::combine`]: the gains do not change). A full step
/// along a curved terminal constraint (the mecanum base's heading turns the goal residual)
/// raises the residual to second order and the merit rejects it (the Maratos effect); the
/// corrected step bends back onto the constraint. Tried only when the trial did not lower
/// `‖F1‖₁`, then repeated (`c_soc ← α_soc c_soc + F1(u + α_soc d_soc)`) up to [`MAX_SOC`] times
/// while the residual falls by [`KAPPA_SOC`]; a corrected trial is accepted on the Armijo
/// condition of the original step. Otherwise the original step, multipliers and dual step are
/// put back and `None` returned.
#[allow(clippy::too_many_arguments)]
fn second_order_correction(
    p: &Problem,
    u: &[f64],
    ws: &mut Workspace,
    nw: &mut NewtonWorkspace,
    rejected: &Trial,
    tau: f64,
    dir: &Direction,
    evaluations: &mut usize,
    blocked: &mut bool,
) -> Option<Search> {
    let Trial {
        alpha,
        mu,
        rho,
        guard,
        ..
    } = *rejected;
    let l1_trial = l1_norm(&nw.resid_trial);
    if nw.resid.is_empty() || l1_trial <= SOC_MIN_RESIDUAL || l1_trial < dir.l1 {
        return None;
    }
    nw.step_kept.copy_from_slice(&nw.riccati.step);
    nw.nu_kept.copy_from_slice(&nw.riccati.nu_new);
    nw.dz_kept.copy_from_slice(&nw.dz);
    for ((c, r), rt) in nw.c_soc.iter_mut().zip(&nw.resid).zip(&nw.resid_trial) {
        *c = alpha * r + rt;
    }
    let threshold = armijo_bound(dir.merit0, alpha, dir.slope(rho));
    let mut theta = l1_trial;
    for p_soc in 0..MAX_SOC {
        if !nw.riccati.combine(&nw.c_soc) {
            break;
        }
        let (alpha_soc, alpha_z) = dual_step(u, nw, mu, tau);
        let derivatives = p_soc == 0;
        let trial = Trial {
            alpha: alpha_soc,
            mu,
            rho,
            guard,
            derivatives,
        };
        let Some(m) = merit_along_step(p, u, ws, nw, &trial, evaluations, blocked) else {
            break;
        };
        if m <= threshold {
            keep_derivatives(p, ws, nw, derivatives, evaluations);
            return Some(Search::Accepted {
                alpha: alpha_soc,
                blocked: *blocked,
                corrected: true,
                alpha_z,
                merit0: dir.merit0,
                merit: m,
            });
        }
        let theta_new = l1_norm(&nw.resid_trial);
        if theta_new > KAPPA_SOC * theta {
            break;
        }
        theta = theta_new;
        for (c, rt) in nw.c_soc.iter_mut().zip(&nw.resid_trial) {
            *c = alpha_soc * *c + rt;
        }
    }
    nw.riccati.step.copy_from_slice(&nw.step_kept);
    nw.riccati.nu_new.copy_from_slice(&nw.nu_kept);
    nw.dz.copy_from_slice(&nw.dz_kept);
    None
}

/// Searches along the Newton step `nw.riccati.step` from `u` for the barrier parameter `mu`:
/// [`direction`], then backtracking from the fraction-to-the-boundary length on the Armijo
/// condition, no trial started past `deadline`. `evaluations` counts the trials.
#[allow(clippy::too_many_arguments)]
pub(super) fn search(
    p: &Problem,
    u: &[f64],
    ws: &mut Workspace,
    nw: &mut NewtonWorkspace,
    mu: f64,
    tau: f64,
    rho: &mut f64,
    j_cost: f64,
    guard: bool,
    deadline: Option<Instant>,
    speculate: &mut bool,
    evaluations: &mut usize,
) -> Search {
    let Some(dir) = direction(u, nw, mu, tau, rho, j_cost) else {
        return Search::NotDescent;
    };
    let (merit0, slope) = (dir.merit0, dir.slope(*rho));
    let mut alpha = dir.alpha_max;
    // With `speculate` (the last search took its first trial) the first trial is evaluated
    // with its stage derivatives, kept for the next iteration if it is accepted; otherwise,
    // and for the backtracking trials after it, the cost alone, and the accepted trial then
    // once more with derivatives. The values are the same to the last bit either way, so
    // this only decides which evaluations are wasted: a rejected trial's derivatives, or an
    // accepted one's second evaluation.
    let mut first = true;
    let mut blocked = false;
    while alpha >= MIN_STEP {
        if deadline.is_some_and(|d| Instant::now() > d) {
            return Search::OutOfTime;
        }
        let derivatives = first && *speculate;
        let trial = Trial {
            alpha,
            mu,
            rho: *rho,
            guard,
            derivatives,
        };
        // Halving, or the minimiser of the quadratic through the merit at 0 (value and
        // slope) and at `α` when the trial's merit says where it lies, kept in [α/10, α/2].
        let mut next = 0.5 * alpha;
        if let Some(m) = merit_along_step(p, u, ws, nw, &trial, evaluations, &mut blocked) {
            next = backtrack(merit0, slope, alpha, m);
            if m <= armijo_bound(merit0, alpha, slope) {
                keep_derivatives(p, ws, nw, derivatives, evaluations);
                *speculate = first;
                return Search::Accepted {
                    alpha,
                    blocked,
                    corrected: false,
                    alpha_z: dir.alpha_z,
                    merit0,
                    merit: m,
                };
            }
            if first {
                if let Some(found) = second_order_correction(
                    p,
                    u,
                    ws,
                    nw,
                    &trial,
                    tau,
                    &dir,
                    evaluations,
                    &mut blocked,
                ) {
                    *speculate = false;
                    return found;
                }
            }
        }
        alpha = next;
        first = false;
    }
    Search::NoDecrease
}

/// The next step length after a rejected trial `α` with merit `m`: the minimiser of the
/// quadratic `q(a) = φ₀ + φ'₀ a + c a²` through `q(α) = m`,
///
/// ```text
/// α⁺ = −φ'₀ α² / (2 (m − φ₀ − φ'₀ α)),   safeguarded to [α/10, α/2]
/// ```
///
/// (Nocedal & Wright §3.5), or `α/2` when the trial says nothing about the curvature
/// (`c ≤ 0`, or a value that is not finite).
fn backtrack(merit0: f64, slope: f64, alpha: f64, m: f64) -> f64 {
    let curvature = m - merit0 - slope * alpha;
    if curvature > 0.0 && curvature.is_finite() {
        (-slope * alpha * alpha / (2.0 * curvature)).clamp(0.1 * alpha, 0.5 * alpha)
    } else {
        0.5 * alpha
    }
}

/// `‖v‖₁`.
fn l1_norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x.abs()).sum()
}

/// The Armijo condition's bound on a trial's merit, `φ₀ + c α φ'₀`, with a `10ε|φ₀|`
/// allowance for rounding.
fn armijo_bound(merit0: f64, alpha: f64, slope: f64) -> f64 {
    merit0 + ARMIJO * alpha * slope + 10.0 * f64::EPSILON * merit0.abs()
}

/// One trial of a line search: its step length along `nw.riccati.step`, the barrier
/// parameter and penalty of its merit, the homotopy guard, and whether to evaluate it with
/// its stage derivatives.
#[derive(Clone, Copy)]
struct Trial {
    alpha: f64,
    mu: f64,
    rho: f64,
    guard: bool,
    derivatives: bool,
}

/// [`merit_at_trial`] at `u + α d` for the step `d = nw.riccati.step` (counted in
/// `evaluations`).
fn merit_along_step(
    p: &Problem,
    u: &[f64],
    ws: &mut Workspace,
    nw: &mut NewtonWorkspace,
    trial: &Trial,
    evaluations: &mut usize,
    blocked: &mut bool,
) -> Option<f64> {
    for ((x, u), d) in nw.trial.iter_mut().zip(u).zip(&nw.riccati.step) {
        *x = u + trial.alpha * d;
    }
    *evaluations += 1;
    merit_at_trial(
        p,
        ws,
        nw,
        trial.mu,
        trial.rho,
        trial.guard,
        trial.derivatives,
        blocked,
    )
}

/// The stage derivatives of `nw.trial` into `nw.sd_trial`, keeping the current iterate's
/// obstacle Hessian blocks when `nw.stale_hessian` says so; returns the total cost.
fn trial_derivatives(p: &Problem, ws: &mut Workspace, nw: &mut NewtonWorkspace) -> f64 {
    let stale = nw.stale_hessian.then_some(&nw.sd);
    let info = nw.info_hessians.as_deref();
    stage_derivatives_with(p, &nw.trial, ws, &mut nw.sd_trial, stale, info).total
}

/// An accepted trial evaluated by value only gets its stage derivatives (the next iterate's):
/// the same total to the last bit, since `evaluate` and `stage_derivatives` share their
/// arithmetic (tested in `planner::obstacles`).
fn keep_derivatives(
    p: &Problem,
    ws: &mut Workspace,
    nw: &mut NewtonWorkspace,
    derivatives: bool,
    evaluations: &mut usize,
) {
    if !derivatives {
        nw.j_trial = trial_derivatives(p, ws, nw);
        *evaluations += 1;
    }
}

/// Barrier merit `φ_μ(u) + ρ‖F1(u)‖₁` at `nw.trial`, or `None` outside the saturation
/// interior, when the cost is not finite, or (with `guard`) when the trial trajectory enters
/// an obstacle ellipse. Fills `nw.slack_trial`, `nw.resid_trial` and, with `derivatives`,
/// the trial's stage derivatives `nw.sd_trial` (reused as the next iterate's when accepted);
/// without, the cost alone (no barrier Hessians, no Jacobians), to the last bit the same
/// value. Sets `blocked` when the guard refused the trial.
#[allow(clippy::too_many_arguments)]
pub(super) fn merit_at_trial(
    p: &Problem,
    ws: &mut Workspace,
    nw: &mut NewtonWorkspace,
    mu: f64,
    rho: f64,
    guard: bool,
    derivatives: bool,
    blocked: &mut bool,
) -> Option<f64> {
    let (nu, mc) = (nw.nu, nw.mc);
    let mut log_sum = 0.0;
    for t in 0..nw.horizon {
        let s = &mut nw.slack_trial[t * mc..(t + 1) * mc];
        nw.set.slacks(&nw.trial[t * nu..(t + 1) * nu], s);
        for v in s.iter() {
            if v.is_nan() || *v <= 0.0 {
                return None;
            }
            log_sum += v.ln();
        }
    }
    let j = if derivatives {
        trial_derivatives(p, ws, nw)
    } else {
        evaluate(p, &nw.trial, ws, None).total
    };
    if !j.is_finite() {
        return None;
    }
    if guard && p.trajectory_enters_obstacle(&ws.xs) {
        *blocked = true;
        return None;
    }
    nw.j_trial = j;
    terminal_from_last_rollout(p, ws, &mut nw.resid_trial);
    let l1 = l1_norm(&nw.resid_trial);
    Some(j - mu * log_sum + rho * l1)
}

#[cfg(test)]
mod tests {
    use super::backtrack;

    /// On a quadratic merit the interpolated step is its minimiser (inside the safeguard), the
    /// safeguard holds at both ends, and a trial without curvature information halves.
    #[test]
    fn backtracking_interpolates_a_quadratic_merit_and_keeps_its_safeguards() {
        // φ(a) = 10 − 4a + 20a²: minimiser 0.1; a rejected full step φ(1) = 26.
        let phi = |a: f64| 10.0 - 4.0 * a + 20.0 * a * a;
        let next = backtrack(phi(0.0), -4.0, 1.0, phi(1.0));
        assert!((next - 0.1).abs() < 1e-12, "{next}");
        // The minimiser 0.4 of φ(a) = 10 − 4a + 5a² after a trial at 0.5 is above α/2.
        let phi = |a: f64| 10.0 - 4.0 * a + 5.0 * a * a;
        assert_eq!(backtrack(phi(0.0), -4.0, 0.5, phi(0.5)), 0.25);
        // A very sharp rise: the minimiser far below α/10 is clamped to α/10.
        assert_eq!(backtrack(0.0, -1.0, 1.0, 1e6), 0.1);
        // No curvature (a merit below the tangent) or a non-finite trial: halve.
        assert_eq!(backtrack(0.0, -1.0, 1.0, -2.0), 0.5);
        assert_eq!(backtrack(0.0, -1.0, 1.0, f64::INFINITY), 0.5);
        assert_eq!(backtrack(0.0, -1.0, 1.0, f64::NAN), 0.5);
    }
}
