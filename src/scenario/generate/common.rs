//! What every family draws the same way: the robot, time step, noise, sensor, goal test and
//! planner weights (the values a new user would plausibly write, not the ones known to
//! work), the prior around the start, landmarks, and the assembly of a [`ScenarioSpec`]
//! with a horizon the goal is reachable in.

use super::draw::{mm2, round_to, Draw};
use super::plane::{add, dist, point_polygon, scale, P2};
use crate::planner::HorizonMode;
use crate::scenario::spec::{
    AggregationKind, ComponentSpec, LandmarkSpec, NoiseSpec, ObstacleSpec, Scalar, TrackerSpec,
};
use crate::scenario::ScenarioSpec;

/// Control periods a user picks (s); a horizon beyond [`MAX_DRAWN_HORIZON`] moves to the
/// next larger one.
const DT: [f64; 5] = [0.05, 0.1, 0.2, 0.25, 0.5];
/// Largest horizon the generator writes (steps): users keep problems small.
const MAX_DRAWN_HORIZON: usize = 120;
/// Largest `max_steps` the generator writes.
const MAX_DRAWN_STEPS: usize = 400;

/// The robot as drawn.
#[derive(Debug, Clone, Copy)]
pub(super) enum Body {
    /// Point robot: speed bound (m/s), body radius (m).
    Point { u_max: f64, radius: f64 },
    /// youBot: wheel-speed bound (rad/s), initial heading (rad).
    Mecanum { omega_max: f64, heading: f64 },
}

impl Body {
    /// Radius the generator keeps obstacles away from the start and goal with (m).
    pub fn radius(&self) -> f64 {
        match *self {
            Body::Point { radius, .. } => radius,
            Body::Mecanum { .. } => 0.35,
        }
    }

    /// Largest planar speed (m/s).
    pub fn speed(&self) -> f64 {
        match *self {
            Body::Point { u_max, .. } => u_max,
            Body::Mecanum { omega_max, .. } => 0.0475 * omega_max,
        }
    }
}

/// The knobs drawn the same way in every family.
pub(super) struct Common {
    pub body: Body,
    dt_index: usize,
    process_noise: f64,
    particles: usize,
    goal_radius: f64,
    goal_probability: f64,
    range: NoiseSpec,
    bearing: NoiseSpec,
    max_range: Option<f64>,
    softmin: bool,
    info_weight: f64,
    effort_weight: f64,
    receding: bool,
    homotopy_classes: Option<usize>,
    horizon_slack: f64,
    steps_factor: f64,
}

/// Draws the common knobs; the youBot with probability `mecanum` (else the point robot).
pub(super) fn common(d: &mut Draw, mecanum: f64) -> Common {
    let body = if d.chance(mecanum) {
        Body::Mecanum {
            omega_max: d.grid(8.0, 16.0, 1.0),
            heading: d.grid(-3.1, 3.1, 0.1),
        }
    } else {
        Body::Point {
            u_max: d.grid(0.3, 1.5, 0.1),
            radius: if d.chance(0.25) {
                0.0
            } else {
                d.grid(0.05, 0.25, 0.05)
            },
        }
    };
    let noise = |d: &mut Draw| NoiseSpec {
        sigma0: d.pick(&[0.005, 0.01, 0.01, 0.02, 0.05]),
        kappa: d.pick(&[0.01, 0.02, 0.03, 0.05, 0.05, 0.1]),
    };
    let mecanum = matches!(body, Body::Mecanum { .. });
    Common {
        body,
        dt_index: d.below(DT.len() as u64) as usize,
        process_noise: d.pick(&[0.005, 0.01, 0.02, 0.02, 0.03, 0.05]),
        particles: d.pick(&[200, 300, 500, 500, 1000]),
        goal_radius: d.grid(0.1, 0.3, 0.05),
        goal_probability: d.pick(&[0.8, 0.85, 0.9, 0.9, 0.95, 0.97]),
        range: noise(d),
        bearing: noise(d),
        max_range: d.chance(0.35).then(|| d.grid(2.0, 6.0, 0.5)),
        softmin: d.chance(0.15),
        info_weight: if mecanum {
            d.pick(&[0.1, 0.2, 0.5, 1.0, 2.0])
        } else {
            d.pick(&[0.5, 1.0, 2.0, 5.0, 10.0])
        },
        effort_weight: if mecanum {
            d.pick(&[0.01, 0.02, 0.05])
        } else {
            d.pick(&[0.5, 1.0, 2.0, 5.0])
        },
        receding: d.chance(0.25),
        homotopy_classes: d.chance(0.5).then(|| d.int(1, 4)),
        horizon_slack: d.grid(1.2, 2.5, 0.1),
        steps_factor: d.grid(1.5, 5.0, 0.5),
    }
}

/// One prior component in the plane (the heading is added for the youBot).
#[derive(Debug, Clone)]
pub(super) enum Mode {
    /// Gaussian: weight, mean, standard deviations (m).
    Gauss { weight: f64, mean: P2, std: P2 },
    /// Uniform box: weight, corners (m).
    Box { weight: f64, low: P2, high: P2 },
}

impl Mode {
    /// Centre (Gaussian mean, box centre).
    pub fn centre(&self) -> P2 {
        match self {
            Mode::Gauss { mean, .. } => *mean,
            Mode::Box { low, high, .. } => [(low[0] + high[0]) / 2.0, (low[1] + high[1]) / 2.0],
        }
    }
}

/// The prior a user writes around the true start `start`: one Gaussian (55 %; its mean on
/// the start, or off it by up to one σ per axis), two Gaussian modes 0.3–1.5 m apart with the
/// true start on one of them (30 %), or a uniform box (15 %). Returns the modes and the
/// true start (which moves onto a mode).
pub(super) fn prior(d: &mut Draw, start: P2) -> (Vec<Mode>, P2) {
    let u = d.unit();
    if u < 0.55 {
        let std = d.grid(0.05, 0.3, 0.01);
        let mean = if d.chance(0.5) {
            start
        } else {
            mm2([
                start[0] + d.uniform(-std, std),
                start[1] + d.uniform(-std, std),
            ])
        };
        d.note("prior", "gaussian");
        (
            vec![Mode::Gauss {
                weight: 1.0,
                mean,
                std: [std, std],
            }],
            start,
        )
    } else if u < 0.85 {
        let separation = d.grid(0.3, 1.5, 0.05);
        let other = mm2(add(start, scale(d.direction(), separation)));
        d.note("prior_separation", separation);
        two_modes(d, start, other)
    } else {
        let half = [d.grid(0.1, 0.5, 0.05), d.grid(0.1, 0.5, 0.05)];
        let c = mm2([
            start[0] + d.uniform(-0.5, 0.5) * half[0],
            start[1] + d.uniform(-0.5, 0.5) * half[1],
        ]);
        d.note("prior", "uniform");
        (
            vec![Mode::Box {
                weight: 1.0,
                low: mm2([c[0] - half[0], c[1] - half[1]]),
                high: mm2([c[0] + half[0], c[1] + half[1]]),
            }],
            start,
        )
    }
}

/// Two Gaussian modes at `a` and `b`, the true start on one of them (uniformly), weights
/// 0.3–0.7, σ 0.05–0.2 m each, in a random order.
pub(super) fn two_modes(d: &mut Draw, a: P2, b: P2) -> (Vec<Mode>, P2) {
    let w = d.grid(0.3, 0.7, 0.05);
    let mut modes = vec![
        Mode::Gauss {
            weight: w,
            mean: a,
            std: [d.grid(0.05, 0.2, 0.01); 2],
        },
        Mode::Gauss {
            weight: round_to(1.0 - w, 0.05),
            mean: b,
            std: [d.grid(0.05, 0.2, 0.01); 2],
        },
    ];
    let on_second = d.chance(0.5);
    if d.chance(0.5) {
        modes.swap(0, 1);
    }
    d.note("prior", "two_modes");
    d.note("true_mode_weight", if on_second { 1.0 - w } else { w });
    (modes, if on_second { b } else { a })
}

/// `count` landmarks uniform in the box around `points` grown by `grow` (m), on a 1 cm grid,
/// each at least `min_goal_distance` from `goal` (redrawn until it is).
pub(super) fn landmarks(
    d: &mut Draw,
    count: usize,
    points: &[P2],
    grow: f64,
    goal: P2,
    min_goal_distance: f64,
) -> Vec<P2> {
    let (lo, hi) = bounds(points);
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let p = [
            d.grid(lo[0] - grow, hi[0] + grow, 0.01),
            d.grid(lo[1] - grow, hi[1] + grow, 0.01),
        ];
        if dist(p, goal) >= min_goal_distance {
            out.push(p);
        }
    }
    out
}

/// The number of landmarks most families draw: none with probability 8 %, else 1–3.
pub(super) fn landmark_count(d: &mut Draw) -> usize {
    if d.chance(0.08) {
        0
    } else {
        d.int(1, 3)
    }
}

/// Bounding box of points.
pub(super) fn bounds(points: &[P2]) -> (P2, P2) {
    points
        .iter()
        .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(l, h), p| {
            (
                [l[0].min(p[0]), l[1].min(p[1])],
                [h[0].max(p[0]), h[1].max(p[1])],
            )
        })
}

/// Whether `polygon` keeps at least `gap` (m) from every point.
pub(super) fn keeps_clear(polygon: &[P2], points: &[P2], gap: f64) -> bool {
    points.iter().all(|&p| point_polygon(p, polygon) >= gap)
}

/// A family's drawing: where things are.
pub(super) struct Layout {
    pub start: P2,
    pub goal: P2,
    pub modes: Vec<Mode>,
    pub landmarks: Vec<P2>,
    pub obstacles: Vec<ObstacleSpec>,
    pub tracker: Option<TrackerSpec>,
}

/// The scenario of `layout` with the common knobs: the horizon is the straight-line travel
/// time from the farthest of the start and the prior's centres at full speed times the
/// drawn slack (1.2–2.5), rounded up to 5 steps, at least 10; `max_steps` the horizon times
/// 1.5–5, rounded up to 10, at least the horizon + 20, at most 400.
pub(super) fn assemble(d: &mut Draw, name: &str, c: &Common, layout: Layout) -> ScenarioSpec {
    let mut spec = match c.body {
        Body::Point { u_max, radius } => {
            let mut s = ScenarioSpec::point_robot(name, layout.start, layout.goal);
            s.robot.u_max = Some(u_max);
            s.robot.radius = (radius > 0.0).then_some(radius);
            s
        }
        Body::Mecanum { omega_max, heading } => ScenarioSpec::mecanum(
            name,
            [layout.start[0], layout.start[1], heading],
            layout.goal,
            omega_max,
        ),
    };
    let heading = match c.body {
        Body::Mecanum { heading, .. } => Some(heading),
        Body::Point { .. } => None,
    };
    let farthest = std::iter::once(layout.start)
        .chain(layout.modes.iter().map(Mode::centre))
        .map(|p| dist(p, layout.goal))
        .fold(0.0, f64::max);
    let (dt, horizon) = horizon(c, farthest);
    spec.dt = dt;
    spec.planner.horizon = horizon;
    let steps = (horizon as f64 * c.steps_factor / 10.0).ceil() as usize * 10;
    spec.max_steps = steps
        .max(horizon + 20)
        .min(MAX_DRAWN_STEPS.max(horizon + 20));
    spec.robot.process_noise = Scalar::One(c.process_noise);
    spec.belief.particles = c.particles;
    spec.belief.initial = layout.modes.iter().map(|m| component(m, heading)).collect();
    spec.goal.radius = c.goal_radius;
    spec.goal.probability = c.goal_probability;
    spec.sensor.range = Some(c.range);
    spec.sensor.bearing = Some(c.bearing);
    spec.sensor.max_range = c.max_range;
    if c.softmin {
        spec.sensor.info_aggregation = AggregationKind::Softmin;
    }
    spec.landmarks = layout
        .landmarks
        .iter()
        .map(|&position| LandmarkSpec { position })
        .collect();
    spec.obstacles = layout.obstacles;
    spec.tracker = layout.tracker;
    spec.planner.info_weight = c.info_weight;
    spec.planner.effort_weight = Some(vec![c.effort_weight; if heading.is_some() { 4 } else { 2 }]);
    spec.planner.horizon_mode = if c.receding {
        HorizonMode::Receding
    } else {
        HorizonMode::Shrinking
    };
    spec.planner.homotopy_classes = c.homotopy_classes;
    note_common(d, c, &spec);
    spec
}

/// The control period and horizon: the drawn period, moved to the next larger one while
/// the horizon would exceed [`MAX_DRAWN_HORIZON`].
fn horizon(c: &Common, distance: f64) -> (f64, usize) {
    let mut i = c.dt_index.min(DT.len() - 1);
    loop {
        let dt = DT[i];
        let steps = (c.horizon_slack * distance / (c.body.speed() * dt) / 5.0).ceil() as usize * 5;
        let k = steps.max(10);
        if k <= MAX_DRAWN_HORIZON || i + 1 == DT.len() {
            return (dt, k);
        }
        i += 1;
    }
}

fn component(m: &Mode, heading: Option<f64>) -> ComponentSpec {
    let with_heading = |v: P2, h: f64| {
        let mut v = v.to_vec();
        if heading.is_some() {
            v.push(h);
        }
        v
    };
    let h = heading.unwrap_or(0.0);
    match m {
        Mode::Gauss { weight, mean, std } => {
            ComponentSpec::gaussian(*weight, with_heading(*mean, h), with_heading(*std, 0.1))
        }
        Mode::Box { weight, low, high } => ComponentSpec::uniform(
            *weight,
            with_heading(*low, h - 0.1),
            with_heading(*high, h + 0.1),
        ),
    }
}

fn note_common(d: &mut Draw, c: &Common, spec: &ScenarioSpec) {
    match c.body {
        Body::Point { u_max, radius } => {
            d.note("model", "holonomic2d");
            d.note("u_max", u_max);
            d.note("radius", radius);
        }
        Body::Mecanum { omega_max, .. } => {
            d.note("model", "mecanum");
            d.note("omega_max", omega_max);
        }
    }
    d.note("dt", spec.dt);
    d.note("horizon", spec.planner.horizon);
    d.note("horizon_slack", c.horizon_slack);
    d.note("receding", c.receding);
    d.note("max_steps", spec.max_steps);
    d.note("process_noise", c.process_noise);
    d.note("particles", c.particles);
    d.note("goal_radius", c.goal_radius);
    d.note("goal_probability", c.goal_probability);
    d.note("range_noise", vec![c.range.sigma0, c.range.kappa]);
    d.note("bearing_noise", vec![c.bearing.sigma0, c.bearing.kappa]);
    d.note("max_range", c.max_range);
    d.note("softmin", c.softmin);
    d.note("info_weight", c.info_weight);
    d.note("effort_weight", c.effort_weight);
    d.note("homotopy_classes", c.homotopy_classes);
    d.note("landmarks", spec.landmarks.len());
    d.note("obstacles", spec.obstacles.len());
    d.note("prior_components", spec.belief.initial.len());
}
