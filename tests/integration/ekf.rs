//! The extended Kalman filter of the `gaussian` baseline (`slap::belief::GaussianBelief`):
//! exactly a Kalman filter on a linear-Gaussian system, and in agreement with a large
//! particle filter on the shipped nonlinear models (range-bearing readings of a point robot
//! and of the mecanum base, whose bearing depends on the heading) while the belief is
//! unimodal and tight enough for the linearisation to hold.

use nalgebra::{DMatrix, Matrix2, Vector2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use slap::belief::{
    Component, ComponentKind, FilterSettings, GaussianBelief, InitialBelief, ParticleFilter,
};
use slap::model::{
    Holonomic2d, InfoAggregation, Landmark, Mecanum, MecanumGeometry, MotionModel, NoiseGrowth,
    RangeBearing, Saturation, Sensor,
};
use slap::sim::{sense, true_step};

/// Linear model `x' = x + u dt + G w √dt` with a constant, correlated `G`.
struct Linear {
    g: Matrix2<f64>,
}

impl MotionModel for Linear {
    fn name(&self) -> &str {
        "linear"
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn control_dim(&self) -> usize {
        2
    }
    fn noise_dim(&self) -> usize {
        2
    }
    fn step(&self, x: &[f64], u: &[f64], dt: f64, next: &mut [f64]) {
        next[0] = x[0] + u[0] * dt;
        next[1] = x[1] + u[1] * dt;
    }
    fn jacobians(&self, _: &[f64], _: &[f64], dt: f64, a: &mut DMatrix<f64>, b: &mut DMatrix<f64>) {
        a.fill_with_identity();
        b.fill_with_identity();
        *b *= dt;
    }
    fn noise_gain(&self, _: &[f64], g: &mut DMatrix<f64>) {
        g.copy_from(&self.g);
    }
    fn saturation(&self) -> Saturation {
        Saturation::Ball { radius: 10.0 }
    }
    fn max_planar_speed(&self) -> Option<f64> {
        Some(10.0)
    }
}

/// Linear sensor `z = M x + v`, `v ~ N(0, diag σ²)`.
struct LinearSensor {
    m: Matrix2<f64>,
    sigma: [f64; 2],
}

impl Sensor for LinearSensor {
    fn dim_z(&self) -> usize {
        2
    }
    fn observe(&self, x: &[f64], z: &mut [f64]) {
        let v = self.m * Vector2::new(x[0], x[1]);
        z.copy_from_slice(v.as_slice());
    }
    fn jacobian(&self, _: &[f64], h: &mut DMatrix<f64>) {
        h.copy_from(&self.m);
    }
    fn noise_std(&self, _: &[f64], std: &mut [f64]) {
        std.copy_from_slice(&self.sigma);
    }
    fn info_cost(&self, _: &[f64], _: &DMatrix<f64>, _: Option<&mut [f64]>) -> f64 {
        0.0
    }
}

/// Particles of the reference filter, and the agreement demanded of the EKF (see below).
const N_PF: usize = 20_000;
const MEAN_TOL: f64 = 0.35;
const VAR_TOL: f64 = 0.15;

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

fn gaussian_prior(mean: Vec<f64>, std: Vec<f64>) -> InitialBelief {
    InitialBelief {
        components: vec![Component {
            weight: 1.0,
            kind: ComponentKind::Gaussian { mean, std },
        }],
    }
}

#[test]
fn is_the_kalman_filter_on_a_linear_gaussian_system() {
    // The Kalman filter written out in its textbook form (P = (I − KH)P⁻, explicit inverse);
    // the EKF uses the Joseph form and a Cholesky solve, so they agree to rounding: 1e-12
    // relative over 30 steps, one reading hidden every third step.
    let g = Matrix2::new(0.3, 0.0, 0.2, 0.1);
    let model = Linear { g };
    let hm = Matrix2::new(1.0, 0.5, -0.3, 2.0);
    let sigma = [0.2, 0.1];
    let sensor = LinearSensor { m: hm, sigma };
    let (dt, u): (f64, [f64; 2]) = (0.1, [1.0, 0.5]);
    let mut ekf =
        GaussianBelief::moment_match(&gaussian_prior(vec![0.1, -0.2], vec![0.5, 0.3])).unwrap();
    let mut m = Vector2::new(0.1, -0.2);
    let mut p = Matrix2::new(0.25, 0.0, 0.0, 0.09);
    let mut x = Vector2::new(0.3, -0.2);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for step in 0..30 {
        x += Vector2::new(u[0], u[1]) * dt
            + g * Vector2::new(normal(&mut rng), normal(&mut rng)) * dt.sqrt();
        let z = hm * x + Vector2::new(sigma[0] * normal(&mut rng), sigma[1] * normal(&mut rng));
        let mask = [true, step % 3 != 2];
        // Kalman filter.
        m += Vector2::new(u[0], u[1]) * dt;
        p += g * g.transpose() * dt;
        if mask[1] {
            let r = Matrix2::new(sigma[0].powi(2), 0.0, 0.0, sigma[1].powi(2));
            let k = p * hm.transpose() * (hm * p * hm.transpose() + r).try_inverse().unwrap();
            m += k * (z - hm * m);
            p = (Matrix2::identity() - k * hm) * p;
        } else {
            // Only the first row of H.
            let h = hm.row(0);
            let s = (h * p * h.transpose())[(0, 0)] + sigma[0].powi(2);
            let k = p * h.transpose() / s;
            m += k * (z[0] - (h * m)[(0, 0)]);
            p -= k * h * p;
        }
        ekf.predict(&model, &u, dt).unwrap();
        let report = ekf.update(&model, &sensor, z.as_slice(), &mask).unwrap();
        assert_eq!(report.visible, if mask[1] { 2 } else { 1 });
        for d in 0..2 {
            assert!(
                (ekf.mean[d] - m[d]).abs() <= 1e-12 * (1.0 + m[d].abs()),
                "step {step} mean[{d}] {} vs {}",
                ekf.mean[d],
                m[d]
            );
            for e in 0..2 {
                assert!(
                    (ekf.cov[(d, e)] - p[(d, e)]).abs() <= 1e-12 * p[(d, d)].max(p[(e, e)]),
                    "step {step} P[{d}{e}] {} vs {}",
                    ekf.cov[(d, e)],
                    p[(d, e)]
                );
            }
        }
    }
}

/// Runs the EKF and a particle filter of `n` particles side by side on the true system, the
/// same readings for both, and checks after every update that the EKF mean lies within
/// `mean_tol` posterior standard deviations of the particle mean, and each EKF variance within
/// the relative `var_tol` of the particle variance. Returns the largest deviations seen
/// `(mean in std, relative variance)`.
#[allow(clippy::too_many_arguments)]
fn agree_with_particle_filter(
    model: &dyn MotionModel,
    sensor: &RangeBearing,
    prior: &InitialBelief,
    x0: &[f64],
    u: &[f64],
    dt: f64,
    steps: usize,
    n: usize,
    mean_tol: f64,
    var_tol: f64,
) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let mut truth = ChaCha8Rng::seed_from_u64(32);
    let mut particles = prior.sample(n, &mut rng).unwrap();
    let filter = ParticleFilter::new(FilterSettings::default()).unwrap();
    let mut ekf = GaussianBelief::moment_match(prior).unwrap();
    let mut x = x0.to_vec();
    let mut worst_mean: f64 = 0.0;
    let mut worst_var: f64 = 0.0;
    for step in 0..steps {
        x = true_step(model, &x, u, dt, &mut truth);
        let (z, mask) = sense(sensor, &x, &mut truth);
        filter
            .update(&mut particles, model, sensor, u, dt, &z, &mask, &mut rng)
            .unwrap();
        ekf.predict(model, u, dt).unwrap();
        ekf.update(model, sensor, &z, &mask).unwrap();
        let (pm, pc) = (particles.mean(model), particles.covariance(model));
        let mut d = vec![0.0; model.state_dim()];
        model.difference(&ekf.mean, &pm, &mut d);
        for k in 0..model.state_dim() {
            let dev = d[k].abs() / pc[(k, k)].sqrt();
            let rel = (ekf.cov[(k, k)] - pc[(k, k)]).abs() / pc[(k, k)];
            assert!(
                dev < mean_tol,
                "step {step} component {k}: EKF mean {} vs particles {} ({dev:.3} std)",
                ekf.mean[k],
                pm[k]
            );
            assert!(
                rel < var_tol,
                "step {step} component {k}: EKF variance {} vs particles {} ({rel:.3})",
                ekf.cov[(k, k)],
                pc[(k, k)]
            );
            worst_mean = worst_mean.max(dev);
            worst_var = worst_var.max(rel);
        }
    }
    (worst_mean, worst_var)
}

fn two_landmarks(heading_index: Option<usize>) -> RangeBearing {
    RangeBearing {
        landmarks: vec![
            Landmark {
                position: [2.6, 0.2],
            },
            Landmark {
                position: [1.8, -0.8],
            },
        ],
        range: NoiseGrowth {
            sigma0: 0.05,
            kappa: 0.01,
        },
        bearing: NoiseGrowth {
            sigma0: 0.05,
            kappa: 0.01,
        },
        max_range: None,
        heading_index,
        aggregation: InfoAggregation::Sum,
    }
}

#[test]
fn agrees_with_a_particle_filter_on_range_bearing_readings() {
    // Tolerances (N_PF, MEAN_TOL, VAR_TOL): means within 0.35 posterior std, variances within
    // 15%. Measured: worst 0.235 std and 5.7% here, 0.225 std and 4.6% on the mecanum base;
    // with 80 000 particles 0.219 std and 6.0% — the mean difference is the EKF's own
    // approximation (linearisation, noise evaluated at the mean), not Monte Carlo error.
    // Halving the process noise Q in the EKF breaks the variance bound here (16.6%).
    let model = Holonomic2d {
        process_noise: [0.05, 0.05],
        u_max: 1.0,
    };
    let prior = gaussian_prior(vec![0.0, 0.0], vec![0.1, 0.1]);
    let (m, v) = agree_with_particle_filter(
        &model,
        &two_landmarks(None),
        &prior,
        &[0.05, -0.05],
        &[0.5, 0.3],
        0.1,
        15,
        N_PF,
        MEAN_TOL,
        VAR_TOL,
    );
    eprintln!("point robot: worst mean deviation {m:.3} std, worst variance {v:.3}");
}

#[test]
fn agrees_with_a_particle_filter_on_the_mecanum_base_with_heading() {
    let model = Mecanum {
        geometry: MecanumGeometry::YOUBOT,
        process_noise: [0.02, 0.02, 0.02],
        omega_max: 12.0,
    };
    let prior = gaussian_prior(vec![0.0, 0.0, 0.0], vec![0.08, 0.08, 0.05]);
    // Forward and turning: wheel speeds (FL, FR, RL, RR) = 6 + (−1, 1, −1, 1).
    let (m, v) = agree_with_particle_filter(
        &model,
        &two_landmarks(Some(2)),
        &prior,
        &[0.03, -0.02, 0.02],
        &[5.0, 7.0, 5.0, 7.0],
        0.1,
        15,
        N_PF,
        MEAN_TOL,
        VAR_TOL,
    );
    eprintln!("mecanum: worst mean deviation {m:.3} std, worst variance {v:.3}");
}

#[test]
fn a_bimodal_prior_is_moment_matched_and_pulled_toward_the_truth() {
    // convex.toml's prior: two modes 0.68 m apart. The EKF starts between them with a wide
    // covariance; readings from the true (first) mode pull the mean onto it.
    let model = Holonomic2d {
        process_noise: [0.02, 0.02],
        u_max: 1.0,
    };
    let mode = |m: Vec<f64>| Component {
        weight: 0.5,
        kind: ComponentKind::Gaussian {
            mean: m,
            std: vec![0.12, 0.12],
        },
    };
    let prior = InitialBelief {
        components: vec![mode(vec![0.0, 0.0]), mode(vec![0.55, -0.4])],
    };
    let mut ekf = GaussianBelief::moment_match(&prior).unwrap();
    assert!((ekf.mean[0] - 0.275).abs() < 1e-15 && (ekf.mean[1] + 0.2).abs() < 1e-15);
    assert!((ekf.cov[(0, 0)] - (0.0144 + 0.275f64.powi(2))).abs() < 1e-15);
    assert!((ekf.cov[(0, 1)] + 0.275 * 0.2).abs() < 1e-15);
    let sensor = two_landmarks(None);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut x = vec![0.0, 0.0];
    for _ in 0..30 {
        x = true_step(&model, &x, &[0.0, 0.0], 0.1, &mut rng);
        let (z, mask) = sense(&sensor, &x, &mut rng);
        ekf.predict(&model, &[0.0, 0.0], 0.1).unwrap();
        ekf.update(&model, &sensor, &z, &mask).unwrap();
    }
    let err = (ekf.mean[0] - x[0]).hypot(ekf.mean[1] - x[1]);
    assert!(err < 0.1, "EKF error {err} m after 30 readings");
    assert!(ekf.position_variance() < 0.01);
}
