//! Property tests of the convex decomposition and the multi-ellipse covers
//! (`docs/geometry.md`, "Convex decomposition" and "Covers"): the pieces are convex and tile
//! the polygon (with or without holes), every cover encloses the inflated polygon exactly,
//! and a cover that says it meets its bounds does, measured independently.

use std::f64::consts::PI;

use nalgebra::Vector2;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slap::geometry::{
    convex_pieces, cover, is_convex, obstacle_ellipse, ring_area, CoverSettings, Ellipse, Polygon,
};

/// A star-shaped (simple, usually non-convex) ring around `(cx, cy)`.
fn star(n: usize, cx: f64, cy: f64, scale: f64, jr: &[(f64, f64)]) -> Vec<[f64; 2]> {
    jr.iter()
        .take(n)
        .enumerate()
        .map(|(i, &(j, r))| {
            let t = 2.0 * PI * (i as f64 + j) / n as f64;
            [cx + scale * r * t.cos(), cy + scale * r * t.sin()]
        })
        .collect()
}

fn star_polygon() -> impl Strategy<Value = Vec<[f64; 2]>> {
    (3usize..14, -5.0..5.0f64, -5.0..5.0f64, 0.2..3.0f64).prop_flat_map(|(n, cx, cy, scale)| {
        prop::collection::vec((0.0..0.8f64, 0.25..1.0f64), n)
            .prop_map(move |jr| star(jr.len(), cx, cy, scale, &jr))
    })
}

/// A staircase/comb-like orthogonal polygon: columns of random heights on a unit grid.
fn skyline() -> impl Strategy<Value = Vec<[f64; 2]>> {
    prop::collection::vec(1u32..6, 2..9).prop_map(|hs| {
        let mut v = vec![[0.0, 0.0], [hs.len() as f64, 0.0]];
        for (i, &h) in hs.iter().enumerate().rev() {
            v.push([(i + 1) as f64, h as f64]);
            v.push([i as f64, h as f64]);
        }
        let mut out: Vec<[f64; 2]> = Vec::new();
        for p in v {
            if out.last() != Some(&p) {
                out.push(p);
            }
        }
        out
    })
}

fn even_odd(ring: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut inside = false;
    for i in 0..ring.len() {
        let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Checks that `pieces` are convex, counter-clockwise and tile `outer` minus `holes`: equal
/// total area, and random points lie in exactly one piece iff they lie in the region.
fn check_tiling(
    outer: &[[f64; 2]],
    holes: &[Vec<[f64; 2]>],
    pieces: &[Vec<[f64; 2]>],
    seed: u64,
    convex: bool,
) {
    let area = ring_area(outer).abs() - holes.iter().map(|h| ring_area(h).abs()).sum::<f64>();
    let total: f64 = pieces.iter().map(|p| ring_area(p)).sum();
    assert!(
        (total - area).abs() <= 1e-9 * area,
        "area {total} vs {area}"
    );
    for p in pieces {
        assert!(!convex || is_convex(p), "piece not convex: {p:?}");
        assert!(ring_area(p) > 0.0, "piece not counter-clockwise: {p:?}");
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for v in outer {
        for k in 0..2 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..400 {
        let p = [
            rng.random_range(lo[0]..hi[0]),
            rng.random_range(lo[1]..hi[1]),
        ];
        let inside = even_odd(outer, p) && !holes.iter().any(|h| even_odd(h, p));
        let count = pieces.iter().filter(|q| even_odd(q, p)).count();
        // A point exactly on a shared edge is a measure-zero event for random samples.
        assert_eq!(count, usize::from(inside), "point {p:?}");
    }
}

/// Points on the boundary of `polygon ⊕ disc(ρ)`: each edge pushed out by ρ along its normal,
/// and an arc of radius ρ about each vertex (plus the polygon's own vertices).
fn inflated_boundary(polygon: &Polygon, rho: f64) -> Vec<[f64; 2]> {
    let v = polygon.vertices();
    let n = v.len();
    let mut out = Vec::new();
    for i in 0..n {
        let (a, b) = (v[i], v[(i + 1) % n]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = dx.hypot(dy);
        let nrm = [dy / len, -dx / len]; // outward for counter-clockwise rings
        for s in 0..=20 {
            let t = s as f64 / 20.0;
            out.push([a[0] + t * dx + rho * nrm[0], a[1] + t * dy + rho * nrm[1]]);
        }
        for s in 0..32 {
            let t = 2.0 * PI * s as f64 / 32.0;
            out.push([a[0] + rho * t.cos(), a[1] + rho * t.sin()]);
        }
        out.push(a);
    }
    // Keep only the points on the boundary of the union (not inside it).
    out.into_iter()
        .filter(|p| polygon.distance_to(*p) >= rho * (1.0 - 1e-9))
        .collect()
}

fn in_union(es: &[Ellipse], p: [f64; 2]) -> bool {
    es.iter()
        .any(|e| e.value(&Vector2::new(p[0], p[1])) <= 1.0 + 1e-9)
}

/// Monte Carlo estimate of `area(∪E) / area(Q ⊕ D(ρ))` with a fixed generator.
fn monte_carlo_ratio(polygon: &Polygon, rho: f64, es: &[Ellipse], seed: u64) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for e in es {
        let pinv = e.p.try_inverse().unwrap();
        let h = [pinv[(0, 0)].sqrt(), pinv[(1, 1)].sqrt()];
        for k in 0..2 {
            lo[k] = lo[k].min(e.center[k] - h[k]);
            hi[k] = hi[k].max(e.center[k] + h[k]);
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut in_e, mut in_u) = (0u32, 0u32);
    for _ in 0..40_000 {
        let p = [
            rng.random_range(lo[0]..hi[0]),
            rng.random_range(lo[1]..hi[1]),
        ];
        if in_union(es, p) {
            in_e += 1;
        }
        if polygon.distance_to(p) <= rho {
            in_u += 1;
        }
    }
    in_e as f64 / in_u as f64
}

proptest! {
    #![proptest_config(ProptestConfig {
        rng_seed: RngSeed::Fixed(0xc0_5e75),
        cases: 96,
        ..ProptestConfig::default()
    })]

    #[test]
    fn pieces_are_convex_and_tile_star_polygons(ring in star_polygon(), seed in 0u64..1000) {
        let pieces = convex_pieces("star", &ring, &[]).unwrap();
        check_tiling(&ring, &[], &pieces, seed, true);
    }

    #[test]
    fn pieces_are_convex_and_tile_orthogonal_polygons(ring in skyline(), seed in 0u64..1000) {
        let pieces = convex_pieces("skyline", &ring, &[]).unwrap();
        check_tiling(&ring, &[], &pieces, seed, true);
        // An orthogonal polygon with r reflex vertices needs at most r + 1 convex pieces;
        // Hertel–Mehlhorn stays within four times the optimum.
        let n = ring.len();
        let reflex = (0..n)
            .filter(|&i| {
                let (p, v, q) = (ring[(i + n - 1) % n], ring[i], ring[(i + 1) % n]);
                (v[0] - p[0]) * (q[1] - v[1]) - (v[1] - p[1]) * (q[0] - v[0]) < 0.0
            })
            .count();
        prop_assert!(pieces.len() <= 4 * (reflex + 1), "{} pieces, {reflex} reflex", pieces.len());
    }

    #[test]
    fn pieces_tile_a_ring_with_a_star_hole(hole in star_polygon(), seed in 0u64..1000) {
        // The hole scaled into the unit disc about the origin, inside a 4 × 4 square.
        let (cx, cy) = hole.iter().fold((0.0, 0.0), |a, p| (a.0 + p[0], a.1 + p[1]));
        let (cx, cy) = (cx / hole.len() as f64, cy / hole.len() as f64);
        let r = hole.iter().map(|p| (p[0] - cx).hypot(p[1] - cy)).fold(0.0, f64::max);
        let hole: Vec<[f64; 2]> = hole.iter().map(|p| [(p[0] - cx) / r, (p[1] - cy) / r]).collect();
        let outer = [[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]];
        let pieces = convex_pieces("ring", &outer, std::slice::from_ref(&hole)).unwrap();
        check_tiling(&outer, &[hole], &pieces, seed, true);
    }

    #[test]
    fn covers_enclose_the_inflated_polygon_and_meet_their_bounds(
        ring in prop_oneof![star_polygon(), skyline()],
        rho in prop::sample::select(vec![0.0, 0.05, 0.2, 0.5]),
        seed in 0u64..1000,
    ) {
        let polygon = Polygon::new("q", ring).unwrap();
        let settings = CoverSettings::default();
        let c = cover(&polygon, &[rho], 8, 1e-5, &settings).unwrap();
        let es = &c.ellipses[0];
        prop_assert_eq!(es.len(), c.pieces.len());
        // Exact enclosure: the boundary of Q ⊕ D(ρ) and Q's vertices are in the union.
        for p in inflated_boundary(&polygon, rho) {
            prop_assert!(in_union(es, p), "{:?} outside every ellipse", p);
        }
        // The pieces tile the polygon; several pieces are convex (one is the polygon itself).
        let rings: Vec<Vec<[f64; 2]>> = c.pieces.iter().map(|p| p.vertices().to_vec()).collect();
        check_tiling(polygon.vertices(), &[], &rings, seed, rings.len() > 1);
        let q = c.quality[0];
        if c.met {
            prop_assert!(q.ratio <= settings.max_ratio && q.excess <= settings.max_excess);
            // An independent estimate agrees (40 000 samples: a few per cent of noise).
            let mc = monte_carlo_ratio(&polygon, rho, es, seed);
            prop_assert!(mc <= settings.max_ratio * 1.04, "Monte Carlo ratio {mc} vs {}", q.ratio);
            prop_assert!((mc - q.ratio).abs() <= 0.04 * q.ratio, "Monte Carlo {mc} vs quadrature {}", q.ratio);
        } else {
            prop_assert_eq!(c.pieces.len(), settings.max_ellipses);
        }
    }
}

/// One ellipse suffices: the cover is exactly the paper's MVEE of the inflated polygon.
#[test]
fn one_ellipse_cover_is_the_obstacle_ellipse() {
    let sq = Polygon::new("sq", vec![[1.2, 2.3], [1.4, 2.3], [1.4, 2.5], [1.2, 2.5]]).unwrap();
    let c = cover(&sq, &[0.05], 8, 1e-5, &CoverSettings::default()).unwrap();
    assert_eq!(c.pieces.len(), 1);
    let (e, _) = obstacle_ellipse(&sq, 0.05, 8, 1e-5).unwrap();
    assert_eq!(c.ellipses[0][0], e);
}

/// The failure class of the robustness issue: an L whose single ellipse swallows the free
/// pocket and a 6 m wall whose ellipse reaches 1.1 m past each end.
#[test]
fn l_shapes_and_long_walls_get_tight_covers() {
    let one = CoverSettings {
        max_ellipses: 1,
        ..CoverSettings::default()
    };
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
    let pocket = [1.0, 1.0]; // in the L's free corner, 0.7 m from both arms
    let c1 = cover(&l, &[0.1], 8, 1e-5, &one).unwrap();
    assert!(
        in_union(&c1.ellipses[0], pocket),
        "one ellipse swallows the pocket"
    );
    let c = cover(&l, &[0.1], 8, 1e-5, &CoverSettings::default()).unwrap();
    assert!(c.met && !in_union(&c.ellipses[0], pocket));

    let wall = Polygon::new("wall", vec![[0.0, 0.0], [6.0, 0.0], [6.0, 0.1], [0.0, 0.1]]).unwrap();
    let past_end = [6.6, 0.05];
    let c1 = cover(&wall, &[0.1], 8, 1e-5, &one).unwrap();
    assert!(c1.quality[0].excess > 1.0);
    assert!(in_union(&c1.ellipses[0], past_end));
    let c = cover(&wall, &[0.1], 8, 1e-5, &CoverSettings::default()).unwrap();
    assert!(c.met && c.quality[0].excess <= 0.3);
    assert!(!in_union(&c.ellipses[0], past_end));
}
