//! The closed loop (SPEC §5, the paper's Algorithm 1):
//!
//! ```text
//! while P(b_t, r, x_g) ≤ w_th and t < T_max:
//!     u_t ← π(b_t, obstacles over the horizon, K, x_g)     # first control of the plan
//!     x_{t+1} = f(x_t, u_t) + G w_t √dt;  z_{t+1} = h(x_{t+1}) + v_{t+1}
//!     b_{t+1} ← τ(b_t, u_t, z_{t+1})
//! ```
//!
//! Random streams: one ChaCha8 generator per purpose, all from the run's seed
//! (`set_stream`: 0 prior, 1 process noise, 2 sensor noise, 3 filter, 4 obstacle tracker
//! measurements, 5 injected faults), so the same scenario and seed give the same run bit for bit, and changing
//! e.g. the particle count does not change the true system's noise.
//!
//! Moving or appearing obstacles (`World::is_dynamic`): each step the [`Tracker`] measures
//! every present one at the current time `t'` and its predictions give the barrier frames
//! `[ball][t][i]` for the times `t' + t·dt`, `t = 0..K−1` (frame `t − 1` prices the segment
//! `(x̂_{t−1}, x̂_t)`, the paper's `cost_obst(x̂_{t−1}, x̂_t, t − 1)`). The homotopy explorer is
//! not used once anything moves (the paper: little can be said about classes there); the
//! warm start (kept across changed predictions) and the straight line are the candidates.
//! Collisions are judged against the true polygons at the true time.

use super::baseline::{ControllerKind, LoopVariant, RunBelief, ShortestPathController};
use super::faults::Faults;
use super::record::{
    EllipseRecord, FilterRecord, ObstacleRecord, RunRecord, RunSummary, StepPlan, StepRecord,
    StopReason, TimeStats, WorldRecord,
};
use crate::belief::{inconsistency_chi2, Particles, UpdateOptions};
use crate::geometry::Ellipse;
use crate::model::{MotionModel, Sensor};
use crate::planner::{candidate_paths, BarrierEllipse, PlanRequest, PlanStatus, Planner};
use crate::scenario::Scenario;
use crate::world::{true_polygons, Tracker, World};
use crate::{Error, Result};
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Consecutive steps whose plan failed numerically before the run gives up.
const MAX_CONSECUTIVE_PLANNER_FAILURES: usize = 5;

/// Random stream indices of a run.
pub(super) const STREAM_PRIOR: u64 = 0;
pub(super) const STREAM_PROCESS: u64 = 1;
pub(super) const STREAM_SENSOR: u64 = 2;
pub(super) const STREAM_FILTER: u64 = 3;
pub(super) const STREAM_TRACKER: u64 = 4;
const STREAM_FAULTS: u64 = 5;

pub(super) fn stream(seed: u64, s: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(s);
    r
}

/// The initial particles of a run with `seed`: the prior sampled from its own random stream,
/// so `slap plan` and the first step of `slap run` see the same belief.
///
/// # Errors
/// As [`crate::belief::InitialBelief::sample`].
pub fn initial_particles(scenario: &Scenario, seed: u64) -> Result<Particles> {
    let mut rng = stream(seed, STREAM_PRIOR);
    scenario
        .belief
        .initial
        .sample(scenario.belief.particles, &mut rng)
}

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

/// A simulated reading at the true state: `z = h(x) + v`, `v ~ N(0, diag σ²(x))`, and which
/// readings exist (`max_range`). Bearings are wrapped.
pub fn sense(sensor: &dyn Sensor, x: &[f64], rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<bool>) {
    let (z, mask, _) = sense_with_std(sensor, x, rng);
    (z, mask)
}

/// [`sense`] that also returns the noise standard deviations `σ(x)` it used.
fn sense_with_std(
    sensor: &dyn Sensor,
    x: &[f64],
    rng: &mut ChaCha8Rng,
) -> (Vec<f64>, Vec<bool>, Vec<f64>) {
    let nz = sensor.dim_z();
    let mut z = vec![0.0; nz];
    sensor.observe(x, &mut z);
    let mut std = vec![0.0; nz];
    sensor.noise_std(x, &mut std);
    let mut mask = vec![true; nz];
    sensor.visible(x, &mut mask);
    for (v, s) in z.iter_mut().zip(&std) {
        let e: f64 = StandardNormal.sample(rng);
        *v += s * e;
    }
    // `residual(z, 0)` wraps the angular components and leaves the others as they are.
    let zero = vec![0.0; nz];
    let mut wrapped = vec![0.0; nz];
    sensor.residual(&z, &zero, &mut wrapped);
    (wrapped, mask, std)
}

/// `Err(`[`Error::NonFinite`]`)` naming `quantity`, the component and `step` for the first
/// NaN or infinite entry of `values` (the closed loop's guards: a broken model or sensor is
/// caught where its value arises, never written into `run.json`).
pub(super) fn check_finite(quantity: &str, step: usize, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(k) => Err(Error::NonFinite {
            quantity: format!("{quantity} (component {k})"),
            step,
            value: values[k],
        }),
        None => Ok(()),
    }
}

/// A filter error with the loop's step filled in (the filter reports step 0).
pub(super) fn at_step(e: Error, step: usize) -> Error {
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

pub(super) fn subsample(p: &Particles, max: usize) -> Vec<Vec<f64>> {
    let stride = p.len().div_ceil(max.max(1)).max(1);
    (0..p.len())
        .step_by(stride)
        .map(|i| p.state(i).to_vec())
        .collect()
}

/// Smallest horizon that can reach the goal from `x` under saturation (with 10% slack).
pub(super) fn needed_horizon(model: &dyn MotionModel, x: &[f64], goal: &[f64], dt: f64) -> usize {
    match model.max_planar_speed() {
        Some(v) if v > 0.0 => {
            let d = (goal[0] - x[0]).hypot(goal[1] - x[1]);
            ((d / (v * dt)) * 1.1).ceil() as usize + 1
        }
        _ => 1,
    }
}

/// The first obstacle one of whose predicted barrier ellipses (for any body ball) at time
/// `time` (s) contains the goal position, by name. Map obstacles never do (validated).
/// Ellipse `j` of `rest[ball]` belongs to obstacle `owner[j]`.
fn goal_blocker(
    world: &World,
    tracker: &Tracker,
    rest: &[Vec<BarrierEllipse>],
    owner: &[usize],
    goal: [f64; 2],
    time: f64,
) -> Option<String> {
    let g = nalgebra::Vector2::new(goal[0], goal[1]);
    world.obstacles.iter().enumerate().find_map(|(i, o)| {
        let p = tracker.tracks.get(i)?.as_ref()?.predict(time);
        let c = o.polygon.centroid();
        rest.iter()
            .flat_map(|ball| ball.iter().zip(owner))
            .filter(|(_, &k)| k == i)
            .any(|(e, _)| e.moved(c, p.centre, p.angle).ellipse.value(&g) <= 1.0)
            .then(|| o.polygon.name().to_string())
    })
}

/// The ellipses the homotopy explorer plans around at time `now` (s) in a world whose
/// obstacles do not move but may appear: the map obstacles' covers as written and the
/// tracked ones' at their estimated pose (ellipse `j` of `rest` belongs to obstacle
/// `owner[j]`).
fn present_homotopy_ellipses(
    world: &World,
    tracker: &Tracker,
    rest: &[Ellipse],
    owner: &[usize],
    now: f64,
) -> Vec<Ellipse> {
    rest.iter()
        .zip(owner)
        .filter_map(|(e, &i)| {
            let o = world.obstacles.get(i)?;
            if o.is_map() {
                return Some(*e);
            }
            let p = tracker.tracks.get(i)?.as_ref()?.predict(now);
            let c = o.polygon.centroid();
            let moved = BarrierEllipse {
                ellipse: *e,
                axis_points: vec![],
            }
            .moved(c, p.centre, p.angle);
            Some(moved.ellipse)
        })
        .collect()
}

/// Runs the paper's closed loop of `scenario` with `seed` ([`run_variant`] with the default
/// variant).
///
/// # Errors
/// As [`run_variant`].
pub fn run(scenario: &Scenario, seed: u64) -> Result<RunRecord> {
    run_variant(scenario, seed, LoopVariant::default())
}

/// Runs the closed loop of `scenario` with `seed`, with the controller and the belief of
/// `variant` (the baselines of `docs/evaluation.md`).
///
/// Planner failures inside the loop end the run with [`StopReason::PlannerError`] and keep
/// the record so far; so does a NaN or infinity in the estimate, the control, the true state
/// after the model's step, a simulated reading or its noise σ, the tracker or the filter
/// (the message is [`Error::NonFinite`]'s, naming the quantity and the step, and no
/// non-finite value is recorded); a plan that finds no collision-free candidate makes the robot stop
/// (zero control) for that step, recorded as an event.
///
/// # Errors
/// Only for failures before the loop starts (sampling the prior, filter settings).
pub fn run_variant(scenario: &Scenario, seed: u64, variant: LoopVariant) -> Result<RunRecord> {
    let model = scenario.robot.model.as_ref();
    let sensor = scenario.sensor.as_ref();
    let dt = scenario.dt;
    let nu = model.control_dim();
    let mut rng_process = stream(seed, STREAM_PROCESS);
    let mut rng_sensor = stream(seed, STREAM_SENSOR);
    let mut rng_filter = stream(seed, STREAM_FILTER);
    let mut rng_tracker = stream(seed, STREAM_TRACKER);
    let mut faults = Faults::new(&scenario.faults, stream(seed, STREAM_FAULTS));
    let world = &scenario.world;
    let dynamic = world.is_dynamic();
    let moving = world.obstacles.iter().any(|o| !o.motion.is_static());
    let mut tracker = Tracker::new(scenario.tracker, world.obstacles.len());
    let owner = scenario.ellipse_owner.as_slice();
    // Ellipses of every obstacle as written, per ball: the tracker moves them frame by frame.
    let rest: Vec<Vec<BarrierEllipse>> = scenario
        .barrier_frames
        .iter()
        .map(|f| f.first().cloned().unwrap_or_default())
        .collect();
    let mut goal_blocked_steps = 0;
    let mut belief = RunBelief::new(scenario, seed, variant.belief)?;
    let mut shortest =
        (variant.controller == ControllerKind::ShortestPath).then(ShortestPathController::default);
    let mut planner = Planner::new(scenario.planner.clone());
    let goal = &scenario.goal;
    let goal_xy = [goal.state[0], goal.state[1]];
    let mut x = scenario.robot.start.clone();
    let mut steps: Vec<StepRecord> = Vec::new();
    let mut plan_times = Vec::new();
    let (mut effort, mut path_length, mut collisions, mut depletions, mut unconverged) =
        (0.0, 0.0, 0, 0, 0);
    let mut stop = StopReason::MaxSteps;
    let mut injections = 0;
    let mut t = 0;
    let mut last_failed = false;
    let mut numerical_failures = 0;
    loop {
        let x_hat = belief.estimate(model, scenario.belief.estimator);
        let p_goal = belief.goal_probability(goal_xy, goal.radius);
        let mut rec = StepRecord {
            step: t,
            time: t as f64 * dt,
            true_state: x.clone(),
            estimate: x_hat.clone(),
            particles: belief.pictures(model, scenario.max_output_particles),
            position_variance: belief.position_variance(model),
            goal_probability: p_goal,
            plan: None,
            control: None,
            collision: false,
            filter: None,
            events: Vec::new(),
            obstacles: Vec::new(),
            tracked_centres: Vec::new(),
        };
        let now = rec.time;
        let mut appeared = false;
        if dynamic {
            let mut z = tracker.measure(&world.obstacles, now, &mut rng_tracker);
            faults.drop_tracks(t, &mut z, &mut rec.events);
            for i in tracker.update(now, &z) {
                appeared = true;
                rec.events.push(format!(
                    "obstacle `{}` seen: tracked from now on",
                    world.obstacles[i].polygon.name()
                ));
            }
            rec.obstacles = true_polygons(&world.obstacles, now);
            if let Some((i, what, value)) = tracker.first_non_finite() {
                stop = StopReason::PlannerError {
                    message: Error::NonFinite {
                        quantity: format!(
                            "tracker {what} of obstacle `{}`",
                            world.obstacles[i].polygon.name()
                        ),
                        step: t,
                        value,
                    }
                    .to_string(),
                };
                steps.push(rec);
                break;
            }
            rec.tracked_centres = tracker.centres();
        }
        if let Err(e) = check_finite("state estimate", t, &x_hat) {
            stop = StopReason::PlannerError {
                message: e.to_string(),
            };
            // Keep the NaN out of the record: the previous step is the last one recorded.
            if steps.is_empty() {
                steps.push(rec);
            }
            break;
        }
        if p_goal > goal.probability {
            stop = StopReason::GoalProbabilityReached;
            steps.push(rec);
            break;
        }
        if t >= scenario.max_steps {
            steps.push(rec);
            break;
        }
        // Plan.
        let s0 = belief.second_moment_about(&x_hat, model);
        let mut k = scenario.planner.horizon_at(t);
        let need = needed_horizon(model, &x_hat, &goal.state, dt);
        if need > k {
            rec.events.push(format!(
                "horizon extended from {k} to {need}: the estimate moved out of reach"
            ));
            k = need;
        }
        // The goal inside a predicted ellipse at the end of the horizon: no plan can end
        // there, so hold position and wait for it to clear (SPEC §5).
        // The goal inside a predicted ellipse at the end of the horizon: no plan can end
        // there, so hold position and wait for it to clear (SPEC §5).
        let end = now + k.saturating_sub(1) as f64 * dt;
        let blocker = if dynamic {
            goal_blocker(world, &tracker, &rest, owner, goal_xy, end)
        } else {
            None
        };
        let u: Vec<f64> = if let Some(name) = blocker {
            rec.events.push(format!(
                "goal blocked by obstacle `{name}` at t = {end:.2} s: holding position"
            ));
            goal_blocked_steps += 1;
            vec![0.0; nu]
        } else if let Some(sp) = shortest.as_mut() {
            let t0 = std::time::Instant::now();
            let ellipses =
                present_homotopy_ellipses(world, &tracker, &scenario.homotopy_ellipses, owner, now);
            let step = sp.step(model, &x_hat, goal_xy, &ellipses, dt);
            let ms = t0.elapsed().as_secs_f64() * 1e3;
            plan_times.push(ms);
            rec.events.extend(step.event.clone());
            rec.plan = Some(step.record(&x_hat, dt, ms, model.max_planar_speed()));
            step.control
        } else {
            let frames_now = if dynamic {
                tracker.barrier_frames(&world.obstacles, owner, &rest, now, k, dt)
            } else {
                Vec::new()
            };
            let obstacles: &[Vec<Vec<BarrierEllipse>>] = if dynamic {
                &frames_now
            } else {
                &scenario.barrier_frames
            };
            // Homotopy classes: explored at the start, every `homotopy_every` steps, after a
            // failed plan and when an obstacle appears; in between the warm start alone is
            // optimised. Not used once obstacles move.
            let explore = !scenario.homotopy_ellipses.is_empty()
                && !moving
                && (t % scenario.planner.homotopy_every.max(1) == 0 || last_failed || appeared);
            let paths = if explore {
                let present;
                let ellipses: &[Ellipse] = if dynamic {
                    present = present_homotopy_ellipses(
                        world,
                        &tracker,
                        &scenario.homotopy_ellipses,
                        owner,
                        now,
                    );
                    &present
                } else {
                    &scenario.homotopy_ellipses
                };
                let (paths, why) = candidate_paths(
                    [x_hat[0], x_hat[1]],
                    goal_xy,
                    ellipses,
                    scenario.planner.homotopy_classes,
                );
                if let Some(why) = why {
                    rec.events.push(why);
                }
                paths
            } else {
                vec![]
            };
            let req = PlanRequest {
                model,
                sensor,
                dt,
                horizon: k,
                x_hat: &x_hat,
                s0: &s0,
                goal: &goal.state,
                balls: &scenario.robot.balls,
                obstacles,
                paths: &paths,
            };
            let result = match faults.planner_failure(t) {
                Some(e) => Err(e),
                None => planner.plan(&req),
            };
            let plan = match result {
                Ok(p) => {
                    numerical_failures = 0;
                    Some(p)
                }
                // A numerical failure of every candidate: stop for this step (safe fallback),
                // forget the warm start and explore again next step; give up after a few in a row.
                Err(e @ (Error::NonFinite { .. } | Error::Solver(_)))
                    if numerical_failures < MAX_CONSECUTIVE_PLANNER_FAILURES =>
                {
                    numerical_failures += 1;
                    rec.events
                        .push(format!("planner failed ({e}): safe fallback, zero control"));
                    planner.reset();
                    last_failed = true;
                    unconverged += 1;
                    None
                }
                Err(e) => {
                    stop = StopReason::PlannerError {
                        message: format!("step {t}: {e}"),
                    };
                    steps.push(rec);
                    break;
                }
            };
            let u: Vec<f64> = match &plan {
                None => vec![0.0; nu],
                Some(plan) => {
                    plan_times.push(plan.plan_time_ms);
                    let best = plan.best();
                    for f in &plan.failures {
                        rec.events.push(format!("ruled out: {f}"));
                    }
                    last_failed = matches!(
                        plan.status,
                        PlanStatus::NoCollisionFreePlan | PlanStatus::GoalNotReached
                    );
                    let u = match plan.status {
                        PlanStatus::NoCollisionFreePlan => {
                            rec.events
                                .push("no collision-free plan: safe fallback, zero control".into());
                            planner.reset();
                            vec![0.0; nu]
                        }
                        _ => plan.first_control().to_vec(),
                    };
                    if plan.status != PlanStatus::Converged {
                        unconverged += 1;
                        rec.events.push(format!("plan status {:?}", plan.status));
                    }
                    rec.plan = Some(StepPlan {
                        horizon: k,
                        status: plan.status,
                        trajectory: best.trajectory.clone(),
                        cost: best.cost,
                        chosen: best.label.clone(),
                        candidates: plan.candidates.len(),
                        iterations: best.solve.inner_iterations,
                        plan_time_ms: plan.plan_time_ms,
                        terminal_residual: best.solve.terminal_residual,
                    });
                    u
                }
            };
            u
        };
        effort += u
            .iter()
            .zip(&scenario.planner.effort_weight)
            .map(|(v, w)| w * v * v)
            .sum::<f64>();
        // Apply, observe, filter; a non-finite control, state, reading or noise σ ends the run.
        let mut x_next = Vec::new();
        let guard = check_finite("control", t, &u).and_then(|()| {
            x_next = true_step(model, &x, &u, dt, &mut rng_process);
            check_finite("true state after the motion model's step", t, &x_next)
        });
        if let Err(e) = guard {
            stop = StopReason::PlannerError {
                message: e.to_string(),
            };
            steps.push(rec);
            break;
        }
        rec.collision =
            world.motion_collides(&scenario.robot.footprint, model, &x, &x_next, now, dt);
        path_length += (x_next[0] - x[0]).hypot(x_next[1] - x[1]);
        faults.kidnap(t, model, &mut x_next, &mut rec.events);
        let (mut z, mut mask, std) = sense_with_std(sensor, &x_next, &mut rng_sensor);
        let visible = |v: &[f64]| -> Vec<f64> {
            v.iter()
                .zip(&mask)
                .map(|(v, m)| if *m { *v } else { 0.0 })
                .collect()
        };
        let guard = check_finite("sensor noise std", t, &visible(&std))
            .and_then(|()| check_finite("simulated reading", t, &visible(&z)));
        if let Err(e) = guard {
            stop = StopReason::PlannerError {
                message: e.to_string(),
            };
            rec.control = Some(u);
            steps.push(rec);
            x = x_next;
            break;
        }
        faults.corrupt_reading(t, &mut z, &mut mask, &mut rec.events);
        let options = UpdateOptions {
            force_depletion: faults.force_depletion(t, &mut rec.events),
        };
        match belief.update(model, sensor, &u, dt, &z, &mask, options, &mut rng_filter) {
            Ok(None) => {}
            Ok(Some(rep)) => {
                if rep.depleted {
                    depletions += 1;
                    rec.events.push(if scenario.belief.filter.roughening > 0.0 {
                        "filter depleted: every likelihood underflowed, predicted particles roughened"
                            .into()
                    } else {
                        "filter depleted: every likelihood underflowed, predicted particles kept"
                            .into()
                    });
                }
                if rep.injected > 0 {
                    injections += 1;
                    rec.events.push(format!(
                        "filter: no particle explains the reading (best χ² {:.1} > {:.1}): \
                         {} particles injected",
                        rep.min_chi2,
                        inconsistency_chi2(mask.iter().filter(|m| **m).count()),
                        rep.injected
                    ));
                }
                rec.filter = Some(FilterRecord {
                    ess: rep.ess_before_resample,
                    resampled: rep.resampled,
                    depleted: rep.depleted,
                    injected: rep.injected,
                });
            }
            Err(e) => {
                stop = StopReason::PlannerError {
                    message: format!("step {t}: filter: {}", at_step(e, t)),
                };
                rec.control = Some(u);
                steps.push(rec);
                x = x_next;
                break;
            }
        }
        if rec.collision {
            collisions += 1;
        }
        rec.control = Some(u);
        steps.push(rec);
        x = x_next;
        t += 1;
    }
    if stop == StopReason::MaxSteps && dynamic {
        if let Some(obstacle) = goal_blocker(world, &tracker, &rest, owner, goal_xy, t as f64 * dt)
        {
            stop = StopReason::GoalBlocked { obstacle };
        }
    }
    let last = steps
        .last()
        .ok_or_else(|| Error::InvalidInput("empty run".into()))?;
    let final_error =
        (last.true_state[0] - last.estimate[0]).hypot(last.true_state[1] - last.estimate[1]);
    let final_in_goal = (x[0] - goal_xy[0]).hypot(x[1] - goal_xy[1]) <= goal.radius;
    let summary = RunSummary {
        success: stop == StopReason::GoalProbabilityReached && final_in_goal,
        steps: t,
        collisions,
        final_error,
        final_in_goal,
        final_goal_probability: last.goal_probability,
        path_length,
        effort,
        plan_time_ms: TimeStats::of(&plan_times),
        depletions,
        injections,
        unconverged_plans: unconverged,
        goal_blocked_steps,
        faults: faults.counts(),
        stop_reason: stop,
    };
    Ok(RunRecord {
        scenario: scenario.name.clone(),
        model: model.name().to_string(),
        seed,
        dt,
        version: env!("CARGO_PKG_VERSION").to_string(),
        summary,
        world: WorldRecord {
            landmarks: scenario.landmarks.clone(),
            goal: goal.state.clone(),
            goal_radius: goal.radius,
            footprint: scenario.robot.footprint,
            obstacles: scenario
                .world
                .obstacles
                .iter()
                .enumerate()
                .map(|(i, o)| {
                    let cover: Vec<EllipseRecord> = scenario
                        .homotopy_ellipses
                        .iter()
                        .zip(owner)
                        .filter(|(_, &k)| k == i)
                        .map(|(e, _)| EllipseRecord::from(e))
                        .collect();
                    ObstacleRecord {
                        name: o.polygon.name().to_string(),
                        polygon: o.polygon.vertices().to_vec(),
                        ellipse: cover[0].clone(),
                        ellipses: if cover.len() > 1 { cover } else { vec![] },
                        motion: o.motion.clone(),
                        appears_at: o.appears_at,
                    }
                })
                .collect(),
            barrier_ellipses: rest
                .first()
                .map(|es| {
                    es.iter()
                        .zip(owner)
                        .filter(|(_, &i)| world.obstacles[i].is_map())
                        .map(|(b, _)| EllipseRecord::from(&b.ellipse))
                        .collect()
                })
                .unwrap_or_default(),
        },
        steps,
    })
}
