//! Homotopy classes among static ellipse obstacles (SPEC §3).
//!
//! A pipeline that returns data:
//!
//! 1. [`VisibilityGraph::build`] — nodes on slightly inflated ellipse boundaries plus start
//!    and goal, edges that meet no ellipse (by default only those tangent to the node rings,
//!    see [`VisibilityEdges`]);
//! 2. Yen's k shortest loopless paths (Yen 1971) on that graph, with more paths than classes
//!    wanted, since most of Yen's paths are near-duplicates of one class;
//! 3. dedupe by the invariant [`winding_angles`] (the per-obstacle form of the H-signature of
//!    Bhattacharya, Kumar and Likhachev), keeping the shortest path of each class.
//!
//! [`explore`] runs the three steps; [`resample`] turns a returned path into `K` equal
//! arc-length steps for an initial control sequence. The maths, the references and the
//! deviations from the paper are in `docs/homotopy.md`.
//!
//! ```
//! use nalgebra::{Matrix2, Vector2};
//! use slap::geometry::Ellipse;
//! use slap::planner::homotopy::{explore, HomotopySettings};
//!
//! let disc = Ellipse::new(Vector2::new(2.0, 0.0), Matrix2::identity());
//! let paths = explore([0.0, 0.0], [4.0, 0.0], &[disc], &HomotopySettings::default())?;
//! assert_eq!(paths.len(), 2); // above and below the disc
//! assert!(paths[0].length <= paths[1].length);
//! # Ok::<(), slap::planner::homotopy::HomotopyError>(())
//! ```

mod resample;
mod signature;
mod sparse;
mod visibility;
mod yen;

use std::f64::consts::TAU;

use nalgebra::Vector2;
use ordered_float::OrderedFloat;

use crate::geometry::Ellipse;
use std::time::Instant;

pub use resample::resample;
pub use signature::{same_class, winding_angles, DEFAULT_SIGNATURE_TOLERANCE};
pub use visibility::{VisibilityEdges, VisibilityGraph};

/// Settings of the homotopy explorer. Defaults in [`HomotopySettings::default`].
#[derive(Debug, Clone, PartialEq)]
pub struct HomotopySettings {
    /// `k`: the most classes to return (count, ≥ 1). Default 3.
    pub classes: usize,
    /// Visibility nodes per ellipse (count). Default 16. With the margin it must satisfy
    /// `(1 + margin)·cos(π/n) > 1`, so that neighbouring nodes of one ellipse see each other.
    pub nodes_per_ellipse: usize,
    /// Relative inflation of the node ellipses (dimensionless, > 0): nodes lie on the ellipse
    /// scaled by `1 + margin` about its centre. Default 0.15.
    pub margin: f64,
    /// Tolerance of [`same_class`] on each winding angle (rad, in `(0, π)`). Default 1.0.
    pub signature_tolerance: f64,
    /// Which visible segments become graph edges. Default [`VisibilityEdges::Tangent`].
    pub edges: VisibilityEdges,
    /// Budget of Yen paths (count, ≥ `classes`): Yen is run with `4k, 8k, …` paths up to this
    /// cap until `k` distinct classes are found or the graph has no more paths. Default 256.
    pub max_yen_paths: usize,
    /// With more ellipses than this (count), the sparse explorer runs instead (a tangent
    /// graph with local edges and penalised shortest paths, see `docs/homotopy.md`).
    /// Default 32.
    pub sparse_above: usize,
    /// Sparse explorer: ring nodes are joined to ring nodes within this many median ring
    /// diameters (dimensionless, > 0). Default 2.5.
    pub sparse_reach: f64,
    /// Sparse explorer: shortest-path searches at most (count, ≥ 1). Default 12.
    pub sparse_tries: usize,
}

impl Default for HomotopySettings {
    fn default() -> Self {
        Self {
            classes: 3,
            nodes_per_ellipse: 16,
            margin: 0.15,
            signature_tolerance: DEFAULT_SIGNATURE_TOLERANCE,
            edges: VisibilityEdges::Tangent,
            max_yen_paths: 256,
            sparse_above: 32,
            sparse_reach: 2.5,
            sparse_tries: 12,
        }
    }
}

impl HomotopySettings {
    /// Checks every field against its documented range.
    ///
    /// # Errors
    /// [`HomotopyError::InvalidSettings`] naming the first offending field.
    pub fn validate(&self) -> Result<(), HomotopyError> {
        let invalid = |field: &'static str, reason: String| {
            Err(HomotopyError::InvalidSettings { field, reason })
        };
        if self.classes == 0 {
            return invalid("classes", "must be at least 1".into());
        }
        if !(self.margin.is_finite() && self.margin > 0.0) {
            return invalid(
                "margin",
                format!("must be finite and > 0, got {}", self.margin),
            );
        }
        let n = self.nodes_per_ellipse;
        if n < 3 || (1.0 + self.margin) * (std::f64::consts::PI / n as f64).cos() <= 1.0 {
            return invalid(
                "nodes_per_ellipse",
                format!(
                    "{n} nodes with margin {}: neighbouring nodes would not see each other, \
                     need (1 + margin)·cos(π/n) > 1",
                    self.margin
                ),
            );
        }
        let tol = self.signature_tolerance;
        if !(tol > 0.0 && tol < std::f64::consts::PI) {
            return invalid(
                "signature_tolerance",
                format!("must lie in (0, π) rad, got {tol}"),
            );
        }
        if self.max_yen_paths < self.classes {
            return invalid(
                "max_yen_paths",
                format!(
                    "must be at least classes = {}, got {}",
                    self.classes, self.max_yen_paths
                ),
            );
        }
        Ok(())
    }
}

/// The shortest path found in one homotopy class.
#[derive(Debug, Clone, PartialEq)]
pub struct HomotopyPath {
    /// Polyline from start to goal (m); every segment meets no ellipse.
    pub points: Vec<[f64; 2]>,
    /// Euclidean length of the polyline (m).
    pub length: f64,
    /// Winding angle about each ellipse centre, in the order of the ellipses (rad); see
    /// [`winding_angles`].
    pub signature: Vec<f64>,
}

/// Why [`explore`] could not return paths.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HomotopyError {
    /// The start lies inside or on an ellipse.
    #[error("start ({}, {}) lies inside ellipse {index} (r = (x − c)ᵀP(x − c) = {value:.6} ≤ 1)", point[0], point[1])]
    StartInsideObstacle {
        /// The start (m).
        point: [f64; 2],
        /// Index of the ellipse in the input slice.
        index: usize,
        /// `r(start)` for that ellipse (≤ 1).
        value: f64,
    },
    /// The goal lies inside or on an ellipse.
    #[error("goal ({}, {}) lies inside ellipse {index} (r = (x − c)ᵀP(x − c) = {value:.6} ≤ 1)", point[0], point[1])]
    GoalInsideObstacle {
        /// The goal (m).
        point: [f64; 2],
        /// Index of the ellipse in the input slice.
        index: usize,
        /// `r(goal)` for that ellipse (≤ 1).
        value: f64,
    },
    /// The start or the goal is not finite.
    #[error("{what} ({}, {}) is not finite", point[0], point[1])]
    NonFinite {
        /// `"start"` or `"goal"`.
        what: &'static str,
        /// The offending point.
        point: [f64; 2],
    },
    /// The visibility graph does not connect start and goal: one of them is walled in.
    #[error(
        "no collision-free path from start to goal among {ellipses} ellipses \
         ({nodes} visibility nodes, {edges} edges): one of them is walled in"
    )]
    NoPath {
        /// Number of obstacle ellipses.
        ellipses: usize,
        /// Nodes of the visibility graph.
        nodes: usize,
        /// Edges of the visibility graph.
        edges: usize,
    },
    /// A settings field is out of range.
    #[error("homotopy settings: `{field}` {reason}")]
    InvalidSettings {
        /// The field name.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
}

/// Up to `settings.classes` shortest paths from `start` to `goal` (m) in distinct homotopy
/// classes among `ellipses`, shortest first.
///
/// Yen's algorithm is run on the [`VisibilityGraph`] with `k' = 4k, 8k, …` paths, capped at
/// `settings.max_yen_paths`, until `k` distinct classes are found or the graph has no more
/// loopless paths; each Yen path is compared by [`same_class`] with the classes kept so far,
/// and since Yen returns paths by increasing length the first of each class is its shortest.
/// Fewer than `k` paths come back when fewer classes exist or the budget runs out.
///
/// A path that winds a full turn or more (`|w| ≥ 2π`) about some ellipse centre is dropped:
/// it loops around an obstacle, which no useful initial guess does. Without this rule the
/// number of classes is infinite even for one obstacle (one more loop each).
///
/// # Errors
/// [`HomotopyError::InvalidSettings`], [`HomotopyError::NonFinite`],
/// [`HomotopyError::StartInsideObstacle`] / [`HomotopyError::GoalInsideObstacle`] (naming the
/// first ellipse that contains the point), and [`HomotopyError::NoPath`] when the graph does not
/// connect start and goal. With [`VisibilityEdges::Tangent`] the full graph is tried before
/// reporting [`HomotopyError::NoPath`].
pub fn explore(
    start: [f64; 2],
    goal: [f64; 2],
    ellipses: &[Ellipse],
    settings: &HomotopySettings,
) -> Result<Vec<HomotopyPath>, HomotopyError> {
    explore_until(start, goal, ellipses, settings, None).map(|(paths, _)| paths)
}

/// [`explore`], anytime: once the `deadline` has passed, or the next round of Yen's
/// enumeration (which takes about twice the last) would pass it, the classes found so far
/// are returned (at least one: the shortest path's, which the first round always has), with
/// `true` saying the enumeration was stopped. The sparse explorer checks between its
/// shortest-path searches. `None`: [`explore`] (the result is the same bit for bit).
///
/// # Errors
/// As [`explore`].
pub fn explore_until(
    start: [f64; 2],
    goal: [f64; 2],
    ellipses: &[Ellipse],
    settings: &HomotopySettings,
    deadline: Option<Instant>,
) -> Result<(Vec<HomotopyPath>, bool), HomotopyError> {
    settings.validate()?;
    for (what, point) in [("start", start), ("goal", goal)] {
        if !point.iter().all(|v| v.is_finite()) {
            return Err(HomotopyError::NonFinite { what, point });
        }
        let inside = ellipses
            .iter()
            .enumerate()
            .map(|(index, e)| (index, e.value(&Vector2::from(point))))
            .find(|&(_, value)| value <= 1.0);
        if let Some((index, value)) = inside {
            return Err(if what == "start" {
                HomotopyError::StartInsideObstacle {
                    point,
                    index,
                    value,
                }
            } else {
                HomotopyError::GoalInsideObstacle {
                    point,
                    index,
                    value,
                }
            });
        }
    }

    let centres: Vec<[f64; 2]> = ellipses.iter().map(|e| [e.center.x, e.center.y]).collect();
    if ellipses.len() > settings.sparse_above {
        return explore_sparse(start, goal, ellipses, &centres, settings, deadline);
    }
    let build = |edges| {
        VisibilityGraph::build(
            start,
            goal,
            ellipses,
            settings.nodes_per_ellipse,
            settings.margin,
            edges,
        )
    };
    let mut graph = build(settings.edges);
    let (mut classes, mut cut) = search(&graph, &centres, settings, deadline);
    if classes.is_empty() && settings.edges == VisibilityEdges::Tangent {
        // The tangent graph can in principle miss a connection that the full graph has
        // (a gap whose ring edges are blocked); only call it walled in if both agree.
        graph = build(VisibilityEdges::All);
        (classes, cut) = search(&graph, &centres, settings, deadline);
    }
    if classes.is_empty() {
        return Err(HomotopyError::NoPath {
            ellipses: ellipses.len(),
            nodes: graph.nodes().len(),
            edges: graph.edge_count(),
        });
    }
    Ok((classes, cut))
}

/// The explorer for many ellipses (`sparse.rs`): the sparse tangent graph, then up to
/// `sparse_tries` shortest paths, each with the corridors of the paths before it made dearer;
/// the reach doubles (up to the whole map) while the graph does not connect start and goal.
fn explore_sparse(
    start: [f64; 2],
    goal: [f64; 2],
    ellipses: &[Ellipse],
    centres: &[[f64; 2]],
    settings: &HomotopySettings,
    deadline: Option<Instant>,
) -> Result<(Vec<HomotopyPath>, bool), HomotopyError> {
    let mut diameters: Vec<f64> = ellipses
        .iter()
        .map(|e| 2.0 * (1.0 + settings.margin) * e.axes().semi_major)
        .collect();
    diameters.sort_by(f64::total_cmp);
    let median = diameters.get(diameters.len() / 2).copied().unwrap_or(1.0);
    let (mut lo, mut hi) = (start, start);
    for p in centres.iter().chain([&goal]) {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let span =
        (hi[0] - lo[0]).hypot(hi[1] - lo[1]) + 2.0 * diameters.last().copied().unwrap_or(0.0);
    let mut reach = settings.sparse_reach * median;
    loop {
        let graph = VisibilityGraph::build_sparse(
            start,
            goal,
            ellipses,
            settings.nodes_per_ellipse,
            settings.margin,
            reach,
        );
        let (classes, cut) = penalised_search(&graph, centres, median, settings, deadline);
        if !classes.is_empty() {
            return Ok((classes, cut));
        }
        if reach >= span {
            return Err(HomotopyError::NoPath {
                ellipses: ellipses.len(),
                nodes: graph.nodes().len(),
                edges: graph.edge_count(),
            });
        }
        reach = (2.0 * reach).min(span);
    }
}

/// Shortest paths with growing penalties on the corridors (half-width `corridor`, m) of the
/// paths found so far; the distinct loop-free classes among them, shortest first.
fn penalised_search(
    graph: &VisibilityGraph,
    centres: &[[f64; 2]],
    corridor: f64,
    settings: &HomotopySettings,
    deadline: Option<Instant>,
) -> (Vec<HomotopyPath>, bool) {
    let nodes = graph.nodes();
    let adjacency: Vec<Vec<(usize, f64)>> = (0..nodes.len())
        .map(|i| graph.neighbours(i).to_vec())
        .collect();
    let points: Vec<Vector2<f64>> = nodes.iter().map(|p| Vector2::from(*p)).collect();
    let grid = sparse::PointGrid::new(&points, corridor);
    let mut penalty = vec![0.0; nodes.len()];
    let mut classes: Vec<HomotopyPath> = Vec::new();
    let mut near = Vec::new();
    let mut cut = false;
    for _ in 0..settings.sparse_tries.max(1) {
        if !classes.is_empty() && deadline.is_some_and(|d| Instant::now() >= d) {
            cut = true;
            break;
        }
        let Some(path) = sparse::shortest_path(
            &adjacency,
            &penalty,
            VisibilityGraph::START,
            VisibilityGraph::GOAL,
        ) else {
            break;
        };
        let pts: Vec<[f64; 2]> = path.iter().map(|&i| nodes[i]).collect();
        let signature = winding_angles(&pts, centres);
        let new_class = signature.iter().all(|w| w.abs() < TAU)
            && !classes
                .iter()
                .any(|c| same_class(&c.signature, &signature, settings.signature_tolerance));
        if new_class {
            let length = pts
                .windows(2)
                .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
                .sum();
            classes.push(HomotopyPath {
                points: pts.clone(),
                length,
                signature,
            });
            if classes.len() == settings.classes {
                break;
            }
        }
        // Make the corridor of this path dearer.
        for w in path.windows(2) {
            let (a, b) = (points[w[0]], points[w[1]]);
            let mid = (a + b) * 0.5;
            grid.near(&mid, 0.5 * (b - a).norm() + corridor, &mut near);
            for &j in &near {
                let p = points[j];
                let d = b - a;
                let len2 = d.norm_squared();
                let s = if len2 > 0.0 {
                    ((p - a).dot(&d) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                if (a + d * s - p).norm() <= corridor {
                    penalty[j] += 1.0;
                }
            }
        }
        penalty[VisibilityGraph::GOAL] = 0.0;
    }
    classes.sort_by(|a, b| a.length.total_cmp(&b.length));
    (classes, cut)
}

/// Yen with a growing number of paths (`4k, 8k, …` up to the cap) until `k` classes are
/// found or the graph is exhausted. Empty when the graph does not connect start and goal.
/// With a `deadline`, the classes found so far (`true`: stopped) once the next round, about
/// twice the last one's time, would end after it. The rounds share one resumable
/// enumeration ([`yen::Yen`]): each finds only the paths the last did not have.
fn search(
    graph: &VisibilityGraph,
    centres: &[[f64; 2]],
    settings: &HomotopySettings,
    deadline: Option<Instant>,
) -> (Vec<HomotopyPath>, bool) {
    let k = settings.classes;
    let mut budget = k.saturating_mul(4).min(settings.max_yen_paths);
    // One enumeration for every round: a round continues the last one's paths.
    let mut paths = yen::Yen::new(graph);
    loop {
        let began = Instant::now();
        let found = paths.shortest(budget);
        let exhausted = found.len() < budget;
        let classes = distinct_classes(graph, centres, &found, settings);
        if classes.len() >= k || exhausted || budget >= settings.max_yen_paths {
            return (classes, false);
        }
        if let Some(d) = deadline {
            let now = Instant::now();
            if !classes.is_empty() && now + 2 * now.duration_since(began) >= d {
                return (classes, true);
            }
        }
        budget = budget.saturating_mul(2).min(settings.max_yen_paths);
    }
}

/// The shortest path of each distinct class among Yen's `found` paths (sorted by length), at
/// most `settings.classes` of them, skipping paths that loop around an obstacle.
fn distinct_classes(
    graph: &VisibilityGraph,
    centres: &[[f64; 2]],
    found: &[(Vec<usize>, OrderedFloat<f64>)],
    settings: &HomotopySettings,
) -> Vec<HomotopyPath> {
    let mut classes: Vec<HomotopyPath> = Vec::new();
    for (nodes, _) in found {
        let points: Vec<[f64; 2]> = nodes.iter().map(|&i| graph.nodes()[i]).collect();
        let signature = winding_angles(&points, centres);
        if signature.iter().any(|w| w.abs() >= TAU) {
            continue;
        }
        if classes
            .iter()
            .any(|c| same_class(&c.signature, &signature, settings.signature_tolerance))
        {
            continue;
        }
        let length = points
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        classes.push(HomotopyPath {
            points,
            length,
            signature,
        });
        if classes.len() == settings.classes {
            break;
        }
    }
    classes
}
