//! The agent of the closed loop (SPEC §5, the paper's Algorithm 1 without the world): the
//! belief, the planner with its warm start, the obstacle tracker and the homotopy schedule.
//!
//! ```text
//! u_t     ← act(t)                       π(b_t, obstacle estimates, K, x_g): the first control
//! b_{t+1} ← observe(u_t, z_{t+1})        τ(b_t, u_t, z_{t+1})
//! tracks  ← observe_obstacles(t, d_t)    IMM (constant velocity, coordinated turn) per obstacle
//! ```
//!
//! A controller is built from a scenario's robot model, sensor model, prior, goal, planner
//! and tracker settings — never from the true state — so a simulation
//! ([`crate::sim::simulate`]) and a real robot drive it through the same calls. This module
//! imports nothing of the simulated world, the run records or the outputs (a test reads its
//! `use crate::` lines). The evaluation's baselines are controllers too: [`Variant`] picks
//! the shortest-path policy or the Gaussian (EKF) belief, and every controller is an
//! [`Agent`], the one interface the loop uses.
//!
//! A loop around a plant of your own:
//!
//! ```
//! use slap::controller::{Agent, Controller, Status};
//! use slap::model::{Readings, Sensor};
//!
//! let scenario = slap::scenario::load(std::path::Path::new("scenarios/convex.toml"))?;
//! let mut ctl = Controller::new(&scenario, 1)?;
//! let mut x = scenario.robot.start.clone(); // the plant: a noiseless point robot
//! for t in 0..200 {
//!     let now = t as f64 * scenario.dt;
//!     // The goal test (the settled one of `Goal::passed`, as the simulator's loop stops).
//!     if let Status::Reached { .. } = ctl.status(now) {
//!         break;
//!     }
//!     let u = ctl.act(now)?.control;
//!     x[0] += u[0] * scenario.dt;
//!     x[1] += u[1] * scenario.dt;
//!     let mut z = vec![0.0; scenario.sensor.dim_z()]; // perfect range-bearing readings
//!     scenario.sensor.observe(&x, &mut z);
//!     ctl.observe(&u, &Readings::all(z))?;
//! }
//! let d = (x[0] - scenario.goal.state[0]).hypot(x[1] - scenario.goal.state[1]);
//! assert!(d < 0.3, "{d}");
//! # Ok::<(), slap::Error>(())
//! ```

mod agent;
mod belief;
mod decision;
mod detour;
mod first_plan;
mod shortest;
pub mod streams;

pub use agent::{
    arrival_overdue, check_finite, Controller, PolicyKind, Variant, CLOUD_PATIENCE, CLOUD_PROGRESS,
    EXPLORE_BUDGET_SHARE, GOAL_PROGRESS, MARGIN_BUDGET_SHARE, MAX_CONSECUTIVE_PLANNER_FAILURES,
    MIN_OVERDUE_HORIZON, PARKED_PATIENCE,
};
pub use belief::{initial_particles, subsample, Belief, BeliefKind};
pub use decision::{Decision, Hold, Observed, PlanSummary, Status};
pub use first_plan::{first_plan, FirstPlanInput};
pub use shortest::{scale_into, ShortestPathController, TrackingStep};

use crate::model::Readings;
use crate::world::Measurement;
use crate::Result;

/// What a closed loop needs of an agent: decide, observe, track, and say where it stands.
/// [`Controller`] implements it for the paper's method and the evaluation's baselines; a
/// user's own agent can implement it to run in [`crate::sim::simulate`].
pub trait Agent {
    /// The decision at time `now` (s since the start): the control to apply now, with the
    /// plan behind it.
    ///
    /// # Errors
    /// A planner failure that is not tolerated (a numerical failure several steps in a row,
    /// or another error), a non-finite estimate.
    fn act(&mut self, now: f64) -> Result<Decision>;

    /// The belief update with the control applied since the last decision and the readings
    /// received after it.
    ///
    /// # Errors
    /// Readings of the wrong size; non-finite values in the filter.
    fn observe(&mut self, control: &[f64], readings: &Readings) -> Result<Observed>;

    /// The tracker update with obstacle detections at time `now` (s), indexed like the
    /// scenario's obstacles (`None`: not detected). Returns the events (obstacles seen for
    /// the first time).
    ///
    /// # Errors
    /// A non-finite track.
    fn observe_obstacles(
        &mut self,
        now: f64,
        detections: &[Option<Measurement>],
    ) -> Result<Vec<String>>;

    /// The point estimate `x̂`.
    fn estimate(&self) -> Vec<f64>;

    /// `P(b, r, x_g)`.
    fn goal_probability(&self) -> f64;

    /// The belief's mass within `radius` (m) of the position `xy` (m), `P(‖p − xy‖ ≤ r)`: the
    /// evaluation asks it for the true position (the weight of the true mode, from which
    /// the disambiguation time follows). Provided: NaN (unknown).
    fn probability_within(&self, xy: [f64; 2], radius: f64) -> f64 {
        let _ = (xy, radius);
        f64::NAN
    }

    /// Where the mission stands at time `now` (s), from the belief alone.
    fn status(&self, now: f64) -> Status;

    /// At most `max` states of the belief, for pictures and records. Provided: none.
    fn pictures(&mut self, max: usize) -> Vec<Vec<f64>> {
        let _ = max;
        Vec::new()
    }

    /// When the estimate is parked at the goal below the goal probability threshold, or on
    /// a localisation detour or the way back from one: a [`Status::Uncertain`] saying so (the
    /// loop names a run that uses up `max_steps` there with it). Provided: none.
    fn parked_at_goal(&self) -> Option<Status> {
        None
    }

    /// Trace of the belief's position covariance (m²). Provided: NaN (unknown).
    fn position_variance(&self) -> f64 {
        f64::NAN
    }

    /// The tracker's estimated obstacle centroids (m), indexed like the scenario's
    /// obstacles. Provided: none.
    fn tracked_centres(&self) -> Vec<Option<[f64; 2]>> {
        Vec::new()
    }

    /// Fault injection: the next plan fails with `error`. Provided: ignored.
    fn inject_planner_failure(&mut self, error: crate::Error) {
        let _ = error;
    }

    /// Fault injection: the next belief update treats every likelihood as underflowed.
    /// Provided: ignored.
    fn inject_depletion(&mut self) {}
}
