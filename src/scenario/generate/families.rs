//! One function per family: where the start, goal, prior, landmarks and obstacles go.
//!
//! Every family works in the frame of the straight line from the start `s` to the goal `g`:
//! `e` its direction, `n` the normal, `D` its length. A family function returns `Err` with a
//! reason when the draw cannot be laid out (the attempt is abandoned and recorded); the
//! caller validates the assembled scenario.

use super::common::{self, landmark_count, landmarks, prior, two_modes, Common, Layout, Mode};
use super::draw::{mm, mm2, round_to, Draw};
use super::plane::{
    add, beside, convex_polygon, dist, l_shape, perp, point_polygon, polygon_polygon, rectangle,
    scale, sub, u_shape, unit, P2,
};
use crate::scenario::spec::{MotionKindSpec, MotionSpec, ObstacleSpec, TrackerSpec};

/// How many times one obstacle is redrawn before the attempt is abandoned.
const TRIES: usize = 40;

/// The first of [`TRIES`] draws that `draw` accepts (returns `Some`), or the reason the
/// attempt is abandoned: `what` could not be placed (the `k`-th of `count`).
fn place<T>(
    d: &mut Draw,
    what: &str,
    (k, count): (usize, usize),
    mut draw: impl FnMut(&mut Draw) -> Option<T>,
) -> Result<T, String> {
    (0..TRIES)
        .find_map(|_| draw(d))
        .ok_or_else(|| format!("no room for {what} {} of {count}", k + 1))
}

/// The start-goal frame of a family.
struct Frame {
    s: P2,
    g: P2,
    e: P2,
    n: P2,
    length: f64,
}

impl Frame {
    /// A start near the origin and a goal `lo`–`hi` m away (10 cm grid) in a random
    /// direction.
    fn draw(d: &mut Draw, lo: f64, hi: f64) -> Self {
        let length = d.grid(lo, hi, 0.1);
        let s = [d.grid(-1.0, 1.0, 0.1), d.grid(-1.0, 1.0, 0.1)];
        let g = round_cm(add(s, scale(d.direction(), length)));
        let f = Self::between(s, g);
        d.note("distance", mm(f.length));
        f
    }

    /// The frame of the line from `s` to `g`.
    fn between(s: P2, g: P2) -> Self {
        let e = unit(sub(g, s));
        Self {
            s,
            g,
            e,
            n: perp(e),
            length: dist(s, g),
        }
    }

    /// The point `a·D` along the line and `b` m off it.
    fn at(&self, a: f64, b: f64) -> P2 {
        add(
            self.s,
            add(scale(self.e, a * self.length), scale(self.n, b)),
        )
    }
}

fn round_cm(p: P2) -> P2 {
    [round_to(p[0], 0.01), round_to(p[1], 0.01)]
}

/// Points obstacles must keep clear of: the true start and every prior centre.
fn start_points(start: P2, modes: &[Mode]) -> Vec<P2> {
    std::iter::once(start)
        .chain(modes.iter().map(Mode::centre))
        .collect()
}

/// An obstacle that keeps `start_gap` from `starts` and `goal_gap` from the goal.
fn clear_of(polygon: &[P2], starts: &[P2], goal: P2, start_gap: f64, goal_gap: f64) -> bool {
    common::keeps_clear(polygon, starts, start_gap) && point_polygon(goal, polygon) >= goal_gap
}

/// A convex polygon of 0.2–`max_size` m centred between `a.0·D` and `a.1·D` along the
/// line and up to 1 m off it.
fn polygon_near(d: &mut Draw, f: &Frame, a: (f64, f64), max_size: f64) -> Vec<P2> {
    let size = d.grid(0.2, max_size, 0.05);
    let along = d.uniform(a.0, a.1);
    let off = d.uniform(-1.0, 1.0);
    convex_polygon(d, f.at(along, off), size)
}

fn static_obstacle(polygon: Vec<P2>) -> ObstacleSpec {
    ObstacleSpec::polygon(polygon)
}

/// The start's prior and landmarks of the plain families, the landmarks around the start
/// and goal grown by 1.5 m.
fn plain_layout(d: &mut Draw, f: &Frame) -> (Vec<Mode>, P2, Vec<P2>) {
    let (modes, start) = prior(d, f.s);
    let count = landmark_count(d);
    let lms = landmarks(d, count, &[f.s, f.g], 1.5, f.g, 0.0);
    (modes, start, lms)
}

/// `convex`: random start, goal and landmarks, no obstacles.
pub(super) fn convex(d: &mut Draw, _c: &Common) -> Result<Layout, String> {
    let f = Frame::draw(d, 1.5, 5.0);
    let (modes, start, landmarks) = plain_layout(d, &f);
    Ok(Layout {
        start,
        goal: f.g,
        modes,
        landmarks,
        obstacles: vec![],
        tracker: None,
    })
}

/// `convex-far-landmarks`: as `convex`, with 1–3 landmarks each at least 3 m from the goal.
pub(super) fn convex_far_landmarks(d: &mut Draw, _c: &Common) -> Result<Layout, String> {
    let f = Frame::draw(d, 1.5, 5.0);
    let (modes, start) = prior(d, f.s);
    let count = d.int(1, 3);
    let landmarks = landmarks(d, count, &[f.s, f.g], 4.0, f.g, 3.0);
    Ok(Layout {
        start,
        goal: f.g,
        modes,
        landmarks,
        obstacles: vec![],
        tracker: None,
    })
}

/// `static`: 1–6 random convex polygons (0.2–1.2 m) between start and goal.
pub(super) fn static_polygons(d: &mut Draw, c: &Common) -> Result<Layout, String> {
    let f = Frame::draw(d, 2.0, 6.0);
    let (modes, start, landmarks) = plain_layout(d, &f);
    let starts = start_points(start, &modes);
    let r = c.body.radius();
    let count = d.int(1, 6);
    let mut obstacles = Vec::new();
    for k in 0..count {
        let p = place(d, "polygon", (k, count), |d| {
            let p = polygon_near(d, &f, (0.15, 0.85), 1.2);
            clear_of(&p, &starts, f.g, r + 0.05, r + 0.1).then_some(p)
        })?;
        obstacles.push(static_obstacle(p));
    }
    d.note("polygons", obstacles.len());
    Ok(Layout {
        start,
        goal: f.g,
        modes,
        landmarks,
        obstacles,
        tracker: None,
    })
}

/// `walls`: 1–3 long thin walls (1.5–6 m, 5–25 cm thick) across the line, tilted by up to
/// ±30°, each either with one gap (0.3–1.5 m) or solid and shifted along itself.
pub(super) fn walls(d: &mut Draw, c: &Common) -> Result<Layout, String> {
    let f = Frame::draw(d, 3.0, 7.0);
    let (modes, start, landmarks) = plain_layout(d, &f);
    let starts = start_points(start, &modes);
    let r = c.body.radius();
    let count = d.int(1, 3);
    let mut obstacles = Vec::new();
    let mut gaps = Vec::new();
    for k in 0..count {
        let (pieces, gap) = place(d, "wall", (k, count), |d| {
            let a = (k + 1) as f64 / (count + 1) as f64 + d.uniform(-0.08, 0.08);
            let axis = unit(add(f.n, scale(f.e, d.uniform(-0.6, 0.6))));
            let length = d.grid(1.5, 6.0, 0.1);
            let thickness = d.grid(0.05, 0.25, 0.01);
            let (pieces, gap) = if d.chance(0.5) {
                let gap = d.grid(0.3, 1.5, 0.05);
                let offset = d.uniform(-1.0, 1.0) * length / 3.0;
                let pieces = wall_with_gap(f.at(a, 0.0), axis, length, thickness, gap, offset);
                (pieces, Some(gap))
            } else {
                let shift = d.uniform(-0.5, 0.5) * length;
                let centre = add(f.at(a, 0.0), scale(axis, shift));
                (vec![rectangle(centre, axis, length, thickness)], None)
            };
            pieces
                .iter()
                .all(|p| clear_of(p, &starts, f.g, r + 0.1, r + 0.1))
                .then_some((pieces, gap))
        })?;
        obstacles.extend(pieces.into_iter().map(static_obstacle));
        gaps.extend(gap);
    }
    d.note("walls", count);
    d.note("gaps", gaps);
    Ok(Layout {
        start,
        goal: f.g,
        modes,
        landmarks,
        obstacles,
        tracker: None,
    })
}

/// A wall of `length` along `axis` centred at `centre` with a gap of `gap` whose middle is
/// `offset` from the centre: two rectangles (one when the gap reaches an end).
fn wall_with_gap(
    centre: P2,
    axis: P2,
    length: f64,
    thickness: f64,
    gap: f64,
    offset: f64,
) -> Vec<Vec<P2>> {
    let half = length / 2.0;
    let (lo, hi) = (offset - gap / 2.0, offset + gap / 2.0);
    [(-half, lo), (hi, half)]
        .iter()
        .filter(|(a, b)| b - a > 0.1)
        .map(|&(a, b)| {
            rectangle(
                add(centre, scale(axis, (a + b) / 2.0)),
                axis,
                b - a,
                thickness,
            )
        })
        .collect()
}

/// `clutter`: 15–40 small convex polygons (0.1–0.5 m) that do not touch each other, in the
/// box around start and goal grown by 1 m.
pub(super) fn clutter(d: &mut Draw, c: &Common) -> Result<Layout, String> {
    let f = Frame::draw(d, 3.0, 7.0);
    let (modes, start, landmarks) = plain_layout(d, &f);
    let starts = start_points(start, &modes);
    let r = c.body.radius();
    let (lo, hi) = common::bounds(&[f.s, f.g]);
    let count = d.int(15, 40);
    let mut placed: Vec<Vec<P2>> = Vec::new();
    for k in 0..count {
        let p = place(d, "clutter polygon", (k, count), |d| {
            let size = d.grid(0.1, 0.5, 0.05);
            let x = d.uniform(lo[0] - 1.0, hi[0] + 1.0);
            let y = d.uniform(lo[1] - 1.0, hi[1] + 1.0);
            let p = convex_polygon(d, [x, y], size);
            (clear_of(&p, &starts, f.g, r + 0.1, r + 0.15)
                && placed.iter().all(|q| polygon_polygon(&p, q) > 0.02))
            .then_some(p)
        })?;
        placed.push(p);
    }
    d.note("polygons", placed.len());
    Ok(Layout {
        start,
        goal: f.g,
        modes,
        landmarks,
        obstacles: placed.into_iter().map(static_obstacle).collect(),
        tracker: None,
    })
}

/// `dynamic`: 1–4 movers (constant velocity 40 %, spiral 30 %, path 30 %; 0.15–0.4 m) timed
/// to cross the line, 20 % of them appearing later, and 0–2 static polygons; the tracker as
/// written by default or with drawn noise.
pub(super) fn dynamic(d: &mut Draw, c: &Common) -> Result<Layout, String> {
    let f = Frame::draw(d, 2.0, 5.0);
    let (modes, start, landmarks) = plain_layout(d, &f);
    let starts = start_points(start, &modes);
    let r = c.body.radius();
    let nominal_time = f.length / c.body.speed();
    let mut obstacles = Vec::new();
    let statics = d.int(0, 2);
    for k in 0..statics {
        let p = place(d, "polygon", (k, statics), |d| {
            let p = polygon_near(d, &f, (0.2, 0.8), 0.8);
            clear_of(&p, &starts, f.g, r + 0.05, r + 0.1).then_some(p)
        })?;
        obstacles.push(static_obstacle(p));
    }
    let movers = d.int(1, 4);
    let mut kinds = Vec::new();
    for k in 0..movers {
        // A spiral's pose at t = 0 needs a cosine: validation judges its start instead.
        let m = place(d, "mover", (k, movers), |d| {
            let m = mover(d, &f, nominal_time);
            let spiral = m
                .motion
                .as_ref()
                .is_some_and(|s| s.kind == MotionKindSpec::Spiral);
            (spiral || common::keeps_clear(&m.polygon, &[start], r + 0.1)).then_some(m)
        })?;
        kinds.push(format!("{:?}", m.motion.as_ref().map(|s| s.kind)));
        obstacles.push(m);
    }
    d.note("movers", kinds);
    let tracker = d.chance(0.5).then(|| TrackerSpec {
        position_noise: Some(d.pick(&[0.01, 0.02, 0.05])),
        process_noise: Some(d.pick(&[0.2, 0.5, 1.0])),
        ..TrackerSpec::default()
    });
    Ok(Layout {
        start,
        goal: f.g,
        modes,
        landmarks,
        obstacles,
        tracker,
    })
}

/// One moving obstacle crossing the line at `a·D` around time `t_c`.
fn mover(d: &mut Draw, f: &Frame, nominal_time: f64) -> ObstacleSpec {
    let crossing = f.at(d.uniform(0.3, 0.8), 0.0);
    let t_c = d.uniform(0.3, 1.0) * nominal_time;
    let size = d.grid(0.15, 0.4, 0.05);
    let side = if d.chance(0.5) { 1.0 } else { -1.0 };
    let u = d.unit();
    let (polygon, motion) = if u < 0.4 {
        let v = d.grid(0.05, 0.4, 0.01);
        let dir = unit(add(scale(f.n, side), scale(f.e, d.uniform(-0.5, 0.5))));
        let origin = sub(crossing, scale(dir, v * t_c));
        let turn = if d.chance(0.7) {
            None
        } else {
            Some(d.grid(-0.3, 0.3, 0.05))
        };
        let motion = MotionSpec {
            velocity: Some([round_to(v * dir[0], 0.001), round_to(v * dir[1], 0.001)]),
            turn_rate: turn,
            ..motion(MotionKindSpec::ConstantVelocity)
        };
        (convex_polygon(d, origin, size), motion)
    } else if u < 0.7 {
        let centre = mm2(add(crossing, [d.uniform(-0.5, 0.5), d.uniform(-0.5, 0.5)]));
        let rate = d.grid(0.2, 1.0, 0.05) * if d.chance(0.5) { 1.0 } else { -1.0 };
        let motion = MotionSpec {
            centre: Some(centre),
            radius: Some(d.grid(0.3, 1.2, 0.05)),
            radial_rate: Some(d.pick(&[0.0, 0.0, 0.02, -0.02, 0.05])),
            angular_rate: Some(rate),
            phase: Some(d.grid(0.0, 6.2, 0.1)),
            ..motion(MotionKindSpec::Spiral)
        };
        (convex_polygon(d, centre, size), motion)
    } else {
        let half = d.uniform(0.5, 2.0);
        let v = d.grid(0.1, 0.5, 0.05);
        let (from, to) = (
            add(crossing, scale(f.n, side * half)),
            add(crossing, scale(f.n, -side * half)),
        );
        let points = d.int(2, 4);
        let t0 = (t_c - half / v).max(0.0);
        let t1 = t0 + 2.0 * half / v;
        let waypoints: Vec<[f64; 3]> = (0..points)
            .map(|k| {
                let s = k as f64 / (points - 1) as f64;
                let p = add(
                    add(from, scale(sub(to, from), s)),
                    scale(f.e, d.uniform(-0.2, 0.2)),
                );
                [
                    round_to(t0 + s * (t1 - t0), 0.1) + 0.1 * k as f64,
                    mm(p[0]),
                    mm(p[1]),
                ]
            })
            .collect();
        let motion = MotionSpec {
            waypoints: Some(waypoints),
            ..motion(MotionKindSpec::Path)
        };
        (convex_polygon(d, from, size), motion)
    };
    ObstacleSpec {
        name: None,
        polygon,
        motion: Some(motion),
        appears_at: d.chance(0.2).then(|| d.grid(0.5, 3.0, 0.5)),
    }
}

fn motion(kind: MotionKindSpec) -> MotionSpec {
    MotionSpec {
        kind,
        velocity: None,
        turn_rate: None,
        centre: None,
        radius: None,
        radial_rate: None,
        angular_rate: None,
        phase: None,
        waypoints: None,
    }
}

/// `two-mode`: two prior modes 0.6–2 m apart on either side of a wall (1–4 m long, along the
/// line, tilted by up to ±11°), the true start on either mode, the goal beyond; sometimes
/// one more polygon.
pub(super) fn two_mode(d: &mut Draw, c: &Common) -> Result<Layout, String> {
    let f = Frame::draw(d, 2.5, 5.0);
    let r = c.body.radius();
    let separation = d.grid(0.6, 2.0, 0.1);
    let other = mm2(add(f.s, scale(f.n, separation)));
    let (modes, start) = two_modes(d, f.s, other);
    let starts = start_points(start, &modes);
    let goal = round_cm(f.at(1.0, d.uniform(-0.5, separation + 0.5)));
    let wall = place(d, "the wall between the modes", (0, 1), |d| {
        let length = d.grid(1.0, 4.0, 0.1);
        let thickness = d.grid(0.05, 0.2, 0.01);
        let axis = unit(add(f.e, scale(f.n, d.uniform(-0.2, 0.2))));
        let centre = add(
            add(f.s, scale(f.n, separation / 2.0)),
            scale(f.e, d.uniform(0.0, 0.5) * f.length),
        );
        let p = rectangle(centre, axis, length, thickness);
        clear_of(&p, &starts, goal, r + 0.05, r + 0.1).then_some(p)
    })?;
    let mut obstacles = vec![static_obstacle(wall)];
    if d.chance(0.3) {
        let p = polygon_near(d, &f, (0.5, 0.9), 0.8);
        if clear_of(&p, &starts, goal, r + 0.05, r + 0.1) {
            obstacles.push(static_obstacle(p));
        }
    }
    let count = if d.chance(0.1) { 0 } else { d.int(1, 3) };
    let landmarks = landmarks(d, count, &[f.s, other, goal], 1.5, goal, 0.0);
    d.note("separation", separation);
    Ok(Layout {
        start,
        goal,
        modes,
        landmarks,
        obstacles,
        tracker: None,
    })
}

/// `lu-shapes`: 1–3 L- or U-shaped obstacles (arms 0.6–2 m, bars 0.1–0.3 m) between start
/// and goal, turned at random; in 25 % of the scenarios the goal sits in the first U's pocket
/// and in 30 % a landmark does.
pub(super) fn lu_shapes(d: &mut Draw, c: &Common) -> Result<Layout, String> {
    let f = Frame::draw(d, 3.0, 6.0);
    let (modes, start) = prior(d, f.s);
    let starts = start_points(start, &modes);
    let r = c.body.radius();
    let goal_in_pocket = d.chance(0.25);
    let landmark_in_pocket = d.chance(0.3);
    let count = d.int(1, 3);
    let mut obstacles = Vec::new();
    let mut goal = f.g;
    let mut pocket_landmark = None;
    let mut shapes = Vec::new();
    for k in 0..count {
        let in_pocket = k == 0 && goal_in_pocket;
        let (p, pocket, is_u) = place(d, "L/U shape", (k, count), |d| {
            let (p, pocket, is_u) = l_or_u(d, &f, in_pocket);
            clear_of(&p, &starts, goal, r + 0.1, r + 0.1).then_some((p, pocket, is_u))
        })?;
        if in_pocket {
            goal = round_cm(pocket);
        }
        if landmark_in_pocket && pocket_landmark.is_none() {
            pocket_landmark = Some(round_cm(pocket));
        }
        shapes.push(if is_u { "U" } else { "L" });
        obstacles.push(static_obstacle(p));
    }
    let count = landmark_count(d);
    let mut lms = landmarks(d, count, &[f.s, goal], 1.5, goal, 0.0);
    if let Some(p) = pocket_landmark {
        lms.insert(0, p);
        lms.truncate(3);
    }
    d.note("shapes", shapes);
    d.note("goal_in_pocket", goal_in_pocket);
    d.note("landmark_in_pocket", pocket_landmark.is_some());
    Ok(Layout {
        start,
        goal,
        modes,
        landmarks: lms,
        obstacles,
        tracker: None,
    })
}

/// One L or U (a U around the goal, opening to a random side, when `around_goal`), turned at
/// random, near the line: the polygon, the middle of its pocket, whether it is a U.
fn l_or_u(d: &mut Draw, f: &Frame, around_goal: bool) -> (Vec<P2>, P2, bool) {
    let axis = d.direction();
    let thickness = d.grid(0.1, 0.3, 0.05);
    let reference = f.at(d.uniform(0.25, 0.75), d.uniform(-1.2, 1.2));
    if around_goal || d.chance(0.5) {
        let width = d.grid(0.6, 2.0, 0.1);
        let depth = d.grid(0.5, 1.5, 0.1);
        let pocket_mid = scale(perp(axis), depth / 2.0);
        let base = if around_goal {
            sub(f.g, pocket_mid)
        } else {
            reference
        };
        (
            u_shape(base, axis, width, depth, thickness),
            add(base, pocket_mid),
            true,
        )
    } else {
        let (a, b) = (d.grid(0.6, 2.0, 0.1), d.grid(0.6, 2.0, 0.1));
        let inner = add(
            reference,
            add(scale(axis, a / 2.0), scale(perp(axis), b / 2.0)),
        );
        (l_shape(reference, axis, a, b, thickness), inner, false)
    }
}

/// `near-obstacles`: the start (50 %), the goal (30 %) or both (20 %) 1–30 cm (beyond the
/// body's radius) from an obstacle's edge, plus 0–3 more polygons between them.
pub(super) fn near_obstacles(d: &mut Draw, c: &Common) -> Result<Layout, String> {
    let r = c.body.radius();
    let u = d.unit();
    let (start_near, goal_near) = (!(0.5..0.8).contains(&u), u >= 0.5);
    let f = Frame::draw(d, 2.0, 5.0);
    let mut obstacles = Vec::new();
    let mut start = f.s;
    let mut goal = f.g;
    let near = |d: &mut Draw, at: P2| -> (Vec<P2>, P2, f64) {
        let size = d.grid(0.3, 1.2, 0.05);
        let p = if d.chance(0.5) {
            convex_polygon(d, at, size)
        } else {
            rectangle(at, d.direction(), size * 2.0, d.grid(0.05, 0.3, 0.05))
        };
        let gap = d.grid(0.01, 0.3, 0.01);
        let point = round_cm(beside(d, &p, r + gap));
        (p, point, gap)
    };
    if start_near {
        let (p, point, gap) = near(d, f.s);
        start = point;
        obstacles.push(p);
        d.note("start_gap", gap);
    }
    if goal_near {
        let (p, point, gap) = near(d, f.g);
        goal = point;
        obstacles.push(p);
        d.note("goal_gap", gap);
    }
    let clear = |p: P2| obstacles.iter().all(|q| point_polygon(p, q) >= r + 0.005);
    if !clear(start) {
        return Err("the start's obstacle overlaps it after rounding".into());
    }
    // The prior's modes clear of the obstacles next to them, the true start on the near
    // point (a two-mode prior puts its other mode elsewhere).
    let (modes, true_start) = (0..TRIES)
        .map(|_| prior(d, start))
        .find(|(modes, s)| {
            (!start_near || *s == start) && clear(*s) && modes.iter().all(|m| clear(m.centre()))
        })
        .ok_or("no prior clear of the obstacles next to the start")?;
    let starts = start_points(true_start, &modes);
    let g = Frame::between(start, goal);
    let more = d.int(0, 3);
    for k in 0..more {
        let p = place(d, "polygon", (k, more), |d| {
            let p = polygon_near(d, &g, (0.2, 0.8), 1.0);
            clear_of(&p, &starts, goal, r + 0.05, r + 0.1).then_some(p)
        })?;
        obstacles.push(p);
    }
    let count = landmark_count(d);
    let landmarks = landmarks(d, count, &[start, goal], 1.5, goal, 0.0);
    d.note("start_near", start_near);
    d.note("goal_near", goal_near);
    Ok(Layout {
        start: true_start,
        goal,
        modes,
        landmarks,
        obstacles: obstacles.into_iter().map(static_obstacle).collect(),
        tracker: None,
    })
}
