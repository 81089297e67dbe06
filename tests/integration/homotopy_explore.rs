//! Homotopy explorer (SPEC §3): classes, sides, collision-freedom, errors.

use std::f64::consts::PI;
use std::time::Instant;

use nalgebra::{Matrix2, Vector2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slap::geometry::Ellipse;
use slap::planner::homotopy::{
    explore, explore_until, same_class, winding_angles, HomotopyError, HomotopyPath,
    HomotopySettings, VisibilityEdges, VisibilityGraph,
};

fn ellipse(c: [f64; 2], p: [[f64; 2]; 2]) -> Ellipse {
    Ellipse::new(
        Vector2::from(c),
        Matrix2::new(p[0][0], p[0][1], p[1][0], p[1][1]),
    )
}

fn disc(c: [f64; 2], r: f64) -> Ellipse {
    ellipse(c, [[1.0 / (r * r), 0.0], [0.0, 1.0 / (r * r)]])
}

/// Smallest ellipse value over dense samples (every 1 mm) of the path.
fn min_value_along(path: &HomotopyPath, ellipses: &[Ellipse]) -> f64 {
    let mut min = f64::INFINITY;
    for w in path.points.windows(2) {
        let (a, b) = (Vector2::from(w[0]), Vector2::from(w[1]));
        let n = ((b - a).norm() / 1e-3).ceil().max(1.0) as usize;
        for s in 0..=n {
            let x = a + (b - a) * (s as f64 / n as f64);
            for e in ellipses {
                min = min.min(e.value(&x));
            }
        }
    }
    min
}

/// Signed area-like side of a path relative to the line start→goal: the interior point of
/// largest |cross| decides.
fn side(path: &HomotopyPath) -> f64 {
    let (s, g) = (path.points[0], path.points[path.points.len() - 1]);
    let d = [g[0] - s[0], g[1] - s[1]];
    path.points
        .iter()
        .map(|p| d[0] * (p[1] - s[1]) - d[1] * (p[0] - s[0]))
        .fold(
            0.0,
            |best: f64, c| if c.abs() > best.abs() { c } else { best },
        )
}

fn check_endpoints_and_order(paths: &[HomotopyPath], start: [f64; 2], goal: [f64; 2]) {
    for p in paths {
        assert_eq!(p.points[0], start);
        assert_eq!(*p.points.last().expect("non-empty path"), goal);
        let len: f64 = p
            .points
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        assert!((len - p.length).abs() < 1e-9);
    }
    for w in paths.windows(2) {
        assert!(w[0].length <= w[1].length, "paths not ordered by length");
    }
}

#[test]
fn one_ellipse_gives_two_classes_on_opposite_sides() {
    let (start, goal) = ([0.0, 0.0], [6.0, 1.0]);
    // A tilted ellipse across the start→goal line.
    let e = Ellipse::new(Vector2::new(3.0, 0.4), Matrix2::new(0.25, 0.0, 0.0, 1.0))
        .moved(Vector2::new(3.0, 0.4), 1.2);
    let paths = explore(start, goal, &[e], &HomotopySettings::default()).expect("explore");
    assert_eq!(paths.len(), 2);
    check_endpoints_and_order(&paths, start, goal);
    let (w0, w1) = (paths[0].signature[0], paths[1].signature[0]);
    assert!(
        w0 * w1 < 0.0,
        "winding angles {w0}, {w1} have the same sign"
    );
    assert!(
        ((w0 - w1).abs() - 2.0 * PI).abs() < 1e-9,
        "classes differ by {}",
        (w0 - w1).abs()
    );
    assert!(
        side(&paths[0]) * side(&paths[1]) < 0.0,
        "both paths on one side"
    );
    for p in &paths {
        assert!(min_value_along(p, &[e]) > 1.0);
    }
}

#[test]
fn circle_gives_two_classes() {
    let (start, goal) = ([0.0, 0.0], [4.0, 0.0]);
    let c = disc([2.0, 0.0], 1.0);
    let paths = explore(start, goal, &[c], &HomotopySettings::default()).expect("explore");
    assert_eq!(paths.len(), 2);
    assert!(paths[0].signature[0] * paths[1].signature[0] < 0.0);
    assert!(side(&paths[0]) * side(&paths[1]) < 0.0);
    // Symmetric problem: both sides have the same length.
    assert!((paths[0].length - paths[1].length).abs() < 1e-9);
    for p in &paths {
        assert!(min_value_along(p, &[c]) > 1.0);
    }
}

#[test]
fn paths_looping_around_an_obstacle_are_not_classes() {
    // Nodes far out (margin 1) see the ring node two slots on, so the full graph has loopless
    // node sequences that circle the disc (even slots one way, odd slots back): winding ≥ 2π.
    let settings = HomotopySettings {
        nodes_per_ellipse: 8,
        margin: 1.0,
        edges: VisibilityEdges::All,
        max_yen_paths: 4096,
        ..HomotopySettings::default()
    };
    let c = disc([2.0, 0.0], 0.5);
    let paths = explore([0.0, 0.0], [4.0, 0.0], &[c], &settings).expect("explore");
    assert_eq!(paths.len(), 2);
    for p in &paths {
        assert!(p.signature[0].abs() < PI + 1e-9);
    }
}

#[test]
fn no_obstacles_gives_the_straight_segment() {
    let paths =
        explore([1.0, 2.0], [4.0, -2.0], &[], &HomotopySettings::default()).expect("explore");
    assert_eq!(paths.len(), 1);
    assert_eq!(paths[0].points, vec![[1.0, 2.0], [4.0, -2.0]]);
    assert!((paths[0].length - 5.0).abs() < 1e-12);
    assert!(paths[0].signature.is_empty());
}

/// The three wall ellipses of `tests/data/vectors/static3.instance.json` (`c`, `P`).
fn static3_wall() -> Vec<Ellipse> {
    vec![
        ellipse(
            [1.3285412050369279, 2.6491965472509724],
            [
                [2.328904492291577, 0.9664871659916249],
                [0.9664871659916249, 2.538577380962438],
            ],
        ),
        ellipse(
            [2.0048123235165622, 2.0204476928371964],
            [
                [2.131381045975351, 0.849695113416604],
                [0.849695113416604, 2.3257873310805888],
            ],
        ),
        ellipse(
            [2.668070594862297, 1.340294052494324],
            [
                [2.733403104745419, 1.100998018822222],
                [1.100998018822222, 3.3536073289775357],
            ],
        ),
    ]
}

#[test]
fn touching_wall_gives_two_classes_around_its_ends() {
    let wall = static3_wall();
    let (start, goal) = ([0.0, 0.0], [4.0, 4.0]);
    let paths = explore(start, goal, &wall, &HomotopySettings::default()).expect("explore");
    assert_eq!(
        paths.len(),
        2,
        "signatures: {:?}",
        paths.iter().map(|p| &p.signature).collect::<Vec<_>>()
    );
    check_endpoints_and_order(&paths, start, goal);
    assert!(side(&paths[0]) * side(&paths[1]) < 0.0);
    // Around either end: every obstacle is passed on the same side by one path.
    for p in &paths {
        let sign = p.signature[0].signum();
        assert!(
            p.signature.iter().all(|w| w.signum() == sign),
            "{:?}",
            p.signature
        );
        assert!(min_value_along(p, &wall) > 1.0);
    }
}

/// 50 random disjoint ellipses in [1, 19]², start (0, 0), goal (20, 20).
fn fifty_obstacles(seed: u64) -> Vec<Ellipse> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<(Ellipse, f64)> = Vec::new();
    while out.len() < 50 {
        let c = Vector2::new(rng.random_range(1.0..19.0), rng.random_range(1.0..19.0));
        let (a, b) = (rng.random_range(0.3..0.9), rng.random_range(0.2..0.6));
        let alpha = rng.random_range(0.0..PI);
        let clear = out.iter().all(|(e, r)| (e.center - c).norm() > r + a + 0.1)
            && c.norm() > a + 0.5
            && (c - Vector2::new(20.0, 20.0)).norm() > a + 0.5;
        if clear {
            let e = Ellipse::new(
                Vector2::zeros(),
                Matrix2::new(1.0 / (a * a), 0.0, 0.0, 1.0 / (b * b)),
            );
            out.push((e.moved(c, alpha), a.max(b)));
        }
    }
    out.into_iter().map(|(e, _)| e).collect()
}

#[test]
fn fifty_random_obstacles_give_distinct_collision_free_classes() {
    let (start, goal) = ([0.0, 0.0], [20.0, 20.0]);
    for seed in [1, 2, 3] {
        let ellipses = fifty_obstacles(seed);
        let settings = HomotopySettings::default();
        let paths = explore(start, goal, &ellipses, &settings).expect("explore");
        assert_eq!(paths.len(), settings.classes, "seed {seed}");
        check_endpoints_and_order(&paths, start, goal);
        for (i, a) in paths.iter().enumerate() {
            assert_eq!(a.signature.len(), 50);
            assert!(
                min_value_along(a, &ellipses) > 1.0,
                "seed {seed}: path {i} collides"
            );
            for b in &paths[i + 1..] {
                assert!(!same_class(
                    &a.signature,
                    &b.signature,
                    settings.signature_tolerance
                ));
            }
        }
        let centres: Vec<[f64; 2]> = ellipses.iter().map(|e| [e.center.x, e.center.y]).collect();
        for (i, p) in paths.iter().enumerate() {
            // A perturbed copy: every segment split at its midpoint, pushed 1 mm sideways.
            let mut perturbed = vec![p.points[0]];
            for w in p.points.windows(2) {
                let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
                let n = dx.hypot(dy);
                let mid = [
                    (w[0][0] + w[1][0]) / 2.0 - 1e-3 * dy / n,
                    (w[0][1] + w[1][1]) / 2.0 + 1e-3 * dx / n,
                ];
                perturbed.push(mid);
                perturbed.push(w[1]);
            }
            let sig = winding_angles(&perturbed, &centres);
            assert!(same_class(&sig, &p.signature, settings.signature_tolerance));
            assert!(sig
                .iter()
                .zip(&p.signature)
                .all(|(a, b)| (a - b).abs() < 1e-2));
            for (j, q) in paths.iter().enumerate() {
                assert_eq!(
                    same_class(&sig, &q.signature, settings.signature_tolerance),
                    i == j
                );
            }
        }
    }
}

#[test]
fn timing_fifty_obstacles() {
    let ellipses = fifty_obstacles(1);
    let settings = HomotopySettings::default();
    let t = Instant::now();
    let graph = VisibilityGraph::build(
        [0.0, 0.0],
        [20.0, 20.0],
        &ellipses,
        settings.nodes_per_ellipse,
        settings.margin,
        settings.edges,
    );
    let graph_time = t.elapsed();
    let t = Instant::now();
    let paths = explore([0.0, 0.0], [20.0, 20.0], &ellipses, &settings).expect("explore");
    let total = t.elapsed();
    println!(
        "50 obstacles: graph {} nodes, {} edges, built in {:.1} ms; explore (k = {}) {:.1} ms; lengths {:?}",
        graph.nodes().len(),
        graph.edge_count(),
        graph_time.as_secs_f64() * 1e3,
        paths.len(),
        total.as_secs_f64() * 1e3,
        paths.iter().map(|p| (p.length * 1e3).round() / 1e3).collect::<Vec<_>>()
    );
}

#[test]
fn full_graph_finds_the_same_classes_slightly_shorter() {
    let circle = [disc([2.0, 0.0], 1.0)];
    let cases: [(&[Ellipse], [f64; 2], [f64; 2]); 2] = [
        (&circle, [0.0, 0.0], [4.0, 0.0]),
        (&static3_wall(), [0.0, 0.0], [4.0, 4.0]),
    ];
    for (ellipses, start, goal) in cases {
        let tangent =
            explore(start, goal, ellipses, &HomotopySettings::default()).expect("tangent");
        let all = HomotopySettings {
            edges: VisibilityEdges::All,
            ..HomotopySettings::default()
        };
        let full = explore(start, goal, ellipses, &all).expect("full");
        assert_eq!(tangent.len(), full.len());
        for t in &tangent {
            let f = full
                .iter()
                .find(|f| same_class(&f.signature, &t.signature, 1.0))
                .expect("class found by both graphs");
            // The full graph has every tangent edge, and chords that cut corners of the node rings.
            assert!(
                f.length <= t.length + 1e-9 && t.length < 1.01 * f.length,
                "{} vs {}",
                f.length,
                t.length
            );
            assert!(min_value_along(f, ellipses) > 1.0);
        }
    }
}

#[test]
fn walled_in_goal_is_no_path() {
    let goal = [10.0, 10.0];
    let ring: Vec<Ellipse> = (0..12)
        .map(|i| {
            let a = 2.0 * PI * i as f64 / 12.0;
            disc([goal[0] + 2.0 * a.cos(), goal[1] + 2.0 * a.sin()], 0.7)
        })
        .collect();
    let err =
        explore([0.0, 0.0], goal, &ring, &HomotopySettings::default()).expect_err("walled in");
    assert!(
        matches!(err, HomotopyError::NoPath { ellipses: 12, .. }),
        "{err}"
    );
    // The same ring walls in the start.
    let err =
        explore(goal, [0.0, 0.0], &ring, &HomotopySettings::default()).expect_err("walled in");
    assert!(matches!(err, HomotopyError::NoPath { .. }), "{err}");
}

#[test]
fn start_or_goal_inside_an_ellipse_is_a_typed_error() {
    let obstacles = [disc([5.0, 5.0], 1.0), disc([0.2, 0.1], 0.5)];
    let err = explore(
        [0.0, 0.0],
        [9.0, 9.0],
        &obstacles,
        &HomotopySettings::default(),
    )
    .expect_err("inside");
    match err {
        HomotopyError::StartInsideObstacle {
            index,
            point,
            value,
        } => {
            assert_eq!(index, 1);
            assert_eq!(point, [0.0, 0.0]);
            assert!(value <= 1.0);
        }
        other => panic!("wrong error: {other}"),
    }
    assert!(err.to_string().contains("ellipse 1"), "{err}");
    let err = explore(
        [9.0, 0.0],
        [5.5, 5.0],
        &obstacles,
        &HomotopySettings::default(),
    )
    .expect_err("inside");
    assert!(
        matches!(err, HomotopyError::GoalInsideObstacle { index: 0, .. }),
        "{err}"
    );
    let err = explore(
        [f64::NAN, 0.0],
        [9.0, 9.0],
        &obstacles,
        &HomotopySettings::default(),
    )
    .expect_err("nan");
    assert!(
        matches!(err, HomotopyError::NonFinite { what: "start", .. }),
        "{err}"
    );
}

#[test]
fn invalid_settings_name_the_field() {
    let bad = |s: HomotopySettings| match explore([0.0, 0.0], [1.0, 0.0], &[], &s) {
        Err(HomotopyError::InvalidSettings { field, .. }) => field,
        other => panic!("expected invalid settings, got {other:?}"),
    };
    let d = HomotopySettings::default();
    assert_eq!(
        bad(HomotopySettings {
            classes: 0,
            ..d.clone()
        }),
        "classes"
    );
    assert_eq!(
        bad(HomotopySettings {
            nodes_per_ellipse: 6,
            ..d.clone()
        }),
        "nodes_per_ellipse"
    );
    assert_eq!(
        bad(HomotopySettings {
            margin: -0.1,
            ..d.clone()
        }),
        "margin"
    );
    assert_eq!(
        bad(HomotopySettings {
            signature_tolerance: 4.0,
            ..d.clone()
        }),
        "signature_tolerance"
    );
    assert_eq!(
        bad(HomotopySettings {
            max_yen_paths: 2,
            ..d
        }),
        "max_yen_paths"
    );
}

/// Anytime: with its deadline already passed the explorer returns the classes found by then
/// — the shortest path's class, the same as without a deadline — and says it stopped; with
/// no deadline it is [`explore`] exactly. Both explorers: the sparse one (50 ellipses) stops
/// between its shortest-path searches, the dense one (forced by `sparse_above`) between
/// Yen's rounds.
#[test]
fn a_passed_deadline_stops_the_enumeration_with_the_shortest_class() {
    let (start, goal) = ([0.0, 0.0], [20.0, 20.0]);
    let mut cuts = [0, 0];
    for seed in [1, 2, 3] {
        let ellipses = fifty_obstacles(seed);
        for (i, sparse_above) in [32, 64].into_iter().enumerate() {
            let settings = HomotopySettings {
                sparse_above,
                ..HomotopySettings::default()
            };
            let full = explore(start, goal, &ellipses, &settings).expect("explore");
            let (same, cut) =
                explore_until(start, goal, &ellipses, &settings, None).expect("explore");
            assert_eq!((&same, cut), (&full, false), "seed {seed}");
            let (early, cut) =
                explore_until(start, goal, &ellipses, &settings, Some(Instant::now()))
                    .expect("explore");
            assert!(!early.is_empty(), "seed {seed}");
            assert_eq!(early[0], full[0], "seed {seed}: the shortest class first");
            if cut {
                cuts[i] += 1;
                assert!(early.len() < settings.classes, "seed {seed}");
            } else {
                assert_eq!(early, full, "seed {seed}");
            }
        }
    }
    assert_eq!(
        cuts[0], 3,
        "the sparse explorer stops after its first class"
    );
    assert!(
        cuts[1] >= 1,
        "Yen's first round did not stop once: {cuts:?}"
    );
}
