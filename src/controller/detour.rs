//! Localisation detours (issue 13, `docs/deviations.md`): when the belief parked at the goal
//! stops getting narrower below the goal probability, the robot drives to a point next to a
//! landmark, stays while its position variance keeps falling, and comes back.
//!
//! The paper's cost cannot do this: its information term weighs `tr(S_t)` by the distance
//! to the landmarks along one plan to the goal, and once the robot is parked there a detour
//! to a landmark and back never pays for its effort within one horizon. The detour is a
//! change of the plan's terminal state `x_g` (SPEC §3) for a while; the planner, its cost and
//! its barrier are the paper's.
//!
//! A detour is started only when it can pay, judged by the certainty forecast
//! ([`crate::belief::Forecast`]: the Kalman covariance recursion of the linearised models
//! from the belief's second moment now, along a way at full speed, then parked at the goal
//! for the steps left, at most [`FORECAST_PARK_STEPS`]; its goal probability is the mass of
//! the forecast Gaussian in the goal disc). The first plan to the goal is forecast along its
//! positions, and once settled at the goal, staying there. A detour is made when that
//! forecasts less than the goal probability (or the goal probability has already stopped
//! rising at the goal) and the best detour — to a
//! point next to one landmark, [`LOCALISE_STEPS`] steps there, back along the homotopy
//! explorer's path — forecasts at least the goal probability and fits in the steps left.
//! The forecast decides only whether to go; the filter's own belief decides arrival.
//!
//! At the detour point the robot may leave once the position variance (trace) is below half
//! of what the dead-reckoned way back allows: with `q = tr(G Gᵀ)·dt` per step and `n` steps
//! back, `σ² = n q / 2` and the isotropic mass `1 − exp(−r²/(2σ²))`.

use crate::belief::{step_variance, variance_for, Forecast, FORECAST_PARK_STEPS};
use crate::geometry::{nearest_on_segment, Ellipse};
use crate::model::{MotionModel, Sensor};
use crate::planner::candidate_paths;
use nalgebra::{DMatrix, Vector2};

/// Steps at the detour point without the position variance falling by [`LOCALISE_PROGRESS`]
/// before the robot goes back to the goal.
pub const LOCALISE_PATIENCE: usize = 5;

/// A fall of the position variance by less than this share does not count as progress at
/// the detour point.
pub const LOCALISE_PROGRESS: f64 = 0.05;

/// Most steps spent at a detour point.
pub const LOCALISE_MAX_STEPS: usize = 30;

/// Steps at the detour point the forecast and the time check count with.
pub const LOCALISE_STEPS: usize = 10;

/// A detour is given up when the robot has not reached its point after this many times the
/// steps the way there takes at full speed.
pub const DETOUR_SLACK: f64 = 2.0;

/// A detour point keeps every body ball outside this level set `(c − c_e)ᵀP(c − c_e)` of
/// every barrier ellipse (1 is the ellipse), so a plan can end there.
pub const CLEARANCE: f64 = 1.25;

/// Consecutive steps without a collision-free plan after which a detour is given up.
pub const HELD_STEPS: usize = 3;

/// Distances (m) from a landmark tried for the detour point, beyond the standoff.
const RINGS: [f64; 4] = [0.5, 0.75, 1.0, 1.5];

/// Directions tried on each ring.
const DIRECTIONS: usize = 16;

/// Where a detour stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    /// Driving to the detour point.
    Going,
    /// At the detour point: the best position variance and the steps since it last fell.
    Localising {
        /// Steps at the point.
        steps: usize,
        /// Smallest position variance (m²) there so far.
        best: f64,
        /// Steps since it last fell by [`LOCALISE_PROGRESS`].
        since_best: usize,
    },
}

/// A localisation detour under way.
#[derive(Debug, Clone, PartialEq)]
pub struct Detour {
    /// Index of the landmark visited.
    pub landmark: usize,
    /// The plan's terminal state while on the detour: the goal state with its position
    /// moved to the detour point.
    pub target: Vec<f64>,
    /// Phase.
    pub phase: Phase,
    /// Steps since the detour began.
    pub steps: usize,
    /// Steps the way to the point may take before the detour is given up.
    pub going_limit: usize,
    /// Position variance (m²) at which the robot may leave the point: the goal probability
    /// would pass on the dead-reckoned way back (0 when no variance is small enough).
    pub enough: f64,
    /// Steps of the way back at full speed.
    pub back_steps: usize,
    /// The forecast goal probability after the detour.
    pub forecast: f64,
    /// The forecast goal probability of the way to the goal without the detour (`None`
    /// when it was not forecast: the goal probability had stopped rising there).
    pub without: Option<f64>,
    /// The explorer's way there (a polyline from where the detour began to its point): the
    /// horizon on the detour is the straight-line bound times how much longer what is left
    /// of it is ([`remaining_factor`]).
    pub there_way: Vec<[f64; 2]>,
    /// As `there_way`, for the way back (from the detour point to the goal).
    pub back_way: Vec<[f64; 2]>,
}

/// Slack on the horizon of a detour's ways there and back (over the explorer's path at
/// full speed). The process noise widens the belief at every step of the way back, so a
/// step of slack is a step's spread more on arrival; 1.25 until session 37, when 1.1
/// measured better on the generated suite over nine run seeds (`docs/deviations.md`).
pub const HORIZON_SLACK: f64 = 1.1;

/// The steps the closed loop takes for a way of `n` steps at full speed: the horizon it
/// plans the way with (the reach with its slack, [`super::agent::REACH_SLACK`], and
/// [`HORIZON_SLACK`]), shortened by one step per step from there on.
fn trip_steps(n: usize) -> usize {
    ((n as f64 * super::agent::REACH_SLACK).ceil() * HORIZON_SLACK).ceil() as usize + 1
}

/// What a detour decision needs to know.
pub struct Inputs<'a> {
    /// The motion model (planar speed and process noise).
    pub model: &'a dyn MotionModel,
    /// The sensor (its Jacobian, noise and visibility along the way).
    pub sensor: &'a dyn Sensor,
    /// The belief's second moment about the estimate now (`n_x × n_x`).
    pub s0: &'a DMatrix<f64>,
    /// The positions of the way to the goal, one per step from the estimate (the first
    /// plan's; settled at the goal, the estimate alone: staying), forecast before a detour
    /// is considered; `None` when the goal probability has already stopped rising at the
    /// goal (staying failed).
    pub way: Option<&'a [[f64; 2]]>,
    /// Control period (s).
    pub dt: f64,
    /// The estimate now.
    pub x_hat: &'a [f64],
    /// The goal state, radius (m) and probability.
    pub goal: &'a [f64],
    /// Goal radius (m).
    pub radius: f64,
    /// Goal probability to pass.
    pub probability: f64,
    /// How far above `probability` the way must be forecast to need no detour
    /// (`planner.localise_margin`).
    pub margin: f64,
    /// The sensor's landmarks.
    pub landmarks: &'a [[f64; 2]],
    /// Landmarks not to visit (their detour point could not be reached).
    pub skip: &'a [usize],
    /// Ellipses the paths go around (the homotopy explorer's).
    pub ellipses: &'a [Ellipse],
    /// Whether the body with its position at a point is clear of every barrier ellipse
    /// (with room to spare: a plan must be able to end there).
    pub free: &'a dyn Fn([f64; 2]) -> bool,
    /// Distance (m) of the preferred detour point from its landmark.
    pub standoff: f64,
    /// Closed-loop steps left before `max_steps`.
    pub steps_left: usize,
}

/// The explorer's shortest path from `a` to `b` around `ellipses` (`None`: no path); the
/// straight line without ellipses.
fn path(a: [f64; 2], b: [f64; 2], ellipses: &[Ellipse]) -> Option<Vec<[f64; 2]>> {
    if ellipses.is_empty() {
        return Some(vec![a, b]);
    }
    let (paths, _) = candidate_paths(a, b, ellipses, 1);
    paths.into_iter().next().map(|p| p.points)
}

/// How much longer than the straight line from `x` to the way's end what is left of
/// `way` is (≥ 1): from `x` to its nearest point on the way (on the later leg of two as
/// near), then along the way to its end.
///
/// The whole way's factor (its length over the straight line between its ends), applied
/// to what is left of it, overstates the rest once the robot has gone round what the way
/// bends about: on the straight last stretch of `walls-s2-001`'s way back round a wall
/// (factor 1.6) every replan asked for 60 % more steps than the straight line takes, the
/// committed horizon was never in reach and restarted, and the last 1.2 m took 9 steps
/// instead of 2.
pub(crate) fn remaining_factor(way: &[[f64; 2]], x: [f64; 2]) -> f64 {
    let Some(&end) = way.last() else {
        return 1.0;
    };
    let straight = (end[0] - x[0]).hypot(end[1] - x[1]);
    if straight <= 1e-9 {
        return 1.0;
    }
    // The nearest point of each segment, and what is left of the way from it.
    let mut left = length(way);
    let mut best = (f64::INFINITY, straight);
    for w in way.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let seg = (dx * dx + dy * dy).sqrt();
        let t = nearest_on_segment(x, a, b);
        let (px, py) = (a[0] + t * dx, a[1] + t * dy);
        let off = (x[0] - px).hypot(x[1] - py);
        // Of two legs as near, the later one (round a corner, the leg ahead).
        if off <= best.0 {
            best = (off, off + left - t * seg);
        }
        left -= seg;
    }
    (best.1 / straight).max(1.0)
}

/// Length (m) of a polyline.
fn length(points: &[[f64; 2]]) -> f64 {
    points
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

/// The forecast of `inp`'s belief now.
fn forecast_now<'a>(inp: &Inputs<'a>) -> Forecast<'a> {
    let here = [inp.x_hat[0], inp.x_hat[1]];
    Forecast::new(
        inp.model,
        inp.sensor,
        inp.dt,
        inp.x_hat,
        here,
        inp.s0.clone(),
    )
}

/// The detour point of `landmark`: `standoff` from it towards the goal, else the first
/// point on rings around it (nearest the goal first) outside every ellipse and `free`.
fn detour_point(
    landmark: [f64; 2],
    goal: [f64; 2],
    standoff: f64,
    ellipses: &[Ellipse],
    body_free: &dyn Fn([f64; 2]) -> bool,
) -> Option<[f64; 2]> {
    let free = |p: [f64; 2]| {
        let v = Vector2::new(p[0], p[1]);
        p.iter().all(|c| c.is_finite())
            && ellipses.iter().all(|e| e.value(&v) > 1.0)
            && body_free(p)
    };
    let (dx, dy) = (goal[0] - landmark[0], goal[1] - landmark[1]);
    let d = dx.hypot(dy);
    let towards = if d > 1e-9 {
        [dx / d, dy / d]
    } else {
        [1.0, 0.0]
    };
    let first = [
        landmark[0] + standoff * towards[0],
        landmark[1] + standoff * towards[1],
    ];
    if free(first) {
        return Some(first);
    }
    let mut ring: Vec<[f64; 2]> = Vec::with_capacity(DIRECTIONS);
    for r in RINGS.iter().map(|k| k.max(standoff)) {
        ring.clear();
        ring.extend((0..DIRECTIONS).map(|i| {
            let a = std::f64::consts::TAU * i as f64 / DIRECTIONS as f64;
            [landmark[0] + r * a.cos(), landmark[1] + r * a.sin()]
        }));
        let dist = |p: &[f64; 2]| (p[0] - goal[0]).hypot(p[1] - goal[1]);
        ring.sort_by(|a, b| dist(a).total_cmp(&dist(b)));
        if let Some(p) = ring.iter().copied().find(|p| free(*p)) {
            return Some(p);
        }
    }
    None
}

/// Why no detour is made ([`plan`]).
#[derive(Debug, Clone, PartialEq)]
pub enum NoDetour {
    /// The way to the goal given to [`plan`] is forecast to pass the goal probability
    /// (its forecast goal probability): the robot needs no detour yet.
    Certified(f64),
    /// No landmark's detour can pay (a clause per landmark, or why none was tried).
    NonePays(String),
}

impl std::fmt::Display for NoDetour {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Certified(p) => write!(
                f,
                "the plan to the goal is forecast to reach a goal probability of {p:.3}"
            ),
            Self::NonePays(why) => f.write_str(why),
        }
    }
}

/// The detour to make now, or why none is made: the plan to the goal (`way`) is forecast,
/// if given, and, for every landmark, its detour point, the ways there (from the
/// estimate) and back (to the goal) around the ellipses and the round trip (the way there,
/// [`LOCALISE_STEPS`] at the point, the way back) within the steps left; the detour whose
/// forecast goal probability is highest (the shorter round trip on a tie) is made when it
/// passes the goal probability and the plan to the goal does not.
///
/// # Errors
/// Why no detour is made ([`NoDetour`]; its text is a sentence for the verdict).
pub fn plan(inp: &Inputs<'_>) -> Result<Detour, NoDetour> {
    if inp.landmarks.is_empty() {
        return Err(NoDetour::NonePays("the sensor has no landmark".into()));
    }
    let goal = [inp.goal[0], inp.goal[1]];
    let here = [inp.x_hat[0], inp.x_hat[1]];
    let park = |used: usize| inp.steps_left.saturating_sub(used).min(FORECAST_PARK_STEPS);
    let mut without = None;
    if let Some(way) = inp.way {
        let mut f = forecast_now(inp);
        let n = f.through(way);
        let straight = f.park_best(goal, park(n), inp.radius);
        if straight >= inp.probability + inp.margin {
            return Err(NoDetour::Certified(straight));
        }
        without = Some(straight);
    }
    let q = step_variance(inp.model, inp.goal, inp.dt);
    let need = variance_for(inp.probability, inp.radius);
    let mut best: Option<(f64, usize, Detour)> = None;
    let mut why = Vec::new();
    for (j, &l) in inp.landmarks.iter().enumerate() {
        if inp.skip.contains(&j) {
            why.push(format!(
                "landmark {j}: its detour point could not be reached"
            ));
            continue;
        }
        let Some(p) = detour_point(l, goal, inp.standoff, inp.ellipses, inp.free) else {
            why.push(format!("landmark {j}: no free point within 1.5 m"));
            continue;
        };
        let (Some(there), Some(back)) = (path(here, p, inp.ellipses), path(p, goal, inp.ellipses))
        else {
            why.push(format!("landmark {j}: no path there and back"));
            continue;
        };
        let mut f = forecast_now(inp);
        let n_there = f.along(&there);
        f.park(p, LOCALISE_STEPS);
        let n_back = f.along(&back);
        let round_trip = trip_steps(n_there) + LOCALISE_STEPS + trip_steps(n_back);
        if round_trip > inp.steps_left {
            why.push(format!(
                "landmark {j}: the round trip takes {round_trip} steps, {} left",
                inp.steps_left
            ));
            continue;
        }
        let mass = f.park_best(goal, park(round_trip), inp.radius);
        if mass < inp.probability {
            why.push(format!(
                "landmark {j}: {:.1} m from the goal, a detour there is forecast to reach {mass:.3}",
                length(&back)
            ));
            continue;
        }
        let better = best
            .as_ref()
            .is_none_or(|(m, n, _)| mass > *m || (mass == *m && round_trip < *n));
        if !better {
            continue;
        }
        let mut target = inp.goal.to_vec();
        target[0] = p[0];
        target[1] = p[1];
        let spread = n_back as f64 * q;
        best = Some((
            mass,
            round_trip,
            Detour {
                landmark: j,
                target,
                phase: Phase::Going,
                steps: 0,
                going_limit: (DETOUR_SLACK * n_there as f64).ceil() as usize,
                enough: (need - spread).max(0.0),
                back_steps: n_back,
                forecast: mass,
                without,
                there_way: there,
                back_way: back,
            },
        ));
    }
    best.map(|(_, _, d)| d)
        .ok_or_else(|| NoDetour::NonePays(why.join("; ")))
}

/// What the detour does after an observation.
#[derive(Debug, Clone, PartialEq)]
pub enum Next {
    /// Keep going (or keep localising).
    Stay,
    /// The detour point is reached: localise there.
    Arrived,
    /// Localised: back to the goal (position variance at the point, best there).
    Back {
        /// Position variance (m²) now.
        variance: f64,
    },
    /// The point was not reached in time: back to the goal.
    GiveUp,
}

impl Detour {
    /// One step of the detour after an observation: `x_hat` the estimate, `variance` the
    /// belief's position variance (trace, m²), `arrive` the distance (m) from the point that
    /// counts as arrived.
    pub fn advance(&mut self, x_hat: &[f64], variance: f64, arrive: f64) -> Next {
        self.steps += 1;
        let d = (x_hat[0] - self.target[0]).hypot(x_hat[1] - self.target[1]);
        match &mut self.phase {
            Phase::Going if d <= arrive => {
                self.phase = Phase::Localising {
                    steps: 0,
                    best: variance,
                    since_best: 0,
                };
                Next::Arrived
            }
            Phase::Going if self.steps > self.going_limit => Next::GiveUp,
            Phase::Going => Next::Stay,
            Phase::Localising {
                steps,
                best,
                since_best,
            } => {
                *steps += 1;
                if variance < *best * (1.0 - LOCALISE_PROGRESS) {
                    *best = variance;
                    *since_best = 0;
                } else {
                    *since_best += 1;
                    *best = best.min(variance);
                }
                let done = variance <= 0.5 * self.enough
                    || *since_best >= LOCALISE_PATIENCE
                    || *steps >= LOCALISE_MAX_STEPS;
                if done {
                    Next::Back { variance }
                } else {
                    Next::Stay
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::fixtures::{robot, sensor};
    use crate::model::{Holonomic2d, RangeBearing};

    struct Case {
        model: Holonomic2d,
        sensor: RangeBearing,
        landmarks: Vec<[f64; 2]>,
        s0: DMatrix<f64>,
    }

    impl Case {
        fn new(noise: f64, landmarks: &[[f64; 2]], spread: f64) -> Self {
            Self {
                model: robot(noise),
                sensor: sensor(landmarks),
                landmarks: landmarks.to_vec(),
                s0: DMatrix::identity(2, 2) * spread * spread,
            }
        }

        fn inputs<'a>(&'a self, ellipses: &'a [Ellipse], steps_left: usize) -> Inputs<'a> {
            Inputs {
                model: &self.model,
                sensor: &self.sensor,
                s0: &self.s0,
                way: None,
                dt: 0.1,
                x_hat: &[0.0, 0.0],
                goal: &[0.0, 0.0],
                radius: 0.1,
                probability: 0.95,
                margin: 0.0,
                landmarks: &self.landmarks,
                skip: &[],
                ellipses,
                free: &|_| true,
                standoff: 0.3,
                steps_left,
            }
        }
    }

    #[test]
    fn a_way_forecast_within_the_margin_of_the_goal_probability_is_not_certified() {
        let case = Case::new(0.05, &[[0.0, 1.0]], 0.05);
        let way = [[0.0, 0.0]];
        let mut inp = case.inputs(&[], 300);
        inp.way = Some(&way);
        inp.probability = 0.3;
        let Err(NoDetour::Certified(f)) = plan(&inp) else {
            panic!("staying should pass 0.3")
        };
        assert!(f > 0.35 && f < 0.95, "{f}");
        // Without a margin a way forecast 0.01 above the goal probability needs no detour;
        // with one of 0.03 it is not enough, and the landmark's detour is weighed.
        inp.probability = f - 0.01;
        assert!(matches!(plan(&inp), Err(NoDetour::Certified(g)) if g == f));
        inp.margin = 0.03;
        match plan(&inp) {
            Ok(d) => assert_eq!(d.without, Some(f)),
            Err(NoDetour::NonePays(why)) => assert!(why.contains("landmark 0"), "{why}"),
            Err(other) => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_belief_at_a_goal_far_from_the_landmarks_detours_to_the_best_one() {
        // Parked at the goal 6 m and 4 m from the landmarks, σ = 0.3 m, σ_w = 0.015 m/√s: the
        // readings there (σ ≈ 1.0 and 0.7) hold tr Σ near 7e-3 m², above the 3.3e-3 m² that
        // 0.95 within 0.1 m needs; back from the nearer landmark (37 steps) it is 1.7e-3.
        let c = Case::new(0.015, &[[6.0, 0.0], [0.0, 4.0]], 0.3);
        // The plan to the goal: standing there.
        let stay = [[0.0, 0.0]];
        let mut inp = c.inputs(&[], 400);
        inp.way = Some(&stay);
        let d = plan(&inp).unwrap();
        assert_eq!(d.landmark, 1);
        assert!(d.target[0].abs() < 1e-12 && (d.target[1] - 3.7).abs() < 1e-12);
        // 3.7 m at 0.1 m per step.
        assert_eq!(d.back_steps, 37);
        assert_eq!(d.going_limit, 74);
        assert!(d.enough > 0.0 && d.forecast >= 0.95, "{d:?}");
        // Near a landmark the goal is certified where it is: no detour.
        let c = Case::new(0.005, &[[0.0, 0.4]], 0.3);
        let mut inp = c.inputs(&[], 400);
        inp.way = Some(&stay);
        let why = plan(&inp).unwrap_err().to_string();
        assert!(why.contains("the plan to the goal is forecast"), "{why}");
        // …unless the goal probability has already stopped rising there.
        assert_eq!(plan(&c.inputs(&[], 400)).unwrap().landmark, 0);
    }

    #[test]
    fn no_detour_when_the_way_back_spreads_the_belief_too_much_or_time_is_short() {
        // σ_w = 0.5 m/√s: 22 steps back add 2·0.25·0.1·22 = 1.1 m² minus what the weak
        // readings on the way take off — far more than 0.1 m at 0.95 allows.
        let c = Case::new(0.5, &[[0.0, 2.5]], 0.3);
        let why = plan(&c.inputs(&[], 400)).unwrap_err().to_string();
        assert!(why.contains("forecast to reach"), "{why}");
        let c = Case::new(0.005, &[[0.0, 2.5]], 0.3);
        let why = plan(&c.inputs(&[], 40)).unwrap_err().to_string();
        assert!(why.contains("round trip takes"), "{why}");
        let c = Case::new(0.005, &[], 0.3);
        let why = plan(&c.inputs(&[], 400)).unwrap_err().to_string();
        assert!(why.contains("no landmark"), "{why}");
    }

    #[test]
    fn a_detour_point_inside_an_ellipse_moves_to_a_free_ring_point() {
        let c = Case::new(0.005, &[[0.0, 2.5]], 0.3);
        // A disc of radius 0.6 m around the landmark: the standoff point is inside.
        let e = [Ellipse::new(
            Vector2::new(0.0, 2.5),
            nalgebra::Matrix2::identity() / 0.36,
        )];
        let d = plan(&c.inputs(&e, 400)).unwrap();
        let p = Vector2::new(d.target[0], d.target[1]);
        assert!(e[0].value(&p) > 1.0);
        assert!((p - Vector2::new(0.0, 2.5)).norm() <= 0.75 + 1e-9);
    }

    #[test]
    fn the_robot_localises_until_the_variance_stops_falling_then_goes_back() {
        let c = Case::new(0.005, &[[0.0, 2.5]], 0.3);
        let mut d = plan(&c.inputs(&[], 400)).unwrap();
        assert_eq!(d.advance(&[0.0, 1.0], 0.1, 0.1), Next::Stay);
        assert_eq!(d.advance(&[0.0, 2.15], 0.05, 0.1), Next::Arrived);
        // Falling variance: stays; flat (but above `enough`) for LOCALISE_PATIENCE steps: back.
        assert_eq!(d.advance(&[0.0, 2.2], 0.04, 0.1), Next::Stay);
        let flat = 0.04;
        assert!(flat > 0.5 * d.enough);
        let mut n = 0;
        while d.advance(&[0.0, 2.2], flat, 0.1) == Next::Stay {
            n += 1;
            assert!(n < 20);
        }
        assert_eq!(n + 1, LOCALISE_PATIENCE);
        // A variance below half of `enough` ends it at once.
        let mut d = plan(&c.inputs(&[], 400)).unwrap();
        d.advance(&[0.0, 2.2], 0.05, 0.1);
        assert!(matches!(
            d.advance(&[0.0, 2.2], 0.4 * d.enough, 0.1),
            Next::Back { .. }
        ));
    }

    #[test]
    fn a_detour_point_never_reached_is_given_up() {
        let c = Case::new(0.005, &[[0.0, 2.5]], 0.3);
        let mut d = plan(&c.inputs(&[], 400)).unwrap();
        let mut n = 0;
        while d.advance(&[0.0, 0.0], 0.1, 0.1) == Next::Stay {
            n += 1;
        }
        assert_eq!(n, d.going_limit);
    }

    #[test]
    fn what_is_left_of_a_way_is_measured_from_the_nearest_point_on_it() {
        // An L: 3 m east, then 4 m north; straight from start to end 5 m.
        let way = [[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]];
        let f = |x: [f64; 2]| remaining_factor(&way, x);
        // From its start: the whole way's factor.
        assert!((f([0.0, 0.0]) - 7.0 / 5.0).abs() < 1e-12);
        // Half-way along the first leg: 1.5 + 4 m left over √(1.5² + 4²).
        assert!((f([1.5, 0.0]) - 5.5 / 1.5f64.hypot(4.0)).abs() < 1e-12);
        // Round the corner only the straight last leg is left: 1, not the way's 1.4.
        assert!((f([3.0, 1.0]) - 1.0).abs() < 1e-12);
        // Off the way, the distance to it counts too; of two legs as near, the later one:
        // from (2, 1), 1 m to (3, 1) on the second leg, then 3 m north.
        assert!((f([2.0, 1.0]) - 4.0 / 1.0f64.hypot(3.0)).abs() < 1e-12);
        // Nearer the first leg: 0.5 m to (1, 0), then 2 + 4 m.
        assert!((f([1.0, 0.5]) - 6.5 / 2.0f64.hypot(3.5)).abs() < 1e-12);
        // Never below 1, and 1 at the end or for an empty way.
        assert_eq!(f([3.0, 4.0]), 1.0);
        assert_eq!(remaining_factor(&[], [1.0, 1.0]), 1.0);
        for i in 0..50 {
            let x = [-1.0 + 0.11 * i as f64, 0.5 - 0.07 * i as f64];
            assert!(f(x) >= 1.0, "{x:?}: {}", f(x));
        }
    }
}
