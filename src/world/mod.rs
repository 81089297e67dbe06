//! The world: obstacles (true polygons and their motion), their barrier ellipses, the
//! obstacle tracker, and collision judgement (SPEC §3–5). The planner sees ellipses only
//! (moved by the tracker's predictions for moving obstacles); collisions are judged against
//! the true polygons at the true time and the true body.

mod motion;
mod tracker;

pub use motion::{Motion, Obstacle, Pose};
pub use tracker::{
    true_polygons, Measurement, Prediction, Track, Tracker, TrackerSettings, INITIAL_RATE_STD,
};

use crate::geometry::{obstacle_ellipse, Ellipse, GeometryError, Polygon};
use crate::model::Footprint;
use crate::model::MotionModel;
use crate::planner::{BarrierEllipse, BodyBall};

/// Obstacles and how they become ellipses.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// The obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Vertex count `k` of the inflation polygons (≥ 8).
    pub inflate_k: usize,
    /// MVEE tolerance.
    pub mvee_tolerance: f64,
}

/// Sub-steps per control step at which collisions are judged along the motion.
pub const COLLISION_SUBSTEPS: usize = 10;

impl World {
    /// No obstacles.
    pub fn empty() -> Self {
        Self {
            obstacles: vec![],
            inflate_k: 8,
            mvee_tolerance: 1e-5,
        }
    }

    /// Whether anything is not part of the known map: an obstacle moves or appears later.
    /// Then the planner's obstacles come from the [`Tracker`], frame by frame.
    pub fn is_dynamic(&self) -> bool {
        self.obstacles.iter().any(|o| !o.is_map())
    }

    /// MVEE of every obstacle, as written (at rest), inflated by `radius` (m) (SPEC §4).
    ///
    /// # Errors
    /// Degenerate geometry, naming the obstacle.
    pub fn ellipses(&self, radius: f64) -> Result<Vec<Ellipse>, GeometryError> {
        self.obstacles
            .iter()
            .map(|o| {
                obstacle_ellipse(&o.polygon, radius, self.inflate_k, self.mvee_tolerance)
                    .map(|(e, _)| e)
            })
            .collect()
    }

    /// Barrier frames `[ball][t = 0][i]`: for each body ball, the ellipses of the obstacles
    /// inflated by that ball's radius, with `m + 1` axis points each. Empty without obstacles.
    ///
    /// # Errors
    /// Degenerate geometry.
    pub fn barrier_frames(
        &self,
        balls: &[BodyBall],
        axis_points: usize,
    ) -> Result<Vec<Vec<Vec<BarrierEllipse>>>, GeometryError> {
        if self.obstacles.is_empty() {
            return Ok(vec![]);
        }
        balls
            .iter()
            .map(|b| {
                let es = self.ellipses(b.radius)?;
                Ok(vec![es
                    .into_iter()
                    .map(|e| BarrierEllipse::new(e, axis_points))
                    .collect()])
            })
            .collect()
    }

    /// The ellipses the homotopy explorer plans the centre's path around: obstacles inflated
    /// by the radius of the smallest disc about the centre that covers every body ball.
    ///
    /// # Errors
    /// Degenerate geometry.
    pub fn homotopy_ellipses(&self, balls: &[BodyBall]) -> Result<Vec<Ellipse>, GeometryError> {
        let r = balls
            .iter()
            .map(|b| b.offset.abs() + b.radius)
            .fold(0.0, f64::max);
        self.ellipses(r)
    }

    /// The true polygons present at time `t` (s).
    fn polygons_at(&self, t: f64) -> Vec<Polygon> {
        self.obstacles
            .iter()
            .filter(|o| o.present_at(t))
            // A pose that is not finite (a motion evaluated at an absurd time) cannot be
            // placed; such an obstacle is treated as gone.
            .filter_map(|o| o.polygon_at(t).ok())
            .collect()
    }

    /// The true body at state `x` as a polygon (rectangle footprint) or a disc.
    fn body_hits(
        polygons: &[Polygon],
        footprint: &Footprint,
        model: &dyn MotionModel,
        x: &[f64],
    ) -> bool {
        match *footprint {
            Footprint::Disc { radius } => polygons
                .iter()
                .any(|o| o.distance_to([x[0], x[1]]) <= radius),
            Footprint::Rectangle { length, width } => {
                let th = model.heading_index().map_or(0.0, |h| x[h]);
                let (s, c) = th.sin_cos();
                let corners: Vec<[f64; 2]> = [(0.5, 0.5), (-0.5, 0.5), (-0.5, -0.5), (0.5, -0.5)]
                    .iter()
                    .map(|(a, b)| {
                        let (dx, dy) = (a * length, b * width);
                        [x[0] + c * dx - s * dy, x[1] + s * dx + c * dy]
                    })
                    .collect();
                match Polygon::new("robot body", corners) {
                    Ok(body) => polygons.iter().any(|o| o.intersects_polygon(&body)),
                    // A degenerate body cannot occur for positive length and width; judge
                    // it by its centre then.
                    Err(_) => polygons.iter().any(|o| o.contains([x[0], x[1]])),
                }
            }
        }
    }

    /// Whether the true body meets a true polygon anywhere on the straight motion from `xa`
    /// at time `ta` (s) to `xb` at `ta + dt`. It is judged at [`COLLISION_SUBSTEPS`] + 1
    /// points, both ends included, each against the polygons present at that point's own
    /// time; a point robot's sub-segments are tested exactly against the polygons at both of
    /// their end times (and the whole segment exactly when nothing moves).
    pub fn motion_collides(
        &self,
        footprint: &Footprint,
        model: &dyn MotionModel,
        xa: &[f64],
        xb: &[f64],
        ta: f64,
        dt: f64,
    ) -> bool {
        if self.obstacles.is_empty() {
            return false;
        }
        let static_world = self.obstacles.iter().all(|o| o.motion.is_static());
        let at = |a: f64| -> Vec<f64> {
            let mut x: Vec<f64> = xa.iter().zip(xb).map(|(p, q)| p + a * (q - p)).collect();
            if let Some(h) = model.heading_index() {
                x[h] = xa[h] + a * crate::model::wrap_angle(xb[h] - xa[h]);
            }
            x
        };
        let n = COLLISION_SUBSTEPS;
        if let Footprint::Disc { radius } = *footprint {
            if radius == 0.0 {
                if static_world && self.obstacles.iter().all(|o| o.appears_at <= ta) {
                    return self
                        .polygons_at(ta)
                        .iter()
                        .any(|o| o.segment_intersects([xa[0], xa[1]], [xb[0], xb[1]]));
                }
                let mut prev = self.polygons_at(ta);
                return (1..=n).any(|s| {
                    let (a0, a1) = ((s - 1) as f64 / n as f64, s as f64 / n as f64);
                    let (p, q) = (at(a0), at(a1));
                    let cur = self.polygons_at(ta + a1 * dt);
                    let hit = prev
                        .iter()
                        .chain(&cur)
                        .any(|o| o.segment_intersects([p[0], p[1]], [q[0], q[1]]));
                    prev = cur;
                    hit
                });
            }
        }
        (0..=n).any(|s| {
            let a = s as f64 / n as f64;
            Self::body_hits(&self.polygons_at(ta + a * dt), footprint, model, &at(a))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Holonomic2d, Mecanum, MecanumGeometry};

    fn square() -> World {
        let p = Polygon::new("sq", vec![[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]]).unwrap();
        World {
            obstacles: vec![Obstacle::fixed(p)],
            inflate_k: 8,
            mvee_tolerance: 1e-7,
        }
    }

    #[test]
    fn point_robot_segment_through_square_collides() {
        let w = square();
        let m = Holonomic2d {
            process_noise: [0.0; 2],
            u_max: 1.0,
        };
        let fp = Footprint::Disc { radius: 0.0 };
        assert!(w.motion_collides(&fp, &m, &[0.5, 1.5], &[2.5, 1.5], 0.0, 0.1));
        assert!(!w.motion_collides(&fp, &m, &[0.5, 0.5], &[2.5, 0.5], 0.0, 0.1));
        // A disc of radius 0.6 reaches the square from y = 0.5.
        assert!(w.motion_collides(
            &Footprint::Disc { radius: 0.6 },
            &m,
            &[0.5, 0.5],
            &[2.5, 0.5],
            0.0,
            0.1
        ));
    }

    #[test]
    fn rectangle_body_turning_into_obstacle_collides() {
        let w = square();
        let m = Mecanum {
            geometry: MecanumGeometry::YOUBOT,
            process_noise: [0.0; 3],
            omega_max: 10.0,
        };
        let fp = Footprint::Rectangle {
            length: 1.2,
            width: 0.2,
        };
        // Centre at (1.5, 0.5): lying along x it is clear; turned upright it reaches y = 1.1.
        assert!(!w.motion_collides(&fp, &m, &[1.5, 0.5, 0.0], &[1.5, 0.5, 0.0], 0.0, 0.1));
        assert!(w.motion_collides(
            &fp,
            &m,
            &[1.5, 0.5, 0.0],
            &[1.5, 0.5, std::f64::consts::FRAC_PI_2],
            0.0,
            0.1
        ));
    }

    #[test]
    fn inflated_ellipses_enclose_the_polygon_with_margin() {
        let w = square();
        let es = w.ellipses(0.2).unwrap();
        for v in w.obstacles[0].polygon.vertices() {
            // Vertex pushed outward by 0.19 along the diagonal stays inside.
            let d = [v[0] - 1.5, v[1] - 1.5];
            let n = d[0].hypot(d[1]);
            let p = nalgebra::Vector2::new(v[0] + d[0] / n * 0.19, v[1] + d[1] / n * 0.19);
            assert!(es[0].value(&p) <= 1.0);
        }
    }

    #[test]
    fn collisions_use_the_polygon_at_the_sub_step_time() {
        // A unit square moving up at 1 m/s from y ∈ [1, 2]; a point robot waits at (1.5, 2.4).
        let mut w = square();
        w.obstacles[0].motion = Motion::ConstantVelocity {
            velocity: [0.0, 1.0],
            turn_rate: 0.0,
        };
        let m = Holonomic2d {
            process_noise: [0.0; 2],
            u_max: 1.0,
        };
        let fp = Footprint::Disc { radius: 0.0 };
        let x = [1.5, 2.4];
        assert!(!w.motion_collides(&fp, &m, &x, &x, 0.0, 0.3));
        assert!(w.motion_collides(&fp, &m, &x, &x, 0.3, 0.2));
        // Not there yet before it appears.
        w.obstacles[0].appears_at = 1.0;
        assert!(!w.motion_collides(&fp, &m, &x, &x, 0.3, 0.2));
        assert!(w.motion_collides(&fp, &m, &[1.5, 3.4], &[1.5, 3.4], 1.2, 0.2));
    }
}
