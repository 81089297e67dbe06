//! Convex decomposition of a polygon with holes: an ear-cut triangulation whose diagonals are
//! then removed greedily while both merged angles stay convex (Hertel and Mehlhorn 1983).
//!
//! Hertel–Mehlhorn gives at most four times the minimum number of convex pieces (each vertex
//! with a reflex angle keeps at most two diagonals); for the simplified map contours and the
//! hand-written obstacles of this project that is a handful of pieces. The maths and the
//! checks are in `docs/geometry.md` ("Convex decomposition").

use std::collections::HashMap;

use geo::TriangulateEarcut;

use super::hull::orient;
use super::GeometryError;

/// Relative tolerance of the tiling check: the triangles' total area must equal the
/// polygon's area (outer minus holes) to this fraction.
const TILING_REL_TOL: f64 = 1e-9;

/// Relative tolerance of the convexity test at a merged vertex: `orient(prev, v, next)`
/// must be at least `−CONVEX_REL_TOL·|v − prev|·|next − v|` (a straight angle is convex).
const CONVEX_REL_TOL: f64 = 1e-12;

/// Convex pieces (counter-clockwise vertex lists, m) that tile the region bounded by `outer`
/// minus the `holes`: their interiors are disjoint and their union is the region.
///
/// `outer` and `holes` may be given in either orientation; each ring must be simple, the
/// holes inside `outer` and disjoint from each other. A convex `outer` without holes comes
/// back as the only piece (collinear vertices removed). Otherwise the region is triangulated
/// by ear cutting (the `earcut` crate through `geo`, which bridges each hole to the outer
/// ring), the triangulation is checked to tile the region by area, and every diagonal whose
/// removal leaves a convex angle at both of its ends is removed, longest first.
///
/// # Errors
/// [`GeometryError::Triangulation`] when the triangles' total area differs from the region's
/// (a ring that is not simple, a hole outside the outer ring, overlapping holes);
/// `obstacle` names the region in it.
///
/// ```
/// use slap::geometry::convex_pieces;
/// // An L: two convex pieces.
/// let l = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]];
/// let pieces = convex_pieces("L", &l, &[])?;
/// assert_eq!(pieces.len(), 2);
/// let area: f64 = pieces.iter().map(|p| slap::geometry::ring_area(p)).sum();
/// assert!((area - 3.0).abs() < 1e-12);
/// # Ok::<(), slap::geometry::GeometryError>(())
/// ```
pub fn convex_pieces(
    obstacle: &str,
    outer: &[[f64; 2]],
    holes: &[Vec<[f64; 2]>],
) -> Result<Vec<Vec<[f64; 2]>>, GeometryError> {
    if holes.is_empty() && is_convex(outer) {
        let mut ring = outer.to_vec();
        if ring_area(&ring) < 0.0 {
            ring.reverse();
        }
        return Ok(vec![without_collinear(&ring)]);
    }
    let ring =
        |r: &[[f64; 2]]| geo::LineString::from(r.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>());
    let polygon = geo::Polygon::new(ring(outer), holes.iter().map(|h| ring(h)).collect());
    let raw = polygon.earcut_triangles_raw();
    let vertices: Vec<[f64; 2]> = raw.vertices;
    let mut triangles: Vec<[usize; 3]> = Vec::with_capacity(raw.triangle_indices.len() / 3);
    for t in raw.triangle_indices.chunks_exact(3) {
        let (a, b, c) = (t[0], t[1], t[2]);
        let o = orient(vertices[a], vertices[b], vertices[c]);
        if o > 0.0 {
            triangles.push([a, b, c]);
        } else if o < 0.0 {
            triangles.push([a, c, b]);
        }
        // Zero-area triangles (collinear vertices) cover nothing and are dropped.
    }
    let expected = ring_area(outer).abs() - holes.iter().map(|h| ring_area(h).abs()).sum::<f64>();
    let got: f64 = triangles
        .iter()
        .map(|t| 0.5 * orient(vertices[t[0]], vertices[t[1]], vertices[t[2]]))
        .sum();
    if !(expected > 0.0 && (got - expected).abs() <= TILING_REL_TOL * expected) {
        return Err(GeometryError::Triangulation {
            obstacle: obstacle.to_string(),
            expected,
            got,
        });
    }
    Ok(merge_convex(&vertices, &triangles)
        .into_iter()
        .map(|cycle| without_collinear(&cycle.iter().map(|&i| vertices[i]).collect::<Vec<_>>()))
        .collect())
}

/// Hertel–Mehlhorn: merges the counter-clockwise triangles across their shared edges while
/// the merged angles at both ends of the edge stay convex, longest edge first. Returns the
/// pieces as counter-clockwise index cycles.
fn merge_convex(vertices: &[[f64; 2]], triangles: &[[usize; 3]]) -> Vec<Vec<usize>> {
    let mut pieces: Vec<Option<Vec<usize>>> = triangles.iter().map(|t| Some(t.to_vec())).collect();
    // Owner of each directed edge a → b (the piece on its left).
    let mut owner: HashMap<(usize, usize), usize> = HashMap::new();
    for (p, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            owner.insert((t[k], t[(k + 1) % 3]), p);
        }
    }
    let mut diagonals: Vec<(usize, usize)> = owner
        .keys()
        .filter(|&&(a, b)| a < b && owner.contains_key(&(b, a)))
        .copied()
        .collect();
    let len2 = |&(a, b): &(usize, usize)| {
        let (p, q) = (vertices[a], vertices[b]);
        (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)
    };
    // Longest first; ties by index, so the result does not depend on the hash order.
    diagonals.sort_by(|x, y| len2(y).total_cmp(&len2(x)).then(x.cmp(y)));
    for (a, b) in diagonals {
        let (Some(&pa), Some(&pb)) = (owner.get(&(a, b)), owner.get(&(b, a))) else {
            continue;
        };
        if pa == pb {
            continue;
        }
        let (Some(ca), Some(cb)) = (pieces[pa].as_ref(), pieces[pb].as_ref()) else {
            continue;
        };
        // In ca the edge runs a → b, in cb b → a. The merged cycle is ca from b round to a,
        // then cb from a round to b, without repeating a and b.
        let merged = match (rotate_to(ca, b), rotate_to(cb, a)) {
            (Some(from_b), Some(from_a)) => {
                let mut m: Vec<usize> = from_b; // b … a
                m.extend_from_slice(&from_a[1..from_a.len() - 1]); // after a … before b
                m
            }
            _ => continue,
        };
        let n = merged.len();
        let convex_at = |i: usize| {
            let (p, v, q) = (
                vertices[merged[(i + n - 1) % n]],
                vertices[merged[i]],
                vertices[merged[(i + 1) % n]],
            );
            let scale = (v[0] - p[0]).hypot(v[1] - p[1]) * (q[0] - v[0]).hypot(q[1] - v[1]);
            orient(p, v, q) >= -CONVEX_REL_TOL * scale
        };
        // b is merged[0]; a is where the first cycle ends.
        let ia = ca.len() - 1;
        if !(convex_at(0) && convex_at(ia)) {
            continue;
        }
        owner.remove(&(a, b));
        owner.remove(&(b, a));
        for k in 0..n {
            owner.insert((merged[k], merged[(k + 1) % n]), pa);
        }
        pieces[pa] = Some(merged);
        pieces[pb] = None;
    }
    pieces.into_iter().flatten().collect()
}

/// The cycle rotated to start at `v`: `v, next(v), …, prev(v)`; `None` if `v` is not in it.
fn rotate_to(cycle: &[usize], v: usize) -> Option<Vec<usize>> {
    let i = cycle.iter().position(|&x| x == v)?;
    Some(cycle[i..].iter().chain(&cycle[..i]).copied().collect())
}

/// Signed area (m², positive for counter-clockwise) of a vertex ring.
pub fn ring_area(ring: &[[f64; 2]]) -> f64 {
    if ring.len() < 3 {
        return 0.0;
    }
    let o = ring[0];
    0.5 * (1..ring.len() - 1)
        .map(|i| orient(o, ring[i], ring[i + 1]))
        .sum::<f64>()
}

/// Is the ring convex (every turn in one direction or straight)?
pub fn is_convex(ring: &[[f64; 2]]) -> bool {
    let n = ring.len();
    if n < 3 {
        return false;
    }
    let sign = if ring_area(ring) >= 0.0 { 1.0 } else { -1.0 };
    (0..n).all(|i| {
        let (p, v, q) = (ring[(i + n - 1) % n], ring[i], ring[(i + 1) % n]);
        let scale = (v[0] - p[0]).hypot(v[1] - p[1]) * (q[0] - v[0]).hypot(q[1] - v[1]);
        sign * orient(p, v, q) >= -CONVEX_REL_TOL * scale
    })
}

/// The ring without vertices where it goes straight on (to [`CONVEX_REL_TOL`]) and without
/// repeated vertices.
pub(crate) fn without_collinear(ring: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut v: Vec<[f64; 2]> = Vec::with_capacity(ring.len());
    for &p in ring {
        if v.last() != Some(&p) {
            v.push(p);
        }
    }
    while v.len() > 1 && v.first() == v.last() {
        v.pop();
    }
    let mut changed = true;
    while changed && v.len() > 3 {
        changed = false;
        let n = v.len();
        for i in 0..n {
            let (p, c, q) = (v[(i + n - 1) % n], v[i], v[(i + 1) % n]);
            let scale = (c[0] - p[0]).hypot(c[1] - p[1]) * (q[0] - c[0]).hypot(q[1] - c[1]);
            let dot = (c[0] - p[0]) * (q[0] - c[0]) + (c[1] - p[1]) * (q[1] - c[1]);
            if orient(p, c, q).abs() <= CONVEX_REL_TOL * scale && dot > 0.0 {
                v.remove(i);
                changed = true;
                break;
            }
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn total_area(pieces: &[Vec<[f64; 2]>]) -> f64 {
        pieces.iter().map(|p| ring_area(p)).sum()
    }

    #[test]
    fn convex_polygon_is_its_own_piece() {
        let sq = [[0.0, 0.0], [0.0, 1.0], [0.5, 1.0], [1.0, 1.0], [1.0, 0.0]];
        let p = convex_pieces("sq", &sq, &[]).unwrap();
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].len(), 4); // the collinear vertex is gone
        assert!(ring_area(&p[0]) > 0.0);
    }

    #[test]
    fn u_shape_and_ring() {
        let u = [
            [0.0, 0.0],
            [3.0, 0.0],
            [3.0, 2.0],
            [2.0, 2.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 2.0],
            [0.0, 2.0],
        ];
        let p = convex_pieces("U", &u, &[]).unwrap();
        assert!(p.len() <= 4 && p.len() >= 3, "{}", p.len());
        assert!((total_area(&p) - 5.0).abs() < 1e-12);
        assert!(p.iter().all(|q| is_convex(q) && ring_area(q) > 0.0));
        // A square ring: 3 x 3 with a 1 x 1 hole.
        let outer = [[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [0.0, 3.0]];
        let hole = vec![[1.0, 1.0], [1.0, 2.0], [2.0, 2.0], [2.0, 1.0]];
        let p = convex_pieces("ring", &outer, &[hole]).unwrap();
        assert!((total_area(&p) - 8.0).abs() < 1e-12);
        assert!(p.len() >= 4 && p.len() <= 8, "{}", p.len());
        assert!(p.iter().all(|q| is_convex(q)));
    }

    #[test]
    fn hole_outside_is_an_error() {
        let outer = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let hole = vec![[2.0, 2.0], [3.0, 2.0], [3.0, 3.0], [2.0, 3.0]];
        assert!(matches!(
            convex_pieces("bad", &outer, &[hole]),
            Err(GeometryError::Triangulation { .. })
        ));
    }
}
