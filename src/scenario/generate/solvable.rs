//! Whether a generated scenario can be solved at all, judged on the true polygons (never on
//! the planner's ellipses), so the robustness table can tell "unsolvable" from "failed".
//!
//! The path conditions (1, 2, 5) are *sufficient*: a path they find exists (a gap narrower
//! than the grid's clearance `r + h` they call closed). The information conditions (3, 4)
//! are *optimistic* bounds: a scenario they reject cannot pass the goal test but by chance;
//! one they accept may still be out of any controller's reach (the belief at a landmark
//! wider than a point). A failure on a
//! scenario marked solvable is counted as a failure of the loop, so the tests can only
//! overstate the loop's failures, never hide one in the unsolvable column.
//!
//! 1. **A path for the body.** On a grid of cell size `h` (2.5 cm) over the scenario's
//!    extent, a cell is free when its centre keeps clearance `r + h` from every static
//!    polygon (`r` the body's radius; the mecanum base's circumscribed radius, so any
//!    heading fits). Any straight move between neighbouring free cells then keeps clearance
//!    `r` (each point of it is within `h·√2/2 < h` of a free centre). The true start and
//!    the centre of every prior component (Gaussian mean, box centre) must connect to the
//!    goal (Dijkstra, 8 neighbours; the end points join cells within `4h` by a straight
//!    segment that keeps clearance `r`, checked exactly).
//! 2. **Time.** The longest of those paths at full speed fits in `max_steps` steps.
//! 3. **Information.** Some landmark can be read (no `max_range`, or a reachable cell lies
//!    within it). Without landmarks the belief never narrows: the prior, moved rigidly to
//!    the goal and spread by the process noise over the travel time, must already meet the
//!    goal probability (estimated with 4000 portable samples).
//! 4. **Certainty.** With landmarks, the goal probability must be within reach of the
//!    linear-Gaussian models at all: an optimistic bound
//!    ([`crate::belief::certainty_bound_along`] — a belief that is one prior component
//!    alone, or a point at a landmark, moved to the goal at full speed along the body's
//!    shortest way (the straight line when it keeps clearance, else the grid's way pulled
//!    taut) and parked there; a landmark the body cannot reach is read from the nearest
//!    place it can, and counts only when the ways from the true start to it and from it to
//!    the goal, at full speed, fit in `max_steps`) must pass it. Process noise
//!    too strong for the sensor near the goal (the goal radius and probability asking for
//!    a spread the readings there cannot hold) fails it, and so does a goal whose only
//!    landmarks are too far to visit in time: no controller could pass the goal test but
//!    by chance.
//! 5. **Movers.** When obstacles move, the goal is clear of every moving polygon (by `r`)
//!    for at least 1 s of the window between the earliest arrival and `max_steps`.
//!
//! Moving obstacles are left out of 1 (a static test cannot judge them); static obstacles
//! that appear later are kept in (as if there from the start).

use super::draw::Draw;
use super::plane::{dist, point_polygon, segment_polygon, P2};
use crate::belief::BoundSource;
use crate::scenario::spec::{ComponentKindSpec, ModelKind, Scalar, ScenarioSpec};
use crate::scenario::Scenario;
use serde::Serialize;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Grid cell size (m).
const CELL: f64 = 0.025;
/// Largest number of grid cells (the cell grows beyond it).
const MAX_CELLS: f64 = 2.0e6;
/// Margin around the scenario's extent (m).
const MARGIN: f64 = 1.0;
/// Shortest time the goal must stay clear of movers (s).
const CLEAR_WINDOW: f64 = 1.0;
/// Samples of the prior for the no-landmark test.
const PRIOR_SAMPLES: usize = 4000;

/// The verdict of the solvability test and the quantities it used (manifest `solvability`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Solvability {
    /// All of the conditions below hold.
    pub solvable: bool,
    /// Why not, in words (empty when solvable).
    pub reasons: Vec<String>,
    /// Body radius used (m).
    pub body_radius: f64,
    /// Grid cell size used (m).
    pub cell: f64,
    /// A path for the body from the true start and every prior component to the goal.
    pub path_exists: bool,
    /// Longest of those shortest paths (m); `None` without a path.
    pub path_length: Option<f64>,
    /// Steps that path takes at full speed.
    pub steps_at_full_speed: Option<usize>,
    /// Those steps fit in `max_steps`.
    pub within_max_steps: bool,
    /// Some landmark can be read, or the prior alone can meet the goal probability.
    pub localisable: bool,
    /// Without landmarks: the goal probability the prior reaches when moved to the goal.
    pub prior_goal_probability: Option<f64>,
    /// With landmarks: the optimistic bound on the goal probability any controller can
    /// certify (condition 4).
    pub goal_certainty_bound: Option<f64>,
    /// The goal is clear of every mover for `CLEAR_WINDOW` s before `max_steps` (true
    /// without movers).
    pub goal_clear_of_movers: bool,
    /// Distance from the goal to the nearest landmark (m); `None` without landmarks.
    pub goal_landmark_distance: Option<f64>,
    /// Clearance of the true start's body from the nearest obstacle present at t = 0 (m;
    /// distance minus body radius; `None` without obstacles).
    pub start_clearance: Option<f64>,
    /// Clearance of the body at the goal from the nearest static obstacle (m).
    pub goal_clearance: Option<f64>,
}

/// Judges `spec` (validated into `sc`, whose world gives the movers' polygons over time).
pub fn solvability(spec: &ScenarioSpec, sc: &Scenario) -> Solvability {
    let r = body_radius(spec);
    let statics: Vec<Vec<P2>> = spec
        .obstacles
        .iter()
        .filter(|o| o.motion.is_none())
        .map(|o| o.polygon.clone())
        .collect();
    let present: Vec<Vec<P2>> = spec
        .obstacles
        .iter()
        .filter(|o| o.motion.is_none() && o.appears_at.unwrap_or(0.0) <= 0.0)
        .map(|o| o.polygon.clone())
        .collect();
    let start = [spec.robot.start[0], spec.robot.start[1]];
    let goal = [spec.goal.state[0], spec.goal.state[1]];
    let mut sources = vec![start];
    sources.extend(component_centres(spec));
    let landmarks: Vec<P2> = spec.landmarks.iter().map(|l| l.position).collect();
    let clearance = |p: P2, polys: &[Vec<P2>]| {
        polys
            .iter()
            .map(|q| point_polygon(p, q) - r)
            .reduce(f64::min)
    };

    let mut extent = sources.clone();
    extent.push(goal);
    extent.extend(&landmarks);
    extent.extend(statics.iter().flatten());
    let grid = Grid::new(&extent, r, &statics);
    let reached = grid.distances_from(goal);
    let lengths: Vec<Option<f64>> = sources
        .iter()
        .map(|&s| grid.length(&reached, s, goal))
        .collect();
    let path_length = lengths
        .iter()
        .try_fold(0.0_f64, |acc, l| l.map(|l| acc.max(l)));
    let speed = max_speed(spec);
    let steps = path_length.map(|l| (l / (speed * spec.dt) - 1e-9).ceil().max(0.0) as usize);
    let within_max_steps = steps.is_some_and(|s| s <= spec.max_steps);

    let mut reasons = Vec::new();
    for (i, l) in lengths.iter().enumerate() {
        if l.is_none() {
            reasons.push(match i {
                0 => "no path for the body from the true start to the goal".to_string(),
                _ => format!(
                    "no path for the body from prior component {} to the goal",
                    i - 1
                ),
            });
        }
    }
    if let (Some(s), false) = (steps, within_max_steps) {
        reasons.push(format!(
            "the shortest path takes {s} steps at full speed, max_steps is {}",
            spec.max_steps
        ));
    }
    let travel_time = path_length.unwrap_or(0.0) / speed;
    let (localisable, prior_goal_probability) = if landmarks.is_empty() {
        let p = prior_goal_probability(spec, travel_time);
        if p <= spec.goal.probability {
            reasons.push(format!(
                "no landmarks, and the prior moved to the goal reaches goal probability {p:.3} ≤ {}",
                spec.goal.probability
            ));
        }
        (p > spec.goal.probability, Some(p))
    } else {
        let readable = match spec.sensor.max_range {
            None => true,
            Some(range) => grid.reaches_within(&reached, &landmarks, range),
        };
        if !readable {
            reasons.push("no landmark within max_range of a reachable place".into());
        }
        (readable, None)
    };
    let goal_certainty_bound = (!landmarks.is_empty()).then(|| {
        let n = sc.robot.model.state_dim();
        let from_start = grid.distances_from(start);
        let steps_for = |l: f64| (l / (speed * spec.dt) - 1e-9).ceil().max(0.0) as usize;
        let mut sources: Vec<BoundSource> =
            crate::scenario::certify::component_moments(&sc.belief.initial, n)
                .into_iter()
                .filter_map(|(c, m)| {
                    Some(BoundSource {
                        way: grid.way(&reached, c, goal)?,
                        s0: m,
                        before: 0,
                    })
                })
                .collect();
        sources.extend(landmarks.iter().filter_map(|&l| {
            let at = grid.nearest_reached(&reached, l)?;
            Some(BoundSource {
                way: grid.way(&reached, at, goal)?,
                s0: nalgebra::DMatrix::zeros(n, n),
                before: steps_for(grid.length(&from_start, at, start)?),
            })
        }));
        crate::belief::certainty_bound_along(
            sc.robot.model.as_ref(),
            sc.sensor.as_ref(),
            sc.dt,
            &sc.goal.state,
            sc.goal.radius,
            &sources,
            sc.max_steps,
        )
    });
    if let Some(b) = goal_certainty_bound.filter(|b| *b <= spec.goal.probability) {
        reasons.push(format!(
            "the goal probability is out of reach: a belief that is one prior component alone or a point at a landmark, moved to the goal and parked there, reaches {b:.3} ≤ {} at best (linear-Gaussian forecast)",
            spec.goal.probability
        ));
    }
    let arrival = path_length.map_or(0.0, |l| l / speed);
    let goal_clear_of_movers = goal_clear_of_movers(spec, sc, goal, r, arrival);
    if !goal_clear_of_movers {
        reasons.push(format!(
            "a moving obstacle covers the goal for all but < {CLEAR_WINDOW} s of the run after the earliest arrival"
        ));
    }
    Solvability {
        solvable: reasons.is_empty(),
        reasons,
        body_radius: r,
        cell: grid.h,
        path_exists: path_length.is_some(),
        path_length,
        steps_at_full_speed: steps,
        within_max_steps,
        localisable,
        prior_goal_probability,
        goal_certainty_bound,
        goal_clear_of_movers,
        goal_landmark_distance: landmarks.iter().map(|&l| dist(l, goal)).reduce(f64::min),
        start_clearance: clearance(start, &present),
        goal_clearance: clearance(goal, &statics),
    }
}

/// The body's radius for the path test: the point robot's disc, the mecanum footprint's
/// circumscribed circle.
fn body_radius(spec: &ScenarioSpec) -> f64 {
    match spec.robot.model {
        ModelKind::Mecanum => {
            let [l, w] = spec.robot.footprint.unwrap_or([0.58, 0.38]);
            (l * l + w * w).sqrt() / 2.0
        }
        _ => spec.robot.radius.unwrap_or(0.0),
    }
}

/// The largest planar speed (m/s).
pub(super) fn max_speed(spec: &ScenarioSpec) -> f64 {
    match spec.robot.model {
        ModelKind::Mecanum => {
            spec.robot.wheel_radius.unwrap_or(0.0475) * spec.robot.omega_max.unwrap_or(0.0)
        }
        _ => spec.robot.u_max.unwrap_or(0.0),
    }
}

/// Centre of every prior component (Gaussian mean, box centre), planar part.
pub(super) fn component_centres(spec: &ScenarioSpec) -> Vec<P2> {
    spec.belief
        .initial
        .iter()
        .filter_map(|c| match c.kind {
            ComponentKindSpec::Gaussian => c.mean.as_ref().map(|m| [m[0], m[1]]),
            ComponentKindSpec::Uniform => match (&c.low, &c.high) {
                (Some(l), Some(h)) => Some([(l[0] + h[0]) / 2.0, (l[1] + h[1]) / 2.0]),
                _ => None,
            },
        })
        .collect()
}

/// The goal probability of the prior moved rigidly so that one component's centre is on the
/// goal (the best component), each particle spread by the process noise over `time` s.
fn prior_goal_probability(spec: &ScenarioSpec, time: f64) -> f64 {
    let mut d = Draw::new(0x5EED, 99);
    let sigma_w = match &spec.robot.process_noise {
        Scalar::One(s) => *s,
        Scalar::Each(v) => v.first().copied().unwrap_or(0.0),
    };
    let spread = sigma_w * time.sqrt();
    let mut samples = Vec::with_capacity(PRIOR_SAMPLES);
    for c in &spec.belief.initial {
        let n = (c.weight * PRIOR_SAMPLES as f64).round() as usize;
        for _ in 0..n {
            let p = match (c.kind, &c.mean, &c.std, &c.low, &c.high) {
                (ComponentKindSpec::Gaussian, Some(m), Some(s), _, _) => {
                    [m[0] + s[0] * normal(&mut d), m[1] + s[1] * normal(&mut d)]
                }
                (ComponentKindSpec::Uniform, _, _, Some(l), Some(h)) => {
                    [d.uniform(l[0], h[0]), d.uniform(l[1], h[1])]
                }
                _ => continue,
            };
            samples.push([
                p[0] + spread * normal(&mut d),
                p[1] + spread * normal(&mut d),
            ]);
        }
    }
    let r = spec.goal.radius;
    component_centres(spec)
        .iter()
        .map(|&c| {
            let inside = samples.iter().filter(|&&p| dist(p, c) <= r).count();
            inside as f64 / samples.len().max(1) as f64
        })
        .fold(0.0, f64::max)
}

/// An approximately standard normal number: the Irwin–Hall sum of 12 uniforms minus 6
/// (portable; tails beyond ±6 are cut, which the probability estimate does not notice).
fn normal(d: &mut Draw) -> f64 {
    (0..12).map(|_| d.unit()).sum::<f64>() - 6.0
}

/// Whether the goal is clear of every moving polygon (by `r`) for [`CLEAR_WINDOW`] s
/// between `arrival` and the end of the run.
fn goal_clear_of_movers(
    spec: &ScenarioSpec,
    sc: &Scenario,
    goal: P2,
    r: f64,
    arrival: f64,
) -> bool {
    let movers: Vec<usize> = (0..spec.obstacles.len())
        .filter(|&i| spec.obstacles[i].motion.is_some())
        .collect();
    if movers.is_empty() {
        return true;
    }
    let end = spec.max_steps as f64 * spec.dt;
    let step = spec.dt.min(0.1);
    let mut clear_since: Option<f64> = None;
    let mut t = arrival.min(end);
    while t <= end + 1e-9 {
        let polygons = crate::world::true_polygons(&sc.world.obstacles, t);
        let blocked = movers.iter().any(|&i| {
            polygons
                .get(i)
                .is_some_and(|p| !p.is_empty() && point_polygon(goal, p) < r)
        });
        match (blocked, clear_since) {
            (true, _) => clear_since = None,
            (false, None) => clear_since = Some(t),
            (false, Some(since)) if t - since >= CLEAR_WINDOW - 1e-9 => return true,
            _ => {}
        }
        t += step;
    }
    // A clear stretch that reaches the end of the run counts if it is long enough.
    clear_since.is_some_and(|since| end - since >= CLEAR_WINDOW - 1e-9)
}

/// Free cells of the plane for a body of radius `r` among static polygons.
struct Grid {
    origin: P2,
    h: f64,
    nx: usize,
    ny: usize,
    free: Vec<bool>,
    r: f64,
    polygons: Vec<Vec<P2>>,
}

impl Grid {
    fn new(extent: &[P2], r: f64, polygons: &[Vec<P2>]) -> Self {
        let grow = MARGIN + r;
        let lo = extent
            .iter()
            .fold([f64::INFINITY; 2], |a, p| [a[0].min(p[0]), a[1].min(p[1])]);
        let hi = extent.iter().fold([f64::NEG_INFINITY; 2], |a, p| {
            [a[0].max(p[0]), a[1].max(p[1])]
        });
        let (w, hgt) = (hi[0] - lo[0] + 2.0 * grow, hi[1] - lo[1] + 2.0 * grow);
        let h = CELL.max((w * hgt / MAX_CELLS).sqrt());
        let (nx, ny) = ((w / h).ceil() as usize + 1, (hgt / h).ceil() as usize + 1);
        let origin = [lo[0] - grow, lo[1] - grow];
        let mut free = vec![true; nx * ny];
        for poly in polygons {
            let (plo, phi) =
                poly.iter()
                    .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(l, u), p| {
                        (
                            [l[0].min(p[0]), l[1].min(p[1])],
                            [u[0].max(p[0]), u[1].max(p[1])],
                        )
                    });
            let reach = r + h;
            let cell =
                |v: f64, o: f64, n: usize| (((v - o) / h).floor().max(0.0) as usize).min(n - 1);
            let (i0, i1) = (
                cell(plo[0] - reach, origin[0], nx),
                cell(phi[0] + reach, origin[0], nx) + 1,
            );
            let (j0, j1) = (
                cell(plo[1] - reach, origin[1], ny),
                cell(phi[1] + reach, origin[1], ny) + 1,
            );
            for j in j0..j1.min(ny) {
                for i in i0..i1.min(nx) {
                    let c = [origin[0] + i as f64 * h, origin[1] + j as f64 * h];
                    if free[j * nx + i] && point_polygon(c, poly) < reach {
                        free[j * nx + i] = false;
                    }
                }
            }
        }
        Self {
            origin,
            h,
            nx,
            ny,
            free,
            r,
            polygons: polygons.to_vec(),
        }
    }

    fn centre(&self, k: usize) -> P2 {
        [
            self.origin[0] + (k % self.nx) as f64 * self.h,
            self.origin[1] + (k / self.nx) as f64 * self.h,
        ]
    }

    /// Clearance of the segment `ab` from every polygon is at least the body radius.
    fn segment_clear(&self, a: P2, b: P2) -> bool {
        self.polygons
            .iter()
            .all(|p| segment_polygon(a, b, p) >= self.r)
    }

    /// Free cells within `4h` of `p` that a straight segment from `p` reaches, with the
    /// segment's length.
    fn joins(&self, p: P2) -> Vec<(usize, f64)> {
        if !self.segment_clear(p, p) {
            return vec![];
        }
        let (ci, cj) = (
            ((p[0] - self.origin[0]) / self.h).round() as i64,
            ((p[1] - self.origin[1]) / self.h).round() as i64,
        );
        let mut out = Vec::new();
        for dj in -4..=4 {
            for di in -4..=4 {
                let (i, j) = (ci + di, cj + dj);
                if i < 0 || j < 0 || i >= self.nx as i64 || j >= self.ny as i64 {
                    continue;
                }
                let k = j as usize * self.nx + i as usize;
                let c = self.centre(k);
                if self.free[k] && dist(c, p) <= 4.0 * self.h && self.segment_clear(p, c) {
                    out.push((k, dist(c, p)));
                }
            }
        }
        out
    }

    /// Shortest grid distances from `p` to every cell (infinite where unreachable).
    fn distances_from(&self, p: P2) -> Vec<f64> {
        let mut d = vec![f64::INFINITY; self.free.len()];
        let mut heap = BinaryHeap::new();
        for (k, l) in self.joins(p) {
            d[k] = l;
            heap.push(Reverse((Key(l), k)));
        }
        let diagonal = self.h * std::f64::consts::SQRT_2;
        while let Some(Reverse((Key(dk), k))) = heap.pop() {
            if dk > d[k] {
                continue;
            }
            for (n, diagonally) in self.neighbours(k) {
                let step = if diagonally { diagonal } else { self.h };
                if dk + step < d[n] {
                    d[n] = dk + step;
                    heap.push(Reverse((Key(d[n]), n)));
                }
            }
        }
        d
    }

    /// Length of the shortest path from `p` to `goal`, where `reached` was computed from
    /// (the straight segment when it is clear), `None` if there is none.
    fn length(&self, reached: &[f64], p: P2, goal: P2) -> Option<f64> {
        let by_grid = self
            .joins(p)
            .into_iter()
            .map(|(k, l)| reached[k] + l)
            .filter(|l| l.is_finite())
            .reduce(f64::min);
        let straight = (self.segment_clear(p, p) && self.segment_clear(goal, goal))
            .then(|| self.segment_clear(p, goal).then(|| dist(p, goal)))
            .flatten();
        match (by_grid, straight) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// The shortest way for the body from `p` to `goal`, where `reached` was computed from:
    /// the straight segment when it keeps clearance, else down the grid distances from the
    /// cell `p` joins best to a cell the goal joins, pulled taut (each point joined to the
    /// farthest of the next ones in a row it sees with clearance). `None` without a way.
    fn way(&self, reached: &[f64], p: P2, goal: P2) -> Option<Vec<P2>> {
        if self.segment_clear(p, p) && self.segment_clear(goal, goal) && self.segment_clear(p, goal)
        {
            return Some(vec![p, goal]);
        }
        let (mut k, _) = self
            .joins(p)
            .into_iter()
            .filter(|(k, _)| reached[*k].is_finite())
            .min_by(|a, b| (reached[a.0] + a.1).total_cmp(&(reached[b.0] + b.1)))?;
        let mut cells = vec![p, self.centre(k)];
        // A shortest-path distance falls to a neighbour at every cell but the goal's joins.
        while let Some(n) = self
            .neighbours(k)
            .map(|(n, _)| n)
            .filter(|&n| reached[n] < reached[k])
            .min_by(|&a, &b| reached[a].total_cmp(&reached[b]))
        {
            k = n;
            cells.push(self.centre(k));
        }
        cells.push(goal);
        let mut out = vec![p];
        let mut i = 0;
        while i + 1 < cells.len() {
            let mut j = i + 1;
            while j + 1 < cells.len() && self.segment_clear(cells[i], cells[j + 1]) {
                j += 1;
            }
            out.push(cells[j]);
            i = j;
        }
        Some(out)
    }

    /// The place nearest to `l` where the body can be on a way to where `reached` was
    /// computed from: `l` itself when the body fits there, else the nearest reached cell.
    fn nearest_reached(&self, reached: &[f64], l: P2) -> Option<P2> {
        if self.joins(l).iter().any(|(k, _)| reached[*k].is_finite()) {
            return Some(l);
        }
        (0..reached.len())
            .filter(|&k| reached[k].is_finite())
            .map(|k| self.centre(k))
            .min_by(|a, b| dist(*a, l).total_cmp(&dist(*b, l)))
    }

    /// The free neighbours of cell `k` (8-connected), each with whether it is a diagonal one.
    fn neighbours(&self, k: usize) -> impl Iterator<Item = (usize, bool)> + '_ {
        let (i, j) = ((k % self.nx) as i64, (k / self.nx) as i64);
        [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ]
        .into_iter()
        .filter_map(move |(di, dj)| {
            let (a, b) = (i + di, j + dj);
            (a >= 0 && b >= 0 && a < self.nx as i64 && b < self.ny as i64)
                .then(|| (b as usize * self.nx + a as usize, di != 0 && dj != 0))
        })
        .filter(|&(n, _)| self.free[n])
    }

    /// Some reached cell lies within `range` of some landmark.
    fn reaches_within(&self, reached: &[f64], landmarks: &[P2], range: f64) -> bool {
        (0..reached.len()).any(|k| {
            reached[k].is_finite() && landmarks.iter().any(|&l| dist(self.centre(k), l) <= range)
        })
    }
}

/// A total order on the finite distances of the Dijkstra queue.
#[derive(PartialEq, Clone, Copy)]
struct Key(f64);

impl Eq for Key {}

impl PartialOrd for Key {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Key {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::spec::{BeliefSpec, LandmarkSpec, ObstacleSpec};

    fn judge(spec: &ScenarioSpec) -> Solvability {
        solvability(spec, &spec.validate().unwrap())
    }

    fn bar(a: P2, b: P2) -> ObstacleSpec {
        ObstacleSpec::polygon(vec![a, [b[0], a[1]], b, [a[0], b[1]]])
    }

    /// The goal at (4, 0) in a 2 m box of 10 cm walls, its left wall open over `gap` m
    /// (none: closed); the start at (0, 0) with a landmark.
    fn boxed(gap: Option<f64>, radius: f64) -> ScenarioSpec {
        let mut s = ScenarioSpec::point_robot("boxed", [0.0, 0.0], [4.0, 0.0]);
        s.robot.radius = Some(radius);
        s.landmarks.push(LandmarkSpec {
            position: [0.5, 1.0],
        });
        s.obstacles = vec![
            bar([3.0, 1.0], [5.0, 1.1]),
            bar([3.0, -1.1], [5.0, -1.0]),
            bar([4.9, -1.0], [5.0, 1.0]),
        ];
        match gap {
            None => s.obstacles.push(bar([3.0, -1.0], [3.1, 1.0])),
            Some(g) => {
                s.obstacles.push(bar([3.0, -1.0], [3.1, -g / 2.0]));
                s.obstacles.push(bar([3.0, g / 2.0], [3.1, 1.0]));
            }
        }
        s
    }

    #[test]
    fn a_closed_box_has_no_path_and_a_gap_has_one_if_the_body_fits() {
        let closed = judge(&boxed(None, 0.1));
        assert!(!closed.path_exists && !closed.solvable, "{closed:?}");
        assert!(
            closed.reasons[0].contains("true start"),
            "{:?}",
            closed.reasons
        );
        let open = judge(&boxed(Some(0.6), 0.1));
        assert!(open.solvable, "{open:?}");
        // Through the gap (it lies on the straight line): 4 m, shorter than around the box.
        let l = open.path_length.unwrap();
        assert!((3.99..4.3).contains(&l), "{l}");
        let wide_body = judge(&boxed(Some(0.6), 0.32));
        assert!(!wide_body.path_exists, "{wide_body:?}");
    }

    /// A landmark 0.6 m above a 6 m wall whose far side holds the goal: the straight line
    /// from the landmark crosses the wall, the body's way goes round an end of it (about
    /// 7 m instead of 1.2). The certainty bound counts the way's steps, and a goal
    /// probability between the two bounds is out of reach.
    #[test]
    fn the_certainty_bound_follows_the_way_round_a_wall_not_the_straight_line() {
        let mut s = ScenarioSpec::point_robot("wall", [0.0, -1.0], [4.0, 0.4]);
        s.robot.radius = Some(0.1);
        s.robot.process_noise = Scalar::One(0.05);
        s.max_steps = 400;
        s.landmarks.push(LandmarkSpec {
            position: [4.0, 1.6],
        });
        s.obstacles = vec![bar([1.0, 0.95], [7.0, 1.05])];
        s.goal.radius = 0.1;
        let sc = s.validate().unwrap();
        let n = sc.robot.model.state_dim();
        let straight = crate::belief::certainty_bound(
            sc.robot.model.as_ref(),
            sc.sensor.as_ref(),
            sc.dt,
            &sc.goal.state,
            sc.goal.radius,
            &[([4.0, 1.6], nalgebra::DMatrix::zeros(n, n), 0)],
            sc.max_steps,
        );
        let walled = judge(&s).goal_certainty_bound.unwrap();
        assert!(
            walled < straight - 0.1,
            "round the wall {walled}, straight {straight}"
        );
        s.goal.probability = 0.5 * (walled + straight);
        let j = judge(&s);
        assert!(!j.solvable, "{j:?}");
        assert!(j.reasons[0].contains("out of reach"), "{:?}", j.reasons);
        // Without the wall the landmark's straight line is the way: the same bound.
        s.obstacles.clear();
        let open = judge(&s).goal_certainty_bound.unwrap();
        assert!(open >= straight - 1e-12, "{open} vs {straight}");
    }

    #[test]
    fn time_and_information_are_needed() {
        let mut s = boxed(Some(0.6), 0.1);
        s.max_steps = 30; // 3 s at 1 m/s for a 4 m path
        let late = judge(&s);
        assert!(late.path_exists && !late.within_max_steps && !late.solvable);
        assert_eq!(late.steps_at_full_speed, Some(40));

        let mut blind = ScenarioSpec::point_robot("blind", [0.0, 0.0], [2.0, 0.0]);
        blind.belief = BeliefSpec::gaussian(vec![0.0, 0.0], vec![0.3, 0.3], 500);
        let b = judge(&blind);
        assert!(!b.localisable && !b.solvable);
        assert!(b.prior_goal_probability.unwrap() < 0.2, "{b:?}");
        blind.belief = BeliefSpec::gaussian(vec![0.0, 0.0], vec![0.02, 0.02], 500);
        blind.goal.probability = 0.8;
        let sharp = judge(&blind);
        assert!(sharp.localisable, "{sharp:?}");
        blind.landmarks.push(LandmarkSpec {
            position: [9.0, 9.0],
        });
        blind.sensor.max_range = Some(2.0);
        // Without obstacles the robot can drive within range of the far landmark: readable.
        let out_of_range = judge(&blind);
        assert!(out_of_range.localisable, "{out_of_range:?}");
    }
}
