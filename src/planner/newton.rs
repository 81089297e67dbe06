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
//! with slacks `s = −c(u_t) > 0` of the saturation: `c = (‖u_t‖² − u_max²)/2` for the ball,
//! `c = ±u_{tj} − ω_max` for the box. Newton on the perturbed KKT conditions
//! `∇J + Σ z ∇c + JF1ᵀ ν = 0`, `z s = μ`, with `δz` eliminated (Nocedal & Wright, §19.3),
//! gives the equality-constrained quadratic programme
//!
//! ```text
//! min_δu  ½ δuᵀ (H + Σ_j [z_j ∇²c_j + (z_j/s_j) ∇c_j ∇c_jᵀ] + δ_w I) δu + ∇φ_μᵀ δu
//! s.t.    JF1 δu + F1 = 0,
//! ```
//!
//! where `H` is the Gauss–Newton Hessian of `J` (exact stage Hessians of the information
//! and obstacle terms and of the effort; second derivatives of `f` dropped, exact for the
//! point robot). In the states `δx_{t+1} = A_t δx_t + B_t δu_t` it is a discrete-time LQ
//! problem with stage costs coupling `x_t, x_{t+1}` (the segment integrals) and a terminal
//! equality. A Riccati backward pass with `1 + n_goal` right-hand sides (the free response
//! and one per terminal multiplier) and an `n_goal × n_goal` solve for `ν` gives the exact
//! step in `O(K (n_x³ + n_u³))`; a failed stage Cholesky means the reduced Hessian is not
//! positive definite and triggers Levenberg–Marquardt regularisation `δ_w`.
//!
//! Globalisation: fraction-to-boundary rule on `s` and `z`, Armijo backtracking on the
//! exact-penalty merit `φ_μ(u) + ρ‖F1(u)‖₁`, monotone (Fiacco–McCormick) decrease of `μ`
//! with IPOPT's superlinear rule (Wächter & Biegler 2006). Iterates stay strictly inside the
//! saturation set, so the returned plan satisfies it exactly.

// Small dense kernels (n_x, n_u ≤ 4) index several arrays in one loop.
#![allow(clippy::needless_range_loop)]

use super::problem::{
    stage_derivatives, terminal_from_last_rollout, terminal_residual, trajectory_enters_obstacle,
    Problem, StageDerivatives, Workspace,
};
use crate::model::Saturation;
use crate::{Error, Result};
use std::time::Instant;

/// Relative inward push of the initial guess away from the saturation boundary.
const BOUND_PUSH: f64 = 1e-2;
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
/// Weight `σ` of the exact terminal penalty added to the Riccati terminal value function (cost
/// units per squared state unit). Without it the inertia test asks for a positive definite
/// Hessian on the whole control space, which the non-convex obstacle barrier often violates at
/// a perfectly good constrained minimum, and the Levenberg–Marquardt shift that follows turns
/// Newton into slow gradient descent (`docs/solver.md`).
const TERMINAL_PENALTY: f64 = 1e3;
/// Stall test: relative merit decrease below which an accepted damped step (shortened by the
/// line search or Levenberg–Marquardt-shifted) counts as no progress, and how many such steps
/// in a row end the solve.
const STALL_DECREASE: f64 = 1e-10;
const STALL_ITERATIONS: usize = 5;
/// Armijo constant.
const ARMIJO: f64 = 1e-4;
/// Smallest accepted step length.
const MIN_STEP: f64 = 1e-12;
/// First Levenberg–Marquardt regulariser tried, its growth and its limit.
const REG_FIRST: f64 = 1e-4;
const REG_GROWTH: f64 = 8.0;
const REG_MAX: f64 = 1e12;

/// How the Newton solver ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum NewtonStatus {
    /// Optimality, complementarity and terminal tolerances met.
    Converged,
    /// Iteration limit.
    IterationLimit,
    /// Time limit.
    TimeLimit,
    /// No acceptable step could be found (e.g. a singular terminal constraint).
    Failed,
    /// [`STALL_ITERATIONS`] accepted steps in a row lowered the merit by less than
    /// [`STALL_DECREASE`] (relative): typically the homotopy guard holds the iterate at the
    /// edge of an ellipse that the soft barrier's optimum would enter.
    Stalled,
}

/// Counters and multipliers of one Newton solve.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct NewtonOutcome {
    pub status: NewtonStatus,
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
    nu: usize,
    horizon: usize,
    n1: usize,
    mc: usize,
    sd: StageDerivatives,
    sd_trial: StageDerivatives,
    j_trial: f64,
    z: Vec<f64>,
    dz: Vec<f64>,
    slack: Vec<f64>,
    slack_trial: Vec<f64>,
    gain: Vec<f64>,
    ff: Vec<f64>,
    du: Vec<f64>,
    dx: Vec<f64>,
    step: Vec<f64>,
    grad: Vec<f64>,
    vjp: Vec<f64>,
    rhs_u: Vec<f64>,
    trial: Vec<f64>,
    resid: Vec<f64>,
    resid_trial: Vec<f64>,
    nu_new: Vec<f64>,
    pm: Vec<f64>,
    pm_new: Vec<f64>,
    pv: Vec<f64>,
    pv_new: Vec<f64>,
    w: Vec<f64>,
    qxx: Vec<f64>,
    qux: Vec<f64>,
    quu: Vec<f64>,
    qu: Vec<f64>,
    lam: Vec<f64>,
    lam_next: Vec<f64>,
}

fn constraints_per_step(sat: Saturation, nu: usize) -> usize {
    match sat {
        Saturation::Ball { .. } => 1,
        Saturation::Box { .. } => 2 * nu,
    }
}

impl NewtonWorkspace {
    /// Buffers for `p`.
    pub fn new(p: &Problem) -> Self {
        let (nx, nu, k, n1) = (p.nx(), p.nu(), p.horizon, p.goal.len());
        let mc = constraints_per_step(p.model.saturation(), nu);
        let r = 1 + n1;
        Self {
            nx,
            nu,
            horizon: k,
            n1,
            mc,
            sd: StageDerivatives::new(nx, k),
            sd_trial: StageDerivatives::new(nx, k),
            j_trial: 0.0,
            z: vec![0.0; k * mc],
            dz: vec![0.0; k * mc],
            slack: vec![0.0; k * mc],
            slack_trial: vec![0.0; k * mc],
            gain: vec![0.0; k * nu * nx],
            ff: vec![0.0; r * k * nu],
            du: vec![0.0; r * k * nu],
            dx: vec![0.0; r * (k + 1) * nx],
            step: vec![0.0; k * nu],
            grad: vec![0.0; k * nu],
            vjp: vec![0.0; k * nu],
            rhs_u: vec![0.0; k * nu],
            trial: vec![0.0; k * nu],
            resid: vec![0.0; n1],
            resid_trial: vec![0.0; n1],
            nu_new: vec![0.0; n1],
            pm: vec![0.0; nx * nx],
            pm_new: vec![0.0; nx * nx],
            pv: vec![0.0; r * nx],
            pv_new: vec![0.0; r * nx],
            w: vec![0.0; nx * nx],
            qxx: vec![0.0; nx * nx],
            qux: vec![0.0; nu * nx],
            quu: vec![0.0; nu * nu],
            qu: vec![0.0; r * nu],
            lam: vec![0.0; 2 * nx],
            lam_next: vec![0.0; 2 * nx],
        }
    }

    /// Whether the buffers fit `p`.
    pub fn fits(&self, p: &Problem) -> bool {
        self.nx == p.nx()
            && self.nu == p.nu()
            && self.horizon == p.horizon
            && self.n1 == p.goal.len()
            && self.mc == constraints_per_step(p.model.saturation(), p.nu())
            && self.sd.fits(p)
    }
}

/// Slacks `s = −c(u_t) > 0` of one step's saturation constraints.
#[inline(always)]
fn slacks(sat: Saturation, ut: &[f64], out: &mut [f64]) {
    match sat {
        Saturation::Ball { radius } => {
            out[0] = 0.5 * (radius * radius - ut.iter().map(|v| v * v).sum::<f64>());
        }
        Saturation::Box { limit } => {
            let nu = ut.len();
            for j in 0..nu {
                out[j] = limit - ut[j];
                out[nu + j] = limit + ut[j];
            }
        }
    }
}

/// `∇c_jᵀ d` for constraint `j` of one step.
#[inline(always)]
fn grad_c_dot(sat: Saturation, ut: &[f64], j: usize, d: &[f64]) -> f64 {
    match sat {
        Saturation::Ball { .. } => ut.iter().zip(d).map(|(a, b)| a * b).sum(),
        Saturation::Box { .. } => {
            let nu = ut.len();
            if j < nu {
                d[j]
            } else {
                -d[j - nu]
            }
        }
    }
}

/// Adds `Σ_j (z_j ∇²c_j + (z_j/s_j) ∇c_j ∇c_jᵀ)` into `quu` (row-major `n_u × n_u`) and the
/// barrier gradient `Σ_j (μ/s_j) ∇c_j` into `g`.
#[inline(always)]
fn add_barrier_terms(
    sat: Saturation,
    ut: &[f64],
    z: &[f64],
    s: &[f64],
    mu: f64,
    quu: Option<&mut [f64]>,
    g: &mut [f64],
) {
    let nu = ut.len();
    match sat {
        Saturation::Ball { .. } => {
            let ratio = z[0] / s[0];
            for i in 0..nu {
                g[i] += mu / s[0] * ut[i];
            }
            if let Some(q) = quu {
                for i in 0..nu {
                    q[i * nu + i] += z[0];
                    for j in 0..nu {
                        q[i * nu + j] += ratio * ut[i] * ut[j];
                    }
                }
            }
        }
        Saturation::Box { .. } => {
            for i in 0..nu {
                g[i] += mu / s[i] - mu / s[nu + i];
            }
            if let Some(q) = quu {
                for i in 0..nu {
                    q[i * nu + i] += z[i] / s[i] + z[nu + i] / s[nu + i];
                }
            }
        }
    }
}

/// In-place Cholesky `A = L Lᵀ` of a row-major `n × n` matrix: the strict lower triangle
/// holds `L`, the diagonal holds `1/L_jj` (the solves multiply instead of divide).
/// Returns `false` if `A` is not (numerically) positive definite.
#[inline(always)]
fn cholesky(a: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d.is_nan() || d <= 0.0 || d.is_infinite() {
            return false;
        }
        let inv = 1.0 / d.sqrt();
        a[j * n + j] = inv;
        for i in j + 1..n {
            let mut v = a[i * n + j];
            for k in 0..j {
                v -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = v * inv;
        }
    }
    true
}

/// Solves `L Lᵀ x = b` in place, `L` as left by [`cholesky`].
#[inline(always)]
fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut v = b[i];
        for k in 0..i {
            v -= l[i * n + k] * b[k];
        }
        b[i] = v * l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut v = b[i];
        for k in i + 1..n {
            v -= l[k * n + i] * b[k];
        }
        b[i] = v * l[i * n + i];
    }
}

/// Solves the small dense system `m x = b` (row-major `n × n`) by Gaussian elimination with
/// partial pivoting, in place; `false` if it is singular.
fn small_solve(m: &mut [f64], n: usize, b: &mut [f64]) -> bool {
    let scale = m.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    for c in 0..n {
        let piv = (c..n)
            .max_by(|&i, &j| m[i * n + c].abs().total_cmp(&m[j * n + c].abs()))
            .unwrap_or(c);
        if m[piv * n + c].abs().is_nan() || m[piv * n + c].abs() <= 1e-14 * scale {
            return false;
        }
        if piv != c {
            for k in 0..n {
                m.swap(c * n + k, piv * n + k);
            }
            b.swap(c, piv);
        }
        for r in c + 1..n {
            let f = m[r * n + c] / m[c * n + c];
            for k in c..n {
                m[r * n + k] -= f * m[c * n + k];
            }
            b[r] -= f * b[c];
        }
    }
    for r in (0..n).rev() {
        let mut v = b[r];
        for k in r + 1..n {
            v -= m[r * n + k] * b[k];
        }
        b[r] = v / m[r * n + r];
    }
    b.iter().all(|v| v.is_finite())
}

/// Riccati backward pass and forward sweeps for the LQ step; fills `nw.step` and
/// `nw.nu_new`. Returns `false` when a stage `Q_uu` is not positive definite (regularise)
/// or the terminal system is singular.
///
/// The kernels are loops over `n_x`, `n_u ≤ 4`; for the shipped models' sizes they are
/// instantiated with the sizes as compile-time constants, which lets the compiler unroll
/// them (the same operations in the same order: bit-identical results, 2–3× faster).
fn newton_step(
    p: &Problem,
    u: &[f64],
    ws: &Workspace,
    nw: &mut NewtonWorkspace,
    mu: f64,
    reg: f64,
) -> bool {
    match (nw.nx, nw.nu) {
        (2, 2) => newton_step_sized::<2, 2>(p, u, ws, nw, mu, reg),
        (3, 4) => newton_step_sized::<3, 4>(p, u, ws, nw, mu, reg),
        _ => newton_step_sized::<0, 0>(p, u, ws, nw, mu, reg),
    }
}

/// [`newton_step`] for `n_x = NX`, `n_u = NU` (`0, 0`: the sizes of `nw`, at run time).
#[inline(always)]
fn newton_step_sized<const NX: usize, const NU: usize>(
    p: &Problem,
    u: &[f64],
    ws: &Workspace,
    nw: &mut NewtonWorkspace,
    mu: f64,
    reg: f64,
) -> bool {
    let (nx, nu) = if NX == 0 { (nw.nx, nw.nu) } else { (NX, NU) };
    let (k, n1) = (nw.horizon, nw.n1);
    let r = 1 + n1;
    let sat = p.model.saturation();
    let mc = nw.mc;
    // Terminal value function.
    nw.pm
        .copy_from_slice(&nw.sd.hxx[k * nx * nx..(k + 1) * nx * nx]);
    nw.pv.iter_mut().for_each(|v| *v = 0.0);
    nw.pv[..nx].copy_from_slice(&nw.sd.gx[k * nx..(k + 1) * nx]);
    for i in 0..n1 {
        nw.pv[(1 + i) * nx + i] = 1.0;
    }
    // Exact penalty on the linearised terminal constraint, `σ/2 ‖C δx_K + F1‖²`: zero on the
    // constraint, so the step and `ν` are unchanged, but the stage Cholesky now succeeds
    // whenever the Hessian is positive definite on the constraint's null space (Finsler's
    // lemma) instead of on the whole space.
    for i in 0..n1 {
        nw.pm[i * nx + i] += TERMINAL_PENALTY;
        nw.pv[i] += TERMINAL_PENALTY * nw.resid[i];
    }
    for t in (0..k).rev() {
        let a = ws.jacobian_a(t);
        let b = ws.jacobian_b(t);
        let hc = &nw.sd.hcross[t * nx * nx..(t + 1) * nx * nx];
        // W = P A + Hcᵀ.
        for i in 0..nx {
            for j in 0..nx {
                let mut s = hc[j * nx + i];
                for l in 0..nx {
                    s += nw.pm[i * nx + l] * a[(l, j)];
                }
                nw.w[i * nx + j] = s;
            }
        }
        // Q_xx = h_xx + Aᵀ W + Hc A.
        let hx = &nw.sd.hxx[t * nx * nx..(t + 1) * nx * nx];
        for i in 0..nx {
            for j in 0..nx {
                let mut s = hx[i * nx + j];
                for l in 0..nx {
                    s += a[(l, i)] * nw.w[l * nx + j] + hc[i * nx + l] * a[(l, j)];
                }
                nw.qxx[i * nx + j] = s;
            }
        }
        // Q_ux = Bᵀ W,  Q_uu = R + Bᵀ P B.
        for i in 0..nu {
            for j in 0..nx {
                let mut s = 0.0;
                for l in 0..nx {
                    s += b[(l, i)] * nw.w[l * nx + j];
                }
                nw.qux[i * nx + j] = s;
            }
            for j in 0..nu {
                let mut s = 0.0;
                for l in 0..nx {
                    let mut pb = 0.0;
                    for m in 0..nx {
                        pb += nw.pm[l * nx + m] * b[(m, j)];
                    }
                    s += b[(l, i)] * pb;
                }
                nw.quu[i * nu + j] = s;
            }
        }
        let ut = &u[t * nu..(t + 1) * nu];
        for j in 0..nu {
            nw.quu[j * nu + j] += 2.0 * p.effort_weight[j] + reg;
        }
        // q_u for each right-hand side; the free response carries the stage gradient.
        nw.qu.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..nu {
            nw.qu[j] = 2.0 * p.effort_weight[j] * ut[j];
        }
        add_barrier_terms(
            sat,
            ut,
            &nw.z[t * mc..(t + 1) * mc],
            &nw.slack[t * mc..(t + 1) * mc],
            mu,
            Some(&mut nw.quu),
            &mut nw.qu[..nu],
        );
        for rr in 0..r {
            for j in 0..nu {
                let mut s = 0.0;
                for l in 0..nx {
                    s += b[(l, j)] * nw.pv[rr * nx + l];
                }
                nw.qu[rr * nu + j] += s;
            }
        }
        if !cholesky(&mut nw.quu, nu) {
            return false;
        }
        // Gains K_t = −Q_uu⁻¹ Q_ux (column by column), k_t = −Q_uu⁻¹ q_u.
        let gain = &mut nw.gain[t * nu * nx..(t + 1) * nu * nx];
        let mut col = [0.0; 16];
        for j in 0..nx {
            for i in 0..nu {
                col[i] = -nw.qux[i * nx + j];
            }
            cholesky_solve(&nw.quu, nu, &mut col[..nu]);
            for i in 0..nu {
                gain[i * nx + j] = col[i];
            }
        }
        for rr in 0..r {
            let ff = &mut nw.ff[(rr * k + t) * nu..(rr * k + t + 1) * nu];
            for i in 0..nu {
                ff[i] = -nw.qu[rr * nu + i];
            }
            cholesky_solve(&nw.quu, nu, ff);
        }
        if t == 0 {
            break;
        }
        // P_t = Q_xx + Q_uxᵀ K_t,  p_t = q_x + Q_uxᵀ k_t (q_x = [r = 0] g_x + Aᵀ p).
        for i in 0..nx {
            for j in 0..nx {
                let mut s = nw.qxx[i * nx + j];
                for l in 0..nu {
                    s += nw.qux[l * nx + i] * gain[l * nx + j];
                }
                nw.pm_new[i * nx + j] = s;
            }
        }
        for i in 0..nx {
            for j in 0..i {
                let m = 0.5 * (nw.pm_new[i * nx + j] + nw.pm_new[j * nx + i]);
                nw.pm_new[i * nx + j] = m;
                nw.pm_new[j * nx + i] = m;
            }
        }
        for rr in 0..r {
            let ff = &nw.ff[(rr * k + t) * nu..(rr * k + t + 1) * nu];
            for i in 0..nx {
                let mut s = if rr == 0 { nw.sd.gx[t * nx + i] } else { 0.0 };
                for l in 0..nx {
                    s += a[(l, i)] * nw.pv[rr * nx + l];
                }
                for l in 0..nu {
                    s += nw.qux[l * nx + i] * ff[l];
                }
                nw.pv_new[rr * nx + i] = s;
            }
        }
        std::mem::swap(&mut nw.pm, &mut nw.pm_new);
        std::mem::swap(&mut nw.pv, &mut nw.pv_new);
    }
    // Forward sweeps, one per right-hand side, interleaved stage by stage (independent
    // recurrences: the interleaving only overlaps their latencies).
    for rr in 0..r {
        nw.dx[rr * (k + 1) * nx..rr * (k + 1) * nx + nx]
            .iter_mut()
            .for_each(|v| *v = 0.0);
    }
    for t in 0..k {
        let a = ws.jacobian_a(t);
        let b = ws.jacobian_b(t);
        let gain = &nw.gain[t * nu * nx..(t + 1) * nu * nx];
        for rr in 0..r {
            let dx = &mut nw.dx[rr * (k + 1) * nx..(rr + 1) * (k + 1) * nx];
            let du = &mut nw.du[(rr * k + t) * nu..(rr * k + t + 1) * nu];
            let ff = &nw.ff[(rr * k + t) * nu..(rr * k + t + 1) * nu];
            let (head, tail) = dx.split_at_mut((t + 1) * nx);
            let x = &head[t * nx..];
            for i in 0..nu {
                let mut s = ff[i];
                for j in 0..nx {
                    s += gain[i * nx + j] * x[j];
                }
                du[i] = s;
            }
            for i in 0..nx {
                let mut s = 0.0;
                for j in 0..nx {
                    s += a[(i, j)] * x[j];
                }
                for j in 0..nu {
                    s += b[(i, j)] * du[j];
                }
                tail[i] = s;
            }
        }
    }
    // Terminal multipliers: Σ_r ν_r δx^r_K[goal] = −(F1 + δx⁰_K[goal]).
    let mut m = [0.0; 64];
    for i in 0..n1 {
        for rr in 1..r {
            m[i * n1 + rr - 1] = nw.dx[(rr * (k + 1) + k) * nx + i];
        }
        nw.nu_new[i] = -(nw.resid[i] + nw.dx[k * nx + i]);
    }
    if !small_solve(&mut m[..n1 * n1], n1, &mut nw.nu_new) {
        return false;
    }
    for i in 0..k * nu {
        let mut s = nw.du[i];
        for rr in 1..r {
            s += nw.nu_new[rr - 1] * nw.du[rr * k * nu + i];
        }
        nw.step[i] = s;
    }
    nw.step.iter().all(|v| v.is_finite())
}

/// `∇J` (into `nw.grad`) and `JF1ᵀ ν` (into `nw.vjp`) by one adjoint pass over the stored
/// stage derivatives and Jacobians.
fn adjoint(p: &Problem, u: &[f64], ws: &Workspace, nw: &mut NewtonWorkspace, nu_mult: &[f64]) {
    match (nw.nx, nw.nu) {
        (2, 2) => adjoint_sized::<2, 2>(p, u, ws, nw, nu_mult),
        (3, 4) => adjoint_sized::<3, 4>(p, u, ws, nw, nu_mult),
        _ => adjoint_sized::<0, 0>(p, u, ws, nw, nu_mult),
    }
}

/// [`adjoint`] for `n_x = NX`, `n_u = NU` (`0, 0`: at run time), as [`newton_step_sized`].
#[inline(always)]
fn adjoint_sized<const NX: usize, const NU: usize>(
    p: &Problem,
    u: &[f64],
    ws: &Workspace,
    nw: &mut NewtonWorkspace,
    nu_mult: &[f64],
) {
    let (nx, nu) = if NX == 0 { (nw.nx, nw.nu) } else { (NX, NU) };
    let k = nw.horizon;
    // lam[..nx]: cost adjoint, lam[nx..]: terminal adjoint.
    nw.lam[..nx].copy_from_slice(&nw.sd.gx[k * nx..(k + 1) * nx]);
    nw.lam[nx..].iter_mut().for_each(|v| *v = 0.0);
    nw.lam[nx..nx + nu_mult.len()].copy_from_slice(nu_mult);
    for t in (0..k).rev() {
        let a = ws.jacobian_a(t);
        let b = ws.jacobian_b(t);
        for j in 0..nu {
            let (mut g, mut v) = (2.0 * p.effort_weight[j] * u[t * nu + j], 0.0);
            for i in 0..nx {
                g += b[(i, j)] * nw.lam[i];
                v += b[(i, j)] * nw.lam[nx + i];
            }
            nw.grad[t * nu + j] = g;
            nw.vjp[t * nu + j] = v;
        }
        for j in 0..nx {
            let (mut g, mut v) = (nw.sd.gx[t * nx + j], 0.0);
            for i in 0..nx {
                g += a[(i, j)] * nw.lam[i];
                v += a[(i, j)] * nw.lam[nx + i];
            }
            nw.lam_next[j] = g;
            nw.lam_next[nx + j] = v;
        }
        std::mem::swap(&mut nw.lam, &mut nw.lam_next);
    }
}

fn non_finite(what: &str, value: f64) -> Error {
    Error::NonFinite {
        quantity: format!("planner {what}"),
        step: 0,
        value,
    }
}

/// Barrier merit `φ_μ(u) + ρ‖F1(u)‖₁` at `nw.trial`, or `None` outside the saturation
/// interior, when the cost is not finite, or (with `guard`) when the trial trajectory enters
/// an obstacle ellipse. Fills `nw.slack_trial`, `nw.resid_trial` and the
/// trial's stage derivatives `nw.sd_trial` (reused as the next iterate's when accepted, and
/// the same arithmetic as the current iterate's merit).
fn merit_at_trial(
    p: &Problem,
    ws: &mut Workspace,
    nw: &mut NewtonWorkspace,
    mu: f64,
    rho: f64,
    guard: bool,
) -> Option<f64> {
    let (nu, mc) = (nw.nu, nw.mc);
    let sat = p.model.saturation();
    let mut log_sum = 0.0;
    for t in 0..nw.horizon {
        let s = &mut nw.slack_trial[t * mc..(t + 1) * mc];
        slacks(sat, &nw.trial[t * nu..(t + 1) * nu], s);
        for v in s.iter() {
            if v.is_nan() || *v <= 0.0 {
                return None;
            }
            log_sum += v.ln();
        }
    }
    let j = stage_derivatives(p, &nw.trial, ws, &mut nw.sd_trial).total;
    if !j.is_finite()
        || (guard && trajectory_enters_obstacle(p.model, &ws.xs, &p.balls, &p.obstacles))
    {
        return None;
    }
    nw.j_trial = j;
    terminal_from_last_rollout(p, ws, &mut nw.resid_trial);
    let l1: f64 = nw.resid_trial.iter().map(|v| v.abs()).sum();
    Some(j - mu * log_sum + rho * l1)
}

/// Runs the interior-point Newton method from `u` (overwritten). `y0` seeds the terminal
/// multipliers of the first optimality test.
///
/// # Errors
/// [`Error::NonFinite`] when the cost or its derivatives are not finite at an accepted
/// iterate (trial points with a non-finite cost are rejected by the line search instead).
pub(crate) fn solve_newton(
    p: &Problem,
    u: &mut [f64],
    y0: &[f64],
    settings: &super::settings::SolverSettings,
    nw: &mut NewtonWorkspace,
    ws: &mut Workspace,
    start: Instant,
) -> Result<NewtonOutcome> {
    let (nu, k, n1, mc) = (nw.nu, nw.horizon, nw.n1, nw.mc);
    let n = k * nu;
    let m_total = (k * mc) as f64;
    let sat = p.model.saturation();
    let tol = settings.tolerance;
    let mu_min = tol / 10.0;
    // Push the guess strictly inside the saturation set.
    for t in 0..k {
        let ut = &mut u[t * nu..(t + 1) * nu];
        match sat {
            Saturation::Ball { radius } => {
                let nrm = ut.iter().map(|v| v * v).sum::<f64>().sqrt();
                let lim = radius * (1.0 - BOUND_PUSH);
                if nrm > lim {
                    ut.iter_mut().for_each(|v| *v *= lim / nrm);
                }
            }
            Saturation::Box { limit } => {
                let lim = limit * (1.0 - BOUND_PUSH);
                ut.iter_mut().for_each(|v| *v = v.clamp(-lim, lim));
            }
        }
    }
    let mut mu = settings.barrier_initial;
    let mut multipliers = vec![0.0; n1];
    if y0.len() == n1 && y0.iter().all(|v| v.is_finite()) {
        multipliers.copy_from_slice(y0);
    }
    for t in 0..k {
        slacks(
            sat,
            &u[t * nu..(t + 1) * nu],
            &mut nw.slack[t * mc..(t + 1) * mc],
        );
    }
    for (z, s) in nw.z.iter_mut().zip(&nw.slack) {
        *z = mu / s;
    }
    let mut out = NewtonOutcome {
        status: NewtonStatus::IterationLimit,
        iterations: 0,
        barrier_updates: 1,
        evaluations: 0,
        multipliers: Vec::new(),
        terminal_infeasibility: f64::INFINITY,
        guarded: false,
    };
    let mut rho = 1.0_f64;
    let mut reg_last = 0.0_f64;
    let mut acceptable_run = 0;
    let mut stall_run = 0;
    let mut j_cost = stage_derivatives(p, u, ws, &mut nw.sd).total;
    out.evaluations += 1;
    if !j_cost.is_finite() {
        return Err(non_finite("cost", j_cost));
    }
    // Homotopy guard: from a collision-free start, no accepted step may carry the trajectory
    // into an ellipse (the barrier is soft; the paper keeps each plan in its initial class
    // by a limited line-search step). `stage_derivatives` left the rollout in `ws.xs`.
    let guard = !p.obstacles.is_empty()
        && !trajectory_enters_obstacle(p.model, &ws.xs, &p.balls, &p.obstacles);
    out.guarded = guard;
    terminal_residual(p, u, ws, &mut nw.resid);
    for _ in 0..settings.max_newton_iterations {
        if let Some(ms) = settings.max_time_ms {
            if start.elapsed().as_secs_f64() * 1e3 > ms {
                out.status = NewtonStatus::TimeLimit;
                break;
            }
        }
        adjoint(p, u, ws, nw, &multipliers);
        if nw.grad.iter().any(|g| !g.is_finite()) {
            return Err(non_finite("gradient", f64::NAN));
        }
        // Optimality errors (IPOPT's scaled E_μ).
        let z1: f64 = nw.z.iter().sum();
        let nu1: f64 = multipliers.iter().map(|v| v.abs()).sum();
        let s_d = (S_MAX.max((nu1 + z1) / (n1 as f64 + m_total))) / S_MAX;
        let s_c = (S_MAX.max(z1 / m_total)) / S_MAX;
        let mut dual_inf = 0.0_f64;
        for t in 0..k {
            let ut = &u[t * nu..(t + 1) * nu];
            for i in 0..nu {
                let mut g = nw.grad[t * nu + i] + nw.vjp[t * nu + i];
                for j in 0..mc {
                    let mut e = [0.0; 8];
                    e[i] = 1.0;
                    g += nw.z[t * mc + j] * grad_c_dot(sat, ut, j, &e[..nu]);
                }
                dual_inf = dual_inf.max(g.abs());
            }
        }
        let primal_inf = nw.resid.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let compl = |mu: f64| -> f64 {
            nw.z.iter()
                .zip(&nw.slack)
                .fold(0.0_f64, |a, (z, s)| a.max((z * s - mu).abs()))
        };
        let err = |mu: f64| (dual_inf / s_d).max(primal_inf).max(compl(mu) / s_c);
        if err(0.0) <= tol && primal_inf <= settings.constraint_tolerance {
            out.status = NewtonStatus::Converged;
            break;
        }
        let acceptable = err(0.0) <= ACCEPTABLE_FACTOR * tol
            && compl(0.0) <= tol
            && primal_inf <= settings.constraint_tolerance;
        acceptable_run = if acceptable { acceptable_run + 1 } else { 0 };
        if acceptable_run >= ACCEPTABLE_ITERATIONS {
            out.status = NewtonStatus::Converged;
            break;
        }
        // IPOPT's monotone barrier update, repeated only at the first iteration (a warm start
        // may already solve several barrier problems); afterwards once per iteration, which
        // keeps the iterate near the central path (docs/solver.md: 93 → 38 iterations on the
        // comparison scenario's cold-started class_0).
        while mu > mu_min && err(mu) <= KAPPA_EPS * mu {
            mu = mu_min.max((KAPPA_MU * mu).min(mu.powf(THETA_MU)));
            out.barrier_updates += 1;
            if out.iterations > 0 {
                break;
            }
        }
        let tau = TAU_MIN.max(1.0 - mu);
        // Step with inertia correction (Levenberg–Marquardt on the controls).
        let mut reg = 0.0;
        let mut accepted = false;
        while reg <= REG_MAX {
            if !newton_step(p, u, ws, nw, mu, reg) {
                reg = next_reg(reg, reg_last);
                continue;
            }
            // Dual step δz = μ/s − z + (z/s) ∇cᵀδu (from δs = −∇cᵀδu).
            for t in 0..k {
                let ut = &u[t * nu..(t + 1) * nu];
                let d = &nw.step[t * nu..(t + 1) * nu];
                for j in 0..mc {
                    let (z, s) = (nw.z[t * mc + j], nw.slack[t * mc + j]);
                    nw.dz[t * mc + j] = mu / s - z + z / s * grad_c_dot(sat, ut, j, d);
                }
            }
            // Fraction to the boundary for s (exact for the quadratic ball slack) and z.
            let mut alpha_max = 1.0_f64;
            for t in 0..k {
                let ut = &u[t * nu..(t + 1) * nu];
                let d = &nw.step[t * nu..(t + 1) * nu];
                for j in 0..mc {
                    let s0 = nw.slack[t * mc + j];
                    let a = match sat {
                        Saturation::Ball { .. } => {
                            // s(α) = s0 − α uᵀd − α²‖d‖²/2 ≥ (1 − τ) s0.
                            let ud: f64 = ut.iter().zip(d).map(|(a, b)| a * b).sum();
                            let dd: f64 = d.iter().map(|v| v * v).sum::<f64>() / 2.0;
                            if dd > 0.0 {
                                (-ud + (ud * ud + 4.0 * dd * tau * s0).sqrt()) / (2.0 * dd)
                            } else {
                                1.0
                            }
                        }
                        Saturation::Box { .. } => {
                            let ds = -grad_c_dot(sat, ut, j, d);
                            if ds < 0.0 {
                                -tau * s0 / ds
                            } else {
                                1.0
                            }
                        }
                    };
                    alpha_max = alpha_max.min(a);
                }
            }
            let mut alpha_z = 1.0_f64;
            for (z, dz) in nw.z.iter().zip(&nw.dz) {
                if *dz < 0.0 {
                    alpha_z = alpha_z.min(-tau * z / dz);
                }
            }
            // Merit and its directional derivative.
            rho = rho.max(2.0 * nw.nu_new.iter().fold(0.0_f64, |a, v| a.max(v.abs())));
            let mut log_sum = 0.0;
            for s in &nw.slack {
                log_sum += s.ln();
            }
            let l1: f64 = nw.resid.iter().map(|v| v.abs()).sum();
            let merit0 = j_cost - mu * log_sum + rho * l1;
            nw.rhs_u.copy_from_slice(&nw.grad);
            for t in 0..k {
                add_barrier_terms(
                    sat,
                    &u[t * nu..(t + 1) * nu],
                    &nw.z[t * mc..(t + 1) * mc],
                    &nw.slack[t * mc..(t + 1) * mc],
                    mu,
                    None,
                    &mut nw.rhs_u[t * nu..(t + 1) * nu],
                );
            }
            let slope: f64 = nw
                .rhs_u
                .iter()
                .zip(&nw.step)
                .map(|(g, d)| g * d)
                .sum::<f64>()
                - rho * l1;
            if slope.is_nan() || slope > 0.0 {
                reg = next_reg(reg, reg_last);
                continue;
            }
            let mut alpha = alpha_max;
            let mut merit_trial = merit0;
            while alpha >= MIN_STEP {
                for i in 0..n {
                    nw.trial[i] = u[i] + alpha * nw.step[i];
                }
                out.evaluations += 1;
                if let Some(m) = merit_at_trial(p, ws, nw, mu, rho, guard) {
                    if m <= merit0 + ARMIJO * alpha * slope + 10.0 * f64::EPSILON * merit0.abs() {
                        merit_trial = m;
                        accepted = true;
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if accepted {
                // A damped step (shortened or regularised) that gains nothing counts toward a
                // stall; full Newton steps near convergence legitimately gain little.
                let damped = alpha < 1.0 || reg > 0.0;
                stall_run =
                    if damped && merit0 - merit_trial <= STALL_DECREASE * merit0.abs().max(1.0) {
                        stall_run + 1
                    } else {
                        0
                    };
                u.copy_from_slice(&nw.trial);
                std::mem::swap(&mut nw.sd, &mut nw.sd_trial);
                std::mem::swap(&mut nw.resid, &mut nw.resid_trial);
                j_cost = nw.j_trial;
                nw.slack.copy_from_slice(&nw.slack_trial);
                let az = alpha_z;
                for ((z, dz), s) in nw.z.iter_mut().zip(&nw.dz).zip(&nw.slack) {
                    let zn = *z + az * dz;
                    *z = zn.clamp(mu / (KAPPA_SIGMA * s), KAPPA_SIGMA * mu / s);
                }
                for (y, yn) in multipliers.iter_mut().zip(&nw.nu_new) {
                    *y += alpha * (yn - *y);
                }
                reg_last = reg;
                break;
            }
            // Restore the Jacobians of the current iterate for the regularised retry.
            stage_derivatives(p, u, ws, &mut nw.sd);
            out.evaluations += 1;
            reg = next_reg(reg, reg_last);
        }
        if !accepted {
            out.status = NewtonStatus::Failed;
            break;
        }
        out.iterations += 1;
        if stall_run >= STALL_ITERATIONS {
            out.status = NewtonStatus::Stalled;
            break;
        }
    }
    out.multipliers = multipliers;
    out.terminal_infeasibility = nw.resid.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    Ok(out)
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
