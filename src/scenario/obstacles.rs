//! Obstacle entries of a scenario: polygons and motions validated into the [`World`], their
//! ellipses, and the checks that the start and the goal are clear of them.

use super::spec::{MotionKindSpec, MotionSpec, ScenarioSpec};
use crate::geometry::{Ellipse, Polygon, DEFAULT_INFLATE_K, DEFAULT_MVEE_TOL, MIN_INFLATE_K};
use crate::model::Footprint;
use crate::model::MotionModel;
use crate::planner::{BarrierEllipse, BodyBall};
use crate::world::{Motion, Obstacle, World};
use crate::{Error, Result};
use nalgebra::Vector2;
use std::path::Path;

/// Largest number of obstacles accepted.
pub const MAX_OBSTACLES: usize = 500;

/// What the planner and the loop need of the obstacles, computed once.
pub(crate) struct ObstacleSetup {
    pub world: World,
    pub barrier_frames: Vec<Vec<Vec<BarrierEllipse>>>,
    pub homotopy_ellipses: Vec<Ellipse>,
}

#[allow(clippy::too_many_arguments)] // the scenario pieces the obstacle checks need
pub(crate) fn setup(
    spec: &ScenarioSpec,
    file: &Path,
    model: &dyn MotionModel,
    balls: &[BodyBall],
    footprint: &Footprint,
    start: &[f64],
    goal: &[f64],
    axis_points: usize,
) -> Result<ObstacleSetup> {
    let fail = |key: String, message: String| Error::Scenario {
        file: file.to_path_buf(),
        key,
        message,
    };
    if spec.obstacles.len() > MAX_OBSTACLES {
        return Err(fail(
            "obstacles".into(),
            format!(
                "{} obstacles exceed the limit {MAX_OBSTACLES} (a resource bound: the compile-time constant slap::scenario::MAX_OBSTACLES; raise it in src/scenario/obstacles.rs and rebuild if you need more)",
                spec.obstacles.len()
            ),
        ));
    }
    let b = spec.planner.barrier.clone().unwrap_or_default();
    let inflate_k = b.inflate_k.unwrap_or(DEFAULT_INFLATE_K);
    if !(MIN_INFLATE_K..=64).contains(&inflate_k) {
        return Err(fail(
            "planner.barrier.inflate_k".into(),
            format!("must lie in {MIN_INFLATE_K}..=64, got {inflate_k}"),
        ));
    }
    let mvee_tolerance = b.mvee_tolerance.unwrap_or(DEFAULT_MVEE_TOL);
    if !(mvee_tolerance.is_finite() && mvee_tolerance > 0.0 && mvee_tolerance < 1.0) {
        return Err(fail(
            "planner.barrier.mvee_tolerance".into(),
            format!("must lie in (0, 1), got {mvee_tolerance}"),
        ));
    }
    let mut obstacles = Vec::with_capacity(spec.obstacles.len());
    for (i, o) in spec.obstacles.iter().enumerate() {
        let name = o.name.clone().unwrap_or_else(|| format!("obstacle_{i}"));
        let polygon = Polygon::new(&name, o.polygon.clone())
            .map_err(|e| fail(format!("obstacles[{i}].polygon"), e.to_string()))?;
        let motion = match &o.motion {
            None => Motion::Static,
            Some(m) => motion(m, &format!("obstacles[{i}].motion"), &fail)?,
        };
        let appears_at = match o.appears_at {
            None => 0.0,
            Some(t) if t.is_finite() && t >= 0.0 => t,
            Some(t) => {
                return Err(fail(
                    format!("obstacles[{i}].appears_at"),
                    format!("must be a finite time ≥ 0 (s), got {t}"),
                ))
            }
        };
        obstacles.push(Obstacle {
            polygon,
            motion,
            appears_at,
        });
    }
    let world = World {
        obstacles,
        inflate_k,
        mvee_tolerance,
    };
    let geometry_err = |e: crate::geometry::GeometryError| fail("obstacles".into(), e.to_string());
    let barrier_frames = world
        .barrier_frames(balls, axis_points)
        .map_err(geometry_err)?;
    let homotopy_ellipses = world.homotopy_ellipses(balls).map_err(geometry_err)?;
    // The true start must be clear of every true polygon present at t = 0.
    if world.motion_collides(footprint, model, start, start, 0.0, 0.0) {
        return Err(fail(
            "robot.start".into(),
            format!("the robot's body at {start:?} overlaps an obstacle"),
        ));
    }
    // The goal must be outside every barrier ellipse: the terminal constraint puts x̂_K there.
    let g = Vector2::new(goal[0], goal[1]);
    // Moving and appearing obstacles may cross it; a run reports a goal they block.
    for (bi, frames) in barrier_frames.iter().enumerate() {
        for (i, e) in frames[0].iter().enumerate() {
            if world.obstacles[i].is_map() && e.ellipse.value(&g) <= 1.0 {
                let name = world.obstacles[i].polygon.name();
                return Err(fail(
                    "goal.state".into(),
                    format!(
                        "the goal {goal:?} lies inside the barrier ellipse of obstacle `{name}` (inflated by body ball {bi}'s radius {}): no plan can end there",
                        balls[bi].radius
                    ),
                ));
            }
        }
    }
    Ok(ObstacleSetup {
        world,
        barrier_frames,
        homotopy_ellipses,
    })
}

/// Validates one `motion` table; `key` is its dotted key (`obstacles[2].motion`).
fn motion(m: &MotionSpec, key: &str, fail: &dyn Fn(String, String) -> Error) -> Result<Motion> {
    let k = |f: &str| format!("{key}.{f}");
    let finite = |f: &str, v: f64| -> Result<f64> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(fail(k(f), format!("must be a finite number, got {v}")))
        }
    };
    let present: [(&str, bool); 8] = [
        ("velocity", m.velocity.is_some()),
        ("turn_rate", m.turn_rate.is_some()),
        ("centre", m.centre.is_some()),
        ("radius", m.radius.is_some()),
        ("radial_rate", m.radial_rate.is_some()),
        ("angular_rate", m.angular_rate.is_some()),
        ("phase", m.phase.is_some()),
        ("waypoints", m.waypoints.is_some()),
    ];
    let (name, own): (&str, &[&str]) = match m.kind {
        MotionKindSpec::ConstantVelocity => ("constant_velocity", &["velocity", "turn_rate"]),
        MotionKindSpec::Spiral => (
            "spiral",
            &["centre", "radius", "radial_rate", "angular_rate", "phase"],
        ),
        MotionKindSpec::Path => ("path", &["waypoints"]),
    };
    if let Some((f, _)) = present.iter().find(|(f, p)| *p && !own.contains(f)) {
        return Err(fail(
            k(f),
            format!(
                "does not apply to kind = \"{name}\" (it takes {})",
                own.join(", ")
            ),
        ));
    }
    let missing = |f: &str, what: &str| fail(k(f), format!("missing: {what}"));
    Ok(match m.kind {
        MotionKindSpec::ConstantVelocity => {
            let v = m
                .velocity
                .ok_or_else(|| missing("velocity", "the velocity [v_x, v_y] (m/s)"))?;
            for (j, x) in v.iter().enumerate() {
                finite(&format!("velocity[{j}]"), *x)?;
            }
            Motion::ConstantVelocity {
                velocity: v,
                turn_rate: finite("turn_rate", m.turn_rate.unwrap_or(0.0))?,
            }
        }
        MotionKindSpec::Spiral => {
            let centre = m
                .centre
                .ok_or_else(|| missing("centre", "the spiral's centre [x, y] (m)"))?;
            for (j, x) in centre.iter().enumerate() {
                finite(&format!("centre[{j}]"), *x)?;
            }
            let radius = finite(
                "radius",
                m.radius
                    .ok_or_else(|| missing("radius", "the radius at t = 0 (m)"))?,
            )?;
            if radius < 0.0 {
                return Err(fail(k("radius"), format!("must be ≥ 0 (m), got {radius}")));
            }
            let angular_rate = finite(
                "angular_rate",
                m.angular_rate
                    .ok_or_else(|| missing("angular_rate", "the angular speed (rad/s)"))?,
            )?;
            Motion::Spiral {
                centre,
                radius,
                radial_rate: finite("radial_rate", m.radial_rate.unwrap_or(0.0))?,
                angular_rate,
                phase: finite("phase", m.phase.unwrap_or(0.0))?,
            }
        }
        MotionKindSpec::Path => {
            let w = m
                .waypoints
                .as_ref()
                .ok_or_else(|| missing("waypoints", "the waypoints [[t, x, y], …] (s, m)"))?;
            if w.is_empty() {
                return Err(fail(k("waypoints"), "needs at least one waypoint".into()));
            }
            for (j, p) in w.iter().enumerate() {
                for (c, x) in p.iter().enumerate() {
                    finite(&format!("waypoints[{j}][{c}]"), *x)?;
                }
                if j > 0 && p[0] <= w[j - 1][0] {
                    return Err(fail(
                        format!("{key}.waypoints[{j}][0]"),
                        format!(
                            "times must increase strictly: {} s follows {} s",
                            p[0],
                            w[j - 1][0]
                        ),
                    ));
                }
            }
            Motion::Path {
                waypoints: w.clone(),
            }
        }
    })
}
