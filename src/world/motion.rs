//! True obstacle motion (SPEC §3 "Dynamic obstacles", §5): the pose of an obstacle at time
//! `t` — the offset of its area centroid from where the scenario file puts it, and its
//! rotation angle `α(t)` about that centroid — and with it the true polygon at `t`.
//!
//! ```text
//! constant velocity:  v(t) = Rot(ω t) v₀,   offset(t) = ∫₀ᵗ v(s) ds,   α(t) = ω t
//! spiral:             c(t) = centre + (r₀ + ṙ t)(cos(φ + θ̇ t), sin(φ + θ̇ t)),  α = 0
//! path:               c(t) piecewise linear through (t_k, x_k, y_k), held at the ends,  α = 0
//! ```
//!
//! For the spiral and the path, `c(t)` is where the polygon's centroid *is* at `t` (the
//! polygon as written is translated so that its centroid follows `c`, from `t = 0` on).

use crate::geometry::{GeometryError, Polygon};

/// How an obstacle moves. Times in s, lengths in m, angles in rad.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Motion {
    /// It does not move.
    Static,
    /// Constant speed with a constant turn rate: the velocity direction and the shape turn
    /// together at `turn_rate` (a circular arc; a straight line for `turn_rate = 0`).
    ConstantVelocity {
        /// Initial velocity `v₀` (m/s).
        velocity: [f64; 2],
        /// Turn rate `ω` (rad/s, counter-clockwise).
        turn_rate: f64,
    },
    /// The centroid on the spiral `c(t) = centre + (radius + radial_rate·t)(cos ψ, sin ψ)`,
    /// `ψ = phase + angular_rate·t`; the shape does not turn.
    Spiral {
        /// Centre of the spiral (m).
        centre: [f64; 2],
        /// Radius at `t = 0` (m).
        radius: f64,
        /// Growth of the radius (m/s; negative shrinks).
        radial_rate: f64,
        /// Angular speed on the spiral (rad/s).
        angular_rate: f64,
        /// Angle `ψ` at `t = 0` (rad).
        phase: f64,
    },
    /// The centroid on a piecewise-linear path through `[t, x, y]` waypoints (times strictly
    /// increasing), held at the first waypoint before it and at the last one after; the
    /// shape does not turn.
    Path {
        /// Waypoints `[t (s), x (m), y (m)]`.
        waypoints: Vec<[f64; 3]>,
    },
}

/// Where an obstacle is at one time, relative to the polygon as written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Translation of the area centroid (m).
    pub offset: [f64; 2],
    /// Rotation about the centroid (rad, counter-clockwise).
    pub angle: f64,
}

impl Motion {
    /// Whether the obstacle ever moves.
    pub fn is_static(&self) -> bool {
        matches!(self, Motion::Static)
    }

    /// The pose at time `t` (s) of an obstacle whose polygon, as written, has its centroid
    /// at `centroid` (m).
    ///
    /// ```
    /// use slap::world::Motion;
    /// let m = Motion::ConstantVelocity { velocity: [1.0, 0.0], turn_rate: std::f64::consts::PI };
    /// // Half a circle of radius 1/π in one second: displaced by 2/π along y.
    /// let p = m.pose([0.0, 0.0], 1.0);
    /// assert!(p.offset[0].abs() < 1e-12 && (p.offset[1] - 2.0 / std::f64::consts::PI).abs() < 1e-12);
    /// assert!((p.angle - std::f64::consts::PI).abs() < 1e-12);
    /// ```
    pub fn pose(&self, centroid: [f64; 2], t: f64) -> Pose {
        match self {
            Motion::Static => Pose {
                offset: [0.0, 0.0],
                angle: 0.0,
            },
            Motion::ConstantVelocity {
                velocity: [vx, vy],
                turn_rate: w,
            } => {
                // ∫₀ᵗ cos(ωs) ds = sin(ωt)/ω,  ∫₀ᵗ sin(ωs) ds = (1 − cos ωt)/ω; their limits
                // t and ωt²/2 for small ωt avoid the 0/0.
                let wt = w * t;
                let (s, c) = if wt.abs() < 1e-6 {
                    (t * (1.0 - wt * wt / 6.0), 0.5 * wt * t)
                } else {
                    (wt.sin() / w, (1.0 - wt.cos()) / w)
                };
                Pose {
                    offset: [s * vx - c * vy, c * vx + s * vy],
                    angle: wt,
                }
            }
            Motion::Spiral {
                centre,
                radius,
                radial_rate,
                angular_rate,
                phase,
            } => {
                let r = radius + radial_rate * t;
                let (s, c) = (phase + angular_rate * t).sin_cos();
                Pose {
                    offset: [
                        centre[0] + r * c - centroid[0],
                        centre[1] + r * s - centroid[1],
                    ],
                    angle: 0.0,
                }
            }
            Motion::Path { waypoints } => {
                let p = path_point(waypoints, t).unwrap_or(centroid);
                Pose {
                    offset: [p[0] - centroid[0], p[1] - centroid[1]],
                    angle: 0.0,
                }
            }
        }
    }
}

/// The point of a piecewise-linear `[t, x, y]` path at time `t`, held at the ends; `None`
/// without waypoints.
fn path_point(w: &[[f64; 3]], t: f64) -> Option<[f64; 2]> {
    let first = w.first()?;
    let last = w.last()?;
    if t <= first[0] {
        return Some([first[1], first[2]]);
    }
    if t >= last[0] {
        return Some([last[1], last[2]]);
    }
    let k = w.windows(2).position(|p| t <= p[1][0])?;
    let (a, b) = (w[k], w[k + 1]);
    let s = (t - a[0]) / (b[0] - a[0]);
    Some([a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2])])
}

/// An obstacle: its true polygon as written (the pose at rest), how it moves, and when it
/// appears.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// The true shape at rest (m).
    pub polygon: Polygon,
    /// Its motion.
    pub motion: Motion,
    /// Time from which it exists (s): before it, it is neither known to the planner nor met
    /// by the robot. 0 for an obstacle that is there from the start.
    pub appears_at: f64,
}

impl Obstacle {
    /// A static obstacle present from the start.
    pub fn fixed(polygon: Polygon) -> Self {
        Self {
            polygon,
            motion: Motion::Static,
            appears_at: 0.0,
        }
    }

    /// Whether it exists at time `t` (s).
    pub fn present_at(&self, t: f64) -> bool {
        t >= self.appears_at
    }

    /// Whether it is part of the known map: static and there from the start. Every other
    /// obstacle is known to the planner only through the tracker.
    pub fn is_map(&self) -> bool {
        self.motion.is_static() && self.appears_at <= 0.0
    }

    /// Its pose at time `t` (s).
    pub fn pose(&self, t: f64) -> Pose {
        self.motion.pose(self.polygon.centroid(), t)
    }

    /// The true polygon at time `t` (s): the polygon as written rotated by `α(t)` about its
    /// centroid and translated by the centroid's offset.
    ///
    /// # Errors
    /// [`GeometryError::InvalidParameter`] if the pose is not finite (a motion evaluated at
    /// an enormous time).
    pub fn polygon_at(&self, t: f64) -> Result<Polygon, GeometryError> {
        if self.motion.is_static() {
            return Ok(self.polygon.clone());
        }
        let p = self.pose(t);
        self.polygon.transformed(p.offset, p.angle)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> Polygon {
        Polygon::new("t", vec![[0.0, 0.0], [0.3, 0.0], [0.0, 0.3]]).unwrap()
    }

    #[test]
    fn constant_velocity_integrates_the_turning_velocity() {
        // Central differences of the offset give Rot(ωt) v₀.
        let m = Motion::ConstantVelocity {
            velocity: [0.1, -0.2],
            turn_rate: 0.7,
        };
        for t in [0.0, 0.5, 3.0] {
            let h = 1e-5;
            let (a, b) = (m.pose([0.0; 2], t + h), m.pose([0.0; 2], t - h));
            let v = [
                (a.offset[0] - b.offset[0]) / (2.0 * h),
                (a.offset[1] - b.offset[1]) / (2.0 * h),
            ];
            let (s, c) = (0.7 * t).sin_cos();
            assert!((v[0] - (c * 0.1 + s * 0.2)).abs() < 1e-8);
            assert!((v[1] - (s * 0.1 - c * 0.2)).abs() < 1e-8);
        }
        // Straight line without turn rate, also through the small-angle branch.
        let m = Motion::ConstantVelocity {
            velocity: [0.1, -0.2],
            turn_rate: 0.0,
        };
        let p = m.pose([0.0; 2], 2.0);
        assert!((p.offset[0] - 0.2).abs() < 1e-15 && (p.offset[1] + 0.4).abs() < 1e-15);
    }

    #[test]
    fn spiral_and_path_carry_the_centroid() {
        let o = Obstacle {
            polygon: tri(),
            motion: Motion::Spiral {
                centre: [1.0, 1.0],
                radius: 0.5,
                radial_rate: 0.1,
                angular_rate: 1.0,
                phase: 0.0,
            },
            appears_at: 0.0,
        };
        let c = o
            .polygon_at(std::f64::consts::FRAC_PI_2)
            .unwrap()
            .centroid();
        let r = 0.5 + 0.1 * std::f64::consts::FRAC_PI_2;
        assert!((c[0] - 1.0).abs() < 1e-12 && (c[1] - (1.0 + r)).abs() < 1e-12);
        let o = Obstacle {
            polygon: tri(),
            motion: Motion::Path {
                waypoints: vec![[1.0, 0.0, 0.0], [3.0, 2.0, 0.0]],
            },
            appears_at: 0.0,
        };
        for (t, x) in [(0.0, 0.0), (2.0, 1.0), (9.0, 2.0)] {
            let c = o.polygon_at(t).unwrap().centroid();
            assert!(
                (c[0] - x).abs() < 1e-12 && c[1].abs() < 1e-12,
                "t = {t}: {c:?}"
            );
        }
    }
}
