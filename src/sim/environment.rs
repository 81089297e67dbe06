//! The simulated world of a closed loop: the true state and its process noise, the sensor
//! simulation, obstacle motion, appearance and detection, injected faults and the collision
//! judgement. It holds everything a controller must not see.

use super::faults::Faults;
use super::record::FaultCounts;
use crate::controller::check_finite;
use crate::controller::streams::{
    stream, STREAM_FAULTS, STREAM_PROCESS, STREAM_SENSOR, STREAM_START, STREAM_TRACKER,
};
use crate::model::{MotionModel, Readings, Sensor};
use crate::scenario::Scenario;
use crate::world::{true_polygons, Measurement, Tracker};
use crate::{Error, Result};
use nalgebra::DMatrix;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// One step of the simulated true system: `x' = f(x, u) + G(x) w √dt`.
pub fn true_step(
    model: &dyn MotionModel,
    x: &[f64],
    u: &[f64],
    dt: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<f64> {
    let (nx, nw) = (model.state_dim(), model.noise_dim());
    let mut next = vec![0.0; nx];
    model.step(x, u, dt, &mut next);
    let mut g = DMatrix::zeros(nx, nw);
    model.noise_gain(x, &mut g);
    let w: Vec<f64> = (0..nw).map(|_| StandardNormal.sample(rng)).collect();
    for (r, v) in next.iter_mut().enumerate() {
        *v += dt.sqrt() * (0..nw).map(|k| g[(r, k)] * w[k]).sum::<f64>();
    }
    model.normalize(&mut next);
    next
}

/// A simulated reading at the true state ([`Sensor::simulate`]: `z = h(x) + v`,
/// `v ~ N(0, diag σ²(x))` for the labelled sensors), and which readings exist (`max_range`,
/// field of view). Bearings are wrapped.
pub fn sense(sensor: &dyn Sensor, x: &[f64], rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<bool>) {
    let (z, mask, _) = sense_with_std(sensor, x, rng);
    (z, mask)
}

/// [`sense`] that also returns the noise standard deviations `σ(x)` (for the loop's guard).
fn sense_with_std(
    sensor: &dyn Sensor,
    x: &[f64],
    rng: &mut ChaCha8Rng,
) -> (Vec<f64>, Vec<bool>, Vec<f64>) {
    let nz = sensor.dim_z();
    let mut std = vec![0.0; nz];
    sensor.noise_std(x, &mut std);
    let (mut z, mut mask) = (vec![0.0; nz], vec![true; nz]);
    sensor.simulate(x, rng, &mut z, &mut mask);
    (z, mask, std)
}

/// Draws of the true start before [`true_start`] gives up on finding a free one.
const START_DRAWS: usize = 10_000;

/// The true initial state of a run with `seed`: `robot.start`, or, with
/// `robot.start_from_prior`, a draw from the prior ([`crate::belief::InitialBelief::draw`],
/// stream [`STREAM_START`] of the seed) whose position lies outside every obstacle's
/// homotopy ellipse (the true polygons inflated by the body, so the robot does not start
/// inside an obstacle or its margin); draws inside one are rejected, so the start follows
/// the prior restricted to the free space.
///
/// # Errors
/// As [`crate::belief::InitialBelief::draw`]; [`Error::InvalidInput`] if 10 000 draws all
/// fall inside obstacles.
pub fn true_start(scenario: &Scenario, seed: u64) -> Result<Vec<f64>> {
    if !scenario.robot.start_from_prior {
        return Ok(scenario.robot.start.clone());
    }
    let mut rng = stream(seed, STREAM_START);
    let model = scenario.robot.model.as_ref();
    for _ in 0..START_DRAWS {
        let mut x = scenario.belief.initial.draw(&mut rng)?;
        model.normalize(&mut x);
        let p = nalgebra::Vector2::new(x[0], x[1]);
        if scenario.homotopy_ellipses.iter().all(|e| e.value(&p) > 1.0) {
            return Ok(x);
        }
    }
    Err(Error::InvalidInput(format!(
        "robot.start_from_prior: {START_DRAWS} draws from the prior all lie inside obstacles"
    )))
}

/// The true motion of one step.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// `x_t`.
    pub from: Vec<f64>,
    /// `x_{t+1}`.
    pub to: Vec<f64>,
    /// Whether the true body met a true polygon on the way.
    pub collision: bool,
}

/// The simulated world of one run with `seed` (random streams of
/// [`crate::controller::streams`]: process, sensor, tracker, faults).
#[derive(Debug)]
pub struct Environment<'a> {
    scenario: &'a Scenario,
    x: Vec<f64>,
    detector: Tracker,
    rng_process: ChaCha8Rng,
    rng_sensor: ChaCha8Rng,
    rng_tracker: ChaCha8Rng,
    faults: Faults<'a>,
}

impl<'a> Environment<'a> {
    /// The world of `scenario` at `t = 0`: the robot at its true start ([`true_start`]:
    /// `robot.start`, or a draw from the prior).
    ///
    /// # Errors
    /// As [`true_start`].
    pub fn new(scenario: &'a Scenario, seed: u64) -> Result<Self> {
        Ok(Self {
            scenario,
            x: true_start(scenario, seed)?,
            detector: Tracker::new(scenario.tracker, 0),
            rng_process: stream(seed, STREAM_PROCESS),
            rng_sensor: stream(seed, STREAM_SENSOR),
            rng_tracker: stream(seed, STREAM_TRACKER),
            faults: Faults::new(&scenario.faults, stream(seed, STREAM_FAULTS)),
        })
    }

    /// The true state `x_t`.
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// What the injected faults did so far.
    pub fn fault_counts(&self) -> FaultCounts {
        self.faults.counts()
    }

    /// Detections at step `t`, time `now` (s), of every present obstacle that is not part of
    /// the map (true centroid and orientation plus the tracker's measurement noise), minus
    /// those a track-loss fault withholds (events recorded).
    pub fn detect_obstacles(
        &mut self,
        t: usize,
        now: f64,
        events: &mut Vec<String>,
    ) -> Vec<Option<Measurement>> {
        let mut z =
            self.detector
                .measure(&self.scenario.world.obstacles, now, &mut self.rng_tracker);
        self.faults.drop_tracks(t, &mut z, events);
        z
    }

    /// The true obstacle polygons at time `now` (s), indexed like the obstacles.
    pub fn true_polygons(&self, now: f64) -> Vec<Vec<[f64; 2]>> {
        true_polygons(&self.scenario.world.obstacles, now)
    }

    /// Applies `u` at step `t` (time `t·dt`): the true system moves with process noise and
    /// the motion is judged for collisions against the true polygons.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a non-finite control or next state (nothing moves then).
    pub fn apply(&mut self, t: usize, u: &[f64]) -> Result<Motion> {
        let sc = self.scenario;
        let model = sc.robot.model.as_ref();
        check_finite("control", t, u)?;
        let next = true_step(model, &self.x, u, sc.dt, &mut self.rng_process);
        check_finite("true state after the motion model's step", t, &next)?;
        let now = t as f64 * sc.dt;
        let collision =
            sc.world
                .motion_collides(&sc.robot.footprint, model, &self.x, &next, now, sc.dt);
        let from = std::mem::replace(&mut self.x, next);
        Ok(Motion {
            from,
            to: self.x.clone(),
            collision,
        })
    }

    /// Kidnapping faults after the motion of step `t` (the true state jumps; events
    /// recorded).
    pub fn kidnap(&mut self, t: usize, events: &mut Vec<String>) {
        let model = self.scenario.robot.model.as_ref();
        self.faults.kidnap(t, model, &mut self.x, events);
    }

    /// The reading `z_{t+1}` at the true state after step `t`'s control, with the sensor
    /// faults of step `t` applied (events recorded).
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a non-finite noise σ or reading among the visible ones.
    pub fn sense(&mut self, t: usize, events: &mut Vec<String>) -> Result<Readings> {
        let sensor = self.scenario.sensor.as_ref();
        let (mut z, mut mask, std) = sense_with_std(sensor, &self.x, &mut self.rng_sensor);
        let visible = |v: &[f64]| -> Vec<f64> {
            v.iter()
                .zip(&mask)
                .map(|(v, m)| if *m { *v } else { 0.0 })
                .collect()
        };
        check_finite("sensor noise std", t, &visible(&std))?;
        check_finite("simulated reading", t, &visible(&z))?;
        self.faults.corrupt_reading(t, &mut z, &mut mask, events);
        Ok(Readings { z, mask })
    }

    /// A planner failure the scenario's faults inject at step `t`, if any (not counted
    /// until [`Environment::count_planner_failure`]: only a plan that would have been made
    /// can fail).
    pub fn planner_failure(&self, t: usize) -> Option<Error> {
        self.faults.planner_failure(t)
    }

    /// Counts one injected planner failure that replaced a plan.
    pub fn count_planner_failure(&mut self) {
        self.faults.count_planner_failure();
    }

    /// Whether the filter update after step `t` is forced to deplete (counted, event
    /// recorded).
    pub fn force_depletion(&mut self, t: usize, events: &mut Vec<String>) -> bool {
        self.faults.force_depletion(t, events)
    }
}
