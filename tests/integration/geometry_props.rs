//! Property tests of the obstacle geometry (SPEC §4): MVEE enclosure, closed forms and affine
//! equivariance, inflation versus the true Minkowski sum, typed errors on degenerate input,
//! and the segment/containment predicates against dense sampling and `geo` as oracles.

use std::f64::consts::PI;

use geo::Intersects;
use nalgebra::{Matrix2, Vector2};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use slap::geometry::{convex_hull, inflate, mvee, Ellipse, GeometryError, Polygon};

/// Tight tolerance for comparisons against closed forms.
const TIGHT: f64 = 1e-10;

fn v2(p: [f64; 2]) -> Vector2<f64> {
    Vector2::new(p[0], p[1])
}

fn rot(a: f64) -> Matrix2<f64> {
    let (s, c) = a.sin_cos();
    Matrix2::new(c, -s, s, c)
}

fn max_value(e: &Ellipse, pts: &[[f64; 2]]) -> f64 {
    pts.iter().map(|p| e.value(&v2(*p))).fold(0.0, f64::max)
}

/// Relative Frobenius distance between two shape matrices.
fn rel(a: &Matrix2<f64>, b: &Matrix2<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

fn points(max: usize) -> impl Strategy<Value = Vec<[f64; 2]>> {
    prop::collection::vec(
        (-10.0..10.0f64, -10.0..10.0f64).prop_map(|(x, y)| [x, y]),
        3..max,
    )
}

/// A star-shaped (hence simple, possibly non-convex) polygon around `centre`: vertex `i` at
/// angle `2π(i + jitter_i)/n`, radius in `[0.3, 1]·scale`.
fn star_polygon() -> impl Strategy<Value = Vec<[f64; 2]>> {
    (3usize..12, -5.0..5.0f64, -5.0..5.0f64, 0.2..3.0f64).prop_flat_map(|(n, cx, cy, scale)| {
        prop::collection::vec((0.0..0.8f64, 0.3..1.0f64), n).prop_map(move |jr| {
            let n = jr.len() as f64;
            jr.iter()
                .enumerate()
                .map(|(i, &(j, r))| {
                    let t = 2.0 * PI * (i as f64 + j) / n;
                    [cx + scale * r * t.cos(), cy + scale * r * t.sin()]
                })
                .collect()
        })
    })
}

fn geo_polygon(p: &Polygon) -> geo::Polygon<f64> {
    geo::Polygon::new(
        geo::LineString::from(
            p.vertices()
                .iter()
                .map(|v| (v[0], v[1]))
                .collect::<Vec<_>>(),
        ),
        vec![],
    )
}

/// `p` is in the convex CCW polygon `hull`, up to `slack` (m).
fn in_convex(hull: &[[f64; 2]], p: [f64; 2], slack: f64) -> bool {
    (0..hull.len()).all(|i| {
        let (a, b) = (v2(hull[i]), v2(hull[(i + 1) % hull.len()]));
        let (e, d) = (b - a, v2(p) - a);
        (e.x * d.y - e.y * d.x) / e.norm() >= -slack
    })
}

proptest! {
    // A fixed seed makes CI runs reproducible; failures found in the past are replayed first
    // from `geometry_props.proptest-regressions` (checked in).
    #![proptest_config(ProptestConfig {
        rng_seed: RngSeed::Fixed(0x5eed_51a9),
        ..ProptestConfig::default()
    })]

    #[test]
    fn mvee_encloses_every_point_and_touches_one(pts in points(60), tol in prop::sample::select(vec![1e-3, 1e-5, 1e-8])) {
        let r = mvee("rand", &pts, tol);
        prop_assume!(!matches!(r, Err(GeometryError::Degenerate { .. })));
        let r = r.unwrap();
        let m = max_value(&r.ellipse, &pts);
        prop_assert!(m <= 1.0, "max value {}", m);
        prop_assert!(m >= 1.0 - 1e-9, "max value {}", m);
        // Measured worst case over 40 000 random sets of 3–59 points per tolerance: 28
        // iterations at 1e-3, 1e-5 and 1e-8 (mean 5–6); 200 leaves wide margin.
        prop_assert!(r.iterations < 200, "{} iterations", r.iterations);
    }

    #[test]
    fn mvee_of_rectangle_is_closed_form(
        a in 0.1..10.0f64, b in 0.1..10.0f64, cx in -50.0..50.0f64, cy in -50.0..50.0f64,
        angle in -PI..PI, interior in prop::collection::vec((-0.5..0.5f64, -0.5..0.5f64), 0..10),
    ) {
        let r = rot(angle);
        let c = Vector2::new(cx, cy);
        let local = [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)].into_iter().chain(interior);
        let pts: Vec<[f64; 2]> = local
            .map(|(s, t)| { let p = c + r * Vector2::new(s * a, t * b); [p.x, p.y] })
            .collect();
        let e = mvee("rect", &pts, TIGHT).unwrap().ellipse;
        // Semi-axes a/√2 and b/√2 along the rectangle's sides.
        let expected = r * Matrix2::new(2.0 / (a * a), 0.0, 0.0, 2.0 / (b * b)) * r.transpose();
        prop_assert!((e.center - c).norm() < 1e-7 * (a + b), "centre {:?}", e.center - c);
        prop_assert!(rel(&e.p, &expected) < 1e-6, "P rel {}", rel(&e.p, &expected));
    }

    #[test]
    fn mvee_of_regular_polygon_is_circumcircle(
        n in 3usize..24, radius in 0.05..20.0f64, cx in -50.0..50.0f64, cy in -50.0..50.0f64, phase in -PI..PI,
    ) {
        // The n-gon's symmetry group (rotation by 2π/n, n ≥ 3) maps the unique MVEE to
        // itself, so it is a circle about the centre; the smallest such circle containing
        // the vertices is the circumcircle.
        let pts: Vec<[f64; 2]> = (0..n)
            .map(|i| { let t = phase + 2.0 * PI * i as f64 / n as f64; [cx + radius * t.cos(), cy + radius * t.sin()] })
            .collect();
        let e = mvee("ngon", &pts, TIGHT).unwrap().ellipse;
        let expected = Matrix2::identity() / (radius * radius);
        prop_assert!((e.center - Vector2::new(cx, cy)).norm() < 1e-7 * radius);
        prop_assert!(rel(&e.p, &expected) < 1e-6, "P rel {}", rel(&e.p, &expected));
    }

    #[test]
    fn mvee_is_affine_equivariant(
        pts in points(40), m in prop::array::uniform4(-2.0..2.0f64), t in prop::array::uniform2(-20.0..20.0f64),
    ) {
        let a = Matrix2::new(m[0], m[1], m[2], m[3]);
        prop_assume!(a.determinant().abs() > 0.1 && a.norm() / a.determinant().abs().sqrt() < 10.0);
        let r = mvee("x", &pts, TIGHT);
        prop_assume!(r.is_ok());
        let e = r.unwrap().ellipse;
        let mapped: Vec<[f64; 2]> = pts.iter().map(|p| { let q = a * v2(*p) + v2(t); [q.x, q.y] }).collect();
        let f = mvee("Ax+t", &mapped, TIGHT).unwrap().ellipse;
        // {x : (x−c)ᵀP(x−c) ≤ 1} ↦ {y : (y−Ac−t)ᵀ A⁻ᵀPA⁻¹ (y−Ac−t) ≤ 1}.
        let a_inv = a.try_inverse().unwrap();
        let expected_p = a_inv.transpose() * e.p * a_inv;
        let expected_c = a * e.center + v2(t);
        // Compare in the mapped ellipse's own metric: centre offset in units of its semi-axes.
        let dc = (f.center - expected_c).dot(&(expected_p * (f.center - expected_c))).sqrt();
        prop_assert!(dc < 1e-5, "centre offset {} semi-axes", dc);
        prop_assert!(rel(&f.p, &expected_p) < 1e-5, "P rel {}", rel(&f.p, &expected_p));
    }

    #[test]
    fn inflation_encloses_minkowski_sum(
        verts in star_polygon(), rho in 0.01..1.0f64, k in 8usize..17,
        samples in prop::collection::vec((0.0..1.0f64, 0.0..1.0f64, -PI..PI), 50),
    ) {
        let poly = Polygon::new("star", verts).unwrap();
        let pts = inflate(&poly, rho, k).unwrap();
        prop_assert_eq!(pts.len(), poly.vertices().len() * k);
        let hull = convex_hull(&pts);
        let e = mvee("star", &pts, 1e-5).unwrap().ellipse;
        let n = poly.vertices().len();
        for (edge, s, phi) in samples {
            // A point of ∂(polygon ⊕ disc(ρ)) or beyond: boundary point + ρ·unit vector.
            let i = ((edge * n as f64) as usize).min(n - 1);
            let (a, b) = (v2(poly.vertices()[i]), v2(poly.vertices()[(i + 1) % n]));
            let x = a + (b - a) * s + Vector2::new(phi.cos(), phi.sin()) * rho;
            prop_assert!(in_convex(&hull, [x.x, x.y], 1e-12), "{:?} outside the inflated hull", x);
            prop_assert!(e.value(&x) <= 1.0 + 1e-9, "{:?} outside the MVEE: {}", x, e.value(&x));
        }
    }

    #[test]
    fn collinear_points_are_degenerate(
        p0 in prop::array::uniform2(-10.0..10.0f64), dir in -PI..PI,
        s in prop::collection::vec(-5.0..5.0f64, 0..30),
    ) {
        let d = Vector2::new(dir.cos(), dir.sin());
        let pts: Vec<[f64; 2]> = s.iter().map(|&t| { let p = v2(p0) + d * t; [p.x, p.y] }).collect();
        let got = match mvee("line", &pts, 1e-5) {
            Err(GeometryError::Degenerate { obstacle, needed: 3, got }) => { prop_assert_eq!(obstacle, "line"); got }
            other => return Err(TestCaseError::fail(format!("expected Degenerate, got {other:?}"))),
        };
        prop_assert!(got <= 2);
        // The same points as a polygon.
        let as_polygon = Polygon::new("line", pts.clone());
        prop_assert!(as_polygon.is_err());
    }

    #[test]
    fn duplicates_nan_and_too_few_are_typed_errors(p in prop::array::uniform2(-10.0..10.0f64), n in 0usize..6, at in 0usize..6) {
        let same = vec![p; n];
        let expected_got = usize::from(n > 0);
        prop_assert_eq!(
            mvee("dup", &same, 1e-5),
            Err(GeometryError::Degenerate { obstacle: "dup".into(), needed: 3, got: expected_got })
        );
        let mut pts = vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 2.0], [2.0, 0.5]];
        pts[at][at % 2] = f64::NAN;
        prop_assert_eq!(mvee("nan", &pts, 1e-5), Err(GeometryError::NonFinite { obstacle: "nan".into(), index: at }));
        prop_assert_eq!(Polygon::new("nan", pts).unwrap_err(), GeometryError::NonFinite { obstacle: "nan".into(), index: at });
        let mut tri = vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        tri.insert(at % 3, tri[at % 3]);
        let dup = matches!(Polygon::new("dup", tri), Err(GeometryError::DuplicateVertex { .. }));
        prop_assert!(dup);
        let few = matches!(Polygon::new("few", vec![p; n.min(2)]), Err(GeometryError::TooFewVertices { .. }));
        prop_assert!(few);
    }

    #[test]
    fn ellipse_segment_test_agrees_with_sampling(
        c in prop::array::uniform2(-5.0..5.0f64), axes in prop::array::uniform2(0.1..3.0f64), angle in -PI..PI,
        a in prop::array::uniform2(-8.0..8.0f64), b in prop::array::uniform2(-8.0..8.0f64),
    ) {
        let r = rot(angle);
        let p = r * Matrix2::new(1.0 / axes[0].powi(2), 0.0, 0.0, 1.0 / axes[1].powi(2)) * r.transpose();
        let e = Ellipse::new(v2(c), p);
        let (a, b) = (v2(a), v2(b));
        const N: usize = 4000;
        let sampled = (0..=N).map(|i| e.value(&(a + (b - a) * (i as f64 / N as f64)))).fold(f64::INFINITY, f64::min);
        let exact = e.segment_min_value(&a, &b);
        // The quadratic's curvature bounds how far the grid minimum can sit above the true one.
        // Plus rounding: both sides evaluate a quadratic of size up to ~|P|·16², so the
        // floating-point slack is relative (seen: 13 ulps at a value of 454).
        let rounding = 1e-12 * exact.abs().max(1.0);
        let slack = (b - a).dot(&(p * (b - a))) / (4.0 * (N * N) as f64) + rounding;
        prop_assert!(exact <= sampled + rounding && sampled <= exact + slack, "exact {} sampled {}", exact, sampled);
        if sampled <= 1.0 { prop_assert!(e.segment_intersects(&a, &b)); }
        if e.segment_intersects(&a, &b) { prop_assert!(sampled <= 1.0 + slack); }
    }

    #[test]
    fn polygon_is_ccw_and_contains_agrees_with_geo(
        verts in star_polygon(), reverse in any::<bool>(),
        probes in prop::collection::vec(prop::array::uniform2(-9.0..9.0f64), 40),
    ) {
        let mut input = verts.clone();
        if reverse { input.reverse(); }
        let poly = Polygon::new("star", input).unwrap();
        prop_assert!(poly.area() > 0.0);
        let g = geo_polygon(&poly);
        for q in probes {
            let oracle = g.intersects(&geo::Point::new(q[0], q[1]));
            prop_assert_eq!(poly.contains(q), oracle, "{:?}", q);
            let d = poly.distance_to(q);
            prop_assert_eq!(d == 0.0, oracle);
        }
        for v in poly.vertices() { prop_assert!(poly.contains(*v)); }
    }

    #[test]
    fn polygon_segment_test_agrees_with_sampling(
        verts in star_polygon(), a in prop::array::uniform2(-9.0..9.0f64), b in prop::array::uniform2(-9.0..9.0f64),
    ) {
        let poly = Polygon::new("star", verts).unwrap();
        let (va, vb) = (v2(a), v2(b));
        const N: usize = 2000;
        let samples: Vec<[f64; 2]> = (0..=N).map(|i| { let x = va + (vb - va) * (i as f64 / N as f64); [x.x, x.y] }).collect();
        let hit = poly.segment_intersects(a, b);
        if samples.iter().any(|&x| poly.contains(x)) { prop_assert!(hit); }
        if hit {
            // Some sample lies within half a grid step of the polygon.
            let closest = samples.iter().map(|&x| poly.distance_to(x)).fold(f64::INFINITY, f64::min);
            prop_assert!(closest <= 0.5 * (vb - va).norm() / N as f64 + 1e-12, "closest sample {}", closest);
        }
        let line = geo::Line::new((a[0], a[1]), (b[0], b[1]));
        prop_assert_eq!(hit, geo_polygon(&poly).intersects(&line));
    }

    #[test]
    fn polygon_distance_agrees_with_sampled_boundary(verts in star_polygon(), q in prop::array::uniform2(-9.0..9.0f64)) {
        let poly = Polygon::new("star", verts).unwrap();
        prop_assume!(!poly.contains(q));
        const N: usize = 400;
        let sampled = poly
            .edges()
            .flat_map(|(a, b)| (0..=N).map(move |i| v2(a) + (v2(b) - v2(a)) * (i as f64 / N as f64)))
            .map(|x| (x - v2(q)).norm())
            .fold(f64::INFINITY, f64::min);
        let d = poly.distance_to(q);
        let longest = poly.edges().map(|(a, b)| (v2(b) - v2(a)).norm()).fold(0.0, f64::max);
        prop_assert!(d <= sampled + 1e-12 && sampled <= d + 0.5 * longest / N as f64 + 1e-12, "d {} sampled {}", d, sampled);
    }

    #[test]
    fn polygon_intersection_agrees_with_geo(
        a in star_polygon(), b in star_polygon(), offset in prop::array::uniform2(-3.0..3.0f64), angle in -PI..PI,
    ) {
        let pa = Polygon::new("a", a).unwrap();
        let pb = Polygon::new("b", b).unwrap().transformed(offset, angle).unwrap();
        prop_assert!((pb.area() - Polygon::new("b", pb.vertices().to_vec()).unwrap().area()).abs() < 1e-12);
        let oracle = geo_polygon(&pa).intersects(&geo_polygon(&pb));
        prop_assert_eq!(pa.intersects_polygon(&pb), oracle);
        prop_assert_eq!(pb.intersects_polygon(&pa), oracle);
    }

    #[test]
    fn rigid_transform_preserves_shape(verts in star_polygon(), offset in prop::array::uniform2(-3.0..3.0f64), angle in -PI..PI) {
        let p = Polygon::new("p", verts).unwrap();
        let q = p.transformed(offset, angle).unwrap();
        prop_assert!((q.area() - p.area()).abs() < 1e-12 * p.area().max(1.0));
        let (cp, cq) = (p.centroid(), q.centroid());
        prop_assert!((cq[0] - cp[0] - offset[0]).abs() < 1e-9 && (cq[1] - cp[1] - offset[1]).abs() < 1e-9);
        // Re-validation accepts the moved polygon with the same CCW order.
        let revalidated = Polygon::new("p", q.vertices().to_vec()).unwrap();
        prop_assert_eq!(revalidated.vertices(), q.vertices());
    }
}
