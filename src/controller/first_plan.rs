//! The first plan of a scenario, from its initial belief (`slap plan`, the benchmarks and
//! the IPOPT reference): the prior sampled as in a run, its estimate, `S_0` and the homotopy
//! paths, planned over the scenario's full horizon with the obstacles at rest.

use super::belief::initial_particles;
use crate::belief::{estimate, Particles};
use crate::planner::{candidate_paths, InitialPath, Plan, PlanRequest, Planner};
use crate::scenario::Scenario;
use crate::Result;
use nalgebra::DMatrix;

/// Makes the first plan of a scenario from its initial belief (seeded as in `run`).
///
/// # Errors
/// Sampling and planning errors.
pub fn first_plan(sc: &Scenario, seed: u64) -> Result<(Plan, Particles, Vec<f64>, DMatrix<f64>)> {
    let input = FirstPlanInput::new(sc, seed)?;
    let plan = Planner::new(sc.planner.clone()).plan(&input.request(sc))?;
    Ok((plan, input.particles, input.x_hat, input.s0))
}

/// What the first plan of a scenario starts from: the initial particles (seeded as in
/// `run`), the estimate, `S_0` and the homotopy paths. Shared by `slap plan` and the
/// benchmarks.
pub struct FirstPlanInput {
    /// Initial particles.
    pub particles: Particles,
    /// Point estimate `x̂`.
    pub x_hat: Vec<f64>,
    /// `S_0` about `x̂`.
    pub s0: DMatrix<f64>,
    /// Initial paths, one per homotopy class (empty without obstacles).
    pub paths: Vec<InitialPath>,
}

impl FirstPlanInput {
    /// Samples the prior and prepares the request data.
    ///
    /// # Errors
    /// Sampling errors.
    pub fn new(sc: &Scenario, seed: u64) -> Result<Self> {
        let model = sc.robot.model.as_ref();
        let particles = initial_particles(sc, seed)?;
        let x_hat = estimate(&particles, model, sc.belief.estimator);
        let s0 = particles.second_moment_about(&x_hat, model);
        let (paths, _) = candidate_paths(
            [x_hat[0], x_hat[1]],
            [sc.goal.state[0], sc.goal.state[1]],
            &sc.homotopy_ellipses,
            sc.planner.homotopy_classes,
        );
        Ok(Self {
            particles,
            x_hat,
            s0,
            paths,
        })
    }

    /// The plan request over the scenario's full horizon.
    pub fn request<'a>(&'a self, sc: &'a Scenario) -> PlanRequest<'a> {
        PlanRequest {
            model: sc.robot.model.as_ref(),
            sensor: sc.sensor.as_ref(),
            dt: sc.dt,
            horizon: sc.planner.horizon,
            x_hat: &self.x_hat,
            s0: &self.s0,
            goal: &sc.goal.state,
            balls: &sc.robot.balls,
            obstacles: &sc.barrier_frames,
            paths: &self.paths,
        }
    }
}
