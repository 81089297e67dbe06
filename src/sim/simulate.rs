//! The closed loop (SPEC §5, the paper's Algorithm 1) between an [`Environment`] and an
//! [`Agent`]:
//!
//! ```text
//! while P(b_t, r, x_g) ≤ w_th and t < T_max:
//!     u_t ← agent.act(t)                                    # first control of the plan
//!     x_{t+1} = f(x_t, u_t) + G w_t √dt;  z_{t+1} = h(x_{t+1}) + v_{t+1}   (environment)
//!     agent.observe(u_t, z_{t+1})                           # b_{t+1} ← τ(b_t, u_t, z_{t+1})
//! ```
//!
//! Moving or appearing obstacles (`World::is_dynamic`): each step the environment detects
//! every present one at the current time `t'` and the agent's tracker turns the detections
//! into the barrier frames of its plan. Collisions are judged by the environment against the
//! true polygons at the true time. Every step becomes a [`StepRecord`] handed to an
//! [`Observer`] ([`Recorder`] keeps them for the [`RunRecord`]).

use super::environment::Environment;
use super::record::{
    BudgetCounts, EllipseRecord, FaultCounts, FilterRecord, ObstacleRecord, RunRecord, RunSummary,
    StepRecord, StopReason, TimeStats, WorldRecord, DISAMBIGUATED_WEIGHT,
};
use crate::controller::{Agent, Controller, Hold, Status, Variant};
use crate::planner::PlanStatus;
use crate::scenario::Scenario;
use crate::{Error, Result};

/// Receives every step record of a simulation as it is completed.
pub trait Observer {
    /// One completed step.
    ///
    /// # Errors
    /// The observer's own failures (e.g. writing a log); the simulation stops with them.
    fn on_step(&mut self, record: &StepRecord) -> Result<()>;
}

/// An [`Observer`] that keeps every step record.
#[derive(Debug, Default, Clone)]
pub struct Recorder {
    /// The records so far.
    pub steps: Vec<StepRecord>,
}

impl Observer for Recorder {
    fn on_step(&mut self, record: &StepRecord) -> Result<()> {
        self.steps.push(record.clone());
        Ok(())
    }
}

/// Running totals of a simulation, for its summary.
#[derive(Debug, Default, Clone)]
struct Tally {
    effort: f64,
    path_length: f64,
    collisions: usize,
    depletions: usize,
    injections: usize,
    unconverged: usize,
    goal_blocked_steps: usize,
    no_plan_steps: usize,
    planner_failure_steps: usize,
    plan_times: Vec<f64>,
    disambiguation_step: Option<usize>,
    budget: Option<BudgetCounts>,
    /// The goal probability at the previous step (for the settled goal test).
    previous_goal_probability: Option<f64>,
}

/// A closed loop in progress: the environment, the agent and the step index.
pub struct Simulation<'a, A: Agent> {
    scenario: &'a Scenario,
    env: Environment<'a>,
    agent: A,
    t: usize,
    tally: Tally,
    stop: Option<StopReason>,
    last: Option<StepRecord>,
}

impl<'a, A: Agent> Simulation<'a, A> {
    /// A simulation of `scenario` with `seed` (the environment's random streams) and `agent`.
    ///
    /// # Errors
    /// As [`Environment::new`].
    pub fn new(scenario: &'a Scenario, seed: u64, agent: A) -> Result<Self> {
        Ok(Self {
            scenario,
            env: Environment::new(scenario, seed)?,
            agent,
            t: 0,
            tally: Tally::default(),
            stop: None,
            last: None,
        })
    }

    /// The agent.
    pub fn agent(&self) -> &A {
        &self.agent
    }

    /// The environment.
    pub fn environment(&self) -> &Environment<'a> {
        &self.env
    }

    /// Why the loop stopped, once it has.
    pub fn stop_reason(&self) -> Option<&StopReason> {
        self.stop.as_ref()
    }

    /// One pass of the loop at step `t`: record the state and belief, stop if the goal test
    /// or `max_steps` says so, otherwise decide, apply, observe. Returns the step's record
    /// (the last one, without plan or control, when the loop stops), or `None` once it has
    /// stopped.
    pub fn step(&mut self) -> Option<StepRecord> {
        if self.stop.is_some() {
            return None;
        }
        let (rec, stop) = self.pass();
        self.stop = stop;
        if let Some(r) = &rec {
            self.last = Some(r.clone());
        }
        rec
    }

    /// The step record at `t` before anything is decided.
    fn begin(&mut self) -> StepRecord {
        let sc = self.scenario;
        let x = self.env.state();
        let true_mode_weight = self
            .agent
            .probability_within([x[0], x[1]], sc.belief.mode_radius);
        if self.tally.disambiguation_step.is_none() && true_mode_weight >= DISAMBIGUATED_WEIGHT {
            self.tally.disambiguation_step = Some(self.t);
        }
        StepRecord {
            step: self.t,
            time: self.t as f64 * sc.dt,
            true_state: self.env.state().to_vec(),
            estimate: self.agent.estimate(),
            particles: self.agent.pictures(sc.max_output_particles),
            position_variance: self.agent.position_variance(),
            goal_probability: self.agent.goal_probability(),
            true_mode_weight,
            plan: None,
            control: None,
            collision: false,
            filter: None,
            events: Vec::new(),
            obstacles: Vec::new(),
            tracked_centres: Vec::new(),
        }
    }

    /// See [`Simulation::step`]: the record (if one is kept) and the stop reason (if the
    /// loop stops here).
    fn pass(&mut self) -> (Option<StepRecord>, Option<StopReason>) {
        let sc = self.scenario;
        let t = self.t;
        let mut rec = self.begin();
        let now = rec.time;
        let planner_error = |message: String| Some(StopReason::PlannerError { message });
        if sc.world.is_dynamic() {
            let z = self.env.detect_obstacles(t, now, &mut rec.events);
            rec.obstacles = self.env.true_polygons(now);
            match self.agent.observe_obstacles(now, &z) {
                Ok(events) => rec.events.extend(events),
                Err(e) => return (Some(rec), planner_error(e.to_string())),
            }
            rec.tracked_centres = self.agent.tracked_centres();
        }
        if let Err(e) = crate::controller::check_finite("state estimate", t, &rec.estimate) {
            // Keep the NaN out of the record: the previous step is the last one recorded.
            let keep = (t == 0).then_some(rec);
            return (keep, planner_error(e.to_string()));
        }
        let p = rec.goal_probability;
        let previous = self.tally.previous_goal_probability.replace(p).unwrap_or(p);
        if sc.goal.passed(p, previous) {
            return (Some(rec), Some(StopReason::GoalProbabilityReached));
        }
        match self.agent.status(now) {
            Status::Unreachable { steps, reason } => {
                return (Some(rec), Some(StopReason::Stuck { steps, reason }));
            }
            Status::Uncertain {
                best_goal_probability,
                steps,
                reason,
                ..
            } => {
                let stop = StopReason::GoalUncertain {
                    steps,
                    best_goal_probability,
                    reason,
                };
                return (Some(rec), Some(stop));
            }
            _ => {}
        }
        if t >= sc.max_steps {
            return (Some(rec), Some(StopReason::MaxSteps));
        }
        let injected = self.env.planner_failure(t);
        let injecting = injected.is_some();
        if let Some(e) = injected {
            self.agent.inject_planner_failure(e);
        }
        let decision = match self.agent.act(now) {
            Ok(d) => d,
            Err(e) => {
                // Only a plan can fail, so an injected failure was the plan's.
                if injecting {
                    self.env.count_planner_failure();
                }
                return (Some(rec), planner_error(format!("step {t}: {e}")));
            }
        };
        self.tally_decision(&decision);
        rec.events.extend(decision.events);
        rec.plan = decision.summary;
        let u = decision.control;
        self.tally.effort += u
            .iter()
            .zip(&sc.planner.effort_weight)
            .map(|(v, w)| w * v * v)
            .sum::<f64>();
        // Apply, observe, filter; a non-finite control, state, reading or noise σ ends the run.
        let motion = match self.env.apply(t, &u) {
            Ok(m) => m,
            Err(e) => return (Some(rec), planner_error(e.to_string())),
        };
        rec.collision = motion.collision;
        self.tally.path_length +=
            (motion.to[0] - motion.from[0]).hypot(motion.to[1] - motion.from[1]);
        self.env.kidnap(t, &mut rec.events);
        let readings = match self.env.sense(t, &mut rec.events) {
            Ok(r) => r,
            Err(e) => {
                rec.control = Some(u);
                return (Some(rec), planner_error(e.to_string()));
            }
        };
        if self.env.force_depletion(t, &mut rec.events) {
            self.agent.inject_depletion();
        }
        match self.agent.observe(&u, &readings) {
            Ok(observed) => {
                rec.events.extend(observed.events);
                if let Some(rep) = observed.report {
                    self.tally.depletions += usize::from(rep.depleted);
                    self.tally.injections += usize::from(rep.injected > 0);
                    rec.filter = Some(FilterRecord {
                        ess: rep.ess_before_resample,
                        resampled: rep.resampled,
                        depleted: rep.depleted,
                        injected: rep.injected,
                    });
                }
            }
            Err(e) => {
                rec.control = Some(u);
                return (
                    Some(rec),
                    planner_error(format!("step {t}: filter: {}", at_step(e, t))),
                );
            }
        }
        self.tally.collisions += usize::from(rec.collision);
        rec.control = Some(u);
        self.t += 1;
        (Some(rec), None)
    }

    fn tally_decision(&mut self, d: &crate::controller::Decision) {
        if let Some(ms) = d.plan_time_ms {
            self.tally.plan_times.push(ms);
        }
        if let Some(p) = d.summary.as_ref().filter(|p| p.time_budget_ms.is_some()) {
            let b = self.tally.budget.get_or_insert_with(BudgetCounts::default);
            let over = p.budget_overrun_ms.unwrap_or(0.0);
            b.plans += 1;
            b.cut += usize::from(matches!(
                p.status,
                PlanStatus::TimeLimit | PlanStatus::WarmStartTail
            ));
            b.overruns += usize::from(over > 0.0);
            b.max_overrun_ms = b.max_overrun_ms.max(over);
        }
        let t = &mut self.tally;
        match &d.hold {
            None => {
                t.unconverged += usize::from(d.unconverged);
            }
            Some(Hold::NoCollisionFreePlan) => t.no_plan_steps += 1,
            Some(Hold::PlannerFailed { .. }) => t.planner_failure_steps += 1,
            Some(Hold::GoalBlocked { .. }) => t.goal_blocked_steps += 1,
        }
        if d.injected_failure {
            self.env.count_planner_failure();
        }
    }

    /// The run's summary once the loop has stopped (`None` before).
    pub fn summary(&self) -> Option<RunSummary> {
        let sc = self.scenario;
        let mut stop = self.stop.clone()?;
        let last = self.last.as_ref()?;
        if stop == StopReason::MaxSteps {
            if let Status::Blocked { obstacle } = self.agent.status(self.t as f64 * sc.dt) {
                stop = StopReason::GoalBlocked { obstacle };
            } else if let Some(Status::Uncertain {
                best_goal_probability,
                steps,
                reason,
                ..
            }) = self.agent.parked_at_goal()
            {
                stop = StopReason::GoalUncertain {
                    steps,
                    best_goal_probability,
                    reason: format!("max_steps used up: {reason}"),
                };
            }
        }
        let x = self.env.state();
        let goal = &sc.goal;
        let estimation_error =
            (last.true_state[0] - last.estimate[0]).hypot(last.true_state[1] - last.estimate[1]);
        let distance_to_goal = (x[0] - goal.state[0]).hypot(x[1] - goal.state[1]);
        let reached_goal = distance_to_goal <= goal.radius;
        let believed_reached = stop == StopReason::GoalProbabilityReached;
        let tally = &self.tally;
        let faults: FaultCounts = self.env.fault_counts();
        Some(RunSummary {
            success: believed_reached && reached_goal && tally.collisions == 0,
            reached_goal,
            believed_reached,
            steps: self.t,
            collisions: tally.collisions,
            estimation_error,
            distance_to_goal,
            final_goal_probability: last.goal_probability,
            path_length: tally.path_length,
            effort: tally.effort,
            plan_time_ms: TimeStats::of(&tally.plan_times),
            depletions: tally.depletions,
            injections: tally.injections,
            unconverged_plans: tally.unconverged,
            budget: tally.budget,
            held_still_steps: tally.no_plan_steps
                + tally.planner_failure_steps
                + tally.goal_blocked_steps,
            no_plan_steps: tally.no_plan_steps,
            planner_failure_steps: tally.planner_failure_steps,
            goal_blocked_steps: tally.goal_blocked_steps,
            faults,
            stop_reason: stop,
            disambiguation_step: tally.disambiguation_step,
        })
    }
}

/// A filter error with the loop's step filled in (the filter reports step 0).
fn at_step(e: Error, step: usize) -> Error {
    match e {
        Error::NonFinite {
            quantity, value, ..
        } => Error::NonFinite {
            quantity,
            step,
            value,
        },
        e => e,
    }
}

/// Runs the closed loop of `scenario` between the simulated world of `seed` and `agent`
/// until it stops, handing every step record to `observer`; returns the summary.
///
/// Planner failures inside the loop end the run with [`StopReason::PlannerError`] and keep
/// the record so far; so does a NaN or infinity in the estimate, the control, the true state
/// after the model's step, a simulated reading or its noise σ, the tracker or the filter
/// (the message is [`Error::NonFinite`]'s, naming the quantity and the step, and no
/// non-finite value is recorded).
///
/// # Errors
/// The observer's errors.
pub fn simulate<A: Agent>(
    scenario: &Scenario,
    seed: u64,
    agent: A,
    observer: &mut dyn Observer,
) -> Result<(RunSummary, A)> {
    let mut sim = Simulation::new(scenario, seed, agent)?;
    while let Some(rec) = sim.step() {
        observer.on_step(&rec)?;
    }
    let summary = sim
        .summary()
        .ok_or_else(|| Error::InvalidInput("the closed loop recorded no step".into()))?;
    Ok((summary, sim.agent))
}

/// Runs the paper's closed loop of `scenario` with `seed` ([`run_variant`] with the default
/// variant).
///
/// # Errors
/// As [`run_variant`].
pub fn run(scenario: &Scenario, seed: u64) -> Result<RunRecord> {
    run_variant(scenario, seed, Variant::default())
}

/// Runs the closed loop of `scenario` with `seed` and the [`Controller`] of `variant` (the
/// baselines of `docs/evaluation.md`), recording every step.
///
/// # Errors
/// Only for failures before the loop starts (sampling the prior, filter settings).
pub fn run_variant(scenario: &Scenario, seed: u64, variant: Variant) -> Result<RunRecord> {
    let agent = Controller::with_variant(scenario, seed, variant)?;
    let mut recorder = Recorder::default();
    let (summary, _) = simulate(scenario, seed, agent, &mut recorder)?;
    Ok(record(scenario, seed, summary, recorder.steps))
}

/// [`run`] that also hands every step record to `observer` as it is completed (a log
/// written while the run goes on, e.g. [`crate::output`]'s MCAP log).
///
/// # Errors
/// As [`run_variant`], and the observer's errors.
pub fn run_observed(
    scenario: &Scenario,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<RunRecord> {
    /// Keeps every record and forwards it.
    struct Tee<'o> {
        recorder: Recorder,
        other: &'o mut dyn Observer,
    }
    impl Observer for Tee<'_> {
        fn on_step(&mut self, record: &StepRecord) -> Result<()> {
            self.other.on_step(record)?;
            self.recorder.on_step(record)
        }
    }
    let agent = Controller::new(scenario, seed)?;
    let mut tee = Tee {
        recorder: Recorder::default(),
        other: observer,
    };
    let (summary, _) = simulate(scenario, seed, agent, &mut tee)?;
    Ok(record(scenario, seed, summary, tee.recorder.steps))
}

/// The [`RunRecord`] of a run of `scenario`.
pub fn record(
    scenario: &Scenario,
    seed: u64,
    summary: RunSummary,
    steps: Vec<StepRecord>,
) -> RunRecord {
    RunRecord {
        scenario: scenario.name.clone(),
        model: scenario.robot.model.name().to_string(),
        seed,
        dt: scenario.dt,
        version: env!("CARGO_PKG_VERSION").to_string(),
        summary,
        world: world_record(scenario),
        warnings: crate::scenario::warnings(scenario),
        steps,
    }
}

/// The static geometry of `scenario` as run records keep it (landmarks, goal, obstacles and
/// their ellipses), known before the run starts.
pub fn world_record(scenario: &Scenario) -> WorldRecord {
    let world = &scenario.world;
    WorldRecord {
        landmarks: scenario.landmarks.clone(),
        goal: scenario.goal.state.clone(),
        goal_radius: scenario.goal.radius,
        footprint: scenario.robot.footprint,
        obstacles: world
            .obstacles
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let cover: Vec<EllipseRecord> = scenario
                    .homotopy_ellipses
                    .iter()
                    .zip(&scenario.ellipse_owner)
                    .filter(|(_, &k)| k == i)
                    .map(|(e, _)| EllipseRecord::from(e))
                    .collect();
                ObstacleRecord {
                    name: o.polygon.name().to_string(),
                    polygon: o.polygon.vertices().to_vec(),
                    ellipse: cover.first().cloned().unwrap_or_default(),
                    ellipses: if cover.len() > 1 { cover } else { vec![] },
                    motion: o.motion.clone(),
                    appears_at: o.appears_at,
                }
            })
            .collect(),
        barrier_ellipses: scenario
            .barrier_frames
            .first()
            .and_then(|f| f.first())
            .map(|es| {
                es.iter()
                    .zip(&scenario.ellipse_owner)
                    .filter(|(_, &i)| world.obstacles.get(i).is_some_and(|o| o.is_map()))
                    .map(|(b, _)| EllipseRecord::from(&b.ellipse))
                    .collect()
            })
            .unwrap_or_default(),
    }
}
