//! Minimum-volume enclosing ellipse (SPEC §4): Khachiyan's algorithm in Moshtagh's form with
//! Kumar–Yıldırım initialisation and Todd–Yıldırım away steps (the WA-TY algorithm),
//! accelerated by vertex-exchange and support-Newton steps, run on the convex hull, then
//! rescaled so that every input point is enclosed exactly.

use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, Vector2, Vector3};

use super::hull::{convex_hull, orient};
use super::{inflate, Ellipse, GeometryError, Polygon};

/// Default optimality tolerance `ε` (the scenario's `mvee_tol`).
pub const DEFAULT_MVEE_TOL: f64 = 1e-5;

/// Iteration cap of [`mvee`]. With the exchange and Newton steps a few tens of iterations
/// suffice (measured worst case 52 over 160 000 random sets at `ε` from `1e-3` to `1e-10`),
/// so reaching the cap means the input is numerically degenerate.
pub const MVEE_MAX_ITERATIONS: usize = 100_000;

/// Dimension `n` of the space (planar obstacles).
const N: f64 = 2.0;

/// Lifted dimension `d = n + 1` of Khachiyan's formulation.
const D: f64 = N + 1.0;

/// A hull whose area is below this fraction of its squared diameter counts as collinear.
const FLAT_REL_TOL: f64 = 1e-12;

/// The result of [`mvee`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MveeResult {
    /// The enclosing ellipse; `max_i (x_i − c)ᵀP(x_i − c) = 1` up to rounding, never above 1.
    pub ellipse: Ellipse,
    /// WA-TY iterations run (towards, away and drop steps together).
    pub iterations: usize,
}

/// Minimum-volume enclosing ellipse of `points` (m), to optimality tolerance `tol`.
///
/// Works on the convex hull of the points (the MVEE depends only on it). With weights `u` on
/// the hull points, mean `μ(u) = Σ u_i x_i` and covariance `Σ(u) = Σ u_i (x_i − μ)(x_i − μ)ᵀ`,
/// Khachiyan's lifted quantities are `ω_i = 1 + (x_i − μ)ᵀ Σ⁻¹ (x_i − μ)`. Starting from the
/// Kumar–Yıldırım core set (extreme points along `+x` and along the normal of their
/// difference), each iteration considers Todd–Yıldırım's step — a Khachiyan step towards the
/// point `j` of largest `ω`, or an away (or drop) step from the supported point `k` of
/// smallest `ω`, whichever gap is larger — and, unless that is a drop step (always taken),
/// replaces it by the exchange step `k → j` or a Newton step on the support when one of these
/// increases `log det` more (see `best_step`). It stops when
///
/// ```text
/// ε₊ = max_i ω_i / d − 1 ≤ tol   and   ε₋ = 1 − min_{u_i > 0} ω_i / d ≤ tol,   d = 3.
/// ```
///
/// Then `c = μ`, `P = Σ⁻¹ / 2`, and `P` is divided by `max_i (x_i − c)ᵀP(x_i − c)` over *all*
/// input points, so the largest value is 1 and none exceeds it. Since `ε₊ ≤ tol`, the volume
/// of the result is within a factor of about `(1 + tol)^{3/2}` of the minimum (Todd & Yıldırım
/// 2007). Every non-drop step gains at least as much as Todd–Yıldırım's, so their iteration
/// bound still holds.
///
/// Note that `tol` bounds the optimality gap `ε₊`, not the weight change `‖Δu‖` that
/// Moshtagh's MATLAB code tests; `docs/geometry.md` compares the two.
///
/// # Errors
/// [`GeometryError::InvalidParameter`] if `tol` is not finite and positive;
/// [`GeometryError::NonFinite`] for a NaN/infinite coordinate; [`GeometryError::Degenerate`]
/// if the points do not contain 3 affinely independent ones (including nearly collinear sets,
/// hull area below `1e-12` of the squared diameter); [`GeometryError::MveeNotConverged`]
/// after [`MVEE_MAX_ITERATIONS`].
///
/// ```
/// use slap::geometry::mvee;
/// let r = mvee("box", &[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0], [1.0, 0.5]], 1e-7)?;
/// let axes = r.ellipse.axes();
/// // Rectangle a × b: semi-axes a/√2, b/√2.
/// assert!((axes.semi_major - 2.0 / 2f64.sqrt()).abs() < 1e-6);
/// assert!((axes.semi_minor - 1.0 / 2f64.sqrt()).abs() < 1e-6);
/// # Ok::<(), slap::geometry::GeometryError>(())
/// ```
pub fn mvee(name: &str, points: &[[f64; 2]], tol: f64) -> Result<MveeResult, GeometryError> {
    if !(tol.is_finite() && tol > 0.0) {
        return Err(GeometryError::InvalidParameter {
            obstacle: name.to_string(),
            parameter: "tol",
            value: tol,
            reason: "must be finite and positive",
        });
    }
    if let Some(index) = points
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(GeometryError::NonFinite {
            obstacle: name.to_string(),
            index,
        });
    }
    let degenerate = |got| GeometryError::Degenerate {
        obstacle: name.to_string(),
        needed: 3,
        got,
    };
    let hull = convex_hull(points);
    if hull.len() < 3 {
        return Err(degenerate(hull.len()));
    }
    if is_flat(&hull) {
        return Err(degenerate(2));
    }
    // Work relative to a hull point: the iteration is translation-equivariant and this keeps
    // the covariance accurate for obstacles far from the origin.
    let origin = Vector2::new(hull[0][0], hull[0][1]);
    let xs: Vec<Vector2<f64>> = hull
        .iter()
        .map(|p| Vector2::new(p[0], p[1]) - origin)
        .collect();

    let mut u = kumar_yildirim_init(&xs);
    let mut omega = vec![0.0; xs.len()];
    let mut iterations = 0;
    let (mu, sigma_inv) = loop {
        let Some((mu, sigma_inv)) = moments(&xs, &u) else {
            return Err(degenerate(2));
        };
        for (w, x) in omega.iter_mut().zip(&xs) {
            let e = x - mu;
            *w = 1.0 + e.dot(&(sigma_inv * e));
        }
        let (j, omega_max) = argmax(omega.iter().copied());
        let (k, omega_min) =
            argmax(
                omega
                    .iter()
                    .zip(&u)
                    .map(|(&w, &ui)| if ui > 0.0 { -w } else { f64::NEG_INFINITY }),
            );
        let omega_min = -omega_min;
        let eps_plus = omega_max / D - 1.0;
        let eps_minus = 1.0 - omega_min / D;
        if eps_plus <= tol && eps_minus <= tol {
            break (mu, sigma_inv);
        }
        if iterations == MVEE_MAX_ITERATIONS {
            return Err(GeometryError::MveeNotConverged {
                obstacle: name.to_string(),
                iterations,
                gap: eps_plus.max(eps_minus),
                tol,
            });
        }
        iterations += 1;
        let step = best_step(&xs, &u, mu, &sigma_inv, (j, omega_max), (k, omega_min));
        apply_step(&mut u, step);
    };

    let center = origin + mu;
    let p = sigma_inv / N;
    let ellipse = rescale_to_enclose(Ellipse::new(center, p), points);
    Ok(MveeResult {
        ellipse,
        iterations,
    })
}

/// MVEE of `polygon` inflated by `inflate_radius` (m) with `inflate_k` points per vertex
/// (SPEC §4): [`inflate`] then [`mvee`]. Returns the ellipse and the iteration count.
///
/// # Errors
/// Those of [`inflate`] and [`mvee`], naming the polygon.
///
/// ```
/// use slap::geometry::{obstacle_ellipse, Polygon, DEFAULT_INFLATE_K, DEFAULT_MVEE_TOL};
/// let sq = Polygon::new("box", vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])?;
/// let (e, _iterations) = obstacle_ellipse(&sq, 0.1, DEFAULT_INFLATE_K, DEFAULT_MVEE_TOL)?;
/// assert!(e.value(&nalgebra::Vector2::new(1.1, 0.5)) < 1.0);
/// # Ok::<(), slap::geometry::GeometryError>(())
/// ```
pub fn obstacle_ellipse(
    polygon: &Polygon,
    inflate_radius: f64,
    inflate_k: usize,
    tol: f64,
) -> Result<(Ellipse, usize), GeometryError> {
    let points = inflate(polygon, inflate_radius, inflate_k)?;
    let r = mvee(polygon.name(), &points, tol)?;
    Ok((r.ellipse, r.iterations))
}

/// One iteration's move on the weights `u`.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    /// Khachiyan towards step `u ← (1 − τ)u + τ e_j`.
    Towards { j: usize, tau: f64 },
    /// Todd–Yıldırım away step `u ← (1 + β)u − β e_k`; `drop` when `β` is clamped at
    /// `u_k / (1 − u_k)` and `u_k` becomes exactly 0.
    Away { k: usize, beta: f64, drop: bool },
    /// Vertex-exchange step `u ← u + δ(e_j − e_k)`; `drop` when `δ = u_k`.
    Exchange {
        j: usize,
        k: usize,
        delta: f64,
        drop: bool,
    },
    /// Newton step on the support: `u_a ← u_a + t Δ_a` for `(a, Δ_a)` in `delta`, then `u_d = 0`
    /// for `drop = Some(d)` (the step clamped where `u_d` reaches 0).
    Newton {
        delta: Vec<(usize, f64)>,
        t: f64,
        drop: Option<usize>,
    },
}

/// The step of largest exact gain in `log det M(u)` among the towards step to `j` (largest
/// `ω`), the away/drop step from `k` (smallest `ω` on the support) and the exchange step
/// from `k` to `j`, each with its exact line search.
///
/// With `ω_j`, `ω_k` and `ω_jk = q_jᵀM⁻¹q_k`, the gains are
///
/// ```text
/// towards:  (d − 1) ln(1 − τ) + ln(1 + τ(ω_j − 1)),   τ = (ω_j − d) / (d(ω_j − 1))
/// away:     (d − 1) ln(1 + β) + ln(1 − β(ω_k − 1)),   β = min((d − ω_k) / (d(ω_k − 1)), u_k / (1 − u_k))
/// exchange: ln(1 + δ(ω_j − ω_k) − δ² G),              δ = min((ω_j − ω_k) / (2G), u_k)
/// ```
///
/// where `G = ω_j ω_k − ω_jk²` is the Gram determinant of `q_j, q_k` in the `M⁻¹` metric.
/// For two nearby points `G` is a difference of nearly equal numbers, so it is evaluated
/// from `Δ = x_j − x_k` without cancellation:
/// `G = ΔᵀΣ⁻¹Δ + det(Σ⁻¹) (Δ × (x_k − μ))²` (both terms non-negative).
fn best_step(
    xs: &[Vector2<f64>],
    u: &[f64],
    mu: Vector2<f64>,
    sigma_inv: &Matrix2<f64>,
    (j, omega_j): (usize, f64),
    (k, omega_k): (usize, f64),
) -> Step {
    let tau = (omega_j - D) / (D * (omega_j - 1.0));
    let towards_gain = (D - 1.0) * (-tau).ln_1p() + (tau * (omega_j - 1.0)).ln_1p();

    let drop_beta = u[k] / (1.0 - u[k]);
    let beta_opt = (D - omega_k) / (D * (omega_k - 1.0));
    let (beta, drop) = if beta_opt < drop_beta {
        (beta_opt, false)
    } else {
        (drop_beta, true)
    };
    let away_gain = (D - 1.0) * beta.ln_1p() + (-beta * (omega_k - 1.0)).ln_1p();
    let away = Step::Away { k, beta, drop };

    // Todd–Yıldırım's choice: away when ε₋ > ε₊, i.e. ω_j + ω_k < 2d.
    let ty_away = omega_j + omega_k < 2.0 * D;
    if ty_away && drop {
        // A drop step may gain almost nothing (u_k tiny) but is always taken: the tiny
        // weight would otherwise block the away, exchange and Newton steps from k.
        return away;
    }
    let mut best = if ty_away {
        (away_gain, away)
    } else {
        (towards_gain, Step::Towards { j, tau })
    };

    if j != k {
        let delta_x = xs[j] - xs[k];
        let e_k = xs[k] - mu;
        let cross = delta_x.x * e_k.y - delta_x.y * e_k.x;
        let gram = delta_x.dot(&(sigma_inv * delta_x)) + sigma_inv.determinant() * cross * cross;
        let slope = omega_j - omega_k;
        if gram > 0.0 && slope > 0.0 {
            let delta_opt = slope / (2.0 * gram);
            let (delta, drop) = if delta_opt < u[k] {
                (delta_opt, false)
            } else {
                (u[k], true)
            };
            let exchange_gain = (delta * (slope - delta * gram)).ln_1p();
            if exchange_gain > best.0 {
                best = (exchange_gain, Step::Exchange { j, k, delta, drop });
            }
        }
    }
    if let Some((gain, step)) = newton_step(xs, u, mu, sigma_inv) {
        if gain > best.0 {
            best = (gain, step);
        }
    }
    best.1
}

/// Newton step for `max log det M(u)` restricted to the support `S = {a : u_a > 0}` and
/// `Σ u_a = 1`, with its exact gain, or `None` if it does not increase `log det M`.
///
/// Towards, away and exchange steps are first-order: when the optimum's weight has to move
/// between two nearby points, the direction `e_a − e_b` has curvature `∝ |x_a − x_b|²` and is
/// strongly coupled to the others, and they zig-zag for thousands of iterations. The Newton
/// step solves the KKT system of the quadratic model on `S`,
///
/// ```text
/// [ W∘W  1 ] [Δ]   [diag W]
/// [ 1ᵀ   0 ] [λ] = [  0   ],   W_ab = ω_ab = 1 + (x_a − μ)ᵀ Σ⁻¹ (x_b − μ)   (a, b ∈ S),
/// ```
///
/// (gradient `ω_aa`, Hessian `−ω_ab²`) in the null space of `1ᵀ`, with a pseudo-inverse —
/// `W∘W` has rank at most 6, so it is singular for larger supports, where the optimal weights
/// are not unique — and takes `t = 1`, or the
/// largest `t` keeping `u ≥ 0` (a drop step). If that does not increase `log det M`, `t` is
/// halved a few times. The gain is `ln det(I + M̃⁻¹ ΔM̃)` in coordinates centred at `μ`,
/// expanded as `ln(1 + c₁ + c₂ + c₃)` (the characteristic coefficients of the 3 × 3 matrix) so
/// that it keeps its relative accuracy near the optimum.
fn newton_step(
    xs: &[Vector2<f64>],
    u: &[f64],
    mu: Vector2<f64>,
    sigma_inv: &Matrix2<f64>,
) -> Option<(f64, Step)> {
    let support: Vec<usize> = (0..u.len()).filter(|&a| u[a] > 0.0).collect();
    let s = support.len();
    let es: Vec<Vector2<f64>> = support.iter().map(|&a| xs[a] - mu).collect();
    if s < 2 {
        return None;
    }
    // Null-space form: Δ = Z y with Z = [I; −1ᵀ] ((s − 1) free weights, the last one takes up
    // the difference), so Σ Δ = 0 holds by construction and the step evaluated below is the
    // step applied. Reduced Hessian H = Zᵀ(W∘W)Z (positive semidefinite), gradient Zᵀ diag W.
    let w = DMatrix::from_fn(s, s, |a, b| 1.0 + es[a].dot(&(sigma_inv * es[b])));
    let last = s - 1;
    let a2 = |a: usize, b: usize| w[(a, b)] * w[(a, b)];
    let hessian = DMatrix::from_fn(last, last, |a, b| {
        a2(a, b) - a2(a, last) - a2(last, b) + a2(last, last)
    });
    let grad = DVector::from_fn(last, |a, _| w[(a, a)] - w[(last, last)]);
    // Pseudo-inverse: directions of (near) zero curvature, where the optimal weights are not
    // unique, get no Newton step. Along such a direction with a non-zero slope `log det M` is
    // (nearly) linear — typically six support points nearly on one conic, one of which must
    // lose its weight — so the ray along it up to a drop is a second candidate.
    let eig = hessian.symmetric_eigen();
    let cutoff = 1e-10 * eig.eigenvalues.amax();
    let mut newton = DVector::zeros(last);
    let mut best: Option<(f64, Step)> = None;
    for (i, &lambda) in eig.eigenvalues.iter().enumerate() {
        let v = eig.eigenvectors.column(i);
        let slope = v.dot(&grad);
        if lambda > cutoff {
            newton += v * (slope / lambda);
        } else if slope != 0.0 {
            let ray = v * slope.signum();
            best = better(
                best,
                line_step(&es, u, &support, sigma_inv, &ray, f64::INFINITY),
            );
        }
    }
    better(best, line_step(&es, u, &support, sigma_inv, &newton, 1.0))
}

/// The candidate of larger gain.
fn better(a: Option<(f64, Step)>, b: Option<(f64, Step)>) -> Option<(f64, Step)> {
    match (a, b) {
        (Some(a), Some(b)) => Some(if b.0 > a.0 { b } else { a }),
        (a, b) => a.or(b),
    }
}

/// The step `u_S ← u_S + t Z y` on the support `S` (`es` = `x_a − μ` for `a ∈ S`), with `t` the
/// smaller of `t_cap` and the largest `t` keeping `u ≥ 0` (then a drop step), halved up to 8
/// times until `log det M` increases, and its exact gain; `None` if it never does.
fn line_step(
    es: &[Vector2<f64>],
    u: &[f64],
    support: &[usize],
    sigma_inv: &Matrix2<f64>,
    y: &DVector<f64>,
    t_cap: f64,
) -> Option<(f64, Step)> {
    let last = support.len() - 1;
    let mut delta: Vec<(usize, f64)> = support[..last]
        .iter()
        .zip(y.iter())
        .map(|(&a, &d)| (a, d))
        .collect();
    delta.push((support[last], -y.sum()));
    if delta.iter().any(|(_, d)| !d.is_finite()) {
        return None;
    }
    // Largest step keeping u ≥ 0, and the weight that reaches 0 there.
    let (t_max, blocking) = delta
        .iter()
        .filter(|(_, d)| *d < 0.0)
        .map(|&(a, d)| (u[a] / -d, a))
        .fold((f64::INFINITY, None), |best, (t, a)| {
            if t < best.0 {
                (t, Some(a))
            } else {
                best
            }
        });
    let (mut t, mut drop) = if t_max <= t_cap {
        (t_max, blocking)
    } else {
        (t_cap, None)
    };
    if !t.is_finite() {
        return None;
    }
    for _ in 0..8 {
        // B = Σ_a tΔ_a diag(Σ⁻¹, 1) q̃_a q̃_aᵀ,  q̃_a = (x_a − μ, 1).
        let mut b = Matrix3::zeros();
        for (e, &(_, d)) in es.iter().zip(&delta) {
            let q = Vector3::new(e.x, e.y, 1.0);
            let se = sigma_inv * e;
            let left = Vector3::new(se.x, se.y, 1.0);
            b += left * q.transpose() * (t * d);
        }
        let c1 = b.trace();
        let c2 = 0.5 * (c1 * c1 - (b * b).trace());
        let c3 = b.determinant();
        let x = c1 + c2 + c3;
        if x > 0.0 && x.is_finite() {
            return Some((x.ln_1p(), Step::Newton { delta, t, drop }));
        }
        t *= 0.5;
        drop = None;
    }
    None
}

/// Applies `step` to the weights; drop steps set the dropped weight to exactly 0.
fn apply_step(u: &mut [f64], step: Step) {
    match step {
        Step::Towards { j, tau } => {
            u.iter_mut().for_each(|ui| *ui *= 1.0 - tau);
            u[j] += tau;
        }
        Step::Away { k, beta, drop } => {
            u.iter_mut().for_each(|ui| *ui *= 1.0 + beta);
            if drop {
                u[k] = 0.0;
            } else {
                u[k] -= beta;
            }
        }
        Step::Exchange { j, k, delta, drop } => {
            u[j] += delta;
            if drop {
                u[k] = 0.0;
            } else {
                u[k] -= delta;
            }
        }
        Step::Newton { delta, t, drop } => {
            for (a, d) in delta {
                // Another weight reaching 0 at the same `t` may round just below it.
                u[a] = (u[a] + t * d).max(0.0);
            }
            if let Some(d) = drop {
                u[d] = 0.0;
            }
        }
    }
}

/// Is the (convex, counter-clockwise) hull nearly a segment?
fn is_flat(hull: &[[f64; 2]]) -> bool {
    let o = hull[0];
    let area2: f64 = (1..hull.len() - 1)
        .map(|i| orient(o, hull[i], hull[i + 1]))
        .sum();
    let diam2 = hull
        .iter()
        .flat_map(|a| {
            hull.iter()
                .map(move |b| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2))
        })
        .fold(0.0, f64::max);
    area2 <= 2.0 * FLAT_REL_TOL * diam2
}

/// Kumar–Yıldırım initial weights: uniform on the extreme points along `b₁ = +x` and along
/// `b₂ ⊥ (x_α − x_β)`, the extremes found along `b₁`.
fn kumar_yildirim_init(xs: &[Vector2<f64>]) -> Vec<f64> {
    let extremes = |b: Vector2<f64>| {
        (
            argmax(xs.iter().map(|x| b.dot(x))).0,
            argmax(xs.iter().map(|x| -b.dot(x))).0,
        )
    };
    let (a, b) = extremes(Vector2::x());
    let d = xs[a] - xs[b];
    let (c, e) = extremes(Vector2::new(-d.y, d.x));
    let mut core = vec![a, b, c, e];
    core.sort_unstable();
    core.dedup();
    let mut u = vec![0.0; xs.len()];
    for &i in &core {
        u[i] = 1.0 / core.len() as f64;
    }
    u
}

/// `μ(u)` and `Σ(u)⁻¹`, or `None` if `Σ(u)` is not positive definite.
fn moments(xs: &[Vector2<f64>], u: &[f64]) -> Option<(Vector2<f64>, Matrix2<f64>)> {
    let mu: Vector2<f64> = xs.iter().zip(u).map(|(x, &ui)| x * ui).sum();
    let sigma: Matrix2<f64> = xs
        .iter()
        .zip(u)
        .filter(|(_, &ui)| ui > 0.0)
        .map(|(x, &ui)| {
            let e = x - mu;
            e * e.transpose() * ui
        })
        .sum();
    let det = sigma.determinant();
    if !(det.is_finite() && det > 0.0 && sigma[(0, 0)] > 0.0) {
        return None;
    }
    sigma.try_inverse().map(|inv| (mu, inv))
}

/// Index and value of the largest item (first on ties; `(0, −∞)` if empty).
fn argmax(it: impl Iterator<Item = f64>) -> (usize, f64) {
    it.enumerate().fold((0, f64::NEG_INFINITY), |best, (i, v)| {
        if v > best.1 {
            (i, v)
        } else {
            best
        }
    })
}

/// Scales `P` so that the largest `(x − c)ᵀP(x − c)` over `points` is 1 and none exceeds 1
/// after rounding.
fn rescale_to_enclose(e: Ellipse, points: &[[f64; 2]]) -> Ellipse {
    let max_value = |e: &Ellipse| {
        points
            .iter()
            .map(|p| e.value(&Vector2::new(p[0], p[1])))
            .fold(0.0, f64::max)
    };
    let mut out = Ellipse {
        center: e.center,
        p: e.p / max_value(&e),
    };
    // The division and the evaluation round; shrink P by a margin that doubles from two ulps
    // until nothing exceeds 1 (one pass in practice, at most ~52 in any case).
    let mut margin = 2.0 * f64::EPSILON;
    while max_value(&out) > 1.0 {
        out.p *= 1.0 - margin;
        margin *= 2.0;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn max_value(e: &Ellipse, points: &[[f64; 2]]) -> f64 {
        points
            .iter()
            .map(|p| e.value(&Vector2::new(p[0], p[1])))
            .fold(0.0, f64::max)
    }

    /// The proptest regression of `mvee_encloses_every_point_and_touches_one` (see below).
    const CLOSE_PAIR: [[f64; 2]; 5] = [
        [8.26689615537623, -6.607194648177962],
        [-8.71185148637123, 0.2595729814135515],
        [8.025347129379021, 9.745999046316173],
        [-8.679996180430779, 0.49211308768814527],
        [-5.0148061790622815, -7.685860323070675],
    ];

    /// The proptest regression of `mvee_encloses_every_point_and_touches_one`: hull points
    /// (−8.712, 0.260) and (−8.680, 0.492) lie 0.23 m apart. Kumar–Yıldırım puts weight on
    /// the first (the −x extreme), the optimum on the second. Towards and away steps alone
    /// shifted the 0.29 of weight between them ~2·10⁻⁴ per iteration (3414 iterations); the
    /// exchange step moves it in one drop step.
    #[test]
    fn two_close_hull_points_converge_fast() {
        let pts = CLOSE_PAIR;
        for tol in [1e-3, 1e-5, 1e-8, 1e-12] {
            let r = mvee("close", &pts, tol).unwrap();
            assert!(r.iterations < 200, "tol {tol}: {} iterations", r.iterations);
            let m = max_value(&r.ellipse, &pts);
            assert!((1.0 - 1e-9..=1.0).contains(&m), "tol {tol}: max value {m}");
        }
        // The optimal ellipse passes through (−8.680, 0.492) and the other three far points;
        // (−8.712, 0.260) is strictly inside.
        let e = mvee("close", &pts, 1e-12).unwrap().ellipse;
        let inside = e.value(&Vector2::new(pts[1][0], pts[1][1]));
        assert!(inside < 1.0 - 1e-4, "{inside}");
        for p in [pts[0], pts[2], pts[3], pts[4]] {
            let v = e.value(&Vector2::new(p[0], p[1]));
            assert!((v - 1.0).abs() < 1e-9, "{p:?}: {v}");
        }
    }

    /// The exchange step's Gram determinant `ω_jω_k − ω_jk²`, evaluated without cancellation,
    /// agrees with the direct formula where that one is accurate.
    #[test]
    fn exchange_gram_matches_direct_formula() {
        let xs = [
            Vector2::new(0.0, 0.0),
            Vector2::new(3.0, 0.5),
            Vector2::new(1.0, 2.0),
            Vector2::new(-1.0, 1.0),
        ];
        let u = [0.1, 0.4, 0.3, 0.2];
        let (mu, s) = moments(&xs, &u).unwrap();
        for (j, k) in [(0, 1), (1, 2), (3, 0), (2, 3)] {
            let (ej, ek) = (xs[j] - mu, xs[k] - mu);
            let (wj, wk, wjk) = (
                1.0 + ej.dot(&(s * ej)),
                1.0 + ek.dot(&(s * ek)),
                1.0 + ej.dot(&(s * ek)),
            );
            let d = xs[j] - xs[k];
            let cross = d.x * ek.y - d.y * ek.x;
            let gram = d.dot(&(s * d)) + s.determinant() * cross * cross;
            assert!((gram - (wj * wk - wjk * wjk)).abs() < 1e-12, "{j} {k}");
        }
    }

    /// On [`CLOSE_PAIR`] (which needs a drop), every step taken increases `log det M(u)`,
    /// keeps the weights on the simplex, and a drop step zeroes the weight exactly.
    #[test]
    fn steps_increase_log_det_and_stay_on_the_simplex() {
        let xs: Vec<Vector2<f64>> = CLOSE_PAIR
            .iter()
            .map(|p| Vector2::new(p[0], p[1]))
            .collect();
        // Lifted log det M(u) = log det Σ(u) (the 1 × 1 Schur complement is 1).
        let log_det = |u: &[f64]| moments(&xs, u).unwrap().1.determinant().recip().ln();
        let mut u = kumar_yildirim_init(&xs);
        let mut drops = 0;
        for _ in 0..50 {
            let (mu, s) = moments(&xs, &u).unwrap();
            let omega: Vec<f64> = xs
                .iter()
                .map(|x| 1.0 + (x - mu).dot(&(s * (x - mu))))
                .collect();
            let (j, wj) = argmax(omega.iter().copied());
            let (k, wk) =
                argmax(
                    omega
                        .iter()
                        .zip(&u)
                        .map(|(&w, &ui)| if ui > 0.0 { -w } else { f64::NEG_INFINITY }),
                );
            if wj / D - 1.0 < 1e-13 && 1.0 - (-wk) / D < 1e-13 {
                break;
            }
            let step = best_step(&xs, &u, mu, &s, (j, wj), (k, -wk));
            let before = log_det(&u);
            let dropped = match &step {
                Step::Away { k, drop: true, .. } | Step::Exchange { k, drop: true, .. } => Some(*k),
                Step::Newton { drop, .. } => *drop,
                _ => None,
            };
            apply_step(&mut u, step.clone());
            assert!(log_det(&u) >= before - 1e-14, "{step:?}");
            assert!(u.iter().all(|&ui| ui >= 0.0), "{u:?}");
            assert!((u.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{u:?}");
            if let Some(d) = dropped {
                drops += 1;
                assert_eq!(u[d], 0.0);
            }
        }
        assert!(drops > 0);
    }
}
