//! The O(K) kernels of the Newton method: the Riccati recursion that solves the
//! equality-constrained LQ step exactly, and the adjoint pass for `∇J` and `JF1ᵀν`
//! (`docs/solver.md`, "The O(K) step").
//!
//! In `(δx, δu)` the Newton QP is a discrete-time LQ problem with stage costs
//! `½δxᵀQδx + δuᵀSδx + ½δuᵀRδu + qᵀδx + rᵀδu`, cross blocks `H_{t,t+1}` from the segment
//! integrals, `δx_0 = 0` and the terminal constraint `C δx_K + F1 = 0`. Its solution is affine
//! in the multiplier `ν`: `δu = δu⁰ + Σ_i ν_i δu^i`, so one backward pass with `1 + n_goal`
//! right-hand sides and one forward sweep each give `δx_K(ν)`, and an `n_goal × n_goal` solve
//! fixes `ν`. Per stage:
//!
//! ```text
//! W    = P_{t+1} A_t + H_{t,t+1}ᵀ
//! Q_xx = Q_t + A_tᵀ W + H_{t,t+1} A_t,   Q_ux = B_tᵀ W,   Q_uu = R_t + B_tᵀ P_{t+1} B_t
//! K_t  = −Q_uu⁻¹ Q_ux,   k_t^i = −Q_uu⁻¹ q_u^i
//! P_t  = Q_xx + Q_uxᵀ K_t,   p_t^i = q_x^i + Q_uxᵀ k_t^i
//! ```
//!
//! The inertia correction shifts the Hessian by `δ_w` in the states and the controls alike
//! (`Q_t + δ_w I`, `R_t + δ_w I`): the step is then that of the regularised KKT system of the
//! multiple-shooting problem, IPOPT's correction, and the shift damps a direction by how far
//! it moves the states as well as the controls (`docs/solver.md`, "Regularisation (inertia correction)").
//!
//! The kernels are loops over `n_x`, `n_u ≤ 4`; for the shipped models' sizes they are
//! instantiated with the sizes as compile-time constants, which lets the compiler unroll
//! them (the same operations in the same order: bit-identical results, 2–3× faster), and,
//! for the goals they have (`(x, y)` for both, `(x, y, θ)` for the mecanum base), with the number
//! of right-hand sides `1 + n_goal` as one too (`convex`'s solve 1.99 → 1.87 million
//! instructions, `comparison` class 1 9.04 → 8.89 million).

// Small dense kernels (n_x, n_u ≤ 4) index several arrays in one loop.
#![allow(clippy::needless_range_loop)]

use super::interior::InteriorSet;
use crate::planner::derivatives::StageDerivatives;
use crate::planner::problem::Workspace;

/// Weight `σ` of the exact terminal penalty added to the Riccati terminal value function (cost
/// units per squared state unit). Without it the inertia test asks for a positive definite
/// Hessian on the whole control space, which the non-convex obstacle barrier often violates at
/// a perfectly good constrained minimum, and the Levenberg–Marquardt shift that follows turns
/// Newton into slow gradient descent (`docs/solver.md`).
const TERMINAL_PENALTY: f64 = 1e3;

/// The data of one Newton step's LQ problem, at the current iterate.
pub(crate) struct StageQp<'a> {
    /// Controls `u` (flat, `K n_u`).
    pub u: &'a [f64],
    /// The rollout with its Jacobians `A_t`, `B_t`.
    pub ws: &'a Workspace,
    /// Stage derivatives of the state terms along the rollout.
    pub sd: &'a StageDerivatives,
    /// Diagonal of `V`.
    pub effort: &'a [f64],
    /// The saturation set.
    pub set: InteriorSet,
    /// Constraint multipliers `z` and slacks `s` (flat, `K m`).
    pub z: &'a [f64],
    /// Slacks.
    pub slack: &'a [f64],
    /// Barrier parameter `μ`.
    pub mu: f64,
    /// Levenberg–Marquardt shift `δ_w` added to every `R_t` and to every `Q_t`, `t ≥ 1`, and
    /// the terminal `Q_K` (the states' block of the Hessian, as IPOPT shifts every primal
    /// variable of the multiple-shooting problem).
    pub reg: f64,
    /// Terminal residual `F1(u)`.
    pub resid: &'a [f64],
    /// The model's costate-weighted curvature `Σ_i λ_i ∇²f_i` per stage (exact Newton), or
    /// `None` (Gauss–Newton in the dynamics).
    pub curvature: Option<&'a Curvature>,
}

/// The costate-weighted second derivatives of the dynamics per stage,
/// `Σ_i λ_{t+1,i} ∇²f_i(x_t, u_t)`: blocks `xx` (`n_x²`), `ux` (`n_u n_x`), `uu` (`n_u²`) per
/// stage, row-major, flat over `t = 0..K−1`.
#[derive(Debug, Clone)]
pub(crate) struct Curvature {
    pub xx: Vec<f64>,
    pub ux: Vec<f64>,
    pub uu: Vec<f64>,
}

impl Curvature {
    /// Zeroed blocks for `n_x`, `n_u`, `K`.
    pub(crate) fn new(nx: usize, nu: usize, k: usize) -> Self {
        Self {
            xx: vec![0.0; k * nx * nx],
            ux: vec![0.0; k * nu * nx],
            uu: vec![0.0; k * nu * nu],
        }
    }
}

/// Buffers of the Riccati recursion for `1 + n_goal` right-hand sides, and its result: the
/// step `δu` and the terminal multipliers `ν`. About
/// `K (n_u n_x + (1 + n_goal)(2 n_u + n_x))` floats.
#[derive(Debug, Clone)]
pub(crate) struct Riccati {
    nx: usize,
    nu: usize,
    horizon: usize,
    n1: usize,
    gain: Vec<f64>,
    ff: Vec<f64>,
    du: Vec<f64>,
    dx: Vec<f64>,
    /// The backward pass's stage blocks for the sizes without a compile-time instance (the
    /// instances keep them on the stack, in registers where the compiler can).
    blocks: StageBuffers,
    /// The Newton step `δu` (flat, `K n_u`).
    pub step: Vec<f64>,
    /// The terminal multipliers `ν` of the step.
    pub nu_new: Vec<f64>,
}

/// Capacity of a state vector on the stack (`n_x ≤ 4`).
const STACK_STATE: usize = 4;
/// Capacity of a stage block on the stack (`n_x², n_u n_x, n_u² ≤ 16`: `n_x, n_u ≤ 4`).
const STACK_BLOCK: usize = 16;
/// Capacity of the right-hand sides' vectors on the stack (`(1 + n_goal) max(n_x, n_u)` with
/// `n_x, n_u ≤ 4` and `n_goal ≤ 8`, the bound of [`Riccati::combine`]).
const STACK_RHS: usize = 36;

/// Owned storage of one stage's blocks of the backward pass (see [`Stage`]).
#[derive(Debug, Clone, Default)]
struct StageBuffers {
    pm: Vec<f64>,
    pv: Vec<f64>,
    pv_col: Vec<f64>,
    w: Vec<f64>,
    qxx: Vec<f64>,
    qux: Vec<f64>,
    quu: Vec<f64>,
    qu: Vec<f64>,
    pb: Vec<f64>,
    gain: Vec<f64>,
}

impl StageBuffers {
    fn new(nx: usize, nu: usize, r: usize) -> Self {
        Self {
            pm: vec![0.0; nx * nx],
            pv: vec![0.0; r * nx],
            pv_col: vec![0.0; nx],
            w: vec![0.0; nx * nx],
            qxx: vec![0.0; nx * nx],
            qux: vec![0.0; nu * nx],
            quu: vec![0.0; nu * nu],
            qu: vec![0.0; r * nu],
            pb: vec![0.0; nx * nu],
            gain: vec![0.0; nu * nx],
        }
    }

    fn stage(&mut self) -> Stage<'_> {
        Stage {
            pm: &mut self.pm,
            pv: &mut self.pv,
            pv_col: &mut self.pv_col,
            w: &mut self.w,
            qxx: &mut self.qxx,
            qux: &mut self.qux,
            quu: &mut self.quu,
            qu: &mut self.qu,
            pb: &mut self.pb,
            gain: &mut self.gain,
        }
    }
}

/// One stage's blocks of the backward pass, row-major: the value function `P` and `p^r`
/// (`r = 0..1 + n_goal`) of stage `t + 1`, updated in place to stage `t`'s; `W`, `Q_xx`,
/// `Q_ux`, `Q_uu` (then its Cholesky factor), `q_u^r`, `P_{t+1} B_t` and the gain `K_t`.
/// Borrowed from [`StageBuffers`] or from arrays on the stack: in the compile-time instances
/// the blocks are local, so the compiler keeps them in registers instead of storing and
/// reloading them through the heap at every stage (the same operations in the same order).
struct Stage<'a> {
    pm: &'a mut [f64],
    pv: &'a mut [f64],
    pv_col: &'a mut [f64],
    w: &'a mut [f64],
    qxx: &'a mut [f64],
    qux: &'a mut [f64],
    quu: &'a mut [f64],
    qu: &'a mut [f64],
    pb: &'a mut [f64],
    gain: &'a mut [f64],
}

impl Riccati {
    /// Buffers for `n_x`, `n_u`, `K` and `n_goal` terminal constraints.
    pub(crate) fn new(nx: usize, nu: usize, k: usize, n1: usize) -> Self {
        let r = 1 + n1;
        Self {
            nx,
            nu,
            horizon: k,
            n1,
            gain: vec![0.0; k * nu * nx],
            ff: vec![0.0; r * k * nu],
            du: vec![0.0; r * k * nu],
            dx: vec![0.0; r * (k + 1) * nx],
            blocks: StageBuffers::new(nx, nu, r),
            step: vec![0.0; k * nu],
            nu_new: vec![0.0; n1],
        }
    }

    /// Solves the LQ step of `qp` into [`Self::step`] and [`Self::nu_new`]. Returns `false`
    /// when a stage `Q_uu` is not positive definite (regularise) or the terminal system is
    /// singular.
    pub(crate) fn solve(&mut self, qp: &StageQp) -> bool {
        let stack = (1 + self.n1) * self.nx.max(self.nu) <= STACK_RHS;
        match (self.nx, self.nu) {
            (2, 2) if stack && self.n1 == 2 => self.solve_sized::<2, 2, 3>(qp),
            (2, 2) if stack => self.solve_sized::<2, 2, 0>(qp),
            (3, 4) if stack && self.n1 == 2 => self.solve_sized::<3, 4, 3>(qp),
            (3, 4) if stack && self.n1 == 3 => self.solve_sized::<3, 4, 4>(qp),
            (3, 4) if stack => self.solve_sized::<3, 4, 0>(qp),
            _ => self.solve_sized::<0, 0, 0>(qp),
        }
    }

    /// [`Self::solve`] for `n_x = NX`, `n_u = NU` and `R = 1 + n_goal` right-hand sides
    /// (`R = 0`: the count of `self`, at run time; `NX = NU = 0`: the sizes of `self`, at run
    /// time, and the stage blocks on the heap).
    #[inline(always)]
    fn solve_sized<const NX: usize, const NU: usize, const R: usize>(
        &mut self,
        qp: &StageQp,
    ) -> bool {
        let ok = if NX == 0 {
            // Taken out for the pass (empty vectors: no allocation) and put back.
            let mut blocks = std::mem::take(&mut self.blocks);
            let ok = self.backward::<NX, NU, R>(qp, &mut blocks.stage());
            self.blocks = blocks;
            ok
        } else {
            let (nx, nu, r) = (NX, NU, self.rhs::<R>());
            let mut pm = [0.0; STACK_BLOCK];
            let mut pv = [0.0; STACK_RHS];
            let mut pv_col = [0.0; STACK_STATE];
            let mut w = [0.0; STACK_BLOCK];
            let mut qxx = [0.0; STACK_BLOCK];
            let mut qux = [0.0; STACK_BLOCK];
            let mut quu = [0.0; STACK_BLOCK];
            let mut qu = [0.0; STACK_RHS];
            let mut pb = [0.0; STACK_BLOCK];
            let mut gain = [0.0; STACK_BLOCK];
            let mut stage = Stage {
                pm: &mut pm[..nx * nx],
                pv: &mut pv[..r * nx],
                pv_col: &mut pv_col[..nx],
                w: &mut w[..nx * nx],
                qxx: &mut qxx[..nx * nx],
                qux: &mut qux[..nu * nx],
                quu: &mut quu[..nu * nu],
                qu: &mut qu[..r * nu],
                pb: &mut pb[..nx * nu],
                gain: &mut gain[..nu * nx],
            };
            self.backward::<NX, NU, R>(qp, &mut stage)
        };
        if !ok {
            return false;
        }
        self.forward::<NX, NU, R>(qp);
        self.combine(qp.resid)
    }

    #[inline(always)]
    fn sizes<const NX: usize, const NU: usize>(&self) -> (usize, usize) {
        if NX == 0 {
            (self.nx, self.nu)
        } else {
            (NX, NU)
        }
    }

    /// The number of right-hand sides, `1 + n_goal` (`R`, or at run time for `R = 0`).
    #[inline(always)]
    fn rhs<const R: usize>(&self) -> usize {
        if R == 0 {
            1 + self.n1
        } else {
            R
        }
    }

    /// The backward pass: gains `K_t`, `k_t^r` for every stage.
    #[inline(always)]
    fn backward<const NX: usize, const NU: usize, const R: usize>(
        &mut self,
        qp: &StageQp,
        s: &mut Stage,
    ) -> bool {
        let (nx, nu) = self.sizes::<NX, NU>();
        let (k, n1, r) = (self.horizon, self.n1, self.rhs::<R>());
        let sd = qp.sd;
        // Terminal value function.
        s.pm.copy_from_slice(&sd.hxx[k * nx * nx..(k + 1) * nx * nx]);
        s.pv.iter_mut().for_each(|v| *v = 0.0);
        s.pv[..nx].copy_from_slice(&sd.gx[k * nx..(k + 1) * nx]);
        for i in 0..n1 {
            s.pv[(1 + i) * nx + i] = 1.0;
        }
        // Exact penalty on the linearised terminal constraint, `σ/2 ‖C δx_K + F1‖²`: zero on
        // the constraint, so the step and `ν` are unchanged, but the stage Cholesky now
        // succeeds whenever the Hessian is positive definite on the constraint's null space
        // (Finsler's lemma) instead of on the whole space.
        for i in 0..n1 {
            s.pm[i * nx + i] += TERMINAL_PENALTY;
            s.pv[i] += TERMINAL_PENALTY * qp.resid[i];
        }
        // The shift on the states as on the controls (IPOPT's δ_w on every primal variable).
        for i in 0..nx {
            s.pm[i * nx + i] += qp.reg;
        }
        for t in (0..k).rev() {
            stage_q(qp, t, (nx, nu, r), s);
            if !cholesky(s.quu, nu) {
                return false;
            }
            self.gains::<NX, NU, R>(t, s);
            if t == 0 {
                break;
            }
            value_update(qp, t, (nx, nu, r), (k, &self.ff), s);
        }
        true
    }

    /// Gains `K_t = −Q_uu⁻¹ Q_ux` (column by column; into `s.gain` and the stored gains) and
    /// `k_t = −Q_uu⁻¹ q_u`, `Q_uu` factorised.
    #[inline(always)]
    fn gains<const NX: usize, const NU: usize, const R: usize>(&mut self, t: usize, s: &mut Stage) {
        let (nx, nu) = self.sizes::<NX, NU>();
        let (k, r) = (self.horizon, self.rhs::<R>());
        let mut col = [0.0; 16];
        for j in 0..nx {
            for i in 0..nu {
                col[i] = -s.qux[i * nx + j];
            }
            cholesky_solve(s.quu, nu, &mut col[..nu]);
            for i in 0..nu {
                s.gain[i * nx + j] = col[i];
            }
        }
        self.gain[t * nu * nx..(t + 1) * nu * nx].copy_from_slice(s.gain);
        for rr in 0..r {
            let ff = &mut self.ff[(rr * k + t) * nu..(rr * k + t + 1) * nu];
            for i in 0..nu {
                ff[i] = -s.qu[rr * nu + i];
            }
            cholesky_solve(s.quu, nu, ff);
        }
    }

    /// Forward sweeps, one per right-hand side, interleaved stage by stage (independent
    /// recurrences: the interleaving only overlaps their latencies).
    #[inline(always)]
    fn forward<const NX: usize, const NU: usize, const R: usize>(&mut self, qp: &StageQp) {
        let (nx, nu) = self.sizes::<NX, NU>();
        let (k, r) = (self.horizon, self.rhs::<R>());
        for rr in 0..r {
            self.dx[rr * (k + 1) * nx..rr * (k + 1) * nx + nx]
                .iter_mut()
                .for_each(|v| *v = 0.0);
        }
        for t in 0..k {
            let a = jacobian(qp.ws.jacobian_a(t), nx, nx);
            let b = jacobian(qp.ws.jacobian_b(t), nx, nu);
            let gain = &self.gain[t * nu * nx..(t + 1) * nu * nx];
            for rr in 0..r {
                let dx = &mut self.dx[rr * (k + 1) * nx..(rr + 1) * (k + 1) * nx];
                let du = &mut self.du[(rr * k + t) * nu..(rr * k + t + 1) * nu];
                let ff = &self.ff[(rr * k + t) * nu..(rr * k + t + 1) * nu];
                let (head, tail) = dx.split_at_mut((t + 1) * nx);
                let x = &head[t * nx..];
                let tail = &mut tail[..nx];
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
                        s += a[j * nx + i] * x[j];
                    }
                    for j in 0..nu {
                        s += b[j * nx + i] * du[j];
                    }
                    tail[i] = s;
                }
            }
        }
    }

    /// Terminal multipliers from `Σ_r ν_r δx^r_K[goal] = −(F1 + δx⁰_K[goal])`, then
    /// `δu = δu⁰ + Σ_r ν_r δu^r`.
    pub(crate) fn combine(&mut self, resid: &[f64]) -> bool {
        let (nx, nu, k, n1) = (self.nx, self.nu, self.horizon, self.n1);
        let r = 1 + n1;
        let mut m = [0.0; 64];
        for i in 0..n1 {
            for rr in 1..r {
                m[i * n1 + rr - 1] = self.dx[(rr * (k + 1) + k) * nx + i];
            }
            self.nu_new[i] = -(resid[i] + self.dx[k * nx + i]);
        }
        if !small_solve(&mut m[..n1 * n1], n1, &mut self.nu_new) {
            return false;
        }
        for i in 0..k * nu {
            let mut s = self.du[i];
            for rr in 1..r {
                s += self.nu_new[rr - 1] * self.du[rr * k * nu + i];
            }
            self.step[i] = s;
        }
        self.step.iter().all(|v| v.is_finite())
    }
}

/// The column-major entries of a Jacobian `rows × cols` (`(l, j)` at `l + j·rows`), as a
/// slice of known length: one bounds check per stage instead of one per entry.
#[inline(always)]
fn jacobian(m: &nalgebra::DMatrix<f64>, rows: usize, cols: usize) -> &[f64] {
    debug_assert_eq!(m.shape(), (rows, cols));
    &m.as_slice()[..rows * cols]
}

/// `W`, `Q_xx`, `Q_ux`, `Q_uu` (with the effort, the saturation barrier and the shift)
/// and `q_u` for every right-hand side at stage `t`, from `P_{t+1}`, `p_{t+1}` in `s`;
/// `dims` is `(n_x, n_u, 1 + n_goal)`.
#[inline(always)]
fn stage_q(qp: &StageQp, t: usize, (nx, nu, r): (usize, usize, usize), s: &mut Stage) {
    let mc = qp.set.per_step(nu);
    let a = jacobian(qp.ws.jacobian_a(t), nx, nx);
    let b = jacobian(qp.ws.jacobian_b(t), nx, nu);
    let hc = &qp.sd.hcross[t * nx * nx..(t + 1) * nx * nx];
    // W = P A + Hcᵀ.
    for i in 0..nx {
        for j in 0..nx {
            let mut v = hc[j * nx + i];
            for l in 0..nx {
                v += s.pm[i * nx + l] * a[j * nx + l];
            }
            s.w[i * nx + j] = v;
        }
    }
    // Q_xx = h_xx (+ λᵀf_xx) + Aᵀ W + Hc A.
    let hx = &qp.sd.hxx[t * nx * nx..(t + 1) * nx * nx];
    let cxx = qp.curvature.map(|c| &c.xx[t * nx * nx..(t + 1) * nx * nx]);
    for i in 0..nx {
        for j in 0..nx {
            let mut v = hx[i * nx + j];
            if let Some(c) = cxx {
                v += c[i * nx + j];
            }
            for l in 0..nx {
                v += a[i * nx + l] * s.w[l * nx + j] + hc[i * nx + l] * a[j * nx + l];
            }
            s.qxx[i * nx + j] = v;
        }
    }
    // The shift on the states (`δx_0 = 0` is fixed: nothing to shift at t = 0).
    if t > 0 {
        for i in 0..nx {
            s.qxx[i * nx + i] += qp.reg;
        }
    }
    // P B, once per stage (the same sums for every row of Bᵀ P B).
    for l in 0..nx {
        for j in 0..nu {
            let mut v = 0.0;
            for m in 0..nx {
                v += s.pm[l * nx + m] * b[j * nx + m];
            }
            s.pb[l * nu + j] = v;
        }
    }
    // Q_ux = Bᵀ W,  Q_uu = R + Bᵀ (P B).
    for i in 0..nu {
        for j in 0..nx {
            let mut v = 0.0;
            for l in 0..nx {
                v += b[i * nx + l] * s.w[l * nx + j];
            }
            s.qux[i * nx + j] = v;
        }
        for j in 0..nu {
            let mut v = 0.0;
            for l in 0..nx {
                v += b[i * nx + l] * s.pb[l * nu + j];
            }
            s.quu[i * nu + j] = v;
        }
    }
    // + λᵀf_ux, λᵀf_uu.
    if let Some(c) = qp.curvature {
        let (cux, cuu) = (
            &c.ux[t * nu * nx..(t + 1) * nu * nx],
            &c.uu[t * nu * nu..(t + 1) * nu * nu],
        );
        for (q, v) in s.qux.iter_mut().zip(cux) {
            *q += v;
        }
        for (q, v) in s.quu.iter_mut().zip(cuu) {
            *q += v;
        }
    }
    let ut = &qp.u[t * nu..(t + 1) * nu];
    for j in 0..nu {
        s.quu[j * nu + j] += 2.0 * qp.effort[j] + qp.reg;
    }
    // q_u for each right-hand side; the free response carries the stage gradient.
    s.qu.iter_mut().for_each(|v| *v = 0.0);
    for j in 0..nu {
        s.qu[j] = 2.0 * qp.effort[j] * ut[j];
    }
    qp.set.add_barrier_terms(
        ut,
        &qp.z[t * mc..(t + 1) * mc],
        &qp.slack[t * mc..(t + 1) * mc],
        qp.mu,
        Some(s.quu),
        &mut s.qu[..nu],
    );
    for rr in 0..r {
        let pv = &s.pv[rr * nx..(rr + 1) * nx];
        for j in 0..nu {
            let mut v = 0.0;
            for l in 0..nx {
                v += b[j * nx + l] * pv[l];
            }
            s.qu[rr * nu + j] += v;
        }
    }
}

/// `P_t = Q_xx + Q_uxᵀ K_t` (symmetrised), `p_t = q_x + Q_uxᵀ k_t` with
/// `q_x = [r = 0] g_x + Aᵀ p`, in place of `P_{t+1}`, `p_{t+1}` in `s` (`P_{t+1}` is no
/// longer read; each `p^r` goes through `s.pv_col`); `dims` is `(n_x, n_u, 1 + n_goal)`, then
/// `K` and the feed-forward terms `k^r` of all stages.
#[inline(always)]
fn value_update(
    qp: &StageQp,
    t: usize,
    (nx, nu, r): (usize, usize, usize),
    (k, ff_all): (usize, &[f64]),
    s: &mut Stage,
) {
    let a = jacobian(qp.ws.jacobian_a(t), nx, nx);
    for i in 0..nx {
        for j in 0..nx {
            let mut v = s.qxx[i * nx + j];
            for l in 0..nu {
                v += s.qux[l * nx + i] * s.gain[l * nx + j];
            }
            s.pm[i * nx + j] = v;
        }
    }
    for i in 0..nx {
        for j in 0..i {
            let m = 0.5 * (s.pm[i * nx + j] + s.pm[j * nx + i]);
            s.pm[i * nx + j] = m;
            s.pm[j * nx + i] = m;
        }
    }
    for rr in 0..r {
        let ff = &ff_all[(rr * k + t) * nu..(rr * k + t + 1) * nu];
        let pv = &mut s.pv[rr * nx..(rr + 1) * nx];
        for i in 0..nx {
            let mut v = if rr == 0 { qp.sd.gx[t * nx + i] } else { 0.0 };
            for l in 0..nx {
                v += a[i * nx + l] * pv[l];
            }
            for l in 0..nu {
                v += s.qux[l * nx + i] * ff[l];
            }
            s.pv_col[i] = v;
        }
        pv.copy_from_slice(s.pv_col);
    }
}

/// Buffers of the adjoint pass and its results, `∇J` and `JF1ᵀν` (flat, `K n_u` each).
#[derive(Debug, Clone)]
pub(crate) struct Adjoint {
    nx: usize,
    nu: usize,
    horizon: usize,
    lam: Vec<f64>,
    lam_next: Vec<f64>,
    /// The Lagrangian's costate `λ_{t+1}` (cost plus `JF1ᵀν`) of each stage `t`, flat.
    pub costate: Vec<f64>,
    /// `∇J(u)`.
    pub grad: Vec<f64>,
    /// `JF1(u)ᵀ ν`.
    pub vjp: Vec<f64>,
}

impl Adjoint {
    /// Buffers for `n_x`, `n_u`, `K`.
    pub(crate) fn new(nx: usize, nu: usize, k: usize) -> Self {
        Self {
            nx,
            nu,
            horizon: k,
            lam: vec![0.0; 2 * nx],
            lam_next: vec![0.0; 2 * nx],
            costate: vec![0.0; k * nx],
            grad: vec![0.0; k * nu],
            vjp: vec![0.0; k * nu],
        }
    }

    /// `∇J` and `JF1ᵀ ν` by one adjoint pass over the stored stage derivatives and Jacobians:
    ///
    /// ```text
    /// λ_K = ∂ℓ/∂x_K,   λ_t = ∂ℓ/∂x_t + A_tᵀ λ_{t+1},   ∂J/∂u_t = 2 V u_t + B_tᵀ λ_{t+1}
    /// ```
    ///
    /// and the same recursion without stage terms, started from `ν`, for `JF1ᵀν`.
    pub(crate) fn run(
        &mut self,
        u: &[f64],
        effort: &[f64],
        ws: &Workspace,
        sd: &StageDerivatives,
        nu_mult: &[f64],
    ) {
        match (self.nx, self.nu) {
            (2, 2) => self.run_sized::<2, 2>(u, effort, ws, sd, nu_mult),
            (3, 4) => self.run_sized::<3, 4>(u, effort, ws, sd, nu_mult),
            _ => self.run_sized::<0, 0>(u, effort, ws, sd, nu_mult),
        }
    }

    /// [`Self::run`] for `n_x = NX`, `n_u = NU` (`0, 0`: at run time, the costates on the
    /// heap). The instances keep `λ_{t+1}` on the stack (in registers where the compiler
    /// can) instead of storing and reloading it through the heap at every stage.
    #[inline(always)]
    fn run_sized<const NX: usize, const NU: usize>(
        &mut self,
        u: &[f64],
        effort: &[f64],
        ws: &Workspace,
        sd: &StageDerivatives,
        nu_mult: &[f64],
    ) {
        if NX == 0 {
            let (mut lam, mut lam_next) = (
                std::mem::take(&mut self.lam),
                std::mem::take(&mut self.lam_next),
            );
            self.pass::<NX, NU>(u, effort, ws, sd, nu_mult, &mut lam, &mut lam_next);
            (self.lam, self.lam_next) = (lam, lam_next);
        } else {
            let (mut lam, mut lam_next) = ([0.0; 2 * STACK_STATE], [0.0; 2 * STACK_STATE]);
            let (lam, lam_next) = (&mut lam[..2 * NX], &mut lam_next[..2 * NX]);
            self.pass::<NX, NU>(u, effort, ws, sd, nu_mult, lam, lam_next);
        }
    }

    /// The adjoint pass of [`Self::run_sized`] with the costate buffers `lam` (`λ_{t+1}`:
    /// `[..n_x]` the cost's, `[n_x..]` the terminal constraint's) and `lam_next` (`λ_t`).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn pass<const NX: usize, const NU: usize>(
        &mut self,
        u: &[f64],
        effort: &[f64],
        ws: &Workspace,
        sd: &StageDerivatives,
        nu_mult: &[f64],
        lam: &mut [f64],
        lam_next: &mut [f64],
    ) {
        let (nx, nu) = if NX == 0 {
            (self.nx, self.nu)
        } else {
            (NX, NU)
        };
        let k = self.horizon;
        // lam[..nx]: cost adjoint, lam[nx..]: terminal adjoint.
        lam[..nx].copy_from_slice(&sd.gx[k * nx..(k + 1) * nx]);
        lam[nx..].iter_mut().for_each(|v| *v = 0.0);
        lam[nx..nx + nu_mult.len()].copy_from_slice(nu_mult);
        for t in (0..k).rev() {
            let a = jacobian(ws.jacobian_a(t), nx, nx);
            let b = jacobian(ws.jacobian_b(t), nx, nu);
            let costate = &mut self.costate[t * nx..(t + 1) * nx];
            for i in 0..nx {
                costate[i] = lam[i] + lam[nx + i];
            }
            let (ut, grad, vjp) = (
                &u[t * nu..(t + 1) * nu],
                &mut self.grad[t * nu..(t + 1) * nu],
                &mut self.vjp[t * nu..(t + 1) * nu],
            );
            for j in 0..nu {
                let (mut g, mut v) = (2.0 * effort[j] * ut[j], 0.0);
                for i in 0..nx {
                    g += b[j * nx + i] * lam[i];
                    v += b[j * nx + i] * lam[nx + i];
                }
                grad[j] = g;
                vjp[j] = v;
            }
            let gx = &sd.gx[t * nx..(t + 1) * nx];
            for j in 0..nx {
                let (mut g, mut v) = (gx[j], 0.0);
                for i in 0..nx {
                    g += a[j * nx + i] * lam[i];
                    v += a[j * nx + i] * lam[nx + i];
                }
                lam_next[j] = g;
                lam_next[nx + j] = v;
            }
            lam.copy_from_slice(lam_next);
        }
    }
}

/// In-place Cholesky `A = L Lᵀ` of a row-major `n × n` matrix: the strict lower triangle
/// holds `L`, the diagonal holds `1/L_jj` (the solves multiply instead of divide).
/// Returns `false` if `A` is not (numerically) positive definite.
#[inline(always)]
pub(crate) fn cholesky(a: &mut [f64], n: usize) -> bool {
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
pub(crate) fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Ellipse;
    use crate::model::{MotionModel, Sensor};
    use crate::planner::derivatives::stage_derivatives;
    use crate::planner::fixtures::{models, sensor};
    use crate::planner::{BarrierEllipse, BodyBall, PlanRequest, PlannerSettings};
    use nalgebra::{DMatrix, Matrix2, Vector2};

    /// The step and multipliers of one instance of the recursion, as bits.
    fn bits(r: &Riccati) -> (Vec<u64>, Vec<u64>) {
        (
            r.step.iter().map(|v| v.to_bits()).collect(),
            r.nu_new.iter().map(|v| v.to_bits()).collect(),
        )
    }

    /// Every compile-time instance (sizes and number of right-hand sides as constants, or
    /// only the sizes) gives the run-time instance's step and multipliers to the last bit:
    /// the point robot with a goal in `(x, y)`, the youBot with and without a goal heading,
    /// each beside an ellipse (cross blocks), with the saturation barrier and a shift.
    #[test]
    fn every_instance_gives_the_run_time_step_to_the_last_bit() {
        let (holo, mec) = models();
        let (s2, s3) = (sensor(None), sensor(Some(2)));
        let cases: [(&dyn MotionModel, &dyn Sensor, &[f64]); 3] = [
            (&holo, &s2, &[2.0, 1.5]),
            (&mec, &s3, &[2.0, 1.5]),
            (&mec, &s3, &[2.0, 1.5, 0.3]),
        ];
        for (case, (model, sens, goal)) in cases.into_iter().enumerate() {
            let (nx, nu, k) = (model.state_dim(), model.control_dim(), 12);
            let ball = [BodyBall {
                offset: 0.0,
                radius: 0.1,
            }];
            let e = Ellipse::new(Vector2::new(1.0, 1.2), Matrix2::new(16.0, 0.0, 0.0, 9.0));
            let frames = vec![vec![vec![BarrierEllipse::new(e, 10)]]];
            let (x0, s0) = (vec![0.0; nx], DMatrix::identity(nx, nx) * 0.01);
            let scale = if nx == 3 { 3.0 } else { 0.3 };
            let u: Vec<f64> = (0..k * nu)
                .map(|i| scale * (0.5 + 0.4 * (i as f64 * 0.7).sin()))
                .collect();
            let settings = PlannerSettings::new(nu);
            let req = PlanRequest {
                model,
                sensor: sens,
                dt: 0.5,
                horizon: k,
                x_hat: &x0,
                s0: &s0,
                goal,
                balls: &ball,
                obstacles: &frames,
                paths: &[],
            };
            let p = req.problem(&settings, None, &u).expect("valid");
            let mut ws = Workspace::new(nx, nu, k);
            let mut sd = StageDerivatives::new(nx, k);
            stage_derivatives(&p, &u, &mut ws, &mut sd);
            assert!(
                sd.hcross.iter().any(|v| *v != 0.0),
                "case {case}: no cross blocks"
            );
            let set = InteriorSet::new(model.saturation());
            let mc = set.per_step(nu);
            let mut slack = vec![0.0; k * mc];
            for t in 0..k {
                set.slacks(&u[t * nu..(t + 1) * nu], &mut slack[t * mc..(t + 1) * mc]);
            }
            let mu = 0.1;
            let z: Vec<f64> = slack.iter().map(|s| mu / s).collect();
            let resid: Vec<f64> = (0..goal.len()).map(|i| 0.1 * (i as f64 + 1.0)).collect();
            let effort = vec![1.0; nu];
            let qp = StageQp {
                u: &u,
                ws: &ws,
                sd: &sd,
                effort: &effort,
                set,
                z: &z,
                slack: &slack,
                mu,
                reg: 1e3,
                resid: &resid,
                curvature: None,
            };
            let n1 = goal.len();
            let mut run_time = Riccati::new(nx, nu, k, n1);
            assert!(run_time.solve_sized::<0, 0, 0>(&qp), "case {case}");
            let want = bits(&run_time);
            assert!(want.0.iter().any(|b| *b != 0), "case {case}: a zero step");
            let mut r = Riccati::new(nx, nu, k, n1);
            let ok = match (nx, n1) {
                (2, _) => r.solve_sized::<2, 2, 0>(&qp),
                (_, _) => r.solve_sized::<3, 4, 0>(&qp),
            };
            assert!(ok, "case {case}");
            assert_eq!(bits(&r), want, "case {case}: sizes only");
            let mut r = Riccati::new(nx, nu, k, n1);
            assert!(r.solve(&qp), "case {case}");
            assert_eq!(bits(&r), want, "case {case}: the dispatched instance");
        }
    }

    #[test]
    fn cholesky_solves_and_detects_indefiniteness() {
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let mut l = a;
        assert!(cholesky(&mut l, 3));
        let mut x = [1.0, -2.0, 0.5];
        let b = x;
        cholesky_solve(&l, 3, &mut x);
        for i in 0..3 {
            let ax: f64 = (0..3).map(|j| a[i * 3 + j] * x[j]).sum();
            assert!((ax - b[i]).abs() < 1e-12, "{i}: {ax} vs {}", b[i]);
        }
        let mut indefinite = [1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky(&mut indefinite, 2));
    }

    #[test]
    fn small_solve_pivots_and_rejects_singular_systems() {
        let mut m = [0.0, 2.0, 3.0, 1.0];
        let mut b = [4.0, 5.0];
        assert!(small_solve(&mut m, 2, &mut b));
        assert!(
            (b[0] - 1.0).abs() < 1e-12 && (b[1] - 2.0).abs() < 1e-12,
            "{b:?}"
        );
        let mut s = [1.0, 2.0, 2.0, 4.0];
        assert!(!small_solve(&mut s, 2, &mut [1.0, 1.0]));
    }
}
