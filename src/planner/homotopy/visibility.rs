//! Visibility graph over obstacle ellipses (SPEC §3, homotopy classes).
//!
//! Nodes are the start, the goal and `nodes_per_ellipse` points on each ellipse scaled by
//! `1 + margin` about its centre. Two nodes are joined when the closed straight segment between
//! them meets **no** original (unscaled) ellipse — the node's own ellipse included. The paper
//! skips the node's own ellipse, which lets a chord between two nodes of one ellipse cut
//! through that ellipse; this graph checks every ellipse, so every edge is collision-free.

use nalgebra::Vector2;

use crate::geometry::Ellipse;

/// A visibility graph: node positions and an undirected adjacency with Euclidean costs.
///
/// Node [`VisibilityGraph::START`] is the start, [`VisibilityGraph::GOAL`] the goal; the other
/// nodes lie on inflated ellipse boundaries. Boundary nodes that fall inside (or on) any
/// original ellipse are dropped, so every node is in free space.
#[derive(Debug, Clone, PartialEq)]
pub struct VisibilityGraph {
    nodes: Vec<[f64; 2]>,
    adjacency: Vec<Vec<(usize, f64)>>,
}

/// Which visible segments become edges.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VisibilityEdges {
    /// Every visible segment: the plain visibility graph. `O(n²)` edges, and Yen's
    /// algorithm drowns in near-duplicate paths of one class (measured: 256 paths, one class,
    /// 10 s among 50 obstacles).
    All,
    /// Only visible segments that are tangent at each boundary end (the reduced visibility
    /// graph): at a boundary node, both neighbours of the node on its own ellipse's node ring
    /// lie on one side of the segment's line (or on it). Ring edges between neighbours are
    /// always tangent. Shortest paths around the convex node polygons use only such segments
    /// (Lozano-Pérez and Wesley 1979; Latombe 1991, ch. 4), so this keeps one taut path per
    /// class and drops the chords and zig-zags that make near-duplicates.
    #[default]
    Tangent,
}

/// Where a node comes from: the start/goal, or node `slot` of ellipse `ellipse`'s ring.
#[derive(Clone, Copy)]
enum Origin {
    Endpoint,
    Ring { ellipse: usize, slot: usize },
}

/// Precomputed data for the segment test against one ellipse: a bounding circle for a cheap
/// rejection before the exact quadratic test.
struct Blocker {
    ellipse: Ellipse,
    radius: f64,
}

impl Blocker {
    fn new(ellipse: &Ellipse) -> Self {
        Self {
            ellipse: *ellipse,
            radius: ellipse.axes().semi_major,
        }
    }

    /// Does the closed segment `a→b` meet the closed ellipse?
    fn blocks(&self, a: &Vector2<f64>, b: &Vector2<f64>) -> bool {
        let d = b - a;
        let len2 = d.norm_squared();
        let s = if len2 > 0.0 {
            ((self.ellipse.center - a).dot(&d) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let closest = a + d * s;
        if (closest - self.ellipse.center).norm() > self.radius * (1.0 + 1e-9) {
            return false;
        }
        self.ellipse.segment_intersects(a, b)
    }
}

impl VisibilityGraph {
    /// Index of the start node.
    pub const START: usize = 0;
    /// Index of the goal node.
    pub const GOAL: usize = 1;

    /// Builds the graph.
    ///
    /// * `start`, `goal` — positions (m); the caller checks that they are in free space.
    /// * `ellipses` — the obstacles `{x : (x − c)ᵀ P (x − c) ≤ 1}`.
    /// * `nodes_per_ellipse` — boundary nodes per ellipse, equally spaced in the ellipse's
    ///   parameter angle (so equally spaced in angle after mapping the ellipse to a circle).
    /// * `margin` — the boundary is the ellipse scaled by `1 + margin` (dimensionless).
    /// * `edges` — all visible segments or only the tangent ones, see [`VisibilityEdges`].
    ///
    /// Cost O(n² m) for `n` nodes and `m` ellipses, with a bounding-circle rejection before
    /// each exact segment test.
    pub fn build(
        start: [f64; 2],
        goal: [f64; 2],
        ellipses: &[Ellipse],
        nodes_per_ellipse: usize,
        margin: f64,
        edges: VisibilityEdges,
    ) -> Self {
        let blockers: Vec<Blocker> = ellipses.iter().map(Blocker::new).collect();
        let scale = 1.0 + margin;
        let rings: Vec<Vec<Vector2<f64>>> = ellipses
            .iter()
            .map(|e| {
                (0..nodes_per_ellipse)
                    .map(|j| {
                        e.boundary_point(
                            std::f64::consts::TAU * j as f64 / nodes_per_ellipse as f64,
                            scale,
                        )
                    })
                    .collect()
            })
            .collect();
        let mut points: Vec<Vector2<f64>> = vec![Vector2::from(start), Vector2::from(goal)];
        let mut origins = vec![Origin::Endpoint; 2];
        for (ellipse, ring) in rings.iter().enumerate() {
            for (slot, p) in ring.iter().enumerate() {
                let free =
                    p.iter().all(|v| v.is_finite()) && ellipses.iter().all(|e| e.value(p) > 1.0);
                if free {
                    points.push(*p);
                    origins.push(Origin::Ring { ellipse, slot });
                }
            }
        }
        // Is the line through `at` in direction `d` a supporting line of `at`'s node ring?
        let tangent_at = |origin: Origin, at: &Vector2<f64>, d: &Vector2<f64>| match origin {
            Origin::Endpoint => true,
            Origin::Ring { ellipse, slot } => {
                let ring = &rings[ellipse];
                let n = ring.len();
                let side = |q: &Vector2<f64>| d.perp(&(q - at));
                side(&ring[(slot + n - 1) % n]) * side(&ring[(slot + 1) % n]) >= 0.0
            }
        };
        let mut adjacency = vec![Vec::new(); points.len()];
        for i in 0..points.len() {
            for j in (i + 1)..points.len() {
                let (a, b) = (&points[i], &points[j]);
                let d = b - a;
                if edges == VisibilityEdges::Tangent
                    && !(tangent_at(origins[i], a, &d) && tangent_at(origins[j], b, &d))
                {
                    continue;
                }
                if blockers.iter().any(|blocker| blocker.blocks(a, b)) {
                    continue;
                }
                let cost = d.norm();
                adjacency[i].push((j, cost));
                adjacency[j].push((i, cost));
            }
        }
        Self {
            nodes: points.iter().map(|p| [p.x, p.y]).collect(),
            adjacency,
        }
    }

    /// The sparse tangent graph for many ellipses (`super::sparse`): ring nodes joined only
    /// to ring nodes within `reach` (m), the start and the goal to every node they see,
    /// segment tests through a grid over the ellipses. Every edge is tangent at its ring
    /// ends and meets no ellipse, as in [`VisibilityGraph::build`].
    pub fn build_sparse(
        start: [f64; 2],
        goal: [f64; 2],
        ellipses: &[Ellipse],
        nodes_per_ellipse: usize,
        margin: f64,
        reach: f64,
    ) -> Self {
        let index = super::sparse::EllipseIndex::new(ellipses);
        let scale = 1.0 + margin;
        let rings: Vec<Vec<Vector2<f64>>> = ellipses
            .iter()
            .map(|e| {
                (0..nodes_per_ellipse)
                    .map(|j| {
                        e.boundary_point(
                            std::f64::consts::TAU * j as f64 / nodes_per_ellipse as f64,
                            scale,
                        )
                    })
                    .collect()
            })
            .collect();
        let mut points: Vec<Vector2<f64>> = vec![Vector2::from(start), Vector2::from(goal)];
        let mut origins = vec![Origin::Endpoint; 2];
        let mut seen = Vec::new();
        for (ellipse, ring) in rings.iter().enumerate() {
            for (slot, p) in ring.iter().enumerate() {
                // Inside another ellipse? A zero-length segment test through the index.
                let free = p.iter().all(|v| v.is_finite()) && !index.blocks(p, p, &mut seen);
                if free {
                    points.push(*p);
                    origins.push(Origin::Ring { ellipse, slot });
                }
            }
        }
        let tangent_at = |origin: Origin, at: &Vector2<f64>, d: &Vector2<f64>| match origin {
            Origin::Endpoint => true,
            Origin::Ring { ellipse, slot } => {
                let ring = &rings[ellipse];
                let n = ring.len();
                let side = |q: &Vector2<f64>| d.perp(&(q - at));
                side(&ring[(slot + n - 1) % n]) * side(&ring[(slot + 1) % n]) >= 0.0
            }
        };
        let grid = super::sparse::PointGrid::new(&points, reach);
        let mut adjacency = vec![Vec::new(); points.len()];
        let mut near = Vec::new();
        let connect =
            |i: usize, j: usize, adjacency: &mut Vec<Vec<(usize, f64)>>, seen: &mut Vec<u32>| {
                let (a, b) = (&points[i], &points[j]);
                let d = b - a;
                if !(tangent_at(origins[i], a, &d) && tangent_at(origins[j], b, &d)) {
                    return;
                }
                if index.blocks(a, b, seen) {
                    return;
                }
                let cost = d.norm();
                adjacency[i].push((j, cost));
                adjacency[j].push((i, cost));
            };
        // The start and the goal see every node (and each other).
        for i in [Self::START, Self::GOAL] {
            for j in (i + 1)..points.len() {
                connect(i, j, &mut adjacency, &mut seen);
            }
        }
        for i in 2..points.len() {
            grid.near(&points[i], reach, &mut near);
            for &j in near.iter() {
                if j > i && (points[j] - points[i]).norm() <= reach {
                    connect(i, j, &mut adjacency, &mut seen);
                }
            }
        }
        Self {
            nodes: points.iter().map(|p| [p.x, p.y]).collect(),
            adjacency,
        }
    }

    /// Node positions (m), indexed as in [`VisibilityGraph::neighbours`].
    pub fn nodes(&self) -> &[[f64; 2]] {
        &self.nodes
    }

    /// Neighbours of node `i` with the edge length (m); empty for an unknown index.
    pub fn neighbours(&self, i: usize) -> &[(usize, f64)] {
        self.adjacency.get(i).map_or(&[], Vec::as_slice)
    }

    /// Number of undirected edges.
    pub fn edge_count(&self) -> usize {
        self.adjacency.iter().map(Vec::len).sum::<usize>() / 2
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix2;

    #[test]
    fn every_edge_is_collision_free_and_own_ellipse_is_checked() {
        let e = Ellipse::new(Vector2::new(0.0, 0.0), Matrix2::new(1.0, 0.0, 0.0, 4.0));
        let g = VisibilityGraph::build(
            [-3.0, 0.0],
            [3.0, 0.0],
            &[e],
            16,
            0.15,
            VisibilityEdges::All,
        );
        assert_eq!(g.nodes().len(), 18);
        // The direct segment crosses the ellipse.
        assert!(g
            .neighbours(VisibilityGraph::START)
            .iter()
            .all(|&(j, _)| j != VisibilityGraph::GOAL));
        // Opposite boundary nodes (a chord through the own ellipse) are not joined.
        let opposite = 2 + 8;
        assert!(g.neighbours(2).iter().all(|&(j, _)| j != opposite));
        // Adjacent boundary nodes are joined.
        assert!(g.neighbours(2).iter().any(|&(j, _)| j == 3));
        for i in 0..g.nodes().len() {
            for &(j, c) in g.neighbours(i) {
                let (a, b) = (Vector2::from(g.nodes()[i]), Vector2::from(g.nodes()[j]));
                assert!(!e.segment_intersects(&a, &b));
                assert!(((b - a).norm() - c).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn nodes_inside_another_ellipse_are_dropped() {
        let a = Ellipse::new(Vector2::new(0.0, 0.0), Matrix2::identity());
        let b = Ellipse::new(Vector2::new(1.0, 0.0), Matrix2::identity());
        let g = VisibilityGraph::build(
            [-5.0, 0.0],
            [5.0, 0.0],
            &[a, b],
            16,
            0.15,
            VisibilityEdges::Tangent,
        );
        assert!(g.nodes().len() < 2 + 32);
        for p in g.nodes() {
            let p = Vector2::from(*p);
            assert!(a.value(&p) > 1.0 && b.value(&p) > 1.0);
        }
    }
}
