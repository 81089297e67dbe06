//! A spatial index over one plan's barrier ellipses, so that the barrier of a segment, its
//! gradient and Hessian, and the dense collision check touch only the ellipses that can
//! matter there (`docs/barrier.md`, "Reach and the spatial index").
//!
//! Per body ball and horizon frame, a uniform grid over axis-aligned boxes:
//!
//! - the **reach box** of an ellipse bounds where its barrier terms are not negligible: the
//!   box of `{x : r(x) ≤ R_e^{1/q}}` (outside it `exp(−r^q) < e^{−R_e}`, `R_e` =
//!   [`EXP_CUT`]) joined with the box of its axis points grown by the barrier's `reach`
//!   (beyond which the windowed axis term is exactly zero). Built only when the barrier has a
//!   finite reach: with the paper's unbounded `1/d²` axis term every ellipse matters
//!   everywhere.
//! - the **check box** bounds the ellipse itself (padded by 1e-6 relative), for the collision
//!   check.
//!
//! A query returns every ellipse whose box meets the query box, each once, without any
//! per-query state: an ellipse listed in several cells is reported only from the first cell
//! of the overlap of its cell range with the query's. The grid has at most about
//! `4 n + 16` cells for `n` ellipses (a single cell below [`GRID_MIN_ELLIPSES`]).
//!
//! Building it is `O(n)` per frame, once per plan; ellipses that move per frame
//! (`[ball][t][i]`) get one grid per frame, and an obstacle covered by several ellipses is
//! just more ellipses.

use super::barrier::{BarrierEllipse, BarrierSettings};
use nalgebra::Vector2;

/// `R_e`: the exponential term `exp(−r^q)` of an ellipse is dropped where it is below
/// `e^{−R_e}` ≈ 4.2e−18 (relative to the term's peak of 1).
pub const EXP_CUT: f64 = 40.0;
/// Below this many ellipses a frame's grid is a single cell (a scan of the boxes).
pub const GRID_MIN_ELLIPSES: usize = 16;
/// Relative padding of the check boxes.
const CHECK_PAD: f64 = 1e-6;

/// An axis-aligned box `[lo, hi]` (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Aabb {
    lo: [f64; 2],
    hi: [f64; 2],
}

impl Aabb {
    /// The box of two points.
    pub(crate) fn of_segment(a: &Vector2<f64>, b: &Vector2<f64>) -> Self {
        Self {
            lo: [a[0].min(b[0]), a[1].min(b[1])],
            hi: [a[0].max(b[0]), a[1].max(b[1])],
        }
    }

    fn meets(&self, o: &Aabb) -> bool {
        self.lo[0] <= o.hi[0]
            && o.lo[0] <= self.hi[0]
            && self.lo[1] <= o.hi[1]
            && o.lo[1] <= self.hi[1]
    }

    fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            lo: [self.lo[0].min(o.lo[0]), self.lo[1].min(o.lo[1])],
            hi: [self.hi[0].max(o.hi[0]), self.hi[1].max(o.hi[1])],
        }
    }

    /// The box of the ellipse `{x : (x − c)ᵀP(x − c) ≤ level}`: half-widths
    /// `sqrt(level · (P⁻¹)_jj)`, each grown by the relative `pad`.
    fn of_ellipse(be: &BarrierEllipse, level: f64, pad: f64) -> Self {
        let p = be.ellipse.p;
        let det = p[(0, 0)] * p[(1, 1)] - p[(0, 1)] * p[(1, 0)];
        let (ix, iy) = (p[(1, 1)] / det, p[(0, 0)] / det);
        let (hx, hy) = (
            (level * ix).sqrt() * (1.0 + pad),
            (level * iy).sqrt() * (1.0 + pad),
        );
        let c = be.ellipse.center;
        Self {
            lo: [c[0] - hx, c[1] - hy],
            hi: [c[0] + hx, c[1] + hy],
        }
    }

    /// The box of the axis points grown by `r`.
    fn of_axis_points(be: &BarrierEllipse, r: f64) -> Option<Self> {
        let mut pts = be.axis_points().iter();
        let first = pts.next()?;
        let mut b = Aabb {
            lo: [first[0], first[1]],
            hi: [first[0], first[1]],
        };
        for a in pts {
            b = b.union(&Aabb {
                lo: [a[0], a[1]],
                hi: [a[0], a[1]],
            });
        }
        Some(Aabb {
            lo: [b.lo[0] - r, b.lo[1] - r],
            hi: [b.hi[0] + r, b.hi[1] + r],
        })
    }

    fn is_finite(&self) -> bool {
        self.lo.iter().chain(&self.hi).all(|v| v.is_finite())
    }
}

/// A uniform grid over the boxes of one frame's ellipses (CSR cell lists).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Grid {
    origin: [f64; 2],
    inv_cell: f64,
    dims: [usize; 2],
    /// Bounding box of all boxes.
    bounds: Aabb,
    /// `start[c]..start[c + 1]` indexes `ids` for cell `c = j·dims[0] + i`.
    start: Vec<u32>,
    ids: Vec<u32>,
    boxes: Vec<Aabb>,
    /// First cell `(i, j)` of each box's cell range.
    first: Vec<[u32; 2]>,
}

impl Grid {
    /// A grid over `boxes` (ellipse `i` has box `boxes[i]`).
    fn new(boxes: Vec<Aabb>) -> Self {
        let n = boxes.len();
        let bounds = boxes.iter().skip(1).fold(
            boxes.first().copied().unwrap_or(Aabb {
                lo: [0.0; 2],
                hi: [0.0; 2],
            }),
            |a, b| a.union(b),
        );
        let (w, h) = (bounds.hi[0] - bounds.lo[0], bounds.hi[1] - bounds.lo[1]);
        let dims = if n < GRID_MIN_ELLIPSES || !(w > 0.0 && h > 0.0) || !bounds.is_finite() {
            [1, 1]
        } else {
            // Cells about the median box size, at most ~4n cells in all.
            let mut sizes: Vec<f64> = boxes
                .iter()
                .map(|b| (b.hi[0] - b.lo[0]).max(b.hi[1] - b.lo[1]))
                .collect();
            sizes.sort_by(f64::total_cmp);
            let cell = sizes[n / 2].max((w * h / (4 * n) as f64).sqrt());
            [
                ((w / cell).ceil() as usize).clamp(1, 4 * n),
                ((h / cell).ceil() as usize).clamp(1, 4 * n),
            ]
        };
        let inv_cell = if dims == [1, 1] {
            0.0
        } else {
            (dims[0] as f64 / w).min(dims[1] as f64 / h)
        };
        let mut grid = Self {
            origin: bounds.lo,
            inv_cell,
            dims,
            bounds,
            start: vec![0; dims[0] * dims[1] + 1],
            ids: Vec::new(),
            boxes,
            first: Vec::with_capacity(n),
        };
        grid.fill();
        grid
    }

    /// Counting sort of the ellipse ids into their cells.
    fn fill(&mut self) {
        let ranges: Vec<[usize; 4]> = self.boxes.iter().map(|b| self.cells_of(b)).collect();
        for r in &ranges {
            for j in r[2]..=r[3] {
                for i in r[0]..=r[1] {
                    self.start[j * self.dims[0] + i + 1] += 1;
                }
            }
            self.first.push([r[0] as u32, r[2] as u32]);
        }
        for c in 1..self.start.len() {
            self.start[c] += self.start[c - 1];
        }
        let mut fill = self.start.clone();
        self.ids = vec![0; self.start[self.start.len() - 1] as usize];
        for (id, r) in ranges.iter().enumerate() {
            for j in r[2]..=r[3] {
                for i in r[0]..=r[1] {
                    let c = j * self.dims[0] + i;
                    self.ids[fill[c] as usize] = id as u32;
                    fill[c] += 1;
                }
            }
        }
    }

    /// Cell range `[i0, i1, j0, j1]` of a box, clamped to the grid.
    fn cells_of(&self, b: &Aabb) -> [usize; 4] {
        let cell = |v: f64, o: f64, d: usize| -> usize {
            let c = ((v - o) * self.inv_cell).floor();
            if c.is_nan() || c < 0.0 {
                0
            } else {
                (c as usize).min(d - 1)
            }
        };
        [
            cell(b.lo[0], self.origin[0], self.dims[0]),
            cell(b.hi[0], self.origin[0], self.dims[0]),
            cell(b.lo[1], self.origin[1], self.dims[1]),
            cell(b.hi[1], self.origin[1], self.dims[1]),
        ]
    }

    /// Calls `f` once for every ellipse whose box meets `q`, until `f` returns `true`;
    /// returns whether it did.
    fn visit(&self, q: &Aabb, mut f: impl FnMut(u32) -> bool) -> bool {
        if self.boxes.is_empty() || !q.meets(&self.bounds) {
            return false;
        }
        let r = self.cells_of(q);
        for j in r[2]..=r[3] {
            for i in r[0]..=r[1] {
                let c = j * self.dims[0] + i;
                for &id in &self.ids[self.start[c] as usize..self.start[c + 1] as usize] {
                    let [fi, fj] = self.first[id as usize];
                    let owner = (fi as usize).max(r[0]) == i && (fj as usize).max(r[2]) == j;
                    if owner && self.boxes[id as usize].meets(q) && f(id) {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// The index of one frame: the reach grid (finite reach only) and the check grid.
#[derive(Debug, Clone, PartialEq)]
struct FrameIndex {
    reach: Option<Grid>,
    check: Grid,
}

impl FrameIndex {
    fn new(es: &[BarrierEllipse], exp_level: f64, reach: Option<f64>) -> Self {
        let check = Grid::new(
            es.iter()
                .map(|e| Aabb::of_ellipse(e, 1.0, CHECK_PAD))
                .collect(),
        );
        let reach = reach.map(|r| {
            Grid::new(
                es.iter()
                    .map(|e| {
                        let b = Aabb::of_ellipse(e, exp_level, 0.0);
                        Aabb::of_axis_points(e, r).map_or(b, |a| a.union(&b))
                    })
                    .collect(),
            )
        });
        Self { reach, check }
    }
}

/// The spatial index of a plan's barrier ellipses (`[ball][t]` frames, see the module docs),
/// built for one set of barrier constants.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleIndex {
    frames: Vec<Vec<FrameIndex>>,
    sizes: Vec<Vec<usize>>,
    q: f64,
    reach: Option<f64>,
}

impl ObstacleIndex {
    /// Indexes `frames` (`[ball][t][i]`) for a barrier with constants `barrier` (its `q` and
    /// `reach` decide the reach boxes).
    pub fn new(frames: &[Vec<Vec<BarrierEllipse>>], barrier: &BarrierSettings) -> Self {
        let exp_level = EXP_CUT.powf(1.0 / barrier.q);
        Self {
            frames: frames
                .iter()
                .map(|f| {
                    f.iter()
                        .map(|es| FrameIndex::new(es, exp_level, barrier.reach))
                        .collect()
                })
                .collect(),
            sizes: frames
                .iter()
                .map(|f| f.iter().map(Vec::len).collect())
                .collect(),
            q: barrier.q,
            reach: barrier.reach,
        }
    }

    /// Whether this index was built for `frames` (same shape) and a barrier with `barrier`'s
    /// `q` and `reach`.
    pub fn fits(&self, frames: &[Vec<Vec<BarrierEllipse>>], barrier: &BarrierSettings) -> bool {
        self.q == barrier.q
            && self.reach == barrier.reach
            && self.sizes.len() == frames.len()
            && self
                .sizes
                .iter()
                .zip(frames)
                .all(|(s, f)| s.len() == f.len() && s.iter().zip(f).all(|(n, es)| *n == es.len()))
    }

    fn frame(&self, ball: usize, t: usize) -> Option<&FrameIndex> {
        let f = self.frames.get(ball)?;
        f.get(t.min(f.len().checked_sub(1)?))
    }

    /// Fills `out` with the ellipses of frame `t` of `ball` whose reach box meets the box of
    /// the segment `a→b`; `false` (and `out` untouched) when the frame has no reach grid (an
    /// unbounded reach: every ellipse matters).
    pub(crate) fn near_segment(
        &self,
        ball: usize,
        t: usize,
        a: &Vector2<f64>,
        b: &Vector2<f64>,
        out: &mut Vec<u32>,
    ) -> bool {
        let Some(grid) = self.frame(ball, t).and_then(|f| f.reach.as_ref()) else {
            return false;
        };
        out.clear();
        grid.visit(&Aabb::of_segment(a, b), |id| {
            out.push(id);
            false
        });
        true
    }

    /// Whether `hit(i)` holds for an ellipse `i` of frame `t` of `ball` whose (padded) box
    /// meets the box of the segment `a→b`; `None` when the frame is not indexed.
    pub(crate) fn any_near(
        &self,
        ball: usize,
        t: usize,
        a: &Vector2<f64>,
        b: &Vector2<f64>,
        hit: impl FnMut(u32) -> bool,
    ) -> Option<bool> {
        let grid = &self.frame(ball, t)?.check;
        Some(grid.visit(&Aabb::of_segment(a, b), hit))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Ellipse;
    use nalgebra::Matrix2;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_ellipses(rng: &mut ChaCha8Rng, n: usize, span: f64) -> Vec<BarrierEllipse> {
        (0..n)
            .map(|_| {
                let c = Vector2::new(rng.random_range(-span..span), rng.random_range(-span..span));
                let (a, b) = (rng.random_range(0.05..0.6), rng.random_range(0.05..0.6));
                let th: f64 = rng.random_range(0.0..3.2);
                let e = Ellipse::new(c, Matrix2::new(1.0 / (a * a), 0.0, 0.0, 1.0 / (b * b)));
                BarrierEllipse::new(e.moved(c, th), 10)
            })
            .collect()
    }

    /// The grid reports exactly the ellipses whose box meets the query box, each once.
    #[test]
    fn queries_return_every_overlapping_box_once() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for n in [3, 40, 300] {
            let es = random_ellipses(&mut rng, n, 6.0);
            let boxes: Vec<Aabb> = es.iter().map(|e| Aabb::of_ellipse(e, 2.0, 0.0)).collect();
            let grid = Grid::new(boxes.clone());
            for _ in 0..200 {
                let a = Vector2::new(rng.random_range(-8.0..8.0), rng.random_range(-8.0..8.0));
                let b = a + Vector2::new(rng.random_range(-1.5..1.5), rng.random_range(-1.5..1.5));
                let q = Aabb::of_segment(&a, &b);
                let mut got = Vec::new();
                grid.visit(&q, |id| {
                    got.push(id);
                    false
                });
                let mut sorted = got.clone();
                sorted.sort_unstable();
                sorted.dedup();
                assert_eq!(sorted.len(), got.len(), "duplicates for n = {n}");
                let want: Vec<u32> = (0..n as u32)
                    .filter(|&i| boxes[i as usize].meets(&q))
                    .collect();
                assert_eq!(sorted, want, "n = {n}");
            }
        }
    }

    /// The check box contains the ellipse: every boundary point lies inside it.
    #[test]
    fn check_boxes_contain_their_ellipses() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for e in random_ellipses(&mut rng, 50, 3.0) {
            let b = Aabb::of_ellipse(&e, 1.0, CHECK_PAD);
            for k in 0..360 {
                let x = e
                    .ellipse
                    .boundary_point(k as f64 * std::f64::consts::PI / 180.0, 1.0);
                assert!(b.meets(&Aabb::of_segment(&x, &x)), "{x:?} outside {b:?}");
            }
        }
    }

    #[test]
    fn an_index_fits_only_its_frames_and_constants() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let frames = vec![vec![random_ellipses(&mut rng, 5, 2.0)]];
        let s = BarrierSettings {
            reach: Some(1.0),
            ..BarrierSettings::default()
        };
        let idx = ObstacleIndex::new(&frames, &s);
        assert!(idx.fits(&frames, &s));
        assert!(!idx.fits(&frames, &BarrierSettings::default()));
        assert!(!idx.fits(&[vec![random_ellipses(&mut rng, 4, 2.0)]], &s));
    }
}
