//! A user-defined motion model — a unicycle — in a scenario file, run by the library's own
//! closed loop.
//!
//! `x = (p_x, p_y, θ)`, `u = (v, ω)`: `f(x, u) = x + (v cos θ, v sin θ, ω)·dt`. Implementing
//! [`MotionModel`] (sizes, `f`, exact Jacobians, noise gain, saturation) and registering it by
//! name ([`Plugins::with_model`]) is all it takes: `examples/unicycle.toml` says
//! `robot.model = "unicycle"` with its parameters in `[robot.params]`, validation holds the
//! Jacobians against central finite differences at the start state
//! (`slap::model::check`), and `slap::sim::run` plans, filters and records as for a shipped
//! model.
//!
//! Run: `cargo run --release --example unicycle`

use slap::model::{MotionModel, Saturation};
use slap::nalgebra::DMatrix;
use slap::scenario::spec::RobotSpec;
use slap::scenario::Plugins;
use std::path::Path;
use std::sync::Arc;

/// Unicycle with a speed bound (m/s) and a turn-rate bound (rad/s).
struct Unicycle {
    sigma: [f64; 3],
    speed_limit: f64,
    turn_limit: f64,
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
            g[(i, i)] = self.sigma[i];
        }
    }
    fn saturation(&self) -> Saturation {
        // One bound for both components; the planner projects onto the box.
        Saturation::Box {
            limit: self.speed_limit.min(self.turn_limit),
        }
    }
    fn max_planar_speed(&self) -> Option<f64> {
        Some(self.speed_limit.min(self.turn_limit))
    }
    fn heading_index(&self) -> Option<usize> {
        Some(2)
    }
}

/// Builds the unicycle from `[robot]`: the noise from `process_noise`, the bounds from
/// `[robot.params]`.
fn unicycle(robot: &RobotSpec) -> Result<Arc<dyn MotionModel>, String> {
    let param = |key: &str| {
        robot
            .params
            .as_ref()
            .and_then(|p| p.get(key))
            .and_then(|v| v.as_float())
            .filter(|v| v.is_finite() && *v > 0.0)
            .ok_or(format!("needs `{key}` > 0 in [robot.params]"))
    };
    let sigma = match &robot.process_noise {
        slap::scenario::spec::Scalar::One(v) => [*v; 3],
        slap::scenario::spec::Scalar::Each(v) if v.len() == 3 => [v[0], v[1], v[2]],
        _ => return Err("process_noise needs 1 or 3 entries".into()),
    };
    Ok(Arc::new(Unicycle {
        sigma,
        speed_limit: param("speed_limit")?,
        turn_limit: param("turn_limit")?,
    }))
}

fn main() -> Result<(), slap::Error> {
    let plugins = Plugins::new().with_model("unicycle", unicycle);
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/unicycle.toml");
    // Validation runs the finite-difference check of the Jacobians (a wrong one is an error
    // naming `robot.model`).
    let scenario = slap::scenario::load_with(&file, &plugins)?;
    let run = slap::sim::run(&scenario, 7)?;
    for s in run.steps.iter().step_by(10) {
        println!(
            "t = {:4.1} s  x = ({:6.3}, {:6.3}, {:6.3})  goal probability {:.2}",
            s.time, s.true_state[0], s.true_state[1], s.true_state[2], s.goal_probability
        );
    }
    let s = &run.summary;
    println!(
        "success {}: {} steps, {:.3} m from the goal, estimation error {:.3} m",
        s.success, s.steps, s.distance_to_goal, s.estimation_error
    );
    assert!(s.success, "the unicycle should reach the goal: {s:?}");
    Ok(())
}
