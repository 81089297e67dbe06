//! The explorer for maps with many obstacles: a sparse tangent visibility graph built with
//! spatial indices, and distinct classes by penalised shortest paths instead of Yen.
//!
//! With `n` ellipses the full visibility graph has `O(n²)` candidate edges, each tested
//! against `n` ellipses, and Yen's paths are near-duplicates of one class (`docs/homotopy.md`).
//! Here:
//!
//! - ring nodes are joined only to ring nodes within `reach` (a few ellipse diameters; a
//!   longer free segment is a chain of shorter ones through the ring nodes it passes, the same
//!   class and a little longer), found in a uniform grid of nodes; the start and the goal are
//!   joined to every node they see;
//! - a segment is tested only against the ellipses whose bounding boxes share a grid cell with
//!   it (a uniform grid over the ellipses, walked cell by cell along the segment);
//! - classes: Dijkstra's shortest path, then repeatedly the shortest path with the edges into
//!   nodes near the paths found so far made dearer (the corridor of a found path costs
//!   `1 + penalty` times its length), which pushes the next path to another side of some
//!   obstacle; every path is kept only if its winding vector is new and loop-free, and its
//!   reported length is the true one. At most `tries` searches run.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use nalgebra::Vector2;
use ordered_float::OrderedFloat;

use crate::geometry::Ellipse;

/// A uniform grid over ellipse bounding boxes for segment tests.
pub(crate) struct EllipseIndex<'a> {
    ellipses: &'a [Ellipse],
    radius: Vec<f64>,
    origin: [f64; 2],
    cell: f64,
    cols: usize,
    rows: usize,
    cells: Vec<Vec<u32>>,
}

impl<'a> EllipseIndex<'a> {
    pub(crate) fn new(ellipses: &'a [Ellipse]) -> Self {
        let radius: Vec<f64> = ellipses.iter().map(|e| e.axes().semi_major).collect();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for (e, r) in ellipses.iter().zip(&radius) {
            for k in 0..2 {
                lo[k] = lo[k].min(e.center[k] - r);
                hi[k] = hi[k].max(e.center[k] + r);
            }
        }
        let mut sizes: Vec<f64> = radius.iter().map(|r| 2.0 * r).collect();
        sizes.sort_by(f64::total_cmp);
        let median = sizes.get(sizes.len() / 2).copied().unwrap_or(1.0).max(1e-6);
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-6);
        // Cells about two median diameters, at most 512 per side.
        let cell = (2.0 * median).max(span / 512.0);
        let cols = ((hi[0] - lo[0]) / cell).ceil().max(1.0) as usize;
        let rows = ((hi[1] - lo[1]) / cell).ceil().max(1.0) as usize;
        let mut cells = vec![Vec::new(); cols * rows];
        for (i, (e, r)) in ellipses.iter().zip(&radius).enumerate() {
            let c0 = (((e.center.x - r - lo[0]) / cell).floor().max(0.0) as usize).min(cols - 1);
            let c1 = (((e.center.x + r - lo[0]) / cell).floor().max(0.0) as usize).min(cols - 1);
            let r0 = (((e.center.y - r - lo[1]) / cell).floor().max(0.0) as usize).min(rows - 1);
            let r1 = (((e.center.y + r - lo[1]) / cell).floor().max(0.0) as usize).min(rows - 1);
            for row in r0..=r1 {
                for col in c0..=c1 {
                    cells[row * cols + col].push(i as u32);
                }
            }
        }
        Self {
            ellipses,
            radius,
            origin: lo,
            cell,
            cols,
            rows,
            cells,
        }
    }

    /// Does the closed segment `a → b` meet an ellipse? Walks the grid cells the segment
    /// crosses (Amanatides–Woo) and tests the ellipses listed there exactly.
    pub(crate) fn blocks(&self, a: &Vector2<f64>, b: &Vector2<f64>, seen: &mut Vec<u32>) -> bool {
        seen.clear();
        let test = |i: u32, seen: &mut Vec<u32>| -> bool {
            if seen.contains(&i) {
                return false;
            }
            seen.push(i);
            let e = &self.ellipses[i as usize];
            let d = b - a;
            let len2 = d.norm_squared();
            let s = if len2 > 0.0 {
                ((e.center - a).dot(&d) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            if (a + d * s - e.center).norm() > self.radius[i as usize] * (1.0 + 1e-9) {
                return false;
            }
            e.segment_intersects(a, b)
        };
        // Clip the segment to the grid's box; outside it there are no ellipses.
        let (lo, hi) = (
            Vector2::new(self.origin[0], self.origin[1]),
            Vector2::new(
                self.origin[0] + self.cols as f64 * self.cell,
                self.origin[1] + self.rows as f64 * self.cell,
            ),
        );
        let d = b - a;
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for k in 0..2 {
            if d[k].abs() < 1e-300 {
                if a[k] < lo[k] || a[k] > hi[k] {
                    return false;
                }
            } else {
                let (u, v) = ((lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]);
                t0 = t0.max(u.min(v));
                t1 = t1.min(u.max(v));
            }
        }
        if t0 > t1 {
            return false;
        }
        let p = a + d * t0;
        let q = a + d * t1;
        let cell_of = |p: &Vector2<f64>| -> (i64, i64) {
            (
                (((p.x - lo.x) / self.cell).floor() as i64).clamp(0, self.cols as i64 - 1),
                (((p.y - lo.y) / self.cell).floor() as i64).clamp(0, self.rows as i64 - 1),
            )
        };
        let (mut cx, mut cy) = cell_of(&p);
        let (ex, ey) = cell_of(&q);
        let step_x: i64 = if d.x > 0.0 { 1 } else { -1 };
        let step_y: i64 = if d.y > 0.0 { 1 } else { -1 };
        let next_boundary =
            |c: i64, step: i64, o: f64| o + (c + i64::from(step > 0)) as f64 * self.cell;
        let mut t_max_x = if d.x.abs() > 1e-300 {
            (next_boundary(cx, step_x, lo.x) - a.x) / d.x
        } else {
            f64::INFINITY
        };
        let mut t_max_y = if d.y.abs() > 1e-300 {
            (next_boundary(cy, step_y, lo.y) - a.y) / d.y
        } else {
            f64::INFINITY
        };
        let t_dx = if d.x.abs() > 1e-300 {
            self.cell / d.x.abs()
        } else {
            f64::INFINITY
        };
        let t_dy = if d.y.abs() > 1e-300 {
            self.cell / d.y.abs()
        } else {
            f64::INFINITY
        };
        let limit = self.cols + self.rows + 2;
        for _ in 0..limit {
            let idx = cy as usize * self.cols + cx as usize;
            if self.cells[idx].iter().any(|&i| test(i, seen)) {
                return true;
            }
            if cx == ex && cy == ey {
                break;
            }
            if t_max_x < t_max_y {
                cx += step_x;
                t_max_x += t_dx;
            } else {
                cy += step_y;
                t_max_y += t_dy;
            }
            if cx < 0 || cy < 0 || cx >= self.cols as i64 || cy >= self.rows as i64 {
                break;
            }
        }
        false
    }
}

/// A uniform grid of points for radius queries.
pub(crate) struct PointGrid {
    origin: [f64; 2],
    cell: f64,
    cols: i64,
    rows: i64,
    cells: Vec<Vec<usize>>,
}

impl PointGrid {
    pub(crate) fn new(points: &[Vector2<f64>], cell: f64) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in points {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let cell = cell
            .max((hi[0] - lo[0]).max(hi[1] - lo[1]) / 2048.0)
            .max(1e-9);
        let cols = (((hi[0] - lo[0]) / cell).floor() as i64 + 1).max(1);
        let rows = (((hi[1] - lo[1]) / cell).floor() as i64 + 1).max(1);
        let mut cells = vec![Vec::new(); (cols * rows) as usize];
        for (i, p) in points.iter().enumerate() {
            let (c, r) = (
                ((p.x - lo[0]) / cell).floor() as i64,
                ((p.y - lo[1]) / cell).floor() as i64,
            );
            cells[(r * cols + c) as usize].push(i);
        }
        Self {
            origin: lo,
            cell,
            cols,
            rows,
            cells,
        }
    }

    /// Indices of points in the cells within `radius` of `p` (a superset of the points within
    /// `radius`).
    pub(crate) fn near(&self, p: &Vector2<f64>, radius: f64, out: &mut Vec<usize>) {
        out.clear();
        let k = (radius / self.cell).ceil() as i64;
        let c = ((p.x - self.origin[0]) / self.cell).floor() as i64;
        let r = ((p.y - self.origin[1]) / self.cell).floor() as i64;
        for row in (r - k).max(0)..=(r + k).min(self.rows - 1) {
            for col in (c - k).max(0)..=(c + k).min(self.cols - 1) {
                out.extend_from_slice(&self.cells[(row * self.cols + col) as usize]);
            }
        }
    }
}

/// Dijkstra from `from` to `to` over `adjacency` with each edge into node `j` costing
/// `length · (1 + penalty[j])`; the node sequence, or `None` if `to` is unreachable.
pub(crate) fn shortest_path(
    adjacency: &[Vec<(usize, f64)>],
    penalty: &[f64],
    from: usize,
    to: usize,
) -> Option<Vec<usize>> {
    let n = adjacency.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut prev = vec![usize::MAX; n];
    let mut heap = BinaryHeap::new();
    dist[from] = 0.0;
    heap.push(Reverse((OrderedFloat(0.0), from)));
    while let Some(Reverse((OrderedFloat(d), u))) = heap.pop() {
        if d > dist[u] {
            continue;
        }
        if u == to {
            break;
        }
        for &(v, c) in &adjacency[u] {
            let nd = d + c * (1.0 + penalty[v]);
            if nd < dist[v] {
                dist[v] = nd;
                prev[v] = u;
                heap.push(Reverse((OrderedFloat(nd), v)));
            }
        }
    }
    if !dist[to].is_finite() {
        return None;
    }
    let mut path = vec![to];
    let mut v = to;
    while v != from {
        v = prev[v];
        if v == usize::MAX {
            return None;
        }
        path.push(v);
    }
    path.reverse();
    Some(path)
}
