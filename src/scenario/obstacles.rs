//! Obstacle entries of a scenario: polygons and motions validated into the [`World`], their
//! ellipses, and the checks that the start and the goal are clear of them.

use super::spec::{MotionKindSpec, MotionSpec, ScenarioSpec};
use crate::geometry::{
    CoverSettings, Ellipse, Polygon, DEFAULT_COVER_EXCESS, DEFAULT_COVER_MAX_ELLIPSES,
    DEFAULT_COVER_RATIO, DEFAULT_INFLATE_K, DEFAULT_MVEE_TOL, MIN_INFLATE_K,
};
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
    pub ellipse_owner: Vec<usize>,
    pub margin_layers: Vec<super::MarginLayer>,
}

/// Largest number of obstacles a `[world]` map or Gazebo file may add (convex map pieces
/// or model footprints); beyond `MAX_OBSTACLES` because they come from a file, not by hand.
pub const MAX_MAP_OBSTACLES: usize = 20_000;

/// The obstacles of `[world] map` and `[world] gazebo`, appended to `obstacles` (static map
/// obstacles), after the start and the goal are checked against the map's cells.
fn map_obstacles(
    spec: &ScenarioSpec,
    file: &Path,
    footprint: &Footprint,
    start: &[f64],
    goal: &[f64],
    fail: &dyn Fn(String, String) -> Error,
    obstacles: &mut Vec<Obstacle>,
) -> Result<()> {
    let Some(w) = &spec.world else {
        return Ok(());
    };
    let dir = file.parent().unwrap_or(Path::new("."));
    let before = obstacles.len();
    let body = match *footprint {
        Footprint::Disc { radius } => radius,
        Footprint::Rectangle { length, width } => 0.5 * length.hypot(width),
    };
    if let Some(map) = &w.map {
        let path = dir.join(map);
        let m = crate::import::read_map(&path, w.unknown.unwrap_or_default())?;
        let tolerance = w.simplify_tolerance.unwrap_or(m.grid.resolution);
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            return Err(fail(
                "world.simplify_tolerance".into(),
                format!("must be a finite distance ≥ 0 (m), got {tolerance}"),
            ));
        }
        // The start and the goal against the map itself: inside it, and the body clear of
        // every occupied cell (unknown cells included when they count as occupied).
        let g = &m.grid;
        for (key, p) in [("robot.start", start), ("goal.state", goal)] {
            let q = g.to_grid([p[0], p[1]]);
            if !(q[0] >= 0.0 && q[1] >= 0.0 && q[0] <= g.width as f64 && q[1] <= g.height as f64) {
                let (a, b) = (
                    g.to_world(0.0, 0.0),
                    g.to_world(g.width as f64, g.height as f64),
                );
                return Err(fail(
                    key.into(),
                    format!(
                        "{:?} lies outside the map `{map}` (from {a:?} to {b:?})",
                        &p[..2]
                    ),
                ));
            }
            if let Some(d) = g.distance_to_occupied([p[0], p[1]], body) {
                return Err(fail(
                    key.into(),
                    format!(
                        "the body (radius {body} m) at {:?} overlaps occupied cells of the map `{map}` (nearest {d:.3} m away)",
                        &p[..2]
                    ),
                ));
            }
        }
        let pieces = crate::import::map_obstacles(&m, tolerance)?;
        for (k, (component, ring)) in pieces.pieces.into_iter().enumerate() {
            let polygon = Polygon::new(&format!("map_{component}_{k}"), ring)
                .map_err(|e| fail("world.map".into(), e.to_string()))?;
            obstacles.push(Obstacle::fixed(polygon));
        }
    }
    if let Some(world) = &w.gazebo {
        let path = dir.join(world);
        let gz = crate::import::read_gazebo(&path)?;
        for o in gz.obstacles {
            let polygon = Polygon::new(&o.name, o.polygon)
                .map_err(|e| fail("world.gazebo".into(), e.to_string()))?;
            obstacles.push(Obstacle::fixed(polygon));
        }
    }
    let added = obstacles.len() - before;
    if added > MAX_MAP_OBSTACLES {
        return Err(fail(
            "world".into(),
            format!("the map gives {added} obstacles, beyond the limit {MAX_MAP_OBSTACLES} (the compile-time constant slap::scenario::MAX_MAP_OBSTACLES); raise world.simplify_tolerance or coarsen the map"),
        ));
    }
    Ok(())
}

/// Largest number of ellipses in one obstacle's cover that a scenario may ask for.
pub const MAX_COVER_ELLIPSES: usize = 1_000;

/// The `[world]` cover bounds, validated.
fn cover_settings(
    spec: &ScenarioSpec,
    fail: &dyn Fn(String, String) -> Error,
) -> Result<CoverSettings> {
    let w = spec.world.clone().unwrap_or_default();
    let max_ratio = w.cover_ratio.unwrap_or(DEFAULT_COVER_RATIO);
    if !(max_ratio.is_finite() && max_ratio >= 1.0) {
        return Err(fail(
            "world.cover_ratio".into(),
            format!("must be a finite number ≥ 1 (area of the cover over the inflated obstacle), got {max_ratio}"),
        ));
    }
    let max_excess = w.cover_excess.unwrap_or(DEFAULT_COVER_EXCESS);
    if !(max_excess.is_finite() && max_excess > 0.0) {
        return Err(fail(
            "world.cover_excess".into(),
            format!("must be a finite distance > 0 (m), got {max_excess}"),
        ));
    }
    let max_ellipses = w.cover_max_ellipses.unwrap_or(DEFAULT_COVER_MAX_ELLIPSES);
    if !(1..=MAX_COVER_ELLIPSES).contains(&max_ellipses) {
        return Err(fail(
            "world.cover_max_ellipses".into(),
            format!(
                "must lie in 1..={MAX_COVER_ELLIPSES} (MAX_COVER_ELLIPSES), got {max_ellipses}"
            ),
        ));
    }
    Ok(CoverSettings {
        max_ratio,
        max_excess,
        max_ellipses,
    })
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
    margin: &crate::planner::MarginSettings,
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
    let cover = cover_settings(spec, &fail)?;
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
    map_obstacles(spec, file, footprint, start, goal, &fail, &mut obstacles)?;
    let world = World {
        obstacles,
        inflate_k,
        mvee_tolerance,
        cover,
    };
    let geometry_err = |e: crate::geometry::GeometryError| fail("obstacles".into(), e.to_string());
    let sets = world.ellipses(balls, axis_points).map_err(geometry_err)?;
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
    for (bi, frames) in sets.barrier_frames.iter().enumerate() {
        for (e, &i) in frames[0].iter().zip(&sets.owner) {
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
    // The belief margin's levels: the same covers for the balls grown by each level's margin.
    let mut margin_layers = Vec::new();
    if margin.is_on() && !world.obstacles.is_empty() {
        for level in 1..=margin.levels {
            let m = margin.margin(level);
            let grown: Vec<BodyBall> = balls
                .iter()
                .map(|b| BodyBall {
                    offset: b.offset,
                    radius: b.radius + m,
                })
                .collect();
            let layer = world.ellipses(&grown, axis_points).map_err(|e| {
                fail(
                    "planner.margin".into(),
                    format!("the covers for margin level {level} ({m} m): {e}"),
                )
            })?;
            let holds_goal =
                crate::planner::body_in_ellipses(model, goal, balls, &layer.barrier_frames, |j| {
                    layer
                        .owner
                        .get(j)
                        .and_then(|&i| world.obstacles.get(i))
                        .is_some_and(|o| o.is_map())
                });
            margin_layers.push(super::MarginLayer {
                margin: m,
                barrier_frames: layer.barrier_frames,
                homotopy_ellipses: layer.homotopy,
                ellipse_owner: layer.owner,
                holds_goal,
            });
        }
    }
    Ok(ObstacleSetup {
        world,
        barrier_frames: sets.barrier_frames,
        homotopy_ellipses: sets.homotopy,
        ellipse_owner: sets.owner,
        margin_layers,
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
