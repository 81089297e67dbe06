//! Second-order stage data of the cost along a rollout, for the Newton method's Riccati
//! step (`docs/solver.md`): gradients and Hessians of the information and obstacle terms in
//! the states, with the cross blocks of the segment integrals.

use super::barrier::{segment_cost, segment_hessian, with_widest_lanes, Lanes};
use super::clearance::{clearance, clearance_hessian};
use super::problem::{ball_centre, clearance_states, rollout, CostBreakdown, Problem, Workspace};
use nalgebra::{Matrix2, Vector2};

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
    pub(crate) gx: Vec<f64>,
    /// `∂²ℓ/∂x_t²`, `t = 0..K`, each `n_x × n_x` row-major.
    pub(crate) hxx: Vec<f64>,
    /// `∂²ℓ/∂x_t ∂x_{t+1}`, `t = 0..K−1`, each `n_x × n_x` row-major (rows: `x_t`).
    pub(crate) hcross: Vec<f64>,
    /// The obstacle terms' part of `hxx` (the rest is the information term's), kept apart
    /// so that [`stage_derivatives_with`] can carry it to the next iterate.
    pub(crate) ohxx: Vec<f64>,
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
            ohxx: vec![0.0; (horizon + 1) * nx * nx],
            gp: vec![0.0; nx],
            hp: vec![0.0; nx * nx],
        }
    }

    /// Whether these buffers fit a problem.
    pub(crate) fn fits(&self, p: &Problem) -> bool {
        self.nx == p.nx() && self.horizon == p.horizon
    }
}

/// Cost `J(u)` like [`evaluate`](super::evaluate), and the stage derivatives of its state terms into `d`;
/// rolls out with Jacobians, so `ws.jacobian_a(t)`, `ws.jacobian_b(t)` hold `A_t`, `B_t`.
///
/// Obstacle terms: exact analytic Hessians (`segment_hessian`), chained through the ball
/// centre `c(x) = p + Rot(θ)o` with its curvature `∂²c/∂θ² = −Rot(θ)o`. Information term:
/// exact gradient from [`crate::model::Sensor::info_cost`] and Hessian from
/// [`crate::model::Sensor::info_hessian`]
/// (analytic for [`crate::model::RangeBearing`]; a sensor without one falls back to the
/// trait's central difference of the exact gradient). Only the Newton matrix uses the
/// Hessian, never the gradient or the stopping test.
pub fn stage_derivatives(
    p: &Problem,
    u: &[f64],
    ws: &mut Workspace,
    d: &mut StageDerivatives,
) -> CostBreakdown {
    stage_derivatives_with(p, u, ws, d, None, None)
}

/// [`stage_derivatives`]; with `stale`, the obstacle terms' value and gradient at `u` but
/// their Hessian blocks (`ohxx`, `hcross`) copied from `stale`, the stage derivatives of an
/// earlier iterate: the Newton solver's chord step in the barrier's curvature
/// ([`crate::planner::SolverSettings::stale_hessian_step`]). The barrier's value and gradient
/// then come from [`segment_cost`] (the axis sums without second derivatives, about 40 % of
/// [`segment_hessian`]'s work per segment); the value is the same to the last bit
/// (the same sums in the same order), the information term's Hessian is new.
///
/// With `info_hessians` (from [`info_hessians`], for a sensor whose information Hessian does
/// not depend on the state), the information term's Hessian blocks are read from there
/// instead of evaluated: the same values, to the last bit.
pub(crate) fn stage_derivatives_with(
    p: &Problem,
    u: &[f64],
    ws: &mut Workspace,
    d: &mut StageDerivatives,
    stale: Option<&StageDerivatives>,
    info_hessians: Option<&[f64]>,
) -> CostBreakdown {
    let (nu, k) = (p.nu(), p.horizon);
    rollout(p, u, ws, true);
    d.gx.iter_mut().for_each(|v| *v = 0.0);
    d.hxx.iter_mut().for_each(|v| *v = 0.0);
    // Without obstacles `ohxx` is neither cleared nor added (the buffers may have served a
    // problem with obstacles before, so `hcross`, which the Riccati step reads, is cleared).
    let obstacles = p.has_obstacles();
    match stale {
        Some(old) if obstacles => {
            d.hcross.copy_from_slice(&old.hcross);
            d.ohxx.copy_from_slice(&old.ohxx);
        }
        _ => {
            d.hcross.iter_mut().for_each(|v| *v = 0.0);
            if obstacles {
                d.ohxx.iter_mut().for_each(|v| *v = 0.0);
            }
        }
    }
    let mut c = CostBreakdown::default();
    for t in 0..k {
        for j in 0..nu {
            let v = u[t * nu + j];
            c.effort += p.effort_weight[j] * v * v;
        }
    }
    c.info = info_terms(p, ws, d, info_hessians);
    // Compiled for the CPU's widest vector instructions (the barrier's sample groups).
    c.obstacle = with_widest_lanes(
        #[inline(always)]
        |lanes| obstacle_terms(p, ws, d, stale, lanes),
    );
    c.obstacle += clearance_terms(p, ws, d);
    if obstacles {
        d.hxx.iter_mut().zip(&d.ohxx).for_each(|(a, b)| *a += b);
    }
    c.total = c.info + c.effort + c.obstacle;
    c
}

/// The obstacle terms `Σ_balls Σ_t cost_obst(c_{t−1}, c_t)` over the rollout in `ws`, their
/// gradient into `d.gx` and, unless `stale`, their Hessian blocks into `d.ohxx` and
/// `d.hcross`. `#[inline(always)]`, so that [`with_widest_lanes`]'s AVX2 instance compiles
/// the barrier's sample groups for it.
#[inline(always)]
fn obstacle_terms(
    p: &Problem,
    ws: &mut Workspace,
    d: &mut StageDerivatives,
    stale: Option<&StageDerivatives>,
    lanes: Lanes,
) -> f64 {
    let (nx, k) = (p.nx(), p.horizon);
    let heading = p.model.heading_index();
    let mut obstacle = 0.0;
    for (bi, ball) in p.balls.iter().enumerate() {
        for t in 1..=k {
            let es = p.obstacles.frame(bi, t - 1);
            if es.is_empty() {
                continue;
            }
            let xa = &ws.xs[(t - 1) * nx..t * nx];
            let xb = &ws.xs[t * nx..(t + 1) * nx];
            let (ca, dca) = ball_centre(p, xa, ball);
            let (cb, dcb) = ball_centre(p, xb, ball);
            let near = p.obstacles.near(bi, t - 1, &ca, &cb, &mut ws.near);
            if stale.is_some() {
                let (mut ga, mut gb) = (Vector2::zeros(), Vector2::zeros());
                obstacle +=
                    segment_cost(&ca, &cb, near, &p.barrier, Some((&mut ga, &mut gb)), lanes);
                for (tt, g, dc) in [(t - 1, &ga, &dca), (t, &gb, &dcb)] {
                    add_centre_gradient(&mut d.gx[tt * nx..(tt + 1) * nx], g, dc, heading);
                }
                continue;
            }
            let (val, sd) = segment_hessian(&ca, &cb, near, &p.barrier, lanes);
            obstacle += val;
            // Jacobian of a ball centre in x: columns 0, 1 the identity, column h = dc.
            let blocks = [
                (t - 1, &sd.ga, &sd.haa, &dca, &ca, xa),
                (t, &sd.gb, &sd.hbb, &dcb, &cb, xb),
            ];
            for (tt, g, hm, dc, cpt, x) in blocks {
                add_centre_gradient(&mut d.gx[tt * nx..(tt + 1) * nx], g, dc, heading);
                let hx = &mut d.ohxx[tt * nx * nx..(tt + 1) * nx * nx];
                add_centre_block(hx, nx, hm, dc, dc, heading);
                if ball.offset != 0.0 {
                    add_offset_curvature(hx, nx, heading, x, cpt, g);
                }
            }
            let hc = &mut d.hcross[(t - 1) * nx * nx..t * nx * nx];
            add_centre_block(hc, nx, &sd.hab, &dca, &dcb, heading);
        }
    }
    obstacle
}

/// The belief clearance (`src/planner/clearance.rs`) over the rollout in `ws`, its gradient
/// into `d.gx` and its Hessian blocks into `d.hxx`: `J_cᵀ H J_c` with `H` the difference
/// Hessian in the ball centre and `J_c` the centre's Jacobian, plus, for an offset ball, the
/// centre's curvature in the heading `g · ∂²c/∂θ² = −g · (c − p)` (as the barrier's blocks);
/// the value is [`super::evaluate`]'s to the last bit.
fn clearance_terms(p: &Problem, ws: &mut Workspace, d: &mut StageDerivatives) -> f64 {
    let Some(cs) = p.clearance else {
        return 0.0;
    };
    let (nx, heading) = (p.nx(), p.model.heading_index());
    let mut total = 0.0;
    let xs = &ws.xs;
    clearance_states(p, xs, &mut ws.near, |t, ball, c, dc, s, near| {
        let mut g = Vector2::zeros();
        total += clearance(c, near.clone(), s, &cs, Some(&mut g));
        let h = clearance_hessian(c, near, s, &cs);
        add_centre_gradient(&mut d.gx[t * nx..(t + 1) * nx], &g, dc, heading);
        let hx = &mut d.hxx[t * nx * nx..(t + 1) * nx * nx];
        add_centre_block(hx, nx, &h, dc, dc, heading);
        if ball.offset != 0.0 {
            add_offset_curvature(hx, nx, heading, &xs[t * nx..(t + 1) * nx], c, &g);
        }
    });
    total
}

/// The information term `λ Σ_t tr(W(x_t) S_t)`, its gradient and Hessian blocks added into
/// `d` (the rollout in `ws`); the blocks from `info_hessians` when given.
fn info_terms(
    p: &Problem,
    ws: &Workspace,
    d: &mut StageDerivatives,
    info_hessians: Option<&[f64]>,
) -> f64 {
    let (nx, k) = (p.nx(), p.horizon);
    let mut info = 0.0;
    if p.info_weight > 0.0 {
        let lam = p.info_weight;
        for t in 1..=k {
            let x = &ws.xs[t * nx..(t + 1) * nx];
            let s = &p.moments[t - 1];
            d.gp.iter_mut().for_each(|v| *v = 0.0);
            info += lam * p.sensor.info_cost(x, s, Some(&mut d.gp));
            for i in 0..nx {
                d.gx[t * nx + i] += lam * d.gp[i];
            }
            let h = &mut d.hxx[t * nx * nx..(t + 1) * nx * nx];
            let hp = match info_hessians {
                Some(c) => &c[(t - 1) * nx * nx..t * nx * nx],
                None => {
                    d.hp.iter_mut().for_each(|v| *v = 0.0);
                    p.sensor.info_hessian(x, s, &mut d.hp);
                    &d.hp
                }
            };
            h.iter_mut().zip(hp).for_each(|(a, b)| *a += lam * b);
        }
    }
    info
}

/// The information term's Hessian blocks `∇²_x tr(W S_t)`, `t = 1..K` (each `n_x × n_x`,
/// without the weight `λ`), when the sensor says they do not depend on the state
/// ([`crate::model::Sensor::info_hessian_is_constant`]): what [`stage_derivatives_with`]
/// would evaluate at every iterate. `None` otherwise, or without the information term.
/// `reuse` lends its allocation.
pub(crate) fn info_hessians(p: &Problem, reuse: Option<Vec<f64>>) -> Option<Vec<f64>> {
    let nx = p.nx();
    if p.info_weight <= 0.0 || !p.sensor.info_hessian_is_constant(nx) {
        return None;
    }
    let mut out = reuse.unwrap_or_default();
    out.clear();
    out.resize(p.horizon * nx * nx, 0.0);
    for t in 1..=p.horizon {
        let h = &mut out[(t - 1) * nx * nx..t * nx * nx];
        p.sensor.info_hessian(p.x0, &p.moments[t - 1], h);
    }
    Some(out)
}

/// `∂c/∂x` at (`row`, `col`) for a ball centre `c(x) = p + Rot(θ)o`: the position rows the
/// identity, the heading column `dc = ∂c/∂θ`.
fn centre_jacobian(dc: &Vector2<f64>, heading: Option<usize>, row: usize, col: usize) -> f64 {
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
}

/// `hx += J_aᵀ H J_b` (`n_x × n_x`, row-major) for a Hessian `H` in two ball centres with
/// heading derivatives `dca`, `dcb` ([`centre_jacobian`]).
fn add_centre_block(
    hx: &mut [f64],
    nx: usize,
    h: &Matrix2<f64>,
    dca: &Vector2<f64>,
    dcb: &Vector2<f64>,
    heading: Option<usize>,
) {
    for i in 0..nx {
        for j in 0..nx {
            let mut s = 0.0;
            for a in 0..2 {
                for b in 0..2 {
                    s += centre_jacobian(dca, heading, a, i)
                        * h[(a, b)]
                        * centre_jacobian(dcb, heading, b, j);
                }
            }
            hx[i * nx + j] += s;
        }
    }
}

/// The curvature of an offset ball's centre in the heading, `g · ∂²c/∂θ² = −g · (c − p)`,
/// added to the heading's diagonal entry of `hx` (`g` the gradient in the centre `c` of the
/// state `x`); nothing without a heading.
fn add_offset_curvature(
    hx: &mut [f64],
    nx: usize,
    heading: Option<usize>,
    x: &[f64],
    c: &Vector2<f64>,
    g: &Vector2<f64>,
) {
    if let Some(h) = heading {
        hx[h * nx + h] += -(g[0] * (c[0] - x[0]) + g[1] * (c[1] - x[1]));
    }
}

/// `∂C/∂x += J_cᵀ g` for a ball centre `c(x) = p + Rot(θ)o`: the position rows take `g`,
/// the heading row (if the model has one) `g · ∂c/∂θ = g · dc`.
pub(crate) fn add_centre_gradient(
    gx: &mut [f64],
    g: &Vector2<f64>,
    dc: &Vector2<f64>,
    heading: Option<usize>,
) {
    gx[0] += g[0];
    gx[1] += g[1];
    if let Some(h) = heading {
        gx[h] += g.dot(dc);
    }
}
