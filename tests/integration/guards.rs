//! Numerical guards (issue 7, item 5): a NaN from a broken user model or sensor is caught
//! where it arises and reported with the quantity and the step — as an [`Error::NonFinite`]
//! from the filter API, and as the stop reason of a closed loop that never records it.

use nalgebra::DMatrix;
use slap::belief::{predict, reweight, reweight_robust, Particles};
use slap::model::{MotionModel, Saturation, Sensor};
use slap::sim::StopReason;
use slap::Error;
use std::path::Path;
use std::sync::Arc;

const CONVEX: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/convex.toml");

/// The scenario's model, except that its noise gain is NaN east of `x = limit` (the planner
/// never calls `noise_gain`, so only the true system and the filter's prediction meet it).
struct NanEastOf {
    inner: Arc<dyn MotionModel>,
    limit: f64,
}

impl MotionModel for NanEastOf {
    fn name(&self) -> &str {
        "nan-east-of"
    }
    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }
    fn control_dim(&self) -> usize {
        self.inner.control_dim()
    }
    fn noise_dim(&self) -> usize {
        self.inner.noise_dim()
    }
    fn step(&self, x: &[f64], u: &[f64], dt: f64, next: &mut [f64]) {
        self.inner.step(x, u, dt, next);
    }
    fn jacobians(&self, x: &[f64], u: &[f64], dt: f64, a: &mut DMatrix<f64>, b: &mut DMatrix<f64>) {
        self.inner.jacobians(x, u, dt, a, b);
    }
    fn noise_gain(&self, x: &[f64], g: &mut DMatrix<f64>) {
        self.inner.noise_gain(x, g);
        if x[0] > self.limit {
            g.fill(f64::NAN);
        }
    }
    fn saturation(&self) -> Saturation {
        self.inner.saturation()
    }
    fn max_planar_speed(&self) -> Option<f64> {
        self.inner.max_planar_speed()
    }
}

/// A sensor whose noise σ is NaN east of `x = 0`.
struct NanNoise<S>(S);

impl<S: Sensor> Sensor for NanNoise<S> {
    fn dim_z(&self) -> usize {
        self.0.dim_z()
    }
    fn observe(&self, x: &[f64], z: &mut [f64]) {
        self.0.observe(x, z);
    }
    fn jacobian(&self, x: &[f64], h: &mut DMatrix<f64>) {
        self.0.jacobian(x, h);
    }
    fn noise_std(&self, x: &[f64], std: &mut [f64]) {
        self.0.noise_std(x, std);
        if x[0] > 0.0 {
            std.fill(f64::NAN);
        }
    }
    fn info_cost(&self, x: &[f64], s: &DMatrix<f64>, grad: Option<&mut [f64]>) -> f64 {
        self.0.info_cost(x, s, grad)
    }
}

fn non_finite(e: Error) -> (String, usize, f64) {
    match e {
        Error::NonFinite {
            quantity,
            step,
            value,
        } => (quantity, step, value),
        other => panic!("expected NonFinite, got {other}"),
    }
}

#[test]
fn a_model_that_turns_nan_stops_the_loop_naming_the_quantity_and_the_step() {
    let mut sc = slap::scenario::load(Path::new(CONVEX)).unwrap();
    // Every particle recorded, so the one whose prediction failed is among them.
    sc.max_output_particles = usize::MAX;
    let clean = slap::sim::run(&sc, 3).unwrap();
    sc.robot.model = Arc::new(NanEastOf {
        inner: sc.robot.model.clone(),
        limit: 1.2,
    });
    let run = slap::sim::run(&sc, 3).unwrap();
    let last = run.steps.last().unwrap();
    let StopReason::PlannerError { message } = &run.summary.stop_reason else {
        panic!("{:?}", run.summary.stop_reason)
    };
    // The NaN comes from the first prediction (true state or a particle) east of 1.2 m:
    // beyond the initial cloud, on the way to the goal.
    assert!(last.step > 0, "{message}");
    assert!(
        message.contains(&format!("at step {}", last.step)),
        "{message}"
    );
    assert!(message.contains("is not finite (NaN)"), "{message}");
    let true_state = message.contains("true state after the motion model's step");
    let particle = message.contains("predicted state of particle");
    assert!(true_state || particle, "{message}");
    let east = |x: &[f64]| x[0] > 1.2;
    if true_state {
        assert!(east(&last.true_state), "{message}");
    } else {
        assert!(last.particles.iter().any(|p| east(p)) || east(&last.estimate));
    }
    // Until then it is the clean run; nothing non-finite is recorded.
    for (a, b) in run.steps.iter().zip(&clean.steps).take(run.steps.len() - 1) {
        assert_eq!(a.true_state, b.true_state);
    }
    for s in &run.steps {
        let all = s
            .true_state
            .iter()
            .chain(&s.estimate)
            .chain(s.particles.iter().flatten());
        assert!(all.into_iter().all(|v| v.is_finite()), "step {}", s.step);
        assert!(s.control.iter().flatten().all(|v| v.is_finite()));
    }
    assert!(run.summary.path_length.is_finite() && run.summary.effort.is_finite());
    assert!(run.summary.estimation_error.is_finite());
    eprintln!(
        "broken model: {message} ({} steps recorded)",
        run.steps.len()
    );
}

#[test]
fn the_filter_names_the_particle_whose_prediction_or_likelihood_is_nan() {
    let sc = slap::scenario::load(Path::new(CONVEX)).unwrap();
    let model = NanEastOf {
        inner: sc.robot.model.clone(),
        limit: 0.5,
    };
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
    // Particles 0 and 1 west of the limit, particle 2 east of it.
    let mut p = Particles::uniform_weights(2, vec![0.0, 0.0, 0.4, 0.0, 0.6, 0.0]).unwrap();
    let (quantity, step, value) =
        non_finite(predict(&mut p, &model, &[0.0, 0.0], 0.1, &mut rng).unwrap_err());
    assert!(
        quantity.starts_with("predicted state of particle 2 (component 0"),
        "{quantity}"
    );
    assert!(quantity.contains("nan-east-of"), "{quantity}");
    assert!(value.is_nan() && step == 0);
    assert!(
        p.states().iter().all(|v| v.is_finite()),
        "the NaN is never stored"
    );

    // Reweighting with a sensor whose σ is NaN at particle 1: plain and robust likelihood.
    let sensor = NanNoise(sc.sensor.as_range_bearing().unwrap().clone());
    let z = {
        let mut z = vec![0.0; sensor.dim_z()];
        sensor.observe(&[0.0, 0.0], &mut z);
        z
    };
    let mask = vec![true; sensor.dim_z()];
    for eps in [0.0, 0.1] {
        let mut q = Particles::uniform_weights(2, vec![-0.1, 0.0, 0.2, 0.0, -0.2, 0.0]).unwrap();
        let before = q.clone();
        let result = if eps == 0.0 {
            reweight(&mut q, &sensor, &z, &mask)
        } else {
            reweight_robust(&mut q, &sensor, &z, &mask, eps)
        };
        let (quantity, _, value) = non_finite(result.unwrap_err());
        assert!(
            quantity.starts_with("observation log-likelihood of particle 1"),
            "{quantity}"
        );
        assert!(value.is_nan(), "{value}");
        assert_eq!(q, before, "ε = {eps}: weights untouched");
    }
    // West of x = 0 the same sensor is fine: the guard does not fire on finite values.
    let mut west = Particles::uniform_weights(2, vec![-0.1, 0.0, -0.2, 0.0]).unwrap();
    let r = reweight(&mut west, &sensor, &z, &mask).unwrap();
    assert!(!r.depleted && r.log_evidence.is_finite());
}
