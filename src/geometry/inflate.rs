//! Polygon inflation by a disc (SPEC §4): a vertex set whose convex hull encloses the
//! Minkowski sum `polygon ⊕ disc(ρ)`.

use std::f64::consts::PI;

use super::{GeometryError, Polygon};

/// Default number of points per vertex (the scenario's `inflate_k`).
pub const DEFAULT_INFLATE_K: usize = 8;

/// Smallest accepted `k` (SPEC §4).
pub const MIN_INFLATE_K: usize = 8;

/// Replaces each vertex `v` of `polygon` by the `k` vertices of the regular `k`-gon of
/// circumradius `ρ/cos(π/k)` centred on `v`:
///
/// ```text
/// v + (ρ / cos(π/k)) · (cos θ_j, sin θ_j),   θ_j = 2π j / k,   j = 0..k−1
/// ```
///
/// (one point of every `k`-gon on the `+x` axis, the convention of the shared test vectors).
/// The `k`-gon's inradius is `ρ`, so it contains `disc(ρ)`, and the convex hull of the result
/// contains `conv(polygon) ⊕ disc(ρ) ⊇ polygon ⊕ disc(ρ)`. The points come vertex by vertex,
/// `k` per vertex, in vertex order. `radius = 0` returns each vertex `k` times.
///
/// # Errors
/// [`GeometryError::InvalidParameter`] if `radius` is negative or not finite, or
/// `k < MIN_INFLATE_K`.
///
/// ```
/// use slap::geometry::{inflate, Polygon};
/// let tri = Polygon::new("t", vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])?;
/// let pts = inflate(&tri, 0.1, 8)?;
/// assert_eq!(pts.len(), 24);
/// let r = 0.1 / (std::f64::consts::PI / 8.0).cos();
/// assert!((pts[0][0] - r).abs() < 1e-15 && pts[0][1] == 0.0);
/// # Ok::<(), slap::geometry::GeometryError>(())
/// ```
pub fn inflate(polygon: &Polygon, radius: f64, k: usize) -> Result<Vec<[f64; 2]>, GeometryError> {
    let invalid = |parameter, value, reason| GeometryError::InvalidParameter {
        obstacle: polygon.name().to_string(),
        parameter,
        value,
        reason,
    };
    if !(radius.is_finite() && radius >= 0.0) {
        return Err(invalid(
            "inflate_radius",
            radius,
            "must be finite and non-negative (m)",
        ));
    }
    if k < MIN_INFLATE_K {
        return Err(invalid("inflate_k", k as f64, "must be at least 8"));
    }
    let r = radius / (PI / k as f64).cos();
    let offsets: Vec<[f64; 2]> = (0..k)
        .map(|j| {
            let (s, c) = (2.0 * PI * j as f64 / k as f64).sin_cos();
            [r * c, r * s]
        })
        .collect();
    Ok(polygon
        .vertices()
        .iter()
        .flat_map(|v| offsets.iter().map(move |o| [v[0] + o[0], v[1] + o[1]]))
        .collect())
}
