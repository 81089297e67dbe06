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

use super::barrier::{rot_and_derivative, segment_cost, with_widest_lanes, BarrierSettings};
pub use super::body::BodyBall;
use super::clearance::{clearance, ClearanceSettings};
use super::derivatives::add_centre_gradient;
use super::obstacles::{Near, Obstacles};
use crate::model::{MotionModel, Sensor};
use crate::{Error, Result};
use nalgebra::{DMatrix, Vector2};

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

/// One instance of the planning problem, borrowed from the caller's request and settings
/// (built by [`super::PlanRequest::problem`], the one constructor, which validates it).
#[non_exhaustive]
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
    pub x0: &'a [f64],
    /// Goal: the first `goal.len()` state components at `t' + K`.
    pub goal: &'a [f64],
    /// `λ_I`.
    pub info_weight: f64,
    /// Diagonal of `V` (length `n_u`).
    pub effort_weight: &'a [f64],
    /// `S_t` for `t = 1..K` (length `K`).
    pub moments: Vec<DMatrix<f64>>,
    /// The body balls the barrier acts on (one ball at offset 0 for a point robot).
    pub balls: &'a [BodyBall],
    /// Barrier ellipses `[ball][t][i]` (see [`Obstacles`]).
    pub obstacles: Obstacles<'a>,
    /// Barrier constants.
    pub barrier: BarrierSettings,
    /// The belief clearance on the ball centres of `x̂_1..x̂_K`
    /// ([`super::ClearanceSettings`], `docs/barrier.md`); `None`: the paper's cost.
    pub clearance: Option<ClearanceSettings>,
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

    /// Whether there are obstacles.
    pub fn has_obstacles(&self) -> bool {
        !self.obstacles.is_empty()
    }

    /// Whether the flat trajectory `xs` enters a barrier ellipse (the dense check,
    /// [`Obstacles::trajectory_enters`]).
    pub fn trajectory_enters_obstacle(&self, xs: &[f64]) -> bool {
        self.obstacles.trajectory_enters(self.model, xs, self.balls)
    }

    /// Projects every control of the flat sequence `u` onto the saturation set.
    pub fn project_controls(&self, u: &mut [f64]) {
        let (nu, sat) = (self.nu(), self.model.saturation());
        for t in 0..self.horizon {
            sat.project(&mut u[t * nu..(t + 1) * nu]);
        }
    }

    /// Checks sizes and finiteness, and that the goal is reachable under saturation.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] on inconsistent sizes or non-finite numbers;
    /// [`Error::GoalUnreachable`] when `‖p_g − p̂‖ > K·dt·v_max`.
    pub(crate) fn validate(&self) -> Result<()> {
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
        if !self.obstacles.is_empty() && self.obstacles.balls() != self.balls.len() {
            return bad("obstacle frames must be given per body ball".into());
        }
        if let Some(idx) = self.obstacles.index() {
            if !idx.fits(self.obstacles.frames(), &self.barrier) {
                return bad(
                    "the spatial index was built for other frames or barrier constants".into(),
                );
            }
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
    /// Ellipse ids a spatial-index query found near a segment.
    pub(crate) near: Vec<u32>,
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
            near: Vec::new(),
        }
    }

    /// Whether this workspace fits a problem.
    pub fn fits(&self, p: &Problem) -> bool {
        self.nx == p.nx() && self.nu == p.nu() && self.horizon == p.horizon
    }

    /// The workspace in `slot`, (re)allocated when it does not fit `p`.
    pub(crate) fn reuse<'w>(slot: &'w mut Option<Workspace>, p: &Problem) -> &'w mut Workspace {
        if !slot.as_ref().is_some_and(|w| w.fits(p)) {
            *slot = Some(Workspace::new(p.nx(), p.nu(), p.horizon));
        }
        slot.get_or_insert_with(|| Workspace::new(p.nx(), p.nu(), p.horizon))
    }

    /// State `t` of the last rollout.
    pub fn state(&self, t: usize) -> &[f64] {
        &self.xs[t * self.nx..(t + 1) * self.nx]
    }
}

/// Rolls `u` out from `x̂_0`; with `jacobians`, also stores `A_t`, `B_t`.
pub(crate) fn rollout(p: &Problem, u: &[f64], ws: &mut Workspace, jacobians: bool) {
    let (nx, nu) = (p.nx(), p.nu());
    ws.xs[..nx].copy_from_slice(p.x0);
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
pub(crate) fn ball_centre(p: &Problem, x: &[f64], ball: &BodyBall) -> (Vector2<f64>, Vector2<f64>) {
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
    // Compiled for the CPU's widest vector instructions (the barrier's sample groups).
    with_widest_lanes(
        #[inline(always)]
        |lanes| {
            for (bi, ball) in p.balls.iter().enumerate() {
                for t in 1..=k {
                    let es = p.obstacles.frame(bi, t - 1);
                    if es.is_empty() {
                        continue;
                    }
                    let (ca, dca) = ball_centre(p, &ws.xs[(t - 1) * nx..t * nx], ball);
                    let (cb, dcb) = ball_centre(p, &ws.xs[t * nx..(t + 1) * nx], ball);
                    let near = p.obstacles.near(bi, t - 1, &ca, &cb, &mut ws.near);
                    if want_grad {
                        let mut ga = Vector2::zeros();
                        let mut gb = Vector2::zeros();
                        c.obstacle += segment_cost(
                            &ca,
                            &cb,
                            near,
                            &p.barrier,
                            Some((&mut ga, &mut gb)),
                            lanes,
                        );
                        for (tt, g, dc) in [(t - 1, ga, dca), (t, gb, dcb)] {
                            let gx = &mut ws.gx[tt * nx..(tt + 1) * nx];
                            gx[0] += g[0];
                            gx[1] += g[1];
                            if let Some(h) = p.model.heading_index() {
                                gx[h] += g.dot(&dc);
                            }
                        }
                    } else {
                        c.obstacle += segment_cost(&ca, &cb, near, &p.barrier, None, lanes);
                    }
                }
            }
        },
    );
    c.obstacle += clearance_terms(p, ws, want_grad);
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

/// The states the belief clearance (`src/planner/clearance.rs`) visits, in order: every
/// body ball at `x̂_1..x̂_K` of the flat rollout `xs` whose frame `t` (the last frame for
/// `t = K`) has ellipses. `visit(t, ball, c, ∂c/∂θ, S_t's position block, the ellipses near
/// c)`; `scratch` holds the index's list. Nothing when the term is off.
pub(crate) fn clearance_states(
    p: &Problem,
    xs: &[f64],
    scratch: &mut Vec<u32>,
    mut visit: impl FnMut(
        usize,
        &BodyBall,
        &Vector2<f64>,
        &Vector2<f64>,
        &nalgebra::Matrix2<f64>,
        Near<'_>,
    ),
) {
    if !p.clearance.is_some_and(|cs| cs.is_on()) {
        return;
    }
    let nx = p.nx();
    for (bi, ball) in p.balls.iter().enumerate() {
        for t in 1..=p.horizon {
            if p.obstacles.frame(bi, t).is_empty() {
                continue;
            }
            let s = position_block(&p.moments[t - 1]);
            let (c, dc) = ball_centre(p, &xs[t * nx..(t + 1) * nx], ball);
            visit(
                t,
                ball,
                &c,
                &dc,
                &s,
                p.obstacles.near(bi, t, &c, &c, scratch),
            );
        }
    }
}

/// The belief clearance `w Σ_t Σ_balls Σ_e softplus(m − δ)²` over [`clearance_states`],
/// with its gradient added into `ws.gx` when `want_grad`; 0 when the term is off.
fn clearance_terms(p: &Problem, ws: &mut Workspace, want_grad: bool) -> f64 {
    let Some(cs) = p.clearance else {
        return 0.0;
    };
    let (nx, heading) = (p.nx(), p.model.heading_index());
    let mut total = 0.0;
    let gx = &mut ws.gx;
    clearance_states(p, &ws.xs, &mut ws.near, |t, _, c, dc, s, near| {
        if !want_grad {
            total += clearance(c, near, s, &cs, None);
            return;
        }
        let mut g = Vector2::zeros();
        total += clearance(c, near, s, &cs, Some(&mut g));
        add_centre_gradient(&mut gx[t * nx..(t + 1) * nx], &g, dc, heading);
    });
    total
}

/// The position block of a state covariance.
pub(crate) fn position_block(s: &DMatrix<f64>) -> nalgebra::Matrix2<f64> {
    nalgebra::Matrix2::new(s[(0, 0)], s[(0, 1)], s[(1, 0)], s[(1, 1)])
}

/// Terminal residual `F1(u) = x̂_K[goal components] − x_g` (heading wrapped) into `out`.
pub(crate) fn terminal_residual(p: &Problem, u: &[f64], ws: &mut Workspace, out: &mut [f64]) {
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
pub(crate) fn terminal_vjp(p: &Problem, u: &[f64], d: &[f64], ws: &mut Workspace, out: &mut [f64]) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Ellipse;
    use crate::model::{
        Holonomic2d, InfoAggregation, Landmark, Mecanum, MecanumGeometry, NoiseGrowth, RangeBearing,
    };
    use crate::planner::BarrierEllipse;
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
        let frames = [frames(1.0, k)];
        let obstacles = Obstacles::new(&frames);
        let p = Problem {
            model: &model,
            sensor: &sens,
            dt: 0.1,
            horizon: k,
            x0: &[0.0, 0.0],
            goal: &[1.5, 1.2],
            info_weight: 0.7,
            effort_weight: &[1.0, 2.0],
            moments: vec![DMatrix::from_row_slice(2, 2, &[0.1, 0.02, 0.02, 0.05]); k],
            balls: &[BodyBall {
                offset: 0.0,
                radius: 0.1,
            }],
            obstacles,
            barrier: BarrierSettings::default(),
            clearance: None,
        };
        let u: Vec<f64> = (0..2 * k)
            .map(|i| 0.4 + 0.3 * ((i as f64) * 0.7).sin())
            .collect();
        let err = fd_check(&p, &u);
        assert!(err < 1e-5, "relative gradient error {err}");
        with_clearance(p, &u);
    }

    /// `p` with the belief clearance on (its defaults): the clearance adds to the obstacle
    /// term, the gradient still matches finite differences, and the stage derivatives give
    /// the cost [`evaluate`] gives, to the last bit (the Newton line search compares them).
    fn with_clearance(mut p: Problem, u: &[f64]) {
        let mut ws = Workspace::new(p.nx(), p.nu(), p.horizon);
        let paper = evaluate(&p, u, &mut ws, None);
        p.clearance = Some(ClearanceSettings::default());
        let c = evaluate(&p, u, &mut ws, None);
        assert!(c.obstacle > paper.obstacle + 1.0, "{c:?} against {paper:?}");
        let err = fd_check(&p, u);
        assert!(
            err < 1e-5,
            "relative gradient error {err} with the clearance"
        );
        let mut d = crate::planner::derivatives::StageDerivatives::new(p.nx(), p.horizon);
        let sd = crate::planner::derivatives::stage_derivatives(&p, u, &mut ws, &mut d);
        assert_eq!(sd.total.to_bits(), c.total.to_bits());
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
        let frames = [frames(1.2, 1), frames(1.2, 1)];
        let obstacles = Obstacles::new(&frames);
        let p = Problem {
            model: &model,
            sensor: &sens,
            dt: 0.2,
            horizon: k,
            x0: &[0.0, 0.1, 0.3],
            goal: &[1.0, 0.8],
            info_weight: 0.5,
            effort_weight: &[0.02; 4],
            moments: Problem::propagate_moments(&model, &[0.0, 0.1, 0.3], &s0, &nominal, 0.2),
            balls: &[
                BodyBall {
                    offset: 0.145,
                    radius: 0.24,
                },
                BodyBall {
                    offset: -0.145,
                    radius: 0.24,
                },
            ],
            obstacles,
            barrier: BarrierSettings::default(),
            clearance: None,
        };
        let err = fd_check(&p, &nominal);
        assert!(err < 1e-5, "relative gradient error {err}");
        with_clearance(p, &nominal);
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
            x0: &[0.0, 0.1, 0.3],
            goal: &[1.0, 0.8, 0.2],
            info_weight: 0.0,
            effort_weight: &[1.0; 4],
            moments: vec![DMatrix::zeros(3, 3); k],
            balls: &[BodyBall {
                offset: 0.0,
                radius: 0.0,
            }],
            obstacles: Obstacles::none(),
            barrier: BarrierSettings::default(),
            clearance: None,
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
