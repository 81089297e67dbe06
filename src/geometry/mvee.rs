//! Minimum-volume enclosing ellipse (SPEC §4): Khachiyan's algorithm in Moshtagh's form with
//! Kumar–Yıldırım initialisation and Todd–Yıldırım away steps (the WA-TY algorithm), run on
//! the convex hull, then rescaled so that every input point is enclosed exactly.

use nalgebra::{Matrix2, Vector2};

use super::hull::{convex_hull, orient};
use super::{inflate, Ellipse, GeometryError, Polygon};

/// Default optimality tolerance `ε` (the scenario's `mvee_tol`).
pub const DEFAULT_MVEE_TOL: f64 = 1e-5;

/// Iteration cap of [`mvee`]. WA-TY converges linearly near the optimum; a few hundred
/// iterations suffice at `ε = 1e-5` for the obstacles of this project, so reaching the cap
/// means the input is numerically degenerate.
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
/// difference), each iteration takes a Khachiyan step towards the point of largest `ω`, or a
/// Todd–Yıldırım away (or drop) step from the supported point of smallest `ω`, whichever gap
/// is larger, and stops when
///
/// ```text
/// ε₊ = max_i ω_i / d − 1 ≤ tol   and   ε₋ = 1 − min_{u_i > 0} ω_i / d ≤ tol,   d = 3.
/// ```
///
/// Then `c = μ`, `P = Σ⁻¹ / 2`, and `P` is divided by `max_i (x_i − c)ᵀP(x_i − c)` over *all*
/// input points, so the largest value is 1 and none exceeds it. Since `ε₊ ≤ tol`, the volume
/// of the result is within a factor of about `(1 + tol)^{3/2}` of the minimum (Todd & Yıldırım
/// 2007).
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
        if eps_plus > eps_minus {
            // Khachiyan (towards) step: exact line search towards e_j.
            let tau = (omega_max - D) / (D * (omega_max - 1.0));
            u.iter_mut().for_each(|ui| *ui *= 1.0 - tau);
            u[j] += tau;
        } else {
            // Todd–Yıldırım away step from e_k, clipped to a drop step at u_k = 0.
            let drop = u[k] / (1.0 - u[k]);
            let beta = (D - omega_min) / (D * (omega_min - 1.0));
            if beta < drop {
                u.iter_mut().for_each(|ui| *ui *= 1.0 + beta);
                u[k] -= beta;
            } else {
                u.iter_mut().for_each(|ui| *ui *= 1.0 + drop);
                u[k] = 0.0;
            }
        }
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
