//! The planning problem of SPEC §3 (the paper's Problems 2–4) and its cost with the exact
//! gradient by an adjoint (backward) pass, O(K).
//!
//! ```text
//! J(u) = Σ_{t=1}^{K} [ λ_I·tr(W(x̂_t) S_t) + u_{t−1}ᵀ V u_{t−1} + cost_obst(x̂_{t−1}, x̂_t, t−1) ]
//! x̂_{t+1} = f(x̂_t, u_t),   x̂_K = x_g (goal components),   u_t ∈ U
//! ```
//!
//! Ensemble of deviations (the paper's eq. (5)): with `Ã_{t} = A_{t−1}···A_0` along the
//! nominal trajectory, `e^i_t = √w^i·Ã_t (x^i_0 − x̂_0)` and
//! `Σ_i e^iᵀ W e^i = tr(W S_t)`, `S_t = Ã_t S_0 Ã_tᵀ`, `S_0 = Σ_i w^i (x^i − x̂)(x^i − x̂)ᵀ`:
//! the particles enter once, in O(N n²).

use super::barrier::{rot_and_derivative, segment_cost, BarrierEllipse, BarrierSettings};
use crate::model::{MotionModel, Sensor};
use crate::{Error, Result};
use nalgebra::{DMatrix, Matrix2, Vector2};

/// A ball of the robot's body, centred at `p + Rot(θ)·(offset, 0)` (after CHOMP).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BodyBall {
    /// Offset along the body's long axis (m); 0 for a point robot.
    pub offset: f64,
    /// Radius (m); the barrier uses ellipses of polygons inflated by it.
    pub radius: f64,
}

/// The cost split into its terms.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct CostBreakdown {
    /// `J`.
    pub total: f64,
    /// `λ_I Σ_t tr(W(x̂_t) S_t)`.
    pub info: f64,
    /// `Σ_t u_tᵀ V u_t`.
    pub effort: f64,
    /// `Σ_t cost_obst(x̂_{t−1}, x̂_t, t−1)`.
    pub obstacle: f64,
}

/// One instance of the planning problem, borrowed from the caller's model and sensor.
pub struct Problem<'a> {
    /// Motion model `f`.
    pub model: &'a dyn MotionModel,
    /// Sensor giving the information weight.
    pub sensor: &'a dyn Sensor,
    /// Time step (s).
    pub dt: f64,
    /// Horizon `K`.
    pub horizon: usize,
    /// MAP estimate `x̂_{t'}`.
    pub x0: Vec<f64>,
    /// Goal: the first `goal.len()` state components at `t' + K`.
    pub goal: Vec<f64>,
    /// `λ_I`.
    pub info_weight: f64,
    /// Diagonal of `V` (length `n_u`).
    pub effort_weight: Vec<f64>,
    /// `S_t` for `t = 1..K` (length `K`).
    pub moments: Vec<DMatrix<f64>>,
    /// The body balls the barrier acts on (one ball at offset 0 for a point robot).
    pub balls: Vec<BodyBall>,
    /// Barrier ellipses `[ball][t][i]` for horizon step `t = 0..K−1`; a single frame
    /// (`[ball][0]`) means static obstacles. Empty means no obstacles.
    pub obstacles: Vec<Vec<Vec<BarrierEllipse>>>,
    /// Barrier constants.
    pub barrier: BarrierSettings,
}

impl<'a> Problem<'a> {
    /// `n_x`.
    pub fn nx(&self) -> usize {
        self.model.state_dim()
    }
    /// `n_u`.
    pub fn nu(&self) -> usize {
        self.model.control_dim()
    }
    /// Number of decision variables `K·n_u`.
    pub fn n_decision(&self) -> usize {
        self.horizon * self.nu()
    }

    /// Checks sizes and finiteness, and that the goal is reachable under saturation.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] on inconsistent sizes or non-finite numbers;
    /// [`Error::GoalUnreachable`] when `‖p_g − p̂‖ > K·dt·v_max`.
    pub fn validate(&self) -> Result<()> {
        let (nx, nu) = (self.nx(), self.nu());
        let bad = |m: String| Err(Error::InvalidInput(m));
        if self.horizon == 0 {
            return bad("horizon K must be at least 1".into());
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return bad(format!("dt must be positive and finite, got {}", self.dt));
        }
        if self.x0.len() != nx || self.x0.iter().any(|v| !v.is_finite()) {
            return bad(format!(
                "x0 must have {nx} finite components, got {:?}",
                self.x0
            ));
        }
        if self.goal.len() < 2 || self.goal.len() > nx || self.goal.iter().any(|v| !v.is_finite()) {
            return bad(format!(
                "goal must have 2..={nx} finite components, got {:?}",
                self.goal
            ));
        }
        if self.effort_weight.len() != nu
            || self
                .effort_weight
                .iter()
                .any(|v| !(v.is_finite() && *v > 0.0))
        {
            return bad(format!(
                "effort weight V must have {nu} positive entries, got {:?}",
                self.effort_weight
            ));
        }
        if !(self.info_weight.is_finite() && self.info_weight >= 0.0) {
            return bad(format!(
                "info weight must be finite and ≥ 0, got {}",
                self.info_weight
            ));
        }
        if self.moments.len() != self.horizon || self.moments.iter().any(|s| s.shape() != (nx, nx))
        {
            return bad(format!(
                "need {} moment matrices S_t of size {nx}×{nx}",
                self.horizon
            ));
        }
        if self.balls.is_empty() {
            return bad("the body needs at least one ball".into());
        }
        if !self.obstacles.is_empty() && self.obstacles.len() != self.balls.len() {
            return bad("obstacle frames must be given per body ball".into());
        }
        if self.model.heading_index().is_none() && self.balls.iter().any(|b| b.offset != 0.0) {
            return bad("ball offsets need a model with a heading".into());
        }
        if let Some(vmax) = self.model.max_planar_speed() {
            let distance = (self.goal[0] - self.x0[0]).hypot(self.goal[1] - self.x0[1]);
            let reach = self.horizon as f64 * self.dt * vmax;
            if distance > reach * (1.0 + 1e-12) {
                return Err(Error::GoalUnreachable {
                    distance,
                    reach,
                    horizon: self.horizon,
                    dt: self.dt,
                    max_speed: vmax,
                });
            }
        }
        Ok(())
    }

    /// Propagates `S_0` along a nominal control sequence: `S_t = A_{t−1} S_{t−1} A_{t−1}ᵀ`,
    /// returning `S_1..S_K`.
    pub fn propagate_moments(
        model: &dyn MotionModel,
        x0: &[f64],
        s0: &DMatrix<f64>,
        nominal: &[f64],
        dt: f64,
    ) -> Vec<DMatrix<f64>> {
        let (nx, nu) = (model.state_dim(), model.control_dim());
        let k = nominal.len() / nu;
        let mut a = DMatrix::zeros(nx, nx);
        let mut b = DMatrix::zeros(nx, nu);
        let mut x = x0.to_vec();
        let mut next = vec![0.0; nx];
        let mut s = s0.clone();
        let mut out = Vec::with_capacity(k);
        for t in 0..k {
            let u = &nominal[t * nu..(t + 1) * nu];
            model.jacobians(&x, u, dt, &mut a, &mut b);
            s = &a * &s * a.transpose();
            out.push(s.clone());
            model.step(&x, u, dt, &mut next);
            std::mem::swap(&mut x, &mut next);
        }
        out
    }
}

/// Reusable buffers for rollouts, Jacobians and the adjoint pass (allocated once per
/// problem size, reused every evaluation). Holds `(K + 1)·n_x` states, `K` Jacobian pairs
/// and `2(K + 1)·n_x` adjoint entries.
#[derive(Debug, Clone)]
pub struct Workspace {
    nx: usize,
    nu: usize,
    horizon: usize,
    /// Rolled-out states `x̂_0..x̂_K`, flat.
    pub xs: Vec<f64>,
    a: Vec<DMatrix<f64>>,
    b: Vec<DMatrix<f64>>,
    gx: Vec<f64>,
    lam: Vec<f64>,
    scratch: Vec<f64>,
}

impl Workspace {
    /// Buffers for `n_x`, `n_u`, `K`.
    pub fn new(nx: usize, nu: usize, horizon: usize) -> Self {
        Self {
            nx,
            nu,
            horizon,
            xs: vec![0.0; (horizon + 1) * nx],
            a: vec![DMatrix::zeros(nx, nx); horizon],
            b: vec![DMatrix::zeros(nx, nu); horizon],
            gx: vec![0.0; (horizon + 1) * nx],
            lam: vec![0.0; nx],
            scratch: vec![0.0; nx],
        }
    }

    /// Whether this workspace fits a problem.
    pub fn fits(&self, p: &Problem) -> bool {
        self.nx == p.nx() && self.nu == p.nu() && self.horizon == p.horizon
    }

    /// State `t` of the last rollout.
    pub fn state(&self, t: usize) -> &[f64] {
        &self.xs[t * self.nx..(t + 1) * self.nx]
    }
}

/// Rolls `u` out from `x̂_0`; with `jacobians`, also stores `A_t`, `B_t`.
pub fn rollout(p: &Problem, u: &[f64], ws: &mut Workspace, jacobians: bool) {
    let (nx, nu) = (p.nx(), p.nu());
    ws.xs[..nx].copy_from_slice(&p.x0);
    for t in 0..p.horizon {
        let ut = &u[t * nu..(t + 1) * nu];
        let (head, tail) = ws.xs.split_at_mut((t + 1) * nx);
        let x = &head[t * nx..];
        p.model.step(x, ut, p.dt, &mut tail[..nx]);
        if jacobians {
            p.model.jacobians(x, ut, p.dt, &mut ws.a[t], &mut ws.b[t]);
        }
    }
}

/// Ball centre `p + Rot(θ)(offset, 0)` and its derivative in `θ` (zero without heading).
fn ball_centre(p: &Problem, x: &[f64], ball: &BodyBall) -> (Vector2<f64>, Vector2<f64>) {
    let pos = Vector2::new(x[0], x[1]);
    match p.model.heading_index() {
        Some(h) if ball.offset != 0.0 => {
            let (r, dr) = rot_and_derivative(x[h]);
            let o = Vector2::new(ball.offset, 0.0);
            (pos + r * o, dr * o)
        }
        _ => (pos, Vector2::zeros()),
    }
}

fn frame(frames: &[Vec<BarrierEllipse>], t: usize) -> &[BarrierEllipse] {
    &frames[t.min(frames.len().saturating_sub(1))]
}

/// Sub-steps per horizon step for the dense obstacle check of a trajectory.
pub const CHECK_SUBSTEPS: usize = 8;

/// Whether the body balls' centres, interpolated at [`CHECK_SUBSTEPS`] points per step along
/// the flat trajectory `xs` (`(K + 1)·n_x` states), enter any barrier ellipse of the matching
/// time frame (exact segment–ellipse tests between sub-samples). Allocation-free.
///
/// The barrier is soft (SPEC §3): this is the hard check every optimised plan must pass, and
/// the solvers use it to refuse steps that carry a collision-free iterate into an obstacle.
pub fn trajectory_enters_obstacle(
    model: &dyn MotionModel,
    xs: &[f64],
    balls: &[BodyBall],
    obstacles: &[Vec<Vec<BarrierEllipse>>],
) -> bool {
    let nx = model.state_dim();
    let heading = model.heading_index();
    let steps = xs.len() / nx;
    let centre = |x: &[f64], a: f64, y: &[f64], off: f64| -> Vector2<f64> {
        let px = x[0] + a * (y[0] - x[0]);
        let py = x[1] + a * (y[1] - x[1]);
        match heading {
            Some(h) if off != 0.0 => {
                let th = x[h] + a * crate::model::wrap_angle(y[h] - x[h]);
                let (s, c) = th.sin_cos();
                Vector2::new(px + c * off, py + s * off)
            }
            _ => Vector2::new(px, py),
        }
    };
    for (bi, ball) in balls.iter().enumerate() {
        let Some(frames) = obstacles.get(bi) else {
            continue;
        };
        if frames.is_empty() {
            continue;
        }
        for t in 1..steps {
            let es = frame(frames, t - 1);
            let (xa, xb) = (&xs[(t - 1) * nx..t * nx], &xs[t * nx..(t + 1) * nx]);
            let mut prev = centre(xa, 0.0, xb, ball.offset);
            for s in 1..=CHECK_SUBSTEPS {
                let cur = centre(xa, s as f64 / CHECK_SUBSTEPS as f64, xb, ball.offset);
                if es.iter().any(|e| e.ellipse.segment_intersects(&prev, &cur)) {
                    return true;
                }
                prev = cur;
            }
        }
    }
    false
}

/// Cost `J(u)` split into terms; with `grad`, the exact gradient `∂J/∂u` by the adjoint pass
///
/// ```text
/// λ_K = ∂ℓ/∂x_K,   λ_t = ∂ℓ/∂x_t + A_tᵀ λ_{t+1},   ∂J/∂u_t = 2 V u_t + B_tᵀ λ_{t+1}
/// ```
pub fn evaluate(
    p: &Problem,
    u: &[f64],
    ws: &mut Workspace,
    grad: Option<&mut [f64]>,
) -> CostBreakdown {
    let (nx, nu, k) = (p.nx(), p.nu(), p.horizon);
    let want_grad = grad.is_some();
    rollout(p, u, ws, want_grad);
    let mut c = CostBreakdown::default();
    if want_grad {
        ws.gx.iter_mut().for_each(|g| *g = 0.0);
    }
    // Effort.
    for t in 0..k {
        for j in 0..nu {
            let v = u[t * nu + j];
            c.effort += p.effort_weight[j] * v * v;
        }
    }
    // Information, t = 1..K.
    if p.info_weight > 0.0 {
        for t in 1..=k {
            let x = &ws.xs[t * nx..(t + 1) * nx];
            let val = if want_grad {
                ws.scratch.iter_mut().for_each(|v| *v = 0.0);
                let val = p
                    .sensor
                    .info_cost(x, &p.moments[t - 1], Some(&mut ws.scratch));
                for i in 0..nx {
                    ws.gx[t * nx + i] += p.info_weight * ws.scratch[i];
                }
                val
            } else {
                p.sensor.info_cost(x, &p.moments[t - 1], None)
            };
            c.info += p.info_weight * val;
        }
    }
    // Obstacles, segment (x̂_{t−1}, x̂_t) against the frame of time t−1.
    for (bi, ball) in p.balls.iter().enumerate() {
        let Some(frames) = p.obstacles.get(bi) else {
            continue;
        };
        if frames.is_empty() {
            continue;
        }
        for t in 1..=k {
            let es = frame(frames, t - 1);
            if es.is_empty() {
                continue;
            }
            let (ca, dca) = ball_centre(p, &ws.xs[(t - 1) * nx..t * nx], ball);
            let (cb, dcb) = ball_centre(p, &ws.xs[t * nx..(t + 1) * nx], ball);
            if want_grad {
                let mut ga = Vector2::zeros();
                let mut gb = Vector2::zeros();
                c.obstacle += segment_cost(&ca, &cb, es, &p.barrier, Some((&mut ga, &mut gb)));
                for (tt, g, dc) in [(t - 1, ga, dca), (t, gb, dcb)] {
                    let gx = &mut ws.gx[tt * nx..(tt + 1) * nx];
                    gx[0] += g[0];
                    gx[1] += g[1];
                    if let Some(h) = p.model.heading_index() {
                        gx[h] += g.dot(&dc);
                    }
                }
            } else {
                c.obstacle += segment_cost(&ca, &cb, es, &p.barrier, None);
            }
        }
    }
    c.total = c.info + c.effort + c.obstacle;
    if let Some(grad) = grad {
        // Backward pass.
        ws.lam.copy_from_slice(&ws.gx[k * nx..(k + 1) * nx]);
        for t in (0..k).rev() {
            for j in 0..nu {
                let mut s = 2.0 * p.effort_weight[j] * u[t * nu + j];
                for i in 0..nx {
                    s += ws.b[t][(i, j)] * ws.lam[i];
                }
                grad[t * nu + j] = s;
            }
            if t > 0 {
                for j in 0..nx {
                    let mut s = ws.gx[t * nx + j];
                    for i in 0..nx {
                        s += ws.a[t][(i, j)] * ws.lam[i];
                    }
                    ws.scratch[j] = s;
                }
                std::mem::swap(&mut ws.lam, &mut ws.scratch);
            }
        }
    }
    c
}

/// Terminal residual `F1(u) = x̂_K[goal components] − x_g` (heading wrapped) into `out`.
pub fn terminal_residual(p: &Problem, u: &[f64], ws: &mut Workspace, out: &mut [f64]) {
    rollout(p, u, ws, false);
    terminal_from_rollout(p, ws, out);
}

/// Terminal residual `F1` of the last rollout held in `ws` (no new rollout).
pub fn terminal_from_last_rollout(p: &Problem, ws: &Workspace, out: &mut [f64]) {
    terminal_from_rollout(p, ws, out);
}

fn terminal_from_rollout(p: &Problem, ws: &Workspace, out: &mut [f64]) {
    let xk = ws.state(p.horizon);
    for (i, o) in out.iter_mut().enumerate() {
        *o = xk[i] - p.goal[i];
        if Some(i) == p.model.heading_index() {
            *o = crate::model::wrap_angle(*o);
        }
    }
}

/// Vector–Jacobian product `JF1(u)ᵀ d` into `out` (adjoint pass without stage costs).
pub fn terminal_vjp(p: &Problem, u: &[f64], d: &[f64], ws: &mut Workspace, out: &mut [f64]) {
    let (nx, nu, k) = (p.nx(), p.nu(), p.horizon);
    rollout(p, u, ws, true);
    ws.lam.iter_mut().for_each(|l| *l = 0.0);
    ws.lam[..d.len()].copy_from_slice(d);
    for t in (0..k).rev() {
        for j in 0..nu {
            out[t * nu + j] = (0..nx).map(|i| ws.b[t][(i, j)] * ws.lam[i]).sum();
        }
        for j in 0..nx {
            ws.scratch[j] = (0..nx).map(|i| ws.a[t][(i, j)] * ws.lam[i]).sum();
        }
        std::mem::swap(&mut ws.lam, &mut ws.scratch);
    }
}

impl Workspace {
    /// `A_t = ∂f/∂x` at step `t` of the last rollout made with Jacobians.
    pub fn jacobian_a(&self, t: usize) -> &DMatrix<f64> {
        &self.a[t]
    }
    /// `B_t = ∂f/∂u` at step `t` of the last rollout made with Jacobians.
    pub fn jacobian_b(&self, t: usize) -> &DMatrix<f64> {
        &self.b[t]
    }
}

/// Second-order stage data of the state terms of `J` (information and obstacles) along a
/// rollout, for Newton / Riccati steps (see `docs/solver.md`). The effort `Σ u_tᵀ V u_t` is
/// not included: its derivatives are `2 V u_t` and `2 V`.
///
/// With `ℓ(x_0..x_K) = Σ_t λ_I tr(W(x_t) S_t) + Σ_t cost_obst(x_{t−1}, x_t)`:
/// `gx[t] = ∂ℓ/∂x_t`, `hxx[t] = ∂²ℓ/∂x_t²`, `hcross[t] = ∂²ℓ/∂x_t ∂x_{t+1}` (the only
/// off-diagonal blocks, from the segment integrals). Holds `(K + 1)(n_x + n_x²) + K n_x²`
/// floats and a few scratch vectors.
#[derive(Debug, Clone)]
pub struct StageDerivatives {
    nx: usize,
    horizon: usize,
    /// `∂ℓ/∂x_t`, `t = 0..K`, flat (`(K + 1)·n_x`).
    pub gx: Vec<f64>,
    /// `∂²ℓ/∂x_t²`, `t = 0..K`, each `n_x × n_x` row-major.
    pub hxx: Vec<f64>,
    /// `∂²ℓ/∂x_t ∂x_{t+1}`, `t = 0..K−1`, each `n_x × n_x` row-major (rows: `x_t`).
    pub hcross: Vec<f64>,
    gp: Vec<f64>,
    hp: Vec<f64>,
}

impl StageDerivatives {
    /// Buffers for `n_x`, `K`.
    pub fn new(nx: usize, horizon: usize) -> Self {
        Self {
            nx,
            horizon,
            gx: vec![0.0; (horizon + 1) * nx],
            hxx: vec![0.0; (horizon + 1) * nx * nx],
            hcross: vec![0.0; horizon * nx * nx],
            gp: vec![0.0; nx],
            hp: vec![0.0; nx * nx],
        }
    }

    /// Whether these buffers fit a problem.
    pub fn fits(&self, p: &Problem) -> bool {
        self.nx == p.nx() && self.horizon == p.horizon
    }
}

/// `Φ(x)` with its gradient and Hessian added into `g`, `h` (same value as
/// [`super::barrier::phi`]).
///
/// ```text
/// ∇² exp(−r^q) = φ''(r)·∇r∇rᵀ + φ'(r)·2P,  ∇r = 2P(x − c),
///   φ' = −q r^{q−1} e,  φ'' = e (q² r^{2q−2} − q(q−1) r^{q−2}),  e = exp(−r^q)
/// ∇² ‖v‖⁻² = −2 I/‖v‖⁴ + 8 v vᵀ/‖v‖⁶,  v = x − a
/// ```
pub fn phi_hessian(
    x: &Vector2<f64>,
    ellipses: &[BarrierEllipse],
    s: &BarrierSettings,
    g: &mut Vector2<f64>,
    h: &mut Matrix2<f64>,
) -> f64 {
    let mut val = 0.0;
    let mut gl = Vector2::zeros();
    let mut hl = Matrix2::zeros();
    for be in ellipses {
        let d = x - be.ellipse.center;
        let pd: Vector2<f64> = be.ellipse.p * d;
        let r = d.dot(&pd).max(0.0);
        let rq = if s.q == 2.0 { r * r } else { r.powf(s.q) };
        let ex = (-rq).exp();
        val += ex;
        let phi1 = if r > 0.0 {
            -s.q * rq / r * ex
        } else if s.q == 1.0 {
            -ex
        } else {
            0.0
        };
        gl += pd * (2.0 * phi1);
        hl += be.ellipse.p * (2.0 * phi1);
        if r > 0.0 {
            let phi2 = ex * (s.q * s.q * rq * rq - s.q * (s.q - 1.0) * rq) / (r * r);
            hl += pd * pd.transpose() * (4.0 * phi2);
        }
        let [v, gx, gy, hxx, hyy, hxy] =
            super::barrier::axis_terms_hessian(x, &be.axis_points, s.axis_weight);
        val += v;
        gl[0] += gx;
        gl[1] += gy;
        hl[(0, 0)] += hxx;
        hl[(1, 1)] += hyy;
        hl[(0, 1)] += hxy;
        hl[(1, 0)] += hxy;
    }
    *g += gl * s.weight;
    *h += hl * s.weight;
    val * s.weight
}

/// Second derivatives of one segment cost `C(x_a, x_b) = (ℓ/n_s) Σ_s Φ(y_s)`,
/// `y_s = x_a + τ_s (x_b − x_a)`, `ℓ = sqrt(‖δ‖² + ε²)`, `δ = x_b − x_a`:
///
/// ```text
/// ∇²C = (1/n_s) [ ℓ ∇²Σ + ℓ' ∇Σᵀ + ∇Σ ℓ'ᵀ + Σ ∇²ℓ ],   Σ = Σ_s Φ(y_s),
/// ∇²Σ = Σ_s [(1−τ)², τ(1−τ); τ(1−τ), τ²] ⊗ ∇²Φ(y_s),
/// ℓ' = (−δ/ℓ, δ/ℓ),   ∇²ℓ = [M, −M; −M, M],   M = (I − δδᵀ/ℓ²)/ℓ.
/// ```
///
/// Returns the value and `(g_a, g_b, H_aa, H_ab, H_bb)`.
pub fn segment_hessian(
    xa: &Vector2<f64>,
    xb: &Vector2<f64>,
    ellipses: &[BarrierEllipse],
    s: &BarrierSettings,
) -> (f64, SegmentDerivatives) {
    let mut out = SegmentDerivatives::default();
    if ellipses.is_empty() {
        return (0.0, out);
    }
    let delta = xb - xa;
    let ell = (delta.norm_squared() + s.eps * s.eps).sqrt();
    let ns = s.line_samples.max(1);
    let nsf = ns as f64;
    let mut sum = 0.0;
    let (mut ga, mut gb) = (Vector2::zeros(), Vector2::zeros());
    let (mut haa, mut hab, mut hbb) = (Matrix2::zeros(), Matrix2::zeros(), Matrix2::zeros());
    for k in 0..ns {
        let tau = (k as f64 + 0.5) / nsf;
        let mut g = Vector2::zeros();
        let mut h = Matrix2::zeros();
        sum += phi_hessian(&(xa + delta * tau), ellipses, s, &mut g, &mut h);
        ga += g * (1.0 - tau);
        gb += g * tau;
        haa += h * ((1.0 - tau) * (1.0 - tau));
        hab += h * (tau * (1.0 - tau));
        hbb += h * (tau * tau);
    }
    let dir = delta / ell;
    let m = (Matrix2::identity() - dir * dir.transpose()) / ell;
    let w = ell / nsf;
    let sn = sum / nsf;
    out.ga = ga * w - dir * sn;
    out.gb = gb * w + dir * sn;
    out.haa = (haa * ell - dir * ga.transpose() - ga * dir.transpose() + m * sum) / nsf;
    out.hab = (hab * ell - dir * gb.transpose() + ga * dir.transpose() - m * sum) / nsf;
    out.hbb = (hbb * ell + dir * gb.transpose() + gb * dir.transpose() + m * sum) / nsf;
    (w * sum, out)
}

/// Gradient and Hessian blocks of one segment cost in its end points.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SegmentDerivatives {
    /// `∂C/∂x_a`.
    pub ga: Vector2<f64>,
    /// `∂C/∂x_b`.
    pub gb: Vector2<f64>,
    /// `∂²C/∂x_a²`.
    pub haa: Matrix2<f64>,
    /// `∂²C/∂x_a ∂x_b` (rows: `x_a`).
    pub hab: Matrix2<f64>,
    /// `∂²C/∂x_b²`.
    pub hbb: Matrix2<f64>,
}

/// Cost `J(u)` like [`evaluate`], and the stage derivatives of its state terms into `d`;
/// rolls out with Jacobians, so `ws.jacobian_a(t)`, `ws.jacobian_b(t)` hold `A_t`, `B_t`.
///
/// Obstacle terms: exact analytic Hessians ([`segment_hessian`]), chained through the ball
/// centre `c(x) = p + Rot(θ)o` with its curvature `∂²c/∂θ² = −Rot(θ)o`. Information term:
/// exact gradient from [`Sensor::info_cost`] and Hessian from [`Sensor::info_hessian`]
/// (analytic for [`crate::model::RangeBearing`]; a sensor without one falls back to the
/// trait's central difference of the exact gradient). Only the Newton matrix uses the
/// Hessian, never the gradient or the stopping test.
pub fn stage_derivatives(
    p: &Problem,
    u: &[f64],
    ws: &mut Workspace,
    d: &mut StageDerivatives,
) -> CostBreakdown {
    let (nx, nu, k) = (p.nx(), p.nu(), p.horizon);
    rollout(p, u, ws, true);
    d.gx.iter_mut().for_each(|v| *v = 0.0);
    d.hxx.iter_mut().for_each(|v| *v = 0.0);
    d.hcross.iter_mut().for_each(|v| *v = 0.0);
    let mut c = CostBreakdown::default();
    for t in 0..k {
        for j in 0..nu {
            let v = u[t * nu + j];
            c.effort += p.effort_weight[j] * v * v;
        }
    }
    if p.info_weight > 0.0 {
        let lam = p.info_weight;
        for t in 1..=k {
            let x = &ws.xs[t * nx..(t + 1) * nx];
            let s = &p.moments[t - 1];
            d.gp.iter_mut().for_each(|v| *v = 0.0);
            c.info += lam * p.sensor.info_cost(x, s, Some(&mut d.gp));
            for i in 0..nx {
                d.gx[t * nx + i] += lam * d.gp[i];
            }
            let h = &mut d.hxx[t * nx * nx..(t + 1) * nx * nx];
            d.hp.iter_mut().for_each(|v| *v = 0.0);
            p.sensor.info_hessian(x, s, &mut d.hp);
            h.iter_mut().zip(&d.hp).for_each(|(a, b)| *a += lam * b);
        }
    }
    let heading = p.model.heading_index();
    for (bi, ball) in p.balls.iter().enumerate() {
        let Some(frames) = p.obstacles.get(bi) else {
            continue;
        };
        if frames.is_empty() {
            continue;
        }
        for t in 1..=k {
            let es = frame(frames, t - 1);
            if es.is_empty() {
                continue;
            }
            let xa = &ws.xs[(t - 1) * nx..t * nx];
            let xb = &ws.xs[t * nx..(t + 1) * nx];
            let (ca, dca) = ball_centre(p, xa, ball);
            let (cb, dcb) = ball_centre(p, xb, ball);
            let (val, sd) = segment_hessian(&ca, &cb, es, &p.barrier);
            c.obstacle += val;
            // Jacobian of a ball centre in x: columns 0, 1 the identity, column h = dc.
            let jac = |dc: &Vector2<f64>, row: usize, col: usize| -> f64 {
                if col < 2 {
                    if row == col {
                        1.0
                    } else {
                        0.0
                    }
                } else if Some(col) == heading {
                    dc[row]
                } else {
                    0.0
                }
            };
            let offset_curv = |x: &[f64], cpt: &Vector2<f64>, g: &Vector2<f64>| -> f64 {
                // g · ∂²c/∂θ² = −g · (c − p)
                -(g[0] * (cpt[0] - x[0]) + g[1] * (cpt[1] - x[1]))
            };
            let blocks = [
                (t - 1, &sd.ga, &sd.haa, &dca, &ca, xa),
                (t, &sd.gb, &sd.hbb, &dcb, &cb, xb),
            ];
            for (tt, g, hm, dc, cpt, x) in blocks {
                let gx = &mut d.gx[tt * nx..(tt + 1) * nx];
                gx[0] += g[0];
                gx[1] += g[1];
                if let Some(h) = heading {
                    gx[h] += g.dot(dc);
                }
                let hx = &mut d.hxx[tt * nx * nx..(tt + 1) * nx * nx];
                for i in 0..nx {
                    for j in 0..nx {
                        let mut s = 0.0;
                        for a in 0..2 {
                            for b in 0..2 {
                                s += jac(dc, a, i) * hm[(a, b)] * jac(dc, b, j);
                            }
                        }
                        hx[i * nx + j] += s;
                    }
                }
                if let Some(h) = heading {
                    if ball.offset != 0.0 {
                        hx[h * nx + h] += offset_curv(x, cpt, g);
                    }
                }
            }
            let hc = &mut d.hcross[(t - 1) * nx * nx..t * nx * nx];
            for i in 0..nx {
                for j in 0..nx {
                    let mut s = 0.0;
                    for a in 0..2 {
                        for b in 0..2 {
                            s += jac(&dca, a, i) * sd.hab[(a, b)] * jac(&dcb, b, j);
                        }
                    }
                    hc[i * nx + j] += s;
                }
            }
        }
    }
    c.total = c.info + c.effort + c.obstacle;
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Ellipse;
    use crate::model::{
        Holonomic2d, InfoAggregation, Landmark, Mecanum, MecanumGeometry, NoiseGrowth, RangeBearing,
    };
    use nalgebra::{Matrix2, Vector2};

    fn sensor(heading: Option<usize>) -> RangeBearing {
        RangeBearing {
            landmarks: vec![
                Landmark {
                    position: [1.0, -0.5],
                },
                Landmark {
                    position: [0.2, 1.4],
                },
            ],
            range: NoiseGrowth {
                sigma0: 0.01,
                kappa: 0.05,
            },
            bearing: NoiseGrowth {
                sigma0: 0.01,
                kappa: 0.05,
            },
            max_range: None,
            heading_index: heading,
            aggregation: InfoAggregation::Sum,
        }
    }

    fn frames(radius_scale: f64, k: usize) -> Vec<Vec<BarrierEllipse>> {
        // K distinct frames: the ellipse drifts and turns over the horizon.
        (0..k)
            .map(|t| {
                let e = Ellipse::new(
                    Vector2::new(0.9, 0.6),
                    Matrix2::new(6.0, 1.0, 1.0, 4.0) / (radius_scale * radius_scale),
                );
                vec![BarrierEllipse::new(
                    e.moved(
                        Vector2::new(0.9 + 0.01 * t as f64, 0.6 - 0.005 * t as f64),
                        0.03 * t as f64,
                    ),
                    10,
                )]
            })
            .collect()
    }

    fn fd_check(p: &Problem, u: &[f64]) -> f64 {
        let mut ws = Workspace::new(p.nx(), p.nu(), p.horizon);
        let mut g = vec![0.0; u.len()];
        evaluate(p, u, &mut ws, Some(&mut g));
        let mut worst: f64 = 0.0;
        for i in 0..u.len() {
            let h = 1e-6;
            let (mut up, mut um) = (u.to_vec(), u.to_vec());
            up[i] += h;
            um[i] -= h;
            let num = (evaluate(p, &up, &mut ws, None).total
                - evaluate(p, &um, &mut ws, None).total)
                / (2.0 * h);
            worst = worst.max((g[i] - num).abs() / num.abs().max(1.0));
        }
        worst
    }

    #[test]
    fn point_robot_gradient_with_time_varying_obstacles_matches_finite_differences() {
        let model = Holonomic2d {
            process_noise: [0.0; 2],
            u_max: 1.0,
        };
        let sens = sensor(None);
        let k = 12;
        let p = Problem {
            model: &model,
            sensor: &sens,
            dt: 0.1,
            horizon: k,
            x0: vec![0.0, 0.0],
            goal: vec![1.5, 1.2],
            info_weight: 0.7,
            effort_weight: vec![1.0, 2.0],
            moments: vec![DMatrix::from_row_slice(2, 2, &[0.1, 0.02, 0.02, 0.05]); k],
            balls: vec![BodyBall {
                offset: 0.0,
                radius: 0.1,
            }],
            obstacles: vec![frames(1.0, k)],
            barrier: BarrierSettings::default(),
        };
        let u: Vec<f64> = (0..2 * k)
            .map(|i| 0.4 + 0.3 * ((i as f64) * 0.7).sin())
            .collect();
        let err = fd_check(&p, &u);
        assert!(err < 1e-5, "relative gradient error {err}");
    }

    #[test]
    fn mecanum_two_ball_gradient_matches_finite_differences() {
        let model = Mecanum {
            geometry: MecanumGeometry::YOUBOT,
            process_noise: [0.0; 3],
            omega_max: 12.0,
        };
        let sens = sensor(Some(2));
        let k = 10;
        let s0 = DMatrix::from_row_slice(
            3,
            3,
            &[0.05, 0.01, 0.0, 0.01, 0.04, 0.005, 0.0, 0.005, 0.02],
        );
        let nominal: Vec<f64> = (0..4 * k)
            .map(|i| 3.0 + 2.0 * ((i as f64) * 1.3).cos())
            .collect();
        let p = Problem {
            model: &model,
            sensor: &sens,
            dt: 0.2,
            horizon: k,
            x0: vec![0.0, 0.1, 0.3],
            goal: vec![1.0, 0.8],
            info_weight: 0.5,
            effort_weight: vec![0.02; 4],
            moments: Problem::propagate_moments(&model, &[0.0, 0.1, 0.3], &s0, &nominal, 0.2),
            balls: vec![
                BodyBall {
                    offset: 0.145,
                    radius: 0.24,
                },
                BodyBall {
                    offset: -0.145,
                    radius: 0.24,
                },
            ],
            obstacles: vec![frames(1.2, 1), frames(1.2, 1)],
            barrier: BarrierSettings::default(),
        };
        let err = fd_check(&p, &nominal);
        assert!(err < 1e-5, "relative gradient error {err}");
    }

    #[test]
    fn terminal_vjp_is_the_transposed_jacobian() {
        let model = Mecanum {
            geometry: MecanumGeometry::YOUBOT,
            process_noise: [0.0; 3],
            omega_max: 12.0,
        };
        let sens = sensor(Some(2));
        let k = 6;
        let p = Problem {
            model: &model,
            sensor: &sens,
            dt: 0.2,
            horizon: k,
            x0: vec![0.0, 0.1, 0.3],
            goal: vec![1.0, 0.8, 0.2],
            info_weight: 0.0,
            effort_weight: vec![1.0; 4],
            moments: vec![DMatrix::zeros(3, 3); k],
            balls: vec![BodyBall {
                offset: 0.0,
                radius: 0.0,
            }],
            obstacles: vec![],
            barrier: BarrierSettings::default(),
        };
        let u: Vec<f64> = (0..4 * k).map(|i| 2.0 * ((i as f64) * 0.9).sin()).collect();
        let mut ws = Workspace::new(3, 4, k);
        let d = [0.3, -1.1, 0.7];
        let mut vjp = vec![0.0; 4 * k];
        terminal_vjp(&p, &u, &d, &mut ws, &mut vjp);
        for i in 0..4 * k {
            let h = 1e-6;
            let (mut up, mut um) = (u.clone(), u.clone());
            up[i] += h;
            um[i] -= h;
            let (mut rp, mut rm) = ([0.0; 3], [0.0; 3]);
            terminal_residual(&p, &up, &mut ws, &mut rp);
            terminal_residual(&p, &um, &mut ws, &mut rm);
            let num: f64 = (0..3).map(|j| d[j] * (rp[j] - rm[j]) / (2.0 * h)).sum();
            assert!((vjp[i] - num).abs() < 1e-7, "{i}: {} vs {num}", vjp[i]);
        }
    }
}
