//! Validated simple polygons: the true obstacle shapes against which collisions are judged
//! (SPEC §5) and from which MVEEs are built (SPEC §4).

use super::hull::orient;
use super::GeometryError;

/// Relative tolerance below which a polygon counts as collinear: the largest
/// `|(v_i − v_0) × (v_far − v_0)|` over `|v_far − v_0|²`.
const COLLINEAR_REL_TOL: f64 = 1e-12;

/// A simple (non-self-intersecting) polygon with counter-clockwise vertices (m).
///
/// Built only through [`Polygon::new`], which rejects the degenerate cases, so every method
/// may rely on: at least 3 vertices, all finite, no two consecutive equal, not all collinear,
/// no two edges meeting except adjacent edges at their shared vertex. The polygon need not be
/// convex. Edge `i` runs from vertex `i` to vertex `i + 1` (cyclically). All predicates treat
/// the polygon as closed (its boundary belongs to it).
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    name: String,
    vertices: Vec<[f64; 2]>,
}

impl Polygon {
    /// Validates `vertices` (either orientation) into a polygon named `name`; the vertex order
    /// is reversed if needed so that it is counter-clockwise.
    ///
    /// # Errors
    /// In this order of checking: [`GeometryError::TooFewVertices`] (fewer than 3),
    /// [`GeometryError::NonFinite`], [`GeometryError::DuplicateVertex`] (consecutive vertices
    /// equal, including last and first), [`GeometryError::ZeroArea`] (all vertices collinear),
    /// [`GeometryError::SelfIntersecting`] (non-adjacent edges meet, or adjacent edges fold
    /// back onto each other). Each names the obstacle.
    ///
    /// ```
    /// use slap::geometry::{GeometryError, Polygon};
    /// let sq = Polygon::new("box", vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]])?;
    /// assert_eq!(sq.vertices()[1], [1.0, 1.0]); // reversed to counter-clockwise
    /// assert!((sq.area() - 1.0).abs() < 1e-15);
    /// let bowtie = Polygon::new("bow", vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]);
    /// assert!(matches!(bowtie, Err(GeometryError::SelfIntersecting { edges: (0, 2), .. })));
    /// # Ok::<(), GeometryError>(())
    /// ```
    pub fn new(name: &str, mut vertices: Vec<[f64; 2]>) -> Result<Self, GeometryError> {
        let obstacle = || name.to_string();
        let n = vertices.len();
        if n < 3 {
            return Err(GeometryError::TooFewVertices {
                obstacle: obstacle(),
                got: n,
            });
        }
        if let Some(index) = vertices
            .iter()
            .position(|v| !(v[0].is_finite() && v[1].is_finite()))
        {
            return Err(GeometryError::NonFinite {
                obstacle: obstacle(),
                index,
            });
        }
        if let Some(index) = (0..n).find(|&i| vertices[i] == vertices[(i + 1) % n]) {
            return Err(GeometryError::DuplicateVertex {
                obstacle: obstacle(),
                index,
            });
        }
        if all_collinear(&vertices) {
            return Err(GeometryError::ZeroArea {
                obstacle: obstacle(),
            });
        }
        if let Some(edges) = first_self_intersection(&vertices) {
            return Err(GeometryError::SelfIntersecting {
                obstacle: obstacle(),
                edges,
            });
        }
        if signed_area(&vertices) < 0.0 {
            vertices.reverse();
        }
        Ok(Self {
            name: name.to_string(),
            vertices,
        })
    }

    /// The obstacle's name (used in every error about it).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The vertices, counter-clockwise (m).
    pub fn vertices(&self) -> &[[f64; 2]] {
        &self.vertices
    }

    /// Area (m²), positive.
    pub fn area(&self) -> f64 {
        signed_area(&self.vertices)
    }

    /// Area centroid (m): `(1/6A) Σ (v_i + v_{i+1}) (v_i × v_{i+1})`.
    pub fn centroid(&self) -> [f64; 2] {
        // Relative to the first vertex, for accuracy far from the origin.
        let o = self.vertices[0];
        let (mut cx, mut cy, mut a2) = (0.0, 0.0, 0.0);
        for (p, q) in self.edges() {
            let (px, py, qx, qy) = (p[0] - o[0], p[1] - o[1], q[0] - o[0], q[1] - o[1]);
            let w = px * qy - qx * py;
            cx += (px + qx) * w;
            cy += (py + qy) * w;
            a2 += w;
        }
        [o[0] + cx / (3.0 * a2), o[1] + cy / (3.0 * a2)]
    }

    /// The edges `(v_i, v_{i+1})`, cyclically.
    pub fn edges(&self) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
        edges_of(&self.vertices)
    }

    /// Is `point` (m) in the closed polygon? Points on the boundary are inside. Even-odd rule
    /// (equal to the winding rule for a simple polygon).
    pub fn contains(&self, point: [f64; 2]) -> bool {
        let mut inside = false;
        for (a, b) in self.edges() {
            if on_segment(a, b, point) {
                return true;
            }
            if (a[1] > point[1]) != (b[1] > point[1]) {
                let x_cross = a[0] + (point[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                if point[0] < x_cross {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Does the closed segment `a → b` (m) meet the closed polygon: an endpoint inside, or the
    /// segment touching or crossing an edge?
    pub fn segment_intersects(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        self.contains(a) || self.edges().any(|(p, q)| segments_intersect(a, b, p, q))
    }

    /// Euclidean distance (m) from `point` to the closed polygon: 0 inside or on the boundary,
    /// otherwise the distance to the nearest edge.
    pub fn distance_to(&self, point: [f64; 2]) -> f64 {
        if self.contains(point) {
            return 0.0;
        }
        self.edges()
            .map(|(a, b)| point_segment_distance(point, a, b))
            .fold(f64::INFINITY, f64::min)
    }

    /// Do two closed polygons share a point (an edge crossing or touching, or one inside the
    /// other)? For footprint-versus-obstacle collision checks; `O(n·m)`.
    pub fn intersects_polygon(&self, other: &Polygon) -> bool {
        self.contains(other.vertices[0])
            || other.contains(self.vertices[0])
            || self
                .edges()
                .any(|(a, b)| other.edges().any(|(p, q)| segments_intersect(a, b, p, q)))
    }

    /// The polygon rotated by `angle` (rad, counter-clockwise) about its area
    /// [`centroid`](Self::centroid), then translated by `offset` (m). A rigid motion keeps the
    /// polygon simple and counter-clockwise, so it is not re-validated; the name is kept.
    ///
    /// # Errors
    /// [`GeometryError::InvalidParameter`] if `offset` or `angle` is not finite.
    ///
    /// ```
    /// use slap::geometry::Polygon;
    /// let sq = Polygon::new("box", vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])?;
    /// let moved = sq.transformed([1.0, 0.0], std::f64::consts::FRAC_PI_2)?;
    /// assert!((moved.vertices()[0][0] - 3.0).abs() < 1e-12 && moved.vertices()[0][1].abs() < 1e-12);
    /// # Ok::<(), slap::geometry::GeometryError>(())
    /// ```
    pub fn transformed(&self, offset: [f64; 2], angle: f64) -> Result<Polygon, GeometryError> {
        self.transformed_about(self.centroid(), offset, angle)
    }

    /// The polygon rotated by `angle` (rad, counter-clockwise) about `pivot` (m), then
    /// translated by `offset` (m): `v ↦ pivot + Rot(angle)(v − pivot) + offset`.
    ///
    /// # Errors
    /// [`GeometryError::InvalidParameter`] if `pivot`, `offset` or `angle` is not finite.
    pub fn transformed_about(
        &self,
        pivot: [f64; 2],
        offset: [f64; 2],
        angle: f64,
    ) -> Result<Polygon, GeometryError> {
        let checks = [
            ("angle", angle),
            ("offset[0]", offset[0]),
            ("offset[1]", offset[1]),
            ("pivot[0]", pivot[0]),
            ("pivot[1]", pivot[1]),
        ];
        if let Some(&(parameter, value)) = checks.iter().find(|(_, v)| !v.is_finite()) {
            return Err(GeometryError::InvalidParameter {
                obstacle: self.name.clone(),
                parameter,
                value,
                reason: "must be finite",
            });
        }
        let (s, c) = angle.sin_cos();
        let vertices = self
            .vertices
            .iter()
            .map(|v| {
                let (dx, dy) = (v[0] - pivot[0], v[1] - pivot[1]);
                [
                    pivot[0] + c * dx - s * dy + offset[0],
                    pivot[1] + s * dx + c * dy + offset[1],
                ]
            })
            .collect();
        Ok(Polygon {
            name: self.name.clone(),
            vertices,
        })
    }
}

/// Edges `(v_i, v_{i+1})` of a closed vertex loop.
fn edges_of(v: &[[f64; 2]]) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
    (0..v.len()).map(move |i| (v[i], v[(i + 1) % v.len()]))
}

/// Shoelace area, positive for counter-clockwise order (relative to `v_0` for accuracy).
fn signed_area(v: &[[f64; 2]]) -> f64 {
    let o = v[0];
    0.5 * (1..v.len() - 1)
        .map(|i| orient(o, v[i], v[i + 1]))
        .sum::<f64>()
}

/// Are all vertices on one line, to [`COLLINEAR_REL_TOL`]?
fn all_collinear(v: &[[f64; 2]]) -> bool {
    let o = v[0];
    let dist2 = |p: &[f64; 2]| (p[0] - o[0]).powi(2) + (p[1] - o[1]).powi(2);
    let far = v
        .iter()
        .copied()
        .fold(o, |best, p| if dist2(&p) > dist2(&best) { p } else { best });
    let scale = dist2(&far);
    v.iter()
        .all(|&p| orient(o, far, p).abs() <= COLLINEAR_REL_TOL * scale)
}

/// The first pair of edges `(i, j)`, `i < j`, that meet other than at a shared vertex.
fn first_self_intersection(v: &[[f64; 2]]) -> Option<(usize, usize)> {
    let n = v.len();
    for i in 0..n {
        let (a, b) = (v[i], v[(i + 1) % n]);
        for j in i + 1..n {
            let (p, q) = (v[j], v[(j + 1) % n]);
            let adjacent_after = j == i + 1;
            let adjacent_before = i == 0 && j == n - 1;
            let meets = if adjacent_after {
                // Share b = p: they overlap only if q folds back along a → b.
                folds_back(a, b, q)
            } else if adjacent_before {
                // Share a = q: overlap if p folds back along b → a.
                folds_back(b, a, p)
            } else {
                segments_intersect(a, b, p, q)
            };
            if meets {
                return Some((i, j));
            }
        }
    }
    None
}

/// Edges `a → b` and `b → c` overlap in more than `b`: `c` lies on the ray from `b` towards `a`.
fn folds_back(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> bool {
    orient(a, b, c) == 0.0 && (a[0] - b[0]) * (c[0] - b[0]) + (a[1] - b[1]) * (c[1] - b[1]) > 0.0
}

/// Is `p` on the closed segment `a → b` (exact orientation test)?
fn on_segment(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> bool {
    orient(a, b, p) == 0.0 && in_box(a, b, p)
}

/// Is `p` in the axis-aligned box spanned by `a` and `b`?
fn in_box(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> bool {
    a[0].min(b[0]) <= p[0]
        && p[0] <= a[0].max(b[0])
        && a[1].min(b[1]) <= p[1]
        && p[1] <= a[1].max(b[1])
}

/// Do the closed segments `a → b` and `p → q` share a point? Orientation tests, with the
/// collinear and touching cases handled exactly.
pub(crate) fn segments_intersect(a: [f64; 2], b: [f64; 2], p: [f64; 2], q: [f64; 2]) -> bool {
    let d1 = orient(p, q, a);
    let d2 = orient(p, q, b);
    let d3 = orient(a, b, p);
    let d4 = orient(a, b, q);
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        return true;
    }
    (d1 == 0.0 && in_box(p, q, a))
        || (d2 == 0.0 && in_box(p, q, b))
        || (d3 == 0.0 && in_box(a, b, p))
        || (d4 == 0.0 && in_box(a, b, q))
}

/// Distance (m) from `p` to the closed segment `a → b`.
fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let s = nearest_on_segment(p, a, b);
    (p[0] - a[0] - s * dx).hypot(p[1] - a[1] - s * dy)
}

/// Where on the closed segment `a → b` the point nearest `p` lies: `s ∈ [0, 1]`, the
/// nearest point being `a + s (b − a)` (0 for a segment of no length).
pub(crate) fn nearest_on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Polygon {
        Polygon::new("sq", vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]).unwrap()
    }

    #[test]
    fn validation_errors() {
        let e = |v: Vec<[f64; 2]>| Polygon::new("o", v).unwrap_err();
        assert_eq!(
            e(vec![[0.0, 0.0], [1.0, 0.0]]),
            GeometryError::TooFewVertices {
                obstacle: "o".into(),
                got: 2
            }
        );
        assert_eq!(
            e(vec![[0.0, 0.0], [1.0, f64::NAN], [0.0, 1.0]]),
            GeometryError::NonFinite {
                obstacle: "o".into(),
                index: 1
            }
        );
        assert_eq!(
            e(vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]),
            GeometryError::DuplicateVertex {
                obstacle: "o".into(),
                index: 3
            }
        );
        assert_eq!(
            e(vec![[0.0, 0.0], [1.0, 1.0], [3.0, 3.0], [2.0, 2.0]]),
            GeometryError::ZeroArea {
                obstacle: "o".into()
            }
        );
        // A spike: edge 2 runs back down over edge 1.
        assert!(matches!(
            e(vec![
                [0.0, 0.0],
                [2.0, 0.0],
                [2.0, 1.0],
                [2.0, -1.0],
                [0.0, 1.0]
            ]),
            GeometryError::SelfIntersecting { .. }
        ));
        // Touching at a repeated (non-consecutive) vertex.
        assert!(matches!(
            e(vec![
                [0.0, 0.0],
                [1.0, 0.0],
                [1.0, 1.0],
                [0.0, 0.0],
                [-1.0, 1.0],
                [-1.0, 0.0]
            ]),
            GeometryError::SelfIntersecting { .. }
        ));
    }

    #[test]
    fn orientation_area_centroid() {
        let cw = Polygon::new("t", vec![[0.0, 0.0], [0.0, 3.0], [3.0, 0.0]]).unwrap();
        assert_eq!(cw.vertices(), &[[3.0, 0.0], [0.0, 3.0], [0.0, 0.0]]);
        assert!((cw.area() - 4.5).abs() < 1e-14);
        let c = cw.centroid();
        assert!((c[0] - 1.0).abs() < 1e-14 && (c[1] - 1.0).abs() < 1e-14);
    }

    #[test]
    fn predicates_on_square() {
        let sq = square();
        assert!(sq.contains([0.5, 0.5]) && sq.contains([1.0, 0.5]) && sq.contains([0.0, 0.0]));
        assert!(!sq.contains([1.5, 0.5]) && !sq.contains([0.5, -1e-9]));
        assert!(sq.segment_intersects([-1.0, 0.5], [2.0, 0.5]));
        assert!(sq.segment_intersects([-1.0, 1.0], [2.0, 1.0]));
        assert!(!sq.segment_intersects([-1.0, 1.5], [2.0, 1.5]));
        assert!((sq.distance_to([2.0, 2.0]) - 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(sq.distance_to([0.3, 0.3]), 0.0);
        let t = sq.transformed([5.0, 0.0], 0.3).unwrap();
        assert!(!sq.intersects_polygon(&t));
        let inner = Polygon::new("in", vec![[0.2, 0.2], [0.4, 0.2], [0.3, 0.4]]).unwrap();
        assert!(sq.intersects_polygon(&inner) && inner.intersects_polygon(&sq));
    }
}
