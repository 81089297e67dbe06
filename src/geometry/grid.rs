//! Occupancy grids to convex obstacle pieces: connected components, their exact cell
//! contours, a simplification that only grows an obstacle (by at most a stated tolerance),
//! and a convex decomposition with holes.
//!
//! ```text
//! cells ──close diagonal pinches──▶ 4-connected components ──▶ boundary rings (outer CCW,
//! holes CW, occupied always on the left) ──one-sided Douglas–Peucker, tolerance τ──▶ rings
//! that enclose every occupied cell and stay within τ of it ──▶ convex_pieces (ear cut +
//! Hertel–Mehlhorn) per component
//! ```
//!
//! The maths and the guarantees are in `docs/geometry.md` ("Maps").

use std::collections::HashMap;

use super::decompose::{convex_pieces, ring_area};
use super::hull::orient;
use super::polygon::segments_intersect;
use super::GeometryError;

/// A rectangular occupancy grid. Cell `(row, col)` covers
/// `[x₀ + col·s, x₀ + (col + 1)·s] × [y₀ + row·s, y₀ + (row + 1)·s]` before the rotation by
/// `yaw` about the origin, with `s` the resolution; row 0 is the bottom row (the ROS map
/// convention after flipping the image).
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Cell size `s` (m).
    pub resolution: f64,
    /// World position of the lower-left corner of cell `(0, 0)` (m).
    pub origin: [f64; 2],
    /// Rotation of the grid about `origin` (rad).
    pub yaw: f64,
    /// `occupied[row·width + col]`.
    pub occupied: Vec<bool>,
}

/// What [`OccupancyGrid::obstacles`] made of a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GridObstacles {
    /// Convex pieces `(component, ring)`, counter-clockwise, in world coordinates (m); the
    /// pieces of one component tile its simplified region.
    pub pieces: Vec<(usize, Vec<[f64; 2]>)>,
    /// Number of connected components of occupied cells.
    pub components: usize,
    /// Free cells turned occupied to close diagonal pinches (two occupied cells meeting only
    /// at a corner).
    pub closed_pinches: usize,
    /// Holes (enclosed free regions) dropped because the simplification closed them.
    pub filled_holes: usize,
    /// Boundary vertices before and after the simplification.
    pub vertices: (usize, usize),
}

impl OccupancyGrid {
    /// Whether cell `(row, col)` is occupied; cells outside the grid are free.
    pub fn is_occupied(&self, row: i64, col: i64) -> bool {
        row >= 0
            && col >= 0
            && (row as usize) < self.height
            && (col as usize) < self.width
            && self.occupied[row as usize * self.width + col as usize]
    }

    /// The world point (m) of grid point `(col, row)` (cell corners at integers).
    pub fn to_world(&self, col: f64, row: f64) -> [f64; 2] {
        let (x, y) = (col * self.resolution, row * self.resolution);
        let (s, c) = self.yaw.sin_cos();
        [
            self.origin[0] + c * x - s * y,
            self.origin[1] + s * x + c * y,
        ]
    }

    /// The grid coordinates `(col, row)` (cell corners at integers) of a world point (m).
    pub fn to_grid(&self, p: [f64; 2]) -> [f64; 2] {
        let (dx, dy) = (p[0] - self.origin[0], p[1] - self.origin[1]);
        let (s, c) = self.yaw.sin_cos();
        [
            (c * dx + s * dy) / self.resolution,
            (-s * dx + c * dy) / self.resolution,
        ]
    }

    /// Distance (m) from `p` to the nearest occupied cell (0 inside one), searched within
    /// `reach` (m); `None` if no occupied cell is that close.
    pub fn distance_to_occupied(&self, p: [f64; 2], reach: f64) -> Option<f64> {
        let g = self.to_grid(p);
        let r = (reach / self.resolution).ceil() as i64 + 1;
        let (c0, r0) = (g[0].floor() as i64, g[1].floor() as i64);
        let mut best: Option<f64> = None;
        for row in (r0 - r)..=(r0 + r) {
            for col in (c0 - r)..=(c0 + r) {
                if !self.is_occupied(row, col) {
                    continue;
                }
                let dx = (col as f64 - g[0]).max(0.0).max(g[0] - (col + 1) as f64);
                let dy = (row as f64 - g[1]).max(0.0).max(g[1] - (row + 1) as f64);
                let d = dx.hypot(dy) * self.resolution;
                if d <= reach && best.is_none_or(|b| d < b) {
                    best = Some(d);
                }
            }
        }
        best
    }

    /// The occupied cells as convex obstacle pieces: diagonal pinches closed, 4-connected
    /// components traced into rings, each ring simplified by at most `tolerance` (m) without
    /// ever uncovering an occupied cell, and each component decomposed into convex pieces.
    ///
    /// # Errors
    /// [`GeometryError::InvalidParameter`] for a tolerance that is negative or not finite;
    /// [`GeometryError::Triangulation`] if a component cannot be decomposed (not expected:
    /// the rings are simple by construction).
    pub fn obstacles(&self, tolerance: f64) -> Result<GridObstacles, GeometryError> {
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            return Err(GeometryError::InvalidParameter {
                obstacle: "map".into(),
                parameter: "simplify_tolerance",
                value: tolerance,
                reason: "must be finite and ≥ 0 (m)",
            });
        }
        let mut cells = self.clone();
        let closed_pinches = cells.close_pinches();
        let (labels, components) = cells.components();
        let rings = cells.rings(&labels);
        let before: usize = rings.iter().map(|r| r.points.len()).sum();
        let tol = tolerance / self.resolution;
        let simplified = simplify_rings(&rings, tol);
        let after: usize = simplified.iter().map(|r| r.points.len()).sum();
        let mut outer: Vec<Option<Vec<[f64; 2]>>> = vec![None; components];
        let mut holes: Vec<Vec<Vec<[f64; 2]>>> = vec![Vec::new(); components];
        let mut filled_holes = 0;
        for r in simplified {
            let area = ring_area(&r.points);
            if area > 0.0 {
                outer[r.component] = Some(r.points);
            } else if area < 0.0 && r.points.len() >= 3 {
                holes[r.component].push(r.points);
            } else {
                filled_holes += 1;
            }
        }
        let mut pieces = Vec::new();
        for (k, (o, hs)) in outer.into_iter().zip(holes).enumerate() {
            let Some(o) = o else { continue };
            let name = format!("map component {k}");
            for p in convex_pieces(&name, &o, &hs)? {
                pieces.push((k, p.iter().map(|v| self.to_world(v[0], v[1])).collect()));
            }
        }
        Ok(GridObstacles {
            pieces,
            components,
            closed_pinches,
            filled_holes,
            vertices: (before, after),
        })
    }

    /// Makes every 2 × 2 block with exactly two diagonally opposite occupied cells fully
    /// connected by occupying one free cell of it (the lower one); repeats until none is
    /// left. Returns the number of cells changed. Afterwards every boundary vertex has one
    /// incoming and one outgoing boundary edge, so the rings are simple and disjoint.
    fn close_pinches(&mut self) -> usize {
        let mut changed = 0;
        loop {
            let mut any = false;
            for row in -1..self.height as i64 {
                for col in -1..self.width as i64 {
                    let a = self.is_occupied(row, col);
                    let b = self.is_occupied(row, col + 1);
                    let c = self.is_occupied(row + 1, col);
                    let d = self.is_occupied(row + 1, col + 1);
                    let fill = if a && d && !b && !c {
                        Some((row, col + 1))
                    } else if b && c && !a && !d {
                        Some((row, col))
                    } else {
                        None
                    };
                    if let Some((r, k)) = fill {
                        // Outside the grid everything is free and cannot be occupied; fill
                        // the other free cell of the block then.
                        let target = if self.inside(r, k) {
                            Some((r, k))
                        } else if a && d && self.inside(row + 1, col) {
                            Some((row + 1, col))
                        } else if self.inside(row + 1, col + 1) {
                            Some((row + 1, col + 1))
                        } else {
                            None
                        };
                        if let Some((r, k)) = target {
                            self.occupied[r as usize * self.width + k as usize] = true;
                            changed += 1;
                            any = true;
                        }
                    }
                }
            }
            if !any {
                return changed;
            }
        }
    }

    fn inside(&self, row: i64, col: i64) -> bool {
        row >= 0 && col >= 0 && (row as usize) < self.height && (col as usize) < self.width
    }

    /// 4-connected component label of every occupied cell (`usize::MAX` for free cells)
    /// and the number of components.
    fn components(&self) -> (Vec<usize>, usize) {
        let mut label = vec![usize::MAX; self.occupied.len()];
        let mut n = 0;
        let mut stack = Vec::new();
        for start in 0..self.occupied.len() {
            if !self.occupied[start] || label[start] != usize::MAX {
                continue;
            }
            label[start] = n;
            stack.push(start);
            while let Some(i) = stack.pop() {
                let (row, col) = ((i / self.width) as i64, (i % self.width) as i64);
                for (dr, dc) in [(0, 1), (0, -1), (1, 0), (-1, 0)] {
                    let (r, c) = (row + dr, col + dc);
                    if self.is_occupied(r, c) {
                        let j = r as usize * self.width + c as usize;
                        if label[j] == usize::MAX {
                            label[j] = n;
                            stack.push(j);
                        }
                    }
                }
            }
            n += 1;
        }
        (label, n)
    }

    /// The boundary rings in grid coordinates (cell corners), occupied on the left: outer
    /// rings counter-clockwise, holes clockwise, only the corners kept.
    fn rings(&self, labels: &[usize]) -> Vec<Ring> {
        // Directed boundary edges keyed by their start vertex (unique after close_pinches).
        let mut next: HashMap<(i64, i64), ((i64, i64), usize)> = HashMap::new();
        for row in 0..self.height as i64 {
            for col in 0..self.width as i64 {
                if !self.is_occupied(row, col) {
                    continue;
                }
                let k = labels[row as usize * self.width + col as usize];
                let (x, y) = (col, row);
                if !self.is_occupied(row - 1, col) {
                    next.insert((x, y), ((x + 1, y), k));
                }
                if !self.is_occupied(row, col + 1) {
                    next.insert((x + 1, y), ((x + 1, y + 1), k));
                }
                if !self.is_occupied(row + 1, col) {
                    next.insert((x + 1, y + 1), ((x, y + 1), k));
                }
                if !self.is_occupied(row, col - 1) {
                    next.insert((x, y + 1), ((x, y), k));
                }
            }
        }
        let mut starts: Vec<(i64, i64)> = next.keys().copied().collect();
        starts.sort_unstable();
        let mut rings = Vec::new();
        for s in starts {
            let Some(&(_, component)) = next.get(&s) else {
                continue; // already traced
            };
            let mut pts: Vec<(i64, i64)> = Vec::new();
            let mut v = s;
            while let Some((w, _)) = next.remove(&v) {
                pts.push(v);
                v = w;
            }
            // Keep the corners only.
            let n = pts.len();
            let corners: Vec<[f64; 2]> = (0..n)
                .filter(|&i| {
                    let (p, c, q) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
                    (c.0 - p.0) * (q.1 - c.1) - (c.1 - p.1) * (q.0 - c.0) != 0
                })
                .map(|i| [pts[i].0 as f64, pts[i].1 as f64])
                .collect();
            rings.push(Ring {
                component,
                points: corners,
            });
        }
        rings
    }
}

/// A boundary ring of one component, occupied on the left.
#[derive(Debug, Clone)]
struct Ring {
    component: usize,
    points: Vec<[f64; 2]>,
}

/// Spatial hash of the current segments of every ring, for the crossing test of a chord.
struct SegmentIndex {
    cell: f64,
    buckets: HashMap<(i64, i64), Vec<(usize, usize)>>,
}

impl SegmentIndex {
    fn cells(&self, a: [f64; 2], b: [f64; 2]) -> Vec<(i64, i64)> {
        let (x0, x1) = (a[0].min(b[0]), a[0].max(b[0]));
        let (y0, y1) = (a[1].min(b[1]), a[1].max(b[1]));
        let (c0, c1) = (
            (x0 / self.cell).floor() as i64,
            (x1 / self.cell).floor() as i64,
        );
        let (r0, r1) = (
            (y0 / self.cell).floor() as i64,
            (y1 / self.cell).floor() as i64,
        );
        let mut out = Vec::with_capacity(((c1 - c0 + 1) * (r1 - r0 + 1)) as usize);
        for r in r0..=r1 {
            for c in c0..=c1 {
                out.push((c, r));
            }
        }
        out
    }
}

/// One-sided Douglas–Peucker on every ring (grid units), topology-preserving: a chain
/// `v_i … v_j` becomes the chord `v_i v_j` only if every vertex of the chain lies on the
/// chord or to its left (the occupied side) within `tol`, and the chord meets no other
/// current segment of any ring. The region between chain and chord was free and becomes
/// part of the obstacle, so the result encloses every occupied cell and every point of it is
/// within `tol` of the original ring.
fn simplify_rings(rings: &[Ring], tol: f64) -> Vec<Ring> {
    if tol <= 0.0 {
        return rings.to_vec();
    }
    // keep[r][i]: vertex i of ring r survives. next/prev over the survivors.
    let mut keep: Vec<Vec<bool>> = rings.iter().map(|r| vec![true; r.points.len()]).collect();
    let mut index = SegmentIndex {
        cell: (4.0 * tol).max(4.0),
        buckets: HashMap::new(),
    };
    // Segment (r, i) runs from vertex i to the next survivor of ring r.
    let insert = |index: &mut SegmentIndex, r: usize, i: usize, a: [f64; 2], b: [f64; 2]| {
        for c in index.cells(a, b) {
            index.buckets.entry(c).or_default().push((r, i));
        }
    };
    let mut end: Vec<Vec<usize>> = rings
        .iter()
        .map(|r| {
            (0..r.points.len())
                .map(|i| (i + 1) % r.points.len())
                .collect()
        })
        .collect();
    for (r, ring) in rings.iter().enumerate() {
        let n = ring.points.len();
        for i in 0..n {
            insert(&mut index, r, i, ring.points[i], ring.points[(i + 1) % n]);
        }
    }
    for (r, ring) in rings.iter().enumerate() {
        let pts = &ring.points;
        let n = pts.len();
        if n <= 4 {
            continue;
        }
        // Anchors: the lexicographically smallest vertex and the one farthest from it.
        let a = (0..n)
            .min_by(|&i, &j| {
                pts[i][0]
                    .total_cmp(&pts[j][0])
                    .then(pts[i][1].total_cmp(&pts[j][1]))
            })
            .unwrap_or(0);
        let dist2 = |i: usize| (pts[i][0] - pts[a][0]).powi(2) + (pts[i][1] - pts[a][1]).powi(2);
        let b = (0..n)
            .max_by(|&i, &j| dist2(i).total_cmp(&dist2(j)))
            .unwrap_or(0);
        let mut stack = vec![(a, b), (b, a)];
        while let Some((i, j)) = stack.pop() {
            let len = (j + n - i) % n;
            if len <= 1 {
                continue;
            }
            let (pi, pj) = (pts[i], pts[j]);
            let chord_len = (pj[0] - pi[0]).hypot(pj[1] - pi[1]);
            // Signed distance of each intermediate vertex, positive on the left.
            let mut worst_right: Option<(usize, f64)> = None;
            let mut farthest: Option<(usize, f64)> = None;
            for s in 1..len {
                let k = (i + s) % n;
                let d = orient(pi, pj, pts[k]) / chord_len;
                if d < 0.0 && worst_right.is_none_or(|(_, w)| d < w) {
                    worst_right = Some((k, d));
                }
                if farthest.is_none_or(|(_, f)| d.abs() > f) {
                    farthest = Some((k, d.abs()));
                }
            }
            let Some((kf, dmax)) = farthest else { continue };
            let split = match worst_right {
                Some((k, _)) => Some(k),
                None if dmax > tol => Some(kf),
                None => None,
            };
            let split = match split {
                Some(k) => Some(k),
                None => {
                    // The chord is acceptable by distance; does it cross anything?
                    let crosses = index.cells(pi, pj).into_iter().any(|c| {
                        index.buckets.get(&c).is_some_and(|segs| {
                            segs.iter().any(|&(rr, ii)| {
                                if !keep[rr][ii] {
                                    return false;
                                }
                                if rr == r {
                                    // The chain's own segments and the neighbours that
                                    // share the chord's ends.
                                    let off = (ii + n - i) % n;
                                    if off < len || end[rr][ii] == i || ii == j {
                                        return false;
                                    }
                                }
                                let q = &rings[rr].points;
                                segments_intersect(pi, pj, q[ii], q[end[rr][ii]])
                            })
                        })
                    });
                    crosses.then_some(kf)
                }
            };
            match split {
                Some(k) if k != i && k != j => {
                    stack.push((i, k));
                    stack.push((k, j));
                }
                Some(_) => {}
                None => {
                    for s in 1..len {
                        keep[r][(i + s) % n] = false;
                    }
                    end[r][i] = j;
                    insert(&mut index, r, i, pi, pj);
                }
            }
        }
    }
    rings
        .iter()
        .zip(&keep)
        .map(|(ring, k)| Ring {
            component: ring.component,
            points: ring
                .points
                .iter()
                .zip(k)
                .filter(|(_, &keep)| keep)
                .map(|(p, _)| *p)
                .collect(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows: &[&str]) -> OccupancyGrid {
        // rows[0] is the top row, as in an image.
        let height = rows.len();
        let width = rows[0].len();
        let mut occupied = vec![false; width * height];
        for (i, line) in rows.iter().enumerate() {
            let row = height - 1 - i;
            for (col, ch) in line.chars().enumerate() {
                occupied[row * width + col] = ch == '#';
            }
        }
        OccupancyGrid {
            width,
            height,
            resolution: 0.1,
            origin: [1.0, 2.0],
            yaw: 0.0,
            occupied,
        }
    }

    fn total_area(o: &GridObstacles) -> f64 {
        o.pieces.iter().map(|(_, p)| ring_area(p)).sum()
    }

    #[test]
    fn a_block_is_one_rectangle() {
        let g = grid(&["....", ".##.", ".##.", "...."]);
        let o = g.obstacles(0.0).unwrap();
        assert_eq!(o.components, 1);
        assert_eq!(o.pieces.len(), 1);
        assert!((total_area(&o) - 0.04).abs() < 1e-12);
        let xs: Vec<f64> = o.pieces[0].1.iter().map(|p| p[0]).collect();
        assert!(xs
            .iter()
            .all(|&x| (x - 1.1).abs() < 1e-12 || (x - 1.3).abs() < 1e-12));
    }

    #[test]
    fn a_ring_keeps_its_hole_and_a_pinch_is_closed() {
        let g = grid(&["#####", "#...#", "#...#", "#####"]);
        let o = g.obstacles(0.0).unwrap();
        assert_eq!(o.components, 1);
        assert!((total_area(&o) - 0.14).abs() < 1e-9, "{}", total_area(&o));
        let d = grid(&["#.", ".#"]);
        let o = d.obstacles(0.0).unwrap();
        assert_eq!(o.closed_pinches, 1);
        assert_eq!(o.components, 1);
        assert!((total_area(&o) - 0.03).abs() < 1e-9);
    }

    #[test]
    fn a_diagonal_staircase_becomes_a_few_segments_enclosing_every_cell() {
        let rows: Vec<String> = (0..12)
            .map(|i| {
                (0..12)
                    .map(|j| if j + 1 >= 12 - i { '#' } else { '.' })
                    .collect()
            })
            .collect();
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        let g = grid(&refs);
        let exact = g.obstacles(0.0).unwrap();
        let simple = g.obstacles(0.1).unwrap();
        assert!(
            simple.vertices.1 < exact.vertices.1 / 3,
            "{:?}",
            simple.vertices
        );
        // Grows only, by less than the tolerance: every occupied cell centre is inside, and
        // the area grows by at most the staircase's teeth.
        assert!(total_area(&simple) >= total_area(&exact));
        assert!(total_area(&simple) - total_area(&exact) <= 12.0 * 0.5 * 0.01 + 1e-9);
    }
}
