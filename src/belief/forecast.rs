//! The certainty forecast (issue 13): how narrow a belief can get on a way and parked at a
//! place, from the linearised models — for the localisation detours of the closed loop and
//! the generator's solvability test (`docs/deviations.md`).
//!
//! The Kalman covariance recursion (SPEC §2's models linearised: `A = ∂f/∂x` at the control
//! that moves the state to the step's position ([`MotionModel::control_toward`], the heading
//! kept), `Q = G Gᵀ dt`, the sensor's `H` and `R = diag(σ²)` of the readings visible at the
//! step's position) from a belief's second moment:
//!
//! ```text
//! Σ⁻ = A Σ Aᵀ + Q,   K = Σ⁻Hᵀ(HΣ⁻Hᵀ + R)⁻¹,   Σ = (I − KH)Σ⁻
//! ```
//!
//! For the point robot `A = I`; for the mecanum base `A` carries the heading's uncertainty
//! into the position, `∂p/∂θ = (−Δy, Δx)` for a step `Δ` (a belief localised at a landmark
//! spreads sideways on the way back by the distance times its heading's spread).
//!
//! The goal region of radius `r` holds the mass of a centred Gaussian with the forecast
//! position covariance (eigenvalues `λ₁, λ₂`),
//!
//! ```text
//! P = 1/(2π√(λ₁λ₂)) ∫₀^{2π} (1 − exp(−r² c(θ)/2)) / c(θ) dθ,   c(θ) = cos²θ/λ₁ + sin²θ/λ₂
//! ```
//!
//! ([`goal_mass`], a 64-point rule; `1 − exp(−r²/(2σ²))` for a round one). The forecast is a
//! linear-Gaussian prediction, not the particle filter.

use crate::model::{MotionModel, Sensor};
use nalgebra::DMatrix;

/// Most steps parked at the goal a forecast counts.
pub const FORECAST_PARK_STEPS: usize = 200;

/// Points of the angular rule of [`goal_mass`].
const MASS_POINTS: usize = 64;

/// Position variance `q = tr(G Gᵀ)·dt` (m²) one step of process noise adds at `x`.
pub fn step_variance(model: &dyn MotionModel, x: &[f64], dt: f64) -> f64 {
    let mut g = DMatrix::zeros(model.state_dim(), model.noise_dim());
    model.noise_gain(x, &mut g);
    (0..g.ncols())
        .map(|k| g[(0, k)] * g[(0, k)] + g[(1, k)] * g[(1, k)])
        .sum::<f64>()
        * dt
}

/// `P(σ) = 1 − exp(−r²/(2σ²))`: the mass within `r` of the centre of an isotropic planar
/// Gaussian whose position variance (trace) is `variance = 2σ²`.
pub fn isotropic_mass(variance: f64, r: f64) -> f64 {
    if variance <= 0.0 {
        return 1.0;
    }
    1.0 - (-r * r / variance).exp()
}

/// The largest position variance (trace, m²) whose isotropic mass within `r` passes `p`.
pub fn variance_for(p: f64, r: f64) -> f64 {
    if p <= 0.0 {
        return f64::INFINITY;
    }
    if p >= 1.0 {
        return 0.0;
    }
    -r * r / (1.0 - p).ln()
}

/// The mass within `r` of the centre of a planar Gaussian with position covariance
/// `[[a, b], [b, c]]` (the angular rule of the module's doc); 1 for a point, 0 for a
/// non-finite covariance.
pub fn goal_mass(a: f64, b: f64, c: f64, r: f64) -> f64 {
    if ![a, b, c].iter().all(|v| v.is_finite()) {
        return 0.0;
    }
    let mean = 0.5 * (a + c);
    let root = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (l1, l2) = ((mean + root).max(1e-300), (mean - root).max(1e-300));
    if l1 <= 1e-300 {
        return 1.0;
    }
    let h = std::f64::consts::TAU / MASS_POINTS as f64;
    let sum: f64 = (0..MASS_POINTS)
        .map(|i| {
            let (sn, cs) = ((i as f64 + 0.5) * h).sin_cos();
            let k = cs * cs / l1 + sn * sn / l2;
            -(-0.5 * r * r * k).exp_m1() / k
        })
        .sum();
    (sum * h / (std::f64::consts::TAU * (l1 * l2).sqrt())).clamp(0.0, 1.0)
}

/// The linear-Gaussian covariance forecast of the module's doc: the second moment of a
/// belief moved along a way and parked, with the readings visible at every step.
pub struct Forecast<'a> {
    model: &'a dyn MotionModel,
    sensor: &'a dyn Sensor,
    dt: f64,
    /// The state the readings are taken at (position moved along the way, heading kept).
    x: Vec<f64>,
    /// The forecast second moment (`n_x × n_x`).
    pub sigma: DMatrix<f64>,
    g: DMatrix<f64>,
    h: DMatrix<f64>,
    std: Vec<f64>,
    mask: Vec<bool>,
    /// The step's state Jacobian, its (unused) control Jacobian, control and target state.
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    u: Vec<f64>,
    target: Vec<f64>,
}

/// The Kalman update of `Σ` by readings `H` with independent noise variances `var`, in the
/// covariance form: `S = H Σ Hᵀ + R`, `K = Σ Hᵀ S⁻¹`, `Σ − K H Σ`, symmetrised. `None` when
/// `S` is not positive definite.
fn covariance_update(sigma: &DMatrix<f64>, h: &DMatrix<f64>, var: &[f64]) -> Option<DMatrix<f64>> {
    let mut s = h * sigma * h.transpose();
    for (i, v) in var.iter().enumerate() {
        s[(i, i)] += v;
    }
    let chol = s.cholesky()?;
    let sht = sigma * h.transpose();
    let k = chol.solve(&sht.transpose()).transpose();
    let next = sigma - &k * h * sigma;
    Some(0.5 * (&next + next.transpose()))
}

/// The same update in the information form, `(I + Σ J)⁻¹ Σ` with `J = Hᵀ R⁻¹ H`: `O(m n² +
/// n³)` for `m` readings instead of the innovation's `O(m³)`, and no inverse of `Σ` (a point
/// belief, `Σ = 0`, is fine). `None` when `I + Σ J` is singular.
fn information_update(sigma: &DMatrix<f64>, h: &DMatrix<f64>, var: &[f64]) -> Option<DMatrix<f64>> {
    let mut hr = h.clone();
    for (i, v) in var.iter().enumerate() {
        hr.row_mut(i).scale_mut(1.0 / v.sqrt());
    }
    let j = hr.transpose() * &hr;
    let n = sigma.nrows();
    let next = (DMatrix::identity(n, n) + sigma * j).lu().solve(sigma)?;
    Some(0.5 * (&next + next.transpose()))
}

/// More readings than this in one step take the information form of the update
/// ([`Forecast::step`]): the covariance form's innovation costs `O(m³)` in the `m` readings.
/// Up to it (8 range-bearing landmarks: every shipped and generated scenario, the maps and
/// BARN) the covariance form runs, as it always did.
pub const INFORMATION_FORM_ROWS: usize = 16;

impl<'a> Forecast<'a> {
    /// From the second moment `s0` at the position `at`, the other state components (the
    /// heading) those of `template` (0 where it is shorter than the state).
    pub fn new(
        model: &'a dyn MotionModel,
        sensor: &'a dyn Sensor,
        dt: f64,
        template: &[f64],
        at: [f64; 2],
        s0: DMatrix<f64>,
    ) -> Self {
        let (nx, nz) = (model.state_dim(), sensor.dim_z());
        let mut x = vec![0.0; nx];
        let n = nx.min(template.len());
        x[..n].copy_from_slice(&template[..n]);
        x[0] = at[0];
        x[1] = at[1];
        Self {
            model,
            sensor,
            dt,
            x,
            sigma: s0,
            g: DMatrix::zeros(nx, model.noise_dim()),
            h: DMatrix::zeros(nz, nx),
            std: vec![0.0; nz],
            mask: vec![false; nz],
            a: DMatrix::zeros(nx, nx),
            b: DMatrix::zeros(nx, model.control_dim()),
            u: vec![0.0; model.control_dim()],
            target: vec![0.0; nx],
        }
    }

    /// One step ending at `p`: the motion to it (`Σ ← A Σ Aᵀ`, `A` at the control towards
    /// `p`; standing still, at `u = 0`) and its process noise, then the readings visible
    /// there.
    pub fn step(&mut self, p: [f64; 2]) {
        self.target.copy_from_slice(&self.x);
        self.target[0] = p[0];
        self.target[1] = p[1];
        if self.target == self.x {
            self.u.iter_mut().for_each(|v| *v = 0.0);
        } else {
            self.model
                .control_toward(&self.x, &self.target, self.dt, &mut self.u);
        }
        self.model
            .jacobians(&self.x, &self.u, self.dt, &mut self.a, &mut self.b);
        self.x.copy_from_slice(&self.target);
        self.model.noise_gain(&self.x, &mut self.g);
        self.sigma =
            &self.a * &self.sigma * self.a.transpose() + &self.g * self.g.transpose() * self.dt;
        self.sensor.jacobian(&self.x, &mut self.h);
        self.sensor.noise_std(&self.x, &mut self.std);
        self.sensor.visible(&self.x, &mut self.mask);
        let rows: Vec<usize> = (0..self.mask.len())
            .filter(|&k| self.mask[k] && self.std[k].is_finite() && self.std[k] > 0.0)
            .collect();
        if rows.is_empty() {
            return;
        }
        let h = self.h.select_rows(rows.iter());
        let var: Vec<f64> = rows.iter().map(|&k| self.std[k] * self.std[k]).collect();
        let next = if rows.len() > INFORMATION_FORM_ROWS {
            information_update(&self.sigma, &h, &var)
        } else {
            covariance_update(&self.sigma, &h, &var)
        };
        if let Some(next) = next {
            self.sigma = next;
        }
    }

    /// The distance (m) one step covers at full planar speed, `v·dt` (infinite when the
    /// model bounds no speed).
    fn step_reach(&self) -> f64 {
        self.model
            .max_planar_speed()
            .filter(|v| *v > 0.0)
            .map_or(f64::INFINITY, |v| v * self.dt)
    }

    /// Along `points` at full planar speed (one step per `v·dt`); returns the steps taken.
    pub fn along(&mut self, points: &[[f64; 2]]) -> usize {
        let reach = self.step_reach();
        let mut steps = 0;
        for w in points.windows(2) {
            let (a, b) = (w[0], w[1]);
            let d = (b[0] - a[0]).hypot(b[1] - a[1]);
            let n = if reach.is_finite() {
                (d / reach).ceil() as usize
            } else {
                1
            };
            for i in 1..=n {
                let f = i as f64 / n as f64;
                self.step([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]);
            }
            steps += n;
        }
        steps
    }

    /// Along the polyline `points` by arc length at full planar speed: `n = ⌈L/(v·dt)⌉`
    /// steps for its length `L`, the `i`-th ending at arc length `iL/n`: unlike
    /// [`Self::along`] it does not stop at the corners (for two points it is `along`).
    /// Returns `n`.
    pub fn along_path(&mut self, points: &[[f64; 2]]) -> usize {
        if points.len() <= 2 {
            return self.along(points);
        }
        let lengths: Vec<f64> = points
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .collect();
        let total: f64 = lengths.iter().sum();
        let reach = self.step_reach();
        if total <= 0.0 {
            return 0;
        }
        if !reach.is_finite() {
            self.step(points[points.len() - 1]);
            return 1;
        }
        let n = (total / reach).ceil() as usize;
        let (mut seg, mut before) = (0, 0.0);
        for i in 1..=n {
            let s = total * i as f64 / n as f64;
            while seg + 1 < lengths.len() && before + lengths[seg] < s {
                before += lengths[seg];
                seg += 1;
            }
            let f = if lengths[seg] > 0.0 {
                ((s - before) / lengths[seg]).clamp(0.0, 1.0)
            } else {
                1.0
            };
            let (a, b) = (points[seg], points[seg + 1]);
            let p = if i == n {
                points[points.len() - 1]
            } else {
                [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
            };
            self.step(p);
        }
        n
    }

    /// One step to each of `points` after the first (a plan's positions); the steps taken.
    pub fn through(&mut self, points: &[[f64; 2]]) -> usize {
        for p in points.iter().skip(1) {
            self.step(*p);
        }
        points.len().saturating_sub(1)
    }

    /// `n` steps standing at `p`.
    pub fn park(&mut self, p: [f64; 2], n: usize) {
        for _ in 0..n {
            self.step(p);
        }
    }

    /// `n` steps standing at `p`; the largest goal mass (radius `r`) now or after any of
    /// them (the goal test passes at the first step above the threshold).
    pub fn park_best(&mut self, p: [f64; 2], n: usize, r: f64) -> f64 {
        let mut best = self.mass(r);
        for _ in 0..n {
            self.step(p);
            best = best.max(self.mass(r));
        }
        best
    }

    /// The goal mass of the forecast covariance.
    pub fn mass(&self, r: f64) -> f64 {
        let s = &self.sigma;
        goal_mass(s[(0, 0)], 0.5 * (s[(0, 1)] + s[(1, 0)]), s[(1, 1)], r)
    }
}

/// An optimistic bound on the goal probability any controller can certify (the generator's
/// solvability test): the best over `sources` — beliefs given by a position, a second
/// moment and the steps before the robot can hold them: each prior component as if the
/// robot knew it was in that one (from step 0), and a point at every landmark (the best a
/// localisation there can give; not before the straight line from the start at full speed
/// reaches it) — forecast along the straight line to the goal at full speed (the shortest
/// way without obstacles) and then parked there (the best step of the rest of `max_steps`,
/// at most [`FORECAST_PARK_STEPS`] of them). A source whose way to the goal does not fit in
/// `max_steps` counts for nothing. A goal probability above the bound is out of reach of
/// the linear-Gaussian models. [`certainty_bound_along`] takes the ways instead.
#[allow(clippy::too_many_arguments)] // the models, the goal region and the places
pub fn certainty_bound(
    model: &dyn MotionModel,
    sensor: &dyn Sensor,
    dt: f64,
    goal: &[f64],
    radius: f64,
    sources: &[([f64; 2], DMatrix<f64>, usize)],
    max_steps: usize,
) -> f64 {
    let g = [goal[0], goal[1]];
    let sources: Vec<BoundSource> = sources
        .iter()
        .map(|(s, s0, before)| BoundSource {
            way: vec![*s, g],
            s0: s0.clone(),
            before: *before,
        })
        .collect();
    certainty_bound_along(model, sensor, dt, goal, radius, &sources, max_steps)
}

/// One belief of [`certainty_bound_along`]: held at `way[0]` with second moment `s0` from
/// step `before` on, then moved along `way` (ending at the goal) at full speed.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundSource {
    /// The way from where the belief is held to the goal (a polyline, at least one point).
    pub way: Vec<[f64; 2]>,
    /// The belief's second moment there (`n_x × n_x`).
    pub s0: DMatrix<f64>,
    /// Steps before the robot can hold it (the way there at full speed).
    pub before: usize,
}

/// [`certainty_bound`] along given ways: each source's belief moved along its `way` by arc
/// length at full speed ([`Forecast::along_path`]) and then parked at the goal for the best
/// of the steps left of `max_steps` (at most [`FORECAST_PARK_STEPS`]); the best over the
/// sources whose way fits in `max_steps`, 0 if none does. With the shortest ways the body
/// can take (around the obstacles) it is as optimistic as the straight-line bound about the
/// belief (a point at a landmark) and exact about the time the ways take.
#[allow(clippy::too_many_arguments)] // the models, the goal region and the sources
pub fn certainty_bound_along(
    model: &dyn MotionModel,
    sensor: &dyn Sensor,
    dt: f64,
    goal: &[f64],
    radius: f64,
    sources: &[BoundSource],
    max_steps: usize,
) -> f64 {
    let g = [goal[0], goal[1]];
    sources
        .iter()
        .filter_map(|src| {
            let at = *src.way.first()?;
            let mut f = Forecast::new(model, sensor, dt, goal, at, src.s0.clone());
            let used = src.before + f.along_path(&src.way);
            let left = max_steps.checked_sub(used)?;
            Some(f.park_best(g, left.min(FORECAST_PARK_STEPS), radius))
        })
        .fold(0.0, f64::max)
}

/// Models for the tests of the forecast and of its users.
#[cfg(test)]
pub(crate) mod fixtures {
    use crate::model::{Holonomic2d, InfoAggregation, Landmark, NoiseGrowth, RangeBearing};

    /// A point robot with `u_max = 1` m/s and process noise `noise` m/√s per axis.
    pub(crate) fn robot(noise: f64) -> Holonomic2d {
        Holonomic2d {
            u_max: 1.0,
            process_noise: [noise, noise],
        }
    }

    /// The generator's light-dark sensor: `σ(d) = sqrt(0.01² + 0.03 d²)`.
    pub(crate) fn sensor(landmarks: &[[f64; 2]]) -> RangeBearing {
        let growth = NoiseGrowth {
            sigma0: 0.01,
            kappa: 0.03,
        };
        RangeBearing {
            landmarks: landmarks
                .iter()
                .map(|&position| Landmark { position })
                .collect(),
            range: growth,
            bearing: growth,
            max_range: None,
            heading_index: None,
            aggregation: InfoAggregation::Sum,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::fixtures::{robot, sensor};
    use super::*;

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(200))]
        /// The information form of the update is the covariance form's (Woodbury), to
        /// rounding, for random beliefs (point beliefs and heading states included), Jacobians
        /// and noise variances.
        #[test]
        fn the_information_form_is_the_covariance_forms_update(
            n in 2usize..=3,
            m in 1usize..=30,
            point in proptest::bool::ANY,
            entries in proptest::collection::vec(-1.0..1.0f64, 3 * 3 + 30 * 3),
            vars in proptest::collection::vec(1e-4..1.0f64, 30),
        ) {
            let l = DMatrix::from_fn(n, n, |i, j| entries[i * n + j]);
            let sigma = if point {
                DMatrix::zeros(n, n)
            } else {
                &l * l.transpose() * 0.1 + DMatrix::identity(n, n) * 1e-4
            };
            let h = DMatrix::from_fn(m, n, |i, j| entries[9 + i * n + j] * 3.0);
            let var = &vars[..m];
            let a = covariance_update(&sigma, &h, var).unwrap();
            let b = information_update(&sigma, &h, var).unwrap();
            let scale = sigma.norm().max(1e-12);
            proptest::prop_assert!((&a - &b).norm() <= 1e-9 * scale, "{a} {b}");
        }
    }

    /// A step with more readings than [`INFORMATION_FORM_ROWS`] (12 landmarks, 24 readings:
    /// the information form's branch) is the Kalman update by all of them: the same
    /// covariance, to rounding, as the motion and the covariance form applied by hand.
    #[test]
    fn a_step_with_many_readings_is_the_kalman_update_by_all_of_them() {
        let marks: Vec<[f64; 2]> = (0..12)
            .map(|i| [i as f64 * 0.7 - 4.0, if i % 2 == 0 { 1.5 } else { -1.2 }])
            .collect();
        let (model, sensor) = (robot(0.05), sensor(&marks));
        assert!(2 * marks.len() > INFORMATION_FORM_ROWS);
        let s0 = DMatrix::from_diagonal_element(2, 2, 0.04);
        let mut f = Forecast::new(&model, &sensor, 0.1, &[0.0, 0.0], [0.0, 0.0], s0.clone());
        f.step([0.05, 0.0]);
        // By hand: the motion, then the covariance form over every reading.
        let mut a = DMatrix::zeros(2, 2);
        let mut b = DMatrix::zeros(2, 2);
        model.jacobians(&[0.0, 0.0], &[0.5, 0.0], 0.1, &mut a, &mut b);
        let mut g = DMatrix::zeros(2, 2);
        model.noise_gain(&[0.05, 0.0], &mut g);
        let predicted = &a * &s0 * a.transpose() + &g * g.transpose() * 0.1;
        let mut h = DMatrix::zeros(sensor.dim_z(), 2);
        let mut std = vec![0.0; sensor.dim_z()];
        sensor.jacobian(&[0.05, 0.0], &mut h);
        sensor.noise_std(&[0.05, 0.0], &mut std);
        let var: Vec<f64> = std.iter().map(|s| s * s).collect();
        let want = covariance_update(&predicted, &h, &var).unwrap();
        assert!((&f.sigma - &want).norm() <= 1e-12, "{} {}", f.sigma, want);
        assert!(f.sigma.trace() < 0.5 * predicted.trace());
    }

    #[test]
    fn the_isotropic_mass_and_the_variance_for_a_probability_are_inverse() {
        for p in [0.5, 0.8, 0.95, 0.99] {
            let v = variance_for(p, 0.1);
            assert!((isotropic_mass(v, 0.1) - p).abs() < 1e-12, "{p}");
        }
        // σ² = 0.005 per axis: P(r < 0.1) = 1 − e^{−1}.
        assert!((isotropic_mass(0.01, 0.1) - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
        assert_eq!(isotropic_mass(0.0, 0.1), 1.0);
    }

    #[test]
    fn the_goal_mass_is_the_isotropic_one_for_a_round_gaussian_and_matches_sampling() {
        assert!((goal_mass(0.005, 0.0, 0.005, 0.1) - isotropic_mass(0.01, 0.1)).abs() < 1e-12);
        assert_eq!(goal_mass(0.0, 0.0, 0.0, 0.1), 1.0);
        assert_eq!(goal_mass(f64::NAN, 0.0, 0.0, 0.1), 0.0);
        // An elongated, turned Gaussian against 200 000 portable samples.
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let (l1, l2, th) = (0.02f64, 0.001f64, 0.6f64);
        let (sn, cs) = th.sin_cos();
        let (a, b, c) = (
            l1 * cs * cs + l2 * sn * sn,
            (l1 - l2) * sn * cs,
            l1 * sn * sn + l2 * cs * cs,
        );
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 200_000;
        let inside = (0..n)
            .filter(|_| {
                let (u, v): (f64, f64) = (
                    StandardNormal.sample(&mut rng),
                    StandardNormal.sample(&mut rng),
                );
                let (x, y) = (l1.sqrt() * u, l2.sqrt() * v);
                let (px, py) = (cs * x - sn * y, sn * x + cs * y);
                px.hypot(py) < 0.1
            })
            .count();
        let sampled = inside as f64 / n as f64;
        let m = goal_mass(a, b, c, 0.1);
        // Binomial standard error ≈ 0.0011.
        assert!((m - sampled).abs() < 0.005, "{m} vs {sampled}");
    }

    #[test]
    fn the_step_variance_is_the_trace_of_g_gt_dt() {
        let m = robot(0.02);
        assert!((step_variance(&m, &[0.0, 0.0], 0.1) - 2.0 * 0.0004 * 0.1).abs() < 1e-15);
    }

    #[test]
    fn the_forecast_parked_at_a_point_is_the_information_form_kalman_recursion() {
        // Parked at (1, 0.5) with two landmarks: H and R are constant there, so the
        // covariance follows Σ ← ((Σ + Q)⁻¹ + Hᵀ R⁻¹ H)⁻¹, computed here independently.
        let (model, sensor) = (robot(0.05), sensor(&[[0.0, 2.5], [3.0, -1.0]]));
        let s0 = DMatrix::identity(2, 2) * 0.09;
        let p = [1.0, 0.5];
        let mut f = Forecast::new(&model, &sensor, 0.1, &[0.0, 0.0], p, s0.clone());
        f.park(p, 25);
        let mut h = DMatrix::zeros(4, 2);
        sensor.jacobian(&p, &mut h);
        let mut std = vec![0.0; 4];
        sensor.noise_std(&p, &mut std);
        let r_inv = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            4,
            std.iter().map(|s| 1.0 / (s * s)),
        ));
        let q = DMatrix::identity(2, 2) * (0.05 * 0.05 * 0.1);
        let info = h.transpose() * r_inv * &h;
        let mut s = s0.clone();
        for _ in 0..25 {
            s = ((&s + &q).try_inverse().unwrap() + &info)
                .try_inverse()
                .unwrap();
        }
        let err = (&f.sigma - &s).abs().max();
        assert!(
            err < 1e-12 * s.abs().max().max(1e-6),
            "{err}: {} vs {s}",
            f.sigma
        );
        // Moving along a path takes one step per v·dt: 2.5 m at 0.1 m per step.
        let mut g = Forecast::new(&model, &sensor, 0.1, &[0.0, 0.0], p, s0.clone());
        assert_eq!(g.along(&[[0.0, 0.0], [1.5, 0.0], [1.5, 1.0]]), 25);
        // By arc length the corner is not stopped at: 0.3 m at 0.1 m per step is 3 steps
        // (along stops at the corner: 2 + 2), ending where the way ends; for two points the
        // two are the same forecast.
        let corner = [[0.0, 0.0], [0.15, 0.0], [0.15, 0.15]];
        let mut a = Forecast::new(&model, &sensor, 0.1, &[0.0, 0.0], p, s0.clone());
        assert_eq!(a.along(&corner), 4);
        let mut b = Forecast::new(&model, &sensor, 0.1, &[0.0, 0.0], p, s0.clone());
        assert_eq!(b.along_path(&corner), 3);
        assert_eq!(b.x, vec![0.15, 0.15]);
        let line = [[0.0, 0.0], [0.73, 0.2]];
        let mut c = Forecast::new(&model, &sensor, 0.1, &[0.0, 0.0], p, s0.clone());
        let mut d = Forecast::new(&model, &sensor, 0.1, &[0.0, 0.0], p, s0.clone());
        assert_eq!(c.along(&line), d.along_path(&line));
        assert_eq!(c.sigma, d.sigma);
    }

    #[test]
    fn on_the_mecanum_base_the_headings_spread_becomes_sideways_spread_on_the_way() {
        // No readings, no process noise: a heading spread σ_θ² = 0.01 rad² and a straight
        // metre along x at heading 0. Each step's A = I + e_y Δx e_θᵀ, so their product is
        // I + e_y (Σ Δx) e_θᵀ: Σ_yy = 1² σ_θ², Σ_yθ = σ_θ², the rest unchanged.
        let model = crate::model::Mecanum {
            geometry: crate::model::MecanumGeometry::YOUBOT,
            process_noise: [0.0; 3],
            omega_max: 10.0,
        };
        let none = sensor(&[]);
        let s0 = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1e-4, 1e-4, 0.01]));
        let mut f = Forecast::new(&model, &none, 0.1, &[0.0, 0.0, 0.0], [0.0, 0.0], s0.clone());
        let n = f.along(&[[0.0, 0.0], [1.0, 0.0]]);
        assert!(n > 1, "{n}");
        let mut want = s0;
        want[(1, 1)] += 0.01;
        want[(1, 2)] = 0.01;
        want[(2, 1)] = 0.01;
        let err = (&f.sigma - &want).abs().max();
        assert!(err < 1e-12, "{err}: {}", f.sigma);
        // Standing still moves nothing: the point robot's and a parked base's A is I.
        let before = f.sigma.clone();
        f.park([1.0, 0.0], 5);
        assert_eq!(f.sigma, before);
        // A template shorter than the state (a planar goal) fills the heading with 0.
        let g = Forecast::new(
            &model,
            &none,
            0.1,
            &[2.0, 3.0],
            [2.0, 3.0],
            DMatrix::zeros(3, 3),
        );
        assert_eq!(g.x, vec![2.0, 3.0, 0.0]);
    }

    #[test]
    fn the_certainty_bound_tells_a_reachable_goal_from_one_the_noise_forbids() {
        let zero = DMatrix::zeros(2, 2);
        let sources = [([0.0, 2.5], zero.clone(), 0), ([3.0, 3.0], zero, 0)];
        let bound = |noise: f64| {
            certainty_bound(
                &robot(noise),
                &sensor(&[[0.0, 2.5]]),
                0.1,
                &[0.0, 0.0],
                0.1,
                &sources,
                300,
            )
        };
        // Quiet motion: a belief localised at the landmark is still narrow at the goal.
        assert!(bound(0.005) > 0.99, "{}", bound(0.005));
        // σ_w = 0.3 m/√s: 22 steps back alone spread it to tr Σ ≈ 0.4 m²; parked, the
        // readings 2.5 m away hold it near 0.02 m² — a goal of 0.1 m at 0.95 is out of reach.
        assert!(bound(0.3) < 0.5, "{}", bound(0.3));
        // The bound is monotone in the noise.
        assert!(bound(0.05) <= bound(0.01) && bound(0.01) <= bound(0.005));
    }

    #[test]
    fn a_landmark_too_far_to_visit_in_time_does_not_count_for_the_bound() {
        let zero = DMatrix::zeros(2, 2);
        // The way from the landmark to the goal: 2.5 m at 0.1 m per step, 25 steps.
        let bound = |before: usize| {
            certainty_bound(
                &robot(0.005),
                &sensor(&[[0.0, 2.5]]),
                0.1,
                &[0.0, 0.0],
                0.1,
                &[([0.0, 2.5], zero.clone(), before)],
                300,
            )
        };
        assert!(bound(0) > 0.99, "{}", bound(0));
        // Reached at step 275, back at the goal at step 300: it still counts.
        assert!(bound(275) > 0.99, "{}", bound(275));
        // Reached at step 276: the way back does not fit in the 300 steps.
        assert_eq!(bound(276), 0.0);
    }
}
