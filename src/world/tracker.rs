//! The obstacle tracker (SPEC §5): a separate estimator that receives noisy measurements of
//! every present obstacle's centroid and orientation each step and keeps, per obstacle,
//!
//! * an interacting multiple model (IMM, the default `tracker.model = "imm"`) of a
//!   constant-velocity Kalman filter on `[p_x, p_y, v_x, v_y]` and a coordinated-turn
//!   extended Kalman filter on `[p_x, p_y, v_x, v_y, ω_v]` (a mover whose direction of
//!   travel turns at the rate `ω_v`), or the constant-velocity filter alone
//!   (`"constant_velocity"`, SPEC §5), and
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
//!
//! The coordinated-turn model and the IMM recursion are those of Bar-Shalom, Li and
//! Kirubarajan (ch. 11, maneuvering targets): per measurement the two filters are mixed
//! with the mode probabilities and the switching matrix, predicted, updated, and the mode
//! probabilities reweighted by each filter's measurement likelihood. The predicted poses
//! of a track over the horizon follow the more probable model (`docs/dynamic.md`,
//! "Turning movers").

use super::motion::Obstacle;
use crate::planner::BarrierEllipse;
use nalgebra::{Matrix2, Matrix4, Matrix5, SMatrix, SVector, Vector2, Vector4, Vector5};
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
    /// How a mover's path is predicted.
    pub model: TrackerModel,
    /// IMM: standard deviation `σ_ω` of the white change of the coordinated-turn model's
    /// turn rate `ω_v` (rad/s²; `Q_ωω = σ_ω² Δt²` per interval).
    pub turn_rate_noise: f64,
    /// IMM: probability that the mover switches model between two measurements (the
    /// off-diagonal of the switching matrix), in `(0, 1)`.
    pub switch_probability: f64,
}

impl Default for TrackerSettings {
    fn default() -> Self {
        Self {
            position_noise: 0.02,
            process_noise: 0.5,
            angle_noise: 0.02,
            angle_process_noise: 0.5,
            model: TrackerModel::Imm,
            turn_rate_noise: 0.3,
            switch_probability: 0.05,
        }
    }
}

/// The motion model of the position tracker (`tracker.model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackerModel {
    /// The constant-velocity Kalman filter alone: straight-line predictions (SPEC §5).
    ConstantVelocity,
    /// The IMM of the constant-velocity filter and a coordinated-turn EKF (the default): a
    /// mover whose direction of travel turns (a circle, a spiral) is predicted along its arc.
    #[default]
    Imm,
}

/// Initial probability of the coordinated-turn model of a new IMM track.
pub const INITIAL_TURN_PROBABILITY: f64 = 0.5;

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
    /// The coordinated-turn filter of the IMM (`None` for the constant-velocity tracker).
    /// With it, `state` and `covariance` are the IMM's constant-velocity filter.
    pub turning: Option<TurnFilter>,
}

/// The coordinated-turn EKF of an IMM track and the probability of its model.
#[derive(Debug, Clone, PartialEq)]
pub struct TurnFilter {
    /// `[p_x, p_y, v_x, v_y, ω_v]` (m, m/s, rad/s).
    pub state: Vector5<f64>,
    /// Its covariance.
    pub covariance: Matrix5<f64>,
    /// Probability of the coordinated-turn model (that of the constant-velocity one is
    /// `1 −` it).
    pub probability: f64,
}

/// The coordinated-turn motion over `h` s and its Jacobian in the state
/// (Bar-Shalom et al., ch. 11):
///
/// ```text
/// p' = p + a(ω) v + b(ω) J v,   v' = Rot(ω h) v,   ω' = ω,
/// a = sin(ω h)/ω,  b = (1 − cos(ω h))/ω,  J = [[0, −1], [1, 0]]
/// ```
///
/// with the series `a = h − ω²h³/6`, `b = ωh²/2 − ω³h⁴/24` below `|ω h| = 10⁻⁴` (where the
/// quotients lose their digits), so `ω → 0` is the constant-velocity motion.
pub fn coordinated_turn(x: &Vector5<f64>, h: f64) -> (Vector5<f64>, Matrix5<f64>) {
    let (vx, vy, w) = (x[2], x[3], x[4]);
    let th = w * h;
    let (sn, cs) = th.sin_cos();
    let (a, b, da, db) = if th.abs() < 1e-4 {
        let h2 = h * h;
        (
            h - w * w * h2 * h / 6.0,
            w * h2 / 2.0 - w * w * w * h2 * h2 / 24.0,
            -w * h2 * h / 3.0,
            h2 / 2.0 - w * w * h2 * h2 / 8.0,
        )
    } else {
        (
            sn / w,
            (1.0 - cs) / w,
            h * cs / w - sn / (w * w),
            h * sn / w - (1.0 - cs) / (w * w),
        )
    };
    let next = Vector5::new(
        x[0] + a * vx - b * vy,
        x[1] + b * vx + a * vy,
        cs * vx - sn * vy,
        sn * vx + cs * vy,
        w,
    );
    let mut f = Matrix5::identity();
    f[(0, 2)] = a;
    f[(0, 3)] = -b;
    f[(1, 2)] = b;
    f[(1, 3)] = a;
    f[(2, 2)] = cs;
    f[(2, 3)] = -sn;
    f[(3, 2)] = sn;
    f[(3, 3)] = cs;
    f[(0, 4)] = da * vx - db * vy;
    f[(1, 4)] = db * vx + da * vy;
    f[(2, 4)] = -h * (sn * vx + cs * vy);
    f[(3, 4)] = h * (cs * vx - sn * vy);
    (next, f)
}

/// The white-acceleration process noise of one interval `h` on `[p, v]` per axis:
/// `σ_a² [[h⁴/4, h³/2], [h³/2, h²]]`, as `(h⁴/4, h³/2, h²)·σ_a²`.
fn acceleration_noise(sigma: f64, h: f64) -> (f64, f64, f64) {
    let q = sigma.powi(2);
    (q * (h.powi(4) / 4.0), q * (h.powi(3) / 2.0), q * (h * h))
}

/// `log N(y; 0, S)` of a 2-D residual (`s_inv = S⁻¹`), or `None` when `S` is not positive
/// definite.
fn log_likelihood(y: &Vector2<f64>, s: &Matrix2<f64>, s_inv: &Matrix2<f64>) -> Option<f64> {
    let det = s.determinant();
    (det > 0.0 && det.is_finite()).then(|| {
        -0.5 * (y.dot(&(s_inv * y)) + det.ln()) - std::f64::consts::LN_2 - std::f64::consts::PI.ln()
    })
}

/// Kalman update of a state whose first two components are the position with the centroid
/// measurement `centre` of variance `r` per axis: `H = [I 0]`, Joseph form (it keeps `P`
/// symmetric positive definite). Skipped when `S = H P Hᵀ + r I` is singular (`r > 0` is
/// validated). Returns the residual's log-likelihood `log N(y; 0, S)`, `None` when `S` is
/// not positive definite.
fn position_update<const N: usize>(
    x: &mut SVector<f64, N>,
    p: &mut SMatrix<f64, N, N>,
    centre: [f64; 2],
    r: f64,
) -> Option<f64> {
    let p0 = *p;
    let s_mat = p0.fixed_view::<2, 2>(0, 0).into_owned() + Matrix2::identity() * r;
    let s_inv = s_mat.try_inverse()?;
    let k = p0.fixed_view::<N, 2>(0, 0) * s_inv;
    let y = Vector2::new(centre[0] - x[0], centre[1] - x[1]);
    let ll = log_likelihood(&y, &s_mat, &s_inv);
    *x += k * y;
    let mut h = SMatrix::<f64, 2, N>::zeros();
    h[(0, 0)] = 1.0;
    h[(1, 1)] = 1.0;
    let ikh = SMatrix::<f64, N, N>::identity() - k * h;
    *p = ikh * p0 * ikh.transpose() + k * k.transpose() * r;
    ll
}

impl TurnFilter {
    fn new(z: &Measurement, s: &TrackerSettings) -> Self {
        let (r, v) = (s.position_noise.powi(2), INITIAL_RATE_STD.powi(2));
        Self {
            state: Vector5::new(z.centre[0], z.centre[1], 0.0, 0.0, 0.0),
            covariance: Matrix5::from_diagonal(&Vector5::new(r, r, v, v, v)),
            probability: INITIAL_TURN_PROBABILITY,
        }
    }

    /// EKF predict over `h` s: `x ← f(x)`, `P ← F P Fᵀ + Q`.
    fn predict(&mut self, h: f64, s: &TrackerSettings) {
        let (next, f) = coordinated_turn(&self.state, h);
        // The constant-velocity model's noise on `[p, v]`, and the turn rate's.
        let mut q = Matrix5::zeros();
        q.fixed_view_mut::<4, 4>(0, 0)
            .copy_from(&cv_transition(h, s).1);
        q[(4, 4)] = (s.turn_rate_noise * h).powi(2);
        self.state = next;
        self.covariance = f * self.covariance * f.transpose() + q;
    }

    /// Position update ([`position_update`]); the log-likelihood of the residual.
    fn update(&mut self, z: &Measurement, r: f64) -> Option<f64> {
        position_update(&mut self.state, &mut self.covariance, z.centre, r)
    }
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
            turning: (s.model == TrackerModel::Imm).then(|| TurnFilter::new(z, s)),
        }
    }

    /// One tracker step to time `t` with `z`: the constant-velocity (and orientation)
    /// filter's predict and update, and with the IMM first the mixing ([`Track::mix`]),
    /// then the coordinated-turn filter's predict and update and the new mode
    /// probabilities `μ_j ∝ Λ_j c_j`, `Λ_j` each filter's likelihood of its residual
    /// (Bar-Shalom et al., ch. 11).
    fn step(&mut self, t: f64, z: &Measurement, s: &TrackerSettings) {
        let dt = t - self.time;
        let c = self.mix(s);
        self.predict_to(t, s);
        let ll_cv = self.update(z, s);
        let (Some(c), Some(ct)) = (c, self.turning.as_mut()) else {
            return;
        };
        if dt > 0.0 {
            ct.predict(dt, s);
        }
        let ll_ct = ct.update(z, s.position_noise.powi(2));
        if let (Some(l0), Some(l1)) = (ll_cv, ll_ct) {
            // In logarithms: the likelihoods of a far residual underflow.
            let (a0, a1) = (l0 + c[0].ln(), l1 + c[1].ln());
            let m = a0.max(a1);
            let (w0, w1) = ((a0 - m).exp(), (a1 - m).exp());
            let p1 = w1 / (w0 + w1);
            if p1.is_finite() {
                ct.probability = p1;
            }
        }
    }

    /// The IMM's mixing of the constant-velocity filter `0` and the coordinated-turn filter
    /// `1` with the switching matrix `π_ij` (`1 − p_s` on the diagonal); returns the
    /// predicted mode probabilities `c` (`None` without the IMM):
    ///
    /// ```text
    /// c_j = Σ_i π_ij μ_i,   μ_{i|j} = π_ij μ_i / c_j
    /// x̄_j = Σ_i μ_{i|j} x_i,   P̄_j = Σ_i μ_{i|j} (P_i + (x_i − x̄_j)(x_i − x̄_j)ᵀ)
    /// ```
    ///
    /// The constant-velocity state has no `ω_v`: mixed into the turn filter it takes that
    /// filter's own `ω_v` and variance (no cross-covariance), and the turn filter enters the
    /// constant-velocity one by its `[p, v]` block.
    fn mix(&mut self, s: &TrackerSettings) -> Option<[f64; 2]> {
        let ct = self.turning.as_mut()?;
        let ps = s.switch_probability;
        let mu = [1.0 - ct.probability, ct.probability];
        let c = [
            (1.0 - ps) * mu[0] + ps * mu[1],
            ps * mu[0] + (1.0 - ps) * mu[1],
        ];
        // μ_{i|j}: into the CV filter (j = 0) and into the CT filter (j = 1).
        let into_cv = [(1.0 - ps) * mu[0] / c[0], ps * mu[1] / c[0]];
        let into_ct = [ps * mu[0] / c[1], (1.0 - ps) * mu[1] / c[1]];
        let ct4: Vector4<f64> = ct.state.fixed_rows::<4>(0).into_owned();
        let ct4p: Matrix4<f64> = ct.covariance.fixed_view::<4, 4>(0, 0).into_owned();
        let x_cv = self.state * into_cv[0] + ct4 * into_cv[1];
        let (d0, d1) = (self.state - x_cv, ct4 - x_cv);
        let p_cv = (self.covariance + d0 * d0.transpose()) * into_cv[0]
            + (ct4p + d1 * d1.transpose()) * into_cv[1];
        let mut cv5 = ct.state;
        cv5.fixed_rows_mut::<4>(0).copy_from(&self.state);
        let mut cv5p = Matrix5::zeros();
        cv5p.fixed_view_mut::<4, 4>(0, 0)
            .copy_from(&self.covariance);
        cv5p[(4, 4)] = ct.covariance[(4, 4)];
        let x_ct = cv5 * into_ct[0] + ct.state * into_ct[1];
        let (e0, e1) = (cv5 - x_ct, ct.state - x_ct);
        let p_ct = (cv5p + e0 * e0.transpose()) * into_ct[0]
            + (ct.covariance + e1 * e1.transpose()) * into_ct[1];
        ct.state = x_ct;
        ct.covariance = p_ct;
        self.state = x_cv;
        self.covariance = p_cv;
        Some(c)
    }

    /// Kalman predict to `t`: `x ← F x`, `P ← F P Fᵀ + Q` with
    /// `F = [[I, Δt I], [0, I]]`, `Q = σ_a² [[Δt⁴/4 I, Δt³/2 I], [Δt³/2 I, Δt² I]]`.
    fn predict_to(&mut self, t: f64, s: &TrackerSettings) {
        let dt = t - self.time;
        if dt <= 0.0 {
            return;
        }
        let (f, q) = cv_transition(dt, s);
        self.state = f * self.state;
        self.covariance = f * self.covariance * f.transpose() + q;
        let f2 = Matrix2::new(1.0, dt, 0.0, 1.0);
        let (a, b, c) = acceleration_noise(s.angle_process_noise, dt);
        let q2 = Matrix2::new(a, b, b, c);
        self.turn = f2 * self.turn;
        self.turn_covariance = f2 * self.turn_covariance * f2.transpose() + q2;
        self.time = t;
    }

    /// Kalman update with `z`: the position ([`position_update`], `H = [I 0]`) and the angle
    /// (`H = [1 0]`, residual wrapped to (−π, π]), Joseph form. Returns the position
    /// residual's log-likelihood.
    fn update(&mut self, z: &Measurement, s: &TrackerSettings) -> Option<f64> {
        let r = s.position_noise.powi(2);
        let ll = position_update(&mut self.state, &mut self.covariance, z.centre, r);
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
        ll
    }

    /// The coordinated-turn filter when the horizon's predictions follow it: the IMM's more
    /// probable model (`μ_CT > 0.5`).
    fn turning_model(&self) -> Option<&TurnFilter> {
        self.turning.as_ref().filter(|ct| ct.probability > 0.5)
    }

    /// The turn rate `ω_v` (rad/s) the predictions of [`Track::predict`] follow, or `None`
    /// when they follow a straight line.
    pub fn predicted_turn_rate(&self) -> Option<f64> {
        self.turning_model().map(|ct| ct.state[4])
    }

    /// The predicted pose at time `t ≥ time` (s): `p + v (t − time)`, `α + ω (t − time)`;
    /// an IMM track whose coordinated-turn model is the more probable one moves its centroid
    /// along that model's arc ([`coordinated_turn`]) instead.
    pub fn predict(&self, t: f64) -> Prediction {
        let h = (t - self.time).max(0.0);
        let centre = match self.turning_model() {
            Some(ct) => {
                let (x, _) = coordinated_turn(&ct.state, h);
                [x[0], x[1]]
            }
            None => [
                self.state[0] + self.state[2] * h,
                self.state[1] + self.state[3] * h,
            ],
        };
        Prediction {
            centre,
            angle: self.turn[0] + self.turn[1] * h,
        }
    }
}

/// The constant-velocity transition over `h` s: `F = [[I, h I], [0, I]]` and
/// `Q = σ_a² [[h⁴/4 I, h³/2 I], [h³/2 I, h² I]]`.
fn cv_transition(h: f64, s: &TrackerSettings) -> (Matrix4<f64>, Matrix4<f64>) {
    let mut f = Matrix4::identity();
    f[(0, 2)] = h;
    f[(1, 3)] = h;
    let (a, b, c) = acceleration_noise(s.process_noise, h);
    let q = Matrix4::new(
        a, 0.0, b, 0.0, //
        0.0, a, 0.0, b, //
        b, 0.0, c, 0.0, //
        0.0, b, 0.0, c,
    );
    (f, q)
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
                Some(tr) => tr.step(t, z, &self.settings),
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
            let (ct, ctp, mu): (&[f64], &[f64], &[f64]) = match &t.turning {
                Some(c) => (
                    c.state.as_slice(),
                    c.covariance.as_slice(),
                    std::slice::from_ref(&c.probability),
                ),
                None => (&[], &[], &[]),
            };
            let parts: [(&'static str, &[f64]); 7] = [
                ("state", t.state.as_slice()),
                ("covariance", t.covariance.as_slice()),
                ("turn state", t.turn.as_slice()),
                ("turn covariance", t.turn_covariance.as_slice()),
                ("coordinated-turn state", ct),
                ("coordinated-turn covariance", ctp),
                ("coordinated-turn probability", mu),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Polygon;
    use crate::world::Motion;
    use rand::SeedableRng;

    /// The coordinated-turn Jacobian against central differences, on both sides of the
    /// series branch (`|ω h| = 10⁻⁴`) and at `ω = 0`; there the motion is the
    /// constant-velocity one to the last bits.
    #[test]
    fn the_coordinated_turn_jacobian_matches_central_differences() {
        for (w, h) in [
            (0.7, 0.2),
            (-1.3, 0.5),
            (4e-4, 0.2),
            (6e-4, 0.2),
            (0.0, 0.3),
            (2.0, 2.0),
        ] {
            let x = Vector5::new(0.3, -1.2, 0.8, -0.45, w);
            let (_, f) = coordinated_turn(&x, h);
            for j in 0..5 {
                let e = 1e-6;
                let (mut xp, mut xm) = (x, x);
                xp[j] += e;
                xm[j] -= e;
                let num = (coordinated_turn(&xp, h).0 - coordinated_turn(&xm, h).0) / (2.0 * e);
                for i in 0..5 {
                    assert!(
                        (f[(i, j)] - num[i]).abs() <= 1e-7 * num[i].abs().max(1.0),
                        "ω {w}, h {h}, ∂{i}/∂{j}: {} vs {}",
                        f[(i, j)],
                        num[i]
                    );
                }
            }
        }
        let x = Vector5::new(0.3, -1.2, 0.8, -0.45, 0.0);
        let (y, _) = coordinated_turn(&x, 0.3);
        assert_eq!(
            [y[0], y[1], y[2], y[3]],
            [0.3 + 0.8 * 0.3, -1.2 - 0.45 * 0.3, 0.8, -0.45]
        );
    }

    /// The coordinated turn is the world's constant-velocity motion with a turn rate
    /// ([`Motion::ConstantVelocity`]): from the pose at `t₀` it lands on the pose at
    /// `t₀ + h` to rounding.
    #[test]
    fn the_coordinated_turn_follows_the_worlds_turning_motion() {
        let (v, w): ([f64; 2], f64) = ([0.6, 0.2], -0.9);
        let m = Motion::ConstantVelocity {
            velocity: v,
            turn_rate: w,
        };
        let (t0, h) = (1.7, 2.3);
        let p0 = m.pose([0.0, 0.0], t0).offset;
        let (s, c) = (w * t0).sin_cos();
        let v0 = [c * v[0] - s * v[1], s * v[0] + c * v[1]];
        let (y, _) = coordinated_turn(&Vector5::new(p0[0], p0[1], v0[0], v0[1], w), h);
        let p1 = m.pose([0.0, 0.0], t0 + h).offset;
        assert!(
            (y[0] - p1[0]).abs() < 1e-12 && (y[1] - p1[1]).abs() < 1e-12,
            "{y:?} vs {p1:?}"
        );
    }

    fn square(c: [f64; 2]) -> Polygon {
        let h = 0.1;
        let v = vec![
            [c[0] - h, c[1] - h],
            [c[0] + h, c[1] - h],
            [c[0] + h, c[1] + h],
            [c[0] - h, c[1] + h],
        ];
        Polygon::new("sq", v).unwrap()
    }

    /// Tracks `motion` for 40 measurements 0.1 s apart with `model`; returns the track and
    /// the prediction error 1.5 s past the last measurement (m).
    fn tracked(motion: Motion, model: TrackerModel, seed: u64) -> (Track, f64) {
        let o = Obstacle {
            polygon: square([1.0, 1.0]),
            motion,
            appears_at: 0.0,
        };
        let settings = TrackerSettings {
            model,
            ..TrackerSettings::default()
        };
        let mut tracker = Tracker::new(settings, 1);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let dt = 0.1;
        for k in 0..40 {
            let t = k as f64 * dt;
            let z = tracker.measure(std::slice::from_ref(&o), t, &mut rng);
            tracker.update(t, &z);
        }
        let track = tracker.tracks[0].clone().unwrap();
        let ahead = track.time + 1.5;
        let p = track.predict(ahead).centre;
        let truth = o.pose(ahead).offset;
        let c = o.polygon.centroid();
        let err = (p[0] - c[0] - truth[0]).hypot(p[1] - c[1] - truth[1]);
        (track, err)
    }

    /// A mover on a circle (1 m/s, turning at 0.8 rad/s), 20 seeds: the IMM puts most of its
    /// probability on the turn model (0.71–0.96 measured), estimates the turn rate within
    /// 0.1 rad/s and predicts 1.5 s ahead within 0.3 m and a third of the constant-velocity
    /// tracker's error (0.03–0.22 m against 0.99–1.22 m measured). A straight mover keeps
    /// the constant-velocity model the more probable one (0.43 on the turn model) and the
    /// same prediction to 1 cm.
    #[test]
    fn the_imm_follows_a_turning_mover_and_keeps_a_straight_one_straight() {
        let turning = Motion::ConstantVelocity {
            velocity: [1.0, 0.0],
            turn_rate: 0.8,
        };
        let straight = Motion::ConstantVelocity {
            velocity: [0.5, 0.3],
            turn_rate: 0.0,
        };
        for seed in 0..20 {
            let (imm, e_imm) = tracked(turning.clone(), TrackerModel::Imm, seed);
            let (cv, e_cv) = tracked(turning.clone(), TrackerModel::ConstantVelocity, seed);
            let ct = imm.turning.as_ref().unwrap();
            assert!(ct.probability > 0.6, "seed {seed}: μ_CT {}", ct.probability);
            assert!(
                (ct.state[4] - 0.8).abs() < 0.1,
                "seed {seed}: ω̂ {}",
                ct.state[4]
            );
            assert!(
                e_imm < 0.3 && e_cv > 0.9 && e_imm < e_cv / 3.0,
                "seed {seed}: {e_imm} vs {e_cv}"
            );
            assert!(cv.turning.is_none() && cv.predicted_turn_rate().is_none());
            let w = imm.predicted_turn_rate().expect("the arc is predicted");
            assert!((w - 0.8).abs() < 0.1, "seed {seed}: {w}");
            let (imm, e_imm) = tracked(straight.clone(), TrackerModel::Imm, seed);
            let (_, e_cv) = tracked(straight.clone(), TrackerModel::ConstantVelocity, seed);
            let mu = imm.turning.as_ref().unwrap().probability;
            assert!(mu < 0.5, "seed {seed}: μ_CT {mu} on a straight mover");
            assert!(imm.predicted_turn_rate().is_none(), "seed {seed}");
            assert!((e_imm - e_cv).abs() < 0.01, "seed {seed}: {e_imm}, {e_cv}");
        }
    }
}
