//! Covers of an inflated obstacle by several ellipses (the "tighter obstacle covers" of the
//! robustness issue): one MVEE per convex piece, pieces split until the cover claims little
//! free space.
//!
//! For a polygon `Q` and a body radius `ρ` the barrier must enclose `U = Q ⊕ D(ρ)`. A cover is
//! a set of convex pieces `C_1 … C_n` that tile `Q` and, for each, the MVEE `E_j` of the
//! inflation points of `C_j` (SPEC §4). Since `∪_j (C_j ⊕ D(ρ)) = Q ⊕ D(ρ)` and each `E_j`
//! encloses `C_j ⊕ D(ρ)` exactly, the union of the `E_j` encloses `U` exactly. Its quality
//! is measured by
//!
//! ```text
//! ratio  = area(∪_j E_j) / area(U)                         (over-approximation, ≥ 1)
//! excess = max_j max_{x ∈ ∂E_j} (dist(x, Q) − ρ)⁺           (how far it reaches into free space, m)
//! ```
//!
//! and [`cover`] starts from the one-ellipse cover of the whole polygon (the paper's), keeps
//! it when both bounds of [`CoverSettings`] hold, and otherwise decomposes `Q` into convex
//! pieces ([`convex_pieces`]) and splits the worst piece in two across its long axis until
//! they hold for every radius asked for, or the ellipse budget is spent (then the cover says
//! so). `docs/geometry.md` has the derivation, the measured bounds and their cost.

use nalgebra::Vector2;

use super::decompose::{convex_pieces, without_collinear};
use super::{inflate, mvee, Ellipse, GeometryError, Polygon};

/// Default bound on `area(∪E) / area(Q ⊕ D(ρ))`.
pub const DEFAULT_COVER_RATIO: f64 = 1.5;

/// Default bound (m) on how far a cover ellipse may reach beyond the inflated polygon.
pub const DEFAULT_COVER_EXCESS: f64 = 0.3;

/// Default largest number of ellipses in one obstacle's cover.
pub const DEFAULT_COVER_MAX_ELLIPSES: usize = 64;

/// Nodes and weights of the 6-point Gauss–Legendre rule on `[−1, 1]`.
const GAUSS_LEGENDRE_6: [(f64, f64); 6] = [
    (-0.932_469_514_203_152, 0.171_324_492_379_170_3),
    (-0.661_209_386_466_264_5, 0.360_761_573_048_138_6),
    (-0.238_619_186_083_197, 0.467_913_934_572_691),
    (0.238_619_186_083_197, 0.467_913_934_572_691),
    (0.661_209_386_466_264_5, 0.360_761_573_048_138_6),
    (0.932_469_514_203_152, 0.171_324_492_379_170_3),
];

/// Boundary points per ellipse at which the excess is measured.
const BOUNDARY_POINTS: usize = 64;

/// Bounds a cover must meet. Defaults in [`CoverSettings::default`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CoverSettings {
    /// Largest `area(∪E) / area(Q ⊕ D(ρ))` (dimensionless, ≥ 1). Default 1.5.
    pub max_ratio: f64,
    /// Largest distance (m) a cover ellipse may reach beyond `Q ⊕ D(ρ)`. Default 0.3 m.
    pub max_excess: f64,
    /// Largest number of ellipses (pieces) per obstacle. Default 64.
    pub max_ellipses: usize,
}

impl Default for CoverSettings {
    fn default() -> Self {
        Self {
            max_ratio: DEFAULT_COVER_RATIO,
            max_excess: DEFAULT_COVER_EXCESS,
            max_ellipses: DEFAULT_COVER_MAX_ELLIPSES,
        }
    }
}

/// How well a cover fits at one radius.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CoverQuality {
    /// The inflation radius `ρ` (m).
    pub radius: f64,
    /// `area(∪E) / area(Q ⊕ D(ρ))`, by a scanline quadrature (exact along each line, Gauss
    /// in `y` between the heights where the lengths have kinks).
    pub ratio: f64,
    /// Largest `dist(x, Q) − ρ` over 64 boundary points of each ellipse (m, ≥ 0).
    pub excess: f64,
}

/// A cover of one polygon for several inflation radii.
#[derive(Debug, Clone, PartialEq)]
pub struct Cover {
    /// The pieces, tiling the polygon: the polygon itself when one ellipse suffices, else
    /// convex pieces. Each is named after the polygon.
    pub pieces: Vec<Polygon>,
    /// `ellipses[r][j]`: the MVEE of piece `j` inflated by `radii[r]`.
    pub ellipses: Vec<Vec<Ellipse>>,
    /// The fit at each radius, in the order of `radii`.
    pub quality: Vec<CoverQuality>,
    /// Whether both bounds hold at every radius (false when the budget ran out first).
    pub met: bool,
}

/// Covers `polygon` inflated by each of `radii` (m) with ellipses: one per piece, the same
/// pieces for every radius, so that the `j`-th ellipse of every radius belongs to piece `j`.
///
/// `inflate_k` and `tol` are those of [`super::obstacle_ellipse`]. With one piece the result
/// is exactly [`super::obstacle_ellipse`]'s ellipse for each radius.
///
/// # Errors
/// Those of [`inflate`], [`mvee`] and [`convex_pieces`]; [`GeometryError::InvalidParameter`]
/// for bounds out of range (`max_ratio < 1`, `max_excess ≤ 0`, `max_ellipses = 0`) or no radius.
///
/// ```
/// use slap::geometry::{cover, CoverSettings, Polygon};
/// // A 6 m x 0.1 m wall: one ellipse would reach 1.3 m past each end.
/// let wall = Polygon::new("wall", vec![[0.0, 0.0], [6.0, 0.0], [6.0, 0.1], [0.0, 0.1]])?;
/// let c = cover(&wall, &[0.1], 8, 1e-5, &CoverSettings::default())?;
/// assert!(c.met && c.pieces.len() > 1);
/// assert!(c.quality[0].ratio <= 1.5 && c.quality[0].excess <= 0.3);
/// # Ok::<(), slap::geometry::GeometryError>(())
/// ```
pub fn cover(
    polygon: &Polygon,
    radii: &[f64],
    inflate_k: usize,
    tol: f64,
    settings: &CoverSettings,
) -> Result<Cover, GeometryError> {
    let invalid = |parameter, value, reason| GeometryError::InvalidParameter {
        obstacle: polygon.name().to_string(),
        parameter,
        value,
        reason,
    };
    if !(settings.max_ratio.is_finite() && settings.max_ratio >= 1.0) {
        return Err(invalid(
            "cover_ratio",
            settings.max_ratio,
            "must be finite and ≥ 1",
        ));
    }
    if !(settings.max_excess.is_finite() && settings.max_excess > 0.0) {
        return Err(invalid(
            "cover_excess",
            settings.max_excess,
            "must be finite and > 0 (m)",
        ));
    }
    if settings.max_ellipses == 0 {
        return Err(invalid("cover_max_ellipses", 0.0, "must be at least 1"));
    }
    if radii.is_empty() {
        return Err(invalid("radii", 0.0, "at least one radius is needed"));
    }
    let ellipse_of = |piece: &Polygon, rho: f64| -> Result<Ellipse, GeometryError> {
        Ok(mvee(piece.name(), &inflate(piece, rho, inflate_k)?, tol)?.ellipse)
    };
    let ellipses_of = |piece: &Polygon| -> Result<Vec<Ellipse>, GeometryError> {
        radii.iter().map(|&r| ellipse_of(piece, r)).collect()
    };

    // The paper's cover: one ellipse for the whole polygon.
    let mut pieces = vec![polygon.clone()];
    let mut per_piece: Vec<Vec<Ellipse>> = vec![ellipses_of(polygon)?];
    let mut measures = measure_all(polygon, radii, &per_piece);
    if !within(&measures, settings) && settings.max_ellipses > 1 {
        let rings = convex_pieces(polygon.name(), polygon.vertices(), &[])?;
        if rings.len() > 1 {
            pieces = Vec::with_capacity(rings.len());
            for r in rings {
                pieces.push(Polygon::new(polygon.name(), r)?);
            }
            per_piece = pieces.iter().map(&ellipses_of).collect::<Result<_, _>>()?;
            measures = measure_all(polygon, radii, &per_piece);
        }
        let mut unsplittable = vec![false; pieces.len()];
        while !within(&measures, settings) && pieces.len() < settings.max_ellipses {
            let Some(j) = worst_piece(&measures, settings, &unsplittable) else {
                break;
            };
            match split(&pieces[j]) {
                Some((a, b)) => {
                    let (ea, eb) = (ellipses_of(&a)?, ellipses_of(&b)?);
                    pieces[j] = a;
                    per_piece[j] = ea;
                    pieces.push(b);
                    per_piece.push(eb);
                    unsplittable[j] = false;
                    unsplittable.push(false);
                    measures = measure_all(polygon, radii, &per_piece);
                }
                None => unsplittable[j] = true,
            }
        }
    }
    let met = within(&measures, settings);
    let ellipses = (0..radii.len())
        .map(|r| per_piece.iter().map(|e| e[r]).collect())
        .collect();
    Ok(Cover {
        pieces,
        ellipses,
        quality: measures.iter().map(|m| m.quality).collect(),
        met,
    })
}

/// The fit of a cover at one radius, with what each ellipse contributes.
struct Measure {
    quality: CoverQuality,
    /// `area(E_j \ U)` (m²) per ellipse.
    outside: Vec<f64>,
    /// `area(U)` (m²).
    area_u: f64,
    /// Largest `dist(x, Q) − ρ` on the boundary of each ellipse (m).
    reach: Vec<f64>,
}

fn within(measures: &[Measure], s: &CoverSettings) -> bool {
    measures
        .iter()
        .all(|m| m.quality.ratio <= s.max_ratio && m.quality.excess <= s.max_excess)
}

/// The piece to split next: where the ratio bound fails, the one whose ellipses leave most
/// area outside `U` (relative to the allowance); otherwise the one that reaches farthest.
fn worst_piece(measures: &[Measure], s: &CoverSettings, skip: &[bool]) -> Option<usize> {
    let n = skip.len();
    let ratio_fails = measures.iter().any(|m| m.quality.ratio > s.max_ratio);
    let score = |j: usize| -> f64 {
        measures
            .iter()
            .map(|m| {
                if ratio_fails {
                    if m.quality.ratio > s.max_ratio {
                        m.outside[j] / ((s.max_ratio - 1.0).max(1e-3) * m.area_u)
                    } else {
                        0.0
                    }
                } else if m.reach[j] > s.max_excess {
                    m.reach[j] / s.max_excess
                } else {
                    0.0
                }
            })
            .sum()
    };
    (0..n)
        .filter(|&j| !skip[j])
        .map(|j| (j, score(j)))
        .filter(|&(_, v)| v > 0.0)
        .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
        .map(|(j, _)| j)
}

fn measure_all(polygon: &Polygon, radii: &[f64], per_piece: &[Vec<Ellipse>]) -> Vec<Measure> {
    radii
        .iter()
        .enumerate()
        .map(|(r, &rho)| {
            let es: Vec<Ellipse> = per_piece.iter().map(|e| e[r]).collect();
            measure(polygon, rho, &es)
        })
        .collect()
}

/// Scanline measure of a cover: on horizontal lines the exact intervals of every ellipse
/// and of `U = Q ⊕ D(ρ)`, integrated over `y` piecewise between the heights where a length
/// can have a square-root singularity or a kink (ellipse tops and bottoms, polygon vertices
/// and the tops, bottoms and corners of the capsules around the edges). On each piece
/// `[a, b]`, `y = a + (b − a)(1 − cos θ)/2` makes the square-root ends smooth and the
/// 6-point Gauss–Legendre rule in `θ` integrates the smooth result (a single ellipse's area
/// comes out within 5e-6 relative).
fn measure(q: &Polygon, rho: f64, ellipses: &[Ellipse]) -> Measure {
    let mut breaks: Vec<f64> = Vec::with_capacity(2 * ellipses.len() + 7 * q.vertices().len());
    for e in ellipses {
        let h = half_extents(e)[1];
        breaks.push(e.center.y - h);
        breaks.push(e.center.y + h);
    }
    for (a, b) in q.edges() {
        breaks.extend([a[1], a[1] - rho, a[1] + rho]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = dx.hypot(dy);
        if len > 0.0 && rho > 0.0 {
            let ny = dx / len * rho; // y-component of ρ·(normal)
            breaks.extend([a[1] + ny, a[1] - ny, b[1] + ny, b[1] - ny]);
        }
    }
    breaks.sort_by(f64::total_cmp);
    breaks.dedup_by(|x, y| (*x - *y).abs() <= 1e-12 * (1.0 + y.abs()));
    let (mut area_e, mut area_u) = (0.0, 0.0);
    let mut outside = vec![0.0; ellipses.len()];
    let mut row_e: Vec<(f64, f64)> = Vec::with_capacity(ellipses.len());
    for w in breaks.windows(2) {
        let (a, b) = (w[0], w[1]);
        for &(node, weight) in &GAUSS_LEGENDRE_6 {
            let theta = std::f64::consts::FRAC_PI_2 * (node + 1.0);
            let y = a + 0.5 * (b - a) * (1.0 - theta.cos());
            // dy = (b − a)/2 · sin θ dθ and dθ = (π/2) dt for the node t ∈ [−1, 1].
            let h = weight * std::f64::consts::FRAC_PI_2 * 0.5 * (b - a) * theta.sin();
            let u = inflated_row(q, rho, y);
            row_e.clear();
            for (j, e) in ellipses.iter().enumerate() {
                if let Some(iv) = ellipse_row(e, y) {
                    row_e.push(iv);
                    outside[j] += h * (iv.1 - iv.0 - overlap(iv, &u));
                }
            }
            area_e += h * union_length(&mut row_e);
            area_u += h * u.iter().map(|iv| iv.1 - iv.0).sum::<f64>();
        }
    }
    let reach: Vec<f64> = ellipses
        .iter()
        .map(|e| {
            let ax = e.axes();
            let (a, b) = (ax.zeta[0] - e.center, ax.xi[0] - e.center);
            (0..BOUNDARY_POINTS)
                .map(|i| {
                    let phi = std::f64::consts::TAU * i as f64 / BOUNDARY_POINTS as f64;
                    let p: Vector2<f64> = e.center + a * phi.cos() + b * phi.sin();
                    (q.distance_to([p.x, p.y]) - rho).max(0.0)
                })
                .fold(0.0, f64::max)
        })
        .collect();
    let ratio = if area_u > 0.0 {
        area_e / area_u
    } else {
        f64::INFINITY
    };
    Measure {
        quality: CoverQuality {
            radius: rho,
            ratio,
            excess: reach.iter().copied().fold(0.0, f64::max),
        },
        outside,
        area_u,
        reach,
    }
}

/// Half-widths `(√(P⁻¹)₀₀, √(P⁻¹)₁₁)` (m) of an ellipse's axis-aligned bounding box.
fn half_extents(e: &Ellipse) -> [f64; 2] {
    let p = e.p;
    let det = p[(0, 0)] * p[(1, 1)] - p[(0, 1)] * p[(1, 0)];
    [(p[(1, 1)] / det).sqrt(), (p[(0, 0)] / det).sqrt()]
}

/// `{x : (x, y) ∈ E}` as an interval, if the line meets the ellipse.
fn ellipse_row(e: &Ellipse, y: f64) -> Option<(f64, f64)> {
    let dy = y - e.center.y;
    let a = e.p[(0, 0)];
    let b = 2.0 * e.p[(0, 1)] * dy;
    let c = e.p[(1, 1)] * dy * dy - 1.0;
    let disc = b * b - 4.0 * a * c;
    if disc <= 0.0 {
        return None;
    }
    let s = disc.sqrt();
    Some((
        e.center.x + (-b - s) / (2.0 * a),
        e.center.x + (-b + s) / (2.0 * a),
    ))
}

/// `{x : dist((x, y), Q) ≤ ρ}` as sorted disjoint intervals: the polygon's own intervals on
/// the line (crossing rule) and, for `ρ > 0`, the capsule of radius `ρ` around every edge.
pub(crate) fn inflated_row(q: &Polygon, rho: f64, y: f64) -> Vec<(f64, f64)> {
    let mut xs: Vec<f64> = Vec::new();
    for (a, b) in q.edges() {
        if (a[1] > y) != (b[1] > y) {
            xs.push(a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]));
        }
    }
    xs.sort_by(f64::total_cmp);
    let mut ivs: Vec<(f64, f64)> = xs.chunks_exact(2).map(|c| (c[0], c[1])).collect();
    if rho > 0.0 {
        for (a, b) in q.edges() {
            if let Some(iv) = capsule_row(a, b, rho, y) {
                ivs.push(iv);
            }
        }
    }
    let mut merged: Vec<(f64, f64)> = Vec::with_capacity(ivs.len());
    ivs.sort_by(|p, q| p.0.total_cmp(&q.0));
    for iv in ivs {
        match merged.last_mut() {
            Some(last) if iv.0 <= last.1 => last.1 = last.1.max(iv.1),
            _ => merged.push(iv),
        }
    }
    merged
}

/// `{x : dist((x, y), segment ab) ≤ ρ}`: convex, so the hull of its three parts (the discs
/// at the ends and the rectangle swept by the segment).
fn capsule_row(a: [f64; 2], b: [f64; 2], rho: f64, y: f64) -> Option<(f64, f64)> {
    let disc = |c: [f64; 2]| {
        let dy = y - c[1];
        let w2 = rho * rho - dy * dy;
        (w2 >= 0.0).then(|| (c[0] - w2.sqrt(), c[0] + w2.sqrt()))
    };
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy);
    // Rectangle: 0 ≤ (p − a)·d ≤ |d|² and |(p − a) × d| ≤ ρ|d|, p = (x, y); both linear in x.
    let rect = {
        let mut lo = f64::NEG_INFINITY;
        let mut hi = f64::INFINITY;
        let mut empty = len == 0.0;
        // (x − a_x) dx + (y − a_y) dy ∈ [0, len²]
        let c0 = (y - a[1]) * dy;
        slab(
            dx,
            -a[0] * dx + c0,
            0.0,
            len * len,
            &mut lo,
            &mut hi,
            &mut empty,
        );
        // (x − a_x) dy − (y − a_y) dx ∈ [−ρ len, ρ len]
        let c1 = -(y - a[1]) * dx;
        slab(
            dy,
            -a[0] * dy + c1,
            -rho * len,
            rho * len,
            &mut lo,
            &mut hi,
            &mut empty,
        );
        (!empty && lo <= hi).then_some((lo, hi))
    };
    [disc(a), disc(b), rect]
        .into_iter()
        .flatten()
        .reduce(|p, q| (p.0.min(q.0), p.1.max(q.1)))
}

/// Intersects `[lo, hi]` with `{x : low ≤ k·x + m ≤ high}`.
fn slab(k: f64, m: f64, low: f64, high: f64, lo: &mut f64, hi: &mut f64, empty: &mut bool) {
    if k == 0.0 {
        if !(low <= m && m <= high) {
            *empty = true;
        }
        return;
    }
    let (p, q) = ((low - m) / k, (high - m) / k);
    let (p, q) = if p <= q { (p, q) } else { (q, p) };
    *lo = lo.max(p);
    *hi = hi.min(q);
}

/// Total length of the union of intervals (sorts them in place).
fn union_length(ivs: &mut [(f64, f64)]) -> f64 {
    ivs.sort_by(|p, q| p.0.total_cmp(&q.0));
    let mut total = 0.0;
    let mut cur: Option<(f64, f64)> = None;
    for &iv in ivs.iter() {
        cur = match cur {
            Some(c) if iv.0 <= c.1 => Some((c.0, c.1.max(iv.1))),
            Some(c) => {
                total += c.1 - c.0;
                Some(iv)
            }
            None => Some(iv),
        };
    }
    total + cur.map_or(0.0, |c| c.1 - c.0)
}

/// Length of `iv ∩ ⋃ set` for sorted disjoint intervals `set`.
fn overlap(iv: (f64, f64), set: &[(f64, f64)]) -> f64 {
    set.iter()
        .map(|s| (iv.1.min(s.1) - iv.0.max(s.0)).max(0.0))
        .sum()
}

/// Splits a convex piece across its long axis: the major axis of the MVEE of its vertices,
/// cut at the middle of the piece's extent along it. `None` if a half would be degenerate.
fn split(piece: &Polygon) -> Option<(Polygon, Polygon)> {
    let e = mvee(piece.name(), piece.vertices(), 1e-6).ok()?.ellipse;
    let ax = e.axes();
    let u = (ax.zeta[0] - ax.zeta[1]).normalize();
    let proj: Vec<f64> = piece
        .vertices()
        .iter()
        .map(|v| u.x * v[0] + u.y * v[1])
        .collect();
    let (lo, hi) = proj
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &p| {
            (a.min(p), b.max(p))
        });
    if hi - lo <= 1e-9 * (1.0 + lo.abs().max(hi.abs())) || !(hi - lo).is_finite() {
        return None;
    }
    let c = 0.5 * (lo + hi);
    let left = clip(piece.vertices(), [u.x, u.y], c, true);
    let right = clip(piece.vertices(), [u.x, u.y], c, false);
    let a = Polygon::new(piece.name(), without_collinear(&left)).ok()?;
    let b = Polygon::new(piece.name(), without_collinear(&right)).ok()?;
    Some((a, b))
}

/// The part of a convex ring with `n·x ≤ c` (`below`) or `n·x ≥ c` (Sutherland–Hodgman for
/// one line).
fn clip(ring: &[[f64; 2]], n: [f64; 2], c: f64, below: bool) -> Vec<[f64; 2]> {
    let side = |p: &[f64; 2]| {
        let s = n[0] * p[0] + n[1] * p[1] - c;
        if below {
            -s
        } else {
            s
        }
    };
    let mut out = Vec::with_capacity(ring.len() + 2);
    for i in 0..ring.len() {
        let (p, q) = (ring[i], ring[(i + 1) % ring.len()]);
        let (sp, sq) = (side(&p), side(&q));
        if sp >= 0.0 {
            out.push(p);
        }
        if (sp > 0.0 && sq < 0.0) || (sp < 0.0 && sq > 0.0) {
            let t = sp / (sp - sq);
            out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(w: f64, h: f64) -> Polygon {
        Polygon::new("r", vec![[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]).unwrap()
    }

    #[test]
    fn rectangle_measure_matches_the_closed_form() {
        // MVEE of a w × h rectangle: semi-axes w/√2, h/√2, area πwh/2.
        let r = rect(2.0, 1.0);
        let e = mvee("r", r.vertices(), 1e-10).unwrap().ellipse;
        let m = measure(&r, 0.0, &[e]);
        assert!(
            (m.quality.ratio - std::f64::consts::FRAC_PI_2).abs() < 1e-4,
            "{}",
            m.quality.ratio
        );
        assert!((m.area_u - 2.0).abs() < 1e-9);
        // Reach: (√2 − 1)·w/2 beyond the short sides.
        assert!(
            (m.quality.excess - (2f64.sqrt() - 1.0)).abs() < 1e-3,
            "{}",
            m.quality.excess
        );
    }

    #[test]
    fn inflated_row_is_the_stadium() {
        // A horizontal segment-like thin rectangle inflated by 1: at y = h/2 the row is
        // [−1, w + 1]; at y = h + 0.5, [−√0.75, w + √0.75].
        let r = rect(4.0, 0.1);
        let row = inflated_row(&r, 1.0, 0.05);
        assert_eq!(row.len(), 1);
        assert!((row[0].0 + 1.0).abs() < 1e-12 && (row[0].1 - 5.0).abs() < 1e-12);
        let row = inflated_row(&r, 1.0, 0.6);
        let w = 0.75f64.sqrt();
        assert!((row[0].0 + w).abs() < 1e-12 && (row[0].1 - 4.0 - w).abs() < 1e-12);
        assert!(inflated_row(&r, 1.0, 1.2).is_empty());
    }

    #[test]
    fn clip_halves_a_square() {
        let sq = rect(1.0, 1.0);
        let a = clip(sq.vertices(), [1.0, 0.0], 0.5, true);
        let b = clip(sq.vertices(), [1.0, 0.0], 0.5, false);
        let area = |r: &[[f64; 2]]| super::super::ring_area(r);
        assert!((area(&a) - 0.5).abs() < 1e-12 && (area(&b) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn square_with_a_large_radius_keeps_one_ellipse() {
        let c = cover(&rect(0.2, 0.2), &[0.05], 8, 1e-5, &CoverSettings::default()).unwrap();
        assert_eq!(c.pieces.len(), 1);
        assert!(c.met);
    }

    #[test]
    fn l_shape_is_split() {
        let l = Polygon::new(
            "L",
            vec![
                [0.0, 0.0],
                [2.0, 0.0],
                [2.0, 0.3],
                [0.3, 0.3],
                [0.3, 2.0],
                [0.0, 2.0],
            ],
        )
        .unwrap();
        let one = cover(
            &l,
            &[0.1],
            8,
            1e-5,
            &CoverSettings {
                max_ellipses: 1,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(!one.met && one.quality[0].ratio > 2.0, "{:?}", one.quality);
        let c = cover(&l, &[0.1], 8, 1e-5, &CoverSettings::default()).unwrap();
        assert!(c.met, "{:?}", c.quality);
        assert!(c.pieces.len() >= 2);
    }
}
