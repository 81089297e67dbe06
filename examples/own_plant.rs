//! The controller closing the loop around a plant of your own — the way it runs on a real
//! robot or inside your own simulator.
//!
//! The [`Controller`] holds the belief, the planner and the tracker, and never sees the
//! truth. The plant below is this example's, not slap's: a point robot whose wheels deliver
//! 97% of the commanded velocity plus a gust (model mismatch the filter must absorb), and a
//! range-bearing sensor of its own that loses a landmark beyond 2.5 m. Every `dt` seconds:
//! ask the controller for a control (`act`), apply it to the plant, read the plant's sensor,
//! hand control and readings back (`observe`).
//!
//! Run: `cargo run --release --example own_plant`

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use slap::controller::{Agent, Controller, Status};
use slap::model::Readings;

/// The example's robot: true position, imperfect wheels, its own noise.
struct Plant {
    position: [f64; 2],
    rng: ChaCha8Rng,
}

impl Plant {
    /// Applies the velocity command `u` (m/s) for `dt` seconds.
    fn apply(&mut self, u: &[f64], dt: f64) {
        let gust = Normal::new(0.0, 0.01).unwrap();
        for (p, v) in self.position.iter_mut().zip(u) {
            *p += (0.97 * v + gust.sample(&mut self.rng)) * dt;
        }
    }

    /// Range (m) and bearing (rad) to each landmark, slots `2j` and `2j + 1`; a landmark
    /// beyond 2.5 m is not seen (mask false).
    fn read(&mut self, landmarks: &[[f64; 2]]) -> Readings {
        let mut readings = Readings::none(2 * landmarks.len());
        for (j, l) in landmarks.iter().enumerate() {
            let (dx, dy) = (l[0] - self.position[0], l[1] - self.position[1]);
            let d = dx.hypot(dy);
            if d > 2.5 {
                continue;
            }
            let noise = |s: f64| Normal::new(0.0, s).unwrap();
            readings.z[2 * j] = d + noise(0.01 + 0.03 * d).sample(&mut self.rng);
            readings.z[2 * j + 1] = dy.atan2(dx) + noise(0.01 + 0.03 * d).sample(&mut self.rng);
            readings.mask[2 * j] = true;
            readings.mask[2 * j + 1] = true;
        }
        readings
    }
}

fn main() -> Result<(), slap::Error> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/convex.toml");
    let scenario = slap::scenario::load(&path)?;
    let mut controller = Controller::new(&scenario, 3)?;
    let mut plant = Plant {
        position: [0.05, 0.02], // near one mode of the bimodal prior
        rng: ChaCha8Rng::seed_from_u64(11),
    };
    let dt = scenario.dt;
    let mut steps = 0;
    for k in 0..scenario.max_steps {
        let now = k as f64 * dt;
        if let Status::Reached { goal_probability } = controller.status(now) {
            println!("reached at t = {now:.1} s, P(goal) = {goal_probability:.3}");
            break;
        }
        let decision = controller.act(now)?;
        plant.apply(&decision.control, dt);
        let readings = plant.read(&scenario.landmarks);
        controller.observe(&decision.control, &readings)?;
        if k % 10 == 0 {
            let x = controller.estimate();
            println!(
                "t = {now:4.1} s  u = [{:+.2}, {:+.2}]  estimate ({:.2}, {:.2})  true ({:.2}, {:.2})  landmarks seen {}",
                decision.control[0],
                decision.control[1],
                x[0],
                x[1],
                plant.position[0],
                plant.position[1],
                readings.received() / 2
            );
        }
        steps = k + 1;
    }
    let g = &scenario.goal.state;
    let miss = (plant.position[0] - g[0]).hypot(plant.position[1] - g[1]);
    let x = controller.estimate();
    let error = (plant.position[0] - x[0]).hypot(plant.position[1] - x[1]);
    println!(
        "{steps} steps; the true robot ends {miss:.3} m from the goal (radius {}), \
         the estimate {error:.3} m from the truth",
        scenario.goal.radius
    );
    // The goal test is on the belief; the truth is within the estimate's error of it (the
    // scenario's light-dark sensor has sigma = 0.34 m in range at 1.5 m from a landmark).
    let reached = matches!(controller.status(steps as f64 * dt), Status::Reached { .. });
    if !reached || miss > 2.0 * scenario.goal.radius {
        return Err(slap::Error::InvalidInput(format!(
            "the loop did not reach the goal: reached = {reached}, {miss:.3} m away"
        )));
    }
    Ok(())
}
