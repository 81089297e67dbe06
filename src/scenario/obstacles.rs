//! Obstacle entries of a scenario: polygons validated into the [`World`], their ellipses,
//! and the checks that the start and the goal are clear of them.

use super::spec::ScenarioSpec;
use crate::geometry::{Ellipse, Polygon, DEFAULT_INFLATE_K, DEFAULT_MVEE_TOL, MIN_INFLATE_K};
use crate::model::MotionModel;
use crate::planner::{BarrierEllipse, BodyBall};
use crate::scenario::Footprint;
use crate::world::{Obstacle, World};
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
                "{} obstacles exceed the limit {MAX_OBSTACLES} (a resource bound)",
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
        obstacles.push(Obstacle { polygon });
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
    // The true start must be clear of every true polygon.
    if world.motion_collides(footprint, model, start, start) {
        return Err(fail(
            "robot.start".into(),
            format!("the robot's body at {start:?} overlaps an obstacle"),
        ));
    }
    // The goal must be outside every barrier ellipse: the terminal constraint puts x̂_K there.
    let g = Vector2::new(goal[0], goal[1]);
    for (bi, frames) in barrier_frames.iter().enumerate() {
        for (i, e) in frames[0].iter().enumerate() {
            if e.ellipse.value(&g) <= 1.0 {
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
