//! The obstacle tracker (SPEC §5): a separate estimator that receives noisy measurements of
//! every present obstacle's centroid and orientation each step and keeps, per obstacle,
//!
//! * a constant-velocity Kalman filter on `[p_x, p_y, v_x, v_y]`, and
//! * a constant-rate Kalman filter on `[α, ω]` (orientation and turn rate).
//!
//! The orientation is filtered from a direct (noisy) measurement of the angle rather than
//! from the heading change of the estimated velocity: a spiral or path obstacle changes its
//! direction of travel without turning its shape, so the velocity heading would rotate its
//! predicted ellipse wrongly. The maths is in `docs/dynamic.md`.
//!
//! Process noise is the discrete white-noise acceleration model (Bar-Shalom, Li and
//! Kirubarajan, *Estimation with Applications to Tracking and Navigation*, §6.3.3): a
//! piecewise-constant acceleration of standard deviation `σ_a` over each interval `Δt`, so
//! per axis `Q = σ_a² g gᵀ`, `g = (Δt²/2, Δt)ᵀ`. Its predictions feed the planner; the
//! planner never sees the true motion.

use super::motion::Obstacle;
use crate::planner::BarrierEllipse;
use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Tracker noise settings (`[tracker]` in a scenario file).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TrackerSettings {
    /// Standard deviation of a centroid measurement per axis (m).
    pub position_noise: f64,
    /// Standard deviation `σ_a` of the white acceleration of the CV model (m/s²).
    pub process_noise: f64,
    /// Standard deviation of an orientation measurement (rad).
    pub angle_noise: f64,
    /// Standard deviation of the white angular acceleration of the turn model (rad/s²).
    pub angle_process_noise: f64,
}

impl Default for TrackerSettings {
    fn default() -> Self {
        Self {
            position_noise: 0.02,
            process_noise: 0.5,
            angle_noise: 0.02,
            angle_process_noise: 0.5,
        }
    }
}

/// Initial standard deviation of an unknown velocity (m/s) and turn rate (rad/s): the
/// first measurement fixes the position, the velocity starts at 0 with this spread.
pub const INITIAL_RATE_STD: f64 = 1.0;

/// One noisy measurement of an obstacle: its centroid (m) and orientation (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Centroid `[x, y]` (m).
    pub centre: [f64; 2],
    /// Orientation `α` (rad), relative to the polygon as written.
    pub angle: f64,
}

/// The filters of one obstacle.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Time of the last update (s).
    pub time: f64,
    /// `[p_x, p_y, v_x, v_y]` (m, m/s).
    pub state: Vector4<f64>,
    /// Its covariance.
    pub covariance: Matrix4<f64>,
    /// `[α, ω]` (rad, rad/s).
    pub turn: Vector2<f64>,
    /// Its covariance.
    pub turn_covariance: Matrix2<f64>,
}

/// A predicted pose: centroid (m) and orientation (rad) at some time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Centroid `[x, y]` (m).
    pub centre: [f64; 2],
    /// Orientation `α` (rad).
    pub angle: f64,
}

impl Track {
    fn new(t: f64, z: &Measurement, s: &TrackerSettings) -> Self {
        let (r, v) = (s.position_noise.powi(2), INITIAL_RATE_STD.powi(2));
        Self {
            time: t,
            state: Vector4::new(z.centre[0], z.centre[1], 0.0, 0.0),
            covariance: Matrix4::from_diagonal(&Vector4::new(r, r, v, v)),
            turn: Vector2::new(z.angle, 0.0),
            turn_covariance: Matrix2::from_diagonal(&Vector2::new(s.angle_noise.powi(2), v)),
        }
    }

    /// Kalman predict to `t`: `x ← F x`, `P ← F P Fᵀ + Q` with
    /// `F = [[I, Δt I], [0, I]]`, `Q = σ_a² [[Δt⁴/4 I, Δt³/2 I], [Δt³/2 I, Δt² I]]`.
    fn predict_to(&mut self, t: f64, s: &TrackerSettings) {
        let dt = t - self.time;
        if dt <= 0.0 {
            return;
        }
        let mut f = Matrix4::identity();
        f[(0, 2)] = dt;
        f[(1, 3)] = dt;
        let (a, b, c) = (dt.powi(4) / 4.0, dt.powi(3) / 2.0, dt * dt);
        let q = s.process_noise.powi(2)
            * Matrix4::new(
                a, 0.0, b, 0.0, //
                0.0, a, 0.0, b, //
                b, 0.0, c, 0.0, //
                0.0, b, 0.0, c,
            );
        self.state = f * self.state;
        self.covariance = f * self.covariance * f.transpose() + q;
        let f2 = Matrix2::new(1.0, dt, 0.0, 1.0);
        let q2 = s.angle_process_noise.powi(2) * Matrix2::new(a, b, b, c);
        self.turn = f2 * self.turn;
        self.turn_covariance = f2 * self.turn_covariance * f2.transpose() + q2;
        self.time = t;
    }

    /// Kalman update with `z`: `H = [I 0]` (position) and `H = [1 0]` (angle, residual
    /// wrapped to (−π, π]); Joseph form keeps `P` symmetric positive definite.
    fn update(&mut self, z: &Measurement, s: &TrackerSettings) {
        let r = s.position_noise.powi(2);
        let p = self.covariance;
        let s_mat = p.fixed_view::<2, 2>(0, 0).into_owned() + Matrix2::identity() * r;
        // s_mat ≻ 0 (r > 0 is validated); fall back to skipping the update otherwise.
        if let Some(s_inv) = s_mat.try_inverse() {
            let k = p.fixed_view::<4, 2>(0, 0) * s_inv;
            let y = Vector2::new(z.centre[0] - self.state[0], z.centre[1] - self.state[1]);
            self.state += k * y;
            let mut h = nalgebra::Matrix2x4::zeros();
            h[(0, 0)] = 1.0;
            h[(1, 1)] = 1.0;
            let ikh = Matrix4::identity() - k * h;
            self.covariance = ikh * p * ikh.transpose() + k * k.transpose() * r;
        }
        let ra = s.angle_noise.powi(2);
        let pa = self.turn_covariance;
        let sa = pa[(0, 0)] + ra;
        if sa > 0.0 {
            let k = Vector2::new(pa[(0, 0)], pa[(1, 0)]) / sa;
            let y = crate::model::wrap_angle(z.angle - self.turn[0]);
            self.turn += k * y;
            let ikh = Matrix2::identity() - k * nalgebra::RowVector2::new(1.0, 0.0);
            self.turn_covariance = ikh * pa * ikh.transpose() + k * k.transpose() * ra;
        }
    }

    /// The predicted pose at time `t ≥ time` (s): `p + v (t − time)`, `α + ω (t − time)`.
    pub fn predict(&self, t: f64) -> Prediction {
        let h = (t - self.time).max(0.0);
        Prediction {
            centre: [
                self.state[0] + self.state[2] * h,
                self.state[1] + self.state[3] * h,
            ],
            angle: self.turn[0] + self.turn[1] * h,
        }
    }
}

/// The tracker: one [`Track`] per obstacle, created at its first measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct Tracker {
    /// Noise settings.
    pub settings: TrackerSettings,
    /// Tracks, indexed like the world's obstacles; `None` until first measured.
    pub tracks: Vec<Option<Track>>,
}

impl Tracker {
    /// A tracker for `n` obstacles, none measured yet.
    pub fn new(settings: TrackerSettings, n: usize) -> Self {
        Self {
            settings,
            tracks: vec![None; n],
        }
    }

    /// Simulated measurements at time `t` (s) of every present obstacle that is not part of
    /// the known map: true centroid and orientation plus Gaussian noise of the settings'
    /// standard deviations. Map obstacles and absent ones give `None`.
    pub fn measure(
        &self,
        obstacles: &[Obstacle],
        t: f64,
        rng: &mut impl Rng,
    ) -> Vec<Option<Measurement>> {
        obstacles
            .iter()
            .map(|o| {
                if o.is_map() || !o.present_at(t) {
                    return None;
                }
                let c = o.polygon.centroid();
                let pose = o.pose(t);
                let mut n = || -> f64 { StandardNormal.sample(&mut *rng) };
                let (ex, ey, ea) = (n(), n(), n());
                Some(Measurement {
                    centre: [
                        c[0] + pose.offset[0] + self.settings.position_noise * ex,
                        c[1] + pose.offset[1] + self.settings.position_noise * ey,
                    ],
                    angle: pose.angle + self.settings.angle_noise * ea,
                })
            })
            .collect()
    }

    /// One tracker step at time `t` (s): each measured obstacle's filter is predicted to `t`
    /// and updated (or started). Returns the indices of obstacles tracked for the first time.
    pub fn update(&mut self, t: f64, measurements: &[Option<Measurement>]) -> Vec<usize> {
        let mut new = Vec::new();
        for (i, (track, z)) in self.tracks.iter_mut().zip(measurements).enumerate() {
            let Some(z) = z else { continue };
            match track {
                Some(tr) => {
                    tr.predict_to(t, &self.settings);
                    tr.update(z, &self.settings);
                }
                None => {
                    *track = Some(Track::new(t, z, &self.settings));
                    new.push(i);
                }
            }
        }
        new
    }

    /// The first NaN or infinite number in a track, as (obstacle index, `"state"`,
    /// `"covariance"`, `"turn state"` or `"turn covariance"`, the value); `None` when every
    /// track is finite. The closed loop checks it after every update.
    pub fn first_non_finite(&self) -> Option<(usize, &'static str, f64)> {
        self.tracks.iter().enumerate().find_map(|(i, t)| {
            let t = t.as_ref()?;
            let parts: [(&'static str, &[f64]); 4] = [
                ("state", t.state.as_slice()),
                ("covariance", t.covariance.as_slice()),
                ("turn state", t.turn.as_slice()),
                ("turn covariance", t.turn_covariance.as_slice()),
            ];
            parts
                .into_iter()
                .find_map(|(what, v)| v.iter().find(|x| !x.is_finite()).map(|&x| (i, what, x)))
        })
    }

    /// The estimated centroid of each obstacle (`None` if not tracked).
    pub fn centres(&self) -> Vec<Option<[f64; 2]>> {
        self.tracks
            .iter()
            .map(|t| t.as_ref().map(|t| [t.state[0], t.state[1]]))
            .collect()
    }

    /// Barrier frames `[ball][t][j]` for horizon steps `t = 0..horizon` at times
    /// `now + t·dt` (SPEC §3 dynamic obstacles): map obstacles keep their ellipses at rest;
    /// tracked ones move their ellipses at rest rigidly to the predicted pose
    /// ([`BarrierEllipse::moved`], `P' = Rot(α) P Rot(α)ᵀ`, axis points along); obstacles not
    /// tracked yet are left out. `rest[ball][j]` are the cover ellipses of the polygons as
    /// written (inflated by the ball's radius), ellipse `j` belonging to obstacle `owner[j]`;
    /// every ellipse of an obstacle moves with it, about the centroid of its polygon as
    /// written.
    pub fn barrier_frames(
        &self,
        obstacles: &[Obstacle],
        owner: &[usize],
        rest: &[Vec<BarrierEllipse>],
        now: f64,
        horizon: usize,
        dt: f64,
    ) -> Vec<Vec<Vec<BarrierEllipse>>> {
        let centroids: Vec<[f64; 2]> = obstacles.iter().map(|o| o.polygon.centroid()).collect();
        rest.iter()
            .map(|ball| {
                (0..horizon.max(1))
                    .map(|t| {
                        let time = now + t as f64 * dt;
                        ball.iter()
                            .zip(owner)
                            .filter_map(|(e, &i)| {
                                let o = obstacles.get(i)?;
                                if o.is_map() {
                                    return Some(e.clone());
                                }
                                let p = self.tracks.get(i)?.as_ref()?.predict(time);
                                Some(e.moved(centroids[i], p.centre, p.angle))
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect()
    }
}

/// The true polygons of `obstacles` at time `t` (s), vertices `[x, y]` (m); an obstacle not
/// present yet gives an empty list (so indices match the obstacles).
pub fn true_polygons(obstacles: &[Obstacle], t: f64) -> Vec<Vec<[f64; 2]>> {
    obstacles
        .iter()
        .map(|o| {
            if !o.present_at(t) {
                return vec![];
            }
            o.polygon_at(t)
                .map(|p| p.vertices().to_vec())
                .unwrap_or_default()
        })
        .collect()
}
