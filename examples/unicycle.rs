//! A user-defined motion model — a unicycle — planned and filtered with the library alone.
//!
//! `x = (p_x, p_y, θ)`, `u = (v, ω)`: `f(x, u) = x + (v cos θ, v sin θ, ω)·dt`. Implementing
//! [`MotionModel`] (sizes, `f`, exact Jacobians, noise gain, saturation) is all it takes; the
//! Jacobians are checked against finite differences with `slap::model::check`, then the
//! robot runs a short closed loop: plan → apply the first control → observe → filter.
//!
//! Run: `cargo run --release --example unicycle`

use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use slap::belief::{estimate, Component, ComponentKind, Estimator, InitialBelief, ParticleFilter};
use slap::model::check::check_motion_jacobians;
use slap::model::{InfoAggregation, Landmark, MotionModel, NoiseGrowth, RangeBearing, Saturation};
use slap::planner::{BodyBall, PlanRequest, Planner, PlannerSettings};
use slap::sim::{sense, true_step};

/// Unicycle with speed and turn-rate bound `limit` (m/s and rad/s).
struct Unicycle {
    sigma: f64,
    limit: f64,
}

impl MotionModel for Unicycle {
    fn name(&self) -> &str {
        "unicycle"
    }
    fn state_dim(&self) -> usize {
        3
    }
    fn control_dim(&self) -> usize {
        2
    }
    fn noise_dim(&self) -> usize {
        3
    }
    fn step(&self, x: &[f64], u: &[f64], dt: f64, next: &mut [f64]) {
        let (s, c) = x[2].sin_cos();
        next[0] = x[0] + u[0] * c * dt;
        next[1] = x[1] + u[0] * s * dt;
        next[2] = slap::model::wrap_angle(x[2] + u[1] * dt);
    }
    fn jacobians(&self, x: &[f64], u: &[f64], dt: f64, a: &mut DMatrix<f64>, b: &mut DMatrix<f64>) {
        let (s, c) = x[2].sin_cos();
        a.fill_with_identity();
        a[(0, 2)] = -u[0] * s * dt;
        a[(1, 2)] = u[0] * c * dt;
        b.fill(0.0);
        b[(0, 0)] = c * dt;
        b[(1, 0)] = s * dt;
        b[(2, 1)] = dt;
    }
    fn noise_gain(&self, _x: &[f64], g: &mut DMatrix<f64>) {
        g.fill(0.0);
        for i in 0..3 {
            g[(i, i)] = self.sigma;
        }
    }
    fn saturation(&self) -> Saturation {
        Saturation::Box { limit: self.limit }
    }
    fn max_planar_speed(&self) -> Option<f64> {
        Some(self.limit)
    }
    fn heading_index(&self) -> Option<usize> {
        Some(2)
    }
}

fn main() -> Result<(), slap::Error> {
    let model = Unicycle {
        sigma: 0.02,
        limit: 1.0,
    };
    let err = check_motion_jacobians(&model, &[0.3, -0.2, 0.8], &[0.7, -0.4], 0.1);
    assert!(err < 1e-8, "Jacobian error {err}");
    println!("unicycle Jacobians match central differences (max error {err:.1e})");

    let sensor = RangeBearing {
        landmarks: vec![Landmark {
            position: [1.5, -0.5],
        }],
        range: NoiseGrowth {
            sigma0: 0.01,
            kappa: 0.02,
        },
        bearing: NoiseGrowth {
            sigma0: 0.01,
            kappa: 0.02,
        },
        max_range: None,
        heading_index: model.heading_index(),
        aggregation: InfoAggregation::Sum,
    };
    let prior = InitialBelief {
        components: vec![Component {
            weight: 1.0,
            kind: ComponentKind::Gaussian {
                mean: vec![0.0, 0.0, 0.0],
                std: vec![0.1, 0.1, 0.05],
            },
        }],
    };
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut particles = prior.sample(300, &mut rng)?;
    particles.normalize_states(&model);
    let filter = ParticleFilter::default();
    let mut settings = PlannerSettings::new(2);
    settings.info_weight = 2.0;
    let mut planner = Planner::new(settings);
    let goal = [2.0, 1.0];
    let balls = [BodyBall {
        offset: 0.0,
        radius: 0.0,
    }];
    let (dt, horizon) = (0.1, 40);
    let mut x = vec![0.0, 0.0, 0.0];
    for t in 0..horizon {
        let x_hat = estimate(&particles, &model, Estimator::Map);
        let s0 = particles.second_moment_about(&x_hat, &model);
        let req = PlanRequest {
            model: &model,
            sensor: &sensor,
            dt,
            horizon: (horizon - t).max(5),
            x_hat: &x_hat,
            s0: &s0,
            goal: &goal,
            balls: &balls,
            obstacles: &[],
            paths: &[],
        };
        let plan = planner.plan(&req)?;
        let u = plan.first_control().to_vec();
        x = true_step(&model, &x, &u, dt, &mut rng);
        let (z, mask) = sense(&sensor, &x, &mut rng);
        filter.update(&mut particles, &model, &sensor, &u, dt, &z, &mask, &mut rng)?;
        if t % 5 == 0 {
            println!(
                "t = {:4.1} s  x = ({:6.3}, {:6.3}, {:6.3})  plan {:?}, residual {:.1e}, {:.2} ms",
                t as f64 * dt,
                x[0],
                x[1],
                x[2],
                plan.status,
                plan.best().solve.terminal_residual,
                plan.plan_time_ms
            );
        }
    }
    let d = (x[0] - goal[0]).hypot(x[1] - goal[1]);
    println!("distance to the goal after the loop: {d:.3} m");
    assert!(
        d < 0.3,
        "the unicycle should end near the goal, is {d:.3} m away"
    );
    Ok(())
}
