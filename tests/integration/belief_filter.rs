//! End-to-end tests of the particle filter `τ` (SPEC §2): agreement with a Kalman filter on a
//! linear-Gaussian system, bimodal beliefs with a range-bearing landmark, depletion,
//! reproducibility.

use nalgebra::{DMatrix, Matrix2, Vector2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use slap::belief::{
    estimate, predict, Component, ComponentKind, Estimator, FilterSettings, InitialBelief,
    ParticleFilter, Particles,
};
use slap::model::{
    Holonomic2d, InfoAggregation, Landmark, MotionModel, NoiseGrowth, RangeBearing, Saturation,
    Sensor,
};

/// Linear model `x' = x + u dt + G w √dt` with a constant, correlated `G`.
struct Linear {
    g: [[f64; 2]; 2],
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
        for r in 0..2 {
            for c in 0..2 {
                g[(r, c)] = self.g[r][c];
            }
        }
    }
    fn saturation(&self) -> Saturation {
        Saturation::Ball { radius: 10.0 }
    }
    fn max_planar_speed(&self) -> Option<f64> {
        Some(10.0)
    }
}

/// Linear sensor `z = x + v`, `v ~ N(0, σ² I)`.
struct Direct {
    sigma: f64,
}

impl Sensor for Direct {
    fn dim_z(&self) -> usize {
        2
    }
    fn observe(&self, x: &[f64], z: &mut [f64]) {
        z.copy_from_slice(&x[..2]);
    }
    fn jacobian(&self, _: &[f64], h: &mut DMatrix<f64>) {
        h.fill_with_identity();
    }
    fn noise_std(&self, _: &[f64], std: &mut [f64]) {
        std.fill(self.sigma);
    }
    fn info_cost(&self, _: &[f64], _: &DMatrix<f64>, _: Option<&mut [f64]>) -> f64 {
        0.0
    }
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

fn gaussian(weight: f64, mean: Vec<f64>, std: Vec<f64>) -> Component {
    Component {
        weight,
        kind: ComponentKind::Gaussian { mean, std },
    }
}

#[test]
fn matches_kalman_filter_on_linear_gaussian_system() {
    // Tolerances, derived from N. After an update with effective sample size N_eff
    // (ESS after reweighting) the weighted mean of the cloud carries Monte Carlo error of
    // covariance ≈ P/N_eff. The error already in the predicted cloud (earlier steps, plus
    // resampling, ≲ P⁻/N) is carried through the update by (I − K), as the Kalman mean is:
    //     V_t = (I − K)(V_{t−1} + P⁻_t/N)(I − K)ᵀ + P_t/N_eff,t.
    // The mean must agree within 4·√V_dd per component. The sample variance has relative
    // standard error √(2/N_eff) and the sample covariance standard error
    // √((P_00 P_11 + P_01²)/N_eff); both are inflated by carried error by the same factor
    // as the mean, ι = max_d √(V_dd·N_eff/P_dd) (1–2.6 here), and must agree within 4ι
    // standard errors. Checked at every one of the 20 steps (over 40 seeds the worst seen
    // was 3.6 of these standard errors).
    let model = Linear {
        g: [[0.3, 0.0], [0.2, 0.1]],
    };
    let sensor = Direct { sigma: 0.2 };
    let (dt, u) = (0.1, [1.0, 0.5]);
    let n = 5000;
    let prior = InitialBelief {
        components: vec![gaussian(1.0, vec![0.0, 0.0], vec![0.5, 0.3])],
    };
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let mut truth_rng = ChaCha8Rng::seed_from_u64(77);
    let mut particles = prior.sample(n, &mut rng).unwrap();
    let filter = ParticleFilter::new(FilterSettings::default()).unwrap();

    let g = Matrix2::new(0.3, 0.0, 0.2, 0.1);
    let q = g * g.transpose() * dt;
    let r = Matrix2::identity() * 0.04;
    let mut m = Vector2::new(0.0, 0.0);
    let mut p = Matrix2::new(0.25, 0.0, 0.0, 0.09);
    let mut x = Vector2::new(0.3, -0.2);
    let mut resamples = 0;
    let mut v = Matrix2::zeros();
    for step in 0..20 {
        let w = Vector2::new(normal(&mut truth_rng), normal(&mut truth_rng));
        x += Vector2::new(u[0], u[1]) * dt + g * w * dt.sqrt();
        let z = x + Vector2::new(normal(&mut truth_rng), normal(&mut truth_rng)) * 0.2;
        // Kalman filter.
        m += Vector2::new(u[0], u[1]) * dt;
        p += q;
        let k = p * (p + r).try_inverse().unwrap();
        m += k * (z - m);
        let p_pred = p;
        p = (Matrix2::identity() - k) * p;
        // Particle filter.
        let report = filter
            .update(
                &mut particles,
                &model,
                &sensor,
                &u,
                dt,
                z.as_slice(),
                &[true; 2],
                &mut rng,
            )
            .unwrap();
        assert!(!report.depleted && report.log_evidence.is_finite());
        resamples += usize::from(report.resampled);
        let neff = report.ess_before_resample;
        let ik = Matrix2::identity() - k;
        v = ik * (v + p_pred / n as f64) * ik.transpose() + p / neff;
        let inflation = (0..2)
            .map(|d| (v[(d, d)] * neff / p[(d, d)]).sqrt())
            .fold(1.0, f64::max);
        let mean = particles.mean(&model);
        let cov = particles.covariance(&model);
        for d in 0..2 {
            let tol = 4.0 * v[(d, d)].sqrt();
            assert!(
                (mean[d] - m[d]).abs() < tol,
                "step {step} mean[{d}] {} vs {} (tol {tol})",
                mean[d],
                m[d]
            );
            let tol = 4.0 * inflation * p[(d, d)] * (2.0 / neff).sqrt();
            assert!(
                (cov[(d, d)] - p[(d, d)]).abs() < tol,
                "step {step} P[{d}{d}] {} vs {}",
                cov[(d, d)],
                p[(d, d)]
            );
        }
        let tol = 4.0 * inflation * ((p[(0, 0)] * p[(1, 1)] + p[(0, 1)].powi(2)) / neff).sqrt();
        assert!(
            (cov[(0, 1)] - p[(0, 1)]).abs() < tol,
            "step {step} P01 {} vs {}",
            cov[(0, 1)],
            p[(0, 1)]
        );
    }
    // Informative readings every step: the ESS halves often, so resampling must have run.
    assert!(resamples >= 5, "{resamples}");
}

fn point_robot() -> Holonomic2d {
    Holonomic2d {
        process_noise: [0.02, 0.02],
        u_max: 1.0,
    }
}

/// One landmark on the symmetry axis of the two modes: range cannot tell them apart,
/// bearing can.
fn landmark_sensor(range_std: f64, bearing_std: f64) -> RangeBearing {
    RangeBearing {
        landmarks: vec![Landmark {
            position: [0.0, 5.0],
        }],
        range: NoiseGrowth {
            sigma0: range_std,
            kappa: 0.0,
        },
        bearing: NoiseGrowth {
            sigma0: bearing_std,
            kappa: 0.0,
        },
        max_range: None,
        heading_index: None,
        aggregation: InfoAggregation::Sum,
    }
}

fn bimodal_prior() -> InitialBelief {
    InitialBelief {
        components: vec![
            gaussian(0.5, vec![-2.0, 0.0], vec![0.3, 0.3]),
            gaussian(0.5, vec![2.0, 0.0], vec![0.3, 0.3]),
        ],
    }
}

/// Runs the filter from the bimodal prior with the true robot in the right mode; returns
/// the particles and the true state.
fn run_bimodal(sensor: &RangeBearing, steps: usize, seed: u64) -> (Particles, [f64; 2]) {
    let model = point_robot();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut particles = bimodal_prior().sample(4000, &mut rng).unwrap();
    let filter = ParticleFilter::default();
    let (u, dt) = ([0.0, 0.2], 0.1);
    let mut x = [2.1, -0.1];
    let mut z = [0.0; 2];
    let mut std = [0.0; 2];
    for _ in 0..steps {
        x[1] += u[1] * dt;
        sensor.observe(&x, &mut z);
        sensor.noise_std(&x, &mut std);
        for (zi, s) in z.iter_mut().zip(std) {
            *zi += s * normal(&mut rng);
        }
        z[1] = slap::model::wrap_angle(z[1]);
        let report = filter
            .update(
                &mut particles,
                &model,
                sensor,
                &u,
                dt,
                &z,
                &[true; 2],
                &mut rng,
            )
            .unwrap();
        assert!(!report.depleted);
    }
    (particles, x)
}

fn right_mode_mass(p: &Particles) -> f64 {
    (0..p.len())
        .filter(|&i| p.state(i)[0] > 0.0)
        .map(|i| p.weights()[i])
        .sum()
}

#[test]
fn bimodal_belief_survives_uninformative_observations() {
    // σ = 5 (m and rad): the bearing difference of the two modes (0.76 rad) moves the log
    // mass ratio by ≈ 0.01 per step.
    let (p, _) = run_bimodal(&landmark_sensor(5.0, 5.0), 15, 1);
    let mass = right_mode_mass(&p);
    assert!((0.3..0.7).contains(&mass), "right-mode mass {mass}");
    let model = point_robot();
    let map = estimate(&p, &model, Estimator::Map);
    let mean = estimate(&p, &model, Estimator::Mean);
    assert!(map[0].abs() > 1.0, "MAP {map:?} must sit in a mode");
    assert!(mean[0].abs() < 1.0, "mean {mean:?} lies between the modes");
}

#[test]
fn bimodal_belief_collapses_when_bearing_resolves_it() {
    // Bearing σ = 0.2 rad: each reading separates the modes by ≈ 3.8 σ.
    let (p, x) = run_bimodal(&landmark_sensor(0.5, 0.2), 8, 2);
    let mass = right_mode_mass(&p);
    assert!(mass > 0.999, "right-mode mass {mass}");
    let map = estimate(&p, &point_robot(), Estimator::Map);
    assert!(
        (map[0] - x[0]).hypot(map[1] - x[1]) < 0.5,
        "MAP {map:?} vs truth {x:?}"
    );
}

#[test]
fn depleted_update_keeps_predicted_particles_and_goes_on() {
    let model = point_robot();
    let sensor = landmark_sensor(0.05, 0.02);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut particles = bimodal_prior().sample(500, &mut rng).unwrap();
    let mut expected = particles.clone();
    let mut expected_rng = rng.clone();
    predict(&mut expected, &model, &[0.0, 0.2], 0.1, &mut expected_rng).unwrap();
    let filter = ParticleFilter::default();
    // A reading 1000 m away: every particle is thousands of σ off.
    let r = filter
        .update(
            &mut particles,
            &model,
            &sensor,
            &[0.0, 0.2],
            0.1,
            &[1000.0, 0.0],
            &[true; 2],
            &mut rng,
        )
        .unwrap();
    assert!(r.depleted && !r.resampled && !r.log_evidence.is_nan());
    assert_eq!(particles, expected);
    assert!(particles.weights().iter().all(|w| w.is_finite()));
    // The next, sensible reading is used normally.
    let mut z = [0.0; 2];
    sensor.observe(&[2.0, 0.02], &mut z);
    let r = filter
        .update(
            &mut particles,
            &model,
            &sensor,
            &[0.0, 0.2],
            0.1,
            &z,
            &[true; 2],
            &mut rng,
        )
        .unwrap();
    assert!(!r.depleted && r.log_evidence.is_finite());
    assert!(right_mode_mass(&particles) > 0.99);
}

#[test]
fn update_rejects_bad_inputs_before_touching_particles() {
    let model = point_robot();
    let sensor = landmark_sensor(0.5, 0.2);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut particles = bimodal_prior().sample(10, &mut rng).unwrap();
    let before = particles.clone();
    let filter = ParticleFilter::default();
    let u = [0.0, 0.2];
    assert!(filter
        .update(
            &mut particles,
            &model,
            &sensor,
            &u,
            0.1,
            &[1.0],
            &[true],
            &mut rng
        )
        .is_err());
    assert!(filter
        .update(
            &mut particles,
            &model,
            &sensor,
            &u,
            0.1,
            &[1.0, f64::NAN],
            &[true; 2],
            &mut rng
        )
        .is_err());
    assert!(filter
        .update(
            &mut particles,
            &model,
            &sensor,
            &[0.0],
            0.1,
            &[1.0, 0.0],
            &[true; 2],
            &mut rng
        )
        .is_err());
    assert_eq!(particles, before);
}

#[test]
fn same_seed_gives_bit_identical_particles() {
    let sensor = landmark_sensor(0.5, 0.2);
    let (a, _) = run_bimodal(&sensor, 12, 42);
    let (b, _) = run_bimodal(&sensor, 12, 42);
    let (c, _) = run_bimodal(&sensor, 12, 43);
    let bits = |p: &Particles| -> Vec<u64> {
        p.states()
            .iter()
            .chain(p.weights())
            .map(|v| v.to_bits())
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
}

/// The share of 100 trials whose normalised estimation error squared
/// `(x − x̄)ᵀ Σ⁻¹ (x − x̄)` exceeds 13.8 (the 0.999 quantile of χ²₂) after 40 readings of a
/// robot that stands still 1 m from two landmarks: 300 particles from a prior of σ 0.28 m,
/// a bearing of σ₀ 0.005 rad and process noise 0.005 (1.6 mm per step), the
/// `static-s1-001` set-up of `docs/robustness.md`.
fn overconfident_share(settings: FilterSettings) -> f64 {
    let model = Holonomic2d {
        process_noise: [0.005, 0.005],
        u_max: 0.8,
    };
    let sensor = RangeBearing {
        landmarks: vec![
            Landmark {
                position: [3.63, -0.11],
            },
            Landmark {
                position: [3.59, 0.76],
            },
        ],
        range: NoiseGrowth {
            sigma0: 0.05,
            kappa: 0.03,
        },
        bearing: NoiseGrowth {
            sigma0: 0.005,
            kappa: 0.05,
        },
        max_range: None,
        heading_index: None,
        aggregation: InfoAggregation::Sum,
    };
    let filter = ParticleFilter::new(settings).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut normal = || -> f64 { StandardNormal.sample(&mut rng) };
    let (trials, n) = (100, 300);
    let mut over = 0;
    let mut rng_filter = ChaCha8Rng::seed_from_u64(8);
    for _ in 0..trials {
        let mean = [2.6, 0.3];
        let mut truth = vec![mean[0] + 0.28 * normal(), mean[1] + 0.28 * normal()];
        let states: Vec<f64> = (0..2 * n).map(|k| mean[k % 2] + 0.28 * normal()).collect();
        let mut p = Particles::uniform_weights(2, states).unwrap();
        for _ in 0..40 {
            for v in truth.iter_mut() {
                *v += 0.005 * 0.1f64.sqrt() * normal();
            }
            let (mut z, mut mask) = (vec![0.0; 4], vec![true; 4]);
            sensor.simulate(&truth, &mut rng_filter, &mut z, &mut mask);
            filter
                .update(
                    &mut p,
                    &model,
                    &sensor,
                    &[0.0, 0.0],
                    0.1,
                    &z,
                    &mask,
                    &mut rng_filter,
                )
                .unwrap();
        }
        let (m, c) = (p.mean(&model), p.covariance(&model));
        let d = Vector2::new(truth[0] - m[0], truth[1] - m[1]);
        let cov = Matrix2::new(c[(0, 0)], c[(0, 1)], c[(1, 0)], c[(1, 1)]);
        let nees = cov
            .try_inverse()
            .map_or(f64::INFINITY, |inv| (d.transpose() * inv * d)[0]);
        if nees > 13.8 {
            over += 1;
        }
    }
    over as f64 / trials as f64
}

/// With a sensor much sharper than the prior's particle spacing and little process noise the
/// bootstrap filter collapses onto the particles nearest the first readings and stays
/// confidently wrong; the regularised filter (`regularization = 1`, a kernel after every
/// resampling) stays consistent. Measured: 25 % of trials beyond the 0.999 quantile without
/// it, 1 % with it (200 trials, `docs/belief.md`).
#[test]
fn the_regularised_filter_stays_consistent_where_the_bootstrap_filter_collapses() {
    let bootstrap = overconfident_share(FilterSettings::default());
    let regularised = overconfident_share(FilterSettings {
        regularization: 1.0,
        ..FilterSettings::default()
    });
    eprintln!("beyond the 0.999 quantile: bootstrap {bootstrap}, regularised {regularised}");
    assert!(bootstrap >= 0.12, "bootstrap: {bootstrap}");
    assert!(regularised <= 0.04, "regularised: {regularised}");
}
