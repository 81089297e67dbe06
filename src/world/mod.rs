//! The world: obstacles (true polygons and their motion), their barrier ellipses, the
//! obstacle tracker, and collision judgement (SPEC §3–5). The planner sees ellipses only
//! (moved by the tracker's predictions for moving obstacles); collisions are judged against
//! the true polygons at the true time and the true body.

mod motion;
mod tracker;

pub use motion::{Motion, Obstacle, Pose};
pub use tracker::{
    coordinated_turn, true_polygons, Measurement, Prediction, Track, Tracker, TrackerModel,
    TrackerSettings, TurnFilter, INITIAL_RATE_STD, INITIAL_TURN_PROBABILITY,
};

use crate::geometry::{cover, Cover, CoverQuality, CoverSettings, Ellipse, GeometryError, Polygon};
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
    /// Bounds on each obstacle's cover by ellipses ([`crate::geometry::cover`]).
    pub cover: CoverSettings,
}

/// The ellipses the planner and the homotopy explorer see: every obstacle's cover, flattened
/// in obstacle order, with the obstacle each ellipse belongs to. Ellipse `j` of every list
/// covers the same piece of obstacle `owner[j]` (inflated by a different radius).
#[derive(Debug, Clone, PartialEq)]
pub struct WorldEllipses {
    /// Barrier frames `[ball][t = 0][j]`: the covers inflated by each ball's radius, with
    /// `m + 1` axis points each. Empty without obstacles.
    pub barrier_frames: Vec<Vec<Vec<BarrierEllipse>>>,
    /// The covers inflated by the radius of the smallest disc about the centre that covers
    /// every body ball: what the homotopy explorer plans the centre's path around.
    pub homotopy: Vec<Ellipse>,
    /// `owner[j]`: the obstacle ellipse `j` belongs to (index into [`World::obstacles`]).
    pub owner: Vec<usize>,
    /// Per obstacle, the fit of its cover at each ball radius and then the homotopy radius.
    pub quality: Vec<Vec<CoverQuality>>,
    /// Obstacles whose cover ran out of ellipses before meeting the bounds.
    pub unmet: Vec<usize>,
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
            cover: CoverSettings::default(),
        }
    }

    /// Whether anything is not part of the known map: an obstacle moves or appears later.
    /// Then the planner's obstacles come from the [`Tracker`], frame by frame.
    pub fn is_dynamic(&self) -> bool {
        self.obstacles.iter().any(|o| !o.is_map())
    }

    /// The cover of every obstacle, as written (at rest), for the inflation radii `radii`
    /// (m) (SPEC §4, `docs/geometry.md`): the same pieces for every radius.
    ///
    /// # Errors
    /// Degenerate geometry, naming the obstacle.
    pub fn covers(&self, radii: &[f64]) -> Result<Vec<Cover>, GeometryError> {
        self.obstacles
            .iter()
            .map(|o| {
                cover(
                    &o.polygon,
                    radii,
                    self.inflate_k,
                    self.mvee_tolerance,
                    &self.cover,
                )
            })
            .collect()
    }

    /// The radius of the smallest disc about the centre that covers every body ball.
    pub fn homotopy_radius(balls: &[BodyBall]) -> f64 {
        balls
            .iter()
            .map(|b| b.offset.abs() + b.radius)
            .fold(0.0, f64::max)
    }

    /// The barrier frames and the homotopy ellipses of every obstacle's cover (see
    /// [`WorldEllipses`]), with `axis_points + 1` points on each barrier ellipse's axes.
    ///
    /// # Errors
    /// Degenerate geometry.
    pub fn ellipses(
        &self,
        balls: &[BodyBall],
        axis_points: usize,
    ) -> Result<WorldEllipses, GeometryError> {
        let mut radii: Vec<f64> = balls.iter().map(|b| b.radius).collect();
        radii.push(Self::homotopy_radius(balls));
        // Each distinct radius once, in the order of first appearance.
        let mut distinct: Vec<f64> = Vec::with_capacity(radii.len());
        for &r in &radii {
            if !distinct.contains(&r) {
                distinct.push(r);
            }
        }
        let slot: Vec<usize> = radii
            .iter()
            .map(|r| distinct.iter().position(|d| d == r).unwrap_or(0))
            .collect();
        let covers = self.covers(&distinct)?;
        let owner: Vec<usize> = covers
            .iter()
            .enumerate()
            .flat_map(|(i, c)| std::iter::repeat_n(i, c.pieces.len()))
            .collect();
        let flat = |r: usize| -> Vec<Ellipse> {
            covers
                .iter()
                .flat_map(|c| c.ellipses[r].iter().copied())
                .collect()
        };
        let barrier_frames = if self.obstacles.is_empty() {
            vec![]
        } else {
            slot[..balls.len()]
                .iter()
                .map(|&r| {
                    vec![flat(r)
                        .into_iter()
                        .map(|e| BarrierEllipse::new(e, axis_points))
                        .collect()]
                })
                .collect()
        };
        Ok(WorldEllipses {
            barrier_frames,
            homotopy: flat(slot[balls.len()]),
            owner,
            quality: covers
                .iter()
                .map(|c| slot.iter().map(|&r| c.quality[r]).collect())
                .collect(),
            unmet: covers
                .iter()
                .enumerate()
                .filter(|(_, c)| !c.met)
                .map(|(i, _)| i)
                .collect(),
        })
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
            cover: CoverSettings::default(),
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
        let covers = w.covers(&[0.2]).unwrap();
        let es = &covers[0].ellipses[0];
        assert_eq!(es.len(), 1, "a square keeps its one ellipse");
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
