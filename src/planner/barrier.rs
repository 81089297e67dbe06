//! The obstacle barrier function (the paper's OBF) and its line integral (SPEC §3).
//!
//! ```text
//! Φ(x) = M Σ_i [ exp(−r_i(x)^q) + w_axis Σ_{k=0}^{m} ( ‖x − a_ik‖⁻² + ‖x − b_ik‖⁻² ) ]
//! r_i(x) = (x − c_i)ᵀ P_i (x − c_i)
//! a_ik = (k/m) ζ¹_i + (1 − k/m) ζ²_i,   b_ik = (k/m) ξ¹_i + (1 − k/m) ξ²_i
//! cost_obst(x_a, x_b) = (ℓ/n_s) Σ_{s=1}^{n_s} Φ(x_a + ((s − ½)/n_s)(x_b − x_a)),
//! ℓ = sqrt(‖x_b − x_a‖² + ε²)
//! ```
//!
//! The exponential term fills the ellipse; the inverse-square "infinity points" on the major
//! and minor axes make crossing the ellipse's core expensive. The barrier is soft: a path can
//! still cross an ellipse between axis points at finite cost, so plans are checked against the
//! ellipses afterwards (see [`crate::planner`]).

use super::index::EXP_CUT;
use crate::geometry::Ellipse;
use nalgebra::{Matrix2, Vector2};
use wide::f64x2;

mod pairs;

/// Barrier constants (SPEC §3). Units: `M` in cost units per metre of path, the rest are
/// dimensionless except `eps` (m).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BarrierSettings {
    /// Overall weight `M`.
    pub weight: f64,
    /// Exponent `q` of the filled-ellipse term `exp(−r^q)` (≥ 1).
    pub q: f64,
    /// Number of axis segments `m`: `m + 1` points on each axis.
    pub axis_points: usize,
    /// Midpoint-rule samples `n_s` per segment.
    pub line_samples: usize,
    /// Regulariser `ε` of the segment length (m), keeps the cost smooth at zero length:
    /// `ℓ = sqrt(‖x_b − x_a‖² + ε²)`. The default, 0.01 m, is the scale below which the
    /// Newton model of a near-zero segment (a robot at rest, the zero tail of a shifted warm
    /// start) stays valid; at 1e-6 m its curvature reached ~1/ε and the replans of the
    /// dynamic scenarios took up to 100 iterations (`docs/barrier.md`, "The segment length").
    pub eps: f64,
    /// Weight of the inverse-square axis term, inside `M`.
    pub axis_weight: f64,
    /// Reach `R` of the axis term (m): `None` (the default) is the paper's `‖x − a‖⁻²`,
    /// felt at any distance; with `Some(R)` each axis point's term is windowed to
    /// `(1 − ‖x − a‖²/R²)³₊ / ‖x − a‖²` (twice continuously differentiable, exactly zero
    /// from `R` on), so a segment's barrier only involves the ellipses within reach and the
    /// planner's spatial index skips the rest (`docs/barrier.md`).
    pub reach: Option<f64>,
}

impl Default for BarrierSettings {
    fn default() -> Self {
        Self {
            weight: 1.0,
            q: 2.0,
            axis_points: 10,
            line_samples: 4,
            eps: 1e-2,
            axis_weight: 1.0,
            reach: None,
        }
    }
}

/// One ellipse prepared for the barrier: `c`, `P` and the `2(m + 1)` axis points.
#[derive(Debug, Clone, PartialEq)]
pub struct BarrierEllipse {
    /// The ellipse.
    pub ellipse: Ellipse,
    /// Axis points `a_ik` then `b_ik`, as the barrier evaluates them (`o + c_k e` of
    /// the axis lines). [`Self::new`] and [`Self::moved`] set them, with the lines and
    /// the radius the finite-reach barrier skips by; read them here, change them through those.
    axis_points: Vec<Vector2<f64>>,
    /// The two axes as lines with the points' offsets along them: the barrier's axis sums run
    /// in each line's frame (see [`axis_terms`]).
    lines: Vec<AxisLine>,
    /// `max_k ‖a_k − c‖` over the axis points: a point `x` with `‖x − c‖ ≥ axis_radius + R`
    /// is beyond the reach `R` of every axis point, so its windowed axis term is exactly zero.
    pub(crate) axis_radius: f64,
    /// The semi-major axis `1/√λ_min(P)`: the radius of the smallest circle about the centre
    /// that holds the ellipse (∞ for a degenerate `P`), for the collision check's culling.
    pub(crate) circumradius: f64,
}

impl BarrierEllipse {
    /// Prepares `e` with `m + 1` points on each axis.
    pub fn new(e: Ellipse, m: usize) -> Self {
        let ax = e.axes();
        let mut lines = Vec::with_capacity(2);
        for (p1, p2) in [(ax.zeta[0], ax.zeta[1]), (ax.xi[0], ax.xi[1])] {
            let pts: Vec<_> = (0..=m)
                .map(|k| {
                    let s = if m == 0 { 0.5 } else { k as f64 / m as f64 };
                    p1 * s + p2 * (1.0 - s)
                })
                .collect();
            lines.push(AxisLine::through(&pts));
        }
        Self::from_lines(e, lines)
    }

    fn from_lines(ellipse: Ellipse, lines: Vec<AxisLine>) -> Self {
        let axis_points: Vec<_> = lines.iter().flat_map(AxisLine::points).collect();
        Self {
            axis_radius: axis_radius(&ellipse.center, &axis_points),
            circumradius: circumradius(&ellipse),
            ellipse,
            axis_points,
            lines,
        }
    }

    /// An ellipse without axis points (the exponential term only), e.g. to move the ellipse
    /// alone with [`Self::moved`].
    pub fn bare(e: Ellipse) -> Self {
        Self {
            circumradius: circumradius(&e),
            ellipse: e,
            axis_points: vec![],
            lines: vec![],
            axis_radius: 0.0,
        }
    }

    /// The axis points `a_ik` then `b_ik` (m): `m + 1` on the major axis, then `m + 1` on
    /// the minor one.
    pub fn axis_points(&self) -> &[Vector2<f64>] {
        &self.axis_points
    }

    /// The same ellipse under the rigid motion `q ↦ to + Rot(α)(q − pivot)` (m, rad): the
    /// centre and every axis point move with it and `P' = Rot(α) P Rot(α)ᵀ` (SPEC §3,
    /// dynamic obstacles). The axes are carried along, not recomputed, so the points keep
    /// their order from frame to frame.
    pub fn moved(&self, pivot: [f64; 2], to: [f64; 2], alpha: f64) -> Self {
        let (s, c) = alpha.sin_cos();
        let pv = Vector2::new(pivot[0], pivot[1]);
        let tv = Vector2::new(to[0], to[1]);
        let rot = |d: &Vector2<f64>| Vector2::new(c * d[0] - s * d[1], s * d[0] + c * d[1]);
        let map = |q: &Vector2<f64>| tv + rot(&(q - pv));
        let lines = self
            .lines
            .iter()
            .map(|l| AxisLine {
                origin: map(&l.origin),
                dir: rot(&l.dir),
                offsets: l.offsets.clone(),
            })
            .collect();
        let mut out = Self::from_lines(self.ellipse.moved(map(&self.ellipse.center), alpha), lines);
        out.axis_radius = self.axis_radius;
        out
    }
}

/// One axis of a barrier ellipse as a line: the points `o + c_k e` (`e` a unit vector).
///
/// A point `x` has the line coordinates `t = (x − o)·e` along it and `d = (x − o)·n` across
/// it (`n = (−e_y, e_x)`), so `‖x − a_k‖² = (t − c_k)² + d²`: the axis sums need one
/// subtraction and one multiply–add per point for the distance, and the parts of the
/// gradient and Hessian that carry `d` factor out of the sums.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct AxisLine {
    origin: Vector2<f64>,
    dir: Vector2<f64>,
    offsets: Vec<f64>,
}

impl AxisLine {
    /// The line from the first of `points` towards the last, with every point's offset
    /// along it (the points are collinear: the barrier's axis points are).
    pub(crate) fn through(points: &[Vector2<f64>]) -> Self {
        let origin = points.first().copied().unwrap_or_else(Vector2::zeros);
        let span = points.last().map_or_else(Vector2::zeros, |p| p - origin);
        let len = span.norm();
        let dir = if len > 0.0 { span / len } else { Vector2::x() };
        let offsets = points.iter().map(|p| (p - origin).dot(&dir)).collect();
        Self {
            origin,
            dir,
            offsets,
        }
    }

    /// The points `o + c_k e`.
    fn points(&self) -> impl Iterator<Item = Vector2<f64>> + '_ {
        self.offsets.iter().map(|c| self.origin + self.dir * *c)
    }

    /// `(t, d)`: `x`'s coordinates along and across the line.
    #[inline]
    fn coords(&self, x: &Vector2<f64>) -> (f64, f64) {
        let (vx, vy) = (x[0] - self.origin[0], x[1] - self.origin[1]);
        let (ex, ey) = (self.dir[0], self.dir[1]);
        (vx * ex + vy * ey, vy * ex - vx * ey)
    }

    /// A gradient `(g_t, g_d)` in the line's frame, in the world frame.
    #[inline]
    fn grad_to_world(&self, gt: f64, gd: f64) -> [f64; 2] {
        let (ex, ey) = (self.dir[0], self.dir[1]);
        [gt * ex - gd * ey, gt * ey + gd * ex]
    }

    /// A symmetric Hessian `[[h_tt, h_td], [h_td, h_dd]]` in the line's frame, in the world
    /// frame (`R H Rᵀ`, `R = [e n]`): `[h_xx, h_yy, h_xy]`.
    #[inline]
    fn hessian_to_world(&self, htt: f64, hdd: f64, htd: f64) -> [f64; 3] {
        let (ex, ey) = (self.dir[0], self.dir[1]);
        let (exx, eyy, exy) = (ex * ex, ey * ey, ex * ey);
        [
            htt * exx + hdd * eyy - 2.0 * htd * exy,
            htt * eyy + hdd * exx + 2.0 * htd * exy,
            (htt - hdd) * exy + htd * (exx - eyy),
        ]
    }
}

/// `1/√λ_min(P)`, `λ_min = (p₁₁ + p₂₂ − √((p₁₁ − p₂₂)² + 4p₁₂²))/2`; ∞ unless `λ_min > 0`.
fn circumradius(e: &Ellipse) -> f64 {
    let p = &e.p;
    let lmin = 0.5 * (p[(0, 0)] + p[(1, 1)] - (p[(0, 0)] - p[(1, 1)]).hypot(2.0 * p[(0, 1)]));
    if lmin > 0.0 {
        1.0 / lmin.sqrt()
    } else {
        f64::INFINITY
    }
}

/// `max_k ‖a_k − c‖` (0 without points).
fn axis_radius(c: &Vector2<f64>, pts: &[Vector2<f64>]) -> f64 {
    pts.iter().map(|a| (a - c).norm()).fold(0.0, f64::max)
}

/// With a finite reach `R`: whether the barrier terms of `be` at `x` may be skipped, per
/// term. `.0`: the exponential term is below `e^{−R_e}` (`r^q > R_e`, [`EXP_CUT`], the
/// truncation the spatial index applies to the ellipses it skips); `.1`: every axis point is
/// at least `R` away (`‖x − c‖ ≥ axis_radius + R`), where the windowed term and its
/// derivatives are exactly zero. With the paper's unbounded reach nothing is skipped, so the
/// shipped scenarios' values stay bit-identical.
#[inline]
fn skips(be: &BarrierEllipse, d: &Vector2<f64>, rq: f64, s: &BarrierSettings) -> (bool, bool) {
    match s.reach {
        None => (false, false),
        Some(r) => {
            let far = be.axis_radius + r;
            (rq > EXP_CUT, d.norm_squared() >= far * far)
        }
    }
}

/// `exp(−y)` is exactly `+0` in `f64` for every `y` above this (the smallest subnormal is
/// `e^{−744.4}`), so the filled-ellipse term and its derivatives are skipped there without
/// changing a bit of the sums (adding `±0` to a nonzero sum).
const EXP_ZERO: f64 = 750.0;

/// `Φ(x)` and, optionally, `∇Φ(x)` added into `grad`, over `ellipses` (a slice, or the
/// ellipses a spatial index found near `x`). The planner's segments call it with a finite
/// reach; with the unbounded one they take the grouped form ([`pairs`]), which this
/// one-sample form is the bit-for-bit reference of (tested there).
pub(crate) fn phi<'e>(
    x: &Vector2<f64>,
    ellipses: impl IntoIterator<Item = &'e BarrierEllipse>,
    s: &BarrierSettings,
    grad: Option<&mut Vector2<f64>>,
) -> f64 {
    let want_grad = grad.is_some();
    let mut val = 0.0;
    let mut g = Vector2::zeros();
    for be in ellipses {
        let d = x - be.ellipse.center;
        let pd: Vector2<f64> = be.ellipse.p * d;
        let r = d.dot(&pd).max(0.0);
        // The same arithmetic as `phi_hessian`, so a value from either is the same to the
        // last bit (the Newton line search compares them).
        let rq = if s.q == 2.0 { r * r } else { r.powf(s.q) };
        let (skip_exp, skip_axis) = skips(be, &d, rq, s);
        if !skip_exp && rq < EXP_ZERO {
            let ex = (-rq).exp();
            val += ex;
            // d/dx exp(−r^q) = −exp(−r^q)·q·r^{q−1}·2Pd
            if want_grad && r > 0.0 {
                g -= pd * (2.0 * ex * s.q * rq / r);
            }
        }
        if skip_axis {
            continue;
        }
        // The value alone where no gradient is asked for (the line search's evaluations):
        // the same sums in the same order, so the same bits.
        if want_grad || s.reach.is_some() {
            let [v, gx, gy] = match s.reach {
                None => axis_terms(x, &be.lines, s.axis_weight),
                Some(r) => axis_terms_windowed(x, &be.lines, s.axis_weight, 1.0 / (r * r)),
            };
            val += v;
            g[0] += gx;
            g[1] += gy;
        } else {
            val += axis_value(x, &be.lines, s.axis_weight);
        }
    }
    if let Some(out) = grad {
        *out += g * s.weight;
    }
    val * s.weight
}

/// Lanes of the axis-point sums: independent partial sums, so the loop is bound by the
/// divider's throughput instead of the adders' latency, one [`f64x2`] register per sum (SSE2
/// on x86-64, NEON on aarch64, plain arrays elsewhere; the same IEEE operations, lane by
/// lane, as the scalar loop they replace, so the same bits).
const LANES: usize = 2;

/// `Σ_k term(c_k)` over a line's offsets, in [`LANES`] interleaved partial sums (point `k`
/// goes to lane `k mod LANES`), then the lanes in order. `term` sees two offsets at a time;
/// an odd last offset is evaluated in both lanes and taken from lane 0.
#[inline(always)]
fn lane_sums<const M: usize>(offsets: &[f64], term: impl Fn(f64x2) -> [f64x2; M]) -> [f64; M] {
    let mut acc = [f64x2::splat(0.0); M];
    let chunks = offsets.chunks_exact(LANES);
    let rest = chunks.remainder();
    for c in chunks {
        for (a, v) in acc.iter_mut().zip(term(f64x2::new([c[0], c[1]]))) {
            *a += v;
        }
    }
    let mut lanes = acc.map(|a| a.to_array());
    for c in rest {
        for (l, v) in lanes.iter_mut().zip(term(f64x2::splat(*c))) {
            l[0] += v.to_array()[0];
        }
    }
    lanes.map(|l| l[0] + l[1])
}

/// [`lane_sums`] one point at a time, for the windowed terms: there most points lie beyond
/// the reach and a branch per point skips them, which a pair of lanes cannot (measured on
/// `maps/depot.toml`: 2.72 → 2.76–2.85 ms per solve with pairs). The same lanes and order.
#[inline(always)]
fn scalar_lane_sums<const M: usize>(offsets: &[f64], term: impl Fn(f64) -> [f64; M]) -> [f64; M] {
    let mut acc = [[0.0; LANES]; M];
    let mut add = |l: usize, c: f64| {
        for (lanes, v) in acc.iter_mut().zip(term(c)) {
            lanes[l] += v;
        }
    };
    let chunks = offsets.chunks_exact(LANES);
    let rest = chunks.remainder();
    for c in chunks {
        for (l, a) in c.iter().enumerate() {
            add(l, *a);
        }
    }
    for (l, a) in rest.iter().enumerate() {
        add(l, *a);
    }
    acc.map(|lanes| lanes.iter().sum())
}

/// `Σ_k w ‖x − a_k‖⁻²` over the axis points of `lines` and its gradient
/// `−Σ_k 2w (x − a_k)/‖x − a_k‖⁴`: `[value, g_x, g_y]`.
///
/// In a line's frame `x − a_k = (u_k, d)`, `u_k = t − c_k`, `s_k = u_k² + d²`:
/// `value = w Σ 1/s_k`, `g_t = −2w Σ u_k/s_k²`, `g_d = −2w d Σ 1/s_k²` (one division per
/// point).
#[inline]
pub(crate) fn axis_terms(x: &Vector2<f64>, lines: &[AxisLine], w: f64) -> [f64; 3] {
    let mut out = [0.0; 3];
    for line in lines {
        let (t, d) = line.coords(x);
        let d2 = d * d;
        let (tv, d2v, one) = (f64x2::splat(t), f64x2::splat(d2), f64x2::splat(1.0));
        let [s0, s1, s2] = lane_sums(&line.offsets, |c| {
            let u = tv - c;
            let inv = one / (u * u + d2v);
            let i2 = inv * inv;
            [inv, u * i2, i2]
        });
        let [gx, gy] = line.grad_to_world(-2.0 * w * s1, -2.0 * w * d * s2);
        out[0] += w * s0;
        out[1] += gx;
        out[2] += gy;
    }
    out
}

/// The value of [`axis_terms`] alone, `Σ_k w ‖x − a_k‖⁻²`: the same sums in the same
/// lanes and order, so the same bits.
#[inline]
pub(crate) fn axis_value(x: &Vector2<f64>, lines: &[AxisLine], w: f64) -> f64 {
    let mut out = 0.0;
    for line in lines {
        let (t, d) = line.coords(x);
        let d2 = d * d;
        let (tv, d2v, one) = (f64x2::splat(t), f64x2::splat(d2), f64x2::splat(1.0));
        let [s0] = lane_sums(&line.offsets, |c| {
            let u = tv - c;
            [one / (u * u + d2v)]
        });
        out += w * s0;
    }
    out
}

/// [`axis_terms`] with the Hessian: `[value, g_x, g_y, H_xx, H_yy, H_xy]`, from
/// `∇² ‖v‖⁻² = −2 I/‖v‖⁴ + 8 v vᵀ/‖v‖⁶`; in a line's frame, with `u_k² = s_k − d²`,
///
/// ```text
/// H_tt = 8w Σ u_k²/s_k³ − 2w Σ 1/s_k² = 6w Σ 1/s_k² − 8w d² Σ 1/s_k³
/// H_dd = 8w d² Σ 1/s_k³ − 2w Σ 1/s_k²,   H_td = 8w d Σ u_k/s_k³
/// ```
///
/// Five sums in [`lane_sums`]'s two lanes, one register each (a scalar form with six sums
/// once spilled to the stack, 1.45× slower per segment). The value and gradient are the same
/// to the last bit as [`axis_terms`]'s.
#[inline]
pub(crate) fn axis_terms_hessian(x: &Vector2<f64>, lines: &[AxisLine], w: f64) -> [f64; 6] {
    let mut out = [0.0; 6];
    for line in lines {
        let (t, d) = line.coords(x);
        let d2 = d * d;
        let (tv, d2v, one) = (f64x2::splat(t), f64x2::splat(d2), f64x2::splat(1.0));
        let [s0, s2, s3, s1, s4] = lane_sums(&line.offsets, |c| {
            let u = tv - c;
            let i = one / (u * u + d2v);
            let i2 = i * i;
            let i3 = i2 * i;
            [i, i2, i3, u * i2, u * i3]
        });
        let (w2, w8) = (2.0 * w, 8.0 * w);
        let [gx, gy] = line.grad_to_world(-w2 * s1, -w2 * d * s2);
        let [hxx, hyy, hxy] = line.hessian_to_world(
            6.0 * w * s2 - w8 * d2 * s3,
            w8 * d2 * s3 - w2 * s2,
            w8 * d * s4,
        );
        for (o, v) in out.iter_mut().zip([w * s0, gx, gy, hxx, hyy, hxy]) {
            *o += v;
        }
    }
    out
}

/// The windowed axis term of a finite reach `R` (`inv_r2 = 1/R²`) and its gradient:
/// `w (1 − y)³₊ / s` with `s = ‖x − a‖²`, `y = s/R²`, and
/// `∇ = 2 g'(s) v`, `g'(s) = −w (1 − y)²₊ (1 + 2y) / s²` (`v = x − a`; in a line's frame
/// `v = (u_k, d)`, see [`axis_terms`]).
#[inline]
pub(crate) fn axis_terms_windowed(
    x: &Vector2<f64>,
    lines: &[AxisLine],
    w: f64,
    inv_r2: f64,
) -> [f64; 3] {
    let mut out = [0.0; 3];
    for line in lines {
        let (t, d) = line.coords(x);
        let d2 = d * d;
        let [v, g1, g1u] = scalar_lane_sums(&line.offsets, |c| {
            let u = t - c;
            let s = u * u + d2;
            let y = s * inv_r2;
            if y >= 1.0 {
                // Beyond the reach: the term and its gradient are exactly zero.
                return [0.0; 3];
            }
            let inv = 1.0 / s;
            let om = 1.0 - y;
            let g1 = -w * om * om * (1.0 + 2.0 * y) * inv * inv;
            [w * om * om * om * inv, g1, g1 * u]
        });
        let [gx, gy] = line.grad_to_world(2.0 * g1u, 2.0 * d * g1);
        out[0] += v;
        out[1] += gx;
        out[2] += gy;
    }
    out
}

/// [`axis_terms_windowed`] with the Hessian `4 g''(s) v vᵀ + 2 g'(s) I`,
/// `g''(s) = 2w (1 − y)₊ (1 + y + y²) / s³`: `[value, g_x, g_y, H_xx, H_yy, H_xy]`.
#[inline]
pub(crate) fn axis_terms_windowed_hessian(
    x: &Vector2<f64>,
    lines: &[AxisLine],
    w: f64,
    inv_r2: f64,
) -> [f64; 6] {
    let mut out = [0.0; 6];
    for line in lines {
        let (t, d) = line.coords(x);
        let d2 = d * d;
        let [v, g1, g1u, g2, g2u, g2uu] = scalar_lane_sums(&line.offsets, |c| {
            let u = t - c;
            let s = u * u + d2;
            let y = s * inv_r2;
            if y >= 1.0 {
                // Beyond the reach: the term and its derivatives are exactly zero.
                return [0.0; 6];
            }
            let inv = 1.0 / s;
            let om = 1.0 - y;
            let g1 = -w * om * om * (1.0 + 2.0 * y) * inv * inv;
            let g2 = 2.0 * w * om * (1.0 + y + y * y) * inv * inv * inv;
            let g2u = g2 * u;
            [w * om * om * om * inv, g1, g1 * u, g2, g2u, g2u * u]
        });
        let [gx, gy] = line.grad_to_world(2.0 * g1u, 2.0 * d * g1);
        let [hxx, hyy, hxy] = line.hessian_to_world(
            4.0 * g2uu + 2.0 * g1,
            4.0 * d2 * g2 + 2.0 * g1,
            4.0 * d * g2u,
        );
        for (o, val) in out.iter_mut().zip([v, gx, gy, hxx, hyy, hxy]) {
            *o += val;
        }
    }
    out
}

/// How many of a segment's midpoint samples the dense barrier evaluates at once, one per
/// SIMD lane ([`with_widest_lanes`] says which the CPU runs fastest).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Lanes {
    /// Two (SSE2 on x86-64, NEON on aarch64, two scalars elsewhere).
    Two,
    /// Four, in one AVX register of an x86-64 CPU with AVX2 (x86-64-v3); the value carries
    /// the proof that the CPU has it.
    #[cfg(target_arch = "x86_64")]
    Four(pairs::Y4),
}

/// Runs `f` compiled for the widest vector instructions the CPU has, detected at run time
/// (`pulp`: AVX2 on x86-64-v3, else the portable build), and gives it the sample group that
/// fits them. The dense barrier's groups only use IEEE lane-wise `+ − × ÷` (Rust does not
/// contract them into fused multiply–adds), so either instance computes the same bits; only
/// the speed differs. `f` should inline what it calls (the segment functions are
/// `#[inline(always)]`): code that stays out of line is the portable build's.
#[inline(always)]
pub(crate) fn with_widest_lanes<R>(f: impl FnOnce(Lanes) -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if let Some(v3) = pulp::x86::V3::try_new() {
        return v3.vectorize(
            #[inline(always)]
            move || f(Lanes::Four(pairs::Y4::zeros(v3))),
        );
    }
    f(Lanes::Two)
}

/// Segment cost `cost_obst(x_a, x_b)` by the midpoint rule; gradients in `x_a` and `x_b` are
/// added into `ga`, `gb` when given.
///
/// With the paper's unbounded reach the samples are evaluated `lanes` at a time
/// ([`pairs::segment_cost`], the same bits); a finite reach takes the one-sample form.
#[inline(always)]
pub(crate) fn segment_cost<'e, I>(
    xa: &Vector2<f64>,
    xb: &Vector2<f64>,
    ellipses: I,
    s: &BarrierSettings,
    grads: Option<(&mut Vector2<f64>, &mut Vector2<f64>)>,
    lanes: Lanes,
) -> f64
where
    I: IntoIterator<Item = &'e BarrierEllipse> + Clone,
{
    if ellipses.clone().into_iter().next().is_none() {
        return 0.0;
    }
    match (s.reach, lanes) {
        (None, Lanes::Two) => pairs::segment_cost(f64x2::ZERO, xa, xb, ellipses, s, grads),
        #[cfg(target_arch = "x86_64")]
        (None, Lanes::Four(z)) => pairs::segment_cost(z, xa, xb, ellipses, s, grads),
        (Some(_), _) => segment_cost_by_sample(xa, xb, ellipses, s, grads),
    }
}

/// A segment `x_a → x_b` as the midpoint rule samples it: `δ = x_b − x_a`,
/// `ℓ = sqrt(‖δ‖² + ε²)`, `n_s` samples at `τ_s = (s + ½)/n_s`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Segment {
    pub(crate) delta: Vector2<f64>,
    pub(crate) ell: f64,
    pub(crate) ns: usize,
}

impl Segment {
    #[inline(always)]
    pub(crate) fn new(xa: &Vector2<f64>, xb: &Vector2<f64>, s: &BarrierSettings) -> Self {
        let delta = xb - xa;
        Self {
            delta,
            ell: (delta.norm_squared() + s.eps * s.eps).sqrt(),
            ns: s.line_samples.max(1),
        }
    }

    /// `τ_s`.
    #[inline(always)]
    pub(crate) fn tau(&self, k: usize) -> f64 {
        (k as f64 + 0.5) / self.ns as f64
    }
}

/// The running sums of a segment's samples for its value and gradients, `Σ_s Φ(y_s)`,
/// `Σ_s (1 − τ_s) ∇Φ(y_s)` and `Σ_s τ_s ∇Φ(y_s)`: both forms of [`segment_cost`] add
/// their samples here in the same order.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct GradientSums {
    sum: f64,
    sa: Vector2<f64>,
    sb: Vector2<f64>,
}

impl GradientSums {
    /// One sample's value alone.
    #[inline(always)]
    pub(crate) fn add_value(&mut self, v: f64) {
        self.sum += v;
    }

    /// One sample's value and gradient.
    #[inline(always)]
    pub(crate) fn add(&mut self, tau: f64, v: f64, g: Vector2<f64>) {
        self.sum += v;
        self.sa += g * (1.0 - tau);
        self.sb += g * tau;
    }

    /// `cost_obst = (ℓ/n_s) Σ_s Φ(y_s)`, and with `grads` its gradients added in:
    /// `∂/∂x_a = (ℓ/n_s) Σ (1 − τ)∇Φ − (Δ/ℓ) Σ/n_s`, `∂/∂x_b = (ℓ/n_s) Σ τ∇Φ + (Δ/ℓ) Σ/n_s`.
    #[inline(always)]
    pub(crate) fn finish(
        self,
        seg: &Segment,
        grads: Option<(&mut Vector2<f64>, &mut Vector2<f64>)>,
    ) -> f64 {
        let w = seg.ell / seg.ns as f64;
        if let Some((ga, gb)) = grads {
            // ∂ℓ/∂x_b = Δ/ℓ = −∂ℓ/∂x_a
            let dl = seg.delta / seg.ell * (self.sum / seg.ns as f64);
            *ga += self.sa * w - dl;
            *gb += self.sb * w + dl;
        }
        w * self.sum
    }
}

/// [`segment_cost`] one sample at a time, through [`phi`].
fn segment_cost_by_sample<'e, I>(
    xa: &Vector2<f64>,
    xb: &Vector2<f64>,
    ellipses: I,
    s: &BarrierSettings,
    grads: Option<(&mut Vector2<f64>, &mut Vector2<f64>)>,
) -> f64
where
    I: IntoIterator<Item = &'e BarrierEllipse> + Clone,
{
    if ellipses.clone().into_iter().next().is_none() {
        return 0.0;
    }
    let seg = Segment::new(xa, xb, s);
    let mut sums = GradientSums::default();
    for k in 0..seg.ns {
        let tau = seg.tau(k);
        let y = xa + seg.delta * tau;
        if grads.is_some() {
            let mut gp = Vector2::zeros();
            let v = phi(&y, ellipses.clone(), s, Some(&mut gp));
            sums.add(tau, v, gp);
        } else {
            sums.add_value(phi(&y, ellipses.clone(), s, None));
        }
    }
    sums.finish(&seg, grads)
}

/// Rotation `Rot(θ)` and its derivative, for ball centres `p + Rot(θ)(offset, 0)`.
pub(crate) fn rot_and_derivative(theta: f64) -> (Matrix2<f64>, Matrix2<f64>) {
    let (s, c) = theta.sin_cos();
    (Matrix2::new(c, -s, s, c), Matrix2::new(-s, -c, c, -s))
}

/// `Φ(x)` with its gradient and Hessian added into `g`, `h` (same value as
/// [`phi`]); like [`phi`], the reference of the grouped form for the unbounded reach.
///
/// ```text
/// ∇² exp(−r^q) = φ''(r)·∇r∇rᵀ + φ'(r)·2P,  ∇r = 2P(x − c),
///   φ' = −q r^{q−1} e,  φ'' = e (q² r^{2q−2} − q(q−1) r^{q−2}),  e = exp(−r^q)
/// ∇² ‖v‖⁻² = −2 I/‖v‖⁴ + 8 v vᵀ/‖v‖⁶,  v = x − a
/// ```
pub(crate) fn phi_hessian<'e>(
    x: &Vector2<f64>,
    ellipses: impl IntoIterator<Item = &'e BarrierEllipse>,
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
        let (skip_exp, skip_axis) = skips(be, &d, rq, s);
        if !skip_exp && rq < EXP_ZERO {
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
        }
        if skip_axis {
            continue;
        }
        let [v, gx, gy, hxx, hyy, hxy] = match s.reach {
            None => axis_terms_hessian(x, &be.lines, s.axis_weight),
            Some(r) => axis_terms_windowed_hessian(x, &be.lines, s.axis_weight, 1.0 / (r * r)),
        };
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
/// Returns the value and `(g_a, g_b, H_aa, H_ab, H_bb)`. With the paper's unbounded reach the
/// samples are evaluated `lanes` at a time ([`pairs::segment_hessian`], the same bits).
#[inline(always)]
pub(crate) fn segment_hessian<'e, I>(
    xa: &Vector2<f64>,
    xb: &Vector2<f64>,
    ellipses: I,
    s: &BarrierSettings,
    lanes: Lanes,
) -> (f64, SegmentDerivatives)
where
    I: IntoIterator<Item = &'e BarrierEllipse> + Clone,
{
    if ellipses.clone().into_iter().next().is_none() {
        return (0.0, SegmentDerivatives::default());
    }
    match (s.reach, lanes) {
        (None, Lanes::Two) => pairs::segment_hessian(f64x2::ZERO, xa, xb, ellipses, s),
        #[cfg(target_arch = "x86_64")]
        (None, Lanes::Four(z)) => pairs::segment_hessian(z, xa, xb, ellipses, s),
        (Some(_), _) => segment_hessian_by_sample(xa, xb, ellipses, s),
    }
}

/// [`segment_hessian`] one sample at a time, through [`phi_hessian`].
fn segment_hessian_by_sample<'e, I>(
    xa: &Vector2<f64>,
    xb: &Vector2<f64>,
    ellipses: I,
    s: &BarrierSettings,
) -> (f64, SegmentDerivatives)
where
    I: IntoIterator<Item = &'e BarrierEllipse> + Clone,
{
    if ellipses.clone().into_iter().next().is_none() {
        return (0.0, SegmentDerivatives::default());
    }
    let seg = Segment::new(xa, xb, s);
    let mut sums = HessianSums::default();
    for k in 0..seg.ns {
        let tau = seg.tau(k);
        let mut g = Vector2::zeros();
        let mut h = Matrix2::zeros();
        let v = phi_hessian(&(xa + seg.delta * tau), ellipses.clone(), s, &mut g, &mut h);
        sums.add(tau, v, g, h);
    }
    sums.finish(&seg)
}

/// The running sums of a segment's samples for its value, gradients and Hessian blocks
/// ([`segment_hessian`]'s `Σ`, `∇Σ` and `∇²Σ`): both forms add their samples here in the
/// same order.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct HessianSums {
    sum: f64,
    ga: Vector2<f64>,
    gb: Vector2<f64>,
    haa: Matrix2<f64>,
    hab: Matrix2<f64>,
    hbb: Matrix2<f64>,
}

impl HessianSums {
    /// One sample's value, gradient and Hessian.
    #[inline(always)]
    pub(crate) fn add(&mut self, tau: f64, v: f64, g: Vector2<f64>, h: Matrix2<f64>) {
        self.sum += v;
        self.ga += g * (1.0 - tau);
        self.gb += g * tau;
        self.haa += h * ((1.0 - tau) * (1.0 - tau));
        self.hab += h * (tau * (1.0 - tau));
        self.hbb += h * (tau * tau);
    }

    /// The value and derivative blocks of [`segment_hessian`] from the sums.
    #[inline(always)]
    pub(crate) fn finish(self, seg: &Segment) -> (f64, SegmentDerivatives) {
        let Self {
            sum,
            ga,
            gb,
            haa,
            hab,
            hbb,
        } = self;
        let (ell, nsf) = (seg.ell, seg.ns as f64);
        let dir = seg.delta / ell;
        let m = (Matrix2::identity() - dir * dir.transpose()) / ell;
        let w = ell / nsf;
        let sn = sum / nsf;
        let out = SegmentDerivatives {
            ga: ga * w - dir * sn,
            gb: gb * w + dir * sn,
            haa: (haa * ell - dir * ga.transpose() - ga * dir.transpose() + m * sum) / nsf,
            hab: (hab * ell - dir * gb.transpose() + ga * dir.transpose() - m * sum) / nsf,
            hbb: (hbb * ell + dir * gb.transpose() + gb * dir.transpose() + m * sum) / nsf,
        };
        (w * sum, out)
    }
}

/// Gradient and Hessian blocks of one segment cost in its end points.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct SegmentDerivatives {
    /// `∂C/∂x_a`.
    pub(crate) ga: Vector2<f64>,
    /// `∂C/∂x_b`.
    pub(crate) gb: Vector2<f64>,
    /// `∂²C/∂x_a²`.
    pub(crate) haa: Matrix2<f64>,
    /// `∂²C/∂x_a ∂x_b` (rows: `x_a`).
    pub(crate) hab: Matrix2<f64>,
    /// `∂²C/∂x_b²`.
    pub(crate) hbb: Matrix2<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The widest group this CPU has, for the tests' calls outside [`with_widest_lanes`].
    fn widest() -> Lanes {
        with_widest_lanes(|l| l)
    }

    fn ellipses() -> Vec<BarrierEllipse> {
        let e1 = Ellipse::new(Vector2::new(1.3, 2.6), Matrix2::new(2.3, 0.97, 0.97, 2.5));
        let e2 = Ellipse::new(Vector2::new(2.0, 2.0), Matrix2::new(2.1, 0.85, 0.85, 2.3));
        vec![BarrierEllipse::new(e1, 10), BarrierEllipse::new(e2, 10)]
    }

    #[test]
    fn phi_gradient_matches_finite_differences_including_near_the_ellipse() {
        let es = ellipses();
        for (s, x) in [None, Some(1.5)]
            .into_iter()
            .map(|reach| BarrierSettings {
                reach,
                ..Default::default()
            })
            .flat_map(|s| {
                [
                    Vector2::new(0.3, 0.2),
                    Vector2::new(1.9, 1.2),
                    Vector2::new(1.33, 2.61),
                    Vector2::new(2.2, 2.6),
                ]
                .map(|x| (s, x))
            })
        {
            let mut g = Vector2::zeros();
            phi(&x, &es, &s, Some(&mut g));
            for k in 0..2 {
                let h = 1e-7;
                let mut xp = x;
                let mut xm = x;
                xp[k] += h;
                xm[k] -= h;
                let num = (phi(&xp, &es, &s, None) - phi(&xm, &es, &s, None)) / (2.0 * h);
                assert!(
                    (g[k] - num).abs() <= 1e-5 * num.abs().max(1.0),
                    "{x:?} {k}: {} vs {num}",
                    g[k]
                );
            }
        }
    }

    #[test]
    fn segment_gradient_matches_finite_differences() {
        let es = ellipses();
        for reach in [None, Some(1.2)] {
            let s = BarrierSettings {
                q: 1.5,
                reach,
                ..Default::default()
            };
            segment_gradient_check(&es, &s);
        }
    }

    fn segment_gradient_check(es: &[BarrierEllipse], s: &BarrierSettings) {
        let xa = Vector2::new(0.9, 1.5);
        let xb = Vector2::new(1.1, 1.75);
        let mut ga = Vector2::zeros();
        let mut gb = Vector2::zeros();
        segment_cost(&xa, &xb, es, s, Some((&mut ga, &mut gb)), Lanes::Two);
        let h = 1e-7;
        for k in 0..4 {
            let (mut ap, mut am, mut bp, mut bm) = (xa, xa, xb, xb);
            if k < 2 {
                ap[k] += h;
                am[k] -= h;
            } else {
                bp[k - 2] += h;
                bm[k - 2] -= h;
            }
            let num = (segment_cost(&ap, &bp, es, s, None, widest())
                - segment_cost(&am, &bm, es, s, None, widest()))
                / (2.0 * h);
            let ana = if k < 2 { ga[k] } else { gb[k - 2] };
            assert!(
                (ana - num).abs() <= 1e-6 * num.abs().max(1.0),
                "{k}: {ana} vs {num}"
            );
        }
    }

    #[test]
    fn axis_points_lie_on_the_axes() {
        let be = &ellipses()[0];
        let pts = be.axis_points();
        assert_eq!(pts.len(), 22);
        let ax = be.ellipse.axes();
        assert!((pts[0] - ax.zeta[1]).norm() < 1e-12);
        assert!((pts[10] - ax.zeta[0]).norm() < 1e-12);
        assert!((pts[16] - be.ellipse.center).norm() < 1e-12);
    }

    #[test]
    fn phi_hessian_matches_differences_of_the_gradient() {
        let es = ellipses();
        for (q, reach) in [1.0, 1.5, 2.0, 3.0]
            .into_iter()
            .flat_map(|q| [(q, None), (q, Some(1.1))])
        {
            let s = BarrierSettings {
                q,
                reach,
                ..Default::default()
            };
            for x in [
                Vector2::new(0.3, 0.2),
                Vector2::new(1.9, 1.2),
                Vector2::new(1.33, 2.61),
            ] {
                let (mut g, mut h) = (Vector2::zeros(), Matrix2::zeros());
                let val = phi_hessian(&x, &es, &s, &mut g, &mut h);
                let mut g0 = Vector2::zeros();
                assert!((val - phi(&x, &es, &s, Some(&mut g0))).abs() <= 1e-12 * val.abs());
                assert!((g - g0).norm() <= 1e-10 * g0.norm().max(1.0));
                for k in 0..2 {
                    let step = 1e-6;
                    let (mut gp, mut gm) = (Vector2::zeros(), Vector2::zeros());
                    let mut xp = x;
                    xp[k] += step;
                    phi(&xp, &es, &s, Some(&mut gp));
                    let mut xm = x;
                    xm[k] -= step;
                    phi(&xm, &es, &s, Some(&mut gm));
                    let col = (gp - gm) / (2.0 * step);
                    for r in 0..2 {
                        assert!(
                            (h[(r, k)] - col[r]).abs() <= 1e-5 * col[r].abs().max(1.0),
                            "q {q} x {x:?} ({r},{k}): {} vs {}",
                            h[(r, k)],
                            col[r]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn segment_hessian_matches_differences_of_the_gradient() {
        for reach in [None, Some(1.3)] {
            let s = BarrierSettings {
                q: 1.5,
                reach,
                ..Default::default()
            };
            segment_hessian_check(&ellipses(), &s);
        }
    }

    fn segment_hessian_check(es: &[BarrierEllipse], s: &BarrierSettings) {
        let xa = Vector2::new(0.9, 1.5);
        let xb = Vector2::new(1.1, 1.75);
        let (val, d) = segment_hessian(&xa, &xb, es, s, Lanes::Two);
        assert!((val - segment_cost(&xa, &xb, es, s, None, Lanes::Two)).abs() <= 1e-12 * val);
        let grad = |a: &Vector2<f64>, b: &Vector2<f64>| {
            let (mut ga, mut gb) = (Vector2::zeros(), Vector2::zeros());
            segment_cost(a, b, es, s, Some((&mut ga, &mut gb)), widest());
            [ga[0], ga[1], gb[0], gb[1]]
        };
        let g0 = grad(&xa, &xb);
        let ours = [d.ga[0], d.ga[1], d.gb[0], d.gb[1]];
        for i in 0..4 {
            assert!((ours[i] - g0[i]).abs() <= 1e-10 * g0[i].abs().max(1.0));
        }
        let full = |r: usize, c: usize| -> f64 {
            let blk = match (r < 2, c < 2) {
                (true, true) => d.haa,
                (true, false) => d.hab,
                (false, true) => d.hab.transpose(),
                (false, false) => d.hbb,
            };
            blk[(r % 2, c % 2)]
        };
        for c in 0..4 {
            let step = 1e-6;
            let (mut ap, mut am, mut bp, mut bm) = (xa, xa, xb, xb);
            if c < 2 {
                ap[c] += step;
                am[c] -= step;
            } else {
                bp[c - 2] += step;
                bm[c - 2] -= step;
            }
            let (gp, gm) = (grad(&ap, &bp), grad(&am, &bm));
            for r in 0..4 {
                let num = (gp[r] - gm[r]) / (2.0 * step);
                assert!(
                    (full(r, c) - num).abs() <= 1e-5 * num.abs().max(1.0),
                    "({r},{c}): {} vs {num}",
                    full(r, c)
                );
            }
        }
    }

    /// The axis sums over the points, term by term, as SPEC §3 writes them: the reference
    /// for the line-frame sums of [`axis_terms`] and its siblings.
    fn reference_axis_terms(
        x: &Vector2<f64>,
        pts: &[Vector2<f64>],
        w: f64,
        reach: Option<f64>,
    ) -> [f64; 6] {
        let mut out = [0.0; 6];
        for a in pts {
            let v = x - a;
            let s = v.norm_squared();
            // term g(s) and its derivatives g'(s), g''(s) in s = ‖v‖²
            let (g, g1, g2) = match reach {
                None => (w / s, -w / (s * s), 2.0 * w / (s * s * s)),
                Some(r) => {
                    let y = s / (r * r);
                    if y >= 1.0 {
                        continue;
                    }
                    let om = 1.0 - y;
                    (
                        w * om.powi(3) / s,
                        -w * om * om * (1.0 + 2.0 * y) / (s * s),
                        2.0 * w * om * (1.0 + y + y * y) / (s * s * s),
                    )
                }
            };
            // ∇ = 2g' v, ∇² = 4g'' v vᵀ + 2g' I
            let terms = [
                g,
                2.0 * g1 * v[0],
                2.0 * g1 * v[1],
                4.0 * g2 * v[0] * v[0] + 2.0 * g1,
                4.0 * g2 * v[1] * v[1] + 2.0 * g1,
                4.0 * g2 * v[0] * v[1],
            ];
            for (o, t) in out.iter_mut().zip(terms) {
                *o += t;
            }
        }
        out
    }

    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config {
            rng_seed: proptest::test_runner::RngSeed::Fixed(0xa715),
            cases: 256,
            ..Default::default()
        })]

        /// The line-frame sums equal the point-by-point sums (value, gradient, Hessian; with
        /// and without a reach) to rounding, for random ellipses, point counts and positions.
        #[test]
        fn the_line_frame_sums_equal_the_sums_over_the_points(
            cx in -5.0..5.0f64, cy in -5.0..5.0f64,
            a in 0.05..3.0f64, b in 0.05..3.0f64, angle in 0.0..std::f64::consts::PI,
            m in 0usize..24,
            (px, py) in (-8.0..8.0f64, -8.0..8.0f64),
            reach in proptest::option::of(0.3..6.0f64),
        ) {
            let (sn, cs) = angle.sin_cos();
            let rot = Matrix2::new(cs, -sn, sn, cs);
            let p = rot * Matrix2::new(1.0 / (a * a), 0.0, 0.0, 1.0 / (b * b)) * rot.transpose();
            let be = BarrierEllipse::new(Ellipse::new(Vector2::new(cx, cy), p), m);
            let x = Vector2::new(px, py);
            proptest::prop_assume!(be.axis_points().iter().all(|q| (x - q).norm() > 1e-3));
            let w = 0.7;
            let want = reference_axis_terms(&x, be.axis_points(), w, reach);
            let (got3, got6) = match reach {
                None => (axis_terms(&x, &be.lines, w), axis_terms_hessian(&x, &be.lines, w)),
                Some(r) => {
                    let ir = 1.0 / (r * r);
                    (axis_terms_windowed(&x, &be.lines, w, ir), axis_terms_windowed_hessian(&x, &be.lines, w, ir))
                }
            };
            // Rounding relative to the size of each block (value; gradient; Hessian).
            let scale = |r: std::ops::Range<usize>| want[r].iter().fold(1e-300f64, |m, v| m.max(v.abs()));
            let (sv, sg, sh) = (scale(0..1), scale(1..3), scale(3..6));
            for k in 0..6 {
                let sc = [sv, sg, sg, sh, sh, sh][k];
                proptest::prop_assert!((got6[k] - want[k]).abs() <= 1e-11 * sc, "hessian form {k}: {} vs {}", got6[k], want[k]);
                if k < 3 {
                    proptest::prop_assert!((got3[k] - want[k]).abs() <= 1e-11 * sc, "gradient form {k}: {} vs {}", got3[k], want[k]);
                    // The two forms give the same value and gradient to the last bit (the
                    // line search compares values of either).
                    proptest::prop_assert_eq!(got3[k].to_bits(), got6[k].to_bits());
                }
            }
            if reach.is_none() {
                // The value alone, as the line search asks for it: the same bits again, and
                // `Φ` with and without its gradient.
                proptest::prop_assert_eq!(axis_value(&x, &be.lines, w).to_bits(), got3[0].to_bits());
                let s = BarrierSettings::default();
                let mut g = Vector2::zeros();
                let with = phi(&x, [&be], &s, Some(&mut g));
                proptest::prop_assert_eq!(phi(&x, [&be], &s, None).to_bits(), with.to_bits());
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config {
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x1a4e),
            cases: 512,
            ..Default::default()
        })]

        /// The pair-lane sums are the scalar loop's sums (the same lanes, point `k` to lane
        /// `k mod 2`, the odd last point to lane 0) to the last bit, for every sum the dense
        /// axis terms take: a change of lanes or order would change the closed loop's runs.
        #[test]
        fn the_pair_lane_sums_are_the_scalar_sums_to_the_bit(
            offsets in proptest::collection::vec(-4.0..4.0f64, 0..24),
            t in -6.0..6.0f64,
            d in -3.0..3.0f64,
        ) {
            let d2 = d * d;
            proptest::prop_assume!(offsets.iter().all(|c| (t - c).abs() + d.abs() > 1e-6));
            let (tv, d2v, one) = (f64x2::splat(t), f64x2::splat(d2), f64x2::splat(1.0));
            let pairs = lane_sums(&offsets, |c| {
                let u = tv - c;
                let i = one / (u * u + d2v);
                let i2 = i * i;
                let i3 = i2 * i;
                [i, i2, i3, u * i2, u * i3]
            });
            let scalar = scalar_lane_sums(&offsets, |c| {
                let u = t - c;
                let i = 1.0 / (u * u + d2);
                let i2 = i * i;
                let i3 = i2 * i;
                [i, i2, i3, u * i2, u * i3]
            });
            for (p, q) in pairs.iter().zip(&scalar) {
                proptest::prop_assert_eq!(p.to_bits(), q.to_bits());
            }
        }
    }

    /// The windowed axis term is continuous with its first two derivatives at the reach
    /// (it and they vanish there) and tends to the paper's `1/d²` far inside it.
    #[test]
    fn the_window_vanishes_smoothly_at_the_reach() {
        let a = [AxisLine::through(&[Vector2::new(0.0, 0.0)])];
        let inv_r2 = 1.0 / 4.0;
        for d in [2.0, 2.5, 40.0] {
            let x = Vector2::new(d, 0.0);
            let v = axis_terms_windowed_hessian(&x, &a, 1.0, inv_r2);
            assert!(v.iter().all(|t| *t == 0.0), "{d}: {v:?}");
        }
        // Just inside: value ~ (1 − y)³, gradient ~ (1 − y)², Hessian ~ (1 − y).
        let v = axis_terms_windowed_hessian(&Vector2::new(2.0 - 1e-6, 0.0), &a, 1.0, inv_r2);
        assert!(
            v[0].abs() < 1e-18 && v[1].abs() < 1e-12 && v[3].abs() < 1e-5,
            "{v:?}"
        );
        let x = Vector2::new(1e-3, 0.0);
        let [w, ..] = axis_terms_windowed(&x, &a, 1.0, inv_r2);
        assert!((w * 1e-6 - 1.0).abs() < 1e-6, "{w}");
    }
}
