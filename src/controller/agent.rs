//! The paper's agent: particle belief, planner with its warm start, obstacle tracker and the
//! homotopy schedule, built from a scenario — never from the true state.

use super::belief::{Belief, BeliefKind};
use super::decision::{Decision, Hold, Observed, PlanSummary, Status};
use super::detour::{self, Detour, Next, NoDetour};
use super::shortest::ShortestPathController;
use super::streams::{stream, STREAM_FILTER};
use super::Agent;
use crate::belief::{inconsistency_chi2, Particles, UpdateOptions};
use crate::geometry::Ellipse;
use crate::model::{MotionModel, Sensor};
use crate::planner::{
    ball_centre_at, body_in_ellipses, candidate_paths, candidate_paths_until,
    disambiguation_waypoints, find_modes, BarrierEllipse, InitialPath, ModeAware, Obstacles, Plan,
    PlanRequest, PlanStatus, Planner, CLOUD_GUARD_SHARE,
};
use crate::scenario::Scenario;
use crate::world::{Measurement, Tracker};
use crate::{Error, Result};
use nalgebra::DMatrix;
use rand_chacha::ChaCha8Rng;
use std::borrow::Cow;
use std::sync::{Arc, OnceLock};

/// Disambiguation waypoints offered as candidates per plan ([`PolicyKind::ModeAware`]).
const WAYPOINT_CANDIDATES: usize = 2;

/// With a plan budget, a scheduled homotopy exploration next to a warm start is postponed
/// while the last one took more than this share of the budget, and an exploration stops
/// its enumeration (with the classes found so far) once it would use more than this share
/// of what is left of the budget (`docs/realtime.md`).
pub const EXPLORE_BUDGET_SHARE: f64 = 0.5;

/// With a plan budget, the share of it a plan at a belief-margin level above zero may use
/// (`planner.margin`, `docs/barrier.md`): when that plan finds no collision-free trajectory,
/// the step is planned again at once with no margin (the paper's barrier), in what is left
/// of the budget, so the margin never takes the time the plan without it needs.
pub const MARGIN_BUDGET_SHARE: f64 = 0.5;

/// Consecutive steps whose plan failed numerically before the controller gives up.
pub const MAX_CONSECUTIVE_PLANNER_FAILURES: usize = 5;

/// A rise of the goal probability by less than this, while the estimate is parked at the
/// goal, does not count as progress ([`Status::Uncertain`]).
pub const GOAL_PROGRESS: f64 = 0.01;

/// The estimate counts as parked at the goal within this many goal radii of it.
pub const PARKED_RADII: f64 = 2.0;

/// On the way to the goal, a localisation detour is considered again every this many
/// steps ([`detour`]: along the current plan from the belief then).
pub const EN_ROUTE_EVERY: usize = 10;

/// Steps parked at the goal without progress before the goal is reported uncertain
/// ([`Status::Uncertain`]): this many times `planner.max_held_steps`.
pub const PARKED_PATIENCE: usize = 2;

/// Parked at the goal, a localisation detour is considered once the goal probability has
/// not risen for `1 / DETOUR_PATIENCE_DIVISOR` of the steps after which the goal is
/// reported uncertain ([`detour`]).
pub const DETOUR_PATIENCE_DIVISOR: usize = 4;

/// The cloud guard's progress (`planner.cloud_guard`): the estimate must come this much (m)
/// nearer the plan's aim (the goal, or a detour point) than it has been since the aim was
/// set, or the steps the guard scaled or replaced the plan's control count towards the
/// verdict that the belief is too wide to move on ([`Status::Unreachable`] after
/// [`CLOUD_PATIENCE`]` × planner.max_held_steps` of them).
pub const CLOUD_PROGRESS: f64 = 0.1;

/// Steps the cloud guard may scale or replace the plan's control without progress
/// ([`CLOUD_PROGRESS`]) before the robot is reported unable to go on: this many times
/// `planner.max_held_steps` (the parked verdict's [`PARKED_PATIENCE`]).
pub const CLOUD_PATIENCE: usize = 2;

/// While the estimate is parked at the goal: the best goal probability and the steps since
/// it last rose by [`GOAL_PROGRESS`].
#[derive(Debug, Clone, Copy, Default)]
struct Parked {
    best: f64,
    since_best: usize,
    /// Steps parked in all.
    steps: usize,
}

/// The cloud guard's progress towards the plan's aim ([`Controller::watch_cloud_progress`]):
/// the aim, the nearest the estimate has come to it (by steps of [`CLOUD_PROGRESS`]), and
/// the steps since then on which the guard scaled or replaced the plan's control.
#[derive(Debug, Clone, Copy)]
struct CloudProgress {
    aim: [f64; 2],
    nearest: f64,
    turned: usize,
}

/// When a localisation detour is considered ([`detour::plan`]).
#[derive(Debug, Clone, Copy)]
enum DetourCheck<'a> {
    /// After the first usable plan: the goal is forecast along its positions.
    FirstPlan(&'a [[f64; 2]]),
    /// On the way, every [`EN_ROUTE_EVERY`] steps: the goal is forecast along the current
    /// plan's positions from the belief now.
    EnRoute(&'a [[f64; 2]]),
    /// Parked at the goal for a while: the goal is forecast staying there.
    Parked,
    /// Parked at the goal, the goal probability stopped rising.
    Stagnated,
}

/// Who picks the control.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PolicyKind {
    /// The paper's planner `π` (SPEC §3, §5).
    #[default]
    Planner,
    /// Shortest visibility path and a lookahead tracking controller on the estimate
    /// (the `shortest-path` baseline).
    ShortestPath,
    /// The paper's planner with the mode-aware information term on a multi-modal particle
    /// belief ([`crate::planner::ModeAware`]: per-mode information and disambiguation, with
    /// waypoint candidates); the paper's cost otherwise.
    ModeAware,
}

/// A controller variant: the default is the paper's agent. The evaluation's baselines
/// (`docs/evaluation.md`) change one part each (`no-info` is the paper's agent with
/// `planner.info_weight = 0`, set on the scenario).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Variant {
    /// Who picks the control.
    pub policy: PolicyKind,
    /// Which belief is kept.
    pub belief: BeliefKind,
}

/// Faults injected on the agent's side, for tests and the `[faults]` of a scenario: a
/// planner failure replaces the next plan, a forced depletion the next filter update.
#[derive(Debug, Default)]
struct Injected {
    planner_failure: Option<Error>,
    depletion: bool,
}

/// The agent of the closed loop (SPEC §5): it decides the control from its belief
/// ([`Controller::act`]), updates the belief with the control applied and the readings
/// received ([`Controller::observe`]) and tracks moving obstacles from their detections
/// ([`Controller::observe_obstacles`]). It never sees the true state: a simulation
/// ([`crate::sim::simulate`]) and a real robot drive it the same way.
///
/// ```
/// use slap::controller::{Agent, Controller};
/// use slap::model::Readings;
///
/// let scenario = slap::scenario::load(std::path::Path::new("scenarios/convex.toml"))?;
/// let mut ctl = Controller::new(&scenario, 7)?;
/// let decision = ctl.act(0.0)?;                   // plan from the prior, first control
/// assert_eq!(decision.control.len(), 2);
/// // … apply it on the robot for dt seconds, read the sensor …
/// let readings = Readings::none(scenario.sensor.dim_z()); // nothing seen this step
/// ctl.observe(&decision.control, &readings)?;
/// assert!(ctl.goal_probability() < scenario.goal.probability);
/// # Ok::<(), slap::Error>(())
/// ```
pub struct Controller {
    model: Arc<dyn MotionModel>,
    sensor: Arc<dyn Sensor>,
    scenario: Arc<Scenario>,
    variant: Variant,
    belief: Belief,
    /// `x̂` of `belief`, computed at the first call after each update: the loop asks for it
    /// several times per step (the goal-certainty watch, the simulator's record, the next
    /// plan), and on particles with the MAP estimator each call is a kernel density
    /// estimate. Emptied before every update of `belief`, its only mutation.
    estimate_cache: OnceLock<Vec<f64>>,
    planner: Planner,
    shortest: Option<ShortestPathController>,
    tracker: Tracker,
    /// Barrier ellipses of every obstacle at rest, per belief-margin level and ball
    /// (`[level][ball][j]`): the tracker moves them.
    rest: Vec<Vec<Vec<BarrierEllipse>>>,
    /// The belief-margin level of the last plan (`planner.margin`).
    margin_level: usize,
    /// The largest margin level allowed until the next exploration step (lowered to 0 when
    /// a step found no collision-free plan with the margin).
    margin_cap: usize,
    rng_filter: ChaCha8Rng,
    /// Decisions made so far (the step index of the next one, in a simulation).
    steps: usize,
    last_failed: bool,
    appeared: bool,
    /// Per obstacle: whether its track was predicted along an arc after the last update
    /// (the IMM's turn model; for the events that say when that changes).
    turning: Vec<bool>,
    /// Wall time of the last homotopy exploration (ms), to keep scheduled explorations that
    /// do not fit out of a plan budget.
    explore_ms: f64,
    numerical_failures: usize,
    /// Consecutive decisions held still with no collision-free plan, and — once that reaches
    /// `planner.max_held_steps` in a world that cannot change — why.
    held_no_plan: usize,
    /// Consecutive steps the mode guard held the robot ([`mode_safe_share`] 0), and whether
    /// it has given up on the current multi-modal belief (re-armed once it is one mode).
    mode_held: usize,
    mode_guard_off: bool,
    /// Whether the last step's control parked the cloud at the goal
    /// ([`Controller::park_control`]; an event marks each start).
    parking_cloud: bool,
    /// The same for the cloud guard ([`cloud_safe_share`]; re-armed once a control passes it
    /// whole).
    cloud_held: usize,
    cloud_guard_off: bool,
    /// The cloud guard's progress ([`Controller::watch_cloud_progress`]).
    cloud_progress: Option<CloudProgress>,
    /// Why the robot cannot go on, and the steps that showed it (held in a row without a
    /// plan, or turned back by the cloud guard without progress).
    stuck: Option<(usize, String)>,
    /// The estimate parked at the goal (`None`: away from it), and the verdict once the goal
    /// probability stopped rising there.
    parked: Option<Parked>,
    uncertain: Option<Status>,
    /// The goal probability before the last observation (the settled goal test,
    /// [`Goal::passed`](crate::scenario::Goal::passed)); `None` before the first.
    previous_goal_probability: Option<f64>,
    /// The localisation detour under way, the detours made, and why none could be started
    /// (once one was refused).
    detour: Option<Detour>,
    detours_made: usize,
    no_detour: Option<String>,
    /// Landmarks whose detour point no plan could reach (not tried again).
    unreachable_landmarks: Vec<usize>,
    /// On a detour or back from one: the explorer's way (the horizon is cut to what is
    /// left of it, [`detour::remaining_factor`]).
    hurry: Option<Vec<[f64; 2]>>,
    /// The step to arrive by (`planner.arrival_slack`), fixed at the first plan.
    arrive_by: Option<usize>,
    /// Whether the plan's terminal state changed since the last decision (a detour began or
    /// ended): the homotopy classes are explored again.
    retargeted: bool,
    /// Whether the last decision held still because the goal was blocked.
    last_blocked: bool,
    /// Whether arrival is overdue and the horizon has been cut (announced once).
    overdue: bool,
    /// The last plan's horizon when it was extended (or cut on a detour's way): the next
    /// one is one step shorter while the goal stays in tight reach ([`Self::horizon`]).
    committed: Option<Committed>,
    /// The shortest path of the last exploration and the point it led to
    /// ([`Self::horizon`]: how much longer than the straight line what is left of it is).
    explored_way: Option<(Vec<[f64; 2]>, [f64; 2])>,
    /// Whether the first usable plan was checked for a localisation detour.
    first_plan_checked: bool,
    injected: Injected,
}

impl std::fmt::Debug for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("scenario", &self.scenario.name)
            .field("variant", &self.variant)
            .field("steps", &self.steps)
            .finish_non_exhaustive()
    }
}

impl Controller {
    /// The paper's agent for `scenario`, its prior sampled from `seed`'s prior stream.
    ///
    /// # Errors
    /// Sampling the prior; invalid filter settings.
    pub fn new(scenario: &Scenario, seed: u64) -> Result<Self> {
        Self::with_variant(scenario, seed, Variant::default())
    }

    /// A controller of `variant` (the evaluation's baselines).
    ///
    /// # Errors
    /// As [`Controller::new`].
    pub fn with_variant(scenario: &Scenario, seed: u64, variant: Variant) -> Result<Self> {
        let mut ctl = Self {
            model: scenario.robot.model.clone(),
            sensor: scenario.sensor.clone(),
            scenario: Arc::new(scenario.clone()),
            variant,
            belief: Belief::new(scenario, seed, variant.belief)?,
            estimate_cache: OnceLock::new(),
            planner: Planner::new(scenario.planner.clone()),
            shortest: (variant.policy == PolicyKind::ShortestPath)
                .then(ShortestPathController::default),
            tracker: Tracker::new(scenario.tracker, scenario.world.obstacles.len()),
            turning: vec![false; scenario.world.obstacles.len()],
            rest: (0..=scenario.margin_layers.len())
                .map(|level| {
                    scenario
                        .layer(level)
                        .barrier_frames
                        .iter()
                        .map(|f| f.first().cloned().unwrap_or_default())
                        .collect()
                })
                .collect(),
            margin_level: 0,
            margin_cap: usize::MAX,
            rng_filter: stream(seed, STREAM_FILTER),
            steps: 0,
            last_failed: false,
            appeared: false,
            explore_ms: 0.0,
            numerical_failures: 0,
            held_no_plan: 0,
            mode_held: 0,
            mode_guard_off: false,
            parking_cloud: false,
            cloud_held: 0,
            cloud_guard_off: false,
            cloud_progress: None,
            stuck: None,
            parked: None,
            uncertain: None,
            previous_goal_probability: None,
            detour: None,
            detours_made: 0,
            no_detour: None,
            unreachable_landmarks: Vec::new(),
            retargeted: false,
            hurry: None,
            arrive_by: None,
            last_blocked: false,
            overdue: false,
            committed: None,
            explored_way: None,
            first_plan_checked: false,
            injected: Injected::default(),
        };
        if scenario.planner.certainty_check {
            // Before the first step: a goal no belief can certify is not driven to.
            ctl.uncertain = crate::scenario::certify::out_of_reach(scenario).map(|(_, why)| {
                let p = ctl.goal_probability();
                Status::Uncertain {
                    goal_probability: p,
                    best_goal_probability: p,
                    steps: 0,
                    reason: format!(
                        "before the first step: {why}; the robot is not sent (planner.certainty_check)"
                    ),
                }
            });
        }
        Ok(ctl)
    }

    /// The scenario the controller was built from.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The belief `b_t`.
    pub fn belief_state(&self) -> &Belief {
        &self.belief
    }

    /// The obstacle tracker.
    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }

    /// The name of the first obstacle one of whose predicted barrier ellipses (for any body
    /// ball) contains the goal position at time `time` (s). Map obstacles never do
    /// (validated). Ellipse `j` of a ball's list belongs to obstacle `ellipse_owner[j]`.
    pub fn goal_blocker(&self, time: f64) -> Option<String> {
        let sc = &self.scenario;
        if !sc.world.is_dynamic() {
            return None;
        }
        let g = nalgebra::Vector2::new(sc.goal.state[0], sc.goal.state[1]);
        let owner = &sc.ellipse_owner;
        sc.world.obstacles.iter().enumerate().find_map(|(i, o)| {
            let p = self.tracker.tracks.get(i)?.as_ref()?.predict(time);
            let c = o.polygon.centroid();
            self.rest[0]
                .iter()
                .flat_map(|ball| ball.iter().zip(owner))
                .filter(|(_, &k)| k == i)
                .any(|(e, _)| e.moved(c, p.centre, p.angle).ellipse.value(&g) <= 1.0)
                .then(|| o.polygon.name().to_string())
        })
    }

    /// The ellipses the homotopy explorer plans around at time `now` (s) in a world whose
    /// obstacles may appear or move: the map obstacles' covers as written and the tracked
    /// static ones' at their estimated pose (ellipse `j` belongs to obstacle
    /// `ellipse_owner[j]`), at belief-margin level `level`. Moving obstacles are left out
    /// ([`Self::can_explore`]).
    fn present_homotopy_ellipses(&self, now: f64, level: usize) -> Vec<Ellipse> {
        let sc = &self.scenario;
        let layer = sc.layer(level);
        layer
            .homotopy_ellipses
            .iter()
            .zip(layer.ellipse_owner)
            .filter_map(|(e, &i)| {
                let o = sc.world.obstacles.get(i)?;
                if o.is_map() {
                    return Some(*e);
                }
                if !o.motion.is_static() {
                    return None;
                }
                let p = self.tracker.tracks.get(i)?.as_ref()?.predict(now);
                let c = o.polygon.centroid();
                let moved = BarrierEllipse::bare(*e).moved(c, p.centre, p.angle);
                Some(moved.ellipse)
            })
            .collect()
    }

    /// The horizon of the plan at step `t` from `x_hat`: the schedule's, extended when the
    /// estimate moved out of reach, and cut to the shortest one that can reach the goal once
    /// arrival is overdue ([`arrival_overdue`]): a schedule that never gets shorter lets the
    /// information term postpone the arrival at every replan (each plan moves little now and
    /// much at its end), and the robot creeps towards the goal until `max_steps`. The
    /// shortest is the tight reach ([`tight_horizon`] along the way), without the slack of
    /// [`needed_horizon`]: a step of slack at every replan is a step the plan can linger.
    ///
    /// An extended horizon is a commitment, as the shrinking schedule is: the next one is
    /// one step shorter (or the reach with slack, if that is shorter still) as long as the
    /// goal stays within [`tight_horizon`] of the estimate along what is left of the way
    /// ([`detour::remaining_factor`]), or, after a plan that reached the aim without
    /// collision, along the straight line, down to one step; only then is it extended
    /// again.
    /// Planned afresh at the reach with slack at every step, the information term spends
    /// the slack on the first steps each time, the estimate hardly moves, and the robot
    /// hovers short of the goal until `max_steps` (`convex-far-landmarks-s3-003`: 1.2 m short
    /// for 120 steps). For the same reason a committed horizon the estimate slipped out of
    /// (it fell back, or the plan lingered) after a plan that did not fail is extended to the
    /// tight reach (or the schedule's horizon, if longer), not to the reach with slack.
    ///
    /// The reach is the straight line's at the model's top speed, except after a plan that
    /// found no collision-free way: then it is the explorer's shortest way towards the aim
    /// at the speed the model has in every direction ([`MotionModel::sure_planar_speed`]),
    /// and stays so while that horizon is committed; on a detour's ways, what is left of
    /// the detour's way, at that speed after a failed plan too. A horizon that covers only the straight
    /// line cannot go around long walls or ellipses: the initial guess along the way does
    /// not fit under saturation and every plan enters an obstacle (`walls-s1-000`, stuck).
    fn horizon(&mut self, t: usize, x_hat: &[f64], events: &mut Vec<String>) -> usize {
        let sc = Arc::clone(&self.scenario);
        let mut k = sc.planner.horizon_at(t);
        // The arrival chosen (`planner.arrival_slack`): a step to arrive by, fixed at the
        // first plan from the straight line at top speed; the schedule is cut to what is
        // left of it.
        if let Some(slack) = sc.planner.arrival_slack {
            let cap = *self.arrive_by.get_or_insert_with(|| {
                let speed = self.model.max_planar_speed();
                let n = needed_horizon(speed, x_hat, &sc.goal.state, sc.dt, 1.0);
                let by = t + (n as f64 * slack).ceil() as usize;
                if by < t + k {
                    events.push(format!(
                        "arrival chosen: by step {by} (planner.arrival_slack {slack} × the straight line's {n} steps at top speed), the horizon cut from {k}"
                    ));
                }
                by
            });
            k = k.min(cap.saturating_sub(t).max(sc.planner.min_horizon));
        }
        let aim = self.aim();
        let here = [aim[0], aim[1]];
        // The way is longer than the straight line by `f`: on a detour's way, the
        // explorer's path there or back; after a plan that found no collision-free way, the
        // shortest path of the last exploration towards this aim, at a speed the model has in
        // every direction (a horizon that only covers the straight line at top speed cannot
        // go around: the initial guess along the way would not fit under saturation).
        let model = self.model.as_ref();
        let prior = self.committed.take().filter(|c| c.at == here);
        let failed = self.last_failed || prior.is_some_and(|c| c.around);
        let around = self.hurry.is_none() && failed;
        let x = [x_hat[0], x_hat[1]];
        let (f, speed) = match &self.hurry {
            // On a detour's way the way is the detour's; after a failed plan, at the speed
            // the model has in every direction, as off a detour.
            Some(way) => (
                detour::remaining_factor(way, x),
                if failed {
                    model.sure_planar_speed()
                } else {
                    model.max_planar_speed()
                },
            ),
            None if around => (
                self.explored_way
                    .as_ref()
                    .filter(|(_, at)| *at == here)
                    .map_or(1.0, |(way, _)| detour::remaining_factor(way, x)),
                model.sure_planar_speed(),
            ),
            None => (1.0, model.max_planar_speed()),
        };
        let need = needed_horizon(speed, x_hat, &aim, sc.dt, f);
        let straight_steps = tight_horizon(speed, x_hat, &aim, sc.dt);
        let tight = ((straight_steps as f64 * f).ceil() as usize).max(MIN_OVERDUE_HORIZON);
        // After a plan that reached the aim without collision, what is left of it needs
        // only the straight line's reach: the committed arrival counts down to 1. Asking
        // for the way's reach instead restarted the countdown short of the goal, and the
        // replans from there, each with slack, crept in (a tenth of the top speed for the
        // last 0.7 m on `walls-s2-001`'s way back from a detour).
        let reach = straight_steps.max(1);
        let kept = prior
            .map(|c| c.horizon.saturating_sub(1))
            .filter(|&h| h >= tight || (!self.last_failed && h >= reach));
        let commit = |horizon| {
            Some(Committed {
                horizon,
                at: here,
                around: failed,
            })
        };
        // A horizon extended earlier stays committed while it is longer than the schedule's.
        // When the estimate slipped out of a committed horizon's reach (it fell back, or
        // the plan lingered) after a plan that did not fail, the horizon is extended only
        // to the tight reach, without slack: slack granted afresh at every slip is what the
        // information term spends on the first steps, and the robot crept in
        // (`static-s3-005`: the last 0.4 m in 13 steps).
        let slipped = prior.is_some() && !failed;
        let extend_to = if slipped {
            tight.max(k).min(need)
        } else {
            need
        };
        let extended = match kept {
            _ if need > k => Some(kept.map_or(extend_to, |h| h.min(need))),
            Some(h) if h > k => Some(h),
            _ => None,
        };
        if let Some(h) = extended {
            if need > k && h > k {
                events.push(format!(
                    "horizon extended from {k} to {h}: the estimate moved out of reach"
                ));
            }
            self.committed = commit(h);
            return h;
        }
        // Once overdue, the tight reach too: with the reach's slack every replan could
        // linger a step and the arrival was put off step by step.
        let shortest = tight.min(k);
        // On a localisation detour, and back from one, the robot does not dawdle either: the
        // horizon is what the explorer's way takes at full speed, with slack, committed as an
        // extended one.
        if self.hurry.is_some() {
            let straight = needed_horizon(speed, x_hat, &aim, sc.dt, 1.0);
            let along = ((straight as f64 * f * detour::HORIZON_SLACK).ceil() as usize)
                .max(MIN_OVERDUE_HORIZON)
                .min(k);
            let h = kept.map_or(along, |h| h.min(along));
            self.committed = commit(h);
            return h;
        }
        if arrival_overdue(&sc.planner, t) && shortest < k {
            if !self.overdue {
                events.push(format!(
                    "arrival overdue (step {t}, planner.horizon {}): horizon cut from {k} to {shortest}, the shortest that reaches the goal, from now on",
                    sc.planner.horizon
                ));
            }
            self.overdue = true;
            return shortest;
        }
        k
    }

    /// After `planner.max_held_steps` consecutive steps without a collision-free plan, in a
    /// world where nothing moves and nothing is still to appear after `now`, the goal is
    /// reported unreachable (waiting cannot change anything), with what the free-space
    /// search from the estimate says.
    fn check_stuck(&mut self, now: f64, x_hat: &[f64]) {
        let sc = &self.scenario;
        let settled = sc
            .world
            .obstacles
            .iter()
            .all(|o| o.motion.is_static() && o.appears_at <= now);
        if self.stuck.is_some() || !settled || self.held_no_plan < sc.planner.max_held_steps {
            return;
        }
        let ellipses = self.present_homotopy_ellipses(now, 0);
        let aim = self.aim();
        let (paths, why) = candidate_paths([x_hat[0], x_hat[1]], [aim[0], aim[1]], &ellipses, 1);
        let n = self.held_no_plan;
        self.stuck = Some((n, match why {
            Some(why) if paths.is_empty() => {
                format!("no collision-free plan in {n} steps and no path in the free space from the estimate ({why})")
            }
            _ => format!(
                "no collision-free plan in {n} steps although the free space has a path from the estimate"
            ),
        }));
    }

    /// The plan's terminal state: the goal, or the detour point while on a localisation
    /// detour.
    fn aim(&self) -> Vec<f64> {
        match &self.detour {
            Some(d) => d.target.clone(),
            None => self.scenario.goal.state.clone(),
        }
    }

    /// After an observation: while the estimate is within [`PARKED_RADII`] goal radii of the goal (and
    /// not held by an obstacle on the goal), the goal probability must keep rising — by
    /// [`GOAL_PROGRESS`] within [`PARKED_PATIENCE`]` × planner.max_held_steps` steps —
    /// or the goal is reported uncertain ([`Status::Uncertain`]): the belief does not get
    /// narrower where the robot stands, so holding position until `max_steps` cannot pass
    /// the goal test. Before that — after a [`DETOUR_PATIENCE_DIVISOR`]-th of the patience
    /// without progress — the robot goes on a localisation detour ([`detour`]) when one can
    /// pay, up to `planner.localise_detours` times; notable changes are pushed to `events`.
    fn watch_goal_certainty(&mut self, events: &mut Vec<String>) {
        if self.uncertain.is_some() {
            return;
        }
        if self.detour.is_some() {
            self.watch_detour(events);
            return;
        }
        let sc = Arc::clone(&self.scenario);
        let g = &sc.goal;
        let x = self.estimate();
        let at_goal = (x[0] - g.state[0]).hypot(x[1] - g.state[1]) <= PARKED_RADII * g.radius;
        if !at_goal || self.last_blocked {
            self.parked = None;
            return;
        }
        let p = self.goal_probability();
        let parked = self.parked.get_or_insert(Parked {
            best: p,
            since_best: 0,
            steps: 0,
        });
        parked.steps += 1;
        if p >= parked.best + GOAL_PROGRESS {
            parked.best = p;
            parked.since_best = 0;
        } else {
            parked.since_best += 1;
        }
        let (since_best, steps) = (parked.since_best, parked.steps);
        // Without a landmark nothing can narrow the belief: waiting only spreads it (and a
        // robot parked on a wide belief next to a polygon drifts into it), so the verdict
        // comes after the detour check's share of the patience.
        let patience = PARKED_PATIENCE * sc.planner.max_held_steps.max(1);
        let patience = if sc.landmarks.is_empty() {
            (patience / DETOUR_PATIENCE_DIVISOR).max(1)
        } else {
            patience
        };
        let settle = (patience / DETOUR_PATIENCE_DIVISOR).max(1);
        // Once settled at the goal, the belief is forecast staying there: a goal probability
        // that only noise makes rise now and then (new highs keep resetting `since_best`)
        // never stagnates, though the belief there cannot pass the threshold.
        let check = if steps == settle {
            Some(DetourCheck::Parked)
        } else if since_best >= settle {
            Some(DetourCheck::Stagnated)
        } else {
            None
        };
        if let Some(check) = check.filter(|_| self.no_detour.is_none() && self.may_detour()) {
            match self.start_detour(&x, check) {
                Ok(event) => {
                    events.push(event);
                    return;
                }
                Err(NoDetour::Certified(p)) => events.push(format!(
                    "parked at the goal: the belief is forecast to reach a goal probability of {p:.3} here, no localisation detour"
                )),
                Err(why) => self.no_detour = Some(why.to_string()),
            }
        }
        if since_best >= patience {
            self.uncertain = self.uncertain_status();
        }
    }

    /// Whether a localisation detour may start: the paper's planner (not the shortest-path
    /// baseline) with an information term (`info_weight > 0`: without one the robot is not
    /// asked to seek information, and the `no-info` baseline stays the paper's), detours
    /// left.
    fn may_detour(&self) -> bool {
        let sc = &self.scenario;
        self.detour.is_none()
            && self.detours_made < sc.planner.localise_detours
            && sc.planner.info_weight > 0.0
            && self.variant.policy != PolicyKind::ShortestPath
    }

    /// Starts the best localisation detour from `x_hat` ([`detour::plan`]) after `check`:
    /// along the first plan's positions or staying at the goal the goal must not be
    /// certified; once the goal probability has stopped rising, only a detour is forecast.
    /// The event, or why none is made.
    fn start_detour(
        &mut self,
        x_hat: &[f64],
        check: DetourCheck<'_>,
    ) -> std::result::Result<String, NoDetour> {
        let here = [[x_hat[0], x_hat[1]]];
        let way = match check {
            DetourCheck::FirstPlan(way) | DetourCheck::EnRoute(way) => Some(way),
            DetourCheck::Parked => Some(&here[..]),
            DetourCheck::Stagnated => None,
        };
        let sc = Arc::clone(&self.scenario);
        let now = self.steps as f64 * sc.dt;
        let ellipses = self.present_homotopy_ellipses(now, 0);
        let p = self.goal_probability();
        let model = self.model.as_ref();
        let s0 = self.belief.second_moment_about(x_hat, model);
        let frames = self.level_frames(0, now, 1);
        let frames: &[Vec<Vec<BarrierEllipse>>] = &frames;
        let free = |at: [f64; 2]| {
            let mut x = sc.goal.state.clone();
            x[0] = at[0];
            x[1] = at[1];
            sc.robot.balls.iter().zip(frames).all(|(ball, f)| {
                let c = ball_centre_at(model, &x, ball);
                f.first()
                    .into_iter()
                    .flatten()
                    .all(|e| e.ellipse.value(&c) > detour::CLEARANCE)
            })
        };
        let d = detour::plan(&detour::Inputs {
            model,
            sensor: self.sensor.as_ref(),
            s0: &s0,
            way,
            dt: sc.dt,
            x_hat,
            goal: &sc.goal.state,
            radius: sc.goal.radius,
            probability: sc.goal.probability,
            margin: sc.planner.localise_margin,
            landmarks: &sc.landmarks,
            skip: &self.unreachable_landmarks,
            ellipses: &ellipses,
            free: &free,
            standoff: sc.modes.waypoint_standoff,
            steps_left: sc.max_steps.saturating_sub(self.steps),
        })?;
        let thr = sc.goal.probability;
        // On the way the belief still narrows as the robot nears the goal, and a forecast
        // near the threshold is within the forecast's own error: a detour is made only for a
        // plan forecast to miss the goal at least twice as often as allowed
        // (`p_plan < 2p − 1`). Without this rule, plans forecast at 0.898 < 0.9 and 0.845 <
        // 0.85 sent robots on detours 135 and 75 steps back, which then fell short.
        if let (DetourCheck::EnRoute(_), Some(w)) = (check, d.without) {
            if w >= 2.0 * thr - 1.0 {
                return Err(NoDetour::Certified(w));
            }
        }
        let why = match check {
            DetourCheck::Stagnated => {
                format!("the goal probability stopped rising at {p:.3} < {thr} parked at the goal")
            }
            DetourCheck::Parked => format!(
                "parked at the goal, the belief is forecast to reach at best {:.3} < {thr} here (now {p:.3})",
                d.without.unwrap_or(p)
            ),
            DetourCheck::FirstPlan(_) => {
                format!("the first plan is forecast below the goal probability {thr}")
            }
            DetourCheck::EnRoute(_) => format!(
                "on the way, the plan from the belief now is forecast to reach {:.3} < {thr}",
                d.without.unwrap_or(p)
            ),
        };
        let event = format!(
            "localisation detour {} of {}: {why}; to landmark {} (detour point ({:.2}, {:.2}), forecast goal probability {:.3}, {} steps back)",
            self.detours_made + 1,
            sc.planner.localise_detours,
            d.landmark,
            d.target[0],
            d.target[1],
            d.forecast,
            d.back_steps
        );
        self.hurry = Some(d.there_way.clone());
        self.detour = Some(d);
        self.parked = None;
        self.planner.reset();
        self.retargeted = true;
        Ok(event)
    }

    /// One step of the detour under way: arrived at its point, localised (back to the goal)
    /// or given up.
    fn watch_detour(&mut self, events: &mut Vec<String>) {
        let x = self.estimate();
        let variance = self.position_variance();
        let arrive = PARKED_RADII * self.scenario.goal.radius;
        let Some(d) = self.detour.as_mut() else {
            return;
        };
        let landmark = d.landmark;
        let back = match d.advance(&x, variance, arrive) {
            Next::Stay => return,
            Next::Arrived => {
                events.push(format!(
                    "localisation detour: at the point by landmark {landmark}, position variance {variance:.2e} m²"
                ));
                return;
            }
            Next::Back { variance } => format!(
                "localisation detour: localised by landmark {landmark} (position variance {variance:.2e} m²): back to the goal"
            ),
            Next::GiveUp => format!(
                "localisation detour: the point by landmark {landmark} not reached in {} steps: back to the goal",
                d.steps
            ),
        };
        events.push(back);
        self.end_detour();
    }

    /// Back to the goal: the detour counted, the classes explored again.
    fn end_detour(&mut self) {
        self.hurry = self.detour.take().map(|d| d.back_way);
        self.detours_made += 1;
        self.planner.reset();
        self.retargeted = true;
    }

    /// [`Status::Uncertain`] for the estimate parked at the goal now (`None` when it is not).
    fn uncertain_status(&self) -> Option<Status> {
        let parked = self.parked?;
        let sc = &self.scenario;
        let g = &sc.goal;
        let p = self.goal_probability();
        let (best, steps) = (parked.best.max(p), parked.since_best);
        let goal = [g.state[0], g.state[1]];
        let nearest = sc
            .landmarks
            .iter()
            .map(|l| (l[0] - goal[0]).hypot(l[1] - goal[1]))
            .fold(f64::INFINITY, f64::min);
        let landmark = if nearest.is_finite() {
            format!("the nearest landmark is {nearest:.2} m from the goal")
        } else {
            "the sensor has no landmark".to_string()
        };
        let detours = match (&self.no_detour, self.detours_made) {
            (Some(why), 0) => format!("; no localisation detour can pay ({why})"),
            (Some(why), n) => {
                format!("; after {n} localisation detour(s), no other can pay ({why})")
            }
            (None, 0) => String::new(),
            (None, n) => format!("; after {n} localisation detour(s)"),
        };
        Some(Status::Uncertain {
            goal_probability: p,
            best_goal_probability: best,
            steps,
            reason: if best > g.probability {
                // Above the threshold only in jumps the settled goal test waits a step on
                // (`Goal::passed`), never certified: "at best … < threshold" would be false.
                format!(
                    "parked at the goal {} steps, {steps} without the goal probability rising: {p:.3} now, at best {best:.3}, above {} only after rises of more than goal.settle_rise, not yet confirmed by a next step (the settled goal test; {landmark}{detours})",
                    parked.steps, g.probability
                )
            } else {
                format!(
                    "parked at the goal {} steps, {steps} without the goal probability rising: {p:.3} now, at best {best:.3} < {} ({landmark}{detours}); the belief cannot get narrow enough here",
                    parked.steps, g.probability
                )
            },
        })
    }

    /// The shortest-path baseline's decision.
    fn track_shortest_path(&mut self, x_hat: &[f64], now: f64) -> Option<Decision> {
        let dt = self.scenario.dt;
        let goal_xy = [self.scenario.goal.state[0], self.scenario.goal.state[1]];
        let t0 = std::time::Instant::now();
        let ellipses = self.present_homotopy_ellipses(now, 0);
        let step = self
            .shortest
            .as_mut()?
            .step(self.model.as_ref(), x_hat, goal_xy, &ellipses, dt);
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        Some(Decision {
            summary: Some(step.record(x_hat, dt, ms, self.model.max_planar_speed())),
            events: step.event.clone().into_iter().collect(),
            control: step.control,
            hold: None,
            plan: None,
            plan_time_ms: Some(ms),
            unconverged: false,
            injected_failure: false,
        })
    }

    /// The paper's planner's decision at step `t`.
    /// The mode-aware information term of the current belief and its within-mode second
    /// moment, for the [`PolicyKind::ModeAware`] variant on a particle belief with at least
    /// two modes (`belief.mode_radius` apart); `None` otherwise (the paper's cost).
    fn mode_aware_term(&self, x_hat: &[f64]) -> Option<(ModeAware, DMatrix<f64>)> {
        if self.variant.policy != PolicyKind::ModeAware {
            return None;
        }
        let Belief::Particles { particles, .. } = &self.belief else {
            return None;
        };
        let sc = &self.scenario;
        let model = self.model.as_ref();
        let modes = find_modes(particles, model, sc.belief.mode_radius);
        if modes.modes.len() < 2 {
            return None;
        }
        let lambda = sc.planner.info_weight;
        let weight = if lambda > 0.0 {
            sc.modes.disambiguation_weight / lambda
        } else {
            0.0
        };
        let term = ModeAware::new(self.sensor.clone(), &modes, x_hat, model, weight);
        Some((term, modes.within))
    }

    /// Initial paths through the disambiguation waypoints ([`disambiguation_waypoints`]),
    /// routed around the obstacles by the homotopy explorer (one class per leg), within the
    /// reach of a `k`-step plan.
    fn waypoint_paths(
        &self,
        term: &ModeAware,
        x_hat: &[f64],
        k: usize,
        now: f64,
    ) -> Vec<InitialPath> {
        let sc = &self.scenario;
        let aim = self.aim();
        let goal = [aim[0], aim[1]];
        let reach = self
            .model
            .max_planar_speed()
            .map_or(f64::INFINITY, |v| v * sc.dt * k as f64);
        let ellipses = if sc.world.is_dynamic() {
            self.present_homotopy_ellipses(now, 0)
        } else {
            sc.homotopy_ellipses.clone()
        };
        let leg = |a: [f64; 2], b: [f64; 2]| -> Option<Vec<[f64; 2]>> {
            if ellipses.is_empty() {
                return Some(vec![a, b]);
            }
            candidate_paths(a, b, &ellipses, 1)
                .0
                .into_iter()
                .next()
                .map(|p| p.points)
        };
        disambiguation_waypoints(
            term,
            x_hat,
            goal,
            sc.modes.waypoint_standoff,
            0.9 * reach,
            WAYPOINT_CANDIDATES,
        )
        .into_iter()
        .filter_map(|w| {
            let mut points = leg([x_hat[0], x_hat[1]], w)?;
            let rest = leg(w, goal)?;
            points.extend_from_slice(&rest[1..]);
            Some(InitialPath {
                points,
                signature: None,
            })
        })
        .collect()
    }

    /// The belief-margin level of this step's plan (`planner.margin`, `docs/barrier.md`): the
    /// smallest level covering `z σ`, `σ² = λ_max` of the position block of `s0` (the
    /// particles' second moment about the estimate), stepped down while the estimate's body
    /// at `now`, or the goal, lies inside one of that level's ellipses (0 at worst: the
    /// paper's barrier), and at most the cap a failed plan set since the last exploration
    /// step (`t` a multiple of `homotopy_every` lifts it). A change of level is reported in
    /// `events`.
    fn margin_level(
        &mut self,
        t: usize,
        s0: &DMatrix<f64>,
        x_hat: &[f64],
        now: f64,
        events: &mut Vec<String>,
    ) -> usize {
        let sc = Arc::clone(&self.scenario);
        let settings = &sc.planner.margin;
        if !settings.is_on() || sc.margin_layers.is_empty() || s0.nrows() < 2 {
            return 0;
        }
        if t % sc.planner.homotopy_every.max(1) == 0 {
            self.margin_cap = usize::MAX;
        }
        let sigma = position_spread(s0);
        let want = settings
            .level_for(sigma)
            .min(sc.margin_layers.len())
            .min(self.margin_cap);
        let model = self.model.as_ref();
        let mut level = want;
        // A level holding the goal (decided at load, `MarginLayer::holds_goal`) or the
        // estimate's body at `now` is stepped down.
        while level > 0 {
            if !sc.margin_layers[level - 1].holds_goal {
                let at_now = self.level_frames(level, now, 1);
                if !body_in_ellipses(model, x_hat, &sc.robot.balls, &at_now, |_| true) {
                    break;
                }
            }
            level -= 1;
        }
        if level != self.margin_level {
            let m = sc.layer(level).margin;
            let why = if level < want {
                format!(
                    "; {:.3} m wanted, stepped down: the estimate's body or the goal is inside a larger margin's ellipse",
                    sc.layer(want).margin
                )
            } else {
                String::new()
            };
            events.push(format!(
                "belief margin {m:.3} m (position spread σ = {sigma:.3} m, planner.margin.sigmas = {}){why}",
                settings.sigmas
            ));
            self.margin_level = level;
        }
        level
    }

    /// Whether the homotopy explorer can run at all: there is a static obstacle (known from
    /// the start or appearing later) to explore classes around. Moving obstacles are left
    /// out of the classes (their winding angles change with them) and are avoided by the
    /// barrier over their predicted frames; the static ones in the same world still get
    /// their classes.
    fn can_explore(&self) -> bool {
        let sc = &self.scenario;
        sc.ellipse_owner.iter().any(|&i| {
            sc.world
                .obstacles
                .get(i)
                .is_some_and(|o| o.motion.is_static())
        })
    }

    /// Whether step `t` explores the homotopy classes: at the start, every `homotopy_every`
    /// steps, after a failed plan and when an obstacle appeared.
    fn explores(&self, t: usize) -> bool {
        self.can_explore()
            && (t % self.scenario.planner.homotopy_every.max(1) == 0
                || self.last_failed
                || self.appeared
                || self.retargeted)
    }

    /// Initial paths of this step's plan, one per homotopy class, explored at the start,
    /// every `homotopy_every` steps, after a failed plan and when an obstacle appears; in
    /// between the warm start alone is optimised. The classes are those of the static
    /// obstacles; moving ones are left to the barrier. Also says whether the classes were
    /// explored.
    ///
    /// With a plan budget, a scheduled exploration (not one after a failed plan or an
    /// appeared obstacle) next to a warm start is postponed while the last exploration took
    /// more than [`EXPLORE_BUDGET_SHARE`] of the budget (the warm start is then optimised
    /// alone, and the step's events say so), and every exploration is anytime: its
    /// enumeration stops with the classes found so far once it would use more than that
    /// share of what is left of the `deadline` (event "homotopy explorer: stopped at the
    /// deadline with n of k classes"; a first plan has no warm start to fall back on).
    fn homotopy_paths(
        &mut self,
        a: &Attempt<'_>,
        level: usize,
        force: bool,
        deadline: Option<std::time::Instant>,
        events: &mut Vec<String>,
    ) -> (Vec<InitialPath>, bool) {
        let (t, now, x_hat) = (a.t, a.now, a.x_hat);
        let sc = Arc::clone(&self.scenario);
        let dynamic = sc.world.is_dynamic();
        let explore = self.explores(t) || (force && self.can_explore());
        if !explore {
            return (Vec::new(), false);
        }
        let scheduled = !force && !self.last_failed && !self.appeared && !self.retargeted;
        if let Some(budget) = sc.planner.time_budget_ms.filter(|_| scheduled) {
            if self.planner.has_warm_start() && self.explore_ms > EXPLORE_BUDGET_SHARE * budget {
                events.push(format!(
                    "homotopy exploration postponed: the last one took {:.1} ms of the {:.1} ms plan budget",
                    self.explore_ms, budget
                ));
                return (Vec::new(), false);
            }
        }
        let began = std::time::Instant::now();
        let present;
        let ellipses: &[Ellipse] = if dynamic {
            present = self.present_homotopy_ellipses(now, level);
            &present
        } else {
            sc.layer(level).homotopy_ellipses
        };
        let aim = self.aim();
        // Anytime: the enumeration stops with the classes found so far once it would take
        // more than EXPLORE_BUDGET_SHARE of what is left of the plan budget.
        let explore_by = deadline.map(|d| {
            let left = d.saturating_duration_since(began);
            began + left.mul_f64(EXPLORE_BUDGET_SHARE)
        });
        let (paths, why) = candidate_paths_until(
            [x_hat[0], x_hat[1]],
            [aim[0], aim[1]],
            ellipses,
            sc.planner.homotopy_classes,
            explore_by,
        );
        self.explore_ms = began.elapsed().as_secs_f64() * 1e3;
        if let Some(p) = paths.first() {
            self.explored_way = Some((p.points.clone(), [aim[0], aim[1]]));
        }
        events.extend(why);
        (paths, true)
    }

    /// One plan from `x_hat` with horizon `k`: the obstacles at their predicted frames, the
    /// homotopy candidates (and the mode-aware waypoints), the planner, and the control it
    /// gives.
    fn plan(&mut self, t: usize, now: f64, x_hat: &[f64], k: usize) -> Result<Decision> {
        let sc = Arc::clone(&self.scenario);
        let model = Arc::clone(&self.model);
        let model = model.as_ref();
        let mut events = Vec::new();
        let s0 = self.belief.second_moment_about(x_hat, model);
        let level = self.margin_level(t, &s0, x_hat, now, &mut events);
        // The mode-aware waypoints are offered on the homotopy schedule, and on an
        // exploration after an obstacle appeared (what `explores(t)` adds to the schedule).
        let explore_modes = t % sc.planner.homotopy_every.max(1) == 0
            || self.last_failed
            || self.retargeted
            || (self.appeared && self.can_explore());
        let (sensor, s0, waypoints) = match self.mode_aware_term(x_hat) {
            Some((term, within)) => {
                let waypoints = if explore_modes {
                    self.waypoint_paths(&term, x_hat, k, now)
                } else {
                    Vec::new()
                };
                (Arc::new(term) as Arc<dyn Sensor>, within, waypoints)
            }
            None => (self.sensor.clone(), s0, Vec::new()),
        };
        let checkpoint = (level > 0).then(|| self.planner.checkpoint());
        let attempt = Attempt {
            t,
            now,
            x_hat,
            k,
            sensor: sensor.as_ref(),
            s0: &s0,
            waypoints: &waypoints,
        };
        let injected = self.injected.planner_failure.take();
        let injected_failure = injected.is_some();
        // The step's plan budget, counted from here. A plan at a margin gets
        // MARGIN_BUDGET_SHARE of it; the rest is kept for the plan without the margin.
        let began = std::time::Instant::now();
        let deadline = sc
            .planner
            .time_budget_ms
            .map(|ms| began + std::time::Duration::from_secs_f64(ms.max(0.0) / 1e3));
        let first_deadline = match deadline {
            Some(d) if level > 0 => Some(began + (d - began).mul_f64(MARGIN_BUDGET_SHARE)),
            d => d,
        };
        let result = match injected {
            Some(e) => Err(e),
            None => self.attempt(&attempt, level, false, first_deadline, &mut events),
        };
        // The margin must not make a step fail that would succeed without it
        // ([`Self::step_down`]). Under a plan budget the next plan is at level 0 at once: on
        // a large map each plan (the exploration above all) can take a large share of the
        // budget, and stepping down level by level spent it all on margins that did not fit
        // (`scripts/barn.sh` with `sigmas = 2` the default and its 80 ms budget: 83 of 5 837
        // plans cut short, 67 returned after the deadline, up to 44 ms late, and steps held
        // with no plan at all).
        let result = result.map(|(p, frames)| (p, frames, level));
        let result = match checkpoint {
            Some(checkpoint) => {
                self.step_down(&attempt, result, &checkpoint, deadline, &mut events)
            }
            None => result,
        };
        // The budget and the overrun the step's plan records are the step's: a plan made at
        // the margin it started with had MARGIN_BUDGET_SHARE of the budget and its overrun
        // counts from that share's end (a plan planned again had the step's deadline).
        let result = result.map(|(mut p, frames, planned)| {
            if let (Some(d), Some(first)) = (deadline, first_deadline) {
                let budget_ms = d.saturating_duration_since(began).as_secs_f64() * 1e3;
                if planned == level {
                    let slack_ms = d.saturating_duration_since(first).as_secs_f64() * 1e3;
                    p.budget_overrun_ms = (p.budget_overrun_ms - slack_ms).max(0.0);
                }
                p.time_budget_ms = Some(budget_ms);
            }
            (p, frames, planned)
        });
        let (plan, frames_now, level) = match result {
            Ok(p) => {
                self.numerical_failures = 0;
                p
            }
            // A numerical failure of every candidate: stop for this step (safe fallback),
            // forget the warm start and explore again next step; give up after a few in a row.
            Err(e @ (Error::NonFinite { .. } | Error::Solver(_)))
                if self.numerical_failures < MAX_CONSECUTIVE_PLANNER_FAILURES =>
            {
                return Ok(self.planner_failed(&e, injected_failure, events));
            }
            Err(e) => return Err(e),
        };
        for f in &plan.failures {
            events.push(format!("ruled out: {f}"));
        }
        self.last_failed = matches!(
            plan.status,
            PlanStatus::NoCollisionFreePlan | PlanStatus::GoalNotReached
        );
        let layer = sc.layer(level);
        let obstacles: &[Vec<Vec<BarrierEllipse>>] = if sc.world.is_dynamic() {
            &frames_now
        } else {
            layer.barrier_frames
        };
        let (control, hold) = self.control_from(
            &plan,
            now,
            x_hat,
            obstacles,
            layer.ellipse_owner,
            &mut events,
        );
        Ok(decision(plan, k, control, hold, injected_failure, events))
    }

    /// The margin's step-down ([`Self::plan`], `docs/barrier.md`): while the plan of
    /// `result` found no collision-free trajectory at a level above zero and the step's
    /// `deadline` has not passed, the step is planned again lower, from the planner's state
    /// before the first attempt (`checkpoint`): at the highest lower level one of the failed
    /// plan's candidates clears, from that candidate, else one level lower — under a budget
    /// at level 0 at once. The level that worked caps the margin until the next exploration.
    #[allow(clippy::type_complexity)] // the plan, its frames and its level
    fn step_down(
        &mut self,
        attempt: &Attempt<'_>,
        mut result: Result<(Plan, Vec<Vec<Vec<BarrierEllipse>>>, usize)>,
        checkpoint: &crate::planner::Checkpoint,
        deadline: Option<std::time::Instant>,
        events: &mut Vec<String>,
    ) -> Result<(Plan, Vec<Vec<Vec<BarrierEllipse>>>, usize)> {
        let sc = Arc::clone(&self.scenario);
        let (now, k) = (attempt.now, attempt.k);
        while let Ok((plan, _, tried)) = &result {
            let failed = plan.status == PlanStatus::NoCollisionFreePlan;
            let tried = *tried;
            if !failed || tried == 0 || deadline.is_some_and(|d| std::time::Instant::now() >= d) {
                break;
            }
            // The highest lower level whose ellipses one of the failed plan's
            // candidates already clears is planned next, from that candidate; without
            // one, the next level down from the same warm start. Under a budget only
            // level 0 is tried (from a candidate that clears it, if one does).
            let below = if deadline.is_some() { 1 } else { tried };
            let seed = self.seed_below(plan, below, now, k);
            let lower = seed.map_or(below - 1, |(level, _)| level);
            let seeded = seed.map(|(_, c)| plan.candidates[c].clone());
            events.push(format!(
                "no collision-free plan with the belief margin {:.3} m: planned again with {:.3} m{}",
                sc.layer(tried).margin,
                sc.layer(lower).margin,
                if seeded.is_some() {
                    ", from the failed plan's iterate that clears it"
                } else {
                    ""
                }
            ));
            for f in &plan.failures {
                events.push(format!(
                    "ruled out (margin {:.3} m): {f}",
                    sc.layer(tried).margin
                ));
            }
            // The time of every attempt so far (each attempt's time includes the earlier).
            let spent = plan.plan_time_ms;
            self.planner.restore(checkpoint.clone());
            if let Some(c) = &seeded {
                self.planner.seed(c);
            }
            self.margin_cap = lower;
            self.margin_level = lower;
            result = self
                .attempt(attempt, lower, true, deadline, events)
                .map(|(mut p, frames)| {
                    p.plan_time_ms += spent;
                    (p, frames, lower)
                });
        }
        result
    }

    /// The barrier ellipses of margin level `level` over a horizon of `horizon` steps from
    /// `now`: the movers at their predicted frames in a dynamic world, else the level's
    /// static frames.
    fn level_frames(
        &self,
        level: usize,
        now: f64,
        horizon: usize,
    ) -> Cow<'_, [Vec<Vec<BarrierEllipse>>]> {
        let sc = &self.scenario;
        let layer = sc.layer(level);
        if sc.world.is_dynamic() {
            Cow::Owned(self.tracker.barrier_frames(
                &sc.world.obstacles,
                layer.ellipse_owner,
                &self.rest[level],
                now,
                horizon,
                sc.dt,
            ))
        } else {
            Cow::Borrowed(layer.barrier_frames)
        }
    }

    /// The highest belief-margin level below `tried` whose ellipses (at their frames of this
    /// step, `now`, horizon `k`) one of `plan`'s optimised candidates clears along its whole
    /// trajectory (the dense check), with that candidate's index (the cheaper on a tie);
    /// `None` when none clears even level 0.
    fn seed_below(&self, plan: &Plan, tried: usize, now: f64, k: usize) -> Option<(usize, usize)> {
        let sc = &self.scenario;
        let model = self.model.as_ref();
        let nx = model.state_dim();
        let flat: Vec<Vec<f64>> = plan
            .candidates
            .iter()
            .map(|c| c.trajectory.concat())
            .collect();
        for level in (0..tried).rev() {
            let frames = self.level_frames(level, now, k);
            let obstacles = Obstacles::new(&frames);
            let mut best: Option<usize> = None;
            for (i, xs) in flat.iter().enumerate() {
                let cheaper = best
                    .is_none_or(|b| plan.candidates[i].cost.total < plan.candidates[b].cost.total);
                let clear = xs.len() % nx.max(1) == 0
                    && xs.iter().all(|v| v.is_finite())
                    && !obstacles.trajectory_enters(model, xs, &sc.robot.balls);
                if cheaper && clear {
                    best = Some(i);
                }
            }
            if let Some(b) = best {
                return Some((level, b));
            }
        }
        None
    }

    /// One plan of the step at belief-margin level `level`: the obstacles at their predicted
    /// frames, the homotopy candidates (explored now if `explore`, else on the schedule) and
    /// the mode-aware waypoints, planned by `deadline` (`None`: no budget; [`Self::plan`]
    /// counts the step's budget from before the first attempt, so that it covers the frames
    /// and the exploration too). Returns the plan (its `plan_time_ms` and `time_budget_ms`
    /// counted from this call) and, in a world that is dynamic, the frames it was made
    /// against.
    fn attempt(
        &mut self,
        a: &Attempt<'_>,
        level: usize,
        explore: bool,
        deadline: Option<std::time::Instant>,
        events: &mut Vec<String>,
    ) -> Result<(Plan, Vec<Vec<Vec<BarrierEllipse>>>)> {
        let sc = Arc::clone(&self.scenario);
        let model = Arc::clone(&self.model);
        // The recorded plan time covers the predicted frames and the homotopy exploration
        // as well as the optimisation.
        let began = std::time::Instant::now();
        let layer = sc.layer(level);
        let frames_now = if sc.world.is_dynamic() {
            self.level_frames(level, a.now, a.k).into_owned()
        } else {
            Vec::new()
        };
        let obstacles: &[Vec<Vec<BarrierEllipse>>] = if sc.world.is_dynamic() {
            &frames_now
        } else {
            layer.barrier_frames
        };
        let (mut paths, _) = self.homotopy_paths(a, level, explore, deadline, events);
        paths.extend(a.waypoints.iter().cloned());
        let aim = self.aim();
        let req = PlanRequest {
            model: model.as_ref(),
            sensor: a.sensor,
            dt: sc.dt,
            horizon: a.k,
            x_hat: a.x_hat,
            s0: a.s0,
            goal: &aim,
            balls: &sc.robot.balls,
            obstacles,
            paths: &paths,
        };
        // At a margin above zero the solve gets fewer Newton iterations
        // (`planner.margin.newton_iterations`): a level that fails is given up sooner.
        let full = self.planner.settings.solver.max_newton_iterations;
        if level > 0 {
            self.planner.settings.solver.max_newton_iterations =
                sc.planner.margin.newton_iterations.min(full);
        }
        let plan = self.planner.plan_until(&req, deadline);
        self.planner.settings.solver.max_newton_iterations = full;
        let mut plan = plan?;
        plan.plan_time_ms = began.elapsed().as_secs_f64() * 1e3;
        plan.time_budget_ms =
            deadline.map(|d| d.saturating_duration_since(began).as_secs_f64() * 1e3);
        Ok((plan, frames_now))
    }

    /// The safe fallback after a numerical failure of every candidate: zero control, the
    /// warm start forgotten, the classes explored again next step.
    fn planner_failed(
        &mut self,
        e: &Error,
        injected_failure: bool,
        mut events: Vec<String>,
    ) -> Decision {
        self.numerical_failures += 1;
        events.push(format!("planner failed ({e}): safe fallback, zero control"));
        self.planner.reset();
        self.last_failed = true;
        Decision {
            control: vec![0.0; self.model.control_dim()],
            hold: Some(Hold::PlannerFailed {
                message: e.to_string(),
            }),
            summary: None,
            plan: None,
            plan_time_ms: None,
            unconverged: true,
            injected_failure,
            events,
        }
    }

    /// The control a plan gives: its first control, or without a collision-free plan the
    /// escape manoeuvre out of the ellipses holding the estimate, else the dodge of a mover
    /// whose prediction reaches the held body ([`dodge`]), else zero (held).
    fn control_from(
        &mut self,
        plan: &Plan,
        now: f64,
        x_hat: &[f64],
        obstacles: &[Vec<Vec<BarrierEllipse>>],
        owner: &[usize],
        events: &mut Vec<String>,
    ) -> (Vec<f64>, Option<Hold>) {
        if plan.status != PlanStatus::NoCollisionFreePlan {
            self.held_no_plan = 0;
            let parked = self.park_control(x_hat, plan.first_control(), obstacles);
            if parked.is_some() != self.parking_cloud {
                self.parking_cloud = parked.is_some();
                if self.parking_cloud {
                    events.push(
                        "at the goal: the step centres the particles' goal disc on the goal (planner.park_cloud)"
                            .into(),
                    );
                }
            }
            let first = parked.unwrap_or_else(|| plan.first_control().to_vec());
            let control = self.guarded(first, x_hat, obstacles, owner, events);
            return (control, None);
        }
        self.planner.reset();
        self.held_no_plan += 1;
        self.check_stuck(now, x_hat);
        let sc = Arc::clone(&self.scenario);
        let model = self.model.as_ref();
        match escape(
            model,
            x_hat,
            sc.dt,
            &sc.robot.balls,
            obstacles,
            owner,
            &sc.world,
        ) {
            Some((control, names)) => {
                events.push(format!(
                    "no collision-free plan: the estimate is inside the barrier ellipse of {names}: escape manoeuvre, out of it"
                ));
                (control, None)
            }
            None => match dodge(model, x_hat, sc.dt, &sc.robot.balls, obstacles) {
                Some(d) => {
                    let name = obstacle_name(owner, &sc.world, d.ellipse)
                        .unwrap_or_else(|| "an obstacle".into());
                    events.push(format!(
                        "no collision-free plan: holding still meets {name} in {} steps; dodge ({} clear steps)",
                        d.hold_clear, d.clear
                    ));
                    (d.control, None)
                }
                None => {
                    events.push("no collision-free plan: safe fallback, zero control".into());
                    (
                        vec![0.0; model.control_dim()],
                        Some(Hold::NoCollisionFreePlan),
                    )
                }
            },
        }
    }

    /// The cloud parked at the goal (`planner.park_cloud`, `docs/deviations.md`): on a
    /// particle belief and not on a localisation detour, the control that moves the centre
    /// `c` of the particles' densest goal-sized disc near the estimate ([`disc_mass_centre`])
    /// onto the goal `g`, when one step reaches it (`‖g − c‖ ≤ v_sure·dt`), the estimate's
    /// body moved by it stays clear of every ellipse of the next frames ([`clear_steps`]),
    /// and it drives no more of the particles' weight into (or deeper into) barrier
    /// ellipses ([`StepCheck::hit_weight`]) than the plan's first control `planned` does or
    /// the cloud guard's share allows (`planner.cloud_guard`, [`CLOUD_GUARD_SHARE`] when the
    /// guard is off); `None` otherwise, and the plan's first control is used.
    ///
    /// The goal test counts the weight in the goal disc, `P(‖x − g‖ ≤ r)`; the plan parks
    /// the estimate, the particle of highest kernel density, which moves among the
    /// particles from step to step, on `g`. Centred on `c`, the disc holds the largest
    /// weight there is near the estimate, and `c` moves less than the estimate does.
    fn park_control(
        &self,
        x_hat: &[f64],
        planned: &[f64],
        obstacles: &[Vec<Vec<BarrierEllipse>>],
    ) -> Option<Vec<f64>> {
        let sc = &self.scenario;
        if !sc.planner.park_cloud || self.detour.is_some() {
            return None;
        }
        let Belief::Particles { particles, .. } = &self.belief else {
            return None;
        };
        let model = self.model.as_ref();
        let g = &sc.goal.state;
        let c = disc_mass_centre(particles, [x_hat[0], x_hat[1]], sc.goal.radius)?;
        let shift = [g[0] - c[0], g[1] - c[1]];
        let reach = model.sure_planar_speed().map_or(0.1, |v| v * sc.dt);
        if shift[0].hypot(shift[1]) > reach {
            return None;
        }
        let control = control_by(model, x_hat, shift, sc.dt);
        let (clear, _, _) =
            clear_steps(model, x_hat, &control, sc.dt, &sc.robot.balls, obstacles, 1);
        if clear < 1 {
            return None;
        }
        let mut check = StepCheck::new(model, sc.dt, &sc.robot.balls, obstacles);
        let (bodies, total) = cloud_bodies(&check, particles)?;
        let share = sc.planner.cloud_guard.unwrap_or(CLOUD_GUARD_SHARE);
        let allowed = check.hit_weight(&bodies, planned).0.max(share * total);
        (check.hit_weight(&bodies, &control).0 <= allowed).then_some(control)
    }

    /// The plan's first control through the guards of the whole belief, on a particle
    /// belief: the mode guard ([`mode_safe_share`], with its sidestep [`mode_sidestep`]) and,
    /// while the belief is wider than `planner.cloud_guard_spread` (at every step when that
    /// is 0), the cloud guard ([`cloud_safe_share`], [`cloud_sidestep`]).
    fn guarded(
        &mut self,
        mut control: Vec<f64>,
        x_hat: &[f64],
        obstacles: &[Vec<Vec<BarrierEllipse>>],
        owner: &[usize],
        events: &mut Vec<String>,
    ) -> Vec<f64> {
        if let Belief::Particles { particles, .. } = &self.belief {
            let sc = &self.scenario;
            let model = self.model.as_ref();
            let modes = find_modes(particles, model, sc.belief.mode_radius);
            if modes.modes.len() < 2 {
                self.mode_guard_off = false;
                self.mode_held = 0;
            } else if !self.mode_guard_off {
                // The estimate's own mode (and clusters next to it) the plan guards.
                let apart = MODE_SAFETY_APART * sc.belief.mode_radius;
                let others: Vec<_> = modes
                    .modes
                    .iter()
                    .filter(|m| (m.mean[0] - x_hat[0]).hypot(m.mean[1] - x_hat[1]) > apart)
                    .cloned()
                    .collect();
                let (share, why) = mode_safe_share(
                    model,
                    &others,
                    &control,
                    sc.dt,
                    &sc.robot.balls,
                    obstacles,
                    owner,
                    &sc.world,
                );
                // Held as long as a plan may be missing, the modes did not resolve
                // where the robot stands, and holding longer only lets the process
                // noise move it: the estimate's plan is followed again. Held, a step
                // that is safe for every guarded mode and the estimate and goes the
                // plan's way, when there is one, instead of waiting.
                self.mode_guard_off = guard_step(
                    &mut self.mode_held,
                    share,
                    &why,
                    sc.planner.max_held_steps,
                    ("mode", ": the belief's modes did not resolve here"),
                    &mut control,
                    events,
                    |planned| {
                        let (side, turn) = mode_sidestep(
                            model,
                            &others,
                            x_hat,
                            planned,
                            sc.dt,
                            &sc.robot.balls,
                            obstacles,
                        )?;
                        Some((
                            side,
                            format!("sidestep {turn:.0}° off the plan's direction, clear for every mode"),
                        ))
                    },
                );
            }
            let engaged = sc.planner.cloud_guard.filter(|_| {
                let above = sc.planner.cloud_guard_spread;
                above == 0.0
                    || (above.is_finite()
                        && position_spread(&particles.second_moment_about(x_hat, model)) > above)
            });
            if engaged.is_none() {
                self.cloud_guard_off = false;
                self.cloud_held = 0;
            }
            if let Some(limit) = engaged.filter(|_| control.iter().any(|c| *c != 0.0)) {
                let (share, why) = cloud_safe_share(
                    model,
                    particles,
                    limit,
                    &control,
                    sc.dt,
                    &sc.robot.balls,
                    obstacles,
                    owner,
                    &sc.world,
                );
                let mut turned = false;
                if share == 1.0 {
                    self.cloud_guard_off = false;
                    self.cloud_held = 0;
                } else if !self.cloud_guard_off {
                    self.cloud_guard_off = guard_step(
                        &mut self.cloud_held,
                        share,
                        &why,
                        sc.planner.max_held_steps,
                        ("cloud", ""),
                        &mut control,
                        events,
                        |planned| {
                            let (side, turn) = cloud_sidestep(
                                model,
                                particles,
                                limit,
                                x_hat,
                                planned,
                                sc.dt,
                                &sc.robot.balls,
                                obstacles,
                            )?;
                            Some((
                                side,
                                format!("sidestep {turn:.0}° off the plan's direction, clear for all but {limit} of the particles' weight"),
                            ))
                        },
                    );
                    turned = !self.cloud_guard_off;
                }
                self.watch_cloud_progress(x_hat, turned, limit);
            }
        }
        control
    }

    /// The cloud guard's verdict (issue 13, `docs/deviations.md`, "The cloud guard"): once
    /// it has scaled or replaced the plan's control (`turned`) on [`CLOUD_PATIENCE`]` ×
    /// planner.max_held_steps` steps while the estimate came no [`CLOUD_PROGRESS`] nearer
    /// the plan's aim, the robot cannot go on (`Status::Unreachable`): the belief is too
    /// wide for a step that keeps all but `limit` of the particles' weight out of the
    /// barrier ellipses, and dithering on until `max_steps` (the guard's scaled steps
    /// restart its hold count) only lets the process noise spread the belief.
    fn watch_cloud_progress(&mut self, x_hat: &[f64], turned: bool, limit: f64) {
        let aim = self.aim();
        let aim = [aim[0], aim[1]];
        let d = (x_hat[0] - aim[0]).hypot(x_hat[1] - aim[1]);
        if self.cloud_progress.is_some_and(|p| p.aim != aim) {
            self.cloud_progress = None;
        }
        let p = self.cloud_progress.get_or_insert(CloudProgress {
            aim,
            nearest: d,
            turned: 0,
        });
        if d < p.nearest - CLOUD_PROGRESS {
            p.nearest = d;
            p.turned = 0;
        }
        p.turned += usize::from(turned);
        let n = p.turned;
        let patience = CLOUD_PATIENCE * self.scenario.planner.max_held_steps.max(1);
        if self.stuck.is_some() || n < patience {
            return;
        }
        let model = self.model.as_ref();
        let sigma = position_spread(&self.belief.second_moment_about(x_hat, model));
        let towards = if self.detour.is_some() {
            "the detour point"
        } else {
            "the goal"
        };
        let above = self.scenario.planner.cloud_guard_spread;
        let when = if above > 0.0 {
            format!(", on while the belief's spread exceeds planner.cloud_guard_spread = {above} m")
        } else {
            String::new()
        };
        self.stuck = Some((
            n,
            format!(
                "the cloud guard (planner.cloud_guard = {limit}{when}) held back or turned the plan's control on {n} steps while the estimate came no {CLOUD_PROGRESS} m nearer {towards} ({d:.2} m away): the belief (σ = {sigma:.2} m) is too wide here for a step that keeps all but {limit} of the particles' weight out of the barrier ellipses"
            ),
        ));
    }
}

/// What both plans of one step share (with and without the belief margin).
struct Attempt<'a> {
    t: usize,
    now: f64,
    x_hat: &'a [f64],
    k: usize,
    sensor: &'a dyn Sensor,
    s0: &'a DMatrix<f64>,
    waypoints: &'a [InitialPath],
}

/// The decision of a plan with horizon `k`: the control, the plan and its summary.
fn decision(
    plan: Plan,
    k: usize,
    control: Vec<f64>,
    hold: Option<Hold>,
    injected_failure: bool,
    mut events: Vec<String>,
) -> Decision {
    let best = plan.best();
    let unconverged = plan.status != PlanStatus::Converged;
    if unconverged {
        events.push(format!("plan status {:?}", plan.status));
    }
    let summary = PlanSummary {
        horizon: k,
        status: plan.status,
        trajectory: best.trajectory.clone(),
        cost: best.cost,
        chosen: best.label.to_string(),
        candidates: plan.candidates.len(),
        iterations: best.solve.inner_iterations,
        plan_time_ms: plan.plan_time_ms,
        terminal_residual: best.solve.terminal_residual,
        time_budget_ms: plan.time_budget_ms,
        budget_overrun_ms: plan.time_budget_ms.map(|_| plan.budget_overrun_ms),
    };
    Decision {
        control,
        hold,
        summary: Some(summary),
        plan_time_ms: Some(plan.plan_time_ms),
        plan: Some(plan),
        unconverged,
        injected_failure,
        events,
    }
}

impl Agent for Controller {
    fn act(&mut self, now: f64) -> Result<Decision> {
        let sc = Arc::clone(&self.scenario);
        let model = Arc::clone(&self.model);
        let t = step_index(now, sc.dt).unwrap_or(self.steps);
        let x_hat = self.estimate();
        check_finite("state estimate", t, &x_hat)?;
        let mut events = Vec::new();
        let k = self.horizon(t, &x_hat, &mut events);
        // The goal inside a predicted ellipse at the end of the horizon: no plan can end
        // there, so hold position and wait for it to clear (SPEC §5).
        let end = now + k.saturating_sub(1) as f64 * sc.dt;
        // On a localisation detour the plan ends at the detour point, not at the goal.
        let blocker = self
            .detour
            .is_none()
            .then(|| self.goal_blocker(end))
            .flatten();
        let mut decision = if let Some(name) = blocker {
            events.push(format!(
                "goal blocked by obstacle `{name}` at t = {end:.2} s: holding position"
            ));
            Decision {
                control: vec![0.0; model.control_dim()],
                hold: Some(Hold::GoalBlocked { obstacle: name }),
                summary: None,
                plan: None,
                plan_time_ms: None,
                unconverged: false,
                injected_failure: false,
                events: Vec::new(),
            }
        } else if let Some(d) = self.track_shortest_path(&x_hat, now) {
            d
        } else {
            self.plan(t, now, &x_hat, k)?
        };
        // After the first usable plan (a plan that is not collision-free says nothing about
        // the way): when the goal cannot be certified along it, the robot goes through a
        // landmark first (`detour`), from the next step on.
        //
        // The information term weakens as the belief narrows, and a replan does not keep
        // the first plan's bend past a landmark: on the way the check is repeated every
        // EN_ROUTE_EVERY steps along the current plan from the belief then, until a first
        // detour (not on the way back from one), silently unless a detour starts
        // (`two-mode-s2-007`: certified at 1.000 along the first plan, the
        // replans went straight and the robot parked at 0.84 < 0.95 with no time left for a
        // round trip).
        let en_route = self.first_plan_checked
            && self.parked.is_none()
            && self.hurry.is_none()
            && self.detour.is_none()
            && self.uncertain.is_none()
            && self.steps > 0
            && self.steps % EN_ROUTE_EVERY == 0;
        if (!self.first_plan_checked || en_route) && self.may_detour() {
            if let Some(p) = decision.summary.as_ref().filter(|p| p.status.is_usable()) {
                let way: Vec<[f64; 2]> = p.trajectory.iter().map(|x| [x[0], x[1]]).collect();
                let first = !self.first_plan_checked;
                self.first_plan_checked = true;
                let check = if first {
                    DetourCheck::FirstPlan(&way)
                } else {
                    DetourCheck::EnRoute(&way)
                };
                match self.start_detour(&x_hat, check) {
                    Ok(event) => decision.events.push(event),
                    Err(why) if first => decision.events.push(format!(
                        "no localisation detour after the first plan: {why}"
                    )),
                    Err(_) => {}
                }
            }
        }
        events.append(&mut decision.events);
        decision.events = events;
        self.last_blocked = matches!(decision.hold, Some(Hold::GoalBlocked { .. }));
        // An injected failure applies to this step's plan only.
        self.injected.planner_failure = None;
        self.appeared = false;
        self.retargeted = false;
        if self.detour.is_some() && self.held_no_plan >= detour::HELD_STEPS {
            decision.events.push(format!(
                "localisation detour given up: no collision-free plan to its point in {} steps: back to the goal",
                self.held_no_plan
            ));
            if let Some(d) = &self.detour {
                self.unreachable_landmarks.push(d.landmark);
            }
            self.end_detour();
        }
        self.steps += 1;
        Ok(decision)
    }

    fn observe(&mut self, control: &[f64], readings: &crate::model::Readings) -> Result<Observed> {
        let sc = Arc::clone(&self.scenario);
        let mut observed = Observed::default();
        let force_depletion = std::mem::take(&mut self.injected.depletion);
        self.previous_goal_probability = Some(self.goal_probability());
        self.estimate_cache = OnceLock::new();
        let report = self.belief.update(
            self.model.as_ref(),
            self.sensor.as_ref(),
            control,
            sc.dt,
            &readings.z,
            &readings.mask,
            UpdateOptions { force_depletion },
            &mut self.rng_filter,
        )?;
        if let Some(rep) = &report {
            if rep.depleted {
                observed.events.push(if sc.belief.filter.roughening > 0.0 {
                    "filter depleted: every likelihood underflowed, predicted particles roughened"
                        .into()
                } else {
                    "filter depleted: every likelihood underflowed, predicted particles kept".into()
                });
            }
            if rep.injected > 0 {
                observed.events.push(format!(
                    "filter: no particle explains the reading (best χ² {:.1} > {:.1}): \
                     {} injected",
                    rep.min_chi2,
                    inconsistency_chi2(readings.mask.iter().filter(|m| **m).count()),
                    if rep.injected == 1 {
                        "1 particle".to_string()
                    } else {
                        format!("{} particles", rep.injected)
                    }
                ));
            }
        }
        observed.report = report;
        self.watch_goal_certainty(&mut observed.events);
        Ok(observed)
    }

    fn observe_obstacles(
        &mut self,
        now: f64,
        detections: &[Option<Measurement>],
    ) -> Result<Vec<String>> {
        let sc = Arc::clone(&self.scenario);
        let mut events = Vec::new();
        for i in self.tracker.update(now, detections) {
            self.appeared = true;
            events.push(format!(
                "obstacle `{}` seen: tracked from now on",
                sc.world.obstacles[i].polygon.name()
            ));
        }
        if let Some((i, what, value)) = self.tracker.first_non_finite() {
            return Err(Error::NonFinite {
                quantity: format!(
                    "tracker {what} of obstacle `{}`",
                    sc.world.obstacles[i].polygon.name()
                ),
                step: step_index(now, sc.dt).unwrap_or(self.steps),
                value,
            });
        }
        // The predictions' model, when it changes: along an arc, or a line again.
        for (i, (track, was)) in self
            .tracker
            .tracks
            .iter()
            .zip(&mut self.turning)
            .enumerate()
        {
            let rate = track.as_ref().and_then(|t| t.predicted_turn_rate());
            let name = sc.world.obstacles[i].polygon.name();
            match (*was, rate) {
                (false, Some(w)) => events.push(format!(
                    "obstacle `{name}` turns ({w:.2} rad/s): predicted along its arc"
                )),
                (true, None) => events.push(format!(
                    "obstacle `{name}` goes straight: predicted along a line"
                )),
                _ => {}
            }
            *was = rate.is_some();
        }
        Ok(events)
    }

    fn estimate(&self) -> Vec<f64> {
        self.estimate_cache
            .get_or_init(|| {
                self.belief
                    .estimate(self.model.as_ref(), self.scenario.belief.estimator)
            })
            .clone()
    }

    fn goal_probability(&self) -> f64 {
        let g = &self.scenario.goal;
        self.belief
            .goal_probability([g.state[0], g.state[1]], g.radius)
    }

    fn probability_within(&self, xy: [f64; 2], radius: f64) -> f64 {
        self.belief.goal_probability(xy, radius)
    }

    fn pictures(&mut self, max: usize) -> Vec<Vec<f64>> {
        self.belief.pictures(self.model.as_ref(), max)
    }

    fn position_variance(&self) -> f64 {
        self.belief.position_variance(self.model.as_ref())
    }

    fn parked_at_goal(&self) -> Option<Status> {
        let p = self.goal_probability();
        let threshold = self.scenario.goal.probability;
        let away = |steps, reason| {
            Some(Status::Uncertain {
                goal_probability: p,
                best_goal_probability: p,
                steps,
                reason,
            })
        };
        if let Some(d) = &self.detour {
            return away(
                d.steps,
                format!(
                    "on localisation detour {} to landmark {} for {} steps (goal probability {p:.3} < {threshold})",
                    self.detours_made + 1,
                    d.landmark,
                    d.steps,
                ),
            );
        }
        if let (None, Some(_), None) = (&self.uncertain, &self.hurry, self.parked) {
            return away(
                0,
                format!(
                    "on the way back to the goal from localisation detour {} (goal probability {p:.3} < {threshold})",
                    self.detours_made,
                ),
            );
        }
        self.uncertain.clone().or_else(|| self.uncertain_status())
    }

    fn tracked_centres(&self) -> Vec<Option<[f64; 2]>> {
        self.tracker.centres()
    }

    fn inject_planner_failure(&mut self, error: Error) {
        self.injected.planner_failure = Some(error);
    }

    fn inject_depletion(&mut self) {
        self.injected.depletion = true;
    }

    fn status(&self, now: f64) -> Status {
        let p = self.goal_probability();
        if self
            .scenario
            .goal
            .passed(p, self.previous_goal_probability.unwrap_or(p))
        {
            return Status::Reached {
                goal_probability: p,
            };
        }
        if let Some(obstacle) = self.goal_blocker(now) {
            return Status::Blocked { obstacle };
        }
        if let Some(uncertain) = &self.uncertain {
            return uncertain.clone();
        }
        match &self.stuck {
            Some((steps, reason)) => Status::Unreachable {
                steps: *steps,
                reason: reason.clone(),
            },
            None => Status::Running,
        }
    }
}

/// The step index of time `now` (s) on the grid of `dt`, when `now` lies on it.
fn step_index(now: f64, dt: f64) -> Option<usize> {
    let k = (now / dt).round();
    (k.is_finite() && k >= 0.0 && (k * dt - now).abs() <= 1e-9 * dt.max(now.abs()))
        .then_some(k as usize)
}

/// `σ = sqrt(λ_max)` of the position block (the first two rows and columns) of a second
/// moment `s0` (m); 0 for a degenerate or non-finite block.
fn position_spread(s0: &DMatrix<f64>) -> f64 {
    let (a, b, c) = (s0[(0, 0)], 0.5 * (s0[(0, 1)] + s0[(1, 0)]), s0[(1, 1)]);
    // The larger eigenvalue of [[a, b], [b, c]].
    let lambda = 0.5 * (a + c) + (0.25 * (a - c) * (a - c) + b * b).sqrt();
    if lambda.is_finite() && lambda > 0.0 {
        lambda.sqrt()
    } else if lambda.is_nan() {
        f64::NAN
    } else {
        0.0
    }
}

/// One step of a guard that is on, given its share of the plan's first control: the count
/// of consecutive steps held (share 0) goes on or restarts; past `max_held` held steps the
/// guard lets go (returns `true`: off) and says so, else a share below 1 scales `control`,
/// with an event naming `why`. `(name, reason)`: the guard's name in its events and the
/// reason appended to its release. Held (share 0), `sidestep` is asked for a move instead,
/// given the plan's first control: the control and the event's words for it (a sidestep
/// counts as a held step towards the release).
#[allow(clippy::too_many_arguments)] // the guard's state, its verdict and the step's outputs
fn guard_step(
    held: &mut usize,
    share: f64,
    why: &str,
    max_held: usize,
    (name, reason): (&str, &str),
    control: &mut Vec<f64>,
    events: &mut Vec<String>,
    sidestep: impl FnOnce(&[f64]) -> Option<(Vec<f64>, String)>,
) -> bool {
    *held = if share > 0.0 { 0 } else { *held + 1 };
    if *held > max_held {
        events.push(format!(
            "{name} safety: released after {} steps held (planner.max_held_steps){reason}",
            *held - 1
        ));
        return true;
    }
    if share < 1.0 {
        let planned = control.clone();
        control.iter_mut().for_each(|c| *c *= share);
        events.push(format!(
            "{name} safety: the plan's first control scaled by {share}: {why}"
        ));
        if share == 0.0 {
            if let Some((side, what)) = sidestep(&planned) {
                *control = side;
                events.push(format!("{name} safety: {what}"));
            }
        }
    }
    false
}

/// Modes lighter than this share of the belief are not guarded by [`mode_safe_share`].
pub const MODE_SAFETY_WEIGHT: f64 = 0.1;

/// Modes whose mean is within this many `belief.mode_radius` of the estimate are left to
/// the plan (the estimate's own mode, and the clusters a wide single mode splits into).
pub const MODE_SAFETY_APART: f64 = 2.0;

/// Points along a mode's step (evenly spaced, the last its end) that [`mode_safe_share`]
/// checks.
const MODE_SAFETY_SUBSTEPS: usize = 4;

/// Shares of the plan's first control tried by [`mode_safe_share`], largest first.
const MODE_SAFETY_SHARES: [f64; 5] = [1.0, 0.75, 0.5, 0.25, 0.0];

/// Safety for the whole belief (issue 13, `docs/deviations.md`): the plan is collision-free
/// for the estimate, but on a multi-modal belief the true robot may be on another mode,
/// where the same control can drive the body into an obstacle (a two-mode prior on either
/// side of a wall). Every mode of weight ≥ [`MODE_SAFETY_WEIGHT`] is moved by the control
/// from its mean (`f(μ_m, α u)`); the largest share `α` of [`MODE_SAFETY_SHARES`] with which
/// no such body — at [`MODE_SAFETY_SUBSTEPS`] points along the step, interpolated in the
/// state — enters a barrier ellipse of the next frame, or moves deeper into one it is
/// in now (`(c − c_e)ᵀP(c − c_e)` falls below 1, or falls while below 1), is returned, with
/// the first mode and obstacle that bound it. When none does, the largest of the shares
/// that drive the least modes' weight in: 0 (hold) next to a static obstacle, but a moving
/// obstacle reaches a mode that stands still too.
#[allow(clippy::too_many_arguments)] // the models, the control and the world
fn mode_safe_share(
    model: &dyn MotionModel,
    modes: &[crate::planner::Mode],
    u: &[f64],
    dt: f64,
    balls: &[crate::planner::BodyBall],
    obstacles: &[Vec<Vec<BarrierEllipse>>],
    owner: &[usize],
    world: &crate::world::World,
) -> (f64, String) {
    let mut check = StepCheck::new(model, dt, balls, obstacles);
    let (guarded, bodies) = guarded_bodies(&check, modes);
    // Every guarded mode weighs ≥ MODE_SAFETY_WEIGHT > 0: a limit of 0 lets none in.
    let (share, hit) = check.largest_share(&bodies, 0.0, u);
    let why = hit.map_or_else(String::new, |(b, j)| {
        let m = guarded[b];
        let name = obstacle_name(owner, world, j).unwrap_or_else(|| format!("ellipse {j}"));
        format!(
            "with it the mode at ({:.2}, {:.2}) (weight {:.2}) would enter the barrier ellipse of {name}",
            m.mean[0], m.mean[1], m.weight
        )
    });
    (share, why)
}

/// When [`mode_safe_share`] holds the robot (no share of the plan's first control is safe
/// for every guarded mode), holding still does not resolve the modes where no landmark
/// tells them apart, and [`guard_step`] lets the plan go after `planner.max_held_steps`
/// (`near-obstacles-s3-006`: the true robot on the lighter mode then drove into a wall).
/// The sidestep ([`StepCheck::sidestep`]) moves the robot instead, clear for every guarded
/// mode of weight ≥ [`MODE_SAFETY_WEIGHT`] and for the estimate. Returns the control and
/// its angle off the plan's step (degrees).
fn mode_sidestep(
    model: &dyn MotionModel,
    modes: &[crate::planner::Mode],
    x_hat: &[f64],
    planned: &[f64],
    dt: f64,
    balls: &[crate::planner::BodyBall],
    obstacles: &[Vec<Vec<BarrierEllipse>>],
) -> Option<(Vec<f64>, f64)> {
    let mut check = StepCheck::new(model, dt, balls, obstacles);
    let (_, bodies) = guarded_bodies(&check, modes);
    check.sidestep(&bodies, 0.0, x_hat, planned)
}

/// The modes the mode guard guards (weight ≥ [`MODE_SAFETY_WEIGHT`]) and, for each, the body
/// at its mean that [`StepCheck`] moves.
fn guarded_bodies<'m>(
    check: &StepCheck,
    modes: &'m [crate::planner::Mode],
) -> (Vec<&'m crate::planner::Mode>, Vec<Body<'m>>) {
    let guarded: Vec<_> = modes
        .iter()
        .filter(|m| m.weight >= MODE_SAFETY_WEIGHT)
        .collect();
    let bodies = guarded
        .iter()
        .map(|m| (&m.mean[..], m.weight, check.now(&m.mean)))
        .collect();
    (guarded, bodies)
}

/// Particles the cloud guard moves: every `⌈N / 256⌉`-th of the cloud.
const CLOUD_SAFETY_PARTICLES: usize = 256;

/// Safety for the whole belief on a spread cloud (issue 13, `planner.cloud_guard`,
/// `docs/deviations.md`): the particles are moved by the control like the modes of
/// [`mode_safe_share`], and the largest share `α` of [`MODE_SAFETY_SHARES`] with which the
/// weight of the particles whose body enters a barrier ellipse or moves deeper into one
/// ([`StepCheck`]) stays at most `limit` of the cloud's is returned, with the first obstacle
/// that bound it. When none does, the share that drives the least weight in (the largest of
/// equals): a moving obstacle can reach particles that stay still too. A strided subsample
/// of [`CLOUD_SAFETY_PARTICLES`] stands for the cloud.
#[allow(clippy::too_many_arguments)] // the models, the control and the world
fn cloud_safe_share(
    model: &dyn MotionModel,
    particles: &crate::belief::Particles,
    limit: f64,
    u: &[f64],
    dt: f64,
    balls: &[crate::planner::BodyBall],
    obstacles: &[Vec<Vec<BarrierEllipse>>],
    owner: &[usize],
    world: &crate::world::World,
) -> (f64, String) {
    let mut check = StepCheck::new(model, dt, balls, obstacles);
    let Some((bodies, total)) = cloud_bodies(&check, particles) else {
        return (1.0, String::new());
    };
    let (share, hit) = check.largest_share(&bodies, limit * total, u);
    let why = hit.map_or_else(String::new, |(_, j)| {
        let name = obstacle_name(owner, world, j).unwrap_or_else(|| format!("ellipse {j}"));
        format!(
            "with it more than {limit} of the particles' weight would enter or go deeper into barrier ellipses (first {name})"
        )
    });
    (share, why)
}

/// The strided subsample of [`CLOUD_SAFETY_PARTICLES`] particles the cloud guard moves, as
/// bodies, and their total weight; `None` when that weight is not positive.
fn cloud_bodies<'x>(
    check: &StepCheck,
    particles: &'x crate::belief::Particles,
) -> Option<(Vec<Body<'x>>, f64)> {
    let stride = particles.len().div_ceil(CLOUD_SAFETY_PARTICLES).max(1);
    let bodies: Vec<Body> = (0..particles.len())
        .step_by(stride)
        .map(|i| {
            let x = particles.state(i);
            (x, particles.weights()[i], check.now(x))
        })
        .collect();
    let total: f64 = bodies.iter().map(|(_, w, _)| w).sum();
    (total > 0.0).then_some((bodies, total))
}

/// The cloud guard's sidestep for a robot it holds ([`StepCheck::sidestep`]): at most
/// `limit` of the particles' weight and none of the estimate's body driven into an ellipse.
#[allow(clippy::too_many_arguments)] // the models, the control and the world
fn cloud_sidestep(
    model: &dyn MotionModel,
    particles: &crate::belief::Particles,
    limit: f64,
    x_hat: &[f64],
    planned: &[f64],
    dt: f64,
    balls: &[crate::planner::BodyBall],
    obstacles: &[Vec<Vec<BarrierEllipse>>],
) -> Option<(Vec<f64>, f64)> {
    let mut check = StepCheck::new(model, dt, balls, obstacles);
    let (bodies, total) = cloud_bodies(&check, particles)?;
    check.sidestep(&bodies, limit * total, x_hat, planned)
}

/// A body the guards move: its state, its weight and its ellipse values now
/// ([`StepCheck::now`]).
type Body<'x> = (&'x [f64], f64, Vec<(usize, f64)>);

/// The guards' test of one body moved by a control: whether, at [`MODE_SAFETY_SUBSTEPS`]
/// points along the step (interpolated in the state, the heading the short way round), a
/// body ball enters a barrier ellipse of the next frame or moves deeper into one it is in now
/// (`(c − c_e)ᵀP(c − c_e)` falls below 1, or falls while below 1).
struct StepCheck<'a> {
    model: &'a dyn MotionModel,
    dt: f64,
    balls: &'a [crate::planner::BodyBall],
    obstacles: &'a [Vec<Vec<BarrierEllipse>>],
    next: Vec<f64>,
    between: Vec<f64>,
    delta: Vec<f64>,
    after: Vec<(usize, f64)>,
}

impl<'a> StepCheck<'a> {
    fn new(
        model: &'a dyn MotionModel,
        dt: f64,
        balls: &'a [crate::planner::BodyBall],
        obstacles: &'a [Vec<Vec<BarrierEllipse>>],
    ) -> Self {
        let n = model.state_dim();
        Self {
            model,
            dt,
            balls,
            obstacles,
            next: vec![0.0; n],
            between: vec![0.0; n],
            delta: vec![0.0; n],
            after: Vec::new(),
        }
    }

    /// The ellipse values of every ball at `x` against frame `frame` (the last when
    /// shorter), each with the index `j` of its ellipse in the ball's list.
    fn values(&self, x: &[f64], frame: usize, out: &mut Vec<(usize, f64)>) {
        out.clear();
        for (ball, frames) in self.balls.iter().zip(self.obstacles) {
            let c = ball_centre_at(self.model, x, ball);
            if let Some(f) = frames.get(frame).or_else(|| frames.last()) {
                out.extend(f.iter().map(|e| e.ellipse.value(&c)).enumerate());
            }
        }
    }

    /// The values at `x` now (frame 0), for [`Self::first_hit`].
    fn now(&self, x: &[f64]) -> Vec<(usize, f64)> {
        let mut now = Vec::new();
        self.values(x, 0, &mut now);
        now
    }

    /// The weight of the `bodies` that the control `u` drives into an ellipse or deeper
    /// into one ([`Self::first_hit`]), and the first such body with its ellipse.
    fn hit_weight(&mut self, bodies: &[Body], u: &[f64]) -> (f64, Option<(usize, usize)>) {
        let (mut hit, mut first) = (0.0, None);
        for (b, (x, w, now)) in bodies.iter().enumerate() {
            if let Some(j) = self.first_hit(x, now, u) {
                hit += w;
                first.get_or_insert((b, j));
            }
        }
        (hit, first)
    }

    /// The guards' search: the largest share `α` of [`MODE_SAFETY_SHARES`] with which the
    /// weight of the `bodies` that `α u` drives into an ellipse ([`Self::first_hit`]) is at
    /// most `limit`; when none passes, the largest of the shares that drive the least
    /// weight in (a moving obstacle reaches a body that stands still too). With it the
    /// first body and ellipse hit at the first share that failed (`None` when the full
    /// control passed).
    fn largest_share(
        &mut self,
        bodies: &[Body],
        limit: f64,
        u: &[f64],
    ) -> (f64, Option<(usize, usize)>) {
        let mut scaled = u.to_vec();
        let mut bound = None;
        // (hit weight, share) of the share that drives the least weight in.
        let mut least = (f64::INFINITY, 0.0);
        for share in MODE_SAFETY_SHARES {
            for (s, v) in scaled.iter_mut().zip(u) {
                *s = share * v;
            }
            let (hit, first) = self.hit_weight(bodies, &scaled);
            if hit <= limit {
                return (share, bound);
            }
            if hit < least.0 {
                least = (hit, share);
            }
            bound = bound.or(first);
        }
        (least.1, bound)
    }

    /// The guards' sidestep, for a robot they hold: of [`DODGE_DIRECTIONS`] one-step moves
    /// ([`step_along`], no longer than the plan's first step `planned` moves the estimate
    /// `x_hat`), the one closest in direction to that step — within 90° of it — with which
    /// the weight of the `bodies` driven into an ellipse ([`Self::first_hit`]) is at most
    /// `limit` and the estimate's own body is driven into none. When more than `limit` of
    /// the bodies' weight (or the estimate's body) is inside an ellipse already, holding
    /// keeps a robot that may be in contact in contact: then the move is their escape, at
    /// one step's full reach, the clear direction closest to the weighted sum of their
    /// unit outward normals (as [`escape`] for the estimate), whatever its angle to the
    /// plan. Returns the control and its angle off the plan's step (degrees); `None` when
    /// the plan does not move the estimate or no such direction exists.
    fn sidestep(
        &mut self,
        bodies: &[Body],
        limit: f64,
        x_hat: &[f64],
        planned: &[f64],
    ) -> Option<(Vec<f64>, f64)> {
        let model = self.model;
        let mut next = vec![0.0; x_hat.len()];
        model.step(x_hat, planned, self.dt, &mut next);
        let (dx, dy) = (next[0] - x_hat[0], next[1] - x_hat[1]);
        let length = dx.hypot(dy);
        if length.is_nan() || length <= 1e-9 {
            return None;
        }
        let own = self.now(x_hat);
        let within = |now: &[(usize, f64)]| now.iter().any(|&(_, v)| v <= 1.0);
        let inside: f64 = bodies
            .iter()
            .filter(|(_, _, now)| within(now))
            .map(|(_, w, _)| w)
            .sum();
        let reach = step_reach(model, self.dt);
        let outward = |x: &[f64]| {
            holding_normals(model, x, self.balls, self.obstacles)
                .map_or_else(nalgebra::Vector2::zeros, |(d, _)| d)
        };
        let mut out = nalgebra::Vector2::zeros();
        if inside > limit || within(&own) {
            out += outward(x_hat);
            for (x, w, now) in bodies {
                if within(now) {
                    out += *w * outward(x);
                }
            }
        }
        // The direction moves are measured against, the least cosine allowed, the share of
        // one step's reach.
        let (aim, floor, scale) = if out.norm() > 1e-12 {
            (out.normalize(), -2.0, 1.0)
        } else {
            (
                nalgebra::Vector2::new(dx, dy) / length,
                1e-9,
                (length / reach).min(1.0),
            )
        };
        let mut best: Option<(f64, Vec<f64>)> = None;
        for k in 0..DODGE_DIRECTIONS {
            let a = 2.0 * std::f64::consts::PI * k as f64 / DODGE_DIRECTIONS as f64;
            let (c, s) = (a.cos(), a.sin());
            let cos = c * aim[0] + s * aim[1];
            if cos <= floor || best.as_ref().is_some_and(|(b, _)| cos <= *b) {
                continue;
            }
            let mut control = step_along(model, x_hat, [c, s], self.dt);
            control.iter_mut().for_each(|u| *u *= scale);
            if self.first_hit(x_hat, &own, &control).is_some() {
                continue;
            }
            if self.hit_weight(bodies, &control).0 <= limit {
                best = Some((cos, control));
            }
        }
        best.map(|(_, control)| {
            model.step(x_hat, &control, self.dt, &mut next);
            let (ex, ey) = (next[0] - x_hat[0], next[1] - x_hat[1]);
            let cos = (ex * dx + ey * dy) / (ex.hypot(ey) * length);
            let turn = if cos.is_finite() {
                cos.clamp(-1.0, 1.0).acos().to_degrees()
            } else {
                0.0
            };
            (control, turn)
        })
    }

    /// The first ellipse the body at `x` (values `now`) enters or moves deeper into under
    /// the control `u`, or `None`.
    fn first_hit(&mut self, x: &[f64], now: &[(usize, f64)], u: &[f64]) -> Option<usize> {
        self.model.step(x, u, self.dt, &mut self.next);
        // The step with its heading change wrapped, so that it is interpolated the short
        // way round.
        self.model.difference(&self.next, x, &mut self.delta);
        // Along the step too (a thin wall's ellipse can be crossed in one step).
        let mut after = std::mem::take(&mut self.after);
        let hit = (1..=MODE_SAFETY_SUBSTEPS).find_map(|j| {
            let f = j as f64 / MODE_SAFETY_SUBSTEPS as f64;
            for ((p, a), d) in self.between.iter_mut().zip(x).zip(&self.delta) {
                *p = a + f * d;
            }
            self.values(&self.between, 1, &mut after);
            after
                .iter()
                .zip(now)
                .find(|(&(_, a), &(_, b))| a <= 1.0 && (b > 1.0 || a < b))
                .map(|(&(j, _), _)| j)
        });
        self.after = after;
        hit
    }
}

/// The name, in backticks, of the obstacle barrier ellipse `j` belongs to (`owner[j]`: a
/// cover may have several ellipses); `None` for an index outside `owner` or the world.
fn obstacle_name(owner: &[usize], world: &crate::world::World, j: usize) -> Option<String> {
    let o = world.obstacles.get(*owner.get(j)?)?;
    Some(format!("`{}`", o.polygon.name()))
}

/// The escape manoeuvre when no plan is collision-free because the estimate itself is inside
/// obstacle ellipses (a wrong prior mode, an estimate error next to an obstacle): holding
/// still there keeps a robot that is really in contact in contact. The position moves one
/// step's reach (`v_max·dt`, 0.1 m for a model without a planar speed limit) along the sum
/// of the unit outward normals `P(c_ball − c)` of every ellipse (at the current frame)
/// holding a body ball, heading kept, saturated like every control. `None` when no ellipse
/// holds the estimate (zero control is then the safe fallback). Returns the control and the
/// obstacles' names.
fn escape(
    model: &dyn MotionModel,
    x_hat: &[f64],
    dt: f64,
    balls: &[crate::planner::BodyBall],
    obstacles: &[Vec<Vec<BarrierEllipse>>],
    owner: &[usize],
    world: &crate::world::World,
) -> Option<(Vec<f64>, String)> {
    let (dir, holding) = holding_normals(model, x_hat, balls, obstacles)?;
    let mut names: Vec<String> = Vec::new();
    for name in holding
        .into_iter()
        .filter_map(|i| obstacle_name(owner, world, i))
    {
        if !names.contains(&name) {
            names.push(name);
        }
    }
    let dir = if dir.norm() > 1e-12 {
        dir.normalize()
    } else {
        nalgebra::Vector2::new(1.0, 0.0)
    };
    Some((
        step_along(model, x_hat, [dir[0], dir[1]], dt),
        names.join(", "),
    ))
}

/// The sum of the unit outward normals `P(c_ball − c)` (`(1, 0)` for a ball at an ellipse's
/// centre) of every ellipse of the first frame that holds a body ball of the robot at `x`,
/// with those ellipses' indices (ball by ball, in the frame's order); `None` when none holds
/// one. The direction of [`escape`] and of the guards' sidestep out of ellipses.
fn holding_normals(
    model: &dyn MotionModel,
    x: &[f64],
    balls: &[crate::planner::BodyBall],
    obstacles: &[Vec<Vec<BarrierEllipse>>],
) -> Option<(nalgebra::Vector2<f64>, Vec<usize>)> {
    let mut dir = nalgebra::Vector2::zeros();
    let mut holding = Vec::new();
    for (ball, frames) in balls.iter().zip(obstacles) {
        let c = ball_centre_at(model, x, ball);
        for (i, e) in frames.first().into_iter().flatten().enumerate() {
            if e.ellipse.value(&c) > 1.0 {
                continue;
            }
            let n = e.ellipse.p * (c - e.ellipse.center);
            dir += if n.norm() > 1e-12 {
                n.normalize()
            } else {
                nalgebra::Vector2::new(1.0, 0.0)
            };
            holding.push(i);
        }
    }
    (!holding.is_empty()).then_some((dir, holding))
}

/// Iterations of [`disc_mass_centre`]'s mean shift.
const DISC_CENTRE_ITERATIONS: usize = 10;

/// The centre of a disc of `radius` holding a local maximum of the particles' weight: the
/// mean shift with a flat kernel from `from`,
/// `c ← Σ_{‖x_i − c‖ ≤ r} w_i x_i / Σ_{‖x_i − c‖ ≤ r} w_i`, until it moves less than a
/// millimetre ([`DISC_CENTRE_ITERATIONS`] at most); `None` when the disc about `from` holds
/// no particle.
fn disc_mass_centre(particles: &Particles, from: [f64; 2], radius: f64) -> Option<[f64; 2]> {
    let r2 = radius * radius;
    let mut c = from;
    for _ in 0..DISC_CENTRE_ITERATIONS {
        let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
        for (x, w) in particles
            .states()
            .chunks_exact(particles.dim())
            .zip(particles.weights())
        {
            let (dx, dy) = (x[0] - c[0], x[1] - c[1]);
            if dx * dx + dy * dy <= r2 {
                sx += w * x[0];
                sy += w * x[1];
                sw += w;
            }
        }
        if sw <= 0.0 {
            return None;
        }
        let next = [sx / sw, sy / sw];
        let moved = (next[0] - c[0]).hypot(next[1] - c[1]);
        c = next;
        if moved < 1e-3 {
            break;
        }
    }
    Some(c)
}

/// One step's reach (m): `v_max·dt`, 0.1 m for a model without a planar speed limit.
fn step_reach(model: &dyn MotionModel, dt: f64) -> f64 {
    model.max_planar_speed().map_or(0.1, |v| v * dt)
}

/// The control that moves the position of `x_hat` one step's reach (`v_max·dt`, 0.1 m for a
/// model without a planar speed limit) along the unit direction `dir`, the other components
/// kept, saturated like every control: the step of [`escape`] and of [`dodge`].
fn step_along(model: &dyn MotionModel, x_hat: &[f64], dir: [f64; 2], dt: f64) -> Vec<f64> {
    let reach = step_reach(model, dt);
    control_by(model, x_hat, [reach * dir[0], reach * dir[1]], dt)
}

/// The control that moves the position of `x_hat` by `shift` (m) in one step, the other
/// components kept, saturated like every control: [`step_along`]'s and the parking step's
/// ([`Controller::park_control`]).
fn control_by(model: &dyn MotionModel, x_hat: &[f64], shift: [f64; 2], dt: f64) -> Vec<f64> {
    let mut target = x_hat.to_vec();
    target[0] += shift[0];
    target[1] += shift[1];
    let mut control = vec![0.0; model.control_dim()];
    model.control_toward(x_hat, &target, dt, &mut control);
    super::scale_into(model.saturation(), &mut control);
    control
}

/// Steps of the moving obstacles' predicted frames the dodge looks ahead.
const DODGE_STEPS: usize = 10;

/// Directions the dodge tries (evenly spaced from +x).
const DODGE_DIRECTIONS: usize = 16;

/// A dodge: the control, the steps it keeps the body clear, those holding still would, and
/// the ellipse holding still meets first (index into the frames).
#[derive(Debug, Clone, PartialEq)]
struct Dodge {
    control: Vec<f64>,
    clear: usize,
    hold_clear: usize,
    ellipse: usize,
}

/// Steps (up to `steps`) for which the estimate's body, moved by the constant `control`
/// from `x`, stays out of every ellipse of the frames it meets (the state after `j` steps
/// against frames `j − 1` and `j`, the last frame repeated); the first ellipse it meets; and
/// the smallest `(c − c_e)ᵀP(c − c_e)` of a body ball over the clear steps (how close it came).
fn clear_steps(
    model: &dyn MotionModel,
    x: &[f64],
    control: &[f64],
    dt: f64,
    balls: &[crate::planner::BodyBall],
    obstacles: &[Vec<Vec<BarrierEllipse>>],
    steps: usize,
) -> (usize, Option<usize>, f64) {
    let mut x = x.to_vec();
    let mut next = vec![0.0; x.len()];
    let mut least = f64::INFINITY;
    for j in 1..=steps {
        model.step(&x, control, dt, &mut next);
        model.normalize(&mut next);
        std::mem::swap(&mut x, &mut next);
        for (ball, frames) in balls.iter().zip(obstacles) {
            if frames.is_empty() {
                continue;
            }
            let c = ball_centre_at(model, &x, ball);
            let last = frames.len() - 1;
            for f in [(j - 1).min(last), j.min(last)] {
                for (i, e) in frames[f].iter().enumerate() {
                    let v = e.ellipse.value(&c);
                    if v <= 1.0 {
                        return (j - 1, Some(i), v);
                    }
                    least = least.min(v);
                }
            }
        }
    }
    (steps, None, least)
}

/// When no plan is collision-free in a world where obstacles move, holding still is not safe
/// if a mover's predicted ellipse reaches the held body within [`DODGE_STEPS`]: then the
/// robot moves one step's reach ([`step_along`]) in the direction, of [`DODGE_DIRECTIONS`],
/// whose constant control keeps the body clear longest (on ties the one that stays
/// farthest from the ellipses, by [`clear_steps`]'s smallest value; then the first), if that
/// is longer than holding. `None`: nothing moves, holding is clear over the look-ahead, or no
/// direction does better (zero control is then the fallback).
fn dodge(
    model: &dyn MotionModel,
    x_hat: &[f64],
    dt: f64,
    balls: &[crate::planner::BodyBall],
    obstacles: &[Vec<Vec<BarrierEllipse>>],
) -> Option<Dodge> {
    let frames = obstacles.iter().map(Vec::len).max().unwrap_or(0);
    if frames < 2 {
        return None;
    }
    let steps = DODGE_STEPS.min(frames);
    let zero = vec![0.0; model.control_dim()];
    let (hold_clear, first, _) = clear_steps(model, x_hat, &zero, dt, balls, obstacles, steps);
    let ellipse = first?;
    let mut best: Option<(usize, f64, Vec<f64>)> = None;
    for k in 0..DODGE_DIRECTIONS {
        let a = 2.0 * std::f64::consts::PI * k as f64 / DODGE_DIRECTIONS as f64;
        let control = step_along(model, x_hat, [a.cos(), a.sin()], dt);
        let (clear, _, least) = clear_steps(model, x_hat, &control, dt, balls, obstacles, steps);
        if best
            .as_ref()
            .is_none_or(|(b, l, _)| clear > *b || (clear == *b && least > *l))
        {
            best = Some((clear, least, control));
        }
    }
    let (clear, _, control) = best.filter(|(c, _, _)| *c > hold_clear)?;
    Some(Dodge {
        control,
        clear,
        hold_clear,
        ellipse,
    })
}

/// The shortest horizon planned once arrival is overdue.
pub const MIN_OVERDUE_HORIZON: usize = 2;

/// Whether arrival is overdue at step `t`: the first plan promised the goal at step
/// `planner.horizon`; a shrinking schedule is overdue once it sits at its floor
/// (`horizon − t < min_horizon`), a receding one from step `horizon` on.
pub fn arrival_overdue(planner: &crate::planner::PlannerSettings, t: usize) -> bool {
    match planner.horizon_mode {
        crate::planner::HorizonMode::Shrinking => {
            planner.horizon.saturating_sub(t) < planner.min_horizon
        }
        crate::planner::HorizonMode::Receding => t >= planner.horizon,
    }
}

/// A horizon the controller committed to ([`Controller::horizon`]).
#[derive(Debug, Clone, Copy)]
struct Committed {
    /// The horizon of the last plan.
    horizon: usize,
    /// The point it aimed at.
    at: [f64; 2],
    /// Whether it was chosen to go around obstacles (the explorer's way at the model's
    /// speed in every direction) rather than along the straight line.
    around: bool,
}

/// The straight distance from `x` to `goal` (m) and the distance one step covers at
/// `speed` (m/s) over `dt`; `None` without a positive speed bound.
fn straight_reach(speed: Option<f64>, x: &[f64], goal: &[f64], dt: f64) -> Option<(f64, f64)> {
    speed
        .filter(|&v| v > 0.0)
        .map(|v| ((goal[0] - x[0]).hypot(goal[1] - x[1]), v * dt))
}

/// Fewest steps in which the goal can be reached from `x` at `speed` (m/s) along the
/// straight line, without slack (1 without a speed bound).
fn tight_horizon(speed: Option<f64>, x: &[f64], goal: &[f64], dt: f64) -> usize {
    straight_reach(speed, x, goal, dt).map_or(1, |(d, step)| (d / step).ceil() as usize)
}

/// The slack of [`needed_horizon`] over the straight line at full speed.
pub(crate) const REACH_SLACK: f64 = 1.1;

/// Smallest horizon that can reach the goal from `x` at `speed` (m/s; the model's bound
/// under saturation) with [`REACH_SLACK`], along a way `factor` (≥ 1) times the straight
/// line (1 without a speed bound).
fn needed_horizon(speed: Option<f64>, x: &[f64], goal: &[f64], dt: f64, factor: f64) -> usize {
    straight_reach(speed, x, goal, dt).map_or(1, |(d, step)| {
        ((d * factor / step) * REACH_SLACK).ceil() as usize + 1
    })
}

/// `Err(`[`Error::NonFinite`]`)` naming `quantity`, the component and `step` for the first
/// NaN or infinite entry of `values` (the closed loop's guards: a broken model or sensor is
/// caught where its value arises, never written into a record).
///
/// # Errors
/// As described.
pub fn check_finite(quantity: &str, step: usize, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(k) => Err(Error::NonFinite {
            quantity: format!("{quantity} (component {k})"),
            step,
            value: values[k],
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::{
        cloud_safe_share, disc_mass_centre, dodge, mode_safe_share, mode_sidestep, position_spread,
        StepCheck, DODGE_STEPS,
    };
    use crate::belief::Particles;
    use crate::geometry::Ellipse;
    use crate::model::Holonomic2d;
    use crate::planner::{BarrierEllipse, BodyBall, Mode};
    use nalgebra::{DMatrix, Matrix2, Vector2};

    /// The guards' tests' world: a wall's ellipse along x at y = 0 (semi-axes 2 m and
    /// 0.2 m) and a point robot of top speed 2 m/s (0.4 m north in one step of 0.2 s).
    #[allow(clippy::type_complexity)]
    fn wall_world() -> (
        Holonomic2d,
        Vec<Vec<Vec<BarrierEllipse>>>,
        [BodyBall; 1],
        crate::world::World,
    ) {
        let model = Holonomic2d {
            u_max: 2.0,
            process_noise: [0.0; 2],
        };
        let wall = Ellipse::new(
            Vector2::new(0.0, 0.0),
            Matrix2::new(1.0 / 4.0, 0.0, 0.0, 1.0 / 0.04),
        );
        let frames = vec![vec![vec![BarrierEllipse::new(wall, 2)]]];
        let balls = [BodyBall {
            offset: 0.0,
            radius: 0.0,
        }];
        (model, frames, balls, crate::world::World::empty())
    }

    #[test]
    fn the_mode_guard_scales_a_control_that_drives_another_mode_into_a_wall() {
        // A point robot moving 0.4 m north in one step (u = (0, 2) m/s, dt = 0.2 s).
        let (model, frames, balls, world) = wall_world();
        let mode = |x: f64, y: f64| Mode {
            weight: 0.4,
            mean: vec![x, y],
        };
        let u = [0.0, 2.0];
        let share =
            |modes: &[Mode]| mode_safe_share(&model, modes, &u, 0.2, &balls, &frames, &[], &world);
        // A mode 0.5 m south of the wall's centre line: a full step ends at y = −0.1, inside;
        // three quarters (−0.2) on the ellipse (value 1, inside); a half (−0.3) outside.
        let (a, why) = share(&[mode(0.0, -0.5)]);
        assert_eq!(a, 0.5, "{why}");
        assert!(
            why.contains("(0.00, -0.50) (weight 0.40)") && why.contains("ellipse 0"),
            "{why}"
        );
        // North of the wall, moving away: the full control.
        assert_eq!(share(&[mode(0.0, 0.5)]).0, 1.0);
        // Right at the wall: only holding keeps it out.
        assert_eq!(share(&[mode(0.0, -0.21)]).0, 0.0);
        // Already inside, moving deeper (towards the centre line, and across it): held;
        // moving out: free.
        assert_eq!(share(&[mode(0.0, -0.15)]).0, 0.0);
        assert_eq!(share(&[mode(0.0, 0.05)]).0, 1.0);
        // A light mode is not guarded.
        let light = Mode {
            weight: 0.05,
            mean: vec![0.0, -0.5],
        };
        assert_eq!(share(&[light]).0, 1.0);
        // The most binding mode decides.
        assert_eq!(
            share(&[mode(0.0, 0.5), mode(3.0, 0.0), mode(0.0, -0.5)]).0,
            0.5
        );
        // A wall that moves onto a mode by the next frame reaches it whatever the share:
        // holding is no safer, and the largest of the shares that hit the least weight is
        // returned (the full control), not 0.
        let moving = vec![vec![
            frames[0][0].clone(),
            vec![frames[0][0][0].moved([0.0, 0.0], [0.0, -0.5], 0.0)],
        ]];
        let (a, why) = mode_safe_share(
            &model,
            &[mode(0.0, -0.5)],
            &u,
            0.2,
            &balls,
            &moving,
            &[],
            &world,
        );
        assert_eq!(a, 1.0, "{why}");
        assert!(why.contains("(0.00, -0.50)"), "{why}");
    }

    #[test]
    fn a_held_robot_sidesteps_along_the_wall_clear_for_every_mode() {
        // The wall of the mode guard's test; the estimate 1 m north of it, the plan going
        // north-west at full speed (0.4 m a step), another mode right south of the wall,
        // which any share of that control drives into it.
        let (model, frames, balls, _) = wall_world();
        let x_hat = [0.0, 1.0];
        let planned = [-2.0f64.sqrt(), 2.0f64.sqrt()];
        let mode = |y: f64| Mode {
            weight: 0.4,
            mean: vec![0.0, y],
        };
        let modes = [mode(-0.21)];
        let (u, turn) = mode_sidestep(&model, &modes, &x_hat, &planned, 0.2, &balls, &frames)
            .expect("a direction along the wall is clear");
        // The closest clear direction to north-west within 90° is west (along the wall,
        // 45° off): every northward share is refused, as are the south-west ones.
        assert!((turn - 45.0).abs() < 1e-9, "{turn}");
        assert!((u[0] + 2.0).abs() < 1e-9 && u[1].abs() < 1e-9, "{u:?}");
        // The control it returns is clear for the mode and the estimate.
        let mut check = StepCheck::new(&model, 0.2, &balls, &frames);
        for x in [&modes[0].mean[..], &x_hat[..]] {
            let now = check.now(x);
            assert_eq!(check.first_hit(x, &now, &u), None, "{x:?}");
        }
        // A mode already inside, 0.1 m south of the centre line, and a plan going north:
        // every direction within 90° of it drives the mode deeper, and holding would keep
        // it in contact, so the mode escapes at one step's full reach: due south (180°
        // off), the only one of the 16 directions along which its value never falls (its
        // neighbours 22.5° either side pass nearer the centre on the way out).
        let deep = [mode(-0.1)];
        let (u, turn) =
            mode_sidestep(&model, &deep, &x_hat, &[0.0, 0.2], 0.2, &balls, &frames).unwrap();
        assert!((turn - 180.0).abs() < 1e-9, "{turn}");
        assert!(u[0].abs() < 1e-9 && (u[1] + 2.0).abs() < 1e-9, "{u:?}");
        // Outside the ellipse with every way within 90° blocked (a mode right south of
        // it and a plan going due north): no sidestep, the guard holds.
        assert_eq!(
            mode_sidestep(&model, &modes, &x_hat, &[0.0, 2.0], 0.2, &balls, &frames),
            None
        );
        // A plan that does not move the estimate gives no direction to step along.
        assert_eq!(
            mode_sidestep(&model, &modes, &x_hat, &[0.0, 0.0], 0.2, &balls, &frames),
            None
        );
    }

    #[test]
    fn the_cloud_guard_scales_a_control_that_drives_a_share_of_the_particles_into_a_wall() {
        // The wall of the mode guard's test; a point robot moving 0.4 m north in one step.
        let (model, frames, balls, world) = wall_world();
        // A cloud along x: `near` particles 0.5 m south of the wall's centre line (a full
        // step ends inside the ellipse at y = −0.1; three quarters of it at y = −0.2, on the
        // ellipse's edge for x = 0 and outside for x > 0), the rest 2 m south (clear).
        let cloud = |near: usize, n: usize| {
            let mut states = Vec::new();
            for i in 0..n {
                states.extend([0.01 * i as f64, if i < near { -0.5 } else { -2.0 }]);
            }
            crate::belief::Particles::uniform_weights(2, states).unwrap()
        };
        let u = [0.0, 2.0];
        let share = |ps: &crate::belief::Particles, limit: f64| {
            cloud_safe_share(&model, ps, limit, &u, 0.2, &balls, &frames, &[], &world)
        };
        // 30 of 100 particles would enter: above a limit of 0.1; with three quarters of the
        // step only the particle at x = 0 touches the edge (weight 0.01).
        let (a, why) = share(&cloud(30, 100), 0.1);
        assert_eq!(a, 0.75, "{why}");
        assert!(
            why.contains("more than 0.1") && why.contains("ellipse 0"),
            "{why}"
        );
        // Within the limit: the full control.
        assert_eq!(share(&cloud(30, 100), 0.35).0, 1.0);
        assert_eq!(share(&cloud(5, 100), 0.1).0, 1.0);
        // A cloud of 1000 is subsampled (every 4th particle): the same share.
        assert_eq!(share(&cloud(300, 1000), 0.1).0, 0.75);
        // A limit below one particle's weight: the edge counts, half the step is the most.
        assert_eq!(share(&cloud(30, 100), 0.005).0, 0.5);
        // A particle just at the wall is held by any motion north; moving south is free.
        let mut states = vec![0.0, -0.21];
        states.extend([0.0, -2.0].repeat(3));
        let at_wall = crate::belief::Particles::uniform_weights(2, states).unwrap();
        assert_eq!(share(&at_wall, 0.1).0, 0.0);
        let south = [0.0, -2.0];
        let (a, _) = cloud_safe_share(
            &model,
            &at_wall,
            0.1,
            &south,
            0.2,
            &balls,
            &frames,
            &[],
            &world,
        );
        assert_eq!(a, 1.0);
    }

    #[test]
    fn the_disc_mass_centre_is_the_weighted_centre_of_the_cluster_near_the_estimate() {
        // Two clusters 2 m apart, each the four corners of a 0.2 m square about its centre
        // plus the centre (heading 0): cluster A about (1, 2) with weights 1, cluster B about
        // (3, 2) with weights 5. From near A (0.06 m off) the disc of radius 0.2 m finds A's
        // centre, not the global mean (2.67, 2) nor the heavier cluster.
        let mut states = Vec::new();
        let mut weights = Vec::new();
        for (cx, w) in [(1.0, 1.0), (3.0, 5.0)] {
            for (dx, dy) in [
                (0.0, 0.0),
                (0.1, 0.1),
                (-0.1, 0.1),
                (0.1, -0.1),
                (-0.1, -0.1),
            ] {
                states.extend([cx + dx, 2.0 + dy, 0.0]);
                weights.push(w);
            }
        }
        let p = Particles::new(3, states, weights).unwrap();
        let c = disc_mass_centre(&p, [1.05, 2.03], 0.2).unwrap();
        assert!(
            (c[0] - 1.0).abs() < 1e-12 && (c[1] - 2.0).abs() < 1e-12,
            "{c:?}"
        );
        let c = disc_mass_centre(&p, [2.9, 1.95], 0.2).unwrap();
        assert!(
            (c[0] - 3.0).abs() < 1e-12 && (c[1] - 2.0).abs() < 1e-12,
            "{c:?}"
        );
        // No particle within the radius of the start: nothing to centre.
        assert_eq!(disc_mass_centre(&p, [2.0, 2.0], 0.2), None);
        // Unequal weights inside one disc: the weighted mean of the particles the disc holds
        // at the fixed point, (0.1·3 + 0)/4 along x for weights 3 at (0.1, 0), 1 at (0, 0).
        let q = Particles::new(2, vec![0.1, 0.0, 0.0, 0.0, 5.0, 5.0], vec![3.0, 1.0, 2.0]).unwrap();
        let c = disc_mass_centre(&q, [0.0, 0.0], 0.5).unwrap();
        assert!((c[0] - 0.075).abs() < 1e-12 && c[1].abs() < 1e-12, "{c:?}");
    }

    #[test]
    fn the_position_spread_is_the_root_of_the_largest_eigenvalue_of_the_position_block() {
        // Eigenvalues 0.09 and 0.01 along axes turned by 30°; the heading row is ignored.
        let (s, c) = (30f64).to_radians().sin_cos();
        let (a, b) = (0.09, 0.01);
        let m = DMatrix::from_row_slice(
            3,
            3,
            &[
                a * c * c + b * s * s,
                (a - b) * s * c,
                0.5,
                (a - b) * s * c,
                a * s * s + b * c * c,
                0.5,
                0.5,
                0.5,
                4.0,
            ],
        );
        assert!((position_spread(&m) - 0.3).abs() < 1e-12);
        assert_eq!(position_spread(&DMatrix::zeros(2, 2)), 0.0);
        assert!(position_spread(&DMatrix::from_element(2, 2, f64::NAN)).is_nan());
    }

    /// A disc of radius 0.3 m comes along the x axis at 1 m/s towards a point robot held at
    /// the origin (0.2 m per step): holding stays clear 8 steps, so the dodge moves the
    /// robot one step's reach (0.1 m) off the disc's line and away from it, clear over the
    /// whole look-ahead. The same disc standing still 2 m away, or a world whose obstacles
    /// do not move (one frame), leaves the robot held.
    #[test]
    fn a_held_robot_dodges_a_mover_whose_prediction_reaches_it() {
        let model = Holonomic2d {
            u_max: 0.5,
            process_noise: [0.0; 2],
        };
        let balls = [BodyBall {
            offset: 0.0,
            radius: 0.0,
        }];
        let disc = |x: f64| {
            BarrierEllipse::new(
                Ellipse::new(Vector2::new(x, 0.0), Matrix2::identity() / 0.09),
                2,
            )
        };
        let coming: Vec<Vec<Vec<BarrierEllipse>>> =
            vec![(0..20).map(|t| vec![disc(-2.0 + 0.2 * t as f64)]).collect()];
        let x = [0.0, 0.0];
        let d = dodge(&model, &x, 0.2, &balls, &coming).expect("a dodge");
        assert_eq!(
            (d.hold_clear, d.clear, d.ellipse),
            (8, DODGE_STEPS, 0),
            "{d:?}"
        );
        // One step's reach, never towards the disc, and off its line.
        let moved = 0.2 * d.control[1].hypot(d.control[0]);
        assert!((moved - 0.1).abs() < 1e-9, "{d:?}");
        assert!(d.control[0] >= 0.0 && d.control[1] != 0.0, "{d:?}");
        let standing: Vec<Vec<Vec<BarrierEllipse>>> =
            vec![(0..20).map(|_| vec![disc(-2.0)]).collect()];
        assert_eq!(dodge(&model, &x, 0.2, &balls, &standing), None);
        let static_world = vec![vec![vec![disc(-1.0)]]];
        assert_eq!(dodge(&model, &x, 0.2, &balls, &static_world), None);
    }
}
