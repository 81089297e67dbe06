//! The closed loop one step at a time, for benchmarks and for callers that drive the loop
//! themselves: [`LoopState::step`] is one pass of the paper's Algorithm 1 — tracker update,
//! plan, apply the first control to the simulated true system, observe, filter.
//!
//! It uses the same random streams, the same initial belief and the same planner inputs as
//! [`super::run`] (obstacle frames from the [`Tracker`] when anything moves or appears,
//! homotopy exploration every `planner.homotopy_every` steps in a static world, the horizon
//! schedule extended when the goal moved out of reach), but keeps no record and has no
//! goal-blocked hold: a step whose plan fails returns the error.

use super::run::{initial_particles, needed_horizon, sense, stream, true_step};
use super::run::{STREAM_FILTER, STREAM_PROCESS, STREAM_SENSOR, STREAM_TRACKER};
use crate::belief::{estimate, ParticleFilter, Particles};
use crate::planner::{candidate_paths, BarrierEllipse, PlanRequest, PlanStatus, Planner};
use crate::scenario::Scenario;
use crate::world::Tracker;
use crate::Result;
use rand_chacha::ChaCha8Rng;

/// What one [`LoopState::step`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutcome {
    /// Status of the plan made at this step.
    pub status: PlanStatus,
    /// The control applied.
    pub control: Vec<f64>,
    /// Horizon of the plan (steps).
    pub horizon: usize,
    /// Wall-clock time of the plan (ms).
    pub plan_time_ms: f64,
    /// Goal probability `P(b_{t+1}, r, x_g)` after the filter update.
    pub goal_probability: f64,
}

/// The state of a closed-loop run between steps: true state, belief, planner (with its
/// warm start), tracker and random streams.
pub struct LoopState<'a> {
    scenario: &'a Scenario,
    /// Step index `t` of the next step.
    pub t: usize,
    /// True state `x_t`.
    pub x: Vec<f64>,
    /// Belief `b_t`.
    pub particles: Particles,
    planner: Planner,
    filter: ParticleFilter,
    tracker: Tracker,
    rest: Vec<Vec<BarrierEllipse>>,
    rng_process: ChaCha8Rng,
    rng_sensor: ChaCha8Rng,
    rng_filter: ChaCha8Rng,
    rng_tracker: ChaCha8Rng,
}

impl<'a> LoopState<'a> {
    /// The state at `t = 0` of a run of `scenario` with `seed`.
    ///
    /// # Errors
    /// Sampling the prior; invalid filter settings.
    pub fn new(scenario: &'a Scenario, seed: u64) -> Result<Self> {
        Ok(Self {
            scenario,
            t: 0,
            x: scenario.robot.start.clone(),
            particles: initial_particles(scenario, seed)?,
            planner: Planner::new(scenario.planner.clone()),
            filter: ParticleFilter::new(scenario.belief.filter)?,
            tracker: Tracker::new(scenario.tracker, scenario.world.obstacles.len()),
            rest: scenario
                .barrier_frames
                .iter()
                .map(|f| f.first().cloned().unwrap_or_default())
                .collect(),
            rng_process: stream(seed, STREAM_PROCESS),
            rng_sensor: stream(seed, STREAM_SENSOR),
            rng_filter: stream(seed, STREAM_FILTER),
            rng_tracker: stream(seed, STREAM_TRACKER),
        })
    }

    /// One closed-loop step: estimate, track, plan, apply, observe, filter.
    ///
    /// # Errors
    /// Planner and filter errors.
    pub fn step(&mut self) -> Result<StepOutcome> {
        let sc = self.scenario;
        let model = sc.robot.model.as_ref();
        let dt = sc.dt;
        let now = self.t as f64 * dt;
        let world = &sc.world;
        let dynamic = world.is_dynamic();
        let moving = world.obstacles.iter().any(|o| !o.motion.is_static());
        let x_hat = estimate(&self.particles, model, sc.belief.estimator);
        if dynamic {
            let z = self
                .tracker
                .measure(&world.obstacles, now, &mut self.rng_tracker);
            self.tracker.update(now, &z);
        }
        let s0 = self.particles.second_moment_about(&x_hat, model);
        let k =
            sc.planner
                .horizon_at(self.t)
                .max(needed_horizon(model, &x_hat, &sc.goal.state, dt));
        let frames = if dynamic {
            self.tracker
                .barrier_frames(&world.obstacles, &sc.ellipse_owner, &self.rest, now, k, dt)
        } else {
            Vec::new()
        };
        let goal_xy = [sc.goal.state[0], sc.goal.state[1]];
        let explore = !sc.homotopy_ellipses.is_empty()
            && !dynamic
            && !moving
            && self.t % sc.planner.homotopy_every.max(1) == 0;
        let paths = if explore {
            candidate_paths(
                [x_hat[0], x_hat[1]],
                goal_xy,
                &sc.homotopy_ellipses,
                sc.planner.homotopy_classes,
            )
            .0
        } else {
            vec![]
        };
        let req = PlanRequest {
            model,
            sensor: sc.sensor.as_ref(),
            dt,
            horizon: k,
            x_hat: &x_hat,
            s0: &s0,
            goal: &sc.goal.state,
            balls: &sc.robot.balls,
            obstacles: if dynamic { &frames } else { &sc.barrier_frames },
            paths: &paths,
        };
        let plan = self.planner.plan(&req)?;
        let u = match plan.status {
            PlanStatus::NoCollisionFreePlan => {
                self.planner.reset();
                vec![0.0; model.control_dim()]
            }
            _ => plan.first_control().to_vec(),
        };
        let x_next = true_step(model, &self.x, &u, dt, &mut self.rng_process);
        super::run::check_finite("true state after the motion model's step", self.t, &x_next)?;
        let (z, mask) = sense(sc.sensor.as_ref(), &x_next, &mut self.rng_sensor);
        self.filter
            .update(
                &mut self.particles,
                model,
                sc.sensor.as_ref(),
                &u,
                dt,
                &z,
                &mask,
                &mut self.rng_filter,
            )
            .map_err(|e| super::run::at_step(e, self.t))?;
        self.x = x_next;
        self.t += 1;
        Ok(StepOutcome {
            status: plan.status,
            control: u,
            horizon: k,
            plan_time_ms: plan.plan_time_ms,
            goal_probability: self.particles.goal_probability(goal_xy, sc.goal.radius),
        })
    }
}
