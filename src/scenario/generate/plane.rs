//! Planar geometry of the generator: shapes (convex polygons, walls, L and U shapes) and
//! distances to polygons. Kept apart from `crate::geometry` on purpose: the generator must
//! produce the same files whatever the planner's geometry does, and it uses only `+ − × ÷ √`.

use super::draw::{mm2, Draw};

/// A planar point or vector (m).
pub(super) type P2 = [f64; 2];

pub(super) fn add(a: P2, b: P2) -> P2 {
    [a[0] + b[0], a[1] + b[1]]
}

pub(super) fn sub(a: P2, b: P2) -> P2 {
    [a[0] - b[0], a[1] - b[1]]
}

pub(super) fn scale(a: P2, s: f64) -> P2 {
    [a[0] * s, a[1] * s]
}

fn dot(a: P2, b: P2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn cross(a: P2, b: P2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

pub(super) fn norm(a: P2) -> f64 {
    dot(a, a).sqrt()
}

pub(super) fn dist(a: P2, b: P2) -> f64 {
    norm(sub(a, b))
}

/// `a` turned by 90° counter-clockwise.
pub(super) fn perp(a: P2) -> P2 {
    [-a[1], a[0]]
}

/// The unit vector of `a` (`a` itself when it is zero).
pub(super) fn unit(a: P2) -> P2 {
    let n = norm(a);
    if n > 0.0 {
        scale(a, 1.0 / n)
    } else {
        a
    }
}

/// Local coordinates `(u, v)` placed at `origin + u·axis + v·perp(axis)` (`axis` a unit
/// vector), rounded to 1 mm.
pub(super) fn place(local: &[P2], origin: P2, axis: P2) -> Vec<P2> {
    let n = perp(axis);
    local
        .iter()
        .map(|&[u, v]| mm2(add(origin, add(scale(axis, u), scale(n, v)))))
        .collect()
}

/// Convex hull, counter-clockwise, without collinear points (Andrew's monotone chain).
fn convex_hull(points: &[P2]) -> Vec<P2> {
    let mut pts = points.to_vec();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<P2> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Vec<P2> = if pass == 0 {
            pts.clone()
        } else {
            pts.iter().rev().copied().collect()
        };
        for p in ordered {
            while hull.len() >= start + 2 {
                let (a, b) = (hull[hull.len() - 2], hull[hull.len() - 1]);
                if cross(sub(b, a), sub(p, a)) <= 0.0 {
                    hull.pop();
                } else {
                    break;
                }
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Twice the signed area (positive counter-clockwise).
fn doubled_area(poly: &[P2]) -> f64 {
    (0..poly.len())
        .map(|i| cross(poly[i], poly[(i + 1) % poly.len()]))
        .sum()
}

/// Area of a simple polygon (m²).
pub(super) fn area(poly: &[P2]) -> f64 {
    0.5 * doubled_area(poly).abs()
}

/// A random convex polygon inside a `size × aspect·size` box centred at `centre`, turned to
/// a random direction, rounded to 1 mm: the hull of 5–9 random points, vertices closer than
/// 2 cm merged, at least a quarter of the box's area.
pub(super) fn convex_polygon(d: &mut Draw, centre: P2, size: f64) -> Vec<P2> {
    let aspect = d.grid(0.4, 1.0, 0.1);
    let axis = d.direction();
    loop {
        let k = d.int(3, 7);
        let local: Vec<P2> = (0..k + 2)
            .map(|_| {
                [
                    d.uniform(-0.5, 0.5) * size,
                    d.uniform(-0.5, 0.5) * size * aspect,
                ]
            })
            .collect();
        let mut hull = convex_hull(&local);
        hull.dedup_by(|b, a| dist(*a, *b) < 0.02);
        if hull.len() >= 3 && area(&hull) >= 0.25 * size * size * aspect {
            let placed = place(&hull, centre, axis);
            if convex_hull(&placed).len() == placed.len() {
                return placed;
            }
        }
    }
}

/// A rectangle `length × thickness` centred at `centre`, its long side along `axis`.
pub(super) fn rectangle(centre: P2, axis: P2, length: f64, thickness: f64) -> Vec<P2> {
    let (a, b) = (length / 2.0, thickness / 2.0);
    place(&[[-a, -b], [a, -b], [a, b], [-a, b]], centre, axis)
}

/// An L: arms of `arm_u` along `axis` and `arm_v` along its normal, bars `thickness` thick,
/// the outer corner at `corner`. Six vertices, concave.
pub(super) fn l_shape(corner: P2, axis: P2, arm_u: f64, arm_v: f64, thickness: f64) -> Vec<P2> {
    let t = thickness;
    let local = [
        [0.0, 0.0],
        [arm_u, 0.0],
        [arm_u, t],
        [t, t],
        [t, arm_v],
        [0.0, arm_v],
    ];
    place(&local, corner, axis)
}

/// A U: a base `width` long along `axis` and two arms `depth` long along its normal, bars
/// `thickness` thick, the pocket opening toward `+perp(axis)`; `centre` is the middle of the
/// base's outer side. Eight vertices, concave.
pub(super) fn u_shape(centre: P2, axis: P2, width: f64, depth: f64, thickness: f64) -> Vec<P2> {
    let (w, t) = (width / 2.0, thickness);
    let local = [
        [-w, 0.0],
        [w, 0.0],
        [w, depth],
        [w - t, depth],
        [w - t, t],
        [-w + t, t],
        [-w + t, depth],
        [-w, depth],
    ];
    place(&local, centre, axis)
}

/// Whether `p` lies inside the polygon (even-odd rule; the boundary counts as either).
pub(super) fn contains(poly: &[P2], p: P2) -> bool {
    let mut inside = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Distance from `p` to the segment `ab`.
fn point_segment(p: P2, a: P2, b: P2) -> f64 {
    let ab = sub(b, a);
    let len2 = dot(ab, ab);
    let t = if len2 > 0.0 {
        (dot(sub(p, a), ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, add(a, scale(ab, t)))
}

/// Whether the segments `ab` and `cd` intersect (touching counts).
fn segments_cross(a: P2, b: P2, c: P2, d: P2) -> bool {
    let d1 = cross(sub(b, a), sub(c, a));
    let d2 = cross(sub(b, a), sub(d, a));
    let d3 = cross(sub(d, c), sub(a, c));
    let d4 = cross(sub(d, c), sub(b, c));
    (d1 * d2 < 0.0 && d3 * d4 < 0.0)
        || [(c, a, b), (d, a, b), (a, c, d), (b, c, d)]
            .iter()
            .any(|&(p, s, e)| point_segment(p, s, e) == 0.0)
}

/// Distance from `p` to the polygon (0 inside).
pub(super) fn point_polygon(p: P2, poly: &[P2]) -> f64 {
    if contains(poly, p) {
        return 0.0;
    }
    edges(poly)
        .map(|(a, b)| point_segment(p, a, b))
        .fold(f64::INFINITY, f64::min)
}

/// Distance from the segment `ab` to the polygon (0 if they meet).
pub(super) fn segment_polygon(a: P2, b: P2, poly: &[P2]) -> f64 {
    if contains(poly, a) || contains(poly, b) {
        return 0.0;
    }
    let mut best = f64::INFINITY;
    for (c, d) in edges(poly) {
        if segments_cross(a, b, c, d) {
            return 0.0;
        }
        let m = point_segment(a, c, d)
            .min(point_segment(b, c, d))
            .min(point_segment(c, a, b))
            .min(point_segment(d, a, b));
        best = best.min(m);
    }
    best
}

/// Distance between two polygons (0 if they meet).
pub(super) fn polygon_polygon(p: &[P2], q: &[P2]) -> f64 {
    edges(p)
        .map(|(a, b)| segment_polygon(a, b, q))
        .fold(f64::INFINITY, f64::min)
        .min(q.first().map_or(f64::INFINITY, |&v| point_polygon(v, p)))
}

/// The polygon's edges `(v_i, v_{i+1})`, closing edge included.
pub(super) fn edges(poly: &[P2]) -> impl Iterator<Item = (P2, P2)> + '_ {
    (0..poly.len()).map(move |i| (poly[i], poly[(i + 1) % poly.len()]))
}

/// A point at clearance `gap` from the polygon's boundary outside it: on a random edge
/// (between 20 % and 80 % of it), moved out along the edge's outward normal. The polygon's
/// nearer edges may make the true clearance smaller; the caller measures it.
pub(super) fn beside(d: &mut Draw, poly: &[P2], gap: f64) -> P2 {
    let ccw = doubled_area(poly) > 0.0;
    let i = d.below(poly.len() as u64) as usize;
    let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
    let t = d.uniform(0.2, 0.8);
    let along = unit(sub(b, a));
    // Outward normal: right of the edge for a counter-clockwise polygon.
    let out = if ccw {
        scale(perp(along), -1.0)
    } else {
        perp(along)
    };
    add(add(a, scale(sub(b, a), t)), scale(out, gap))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn convex_polygons_are_convex_and_counter_clockwise() {
        let mut d = Draw::new(5, 0);
        for _ in 0..100 {
            let p = convex_polygon(&mut d, [1.0, 2.0], 0.6);
            assert!(p.len() >= 3);
            assert_eq!(convex_hull(&p).len(), p.len(), "{p:?}");
            assert!(doubled_area(&p) > 0.0);
            assert!(p.iter().all(|v| dist(*v, [1.0, 2.0]) <= 0.6), "{p:?}");
        }
    }

    #[test]
    fn l_and_u_shapes_have_their_areas() {
        let l = l_shape([0.0, 0.0], [1.0, 0.0], 2.0, 1.0, 0.2);
        assert!((area(&l) - (2.0 * 0.2 + 0.8 * 0.2)).abs() < 1e-9);
        let u = u_shape([0.0, 0.0], [0.0, 1.0], 1.0, 0.8, 0.1);
        assert!((area(&u) - (1.0 * 0.1 + 2.0 * 0.7 * 0.1)).abs() < 1e-9);
        // The pocket of the U is free: its middle is outside the polygon.
        assert!(!contains(&u, [-0.4, 0.0]));
        assert!(contains(&u, [-0.05, 0.0]));
    }

    #[test]
    fn distances_to_a_square() {
        let sq = rectangle([0.0, 0.0], [1.0, 0.0], 2.0, 2.0);
        assert_eq!(point_polygon([0.5, 0.5], &sq), 0.0);
        assert!((point_polygon([3.0, 0.0], &sq) - 2.0).abs() < 1e-12);
        assert!((point_polygon([2.0, 2.0], &sq) - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(segment_polygon([-3.0, 0.0], [3.0, 0.0], &sq), 0.0);
        assert!((segment_polygon([-3.0, 1.5], [3.0, 1.5], &sq) - 0.5).abs() < 1e-12);
        let far = rectangle([5.0, 0.0], [1.0, 0.0], 2.0, 2.0);
        assert!((polygon_polygon(&sq, &far) - 3.0).abs() < 1e-12);
        let inner = rectangle([0.0, 0.0], [1.0, 0.0], 0.5, 0.5);
        assert_eq!(polygon_polygon(&sq, &inner), 0.0);
    }

    #[test]
    fn beside_puts_a_point_at_the_gap_from_an_edge() {
        let mut d = Draw::new(2, 0);
        let sq = rectangle([0.0, 0.0], [1.0, 0.0], 2.0, 2.0);
        for _ in 0..50 {
            let p = beside(&mut d, &sq, 0.1);
            assert!((point_polygon(p, &sq) - 0.1).abs() < 1e-9, "{p:?}");
        }
    }
}
